// pvcoat/mission/stage_manager.hpp — the flight stage manager (paper Fig. 2,
// "Flight Stage Manager") as a pure state machine: each step takes the time,
// the estimated state and the conditions the other components report, and
// returns the stage. No clock, no I/O, no allocation; the caller owns the loop
// and acts on the stage (which setpoint to fly, whether the valve may open).
//
// World frame z up. "Home" is the position at the start command; heights are
// measured from it.
//
// Transition table — rules are checked top to bottom, the first that holds
// fires, at most one transition per step:
//
//   | from                          | condition                                   | to       | reason            |
//   |-------------------------------|---------------------------------------------|----------|-------------------|
//   | any but Idle, Abort           | !estimator_healthy                          | Abort    | kEstimatorFault   |
//   | any but Idle, Abort           | abort_command                               | Abort    | kAbortCommand     |
//   | Search, Approach, Coat, Return| hold_command                                | Hold     | kHoldCommand      |
//   | Hold                          | resume_command && !hold_command             | (before) | kResumeCommand    |
//   | Idle                          | start_command && estimator_healthy          | Takeoff  | kStartCommand     |
//   | Takeoff                       | z - z_home >= h_takeoff - tol, |v| <= v_tol | Search   | kTakeoffReached   |
//   | Takeoff                       | time in stage > takeoff_timeout             | Abort    | kTimeout          |
//   | Search                        | panel_converged                             | Approach | kPanelConverged   |
//   | Search                        | time in stage > search_timeout              | Return   | kTimeout          |
//   | Approach, Coat                | path_failed                                 | Return   | kPathFailed       |
//   | Approach                      | approach_finished                           | Coat     | kApproachFinished |
//   | Approach                      | time in stage > approach_timeout            | Return   | kTimeout          |
//   | Coat                          | tank_empty                                  | Return   | kTankEmpty        |
//   | Coat                          | path_finished                               | Return   | kPathFinished     |
//   | Coat                          | time in stage > coat_timeout                | Return   | kTimeout          |
//   | Return                        | |p_xy - home_xy| <= tol, |v| <= v_tol      | Land     | kHomeReached      |
//   | Land, Abort                   | z - z_home <= landed_height, |v| <= v_tol   | Idle     | kLanded           |
//
// Search timing out goes to Return and Land: the paper (Sec. III, Detection)
// "aborts the coating task and lands" when the vision pipeline fails. Abort
// means "land where you are" (the caller descends on the spot); an estimator
// fault gives Abort from every airborne stage because no other stage can be
// flown without a state estimate; once in Abort the fault does not re-enter
// it (which would restart its time and its hold point every step and keep the
// landed rule from ever firing). A path that cannot be planned or flown (the
// planner refused the estimated panel) returns home instead of waiting for
// the approach timeout. Hold freezes the mission (the caller
// hovers at hold_w) and resumes the stage it interrupted; its time in stage
// restarts on resume.
//
// Accepted inputs: |t| <= 1e12 s (time is double for every Scalar), |p| <= 1e7 m,
// |v| <= 1e4 m/s per axis (kOutOfRange otherwise, nothing changes).
#pragma once

#include <cstdint>
#include <limits>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"

namespace pvcoat::mission {

enum class Stage : std::uint8_t { kIdle, kTakeoff, kSearch, kApproach, kCoat, kReturn, kLand, kHold, kAbort };

enum class Reason : std::uint8_t {
  kNone,
  kStartCommand,
  kTakeoffReached,
  kPanelConverged,
  kApproachFinished,
  kPathFinished,
  kTankEmpty,
  kHomeReached,
  kLanded,
  kTimeout,
  kEstimatorFault,
  kAbortCommand,
  kHoldCommand,
  kResumeCommand,
  kPathFailed,
};

constexpr const char* to_string(Reason r) {
  switch (r) {
    case Reason::kNone: return "none";
    case Reason::kStartCommand: return "start_command";
    case Reason::kTakeoffReached: return "takeoff_reached";
    case Reason::kPanelConverged: return "panel_converged";
    case Reason::kApproachFinished: return "approach_finished";
    case Reason::kPathFinished: return "path_finished";
    case Reason::kTankEmpty: return "tank_empty";
    case Reason::kHomeReached: return "home_reached";
    case Reason::kLanded: return "landed";
    case Reason::kTimeout: return "timeout";
    case Reason::kEstimatorFault: return "estimator_fault";
    case Reason::kAbortCommand: return "abort_command";
    case Reason::kHoldCommand: return "hold_command";
    case Reason::kResumeCommand: return "resume_command";
    case Reason::kPathFailed: return "path_failed";
  }
  return "unknown";
}

constexpr const char* to_string(Stage s) {
  switch (s) {
    case Stage::kIdle: return "idle";
    case Stage::kTakeoff: return "takeoff";
    case Stage::kSearch: return "search";
    case Stage::kApproach: return "approach";
    case Stage::kCoat: return "coat";
    case Stage::kReturn: return "return";
    case Stage::kLand: return "land";
    case Stage::kHold: return "hold";
    case Stage::kAbort: return "abort";
  }
  return "unknown";
}

template <typename Scalar>
struct StageManagerOptions {
  Scalar takeoff_height_m = Scalar(1.5);
  Scalar position_tolerance_m = Scalar(0.15);
  Scalar speed_tolerance_m_s = Scalar(0.2);
  Scalar landed_height_m = Scalar(0.1);
  Scalar takeoff_timeout_s = Scalar(20);
  Scalar search_timeout_s = Scalar(60);
  Scalar approach_timeout_s = Scalar(60);
  Scalar coat_timeout_s = Scalar(900);

  Status validate() const {
    const Scalar v[] = {takeoff_height_m, position_tolerance_m, speed_tolerance_m_s, landed_height_m,
                        takeoff_timeout_s, search_timeout_s, approach_timeout_s, coat_timeout_s};
    for (Scalar x : v) {
      if (!is_finite(x)) return Status::kNonFinite;
      if (!(x > Scalar(0))) return Status::kInvalidParameter;
    }
    if (!(landed_height_m < takeoff_height_m) || !(position_tolerance_m < takeoff_height_m)) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

/// Everything a step depends on; the booleans come from the other components.
template <typename Scalar>
struct StageInputs {
  double t_s = 0.0;  // s, any clock that only goes forward (double for every Scalar)
  Vector3<Scalar> p_w = Vector3<Scalar>::Zero();  // estimated position
  Vector3<Scalar> v_w = Vector3<Scalar>::Zero();  // estimated velocity
  bool estimator_healthy = true;   // state estimate usable (VIO health)
  bool panel_available = false;    // perception has an estimate (informational)
  bool panel_converged = false;    // perception's fusion converged
  bool approach_finished = false;  // the path is past its approach legs
  bool path_finished = false;      // the coverage path is done
  bool path_failed = false;        // no path could be planned over the estimated panel
  bool tank_empty = false;         // payload estimator: no liquid left to spray
  bool start_command = false;
  bool hold_command = false;
  bool resume_command = false;
  bool abort_command = false;
};

template <typename Scalar>
struct StageOutput {
  Stage stage = Stage::kIdle;
  Stage previous = Stage::kIdle;  // stage before the last transition
  Reason reason = Reason::kNone;  // of the last transition
  bool changed = false;           // a transition fired in this step
  Scalar time_in_stage_s = Scalar(0);
  Vector3<Scalar> home_w = Vector3<Scalar>::Zero();
  Vector3<Scalar> hold_w = Vector3<Scalar>::Zero();  // position where the stage was entered
  bool spray_enabled = false;     // only while coating
  bool follow_path = false;       // Approach and Coat fly the coverage path
};

template <typename Scalar>
class StageManager {
 public:
  StageManager() = default;
  Status configure(const StageManagerOptions<Scalar>& cfg) {
    const Status s = cfg.validate();
    if (s != Status::kOk) return s;
    cfg_ = cfg;
    reset();
    return Status::kOk;
  }
  /// Back to Idle with no time history.
  void reset() {
    out_ = StageOutput<Scalar>{};
    resume_to_ = Stage::kIdle;
    entered_s_ = 0.0;
    last_t_s_ = 0.0;
    started_ = false;
  }

  /// Accepted input ranges: |t_s| <= 1e12 s (time is double for every
  /// Scalar: Unix time keeps 0.2 us resolution), |p_w| <= 1e7 m and |v_w| <=
  /// 1e4 m/s per axis, so that time in stage, heights and speeds stay finite
  /// (with t_s near -max then +max the time in stage was inf).
  static constexpr double kMaxTime = 1e12;
  static constexpr Scalar kMaxPosition = Scalar(1e7);
  static constexpr Scalar kMaxVelocity = Scalar(1e4);

  /// One step. kNonFinite for NaN/Inf time or state, kOutOfRange outside the
  /// ranges above, kOutOfOrder for time going backwards; on failure the stage
  /// is unchanged and `out` gets the last valid output.
  Status step(const StageInputs<Scalar>& in, StageOutput<Scalar>& out) {
    if (!is_finite(in.t_s) || !all_finite(in.p_w) || !all_finite(in.v_w)) {
      out = out_;
      return Status::kNonFinite;
    }
    if (!within(in.t_s, kMaxTime) || !all_within(in.p_w, kMaxPosition) ||
        !all_within(in.v_w, kMaxVelocity)) {
      out = out_;
      return Status::kOutOfRange;
    }
    if (started_ && in.t_s < last_t_s_) {
      out = out_;
      return Status::kOutOfOrder;
    }
    if (!started_) entered_s_ = in.t_s;
    started_ = true;
    last_t_s_ = in.t_s;
    out_.changed = false;
    const double dwell = in.t_s - entered_s_;
    const Scalar speed = in.v_w.norm();
    const bool still = speed <= cfg_.speed_tolerance_m_s;
    const Scalar height = in.p_w.z() - out_.home_w.z();
    const Stage s = out_.stage;
    const bool airborne = s != Stage::kIdle;
    const bool interruptible =
        s == Stage::kSearch || s == Stage::kApproach || s == Stage::kCoat || s == Stage::kReturn;

    if (airborne && s != Stage::kAbort && !in.estimator_healthy) {
      go(Stage::kAbort, Reason::kEstimatorFault, in);
    } else if (airborne && s != Stage::kAbort && in.abort_command) {
      go(Stage::kAbort, Reason::kAbortCommand, in);
    } else if (interruptible && in.hold_command) {
      resume_to_ = s;
      go(Stage::kHold, Reason::kHoldCommand, in);
    } else if (s == Stage::kHold) {
      if (in.resume_command && !in.hold_command) go(resume_to_, Reason::kResumeCommand, in);
    } else if (s == Stage::kIdle) {
      if (in.start_command && in.estimator_healthy) {
        out_.home_w = in.p_w;
        go(Stage::kTakeoff, Reason::kStartCommand, in);
      }
    } else if (s == Stage::kTakeoff) {
      if (height >= cfg_.takeoff_height_m - cfg_.position_tolerance_m && still) {
        go(Stage::kSearch, Reason::kTakeoffReached, in);
      } else if (dwell > double(cfg_.takeoff_timeout_s)) {
        go(Stage::kAbort, Reason::kTimeout, in);
      }
    } else if (s == Stage::kSearch) {
      if (in.panel_converged) {
        go(Stage::kApproach, Reason::kPanelConverged, in);
      } else if (dwell > double(cfg_.search_timeout_s)) {
        go(Stage::kReturn, Reason::kTimeout, in);
      }
    } else if ((s == Stage::kApproach || s == Stage::kCoat) && in.path_failed) {
      go(Stage::kReturn, Reason::kPathFailed, in);
    } else if (s == Stage::kApproach) {
      if (in.approach_finished) {
        go(Stage::kCoat, Reason::kApproachFinished, in);
      } else if (dwell > double(cfg_.approach_timeout_s)) {
        go(Stage::kReturn, Reason::kTimeout, in);
      }
    } else if (s == Stage::kCoat) {
      if (in.tank_empty) {
        go(Stage::kReturn, Reason::kTankEmpty, in);
      } else if (in.path_finished) {
        go(Stage::kReturn, Reason::kPathFinished, in);
      } else if (dwell > double(cfg_.coat_timeout_s)) {
        go(Stage::kReturn, Reason::kTimeout, in);
      }
    } else if (s == Stage::kReturn) {
      const Vector2<Scalar> d = in.p_w.template head<2>() - out_.home_w.template head<2>();
      if (d.norm() <= cfg_.position_tolerance_m && still) go(Stage::kLand, Reason::kHomeReached, in);
    } else if (s == Stage::kLand || s == Stage::kAbort) {
      if (height <= cfg_.landed_height_m && still) go(Stage::kIdle, Reason::kLanded, in);
    }
    out_.time_in_stage_s = Scalar(in.t_s - entered_s_);
    out_.spray_enabled = out_.stage == Stage::kCoat;
    out_.follow_path = out_.stage == Stage::kApproach || out_.stage == Stage::kCoat;
    out = out_;
    return Status::kOk;
  }

  Stage stage() const { return out_.stage; }
  const StageOutput<Scalar>& output() const { return out_; }

 private:
  void go(Stage to, Reason why, const StageInputs<Scalar>& in) {
    out_.previous = out_.stage;
    out_.stage = to;
    out_.reason = why;
    out_.changed = true;
    out_.hold_w = in.p_w;
    entered_s_ = in.t_s;
  }

  StageManagerOptions<Scalar> cfg_{};
  StageOutput<Scalar> out_{};
  Stage resume_to_ = Stage::kIdle;
  double entered_s_ = 0.0, last_t_s_ = 0.0;
  bool started_ = false;
};

}  // namespace pvcoat::mission
