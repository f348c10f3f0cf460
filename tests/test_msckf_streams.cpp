// The MSCKF on the stream kinds of other VIO simulators
// (sim/stereo_feature_simulator.hpp): each camera reports the first N points
// of a finite map it sees, and a point's id returns after every gap.
#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <map>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "pvcoat/estimation.hpp"
#include "pvcoat/sim.hpp"
#include "support/monte_carlo.hpp"
#include "support/msckf_fixtures.hpp"

namespace pvcoat {
namespace {

using estimation::StereoRig;
using Field = sim::LandmarkField<4096>;
using Camera = sim::StereoFeatureSimulator<4096, 512>;

sim::StereoSimParams first_visible(sim::FeatureIds ids, int max_features) {
  sim::StereoSimParams p;
  p.selection = sim::FeatureSelection::kFirstVisible;
  p.ids = ids;
  p.max_features = max_features;
  p.track_loss_prob = 0.0;
  return p;
}

TEST(StereoFeatureSimulator, FirstVisibleReportsTheFirstPointsOfTheMapEachCameraSees) {
  // Noise-free, so the reported set is exactly the selection rule's: per
  // camera, in map order, the first N points in front of it (depth within
  // the simulator's range) whose projection lies in the image.
  auto field = std::make_unique<Field>();
  field->generate(Field::Options{}, 3);
  const auto rig = StereoRig<double>::d455_like();
  auto p = first_visible(sim::FeatureIds::kPerLandmark, 40);
  p.sigma_pixel_px = 0.0;
  Camera cam(rig, *field, p, 1);
  auto frame = std::make_unique<Camera::Frame>();
  const auto traj = sim::square_flight();
  int frames_with_both_full = 0;
  for (double t : {0.5, 2.0, 7.3, 13.1}) {
    const auto s = traj.sample(t);
    cam.render(t, s.R_wb, s.p_w, *frame);
    for (int c = 0; c < 2; ++c) {
      std::vector<std::uint64_t> expected, reported;
      for (int i = 0; i < field->size() && int(expected.size()) < p.max_features; ++i) {
        const Eigen::Vector3d p_c = rig.R_ci[c] * (s.R_wb.transpose() * (field->point(i) - s.p_w)) + rig.t_ci[c];
        Eigen::Vector2d uv;
        if (p_c.z() > p.min_depth_m && p_c.z() < p.max_depth_m && rig.cam[c].project(p_c, uv) == Status::kOk &&
            rig.cam[c].in_image(uv)) {
          expected.push_back(std::uint64_t(i) + 1);
        }
      }
      for (int j = 0; j < frame->n; ++j) {
        if (frame->obs[std::size_t(j)].cam == c) reported.push_back(frame->obs[std::size_t(j)].id);
      }
      EXPECT_EQ(reported, expected) << "t = " << t << " cam " << c;
      frames_with_both_full += int(expected.size()) == p.max_features ? 1 : 0;
    }
  }
  EXPECT_EQ(frames_with_both_full, 8);  // the cap binds in every view checked
}

/// Counts ids seen again after at least one frame without them.
struct ReturnCounter {
  std::map<std::uint64_t, int> last_frame;
  int returns = 0;
  void see(std::uint64_t id, int frame) {
    const auto it = last_frame.find(id);
    if (it != last_frame.end() && it->second < frame - 1) ++returns;
    last_frame[id] = frame;
  }
};

TEST(StereoFeatureSimulator, PerLandmarkIdsReturnAfterGapsOnTheSamePixelsAsFreshIds) {
  // The id rule draws no random numbers: the two labellings of a seed are the
  // same stream, observation for observation, and differ only in their ids.
  auto field = std::make_unique<Field>();
  field->generate(Field::Options{}, 5);
  const auto rig = StereoRig<double>::d455_like();
  Camera per_landmark(rig, *field, first_visible(sim::FeatureIds::kPerLandmark, 100), 7);
  Camera per_appearance(rig, *field, first_visible(sim::FeatureIds::kPerAppearance, 100), 7);
  auto a = std::make_unique<Camera::Frame>();
  auto b = std::make_unique<Camera::Frame>();
  const auto traj = sim::walking_loop();
  ReturnCounter ra, rb;
  int mismatched = 0;
  for (int k = 0; k < 30 * 20; ++k) {
    const double t = k / 30.0;
    const auto s = traj.sample(t);
    per_landmark.render(t, s.R_wb, s.p_w, *a);
    per_appearance.render(t, s.R_wb, s.p_w, *b);
    ASSERT_EQ(a->n, b->n);
    for (int j = 0; j < a->n; ++j) {
      const auto& oa = a->obs[std::size_t(j)];
      const auto& ob = b->obs[std::size_t(j)];
      Eigen::Vector3d pa, pb;
      ASSERT_TRUE(per_landmark.landmark_position(oa.id, pa));
      ASSERT_TRUE(per_appearance.landmark_position(ob.id, pb));
      const bool same = oa.cam == ob.cam && exactly_equal(oa.u, ob.u) && exactly_equal(oa.v, ob.v) &&
                        exactly_equal(pa.x(), pb.x()) && exactly_equal(pa.y(), pb.y()) &&
                        exactly_equal(pa.z(), pb.z());
      mismatched += same ? 0 : 1;
      ra.see(oa.id, k);
      rb.see(ob.id, k);
    }
  }
  EXPECT_EQ(mismatched, 0);
  EXPECT_EQ(rb.returns, 0);
  EXPECT_GT(ra.returns, 200);  // most of a lap turns the rig past the same walls again
  std::printf("20 s walk, 100 points per camera: %d returns of an id after a gap\n", ra.returns);
}

/// `seed`'s flight (even: the E5 square, odd: a walk) as the other simulator
/// writes it: first 250 visible per camera, no random track loss.
sim::VioScenarioOptions other_sim_stream(std::uint64_t seed, sim::FeatureIds ids, double duration_s) {
  sim::VioScenarioOptions o;
  o.trajectory = seed % 2 == 0 ? sim::square_flight(3.0, 1.2, 30.0) : sim::walking_loop();
  o.duration_s = duration_s;
  o.seed = seed;
  o.camera = first_visible(ids, 250);
  return o;
}

TEST(Msckf, ReturningIdsGiveTheSameEstimateAsFreshIds) {
  // The filter starts a new track for an id that returns after a gap
  // (estimation/msckf/tracks.hpp), so it sees the same tracks whichever the
  // labelling: same arithmetic, same estimate. A filter that bridged the gap
  // would join views of a point taken seconds apart through a track whose
  // clones are gone, and differ from the first return on.
  for (std::uint64_t seed : {2u, 3u}) {
    const auto fo = testing::msckf::filter_options();
    const auto noop = [](double, auto&, const auto&) {};
    const auto ra = sim::run_vio_scenario<double>(other_sim_stream(seed, sim::FeatureIds::kPerLandmark, 8.0), fo, noop);
    const auto rb = sim::run_vio_scenario<double>(other_sim_stream(seed, sim::FeatureIds::kPerAppearance, 8.0), fo, noop);
    ASSERT_TRUE(ra.ok && rb.ok);
    EXPECT_EQ(ra.failed_updates, 0);
    EXPECT_EQ(ra.totals.features_used, rb.totals.features_used);
    EXPECT_DOUBLE_EQ(ra.rmse_pos_m, rb.rmse_pos_m);
    EXPECT_DOUBLE_EQ(ra.rmse_att_deg, rb.rmse_att_deg);
    EXPECT_DOUBLE_EQ(ra.nees_ori, rb.nees_ori);
  }
}

TEST(Msckf, DefaultFilterIsConsistentOnOtherSimulatorsStreamsOverTwentySeeds) {
  // The configuration (the default filter: 11 clones, 40 features per
  // update) on 250 first-visible points per camera with returning ids, ten
  // square flights and ten walks. Consistent: the run-averaged 3-DoF NEES is
  // chi2(3N)/N per frame; for N = 20 the 99 % interval is
  // [chi2_0.005(60), chi2_0.995(60)] / 20 = [35.53, 91.95] / 20 = [1.78, 4.60].
  // As in test_msckf_consistency.cpp, the time average is held to these
  // per-frame bounds. Under the sanitizers: 2 seeds, each run's NEES below
  // the per-frame 99.5 % point of chi2(3), 12.8, a bound a consistent run's
  // time average cannot reach.
  const int n = testing::monte_carlo_seeds(20, 2);
  const double duration_s = 10.0;
  double np = 0.0, no = 0.0, mse_p = 0.0;
  long used = 0;
  for (int s = 0; s < n; ++s) {
    const auto r = sim::run_vio_scenario<double>(
        other_sim_stream(std::uint64_t(400 + s), sim::FeatureIds::kPerLandmark, duration_s),
        testing::msckf::filter_options(), [](double, auto&, const auto&) {});
    ASSERT_TRUE(r.ok) << "seed " << 400 + s;
    EXPECT_EQ(r.failed_updates, 0);
    EXPECT_LT(r.nees_pos, 12.8);
    EXPECT_LT(r.nees_ori, 12.8);
    np += r.nees_pos / n;
    no += r.nees_ori / n;
    mse_p += r.rmse_pos_m * r.rmse_pos_m / n;
    used += r.totals.features_used;
  }
  std::printf("%d runs of %.0f s: NEES pos %.2f ori %.2f, position RMSE %.4f m, %ld features used\n", n, duration_s,
              np, no, std::sqrt(mse_p), used);
  if (testing::kFewerSeeds) return;
  EXPECT_GT(np, 1.78);
  EXPECT_LT(np, 4.60);
  EXPECT_GT(no, 1.78);
  EXPECT_LT(no, 4.60);
}

}  // namespace
}  // namespace pvcoat
