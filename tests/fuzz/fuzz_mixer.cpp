// tests/fuzz/fuzz_mixer.cpp — the mixer (allocation/mixer.hpp) on fuzzed
// airframes (model/airframe.hpp, model/quadrotor_params.hpp, rotor_layout.hpp)
// and fuzzed wrench demands, in float and in double (first byte).
//
// Airframes: the paper's X, PX4's quad X, explicit X / H / + layouts with any
// arm lengths, spin pairs and heights, an X rotated by any yaw, and raw
// positions (mostly rejected); vehicle coefficients near and far from the
// physical ranges of QuadrotorParams::validate.
//
// Invariants:
//  - Mixer::configure and RotorLayout::set_vehicle accept exactly what
//    QuadrotorParams::validate accepts, and change nothing when they refuse
//    (the same demand mixes bit for bit as before);
//  - paper_x_airframe(l) and px4_quad_x(l) validate for every arm the vehicle
//    range allows (they are balanced by construction);
//  - mix(): kNonFinite iff the demand has a NaN/Inf, with `out` untouched;
//    otherwise kOk with every rotor force in [F_min, F_max] and every speed
//    finite and in [w_min, w_max] (the rotors can do nothing else), speeds
//    sqrt(F / k_f) (F = k_f w^2), achieved wrench = A F;
//  - saturation priority as documented (inside the demand bounds where the
//    mixer is exact): an axis not flagged is delivered exactly; roll/pitch,
//    when flagged, keeps its direction and shrinks; yaw, when flagged, keeps
//    its sign and shrinks (never amplified or reversed); a demand whose rotor
//    forces A^-1 w all lie in the range is not flagged at all; a roll/pitch
//    torque whose force spread fits the range is not flagged; and thrust is
//    not flagged when some yaw fraction s in [0, 1] lets it through (yaw is
//    given up before thrust);
//  - speeds_from_forces: kNonFinite and untouched for a non-finite force,
//    else speeds in [w_min, w_max].
#include <cmath>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "fuzz/fuzz_input.hpp"
#include "pvcoat/allocation/mixer.hpp"
#include "pvcoat/model/airframe.hpp"
#include "pvcoat/model/quadrotor_params.hpp"
#include "pvcoat/model/rotor_layout.hpp"
#include "pvcoat/model/rotor_wrench.hpp"

#include <Eigen/LU>

namespace {

using pvcoat::Status;
using pvcoat::fuzz::Input;
using pvcoat::fuzz::num;
using pvcoat::fuzz::same_coeffs;
using pvcoat::model::RotorSpin;

template <typename S>
using Vec3 = pvcoat::Vector3<S>;
template <typename S>
using Vec4 = pvcoat::Vector4<S>;



template <typename S>
bool same_output(const pvcoat::allocation::MixerOutput<S>& a, const pvcoat::allocation::MixerOutput<S>& b) {
  return same_coeffs(a.force_n, b.force_n) && same_coeffs(a.omega_rad_s, b.omega_rad_s) &&
         same_coeffs(a.achieved_wrench, b.achieved_wrench) && a.saturation == b.saturation;
}

template <typename S>
pvcoat::model::Airframe<S> fuzz_airframe(Input& in) {
  using pvcoat::model::Airframe;
  Airframe<S> f;
  const int kind = in.integer(0, 7);
  const S a = num<S>(in, 0.05, 1.0);
  const S b = in.flag() ? a : num<S>(in, 0.05, 1.0);
  switch (kind) {
    case 0: return f;  // the paper's X from the arm length
    case 1: return pvcoat::model::px4_quad_x(a);
    case 2: return pvcoat::model::paper_x_airframe(a);
    case 3:  // H (x = +-a, y = +-b)
      f.explicit_positions = true;
      f.position_b = {Vec3<S>(a, b, S(0)), Vec3<S>(-a, b, S(0)), Vec3<S>(-a, -b, S(0)), Vec3<S>(a, -b, S(0))};
      break;
    case 4:  // +
      f.explicit_positions = true;
      f.position_b = {Vec3<S>(a, S(0), S(0)), Vec3<S>(S(0), b, S(0)), Vec3<S>(-a, S(0), S(0)),
                      Vec3<S>(S(0), -b, S(0))};
      break;
    case 5: {  // a square X rotated by any yaw (balanced for every angle)
      const S psi = num<S>(in, -3.2, 3.2), c = std::cos(psi), s = std::sin(psi);
      f.explicit_positions = true;
      const S xs[4] = {a, -a, -a, a}, ys[4] = {a, a, -a, -a};
      for (std::size_t i = 0; i < 4; ++i) {
        f.position_b[i] = Vec3<S>(c * xs[i] - s * ys[i], s * xs[i] + c * ys[i], S(0));
      }
      break;
    }
    default:  // raw positions
      f.explicit_positions = true;
      for (auto& p : f.position_b) p = Vec3<S>(num<S>(in, -1, 1), num<S>(in, -1, 1), num<S>(in, -1, 1));
      break;
  }
  if (kind >= 3) {
    const S z = num<S>(in, -0.1, 0.1);
    for (auto& p : f.position_b) p.z() += z;
    // Which rotors turn clockwise: the diagonal pairs balance, others do not.
    const int spins = in.integer(0, 5);
    const int pairs[6][2] = {{0, 2}, {1, 3}, {0, 1}, {0, 3}, {1, 2}, {2, 3}};
    f.spin = {RotorSpin::kCounterClockwise, RotorSpin::kCounterClockwise, RotorSpin::kCounterClockwise,
              RotorSpin::kCounterClockwise};
    f.spin[static_cast<std::size_t>(pairs[spins][0])] = RotorSpin::kClockwise;
    f.spin[static_cast<std::size_t>(pairs[spins][1])] = RotorSpin::kClockwise;
    if (in.integer(0, 15) == 0) f.spin[0] = static_cast<RotorSpin>(in.integer(-3, 3));  // not a spin
  }
  return f;
}

template <typename S>
pvcoat::model::QuadrotorParams<S> fuzz_vehicle(Input& in) {
  pvcoat::model::QuadrotorParams<S> p;
  if (in.integer(0, 3) != 0) {
    p.mass_kg = num<S>(in, 0.01, 100.0);
    p.arm_length_m = num<S>(in, 1e-3, 10.0);
    p.k_f = num<S>(in, 1e-12, 1e-3);
    p.k_m = p.k_f * num<S>(in, 1e-5, 1.0);
    p.omega_max_rad_s = num<S>(in, 10.0, 1e5);
    p.omega_min_rad_s = p.omega_max_rad_s * num<S>(in, 0.0, 0.99);
    const S j = num<S>(in, 1e-6, 10.0);
    p.inertia_kgm2 = Vec3<S>(j, j, S(1.5) * j).asDiagonal();
  }
  p.airframe = fuzz_airframe<S>(in);
  return p;
}

template <typename S>
double tol_rel() {
  return std::is_same<S, float>::value ? 2e-4 : 1e-9;
}

template <typename S>
void check_mix(const pvcoat::allocation::Mixer<S>& mixer, const pvcoat::model::QuadrotorParams<S>& p,
               S thrust, const Vec3<S>& tau) {
  using namespace pvcoat::allocation;
  MixerOutput<S> out;
  out.force_n.setConstant(S(-7));
  out.saturation = 0xff;
  const MixerOutput<S> sentinel = out;
  const Status st = mixer.mix(thrust, tau, out);
  const bool finite = std::isfinite(thrust) && tau.allFinite();
  if (!finite) {
    PVCOAT_FUZZ_CHECK(st == Status::kNonFinite);
    PVCOAT_FUZZ_CHECK(same_output(out, sentinel));
    return;
  }
  PVCOAT_FUZZ_CHECK(st == Status::kOk);
  const S f_min = p.min_rotor_thrust_n(), f_max = p.max_rotor_thrust_n();
  PVCOAT_FUZZ_CHECK(out.force_n.allFinite() && out.omega_rad_s.allFinite() && out.achieved_wrench.allFinite());
  PVCOAT_FUZZ_CHECK((out.force_n.array() >= f_min).all() && (out.force_n.array() <= f_max).all());
  PVCOAT_FUZZ_CHECK((out.omega_rad_s.array() >= p.omega_min_rad_s).all());
  PVCOAT_FUZZ_CHECK((out.omega_rad_s.array() <= p.omega_max_rad_s).all());
  PVCOAT_FUZZ_CHECK((out.saturation & ~(kSaturationYaw | kSaturationThrust | kSaturationRollPitch)) == 0);
  // F = k_f w^2 (the speed clamp can only bite by rounding).
  for (int i = 0; i < 4; ++i) {
    const double f = double(p.k_f) * double(out.omega_rad_s(i)) * double(out.omega_rad_s(i));
    PVCOAT_FUZZ_CHECK(std::abs(f - double(out.force_n(i))) <= 4 * tol_rel<S>() * double(f_max));
  }

  // Everything below in double, with the mixer's own A (exact for balanced frames).
  const Eigen::Matrix4d A = pvcoat::model::allocation_matrix(p).template cast<double>();
  const Eigen::Matrix4d A_inv = A.inverse();
  const Eigen::Vector4d achieved = A * out.force_n.template cast<double>();
  const double fmax = double(f_max), fmin = double(f_min), range = fmax - fmin;
  const double arm = double(p.max_moment_arm_m()), c = double(p.k_m) / double(p.k_f);
  // The bounds inside which the mixer promises exactness (mixer.hpp).
  if (!(std::abs(double(thrust)) <= 64 * fmax) || !(std::abs(double(tau(0))) <= 1e6 * arm * fmax) ||
      !(std::abs(double(tau(1))) <= 1e6 * arm * fmax) || !(std::abs(double(tau(2))) <= 1e6 * c * fmax)) {
    return;
  }
  const Eigen::Vector4d w(double(thrust), double(tau(0)), double(tau(1)), double(tau(2)));
  // Tolerances: rounding of forces of size |T|/4 + spreads, mapped through A.
  const double f_scale = fmax + std::abs(w(0)) + (A_inv.col(1) * w(1) + A_inv.col(2) * w(2)).cwiseAbs().maxCoeff() +
                         (A_inv.col(3) * w(3)).cwiseAbs().maxCoeff();
  const double e = 16 * tol_rel<S>() * f_scale;  // force tolerance (N)
  const double e_t = 4 * e, e_rp = 4 * e * arm, e_y = 4 * e * c;
  const std::uint8_t sat = out.saturation;

  if (!(sat & kSaturationThrust)) PVCOAT_FUZZ_CHECK(std::abs(achieved(0) - w(0)) <= e_t);
  if (!(sat & kSaturationRollPitch)) {
    PVCOAT_FUZZ_CHECK(std::abs(achieved(1) - w(1)) <= e_rp && std::abs(achieved(2) - w(2)) <= e_rp);
  } else {
    // Direction kept, magnitude shrunk: a = k w, 0 <= k <= 1.
    const double cross = achieved(1) * w(2) - achieved(2) * w(1);
    const double n = std::hypot(w(1), w(2));
    PVCOAT_FUZZ_CHECK(std::abs(cross) <= e_rp * n);
    PVCOAT_FUZZ_CHECK(achieved(1) * w(1) + achieved(2) * w(2) >= -e_rp * n);
    PVCOAT_FUZZ_CHECK(std::hypot(achieved(1), achieved(2)) <= n + e_rp);
  }
  if (!(sat & kSaturationYaw)) {
    PVCOAT_FUZZ_CHECK(std::abs(achieved(3) - w(3)) <= e_y);
  } else {
    PVCOAT_FUZZ_CHECK(achieved(3) * w(3) >= -e_y * std::abs(w(3)));  // never reversed
    PVCOAT_FUZZ_CHECK(std::abs(achieved(3)) <= std::abs(w(3)) + e_y);  // never amplified
  }

  // Feasible demands are delivered unflagged.
  const Eigen::Vector4d f_exact = A_inv * w;
  if ((f_exact.array() >= fmin + e).all() && (f_exact.array() <= fmax - e).all()) {
    PVCOAT_FUZZ_CHECK(sat == kSaturationNone);
  }
  const Eigen::Vector4d d_rp = A_inv.col(1) * w(1) + A_inv.col(2) * w(2);
  if (d_rp.maxCoeff() - d_rp.minCoeff() <= range - e) PVCOAT_FUZZ_CHECK(!(sat & kSaturationRollPitch));
  // Yaw before thrust: with the roll/pitch delivered and the demanded thrust,
  // if some yaw fraction s in [0, 1] makes every rotor feasible, thrust is not flagged.
  if (!(sat & kSaturationRollPitch)) {
    const Eigen::Vector4d base = d_rp + A_inv.col(0) * w(0), d_yaw = A_inv.col(3) * w(3);
    double s_lo = 0, s_hi = 1;
    bool ok = true;
    for (int i = 0; i < 4 && ok; ++i) {
      const double lo = fmin + e - base(i), hi = fmax - e - base(i);  // lo <= s dy <= hi
      const double dy = d_yaw(i);
      if (std::abs(dy) <= 1e-300) {
        ok = lo <= 0 && 0 <= hi;
      } else if (dy > 0) {
        s_lo = std::fmax(s_lo, lo / dy);
        s_hi = std::fmin(s_hi, hi / dy);
      } else {
        s_lo = std::fmax(s_lo, hi / dy);
        s_hi = std::fmin(s_hi, lo / dy);
      }
    }
    if (ok && s_lo <= s_hi) PVCOAT_FUZZ_CHECK(!(sat & kSaturationThrust));
  }
}

template <typename S>
void run(Input& in) {
  using pvcoat::allocation::Mixer;
  // Airframe builders are balanced for every arm length in range.
  {
    const S l = num<S>(in, 2e-3, 5.0);
    if (std::isfinite(l) && l >= S(2e-3) && l <= S(5)) {
      pvcoat::model::QuadrotorParams<S> p;
      p.airframe = pvcoat::model::px4_quad_x(l);
      PVCOAT_FUZZ_CHECK(p.validate() == Status::kOk);
      p.airframe = pvcoat::model::paper_x_airframe(l);
      PVCOAT_FUZZ_CHECK(p.validate() == Status::kOk);
    }
  }
  Mixer<S> mixer;
  pvcoat::model::QuadrotorParams<S> vehicle;
  pvcoat::model::RotorLayout<S> layout;
  int ops = 0;
  while (!in.empty() && ops++ < 200) {
    const int op = in.integer(0, 7);
    if (op == 0) {
      const pvcoat::model::QuadrotorParams<S> p = fuzz_vehicle<S>(in);
      const Status v = p.validate();
      pvcoat::allocation::MixerOutput<S> before, after;
      const Vec3<S> tau(S(0.1), S(-0.05), S(0.01));
      PVCOAT_FUZZ_CHECK(mixer.mix(S(10), tau, before) == Status::kOk);
      const Status s = mixer.configure(p);
      PVCOAT_FUZZ_CHECK(s == v);
      const pvcoat::model::RotorLayout<S> layout_before = layout;
      PVCOAT_FUZZ_CHECK(layout.set_vehicle(p) == v);
      if (s == Status::kOk) {
        vehicle = p;
        for (int i = 0; i < 4; ++i) {
          PVCOAT_FUZZ_CHECK(layout.position_b(static_cast<std::size_t>(i)) == p.rotor_position_b(i));
        }
      } else {
        PVCOAT_FUZZ_CHECK(mixer.mix(S(10), tau, after) == Status::kOk);
        PVCOAT_FUZZ_CHECK(same_output(before, after));
        for (std::size_t i = 0; i < 4; ++i) {
          PVCOAT_FUZZ_CHECK(same_coeffs(layout.position_b(i), layout_before.position_b(i)));
        }
      }
    } else if (op == 1) {
      Vec4<S> f;
      for (int i = 0; i < 4; ++i) f(i) = num<S>(in, -10.0, 2.0 * double(vehicle.max_rotor_thrust_n()));
      Vec4<S> w = Vec4<S>::Constant(S(-3));
      const Vec4<S> w0 = w;
      const Status s = mixer.speeds_from_forces(f, w);
      if (!f.allFinite()) {
        PVCOAT_FUZZ_CHECK(s == Status::kNonFinite && same_coeffs(w, w0));
      } else {
        PVCOAT_FUZZ_CHECK(s == Status::kOk && w.allFinite());
        PVCOAT_FUZZ_CHECK((w.array() >= vehicle.omega_min_rad_s).all() &&
                          (w.array() <= vehicle.omega_max_rad_s).all());
      }
    } else {
      // Demands scaled to the vehicle: mostly near its range, sometimes far beyond.
      const double fmax = double(vehicle.max_rotor_thrust_n());
      const double arm = double(vehicle.max_moment_arm_m()), c = double(vehicle.k_m / vehicle.k_f);
      const double k = op == 7 ? 1e4 : 1.5;
      const S t = num<S>(in, -0.5 * fmax, 4.5 * fmax * (op == 7 ? 20 : 1));
      const Vec3<S> tau(num<S>(in, -k * arm * fmax, k * arm * fmax), num<S>(in, -k * arm * fmax, k * arm * fmax),
                        num<S>(in, -k * c * fmax, k * c * fmax));
      check_mix(mixer, vehicle, t, tau);
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Input in(data, size);
  if (in.flag()) {
    run<float>(in);
  } else {
    run<double>(in);
  }
  return 0;
}
