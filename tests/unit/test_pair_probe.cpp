// The benchmarks' probe of the pair loop (System::probe_pair_passes: the loop stopped after the row walk, the
// packing, the law, and in full, in turn): it must leave the state as it found it, so that the trajectory
// after it is the one without it, bit for bit; and as it restores the springs, a second round gives the same
// owners' sums, bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "../support/mini_spread_scene.hpp"
#include "runtime/run/simulation.hpp"
#include "runtime/scene/scene_parser.hpp"

namespace spreadsim {
namespace {

bool same_sums(const std::vector<PairContacts::OwnerSum>& a, const std::vector<PairContacts::OwnerSum>& b) {
  return a.size() == b.size() &&
         std::memcmp(a.data(), b.data(), a.size() * sizeof(PairContacts::OwnerSum)) == 0;
}

TEST(PairProbe, LeavesTheTrajectoryAsItWasAndARepeatedRoundGivesTheSameSums) {
  for (int threads : {1, 2}) {
    Simulation plain(parse_scene_string(testing::kMiniSpreadScene, "mini.toml"), threads);
    Simulation probed(parse_scene_string(testing::kMiniSpreadScene, "mini.toml"), threads);
    plain.advance_steps(3000);  // into the spread: contacts, walls and the lanes at work
    probed.advance_steps(3000);
    // The System is the test's own object; Simulation hands it out const.
    System& sys = const_cast<System&>(probed.system());
    ASSERT_TRUE(sys.pair_lanes());
    ASSERT_GT(sys.contact_count(), 100u);
    double seconds[4];
    sys.probe_pair_passes(seconds);
    for (double t : seconds) EXPECT_GE(t, 0.0);
    EXPECT_TRUE(std::isfinite(sys.probe_pair_gather()));
    const std::vector<PairContacts::OwnerSum> first_round = sys.pair_contacts().owner_sums();
    sys.probe_pair_passes(seconds);  // from the same springs: the same sums, bit for bit
    EXPECT_TRUE(same_sums(sys.pair_contacts().owner_sums(), first_round)) << threads;
    EXPECT_EQ(sys.state_hash(), plain.system().state_hash()) << threads;
    plain.advance_steps(2000);
    probed.advance_steps(2000);
    EXPECT_EQ(probed.system().state_hash(), plain.system().state_hash()) << threads;
  }
}

}  // namespace
}  // namespace spreadsim
