// pvcoat/sim/coating_scenario.hpp — one coating mission flown end to end:
// the user's calibration of the vehicle against the world (identify_vehicle),
// then sim::CoatingWorld around mission::CoatingMission, sensors to
// estimator to mission to motors and valve, scored against the world's truth.
//
// What the flight side knows is what a user would: rho from simulated
// calibration hovers (sim::calibrate_rho over a flat panel, paper Sec. IV-A),
// the tank's Cd A and p_0 from a bench test with a kitchen scale
// (sim::simulate_bench_test + payload::fit_blowdown, Sec. IV-C), the valve
// latency from a datasheet, the IMU noise from a datasheet times 1.2, the
// camera intrinsics from a calibration with its residual error. None of the
// world's parameters is passed to the flight side.
//
// Scores (CoatingReport), all against the world's truth:
//   rmse_{x,y,z}_cm — true position minus the flown setpoint while coating
//     with the body over the true panel; x along the sweep direction and y
//     across it, both horizontal (the paper's E4 axes: x along the short
//     side), z vertical. The setpoint is in the navigation frame, so the
//     navigation frame's offset from the truth is part of it.
//   rmse_est_{x,y,z}_cm — the navigation ESTIMATE minus the flown setpoint
//     over the same samples: the tracking error the vehicle itself can
//     measure. The paper's outdoor figures are of this kind (E4 had no
//     ground truth; its Fig. 10 plots "the z estimate").
//   min_clearance_*_cm — lowest height above the true panel plane of the
//     nozzle and of any rotor centre while over the panel.
//   vio_rmse_* — navigation estimate against truth while airborne.
//   corner_error_* — planned panel's corners against the true ones.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <memory>

#include "pvcoat/aero/rho_fit.hpp"
#include "pvcoat/core/so3.hpp"
#include "pvcoat/estimation/msckf.hpp"
#include "pvcoat/mission/coating_mission.hpp"
#include "pvcoat/mission/msckf_navigation.hpp"
#include "pvcoat/mission/navigation.hpp"
#include "pvcoat/payload/blowdown_fit.hpp"
#include "pvcoat/payload/spray_footprint.hpp"
#include "pvcoat/sim/spray_card_test.hpp"
#include "pvcoat/payload/thrust_corrected_mass_estimator.hpp"
#include "pvcoat/sim/coating_world.hpp"
#include "pvcoat/sim/ground_effect_calibration.hpp"
#include "pvcoat/sim/random.hpp"

namespace pvcoat::sim {

/// What the user's calibration gave (paper Sec. IV).
struct VehicleIdentification {
  aero::RhoFit<double> rho{};
  payload::TankSpec<double> tank{};
  payload::BlowdownParams<double> blowdown{};
  double blowdown_rms_m3 = 0.0;                  // fit residual of the bench test
  double flow_m3_s = 0.0;                        // paper eq. (7) f: initial slope of the bench test
  payload::SprayFootprint<double> footprint{};  // from the spray card test
  Status status = Status::kNotInitialized;
};

/// How the user calibrates: where and how long, and the noise of each test's
/// readings. The defaults are the procedure of the paper (Sec. IV).
struct IdentificationOptions {
  /// Flat panel the rho hovers are flown over (its centre at the origin);
  /// default 1.1 m along x by 2.3 m along y, the paper's panel.
  geometry::Panel<double> hover_panel = flat_panel(1.1, 2.3);
  /// Hover heights (m): from the compensator's clipping height h_des = 25 cm
  /// up, since eq. (6) never uses a lower one, so rho must be right from there.
  std::array<double, 8> hover_heights_m = {0.25, 0.275, 0.30, 0.35, 0.40, 0.50, 0.70, 1.00};
  double hover_sigma_thrust_n = 0.005;   // thrust reading noise per hover sample
  double bench_duration_s = 90.0, bench_interval_s = 1.0;
  double bench_sigma_m3 = 1e-6;          // kitchen-scale reading: 1 g of water
  double constant_flow_window_s = 10.0;  // paper Sec. IV-C: initial interval at full pressure
  std::array<double, 3> card_heights_m = {0.15, 0.25, 0.35};
  std::uint64_t hover_seed = 20240501, bench_seed = 20240508, card_seed = 20240512;

  static geometry::Panel<double> flat_panel(double length_x_m, double length_y_m) {
    const double hx = 0.5 * length_x_m, hy = 0.5 * length_y_m;
    geometry::Panel<double> p;
    (void)p.from_corners({Eigen::Vector3d(-hx, -hy, 0), Eigen::Vector3d(hx, -hy, 0),
                          Eigen::Vector3d(hx, hy, 0), Eigen::Vector3d(-hx, hy, 0)});
    return p;
  }
};

/// Calibration hovers over a flat panel, a bench test of the dispersion
/// system and a spray card test, each in the world's physics with
/// measurement noise, fitted with the library's fits (aero::fit_rho through
/// calibrate_rho, payload::fit_blowdown and fit_constant_flow,
/// payload::fit_spray_footprint).
inline VehicleIdentification identify_vehicle(const CoatingWorldParams& w,
                                              const IdentificationOptions& o = IdentificationOptions{}) {
  VehicleIdentification id;
  if (!o.hover_panel.valid()) return id.status = Status::kNotInitialized, id;
  MultirotorGroundEffect<geometry::Panel<double>> ge(o.hover_panel);
  Status s = Status::kOk;
  if ((s = ge.configure(w.ground_effect)) != Status::kOk) return id.status = s, id;
  if ((s = ge.set_vehicle(w.vehicle)) != Status::kOk) return id.status = s, id;
  Random rng(o.hover_seed);
  s = calibrate_rho(ge, w.vehicle, o.hover_panel, Eigen::Vector2d(0, 0), o.hover_heights_m, o.hover_sigma_thrust_n,
                    [&] { return rng.normal(); }, id.rho);
  if (s != Status::kOk) return id.status = s, id;
  Random bench_rng(o.bench_seed);
  std::array<double, 128> t{}, v{};
  const auto bench = simulate_bench_test(w.tank, o.bench_duration_s, o.bench_interval_s, o.bench_sigma_m3,
                                         bench_rng, t.data(), v.data(), t.size());
  if (!bench.ok()) return id.status = bench.status, id;
  const payload::TankSpec<double> user_tank{};  // the paper's numbers, as the user reads them
  const auto bf = payload::fit_blowdown(user_tank, t.data(), v.data(), bench.value);
  if (!bf.ok()) return id.status = bf.status, id;
  const auto ff = payload::fit_constant_flow(t.data(), v.data(), bench.value, o.constant_flow_window_s);
  if (!ff.ok()) return id.status = ff.status, id;
  id.tank = bf.value.tank;
  id.blowdown = bf.value.params;
  id.blowdown_rms_m3 = bf.value.rms_residual_m3;
  id.flow_m3_s = ff.value;
  // Spray card test at heights around the working height, fitted with the
  // flight side's Gaussian footprint (payload/spray_footprint.hpp).
  auto card = std::make_unique<SprayDeposit<double>>();
  Random card_rng(o.card_seed);
  std::array<double, 256> ch{}, cx{}, cv{};
  const auto rows = simulate_card_test(*card, w.spray, SprayCardTestSpec<double>{}, o.card_heights_m.data(),
                                       o.card_heights_m.size(), card_rng, ch.data(), cx.data(), cv.data(),
                                       ch.size());
  if (!rows.ok()) return id.status = rows.status, id;
  const auto fp = payload::fit_spray_footprint(ch.data(), cx.data(), cv.data(), rows.value);
  if (!fp.ok()) return id.status = fp.status, id;
  id.footprint = fp.value.footprint;
  id.status = Status::kOk;
  return id;
}

enum class NavigationSource : std::uint8_t { kVio, kMocap };

struct CoatingScenario {
  CoatingWorldParams world{};
  mission::CoatingMissionOptions<double> mission{};
  NavigationSource navigation = NavigationSource::kVio;
  mission::MsckfNavigationOptions<double> vio{};
  bool keyframes = true;                   // keyframe window (false: sliding window)
  /// Depth frames into surface tracking while flying the plan
  /// (CoatingMission::observe_depth): the depth camera the paper's vehicle has.
  bool surface_from_depth = true;
  double filter_noise_inflation = 1.2;     // the filter's IMU/pixel noise = datasheet * this
  /// Std of the filter's intrinsics error (fx, fy, cx, cy, each camera
  /// drawn independently): 0.1 px, the parameter uncertainty a Kalibr
  /// calibration of a 640 x 480 camera with a target over the whole image
  /// reaches. Stereo is sensitive to it: opposite cx errors bias the
  /// disparity (0.2 px of 3.6 px at 10 m is 6 % of depth).
  double calibration_error_px = 0.1;
  payload::ValveLatency<double> valve_latency{0.010, 0.020};  // datasheet, not the world's
  payload::ThrustCorrectionOptions<double> mass{};
  double start_at_s = 1.5;                 // start command (after the filter initialised)
  double max_duration_s = 900.0;
  double abort_at_s = -1.0;                // operator abort (< 0: none)
  std::uint64_t seed = 1;
};

struct StageEvent {
  double t_s = 0.0;
  mission::Stage from = mission::Stage::kIdle, to = mission::Stage::kIdle;
  mission::Reason reason = mission::Reason::kNone;
};

struct CoatingReport {
  Status status = Status::kNotInitialized;  // kOk when the mission could be set up and flown
  std::array<StageEvent, 64> events{};
  int n_events = 0;
  bool landed = false;                      // ended on the ground, stage Idle after a landing
  bool coated = false;                      // reached Coat
  mission::Reason return_reason = mission::Reason::kNone;  // why Coat/Search/Approach ended
  double mission_time_s = 0.0;              // start command to touchdown
  double rmse_x_cm = 0.0, rmse_y_cm = 0.0, rmse_z_cm = 0.0;
  double rmse_est_x_cm = 0.0, rmse_est_y_cm = 0.0, rmse_est_z_cm = 0.0;  // estimate - setpoint
  /// Height of the body origin above the TRUE panel against the setpoint's
  /// height above the panel the mission flew on (its estimate, shifted by
  /// surface tracking): the clearance error, free of the navigation frame's
  /// offset that rmse_z_cm (true z against the setpoint's z) also holds.
  double rmse_height_cm = 0.0;
  long samples_over_panel = 0;
  double min_clearance_nozzle_cm = 1e9, min_clearance_rotor_cm = 1e9;
  double coverage_pct = 0.0, cv = 0.0, overspray_ml = 0.0, mean_film_um = 0.0;  // film >= 5 um counts
  double liquid_used_ml = 0.0, liquid_left_ml = 0.0, deposited_ml = 0.0;
  double valve_open_s = 0.0;
  double vio_rmse_pos_cm = 0.0, vio_rmse_att_deg = 0.0;
  /// While coating over the panel: the world's horizontal wind force on the
  /// vehicle (sim/wind.hpp, at the true state) against the flight side's
  /// outside-force estimate (MissionOutput::force_ext_w), RMS of their
  /// difference and RMS of the world's force (N).
  double wind_force_rmse_n = 0.0, wind_force_rms_n = 0.0;
  bool panel_planned = false;
  double sweep_spacing_cm = 0.0;            // of the flown plan
  /// Liquid budget of the plan (mission.liquid_aware): its Status, the film
  /// the speeds follow, the sweeps fed of all, the tank loads the target needs.
  Status liquid_status = Status::kNotInitialized;
  double planned_film_um = 0.0, max_film_um = 0.0;
  int sweeps_fed = 0, sweeps = 0, liquid_loads = 0, speed_limited = 0;
  double max_flow_ratio = 0.0;  // (L3): nozzle flow, times this one, with no sweep held to a speed limit
  double corner_error_max_cm = -1.0, corner_error_mean_cm = -1.0;
  long non_finite = 0;                      // non-finite values seen in estimates or commands
  bool collided = false;                    // nozzle or a rotor centre went below the panel plane
};

/// What on_sample gets at every control step.
struct CoatingSample {
  double t_s = 0.0;
  const model::QuadrotorState<double>* truth = nullptr;
  const mission::NavigationEstimate<double>* estimate = nullptr;
  const mission::MissionOutput<double>* output = nullptr;
  double liquid_m3 = 0.0;
};

using VioNavigation = mission::MsckfNavigation<estimation::DefaultMsckf<double>>;
using MocapNavigation = mission::ExternalNavigation<double>;
using MissionMass = payload::ThrustCorrectedMassEstimator<double>;
template <typename Navigation>
using SimMission = mission::CoatingMission<double, Navigation, MissionMass>;

/// The filter's options as a user sets them: datasheet noise times an
/// inflation, the calibration's intrinsics (with its error), the rig's
/// extrinsics, keyframes every stereo baseline of travel or 0.1 rad of turn.
inline estimation::MsckfOptions<double> user_filter_options(const CoatingScenario& sc) {
  estimation::MsckfOptions<double> fo;
  const double k = sc.filter_noise_inflation;
  const auto& tn = sc.world.imu;
  fo.imu.gyro_noise_density = tn.gyro_noise_density * k;
  fo.imu.accel_noise_density = tn.accel_noise_density * k;
  fo.imu.gyro_random_walk = tn.gyro_random_walk * k;
  fo.imu.accel_random_walk = tn.accel_random_walk * k;
  fo.sigma_pixel_px = sc.world.stereo.sigma_pixel_px * k;
  fo.init_sigma_bg_rad_s = sc.world.sigma_initial_gyro_bias_rad_s > 0 ? sc.world.sigma_initial_gyro_bias_rad_s : 1e-3;
  fo.init_sigma_ba_m_s2 = sc.world.sigma_initial_accel_bias_m_s2 > 0 ? sc.world.sigma_initial_accel_bias_m_s2 : 1e-2;
  Random rng(sc.seed * 104729 + 3);
  fo.rig = sc.world.rig;
  for (int c = 0; c < 2; ++c) {
    auto& cam = fo.rig.cam[c];
    cam.fx += sc.calibration_error_px * rng.normal();
    cam.fy += sc.calibration_error_px * rng.normal();
    cam.cx += sc.calibration_error_px * rng.normal();
    cam.cy += sc.calibration_error_px * rng.normal();
  }
  if (sc.keyframes) {
    fo.keyframe_min_translation_m = (sc.world.rig.t_ci[1] - sc.world.rig.t_ci[0]).norm();
    fo.keyframe_min_rotation_rad = 0.1;
  }
  return fo;
}

namespace detail {

template <typename Navigation>
struct NavigationFeed;

// Partial specialisations, so that nothing of a filter is compiled before a
// program flies it (an explicit specialisation is an ordinary class: its
// member bodies would instantiate the whole MSCKF in every translation unit
// that includes this header).
template <typename Filter, int InitWindow>
struct NavigationFeed<mission::MsckfNavigation<Filter, InitWindow>> {
  using Nav = mission::MsckfNavigation<Filter, InitWindow>;
  static Status setup(Nav& nav, const CoatingScenario& sc) {
    mission::MsckfNavigationOptions<double> o = sc.vio;
    o.pad_position_w = sc.world.pad_w;
    return nav.configure(user_filter_options(sc), o);
  }
  static void imu(Nav& nav, CoatingWorld& w, Random&) {
    (void)nav.imu(w.imu_time_s(), w.gyro_rad_s(), w.accel_m_s2());
  }
  static void frame(Nav& nav, const CoatingWorld& w, bool disarmed) {
    const auto& f = w.stereo_frame();
    (void)nav.frame(w.frame_time_s(), f.obs.data(), f.n);
    // Motors off on the ground: the flight stack knows the vehicle stands still.
    if (disarmed) (void)nav.zero_velocity(0.01);
  }
};

template <typename Scalar>
struct NavigationFeed<mission::ExternalNavigation<Scalar>> {
  using Nav = mission::ExternalNavigation<Scalar>;
  static Status setup(Nav& nav, const CoatingScenario&) {
    nav.reset();
    return Status::kOk;
  }
  static void imu(Nav& nav, CoatingWorld& w, Random& rng) {
    const model::QuadrotorState<double> m = w.mocap_measurement();
    mission::NavigationEstimate<double> e;
    e.t_s = w.imu_time_s();
    e.p_w = m.p_w;
    e.v_w = m.v_w;
    e.q_wb = m.q_wb;
    e.omega_b = m.omega_b;
    // The flight controller's accelerometer: vibration noise and a residual bias.
    e.a_w = w.true_accel_w() + Eigen::Vector3d(0.3 * rng.normal(), 0.3 * rng.normal(), 0.3 * rng.normal() + 0.02);
    e.healthy = true;
    (void)nav.set(e);
  }
  static void frame(Nav&, const CoatingWorld&, bool) {}
};

inline bool finite_output(const mission::MissionOutput<double>& o) {
  return all_finite(o.omega_rad_s) && all_finite(o.setpoint.p_w) && all_finite(o.setpoint.v_w) &&
         all_finite(o.setpoint.a_w);
}

}  // namespace detail

/// The world around one mission, stepped by its owner: set up as a user
/// would (filter from the user's options, mass estimator and compensation
/// from the identification), then one physics step of the world at a time
/// with the flight side's work for each sensor event. run_coating_mission
/// scores it; benchmarks/bench_mission.cpp times the flight side of it.
template <typename Navigation>
class CoatingRun {
 public:
  using Mission = SimMission<Navigation>;
  using Feed = detail::NavigationFeed<Navigation>;

  Status setup(const CoatingScenario& sc, const VehicleIdentification& id) {
    if (id.status != Status::kOk) return id.status;
    auto world = std::make_unique<CoatingWorld>();
    Status s = world->configure(sc.world);
    if (s != Status::kOk) return s;
    auto nav = std::make_unique<Navigation>();
    if ((s = Feed::setup(*nav, sc)) != Status::kOk) return s;
    MissionMass mass;
    if ((s = mass.configure(id.tank, id.blowdown, sc.valve_latency, sc.mass)) != Status::kOk) return s;
    auto m = std::make_unique<Mission>(*nav, mass, sc.seed);
    mission::CoatingMissionOptions<double> mo = sc.mission;
    mo.compensation.model.rho = id.rho.rho;
    mo.compensation.model.rotor_radius_m = sc.world.vehicle.rotor_radius_m;
    if ((s = m->configure(sc.world.vehicle, mo)) != Status::kOk) return s;
    world_ = std::move(world);
    mission_ = std::move(m);
    rng_ = Random(sc.seed * 2654435761u + 99);
    out_ = mission::MissionOutput<double>{};
    surface_from_depth_ = sc.surface_from_depth;
    return Status::kOk;
  }

  /// One physics step of the world under the last rotor and valve commands;
  /// returns its CoatingWorld::kEvent* bits.
  unsigned step_world() { return world_->step(out_.omega_rad_s, out_.armed, out_.valve_open); }
  /// After an IMU event: the sample into the navigation, one mission step.
  void fly_imu(const mission::MissionCommands& cmd) {
    Feed::imu(mission_->navigation(), *world_, rng_);
    (void)mission_->step(world_->imu_time_s(), cmd, out_);
  }
  /// After a stereo event: the frame into the navigation (with the
  /// zero-velocity update the flight stack makes while disarmed).
  void fly_frame() { Feed::frame(mission_->navigation(), *world_, !out_.armed); }
  /// After a depth event: the cloud into surface tracking (surface_from_depth),
  /// the detector's box and the cloud into perception.
  void fly_detection() {
    if (surface_from_depth_ && world_->depth_cloud_available()) {
      (void)mission_->observe_depth(world_->depth_time_s(), world_->depth_cloud().data(), CoatingWorld::Depth::kWidth,
                                    CoatingWorld::Depth::kHeight);
    }
    if (!world_->detection_available()) return;
    const DetectorBox& b = world_->detector_box();
    perception::DetectionReport<double> rep;
    (void)mission_->detect(world_->depth_cloud().data(), CoatingWorld::Depth::kWidth, CoatingWorld::Depth::kHeight,
                           perception::PixelBox{b.u_min, b.v_min, b.u_max, b.v_max}, rep);
  }

  /// After a range event: a reading with a return into surface tracking
  /// (a dropout is no reading). The mission refuses readings it cannot use.
  void fly_range() {
    const double r = world_->range_m();
    if (std::isfinite(r)) (void)mission_->observe_range(world_->range_time_s(), r);
  }

  CoatingWorld& world() { return *world_; }
  const CoatingWorld& world() const { return *world_; }
  Mission& mission() { return *mission_; }
  const Mission& mission() const { return *mission_; }
  const mission::MissionOutput<double>& output() const { return out_; }

 private:
  std::unique_ptr<CoatingWorld> world_;
  std::unique_ptr<Mission> mission_;
  Random rng_{1};
  mission::MissionOutput<double> out_{};
  bool surface_from_depth_ = true;
};

/// Flies one mission. on_sample(const CoatingSample&) is called at every
/// control step (500 Hz), on_end(const CoatingWorld&) once after the last
/// (e.g. to read the deposit map); pass no-ops when not logging.
template <typename Navigation, typename OnSample, typename OnEnd>
CoatingReport run_coating_mission(const CoatingScenario& sc, const VehicleIdentification& id,
                                  OnSample&& on_sample, OnEnd&& on_end) {
  CoatingReport r;
  auto run = std::make_unique<CoatingRun<Navigation>>();
  const Status s = run->setup(sc, id);
  if (s != Status::kOk) return r.status = s, r;
  CoatingWorld* const world = &run->world();
  auto* const m = &run->mission();
  const mission::MissionOutput<double>& out = run->output();
  const geometry::Panel<double>& panel = sc.world.panel;
  const model::QuadrotorParams<double>& veh = sc.world.vehicle;
  mission::MissionCommands cmd;
  double se_x = 0, se_y = 0, se_z = 0, se_h = 0, se_ex = 0, se_ey = 0, se_ez = 0, se_p = 0, se_a = 0, se_f = 0, ss_f = 0;
  long n_nav = 0, n_est = 0;
  double t_start = -1.0;
  bool airborne_seen = false, start_sent = false;
  const long max_steps = std::lround(sc.max_duration_s * sc.world.physics_rate_hz);
  for (long k = 0; k < max_steps; ++k) {
    const unsigned ev = run->step_world();
    if (ev & CoatingWorld::kEventImu) {
      const double t = world->imu_time_s();
      cmd.start = t >= sc.start_at_s && !start_sent;
      cmd.abort = sc.abort_at_s >= 0.0 && t >= sc.abort_at_s;
      const mission::Stage before = m->last_output().stage.stage;
      run->fly_imu(cmd);
      if (out.stage.changed && r.n_events < int(r.events.size())) {
        r.events[static_cast<std::size_t>(r.n_events++)] = StageEvent{t, before, out.stage.stage, out.stage.reason};
      }
      if (out.stage.changed && out.stage.stage == mission::Stage::kTakeoff) {
        t_start = t;
        start_sent = true;
      }
      if (out.stage.stage == mission::Stage::kCoat) r.coated = true;
      if (out.stage.changed && out.stage.stage == mission::Stage::kReturn) r.return_reason = out.stage.reason;
      if (out.valve_open) r.valve_open_s += 1.0 / sc.world.imu_rate_hz;
      if (!detail::finite_output(out)) ++r.non_finite;

      const model::QuadrotorState<double>& x = world->truth();
      mission::NavigationEstimate<double> e;
      const bool has_e = m->navigation().estimate(e) == Status::kOk;
      if (has_e && !e.valid()) ++r.non_finite;
      const bool flying = out.stage.stage != mission::Stage::kIdle && !world->on_ground();
      airborne_seen = airborne_seen || flying;
      if (flying && has_e) {
        se_p += (e.p_w - x.p_w).squaredNorm();
        const Eigen::Matrix3d Rh = e.q_wb.normalized().toRotationMatrix();
        se_a += so3::log(Eigen::Matrix3d(x.q_wb.toRotationMatrix() * Rh.transpose())).squaredNorm();
        ++n_nav;
      }
      const Eigen::Matrix3d R = x.q_wb.toRotationMatrix();
      if (flying) {
        const Eigen::Vector3d pn = x.p_w + R * sc.world.nozzle_b;
        if (panel.footprint().contains(pn.head<2>())) {
          r.min_clearance_nozzle_cm = std::fmin(r.min_clearance_nozzle_cm, 100.0 * panel.height_above_m(pn));
        }
        for (int i = 0; i < 4; ++i) {
          const Eigen::Vector3d pr = x.p_w + R * veh.rotor_position_b(i);
          if (panel.footprint().contains(pr.head<2>())) {
            r.min_clearance_rotor_cm = std::fmin(r.min_clearance_rotor_cm, 100.0 * panel.height_above_m(pr));
          }
        }
      }
      if (out.stage.stage == mission::Stage::kCoat && panel.footprint().contains(x.p_w.head<2>())) {
        Eigen::Vector3d ux = m->path().sweep_axis_w();
        ux.z() = 0.0;
        ux.normalize();
        const Eigen::Vector3d uy = Eigen::Vector3d::UnitZ().cross(ux);
        const Eigen::Vector3d err = x.p_w - out.setpoint.p_w;
        se_x += err.dot(ux) * err.dot(ux);
        se_y += err.dot(uy) * err.dot(uy);
        se_z += err.z() * err.z();
        if (has_e) {
          const Eigen::Vector3d err_e = e.p_w - out.setpoint.p_w;
          se_ex += err_e.dot(ux) * err_e.dot(ux);
          se_ey += err_e.dot(uy) * err_e.dot(uy);
          se_ez += err_e.z() * err_e.z();
          ++n_est;
        }
        const double dh = panel.height_above_m(x.p_w) - m->cascade().compensation().surface().height_above_m(out.setpoint.p_w);
        se_h += dh * dh;
        const Eigen::Vector2d f_true = world->wind().force_w(x.q_wb, x.v_w).head<2>();
        se_f += (out.force_ext_w.head<2>() - f_true).squaredNorm();
        ss_f += f_true.squaredNorm();
        ++r.samples_over_panel;
      }
      CoatingSample smp;
      smp.t_s = t;
      smp.truth = &x;
      smp.estimate = has_e ? &e : nullptr;
      smp.output = &out;
      smp.liquid_m3 = world->tank().liquid_m3();
      on_sample(smp);
      if (start_sent && out.stage.changed && out.stage.stage == mission::Stage::kIdle) {
        r.landed = out.stage.reason == mission::Reason::kLanded;
        r.mission_time_s = t_start >= 0.0 ? t - t_start : 0.0;
        break;
      }
    }
    if ((ev & CoatingWorld::kEventStereo) != 0u) run->fly_frame();
    if ((ev & CoatingWorld::kEventDepth) != 0u) run->fly_detection();
    if ((ev & CoatingWorld::kEventRange) != 0u) run->fly_range();
  }
  r.collided = r.min_clearance_nozzle_cm < 0.0 || r.min_clearance_rotor_cm < 0.0;
  if (!r.landed) r.mission_time_s = t_start >= 0.0 ? world->time_s() - t_start : 0.0;
  if (r.samples_over_panel > 0) {
    const double n = double(r.samples_over_panel);
    r.rmse_x_cm = 100.0 * std::sqrt(se_x / n);
    r.rmse_y_cm = 100.0 * std::sqrt(se_y / n);
    r.rmse_z_cm = 100.0 * std::sqrt(se_z / n);
    r.rmse_height_cm = 100.0 * std::sqrt(se_h / n);
    if (n_est > 0) {
      r.rmse_est_x_cm = 100.0 * std::sqrt(se_ex / double(n_est));
      r.rmse_est_y_cm = 100.0 * std::sqrt(se_ey / double(n_est));
      r.rmse_est_z_cm = 100.0 * std::sqrt(se_ez / double(n_est));
    }
    r.wind_force_rmse_n = std::sqrt(se_f / n);
    r.wind_force_rms_n = std::sqrt(ss_f / n);
  }
  if (n_nav > 0) {
    r.vio_rmse_pos_cm = 100.0 * std::sqrt(se_p / double(n_nav));
    r.vio_rmse_att_deg = std::sqrt(se_a / double(n_nav)) * 180.0 / kPi<double>;
  }
  r.coverage_pct = 100.0 * world->coverage_fraction();
  r.cv = world->film_cv();
  r.overspray_ml = world->overspray_ml();
  r.deposited_ml = world->deposited_ml();
  r.mean_film_um = world->mean_film_um();
  r.liquid_used_ml = 1e6 * world->liquid_released_m3();
  r.liquid_left_ml = 1e6 * world->tank().liquid_m3();
  geometry::Panel<double> est;
  if (m->planned_panel(est) == Status::kOk || m->perception().panel(est) == Status::kOk) {
    r.panel_planned = m->path().valid();
    r.sweep_spacing_cm = 100.0 * m->path().sweep_spacing_m();
    r.sweeps = m->path().sweep_count();
    r.liquid_status = m->liquid_status();
    if (r.liquid_status == Status::kOk || r.liquid_status == Status::kCapacityFull) {
      r.planned_film_um = m->liquid_plan().planned_film_um;
      r.max_film_um = m->liquid_plan().max_film_um;
      r.sweeps_fed = m->liquid_plan().sweeps_fed;
      r.liquid_loads = m->liquid_plan().loads;
      r.speed_limited = m->liquid_plan().speed_limited;
      r.max_flow_ratio = m->liquid_plan().max_flow_ratio;
    }
    double worst = 0.0, sum = 0.0;
    for (const auto& c : est.corners_w()) {
      double d = 1e9;
      for (const auto& tc : panel.corners_w()) d = std::fmin(d, (c - tc).norm());
      worst = std::fmax(worst, d);
      sum += d;
    }
    r.corner_error_max_cm = 100.0 * worst;
    r.corner_error_mean_cm = 25.0 * sum;
  }
  on_end(static_cast<const CoatingWorld&>(*world));
  r.status = Status::kOk;
  return r;
}

template <typename Navigation, typename OnSample>
CoatingReport run_coating_mission(const CoatingScenario& sc, const VehicleIdentification& id,
                                  OnSample&& on_sample) {
  return run_coating_mission<Navigation>(sc, id, on_sample, [](const CoatingWorld&) {});
}

}  // namespace pvcoat::sim
