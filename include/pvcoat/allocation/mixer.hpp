// pvcoat/allocation/mixer.hpp — control allocation for a quadrotor:
// (T, tau_b) -> per-rotor forces -> rotor speeds, with saturation priority.
//
// Exact inverse of paper eq. (1)-(2) (model/rotor_wrench.hpp) whenever the
// demand is feasible, i.e. every rotor force lies in [F_min, F_max] =
// [k_f w_min^2, k_f w_max^2]. When it is not, axes are given up in the order
// PX4's sequential desaturation uses (PX4-Autopilot, ControlAllocation-
// SequentialDesaturation): yaw first, then collective thrust, roll/pitch
// last. The priorities are solved lexicographically and exactly, without
// iteration:
//   1. roll/pitch torque is scaled down (direction kept) only if its spread of
//      rotor forces alone exceeds F_max - F_min;
//   2. collective thrust moves by the smallest |delta| for which SOME yaw
//      fraction s in [0, 1] makes all four rotors feasible;
//   3. yaw gets the largest s in [0, 1] that the chosen thrust allows.
//
// Derivation (names as in mix()). With the columns of A^-1 (A of eq. (1)-(2),
// allocation_matrix, built from the airframe: model/airframe.hpp), the
// commanded rotor forces are
//   F = d_rp + base_T + s d_yaw + delta (1, 1, 1, 1),
//   d_rp   = A^-1 e_1 tau_x + A^-1 e_2 tau_y   roll/pitch,
//   base_T = A^-1 e_0 T = (T/4)(1, 1, 1, 1)     thrust,
//   d_yaw  = A^-1 e_3 tau_z = q (s_0, .., s_3),  q = k_f tau_z / (4 k_m),
// s_i = +1 for the two clockwise rotors, -1 for the two counter-clockwise
// (paper layout: (+q, -q, +q, -q)), where delta is a force added to every
// rotor (achieved collective thrust T + 4 delta) and `base` = d_rp + base_T.
// The airframe's balance conditions (sum p_i = 0, sum s_i p_i = 0, sum x_i y_i
// = 0, two rotors of each spin; QuadrotorParams::validate) are exactly what
// makes A's rows orthogonal, base_T uniform and d_yaw this two-pair pattern, and
// a common delta change thrust alone: the derivation holds for any airframe
// that validates (PX4's quad X included), with P and N the two spin pairs.
// Step 1: delta shifts all four rotors alike and s = 0 removes yaw, so the
// roll/pitch torque can be met in full (with some delta, s = 0) iff its spread
// max(d_rp) - min(d_rp) fits in F_max - F_min; if it does not, d_rp is scaled
// by range / spread, which uses the whole range and keeps the torque's
// direction (kSaturationRollPitch).
// Steps 2-3: the yaw pattern splits the rotors into the pair yaw raises, P
// (the clockwise pair when q >= 0 — paper: rotors 0, 2 — else the
// counter-clockwise pair), and the pair it lowers, N. With
// y = |q| and u = s y in [0, y] the P rotors get base_i + delta + u and the N
// rotors base_i + delta - u, so in sigma = delta + u and d = delta - u the
// constraints are a box cut by a band:
//   pL = F_min - min_P base <= sigma <= F_max - max_P base = pH,
//   nL = F_min - min_N base <=   d   <= F_max - max_N base = nH,
//   0 <= sigma - d <= 2 y.
// It is never empty: pL <= pH and nL <= nH because each pair's spread is at
// most the range after step 1, nL <= pH and pL - nH <= 0 <= 2y because the
// spread over all four rotors is too. delta = (sigma + d) / 2, so step 2 is a
// two-variable LP in (sigma, d); its feasible deltas form [lo, hi] with
//   2 lo = max(pL, nL) + max(nL, pL - 2y)        (sigma >= pL, sigma >= d >= nL;
//                                                 d >= nL, d >= sigma - 2y >= pL - 2y),
//   2 hi = min(pH, nH + 2y) + min(nH, pH)        (the same bounds from above),
// each attained at a corner of the polygon, which the inequalities above show
// feasible. delta is the point of [lo, hi] nearest 0: 0 when the demanded
// thrust fits, else lo or hi (kSaturationThrust). Step 3, delta fixed: sigma
// <= pH and d >= nL bound u from above, u = min(y, pH - delta, delta - nL),
// clamped to [0, y] against rounding; the lower bounds sigma >= pL, d <= nH
// hold for some u because delta is feasible. s = u / y (1 when y = 0);
// s < 1 sets kSaturationYaw.
// Why yaw can help thrust, never the reverse: step 2 searches over every
// s in [0, 1], so a yaw demand that lowers the pair at F_max (or raises the
// pair at F_min) lets more of the demanded thrust through; step 3 then takes
// delta as fixed, so thrust is never given up to make room for yaw, and yaw is
// never amplified or reversed (s <= 1) to help thrust.
// Frames: body x forward, y left, z up; rotors numbered as the airframe
// states them (default: the paper's free-body figure and eq. (2),
// model/quadrotor_params.hpp).
#pragma once

#include <cmath>
#include <cstdint>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/model/quadrotor_params.hpp"
#include "pvcoat/model/rotor_wrench.hpp"

namespace pvcoat::allocation {

/// Which axes the mixer had to limit (bit flags).
enum Saturation : std::uint8_t {
  kSaturationNone = 0,
  kSaturationYaw = 1u << 0,
  kSaturationThrust = 1u << 1,
  kSaturationRollPitch = 1u << 2,
};

template <typename Scalar>
struct MixerOutput {
  Vector4<Scalar> force_n = Vector4<Scalar>::Zero();        // per-rotor thrust (N)
  Vector4<Scalar> omega_rad_s = Vector4<Scalar>::Zero();    // per-rotor speed (rad/s)
  /// [T, tau_x, tau_y, tau_z] the rotor forces actually produce.
  Vector4<Scalar> achieved_wrench = Vector4<Scalar>::Zero();
  std::uint8_t saturation = kSaturationNone;
};

template <typename Scalar>
class Mixer {
 public:
  Mixer() { configure(model::QuadrotorParams<Scalar>{}); }

  /// Takes geometry, coefficients and speed limits from `p` (validated).
  Status configure(const model::QuadrotorParams<Scalar>& p) {
    const Status s = p.validate();
    if (s != Status::kOk) return s;
    A_ = model::allocation_matrix(p);
    A_inv_ = model::allocation_matrix_inverse(p);
    // The clockwise pair (s_i = +1) and the counter-clockwise pair, in rotor order.
    int ncw = 0, nccw = 0;
    for (int i = 0; i < 4; ++i) {
      if (p.yaw_sign(i) > Scalar(0)) {
        cw_[ncw++] = i;
      } else {
        ccw_[nccw++] = i;
      }
    }
    k_f_ = p.k_f;
    omega_min_ = p.omega_min_rad_s;
    omega_max_ = p.omega_max_rad_s;
    f_min_ = p.min_rotor_thrust_n();
    f_max_ = p.max_rotor_thrust_n();
    const Scalar a = p.max_moment_arm_m(), c = p.k_m / p.k_f;
    thrust_bound_n_ = Scalar(64) * f_max_;
    roll_pitch_bound_nm_ = Scalar(1e6) * a * f_max_;
    yaw_bound_nm_ = Scalar(1e6) * c * f_max_;
    return Status::kOk;
  }

  /// Allocates collective thrust `thrust_n` (N, along body z) and body torque
  /// `torque_b` (N m). On a non-finite demand returns kNonFinite and leaves `out`.
  /// Every finite demand is accepted and saturated as above; the forces and
  /// speeds written on kOk are finite.
  Status mix(Scalar thrust_n, const Vector3<Scalar>& torque_b, MixerOutput<Scalar>& out) const {
    if (!is_finite(thrust_n) || !all_finite(torque_b)) return Status::kNonFinite;
    std::uint8_t sat = kSaturationNone;
    const Scalar range = f_max_ - f_min_;

    // Far beyond what the rotors can deliver, a demand is first brought back to
    // a bound where the saturation below acts the same (exactly, in real
    // arithmetic) and nothing overflows: A^-1 tau no longer reaches inf (inf * 0
    // = NaN below), and T/4 no longer swamps the roll/pitch spread in rounding.
    // Already |T| > 8 F_max puts every rotor outside [F_min, F_max] for any yaw
    // fraction, so the thrust shift moves the result back to the same forces;
    // the bound is 64 F_max (16 times the largest collective thrust) so that no
    // demand a controller can mean is touched, while T / 4 stays within 16 F_max
    // of the roll/pitch spread (float keeps it to 1e-6 F_max). Roll/pitch and yaw
    // beyond 1e6 times what the rotors can produce are scaled (direction kept)
    // and saturate as before. Demands inside the bounds are untouched bit for bit.
    const Scalar t = clamp(thrust_n, -thrust_bound_n_, thrust_bound_n_);
    Vector3<Scalar> tau = torque_b;
    const Scalar rp = max_of(std::abs(tau(0)), std::abs(tau(1)));
    if (rp > roll_pitch_bound_nm_) tau.template head<2>() *= roll_pitch_bound_nm_ / rp;
    tau(2) = clamp(tau(2), -yaw_bound_nm_, yaw_bound_nm_);

    // 1. roll/pitch alone must fit in the force range.
    Vector4<Scalar> d_rp = A_inv_.col(1) * tau(0) + A_inv_.col(2) * tau(1);
    const Scalar spread = d_rp.maxCoeff() - d_rp.minCoeff();
    if (spread > range) {
      d_rp *= range / spread;
      sat |= kSaturationRollPitch;
    }
    // 2.-3. thrust shift delta and yaw amount u over the rotor pairs P and N.
    const Vector4<Scalar> base = d_rp + A_inv_.col(0) * t;
    const Vector4<Scalar> d_yaw = A_inv_.col(3) * tau(2);  // q s_i
    const Scalar q = d_yaw(cw_[0]);
    const bool cw_up = q >= Scalar(0);  // the clockwise pair is P when yaw raises it
    const Scalar y = std::abs(q);
    const int p0 = cw_up ? cw_[0] : ccw_[0], p1 = cw_up ? cw_[1] : ccw_[1];
    const int n0 = cw_up ? ccw_[0] : cw_[0], n1 = cw_up ? ccw_[1] : cw_[1];
    const Scalar bP_min = min_of(base(p0), base(p1));
    const Scalar bP_max = max_of(base(p0), base(p1));
    const Scalar bN_min = min_of(base(n0), base(n1));
    const Scalar bN_max = max_of(base(n0), base(n1));
    const Scalar pL = f_min_ - bP_min, pH = f_max_ - bP_max;  // sigma = delta + u
    const Scalar nL = f_min_ - bN_min, nH = f_max_ - bN_max;  // d = delta - u
    // Extreme sigma + d over the box cut by 0 <= sigma - d <= 2y (non-empty
    // because step 1 keeps each pair's spread within the range).
    const Scalar sum_min = max_of(pL, nL) + max_of(nL, pL - Scalar(2) * y);
    const Scalar sum_max = min_of(pH, nH + Scalar(2) * y) + min_of(nH, pH);
    const Scalar lo = sum_min / Scalar(2), hi = sum_max / Scalar(2);
    const Scalar delta = lo > Scalar(0) ? lo : (hi < Scalar(0) ? hi : Scalar(0));
    if (!exactly_equal(delta, Scalar(0)) || !exactly_equal(t, thrust_n)) sat |= kSaturationThrust;
    Scalar u = min_of(y, min_of(pH - delta, delta - nL));
    u = clamp(u, Scalar(0), y);
    if (u < y) sat |= kSaturationYaw;
    const Scalar s = y > Scalar(0) ? u / y : Scalar(1);

    Vector4<Scalar> force = (base.array() + delta).matrix() + s * d_yaw;
    // Rounding in the steps above may leave a rotor a few ulp outside.
    force = force.cwiseMax(f_min_).cwiseMin(f_max_);
    Vector4<Scalar> omega;
    // Unreachable with validated parameters and the bounds above; kept so that
    // kOk can never carry a non-finite force.
    if (speeds_from_forces(force, omega) != Status::kOk) return Status::kNonFinite;
    out.force_n = force;
    out.omega_rad_s = omega;
    out.achieved_wrench = A_ * force;
    out.saturation = sat;
    return Status::kOk;
  }

  /// w_i = sqrt(F_i / k_f), clamped to [omega_min, omega_max] (F = k_f w^2,
  /// paper Sec. IV). Forces below F_min map to omega_min. A non-finite force
  /// returns kNonFinite and leaves `omega_rad_s` unchanged: there is no speed
  /// that is a safe answer to NaN, so the caller must hold its last command.
  Status speeds_from_forces(const Vector4<Scalar>& force_n, Vector4<Scalar>& omega_rad_s) const {
    if (!all_finite(force_n)) return Status::kNonFinite;
    const Vector4<Scalar> f = force_n.cwiseMax(f_min_).cwiseMin(f_max_);
    omega_rad_s = (f / k_f_).cwiseSqrt().cwiseMax(omega_min_).cwiseMin(omega_max_);
    return Status::kOk;
  }

  /// Forward map, paper eq. (1)-(2): rotor forces -> [T, tau_x, tau_y, tau_z].
  Vector4<Scalar> wrench_from_forces(const Vector4<Scalar>& force_n) const { return A_ * force_n; }

  Scalar min_force_n() const { return f_min_; }
  Scalar max_force_n() const { return f_max_; }

 private:
  Matrix4<Scalar> A_ = Matrix4<Scalar>::Identity();
  Matrix4<Scalar> A_inv_ = Matrix4<Scalar>::Identity();
  int cw_[2] = {0, 2};   // rotors with s_i = +1
  int ccw_[2] = {1, 3};  // rotors with s_i = -1
  Scalar k_f_ = Scalar(1);
  Scalar omega_min_ = Scalar(0);
  Scalar omega_max_ = Scalar(1);
  Scalar f_min_ = Scalar(0);
  Scalar f_max_ = Scalar(1);
  Scalar thrust_bound_n_ = Scalar(64);
  Scalar roll_pitch_bound_nm_ = Scalar(1e6);
  Scalar yaw_bound_nm_ = Scalar(1e6);
};

}  // namespace pvcoat::allocation
