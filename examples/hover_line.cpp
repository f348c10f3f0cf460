// hover_line — closed-loop flight of the paper's vehicle in the simulator:
// hover at 25 cm, fly a 2 m straight line along x at 0.25 m/s, hover again.
// The controller here is a deliberately minimal PD (position -> tilt ->
// torque); pvcoat::control holds the real cascade. Prints tracking errors.
//
//   usage: hover_line [--physics-hz 1000] [--control-hz 500]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "pvcoat/pvcoat.hpp"

namespace {

using S = double;
using pvcoat::Quaternion;
using pvcoat::Vector3;

struct Setpoint {
  Vector3<S> p_w, v_w, a_w;
};

// Minimum-jerk line from x0 to x1 over [t0, t0 + T]; hover before and after.
Setpoint reference(S t) {
  const S z = 0.25, t0 = 3.0, T = 8.0, L = 2.0;
  Setpoint sp{Vector3<S>(0, 0, z), Vector3<S>::Zero(), Vector3<S>::Zero()};
  if (t <= t0) return sp;
  const S s = std::fmin((t - t0) / T, 1.0);
  // x(s) = L (10 s^3 - 15 s^4 + 6 s^5) (Flash & Hogan 1985)
  sp.p_w.x() = L * (10 * std::pow(s, 3) - 15 * std::pow(s, 4) + 6 * std::pow(s, 5));
  if (s < 1.0) {
    sp.v_w.x() = L / T * (30 * s * s - 60 * std::pow(s, 3) + 30 * std::pow(s, 4));
    sp.a_w.x() = L / (T * T) * (60 * s - 180 * s * s + 120 * std::pow(s, 3));
  }
  return sp;
}

// Minimal PD: desired acceleration -> thrust and tilt; PD on the attitude error.
struct MinimalPd {
  S kp = 6.0, kd = 4.0;          // position: wn = 2.45 rad/s, zeta = 0.82
  S katt = 120.0, kw = 18.0;     // attitude per unit inertia: wn = 11 rad/s, zeta = 0.82
  void compute(const pvcoat::model::QuadrotorState<S>& x, const Setpoint& sp, S mass,
               const Eigen::Matrix3d& J, S& thrust, Vector3<S>& torque) const {
    const Vector3<S> a_des = sp.a_w + kp * (sp.p_w - x.p_w) + kd * (sp.v_w - x.v_w) +
                             Vector3<S>(0, 0, pvcoat::kGravity<S>);
    const Vector3<S> z_b = x.q_wb * Vector3<S>::UnitZ();
    thrust = mass * a_des.dot(z_b);
    const Quaternion<S> q_des = Quaternion<S>::FromTwoVectors(Vector3<S>::UnitZ(), a_des.normalized());
    const Vector3<S> e = pvcoat::so3::log(Quaternion<S>(x.q_wb.conjugate() * q_des));
    torque = J * (katt * e - kw * x.omega_b) + x.omega_b.cross(J * x.omega_b);
  }
};

}  // namespace

int main(int argc, char** argv) {
  S physics_hz = 1000, control_hz = 500;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--physics-hz")) physics_hz = std::atof(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--control-hz")) control_hz = std::atof(argv[i + 1]);
    else { std::fprintf(stderr, "unknown option %s\n", argv[i]); return 2; }
  }
  pvcoat::sim::Plant<S> plant;
  pvcoat::allocation::Mixer<S> mixer;
  pvcoat::sim::RateDivider control_rate;
  if (control_rate.configure(physics_hz, control_hz) != pvcoat::Status::kOk) {
    std::fprintf(stderr, "control rate must divide the physics rate\n");
    return 2;
  }
  const auto& p = plant.model().params();
  pvcoat::model::QuadrotorState<S> x0;
  x0.p_w = Vector3<S>(0, 0, 0.25);
  x0.rotor_speed_rad_s.setConstant(p.hover_omega_rad_s(p.mass_kg));
  (void)plant.reset(x0);

  const MinimalPd pd;
  pvcoat::allocation::MixerOutput<S> out;
  out.omega_rad_s = x0.rotor_speed_rad_s;
  const S dt = 1.0 / physics_hz, t_end = 14.0;
  Vector3<S> sq_err = Vector3<S>::Zero();
  S max_err = 0;
  long n = 0;
  int saturated_steps = 0;
  for (std::uint64_t k = 0; plant.time_s() < t_end; ++k) {
    const Setpoint sp = reference(plant.time_s());
    if (control_rate.due(k)) {
      S thrust;
      Vector3<S> torque;
      pd.compute(plant.state(), sp, p.mass_kg, p.inertia_kgm2, thrust, torque);
      if (mixer.mix(thrust, torque, out) != pvcoat::Status::kOk) return 1;
      saturated_steps += out.saturation != 0;
    }
    if (plant.step(dt, out.omega_rad_s, p.mass_kg) != pvcoat::Status::kOk) return 1;
    const Vector3<S> e = plant.state().p_w - sp.p_w;
    sq_err += e.cwiseAbs2();
    max_err = std::fmax(max_err, e.norm());
    ++n;
  }
  const Vector3<S> rmse = (sq_err / S(n)).cwiseSqrt() * 100.0;
  std::printf("hover_line: paper vehicle (1.56 kg), 25 cm hover + 2 m line at up to 0.47 m/s\n");
  std::printf("physics %.0f Hz, control %.0f Hz, %.1f s, minimal PD controller\n", physics_hz,
              control_hz, t_end);
  std::printf("tracking RMSE  x %.2f cm  y %.2f cm  z %.2f cm   max |e| %.2f cm   saturated steps %d\n",
              rmse.x(), rmse.y(), rmse.z(), max_err * 100, saturated_steps);
  return 0;
}
