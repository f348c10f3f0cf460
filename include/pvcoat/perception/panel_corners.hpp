// pvcoat/perception/panel_corners.hpp — the panel's four corners from the
// inliers of its plane: project onto the plane, take the convex hull, fit the
// minimum-area enclosing rectangle, check it against the panel's known size.
//
// The paper (Sec. III, Detection) "identifies four extreme points from the main
// connected component within the plane mask". Four extreme points of a noisy
// cloud wander along the panel's edges; a rectangle fitted to the whole
// outline uses every edge point and is the shape a PV panel has, so here the
// corners are those of the minimum-area enclosing rectangle
// (min_area_rectangle.hpp), which the known panel size then validates.
//
// The hull is taken of the support points of the projected cloud in
// `Directions` evenly spaced directions (at most that many points, so
// geometry::convex_hull's fixed-size insertion sort stays cheap for any
// cloud). The caliper rectangle of that hull fixes the orientation; its
// extents are then recomputed over every inlier (trimmed, see
// PanelCornerOptions::trim), and a second pass repeats both on the points near
// the first rectangle. Corners are returned in world coordinates on the
// plane, counter-clockwise seen from above, the long side first.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <limits>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/geometry/convex_hull.hpp"
#include "pvcoat/geometry/panel.hpp"
#include "pvcoat/geometry/plane.hpp"
#include "pvcoat/perception/min_area_rectangle.hpp"

namespace pvcoat::perception {

template <typename Scalar>
struct PanelCornerOptions {
  /// Expected panel sides (m); the paper's panel by default (Sec. II-B).
  Scalar expected_length_m = Scalar(2.3);
  Scalar expected_width_m = Scalar(1.1);
  /// Accepted absolute error of each side (m). A partly seen panel is shorter;
  /// a panel merged with a coplanar neighbour is far longer.
  Scalar tolerance_m = Scalar(0.2);
  bool check_size = true;
  /// Robust outline: each side of the rectangle rests on the (trim + 1)-th
  /// most extreme point, not the most extreme one, and a second pass keeps
  /// only points within gate_margin_m of the first rectangle. A stray point
  /// that happens to lie in the plane (an outlier depth on a ground ray, a
  /// neighbouring object) then neither enlarges nor turns the rectangle: the
  /// paper's "main connected component" by other means.
  int trim = 2;
  Scalar gate_margin_m = Scalar(0.05);

  Status validate() const {
    if (!is_finite(expected_length_m) || !is_finite(expected_width_m) || !is_finite(tolerance_m) ||
        !is_finite(gate_margin_m)) {
      return Status::kNonFinite;
    }
    if (!(expected_width_m > Scalar(0)) || !(expected_length_m >= expected_width_m) ||
        !(tolerance_m >= Scalar(0)) || trim < 0 || trim > kMaxTrim || !(gate_margin_m > Scalar(0))) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
  static constexpr int kMaxTrim = 7;
};

template <typename Scalar>
struct PanelCorners {
  std::array<Vector3<Scalar>, 4> corners_w{};  // on the plane, CCW from above, long side 0 -> 1
  geometry::Plane<Scalar> plane{};
  Vector3<Scalar> centre_w = Vector3<Scalar>::Zero();
  Vector3<Scalar> long_axis_w = Vector3<Scalar>::UnitX();  // unit, in the plane
  Scalar length_m = Scalar(0);  // long side
  Scalar width_m = Scalar(0);   // short side
  int hull_size = 0;
};

/// The (trim + 1)-th largest of the values pushed (the largest for trim 0; the
/// smallest seen when fewer were pushed): a running top-k in a fixed array.
template <typename Scalar>
class TrimmedExtent {
 public:
  explicit TrimmedExtent(int trim) : k_(trim + 1) {}
  void push(Scalar x) {
    if (n_ == k_ && !(x > top_[static_cast<std::size_t>(n_ - 1)])) return;
    int i = n_ < k_ ? n_++ : n_ - 1;
    while (i > 0 && top_[static_cast<std::size_t>(i - 1)] < x) {
      top_[static_cast<std::size_t>(i)] = top_[static_cast<std::size_t>(i - 1)];
      --i;
    }
    top_[static_cast<std::size_t>(i)] = x;
  }
  Scalar value() const { return n_ > 0 ? top_[static_cast<std::size_t>(n_ - 1)] : Scalar(0); }

 private:
  std::array<Scalar, PanelCornerOptions<Scalar>::kMaxTrim + 1> top_{};
  int k_ = 1, n_ = 0;
};

/// An orthonormal in-plane basis (u, v) with (u, v, normal) right-handed, u
/// the projection of world x (or of y for a plane facing along x).
template <typename Scalar>
inline void plane_basis(const Vector3<Scalar>& n, Vector3<Scalar>& u, Vector3<Scalar>& v) {
  const Vector3<Scalar> ref =
      std::abs(n.x()) < Scalar(0.9) ? Vector3<Scalar>::UnitX() : Vector3<Scalar>::UnitY();
  u = (ref - n * n.dot(ref)).normalized();
  v = n.cross(u);
}

/// Corners of the panel whose inliers are pts[0..n-1] on `plane` (world
/// frame). kDegenerate for fewer than 3 points or a cloud without area;
/// kNonFinite; kInvalidParameter for a bad size check; kOutOfRange when the
/// rectangle's sides miss the expected size. `out` is written only on kOk.
template <typename Scalar, int Directions = 64>
inline Status extract_panel_corners(const geometry::Plane<Scalar>& plane, const Vector3<Scalar>* pts,
                                    int n, const PanelCornerOptions<Scalar>& opt,
                                    PanelCorners<Scalar>& out) {
  static_assert(Directions >= 8, "the support-point hull needs at least 8 directions");
  constexpr std::size_t kDir = static_cast<std::size_t>(Directions);
  if (pts == nullptr || n < 3) return Status::kDegenerate;
  if (!all_finite(plane.normal_w) || !is_finite(plane.offset_m)) return Status::kNonFinite;
  const Status cs = opt.validate();
  if (cs != Status::kOk) return cs;
  const Vector3<Scalar> nrm = plane.normal_w.normalized();
  Vector3<Scalar> centroid = Vector3<Scalar>::Zero();
  for (int i = 0; i < n; ++i) {
    if (!all_finite(pts[i])) return Status::kNonFinite;
    centroid += pts[i];
  }
  centroid /= static_cast<Scalar>(n);
  const Vector3<Scalar> o = centroid - nrm * (nrm.dot(centroid) - plane.offset_m);
  Vector3<Scalar> u, v;
  plane_basis(nrm, u, v);
  auto proj = [&](const Vector3<Scalar>& p) {
    const Vector3<Scalar> d = p - o;
    return Vector2<Scalar>(d.dot(u), d.dot(v));
  };

  // One outline pass over the points inside `gate` (all points for nullptr):
  // support points in K directions, their hull, the caliper rectangle's
  // orientation, trimmed extents along it.
  auto outline = [&](const Rectangle2<Scalar>* gate, Rectangle2<Scalar>& r, int& h) -> Status {
    auto inside = [&](const Vector2<Scalar>& q) {
      if (gate == nullptr) return true;
      const Vector2<Scalar> d = q - gate->centre;
      return std::abs(d.dot(gate->axis)) <= gate->half_a + opt.gate_margin_m &&
             std::abs(d.dot(gate->perp())) <= gate->half_b + opt.gate_margin_m;
    };
    std::array<Vector2<Scalar>, kDir> dirs, support;
    std::array<Scalar, kDir> best;
    for (std::size_t k = 0; k < kDir; ++k) {
      const Scalar ang = Scalar(2) * kPi<Scalar> * static_cast<Scalar>(k) / static_cast<Scalar>(kDir);
      dirs[k] = Vector2<Scalar>(std::cos(ang), std::sin(ang));
      best[k] = -std::numeric_limits<Scalar>::infinity();
    }
    int used = 0;
    for (int i = 0; i < n; ++i) {
      const Vector2<Scalar> q = proj(pts[i]);
      if (!inside(q)) continue;
      ++used;
      for (std::size_t k = 0; k < kDir; ++k) {
        const Scalar sc = q.dot(dirs[k]);
        if (sc > best[k]) {
          best[k] = sc;
          support[k] = q;
        }
      }
    }
    if (used < 3) return Status::kDegenerate;
    std::array<Vector2<Scalar>, kDir> hull;
    h = geometry::convex_hull(support, hull);
    if (h < 3) return Status::kDegenerate;
    Rectangle2<Scalar> rect;
    const Status rs = min_area_rectangle(hull.data(), h, rect);
    if (rs != Status::kOk) return rs;
    const Vector2<Scalar> a = rect.axis, b = rect.perp();
    TrimmedExtent<Scalar> ea_hi(opt.trim), ea_lo(opt.trim), eb_hi(opt.trim), eb_lo(opt.trim);
    for (int i = 0; i < n; ++i) {
      const Vector2<Scalar> q = proj(pts[i]);
      if (!inside(q)) continue;
      const Scalar sa = q.dot(a), sb = q.dot(b);
      ea_hi.push(sa);
      ea_lo.push(-sa);
      eb_hi.push(sb);
      eb_lo.push(-sb);
    }
    const Scalar a_hi = ea_hi.value(), a_lo = -ea_lo.value(), b_hi = eb_hi.value(), b_lo = -eb_lo.value();
    r.centre = Scalar(0.5) * (a_lo + a_hi) * a + Scalar(0.5) * (b_lo + b_hi) * b;
    r.axis = a;
    r.half_a = Scalar(0.5) * (a_hi - a_lo);
    r.half_b = Scalar(0.5) * (b_hi - b_lo);
    return (r.half_a > Scalar(0) && r.half_b > Scalar(0)) ? Status::kOk : Status::kDegenerate;
  };
  Rectangle2<Scalar> first, r;
  int h = 0;
  Status st = outline(nullptr, first, h);
  if (st != Status::kOk) return st;
  st = outline(&first, r, h);
  if (st != Status::kOk) return st;
  if (r.half_b > r.half_a) {  // long side first: rotate the frame by +90 deg (keeps CCW)
    const Vector2<Scalar> b = r.perp();
    r.axis = b;
    const Scalar t = r.half_a;
    r.half_a = r.half_b;
    r.half_b = t;
  }
  const Scalar length = Scalar(2) * r.half_a, width = Scalar(2) * r.half_b;
  if (opt.check_size && (std::abs(length - opt.expected_length_m) > opt.tolerance_m ||
                        std::abs(width - opt.expected_width_m) > opt.tolerance_m)) {
    return Status::kOutOfRange;
  }
  PanelCorners<Scalar> pc;
  for (int k = 0; k < 4; ++k) {
    const Vector2<Scalar> c = r.corner(k);
    pc.corners_w[static_cast<std::size_t>(k)] = o + c.x() * u + c.y() * v;
  }
  pc.plane.normal_w = nrm;
  pc.plane.offset_m = plane.offset_m;
  pc.centre_w = o + r.centre.x() * u + r.centre.y() * v;
  pc.long_axis_w = r.axis.x() * u + r.axis.y() * v;
  pc.length_m = length;
  pc.width_m = width;
  pc.hull_size = h;
  out = pc;
  return Status::kOk;
}

/// The geometry::Panel of extracted corners (Panel::from_corners statuses).
template <typename Scalar>
inline Status to_panel(const PanelCorners<Scalar>& pc, geometry::Panel<Scalar>& panel) {
  return panel.from_corners(pc.corners_w);
}

}  // namespace pvcoat::perception
