// pvcoat/geometry/convex_hull.hpp — convex hull of a few points in the plane
// (Andrew's monotone chain: A. M. Andrew, "Another efficient algorithm for
// convex hulls in two dimensions", Inf. Process. Lett. 9(5), 1979).
//
// Used to turn panel corners given in any order (as perception delivers them)
// into a CCW loop. Fixed capacity, insertion sort: N is a handful of corners.
#pragma once

#include <array>
#include <cstddef>

#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/geometry/convex_polygon.hpp"

namespace pvcoat::geometry {

/// Writes the hull of pts (CCW, collinear points dropped) to hull[0..k-1] and
/// returns k (0 for N == 0; 1 or 2 for degenerate input). Inputs must be finite.
/// Differences below the square root of the smallest normal number (1e-19 in
/// float, 1e-154 in double) square to 0 in the turn test, so such a point set
/// may lose a vertex; no pvcoat caller passes coordinates that small
/// (panel.hpp rejects the result, panel_corners.hpp works in metres).
template <typename Scalar, std::size_t N>
inline int convex_hull(const std::array<Vector2<Scalar>, N>& pts,
                       std::array<Vector2<Scalar>, N>& hull) {
  std::array<Vector2<Scalar>, N> s = pts;
  // Insertion sort by (x, y).
  for (std::size_t i = 1; i < N; ++i) {
    const Vector2<Scalar> key = s[i];
    std::size_t j = i;
    while (j > 0 && (s[j - 1].x() > key.x() || (exactly_equal(s[j - 1].x(), key.x()) && s[j - 1].y() > key.y()))) {
      s[j] = s[j - 1];
      --j;
    }
    s[j] = key;
  }
  // Exact duplicates out: the chain's turn test cross(a, a) is 0 only when
  // evaluated without FMA contraction (fma(ax, ay, -ay ax) is the rounding
  // error of ay ax, of either sign), so a repeated point could stay in.
  std::size_t u = 0;
  for (std::size_t i = 0; i < N; ++i) {
    if (u == 0 || !exactly_equal(s[i].x(), s[u - 1].x()) || !exactly_equal(s[i].y(), s[u - 1].y())) s[u++] = s[i];
  }
  if (u < 3) {
    hull = s;
    return static_cast<int>(u);
  }
  // Lower then upper chain in one buffer of 2N slots.
  std::array<Vector2<Scalar>, 2 * N> h;
  std::size_t k = 0;
  for (std::size_t i = 0; i < u; ++i) {
    while (k >= 2 && cross2<Scalar>(h[k - 1] - h[k - 2], s[i] - h[k - 2]) <= Scalar(0)) --k;
    h[k++] = s[i];
  }
  for (std::size_t i = u - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross2<Scalar>(h[k - 1] - h[k - 2], s[i] - h[k - 2]) <= Scalar(0)) --k;
    h[k++] = s[i];
  }
  const std::size_t m = k - 1;  // last point repeats the first
  for (std::size_t i = 0; i < m && i < N; ++i) hull[i] = h[i];
  return static_cast<int>(m < N ? m : N);
}

}  // namespace pvcoat::geometry
