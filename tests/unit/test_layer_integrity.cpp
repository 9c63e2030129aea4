// Layer integrity: what is measured must be the layer. Deep but physical overlaps are reported,
// not stopped; interpenetration stops with a cause that matches; particles on a tool or lying loose above the
// bed are left out of the field; the removal box holds the tools; the fill never places particles where they
// would be removed; empty and degenerate scenes are refused; a co-rotating particle feels no rolling moment
// in the relative-spin variant.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "../support/dem_fixture.hpp"
#include "../support/floor_box_scene.hpp"
#include "../support/mini_spread_scene.hpp"
#include "runtime/io/json.hpp"
#include "runtime/run/simulation.hpp"
#include "runtime/scene/scene_parser.hpp"
#include "runtime/setup/powder.hpp"

using namespace spreadsim;

namespace {

// A small sphere (r = 10 um) on a large one (r = 40 um) on the floor, under a blade whose bottom face
// descends at 1 mm/s: a rigid tool squeezing a particle into a wedge (the jam once seen in the
// headline scene).
std::string jam_scene(int steps) {
  spreadsim::testing::FloorBoxScene scene;
  scene.name = "jam";
  scene.adhesion = false;
  scene.fixed_steps = steps;
  scene.spheres_um = "[250, 250, 40, 40], [250, 250, 90, 10]";
  scene.tail = R"([[tool]]
kind = "blade"
name = "press"
thickness = "0.2 mm"
height = "0.2 mm"
gap = "101 um"
start_x = "0.35 mm"
end_x = "1.35 mm"
[tool.motion]
velocity = ["0 m/s", "0 m/s", "-1 mm/s"]
[tool.surface]
surface_energy = 0
)";
  return scene.toml();
}

}  // namespace

TEST(LayerIntegrity, DeepOverlapUnderAToolIsReportedNotStopped) {
  // 18.6 ms of descent: 18.6 um pressed into three contacts in series; the small sphere's contact with the
  // large one ends deeper than 0.5 of its radius (the old guard's limit) but its centre stays outside the
  // large one.
  Simulation sim(parse_scene_string(jam_scene(15000), "jam.toml"), 1);
  ASSERT_NO_THROW(sim.run());
  EXPECT_TRUE(sim.status().complete);
  const OverlapStatistics st = sim.system().overlap_statistics();
  EXPECT_GT(st.max, 0.5);
  EXPECT_LT(st.max, 1.0);
  EXPECT_GE(st.contacts, 3u);  // floor-large, large-small, small-blade
  EXPECT_GE(sim.overlap_max_run(), st.max);
}

TEST(LayerIntegrity, InterpenetrationUnderAToolStopsAsASlowSqueeze) {
  Simulation sim(parse_scene_string(jam_scene(60000), "jam.toml"), 1);
  try {
    sim.run();
    FAIL() << "the small sphere was pressed through the large one without a stop";
  } catch (const NumericalFailure& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("interpenetrate"), std::string::npos) << m;
    EXPECT_NE(m.find("slow squeeze"), std::string::npos) << m;
    EXPECT_NE(m.find("particles 1 and 2"), std::string::npos) << m;
  }
}

namespace {

// The sphere of the bed's row at (x, y) um: "[x, y, 40, 40], ". Appended piece by piece: GCC 12 warns
// (-Wrestrict, a false positive of its std::string operator+) for "[" + std::to_string(...).
void append_bed_sphere(std::string& rows, int x_um, int y_um) {
  rows += '[';
  rows += std::to_string(x_um);
  rows += ", ";
  rows += std::to_string(y_um);
  rows += ", 40, 40], ";
}

// A one-layer bed of 50 um spheres resting on the floor (touching it), optionally a grain 1 mm above it and a
// grain held by a blade's bottom face (touching the blade, not the bed).
std::string bed_scene(bool loose_grain, bool grain_on_tool, const std::string& exclude) {
  std::string rows;
  for (int ix = 0; ix < 5; ++ix)
    for (int iy = 0; iy < 5; ++iy) append_bed_sphere(rows, 50 + 100 * ix, 50 + 100 * iy);
  if (loose_grain) rows += "[250, 250, 1040, 30], ";
  if (grain_on_tool) rows += "[150, 150, 370, 30], ";
  spreadsim::testing::FloorBoxScene scene;
  scene.name = "bed";
  scene.spheres_um = rows;
  scene.packing_keys = "voxel_size = \"5 um\"\nexclude = \"" + exclude + "\"\n";
  scene.tail = R"([[tool]]
kind = "blade"
name = "blade"
thickness = "0.2 mm"
height = "0.1 mm"
gap = "400 um"
start_x = "0.3 mm"
end_x = "1.3 mm"
[tool.motion]
velocity = ["0 m/s", "0 m/s", "0 m/s"]
)";
  return scene.toml();
}

}  // namespace

TEST(LayerIntegrity, LooseGrainAndToolGrainAreLeftOutOfTheLayer) {
  const Simulation bare(parse_scene_string(bed_scene(false, false, "tool_and_detached"), "bed.toml"), 1);
  const Simulation dusty(parse_scene_string(bed_scene(true, true, "tool_and_detached"), "bed.toml"), 1);
  const Simulation::LayerReport a = bare.evaluate_layer(), b = dusty.evaluate_layer();
  EXPECT_EQ(a.excluded_on_tool + a.excluded_detached, 0u);
  EXPECT_EQ(b.excluded_on_tool, 1u);
  EXPECT_EQ(b.excluded_detached, 1u);
  const double grain_mass = 4430.0 * 4.0 / 3.0 * M_PI * std::pow(30e-6, 3);
  EXPECT_NEAR(b.excluded_detached_mass_kg, grain_mass, 1e-12 * grain_mass);
  EXPECT_NEAR(b.excluded_on_tool_mass_kg, grain_mass, 1e-12 * grain_mass);
  // The layer's numbers are those of the bed alone.
  EXPECT_EQ(b.field.mean_layer_height_m, a.field.mean_layer_height_m);
  EXPECT_EQ(b.field.packing_fraction_mean, a.field.packing_fraction_mean);
  EXPECT_EQ(b.field.packing_fraction_std, a.field.packing_fraction_std);
  EXPECT_NEAR(a.field.mean_layer_height_m, 80e-6, 5e-6);
  // Without the exclusion the grain 1 mm up sets its bin's height (and so H): what the issue saw.
  const Simulation raw(parse_scene_string(bed_scene(true, true, "none"), "bed.toml"), 1);
  EXPECT_GT(raw.evaluate_layer().field.mean_layer_height_m, a.field.mean_layer_height_m + 30e-6);
  // "tool" leaves the loose grain in.
  const Simulation tool_only(parse_scene_string(bed_scene(true, true, "tool"), "bed.toml"), 1);
  const Simulation::LayerReport t = tool_only.evaluate_layer();
  EXPECT_EQ(t.excluded_on_tool, 1u);
  EXPECT_EQ(t.excluded_detached, 0u);
}

namespace {
// The bed scene with one 80 um grain per 100 um bin of the columns listed (x in [100 ix, 100 ix + 100) um).
std::string bed_with_columns(const std::vector<int>& columns, const std::string& packing_extra = "") {
  std::string rows;
  for (int ix : columns)
    for (int iy = 0; iy < 5; ++iy) append_bed_sphere(rows, 50 + 100 * ix, 50 + 100 * iy);
  std::string scene = bed_scene(false, false, "tool_and_detached");
  const std::size_t at = scene.find("xyzr = [");
  return scene.substr(0, at) + "xyzr = [" + rows +
         "]\n[packing]\nbin_size = \"100 um\"\nvoxel_size = \"5 um\"\n" + packing_extra;
}
}  // namespace

TEST(LayerIntegrity, ColumnProfilesShowWhereTheLayerStarves) {
  // The bed's last column (x in [400, 500) um) is empty: its solid volume per area is 0 < half the mean, and
  // the thin run reaches the window's end over one bin (the default minimum: 10 % of 0.5 mm, at least a bin).
  const Simulation sim(parse_scene_string(bed_with_columns({0, 1, 2, 3}), "starved.toml"), 1);
  const PackingField f = sim.evaluate_packing();
  ASSERT_EQ(f.column_effective_depth_m.size(), 5u);
  EXPECT_GT(f.column_effective_depth_m[0], 0.0);
  EXPECT_EQ(f.column_effective_depth_m[4], 0.0);
  EXPECT_NEAR(f.starved_from_x_m, 400e-6, 1e-12);
  EXPECT_NEAR(f.thin_from_x_m, 400e-6, 1e-12);
  const Simulation full(parse_scene_string(bed_scene(false, false, "none"), "bed.toml"), 1);
  EXPECT_TRUE(std::isnan(full.evaluate_packing().starved_from_x_m));
  EXPECT_TRUE(std::isnan(full.evaluate_packing().thin_from_x_m));
  // Two empty columns at the end: starved from the first of them.
  const Simulation two(parse_scene_string(bed_with_columns({0, 1, 2}), "starved2.toml"), 1);
  EXPECT_NEAR(two.evaluate_packing().starved_from_x_m, 300e-6, 1e-12);
  // A longer minimum than the empty tail: thin at the end, but not starved.
  const Simulation strict(
      parse_scene_string(bed_with_columns({0, 1, 2, 3}, "starved_min_length = \"200 um\"\n"), "strict.toml"),
      1);
  const PackingField fs = strict.evaluate_packing();
  EXPECT_TRUE(std::isnan(fs.starved_from_x_m));
  EXPECT_NEAR(fs.thin_from_x_m, 400e-6, 1e-12);
}

TEST(LayerIntegrity, APatchyLayerIsThinSomewhereButNotStarved) {
  // An empty column in the middle (x in [100, 200) um) and the layer goes on to the window's end: the blade's
  // patchy layers, not a pile that ran out.
  const Simulation patchy(parse_scene_string(bed_with_columns({0, 2, 3, 4}), "patchy.toml"), 1);
  const PackingField f = patchy.evaluate_packing();
  EXPECT_NEAR(f.thin_from_x_m, 100e-6, 1e-12);
  EXPECT_TRUE(std::isnan(f.starved_from_x_m));
}

TEST(LayerIntegrity, StarvedMinLengthMustNotBeNegative) {
  try {
    (void)parse_scene_string(bed_with_columns({0, 1}, "starved_min_length = \"-1 um\"\n"), "neg.toml");
    FAIL() << "a negative starved_min_length was accepted";
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("starved_min_length"), std::string::npos) << e.what();
  }
}

TEST(LayerIntegrity, RandomFillIsDenseDeterministicAndInsideItsBox) {
  PowderSpec ps;
  ps.count = 4000;
  const std::vector<double> radii = generate_radii(7, ps.count, ps);
  double volume = 0.0;
  for (double r : radii) volume += 4.0 / 3.0 * M_PI * r * r * r;
  const Vec3 lo{-1e-3, 0.0, -2e-3};
  const double height = volume / (1e-3 * 0.3e-3 * 0.2);  // 20 % solid
  const Vec3 hi{0.0, 0.3e-3, -2e-3 + height};
  const std::vector<Vec3> at = allocate_random_sequential(7, radii, lo, hi, true);
  const std::vector<Vec3> again = allocate_random_sequential(7, radii, lo, hi, true);
  for (std::size_t i = 0; i < at.size(); ++i)
    EXPECT_TRUE(at[i].x == again[i].x && at[i].y == again[i].y && at[i].z == again[i].z) << i;
  for (std::size_t i = 0; i < at.size(); ++i) {
    EXPECT_GE(at[i].x - radii[i], lo.x);
    EXPECT_LE(at[i].x + radii[i], hi.x);
    EXPECT_GE(at[i].z - radii[i], lo.z);
    EXPECT_LE(at[i].z + radii[i], hi.z);
    EXPECT_GE(at[i].y, lo.y);
    EXPECT_LT(at[i].y, hi.y);
  }
  // No two overlap (periodic in y), checked by brute force.
  std::size_t overlaps = 0;
  for (std::size_t i = 0; i < at.size(); ++i)
    for (std::size_t j = i + 1; j < at.size(); ++j) {
      Vec3 d = at[j] - at[i];
      d.y -= 0.3e-3 * std::round(d.y / 0.3e-3);
      overlaps += norm(d) < radii[i] + radii[j];
    }
  EXPECT_EQ(overlaps, 0u);
}

TEST(LayerIntegrity, EveryParticleOfEveryShippedScenesFillIsPresent) {
  // The study's large scenes (105,000 particles) lost particles above the domain top before the first step.
  for (const char* file : {"thick_layer.toml", "roller_counter_rotation.toml", "blade.toml"})
    for (int seed : {1, 2, 3}) {
      std::vector<std::string> sets{"scene.seed=" + std::to_string(seed)};
      if (std::string(file) == "roller_counter_rotation.toml") {
        // the 20 mm roller of family 8 with its 105,000 particles
        sets.push_back("tool.roller.diameter=\"20 mm\"");
        sets.push_back("powder.count=105000");
        sets.push_back("geometry.reservoir_length=\"2 mm\"");
        sets.push_back("geometry.reservoir_depth=\"2.5 mm\"");
      }
      const SceneSpec spec = parse_scene_file(std::string(SPREADSIM_SOURCE_DIR) + "/scenes/" + file, sets);
      const Simulation sim(spec, 2);
      EXPECT_EQ(sim.system().particles().size(), static_cast<std::size_t>(spec.powder->count))
          << file << " seed " << seed;
      EXPECT_EQ(sim.system().removed_count(), 0u) << file << " seed " << seed;
      double top = -1e300;
      for (const Vec3& x : sim.system().particles().position) top = std::max(top, x.z);
      // the removal box the run uses: an "auto" top rises above the fill's column (the grid fill's is tall)
      EXPECT_LT(top, sim.spec().geometry.domain_top_z_m) << file << " seed " << seed;
    }
}

TEST(LayerIntegrity, RemovalBoxHoldsEveryTool) {
  // The 10 mm roller reaches z = 10.1 mm: the automatic domain top lies above it with a margin.
  const SceneSpec s =
      parse_scene_file(std::string(SPREADSIM_SOURCE_DIR) + "/scenes/roller_counter_rotation.toml", {});
  EXPECT_GT(s.geometry.domain_top_z_m, 10.1e-3 + 2e-3);
  // An explicit top through the roller is refused with the tool's height.
  try {
    parse_scene_file(std::string(SPREADSIM_SOURCE_DIR) + "/scenes/roller_counter_rotation.toml",
                     {"geometry.domain_top_z=\"10 mm\""});
    FAIL() << "a domain top through the roller was accepted";
  } catch (const SceneError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("geometry.domain_top_z"), std::string::npos) << m;
    EXPECT_NE(m.find("cuts through tool 'roller'"), std::string::npos) << m;
  }
}

TEST(LayerIntegrity, ToolEndingOverTheWindowIsRefused) {
  try {
    parse_scene_file(std::string(SPREADSIM_SOURCE_DIR) + "/scenes/roller_counter_rotation.toml",
                     {"tool.roller.end_x=\"10 mm\""});
    FAIL() << "a roller ending over the window was accepted";
  } catch (const SceneError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("tool.roller.end_x"), std::string::npos) << m;
    EXPECT_NE(m.find("evaluated under the tool"), std::string::npos) << m;
  }
}

TEST(LayerIntegrity, EmptyAndDegenerateScenesAreRefused) {
  // An empty file parses to the defaults, which hold nothing to simulate: refused at set-up.
  try {
    const Simulation sim(parse_scene_string("", "empty.toml"), 1);
    FAIL() << "an empty scene was built";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("empty.toml: error: the scene has no particles"), std::string::npos)
        << e.what();
  }
  // A window shorter than one bin has no bins.
  try {
    parse_scene_file(std::string(SPREADSIM_SOURCE_DIR) + "/scenes/roller_counter_rotation.toml",
                     {"packing.window_length=\"50 um\""});
    FAIL() << "a window of zero bins was accepted";
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("packing.window_length"), std::string::npos) << e.what();
  }
}

// The pile is checked when the blade's contact line passes the window's end: 300 particles leave a pile in
// front of it, 80 do not (the scene asked for too little powder: flagged). Every particle is accounted for.
TEST(LayerIntegrity, PileThatRunsOutIsFlaggedAndOneThatLastsIsNot) {
  auto run = [](int count) {
    auto sim =
        std::make_unique<Simulation>(parse_scene_string(spreadsim::testing::kMiniSpreadScene, "mini.toml",
                                                        {"powder.count=" + std::to_string(count)}),
                                     1);
    sim->run();
    return sim;
  };
  const auto lasting = run(300), short_pile = run(80);
  for (const auto* s : {lasting.get(), short_pile.get()}) {
    ASSERT_TRUE(s->status().complete);
    EXPECT_TRUE(s->pile_check().checked);
    EXPECT_GE(s->pile_check().contact_x_m, 0.5e-3);  // the window ends at 0.5 mm
    EXPECT_EQ(s->system().particles().size() + s->system().removed_count(), s->info().particles);
    EXPECT_EQ(s->system().removed().count[static_cast<int>(RemovalCause::Top)], 0u);
  }
  EXPECT_FALSE(lasting->status().pile_exhausted);
  EXPECT_GT(lasting->pile_check().solid_volume_m3, lasting->pile_check().needed_volume_m3);
  EXPECT_TRUE(short_pile->status().pile_exhausted);
  EXPECT_LT(short_pile->pile_check().solid_volume_m3, short_pile->pile_check().needed_volume_m3);
}

// A run stopped while the tool is still short of the window's end says so in /summary (its layer fields
// describe powder the tool has not spread); the same run carried to the end says the tool passed.
TEST(LayerIntegrity, SummarySaysWhetherTheToolPassedTheWindow) {
  Simulation sim(parse_scene_string(spreadsim::testing::kMiniSpreadScene, "mini.toml", {}), 1);
  while (sim.stage() != Stage::Spread && !sim.done()) sim.advance_steps(100);
  ASSERT_EQ(sim.stage(), Stage::Spread);
  sim.advance_time(1e-3);  // 0.1 mm of travel: the blade is still before the window
  const std::string dir = ::testing::TempDir() + "spreadsim_tool_passed_" + std::to_string(::getpid());
  auto passed = [&] {
    sim.write_result(dir);
    const Json s = read_json_file(dir + "/summary.json");
    EXPECT_EQ(s.at("tool_count"), 1);
    return s.at("tool_passed_window").get<bool>();
  };
  EXPECT_FALSE(sim.pile_check().checked);
  EXPECT_FALSE(passed());
  // The same moment as a max_time stop: the reason names the stage it stopped in.
  Simulation stopped(
      parse_scene_string(spreadsim::testing::kMiniSpreadScene, "mini.toml",
                         {"stages.max_time=\"" + std::to_string(sim.system().time_s()) + " s\""}),
      1);
  stopped.run();
  EXPECT_FALSE(stopped.status().complete);
  EXPECT_EQ(stopped.status().stop_reason, "max_time reached in stage spread");
  sim.run();
  ASSERT_TRUE(sim.status().complete);
  EXPECT_TRUE(passed());
  std::filesystem::remove_all(dir);
}

// The state hash (a checkpoint's integrity check) covers everything a step reads: the wall-contact history
// and the stick flags too. A sphere sliding on the floor has a wall spring; restoring its state
// without that history, or with one stick flag flipped, must change the hash.
TEST(LayerIntegrity, StateHashSeesWallHistoryAndStickFlags) {
  using namespace spreadsim::testing;
  Device dev(1);
  const LawSettings s;
  System a = sphere_on_floor(dev, s, 20e-6, {1e-3, 0, 0}, {});
  a.run(50);
  const std::vector<WallHistoryRecord> walls = a.export_wall_history();
  ASSERT_EQ(walls.size(), 1u);
  auto restored = [&](const std::vector<WallHistoryRecord>& w) {
    System b = sphere_on_floor(dev, s, 20e-6, {1e-3, 0, 0}, {});
    b.import_state(a.particles(), a.time_s(), a.steps_done(), a.removed(), a.export_pair_history(), w);
    return b.state_hash();
  };
  EXPECT_EQ(restored(walls), a.state_hash());
  EXPECT_NE(restored({}), a.state_hash());
  std::vector<WallHistoryRecord> flipped = walls;
  flipped[0].history.rolling.stuck = !flipped[0].history.rolling.stuck;
  EXPECT_NE(restored(flipped), a.state_hash());
}

// Each removal is counted under the place the particle left by: over the top, off the bed's end, behind the
// reservoir's rear wall (thrown back off a tool where the scene has no floor: a run of 2026-12-20
// found one under "other"), or elsewhere. Four particles, one beyond each bound, removed on the first step.
TEST(LayerIntegrity, EveryRemovalNamesWhereThePowderLeft) {
  using namespace spreadsim::testing;
  LawSettings s;
  SystemModel model = make_model(s, 1e-7);
  model.keep_lo = {-4e-3, -1e300, -3e-3};
  model.keep_hi = {12.5e-3, 1e300, 10e-3};
  model.bed_end_x = 12e-3;
  model.drop_z = 0.0;
  model.reservoir_rear_x = -1e-3;
  ParticleStore p;
  const double r = 20e-6;
  add_particle(p, sphere(1, {2e-3, 0.0, 11e-3}, r));      // above the domain's top
  add_particle(p, sphere(2, {12.2e-3, 0.0, -1e-3}, r));   // fallen below the substrate past the bed's end
  add_particle(p, sphere(3, {-2e-3, 0.0, -3.5e-3}, r));   // fallen behind the reservoir's rear wall
  add_particle(p, sphere(4, {0.5e-3, 0.0, -3.5e-3}, r));  // below the floor in front of it: elsewhere
  add_particle(p, sphere(5, {0.5e-3, 0.0, 1e-3}, r));     // stays
  Device dev(1);
  System sys(dev, model, std::move(p), {floor_wall(s, -5e-3)});
  sys.run(1);
  const RemovalTally& removed = sys.removed();
  ASSERT_EQ(removed.log.size(), 4u);
  EXPECT_EQ(removed.total_count(), 4u);
  EXPECT_EQ(sys.particles().size(), 1u);
  const RemovalCause want[] = {RemovalCause::Top, RemovalCause::BedEnd, RemovalCause::BehindReservoir,
                               RemovalCause::Other};
  for (const RemovalRecord& e : removed.log) {
    ASSERT_GE(e.id, 1u);
    ASSERT_LE(e.id, 4u);
    EXPECT_EQ(e.cause, want[e.id - 1]) << "id " << e.id;
  }
  for (int k = 0; k < kRemovalCauses; ++k) EXPECT_EQ(removed.count[k], 1u) << kRemovalCauseNames[k];
  const double m = 4430.0 * 4.0 / 3.0 * M_PI * std::pow(r, 3);
  EXPECT_NEAR(removed.total_mass_kg(), 4.0 * m, 1e-9 * m);
}
