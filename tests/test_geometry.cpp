// Tests of pvcoat/geometry: convex polygon cleaning/validation, the exact
// disc/polygon overlap against independent integrations, the plane fit, Panel
// and PanelArray.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>
#include <vector>

#include "pvcoat/geometry.hpp"
#include "support/alloc_counter.hpp"
#include "support/eigen_compare.hpp"
#include "support/ge_reference.hpp"

namespace {

using pvcoat::Status;
using pvcoat::Vector2;
using pvcoat::Vector3;
using pvcoat::geometry::ConvexPolygon;
using pvcoat::geometry::Panel;
using pvcoat::geometry::PanelArray;
using pvcoat::testing::hand_segment;
using pvcoat::testing::kPiD;
using pvcoat::testing::SplitMix;
using V2 = Vector2<double>;
using V3 = Vector3<double>;
using Poly = ConvexPolygon<double, 16>;

// ---------------------------------------------------------------------------
// Independent references (no library code).

/// Gauss–Legendre nodes/weights on [-1, 1] by Newton on P_n (Golub–Welsch not needed for n = 16).
struct GaussLegendre {
  static constexpr int kN = 16;
  double x[kN], w[kN];
  GaussLegendre() {
    for (int i = 0; i < kN; ++i) {
      double z = std::cos(kPiD * (i + 0.75) / (kN + 0.5)), dp = 0.0;
      for (int it = 0; it < 100; ++it) {
        double p0 = 1.0, p1 = z;
        for (int k = 2; k <= kN; ++k) {
          const double p2 = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p0) / k;
          p0 = p1;
          p1 = p2;
        }
        dp = kN * (z * p1 - p0) / (z * z - 1.0);
        const double dz = p1 / dp;
        z -= dz;
        if (std::abs(dz) < 1e-16) break;
      }
      x[i] = z;
      w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
  }
};

/// Area of disc ∩ convex polygon by vertical slicing: A = ∫ L(x) dx with
/// x = cx + r sin(theta) (removes the square-root ends of the chord), split at
/// every x where L is not smooth (vertices, edge/circle crossings), 16-point
/// Gauss–Legendre per piece. On each piece the integrand is analytic in theta,
/// so the quadrature error is at rounding level (~1e-15 of pi r^2).
double slice_area(const std::vector<V2>& poly, V2 c, double r) {
  static const GaussLegendre gl;
  const std::size_t n = poly.size();
  std::vector<double> th = {-kPiD / 2, kPiD / 2};
  auto add_x = [&](double x) {
    const double u = (x - c.x()) / r;
    if (u > -1.0 && u < 1.0) th.push_back(std::asin(u));
  };
  for (std::size_t i = 0; i < n; ++i) {
    const V2 a = poly[i] - c, b = poly[(i + 1) % n] - c;
    add_x(poly[i].x());
    const V2 d = b - a;
    const double A = d.squaredNorm(), B = a.dot(d), C = a.squaredNorm() - r * r;
    const double disc = B * B - A * C;
    if (A > 0 && disc >= 0) {
      for (double t : {(-B - std::sqrt(disc)) / A, (-B + std::sqrt(disc)) / A}) {
        if (t >= 0 && t <= 1) add_x(c.x() + a.x() + t * d.x());
      }
    }
  }
  std::sort(th.begin(), th.end());
  auto L = [&](double x) {
    double lo = 1e300, hi = -1e300;
    for (std::size_t i = 0; i < n; ++i) {
      const V2 a = poly[i], b = poly[(i + 1) % n];
      if (x < std::min(a.x(), b.x()) || x > std::max(a.x(), b.x())) continue;
      if (a.x() == b.x()) {
        lo = std::min({lo, a.y(), b.y()});
        hi = std::max({hi, a.y(), b.y()});
      } else {
        const double y = a.y() + (x - a.x()) * (b.y() - a.y()) / (b.x() - a.x());
        lo = std::min(lo, y);
        hi = std::max(hi, y);
      }
    }
    const double u = (x - c.x()) / r;
    const double half = r * std::sqrt(std::max(0.0, 1.0 - u * u));
    return std::max(0.0, std::min(hi, c.y() + half) - std::max(lo, c.y() - half));
  };
  double area = 0;
  for (std::size_t k = 0; k + 1 < th.size(); ++k) {
    const double t0 = th[k], t1 = th[k + 1];
    if (!(t1 > t0)) continue;
    const double m = 0.5 * (t0 + t1), hw = 0.5 * (t1 - t0);
    for (int q = 0; q < GaussLegendre::kN; ++q) {
      const double t = m + hw * gl.x[q];
      area += hw * gl.w[q] * L(c.x() + r * std::sin(t)) * r * std::cos(t);
    }
  }
  return area;
}

/// A rigorous bracket of the same area from a grid of cells over the disc's
/// bounding square: a cell whose 4 corners are in the disc and in every edge's
/// half-plane lies in the intersection (both sets are convex) and counts to the
/// lower bound; a cell that could touch the intersection (nearest point within r
/// and not wholly beyond one edge line) counts to the upper bound. The exact
/// area lies in [lower, upper] for ANY grid size: no statistical slack needed.
void grid_bracket(const std::vector<V2>& ccw, V2 c, double r, int n, double& lower, double& upper) {
  const double h = 2 * r / n, cell = h * h;
  lower = upper = 0;
  const std::size_t m = ccw.size();  // <= 16: one bit per edge
  const std::size_t nc = static_cast<std::size_t>(n + 1);
  std::vector<unsigned> out_mask(nc * nc);
  std::vector<char> in_disc(nc * nc);
  for (std::size_t i = 0; i < nc; ++i) {
    for (std::size_t j = 0; j < nc; ++j) {
      const V2 p(c.x() - r + static_cast<double>(i) * h, c.y() - r + static_cast<double>(j) * h);
      unsigned mask = 0;
      for (std::size_t e = 0; e < m; ++e) {
        const V2 a = ccw[e], b = ccw[(e + 1) % m];
        if ((b.x() - a.x()) * (p.y() - a.y()) - (b.y() - a.y()) * (p.x() - a.x()) < 0) mask |= 1u << e;
      }
      out_mask[i * nc + j] = mask;
      in_disc[i * nc + j] = (p - c).norm() <= r;
    }
  }
  for (std::size_t i = 0; i < nc - 1; ++i) {
    for (std::size_t j = 0; j < nc - 1; ++j) {
      const std::size_t k[4] = {i * nc + j, (i + 1) * nc + j, i * nc + j + 1, (i + 1) * nc + j + 1};
      const bool all_disc = in_disc[k[0]] && in_disc[k[1]] && in_disc[k[2]] && in_disc[k[3]];
      const bool all_poly = (out_mask[k[0]] | out_mask[k[1]] | out_mask[k[2]] | out_mask[k[3]]) == 0;
      if (all_disc && all_poly) lower += cell;
      const double x0 = c.x() - r + static_cast<double>(i) * h, y0 = c.y() - r + static_cast<double>(j) * h;
      const double nx = std::clamp(c.x(), x0, x0 + h), ny = std::clamp(c.y(), y0, y0 + h);
      const bool near_disc = std::hypot(nx - c.x(), ny - c.y()) < r;
      const bool beyond_one_edge = (out_mask[k[0]] & out_mask[k[1]] & out_mask[k[2]] & out_mask[k[3]]) != 0;
      if (near_disc && !beyond_one_edge) upper += cell;
    }
  }
}

/// Random convex polygon: points in angular order on a rotated ellipse.
std::vector<V2> random_convex(SplitMix& rng, int nv, double aspect) {
  std::vector<double> ang;
  for (int i = 0; i < nv; ++i) ang.push_back(rng.uniform(0, 2 * kPiD));
  std::sort(ang.begin(), ang.end());
  const double a = rng.uniform(0.5, 2.0), b = a * aspect, phi = rng.uniform(0, kPiD);
  const V2 o(rng.uniform(-1, 1), rng.uniform(-1, 1));
  std::vector<V2> p;
  for (double t : ang) {
    const V2 e(a * std::cos(t), b * std::sin(t));
    p.push_back(o + V2(std::cos(phi) * e.x() - std::sin(phi) * e.y(),
                       std::sin(phi) * e.x() + std::cos(phi) * e.y()));
  }
  return p;
}

double overlap(const Poly& p, V2 c, double r) {
  double a = -1;
  EXPECT_EQ(pvcoat::geometry::disc_polygon_overlap_area(c, r, p, a), Status::kOk);
  return a;
}

std::vector<V2> vertices_of(const Poly& p) {
  std::vector<V2> v;
  for (int i = 0; i < p.size(); ++i) v.push_back(p.vertex(i));
  return v;
}

// ---------------------------------------------------------------------------
// ConvexPolygon

TEST(ConvexPolygon, CleansDuplicatesCollinearAndOrientation) {
  // Unit square given clockwise, with a duplicated vertex, an edge midpoint
  // (straight-through collinear) and a zero-width spike along the bottom edge.
  const std::array<V2, 8> pts = {V2(0, 0), V2(0, 1), V2(1, 1), V2(1, 1), V2(1, 0.5),
                                 V2(1, 0), V2(1.5, 0), V2(0.5, 0)};
  Poly p;
  ASSERT_EQ(p.assign(pts), Status::kOk);
  EXPECT_EQ(p.size(), 4);
  EXPECT_NEAR(p.area(), 1.0, 1e-15);  // CCW: positive area
  for (int i = 0; i < 4; ++i) {
    const V2 e0 = p.vertex((i + 1) % 4) - p.vertex(i);
    const V2 e1 = p.vertex((i + 2) % 4) - p.vertex((i + 1) % 4);
    EXPECT_GT(pvcoat::geometry::cross2<double>(e0, e1), 0.0);  // left turns
  }
}

TEST(ConvexPolygon, RejectsBadLoopsAndKeepsPreviousContent) {
  Poly p;
  const std::array<V2, 3> tri = {V2(0, 0), V2(1, 0), V2(0, 1)};
  ASSERT_EQ(p.assign(tri), Status::kOk);
  const std::array<V2, 4> bowtie = {V2(0, 0), V2(1, 1), V2(1, 0), V2(0, 1)};
  const std::array<V2, 5> arrow = {V2(0, 0), V2(2, 0), V2(2, 2), V2(1, 0.5), V2(0, 2)};
  std::array<V2, 5> star;  // pentagram: left turns everywhere, winds twice
  for (int i = 0; i < 5; ++i) {
    const double t = 2 * kPiD * (2 * i) / 5;
    star[static_cast<std::size_t>(i)] = V2(std::cos(t), std::sin(t));
  }
  const std::array<V2, 3> collinear = {V2(0, 0), V2(1, 1), V2(2, 2)};
  const std::array<V2, 3> same = {V2(1, 1), V2(1, 1), V2(1, 1)};
  const std::array<V2, 3> nan = {V2(0, 0), V2(std::nan(""), 0), V2(0, 1)};
  EXPECT_EQ(p.assign(bowtie), Status::kOutOfRange);
  EXPECT_EQ(p.assign(arrow), Status::kOutOfRange);
  EXPECT_EQ(p.assign(star), Status::kOutOfRange);
  EXPECT_EQ(p.assign(collinear), Status::kDegenerate);
  EXPECT_EQ(p.assign(same), Status::kDegenerate);
  EXPECT_EQ(p.assign(nan), Status::kNonFinite);
  EXPECT_EQ(p.assign(tri.data(), 2), Status::kDegenerate);
  ConvexPolygon<double, 3> small;
  const std::array<V2, 4> quad = {V2(0, 0), V2(1, 0), V2(1, 1), V2(0, 1)};
  EXPECT_EQ(small.assign(quad), Status::kCapacityFull);
  // Unchanged after every failure.
  ASSERT_EQ(p.size(), 3);
  EXPECT_NEAR(p.area(), 0.5, 1e-15);
  EXPECT_TRUE(pvcoat::testing::near(p.vertex(1), V2(1, 0), 0.0));
}

// ---------------------------------------------------------------------------
// Overlap: analytic degenerate cases

// The hull of support points (each the farthest in one of 64 directions, so
// most are repeats, as panel_corners.hpp builds it) is the rectangle's four
// corners once each. The
// monotone chain drops a repeat by cross(a, a) <= 0, which is exactly 0 only
// without FMA contraction: on aarch64 (g++ contracts by default) and x86-64
// with -mfma, fma(ax, ay, -ay ax) is the rounding error of ay ax, and
// repeats stayed in the hull until they were removed before the chain (the
// panel-corner extraction then failed with kDegenerate on those targets). The
// check fails without that removal only where the compiler contracts.
TEST(ConvexHull, RepeatedPointsAppearOnceWhateverTheContraction) {
  // 200 rectangles of several sizes, yaws and offsets; a repeat kept in the
  // hull shows as more than 4 vertices or a zero-length edge.
  for (int c = 0; c < 200; ++c) {
    const double yaw = 0.0317 * c, hl = 0.4 + 0.011 * c, hw = 0.2 + 0.007 * (c % 37);
    const Eigen::Vector2d centre(0.13 * (c % 11) - 0.6, 0.09 * (c % 7) + 0.2);
    const Eigen::Vector2d ax(std::cos(yaw), std::sin(yaw)), ay(-std::sin(yaw), std::cos(yaw));
    const std::array<Eigen::Vector2d, 4> rect = {centre - hl * ax - hw * ay, centre + hl * ax - hw * ay,
                                                 centre + hl * ax + hw * ay, centre - hl * ax + hw * ay};
    std::array<Eigen::Vector2d, 64> support;
    for (std::size_t k = 0; k < support.size(); ++k) {
      const double ang = 2.0 * pvcoat::kPi<double> * double(k) / double(support.size());
      const Eigen::Vector2d dir(std::cos(ang), std::sin(ang));
      std::size_t best = 0;
      for (std::size_t i = 1; i < rect.size(); ++i) {
        if (rect[i].dot(dir) > rect[best].dot(dir)) best = i;
      }
      support[k] = rect[best];
    }
    std::array<Eigen::Vector2d, 64> hull;
    ASSERT_EQ(pvcoat::geometry::convex_hull(support, hull), 4) << "rectangle " << c;
    for (int i = 0; i < 4; ++i) {
      const auto& p = hull[std::size_t(i)];
      const auto& q = hull[std::size_t((i + 1) % 4)];
      const auto& r = hull[std::size_t((i + 2) % 4)];
      EXPECT_GT((q - p).norm(), 0.3) << "rectangle " << c;
      EXPECT_GT((q - p).x() * (r - p).y() - (q - p).y() * (r - p).x(), 0.0) << "rectangle " << c;  // CCW
    }
  }
}

TEST(DiscPolygonOverlap, AnalyticDegenerateCases) {
  Poly sq;
  const std::array<V2, 4> unit = {V2(0, 0), V2(1, 0), V2(1, 1), V2(0, 1)};
  ASSERT_EQ(sq.assign(unit), Status::kOk);
  const double r = 0.25, disc = kPiD * r * r;
  // Rounding-level tolerance: every formula below is exact.
  const double tol = 1e-14;
  EXPECT_NEAR(overlap(sq, V2(0, 0), r), disc / 4, tol);          // centre on a vertex
  EXPECT_NEAR(overlap(sq, V2(0.5, 0), r), disc / 2, tol);        // centre on an edge
  EXPECT_NEAR(overlap(sq, V2(0.5, 0.5), r), disc, tol);          // disc inside
  EXPECT_NEAR(overlap(sq, V2(0.5, -0.25), r), 0.0, tol);         // tangent from outside
  EXPECT_NEAR(overlap(sq, V2(0.5, 0.25), r), disc, tol);         // tangent from inside
  EXPECT_NEAR(overlap(sq, V2(0.5, 0.5), 2.0), 1.0, tol);         // polygon inside the disc
  EXPECT_NEAR(overlap(sq, V2(0.5, 0.5), std::sqrt(0.5)), 1.0, tol);  // circumscribed: touches vertices
  EXPECT_NEAR(overlap(sq, V2(5, 5), r), 0.0, tol);               // far away
  EXPECT_NEAR(overlap(sq, V2(0.5, 0.1), r), disc - hand_segment(r, 0.1), tol);  // one chord
  EXPECT_NEAR(overlap(sq, V2(0.5, -0.1), r), hand_segment(r, 0.1), tol);        // centre outside
  // Inscribed disc: tangent to all four edges from inside.
  EXPECT_NEAR(overlap(sq, V2(0.5, 0.5), 0.5), kPiD * 0.25, tol);
  // Thin sliver (height 1e-6) inside a big disc: its own area.
  Poly sliver;
  const std::array<V2, 3> sl = {V2(0, 0), V2(1, 0), V2(0.5, 1e-6)};
  ASSERT_EQ(sliver.assign(sl), Status::kOk);
  EXPECT_NEAR(overlap(sliver, V2(0.5, 0), 10.0), 0.5e-6, 1e-18);
  // Sliver through a small disc: for |x - 0.5| <= 0.1 the tent 1e-6 (1 - 2|u|)
  // integrates to 1e-6 (0.2 - 0.02); the circle's curvature at a 1e-6 height
  // changes that by < 1e-6 * 1e-6 / 0.1.
  EXPECT_NEAR(overlap(sliver, V2(0.5, 0), 0.1), 0.18e-6, 1e-15);
}

TEST(DiscPolygonOverlap, BadInputGivesStatusAndLeavesOutput) {
  Poly sq, empty;
  const std::array<V2, 4> unit = {V2(0, 0), V2(1, 0), V2(1, 1), V2(0, 1)};
  ASSERT_EQ(sq.assign(unit), Status::kOk);
  double a = 42;
  using pvcoat::geometry::disc_polygon_overlap_area;
  EXPECT_EQ(disc_polygon_overlap_area(V2(0.5, 0.5), 0.0, sq, a), Status::kInvalidParameter);
  EXPECT_EQ(disc_polygon_overlap_area(V2(0.5, 0.5), -1.0, sq, a), Status::kInvalidParameter);
  EXPECT_EQ(disc_polygon_overlap_area(V2(0.5, 0.5), std::nan(""), sq, a), Status::kNonFinite);
  EXPECT_EQ(disc_polygon_overlap_area(V2(std::nan(""), 0.5), 0.1, sq, a), Status::kNonFinite);
  EXPECT_EQ(disc_polygon_overlap_area(V2(0.5, 0.5), 0.1, empty, a), Status::kNotInitialized);
  EXPECT_EQ(a, 42.0);
}

// ---------------------------------------------------------------------------
// Overlap vs independent integration on random and degenerate pairs

TEST(DiscPolygonOverlap, MatchesIndependentIntegrationOnRandomPairs) {
  SplitMix rng(20261213);
  int cases = 0;
  double worst_slice = 0;
  for (int k = 0; k < 1400; ++k) {
    const int nv = 3 + static_cast<int>(rng.next() % 8);
    const int kind = k % 7;
    const double aspect = kind == 6 ? 1e-3 : rng.uniform(0.2, 1.0);  // kind 6: slivers
    std::vector<V2> raw = random_convex(rng, nv, aspect);  // CCW
    if (k % 3 == 0) {
      // Duplicate and collinear vertices: a repeated vertex and an edge midpoint.
      raw.insert(raw.begin() + 1, raw[0]);
      raw.insert(raw.begin() + 3, 0.5 * (raw[2] + raw[3 % raw.size()]));
    }
    std::vector<V2> given = raw;
    if (k % 4 == 1) std::reverse(given.begin(), given.end());  // clockwise input
    Poly p;
    if (p.assign(given.data(), static_cast<int>(given.size())) != Status::kOk) continue;
    const std::vector<V2> v = vertices_of(p);
    const std::size_t m = v.size();
    V2 c = V2::Zero();
    double r = 1.0;
    const std::size_t e = rng.next() % m;
    const V2 a = v[e], b = v[(e + 1) % m];
    const V2 out_n = V2(b.y() - a.y(), a.x() - b.x()).normalized();
    switch (kind) {
      case 0:  // generic
        c = V2(rng.uniform(-3, 3), rng.uniform(-3, 3));
        r = rng.uniform(0.05, 2.5);
        break;
      case 1:  // centre on a vertex
        c = a;
        r = rng.uniform(0.05, 2.0);
        break;
      case 2:  // centre on an edge
        c = a + rng.uniform() * (b - a);
        r = rng.uniform(0.05, 2.0);
        break;
      case 3:  // tangent to an edge's line, outside or inside
        r = rng.uniform(0.05, 1.0);
        c = a + rng.uniform() * (b - a) + (rng.uniform() < 0.5 ? r : -r) * out_n;
        break;
      case 4:  // polygon inside the disc
        c = p.bounding_centre() + V2(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1));
        r = p.bounding_radius() + 0.2 + rng.uniform();
        break;
      case 5:  // small disc near the centre (usually inside)
        c = p.bounding_centre();
        r = rng.uniform(0.01, 0.3);
        break;
      default:  // slivers, disc across them
        c = a + rng.uniform() * (b - a) + V2(rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05));
        r = rng.uniform(0.05, 1.0);
        break;
    }
    const double exact = overlap(p, c, r);
    const double disc = kPiD * r * r;
    // 1) Slicing quadrature: analytic pieces -> agreement at 1e-10 of the disc
    //    area (observed ~1e-14; the margin covers near-tangent pieces).
    // The references integrate the raw loop (duplicates, midpoints and all),
    // so the cleaning is checked too.
    const double ref = slice_area(raw, c, r);
    worst_slice = std::max(worst_slice, std::abs(exact - ref) / disc);
    EXPECT_NEAR(exact, ref, 1e-10 * disc) << "case " << k << " kind " << kind;
    // 2) Rigorous grid bracket (64 x 64 cells), with 1e-12 for rounding.
    double lo, hi;
    grid_bracket(raw, c, r, 64, lo, hi);
    EXPECT_GE(exact, lo - 1e-12 * disc) << "case " << k;
    EXPECT_LE(exact, hi + 1e-12 * disc) << "case " << k;
    EXPECT_GE(exact, 0.0);
    // Rounding of a sum of terms bounded by the disc area: 1e-13 of it.
    EXPECT_LE(exact, std::min(disc, p.area()) + 1e-13 * disc);
    ++cases;
  }
  EXPECT_GE(cases, 1000);
  std::ostringstream os;
  os << std::scientific << worst_slice;
  RecordProperty("worst_relative_error_vs_slicing", os.str());
}

TEST(DiscPolygonOverlap, SymmetryAndInvariance) {
  SplitMix rng(7);
  for (int k = 0; k < 300; ++k) {
    std::vector<V2> v = random_convex(rng, 3 + static_cast<int>(rng.next() % 6), rng.uniform(0.3, 1));
    Poly p;
    if (p.assign(v.data(), static_cast<int>(v.size())) != Status::kOk) continue;
    const V2 c(rng.uniform(-2, 2), rng.uniform(-2, 2));
    const double r = rng.uniform(0.1, 2.0), disc = kPiD * r * r;
    const double a0 = overlap(p, c, r);
    // Rounding tolerance: each of <= 3 n terms carries ~1e-16 relative error.
    const double tol = 1e-13 * disc;
    // Mirror x -> -x (the mirrored loop is clockwise: the code must re-orient).
    std::vector<V2> mir = v;
    for (V2& q : mir) q.x() = -q.x();
    Poly pm;
    ASSERT_EQ(pm.assign(mir.data(), static_cast<int>(mir.size())), Status::kOk);
    EXPECT_NEAR(overlap(pm, V2(-c.x(), c.y()), r), a0, tol);
    // Reversed order and cyclic shift.
    std::vector<V2> rev(v.rbegin(), v.rend());
    Poly pr;
    ASSERT_EQ(pr.assign(rev.data(), static_cast<int>(rev.size())), Status::kOk);
    EXPECT_NEAR(overlap(pr, c, r), a0, tol);
    std::rotate(v.begin(), v.begin() + 1, v.end());
    Poly ps;
    ASSERT_EQ(ps.assign(v.data(), static_cast<int>(v.size())), Status::kOk);
    EXPECT_NEAR(overlap(ps, c, r), a0, tol);
    // Rigid motion of polygon and disc together.
    const double t = rng.uniform(0, 2 * kPiD);
    const V2 sh(rng.uniform(-5, 5), rng.uniform(-5, 5));
    auto move = [&](V2 q) -> V2 {
      return V2(std::cos(t) * q.x() - std::sin(t) * q.y(), std::sin(t) * q.x() + std::cos(t) * q.y()) + sh;
    };
    std::vector<V2> mv;
    for (const V2& q : v) mv.push_back(move(q));
    Poly pt;
    ASSERT_EQ(pt.assign(mv.data(), static_cast<int>(mv.size())), Status::kOk);
    EXPECT_NEAR(overlap(pt, move(c), r), a0, 1e-12 * disc);
  }
}

/// Clips a convex loop to the half-plane n . x <= d (Sutherland–Hodgman, one plane).
std::vector<V2> clip(const std::vector<V2>& v, V2 n, double d) {
  std::vector<V2> out;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const V2 a = v[i], b = v[(i + 1) % v.size()];
    const double sa = n.dot(a) - d, sb = n.dot(b) - d;
    if (sa <= 0) out.push_back(a);
    if ((sa < 0 && sb > 0) || (sa > 0 && sb < 0)) out.push_back(a + (sa / (sa - sb)) * (b - a));
  }
  return out;
}

TEST(DiscPolygonOverlap, TwoHalvesSumToTheWhole) {
  SplitMix rng(99);
  int tested = 0;
  for (int k = 0; k < 400; ++k) {
    std::vector<V2> v = random_convex(rng, 3 + static_cast<int>(rng.next() % 6), rng.uniform(0.3, 1));
    Poly whole;
    if (whole.assign(v.data(), static_cast<int>(v.size())) != Status::kOk) continue;
    const std::vector<V2> w = vertices_of(whole);
    // Cut through an interior point, or exactly through a vertex (k odd).
    const V2 through = (k % 2) ? w[0] : whole.bounding_centre();
    const double ang = rng.uniform(0, kPiD);
    const V2 n(std::cos(ang), std::sin(ang));
    const std::vector<V2> h1 = clip(w, n, n.dot(through)), h2 = clip(w, -n, -n.dot(through));
    Poly p1, p2;
    if (p1.assign(h1.data(), static_cast<int>(h1.size())) != Status::kOk) continue;
    if (p2.assign(h2.data(), static_cast<int>(h2.size())) != Status::kOk) continue;
    // Disc centre anywhere, also on the cut line.
    const V2 c = (k % 3 == 0) ? through : V2(rng.uniform(-2, 2), rng.uniform(-2, 2));
    const double r = rng.uniform(0.1, 2.0);
    EXPECT_NEAR(overlap(p1, c, r) + overlap(p2, c, r), overlap(whole, c, r), 1e-12 * kPiD * r * r);
    ++tested;
  }
  // A cut through a vertex that only touches the polygon leaves one empty half
  // (skipped); most cuts split it.
  EXPECT_GE(tested, 250);
}

// The paper's Fig. 4, exactly as drawn (TikZ coordinates): rectangle (1,0)-(5,3)
// rotated 15 deg about the origin, vehicle centre (0.1, 2), rotors at (+-0.8,
// +-0.8) with radius 0.4. The figure prints 0.0 / 1.0 / 0.78 / 0.0.
TEST(DiscPolygonOverlap, PaperFigure4Values) {
  const double t = 15.0 * kPiD / 180.0;
  auto rot = [&](V2 q) { return V2(std::cos(t) * q.x() - std::sin(t) * q.y(), std::sin(t) * q.x() + std::cos(t) * q.y()); };
  const std::array<V2, 4> rect = {rot(V2(1, 0)), rot(V2(5, 0)), rot(V2(5, 3)), rot(V2(1, 3))};
  ConvexPolygon<double, 4> p;
  ASSERT_EQ(p.assign(rect), Status::kOk);
  const V2 c(0.1, 2.0);
  const double r = 0.4;
  auto alpha = [&](V2 rotor) {
    double a = -1;
    EXPECT_EQ(pvcoat::geometry::disc_polygon_overlap_fraction(rotor, r, p, a), Status::kOk);
    return a;
  };
  const double a_ul = alpha(c + V2(-0.8, 0.8)), a_ur = alpha(c + V2(0.8, 0.8));
  const double a_ll = alpha(c + V2(-0.8, -0.8)), a_lr = alpha(c + V2(0.8, -0.8));
  EXPECT_EQ(a_ul, 0.0);
  EXPECT_EQ(a_ur, 1.0);
  EXPECT_EQ(a_ll, 0.0);
  // Hand geometry for the lower-right rotor: only the rectangle's left edge
  // (inward normal (cos 15, sin 15), through rot(1, 0)) crosses its disc, at
  // d = 0.9 cos 15 + 1.2 sin 15 - 1 inside; alpha = 1 - segment(d) / (pi r^2).
  const double d = 0.9 * std::cos(t) + 1.2 * std::sin(t) - 1.0;
  EXPECT_NEAR(a_lr, 1.0 - hand_segment(r, d) / (kPiD * r * r), 1e-14);
  EXPECT_NEAR(a_lr, 0.78, 0.005);  // the value printed in the figure (2 digits)
}

TEST(DiscPolygonOverlap, FloatAgreesWithDouble) {
  SplitMix rng(3);
  double worst = 0;
  for (int k = 0; k < 1000; ++k) {
    std::vector<V2> v = random_convex(rng, 3 + static_cast<int>(rng.next() % 6), rng.uniform(0.2, 1));
    Poly pd;
    ConvexPolygon<float, 16> pf;
    std::vector<Vector2<float>> vf;
    for (const V2& q : v) vf.push_back(q.cast<float>());
    if (pd.assign(v.data(), static_cast<int>(v.size())) != Status::kOk) continue;
    ASSERT_EQ(pf.assign(vf.data(), static_cast<int>(vf.size())), Status::kOk);
    const V2 c(rng.uniform(-2, 2), rng.uniform(-2, 2));
    const double r = rng.uniform(0.1, 2.0);
    float af = -1;
    ASSERT_EQ(pvcoat::geometry::disc_polygon_overlap_fraction(Vector2<float>(c.cast<float>()),
                                                              static_cast<float>(r), pf, af),
              Status::kOk);
    double ad = -1;
    ASSERT_EQ(pvcoat::geometry::disc_polygon_overlap_fraction(c, r, pd, ad), Status::kOk);
    worst = std::max(worst, std::abs(double(af) - ad));
    // Float inputs move vertices by ~6e-8 of their size (<= 3 here); alpha moves
    // by at most perimeter * shift / (pi r^2) ~ 1e-6 for r >= 0.1, plus float
    // rounding of a few atan2/sqrt terms (~1e-6): 2e-5 is a safe bound.
    EXPECT_NEAR(af, ad, 2e-5) << "case " << k;
  }
  std::ostringstream os;
  os << std::scientific << worst;
  RecordProperty("worst_float_double_alpha_diff", os.str());
}

TEST(DiscPolygonOverlap, DoesNotAllocate) {
  Poly p;
  const std::array<V2, 4> unit = {V2(0, 0), V2(1, 0), V2(1, 1), V2(0, 1)};
  ASSERT_EQ(p.assign(unit), Status::kOk);
  double sum = 0;
  const std::size_t n = pvcoat::testing::allocations_in([&] {
    for (int i = 0; i < 100; ++i) {
      double a = 0;
      (void)pvcoat::geometry::disc_polygon_overlap_area(V2(0.01 * i, 0.02 * i), 0.3, p, a);
      sum += a;
    }
    Poly q;
    (void)q.assign(unit);
  });
  EXPECT_EQ(n, 0u);
  EXPECT_GT(sum, 0.0);
}

// ---------------------------------------------------------------------------
// Plane fit and Panel

using Corners = std::array<Vector3<double>, 4>;

/// Panel tilted by `tilt` about x, rising along +y (the paper's E2 surface):
/// width w along x, slope length l along the surface.
Corners tilted_panel(double w, double l, double tilt, double z0 = 0.0) {
  const double cy = l * std::cos(tilt), cz = l * std::sin(tilt);
  return {Vector3<double>(-w / 2, 0, z0), Vector3<double>(w / 2, 0, z0),
          Vector3<double>(w / 2, cy, z0 + cz), Vector3<double>(-w / 2, cy, z0 + cz)};
}

TEST(Panel, AnyCornerOrderGivesTheSamePanel) {
  Corners c = tilted_panel(2.3, 1.1, 0.2);
  std::array<int, 4> idx = {0, 1, 2, 3};
  Panel<double> ref;
  ASSERT_EQ(ref.from_corners(c), Status::kOk);
  int perms = 0;
  do {
    Corners pc;
    for (std::size_t i = 0; i < 4; ++i) pc[i] = c[static_cast<std::size_t>(idx[i])];
    Panel<double> p;
    ASSERT_EQ(p.from_corners(pc), Status::kOk);
    EXPECT_NEAR(p.footprint().area(), 2.3 * 1.1 * std::cos(0.2), 1e-12);
    EXPECT_TRUE(pvcoat::testing::near(p.plane().normal_w, ref.plane().normal_w, 1e-12));
    ++perms;
  } while (std::next_permutation(idx.begin(), idx.end()));
  EXPECT_EQ(perms, 24);
}

TEST(Panel, NoisyNonPlanarCornersFitThePlane) {
  SplitMix rng(5);
  const double tilt = 12.4 * kPiD / 180.0;
  const Vector3<double> n_true(0, -std::sin(tilt), std::cos(tilt));
  for (int k = 0; k < 50; ++k) {
    Corners c = tilted_panel(2.3, 1.1, tilt);
    for (auto& q : c) q += Vector3<double>(rng.normal(), rng.normal(), rng.normal()) * 0.01;
    Panel<double> p;
    ASSERT_EQ(p.from_corners(c), Status::kOk);
    // 1 cm height noise on four corners: the least-squares slope across the
    // 1.1 m side has std sigma / sqrt(sum (y - y_mean)^2) = 0.01 / 1.1 = 0.52 deg
    // (0.25 deg along the 2.3 m side). 50 draws: a 4.5 sigma bound (2.4 deg) is
    // exceeded with probability < 50 * 7e-6; 1.5 deg (2.9 sigma) was not safe.
    EXPECT_LT(std::acos(std::min(1.0, p.plane().normal_w.dot(n_true))), 2.4 * kPiD / 180.0);
    EXPECT_GT(p.plane().normal_w.z(), 0.0);
    EXPECT_LT(p.fit_rms_m(), 0.03);
  }
}

TEST(Panel, TiltedPanelHeightsAndOverlapsMatchHandGeometry) {
  const double tilt = 12.4 * kPiD / 180.0, w = 2.3, l = 1.1, r = 0.1;
  Panel<double> p;
  ASSERT_EQ(p.from_corners(tilted_panel(w, l, tilt)), Status::kOk);
  EXPECT_NEAR(p.tilt_rad(), tilt, 1e-12);
  const double y_top = l * std::cos(tilt);  // projected upper edge
  pvcoat::geometry::RotorView<double> v;
  // Interior rotor: h = z - y tan(tilt), alpha = 1.
  ASSERT_EQ(p.rotor_view(Vector3<double>(0.3, 0.4, 0.5), r, v), Status::kOk);
  EXPECT_NEAR(v.h_m, 0.5 - 0.4 * std::tan(tilt), 1e-12);
  EXPECT_EQ(v.alpha, 1.0);
  EXPECT_TRUE(v.above);
  EXPECT_NEAR(v.point_below_w.z(), 0.4 * std::tan(tilt), 1e-12);
  // 4 cm inside the upper edge (seen from above): one chord at d = 0.04.
  const double z = 0.6;
  ASSERT_EQ(p.rotor_view(Vector3<double>(0.0, y_top - 0.04, z), r, v), Status::kOk);
  EXPECT_NEAR(v.alpha, 1.0 - hand_segment(r, 0.04) / (kPiD * r * r), 1e-12);
  EXPECT_NEAR(v.h_m, z - (y_top - 0.04) * std::tan(tilt), 1e-12);
  // 3 cm beyond the lower edge: a cap at d = 0.03 overlaps.
  ASSERT_EQ(p.rotor_view(Vector3<double>(0.0, -0.03, 0.3), r, v), Status::kOk);
  EXPECT_NEAR(v.alpha, hand_segment(r, 0.03) / (kPiD * r * r), 1e-12);
  // Near the upper-right corner, corner inside the disc: inclusion–exclusion
  // with the corner region beyond both edges, integrated by hand:
  //   A_c = ∫_a^{x1} (sqrt(r^2 - x^2) - b) dx, x1 = sqrt(r^2 - b^2),
  //   ∫ sqrt(r^2 - x^2) dx = (x sqrt(r^2 - x^2) + r^2 asin(x / r)) / 2.
  const double a = 0.03, b = 0.05;  // distances to the right and upper edges
  auto F = [&](double x) { return 0.5 * (x * std::sqrt(r * r - x * x) + r * r * std::asin(x / r)); };
  const double x1 = std::sqrt(r * r - b * b);
  const double corner = F(x1) - F(a) - b * (x1 - a);
  const double inside = kPiD * r * r - hand_segment(r, a) - hand_segment(r, b) + corner;
  ASSERT_EQ(p.rotor_view(Vector3<double>(w / 2 - a, y_top - b, 0.8), r, v), Status::kOk);
  EXPECT_NEAR(v.alpha, inside / (kPiD * r * r), 1e-12);
  // Under the plane: no overlap counted.
  ASSERT_EQ(p.rotor_view(Vector3<double>(0.0, 0.5, 0.0), r, v), Status::kOk);
  EXPECT_LT(v.h_m, 0.0);
  EXPECT_EQ(v.alpha, 0.0);
  EXPECT_FALSE(v.above);
}

TEST(Panel, FromCentreBuildsTheSurveyedRectangle) {
  // Independent description of the same rectangle: its area (footprint seen
  // from above = width x length cos tilt), its tilt, the corners' mean, the
  // level edge's heading and the up-slope direction of the normal.
  const double tilt = 12.4 * kPiD / 180.0, yaw = 0.7;
  const V3 c(3.0, -1.0, 0.8);
  Panel<double> p;
  ASSERT_EQ(p.from_centre(c, 1.1, 2.3, tilt, yaw), Status::kOk);
  EXPECT_NEAR(p.tilt_rad(), tilt, 1e-12);
  EXPECT_NEAR(p.footprint().area(), 1.1 * 2.3 * std::cos(tilt), 1e-12);
  V3 mean = V3::Zero();
  for (const V3& k : p.corners_w()) mean += 0.25 * k;
  EXPECT_LT((mean - c).norm(), 1e-12);
  // The normal leans away from the rising side: its horizontal part points
  // down-slope, i.e. along -(-sin yaw, cos yaw).
  const V3 n = p.plane().normal_w;
  EXPECT_NEAR(n.x(), std::sin(tilt) * std::sin(yaw), 1e-12);
  EXPECT_NEAR(n.y(), -std::sin(tilt) * std::cos(yaw), 1e-12);
  // Two of the edges are level and 1.1 m long, along the heading.
  int level = 0;
  for (std::size_t i = 0; i < 4; ++i) {
    const V3 e = p.corners_w()[(i + 1) % 4] - p.corners_w()[i];
    if (std::abs(e.z()) < 1e-12) {
      ++level;
      EXPECT_NEAR(e.norm(), 1.1, 1e-12);
      EXPECT_NEAR(std::abs(e.normalized().dot(V3(std::cos(yaw), std::sin(yaw), 0.0))), 1.0, 1e-12);
    }
  }
  EXPECT_EQ(level, 2);
  // Bad sizes and angles change nothing.
  const auto before = p.corners_w();
  EXPECT_EQ(p.from_centre(c, 0.0, 2.3, tilt), Status::kInvalidParameter);
  EXPECT_EQ(p.from_centre(c, 1.1, -2.3, tilt), Status::kInvalidParameter);
  EXPECT_EQ(p.from_centre(c, 1.1, 2.3, 0.5 * kPiD), Status::kInvalidParameter);
  EXPECT_EQ(p.from_centre(c, 1.1, 2.3, -0.1), Status::kInvalidParameter);
  EXPECT_EQ(p.from_centre(c, 1.1, 2.3, tilt, std::nan("")), Status::kNonFinite);
  EXPECT_EQ(p.from_centre(V3(0.0, std::numeric_limits<double>::infinity(), 0.0), 1.1, 2.3, tilt), Status::kNonFinite);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(p.corners_w()[i], before[i]);
}

// Moving a panel up by dz is a panel fitted to its corners moved up by dz
// (an independent computation through the plane fit), and every point's
// height above it drops by dz.
TEST(Panel, TranslatedUpIsTheRefitOfTheMovedCorners) {
  Panel<double> p;
  ASSERT_EQ(p.from_centre(V3(3.0, -1.0, 0.8), 1.1, 2.3, 12.4 * kPiD / 180.0, 0.7), Status::kOk);
  for (double dz : {0.08, -0.03, 0.0}) {
    Panel<double> moved, refit;
    ASSERT_EQ(p.translated_up(dz, moved), Status::kOk);
    std::array<V3, 4> k = p.corners_w();
    for (V3& c : k) c.z() += dz;
    ASSERT_EQ(refit.from_corners(k), Status::kOk);
    EXPECT_LT((moved.plane().normal_w - refit.plane().normal_w).norm(), 1e-12);
    EXPECT_NEAR(moved.plane().offset_m, refit.plane().offset_m, 1e-12);
    for (std::size_t i = 0; i < 4; ++i) EXPECT_LT((moved.corners_w()[i] - refit.corners_w()[i]).norm(), 1e-12);
    const V3 q(3.2, -0.9, 1.3);
    EXPECT_NEAR(moved.height_above_m(q), p.height_above_m(q) - dz, 1e-12);
  }
  Panel<double> out, empty;
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(empty.translated_up(0.1, out), Status::kNotInitialized);
  EXPECT_EQ(p.translated_up(std::nan(""), out), Status::kNonFinite);
  EXPECT_EQ(p.translated_up(inf, out), Status::kNonFinite);
  EXPECT_EQ(p.translated_up(2e6, out), Status::kOutOfRange);
  EXPECT_FALSE(out.valid());  // unchanged by the refusals
}

TEST(Panel, TranslatedIsTheRefitOfTheMovedCorners) {
  Panel<double> p;
  ASSERT_EQ(p.from_centre(V3(3.0, -1.0, 0.8), 1.1, 2.3, 12.4 * kPiD / 180.0, 0.7), Status::kOk);
  for (const V3& d : {V3(0.06, -0.02, 0.01), V3(-0.3, 0.4, 0.0), V3(0.0, 0.0, -0.05)}) {
    Panel<double> moved, refit;
    ASSERT_EQ(p.translated(d, moved), Status::kOk);
    std::array<V3, 4> k = p.corners_w();
    for (V3& c : k) c += d;
    ASSERT_EQ(refit.from_corners(k), Status::kOk);
    EXPECT_LT((moved.plane().normal_w - refit.plane().normal_w).norm(), 1e-12);
    EXPECT_NEAR(moved.plane().offset_m, refit.plane().offset_m, 1e-12);
    // The refit may start its corners elsewhere: each moved corner is one of them.
    for (const V3& c : moved.corners_w()) {
      double best = 1e9;
      for (const V3& r : refit.corners_w()) best = std::min(best, (c - r).norm());
      EXPECT_LT(best, 1e-12);
    }
    // The footprint moved with the corners: a point moved with them is as
    // far inside as before.
    const Eigen::Vector2d q(3.1, -0.7);
    EXPECT_NEAR(moved.footprint().max_edge_distance(q + d.head<2>()), p.footprint().max_edge_distance(q), 1e-12);
    const V3 q3(3.2, -0.9, 1.3);
    EXPECT_NEAR(moved.height_above_m(q3 + d), p.height_above_m(q3), 1e-12);
  }
  Panel<double> out, empty;
  EXPECT_EQ(empty.translated(V3(0.1, 0, 0), out), Status::kNotInitialized);
  EXPECT_EQ(p.translated(V3(std::nan(""), 0, 0), out), Status::kNonFinite);
  EXPECT_EQ(p.translated(V3(0, 2e6, 0), out), Status::kOutOfRange);
  EXPECT_FALSE(out.valid());  // unchanged by the refusals
}

TEST(Panel, BadInputGivesStatusAndLeavesPanel) {
  Panel<double> p;
  pvcoat::geometry::RotorView<double> v;
  EXPECT_EQ(p.rotor_view(Vector3<double>(0, 0, 1), 0.1, v), Status::kNotInitialized);
  ASSERT_EQ(p.from_corners(tilted_panel(2.3, 1.1, 0.0)), Status::kOk);
  const Vector3<double> n0 = p.plane().normal_w;
  Corners c = tilted_panel(1.0, 1.0, 0.3);
  c[2].x() = std::nan("");
  EXPECT_EQ(p.from_corners(c), Status::kNonFinite);
  Corners line = {Vector3<double>(0, 0, 0), Vector3<double>(1, 0, 0), Vector3<double>(2, 0, 0),
                  Vector3<double>(3, 0, 0)};
  EXPECT_EQ(p.from_corners(line), Status::kDegenerate);
  Corners wall = {Vector3<double>(0, 0, 0), Vector3<double>(1, 0, 0), Vector3<double>(1, 0, 1),
                  Vector3<double>(0, 0, 1)};
  EXPECT_EQ(p.from_corners(wall), Status::kDegenerate);
  Corners dart = {Vector3<double>(0, 0, 0), Vector3<double>(2, 0, 0), Vector3<double>(0, 2, 0),
                  Vector3<double>(0.5, 0.5, 0)};  // a corner inside the other three
  EXPECT_EQ(p.from_corners(dart), Status::kDegenerate);
  Corners bent = tilted_panel(1.0, 1.0, 0.0);
  bent[0].z() = 0.4;  // 40 cm out of plane: not one panel
  EXPECT_EQ(p.from_corners(bent), Status::kOutOfRange);
  EXPECT_TRUE(pvcoat::testing::near(p.plane().normal_w, n0, 0.0));
  EXPECT_NEAR(p.footprint().area(), 2.3 * 1.1, 1e-12);
  v.alpha = 0.25;
  EXPECT_EQ(p.rotor_view(Vector3<double>(0, 0, std::nan("")), 0.1, v), Status::kNonFinite);
  EXPECT_EQ(p.rotor_view(Vector3<double>(0, 0.5, 1), 0.0, v), Status::kInvalidParameter);
  EXPECT_EQ(v.alpha, 0.25);
}

TEST(Panel, FloatAgreesWithDouble) {
  const double tilt = 12.4 * kPiD / 180.0;
  Corners cd = tilted_panel(2.3, 1.1, tilt, 0.3);
  std::array<Vector3<float>, 4> cf;
  for (std::size_t i = 0; i < 4; ++i) cf[i] = cd[i].cast<float>();
  Panel<double> pd;
  Panel<float> pf;
  ASSERT_EQ(pd.from_corners(cd), Status::kOk);
  ASSERT_EQ(pf.from_corners(cf), Status::kOk);
  SplitMix rng(11);
  for (int k = 0; k < 200; ++k) {
    const Vector3<double> q(rng.uniform(-1.4, 1.4), rng.uniform(-0.2, 1.3), rng.uniform(0.4, 1.0));
    pvcoat::geometry::RotorView<double> vd;
    pvcoat::geometry::RotorView<float> vf;
    ASSERT_EQ(pd.rotor_view(q, 0.1, vd), Status::kOk);
    ASSERT_EQ(pf.rotor_view(q.cast<float>(), 0.1f, vf), Status::kOk);
    // Float plane fit: normal to ~1e-6, heights < 1 m -> ~1e-6 m; alpha as above.
    EXPECT_NEAR(vf.h_m, vd.h_m, 1e-5);
    EXPECT_NEAR(vf.alpha, vd.alpha, 5e-5);
  }
}

// ---------------------------------------------------------------------------
// PanelArray

TEST(PanelArray, TwoCoplanarHalvesEqualTheWholePanel) {
  const double tilt = 0.2, w = 2.3, l = 1.1;
  Corners whole = tilted_panel(w, l, tilt);
  Corners left = whole, right = whole;
  left[1].x() = left[2].x() = 0.0;
  right[0].x() = right[3].x() = 0.0;
  PanelArray<double, 4> one, two;
  ASSERT_EQ(one.add_from_corners(whole), Status::kOk);
  ASSERT_EQ(two.add_from_corners(left), Status::kOk);
  ASSERT_EQ(two.add_from_corners(right), Status::kOk);
  SplitMix rng(13);
  for (int k = 0; k < 300; ++k) {
    // Rotors near the cut line x = 0 (split between the halves) and elsewhere.
    const Vector3<double> q(rng.uniform(-0.2, 0.2) + (k % 4 == 0 ? rng.uniform(-1.3, 1.3) : 0.0),
                            rng.uniform(-0.15, 1.2), rng.uniform(0.3, 0.9));
    pvcoat::geometry::RotorView<double> a, b;
    ASSERT_EQ(one.rotor_view(q, 0.1, a), Status::kOk);
    ASSERT_EQ(two.rotor_view(q, 0.1, b), Status::kOk);
    EXPECT_NEAR(a.alpha, b.alpha, 1e-12);
    if (a.alpha > 0) {
      EXPECT_NEAR(a.h_m, b.h_m, 1e-12);
    }
  }
}

TEST(PanelArray, GapAndStepCombinationMatchesHandValues) {
  const double r = 0.1, g = 0.06;  // 6 cm gap between two flat panels at x = 0
  Corners a = {Vector3<double>(-2.0, 0, 0), Vector3<double>(-g / 2, 0, 0),
               Vector3<double>(-g / 2, 1, 0), Vector3<double>(-2.0, 1, 0)};
  Corners b = {Vector3<double>(g / 2, 0, 0.1), Vector3<double>(2.0, 0, 0.1),
               Vector3<double>(2.0, 1, 0.1), Vector3<double>(g / 2, 1, 0.1)};  // 10 cm higher
  PanelArray<double, 2> arr;
  ASSERT_EQ(arr.add_from_corners(a), Status::kOk);
  ASSERT_EQ(arr.add_from_corners(b), Status::kOk);
  pvcoat::geometry::RotorView<double> v;
  const double z = 0.35;
  ASSERT_EQ(arr.rotor_view(Vector3<double>(0, 0.5, z), r, v), Status::kOk);
  // Each side overlaps one cap at d = g/2; the combined h obeys
  // alpha / h^2 = a1 / h1^2 + a2 / h2^2 (panel_array.hpp).
  const double cap = hand_segment(r, g / 2) / (kPiD * r * r);
  EXPECT_NEAR(v.alpha, 2 * cap, 1e-12);
  const double h1 = z, h2 = z - 0.1;
  EXPECT_NEAR(v.h_m, std::sqrt(2 * cap / (cap / (h1 * h1) + cap / (h2 * h2))), 1e-12);
  EXPECT_TRUE(v.above);
  // Over neither panel.
  ASSERT_EQ(arr.rotor_view(Vector3<double>(0, 3, z), r, v), Status::kOk);
  EXPECT_FALSE(v.above);
  EXPECT_EQ(v.alpha, 0.0);
  // Capacity and invalid panels.
  EXPECT_EQ(arr.add_from_corners(a), Status::kCapacityFull);
  EXPECT_EQ(arr.add(Panel<double>{}), Status::kNotInitialized);
  EXPECT_EQ(arr.set(5, arr.panel(0)), Status::kOutOfRange);
  EXPECT_EQ(arr.panel_count(), 2);
  PanelArray<double, 2> empty;
  EXPECT_EQ(empty.rotor_view(Vector3<double>(0, 0, 1), r, v), Status::kNotInitialized);
}

TEST(PanelArray, QueriesDoNotAllocate) {
  PanelArray<double, 4> arr;
  for (int k = 0; k < 4; ++k) {
    Corners c = tilted_panel(1.0, 1.1, 0.2);
    for (auto& q : c) q.x() += 1.05 * k;
    ASSERT_EQ(arr.add_from_corners(c), Status::kOk);
  }
  double sum = 0;
  const std::size_t n = pvcoat::testing::allocations_in([&] {
    for (int i = 0; i < 100; ++i) {
      pvcoat::geometry::RotorView<double> v;
      (void)arr.rotor_view(Vector3<double>(0.04 * i, 0.5, 0.6), 0.1, v);
      sum += v.alpha;
    }
    Panel<double> p;
    (void)p.from_corners(tilted_panel(1.0, 1.0, 0.1));
  });
  EXPECT_EQ(n, 0u);
  EXPECT_GT(sum, 0.0);
}

// ---------------------------------------------------------------------------
// Issue 20, items 10-11: inputs whose squares leave the floating-point range,
// and float accuracy relative to the disc.

TEST(DiscPolygonOverlap, RadiiWhoseSquareLeavesTheRangeAreOutOfRange) {
  Poly sq;
  const std::array<V2, 4> unit = {V2(0, 0), V2(1, 0), V2(1, 1), V2(0, 1)};
  ASSERT_EQ(sq.assign(unit), Status::kOk);
  using pvcoat::geometry::disc_polygon_overlap_fraction;
  double alpha = 42;
  // r^2 underflowed to 0 (alpha = 0 / 0) or overflowed to inf (inf / inf).
  for (const double r : {1e-200, 1e-5, 1e5, 1e200}) {
    EXPECT_EQ(disc_polygon_overlap_fraction(V2(0.5, 0.5), r, sq, alpha), Status::kOutOfRange) << r;
    EXPECT_EQ(alpha, 42.0);
  }
  // A centre whose distances to the vertices overflow when squared.
  EXPECT_EQ(disc_polygon_overlap_fraction(V2(1e300, -1e300), 0.1, sq, alpha), Status::kOutOfRange);
  EXPECT_EQ(alpha, 42.0);
  // The ends of the range: a disc far inside (alpha 1) and the unit square
  // inside a huge disc (alpha = 1 / (pi r^2)).
  ASSERT_EQ(disc_polygon_overlap_fraction(V2(0.5, 0.5), 1e-4, sq, alpha), Status::kOk);
  EXPECT_EQ(alpha, 1.0);
  ASSERT_EQ(disc_polygon_overlap_fraction(V2(0.5, 0.5), 1e4, sq, alpha), Status::kOk);
  EXPECT_NEAR(alpha, 1.0 / (kPiD * 1e8), 1e-14 / (kPiD * 1e8));
  // Float: r = 1e-30 squared is 0 in float.
  ConvexPolygon<float, 8> sf;
  const std::array<Vector2<float>, 4> uf = {Vector2<float>(0, 0), Vector2<float>(1, 0),
                                            Vector2<float>(1, 1), Vector2<float>(0, 1)};
  ASSERT_EQ(sf.assign(uf), Status::kOk);
  float af = 42.f;
  EXPECT_EQ(disc_polygon_overlap_fraction(Vector2<float>(0.5f, 0.5f), 1e-30f, sf, af),
            Status::kOutOfRange);
  EXPECT_EQ(af, 42.f);
}

TEST(ConvexPolygon, CoordinatesBeyondTheRangeAreRejectedAndThePolygonKept) {
  ConvexPolygon<float, 8> p;
  const std::array<Vector2<float>, 3> ok = {Vector2<float>(0, 0), Vector2<float>(2, 0),
                                            Vector2<float>(0, 1)};
  ASSERT_EQ(p.assign(ok), Status::kOk);
  // 2e20 m: |e|^2 = 4e40 is inf in float, so the normals were 0 and the area inf.
  const std::array<Vector2<float>, 3> huge = {Vector2<float>(0, 0), Vector2<float>(2e20f, 0),
                                              Vector2<float>(0, 2e20f)};
  EXPECT_EQ(p.assign(huge), Status::kOutOfRange);
  // A sub-micron polygon: its squared edge lengths underflow in float.
  const std::array<Vector2<float>, 3> tiny = {Vector2<float>(0, 0), Vector2<float>(1e-25f, 0),
                                              Vector2<float>(0, 1e-25f)};
  EXPECT_EQ(p.assign(tiny), Status::kDegenerate);
  EXPECT_EQ(p.size(), 3);
  EXPECT_EQ(p.area(), 1.0f);
  // The largest accepted polygon keeps unit normals and its exact area.
  const std::array<Vector2<float>, 3> big = {Vector2<float>(-1e6f, -1e6f), Vector2<float>(1e6f, -1e6f),
                                             Vector2<float>(-1e6f, 1e6f)};
  ASSERT_EQ(p.assign(big), Status::kOk);
  EXPECT_FLOAT_EQ(p.area(), 2e12f);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(double(p.edge_normal(i).norm()), 1.0, 1e-6);
}

TEST(Panel, RotorViewRejectsRadiiAndPositionsOutsideTheRange) {
  Panel<float> pf;
  std::array<Vector3<float>, 4> c = {Vector3<float>(0, 0, 0), Vector3<float>(2.3f, 0, 0),
                                     Vector3<float>(2.3f, 1.1f, 0), Vector3<float>(0, 1.1f, 0)};
  ASSERT_EQ(pf.from_corners(c), Status::kOk);
  pvcoat::geometry::RotorView<float> v;
  v.alpha = 42.f;
  // r = 1e-30 over the panel: alpha was 0 / 0.
  EXPECT_EQ(pf.rotor_view(Vector3<float>(1, 0.5f, 0.3f), 1e-30f, v), Status::kOutOfRange);
  EXPECT_EQ(pf.rotor_view(Vector3<float>(1, 0.5f, 3e38f), 0.1f, v), Status::kOutOfRange);
  EXPECT_EQ(v.alpha, 42.f);
  ASSERT_EQ(pf.rotor_view(Vector3<float>(1, 0.5f, 0.3f), 0.1f, v), Status::kOk);
  EXPECT_EQ(v.alpha, 1.f);
  EXPECT_NEAR(double(v.h_m), 0.3, 1e-6);
}

/// Area of disc(c, r) in the quadrant x > 0, y > 0, by the midpoint rule over
/// x of the covered chord length (independent of the edge decomposition).
double disc_in_quadrant(const V2& c, double r) {
  const int n = 400000;
  const double x0 = std::max(0.0, c.x() - r), x1 = c.x() + r;
  if (!(x1 > x0)) return 0.0;
  const double h = (x1 - x0) / n;
  double sum = 0;
  for (int i = 0; i < n; ++i) {
    const double x = x0 + (i + 0.5) * h;
    const double half = std::sqrt(std::max(0.0, r * r - (x - c.x()) * (x - c.x())));
    sum += std::max(0.0, c.y() + half - std::max(0.0, c.y() - half));
  }
  return sum * h;
}

TEST(DiscPolygonOverlap, FloatSmallDiscAtTheCornerOfALargeTriangleIsAccurate) {
  // A 1 mm disc at the right-angle corner of a 6 m triangle: only the corner's
  // quadrant matters. B^2 - A C of the edges to the far vertices lost
  // eps (6 m / 1 mm)^2 of pi r^2 in float: alpha was off by up to 0.44.
  ConvexPolygon<float, 8> tri;
  const std::array<Vector2<float>, 3> t = {Vector2<float>(0, 0), Vector2<float>(6, 0),
                                           Vector2<float>(0, 6)};
  ASSERT_EQ(tri.assign(t), Status::kOk);
  const float r = 1e-3f;
  const Vector2<float> centres[] = {Vector2<float>(7.4073243e-05f, 3.97310941e-4f),
                                    Vector2<float>(-8e-4f, -8e-4f),  // outside: 0
                                    Vector2<float>(-7.1e-4f, -7.1e-4f),
                                    Vector2<float>(0, 0),            // on the apex: a quarter
                                    Vector2<float>(5e-4f, -3e-4f), Vector2<float>(-2e-4f, 9e-4f)};
  for (const Vector2<float>& c : centres) {
    float alpha = -1.f;
    ASSERT_EQ(pvcoat::geometry::disc_polygon_overlap_fraction(c, r, tri, alpha), Status::kOk);
    const double rd = double(r);
    const double ref = disc_in_quadrant(V2(double(c.x()), double(c.y())), rd) / (kPiD * rd * rd);
    EXPECT_NEAR(double(alpha), ref, 2e-5) << c.transpose();
  }
}

TEST(Panel, FloatOverlapIsAccurateFarFromTheOrigin) {
  // The paper's 2.3 x 1.1 m panel, yawed 0.3 rad, 100 m from the origin; a
  // 0.1 m rotor disc crossing its first edge only. Reference: the circular
  // segment formula in double at the centre's distance to that edge line,
  // computed in double from the float inputs (exactly representable), so only
  // the overlap's float arithmetic is measured. n . c - o lost eps 100 m.
  const double cy = std::cos(0.3), sy = std::sin(0.3), X0 = 70.7, Y0 = 70.7;
  auto at = [&](double u, double v) {
    return Vector2<float>(float(X0 + cy * u - sy * v), float(Y0 + sy * u + cy * v));
  };
  const std::array<Vector2<float>, 4> c = {at(0, 0), at(2.3, 0), at(2.3, 1.1), at(0, 1.1)};
  ConvexPolygon<float, 8> pf;
  ASSERT_EQ(pf.assign(c), Status::kOk);
  const V2 v0 = c[0].cast<double>(), e = (c[1].cast<double>() - v0).normalized();
  const float r = 0.1f;
  double worst = 0;
  for (int i = 0; i <= 20; ++i) {
    for (int k = 0; k <= 40; ++k) {
      const Vector2<float> centre = at(0.3 + 0.07 * i, -0.095 + 0.00475 * k);
      float alpha = -1.f;
      ASSERT_EQ(pvcoat::geometry::disc_polygon_overlap_fraction(centre, r, pf, alpha), Status::kOk);
      const V2 q = centre.cast<double>() - v0;
      const double d = e.x() * q.y() - e.y() * q.x();  // distance inside the edge line
      const double rd = double(r);
      const double ref = 1.0 - hand_segment(rd, d) / (kPiD * rd * rd);
      worst = std::max(worst, std::abs(double(alpha) - ref));
    }
  }
  EXPECT_LT(worst, 5e-6);
}


// ---------------------------------------------------------------------------
// Issue 19 (fuzz_geometry): PanelArray::rotor_view at the edges of the ranges.

TEST(PanelArray, RotorJustAboveThePanelKeepsAPositiveHeight) {
  // A rotor 1e-25 m above a level panel, over its middle: the disc lies inside
  // the footprint (alpha = 1) and one panel's combined h is that panel's own h
  // (alpha / h^2 = a_1 / h_1^2 with alpha = a_1). a / (h h) overflowed to inf in
  // float and the view said `above` with h = 0.
  Panel<float> pf;
  ASSERT_EQ(pf.from_centre(Vector3<float>(0, 0, 0), 2.3f, 1.1f, 0.f), Status::kOk);
  PanelArray<float, 2> arr;
  ASSERT_EQ(arr.add(pf), Status::kOk);
  pvcoat::geometry::RotorView<float> v;
  ASSERT_EQ(arr.rotor_view(Vector3<float>(0.1f, 0.1f, 1e-25f), 0.1f, v), Status::kOk);
  EXPECT_TRUE(v.above);
  EXPECT_EQ(v.alpha, 1.f);
  EXPECT_GT(v.h_m, 0.f);
  EXPECT_NEAR(double(v.h_m) / 1e-25, 1.0, 1e-5);
  // Two panels, one 1e-200 m and one 1 m below a double rotor: 1 / h^2 =
  // (a_1 / h_1^2 + a_2 / h_2^2) / (a_1 + a_2) is dominated by the nearer panel,
  // so h = h_1 sqrt(2) for equal overlaps (to 1e-200 relative).
  Panel<double> low, high;
  ASSERT_EQ(low.from_centre(Vector3<double>(0, 0, 0), 2.0, 1.0, 0.0), Status::kOk);
  ASSERT_EQ(high.from_centre(Vector3<double>(0, 0, -1.0), 2.0, 1.0, 0.0), Status::kOk);
  PanelArray<double, 2> two;
  ASSERT_EQ(two.add(low), Status::kOk);
  ASSERT_EQ(two.add(high), Status::kOk);
  pvcoat::geometry::RotorView<double> w;
  ASSERT_EQ(two.rotor_view(Vector3<double>(0.0, 0.0, 1e-200), 0.1, w), Status::kOk);
  EXPECT_EQ(w.alpha, 1.0);  // 1 + 1, capped
  EXPECT_NEAR(w.h_m / 1e-200, std::sqrt(2.0), 1e-12);
}

TEST(PanelArray, RotorViewRejectsRadiiAndPositionsOutsideThePanelsRange) {
  // The same ranges as Panel::rotor_view: r = 1e-30 m squared underflows in
  // float and a disc over the panel's middle got alpha 0; a rotor at 3e38 m
  // had an infinite height.
  Panel<float> pf;
  ASSERT_EQ(pf.from_centre(Vector3<float>(0, 0, 0), 2.3f, 1.1f, 0.f), Status::kOk);
  PanelArray<float, 2> arr;
  ASSERT_EQ(arr.add(pf), Status::kOk);
  pvcoat::geometry::RotorView<float> v, single;
  v.alpha = 42.f;
  const Vector3<float> over(0.1f, 0.1f, 0.3f);
  EXPECT_EQ(arr.rotor_view(over, 1e-30f, v), Status::kOutOfRange);
  EXPECT_EQ(arr.rotor_view(over, 1e30f, v), Status::kOutOfRange);
  EXPECT_EQ(arr.rotor_view(Vector3<float>(3e38f, 3e38f, 3e38f), 0.1f, v), Status::kOutOfRange);
  EXPECT_EQ(v.alpha, 42.f);
  // Inside the range the array of one panel is that panel.
  ASSERT_EQ(arr.rotor_view(over, 1e-4f, v), Status::kOk);
  ASSERT_EQ(pf.rotor_view(over, 1e-4f, single), Status::kOk);
  EXPECT_EQ(v.alpha, 1.f);
  EXPECT_EQ(v.alpha, single.alpha);
  EXPECT_NEAR(double(v.h_m), double(single.h_m), 1e-7);
}


TEST(DiscPolygonOverlap, FloatDiscNearAVeryLongEdgeIsAccurate) {
  // A float right triangle with legs of 2 m and 100 km, turned by 0.5 rad, and
  // 0.1 m discs around its right-angle corner (both leg lines cross the disc:
  // the general path). Reference: the disc's area in the corner's quadrant by
  // direct integration, in the triangle's own axes (the hypotenuse is > 1.9 m
  // away). From the far vertex, cross(a, d) lost eps 1e10 m^2 and alpha 2e-2.
  const double cr = std::cos(0.5), sr = std::sin(0.5), L = 1e5;
  auto at = [&](double u, double v) {
    return Vector2<float>(float(cr * u - sr * v), float(sr * u + cr * v));
  };
  const std::array<Vector2<float>, 3> t = {at(0, 0), at(2, 0), at(0, L)};
  ConvexPolygon<float, 4> pf;
  ASSERT_EQ(pf.assign(t), Status::kOk);
  const double r = 0.1;
  double worst = 0;
  for (int i = 0; i < 25; ++i) {
    const Vector2<float> c = at(0.004 * i - 0.02, 0.006 * i - 0.05);
    float alpha = -1.f;
    ASSERT_EQ(pvcoat::geometry::disc_polygon_overlap_fraction(c, float(r), pf, alpha), Status::kOk);
    const V2 cd = c.cast<double>();
    const V2 c_uv(cr * cd.x() + sr * cd.y(), -sr * cd.x() + cr * cd.y());
    worst = std::max(worst, std::abs(double(alpha) - disc_in_quadrant(c_uv, r) / (kPiD * r * r)));
  }
  EXPECT_LT(worst, 1e-5);
}

}  // namespace
