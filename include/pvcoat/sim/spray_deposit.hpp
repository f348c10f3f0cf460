// pvcoat/sim/spray_deposit.hpp — where the liquid lands: the world's spray.
// Each nozzle of a layout (payload/nozzle_layout.hpp) throws a full cone from
// its TRUE pose; the droplets drift with the wind over their flight; the
// volume lands on a raster of the TRUE panel as film thickness, and whatever
// misses the panel is overspray. This is the simulator's ground truth; the
// flight side identifies its own, simpler footprint from the card test
// (sim/spray_card_test.hpp -> payload/spray_footprint.hpp).
//
// Frames: world z up; q_wb maps body to world; every nozzle points along body
// -z. Units: volumes m^3 (ml accessors say so), film micrometres, lengths m.
//
// Pattern (full cone, half angle alpha). In the nozzle's frame (x_b, y_b, axis
// a = -z_b) a ray has tan-coordinates (u, v) = (x, y) / (a . r). The volume
// per unit area of the plane perpendicular to the axis at unit distance is
//     q(u, v) = (1 - rho^2)^m  for rho^2 = (u^2 + v^2) / tan^2 alpha < 1, else 0.
// m = 0 is the "even" full cone of manufacturers' catalogues (e.g. Spraying
// Systems, "Industrial Spray Products", Cat. 75: full-cone "uniform
// distribution"); m >= 1 a centre-weighted cone, as a narrow jet that breaks
// up in flight gives. The default (m = 1, alpha = 7.5 deg: a 15 deg cone) is a
// stated assumption, not a fit: the paper gives no pattern of its jet nozzle
// (Sec. II-B). At the paper's 25 cm it wets a 6.6 cm disc, which is the scale
// its 7 cm sweep spacing implies (Sec. V-D).
//
// The panel is the plane {n . x = d}. A panel point x maps to (u, v) by a
// projective map of the plane (the pinhole map: u = (x_n . r) / (a . r) with
// r = x - p_nozzle, every component affine in the panel's cell coordinates),
// whose Jacobian determinant is det(M) / (a . r)^3 for the 3x3 matrix M of the
// affine coefficients (Hartley & Zisserman, "Multiple View Geometry", 2nd ed.,
// Sec. 2.3: a plane-to-plane homography). So the deposit density on the
// panel is q(u, v) / (a . r)^3 up to a constant per call: the tilt of the
// panel and of the vehicle stretch the cone's ellipse exactly, and the
// footprint grows linearly with the nozzle's distance.
//
// Droplets: a Rosin-Rammler volume distribution F(D) = 1 - exp(-(D / X)^n)
// with volume median diameter VMD (X = VMD / ln2^(1/n)), the form fitted to
// hydraulic nozzle spectra by Nuyttens et al., "Effect of nozzle type, size
// and pressure on spray droplet characteristics", Biosystems Eng. 97 (2007)
// 333-345 (relative spans 0.9-1.4, n = 2.2 gives 1.30). Default VMD 250 um is
// an ASABE S572.1 "Medium" spray. Five classes of equal volume at
// F = 0.1, 0.3, ..., 0.9 (106, 185, 250, 321, 431 um by default).
// Each class flies from the nozzle along its ray with the exit speed, with
// Schiller-Naumann drag (Schiller & Naumann 1933; Clift, Grace & Weber,
// "Bubbles, Drops and Particles", 1978, Table 5.1, Re < 800):
//     dv/dt = g - (v - u_air) / tau,  tau = rho_d D^2 / (18 mu (1 + 0.15 Re^0.687)),
// gravity along the path (the jet is within tens of degrees of vertical), the
// air moving along the path at `downwash_m_s` (0 by default: the rotor wake
// under the vehicle's centre, turned into outwash by the panel at 25 cm, is
// not modelled; 0 is the case with the most drift). The horizontal velocity
// relative to the air relaxes with the same tau (linearised about the axial
// motion, as the drift models of Thompson & Ley, J. Agric. Eng. Res. 28 (1983)
// 329-339, and AGDISP, Teske et al. 2002, do for the lateral motion), so a
// droplet released with the nozzle's horizontal velocity v_n into wind w lands
// displaced horizontally by
//     delta = t_f w + E (v_n - w),   E = integral_0^t_f exp(-integral dt / tau) dt,
// with t_f its flight time over the axis distance to the panel. t_f and E are
// tabulated per class at configure() (RK4 in time, 64 distances up to 3 m,
// terminal speed beyond). The class's pattern is shifted by delta (moved
// horizontally, then vertically onto the plane). Evaporation is neglected
// (flights of < 1 s; Thompson & Ley's evaporation terms matter over seconds).
// The whole cone of a class uses the axis distance (1 / cos alpha = 0.9 %
// longer at the rim of the default cone).
//
// Deposit. Per nozzle and droplet class the weights q / (a . r)^3 are sampled
// at the centres of the cells of the footprint's bounding box on the panel's
// raster continued past the panel's edges; each class's volume is divided by
// the sum of ALL its weights (on and off the panel), so the cells on the
// panel receive exactly their share and the rest is overspray:
//     deposited + overspray == released, to rounding, every call.
// A footprint whose box exceeds 64 x 64 cells (a nozzle far above the panel)
// is sampled on k x k blocks, each spread evenly over its cells; one that
// falls between cell centres goes to the cell under its centre. Liquid from a
// nozzle on or under the plane, pointing away from it, with part of its cone
// not reaching the plane, or more than 10 m away, is counted as overspray.
// Cells and the ledger are double in both scalar builds: the world's books
// must balance to 1e-9 even when the weights are computed in float.
//
// The object holds MaxCells doubles (1 MB by default): keep it in a
// unique_ptr. No allocation after construction.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/geometry/panel.hpp"
#include "pvcoat/payload/nozzle_layout.hpp"

namespace pvcoat::sim {

/// Cells with at least this wet film count as coated in coverage_fraction()
/// unless the caller states another threshold. A stated choice: 5 um is one
/// median drop (250 um, 8.2 nl) per 1.3 mm square, so the stains touch where
/// a drop spreads to ~5 diameters (wicking card, the paper's red-water
/// measurement, Sec. V-D); on water-sensitive paper (spread ~2) stains touch
/// only from ~30 um.
constexpr double kDefaultCoverageMinFilmUm = 5.0;

template <typename Scalar>
struct SprayParams {
  Scalar cone_half_angle_rad = Scalar(7.5 * 3.14159265358979323846 / 180.0);
  int radial_exponent = 1;                    // m of q = (1 - rho^2)^m, 0..3
  Scalar vmd_m = Scalar(250e-6);              // volume median diameter
  Scalar rosin_rammler_n = Scalar(2.2);
  Scalar exit_speed_m_s = Scalar(20);         // TankPlant at 240 kPa: C_v Q / (Cd A) = 21 m/s
  Scalar droplet_density_kg_m3 = Scalar(998);
  Scalar air_density_kg_m3 = Scalar(1.225);
  Scalar air_viscosity_pa_s = Scalar(1.81e-5);  // air at 20 C
  Scalar downwash_m_s = Scalar(0);

  Status validate() const {
    const Scalar v[] = {cone_half_angle_rad, vmd_m, rosin_rammler_n, exit_speed_m_s,
                        droplet_density_kg_m3, air_density_kg_m3, air_viscosity_pa_s, downwash_m_s};
    for (Scalar x : v) {
      if (!is_finite(x)) return Status::kNonFinite;
    }
    if (!within(cone_half_angle_rad, Scalar(1e-3), Scalar(1.3)) || radial_exponent < 0 ||
        radial_exponent > 3 || !within(vmd_m, Scalar(1e-6), Scalar(5e-3)) ||
        !within(rosin_rammler_n, Scalar(0.5), Scalar(10)) || !within(exit_speed_m_s, Scalar(0), Scalar(200)) ||
        !within(droplet_density_kg_m3, Scalar(100), Scalar(1e4)) ||
        !within(air_density_kg_m3, Scalar(0.1), Scalar(10)) ||
        !within(air_viscosity_pa_s, Scalar(1e-6), Scalar(1e-3)) || !within(downwash_m_s, Scalar(0), Scalar(50))) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

template <typename Scalar>
struct SprayDepositOptions {
  Scalar cell_m = Scalar(0.005);  // largest cell side; the panel's sides are split evenly
};

template <typename Scalar, typename Layout = payload::SingleJet<Scalar>, std::size_t MaxCells = 131072>
class SprayDeposit {
  static_assert(payload::is_nozzle_layout_v<Layout, Scalar>,
                "Layout must provide count(), offset_b(i), flow_share(i), kMaxNozzles");
  static_assert(MaxCells >= 1, "the raster needs a cell");

 public:
  /// The footprint's weights are float in both builds: they only divide one
  /// class's volume among cells (each class is normalised by the sum of the
  /// very weights it adds), so their 1e-7 relative precision is far below
  /// the pattern model's own, and SSE holds twice as many.
  using W = float;
  static constexpr int kDropClasses = 5;
  static constexpr int kTable = 64;                // distances per class
  static constexpr double kTableMaxM = 3.0;        // tabulated axis distance
  static constexpr double kMaxDistanceM = 10.0;    // farther: overspray
  static constexpr int kScratchSide = 64;          // footprint sampled on at most 64 x 64 points
  static constexpr std::size_t kMaxCells = MaxCells;

  /// Adopts the TRUE panel, the spray physics, the nozzle layout and the cell
  /// size; clears the deposit. kNotInitialized for an invalid panel;
  /// kNonFinite / kInvalidParameter for bad parameters or a cell outside
  /// [1e-4, 1] m; kCapacityFull when the raster needs more than MaxCells cells.
  /// Unchanged on failure.
  Status configure(const geometry::Panel<Scalar>& panel, const SprayParams<Scalar>& params,
                   const Layout& layout = Layout{}, const SprayDepositOptions<Scalar>& opt = {}) {
    if (!panel.valid()) return Status::kNotInitialized;
    Status s = params.validate();
    if (s != Status::kOk) return s;
    if (!is_finite(opt.cell_m)) return Status::kNonFinite;
    if (!within(opt.cell_m, Scalar(1e-4), Scalar(1))) return Status::kInvalidParameter;
    const int n = layout.count();
    if (n < 1 || n > Layout::kMaxNozzles) return Status::kInvalidParameter;
    double share_sum = 0;
    for (int i = 0; i < n; ++i) {
      if (!all_finite(layout.offset_b(i)) || !is_finite(layout.flow_share(i))) return Status::kNonFinite;
      if (layout.flow_share(i) < Scalar(0)) return Status::kInvalidParameter;
      share_sum += static_cast<double>(layout.flow_share(i));
    }
    if (!(std::abs(share_sum - 1.0) <= 1e-6)) return Status::kInvalidParameter;
    const auto& c = panel.corners_w();
    const Vector3<double> c0 = c[0].template cast<double>();
    const Vector3<double> eu = (c[1] - c[0]).template cast<double>();
    const Vector3<double> ev = (c[3] - c[0]).template cast<double>();
    const double cell = static_cast<double>(opt.cell_m);
    // A side within 1e-4 cells of a whole number of cells is that number (float corners).
    const double fu = std::ceil(eu.norm() / cell - 1e-4), fv = std::ceil(ev.norm() / cell - 1e-4);
    if (!(fu * fv <= static_cast<double>(MaxCells))) return Status::kCapacityFull;
    panel_ = panel;
    params_ = params;
    layout_ = layout;
    share_sum_ = share_sum;
    nu_ = static_cast<int>(fu < 1 ? 1 : fu);
    nv_ = static_cast<int>(fv < 1 ? 1 : fv);
    origin_ = c0;
    e_u_ = eu;
    e_v_ = ev;
    normal_ = panel.plane().normal_w.template cast<double>().normalized();
    offset_ = normal_.dot(c0);
    const double guu = eu.dot(eu), guv = eu.dot(ev), gvv = ev.dot(ev), det = guu * gvv - guv * guv;
    gram_inv_ << gvv / det, -guv / det, -guv / det, guu / det;
    cell_area_m2_ = eu.cross(ev).norm() / (static_cast<double>(nu_) * static_cast<double>(nv_));
    build_drift_tables();
    configured_ = true;
    clear();
    return Status::kOk;
  }

  /// Zero film, zero ledger; the configuration stays.
  void clear() {
    cells_.fill(0.0);
    released_m3_ = deposited_m3_ = overspray_m3_ = 0.0;
  }

  /// One physics step of spray: `released_m3` (>= 0) left the tank in this
  /// step (TankPlant: liquid before minus after the step) through the layout's
  /// nozzles; p_nozzle_w is the reference nozzle point and v_nozzle_w its
  /// velocity (world, m and m/s), q_wb the body attitude (normalised if its
  /// norm is within ScalarTraits::kUnitNormBand of 1), wind_w the wind at the
  /// nozzle (m/s, world; its horizontal part drifts the droplets).
  /// kNotInitialized before configure; kNonFinite; kInvalidParameter for a
  /// negative volume or a non-unit quaternion; kOutOfRange for a nozzle farther
  /// than 1e5 m from the origin, a speed above 1e3 m/s or a volume above 1 m^3.
  /// Nothing changes on failure.
  Status deposit(const Vector3<Scalar>& p_nozzle_w, const Vector3<Scalar>& v_nozzle_w,
                 const Quaternion<Scalar>& q_wb, Scalar released_m3, const Vector3<Scalar>& wind_w) {
    if (!configured_) return Status::kNotInitialized;
    if (!all_finite(p_nozzle_w) || !all_finite(v_nozzle_w) || !all_finite(q_wb) || !is_finite(released_m3) ||
        !all_finite(wind_w)) {
      return Status::kNonFinite;
    }
    if (released_m3 < Scalar(0)) return Status::kInvalidParameter;
    if (!(std::abs(q_wb.norm() - Scalar(1)) <= ScalarTraits<Scalar>::kUnitNormBand)) {
      return Status::kInvalidParameter;
    }
    if (!all_within(p_nozzle_w, Scalar(1e5)) || !all_within(v_nozzle_w, Scalar(1e3)) ||
        !all_within(wind_w, Scalar(1e3)) || !(released_m3 <= Scalar(1))) {
      return Status::kOutOfRange;
    }
    if (exactly_equal(released_m3, Scalar(0))) return Status::kOk;
    const double vol = static_cast<double>(released_m3);
    released_m3_ += vol;
    const Matrix3<Scalar> R = q_wb.normalized().toRotationMatrix();
    for (int k = 0; k < layout_.count(); ++k) {
      const double share = static_cast<double>(layout_.flow_share(k)) / share_sum_;
      if (!(share > 0.0)) continue;
      const Vector3<Scalar> p_k = p_nozzle_w + R * layout_.offset_b(k);
      spray_one(p_k, v_nozzle_w, R, vol * share, wind_w);
    }
    return Status::kOk;
  }

  // --- metrics (O(cells): for the end of a flight or a low-rate log) -------

  /// Fraction of the panel's cells whose film is at least min_film_um.
  Scalar coverage_fraction(Scalar min_film_um = Scalar(kDefaultCoverageMinFilmUm)) const {
    const double v_min = static_cast<double>(min_film_um) * 1e-6 * cell_area_m2_;
    std::size_t n = 0;
    for (std::size_t i = 0; i < cell_count(); ++i) n += cells_[i] >= v_min ? 1u : 0u;
    return cell_count() > 0 ? static_cast<Scalar>(static_cast<double>(n) / static_cast<double>(cell_count()))
                            : Scalar(0);
  }
  /// Coefficient of variation (population std / mean) of the film over all
  /// cells of the panel; 0 while nothing is deposited.
  Scalar film_cv() const {
    const std::size_t n = cell_count();
    if (n == 0) return Scalar(0);
    double mean = 0;
    for (std::size_t i = 0; i < n; ++i) mean += cells_[i];
    mean /= static_cast<double>(n);
    if (!(mean > 0.0)) return Scalar(0);
    double var = 0;
    for (std::size_t i = 0; i < n; ++i) var += (cells_[i] - mean) * (cells_[i] - mean);
    return static_cast<Scalar>(std::sqrt(var / static_cast<double>(n)) / mean);
  }
  /// Mean film over the panel (um): deposited volume over the panel's area.
  Scalar mean_film_um() const {
    return cell_count() > 0
               ? static_cast<Scalar>(deposited_m3_ / (cell_area_m2_ * static_cast<double>(cell_count())) * 1e6)
               : Scalar(0);
  }
  double released_m3() const { return released_m3_; }
  double deposited_m3() const { return deposited_m3_; }
  double overspray_m3() const { return overspray_m3_; }
  double released_ml() const { return released_m3_ * 1e6; }
  double deposited_ml() const { return deposited_m3_ * 1e6; }
  double overspray_ml() const { return overspray_m3_ * 1e6; }

  // --- raster ---------------------------------------------------------------
  bool configured() const { return configured_; }
  int cells_u() const { return nu_; }  // along corner 0 -> 1
  int cells_v() const { return nv_; }  // along corner 0 -> 3
  std::size_t cell_count() const { return static_cast<std::size_t>(nu_) * static_cast<std::size_t>(nv_); }
  double cell_area_m2() const { return cell_area_m2_; }
  /// Volume (m^3) and film (um) of cell (i, j); no bounds check.
  double volume_m3(int i, int j) const { return cells_[index(i, j)]; }
  double film_um(int i, int j) const { return cells_[index(i, j)] / cell_area_m2_ * 1e6; }
  Vector3<Scalar> cell_centre_w(int i, int j) const {
    return (origin_ + ((i + 0.5) / nu_) * e_u_ + ((j + 0.5) / nv_) * e_v_).template cast<Scalar>();
  }
  const geometry::Panel<Scalar>& panel() const { return panel_; }
  const SprayParams<Scalar>& params() const { return params_; }
  const Layout& layout() const { return layout_; }
  /// Diameter (m) and volume fraction of droplet class c.
  double class_diameter_m(int c) const { return diameter_m_[static_cast<std::size_t>(c)]; }
  static constexpr double class_volume_fraction() { return 1.0 / kDropClasses; }
  /// Flight time (s) and velocity memory E (s) of class c over distance s_m
  /// (the tables of the header comment, interpolated).
  void flight(int c, double s_m, double& t_s, double& e_s) const { lookup(c, s_m, t_s, e_s); }

 private:
  std::size_t index(int i, int j) const {
    return static_cast<std::size_t>(j) * static_cast<std::size_t>(nu_) + static_cast<std::size_t>(i);
  }

  // Tables: distance s_j = kTableMaxM (j / (kTable - 1))^2 (fine near the nozzle).
  void build_drift_tables() {
    const double n = static_cast<double>(params_.rosin_rammler_n);
    const double x_rr = static_cast<double>(params_.vmd_m) / std::pow(std::log(2.0), 1.0 / n);
    const double rho_d = static_cast<double>(params_.droplet_density_kg_m3);
    const double rho_a = static_cast<double>(params_.air_density_kg_m3);
    const double mu = static_cast<double>(params_.air_viscosity_pa_s);
    const double u_air = static_cast<double>(params_.downwash_m_s);
    const double g = static_cast<double>(kGravity<Scalar>);
    for (int c = 0; c < kDropClasses; ++c) {
      const double F = (c + 0.5) / kDropClasses;
      const double d = x_rr * std::pow(-std::log(1.0 - F), 1.0 / n);
      diameter_m_[static_cast<std::size_t>(c)] = d;
      const double tau_stokes = rho_d * d * d / (18.0 * mu);
      const auto tau = [&](double v_rel) {  // Schiller-Naumann
        const double re = rho_a * std::abs(v_rel) * d / mu;
        return tau_stokes / (1.0 + 0.15 * std::pow(re, 0.687));
      };
      // Terminal speed relative to the air: g tau(v) = v (bisection; tau falls with v).
      double lo = 0, hi = g * tau_stokes;
      for (int it = 0; it < 100; ++it) {
        const double mid = 0.5 * (lo + hi);
        (g * tau(mid) > mid ? lo : hi) = mid;
      }
      v_term_[static_cast<std::size_t>(c)] = 0.5 * (lo + hi) + u_air;
      // State (s, v, t, E, e): e' = -e / tau, E' = e.
      double s = 0, v = static_cast<double>(params_.exit_speed_m_s), t = 0, E = 0, e = 1;
      auto& ts = t_tab_[static_cast<std::size_t>(c)];
      auto& es = e_tab_[static_cast<std::size_t>(c)];
      ts[0] = 0;
      es[0] = 0;
      int j = 1;
      const auto deriv = [&](double vv, double ee, double& ds, double& dv, double& de) {
        const double vr = vv - u_air;
        const double ta = tau(vr);
        ds = vv;
        dv = g - vr / ta;
        de = -ee / ta;
      };
      for (int step = 0; step < 200000 && j < kTable; ++step) {
        const double h = std::fmin(0.05 * tau(v - u_air), 0.01);
        double s1, v1, e1, s2, v2, e2, s3, v3, e3, s4, v4, e4;
        deriv(v, e, s1, v1, e1);
        deriv(v + 0.5 * h * v1, e + 0.5 * h * e1, s2, v2, e2);
        deriv(v + 0.5 * h * v2, e + 0.5 * h * e2, s3, v3, e3);
        deriv(v + h * v3, e + h * e3, s4, v4, e4);
        const double s_new = s + h / 6 * (s1 + 2 * s2 + 2 * s3 + s4);
        const double v_new = v + h / 6 * (v1 + 2 * v2 + 2 * v3 + v4);
        const double e_new = e + h / 6 * (e1 + 2 * e2 + 2 * e3 + e4);
        const double E_new = E + h / 6 * (e + 2 * (e + 0.5 * h * e1) + 2 * (e + 0.5 * h * e2) + (e + h * e3));
        while (j < kTable && table_s(j) <= s_new) {
          const double f = (table_s(j) - s) / (s_new - s);
          ts[static_cast<std::size_t>(j)] = t + f * h;
          es[static_cast<std::size_t>(j)] = E + f * (E_new - E);
          ++j;
        }
        s = s_new;
        v = v_new;
        e = e_new;
        E = E_new;
        t += h;
      }
      for (; j < kTable; ++j) {  // not reached (only for absurd parameters): terminal speed
        const double vt = v_term_[static_cast<std::size_t>(c)] > 1e-9 ? v_term_[static_cast<std::size_t>(c)] : 1e-9;
        ts[static_cast<std::size_t>(j)] = ts[static_cast<std::size_t>(j - 1)] + (table_s(j) - table_s(j - 1)) / vt;
        es[static_cast<std::size_t>(j)] = es[static_cast<std::size_t>(j - 1)];
      }
    }
  }
  static double table_s(int j) {
    const double f = static_cast<double>(j) / (kTable - 1);
    return kTableMaxM * f * f;
  }
  void lookup(int c, double s_m, double& t_s, double& e_s) const {
    const auto& ts = t_tab_[static_cast<std::size_t>(c)];
    const auto& es = e_tab_[static_cast<std::size_t>(c)];
    if (s_m >= kTableMaxM) {
      const double vt = v_term_[static_cast<std::size_t>(c)] > 1e-9 ? v_term_[static_cast<std::size_t>(c)] : 1e-9;
      t_s = ts[kTable - 1] + (s_m - kTableMaxM) / vt;
      e_s = es[kTable - 1];
      return;
    }
    const double x = std::sqrt((s_m > 0 ? s_m : 0) / kTableMaxM) * (kTable - 1);
    int j = static_cast<int>(x);
    if (j > kTable - 2) j = kTable - 2;
    // Linear in s between the nodes.
    const double s0 = table_s(j), s1 = table_s(j + 1), f = (s_m - s0) / (s1 - s0);
    t_s = ts[static_cast<std::size_t>(j)] + f * (ts[static_cast<std::size_t>(j + 1)] - ts[static_cast<std::size_t>(j)]);
    e_s = es[static_cast<std::size_t>(j)] + f * (es[static_cast<std::size_t>(j + 1)] - es[static_cast<std::size_t>(j)]);
  }

  /// Continuous cell coordinates (fi, fj) of a point of the plane.
  void cell_coords(const Vector3<double>& x, double& fi, double& fj) const {
    const Vector3<double> d = x - origin_;
    const Eigen::Vector2d st = gram_inv_ * Eigen::Vector2d(e_u_.dot(d), e_v_.dot(d));
    fi = st(0) * nu_;
    fj = st(1) * nv_;
  }

  void spray_one(const Vector3<Scalar>& p_s, const Vector3<Scalar>& v_s, const Matrix3<Scalar>& R_s,
                 double vol, const Vector3<Scalar>& wind_s) {
    const Vector3<double> p = p_s.template cast<double>();
    const Matrix3<double> R = R_s.template cast<double>();
    const Vector3<double> x_n = R.col(0), y_n = R.col(1), a = -R.col(2);
    const double dist = normal_.dot(p) - offset_;  // along the normal, > 0 above
    const double na = normal_.dot(a);
    const double tan_a = std::tan(static_cast<double>(params_.cone_half_angle_rad));
    // Circumscribed octagon of the cone's circle in tan-space: its 8 rays all
    // reach the plane iff the footprint is bounded and inside their hull.
    const double t_oct = tan_a / std::cos(kPi<double> / 8.0);
    double fi_min = 1e300, fi_max = -1e300, fj_min = 1e300, fj_max = -1e300;
    bool bounded = dist > 0.0 && na < 0.0;
    for (int r = 0; r < 8 && bounded; ++r) {
      const double ang = kPi<double> / 4.0 * r;
      const Vector3<double> dir = a + t_oct * (std::cos(ang) * x_n + std::sin(ang) * y_n);
      const double nd = normal_.dot(dir);
      if (!(nd < -1e-6 * dir.norm())) {
        bounded = false;
        break;
      }
      const Vector3<double> hit = p + (-dist / nd) * dir;
      double fi, fj;
      cell_coords(hit, fi, fj);
      fi_min = std::fmin(fi_min, fi);
      fi_max = std::fmax(fi_max, fi);
      fj_min = std::fmin(fj_min, fj);
      fj_max = std::fmax(fj_max, fj);
    }
    const double axis_len = bounded ? -dist / na : 0.0;
    if (!bounded || !(axis_len <= kMaxDistanceM)) {
      overspray_m3_ += vol;
      return;
    }
    const Vector3<double> w_h(static_cast<double>(wind_s.x()), static_cast<double>(wind_s.y()), 0.0);
    const Vector3<double> vn_h(static_cast<double>(v_s.x()), static_cast<double>(v_s.y()), 0.0);
    const double vol_c = vol / kDropClasses;
    for (int c = 0; c < kDropClasses; ++c) {
      double t_f, e_f;
      lookup(c, axis_len, t_f, e_f);
      Vector3<double> delta = t_f * w_h + e_f * (vn_h - w_h);
      delta.z() -= normal_.dot(delta) / normal_.z();  // back onto the plane, vertically
      double dfi, dfj;
      cell_coords(origin_ + delta, dfi, dfj);
      spray_class(p + delta, x_n, y_n, a, tan_a, fi_min + dfi, fi_max + dfi, fj_min + dfj, fj_max + dfj, vol_c);
    }
  }

  /// One droplet class: the cone from apex p (already shifted by the class's
  /// drift) over the cell box [fi0, fi1] x [fj0, fj1] (continuous coordinates).
  void spray_class(const Vector3<double>& p, const Vector3<double>& x_n, const Vector3<double>& y_n,
                   const Vector3<double>& a, double tan_a, double fi0, double fi1, double fj0, double fj1,
                   double vol) {
    const int i0 = static_cast<int>(std::floor(fi0)), i1 = static_cast<int>(std::ceil(fi1));
    const int j0 = static_cast<int>(std::floor(fj0)), j1 = static_cast<int>(std::ceil(fj1));
    if (i1 <= 0 || j1 <= 0 || i0 >= nu_ || j0 >= nv_) {  // wholly off the panel
      overspray_m3_ += vol;
      return;
    }
    const int span_i = i1 - i0, span_j = j1 - j0;
    int k = 1;
    while ((span_i + k - 1) / k > kScratchSide || (span_j + k - 1) / k > kScratchSide) ++k;
    const int nbi = (span_i + k - 1) / k, nbj = (span_j + k - 1) / k;
    // Affine coefficients of (xi, eta, zeta) = (x_n, y_n, a) . (X(fi, fj) - p)
    // at block centres fi = i0 + k (bi + 1/2), fj = j0 + k (bj + 1/2).
    const Vector3<double> du = e_u_ * (static_cast<double>(k) / nu_), dv = e_v_ * (static_cast<double>(k) / nv_);
    const Vector3<double> r00 = origin_ + ((i0 + 0.5 * k) / nu_) * e_u_ + ((j0 + 0.5 * k) / nv_) * e_v_ - p;
    const W xi0 = static_cast<W>(x_n.dot(r00)), xii = static_cast<W>(x_n.dot(du)),
                 xij = static_cast<W>(x_n.dot(dv));
    const W et0 = static_cast<W>(y_n.dot(r00)), eti = static_cast<W>(y_n.dot(du)),
                 etj = static_cast<W>(y_n.dot(dv));
    const W ze0 = static_cast<W>(a.dot(r00)), zei = static_cast<W>(a.dot(du)),
                 zej = static_cast<W>(a.dot(dv));
    const W inv_t2 = static_cast<W>(1.0 / (tan_a * tan_a));
    double w_all = 0;
    switch (params_.radial_exponent) {
      case 0: w_all = weights<0>(nbi, nbj, xi0, xii, xij, et0, eti, etj, ze0, zei, zej, inv_t2); break;
      case 1: w_all = weights<1>(nbi, nbj, xi0, xii, xij, et0, eti, etj, ze0, zei, zej, inv_t2); break;
      case 2: w_all = weights<2>(nbi, nbj, xi0, xii, xij, et0, eti, etj, ze0, zei, zej, inv_t2); break;
      default: w_all = weights<3>(nbi, nbj, xi0, xii, xij, et0, eti, etj, ze0, zei, zej, inv_t2); break;
    }
    w_all *= static_cast<double>(k) * static_cast<double>(k);  // a block stands for k^2 cells
    if (!(w_all > 0.0)) {  // between cell centres: the cell under the centre takes it
      double fi, fj;
      cell_coords(p + (a.dot(normal_) < 0 ? (offset_ - normal_.dot(p)) / normal_.dot(a) : 0.0) * a, fi, fj);
      const int ci = static_cast<int>(std::floor(fi)), cj = static_cast<int>(std::floor(fj));
      if (ci >= 0 && ci < nu_ && cj >= 0 && cj < nv_) {
        cells_[index(ci, cj)] += vol;
        deposited_m3_ += vol;
      } else {
        overspray_m3_ += vol;
      }
      return;
    }
    const double scale = vol / w_all;
    const int ci0 = i0 > 0 ? i0 : 0, ci1 = i1 < nu_ ? i1 : nu_;
    const int cj0 = j0 > 0 ? j0 : 0, cj1 = j1 < nv_ ? j1 : nv_;
    double w_on = 0;
    for (int j = cj0; j < cj1; ++j) {
      const int bj = (j - j0) / k;
      const W* row = &scratch_[static_cast<std::size_t>(bj) * static_cast<std::size_t>(nbi)];
      double* cell = &cells_[index(0, j)];
      const int lo = i0 + k * row_lo_[static_cast<std::size_t>(bj)], hi = i0 + k * row_hi_[static_cast<std::size_t>(bj)];
      const int a0 = lo > ci0 ? lo : ci0, a1 = hi < ci1 ? hi : ci1;
      if (a1 <= a0) continue;
      if (k == 1) {
        const W* w = row + (a0 - i0);
        for (int i = 0; i < a1 - a0; ++i) cell[a0 + i] += scale * static_cast<double>(w[i]);
        w_on += static_cast<double>(short_sum(w, a1 - a0));
      } else {
        for (int i = a0; i < a1; ++i) {
          const double w = static_cast<double>(row[(i - i0) / k]);
          w_on += w;
          cell[i] += scale * w;
        }
      }
    }
    const double on = scale * w_on;
    deposited_m3_ += on;
    overspray_m3_ += vol - on;
  }

  /// Sum of a short row (<= 64): four independent partial sums, which the
  /// compiler keeps in one SIMD register; no alignment prologue.
  static W short_sum(const W* x, int n) {
    W a[4] = {W(0), W(0), W(0), W(0)};
    int i = 0;
    for (; i + 4 <= n; i += 4) {
      a[0] += x[i];
      a[1] += x[i + 1];
      a[2] += x[i + 2];
      a[3] += x[i + 3];
    }
    for (; i < n; ++i) a[0] += x[i];
    return (a[0] + a[1]) + (a[2] + a[3]);
  }

  /// q(u, v) / zeta^3 from xi, eta and 1 / zeta (0 behind the nozzle).
  template <int M>
  static W cone_weight(W xi, W eta, W inv, W inv_t2) {
    const W t = W(1) - (xi * xi + eta * eta) * (inv * inv) * inv_t2;
    // max(t, 0) and the step without branches: the row loops stay vectorised.
    const W tp = W(0.5) * (t + std::abs(t));
    W g = M == 0 ? static_cast<W>(t > W(0)) : tp;
    for (int m = 1; m < M; ++m) g *= tp;
    return g * inv * inv * inv;
  }

  /// Weights q(u, v) / zeta^3 at the block centres into scratch_; returns
  /// their sum. Each row is evaluated only over its chord of the cone's
  /// section, [row_lo_, row_hi_): rho^2 < 1 is the quadratic
  /// xi^2 + eta^2 - tan^2(alpha) zeta^2 < 0 in the block index (xi, eta, zeta
  /// affine), whose leading coefficient is positive for a bounded (elliptic)
  /// section; a block the rounding of the roots leaves out has a weight of
  /// order 1e-7 of the peak (it is not lost: the class is normalised by what
  /// is added). Rows are
  /// plain loops the compiler vectorises; zeta is affine, so its sign over the box
  /// is that of its four corners.
  template <int M>
  double weights(int nbi, int nbj, W xi0, W xii, W xij, W et0, W eti, W etj,
                 W ze0, W zei, W zej, W inv_t2) {
    const W zmax_i = W(nbi - 1) * zei, zmax_j = W(nbj - 1) * zej;
    const bool in_front = ze0 > W(0) && ze0 + zmax_i > W(0) && ze0 + zmax_j > W(0) &&
                          ze0 + zmax_i + zmax_j > W(0);
    const double T = 1.0 / static_cast<double>(inv_t2);
    const double dxi = static_cast<double>(xii), det = static_cast<double>(eti), dze = static_cast<double>(zei);
    const double qa = dxi * dxi + det * det - T * dze * dze;
    double sum = 0;
    for (int bj = 0; bj < nbj; ++bj) {
      const W xr = xi0 + W(bj) * xij, er = et0 + W(bj) * etj, zr = ze0 + W(bj) * zej;
      int lo = 0, hi = nbi;
      if (in_front && qa > 0.0) {
        const double x0 = static_cast<double>(xr), e0 = static_cast<double>(er), z0 = static_cast<double>(zr);
        const double qb = 2.0 * (x0 * dxi + e0 * det - T * z0 * dze);
        const double qc = x0 * x0 + e0 * e0 - T * z0 * z0;
        const double disc = qb * qb - 4.0 * qa * qc;
        if (!(disc > 0.0)) {
          lo = hi = 0;
        } else {
          const double sq = std::sqrt(disc);
          const double r0 = (-qb - sq) / (2.0 * qa), r1 = (-qb + sq) / (2.0 * qa);
          const double flo = std::ceil(r0), fhi = std::floor(r1) + 1.0;
          lo = flo < 0.0 ? 0 : (flo > nbi ? nbi : static_cast<int>(flo));
          hi = fhi < 0.0 ? 0 : (fhi > nbi ? nbi : static_cast<int>(fhi));
          if (hi < lo) hi = lo;
        }
      }
      row_lo_[static_cast<std::size_t>(bj)] = lo;
      row_hi_[static_cast<std::size_t>(bj)] = hi;
      W* out = &scratch_[static_cast<std::size_t>(bj) * static_cast<std::size_t>(nbi)];
      // No reduction inside the loops (it would keep them scalar without
      // -ffast-math); Eigen's sum below is vectorised.
      if (in_front) {
        for (int bi = lo; bi < hi; ++bi) {
          const W f = W(bi);
          out[bi] = cone_weight<M>(xr + f * xii, er + f * eti, W(1) / (zr + f * zei), inv_t2);
        }
      } else {
        for (int bi = lo; bi < hi; ++bi) {
          const W f = W(bi);
          const W ze = zr + f * zei;
          out[bi] = cone_weight<M>(xr + f * xii, er + f * eti, ze > W(0) ? W(1) / ze : W(0), inv_t2);
        }
      }
      const W row_sum = short_sum(out + lo, hi - lo);
      sum += static_cast<double>(row_sum);
    }
    return sum;
  }

  geometry::Panel<Scalar> panel_{};
  SprayParams<Scalar> params_{};
  Layout layout_{};
  double share_sum_ = 1.0;
  int nu_ = 0, nv_ = 0;
  Vector3<double> origin_ = Vector3<double>::Zero(), e_u_ = Vector3<double>::UnitX(),
                  e_v_ = Vector3<double>::UnitY(), normal_ = Vector3<double>::UnitZ();
  double offset_ = 0;
  Eigen::Matrix2d gram_inv_ = Eigen::Matrix2d::Identity();
  double cell_area_m2_ = 0;
  std::array<double, kDropClasses> diameter_m_{}, v_term_{};
  std::array<std::array<double, kTable>, kDropClasses> t_tab_{}, e_tab_{};
  double released_m3_ = 0, deposited_m3_ = 0, overspray_m3_ = 0;
  std::array<W, static_cast<std::size_t>(kScratchSide) * kScratchSide> scratch_{};
  std::array<int, kScratchSide> row_lo_{}, row_hi_{};
  std::array<double, MaxCells> cells_{};
  bool configured_ = false;
};

}  // namespace pvcoat::sim
