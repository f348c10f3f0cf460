// pvcoat/mission/coating_mission.hpp — the flight side of the coating system
// in one place: the paper's block diagram (Fig. 2, Sec. III) as one object a
// flight stack calls at its control rate.
//
//   navigation estimate -> stage manager -> setpoint (take-off, search hover,
//   coverage path over the ESTIMATED panel, return, land) -> cascade (with
//   ground-effect compensation over the estimated panel and the mass
//   estimator as its mass) -> rotor speeds; valve command -> mass estimator
//   and valve driver; depth detections -> panel estimate -> stage manager.
//
// Policies:
//   Navigation    — mission/navigation.hpp: Status estimate(NavigationEstimate&) const.
//                   MsckfNavigation (VIO) or ExternalNavigation (hand-fed).
//   MassEstimator — a cascade MassPolicy (payload/mass_policy.hpp) that also has
//                   Status command_valve(double t_s, bool open), bool empty() const
//                   and either Status update(double t_s) (constant-flow, blowdown)
//                   or Status update(double t_s, const ThrustMeasurement&) plus
//                   Status predict(double t_s) (thrust-corrected). For
//                   liquid-aware sweeps (options.liquid_aware) it also has
//                   const payload::BlowdownModel<Scalar>& model() const and
//                   Scalar remaining_liquid_m3() const (blowdown and
//                   thrust-corrected do), and optionally Scalar flow_scale()
//                   const (the thrust-corrected estimator's flow error).
// The caller owns the sensors: it feeds its Navigation (navigation()),
// calls detect() with depth frames and the detector's box, observe_depth()
// with depth frames while flying the plan and, when the vehicle has a
// downward rangefinder, observe_range() with its readings; step() runs
// everything else. Nothing here
// knows whether the world is simulated (tests drive it with hand-fed states).
//
// Sorties: one job is the panel's sweeps [coverage.first_sweep,
// first_sweep + sweep_limit) (to the last sweep without a limit), flown in
// as many sorties as the tank needs. The mission keeps resume_sweep(), the
// first sweep of the job not yet sprayed: a sweep counts once the path clock
// has passed the end of its last valve window while coating (keyed to the
// estimate: and the valve has closed for it), so a sortie cut short (tank
// empty, abort, a timeout, the estimator's fault) resumes at the sweep it
// cut. A liquid-aware plan flies the sweeps one load feeds
// (kFitTank: planning/liquid_budget.hpp) and returns. Between sorties, on
// the ground in Idle, the caller refills the tank (refill(t_s, liquid_m3):
// the step clock, m^3; it resets the mass estimator's tank) and gives the
// next start command: the
// vehicle takes off, keeps the panel estimate of the first sortie (Search
// lasts one step: the estimate has converged), plans over the panel the
// first sortie planned over from resume_sweep() with what the tank holds
// now (so the sweep lines continue the first sortie's), coats, returns and
// lands. A start without a refill flies what the tank still feeds (a path
// failure and a return when it feeds no sweep). Once panel_done(), a start
// command is ignored (the mission stays Idle, motors off); reset() or
// configure() begins a new job. The navigation frame must be the same in
// every sortie of a job (do not re-initialise the VIO between them): the
// kept panel estimate is in it.
//
// Frames: the navigation frame (mission/navigation.hpp), z up; `home` is the
// estimated position at each sortie's start command. The depth camera's
// optical frame in the body is R_bc, p_bc.
//
// Clock: t_s is double seconds on the caller's clock (may be Unix time). The
// mission's clocks are double for every Scalar: the mass estimator and the
// stage manager get time since the first step, the path is sampled at its
// own double clock since the plan (converted to Scalar only to sample a
// path of bounded length).
//
// Timing: step() at the cascade's rate-loop rate (500 Hz by default, one
// call per IMU sample); detect() at the detector's rate (2 Hz in the paper)
// and only while searching; observe_depth() at the depth camera's rate
// (reads at most kSurfaceDepthPoints pixels) and observe_range() at the
// rangefinder's rate (tens of Hz). No heap
// allocation; the object is large (the panel estimator's point buffer and
// the coverage path), keep it in static storage or allocate it once at
// start-up.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>

#include "pvcoat/aero/ground_effect_compensation.hpp"
#include "pvcoat/control/cascade.hpp"
#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/estimation/external_force_observer.hpp"
#include "pvcoat/geometry/panel.hpp"
#include "pvcoat/mission/navigation.hpp"
#include "pvcoat/mission/stage_manager.hpp"
#include "pvcoat/payload/thrust_corrected_mass_estimator.hpp"
#include "pvcoat/perception/panel_estimator.hpp"
#include "pvcoat/planning/cascade_setpoint.hpp"
#include "pvcoat/planning/coverage_path.hpp"
#include "pvcoat/planning/liquid_budget.hpp"
#include "pvcoat/planning/trapezoidal_profile.hpp"

namespace pvcoat::mission {

/// Most depth pixels observe_depth reads from one frame (evenly strided).
inline constexpr int kSurfaceDepthPoints = 1024;

/// What opens the valve while coating (CoatingMissionOptions::valve_trigger).
enum class ValveTrigger : std::uint8_t {
  kPlanTime,           // the path's valve windows by path time (the planned schedule)
  kEstimatedPosition,  // the estimated position along the sweep being flown
};

template <typename Scalar>
struct CoatingMissionOptions {
  StageManagerOptions<Scalar> stages{};
  planning::CoverageOptions<Scalar> coverage{};
  control::CascadeConfig<Scalar> cascade{};
  /// rho and rotor radius from the user's calibration (aero::fit_rho); the
  /// vehicle's rotor positions are taken from the vehicle in configure().
  aero::GroundEffectCompensationParams<Scalar> compensation{};
  perception::PanelEstimatorConfig<Scalar> perception{};
  /// Sweep speeds that follow the tank's predicted flow for a constant film
  /// (planning/liquid_budget.hpp), from the mass estimator's blowdown model
  /// and liquid when the path is planned. Under kTargetFilm a plan the tank
  /// cannot feed is refused (path_failed -> Return); under kFitTank the film
  /// is thinned to fit, and if even that cannot feed every sweep, the fed
  /// ones are flown and the rest after a refill (header: Sorties). Off:
  /// every sweep at coverage.sweep_speed_m_s.
  bool liquid_aware = false;
  planning::ApplicationOptions<Scalar> application{};
  /// kPlanTime opens the valve in the path's windows, wherever the vehicle
  /// is. kEstimatedPosition keys it to the navigation estimate: open while
  /// the estimate, predicted coverage.open_lead_s (opening) or close_lead_s
  /// (closing) ahead at its speed along the sweep, lies over the panel's part
  /// of the sweep line last entered by the path, and within one sweep spacing
  /// of that line. A vehicle that lags its setpoint (wind, no position
  /// integrator: paper E4's 29 cm along the sweeps) then sprays the panel
  /// where it is instead of the plan's time-shifted stretch.
  ValveTrigger valve_trigger = ValveTrigger::kPlanTime;
  bool ground_effect_compensation = true;
  bool mass_compensation = true;
  bool position_integrator = true;
  /// The outside force on the vehicle (wind) read from the flight data
  /// (estimation/external_force_observer.hpp) runs whenever airborne; with
  /// force_feedforward its estimate enters the position loop as the
  /// acceleration feed-forward -f / m, at most force_feedforward_limit_m_s2,
  /// so a gust is met when the accelerometer feels it instead of when the
  /// position error has grown (the integrator alone acts an order slower:
  /// control/position_controller.hpp, Ki / Kp). Off: the paper's controller.
  bool force_feedforward = false;
  estimation::ExternalForceObserverOptions<Scalar> force_observer{};
  Scalar force_feedforward_limit_m_s2 = Scalar(2);
  /// Where to hover while the detector looks for the panel (navigation frame,
  /// m): above where the site plan puts the panel, high enough for the depth
  /// camera to see all of it.
  Vector3<Scalar> search_point_w = Vector3<Scalar>(Scalar(0), Scalar(0), Scalar(2.5));
  /// After reaching the search point the vehicle climbs this far at
  /// search_climb_speed_m_s while it searches: a panel that the site plan
  /// placed off the view's centre comes into the widening view.
  Scalar search_climb_m = Scalar(1.5);
  Scalar search_climb_speed_m_s = Scalar(0.1);
  Scalar transit_speed_m_s = Scalar(0.5);
  Scalar vertical_speed_m_s = Scalar(0.3);
  Scalar max_accel_m_s2 = Scalar(0.8);
  /// Return transit height above home (m); the return climbs to it first.
  Scalar return_height_m = Scalar(1.5);
  /// Landing and abort: the setpoint descends at vertical_speed_m_s to this
  /// far below home, so that it keeps moving down through touchdown. A
  /// position loop without integrator whose thrust offset (mass compensation
  /// off, a lighter vehicle after spraying) holds it centimetres above a
  /// fixed target would otherwise never touch down.
  Scalar land_below_home_m = Scalar(1.0);
  /// Detections are used only when the vehicle is this slow (motion blur and
  /// the pose's latency make a moving view worse than none).
  Scalar detection_max_speed_m_s = Scalar(0.25);
  /// An estimate older than this (s) at step time counts as unhealthy.
  Scalar max_estimate_age_s = Scalar(0.05);
  /// Depth camera optical frame (z along the view) in the body frame.
  Matrix3<Scalar> R_bc = (Matrix3<Scalar>() << Scalar(1), Scalar(0), Scalar(0), Scalar(0), Scalar(-1),
                          Scalar(0), Scalar(0), Scalar(0), Scalar(-1))
                             .finished();
  Vector3<Scalar> p_bc = Vector3<Scalar>(Scalar(0.05), Scalar(0), Scalar(-0.04));
  /// Surface tracking (observe_range, observe_depth): the plan is fixed in
  /// the navigation frame when it is made, but a VIO frame drifts by
  /// centimetres while the vehicle descends and coats, and the panel estimate
  /// drifts with the frame it was made in. A downward rangefinder (beam along
  /// the body's -z from rangefinder_p_b) or the depth camera measures the
  /// height over the panel now; the mission
  /// moves the plan and the compensator's panel vertically by the filtered
  /// difference (terrain following, as a rangefinder-aided altitude hold).
  /// Readings whose beam would meet the planned panel closer than
  /// surface_edge_margin_m to an edge, or that differ from the prediction by
  /// more than surface_gate_m (the ground beside the panel, a reflection),
  /// are refused; the shift is a first-order filter with time constant
  /// surface_tau_s, at most surface_offset_limit_m either way.
  Vector3<Scalar> rangefinder_p_b = Vector3<Scalar>(Scalar(-0.05), Scalar(0), Scalar(-0.04));
  Scalar surface_tau_s = Scalar(1);
  Scalar surface_gate_m = Scalar(0.1);
  Scalar surface_offset_limit_m = Scalar(0.15);
  Scalar surface_edge_margin_m = Scalar(0.05);
  /// Surface tracking from depth frames (observe_depth): the fewest points
  /// over the planned panel, inside the gate, that a frame must give.
  int surface_depth_min_points = 50;
  /// Edge tracking (observe_range, while coating): at both ends of every
  /// sweep the beam crosses an edge of the panel that runs across the
  /// sweeps. A reading on the panel (within surface_gate_m of the
  /// prediction) next to one past it (longer by more than the gate: the
  /// ground below) puts that edge between their beam hits, in the navigation
  /// frame now. The plan, the valve windows and the compensator's panel move
  /// along the sweeps (the path's sweep_axis_w) by edge_gain times each
  /// crossing's difference from the moved plan's edge; crossings farther
  /// than edge_gate_m from it are refused; the shift is at most
  /// surface_offset_limit_m either way. This is the VIO frame's drift along
  /// the sweeps, which a valve keyed to the estimate would lay on the panel
  /// as a bare strip at one end and overspray at the other.
  bool edge_tracking = true;
  Scalar edge_gain = Scalar(0.5);
  Scalar edge_gate_m = Scalar(0.15);

  Status validate() const {
    Status s = stages.validate();
    if (s != Status::kOk) return s;
    if ((s = coverage.validate()) != Status::kOk) return s;
    if ((s = compensation.validate()) != Status::kOk) return s;
    if ((s = perception.validate()) != Status::kOk) return s;
    if (liquid_aware && (s = application.validate()) != Status::kOk) return s;
    if ((s = force_observer.validate()) != Status::kOk) return s;
    if (valve_trigger != ValveTrigger::kPlanTime && valve_trigger != ValveTrigger::kEstimatedPosition) {
      return Status::kInvalidParameter;
    }
    const Scalar v[] = {transit_speed_m_s, vertical_speed_m_s, max_accel_m_s2, return_height_m,
                        land_below_home_m, detection_max_speed_m_s, max_estimate_age_s,
                        search_climb_m, search_climb_speed_m_s, force_feedforward_limit_m_s2,
                        surface_tau_s, surface_gate_m, surface_offset_limit_m, surface_edge_margin_m,
                        edge_gain, edge_gate_m};
    for (Scalar x : v) {
      if (!is_finite(x)) return Status::kNonFinite;
    }
    if (!all_finite(search_point_w) || !all_finite(R_bc) || !all_finite(p_bc) || !all_finite(rangefinder_p_b)) {
      return Status::kNonFinite;
    }
    if (!within(transit_speed_m_s, Scalar(1e-3), Scalar(20)) ||
        !within(vertical_speed_m_s, Scalar(1e-3), Scalar(10)) ||
        !within(max_accel_m_s2, Scalar(1e-2), Scalar(20)) || !within(return_height_m, Scalar(0), Scalar(1e3)) ||
        !within(land_below_home_m, Scalar(0), Scalar(10)) || !(detection_max_speed_m_s > Scalar(0)) ||
        !(max_estimate_age_s > Scalar(0)) || !all_within(search_point_w, Scalar(1e5)) ||
        !within(search_climb_m, Scalar(0), Scalar(100)) ||
        !within(search_climb_speed_m_s, Scalar(1e-3), Scalar(10)) ||
        !within(force_feedforward_limit_m_s2, Scalar(0), Scalar(20)) ||
        !within(surface_tau_s, Scalar(1e-2), Scalar(100)) || !within(surface_gate_m, Scalar(1e-3), Scalar(10)) ||
        !within(surface_offset_limit_m, Scalar(0), Scalar(10)) ||
        !within(surface_edge_margin_m, Scalar(0), Scalar(10)) || !all_within(rangefinder_p_b, Scalar(10)) ||
        !(surface_depth_min_points >= 1 && surface_depth_min_points <= kSurfaceDepthPoints) ||
        !within(edge_gain, Scalar(0), Scalar(1)) || !within(edge_gate_m, Scalar(1e-3), Scalar(10))) {
      return Status::kInvalidParameter;
    }
    const Matrix3<Scalar> e = R_bc.transpose() * R_bc - Matrix3<Scalar>::Identity();
    if (!(e.cwiseAbs().maxCoeff() <= ScalarTraits<Scalar>::kUnitNormBand) || !(R_bc.determinant() > Scalar(0))) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

/// Operator commands for one step (edge or level: the stage manager acts on
/// them while they are true).
struct MissionCommands {
  bool start = false;
  bool hold = false;
  bool resume = false;
  bool abort = false;
};

template <typename Scalar>
struct MissionOutput {
  StageOutput<Scalar> stage{};
  bool armed = false;                                       // false: motors off (on the ground)
  Vector4<Scalar> omega_rad_s = Vector4<Scalar>::Zero();    // rotor speed commands
  bool valve_open = false;                                  // valve driver command
  control::PositionSetpoint<Scalar> setpoint{};
  control::CascadeOutput<Scalar> cascade{};
  Status cascade_status = Status::kOk;
  bool estimate_healthy = false;
  /// Seconds along the coverage path (paused while holding); -1 before a plan.
  double path_time_s = -1.0;
  /// Estimated outside force (N, world; options.force_observer) and the
  /// acceleration fed forward for it (m/s^2, zero without force_feedforward);
  /// `setpoint` is the plan's, without it.
  Vector3<Scalar> force_ext_w = Vector3<Scalar>::Zero();
  Vector3<Scalar> force_feedforward_m_s2 = Vector3<Scalar>::Zero();
  /// Vertical shift (m, up) of the plan and the compensator's panel from
  /// surface tracking (observe_range); included in `setpoint`.
  Scalar surface_offset_m = Scalar(0);
  /// Shift (m) of the plan and the compensator's panel along the sweeps (the
  /// path's sweep_axis_w) from edge tracking; included in `setpoint`.
  Scalar along_track_offset_m = Scalar(0);
};

namespace detail {
template <typename M, typename Scalar, typename = void>
struct has_thrust_update : std::false_type {};
template <typename M, typename Scalar>
struct has_thrust_update<M, Scalar,
                         std::void_t<decltype(std::declval<M&>().update(
                                         std::declval<double>(), std::declval<const payload::ThrustMeasurement<Scalar>&>())),
                                     decltype(std::declval<M&>().predict(std::declval<double>()))>>
    : std::true_type {};
template <typename M, typename Scalar, typename = void>
struct is_mission_mass_estimator : std::false_type {};
template <typename M, typename Scalar>
struct is_mission_mass_estimator<
    M, Scalar,
    std::enable_if_t<std::is_same_v<decltype(std::declval<M&>().command_valve(std::declval<double>(), true)), Status> &&
                     std::is_same_v<decltype(std::declval<const M&>().empty()), bool> &&
                     payload::is_mass_policy_v<M, Scalar>>> : std::true_type {};

template <typename M, typename Scalar, typename = void>
struct has_liquid_model : std::false_type {};
template <typename M, typename Scalar>
struct has_liquid_model<
    M, Scalar,
    std::enable_if_t<std::is_same_v<decltype(std::declval<const M&>().model()), const payload::BlowdownModel<Scalar>&> &&
                     std::is_same_v<decltype(std::declval<const M&>().remaining_liquid_m3()), Scalar>>>
    : std::true_type {};
template <typename M, typename Scalar, typename = void>
struct has_refill : std::false_type {};
template <typename M, typename Scalar>
struct has_refill<M, Scalar,
                  std::enable_if_t<std::is_same_v<decltype(std::declval<M&>().refill(std::declval<double>(),
                                                                                     std::declval<Scalar>())),
                                                  Status>>> : std::true_type {};
template <typename M, typename Scalar, typename = void>
struct has_flow_scale : std::false_type {};
template <typename M, typename Scalar>
struct has_flow_scale<M, Scalar,
                      std::enable_if_t<std::is_same_v<decltype(std::declval<const M&>().flow_scale()), Scalar>>>
    : std::true_type {};

/// Straight rest-to-rest moves, up to two in a row (climb, then transit).
template <typename Scalar>
struct MoveQueue {
  struct Move {
    Vector3<Scalar> from = Vector3<Scalar>::Zero(), dir = Vector3<Scalar>::UnitZ();
    planning::TrapezoidalProfile<Scalar> profile{};
  };
  Move moves[2];
  int n = 0;
  double t_s = 0.0;  // time since the first move started
  Vector3<Scalar> end = Vector3<Scalar>::Zero();

  void hold(const Vector3<Scalar>& p) {
    n = 0;
    t_s = 0.0;
    end = p;
  }
  /// Appends a move from the current end to `to`; a zero-length move is skipped.
  Status add(const Vector3<Scalar>& to, Scalar v_max, Scalar a_max) {
    const Vector3<Scalar> d = to - end;
    const Scalar L = d.norm();
    if (!(L > Scalar(1e-6))) return Status::kOk;
    if (n >= 2) return Status::kCapacityFull;
    Move m;
    m.from = end;
    m.dir = d / L;
    const Status s = m.profile.plan(L, v_max, a_max);
    if (s != Status::kOk) return s;
    moves[n++] = m;
    end = to;
    return Status::kOk;
  }
  control::PositionSetpoint<Scalar> sample(Scalar yaw) const {
    control::PositionSetpoint<Scalar> sp;
    sp.p_w = end;
    sp.yaw_rad = yaw;
    double t = t_s;
    for (int i = 0; i < n; ++i) {
      const Move& m = moves[i];
      if (t < double(m.profile.duration_s)) {
        Scalar s, sd, sdd;
        m.profile.sample(Scalar(t), s, sd, sdd);
        sp.p_w = m.from + s * m.dir;
        sp.v_w = sd * m.dir;
        sp.a_w = sdd * m.dir;
        return sp;
      }
      t -= double(m.profile.duration_s);
    }
    return sp;
  }
};
}  // namespace detail

template <typename Scalar, typename Navigation, typename MassEstimator,
          int MaxPoints = 4096, int MaxLegs = 256>
class CoatingMission {
  static_assert(is_navigation_v<Navigation, Scalar>,
                "Navigation must provide Status estimate(NavigationEstimate<Scalar>&) const");
  static_assert(detail::is_mission_mass_estimator<MassEstimator, Scalar>::value,
                "MassEstimator must provide Scalar mass_kg() const, Status command_valve(double, bool) "
                "and bool empty() const");

 public:
  using Panel = geometry::Panel<Scalar>;
  using Compensation = aero::GroundEffectCompensation<Panel>;
  using Cascade = control::Cascade<Scalar, Compensation, MassEstimator>;
  using Path = planning::CoveragePath<Scalar, MaxLegs>;
  using PanelEstimator = perception::PanelEstimator<Scalar, MaxPoints>;
  using Options = CoatingMissionOptions<Scalar>;
  using Output = MissionOutput<Scalar>;
  using LiquidPlan = planning::LiquidPlan<Scalar, MaxLegs>;

  CoatingMission(const Navigation& nav, const MassEstimator& mass, std::uint64_t seed = 1)
      : nav_(nav), cascade_(Compensation(Panel{}), mass), perception_(seed) {}

  /// Validates everything, then adopts it; back to Idle on the ground. On
  /// failure nothing changes; kInvalidParameter for liquid_aware with a mass
  /// estimator that has no blowdown model.
  Status configure(const model::QuadrotorParams<Scalar>& vehicle, const Options& o) {
    Status s = o.validate();
    if (s != Status::kOk) return s;
    if (o.liquid_aware && !detail::has_liquid_model<MassEstimator, Scalar>::value) return Status::kInvalidParameter;
    if ((s = vehicle.validate()) != Status::kOk) return s;
    StageManager<Scalar> stages;
    if ((s = stages.configure(o.stages)) != Status::kOk) return s;
    Compensation comp(Panel{});
    if ((s = comp.configure(o.compensation)) != Status::kOk) return s;
    if ((s = comp.set_vehicle(vehicle)) != Status::kOk) return s;
    Cascade cascade(comp, cascade_.mass_policy());
    if ((s = cascade.configure(vehicle, o.cascade)) != Status::kOk) return s;
    if ((s = perception_.configure(o.perception)) != Status::kOk) return s;
    if ((s = force_obs_.configure(o.force_observer)) != Status::kOk) return s;
    cascade_ = cascade;
    stages_ = stages;
    opt_ = o;
    vehicle_ = vehicle;
    configured_ = true;
    reset();
    return Status::kOk;
  }

  /// Back to Idle on the ground: no panel, no path, valve closed, a new job
  /// from coverage.first_sweep.
  void reset() {
    stages_.reset();
    cascade_.reset();
    cascade_.set_compensation_enabled(false);
    cascade_.set_mass_compensation_enabled(opt_.mass_compensation);
    cascade_.set_integrator_enabled(opt_.position_integrator);
    force_obs_.reset();
    perception_.reset();
    path_failed_ = false;
    planned_ = false;
    surface_dz_ = surface_du_ = Scalar(0);
    range_t_s_ = depth_t_s_ = edge_t_s_ = -1.0;
    sweep_leg_ = valve_leg_ = -1;
    liquid_status_ = Status::kNotInitialized;
    resume_sweep_ = opt_.coverage.first_sweep;
    sweeps_total_ = 0;
    job_end_ = 0;
    sweeps_done_ = 0;
    path_time_s_ = -1.0;
    moves_.hold(Vector3<Scalar>::Zero());
    valve_ = false;
    started_ = false;
    t_prev_s_ = 0.0;
    t0_s_ = 0.0;
    last_ = Output{};
    has_estimate_ = false;
  }

  /// One control step at time t_s (double s). Reads the navigation estimate,
  /// runs the stage manager, the setpoint, the cascade, the valve and the mass
  /// estimator. kNotInitialized before configure(); kNonFinite / kOutOfOrder
  /// for a bad or repeated time (nothing changes, `out` = the last output).
  /// A cascade failure is not a mission failure: out.cascade_status says so
  /// and the cascade's held command is flown.
  Status step(double t_s, const MissionCommands& cmd, Output& out) {
    if (!configured_) {
      out = last_;
      return Status::kNotInitialized;
    }
    if (!is_finite(t_s)) {
      out = last_;
      return Status::kNonFinite;
    }
    if (started_ && !(t_s > t_prev_s_)) {
      out = last_;
      return Status::kOutOfOrder;
    }
    if (!started_) t0_s_ = t_s;
    // Clocks in double for every Scalar: a float clock summing 2 ms steps
    // runs 0.7 % fast between 512 and 1024 s. dt enters the loops in Scalar.
    const double dt_s = started_ ? t_s - t_prev_s_ : 1.0 / double(opt_.cascade.rate_rate_hz);
    const Scalar dt = Scalar(dt_s);
    const double t_run = t_s - t0_s_;

    // Navigation: the newest valid estimate; unhealthy when missing or stale.
    NavigationEstimate<Scalar> e;
    bool healthy = false;
    if (nav_.estimate(e) == Status::kOk && e.valid()) {
      est_ = e;
      has_estimate_ = true;
      healthy = e.healthy && t_s - e.t_s <= double(opt_.max_estimate_age_s);
    }
    if (!has_estimate_) {
      // Nothing to fly on: stay on the ground, motors off.
      started_ = true;
      t_prev_s_ = t_s;
      last_ = Output{};
      out = last_;
      return Status::kOk;
    }

    // Stage manager.
    StageInputs<Scalar> in;
    in.t_s = t_run;
    in.p_w = est_.p_w;
    in.v_w = est_.v_w;
    in.estimator_healthy = healthy;
    in.panel_available = perception_.fusion().has_estimate();
    in.panel_converged = perception_.converged();
    in.path_failed = path_failed_;
    in.approach_finished = path_time_s_ >= 0.0 && path_.valid() && path_time_s_ >= double(path_.approach_end_s());
    in.path_finished = path_time_s_ >= 0.0 && path_.valid() && path_time_s_ >= double(path_.duration_s());
    in.tank_empty = cascade_.mass_policy().empty();
    // Nothing left of the job: the plan must not be flown again.
    in.start_command = cmd.start && !panel_done();
    in.hold_command = cmd.hold;
    in.resume_command = cmd.resume;
    in.abort_command = cmd.abort;
    StageOutput<Scalar> so;
    const Status ss = stages_.step(in, so);
    if (ss != Status::kOk) {
      out = last_;
      return ss;
    }
    started_ = true;
    t_prev_s_ = t_s;
    if (so.changed) enter(so);

    Output o;
    o.stage = so;
    o.estimate_healthy = healthy;
    const Scalar yaw = opt_.coverage.yaw_rad;

    // Setpoint.
    control::PositionSetpoint<Scalar> sp;
    if (so.follow_path && path_time_s_ >= 0.0) {
      path_time_s_ += dt_s;
      planning::CoverageSample<Scalar> smp;
      if (path_.sample(Scalar(path_time_s_), smp) == Status::kOk) {
        sp = planning::to_position_setpoint(smp);
        sp.p_w.z() += surface_dz_;
        sp.p_w += surface_du_ * path_.sweep_axis_w();
        if (smp.kind == planning::LegKind::kSweep) sweep_leg_ = smp.leg;
      } else {
        sp = last_.setpoint;
      }
    } else {
      if (so.stage != Stage::kHold) moves_.t_s += dt_s;
      sp = moves_.sample(yaw);
    }
    o.setpoint = sp;
    o.path_time_s = path_time_s_;
    o.surface_offset_m = surface_dz_;
    o.along_track_offset_m = surface_du_;

    // Valve: open only while coating, inside a sweep's valve window by path
    // time or over the panel's part of the sweep by the estimate.
    const bool valve = so.stage == Stage::kCoat && path_time_s_ >= 0.0 &&
                       (opt_.valve_trigger == ValveTrigger::kPlanTime ? path_.valve_open(Scalar(path_time_s_))
                                                                      : valve_at_estimate());
    if (valve != valve_) {
      (void)cascade_.mass_policy().command_valve(t_run, valve);
      valve_ = valve;
    }
    o.valve_open = valve_;
    if (so.stage == Stage::kCoat && path_time_s_ >= 0.0) count_completed_sweeps();

    // Cascade (motors off on the ground in Idle).
    if (so.stage == Stage::kIdle) {
      o.armed = false;
      o.omega_rad_s.setZero();
      feed_mass(t_run, false, Scalar(1));
      force_obs_.reset();
    } else {
      model::QuadrotorState<Scalar> x;
      x.p_w = est_.p_w;
      x.v_w = est_.v_w;
      x.q_wb = est_.q_wb;
      x.omega_b = est_.omega_b;
      // The compensator's belief of T_out / T_in over the panel, once per
      // step: both the mass estimator and the force observer read thrust.
      const Scalar ge = believed_ge_ratio(last_.cascade.force_n);
      feed_mass(t_run, airborne_for_mass(so.stage), ge);
      feed_force(dt, ge, o);
      sp.a_w += o.force_feedforward_m_s2;
      typename Cascade::Output co;
      o.cascade_status = cascade_.step(x, sp, dt, co);
      o.cascade = co;
      o.armed = true;
      o.omega_rad_s = co.omega_rad_s;
    }
    last_ = o;
    out = o;
    return Status::kOk;
  }

  /// One detector output: organised depth cloud in the camera's optical frame
  /// and the detector's box. Used only while searching, with a healthy
  /// estimate, slower than detection_max_speed_m_s: kNotInitialized
  /// otherwise (and nothing changes). The camera pose in the navigation frame
  /// comes from the current ESTIMATE, so estimation error enters the panel
  /// estimate as on the real vehicle. Returns the panel estimator's Status
  /// (report has the details).
  Status detect(const Vector3<Scalar>* organised, int width, int height, const perception::PixelBox& box,
                perception::DetectionReport<Scalar>& report) {
    if (!configured_ || !has_estimate_ || stages_.stage() != Stage::kSearch || !last_.estimate_healthy) {
      return Status::kNotInitialized;
    }
    if (!(est_.v_w.norm() <= opt_.detection_max_speed_m_s)) return Status::kNotInitialized;
    return perception_.update(organised, width, height, box, camera_pose_w(), report);
  }

  /// One downward rangefinder reading taken at t_s (the step clock, double
  /// s): range_m along the body's -z axis from options.rangefinder_p_b.
  /// Used while flying the plan (Approach, Coat) with a healthy estimate:
  /// the beam from the estimated pose against the planned panel (shifted by
  /// the current offset) predicts the range; the difference, as a vertical
  /// shift of the plane, updates the offset (options: surface tracking).
  /// kNonFinite for NaN/Inf (a dropout: do not pass it), kInvalidParameter
  /// for a range <= 0, kOutOfOrder for a time not after the last reading
  /// used, kNotInitialized outside Approach/Coat or without a plan, kOutOfRange
  /// when the beam is more than 60 deg off the panel's normal, would meet it
  /// within surface_edge_margin_m of an edge or off it, or the reading is
  /// outside surface_gate_m of the prediction. Nothing changes unless kOk,
  /// except edge tracking's memory of the last reading (options): a reading
  /// in Coat that completes an edge crossing moves the plan along the sweeps
  /// and returns kOk even where the height test refuses it.
  Status observe_range(double t_s, Scalar range_m) {
    if (!is_finite(t_s) || !is_finite(range_m)) return Status::kNonFinite;
    if (!(range_m > Scalar(0))) return Status::kInvalidParameter;
    if (!surface_tracking_ready()) return Status::kNotInitialized;
    if (range_t_s_ >= 0.0 && !(t_s > range_t_s_)) return Status::kOutOfOrder;
    const Matrix3<Scalar> R = est_.q_wb.normalized().toRotationMatrix();
    const Vector3<Scalar> o = est_.p_w + R * opt_.rangefinder_p_b;
    const Vector3<Scalar> u = -R.col(2);
    const geometry::Plane<Scalar>& pl = planned_panel_.plane();
    const Scalar cos_incidence = -pl.normal_w.dot(u);
    if (!(cos_incidence >= Scalar(0.5))) return Status::kOutOfRange;
    // The plane shifted up by dz has offset + n_z dz (geometry/plane.hpp).
    const Scalar s_pred = pl.signed_distance_m(o) - pl.normal_w.z() * surface_dz_;
    const Scalar r_pred = s_pred / cos_incidence;
    if (!(r_pred > Scalar(0))) return Status::kOutOfRange;
    const Vector3<Scalar> hit = o + r_pred * u;
    // An edge crossing is a pair of readings at an edge, where the height
    // test below refuses them.
    const Status near_edge =
        opt_.edge_tracking && track_edge(t_s, hit, range_m - r_pred) ? Status::kOk : Status::kOutOfRange;
    const Vector2<Scalar> hit_xy = hit.template head<2>();
    if (!(tracked_panel().footprint().max_edge_distance(hit_xy) <= -opt_.surface_edge_margin_m)) return near_edge;
    if (!(std::abs(range_m - r_pred) <= opt_.surface_gate_m)) return near_edge;
    // Measured normal distance r cos(incidence); its difference from the
    // predicted one, over n_z, is the vertical shift of the plane.
    const Scalar target = surface_dz_ + (s_pred - range_m * cos_incidence) / pl.normal_w.z();
    return pull_surface(t_s, range_t_s_, kRangeMaxGapS, target);
  }

  /// One depth frame taken at t_s (the step clock, double s): an organised
  /// cloud of width x height points in the camera's optical frame (options
  /// R_bc, p_bc), NaN where the camera has no return. Used while flying the
  /// plan (Approach, Coat) with a healthy estimate, as observe_range: the
  /// points over the planned panel (inside its footprint by
  /// surface_edge_margin_m) and within surface_gate_m of it (shifted by the
  /// current offset) measure the panel's vertical shift in the navigation
  /// frame now, as the median of their vertical residuals (robust to the
  /// reflections a glass panel gives a stereo camera); it pulls the offset
  /// as a range reading does. A stereo camera sees nothing nearer than its
  /// minimum depth (about 52 cm for the paper's D455), so on such a vehicle
  /// this re-anchors the plan in the frame of the descent's last metres, not
  /// during the coat at 25 cm. At most kSurfaceDepthPoints pixels, evenly
  /// strided, are read. kInvalidParameter for a null cloud or a size <= 0,
  /// kNonFinite for a bad time, kOutOfOrder for a time not after the last
  /// frame used, kNotInitialized as observe_range, kOutOfRange for fewer than
  /// surface_depth_min_points usable points. Nothing changes unless kOk.
  Status observe_depth(double t_s, const Vector3<Scalar>* organised, int width, int height) {
    if (!is_finite(t_s)) return Status::kNonFinite;
    if (organised == nullptr || width <= 0 || height <= 0) return Status::kInvalidParameter;
    if (!surface_tracking_ready()) return Status::kNotInitialized;
    if (depth_t_s_ >= 0.0 && !(t_s > depth_t_s_)) return Status::kOutOfOrder;
    const perception::CameraPose<Scalar> T_wc = camera_pose_w();
    const geometry::Plane<Scalar>& pl = planned_panel_.plane();
    const Scalar nz = pl.normal_w.z();
    const std::int64_t n_px = std::int64_t(width) * std::int64_t(height);  // long is 32 bits on some targets
    const std::int64_t stride = (n_px + kSurfaceDepthPoints - 1) / kSurfaceDepthPoints;
    int n = 0;
    for (std::int64_t i = 0; i < n_px && n < kSurfaceDepthPoints; i += stride) {
      const Vector3<Scalar>& p_c = organised[i];
      if (!all_finite(p_c)) continue;
      const Vector3<Scalar> p_w = T_wc.R_wc * p_c + T_wc.p_wc;
      const Vector2<Scalar> xy = p_w.template head<2>();
      if (!(tracked_panel().footprint().max_edge_distance(xy) <= -opt_.surface_edge_margin_m)) continue;
      // Height above the plane shifted up by dz (offset + n_z dz), vertically.
      const Scalar r = (pl.signed_distance_m(p_w) - nz * surface_dz_) / nz;
      if (!(std::abs(r) <= opt_.surface_gate_m)) continue;
      depth_residual_[static_cast<std::size_t>(n++)] = r;
    }
    if (n < opt_.surface_depth_min_points) return Status::kOutOfRange;
    const auto mid = depth_residual_.begin() + n / 2;
    std::nth_element(depth_residual_.begin(), mid, depth_residual_.begin() + n);
    return pull_surface(t_s, depth_t_s_, kDepthMaxGapS, surface_dz_ + *mid);
  }

  /// The tank refilled on the ground between sorties: liquid_m3 (m^3) at t_s
  /// (the step clock, not before the last step; the next step must come
  /// after it), passed to the mass estimator's refill (its range: (0, the
  /// TankSpec's fill], at the gas the spec's fill holds). Only in Idle:
  /// kNotInitialized before configure() or while a sortie is flown (from the
  /// start command to the landing); kNonFinite for a NaN/Inf time or volume,
  /// kOutOfOrder for a time before the last step, the estimator's Status
  /// otherwise (kOutOfRange for a volume outside its range);
  /// kInvalidParameter for a mass estimator without refill(). Nothing
  /// changes unless kOk.
  Status refill(double t_s, Scalar liquid_m3) {
    if constexpr (!detail::has_refill<MassEstimator, Scalar>::value) {
      (void)t_s;
      (void)liquid_m3;
      return Status::kInvalidParameter;
    } else {
      if (!configured_) return Status::kNotInitialized;
      if (!is_finite(t_s) || !is_finite(liquid_m3)) return Status::kNonFinite;
      if (stages_.stage() != Stage::kIdle) return Status::kNotInitialized;
      if (started_ && t_s < t_prev_s_) return Status::kOutOfOrder;
      // The estimator's clock is the mission's time since its first step
      // (0 before it).
      const Status s = cascade_.mass_policy().refill(started_ ? t_s - t0_s_ : 0.0, liquid_m3);
      if (s != Status::kOk) return s;
      if (started_) t_prev_s_ = t_s;
      return Status::kOk;
    }
  }

  /// The job's progress: the first sweep (index among the panel's) not yet
  /// sprayed, the panel's sweeps (0 before the job's first plan) and
  /// whether every sweep of the job has been sprayed.
  int resume_sweep() const { return resume_sweep_; }
  int sweeps_total() const { return sweeps_total_; }
  bool panel_done() const { return sweeps_total_ > 0 && resume_sweep_ >= job_end_; }

  Navigation& navigation() { return nav_; }
  const Navigation& navigation() const { return nav_; }
  Cascade& cascade() { return cascade_; }
  const Cascade& cascade() const { return cascade_; }
  MassEstimator& mass_estimator() { return cascade_.mass_policy(); }
  const MassEstimator& mass_estimator() const { return cascade_.mass_policy(); }
  const PanelEstimator& perception() const { return perception_; }
  const Path& path() const { return path_; }
  const StageManager<Scalar>& stages() const { return stages_; }
  const Options& options() const { return opt_; }
  const Output& last_output() const { return last_; }
  const estimation::ExternalForceObserver<Scalar>& force_observer() const { return force_obs_; }
  /// The liquid budget of the last plan (options.liquid_aware) and its
  /// Status: kNotInitialized before one, kCapacityFull when the tank did not
  /// feed the target film (planning/liquid_budget.hpp).
  const LiquidPlan& liquid_plan() const { return liquid_; }
  Status liquid_status() const { return liquid_status_; }
  /// The estimated panel the path was planned over (kNotInitialized before).
  Status planned_panel(Panel& out) const {
    if (!planned_) return Status::kNotInitialized;
    out = planned_panel_;
    return Status::kOk;
  }

 private:
  static bool airborne_for_mass(Stage s) {
    // Thrust tells the mass only away from the ground cushion of the pad and
    // without the take-off/landing transients.
    return s == Stage::kSearch || s == Stage::kApproach || s == Stage::kCoat || s == Stage::kReturn ||
           s == Stage::kHold;
  }

  // The camera's pose in the navigation frame from the current ESTIMATE
  // (options R_bc, p_bc): what the vehicle believes, as on the real one.
  perception::CameraPose<Scalar> camera_pose_w() const {
    perception::CameraPose<Scalar> T_wc;
    const Matrix3<Scalar> R_wb = est_.q_wb.normalized().toRotationMatrix();
    T_wc.R_wc = R_wb * opt_.R_bc;
    T_wc.p_wc = est_.p_w + R_wb * opt_.p_bc;
    return T_wc;
  }

  // Range and depth readings re-anchor the plan only while it is flown
  // (Approach, Coat) on a healthy estimate.
  bool surface_tracking_ready() const {
    if (!configured_ || !has_estimate_ || !planned_ || !last_.estimate_healthy) return false;
    return stages_.stage() == Stage::kApproach || stages_.stage() == Stage::kCoat;
  }

  // Surface tracking: one source's reading of the plane's vertical shift
  // pulls the offset through a first-order filter (exact ZOH over the time
  // since that source's last reading, at most max_gap_s: after a gap one
  // reading moves it by at most 1 - exp(-max_gap_s / tau) of the
  // difference), clamped; the compensator's panel follows.
  Status pull_surface(double t_s, double& t_last_s, Scalar max_gap_s, Scalar target) {
    const Scalar dt = t_last_s < 0.0 ? max_gap_s : Scalar(std::fmin(t_s - t_last_s, double(max_gap_s)));
    const Scalar k = Scalar(1) - std::exp(-dt / opt_.surface_tau_s);
    const Scalar lim = opt_.surface_offset_limit_m;
    const Scalar dz = std::fmin(std::fmax(surface_dz_ + k * (target - surface_dz_), -lim), lim);
    const Status ps = move_plan(dz, surface_du_);
    if (ps != Status::kOk) return ps;
    t_last_s = t_s;
    return Status::kOk;
  }

  // The planned panel moved by the two shifts: the compensator's panel, which
  // only plan_from and move_plan set.
  const Panel& tracked_panel() const { return cascade_.compensation().surface(); }

  // The plan and the compensator's panel moved up by dz and along the sweeps
  // by du from where they were planned.
  Status move_plan(Scalar dz, Scalar du) {
    Panel moved;
    const Vector3<Scalar> d = Vector3<Scalar>(Scalar(0), Scalar(0), dz) + du * path_.sweep_axis_w();
    const Status ps = planned_panel_.translated(d, moved);
    if (ps != Status::kOk) return ps;
    surface_dz_ = dz;
    surface_du_ = du;
    cascade_.compensation().surface() = moved;
    return Status::kOk;
  }

  // Edge tracking (options): remembers this reading's beam hit (on the
  // planned plane moved up by dz) in the planned panel's coordinates, and
  // when it and the previous one straddle an edge across the sweeps, pulls
  // the along-track shift toward that crossing. Readings at one time after
  // the first, and every reading outside a sweep of Coat, are not used.
  bool track_edge(double t_s, const Vector3<Scalar>& hit_w, Scalar excess_m) {
    if (stages_.stage() != Stage::kCoat || sweep_leg_ < 0) {
      edge_t_s_ = -1.0;
      return false;
    }
    if (edge_t_s_ >= 0.0 && !(t_s > edge_t_s_)) return false;
    const bool on = std::abs(excess_m) <= opt_.surface_gate_m;
    const bool off = excess_m > opt_.surface_gate_m;
    const bool have_prev = edge_t_s_ >= 0.0 && t_s - edge_t_s_ <= double(kRangeMaxGapS);
    const Scalar u_prev = edge_u_m_, v_prev = edge_v_m_;
    const bool on_prev = edge_on_;
    if (!on && !off) {
      edge_t_s_ = -1.0;
      return false;
    }
    const Vector3<Scalar> d = hit_w - Vector3<Scalar>(Scalar(0), Scalar(0), surface_dz_) - planned_panel_.corners_w()[0];
    const Scalar uc = d.dot(path_.sweep_axis_w()), vc = d.dot(path_.step_axis_w());
    edge_t_s_ = t_s;
    edge_u_m_ = uc;
    edge_v_m_ = vc;
    edge_on_ = on;
    if (!have_prev || on_prev == on) return false;
    const Scalar u_on = on ? uc : u_prev, u_off = on ? u_prev : uc;
    const Scalar step = std::abs(u_on - u_off);
    if (!(step > Scalar(0)) || !(step <= kEdgeMaxStepM)) return false;
    Scalar u_lo = Scalar(0), u_hi = Scalar(0);
    if (!planned_u_extent(Scalar(0.5) * (vc + v_prev), u_lo, u_hi)) return false;
    // The panel lies on the on-reading's side of the edge it crossed.
    const Scalar edge = (u_on > u_off ? u_lo : u_hi) + surface_du_;
    const Scalar e = Scalar(0.5) * (u_on + u_off) - edge;
    if (!(std::abs(e) <= opt_.edge_gate_m)) return false;
    const Scalar lim = opt_.surface_offset_limit_m;
    const Scalar du = std::fmin(std::fmax(surface_du_ + opt_.edge_gain * e, -lim), lim);
    return move_plan(surface_dz_, du) == Status::kOk;
  }

  // The planned panel's extent along the sweeps on the line across them at v
  // (coordinates from its corner 0 along the path's axes); false unless v is
  // inside the panel by surface_edge_margin_m across the sweeps, so the
  // crossing is through an edge across the sweeps, not a corner.
  bool planned_u_extent(Scalar v, Scalar& u_lo, Scalar& u_hi) const {
    std::array<Vector2<Scalar>, 4> c;
    Scalar v_lo = std::numeric_limits<Scalar>::infinity(), v_hi = -v_lo;
    for (std::size_t i = 0; i < 4; ++i) {
      const Vector3<Scalar> d = planned_panel_.corners_w()[i] - planned_panel_.corners_w()[0];
      c[i] = Vector2<Scalar>(d.dot(path_.sweep_axis_w()), d.dot(path_.step_axis_w()));
      v_lo = std::fmin(v_lo, c[i].y());
      v_hi = std::fmax(v_hi, c[i].y());
    }
    if (!(v >= v_lo + opt_.surface_edge_margin_m && v <= v_hi - opt_.surface_edge_margin_m)) return false;
    u_lo = std::numeric_limits<Scalar>::infinity();
    u_hi = -u_lo;
    for (std::size_t i = 0; i < 4; ++i) {
      const Vector2<Scalar>& a = c[i];
      const Vector2<Scalar>& b = c[(i + 1) % 4];
      const Scalar dv = b.y() - a.y();
      if (!((a.y() - v) * (b.y() - v) <= Scalar(0)) || !(std::abs(dv) > Scalar(1e-6))) continue;
      const Scalar uu = a.x() + (v - a.y()) / dv * (b.x() - a.x());
      u_lo = std::fmin(u_lo, uu);
      u_hi = std::fmax(u_hi, uu);
    }
    return u_lo < u_hi;
  }

  // The resume point passes every flown sweep, in order, whose last valve
  // window the path clock has passed in Coat; keyed to the estimate, a sweep
  // whose valve is still open (the vehicle lags the clock) is not done yet.
  void count_completed_sweeps() {
    while (sweeps_done_ < path_.flown_sweep_count()) {
      const planning::SweepSpan<Scalar>& sp = path_.sweep_span(sweeps_done_);
      if (sp.window_count > 0) {
        const planning::ValveWindow<Scalar>& w = path_.valve_window(sp.first_window + sp.window_count - 1);
        if (!(path_time_s_ >= double(w.close_cmd_s))) return;
        if (opt_.valve_trigger == ValveTrigger::kEstimatedPosition && valve_phase_ == kValveOpen &&
            valve_leg_ >= 0 && path_.leg(valve_leg_).sweep == sp.sweep) {
          return;
        }
      }
      ++sweeps_done_;
      resume_sweep_ = std::max(resume_sweep_, sp.sweep + 1);
    }
  }

  // The sweeps this sortie may fly: from the resume point to the job's end.
  planning::CoverageOptions<Scalar> sortie_coverage() const {
    planning::CoverageOptions<Scalar> c = opt_.coverage;
    c.first_sweep = resume_sweep_;
    if (opt_.coverage.sweep_limit > 0) {
      c.sweep_limit = opt_.coverage.first_sweep + opt_.coverage.sweep_limit - resume_sweep_;
    }
    return c;
  }

  void feed_mass(double t, bool use_thrust, Scalar ge_ratio) {
    MassEstimator& m = cascade_.mass_policy();
    if constexpr (detail::has_thrust_update<MassEstimator, Scalar>::value) {
      if (!use_thrust) {
        (void)m.predict(t);
        return;
      }
      payload::ThrustMeasurement<Scalar> z;
      const Vector4<Scalar> f = last_.cascade.force_n;
      z.thrust_cmd_n = f.sum();
      z.q_wb = est_.q_wb.normalized();
      z.accel_z_w_m_s2 = est_.a_w.z();
      z.ge_ratio = ge_ratio;
      (void)m.update(t, z);
    } else {
      (void)use_thrust;
      (void)m.update(t);
    }
  }

  /// The outside-force observer, fed like the mass estimator with the thrust
  /// commanded over the last step; its feed-forward -f / m is clamped in
  /// magnitude (a wrong estimate must not outrun the position loop).
  void feed_force(Scalar dt, Scalar ge_ratio, Output& o) {
    const Scalar m = cascade_.mass_policy().mass_kg();
    // The thrust the rotors give over the panel is the commanded one times the
    // ground-effect ratio the compensator believes (as for the mass estimator).
    const Vector4<Scalar>& f = last_.cascade.force_n;
    if (force_obs_.update(dt, m, est_.q_wb, f.sum() * ge_ratio, est_.a_w) != Status::kOk) return;
    o.force_ext_w = force_obs_.force_w();
    if (!opt_.force_feedforward) return;
    Vector3<Scalar> a = -o.force_ext_w / m;
    const Scalar n = a.norm(), lim = opt_.force_feedforward_limit_m_s2;
    if (n > lim) a *= lim / n;
    o.force_feedforward_m_s2 = a;
  }

  /// The compensator's model of T_out / T_in over the estimated panel
  /// (aero::believed_thrust_gain), what the thrust-corrected mass estimator
  /// needs to read mass from thrust over the panel; 1 without compensation.
  Scalar believed_ge_ratio(const Vector4<Scalar>& f) const {
    if (!cascade_.compensation_enabled() || !cascade_.compensation().surface().valid()) return Scalar(1);
    Scalar g = Scalar(1);
    return aero::believed_thrust_gain(cascade_.compensation(), est_.p_w, est_.q_wb.normalized(), f, g) ==
                   Status::kOk
               ? g
               : Scalar(1);
  }

  /// What a stage needs when it is entered.
  void enter(const StageOutput<Scalar>& so) {
    const Vector3<Scalar> here = has_setpoint() ? last_.setpoint.p_w : est_.p_w;
    const Scalar vh = opt_.transit_speed_m_s, vv = opt_.vertical_speed_m_s, a = opt_.max_accel_m_s2;
    switch (so.stage) {
      case Stage::kIdle:
        moves_.hold(est_.p_w);
        path_time_s_ = -1.0;
        break;
      case Stage::kTakeoff: {
        cascade_.reset();
        cascade_.set_compensation_enabled(false);
        path_failed_ = false;
        planned_ = false;
        path_time_s_ = -1.0;
        // A job under way keeps its panel estimate for the later sorties.
        if (sweeps_total_ == 0) perception_.reset();
        moves_.hold(est_.p_w);
        (void)moves_.add(so.home_w + Vector3<Scalar>(Scalar(0), Scalar(0), opt_.stages.takeoff_height_m), vv, a);
        break;
      }
      case Stage::kSearch:
        moves_.hold(here);
        (void)moves_.add(opt_.search_point_w, vh, a);
        (void)moves_.add(opt_.search_point_w + Vector3<Scalar>(Scalar(0), Scalar(0), opt_.search_climb_m),
                         opt_.search_climb_speed_m_s, a);
        break;
      case Stage::kApproach:
        if (so.reason == Reason::kResumeCommand) break;  // the path clock just continues
        plan_from(here);
        break;
      case Stage::kCoat:
        break;
      case Stage::kReturn: {
        path_time_s_ = -1.0;
        const Scalar z_ret = std::fmax(here.z(), so.home_w.z() + opt_.return_height_m);
        moves_.hold(here);
        (void)moves_.add(Vector3<Scalar>(here.x(), here.y(), z_ret), vv, a);
        (void)moves_.add(Vector3<Scalar>(so.home_w.x(), so.home_w.y(), z_ret), vh, a);
        break;
      }
      case Stage::kLand:
      case Stage::kAbort: {
        if (so.stage == Stage::kAbort) path_time_s_ = -1.0;
        moves_.hold(here);
        (void)moves_.add(Vector3<Scalar>(here.x(), here.y(), so.home_w.z() - opt_.land_below_home_m), vv, a);
        break;
      }
      case Stage::kHold:
        // Hover where the setpoint was; Approach and Coat keep their path
        // clock (it does not advance while holding), the other stages re-plan
        // their move from here when resumed.
        moves_.hold(here);
        break;
    }
  }

  bool has_setpoint() const { return last_.stage.stage != Stage::kIdle; }

  /// ValveTrigger::kEstimatedPosition: the along-track coordinate s of the
  /// estimate on the last sweep leg entered, predicted by the lead at the
  /// estimated along-track speed, against [s_on, s_off) of that sweep (the
  /// overrun and the overrun plus the panel's length, coverage_path.hpp).
  /// One opening per sweep: it opens once the prediction reaches s_on and
  /// closes for good at s_off or when the estimate leaves the sweep line, so
  /// that estimate noise at an edge cannot chatter the solenoid.
  bool valve_at_estimate() {
    if (sweep_leg_ < 0 || sweep_leg_ >= path_.leg_count()) return false;
    if (sweep_leg_ != valve_leg_) {
      valve_leg_ = sweep_leg_;
      valve_phase_ = kValveBefore;
    }
    if (valve_phase_ == kValveDone) return false;
    const planning::Leg<Scalar>& leg = path_.leg(sweep_leg_);
    const int w = leg.sweep - path_.first_sweep();
    if (leg.kind != planning::LegKind::kSweep || w < 0 || w >= path_.flown_sweep_count()) return false;
    // The sweep's first panel crossing (the mission flies one panel: its only one).
    const planning::ValveWindow<Scalar>& win = path_.valve_window(path_.sweep_span(w).first_window);
    const Scalar s_on = win.on_s_m;
    const Scalar s_off = s_on + win.on_panel_m;
    // The leg as flown: moved up by surface tracking's shift.
    const Vector3<Scalar> r =
        est_.p_w - (leg.start_w + Vector3<Scalar>(Scalar(0), Scalar(0), surface_dz_) + surface_du_ * path_.sweep_axis_w());
    const Scalar s = r.dot(leg.dir_w);
    const Scalar v = est_.v_w.dot(leg.dir_w);
    const bool on_line = (r - s * leg.dir_w).norm() <= path_.sweep_spacing_m();
    const bool past_end = !(s + v * opt_.coverage.close_lead_s < s_off);
    if (valve_phase_ == kValveBefore && on_line && !past_end && s + v * opt_.coverage.open_lead_s >= s_on) {
      valve_phase_ = kValveOpen;
    } else if (valve_phase_ == kValveOpen && (past_end || !on_line)) {
      valve_phase_ = kValveDone;
    }
    return valve_phase_ == kValveOpen;
  }

  void plan_from(const Vector3<Scalar>& start) {
    // A later sortie plans over the panel of the job's first plan: its
    // sweep lines continue those already sprayed.
    const bool resuming = sweeps_total_ > 0;
    Panel est = job_panel_;
    if ((!resuming && perception_.panel(est) != Status::kOk) || plan_path(est, start) != Status::kOk) {
      path_failed_ = true;
      path_time_s_ = -1.0;
      moves_.hold(start);
      return;
    }
    if (!resuming) {
      job_panel_ = est;
      sweeps_total_ = path_.sweep_count();
      const int c_end = opt_.coverage.sweep_limit > 0 ? opt_.coverage.first_sweep + opt_.coverage.sweep_limit
                                                      : sweeps_total_;
      job_end_ = std::min(c_end, sweeps_total_);
    }
    sweeps_done_ = 0;
    planned_panel_ = est;
    planned_ = true;
    surface_dz_ = surface_du_ = Scalar(0);
    range_t_s_ = depth_t_s_ = edge_t_s_ = -1.0;
    sweep_leg_ = valve_leg_ = -1;
    cascade_.compensation().surface() = est;
    cascade_.set_compensation_enabled(opt_.ground_effect_compensation);
    path_time_s_ = 0.0;
  }

  /// The coverage path over `est`: at one speed, or (liquid_aware) first the
  /// geometry, then the speeds the liquid budget gives.
  Status plan_path(const Panel& est, const Vector3<Scalar>& start) {
    if constexpr (detail::has_liquid_model<MassEstimator, Scalar>::value) {
      if (opt_.liquid_aware) {
        planning::CoverageOptions<Scalar> whole = opt_.coverage;
        whole.first_sweep = 0;
        whole.sweep_limit = 0;
        Status s = path_.plan(est, start, whole);
        if (s != Status::kOk) return s;
        const MassEstimator& m = cascade_.mass_policy();
        Scalar scale = Scalar(1);
        if constexpr (detail::has_flow_scale<MassEstimator, Scalar>::value) scale = m.flow_scale();
        planning::CoverageOptions<Scalar> c = sortie_coverage();
        liquid_status_ = planning::plan_liquid(path_, c, m.model(), m.remaining_liquid_m3(), scale,
                                               opt_.application, liquid_);
        const bool fly_fed = liquid_status_ == Status::kCapacityFull &&
                             opt_.application.policy == planning::LiquidPolicy::kFitTank && liquid_.sweeps_fed > 0;
        if (liquid_status_ != Status::kOk && !fly_fed) return liquid_status_;
        if (fly_fed && (c.sweep_limit == 0 || c.sweep_limit > liquid_.sweeps_fed)) c.sweep_limit = liquid_.sweeps_fed;
        return path_.plan(est, start, c, liquid_.speed_m_s.data(), liquid_.sweeps);
      }
    }
    return path_.plan(est, start, sortie_coverage());
  }

  Navigation nav_;
  Cascade cascade_;
  PanelEstimator perception_;
  estimation::ExternalForceObserver<Scalar> force_obs_{};
  Path path_{};
  LiquidPlan liquid_{};
  Status liquid_status_ = Status::kNotInitialized;
  Panel planned_panel_{};
  // The job: the panel of its first plan, the panel's sweeps (0:
  // no plan yet), the end of the job's sweeps, the first not yet sprayed and
  // how many of the current plan's flown sweeps are done.
  Panel job_panel_{};
  int sweeps_total_ = 0, job_end_ = 0, resume_sweep_ = 0, sweeps_done_ = 0;
  StageManager<Scalar> stages_{};
  Options opt_{};
  model::QuadrotorParams<Scalar> vehicle_{};
  detail::MoveQueue<Scalar> moves_{};
  NavigationEstimate<Scalar> est_{};
  Output last_{};
  double path_time_s_ = -1.0;
  int sweep_leg_ = -1;  // path leg of the last sweep the path clock entered
  // kEstimatedPosition: where the valve is in the sweep of leg valve_leg_.
  enum : std::uint8_t { kValveBefore, kValveOpen, kValveDone };
  int valve_leg_ = -1;
  std::uint8_t valve_phase_ = kValveBefore;
  double t_prev_s_ = 0.0, t0_s_ = 0.0;
  // Surface tracking: vertical shift of the plan and each source's time of
  // its last reading used (-1: none since the plan). Gaps count at most a
  // few of the source's periods (the beam off the panel between sweeps; the
  // depth camera's 2 Hz frames), so one reading after a gap cannot take the
  // whole difference.
  static constexpr Scalar kRangeMaxGapS = Scalar(0.1);
  static constexpr Scalar kDepthMaxGapS = Scalar(1);
  Scalar surface_dz_ = Scalar(0);
  double range_t_s_ = -1.0, depth_t_s_ = -1.0;
  // Edge tracking: the shift along the sweeps and the last reading's time,
  // beam hit (panel coordinates) and side of the edge (-1: none).
  static constexpr Scalar kEdgeMaxStepM = Scalar(0.05);  // readings 20 ms apart at up to 2.5 m/s
  Scalar surface_du_ = Scalar(0), edge_u_m_ = Scalar(0), edge_v_m_ = Scalar(0);
  double edge_t_s_ = -1.0;
  bool edge_on_ = false;
  std::array<Scalar, kSurfaceDepthPoints> depth_residual_{};
  bool configured_ = false, started_ = false, has_estimate_ = false, valve_ = false, path_failed_ = false,
       planned_ = false;
};

}  // namespace pvcoat::mission
