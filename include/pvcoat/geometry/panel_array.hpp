// pvcoat/geometry/panel_array.hpp — a bounded set of panels (a row on a solar
// farm, with gaps), and the per-rotor combination of their views.
//
// Capacity is a template parameter; nothing allocates. Combination rule for one
// rotor over several panels (rotor_view below): panels the rotor is not above
// (h_k <= 0 or alpha_k = 0) contribute nothing; the others give
//   alpha = min(1, sum_k alpha_k),   alpha / h^2 = sum_k alpha_k / h_k^2 (scaled by
//   1 / sum_k alpha_k when the footprints overlap in projection and the sum exceeds 1).
// Why inverse-square weights: the paper's ground-effect term is linear in
// alpha / h^2 (paper eq. (6)), so with this h the combined term alpha (r / 4h)^2
// is exactly the sum of the per-panel terms, and a panel cut into two coplanar
// halves gives the same result as the whole (tested). point_below_w is that of
// the panel with the largest alpha. The compensator (aero/) applies the same
// rule per panel, after clipping each h_k against its desired height.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <limits>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/geometry/panel.hpp"
#include "pvcoat/geometry/surface.hpp"

namespace pvcoat::geometry {

template <typename Scalar_, int Capacity>
class PanelArray {
  static_assert(Capacity >= 1, "a panel array holds at least one panel");

 public:
  using Scalar = Scalar_;
  static constexpr int kCapacity = Capacity;

  /// Appends a fitted panel. kNotInitialized for an unfitted panel,
  /// kCapacityFull when full; the array is unchanged on failure.
  Status add(const Panel<Scalar>& p) {
    if (!p.valid()) return Status::kNotInitialized;
    if (count_ >= Capacity) return Status::kCapacityFull;
    panels_[static_cast<std::size_t>(count_++)] = p;
    return Status::kOk;
  }
  /// Fits and appends a panel from 4 corners (Panel::from_corners statuses).
  Status add_from_corners(const std::array<Vector3<Scalar>, 4>& corners_w,
                          Scalar max_rms_m = Panel<Scalar>::kDefaultMaxRms) {
    if (count_ >= Capacity) return Status::kCapacityFull;
    Panel<Scalar> p;
    const Status s = p.from_corners(corners_w, max_rms_m);
    if (s != Status::kOk) return s;
    return add(p);
  }
  /// Replaces panel k (perception refines an estimate).
  Status set(int k, const Panel<Scalar>& p) {
    if (k < 0 || k >= count_ || k >= Capacity) return Status::kOutOfRange;
    if (!p.valid()) return Status::kNotInitialized;
    panels_[static_cast<std::size_t>(k)] = p;
    return Status::kOk;
  }
  void clear() { count_ = 0; }

  // Surface concept (surface.hpp).
  int panel_count() const { return count_; }
  const Panel<Scalar>& panel(int k) const { return panels_[static_cast<std::size_t>(k)]; }

  /// Combined view (rule in the file comment). kNotInitialized for an empty
  /// array, kNonFinite, kInvalidParameter for r <= 0, kOutOfRange for r or
  /// the rotor outside the ranges of Panel::rotor_view (there r^2 underflows
  /// and a disc over a panel got alpha 0, or the height overflowed). h_m is
  /// the nearest plane's height when the rotor is above no panel.
  Status rotor_view(const Vector3<Scalar>& p_rotor_w, Scalar radius_m,
                    RotorView<Scalar>& out) const {
    if (count_ == 0) return Status::kNotInitialized;
    if (!all_finite(p_rotor_w) || !is_finite(radius_m)) return Status::kNonFinite;
    if (!(radius_m > Scalar(0))) return Status::kInvalidParameter;
    if (!within(radius_m, OverlapRange<Scalar>::kMinRadius, OverlapRange<Scalar>::kMaxRadius) ||
        !all_within(p_rotor_w, OverlapRange<Scalar>::kMaxCentre)) {
      return Status::kOutOfRange;
    }
    Scalar sum_alpha = Scalar(0), best_alpha = Scalar(0);
    Scalar nearest_h = std::numeric_limits<Scalar>::infinity();
    Scalar min_h = std::numeric_limits<Scalar>::infinity();  // of the panels the rotor is above
    std::array<Scalar, static_cast<std::size_t>(Capacity)> hk{}, ak{};
    RotorView<Scalar> v;
    v.point_below_w = panels_[0].plane().point_below_w(p_rotor_w);
    for (int k = 0; k < count_; ++k) {
      const Panel<Scalar>& pk = panels_[static_cast<std::size_t>(k)];
      const Scalar h = pk.height_above_m(p_rotor_w);
      if (std::abs(h) < std::abs(nearest_h)) nearest_h = h;
      ak[static_cast<std::size_t>(k)] = Scalar(0);
      if (!(h > Scalar(0))) continue;
      const Scalar a = pk.overlap_fraction(p_rotor_w, radius_m);
      if (!(a > Scalar(0))) continue;
      hk[static_cast<std::size_t>(k)] = h;
      ak[static_cast<std::size_t>(k)] = a;
      sum_alpha += a;
      min_h = h < min_h ? h : min_h;
      if (a > best_alpha) {
        best_alpha = a;
        v.point_below_w = pk.plane().point_below_w(p_rotor_w);
      }
    }
    if (sum_alpha > Scalar(0)) {
      // sum_k alpha_k / h_k^2 relative to the lowest h: a / (h h) overflowed
      // to inf for h below 1e-19 m in float and gave h = 0 with `above`.
      // Each term is at most alpha_k, the lowest panel's is alpha_k itself,
      // so the sum is positive and h = min_h sqrt(sum_alpha / sum_w) >= min_h.
      Scalar sum_w = Scalar(0);
      for (int k = 0; k < count_; ++k) {
        const std::size_t i = static_cast<std::size_t>(k);
        if (ak[i] > Scalar(0)) sum_w += ak[i] * square(min_h / hk[i]);
      }
      v.alpha = sum_alpha > Scalar(1) ? Scalar(1) : sum_alpha;  // the 1 / sum_alpha scaling cancels in h
      v.h_m = min_h * std::sqrt(sum_alpha / sum_w);
      v.above = true;
    } else {
      v.alpha = Scalar(0);
      v.h_m = nearest_h;
      v.above = false;
    }
    out = v;
    return Status::kOk;
  }

 private:
  std::array<Panel<Scalar>, static_cast<std::size_t>(Capacity)> panels_{};
  int count_ = 0;
};

static_assert(is_surface_v<PanelArray<double, 4>> && is_surface_v<PanelArray<float, 4>>,
              "PanelArray must model the Surface concept");

}  // namespace pvcoat::geometry
