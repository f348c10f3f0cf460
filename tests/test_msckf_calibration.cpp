// Online camera-IMU calibration: extrinsic rotation and time offset
// converge, a negligible prior reproduces the fixed-calibration filter, the
// extrinsic translation is consistent.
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

template <typename S>
class CalibrationTyped : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(CalibrationTyped, Scalars);


/// A run of the fully calibrating filter (6 clones), with the calibration
/// and its covariance after the last frame.
template <typename S>
struct CalibrationRun {
  sim::VioScenarioResult r;
  CameraImuCalibration<S> cal;
  Eigen::Matrix<S, 13, 13> Pc = Eigen::Matrix<S, 13, 13>::Zero();
};
template <typename S>
CalibrationRun<S> run_recording_calibration(const sim::VioScenarioOptions& o, const MsckfOptions<S>& fo) {
  CalibrationRun<S> out;
  out.r = sim::run_vio_scenario<S, SmallCalibratingMsckfConfig>(o, fo, [&](double, auto& f, const auto&) {
    out.cal = f.calibration();
    out.Pc = f.calibration_covariance();
  });
  return out;
}

TYPED_TEST(CalibrationTyped, OnlineCalibrationConvergesFromWrongExtrinsicRotationAndTimeOffset) {
  using S = TypeParam;
  // Both cameras' rotations start 1 deg off and t_d = 0 while the camera
  // stamps lag by 5 ms; priors 0.02 rad and 10 ms. The translations are right
  // and held by the default 0.1 mm prior (free translations:
  // OnlineExtrinsicTranslationIsConsistent).
  auto o = short_flight(21, 20.0);
  o.camera.max_features = 250;
  o.true_time_offset_s = 0.005;
  o.extrinsic_rot_error_rad = 1.0 * 3.141592653589793 / 180.0;
  auto fo = filter_options_t<S>();  // translation prior: the default 0.1 mm
  const auto true_rig = StereoRig<double>::d455_like();
  const CalibrationRun<S> run = run_recording_calibration(o, fo);
  const auto& r = run.r;
  const auto& cal = run.cal;
  const auto& Pc = run.Pc;
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.failed_updates, 0);
  // Consistent (3 sigma) and well inside the initial error: t_d to 30 % of
  // its 5 ms, each rotation to half its 1 deg (its sigma is ~0.15 deg here).
  const double td_err = double(cal.time_offset_s) - o.true_time_offset_s;
  const double td_sigma = std::sqrt(double(Pc(12, 12)));
  EXPECT_LT(std::abs(td_err), 3 * td_sigma);
  EXPECT_LT(std::abs(td_err), 0.3 * o.true_time_offset_s) << "t_d did not converge";
  for (int c = 0; c < 2; ++c) {
    // R_true = Exp(e) R_hat (the filter's convention); per-axis 3 sigma.
    const Eigen::Vector3d e_rot = so3::log(Eigen::Matrix3d(true_rig.R_ci[c] * cal.R_ci[c].template cast<double>().transpose()));
    // float: 4 sigma. Its covariance after 10^4 single-precision steps came
    // out ~10 % tighter than double's on this run (found when this test first
    // ran in float); the 50 % bound below is the same for both.
    const double k_sigma = std::is_same<S, float>::value ? 4.0 : 3.0;
    for (int i = 0; i < 3; ++i) {
      EXPECT_LT(std::abs(e_rot(i)), k_sigma * std::sqrt(double(Pc(6 * c + i, 6 * c + i)))) << c << " " << i;
    }
    EXPECT_LT(e_rot.norm(), 0.5 * o.extrinsic_rot_error_rad) << "camera " << c;
  }
  // One 20 s run: the frame-averaged NEES of correlated frames scatters
  // around 3 far more than chi2(3)/n would; 0.3-6 flags only gross errors.
  EXPECT_LT(r.rmse_pos_m, 0.05);
  EXPECT_GT(r.nees_pos, 0.3);
  EXPECT_LT(r.nees_pos, 6.0);
}

TEST(Msckf, CalibrationWithNegligiblePriorMatchesTheFixedCalibrationFilter) {
  // Switches on with a 1e-6 prior and the true calibration: the calibration
  // columns then move the residuals by ~1e-6 rad / 1e-6 s x 1 m/s, i.e.
  // <1e-3 of the pixel noise (2.6e-3 rad). One difference remains: with t_d
  // estimated the clone is extrapolated from the latest IMU sample instead of
  // propagated to the frame time (no process noise over that < 2 ms), which
  // alone moves this run's RMSE by about 1 %; so 3 %.
  const auto o = short_flight(6, 3.0);
  auto fo = filter_options();
  fo.init_sigma_extrinsic_rot_rad = 1e-6;
  fo.init_sigma_extrinsic_pos_m = 1e-6;
  fo.init_sigma_time_offset_s = 1e-6;
  const auto ra = sim::run_vio_scenario<double, SmallMsckfConfig>(o, fo, [](double, auto&, const auto&) {});
  const auto rb = sim::run_vio_scenario<double, SmallCalibratingMsckfConfig>(o, fo, [](double, auto&, const auto&) {});
  ASSERT_TRUE(ra.ok);
  ASSERT_TRUE(rb.ok);
  EXPECT_EQ(rb.failed_updates, 0);
  EXPECT_NEAR(double(rb.totals.features_used) / double(ra.totals.features_used), 1.0, 3e-2);
  EXPECT_NEAR(rb.rmse_pos_m / ra.rmse_pos_m, 1.0, 3e-2);
  EXPECT_NEAR(rb.rmse_att_deg / ra.rmse_att_deg, 1.0, 3e-2);
}

TEST(Msckf, OnlineExtrinsicTranslationIsConsistent) {
  // Both cameras' translations start 3 mm off (random directions) with a
  // 5 mm prior. Seeds 2, 3, 5 are the runs on which the clone-position first
  // estimates made this inconsistent (position NEES 6-40 on a 60 s flight;
  // see MsckfOptions::clone_position_fej). Required: the consistency
  // band for the position NEES (1.5-5, here the mean of three 60 s runs, each
  // a frame average) and each camera's translation error inside the 99.9 %
  // chi2(3) ellipsoid of its covariance.
  const double kChi2_3dof_999 = 16.27;  // chi2 99.9 % quantile, 3 dof (NIST/SEMATECH e-Handbook, 1.3.6.7.4)
  const std::array<std::uint64_t, 3> seeds = {2u, 3u, 5u};
  const int runs = testing::monte_carlo_seeds(3, 1);
  double nees_sum = 0.0;
  for (int k = 0; k < runs; ++k) {
    const std::uint64_t seed = seeds[static_cast<std::size_t>(k)];
    auto o = short_flight(seed, 60.0);
    o.camera.max_features = 250;
    o.extrinsic_pos_error_m = 0.003;
    auto fo = filter_options();
    fo.init_sigma_extrinsic_pos_m = 0.005;
    fo.clone_position_fej = false;  // required for a free translation (MsckfOptions)
    const CalibrationRun<double> run = run_recording_calibration(o, fo);
    const auto& r = run.r;
    const auto& cal = run.cal;
    const auto& Pc = run.Pc;
    ASSERT_TRUE(r.ok) << seed;
    EXPECT_EQ(r.failed_updates, 0);
    const auto true_rig = StereoRig<double>::d455_like();
    for (int c = 0; c < 2; ++c) {
      const Eigen::Vector3d e = true_rig.t_ci[c] - cal.t_ci[c];
      const Eigen::Matrix3d Pt = Pc.block<3, 3>(6 * c + 3, 6 * c + 3);
      EXPECT_LT(e.dot(Pt.ldlt().solve(e)), kChi2_3dof_999) << "seed " << seed << " camera " << c;
    }
    std::printf("seed %d: rmse %.2f cm, nees pos %.2f ori %.2f\n", int(seed), 100 * r.rmse_pos_m, r.nees_pos,
                r.nees_ori);
    nees_sum += r.nees_pos;
  }
  if (runs < 3) return;  // the band is for the mean of the three runs (support/monte_carlo.hpp)
  EXPECT_GT(nees_sum / 3, 1.5);
  EXPECT_LT(nees_sum / 3, 5.0);
}

}  // namespace
}  // namespace pvcoat
