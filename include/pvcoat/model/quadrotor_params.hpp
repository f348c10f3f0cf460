// pvcoat/model/quadrotor_params.hpp — physical parameters of an X quadrotor.
//
// Frames: body x forward, y left, z up. By default rotor numbering as the
// paper's free-body figure (Fig. 3): 0 front-right, 1 back-right, 2 back-left,
// 3 front-left, each on an arm of length `arm_length_m` at 45 deg to x_b.
// Rotors 0 and 2 produce +z reaction torque (k_m w^2), 1 and 3 produce -z
// (paper eq. (2), third row). Another airframe (rotor positions, spin
// directions, e.g. PX4's quad X) is stated in `airframe` (model/airframe.hpp);
// the mixer, the dynamics and the rotor layout all read it from here.
//
// Accepted ranges (validate(); anything else is kInvalidParameter). They span
// a 1 g micro-quadrotor to a 1 t heavy-lift vehicle with margin, and are what
// keeps every derived quantity (F_max = k_f w_max^2, A^-1 with 1 / a^2 and
// 1 / c^2, c = k_m / k_f) finite and well above the float underflow limit:
//   mass_kg                [1e-3, 1e3] kg
//   arm_length_m           [1e-3, 10] m
//   rotor_radius_m         [1e-3, 10] m
//   k_f                    [1e-12, 1] N s^2/rad^2
//   k_m / k_f              [1e-5, 1] m   (real propellers: 5-30 mm)
//   omega_max_rad_s        (omega_min, 1e5] rad/s (1e5 rad/s is ~1 Mrpm)
//   F_max = k_f w_max^2    [1e-4, 1e6] N
//   inertia eigenvalues    [1e-9, 1e4] kg m^2
//   motor_time_constant_s  [0, 10] s
//   airframe               two rotors of each spin, rotors 1 mm..10 m from the
//                          centre, balanced (model/airframe.hpp)
#pragma once

#include <array>
#include <cmath>
#include <cstddef>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/model/airframe.hpp"

namespace pvcoat::model {

template <typename Scalar>
struct QuadrotorParams {
  /// Take-off mass incl. 150 ml of liquid (paper Sec. II-A): 1.56 kg.
  Scalar mass_kg = Scalar(1.56);
  /// Motor-to-centre arm: the paper's 34 cm motor-to-motor diagonal / 2.
  Scalar arm_length_m = Scalar(0.17);
  /// Propeller radius r (paper Sec. IV-A, eq. (5)): 0.10 m.
  Scalar rotor_radius_m = Scalar(0.10);
  /// Inertia about the centre of mass, body axes (kg m^2). Not given in the
  /// paper; derived as a composite body (parallel-axis sums): four 60 g
  /// motor+propeller point masses at 0.17 m, a 0.40 kg battery (0.15 x 0.04 x
  /// 0.07 m box), 0.70 kg of electronics, camera and tank (0.15 x 0.15 x 0.10 m
  /// box) and 0.10 kg of arms (rods of 0.34 m): Ixx = Iyy = 6.6e-3, Izz = 1.14e-2.
  Matrix3<Scalar> inertia_kgm2 =
      (Vector3<Scalar>(Scalar(6.6e-3), Scalar(6.6e-3), Scalar(1.14e-2))).asDiagonal();
  /// Thrust coefficient F = k_f w^2 (N s^2/rad^2). From the static thrust
  /// coefficient of an 8 x 4.5 in propeller, C_T ~= 0.10 (UIUC propeller data,
  /// Brandt & Selig 2011): k_f = C_T rho_air D^4 / (4 pi^2) with D = 2 r = 0.2 m,
  /// rho_air = 1.225 kg/m^3 -> 4.96e-6.
  Scalar k_f = Scalar(4.96e-6);
  /// Drag-torque coefficient tau = k_m w^2 (N m s^2/rad^2), from C_P ~= 0.040 of
  /// the same propeller: k_m = C_P rho_air D^5 / (2 pi)^3 -> 6.3e-8
  /// (k_m / k_f = 12.7 mm, typical of 8-10 in propellers).
  Scalar k_m = Scalar(6.3e-8);
  /// Maximum rotor speed (rad/s). The paper hovers at ~54 % of maximum thrust
  /// (Sec. II-A): F_max = m g / (4 * 0.54) = 7.085 N per rotor, so
  /// w_max = sqrt(F_max / k_f) = 1195 rad/s (11.4 krpm, plausible for an
  /// 8 in propeller on 3S).
  Scalar omega_max_rad_s = Scalar(1195.0);
  /// Minimum (idle) rotor speed (rad/s); ESCs keep motors spinning in flight.
  Scalar omega_min_rad_s = Scalar(0.0);
  /// First-order motor speed lag time constant (s). Not in the paper; 8 in
  /// propellers on 2212-class motors show 20-50 ms step responses (e.g.
  /// Bangura & Mahony, "Thrust control for multirotor aerial vehicles", IEEE
  /// T-RO 2017); 30 ms is the middle of that range.
  Scalar motor_time_constant_s = Scalar(0.03);
  /// Rotor positions and spin directions; default the paper's X on arm_length_m.
  Airframe<Scalar> airframe{};

  /// Moment arm of each rotor about x_b and y_b: l / sqrt(2) (paper eq. (2)).
  Scalar moment_arm_m() const { return arm_length_m / std::sqrt(Scalar(2)); }
  Scalar max_rotor_thrust_n() const { return k_f * omega_max_rad_s * omega_max_rad_s; }
  Scalar min_rotor_thrust_n() const { return k_f * omega_min_rad_s * omega_min_rad_s; }
  /// Rotor speed that holds `mass_kg` in hover with all four rotors equal.
  Scalar hover_omega_rad_s(Scalar mass) const {
    return std::sqrt(mass * kGravity<Scalar> / (Scalar(4) * k_f));
  }

  /// Rotor position in the body frame (m): the airframe's, or the paper's X.
  Vector3<Scalar> rotor_position_b(int i) const {
    if (airframe.explicit_positions) return airframe.position_b[static_cast<std::size_t>(i)];
    const Scalar a = moment_arm_m();
    // front-right, back-right, back-left, front-left
    const Scalar sx[4] = {Scalar(1), Scalar(-1), Scalar(-1), Scalar(1)};
    const Scalar sy[4] = {Scalar(-1), Scalar(-1), Scalar(1), Scalar(1)};
    return Vector3<Scalar>(sx[i] * a, sy[i] * a, Scalar(0));
  }
  std::array<Vector3<Scalar>, 4> rotor_positions_b() const {
    return {rotor_position_b(0), rotor_position_b(1), rotor_position_b(2), rotor_position_b(3)};
  }
  /// +1 for a rotor whose reaction torque is +z_b (clockwise from above; paper:
  /// rotors 0, 2), -1 otherwise (paper eq. (2)).
  Scalar yaw_sign(int i) const { return airframe.yaw_sign(i); }
  /// True for the paper's layout exactly (default positions and spins).
  bool paper_layout() const {
    const Airframe<Scalar> d{};
    return !airframe.explicit_positions && airframe.spin == d.spin;
  }
  /// Largest roll or pitch moment arm over the rotors, max |x_i|, |y_i| (m).
  Scalar max_moment_arm_m() const {
    Scalar a = Scalar(0);
    for (int i = 0; i < 4; ++i) {
      const Vector3<Scalar> r = rotor_position_b(i);
      a = std::fmax(a, std::fmax(std::abs(r.x()), std::abs(r.y())));
    }
    return a;
  }

  /// kOk when every parameter lies in its physical domain.
  Status validate() const {
    const bool finite = std::isfinite(mass_kg) && std::isfinite(arm_length_m) &&
                        std::isfinite(rotor_radius_m) && inertia_kgm2.allFinite() &&
                        std::isfinite(k_f) && std::isfinite(k_m) &&
                        std::isfinite(omega_max_rad_s) && std::isfinite(omega_min_rad_s) &&
                        std::isfinite(motor_time_constant_s);
    if (!finite) return Status::kNonFinite;
    if (!(mass_kg > 0) || !(arm_length_m > 0) || !(rotor_radius_m > 0) || !(k_f > 0) ||
        !(k_m > 0) || !(omega_max_rad_s > omega_min_rad_s) || omega_min_rad_s < 0 ||
        !(motor_time_constant_s >= 0)) {
      return Status::kInvalidParameter;
    }
    // Physical ranges of the header comment (positivity alone let 1e-308 kg or
    // w_max = 1e200 through, and the mixer then produced NaN).
    const auto in = [](Scalar x, Scalar lo, Scalar hi) { return x >= lo && x <= hi; };
    const Scalar f_max = max_rotor_thrust_n();
    const Status layout = airframe.validate_layout(rotor_positions_b());
    if (layout != Status::kOk) return layout;
    if (!in(mass_kg, Scalar(1e-3), Scalar(1e3)) || !in(arm_length_m, Scalar(1e-3), Scalar(10)) ||
        !in(rotor_radius_m, Scalar(1e-3), Scalar(10)) || !in(k_f, Scalar(1e-12), Scalar(1)) ||
        !in(k_m / k_f, Scalar(1e-5), Scalar(1)) || !(omega_max_rad_s <= Scalar(1e5)) ||
        !in(f_max, Scalar(1e-4), Scalar(1e6)) || !(motor_time_constant_s <= Scalar(10))) {
      return Status::kInvalidParameter;
    }
    // Inertia must be symmetric positive definite and obey the triangle
    // inequality of principal moments (a physical rigid body).
    const Matrix3<Scalar> J = inertia_kgm2;
    if (!((J - J.transpose()).cwiseAbs().maxCoeff() <=
          ScalarTraits<Scalar>::kNormTolerance * J.cwiseAbs().maxCoeff())) {
      return Status::kInvalidParameter;
    }
    Eigen::SelfAdjointEigenSolver<Matrix3<Scalar>> es(J, Eigen::EigenvaluesOnly);
    const Vector3<Scalar> ev = es.eigenvalues();
    if (!(ev(0) >= Scalar(1e-9)) || !(ev(2) <= Scalar(1e4)) ||
        ev(0) + ev(1) < ev(2) * (Scalar(1) - ScalarTraits<Scalar>::kNormTolerance)) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

/// The paper's vehicle (the defaults above), named for readability at call sites.
template <typename Scalar>
inline QuadrotorParams<Scalar> paper_vehicle() {
  return QuadrotorParams<Scalar>{};
}

}  // namespace pvcoat::model
