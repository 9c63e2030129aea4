// The wall fast paths against the general geometry: box_contacts is bitwise shape_contacts for an
// axis-aligned box, the precomputed rotations are bitwise rotate_y, and the exact candidate test
// (WallBody::may_reach) keeps every body a particle can touch and drops the far ones (a particle near the
// rotating roller's bounding-box corner but far from its surface).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>
#include <random>
#include <vector>

#include "kernels/walls/builders.hpp"
#include "kernels/walls/prism.hpp"
#include "runtime/engine/system.hpp"
#include "runtime/engine/walls.hpp"

using namespace spreadsim;
using namespace spreadsim::walls;

namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

bool same(const Contacts& a, const Contacts& b) {
  if (a.count != b.count || a.truncated != b.truncated) return false;
  for (int k = 0; k < a.count; ++k) {
    const Contact &p = a.items[k], &q = b.items[k];
    if (!same_bits(p.point_m.x, q.point_m.x) || !same_bits(p.point_m.z, q.point_m.z) ||
        !same_bits(p.normal.x, q.normal.x) || !same_bits(p.normal.z, q.normal.z) ||
        !same_bits(p.gap_m, q.gap_m) || p.element != q.element || p.feature != q.feature)
      return false;
  }
  return true;
}

}  // namespace

TEST(BoxFastPath, DetectsAxisAlignedBoxesOnly) {
  EXPECT_TRUE(is_axis_aligned_box(box_polygon({-1e-3, -2e-3}, {3e-3, 0.0}), true));
  EXPECT_TRUE(is_axis_aligned_box(blade_polygon(2e-3, 5e-3), true));
  EXPECT_FALSE(is_axis_aligned_box(box_polygon({-1e-3, -2e-3}, {3e-3, 0.0}), false));
  EXPECT_FALSE(is_axis_aligned_box(roller_polygon(5e-3, 4), true));  // a square turned by 45 degrees
  std::vector<XZ> v = box_polygon({0.0, 0.0}, {1e-3, 1e-3});
  v[2].x += 1e-9;
  EXPECT_FALSE(is_axis_aligned_box(v, true));
}

// Centres all around (and inside, and exactly on the faces and corners of) boxes like the scenes' substrate,
// walls and piston, for contacts only and with an adhesion range: the same contacts, bit for bit.
TEST(BoxFastPath, BitwiseEqualToTheGeneralPolygonPath) {
  std::mt19937_64 rng(12);
  const struct {
    XZ lo, hi;
  } boxes[] = {{{-3.6e-3, -0.8e-3}, {3.6e-3, 0.5e-3}},
               {{-0.25e-3, -0.5e-3}, {0.25e-3, 0.5e-3}},
               {{-7.5e-4, -2.5e-4}, {7.5e-4, 2.5e-4}},
               {{-2e-3, 0.0}, {0.0, 5e-3}}};
  std::uniform_real_distribution<double> u(0.0, 1.0);
  long compared = 0, touching = 0;
  for (const auto& bx : boxes) {
    const std::vector<XZ> v = box_polygon(bx.lo, bx.hi);
    const ShapeView s = polygon_view(v, true);
    ASSERT_TRUE(is_axis_aligned_box(v, true));
    for (int k = 0; k < 200000; ++k) {
      const double r = 10e-6 + 34e-6 * u(rng);
      const double gap = (k % 3 == 0) ? 0.0 : 0.135e-6 * (1 + k % 2);
      // Near a face, an edge or a corner: a point on the boundary plus an offset of a few radii.
      XZ c;
      const int where = k % 6;
      const double fx = bx.lo.x + (bx.hi.x - bx.lo.x) * u(rng), fz = bx.lo.z + (bx.hi.z - bx.lo.z) * u(rng);
      if (where == 0) c = {fx, bx.hi.z};
      if (where == 1) c = {fx, bx.lo.z};
      if (where == 2) c = {bx.lo.x, fz};
      if (where == 3) c = {bx.hi.x, fz};
      if (where == 4) c = {u(rng) < 0.5 ? bx.lo.x : bx.hi.x, u(rng) < 0.5 ? bx.lo.z : bx.hi.z};
      if (where == 5) c = {fx, fz};
      if (k % 7 != 0) c = c + XZ{(u(rng) - 0.5) * 6.0 * r, (u(rng) - 0.5) * 6.0 * r};
      const Contacts a = shape_contacts(s, c, r, gap), b = box_contacts(s, c, r, gap);
      ASSERT_TRUE(same(a, b)) << "box " << bx.lo.x << " " << bx.lo.z << " centre " << c.x << " " << c.z
                              << " r " << r << " gap " << gap;
      ++compared;
      touching += a.count > 0;
    }
  }
  EXPECT_GT(touching, compared / 4);  // the sample does exercise contacts
}

// A rigid body's segment normals are computed once per pose (outward_normals) instead of once per particle
// and segment: the contacts must be those computed on the spot, bit for bit, for the faceted roller, a box
// (general path and fast path), an open chain, with and without the adhesion range, centres near faces and
// vertices.
TEST(PrecomputedNormals, BitwiseEqualToNormalsComputedOnTheSpot) {
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const std::vector<XZ> roller = roller_polygon(10e-3, 125), box = box_polygon({-6e-3, -1e-3}, {6e-3, 0.0});
  const std::vector<XZ> chain = {{-1e-3, 0.0}, {0.0, 0.2e-3}, {1e-3, 0.0}, {1.5e-3, 1e-3}};
  auto normals_of = [](const std::vector<XZ>& v, bool closed) {
    std::vector<XZ> n(closed ? v.size() : v.size() - 1);
    outward_normals(v, closed, n);
    return n;
  };
  const std::vector<XZ> n_roller = normals_of(roller, true), n_box = normals_of(box, true),
                        n_chain = normals_of(chain, false);
  ShapeView box_view = polygon_view(box, true), box_view_n = box_view;
  box_view_n.normals = n_box;
  long compared = 0, touching = 0;
  for (int k = 0; k < 100000; ++k) {
    const double r = 5e-6 + 30e-6 * u(rng), gap = k % 2 ? 0.0 : 0.5e-6;
    // roller: a centre within a radius or two of its surface, vertex angles included
    const double ang = k % 5 == 0 ? -0.5 * std::numbers::pi + 2.0 * std::numbers::pi * (k % 125) / 125.0
                                  : 2.0 * std::numbers::pi * u(rng);
    const double d = 5e-3 + (u(rng) - 0.3) * 2.0 * r;
    const XZ cr{d * std::cos(ang), d * std::sin(ang)};
    const Contacts a = regular_polygon_contacts(roller, 5e-3, cr, r, gap),
                   b = regular_polygon_contacts(roller, 5e-3, cr, r, gap, n_roller);
    ASSERT_TRUE(same(a, b)) << "roller, centre " << cr.x << " " << cr.z << " r " << r;
    // box: the top face, the corners, the sides
    XZ cb{-6e-3 + 12e-3 * u(rng), (u(rng) - 0.3) * 3.0 * r};
    if (k % 4 == 0) cb = {(u(rng) < 0.5 ? -6e-3 : 6e-3) + (u(rng) - 0.5) * 3.0 * r, -1e-3 * u(rng)};
    ASSERT_TRUE(same(box_contacts(box_view, cb, r, gap), box_contacts(box_view_n, cb, r, gap)));
    ASSERT_TRUE(
        same(polygon_contacts(box, true, cb, r, gap), polygon_contacts(box, true, cb, r, gap, n_box)));
    // open chain: both sides, the bends
    const XZ cc{-1.2e-3 + 2.9e-3 * u(rng), -0.2e-3 + 1.4e-3 * u(rng)};
    const Contacts ca = polygon_contacts(chain, false, cc, r, gap),
                   cb2 = polygon_contacts(chain, false, cc, r, gap, n_chain);
    ASSERT_TRUE(same(ca, cb2)) << "chain, centre " << cc.x << " " << cc.z;
    compared += 4;
    touching += (a.count > 0) + (ca.count > 0);
  }
  EXPECT_GT(touching, 30000);  // the sample does exercise contacts
}

TEST(Rotation, PrecomputedIsBitwiseRotateY) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 10000; ++k) {
    const double alpha = 400.0 * u(rng);
    const XZ p{1e-3 * u(rng), 1e-3 * u(rng)};
    const XZ a = rotate_y(p, alpha), b = rotate(p, rot_y(alpha));
    ASSERT_TRUE(same_bits(a.x, b.x) && same_bits(a.z, b.z));
    const XZ cw{1e-3 * u(rng), 2e-3 * u(rng)};
    const XZ ta = to_body(p, cw, alpha), tb = to_body_with(p, cw, rot_y(-alpha));
    ASSERT_TRUE(same_bits(ta.x, tb.x) && same_bits(ta.z, tb.z));
  }
}

namespace {

WallBody rotating_roller(double diameter, Vec3 centre) {
  WallBody w;
  w.name = "roller";
  w.shape = WallShape::RegularPolygon;
  w.radius_m = 0.5 * diameter;
  w.vertices = roller_polygon(diameter, 125);
  w.centre0 = centre;
  w.motion_kind = WallMotionKind::Tool;
  w.motion.omega = -52.36;  // -500 rpm
  w.motion_start_s = 0.0;
  w.update_pose(1e-3);
  return w;
}

}  // namespace

// The rotating roller's candidates: the circle that holds every pose, not the square around it.
TEST(ExactCandidates, RotatingRollerCornerIsNoCandidateItsSurfaceIs) {
  const double D = 5e-3, R = 0.5 * D;
  const Vec3 C{1e-3, 0.0, 2.6e-3};
  const WallBody w = rotating_roller(D, C);
  ASSERT_TRUE(w.rotating());
  const double margin = 30e-6;
  // Inside the bounding square (grown by the margin), near its corner: 0.73 mm from the surface.
  const Vec3 corner{C.x + R - 10e-6, 0.0, C.z - R + 10e-6};
  EXPECT_TRUE(corner.x <= w.bound_x_hi + margin && corner.z >= w.bound_z_lo - margin);
  EXPECT_FALSE(w.may_reach(corner, margin));
  // Within reach of the surface, at any polar angle: a candidate; just beyond the margin: not.
  for (int k = 0; k < 64; ++k) {
    const double th = 2.0 * std::numbers::pi * k / 64.0;
    const Vec3 near{C.x + (R + 0.9 * margin) * std::cos(th), 0.0, C.z + (R + 0.9 * margin) * std::sin(th)};
    EXPECT_TRUE(w.may_reach(near, margin)) << k;
    const Vec3 far{C.x + (R + 1.1 * margin) * std::cos(th), 0.0, C.z + (R + 1.1 * margin) * std::sin(th)};
    EXPECT_FALSE(w.may_reach(far, margin)) << k;
    const Vec3 inside{C.x + 0.5 * R * std::cos(th), 0.0, C.z + 0.5 * R * std::sin(th)};
    EXPECT_TRUE(w.may_reach(inside, margin))
        << k;  // a centre inside (a deep overlap) must still be pushed out
  }
  // A disabled body is no candidate of anything.
  WallBody off = w;
  off.enabled = false;
  EXPECT_FALSE(off.may_reach({C.x, 0.0, C.z - R}, margin));
}

// A body that does not turn: the exact distance to its polygon (a box: the box distance, with rounded
// corners).
TEST(ExactCandidates, StillBoxAndPolygonUseTheirDistance) {
  WallBody box;
  box.shape = WallShape::Polygon;
  box.vertices = box_polygon({-1e-3, -0.5e-3}, {1e-3, 0.5e-3});
  box.centre0 = {2e-3, 0.0, -1e-3};
  box.update_pose(0.0);
  const double m = 20e-6;
  EXPECT_TRUE(box.may_reach({2e-3, 0.0, -0.5e-3 + 0.9 * m}, m));  // above the top face
  EXPECT_FALSE(box.may_reach({2e-3, 0.0, -0.5e-3 + 1.1 * m}, m));
  EXPECT_TRUE(box.may_reach({2e-3, 0.0, -1e-3}, m));       // inside
  const double d = 0.8 * m / std::sqrt(2.0), e = 0.8 * m;  // off the corner (3e-3, -0.5e-3)
  EXPECT_TRUE(box.may_reach({3e-3 + d, 0.0, -0.5e-3 + d}, m));
  EXPECT_FALSE(box.may_reach({3e-3 + e, 0.0, -0.5e-3 + e}, m));  // in the grown box, beyond the corner
  // A still (non-rotating) faceted roller: the polygon distance.
  WallBody still;
  still.shape = WallShape::RegularPolygon;
  still.radius_m = 2.5e-3;
  still.vertices = roller_polygon(5e-3, 125);
  still.update_pose(0.0);
  ASSERT_FALSE(still.rotating());
  EXPECT_TRUE(still.may_reach({0.0, 0.0, -2.5e-3 - 0.9 * m}, m));
  EXPECT_FALSE(still.may_reach({0.0, 0.0, -2.5e-3 - 1.1 * m}, m));
  EXPECT_FALSE(still.may_reach({2.5e-3 - 10e-6, 0.0, -2.5e-3 + 10e-6}, m));  // the bounding-box corner
  EXPECT_TRUE(still.may_reach({0.0, 0.0, 0.0}, m));                          // inside
}

// The candidate test never drops a body that has a contact: random centres around a rotating roller, a
// box and a still roller; wherever wall_hits finds a contact within the reach, may_reach holds.
TEST(ExactCandidates, NeverDropsABodyWithAContact) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<WallBody> bodies;
  bodies.push_back(rotating_roller(5e-3, {0.0, 0.0, 0.0}));
  WallBody box;
  box.shape = WallShape::Polygon;
  box.vertices = box_polygon({-2.5e-3, -1e-3}, {2.5e-3, 1e-3});
  box.update_pose(0.0);
  bodies.push_back(box);
  WallBody still = rotating_roller(5e-3, {0.0, 0.0, 0.0});
  still.motion.omega = 0.0;
  still.update_pose(1e-3);
  bodies.push_back(still);
  for (const WallBody& w : bodies) {
    long hits_seen = 0;
    for (int k = 0; k < 100000; ++k) {
      const double r = 10e-6 + 34e-6 * (0.5 + 0.5 * u(rng)), reach = 0.135e-6;
      const double th = 3.2 * u(rng), rad = 2.5e-3 + 100e-6 * u(rng);
      const Vec3 x{rad * std::cos(th) * (k % 2 ? 1.0 : 1.05), 0.0, rad * std::sin(th) * (k % 3 ? 1.0 : 0.45)};
      WallHit h[4];
      if (wall_hits(w, x, r, reach, h) > 0) {
        ++hits_seen;
        ASSERT_TRUE(w.may_reach(x, r + reach)) << w.name << " " << x.x << " " << x.z;
      }
    }
    EXPECT_GT(hits_seen, 100);
  }
}

// Loads summed only on the steps that record them: the same loads on those steps, bit for bit, and the same
// state (the loads are outputs only). Particles resting on a box substrate and pressed on by a turning
// roller, with adhesion, friction and rolling friction.
TEST(RecordLoads, SampledStepsGiveTheSameLoadsAndTheStateIsUnchanged) {
  ContactParams prm = make_contact_params({.stiffness_n_per_m = 0.34,
                                           .poisson_ratio = 0.342,
                                           .restitution = 0.4,
                                           .friction = 0.8,
                                           .rolling_friction = 0.07,
                                           .surface_energy_j_m2 = 0.64e-3,
                                           .hamaker_j = 40e-20,
                                           .adhesion_cutoff_gap_m = 0.135e-6,
                                           .tension_cutoff = true});
  SystemModel model;
  model.dt_s = 2e-7;
  model.gravity = {0.0, 0.0, -9.81};
  model.pair_params = single_material_table(prm);
  model.features = {true, true, true};
  model.adhesion_reach_m = 0.135e-6;
  model.skin_m = 2e-6;
  model.box.periodic = {false, true, false};
  model.box.length = {0.0, 0.4e-3, 0.0};
  const double r = 15e-6, D = 2e-3;
  WallBody sub;
  sub.name = "substrate";
  sub.shape = WallShape::Polygon;
  sub.vertices = box_polygon({-1e-3, -0.2e-3}, {1e-3, 0.0});
  sub.params = {prm};
  sub.adhesive = true;
  WallBody roll = rotating_roller(D, {0.0, 0.0, 2 * r + 0.5 * D - 2e-6});
  roll.params = {prm};
  roll.adhesive = true;
  roll.motion_start_s = 0.0;
  ParticleStore p;
  std::uint64_t id = 1;
  for (int ix = -6; ix <= 6; ++ix)
    for (int iy = 0; iy < 8; ++iy) {
      ParticleInit q;
      q.id = id++;
      q.radius = r * (0.9 + 0.02 * ((ix + iy) % 5));
      q.density = 4430.0;
      q.position = {ix * 2.05 * r, (iy + 0.5) * 0.05e-3, q.radius - 0.05e-6};
      add_particle(p, q);
    }
  Device dev(2);
  System a(dev, model, p, {sub, roll}), b(dev, model, p, {sub, roll});
  int compared = 0;
  for (int k = 1; k <= 300; ++k) {
    const bool sampled = k % 7 == 0;
    b.set_record_loads(sampled);
    a.step();
    b.step();
    if (sampled) {
      for (std::size_t w = 0; w < 2; ++w) {
        const WallLoad& la = a.wall_loads()[w];
        const WallLoad& lb = b.wall_loads()[w];
        ASSERT_TRUE(same_bits(la.force.x, lb.force.x) && same_bits(la.force.z, lb.force.z) &&
                    same_bits(la.torque.y, lb.torque.y))
            << "step " << k << " body " << w;
      }
      compared += norm(a.wall_loads()[1].force) > 0.0;
    }
  }
  EXPECT_GT(compared, 10);  // the roller was loaded
  EXPECT_EQ(a.state_hash(), b.state_hash());
}

// The roller's sector index without atan2 (detail::polar_sector) must be atan2's, bit for bit: on random
// centres, on centres a hair either side of every sector edge of the 125-gon, and about the branch cut at
// +- pi; and atan_unit must keep the error bound the shortcut relies on.
TEST(PolarSector, EqualsTheAtan2FormulaEverywhere) {
  double worst = 0.0;
  for (int k = 0; k <= 1000000; ++k) {
    const double t = k / 1e6;
    worst = std::max(worst, std::abs(detail::atan_unit(t) - std::atan(t)));
  }
  EXPECT_LT(worst, 2e-5);  // measured 1.15e-5; polar_sector allows 1e-4
  auto reference = [](XZ c, double ext) {
    return static_cast<int>(std::floor((std::atan2(c.z, c.x) + 0.5 * std::numbers::pi) / ext));
  };
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  long checked = 0;
  for (int n : {125, 64, 7, 400}) {
    const double ext = 2.0 * std::numbers::pi / n;
    for (int k = 0; k < 200000; ++k) {
      const double ang = 2.0 * std::numbers::pi * u(rng) - std::numbers::pi;
      const double d = 1e-4 + 1e-2 * u(rng);
      const XZ c{d * std::cos(ang), d * std::sin(ang)};
      ASSERT_EQ(detail::polar_sector(c, ext), reference(c, ext)) << n << " " << c.x << " " << c.z;
      ++checked;
    }
    for (int s = 0; s <= n; ++s)  // every sector edge, and the cut
      for (double off : {-1e-4, -1e-9, -1e-15, 0.0, 1e-15, 1e-9, 1e-4}) {
        const double ang = -0.5 * std::numbers::pi + s * ext + off;
        const XZ c{5e-3 * std::cos(ang), 5e-3 * std::sin(ang)};
        ASSERT_EQ(detail::polar_sector(c, ext), reference(c, ext)) << n << " edge " << s << " " << off;
        ++checked;
      }
    for (const XZ c : {XZ{-5e-3, 0.0}, XZ{-5e-3, -0.0}, XZ{-5e-3, 1e-20}, XZ{-5e-3, -1e-20}, XZ{0.0, 5e-3},
                       XZ{0.0, -5e-3}, XZ{5e-3, 0.0}, XZ{5e-3, -0.0}})
      ASSERT_EQ(detail::polar_sector(c, ext), reference(c, ext)) << n << " " << c.x << " " << c.z;
  }
  EXPECT_GT(checked, 800000);
}
