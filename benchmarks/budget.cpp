// pvcoat_budget — instruction counts per call, the repeatable twin of the
// timing benchmarks (a wall clock on a shared 2-core machine varies by tens of
// percent; callgrind's instruction count does not vary at all for the same
// binary and input). Run under callgrind by check_budgets.py:
//   valgrind --tool=callgrind --instr-atstart=no
//            --toggle-collect='pvcoat_budget_measure*' ./pvcoat_budget <case> <calls>
// Setup runs uninstrumented; only the calls inside the measure functions are
// counted, so instructions / calls is the cost of one call at the operating
// point of benchmarks/cascade_setup.hpp and msckf_streams.hpp.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string_view>
#include <vector>

#include <valgrind/callgrind.h>

#include "cascade_setup.hpp"
#include "msckf_streams.hpp"

namespace {

using namespace pvcoat;
using namespace pvcoat::bench;
using S = double;

template <typename Cascade>
__attribute__((noinline)) Status pvcoat_budget_measure_step(Cascade& c, const model::QuadrotorState<S>& x,
                                                            const control::PositionSetpoint<S>& sp,
                                                            control::CascadeOutput<S>& out) {
  return c.step(x, sp, S(0.002), out);
}

/// `calls` cascade steps after 500 unmeasured ones (integrators and filters
/// past their start). every_stage: position at 500 Hz (the benchmarks' worst
/// case); otherwise the default 100 / 500 / 500 Hz, so calls should be a
/// multiple of 5.
template <typename Cascade>
int cascade_case(Cascade& c, const Vector3<S>& p_w, bool every_stage, long calls) {
  OperatingPoint<S> op(c, p_w);
  if (!every_stage) {
    control::CascadeConfig<S> cfg;  // default rates
    if (c.configure(model::QuadrotorParams<S>{}, cfg) != Status::kOk) return 2;
  }
  control::CascadeOutput<S> out;
  std::size_t k = 0;
  for (; k < 500; ++k) {
    op.wiggle(k);
    if (pvcoat_budget_measure_step(c, op.x, op.sp, out) != Status::kOk) return 2;
  }
  CALLGRIND_ZERO_STATS;
  CALLGRIND_START_INSTRUMENTATION;
  for (long i = 0; i < calls; ++i, ++k) {
    op.wiggle(k);
    if (pvcoat_budget_measure_step(c, op.x, op.sp, out) != Status::kOk) return 2;
  }
  CALLGRIND_STOP_INSTRUMENTATION;
  return 0;
}

template <typename Comp>
__attribute__((noinline)) Status pvcoat_budget_measure_compensation(const Comp& ge, const Vector3<S>& p_w,
                                                                    const Quaternion<S>& q_wb,
                                                                    const Vector3<S>& p_des_w, Vector4<S>& ratio) {
  return ge.rotor_force_ratio(p_w, q_wb, p_des_w, ratio);
}

/// Paper eq. (6) for the 4 rotors, two of them crossing the panel's edge.
int compensation_case(long calls) {
  auto ge = bench_ground_effect<S>();
  if (ge.set_vehicle(model::QuadrotorParams<S>{}) != Status::kOk) return 2;
  Vector3<S> p_w(S(0.1), S(0.45), S(0.36));
  const Vector3<S> p_des_w = p_w + Vector3<S>(S(0.02), S(0), S(-0.01));
  const Quaternion<S> q_wb(Eigen::AngleAxis<S>(S(0.05), Vector3<S>(S(1), S(2), S(3)).normalized()));
  Vector4<S> ratio;
  CALLGRIND_ZERO_STATS;
  CALLGRIND_START_INSTRUMENTATION;
  for (long i = 0; i < calls; ++i) {
    p_w.x() = S(0.1) + S(1e-4) * S(i & 15);
    if (pvcoat_budget_measure_compensation(ge, p_w, q_wb, p_des_w, ratio) != Status::kOk) return 2;
  }
  CALLGRIND_STOP_INSTRUMENTATION;
  return 0;
}

using Filter = estimation::Msckf<S>;

__attribute__((noinline)) Status pvcoat_budget_measure_propagate(Filter& f, double t, const Vector3<S>& w,
                                                                 const Vector3<S>& a) {
  return f.propagate(t, w, a);
}
__attribute__((noinline)) Status pvcoat_budget_measure_update(Filter& f, double t,
                                                              const estimation::FeatureObservation<S>* obs, int n) {
  return f.update(t, obs, n);
}

/// propagate: one IMU sample with 11 clones in the window. update: one
/// stereo frame of the square flight, frames 30 .. 30 + calls (window full).
int msckf_case(bool frames, long calls) {
  const Streams& st = streams();
  if (frames && 30 + calls > static_cast<long>(st.frames.size())) return 2;
  auto f = make_filter<S>();
  std::vector<estimation::FeatureObservation<S>> obs(512);
  for (std::size_t k = 0; k < 30; ++k) {
    const auto& fr = st.frames[k];
    for (const auto& m : fr.imu_before) f->propagate(m.t, m.w, m.a);
    to_filter_observations(fr, obs);
    f->update(fr.t, obs.data(), static_cast<int>(fr.obs.size()));
  }
  CALLGRIND_ZERO_STATS;
  CALLGRIND_START_INSTRUMENTATION;
  if (frames) {
    for (long i = 0; i < calls; ++i) {
      const auto& fr = st.frames[static_cast<std::size_t>(30 + i)];
      for (const auto& m : fr.imu_before) f->propagate(m.t, m.w, m.a);  // not collected
      to_filter_observations(fr, obs);
      (void)pvcoat_budget_measure_update(*f, fr.t, obs.data(), static_cast<int>(fr.obs.size()));
    }
  } else {
    const Vector3<S> w(S(0.01), S(-0.02), S(0.03)), a(S(0.1), S(0.05), S(9.81));
    double t = f->time_s();
    for (long i = 0; i < calls; ++i) {
      t += 0.002;
      if (pvcoat_budget_measure_propagate(*f, t, w, a) != Status::kOk) return 2;
    }
  }
  CALLGRIND_STOP_INSTRUMENTATION;
  return 0;
}

const char* const kCases[] = {"cascade",          "cascade_every_stage", "cascade_ge_mass", "cascade_ge_mass_edge",
                              "ge_compensation", "msckf_propagate",     "msckf_frame"};

/// RAM each shipped configuration needs (the objects hold every buffer; no
/// heap after construction).
void print_sizes() {
  const control::Cascade<float, BenchGroundEffect<float>, payload::ConstantFlowMassEstimator<float>> cascade_f;
  std::printf("bytes: Cascade<float> with GE compensation and mass %zu, DefaultMsckf<double> %zu, "
              "DefaultMsckf<float> %zu, CalibratingMsckf<double> %zu, LandmarkMsckf (E5) %zu\n",
              sizeof(cascade_f), sizeof(estimation::DefaultMsckf<double>), sizeof(estimation::DefaultMsckf<float>),
              sizeof(estimation::CalibratingMsckf<double>), sizeof(estimation::LandmarkMsckf));
}

void usage(std::FILE* to) {
  std::fprintf(to, "usage: pvcoat_budget <case> <calls> | --sizes\n"
                   "Runs <calls> calls of one case, counted by callgrind inside pvcoat_budget_measure_*\n"
                   "(benchmarks/check_budgets.py runs it). Cases:");
  for (const char* c : kCases) std::fprintf(to, " %s", c);
  std::fprintf(to, "\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 2 && (std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0)) {
    usage(stdout);
    return 0;
  }
  if (argc == 2 && std::strcmp(argv[1], "--sizes") == 0) {
    print_sizes();
    return 0;
  }
  char* end = nullptr;
  const long calls = argc == 3 ? std::strtol(argv[2], &end, 10) : 0;
  if (argc != 3 || end == argv[2] || *end != '\0' || calls < 1 || calls > 1000000) {
    usage(stderr);
    return 2;
  }
  const std::string_view name = argv[1];
  const Vector3<S> interior(S(0.1), S(0.2), S(0.26)), edge(S(0.1), S(0.45), S(0.36));
  if (name == "cascade" || name == "cascade_every_stage") {
    control::Cascade<S> c;
    return cascade_case(c, interior, name == "cascade_every_stage", calls);
  }
  if (name == "cascade_ge_mass" || name == "cascade_ge_mass_edge") {
    control::Cascade<S, BenchGroundEffect<S>, payload::ConstantFlowMassEstimator<S>> c(bench_ground_effect<S>(),
                                                                                       bench_mass<S>());
    return cascade_case(c, name == "cascade_ge_mass" ? interior : edge, false, calls);
  }
  if (name == "ge_compensation") return compensation_case(calls);
  if (name == "msckf_propagate") return msckf_case(false, calls);
  if (name == "msckf_frame") return msckf_case(true, calls);
  std::fprintf(stderr, "unknown case '%s'\n", argv[1]);
  usage(stderr);
  return 2;
}
