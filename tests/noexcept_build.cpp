// Compiled with -fno-exceptions -fno-rtti, once per scalar type, as a flight
// stack would build pvcoat. It also runs a short closed loop so that the
// program checks more than that the headers parse.
#include "pvcoat/pvcoat.hpp"
#include "pvcoat/sim.hpp"

#ifndef PVCOAT_NOEXCEPT_SCALAR
#error "define PVCOAT_NOEXCEPT_SCALAR"
#endif

// Explicit instantiation: every member of these templates must compile here.
template class pvcoat::allocation::Mixer<PVCOAT_NOEXCEPT_SCALAR>;
template class pvcoat::control::AttitudeController<PVCOAT_NOEXCEPT_SCALAR>;
template class pvcoat::control::Cascade<PVCOAT_NOEXCEPT_SCALAR>;
template class pvcoat::control::PositionController<PVCOAT_NOEXCEPT_SCALAR>;
template class pvcoat::control::RateController<PVCOAT_NOEXCEPT_SCALAR>;
template class pvcoat::aero::GroundEffectCompensation<
    pvcoat::geometry::PanelArray<PVCOAT_NOEXCEPT_SCALAR, 4>>;
template class pvcoat::geometry::ConvexPolygon<PVCOAT_NOEXCEPT_SCALAR, 8>;
template class pvcoat::geometry::Panel<PVCOAT_NOEXCEPT_SCALAR>;
template class pvcoat::geometry::PanelArray<PVCOAT_NOEXCEPT_SCALAR, 4>;
template class pvcoat::model::Quadrotor<PVCOAT_NOEXCEPT_SCALAR>;
// The MSCKF's configurations are compiled once per build, with
// -fno-exceptions -fno-rtti, in pvcoat_msckf and the tests' filter library
// (CMakeLists.txt); this program links them.
template class pvcoat::estimation::StaticInitializer<PVCOAT_NOEXCEPT_SCALAR>;
template class pvcoat::estimation::TrackTable<PVCOAT_NOEXCEPT_SCALAR, 11, 512>;
template class pvcoat::sim::Plant<PVCOAT_NOEXCEPT_SCALAR>;
template class pvcoat::sim::MultirotorGroundEffect<
    pvcoat::geometry::PanelArray<PVCOAT_NOEXCEPT_SCALAR, 4>>;
template class pvcoat::sim::Plant<PVCOAT_NOEXCEPT_SCALAR,
    pvcoat::sim::MultirotorGroundEffect<pvcoat::geometry::PanelArray<PVCOAT_NOEXCEPT_SCALAR, 4>>>;
template class pvcoat::payload::ValveTimer<PVCOAT_NOEXCEPT_SCALAR>;
template class pvcoat::payload::BlowdownModel<PVCOAT_NOEXCEPT_SCALAR>;
template class pvcoat::payload::ConstantFlowMassEstimator<PVCOAT_NOEXCEPT_SCALAR>;
template class pvcoat::payload::BlowdownMassEstimator<PVCOAT_NOEXCEPT_SCALAR>;
template class pvcoat::payload::ThrustCorrectedMassEstimator<PVCOAT_NOEXCEPT_SCALAR>;
// The flight controller's clock (payload/time_base.hpp).
template class pvcoat::payload::ValveTimer<PVCOAT_NOEXCEPT_SCALAR, pvcoat::payload::MicrosecondTime>;
template class pvcoat::payload::ValveClock<PVCOAT_NOEXCEPT_SCALAR, pvcoat::payload::MicrosecondTime>;
template class pvcoat::payload::ConstantFlowMassEstimator<PVCOAT_NOEXCEPT_SCALAR, pvcoat::payload::MicrosecondTime>;
template class pvcoat::payload::BlowdownMassEstimator<PVCOAT_NOEXCEPT_SCALAR, pvcoat::payload::MicrosecondTime>;
template class pvcoat::payload::ThrustCorrectedMassEstimator<PVCOAT_NOEXCEPT_SCALAR, pvcoat::payload::MicrosecondTime>;
template class pvcoat::sim::TankPlant<PVCOAT_NOEXCEPT_SCALAR>;
template class pvcoat::perception::RansacPlaneFitter<PVCOAT_NOEXCEPT_SCALAR, 1024>;
template class pvcoat::perception::PanelFusion<PVCOAT_NOEXCEPT_SCALAR>;
template class pvcoat::perception::PanelEstimator<PVCOAT_NOEXCEPT_SCALAR, 1024>;
template class pvcoat::planning::CoveragePath<PVCOAT_NOEXCEPT_SCALAR>;
template class pvcoat::mission::StageManager<PVCOAT_NOEXCEPT_SCALAR>;
// The flight side as a flight stack composes it: every member, including
// detect / observe_depth / observe_range.
template class pvcoat::mission::CoatingMission<PVCOAT_NOEXCEPT_SCALAR,
    pvcoat::mission::ExternalNavigation<PVCOAT_NOEXCEPT_SCALAR>,
    pvcoat::payload::ThrustCorrectedMassEstimator<PVCOAT_NOEXCEPT_SCALAR>>;
template class pvcoat::sim::DepthCamera<PVCOAT_NOEXCEPT_SCALAR>;
template class pvcoat::sim::SprayDeposit<PVCOAT_NOEXCEPT_SCALAR>;
template class pvcoat::sim::SprayDeposit<PVCOAT_NOEXCEPT_SCALAR, pvcoat::payload::NozzleBar<PVCOAT_NOEXCEPT_SCALAR>>;
template class pvcoat::payload::NozzleBar<PVCOAT_NOEXCEPT_SCALAR>;
template pvcoat::Result<pvcoat::payload::SprayFootprintFit<PVCOAT_NOEXCEPT_SCALAR>>
pvcoat::payload::fit_spray_footprint<PVCOAT_NOEXCEPT_SCALAR>(
    const PVCOAT_NOEXCEPT_SCALAR*, const PVCOAT_NOEXCEPT_SCALAR*, const PVCOAT_NOEXCEPT_SCALAR*, std::size_t,
    const pvcoat::payload::SprayFootprintFitOptions<PVCOAT_NOEXCEPT_SCALAR>&);
template pvcoat::Result<PVCOAT_NOEXCEPT_SCALAR>
pvcoat::planning::max_spacing_for_cv<PVCOAT_NOEXCEPT_SCALAR, pvcoat::payload::NozzleBar<PVCOAT_NOEXCEPT_SCALAR>>(
    const pvcoat::payload::SprayFootprint<PVCOAT_NOEXCEPT_SCALAR>&, const pvcoat::payload::NozzleBar<PVCOAT_NOEXCEPT_SCALAR>&,
    PVCOAT_NOEXCEPT_SCALAR, PVCOAT_NOEXCEPT_SCALAR, const pvcoat::planning::SweepSpacingOptions<PVCOAT_NOEXCEPT_SCALAR>&);
template pvcoat::Status pvcoat::perception::extract_panel_corners<PVCOAT_NOEXCEPT_SCALAR, 64>(
    const pvcoat::geometry::Plane<PVCOAT_NOEXCEPT_SCALAR>&, const pvcoat::Vector3<PVCOAT_NOEXCEPT_SCALAR>*, int,
    const pvcoat::perception::PanelCornerOptions<PVCOAT_NOEXCEPT_SCALAR>&,
    pvcoat::perception::PanelCorners<PVCOAT_NOEXCEPT_SCALAR>&);
template pvcoat::Result<pvcoat::payload::BlowdownFit<PVCOAT_NOEXCEPT_SCALAR>>
pvcoat::payload::fit_blowdown<PVCOAT_NOEXCEPT_SCALAR, 512>(
    const pvcoat::payload::TankSpec<PVCOAT_NOEXCEPT_SCALAR>&, const PVCOAT_NOEXCEPT_SCALAR*,
    const PVCOAT_NOEXCEPT_SCALAR*, std::size_t,
    const pvcoat::payload::BlowdownFitOptions<PVCOAT_NOEXCEPT_SCALAR>&);
template pvcoat::Result<PVCOAT_NOEXCEPT_SCALAR> pvcoat::payload::fit_constant_flow<PVCOAT_NOEXCEPT_SCALAR>(
    const PVCOAT_NOEXCEPT_SCALAR*, const PVCOAT_NOEXCEPT_SCALAR*, std::size_t, PVCOAT_NOEXCEPT_SCALAR);

namespace {

using S = PVCOAT_NOEXCEPT_SCALAR;

/// Hovers the paper's vehicle for 1 s from its hover speeds through the mixer;
/// returns the height drift (m), or a negative value on a failed status.
S hover_drift_m() {
  pvcoat::sim::Plant<S> plant;
  pvcoat::allocation::Mixer<S> mixer;
  const auto& p = plant.model().params();
  pvcoat::allocation::MixerOutput<S> out;
  if (mixer.mix(p.mass_kg * pvcoat::kGravity<S>, pvcoat::Vector3<S>::Zero(), out) !=
      pvcoat::Status::kOk) {
    return S(-1);
  }
  pvcoat::model::QuadrotorState<S> x;
  x.rotor_speed_rad_s = out.omega_rad_s;
  if (plant.reset(x) != pvcoat::Status::kOk) return S(-1);
  for (int i = 0; i < 1000; ++i) {
    if (plant.step(S(1e-3), out.omega_rad_s, p.mass_kg) != pvcoat::Status::kOk) return S(-1);
  }
  return std::abs(plant.state().p_w.z());
}

}  // namespace

#define PVCOAT_CAT2(a, b) a##b
#define PVCOAT_CAT(a, b) PVCOAT_CAT2(a, b)
// An entry point with a per-scalar name, so both objects link into one program.
float PVCOAT_CAT(noexcept_hover_drift_, PVCOAT_NOEXCEPT_SCALAR)();
float PVCOAT_CAT(noexcept_hover_drift_, PVCOAT_NOEXCEPT_SCALAR)() {
  return static_cast<float>(hover_drift_m());
}
