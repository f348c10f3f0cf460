// pvcoat/sim/smooth_trajectory.hpp — a 6-DoF trajectory whose derivatives are
// analytic: every channel (x, y, z, roll, pitch, yaw) is an offset plus a sum
// of sinusoids, so position, velocity, acceleration, attitude and body rate
// are exact at any time (no numerical differentiation in the IMU simulator).
//
// Attitude R_wb = Rz(yaw) Ry(pitch) Rx(roll); body rate from the ZYX Euler
// rates (Diebel, "Representing attitude: Euler angles, unit quaternions, and
// rotation vectors", 2006, Sec. 5.6, ZYX sequence, body-axis rates):
//   omega_b = [droll - dyaw sin(pitch);
//              dpitch cos(roll) + dyaw cos(pitch) sin(roll);
//              dyaw cos(pitch) cos(roll) - dpitch sin(roll)].
#pragma once

#include <array>
#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace pvcoat::sim {

struct TrajectorySample {
  Eigen::Matrix3d R_wb;
  Eigen::Vector3d p_w, v_w, a_w, omega_b;
};

template <std::size_t Terms = 4>
class SinusoidTrajectory {
 public:
  struct Term {
    double amplitude = 0.0, omega_rad_s = 0.0, phase_rad = 0.0;
  };
  struct Channel {
    double offset = 0.0;
    double rate = 0.0;  // linear drift per second (for yaw sweeps)
    std::array<Term, Terms> terms{};
  };
  /// Channels 0..5: x, y, z (m), roll, pitch, yaw (rad).
  std::array<Channel, 6> ch{};

  /// Value and first two derivatives of one channel.
  void channel(int i, double t, double& f, double& df, double& ddf) const {
    const Channel& c = ch[static_cast<std::size_t>(i)];
    f = c.offset + c.rate * t;
    df = c.rate;
    ddf = 0.0;
    for (const Term& k : c.terms) {
      const double s = std::sin(k.omega_rad_s * t + k.phase_rad);
      const double co = std::cos(k.omega_rad_s * t + k.phase_rad);
      f += k.amplitude * s;
      df += k.amplitude * k.omega_rad_s * co;
      ddf -= k.amplitude * k.omega_rad_s * k.omega_rad_s * s;
    }
  }

  TrajectorySample sample(double t) const {
    TrajectorySample s;
    double f[6], df[6], ddf[6];
    for (int i = 0; i < 6; ++i) channel(i, t, f[i], df[i], ddf[i]);
    s.p_w = Eigen::Vector3d(f[0], f[1], f[2]);
    s.v_w = Eigen::Vector3d(df[0], df[1], df[2]);
    s.a_w = Eigen::Vector3d(ddf[0], ddf[1], ddf[2]);
    const double r = f[3], p = f[4], y = f[5];
    s.R_wb = (Eigen::AngleAxisd(y, Eigen::Vector3d::UnitZ()) *
              Eigen::AngleAxisd(p, Eigen::Vector3d::UnitY()) *
              Eigen::AngleAxisd(r, Eigen::Vector3d::UnitX()))
                 .toRotationMatrix();
    const double dr = df[3], dp = df[4], dy = df[5];
    s.omega_b = Eigen::Vector3d(dr - dy * std::sin(p),
                                dp * std::cos(r) + dy * std::cos(p) * std::sin(r),
                                dy * std::cos(p) * std::cos(r) - dp * std::sin(r));
    return s;
  }
};

/// The paper's square flight (Table I, E5): a square of side `side_m`
/// (corners on the x and y axes) flown at height `height_m`, one lap per
/// `lap_s`, as the first three odd harmonics of a triangle wave per axis
/// (tri(tau) = 8/pi^2 sum_k (-1)^k sin((2k+1) tau)/(2k+1)^2), which rounds the
/// corners; yaw sweeps +-0.6 rad, small roll/pitch and height oscillations.
inline SinusoidTrajectory<4> square_flight(double side_m = 3.0, double height_m = 1.2,
                                           double lap_s = 30.0) {
  SinusoidTrajectory<4> tr;
  const double w = 2.0 * 3.141592653589793 / lap_s;
  const double half_diag = side_m / std::sqrt(2.0);
  const double c = 8.0 / (3.141592653589793 * 3.141592653589793) * half_diag;
  for (int k = 0; k < 3; ++k) {
    const int n = 2 * k + 1;
    const double a = c * ((k % 2 == 0) ? 1.0 : -1.0) / double(n * n);
    tr.ch[0].terms[static_cast<std::size_t>(k)] = {a, n * w, 0.0};
    tr.ch[1].terms[static_cast<std::size_t>(k)] = {a, n * w, n * 3.141592653589793 / 2.0};
  }
  tr.ch[2].offset = height_m;
  tr.ch[2].terms[0] = {0.10, 2.3 * w, 0.4};
  tr.ch[3].terms[0] = {0.05, 3.7 * w, 1.0};
  tr.ch[3].terms[1] = {0.02, 11.0 * w, 0.2};
  tr.ch[4].terms[0] = {0.05, 4.1 * w, 2.0};
  tr.ch[4].terms[1] = {0.02, 9.0 * w, 0.7};
  tr.ch[5].terms[0] = {0.6, 1.3 * w, 0.0};
  tr.ch[5].terms[1] = {0.1, 5.0 * w, 1.3};
  return tr;
}

/// A person walking laps of an ellipse with a handheld or head-worn rig:
/// semi-axes `a_m` (x) and `b_m` (y) at `speed_m_s` (the mean speed of a lap),
/// eye height `height_m`, the heading following the lap (yaw = phase + 90
/// deg, exact on a circle), the gait's 2 Hz vertical bob of 3 cm peak to
/// peak (the order of the head's excursion per step: Pozzo, Berthoz, Lefort,
/// "Head stabilization during various locomotor tasks in humans", Exp. Brain
/// Res. 82, 1990), a 1 Hz roll sway and a slow look-around in yaw. Laps of
/// the default ellipse (about 25 m) stay 1.5 m inside the walls of the E5
/// hall (LandmarkField::Options::room_half_m = 6 m).
inline SinusoidTrajectory<4> walking_loop(double a_m = 4.5, double b_m = 3.5, double speed_m_s = 1.3,
                                          double height_m = 1.6) {
  constexpr double kPi = 3.141592653589793;
  // Ramanujan's approximation of the ellipse's perimeter.
  const double h = (a_m - b_m) * (a_m - b_m) / ((a_m + b_m) * (a_m + b_m));
  const double perimeter = kPi * (a_m + b_m) * (1.0 + 3.0 * h / (10.0 + std::sqrt(4.0 - 3.0 * h)));
  const double w = 2.0 * kPi * speed_m_s / perimeter;
  SinusoidTrajectory<4> tr;
  tr.ch[0].terms[0] = {a_m, w, kPi / 2.0};  // a cos(wt)
  tr.ch[1].terms[0] = {b_m, w, 0.0};        // b sin(wt)
  tr.ch[2].offset = height_m;
  tr.ch[2].terms[0] = {0.015, 2.0 * kPi * 2.0, 0.0};  // step bob
  tr.ch[2].terms[1] = {0.05, 0.3, 1.0};               // slow height changes
  tr.ch[3].terms[0] = {0.03, 2.0 * kPi * 1.0, 0.3};   // sway, one period per two steps
  tr.ch[4].terms[0] = {0.02, 2.0 * kPi * 2.0, 0.5};
  tr.ch[4].terms[1] = {0.05, 0.4, 2.0};               // looking up and down
  tr.ch[5].offset = kPi / 2.0;
  tr.ch[5].rate = w;
  tr.ch[5].terms[0] = {0.25, 0.9, 0.0};               // looking around
  return tr;
}

}  // namespace pvcoat::sim
