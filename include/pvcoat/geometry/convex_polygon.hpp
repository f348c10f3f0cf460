// pvcoat/geometry/convex_polygon.hpp — a fixed-capacity convex polygon in the
// plane, validated and cleaned on assignment.
//
// Policy on bad input (the choice "reject or handle exactly"): a
// non-convex or self-intersecting vertex loop is REJECTED with
// Status::kOutOfRange; fewer than three distinct, non-collinear vertices give
// Status::kDegenerate; NaN/Inf gives Status::kNonFinite. Cleaning is exact in
// area: consecutive duplicate vertices and vertices lying on the line through
// their neighbours (straight-through collinear points and zero-width spikes)
// are removed, and clockwise input is reversed, so the stored loop is always
// counter-clockwise with strictly left turns. On failure the polygon keeps its
// previous content.
//
// Each edge i (vertex i -> i+1) stores its outward unit normal n_i and offset
// o_i = n_i . v_i, so "inside" is n_i . x <= o_i for all i; the overlap code
// uses these for its fast paths.
//
// Accepted range: every coordinate within 1e6 m of the origin (kOutOfRange
// beyond: at 2e20 m the squared edge lengths are inf in float and the normals
// 0) and an extent of at least 1e-9 m (kDegenerate below: the squared edge
// lengths would underflow). A footprint of a PV panel is metres.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <utility>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"

namespace pvcoat::geometry {

/// 2-D cross product (z of the 3-D cross product).
template <typename Scalar>
inline Scalar cross2(const Vector2<Scalar>& a, const Vector2<Scalar>& b) {
  return a.x() * b.y() - a.y() * b.x();
}

template <typename Scalar>
struct GeometryTolerance {
  /// Relative tolerance (of the polygon's extent) below which two vertices are
  /// the same point or a vertex lies on the line through its neighbours. 64 eps
  /// leaves room for the rounding of inputs computed in floating point
  /// (midpoints, rotated copies) while being far below any physical feature.
  static constexpr Scalar kRelative = Scalar(64) * ScalarTraits<Scalar>::kEpsilon;
};

template <typename Scalar, int Capacity>
class ConvexPolygon {
  static_assert(Capacity >= 3, "a polygon needs room for at least 3 vertices");
  static constexpr std::size_t kCap = static_cast<std::size_t>(Capacity);

 public:
  using Point = Vector2<Scalar>;
  /// Accepted coordinate range and smallest extent (header comment), m.
  static constexpr Scalar kMaxCoordinate = Scalar(1e6);
  static constexpr Scalar kMinExtent = Scalar(1e-9);

  /// Validates, cleans and adopts the loop pts[0..n-1] (either orientation).
  Status assign(const Point* pts, int n) {
    if (pts == nullptr || n < 3) return Status::kDegenerate;
    if (n > Capacity) return Status::kCapacityFull;
    std::array<Point, kCap> v;
    for (int i = 0; i < n; ++i) {
      if (!all_finite(pts[i])) return Status::kNonFinite;
      v[idx(i)] = pts[i];
    }
    for (int i = 0; i < n; ++i) {
      if (!all_within(pts[i], kMaxCoordinate)) return Status::kOutOfRange;
    }
    // Extent for the relative tolerance.
    Scalar extent = Scalar(0);
    for (int i = 1; i < n; ++i) {
      const Scalar e = (v[idx(i)] - v[0]).cwiseAbs().maxCoeff();
      extent = e > extent ? e : extent;
    }
    if (!(extent >= kMinExtent)) return Status::kDegenerate;
    const Scalar tol = GeometryTolerance<Scalar>::kRelative * extent;

    // Consecutive duplicates (cyclic).
    int m = 0;
    for (int i = 0; i < n; ++i) {
      if (m > 0 && (v[idx(i)] - v[idx(m - 1)]).norm() <= tol) continue;
      v[idx(m++)] = v[idx(i)];
    }
    while (m > 1 && (v[idx(m - 1)] - v[0]).norm() <= tol) --m;
    if (m < 3) return Status::kDegenerate;

    // Orientation from the shoelace sum; clockwise loops are reversed.
    Scalar twice_area = Scalar(0);
    for (int i = 0; i < m; ++i) {
      twice_area += cross2<Scalar>(v[idx(i)] - v[0], v[idx((i + 1) % m)] - v[0]);
    }
    if (!(std::abs(twice_area) > tol * extent)) {
      // No area: either all points on one line (degenerate) or lobes of a
      // self-intersecting loop cancelling (a bow-tie): rejected as not convex.
      int far = 0;
      for (int i = 1; i < m; ++i) {
        if ((v[idx(i)] - v[0]).squaredNorm() > (v[idx(far)] - v[0]).squaredNorm()) far = i;
      }
      const Point dir = (v[idx(far)] - v[0]).normalized();
      for (int i = 1; i < m; ++i) {
        if (std::abs(cross2<Scalar>(dir, v[idx(i)] - v[0])) > tol) return Status::kOutOfRange;
      }
      return Status::kDegenerate;
    }
    if (twice_area < Scalar(0)) {
      for (int i = 0, j = m - 1; i < j; ++i, --j) std::swap(v[idx(i)], v[idx(j)]);
    }

    // Vertices within tol of the line through their neighbours add no area.
    bool removed = true;
    while (removed && m >= 3) {
      removed = false;
      for (int i = 0; i < m && m >= 3; ++i) {
        const Point& p = v[idx((i + m - 1) % m)];
        const Point& q = v[idx((i + 1) % m)];
        const Point pq = q - p;
        const Scalar len = pq.norm();
        const Scalar dist = len > tol ? std::abs(cross2<Scalar>(pq, v[idx(i)] - p)) / len
                                      : (v[idx(i)] - p).norm();
        if (dist <= tol) {
          for (int k = i; k + 1 < m; ++k) v[idx(k)] = v[idx(k + 1)];
          --m;
          removed = true;
          --i;
        }
      }
    }
    if (m < 3) return Status::kDegenerate;

    // Convex: every turn to the left. Simple: the turns add up to one full
    // revolution (a pentagram also turns left everywhere but twice around).
    Scalar turning = Scalar(0);
    for (int i = 0; i < m; ++i) {
      const Point e0 = v[idx((i + 1) % m)] - v[idx(i)];
      const Point e1 = v[idx((i + 2) % m)] - v[idx((i + 1) % m)];
      const Scalar c = cross2<Scalar>(e0, e1);
      if (!(c > Scalar(0))) return Status::kOutOfRange;
      turning += std::atan2(c, e0.dot(e1));
    }
    if (std::abs(turning - Scalar(2) * kPi<Scalar>) > Scalar(0.5)) return Status::kOutOfRange;

    // Adopt.
    size_ = m;
    area_ = Scalar(0);
    Point c_sum = Point::Zero();
    for (int i = 0; i < m; ++i) {
      vertices_[idx(i)] = v[idx(i)];
      const Point e = v[idx((i + 1) % m)] - v[idx(i)];
      const Scalar len = e.norm();
      normals_[idx(i)] = Point(e.y() / len, -e.x() / len);
      offsets_[idx(i)] = normals_[idx(i)].dot(v[idx(i)]);
      area_ += cross2<Scalar>(v[idx(i)] - v[0], v[idx((i + 1) % m)] - v[0]);
      c_sum += v[idx(i)];
    }
    area_ *= Scalar(0.5);
    centre_ = c_sum / static_cast<Scalar>(m);
    radius_ = Scalar(0);
    for (int i = 0; i < m; ++i) {
      const Scalar d = (v[idx(i)] - centre_).norm();
      radius_ = d > radius_ ? d : radius_;
      centred_offsets_[idx(i)] = normals_[idx(i)].dot(v[idx(i)] - centre_);
    }
    return Status::kOk;
  }

  template <std::size_t N>
  Status assign(const std::array<Point, N>& pts) {
    return assign(pts.data(), static_cast<int>(N));
  }

  /// Number of vertices (0 before a successful assign).
  int size() const { return size_; }
  bool empty() const { return size_ == 0; }
  const Point& vertex(int i) const { return vertices_[idx(i)]; }
  /// Outward unit normal of edge i (vertex i -> i+1).
  const Point& edge_normal(int i) const { return normals_[idx(i)]; }
  /// n_i . v_i: a point x is inside edge i's half-plane when n_i . x <= offset.
  Scalar edge_offset(int i) const { return offsets_[idx(i)]; }
  /// n_i . (v_i - bounding_centre()): the offset relative to the centre, of
  /// the polygon's size rather than of its distance from the origin.
  Scalar edge_offset_from_centre(int i) const { return centred_offsets_[idx(i)]; }
  Scalar area() const { return area_; }
  /// Vertex mean and the radius of the circle about it that holds every vertex.
  const Point& bounding_centre() const { return centre_; }
  Scalar bounding_radius() const { return radius_; }

  /// Signed distance of x to the boundary's supporting lines: max_i (n_i.x - o_i);
  /// <= 0 inside (exact distance to the boundary from inside).
  Scalar max_edge_distance(const Point& x) const {
    Scalar d = -std::numeric_limits<Scalar>::infinity();
    for (int i = 0; i < size_; ++i) {
      const Scalar s = normals_[idx(i)].dot(x) - offsets_[idx(i)];
      d = s > d ? s : d;
    }
    return d;
  }
  bool contains(const Point& x) const { return size_ >= 3 && max_edge_distance(x) <= Scalar(0); }

 private:
  static constexpr std::size_t idx(int i) { return static_cast<std::size_t>(i); }

  std::array<Point, kCap> vertices_{};
  std::array<Point, kCap> normals_{};
  std::array<Scalar, kCap> offsets_{};
  std::array<Scalar, kCap> centred_offsets_{};
  Point centre_ = Point::Zero();
  Scalar area_ = Scalar(0);
  Scalar radius_ = Scalar(0);
  int size_ = 0;
};

}  // namespace pvcoat::geometry
