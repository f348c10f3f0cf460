// pvcoat/sim.hpp — the simulated world: plant, effects, multi-rate loop,
// trajectories, sensors (IMU, stereo features, depth camera with a panel
// detector), the spray deposit on a panel and the spray card test; the coating
// world and one mission flown end to end in it.
#pragma once
#include "pvcoat/sim/coating_scenario.hpp"
#include "pvcoat/sim/coating_world.hpp"
#include "pvcoat/sim/depth_camera.hpp"
#include "pvcoat/sim/ground_effect_calibration.hpp"
#include "pvcoat/sim/imu_simulator.hpp"
#include "pvcoat/sim/landmark_field.hpp"
#include "pvcoat/sim/mocap.hpp"
#include "pvcoat/sim/multirotor_ground_effect.hpp"
#include "pvcoat/sim/plant.hpp"
#include "pvcoat/sim/random.hpp"
#include "pvcoat/sim/rangefinder.hpp"
#include "pvcoat/sim/rate_divider.hpp"
#include "pvcoat/sim/scene_ray.hpp"
#include "pvcoat/sim/smooth_trajectory.hpp"
#include "pvcoat/sim/spray_card_test.hpp"
#include "pvcoat/sim/spray_deposit.hpp"
#include "pvcoat/sim/stereo_feature_simulator.hpp"
#include "pvcoat/sim/tank_plant.hpp"
#include "pvcoat/sim/vio_scenario.hpp"
#include "pvcoat/sim/wind.hpp"
