// pvcoat/estimation.hpp — IMU model, camera model, MSCKF (state, propagation,
// triangulation, update) and static initialisation.
#pragma once
#include "pvcoat/estimation/camera_model.hpp"
#include "pvcoat/estimation/chi_squared.hpp"
#include "pvcoat/estimation/feature_track.hpp"
#include "pvcoat/estimation/imu_noise.hpp"
#include "pvcoat/estimation/imu_propagation.hpp"
#include "pvcoat/estimation/imu_state.hpp"
#include "pvcoat/estimation/msckf.hpp"
#include "pvcoat/estimation/nullspace_projection.hpp"
#include "pvcoat/estimation/point_measurement.hpp"
#include "pvcoat/estimation/static_initializer.hpp"
#include "pvcoat/estimation/triangulation.hpp"
