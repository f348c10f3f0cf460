// vio_export — writes one simulated flight in the formats vio_replay reads
// (and other VIO pipelines use), so that the replay path and its parsers are
// exercised end to end and pvcoat's simulator can feed other filters:
//
//   vio_export --out DIR [--duration S] [--seed N] [--time-offset-ms T]
//              [--written-time-offset-ms W] [--noise-inflation K]
//              [--trajectory square|walk] [--stream tracker|first-visible]
//              [--features-per-camera N] [--imu-rate-hz R] [--stamp-resolution-ns Q]
//              [--start-ns T0]
//
//   DIR/imu0/data.csv                         EuRoC IMU (timestamp ns, gyro xyz, accel xyz)
//   DIR/features.csv                          timestamp_ns,cam_id,feature_id,u,v (distorted px)
//   DIR/camchain.yaml                         Kalibr camchain-imucam (T_cam_imu, pinhole, radtan,
//                                             timeshift_cam_imu)
//   DIR/imu.yaml                              Kalibr imu (noise densities, random walks)
//   DIR/state_groundtruth_estimate0/data.csv  EuRoC ground truth (t, p, q wxyz, v, bg, ba)
//
// The flight is sim::square_flight (or sim::walking_loop) with the EuRoC-class
// IMU and the D455-like stereo rig of E5. --stream first-visible writes what
// OpenVINS' simulator writes (sim/stereo_feature_simulator.hpp): each camera
// the first N visible points of the map, a point's id its place in the map,
// so ids return after gaps. --stamp-resolution-ns rounds every timestamp to
// a multiple of Q ns, as streams stamped in rounded double seconds are, and
// --imu-rate-hz sets a rate whose step is not a whole number of ns. Camera frames are stamped on the camera clock,
// t_cam = t_imu - T (Kalibr: t_imu = t_cam + timeshift_cam_imu), and the
// camchain states W (default W = T; W = 0 hides the offset from the filter).
// imu.yaml holds the true noise times K (default 1.2), as a user would
// inflate a datasheet. Timestamps start at an EuRoC-like 1.4e18 ns so that
// readers must keep them as 64-bit integers.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include "pvcoat/estimation.hpp"
#include "pvcoat/sim/imu_simulator.hpp"
#include "pvcoat/sim/landmark_field.hpp"
#include "pvcoat/sim/random.hpp"
#include "pvcoat/sim/smooth_trajectory.hpp"
#include "pvcoat/sim/stereo_feature_simulator.hpp"

namespace {

using namespace pvcoat;

struct File {
  std::FILE* f = nullptr;
  explicit File(const std::filesystem::path& p) : f(std::fopen(p.string().c_str(), "w")) {}
  ~File() {
    if (f) std::fclose(f);
  }
  File(const File&) = delete;
  File& operator=(const File&) = delete;
};

void write_camchain(std::FILE* f, const estimation::StereoRig<double>& rig, double timeshift_s) {
  for (int c = 0; c < 2; ++c) {
    const auto& k = rig.cam[c];
    std::fprintf(f, "cam%d:\n  T_cam_imu:\n", c);
    for (int i = 0; i < 4; ++i) {
      double row[4];
      for (int j = 0; j < 3; ++j) row[j] = i < 3 ? rig.R_ci[c](i, j) : 0.0;
      row[3] = i < 3 ? rig.t_ci[c](i) : 1.0;
      std::fprintf(f, "  - [%.17g, %.17g, %.17g, %.17g]\n", row[0], row[1], row[2], row[3]);
    }
    std::fprintf(f, "  camera_model: pinhole\n");
    std::fprintf(f, "  distortion_coeffs: [%.17g, %.17g, %.17g, %.17g]\n", k.k1, k.k2, k.p1, k.p2);
    std::fprintf(f, "  distortion_model: radtan\n");
    std::fprintf(f, "  intrinsics: [%.17g, %.17g, %.17g, %.17g]\n", k.fx, k.fy, k.cx, k.cy);
    std::fprintf(f, "  resolution: [%d, %d]\n", int(k.width), int(k.height));
    std::fprintf(f, "  rostopic: /cam%d/image_raw\n", c);
    std::fprintf(f, "  timeshift_cam_imu: %.17g\n", timeshift_s);
  }
}

}  // namespace

int usage(std::FILE* to, int status) {
  std::fprintf(to,
               "usage: vio_export --out DIR [--duration S] [--seed N] [--time-offset-ms T]\n"
               "                  [--written-time-offset-ms W] [--noise-inflation K]\n"
               "Writes one simulated square flight (EuRoC-class IMU, D455-like stereo rig) as\n"
               "EuRoC / Kalibr files: DIR/imu0/data.csv, DIR/features.csv (timestamp_ns,cam_id,\n"
               "feature_id,u,v), DIR/camchain.yaml, DIR/imu.yaml, DIR/state_groundtruth_estimate0/data.csv.\n"
               "  --duration S              flight length, s (default 60)\n"
               "  --seed N                  noise and map seed (default 1)\n"
               "  --time-offset-ms T        true camera-to-IMU clock offset, |T| < 50 (default 0)\n"
               "  --written-time-offset-ms W  offset the camchain states (default T; 0 hides it)\n"
               "  --noise-inflation K       imu.yaml holds the true noise times K (default 1.2)\n"
               "  --trajectory square|walk  E5's square flight (default) or laps of a walk (sim::walking_loop)\n"
               "  --stream tracker|first-visible  a tracker's ids (default) or, per camera, the first N\n"
               "                            visible map points with ids that return after gaps\n"
               "  --features-per-camera N   tracker: landmarks at once; first-visible: per camera (default 250)\n"
               "  --imu-rate-hz R           IMU rate, 100..2000 (default 500; the camera runs at 30)\n"
               "  --stamp-resolution-ns Q   round every timestamp to a multiple of Q ns, 1..1e6 (default 1)\n"
               "  --start-ns T0             first IMU timestamp, ns >= 0 (default 1403636579758555392)\n"
               "  --help                    this text\n");
  return status;
}

int main(int argc, char** argv) {
  std::string out;
  double duration_s = 60.0, offset_ms = 0.0, inflation = 1.2;
  double written_ms = std::nan("");
  double imu_rate_hz = 500.0, features = 250.0, stamp_q_ns = 1.0, start_ns = 1403636579758555392.0;
  bool walk = false, first_visible = false;
  std::uint64_t seed = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const char* v = i + 1 < argc ? argv[i + 1] : nullptr;
    auto num = [&](double& dst) {
      char* end = nullptr;
      if (v == nullptr || (dst = std::strtod(v, &end), end == v || *end != '\0')) return false;
      ++i;
      return true;
    };
    bool ok = true;
    if (a == "--help" || a == "-h") return usage(stdout, 0);
    if (a == "--out" && v) out = argv[++i];
    else if (a == "--duration") ok = num(duration_s) && duration_s > 0;
    else if (a == "--time-offset-ms") ok = num(offset_ms) && std::abs(offset_ms) < 50.0;
    else if (a == "--written-time-offset-ms") ok = num(written_ms);
    else if (a == "--noise-inflation") ok = num(inflation) && inflation > 0;
    else if (a == "--imu-rate-hz") ok = num(imu_rate_hz) && imu_rate_hz >= 100.0 && imu_rate_hz <= 2000.0;
    else if (a == "--features-per-camera") ok = num(features) && features >= 1 && features <= 250 &&
                                                 std::floor(features) == features;
    else if (a == "--stamp-resolution-ns") ok = num(stamp_q_ns) && stamp_q_ns >= 1.0 && stamp_q_ns <= 1e6 &&
                                                 std::floor(stamp_q_ns) == stamp_q_ns;
    else if (a == "--start-ns") ok = num(start_ns) && start_ns >= 0.0 && start_ns < 4e18;
    else if (a == "--trajectory" && v) {
      const std::string t = argv[++i];
      ok = t == "square" || t == "walk";
      walk = t == "walk";
    } else if (a == "--stream" && v) {
      const std::string t = argv[++i];
      ok = t == "tracker" || t == "first-visible";
      first_visible = t == "first-visible";
    }
    else if (a == "--seed" && v) seed = std::strtoull(argv[++i], nullptr, 10);
    else ok = false;
    if (!ok) {
      std::fprintf(stderr, "bad or unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  if (out.empty()) return usage(stderr, 2);
  if (std::isnan(written_ms)) written_ms = offset_ms;
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(fs::path(out) / "imu0", ec);
  fs::create_directories(fs::path(out) / "state_groundtruth_estimate0", ec);
  File imu_f(fs::path(out) / "imu0" / "data.csv"), feat_f(fs::path(out) / "features.csv"),
      gt_f(fs::path(out) / "state_groundtruth_estimate0" / "data.csv"), cc_f(fs::path(out) / "camchain.yaml"),
      iy_f(fs::path(out) / "imu.yaml");
  if (!imu_f.f || !feat_f.f || !gt_f.f || !cc_f.f || !iy_f.f) {
    std::fprintf(stderr, "cannot write into %s\n", out.c_str());
    return 1;
  }

  const auto traj = walk ? sim::walking_loop() : sim::square_flight();
  const estimation::ImuNoise<double> noise{};  // EuRoC-class defaults, as E5
  const double cam_rate_hz = 30.0;
  sim::StereoSimParams cam_params;
  cam_params.max_features = static_cast<int>(features);
  if (first_visible) {
    cam_params.selection = sim::FeatureSelection::kFirstVisible;
    cam_params.ids = sim::FeatureIds::kPerLandmark;
    cam_params.track_loss_prob = 0.0;
  }
  const auto rig = estimation::StereoRig<double>::d455_like();
  auto field = std::make_unique<sim::LandmarkField<4096>>();
  field->generate(sim::LandmarkField<4096>::Options{}, seed);
  auto camsim = std::make_unique<sim::StereoFeatureSimulator<4096, 512>>(rig, *field, cam_params,
                                                                       seed * 31 + 5);
  auto frame = std::make_unique<sim::StereoFeatureSimulator<4096, 512>::Frame>();
  sim::Random rng(seed * 7919 + 17);
  const Eigen::Vector3d bg0 = 3e-3 * rng.normal_vector<3>(), ba0 = 0.03 * rng.normal_vector<3>();
  sim::ImuSimulator imu(noise, imu_rate_hz, seed * 131 + 3, bg0, ba0);

  write_camchain(cc_f.f, rig, 1e-3 * written_ms);
  std::fprintf(iy_f.f,
               "imu0:\n  accelerometer_noise_density: %.9g\n  accelerometer_random_walk: %.9g\n"
               "  gyroscope_noise_density: %.9g\n  gyroscope_random_walk: %.9g\n"
               "  rostopic: /imu0\n  update_rate: %.1f\n",
               noise.accel_noise_density * inflation, noise.accel_random_walk * inflation,
               noise.gyro_noise_density * inflation, noise.gyro_random_walk * inflation, imu_rate_hz);
  std::fprintf(imu_f.f, "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
                        "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n");
  std::fprintf(gt_f.f, "#timestamp,p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],"
                       "q_RS_z [],v_RS_R_x [m s^-1],v_RS_R_y [m s^-1],v_RS_R_z [m s^-1],b_w_RS_S_x [rad s^-1],"
                       "b_w_RS_S_y [rad s^-1],b_w_RS_S_z [rad s^-1],b_a_RS_S_x [m s^-2],b_a_RS_S_y [m s^-2],"
                       "b_a_RS_S_z [m s^-2]\n");
  std::fprintf(feat_f.f, "timestamp_ns,cam_id,feature_id,u,v\n");

  // Rounded to the resolution on the stream's own clock (its stamps count from t0).
  const std::int64_t t0_ns = std::llround(start_ns);
  const std::int64_t q_ns = std::llround(stamp_q_ns);
  auto ns = [&](double t_s) {
    const std::int64_t t = t0_ns + std::llround(t_s * 1e9);
    std::int64_t r = t % q_ns;
    if (r < 0) r += q_ns;
    return 2 * r >= q_ns ? t - r + q_ns : t - r;
  };
  const long n_imu = std::lround(duration_s * imu_rate_hz);
  long n_frames = 0, n_obs = 0;
  long cam_index = 1;
  for (long i = 0; i <= n_imu; ++i) {
    const double t = double(i) / imu_rate_hz;
    const sim::TrajectorySample s = traj.sample(t);
    Eigen::Vector3d w, a;
    imu.measure(s, w, a);
    const Eigen::Quaterniond q(s.R_wb);
    std::fprintf(imu_f.f, "%lld,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", static_cast<long long>(ns(t)), w.x(), w.y(),
                 w.z(), a.x(), a.y(), a.z());
    std::fprintf(gt_f.f, "%lld,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g\n",
                 static_cast<long long>(ns(t)), s.p_w.x(), s.p_w.y(), s.p_w.z(), q.w(), q.x(), q.y(), q.z(),
                 s.v_w.x(), s.v_w.y(), s.v_w.z(), imu.gyro_bias().x(), imu.gyro_bias().y(), imu.gyro_bias().z(),
                 imu.accel_bias().x(), imu.accel_bias().y(), imu.accel_bias().z());
    // Frames exposed (IMU clock) up to this sample, stamped on the camera clock.
    for (double tc = double(cam_index) / cam_rate_hz; tc <= t + 1e-9; tc = double(++cam_index) / cam_rate_hz) {
      const sim::TrajectorySample sc = traj.sample(tc);
      camsim->render(tc, sc.R_wb, sc.p_w, *frame);
      const long long stamp = static_cast<long long>(ns(tc - 1e-3 * offset_ms));
      for (int j = 0; j < frame->n; ++j) {
        const auto& o = frame->obs[static_cast<std::size_t>(j)];
        std::fprintf(feat_f.f, "%lld,%d,%llu,%.6f,%.6f\n", stamp, int(o.cam), static_cast<unsigned long long>(o.id),
                     o.u, o.v);
      }
      ++n_frames;
      n_obs += frame->n;
    }
  }
  std::printf("wrote %s: %ld IMU samples, %ld frames, %ld observations, true time offset %.3f ms (written %.3f ms)\n",
              out.c_str(), n_imu + 1, n_frames, n_obs, offset_ms, written_ms);
  return 0;
}
