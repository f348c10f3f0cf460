// tests/embedded/firmware_step.cpp — the float flight path as a Cortex-M4F
// flight controller runs it, cross-compiled and linked by
// tests/embedded/check_firmware.py: one rate-loop step (cascade with per-rotor
// ground-effect compensation over the panel and the thrust-corrected mass
// estimator on the flight controller's microsecond clock as its mass policy,
// mixer inside) and the panel plane fit from a
// depth cloud. The check reads the linked image: no malloc, printf, C++
// exception or soft-double routine may be reachable from these entry points.
//
// Nothing here runs; the entry points exist so that --gc-sections keeps
// exactly their call graphs. Inputs arrive through volatile objects, as from
// a driver, so the compiler cannot fold the computation away.
#include <cstdint>

#include "pvcoat/aero/ground_effect_compensation.hpp"
#include "pvcoat/control/cascade.hpp"
#include "pvcoat/geometry/panel.hpp"
#include "pvcoat/payload/thrust_corrected_mass_estimator.hpp"
#include "pvcoat/perception/ransac_plane.hpp"

namespace {

using S = float;
using Compensation = pvcoat::aero::GroundEffectCompensation<pvcoat::geometry::Panel<S>>;
// Microsecond time (payload/time_base.hpp): double-seconds stamps would be
// soft-double on this FPU, which is single precision only.
using MassEstimator = pvcoat::payload::ThrustCorrectedMassEstimator<S, pvcoat::payload::MicrosecondTime>;
using FlightCascade = pvcoat::control::Cascade<S, Compensation, MassEstimator>;
constexpr int kCloudPoints = 256;  // one depth tile, as the panel detector crops it

FlightCascade g_cascade;
pvcoat::perception::RansacPlaneFitter<S, kCloudPoints> g_fitter;

struct Inputs {
  FlightCascade::State x;
  FlightCascade::Setpoint sp;
  pvcoat::payload::ThrustMeasurement<S> thrust;
  pvcoat::Vector3<S> cloud_c[kCloudPoints];
  std::int64_t time_us;  // the flight controller's timer (PX4: hrt_absolute_time())
};
volatile std::uint8_t g_input_bytes[sizeof(Inputs)];
volatile S g_omega_out[4];
volatile std::uint8_t g_status_out;

const Inputs& inputs() {
  // The volatile buffer stands for DMA'd driver data; reading it byte by byte
  // keeps every input opaque to the optimiser.
  static Inputs in;
  auto* dst = reinterpret_cast<volatile std::uint8_t*>(&in);
  for (unsigned i = 0; i < sizeof(Inputs); ++i) dst[i] = g_input_bytes[i];
  return in;
}

}  // namespace

/// Ground: vehicle, gains, rho from the vehicle's own fit, the tank.
extern "C" __attribute__((noinline, used)) std::uint8_t pvcoat_fw_configure() {
  pvcoat::aero::GroundEffectCompensationParams<S> ge;
  ge.model.rho = S(5.71);  // paper Sec. IV-A
  if (g_cascade.compensation().configure(ge) != pvcoat::Status::kOk) return 1;
  if (g_cascade.configure(pvcoat::model::QuadrotorParams<S>{}, pvcoat::control::CascadeConfig<S>{}) !=
      pvcoat::Status::kOk) {
    return 2;
  }
  const auto s = g_cascade.mass_policy().configure(pvcoat::payload::TankSpec<S>{},
                                                   pvcoat::payload::BlowdownParams<S>{},
                                                   pvcoat::payload::ValveLatency<S>{},
                                                   pvcoat::payload::ThrustCorrectionOptions<S>{});
  return s == pvcoat::Status::kOk ? 0 : 3;
}

/// The 500 Hz rate-loop task: mass prediction and update, then the cascade step.
extern "C" __attribute__((noinline, used)) void pvcoat_fw_step() {
  const Inputs& in = inputs();
  // Time as the flight controller keeps it, integer microseconds, unconverted.
  MassEstimator& mass = g_cascade.mass_policy();
  if (mass.predict(in.time_us) == pvcoat::Status::kOk) (void)mass.update(in.time_us, in.thrust);
  FlightCascade::Output out;
  const pvcoat::Status s = g_cascade.step(in.x, in.sp, S(0.002), out);
  for (int i = 0; i < 4; ++i) g_omega_out[i] = out.omega_rad_s(i);
  g_status_out = static_cast<std::uint8_t>(s);
}

/// The panel detector's plane fit on one depth tile (camera frame).
extern "C" __attribute__((noinline, used)) void pvcoat_fw_fit_plane() {
  const Inputs& in = inputs();
  pvcoat::perception::PlaneEstimate<S> plane;
  pvcoat::Status s = g_fitter.set_points(in.cloud_c, kCloudPoints);
  if (s == pvcoat::Status::kOk) s = g_fitter.fit(pvcoat::perception::RansacOptions<S>{}, plane);
  g_status_out = static_cast<std::uint8_t>(s);
}

/// The image's entry (no C runtime start files are linked: see check.cmake).
extern "C" __attribute__((used, noreturn)) void pvcoat_fw_entry() {
  (void)pvcoat_fw_configure();
  for (;;) {
    pvcoat_fw_step();
    pvcoat_fw_fit_plane();
  }
}
