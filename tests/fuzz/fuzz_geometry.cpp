// tests/fuzz/fuzz_geometry.cpp — libFuzzer target for pvcoat/geometry: convex
// polygons, the convex hull, disc/polygon overlap, the plane fit, Panel
// (from_corners, from_centre, translated, rotor_view) and PanelArray.
//
// The first byte picks float or double and the entry point; every number then
// comes from fuzz_input.hpp (ranged, IEEE specials or raw bits). Invariants:
//  - Rejected calls (any Status but kOk) leave the callee and its outputs
//    byte for byte as they were (core/status.hpp).
//  - ConvexPolygon on kOk: 3..n vertices, strictly left turns (CCW, convex),
//    unit edge normals, a finite area > 0 no larger than the inputs' bounding
//    box, vertices taken from the input, and the input loop's shoelace area
//    (cleaning is exact in area: duplicates, straight points and zero-width
//    spikes are dropped, nothing is moved).
//  - Overlap on kOk: alpha finite in [0, 1] (a fraction of the rotor's area);
//    the area finite in [0, min(pi r^2, polygon area)] (an intersection is no
//    larger than either set); alpha = 1 for a disc inside every edge line and
//    0 for a disc beyond one; the fast paths agree with the general
//    Green's-theorem sum (both are exact: they differ only by rounding).
//  - convex_hull: k in [0, N]; for finite input of sane size the hull is CCW
//    and convex, made of input points, and contains every input point.
//  - fit_plane on kOk: unit normal with n_z >= the option's min (a surface a
//    rotor can be above), finite offset and RMS.
//  - Panel on kOk: unit normal, finite corners on the fitted plane, a finite
//    quadrilateral footprint of positive area, RMS <= the limit asked; the
//    same corners in any of the 24 orders give the same panel (perception
//    delivers corners unordered). rotor_view / PanelArray::rotor_view on kOk:
//    alpha in [0, 1], finite h and point below, `above` iff h > 0 and alpha > 0.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>

#include "fuzz/fuzz_input.hpp"
#include "pvcoat/geometry.hpp"

namespace {

using pvcoat::Status;
using pvcoat::fuzz::Input;
using pvcoat::fuzz::as;
using pvcoat::fuzz::num;
using pvcoat::fuzz::vec3;
using pvcoat::fuzz::eps;
using pvcoat::fuzz::finite;
using pvcoat::fuzz::Snapshot;
namespace g = pvcoat::geometry;




template <typename Scalar>
pvcoat::Vector2<Scalar> vec2(Input& in, double lo, double hi) {
  const Scalar x = num<Scalar>(in, lo, hi);
  const Scalar y = num<Scalar>(in, lo, hi);
  return pvcoat::Vector2<Scalar>(x, y);
}




/// Invariants of a stored polygon (see the header comment).
template <typename Scalar, int Cap>
void check_polygon(const g::ConvexPolygon<Scalar, Cap>& p) {
  using P = pvcoat::Vector2<Scalar>;
  const int m = p.size();
  PVCOAT_FUZZ_CHECK(m >= 3 && m <= Cap);
  PVCOAT_FUZZ_CHECK(finite(p.area()) && p.area() > Scalar(0));
  PVCOAT_FUZZ_CHECK(p.bounding_centre().allFinite() && finite(p.bounding_radius()));
  for (int i = 0; i < m; ++i) {
    const P& a = p.vertex(i);
    const P& b = p.vertex((i + 1) % m);
    const P& c = p.vertex((i + 2) % m);
    PVCOAT_FUZZ_CHECK(a.allFinite());
    PVCOAT_FUZZ_CHECK(g::cross2<Scalar>(b - a, c - b) > Scalar(0));
    PVCOAT_FUZZ_CHECK(std::abs(p.edge_normal(i).norm() - Scalar(1)) <= Scalar(16) * eps<Scalar>());
    PVCOAT_FUZZ_CHECK(finite(p.edge_offset(i)));
  }
}

template <typename Scalar, int Cap>
void polygon_and_overlap(Input& in) {
  using P = pvcoat::Vector2<Scalar>;
  using Poly = g::ConvexPolygon<Scalar, Cap>;
  Poly poly;
  // A first (valid) square so that a rejection has content to keep.
  if (in.flag()) {
    const std::array<P, 4> sq = {P(0, 0), P(1, 0), P(1, 1), P(0, 1)};
    PVCOAT_FUZZ_CHECK(poly.assign(sq) == Status::kOk);
  }
  const int n = in.integer(0, Cap + 1);
  std::array<P, Cap + 2> pts;
  const double span = in.in_range(1e-6, 50.0);
  const int shape = in.integer(0, 2);
  const double cx = in.in_range(-100.0, 100.0), cy = in.in_range(-100.0, 100.0);
  for (int i = 0; i < n; ++i) {
    if (shape == 0) {  // free points
      pts[static_cast<std::size_t>(i)] = vec2<Scalar>(in, -span, span);
    } else {  // points on a circle, in order (convex), with fuzzed jitter
      const double ang = 2.0 * 3.14159265358979323846 * i / n * (shape == 1 ? 1.0 : -1.0);
      const double jx = in.number(-1e-3, 1e-3), jy = in.number(-1e-3, 1e-3);
      pts[static_cast<std::size_t>(i)] =
          P(as<Scalar>(cx + span * std::cos(ang) + jx), as<Scalar>(cy + span * std::sin(ang) + jy));
    }
  }
  const Snapshot<Poly> before(poly);
  const Status s = poly.assign(pts.data(), n);
  if (s != Status::kOk) {
    PVCOAT_FUZZ_CHECK(before.same(poly));
  } else {
    check_polygon(poly);
    PVCOAT_FUZZ_CHECK(poly.size() <= n);
    // Cleaning removes vertices, never moves one, and is exact in area: the
    // stored loop's area is the input loop's shoelace area (duplicates, straight
    // points and zero-width spikes add none), up to the cleaning tolerance.
    P lo = pts[0], hi = pts[0];
    Scalar shoelace = Scalar(0);
    for (int i = 0; i < n; ++i) {
      const P& a = pts[static_cast<std::size_t>(i)];
      lo = lo.cwiseMin(a);
      hi = hi.cwiseMax(a);
      shoelace += g::cross2<Scalar>(a - pts[0], pts[static_cast<std::size_t>((i + 1) % n)] - pts[0]);
    }
    const Scalar extent = (hi - lo).maxCoeff();
    PVCOAT_FUZZ_CHECK(poly.area() <= (hi - lo).prod() * (Scalar(1) + Scalar(64) * eps<Scalar>()));
    PVCOAT_FUZZ_CHECK(std::abs(Scalar(0.5) * std::abs(shoelace) - poly.area()) <=
                      Scalar(1024) * eps<Scalar>() * static_cast<Scalar>(n) * extent * extent);
    for (int i = 0; i < poly.size(); ++i) {
      bool member = false;
      for (int j = 0; j < n; ++j) member = member || poly.vertex(i) == pts[static_cast<std::size_t>(j)];
      PVCOAT_FUZZ_CHECK(member);
    }
  }

  // Overlap queries against whatever the polygon holds now.
  const int queries = in.integer(1, 8);
  for (int q = 0; q < queries; ++q) {
    const P c = vec2<Scalar>(in, -3.0 * span - 1.0, 3.0 * span + 1.0) + P(as<Scalar>(cx), as<Scalar>(cy));
    const Scalar r = num<Scalar>(in, 1e-3, 3.0 * span + 1.0);
    Scalar area = Scalar(-7), alpha = Scalar(-7);
    const Status sa = g::disc_polygon_overlap_area(c, r, poly, area);
    const Status sf = g::disc_polygon_overlap_fraction(c, r, poly, alpha);
    PVCOAT_FUZZ_CHECK(sa == sf);
    if (sa != Status::kOk) {
      PVCOAT_FUZZ_CHECK(area == Scalar(-7) && alpha == Scalar(-7));
      continue;
    }
    const Scalar disc = pvcoat::kPi<Scalar> * (r * r);  // as the library rounds it
    PVCOAT_FUZZ_CHECK(finite(area) && finite(alpha) && finite(disc));
    PVCOAT_FUZZ_CHECK(alpha >= Scalar(0) && alpha <= Scalar(1));
    PVCOAT_FUZZ_CHECK(area >= Scalar(0) && area <= disc);
    // No larger than the polygon (relative to the disc: the computation's scale).
    PVCOAT_FUZZ_CHECK(area <= poly.area() + Scalar(1e3) * eps<Scalar>() * disc);
    // Signed distance beyond the farthest edge line, from each edge's end
    // nearer c, with a margin of its rounding (eps |c - v|).
    Scalar dmax = -std::numeric_limits<Scalar>::infinity(), margin = r * Scalar(1e-3);
    for (int i = 0; i < poly.size(); ++i) {
      const P di = c - poly.vertex(i), dj = c - poly.vertex((i + 1) % poly.size());
      const P& dn = di.squaredNorm() <= dj.squaredNorm() ? di : dj;
      dmax = std::max(dmax, poly.edge_normal(i).dot(dn));
      margin = std::max(margin, Scalar(16) * eps<Scalar>() * dn.norm());
    }
    if (dmax <= -r - margin) PVCOAT_FUZZ_CHECK(alpha >= Scalar(1) - Scalar(1e-3));
    if (dmax >= r + margin) PVCOAT_FUZZ_CHECK(alpha <= Scalar(1e-3));
    // Polygon inside the disc: the polygon's own area.
    bool all_in = true;
    for (int i = 0; i < poly.size(); ++i) all_in = all_in && (poly.vertex(i) - c).norm() <= r * Scalar(0.999);
    if (all_in) {
      PVCOAT_FUZZ_CHECK(std::abs(area - poly.area()) <= Scalar(1e-3) * disc);
    }
    // The general Green's-theorem sum gives the same area as the fast paths.
    Scalar sum = Scalar(0);
    for (int i = 0; i < poly.size(); ++i) {
      sum += g::detail::disc_triangle_area<Scalar>(poly.vertex(i) - c, poly.vertex((i + 1) % poly.size()) - c,
                                                   r * r);
    }
    // Both lose eps |c - v| in an edge line's position (v the end of an edge
    // crossing the disc nearer c), 2 r eps |c - v| of area: the float
    // vertices are only that precise relative to c.
    Scalar reach = Scalar(0);
    for (int i = 0; i < poly.size(); ++i) {
      const P di = c - poly.vertex(i), dj = c - poly.vertex((i + 1) % poly.size());
      // The line's distance from its nearer end, widened by that end's
      // rounding: measured from the far end a line through the disc can
      // seem 0.06 m away (float, vertices at 1e6 m, a 1 mm disc).
      const P& dn = di.squaredNorm() <= dj.squaredNorm() ? di : dj;
      if (std::abs(poly.edge_normal(i).dot(dn)) <= Scalar(2) * r + Scalar(16) * eps<Scalar>() * dn.norm()) {
        reach = std::max(reach, dn.norm());
      }
    }
    const Scalar tol = (std::is_same<Scalar, float>::value ? Scalar(2e-4) : Scalar(1e-9)) * disc +
                       Scalar(256) * eps<Scalar>() * r * reach;
    PVCOAT_FUZZ_CHECK(finite(sum));
    PVCOAT_FUZZ_CHECK(std::abs(pvcoat::clamp(sum, Scalar(0), disc) - area) <= tol);
  }
}

template <typename Scalar>
void hull(Input& in) {
  using P = pvcoat::Vector2<Scalar>;
  constexpr std::size_t N = 7;
  std::array<P, N> pts, h;
  const double span = in.in_range(1e-3, 1e3);
  bool sane = true;
  for (std::size_t i = 0; i < N; ++i) {
    // Repeat an earlier point sometimes: duplicates are a degenerate case.
    if (i > 0 && in.integer(0, 5) == 0) {
      pts[i] = pts[static_cast<std::size_t>(in.integer(0, static_cast<int>(i) - 1))];
    } else {
      pts[i] = vec2<Scalar>(in, -span, span);
    }
    sane = sane && pts[i].allFinite() && pts[i].cwiseAbs().maxCoeff() <= Scalar(1e6);
    // Coordinates near the denormals make the chain's cross products underflow
    // to 0 (taken as collinear): reported, not checked here.
    for (int c = 0; c < 2; ++c) {
      const Scalar x = std::abs(pts[i](c));
      sane = sane && (x == Scalar(0) || x >= std::sqrt(std::numeric_limits<Scalar>::min()));
    }
  }
  const int k = g::convex_hull(pts, h);
  PVCOAT_FUZZ_CHECK(k >= 0 && k <= static_cast<int>(N));
  if (!sane || k < 3) return;
  Scalar scale = Scalar(0);
  for (const P& p : pts) scale = std::max(scale, p.cwiseAbs().maxCoeff());
  const Scalar tol = Scalar(64) * eps<Scalar>() * scale * scale;
  for (int i = 0; i < k; ++i) {
    const P& a = h[static_cast<std::size_t>(i)];
    const P& b = h[static_cast<std::size_t>((i + 1) % k)];
    const P& c = h[static_cast<std::size_t>((i + 2) % k)];
    // Left turns up to rounding: the chain decides on differences taken from
    // other vertices, so a sliver below eps of the extent may turn either way here.
    PVCOAT_FUZZ_CHECK(g::cross2<Scalar>(b - a, c - b) >= -tol);
    bool member = false;
    for (const P& p : pts) member = member || p == a;
    PVCOAT_FUZZ_CHECK(member);
    for (const P& p : pts) PVCOAT_FUZZ_CHECK(g::cross2<Scalar>(b - a, p - a) >= -tol);
  }
}

template <typename Scalar>
void check_panel(const g::Panel<Scalar>& p, Scalar max_rms) {
  PVCOAT_FUZZ_CHECK(p.valid());
  const auto& pl = p.plane();
  PVCOAT_FUZZ_CHECK(pl.normal_w.allFinite() && finite(pl.offset_m));
  PVCOAT_FUZZ_CHECK(std::abs(pl.normal_w.norm() - Scalar(1)) <= Scalar(16) * eps<Scalar>());
  PVCOAT_FUZZ_CHECK(pl.normal_w.z() >= Scalar(0.259) - Scalar(8) * eps<Scalar>());
  PVCOAT_FUZZ_CHECK(finite(p.fit_rms_m()) && p.fit_rms_m() >= Scalar(0) && p.fit_rms_m() <= max_rms);
  PVCOAT_FUZZ_CHECK(p.footprint().size() == 4);
  check_polygon(p.footprint());
  Scalar scale = std::abs(pl.offset_m);
  for (const auto& c : p.corners_w()) scale = std::max(scale, c.cwiseAbs().maxCoeff());
  for (const auto& c : p.corners_w()) {
    PVCOAT_FUZZ_CHECK(c.allFinite());
    // On the plane (the vertical projection's rounding, relative to the coordinates).
    PVCOAT_FUZZ_CHECK(std::abs(pl.signed_distance_m(c)) <= Scalar(64) * eps<Scalar>() * (scale + Scalar(1)) /
                                                               pl.normal_w.z());
  }
  PVCOAT_FUZZ_CHECK(finite(p.tilt_rad()));
}

template <typename Scalar>
void check_view(const g::RotorView<Scalar>& v) {
  PVCOAT_FUZZ_CHECK(finite(v.h_m) && finite(v.alpha) && v.point_below_w.allFinite());
  PVCOAT_FUZZ_CHECK(v.alpha >= Scalar(0) && v.alpha <= Scalar(1));
  PVCOAT_FUZZ_CHECK(v.above == (v.h_m > Scalar(0) && v.alpha > Scalar(0)));
}

/// Four corners: a fuzzed rectangle (tilt, yaw, centre) with fuzzed noise, or free points.
template <typename Scalar>
std::array<pvcoat::Vector3<Scalar>, 4> corners(Input& in) {
  using V = pvcoat::Vector3<Scalar>;
  std::array<V, 4> c;
  if (in.flag()) {
    for (auto& x : c) x = vec3<Scalar>(in, -5.0, 5.0);
    return c;
  }
  const double far = in.flag() ? 1e5 : 10.0;
  const double cx = in.number(-far, far), cy = in.number(-far, far), cz = in.number(-far, far);
  const double w = in.number(0.0, 3.0), l = in.number(0.0, 3.0);
  const double tilt = in.number(0.0, 1.4), yaw = in.number(-3.2, 3.2), noise = in.in_range(0.0, 0.05);
  const double a[3] = {std::cos(yaw), std::sin(yaw), 0.0};
  const double b[3] = {-std::sin(yaw) * std::cos(tilt), std::cos(yaw) * std::cos(tilt), std::sin(tilt)};
  const double sa[4] = {-0.5, 0.5, 0.5, -0.5}, sb[4] = {-0.5, -0.5, 0.5, 0.5};
  for (std::size_t k = 0; k < 4; ++k) {
    double p[3];
    const double ctr[3] = {cx, cy, cz};
    for (int i = 0; i < 3; ++i) p[i] = ctr[i] + sa[k] * w * a[i] + sb[k] * l * b[i] + noise * in.in_range(-1.0, 1.0);
    c[k] = V(as<Scalar>(p[0]), as<Scalar>(p[1]), as<Scalar>(p[2]));
  }
  return c;
}

template <typename Scalar>
void panel(Input& in) {
  using V = pvcoat::Vector3<Scalar>;
  using Pn = g::Panel<Scalar>;
  Pn p;
  const bool prefilled = in.flag();
  if (prefilled) {
    PVCOAT_FUZZ_CHECK(p.from_centre(V(0, 0, 0), Scalar(2.3), Scalar(1.1), Scalar(0.2)) == Status::kOk);
  }
  const std::array<V, 4> c = corners<Scalar>(in);
  const Scalar max_rms = in.flag() ? Pn::kDefaultMaxRms : num<Scalar>(in, 0.0, 0.2);
  Snapshot<Pn> before(p);
  const Status s = p.from_corners(c, max_rms);
  if (s != Status::kOk) {
    PVCOAT_FUZZ_CHECK(before.same(p));
  } else {
    check_panel(p, max_rms);
    // Any order of the same corners gives the same panel.
    const int perm = in.integer(0, 23);
    std::array<int, 4> ix = {0, 1, 2, 3};
    int r = perm;
    for (int i = 3; i > 0; --i) {
      std::swap(ix[static_cast<std::size_t>(i)], ix[static_cast<std::size_t>(r % (i + 1))]);
      r /= i + 1;
    }
    std::array<V, 4> cp;
    for (std::size_t k = 0; k < 4; ++k) cp[k] = c[static_cast<std::size_t>(ix[k])];
    // Summation order changes the rounding only; the RMS is the root of the
    // scatter's smallest eigenvalue, whose rounding is eps times the largest:
    // sqrt(eps) times the corners' extent in the RMS.
    Scalar scale = Scalar(1), extent = Scalar(0);
    for (const auto& x : c) {
      scale = std::max(scale, x.cwiseAbs().maxCoeff());
      for (const auto& y : c) extent = std::max(extent, (x - y).norm());
    }
    // The normal's rounding: the scatter's (about eps scale extent per entry)
    // over the gap to the in-plane eigenvalue (Davis-Kahan: a sliver's normal
    // is poorly conditioned).
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& x : c) mean += x.template cast<double>() / 4.0;
    for (const auto& x : c) {
      const Eigen::Vector3d d = x.template cast<double>() - mean;
      scatter += d * d.transpose();
    }
    const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvalues();
    const double e = static_cast<double>(eps<Scalar>());
    const double d_scatter = 64.0 * e * static_cast<double>(scale) * static_cast<double>(extent);
    const double gap = ev(1) - ev(0);
    const double tol_d = 4.0 * d_scatter / (gap > 0.0 ? gap : 1e-300);
    const Scalar tol_n = as<Scalar>(std::min(2.0, tol_d + 64.0 * e));
    Pn q;
    const Status sq = q.from_corners(cp, max_rms + Scalar(4) * std::sqrt(eps<Scalar>()) * extent);
    if (sq != Status::kOk) {
      // Only a fit near one of fit_plane's thresholds (collinear: ev1 against
      // 1e3 eps of the spread; steepness: n_z against 0.259) may flip with the
      // summation order; the footprint is a sorted hull, the same in any order.
      const double spread = ev.sum();
      const bool near_collinear = ev(1) <= 1e4 * e * spread + 16.0 * d_scatter;
      const bool near_steep = std::abs(static_cast<double>(p.plane().normal_w.z()) - 0.259) <= tol_d + 1e-3;
      PVCOAT_FUZZ_CHECK(near_collinear || near_steep);
      return;
    }
    PVCOAT_FUZZ_CHECK((q.plane().normal_w - p.plane().normal_w).norm() <= tol_n);
    PVCOAT_FUZZ_CHECK(std::abs(q.footprint().area() - p.footprint().area()) <=
                      Scalar(64) * eps<Scalar>() * scale * scale);
    for (const auto& qc : q.corners_w()) {
      Scalar best = std::numeric_limits<Scalar>::infinity();
      for (const auto& pc : p.corners_w()) best = std::min(best, (qc - pc).norm());
      PVCOAT_FUZZ_CHECK(best <= (tol_n + Scalar(64) * eps<Scalar>()) * scale * Scalar(4));
    }
  }
  if (!p.valid()) {
    g::RotorView<Scalar> v;
    PVCOAT_FUZZ_CHECK(p.rotor_view(V(0, 0, 1), Scalar(0.1), v) == Status::kNotInitialized);
    return;
  }
  // Rotor views and translations.
  const int queries = in.integer(1, 6);
  for (int k = 0; k < queries; ++k) {
    const V rotor = p.corners_w()[static_cast<std::size_t>(in.integer(0, 3))] + vec3<Scalar>(in, -3.0, 3.0);
    const Scalar radius = num<Scalar>(in, 1e-3, 1.0);
    g::RotorView<Scalar> v;
    v.h_m = Scalar(-7);
    const Snapshot<g::RotorView<Scalar>> vb(v);
    const Status sv = p.rotor_view(rotor, radius, v);
    if (sv == Status::kOk) {
      check_view(v);
    } else {
      PVCOAT_FUZZ_CHECK(vb.same(v));
    }
    Pn moved = p;
    const Snapshot<Pn> mb(moved);
    const V d = vec3<Scalar>(in, -10.0, 10.0);
    const Status st = p.translated(d, moved);
    if (st == Status::kOk) {
      check_panel(moved, p.fit_rms_m());  // a translation keeps the fit
    } else {
      PVCOAT_FUZZ_CHECK(mb.same(moved));
    }
  }
}

template <typename Scalar>
void panel_from_centre(Input& in) {
  using V = pvcoat::Vector3<Scalar>;
  g::Panel<Scalar> p;
  const V c = vec3<Scalar>(in, -100.0, 100.0);
  const Scalar w = num<Scalar>(in, 0.0, 5.0), l = num<Scalar>(in, 0.0, 5.0);
  const Scalar tilt = num<Scalar>(in, 0.0, 1.6), yaw = num<Scalar>(in, -10.0, 10.0);
  const Snapshot<g::Panel<Scalar>> before(p);
  const Status s = p.from_centre(c, w, l, tilt, yaw);
  if (s != Status::kOk) {
    PVCOAT_FUZZ_CHECK(before.same(p));
    return;
  }
  check_panel(p, g::Panel<Scalar>::kDefaultMaxRms);
  // The footprint of a w x l rectangle tilted by `tilt` has area w l cos(tilt).
  const Scalar expect = w * l * std::cos(tilt);
  const Scalar scale = Scalar(1) + c.cwiseAbs().maxCoeff() + w + l;
  PVCOAT_FUZZ_CHECK(std::abs(p.footprint().area() - expect) <=
                    (std::is_same<Scalar, float>::value ? Scalar(1e-4) : Scalar(1e-10)) * scale * scale);
}

template <typename Scalar>
void plane_fit(Input& in) {
  using V = pvcoat::Vector3<Scalar>;
  std::array<V, 12> pts;
  const int n = in.integer(0, 12);
  for (int i = 0; i < n; ++i) pts[static_cast<std::size_t>(i)] = vec3<Scalar>(in, -10.0, 10.0);
  g::PlaneFitOptions<Scalar> opt;
  if (in.flag()) opt.min_normal_z = num<Scalar>(in, -1.0, 1.0);
  g::Plane<Scalar> pl;
  pl.offset_m = Scalar(-7);
  const Snapshot<g::Plane<Scalar>> before(pl);
  Scalar rms = Scalar(-7);
  const Status s = g::fit_plane(pts.data(), n, pl, &rms, opt);
  if (s != Status::kOk) {
    PVCOAT_FUZZ_CHECK(before.same(pl) && rms == Scalar(-7));
    return;
  }
  PVCOAT_FUZZ_CHECK(pl.normal_w.allFinite() && finite(pl.offset_m) && finite(rms) && rms >= Scalar(0));
  PVCOAT_FUZZ_CHECK(std::abs(pl.normal_w.norm() - Scalar(1)) <= Scalar(16) * eps<Scalar>());
  PVCOAT_FUZZ_CHECK(pl.normal_w.z() >= opt.min_normal_z && pl.normal_w.z() >= Scalar(0));
}

template <typename Scalar>
void panel_array(Input& in) {
  using V = pvcoat::Vector3<Scalar>;
  using Arr = g::PanelArray<Scalar, 3>;
  Arr arr;
  const int n = in.integer(0, 4);
  for (int k = 0; k < n; ++k) {
    const Snapshot<Arr> before(arr);
    const Status s = arr.add_from_corners(corners<Scalar>(in));
    if (s != Status::kOk) PVCOAT_FUZZ_CHECK(before.same(arr));
  }
  const int queries = in.integer(1, 6);
  for (int k = 0; k < queries; ++k) {
    const V rotor = vec3<Scalar>(in, -6.0, 6.0);
    const Scalar radius = num<Scalar>(in, 1e-3, 1.0);
    g::RotorView<Scalar> v;
    v.h_m = Scalar(-7);
    const Snapshot<g::RotorView<Scalar>> vb(v);
    const Status s = arr.rotor_view(rotor, radius, v);
    if (s != Status::kOk) {
      PVCOAT_FUZZ_CHECK(vb.same(v));
      continue;
    }
    check_view(v);
    // Agrees with the single panel's own (checked) view when there is one panel.
    if (arr.panel_count() == 1) {
      g::RotorView<Scalar> w1;
      const Status s1 = arr.panel(0).rotor_view(rotor, radius, w1);
      PVCOAT_FUZZ_CHECK(s1 == Status::kOk);
      PVCOAT_FUZZ_CHECK(w1.above == v.above);
      PVCOAT_FUZZ_CHECK(std::abs(w1.alpha - v.alpha) <= Scalar(8) * eps<Scalar>());
    }
  }
}

template <typename Scalar>
void run(Input& in, int mode) {
  switch (mode) {
    case 0: polygon_and_overlap<Scalar, 8>(in); break;
    case 1: hull<Scalar>(in); break;
    case 2: panel<Scalar>(in); break;
    case 3: panel_from_centre<Scalar>(in); break;
    case 4: plane_fit<Scalar>(in); break;
    default: panel_array<Scalar>(in); break;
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
