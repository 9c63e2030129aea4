// Per-particle neighbour skins (numerics.skin_mode = "per_particle"): the trajectory is bitwise the uniform
// one (only the far pairs listed and the rebuild times change), and the list is rebuilt less often.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "../support/mini_spread_scene.hpp"
#include "kernels/binning/skins.hpp"
#include "runtime/run/simulation.hpp"
#include "runtime/scene/scene_parser.hpp"

using namespace spreadsim;

TEST(Skins, HalfSkinIsTheTravelOfTheTargetStepsWithinItsBounds) {
  EXPECT_EQ(per_particle_half_skin(0.0, 0.0, 1e-7, 50, 4e-6, 16e-6), 4e-6);
  EXPECT_DOUBLE_EQ(per_particle_half_skin(2.0, 0.0, 1e-7, 50, 4e-6, 16e-6), 10e-6);
  EXPECT_DOUBLE_EQ(per_particle_half_skin(0.0, 8e5, 1e-7, 50, 4e-6, 16e-6), 10e-6);  // a T^2 / 2
  EXPECT_EQ(per_particle_half_skin(10.0, 0.0, 1e-7, 50, 4e-6, 16e-6), 16e-6);
  EXPECT_EQ(per_particle_half_skin(std::nan(""), 0.0, 1e-7, 50, 4e-6, 16e-6), 4e-6);
}

TEST(Skins, PerParticleSkinsGiveTheUniformTrajectoryWithFewerRebuilds) {
  // The blade pushes the pile at 0.1 m/s while the bed behind it rests: the uniform skin is rebuilt for the
  // few fast particles, the per-particle one gives them a wider skin.
  struct Result {
    std::uint64_t hash, removed, rebuilds;
  };
  auto run = [](const char* mode, int threads) {
    Simulation sim(parse_scene_string(spreadsim::testing::kMiniSpreadScene, "mini",
                                      {std::string("numerics.skin_mode=\"") + mode + "\""}),
                   threads);
    sim.run();
    EXPECT_TRUE(sim.done());
    return Result{sim.system().state_hash(), sim.system().removed_count(), sim.system().rebuilds()};
  };
  const Result uniform = run("uniform", 2);
  const Result per_particle = run("per_particle", 2);
  const Result per_particle_1 = run("per_particle", 1);
  EXPECT_GT(uniform.removed, 0u) << "the scene should push particles off the bed";
  EXPECT_EQ(per_particle.hash, uniform.hash);
  EXPECT_EQ(per_particle.removed, uniform.removed);
  EXPECT_EQ(per_particle_1.hash, uniform.hash) << "1 thread";
  EXPECT_EQ(per_particle_1.rebuilds, per_particle.rebuilds);
  EXPECT_LT(per_particle.rebuilds, uniform.rebuilds);
  std::printf("rebuilds: uniform %llu, per-particle %llu\n",
              static_cast<unsigned long long>(uniform.rebuilds),
              static_cast<unsigned long long>(per_particle.rebuilds));
}
