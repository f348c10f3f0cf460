// Physical properties of the paper-experiment setups (examples/paper_experiments.cpp):
// the cascade with the integrator off (P-D position loop) in the simulated world
// settles where the force balance says, for the world's own tank (E3) and the
// world's own ground effect over the flat panel (E1/E2's uncompensated offset).
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "pvcoat/control.hpp"
#include "pvcoat/geometry.hpp"
#include "pvcoat/payload.hpp"
#include "pvcoat/sim.hpp"

namespace pvcoat {
namespace {

template <typename S>
class ExperimentSetupTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(ExperimentSetupTest, Scalars, );

constexpr double kPhysicsStepS = 1e-3;  // 1 kHz physics, 500 Hz cascade (as the experiments)
constexpr double kKpZ = 4.0;  // control::PositionGains default (s^-2)
constexpr double kG = 9.81;

/// Flies `plant` (state already reset) for t_end s holding `p_ref` with the
/// default cascade, integrator off, nominal mass 1.56 kg, no compensation.
/// `before_step(t)` runs before every physics step (tank, valve). Returns the
/// mean height error z - z_ref over the last second.
template <typename S, typename Plant, typename Before, typename MassOf>
double hold(Plant& plant, const Vector3<S>& p_ref, double t_end, Before&& before_step,
            MassOf&& mass_of) {
  control::Cascade<S> cascade;
  cascade.set_integrator_enabled(false);
  control::PositionSetpoint<S> sp;
  sp.p_w = p_ref;
  control::CascadeOutput<S> out;
  EXPECT_EQ(cascade.step(plant.state(), sp, S(2 * kPhysicsStepS), out), Status::kOk);
  const long n = std::lround(t_end / kPhysicsStepS);
  double sum = 0.0;
  long m = 0;
  for (long k = 0; k < n; ++k) {
    const double t = double(k) * kPhysicsStepS;
    if (k % 2 == 0 && k > 0) {
      EXPECT_EQ(cascade.step(plant.state(), sp, S(2 * kPhysicsStepS), out), Status::kOk);
    }
    before_step(t);
    EXPECT_EQ(plant.step(S(kPhysicsStepS), out.omega_rad_s, mass_of()), Status::kOk);
    if (t >= t_end - 1.0) {
      sum += double(plant.state().p_w.z() - p_ref.z());
      ++m;
    }
  }
  return sum / double(m);
}

TYPED_TEST(ExperimentSetupTest, E3UncompensatedOffsetIsTheForceBalanceOfTheReleasedLiquid) {
  using S = TypeParam;
  // The world's tank with a 10x nozzle so the 150 ml leave in ~8 s instead
  // of ~75 s (the steady offset depends only on the mass released; the jet
  // stops with the flow). Commanded T = m_nom (g + Kp e) on a vehicle of mass
  // m_dry: z - z_ref = g (m_nom - m_dry) / (m_nom Kp), m_nom = 1.56 kg.
  sim::TankPlantParams<S> tp;
  tp.nozzle_cd_area_m2 *= S(10);
  using World = model::EffectSet<sim::TankPlant<S>>;
  sim::Plant<S, World> plant{World(sim::TankPlant<S>(tp))};
  sim::TankPlant<S>& tank = plant.effect().template get<0>();
  const model::QuadrotorParams<S> v = model::paper_vehicle<S>();
  ASSERT_EQ(plant.configure(v), Status::kOk);
  const double m_full = double(tank.mass_kg());
  model::QuadrotorState<S> x0;
  x0.p_w = Vector3<S>(S(0), S(0), S(1));
  x0.rotor_speed_rad_s.setConstant(v.hover_omega_rad_s(tank.mass_kg()));
  ASSERT_EQ(plant.reset(x0), Status::kOk);
  double empty_at = -1;
  const double dz = hold<S>(
      plant, x0.p_w, 22.0,
      [&](double t) {
        if (t >= 1.0) tank.command_valve(true);
        EXPECT_EQ(tank.step(S(kPhysicsStepS)), Status::kOk);
        if (empty_at < 0 && tank.empty()) empty_at = t;
      },
      [&] { return tank.mass_kg(); });
  ASSERT_GT(empty_at, 0.0) << "the tank must run dry inside the run";
  ASSERT_LT(empty_at, 14.0);  // >= 8 s of settling: the transient is < 1e-5 of the offset
  const double dm = m_full - double(tank.mass_kg());
  EXPECT_NEAR(dm, double(tp.fluid_density_kg_m3 * tp.initial_liquid_m3), 1e-4);
  const double predicted = kG * (1.56 - double(tank.mass_kg())) / (1.56 * kKpZ);
  // 1 mm: float rounding of the 1 m hover and the 100 Hz position sampling;
  // the mocap-free loop has no other error source.
  EXPECT_NEAR(dz, predicted, 1e-3);
  std::printf("[figures] %s E3 P-only offset after %.1f g released: %.2f cm (force balance %.2f cm)\n",
              std::is_same<S, float>::value ? "float " : "double", 1e3 * dm, 100 * dz, 100 * predicted);
}

TYPED_TEST(ExperimentSetupTest, E1UncompensatedOffsetIsTheWorldGroundEffectFixedPoint) {
  using S = TypeParam;
  // Hover at 25 cm over the middle of the flat 1.1 x 2.3 m panel in the
  // world's ground effect (image model, not eq. (5)). Level and symmetric, all
  // four rotors get the same factor F(h); P-only: Kp e = g (1 - 1 / F(z_ref + e)),
  // solved by bisection on e with the world's own thrust_factor.
  geometry::Panel<S> panel;
  ASSERT_EQ(panel.from_corners({Vector3<S>(S(-1.15), S(-0.55), S(0)), Vector3<S>(S(1.15), S(-0.55), S(0)),
                                Vector3<S>(S(1.15), S(0.55), S(0)), Vector3<S>(S(-1.15), S(0.55), S(0))}),
            Status::kOk);
  using World = sim::MultirotorGroundEffect<geometry::Panel<S>>;
  sim::Plant<S, World> plant{World(panel)};
  const model::QuadrotorParams<S> v = model::paper_vehicle<S>();
  ASSERT_EQ(plant.configure(v), Status::kOk);
  const Vector3<S> p_ref(S(0), S(0), S(0.25));
  model::QuadrotorState<S> x0;
  x0.p_w = p_ref;
  x0.rotor_speed_rad_s.setConstant(v.hover_omega_rad_s(v.mass_kg));
  ASSERT_EQ(plant.reset(x0), Status::kOk);
  const double dz = hold<S>(plant, p_ref, 8.0, [](double) {}, [&] { return v.mass_kg; });
  const World& ge = plant.effect();
  const auto residual = [&](double e) {
    const Vector4<S> f = ge.thrust_factor(Vector3<S>(S(0), S(0), S(0.25 + e)), Quaternion<S>::Identity());
    return kKpZ * e - kG * (1.0 - 1.0 / double(f(0)));
  };
  double lo = 0.0, hi = 0.3;  // residual(0) < 0 < residual(0.3)
  ASSERT_LT(residual(lo), 0.0);
  ASSERT_GT(residual(hi), 0.0);
  for (int i = 0; i < 60; ++i) ((residual(0.5 * (lo + hi)) < 0) ? lo : hi) = 0.5 * (lo + hi);
  const double predicted = 0.5 * (lo + hi);
  // 1 mm as above; the four factors agree to rounding over the panel's middle.
  EXPECT_NEAR(dz, predicted, 1e-3);
  EXPECT_GT(predicted, 0.03);  // the world's ground effect at 25 cm is a few percent of thrust
  std::printf("[figures] %s E1 P-only offset over the panel: %.2f cm (world fixed point %.2f cm)\n",
              std::is_same<S, float>::value ? "float " : "double", 100 * dz, 100 * predicted);
}

}  // namespace
}  // namespace pvcoat
