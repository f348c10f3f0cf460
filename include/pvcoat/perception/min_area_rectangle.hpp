// pvcoat/perception/min_area_rectangle.hpp — the smallest-area rectangle
// enclosing a convex polygon, by rotating calipers.
//
// The minimum-area enclosing rectangle has one side collinear with an edge of
// the convex hull (Freeman & Shapira, "Determining the minimum-area encasing
// rectangle for an arbitrary closed curve", CACM 18(7), 1975). Rotating
// calipers (Toussaint, "Solving geometric problems with the rotating
// calipers", MELECON 1983) visit every edge once while the three other
// support points (farthest forward, farthest from the edge, farthest back)
// only move forward around the hull: O(n) after the first edge.
#pragma once

#include <cmath>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"

namespace pvcoat::perception {

/// A rectangle in the plane: centre, unit axis along the first side, and half
/// extents along the axis and its left perpendicular (-axis.y, axis.x).
template <typename Scalar>
struct Rectangle2 {
  Vector2<Scalar> centre = Vector2<Scalar>::Zero();
  Vector2<Scalar> axis = Vector2<Scalar>::UnitX();
  Scalar half_a = Scalar(0), half_b = Scalar(0);

  Vector2<Scalar> perp() const { return Vector2<Scalar>(-axis.y(), axis.x()); }
  Scalar area() const { return Scalar(4) * half_a * half_b; }
  /// Corner k in counter-clockwise order, starting at (-a, -b).
  Vector2<Scalar> corner(int k) const {
    const Scalar sa = (k == 1 || k == 2) ? Scalar(1) : Scalar(-1);
    const Scalar sb = (k >= 2) ? Scalar(1) : Scalar(-1);
    return centre + sa * half_a * axis + sb * half_b * perp();
  }
};

/// Minimum-area rectangle around the CCW convex polygon hull[0..n-1] (as
/// geometry::convex_hull writes it). kDegenerate for n < 3 or zero area;
/// kNonFinite for NaN/Inf. `out` is written only on kOk.
template <typename Scalar>
inline Status min_area_rectangle(const Vector2<Scalar>* hull, int n, Rectangle2<Scalar>& out) {
  if (hull == nullptr || n < 3) return Status::kDegenerate;
  for (int i = 0; i < n; ++i) {
    if (!all_finite(hull[i])) return Status::kNonFinite;
  }
  auto at = [&](int i) -> const Vector2<Scalar>& { return hull[i % n]; };
  auto edge_dir = [&](int i, Vector2<Scalar>& e) {
    e = at(i + 1) - at(i);
    const Scalar len = e.norm();
    if (!(len > Scalar(0))) return false;
    e /= len;
    return true;
  };
  Vector2<Scalar> e;
  int first = 0;
  while (first < n && !edge_dir(first, e)) ++first;
  if (first == n) return Status::kDegenerate;
  // Support points of the first edge by a full scan.
  Vector2<Scalar> nl(-e.y(), e.x());
  int j = first, k = first, l = first;
  for (int i = 0; i < n; ++i) {
    const Vector2<Scalar> d = hull[i] - at(first);
    if (d.dot(e) > (at(j) - at(first)).dot(e)) j = i;
    if (d.dot(nl) > (at(k) - at(first)).dot(nl)) k = i;
    if (d.dot(e) < (at(l) - at(first)).dot(e)) l = i;
  }
  Scalar best_area = Scalar(-1);
  Rectangle2<Scalar> best;
  for (int s = 0; s < n; ++s) {
    const int i = first + s;
    if (!edge_dir(i, e)) continue;
    nl = Vector2<Scalar>(-e.y(), e.x());
    // Advance each caliper while the next vertex is farther in its direction.
    for (int g = 0; g < n && (at(j + 1) - at(j)).dot(e) > Scalar(0); ++g) ++j;
    for (int g = 0; g < n && (at(k + 1) - at(k)).dot(nl) > Scalar(0); ++g) ++k;
    for (int g = 0; g < n && (at(l + 1) - at(l)).dot(e) < Scalar(0); ++g) ++l;
    const Vector2<Scalar>& o = at(i);
    const Scalar a_max = (at(j) - o).dot(e);
    const Scalar a_min = (at(l) - o).dot(e);
    const Scalar b_max = (at(k) - o).dot(nl);
    const Scalar area = (a_max - a_min) * b_max;
    // Both factors are >= 0 for a convex CCW hull; a loop that is not one can
    // make both negative, a positive area of a rectangle with negative sides.
    const bool sides = a_max - a_min >= Scalar(0) && b_max >= Scalar(0);
    if (sides && (best_area < Scalar(0) || area < best_area)) {
      best_area = area;
      best.axis = e;
      best.half_a = Scalar(0.5) * (a_max - a_min);
      best.half_b = Scalar(0.5) * b_max;
      best.centre = o + Scalar(0.5) * (a_max + a_min) * e + best.half_b * nl;
    }
    j %= n;
    k %= n;
    l %= n;
  }
  if (!(best_area > Scalar(0))) return Status::kDegenerate;
  out = best;
  return Status::kOk;
}

}  // namespace pvcoat::perception
