// tests/fuzz/fuzz_msckf.cpp — drives the MSCKF (estimation/msckf.hpp) through
// configure(), both initialize() forms, then an interleaved stream of
// propagate() (IMU samples at fuzzed times: duplicates, backwards, denormal
// and huge gaps, NaN / huge rates and accelerations), update() (frames at
// fuzzed times carrying garbage tracks: random, huge and duplicate ids, a
// camera index past 1, NaN and out-of-image pixels, ids that return after a
// gap, mixed with pixels projected from fixed world points through the
// estimate so that tracks triangulate and the EKF update runs),
// update_zero_velocity() and re-configuration. Four small filters (4 clones,
// 64 tracks, 8 features per update), one per build (see the end of the file),
// instantiated here, sanitised: double and float without landmarks, double
// with three SLAM landmarks, float estimating the time offset and extrinsics.
//
// Invariants, after every call:
//  - the covariance is finite with a non-negative diagonal (a variance), and
//    symmetric: |P_ij - P_ji| <= 64 eps sqrt(P_ii P_jj) + tiny. The filter
//    mirrors every block it writes and symmetrises after each update, so a
//    difference can only be rounding, and for a PSD matrix |P_ij| <=
//    sqrt(P_ii P_jj) bounds the size of the entry it is rounding of;
//  - the IMU state, every clone pose, every active landmark and the
//    calibration are finite; quaternions have unit norm within the band
//    initialize() itself accepts (ScalarTraits::kUnitNormBand);
//  - time_s() never decreases; clone, track and landmark counts stay within
//    the configuration's capacities;
//  - a call that returns anything but kOk has left the state, the covariance,
//    the windows, the calibration and the stats output bit-identical (copy
//    before, compare after) — except update()'s kDegenerate, which by design
//    keeps the frame's clone and drops only the measurement update (checked:
//    finite, healthy, and the IMU covariance block not grown by it);
//  - per-frame stats are non-negative and consistent: used features <=
//    min(candidates, kFeaturesPerUpdate), rejected observations <= n_obs,
//    landmark counters <= kLandmarks; the running totals thus only grow.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <type_traits>
#include <vector>

#include "fuzz/fuzz_input.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/so3.hpp"
#include "pvcoat/estimation/msckf.hpp"

namespace {

using pvcoat::Status;
namespace est = pvcoat::estimation;
using pvcoat::fuzz::Input;

struct FuzzConfig : est::DefaultMsckfConfig {
  static constexpr int kClones = 4;
  static constexpr int kTracks = 64;
  static constexpr int kFeaturesPerUpdate = 8;
};
struct FuzzLandmarkConfig : FuzzConfig {
  static constexpr int kLandmarks = 3;
};
struct FuzzCalibratingConfig : FuzzConfig {
  using Calibration = est::FullOnlineCalibration;
};
static_assert(FuzzLandmarkConfig::kLandmarks == 3, "named here: unused in the builds without it");

constexpr int kWorldPoints = 24;  // ids 0..23 are real points, seen consistently
constexpr int kMaxObs = 48;       // per frame: more than kTracks / 2 with stereo pairs

template <typename Derived>
bool bits_equal(const Eigen::DenseBase<Derived>& a, const Eigen::DenseBase<Derived>& b) {
  using S = typename Derived::Scalar;
  for (Eigen::Index j = 0; j < a.cols(); ++j) {
    for (Eigen::Index i = 0; i < a.rows(); ++i) {
      const S x = a(i, j), y = b(i, j);
      if (std::memcmp(&x, &y, sizeof x) != 0) return false;
    }
  }
  return true;
}
template <typename T, typename = std::enable_if_t<std::is_floating_point<T>::value>>
bool bits_equal(T a, T b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

bool stats_equal(const est::MsckfFrameStats& a, const est::MsckfFrameStats& b) {
  return std::memcmp(&a, &b, sizeof a) == 0;  // a struct of ints: no padding
}

template <typename Filter>
struct Snapshot {
  using S = typename Filter::ScalarType;
  std::vector<S> P;
  typename Filter::State x;
  double t = 0;
  int clones = 0, tracks = 0, landmarks = 0;
  bool init = false;
  std::array<typename Filter::Clone, Filter::kClones> clone{};
  std::array<typename Filter::Landmark, (Filter::kLandmarks > 0 ? Filter::kLandmarks : 1)> lm{};
  est::CameraImuCalibration<S> cal;

  void take(Filter& f) {
    const auto C = f.covariance();  // flushes the deferred cross-covariance: no change of value
    P.assign(C.data(), C.data() + Filter::kDim * Filter::kDim);
    x = f.imu_state();
    t = f.time_s();
    clones = f.num_clones();
    tracks = f.num_tracks();
    landmarks = f.num_landmarks();
    init = f.initialized();
    for (int s = 0; s < Filter::kClones; ++s) clone[static_cast<std::size_t>(s)] = f.clone(s);
    for (int j = 0; j < Filter::kLandmarks; ++j) lm[static_cast<std::size_t>(j)] = f.landmark(j);
    cal = f.calibration();
  }

  bool same(Filter& f) const {
    const auto C = f.covariance();
    if (std::memcmp(P.data(), C.data(), P.size() * sizeof(S)) != 0) return false;
    const auto& y = f.imu_state();
    if (!bits_equal(x.q_wb.coeffs(), y.q_wb.coeffs()) || !bits_equal(x.p_w, y.p_w) || !bits_equal(x.v_w, y.v_w) ||
        !bits_equal(x.bg_b, y.bg_b) || !bits_equal(x.ba_b, y.ba_b)) {
      return false;
    }
    if (!bits_equal(t, f.time_s()) || clones != f.num_clones() || tracks != f.num_tracks() ||
        landmarks != f.num_landmarks() || init != f.initialized()) {
      return false;
    }
    for (int s = 0; s < Filter::kClones; ++s) {
      const auto& a = clone[static_cast<std::size_t>(s)];
      const auto& b = f.clone(s);
      if (a.seq != b.seq || !bits_equal(a.t_s, b.t_s) || !bits_equal(a.q_wb.coeffs(), b.q_wb.coeffs()) ||
          !bits_equal(a.p_w, b.p_w) || !bits_equal(a.q_fej.coeffs(), b.q_fej.coeffs()) || !bits_equal(a.p_fej, b.p_fej)) {
        return false;
      }
    }
    for (int j = 0; j < Filter::kLandmarks; ++j) {
      const auto& a = lm[static_cast<std::size_t>(j)];
      const auto& b = f.landmark(j);
      if (a.active != b.active || a.id != b.id || !bits_equal(a.p_w, b.p_w)) return false;
    }
    const auto& c = f.calibration();
    for (int k = 0; k < 2; ++k) {
      if (!bits_equal(cal.R_ci[k], c.R_ci[k]) || !bits_equal(cal.t_ci[k], c.t_ci[k])) return false;
    }
    return bits_equal(cal.time_offset_s, c.time_offset_s);
  }
};

template <typename S>
bool unit(const pvcoat::Quaternion<S>& q) {
  return std::abs(q.norm() - S(1)) <= pvcoat::ScalarTraits<S>::kUnitNormBand;
}

template <typename Filter>
void check_healthy(Filter& f) {
  using S = typename Filter::ScalarType;
  constexpr int n = Filter::kDim;
  const auto P = f.covariance();
  PVCOAT_FUZZ_CHECK(P.allFinite());
  const S eps = std::numeric_limits<S>::epsilon();
  const S tiny = std::numeric_limits<S>::min();
  for (int i = 0; i < n; ++i) {
    PVCOAT_FUZZ_CHECK(P(i, i) >= S(0));
    for (int j = 0; j < i; ++j) {
      const S scale = std::sqrt(P(i, i)) * std::sqrt(P(j, j));
      PVCOAT_FUZZ_CHECK(std::abs(P(i, j) - P(j, i)) <= S(64) * eps * scale + tiny);
    }
  }
  const auto& x = f.imu_state();
  PVCOAT_FUZZ_CHECK(pvcoat::all_finite(x.q_wb) && unit(x.q_wb));
  PVCOAT_FUZZ_CHECK(x.p_w.allFinite() && x.v_w.allFinite() && x.bg_b.allFinite() && x.ba_b.allFinite());
  PVCOAT_FUZZ_CHECK(std::isfinite(f.time_s()));
  PVCOAT_FUZZ_CHECK(f.omega_b().allFinite());
  PVCOAT_FUZZ_CHECK(f.num_clones() >= 0 && f.num_clones() <= Filter::kClones);
  PVCOAT_FUZZ_CHECK(f.num_tracks() >= 0 && f.num_tracks() <= FuzzConfig::kTracks);
  PVCOAT_FUZZ_CHECK(f.num_landmarks() >= 0 && f.num_landmarks() <= Filter::kLandmarks);
  for (int s = 0; s < Filter::kClones; ++s) {
    const auto& c = f.clone(s);
    if (c.seq == 0) continue;
    PVCOAT_FUZZ_CHECK(pvcoat::all_finite(c.q_wb) && unit(c.q_wb) && c.p_w.allFinite());
    PVCOAT_FUZZ_CHECK(std::isfinite(c.t_s));
  }
  for (int j = 0; j < Filter::kLandmarks; ++j) {
    if (f.landmark(j).active) PVCOAT_FUZZ_CHECK(f.landmark(j).p_w.allFinite());
  }
  const auto& cal = f.calibration();
  for (int k = 0; k < 2; ++k) PVCOAT_FUZZ_CHECK(cal.R_ci[k].allFinite() && cal.t_ci[k].allFinite());
  PVCOAT_FUZZ_CHECK(std::isfinite(cal.time_offset_s));
  const auto Pi = f.imu_covariance();  // the always-current block agrees with the full view
  PVCOAT_FUZZ_CHECK(bits_equal(Pi, typename Filter::Matrix15(P.template topLeftCorner<15, 15>())));
}

template <typename S>
est::MsckfOptions<S> fuzz_options(Input& in) {
  est::MsckfOptions<S> o;
  o.rig = est::StereoRig<S>::d455_like();
  const std::uint8_t b = in.byte();
  o.joseph_form = (b & 1u) != 0;
  o.first_estimate_jacobians = (b & 2u) == 0;
  o.clone_position_fej = (b & 4u) == 0;
  if (b & 8u) o.sigma_pixel_px = static_cast<S>(in.number(0.3, 3.0));
  if (b & 16u) o.chi2_multiplier = static_cast<S>(in.number(0.5, 20.0));
  if (b & 32u) {
    o.keyframe_min_translation_m = static_cast<S>(in.number(0.0, 0.2));
    o.keyframe_min_rotation_rad = static_cast<S>(in.number(0.0, 0.2));
    o.keyframe_recent_clones = in.integer(0, 3);
  }
  if (b & 64u) o.landmark_max_linearity_index = static_cast<S>(in.number(0.0, 1.0));
  if (b & 128u) o.time_offset_s = static_cast<S>(in.number(-0.01, 0.01));
  return o;
}

template <typename Filter>
struct Harness {
  using S = typename Filter::ScalarType;
  using V3 = pvcoat::Vector3<S>;
  Filter& f;
  Input& in;
  std::array<V3, kWorldPoints> world{};
  std::array<est::FeatureObservation<S>, kMaxObs> obs{};
  std::int64_t totals[6] = {0, 0, 0, 0, 0, 0};  // running counts of the frame stats

  void make_world() {
    // Points 2-6 m in front of camera 0 at the initial pose, spread over the image.
    const auto& x = f.imu_state();
    const auto& rig = f.options().rig;
    for (int k = 0; k < kWorldPoints; ++k) {
      const S u = S(40) + S(560) * S(k % 6) / S(5), v = S(40) + S(400) * S(k / 6) / S(3);
      const S depth = S(2) + S(k % 5);
      const V3 p_c((u - rig.cam[0].cx) / rig.cam[0].fx * depth, (v - rig.cam[0].cy) / rig.cam[0].fy * depth, depth);
      const V3 p_i = rig.R_ci[0].transpose() * (p_c - rig.t_ci[0]);
      world[static_cast<std::size_t>(k)] = x.q_wb * p_i + x.p_w;
    }
  }

  std::uint64_t fuzz_id() {
    const std::uint8_t m = in.byte();
    if (m < 200) return static_cast<std::uint64_t>(m % (kWorldPoints + 8));  // real points and a few others
    if (m < 220) return std::numeric_limits<std::uint64_t>::max() - (m & 3u);
    std::uint64_t id = 0;
    for (int i = 0; i < 8; ++i) id = (id << 8) | in.byte();
    return id;
  }

  /// Fills obs; returns how many.
  int make_frame() {
    const int n = in.integer(0, kMaxObs);
    const bool consistent = in.flag();
    const auto& x = f.imu_state();
    const auto& cal = f.calibration();
    const auto& rig = f.options().rig;
    for (int i = 0; i < n; ++i) {
      auto& o = obs[static_cast<std::size_t>(i)];
      o.id = fuzz_id();
      const std::uint8_t c = in.byte();
      o.cam = c < 240 ? static_cast<std::uint8_t>(c & 1u) : c;
      bool projected = false;
      if (consistent && o.id < static_cast<std::uint64_t>(kWorldPoints) && o.cam <= 1) {
        const V3 p_i = x.q_wb.conjugate() * (world[static_cast<std::size_t>(o.id)] - x.p_w);
        const V3 p_c = cal.R_ci[o.cam] * p_i + cal.t_ci[o.cam];
        pvcoat::Vector2<S> uv;
        if (rig.cam[o.cam].project(p_c, uv) == Status::kOk) {
          o.u = uv.x() + static_cast<S>(in.number(-1.0, 1.0));
          o.v = uv.y() + static_cast<S>(in.number(-1.0, 1.0));
          projected = true;
        }
      }
      if (!projected) {
        o.u = static_cast<S>(in.number(-50.0, 700.0));
        o.v = static_cast<S>(in.number(-50.0, 530.0));
      }
    }
    return n;
  }

  void propagate_once(double t, const V3& w, const V3& a) {
    Snapshot<Filter> before;
    before.take(f);
    const Status s = f.propagate(t, w, a);
    if (s != Status::kOk) {
      PVCOAT_FUZZ_CHECK(before.same(f));
    } else {
      PVCOAT_FUZZ_CHECK(f.time_s() > before.t);
      PVCOAT_FUZZ_CHECK(bits_equal(f.time_s(), t));
    }
    check_healthy(f);
  }

  V3 vec(double lo, double hi) {
    const double a = in.number(lo, hi), b = in.number(lo, hi), c = in.number(lo, hi);
    return V3(static_cast<S>(a), static_cast<S>(b), static_cast<S>(c));
  }

  void op_propagate() {
    const std::uint8_t m = in.byte();
    double t;
    if (m < 150) {
      t = f.time_s() + in.number(1e-4, 0.01);
    } else if (m < 180) {
      t = f.time_s();  // duplicate
    } else if (m < 200) {
      t = f.time_s() - in.in_range(0.0, 0.01);  // backwards
    } else {
      t = in.number(-10.0, 1e3);
    }
    const V3 w = vec(-3.0, 3.0);
    V3 a = vec(-3.0, 3.0);
    a.z() += S(9.81);
    propagate_once(t, w, a);
  }

  void op_burst() {
    // Clean 500 Hz samples: moves the time on at a byte cost that lets the
    // window fill and tracks age.
    const int n = in.integer(1, 60);
    const V3 w(static_cast<S>(in.in_range(-1, 1)), static_cast<S>(in.in_range(-1, 1)), static_cast<S>(in.in_range(-1, 1)));
    const V3 a(static_cast<S>(in.in_range(-2, 2)), static_cast<S>(in.in_range(-2, 2)), static_cast<S>(9.81 + in.in_range(-2, 2)));
    for (int i = 0; i < n; ++i) propagate_once(f.time_s() + 0.002, w, a);
  }

  void op_update() {
    const std::uint8_t m = in.byte();
    double t;
    const double td = static_cast<double>(f.calibration().time_offset_s);
    if (m < 150) {
      t = f.time_s() - td;  // exposure at the latest IMU sample
    } else if (m < 200) {
      t = f.time_s() - td + in.number(0.0, 0.01);
    } else {
      t = in.number(-10.0, 1e3);
    }
    int n = make_frame();
    const est::FeatureObservation<S>* p = obs.data();
    const std::uint8_t bad = in.byte();
    if (bad == 255) p = nullptr;
    if (bad == 254) n = -n - 1;
    est::MsckfFrameStats st;
    st.candidates = -7;  // a sentinel: a rejected frame must not write the stats
    const est::MsckfFrameStats sentinel = st;
    Snapshot<Filter> before;
    before.take(f);
    const Status s = f.update(t, p, n, &st);
    if (s != Status::kOk && s != Status::kDegenerate) {
      PVCOAT_FUZZ_CHECK(before.same(f));
      PVCOAT_FUZZ_CHECK(stats_equal(st, sentinel));
    } else {
      PVCOAT_FUZZ_CHECK(n >= 0);
      PVCOAT_FUZZ_CHECK(f.time_s() >= before.t);
      PVCOAT_FUZZ_CHECK(f.num_clones() >= 1);
      PVCOAT_FUZZ_CHECK(st.observations_rejected >= 0 && st.observations_rejected <= n);
      // Every dropped observation counted once, by its reason; every candidate
      // beyond the per-update budget counted.
      PVCOAT_FUZZ_CHECK(st.observations_outside >= 0 && st.observations_duplicate >= 0 &&
                        st.observations_over_capacity >= 0 && st.tracks_single_view >= 0);
      PVCOAT_FUZZ_CHECK(st.observations_rejected ==
                        st.observations_outside + st.observations_duplicate + st.observations_over_capacity);
      PVCOAT_FUZZ_CHECK(st.candidates_over_budget == std::max(0, st.candidates - FuzzConfig::kFeaturesPerUpdate));
      PVCOAT_FUZZ_CHECK(st.candidates >= 0 && st.triangulation_failed >= 0 && st.gated_out >= 0);
      PVCOAT_FUZZ_CHECK(st.features_used >= 0 && st.features_used <= st.candidates &&
                        st.features_used <= FuzzConfig::kFeaturesPerUpdate);
      PVCOAT_FUZZ_CHECK(st.triangulation_failed + st.gated_out + st.features_used <= st.candidates);
      PVCOAT_FUZZ_CHECK(st.rows >= 0 && st.compressed_rows >= 0);
      PVCOAT_FUZZ_CHECK(st.slam_updates >= 0 && st.slam_updates <= Filter::kLandmarks);
      PVCOAT_FUZZ_CHECK(st.slam_gated_out >= 0 && st.slam_gated_out <= Filter::kLandmarks);
      PVCOAT_FUZZ_CHECK(st.landmarks_initialized >= 0 && st.landmarks_initialized <= Filter::kLandmarks);
      PVCOAT_FUZZ_CHECK(st.landmarks_marginalized >= 0 && st.landmarks_too_nonlinear >= 0);
      const int add[6] = {st.observations_rejected, st.candidates, st.features_used,
                          st.slam_updates,          st.landmarks_initialized, st.landmarks_marginalized};
      for (int k = 0; k < 6; ++k) {
        const std::int64_t prev = totals[k];
        totals[k] += add[k];
        PVCOAT_FUZZ_CHECK(totals[k] >= prev);
      }
      if (s == Status::kDegenerate) {
        // The measurement update was refused: the IMU block is the propagated
        // one, so no variance may have shrunk below the pre-frame value more
        // than a clone marginalisation can (it does not touch the IMU block).
        const auto Pi = f.imu_covariance();
        for (int i = 0; i < 15; ++i) {
          PVCOAT_FUZZ_CHECK(Pi(i, i) >= before.P[static_cast<std::size_t>(i * Filter::kDim + i)]);
        }
      }
    }
    check_healthy(f);
  }

  void op_zero_velocity() {
    const S sigma = static_cast<S>(in.number(1e-3, 1.0));
    Snapshot<Filter> before;
    before.take(f);
    const Status s = f.update_zero_velocity(sigma);
    if (s != Status::kOk) PVCOAT_FUZZ_CHECK(before.same(f));
    check_healthy(f);
  }

  void op_configure() {
    const est::MsckfOptions<S> o = fuzz_options<S>(in);
    const est::MsckfOptions<S> old = f.options();
    Snapshot<Filter> before;
    before.take(f);
    const Status s = f.configure(o);
    if (s != Status::kOk) {
      PVCOAT_FUZZ_CHECK(before.same(f));
      const auto& now = f.options();
      PVCOAT_FUZZ_CHECK(bits_equal(old.sigma_pixel_px, now.sigma_pixel_px) &&
                        bits_equal(old.chi2_multiplier, now.chi2_multiplier) &&
                        bits_equal(old.keyframe_min_translation_m, now.keyframe_min_translation_m) &&
                        bits_equal(old.keyframe_min_rotation_rad, now.keyframe_min_rotation_rad) &&
                        old.keyframe_recent_clones == now.keyframe_recent_clones &&
                        bits_equal(old.time_offset_s, now.time_offset_s) && old.joseph_form == now.joseph_form);
    }
    check_healthy(f);
  }

  bool start() {
    Snapshot<Filter> before;
    before.take(f);
    if (f.propagate(1.0, V3::Zero(), V3(S(0), S(0), S(9.81))) != Status::kNotInitialized) return false;
    if (f.update(1.0, nullptr, 0) != Status::kNotInitialized) return false;
    if (f.update_zero_velocity(S(0.1)) != Status::kNotInitialized) return false;
    PVCOAT_FUZZ_CHECK(before.same(f));
    if (f.configure(fuzz_options<S>(in)) != Status::kOk) {
      PVCOAT_FUZZ_CHECK(before.same(f));
      est::MsckfOptions<S> o;
      o.rig = est::StereoRig<S>::d455_like();
      PVCOAT_FUZZ_CHECK(f.configure(o) == Status::kOk);
    }
    before.take(f);  // configure() sets the calibration from the rig
    for (int attempt = 0; attempt < 3 && !f.initialized(); ++attempt) {
      typename Filter::State x;
      x.q_wb = pvcoat::so3::exp_quat(vec(-4.0, 4.0));
      x.p_w = vec(-10.0, 10.0);
      x.v_w = vec(-3.0, 3.0);
      x.bg_b = vec(-0.05, 0.05);
      x.ba_b = vec(-0.5, 0.5);
      const double t0 = in.number(0.0, 100.0);
      Status s;
      if (in.flag()) {
        typename Filter::Matrix15 A;
        for (int j = 0; j < 15; ++j) {
          for (int i = 0; i < 15; ++i) A(i, j) = static_cast<S>(in.flag() ? in.number(-0.1, 0.1) : 0.0);
        }
        typename Filter::Matrix15 P0 = A * A.transpose();
        P0.diagonal().array() += static_cast<S>(in.number(1e-8, 1e-2));
        if (in.byte() == 0) P0(0, 1) += S(1);  // not symmetric
        s = f.initialize(t0, x, P0);
      } else {
        s = f.initialize(t0, x);
      }
      if (s != Status::kOk) {
        PVCOAT_FUZZ_CHECK(before.same(f));
        PVCOAT_FUZZ_CHECK(!f.initialized());
      }
    }
    if (!f.initialized()) {
      PVCOAT_FUZZ_CHECK(f.initialize(0.0, typename Filter::State{}) == Status::kOk);
    }
    check_healthy(f);
    make_world();
    return true;
  }

  void run() {
    if (!start()) PVCOAT_FUZZ_CHECK(false);
    for (int k = 0; k < 400 && !in.empty(); ++k) {
      const std::uint8_t op = in.byte() % 16;
      if (op < 5) {
        op_propagate();
      } else if (op < 8) {
        op_burst();
      } else if (op < 13) {
        op_update();
      } else if (op < 14) {
        op_zero_velocity();
      } else if (op < 15) {
        op_configure();
      } else {
        // initialize again mid-flight (state and windows reset)
        typename Filter::State x;
        x.q_wb = pvcoat::so3::exp_quat(vec(-4.0, 4.0));
        x.p_w = vec(-10.0, 10.0);
        x.v_w = vec(-3.0, 3.0);
        Snapshot<Filter> before;
        before.take(f);
        const Status s = f.initialize(in.number(0.0, 100.0), x);
        if (s != Status::kOk) PVCOAT_FUZZ_CHECK(before.same(f));
        else make_world();
        check_healthy(f);
      }
    }
  }
};

template <typename Filter>
void drive(Input& in) {
  auto f = std::make_unique<Filter>();
  Harness<Filter> h{*f, in};
  h.run();
}

}  // namespace

// One filter per build: each costs about 80 s of compiler time at -O1 with
// the sanitizers (the whole filter is instantiated here, instrumented), so
// the default build flies the double filter with landmarks (every MSCKF
// feature path, plus the SLAM ones) and -DPVCOAT_FUZZ_MSCKF_FILTER=0, 1, 3
// selects the others: 0 double, 1 float, 3 float estimating extrinsics and
// time offset. The first byte is read in every build, so corpora are shared.
#ifndef PVCOAT_FUZZ_MSCKF_FILTER
#define PVCOAT_FUZZ_MSCKF_FILTER 2
#endif

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Input in(data, size);
  (void)in.byte();
#if PVCOAT_FUZZ_MSCKF_FILTER == 0
  drive<est::Msckf<double, FuzzConfig>>(in);
#elif PVCOAT_FUZZ_MSCKF_FILTER == 1
  drive<est::Msckf<float, FuzzConfig>>(in);
#elif PVCOAT_FUZZ_MSCKF_FILTER == 2
  drive<est::Msckf<double, FuzzLandmarkConfig>>(in);
#else
  drive<est::Msckf<float, FuzzCalibratingConfig>>(in);
#endif
  return 0;
}
