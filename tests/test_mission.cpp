// Tests for the coating mission: the flight-side composition
// (mission/coating_mission.hpp) driven by hand without the simulator, and
// whole missions in sim::CoatingWorld with motion capture and with VIO,
// including the paths that end a mission early.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <memory>
#include <type_traits>
#include <vector>

#include "pvcoat/mission/coating_mission.hpp"
#include "pvcoat/mission/navigation.hpp"
#include "pvcoat/payload/blowdown_mass_estimator.hpp"
#include "pvcoat/payload/constant_flow_mass_estimator.hpp"
#include "pvcoat/sim/coating_scenario.hpp"
#include "support/alloc_counter.hpp"

namespace {

using pvcoat::Status;
using pvcoat::mission::Reason;
using pvcoat::mission::Stage;
namespace mission = pvcoat::mission;
namespace sim = pvcoat::sim;
using V3 = Eigen::Vector3d;

pvcoat::geometry::Panel<double> panel_at(const V3& c, double length, double width, double tilt_rad) {
  pvcoat::geometry::Panel<double> p;
  EXPECT_EQ(p.from_centre(c, width, length, tilt_rad), Status::kOk);
  return p;
}

// --- stage manager rules the mission relies on --------------------------------

TEST(StageManager, EstimatorFaultDoesNotReenterAbortSoTheLandedRuleCanFire) {
  mission::StageManager<double> sm;
  ASSERT_EQ(sm.configure({}), Status::kOk);
  mission::StageInputs<double> in;
  mission::StageOutput<double> out;
  in.start_command = true;
  ASSERT_EQ(sm.step(in, out), Status::kOk);
  ASSERT_EQ(out.stage, Stage::kTakeoff);
  in.start_command = false;
  in.estimator_healthy = false;
  in.t_s = 1.0;
  in.p_w = V3(0, 0, 1.0);
  ASSERT_EQ(sm.step(in, out), Status::kOk);
  ASSERT_EQ(out.stage, Stage::kAbort);
  // Still unhealthy: no new transition, the hold point and time stay.
  in.t_s = 2.0;
  in.p_w = V3(0, 0, 0.5);
  ASSERT_EQ(sm.step(in, out), Status::kOk);
  EXPECT_FALSE(out.changed);
  EXPECT_DOUBLE_EQ(out.hold_w.z(), 1.0);
  EXPECT_DOUBLE_EQ(out.time_in_stage_s, 1.0);
  // On the ground: landed even though the estimator is still unhealthy.
  in.t_s = 3.0;
  in.p_w = V3(0, 0, 0.05);
  ASSERT_EQ(sm.step(in, out), Status::kOk);
  EXPECT_EQ(out.stage, Stage::kIdle);
  EXPECT_EQ(out.reason, Reason::kLanded);
}

TEST(StageManager, PathFailureReturnsHomeFromApproachAndCoat) {
  for (const Stage from : {Stage::kApproach, Stage::kCoat}) {
    mission::StageManager<double> sm;
    ASSERT_EQ(sm.configure({}), Status::kOk);
    mission::StageInputs<double> in;
    mission::StageOutput<double> out;
    in.start_command = true;
    ASSERT_EQ(sm.step(in, out), Status::kOk);
    in.start_command = false;
    in.t_s = 1;
    in.p_w = V3(0, 0, 1.5);
    ASSERT_EQ(sm.step(in, out), Status::kOk);  // -> Search
    in.t_s = 2;
    in.panel_converged = true;
    ASSERT_EQ(sm.step(in, out), Status::kOk);  // -> Approach
    if (from == Stage::kCoat) {
      in.t_s = 3;
      in.approach_finished = true;
      ASSERT_EQ(sm.step(in, out), Status::kOk);
    }
    ASSERT_EQ(out.stage, from);
    in.t_s = 4;
    in.path_failed = true;
    ASSERT_EQ(sm.step(in, out), Status::kOk);
    EXPECT_EQ(out.stage, Stage::kReturn);
    EXPECT_EQ(out.reason, Reason::kPathFailed);
  }
}

// --- the flight-side composition without the simulator -------------------------

/// What a downward depth camera at T_wc sees of the panel: an organised cloud
/// (camera frame, NaN off the panel) and the panel's pixel box, computed here
/// by ray casting independently of sim::DepthCamera.
struct HandCamera {
  static constexpr int kW = 96, kH = 72;
  std::array<Eigen::Vector3d, kW * kH> cloud;
  pvcoat::perception::PixelBox box;
  bool render(const pvcoat::geometry::Panel<double>& panel, const Eigen::Matrix3d& R_wc, const V3& p_wc) {
    const double f = 0.5 * kW / std::tan(0.5 * 87.0 * pvcoat::kPi<double> / 180.0);
    const V3 n = panel.plane().normal_w;
    const double d = panel.plane().offset_m;
    int u0 = kW, v0 = kH, u1 = -1, v1 = -1;
    for (int v = 0; v < kH; ++v) {
      for (int u = 0; u < kW; ++u) {
        const V3 ray((u + 0.5 - 0.5 * kW) / f, (v + 0.5 - 0.5 * kH) / f, 1.0);
        const V3 rw = R_wc * ray;
        const double lam = (d - n.dot(p_wc)) / n.dot(rw);
        const V3 hit = p_wc + lam * rw;
        auto& c = cloud[static_cast<std::size_t>(v * kW + u)];
        if (lam > 0 && panel.footprint().contains(hit.head<2>())) {
          c = lam * ray;
          u0 = std::min(u0, u), v0 = std::min(v0, v), u1 = std::max(u1, u), v1 = std::max(v1, v);
        } else {
          c.setConstant(std::numeric_limits<double>::quiet_NaN());
        }
      }
    }
    box = {u0, v0, u1 + 1, v1 + 1};
    return u1 >= 0 && u0 > 0 && v0 > 0 && u1 < kW - 1 && v1 < kH - 1;
  }
};

template <typename S>
using HandMassT = pvcoat::payload::BlowdownMassEstimator<S>;
template <typename S>
using HandMissionT = mission::CoatingMission<S, mission::ExternalNavigation<S>, HandMassT<S>>;
using HandMission = HandMissionT<double>;

struct HandFlight {
  std::vector<Stage> stages{Stage::kIdle};
  double valve_s_outside_coat = 0.0, valve_s = 0.0;
  double valve_s_off_panel = 0.0;  // valve open with the vehicle not above the planned panel
  std::size_t allocations = 0;
  long non_finite = 0;
};

/// A perfect vehicle (it is wherever the mission's setpoint says; while
/// coating, lag_s times the setpoint's velocity behind it: a first-order
/// tracking lag) flown from the start command to the landing, the camera
/// rendered by HandCamera (in double; the cloud handed over in S). after(t,
/// out, e) runs after each step with the estimate of the next one.
template <typename S, typename After>
HandFlight fly_by_hand(HandMissionT<S>& m, const pvcoat::geometry::Panel<double>& panel,
                       const mission::CoatingMissionOptions<S>& o, double dt, double lag_s, After&& after) {
  using V3S = pvcoat::Vector3<S>;
  HandFlight f;
  mission::NavigationEstimate<S> e;
  e.p_w = V3S(S(0), S(0), S(0.1));
  e.healthy = true;
  auto cam = std::make_unique<HandCamera>();
  auto cloud = std::make_unique<std::array<V3S, HandCamera::kW * HandCamera::kH>>();
  mission::MissionOutput<S> out;
  for (int k = 0; k < 200000; ++k) {
    const double t = 100.0 + k * dt;  // any clock: the mission counts from its first step
    e.t_s = t;
    EXPECT_EQ(m.navigation().set(e), Status::kOk);
    mission::MissionCommands cmd;
    cmd.start = k == 10;
    Status st = Status::kOk;
    f.allocations += pvcoat::testing::allocations_in([&] { st = m.step(t, cmd, out); });
    EXPECT_EQ(st, Status::kOk);
    if (out.stage.changed) f.stages.push_back(out.stage.stage);
    if (out.valve_open) (out.stage.stage == Stage::kCoat ? f.valve_s : f.valve_s_outside_coat) += dt;
    if (!pvcoat::all_finite(out.omega_rad_s) || !pvcoat::all_finite(out.setpoint.p_w)) ++f.non_finite;
    pvcoat::geometry::Panel<S> planned;
    if (out.valve_open && m.planned_panel(planned) == Status::kOk &&
        !planned.footprint().contains(e.p_w.template head<2>())) {
      f.valve_s_off_panel += dt;
    }
    e.p_w = out.stage.stage == Stage::kIdle ? e.p_w : out.setpoint.p_w;
    e.v_w = out.stage.stage == Stage::kIdle ? V3S::Zero() : out.setpoint.v_w;
    if (out.stage.stage == Stage::kCoat) e.p_w -= S(lag_s) * e.v_w;
    after(t, out, e);
    if (k % 250 == 0 && out.stage.stage == Stage::kSearch) {
      const Eigen::Matrix3d R_wc = o.R_bc.template cast<double>();  // level body: the mounting
      if (cam->render(panel, R_wc, (e.p_w + o.p_bc).template cast<double>())) {
        for (std::size_t i = 0; i < cloud->size(); ++i) (*cloud)[i] = cam->cloud[i].template cast<S>();
        pvcoat::perception::DetectionReport<S> rep;
        (void)m.detect(cloud->data(), HandCamera::kW, HandCamera::kH, cam->box, rep);
      }
    }
    if (k > 20 && out.stage.stage == Stage::kIdle) break;
  }
  return f;
}

template <typename S>
HandFlight fly_by_hand(HandMissionT<S>& m, const pvcoat::geometry::Panel<double>& panel,
                       const mission::CoatingMissionOptions<S>& o, double dt, double lag_s = 0.0) {
  return fly_by_hand(m, panel, o, dt, lag_s,
                     [](double, const mission::MissionOutput<S>&, const mission::NavigationEstimate<S>&) {});
}

template <typename S = double>
std::unique_ptr<HandMissionT<S>> hand_mission(const mission::CoatingMissionOptions<S>& o) {
  HandMassT<S> mass;
  EXPECT_EQ(mass.configure(pvcoat::payload::TankSpec<S>{}, pvcoat::payload::BlowdownParams<S>{},
                           pvcoat::payload::ValveLatency<S>{S(0.01), S(0.02)}),
            Status::kOk);
  auto m = std::make_unique<HandMissionT<S>>(mission::ExternalNavigation<S>{}, mass);
  EXPECT_EQ(m->configure(pvcoat::model::paper_vehicle<S>(), o), Status::kOk);
  return m;
}

template <typename S = double>
mission::CoatingMissionOptions<S> hand_options() {
  mission::CoatingMissionOptions<S> o;
  o.search_point_w = pvcoat::Vector3<S>(S(2.1), S(0.1), S(2.2));
  o.perception.corners.expected_length_m = S(1.0);
  o.perception.corners.expected_width_m = S(0.6);
  return o;
}

const std::vector<Stage> kWholeMission = {Stage::kIdle, Stage::kTakeoff, Stage::kSearch, Stage::kApproach,
                                          Stage::kCoat, Stage::kReturn,  Stage::kLand,   Stage::kIdle};

TEST(CoatingMission, HandFedEstimatesFlyEveryStageWithoutAllocatingAndOpenTheValveOnlyWhileCoating) {
  const auto panel = panel_at(V3(2.0, 0.0, 0.6), 1.0, 0.6, 0.2);
  const auto o = hand_options();
  auto m = hand_mission(o);
  const double dt = 0.002;
  const HandFlight f = fly_by_hand(*m, panel, o, dt);
  EXPECT_EQ(f.stages, kWholeMission);
  EXPECT_EQ(f.allocations, 0u);
  EXPECT_EQ(f.non_finite, 0);
  EXPECT_EQ(f.valve_s_outside_coat, 0.0);
  // The planned valve time: every sweep's window, as the path computes it.
  double planned = 0.0;
  for (int i = 0; i < m->path().sweep_count(); ++i) {
    planned += m->path().valve_window(i).close_cmd_s - m->path().valve_window(i).open_cmd_s;
  }
  EXPECT_NEAR(f.valve_s, planned, 2 * dt * m->path().sweep_count());
  EXPECT_EQ(m->liquid_status(), Status::kNotInitialized);  // one speed: no liquid plan
  // The plan was made over the estimated panel, which is the true one here to
  // the perception pipeline's accuracy on a noiseless cloud (1 cm: the pixel
  // footprint at 1.6 m is 2.3 cm, corners come from the inliers' outline).
  pvcoat::geometry::Panel<double> planned_panel;
  ASSERT_EQ(m->planned_panel(planned_panel), Status::kOk);
  for (const auto& c : planned_panel.corners_w()) {
    double best = 1e9;
    for (const auto& tc : panel.corners_w()) best = std::min(best, (c - tc).norm());
    EXPECT_LT(best, 0.03);
  }
}

TEST(CoatingMission, RangefinderMovesThePlanWithTheNavigationFramesDriftAndRefusesWhatItCannotUse) {
  // The navigation frame jumps dz_frame up when Coat begins (a VIO drift
  // after the plan was made): the vehicle, perfect in its own frame, is
  // truly dz_frame below where it believes. A level downward rangefinder
  // reads the vertical height of its mount above the panel the plan was made
  // on (geometry/plane.hpp height_above_m: for a vertical beam it is the
  // range), so the only disagreement is the frame's. Surface tracking must
  // move the plan up by dz_frame: true height = planned height.
  const auto panel = panel_at(V3(2.0, 0.0, 0.6), 1.0, 0.6, 0.2);
  auto o = hand_options();
  o.valve_trigger = mission::ValveTrigger::kEstimatedPosition;
  // More than the sweep spacing: the valve keyed to the estimate must look
  // for the vehicle on the moved sweep line.
  const double dz_frame = 0.08, dt = 0.002;
  ASSERT_GT(dz_frame, o.coverage.swath_m);
  auto m = hand_mission(o);
  pvcoat::geometry::Panel<double> planned;
  long fed = 0, used = 0, refused_search = 0;
  double last_offset = 0.0, worst_late_error = -1.0;
  std::size_t allocations = 0;
  V3 stepped = V3::Zero();  // the estimate the mission stepped with (the reading is taken there)
  const HandFlight f = fly_by_hand(*m, panel, o, dt, 0.0, [&](double t, const mission::MissionOutput<double>& out,
                                                              const mission::NavigationEstimate<double>& e) {
    const V3 at = stepped;
    stepped = e.p_w;
    const long k = std::lround((t - 100.0) / dt);
    if (k % 10 != 0) return;  // 50 Hz
    const bool coat = out.stage.stage == Stage::kCoat;
    if (out.stage.stage == Stage::kSearch) {
      refused_search += m->observe_range(t, 0.5) == Status::kNotInitialized ? 1 : 0;
      return;
    }
    if (!coat || m->planned_panel(planned) != Status::kOk) return;
    const V3 mount = at - V3(0, 0, dz_frame) + o.rangefinder_p_b;
    const double r = planned.height_above_m(mount);
    if (!planned.footprint().contains(mount.head<2>()) || !(r > 0.0)) return;
    ++fed;
    // A reading 0.3 m long (through a gap to the ground) is refused.
    EXPECT_EQ(m->observe_range(t, r + 0.3), Status::kOutOfRange);
    EXPECT_EQ(m->observe_range(t, std::nan("")), Status::kNonFinite);
    EXPECT_EQ(m->observe_range(t, -1.0), Status::kInvalidParameter);
    Status st = Status::kOk;
    allocations += pvcoat::testing::allocations_in([&] { st = m->observe_range(t, r); });
    if (st == Status::kOk) {
      ++used;
      EXPECT_EQ(m->observe_range(t, r), Status::kOutOfOrder);  // the same reading twice
    }
    if (used > 500) {
      // After 10 tau of readings (50 Hz) over the panel: the true height above the
      // planned panel is the plan's (setpoint less the shift, in the frame).
      const V3 truth = e.p_w - V3(0, 0, dz_frame);
      const double planned_h = planned.height_above_m(out.setpoint.p_w - V3(0, 0, out.surface_offset_m));
      worst_late_error = std::max(worst_late_error, std::abs(planned.height_above_m(truth) - planned_h));
    }
    last_offset = out.surface_offset_m;
  });
  EXPECT_EQ(f.stages, kWholeMission);
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(refused_search, 0);
  ASSERT_GT(fed, 100);
  // Readings whose beam meets the panel within the edge margin are refused.
  EXPECT_LT(used, fed);
  EXPECT_GT(used, fed / 2);
  EXPECT_NEAR(last_offset, dz_frame, 1e-4);
  // e^-10 of the jump is left after 10 tau.
  EXPECT_GE(worst_late_error, 0.0);  // measured at all
  EXPECT_LT(worst_late_error, 1e-5);
  // Without readings nothing moves; the valve opened over the panel as long
  // with the moved plan as without it (to 2 % of the valve time).
  auto quiet = hand_mission(o);
  double quiet_offset = 1.0;
  const HandFlight q = fly_by_hand(*quiet, panel, o, dt, 0.0,
                    [&](double, const mission::MissionOutput<double>& out, const mission::NavigationEstimate<double>&) {
                      if (out.stage.stage == Stage::kCoat) quiet_offset = out.surface_offset_m;
                    });
  EXPECT_EQ(quiet_offset, 0.0);
  ASSERT_GT(q.valve_s, 1.0);
  EXPECT_NEAR(f.valve_s, q.valve_s, 0.02 * q.valve_s);
}

TEST(CoatingMission, RangefinderEdgeCrossingsMoveThePlanAlongTheSweepsWithTheFramesDrift) {
  // The navigation frame jumps dx_frame along the sweeps when Coat begins:
  // the vehicle, perfect in its own frame, is truly dx_frame behind where it
  // believes along the path's sweep axis. The beam reads the panel the plan
  // was made on, or the ground beside it (sim::true_range_m), from the TRUE
  // mount. Each sweep's two edge crossings then lie dx_frame from the
  // planned edges in the frame: edge tracking must move the plan by
  // dx_frame, so the valve keyed to the estimate opens over the true panel.
  const auto panel = panel_at(V3(2.0, 0.0, 0.6), 1.0, 0.6, 0.2);
  auto o = hand_options();
  o.valve_trigger = mission::ValveTrigger::kEstimatedPosition;
  const double dx_frame = 0.06, dt = 0.002, reading_dt = 0.02;
  ASSERT_LT(dx_frame, o.edge_gate_m);
  const auto fly = [&](bool tracking, double& last_du, long& crossings) {
    auto opt = o;
    opt.edge_tracking = tracking;
    auto m = hand_mission(opt);
    pvcoat::geometry::Panel<double> planned;
    V3 stepped = V3::Zero();
    double off_panel_s = 0.0, du_prev = 0.0;
    crossings = 0;
    const HandFlight f = fly_by_hand(*m, panel, opt, dt, 0.0, [&](double t, const mission::MissionOutput<double>& out,
                                                                  const mission::NavigationEstimate<double>& e) {
      const V3 at = stepped;
      stepped = e.p_w;
      if (out.stage.stage != Stage::kCoat || m->planned_panel(planned) != Status::kOk) return;
      const V3 shift = dx_frame * m->path().sweep_axis_w();
      // The valve open with the true vehicle (the jet straight below it) off
      // the panel by more than its open lead at the sweep speed (1.5 cm) and
      // the reading spacing: liquid on the ground.
      const V3 truth = at - shift;
      if (out.valve_open && planned.footprint().max_edge_distance(truth.head<2>()) > 0.02) off_panel_s += dt;
      const long k = std::lround((t - 100.0) / dt);
      if (k % 10 != 0) return;  // 50 Hz
      const double r = sim::true_range_m(planned, 0.0, truth + o.rangefinder_p_b, V3(0, 0, -1));
      if (!std::isfinite(r)) return;
      (void)m->observe_range(t, r);
      // A second reading at the same time is not a crossing.
      (void)m->observe_range(t, r + 0.5);
      if (out.along_track_offset_m != du_prev) ++crossings;
      du_prev = out.along_track_offset_m;
    });
    EXPECT_EQ(f.stages, kWholeMission);
    EXPECT_EQ(f.allocations, 0u);
    last_du = du_prev;
    return off_panel_s;
  };
  double du = 0.0, du_off = 1.0;
  long crossings = 0, crossings_off = 0;
  const double off_tracked = fly(true, du, crossings);
  const double off_untracked = fly(false, du_off, crossings_off);
  EXPECT_EQ(du_off, 0.0);
  EXPECT_EQ(crossings_off, 0);
  // Two crossings per sweep; the gain halves the error at each.
  EXPECT_GE(crossings, 8);
  // Each crossing is known to half the distance between readings (3 mm at
  // the 0.3 m/s sweep speed and 50 Hz).
  EXPECT_NEAR(du, dx_frame, 0.5 * o.coverage.sweep_speed_m_s * reading_dt + 1e-4);
  // Without tracking the valve opens (dx_frame - 2 cm) / v = 0.13 s early at
  // every sweep's lower end; with it only until the first crossings.
  ASSERT_GT(off_untracked, 0.5);
  EXPECT_LT(off_tracked, 0.25 * off_untracked);
}

TEST(CoatingMission, DepthFramesReanchorThePlanInTheDriftedFrameAndRefuseWhatTheyCannotUse) {
  // The navigation frame jumps dz_frame up when Approach begins (the VIO
  // drift of the descent). The depth camera, at the TRUE pose (dz_frame below
  // the estimate), sees the panel dz_frame higher than planned in the frame:
  // every point's vertical residual, hence the median, is the jump. The
  // offset follows it as the first-order filter of one source: the first
  // frame counts the 1 s gap cap, each next one its 0.5 s, so after n frames
  // dz_frame * exp(-(1 + 0.5 (n - 1)) / tau) is left.
  const auto panel = panel_at(V3(2.0, 0.0, 0.6), 1.0, 0.6, 0.2);
  const auto o = hand_options();
  const double dz_frame = 0.06, dt = 0.002, tau = o.surface_tau_s;
  auto m = hand_mission(o);
  auto cam = std::make_unique<HandCamera>();
  long used = 0, refused_search = 0;
  double worst_filter_error = -1.0;
  std::size_t allocations = 0;
  V3 stepped = V3::Zero();
  const HandFlight f = fly_by_hand(*m, panel, o, dt, 0.0, [&](double t, const mission::MissionOutput<double>& out,
                                                              const mission::NavigationEstimate<double>& e) {
    const V3 at = stepped;
    stepped = e.p_w;
    if (std::lround((t - 100.0) / dt) % 250 != 0) return;  // 2 Hz
    const Stage st = out.stage.stage;
    if (st == Stage::kSearch) {
      refused_search += m->observe_depth(t, cam->cloud.data(), HandCamera::kW, HandCamera::kH) ==
                                Status::kNotInitialized ? 1 : 0;
      return;
    }
    if (st != Stage::kApproach && st != Stage::kCoat) return;
    EXPECT_EQ(m->observe_depth(t, nullptr, HandCamera::kW, HandCamera::kH), Status::kInvalidParameter);
    EXPECT_EQ(m->observe_depth(t, cam->cloud.data(), 0, HandCamera::kH), Status::kInvalidParameter);
    const V3 p_wc_true = at - V3(0, 0, dz_frame) + o.p_bc;  // level body: R_wc is the mounting
    // The ground 0.6 m below the panel: every point outside the gate.
    (void)cam->render(panel_at(V3(2.0, 0.0, 0.0), 1.0, 0.6, 0.2), o.R_bc, p_wc_true);
    EXPECT_EQ(m->observe_depth(t, cam->cloud.data(), HandCamera::kW, HandCamera::kH), Status::kOutOfRange);
    (void)cam->render(panel, o.R_bc, p_wc_true);
    Status s = Status::kOk;
    allocations += pvcoat::testing::allocations_in(
        [&] { s = m->observe_depth(t, cam->cloud.data(), HandCamera::kW, HandCamera::kH); });
    if (s != Status::kOk) return;
    ++used;
    EXPECT_EQ(m->observe_depth(t, cam->cloud.data(), HandCamera::kW, HandCamera::kH), Status::kOutOfOrder);
    // The compensator's panel carries the offset at once: a plane moved up by
    // dz has offset + n_z dz (geometry/plane.hpp).
    pvcoat::geometry::Panel<double> planned;
    ASSERT_EQ(m->planned_panel(planned), Status::kOk);
    const auto& shifted = m->cascade().compensation().surface().plane();
    const double dz = (shifted.offset_m - planned.plane().offset_m) / planned.plane().normal_w.z();
    const double expected = dz_frame * (1.0 - std::exp(-(1.0 + 0.5 * double(used - 1)) / tau));
    worst_filter_error = std::max(worst_filter_error, std::abs(dz - expected));
  });
  EXPECT_EQ(f.stages, kWholeMission);
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(refused_search, 0);
  ASSERT_GT(used, 10);
  // The planned plane comes from a noiseless cloud: 1 mm bounds its vertical error.
  EXPECT_GE(worst_filter_error, 0.0);
  EXPECT_LT(worst_filter_error, 1e-3);
}

TEST(CoatingMission, LiquidAwarePlanReleasesTheTargetFilmFromTheEstimatorsTank) {
  const auto panel = panel_at(V3(2.0, 0.0, 0.6), 1.0, 0.6, 0.2);
  auto o = hand_options();
  o.liquid_aware = true;
  o.application.policy = pvcoat::planning::LiquidPolicy::kTargetFilm;
  o.application.film_um = 140.0;  // 0.6 m^2 of panel: 84 ml of the 150, speeds 0.41 -> 0.24 m/s
  auto m = hand_mission(o);
  const double before_m3 = m->mass_estimator().remaining_liquid_m3();
  const double dt = 0.002;
  const HandFlight f = fly_by_hand(*m, panel, o, dt);
  EXPECT_EQ(f.stages, kWholeMission);
  EXPECT_EQ(f.allocations, 0u);  // the liquid plan is made inside step(): no heap either
  EXPECT_EQ(f.non_finite, 0);
  ASSERT_EQ(m->liquid_status(), Status::kOk);
  const auto& lp = m->liquid_plan();
  EXPECT_EQ(lp.sweeps_fed, m->path().sweep_count());
  EXPECT_EQ(lp.speed_limited, 0);
  // The path flies the budget's speeds (flow time L / v at cruise) ...
  for (int i = 0; i < m->path().flown_sweep_count(); ++i) {
    const auto& w = m->path().valve_window(i);
    EXPECT_NEAR(w.flow_s, w.on_panel_m / lp.speed_m_s[static_cast<std::size_t>(w.sweep)], 1e-9);
  }
  EXPECT_LT(lp.speed_m_s[static_cast<std::size_t>(lp.sweeps - 1)], 0.8 * lp.speed_m_s[0]);
  // ... and the tank, as the mission's own estimator counts it, releases the
  // film over the strips: the valve's opening delay (10 ms) lengthens each
  // sweep's flow by its close-open difference, and the step quantises the
  // commands to dt at either end.
  double strips_m2 = 0.0, slack_m3 = 0.0;
  for (int i = 0; i < m->path().flown_sweep_count(); ++i) {
    strips_m2 += m->path().sweep_spacing_m() * m->path().valve_window(i).on_panel_m;
  }
  const double q0 = pvcoat::payload::BlowdownModel<double>{}.flow_m3_s(pvcoat::payload::BlowdownModel<double>{}.initial_state());
  slack_m3 = m->path().flown_sweep_count() * q0 * (0.01 + 2 * dt);
  const double released = before_m3 - m->mass_estimator().remaining_liquid_m3();
  EXPECT_NEAR(released, 140e-6 * strips_m2, slack_m3);
  EXPECT_EQ(f.valve_s_outside_coat, 0.0);
}

TEST(CoatingMission, ValveKeyedToTheEstimateSpraysWhereTheLaggingVehicleIs) {
  // The vehicle 0.67 s behind its setpoint, 20 cm at the 0.3 m/s sweeps
  // (paper E4's outdoor flight lagged 29 cm RMS along its sweeps): the plan's
  // windows open the valve while the jet is still short of the panel, for
  // 0.67 s of every sweep; keyed to the estimate, the valve opens only
  // open_lead_s (0.05 s) before the vehicle itself crosses the edge.
  const auto panel = panel_at(V3(2.0, 0.0, 0.6), 1.0, 0.6, 0.2);
  const double dt = 0.002, lag = 0.2 / 0.3;
  auto o = hand_options();
  auto by_time = hand_mission(o);
  const HandFlight ft = fly_by_hand(*by_time, panel, o, dt, lag);
  o.valve_trigger = mission::ValveTrigger::kEstimatedPosition;
  auto by_pos = hand_mission(o);
  const HandFlight fp = fly_by_hand(*by_pos, panel, o, dt, lag);
  EXPECT_EQ(ft.stages, kWholeMission);
  EXPECT_EQ(fp.stages, kWholeMission);
  EXPECT_EQ(fp.allocations, 0u);
  const int sweeps = by_pos->path().sweep_count();
  ASSERT_EQ(by_time->path().sweep_count(), sweeps);
  const double v = o.coverage.sweep_speed_m_s;
  EXPECT_GT(ft.valve_s_off_panel, 0.8 * sweeps * lag);
  EXPECT_LT(fp.valve_s_off_panel, sweeps * (o.coverage.open_lead_s + 2 * dt));
  // About the same spraying time: each sweep crosses the same panel at the
  // sweep speed, but the lagging vehicle catches up while the setpoint brakes
  // in the overrun (at up to v + lag a), so the last centimetres go faster.
  const double crossing_s = 0.6 / v;  // the panel's 0.6 m side is swept
  EXPECT_NEAR(fp.valve_s, sweeps * crossing_s, 0.1 * sweeps * crossing_s);
  EXPECT_NEAR(ft.valve_s, sweeps * crossing_s, 0.1 * sweeps * crossing_s);
  EXPECT_EQ(fp.valve_s_outside_coat, 0.0);
}

TEST(CoatingMission, FloatMissionFliesTheLiquidAwarePlanKeyedToTheEstimate) {
  // The whole flight side in float: same stages, no heap, nothing
  // non-finite, a fed liquid plan, the valve over the panel.
  const auto panel = panel_at(V3(2.0, 0.0, 0.6), 1.0, 0.6, 0.2);
  auto o = hand_options<float>();
  o.liquid_aware = true;
  o.application.policy = pvcoat::planning::LiquidPolicy::kTargetFilm;
  o.application.film_um = 140.0f;
  o.valve_trigger = mission::ValveTrigger::kEstimatedPosition;
  auto m = hand_mission<float>(o);
  const double dt = 0.002;
  // The path clock is double in a float mission too: after n steps along the
  // path it reads n dt (a float sum of 2 ms steps is about 0.05 % off beyond
  // 16 s: 8 ms per 16 s, far outside the bound).
  long path_steps = 0;
  double path_clock_s = -1.0;
  const HandFlight f = fly_by_hand<float>(
      *m, panel, o, dt, 0.0,
      [&](double, const mission::MissionOutput<float>& out, const mission::NavigationEstimate<float>&) {
        if (out.stage.follow_path && out.path_time_s >= 0.0) {
          ++path_steps;
          path_clock_s = out.path_time_s;
        }
      });
  ASSERT_GT(double(path_steps) * dt, 16.0);
  EXPECT_NEAR(path_clock_s, double(path_steps) * dt, 1e-6);
  EXPECT_EQ(f.stages, kWholeMission);
  EXPECT_EQ(f.allocations, 0u);
  EXPECT_EQ(f.non_finite, 0);
  EXPECT_EQ(m->liquid_status(), Status::kOk);
  EXPECT_EQ(m->liquid_plan().sweeps_fed, m->path().sweep_count());
  EXPECT_GT(f.valve_s, 0.0);
  EXPECT_LT(f.valve_s_off_panel, m->path().sweep_count() * (double(o.coverage.open_lead_s) + 2 * dt));
  EXPECT_EQ(f.valve_s_outside_coat, 0.0);
}

// --- a job in several sorties: a tank that feeds part of the panel -----------

/// One sortie's valve openings: how long each lasted, the mean estimate and
/// the estimate's extent along the sweep axis while open (the hand
/// vehicle is where the estimate says).
struct Opening {
  double s = 0.0, extent_m = 0.0;
  V3 mean = V3::Zero();
};
struct Sortie {
  std::vector<Stage> stages{Stage::kIdle};
  std::vector<Opening> openings;
  double released_m3 = 0.0;
  std::size_t allocations = 0;
  long refill_refused_airborne = 0, valve_outside_coat = 0, armed_steps = 0;
};

/// One sortie from the pad (the operator carries the vehicle back to it):
/// start at the 10th step, fly by hand (fly_by_hand's perfect vehicle),
/// until back in Idle. abort_in_opening >= 0 aborts one second into that
/// valve opening of the sortie. t is the caller's clock, carried on.
template <typename S>
Sortie fly_sortie(HandMissionT<S>& m, const pvcoat::geometry::Panel<double>& panel,
                  const mission::CoatingMissionOptions<S>& o, double dt, double& t, int abort_in_opening = -1,
                  int max_steps = 400000) {
  using V3S = pvcoat::Vector3<S>;
  Sortie f;
  mission::NavigationEstimate<S> e;
  e.p_w = V3S(S(0), S(0), S(0.1));
  e.healthy = true;
  auto cam = std::make_unique<HandCamera>();
  auto cloud = std::make_unique<std::array<V3S, HandCamera::kW * HandCamera::kH>>();
  mission::MissionOutput<S> out;
  const double before_m3 = double(m.mass_estimator().remaining_liquid_m3());
  bool open = false;
  Opening cur;
  long n_open = 0;
  double u_lo = 0.0, u_hi = 0.0;
  for (int k = 0; k < max_steps; ++k) {
    t += dt;
    e.t_s = t;
    EXPECT_EQ(m.navigation().set(e), Status::kOk);
    mission::MissionCommands cmd;
    cmd.start = k == 10;
    cmd.abort = abort_in_opening >= 0 && open && int(f.openings.size()) == abort_in_opening && cur.s >= 1.0;
    Status st = Status::kOk;
    f.allocations += pvcoat::testing::allocations_in([&] { st = m.step(t, cmd, out); });
    EXPECT_EQ(st, Status::kOk);
    if (out.stage.changed) f.stages.push_back(out.stage.stage);
    if (out.armed) ++f.armed_steps;
    if (out.valve_open && out.stage.stage != Stage::kCoat) ++f.valve_outside_coat;
    const V3 p = e.p_w.template cast<double>();  // the estimate this step flew on
    const double u = p.dot(m.path().sweep_axis_w().template cast<double>());
    if (out.valve_open) {
      if (!open) {
        cur = Opening{};
        n_open = 0;
        u_lo = u_hi = u;
      }
      open = true;
      cur.s += dt;
      cur.mean += p;
      ++n_open;
      u_lo = std::min(u_lo, u);
      u_hi = std::max(u_hi, u);
    } else if (open) {
      open = false;
      cur.mean /= double(n_open);
      cur.extent_m = u_hi - u_lo;
      f.openings.push_back(cur);
    }
    // A refill while the sortie is flown is refused and changes nothing.
    if (out.stage.stage == Stage::kCoat && k % 1000 == 0) {
      const S v = m.mass_estimator().remaining_liquid_m3();
      if (m.refill(t, S(150e-6)) == Status::kNotInitialized && m.mass_estimator().remaining_liquid_m3() == v) {
        ++f.refill_refused_airborne;
      }
    }
    e.p_w = out.stage.stage == Stage::kIdle ? e.p_w : out.setpoint.p_w;
    e.v_w = out.stage.stage == Stage::kIdle ? V3S::Zero() : out.setpoint.v_w;
    if (k % 250 == 0 && out.stage.stage == Stage::kSearch) {
      const Eigen::Matrix3d R_wc = o.R_bc.template cast<double>();
      if (cam->render(panel, R_wc, (e.p_w + o.p_bc).template cast<double>())) {
        for (std::size_t i = 0; i < cloud->size(); ++i) (*cloud)[i] = cam->cloud[i].template cast<S>();
        pvcoat::perception::DetectionReport<S> rep;
        (void)m.detect(cloud->data(), HandCamera::kW, HandCamera::kH, cam->box, rep);
      }
    }
    if (k > 20 && out.stage.stage == Stage::kIdle) break;
  }
  EXPECT_FALSE(open);
  f.released_m3 = before_m3 - double(m.mass_estimator().remaining_liquid_m3());
  return f;
}

/// A tank that cannot feed the whole panel even at the fastest sweep
/// (kFitTank flies the sweeps one load feeds): sweeps no faster than
/// 0.12 m/s release about 17 ml each over the panel's 0.6 m, 150 ml feed
/// about half of the panel's sweeps.
template <typename S>
mission::CoatingMissionOptions<S> short_tank_options() {
  auto o = hand_options<S>();
  o.liquid_aware = true;
  o.application.policy = pvcoat::planning::LiquidPolicy::kFitTank;
  o.application.film_um = S(140);
  o.application.max_sweep_speed_m_s = S(0.12);
  return o;
}

/// Which of the panel's sweeps each opening sprayed, from the geometry of a
/// path the test plans itself over the mission's planned panel (the sweep
/// line within half a spacing of the opening's mean position), and whether
/// it crossed the panel to its far edge (its extent along the sweep at
/// least the panel's length on that line less 5 cm). complete[k] and
/// partial[k] count per sweep.
template <typename S>
void sweeps_of(const HandMissionT<S>& m, const std::vector<Sortie>& sorties, std::vector<int>& complete,
               std::vector<int>& partial, int& unmatched) {
  pvcoat::geometry::Panel<S> planned;
  ASSERT_EQ(m.planned_panel(planned), Status::kOk);
  pvcoat::planning::CoveragePath<S, 256> whole;
  auto c = m.options().coverage;
  c.first_sweep = 0;
  c.sweep_limit = 0;
  ASSERT_EQ(whole.plan(planned, pvcoat::Vector3<S>(S(0), S(0), S(0.1)), c), Status::kOk);
  complete.assign(static_cast<std::size_t>(whole.sweep_count()), 0);
  partial = complete;
  unmatched = 0;
  const double half = 0.5 * double(whole.sweep_spacing_m());
  for (const Sortie& f : sorties) {
    for (const Opening& op : f.openings) {
      int best = -1;
      double best_d = 1e9;
      for (int i = 0; i < whole.leg_count(); ++i) {
        const auto& leg = whole.leg(i);
        if (leg.kind != pvcoat::planning::LegKind::kSweep) continue;
        const V3 r = op.mean - leg.start_w.template cast<double>();
        const V3 dir = leg.dir_w.template cast<double>();
        const double d = (r - r.dot(dir) * dir).norm();
        if (d < best_d) best_d = d, best = leg.sweep;
      }
      if (best < 0 || !(best_d < half)) {
        ++unmatched;
        continue;
      }
      const double L = double(whole.sweep_span(best).on_panel_m);
      ++(op.extent_m >= L - 0.05 ? complete : partial)[static_cast<std::size_t>(best)];
    }
  }
}

template <typename S>
void short_tank_job_sprays_every_sweep_once() {
  constexpr bool kFloat = std::is_same_v<S, float>;
  const auto panel = panel_at(V3(2.0, 0.0, 0.6), 1.0, 0.6, 0.2);
  const auto o = short_tank_options<S>();
  auto m = hand_mission<S>(o);
  const double dt = 0.002, fill = double(pvcoat::payload::TankSpec<S>{}.initial_liquid_m3);
  EXPECT_EQ(m->sweeps_total(), 0);
  EXPECT_EQ(m->resume_sweep(), 0);
  EXPECT_FALSE(m->panel_done());
  double t = 100.0;
  std::vector<Sortie> sorties;
  std::vector<int> flown_per_sortie;
  double planned_release_m3 = 0.0;
  for (int n = 0; n < 5 && !m->panel_done(); ++n) {
    if (n > 0) {
      // On the ground between sorties: bad refills change nothing, then a full one.
      const S left = m->mass_estimator().remaining_liquid_m3();
      const int resume = m->resume_sweep();
      EXPECT_EQ(m->refill(t, std::numeric_limits<S>::quiet_NaN()), Status::kNonFinite);
      EXPECT_EQ(m->refill(std::nan(""), S(fill)), Status::kNonFinite);
      EXPECT_EQ(m->refill(t, S(-1e-6)), Status::kOutOfRange);
      EXPECT_EQ(m->refill(t, S(2 * fill)), Status::kOutOfRange);
      EXPECT_EQ(m->refill(t - 1.0, S(fill)), Status::kOutOfOrder);  // before the last step
      EXPECT_EQ(m->mass_estimator().remaining_liquid_m3(), left);
      EXPECT_EQ(m->resume_sweep(), resume);
      EXPECT_EQ(m->stages().stage(), Stage::kIdle);
      t += 60.0;  // the refill takes a minute; the mission is not stepped meanwhile
      ASSERT_EQ(m->refill(t, S(fill)), Status::kOk);
      EXPECT_NEAR(double(m->mass_estimator().remaining_liquid_m3()), fill, kFloat ? 1e-10 : 1e-12);
    }
    const int resume_before = m->resume_sweep();
    sorties.push_back(fly_sortie(*m, panel, o, dt, t));
    const Sortie& f = sorties.back();
    EXPECT_EQ(f.stages, kWholeMission) << "sortie " << n;
    EXPECT_EQ(f.allocations, 0u);
    EXPECT_EQ(f.valve_outside_coat, 0);
    EXPECT_GT(f.refill_refused_airborne, 0);
    // Each sortie flies the sweeps its load feeds, from the resume point on.
    EXPECT_EQ(m->path().first_sweep(), resume_before);
    EXPECT_EQ(m->liquid_plan().first_sweep, resume_before);
    EXPECT_EQ(m->path().flown_sweep_count(), m->liquid_plan().sweeps_fed);
    EXPECT_EQ(m->resume_sweep(), resume_before + m->liquid_plan().sweeps_fed);
    flown_per_sortie.push_back(m->path().flown_sweep_count());
    planned_release_m3 += double(m->liquid_plan().release_m3);
  }
  ASSERT_TRUE(m->panel_done());
  const int n_sweeps = m->sweeps_total();
  ASSERT_GT(n_sweeps, 0);
  EXPECT_EQ(m->resume_sweep(), n_sweeps);
  // The tank is short: more than one sortie, the first a proper part.
  ASSERT_GE(sorties.size(), 2u);
  EXPECT_LT(flown_per_sortie[0], n_sweeps);

  // Every sweep sprayed exactly once, across the panel, none missed.
  std::vector<int> complete, partial;
  int unmatched = 0;
  sweeps_of(*m, sorties, complete, partial, unmatched);
  EXPECT_EQ(unmatched, 0);
  ASSERT_EQ(int(complete.size()), n_sweeps);
  for (int k = 0; k < n_sweeps; ++k) {
    EXPECT_EQ(complete[static_cast<std::size_t>(k)], 1) << "sweep " << k;
    EXPECT_EQ(partial[static_cast<std::size_t>(k)], 0) << "sweep " << k;
  }

  // The liquid: plan_liquid over the whole panel, load by load with a full
  // tank from where the previous load stops (planning/liquid_budget.hpp,
  // "Budget"), independently of the mission's plans.
  pvcoat::geometry::Panel<S> planned;
  ASSERT_EQ(m->planned_panel(planned), Status::kOk);
  pvcoat::planning::CoveragePath<S, 256> whole;
  auto c = o.coverage;
  ASSERT_EQ(whole.plan(planned, pvcoat::Vector3<S>(S(0), S(0), S(0.1)), c), Status::kOk);
  typename HandMissionT<S>::LiquidPlan lp;
  double predicted_m3 = 0.0;
  std::vector<int> predicted_loads;
  for (int first = 0; first < n_sweeps && predicted_loads.size() < 10;) {
    c.first_sweep = first;
    const Status ls = pvcoat::planning::plan_liquid(whole, c, m->mass_estimator().model(), S(fill), S(1),
                                                    o.application, lp);
    ASSERT_TRUE(ls == Status::kOk || ls == Status::kCapacityFull);
    ASSERT_GT(lp.sweeps_fed, 0);
    predicted_m3 += double(lp.release_m3);
    predicted_loads.push_back(lp.sweeps_fed);
    first += lp.sweeps_fed;
  }
  EXPECT_EQ(flown_per_sortie, predicted_loads);
  EXPECT_NEAR(planned_release_m3, predicted_m3, (kFloat ? 1e-5 : 1e-9) * predicted_m3);
  // What the mission's estimator counted as released: the valve's opening
  // delay (10 ms) lengthens each sweep's flow by the close-open difference
  // of the latencies, and the step quantises each command to dt at either
  // end (as LiquidAwarePlanReleasesTheTargetFilmFromTheEstimatorsTank).
  double released_m3 = 0.0;
  for (const Sortie& f : sorties) released_m3 += f.released_m3;
  const pvcoat::payload::BlowdownModel<double> bm;
  const double q0 = bm.flow_m3_s(bm.initial_state());
  EXPECT_NEAR(released_m3, predicted_m3, n_sweeps * q0 * (0.01 + 2 * dt));
  std::printf("%s: %zu sorties over %d sweeps (first %d), released %.2f ml, planned %.2f ml\n",
              kFloat ? "float" : "double", sorties.size(), n_sweeps, flown_per_sortie[0], 1e6 * released_m3,
              1e6 * predicted_m3);

  // Nothing left to coat: a start command keeps the vehicle on the ground,
  // the valve closed.
  const Sortie done = fly_sortie(*m, panel, o, dt, t, -1, 5000);
  EXPECT_EQ(done.stages, std::vector<Stage>{Stage::kIdle});
  EXPECT_EQ(done.armed_steps, 0);
  EXPECT_TRUE(done.openings.empty());
  EXPECT_EQ(done.released_m3, 0.0);
  // reset() begins a new job.
  m->reset();
  EXPECT_FALSE(m->panel_done());
  EXPECT_EQ(m->resume_sweep(), 0);
}

TEST(CoatingMission, ShortTankCoatsThePanelInSortiesWithRefillsEverySweepOnce) {
  short_tank_job_sprays_every_sweep_once<double>();
}

TEST(CoatingMission, FloatShortTankCoatsThePanelInSortiesWithRefillsEverySweepOnce) {
  short_tank_job_sprays_every_sweep_once<float>();
}

TEST(CoatingMission, SortieCutShortResumesAtTheSweepItWasSpraying) {
  // The second sortie is aborted one second into its second sweep: that
  // sweep is sprayed in part, so the next sortie must begin with it (a
  // resume point advanced when a sweep's valve opens would skip it, one
  // advanced only at a plan's end would repeat the first).
  const auto panel = panel_at(V3(2.0, 0.0, 0.6), 1.0, 0.6, 0.2);
  const auto o = short_tank_options<double>();
  auto m = hand_mission(o);
  const double dt = 0.002, fill = 150e-6;
  double t = 100.0;
  std::vector<Sortie> sorties;
  sorties.push_back(fly_sortie(*m, panel, o, dt, t));
  const int after_first = m->resume_sweep();
  ASSERT_GT(after_first, 0);
  ASSERT_EQ(m->refill(t, fill), Status::kOk);
  sorties.push_back(fly_sortie(*m, panel, o, dt, t, 1));
  const std::vector<Stage> aborted = {Stage::kIdle, Stage::kTakeoff, Stage::kSearch, Stage::kApproach,
                                      Stage::kCoat, Stage::kAbort,   Stage::kIdle};
  EXPECT_EQ(sorties.back().stages, aborted);
  ASSERT_EQ(sorties.back().openings.size(), 2u);
  EXPECT_EQ(m->resume_sweep(), after_first + 1);  // the first sweep of the sortie done, the second not
  for (int n = 0; n < 5 && !m->panel_done(); ++n) {
    ASSERT_EQ(m->refill(t, fill), Status::kOk);
    sorties.push_back(fly_sortie(*m, panel, o, dt, t));
    EXPECT_EQ(sorties.back().stages, kWholeMission);
  }
  ASSERT_TRUE(m->panel_done());
  std::vector<int> complete, partial;
  int unmatched = 0;
  sweeps_of(*m, sorties, complete, partial, unmatched);
  EXPECT_EQ(unmatched, 0);
  ASSERT_EQ(int(complete.size()), m->sweeps_total());
  for (std::size_t k = 0; k < complete.size(); ++k) {
    EXPECT_EQ(complete[k], 1) << "sweep " << k;
    // The aborted sweep has one partial opening besides.
    EXPECT_EQ(partial[k], int(k) == after_first + 1 ? 1 : 0) << "sweep " << k;
  }
}

TEST(CoatingMission, LiquidAwareNeedsAMassEstimatorWithATankModel) {
  using Mission = mission::CoatingMission<double, mission::ExternalNavigation<double>,
                                          pvcoat::payload::ConstantFlowMassEstimator<double>>;
  auto m = std::make_unique<Mission>(mission::ExternalNavigation<double>{},
                                     pvcoat::payload::ConstantFlowMassEstimator<double>{});
  auto o = hand_options();
  ASSERT_EQ(m->configure(pvcoat::model::paper_vehicle<double>(), o), Status::kOk);
  o.liquid_aware = true;
  EXPECT_EQ(m->configure(pvcoat::model::paper_vehicle<double>(), o), Status::kInvalidParameter);
  EXPECT_FALSE(m->options().liquid_aware);
  o.application.film_um = -1.0;
  auto h = hand_mission(hand_options());
  EXPECT_EQ(h->configure(pvcoat::model::paper_vehicle<double>(), o), Status::kInvalidParameter);
}

TEST(CoatingMission, OutsideForceFromTheEstimateIsFedForwardClampedAndForgottenOnTheGround) {
  // Hand-fed: level attitude, an estimated acceleration a that the level
  // thrust cannot explain, so the observer reads f = m a horizontally
  // (Newton, estimation/external_force_observer.hpp); the feed-forward is
  // -f / m = -a while it is below the limit, and the limit's length beyond.
  for (const double a_mag : {0.6, 5.0}) {
    auto o = hand_options();
    o.force_feedforward = true;
    auto m = hand_mission(o);
    mission::NavigationEstimate<double> e;
    e.p_w = V3(0, 0, 0.1);
    e.healthy = true;
    const V3 a = a_mag * V3(0.8, -0.6, 0.0);
    mission::MissionOutput<double> out;
    double t = 50.0;
    for (int k = 0; k < 1500; ++k, t += 0.002) {  // 3 s: e^-9 of the observer's lag is left
      e.t_s = t;
      e.a_w = k > 10 ? a : V3::Zero();
      ASSERT_EQ(m->navigation().set(e), Status::kOk);
      mission::MissionCommands cmd;
      cmd.start = k == 5;
      ASSERT_EQ(m->step(t, cmd, out), Status::kOk);
    }
    ASSERT_NE(out.stage.stage, Stage::kIdle);
    const double mass = m->mass_estimator().mass_kg();
    EXPECT_LT((out.force_ext_w.head<2>() - mass * a.head<2>()).norm(), 1e-3 * mass * a_mag);
    EXPECT_EQ(out.force_ext_w.z(), 0.0);  // the vertical is left to ground effect and mass
    const V3 expect = a.norm() <= o.force_feedforward_limit_m_s2 ? V3(-a) : V3(-a.normalized() * o.force_feedforward_limit_m_s2);
    EXPECT_LT((out.force_feedforward_m_s2 - expect).norm(), 1e-3 * a_mag);
    // The setpoint reported is the plan's; the cascade flew it plus the feed-forward.
    EXPECT_LT(out.setpoint.a_w.norm(), 1e-12);
    // Abort and land: back on the ground the estimate is forgotten.
    mission::MissionCommands abort;
    abort.abort = true;
    for (int k = 0; k < 20000 && out.stage.stage != Stage::kIdle; ++k, t += 0.002) {
      e.t_s = t;
      e.p_w.z() = std::max(0.0, e.p_w.z() - 0.002);
      ASSERT_EQ(m->navigation().set(e), Status::kOk);
      ASSERT_EQ(m->step(t, abort, out), Status::kOk);
    }
    EXPECT_EQ(out.stage.stage, Stage::kIdle);
    EXPECT_FALSE(m->force_observer().started());
  }
}

TEST(CoatingMission, RejectsBadTimeAndBadOptionsAndChangesNothing) {
  using Mass = pvcoat::payload::BlowdownMassEstimator<double>;
  using Mission = mission::CoatingMission<double, mission::ExternalNavigation<double>, Mass>;
  auto m = std::make_unique<Mission>(mission::ExternalNavigation<double>{}, Mass{});
  mission::MissionOutput<double> out;
  EXPECT_EQ(m->step(0.0, {}, out), Status::kNotInitialized);
  mission::CoatingMissionOptions<double> bad;
  bad.transit_speed_m_s = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(m->configure(pvcoat::model::paper_vehicle<double>(), bad), Status::kNonFinite);
  bad = {};
  bad.R_bc = 2.0 * Eigen::Matrix3d::Identity();
  EXPECT_EQ(m->configure(pvcoat::model::paper_vehicle<double>(), bad), Status::kInvalidParameter);
  bad = {};
  bad.surface_tau_s = 0.0;
  EXPECT_EQ(m->configure(pvcoat::model::paper_vehicle<double>(), bad), Status::kInvalidParameter);
  bad = {};
  bad.rangefinder_p_b.x() = std::numeric_limits<double>::infinity();
  EXPECT_EQ(m->configure(pvcoat::model::paper_vehicle<double>(), bad), Status::kNonFinite);
  EXPECT_EQ(m->observe_range(1.0, 0.3), Status::kNotInitialized);  // not configured
  ASSERT_EQ(m->configure(pvcoat::model::paper_vehicle<double>(), {}), Status::kOk);
  mission::NavigationEstimate<double> e;
  e.healthy = true;
  e.t_s = 1.0;
  ASSERT_EQ(m->navigation().set(e), Status::kOk);
  ASSERT_EQ(m->step(1.0, {}, out), Status::kOk);
  EXPECT_EQ(m->step(1.0, {}, out), Status::kOutOfOrder);
  EXPECT_EQ(m->step(std::numeric_limits<double>::infinity(), {}, out), Status::kNonFinite);
  e.q_wb.coeffs() << 0.0, 0.0, 0.0, 2.0;
  EXPECT_EQ(m->navigation().set(e), Status::kInvalidParameter);
}

// --- whole missions in the simulated world --------------------------------------

struct SimFixture : ::testing::Test {
  static sim::CoatingScenario small_panel(bool vio) {
    sim::CoatingScenario sc;
    sc.world.panel = panel_at(V3(2.0, 0.0, 0.6), 1.0, 0.6, 0.2164);  // 12.4 deg
    sc.world.wind.mean_w = V3(0.8, 0.3, 0.0);
    sc.world.wind.sigma_gust_m_s = 0.3;
    sc.navigation = vio ? sim::NavigationSource::kVio : sim::NavigationSource::kMocap;
    sc.mission.search_point_w = V3(2.1, 0.1, 2.2);
    sc.mission.perception.corners.expected_length_m = 1.0;
    sc.mission.perception.corners.expected_width_m = 0.6;
    sc.mission.stages.search_timeout_s = 20.0;
    sc.max_duration_s = 200.0;
    return sc;
  }
  static const sim::VehicleIdentification& id() {
    static const sim::VehicleIdentification v = sim::identify_vehicle(sim::CoatingScenario{}.world);
    return v;
  }
  template <typename Nav>
  static sim::CoatingReport fly(const sim::CoatingScenario& sc) {
    return sim::run_coating_mission<Nav>(sc, id(), [](const sim::CoatingSample&) {});
  }
  static bool visited(const sim::CoatingReport& r, Stage to, Reason why) {
    for (int i = 0; i < r.n_events; ++i) {
      const auto& e = r.events[static_cast<std::size_t>(i)];
      if (e.to == to && e.reason == why) return true;
    }
    return false;
  }
};

// Bounds: the plan keeps the rotors 25 cm over the plane (standoff); a
// tracking error of 10 cm (3x the paper's outdoor z RMSE) still leaves 15 cm.
// z RMSE with motion capture and compensation: below the paper's indoor E1
// figure with compensation (1.5 cm) doubled. Coverage: the world's cone wets a
// band w = 2 h tan(half angle) wide at the nozzle's height h above the panel
// (standoff less the nozzle's offset below the body), so sweeps s apart cover
// at most w / s of the panel; neighbouring sweeps whose across-track errors
// (std sigma, independent) diverge leave a further gap of
// E[max(0, e_k+1 - e_k)] = sigma / sqrt(pi) per sweep, a fraction
// sigma / (sqrt(pi) s). 10 points of margin cover the panel's edges (valve
// delays) and correlated errors.
double expected_coverage_pct(const sim::CoatingReport& r, const sim::CoatingScenario& sc) {
  const double h = sc.mission.coverage.standoff_m + sc.world.nozzle_b.z();
  const double w_cm = 100.0 * 2.0 * h * std::tan(sc.world.spray.cone_half_angle_rad);
  const double s = r.sweep_spacing_cm;
  return 100.0 * std::min(1.0, w_cm / s) * (1.0 - r.rmse_y_cm / (std::sqrt(pvcoat::kPi<double>) * s)) - 10.0;
}

TEST_F(SimFixture, MocapMissionCoatsTheWholeSmallPanelAndLands) {
  const sim::CoatingScenario sc = small_panel(false);
  const sim::CoatingReport r = fly<sim::MocapNavigation>(sc);
  ASSERT_EQ(r.status, Status::kOk);
  EXPECT_TRUE(r.landed);
  EXPECT_TRUE(visited(r, Stage::kCoat, Reason::kApproachFinished));
  EXPECT_TRUE(visited(r, Stage::kReturn, Reason::kPathFinished));
  EXPECT_TRUE(visited(r, Stage::kLand, Reason::kHomeReached));
  EXPECT_TRUE(visited(r, Stage::kIdle, Reason::kLanded));
  EXPECT_GT(r.coverage_pct, expected_coverage_pct(r, sc));
  // Every drop the tank lost is on the panel or overspray (sim/spray_deposit.hpp).
  EXPECT_NEAR(r.deposited_ml + r.overspray_ml, r.liquid_used_ml, 1e-9 * r.liquid_used_ml);
  EXPECT_LT(r.rmse_z_cm, 3.0);
  EXPECT_GT(r.min_clearance_rotor_cm, 15.0);
  EXPECT_FALSE(r.collided);
  EXPECT_EQ(r.non_finite, 0);
  EXPECT_LT(r.corner_error_max_cm, 5.0);
  // The outside-force observer reads the world's wind force (sim/wind.hpp:
  // rotor and body drag, a model the observer does not have): an estimate
  // that read nothing would leave an RMSE equal to the force's RMS, one of the
  // wrong sign twice that; its 3 rad/s low-pass lags the 2 s gusts by
  // sqrt(beta / (beta + w)) = 0.38 of their part. Bound: a third of the RMS.
  EXPECT_GT(r.wind_force_rms_n, 0.2);
  EXPECT_LT(r.wind_force_rmse_n, r.wind_force_rms_n / 3.0);
}

// With VIO the error of the estimate enters the plan (through the panel
// estimate) and the tracking; the bounds are looser: clearance 10 cm, z RMSE
// 8 cm (E4's uncompensated paper figure 8.9 cm), VIO position RMSE 15 cm.
// Coverage as above, less the strips a panel estimate shifted by the mean
// corner error e loses along both sides: e / W + e / L.
//
// The estimate's tracking error and the true one over the same samples differ
// by the estimate's own error: by Minkowski's inequality
// |rmse_z - rmse_est_z| <= rms(z_est - z_true), and the same across the sweeps.
TEST_F(SimFixture, VioMissionCoatsTheSmallPanelAndLands) {
  const sim::CoatingScenario sc = small_panel(true);
  double se_z = 0.0, se_xy = 0.0;
  long n = 0;
  const auto nav_error = [&](const sim::CoatingSample& s) {
    if (s.estimate == nullptr || s.output->stage.stage != Stage::kCoat) return;
    if (!sc.world.panel.footprint().contains(s.truth->p_w.head<2>())) return;
    const V3 d = s.estimate->p_w - s.truth->p_w;
    se_z += d.z() * d.z();
    se_xy += d.head<2>().squaredNorm();
    ++n;
  };
  const sim::CoatingReport r = sim::run_coating_mission<sim::VioNavigation>(sc, id(), nav_error);
  ASSERT_GT(n, 0);
  EXPECT_EQ(n, r.samples_over_panel);
  const double nav_z_cm = 100.0 * std::sqrt(se_z / double(n)), nav_xy_cm = 100.0 * std::sqrt(se_xy / double(n));
  EXPECT_LE(std::abs(r.rmse_z_cm - r.rmse_est_z_cm), nav_z_cm + 1e-9);
  EXPECT_LE(std::abs(r.rmse_y_cm - r.rmse_est_y_cm), nav_xy_cm + 1e-9);
  EXPECT_GT(r.rmse_est_z_cm, 0.0);
  ASSERT_EQ(r.status, Status::kOk);
  EXPECT_TRUE(r.landed);
  EXPECT_TRUE(visited(r, Stage::kReturn, Reason::kPathFinished));
  EXPECT_TRUE(visited(r, Stage::kIdle, Reason::kLanded));
  const double shift = 100.0 * (r.corner_error_mean_cm / 60.0 + r.corner_error_mean_cm / 100.0);
  EXPECT_GT(r.coverage_pct, expected_coverage_pct(r, sc) - shift);
  EXPECT_LT(r.rmse_z_cm, 8.0);
  EXPECT_GT(r.min_clearance_rotor_cm, 10.0);
  EXPECT_LT(r.vio_rmse_pos_cm, 15.0);
  EXPECT_EQ(r.non_finite, 0);
  // As with motion capture, now from the VIO's attitude and bias-corrected accelerometer.
  EXPECT_LT(r.wind_force_rmse_n, r.wind_force_rms_n / 3.0);
}

// With a downward rangefinder (sim/rangefinder.hpp) surface tracking takes
// the VIO frame's drift out of the height over the true panel: what is left
// is the tracking error, bounded as with motion capture (3 cm).
TEST_F(SimFixture, VioMissionWithARangefinderFliesAtThePlannedHeightOverTheTruePanel) {
  sim::CoatingScenario sc = small_panel(true);
  sc.world.rangefinder.fitted = true;
  const sim::CoatingReport r = fly<sim::VioNavigation>(sc);
  ASSERT_EQ(r.status, Status::kOk);
  EXPECT_TRUE(r.landed);
  EXPECT_TRUE(visited(r, Stage::kReturn, Reason::kPathFinished));
  EXPECT_LT(r.rmse_height_cm, 3.0);
  EXPECT_GT(r.min_clearance_rotor_cm, 15.0);
  EXPECT_EQ(r.non_finite, 0);
}

TEST_F(SimFixture, DetectorFailureEndsInReturnAndLandingWithTheTimeout) {
  sim::CoatingScenario sc = small_panel(false);
  sc.world.detector_off_from_s = 0.0;
  sc.world.detector_off_to_s = 1e9;
  const sim::CoatingReport r = fly<sim::MocapNavigation>(sc);
  EXPECT_TRUE(visited(r, Stage::kReturn, Reason::kTimeout));
  EXPECT_TRUE(visited(r, Stage::kIdle, Reason::kLanded));
  EXPECT_FALSE(r.coated);
  EXPECT_DOUBLE_EQ(r.liquid_used_ml, 0.0);
}

TEST_F(SimFixture, PanelOutsideTheSearchRegionTimesOut) {
  sim::CoatingScenario sc = small_panel(false);
  sc.mission.search_point_w = V3(-4.0, 3.0, 2.2);  // the site plan is wrong
  const sim::CoatingReport r = fly<sim::MocapNavigation>(sc);
  EXPECT_TRUE(visited(r, Stage::kReturn, Reason::kTimeout));
  EXPECT_TRUE(r.landed);
  EXPECT_FALSE(r.panel_planned);
}

TEST_F(SimFixture, CameraBlackoutMakesTheVioUnhealthyAbortsAndLands) {
  sim::CoatingScenario sc = small_panel(true);
  sc.world.stereo.dropout_start_s = 8.0;  // climbing to the search hover
  sc.world.stereo.dropout_end_s = 10.0;   // 4x the health monitor's 0.5 s gap
  const sim::CoatingReport r = fly<sim::VioNavigation>(sc);
  EXPECT_TRUE(visited(r, Stage::kAbort, Reason::kEstimatorFault));
  EXPECT_TRUE(visited(r, Stage::kIdle, Reason::kLanded));
  EXPECT_FALSE(r.coated);
}

TEST_F(SimFixture, TankEmptyMidPanelReturnsHome) {
  // The paper's 1.1 x 2.3 m panel at 7 cm sweeps needs ~120 s of spraying;
  // the 150 ml tank lasts ~79 s.
  sim::CoatingScenario sc;
  sc.world.panel = panel_at(V3(3.0, 0.0, 0.7), 2.3, 1.1, 0.2164);
  sc.navigation = sim::NavigationSource::kMocap;
  sc.mission.search_point_w = V3(3.0, 0.0, 3.0);
  const sim::CoatingReport r = fly<sim::MocapNavigation>(sc);
  EXPECT_TRUE(visited(r, Stage::kReturn, Reason::kTankEmpty));
  EXPECT_TRUE(r.landed);
  EXPECT_LT(r.liquid_left_ml, 15.0);  // the estimator calls it empty within 10 % of the tank
}

}  // namespace
