// Tests of the spray: the world's deposit (sim/spray_deposit.hpp), the card
// test (sim/spray_card_test.hpp), the flight side's footprint and its fit
// (payload/spray_footprint.hpp), nozzle layouts and the sweep spacing for a
// target CV (planning/sweep_spacing.hpp). Reference values come from
// independent computations: ray casting instead of the world's homography,
// closed-form integrals of the cone, the Fourier series of a Gaussian comb,
// published settling velocities of water drops.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <type_traits>
#include <vector>

#include "pvcoat/payload/nozzle_layout.hpp"
#include "pvcoat/payload/spray_footprint.hpp"
#include "pvcoat/planning/sweep_spacing.hpp"
#include "pvcoat/sim/random.hpp"
#include "pvcoat/sim/spray_card_test.hpp"
#include "pvcoat/sim/spray_deposit.hpp"
#include "support/constants.hpp"
#include "support/alloc_counter.hpp"

namespace {

using pvcoat::Quaternion;
using pvcoat::Status;
using pvcoat::Vector3;
using pvcoat::geometry::Panel;
using pvcoat::payload::NozzleBar;
using pvcoat::payload::SingleJet;
using pvcoat::sim::SprayParams;
using pvcoat::testing::kPiD;
constexpr double kDeg = kPiD / 180.0;

template <typename S>
class SprayTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(SprayTest, Scalars, );

template <typename S>
using Jet = pvcoat::sim::SprayDeposit<S>;
template <typename S>
using Bar = pvcoat::sim::SprayDeposit<S, NozzleBar<S>>;

/// A length x width panel centred at c, its u side along `yaw`, tilted by
/// `tilt` about that side (the v side climbs).
template <typename S>
Panel<S> make_panel(double length, double width, double yaw, double tilt, const Eigen::Vector3d& c) {
  const Eigen::Vector3d a(std::cos(yaw), std::sin(yaw), 0.0);
  const Eigen::Vector3d b0(-std::sin(yaw), std::cos(yaw), 0.0);
  const Eigen::Vector3d b = std::cos(tilt) * b0 + std::sin(tilt) * Eigen::Vector3d::UnitZ();
  const std::array<Vector3<S>, 4> k = {(c - 0.5 * length * a - 0.5 * width * b).cast<S>(),
                                       (c + 0.5 * length * a - 0.5 * width * b).cast<S>(),
                                       (c + 0.5 * length * a + 0.5 * width * b).cast<S>(),
                                       (c - 0.5 * length * a + 0.5 * width * b).cast<S>()};
  Panel<S> p;
  EXPECT_EQ(p.from_corners(k), Status::kOk);
  return p;
}

template <typename D>
double cell_sum(const D& d) {
  double s = 0;
  for (int j = 0; j < d.cells_v(); ++j) {
    for (int i = 0; i < d.cells_u(); ++i) s += d.volume_m3(i, j);
  }
  return s;
}

/// Independent density of the world's cone on a plane (per m^2, unnormalised),
/// by ray casting: the ray to X makes tan-coordinates (u, v) with the axis;
/// q(u, v) per unit area of the unit plane is q (1 + u^2 + v^2)^{3/2} per
/// steradian, and a steradian covers R^2 / cos(incidence) of the plane.
double ray_density(const Eigen::Vector3d& p, const Eigen::Matrix3d& R, const Eigen::Vector3d& n,
                   const Eigen::Vector3d& X, double tan_a, int m) {
  const Eigen::Vector3d r = X - p;
  const double z = -R.col(2).dot(r);
  if (!(z > 0)) return 0;
  const double u = R.col(0).dot(r) / z, v = R.col(1).dot(r) / z;
  const double rho2 = (u * u + v * v) / (tan_a * tan_a);
  if (!(rho2 < 1)) return 0;
  const double q = std::pow(1 - rho2, m);
  const double d = r.norm();
  const double cos_inc = std::abs(n.dot(r)) / d;
  return q * std::pow(1 + u * u + v * v, 1.5) * cos_inc / (d * d);
}

// ---------------------------------------------------------------------------
// Nozzle layouts

TEST(NozzleLayout, BarIsCentredWithSharesThatSumToOne) {
  NozzleBar<double> bar;
  EXPECT_EQ(bar.count(), 1);  // unconfigured: the single jet
  EXPECT_EQ(bar.offset_b(0), Vector3<double>::Zero());
  ASSERT_EQ(bar.configure(5, 0.03), Status::kOk);
  double sum = 0, mean_y = 0;
  for (int i = 0; i < 5; ++i) {
    sum += bar.flow_share(i);
    mean_y += bar.offset_b(i).y();
    EXPECT_EQ(bar.offset_b(i).x(), 0.0);
    EXPECT_EQ(bar.offset_b(i).z(), 0.0);
  }
  EXPECT_NEAR(sum, 1.0, 1e-15);
  EXPECT_NEAR(mean_y, 0.0, 1e-15);
  EXPECT_NEAR(bar.offset_b(4).y() - bar.offset_b(0).y(), 0.12, 1e-15);
  const double shares[3] = {0.25, 0.5, 0.25};
  ASSERT_EQ(bar.configure(3, 0.04, shares), Status::kOk);
  EXPECT_EQ(bar.flow_share(1), 0.5);
  // Bad input leaves the bar as it was.
  const double bad[3] = {0.5, 0.5, 0.5};
  const double nan3[3] = {0.5, std::numeric_limits<double>::quiet_NaN(), 0.5};
  EXPECT_EQ(bar.configure(3, 0.04, bad), Status::kInvalidParameter);
  EXPECT_EQ(bar.configure(3, 0.04, nan3), Status::kNonFinite);
  EXPECT_EQ(bar.configure(0, 0.04), Status::kInvalidParameter);
  EXPECT_EQ(bar.configure(9, 0.04), Status::kInvalidParameter);
  EXPECT_EQ(bar.configure(3, -0.01), Status::kInvalidParameter);
  EXPECT_EQ(bar.configure(3, std::numeric_limits<double>::infinity()), Status::kNonFinite);
  EXPECT_EQ(bar.count(), 3);
  EXPECT_EQ(bar.flow_share(1), 0.5);
  EXPECT_NEAR(bar.spacing_m(), 0.04, 1e-15);
}

// ---------------------------------------------------------------------------
// World deposit: conservation, footprint, coverage

TYPED_TEST(SprayTest, ReleasedVolumeIsDepositedOrOversprayedTo1e9) {
  using S = TypeParam;
  // The paper's tilted panel; poses all over it and beyond its edges, tilted
  // vehicle, wind and motion: every branch (on, straddling, off, drifted
  // away, far above, under the plane, pointing away) is taken.
  const Panel<S> panel = make_panel<S>(2.3, 1.1, 0.3, 12.4 * kDeg, Eigen::Vector3d(0, 0, 0.8));
  auto jet = std::make_unique<Jet<S>>();
  auto bar = std::make_unique<Bar<S>>();
  NozzleBar<S> layout;
  ASSERT_EQ(layout.configure(5, S(0.03)), Status::kOk);
  ASSERT_EQ(jet->configure(panel, SprayParams<S>{}), Status::kOk);
  ASSERT_EQ(bar->configure(panel, SprayParams<S>{}, layout), Status::kOk);
  pvcoat::sim::Random rng(7);
  for (int k = 0; k < 3000; ++k) {
    const Eigen::Vector3d c = rng.uniform_vector<3>(-1.8, 1.8);
    const double h = k % 100 == 0 ? rng.uniform(-0.2, 4.0) : rng.uniform(0.02, 0.6);
    const Eigen::Vector3d p(c.x(), 0.6 * c.y(), 0.8 + 0.2 * c.z() + h);
    const Eigen::Vector3d tilt = rng.normal_vector<3>() * (k % 50 == 0 ? 2.0 : 0.15);
    const Quaternion<S> q(Eigen::AngleAxisd(tilt.norm(), tilt.normalized()).cast<S>());
    const Eigen::Vector3d wind = rng.normal_vector<3>() * 2.0, vel = rng.normal_vector<3>() * 0.5;
    const S vol = S(rng.uniform(0.0, 5e-9));
    ASSERT_EQ(jet->deposit(p.cast<S>(), vel.cast<S>(), q, vol, wind.cast<S>()), Status::kOk);
    ASSERT_EQ(bar->deposit(p.cast<S>(), vel.cast<S>(), q, vol, wind.cast<S>()), Status::kOk);
  }
  const auto check = [](double released, double deposited, double overspray, double cells) {
    EXPECT_GT(deposited, 0.1 * released);
    EXPECT_GT(overspray, 0.01 * released);
    EXPECT_LE(std::abs(deposited + overspray - released), 1e-9 * released);
    // The cells hold what the ledger says was deposited.
    EXPECT_LE(std::abs(cells - deposited), 1e-9 * released);
  };
  check(jet->released_m3(), jet->deposited_m3(), jet->overspray_m3(), cell_sum(*jet));
  check(bar->released_m3(), bar->deposited_m3(), bar->overspray_m3(), cell_sum(*bar));
  EXPECT_NEAR(jet->released_ml(), 1e6 * jet->released_m3(), 1e-12);
}

TYPED_TEST(SprayTest, StaticNozzleDepositMatchesTheFootprintIntegralOnTiltedAndYawedPanels) {
  using S = TypeParam;
  // Vertical, rolled and pitched nozzles over flat, 12.4 and 35 deg panels,
  // yawed 0 and 30 deg. Reference: the cone's density by ray casting
  // (ray_density, not the world's homography), integrated over each cell on
  // 8 x 8 sub-points and normalised over the whole footprint.
  struct Case {
    double tilt_deg, yaw_deg, roll_deg, pitch_deg;
  };
  const Case cases[] = {{0, 0, 0, 0}, {12.4, 0, 0, 0}, {35, 30, 0, 0}, {12.4, 30, 10, -5}, {35, 0, -8, 12}};
  SprayParams<S> prm;
  const double tan_a = std::tan(static_cast<double>(prm.cone_half_angle_rad));
  for (const Case& cs : cases) {
    SCOPED_TRACE(cs.tilt_deg);
    SCOPED_TRACE(cs.yaw_deg);
    const Panel<S> panel = make_panel<S>(0.6, 0.5, cs.yaw_deg * kDeg, cs.tilt_deg * kDeg, Eigen::Vector3d(0, 0, 1));
    auto dep = std::make_unique<Jet<S>>();
    ASSERT_EQ(dep->configure(panel, prm), Status::kOk);
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(cs.roll_deg * kDeg, Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(cs.pitch_deg * kDeg, Eigen::Vector3d::UnitY()))
                                  .toRotationMatrix();
    const Eigen::Vector3d p(0.01, -0.02, 1.0 + 0.3);
    const double V = 1e-6;
    ASSERT_EQ(dep->deposit(p.cast<S>(), Vector3<S>::Zero(), Quaternion<S>(R.cast<S>()), S(V), Vector3<S>::Zero()),
              Status::kOk);
    // All of it lands on the panel (footprint ~ 9 cm across on a 50 cm panel).
    EXPECT_LE(dep->overspray_m3(), 1e-12 * V);
    const Eigen::Vector3d n = panel.plane().normal_w.template cast<double>();
    const int nu = dep->cells_u(), nv = dep->cells_v();
    const auto& c = panel.corners_w();
    const Eigen::Vector3d c0 = c[0].template cast<double>(), eu = (c[1] - c[0]).template cast<double>(),
                          ev = (c[3] - c[0]).template cast<double>();
    std::vector<double> ref(static_cast<std::size_t>(nu * nv), 0.0);
    double total = 0, peak = 0;
    constexpr int kSub = 8;
    for (int j = 0; j < nv; ++j) {
      for (int i = 0; i < nu; ++i) {
        double acc = 0;
        for (int b = 0; b < kSub; ++b) {
          for (int a = 0; a < kSub; ++a) {
            const Eigen::Vector3d X = c0 + ((i + (a + 0.5) / kSub) / nu) * eu + ((j + (b + 0.5) / kSub) / nv) * ev;
            acc += ray_density(p, R, n, X, tan_a, prm.radial_exponent);
          }
        }
        ref[static_cast<std::size_t>(j * nu + i)] = acc;
        total += acc;
      }
    }
    for (double& r : ref) {
      r *= V / total;
      peak = std::fmax(peak, r);
    }
    // Tolerance: the world samples each cell at its centre; for the default
    // profile (1 - rho^2), whose slope jumps at the rim, the midpoint rule errs
    // by up to ~ peak (cell / R) / 4 in a rim cell and peak (cell / R)^2 / 6
    // inside (R ~ 4 cm, cell 5 mm: 3 % and 0.3 % of the peak); 4 % of the peak.
    double worst = 0, sum_abs = 0;
    for (int j = 0; j < nv; ++j) {
      for (int i = 0; i < nu; ++i) {
        const double d = std::abs(dep->volume_m3(i, j) - ref[static_cast<std::size_t>(j * nu + i)]);
        worst = std::fmax(worst, d);
        sum_abs += d;
      }
    }
    EXPECT_LT(worst, 0.04 * peak);
    EXPECT_LT(sum_abs, 0.03 * V);  // misplaced volume, rim cells only
  }
}

TYPED_TEST(SprayTest, CoverageOfAnEvenConeIsItsDiscArea) {
  using S = TypeParam;
  // m = 0: a uniform disc of radius R = h tan(alpha) on a flat panel under a
  // vertical nozzle, film V / (pi R^2). Cells count as coated when their centre
  // is inside; the count differs from the area by at most the cells whose
  // centres lie within a half-diagonal of the rim: an annulus 4 pi R d, d = cell / sqrt 2.
  SprayParams<S> prm;
  prm.radial_exponent = 0;
  prm.cone_half_angle_rad = S(20 * kDeg);
  const Panel<S> panel = make_panel<S>(1.0, 0.8, 0.0, 0.0, Eigen::Vector3d(0, 0, 0));
  auto dep = std::make_unique<Jet<S>>();
  ASSERT_EQ(dep->configure(panel, prm), Status::kOk);
  const double h = 0.4, V = 2e-6, R = h * std::tan(20 * kDeg);
  ASSERT_EQ(dep->deposit(Vector3<S>(S(0.03), S(-0.02), S(h)), Vector3<S>::Zero(), Quaternion<S>::Identity(), S(V),
                         Vector3<S>::Zero()),
            Status::kOk);
  const double film_um = V / (kPiD * R * R) * 1e6, area = 0.8;
  const double cell = 1.0 / dep->cells_u();
  const double tol = 4 * kPiD * R * cell / std::sqrt(2.0) / area;
  EXPECT_NEAR(static_cast<double>(dep->coverage_fraction(S(0.5 * film_um))), kPiD * R * R / area, tol);
  // Sampled at cell centres and normalised by their count, the film inside
  // is V / (N A_cell) for the N cells whose centres are in the disc, counted
  // here from the geometry (exact up to cells within rounding of the rim).
  int n_in = 0;
  for (int j = 0; j < dep->cells_v(); ++j) {
    for (int i = 0; i < dep->cells_u(); ++i) {
      const Eigen::Vector3d c = dep->cell_centre_w(i, j).template cast<double>();
      n_in += std::hypot(c.x() - 0.03, c.y() + 0.02) < R ? 1 : 0;
    }
  }
  const double film_in = V / (n_in * dep->cell_area_m2()) * 1e6;
  EXPECT_NEAR(dep->film_um(dep->cells_u() / 2 + 6, dep->cells_v() / 2 - 4), film_in, 1e-4 * film_in);
  EXPECT_NEAR(static_cast<double>(dep->coverage_fraction(S(0.5 * film_um))), n_in * dep->cell_area_m2() / area,
              2.0 * dep->cell_area_m2() / area);
  // Mean film over the panel is V over its area.
  EXPECT_NEAR(static_cast<double>(dep->mean_film_um()), V / area * 1e6, 1e-5 * V / area * 1e6);
  // A threshold above the film: nothing is coated.
  EXPECT_EQ(dep->coverage_fraction(S(1.01 * film_um)), S(0));
}

TYPED_TEST(SprayTest, FootprintGrowsLinearlyWithHeight) {
  using S = TypeParam;
  // Second moment of the deposit about its centroid = R^2 / (m + 2) for the
  // (1 - rho^2)^m disc of radius R = h tan(alpha) (integral of r^2 over the
  // profile): proportional to h^2.
  SprayParams<S> prm;
  const Panel<S> panel = make_panel<S>(1.0, 1.0, 0.0, 0.0, Eigen::Vector3d(0, 0, 0));
  auto dep = std::make_unique<Jet<S>>();
  for (double h : {0.15, 0.3, 0.6}) {
    ASSERT_EQ(dep->configure(panel, prm), Status::kOk);
    ASSERT_EQ(dep->deposit(Vector3<S>(S(0), S(0), S(h)), Vector3<S>::Zero(), Quaternion<S>::Identity(), S(1e-6),
                           Vector3<S>::Zero()),
              Status::kOk);
    double m0 = 0, mx = 0, my = 0, m2 = 0;
    for (int j = 0; j < dep->cells_v(); ++j) {
      for (int i = 0; i < dep->cells_u(); ++i) {
        const Eigen::Vector3d x = dep->cell_centre_w(i, j).template cast<double>();
        const double v = dep->volume_m3(i, j);
        m0 += v;
        mx += v * x.x();
        my += v * x.y();
        m2 += v * (x.x() * x.x() + x.y() * x.y());
      }
    }
    mx /= m0;
    my /= m0;
    const double var = m2 / m0 - mx * mx - my * my;
    const double R = h * std::tan(static_cast<double>(prm.cone_half_angle_rad));
    // Cell-centre sampling adds cell^2 / 6 (two axes of cell^2 / 12) to the
    // second moment at most; the centroid stays at the nozzle within rounding.
    const double cell2 = 1e-3 * 1e-3 * 25;
    EXPECT_NEAR(var, R * R / (prm.radial_exponent + 2), cell2 / 6 + 1e-3 * R * R);
    EXPECT_NEAR(mx, 0.0, 1e-4);
    EXPECT_NEAR(my, 0.0, 1e-4);
  }
}

// ---------------------------------------------------------------------------
// Droplets and drift

TEST(SprayDrift, SettlingSpeedsMatchGunnAndKinzer) {
  // Terminal velocities of water drops in air (Gunn & Kinzer, J. Meteor. 6
  // (1949) 243, Table 2: 100 um 0.27 m/s, 200 um 0.72, 300 um 1.17, 400 um
  // 1.62, 500 um 2.06). The world's speed is the slope of its flight-time table
  // far beyond the jet's reach; Schiller-Naumann is within ~10 % of the data
  // over this range (Clift, Grace & Weber 1978, Fig. 5.3), so 12 %.
  auto dep = std::make_unique<Jet<double>>();
  const Panel<double> panel = make_panel<double>(1, 1, 0, 0, Eigen::Vector3d::Zero());
  ASSERT_EQ(dep->configure(panel, SprayParams<double>{}), Status::kOk);
  const double d_gk[] = {100e-6, 200e-6, 300e-6, 400e-6, 500e-6}, v_gk[] = {0.27, 0.72, 1.17, 1.62, 2.06};
  for (int c = 0; c < Jet<double>::kDropClasses; ++c) {
    double t1, e1, t2, e2;
    dep->flight(c, 5.0, t1, e1);
    dep->flight(c, 6.0, t2, e2);
    const double v = 1.0 / (t2 - t1), d = dep->class_diameter_m(c);
    int k = 0;
    while (k < 3 && d_gk[k + 1] < d) ++k;
    const double f = (d - d_gk[k]) / (d_gk[k + 1] - d_gk[k]);
    const double v_ref = v_gk[k] + f * (v_gk[k + 1] - v_gk[k]);
    EXPECT_NEAR(v, v_ref, 0.12 * v_ref) << "d = " << d * 1e6 << " um";
  }
  // Rosin-Rammler classes at F = 0.1 ... 0.9 (header): the middle one is the VMD.
  EXPECT_NEAR(dep->class_diameter_m(2), 250e-6, 1e-12);
  // Flight time over 25 cm of the biggest drops is the jet's (20 m/s) slowed
  // by drag: longer than 0.25 / 20 s, far shorter than at terminal speed.
  double t, e;
  dep->flight(4, 0.25, t, e);
  EXPECT_GT(t, 0.25 / 20.0);
  EXPECT_LT(t, 0.1 * 0.25 / 1.6);
}

TYPED_TEST(SprayTest, WindMovesTheDepositByTheDriftOfEachClass) {
  using S = TypeParam;
  // Vertical nozzle 25 cm over a flat 4 m x 1 m panel (the fines land within
  // it at 1 m/s), no vehicle motion: class c lands t_f (1 - E/t_f) w = (t_f - E) w
  // downwind. Centroid of the deposit = mean of the class drifts.
  const Panel<S> panel = make_panel<S>(4.0, 1.0, 0.0, 0.0, Eigen::Vector3d(1.5, 0, 0));
  auto dep = std::make_unique<Jet<S>>();
  pvcoat::sim::SprayDepositOptions<S> opt;
  opt.cell_m = S(0.01);
  ASSERT_EQ(dep->configure(panel, SprayParams<S>{}, SingleJet<S>{}, opt), Status::kOk);
  const double w = 1.0, h = 0.25;
  ASSERT_EQ(dep->deposit(Vector3<S>(S(0), S(0), S(h)), Vector3<S>::Zero(), Quaternion<S>::Identity(), S(1e-6),
                         Vector3<S>(S(w), S(0), S(0))),
            Status::kOk);
  double expect = 0;
  for (int c = 0; c < Jet<S>::kDropClasses; ++c) {
    double t, e;
    dep->flight(c, h, t, e);
    expect += (t - e) * w / Jet<S>::kDropClasses;
  }
  double m0 = 0, mx = 0, my = 0;
  for (int j = 0; j < dep->cells_v(); ++j) {
    for (int i = 0; i < dep->cells_u(); ++i) {
      const Eigen::Vector3d x = dep->cell_centre_w(i, j).template cast<double>();
      m0 += dep->volume_m3(i, j);
      mx += dep->volume_m3(i, j) * x.x();
      my += dep->volume_m3(i, j) * x.y();
    }
  }
  EXPECT_LE(dep->overspray_m3(), 1e-12);
  // The fines drift farthest: the mean drift is a few cm at 1 m/s, not 0.
  EXPECT_GT(expect, 0.02);
  EXPECT_NEAR(mx / m0, expect, 1e-3);  // cell-centre sampling of a symmetric cone: << 1 cell
  EXPECT_NEAR(my / m0, 0.0, 1e-3);
  // A moving nozzle in still air throws its drops forward by E v.
  ASSERT_EQ(dep->configure(panel, SprayParams<S>{}, SingleJet<S>{}, opt), Status::kOk);
  ASSERT_EQ(dep->deposit(Vector3<S>(S(0), S(0), S(h)), Vector3<S>(S(0.5), S(0), S(0)), Quaternion<S>::Identity(),
                         S(1e-6), Vector3<S>::Zero()),
            Status::kOk);
  double ev = 0;
  for (int c = 0; c < Jet<S>::kDropClasses; ++c) {
    double t, e;
    dep->flight(c, h, t, e);
    ev += e * 0.5 / Jet<S>::kDropClasses;
  }
  m0 = mx = 0;
  for (int j = 0; j < dep->cells_v(); ++j) {
    for (int i = 0; i < dep->cells_u(); ++i) {
      m0 += dep->volume_m3(i, j);
      mx += dep->volume_m3(i, j) * static_cast<double>(dep->cell_centre_w(i, j).x());
    }
  }
  EXPECT_NEAR(mx / m0, ev, 1e-3);
}

// ---------------------------------------------------------------------------
// Bad input

TYPED_TEST(SprayTest, BadInputReturnsAStatusAndChangesNothing) {
  using S = TypeParam;
  const S nan = std::numeric_limits<S>::quiet_NaN();
  auto dep = std::make_unique<Jet<S>>();
  const Vector3<S> p(S(0), S(0), S(1.25)), z = Vector3<S>::Zero();
  const Quaternion<S> q = Quaternion<S>::Identity();
  EXPECT_EQ(dep->deposit(p, z, q, S(1e-9), z), Status::kNotInitialized);
  const Panel<S> panel = make_panel<S>(1.0, 1.0, 0.2, 12.4 * kDeg, Eigen::Vector3d(0, 0, 1));
  EXPECT_EQ(dep->configure(Panel<S>{}, SprayParams<S>{}), Status::kNotInitialized);
  ASSERT_EQ(dep->configure(panel, SprayParams<S>{}), Status::kOk);
  ASSERT_EQ(dep->deposit(p, z, q, S(1e-6), z), Status::kOk);
  const double before = cell_sum(*dep), rel = dep->released_m3(), over = dep->overspray_m3();
  const Vector3<S> vnan(nan, S(0), S(0));
  EXPECT_EQ(dep->deposit(vnan, z, q, S(1e-9), z), Status::kNonFinite);
  EXPECT_EQ(dep->deposit(p, vnan, q, S(1e-9), z), Status::kNonFinite);
  EXPECT_EQ(dep->deposit(p, z, Quaternion<S>(nan, S(0), S(0), S(0)), S(1e-9), z), Status::kNonFinite);
  EXPECT_EQ(dep->deposit(p, z, q, nan, z), Status::kNonFinite);
  EXPECT_EQ(dep->deposit(p, z, q, S(1e-9), vnan), Status::kNonFinite);
  EXPECT_EQ(dep->deposit(p, z, q, S(-1e-9), z), Status::kInvalidParameter);
  EXPECT_EQ(dep->deposit(p, z, Quaternion<S>(S(2), S(0), S(0), S(0)), S(1e-9), z), Status::kInvalidParameter);
  EXPECT_EQ(dep->deposit(Vector3<S>(S(1e6), S(0), S(1)), z, q, S(1e-9), z), Status::kOutOfRange);
  EXPECT_EQ(dep->deposit(p, z, q, S(2), z), Status::kOutOfRange);
  EXPECT_EQ(cell_sum(*dep), before);
  EXPECT_EQ(dep->released_m3(), rel);
  EXPECT_EQ(dep->overspray_m3(), over);
  // Bad parameters: configure refuses and keeps the old raster and its film.
  SprayParams<S> bad;
  bad.cone_half_angle_rad = nan;
  EXPECT_EQ(dep->configure(panel, bad), Status::kNonFinite);
  bad = SprayParams<S>{};
  bad.radial_exponent = 4;
  EXPECT_EQ(dep->configure(panel, bad), Status::kInvalidParameter);
  bad = SprayParams<S>{};
  bad.vmd_m = S(-1);
  EXPECT_EQ(dep->configure(panel, bad), Status::kInvalidParameter);
  pvcoat::sim::SprayDepositOptions<S> opt;
  opt.cell_m = S(0);
  EXPECT_EQ(dep->configure(panel, SprayParams<S>{}, SingleJet<S>{}, opt), Status::kInvalidParameter);
  opt.cell_m = S(0.001);  // 1000 x 1000 cells > 131072
  EXPECT_EQ(dep->configure(panel, SprayParams<S>{}, SingleJet<S>{}, opt), Status::kCapacityFull);
  EXPECT_EQ(cell_sum(*dep), before);
  EXPECT_EQ(dep->released_m3(), rel);
  // Zero volume is not an error and changes nothing either.
  EXPECT_EQ(dep->deposit(p, z, q, S(0), z), Status::kOk);
  EXPECT_EQ(dep->released_m3(), rel);
}

TYPED_TEST(SprayTest, DegenerateGeometryIsCountedAsOverspray) {
  using S = TypeParam;
  const Panel<S> panel = make_panel<S>(1.0, 1.0, 0.0, 0.0, Eigen::Vector3d(0, 0, 1));
  auto dep = std::make_unique<Jet<S>>();
  ASSERT_EQ(dep->configure(panel, SprayParams<S>{}), Status::kOk);
  const Vector3<S> z = Vector3<S>::Zero();
  // Under the panel; upside down; on its side (the cone grazes the plane); 20 m up.
  ASSERT_EQ(dep->deposit(Vector3<S>(S(0), S(0), S(0.8)), z, Quaternion<S>::Identity(), S(1e-6), z), Status::kOk);
  const Quaternion<S> flip(Eigen::AngleAxis<S>(S(kPiD), Vector3<S>::UnitX()));
  ASSERT_EQ(dep->deposit(Vector3<S>(S(0), S(0), S(1.3)), z, flip, S(1e-6), z), Status::kOk);
  const Quaternion<S> side(Eigen::AngleAxis<S>(S(85 * kDeg), Vector3<S>::UnitX()));
  ASSERT_EQ(dep->deposit(Vector3<S>(S(0), S(0), S(1.3)), z, side, S(1e-6), z), Status::kOk);
  ASSERT_EQ(dep->deposit(Vector3<S>(S(0), S(0), S(21)), z, Quaternion<S>::Identity(), S(1e-6), z), Status::kOk);
  const double v1 = static_cast<double>(S(1e-6));
  EXPECT_EQ(dep->deposited_m3(), 0.0);
  EXPECT_NEAR(dep->overspray_m3(), 4 * v1, 1e-18);
  // Very close: the footprint falls between cell centres and goes to the cell below.
  ASSERT_EQ(dep->deposit(Vector3<S>(S(0.001), S(0.001), S(1.002)), z, Quaternion<S>::Identity(), S(1e-6), z),
            Status::kOk);
  EXPECT_NEAR(dep->deposited_m3(), v1, 1e-18);
  // Far (4 m): the footprint box exceeds 64 x 64 cells and is sampled in blocks; conserved.
  ASSERT_EQ(dep->deposit(Vector3<S>(S(0), S(0), S(5)), z, Quaternion<S>::Identity(), S(1e-6), z), Status::kOk);
  EXPECT_NEAR(dep->deposited_m3() + dep->overspray_m3(), dep->released_m3(), 1e-9 * dep->released_m3());
  EXPECT_NEAR(cell_sum(*dep), dep->deposited_m3(), 1e-9 * dep->released_m3());
  // 4 m up, a 1.05 m disc over a 1 m panel: most lands.
  EXPECT_GT(dep->deposited_m3(), 1.5e-6);
}

TYPED_TEST(SprayTest, DepositDoesNotAllocate) {
  using S = TypeParam;
  const Panel<S> panel = make_panel<S>(2.3, 1.1, 0.0, 12.4 * kDeg, Eigen::Vector3d(0, 0, 1));
  auto dep = std::make_unique<Bar<S>>();
  NozzleBar<S> bar;
  ASSERT_EQ(bar.configure(4, S(0.03)), Status::kOk);
  ASSERT_EQ(dep->configure(panel, SprayParams<S>{}, bar), Status::kOk);
  Status s = Status::kOk;
  const std::size_t n = pvcoat::testing::allocations_in([&] {
    for (int k = 0; k < 100; ++k) {
      s = dep->deposit(Vector3<S>(S(0.01) * S(k), S(0), S(1.3)), Vector3<S>(S(0.3), S(0), S(0)),
                       Quaternion<S>::Identity(), S(4e-9), Vector3<S>(S(1), S(0.5), S(0)));
      if (s != Status::kOk) break;
    }
  });
  EXPECT_EQ(s, Status::kOk);
  EXPECT_EQ(n, 0u);
}

// ---------------------------------------------------------------------------
// Card test and the flight side's footprint

/// The world's lateral (marginal) density of the (1 - rho^2)^m cone at height
/// h, integrated over a bin by Simpson's rule: (1 - x^2/R^2)^{m + 1/2}.
double marginal_bin(double x, double w, double R, int m) {
  constexpr int kN = 200;
  double s = 0;
  for (int i = 0; i <= kN; ++i) {
    const double xx = x - 0.5 * w + w * i / kN;
    const double f = std::abs(xx) < R ? std::pow(1 - xx * xx / (R * R), m + 0.5) : 0.0;
    s += f * (i == 0 || i == kN ? 1 : (i % 2 ? 4 : 2));
  }
  return s * w / (3 * kN);
}

template <typename S>
struct CardRun {
  std::vector<S> h, x, v;
  Status status = Status::kOk;
};

template <typename S>
CardRun<S> run_card(const std::vector<S>& heights, std::uint64_t seed,
                    const pvcoat::sim::SprayCardTestSpec<S>& spec = {}) {
  auto card = std::make_unique<Jet<S>>();
  pvcoat::sim::Random rng(seed);
  CardRun<S> r;
  const std::size_t cap = heights.size() * static_cast<std::size_t>(spec.bin_count);
  r.h.resize(cap);
  r.x.resize(cap);
  r.v.resize(cap);
  const auto res = pvcoat::sim::simulate_card_test(*card, SprayParams<S>{}, spec, heights.data(), heights.size(), rng,
                                                   r.h.data(), r.x.data(), r.v.data(), cap);
  r.status = res.status;
  return r;
}

TYPED_TEST(SprayTest, IdentifiedWidthRecoversTheWorldsFromTheCardTest) {
  using S = TypeParam;
  const std::vector<S> heights = {S(0.15), S(0.25), S(0.35)};
  const CardRun<S> run = run_card<S>(heights, 11);
  ASSERT_EQ(run.status, Status::kOk);
  // The card catches everything it is given (41 x 5 mm bins span 20 cm).
  // Tolerance: 4 sigma of the summed reading noise (0.01 ml + 2 % per bin).
  double caught = 0, var = 0;
  for (std::size_t i = 0; i < 41; ++i) {
    caught += static_cast<double>(run.v[i]);
    var += std::pow(0.01e-6 + 0.02 * std::fmax(static_cast<double>(run.v[i]), 0.0), 2);
  }
  EXPECT_NEAR(caught, 5e-6, 4 * std::sqrt(var));
  const auto fit = pvcoat::payload::fit_spray_footprint(run.h.data(), run.x.data(), run.v.data(), run.h.size());
  ASSERT_EQ(fit.status, Status::kOk);
  EXPECT_EQ(fit.value.heights, 3);
  // Independent reference: the same Gaussian fit of the world's exact
  // marginal (noise-free Simpson bin integrals), i.e. what the card would show
  // without the raster and the reading noise. 5 %: the noise (0.01 ml + 2 %
  // per bin) gives a 1-sigma of ~2 % on each height's sigma.
  const SprayParams<S> prm;
  const double tan_a = std::tan(static_cast<double>(prm.cone_half_angle_rad));
  std::vector<S> h_ref, x_ref, v_ref;
  for (S h : heights) {
    const double R = static_cast<double>(h) * tan_a;
    for (int b = 0; b < 41; ++b) {
      const double x = (b - 20) * 0.005;
      h_ref.push_back(h);
      x_ref.push_back(S(x));
      v_ref.push_back(S(5e-6 * marginal_bin(x, 0.005, R, prm.radial_exponent) /
                        (R * std::sqrt(kPiD) * std::tgamma(prm.radial_exponent + 1.5) /
                         std::tgamma(prm.radial_exponent + 2.0))));
    }
  }
  const auto ref = pvcoat::payload::fit_spray_footprint(h_ref.data(), x_ref.data(), v_ref.data(), h_ref.size());
  ASSERT_EQ(ref.status, Status::kOk);
  for (S h : heights) {
    const double s_fit = static_cast<double>(fit.value.footprint.sigma_m(h));
    const double s_ref = static_cast<double>(ref.value.footprint.sigma_m(h));
    EXPECT_NEAR(s_fit, s_ref, 0.05 * s_ref) << "h = " << h;
    // Against the world's own width, its lateral standard deviation
    // R / sqrt(2 (m + 2)): a Gaussian fitted by least squares to the compact
    // (1 - x^2/R^2)^{3/2} profile is 13 % wider than its standard deviation
    // (computed once by a least-squares fit of the two curves); 20 % allows
    // for that and the noise, and fails for a footprint off by a fifth.
    const double sd_world = static_cast<double>(h) * tan_a / std::sqrt(2.0 * (prm.radial_exponent + 2));
    EXPECT_NEAR(s_fit, sd_world, 0.2 * sd_world) << "h = " << h;
  }
  // A cone: the width grows linearly from (nearly) the apex.
  EXPECT_LT(static_cast<double>(fit.value.footprint.sigma0_m), 0.002);
  EXPECT_LT(static_cast<double>(fit.value.growth_rel_sd), 0.1);
  // The centres are under the nozzle.
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(static_cast<double>(fit.value.centre_m[static_cast<std::size_t>(k)]), 0.0, 1e-3);
}

TYPED_TEST(SprayTest, FitFailsWithAStatusOnATestThatCannotDetermineTheFootprint) {
  using S = TypeParam;
  using pvcoat::payload::fit_spray_footprint;
  const CardRun<S> one = run_card<S>({S(0.25)}, 3);
  ASSERT_EQ(one.status, Status::kOk);
  const std::size_t n = one.h.size();
  // One height: the affine width needs two; the proportional one does not.
  EXPECT_EQ(fit_spray_footprint(one.h.data(), one.x.data(), one.v.data(), n).status, Status::kDegenerate);
  pvcoat::payload::SprayFootprintFitOptions<S> prop;
  prop.growth = pvcoat::payload::FootprintGrowth::kProportional;
  const auto p = fit_spray_footprint(one.h.data(), one.x.data(), one.v.data(), n, prop);
  ASSERT_EQ(p.status, Status::kOk);
  // All zero (the valve never opened).
  std::vector<S> zero(n, S(0));
  EXPECT_EQ(fit_spray_footprint(one.h.data(), one.x.data(), zero.data(), n, prop).status, Status::kDegenerate);
  // Noise only.
  pvcoat::sim::Random rng(5);
  std::vector<S> noise(n);
  for (auto& v : noise) v = S(0.01e-6 * rng.normal());
  EXPECT_EQ(fit_spray_footprint(one.h.data(), one.x.data(), noise.data(), n, prop).status, Status::kDegenerate);
  // Too few bins.
  EXPECT_EQ(fit_spray_footprint(one.h.data() + 18, one.x.data() + 18, one.v.data() + 18, 4, prop).status,
            Status::kDegenerate);
  // A footprint inside one bin: 40 mm bins at 5 cm (a 1.3 cm disc).
  pvcoat::sim::SprayCardTestSpec<S> coarse;
  coarse.bin_width_m = S(0.04);
  coarse.bin_count = 9;
  coarse.cells_per_bin = 8;
  const CardRun<S> c = run_card<S>({S(0.05)}, 4, coarse);
  ASSERT_EQ(c.status, Status::kOk);
  pvcoat::payload::SprayFootprintFitOptions<S> copt = prop;
  copt.bin_width_m = coarse.bin_width_m;
  EXPECT_EQ(fit_spray_footprint(c.h.data(), c.x.data(), c.v.data(), c.h.size(), copt).status, Status::kDegenerate);
  // Non-finite, bad heights, null arrays, bad options.
  std::vector<S> bad = one.v;
  bad[20] = std::numeric_limits<S>::quiet_NaN();
  EXPECT_EQ(fit_spray_footprint(one.h.data(), one.x.data(), bad.data(), n, prop).status, Status::kNonFinite);
  std::vector<S> hneg = one.h;
  hneg[0] = S(-0.25);
  EXPECT_EQ(fit_spray_footprint(hneg.data(), one.x.data(), one.v.data(), n, prop).status, Status::kInvalidParameter);
  EXPECT_EQ(fit_spray_footprint<S>(nullptr, one.x.data(), one.v.data(), n, prop).status, Status::kInvalidParameter);
  pvcoat::payload::SprayFootprintFitOptions<S> bo = prop;
  bo.bin_width_m = S(0);
  EXPECT_EQ(fit_spray_footprint(one.h.data(), one.x.data(), one.v.data(), n, bo).status, Status::kInvalidParameter);
  // The card test itself refuses what it cannot run.
  pvcoat::sim::SprayCardTestSpec<S> bs;
  bs.bin_count = 0;
  EXPECT_EQ(run_card<S>({S(0.25)}, 1, bs).status, Status::kInvalidParameter);
  EXPECT_EQ(run_card<S>({S(-0.25)}, 1).status, Status::kInvalidParameter);
}

// ---------------------------------------------------------------------------
// Sweep spacing

TYPED_TEST(SprayTest, CrossTrackCvOfAGaussianCombMatchesItsFourierSeries) {
  using S = TypeParam;
  // Passes d apart of a Gaussian of sigma: D(x) has Fourier coefficients
  // c_k = exp(-2 pi^2 k^2 sigma^2 / d^2) / d (Poisson summation), so
  // CV^2 = 2 sum_{k>=1} exp(-4 pi^2 k^2 sigma^2 / d^2).
  pvcoat::payload::SprayFootprint<S> fp;
  fp.sigma0_m = S(0.002);
  fp.growth = S(0.05);
  const double sigma = 0.002 + 0.05 * 0.25;
  for (double ratio : {1.5, 2.0, 2.5, 3.0, 4.0, 6.0}) {
    const double d = ratio * sigma;
    double cv2 = 0;
    for (int k = 1; k < 50; ++k) cv2 += 2 * std::exp(-4 * kPiD * kPiD * k * k * sigma * sigma / (d * d));
    const auto cv = pvcoat::planning::cross_track_cv(fp, SingleJet<S>{}, S(0.25), S(d));
    ASSERT_EQ(cv.status, Status::kOk);
    // 256 samples of a smooth periodic function: exact to rounding; float's
    // sum of 256 squares loses ~1e-5 of the mean square (variance by
    // E[D^2] - E[D]^2), i.e. an absolute 3e-3 on a CV near 0.
    const double tol = std::is_same<S, float>::value ? 3e-3 : 1e-8;
    EXPECT_NEAR(static_cast<double>(cv.value), std::sqrt(cv2), tol + 1e-3 * std::sqrt(cv2)) << ratio;
  }
  // The largest spacing for a target inverts it: CV(d* + tol) = target for a
  // single Gaussian, whose CV rises with d (tol = 0 and the default 5 mm).
  const auto comb_cv = [&](double d) {
    double c2 = 0;
    for (int k = 1; k < 50; ++k) c2 += 2 * std::exp(-4 * kPiD * kPiD * k * k * sigma * sigma / (d * d));
    return std::sqrt(c2);
  };
  pvcoat::planning::SweepSpacingOptions<S> exact;
  exact.spacing_tolerance_m = S(0);
  const auto d0 = pvcoat::planning::max_spacing_for_cv(fp, SingleJet<S>{}, S(0.25), S(0.1), exact);
  const auto d = pvcoat::planning::max_spacing_for_cv(fp, SingleJet<S>{}, S(0.25), S(0.1));
  ASSERT_EQ(d0.status, Status::kOk);
  ASSERT_EQ(d.status, Status::kOk);
  EXPECT_NEAR(comb_cv(static_cast<double>(d0.value)), 0.1, (std::is_same<S, float>::value ? 5e-3 : 1e-3));
  EXPECT_NEAR(comb_cv(static_cast<double>(d.value) + 0.005), 0.1, (std::is_same<S, float>::value ? 5e-3 : 1e-3));
  EXPECT_NEAR(static_cast<double>(d0.value - d.value), 0.005, 2e-4);
  // Bad input.
  EXPECT_EQ(pvcoat::planning::cross_track_cv(fp, SingleJet<S>{}, S(0.25), S(-1)).status, Status::kInvalidParameter);
  EXPECT_EQ(pvcoat::planning::cross_track_cv(fp, SingleJet<S>{}, std::numeric_limits<S>::quiet_NaN(), S(0.05)).status,
            Status::kNonFinite);
  EXPECT_EQ(pvcoat::planning::max_spacing_for_cv(fp, SingleJet<S>{}, S(0.25), S(0)).status,
            Status::kInvalidParameter);
  pvcoat::payload::SprayFootprint<S> bad;
  bad.growth = S(-1);
  EXPECT_EQ(pvcoat::planning::max_spacing_for_cv(bad, SingleJet<S>{}, S(0.25), S(0.1)).status,
            Status::kInvalidParameter);
  EXPECT_EQ(pvcoat::planning::sweep_count(S(2.3), S(0.07)).value, 33);
  EXPECT_EQ(pvcoat::planning::sweep_count(S(2.3), S(0)).status, Status::kInvalidParameter);
}

TEST(SweepSpacing, TrackingErrorCvMatchesPassesFlownWithRandomErrors) {
  // Passes d apart, each displaced across the track by its own N(0, se^2):
  // the RMS of the film's CV over many flown realisations (summed here pass
  // by pass from the footprint's own density) against the closed form of
  // planning/sweep_spacing.hpp. Monte Carlo: 16 realisations x 300 periods;
  // the CV^2 of one period scatters by about its own size, so the RMS over
  // 4800 periods is known to ~1.5 % (1 sigma): 6 % is 4 sigma.
  pvcoat::payload::SprayFootprint<double> fp;
  fp.sigma0_m = 0.002;
  fp.growth = 0.05;
  const double h = 0.25, se = 0.02;
  NozzleBar<double> bar;
  ASSERT_EQ(bar.configure(5, 0.03), Status::kOk);
  pvcoat::planning::SweepSpacingOptions<double> opt;
  opt.cross_track_sigma_m = se;
  pvcoat::sim::Random rng(7);
  for (double d : {0.06, 0.12, 0.153}) {
    const auto model = pvcoat::planning::cross_track_cv(fp, bar, h, d, opt);
    ASSERT_EQ(model.status, Status::kOk);
    const int passes = 340, periods = 300, per = 48;
    double cv2 = 0.0;
    const int realisations = 16;
    for (int r = 0; r < realisations; ++r) {
      std::vector<double> e(passes);
      for (double& v : e) v = rng.normal(0.0, se);
      double m = 0, m2 = 0;
      for (int i = 0; i < periods * per; ++i) {
        const double x = (20 + (i + 0.5) / per) * d;  // passes 20 periods in from the first
        double D = 0;
        const int reach = static_cast<int>(std::ceil(0.5 / d)) + 2;  // 0.5 m: beyond 9 sigma + the bar
        const int k0 = static_cast<int>(x / d);
        for (int k = std::max(0, k0 - reach); k <= std::min(passes - 1, k0 + reach); ++k) {
          const double c = k * d + e[static_cast<std::size_t>(k)];
          for (int n = 0; n < bar.count(); ++n) {
            D += bar.flow_share(n) * fp.lateral_density_per_m(x - c - bar.offset_b(n).y(), h);
          }
        }
        m += D;
        m2 += D * D;
      }
      m /= periods * per;
      cv2 += (m2 / (periods * per) - m * m) / (m * m) / realisations;
    }
    EXPECT_NEAR(model.value, std::sqrt(cv2), 0.06 * std::sqrt(cv2)) << "d = " << d;
    // Without the error the same comb is far more even at the comb's own
    // width (5 x 3 cm): the tracking error is what the figure adds there.
    const auto exact = pvcoat::planning::cross_track_cv(fp, bar, h, d);
    ASSERT_EQ(exact.status, Status::kOk);
    if (d > 0.15) {
      EXPECT_LT(exact.value, 0.5 * model.value);
    }
    // float computes the same figure.
    pvcoat::planning::SweepSpacingOptions<float> of;
    of.cross_track_sigma_m = float(se);
    pvcoat::payload::SprayFootprint<float> ff;
    ff.sigma0_m = 0.002f;
    ff.growth = 0.05f;
    NozzleBar<float> bf;
    ASSERT_EQ(bf.configure(5, 0.03f), Status::kOk);
    EXPECT_NEAR(double(pvcoat::planning::cross_track_cv(ff, bf, 0.25f, float(d), of).value), model.value, 3e-3);
  }
  // The largest spacing for a target meets it under the error.
  const auto t0 = std::chrono::steady_clock::now();
  const auto d = pvcoat::planning::max_spacing_for_cv(fp, bar, h, 0.25, opt);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(d.status, Status::kOk);
  EXPECT_LE(pvcoat::planning::cross_track_cv(fp, bar, h, d.value, opt).value, 0.25 + 1e-9);
  std::printf("[figures] bar 5 x 3 cm, sigma %.1f mm, tracking error %.0f mm: spacing for CV 25 %% %.1f cm "
              "(without the error %.1f cm), found in %.0f ms\n",
              1e3 * fp.sigma_m(h), 1e3 * se, 100 * d.value,
              100 * pvcoat::planning::max_spacing_for_cv(fp, bar, h, 0.25).value, ms);
  // Bad input.
  opt.cross_track_sigma_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(pvcoat::planning::cross_track_cv(fp, bar, h, 0.1, opt).status, Status::kNonFinite);
  opt.cross_track_sigma_m = -0.01;
  EXPECT_EQ(pvcoat::planning::max_spacing_for_cv(fp, bar, h, 0.25, opt).status, Status::kInvalidParameter);
}

/// Flies `passes` straight passes along world x at y = y0 + k d over a flat
/// panel at 25 cm with constant flow, 1 mm per deposit call, and returns the
/// world's CV of the film over the cells of the central region |y| < half_y.
template <typename D, typename S>
double fly_passes(D& dep, double d, int passes, double y0, double half_x, double half_y) {
  const double flow_per_mm = 4e-9;
  for (int k = 0; k < passes; ++k) {
    const double y = y0 + k * d;
    for (double x = -0.45; x <= 0.45; x += 0.001) {
      EXPECT_EQ(dep.deposit(Vector3<S>(S(x), S(y), S(0.25)), Vector3<S>(S(0.3), S(0), S(0)),
                            Quaternion<S>::Identity(), S(flow_per_mm), Vector3<S>::Zero()),
                Status::kOk);
    }
  }
  double m = 0, m2 = 0;
  int n = 0;
  for (int j = 0; j < dep.cells_v(); ++j) {
    for (int i = 0; i < dep.cells_u(); ++i) {
      const Eigen::Vector3d c = dep.cell_centre_w(i, j).template cast<double>();
      if (std::abs(c.x()) > half_x || std::abs(c.y()) > half_y) continue;
      const double f = dep.film_um(i, j);
      m += f;
      m2 += f * f;
      ++n;
    }
  }
  m /= n;
  return std::sqrt(std::fmax(m2 / n - m * m, 0.0)) / m;
}

TYPED_TEST(SprayTest, BarReachesTheTargetCvWithFewerSweepsThanTheSingleJet) {
  using S = TypeParam;
  // Identify the nozzle from the card test, plan the spacing for CV <= 10 %
  // for the single jet and for a 5-nozzle bar (3 cm pitch, across the track),
  // count the sweeps over the paper's 2.3 m side, then fly both spacings in
  // the world and measure the CV it leaves in the middle of a panel.
  const CardRun<S> run = run_card<S>({S(0.15), S(0.25), S(0.35)}, 21);
  ASSERT_EQ(run.status, Status::kOk);
  const auto fit = pvcoat::payload::fit_spray_footprint(run.h.data(), run.x.data(), run.v.data(), run.h.size());
  ASSERT_EQ(fit.status, Status::kOk);
  NozzleBar<S> bar;
  ASSERT_EQ(bar.configure(5, S(0.03)), Status::kOk);
  const S target = S(0.1);
  const auto dj = pvcoat::planning::max_spacing_for_cv(fit.value.footprint, SingleJet<S>{}, S(0.25), target);
  const auto db = pvcoat::planning::max_spacing_for_cv(fit.value.footprint, bar, S(0.25), target);
  ASSERT_EQ(dj.status, Status::kOk);
  ASSERT_EQ(db.status, Status::kOk);
  const int nj = pvcoat::planning::sweep_count(S(2.3), dj.value).value;
  const int nb = pvcoat::planning::sweep_count(S(2.3), db.value).value;
  EXPECT_LT(nb, nj);
  // The bar's passes continue its 5 x 3 cm comb: its window of low CV is
  // around 15 cm, the jet's below 3 sigma ~ 4.5 cm.
  EXPECT_GT(static_cast<double>(db.value), 0.13);
  EXPECT_LT(static_cast<double>(dj.value), 0.05);
  // The world at those spacings: the identified Gaussian is only a model of
  // the world's compact cone, so the world's CV is allowed 1.5 x the target;
  // the paper's 7 cm with the single jet is far worse (gaps between sweeps).
  const Panel<S> panel = make_panel<S>(0.8, 0.8, 0.0, 0.0, Eigen::Vector3d::Zero());
  auto wj = std::make_unique<Jet<S>>();
  auto wb = std::make_unique<Bar<S>>();
  ASSERT_EQ(wj->configure(panel, SprayParams<S>{}), Status::kOk);
  ASSERT_EQ(wb->configure(panel, SprayParams<S>{}, bar), Status::kOk);
  const double d_j = static_cast<double>(dj.value), d_b = static_cast<double>(db.value);
  const double cv_j = fly_passes<Jet<S>, S>(*wj, d_j, static_cast<int>(0.8 / d_j) + 3, -0.4 - d_j, 0.3, 0.15);
  const double cv_b = fly_passes<Bar<S>, S>(*wb, d_b, static_cast<int>(0.8 / d_b) + 3, -0.4 - d_b, 0.3, 0.15);
  EXPECT_LT(cv_j, 1.5 * static_cast<double>(target));
  EXPECT_LT(cv_b, 1.5 * static_cast<double>(target));
  ASSERT_EQ(wj->configure(panel, SprayParams<S>{}), Status::kOk);
  const double cv_7 = fly_passes<Jet<S>, S>(*wj, 0.07, 15, -0.45, 0.3, 0.15);
  EXPECT_GT(cv_7, 3 * static_cast<double>(target));
  this->RecordProperty("spacing_jet_mm", static_cast<int>(1000 * d_j));
  this->RecordProperty("spacing_bar_mm", static_cast<int>(1000 * d_b));
}

}  // namespace
