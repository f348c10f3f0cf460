// coat_panel — the whole coating mission in the simulator: take-off from the
// pad, search hover, panel detection from depth, coverage path over the
// estimated panel, spraying, return, landing; VIO (MSCKF on simulated IMU and
// stereo features rendered from the flown state) or motion capture in the
// loop; ground effect, tank, wind and gusts in the world
// (pvcoat/sim/coating_world.hpp, pvcoat/sim/coating_scenario.hpp).
//
// Usage: coat_panel [options]   (--help lists them)
//
// The flight side is identified against the world first (rho from calibration
// hovers, the tank from a bench test), as a user would; --monte-carlo adds
// model mismatch on top of that (the flight side's rho, the world's nozzle
// flow and motor time constant each scaled by a factor in [0.7, 1.3]).
#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "pvcoat/pvcoat.hpp"
#include "pvcoat/sim.hpp"
#include "pvcoat/sim/coating_scenario.hpp"
#include "cli.hpp"
#include "coating_run.hpp"

namespace {

using pvcoat::Status;
namespace mission = pvcoat::mission;
namespace sim = pvcoat::sim;
constexpr double kPiD = 3.14159265358979323846;

struct Options {
  double length_m = 2.3, width_m = 1.1;  // long side (up the slope), short side
  double tilt_deg = 12.4, yaw_deg = 0.0;
  Eigen::Vector3d origin_w = Eigen::Vector3d(3.0, 0.0, 0.7);  // panel centre
  double wind_m_s = 1.5, gust_m_s = 0.4;
  double calib_error_px = 0.1;
  unsigned long seed = 1;
  bool comp = true;
  bool vio = true;
  std::string nozzle = "single";
  bool size_nozzles = false;
  double film_um = 40.0;  // > 0: liquid-aware sweep speeds for this film
  bool valve_by_position = true;
  bool wind_ff = true;
  bool rangefinder = false;
  bool depth_tracking = true;
  double tracking_sigma_cm = 0.0;
  std::string csv_dir;
  bool csv = false;
  int monte_carlo = 0;
};

int usage(FILE* f, int status) {
  std::fprintf(f,
               "usage: coat_panel [options]\n"
               "  --panel-size L,W       panel long side (up the slope) and short side, m (2.3,1.1)\n"
               "  --panel-tilt-deg D     slope of the panel, rising along its long side (12.4)\n"
               "  --panel-yaw-deg D      heading of the panel's short side from world x (0)\n"
               "  --panel-origin x,y,z   panel centre in the world, m; the pad is at the origin (3,0,0.7)\n"
               "  --wind-mps V           mean wind along world x, m/s (1.5)\n"
               "  --gust-mps V           gust standard deviation per axis, m/s (0.4)\n"
               "  --seed N               world and sensor noise seed (1)\n"
               "  --calib-error-px S     std of the filter's camera intrinsics error (fx, fy, cx, cy), px (0.1)\n"
               "  --comp on|off          ground-effect and mass compensation (on)\n"
               "  --estimator vio|mocap  state estimate from the MSCKF or from motion capture (vio)\n"
               "  --nozzle single|bar    spray nozzle layout (single)\n"
               "  --size-nozzles on|off  fit nozzles of 0.9 times the flow at which the liquid-aware plan\n"
               "                         holds no sweep at the speed limit, and identify the vehicle again\n"
               "                         with them (bench test); needs --film-um > 0 (off)\n"
               "  --film-um F            target wet film (um = ml/m^2): sweep speeds follow the tank's predicted\n"
               "                         flow, thinned to what the tank holds; 0: the paper's fixed 0.3 m/s (40)\n"
               "  --valve position|plan  valve keyed to the estimated position along the sweep, or to the\n"
               "                         plan's time windows (position)\n"
               "  --rangefinder on|off   a downward rangefinder (not on the paper's vehicle) keeps the plan\n"
               "                         at its height over the panel, and in place along the sweeps from\n"
               "                         the panel's edges it crosses, while the VIO frame drifts (off)\n"
               "  --depth-tracking on|off\n"
               "                         depth frames while approaching the panel re-anchor the plan in the\n"
               "                         drifted VIO frame (the camera sees nothing nearer than 52 cm) (on)\n"
               "  --wind-ff on|off       feed the outside force read from the IMU (wind) forward to the\n"
               "                         position loop (on)\n"
               "  --tracking-sigma-cm S  across-track tracking error (std, cm) the bar's sweep spacing allows\n"
               "                         for: a previous flight's rmse y in the same wind; 0: exact passes (0)\n"
               "  --csv-dir DIR          write timeseries.csv, events.csv, deposit.csv there\n"
               "  --format table|csv     output format (table); csv rows are mission,condition,metric,value\n"
               "  --monte-carlo N        N missions with random wind, noise and model mismatch, on all cores\n"
               "  --help                 this text\n");
  return status;
}

using cli::fail;
using cli::number;
using cli::numbers;

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") std::exit(usage(stdout, 0));
    if (i + 1 >= argc) fail("option '" + a + "' needs a value (or is unknown); see --help");
    const char* v = argv[++i];
    if (a == "--panel-size") {
      const auto s = numbers<2>("--panel-size", v);
      if (!(s[0] >= 0.2 && s[0] <= 20.0) || !(s[1] >= 0.2 && s[1] <= 20.0)) {
        fail("--panel-size: sides must be in [0.2, 20] m");
      }
      o.length_m = s[0];
      o.width_m = s[1];
    } else if (a == "--panel-tilt-deg") {
      o.tilt_deg = number("--panel-tilt-deg", v);
      if (!(o.tilt_deg >= 0.0 && o.tilt_deg <= 60.0)) fail("--panel-tilt-deg must be in [0, 60]");
    } else if (a == "--panel-yaw-deg") {
      o.yaw_deg = number("--panel-yaw-deg", v);
      if (!(std::abs(o.yaw_deg) <= 360.0)) fail("--panel-yaw-deg must be in [-360, 360]");
    } else if (a == "--panel-origin") {
      const auto p = numbers<3>("--panel-origin", v);
      o.origin_w = Eigen::Vector3d(p[0], p[1], p[2]);
      if (!(o.origin_w.head<2>().norm() <= 100.0) || !(p[2] >= 0.1 && p[2] <= 5.0)) {
        fail("--panel-origin: centre within 100 m of the pad, 0.1 to 5 m above the ground");
      }
    } else if (a == "--wind-mps") {
      o.wind_m_s = number("--wind-mps", v);
      if (!(std::abs(o.wind_m_s) <= 15.0)) fail("--wind-mps must be in [-15, 15]");
    } else if (a == "--gust-mps") {
      o.gust_m_s = number("--gust-mps", v);
      if (!(o.gust_m_s >= 0.0 && o.gust_m_s <= 5.0)) fail("--gust-mps must be in [0, 5]");
    } else if (a == "--calib-error-px") {
      o.calib_error_px = number("--calib-error-px", v);
      if (!(o.calib_error_px >= 0.0 && o.calib_error_px <= 5.0)) fail("--calib-error-px must be in [0, 5]");
    } else if (a == "--seed") {
      char* end = nullptr;
      errno = 0;
      o.seed = std::strtoul(v, &end, 10);
      if (end == v || *end != '\0' || errno == ERANGE || v[0] == '-') fail(std::string("--seed needs a non-negative integer, got '") + v + "'");
    } else if (a == "--comp") {
      const std::string s = v;
      if (s != "on" && s != "off") fail("--comp must be on or off");
      o.comp = s == "on";
    } else if (a == "--estimator") {
      const std::string s = v;
      if (s != "vio" && s != "mocap") fail("--estimator must be vio or mocap");
      o.vio = s == "vio";
    } else if (a == "--size-nozzles") {
      const std::string s = v;
      if (s != "on" && s != "off") fail("--size-nozzles must be on or off");
      o.size_nozzles = s == "on";
    } else if (a == "--nozzle") {
      const std::string s = v;
      if (s != "single" && s != "bar") fail("--nozzle must be single or bar");
      o.nozzle = s;
    } else if (a == "--film-um") {
      o.film_um = number("--film-um", v);
      if (!(o.film_um == 0.0 || (o.film_um > 0.0 && o.film_um <= 1e4))) fail("--film-um must be 0 or in (0, 1e4]");
    } else if (a == "--valve") {
      const std::string s = v;
      if (s != "position" && s != "plan") fail("--valve must be position or plan");
      o.valve_by_position = s == "position";
    } else if (a == "--wind-ff") {
      const std::string s = v;
      if (s != "on" && s != "off") fail("--wind-ff must be on or off");
      o.wind_ff = s == "on";
    } else if (a == "--rangefinder") {
      const std::string s = v;
      if (s != "on" && s != "off") fail("--rangefinder must be on or off");
      o.rangefinder = s == "on";
    } else if (a == "--depth-tracking") {
      const std::string s = v;
      if (s != "on" && s != "off") fail("--depth-tracking must be on or off");
      o.depth_tracking = s == "on";
    } else if (a == "--tracking-sigma-cm") {
      o.tracking_sigma_cm = number("--tracking-sigma-cm", v);
      if (!(o.tracking_sigma_cm >= 0.0 && o.tracking_sigma_cm <= 50.0)) fail("--tracking-sigma-cm must be in [0, 50]");
    } else if (a == "--csv-dir") {
      o.csv_dir = v;
    } else if (a == "--format") {
      const std::string s = v;
      if (s != "table" && s != "csv") fail("--format must be table or csv");
      o.csv = s == "csv";
    } else if (a == "--monte-carlo") {
      const double n = number("--monte-carlo", v);
      if (!(n >= 1 && n <= 10000) || n != std::floor(n)) fail("--monte-carlo needs an integer in [1, 10000]");
      o.monte_carlo = int(n);
    } else {
      fail("unknown option '" + a + "'; see --help");
    }
  }
  return o;
}

/// The panel: short side W horizontal along the yawed x axis, long side L
/// rising along the yawed y axis by the tilt, centred at the origin.
pvcoat::geometry::Panel<double> make_panel(const Options& o) {
  const double t = o.tilt_deg * kPiD / 180.0;
  pvcoat::geometry::Panel<double> p;
  if (p.from_centre(o.origin_w, o.width_m, o.length_m, t, o.yaw_deg * kPiD / 180.0) != Status::kOk) {
    fail("the panel is degenerate");
  }
  if (o.origin_w.z() - 0.5 * o.length_m * std::sin(t) < 0.05) {
    fail("the panel's lower edge is below the ground: raise --panel-origin z");
  }
  return p;
}

sim::CoatingScenario make_scenario(const Options& o) {
  sim::CoatingScenario sc;
  sc.world.panel = make_panel(o);
  sc.world.wind.mean_w = Eigen::Vector3d(o.wind_m_s, 0.0, 0.0);
  sc.world.wind.sigma_gust_m_s = o.gust_m_s;
  sc.world.wind.gust_tau_s = 2.0;
  sc.world.seed = o.seed;
  sc.seed = o.seed;
  sc.navigation = o.vio ? sim::NavigationSource::kVio : sim::NavigationSource::kMocap;
  sc.mission.ground_effect_compensation = o.comp;
  sc.mission.mass_compensation = o.comp;
  // The site plan: the panel's nominal size and roughly where it stands
  // (30 cm off). Search hover high enough for the downward depth camera
  // (87 x 70 deg) to see the whole panel with a margin.
  pvcoat::sim::Random plan_rng(o.seed * 977 + 1);
  const double diag = std::hypot(o.length_m, o.width_m);
  const double h = std::max(2.0, (0.5 * diag + 0.4) / std::tan(0.5 * 70.0 * kPiD / 180.0));
  const Eigen::Vector3d rough = o.origin_w + Eigen::Vector3d(0.3 * plan_rng.normal(), 0.3 * plan_rng.normal(), 0.0);
  sc.mission.search_point_w = rough + Eigen::Vector3d(0.0, 0.0, h);
  sc.mission.stages.takeoff_height_m = 1.5;
  sc.mission.perception.corners.expected_length_m = std::max(o.length_m, o.width_m);
  sc.mission.perception.corners.expected_width_m = std::min(o.length_m, o.width_m);
  sc.mission.coverage.yaw_rad = 0.0;
  sc.calibration_error_px = o.calib_error_px;
  sc.world.nozzle_bar = o.nozzle == "bar";
  sc.mission.valve_trigger =
      o.valve_by_position ? mission::ValveTrigger::kEstimatedPosition : mission::ValveTrigger::kPlanTime;
  sc.mission.force_feedforward = o.wind_ff;
  sc.world.rangefinder.fitted = o.rangefinder;
  sc.surface_from_depth = o.depth_tracking;
  if (o.film_um > 0.0) coating_run::liquid_aware_sweeps(sc, o.film_um);
  return sc;
}

void print_table(const sim::CoatingReport& r, const Options& o) {
  std::printf("stage timeline:\n");
  for (int i = 0; i < r.n_events; ++i) {
    const auto& e = r.events[static_cast<std::size_t>(i)];
    std::printf("  t = %7.2f s  %-8s -> %-8s (%s)\n", e.t_s, mission::to_string(e.from), mission::to_string(e.to),
                mission::to_string(e.reason));
  }
  std::printf("\nmission (%s, compensation %s, %s nozzle, sweeps %.1f cm apart): %s in %.1f s\n",
              o.vio ? "VIO" : "mocap", o.comp ? "on" : "off", o.nozzle.c_str(), r.sweep_spacing_cm,
              r.landed ? "landed" : "did NOT land", r.mission_time_s);
  std::printf("  over the panel, true position vs the plan: rmse x %.2f cm, y %.2f cm, z %.2f cm (%ld samples)\n",
              r.rmse_x_cm, r.rmse_y_cm, r.rmse_z_cm, r.samples_over_panel);
  std::printf("  over the panel, estimate vs the plan (what the vehicle measures): rmse x %.2f cm, y %.2f cm, "
              "z %.2f cm\n",
              r.rmse_est_x_cm, r.rmse_est_y_cm, r.rmse_est_z_cm);
  std::printf("  height over the true panel vs the plan's: rmse %.2f cm (depth tracking %s, rangefinder %s)\n",
              r.rmse_height_cm, o.depth_tracking ? "on" : "off", o.rangefinder ? "on" : "off");
  std::printf("  minimum clearance to the panel: nozzle %.1f cm, rotors %.1f cm\n", r.min_clearance_nozzle_cm,
              r.min_clearance_rotor_cm);
  std::printf("  spray: coverage %.1f %% (film >= 5 um), film CV %.2f, mean film %.1f um, overspray %.1f ml\n",
              r.coverage_pct, r.cv, r.mean_film_um, r.overspray_ml);
  std::printf("  liquid: used %.1f ml, left %.1f ml, valve open %.1f s\n", r.liquid_used_ml, r.liquid_left_ml,
              r.valve_open_s);
  if (o.film_um > 0.0 && !(r.max_film_um > 0.0)) {
    std::printf("  liquid plan (%s): no film fits every sweep (at the speed limit they need more than the "
                "tank holds); %d of %d sweeps fed at the limit, %d tank load(s) for the asked %.1f um\n",
                pvcoat::to_string(r.liquid_status), r.sweeps_fed, r.sweeps, r.liquid_loads, o.film_um);
  } else if (o.film_um > 0.0) {
    std::printf("  liquid plan (%s): film %.1f um planned for %.1f um asked (one tank feeds at most %.1f um), "
                "%d of %d sweeps fed, %d at the speed limit (thicker film), %d tank load(s) for the asked film\n",
                pvcoat::to_string(r.liquid_status), r.planned_film_um, o.film_um, r.max_film_um, r.sweeps_fed,
                r.sweeps, r.speed_limited, r.liquid_loads);
    if (r.speed_limited > 0 && r.max_flow_ratio > 0.0) {
      std::printf("  nozzles: with at most %.2f times their flow no sweep would fly at the speed limit "
                  "(--size-nozzles on)\n",
                  r.max_flow_ratio);
    }
  }
  std::printf("  navigation error while airborne: %.2f cm, %.2f deg\n", r.vio_rmse_pos_cm, r.vio_rmse_att_deg);
  std::printf("  wind force while coating: estimate vs world rmse %.3f N, world's force rms %.3f N (feed-forward %s)\n",
              r.wind_force_rmse_n, r.wind_force_rms_n, o.wind_ff ? "on" : "off");
  if (r.corner_error_max_cm >= 0) {
    std::printf("  panel corners: estimated vs true, mean %.1f cm, worst %.1f cm\n", r.corner_error_mean_cm,
                r.corner_error_max_cm);
  } else {
    std::printf("  panel corners: no estimate\n");
  }
  if (r.collided) std::printf("  COLLISION: the vehicle went through the panel plane (the world does not stop it)\n");
  if (r.non_finite) std::printf("  NON-FINITE values: %ld\n", r.non_finite);
}

void print_csv_rows(const sim::CoatingReport& r, const char* mission_name, const char* condition) {
  const auto row = [&](const char* metric, double v) {
    std::printf("%s,%s,%s,%.6g\n", mission_name, condition, metric, v);
  };
  row("coverage_pct", r.coverage_pct);
  row("cv", r.cv);
  row("overspray_ml", r.overspray_ml);
  row("liquid_used_ml", r.liquid_used_ml);
  row("rmse_x_cm", r.rmse_x_cm);
  row("rmse_y_cm", r.rmse_y_cm);
  row("rmse_z_cm", r.rmse_z_cm);
  row("rmse_height_cm", r.rmse_height_cm);
  row("rmse_est_x_cm", r.rmse_est_x_cm);
  row("rmse_est_y_cm", r.rmse_est_y_cm);
  row("rmse_est_z_cm", r.rmse_est_z_cm);
  row("min_clearance_cm", std::min(r.min_clearance_nozzle_cm, r.min_clearance_rotor_cm));
  row("mission_time_s", r.mission_time_s);
  row("landed", r.landed ? 1.0 : 0.0);
  row("collided", r.collided ? 1.0 : 0.0);
  row("vio_rmse_pos_cm", r.vio_rmse_pos_cm);
  row("corner_error_max_cm", r.corner_error_max_cm);
  row("wind_force_rmse_n", r.wind_force_rmse_n);
  if (r.liquid_status == Status::kOk || r.liquid_status == Status::kCapacityFull) {
    row("planned_film_um", r.planned_film_um);
    row("max_film_um", r.max_film_um);
    row("sweeps_fed", r.sweeps_fed);
    row("liquid_loads", r.liquid_loads);
  }
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * double(v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(pos);
  const double f = pos - double(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

int monte_carlo(const Options& o, const sim::VehicleIdentification& id_nominal, double nozzle_area_scale) {
  const int n = o.monte_carlo;
  std::vector<sim::CoatingReport> reports(static_cast<std::size_t>(n));
  std::atomic<int> next{0}, done{0};
  std::mutex print_mutex;
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  const auto worker = [&] {
    for (int i = next++; i < n; i = next++) {
      Options oi = o;
      oi.seed = o.seed * 1000 + static_cast<unsigned long>(i);
      pvcoat::sim::Random rng(oi.seed * 7 + 3);
      oi.wind_m_s = o.wind_m_s * rng.uniform(0.0, 2.0);
      oi.gust_m_s = o.gust_m_s * rng.uniform(0.5, 1.5);
      sim::CoatingScenario sc = make_scenario(oi);
      coating_run::bar_spacing(sc, id_nominal, 0.01 * o.tracking_sigma_cm);
      sc.world.wind.mean_w = Eigen::AngleAxisd(rng.uniform(0.0, 2 * kPiD), Eigen::Vector3d::UnitZ()) *
                             Eigen::Vector3d(oi.wind_m_s, 0, 0);
      sim::VehicleIdentification id = id_nominal;
      id.rho.rho *= rng.uniform(0.7, 1.3);
      sc.world.tank.nozzle_cd_area_m2 *= nozzle_area_scale * rng.uniform(0.7, 1.3);
      sc.world.vehicle.motor_time_constant_s *= rng.uniform(0.7, 1.3);
      reports[static_cast<std::size_t>(i)] = coating_run::fly_any(sc, id, nullptr);
      const int d = ++done;
      std::lock_guard<std::mutex> lock(print_mutex);
      std::fprintf(stderr, "\rcoat_panel: %d / %d missions", d, n);
    }
  };
  std::vector<std::thread> pool;
  for (unsigned c = 0; c < cores; ++c) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  std::fprintf(stderr, "\n");
  int completed = 0, aborted = 0, not_landed = 0;
  int early[32] = {0};
  for (const auto& r : reports) {
    bool abort = false;
    for (int i = 0; i < r.n_events; ++i) abort = abort || r.events[static_cast<std::size_t>(i)].to == mission::Stage::kAbort;
    if (!r.landed) ++not_landed;
    if (abort) {
      ++aborted;
    } else if (r.return_reason == mission::Reason::kPathFinished) {
      ++completed;
    } else {
      ++early[int(r.return_reason)];
    }
  }
  struct Metric {
    const char* name;
    double (*get)(const sim::CoatingReport&);
  };
  const Metric metrics[] = {
      {"coverage_pct", [](const sim::CoatingReport& r) { return r.coverage_pct; }},
      {"liquid_used_ml", [](const sim::CoatingReport& r) { return r.liquid_used_ml; }},
      {"rmse_x_cm", [](const sim::CoatingReport& r) { return r.rmse_x_cm; }},
      {"rmse_y_cm", [](const sim::CoatingReport& r) { return r.rmse_y_cm; }},
      {"rmse_z_cm", [](const sim::CoatingReport& r) { return r.rmse_z_cm; }},
      {"rmse_height_cm", [](const sim::CoatingReport& r) { return r.rmse_height_cm; }},
      {"rmse_est_z_cm", [](const sim::CoatingReport& r) { return r.rmse_est_z_cm; }},
      {"min_clearance_cm", [](const sim::CoatingReport& r) { return std::min(r.min_clearance_nozzle_cm, r.min_clearance_rotor_cm); }},
      {"mission_time_s", [](const sim::CoatingReport& r) { return r.mission_time_s; }},
      {"vio_rmse_pos_cm", [](const sim::CoatingReport& r) { return r.vio_rmse_pos_cm; }},
      {"corner_error_max_cm", [](const sim::CoatingReport& r) { return r.corner_error_max_cm; }},
  };
  // "Worst" is the largest value except for coverage and clearance (smallest).
  if (o.csv) {
    std::printf("mission,condition,metric,value\n");
  } else {
    std::printf("%d missions (%s, compensation %s): %d completed the path, %d returned early, %d aborted, %d did not land\n",
                n, o.vio ? "VIO" : "mocap", o.comp ? "on" : "off", completed, n - completed - aborted, aborted, not_landed);
    for (int k = 0; k < 32; ++k) {
      if (early[k]) std::printf("  returned early (%s): %d\n", mission::to_string(mission::Reason(k)), early[k]);
    }
    std::printf("%-22s %10s %10s %10s\n", "metric", "median", "p95", "worst");
  }
  for (const auto& m : metrics) {
    std::vector<double> v;
    for (const auto& r : reports) v.push_back(m.get(r));
    const bool low_is_bad = !std::strcmp(m.name, "coverage_pct") || !std::strcmp(m.name, "min_clearance_cm");
    const double med = quantile(v, 0.5), p95 = quantile(v, low_is_bad ? 0.05 : 0.95);
    const double worst = low_is_bad ? *std::min_element(v.begin(), v.end()) : *std::max_element(v.begin(), v.end());
    if (o.csv) {
      std::printf("monte_carlo,median,%s,%.6g\nmonte_carlo,p95,%s,%.6g\nmonte_carlo,worst,%s,%.6g\n", m.name, med,
                  m.name, p95, m.name, worst);
    } else {
      std::printf("%-22s %10.2f %10.2f %10.2f\n", m.name, med, p95, worst);
    }
  }
  if (o.csv) {
    std::printf("monte_carlo,count,completed,%d\nmonte_carlo,count,aborted,%d\nmonte_carlo,count,returned_early,%d\n",
                completed, aborted, n - completed - aborted);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  cli::program = "coat_panel";
  const Options o = parse(argc, argv);
  sim::CoatingScenario sc = make_scenario(o);
  sim::VehicleIdentification id = sim::identify_vehicle(sc.world);
  if (id.status != Status::kOk) fail(std::string("identification failed: ") + pvcoat::to_string(id.status));
  coating_run::bar_spacing(sc, id, 0.01 * o.tracking_sigma_cm);
  double area_scale = 1.0;
  if (o.size_nozzles) {
    if (!(o.film_um > 0.0)) fail("--size-nozzles needs a liquid-aware plan (--film-um > 0)");
    const coating_run::SizedNozzles sized = coating_run::size_nozzles(sc, id);
    area_scale = sized.area_scale;
    sc.world.tank.nozzle_cd_area_m2 *= area_scale;
    id = sized.id;
  }
  if (o.monte_carlo > 0) return monte_carlo(o, id, area_scale);
  coating_run::Log log;
  const sim::CoatingReport r = coating_run::fly_any(sc, id, o.csv_dir.empty() ? nullptr : &log);
  if (r.status != Status::kOk) fail(std::string("mission setup failed: ") + pvcoat::to_string(r.status));
  if (!o.csv_dir.empty()) coating_run::write_csv(o.csv_dir, log, r, sc);
  if (o.csv) {
    std::printf("mission,condition,metric,value\n");
    print_csv_rows(r, "coat_panel", o.vio ? (o.comp ? "vio_comp_on" : "vio_comp_off") : (o.comp ? "mocap_comp_on" : "mocap_comp_off"));
  } else {
    print_table(r, o);
  }
  return r.landed ? 0 : 1;
}
