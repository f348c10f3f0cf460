// hover_line — the first example: the paper's vehicle flown by the library's
// controller (control::Cascade: position -> attitude -> rate -> mixer) on the
// simulated plant (sim::Plant, rigid body + 30 ms motor lag, RK4 at the
// physics rate). It hovers at 25 cm, flies a 2 m minimum-jerk line along x,
// hovers again, and prints the tracking errors. The state fed back is the
// plant's true state (motion-capture conditions); pvcoat/estimation holds the
// MSCKF for flight without it.
//
//   usage: hover_line [--physics-hz 1000] [--control-hz 500] [--help]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "pvcoat/pvcoat.hpp"
#include "pvcoat/sim/plant.hpp"
#include "pvcoat/sim/rate_divider.hpp"

namespace {

using S = double;
using pvcoat::Vector3;

// Minimum-jerk line from x = 0 to x = L over [t0, t0 + T], hover before and
// after: x(s) = L (10 s^3 - 15 s^4 + 6 s^5), s = (t - t0) / T (Flash & Hogan 1985).
pvcoat::control::PositionSetpoint<S> reference(S t) {
  const S z = 0.25, t0 = 3.0, T = 8.0, L = 2.0;
  pvcoat::control::PositionSetpoint<S> sp;
  sp.p_w = Vector3<S>(0, 0, z);
  if (t <= t0) return sp;
  const S s = std::fmin((t - t0) / T, 1.0);
  sp.p_w.x() = L * (10 * std::pow(s, 3) - 15 * std::pow(s, 4) + 6 * std::pow(s, 5));
  if (s < 1.0) {
    sp.v_w.x() = L / T * (30 * s * s - 60 * std::pow(s, 3) + 30 * std::pow(s, 4));
    sp.a_w.x() = L / (T * T) * (60 * s - 180 * s * s + 120 * std::pow(s, 3));
  }
  return sp;
}

int usage(const char* argv0, int status) {
  std::fprintf(status ? stderr : stdout,
               "usage: %s [--physics-hz HZ] [--control-hz HZ] [--help]\n"
               "  Flies the paper's vehicle with control::Cascade on sim::Plant: 25 cm hover,\n"
               "  a 2 m line along x, hover; prints the tracking RMSE.\n"
               "  --physics-hz  plant integration rate (default 1000)\n"
               "  --control-hz  cascade rate-loop rate, must divide the physics rate (default 500)\n",
               argv0);
  return status;
}

}  // namespace

int main(int argc, char** argv) {
  S physics_hz = 1000, control_hz = 500;
  for (int i = 1; i < argc; i += 2) {
    if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) return usage(argv[0], 0);
    if (i + 1 >= argc) return usage(argv[0], 2);
    char* end = nullptr;
    const S v = std::strtod(argv[i + 1], &end);
    if (end == argv[i + 1] || *end != '\0' || !std::isfinite(v) || v <= 0) {
      std::fprintf(stderr, "hover_line: %s needs a positive number, got '%s'\n", argv[i], argv[i + 1]);
      return 2;
    }
    if (!std::strcmp(argv[i], "--physics-hz")) {
      physics_hz = v;
    } else if (!std::strcmp(argv[i], "--control-hz")) {
      control_hz = v;
    } else {
      return usage(argv[0], 2);
    }
  }
  pvcoat::sim::RateDivider control_rate;
  if (control_rate.configure(physics_hz, control_hz) != pvcoat::Status::kOk) {
    std::fprintf(stderr, "hover_line: the control rate must divide the physics rate\n");
    return 2;
  }

  pvcoat::sim::Plant<S> plant;
  const auto& vehicle = plant.model().params();
  // The cascade at its defaults (paper vehicle, rate / attitude loops at the
  // call rate, position loop at 100 Hz or the call rate if that is lower).
  pvcoat::control::Cascade<S> cascade;
  pvcoat::control::CascadeConfig<S> config;
  config.rate_rate_hz = config.attitude_rate_hz = control_hz;
  config.position_rate_hz = std::fmin(S(100), control_hz);
  if (cascade.configure(vehicle, config) != pvcoat::Status::kOk) {
    std::fprintf(stderr, "hover_line: the cascade refuses a %.0f Hz rate loop (position 100 Hz must divide it)\n",
                 control_hz);
    return 2;
  }

  pvcoat::model::QuadrotorState<S> x0;
  x0.p_w = Vector3<S>(0, 0, 0.25);
  x0.rotor_speed_rad_s.setConstant(vehicle.hover_omega_rad_s(vehicle.mass_kg));
  if (plant.reset(x0) != pvcoat::Status::kOk) return 1;

  pvcoat::control::CascadeOutput<S> cmd;
  cmd.omega_rad_s = x0.rotor_speed_rad_s;
  const S dt = 1.0 / physics_hz, t_end = 14.0;
  Vector3<S> sq_err = Vector3<S>::Zero();
  S max_err = 0;
  long n = 0;
  int saturated_steps = 0;
  for (std::uint64_t k = 0; plant.time_s() < t_end; ++k) {
    const auto sp = reference(plant.time_s());
    if (control_rate.due(k)) {
      // Hold the last command if the cascade refuses a step (it says why).
      const pvcoat::Status s = cascade.step(plant.state(), sp, S(1) / control_hz, cmd);
      if (s != pvcoat::Status::kOk) {
        std::fprintf(stderr, "hover_line: cascade step: %s\n", pvcoat::to_string(s));
        return 1;
      }
      saturated_steps += cmd.mixer_saturation != 0;
    }
    if (plant.step(dt, cmd.omega_rad_s, vehicle.mass_kg) != pvcoat::Status::kOk) return 1;
    const Vector3<S> e = plant.state().p_w - sp.p_w;
    sq_err += e.cwiseAbs2();
    max_err = std::fmax(max_err, e.norm());
    ++n;
  }
  const Vector3<S> rmse = (sq_err / S(n)).cwiseSqrt() * 100.0;
  std::printf("hover_line: paper vehicle (%.2f kg), 25 cm hover + 2 m line at up to 0.47 m/s\n",
              vehicle.mass_kg);
  std::printf("physics %.0f Hz, control::Cascade rate loop %.0f Hz, %.1f s\n", physics_hz, control_hz,
              t_end);
  std::printf("tracking RMSE  x %.2f cm  y %.2f cm  z %.2f cm   max |e| %.2f cm   saturated steps %d\n",
              rmse.x(), rmse.y(), rmse.z(), max_err * 100, saturated_steps);
  return 0;
}
