// pvcoat/geometry/panel.hpp — a planar PV panel: a fitted plane and its convex
// footprint seen from above, and what a rotor sees of it.
//
// World frame z up. The panel is built from its 4 corners as perception
// estimates them: any order, slightly non-planar, noisy. The plane is the
// least-squares plane of the corners (plane.hpp); the footprint is the convex
// hull of the corners' horizontal projections (a vertical projection onto the
// plane keeps x, y). For a rotor at p_w:
//   h     = vertical height above the plane (paper Sec. IV-A: "vertical distance
//           of the propeller from the surface"), also outside the footprint;
//   alpha = area(disc(p_xy, r) ∩ footprint) / (pi r^2) (paper Sec. IV-A, Fig. 4):
//           the rotor disc is taken horizontal, "seen from above". At the tilts
//           of close-proximity hover (< 15 deg) the projected disc is an ellipse
//           whose area differs by < 1 - cos 15 deg = 3.4 %, and the paper's alpha
//           is the fraction of the rotor's area, which the disc keeps exact.
// A rotor on or under the plane gets alpha = 0 (no compensation).
#pragma once

#include <array>
#include <cmath>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/geometry/convex_hull.hpp"
#include "pvcoat/geometry/convex_polygon.hpp"
#include "pvcoat/geometry/disc_polygon_overlap.hpp"
#include "pvcoat/geometry/plane.hpp"

namespace pvcoat::geometry {

/// What one rotor sees of a surface.
template <typename Scalar>
struct RotorView {
  Scalar h_m = Scalar(0);     // vertical height above the plane (m); may be <= 0
  Scalar alpha = Scalar(0);   // overlap fraction in [0, 1]; 0 unless above the footprint
  Vector3<Scalar> point_below_w = Vector3<Scalar>::Zero();  // on the plane, straight below
  bool above = false;         // h > 0 and alpha > 0
};

template <typename Scalar_>
class Panel {
 public:
  using Scalar = Scalar_;
  using Footprint = ConvexPolygon<Scalar, 4>;

  /// Default RMS of the corners about their plane (m) above which the corners
  /// are not one panel: 5 cm is 2 % of a 2.3 m panel, well above the depth
  /// noise of a stereo camera at 1 m and well below a wrongly matched corner.
  static constexpr Scalar kDefaultMaxRms = Scalar(0.05);

  /// Fits the panel to 4 world corners in any order. kNonFinite for NaN/Inf;
  /// kDegenerate when the corners are collinear, coincident, a near-vertical
  /// plane, or when one corner lies inside the triangle of the others (the
  /// footprint is not a quadrilateral); kOutOfRange when the corners are
  /// farther than max_rms_m from one plane. The panel is unchanged on failure.
  Status from_corners(const std::array<Vector3<Scalar>, 4>& corners_w,
                      Scalar max_rms_m = kDefaultMaxRms) {
    for (const auto& c : corners_w) {
      if (!all_finite(c)) return Status::kNonFinite;
    }
    if (!is_finite(max_rms_m)) return Status::kNonFinite;
    Plane<Scalar> plane;
    Scalar rms = Scalar(0);
    const Status fs = fit_plane(corners_w, plane, &rms);
    if (fs != Status::kOk) return fs;
    std::array<Vector2<Scalar>, 4> xy, hull;
    for (std::size_t i = 0; i < 4; ++i) xy[i] = corners_w[i].template head<2>();
    if (convex_hull(xy, hull) != 4) return Status::kDegenerate;
    Footprint fp;
    const Status ps = fp.assign(hull);
    if (ps != Status::kOk) return Status::kDegenerate;
    if (fp.size() != 4) return Status::kDegenerate;
    if (!(rms <= max_rms_m)) return Status::kOutOfRange;
    plane_ = plane;
    footprint_ = fp;
    for (int i = 0; i < 4; ++i) {
      const Vector2<Scalar>& v = footprint_.vertex(i);
      corners_w_[static_cast<std::size_t>(i)] =
          plane_.point_below_w(Vector3<Scalar>(v.x(), v.y(), Scalar(0)));
    }
    rms_m_ = rms;
    valid_ = true;
    return Status::kOk;
  }

  /// A rectangular panel of a site survey: centre `centre_w`, the side of
  /// `width_m` level along the heading (cos yaw, sin yaw, 0), the side of
  /// `length_m` perpendicular to it and rising by `tilt_rad` (the way a
  /// mounted PV panel slopes). Statuses as from_corners, plus kNonFinite for
  /// non-finite sizes or angles and kInvalidParameter for a side <= 0 or a
  /// tilt outside [0, pi/2).
  Status from_centre(const Vector3<Scalar>& centre_w, Scalar width_m, Scalar length_m, Scalar tilt_rad,
                     Scalar yaw_rad = Scalar(0)) {
    if (!all_finite(centre_w) || !is_finite(width_m) || !is_finite(length_m) || !is_finite(tilt_rad) ||
        !is_finite(yaw_rad)) {
      return Status::kNonFinite;
    }
    if (!(width_m > Scalar(0)) || !(length_m > Scalar(0)) || !(tilt_rad >= Scalar(0)) ||
        !(tilt_rad < Scalar(0.5) * kPi<Scalar>)) {
      return Status::kInvalidParameter;
    }
    const Vector3<Scalar> a(std::cos(yaw_rad), std::sin(yaw_rad), Scalar(0));
    const Vector3<Scalar> b = std::cos(tilt_rad) * Vector3<Scalar>(-std::sin(yaw_rad), std::cos(yaw_rad), Scalar(0)) +
                              std::sin(tilt_rad) * Vector3<Scalar>::UnitZ();
    const Scalar hw = Scalar(0.5) * width_m, hl = Scalar(0.5) * length_m;
    const Vector3<Scalar>& c = centre_w;
    return from_corners({c - hw * a - hl * b, c + hw * a - hl * b, c + hw * a + hl * b, c - hw * a + hl * b});
  }

  /// This panel moved up by dz_m (m; down for dz < 0): translated by dz e_z.
  Status translated_up(Scalar dz_m, Panel& out) const {
    return translated(Vector3<Scalar>(Scalar(0), Scalar(0), dz_m), out);
  }

  /// This panel moved by d_w (m, world): the same footprint shape, tilt and
  /// fit; the plane's offset grows by n . d, since n . (x + d) = offset + n . d
  /// (for d = dz e_z that is n_z dz, exactly in floating point). kNotInitialized
  /// before from_corners, kNonFinite for a non-finite d, kOutOfRange for a
  /// component beyond 1e6 m; `out` is unchanged unless kOk.
  Status translated(const Vector3<Scalar>& d_w, Panel& out) const {
    if (!valid_) return Status::kNotInitialized;
    if (!all_finite(d_w)) return Status::kNonFinite;
    if (!(d_w.cwiseAbs().maxCoeff() <= Scalar(1e6))) return Status::kOutOfRange;
    Panel p = *this;
    p.plane_.offset_m += plane_.normal_w.dot(d_w);
    for (Vector3<Scalar>& c : p.corners_w_) c += d_w;
    const Vector2<Scalar> d_xy = d_w.template head<2>();
    if (d_xy.cwiseAbs().maxCoeff() > Scalar(0)) {  // a vertical move keeps the footprint as it is
      std::array<Vector2<Scalar>, 4> xy;
      for (std::size_t i = 0; i < 4; ++i) xy[i] = p.corners_w_[i].template head<2>();
      Footprint fp;
      if (fp.assign(xy) != Status::kOk || fp.size() != 4) return Status::kDegenerate;
      p.footprint_ = fp;
    }
    out = p;
    return Status::kOk;
  }

  bool valid() const { return valid_; }
  const Plane<Scalar>& plane() const { return plane_; }
  const Footprint& footprint() const { return footprint_; }
  /// Corners on the fitted plane, CCW seen from above.
  const std::array<Vector3<Scalar>, 4>& corners_w() const { return corners_w_; }
  Scalar fit_rms_m() const { return rms_m_; }
  Scalar tilt_rad() const { return plane_.tilt_rad(); }

  /// Vertical height of p above the plane (m), no checks.
  Scalar height_above_m(const Vector3<Scalar>& p_w) const { return plane_.height_above_m(p_w); }
  /// alpha for a horizontal disc of radius r centred below p (no checks).
  Scalar overlap_fraction(const Vector3<Scalar>& p_w, Scalar radius_m) const {
    const Vector2<Scalar> c = p_w.template head<2>();
    // Cheap reject: farther than the bounding circle plus the radius.
    if ((c - footprint_.bounding_centre()).squaredNorm() >=
        square(footprint_.bounding_radius() + radius_m)) {
      return Scalar(0);
    }
    return disc_polygon_overlap_fraction_unchecked(c, radius_m, footprint_);
  }

  /// Checked view of the panel from a rotor at p_rotor_w with radius r.
  /// kNotInitialized before from_corners; kNonFinite; kInvalidParameter for r <= 0;
  /// kOutOfRange for r outside [1e-4, 1e4] m or a rotor farther than 1e7 m from
  /// the origin on any axis (disc_polygon_overlap.hpp: alpha would be 0 / 0 or
  /// inf / inf, and the height inf).
  Status rotor_view(const Vector3<Scalar>& p_rotor_w, Scalar radius_m,
                    RotorView<Scalar>& out) const {
    if (!valid_) return Status::kNotInitialized;
    if (!all_finite(p_rotor_w) || !is_finite(radius_m)) return Status::kNonFinite;
    if (!(radius_m > Scalar(0))) return Status::kInvalidParameter;
    if (!within(radius_m, OverlapRange<Scalar>::kMinRadius, OverlapRange<Scalar>::kMaxRadius) ||
        !all_within(p_rotor_w, OverlapRange<Scalar>::kMaxCentre)) {
      return Status::kOutOfRange;
    }
    RotorView<Scalar> v;
    v.h_m = height_above_m(p_rotor_w);
    v.point_below_w = plane_.point_below_w(p_rotor_w);
    v.alpha = v.h_m > Scalar(0) ? overlap_fraction(p_rotor_w, radius_m) : Scalar(0);
    v.above = v.h_m > Scalar(0) && v.alpha > Scalar(0);
    out = v;
    return Status::kOk;
  }

  // Surface concept (surface.hpp): a panel is a surface of one panel.
  int panel_count() const { return valid_ ? 1 : 0; }
  const Panel& panel(int) const { return *this; }

 private:
  Plane<Scalar> plane_{};
  Footprint footprint_{};
  std::array<Vector3<Scalar>, 4> corners_w_{};
  Scalar rms_m_ = Scalar(0);
  bool valid_ = false;
};

}  // namespace pvcoat::geometry
