// coverage_plan — depth frames -> panel estimate -> coverage plan -> a
// kinematic coating flight run by the stage manager, and the spray deposit on
// the true panel.
//
// The world: a 1.1 x 2.3 m panel tilted 12.4 deg (paper E2's slope), its
// centre 0.8 m above the ground. The depth camera (sim::DepthCamera, 160 x 120,
// D455 field of view) looks straight down; the estimator gets the camera pose
// with VIO-like errors (1 cm, 0.3 deg), not the true one. Detections run at
// 2 Hz (paper Sec. III) while the vehicle searches. The vehicle is kinematic:
// it follows the coverage setpoints exactly (the closed-loop tracking error is
// the subject of paper_experiments, not of this program), so the coverage
// printed here is what planning and perception alone allow. The liquid comes
// from sim::TankPlant (its valve delays, its blowdown, empty after ~80 s) and
// lands by sim::SprayDeposit (the world's cone, droplet drift, film per 5 mm
// cell) on the true panel, in still air.
//
// Usage: coverage_plan [--seed N]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>

#include "pvcoat/pvcoat.hpp"
#include "pvcoat/sim/depth_camera.hpp"
#include "pvcoat/sim/random.hpp"
#include "pvcoat/sim/spray_deposit.hpp"
#include "pvcoat/sim/tank_plant.hpp"

namespace {

using S = double;
using V3 = pvcoat::Vector3<S>;
constexpr S kPiS = 3.14159265358979323846;

V3 step_towards(const V3& p, const V3& target, S speed, S dt) {
  const V3 d = target - p;
  const S n = d.norm();
  return n <= speed * dt ? target : V3(p + d * (speed * dt / n));
}

}  // namespace

int main(int argc, char** argv) {
  std::uint64_t seed = 1;
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::strcmp(argv[i], "--seed") == 0) seed = std::strtoull(argv[i + 1], nullptr, 10);
  }
  // True panel.
  const S tilt = 12.4 * kPiS / 180.0, yaw = 0.3;
  const V3 centre(2.0, 1.0, 0.8);
  const V3 a(std::cos(yaw), std::sin(yaw), 0.0);
  const V3 b = std::cos(tilt) * V3(-std::sin(yaw), std::cos(yaw), 0.0) + std::sin(tilt) * V3::UnitZ();
  const std::array<V3, 4> truth = {centre - 1.15 * a - 0.55 * b, centre + 1.15 * a - 0.55 * b,
                                   centre + 1.15 * a + 0.55 * b, centre - 1.15 * a + 0.55 * b};
  pvcoat::geometry::Panel<S> true_panel;
  if (true_panel.from_corners(truth) != pvcoat::Status::kOk) return 1;

  using Cam = pvcoat::sim::DepthCamera<S, 160, 120>;
  auto cam = std::make_unique<Cam>(pvcoat::sim::DepthCameraParams{}, seed);
  auto cloud = std::make_unique<Cam::Cloud>();
  auto estimator = std::make_unique<pvcoat::perception::PanelEstimator<S, 4096>>(seed);
  auto path = std::make_unique<pvcoat::planning::CoveragePath<S>>();
  auto deposit = std::make_unique<pvcoat::sim::SprayDeposit<S>>();
  pvcoat::planning::CoverageOptions<S> popt;
  if (deposit->configure(true_panel, pvcoat::sim::SprayParams<S>{}) != pvcoat::Status::kOk) return 1;
  pvcoat::sim::TankPlant<S> tank;
  pvcoat::sim::Random pose_noise(seed + 100);
  pvcoat::mission::StageManager<S> manager;
  pvcoat::mission::StageManagerOptions<S> mcfg;
  mcfg.takeoff_height_m = 2.8;  // the search hover: 2 m over the panel's centre
  if (manager.configure(mcfg) != pvcoat::Status::kOk) return 1;

  const S dt = 0.01;
  V3 p(centre.x() - 0.3, centre.y() - 2.0, 0.0);  // start on the ground beside the panel
  pvcoat::mission::StageInputs<S> in;
  pvcoat::mission::StageOutput<S> out;
  pvcoat::mission::Stage last_stage = pvcoat::mission::Stage::kIdle;
  S t_path0 = -1, next_detection = 0, valve_open_s = 0;
  int detections = 0, detections_ok = 0;
  std::printf("stage timeline:\n");
  for (int k = 0; k < 200000; ++k) {
    const S t = k * dt;
    in.t_s = t;
    in.p_w = p;
    in.start_command = k == 10;
    in.panel_available = estimator->fusion().has_estimate();
    in.panel_converged = estimator->converged();
    if (manager.step(in, out) != pvcoat::Status::kOk) return 1;
    if (out.changed) {
      std::printf("  t = %6.2f s  %-8s -> %-8s\n", t, pvcoat::mission::to_string(last_stage),
                  pvcoat::mission::to_string(out.stage));
      last_stage = out.stage;
    }
    V3 p_next = p;
    bool valve_cmd = false;
    using pvcoat::mission::Stage;
    switch (out.stage) {
      case Stage::kIdle:
        break;
      case Stage::kTakeoff:
        p_next = step_towards(p, V3(centre.x(), centre.y(), out.home_w.z() + mcfg.takeoff_height_m), 0.5, dt);
        break;
      case Stage::kSearch:
        if (t >= next_detection) {  // detector at 2 Hz, pose with VIO-like error
          next_detection = t + 0.5;
          pvcoat::sim::DetectorBox box;
          const V3 hover = p + V3(0.1 * std::sin(1.3 * t), 0.1 * std::cos(0.9 * t), 0.0);
          if (cam->render(true_panel, pvcoat::sim::nadir_camera_rotation<S>(), hover, *cloud, box) ==
              pvcoat::Status::kOk) {
            pvcoat::perception::CameraPose<S> T;
            const Eigen::Vector3d e_rot = pose_noise.normal_vector<3>() * (0.3 * kPiS / 180.0);
            const Eigen::Vector3d e_pos = pose_noise.normal_vector<3>() * 0.01;
            T.R_wc = pvcoat::so3::exp_mat(e_rot) * pvcoat::sim::nadir_camera_rotation<S>();
            T.p_wc = hover + e_pos;
            pvcoat::perception::DetectionReport<S> rep;
            ++detections;
            if (estimator->update(cloud->data(), Cam::kWidth, Cam::kHeight,
                                  {box.u_min, box.v_min, box.u_max, box.v_max}, T, rep) == pvcoat::Status::kOk) {
              ++detections_ok;
            }
          }
        }
        break;
      case Stage::kApproach:
      case Stage::kCoat: {
        if (t_path0 < 0) {
          pvcoat::geometry::Panel<S> est;
          if (estimator->panel(est) != pvcoat::Status::kOk || path->plan(est, p, popt) != pvcoat::Status::kOk) {
            std::printf("planning failed\n");
            return 1;
          }
          t_path0 = t;
        }
        pvcoat::planning::CoverageSample<S> smp;
        (void)path->sample(t - t_path0, smp);
        p_next = smp.p_w;
        in.approach_finished = t - t_path0 >= path->approach_end_s();
        in.path_finished = smp.finished;
        valve_cmd = out.spray_enabled && path->valve_open(t - t_path0);
        break;
      }
      case Stage::kReturn:
        p_next = step_towards(p, V3(out.home_w.x(), out.home_w.y(), p.z() < 1.5 ? 1.5 : p.z()), 0.5, dt);
        break;
      case Stage::kLand:
      case Stage::kAbort:
      case Stage::kHold:
        p_next = step_towards(p, V3(p.x(), p.y(), out.home_w.z()), out.stage == Stage::kHold ? 0.0 : 0.4, dt);
        break;
    }
    tank.command_valve(valve_cmd);
    const S before = tank.liquid_m3();
    (void)tank.step(dt);
    (void)deposit->deposit(p, (p_next - p) / dt, pvcoat::Quaternion<S>::Identity(), before - tank.liquid_m3(),
                           V3::Zero());
    valve_open_s += tank.flowing() ? dt : 0.0;
    p = p_next;
    if (k > 20 && out.stage == Stage::kIdle) break;
  }

  pvcoat::geometry::Panel<S> est;
  if (estimator->panel(est) != pvcoat::Status::kOk) {
    std::printf("no panel estimate\n");
    return 1;
  }
  double worst = 0;
  for (const auto& c : est.corners_w()) {
    double d = 1e9;
    for (const auto& tc : truth) d = std::fmin(d, (c - tc).norm());
    worst = std::fmax(worst, d);
  }
  std::printf("\nperception: %d detections, %d fused, %d accepted views, %d rejected, converged %s\n", detections,
              detections_ok, estimator->fusion().accepted_views(), estimator->fusion().rejected_views(),
              estimator->converged() ? "yes" : "no");
  std::printf("  worst corner error %.1f cm, tilt %.2f deg (true %.2f)\n", 100 * worst,
              est.tilt_rad() * 180.0 / kPiS, tilt * 180.0 / kPiS);
  if (path->valid()) {
    double length = 0;
    for (int i = 0; i < path->leg_count(); ++i) length += path->leg(i).profile.length_m;
    std::printf("plan: %d sweeps %.1f cm apart, %d legs, %.1f m, %.1f s\n", path->sweep_count(),
                100 * path->sweep_spacing_m(), path->leg_count(), length, path->duration_s());
  }
  std::printf("spray: valve open %.1f s, %.1f ml released, %.1f ml on the panel, %.1f ml overspray, %.1f ml left\n",
              valve_open_s, deposit->released_ml(), deposit->deposited_ml(), deposit->overspray_ml(),
              1e6 * tank.liquid_m3());
  std::printf("  coverage of the true panel %.1f %% (film >= %.0f um), film mean %.1f um, CV %.2f\n",
              100 * deposit->coverage_fraction(), pvcoat::sim::kDefaultCoverageMinFilmUm, deposit->mean_film_um(),
              deposit->film_cv());
  return 0;
}
