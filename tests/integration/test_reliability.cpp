// Finished work is never lost. The CLI (the built binary, as a child process) with a write made to fail as on
// a full disk at each write path (SPREADSIM_FAIL_WRITES, runtime/io/write_faults.hpp): the exit code, the
// message and the files left, and that `run --resume` then finishes with the uninterrupted result; a run
// killed with SIGKILL at random moments (and inside checkpoint writes) resumed until it completes, bitwise
// the uninterrupted run; a directory holding a run refused without --overwrite; a scene too big for the
// memory refused before anything is allocated.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "../support/mini_spread_scene.hpp"
#include "../support/process.hpp"
#include "runtime/io/h5file.hpp"
#include "runtime/io/json.hpp"
#include "runtime/run/resource_estimate.hpp"
#include "runtime/run/simulation.hpp"
#include "runtime/scene/scene_parser.hpp"

namespace fs = std::filesystem;
using namespace spreadsim;
using namespace spreadsim::testing;

namespace {

std::string data(const std::string& name) {
  return std::string(SPREADSIM_SOURCE_DIR) + "/tests/integration/data/" + name;
}

class ReliabilityTest : public ::testing::Test {
 protected:
  void SetUp() override {
    bin_ = spreadsim_binary();
    ASSERT_TRUE(fs::exists(bin_)) << "spreadsim binary not found at " << bin_;
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    tmp_ = fs::temp_directory_path() / ("spreadsim_rel_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(tmp_);
    fs::create_directories(tmp_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(tmp_, ec);
  }
  // `spreadsim ARGS` in the temporary directory, with SPREADSIM_FAIL_WRITES=FAULTS when given.
  Result cli(const std::string& args, const std::string& faults = "") const {
    const std::string env = faults.empty() ? "" : "SPREADSIM_FAIL_WRITES=" + quote(faults) + " ";
    return sh("cd " + quote(tmp_) + " && " + env + quote(bin_) + " " + args);
  }
  fs::path path(const std::string& rel) const { return tmp_ / rel; }
  // The files of DIR whose names end in .tmp or hold ".tmp." (a write's temporary file left behind).
  std::vector<std::string> temporaries(const std::string& dir) const {
    std::vector<std::string> out;
    for (const auto& e : fs::directory_iterator(path(dir))) {
      const std::string n = e.path().filename().string();
      if (n.find(".tmp") != std::string::npos) out.push_back(n);
    }
    return out;
  }
  std::uint64_t checkpoint_step(const std::string& file) const {
    return Simulation::from_checkpoint(path(file).string(), 1)->system().steps_done();
  }
  std::string bin_;
  fs::path tmp_;
};

bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

const std::string kTiny = " " + quote(data("tiny.toml")) + " --threads 1 -q";

// ---- each write path made to fail ----

// Every checkpoint after the first fails: warnings, the run goes on to its complete result, and the first
// checkpoint (step 0) stays, readable; no temporary file is left.
TEST_F(ReliabilityTest, AFailedPeriodicCheckpointIsAWarningAndKeepsThePreviousOne) {
  const Result r = cli("run" + kTiny + " --out run --checkpoint-every steps:500", "*/run/checkpoint.h5@2-");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(has(r.output, "warning: cannot write the checkpoint run/checkpoint.h5")) << r.output;
  EXPECT_TRUE(has(r.output, "No space left on device")) << r.output;
  EXPECT_TRUE(has(r.output, "the run goes on")) << r.output;
  EXPECT_TRUE(fs::exists(path("run/COMPLETE")));
  EXPECT_EQ(read_json_file(path("run/summary.json").string()).at("steps"), 2000);
  EXPECT_EQ(checkpoint_step("run/checkpoint.h5"), 0u);
  EXPECT_TRUE(temporaries("run").empty()) << temporaries("run")[0];
}

// The checkpoint of a stop (walltime) fails: a warning, exit 4, the incomplete result written, the start's
// checkpoint kept.
TEST_F(ReliabilityTest, AFailedStopCheckpointKeepsTheLastOne) {
  const Result r =
      cli("run" + kTiny +
              " --out run --set stages.fixed_steps=1000000000 --set stages.max_time=1e6 --walltime "
              "0:00:01 --checkpoint-every steps:1000000000",
          "*/run/checkpoint.h5@2-");
  ASSERT_EQ(r.code, 4) << r.output;
  EXPECT_TRUE(has(r.output, "warning: cannot write the checkpoint run/checkpoint.h5")) << r.output;
  EXPECT_EQ(slurp(path("run/INCOMPLETE")), "walltime\n");
  EXPECT_TRUE(fs::exists(path("run/result.h5")));
  EXPECT_EQ(checkpoint_step("run/checkpoint.h5"), 0u);
  EXPECT_TRUE(temporaries("run").empty());
}

// result.h5 fails at the end: exit 1 naming the file and the cause; the last checkpoint is kept, and `run
// --resume` finishes with the result, equal to the uninterrupted run's.
TEST_F(ReliabilityTest, AFailedResultKeepsTheLastCheckpointAndResumeFinishes) {
  ASSERT_EQ(cli("run" + kTiny + " --out ref").code, 0);
  const Result r = cli("run" + kTiny + " --out run --checkpoint-every steps:500", "*/run/result.h5");
  ASSERT_EQ(r.code, 1) << r.output;
  EXPECT_TRUE(has(r.output, "error: cannot write the result to run: hdf5: run/result.h5.tmp:")) << r.output;
  EXPECT_TRUE(has(r.output, "No space left on device")) << r.output;
  EXPECT_TRUE(has(r.output, "the last checkpoint run/checkpoint.h5 is kept")) << r.output;
  EXPECT_TRUE(has(r.output, "spreadsim run --resume run")) << r.output;
  EXPECT_FALSE(fs::exists(path("run/result.h5")));
  EXPECT_FALSE(fs::exists(path("run/COMPLETE")));
  EXPECT_EQ(slurp(path("run/INCOMPLETE")), "result not written\n");
  EXPECT_EQ(checkpoint_step("run/checkpoint.h5"), 1500u);
  EXPECT_TRUE(temporaries("run").empty());

  const Result resumed = cli("run --resume run --threads 1 -q");
  ASSERT_EQ(resumed.code, 0) << resumed.output;
  EXPECT_TRUE(fs::exists(path("run/COMPLETE")));
  EXPECT_EQ(read_dataset_double(path("run/result.h5").string(), "/particles/final/position"),
            read_dataset_double(path("ref/result.h5").string(), "/particles/final/position"));
}

// A full disk at the end: neither the result nor the end state can be written; the last periodic checkpoint
// stays, and the resume from it finishes with the uninterrupted result.
TEST_F(ReliabilityTest, AFullDiskAtTheEndKeepsTheLastCheckpoint) {
  ASSERT_EQ(cli("run" + kTiny + " --out ref").code, 0);
  // Checkpoints at 0, 500, 1000, 1500 succeed; the end state's (the fifth) fails, as does the result.
  const Result r = cli("run" + kTiny + " --out run --checkpoint-every steps:500",
                       "*/run/result.h5,*/run/checkpoint.h5@5-");
  ASSERT_EQ(r.code, 1) << r.output;
  EXPECT_TRUE(has(r.output, "the last checkpoint run/checkpoint.h5 is kept")) << r.output;
  EXPECT_EQ(checkpoint_step("run/checkpoint.h5"), 1500u);
  EXPECT_TRUE(temporaries("run").empty());
  const Result resumed = cli("run --resume run --threads 1 -q");
  ASSERT_EQ(resumed.code, 0) << resumed.output;
  EXPECT_EQ(read_dataset_double(path("run/result.h5").string(), "/particles/final/position"),
            read_dataset_double(path("ref/result.h5").string(), "/particles/final/position"));
}

// summary.json fails: exit 1 naming it, no temporary file, not COMPLETE.
TEST_F(ReliabilityTest, AFailedSummaryIsAnError) {
  const Result r = cli("run" + kTiny + " --out run", "*/run/summary.json");
  ASSERT_EQ(r.code, 1) << r.output;
  EXPECT_TRUE(has(r.output, "summary.json.tmp: No space left on device")) << r.output;
  EXPECT_FALSE(fs::exists(path("run/COMPLETE")));
  EXPECT_TRUE(temporaries("run").empty());
}

// The status file fails from its second line: one warning, the run completes, the first line stays whole.
TEST_F(ReliabilityTest, AFailedStatusFileIsAWarning) {
  const Result r = cli("run" + kTiny + " --out run --status st.jsonl", "*/st.jsonl@2-");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(has(r.output, "warning: cannot write st.jsonl: No space left on device; no more status lines"))
      << r.output;
  const std::vector<std::string> lines = lines_of(slurp(path("st.jsonl")));
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(Json::parse(lines[0]).at("event"), "progress");
  EXPECT_TRUE(fs::exists(path("run/COMPLETE")));
}

// sweep.csv fails: exit 1 naming it; the cases are complete and no temporary file is left.
TEST_F(ReliabilityTest, AFailedSweepTableIsAnError) {
  const Result r = cli("sweep" + kTiny + " --grid stages.fixed_steps=10,20 --out sw", "*/sw/sweep.csv");
  ASSERT_EQ(r.code, 1) << r.output;
  EXPECT_TRUE(has(r.output, "sweep.csv.tmp.")) << r.output;
  EXPECT_TRUE(has(r.output, "No space left on device")) << r.output;
  EXPECT_TRUE(fs::exists(path("sw/case_0/COMPLETE")));
  EXPECT_TRUE(fs::exists(path("sw/case_1/COMPLETE")));
  EXPECT_FALSE(fs::exists(path("sw/sweep.csv")));
  EXPECT_TRUE(temporaries("sw").empty());
}

// ---- a rerun into a directory that holds a run ----

TEST_F(ReliabilityTest, ARunIntoADirectoryHoldingARunIsRefusedWithoutOverwrite) {
  ASSERT_EQ(cli("run" + kTiny + " --out run").code, 0);
  const auto before = fs::last_write_time(path("run/result.h5"));
  const Result again = cli("run" + kTiny + " --out run --set stages.fixed_steps=10");
  ASSERT_EQ(again.code, 2) << again.output;
  EXPECT_TRUE(has(again.output, "error: run holds a complete result (COMPLETE, result.h5)")) << again.output;
  EXPECT_TRUE(has(again.output, "`spreadsim run --resume run`")) << again.output;
  EXPECT_TRUE(has(again.output, "--overwrite")) << again.output;
  EXPECT_EQ(fs::last_write_time(path("run/result.h5")), before);
  EXPECT_EQ(read_json_file(path("run/summary.json").string()).at("steps"), 2000);
  // Bad input with --overwrite leaves the earlier run as it was.
  EXPECT_EQ(cli("run" + kTiny + " --out run --overwrite --set geometry.nope=1").code, 2);
  EXPECT_EQ(fs::last_write_time(path("run/result.h5")), before);
  // --overwrite replaces it.
  const Result over = cli("run" + kTiny + " --out run --set stages.fixed_steps=10 --overwrite");
  ASSERT_EQ(over.code, 0) << over.output;
  EXPECT_EQ(read_json_file(path("run/summary.json").string()).at("steps"), 10);
  EXPECT_EQ(cli("run --resume run --overwrite").code, 2);
  // --overwrite removes every file of the earlier run, layer.h5 too: a replacing run that cannot write its
  // layer file leaves none, not the earlier run's beside its own result.
  ASSERT_TRUE(fs::exists(path("run/layer.h5")));
  const Result no_layer =
      cli("run" + kTiny + " --out run --set stages.fixed_steps=20 --overwrite", "*/run/layer.h5");
  EXPECT_EQ(no_layer.code, 1) << no_layer.output;
  EXPECT_FALSE(fs::exists(path("run/layer.h5"))) << no_layer.output;

  // A run killed before its end (INCOMPLETE "running" and a checkpoint) is refused too, naming both.
  fs::create_directories(path("killed"));
  spit(path("killed/INCOMPLETE"), "running\n");
  fs::copy_file(path("run/result.h5"), path("killed/checkpoint.h5"));
  const Result killed = cli("run" + kTiny + " --out killed");
  ASSERT_EQ(killed.code, 2) << killed.output;
  EXPECT_TRUE(has(killed.output, "an incomplete result (INCOMPLETE: killed or still running)"))
      << killed.output;
  EXPECT_TRUE(has(killed.output, "a checkpoint (checkpoint.h5)")) << killed.output;
  // A directory of other files is no run's.
  fs::create_directories(path("other"));
  spit(path("other/notes.txt"), "mine\n");
  EXPECT_EQ(cli("run" + kTiny + " --out other").code, 0);
  EXPECT_EQ(slurp(path("other/notes.txt")), "mine\n");
}

// ---- memory ----

// A scene too big for the memory is refused before anything is allocated (exit 2, the estimate and the
// limit), by check and run alike; --ignore-memory-limit overrides; check prints the estimate.
TEST_F(ReliabilityTest, AScenePastTheMemoryLimitIsRefused) {
  const std::string roller = quote(std::string(SPREADSIM_SOURCE_DIR) + "/benchmarks/scenes/roller_tiny.toml");
  const Result huge = cli("check " + roller + " --set powder.count=100000000 --memory-limit 8G");
  ASSERT_EQ(huge.code, 2) << huge.output;
  EXPECT_TRUE(has(huge.output,
                  "error: the run needs about 115 GB of memory (estimated peak for 100000000 "
                  "particles), more than the 8.59 GB available (--memory-limit)"))
      << huge.output;
  EXPECT_TRUE(has(huge.output, "--ignore-memory-limit")) << huge.output;
  EXPECT_FALSE(has(huge.output, "bad_alloc"));

  const Result ok = cli("check " + roller + " --memory-limit 8G");
  ASSERT_EQ(ok.code, 0) << ok.output;
  EXPECT_TRUE(has(ok.output, "estimated peak memory: 23.6 MB")) << ok.output;  // 2000 particles
  EXPECT_TRUE(has(ok.output, "(8.59 GB available: --memory-limit)")) << ok.output;

  const Result small = cli("run" + kTiny + " --out run --memory-limit 10M");
  ASSERT_EQ(small.code, 2) << small.output;
  EXPECT_TRUE(has(small.output, "more than the 10.5 MB available (--memory-limit)")) << small.output;
  EXPECT_FALSE(fs::exists(path("run")));
  EXPECT_EQ(cli("run" + kTiny + " --out run --memory-limit 10M --ignore-memory-limit").code, 0);
  EXPECT_EQ(cli("check " + quote(data("tiny.toml")) + " --memory-limit 10x").code, 2);
}

// The model against the peak resident sets measured on the shipped scenes (resource_estimate.hpp), each
// within 25 %.
TEST(RunEstimate, PeakMemoryWithinAQuarterOfTheMeasured) {
  struct Case {
    const char* scene;
    std::vector<std::string> sets;
    double measured_bytes;
  };
  const std::string dir = std::string(SPREADSIM_SOURCE_DIR) + "/";
  const std::vector<Case> cases = {
      {"benchmarks/scenes/roller_tiny.toml", {}, 21.2e6},
      {"scenes/thick_layer.toml", {"stages.max_time=0.045 s"}, 139e6},
      {"scenes/roller_counter_rotation.toml", {}, 85e6},
  };
  for (const Case& c : cases) {
    const RunEstimate e = estimate_run(parse_scene_file(dir + c.scene, c.sets));
    EXPECT_NEAR(e.peak_memory_bytes, c.measured_bytes, 0.25 * c.measured_bytes) << c.scene;
  }
  EXPECT_EQ(parse_byte_size("8G"), 8.0 * 1073741824.0);
  EXPECT_EQ(parse_byte_size("300k"), 300.0 * 1024.0);
  EXPECT_EQ(parse_byte_size("1.5GiB"), 1.5 * 1073741824.0);
  EXPECT_EQ(parse_byte_size("512MB"), 512.0 * 1048576.0);
  EXPECT_THROW(parse_byte_size("12 parsecs"), InputError);
  EXPECT_THROW(parse_byte_size("-1G"), InputError);
}

// ---- killed at random moments ----

// A --checkpoint-every steps:50 run of the 300-particle spreading scene killed with SIGKILL at random
// moments (a fixed seed) and resumed each time ends bitwise as the uninterrupted run. Every other kill is
// aimed inside a checkpoint write: the attempt runs with SPREADSIM_PAUSE_WRITES (each checkpoint waits 300
// ms with its temporary file written, before its rename), and the kill comes once checkpoint.h5.tmp exists.
TEST_F(ReliabilityTest, KilledAtRandomMomentsAndInsideCheckpointWritesResumesBitwise) {
  const std::string scene_file = path("mini.toml").string();
  spit(scene_file, spreadsim::testing::kMiniSpreadScene);
  const std::string log = path("log.txt").string();
  ASSERT_EQ(
      wait_exit(spawn(bin_, {"run", scene_file, "--out", path("ref").string(), "-q", "--threads", "1"}, log)),
      0)
      << slurp(log);
  const fs::path dir = path("killed");
  const fs::path ckpt = dir / "checkpoint.h5", tmp = dir / "checkpoint.h5.tmp";
  std::mt19937 rng(20261225);
  std::uniform_int_distribution<int> delay_ms(5, 150);
  int kills = 0, inside_writes = 0, code = -1;
  for (int attempt = 0; attempt < 30 && code != 0; ++attempt) {
    std::vector<std::string> args = {"run"};
    if (fs::exists(ckpt))
      args.insert(args.end(), {"--resume", dir.string()});
    else
      args.insert(args.end(), {scene_file, "--out", dir.string(), "--overwrite"});
    args.insert(args.end(), {"-q", "--threads", "1", "--checkpoint-every", "steps:50"});
    const bool kill = attempt < 10;
    const bool aim_at_write = kill && attempt % 2 == 1;
    if (aim_at_write) ::setenv("SPREADSIM_PAUSE_WRITES", "*/checkpoint.h5:300", 1);
    const auto started = fs::file_time_type::clock::now();
    const pid_t pid = spawn(bin_, args, log);
    ::unsetenv("SPREADSIM_PAUSE_WRITES");
    if (kill) {
      if (aim_at_write) {  // keyed to the file (this attempt's, not one an earlier kill left), not to the
                           // clock
        std::error_code ec;
        for (int w = 0; w < 3000 && !(fs::exists(tmp) && fs::last_write_time(tmp, ec) >= started); ++w)
          std::this_thread::sleep_for(std::chrono::milliseconds(2));
      } else {
        for (int w = 0; w < 3000 && !fs::exists(ckpt); ++w)
          std::this_thread::sleep_for(std::chrono::milliseconds(10));
        std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms(rng)));
      }
      ::kill(pid, SIGKILL);
    }
    code = wait_exit(pid);
    ASSERT_TRUE(code == 0 || code == -SIGKILL) << "exit " << code << "\n" << slurp(log);
    if (code == -SIGKILL) {
      ++kills;
      // A kill inside a write leaves its temporary file (this attempt's, not one an earlier kill left).
      std::error_code ec;
      inside_writes += fs::exists(tmp) && fs::last_write_time(tmp, ec) >= started;
    }
  }
  ASSERT_EQ(code, 0) << slurp(log);
  std::printf("kills: %d, %d of them inside a checkpoint write\n", kills, inside_writes);
  RecordProperty("kills", kills);
  RecordProperty("kills_inside_checkpoint_writes", inside_writes);
  EXPECT_GE(kills, 8);
  EXPECT_GE(inside_writes, 5);  // the aimed ones, at least
  EXPECT_TRUE(fs::exists(dir / "COMPLETE"));
  for (const char* f : {"position", "velocity", "angular_velocity", "force", "torque"})
    EXPECT_EQ(read_dataset_double((dir / "result.h5").string(), std::string("/particles/final/") + f),
              read_dataset_double(path("ref/result.h5").string(), std::string("/particles/final/") + f))
        << f;
  EXPECT_EQ(H5Reader((dir / "result.h5").string()).read_attribute_int64("/summary", "steps"),
            H5Reader(path("ref/result.h5").string()).read_attribute_int64("/summary", "steps"));
}

}  // namespace
