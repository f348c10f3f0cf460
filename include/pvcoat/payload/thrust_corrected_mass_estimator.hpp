// pvcoat/payload/thrust_corrected_mass_estimator.hpp — the blowdown model's
// mass prediction corrected in flight by what the vehicle feels: an extended
// Kalman filter that fuses the predicted outflow with commanded collective
// thrust, the ground-effect ratio the compensator believes, attitude and the
// measured vertical acceleration.
//
// State x = [m (kg), k_flow, s_thrust, c_ge]:
//   m       total mass;
//   k_flow  true / modelled flow (a clogged nozzle or a wrong bench value);
//   s_thrust true / commanded thrust out of ground effect (k_f error, battery
//           sag, residual accelerometer bias: all look alike);
//   c_ge    relative error of the ground-effect model: the true thrust factor
//           is 1 + (1 + c_ge)(gamma - 1) for the believed factor gamma (the
//           model's gamma - 1 is proportional to its fitted coefficient,
//           paper eq. (5)-(6), so a wrong coefficient scales gamma - 1).
// Prediction (valve open for tau of the interval, blowdown model time-scaled
// by k_flow because the flow scales every instant alike):
//   m+ = m_dry + rho V_l(Phi(V_l(m), k_flow tau))         (BlowdownModel, B3)
//   dm+/dm = Q(V_l+)/Q(V_l)  (flow-map derivative of an autonomous ODE),
//   dm+/dk = -rho Q(V_l+) tau.
// Measurement: the vertical row of paper eq. (3) with the jet reaction (B4)
// along body z (nozzle pointing down):
//   a_z + g = R33 (s T_lag (1 + (1 + c)(gamma - 1)) + 2 k Cd A dP) / m
// where T_lag is the commanded thrust through the motor lag the flight stack
// believes (first-order, exact zero-order-hold discretisation).
//
// Why a manoeuvre or ground effect does not read as a mass change:
//  - the measured acceleration is in the model: a climb needs more thrust and
//    produces the acceleration that explains it (Newton), so the innovation
//    stays zero; the thrust lag keeps the two aligned in time;
//  - the believed ground-effect ratio is in the model, and its error has its
//    own state c_ge, which is what explains a thrust change that follows
//    gamma - 1 (entering or leaving ground effect, a step in height);
//  - the mass and flow scale receive process noise only while liquid flows:
//    with the valve closed the mass cannot move except through what the
//    filter already was unsure of, and while it flows it can move only in the
//    shape of the modelled outflow (via k_flow);
//  - innovations beyond `gate_sigma` standard deviations (thrust transients
//    the lag model misses, touch-downs, gusts) are rejected, and measurements
//    at tilts beyond acos(min_tilt_cos) are skipped.
// Ideas (not code) from PX4's mc_hover_thrust_estimator (a 1-state Kalman
// filter on hover thrust fed with vertical acceleration, with innovation
// gating); pvcoat estimates mass instead, because the mass's dynamics are
// known (the outflow model) and that is what separates it from thrust errors.
//
// Satisfies the MassPolicy concept (payload/mass_policy.hpp). TimePolicy
// (payload/time_base.hpp): SecondsTime (double s, default) or MicrosecondTime
// (std::int64_t us: a float build, e.g. a Cortex-M4F, with no double in it).
//
// What shows it (tests/test_payload.cpp, against sim::TankPlant, whose
// physics and parameters differ from the models here; the estimators are
// identified from its simulated bench test, sim::simulate_bench_test):
// ThrustCorrectionFixesA30PercentFlowError (nozzle flow 30 % below the
// identified value; prints each estimator's final mass error),
// VerticalStepDoesNotMoveTheMassEstimate (0.3 m step) and
// EnteringGroundEffectDoesNotMoveTheMassEstimate (at 25 cm). The last two
// also fly the filter denied the acceleration / the ground-effect ratio and
// require the estimate to move then, which shows the checks can fail; each
// prints how far the estimate moved.
#pragma once

#include <cmath>

#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/payload/blowdown_model.hpp"
#include "pvcoat/payload/mass_policy.hpp"
#include "pvcoat/payload/tank_spec.hpp"
#include "pvcoat/payload/time_base.hpp"
#include "pvcoat/payload/valve_clock.hpp"
#include "pvcoat/payload/valve_timer.hpp"

namespace pvcoat::payload {

template <typename Scalar>
struct ThrustCorrectionOptions {
  /// Initial 1-sigmas.
  Scalar sigma_mass_kg = Scalar(0.002);     // take-off mass weighed on a 1 g scale
  Scalar sigma_flow_scale = Scalar(0.35);   // +-30 % flow errors must be inside 1 sigma
  Scalar sigma_thrust_scale = Scalar(0.05); // k_f known to a few percent
  Scalar sigma_ge_error = Scalar(0.3);      // ground-effect coefficient known to ~30 %
  /// Random-walk densities (per sqrt(s)); mass and flow only while liquid flows.
  Scalar sigma_mass_rate = Scalar(2e-4);        // kg/sqrt(s): drips, sloshing
  Scalar sigma_flow_scale_rate = Scalar(0.02);  // 1/sqrt(s): a nozzle clogging in flight
  Scalar sigma_thrust_scale_rate = Scalar(2e-4);// 1/sqrt(s): battery sag
  /// 1-sigma of one vertical acceleration sample incl. vibration (m/s^2).
  Scalar sigma_accel_m_s2 = Scalar(0.3);
  /// Motor time constant the flight stack believes (s); 0: no lag.
  Scalar thrust_lag_s = Scalar(0.03);
  /// Innovation gate (standard deviations).
  Scalar gate_sigma = Scalar(3);
  /// Skip measurements when R33 (cos of tilt) is below this.
  Scalar min_tilt_cos = Scalar(0.7);
  /// A gap between measurements longer than this restarts the thrust lag filter.
  Scalar max_gap_s = Scalar(0.1);

  Status validate() const {
    const Scalar v[] = {sigma_mass_kg, sigma_flow_scale, sigma_thrust_scale, sigma_ge_error, sigma_mass_rate,
                        sigma_flow_scale_rate, sigma_thrust_scale_rate, sigma_accel_m_s2, thrust_lag_s,
                        gate_sigma, min_tilt_cos, max_gap_s};
    for (Scalar x : v) {
      if (!std::isfinite(x)) return Status::kNonFinite;
      // At most 1e6, so that the squares (variances, 1e12) and their products
      // with the Jacobians stay far from float's overflow: a finite sigma of
      // 1e300 made the initial covariance inf.
      if (x < Scalar(0) || !(x <= Scalar(1e6))) return Status::kInvalidParameter;
    }
    // sigma_accel >= 1e-6 m/s^2 (0.1 ug, below any accelerometer's noise):
    // 5.8e-305 squared to 0, and the innovation variance to an infinite NIS.
    if (!(sigma_accel_m_s2 >= Scalar(1e-6)) || !(gate_sigma > Scalar(0)) || !(max_gap_s > Scalar(0)) ||
        min_tilt_cos > Scalar(1)) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

/// One measurement of what the vehicle feels.
template <typename Scalar>
struct ThrustMeasurement {
  /// Collective thrust commanded to the rotors (N), after any compensation.
  Scalar thrust_cmd_n = Scalar(0);
  /// Actual / commanded thrust the ground-effect model believes at the current
  /// rotor heights (thrust-weighted mean of its per-rotor factors T_out/T_in,
  /// paper eq. (5) with alpha_i; 1 out of ground effect). Pass the model's
  /// belief at the measured heights, not clipped at h_des: the clip of paper
  /// eq. (6) is a control choice, not physics.
  Scalar ge_ratio = Scalar(1);
  /// Attitude, body -> world.
  Quaternion<Scalar> q_wb = Quaternion<Scalar>::Identity();
  /// Measured vertical acceleration of the vehicle, world z up (m/s^2).
  Scalar accel_z_w_m_s2 = Scalar(0);
};

template <typename Scalar, typename TimePolicy = SecondsTime>
class ThrustCorrectedMassEstimator {
 public:
  using Clock = ValveClock<Scalar, TimePolicy>;
  using Point = typename Clock::Point;
  using Duration = typename Clock::Duration;
  using Vec = Vector4<Scalar>;
  using Mat = Matrix4<Scalar>;
  enum Index { kMass = 0, kFlow = 1, kThrust = 2, kGe = 3 };

  ThrustCorrectedMassEstimator() {
    configure(TankSpec<Scalar>{}, BlowdownParams<Scalar>{}, ValveLatency<Scalar>{},
              ThrustCorrectionOptions<Scalar>{});
  }

  /// Adopts the tank, the identified blowdown parameters, valve latency and
  /// filter tuning; restarts full at t0. Unchanged on failure.
  Status configure(const TankSpec<Scalar>& tank, const BlowdownParams<Scalar>& blowdown,
                   const ValveLatency<Scalar>& latency, const ThrustCorrectionOptions<Scalar>& p,
                   Point t0 = Point(0)) {
    BlowdownModel<Scalar> model;
    Status s = model.configure(tank, blowdown);
    if (s != Status::kOk) return s;
    s = p.validate();
    if (s != Status::kOk) return s;
    Clock clock;
    s = clock.configure(latency, t0);
    if (s != Status::kOk) return s;
    model_ = model;
    clock_ = clock;
    params_ = p;
    m_dry_ = tank.dry_mass_kg;
    m_full_ = tank.initial_mass_kg();
    inv_rho_ = Scalar(1) / tank.fluid_density_kg_m3;
    // dF_jet/dm = 2 Cd A dP/dm, dP/dm = n p / (u rho) from (B2), u = V_c - V_l.
    jet_dm_coef_ = Scalar(2) * blowdown.cd_area_m2 * blowdown.polytropic_exponent * inv_rho_;
    x_ << tank.initial_mass_kg(), Scalar(1), Scalar(1), Scalar(0);
    P_ = Vec(square(p.sigma_mass_kg), square(p.sigma_flow_scale), square(p.sigma_thrust_scale),
             square(p.sigma_ge_error))
             .asDiagonal();
    t_meas_ = t0;
    have_thrust_ = false;
    thrust_lag_n_ = Scalar(0);
    thrust_prev_n_ = Scalar(0);
    decay_ = Scalar(0);
    decay_gap_s_ = Scalar(-1);
    gated_ = 0;
    last_nis_ = Scalar(0);
    return Status::kOk;
  }

  /// Valve command (true = open) at t >= the last input time.
  Status command_valve(Point t, bool open) {
    // Bring the tank to the command time first (predict() checks t), so
    // the flow before it uses the old valve state.
    const Status s0 = predict(t);
    if (s0 != Status::kOk) return s0;
    return clock_.command(t, open);
  }

  /// Model-only step to t >= the last input time.
  Status predict(Point t) {
    Duration open;
    Vec x;
    Mat P;
    GasState<Scalar> g;
    const Status s = predicted(t, open, x, P, g);
    if (s != Status::kOk) return s;
    if (!finite(x, P)) return Status::kNonFinite;
    x_ = x;
    P_ = P;
    clock_.advance(t, open);
    return Status::kOk;
  }

  /// Predicts to t and fuses one measurement. kOk also when the measurement
  /// was gated or skipped (see gated_count(), measurement_used()). kNonFinite,
  /// kOutOfOrder, or kOutOfRange outside thrust [0, 1e7] N, |a_z| <= 1e3 m/s^2,
  /// ge_ratio [0.5, 2] or a quaternion norm off 1 by more than 1e-3.
  Status update(Point t, const ThrustMeasurement<Scalar>& z) {
    if (!TimePolicy::finite(t) || !std::isfinite(z.thrust_cmd_n) || !std::isfinite(z.ge_ratio) ||
        !z.q_wb.coeffs().allFinite() || !std::isfinite(z.accel_z_w_m_s2)) {
      return Status::kNonFinite;
    }
    if (t < clock_.time()) return Status::kOutOfOrder;
    // Physical ranges (kOutOfRange): thrust in [0, 1e7] N and |a_z| <= 1e3 m/s^2,
    // the cascade's bounds; an acceleration of 1.8e308 m/s^2 squared its
    // innovation to an infinite NIS that stayed behind kOk.
    if (z.thrust_cmd_n < Scalar(0) || !(z.thrust_cmd_n <= Scalar(1e7)) ||
        !(std::abs(z.accel_z_w_m_s2) <= Scalar(1e3)) || !(z.ge_ratio >= Scalar(0.5)) || !(z.ge_ratio <= Scalar(2)) ||
        std::abs(z.q_wb.norm() - Scalar(1)) > ScalarTraits<Scalar>::kUnitNormBand) {
      return Status::kOutOfRange;
    }
    Duration open;
    Vec x;
    Mat P;
    GasState<Scalar> g;
    const Status s = predicted(t, open, x, P, g);
    if (s != Status::kOk) return s;

    // Thrust through the believed motor lag, the previous command held (ZOH).
    // The difference of stamps first (exact in microseconds), then Scalar.
    const Scalar gap = TimePolicy::template seconds<Scalar>(TimePolicy::template between<Scalar>(t, t_meas_));
    Scalar thrust_lag = z.thrust_cmd_n;
    Scalar decay = decay_, decay_gap = decay_gap_s_;
    if (have_thrust_ && gap <= params_.max_gap_s && params_.thrust_lag_s > Scalar(0)) {
      // exp(-gap / tau), cached: a fixed-rate loop asks for the same gap each time.
      if (std::abs(gap - decay_gap_s_) > Scalar(1e-3) * gap) {
        decay = std::exp(-gap / params_.thrust_lag_s);
        decay_gap = gap;
      }
      thrust_lag = thrust_prev_n_ + (thrust_lag_n_ - thrust_prev_n_) * decay;
    }
    const bool fresh = !have_thrust_ || gap > params_.max_gap_s;

    const Quaternion<Scalar>& q = z.q_wb;
    const Scalar r33 = (q.w() * q.w() - q.x() * q.x() - q.y() * q.y() + q.z() * q.z()) /
                       q.squaredNorm();
    bool used = false;
    Scalar nis = last_nis_;
    int gated = gated_;
    if (!fresh && r33 >= params_.min_tilt_cos && thrust_lag > Scalar(0)) {
      const Scalar m = x(kMass), k = x(kFlow), sc = x(kThrust), c = x(kGe);
      const Scalar ge = Scalar(1) + (Scalar(1) + c) * (z.ge_ratio - Scalar(1));
      // Jet (B4) if the valve passes liquid now.
      Scalar jet = Scalar(0), djet_dk = Scalar(0), djet_dm = Scalar(0);
      if (clock_.timer().flowing(t) && !model_.exhausted(g)) {
        const Scalar j1 = model_.jet_force_n(g);  // at k = 1
        jet = k * j1;
        djet_dk = j1;
        djet_dm = k * jet_dm_coef_ * g.pressure_pa / g.gas_m3;
      }
      const Scalar inv_m = Scalar(1) / m;
      const Scalar thrust_ge = thrust_lag * ge;
      const Scalar h = r33 * (sc * thrust_ge + jet) * inv_m;
      Vec H;
      H << (r33 * djet_dm - h) * inv_m, r33 * djet_dk * inv_m, r33 * thrust_ge * inv_m,
          r33 * sc * thrust_lag * (z.ge_ratio - Scalar(1)) * inv_m;
      const Scalar nu = (z.accel_z_w_m_s2 + kGravity<Scalar>) - h;
      Vec PH;
      for (int i = 0; i < 4; ++i) {
        PH.coeffRef(i) = P.coeff(i, 0) * H.coeff(0) + P.coeff(i, 1) * H.coeff(1) +
                         P.coeff(i, 2) * H.coeff(2) + P.coeff(i, 3) * H.coeff(3);
      }
      const Scalar hph = H.dot(PH);
      const Scalar inv_s = Scalar(1) / (hph + square(params_.sigma_accel_m_s2));
      if (hph >= Scalar(0)) nis = nu * nu * inv_s;  // else last_nis() stays the last valid one
      // H P H^T >= 0 for a positive semi-definite P, and the update must leave
      // a non-negative diagonal; either failing means P lost definiteness by
      // cancellation (an initial sigma_mass of 1e6 kg against a 0.3 m/s^2
      // accelerometer gave S < 0, a NIS of -2098 that passed the gate and a
      // gain of the wrong sign). Such a measurement is not fused and counts
      // as gated.
      bool fuse = hph >= Scalar(0) && nu * nu * inv_s <= square(params_.gate_sigma);
      if (fuse) {
        const Vec K = PH * inv_s;
        // P - K S K^T = P - (PH PH^T) / S: (PH_i PH_j) / S is bitwise symmetric.
        Mat P_upd = P;
        P_upd.noalias() -= (PH * PH.transpose()) * inv_s;
        fuse = P_upd.diagonal().minCoeff() >= Scalar(0);
        if (fuse) {
          x += K * nu;
          P = P_upd;
          used = true;
        }
      }
      if (!fuse) ++gated;
      project(x, P);
    }
    if (!finite(x, P)) return Status::kNonFinite;

    x_ = x;
    P_ = P;
    clock_.advance(t, open);
    t_meas_ = t;
    thrust_lag_n_ = thrust_lag;
    thrust_prev_n_ = z.thrust_cmd_n;
    have_thrust_ = true;
    decay_ = decay;
    decay_gap_s_ = decay_gap;
    used_ = used;
    last_nis_ = nis;
    gated_ = gated;
    return Status::kOk;
  }

  /// The tank refilled at t (>= the last input time) to liquid_m3 in
  /// (0, the TankSpec's fill], pumped to the gas the spec's fill holds
  /// (blowdown_mass_estimator.hpp, refill). The mass restarts at the dry mass
  /// plus that liquid with the initial sigma_mass_kg (weighed as at take-off)
  /// and no correlation with the rest; the flow scale, thrust scale and
  /// ground-effect error and their covariance are kept: they belong to the
  /// nozzle, the rotors and the model, which a refill does not change. The
  /// thrust lag filter restarts (a pause on the ground is a gap). The
  /// clock's Status for a bad time, kNonFinite / kOutOfRange for the volume,
  /// kNotInitialized while the valve passes liquid at t. Unchanged on failure.
  Status refill(Point t, Scalar liquid_m3) {
    if (!TimePolicy::finite(t)) return Status::kNonFinite;
    if (t < clock_.time()) return Status::kOutOfOrder;
    // Model-only to t first, so the flow scale's covariance carries the
    // time before the refill.
    Duration open;
    Vec x;
    Mat P;
    GasState<Scalar> g;
    const Status s = predicted(t, open, x, P, g);
    if (s != Status::kOk) return s;
    if (!std::isfinite(liquid_m3)) return Status::kNonFinite;
    if (!(liquid_m3 > Scalar(0)) || !(liquid_m3 <= model_.tank().initial_liquid_m3)) return Status::kOutOfRange;
    if (clock_.timer().flowing(t)) return Status::kNotInitialized;
    if (!finite(x, P)) return Status::kNonFinite;
    x(kMass) = m_dry_ + model_.tank().fluid_density_kg_m3 * liquid_m3;
    for (int i = 0; i < 4; ++i) {
      P.coeffRef(kMass, i) = Scalar(0);
      P.coeffRef(i, kMass) = Scalar(0);
    }
    P.coeffRef(kMass, kMass) = square(params_.sigma_mass_kg);
    x_ = x;
    P_ = P;
    clock_.advance(t, open);
    have_thrust_ = false;
    return Status::kOk;
  }

  /// A floating-point time for integer stamps (MicrosecondTime) is refused
  /// at compile time, not truncated (time_base.hpp).
  template <typename T, if_float_for_integer_time_t<T, Point> = 0>
  Status command_valve(T, bool) = delete;
  template <typename T, if_float_for_integer_time_t<T, Point> = 0>
  Status update(T, const ThrustMeasurement<Scalar>&) = delete;
  template <typename T, if_float_for_integer_time_t<T, Point> = 0>
  Status predict(T) = delete;
  template <typename T, if_float_for_integer_time_t<T, Point> = 0>
  Status refill(T, Scalar) = delete;

  Scalar mass_kg() const { return x_(kMass); }
  Scalar sigma_mass_kg() const { return std::sqrt(P_(kMass, kMass)); }
  Scalar remaining_liquid_m3() const { return liquid_of(x_(kMass)); }
  bool empty() const {
    return !(x_(kMass) > model_.tank().dry_mass_kg) ||
           model_.empty(model_.state_at_liquid(remaining_liquid_m3()));
  }
  Scalar flow_scale() const { return x_(kFlow); }
  Scalar thrust_scale() const { return x_(kThrust); }
  Scalar ge_error() const { return x_(kGe); }
  const Vec& state() const { return x_; }
  const Mat& covariance() const { return P_; }
  bool measurement_used() const { return used_; }
  int gated_count() const { return gated_; }
  /// Normalised innovation squared of the last measurement.
  Scalar last_nis() const { return last_nis_; }
  Point time() const { return clock_.time(); }
  template <typename P = TimePolicy, if_seconds_time_t<P> = 0>
  double time_s() const {
    return clock_.time();
  }
  const BlowdownModel<Scalar>& model() const { return model_; }
  const ValveTimer<Scalar, TimePolicy>& valve() const { return clock_.timer(); }

 private:
  Scalar liquid_of(Scalar m) const { return held_liquid_m3((m - m_dry_) * inv_rho_); }

  /// The prediction from the last input to t (checked), not committed:
  /// cumulative open time at t, state, covariance and tank state.
  Status predicted(Point t, Duration& open, Vec& x, Mat& P, GasState<Scalar>& g) const {
    const Status s = clock_.open_time_at(t, open);
    if (s != Status::kOk) return s;
    x = x_;
    P = P_;
    propagate(clock_.open_seconds_since(open), clock_.seconds_since(t), x, P, g);
    return Status::kOk;
  }

  /// Prediction over dt_s of which open_s with liquid flowing; `g` returns the
  /// tank state at the predicted mass.
  void propagate(Scalar open_s, Scalar dt_s, Vec& x, Mat& P, GasState<Scalar>& g) const {
    if (dt_s > Scalar(0)) P(kThrust, kThrust) += square(params_.sigma_thrust_scale_rate) * dt_s;
    const Scalar rho = model_.tank().fluid_density_kg_m3;
    const GasState<Scalar> g0 = model_.state_at_liquid(liquid_of(x(kMass)));
    g = g0;
    if (!(open_s > Scalar(0)) || model_.exhausted(g0)) return;
    const Scalar k = x(kFlow) > Scalar(0) ? x(kFlow) : Scalar(0);
    const GasState<Scalar> g1 = model_.advance(g0, k * open_s);
    const Scalar q0 = model_.flow_m3_s(g0), q1 = model_.flow_m3_s(g1);
    const Scalar dm = rho * (model_.liquid_m3(g1) - model_.liquid_m3(g0));
    const Scalar f_mm = q0 > Scalar(0) ? q1 / q0 : Scalar(1);
    const Scalar f_mk = -rho * q1 * open_s;
    x(kMass) += dm;
    // P <- F P F^T with F = I except row kMass = [f_mm, f_mk, 0, 0].
    // Column kMass of P F^T is P f; entry (kMass, kMass) is f^T P f.
    Scalar row[4];
    for (int i = 0; i < 4; ++i) row[i] = f_mm * P.coeff(i, kMass) + f_mk * P.coeff(i, kFlow);
    const Scalar pmm = f_mm * row[kMass] + f_mk * row[kFlow];
    for (int i = 0; i < 4; ++i) {
      P.coeffRef(kMass, i) = row[i];
      P.coeffRef(i, kMass) = row[i];
    }
    P.coeffRef(kMass, kMass) = pmm + square(params_.sigma_mass_rate) * open_s;
    P.coeffRef(kFlow, kFlow) += square(params_.sigma_flow_scale_rate) * open_s;
    // dm <= 0 and m >= m_dry after the outflow model: only the lower bound can bite.
    if (x(kMass) < m_dry_) {
      x(kMass) = m_dry_;
      g = model_.state_at_liquid(Scalar(0));
    } else {
      g = g1;
    }
  }

  /// One sum is non-finite iff some entry is (entries are far below overflow).
  static bool finite(const Vec& x, const Mat& P) { return std::isfinite(x.sum() + P.sum()); }

  /// Physical bounds: dry mass <= m <= full; non-negative flow scale.
  void project(Vec& x, Mat& P) const {
    x(kMass) = clamp(x(kMass), m_dry_, m_full_);
    x(kFlow) = clamp(x(kFlow), Scalar(0), Scalar(5));
    x(kThrust) = clamp(x(kThrust), Scalar(0.5), Scalar(2));
    x(kGe) = clamp(x(kGe), Scalar(-1), Scalar(3));
    for (int i = 0; i < 4; ++i) {
      if (!(P.coeff(i, i) > Scalar(0))) P.coeffRef(i, i) = ScalarTraits<Scalar>::kEpsilon;
    }
  }

  BlowdownModel<Scalar> model_{};
  Clock clock_{};
  ThrustCorrectionOptions<Scalar> params_{};
  Vec x_ = Vec::Zero();
  Mat P_ = Mat::Identity();
  Point t_meas_ = Point(0);
  bool have_thrust_ = false;
  Scalar thrust_lag_n_ = Scalar(0);
  Scalar thrust_prev_n_ = Scalar(0);
  Scalar decay_ = Scalar(0);
  Scalar decay_gap_s_ = Scalar(-1);
  Scalar m_dry_ = Scalar(0), m_full_ = Scalar(0), inv_rho_ = Scalar(0), jet_dm_coef_ = Scalar(0);
  bool used_ = false;
  int gated_ = 0;
  Scalar last_nis_ = Scalar(0);
};

static_assert(is_mass_policy_template_v<ThrustCorrectedMassEstimator>,
              "ThrustCorrectedMassEstimator must provide S mass_kg() const");

}  // namespace pvcoat::payload
