// pvcoat/sim/vio_scenario.hpp — one closed simulated run of the MSCKF:
// trajectory -> IMU (500 Hz) and stereo features (30 Hz) -> filter, with the
// errors against truth. The simulated sensors use the "true" noise and
// calibration; the filter gets a user's view of them (datasheet noise times
// an inflation factor, intrinsics with a small calibration error), and starts
// from truth perturbed by a draw from its own initial covariance.
//
// Errors are in the filter's convention (estimation/imu_state.hpp): the
// orientation error is Log(R_true R_hat^T) (world frame); NEES per 3-DoF
// block = e^T P_block^-1 e (Bar-Shalom, Li, Kirubarajan, "Estimation with
// Applications to Tracking and Navigation", 2001, Sec. 5.4.2).
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>

#include <Eigen/Core>

#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/so3.hpp"
#include "pvcoat/estimation/msckf.hpp"
#include "pvcoat/sim/imu_simulator.hpp"
#include "pvcoat/sim/landmark_field.hpp"
#include "pvcoat/sim/random.hpp"
#include "pvcoat/sim/smooth_trajectory.hpp"
#include "pvcoat/sim/stereo_feature_simulator.hpp"

namespace pvcoat::sim {

struct VioScenarioOptions {
  SinusoidTrajectory<4> trajectory = square_flight();
  double duration_s = 10.0;
  double imu_rate_hz = 500.0;
  double camera_rate_hz = 30.0;
  estimation::ImuNoise<double> true_imu{};  // EuRoC-class defaults
  double filter_noise_inflation = 1.2;      // the filter's noise = true * this
  double true_sigma_bg_rad_s = 3e-3, true_sigma_ba_m_s2 = 0.03;  // initial biases drawn with these
  StereoSimParams camera{};
  estimation::StereoRig<double> true_rig = estimation::StereoRig<double>::d455_like();  // the filter starts from it
  double calibration_error_px = 0.0;        // std of the filter's intrinsics error (px)
  double nees_start_s = 1.0;                // errors are scored after this time
  // Camera-IMU calibration errors (all 0 keeps the default runs unchanged):
  double true_time_offset_s = 0.0;     // frames are stamped capture (IMU) time - this
  double extrinsic_rot_error_rad = 0.0;  // the filter's R_ci: truth rotated by this angle
  double extrinsic_pos_error_m = 0.0;    // the filter's t_ci: truth moved by this distance
  std::uint64_t seed = 1;
};

struct VioScenarioResult {
  double rmse_pos_m = 0.0, rmse_att_deg = 0.0;
  double nees_pos = 0.0, nees_ori = 0.0;     // averages over scored frames
  double nees_landmark = 0.0;                // over scored frames x live SLAM landmarks
  long landmark_samples = 0;
  double final_pos_err_m = 0.0;
  int frames = 0, scored = 0, failed_updates = 0;
  estimation::MsckfFrameStats totals{};
  bool ok = false;
};

/// Runs one scenario. `on_frame(t, filter, truth)` is called after each
/// camera update (e.g. to time it or to record covariances); pass a no-op.
/// The filter's initial time offset is filter_template.time_offset_s.
template <typename Scalar, typename Config = estimation::DefaultMsckfConfig, typename OnFrame>
VioScenarioResult run_vio_scenario(const VioScenarioOptions& o,
                                   const estimation::MsckfOptions<Scalar>& filter_template,
                                   OnFrame&& on_frame) {
  using Filter = estimation::Msckf<Scalar, Config>;
  using V3 = Vector3<Scalar>;
  VioScenarioResult res;
  Random rng(o.seed * 7919 + 17);

  auto field = std::make_unique<LandmarkField<4096>>();
  field->generate(typename LandmarkField<4096>::Options{}, o.seed);
  const estimation::StereoRig<double>& true_rig = o.true_rig;
  auto camsim = std::make_unique<StereoFeatureSimulator<4096, 512>>(true_rig, *field, o.camera,
                                                                   o.seed * 31 + 5);
  const Eigen::Vector3d bg0 = o.true_sigma_bg_rad_s * rng.normal_vector<3>();
  const Eigen::Vector3d ba0 = o.true_sigma_ba_m_s2 * rng.normal_vector<3>();
  ImuSimulator imu(o.true_imu, o.imu_rate_hz, o.seed * 131 + 3, bg0, ba0);

  // The filter's view of the sensors.
  estimation::MsckfOptions<Scalar> fo = filter_template;
  const double k = o.filter_noise_inflation;
  fo.imu.gyro_noise_density = Scalar(o.true_imu.gyro_noise_density * k);
  fo.imu.accel_noise_density = Scalar(o.true_imu.accel_noise_density * k);
  fo.imu.gyro_random_walk = Scalar(o.true_imu.gyro_random_walk * k);
  fo.imu.accel_random_walk = Scalar(o.true_imu.accel_random_walk * k);
  fo.sigma_pixel_px = Scalar(o.camera.sigma_pixel_px * k);
  fo.init_sigma_bg_rad_s = Scalar(o.true_sigma_bg_rad_s);
  fo.init_sigma_ba_m_s2 = Scalar(o.true_sigma_ba_m_s2);
  for (int c = 0; c < 2; ++c) {
    auto& dst = fo.rig.cam[c];
    const auto& src = true_rig.cam[c];
    const double e = o.calibration_error_px;
    dst.fx = Scalar(src.fx + e * rng.normal());
    dst.fy = Scalar(src.fy + e * rng.normal());
    dst.cx = Scalar(src.cx + e * rng.normal());
    dst.cy = Scalar(src.cy + e * rng.normal());
    dst.k1 = Scalar(src.k1);
    dst.k2 = Scalar(src.k2);
    dst.p1 = Scalar(src.p1);
    dst.p2 = Scalar(src.p2);
    dst.width = Scalar(src.width);
    dst.height = Scalar(src.height);
    fo.rig.R_ci[c] = true_rig.R_ci[c].cast<Scalar>();
    fo.rig.t_ci[c] = true_rig.t_ci[c].cast<Scalar>();
  }
  if (!exactly_equal(o.extrinsic_rot_error_rad, 0.0) || !exactly_equal(o.extrinsic_pos_error_m, 0.0)) {
    // Own stream: the default runs keep their random sequence.
    Random rng_cal(o.seed * 104729 + 11);
    for (int c = 0; c < 2; ++c) {
      const Eigen::Vector3d ax = rng_cal.normal_vector<3>().normalized();
      const Eigen::Vector3d dp = rng_cal.normal_vector<3>().normalized();
      fo.rig.R_ci[c] = (so3::exp_mat(Eigen::Vector3d(o.extrinsic_rot_error_rad * ax)) * true_rig.R_ci[c])
                           .cast<Scalar>();
      fo.rig.t_ci[c] = (true_rig.t_ci[c] + o.extrinsic_pos_error_m * dp).cast<Scalar>();
    }
  }
  auto filter = std::make_unique<Filter>();
  if (filter->configure(fo) != Status::kOk) return res;

  // Initial state: truth perturbed by a draw from the filter's P0.
  const TrajectorySample s0 = o.trajectory.sample(0.0);
  estimation::ImuState<Scalar> x0;
  const double s_tilt = double(fo.init_sigma_tilt_rad), s_yaw = double(fo.init_sigma_yaw_rad);
  const Eigen::Vector3d dth =
      rng.normal_vector<3>().cwiseProduct(Eigen::Vector3d(s_tilt, s_tilt, s_yaw));
  const Eigen::Matrix3d R0 = so3::exp_mat(Eigen::Vector3d(-dth)) * s0.R_wb;  // R_true = Exp(dth) R_hat
  x0.q_wb = Quaternion<Scalar>(Eigen::Quaterniond(R0).cast<Scalar>());
  x0.p_w = (s0.p_w + double(fo.init_sigma_pos_m) *
                         rng.normal_vector<3>())
               .cast<Scalar>();
  x0.v_w = (s0.v_w + double(fo.init_sigma_vel_m_s) *
                         rng.normal_vector<3>())
               .cast<Scalar>();
  if (filter->initialize(0.0, x0) != Status::kOk) return res;

  const double dt_imu = 1.0 / o.imu_rate_hz;
  const double dt_cam = 1.0 / o.camera_rate_hz;
  const long n_imu = static_cast<long>(o.duration_s * o.imu_rate_hz);
  long cam_index = 1;
  double next_cam = dt_cam;
  auto frame = std::make_unique<typename StereoFeatureSimulator<4096, 512>::Frame>();
  auto fobs = std::make_unique<std::array<estimation::FeatureObservation<Scalar>, 512>>();
  double se_p = 0.0, se_a = 0.0, sn_p = 0.0, sn_o = 0.0, sn_l = 0.0;
  for (long i = 1; i <= n_imu; ++i) {
    const double t = double(i) * dt_imu;
    Eigen::Vector3d w, a;
    // Frames strictly before this sample go first, one at this sample's time after it.
    for (int pass = 0; pass < 2; ++pass) {
      if (pass == 1) {
        imu.measure(o.trajectory.sample(t), w, a);
        if (filter->propagate(t, w.cast<Scalar>(), a.cast<Scalar>()) != Status::kOk) return res;
      }
      while (pass == 0 ? next_cam < t - 1e-9 : next_cam <= t + 1e-9) {
        if (pass == 1) next_cam = t;
        const TrajectorySample sc = o.trajectory.sample(next_cam);
        camsim->render(next_cam, sc.R_wb, sc.p_w, *frame);
        for (int j = 0; j < frame->n; ++j) {
          const auto& src = frame->obs[static_cast<std::size_t>(j)];
          auto& dst = (*fobs)[static_cast<std::size_t>(j)];
          dst.id = src.id;
          dst.cam = src.cam;
          dst.u = Scalar(src.u);
          dst.v = Scalar(src.v);
        }
        estimation::MsckfFrameStats st;
        if (next_cam >= filter->time_s()) {
          // The camera clock lags the IMU clock by the true offset.
          const Status s = filter->update(next_cam - o.true_time_offset_s, fobs->data(), frame->n, &st);
          if (s != Status::kOk) ++res.failed_updates;
          res.totals.features_used += st.features_used;
          res.totals.gated_out += st.gated_out;
          res.totals.triangulation_failed += st.triangulation_failed;
          res.totals.candidates += st.candidates;
          res.totals.rows += st.rows;
          res.totals.slam_updates += st.slam_updates;
          res.totals.slam_gated_out += st.slam_gated_out;
          res.totals.landmarks_initialized += st.landmarks_initialized;
          res.totals.landmarks_marginalized += st.landmarks_marginalized;
          res.totals.landmarks_too_nonlinear += st.landmarks_too_nonlinear;
          ++res.frames;
          on_frame(next_cam, *filter, sc);
          if (next_cam >= o.nees_start_s) {
            const auto& x = filter->imu_state();
            const Eigen::Vector3d ep = sc.p_w - x.p_w.template cast<double>();
            const Eigen::Matrix3d Rh = x.q_wb.template cast<double>().toRotationMatrix();
            const Eigen::Vector3d eo = so3::log(Eigen::Matrix3d(sc.R_wb * Rh.transpose()));
            const auto P = filter->imu_covariance();
            const Eigen::Matrix3d Pp = P.template block<3, 3>(3, 3).template cast<double>();
            const Eigen::Matrix3d Po = P.template block<3, 3>(0, 0).template cast<double>();
            se_p += ep.squaredNorm();
            se_a += eo.squaredNorm();
            sn_p += ep.dot(Pp.ldlt().solve(ep));
            sn_o += eo.dot(Po.ldlt().solve(eo));
            ++res.scored;
            res.final_pos_err_m = ep.norm();
            if constexpr (Filter::kLandmarks > 0) {
              const auto& Pf = filter->covariance();
              for (int j = 0; j < Filter::kLandmarks; ++j) {
                const auto& l = filter->landmark(j);
                Eigen::Vector3d p_true;
                if (!l.active || !camsim->landmark_position(l.id, p_true)) continue;
                const Eigen::Vector3d el = p_true - l.p_w.template cast<double>();
                const Eigen::Matrix3d Pl =
                    Pf.template block<3, 3>(Filter::kLandmarkCol + 3 * j, Filter::kLandmarkCol + 3 * j)
                        .template cast<double>();
                sn_l += el.dot(Pl.ldlt().solve(el));
                ++res.landmark_samples;
              }
            }
          }
        }
        next_cam = double(++cam_index) * dt_cam;
      }
    }
  }
  if (res.scored > 0) {
    res.rmse_pos_m = std::sqrt(se_p / res.scored);
    res.rmse_att_deg = std::sqrt(se_a / res.scored) * 180.0 / 3.141592653589793;
    res.nees_pos = sn_p / res.scored;
    res.nees_ori = sn_o / res.scored;
    if (res.landmark_samples > 0) res.nees_landmark = sn_l / double(res.landmark_samples);
    res.ok = std::isfinite(res.rmse_pos_m) && std::isfinite(res.rmse_att_deg);
  }
  (void)V3{};
  return res;
}

}  // namespace pvcoat::sim
