// tests/fuzz/fuzz_stage_manager.cpp — drives mission::StageManager (float and
// double) with fuzzed streams of steps (times that go forward, stand still, go
// back, jump, are NaN or beyond the accepted range; positions and velocities
// near the thresholds of the rules, or anything at all; every combination of
// the condition flags and commands), re-configurations with fuzzed options and
// resets.
//
// Invariants, checked against a reference model written from the transition
// table in stage_manager.hpp's header comment (not from its code):
//  - the stage, reason and changed flag are those of the first rule of the
//    table that holds, at most one transition per step; every transition is
//    in the table's allowed set (checked separately, as a set of pairs);
//    Hold resumes exactly the stage it interrupted;
//  - home is the position at the start command; hold_w the position where
//    the current stage was entered; time in stage = t - (time of entry),
//    finite and >= 0 (time only goes forward); spray only while coating, the
//    path followed only in Approach and Coat;
//  - a rejected step (NaN / Inf, outside |t| <= 1e12 s, |p| <= 1e7 m,
//    |v| <= 1e4 m/s, time going back) returns the last valid output and leaves
//    the manager unchanged; a rejected configure() too, an accepted one
//    returns to Idle.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "fuzz/fuzz_input.hpp"
#include "pvcoat/mission/stage_manager.hpp"

namespace {

using pvcoat::Status;
using pvcoat::fuzz::Input;
using pvcoat::mission::Reason;
using pvcoat::mission::Stage;

/// The table's allowed (from, to) pairs.
bool allowed(Stage from, Stage to) {
  switch (from) {
    case Stage::kIdle: return to == Stage::kTakeoff;
    case Stage::kTakeoff: return to == Stage::kSearch || to == Stage::kAbort;
    case Stage::kSearch: return to == Stage::kApproach || to == Stage::kReturn || to == Stage::kHold || to == Stage::kAbort;
    case Stage::kApproach: return to == Stage::kCoat || to == Stage::kReturn || to == Stage::kHold || to == Stage::kAbort;
    case Stage::kCoat: return to == Stage::kReturn || to == Stage::kHold || to == Stage::kAbort;
    case Stage::kReturn: return to == Stage::kLand || to == Stage::kHold || to == Stage::kAbort;
    case Stage::kLand: return to == Stage::kIdle || to == Stage::kAbort;
    case Stage::kHold:
      return to == Stage::kSearch || to == Stage::kApproach || to == Stage::kCoat || to == Stage::kReturn ||
             to == Stage::kAbort;
    case Stage::kAbort: return to == Stage::kIdle;
  }
  return false;
}

template <typename S>
bool same_output(const pvcoat::mission::StageOutput<S>& a, const pvcoat::mission::StageOutput<S>& b) {
  return a.stage == b.stage && a.previous == b.previous && a.reason == b.reason && a.changed == b.changed &&
         std::memcmp(&a.time_in_stage_s, &b.time_in_stage_s, sizeof(S)) == 0 &&
         std::memcmp(a.home_w.data(), b.home_w.data(), 3 * sizeof(S)) == 0 &&
         std::memcmp(a.hold_w.data(), b.hold_w.data(), 3 * sizeof(S)) == 0 && a.spray_enabled == b.spray_enabled &&
         a.follow_path == b.follow_path;
}

template <typename S>
struct Model {
  using V3 = pvcoat::Vector3<S>;
  pvcoat::mission::StageManagerOptions<S> cfg;
  Stage stage = Stage::kIdle, resume_to = Stage::kIdle;
  double entered = 0, last = 0;
  bool started = false;
  V3 home = V3::Zero();

  void reset() { *this = Model{cfg}; }

  /// The expected Status; for kOk the stage and reason after the step
  /// (reason kNone: no transition).
  Status step(const pvcoat::mission::StageInputs<S>& in, Stage& to, Reason& why) {
    if (!std::isfinite(in.t_s) || !in.p_w.allFinite() || !in.v_w.allFinite()) return Status::kNonFinite;
    if (!(std::abs(in.t_s) <= 1e12) || !(in.p_w.cwiseAbs().maxCoeff() <= S(1e7)) ||
        !(in.v_w.cwiseAbs().maxCoeff() <= S(1e4))) {
      return Status::kOutOfRange;
    }
    if (started && in.t_s < last) return Status::kOutOfOrder;
    if (!started) entered = in.t_s;
    started = true;
    last = in.t_s;
    const double dwell = in.t_s - entered;
    const bool still = in.v_w.norm() <= cfg.speed_tolerance_m_s;
    const S height = in.p_w.z() - home.z();
    const bool airborne = stage != Stage::kIdle;
    const bool interruptible =
        stage == Stage::kSearch || stage == Stage::kApproach || stage == Stage::kCoat || stage == Stage::kReturn;
    to = stage;
    why = Reason::kNone;
    auto fire = [&](Stage s, Reason r) {
      to = s;
      why = r;
    };
    // The table, top to bottom; the first rule that holds fires.
    if (airborne && stage != Stage::kAbort && !in.estimator_healthy) {
      fire(Stage::kAbort, Reason::kEstimatorFault);
    } else if (airborne && stage != Stage::kAbort && in.abort_command) {
      fire(Stage::kAbort, Reason::kAbortCommand);
    } else if (interruptible && in.hold_command) {
      fire(Stage::kHold, Reason::kHoldCommand);
    } else if (stage == Stage::kHold && in.resume_command && !in.hold_command) {
      fire(resume_to, Reason::kResumeCommand);
    } else if (stage == Stage::kIdle && in.start_command && in.estimator_healthy) {
      fire(Stage::kTakeoff, Reason::kStartCommand);
    } else if (stage == Stage::kTakeoff && height >= cfg.takeoff_height_m - cfg.position_tolerance_m && still) {
      fire(Stage::kSearch, Reason::kTakeoffReached);
    } else if (stage == Stage::kTakeoff && dwell > double(cfg.takeoff_timeout_s)) {
      fire(Stage::kAbort, Reason::kTimeout);
    } else if (stage == Stage::kSearch && in.panel_converged) {
      fire(Stage::kApproach, Reason::kPanelConverged);
    } else if (stage == Stage::kSearch && dwell > double(cfg.search_timeout_s)) {
      fire(Stage::kReturn, Reason::kTimeout);
    } else if ((stage == Stage::kApproach || stage == Stage::kCoat) && in.path_failed) {
      fire(Stage::kReturn, Reason::kPathFailed);
    } else if (stage == Stage::kApproach && in.approach_finished) {
      fire(Stage::kCoat, Reason::kApproachFinished);
    } else if (stage == Stage::kApproach && dwell > double(cfg.approach_timeout_s)) {
      fire(Stage::kReturn, Reason::kTimeout);
    } else if (stage == Stage::kCoat && in.tank_empty) {
      fire(Stage::kReturn, Reason::kTankEmpty);
    } else if (stage == Stage::kCoat && in.path_finished) {
      fire(Stage::kReturn, Reason::kPathFinished);
    } else if (stage == Stage::kCoat && dwell > double(cfg.coat_timeout_s)) {
      fire(Stage::kReturn, Reason::kTimeout);
    } else if (stage == Stage::kReturn &&
               (in.p_w.template head<2>() - home.template head<2>()).norm() <= cfg.position_tolerance_m && still) {
      fire(Stage::kLand, Reason::kHomeReached);
    } else if ((stage == Stage::kLand || stage == Stage::kAbort) && height <= cfg.landed_height_m && still) {
      fire(Stage::kIdle, Reason::kLanded);
    }
    if (why != Reason::kNone) {
      if (to == Stage::kHold) resume_to = stage;
      if (why == Reason::kStartCommand) home = in.p_w;
      entered = in.t_s;
      stage = to;
    }
    return Status::kOk;
  }
};

template <typename S>
void run(Input& in) {
  using V3 = pvcoat::Vector3<S>;
  pvcoat::mission::StageManager<S> sm;
  Model<S> model;
  pvcoat::mission::StageInputs<S> si;
  pvcoat::mission::StageOutput<S> last_ok{};  // the manager's output before any step
  for (int k = 0; k < 2000 && !in.empty(); ++k) {
    const std::uint8_t op = in.byte();
    if (op < 8) {
      // configure with fuzzed options
      pvcoat::mission::StageManagerOptions<S> o;
      o.takeoff_height_m = static_cast<S>(in.number(0.2, 3.0));
      o.position_tolerance_m = static_cast<S>(in.number(0.01, 0.5));
      o.speed_tolerance_m_s = static_cast<S>(in.number(0.01, 0.5));
      o.landed_height_m = static_cast<S>(in.number(0.01, 0.3));
      o.takeoff_timeout_s = static_cast<S>(in.number(0.1, 30.0));
      o.search_timeout_s = static_cast<S>(in.number(0.1, 60.0));
      o.approach_timeout_s = static_cast<S>(in.number(0.1, 60.0));
      o.coat_timeout_s = static_cast<S>(in.number(0.1, 100.0));
      const auto before = sm.output();
      if (sm.configure(o) == Status::kOk) {
        model.cfg = o;
        model.reset();
        PVCOAT_FUZZ_CHECK(same_output(sm.output(), pvcoat::mission::StageOutput<S>{}));
        last_ok = sm.output();
      } else {
        PVCOAT_FUZZ_CHECK(same_output(sm.output(), before));
      }
      continue;
    }
    if (op < 10) {
      sm.reset();
      model.reset();
      PVCOAT_FUZZ_CHECK(sm.stage() == Stage::kIdle);
      last_ok = sm.output();
      continue;
    }
    // One step, repeated n times with the same flags and state (time moves on).
    const int n = op < 200 ? 1 : in.integer(1, 64);
    const std::uint8_t tm = in.byte();
    double dt;
    if (tm < 180) {
      dt = in.number(0.0, 0.5);
    } else if (tm < 220) {
      dt = in.number(0.0, 100.0);
    } else {
      dt = 0;
      si.t_s = in.number(-1e3, 1e3);
    }
    const std::uint8_t pm = in.byte();
    if (pm < 200) {
      si.p_w = V3(static_cast<S>(in.number(-0.3, 0.3)), static_cast<S>(in.number(-0.3, 0.3)),
                  static_cast<S>(in.number(-0.2, 2.0)));
      si.v_w = V3(static_cast<S>(in.number(-0.2, 0.2)), static_cast<S>(in.number(-0.2, 0.2)),
                  static_cast<S>(in.number(-0.2, 0.2)));
    } else if (pm < 230) {
      si.p_w = V3(static_cast<S>(in.number(-2e7, 2e7)), static_cast<S>(in.number(-2e7, 2e7)),
                  static_cast<S>(in.number(-2e7, 2e7)));
      si.v_w = V3(static_cast<S>(in.number(-2e4, 2e4)), static_cast<S>(in.number(-2e4, 2e4)),
                  static_cast<S>(in.number(-2e4, 2e4)));
    }  // else: the previous step's state again
    const std::uint8_t b1 = in.byte(), b2 = in.byte();
    si.estimator_healthy = (b1 & 7u) != 0;
    si.panel_available = (b1 & 8u) != 0;
    si.panel_converged = (b1 & 16u) != 0;
    si.approach_finished = (b1 & 32u) != 0;
    si.path_finished = (b1 & 64u) != 0;
    si.path_failed = (b1 & 128u) != 0 && (b2 & 1u) != 0;
    si.tank_empty = (b2 & 6u) == 6u;
    si.start_command = (b2 & 8u) != 0;
    si.hold_command = (b2 & 48u) == 48u;
    si.resume_command = (b2 & 64u) != 0;
    si.abort_command = (b2 & 128u) != 0 && (b1 & 3u) == 3u;
    for (int r = 0; r < n; ++r) {
      si.t_s += dt;
      const Stage from = sm.stage();
      const auto before = sm.output();
      Stage to;
      Reason why;
      const Status want = model.step(si, to, why);
      pvcoat::mission::StageOutput<S> out;
      out.time_in_stage_s = S(-1);  // overwritten on every path
      const Status got = sm.step(si, out);
      PVCOAT_FUZZ_CHECK(got == want);
      if (got != Status::kOk) {
        PVCOAT_FUZZ_CHECK(same_output(out, before) && same_output(sm.output(), before));
        PVCOAT_FUZZ_CHECK(same_output(before, last_ok));
        continue;
      }
      PVCOAT_FUZZ_CHECK(same_output(out, sm.output()));
      const bool fired = why != Reason::kNone;
      PVCOAT_FUZZ_CHECK(out.changed == fired);
      PVCOAT_FUZZ_CHECK(out.stage == to);
      if (fired) {
        PVCOAT_FUZZ_CHECK(allowed(from, out.stage));
        PVCOAT_FUZZ_CHECK(out.previous == from && out.reason == why);
        PVCOAT_FUZZ_CHECK(std::memcmp(out.hold_w.data(), si.p_w.data(), 3 * sizeof(S)) == 0);
      } else {
        PVCOAT_FUZZ_CHECK(out.previous == before.previous && out.reason == before.reason);
        PVCOAT_FUZZ_CHECK(std::memcmp(out.hold_w.data(), before.hold_w.data(), 3 * sizeof(S)) == 0);
      }
      PVCOAT_FUZZ_CHECK(std::memcmp(out.home_w.data(), model.home.data(), 3 * sizeof(S)) == 0);
      PVCOAT_FUZZ_CHECK(std::isfinite(out.time_in_stage_s) && out.time_in_stage_s >= S(0));
      PVCOAT_FUZZ_CHECK(out.time_in_stage_s == static_cast<S>(si.t_s - model.entered));
      PVCOAT_FUZZ_CHECK(out.home_w.allFinite() && out.hold_w.allFinite());
      PVCOAT_FUZZ_CHECK(out.spray_enabled == (out.stage == Stage::kCoat));
      PVCOAT_FUZZ_CHECK(out.follow_path == (out.stage == Stage::kApproach || out.stage == Stage::kCoat));
      last_ok = out;
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Input in(data, size);
  if (in.byte() & 1u) {
    run<float>(in);
  } else {
    run<double>(in);
  }
  return 0;
}
