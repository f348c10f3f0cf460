// pvcoat/sim/coating_world.hpp — the world a coating mission flies in: the
// vehicle with its own ground effect over the TRUE panel, wind with gusts,
// the pressurised tank (runs dry, pushes with its jet), the ground it stands
// on, the sensors (IMU 500 Hz, stereo features 30 Hz, depth camera with the
// panel detector 2 Hz, motion capture) rendered from the vehicle's TRUE
// flown state, and the spray deposit on the true panel.
//
// Nothing here is shared with the flight side's models: the ground effect is
// sim::MultirotorGroundEffect (not eq. (5)), the tank is sim::TankPlant (not
// the blowdown model), the sensors have their own noise and calibration. A
// mission is identified against it as a user would (sim::calibrate_rho,
// sim::simulate_bench_test) and flies on estimates.
//
// Frames: world z up, ground at ground_z_m. The vehicle starts at rest on
// the ground with its body origin at pad_w (gear_height_m above the ground)
// and heading along world x; pass pad_w to MsckfNavigation as the pad
// position, so that the navigation frame is the world frame.
//
// Ground contact: a landing gear on flat ground, modelled as a constraint
// rather than a spring (a stiff spring would need a 10 kHz step): after each
// physics step a vehicle below the ground is put back on it, at rest and
// level with its heading kept, if it was moving down or its thrust does not
// carry its weight. Contact forces are not simulated; touchdowns are at the
// landing speed of the mission (0.3 m/s), where a gear absorbs them.
//
// IMU: specific force from the mean acceleration over the IMU period (the
// plant's velocity difference; a MEMS IMU's anti-alias filter averages
// likewise) and the true body rate, through sim::ImuSimulator's noise and
// bias random walk. On the ground the specific force is -g: the gear holds it.
//
// Rates: one step() is one physics step (1 kHz); sensor samples fall on
// physics steps (a 30 Hz frame within 1 ms of its nominal time, stamped with
// the time it was rendered at).
//
// Spray: sim::SprayDeposit (the world's cone, droplet drift with the wind,
// film per cell, overspray) gets each physics step's released liquid from the
// tank at the nozzle's true pose and velocity, so deposit + overspray is the
// tank's loss.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/so3.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/estimation/camera_model.hpp"
#include "pvcoat/estimation/imu_noise.hpp"
#include "pvcoat/geometry/panel.hpp"
#include "pvcoat/model/external_wrench.hpp"
#include "pvcoat/model/quadrotor_params.hpp"
#include "pvcoat/sim/depth_camera.hpp"
#include "pvcoat/sim/imu_simulator.hpp"
#include "pvcoat/sim/landmark_field.hpp"
#include "pvcoat/sim/mocap.hpp"
#include "pvcoat/sim/multirotor_ground_effect.hpp"
#include "pvcoat/sim/plant.hpp"
#include "pvcoat/sim/random.hpp"
#include "pvcoat/sim/rangefinder.hpp"
#include "pvcoat/payload/nozzle_layout.hpp"
#include "pvcoat/sim/spray_deposit.hpp"
#include "pvcoat/sim/stereo_feature_simulator.hpp"
#include "pvcoat/sim/tank_plant.hpp"
#include "pvcoat/sim/wind.hpp"

namespace pvcoat::sim {

struct CoatingWorldParams {
  geometry::Panel<double> panel{};                       // the true panel
  model::QuadrotorParams<double> vehicle = model::paper_vehicle<double>();
  MultirotorGroundEffectParams<double> ground_effect{};
  WindParams<double> wind{};
  TankPlantParams<double> tank{};
  estimation::ImuNoise<double> imu{};                    // EuRoC-class
  double sigma_initial_gyro_bias_rad_s = 3e-3, sigma_initial_accel_bias_m_s2 = 0.03;
  estimation::StereoRig<double> rig = estimation::StereoRig<double>::d455_like();
  StereoSimParams stereo{};
  LandmarkField<4096>::SiteOptions site{};
  DepthCameraParams depth{};
  MocapParams<double> mocap{};
  RangefinderParams rangefinder{};  // not fitted by default (the paper's vehicle has none)
  /// Depth camera optical frame in the body (true mounting): looking down.
  Eigen::Matrix3d R_bc_depth = (Eigen::Matrix3d() << 1, 0, 0, 0, -1, 0, 0, 0, -1).finished();
  Eigen::Vector3d p_bc_depth = Eigen::Vector3d(0.05, 0.0, -0.04);
  Eigen::Vector3d nozzle_b = Eigen::Vector3d(0.0, 0.0, -0.06);  // nozzle (bar centre) exit (m)
  SprayParams<double> spray{};                                   // the world's spray physics
  /// Nozzles: the paper's single jet, or a bar of bar_nozzles along body y,
  /// bar_pitch_m apart, sharing the flow equally.
  bool nozzle_bar = false;
  int bar_nozzles = 5;
  double bar_pitch_m = 0.03;
  double spray_cell_m = 0.005;
  double ground_z_m = 0.0;
  double gear_height_m = 0.10;  // body origin above the ground when landed
  Eigen::Vector3d pad_w = Eigen::Vector3d(0.0, 0.0, 0.10);
  double physics_rate_hz = 1000.0, imu_rate_hz = 500.0, camera_rate_hz = 30.0, detector_rate_hz = 2.0;
  /// Injected detector failure: no detections in [from, to) (s).
  double detector_off_from_s = -1.0, detector_off_to_s = -1.0;
  std::uint64_t seed = 1;

  Status validate() const {
    if (!panel.valid()) return Status::kNotInitialized;
    Status s = vehicle.validate();
    if (s != Status::kOk) return s;
    if ((s = ground_effect.validate()) != Status::kOk) return s;
    if ((s = tank.validate()) != Status::kOk) return s;
    if ((s = imu.validate()) != Status::kOk) return s;
    if ((s = spray.validate()) != Status::kOk) return s;
    if ((s = rangefinder.validate()) != Status::kOk) return s;
    const double r[] = {physics_rate_hz, imu_rate_hz, camera_rate_hz, detector_rate_hz, bar_pitch_m,
                        spray_cell_m, ground_z_m, gear_height_m, sigma_initial_gyro_bias_rad_s, sigma_initial_accel_bias_m_s2};
    for (double x : r) {
      if (!std::isfinite(x)) return Status::kNonFinite;
    }
    if (!all_finite(pad_w) || !all_finite(nozzle_b) || !all_finite(R_bc_depth) || !all_finite(p_bc_depth)) {
      return Status::kNonFinite;
    }
    if (!(physics_rate_hz >= imu_rate_hz) || !(imu_rate_hz > 0) || !(camera_rate_hz > 0) ||
        !(detector_rate_hz > 0) || !(camera_rate_hz <= physics_rate_hz) ||
        sigma_initial_gyro_bias_rad_s < 0 || sigma_initial_accel_bias_m_s2 < 0 ||
        !(gear_height_m >= 0.0) || !(std::abs(pad_w.z() - (ground_z_m + gear_height_m)) < 1e-9)) {
      return Status::kInvalidParameter;
    }
    const double ratio = physics_rate_hz / imu_rate_hz;
    if (std::abs(ratio - std::round(ratio)) > 1e-9) return Status::kInvalidParameter;
    return Status::kOk;
  }
};

class CoatingWorld {
 public:
  using GroundEffect = MultirotorGroundEffect<geometry::Panel<double>>;
  using Effects = model::EffectSet<GroundEffect, Wind<double>, TankPlant<double>>;
  using Stereo = StereoFeatureSimulator<4096, 512>;
  using Depth = DepthCamera<double, 160, 120>;
  using JetDeposit = SprayDeposit<double>;
  using BarDeposit = SprayDeposit<double, payload::NozzleBar<double>>;
  using State = model::QuadrotorState<double>;

  enum Event : unsigned { kEventImu = 1u, kEventStereo = 2u, kEventDepth = 4u, kEventRange = 8u };

  /// Builds the world (allocates its large parts once) and puts the vehicle
  /// on the pad, motors off. Status of the first invalid part.
  Status configure(const CoatingWorldParams& p) {
    const Status s = p.validate();
    if (s != Status::kOk) return s;
    p_ = p;
    GroundEffect ge(p.panel);
    Status st = ge.configure(p.ground_effect);
    if (st != Status::kOk) return st;
    if ((st = ge.set_vehicle(p.vehicle)) != Status::kOk) return st;
    Wind<double> wind;
    if ((st = wind.configure(p.wind)) != Status::kOk) return st;
    plant_ = std::make_unique<Plant<double, Effects>>(Effects(ge, wind, TankPlant<double>(p.tank)));
    if ((st = plant_->configure(p.vehicle)) != Status::kOk) return st;
    rng_ = Random(p.seed * 6364136223846793005ull + 1442695040888963407ull);
    field_ = std::make_unique<LandmarkField<4096>>();
    std::array<Eigen::Vector3d, 4> corners;
    for (std::size_t i = 0; i < 4; ++i) corners[i] = p.panel.corners_w()[i];
    field_->generate_site(p.site, corners, p.seed * 31 + 7);
    stereo_ = std::make_unique<Stereo>(p.rig, *field_, p.stereo, p.seed * 131 + 5);
    DepthCameraParams dp = p.depth;
    dp.ground_z_m = p.ground_z_m;
    depth_ = std::make_unique<Depth>(dp, p.seed * 17 + 3);
    cloud_ = std::make_unique<Depth::Cloud>();
    frame_ = std::make_unique<Stereo::Frame>();
    SprayDepositOptions<double> so;
    so.cell_m = p.spray_cell_m;
    jet_.reset();
    bar_.reset();
    if (p.nozzle_bar) {
      payload::NozzleBar<double> bar;
      if ((st = bar.configure(p.bar_nozzles, p.bar_pitch_m)) != Status::kOk) return st;
      bar_ = std::make_unique<BarDeposit>();
      if ((st = bar_->configure(p.panel, p.spray, bar, so)) != Status::kOk) return st;
    } else {
      jet_ = std::make_unique<JetDeposit>();
      if ((st = jet_->configure(p.panel, p.spray, payload::SingleJet<double>{}, so)) != Status::kOk) return st;
    }
    const Eigen::Vector3d bg0 = p.sigma_initial_gyro_bias_rad_s * rng_.normal_vector<3>();
    const Eigen::Vector3d ba0 = p.sigma_initial_accel_bias_m_s2 * rng_.normal_vector<3>();
    imu_ = std::make_unique<ImuSimulator>(p.imu, p.imu_rate_hz, p.seed * 7919 + 13, bg0, ba0);
    mocap_ = Mocap<double>(p.mocap);
    State x0;
    x0.p_w = p.pad_w;
    if ((st = plant_->reset(x0)) != Status::kOk) return st;
    k_ = 0;
    imu_div_ = static_cast<long>(std::lround(p.physics_rate_hz / p.imu_rate_hz));
    v_prev_imu_ = Eigen::Vector3d::Zero();
    next_frame_s_ = 1.0 / p.camera_rate_hz;
    frame_index_ = 1;
    next_depth_s_ = 1.0 / p.detector_rate_hz;
    depth_index_ = 1;
    next_range_s_ = 1.0 / p.rangefinder.rate_hz;
    range_index_ = 1;
    range_rng_ = Random(p.seed * 6007 + 17);
    on_ground_ = true;
    liquid0_m3_ = tank().liquid_m3();
    return Status::kOk;
  }

  /// One physics step with rotor speed commands (clamped to the motors'
  /// range: an ESC cannot do otherwise), motors armed or off, and the valve
  /// coil command. Returns the sensor events of the new time (Event bits).
  unsigned step(const Eigen::Vector4d& omega_cmd, bool armed, bool valve_open) {
    const double dt = 1.0 / p_.physics_rate_hz;
    Eigen::Vector4d w = armed ? omega_cmd : Eigen::Vector4d::Zero();
    for (int i = 0; i < 4; ++i) {
      if (!std::isfinite(w(i))) w(i) = 0.0;
      w(i) = std::fmin(std::fmax(w(i), p_.vehicle.omega_min_rad_s), p_.vehicle.omega_max_rad_s);
    }
    TankPlant<double>& t = tank();
    t.command_valve(valve_open);
    (void)plant_->effect().get<1>().advance(dt, rng_);
    const double liquid_before = t.liquid_m3();
    (void)t.step(dt);
    const double released = std::fmax(0.0, liquid_before - t.liquid_m3());
    const State x_before = plant_->state();
    (void)plant_->step(dt, w, t.mass_kg());
    ground_contact(w);
    ++k_;
    const double now = time_s();
    const State& x = plant_->state();
    const Eigen::Matrix3d R = x.q_wb.toRotationMatrix();
    if (released > 0.0) {
      // The liquid of this step leaves from the pose at its start.
      const Eigen::Vector3d pn = x_before.p_w + x_before.q_wb.toRotationMatrix() * p_.nozzle_b;
      const Eigen::Vector3d wind_w = plant_->effect().get<1>().wind_w();
      if (jet_) (void)jet_->deposit(pn, x_before.v_w, x_before.q_wb, released, wind_w);
      if (bar_) (void)bar_->deposit(pn, x_before.v_w, x_before.q_wb, released, wind_w);
    }

    unsigned ev = 0;
    if (k_ % imu_div_ == 0) {
      TrajectorySample s;
      s.R_wb = R;
      s.p_w = x.p_w;
      s.v_w = x.v_w;
      s.omega_b = x.omega_b;
      s.a_w = (x.v_w - v_prev_imu_) * p_.imu_rate_hz;
      v_prev_imu_ = x.v_w;
      last_accel_w_ = s.a_w;
      imu_->measure(s, gyro_, accel_);
      t_imu_s_ = now;
      ev |= kEventImu;
    }
    if (now + 0.5 * dt >= next_frame_s_) {
      stereo_->render(now, R, x.p_w, *frame_);
      t_frame_s_ = now;
      next_frame_s_ = double(++frame_index_) / p_.camera_rate_hz;
      ev |= kEventStereo;
    }
    if (now + 0.5 * dt >= next_depth_s_) {
      next_depth_s_ = double(++depth_index_) / p_.detector_rate_hz;
      const bool off = now >= p_.detector_off_from_s && now < p_.detector_off_to_s;
      const Eigen::Matrix3d R_wc = R * p_.R_bc_depth;
      const Eigen::Vector3d p_wc = x.p_w + R * p_.p_bc_depth;
      const Status ds = off ? Status::kNotInitialized : depth_->render(p_.panel, R_wc, p_wc, *cloud_, box_);
      depth_ok_ = ds == Status::kOk;
      cloud_ok_ = ds == Status::kOk || ds == Status::kOutOfRange;  // a cloud without a whole panel in view
      t_depth_s_ = now;
      ev |= kEventDepth;
    }
    if (p_.rangefinder.fitted && now + 0.5 * dt >= next_range_s_) {
      next_range_s_ = double(++range_index_) / p_.rangefinder.rate_hz;
      range_m_ = measure_range_m(p_.rangefinder, p_.panel, p_.ground_z_m, R, x.p_w, range_rng_);
      t_range_s_ = now;
      ev |= kEventRange;
    }
    return ev;
  }

  double time_s() const { return double(k_) / p_.physics_rate_hz; }
  const State& truth() const { return plant_->state(); }
  bool on_ground() const { return on_ground_; }
  const CoatingWorldParams& params() const { return p_; }

  // Sensors (valid after the corresponding event).
  double imu_time_s() const { return t_imu_s_; }
  const Eigen::Vector3d& gyro_rad_s() const { return gyro_; }
  const Eigen::Vector3d& accel_m_s2() const { return accel_; }
  double frame_time_s() const { return t_frame_s_; }
  const Stereo::Frame& stereo_frame() const { return *frame_; }
  double depth_time_s() const { return t_depth_s_; }
  bool detection_available() const { return depth_ok_; }
  /// The last depth frame has a cloud (with or without the detector's box).
  bool depth_cloud_available() const { return cloud_ok_; }
  /// Last rangefinder reading (m along the body's -z from its mount; NaN: no
  /// return) and its time; valid after kEventRange.
  double range_m() const { return range_m_; }
  double range_time_s() const { return t_range_s_; }
  const Depth::Cloud& depth_cloud() const { return *cloud_; }
  const DetectorBox& detector_box() const { return box_; }
  State mocap_measurement() { return mocap_.measure(plant_->state(), rng_); }
  /// The true world acceleration over the last IMU period (m/s^2).
  const Eigen::Vector3d& true_accel_w() const { return last_accel_w_; }

  TankPlant<double>& tank() { return plant_->effect().get<2>(); }
  const TankPlant<double>& tank() const { return plant_->effect().get<2>(); }
  const Wind<double>& wind() const { return plant_->effect().get<1>(); }
  // Spray metrics over the true panel (O(cells): call at the end or rarely).
  double coverage_fraction(double min_film_um = kDefaultCoverageMinFilmUm) const {
    return jet_ ? jet_->coverage_fraction(min_film_um) : bar_->coverage_fraction(min_film_um);
  }
  double film_cv() const { return jet_ ? jet_->film_cv() : bar_->film_cv(); }
  double mean_film_um() const { return jet_ ? jet_->mean_film_um() : bar_->mean_film_um(); }
  double overspray_ml() const { return jet_ ? jet_->overspray_ml() : bar_->overspray_ml(); }
  double deposited_ml() const { return jet_ ? jet_->deposited_ml() : bar_->deposited_ml(); }
  int film_cells_u() const { return jet_ ? jet_->cells_u() : bar_->cells_u(); }
  int film_cells_v() const { return jet_ ? jet_->cells_v() : bar_->cells_v(); }
  double film_um(int i, int j) const { return jet_ ? jet_->film_um(i, j) : bar_->film_um(i, j); }
  Eigen::Vector3d film_cell_centre_w(int i, int j) const {
    return jet_ ? jet_->cell_centre_w(i, j) : bar_->cell_centre_w(i, j);
  }
  double liquid_released_m3() const { return liquid0_m3_ - tank().liquid_m3(); }
  const LandmarkField<4096>& landmarks() const { return *field_; }

 private:
  void ground_contact(const Eigen::Vector4d& w) {
    State x = plant_->state();
    const double z_min = p_.ground_z_m + p_.gear_height_m;
    const double thrust = p_.vehicle.k_f * w.squaredNorm();
    const double weight = tank().mass_kg() * kGravity<double>;
    if (x.p_w.z() > z_min) {
      on_ground_ = false;
      return;
    }
    if (!(x.v_w.z() < 0.0) && thrust > weight) {
      on_ground_ = false;
      return;
    }
    // On the gear: at rest, level, heading kept.
    const Eigen::Matrix3d R = x.q_wb.toRotationMatrix();
    const double yaw = std::atan2(R(1, 0), R(0, 0));
    x.p_w.z() = z_min;
    x.v_w.setZero();
    x.omega_b.setZero();
    x.q_wb = Quaternion<double>(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
    (void)plant_->reset(x, plant_->time_s());
    on_ground_ = true;
  }

  CoatingWorldParams p_{};
  std::unique_ptr<Plant<double, Effects>> plant_;
  std::unique_ptr<LandmarkField<4096>> field_;
  std::unique_ptr<Stereo> stereo_;
  std::unique_ptr<Depth> depth_;
  std::unique_ptr<Depth::Cloud> cloud_;
  std::unique_ptr<Stereo::Frame> frame_;
  std::unique_ptr<JetDeposit> jet_;
  std::unique_ptr<BarDeposit> bar_;
  std::unique_ptr<ImuSimulator> imu_;
  Mocap<double> mocap_{};
  Random rng_{1};
  Random range_rng_{1};  // its own stream: fitting the sensor leaves the world's other draws as they were
  long k_ = 0, imu_div_ = 2, frame_index_ = 1, depth_index_ = 1, range_index_ = 1;
  double next_frame_s_ = 0.0, next_depth_s_ = 0.0, next_range_s_ = 0.0;
  double t_imu_s_ = 0.0, t_frame_s_ = 0.0, t_depth_s_ = 0.0, t_range_s_ = 0.0;
  double range_m_ = std::numeric_limits<double>::quiet_NaN();
  Eigen::Vector3d v_prev_imu_ = Eigen::Vector3d::Zero(), last_accel_w_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_ = Eigen::Vector3d::Zero(), accel_ = Eigen::Vector3d::Zero();
  DetectorBox box_{};
  bool depth_ok_ = false, cloud_ok_ = false, on_ground_ = true;
  double liquid0_m3_ = 0.0;
};

}  // namespace pvcoat::sim
