// DEM-FEM coupling (physics.md section 9): a heavy particle on the flexible roller's rubber skin. At every
// step the contact reactions reach the skin's nodes exactly (node loads = the particles' force on the wall),
// the particle never passes through the deforming surface, and on average the skin carries its weight.
#include <gtest/gtest.h>

#include <memory>

#include "../support/dem_fixture.hpp"
#include "runtime/engine/fem_skin.hpp"

using namespace spreadsim;
using namespace spreadsim::testing;

TEST(FemCoupling, ParticleOnTheSkinLoadsItsNodesAndIsCarried) {
  LawSettings s;
  // stiff enough that the heavy particle's contact overlap stays small (weight / k_n = 0.14 um)
  s.k_n = 340.0;
  s.mu = 0.5;
  s.mu_r = 0.2;  // on top of a convex surface: rolling resistance keeps the rest state stable
  s.restitution = 0.1;
  const double r = 30e-6;
  const double m = sphere_mass(r);
  Device dev(1);
  FemSkinParams fp;
  fp.inner_radius_m = 2e-3;
  fp.outer_radius_m = 2.5e-3;
  fp.segments = 116;
  fp.layers = 3;
  fp.youngs_modulus_pa = 5.53e4;  // E/100: a visible indentation under one heavy particle
  fp.depth_m = 0.5e-3;
  fp.mass_damping_1_s = 2e4;  // settles the particle-on-rubber oscillation within the test's 12 ms
  auto skin = std::make_shared<FemSkin>(dev, fp);
  skin->reset_rigid({0.0, 0.0}, 0.0, {0.0, 0.0}, 0.0);
  WallBody roller;
  roller.name = "flexroller";
  roller.shape = WallShape::Deformable;
  roller.radius_m = fp.outer_radius_m;
  roller.skin = skin;
  roller.params = {make_params(s)};
  // a heavy particle (density x 1e4) so that its weight is large against the skin's stiffness
  const double rho = 4430.0 * 1e4;
  const double mass = m * 1e4;
  SystemModel model = make_model(s, 2e-7);
  model.gravity = {0, 0, -9.81};
  ParticleStore p;
  add_particle(p, sphere(1, {0.0, 0.0, fp.outer_radius_m + r + 0.2e-6}, r, {}, {}, rho));
  System sys(dev, model, std::move(p), {roller});
  // The heavy particle bounces on the soft rubber (a mass on a ~10 N/m spring: period ~4 ms, little damping
  // reaches it), so the checks are the balance at every step and the weight on average, not a rest state.
  double impulse_z = 0.0, lowest = 1.0;
  int contact_steps = 0;
  const int steps = 60000, averaged = 40000;  // the average over the last 8 ms (about two periods)
  for (int i = 0; i < steps; ++i) {
    sys.step();
    const auto& q = sys.particles();
    ASSERT_TRUE(is_finite(q.position[0]) && is_finite(q.velocity[0]));
    lowest = std::min(lowest, q.position[0].z);
    walls::XZ sum{0, 0};
    for (const walls::XZ& f : skin->outer_external_loads()) sum = sum + f;
    const Vec3 load = sys.wall_loads()[0].force;
    // every contact reaction reaches the nodes: node loads = the particles' force on the wall
    ASSERT_NEAR(sum.z, load.z, 1e-9 * mass * 9.81 + 1e-9 * std::abs(load.z));
    ASSERT_NEAR(sum.x, load.x, 1e-9 * mass * 9.81 + 1e-9 * std::abs(load.x));
    contact_steps += load.z != 0.0;
    if (i >= steps - averaged) impulse_z += load.z;
  }
  EXPECT_GT(contact_steps, steps / 2);
  // never through the skin: the particle stays above the undeformed surface minus a few microns of
  // indentation
  EXPECT_GT(lowest, fp.outer_radius_m + r - 20e-6);
  // on average the skin carries the weight (the bounce's momentum change over ~2 periods is small)
  EXPECT_NEAR(impulse_z / averaged, -mass * 9.81, 0.15 * mass * 9.81);
}
