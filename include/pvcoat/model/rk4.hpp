// pvcoat/model/rk4.hpp — classical fixed-step Runge-Kutta 4, generic over the
// state, with a projection applied after the step (e.g. quaternion
// renormalisation; Hairer, Lubich, Wanner, "Geometric Numerical Integration",
// Sec. IV.4, projection methods).
#pragma once

namespace pvcoat::model {

struct NoProjection {
  template <typename X>
  void operator()(X&) const {}
};

/// One RK4 step of x' = f(t, x). X must support X + X and Scalar * X (any
/// fixed-size Eigen vector does). Local error O(dt^5), global O(dt^4).
template <typename Scalar, typename X, typename F, typename Projection = NoProjection>
inline X rk4_step(const F& f, const X& x, Scalar t, Scalar dt,
                  const Projection& project = Projection{}) {
  const Scalar h2 = dt / Scalar(2);
  const X k1 = f(t, x);
  const X k2 = f(t + h2, X(x + h2 * k1));
  const X k3 = f(t + h2, X(x + h2 * k2));
  const X k4 = f(t + dt, X(x + dt * k3));
  X out = x + (dt / Scalar(6)) * (k1 + Scalar(2) * k2 + Scalar(2) * k3 + k4);
  project(out);
  return out;
}

}  // namespace pvcoat::model
