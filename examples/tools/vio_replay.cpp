// vio_replay — runs pvcoat's MSCKF on recorded (or externally simulated)
// streams in the formats VIO people already use, and scores it.
//
//   vio_replay --imu imu0/data.csv --features tracks.csv --calib camchain.yaml
//              --imu-calib imu.yaml [--gt state_groundtruth_estimate0/data.csv]
//              [--init-from-gt] [--online-calib] [--keyframe-m D]
//              [--keyframe-rad R] [--landmarks] [--format csv] [--progress | --no-progress]
//
// IMU: EuRoC csv (timestamp ns, gyro xyz rad/s, accel xyz m/s^2).
// Features: csv timestamp_ns,cam_id,feature_id,u,v (distorted pixels; the
// same feature_id in both cameras is a stereo match).
// Calibration: Kalibr camchain.yaml (cam0/cam1: T_cam_imu, intrinsics
// [fu fv pu pv], distortion_coeffs [k1 k2 r1 r2], resolution) and Kalibr
// imu.yaml (noise densities, random walks; with or without an imu0 key).
// Ground truth: EuRoC state_groundtruth_estimate0 (timestamp, p, q wxyz, v,
// bg, ba). Without --init-from-gt the filter starts from a static
// initialisation and the estimate is aligned to the ground truth in position
// and yaw (the unobservable directions) before scoring.
//
// Kalibr conventions kept: T_cam_imu maps IMU-frame points into the camera
// frame; a camchain without T_cam_imu for cam1 but with T_cn_cnm1 (cam0 ->
// cam1) gives T_cam1_imu = T_cn_cnm1 T_cam0_imu; timeshift_cam_imu (cam0) is
// the clock offset t_imu = t_cam + shift, the filter's time_offset_s.
// --online-calib estimates the camera rotations and the time offset in the
// filter, starting from the file's values (MsckfOptions' default priors:
// 0.02 rad, 10 ms; the translations stay held by their 0.1 mm prior, see
// estimation/msckf.hpp on online extrinsic translation).
// --keyframe-m / --keyframe-rad switch on the filter's keyframe window
// (MsckfOptions::keyframe_min_translation_m / _rotation_rad; 0 = OpenVINS'
// sliding window, the default): a new keyframe per D metres or R radians.
// --landmarks keeps SLAM landmarks in the state (tracks that outlive the
// window; Msckf's MaxLandmarks): 40, as in E5.
// Progress (stream seconds replayed) goes to stderr about once a second
// when stderr is a terminal, or always with --progress; never with
// --no-progress.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>  // isatty

#include <yaml-cpp/yaml.h>

#include "pvcoat/estimation.hpp"

namespace {

using namespace pvcoat;
template <typename Config>
using FilterT = estimation::Msckf<double, Config>;

struct ImuRow {
  std::int64_t t_ns;
  Eigen::Vector3d w, a;
};
struct GtRow {
  std::int64_t t_ns;
  Eigen::Vector3d p, v, bg, ba;
  Eigen::Quaterniond q;
};
struct Frame {
  std::int64_t t_ns;
  std::vector<estimation::FeatureObservation<double>> obs;
};

bool parse_numbers(const std::string& line, std::vector<double>& out) {
  out.clear();
  if (line.empty() || line[0] == '#') return false;
  std::stringstream ss(line);
  std::string tok;
  while (std::getline(ss, tok, ',')) {
    char* end = nullptr;
    const double v = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str()) return false;  // a header line
    out.push_back(v);
  }
  return !out.empty();
}

std::int64_t parse_ns(const std::string& line) {
  return std::strtoll(line.c_str(), nullptr, 10);  // exact: no double rounding of ns
}

bool read_imu(const std::string& path, std::vector<ImuRow>& rows) {
  std::ifstream f(path);
  if (!f) return false;
  std::string line;
  std::vector<double> v;
  while (std::getline(f, line)) {
    if (!parse_numbers(line, v) || v.size() < 7) continue;
    rows.push_back({parse_ns(line), Eigen::Vector3d(v[1], v[2], v[3]), Eigen::Vector3d(v[4], v[5], v[6])});
  }
  std::sort(rows.begin(), rows.end(), [](const ImuRow& a, const ImuRow& b) { return a.t_ns < b.t_ns; });
  return !rows.empty();
}

bool read_features(const std::string& path, std::vector<Frame>& frames) {
  std::ifstream f(path);
  if (!f) return false;
  std::map<std::int64_t, std::vector<estimation::FeatureObservation<double>>> by_t;
  std::string line;
  std::vector<double> v;
  while (std::getline(f, line)) {
    if (!parse_numbers(line, v) || v.size() < 5) continue;
    estimation::FeatureObservation<double> o;
    const std::int64_t t = parse_ns(line);
    o.cam = static_cast<std::uint8_t>(v[1]);
    // feature_id exactly from the text (ids may exceed 2^53)
    std::stringstream ss(line);
    std::string tok;
    for (int k = 0; k < 3; ++k) std::getline(ss, tok, ',');
    o.id = std::strtoull(tok.c_str(), nullptr, 10);
    o.u = v[3];
    o.v = v[4];
    by_t[t].push_back(o);
  }
  for (auto& kv : by_t) frames.push_back({kv.first, std::move(kv.second)});
  return !frames.empty();
}

bool read_gt(const std::string& path, std::vector<GtRow>& rows) {
  std::ifstream f(path);
  if (!f) return false;
  std::string line;
  std::vector<double> v;
  while (std::getline(f, line)) {
    if (!parse_numbers(line, v) || v.size() < 8) continue;
    GtRow g;
    g.t_ns = parse_ns(line);
    g.p = Eigen::Vector3d(v[1], v[2], v[3]);
    g.q = Eigen::Quaterniond(v[4], v[5], v[6], v[7]).normalized();
    g.v = v.size() >= 11 ? Eigen::Vector3d(v[8], v[9], v[10]) : Eigen::Vector3d::Zero();
    g.bg = v.size() >= 14 ? Eigen::Vector3d(v[11], v[12], v[13]) : Eigen::Vector3d::Zero();
    g.ba = v.size() >= 17 ? Eigen::Vector3d(v[14], v[15], v[16]) : Eigen::Vector3d::Zero();
    rows.push_back(g);
  }
  std::sort(rows.begin(), rows.end(), [](const GtRow& a, const GtRow& b) { return a.t_ns < b.t_ns; });
  return !rows.empty();
}

/// Ground truth at t (linear in p, v; slerp in q); false outside its span.
bool gt_at(const std::vector<GtRow>& gt, std::int64_t t, GtRow& out) {
  if (gt.empty() || t < gt.front().t_ns || t > gt.back().t_ns) return false;
  auto it = std::lower_bound(gt.begin(), gt.end(), t, [](const GtRow& g, std::int64_t x) { return g.t_ns < x; });
  if (it == gt.begin()) {
    out = *it;
    return true;
  }
  const GtRow& b = *it;
  const GtRow& a = *(it - 1);
  const double s = double(t - a.t_ns) / double(std::max<std::int64_t>(1, b.t_ns - a.t_ns));
  out = a;
  out.t_ns = t;
  out.p = (1 - s) * a.p + s * b.p;
  out.v = (1 - s) * a.v + s * b.v;
  out.q = a.q.slerp(s, b.q);
  return true;
}

bool read_calib(const std::string& camchain, const std::string& imu_yaml, estimation::MsckfOptions<double>& o) {
  try {
    const YAML::Node cc = YAML::LoadFile(camchain);
    Eigen::Matrix4d T_c0_imu = Eigen::Matrix4d::Identity();
    for (int c = 0; c < 2; ++c) {
      const YAML::Node cam = cc["cam" + std::to_string(c)];
      if (!cam) {
        std::fprintf(stderr, "calibration: no cam%d in %s (stereo needs cam0 and cam1)\n", c, camchain.c_str());
        return false;
      }
      const auto read4 = [](const YAML::Node& T) {
        Eigen::Matrix4d M;
        for (int i = 0; i < 4; ++i)
          for (int j = 0; j < 4; ++j) M(i, j) = T[i][j].as<double>();
        return M;
      };
      Eigen::Matrix4d M;
      if (cam["T_cam_imu"]) {
        M = read4(cam["T_cam_imu"]);
      } else if (c == 1 && cam["T_cn_cnm1"]) {
        M = read4(cam["T_cn_cnm1"]) * T_c0_imu;
      } else {
        std::fprintf(stderr, "calibration: cam%d has no T_cam_imu%s\n", c, c == 1 ? " nor T_cn_cnm1" : "");
        return false;
      }
      if (c == 0) {
        T_c0_imu = M;
        if (cam["timeshift_cam_imu"]) o.time_offset_s = cam["timeshift_cam_imu"].as<double>();
      }
      o.rig.R_ci[c] = M.topLeftCorner<3, 3>();
      o.rig.t_ci[c] = M.topRightCorner<3, 1>();
      const auto in = cam["intrinsics"];
      auto& k = o.rig.cam[c];
      k.fx = in[0].as<double>();
      k.fy = in[1].as<double>();
      k.cx = in[2].as<double>();
      k.cy = in[3].as<double>();
      const auto d = cam["distortion_coeffs"];
      k.k1 = d[0].as<double>();
      k.k2 = d[1].as<double>();
      k.p1 = d[2].as<double>();
      k.p2 = d[3].as<double>();
      const auto res = cam["resolution"];
      k.width = res[0].as<double>();
      k.height = res[1].as<double>();
      if (cam["distortion_model"] && cam["distortion_model"].as<std::string>() != "radtan") {
        std::fprintf(stderr, "warning: cam%d distortion model is not radtan\n", c);
      }
    }
    YAML::Node imu = YAML::LoadFile(imu_yaml);
    if (imu["imu0"]) imu = imu["imu0"];
    o.imu.accel_noise_density = imu["accelerometer_noise_density"].as<double>();
    o.imu.accel_random_walk = imu["accelerometer_random_walk"].as<double>();
    o.imu.gyro_noise_density = imu["gyroscope_noise_density"].as<double>();
    o.imu.gyro_random_walk = imu["gyroscope_random_walk"].as<double>();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibration: %s\n", e.what());
    return false;
  }
  return true;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(p * double(v.size() - 1) + 0.5));
  return v[i];
}

/// Runs the filter over the streams and prints the scores; Config is one of
/// the shipped configurations (fixed or online-estimated camera-IMU
/// calibration, with or without E5's 40 SLAM landmarks).
template <typename Config>
int run(const std::vector<ImuRow>& imu, const std::vector<Frame>& frames, const std::vector<GtRow>& gt,
        const estimation::MsckfOptions<double>& opt, bool init_from_gt, bool csv, bool progress) {
  using Filter = FilterT<Config>;
  auto filter = std::make_unique<Filter>();
  if (filter->configure(opt) != Status::kOk) return std::fprintf(stderr, "invalid calibration\n"), 1;
  const std::int64_t t0_ns = imu.front().t_ns;
  auto sec = [&](std::int64_t t) { return 1e-9 * double(t - t0_ns); };

  // --- initialisation
  std::size_t i_imu = 0;
  if (init_from_gt) {
    GtRow g;
    std::size_t k = 0;
    while (k < imu.size() && !gt_at(gt, imu[k].t_ns, g)) ++k;
    if (k == imu.size()) return std::fprintf(stderr, "ground truth does not cover the IMU\n"), 1;
    estimation::ImuState<double> x;
    x.q_wb = g.q;
    x.p_w = g.p;
    x.v_w = g.v;
    x.bg_b = g.bg;
    x.ba_b = g.ba;
    filter->initialize(sec(imu[k].t_ns), x);
    i_imu = k;
  } else {
    estimation::StaticInitializer<double, 200> si;
    estimation::ImuState<double> x;
    std::size_t k = 0;
    for (; k < imu.size(); ++k) {
      si.add(imu[k].w, imu[k].a);
      if (si.estimate(x) == Status::kOk) break;
    }
    if (k == imu.size()) {
      std::fprintf(stderr, "warning: no static start found, starting level at rest\n");
      k = 0;
      x = estimation::ImuState<double>{};
    }
    auto o2 = opt;
    o2.init_sigma_yaw_rad = 0.1;
    o2.init_sigma_pos_m = 0.01;
    filter->configure(o2);
    filter->initialize(sec(imu[k].t_ns), x);
    i_imu = k;
  }
  // The filter time is that of the sample it started at; feed that sample as
  // the first measurement by a tiny step, then stream.
  std::vector<double> frame_ms, imu_us;
  frame_ms.reserve(frames.size());
  imu_us.reserve(imu.size());
  double se_p = 0, se_a = 0, sn_p = 0, sn_o = 0;
  int scored = 0;
  struct Pair {
    Eigen::Vector3d p_est, p_gt;
    Eigen::Matrix3d R_est, R_gt;
    Eigen::Matrix3d Pp, Po;
  };
  std::vector<Pair> pairs;
  std::size_t i_frame = 0;
  // A frame stamped t (camera clock) was exposed at IMU time t + t_d; it is
  // fed once the IMU stream has reached that time.
  auto frame_imu_s = [&](const Frame& f) { return sec(f.t_ns) + double(filter->calibration().time_offset_s); };
  int rejected = 0;
  while (i_frame < frames.size() && frame_imu_s(frames[i_frame]) <= sec(imu[i_imu].t_ns)) ++i_frame;
  ++i_imu;
  const double stream_s = sec(imu.back().t_ns);
  auto last_report = std::chrono::steady_clock::now();
  for (; i_imu < imu.size(); ++i_imu) {
    if (progress && i_imu % 256 == 0) {
      const auto now = std::chrono::steady_clock::now();
      if (now - last_report >= std::chrono::seconds(1)) {
        last_report = now;
        const double t = sec(imu[i_imu].t_ns);
        std::fprintf(stderr, "\rvio_replay: %.1f / %.1f s of the stream (%.0f %%), %zu frames", t, stream_s,
                     100.0 * t / std::max(stream_s, 1e-9), i_frame);
      }
    }
    // Strictly before this sample: a frame at a sample's time goes after it,
    // so that sample is not rejected as a duplicate of the frame time.
    while (i_frame < frames.size() && frame_imu_s(frames[i_frame]) < sec(imu[i_imu].t_ns)) {
      const Frame& fr = frames[i_frame++];
      const auto c0 = std::chrono::steady_clock::now();
      const Status su = filter->update(sec(fr.t_ns), fr.obs.data(), static_cast<int>(fr.obs.size()));
      const auto c1 = std::chrono::steady_clock::now();
      if (su != Status::kOk) {
        ++rejected;
        continue;
      }
      frame_ms.push_back(std::chrono::duration<double, std::milli>(c1 - c0).count());
      // The IMU state is now at the filter's time (IMU clock, as the ground truth).
      const std::int64_t t_state_ns = t0_ns + std::llround(filter->time_s() * 1e9);
      GtRow g;
      if (!gt.empty() && gt_at(gt, t_state_ns, g)) {
        const auto& x = filter->imu_state();
        const auto P = filter->imu_covariance();
        pairs.push_back({x.p_w, g.p, x.q_wb.toRotationMatrix(), g.q.toRotationMatrix(),
                         P.template block<3, 3>(3, 3), P.template block<3, 3>(0, 0)});
      }
    }
    const auto c0 = std::chrono::steady_clock::now();
    const Status s = filter->propagate(sec(imu[i_imu].t_ns), imu[i_imu].w, imu[i_imu].a);
    const auto c1 = std::chrono::steady_clock::now();
    if (s == Status::kOk) imu_us.push_back(std::chrono::duration<double, std::micro>(c1 - c0).count());
  }

  if (progress) std::fprintf(stderr, "\rvio_replay: %.1f / %.1f s of the stream (100 %%), %zu frames\n", stream_s,
                             stream_s, i_frame);

  // --- alignment (position + yaw) when not started from the ground truth
  Eigen::Matrix3d R_align = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_align = Eigen::Vector3d::Zero();
  if (!init_from_gt && pairs.size() > 2) {
    Eigen::Vector3d ce = Eigen::Vector3d::Zero(), cg = Eigen::Vector3d::Zero();
    for (const auto& p : pairs) {
      ce += p.p_est / double(pairs.size());
      cg += p.p_gt / double(pairs.size());
    }
    double sxy = 0, sdot = 0;  // yaw maximising sum of (R_z e) . g (Horn 1987, 1-DoF case)
    for (const auto& p : pairs) {
      const Eigen::Vector3d e = p.p_est - ce, gg = p.p_gt - cg;
      sdot += e.x() * gg.x() + e.y() * gg.y();
      sxy += e.x() * gg.y() - e.y() * gg.x();
    }
    const double yaw = std::atan2(sxy, sdot);
    R_align = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    t_align = cg - R_align * ce;
  }
  for (const auto& p : pairs) {
    const Eigen::Vector3d ep = p.p_gt - (R_align * p.p_est + t_align);
    const Eigen::Matrix3d Rh = R_align * p.R_est;
    const Eigen::Vector3d eo = so3::log(Eigen::Matrix3d(p.R_gt * Rh.transpose()));
    se_p += ep.squaredNorm();
    se_a += eo.squaredNorm();
    const Eigen::Matrix3d Pp = R_align * p.Pp * R_align.transpose();
    const Eigen::Matrix3d Po = R_align * p.Po * R_align.transpose();
    sn_p += ep.dot(Pp.ldlt().solve(ep));
    sn_o += eo.dot(Po.ldlt().solve(eo));
    ++scored;
  }
  const double n = std::max(1, scored);
  double fm = 0;
  for (double v : frame_ms) fm += v / double(std::max<std::size_t>(1, frame_ms.size()));
  double im = 0;
  for (double v : imu_us) im += v / double(std::max<std::size_t>(1, imu_us.size()));
  const double fmax = frame_ms.empty() ? 0.0 : *std::max_element(frame_ms.begin(), frame_ms.end());
  const double rows[8] = {std::sqrt(se_p / n), std::sqrt(se_a / n) * 180.0 / M_PI, sn_o / n, sn_p / n,
                          fm, percentile(frame_ms, 0.99), fmax, im};
  const char* names[8] = {"rmse_pos_m", "rmse_ori_deg", "nees_ori", "nees_pos",
                          "frame_ms_mean", "frame_ms_p99", "frame_ms_max", "imu_us_mean"};
  if (rejected > 0) std::fprintf(stderr, "warning: the filter rejected %d of %zu frames\n", rejected, frames.size());
  double rot_change_deg[2] = {0, 0}, pos_change_mm[2] = {0, 0};
  const auto& cal = filter->calibration();
  for (int c = 0; c < 2; ++c) {
    rot_change_deg[c] = so3::log(Eigen::Matrix3d(cal.R_ci[c] * opt.rig.R_ci[c].transpose())).norm() * 180.0 / M_PI;
    pos_change_mm[c] = 1e3 * (cal.t_ci[c] - opt.rig.t_ci[c]).norm();
  }
  if (csv) {
    std::printf("metric,value\n");
    for (int k = 0; k < 8; ++k) std::printf("%s,%.6g\n", names[k], (scored == 0 && k < 4) ? std::nan("") : rows[k]);
    if (Filter::kCalibDim > 0) {
      std::printf("time_offset_s,%.6g\n", double(cal.time_offset_s));
      for (int c = 0; c < 2; ++c) std::printf("cam%d_rot_change_deg,%.6g\ncam%d_pos_change_mm,%.6g\n", c, rot_change_deg[c], c, pos_change_mm[c]);
    }
  } else {
    std::printf("frames %zu, IMU samples %zu, scored %d%s\n", frame_ms.size(), imu_us.size(), scored,
                init_from_gt ? " (initialised from ground truth)" : " (aligned in position and yaw)");
    if (scored > 0) {
      std::printf("position RMSE      %.4f m\norientation RMSE   %.3f deg\n", rows[0], rows[1]);
      std::printf("NEES orientation   %.2f (3 expected)\nNEES position      %.2f (3 expected)\n", rows[2], rows[3]);
    }
    std::printf("filter per frame   mean %.3f ms, p99 %.3f ms, max %.3f ms\n", rows[4], rows[5], rows[6]);
    std::printf("filter per IMU     mean %.3f us\n", rows[7]);
    if (Filter::kCalibDim > 0) {
      std::printf("estimated t_d      %.3f ms (file: %.3f ms)\n", 1e3 * double(cal.time_offset_s), 1e3 * opt.time_offset_s);
      for (int c = 0; c < 2; ++c)
        std::printf("cam%d extrinsics    moved %.3f deg, %.2f mm from the file's\n", c, rot_change_deg[c], pos_change_mm[c]);
    }
  }
  return 0;
}

}  // namespace

int usage(std::FILE* to, int status) {
  std::fprintf(to,
               "usage: vio_replay --imu F --features F --calib F --imu-calib F [--gt F] [--init-from-gt]\n"
               "                  [--online-calib] [--keyframe-m D] [--keyframe-rad R] [--landmarks] [--format csv]\n"
               "Runs pvcoat's stereo MSCKF on recorded streams and scores it against ground truth.\n"
               "  --imu F          EuRoC IMU csv (timestamp ns, gyro xyz rad/s, accel xyz m/s^2)\n"
               "  --features F     csv timestamp_ns,cam_id,feature_id,u,v (distorted pixels)\n"
               "  --calib F        Kalibr camchain-imucam yaml (T_cam_imu, pinhole, radtan, timeshift_cam_imu)\n"
               "  --imu-calib F    Kalibr imu yaml (noise densities, random walks)\n"
               "  --gt F           EuRoC state_groundtruth_estimate0 csv, for scoring\n"
               "  --init-from-gt   start from the ground truth (else static initialisation, then alignment)\n"
               "  --online-calib   estimate camera rotations and the time offset\n"
               "  --keyframe-m D, --keyframe-rad R  keyframe window: a new keyframe per D m or R rad (0: sliding)\n"
               "  --landmarks      keep up to 40 SLAM landmarks in the state (E5's filter)\n"
               "  --format csv     metrics as csv instead of text\n"
               "  --progress       progress on stderr about once a second (default when stderr is a terminal)\n"
               "  --no-progress    no progress output\n"
               "  --help           this text\n");
  return status;
}

int main(int argc, char** argv) {
  std::string imu_path, feat_path, calib_path, imu_calib_path, gt_path;
  bool init_from_gt = false, csv = false, online_calib = false, landmarks = false;
  bool progress = isatty(fileno(stderr)) != 0;
  double keyframe_m = 0.0, keyframe_rad = 0.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--help" || a == "-h") return usage(stdout, 0);
    if (a == "--imu") imu_path = next();
    else if (a == "--features") feat_path = next();
    else if (a == "--calib") calib_path = next();
    else if (a == "--imu-calib") imu_calib_path = next();
    else if (a == "--gt") gt_path = next();
    else if (a == "--init-from-gt") init_from_gt = true;
    else if (a == "--online-calib") online_calib = true;
    else if (a == "--landmarks") landmarks = true;
    else if (a == "--progress") progress = true;
    else if (a == "--no-progress") progress = false;
    else if (a == "--format") csv = next() == "csv";
    else if (a == "--keyframe-m" || a == "--keyframe-rad") {
      const std::string v = next();
      char* end = nullptr;
      const double x = std::strtod(v.c_str(), &end);
      if (v.empty() || *end != '\0' || !std::isfinite(x) || x < 0) {
        std::fprintf(stderr, "%s needs a number >= 0, got '%s'\n", a.c_str(), v.c_str());
        return 2;
      }
      (a == "--keyframe-m" ? keyframe_m : keyframe_rad) = x;
    }
    else {
      std::fprintf(stderr, "unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  if (imu_path.empty() || feat_path.empty() || calib_path.empty() || imu_calib_path.empty()) {
    return usage(stderr, 2);
  }
  std::vector<ImuRow> imu;
  std::vector<Frame> frames;
  std::vector<GtRow> gt;
  estimation::MsckfOptions<double> opt;
  if (progress) std::fprintf(stderr, "vio_replay: reading %s and %s\n", imu_path.c_str(), feat_path.c_str());
  if (!read_imu(imu_path, imu)) return std::fprintf(stderr, "cannot read IMU %s\n", imu_path.c_str()), 1;
  if (!read_features(feat_path, frames)) return std::fprintf(stderr, "cannot read features %s\n", feat_path.c_str()), 1;
  if (!read_calib(calib_path, imu_calib_path, opt)) return 1;
  opt.keyframe_min_translation_m = keyframe_m;
  opt.keyframe_min_rotation_rad = keyframe_rad;
  if (!gt_path.empty() && !read_gt(gt_path, gt)) return std::fprintf(stderr, "cannot read ground truth %s\n", gt_path.c_str()), 1;
  if (init_from_gt && gt.empty()) return std::fprintf(stderr, "--init-from-gt needs --gt\n"), 1;

  if (landmarks) {
    return online_calib ? run<estimation::CalibratingLandmarkMsckfConfig>(imu, frames, gt, opt, init_from_gt, csv, progress)
                        : run<estimation::LandmarkMsckfConfig>(imu, frames, gt, opt, init_from_gt, csv, progress);
  }
  return online_calib ? run<estimation::CalibratingMsckfConfig>(imu, frames, gt, opt, init_from_gt, csv, progress)
                      : run<estimation::DefaultMsckfConfig>(imu, frames, gt, opt, init_from_gt, csv, progress);
}
