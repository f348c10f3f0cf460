// tests/fuzz/fuzz_perception.cpp — libFuzzer target for panel perception:
// the RANSAC plane fit (perception/ransac_plane.hpp), corner extraction
// (panel_corners.hpp, min_area_rectangle.hpp), multi-view fusion
// (panel_fusion.hpp) and the whole detection pipeline (panel_estimator.hpp).
//
// The first byte picks float or double and the entry point. Clouds are a
// fuzzed rectangle (size, tilt, yaw, centre, noise) sampled on a grid, mixed
// with hostile points from fuzz_input.hpp (NaN for no depth return, Inf, raw
// bits, duplicates, collinear runs, huge coordinates), seen through a fuzzed
// (sometimes non-rigid) camera pose. Invariants:
//  - A rejected call leaves its outputs (and, for set_points and fusion, the
//    callee) byte for byte as they were (core/status.hpp).
//  - RANSAC on kOk: a unit normal with n_z >= min_normal_z (a surface a rotor
//    can be above), a finite offset, inliers_count in [min_inliers, points]
//    and every reported inlier within the threshold of the reported plane,
//    the reported RMS theirs (the fit says what it measured).
//  - Corners on kOk: finite, on the given plane (a vertical projection of the
//    panel must not tilt it), a rectangle of the reported length >= width > 0
//    with a unit in-plane long axis, counter-clockwise from above, within the
//    size check when asked.
//  - Minimum-area rectangle on kOk: finite, unit axis, holds every hull
//    point, no larger than the hull's axis-aligned box (it is the minimum).
//  - Fusion: after any call the estimate is finite (corners, normal, standard
//    errors >= 0), and converged() implies panel() == kOk.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>

#include "fuzz/fuzz_input.hpp"
#include "pvcoat/geometry/convex_hull.hpp"
#include "pvcoat/perception/min_area_rectangle.hpp"
#include "pvcoat/perception/panel_corners.hpp"
#include "pvcoat/perception/panel_estimator.hpp"
#include "pvcoat/perception/panel_fusion.hpp"
#include "pvcoat/perception/ransac_plane.hpp"

namespace {

using pvcoat::Status;
using pvcoat::fuzz::Input;
using pvcoat::fuzz::as;
using pvcoat::fuzz::num;
using pvcoat::fuzz::vec3;
using pvcoat::fuzz::eps;
using pvcoat::fuzz::finite;
using pvcoat::fuzz::Snapshot;
namespace pc = pvcoat::perception;

constexpr int kMaxPts = 192;



/// A cloud of n points: a fuzzed rectangle on a grid with noise, and hostile points.
template <typename Scalar>
void make_cloud(Input& in, pvcoat::Vector3<Scalar>* pts, int n) {
  using V = pvcoat::Vector3<Scalar>;
  const int kind = in.integer(0, 7);
  const double far = kind == 7 ? 1e7 : 20.0;
  const double cx = in.number(-far, far), cy = in.number(-far, far), cz = in.number(-far, far);
  const double len = in.in_range(0.5, 3.0), wid = in.in_range(0.3, 2.0);  // the grid needs sane sizes
  const double tilt = in.number(0.0, 1.5), yaw = in.number(-3.2, 3.2), noise = in.in_range(0.0, 0.03);
  const double a[3] = {std::cos(yaw), std::sin(yaw), 0.0};
  const double b[3] = {-std::sin(yaw) * std::cos(tilt), std::cos(yaw) * std::cos(tilt), std::sin(tilt)};
  const int cols = std::max(1, static_cast<int>(std::sqrt(static_cast<double>(n) * len / wid)));
  const int hostile = kind == 0 ? in.integer(0, 255) : 0;  // 1 in (hostile + 1) points is garbage
  for (int i = 0; i < n; ++i) {
    V& p = pts[i];
    if (kind == 1 && i > 0) {  // all the same point
      p = pts[0];
      continue;
    }
    const double u = (static_cast<double>(i % cols) + 0.5) / cols - 0.5;
    const double v = (static_cast<double>(i / cols) + 0.5) / std::max(1, (n + cols - 1) / cols) - 0.5;
    const double vv = kind == 2 ? 0.0 : v;  // all collinear
    double q[3];
    const double ctr[3] = {cx, cy, cz};
    for (int k = 0; k < 3; ++k) {
      q[k] = ctr[k] + u * len * a[k] + vv * wid * b[k] + (kind == 3 ? 0.0 : noise * in.in_range(-1.0, 1.0));
    }
    p = V(as<Scalar>(q[0]), as<Scalar>(q[1]), as<Scalar>(q[2]));
    if (hostile > 0 && in.integer(0, hostile) == 0) {
      switch (in.integer(0, 3)) {
        case 0: p = vec3<Scalar>(in, -10.0, 10.0); break;                          // anything at all
        case 1: p.x() = std::numeric_limits<Scalar>::quiet_NaN(); break;           // no depth return
        case 2: if (i > 0) p = pts[static_cast<std::size_t>(in.integer(0, i - 1))]; break;  // duplicate
        default: p.z() = num<Scalar>(in, -1e30, 1e30); break;                      // a wild depth
      }
    }
  }
}

template <typename Scalar>
pc::CameraPose<Scalar> make_pose(Input& in) {
  pc::CameraPose<Scalar> T;
  const int kind = in.integer(0, 3);
  if (kind == 0) return T;
  const pvcoat::Vector3<Scalar> axis = vec3<Scalar>(in, -1.0, 1.0);
  const Scalar ang = num<Scalar>(in, -3.2, 3.2);
  if (axis.allFinite() && axis.norm() > Scalar(1e-3) && finite(ang)) {
    T.R_wc = Eigen::AngleAxis<Scalar>(ang, axis.normalized()).toRotationMatrix();
  }
  T.p_wc = vec3<Scalar>(in, -5.0, 5.0);
  if (kind == 3) T.R_wc(in.integer(0, 2), in.integer(0, 2)) = num<Scalar>(in, -2.0, 2.0);  // not a rotation
  return T;
}

template <typename Scalar>
pc::RansacOptions<Scalar> make_ransac_options(Input& in) {
  pc::RansacOptions<Scalar> o;
  if (in.flag()) return o;
  o.max_iterations = in.integer(0, 64);
  o.inlier_threshold_m = num<Scalar>(in, 1e-4, 0.1);
  o.confidence = num<Scalar>(in, 0.5, 0.9999);
  o.min_inliers = in.integer(0, 60);
  o.refine_rounds = in.integer(0, 3);
  o.min_normal_z = num<Scalar>(in, -1.0, 1.0);
  return o;
}

template <typename Scalar>
pc::PanelCornerOptions<Scalar> make_corner_options(Input& in) {
  pc::PanelCornerOptions<Scalar> o;
  if (in.flag()) {
    o.check_size = false;
    return o;
  }
  o.expected_length_m = num<Scalar>(in, 0.5, 3.0);
  o.expected_width_m = num<Scalar>(in, 0.3, 2.0);
  o.tolerance_m = num<Scalar>(in, 0.0, 1.0);
  o.check_size = in.flag();
  o.trim = in.integer(-1, 8);
  o.gate_margin_m = num<Scalar>(in, 0.0, 0.2);
  return o;
}

template <typename Scalar>
void check_plane_estimate(const pc::PlaneEstimate<Scalar>& e, const pc::RansacOptions<Scalar>& opt,
                          const pvcoat::Vector3<Scalar>* pts, int n_points) {
  const auto& pl = e.plane;
  PVCOAT_FUZZ_CHECK(pl.normal_w.allFinite() && finite(pl.offset_m) && finite(e.rms_m));
  PVCOAT_FUZZ_CHECK(std::abs(pl.normal_w.norm() - Scalar(1)) <= Scalar(16) * eps<Scalar>());
  PVCOAT_FUZZ_CHECK(pl.normal_w.z() >= opt.min_normal_z && pl.normal_w.z() >= Scalar(0));
  PVCOAT_FUZZ_CHECK(e.point_count == n_points && e.inlier_count >= opt.min_inliers && e.inlier_count <= n_points);
  PVCOAT_FUZZ_CHECK(e.iterations >= 0 && e.iterations <= opt.max_iterations);
  PVCOAT_FUZZ_CHECK(e.rms_m >= Scalar(0) && e.rms_m <= opt.inlier_threshold_m);
  double ss = 0.0;
  for (int i = 0; i < e.inlier_count; ++i) {
    PVCOAT_FUZZ_CHECK(pts[i].allFinite());
    const Scalar d = pl.signed_distance_m(pts[i]);
    PVCOAT_FUZZ_CHECK(std::abs(d) < opt.inlier_threshold_m);
    ss += static_cast<double>(d) * static_cast<double>(d);
  }
  const double rms = std::sqrt(ss / e.inlier_count);
  PVCOAT_FUZZ_CHECK(std::abs(rms - static_cast<double>(e.rms_m)) <=
                    1e-3 * static_cast<double>(opt.inlier_threshold_m) + 1e-12);
}

template <typename Scalar>
void check_corners(const pc::PanelCorners<Scalar>& c, const pvcoat::geometry::Plane<Scalar>& plane,
                   const pc::PanelCornerOptions<Scalar>& opt, const pvcoat::Vector3<Scalar>* pts, int n) {
  using V = pvcoat::Vector3<Scalar>;
  Scalar scale = Scalar(1) + std::abs(plane.offset_m);
  for (int i = 0; i < n; ++i) scale = std::max(scale, pts[i].cwiseAbs().maxCoeff());
  const Scalar tol = Scalar(256) * eps<Scalar>() * scale;
  PVCOAT_FUZZ_CHECK(finite(c.length_m) && finite(c.width_m) && c.width_m > Scalar(0) && c.length_m >= c.width_m);
  PVCOAT_FUZZ_CHECK(c.centre_w.allFinite() && c.long_axis_w.allFinite() && c.plane.normal_w.allFinite());
  PVCOAT_FUZZ_CHECK(std::abs(c.long_axis_w.norm() - Scalar(1)) <= Scalar(64) * eps<Scalar>());
  const V nrm = plane.normal_w.normalized();
  PVCOAT_FUZZ_CHECK(std::abs(c.long_axis_w.dot(nrm)) <= Scalar(64) * eps<Scalar>());
  PVCOAT_FUZZ_CHECK(c.hull_size >= 3);
  if (opt.check_size) {
    PVCOAT_FUZZ_CHECK(std::abs(c.length_m - opt.expected_length_m) <= opt.tolerance_m &&
                      std::abs(c.width_m - opt.expected_width_m) <= opt.tolerance_m);
  }
  V mean = V::Zero();
  for (std::size_t k = 0; k < 4; ++k) {
    const V& p = c.corners_w[k];
    PVCOAT_FUZZ_CHECK(p.allFinite());
    PVCOAT_FUZZ_CHECK(std::abs(nrm.dot(p) - plane.offset_m) <= tol);
    mean += p / Scalar(4);
  }
  const V e0 = c.corners_w[1] - c.corners_w[0], e1 = c.corners_w[2] - c.corners_w[1];
  const Scalar side_tol = tol + Scalar(64) * eps<Scalar>() * c.length_m;
  PVCOAT_FUZZ_CHECK(std::abs(e0.norm() - c.length_m) <= side_tol && std::abs(e1.norm() - c.width_m) <= side_tol);
  PVCOAT_FUZZ_CHECK(std::abs(e0.dot(e1)) <= side_tol * (c.length_m + c.width_m));  // a right angle
  // Counter-clockwise from above: the turn's normal points up with the plane's.
  PVCOAT_FUZZ_CHECK(e0.cross(e1).dot(nrm) >= Scalar(0));
  PVCOAT_FUZZ_CHECK((mean - c.centre_w).norm() <= side_tol + tol);
}

template <typename Scalar>
void ransac_and_corners(Input& in) {
  using V = pvcoat::Vector3<Scalar>;
  using Fitter = pc::RansacPlaneFitter<Scalar, kMaxPts>;
  static Fitter fitter;
  static std::array<V, 2 * kMaxPts> cloud;
  fitter = Fitter(in.byte());
  const int n = in.integer(0, 2 * kMaxPts);
  make_cloud(in, cloud.data(), n);
  const auto pose = make_pose<Scalar>(in);
  const int how = in.integer(0, 2);
  const Snapshot<Fitter> before(fitter);
  Status s;
  if (how == 0) {
    s = fitter.set_points(cloud.data(), n, pose);
  } else if (how == 1) {
    std::array<int, 64> idx;
    const int m = in.integer(0, 64);
    for (int k = 0; k < m; ++k) idx[static_cast<std::size_t>(k)] = in.integer(-1, n);
    s = fitter.set_points(cloud.data(), n, idx.data(), m, pose);
  } else {
    const int w = in.integer(1, 24);
    const int h = n / w;
    pc::PixelBox box{in.integer(-1, w), in.integer(-1, h), in.integer(0, w + 1), in.integer(0, h + 1)};
    s = fitter.set_points_in_box(cloud.data(), w, h, box, pose);
  }
  if (s != Status::kOk) {
    PVCOAT_FUZZ_CHECK(before.same(fitter));
    return;
  }
  PVCOAT_FUZZ_CHECK(fitter.point_count() >= 3 && fitter.point_count() <= kMaxPts);
  for (int i = 0; i < fitter.point_count(); ++i) PVCOAT_FUZZ_CHECK(fitter.point_w(i).allFinite());
  const auto opt = make_ransac_options<Scalar>(in);
  pc::PlaneEstimate<Scalar> est;
  est.rms_m = Scalar(-7);
  const Snapshot<pc::PlaneEstimate<Scalar>> eb(est);
  const Status fs = fitter.fit(opt, est);
  if (fs != Status::kOk) {
    PVCOAT_FUZZ_CHECK(eb.same(est));
    return;
  }
  check_plane_estimate(est, opt, fitter.points_w(), fitter.point_count());
  PVCOAT_FUZZ_CHECK(fitter.inlier_count() == est.inlier_count);
  // Corners from the inliers.
  const auto copt = make_corner_options<Scalar>(in);
  pc::PanelCorners<Scalar> corners;
  corners.width_m = Scalar(-7);
  const Snapshot<pc::PanelCorners<Scalar>> cb(corners);
  const Status cs = pc::extract_panel_corners(est.plane, fitter.points_w(), est.inlier_count, copt, corners);
  if (cs != Status::kOk) {
    PVCOAT_FUZZ_CHECK(cb.same(corners));
    return;
  }
  check_corners(corners, est.plane, copt, fitter.points_w(), est.inlier_count);
  pvcoat::geometry::Panel<Scalar> panel;
  if (pc::to_panel(corners, panel) == Status::kOk) {
    PVCOAT_FUZZ_CHECK(panel.valid() && panel.plane().normal_w.allFinite() && finite(panel.plane().offset_m));
    for (const auto& c : panel.corners_w()) PVCOAT_FUZZ_CHECK(c.allFinite());
  }
}

/// Corners straight from fuzzed numbers and a fuzzed plane (the function's own domain).
template <typename Scalar>
void corners_direct(Input& in) {
  using V = pvcoat::Vector3<Scalar>;
  static std::array<V, 96> pts;
  const int n = in.integer(0, 96);
  make_cloud(in, pts.data(), n);
  pvcoat::geometry::Plane<Scalar> plane;
  if (in.flag()) {
    plane.normal_w = vec3<Scalar>(in, -1.0, 1.0);
    plane.offset_m = num<Scalar>(in, -20.0, 20.0);
  } else if (n >= 3) {
    (void)pvcoat::geometry::fit_plane(pts.data(), n, plane);
  }
  const auto copt = make_corner_options<Scalar>(in);
  pc::PanelCorners<Scalar> corners;
  corners.width_m = Scalar(-7);
  const Snapshot<pc::PanelCorners<Scalar>> cb(corners);
  const Status cs = pc::extract_panel_corners(plane, pts.data(), n, copt, corners);
  if (cs != Status::kOk) {
    PVCOAT_FUZZ_CHECK(cb.same(corners));
    return;
  }
  // The plane the corners lie on is the given one, normalised.
  PVCOAT_FUZZ_CHECK(plane.normal_w.allFinite() && plane.normal_w.norm() > Scalar(0));
  pvcoat::geometry::Plane<Scalar> unit = plane;
  const Scalar len = plane.normal_w.norm();
  unit.normal_w = plane.normal_w / len;
  unit.offset_m = plane.offset_m;  // extract_panel_corners keeps the offset as given
  check_corners(corners, unit, copt, pts.data(), n);
}

template <typename Scalar>
void rectangle(Input& in) {
  using P = pvcoat::Vector2<Scalar>;
  constexpr std::size_t N = 12;
  std::array<P, N> pts, hull;
  const double span = in.in_range(1e-3, 1e3);
  for (std::size_t i = 0; i < N; ++i) {
    const Scalar x = num<Scalar>(in, -span, span);
    const Scalar y = num<Scalar>(in, -span, span);
    pts[i] = P(x, y);
  }
  // The hull of the points (the contract), or raw points (garbage in: a Status or a rectangle out).
  const bool take_hull = in.flag();
  const int k = take_hull ? pvcoat::geometry::convex_hull(pts, hull) : in.integer(0, static_cast<int>(N));
  const P* poly = take_hull ? hull.data() : pts.data();
  pc::Rectangle2<Scalar> r;
  r.half_a = Scalar(-7);
  const Snapshot<pc::Rectangle2<Scalar>> rb(r);
  const Status s = pc::min_area_rectangle(poly, k, r);
  if (s != Status::kOk) {
    PVCOAT_FUZZ_CHECK(rb.same(r));
    return;
  }
  PVCOAT_FUZZ_CHECK(r.centre.allFinite() && r.axis.allFinite() && finite(r.half_a) && finite(r.half_b));
  PVCOAT_FUZZ_CHECK(std::abs(r.axis.norm() - Scalar(1)) <= Scalar(16) * eps<Scalar>());
  PVCOAT_FUZZ_CHECK(r.half_a >= Scalar(0) && r.half_b >= Scalar(0) && finite(r.area()) && r.area() > Scalar(0));
  bool sane = true;
  Scalar scale = Scalar(0);
  P lo = poly[0], hi = poly[0];
  for (int i = 0; i < k; ++i) {
    sane = sane && poly[i].allFinite() && poly[i].cwiseAbs().maxCoeff() <= Scalar(1e6);
    scale = std::max(scale, poly[i].cwiseAbs().maxCoeff());
    lo = lo.cwiseMin(poly[i]);
    hi = hi.cwiseMax(poly[i]);
  }
  if (!sane || !take_hull) return;  // a convex CCW input is the function's contract
  const Scalar tol = Scalar(256) * eps<Scalar>() * scale;
  for (int i = 0; i < k; ++i) {
    const P d = poly[i] - r.centre;
    PVCOAT_FUZZ_CHECK(std::abs(d.dot(r.axis)) <= r.half_a + tol && std::abs(d.dot(r.perp())) <= r.half_b + tol);
  }
  PVCOAT_FUZZ_CHECK(r.area() <= (hi - lo).prod() * (Scalar(1) + Scalar(1e-4)) + tol * scale);
}

template <typename Scalar>
void check_fusion(const pc::PanelFusion<Scalar>& f) {
  if (!f.has_estimate()) {
    PVCOAT_FUZZ_CHECK(!f.converged());
    return;
  }
  PVCOAT_FUZZ_CHECK(f.accepted_views() >= 1 && f.rejected_views() >= 0);
  const auto pl = f.plane();
  PVCOAT_FUZZ_CHECK(pl.normal_w.allFinite() && finite(pl.offset_m));
  for (const auto& c : f.corners_w()) PVCOAT_FUZZ_CHECK(c.allFinite());
  for (int k = 0; k < 4; ++k) {
    const Scalar se = f.corner_standard_error_m(k);
    PVCOAT_FUZZ_CHECK(finite(se) && se >= Scalar(0));
  }
  if (f.converged()) {
    pvcoat::geometry::Panel<Scalar> p;
    PVCOAT_FUZZ_CHECK(f.panel(p) == Status::kOk);
  }
}

template <typename Scalar>
void fusion(Input& in) {
  using V = pvcoat::Vector3<Scalar>;
  using F = pc::PanelFusion<Scalar>;
  F f;
  pc::PanelFusionOptions<Scalar> opt;
  if (in.flag()) {
    opt.gate_m = num<Scalar>(in, 0.01, 1.0);
    opt.gate_normal_rad = num<Scalar>(in, 0.01, 1.0);
    opt.min_views = in.integer(0, 5);
    opt.converged_m = num<Scalar>(in, 1e-3, 0.1);
    opt.max_consecutive_rejections = in.integer(0, 4);
    opt.min_rms_m = num<Scalar>(in, 0.0, 0.01);
  }
  {
    const Snapshot<F> fb(f);
    if (f.configure(opt) != Status::kOk) PVCOAT_FUZZ_CHECK(fb.same(f));
  }
  // Base rectangle 2.3 x 1.1, tilted and placed by the fuzzer.
  const V centre = vec3<Scalar>(in, -10.0, 10.0);
  const Scalar tilt = num<Scalar>(in, 0.0, 1.2), yaw = num<Scalar>(in, -3.2, 3.2);
  const V a(std::cos(yaw), std::sin(yaw), Scalar(0));
  const V b = std::cos(tilt) * V(-std::sin(yaw), std::cos(yaw), Scalar(0)) + std::sin(tilt) * V::UnitZ();
  const V nrm = a.cross(b);
  const int views = in.integer(1, 12);
  for (int k = 0; k < views; ++k) {
    pc::PanelCorners<Scalar> v;
    const Scalar jitter = num<Scalar>(in, 0.0, 0.05);
    const int shift = in.integer(0, 3);
    const Scalar sa[4] = {-1, 1, 1, -1}, sb[4] = {-1, -1, 1, 1};
    for (int c = 0; c < 4; ++c) {
      const int j = (c + shift) % 4;
      v.corners_w[static_cast<std::size_t>(c)] =
          centre + Scalar(1.15) * sa[j] * a + Scalar(0.55) * sb[j] * b + jitter * vec3<Scalar>(in, -1.0, 1.0);
    }
    if (in.integer(0, 7) == 0) v.corners_w[static_cast<std::size_t>(in.integer(0, 3))] = vec3<Scalar>(in, -1e7, 1e7);
    v.plane.normal_w = in.integer(0, 7) == 0 ? vec3<Scalar>(in, -1.0, 1.0) : nrm;
    v.plane.offset_m = nrm.dot(centre);
    v.centre_w = in.integer(0, 7) == 0 ? vec3<Scalar>(in, -10.0, 10.0) : centre;
    const int inliers = in.integer(0, 400);
    const Scalar rms = num<Scalar>(in, 0.0, 0.03);
    const Snapshot<F> fb(f);
    pc::FusionOutcome outcome = pc::FusionOutcome::kRejected;
    const Status s = f.add(v, inliers, rms, &outcome);
    if (s != Status::kOk) PVCOAT_FUZZ_CHECK(fb.same(f));
    check_fusion(f);
  }
}

template <typename Scalar>
void estimator(Input& in) {
  using V = pvcoat::Vector3<Scalar>;
  using E = pc::PanelEstimator<Scalar, kMaxPts, pc::SequenceSampler>;
  static E est;
  static std::array<V, 2 * kMaxPts> cloud;
  est = E(in.byte());
  pc::PanelEstimatorConfig<Scalar> cfg;
  cfg.ransac = make_ransac_options<Scalar>(in);
  cfg.corners = make_corner_options<Scalar>(in);
  (void)est.configure(cfg);
  const int frames = in.integer(1, 4);
  const int w = in.integer(4, 24);
  for (int f = 0; f < frames; ++f) {
    const int n = w * in.integer(1, (2 * kMaxPts) / w);
    make_cloud(in, cloud.data(), n);
    const auto pose = make_pose<Scalar>(in);
    const int h = n / w;
    pc::PixelBox box{in.integer(0, w - 1), in.integer(0, h - 1), w, h};
    pc::DetectionReport<Scalar> rep;
    const Status s = est.update(cloud.data(), w, h, box, pose, rep);
    PVCOAT_FUZZ_CHECK(s == rep.status);
    if (s == Status::kOk) {
      check_plane_estimate(rep.plane, cfg.validate() == Status::kOk ? cfg.ransac : pc::RansacOptions<Scalar>{},
                           est.fitter().points_w(), est.fitter().point_count());
      for (const auto& c : rep.corners.corners_w) PVCOAT_FUZZ_CHECK(c.allFinite());
    }
    check_fusion(est.fusion());
    if (est.converged()) {
      pvcoat::geometry::Panel<Scalar> p;
      PVCOAT_FUZZ_CHECK(est.panel(p) == Status::kOk);
    }
  }
}

template <typename Scalar>
void run(Input& in, int mode) {
  switch (mode) {
    case 0: case 1: ransac_and_corners<Scalar>(in); break;
    case 2: corners_direct<Scalar>(in); break;
    case 3: rectangle<Scalar>(in); break;
    case 4: fusion<Scalar>(in); break;
    default: estimator<Scalar>(in); break;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Input in(data, size);
  const int sel = in.integer(0, 11);
  if (sel < 6) {
    run<float>(in, sel);
  } else {
    run<double>(in, sel - 6);
  }
  return 0;
}
