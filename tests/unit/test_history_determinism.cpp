// Contact history survives neighbour rebuilds, particle reordering and periodic wraps; the state is bitwise
// identical for any thread count. These are the most common bugs of DEM codes, so each has its own test.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "../support/dem_fixture.hpp"
#include "../support/mini_spread_scene.hpp"
#include "runtime/run/simulation.hpp"
#include "runtime/scene/scene_parser.hpp"

using namespace spreadsim;
using namespace spreadsim::testing;

namespace {

// A cohesive, frictional powder falling onto a floor in a periodic box: many contacts that open and close.
// With a drain: particles in the half x > L / 2 that fall below z = 40 um are removed (a stream of removals,
// a few at a time, as at a bed's end).
// materials = 2: a second material with the same parameters that no particle has (the scalar pair loop).
System make_bed(Device& dev, int reorder_every, double skin = 2e-6, bool drain = false,
                bool per_particle = false, int materials = 1) {
  LawSettings s;
  s.gamma = 0.64e-3;
  SystemModel model = make_model(s, 5e-7);
  model.gravity = {0, 0, -9.81};
  model.reorder_every = reorder_every;
  model.skin_m = skin;
  const double L = 0.5e-3;
  if (drain) {
    model.bed_end_x = 0.5 * L;
    model.drop_z = 40e-6;
  }
  model.per_particle_skins = per_particle;
  model.skin_max_m = 4.0 * skin;
  model.box.periodic = {true, true, false};
  model.box.length = {L, L, 0};
  ParticleStore p;
  std::uint64_t state = 99;
  auto rnd = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) * 0x1.0p-53;
  };
  const double spacing = 2.1 * 22e-6;
  const int n_side = static_cast<int>(L / spacing);
  std::uint64_t id = 1;
  for (int k = 0; k < 5; ++k)
    for (int j = 0; j < n_side; ++j)
      for (int i = 0; i < n_side; ++i) {
        const double r = 10e-6 + 12e-6 * rnd();
        add_particle(p, sphere(id++, {(i + 0.5) * spacing, (j + 0.5) * spacing, (k + 0.6) * spacing}, r,
                               {0.4 * (rnd() - 0.5), 0.4 * (rnd() - 0.5), -0.2 * rnd()}));
      }
  WallBody floor = floor_wall(s);
  if (materials == 2) {
    model.material_count = 2;
    model.pair_params.assign(4, model.pair_params.front());
    floor.params.assign(2, floor.params.front());
  }
  return System(dev, model, std::move(p), {floor});
}

}  // namespace

TEST(Determinism, BitwiseIdenticalForOneToFourThreads) {
  std::uint64_t reference = 0;
  for (int threads : {1, 2, 3, 4}) {
    Device dev(threads);
    System sys = make_bed(dev, 1);
    sys.run(1500);
    if (threads == 1) {
      reference = sys.state_hash();
      EXPECT_GT(sys.contact_count(), sys.particles().size() / 2) << "the scene must have contacts";
      EXPECT_GT(sys.rebuilds(), 3u);
    } else {
      EXPECT_EQ(sys.state_hash(), reference) << threads << " threads";
    }
  }
}

TEST(History, SurvivesReordering) {
  // Reordering permutes every particle array and the wall history; with rows in stable-id order the
  // trajectory must be bitwise the same as without reordering.
  Device dev(2);
  System a = make_bed(dev, 1), b = make_bed(dev, 0);
  a.run(1500);
  b.run(1500);
  ASSERT_GT(a.rebuilds(), 3u);
  EXPECT_EQ(a.state_hash(), b.state_hash());
  // and the particle order really differs
  bool differs = false;
  for (std::size_t i = 0; i < a.particles().size(); ++i)
    differs |= a.particles().id[i] != b.particles().id[i];
  EXPECT_TRUE(differs);
}

TEST(History, SurvivesRebuilds) {
  // A rebuild at every step, or a much larger skin (fewer rebuilds), must give the same trajectory bitwise:
  // the history is carried over by id and pairs beyond contact contribute nothing.
  Device dev(2);
  System every = make_bed(dev, 1), normal = make_bed(dev, 1), wide = make_bed(dev, 1, 8e-6);
  for (int i = 0; i < 1500; ++i) {
    every.invalidate_neighbors();
    every.step();
    normal.step();
    wide.step();
  }
  EXPECT_EQ(every.rebuilds(), 1501u);
  EXPECT_LT(wide.rebuilds(), normal.rebuilds());
  EXPECT_EQ(every.state_hash(), normal.state_hash());
  EXPECT_EQ(wide.state_hash(), normal.state_hash());
}

TEST(History, RemovalsBetweenRebuildsGiveTheFullRebuildsTrajectory) {
  // Particles that leave between rebuilds are removed in place (the survivors keep their rows, histories and
  // reverse shares; no search): bitwise the trajectory of a rebuild at every step, for both skin rules.
  for (const bool per_particle : {false, true}) {
    SCOPED_TRACE(per_particle ? "per-particle skins" : "uniform skin");
    Device dev(2);
    System every = make_bed(dev, 1, 2e-6, true, per_particle),
           normal = make_bed(dev, 1, 2e-6, true, per_particle);
    for (int i = 0; i < 3000; ++i) {
      every.invalidate_neighbors();
      every.step();
      normal.step();
    }
    ASSERT_GT(normal.removed_count(), 20u);  // the drain worked
    EXPECT_GT(normal.removal_compactions(), 5u);
    EXPECT_LT(normal.rebuilds(), every.rebuilds() / 5);
    EXPECT_EQ(every.removal_compactions(), 0u);
    EXPECT_EQ(every.removed_count(), normal.removed_count());
    EXPECT_EQ(every.state_hash(), normal.state_hash());
    // The same particles leave at the same steps.
    auto when = [](const System& s) {
      std::vector<std::pair<double, std::uint64_t>> out;
      for (const RemovalRecord& e : s.removed().log) out.emplace_back(e.time_s, e.id);
      std::sort(out.begin(), out.end());
      return out;
    };
    EXPECT_EQ(when(every), when(normal));
  }
}

TEST(History, SurvivesPeriodicWrap) {
  // Two particles in sticking contact slide together across the periodic x boundary. The same pair far from
  // the boundary is the reference: the tangential spring must match (a reset at the wrap would zero it).
  LawSettings s;
  s.mu = 0.8;
  s.mu_r = 0.07;
  s.gamma = 0.64e-3;  // adhesion keeps the pair together
  auto run = [&](double x0, bool check_wrap) {
    SystemModel model = make_model(s, 1e-7);
    model.box.periodic = {true, false, false};
    model.box.length = {1e-3, 0, 0};
    model.skin_m = 1e-6;
    ParticleStore p;
    const double r = 15e-6;
    // overlapping slightly, pressed together by opposite z velocities, moving in +x, with relative spin
    add_particle(p, sphere(1, {x0, 0, 0}, r, {0.1, 0, 0.001}, {0, 100, 0}));
    const double dz = std::sqrt((2 * r - 1e-7) * (2 * r - 1e-7) - 0.09 * r * r);  // 0.1 um overlap
    add_particle(p, sphere(2, {x0 + 0.3 * r, 0, dz}, r, {0.1, 0, -0.001}, {0, -100, 0}));
    Device dev(1);
    System sys(dev, model, std::move(p), {});
    bool wrapped = false;
    for (int i = 0; i < 3000; ++i) {
      sys.step();
      for (std::size_t k = 0; k < 2; ++k) wrapped |= sys.particles().position[k].x < x0 - 1e-4;
    }
    if (check_wrap) {
      EXPECT_TRUE(wrapped) << "the pair did not cross the boundary";
    }
    const ContactHistory* h = sys.pair_history(1, 2);
    EXPECT_NE(h, nullptr);
    return h ? *h : ContactHistory{};
  };
  const ContactHistory near_boundary = run(1e-3 - 10e-6, true);
  const ContactHistory reference = run(0.3e-3, false);
  ASSERT_GT(norm(reference.tangential.spring), 0.0);
  const Vec3 dt = near_boundary.tangential.spring - reference.tangential.spring;
  const Vec3 dr = near_boundary.rolling.spring - reference.rolling.spring;
  EXPECT_LT(norm(dt), 1e-6 * norm(reference.tangential.spring));
  EXPECT_LT(norm(dr), 1e-6 * norm(reference.rolling.spring) + 1e-30);
}

TEST(History, SpreadingSceneDoesNotDependOnTheSkin) {
  // A blade spreads a small cohesive powder (walls, stages, particles falling off the bed end and removed).
  // The skin changes only when the pair list is rebuilt and which far pairs it holds: the trajectory must be
  // bitwise the same (this caught removal at a rebuild-dependent moment).
  const char* scene = spreadsim::testing::kMiniSpreadScene;
  std::uint64_t reference = 0;
  std::uint64_t removed = 0;
  for (const char* skin : {"8.1 um", "5 um", "12 um"}) {
    Simulation sim(parse_scene_string(scene, "mini", {std::string("numerics.skin=\"") + skin + "\""}), 2);
    sim.run();
    ASSERT_TRUE(sim.done());
    if (reference == 0) {
      reference = sim.system().state_hash();
      removed = sim.system().removed_count();
      EXPECT_GT(removed, 0u) << "the scene should push particles off the bed";
    } else {
      EXPECT_EQ(sim.system().state_hash(), reference) << "skin " << skin;
      EXPECT_EQ(sim.system().removed_count(), removed);
    }
  }
}

TEST(Determinism, SpreadingSceneIsBitwiseIdenticalForOneAndTwoThreads) {
  // The whole runner (stages, walls, tools, removal, packing evaluation) at 1 and 2 threads.
  std::uint64_t hash[2] = {0, 0};
  PackingField field[2];
  for (int t = 1; t <= 2; ++t) {
    Simulation sim(parse_scene_string(spreadsim::testing::kMiniSpreadScene, "mini"), t);
    sim.run();
    ASSERT_TRUE(sim.done());
    hash[t - 1] = sim.system().state_hash();
    field[t - 1] = sim.evaluate_packing();
  }
  EXPECT_EQ(hash[0], hash[1]);
  ASSERT_EQ(field[0].packing_fraction.size(), field[1].packing_fraction.size());
  EXPECT_EQ(0, std::memcmp(field[0].packing_fraction.data(), field[1].packing_fraction.data(),
                           field[0].packing_fraction.size() * sizeof(double)));
  EXPECT_EQ(0, std::memcmp(field[0].layer_height_m.data(), field[1].layer_height_m.data(),
                           field[0].layer_height_m.size() * sizeof(double)));
}

TEST(PairKernel, SimdLanesGiveTheScalarLoopsTrajectoryBitwise) {
  // The cohesive bed (one material, the linear law): the lanes run; the same bed with a second material of
  // the same parameters that no particle has runs the scalar loop (the lanes hold one parameter set), and
  // must give the same state, bit for bit, at 1 and 2 threads (kernels/laws/contact_lanes.hpp).
  for (int threads : {1, 2}) {
    Device dev(threads);
    System lanes = make_bed(dev, 1), scalar = make_bed(dev, 1, 2e-6, false, false, 2);
    ASSERT_TRUE(lanes.pair_lanes());
    ASSERT_FALSE(scalar.pair_lanes());
    lanes.run(1500);
    scalar.run(1500);
    EXPECT_GT(lanes.contact_count(), lanes.particles().size() / 2) << "the scene must have contacts";
    EXPECT_EQ(lanes.state_hash(), scalar.state_hash()) << threads << " threads";
  }
}

TEST(PairKernel, SimdLanesGiveTheScalarLoopsTrajectoryOnSpreadingScenes) {
  // The whole runner with the pair law in lanes and with the scalar loop (the scene with a second material of
  // the same parameters that no particle has, which the lanes do not hold): the blade scene (a box
  // tool, the piston, removal at the bed's end), the same with a counter-rotating roller and the freeze
  // (rotating walls, sleepers whose wall contacts give loads alone), and the blade scene with the
  // Hertz-Mindlin law (the peers' spreading comparison's): bitwise the same state, field and loads.
  const std::string roller = spreadsim::testing::with_tool(spreadsim::testing::kMiniSpreadScene, R"([[tool]]
kind = "roller"
name = "roller"
diameter = "0.6 mm"
segments = 40
gap = "80 um"
end_x = "1.0 mm"
[tool.motion]
omega = "-300 rpm"
[tool.surface]
friction = 0.8
rolling_spin = "relative"

[numerics]
freeze_quiet_time = "0.05 ms"

)");
  const std::vector<std::string> hertz = {"contact.normal_law=\"hertz_mindlin\"",
                                          "material.ti64.young_modulus=\"0.2 MPa\""};
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
      {spreadsim::testing::kMiniSpreadScene, {}},
      {roller, {}},
      {spreadsim::testing::kMiniSpreadScene, hertz}};
  for (const auto& [scene, overrides] : cases) {
    std::uint64_t hash[2] = {0, 0};
    std::vector<double> phi[2], loads[2];
    std::size_t asleep = 0;
    for (int lanes = 0; lanes < 2; ++lanes) {
      const std::string spare = "\n[[material]]\nname = \"spare\"\nsurface_energy = \"0.64 mJ/m^2\"\n" +
                                std::string(overrides.empty() ? "" : "young_modulus = \"0.2 MPa\"\n");
      Simulation sim(parse_scene_string(lanes == 1 ? scene : scene + spare, "mini", overrides), 2);
      ASSERT_EQ(sim.system().pair_lanes(), lanes == 1);
      sim.run();
      ASSERT_TRUE(sim.done());
      hash[lanes] = sim.system().state_hash();
      phi[lanes] = sim.evaluate_packing().packing_fraction;
      for (const ToolSeries& t : sim.tool_series())
        for (std::size_t k = 0; k < t.force_n.size(); ++k)
          loads[lanes].insert(loads[lanes].end(), {t.force_n[k].x, t.force_n[k].z, t.torque_nm[k].y});
      asleep = sim.system().asleep_count();
    }
    EXPECT_EQ(hash[0], hash[1]);
    EXPECT_EQ(phi[0], phi[1]);
    EXPECT_EQ(loads[0], loads[1]);  // the bodies' loads (the fixed-point sums of the wall reactions)
    EXPECT_TRUE(std::any_of(loads[1].begin(), loads[1].end(), [](double f) { return f != 0.0; }));
    if (overrides.empty()) {  // (the soft Hertz bed is not quiet by the end of this short run)
      EXPECT_GT(asleep, 0u) << "the freeze must have sleepers at the end (their loads-only wall contacts)";
    }
  }
}

// numerics.pair_precision = "mixed" (the pair law's lanes in float): still the same bits at 1 and 2 threads
// (the sums, their order and the stored springs stay double), a trajectory of its own (the law's results are
// rounded), and over the first 500 steps (the fill's first contacts) positions within 1e-5 of the smallest
// radius of the double run's (measured: 7e-12 m, 3e-7 of it); by 1000 steps the impacts have parted the two
// runs by 3 um, by 1500 by 0.3 mm, as any two trajectories of a granular flow part (the measured effect on
// the study's layers: benchmarks/README.md, "Mixed precision in the pair lanes").
TEST(PairKernel, MixedPrecisionLanesAreDeterministicAndCloseToDouble) {
  auto make = [](bool mixed, int threads) {
    return std::make_unique<Simulation>(parse_scene_string(spreadsim::testing::kMiniSpreadScene, "mini",
                                                           {mixed ? "numerics.pair_precision=\"mixed\""
                                                                  : "numerics.pair_precision=\"double\""}),
                                        threads);
  };
  std::unique_ptr<Simulation> sim[2] = {make(false, 2), make(true, 2)};
  ASSERT_FALSE(sim[0]->system().pair_lanes_mixed());
  ASSERT_TRUE(sim[1]->system().pair_lanes_mixed());
  for (auto& s : sim) s->advance_steps(500);
  const ParticleStore& a = sim[0]->system().particles();
  const ParticleStore& b = sim[1]->system().particles();
  ASSERT_EQ(a.size(), b.size());
  std::map<std::uint64_t, std::size_t> row_of_id;  // (the runs reorder their particles by position)
  for (std::size_t k = 0; k < b.size(); ++k) row_of_id[b.id[k]] = k;
  double worst = 0.0, r_min = 1.0;
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(row_of_id.count(a.id[i]), 1u);
    const std::size_t k = row_of_id[a.id[i]];
    worst = std::max(worst, norm(a.position[i] - b.position[k]));
    differ += a.position[i].x != b.position[k].x;
    r_min = std::min(r_min, a.radius[i]);
  }
  EXPECT_GT(differ, 0u);  // the law's rounding shows
  EXPECT_LT(worst, 1e-5 * r_min);
  std::uint64_t hash[2] = {0, 0};
  for (int threads = 1; threads <= 2; ++threads) {
    std::unique_ptr<Simulation> run = make(true, threads);
    run->run();
    ASSERT_TRUE(run->done());
    hash[threads - 1] = run->system().state_hash();
  }
  EXPECT_EQ(hash[0], hash[1]);
  sim[0]->run();
  EXPECT_NE(sim[0]->system().state_hash(), hash[0]);
}
