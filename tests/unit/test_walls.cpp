// Wall geometry (kernels/walls/prism.hpp, builders.hpp) against analytic answers.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <vector>

#include "kernels/walls/builders.hpp"
#include "kernels/walls/prism.hpp"

namespace spreadsim::walls {
namespace {

constexpr double kPi = std::numbers::pi;

bool finite(const Contact& k) {
  return std::isfinite(k.point_m.x) && std::isfinite(k.point_m.z) && std::isfinite(k.normal.x) &&
         std::isfinite(k.normal.z) && std::isfinite(k.gap_m);
}

double angle_between(XZ a, XZ b) { return std::atan2(a.x * b.z - a.z * b.x, dot(a, b)); }

TEST(Segment, ClosestPointFaceAndEnds) {
  const XZ a{0.0, 0.0}, b{2.0, 0.0};
  SegmentPoint p = closest_on_segment(a, b, {0.5, 3.0});
  EXPECT_DOUBLE_EQ(p.point.x, 0.5);
  EXPECT_DOUBLE_EQ(p.point.z, 0.0);
  EXPECT_DOUBLE_EQ(p.t, 0.25);
  p = closest_on_segment(a, b, {-1.0, 1.0});
  EXPECT_EQ(p.t, 0.0);
  EXPECT_EQ(p.point.x, 0.0);
  p = closest_on_segment(a, b, {5.0, -1.0});
  EXPECT_EQ(p.t, 1.0);
  EXPECT_EQ(p.point.x, 2.0);
}

// Blade 2 mm x 5 mm, origin at the front-bottom edge; segments: 0 bottom, 1 front, 2 top, 3 back.
class BladeTest : public ::testing::Test {
 protected:
  std::vector<XZ> blade = blade_polygon(2e-3, 5e-3);
  double r = 15e-6;
  Contacts at(XZ c, double max_gap = 0.0) { return polygon_contacts(blade, true, c, r, max_gap); }
};

TEST_F(BladeTest, FaceContactBelowTheBottom) {
  const Contacts k = at({-1e-3, -10e-6});
  ASSERT_EQ(k.count, 1);
  EXPECT_EQ(k.items[0].feature, Feature::Face);
  EXPECT_EQ(k.items[0].element, 0);
  EXPECT_NEAR(k.items[0].gap_m, -5e-6, 1e-18);
  EXPECT_DOUBLE_EQ(k.items[0].normal.x, 0.0);
  EXPECT_DOUBLE_EQ(k.items[0].normal.z, 1.0);  // towards the blade: the particle is pushed down
  EXPECT_NEAR(k.items[0].point_m.x, -1e-3, 1e-18);
  EXPECT_EQ(k.items[0].point_m.z, 0.0);
}

TEST_F(BladeTest, FaceContactInFrontOfTheFrontFace) {
  const Contacts k = at({10e-6, 2.5e-3});
  ASSERT_EQ(k.count, 1);
  EXPECT_EQ(k.items[0].element, 1);
  EXPECT_NEAR(k.items[0].gap_m, -5e-6, 1e-18);
  EXPECT_DOUBLE_EQ(k.items[0].normal.x, -1.0);
  EXPECT_DOUBLE_EQ(k.items[0].normal.z, 0.0);
}

TEST_F(BladeTest, VertexContactAtTheFrontEdgeIsReportedOnce) {
  const double a = 10e-6;  // centre on the 45 degree bisector below and in front of the edge (0, 0)
  const Contacts k = at({a, -a});
  ASSERT_EQ(k.count, 1);  // segments 0 and 1 both end at vertex 1: one contact
  EXPECT_EQ(k.items[0].feature, Feature::Vertex);
  EXPECT_EQ(k.items[0].element, 1);
  EXPECT_NEAR(k.items[0].gap_m, std::sqrt(2.0) * a - r, 1e-18);
  EXPECT_NEAR(k.items[0].normal.x, -std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(k.items[0].normal.z, std::sqrt(0.5), 1e-15);
  EXPECT_EQ(k.items[0].point_m.x, 0.0);
  EXPECT_EQ(k.items[0].point_m.z, 0.0);
}

TEST_F(BladeTest, VertexInsideTheFaceContactCircleIsDropped) {
  // Overlapping the bottom face 5 um from the edge: the edge (0, 0) is inside the sphere too (11.2 um < 15 um
  // from the centre) but lies in the contact circle (radius 11.2 um about (-5 um, 0)): one contact.
  const Contacts k = at({-5e-6, -10e-6});
  ASSERT_EQ(k.count, 1);
  EXPECT_EQ(k.items[0].feature, Feature::Face);
  EXPECT_NEAR(k.items[0].gap_m, -5e-6, 1e-18);
}

TEST_F(BladeTest, FarAwayAndAdhesionRange) {
  EXPECT_EQ(at({-1e-3, -20e-6}).count, 0);
  EXPECT_EQ(at({-1e-3, -15.1e-6}).count, 0);  // gap +0.1 um: no contact
  const Contacts k = at({-1e-3, -15.1e-6}, 0.135e-6);
  ASSERT_EQ(k.count, 1);
  EXPECT_NEAR(k.items[0].gap_m, 0.1e-6, 1e-18);
  // Near the edge in the adhesion range: the face and its own end vertex are one surface, counted once.
  const Contacts e = at({-2e-6, -15.1e-6}, 0.135e-6);
  ASSERT_EQ(e.count, 1);
  EXPECT_EQ(e.items[0].feature, Feature::Face);
}

TEST_F(BladeTest, DeepPenetrationPushesOutAlongTheNearestFace) {
  const Contacts k = at({-0.1e-3, 2e-3});  // centre inside, 0.1 mm behind the front face
  ASSERT_EQ(k.count, 1);
  EXPECT_TRUE(finite(k.items[0]));
  EXPECT_EQ(k.items[0].feature, Feature::Inside);
  EXPECT_EQ(k.items[0].element, 1);
  EXPECT_DOUBLE_EQ(k.items[0].normal.x, -1.0);  // pushed along -n = +x, out through the front face
  EXPECT_NEAR(k.items[0].gap_m, -0.1e-3 - r, 1e-15);
  // Continuity through the face: just outside and just inside give the same contact to first order.
  const Contacts out = at({1e-9, 2e-3}), in = at({-1e-9, 2e-3});
  ASSERT_EQ(out.count, 1);
  ASSERT_EQ(in.count, 1);
  EXPECT_NEAR(out.items[0].gap_m - in.items[0].gap_m, 2e-9, 1e-15);
  EXPECT_EQ(out.items[0].normal.x, in.items[0].normal.x);
  // The centre of a square (all faces equally near): the lowest segment index, finite.
  const std::vector<XZ> sq = box_polygon({-1.0, -1.0}, {1.0, 1.0});
  const Contacts c = polygon_contacts(sq, true, {0.0, 0.0}, 0.5);
  ASSERT_EQ(c.count, 1);
  EXPECT_TRUE(finite(c.items[0]));
  EXPECT_EQ(c.items[0].element, 0);
  EXPECT_DOUBLE_EQ(c.items[0].gap_m, -1.5);
}

TEST(Polygon, ConcaveCornerKeepsBothFaces) {
  // An open L (floor then wall): a particle in the inner corner touches two distinct points.
  const std::vector<XZ> l{{-1e-3, 0.0}, {0.0, 0.0}, {0.0, 1e-3}};
  const Contacts k = polygon_contacts(l, false, {-10e-6, 10e-6}, 15e-6);
  ASSERT_EQ(k.count, 2);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(k.items[i].feature, Feature::Face);
    EXPECT_NEAR(k.items[i].gap_m, -5e-6, 1e-18);
  }
  EXPECT_DOUBLE_EQ(k.items[0].normal.z, -1.0);
  EXPECT_DOUBLE_EQ(k.items[1].normal.x, 1.0);
}

TEST(Polygon, TwoSidedSegment) {
  const XZ a{0.0, 0.0}, b{0.0, 1e-3};  // a thin vertical wall
  Contacts k = segment_contacts(a, b, {-10e-6, 0.5e-3}, 15e-6);
  ASSERT_EQ(k.count, 1);
  EXPECT_DOUBLE_EQ(k.items[0].normal.x, 1.0);
  k = segment_contacts(a, b, {10e-6, 0.5e-3}, 15e-6);
  ASSERT_EQ(k.count, 1);
  EXPECT_DOUBLE_EQ(k.items[0].normal.x, -1.0);
  k = segment_contacts(a, b, {0.0, 0.5e-3}, 15e-6);  // centre on the wall: finite, gap -r
  ASSERT_EQ(k.count, 1);
  EXPECT_TRUE(finite(k.items[0]));
  EXPECT_DOUBLE_EQ(k.items[0].gap_m, -15e-6);
  k = segment_contacts(a, b, {5e-6, 1e-3 + 5e-6}, 15e-6);  // beyond the top end: the end vertex
  ASSERT_EQ(k.count, 1);
  EXPECT_EQ(k.items[0].feature, Feature::Vertex);
  EXPECT_EQ(k.items[0].element, 1);
  EXPECT_NEAR(k.items[0].gap_m, std::sqrt(50.0) * 1e-6 - 15e-6, 1e-18);
}

TEST(Polygon, TooManyTouchingPointsKeepsTheDeepest) {
  // A fine saw-tooth chain under one sphere: more than kMaxWallContacts distinct points.
  std::vector<XZ> saw;
  for (int i = 0; i <= 20; ++i) saw.push_back({-10e-6 + 1e-6 * i, (i % 2) ? 0.0 : -0.5e-6});
  const Contacts k = polygon_contacts(saw, false, {0.0, 14e-6}, 15e-6);
  EXPECT_EQ(k.count, kMaxWallContacts);
  EXPECT_TRUE(k.truncated);
  // Peaks at x = +-1, +-3, +-5 um touch (gaps -0.96, -0.68, -0.13 um): the four deepest are kept.
  for (int i = 0; i < k.count; ++i) EXPECT_LT(k.items[i].gap_m, -0.6e-6);
}

TEST(Primitives, CylinderAndHalfPlane) {
  const double R = 5e-3, r = 20e-6;
  Contacts k = cylinder_contacts(R, {0.0, -(R + 15e-6)}, r);
  ASSERT_EQ(k.count, 1);
  EXPECT_NEAR(k.items[0].gap_m, -5e-6, 1e-15);
  EXPECT_DOUBLE_EQ(k.items[0].normal.z, 1.0);
  EXPECT_NEAR(k.items[0].point_m.z, -R, 1e-18);
  k = cylinder_contacts(R, {0.0, 0.0}, r);  // on the axis
  ASSERT_EQ(k.count, 1);
  EXPECT_TRUE(finite(k.items[0]));
  EXPECT_DOUBLE_EQ(k.items[0].gap_m, -R - r);
  EXPECT_EQ(cylinder_contacts(R, {R + r + 1e-9, 0.0}, r).count, 0);

  k = halfplane_contacts({0.0, 0.0}, {0.0, 1.0}, {3e-3, 12e-6}, 15e-6);
  ASSERT_EQ(k.count, 1);
  EXPECT_NEAR(k.items[0].gap_m, -3e-6, 1e-18);
  EXPECT_DOUBLE_EQ(k.items[0].normal.z, -1.0);
  EXPECT_DOUBLE_EQ(k.items[0].point_m.x, 3e-3);
  EXPECT_DOUBLE_EQ(k.items[0].point_m.z, 0.0);
  k = halfplane_contacts({0.0, 0.0}, {0.0, 1.0}, {0.0, -1e-3}, 15e-6);  // far below: still pushed up
  ASSERT_EQ(k.count, 1);
  EXPECT_NEAR(k.items[0].gap_m, -1e-3 - 15e-6, 1e-18);
  EXPECT_DOUBLE_EQ(k.items[0].normal.z, -1.0);
  EXPECT_EQ(shape_contacts(floor_view(0.0), {0.0, 16e-6}, 15e-6).count, 0);
}

TEST(Builders, RollerPolygon) {
  const double D = 10e-3, R = 0.5 * D, gap = 100e-6;
  const int N = 125;
  const std::vector<XZ> v = roller_polygon(D, N);
  ASSERT_EQ(static_cast<int>(v.size()), N);
  EXPECT_EQ(v[0].x, 0.0);
  EXPECT_EQ(v[0].z, -R);
  double area2 = 0.0;
  for (int i = 0; i < N; ++i) {
    EXPECT_NEAR(norm(v[i]), R, 1e-18);
    const XZ a = v[i], b = v[(i + 1) % N];
    area2 += a.x * b.z - b.x * a.z;
  }
  EXPECT_NEAR(0.5 * area2, 0.5 * N * R * R * std::sin(2.0 * kPi / N), 1e-15);  // positive: counter-clockwise
  EXPECT_NEAR(roller_sagitta(D, N), R * (1.0 - std::cos(kPi / N)), 1e-20);
  EXPECT_NEAR(roller_sagitta(D, N), 1.579e-6, 1e-9);
  // Lowest point at the gap; under any rotation it never comes lower and rises by at most the sagitta.
  const double zc = roller_axis_z(0.0, gap, D);
  for (int k = 0; k < 200; ++k) {
    const double alpha = 0.0137 * k;
    double lowest = 1.0;
    for (const XZ& p : v) lowest = std::min(lowest, zc + rotate_y(p, alpha).z);
    if (k == 0) {
      EXPECT_NEAR(lowest, gap, 1e-18);
    }
    EXPECT_GE(lowest, gap - 1e-18);
    EXPECT_LE(lowest, gap + roller_sagitta(D, N) + 1e-18);
  }
}

TEST(Builders, BladeAndBox) {
  const std::vector<XZ> b = blade_polygon(2e-3, 5e-3);
  ASSERT_EQ(b.size(), 4u);
  EXPECT_EQ(b[1].x, 0.0);  // front-bottom edge at the origin
  EXPECT_EQ(b[1].z, 0.0);
  EXPECT_DOUBLE_EQ(b[1].x - b[0].x, 2e-3);
  EXPECT_EQ(dot(b[1] - b[0], b[2] - b[1]), 0.0);  // 90 degree front edge
  const ShapeView s = polygon_view(b, true);
  EXPECT_GE(s.bound_radius_m, norm(b[0] - s.bound_centre));
  // The bounding-circle reject never changes the answer.
  for (int i = 0; i < 50; ++i) {
    const XZ c{-3e-3 + 1e-4 * i, -20e-6 + 1e-6 * (i % 7)};
    EXPECT_EQ(shape_contacts(s, c, 15e-6, 0.1e-6).count, polygon_contacts(b, true, c, 15e-6, 0.1e-6).count);
  }
}

TEST(Roller, ParticleExactlyOnAVertexAndOnAFace) {
  const std::vector<XZ> v = roller_polygon(10e-3, 125);
  const double r = 20e-6;
  Contacts k = polygon_contacts(v, true, v[0], r);
  ASSERT_EQ(k.count, 1);
  EXPECT_TRUE(finite(k.items[0]));
  EXPECT_EQ(k.items[0].element, 0);
  EXPECT_DOUBLE_EQ(k.items[0].gap_m, -r);
  EXPECT_NEAR(k.items[0].normal.x, 0.0, 1e-15);  // bisector of the two faces: pushed straight down
  EXPECT_NEAR(k.items[0].normal.z, 1.0, 1e-15);
  for (int i = 0; i < 125; ++i) {  // every vertex, whichever way the inside test rounds: pushed out radially
    const Contacts kv = polygon_contacts(v, true, v[i], r);
    ASSERT_EQ(kv.count, 1) << i;
    EXPECT_EQ(kv.items[0].feature, Feature::Vertex) << i;
    EXPECT_NEAR(kv.items[0].gap_m, -r, 1e-18) << i;
    EXPECT_NEAR(kv.items[0].normal.x, -v[i].x / 5e-3, 1e-12) << i;
    EXPECT_NEAR(kv.items[0].normal.z, -v[i].z / 5e-3, 1e-12) << i;
  }
  k = polygon_contacts(v, true, 0.5 * (v[3] + v[4]), r);
  ASSERT_EQ(k.count, 1);
  EXPECT_TRUE(finite(k.items[0]));
  EXPECT_NEAR(k.items[0].gap_m, -r, 1e-15);
}

// A sphere slides around the 125-gon at a fixed distance from the axis, across four vertices (face middle to
// face middle), compared with the exact cylinder through the vertices.
struct SweepResult {
  int min_count = 99, max_count = -1;
  double max_gap_excess = -1.0, min_gap_excess = 1.0;  // g_poly - g_cyl
  double max_normal_dev = 0.0;                         // angle(n_poly, n_cyl)
  double max_gap_step = 0.0, max_normal_step = 0.0;
  XZ n_first, n_last;
};

SweepResult sweep(double rho, double r, double max_gap, int samples, double& dphi) {
  const int N = 125;
  const double D = 10e-3;
  const std::vector<XZ> v = roller_polygon(D, N);
  const double ext = 2.0 * kPi / N;
  const double phi0 = -0.5 * kPi + 0.5 * ext, phi1 = phi0 + 4.0 * ext;  // face middle to face middle
  dphi = (phi1 - phi0) / samples;
  SweepResult s;
  bool have_prev = false;
  Contact prev;
  for (int i = 0; i <= samples; ++i) {
    const double phi = phi0 + dphi * i;
    const XZ c{rho * std::cos(phi), rho * std::sin(phi)};
    const Contacts k = polygon_contacts(v, true, c, r, max_gap);
    s.min_count = std::min(s.min_count, k.count);
    s.max_count = std::max(s.max_count, k.count);
    if (k.count != 1) {
      have_prev = false;
      continue;
    }
    const Contact& p = k.items[0];
    const Contacts e = cylinder_contacts(0.5 * D, c, r, 1.0);
    s.max_gap_excess = std::max(s.max_gap_excess, p.gap_m - e.items[0].gap_m);
    s.min_gap_excess = std::min(s.min_gap_excess, p.gap_m - e.items[0].gap_m);
    s.max_normal_dev = std::max(s.max_normal_dev, std::abs(angle_between(p.normal, e.items[0].normal)));
    if (have_prev) {
      s.max_gap_step = std::max(s.max_gap_step, std::abs(p.gap_m - prev.gap_m));
      s.max_normal_step = std::max(s.max_normal_step, std::abs(angle_between(p.normal, prev.normal)));
    } else if (i == 0) {
      s.n_first = p.normal;
    }
    if (i == samples) s.n_last = p.normal;
    prev = p;
    have_prev = true;
  }
  return s;
}

TEST(Roller, SlidingAcrossVerticesIsContinuous) {
  const int N = 125;
  const double R = 5e-3, r = 20e-6, delta = 2e-6;  // 2 um overlap at a vertex, > sagitta: always in contact
  const double rho = R + r - delta, ext = 2.0 * kPi / N, sag = roller_sagitta(2 * R, N);
  double dphi = 0.0;
  const SweepResult s = sweep(rho, r, 0.0, 40000, dphi);
  EXPECT_EQ(s.min_count, 1);  // exactly one distinct touching point everywhere, never a duplicate
  EXPECT_EQ(s.max_count, 1);
  // Faceted vs exact: the polygon lies inside the circle by at most the sagitta, the normals differ by at
  // most half the exterior angle.
  EXPECT_GE(s.min_gap_excess, -1e-15);
  EXPECT_LE(s.max_gap_excess, sag + 1e-15);
  EXPECT_NEAR(s.max_gap_excess, sag, 1e-3 * sag);
  EXPECT_LE(s.max_normal_dev, 0.5 * ext + 1e-9);
  // Continuity: the gap is 1-Lipschitz in the centre's position (arc step rho dphi); in a vertex region the
  // normal turns at most rho/|c - V| <= rho/(rho - R) times as fast as the polar angle; it never jumps by the
  // exterior angle.
  EXPECT_LE(s.max_gap_step, rho * dphi * (1.0 + 1e-6));
  const double normal_bound = dphi * rho / (rho - R);
  EXPECT_LE(s.max_normal_step, normal_bound * 1.001);
  EXPECT_LT(s.max_normal_step, 0.1 * ext);
  // Over four vertices the normal has turned by exactly four exterior angles.
  EXPECT_NEAR(angle_between(s.n_first, s.n_last), 4.0 * ext, 1e-12);
  std::printf(
      "sweep: sagitta %.4g um, max gap excess %.4g um, max normal deviation %.4g rad (pi/N = %.4g), "
      "max normal step %.3g rad (bound %.3g, 2pi/N = %.4g)\n",
      sag * 1e6, s.max_gap_excess * 1e6, s.max_normal_dev, kPi / N, s.max_normal_step, normal_bound, ext);
}

TEST(Roller, SlidingInTheAdhesionRangeCountsTheSurfaceOnce) {
  // Gap +0.05 um at the vertices, adhesion reach 0.135 um: near each vertex the sphere is within reach of a
  // face and of the vertex; it must see one surface point, with a continuous gap.
  const double R = 5e-3, r = 20e-6;
  const double rho = R + r + 0.05e-6;
  double dphi = 0.0;
  const SweepResult s = sweep(rho, r, 0.135e-6, 40000, dphi);
  EXPECT_EQ(s.min_count, 0);  // at face middles the surface is 1.6 um away: out of reach
  EXPECT_EQ(s.max_count, 1);
  EXPECT_LE(s.max_gap_step, rho * dphi * (1.0 + 1e-6));
  EXPECT_LE(s.max_normal_step, dphi * rho / (rho - R) * 1.001);
}

// The windowed roller routine visits a few facets but must give exactly the full routine's contacts.
TEST(Roller, RegularPolygonWindowEqualsFullSearch) {
  const double D = 10e-3, R = 0.5 * D;
  const std::vector<XZ> v = roller_polygon(D, 125);
  const ShapeView view = roller_view(v, R);
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  auto by_element = [](Contacts k) {
    for (int i = 1; i < k.count && i < kMaxWallContacts; ++i)
      for (int j = i; j > 0 && k.items[j].element < k.items[j - 1].element; --j)
        std::swap(k.items[j], k.items[j - 1]);
    return k;
  };
  int n_contacts = 0, n_inside = 0;
  for (int i = 0; i < 20000; ++i) {
    const double r = 10e-6 + 34e-6 * u01(rng);
    const double rho = R - 60e-6 + 130e-6 * u01(rng);
    const double phi = 2.0 * kPi * u01(rng);
    XZ c{rho * std::cos(phi), rho * std::sin(phi)};
    if (i % 100 == 0) c = v[(i / 100) % 125];  // exactly on vertices too
    const double max_gap = (i % 2) ? 0.135e-6 : 0.0;
    const Contacts a = by_element(polygon_contacts(v, true, c, r, max_gap));
    const Contacts b = by_element(shape_contacts(view, c, r, max_gap));
    ASSERT_EQ(a.count, b.count) << i;
    for (int j = 0; j < a.count; ++j) {
      EXPECT_EQ(a.items[j].element, b.items[j].element);
      EXPECT_EQ(a.items[j].feature, b.items[j].feature);
      EXPECT_EQ(a.items[j].gap_m, b.items[j].gap_m);
      EXPECT_EQ(a.items[j].normal.x, b.items[j].normal.x);
      EXPECT_EQ(a.items[j].normal.z, b.items[j].normal.z);
      n_inside += a.items[j].feature == Feature::Inside;
    }
    n_contacts += a.count;
  }
  EXPECT_GT(n_contacts, 5000);  // the sample really exercises contacts, inside ones included
  EXPECT_GT(n_inside, 1000);
}

TEST(Roller, RotatedRollerFramesAgree) {
  // Contacts computed in the body frame and mapped to the world equal those of the rotated, translated
  // vertices.
  const std::vector<XZ> v = roller_polygon(10e-3, 125);
  const XZ C{1.5e-3, roller_axis_z(0.0, 100e-6, 10e-3)};
  const double alpha = 0.4321, r = 20e-6;
  std::vector<XZ> w;
  for (const XZ& p : v) w.push_back(C + rotate_y(p, alpha));
  for (int i = 0; i < 100; ++i) {
    const XZ x{C.x - 1e-3 + 2e-5 * i, 100e-6 - r + 5e-6 + 1e-7 * (i % 5)};
    const Contacts kb = polygon_contacts(v, true, to_body(x, C, alpha), r, 0.1e-6);
    const Contacts kw = polygon_contacts(w, true, x, r, 0.1e-6);
    ASSERT_EQ(kb.count, kw.count);
    for (int j = 0; j < kb.count; ++j) {
      const Contact m = to_world(kb.items[j], C, alpha);
      EXPECT_NEAR(m.gap_m, kw.items[j].gap_m, 1e-15);
      EXPECT_NEAR(m.normal.x, kw.items[j].normal.x, 1e-9);
      EXPECT_NEAR(m.normal.z, kw.items[j].normal.z, 1e-9);
      EXPECT_NEAR(m.point_m.x, kw.items[j].point_m.x, 1e-15);
      EXPECT_NEAR(m.point_m.z, kw.items[j].point_m.z, 1e-15);
    }
  }
}

}  // namespace
}  // namespace spreadsim::walls
