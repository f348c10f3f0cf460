// pvcoat/sim/landmark_field.hpp — point landmarks for the visual simulator:
// the ground, four walls of a room (a motion-capture hall) and a tilted PV
// panel (1.1 x 2.3 m, paper Sec. II) near the centre, drawn from a seed.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

#include <Eigen/Core>

#include "pvcoat/sim/random.hpp"

namespace pvcoat::sim {

template <int MaxLandmarks = 4096>
class LandmarkField {
 public:
  struct Options {
    double room_half_m = 6.0;    // walls at x, y = +-room_half_m
    double wall_height_m = 4.0;
    int n_ground = 1200;
    int n_walls = 2400;          // split over the four walls
    int n_panel = 200;
    double panel_tilt_rad = 0.2164;  // 12.4 deg (paper E2)
  };

  void generate(const Options& o, std::uint64_t seed) {
    Random rng(seed);
    n_ = 0;
    const double h = o.room_half_m;
    for (int i = 0; i < o.n_ground && n_ < MaxLandmarks; ++i) {
      const Eigen::Vector2d xy = rng.uniform_vector<2>(-h, h);
      add(Eigen::Vector3d(xy.x(), xy.y(), 0.0));
    }
    for (int i = 0; i < o.n_walls && n_ < MaxLandmarks; ++i) {
      const double s = rng.uniform(-h, h);
      const double z = rng.uniform(0.0, o.wall_height_m);
      switch (i % 4) {
        case 0: add(Eigen::Vector3d(h, s, z)); break;
        case 1: add(Eigen::Vector3d(-h, s, z)); break;
        case 2: add(Eigen::Vector3d(s, h, z)); break;
        default: add(Eigen::Vector3d(s, -h, z)); break;
      }
    }
    for (int i = 0; i < o.n_panel && n_ < MaxLandmarks; ++i) {
      const double u = rng.uniform(-0.55, 0.55), v = rng.uniform(-1.15, 1.15);
      add(Eigen::Vector3d(u * std::cos(o.panel_tilt_rad), v,
                          0.4 + u * std::sin(o.panel_tilt_rad)));
    }
  }

  int size() const { return n_; }
  const Eigen::Vector3d& point(int i) const { return p_[static_cast<std::size_t>(i)]; }

 private:
  void add(const Eigen::Vector3d& p) { p_[static_cast<std::size_t>(n_++)] = p; }
  std::array<Eigen::Vector3d, static_cast<std::size_t>(MaxLandmarks)> p_{};
  int n_ = 0;
};

}  // namespace pvcoat::sim
