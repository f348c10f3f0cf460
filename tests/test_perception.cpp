// Tests of pvcoat/perception: RANSAC plane fit against a known plane with
// noise and outliers, the caliper rectangle against a brute-force rotation
// search, corners of known rectangles, multi-view fusion (weights, gating,
// restart, convergence), the whole estimator on simulated depth frames, bad
// input and allocations.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "pvcoat/perception.hpp"
#include "pvcoat/sim/depth_camera.hpp"
#include "pvcoat/sim/random.hpp"
#include "support/constants.hpp"
#include "support/alloc_counter.hpp"
#include "support/eigen_compare.hpp"

namespace {

using pvcoat::Status;
using pvcoat::Vector2;
using pvcoat::Vector3;
using pvcoat::perception::CameraPose;
using pvcoat::perception::PanelCornerOptions;
using pvcoat::perception::PanelCorners;
using pvcoat::perception::PanelFusion;
using pvcoat::perception::PlaneEstimate;
using pvcoat::perception::RansacOptions;
using pvcoat::perception::RansacPlaneFitter;
using pvcoat::perception::Rectangle2;
using pvcoat::testing::allocations_in;
using pvcoat::testing::near;
using pvcoat::testing::kPiD;

template <typename S>
class PerceptionTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(PerceptionTest, Scalars, );

/// A rectangle in 3-D: centre, in-plane unit axes a (long) and b, sides.
struct Rect3 {
  Eigen::Vector3d centre, a, b, n;
  double length, width;
  std::array<Eigen::Vector3d, 4> corners() const {
    return {centre - 0.5 * length * a - 0.5 * width * b, centre + 0.5 * length * a - 0.5 * width * b,
            centre + 0.5 * length * a + 0.5 * width * b, centre - 0.5 * length * a + 0.5 * width * b};
  }
};

/// Long axis at `yaw` in the horizontal, then the panel tilted by `tilt` about
/// the long axis (as a panel on a rack): n stays up, (a, b, n) right-handed.
Rect3 make_rect(const Eigen::Vector3d& centre, double length, double width, double yaw, double tilt) {
  Rect3 r;
  r.centre = centre;
  r.length = length;
  r.width = width;
  r.a = Eigen::Vector3d(std::cos(yaw), std::sin(yaw), 0.0);
  const Eigen::Vector3d b0(-std::sin(yaw), std::cos(yaw), 0.0);
  r.b = std::cos(tilt) * b0 + std::sin(tilt) * Eigen::Vector3d::UnitZ();
  r.n = r.a.cross(r.b);
  return r;
}

// ---------------------------------------------------------------------------
// RANSAC

TYPED_TEST(PerceptionTest, RansacRecoversAKnownPlaneThroughNoiseAndOutliers) {
  using S = TypeParam;
  pvcoat::sim::Random rng(11);
  const double sigma = 0.005;
  for (int trial = 0; trial < 5; ++trial) {
    const Rect3 r = make_rect(Eigen::Vector3d(1.0, -0.5, 0.8), 2.3, 1.1, 0.3 * trial, 0.2 + 0.03 * trial);
    const int n_in = 600, n_out = 300;  // a third of the cloud is clutter
    std::vector<Vector3<S>> pts;
    for (int i = 0; i < n_in; ++i) {
      const Eigen::Vector2d st = rng.uniform_vector<2>(-0.5, 0.5);
      const double e = rng.normal() * sigma;
      pts.push_back((r.centre + st(0) * r.length * r.a + st(1) * r.width * r.b + e * r.n).cast<S>());
    }
    const double t = 3.0 * sigma;
    int clutter_in_band = 0;
    for (int i = 0; i < n_out; ++i) {
      const Eigen::Vector3d p = r.centre + rng.uniform_vector<3>(-1.5, 1.5);
      clutter_in_band += std::abs(r.n.dot(p - r.centre)) < t ? 1 : 0;
      pts.push_back(p.cast<S>());
    }
    auto fitter = std::make_unique<RansacPlaneFitter<S, 1024>>(static_cast<std::uint64_t>(trial + 1));
    ASSERT_EQ(fitter->set_points(pts.data(), static_cast<int>(pts.size())), Status::kOk);
    RansacOptions<S> opt;
    opt.inlier_threshold_m = S(t);
    PlaneEstimate<S> est;
    ASSERT_EQ(fitter->fit(opt, est), Status::kOk);
    // Least squares on n points spread uniformly over the short side w: the
    // slope's standard deviation is sigma / (sqrt(n) w / sqrt(12)); 6 of
    // those bound the normal's angle; the offset's is sigma / sqrt(n). The
    // few clutter points inside the band add at most clutter_in_band / n * t.
    const double ang_sd = sigma / (std::sqrt(double(n_in)) * 1.1 / std::sqrt(12.0));
    const Eigen::Vector3d nh = est.plane.normal_w.template cast<double>();
    EXPECT_LT(std::acos(std::min(1.0, nh.dot(r.n))), 6.0 * ang_sd + 1e-4) << "trial " << trial;
    const double off_err = std::abs(static_cast<double>(est.plane.offset_m) - r.n.dot(r.centre));
    // The offset at the origin picks up the angle error times the centre's distance.
    EXPECT_LT(off_err, 6.0 * sigma / std::sqrt(double(n_in)) + 6.0 * ang_sd * r.centre.norm() +
                           double(clutter_in_band) / n_in * t + 1e-4);
    // 3-sigma band keeps 99.73 % of the true points (binomial sd ~ 1.3 points).
    EXPECT_GE(est.inlier_count, static_cast<int>(0.9973 * n_in) - 8);
    EXPECT_LE(est.inlier_count, n_in + clutter_in_band + 2);
    // RMS of a normal truncated at 3 sigma is 0.986 sigma.
    EXPECT_NEAR(static_cast<double>(est.rms_m), 0.986 * sigma, 0.1 * sigma);
    // Inliers first: every reported inlier is within the threshold of the plane.
    for (int i = 0; i < est.inlier_count; ++i) {
      EXPECT_LT(std::abs(static_cast<double>(est.plane.signed_distance_m(fitter->point_w(i)))), t);
    }
  }
}

TYPED_TEST(PerceptionTest, RansacIsDeterministicGivenTheSeedAndTakesCameraFramePoints) {
  using S = TypeParam;
  pvcoat::sim::Random rng(3);
  const Rect3 r = make_rect(Eigen::Vector3d(0.0, 0.0, 1.0), 2.0, 1.0, 0.4, 0.21);
  // A camera 2 m above, pitched: world points mapped into its frame.
  CameraPose<S> T;
  T.R_wc = (Eigen::AngleAxis<S>(S(0.3), Vector3<S>::UnitZ()) *
            Eigen::AngleAxis<S>(S(2.8), Vector3<S>::UnitX())).toRotationMatrix();
  T.p_wc = Vector3<S>(S(0.2), S(-1.0), S(3.0));
  std::vector<Vector3<S>> pc, pw;
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector2d st = rng.uniform_vector<2>(-0.5, 0.5);
    const Eigen::Vector3d p = r.centre + st(0) * r.length * r.a + st(1) * r.width * r.b +
                              (i % 5 == 0 ? rng.uniform(-1.0, 1.0) : 0.002 * rng.normal()) * r.n;
    pw.push_back(p.cast<S>());
    pc.push_back(T.R_wc.transpose() * (p.cast<S>() - T.p_wc));
  }
  RansacOptions<S> opt;
  opt.inlier_threshold_m = S(0.01);
  auto f1 = std::make_unique<RansacPlaneFitter<S, 512>>(42);
  auto f2 = std::make_unique<RansacPlaneFitter<S, 512>>(42);
  PlaneEstimate<S> e1, e2;
  ASSERT_EQ(f1->set_points(pc.data(), 500, T), Status::kOk);
  ASSERT_EQ(f1->fit(opt, e1), Status::kOk);
  ASSERT_EQ(f2->set_points(pc.data(), 500, T), Status::kOk);
  ASSERT_EQ(f2->fit(opt, e2), Status::kOk);
  EXPECT_EQ(e1.inlier_count, e2.inlier_count);
  EXPECT_EQ(e1.iterations, e2.iterations);
  EXPECT_TRUE(near(e1.plane.normal_w, e2.plane.normal_w, 0.0));
  // Same plane from world points directly: the rigid map only rounds (float: 1e-5 relative).
  auto f3 = std::make_unique<RansacPlaneFitter<S, 512, pvcoat::perception::SequenceSampler>>();
  PlaneEstimate<S> e3;
  ASSERT_EQ(f3->set_points(pw.data(), 500), Status::kOk);
  ASSERT_EQ(f3->fit(opt, e3), Status::kOk);
  EXPECT_TRUE(near(e1.plane.normal_w, e3.plane.normal_w, 2e-3));
  EXPECT_NEAR(static_cast<double>(e1.plane.offset_m), static_cast<double>(e3.plane.offset_m), 2e-3);
  EXPECT_LT(std::acos(std::min(1.0, e1.plane.normal_w.template cast<double>().dot(r.n))), 0.01);
  // Index-list mask: only every second point; source indices come back.
  std::vector<int> idx;
  for (int i = 0; i < 500; i += 2) idx.push_back(i);
  ASSERT_EQ(f1->set_points(pc.data(), 500, idx.data(), static_cast<int>(idx.size()), T), Status::kOk);
  ASSERT_EQ(f1->fit(opt, e1), Status::kOk);
  for (int i = 0; i < f1->point_count(); ++i) EXPECT_EQ(f1->source_index(i) % 2, 0);
}

TYPED_TEST(PerceptionTest, RansacBadInputLeavesThePointsAndReportsStatus) {
  using S = TypeParam;
  auto f = std::make_unique<RansacPlaneFitter<S, 64>>();
  std::vector<Vector3<S>> pts;
  for (int i = 0; i < 8; ++i) pts.push_back(Vector3<S>(S(i % 3), S(i / 3), S(0)));
  PlaneEstimate<S> est;
  RansacOptions<S> opt;
  opt.min_inliers = 3;
  EXPECT_EQ(f->fit(opt, est), Status::kNotInitialized);
  ASSERT_EQ(f->set_points(pts.data(), 8), Status::kOk);
  EXPECT_EQ(f->set_points(nullptr, 8), Status::kInvalidParameter);
  const int bad_idx[] = {0, 1, 9};
  EXPECT_EQ(f->set_points(pts.data(), 8, bad_idx, 3), Status::kOutOfRange);
  CameraPose<S> T;
  T.R_wc(0, 0) = std::numeric_limits<S>::quiet_NaN();
  EXPECT_EQ(f->set_points(pts.data(), 8, T), Status::kNonFinite);
  T.R_wc = pvcoat::Matrix3<S>::Identity() * S(2);
  EXPECT_EQ(f->set_points(pts.data(), 8, T), Status::kInvalidParameter);
  std::vector<Vector3<S>> nan_pts(8, Vector3<S>::Constant(std::numeric_limits<S>::quiet_NaN()));
  EXPECT_EQ(f->set_points(nan_pts.data(), 8), Status::kDegenerate);
  pvcoat::perception::PixelBox box{0, 0, 5, 2};
  EXPECT_EQ(f->set_points_in_box(pts.data(), 4, 2, box), Status::kOutOfRange);
  EXPECT_EQ(f->point_count(), 8);  // all of the above kept the first set
  RansacOptions<S> bad = opt;
  bad.inlier_threshold_m = S(-1);
  EXPECT_EQ(f->fit(bad, est), Status::kInvalidParameter);
  bad = opt;
  bad.confidence = S(1);
  EXPECT_EQ(f->fit(bad, est), Status::kInvalidParameter);
  // A vertical wall is refused by the steepness gate.
  std::vector<Vector3<S>> wall;
  for (int i = 0; i < 20; ++i) wall.push_back(Vector3<S>(S(0), S(i % 5), S(i / 5)));
  ASSERT_EQ(f->set_points(wall.data(), 20), Status::kOk);
  est.inlier_count = -7;
  EXPECT_EQ(f->fit(opt, est), Status::kNotConverged);
  EXPECT_EQ(est.inlier_count, -7);  // untouched
}

// ---------------------------------------------------------------------------
// Minimum-area rectangle

/// Area of the axis-aligned bounding box of pts rotated by -theta.
double box_area(const std::vector<Eigen::Vector2d>& pts, double theta) {
  const Eigen::Vector2d a(std::cos(theta), std::sin(theta)), b(-a.y(), a.x());
  double a0 = 1e300, a1 = -1e300, b0 = 1e300, b1 = -1e300;
  for (const auto& p : pts) {
    a0 = std::min(a0, p.dot(a));
    a1 = std::max(a1, p.dot(a));
    b0 = std::min(b0, p.dot(b));
    b1 = std::max(b1, p.dot(b));
  }
  return (a1 - a0) * (b1 - b0);
}

TYPED_TEST(PerceptionTest, CaliperRectangleMatchesABruteForceRotationSearch) {
  using S = TypeParam;
  pvcoat::sim::Random rng(5);
  for (int trial = 0; trial < 40; ++trial) {
    std::array<Vector2<S>, 12> raw, hull;
    std::vector<Eigen::Vector2d> pd;
    const double sx = rng.uniform(0.2, 3.0), sy = rng.uniform(0.2, 3.0);
    for (auto& p : raw) {
      p = Vector2<S>(S(sx * rng.uniform(-1, 1)), S(sy * rng.uniform(-1, 1)));
      pd.push_back(p.template cast<double>());
    }
    const int h = pvcoat::geometry::convex_hull(raw, hull);
    ASSERT_GE(h, 3);
    Rectangle2<S> rect;
    ASSERT_EQ(pvcoat::perception::min_area_rectangle(hull.data(), h, rect), Status::kOk);
    // Brute force over [0, pi/2) in steps dt: the sampled minimum is above the
    // true one by at most |dA/dtheta| dt / 2 <= D^2 dt / 2 (D the diameter).
    const int steps = 5000;
    const double dt = 0.5 * kPiD / steps;
    double brute = 1e300;
    for (int k = 0; k < steps; ++k) brute = std::min(brute, box_area(pd, k * dt));
    const double d2 = 4.0 * (sx * sx + sy * sy);
    const double eps = std::is_same<S, float>::value ? 1e-5 : 1e-12;
    const double area = static_cast<double>(rect.area());
    EXPECT_LE(area, brute * (1.0 + eps) + eps) << "trial " << trial;
    EXPECT_GE(area, brute - d2 * dt) << "trial " << trial;
    // And it encloses every point.
    for (const auto& p : pd) {
      const Eigen::Vector2d d = p - rect.centre.template cast<double>();
      EXPECT_LE(std::abs(d.dot(rect.axis.template cast<double>())), static_cast<double>(rect.half_a) * (1 + eps) + eps);
      EXPECT_LE(std::abs(d.dot(rect.perp().template cast<double>())), static_cast<double>(rect.half_b) * (1 + eps) + eps);
    }
  }
  Rectangle2<S> r;
  const Vector2<S> line[3] = {Vector2<S>(S(0), S(0)), Vector2<S>(S(1), S(1)), Vector2<S>(S(2), S(2))};
  EXPECT_EQ(pvcoat::perception::min_area_rectangle(line, 3, r), Status::kDegenerate);
  EXPECT_EQ(pvcoat::perception::min_area_rectangle(line, 2, r), Status::kDegenerate);
}

// ---------------------------------------------------------------------------
// Corners

/// Points on a w x l grid that includes the rectangle's edges, with noise along n.
std::vector<Eigen::Vector3d> grid_points(const Rect3& r, double spacing, double sigma, pvcoat::sim::Random& rng) {
  std::vector<Eigen::Vector3d> pts;
  const int na = static_cast<int>(std::round(r.length / spacing)), nb = static_cast<int>(std::round(r.width / spacing));
  for (int i = 0; i <= na; ++i) {
    for (int j = 0; j <= nb; ++j) {
      const double sa = r.length * (double(i) / na - 0.5), sb = r.width * (double(j) / nb - 0.5);
      pts.push_back(r.centre + sa * r.a + sb * r.b + sigma * rng.normal() * r.n);
    }
  }
  return pts;
}

TYPED_TEST(PerceptionTest, CornersOfKnownRectanglesOfSeveralSizesAndTilts) {
  using S = TypeParam;
  pvcoat::sim::Random rng(9);
  struct Case { double length, width, yaw, tilt; };
  const Case cases[] = {{2.3, 1.1, 0.0, 0.216}, {2.3, 1.1, 0.7, 0.0}, {1.6, 0.8, -1.1, 0.3}, {1.0, 0.9, 2.0, 0.1}};
  for (const Case& c : cases) {
    const Rect3 r = make_rect(Eigen::Vector3d(0.5, 1.5, 0.9), c.length, c.width, c.yaw, c.tilt);
    const auto pd = grid_points(r, 0.02, 0.003, rng);
    std::vector<Vector3<S>> pts;
    for (const auto& p : pd) pts.push_back(p.cast<S>());
    pvcoat::geometry::Plane<S> plane;
    ASSERT_EQ(pvcoat::geometry::fit_plane(pts.data(), static_cast<int>(pts.size()), plane), Status::kOk);
    PanelCornerOptions<S> opt;
    opt.expected_length_m = S(c.length);
    opt.expected_width_m = S(c.width);
    PanelCorners<S> pc;
    ASSERT_EQ(pvcoat::perception::extract_panel_corners(plane, pts.data(), static_cast<int>(pts.size()), opt, pc),
              Status::kOk);
    // The edge rows lie on the true edges; trim = 2 moves each side in by at
    // most the in-plane jitter (nil here) -- the error is the plane's tilt
    // error (~1e-4 rad) times the half diagonal and float rounding: 2 mm.
    const auto truth = r.corners();
    double best = 1e9;
    for (int s = 0; s < 4; ++s) {  // any starting corner, same cyclic order
      double worst = 0;
      for (int k = 0; k < 4; ++k) {
        worst = std::max(worst, (pc.corners_w[static_cast<std::size_t>((k + s) % 4)].template cast<double>() -
                                 truth[static_cast<std::size_t>(k)]).norm());
      }
      best = std::min(best, worst);
    }
    EXPECT_LT(best, 2e-3) << c.length << " x " << c.width;
    EXPECT_NEAR(static_cast<double>(pc.length_m), c.length, 2e-3);
    EXPECT_NEAR(static_cast<double>(pc.width_m), c.width, 2e-3);
    // CCW from above, long side first.
    const Eigen::Vector3d e0 = (pc.corners_w[1] - pc.corners_w[0]).template cast<double>();
    const Eigen::Vector3d e1 = (pc.corners_w[2] - pc.corners_w[1]).template cast<double>();
    EXPECT_GT(e0.cross(e1).z(), 0.0);
    EXPECT_NEAR(e0.norm(), c.length, 2e-3);
    pvcoat::geometry::Panel<S> panel;
    EXPECT_EQ(pvcoat::perception::to_panel(pc, panel), Status::kOk);
    // Size check: the wrong expected panel is refused, output untouched.
    PanelCornerOptions<S> wrong;
    wrong.expected_length_m = S(c.length + 0.5);
    wrong.expected_width_m = S(c.width);
    PanelCorners<S> untouched;
    untouched.length_m = S(-1);
    EXPECT_EQ(pvcoat::perception::extract_panel_corners(plane, pts.data(), static_cast<int>(pts.size()), wrong,
                                                        untouched),
              Status::kOutOfRange);
    EXPECT_EQ(untouched.length_m, S(-1));
  }
}

TYPED_TEST(PerceptionTest, CornersIgnoreAStrayCoplanarPoint) {
  using S = TypeParam;
  pvcoat::sim::Random rng(4);
  const Rect3 r = make_rect(Eigen::Vector3d(0, 0, 1), 2.3, 1.1, 0.2, 0.2);
  auto pd = grid_points(r, 0.03, 0.0, rng);
  pd.push_back(r.centre + 1.6 * r.a + 0.8 * r.b);  // 45 cm beyond a corner, in the plane
  std::vector<Vector3<S>> pts;
  for (const auto& p : pd) pts.push_back(p.cast<S>());
  pvcoat::geometry::Plane<S> plane;
  plane.normal_w = r.n.cast<S>();
  plane.offset_m = S(r.n.dot(r.centre));
  PanelCorners<S> pc;
  ASSERT_EQ(pvcoat::perception::extract_panel_corners(plane, pts.data(), static_cast<int>(pts.size()),
                                                      PanelCornerOptions<S>{}, pc),
            Status::kOk);
  EXPECT_NEAR(static_cast<double>(pc.length_m), 2.3, 2e-3);
  EXPECT_NEAR(static_cast<double>(pc.width_m), 1.1, 2e-3);
  // Without trimming the stray point stretches the rectangle.
  PanelCornerOptions<S> raw;
  raw.trim = 0;
  raw.check_size = false;
  ASSERT_EQ(pvcoat::perception::extract_panel_corners(plane, pts.data(), static_cast<int>(pts.size()), raw, pc),
            Status::kOk);
  EXPECT_GT(static_cast<double>(pc.length_m) * static_cast<double>(pc.width_m), 2.3 * 1.1 + 0.1);
}

// ---------------------------------------------------------------------------
// Fusion

template <typename S>
PanelCorners<S> view_of(const Rect3& r, const Eigen::Vector3d& shift, int rotate, double sigma,
                        pvcoat::sim::Random& rng) {
  PanelCorners<S> v;
  const auto c = r.corners();
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector3d e = rng.normal_vector<3>() * sigma;
    const Eigen::Vector3d p = c[static_cast<std::size_t>((k + rotate) % 4)] + shift + e;
    v.corners_w[static_cast<std::size_t>(k)] = p.cast<S>();
    centre += 0.25 * p;
  }
  v.centre_w = centre.cast<S>();
  v.plane.normal_w = r.n.cast<S>();
  v.plane.offset_m = S(r.n.dot(centre));
  return v;
}

TYPED_TEST(PerceptionTest, FusionIsTheInformationWeightedMean) {
  using S = TypeParam;
  pvcoat::sim::Random rng(1);
  const Rect3 r = make_rect(Eigen::Vector3d(2, 1, 0.7), 2.3, 1.1, 0.5, 0.2);
  PanelFusion<S> f;
  ASSERT_EQ(f.configure({}), Status::kOk);
  const auto a = view_of<S>(r, Eigen::Vector3d::Zero(), 0, 0.0, rng);
  const Eigen::Vector3d shift = 0.1 * r.a;  // in the plane, inside the gate
  const auto b = view_of<S>(r, shift, 1, 0.0, rng);  // listed from another corner
  ASSERT_EQ(f.add(a, 100, S(0.01)), Status::kOk);
  ASSERT_EQ(f.add(b, 400, S(0.01)), Status::kOk);
  // w = n / rms^2: weights 1 : 4, so the mean moves 4/5 of the shift.
  const auto c = f.corners_w();
  const auto truth = r.corners();
  for (int k = 0; k < 4; ++k) {
    EXPECT_TRUE(near(c[static_cast<std::size_t>(k)].template cast<double>(), truth[static_cast<std::size_t>(k)] + 0.8 * shift,
                     std::is_same<S, float>::value ? 2e-5 : 1e-12));
  }
}

/// A fusion holding one clean view of a tilted, yawed panel, to feed bad
/// views to: unchanged() says whether the estimate is still that view's.
template <typename S>
struct OneViewFusion {
  explicit OneViewFusion(std::uint64_t seed) : rng(seed), r(make_rect(Eigen::Vector3d(2, 1, 0.7), 2.3, 1.1, 0.5, 0.2)) {
    configured = f.configure({}) == Status::kOk && f.add(view(), 100, S(0.01)) == Status::kOk;
    before = f.corners_w();
    offset_before_m = f.plane().offset_m;
  }
  PanelCorners<S> view() { return view_of<S>(r, Eigen::Vector3d::Zero(), 0, 0.0, rng); }
  bool unchanged() const {
    bool same = f.accepted_views() == 1 && f.plane().offset_m == offset_before_m;
    for (int k = 0; k < 4; ++k) same = same && f.corners_w()[static_cast<std::size_t>(k)] == before[static_cast<std::size_t>(k)];
    return same;
  }
  pvcoat::sim::Random rng;
  Rect3 r;
  PanelFusion<S> f;
  std::array<Vector3<S>, 4> before{};
  S offset_before_m = S(0);
  bool configured = false;
};

// Found by tests/fuzz/fuzz_perception.cpp: a view reporting rms 3.4e38 m
// was accepted with weight n / rms^2 = 0 in float; after it the fused plane
// was 0 / 0 = NaN behind kOk. Such a view is now kOutOfRange, and a floor of
// the rms that would overflow the weight is an invalid option.
TYPED_TEST(PerceptionTest, FusionRefusesResidualsThatMakeTheWeightZeroOrInfinite) {
  using S = TypeParam;
  OneViewFusion<S> one(3);
  ASSERT_TRUE(one.configured);
  for (const S rms : {std::numeric_limits<S>::max() / S(2), S(1.5)}) {
    EXPECT_EQ(one.f.add(one.view(), 100, rms), Status::kOutOfRange);
  }
  EXPECT_TRUE(one.unchanged());
  ASSERT_EQ(one.f.add(one.view(), 100, S(1)), Status::kOk);  // the limit itself
  EXPECT_TRUE(one.f.plane().normal_w.allFinite());
  pvcoat::perception::PanelFusionOptions<S> opt;
  opt.min_rms_m = S(1e-30);  // 100 / 1e-60 is inf in float
  EXPECT_EQ(one.f.configure(opt), Status::kInvalidParameter);
}

// Found by tests/fuzz/fuzz_perception.cpp: a float view whose centre was
// 3.4e38 m (finite, its corners a valid panel) was accepted, and the fused
// plane's offset n . p overflowed to inf behind kOk. A centre off its own
// corners is refused.
TYPED_TEST(PerceptionTest, FusionRefusesAViewWhoseCentreIsOffItsCorners) {
  using S = TypeParam;
  OneViewFusion<S> one(4);
  ASSERT_TRUE(one.configured);
  const double diagonal_m = std::hypot(2.3, 1.1);
  for (const double off_m : {1.01 * diagonal_m, 1e6, double(std::numeric_limits<S>::max())}) {
    auto v = one.view();
    v.centre_w = (v.centre_w.template cast<double>() + off_m * one.r.n).template cast<S>();
    EXPECT_EQ(one.f.add(v, 100, S(0.01)), Status::kInvalidParameter) << off_m;
  }
  EXPECT_TRUE(one.unchanged());
  // A centre inside the bound (a detector's rectangle centre is on its corners) is fused.
  auto v = one.view();
  v.centre_w = (v.centre_w.template cast<double>() + 0.99 * diagonal_m * one.r.a).template cast<S>();
  EXPECT_EQ(one.f.add(v, 100, S(0.01)), Status::kOk);
  EXPECT_TRUE(std::isfinite(double(one.f.plane().offset_m)));
}

TYPED_TEST(PerceptionTest, FusionRejectsOutliersConvergesAndRestarts) {
  using S = TypeParam;
  pvcoat::sim::Random rng(2);
  const Rect3 r = make_rect(Eigen::Vector3d(-1, 3, 0.6), 2.3, 1.1, -0.4, 0.2);
  const double sigma = 0.01;
  PanelFusion<S> f;
  pvcoat::perception::PanelFusionOptions<S> opt;
  opt.converged_m = S(0.006);
  ASSERT_EQ(f.configure(opt), Status::kOk);
  pvcoat::perception::FusionOutcome out{};
  int n_good = 0;
  for (int i = 0; i < 25; ++i) {
    if (i == 6) {  // one wrong detection 0.6 m off
      ASSERT_EQ(f.add(view_of<S>(r, Eigen::Vector3d(0.6, 0, 0), 0, sigma, rng), 500, S(0.005), &out), Status::kOk);
      EXPECT_EQ(out, pvcoat::perception::FusionOutcome::kRejected);
      continue;
    }
    ASSERT_EQ(f.add(view_of<S>(r, Eigen::Vector3d::Zero(), i % 4, sigma, rng), 500, S(0.005), &out), Status::kOk);
    EXPECT_EQ(out, pvcoat::perception::FusionOutcome::kAccepted);
    ++n_good;
  }
  EXPECT_EQ(f.rejected_views(), 1);
  EXPECT_EQ(f.accepted_views(), n_good);
  // Equal weights: each corner is a mean of n_good draws with sd sigma per
  // axis; its 3-D error is below 4 sigma sqrt(3 / n).
  const auto c = f.corners_w();
  const auto truth = r.corners();
  int match = 0;  // the fused order follows the first view (rotate 0)
  for (int k = 0; k < 4; ++k) {
    const double e = (c[static_cast<std::size_t>(k)].template cast<double>() - truth[static_cast<std::size_t>(k)]).norm();
    EXPECT_LT(e, 4.0 * sigma * std::sqrt(3.0 / n_good));
    match += e < 0.05 ? 1 : 0;
    // Reported standard error: sigma sqrt(3 / n) within sampling error (a chi
    // with 3 (n - 1) dof: +-40 % is > 4 of its sds).
    const double se = static_cast<double>(f.corner_standard_error_m(k));
    EXPECT_NEAR(se, sigma * std::sqrt(3.0 / n_good), 0.4 * sigma * std::sqrt(3.0 / n_good));
  }
  EXPECT_EQ(match, 4);
  EXPECT_TRUE(f.converged());
  pvcoat::geometry::Panel<S> panel;
  EXPECT_EQ(f.panel(panel), Status::kOk);

  // Bad input leaves it alone.
  auto bad = view_of<S>(r, Eigen::Vector3d::Zero(), 0, 0.0, rng);
  bad.corners_w[2].x() = std::numeric_limits<S>::infinity();
  EXPECT_EQ(f.add(bad, 500, S(0.005)), Status::kNonFinite);
  EXPECT_EQ(f.add(view_of<S>(r, Eigen::Vector3d::Zero(), 0, 0.0, rng), 2, S(0.005)), Status::kInvalidParameter);
  EXPECT_EQ(f.accepted_views(), n_good);

  // The first view was the wrong one: three good views in a row restart.
  f.reset();
  ASSERT_EQ(f.add(view_of<S>(r, Eigen::Vector3d(0, 0.7, 0), 0, 0.0, rng), 500, S(0.005)), Status::kOk);
  for (int i = 0; i < 3; ++i) ASSERT_EQ(f.add(view_of<S>(r, Eigen::Vector3d::Zero(), 0, 0.0, rng), 500, S(0.005), &out), Status::kOk);
  EXPECT_EQ(out, pvcoat::perception::FusionOutcome::kRestarted);
  EXPECT_EQ(f.accepted_views(), 1);
  EXPECT_LT((f.corners_w()[0].template cast<double>() - truth[0]).norm(), 1e-4);
  EXPECT_FALSE(f.converged());  // one view is not enough
}

// Issue 20, item 15: converged() must mean panel() succeeds.
TYPED_TEST(PerceptionTest, FusionRefusesViewsThatAreNoPanelSoConvergedImpliesAPanel) {
  using S = TypeParam;
  pvcoat::sim::Random rng(3);
  const Rect3 r = make_rect(Eigen::Vector3d(1, 2, 0.5), 2.3, 1.1, 0.3, 0.2);
  PanelFusion<S> f;
  ASSERT_EQ(f.configure({}), Status::kOk);
  // Absurd but finite views: all corners on one line, or a corner 1e30 m away
  // (beyond the footprint range). Identical views gave zero spread, so
  // converged() was true while panel() returned kDegenerate.
  auto line = view_of<S>(r, Eigen::Vector3d::Zero(), 0, 0.0, rng);
  for (int k = 0; k < 4; ++k) {
    line.corners_w[static_cast<std::size_t>(k)] = Vector3<S>(S(k), S(0), S(0.5));
  }
  auto far = view_of<S>(r, Eigen::Vector3d::Zero(), 0, 0.0, rng);
  far.corners_w[2] = Vector3<S>(S(1e30), S(1e30), S(0.5));
  for (int i = 0; i < 5; ++i) {
    EXPECT_NE(f.add(line, 500, S(0.005)), Status::kOk);
    EXPECT_NE(f.add(far, 500, S(0.005)), Status::kOk);
  }
  EXPECT_FALSE(f.has_estimate());
  EXPECT_FALSE(f.converged());
  pvcoat::geometry::Panel<S> panel;
  EXPECT_EQ(f.panel(panel), Status::kNotInitialized);
  // Exact views of a real panel: converged, and the panel is that rectangle.
  for (int i = 0; i < 3; ++i) {
    ASSERT_EQ(f.add(view_of<S>(r, Eigen::Vector3d::Zero(), i, 0.0, rng), 500, S(0.005)), Status::kOk);
  }
  ASSERT_TRUE(f.converged());
  ASSERT_EQ(f.panel(panel), Status::kOk);
  const auto truth = r.corners();
  const double tol = std::is_same<S, float>::value ? 1e-5 : 1e-12;
  for (int k = 0; k < 4; ++k) {
    double best = 1e9;  // the panel stores its corners CCW from above, any start
    for (const auto& t : truth) {
      best = std::min(best, (panel.corners_w()[static_cast<std::size_t>(k)].template cast<double>() - t).norm());
    }
    EXPECT_LT(best, tol);
  }
}

// ---------------------------------------------------------------------------
// The depth simulator itself

TYPED_TEST(PerceptionTest, DepthCameraNoiseDropoutsAndBoxAreAsSpecified) {
  using S = TypeParam;
  // A level panel at 1 m over the ground, the camera 2 m above the panel.
  std::array<Vector3<S>, 4> k = {Vector3<S>(S(-1.15), S(-0.55), S(1)), Vector3<S>(S(1.15), S(-0.55), S(1)),
                                 Vector3<S>(S(1.15), S(0.55), S(1)), Vector3<S>(S(-1.15), S(0.55), S(1))};
  pvcoat::geometry::Panel<S> panel;
  ASSERT_EQ(panel.from_corners(k), Status::kOk);
  pvcoat::sim::DepthCameraParams o;
  o.outlier_fraction = 0.0;
  o.dropout_fraction = 0.1;
  using Cam = pvcoat::sim::DepthCamera<S, 160, 120>;
  auto cam = std::make_unique<Cam>(o, 3);
  auto cloud = std::make_unique<typename Cam::Cloud>();
  pvcoat::sim::DetectorBox box;
  const Vector3<S> p_wc(S(0), S(0), S(3));
  ASSERT_EQ(cam->render(panel, pvcoat::sim::nadir_camera_rotation<S>(), p_wc, *cloud, box), Status::kOk);
  int n_nan = 0, n_panel = 0, n_ground = 0;
  double ss_panel = 0, ss_ground = 0;
  for (const auto& p : *cloud) {
    if (!p.allFinite()) {
      ++n_nan;
      continue;
    }
    const double z = static_cast<double>(p.z());  // depth along the optical axis
    if (std::abs(z - 2.0) < 0.3) {
      ++n_panel;
      ss_panel += (z - 2.0) * (z - 2.0);
    } else {
      ++n_ground;
      ss_ground += (z - 3.0) * (z - 3.0);
    }
  }
  const int n = 160 * 120;
  // Dropouts: binomial(n, 0.1), sd 42: within 5 sd.
  EXPECT_NEAR(n_nan, 0.1 * n, 210);
  // Depth sd = 5 mm * z^2 (Keselman 2017 eq. 1): 2 cm at 2 m, 4.5 cm at 3 m;
  // the sample sd of > 1000 points is within 10 %.
  ASSERT_GT(n_panel, 1000);
  ASSERT_GT(n_ground, 1000);
  EXPECT_NEAR(std::sqrt(ss_panel / n_panel), 0.005 * 4.0, 0.1 * 0.02);
  EXPECT_NEAR(std::sqrt(ss_ground / n_ground), 0.005 * 9.0, 0.1 * 0.045);
  // The panel spans 2.3 m at 2 m range: 2.3 / (2 * 2 tan(43.5 deg)) of 160 px.
  const double f = 80.0 / std::tan(0.5 * 87.0 * kPiD / 180.0);
  const double w_px = f * 2.3 / 2.0, h_px = f * 1.1 / 2.0;
  EXPECT_NEAR(box.u_max - box.u_min, w_px + 2 * 2 + 1, 4.0);  // + margins, rounding, jitter
  EXPECT_NEAR(box.v_max - box.v_min, h_px + 2 * 2 + 1, 4.0);
  // Looking away: the detector cannot see a whole panel.
  EXPECT_EQ(cam->render(panel, pvcoat::sim::nadir_camera_rotation<S>(), Vector3<S>(S(3), S(0), S(3)), *cloud, box),
            Status::kOutOfRange);
}

// A stereo camera matches no disparity nearer than its Min-Z: the panel 0.45
// m below the camera is inside the D455's 0.52 m and gives no point, while
// the ground 1.45 m below, seen past the panel's edges, does.
TYPED_TEST(PerceptionTest, DepthCameraSeesNothingNearerThanItsMinimumDepth) {
  using S = TypeParam;
  std::array<Vector3<S>, 4> k = {Vector3<S>(S(-0.3), S(-0.2), S(1)), Vector3<S>(S(0.3), S(-0.2), S(1)),
                                 Vector3<S>(S(0.3), S(0.2), S(1)), Vector3<S>(S(-0.3), S(0.2), S(1))};
  pvcoat::geometry::Panel<S> panel;
  ASSERT_EQ(panel.from_corners(k), Status::kOk);
  pvcoat::sim::DepthCameraParams o;
  o.outlier_fraction = 0.0;
  o.dropout_fraction = 0.0;
  ASSERT_GT(0.45, o.min_range_m - 0.1);
  ASSERT_LT(0.45, o.min_range_m);
  using Cam = pvcoat::sim::DepthCamera<S, 160, 120>;
  auto cam = std::make_unique<Cam>(o, 3);
  auto cloud = std::make_unique<typename Cam::Cloud>();
  pvcoat::sim::DetectorBox box;
  (void)cam->render(panel, pvcoat::sim::nadir_camera_rotation<S>(), Vector3<S>(S(0), S(0), S(1.45)), *cloud, box);
  int n_nan = 0, n_near = 0;
  for (const auto& p : *cloud) {
    if (!p.allFinite()) {
      ++n_nan;
    } else if (static_cast<double>(p.z()) < o.min_range_m) {
      ++n_near;
    }
  }
  EXPECT_EQ(n_near, 0);
  // The panel's projection: 0.6 x 0.4 m at 0.45 m, f px per unit of x / z.
  const double f = 80.0 / std::tan(0.5 * 87.0 * kPiD / 180.0);
  const double panel_px = (f * 0.6 / 0.45) * (f * 0.4 / 0.45);
  EXPECT_NEAR(n_nan, panel_px, 0.05 * panel_px);
}

// ---------------------------------------------------------------------------
// The whole estimator on simulated depth frames

TYPED_TEST(PerceptionTest, EstimatorFindsTheSimulatedPanelAndDoesNotAllocate) {
  using S = TypeParam;
  // The true panel: 1.1 x 2.3 m, 12.4 deg tilt (paper E2), 0.8 m above ground.
  const Rect3 r = make_rect(Eigen::Vector3d(0.3, -0.2, 0.8), 2.3, 1.1, 0.25, 12.4 * kPiD / 180.0);
  std::array<Vector3<S>, 4> tc;
  const auto truth = r.corners();
  for (int k = 0; k < 4; ++k) tc[static_cast<std::size_t>(k)] = truth[static_cast<std::size_t>(k)].cast<S>();
  pvcoat::geometry::Panel<S> true_panel;
  ASSERT_EQ(true_panel.from_corners(tc), Status::kOk);
  using Cam = pvcoat::sim::DepthCamera<S, 160, 120>;
  auto cam = std::make_unique<Cam>();
  auto cloud = std::make_unique<typename Cam::Cloud>();
  auto est = std::make_unique<pvcoat::perception::PanelEstimator<S, 4096>>(5);
  // Detector views from 2 m above the panel, a few positions.
  const Eigen::Vector3d offsets[] = {{0, 0, 0}, {0.3, 0.1, 0}, {-0.2, 0.3, 0.1}, {0.1, -0.3, -0.1},
                                     {-0.3, -0.1, 0.05}, {0.2, 0.2, 0}};
  pvcoat::perception::DetectionReport<S> rep;
  std::size_t allocs = 0;
  int fused = 0;
  for (const auto& o : offsets) {
    const Vector3<S> p_wc = (r.centre + Eigen::Vector3d(0, 0, 2.0) + o).cast<S>();
    pvcoat::sim::DetectorBox b;
    ASSERT_EQ(cam->render(true_panel, pvcoat::sim::nadir_camera_rotation<S>(), p_wc, *cloud, b), Status::kOk);
    CameraPose<S> T;
    T.R_wc = pvcoat::sim::nadir_camera_rotation<S>();
    T.p_wc = p_wc;
    const pvcoat::perception::PixelBox box{b.u_min, b.v_min, b.u_max, b.v_max};
    Status st = Status::kOk;
    allocs += allocations_in([&] { st = est->update(cloud->data(), 160, 120, box, T, rep); });
    EXPECT_EQ(st, Status::kOk) << pvcoat::to_string(st);
    fused += st == Status::kOk ? 1 : 0;
  }
  EXPECT_EQ(allocs, 0u);
  EXPECT_GE(fused, 5);
  pvcoat::geometry::Panel<S> panel;
  ASSERT_EQ(est->panel(panel), Status::kOk);
  // One pixel spans 2 tan(43.5 deg) 2 m / 160 = 2.4 cm on the panel; the
  // outline rests on pixel centres inside the edges, so each corner is within
  // about two pixels (plus depth noise ~2 cm at 2 m projected by the fit): 6 cm.
  double worst = 0;
  for (const auto& c : panel.corners_w()) {
    double d = 1e9;
    for (const auto& t : truth) d = std::min(d, (c.template cast<double>() - t).norm());
    worst = std::max(worst, d);
  }
  EXPECT_LT(worst, 0.06);
  EXPECT_NEAR(static_cast<double>(panel.tilt_rad()), 12.4 * kPiD / 180.0, 0.01);
}


// Issue 19 (fuzz_perception): a camera point whose world position overflows.
TEST(RansacFuzzFound, PointsThatLeaveTheRangeInTheWorldFrameAreSkipped) {
  // 40 points of the plane z = 0 and one at (3e38, 3e38, 0) m, a finite float
  // camera point: turned by 0.7 rad its world y is 3e38 (cos 0.7 + sin 0.7) =
  // inf. It was stored and counted as a finite point; it is skipped like a
  // missing depth, so the buffer holds 40 finite points and the fit the plane.
  std::vector<Vector3<float>> pts;
  for (int i = 0; i < 40; ++i) pts.emplace_back(0.1f * float(i % 7), 0.1f * float(i / 7), 0.f);
  pts.emplace_back(3e38f, 3e38f, 0.f);
  CameraPose<float> T;
  T.R_wc = Eigen::AngleAxis<float>(0.7f, Vector3<float>::UnitZ()).toRotationMatrix();
  auto f = std::make_unique<RansacPlaneFitter<float, 64>>();
  ASSERT_EQ(f->set_points(pts.data(), int(pts.size()), T), Status::kOk);
  EXPECT_EQ(f->point_count(), 40);
  for (int i = 0; i < f->point_count(); ++i) EXPECT_TRUE(f->point_w(i).allFinite()) << i;
  RansacOptions<float> opt;
  opt.min_inliers = 10;
  PlaneEstimate<float> e;
  ASSERT_EQ(f->fit(opt, e), Status::kOk);
  EXPECT_EQ(e.point_count, 40);
  EXPECT_EQ(e.inlier_count, 40);
  EXPECT_NEAR(double(e.plane.normal_w.z()), 1.0, 1e-6);
  // Three such points and nothing else: no finite point to fit.
  const std::array<Vector3<float>, 3> far = {Vector3<float>(3e38f, 3e38f, 0.f), Vector3<float>(3e38f, 3e38f, 1.f),
                                             Vector3<float>(3e38f, 3e38f, 2.f)};
  EXPECT_EQ(f->set_points(far.data(), 3, T), Status::kDegenerate);
  EXPECT_EQ(f->point_count(), 40);
}

}  // namespace
