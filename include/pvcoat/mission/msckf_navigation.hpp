// pvcoat/mission/msckf_navigation.hpp — the MSCKF as the coating mission's
// Navigation policy (mission/navigation.hpp): it takes the raw IMU and stereo
// feature streams, initialises itself on the pad, and says when its estimate
// is no longer fit to fly on.
//
// Initialisation: the vehicle stands on the pad; the first `Window` IMU
// samples that pass the stillness test give tilt and gyro bias
// (estimation/static_initializer.hpp). Position and heading are not
// observable from an IMU at rest: the pad pose given in the options defines
// them (default: the origin, heading along world x), so the mission frame is
// the pad frame.
//
// Health (the paper's "VIO health" input to the stage manager, Fig. 2): an
// MSCKF keeps propagating without images but its position error then grows
// with the cube of time (IMU double integration of a bias error; Mourikis &
// Roumeliotis, ICRA 2007, Sec. IV), so the estimate is declared unhealthy
//   - before initialisation,
//   - when for more than `max_visual_gap_s` no frame has been accepted by the
//     filter with at least `min_observations` feature observations in it
//     (a camera that has stopped delivering, is blind or is rejected; the
//     MSCKF itself updates only when tracks end, so a still camera that sees
//     the scene is not a fault),
//   - when the filter's own position standard deviation (largest axis)
//     exceeds `max_sigma_position_m`,
//   - when a filter call failed with a non-recoverable Status (non-finite).
// Health comes back by itself once updates succeed again and the covariance
// has shrunk (the stage manager keeps an aborting vehicle in Abort anyway).
//
// Standing still: with the motors off on the ground the caller knows the
// vehicle does not move and calls zero_velocity() (a ZUPT, as OpenVINS does
// when it detects standstill), which keeps velocity and tilt from drifting
// while the camera sees no parallax.
//
// Times are the IMU clock (s, double); the camera clock must be the same one
// or the filter's time-offset calibration must take the difference.
#pragma once

#include <cmath>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/estimation/msckf.hpp"
#include "pvcoat/estimation/static_initializer.hpp"
#include "pvcoat/mission/navigation.hpp"

namespace pvcoat::mission {

template <typename Scalar>
struct MsckfNavigationOptions {
  Vector3<Scalar> pad_position_w = Vector3<Scalar>::Zero();  // body origin on the pad (m)
  Scalar max_visual_gap_s = Scalar(0.5);       // 15 frames at 30 Hz without a good update
  int min_observations = 10;                   // observations in a frame for it to count
  Scalar max_sigma_position_m = Scalar(0.25);  // a 7 cm sweep spacing is meaningless beyond
  Status validate() const {
    if (!all_finite(pad_position_w) || !is_finite(max_visual_gap_s) ||
        !is_finite(max_sigma_position_m)) {
      return Status::kNonFinite;
    }
    if (!(max_visual_gap_s > Scalar(0)) || !(max_sigma_position_m > Scalar(0)) || min_observations < 1) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

/// Filter: an estimation::Msckf configuration (e.g. estimation::DefaultMsckf<double>).
template <typename Filter, int InitWindow = 250>
class MsckfNavigation {
 public:
  using Scalar = typename Filter::ScalarType;
  using Options = MsckfNavigationOptions<Scalar>;
  using Observation = estimation::FeatureObservation<Scalar>;

  /// Configures the filter and the monitor; back to "waiting on the pad".
  Status configure(const estimation::MsckfOptions<Scalar>& filter_options, const Options& o) {
    const Status s = o.validate();
    if (s != Status::kOk) return s;
    const Status f = filter_.configure(filter_options);
    if (f != Status::kOk) return f;
    opt_ = o;
    init_ = estimation::StaticInitializer<Scalar, InitWindow>{};
    fault_ = false;
    has_imu_ = false;
    t_last_good_update_s_ = 0.0;
    return Status::kOk;
  }

  /// One IMU sample (rad/s, m/s^2, IMU frame). Before initialisation it feeds
  /// the static initialiser and initialises the filter as soon as the window
  /// is still; afterwards it propagates. The filter's Status is returned.
  Status imu(double t_s, const Vector3<Scalar>& omega_m, const Vector3<Scalar>& accel_m) {
    if (!is_finite(t_s) || !all_finite(omega_m) || !all_finite(accel_m)) return Status::kNonFinite;
    if (has_imu_ && !(t_s > t_imu_s_)) return Status::kOutOfOrder;
    if (!filter_.initialized()) {
      const Status a = init_.add(omega_m, accel_m);
      if (a != Status::kOk) return a;
      estimation::ImuState<Scalar> x0;
      if (init_.estimate(x0) == Status::kOk) {
        x0.p_w = opt_.pad_position_w;
        const Status i = filter_.initialize(t_s, x0);
        if (i != Status::kOk) return i;
        t_last_good_update_s_ = t_s;
      }
    } else {
      const Status p = filter_.propagate(t_s, omega_m, accel_m);
      if (p == Status::kNonFinite) fault_ = true;
      if (p != Status::kOk) return p;
    }
    omega_m_ = omega_m;
    accel_m_ = accel_m;
    t_imu_s_ = t_s;
    has_imu_ = true;
    return Status::kOk;
  }

  /// One stereo frame (both cameras' observations, estimation/feature_track.hpp).
  /// Ignored (kNotInitialized) before initialisation.
  Status frame(double t_s, const Observation* obs, int n_obs) {
    if (!filter_.initialized()) return Status::kNotInitialized;
    estimation::MsckfFrameStats st;
    const Status s = filter_.update(t_s, obs, n_obs, &st);
    last_stats_ = st;
    if (s == Status::kNonFinite) fault_ = true;
    if (s == Status::kOk && n_obs >= opt_.min_observations) t_last_good_update_s_ = t_s;
    return s;
  }

  /// The vehicle is known to stand still (e.g. disarmed on the ground): a
  /// zero-velocity update with std sigma_m_s. kNotInitialized before
  /// initialisation; the filter's Status otherwise.
  Status zero_velocity(Scalar sigma_m_s = Scalar(0.01)) {
    if (!filter_.initialized()) return Status::kNotInitialized;
    const Status s = filter_.update_zero_velocity(sigma_m_s);
    if (s == Status::kNonFinite) fault_ = true;
    return s;
  }

  Status estimate(NavigationEstimate<Scalar>& out) const {
    if (!filter_.initialized()) return Status::kNotInitialized;
    const auto& x = filter_.imu_state();
    NavigationEstimate<Scalar> e;
    e.t_s = filter_.time_s();
    e.p_w = x.p_w;
    e.v_w = x.v_w;
    e.q_wb = x.q_wb;
    e.omega_b = omega_m_ - x.bg_b;
    // IMU: f_b = R_wb^T (a_w - g_w) (estimation/imu_state.hpp).
    e.a_w = x.q_wb * (accel_m_ - x.ba_b) + Vector3<Scalar>(Scalar(0), Scalar(0), -kGravity<Scalar>);
    e.healthy = healthy();
    out = e;
    return Status::kOk;
  }

  bool healthy() const {
    if (!filter_.initialized() || fault_) return false;
    if (t_imu_s_ - t_last_good_update_s_ > double(opt_.max_visual_gap_s)) return false;
    const Scalar var_max = filter_.position_variance_m2().maxCoeff();
    return var_max <= opt_.max_sigma_position_m * opt_.max_sigma_position_m;
  }

  Filter& filter() { return filter_; }
  const Filter& filter() const { return filter_; }
  const estimation::MsckfFrameStats& last_frame_stats() const { return last_stats_; }
  bool initialized() const { return filter_.initialized(); }

 private:
  Filter filter_{};
  Options opt_{};
  estimation::StaticInitializer<Scalar, InitWindow> init_{};
  estimation::MsckfFrameStats last_stats_{};
  Vector3<Scalar> omega_m_ = Vector3<Scalar>::Zero(), accel_m_ = Vector3<Scalar>::Zero();
  double t_imu_s_ = 0.0, t_last_good_update_s_ = 0.0;
  bool has_imu_ = false, fault_ = false;
};

}  // namespace pvcoat::mission
