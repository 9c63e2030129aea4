// The freeze of settled particles (numerics.freeze): a sleeper is held at a state whose force
// imbalance the criterion bounds (checked against the analytic rest position on a linear spring), it wakes
// for a falling partner and for an approaching tool, and a frozen run stays bitwise the same for any thread
// count, across a checkpoint, and whatever the output settings.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "../support/floor_box_scene.hpp"
#include "../support/mini_spread_scene.hpp"
#include "runtime/engine/walls.hpp"
#include "runtime/run/simulation.hpp"
#include "runtime/scene/scene_parser.hpp"

using namespace spreadsim;

namespace {

constexpr double kRadius = 40e-6, kDensity = 4430.0, kStiffness = 0.34, kG = 9.81;
constexpr double kFreezeSpeed = 2e-4;
constexpr int kCheckEvery = 25;

// Spheres of 40 um without adhesion on the floor of a periodic box, the freeze on (quiet 0.5 ms, checks every
// 25 steps); `rows` are [x, y, z, r] in um; `extra` is appended (a tool, more numerics keys).
std::string freeze_scene(const std::string& rows, int steps, bool freeze, const std::string& extra = "") {
  spreadsim::testing::FloorBoxScene scene;
  scene.name = "freeze";
  scene.adhesion = false;
  scene.fixed_steps = steps;
  scene.spheres_um = rows;
  scene.tail = std::string("[numerics]\nfreeze = ") + (freeze ? "true" : "false") +
               "\nfreeze_speed = \"0.2 mm/s\"\nfreeze_quiet_time = \"0.5 ms\"\nfreeze_check_every = 25\n" +
               extra;
  return scene.toml();
}

// A blade whose bottom face starts 200 um above the floor and descends at 5 mm/s (the jam scene's geometry).
constexpr double kBladeGap = 200e-6, kBladeSpeed = 5e-3;
const std::string kDescendingBlade = R"(freeze_body_margin = "5 um"
[[tool]]
kind = "blade"
name = "press"
thickness = "0.2 mm"
height = "0.2 mm"
gap = "200 um"
start_x = "0.35 mm"
end_x = "1.35 mm"
[tool.motion]
velocity = ["0 m/s", "0 m/s", "-5 mm/s"]
[tool.surface]
surface_energy = 0
)";

double mass() { return kDensity * 4.0 / 3.0 * M_PI * kRadius * kRadius * kRadius; }

// The criterion bounds a sleeper's net force by m x (the acceleration that reaches the freeze speed in one
// check interval): on a linear spring its position is within that force / k of the rest position.
double position_tolerance(const Simulation& sim, int springs_in_series) {
  const double dv_max = kFreezeSpeed / (kCheckEvery * sim.info().dt_s);
  return springs_in_series * mass() * dv_max / kStiffness;
}

std::size_t index_of(const ParticleStore& p, std::uint64_t id) {
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.id[i] == id) return i;
  return SIZE_MAX;
}

}  // namespace

TEST(Freeze, ASettledSphereSleepsWithinTheCriterionOfItsRestPosition) {
  // Dropped from 1 um above the floor; it bounces, settles and falls asleep.
  Simulation sim(parse_scene_string(freeze_scene("[250, 250, 41, 40]", 20000, true), "freeze.toml"), 1);
  sim.run();
  const ParticleStore& p = sim.system().particles();
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p.asleep[0], 1);
  EXPECT_EQ(p.velocity[0].x, 0.0);
  EXPECT_EQ(p.velocity[0].z, 0.0);
  EXPECT_EQ(p.angular_velocity[0].y, 0.0);
  const double z_rest = kRadius - mass() * kG / kStiffness;  // m g = k delta
  EXPECT_NEAR(p.position[0].z, z_rest, position_tolerance(sim, 1))
      << "rest overlap " << mass() * kG / kStiffness << " m";
  EXPECT_EQ(sim.system().asleep_count(), 1u);
}

TEST(Freeze, AFallingPartnerWakesASleeperAndBothComeToTheStackedRest) {
  // The lower sphere starts at rest on the floor (its spring relaxed: it sinks, settles, sleeps within a few
  // ms); the upper one falls from 400 um after it has slept and lands on it at about 7 cm/s.
  const std::string rows = "[250, 250, 40, 40], [250, 250, 400, 40]";
  Simulation sim(parse_scene_string(freeze_scene(rows, 60000, true), "freeze.toml"), 2);
  // Before the landing: the lower sphere sleeps.
  sim.advance_time(6e-3);
  const ParticleStore& p = sim.system().particles();
  const std::size_t lower = index_of(p, 1), upper = index_of(p, 2);
  ASSERT_NE(lower, SIZE_MAX);
  ASSERT_NE(upper, SIZE_MAX);
  ASSERT_EQ(p.asleep[index_of(p, 1)], 1) << "the lower sphere should sleep before the upper one lands";
  ASSERT_GT(p.position[index_of(p, 2)].z, 2.5 * kRadius) << "the upper sphere should not have landed yet";
  sim.run();
  const ParticleStore& q = sim.system().particles();
  const double w = mass() * kG / kStiffness;  // one weight over the stiffness
  // At rest: the floor carries two weights, the pair contact one.
  EXPECT_NEAR(q.position[index_of(q, 1)].z, kRadius - 2.0 * w, position_tolerance(sim, 2));
  EXPECT_NEAR(q.position[index_of(q, 2)].z, 3.0 * kRadius - 3.0 * w, position_tolerance(sim, 3));
  // The lower sphere's rest position under one weight is 1 w higher: it must have woken to get there.
  EXPECT_GT(std::abs(kRadius - w - q.position[index_of(q, 1)].z), position_tolerance(sim, 2));
}

TEST(Freeze, AnApproachingToolWakesASleeperBeforeItArrives) {
  // A sphere asleep on the floor under a descending blade (margin 5 um): once pressed, it must sit halfway
  // between the floor and the blade's face (two equal springs in series), not stay frozen at its rest height
  // while the blade runs into it.
  Simulation sim(
      parse_scene_string(freeze_scene("[250, 250, 40, 40]", 100000, true, kDescendingBlade), "freeze.toml"),
      1);
  sim.advance_time(20e-3);  // the face is still 20 um above the sphere
  ASSERT_EQ(sim.system().particles().asleep[0], 1);
  sim.advance_time(4.4e-3);  // 2 um of press at the end
  const double t = sim.system().time_s(), face_z = kBladeGap - kBladeSpeed * t;
  ASSERT_LT(face_z, 2.0 * kRadius - 1e-6);
  const ParticleStore& p = sim.system().particles();
  EXPECT_EQ(p.asleep[0], 0);
  EXPECT_NEAR(p.position[0].z, 0.5 * face_z, 0.1e-6) << "face at " << face_z << " m";
}

TEST(Freeze, OnByDefaultOffByItsKeyAndRunsOnlyWhileAToolWorks) {
  EXPECT_TRUE(parse_scene_string(spreadsim::testing::kMiniSpreadScene, "mini.toml").numerics.freeze);
  const SceneSpec spec = parse_scene_string(
      std::string(spreadsim::testing::kMiniSpreadScene) + "\n[numerics]\nfreeze = false\n", "mini.toml");
  EXPECT_FALSE(spec.numerics.freeze);
  Simulation off(spec, 1);
  off.run();
  EXPECT_EQ(off.system().asleep_count(), 0u);
  // With the freeze, nothing sleeps before the spread (the settle and piston stages run in full).
  Simulation on(parse_scene_string(std::string(spreadsim::testing::kMiniSpreadScene) +
                                       "\n[numerics]\nfreeze = true\nfreeze_quiet_time = \"0.2 ms\"\n",
                                   "mini.toml"),
                1);
  while (!on.done() && on.stage() != Stage::Spread) {
    on.advance_steps(10);
    if (on.stage() != Stage::Spread) {
      ASSERT_EQ(on.system().asleep_count(), 0u) << stage_name(on.stage());
    }
  }
  on.run();
  EXPECT_GT(on.system().asleep_count(), 0u);
  EXPECT_EQ(on.system().particles().size() + on.system().removed_count(), on.info().particles);
}

TEST(Freeze, BitwiseTheSameForAnyThreadCountAcrossACheckpointAndWhateverTheOutputs) {
  const std::string text =
      std::string(spreadsim::testing::kMiniSpreadScene) +
      "\n[numerics]\nfreeze = true\nfreeze_quiet_time = \"0.2 ms\"\nfreeze_check_every = 7\n";
  auto run = [&](int threads, const std::string& extra) {
    Simulation sim(parse_scene_string(text + extra, "mini.toml"), threads);
    sim.run();
    EXPECT_GT(sim.system().asleep_count(), 0u);
    return sim.system().state_hash();
  };
  const std::uint64_t one = run(1, "");
  EXPECT_EQ(run(2, ""), one);
  // Tool loads recorded every step (each one a step with the sleepers' wall loads evaluated): the same state.
  EXPECT_EQ(run(2, "[output]\ntool_force_interval = 0\n"), one);
  // A checkpoint during the spread, resumed on another thread count.
  const std::string ckpt =
      (std::filesystem::temp_directory_path() / ("spreadsim_freeze_" + std::to_string(::getpid()) + ".h5"))
          .string();
  {
    Simulation sim(parse_scene_string(text, "mini.toml"), 2);
    while (!sim.done() && (sim.stage() != Stage::Spread || sim.system().asleep_count() == 0))
      sim.advance_steps(50);
    ASSERT_FALSE(sim.done());
    sim.write_checkpoint(ckpt);
  }
  auto restored = Simulation::from_checkpoint(ckpt, 1);
  std::filesystem::remove(ckpt);
  EXPECT_GT(restored->system().asleep_count(), 0u);
  restored->run();
  EXPECT_EQ(restored->system().state_hash(), one);
}

TEST(Freeze, TheAwakeListsGiveTheTrajectoryOfVisitingEveryParticleAndRow) {
  // Between two checks the pair loop walks only the rows with an awake owner or partner, and the drift and
  // the walls pass visit only the awake particles; the lists go stale at every check (the flags change),
  // rebuild and removal (the rows and indices change). Any row or particle they missed would leave an awake
  // particle's pairs or motion out, and the state would differ.
  const std::string text =
      std::string(spreadsim::testing::kMiniSpreadScene) +
      "\n[numerics]\nfreeze = true\nfreeze_quiet_time = \"0.2 ms\"\nfreeze_check_every = 7\n";
  struct End {
    std::uint64_t hash;
    std::size_t asleep, removed;
  };
  auto run = [](const std::string& scene, bool lists) {
    Simulation sim(parse_scene_string(scene, "mini.toml"), 2);
    sim.set_awake_lists(lists);
    sim.run();
    EXPECT_TRUE(sim.done());
    return End{sim.system().state_hash(), sim.system().asleep_count(), sim.system().removed_count()};
  };
  const End visit_all = run(text, false), lists = run(text, true);
  EXPECT_EQ(lists.hash, visit_all.hash);
  EXPECT_EQ(lists.asleep, visit_all.asleep);
  EXPECT_GT(lists.asleep, 0u);
  EXPECT_GT(lists.removed, 0u) << "the scene must remove particles between rebuilds too";
  // A flexible roller instead of the blade: the walls pass over the awake list sends the skin its loads.
  const std::string flexible = spreadsim::testing::with_tool(text, R"([[tool]]
kind = "flexible_roller"
name = "flexroller"
diameter = "0.6 mm"
core_diameter = "0.5 mm"
rubber_layers = 1
rubber_segments = 24
gap = "80 um"
end_x = "1.0 mm"
[tool.motion]
omega = "-300 rpm"
[tool.surface]
friction = 0.8

)");
  const End flex_all = run(flexible, false), flex_lists = run(flexible, true);
  EXPECT_EQ(flex_lists.hash, flex_all.hash);
  EXPECT_GT(flex_lists.asleep, 0u);
  // A stack of two asleep spheres under a descending blade: the check wakes the upper one (near the body)
  // while nothing near moves; the lower one's row, which holds their contact, must be walked from that step
  // on, or the upper sphere loses its support. A third sphere falls beside them and lands, so rebuilds
  // refresh the list while the stack sleeps (a list from before would walk every row anyway).
  std::string blade = kDescendingBlade;
  blade.replace(blade.find("gap = \"200 um\""), 14, "gap = \"300 um\"");
  const std::string stack =
      freeze_scene("[250, 250, 40, 40], [250, 250, 119, 40], [450, 250, 1200, 40]", 100000, true, blade);
  std::uint64_t hash[2] = {0, 0};
  double upper_z[2] = {0.0, 0.0};
  for (int lists_on = 0; lists_on < 2; ++lists_on) {
    Simulation sim(parse_scene_string(stack, "freeze.toml"), 1);
    sim.set_awake_lists(lists_on == 1);
    sim.advance_time(10e-3);
    ASSERT_GE(sim.system().asleep_count(), 2u);
    sim.advance_time(16.6e-3);  // the face reaches the upper sphere's top plus the margin at about 26 ms
    const ParticleStore& p = sim.system().particles();
    ASSERT_EQ(p.asleep[index_of(p, 2)], 0) << "the upper sphere must have woken";
    ASSERT_EQ(p.asleep[index_of(p, 1)], 1) << "the lower sphere must still sleep";
    hash[lists_on] = sim.system().state_hash();
    upper_z[lists_on] = p.position[index_of(p, 2)].z;
  }
  EXPECT_EQ(hash[1], hash[0]);
  EXPECT_EQ(upper_z[1], upper_z[0]);
}

TEST(Freeze, BadKeysAreRefusedWithTheirRange) {
  for (const std::string& bad :
       {std::string("freeze_check_every = 0"), std::string("freeze_speed = \"-1 mm/s\""),
        std::string("freeze = 3"), std::string("freeze_wake_speed = \"0.1 mm/s\"")}) {  // below freeze_speed
    SCOPED_TRACE(bad);
    try {
      parse_scene_string(std::string(spreadsim::testing::kMiniSpreadScene) + "\n[numerics]\n" + bad + "\n",
                         "mini.toml");
      FAIL() << "accepted";
    } catch (const SceneError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("mini.toml:"), std::string::npos) << m;
      EXPECT_NE(m.find("numerics.freeze"), std::string::npos) << m;
    }
  }
}

TEST(Freeze, MovingBodiesAreThoseInMotionBeforeTheNextCheck) {
  WallBody piston;
  piston.shape = WallShape::Polygon;
  piston.vertices = {{-1e-3, -1e-3}, {1e-3, -1e-3}, {1e-3, 0.0}, {-1e-3, 0.0}};
  piston.motion_kind = WallMotionKind::Piston;
  piston.piston = {1e-3, 0.02, 0.2e-3};  // rises from 1 ms to 11 ms
  piston.motion_start_s = 0.5e-3;        // armed at 0.5 ms: rests until 1.5 ms
  const double h = 1e-4;
  EXPECT_FALSE(piston.in_motion(0.0, h));     // not armed
  EXPECT_FALSE(piston.in_motion(1.3e-3, h));  // armed, resting
  EXPECT_TRUE(piston.in_motion(1.45e-3, h));  // starts within the horizon
  EXPECT_TRUE(piston.in_motion(5e-3, h));
  EXPECT_TRUE(piston.in_motion(11.45e-3, h));  // the stroke ends within the horizon
  EXPECT_FALSE(piston.in_motion(11.6e-3, h));  // at the end of its stroke: a wall like any other
  piston.enabled = false;
  EXPECT_FALSE(piston.in_motion(5e-3, h));
  WallBody floor;  // static
  EXPECT_FALSE(floor.in_motion(0.0, 1.0));
  WallBody roller;
  roller.shape = WallShape::Cylinder;
  roller.radius_m = 1e-3;
  roller.motion_kind = WallMotionKind::Tool;
  roller.motion.osc_amplitude_rad = 0.01;  // an oscillation's rate passes through zero: still moving
  roller.motion.osc_frequency_hz = 100.0;
  roller.motion_start_s = 0.0;
  EXPECT_TRUE(roller.in_motion(0.0, h));
  EXPECT_TRUE(roller.in_motion(2.5e-3, h));  // omega = 0 at this instant
}

// The sleepers watch their listed partners, so with the freeze the pair list is part of the state: a
// checkpoint carries what the list was built from (ListReference), and a run resumed from it at any step
// lists the same pairs and rebuilds at the same steps. Before it did, a resume rebuilt the list from the
// positions then and ended elsewhere (the C API's resume tests failed once the freeze was on by default).
TEST(Freeze, ACheckpointAtAnyStepResumesBitwise) {
  const std::string text = R"([scene]
name = "freeze_resume"
seed = 7
[powder]
count = 200
radius_min = "10 um"
radius_max = "20 um"
[geometry]
floor_only = true
box_x = "0.5 mm"
width_y = "0.5 mm"
[packing]
bin_size = "100 um"
voxel_size = "5 um"
[stages]
fixed_steps = 2500
[[tool]]
kind = "blade"
gap = "3 mm"
thickness = "0.1 mm"
height = "1 mm"
[tool.motion]
velocity = 0
[numerics]
freeze = true
)";
  Simulation ref(parse_scene_string(text, "resume.toml"), 2);
  ref.run();
  ASSERT_GT(ref.system().asleep_count(), 0u) << "the scene must freeze some particles";
  const std::string ckpt =
      (std::filesystem::temp_directory_path() / ("spreadsim_resume_" + std::to_string(::getpid()) + ".h5"))
          .string();
  std::size_t with_sleepers = 0;
  for (int at : {490, 1300, 1399, 1400, 1401, 1800, 2201}) {  // on and off the check steps (every 25)
    {
      Simulation sim(parse_scene_string(text, "resume.toml"), 2);
      sim.advance_steps(at);
      with_sleepers += sim.system().asleep_count() > 0;
      sim.write_checkpoint(ckpt);
    }
    auto restored = Simulation::from_checkpoint(ckpt, 1);
    restored->run();
    EXPECT_EQ(restored->system().state_hash(), ref.system().state_hash()) << "checkpoint at step " << at;
  }
  std::filesystem::remove(ckpt);
  EXPECT_GE(with_sleepers, 4u) << "most checkpoints must hold sleepers";
}
