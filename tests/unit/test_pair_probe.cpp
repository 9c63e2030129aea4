// The benchmarks' probe of the pair loop (System::probe_pair_loop: the loop stopped after the row walk, the
// packing, the law, or in full): it must leave the state as it found it, so that the trajectory after it is
// the one without it, bit for bit; and as it evaluates on a copy of the springs, a full probe repeated after
// any others gives the same owners' sums, bit for bit.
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

TEST(PairProbe, LeavesTheTrajectoryAsItWasAndARepeatedFullPassGivesTheSameSums) {
  for (int threads : {1, 2}) {
    Simulation plain(parse_scene_string(testing::kMiniSpreadScene, "mini.toml"), threads);
    Simulation probed(parse_scene_string(testing::kMiniSpreadScene, "mini.toml"), threads);
    plain.advance_steps(3000);  // into the spread: contacts, walls and the lanes at work
    probed.advance_steps(3000);
    // The System is the test's own object; Simulation hands it out const.
    System& sys = const_cast<System&>(probed.system());
    ASSERT_TRUE(sys.pair_lanes());
    ASSERT_GT(sys.contact_count(), 100u);
    sys.probe_pair_loop(PairLoopStop::Full);
    const std::vector<PairContacts::OwnerSum> first_full = sys.pair_contacts().owner_sums();
    for (PairLoopStop stop : {PairLoopStop::Walk, PairLoopStop::Pack, PairLoopStop::Law, PairLoopStop::Full,
                              PairLoopStop::Walk}) {
      EXPECT_GE(sys.probe_pair_loop(stop), 0.0);
      EXPECT_TRUE(std::isfinite(sys.probe_pair_gather()));
    }
    EXPECT_FALSE(same_sums(sys.pair_contacts().owner_sums(), first_full))
        << "a walk alone leaves the sums zero";
    sys.probe_pair_loop(PairLoopStop::Full);
    EXPECT_TRUE(same_sums(sys.pair_contacts().owner_sums(), first_full)) << threads;
    EXPECT_EQ(sys.state_hash(), plain.system().state_hash()) << threads;
    plain.advance_steps(2000);
    probed.advance_steps(2000);
    EXPECT_EQ(probed.system().state_hash(), plain.system().state_hash()) << threads;
  }
}

}  // namespace
}  // namespace spreadsim
