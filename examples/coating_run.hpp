// examples/coating_run.hpp — what coat_panel and paper_experiments' E4 share
// to fly one coating mission in the simulator: the liquid-aware sweep
// settings, the bar's sweep spacing from the identified footprint, and the
// 50 Hz log with its CSV files (timeseries, events, deposit, panel) that
// examples/plot_coat_panel.py draws.
#pragma once

#include <array>
#include <cstdio>
#include <filesystem>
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
