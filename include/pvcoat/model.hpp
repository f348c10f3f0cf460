// pvcoat/model.hpp — vehicle parameters, rigid-body + motor dynamics, RK4.
#pragma once
#include "pvcoat/model/airframe.hpp"
#include "pvcoat/model/external_wrench.hpp"
#include "pvcoat/model/quadrotor_dynamics.hpp"
#include "pvcoat/model/quadrotor_params.hpp"
#include "pvcoat/model/quadrotor_state.hpp"
#include "pvcoat/model/rk4.hpp"
#include "pvcoat/model/rotor_layout.hpp"
#include "pvcoat/model/rotor_wrench.hpp"
