// SLAM landmarks: consistency and added information, the linearity bound
// that decides promotion.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "pvcoat/estimation.hpp"
#include "pvcoat/sim.hpp"
#include "support/alloc_counter.hpp"
#include "support/eigen_compare.hpp"
#include "support/monte_carlo.hpp"
#include "support/msckf_fixtures.hpp"
#include "support/msckf_test_filters.hpp"

namespace pvcoat {
namespace {

using namespace estimation;
using namespace testing::msckf;
using testing::near;
using Mat15 = Eigen::Matrix<double, 15, 15>;


TEST(Msckf, SlamLandmarksAreConsistentAndAddInformation) {
  // Same runs (sliding window, 6 clones) with and without 6 SLAM landmarks.
  // Consistency: the IMU blocks' NEES within the bounds of
  // NeesOverMonteCarloRunsIsConsistent (N = 6), and the landmarks' own NEES
  // (3-DoF, against the simulator's true landmark positions) within the same
  // bounds: a wrong initial covariance or cross-covariance (initialize_landmark)
  // shows there first. Information: the landmarks keep every view of long
  // tracks, which the window alone drops in segments, so the pooled position
  // error is smaller (here about 0.89 of the pure MSCKF's; the bound asks
  // only that it is smaller, as more information must give on average).
  // The linearity bound is off: with this 0.2 s window most tracks' depth
  // is known only from the 95 mm stereo pair, so the default bound promotes
  // few of them; every track is promoted here, which is the harder case for
  // consistency (LandmarkLinearityBoundDecidesPromotion tests the bound).
  const int N = 6;
  const int runs = testing::monte_carlo_seeds(N, 2);
  const auto noop = [](double, auto&, const auto&) {};
  auto slam_options = filter_options();
  slam_options.landmark_max_linearity_index = 0.0;
  double np = 0.0, no = 0.0, nl = 0.0, mse_slam = 0.0, mse_msckf = 0.0;
  long slam_updates = 0, landmark_samples = 0;
  for (int s = 0; s < runs; ++s) {
    const auto o = short_flight(static_cast<std::uint64_t>(100 + s), 8.0);
    const auto r = sim::run_vio_scenario<double, SmallLandmarkMsckfConfig>(o, slam_options, noop);
    const auto r0 = sim::run_vio_scenario<double, SmallMsckfConfig>(o, filter_options(), noop);
    ASSERT_TRUE(r.ok && r0.ok);
    EXPECT_EQ(r.failed_updates, 0);
    np += r.nees_pos / N;
    no += r.nees_ori / N;
    nl += r.nees_landmark / N;
    mse_slam += r.rmse_pos_m * r.rmse_pos_m / N;
    mse_msckf += r0.rmse_pos_m * r0.rmse_pos_m / N;
    slam_updates += r.totals.slam_updates;
    landmark_samples += r.landmark_samples;
    // Every landmark is marginalised once it leaves (at most 6 remain at the end).
    EXPECT_LE(r.totals.landmarks_initialized - r.totals.landmarks_marginalized, 6);
  }
  std::printf("slam: nees pos %.2f ori %.2f landmark %.2f (%ld samples), rmse %.2f vs %.2f cm\n", np, no, nl,
              landmark_samples, 100 * std::sqrt(mse_slam), 100 * std::sqrt(mse_msckf));
  if (runs < N) return;  // the bounds are for all N runs (support/monte_carlo.hpp)
  EXPECT_GT(slam_updates, 5000);
  EXPECT_GT(landmark_samples, 5000);
  EXPECT_GT(np, 1.04);
  EXPECT_LT(np, 6.19);
  EXPECT_GT(no, 1.04 * 0.5);
  EXPECT_LT(no, 6.19);
  EXPECT_GT(nl, 1.04);
  EXPECT_LT(nl, 6.19);
  EXPECT_LT(std::sqrt(mse_slam), std::sqrt(mse_msckf));
}

TEST(Msckf, LandmarkLinearityBoundDecidesPromotion) {
  // A bound no triangulated point can meet refuses every promotion; the
  // landmark filter must then give the pure MSCKF's estimates (its landmark
  // columns stay empty and carry no information), up to the rounding of the
  // larger products. With the default bound (Civera's 0.1) some tracks are
  // promoted and some refused: the check is neither always nor never true here.
  const auto o = short_flight(101, 4.0);
  const auto noop = [](double, auto&, const auto&) {};
  auto strict = filter_options();
  strict.landmark_max_linearity_index = 1e-9;
  const auto r_none = sim::run_vio_scenario<double, SmallLandmarkMsckfConfig>(o, strict, noop);
  const auto r0 = sim::run_vio_scenario<double, SmallMsckfConfig>(o, filter_options(), noop);
  const auto r = sim::run_vio_scenario<double, SmallLandmarkMsckfConfig>(o, filter_options(), noop);
  ASSERT_TRUE(r_none.ok && r0.ok && r.ok);
  EXPECT_EQ(r_none.totals.landmarks_initialized, 0);
  EXPECT_GT(r_none.totals.landmarks_too_nonlinear, 0);
  EXPECT_NEAR(r_none.rmse_pos_m, r0.rmse_pos_m, 1e-9);
  EXPECT_NEAR(r_none.final_pos_err_m, r0.final_pos_err_m, 1e-9);
  EXPECT_GT(r.totals.landmarks_initialized, 0);
  EXPECT_GT(r.totals.landmarks_too_nonlinear, 0);
}

}  // namespace
}  // namespace pvcoat
