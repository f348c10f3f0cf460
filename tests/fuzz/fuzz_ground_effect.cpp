// tests/fuzz/fuzz_ground_effect.cpp — the ground-effect model and its
// compensation (aero/ground_effect.hpp, ground_effect_compensation.hpp,
// thrust_compensation.hpp, rho_fit.hpp) with degenerate parameters, in float
// and in double (first byte): rho 0 or beyond its range, radii near the
// largest double, heights near the smallest, NaN/Inf anywhere, tilted panels,
// rotors partially over a panel or over two panels of a PanelArray.
//
// Invariants (each "or a Status", and a Status leaves the output untouched):
//  - eq. (5) checked: ratio T_in / T_out finite and in (0, 1] (rho >= 0 only
//    lowers it; above the singular height it stays positive);
//  - params' ratio_floor() finite and in (0, 1] for valid params;
//  - eq. (6) total function: finite, in [ratio_floor, 1] for valid params
//    (the documented bound), 1 for invalid params or a NaN;
//  - the policy (GroundEffectCompensation): kNotInitialized until configured,
//    rejected configure()/set_vehicle() change nothing, and every kOk ratio
//    finite in [ratio_floor, 1]; a disabled policy gives exactly 1;
//  - believed_thrust_gain: kOk with a finite gain in [1, 1 / ratio_floor]
//    (T_out / T_in of a compensation that only removes thrust);
//  - fit_rho: kOk with rho finite and > 0, residual RMS and sigma finite and
//    >= 0, sample counts as given; `out` untouched otherwise.
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "fuzz/fuzz_input.hpp"
#include "pvcoat/aero/ground_effect.hpp"
#include "pvcoat/aero/ground_effect_compensation.hpp"
#include "pvcoat/aero/rho_fit.hpp"
#include "pvcoat/aero/thrust_compensation.hpp"
#include "pvcoat/geometry/panel.hpp"
#include "pvcoat/geometry/panel_array.hpp"

namespace {

using pvcoat::Status;
using pvcoat::fuzz::Input;
using pvcoat::fuzz::num;
using pvcoat::fuzz::same_bits;

template <typename S>
using Vec3 = pvcoat::Vector3<S>;
template <typename S>
using Vec4 = pvcoat::Vector4<S>;

template <typename S>
Vec3<S> vec(Input& in, double lo, double hi) {
  const S x = num<S>(in, lo, hi), y = num<S>(in, lo, hi), z = num<S>(in, lo, hi);
  return Vec3<S>(x, y, z);
}

template <typename S>
pvcoat::aero::GroundEffectCompensationParams<S> fuzz_params(Input& in) {
  pvcoat::aero::GroundEffectCompensationParams<S> p;
  p.model.rho = num<S>(in, 0.0, 12.0);
  p.model.rotor_radius_m = num<S>(in, 0.01, 0.5);
  p.min_height_m = num<S>(in, 1e-3, 0.5);
  p.min_ratio = num<S>(in, 0.0, 1.0);
  return p;
}

template <typename S>
void check_factor_bounds(S ratio, const pvcoat::aero::GroundEffectCompensationParams<S>& p) {
  const S floor = p.ratio_floor();
  PVCOAT_FUZZ_CHECK(std::isfinite(ratio));
  PVCOAT_FUZZ_CHECK(ratio >= floor && ratio <= S(1));
}

template <typename Surface>
void fuzz_policy(Input& in, const Surface& surface) {
  using S = typename Surface::Scalar;
  using Comp = pvcoat::aero::GroundEffectCompensation<Surface>;
  Comp comp(surface);
  Vec4<S> ratio = Vec4<S>::Constant(S(-1));
  PVCOAT_FUZZ_CHECK(comp.rotor_force_ratio(Vec3<S>::Zero(), pvcoat::Quaternion<S>::Identity(), Vec3<S>::Zero(),
                                           ratio) == Status::kNotInitialized);
  PVCOAT_FUZZ_CHECK((ratio.array() == S(-1)).all());
  int ops = 0;
  while (!in.empty() && ops++ < 64) {
    const int op = in.integer(0, 5);
    if (op == 0) {
      const auto p = fuzz_params<S>(in);
      const Comp before = comp;
      const Status s = comp.configure(p);
      if (s != Status::kOk) {
        PVCOAT_FUZZ_CHECK(comp.configured() == before.configured());
        PVCOAT_FUZZ_CHECK(same_bits(comp.params(), before.params()));
      } else {
        PVCOAT_FUZZ_CHECK(p.validate() == Status::kOk);
      }
    } else if (op == 1) {
      pvcoat::model::QuadrotorParams<S> v;
      v.arm_length_m = num<S>(in, 0.05, 1.0);
      v.rotor_radius_m = in.flag() ? comp.params().model.rotor_radius_m : num<S>(in, 0.01, 0.5);
      const Comp before = comp;
      if (comp.set_vehicle(v) != Status::kOk) {
        PVCOAT_FUZZ_CHECK(comp.configured() == before.configured());
        for (std::size_t i = 0; i < 4; ++i) {
          PVCOAT_FUZZ_CHECK(same_bits(comp.rotors().position_b(i), before.rotors().position_b(i)));
        }
      }
    } else if (op == 2) {
      comp.set_enabled(in.flag());
    } else {
      const Vec3<S> p_w = vec<S>(in, -3.0, 3.0), p_des = vec<S>(in, -3.0, 3.0);
      const S qw = num<S>(in, 0.5, 1.0), qx = num<S>(in, -0.5, 0.5), qy = num<S>(in, -0.5, 0.5),
              qz = num<S>(in, -1.0, 1.0);
      pvcoat::Quaternion<S> q(qw, qx, qy, qz);
      if (in.flag()) q.normalize();
      Vec4<S> r = Vec4<S>::Constant(S(-1));
      const Status s = comp.rotor_force_ratio(p_w, q, p_des, r);
      if (s != Status::kOk) {
        PVCOAT_FUZZ_CHECK((r.array() == S(-1)).all());
        continue;
      }
      PVCOAT_FUZZ_CHECK(comp.configured());
      for (int i = 0; i < 4; ++i) check_factor_bounds(r(i), comp.params());
      if (!comp.enabled()) PVCOAT_FUZZ_CHECK((r.array() == S(1)).all());
      Vec4<S> force;
      for (int i = 0; i < 4; ++i) force(i) = num<S>(in, 0.0, 10.0);
      S gain = S(-1);
      const Status g = pvcoat::aero::believed_thrust_gain(comp, p_w, q, force, gain);
      if (g == Status::kOk) {
        PVCOAT_FUZZ_CHECK(std::isfinite(gain));
        const S floor = comp.params().ratio_floor();
        PVCOAT_FUZZ_CHECK(gain >= S(1) - S(1e-5) && gain <= (S(1) / floor) * (S(1) + S(1e-5)));
      } else {
        PVCOAT_FUZZ_CHECK(gain == S(-1));
      }
    }
  }
}

template <typename S>
void run(Input& in) {
  using namespace pvcoat::aero;
  const int what = in.integer(0, 5);
  if (what == 0) {  // eq. (5), checked
    GroundEffectParams<S> p;
    p.rho = num<S>(in, 0.0, 10.0);
    p.rotor_radius_m = num<S>(in, 0.01, 0.5);
    for (int k = 0; k < 16 && !in.empty(); ++k) {
      const S h = num<S>(in, 0.0, 2.0);
      S ratio = S(-7);
      const Status s = cheeseman_bennett_ratio(h, p, ratio);
      if (s == Status::kOk) {
        PVCOAT_FUZZ_CHECK(std::isfinite(ratio) && ratio > S(0) && ratio <= S(1));
        PVCOAT_FUZZ_CHECK(std::isfinite(p.regressor(h)));
      } else {
        PVCOAT_FUZZ_CHECK(ratio == S(-7));
      }
    }
  } else if (what == 1) {  // eq. (6), the total function
    const auto p = fuzz_params<S>(in);
    const bool valid = p.validate() == Status::kOk;
    if (valid) {
      const S floor = p.ratio_floor();
      PVCOAT_FUZZ_CHECK(std::isfinite(floor) && floor > S(0) && floor <= S(1));
    }
    for (int k = 0; k < 16 && !in.empty(); ++k) {
      const S alpha = num<S>(in, -0.2, 1.2), h = num<S>(in, -0.5, 2.0), h_des = num<S>(in, -0.5, 2.0);
      const S r = ground_effect_compensation_ratio(alpha, h, h_des, p);
      PVCOAT_FUZZ_CHECK(std::isfinite(r));
      if (valid) {
        check_factor_bounds(r, p);
      } else {
        PVCOAT_FUZZ_CHECK(r == S(1));
      }
    }
  } else if (what == 2) {  // rho fit
    std::array<HoverSample<S>, 12> samples{};
    const int n = in.integer(0, 12);
    for (int j = 0; j < n; ++j) {
      samples[static_cast<std::size_t>(j)].h_m = num<S>(in, 0.05, 2.0);
      samples[static_cast<std::size_t>(j)].weight_n = num<S>(in, 5.0, 30.0);
      samples[static_cast<std::size_t>(j)].thrust_in_n =
          samples[static_cast<std::size_t>(j)].weight_n * num<S>(in, 0.8, 1.02);
    }
    const S r = num<S>(in, 0.05, 0.2);
    RhoFitOptions<S> opt;
    opt.min_samples = in.integer(0, 5);
    opt.min_informative_samples = in.integer(0, 3);
    opt.max_informative_height_over_r = num<S>(in, 1.0, 10.0);
    RhoFit<S> fit;
    fit.rho = S(-3);
    const RhoFit<S> untouched = fit;
    const Status s = fit_rho(samples.data(), n, r, fit, opt);
    if (s == Status::kOk) {
      PVCOAT_FUZZ_CHECK(std::isfinite(fit.rho) && fit.rho > S(0));
      PVCOAT_FUZZ_CHECK(std::isfinite(fit.residual_rms_n) && fit.residual_rms_n >= S(0));
      PVCOAT_FUZZ_CHECK(std::isfinite(fit.sigma_rho) && fit.sigma_rho >= S(0));
      PVCOAT_FUZZ_CHECK(fit.samples == n && fit.informative_samples <= n);
    } else {
      PVCOAT_FUZZ_CHECK(same_bits(fit, untouched));
    }
  } else {  // the policy over one panel, or a row of two
    pvcoat::geometry::Panel<S> panel;
    const Vec3<S> c = vec<S>(in, -1.0, 1.0);
    const S w = num<S>(in, 0.1, 3.0), l = num<S>(in, 0.1, 3.0), tilt = num<S>(in, 0.0, 1.2),
            yaw = num<S>(in, -3.2, 3.2);
    (void)panel.from_centre(c, w, l, tilt, yaw);
    if (what == 3) {
      fuzz_policy(in, panel);
    } else {
      pvcoat::geometry::PanelArray<S, 3> row;
      (void)row.add(panel);
      pvcoat::geometry::Panel<S> second;
      if (panel.valid() && panel.translated(vec<S>(in, -1.0, 1.0), second) == Status::kOk) (void)row.add(second);
      fuzz_policy(in, row);
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Input in(data, size);
  if (in.flag()) {
    run<float>(in);
  } else {
    run<double>(in);
  }
  return 0;
}
