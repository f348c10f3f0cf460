// plan_coverage — the coating plan for a panel (or a row of panels, --corners
// repeated) given by its corners, for a
// flight stack that flies it itself: the sampled trajectory with its valve
// command as CSV, the valve windows, the liquid budget of the tank and the
// fleet arithmetic, from the library's planner alone (no simulator).
//
// The plan: planning::CoveragePath (sweeps along the panel's short side,
// stepped up its long side, at the standoff from the plane; along the row's
// axis for a row, the valve closed over the gaps), sweep spacing
// 7 cm for the paper's single jet or, for a bar, the widest whose film CV is
// <= 25 % by the footprint (planning::max_spacing_for_cv), and sweep speeds
// that follow the tank's blowdown for the target film
// (planning/liquid_budget.hpp) unless --film-um 0 asks for one speed. The
// tank and nozzle are the paper's (250 ml container at 240 kPa, the default
// payload::BlowdownParams); replace them with your bench test's fit
// (payload::fit_blowdown) in your own program.
//
// Output on stdout: '#' lines (summary, valve windows, liquid, fleet), then
// the CSV header t,x,y,z,vx,vy,vz,ax,ay,az,yaw,valve and one row per sample
// (world frame, z up, SI units; valve 1 = commanded open).
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "pvcoat/geometry/panel.hpp"
#include "pvcoat/geometry/panel_array.hpp"
#include "pvcoat/payload/blowdown_model.hpp"
#include "pvcoat/payload/nozzle_layout.hpp"
#include "pvcoat/payload/spray_footprint.hpp"
#include "pvcoat/planning/coverage_path.hpp"
#include "pvcoat/planning/fleet.hpp"
#include "pvcoat/planning/liquid_budget.hpp"
#include "pvcoat/planning/sweep_spacing.hpp"
#include "cli.hpp"

namespace {

using pvcoat::Status;
using V3 = pvcoat::Vector3<double>;
constexpr int kMaxLegs = 256;
constexpr int kMaxPanels = 8;
using Row = pvcoat::geometry::PanelArray<double, kMaxPanels>;

struct Options {
  std::vector<std::array<V3, 4>> panels;
  bool have_start = false;
  V3 start = V3::Zero();
  double standoff_m = 0.25;
  bool bar = false;
  int bar_nozzles = 5;
  double bar_pitch_m = 0.03;
  double sigma0_m = 0.0, growth = 0.05;
  double tracking_sigma_cm = 0.0;
  double overrun_m = 0.15, settle_s = 0.0;
  double film_um = 40.0;
  bool fit_tank = true;
  double sweep_speed_m_s = 0.3;
  double tank_ml = 150.0;
  double rate_hz = 50.0;
};

int usage(FILE* f, int status) {
  std::fprintf(f,
               "usage: plan_coverage --corners x,y,z;x,y,z;x,y,z;x,y,z [options]\n"
               "  --corners C            the panel's 4 corners, world frame z up, m, any order (required);\n"
               "                         repeat it for a row of up to 8 coplanar panels (one route, valve shut over gaps)\n"
               "  --start x,y,z          where the approach starts, m (1.5 m above the panel centre)\n"
               "  --standoff-m H         nozzle distance from the panel plane, m (0.25)\n"
               "  --nozzle single|bar    the paper's jet with 7 cm sweeps, or a bar (single)\n"
               "  --bar N,PITCH          bar nozzles and their spacing across the track, m (5,0.03)\n"
               "  --footprint S0,G       identified footprint sigma = S0 + G h (m, -) for the bar's spacing (0,0.05)\n"
               "  --tracking-sigma-cm S  across-track tracking error (std, cm) the bar's spacing allows for (0)\n"
               "  --overrun-m D          sweep extension past each panel edge, m (0.15)\n"
               "  --settle-s T           time at cruise before the panel edge, s (0)\n"
               "  --film-um F            target wet film, um = ml/m^2; 0: every sweep at --sweep-speed (40)\n"
               "  --policy fit|target    fit: thin the film to what the tank feeds; target: refuse (fit)\n"
               "  --sweep-speed V        sweep speed with --film-um 0, m/s (0.3)\n"
               "  --tank-ml V            liquid in the paper's 250 ml tank at 240 kPa, ml (150)\n"
               "  --rate-hz R            CSV sample rate, Hz (50)\n"
               "  --help                 this text\n"
               "Prints '#' summary lines, then CSV t,x,y,z,vx,vy,vz,ax,ay,az,yaw,valve.\n");
  return status;
}

using cli::fail;
using cli::number;
using cli::numbers;

V3 point(const std::string& flag, const std::string& s) {
  const auto v = numbers<3>(flag, s);
  return V3(v[0], v[1], v[2]);
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") std::exit(usage(stdout, 0));
    if (i + 1 >= argc) fail("option '" + a + "' needs a value (or is unknown); see --help");
    const std::string v = argv[++i];
    if (a == "--corners") {
      if (o.panels.size() >= static_cast<std::size_t>(kMaxPanels)) fail("at most 8 panels (--corners given too often)");
      std::array<V3, 4> corners{};
      std::size_t pos = 0;
      for (std::size_t k = 0; k < 4; ++k) {
        const std::size_t at = v.find(';', pos);
        if ((k == 3) != (at == std::string::npos)) fail("--corners needs 4 points x,y,z separated by ';'");
        corners[k] = point("--corners", v.substr(pos, k == 3 ? std::string::npos : at - pos));
        pos = at + 1;
      }
      o.panels.push_back(corners);
    } else if (a == "--start") {
      o.start = point("--start", v);
      o.have_start = true;
    } else if (a == "--standoff-m") {
      o.standoff_m = number(a, v);
      if (!(o.standoff_m >= 0.05 && o.standoff_m <= 5.0)) fail("--standoff-m must be in [0.05, 5]");
    } else if (a == "--nozzle") {
      if (v != "single" && v != "bar") fail("--nozzle must be single or bar");
      o.bar = v == "bar";
    } else if (a == "--bar") {
      const auto b = numbers<2>(a, v);
      if (!(b[0] >= 2 && b[0] <= 32) || b[0] != std::floor(b[0])) fail("--bar needs 2..32 nozzles");
      if (!(b[1] > 0.0 && b[1] <= 0.5)) fail("--bar pitch must be in (0, 0.5] m");
      o.bar_nozzles = int(b[0]);
      o.bar_pitch_m = b[1];
    } else if (a == "--footprint") {
      const auto f = numbers<2>(a, v);
      o.sigma0_m = f[0];
      o.growth = f[1];
    } else if (a == "--tracking-sigma-cm") {
      o.tracking_sigma_cm = number(a, v);
      if (!(o.tracking_sigma_cm >= 0.0 && o.tracking_sigma_cm <= 50.0)) fail("--tracking-sigma-cm must be in [0, 50]");
    } else if (a == "--overrun-m") {
      o.overrun_m = number(a, v);
      if (!(o.overrun_m >= 0.0 && o.overrun_m <= 10.0)) fail("--overrun-m must be in [0, 10]");
    } else if (a == "--settle-s") {
      o.settle_s = number(a, v);
      if (!(o.settle_s >= 0.0 && o.settle_s <= 10.0)) fail("--settle-s must be in [0, 10]");
    } else if (a == "--film-um") {
      o.film_um = number(a, v);
      if (!(o.film_um >= 0.0 && o.film_um <= 1e4)) fail("--film-um must be in [0, 1e4]");
    } else if (a == "--policy") {
      if (v != "fit" && v != "target") fail("--policy must be fit or target");
      o.fit_tank = v == "fit";
    } else if (a == "--sweep-speed") {
      o.sweep_speed_m_s = number(a, v);
      if (!(o.sweep_speed_m_s >= 0.01 && o.sweep_speed_m_s <= 5.0)) fail("--sweep-speed must be in [0.01, 5] m/s");
    } else if (a == "--tank-ml") {
      o.tank_ml = number(a, v);
      if (!(o.tank_ml > 0.0 && o.tank_ml < 250.0)) fail("--tank-ml must be in (0, 250) ml (the 250 ml container)");
    } else if (a == "--rate-hz") {
      o.rate_hz = number(a, v);
      if (!(o.rate_hz >= 1.0 && o.rate_hz <= 1000.0)) fail("--rate-hz must be in [1, 1000]");
    } else {
      fail("unknown option '" + a + "'; see --help");
    }
  }
  if (o.panels.empty()) fail("--corners is required; see --help");
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  cli::program = "plan_coverage";
  const Options o = parse(argc, argv);
  Row panel;  // one panel is a row of one, planned in that panel's own frame
  Status s = Status::kOk;
  for (std::size_t j = 0; j < o.panels.size(); ++j) {
    if ((s = panel.add_from_corners(o.panels[j])) != Status::kOk) {
      fail("the corners of panel " + std::to_string(j + 1) + " are not one panel: " + pvcoat::to_string(s));
    }
  }
  V3 centre = V3::Zero();
  for (int j = 0; j < panel.panel_count(); ++j) {
    for (const V3& c : panel.panel(j).corners_w()) centre += c / (4.0 * panel.panel_count());
  }
  const V3 start = o.have_start ? o.start : V3(centre + 1.5 * V3::UnitZ());

  pvcoat::planning::CoverageOptions<double> cov;
  cov.standoff_m = o.standoff_m;
  cov.sweep_speed_m_s = o.sweep_speed_m_s;
  cov.overrun_m = o.overrun_m;
  if (o.bar) {
    pvcoat::payload::NozzleBar<double> layout;
    if (layout.configure(o.bar_nozzles, o.bar_pitch_m) != Status::kOk) fail("bad bar layout");
    pvcoat::payload::SprayFootprint<double> fp;
    fp.sigma0_m = o.sigma0_m;
    fp.growth = o.growth;
    if ((s = fp.validate()) != Status::kOk) fail(std::string("bad --footprint: ") + pvcoat::to_string(s));
    pvcoat::planning::SweepSpacingOptions<double> so;
    so.cross_track_sigma_m = 0.01 * o.tracking_sigma_cm;
    const auto d = pvcoat::planning::max_spacing_for_cv(fp, layout, o.standoff_m, 0.25, so);
    if (!d.ok()) fail(std::string("no sweep spacing for the bar: ") + pvcoat::to_string(d.status));
    cov.swath_m = d.value;
  }
  auto path = std::make_unique<pvcoat::planning::CoveragePath<double, kMaxLegs, kMaxPanels>>();
  if ((s = path->plan(panel, start, cov)) != Status::kOk) {
    fail(std::string("no coverage plan: ") + pvcoat::to_string(s) +
         (panel.panel_count() > 1 && s == Status::kDegenerate ? " (are the panels one plane, within 3 cm?)" : "") +
         (panel.panel_count() > 1 && s == Status::kOutOfRange ? " (is a gap too narrow for the valve leads?)" : ""));
  }

  // Liquid: the paper's tank with --tank-ml in it.
  pvcoat::payload::TankSpec<double> tank;
  tank.initial_liquid_m3 = o.tank_ml * 1e-6;
  pvcoat::payload::BlowdownModel<double> model;
  if ((s = model.configure(tank, pvcoat::payload::BlowdownParams<double>{})) != Status::kOk) {
    fail(std::string("bad tank: ") + pvcoat::to_string(s));
  }
  auto budget = std::make_unique<pvcoat::planning::LiquidPlan<double, kMaxLegs>>();
  Status liquid = Status::kNotInitialized;
  if (o.film_um > 0.0) {
    pvcoat::planning::ApplicationOptions<double> ao;
    ao.film_um = o.film_um;
    ao.settle_s = o.settle_s;
    ao.policy = o.fit_tank ? pvcoat::planning::LiquidPolicy::kFitTank : pvcoat::planning::LiquidPolicy::kTargetFilm;
    liquid = pvcoat::planning::plan_liquid(*path, cov, model, tank.initial_liquid_m3, 1.0, ao, *budget);
    if (liquid != Status::kOk && liquid != Status::kCapacityFull) {
      fail(std::string("no liquid budget: ") + pvcoat::to_string(liquid));
    }
    const bool partial = liquid == Status::kCapacityFull;
    if (partial && budget->sweeps_fed == 0) {
      std::fprintf(stderr, "plan_coverage: the tank feeds no sweep (%.1f ml of releasable liquid)\n",
                   1e6 * budget->budget_m3);
      return 1;
    }
    if (partial && !o.fit_tank) {
      std::fprintf(stderr,
                   "plan_coverage: the tank does not feed %.1f um over the panel: at most %.1f um with one load "
                   "(0: none at the speed limit), or %d of %d sweeps, or %d tank loads (resume at sweep %d)\n",
                   o.film_um, budget->max_film_um, budget->sweeps_fed, budget->sweeps, budget->loads,
                   budget->sweeps_fed);
      return 1;
    }
    pvcoat::planning::CoverageOptions<double> flown = cov;
    if (partial) flown.sweep_limit = budget->sweeps_fed;
    if ((s = path->plan(panel, start, flown, budget->speed_m_s.data(), budget->sweeps)) != Status::kOk) {
      fail(std::string("no coverage plan at the budget's speeds: ") + pvcoat::to_string(s));
    }
  }

  double valve_s = 0.0;
  for (int k = 0; k < path->valve_window_count(); ++k) valve_s += path->valve_window(k).flow_s;
  std::printf("# plan: %d sweeps %.1f cm apart (%d flown), %.1f s, valve open %.1f s, %s, %d panel(s)\n",
              path->sweep_count(), 100.0 * path->sweep_spacing_m(), path->flown_sweep_count(), path->duration_s(),
              valve_s, o.bar ? "bar" : "single jet", panel.panel_count());
  for (int k = 0; k < path->valve_window_count(); ++k) {
    const auto& w = path->valve_window(k);
    std::printf("# valve sweep %d: open %.3f s, close %.3f s\n", w.sweep, w.open_cmd_s, w.close_cmd_s);
  }
  double liquid_ml = 0.0;
  if (o.film_um > 0.0) {
    liquid_ml = 1e6 * budget->release_m3;
    std::printf("# liquid (%s): film %.1f um (asked %.1f um), %d of %d sweeps fed by this tank, %d of them at the "
                "speed limit %.2f m/s (thicker film there), release %.1f ml of a %.1f ml budget\n",
                pvcoat::to_string(liquid), budget->planned_film_um, o.film_um, budget->sweeps_fed, budget->sweeps,
                budget->speed_limited, budget->max_speed_m_s, liquid_ml, 1e6 * budget->budget_m3);
    if (budget->max_flow_ratio > 0.0) {
      std::printf("# liquid: nozzles of %.3f to %.3f times this flow would hold no sweep at a speed limit\n",
                  budget->min_flow_ratio, budget->max_flow_ratio);
    }
    if (budget->max_film_um > 0.0) {
      std::printf("# liquid: one tank feeds at most %.1f um over every sweep; the asked film needs %d tank load(s)\n",
                  budget->max_film_um, budget->loads);
    } else {
      std::printf("# liquid: one tank feeds no film over every sweep (at the speed limit they release more than "
                  "it holds); the asked film needs %d tank load(s)\n",
                  budget->loads);
    }
  } else {
    // One speed: the model's release over the valve's open time.
    const auto x = model.advance(model.initial_state(), valve_s);
    liquid_ml = 1e6 * (tank.initial_liquid_m3 - model.liquid_m3(x));
    std::printf("# liquid: %.1f ml released of %.1f ml%s\n", liquid_ml, o.tank_ml,
                model.exhausted(x) ? " (the tank runs out before the plan ends)" : "");
  }
  pvcoat::planning::FleetOptions<double> fo;
  pvcoat::planning::FleetEstimate<double> fleet;
  if (path->flown_sweep_count() < path->sweep_count()) {
    std::printf("# fleet: none (this plan is one tank load of a panel that needs more)\n");
  } else if (pvcoat::planning::fleet_estimate(path->duration_s(), liquid_ml * 1e-6, tank.initial_liquid_m3, fo, fleet) ==
      Status::kOk) {
    std::printf("# fleet: %.0f s per panel (transit %.0f s, refill %.0f s per load, battery swap %.0f s per %.0f s), "
                "%.0f panels a day at %.0f %% up-time over %.0f h of daylight, %.3g panels per vehicle every %.0f "
                "years\n",
                fleet.time_per_panel_s, fo.transit_s, fo.refill_s, fo.battery_swap_s, fo.battery_flight_s,
                fleet.panels_per_day, 100.0 * fo.uptime_fraction, fo.daylight_h_per_day, fleet.panels_per_vehicle,
                fo.recoat_interval_years);
  }
  std::printf("t,x,y,z,vx,vy,vz,ax,ay,az,yaw,valve\n");
  const double dt = 1.0 / o.rate_hz;
  const long n = long(std::ceil(path->duration_s() * o.rate_hz)) + 1;
  for (long i = 0; i < n; ++i) {
    const double t = std::fmin(double(i) * dt, path->duration_s());
    pvcoat::planning::CoverageSample<double> smp;
    if (path->sample(t, smp) != Status::kOk) fail("sampling failed");
    std::printf("%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%d\n", t, smp.p_w.x(), smp.p_w.y(),
                smp.p_w.z(), smp.v_w.x(), smp.v_w.y(), smp.v_w.z(), smp.a_w.x(), smp.a_w.y(), smp.a_w.z(),
                smp.yaw_rad, smp.valve_open ? 1 : 0);
  }
  return 0;
}
