// One cascade step: position + attitude + rate + mixer (+ thrust compensation
// + mass estimate), every stage run on every call (position at 500 Hz too, the
// worst case). Report medians:
//   pvcoat_bench --benchmark_filter=Cascade --benchmark_repetitions=5
//                --benchmark_report_aggregates_only=true
#include <array>
#include <cmath>

#include <benchmark/benchmark.h>

#include "pvcoat/control.hpp"

namespace {

using namespace pvcoat;

/// Stand-in for aero::GroundEffectCompensation over one panel, of similar cost
/// until the real one lands: per rotor the world position, the height above
/// the panel plane at the estimate and at the setpoint, a soft overlap
/// fraction with the 1.1 x 2.3 m rectangle, and paper eq. (6).
template <typename S>
struct BenchGroundEffect {
  Vector3<S> origin_w = Vector3<S>(S(0), S(0), S(0));
  Vector3<S> normal_w = Vector3<S>(S(0), S(-0.2147), S(0.9767));  // 12.4 deg tilt about x
  Vector3<S> u_w = Vector3<S>::UnitX();
  Vector3<S> v_w = Vector3<S>(S(0), S(0.9767), S(0.2147));
  S half_u = S(0.55), half_v = S(1.15), rho = S(5.71), r = S(0.10);
  std::array<Vector3<S>, 4> rotor_b;
  BenchGroundEffect() {
    const model::QuadrotorParams<S> p;
    for (int i = 0; i < 4; ++i) rotor_b[static_cast<std::size_t>(i)] = p.rotor_position_b(i);
  }
  Status rotor_force_ratio(const Vector3<S>& p_w, const Quaternion<S>& q_wb,
                           const Vector3<S>& p_des_w, Vector4<S>& ratio) const {
    const Matrix3<S> R = q_wb.toRotationMatrix();
    for (int i = 0; i < 4; ++i) {
      const Vector3<S> arm = R * rotor_b[static_cast<std::size_t>(i)];
      const Vector3<S> d = p_w + arm - origin_w;
      const S h = normal_w.dot(d);
      const S h_des = normal_w.dot(p_des_w + arm - origin_w);
      const S au = clamp((half_u - std::abs(u_w.dot(d)) + r) / (S(2) * r), S(0), S(1));
      const S av = clamp((half_v - std::abs(v_w.dot(d)) + r) / (S(2) * r), S(0), S(1));
      const S hc = std::fmax(std::fmax(h, h_des), S(0.05));
      ratio(i) = S(1) - au * av * rho * square(r / (S(4) * hc));
    }
    return Status::kOk;
  }
};

/// Constant-flow mass estimate, paper eq. (7): m = m0 - rho f t_open.
template <typename S>
struct BenchMass {
  S m0 = S(1.56), rho_f = S(1000 * 2.5e-6), t_open = S(12);
  S mass_kg() const { return m0 - rho_f * t_open; }
};

template <typename Cascade, typename S>
void run(benchmark::State& st, Cascade& c) {
  control::CascadeConfig<S> cfg;
  cfg.position_rate_hz = S(500);  // every stage, every call
  c.configure(model::QuadrotorParams<S>{}, cfg);
  model::QuadrotorState<S> x;
  x.p_w = Vector3<S>(S(0.1), S(0.2), S(0.26));
  x.v_w = Vector3<S>(S(0.3), S(0), S(0.01));
  x.q_wb = Quaternion<S>(Eigen::AngleAxis<S>(S(0.05), Vector3<S>(S(1), S(2), S(3)).normalized()));
  control::PositionSetpoint<S> sp;
  sp.p_w = Vector3<S>(S(0.12), S(0.2), S(0.25));
  sp.v_w = Vector3<S>(S(0.3), S(0), S(0));
  sp.yaw_rad = S(0.1);
  control::CascadeOutput<S> out;
  std::array<S, 16> wiggle;
  for (std::size_t k = 0; k < wiggle.size(); ++k) wiggle[k] = S(0.01) * std::sin(S(k));
  std::size_t k = 0;
  for (auto _ : st) {
    x.omega_b = Vector3<S>(wiggle[k & 15u], -wiggle[(k + 5) & 15u], wiggle[(k + 9) & 15u]);
    ++k;
    benchmark::DoNotOptimize(x.omega_b);
    benchmark::DoNotOptimize(c.step(x, sp, S(0.002), out));
    benchmark::DoNotOptimize(out.omega_rad_s);
  }
}

template <typename S>
void BM_CascadeFull(benchmark::State& st) {
  control::Cascade<S, BenchGroundEffect<S>, BenchMass<S>> c;
  run<decltype(c), S>(st, c);
}
template <typename S>
void BM_CascadeNoCompensation(benchmark::State& st) {
  control::Cascade<S> c;  // NoCompensation, ConstantMass
  run<decltype(c), S>(st, c);
}

BENCHMARK_TEMPLATE(BM_CascadeFull, double);
BENCHMARK_TEMPLATE(BM_CascadeFull, float);
BENCHMARK_TEMPLATE(BM_CascadeNoCompensation, double);
BENCHMARK_TEMPLATE(BM_CascadeNoCompensation, float);

}  // namespace
