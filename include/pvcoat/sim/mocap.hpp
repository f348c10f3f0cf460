// pvcoat/sim/mocap.hpp — a motion-capture-like state source: the true pose and
// velocity with small white noise, as the paper's E1-E3 used for feedback
// (mocap at 200 Hz, millimetre-level accuracy, paper Sec. V-A).
#pragma once

#include "pvcoat/core/so3.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/model/quadrotor_state.hpp"
#include "pvcoat/sim/random.hpp"

namespace pvcoat::sim {

template <typename Scalar>
struct MocapParams {
  Scalar sigma_position_m = Scalar(1e-3);       // "millimetre-level"
  Scalar sigma_velocity_m_s = Scalar(5e-3);     // differentiated positions, filtered
  Scalar sigma_attitude_rad = Scalar(2e-3);     // ~0.1 deg
  Scalar sigma_rate_rad_s = Scalar(5e-3);       // the flight controller's gyro
};

template <typename Scalar>
class Mocap {
 public:
  explicit Mocap(const MocapParams<Scalar>& p = MocapParams<Scalar>{}) : p_(p) {}

  /// A noisy copy of the true rigid-body state (rotor speeds copied as they are).
  model::QuadrotorState<Scalar> measure(const model::QuadrotorState<Scalar>& truth,
                                        Random& rng) const {
    model::QuadrotorState<Scalar> m = truth;
    m.p_w += noise3(rng, p_.sigma_position_m);
    m.v_w += noise3(rng, p_.sigma_velocity_m_s);
    m.q_wb = so3::integrate_body_rate(truth.q_wb, noise3(rng, p_.sigma_attitude_rad), Scalar(1));
    m.omega_b += noise3(rng, p_.sigma_rate_rad_s);
    return m;
  }

 private:
  // Draws in a fixed order (constructor arguments would be evaluated in an
  // order the compiler chooses, and the figures would differ between g++ and clang++).
  static Vector3<Scalar> noise3(Random& rng, Scalar sigma) {
    Vector3<Scalar> n;
    for (int i = 0; i < 3; ++i) n(i) = static_cast<Scalar>(rng.normal()) * sigma;
    return n;
  }
  MocapParams<Scalar> p_;
};

}  // namespace pvcoat::sim
