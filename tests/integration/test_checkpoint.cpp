// Checkpoints lose nothing: a tiny spreading scene (300 particles: fill, settle, piston, blade spread, final
// settle; about 4200 steps) run uninterrupted gives a state hash; restoring from checkpoints taken at several
// points and running to the end gives the same hash, bitwise; outputs (snapshots, tool series, checkpoints)
// do not change the state; the CLI killed with SIGKILL at random moments (often during a checkpoint write)
// and resumed until complete writes the same /particles/final, bitwise; corrupt and foreign checkpoints are
// refused.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../support/mini_spread_scene.hpp"
#include "../support/process.hpp"
#include "runtime/engine/fem_skin.hpp"
#include "runtime/io/h5file.hpp"
#include "runtime/io/json.hpp"
#include "runtime/run/checkpoint.hpp"
#include "runtime/run/simulation.hpp"
#include "runtime/scene/scene_parser.hpp"

namespace fs = std::filesystem;
using namespace spreadsim;

namespace {

const char* const kScene = spreadsim::testing::kMiniSpreadScene;

SceneSpec scene(const std::vector<std::string>& overrides = {}) {
  return parse_scene_string(kScene, "mini_spread.toml", overrides);
}

class CheckpointTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    tmp_ = fs::temp_directory_path() / ("spreadsim_ckpt_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(tmp_);
    fs::create_directories(tmp_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(tmp_, ec);
  }
  std::string path(const std::string& name) const { return (tmp_ / name).string(); }
  fs::path tmp_;
};

// The uninterrupted run's final hash (computed once).
std::uint64_t reference_hash() {
  static const std::uint64_t h = [] {
    Simulation sim(scene(), 2);
    sim.run();
    EXPECT_TRUE(sim.status().complete) << sim.status().stop_reason;
    return sim.system().state_hash();
  }();
  return h;
}

// A run stopped by stages.max_time goes on from its last checkpoint to a later stop (the one key a resume may
// change) and ends bitwise where a run with the later limit from the start ends.
TEST_F(CheckpointTest, AStoppedRunGoesOnToALaterMaxTime) {
  const std::uint64_t ref = reference_hash();  // max_time 10 s: the whole scene
  const double dt = Simulation(scene(), 1).system().model().dt_s;
  std::ostringstream early;
  early << std::setprecision(17) << "stages.max_time=" << 3000.5 * dt;  // in the spread
  Simulation sim(scene({early.str()}), 2);
  sim.advance_steps(2600);
  const std::string file = path("before_stop.h5");
  sim.write_checkpoint(file);
  sim.run();
  ASSERT_FALSE(sim.status().complete);
  EXPECT_NE(sim.status().stop_reason.find("max_time"), std::string::npos) << sim.status().stop_reason;

  auto later = Simulation::from_checkpoint(file, 1, {"stages.max_time=\"10 s\""});
  EXPECT_EQ(later->spec().stages.max_time_s, 10.0);
  later->run();
  EXPECT_TRUE(later->status().complete) << later->status().stop_reason;
  EXPECT_EQ(later->system().state_hash(), ref);
  // The scene text says what changed: the first limit and the later one, in that order.
  const std::string& text = later->spec().source_text;
  EXPECT_LT(text.find(early.str()), text.find("--set stages.max_time=\"10 s\"")) << text;
  // Its own checkpoint resumes as any other.
  later->write_checkpoint(path("after.h5"));
  EXPECT_EQ(Simulation::from_checkpoint(path("after.h5"), 1)->system().state_hash(), ref);

  // Nothing else may change, and the new stop must lie after the checkpoint.
  EXPECT_THROW(Simulation::from_checkpoint(file, 1, {"powder.count=10"}), SceneError);
  EXPECT_THROW(Simulation::from_checkpoint(file, 1, {"stages.max_time=\"1 us\""}), SceneError);
  EXPECT_THROW(Simulation::from_checkpoint(file, 1, {"stages.max_time=\"-1 s\""}), SceneError);
  // A checkpoint written at the stop itself holds a finished run: there is nothing to go on from.
  sim.write_checkpoint(path("at_stop.h5"));
  EXPECT_THROW(Simulation::from_checkpoint(path("at_stop.h5"), 1, {"stages.max_time=\"10 s\""}), SceneError);
}

// Checkpoints in every stage restore to the same final state, bitwise.
TEST_F(CheckpointTest, RestoredRunsEndBitwiseIdentical) {
  const std::uint64_t ref = reference_hash();
  // Checkpoints at steps in every stage (settle ~ step 400+, piston, spread, final settle), then run to the
  // end.
  const std::vector<std::uint64_t> at = {1, 450, 1500, 2600, 3700, 4150};
  Simulation sim(scene(), 2);
  std::vector<std::string> files;
  std::vector<Stage> stages;
  for (std::uint64_t s : at) {
    sim.advance_steps(s - sim.system().steps_done());
    ASSERT_FALSE(sim.done());
    files.push_back(path("ckpt_" + std::to_string(s) + ".h5"));
    sim.write_checkpoint(files.back());
    stages.push_back(sim.stage());
  }
  sim.run();
  EXPECT_EQ(sim.system().state_hash(), ref);  // writing checkpoints does not change the run
  EXPECT_EQ(stages.front(), Stage::Settle);
  EXPECT_NE(std::find(stages.begin(), stages.end(), Stage::Spread), stages.end());
  EXPECT_NE(std::find(stages.begin(), stages.end(), Stage::FinalSettle), stages.end());

  for (std::size_t k = 0; k < files.size(); ++k) {
    SCOPED_TRACE(files[k]);
    // thread count is free
    auto restored = Simulation::from_checkpoint(files[k], 1 + static_cast<int>(k % 2));
    EXPECT_EQ(restored->system().steps_done(), at[k]);
    EXPECT_EQ(restored->stage(), stages[k]);
    restored->run();
    EXPECT_TRUE(restored->status().complete);
    EXPECT_EQ(restored->system().state_hash(), ref);
    EXPECT_EQ(restored->system().steps_done(), sim.system().steps_done());
    // The tool series so far came back too: the whole series equals the uninterrupted one.
    ASSERT_EQ(restored->tool_series().size(), sim.tool_series().size());
    for (std::size_t b = 0; b < sim.tool_series().size(); ++b) {
      const ToolSeries &a = sim.tool_series()[b], &r = restored->tool_series()[b];
      ASSERT_EQ(a.time_s.size(), r.time_s.size()) << a.name;
      for (std::size_t i = 0; i < a.time_s.size(); ++i) {
        ASSERT_EQ(a.time_s[i], r.time_s[i]);
        ASSERT_EQ(a.force_n[i].x, r.force_n[i].x);
        ASSERT_EQ(a.force_n[i].z, r.force_n[i].z);
      }
    }
  }
  // load_checkpoint onto a simulation of the same scene works the same way.
  Simulation again(scene(), 2);
  again.load_checkpoint(files[2]);
  again.run();
  EXPECT_EQ(again.system().state_hash(), ref);
}

TEST_F(CheckpointTest, OutputsDoNotChangeTheState) {
  // Outputs off: no snapshots, tool series sampled once a second (once in this run); on: snapshots every 0.2
  // ms, tool series every step, a checkpoint every 97 steps.
  Simulation off(scene({"output.snapshot_interval=0", "output.tool_force_interval=1 s"}), 2);
  off.run();
  Simulation on(scene({"output.snapshot_interval=0.2 ms", "output.tool_force_interval=0"}), 2);
  while (!on.done()) {
    on.advance_steps(97);
    on.write_checkpoint(path("on.h5"));
  }
  EXPECT_TRUE(on.status().complete);
  EXPECT_EQ(on.system().state_hash(), off.system().state_hash());
  EXPECT_EQ(on.system().state_hash(), reference_hash());
  // Snapshots come back from a checkpoint.
  auto restored = Simulation::from_checkpoint(path("on.h5"), 2);
  on.write_result(path("on_result"));
  restored->write_result(path("restored_result"));
  EXPECT_TRUE(H5Reader(path("restored_result/result.h5")).exists("/snapshots/10/position"));
  EXPECT_EQ(read_dataset_double(path("on_result/result.h5"), "/snapshots/10/position"),
            read_dataset_double(path("restored_result/result.h5"), "/snapshots/10/position"));
}

// Every removal is logged (which particle, when, where, why): the log has one row per counted removal, its
// ids are gone from the domain, each row's position lies outside the removal box and matches its cause, and
// the log comes back from a checkpoint taken mid-way and reaches result.h5's /removed.
TEST_F(CheckpointTest, RemovalLogAccountsForEveryRemovalAndSurvivesACheckpoint) {
  Simulation sim(scene(), 2);
  // Step by step: particle_steps sums the particles each step integrated (the rate's numerator), although
  // most of the powder leaves before the end.
  std::uint64_t particle_steps = sim.system().particle_steps();
  while (!sim.done()) {
    const std::size_t integrated = sim.system().particles().size();
    sim.advance_steps(1);
    particle_steps += integrated;
  }
  ASSERT_TRUE(sim.status().complete);
  EXPECT_EQ(sim.system().particle_steps(), particle_steps);
  EXPECT_GT(sim.system().particle_steps(), sim.system().particles().size() * sim.system().steps_done());
  const RemovalTally& removed = sim.system().removed();
  ASSERT_GT(removed.total_count(), 0u);  // the blade pushes the surplus off the bed's end
  ASSERT_EQ(removed.log.size(), removed.total_count());
  const SystemModel& model = sim.system().model();
  std::array<std::uint64_t, kRemovalCauses> by_cause{};
  std::set<std::uint64_t> gone;
  for (const RemovalRecord& e : removed.log) {
    EXPECT_TRUE(model.outside(e.position_m)) << "id " << e.id;
    if (e.cause == RemovalCause::BedEnd) {
      EXPECT_GT(e.position_m.x, model.bed_end_x) << "id " << e.id;
    }
    if (e.cause == RemovalCause::Top) {
      EXPECT_GT(e.position_m.z, model.keep_hi.z) << "id " << e.id;
    }
    if (e.cause == RemovalCause::BehindReservoir) {
      EXPECT_LT(e.position_m.x, model.reservoir_rear_x) << "id " << e.id;
    }
    EXPECT_GT(e.radius_m, 0.0);
    EXPECT_LE(e.time_s, sim.system().time_s());
    ++by_cause[static_cast<int>(e.cause)];
    EXPECT_TRUE(gone.insert(e.id).second) << "id " << e.id << " removed twice";
  }
  for (int k = 0; k < kRemovalCauses; ++k) EXPECT_EQ(by_cause[k], removed.count[k]) << kRemovalCauseNames[k];
  for (std::uint64_t id : sim.system().particles().id) EXPECT_EQ(gone.count(id), 0u) << "id " << id;

  // Through a checkpoint taken after the first removals, to the end: the same log.
  Simulation part(scene(), 1);
  while (part.system().removed_count() == 0 && !part.done()) part.advance_steps(50);
  ASSERT_FALSE(part.done());
  part.write_checkpoint(path("mid.h5"));
  auto restored = Simulation::from_checkpoint(path("mid.h5"), 2);
  EXPECT_EQ(restored->system().removed().log.size(), part.system().removed_count());
  restored->run();
  const std::vector<RemovalRecord>& again = restored->system().removed().log;
  ASSERT_EQ(again.size(), removed.log.size());
  for (std::size_t i = 0; i < again.size(); ++i) {
    EXPECT_EQ(again[i].id, removed.log[i].id);
    EXPECT_EQ(again[i].time_s, removed.log[i].time_s);
    EXPECT_EQ(again[i].position_m.x, removed.log[i].position_m.x);
    EXPECT_EQ(again[i].cause, removed.log[i].cause);
  }
  restored->write_result(path("result"));
  const H5Reader r(path("result/result.h5"));
  EXPECT_EQ(r.read_dataset_uint64("/removed/id").size(), removed.total_count());
  EXPECT_EQ(r.read_dataset_double("/removed/position_m").size(), 3 * removed.total_count());
  EXPECT_EQ(r.read_attribute_int64("/removed", "complete"), 1);
  // The resumed run's particle-steps are the whole run's (carried by the checkpoint).
  EXPECT_EQ(restored->system().particle_steps(), particle_steps);
  EXPECT_EQ(read_json_file(path("result/summary.json")).at("particle_steps").get<std::uint64_t>(),
            particle_steps);
  EXPECT_EQ(r.read_attribute_string("/removed", "cause_names"), "bed_end,top,other,behind_reservoir");
}

// The run's timers travel with the checkpoint, so a resumed run's summary times cover the whole run.
TEST_F(CheckpointTest, TimersCoverTheWholeRunAcrossAResume) {
  Simulation sim(scene(), 1);
  sim.advance_steps(1500);
  const KernelTimers before = sim.system().timers();
  ASSERT_GT(before.pair_forces, 0.0);
  std::uint64_t launches_before = 0;
  for (const KernelTime& k : sim.system().device().kernel_times())
    if (k.label == "contacts.pairs") launches_before = k.launches;
  ASSERT_GE(launches_before, 1500u);  // one a step (and the set-up's evaluations)
  sim.write_checkpoint(path("mid.h5"));

  auto resumed = Simulation::from_checkpoint(path("mid.h5"), 2);
  EXPECT_EQ(resumed->system().timers().pair_forces, before.pair_forces);
  resumed->advance_steps(10);
  EXPECT_GT(resumed->system().timers().pair_forces, before.pair_forces);
  std::uint64_t launches_after = 0;
  for (const KernelTime& k : resumed->system().device().kernel_times())
    if (k.label == "contacts.pairs") launches_after = k.launches;
  EXPECT_GE(launches_after, launches_before + 10);  // the same label, carried on
  resumed->write_result(path("resumed"));
  const Json summary = read_json_file(path("resumed/summary.json"));
  EXPECT_FALSE(summary.contains("timers_cover_whole_run"));  // they always do
  EXPECT_GT(summary.at("time_pair_forces_s").get<double>(), before.pair_forces);
  // the particle-steps too (the rate's numerator)
  EXPECT_EQ(Simulation::from_checkpoint(path("mid.h5"), 1)->system().particle_steps(),
            sim.system().particle_steps());
}

// The run's counts (rebuilds, removal compactions, the longest pair list, the peak resident set) travel with
// the checkpoint too: the resume's own rebuild is not counted.
TEST_F(CheckpointTest, CountsCoverTheWholeRunAcrossAResume) {
  Simulation sim(scene(), 1);
  sim.advance_steps(1500);
  const std::uint64_t rebuilds = sim.system().rebuilds();
  const std::size_t pairs_max = sim.system().pair_count_max();
  ASSERT_GT(rebuilds, 3u);
  sim.write_checkpoint(path("mid.h5"));
  const SimulationState state = sim.export_state();
  EXPECT_EQ(state.timers.rebuilds, rebuilds);
  EXPECT_GT(state.timers.peak_rss_bytes, 0u);

  auto resumed = Simulation::from_checkpoint(path("mid.h5"), 2);
  EXPECT_EQ(resumed->system().rebuilds(), rebuilds);  // not the resume's rebuild
  EXPECT_GE(resumed->system().pair_count_max(), pairs_max);
  resumed->advance_steps(400);
  EXPECT_GT(resumed->system().rebuilds(), rebuilds);
  resumed->write_result(path("counted"));
  const Json summary = read_json_file(path("counted/summary.json"));
  EXPECT_FALSE(summary.contains("counts_cover_whole_run"));  // they always do
  EXPECT_EQ(summary.at("neighbor_rebuilds").get<std::uint64_t>(), resumed->system().rebuilds());
  EXPECT_GE(summary.at("peak_rss_bytes").get<std::uint64_t>(), state.timers.peak_rss_bytes);

  // A second checkpoint of the resumed run carries the sums on.
  resumed->write_checkpoint(path("second.h5"));
  auto again = Simulation::from_checkpoint(path("second.h5"), 1);
  EXPECT_EQ(again->system().rebuilds(), resumed->system().rebuilds());
}

TEST_F(CheckpointTest, CorruptAndForeignCheckpointsAreRefused) {
  Simulation sim(scene(), 2);
  sim.advance_steps(600);
  const std::string good = path("good.h5");
  sim.write_checkpoint(good);

  // Truncated.
  const std::string truncated = path("truncated.h5");
  fs::copy_file(good, truncated);
  fs::resize_file(truncated, fs::file_size(good) / 2);
  EXPECT_THROW(Simulation::from_checkpoint(truncated), CheckpointError);
  // Garbage.
  { std::ofstream(path("garbage.h5")) << "this is not an HDF5 file\n"; }
  EXPECT_THROW(Simulation::from_checkpoint(path("garbage.h5")), CheckpointError);
  EXPECT_THROW(Simulation::from_checkpoint(path("missing.h5")), CheckpointError);
  // Another format: wrong magic, wrong version (an HDF5 file that is otherwise empty).
  for (const auto& [magic, version] :
       std::vector<std::pair<std::string, int>>{{"other", 1}, {kCheckpointMagic, 99}}) {
    H5File f = H5File::create(path("foreign.h5"));
    f.create_group("/checkpoint");
    f.write_attribute_string("/checkpoint", "magic", magic);
    f.write_attribute_int64("/checkpoint", "format_version", version);
    f.commit();
    try {
      Simulation::from_checkpoint(path("foreign.h5"));
      ADD_FAILURE() << "accepted magic " << magic << " version " << version;
    } catch (const CheckpointError& e) {
      EXPECT_NE(std::string(e.what()).find(version == 99 ? "version" : "magic"), std::string::npos)
          << e.what();
    }
  }
  // Another scene (another seed).
  Simulation other(scene({"scene.seed=4"}), 2);
  try {
    other.load_checkpoint(good);
    ADD_FAILURE() << "a checkpoint of another scene was loaded";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("another scene"), std::string::npos) << e.what();
  }
  // The good one still loads.
  EXPECT_EQ(Simulation::from_checkpoint(good)->system().state_hash(), sim.system().state_hash());
}

// ---- the CLI, killed and resumed ----

using spreadsim::testing::slurp;
using spreadsim::testing::wait_exit;

std::string binary() { return spreadsim::testing::spreadsim_binary(); }

// Starts `spreadsim ARGS...` with output appended to LOG; returns the pid.
pid_t spawn(const std::vector<std::string>& args, const std::string& log) {
  return spreadsim::testing::spawn(binary(), args, log);
}

int run_cli(const std::vector<std::string>& args, const std::string& log) {
  return wait_exit(spawn(args, log));
}

void expect_same_final(const std::string& a, const std::string& b) {
  for (const char* f : {"position", "velocity", "angular_velocity", "force", "torque", "radius", "inv_mass"})
    EXPECT_EQ(read_dataset_double(a, std::string("/particles/final/") + f),
              read_dataset_double(b, std::string("/particles/final/") + f))
        << f;
  for (const char* f : {"id", "material"})
    EXPECT_EQ(read_dataset_int64(a, std::string("/particles/final/") + f),
              read_dataset_int64(b, std::string("/particles/final/") + f))
        << f;
  EXPECT_EQ(read_dataset_double(a, "/tools/blade/force_n"), read_dataset_double(b, "/tools/blade/force_n"));
}

TEST_F(CheckpointTest, CliKilledAtRandomMomentsResumesToTheSameResult) {
  ASSERT_TRUE(fs::exists(binary())) << "spreadsim binary not found at " << binary()
                                    << " (build the `spreadsim` target or set SPREADSIM_BIN)";
  const std::string scene_file = path("mini.toml");
  { std::ofstream(scene_file) << kScene; }
  const std::string log = path("log.txt");
  ASSERT_EQ(run_cli({"run", scene_file, "--out", path("ref"), "-q", "--threads", "2"}, log), 0) << slurp(log);

  // A checkpoint about every 10 steps: writes are most of the run time, so kills often land inside one.
  const std::vector<std::string> ckpt = {"-q", "--threads", "2", "--checkpoint-every", "0.05 ms"};
  const std::string dir = path("killed");
  std::mt19937 rng(20240611);
  std::uniform_int_distribution<int> delay_ms(15, 100);
  int kills = 0, resumes = 0, code = -1;
  for (int attempt = 0; attempt < 40 && code != 0; ++attempt) {
    std::vector<std::string> args = {"run"};
    const bool have = fs::exists(fs::path(dir) / "checkpoint.h5");
    if (have) {
      args.insert(args.end(), {"--resume", dir});
      ++resumes;
    } else {
      args.insert(args.end(), {scene_file, "--out", dir});
    }
    args.insert(args.end(), ckpt.begin(), ckpt.end());
    const pid_t pid = spawn(args, log);
    if (attempt < 12) {  // then let it finish
      // A fresh start is killed only once it has written its first checkpoint (keyed to the file, not to the
      // clock: a loaded machine may take longer than any fixed delay to set up), then at a random moment.
      for (int w = 0; !have && w < 3000 && !fs::exists(fs::path(dir) / "checkpoint.h5"); ++w)
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms(rng)));
      ::kill(pid, SIGKILL);
    }
    code = wait_exit(pid);
    kills += code == -SIGKILL;
    ASSERT_TRUE(code == 0 || code == -SIGKILL) << "exit " << code << "\n" << slurp(log);
  }
  ASSERT_EQ(code, 0) << slurp(log);
  EXPECT_GE(kills, 4);
  EXPECT_GE(resumes, 4);
  EXPECT_TRUE(fs::exists(fs::path(dir) / "COMPLETE"));
  expect_same_final(path("ref/result.h5"), dir + "/result.h5");
  EXPECT_EQ(H5Reader(dir + "/result.h5").read_attribute_int64("/summary", "steps"),
            H5Reader(path("ref/result.h5")).read_attribute_int64("/summary", "steps"));
}

TEST_F(CheckpointTest, CliStopsWithACheckpointAndRefusesBadOnes) {
  ASSERT_TRUE(fs::exists(binary())) << "spreadsim binary not found at " << binary();
  const std::string scene_file = path("mini.toml");
  { std::ofstream(scene_file) << kScene; }
  const std::string log = path("log.txt");
  const std::string dir = path("run");
  // SIGTERM: a clean stop (exit 4) with a checkpoint; resuming finishes with the uninterrupted result.
  const std::string status = path("status.jsonl");
  const pid_t pid = spawn({"run", scene_file, "--out", dir, "-q", "--threads", "1", "--status", status,
                           "--checkpoint-every", "steps:200"},
                          log);
  // The signal goes once the run has written a checkpoint (keyed to the file, not to the clock).
  for (int w = 0; w < 3000 && !fs::exists(fs::path(dir) / "checkpoint.h5"); ++w)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ::kill(pid, SIGTERM);
  const int stopped = wait_exit(pid);
  ASSERT_TRUE(stopped == 4 || stopped == 0) << slurp(log);
  if (stopped == 4) {
    EXPECT_TRUE(fs::exists(fs::path(dir) / "checkpoint.h5")) << slurp(log);
    ASSERT_EQ(run_cli({"run", "--resume", dir, "-q"}, log), 0) << slurp(log);
  }
  ASSERT_EQ(run_cli({"run", scene_file, "--out", path("ref"), "-q"}, log), 0) << slurp(log);
  expect_same_final(path("ref/result.h5"), dir + "/result.h5");

  // Bad syntax and bad inputs: exit 2.
  const std::string bad = path("bad");
  ASSERT_EQ(run_cli({"run", scene_file, "--out", bad, "-q", "--checkpoint-every", "5 m"}, log), 2);
  ASSERT_EQ(run_cli({"run", scene_file, "--out", bad, "-q", "--checkpoint-every", "wall:x"}, log), 2);
  ASSERT_EQ(run_cli({"run", "--resume", path("nowhere"), "-q"}, log), 2);
  ASSERT_EQ(run_cli({"run", scene_file, "--out", bad, "-q", "--walltime", "0:00:00.05", "--checkpoint-every",
                     "wall:10m"},
                    log),
            4)
      << slurp(log);
  ASSERT_TRUE(fs::exists(fs::path(bad) / "checkpoint.h5"));
  // Another scene given with --resume.
  const std::string other = path("other.toml");
  { std::ofstream(other) << std::string(kScene) + "\n# another scene\n"; }
  EXPECT_EQ(run_cli({"run", other, "--resume", bad, "-q"}, log), 2);
  EXPECT_NE(slurp(log).find("another scene"), std::string::npos);
  // Garbage in place of the checkpoint.
  { std::ofstream(fs::path(bad) / "checkpoint.h5") << "garbage"; }
  EXPECT_EQ(run_cli({"run", "--resume", bad, "-q"}, log), 2);
  EXPECT_NE(slurp(log).find("unreadable"), std::string::npos) << slurp(log);
}

// The CLI's side: `run [SCENE] --resume DIR --set stages.max_time=T` takes a run stopped by max_time on to
// the later stop (the scene file, given, matches the checkpoint's without its --set lines); any other --set
// is refused with exit 2.
TEST_F(CheckpointTest, CliResumesAStoppedRunToALaterMaxTime) {
  ASSERT_TRUE(fs::exists(binary())) << "spreadsim binary not found at " << binary();
  const std::string scene_file = path("mini.toml");
  { std::ofstream(scene_file) << kScene; }
  const std::string log = path("log.txt");
  const std::string dir = path("run");
  const double dt = Simulation(scene(), 1).system().model().dt_s;
  std::ostringstream early;
  early << std::setprecision(17) << "stages.max_time=" << 3000.5 * dt;
  ASSERT_EQ(run_cli({"run", scene_file, "--out", dir, "-q", "--threads", "1", "--set", early.str(),
                     "--checkpoint-every", "steps:1000"},
                    log),
            4)
      << slurp(log);
  ASSERT_TRUE(fs::exists(fs::path(dir) / "checkpoint.h5"));
  EXPECT_EQ(run_cli({"run", "--resume", dir, "-q", "--set", "powder.count=10"}, log), 2);
  EXPECT_NE(slurp(log).find("stages.max_time only"), std::string::npos) << slurp(log);
  ASSERT_EQ(run_cli({"run", scene_file, "--resume", dir, "-q", "--set", "stages.max_time=\"10 s\""}, log), 0)
      << slurp(log);
  EXPECT_TRUE(fs::exists(fs::path(dir) / "COMPLETE"));
  ASSERT_EQ(run_cli({"run", scene_file, "--out", path("ref"), "-q"}, log), 0) << slurp(log);
  expect_same_final(path("ref/result.h5"), dir + "/result.h5");
}

}  // namespace

// A flexible roller's skin state (nodes, velocities, the forces its next step starts from, poses) is part of
// the checkpoint: a restored run ends bitwise where the uninterrupted one does.
TEST_F(CheckpointTest, FlexibleRollerRestoresBitwise) {
  std::string text = kScene;
  const std::size_t tool = text.find("[[tool]]");
  ASSERT_NE(tool, std::string::npos);
  text = text.substr(0, tool) + R"([[tool]]
kind = "flexible_roller"
name = "flex"
diameter = "1 mm"
core_diameter = "0.8 mm"
rubber_layers = 2
rubber_segments = 48
rubber_youngs = "0.55 MPa"
gap = "80 um"
start_x = "-1.0 mm"
end_x = "1.2 mm"
[tool.motion]
omega = "-500 rpm"
[packing]
window_start = "0.1 mm"
window_length = "0.4 mm"
)";
  auto make = [&] { return parse_scene_string(text, "mini_flex.toml"); };
  Simulation ref(make(), 2);
  ref.run();
  ASSERT_TRUE(ref.done());
  const std::uint64_t steps = ref.system().steps_done();
  double peak = 0.0;  // the roller really works the powder (the skin carries loads)
  for (const ToolSeries& t : ref.tool_series())
    if (t.name == "flex")
      for (const Vec3& f : t.force_n) peak = std::max(peak, norm(f));
  ASSERT_GT(peak, 0.0);
  Simulation sim(make(), 2);
  sim.advance_steps(steps * 3 / 5);  // in the spread stage, the roller in the powder
  ASSERT_EQ(sim.stage(), Stage::Spread);
  sim.write_checkpoint(path("flex.h5"));
  auto restored = Simulation::from_checkpoint(path("flex.h5"), 1);
  restored->run();
  ASSERT_TRUE(restored->done());
  EXPECT_EQ(restored->system().steps_done(), steps);
  EXPECT_EQ(restored->system().state_hash(), ref.system().state_hash());
  // and the skin ended in the same state
  const auto a = restored->system().walls().back().skin->save_state();
  const auto b = ref.system().walls().back().skin->save_state();
  EXPECT_EQ(a, b);
}

// Every run scalar (SPREADSIM_RUN_SCALARS) is written and read back exactly: each set to a value of its own.
TEST_F(CheckpointTest, EveryRunScalarRoundTrips) {
  Simulation sim(scene(), 1);
  sim.advance_steps(20);
  SimulationState s = sim.export_state();
  int k = 0;
  std::vector<std::string> written;
  auto text = [](const auto& v) {
    using T = std::decay_t<decltype(v)>;
    if constexpr (std::is_same_v<T, std::string>)
      return v;
    else if constexpr (std::is_same_v<T, Stage>)
      return std::string(stage_name(v));
    else
      return std::to_string(v);
  };
  for_each_run_scalar(s.run, [&](const char*, auto& v) {
    using T = std::decay_t<decltype(v)>;
    ++k;
    if constexpr (std::is_same_v<T, std::string>)
      v = "reason " + std::to_string(k);
    else if constexpr (std::is_same_v<T, Stage>)
      v = Stage::FinalSettle;
    else if constexpr (std::is_same_v<T, bool>)
      v = true;
    else if constexpr (std::is_same_v<T, double>)
      v = 0.1 * k + 1e-17;  // bits beyond 15 digits
    else
      v = (std::uint64_t{1} << 40) + k;
    written.push_back(text(v));
  });
  EXPECT_GT(k, 0);  // the table itself: a new scalar needs no change here
  write_checkpoint_file(path("scalars.h5"), s);
  SimulationState back = read_checkpoint_file(path("scalars.h5"));
  std::vector<std::string> read;
  for_each_run_scalar(back.run, [&](const char*, const auto& v) { read.push_back(text(v)); });
  EXPECT_EQ(read, written);
  double a = 0, b = 0;  // and doubles bitwise, not only as text
  for_each_run_scalar(s.run, [&](const char* name, const auto& v) {
    if constexpr (std::is_same_v<std::decay_t<decltype(v)>, double>)
      if (std::string(name) == "overlap_max_run") a = v;
  });
  for_each_run_scalar(back.run, [&](const char* name, const auto& v) {
    if constexpr (std::is_same_v<std::decay_t<decltype(v)>, double>)
      if (std::string(name) == "overlap_max_run") b = v;
  });
  EXPECT_EQ(std::memcmp(&a, &b, sizeof a), 0);
}

// write_checkpoint reads the live system's particle table and pair histories in place (no copy of them: the
// 105k scene's peak memory); its file holds exactly what the copied state's does, pair by pair, bitwise.
TEST_F(CheckpointTest, TheInPlaceWriteHoldsWhatTheCopiedStateHolds) {
  Simulation sim(scene(), 2);
  sim.advance_steps(1500);  // the bed settled on the substrate: many pair and wall contacts
  ASSERT_GT(sim.system().contact_count(), 100u);
  sim.write_checkpoint(path("in_place.h5"));
  write_checkpoint_file(path("copied.h5"), sim.export_state());
  const SimulationState a = read_checkpoint_file(path("in_place.h5"));
  const SimulationState b = read_checkpoint_file(path("copied.h5"));
  auto same_bits = [](const auto& x, const auto& y) { return std::memcmp(&x, &y, sizeof x) == 0; };
  auto same_history = [&](const ContactHistory& x, const ContactHistory& y) {
    return same_bits(x.tangential.spring, y.tangential.spring) && x.tangential.stuck == y.tangential.stuck &&
           same_bits(x.rolling.spring, y.rolling.spring) && x.rolling.stuck == y.rolling.stuck;
  };
  EXPECT_EQ(a.state_hash, b.state_hash);
  ASSERT_EQ(a.particles.size(), sim.system().particles().size());
  ASSERT_EQ(a.particles.size(), b.particles.size());
  for (std::size_t i = 0; i < a.particles.size(); ++i) {
    EXPECT_TRUE(same_bits(a.particles.position[i], b.particles.position[i])) << i;
    EXPECT_TRUE(same_bits(a.particles.angular_velocity[i], b.particles.angular_velocity[i])) << i;
    EXPECT_EQ(a.particles.id[i], b.particles.id[i]) << i;
  }
  ASSERT_EQ(a.pair_history.size(), sim.system().contact_count());
  ASSERT_EQ(a.pair_history.size(), b.pair_history.size());
  std::size_t loaded_springs = 0;
  for (std::size_t k = 0; k < a.pair_history.size(); ++k) {
    const PairHistoryRecord &x = a.pair_history[k], &y = b.pair_history[k];
    EXPECT_EQ(x.id_a, y.id_a) << k;
    EXPECT_EQ(x.id_b, y.id_b) << k;
    EXPECT_TRUE(same_history(x.history, y.history)) << k;
    loaded_springs += norm2(x.history.tangential.spring) > 0.0;
  }
  EXPECT_GT(loaded_springs, 0u);  // the comparison saw real histories, not zeros
  ASSERT_EQ(a.wall_history.size(), b.wall_history.size());
  EXPECT_GT(a.wall_history.size(), 0u);
  for (std::size_t k = 0; k < a.wall_history.size(); ++k) {
    EXPECT_EQ(a.wall_history[k].id, b.wall_history[k].id) << k;
    EXPECT_EQ(a.wall_history[k].body, b.wall_history[k].body) << k;
    EXPECT_TRUE(same_history(a.wall_history[k].history, b.wall_history[k].history)) << k;
  }
  // And the in-place file resumes to the saved state.
  const auto restored = Simulation::from_checkpoint(path("in_place.h5"), 1);
  EXPECT_EQ(restored->system().state_hash(), sim.system().state_hash());
}

// The resume looks pair histories up in place by their key: records out of key order still restore the state
// bitwise, and a pair listed twice is refused (which of the two would be meant?).
TEST_F(CheckpointTest, PairHistoriesRestoreInAnyOrderAndOnlyOnce) {
  Simulation sim(scene(), 1);
  sim.advance_steps(1500);
  SimulationState reversed = sim.export_state();
  ASSERT_GT(reversed.pair_history.size(), 100u);
  std::reverse(reversed.pair_history.begin(), reversed.pair_history.end());
  write_checkpoint_file(path("reversed.h5"), reversed);
  EXPECT_EQ(Simulation::from_checkpoint(path("reversed.h5"), 1)->system().state_hash(),
            sim.system().state_hash());

  SimulationState twice = sim.export_state();
  twice.pair_history.push_back(twice.pair_history[twice.pair_history.size() / 2]);
  write_checkpoint_file(path("twice.h5"), twice);
  try {
    Simulation::from_checkpoint(path("twice.h5"), 1);
    ADD_FAILURE() << "a pair history listed twice was accepted";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("listed twice"), std::string::npos) << e.what();
  }
}

// Every field of a checkpoint is required: one with a field missing is refused, and so is a checkpoint of
// a format version this build does not read (an older build's), with a message that names its version and
// the versions this build reads. A version-4 checkpoint (the same fields less the snapshots' body poses) is
// read, its snapshots without poses, and continues the same state.
TEST_F(CheckpointTest, ACheckpointWithoutAFieldOrOfAnotherVersionIsRefused) {
  Simulation sim(scene({"output.snapshot_interval=0.2 ms"}), 1);
  while (sim.stage() == Stage::Fill || sim.stage() == Stage::Settle) sim.advance_steps(50);
  ASSERT_NE(sim.export_state().run.settle_ended_by, "none");
  sim.write_checkpoint(path("now.h5"));
  ASSERT_FALSE(sim.export_state().snapshots.empty());
  ASSERT_FALSE(sim.export_state().snapshots.front().bodies.empty());
  auto edited = [&](const std::string& name, const std::function<void(hid_t)>& edit) {
    fs::copy_file(path("now.h5"), path(name));
    const hid_t f = H5Fopen(path(name).c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    EXPECT_GE(f, 0);
    edit(f);
    H5Fclose(f);
    return path(name);
  };
  for (const auto& [object, attribute] :
       std::vector<std::pair<std::string, std::string>>{{"/checkpoint", "settle_ended_by"},
                                                        {"/checkpoint", "removed_behind_reservoir"},
                                                        {"/checkpoint", "overlap_max_run"},
                                                        {"/checkpoint", "numerics_freeze"},
                                                        {"/timers", "particle_steps"},
                                                        {"/timers", "neighbor_rebuilds"},
                                                        {"/neighbors", "rebuild_pending"}}) {
    const std::string file = edited(attribute + ".h5", [&, &o = object, &a = attribute](hid_t f) {
      EXPECT_GE(H5Adelete_by_name(f, o.c_str(), a.c_str(), H5P_DEFAULT), 0) << a;
    });
    EXPECT_THROW(Simulation::from_checkpoint(file, 1), CheckpointError) << attribute;
  }
  const std::string no_log =
      edited("no_log.h5", [](hid_t f) { EXPECT_GE(H5Ldelete(f, "/removed", H5P_DEFAULT), 0); });
  EXPECT_THROW(Simulation::from_checkpoint(no_log, 1), CheckpointError);
  auto set_version = [](hid_t f, std::int64_t v) {
    // (deleted and made anew: HDF5 1.10 cannot rewrite an attribute in dense storage in place)
    EXPECT_GE(H5Adelete_by_name(f, "/checkpoint", "format_version", H5P_DEFAULT), 0);
    const hid_t space = H5Screate(H5S_SCALAR);
    const hid_t a = H5Acreate_by_name(f, "/checkpoint", "format_version", H5T_NATIVE_INT64, space,
                                      H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    EXPECT_GE(H5Awrite(a, H5T_NATIVE_INT64, &v), 0);
    H5Aclose(a);
    H5Sclose(space);
  };
  const std::string older =
      edited("older.h5", [&](hid_t f) { set_version(f, kOldestReadableCheckpointVersion - 1); });
  try {
    Simulation::from_checkpoint(older, 1);
    ADD_FAILURE() << "an older version was accepted";
  } catch (const CheckpointError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("version " + std::to_string(kOldestReadableCheckpointVersion - 1)), std::string::npos)
        << m;
    EXPECT_NE(m.find("reads versions " + std::to_string(kOldestReadableCheckpointVersion) + " to " +
                     std::to_string(kCheckpointVersion)),
              std::string::npos)
        << m;
  }
  const std::string newer = edited("newer.h5", [&](hid_t f) { set_version(f, kCheckpointVersion + 1); });
  EXPECT_THROW(Simulation::from_checkpoint(newer, 1), CheckpointError);
  // Version 4: the snapshots' bodies groups did not exist.
  const std::string v4 = edited("v4.h5", [&](hid_t f) {
    set_version(f, 4);
    const std::size_t n = sim.export_state().snapshots.size();
    for (std::size_t k = 0; k < n; ++k)
      EXPECT_GE(H5Ldelete(f, ("/snapshots/" + std::to_string(k) + "/bodies").c_str(), H5P_DEFAULT), 0) << k;
  });
  const std::unique_ptr<Simulation> from_v4 = Simulation::from_checkpoint(v4, 1);
  EXPECT_EQ(from_v4->system().state_hash(), sim.system().state_hash());
  const SimulationState read_v4 = from_v4->export_state();
  ASSERT_EQ(read_v4.snapshots.size(), sim.export_state().snapshots.size());
  for (const ParticleSnapshot& snap : read_v4.snapshots) EXPECT_TRUE(snap.bodies.empty());
  EXPECT_EQ(Simulation::from_checkpoint(path("now.h5"), 1)->system().state_hash(), sim.system().state_hash());
}

// A checkpoint continues its run's physics whatever the resuming build's defaults: it records numerics.freeze
// (on by default since 2026-12-24), from_checkpoint takes the recorded one, and a simulation whose freeze
// differs refuses it.
TEST_F(CheckpointTest, AResumeKeepsTheFreezeItsRunHad) {
  auto written = [&](const std::string& name, const std::vector<std::string>& overrides,
                     std::optional<bool> record = std::nullopt) {
    Simulation sim(scene(overrides), 1);
    while (!sim.done() && sim.stage() != Stage::Spread) sim.advance_steps(50);
    SimulationState s = sim.export_state();
    EXPECT_EQ(s.freeze, sim.spec().numerics.freeze);
    if (record) s.freeze = *record;
    write_checkpoint_file(path(name), s);
    return path(name);
  };
  EXPECT_TRUE(Simulation::from_checkpoint(written("on.h5", {}), 1)->spec().numerics.freeze);
  EXPECT_FALSE(
      Simulation::from_checkpoint(written("off.h5", {"numerics.freeze=false"}), 1)->spec().numerics.freeze);
  // the record, not the scene's default, decides (a run before the settle has no sleepers to tell)
  const std::string recorded_off = written("recorded_off.h5", {}, false);
  EXPECT_FALSE(Simulation::from_checkpoint(recorded_off, 1)->spec().numerics.freeze);
  // loaded into a simulation whose freeze differs: refused, with the reason
  Simulation other(scene(), 1);
  try {
    other.load_checkpoint(recorded_off);
    FAIL() << "accepted";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("numerics.freeze"), std::string::npos) << e.what();
  }
}

// A checkpoint written after the run has finished (the stage Done) loads and holds the same state: the
// finished run's hash, its sleepers and its stop, and the loaded run's own checkpoint again. Both a spreading
// run and tiny.toml (fixed steps, the freeze on to the end: its sleepers are still asleep at the end).
TEST_F(CheckpointTest, AFinishedRunsCheckpointLoads) {
  const SceneSpec tiny =
      parse_scene_file(std::string(SPREADSIM_SOURCE_DIR) + "/tests/integration/data/tiny.toml");
  for (const SceneSpec& spec : {scene(), tiny}) {
    SCOPED_TRACE(spec.name);
    Simulation sim(spec, 2);
    sim.run();
    ASSERT_TRUE(sim.done());
    const std::uint64_t hash = sim.system().state_hash();
    sim.write_checkpoint(path("end.h5"));
    std::unique_ptr<Simulation> loaded;
    try {
      loaded = Simulation::from_checkpoint(path("end.h5"), 1);
    } catch (const std::exception& e) {
      FAIL() << e.what();
    }
    EXPECT_TRUE(loaded->done());
    EXPECT_EQ(loaded->system().state_hash(), hash);
    EXPECT_EQ(loaded->system().asleep_count(), sim.system().asleep_count());
    EXPECT_EQ(loaded->status().stop_reason, sim.status().stop_reason);
    loaded->write_checkpoint(path("again.h5"));
    EXPECT_EQ(Simulation::from_checkpoint(path("again.h5"), 2)->system().state_hash(), hash);
  }
}
