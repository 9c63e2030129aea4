// The deferred second half-kick (System::complete_kick): a step's second half-kick waits for the next step's
// drift, which kicks twice with the same force, and every accessor of the state applies it first. The
// trajectory and everything read between steps (snapshots, the kinetic energy, checkpoints) must be those of
// the kick done at the step's end, bit for bit: the reference completes the kick after every step.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "../support/mini_spread_scene.hpp"
#include "runtime/run/checkpoint.hpp"
#include "runtime/run/simulation.hpp"
#include "runtime/scene/scene_parser.hpp"

namespace spreadsim {
namespace {

bool same_bits(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3)) == 0;
}

struct End {
  std::uint64_t hash = 0;
  std::vector<double> kinetic_energy_j;  // read every 333 steps
  SimulationState state;                 // its snapshots: positions and velocities every 0.2 ms
};

// deferred = false: the kick completed right after every step (the kick at the step's end); pending counts
// the steps that had left it pending.
End run(const std::string& text, bool deferred, int threads, std::size_t* pending = nullptr) {
  Simulation sim(parse_scene_string(text, "mini.toml"), threads);
  End e;
  while (!sim.done()) {
    if (deferred) {
      sim.advance_steps(333);
    } else {
      for (int k = 0; k < 333 && !sim.done(); ++k) {
        sim.advance_steps(1);
        if (pending && sim.system().kick_pending()) ++*pending;
        sim.system().complete_kick();
      }
    }
    e.kinetic_energy_j.push_back(sim.system().kinetic_energy_j());
  }
  e.hash = sim.system().state_hash();
  e.state = sim.export_state();
  return e;
}

TEST(DeferredKick, TheTrajectoryAndEveryReadBetweenStepsAreThoseOfTheKickAtTheStepsEnd) {
  // The freeze on (its check steps kick at once, the others defer) with snapshots between checks.
  const std::string text =
      std::string(spreadsim::testing::kMiniSpreadScene) +
      "\n[numerics]\nfreeze = true\nfreeze_quiet_time = \"0.2 ms\"\nfreeze_check_every = 7\n"
      "[output]\nsnapshot_interval = \"0.2 ms\"\n";
  std::size_t pending = 0;
  const End at_end = run(text, false, 2, &pending), deferred = run(text, true, 2),
            deferred_1 = run(text, true, 1);
  EXPECT_GT(pending, 0u) << "the steps must defer their kicks";
  EXPECT_EQ(deferred.hash, at_end.hash);
  EXPECT_EQ(deferred_1.hash, at_end.hash);
  ASSERT_EQ(deferred.kinetic_energy_j.size(), at_end.kinetic_energy_j.size());
  for (std::size_t k = 0; k < at_end.kinetic_energy_j.size(); ++k)
    EXPECT_EQ(std::memcmp(&deferred.kinetic_energy_j[k], &at_end.kinetic_energy_j[k], sizeof(double)), 0)
        << k;
  ASSERT_GT(at_end.state.snapshots.size(), 3u);
  ASSERT_EQ(deferred.state.snapshots.size(), at_end.state.snapshots.size());
  for (std::size_t s = 0; s < at_end.state.snapshots.size(); ++s) {
    EXPECT_TRUE(same_bits(deferred.state.snapshots[s].velocity, at_end.state.snapshots[s].velocity)) << s;
    EXPECT_TRUE(same_bits(deferred.state.snapshots[s].position, at_end.state.snapshots[s].position)) << s;
  }
}

TEST(DeferredKick, ACheckpointTakenWithAKickPendingResumesBitwise) {
  const std::string text = spreadsim::testing::kMiniSpreadScene;
  Simulation ref(parse_scene_string(text, "resume.toml"), 2);  // uninterrupted
  ref.run();
  const std::string ckpt = (std::filesystem::temp_directory_path() /
                            ("spreadsim_deferred_kick_" + std::to_string(::getpid()) + ".h5"))
                               .string();
  Simulation sim(parse_scene_string(text, "resume.toml"), 2);
  sim.advance_steps(1234);
  for (int k = 0; k < 50 && !sim.system().kick_pending(); ++k) sim.advance_steps(1);  // past a check step
  ASSERT_TRUE(sim.system().kick_pending());
  sim.write_checkpoint(ckpt);
  auto restored = Simulation::from_checkpoint(ckpt, 1);
  restored->run();
  std::filesystem::remove(ckpt);
  EXPECT_EQ(restored->system().state_hash(), ref.system().state_hash());
}

}  // namespace
}  // namespace spreadsim
