// The MSCKF's interface: clone augmentation, the time-offset clone Jacobian,
// accuracy on a short flight in double and float, the two update forms,
// camera dropouts, allocation-freedom, bad input, the zero-velocity update.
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
#include "support/msckf_fixtures.hpp"
#include "support/msckf_test_filters.hpp"

namespace pvcoat {
namespace {

using namespace estimation;
using namespace testing::msckf;
using testing::near;
using Mat15 = Eigen::Matrix<double, 15, 15>;

TEST(Msckf, CloneAugmentationIsTheIdentityOnThePoseBlock) {
  // Numerical Jacobian of the clone function c(x) = (R_wb, p_w) in the error
  // convention: [I_6 0]; the filter's covariance after cloning must be J P J^T.
  sim::Random rng(1);
  const ImuState<double> x = random_state<double>(rng);
  Eigen::Matrix<double, 6, 15> J;
  const double h = 1e-6;
  for (int j = 0; j < 15; ++j) {
    Eigen::Matrix<double, 15, 1> d = Eigen::Matrix<double, 15, 1>::Zero();
    d(j) = h;
    const ImuState<double> xp = boxplus(x, d), xm = boxplus(x, -d);
    J.col(j).head<3>() = (so3::log(Eigen::Quaterniond(xp.q_wb * x.q_wb.conjugate())) -
                          so3::log(Eigen::Quaterniond(xm.q_wb * x.q_wb.conjugate()))) / (2 * h);
    J.col(j).tail<3>() = (xp.p_w - xm.p_w) / (2 * h);
  }
  auto f = std::make_unique<SmallFilter>();
  ASSERT_EQ(f->configure(filter_options()), Status::kOk);
  Mat15 A = Mat15::Random();
  const Mat15 P0 = A * A.transpose() * 1e-3 + Mat15::Identity() * 1e-4;
  ASSERT_EQ(f->initialize(0.0, x, P0), Status::kOk);
  ASSERT_EQ(f->propagate(0.002, Eigen::Vector3d(0.1, 0.2, 0.3), Eigen::Vector3d(0, 0, 9.81)), Status::kOk);
  ASSERT_EQ(f->propagate(0.004, Eigen::Vector3d(0.1, 0.2, 0.3), Eigen::Vector3d(0, 0, 9.81)), Status::kOk);
  ASSERT_EQ(f->update(0.004, nullptr, 0), Status::kOk);
  const auto& P = f->covariance();
  const Mat15 Pi = P.topLeftCorner<15, 15>();
  EXPECT_TRUE(near(P.block<6, 6>(15, 15), Eigen::Matrix<double, 6, 6>(J * Pi * J.transpose()), 1e-9));
  EXPECT_TRUE(near(P.block<6, 15>(15, 0), Eigen::Matrix<double, 6, 15>(J * Pi), 1e-9));
  EXPECT_EQ(f->num_clones(), 1);
}


TEST(Msckf, TimeOffsetCloneJacobianMatchesNumericalDerivative) {
  // The clone is the pose at IMU time t_cam + t_d. d(clone)/dt_d by central
  // differences of the filter's own clone over its initial t_d, against the
  // filter's covariance column P(clone, t_d) / P(t_d, t_d) (t_d starts
  // uncorrelated with the IMU state, so that column is the Jacobian). Frame
  // times after and before the last sample (both extrapolated from it).
  sim::Random rng(4);
  const ImuState<double> x = random_state<double>(rng);
  const Eigen::Vector3d w(0.4, -0.3, 0.8), a(0.5, -0.2, 9.9);
  for (const double t_cam : {0.0105, 0.0095}) {
    auto run = [&](double td, Eigen::Matrix<double, 6, 1>* col) {
      auto f = std::make_unique<CalibFilter>();
      auto o = filter_options();
      o.time_offset_s = td;
      EXPECT_EQ(f->configure(o), Status::kOk);
      EXPECT_EQ(f->initialize(0.0, x), Status::kOk);
      for (int i = 1; i <= 5; ++i) EXPECT_EQ(f->propagate(0.002 * i, w, a), Status::kOk);
      EXPECT_EQ(f->update(t_cam, nullptr, 0), Status::kOk);
      EXPECT_EQ(f->num_clones(), 1);
      if (col) {
        const auto& P = f->covariance();
        const int k = CalibFilter::kTimeOffsetCol;
        *col = P.block<6, 1>(CalibFilter::kCloneCol, k) / P(k, k);
        // the calibration block is where the accessor says
        EXPECT_EQ(f->calibration_covariance()(12, 12), P(k, k));
      }
      const int slot = [&] {
        for (int s = 0; s < CalibFilter::kClones; ++s) {
          if (f->clone(s).seq != 0) return s;
        }
        return 0;
      }();
      return std::make_pair(f->clone(slot).q_wb, f->clone(slot).p_w);
    };
    Eigen::Matrix<double, 6, 1> col;
    run(0.0, &col);
    const double h = 1e-5;
    const auto cp = run(h, nullptr), cm = run(-h, nullptr);
    Eigen::Matrix<double, 6, 1> num;
    num.head<3>() = so3::log(Eigen::Quaterniond(cp.first * cm.first.conjugate())) / (2 * h);
    num.tail<3>() = (cp.second - cm.second) / (2 * h);
    // Smooth in t_d with |d2/dt2| ~ |a|, |dw/dt| ~ 10: O(h^2) ~ 1e-9, rounding eps|p|/h ~ 1e-10.
    EXPECT_TRUE(near(col, num, 1e-7, 1e-7)) << "t_cam " << t_cam;
    EXPECT_GT(num.tail<3>().norm(), 0.5);  // the velocity column is really exercised
  }
}

TEST(Msckf, CalibrationBadInputIsRejectedAndLeavesStateUnchanged) {
  auto f = std::make_unique<CalibFilter>();
  auto bad = filter_options();
  bad.init_sigma_time_offset_s = 0.0;
  EXPECT_EQ(f->configure(bad), Status::kInvalidParameter);
  bad = filter_options();
  bad.init_sigma_extrinsic_pos_m = -1.0;
  EXPECT_EQ(f->configure(bad), Status::kInvalidParameter);
  bad = filter_options();
  bad.time_offset_s = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(f->configure(bad), Status::kNonFinite);
  ASSERT_EQ(f->configure(filter_options()), Status::kOk);
  ASSERT_EQ(f->initialize(0.0, ImuState<double>{}), Status::kOk);
  const Eigen::Vector3d g(0, 0, 9.81);
  for (int i = 1; i <= 50; ++i) ASSERT_EQ(f->propagate(0.002 * i, Eigen::Vector3d::Zero(), g), Status::kOk);
  const ImuState<double> x_before = f->imu_state();
  const CalibFilter::Covariance P_before = f->covariance();  // a copy: covariance() is a view
  // A frame more than kMaxCloneExtrapolation_s before the latest sample.
  EXPECT_EQ(f->update(0.1 - 0.06, nullptr, 0), Status::kOutOfOrder);
  EXPECT_EQ(f->num_clones(), 0);
  EXPECT_TRUE(near(f->covariance(), P_before, 0.0));
  EXPECT_TRUE(near(f->imu_state().p_w, x_before.p_w, 0.0));
  // Within the bound it is cloned (extrapolated); without the time-offset
  // switch the same frame is out of order, as before.
  EXPECT_EQ(f->update(0.1 - 0.004, nullptr, 0), Status::kOk);
  EXPECT_EQ(f->num_clones(), 1);
  auto plain = std::make_unique<SmallFilter>();
  ASSERT_EQ(plain->configure(filter_options()), Status::kOk);
  ASSERT_EQ(plain->initialize(0.0, ImuState<double>{}), Status::kOk);
  ASSERT_EQ(plain->propagate(0.002, Eigen::Vector3d::Zero(), g), Status::kOk);
  EXPECT_EQ(plain->update(0.001, nullptr, 0), Status::kOutOfOrder);
}

TEST(Msckf, ShortFlightIsAccurateInDoubleAndFloat) {
  const auto o = short_flight(3, 5.0);
  const auto rd = sim::run_vio_scenario<double, SmallMsckfConfig>(o, filter_options(), [](double, auto&, const auto&) {});
  MsckfOptions<float> of;
  of.rig = StereoRig<float>::d455_like();
  const auto rf = sim::run_vio_scenario<float, SmallMsckfConfig>(o, of, [](double, auto&, const auto&) {});
  ASSERT_TRUE(rd.ok);
  ASSERT_TRUE(rf.ok);
  // 5 s of stereo VIO from a 1 mm / 1 mrad start: centimetre level (the E5
  // requirement is 4.4 cm over 12 min); float within 2x of double.
  EXPECT_LT(rd.rmse_pos_m, 0.03);
  EXPECT_LT(rd.rmse_att_deg, 0.5);
  EXPECT_LT(rf.rmse_pos_m, std::max(0.03, 2 * rd.rmse_pos_m));
  EXPECT_LT(rf.rmse_att_deg, std::max(0.5, 2 * rd.rmse_att_deg));
  EXPECT_EQ(rd.failed_updates, 0);
  EXPECT_GT(rd.totals.features_used, 100);
}

TEST(Msckf, JosephAndSymmetricFormsAgree) {
  const auto o = short_flight(5, 2.0);
  auto a = filter_options(), b = filter_options();
  a.joseph_form = true;
  b.joseph_form = false;
  const auto ra = sim::run_vio_scenario<double, SmallMsckfConfig>(o, a, [](double, auto&, const auto&) {});
  const auto rb = sim::run_vio_scenario<double, SmallMsckfConfig>(o, b, [](double, auto&, const auto&) {});
  // Algebraically identical updates: only rounding differs.
  EXPECT_NEAR(ra.rmse_pos_m, rb.rmse_pos_m, 1e-6);
  EXPECT_NEAR(ra.nees_pos, rb.nees_pos, 1e-3 * ra.nees_pos);
}

TEST(Msckf, CameraDropoutGrowsCovarianceAndRecovers) {
  auto o = short_flight(9, 7.0);
  o.camera.dropout_start_s = 2.0;
  o.camera.dropout_end_s = 4.0;
  double tr_before = 0, tr_end_dropout = 0, tr_after = 0;
  double err_after = 0;
  const auto r = sim::run_vio_scenario<double, SmallMsckfConfig>(o, filter_options(), [&](double t, auto& f, const auto& truth) {
    const double tr = f.imu_covariance().template block<3, 3>(3, 3).trace();
    if (std::abs(t - 1.95) < 0.017) tr_before = tr;
    if (std::abs(t - 3.98) < 0.017) tr_end_dropout = tr;
    if (t > 6.9) {
      tr_after = tr;
      err_after = (truth.p_w - f.imu_state().p_w).norm();
    }
  });
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.failed_updates, 0);
  // IMU-only for 2 s: position variance grows (accelerometer noise alone adds
  // sigma_a^2 T^3 / 3 ~ 1e-5 m^2 per axis, the velocity uncertainty more).
  EXPECT_GT(tr_end_dropout, 3.0 * tr_before);
  // After 3 s of vision the drift stops: the variance no longer grows fast
  // and the error stays at the few-centimetre level.
  EXPECT_LT(tr_after, 2.0 * tr_end_dropout);
  EXPECT_LT(err_after, 0.10);
}

template <typename Filter>
void expect_no_allocations() {
  auto f = std::make_unique<Filter>();
  ASSERT_EQ(f->configure(filter_options()), Status::kOk);
  const auto traj = sim::square_flight();
  auto field = std::make_unique<sim::LandmarkField<4096>>();
  field->generate(sim::LandmarkField<4096>::Options{}, 1);
  auto cam = std::make_unique<sim::StereoFeatureSimulator<4096, 512>>(StereoRig<double>::d455_like(), *field,
                                                                     sim::StereoSimParams{}, 2);
  auto frame = std::make_unique<sim::StereoFeatureSimulator<4096, 512>::Frame>();
  const auto s0 = traj.sample(0.0);
  ImuState<double> x;
  x.q_wb = Eigen::Quaterniond(s0.R_wb);
  x.p_w = s0.p_w;
  x.v_w = s0.v_w;
  ASSERT_EQ(f->initialize(0.0, x), Status::kOk);
  sim::ImuSimulator imu(ImuNoise<double>{}, 500.0, 3);
  std::size_t allocs = 0;
  int used = 0, slam = 0;
  for (int i = 1; i <= 500; ++i) {
    const double t = i * 0.002;
    Eigen::Vector3d w, a;
    imu.measure(traj.sample(t), w, a);
    allocs += testing::allocations_in([&] { f->propagate(t, w, a); });
    if (i % 17 == 0) {
      const auto sc = traj.sample(t);
      cam->render(t, sc.R_wb, sc.p_w, *frame);
      MsckfFrameStats st;
      allocs += testing::allocations_in([&] { f->update(t, frame->obs.data(), frame->n, &st); });
      allocs += testing::allocations_in([&] { f->update_zero_velocity(10.0); });
      used += st.features_used;
      slam += st.slam_updates;
    }
  }
  EXPECT_EQ(allocs, 0u);
  EXPECT_GT(used, 50);  // the update path really ran
  if (Filter::kLandmarks > 0) {
    EXPECT_GT(slam, 20);  // and the landmark path
  }
}

TEST(Msckf, PropagateAndUpdateDoNotAllocate) {
  expect_no_allocations<DefaultMsckf<double>>();
  expect_no_allocations<CalibratingMsckf<double>>();
  expect_no_allocations<SlamFilter>();
}

#if defined(PVCOAT_TESTS_HAVE_E5_FILTER)
// E5's 40-landmark filter in a program that leaves Eigen's fixed-size limit
// at its default: the covariance alone is over it (msckf/storage.hpp).
TEST(Msckf, FortyLandmarkFilterNeedsNoRaisedEigenLimitAndDoesNotAllocate) {
  static_assert(sizeof(double) * LandmarkMsckf::kDim * LandmarkMsckf::kDim > EIGEN_STACK_ALLOCATION_LIMIT,
                "the case that needed the limit raised");
  expect_no_allocations<LandmarkMsckf>();
}
#endif

TEST(Msckf, PropagateRejectsStepsAndRatesOutsidePhysicalRangesAndStaysFinite) {
  // An outside probe's reproducers: a denormal first step (sigma^2 / dt =
  // inf), a gap of 1e53 s and a gyro sample of 1e157 rad/s each left the
  // covariance NaN for ever behind kOk. Each must be refused with the state
  // and covariance unchanged, and the filter must go on as if it had not been
  // called.
  auto f = std::make_unique<SmallFilter>();
  ASSERT_EQ(f->configure(filter_options()), Status::kOk);
  ASSERT_EQ(f->initialize(0.0, ImuState<double>{}), Status::kOk);
  const Eigen::Vector3d g(0, 0, 9.81);
  const SmallFilter::Covariance P0 = f->covariance();  // copies: covariance() is a view
  EXPECT_EQ(f->propagate(5e-324, Eigen::Vector3d::Zero(), g), Status::kOutOfRange);
  EXPECT_TRUE(near(f->covariance(), P0, 0.0));
  EXPECT_EQ(f->time_s(), 0.0);
  for (int i = 1; i <= 10; ++i) ASSERT_EQ(f->propagate(0.002 * i, Eigen::Vector3d::Zero(), g), Status::kOk);
  const SmallFilter::Covariance P1 = f->covariance();
  const ImuState<double> x1 = f->imu_state();
  EXPECT_EQ(f->propagate(1e53, Eigen::Vector3d::Zero(), g), Status::kOutOfRange);
  EXPECT_EQ(f->propagate(0.022, Eigen::Vector3d(1e157, 0, 0), g), Status::kOutOfRange);
  EXPECT_EQ(f->propagate(0.022, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 1e5)), Status::kOutOfRange);
  EXPECT_TRUE(near(f->covariance(), P1, 0.0));
  EXPECT_TRUE(near(f->imu_state().p_w, x1.p_w, 0.0));
  EXPECT_EQ(f->time_s(), 0.002 * 10);
  // The next valid sample is taken as if the refused ones had not come.
  auto ref = std::make_unique<SmallFilter>();
  ASSERT_EQ(ref->configure(filter_options()), Status::kOk);
  ASSERT_EQ(ref->initialize(0.0, ImuState<double>{}), Status::kOk);
  for (int i = 1; i <= 11; ++i) ASSERT_EQ(ref->propagate(0.002 * i, Eigen::Vector3d::Zero(), g), Status::kOk);
  ASSERT_EQ(f->propagate(0.022, Eigen::Vector3d::Zero(), g), Status::kOk);
  EXPECT_TRUE(near(f->covariance(), ref->covariance(), 0.0));
  EXPECT_TRUE(f->covariance().allFinite());
  // A sub-microsecond step (a camera frame just after an IMU sample splits
  // its interval) is physics, not a failure: taken, and the covariance stays
  // finite. 0.022 + 1e-10 is 1e-10 s after 0.022 to within the 3.5e-18 s
  // ulp of 0.022.
  ASSERT_EQ(f->propagate(0.022 + 1e-10, Eigen::Vector3d::Zero(), g), Status::kOk);
  EXPECT_EQ(f->time_s(), 0.022 + 1e-10);
  EXPECT_TRUE(f->covariance().allFinite());
}

TEST(Msckf, BadInputIsRejectedAndLeavesStateUnchanged) {
  auto f = std::make_unique<SmallFilter>();
  EXPECT_EQ(f->propagate(0.1, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()), Status::kNotInitialized);
  auto bad = filter_options();
  bad.sigma_pixel_px = -1;
  EXPECT_EQ(f->configure(bad), Status::kInvalidParameter);
  ASSERT_EQ(f->configure(filter_options()), Status::kOk);
  bad = filter_options();
  bad.keyframe_min_translation_m = -0.1;
  EXPECT_EQ(f->configure(bad), Status::kInvalidParameter);
  bad.keyframe_min_translation_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(f->configure(bad), Status::kNonFinite);
  bad = filter_options();
  bad.landmark_max_linearity_index = -0.1;
  EXPECT_EQ(f->configure(bad), Status::kInvalidParameter);
  bad.landmark_max_linearity_index = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(f->configure(bad), Status::kNonFinite);
  bad = filter_options();
  bad.keyframe_recent_clones = 0;
  EXPECT_EQ(f->configure(bad), Status::kInvalidParameter);
  bad.keyframe_recent_clones = 5;  // 6 clones: at most 4 recent ones leave room for keyframes
  bad.keyframe_min_rotation_rad = 0.1;
  EXPECT_EQ(f->configure(bad), Status::kInvalidParameter);
  bad.keyframe_recent_clones = 4;
  ASSERT_EQ(f->configure(bad), Status::kOk);
  ASSERT_EQ(f->configure(filter_options()), Status::kOk);
  EXPECT_EQ(f->options().keyframe_min_rotation_rad, 0.0);
  // a covariance that is not PD / not symmetric
  Mat15 P = Mat15::Identity();
  P(3, 3) = -1;
  EXPECT_EQ(f->initialize(0.0, ImuState<double>{}, P), Status::kInvalidParameter);
  P = Mat15::Identity();
  P(0, 1) = 0.5;
  EXPECT_EQ(f->initialize(0.0, ImuState<double>{}, P), Status::kInvalidParameter);
  ASSERT_EQ(f->initialize(0.0, ImuState<double>{}), Status::kOk);
  const Eigen::Vector3d g(0, 0, 9.81);
  ASSERT_EQ(f->propagate(0.002, Eigen::Vector3d::Zero(), g), Status::kOk);
  const ImuState<double> x_before = f->imu_state();
  const Mat15 P_before = f->imu_covariance();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(f->propagate(0.004, Eigen::Vector3d(nan, 0, 0), g), Status::kNonFinite);
  EXPECT_EQ(f->propagate(0.004, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, std::numeric_limits<double>::infinity())), Status::kNonFinite);
  EXPECT_EQ(f->propagate(0.002, Eigen::Vector3d::Zero(), g), Status::kOutOfOrder);  // duplicate
  EXPECT_EQ(f->propagate(0.001, Eigen::Vector3d::Zero(), g), Status::kOutOfOrder);  // backwards
  EXPECT_EQ(f->propagate(nan, Eigen::Vector3d::Zero(), g), Status::kNonFinite);
  FeatureObservation<double> obs[2];
  obs[0] = {1u, 0, 100.0, 100.0};
  obs[1] = {1u, 1, nan, 100.0};
  EXPECT_EQ(f->update(0.002, obs, 2), Status::kNonFinite);
  obs[1] = {1u, 2, 90.0, 100.0};
  EXPECT_EQ(f->update(0.002, obs, 2), Status::kInvalidParameter);
  EXPECT_EQ(f->update(0.001, obs, 1), Status::kOutOfOrder);
  EXPECT_EQ(f->update_zero_velocity(-1.0), Status::kInvalidParameter);
  EXPECT_EQ(f->num_clones(), 0);
  EXPECT_EQ(f->time_s(), 0.002);
  EXPECT_TRUE(near(f->imu_covariance(), P_before, 0.0));
  EXPECT_TRUE(near(f->imu_state().p_w, x_before.p_w, 0.0));
  EXPECT_TRUE(near(f->imu_state().q_wb.coeffs(), x_before.q_wb.coeffs(), 0.0));
  // A track seen once and lost is not used (one observation constrains nothing);
  // a pixel outside the image is skipped.
  FeatureObservation<double> one[2] = {{5u, 0, 320.0, 240.0}, {6u, 0, -5.0, 240.0}};
  MsckfFrameStats st;
  ASSERT_EQ(f->update(0.002, one, 2, &st), Status::kOk);
  EXPECT_EQ(st.observations_rejected, 1);
  EXPECT_EQ(st.observations_outside, 1);
  ASSERT_EQ(f->propagate(0.004, Eigen::Vector3d::Zero(), g), Status::kOk);
  ASSERT_EQ(f->update(0.004, nullptr, 0, &st), Status::kOk);
  EXPECT_EQ(st.candidates, 0);
  EXPECT_EQ(st.tracks_single_view, 1);  // counted, not silently dropped
  EXPECT_EQ(f->num_tracks(), 0);
  EXPECT_TRUE(all_finite(f->covariance()));
}

// Every observation the filter does not store is counted once, by reason, and
// every candidate it leaves out for the per-update budget too (issue: nothing
// dropped without a count). A frame of more new ids than kTracks, with
// duplicates, points outside the image and ids near the 32-bit limit.
TEST(Msckf, DroppedObservationsAndCandidatesAreCountedByReason) {
  auto f = std::make_unique<SmallFilter>();
  ASSERT_EQ(f->configure(filter_options()), Status::kOk);
  ASSERT_EQ(f->initialize(0.0, ImuState<double>{}), Status::kOk);
  constexpr int kTracks = pvcoat::testing::SmallMsckfConfig::kTracks;
  constexpr int kBudget = pvcoat::testing::SmallMsckfConfig::kFeaturesPerUpdate;
  constexpr int kNew = kTracks + 44, kDup = 10, kOutside = 3;
  std::vector<FeatureObservation<double>> obs;
  for (int i = 0; i < kNew; ++i) {  // a 20 x 15 grid inside the 640 x 480 image
    const std::uint32_t id = i % 2 == 0 ? std::uint32_t(i) : 0xFFFFFFFFu - std::uint32_t(i);
    obs.push_back({id, 0, 20.0 + 30.0 * (i % 20), 20.0 + 30.0 * (i / 20)});
  }
  for (int i = 0; i < kDup; ++i) obs.push_back(obs[std::size_t(i)]);  // (id, camera) again
  for (int i = 0; i < kOutside; ++i) obs.push_back({std::uint32_t(100000 + i), 1, -1.0 - i, 10.0});
  const Eigen::Vector3d g(0, 0, 9.81);
  MsckfFrameStats st;
  ASSERT_EQ(f->propagate(0.002, Eigen::Vector3d::Zero(), g), Status::kOk);
  ASSERT_EQ(f->update(0.002, obs.data(), int(obs.size()), &st), Status::kOk);
  EXPECT_EQ(st.observations_outside, kOutside);
  EXPECT_EQ(st.observations_duplicate, kDup);  // the first ten ids were stored: their repeats are duplicates
  EXPECT_EQ(st.observations_over_capacity, kNew - kTracks);
  EXPECT_EQ(st.observations_rejected, st.observations_outside + st.observations_duplicate + st.observations_over_capacity);
  EXPECT_EQ(f->num_tracks(), kTracks);
  // The stored tracks seen again, then lost together: kTracks candidates of
  // two views each, of which the update uses at most kBudget.
  ASSERT_EQ(f->propagate(0.004, Eigen::Vector3d::Zero(), g), Status::kOk);
  ASSERT_EQ(f->update(0.004, obs.data(), kNew, &st), Status::kOk);
  EXPECT_EQ(st.observations_over_capacity, kNew - kTracks);
  ASSERT_EQ(f->propagate(0.006, Eigen::Vector3d::Zero(), g), Status::kOk);
  ASSERT_EQ(f->update(0.006, nullptr, 0, &st), Status::kOk);
  EXPECT_EQ(st.candidates, kTracks);
  EXPECT_EQ(st.candidates_over_budget, kTracks - kBudget);
  EXPECT_EQ(st.tracks_single_view, 0);
  EXPECT_EQ(f->num_tracks(), 0);
  EXPECT_TRUE(all_finite(f->covariance()));
}

TEST(Msckf, PropagationThatWouldOverflowIsRefusedWithNothingChanged) {
  // fuzz_msckf's reproducer: initialize() takes any finite PD covariance, and
  // a sample inside check_imu_step's ranges then overflowed it: with P = 1e302
  // I and a = 1e4 m/s^2 for 1 s, P_vv gains |a dt|^2 P_thth = 1e310 (inf)
  // and propagate() returned kOk. It must be refused, nothing changed, and an
  // ordinary sample must still be taken.
  auto f = std::make_unique<SmallFilter>();
  ASSERT_EQ(f->configure(filter_options()), Status::kOk);
  ASSERT_EQ(f->initialize(0.0, ImuState<double>{}, Mat15(Mat15::Identity() * 1e302)), Status::kOk);
  const SmallFilter::Covariance P0 = f->covariance();  // a copy: covariance() is a view
  EXPECT_EQ(f->propagate(1.0, Eigen::Vector3d::Zero(), Eigen::Vector3d(1e4, 0, 0)), Status::kNonFinite);
  EXPECT_TRUE(near(f->covariance(), P0, 0.0));
  EXPECT_EQ(f->time_s(), 0.0);
  EXPECT_TRUE(near(f->imu_state().v_w, Eigen::Vector3d::Zero(), 0.0));
  ASSERT_EQ(f->propagate(0.002, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 9.81)), Status::kOk);
  EXPECT_TRUE(f->covariance().allFinite());
  EXPECT_EQ(f->time_s(), 0.002);
}

TEST(Msckf, CorrectionThatWouldLeaveTheStateNonFiniteIsRefused) {
  // fuzz_msckf's reproducer: initialize() takes any finite state, so a
  // zero-velocity update at v_w = 1e300 m/s with the attitude correlated to
  // the velocity (P_theta_x,v_x = 0.5) has the finite correction dtheta_x =
  // -0.5 / (1 + sigma^2) 1e300 rad, whose exp (a squared angle of inf) is NaN:
  // the attitude became NaN behind kOk. Refused with nothing changed.
  Mat15 P = Mat15::Identity();
  P(0, 6) = P(6, 0) = 0.5;
  ImuState<double> x;
  x.v_w = Eigen::Vector3d(1e300, 0, 0);
  auto f = std::make_unique<SmallFilter>();
  ASSERT_EQ(f->configure(filter_options()), Status::kOk);
  ASSERT_EQ(f->initialize(0.0, x, P), Status::kOk);
  EXPECT_EQ(f->update_zero_velocity(0.1), Status::kDegenerate);
  EXPECT_TRUE(near(f->imu_covariance(), P, 0.0));
  EXPECT_TRUE(near(f->imu_state().q_wb.coeffs(), x.q_wb.coeffs(), 0.0));
  EXPECT_TRUE(near(f->imu_state().v_w, x.v_w, 0.0));
  // The same update at 1 m/s is taken: v_x <- v_x sigma^2 / (P_vv + sigma^2).
  x.v_w = Eigen::Vector3d(1, 0, 0);
  ASSERT_EQ(f->initialize(0.0, x, P), Status::kOk);
  ASSERT_EQ(f->update_zero_velocity(0.1), Status::kOk);
  EXPECT_NEAR(f->imu_state().v_w.x(), 0.01 / 1.01, 1e-12);
}

TEST(Msckf, InitialCovarianceIsKeptAsItsSymmetricPart) {
  // fuzz_msckf's reproducer: initialize() accepts an IMU covariance that is
  // symmetric to within 1e-6 (1 + max |P|), rounding of the caller's
  // arithmetic, and stored it as given, so the filter's covariance was not
  // symmetric, as a covariance E[e e^T] is, and stayed so in the blocks the
  // filter only mirrors. It must keep (P + P^T) / 2.
  Mat15 A = Mat15::Random();
  Mat15 P = A * A.transpose() * 1e-2 + Mat15::Identity() * 1e-3;
  P(0, 1) += 1e-8;
  P(7, 2) -= 3e-9;
  auto f = std::make_unique<SmallFilter>();
  ASSERT_EQ(f->configure(filter_options()), Status::kOk);
  ASSERT_EQ(f->initialize(0.0, ImuState<double>{}, P), Status::kOk);
  const Mat15 Pi = f->imu_covariance();
  EXPECT_TRUE(near(Pi, Mat15(Pi.transpose()), 0.0));
  EXPECT_TRUE(near(Pi, Mat15(0.5 * (P + P.transpose())), 1e-15));
  const Eigen::Vector3d g(0, 0, 9.81);
  ASSERT_EQ(f->propagate(0.002, Eigen::Vector3d(0.1, 0.2, 0.3), g), Status::kOk);
  ASSERT_EQ(f->update(0.002, nullptr, 0), Status::kOk);
  const SmallFilter::Covariance C = f->covariance();
  EXPECT_TRUE(near(C, SmallFilter::Covariance(C.transpose()), 0.0));
}

TEST(Msckf, FrameLongAfterTheLastImuSampleIsRefusedAndAShorterGapIsPropagation) {
  // fuzz_msckf's reproducer: a frame 1e300 s after the last IMU sample was
  // bridged with one unchecked step of 1e300 s, so update() returned kOk with
  // a NaN covariance. The gap must meet propagate()'s ranges (an IMU silent
  // for more than 1 s has failed): refused with nothing changed. A gap inside
  // them is the held sample's propagation, the same as the propagate() of
  // that sample at the frame time.
  const Eigen::Vector3d w(0.1, -0.2, 0.05), g(0.3, 0, 9.81);
  auto f = std::make_unique<SmallFilter>();
  auto ref = std::make_unique<SmallFilter>();
  for (SmallFilter* p : {f.get(), ref.get()}) {
    ASSERT_EQ(p->configure(filter_options()), Status::kOk);
    ASSERT_EQ(p->initialize(0.0, ImuState<double>{}), Status::kOk);
    for (int i = 1; i <= 10; ++i) ASSERT_EQ(p->propagate(0.002 * i, w, g), Status::kOk);
  }
  const SmallFilter::Covariance P0 = f->covariance();  // a copy: covariance() is a view
  const ImuState<double> x0 = f->imu_state();
  EXPECT_EQ(f->update(1e300, nullptr, 0), Status::kOutOfRange);
  EXPECT_EQ(f->update(0.02 + 1.5, nullptr, 0), Status::kOutOfRange);
  EXPECT_TRUE(near(f->covariance(), P0, 0.0));
  EXPECT_TRUE(near(f->imu_state().p_w, x0.p_w, 0.0));
  EXPECT_EQ(f->time_s(), 0.02);
  EXPECT_EQ(f->num_clones(), 0);
  ASSERT_EQ(ref->propagate(0.52, w, g), Status::kOk);
  ASSERT_EQ(f->update(0.52, nullptr, 0), Status::kOk);
  EXPECT_EQ(f->num_clones(), 1);
  EXPECT_EQ(f->time_s(), 0.52);
  EXPECT_TRUE(near(f->imu_covariance(), ref->imu_covariance(), 1e-15));
  EXPECT_TRUE(near(f->imu_state().p_w, ref->imu_state().p_w, 1e-15));
  EXPECT_TRUE(f->covariance().allFinite());
}

TEST(Msckf, ZeroVelocityUpdatePullsVelocityToZero) {
  auto f = std::make_unique<SmallFilter>();
  ASSERT_EQ(f->configure(filter_options()), Status::kOk);
  ImuState<double> x;
  x.v_w = Eigen::Vector3d(0.05, -0.03, 0.02);  // 1 sigma of the default 0.05 m/s
  ASSERT_EQ(f->initialize(0.0, x), Status::kOk);
  const double var0 = f->imu_covariance()(6, 6);
  ASSERT_EQ(f->update_zero_velocity(0.005), Status::kOk);
  // scalar Kalman: v+ = v sigma_z^2 / (sigma_v^2 + sigma_z^2) = v / 101
  EXPECT_NEAR(f->imu_state().v_w.x(), 0.05 / 101.0, 1e-9);
  EXPECT_NEAR(f->imu_covariance()(6, 6), var0 * 0.005 * 0.005 / (var0 + 0.005 * 0.005), 1e-12);
}

TEST(Msckf, PositionVarianceIsTheImuBlocksPositionDiagonalAfterPropagation) {
  // The health check's accessor reads the covariance without copying the IMU
  // block: it must be that block's position diagonal, the same doubles.
  auto f = std::make_unique<SmallFilter>();
  ASSERT_EQ(f->configure(filter_options()), Status::kOk);
  ASSERT_EQ(f->initialize(0.0, ImuState<double>{}), Status::kOk);
  const Eigen::Vector3d w(0.2, -0.1, 0.3), a(0.4, 0.1, 9.9);
  for (int i = 1; i <= 100; ++i) ASSERT_EQ(f->propagate(0.002 * i, w, a), Status::kOk);
  const Eigen::Vector3d from_block = f->imu_covariance().block<3, 3>(layout::kPos, layout::kPos).diagonal();
  EXPECT_EQ(f->position_variance_m2(), from_block);
  EXPECT_GT(from_block.minCoeff(), 0.0);
}

}  // namespace
}  // namespace pvcoat
