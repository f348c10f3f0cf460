// pvcoat/geometry/disc_polygon_overlap.hpp — exact area of a disc intersected
// with a convex polygon, and the overlap fraction alpha = area / (pi r^2) of
// the paper's ground-effect model (paper Sec. IV-A, Fig. 4).
//
// Method (closed form, no sampling): the area of disc(c, r) ∩ P is the sum over
// the CCW edges (a, b) of the signed area of disc ∩ triangle(c, a, b) — the
// polygon form of Green's theorem. Each edge is split at its intersections with
// the circle; a piece inside the circle contributes its triangle cross(p, q)/2,
// a piece outside contributes the circular sector (r^2/2) angle(p, q). Every
// piece is bounded by the disc, so there is no cancellation between large
// triangles, and the degenerate cases reduce to zero-length or zero-angle
// pieces: centre on a vertex or edge (collinear pieces, zero cross and zero
// angle), tangency (a double root: the sector formula is continuous there),
// polygon inside the disc (all pieces inside: the shoelace area), disc inside
// the polygon (all sectors: pi r^2).
// Fast paths, exact as well: the disc beyond one edge line -> 0; the disc on
// the inner side of every edge line -> pi r^2 (first screened with one dot
// product per edge relative to the polygon's centre, whose verdicts beyond a
// rounding margin are the ones the exact distances give, so the result is the
// same bit for bit); exactly one edge line crossing
// the disc -> pi r^2 minus one circular segment, A = r^2 acos(d/r) - d sqrt(r^2 - d^2)
// (the circular-segment area: sector r^2 theta/2 minus the triangle under the chord).
//
// Precision: everything is computed relative to the disc centre, so that the
// error is relative to r, not to the coordinates' size. The edge-line distances
// are n_i . (c - v), v the edge's end nearer c, not n_i . c - o_i (at 100 m
// from the origin the latter loses eps 100 m, 1e-4 of alpha for a 0.1 m disc
// in float); the triangle pieces start from the nearer end likewise. The
// quadratic's discriminant B^2 - A C is evaluated as A r^2 - cross(a, d)^2 (Lagrange's
// identity |a|^2 |d|^2 - (a . d)^2 = cross(a, d)^2), whose two terms are of size
// |d|^2 r^2 instead of |d|^2 |a|^2: B^2 - A C lost eps (|a| / r)^2 of pi r^2.
//
// Accepted ranges (checked forms; kOutOfRange outside): r in [1e-4, 1e4] m,
// so that pi r^2 neither underflows nor overflows in float; the centre within
// 1e7 m of the origin per axis, so that squared distances to the polygon's
// vertices (within 1e6 m, convex_polygon.hpp) stay finite in float.
#pragma once

#include <cmath>
#include <limits>
#include <utility>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/geometry/convex_polygon.hpp"

namespace pvcoat::geometry {

/// Area of the part of a disc of radius r beyond a chord at signed distance d
/// from the centre (d in [-r, r]; d = r: 0, d = -r: the whole disc).
template <typename Scalar>
inline Scalar circular_segment_area(Scalar r, Scalar d) {
  const Scalar u = clamp(d / r, Scalar(-1), Scalar(1));
  return r * r * (std::acos(u) - u * std::sqrt(Scalar(1) - u * u));
}

namespace detail {

/// (r^2 / 2) times the signed angle from u to v (both relative to the centre).
template <typename Scalar>
inline Scalar sector_area(const Vector2<Scalar>& u, const Vector2<Scalar>& v, Scalar r2) {
  return Scalar(0.5) * r2 * std::atan2(cross2<Scalar>(u, v), u.dot(v));
}

/// Signed area of disc(0, r) ∩ triangle(0, a, b).
template <typename Scalar>
inline Scalar disc_triangle_area(const Vector2<Scalar>& a, const Vector2<Scalar>& b, Scalar r2) {
  // From the nearer end (the area is odd in the order): cross(a, d) and the
  // crossing points a + t d then lose eps |a| |d| and eps |a|, not eps of the
  // far end's distance (a float footprint with a 100 km edge had alpha off by
  // 2e-2 near its short edge).
  if (b.squaredNorm() < a.squaredNorm()) return -disc_triangle_area(b, a, r2);
  const Vector2<Scalar> d = b - a;
  const Scalar A = d.squaredNorm();
  if (!(A > Scalar(0))) return Scalar(0);
  // |a + t d|^2 = r^2  <=>  A t^2 + 2 B t + C = 0
  const Scalar B = a.dot(d);
  const Scalar C = a.squaredNorm() - r2;
  const Scalar ad = cross2<Scalar>(a, d);
  const Scalar disc = A * r2 - ad * ad;  // = B^2 - A C (Lagrange's identity)
  if (!(disc > Scalar(0))) return sector_area(a, b, r2);  // line misses or touches the circle
  const Scalar sq = std::sqrt(disc);
  // Roots without cancellation (Press et al., Numerical Recipes, Sec. 5.6).
  const Scalar q = B > Scalar(0) ? -(B + sq) : (sq - B);
  Scalar t1 = q / A, t2 = !exactly_equal(q, Scalar(0)) ? C / q : t1;
  if (t1 > t2) std::swap(t1, t2);
  if (t1 >= Scalar(1) || t2 <= Scalar(0)) return sector_area(a, b, r2);
  const Scalar ta = t1 > Scalar(0) ? t1 : Scalar(0);
  const Scalar tb = t2 < Scalar(1) ? t2 : Scalar(1);
  const Vector2<Scalar> p = a + ta * d;
  const Vector2<Scalar> q2 = a + tb * d;
  Scalar area = Scalar(0.5) * cross2<Scalar>(p, q2);
  if (t1 > Scalar(0)) area += sector_area(a, p, r2);
  if (t2 < Scalar(1)) area += sector_area(q2, b, r2);
  return area;
}

}  // namespace detail

/// Exact area of disc(centre, r) ∩ polygon, no input checks (r > 0 and finite
/// values are the caller's contract; see disc_polygon_overlap_area for the
/// checked form). Returns 0 for an empty polygon.
template <typename Scalar, int Capacity>
inline Scalar disc_polygon_overlap_area_unchecked(const Vector2<Scalar>& centre, Scalar r,
                                                  const ConvexPolygon<Scalar, Capacity>& poly) {
  const int n = poly.size();
  if (n < 3) return Scalar(0);
  const Scalar r2 = r * r;
  const Scalar disc_area = kPi<Scalar> * r2;
  // Screening: s_i = n_i . (c - m) - n_i . (v_i - m), m the bounding centre,
  // rounds by a few eps (|c - m| + |v_i - m|) plus the normal's eps |edge|
  // (edge <= 2 R); 64 eps (|c - m|_1 + R + r) bounds that and the exact
  // distances' own rounding below with room to spare, so a disc screened
  // inside (or beyond a line) is one the loop below finds inside (beyond).
  const Vector2<Scalar> dc = centre - poly.bounding_centre();
  const Scalar margin = Scalar(64) * std::numeric_limits<Scalar>::epsilon() *
                        (std::abs(dc.x()) + std::abs(dc.y()) + poly.bounding_radius() + r);
  const Scalar r_in = r + margin;
  bool inside = true;
  for (int i = 0; i < n; ++i) {
    const Scalar s = poly.edge_normal(i).dot(dc) - poly.edge_offset_from_centre(i);
    if (s >= r_in) return Scalar(0);
    inside = inside && s <= -r_in;
  }
  if (inside) return disc_area;
  // Fast paths from the signed distances to the edge lines (outside > 0).
  int crossing = 0;
  Scalar crossing_depth = Scalar(0);
  for (int i = 0; i < n; ++i) {
    // From the edge's nearer end: c - v rounds by eps |c - v|, and a long
    // edge's far end put 0.06 m of float rounding into a 9 m disc's depth.
    const Vector2<Scalar> di = centre - poly.vertex(i), dj = centre - poly.vertex(i + 1 == n ? 0 : i + 1);
    const Scalar s = poly.edge_normal(i).dot(di.squaredNorm() <= dj.squaredNorm() ? di : dj);
    if (s >= r) return Scalar(0);  // the whole disc beyond this edge's line
    if (s > -r) {
      ++crossing;
      crossing_depth = -s;  // distance of the centre inside the line
    }
  }
  if (crossing == 0) return disc_area;
  // One edge line crosses the disc: the disc minus the segment beyond it,
  // clamped as below (at a depth near -r the difference rounds below 0).
  if (crossing == 1) return clamp(disc_area - circular_segment_area(r, crossing_depth), Scalar(0), disc_area);
  // General case: sum of disc ∩ triangle(centre, v_i, v_i+1).
  Scalar area = Scalar(0);
  for (int i = 0; i < n; ++i) {
    const int j = i + 1 == n ? 0 : i + 1;
    area += detail::disc_triangle_area<Scalar>(poly.vertex(i) - centre, poly.vertex(j) - centre, r2);
  }
  return clamp(area, Scalar(0), disc_area);
}

/// Accepted radius and centre ranges of the checked forms (header comment).
template <typename Scalar>
struct OverlapRange {
  static constexpr Scalar kMinRadius = Scalar(1e-4);   // m
  static constexpr Scalar kMaxRadius = Scalar(1e4);    // m
  static constexpr Scalar kMaxCentre = Scalar(1e7);    // m, per axis
};

/// Checked exact overlap area. kNonFinite for a non-finite centre or radius,
/// kInvalidParameter for r <= 0, kOutOfRange outside the ranges of the header
/// comment, kNotInitialized for an empty polygon; `area_m2` is written only on kOk.
template <typename Scalar, int Capacity>
inline Status disc_polygon_overlap_area(const Vector2<Scalar>& centre, Scalar r,
                                        const ConvexPolygon<Scalar, Capacity>& poly,
                                        Scalar& area_m2) {
  if (!all_finite(centre) || !is_finite(r)) return Status::kNonFinite;
  if (!(r > Scalar(0))) return Status::kInvalidParameter;
  if (!within(r, OverlapRange<Scalar>::kMinRadius, OverlapRange<Scalar>::kMaxRadius) ||
      !all_within(centre, OverlapRange<Scalar>::kMaxCentre)) {
    return Status::kOutOfRange;
  }
  if (poly.size() < 3) return Status::kNotInitialized;
  area_m2 = disc_polygon_overlap_area_unchecked(centre, r, poly);
  return Status::kOk;
}

/// alpha = area / (pi r^2) in [0, 1] (paper Sec. IV-A), unchecked.
template <typename Scalar, int Capacity>
inline Scalar disc_polygon_overlap_fraction_unchecked(const Vector2<Scalar>& centre, Scalar r,
                                                      const ConvexPolygon<Scalar, Capacity>& poly) {
  return clamp(disc_polygon_overlap_area_unchecked(centre, r, poly) / (kPi<Scalar> * r * r),
               Scalar(0), Scalar(1));
}

/// Checked alpha; statuses as disc_polygon_overlap_area.
template <typename Scalar, int Capacity>
inline Status disc_polygon_overlap_fraction(const Vector2<Scalar>& centre, Scalar r,
                                            const ConvexPolygon<Scalar, Capacity>& poly,
                                            Scalar& alpha) {
  Scalar area = Scalar(0);
  const Status s = disc_polygon_overlap_area(centre, r, poly, area);
  if (s != Status::kOk) return s;
  alpha = clamp(area / (kPi<Scalar> * r * r), Scalar(0), Scalar(1));
  return Status::kOk;
}

}  // namespace pvcoat::geometry
