// paper_experiments — the paper's closed-loop experiments E1-E4 (Sec. V-B,
// V-C, V-D) reproduced in the simulator on the paper's vehicle, with the
// paper's figure beside each simulated one (E4, the outdoor coverage flight,
// is the whole mission with VIO in the loop: see run_e4), and E5 (VIO, Table I).
//
//   usage: paper_experiments [--experiment E1|E2|E3|E4|E5|all] [--format table|csv]
//                            [--csv-dir DIR] [--runs N] [--rho-heights working|low]
//
// The world (never the compensator's models, never tuned to a figure):
//   sim::Plant (rigid body, 30 ms motor lag, RK4 at 1 kHz) with
//   sim::MultirotorGroundEffect (3-D image model of Sanchez-Cuevas et al.
//   2017 with edge loss: not the paper's eq. (5)), sim::Wind (indoor drafts:
//   mean 0.2 m/s along x, 0.1 m/s along y, Gauss-Markov gusts 0.15 m/s per
//   axis, 2 s correlation; rotor + body drag) and sim::TankPlant (polytropic
//   gas, hydrostatic head, orifice + line losses, valve delays, jet reaction).
//   Feedback from sim::Mocap (1 mm, 5 mm/s, 0.1 deg, 5 mrad/s white noise),
//   sampled at the 500 Hz control rate.
// The flight stack: control::Cascade (rate/attitude 500 Hz, position 100 Hz,
//   default gains, integrator OFF as in the paper's E1-E3) with
//   aero::GroundEffectCompensation over the panel the experiment flies over
//   and a payload mass estimator.
// Identification first, as a user would (paper Sec. IV):
//   rho  — sim::calibrate_rho: level hovers at 8 heights (0.25 ... 1.0 m) over
//          the middle of a flat panel in the world's ground effect, hover
//          thrust noise 0.5 % of m g, least squares on eq. (5);
//   tank — sim::simulate_bench_test: valve opened on the bench, kitchen scale
//          (1 g) read every second for 90 s, then payload::fit_constant_flow
//          (the paper's f, first 10 s) and payload::fit_blowdown (Cd A and p_0).
//   The estimators get the user's TankSpec (paper's numbers: 250 ml, 150 ml,
//   240 kPa, 1.0 g/cm^3, 1.41 kg dry), not the world's parameters.
// Experiments (3 runs per condition; run r uses the same seed in every
// condition, so on/off are paired over the same gusts and sensor noise):
//   E1 panel level at z = 0, 2.3 m along x (x in [0, 2.3]); 3 s hover at
//      x = -1, then a line at 25 cm to x = 3.3 (0.3 m/s cruise, 1.5 s
//      raised-cosine ramps). rmse_z_cm over the samples with the body centre
//      above the panel footprint ("when flying over the panel"), pooled over runs.
//   E2 panel tilted 12.4 deg rising along +y, hover 25 cm (vertically) above
//      its centre; 5 s settling, then 60 s measured: rmse_y_cm, rmse_z_cm.
//   E3 hover 1 m above a floor (in the world's ground effect, GE comp off),
//      valve opened at 5 s and left open (the tank runs dry at ~79 s), 95 s:
//      final_abs_z_err_cm = mean |z - z_ref| over the last 5 s, mean of the
//      runs. comp_on uses the thrust-corrected estimator (lowest error while
//      liquid flows, printed below the table); comp_off is the same flight
//      stack with mass compensation switched off at run time.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "pvcoat/pvcoat.hpp"
#include "pvcoat/sim.hpp"
#include "pvcoat/sim/coating_scenario.hpp"
#include "e5_vio.hpp"
#include "../coating_run.hpp"

namespace {

using S = double;
using pvcoat::Quaternion;
using pvcoat::Status;
using pvcoat::Vector2;
using pvcoat::Vector3;
using pvcoat::Vector4;
namespace aero = pvcoat::aero;
namespace control = pvcoat::control;
namespace geometry = pvcoat::geometry;
namespace model = pvcoat::model;
namespace payload = pvcoat::payload;
namespace sim = pvcoat::sim;

using Surface = geometry::Panel<S>;
using WorldGroundEffect = sim::MultirotorGroundEffect<Surface>;
using World = model::EffectSet<WorldGroundEffect, sim::Wind<S>, sim::TankPlant<S>>;
using Comp = aero::GroundEffectCompensation<Surface>;

constexpr S kPhysicsDt = 1e-3;   // 1 kHz physics
constexpr int kControlDiv = 2;   // 500 Hz rate loop (the cascade runs position at 100 Hz)
constexpr S kControlDt = kPhysicsDt * kControlDiv;
constexpr int kLogDiv = 20;      // time series at 50 Hz

[[noreturn]] void die(const char* what, Status s) {
  std::fprintf(stderr, "paper_experiments: %s failed: %s\n", what, pvcoat::to_string(s));
  std::exit(1);
}
void check(Status s, const char* what) {
  if (s != Status::kOk) die(what, s);
}

// ---------------------------------------------------------------------------
// Surfaces.

/// A 1.1 x 2.3 m panel: 2.3 m along x, 1.1 m along its slope (rising along +y
/// by `tilt_rad`), centred at (cx, 0, 0).
Surface make_panel(S cx, S tilt_rad, S length_x = 2.3, S width = 1.1) {
  Surface p;
  check(p.from_centre(Vector3<S>(cx, 0, 0), length_x, width, tilt_rad), "panel");
  return p;
}

// ---------------------------------------------------------------------------
// Identification (done once, before any experiment).

struct Identified {
  aero::RhoFit<S> rho{};
  payload::TankSpec<S> tank{};          // what the user knows + identified p_0
  payload::BlowdownParams<S> blowdown{};
  S flow_m3_s = 0;                      // paper eq. (7) f
  S blowdown_rms_ml = 0;
};

sim::TankPlantParams<S> world_tank() { return sim::TankPlantParams<S>{}; }

sim::MultirotorGroundEffectParams<S> world_ge() { return sim::MultirotorGroundEffectParams<S>{}; }

/// Calibration hover heights (m). "working": from the compensator's clipping
/// height h_des = 25 cm up (eq. (6) never uses a height below h_des, so rho
/// must be right from there up); "low": also 15 and 20 cm, where the world's
/// image model departs most from (r/4h)^2 (a sensitivity run).
std::array<S, 8> calibration_heights(bool low) {
  if (low) return {0.15, 0.20, 0.25, 0.30, 0.40, 0.50, 0.70, 1.00};
  return {0.25, 0.275, 0.30, 0.35, 0.40, 0.50, 0.70, 1.00};
}

Identified identify(bool low_heights) {
  // The user's calibration (sim/coating_scenario.hpp): rho hovers over the
  // middle of a flat panel (paper Sec. IV-A), a bench test of the dispersion
  // system (Sec. IV-C), each fitted with the library's fits.
  sim::CoatingWorldParams world;
  world.ground_effect = world_ge();
  world.tank = world_tank();
  sim::IdentificationOptions o;
  o.hover_panel = make_panel(0, 0);
  o.hover_heights_m = calibration_heights(low_heights);
  o.bench_seed = 7;
  const sim::VehicleIdentification v = sim::identify_vehicle(world, o);
  if (v.status != Status::kOk) die("identification", v.status);
  Identified id;
  id.rho = v.rho;
  id.tank = v.tank;
  id.blowdown = v.blowdown;
  id.flow_m3_s = v.flow_m3_s;
  id.blowdown_rms_ml = v.blowdown_rms_m3 * 1e6;
  return id;
}

// ---------------------------------------------------------------------------
// References.

/// Straight line along x at constant height: hover, then cruise at v_max with
/// raised-cosine acceleration ramps of length ta, from x0 to x1.
struct Line {
  S x0, x1, z, t_start, v_max, ta;
  S duration() const { return t_start + (x1 - x0) / v_max + ta + 2.0; }
  control::PositionSetpoint<S> at(S t) const {
    control::PositionSetpoint<S> sp;
    sp.p_w = Vector3<S>(x0, 0, z);
    const S L = x1 - x0, tc = L / v_max - ta;  // cruise time (ramps cover v_max ta in total)
    S tau = t - t_start;
    if (tau <= 0) return sp;
    const S pi = pvcoat::kPi<S>;
    // Distance and speed of the raised-cosine ramp after time u in [0, ta].
    const auto ramp_x = [&](S u) { return v_max * (u / 2 - ta / (2 * pi) * std::sin(pi * u / ta)); };
    const auto ramp_v = [&](S u) { return v_max * 0.5 * (1 - std::cos(pi * u / ta)); };
    const auto ramp_a = [&](S u) { return v_max * 0.5 * pi / ta * std::sin(pi * u / ta); };
    S x, v, a;
    if (tau < ta) {
      x = ramp_x(tau), v = ramp_v(tau), a = ramp_a(tau);
    } else if (tau < ta + tc) {
      x = ramp_x(ta) + v_max * (tau - ta), v = v_max, a = 0;
    } else if (tau < 2 * ta + tc) {
      const S u = 2 * ta + tc - tau;
      x = L - ramp_x(u), v = ramp_v(u), a = -ramp_a(u);
    } else {
      x = L, v = 0, a = 0;
    }
    sp.p_w.x() = x0 + x;
    sp.v_w.x() = v;
    sp.a_w.x() = a;
    return sp;
  }
};

// ---------------------------------------------------------------------------
// Mass estimators behind one interface for the experiment loop.

enum class Estimator { kConstantFlow, kBlowdown, kThrustCorrected };
const char* estimator_name(Estimator e) {
  switch (e) {
    case Estimator::kConstantFlow: return "constant_flow";
    case Estimator::kBlowdown: return "blowdown";
    case Estimator::kThrustCorrected: return "thrust_corrected";
  }
  return "?";
}

/// Valve latency from the solenoid's datasheet (not the world's 15 / 25 ms).
payload::ValveLatency<S> datasheet_latency() { return payload::ValveLatency<S>{S(0.010), S(0.020)}; }

void configure(payload::ConstantFlowMassEstimator<S>& e, const Identified& id) {
  check(e.configure(id.tank, id.flow_m3_s, datasheet_latency()), "constant-flow estimator");
}
void configure(payload::BlowdownMassEstimator<S>& e, const Identified& id) {
  check(e.configure(id.tank, id.blowdown, datasheet_latency()), "blowdown estimator");
}
void configure(payload::ThrustCorrectedMassEstimator<S>& e, const Identified& id) {
  payload::ThrustCorrectionOptions<S> p;
  p.thrust_lag_s = S(0.03);  // the ESC/motor time constant the flight stack believes
  check(e.configure(id.tank, id.blowdown, datasheet_latency(), p), "thrust-corrected estimator");
}

/// What the vehicle's own sensors give the thrust-corrected estimator.
struct FlightData {
  S t = 0;
  S thrust_cmd_n = 0;
  S ge_ratio = 1;
  Quaternion<S> q_wb = Quaternion<S>::Identity();
  S accel_z = 0;
};
void feed(payload::ConstantFlowMassEstimator<S>& e, const FlightData& d) { check(e.update(d.t), "mass update"); }
void feed(payload::BlowdownMassEstimator<S>& e, const FlightData& d) { check(e.update(d.t), "mass update"); }
void feed(payload::ThrustCorrectedMassEstimator<S>& e, const FlightData& d) {
  payload::ThrustMeasurement<S> z;
  z.thrust_cmd_n = d.thrust_cmd_n;
  z.ge_ratio = d.ge_ratio;
  z.q_wb = d.q_wb;
  z.accel_z_w_m_s2 = d.accel_z;
  check(e.update(d.t, z), "mass update");
}

// ---------------------------------------------------------------------------
// One closed-loop run.

struct RunSpec {
  Surface panel;             // the world's and the compensator's surface
  bool ge_comp = false;
  bool mass_comp = false;
  S duration_s = 10;
  S valve_open_at_s = -1;    // < 0: never
  std::uint64_t seed = 1;
  // Metric window: samples with t in [t_from, t_to] and (if over_panel) the
  // body centre above the panel's footprint.
  S t_from = 0, t_to = 1e9;
  bool over_panel = false;
};

struct Sample {
  S t, x, y, z, y_ref, z_ref;
  bool in_window;
};

struct RunResult {
  std::vector<Sample> log;  // 50 Hz
  S sse_y = 0, sse_z = 0, sum_abs_z = 0;
  long n = 0;
  S tank_empty_at_s = -1;
  // While liquid flows (valve open, tank not empty): z error statistics.
  S discharge_sse_z = 0, discharge_max_abs_z = 0;
  long discharge_n = 0;
  S thrust_min_ratio = 1;  // lowest applied compensation ratio (diagnostic)
  S rmse_y_cm() const { return n ? 100 * std::sqrt(sse_y / S(n)) : 0; }
  S rmse_z_cm() const { return n ? 100 * std::sqrt(sse_z / S(n)) : 0; }
  S mean_abs_z_cm() const { return n ? 100 * sum_abs_z / S(n) : 0; }
  S discharge_rmse_z_cm() const {
    return discharge_n ? 100 * std::sqrt(discharge_sse_z / S(discharge_n)) : 0;
  }
};

template <typename Reference, typename MassEstimator>
RunResult fly(const RunSpec& spec, const Reference& ref, const Identified& id) {
  using Cascade = control::Cascade<S, Comp, MassEstimator>;
  const model::QuadrotorParams<S> vehicle = model::paper_vehicle<S>();

  // World.
  WorldGroundEffect ge(spec.panel);
  check(ge.configure(world_ge()), "world ground effect");
  sim::WindParams<S> wp;
  wp.mean_w = Vector3<S>(0.2, 0.1, 0.0);
  wp.sigma_gust_m_s = 0.15;
  wp.gust_tau_s = 2.0;
  sim::Wind<S> wind;
  check(wind.configure(wp), "wind");
  sim::Plant<S, World> plant(World(ge, wind, sim::TankPlant<S>(world_tank())));
  check(plant.configure(vehicle), "plant");
  sim::TankPlant<S>& tank = plant.effect().template get<2>();
  sim::Wind<S>& gusts = plant.effect().template get<1>();
  const sim::Mocap<S> mocap;
  sim::Random rng(spec.seed);

  // Flight stack.
  Comp comp(spec.panel);
  aero::GroundEffectCompensationParams<S> cp;
  cp.model.rho = id.rho.rho;
  cp.model.rotor_radius_m = vehicle.rotor_radius_m;
  check(comp.configure(cp), "compensation");
  MassEstimator mass;
  configure(mass, id);
  Cascade cascade(comp, mass);
  cascade.set_integrator_enabled(false);
  cascade.set_compensation_enabled(spec.ge_comp);
  cascade.set_mass_compensation_enabled(spec.mass_comp);

  // Start at the first setpoint, at rest, rotors at hover speed (no ground effect).
  model::QuadrotorState<S> x0;
  x0.p_w = ref.at(0).p_w;
  x0.rotor_speed_rad_s.setConstant(vehicle.hover_omega_rad_s(tank.mass_kg()));
  check(plant.reset(x0), "plant reset");

  RunResult r;
  r.log.reserve(static_cast<std::size_t>(spec.duration_s / (kPhysicsDt * kLogDiv)) + 2);
  typename Cascade::Output out;
  bool valve = false;
  S vz_prev = 0;
  const long steps = std::lround(spec.duration_s / kPhysicsDt);
  for (long k = 0; k < steps; ++k) {
    const S t = S(k) * kPhysicsDt;
    const control::PositionSetpoint<S> sp = ref.at(t);
    if (k % kControlDiv == 0) {
      const model::QuadrotorState<S>& truth = plant.state();
      // Valve schedule: open once and keep open (release the whole tank).
      if (!valve && spec.valve_open_at_s >= 0 && t >= spec.valve_open_at_s) {
        valve = true;
        tank.command_valve(true);
        check(cascade.mass_policy().command_valve(t, true), "valve command");
      }
      // Vehicle sensors for the estimator: IMU vertical acceleration (0.3 m/s^2
      // vibration noise, 0.02 m/s^2 residual bias) and the thrust it commanded.
      const model::QuadrotorState<S> meas = mocap.measure(truth, rng);
      FlightData d;
      d.t = t;
      d.thrust_cmd_n = cascade.last_output().force_n.sum();
      d.q_wb = meas.q_wb;
      d.accel_z = (truth.v_w.z() - vz_prev) / kControlDt + S(0.3) * rng.normal() + S(0.02);
      vz_prev = truth.v_w.z();
      // What the compensator's model believes the rotors really give (eq. (5)),
      // thrust-weighted over the rotors.
      {
        d.ge_ratio = 1;
        (void)aero::believed_thrust_gain(cascade.compensation(), meas.p_w, meas.q_wb.normalized(),
                                         cascade.last_output().force_n, d.ge_ratio);
        feed(cascade.mass_policy(), d);
        check(cascade.step(meas, sp, kControlDt, out), "cascade step");
        r.thrust_min_ratio = std::min(r.thrust_min_ratio, out.force_ratio.minCoeff());
      }
    }
    check(gusts.advance(kPhysicsDt, rng), "wind");
    check(tank.step(kPhysicsDt), "tank");
    check(plant.step(kPhysicsDt, out.omega_rad_s, tank.mass_kg()), "plant step");
    if (r.tank_empty_at_s < 0 && tank.empty()) r.tank_empty_at_s = t + kPhysicsDt;

    const S tn = t + kPhysicsDt;
    const Vector3<S>& p = plant.state().p_w;
    const control::PositionSetpoint<S> spn = ref.at(tn);
    bool in = tn >= spec.t_from && tn <= spec.t_to;
    if (in && spec.over_panel) in = spec.panel.overlap_fraction(p, S(1e-3)) > S(0.5);
    if (in) {
      const S ey = p.y() - spn.p_w.y(), ez = p.z() - spn.p_w.z();
      r.sse_y += ey * ey;
      r.sse_z += ez * ez;
      r.sum_abs_z += std::abs(ez);
      ++r.n;
    }
    if (valve && !tank.empty()) {
      const S ez = p.z() - spn.p_w.z();
      r.discharge_sse_z += ez * ez;
      r.discharge_max_abs_z = std::max(r.discharge_max_abs_z, std::abs(ez));
      ++r.discharge_n;
    }
    if ((k + 1) % kLogDiv == 0) r.log.push_back({tn, p.x(), p.y(), p.z(), spn.p_w.y(), spn.p_w.z(), in});
  }
  return r;
}

// ---------------------------------------------------------------------------
// Output.

struct Row {
  std::string experiment, condition, metric;
  double value, paper;
};

struct Series {
  std::string condition;
  std::vector<RunResult> runs;
};

void write_series(const std::string& dir, const std::string& experiment,
                  const std::vector<Series>& series) {
  const std::string path = dir + "/" + experiment + "_timeseries.csv";
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) {
    std::fprintf(stderr, "paper_experiments: cannot write %s\n", path.c_str());
    std::exit(1);
  }
  std::fprintf(f, "experiment,condition,run,t,x,y,z,y_ref,z_ref,in_metric\n");
  for (const Series& s : series) {
    for (std::size_t r = 0; r < s.runs.size(); ++r) {
      for (const Sample& q : s.runs[r].log) {
        std::fprintf(f, "%s,%s,%zu,%.3f,%.5f,%.5f,%.5f,%.5f,%.5f,%d\n", experiment.c_str(),
                     s.condition.c_str(), r, q.t, q.x, q.y, q.z, q.y_ref, q.z_ref, q.in_window ? 1 : 0);
      }
    }
  }
  std::fclose(f);
}

double mean(const std::vector<RunResult>& runs, double (*m)(const RunResult&)) {
  double s = 0;
  for (const RunResult& r : runs) s += m(r);
  return runs.empty() ? 0 : s / double(runs.size());
}
/// RMSE pooled over the runs (sum of squares over all samples of all runs).
double pooled_rmse_z(const std::vector<RunResult>& runs) {
  double sse = 0;
  long n = 0;
  for (const RunResult& r : runs) sse += r.sse_z, n += r.n;
  return n ? 100 * std::sqrt(sse / double(n)) : 0;
}
double pooled_rmse_y(const std::vector<RunResult>& runs) {
  double sse = 0;
  long n = 0;
  for (const RunResult& r : runs) sse += r.sse_y, n += r.n;
  return n ? 100 * std::sqrt(sse / double(n)) : 0;
}

/// E3 diagnostics beside the paper's metric (no paper figure for them).
struct DischargeStats {
  std::string condition;
  double rmse_cm, max_cm, empty_at_s;
};
std::vector<DischargeStats> g_e3_discharge;

struct Options {
  std::string experiment = "all";
  bool csv = false;
  std::string csv_dir;
  int runs = 3;
  bool low_heights = false;
  int e5_runs = 20;             // the issue: >= 20 seeded runs
  double e5_duration_s = 720;   // the paper's 12-minute flight
};

// ---------------------------------------------------------------------------
// The experiments.

std::vector<Row> run_e1(const Options& o, const Identified& id) {
  // Panel 2.3 m along x from x = 0 to 2.3, level at z = 0 (raised on a stand:
  // the floor is > 1 m below the rotors, < 0.1 % thrust, left out). Line at
  // 25 cm from x = -1.0 (off the panel) to 3.3 (off again) at 0.3 m/s.
  const Surface panel = make_panel(1.15, 0);
  const Line line{-1.0, 3.3, 0.25, 3.0, 0.3, 1.5};
  std::vector<Series> series;
  std::vector<Row> rows;
  const double paper[2] = {1.5, 7.2};
  for (int c = 0; c < 2; ++c) {
    Series s{c == 0 ? "comp_on" : "comp_off", {}};
    for (int r = 0; r < o.runs; ++r) {
      RunSpec spec;
      spec.panel = panel;
      spec.ge_comp = c == 0;
      spec.duration_s = line.duration();
      spec.seed = 1000 + std::uint64_t(r);
      spec.over_panel = true;
      s.runs.push_back(fly<Line, payload::ConstantFlowMassEstimator<S>>(spec, line, id));
    }
    rows.push_back({"E1", s.condition, "rmse_z_cm", pooled_rmse_z(s.runs), paper[c]});
    series.push_back(std::move(s));
  }
  if (!o.csv_dir.empty()) write_series(o.csv_dir, "E1", series);
  return rows;
}

struct Hover {
  Vector3<S> p;
  control::PositionSetpoint<S> at(S) const {
    control::PositionSetpoint<S> sp;
    sp.p_w = p;
    return sp;
  }
};

std::vector<Row> run_e2(const Options& o, const Identified& id) {
  // 12.4 deg panel rising along +y, centred at the origin; hover 25 cm
  // (vertically) above its centre. 5 s to settle after arriving, then the
  // paper's 60 s measured.
  const Surface panel = make_panel(0, 12.4 * pvcoat::kPi<S> / 180);
  const Hover hover{Vector3<S>(0, 0, 0.25)};
  std::vector<Series> series;
  std::vector<Row> rows;
  const double paper_y[2] = {8.3, 8.1}, paper_z[2] = {1.8, 11.9};
  for (int c = 0; c < 2; ++c) {
    Series s{c == 0 ? "comp_on" : "comp_off", {}};
    for (int r = 0; r < o.runs; ++r) {
      RunSpec spec;
      spec.panel = panel;
      spec.ge_comp = c == 0;
      spec.duration_s = 65;
      spec.t_from = 5;
      spec.seed = 2000 + std::uint64_t(r);
      s.runs.push_back(fly<Hover, payload::ConstantFlowMassEstimator<S>>(spec, hover, id));
    }
    rows.push_back({"E2", s.condition, "rmse_y_cm", pooled_rmse_y(s.runs), paper_y[c]});
    rows.push_back({"E2", s.condition, "rmse_z_cm", pooled_rmse_z(s.runs), paper_z[c]});
    series.push_back(std::move(s));
  }
  if (!o.csv_dir.empty()) write_series(o.csv_dir, "E2", series);
  return rows;
}

constexpr Estimator kDefaultEstimator = Estimator::kThrustCorrected;

std::vector<Row> run_e3(const Options& o, const Identified& id) {
  // Hover 1.0 m above the floor (a 10 x 10 m surface in the world's ground
  // effect); valve opened at t = 5 s and held open until the end; the tank
  // runs dry after ~70 s. Final error: mean |z - z_ref| over the last 5 s.
  const Surface floor_surface = make_panel(0, 0, 10.0, 10.0);
  const Hover hover{Vector3<S>(0, 0, 1.0)};
  const S duration = 95, open_at = 5;
  std::vector<Series> series;
  std::vector<Row> rows;
  const auto run_condition = [&](const std::string& name, bool mass_comp, Estimator e) {
    Series s{name, {}};
    for (int r = 0; r < o.runs; ++r) {
      RunSpec spec;
      spec.panel = floor_surface;
      spec.ge_comp = false;
      spec.mass_comp = mass_comp;
      spec.duration_s = duration;
      spec.valve_open_at_s = open_at;
      spec.t_from = duration - 5;
      spec.seed = 3000 + std::uint64_t(r);
      switch (e) {
        case Estimator::kConstantFlow:
          s.runs.push_back(fly<Hover, payload::ConstantFlowMassEstimator<S>>(spec, hover, id));
          break;
        case Estimator::kBlowdown:
          s.runs.push_back(fly<Hover, payload::BlowdownMassEstimator<S>>(spec, hover, id));
          break;
        case Estimator::kThrustCorrected:
          s.runs.push_back(fly<Hover, payload::ThrustCorrectedMassEstimator<S>>(spec, hover, id));
          break;
      }
    }
    const double v = mean(s.runs, [](const RunResult& x) { return x.mean_abs_z_cm(); });
    g_e3_discharge.push_back(
        {name, mean(s.runs, [](const RunResult& x) { return x.discharge_rmse_z_cm(); }),
         mean(s.runs, [](const RunResult& x) { return 100 * x.discharge_max_abs_z; }),
         mean(s.runs, [](const RunResult& x) { return x.tank_empty_at_s; })});
    rows.push_back({"E3", name, "final_abs_z_err_cm", v, mass_comp ? 2.7 : 32.7});
    series.push_back(std::move(s));
  };
  run_condition("comp_on", true, kDefaultEstimator);
  for (Estimator e : {Estimator::kConstantFlow, Estimator::kBlowdown, Estimator::kThrustCorrected}) {
    run_condition(std::string("comp_on_") + estimator_name(e), true, e);
  }
  run_condition("comp_off", false, kDefaultEstimator);
  if (!o.csv_dir.empty()) write_series(o.csv_dir, "E3", series);
  return rows;
}

/// E4: the paper's outdoor coverage flight (Sec. V-D, Fig. 10-12) as a whole
/// mission (pvcoat/sim/coating_scenario.hpp): take-off, detection, coverage
/// of a 1.1 x 2.3 m panel tilted 12.4 deg with its long side up the slope
/// (the paper's x along the short side, sweeps along x, y up the slope),
/// 7 cm sweeps at 25 cm, VIO in the loop, return and landing; both
/// compensations on, then both off (paired seeds); the position integrator
/// off as in E1-E3 (the paper's Fig. 12 shows the uncompensated altitude
/// drifting with the mass, which an integrator would have removed).
/// Wind: a light breeze, 1.5 m/s mean along x at panel height (Beaufort 2,
/// 1.6-3.3 m/s at 10 m, roughly halved at 1 m by the logarithmic boundary
/// layer over grass) with Gauss-Markov gusts of 0.45 m/s per axis (30 %
/// turbulence intensity, typical of the surface layer) and 2 s correlation.
std::vector<Row> run_e4(const Options& o) {
  sim::CoatingScenario base;
  {
    const Vector3<S> c(3.0, 0.0, 0.7);
    check(base.world.panel.from_centre(c, 1.1, 2.3, 12.4 * pvcoat::kPi<S> / 180.0), "E4 panel");
    base.mission.search_point_w = c + Vector3<S>(0.2, -0.2, 2.3);  // the site plan: 30 cm off
  }
  base.world.wind.mean_w = Vector3<S>(1.5, 0.0, 0.0);
  base.world.wind.sigma_gust_m_s = 0.45;
  base.world.wind.gust_tau_s = 2.0;
  base.navigation = sim::NavigationSource::kVio;
  base.mission.position_integrator = false;  // the paper's controller, as in E1-E3
  const sim::VehicleIdentification id = sim::identify_vehicle(base.world);
  check(id.status, "E4 identification");
  std::vector<Row> rows;
  // Single jet with and without compensation at the paper's fixed sweep
  // speed and valve schedule (the paper's conditions); the single jet with
  // liquid-aware sweeps (planning/liquid_budget.hpp: speeds follow the
  // identified blowdown model for a 40 um film, thinned to what the tank
  // feeds) and the valve keyed to the estimated position along the sweep,
  // the outside force read from the IMU fed forward to the position loop
  // (mission force_feedforward) and 0.6 m of overrun with 0.5 s at cruise
  // before the panel (planning/liquid_budget.hpp (L2)); then the best
  // configuration: the same with a 5-nozzle bar (3 cm pitch) at the sweep
  // spacing whose film CV stays <= 25 % by the footprint identified from the
  // card test when each pass is off its line by the across-track RMSE the
  // single jet flew with (planning::max_spacing_for_cv, cross_track_sigma_m),
  // its nozzles sized so that no sweep of the plan is held to the speed
  // limit (planning/liquid_budget.hpp (L3), coating_run::size_nozzles).
  // comp_on_range: comp_on with a downward rangefinder (not on the paper's
  // vehicle) that keeps the plan at its height over the panel while the VIO
  // frame drifts (mission surface tracking); the liquid-aware conditions fly
  // with it too.
  double film_rmse_y_m = 0.0;  // across-track RMSE the single jet flew with in comp_on_film
  coating_run::SizedNozzles bar_nozzles;  // comp_on_bar's nozzles, sized on its first run
  const char* const names[] = {"comp_on", "comp_off", "comp_on_range", "comp_on_film", "comp_on_bar"};
  for (int cond = 0; cond < 5; ++cond) {
    const bool comp = cond != 1, bar = cond == 4, liquid = cond >= 3, range = cond >= 2;
    double sx = 0, sy = 0, sz = 0, sh = 0, ex = 0, ey = 0, ez = 0, cov = 0, used = 0, cvs = 0, over = 0, film = 0;
    double held = 0;
    long n = 0;
    int landed = 0, collided = 0;
    for (int r = 0; r < o.runs; ++r) {
      sim::CoatingScenario sc = base;
      sc.seed = sc.world.seed = static_cast<std::uint64_t>(r + 1);
      sc.mission.ground_effect_compensation = comp;
      sc.mission.mass_compensation = comp;
      sc.world.rangefinder.fitted = range;
      if (liquid) {
        coating_run::liquid_aware_sweeps(sc, 40.0);
        sc.mission.valve_trigger = pvcoat::mission::ValveTrigger::kEstimatedPosition;
        sc.mission.force_feedforward = true;
      }
      sc.world.nozzle_bar = bar;
      coating_run::bar_spacing(sc, id, film_rmse_y_m);
      if (bar && r == 0) bar_nozzles = coating_run::size_nozzles(sc, id);
      if (bar) sc.world.tank.nozzle_cd_area_m2 *= bar_nozzles.area_scale;
      // The first run of each condition logged for the plots (--csv-dir).
      coating_run::Log log;
      const bool logged = r == 0 && !o.csv_dir.empty();
      const sim::CoatingReport rep =
          coating_run::fly<sim::VioNavigation>(sc, bar ? bar_nozzles.id : id, logged ? &log : nullptr);
      check(rep.status, "E4 mission");
      if (logged) coating_run::write_csv(o.csv_dir + "/E4_" + names[cond], log, rep, sc);
      const double k = double(rep.samples_over_panel) * 1e-4;
      sx += rep.rmse_x_cm * rep.rmse_x_cm * k;
      sy += rep.rmse_y_cm * rep.rmse_y_cm * k;
      sz += rep.rmse_z_cm * rep.rmse_z_cm * k;
      sh += rep.rmse_height_cm * rep.rmse_height_cm * k;
      ex += rep.rmse_est_x_cm * rep.rmse_est_x_cm * k;
      ey += rep.rmse_est_y_cm * rep.rmse_est_y_cm * k;
      ez += rep.rmse_est_z_cm * rep.rmse_est_z_cm * k;
      n += rep.samples_over_panel;
      cov += rep.coverage_pct / o.runs;
      used += rep.liquid_used_ml / o.runs;
      cvs += rep.cv / o.runs;
      over += rep.overspray_ml / o.runs;
      film += rep.planned_film_um / o.runs;
      held += double(rep.speed_limited) / o.runs;
      landed += rep.landed ? 1 : 0;
      collided += rep.collided ? 1 : 0;
    }
    const std::string name = names[cond];
    const auto rmse = [&](double se) { return n ? 100.0 * std::sqrt(se / double(n)) : 0.0; };
    if (cond == 3) film_rmse_y_m = 0.01 * rmse(sy);
    const double nan = std::nan("");
    const bool single_on = cond == 0;
    // The paper's figures stand beside the estimate's rows: its outdoor
    // flight had no ground truth (its Fig. 10 plots the z estimate).
    const bool paper = !range;
    rows.push_back({"E4", name, "rmse_est_x_cm", rmse(ex), !paper ? nan : (comp ? 29.0 : 31.1)});
    rows.push_back({"E4", name, "rmse_est_y_cm", rmse(ey), !paper ? nan : (comp ? 7.6 : 9.1)});
    rows.push_back({"E4", name, "rmse_est_z_cm", rmse(ez), !paper ? nan : (comp ? 3.0 : 8.9)});
    rows.push_back({"E4", name, "rmse_x_cm", rmse(sx), nan});
    rows.push_back({"E4", name, "rmse_y_cm", rmse(sy), nan});
    rows.push_back({"E4", name, "rmse_z_cm", rmse(sz), nan});
    rows.push_back({"E4", name, "rmse_height_cm", rmse(sh), nan});
    rows.push_back({"E4", name, "coverage_pct", cov, single_on ? 70.0 : nan});
    rows.push_back({"E4", name, "cv", cvs, nan});
    rows.push_back({"E4", name, "overspray_ml", over, nan});
    rows.push_back({"E4", name, "liquid_used_ml", used, nan});
    if (liquid) rows.push_back({"E4", name, "planned_film_um", film, nan});
    if (liquid) rows.push_back({"E4", name, "sweeps_at_speed_limit", held, nan});
    rows.push_back({"E4", name, "landed_runs", double(landed), nan});
    rows.push_back({"E4", name, "collided_runs", double(collided), nan});
  }
  return rows;
}

void print_table(const char* title, const std::vector<Row>& rows) {
  std::printf("\n%s\n", title);
  std::printf("  %-28s %-20s %10s %10s\n", "condition", "metric", "simulated", "paper");
  for (const Row& r : rows) {
    if (std::isnan(r.paper)) {
      std::printf("  %-28s %-20s %10.2f %10s\n", r.condition.c_str(), r.metric.c_str(), r.value, "-");
    } else {
      std::printf("  %-28s %-20s %10.2f %10.1f\n", r.condition.c_str(), r.metric.c_str(), r.value, r.paper);
    }
  }
}

/// The command line, one row per flag: a flag takes one value, which its row
/// stores in Options or rejects with the message to print (exit status 2).
/// A run count: cli::number's finite number, whole and in [1, 100000]
/// (nullptr), or why not.
const char* whole_number(const char* flag, const char* v, int& out) {
  const double n = cli::number(flag, v);
  if (!(n >= 1.0 && n <= 100000.0 && std::floor(n) == n)) return "run counts must be whole numbers in [1, 100000]";
  out = static_cast<int>(n);
  return nullptr;
}

struct Flag {
  const char* name;
  const char* (*apply)(Options& o, const char* value);
};

const Flag kFlags[] = {
    {"--experiment", [](Options& o, const char* v) -> const char* {
       o.experiment = v;
       return nullptr;
     }},
    {"--format", [](Options& o, const char* v) -> const char* {
       const std::string f = v;
       if (f != "csv" && f != "table") return "--format must be table or csv";
       o.csv = f == "csv";
       return nullptr;
     }},
    {"--csv-dir", [](Options& o, const char* v) -> const char* {
       o.csv_dir = v;
       return nullptr;
     }},
    {"--rho-heights", [](Options& o, const char* v) -> const char* {
       const std::string h = v;
       if (h != "working" && h != "low") return "--rho-heights must be working or low";
       o.low_heights = h == "low";
       return nullptr;
     }},
    {"--e5-runs", [](Options& o, const char* v) -> const char* {
       return whole_number("--e5-runs", v, o.e5_runs);
     }},
    {"--e5-duration", [](Options& o, const char* v) -> const char* {
       o.e5_duration_s = cli::number("--e5-duration", v);
       return o.e5_duration_s >= 1.0 && o.e5_duration_s <= 1e5 ? nullptr : "--e5-duration must be in [1, 1e5] s";
     }},
    {"--runs", [](Options& o, const char* v) -> const char* {
       return whole_number("--runs", v, o.runs);
     }},
};

/// 0, the exit status after printing why the command line is refused, or -1
/// after printing the usage for --help.
int parse_options(int argc, char** argv, Options& o) {
  for (int i = 1; i < argc; ++i) {
    const bool help = !std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h");
    const Flag* flag = nullptr;
    if (i + 1 < argc) {
      for (const Flag& f : kFlags) {
        if (!std::strcmp(argv[i], f.name)) flag = &f;
      }
    }
    if (!flag || help) {
      std::fprintf(help ? stdout : stderr,
                   "usage: %s [--experiment E1|E2|E3|E4|E5|all] [--format table|csv] [--csv-dir DIR] "
                   "[--runs N] [--rho-heights working|low] [--e5-runs N] [--e5-duration S] [--help]\n"
                   "  all = E1-E4; E5 (VIO, minutes of CPU) runs only with --experiment E5\n"
                   "  (examples/paper/README.md describes each option and experiment)\n",
                   argv[0]);
      return help ? -1 : 2;
    }
    const char* error = flag->apply(o, argv[++i]);
    if (error) {
      std::fprintf(stderr, "%s\n", error);
      return 2;
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  cli::program = "paper_experiments";
  Options o;
  const int refused = parse_options(argc, argv, o);
  if (refused) return refused < 0 ? 0 : refused;
  const bool all = o.experiment == "all";
  if (!all && o.experiment != "E1" && o.experiment != "E2" && o.experiment != "E3" &&
      o.experiment != "E4" && o.experiment != "E5") {
    std::fprintf(stderr, "unknown experiment %s (E1, E2, E3, E4, E5, all)\n", o.experiment.c_str());
    return 2;
  }

  if (!o.csv_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(o.csv_dir, ec);
    if (ec) {
      std::fprintf(stderr, "paper_experiments: cannot create %s: %s\n", o.csv_dir.c_str(),
                   ec.message().c_str());
      return 1;
    }
  }
  std::vector<Row> e1, e2, e3, e4, e5;
  // E5 (VIO, 20 x 12 simulated minutes, minutes of CPU) runs only when asked.
  if (o.experiment == "E5") {
    // msckf: keyframe window + SLAM landmarks; msckf_keyframes: the pure
    // MSCKF with the keyframe window; msckf_sliding: the pure MSCKF with the
    // sliding window of the latest frames, for comparison.
    using pvcoat::examples::E5Filter;
    const pvcoat::examples::E5Result r = pvcoat::examples::run_e5(o.e5_runs, o.e5_duration_s, E5Filter::kKeyframesLandmarks);
    const pvcoat::examples::E5Result rk = pvcoat::examples::run_e5(o.e5_runs, o.e5_duration_s, E5Filter::kKeyframes);
    const pvcoat::examples::E5Result rs = pvcoat::examples::run_e5(o.e5_runs, o.e5_duration_s, E5Filter::kSliding);
    const double none = std::nan("");
    e5 = {{"E5", "msckf", "rmse_pos_cm", r.rmse_pos_cm, 4.4},
          {"E5", "msckf", "rmse_att_deg", r.rmse_att_deg, 2.6},
          {"E5", "msckf", "nees_pos", r.nees_pos, none},
          {"E5", "msckf", "nees_ori", r.nees_ori, none},
          {"E5", "msckf_keyframes", "rmse_pos_cm", rk.rmse_pos_cm, 4.4},
          {"E5", "msckf_keyframes", "rmse_att_deg", rk.rmse_att_deg, 2.6},
          {"E5", "msckf_keyframes", "nees_pos", rk.nees_pos, none},
          {"E5", "msckf_keyframes", "nees_ori", rk.nees_ori, none},
          {"E5", "msckf_sliding", "rmse_pos_cm", rs.rmse_pos_cm, 4.4},
          {"E5", "msckf_sliding", "rmse_att_deg", rs.rmse_att_deg, 2.6},
          {"E5", "msckf_sliding", "nees_pos", rs.nees_pos, none},
          {"E5", "msckf_sliding", "nees_ori", rs.nees_ori, none}};
    if (o.csv) {
      std::printf("experiment,condition,metric,value,paper_value\n");
      for (const Row& row : e5) {
        std::printf("%s,%s,%s,%.2f,%s\n", row.experiment.c_str(), row.condition.c_str(),
                    row.metric.c_str(), row.value,
                    std::isnan(row.paper) ? "" : std::to_string(row.paper).substr(0, 3).c_str());
      }
    } else {
      std::printf("E5  square flight, %d runs x %.0f s, stereo MSCKF (11 clones, 250 tracks, 1 px, "
                  "EuRoC-class IMU) vs truth; failed runs %d / %d / %d; worst run %.2f / %.2f / %.2f cm "
                  "(msckf / msckf_keyframes / msckf_sliding)\n",
                  r.runs, o.e5_duration_s, r.failed_runs, rk.failed_runs, rs.failed_runs, r.worst_rmse_pos_cm,
                  rk.worst_rmse_pos_cm, rs.worst_rmse_pos_cm);
      std::printf("  %-28s %-20s %10s %10s\n", "condition", "metric", "simulated", "paper");
      for (const Row& row : e5) {
        if (std::isnan(row.paper)) {
          std::printf("  %-28s %-20s %10.2f %10s\n", row.condition.c_str(), row.metric.c_str(),
                      row.value, "-");
        } else {
          std::printf("  %-28s %-20s %10.2f %10.1f\n", row.condition.c_str(), row.metric.c_str(),
                      row.value, row.paper);
        }
      }
    }
    return 0;
  }
  const Identified id = identify(o.low_heights);
  if (all || o.experiment == "E1") e1 = run_e1(o, id);
  if (all || o.experiment == "E2") e2 = run_e2(o, id);
  if (all || o.experiment == "E3") e3 = run_e3(o, id);
  if (all || o.experiment == "E4") e4 = run_e4(o);

  if (o.csv) {
    std::printf("experiment,condition,metric,value,paper_value\n");
    for (const auto* rows : {&e1, &e2, &e3, &e4}) {
      for (const Row& r : *rows) {
        if (std::isnan(r.paper)) {
          std::printf("%s,%s,%s,%.2f,\n", r.experiment.c_str(), r.condition.c_str(), r.metric.c_str(), r.value);
        } else {
          std::printf("%s,%s,%s,%.2f,%.1f\n", r.experiment.c_str(), r.condition.c_str(),
                      r.metric.c_str(), r.value, r.paper);
        }
      }
    }
    return 0;
  }
  std::printf("paper_experiments: the paper's vehicle (1.56 kg) in the simulator, %d runs per "
              "condition, physics 1 kHz, control 500 Hz / position 100 Hz, mocap feedback, "
              "integrator off\n",
              o.runs);
  std::printf("identified: rho = %.2f +- %.2f (paper 5.71) from %d hovers at %.2f-%.2f m; bench: f = %.2f ml/s "
              "(paper eq. 7), blowdown Cd A = %.3g m^2, p0 = %.0f kPa (fit rms %.2f ml)\n",
              id.rho.rho, id.rho.sigma_rho, id.rho.samples, calibration_heights(o.low_heights).front(),
              calibration_heights(o.low_heights).back(), id.flow_m3_s * 1e6, id.blowdown.cd_area_m2,
              id.tank.initial_gauge_pressure_pa * 1e-3, id.blowdown_rms_ml);
  if (!e1.empty()) print_table("E1  line along x at 25 cm over a flat 1.1 x 2.3 m panel, z RMSE while over the panel (GE comp on/off)", e1);
  if (!e2.empty()) print_table("E2  60 s hover 25 cm above a 12.4 deg panel, RMSE y and z (GE comp on/off)", e2);
  if (!e3.empty()) {
    char title[256];
    std::snprintf(title, sizeof title,
                  "E3  hover while the whole tank (240 kPa) is released, mean |z err| over the last 5 s "
                  "(mass comp on/off; comp_on = %s)",
                  estimator_name(kDefaultEstimator));
    print_table(title, e3);
    std::printf("  while liquid flows (valve open at 5 s until the tank is empty; no paper figure):\n");
    std::printf("  %-28s %14s %14s %14s\n", "condition", "rmse_z_cm", "max_abs_z_cm", "empty_at_s");
    for (const DischargeStats& d : g_e3_discharge) {
      std::printf("  %-28s %14.2f %14.2f %14.1f\n", d.condition.c_str(), d.rmse_cm, d.max_cm,
                  d.empty_at_s);
    }
  }
  if (!e4.empty()) {
    print_table("E4  outdoor coverage flight: 1.1 x 2.3 m panel at 12.4 deg, 7 cm sweeps at 25 cm, VIO in the loop, "
                "1.5 m/s wind + 0.45 m/s gusts; RMSE over the panel vs the plan (both compensations on/off)",
                e4);
  }
  return 0;
}
