// examples/coating_run.hpp — what coat_panel and paper_experiments' E4 share
// to fly one coating mission in the simulator: the liquid-aware sweep
// settings, the bar's sweep spacing from the identified footprint, and the
// 50 Hz log with its CSV files (timeseries, events, deposit, panel) that
// examples/plot_coat_panel.py draws.
#pragma once

#include <array>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

#include "pvcoat/pvcoat.hpp"
#include "pvcoat/sim.hpp"
#include "pvcoat/sim/coating_scenario.hpp"
#include "cli.hpp"

namespace coating_run {

namespace sim = pvcoat::sim;

/// Liquid-aware sweeps for a film of film_um, thinned to what the tank
/// feeds: the speeds follow the identified blowdown (up to 0.7 m/s), so each
/// sweep needs room past the panel to reach its speed and cruise 0.5 s
/// before the valve opens (planning/liquid_budget.hpp (L2)).
inline void liquid_aware_sweeps(sim::CoatingScenario& sc, double film_um) {
  sc.mission.liquid_aware = true;
  sc.mission.application.policy = pvcoat::planning::LiquidPolicy::kFitTank;
  sc.mission.application.film_um = film_um;
  sc.mission.application.settle_s = 0.5;
  sc.mission.coverage.overrun_m = 0.6;
}

/// The widest sweep spacing (m) whose film CV across the track stays <= 25 %
/// (the upper end of agricultural practice's 10-25 %) for a bar of `nozzles`
/// at `pitch_m` by the footprint `fp` at the nozzle's height, each pass off
/// its line by tracking_sigma_m (planning::max_spacing_for_cv); fail() when
/// there is none.
inline double bar_sweep_spacing_m(const pvcoat::payload::SprayFootprint<double>& fp, int nozzles, double pitch_m,
                                  double nozzle_height_m, double tracking_sigma_m) {
  pvcoat::payload::NozzleBar<double> bar;
  if (bar.configure(nozzles, pitch_m) != pvcoat::Status::kOk) cli::fail("bad bar layout");
  pvcoat::planning::SweepSpacingOptions<double> so;
  so.cross_track_sigma_m = tracking_sigma_m;
  const auto d = pvcoat::planning::max_spacing_for_cv(fp, bar, nozzle_height_m, 0.25, so);
  if (!d.ok()) cli::fail(std::string("no sweep spacing for the bar: ") + pvcoat::to_string(d.status));
  return d.value;
}

/// The scenario's bar (if it flies one) at bar_sweep_spacing_m by the
/// identified footprint.
inline void bar_spacing(sim::CoatingScenario& sc, const sim::VehicleIdentification& id, double tracking_sigma_m) {
  if (!sc.world.nozzle_bar) return;
  sc.mission.coverage.swath_m =
      bar_sweep_spacing_m(id.footprint, sc.world.bar_nozzles, sc.world.bar_pitch_m,
                          sc.mission.coverage.standoff_m + sc.world.nozzle_b.z(), tracking_sigma_m);
}

/// Flow ratio (planning/liquid_budget.hpp (L3)) at which the liquid-aware
/// plan over the panel as surveyed (the world's panel: its datasheet size,
/// tilt and place) holds no sweep at a speed limit, by the identified tank
/// model with a full tank, as a user computes it before choosing nozzles;
/// 1 when no sweep would be held. fail() when there is no plan.
inline double nozzle_flow_ratio(const sim::CoatingScenario& sc, const sim::VehicleIdentification& id) {
  using pvcoat::Status;
  auto path = std::make_unique<pvcoat::planning::CoveragePath<double, 256>>();
  Status s = path->plan(sc.world.panel, sc.world.pad_w, sc.mission.coverage);
  if (s != Status::kOk) cli::fail(std::string("no coverage plan to size the nozzles on: ") + pvcoat::to_string(s));
  pvcoat::payload::BlowdownModel<double> model;
  if ((s = model.configure(id.tank, id.blowdown)) != Status::kOk) cli::fail("bad identified tank model");
  auto budget = std::make_unique<pvcoat::planning::LiquidPlan<double, 256>>();
  s = pvcoat::planning::plan_liquid(*path, sc.mission.coverage, model, id.tank.initial_liquid_m3, 1.0,
                                    sc.mission.application, *budget);
  if (s != Status::kOk && s != Status::kCapacityFull) cli::fail("no liquid plan to size the nozzles on");
  return budget->speed_limited > 0 ? budget->max_flow_ratio : 1.0;
}

/// Nozzles of `margin` times nozzle_flow_ratio's flow for the scenario's
/// vehicle: the world's true orifice area scaled alike (a smaller size from a
/// nozzle catalogue: the true flow stays off the nominal as the jet's does)
/// and the vehicle identified again with them (bench and card tests rerun:
/// what the flight side knows of the new nozzles comes from there). The
/// droplet spectrum is kept. margin 0.9: the first sweeps, at full pressure,
/// stay under the limit with the fitted model's error and the line
/// resistance, which keeps the flow from scaling exactly with the area.
struct SizedNozzles {
  double area_scale = 1.0;  // multiplies CoatingWorldParams::tank.nozzle_cd_area_m2
  sim::VehicleIdentification id{};
};
inline SizedNozzles size_nozzles(const sim::CoatingScenario& sc, const sim::VehicleIdentification& id,
                                 double margin = 0.9) {
  SizedNozzles out;
  out.id = id;
  const double r = nozzle_flow_ratio(sc, id);
  if (!(r < 1.0)) return out;
  if (!(r > 0.0)) cli::fail("no nozzle size lays the asked film: one tank does not feed a sweep of it");
  out.area_scale = margin * r;
  sim::CoatingWorldParams w = sc.world;
  w.tank.nozzle_cd_area_m2 *= out.area_scale;
  // The bench test drains the same share of the tank as the jet's did: its
  // duration, reading interval and constant-flow window stretch with the
  // smaller flow (a 90 s test of a nozzle of a fifth the flow would see too
  // little of the blowdown to fit it).
  sim::IdentificationOptions io;
  io.bench_duration_s /= out.area_scale;
  io.bench_interval_s /= out.area_scale;
  io.constant_flow_window_s /= out.area_scale;
  out.id = sim::identify_vehicle(w, io);
  if (out.id.status != pvcoat::Status::kOk) {
    cli::fail(std::string("identification with the sized nozzles failed: ") + pvcoat::to_string(out.id.status));
  }
  return out;
}

/// Time series at 50 Hz and the deposit map (every 2nd cell) of one mission.
struct Log {
  std::vector<std::array<double, 15>> rows;
  std::vector<std::array<double, 3>> deposit;  // cell centre x, y and its film (um)
  int k = 0;
  void operator()(const sim::CoatingSample& s) {
    if (k++ % 10 != 0) return;
    const auto& x = *s.truth;
    Eigen::Vector3d pe = x.p_w;
    if (s.estimate) pe = s.estimate->p_w;
    const auto& sp = s.output->setpoint;
    rows.push_back({s.t_s, double(int(s.output->stage.stage)), x.p_w.x(), x.p_w.y(), x.p_w.z(), pe.x(), pe.y(),
                    pe.z(), sp.p_w.x(), sp.p_w.y(), sp.p_w.z(), s.output->valve_open ? 1.0 : 0.0, 1e6 * s.liquid_m3,
                    s.output->cascade.mass_kg, s.estimate && s.estimate->healthy ? 1.0 : 0.0});
  }
};

/// Flies the scenario, into `log` unless it is null.
template <typename Nav>
sim::CoatingReport fly(const sim::CoatingScenario& sc, const sim::VehicleIdentification& id, Log* log) {
  if (!log) return sim::run_coating_mission<Nav>(sc, id, [](const sim::CoatingSample&) {});
  return sim::run_coating_mission<Nav>(sc, id, *log, [&](const sim::CoatingWorld& w) {
    for (int i = 0; i < w.film_cells_u(); i += 2) {
      for (int j = 0; j < w.film_cells_v(); j += 2) {
        const Eigen::Vector3d c = w.film_cell_centre_w(i, j);
        log->deposit.push_back({c.x(), c.y(), w.film_um(i, j)});
      }
    }
  });
}

inline sim::CoatingReport fly_any(const sim::CoatingScenario& sc, const sim::VehicleIdentification& id, Log* log) {
  return sc.navigation == sim::NavigationSource::kVio ? fly<sim::VioNavigation>(sc, id, log)
                                                      : fly<sim::MocapNavigation>(sc, id, log);
}

/// DIR/timeseries.csv, events.csv, deposit.csv, panel.csv (DIR is created).
inline void write_csv(const std::string& dir, const Log& log, const sim::CoatingReport& r,
                      const sim::CoatingScenario& sc) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) cli::fail("cannot create " + dir + ": " + ec.message());
  const auto open = [&](const char* name) {
    std::FILE* f = std::fopen((dir + "/" + name).c_str(), "w");
    if (!f) cli::fail("cannot write " + dir + "/" + name);
    return f;
  };
  std::FILE* f = open("timeseries.csv");
  std::fprintf(f, "t_s,stage,x,y,z,x_est,y_est,z_est,x_ref,y_ref,z_ref,valve,liquid_ml,mass_est_kg,healthy\n");
  for (const auto& row : log.rows) {
    std::fprintf(f, "%.3f,%d", row[0], int(row[1]));
    for (std::size_t i = 2; i < row.size(); ++i) std::fprintf(f, ",%.5f", row[i]);
    std::fprintf(f, "\n");
  }
  std::fclose(f);
  f = open("events.csv");
  std::fprintf(f, "t_s,from,to,reason\n");
  for (int i = 0; i < r.n_events; ++i) {
    const auto& e = r.events[static_cast<std::size_t>(i)];
    std::fprintf(f, "%.3f,%s,%s,%s\n", e.t_s, pvcoat::mission::to_string(e.from), pvcoat::mission::to_string(e.to),
                 pvcoat::mission::to_string(e.reason));
  }
  std::fclose(f);
  f = open("deposit.csv");
  std::fprintf(f, "x,y,film_um\n");
  for (const auto& c : log.deposit) std::fprintf(f, "%.4f,%.4f,%g\n", c[0], c[1], c[2]);
  std::fclose(f);
  f = open("panel.csv");
  std::fprintf(f, "corner,x,y,z\n");
  for (std::size_t i = 0; i < 4; ++i) {
    const auto& c = sc.world.panel.corners_w()[i];
    std::fprintf(f, "%zu,%.4f,%.4f,%.4f\n", i, c.x(), c.y(), c.z());
  }
  std::fclose(f);
}

}  // namespace coating_run
