// pvcoat/model/rotor_layout.hpp — where the rotors are on the body: the four
// rotor-hub positions r_i (body frame, rotor order of quadrotor_params.hpp)
// taken from a validated vehicle. Pure geometry, no aerodynamics: both the
// compensator (aero/) and the simulated world (sim/) place rotors with it,
// each with its own ground-effect physics.
#pragma once

#include <array>
#include <cstddef>

#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/model/quadrotor_params.hpp"

namespace pvcoat::model {

template <typename Scalar>
class RotorLayout {
 public:
  /// The paper's vehicle (quadrotor_params.hpp).
  RotorLayout() {
    rotor_b_.fill(Vector3<Scalar>::Zero());  // Eigen leaves a default-constructed vector uninitialised
    (void)set_vehicle(paper_vehicle<Scalar>());
  }

  /// Takes the rotor positions from the vehicle (validated; unchanged on failure).
  Status set_vehicle(const QuadrotorParams<Scalar>& vehicle) {
    const Status s = vehicle.validate();
    if (s != Status::kOk) return s;
    for (int i = 0; i < 4; ++i) rotor_b_[static_cast<std::size_t>(i)] = vehicle.rotor_position_b(i);
    return Status::kOk;
  }

  /// r_i, body frame (m); i in [0, 4).
  const Vector3<Scalar>& position_b(std::size_t i) const { return rotor_b_[i]; }

 private:
  std::array<Vector3<Scalar>, 4> rotor_b_{};
};

}  // namespace pvcoat::model
