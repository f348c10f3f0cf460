// pvcoat/control/cascade.hpp — the paper's cascaded tracking controller
// (Sec. III "Control", Fig. 4): position -> attitude -> rate -> mixer ->
// thrust compensation -> rotor speeds, each stage at its own rate.
//
// Frames: world z up, body z up, q_wb body -> world; rotors numbered as
// model/quadrotor_params.hpp.
//
// Policies (picked at compile time, each with a "none" type and switched at
// run time for the paper's on/off experiments):
//   CompensationPolicy — aero/thrust_compensation.hpp: rotor_force_ratio(p_w,
//     q_wb, p_des_w, ratio&) -> Status; the mixer's rotor forces are multiplied
//     by ratio_i = F_comp_i / F_i (paper eq. (6)) before w_i = sqrt(F_i / k_f).
//     A policy that also has rotor_force_ratio_checked (detected) gets that
//     call instead: step() has checked the inputs already. None:
//     aero::NoCompensation.
//   MassPolicy — payload/mass_policy.hpp: Scalar mass_kg() const, the mass the
//     position loop uses (paper eq. (7)). None: payload::ConstantMass.
// One configuration path: configure(vehicle, config) hands the vehicle to every
// policy that can take it (detected, no registration): a compensation with
// set_vehicle(params) gets the airframe (aero::GroundEffectCompensation: rotor
// positions and radius), a mass policy with adopt_vehicle_mass(m) gets
// vehicle.mass_kg (payload::ConstantMass unless pinned to a mass of its own).
// So the default Cascade configured with a 2 kg vehicle flies on 2 kg, and
// the ground-effect compensation's rotors are the mixer's. What configure()
// cannot supply — the compensation's own rho — the policy reports as
// kNotInitialized until set; the step then runs uncompensated (below).
// Switched off, a slot behaves exactly as its none type (ratio 1, nominal mass),
// so the outputs are bit-identical to the cascade built with the none types.
// A policy that fails (non-kOk status, non-finite or non-positive value) is
// replaced for that step by its none behaviour; the step still succeeds and
// `compensation_status` / `mass_status` in the output say so. Compensation
// ratios are clamped to [min_force_ratio, max_force_ratio].
//
// Rates: step() is the rate loop (default 500 Hz); attitude and position run
// every n-th call (integer ratios, default 500 / 100 Hz; counted down in 32
// bits per stage, no division on the loop path); the position loop
// integrates over the time accumulated since its last run (the attitude law
// is static). Between position updates the collective
// thrust is refreshed at attitude rate by projecting the desired thrust vector
// on the current body z (Mellinger & Kumar 2011, eq. (6)). A flight stack with
// its own scheduler can call the stages directly (position(), attitude(),
// rate(), mixer()) or use any one controller class alone.
//
// Bad input — a non-finite state or setpoint, a non-unit-ish quaternion,
// dt <= 0 or anything outside the ranges below — returns the Status, leaves
// every stage's state (integrators, filters, rate counters) unchanged and
// writes the last valid output to `out`: the cascade HOLDS THE LAST VALID
// ROTOR-SPEED COMMAND. Before the first valid step that command is level hover
// at the nominal mass. A step either returns kOk with every intermediate
// (thrust, q_des, rate setpoint, torque, forces, speeds) finite, or a Status
// and the held command; a mixer failure is never turned into rotor speeds.
//
// Accepted ranges (kOutOfRange outside; kNonPositiveStep for dt <= 0 or NaN):
//   dt_s in [1e-5, 0.1] s. 1e-5 s (100 kHz) is above any IMU or ESC rate; below
//     it the rate derivative dw / dt of a 0.1 rad/s change is no longer
//     meaningful (and at 1e-310 s it is inf). 0.1 s is the slowest step at which
//     the rate loop (wn = 29 rad/s, rate_controller.hpp) is still stable.
//   |omega_b| <= 1e3 rad/s per axis (gyros saturate at 35-70 rad/s).
//   |p_w|, |p_ref| <= 1e5 m, |v_w|, |v_ref| <= 1e3 m/s, |a_ref| <= 1e3 m/s^2,
//     |yaw| <= 1e4 rad, |yaw rate| <= 1e3 rad/s (position_controller.hpp).
//   Vehicle parameters: QuadrotorParams::validate(); gains: the ranges stated
//     in the stage headers; configure() returns kInvalidParameter outside.
//   A mass policy's value outside [1e-3, 1e3] kg is replaced by the nominal
//     mass (mass_status kOutOfRange).
// Within these ranges every intermediate is finite by construction; the step
// still checks them before it commits, and on a non-finite one restores every
// stage and returns kOutOfRange with the held command.
// No heap allocation anywhere (fixed-size Eigen, no containers).
//
// What may change in flight and what needs the vehicle on the ground:
//   in flight, state kept: set_gains(position, attitude, rate) (validated as in
//     configure(); integrators, filters, held command and rate counters stay;
//     config() follows), and the runtime switches (compensation, mass
//     compensation, position integrator).
//   on the ground, state reset: configure() — vehicle parameters (mass,
//     geometry, inertia, k_f, k_m, rotor limits: the mixer, the rate loop's
//     inertia and the hover command follow from them), loop rates (the stage
//     dividers), position limits and the force-ratio range. configure() clears
//     every integrator and makes the held command level hover.
#pragma once

#include <cmath>
#include <cstdint>

#include "pvcoat/aero/thrust_compensation.hpp"
#include "pvcoat/allocation/mixer.hpp"
#include "pvcoat/control/attitude_controller.hpp"
#include "pvcoat/control/position_controller.hpp"
#include "pvcoat/control/rate_controller.hpp"
#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/model/quadrotor_params.hpp"
#include "pvcoat/model/quadrotor_state.hpp"
#include "pvcoat/payload/mass_policy.hpp"

namespace pvcoat::control {

template <typename Scalar>
struct CascadeConfig {
  PositionGains<Scalar> position_gains{};
  /// Thrust limits; by default (unset flag) derived from the vehicle
  /// (PositionLimits::for_vehicle) in configure().
  PositionLimits<Scalar> position_limits{};
  bool derive_thrust_limits_from_vehicle = true;
  AttitudeGains<Scalar> attitude_gains{};
  RateGains<Scalar> rate_gains{};
  /// Loop rates (Hz): the rate loop is step()'s call rate; the others must
  /// divide it (paper: high level on the companion computer, rate loop on the
  /// flight controller).
  Scalar position_rate_hz = Scalar(100);
  Scalar attitude_rate_hz = Scalar(500);
  Scalar rate_rate_hz = Scalar(500);
  /// Range the compensation ratio is clamped to. 0.5 is far below the paper's
  /// model at its clipping height (1 - 5.71 (0.1 / 1.08)^2 = 0.951, eq. (6)),
  /// so it only catches a broken policy.
  Scalar min_force_ratio = Scalar(0.5);
  Scalar max_force_ratio = Scalar(1);
};

/// Which stages ran in a step (bit flags).
enum CascadeStage : std::uint8_t {
  kStageRate = 1u << 0,
  kStageAttitude = 1u << 1,
  kStagePosition = 1u << 2,
};

template <typename Scalar>
struct CascadeOutput {
  Vector4<Scalar> omega_rad_s = Vector4<Scalar>::Zero();       // rotor speed commands
  Vector4<Scalar> force_n = Vector4<Scalar>::Zero();           // compensated rotor forces
  Vector4<Scalar> force_mixer_n = Vector4<Scalar>::Zero();     // before compensation
  Vector4<Scalar> force_ratio = Vector4<Scalar>::Ones();       // applied F_comp / F
  Scalar thrust_n = Scalar(0);                                 // collective demand
  Vector3<Scalar> torque_b = Vector3<Scalar>::Zero();          // torque demand
  Vector3<Scalar> omega_des_b = Vector3<Scalar>::Zero();       // rate setpoint
  Quaternion<Scalar> q_des_wb = Quaternion<Scalar>::Identity();
  Scalar mass_kg = Scalar(0);                                  // mass the position loop used
  std::uint8_t mixer_saturation = allocation::kSaturationNone;
  std::uint8_t position_saturation = kPositionSaturationNone;
  std::uint8_t stages = 0;                                     // CascadeStage bits
  Status compensation_status = Status::kOk;
  Status mass_status = Status::kOk;
};

template <typename Scalar, typename CompensationPolicy = aero::NoCompensation<Scalar>,
          typename MassPolicy = payload::ConstantMass<Scalar>>
class Cascade;

template <typename Scalar, typename CompensationPolicy, typename MassPolicy>
class Cascade {
  static_assert(aero::is_thrust_compensation_v<CompensationPolicy, Scalar>,
                "CompensationPolicy must provide Status rotor_force_ratio(const Vector3<S>& p_w, "
                "const Quaternion<S>& q_wb, const Vector3<S>& p_des_w, Vector4<S>& ratio) const");
  static_assert(payload::is_mass_policy_v<MassPolicy, Scalar>,
                "MassPolicy must provide Scalar mass_kg() const");

 public:
  using State = model::QuadrotorState<Scalar>;
  using Setpoint = PositionSetpoint<Scalar>;
  using Output = CascadeOutput<Scalar>;

  /// The paper's vehicle with the default configuration.
  Cascade() { configure(model::QuadrotorParams<Scalar>{}, CascadeConfig<Scalar>{}); }
  /// The paper's vehicle with these policies. A policy that refuses it (e.g.
  /// a compensation configured for another rotor radius) waits, unconfigured,
  /// for configure() with its own vehicle; the held command is hover meanwhile.
  Cascade(const CompensationPolicy& comp, const MassPolicy& mass) : comp_(comp), mass_(mass) {
    if (configure(model::QuadrotorParams<Scalar>{}, CascadeConfig<Scalar>{}) != Status::kOk) {
      reset();
    }
  }

  /// Adopts vehicle parameters and configuration (all validated first; on
  /// failure nothing changes). Gives the vehicle to the policies that take it
  /// (header comment). Resets every stage: hover at p.mass_kg, which is also
  /// the nominal mass used while mass compensation is off. Ground only; in
  /// flight use set_gains().
  Status configure(const model::QuadrotorParams<Scalar>& p, const CascadeConfig<Scalar>& c) {
    Status s = p.validate();
    if (s != Status::kOk) return s;
    PositionLimits<Scalar> lim = c.position_limits;
    if (c.derive_thrust_limits_from_vehicle) {
      const PositionLimits<Scalar> v = PositionLimits<Scalar>::for_vehicle(p);
      lim.min_thrust_n = v.min_thrust_n;
      lim.max_thrust_n = v.max_thrust_n;
    }
    std::uint32_t att_div = 1, pos_div = 1;
    s = divider(c.rate_rate_hz, c.attitude_rate_hz, att_div);
    if (s != Status::kOk) return s;
    s = divider(c.rate_rate_hz, c.position_rate_hz, pos_div);
    if (s != Status::kOk) return s;
    if (!is_finite(c.min_force_ratio) || !is_finite(c.max_force_ratio)) return Status::kNonFinite;
    if (!(c.min_force_ratio > Scalar(0)) || !(c.max_force_ratio >= c.min_force_ratio)) {
      return Status::kInvalidParameter;
    }
    // Validate everything on copies, then commit.
    PositionController<Scalar> pos;
    AttitudeController<Scalar> att;
    RateController<Scalar> rate;
    allocation::Mixer<Scalar> mixer;
    if ((s = pos.configure(c.position_gains, lim)) != Status::kOk) return s;
    if ((s = att.configure(c.attitude_gains)) != Status::kOk) return s;
    if ((s = rate.configure(c.rate_gains)) != Status::kOk) return s;
    if ((s = rate.set_inertia(p.inertia_kgm2)) != Status::kOk) return s;
    if ((s = mixer.configure(p)) != Status::kOk) return s;
    // The policies take the vehicle on copies too (header comment).
    CompensationPolicy comp = comp_;
    if constexpr (aero::has_vehicle_setter_v<CompensationPolicy, Scalar>) {
      if ((s = comp.set_vehicle(p)) != Status::kOk) return s;
    }
    MassPolicy mass = mass_;
    if constexpr (payload::has_vehicle_mass_v<MassPolicy, Scalar>) {
      if ((s = mass.adopt_vehicle_mass(p.mass_kg)) != Status::kOk) return s;
    }
    comp_ = comp;
    mass_ = mass;
    position_ = pos;
    attitude_ = att;
    rate_ = rate;
    mixer_ = mixer;
    config_ = c;
    config_.position_limits = lim;
    nominal_mass_kg_ = p.mass_kg;
    attitude_divider_ = att_div;
    position_divider_ = pos_div;
    reset();
    return Status::kOk;
  }

  /// New gains in flight: validated exactly as configure() validates them; on
  /// failure the Status and nothing changes. Integrators, filters, the held
  /// command and the rate counters are kept; config() reports the new gains.
  /// `position.integrator_enabled` is adopted too (it is the same switch as
  /// set_integrator_enabled). Limits, rates and the vehicle stay (configure()).
  Status set_gains(const PositionGains<Scalar>& position, const AttitudeGains<Scalar>& attitude,
                   const RateGains<Scalar>& rate) {
    PositionController<Scalar> pos = position_;
    AttitudeController<Scalar> att = attitude_;
    RateController<Scalar> rc = rate_;
    Status s;
    if ((s = pos.configure(position, position_.limits())) != Status::kOk) return s;
    if ((s = att.configure(attitude)) != Status::kOk) return s;
    if ((s = rc.configure(rate)) != Status::kOk) return s;
    position_ = pos;
    attitude_ = att;
    rate_ = rc;
    config_.position_gains = position;
    config_.attitude_gains = attitude;
    config_.rate_gains = rate;
    return Status::kOk;
  }

  /// Clears integrators, filters and rate counters; the held command becomes
  /// level hover at the nominal mass.
  void reset() {
    position_.reset(nominal_mass_kg_);
    attitude_.reset();
    rate_.reset();
    pos_cmd_ = position_.last_command();
    omega_des_b_.setZero();
    thrust_n_ = pos_cmd_.thrust_n;
    torque_b_.setZero();
    mixer_saturation_ = allocation::kSaturationNone;
    attitude_countdown_ = 0;
    position_countdown_ = 0;
    dt_since_position_ = Scalar(0);
    allocation::MixerOutput<Scalar> m;
    mixer_.mix(thrust_n_, torque_b_, m);  // hover at a validated mass: finite
    last_ = Output{};
    last_.omega_rad_s = m.omega_rad_s;
    last_.force_n = m.force_n;
    last_.force_mixer_n = m.force_n;
    last_.thrust_n = thrust_n_;
    last_.mass_kg = nominal_mass_kg_;
  }

  /// One rate-loop step: estimated state `x` (rotor_speed_rad_s is ignored),
  /// setpoint `sp`, time since the previous call `dt_s`. See the header comment
  /// for what happens on bad input.
  Status step(const State& x, const Setpoint& sp, Scalar dt_s, Output& out) {
    const Status st = check(x, sp, dt_s);
    if (st != Status::kOk) {
      out = last_;
      return st;
    }
    // Every stage as it was, to restore if an intermediate is not finite.
    const Snapshot saved = snapshot();
    // Built in place: a committed step writes every field, and a failed one
    // overwrites them all with the held output.
    Output& o = out;
    o.stages = kStageRate;
    Quaternion<Scalar> q_wb = x.q_wb;
    q_wb.normalize();
    const Scalar dt_pos = dt_since_position_ + dt_s;
    // A stage runs when its countdown is 0 (every divider-th committed step,
    // starting with the first).
    const bool run_att = attitude_countdown_ == 0;
    const bool run_pos = position_countdown_ == 0;

    o.mass_kg = last_.mass_kg;
    o.mass_status = last_.mass_status;
    if (run_pos) {
      o.mass_kg = current_mass(o.mass_status);
      // Inputs and mass are checked above: the stages skip their own checks.
      position_.update_checked(x, sp, o.mass_kg, dt_pos);
      pos_cmd_ = position_.last_command();
      dt_since_position_ = Scalar(0);
      o.stages |= kStagePosition;
    } else {
      dt_since_position_ = dt_pos;
    }
    if (run_att) {
      thrust_n_ = position_.collective_thrust_n(pos_cmd_.thrust_w, q_wb);
      // Yaw-rate feed-forward is about world z: in body axes R_wb^T e_z psi'.
      const Vector3<Scalar> ff_b =
          q_wb.conjugate() * Vector3<Scalar>(Scalar(0), Scalar(0), pos_cmd_.yaw_rate_rad_s);
      Quaternion<Scalar> q_e = q_wb.conjugate() * pos_cmd_.q_des_wb;
      q_e.normalize();
      attitude_.update_checked(q_e, ff_b);
      omega_des_b_ = attitude_.last_command();
      o.stages |= kStageAttitude;
    }
    unsigned sat_axes = RateController<Scalar>::kAxisNone;
    if (mixer_saturation_ & allocation::kSaturationRollPitch) {
      sat_axes |= RateController<Scalar>::kAxisX | RateController<Scalar>::kAxisY;
    }
    if (mixer_saturation_ & allocation::kSaturationYaw) sat_axes |= RateController<Scalar>::kAxisZ;
    rate_.update_checked(x.omega_b, omega_des_b_, dt_s, sat_axes);
    torque_b_ = rate_.last_command();

    // The 14 intermediates in one pass, as check() does for the inputs.
    const Scalar z =
        thrust_n_ * Scalar(0) + (torque_b_ * Scalar(0)).sum() + (omega_des_b_ * Scalar(0)).sum() +
        (pos_cmd_.q_des_wb.coeffs() * Scalar(0)).sum() + (pos_cmd_.thrust_w * Scalar(0)).sum();
    allocation::MixerOutput<Scalar> m;
    if (!exactly_equal(z, Scalar(0)) || mixer_.mix(thrust_n_, torque_b_, m) != Status::kOk) {
      restore(saved);
      out = last_;
      return Status::kOutOfRange;
    }
    mixer_saturation_ = m.saturation;

    // Paper eq. (6): F_comp_i = ratio_i F_i, then w_i = sqrt(F_comp_i / k_f).
    Vector4<Scalar> ratio = Vector4<Scalar>::Ones();
    o.compensation_status = Status::kOk;
    if (compensation_enabled_) {
      Vector4<Scalar> r = Vector4<Scalar>::Ones();
      Status cs;
      if constexpr (aero::has_checked_force_ratio_v<CompensationPolicy, Scalar>) {
        // check() covered p_w and sp.p_w, and q_wb is normalised.
        cs = comp_.rotor_force_ratio_checked(x.p_w, q_wb, sp.p_w, r);
      } else {
        cs = comp_.rotor_force_ratio(x.p_w, q_wb, sp.p_w, r);
      }
      if (cs != Status::kOk) {
        o.compensation_status = cs;
      } else if (!all_finite(r)) {
        o.compensation_status = Status::kNonFinite;
      } else {
        ratio = r.cwiseMax(config_.min_force_ratio).cwiseMin(config_.max_force_ratio);
      }
    }
    o.force_mixer_n = m.force_n;
    o.force_ratio = ratio;
    o.force_n = m.force_n.cwiseProduct(ratio);
    if (mixer_.speeds_from_forces(o.force_n, o.omega_rad_s) != Status::kOk) {
      restore(saved);
      out = last_;
      return Status::kOutOfRange;
    }
    o.thrust_n = thrust_n_;
    o.torque_b = torque_b_;
    o.omega_des_b = omega_des_b_;
    o.q_des_wb = pos_cmd_.q_des_wb;
    o.mixer_saturation = m.saturation;
    o.position_saturation = pos_cmd_.saturation;
    attitude_countdown_ = run_att ? attitude_divider_ - 1u : attitude_countdown_ - 1u;
    position_countdown_ = run_pos ? position_divider_ - 1u : position_countdown_ - 1u;
    last_ = o;
    return Status::kOk;
  }

  // --- runtime switches (the paper's on/off experiments) ---------------------
  void set_compensation_enabled(bool on) { compensation_enabled_ = on; }
  bool compensation_enabled() const { return compensation_enabled_; }
  void set_mass_compensation_enabled(bool on) { mass_enabled_ = on; }
  bool mass_compensation_enabled() const { return mass_enabled_; }
  void set_integrator_enabled(bool on) { position_.set_integrator_enabled(on); }

  // --- stages and policies ---------------------------------------------------
  PositionController<Scalar>& position() { return position_; }
  const PositionController<Scalar>& position() const { return position_; }
  AttitudeController<Scalar>& attitude() { return attitude_; }
  const AttitudeController<Scalar>& attitude() const { return attitude_; }
  RateController<Scalar>& rate() { return rate_; }
  const RateController<Scalar>& rate() const { return rate_; }
  const allocation::Mixer<Scalar>& mixer() const { return mixer_; }
  CompensationPolicy& compensation() { return comp_; }
  const CompensationPolicy& compensation() const { return comp_; }
  MassPolicy& mass_policy() { return mass_; }
  const MassPolicy& mass_policy() const { return mass_; }

  const CascadeConfig<Scalar>& config() const { return config_; }
  Scalar nominal_mass_kg() const { return nominal_mass_kg_; }
  const Output& last_output() const { return last_; }
  std::uint32_t attitude_divider() const { return attitude_divider_; }
  std::uint32_t position_divider() const { return position_divider_; }

 private:
  static Status divider(Scalar base_hz, Scalar hz, std::uint32_t& n) {
    if (!is_finite(base_hz) || !is_finite(hz)) return Status::kNonFinite;
    if (!(base_hz > Scalar(0)) || !(hz > Scalar(0)) || hz > base_hz) return Status::kInvalidParameter;
    const Scalar ratio = base_hz / hz;
    const Scalar r = std::round(ratio);
    if (std::abs(ratio - r) > Scalar(1e-4) * r || r > Scalar(1e6)) return Status::kInvalidParameter;
    n = static_cast<std::uint32_t>(r);
    return Status::kOk;
  }

  /// What step() may change, for restoring it when an intermediate is not
  /// finite: the stages' memories (their gains and limits stay as they are).
  struct Snapshot {
    typename PositionController<Scalar>::Memory position;
    typename AttitudeController<Scalar>::Memory attitude;
    typename RateController<Scalar>::Memory rate;
    PositionCommand<Scalar> pos_cmd;
    Vector3<Scalar> omega_des_b;
    Scalar thrust_n;
    Vector3<Scalar> torque_b;
    std::uint8_t mixer_saturation;
    Scalar dt_since_position;
  };
  Snapshot snapshot() const {
    return Snapshot{position_.memory(), attitude_.memory(), rate_.memory(),
                    pos_cmd_,           omega_des_b_,       thrust_n_,
                    torque_b_,          mixer_saturation_,  dt_since_position_};
  }
  void restore(const Snapshot& s) {
    position_.restore_memory(s.position);
    attitude_.restore_memory(s.attitude);
    rate_.restore_memory(s.rate);
    pos_cmd_ = s.pos_cmd;
    omega_des_b_ = s.omega_des_b;
    thrust_n_ = s.thrust_n;
    torque_b_ = s.torque_b;
    mixer_saturation_ = s.mixer_saturation;
    dt_since_position_ = s.dt_since_position;
  }

  static Status check(const State& x, const Setpoint& sp, Scalar dt_s) {
    using Pos = PositionController<Scalar>;
    using Rate = RateController<Scalar>;
    if (!is_finite(dt_s) || !(dt_s > Scalar(0))) return Status::kNonPositiveStep;
    // One pass over all 27 inputs: v * 0 is 0 for finite v and NaN for NaN or
    // +-Inf (IEEE 754), so the sum is 0 exactly when every input is finite.
    const Scalar z = (x.p_w * Scalar(0)).sum() + (x.v_w * Scalar(0)).sum() +
                     (x.q_wb.coeffs() * Scalar(0)).sum() + (x.omega_b * Scalar(0)).sum() +
                     (sp.p_w * Scalar(0)).sum() + (sp.v_w * Scalar(0)).sum() +
                     (sp.a_w * Scalar(0)).sum() + sp.yaw_rad * Scalar(0) +
                     sp.yaw_rate_rad_s * Scalar(0);
    if (!exactly_equal(z, Scalar(0))) return Status::kNonFinite;
    const Scalar n2 = x.q_wb.squaredNorm();
    if (!(n2 >= Scalar(0.25) && n2 <= Scalar(4))) return Status::kInvalidParameter;
    if (!within(dt_s, Rate::kMinDt, Rate::kMaxDt) || !all_within(x.omega_b, Rate::kMaxRate) ||
        !all_within(x.p_w, Pos::kMaxPosition) || !all_within(sp.p_w, Pos::kMaxPosition) ||
        !all_within(x.v_w, Pos::kMaxVelocity) || !all_within(sp.v_w, Pos::kMaxVelocity) ||
        !all_within(sp.a_w, Pos::kMaxAcceleration) || !within(sp.yaw_rad, Pos::kMaxYaw) ||
        !within(sp.yaw_rate_rad_s, Pos::kMaxYawRate)) {
      return Status::kOutOfRange;
    }
    return Status::kOk;
  }

  /// The mass for this position update: the policy's estimate when mass
  /// compensation is on and the estimate is usable, the nominal mass otherwise.
  Scalar current_mass(Status& status) const {
    status = Status::kOk;
    if (!mass_enabled_) return nominal_mass_kg_;
    const Scalar m = mass_.mass_kg();
    if (!is_finite(m)) {
      status = Status::kNonFinite;
      return nominal_mass_kg_;
    }
    if (!(m > Scalar(0))) {
      status = Status::kInvalidParameter;
      return nominal_mass_kg_;
    }
    if (!within(m, PositionController<Scalar>::kMinMass, PositionController<Scalar>::kMaxMass)) {
      status = Status::kOutOfRange;
      return nominal_mass_kg_;
    }
    return m;
  }

  CompensationPolicy comp_{};
  MassPolicy mass_{};
  bool compensation_enabled_ = true;
  bool mass_enabled_ = true;

  PositionController<Scalar> position_{};
  AttitudeController<Scalar> attitude_{};
  RateController<Scalar> rate_{};
  allocation::Mixer<Scalar> mixer_{};
  CascadeConfig<Scalar> config_{};
  Scalar nominal_mass_kg_ = Scalar(1.56);
  std::uint32_t attitude_divider_ = 1;
  std::uint32_t position_divider_ = 5;

  PositionCommand<Scalar> pos_cmd_{};
  Vector3<Scalar> omega_des_b_ = Vector3<Scalar>::Zero();
  Scalar thrust_n_ = Scalar(0);
  Vector3<Scalar> torque_b_ = Vector3<Scalar>::Zero();
  std::uint8_t mixer_saturation_ = allocation::kSaturationNone;
  std::uint32_t attitude_countdown_ = 0;  // steps until the attitude stage runs
  std::uint32_t position_countdown_ = 0;  // steps until the position stage runs
  Scalar dt_since_position_ = Scalar(0);
  Output last_{};
};

}  // namespace pvcoat::control
