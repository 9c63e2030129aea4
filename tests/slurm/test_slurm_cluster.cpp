// `spreadsim sweep --slurm submit` against a real Slurm: each test starts a private one-node cluster (munge,
// slurmctld, slurmd; tests/slurm/local_slurm.sh, which needs root and the Debian packages slurmctld slurmd
// slurm-client munge) and stops it by its pids at the end. Without root or the packages the tests FAIL with
// local_slurm.sh's message: they are never skipped.
//   - a two-case sweep of a tiny scene is submitted, runs, and is collected (two rows in sweep.csv);
//   - a task stopped by `scancel --batch --signal=TERM` once a periodic checkpoint exists leaves INCOMPLETE
//     "signal", the follow-up job resubmits it, and it ends COMPLETE with /particles/final bitwise equal to a
//     plain run's;
//   - a task killed with SIGKILL (its pid from `scontrol listpids`) resumes from its periodic checkpoint
//     (simulated-time interval, so the checkpoint's time is known) and ends bitwise equal.
// Waits poll the markers and the queue (sbatch --wait polls slowly) with generous limits that only guard
// against a hang; nothing asserts a duration.
#include <signal.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <functional>
#include <regex>
#include <thread>

#include "../support/mini_spread_scene.hpp"
#include "runtime/io/h5file.hpp"
#include "slurm_test_support.hpp"

namespace {

using namespace spreadsim::slurm_test;
using Clock = std::chrono::steady_clock;

std::string first_line(const std::string& s) { return s.substr(0, s.find('\n')); }

const std::string kTiny = source_path("tests/integration/data/tiny.toml");

// The mini spreading scene with a slow blade: a few seconds of run on one core, a checkpoint every 20 ms of
// simulated time (about 13 in the run), so a test can stop or kill the task after the first periodic one.
const std::string kSlowCase = " --grid 'stages.spread_velocity=5 mm/s'";
const std::string kCheckpointEvery = " --checkpoint-every '20 ms'";
constexpr double kCheckpointInterval_s = 20e-3;

class SlurmClusterTest : public TempDirTest {
 protected:
  void SetUp() override {
    TempDirTest::SetUp();
    if (HasFatalFailure()) return;
    // The cluster's state lives in a short path of its own: it holds Unix sockets (at most 107 characters).
    char state[] = "/tmp/spreadsim-slurm.XXXXXX";
    ASSERT_NE(::mkdtemp(state), nullptr) << "mkdtemp: " << std::strerror(errno);
    state_ = state;
    const Result r =
        sh("bash " + quote(source_path("tests/slurm/local_slurm.sh")) + " start " + quote(state_.string()));
    started_ = true;
    ASSERT_EQ(r.code, 0)
        << "cannot start the test cluster (tests/slurm/local_slurm.sh); the slurm tier needs root "
           "and the packages slurmctld slurmd slurm-client munge (.ci/run installs them):\n"
        << r.output;
    ::setenv("SLURM_CONF", (state_ / "slurm.conf").c_str(), 1);  // for sbatch, squeue, ... and the jobs
    spit(path("mini.toml"), spreadsim::testing::kMiniSpreadScene);
  }

  void TearDown() override {
    if (ref_.joinable()) ref_.join();
    if (started_) {
      // Nothing of ours may outlive the test: cancel what is left, wait for it to go, stop the daemons.
      sh("squeue --noheader --format=%A | xargs -r scancel");
      wait_for([&] { return queue().empty(); }, 60, "the queue to drain", false);
      const Result stop =
          sh("bash " + quote(source_path("tests/slurm/local_slurm.sh")) + " stop " + quote(state_.string()));
      EXPECT_EQ(stop.code, 0) << stop.output;
      ::unsetenv("SLURM_CONF");
      std::error_code ec;
      fs::remove_all(state_, ec);
    }
    TempDirTest::TearDown();
  }

  Result cli(const std::string& args) const {
    return sh("cd " + quote(tmp_.string()) + " && " + quote(bin_) + " " + args);
  }

  std::string queue() const { return sh("squeue --noheader --array --format='%i %T %r'").output; }

  // Polls PRED every 0.1 s for at most LIMIT_S; on a timeout the failure shows the queue and the daemons'
  // logs.
  bool wait_for(const std::function<bool()>& pred, double limit_s, const std::string& what,
                bool fail = true) {
    const auto end = Clock::now() + std::chrono::duration<double>(limit_s);
    while (Clock::now() < end) {
      if (pred()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    if (fail)
      ADD_FAILURE() << "gave up waiting for " << what << " after " << limit_s << " s\nqueue:\n"
                    << queue() << "\nslurmctld.log (end):\n"
                    << sh("tail -n 20 " + quote((state_ / "log/slurmctld.log").string())).output
                    << "\ntask logs:\n"
                    << sh("tail -n 30 " + quote(path("sw/slurm/logs").string()) + "/*").output;
    return false;
  }

  // Job ids in jobs.tsv: {round, kind, id}.
  std::vector<std::vector<std::string>> jobs() const {
    std::vector<std::vector<std::string>> out;
    for (const std::string& line : lines_of(slurp(path("sw/slurm/jobs.tsv")))) {
      if (line.rfind("round\t", 0) == 0) continue;
      std::vector<std::string> f;
      std::istringstream in(line);
      for (std::string cell; std::getline(in, cell, '\t');) f.push_back(cell);
      out.push_back({f.at(0), f.at(1), f.at(2)});
    }
    return out;
  }

  // The simulated time of case 0's checkpoint (-1: none yet, or just being replaced).
  double checkpoint_time_s() const {
    const fs::path p = path("sw/case_0/checkpoint.h5");
    if (!fs::exists(p)) return -1;
    try {
      return spreadsim::H5Reader(p.string()).read_attribute_double("/checkpoint", "time_s");
    } catch (const std::exception&) {
      return -1;
    }
  }

  // The plain run of the slow case, started in the background while Slurm runs it.
  void start_reference() {
    ref_ = std::thread([this] {
      ref_result_ = cli("run mini.toml --set 'stages.spread_velocity=5 mm/s' --out ref --threads 1 -q");
    });
  }
  void finish_reference() {
    ref_.join();
    ASSERT_EQ(ref_result_.code, 0) << ref_result_.output;
  }

  // Submits the slow case, waits for its first periodic checkpoint; the array job's id.
  std::string submit_slow_case_and_wait_for_a_checkpoint() {
    const Result sub = cli("sweep mini.toml" + kSlowCase +
                           " --out sw --slurm submit --time 0:05:00 --cpus 1" + kCheckpointEvery);
    EXPECT_EQ(sub.code, 0) << sub.output;
    if (sub.code != 0) return "";
    const auto j = jobs();
    EXPECT_EQ(j.size(), 2u);
    if (j.size() != 2u) return "";
    // The start checkpoint has t = 0; the first periodic one t >= 20 ms.
    if (!wait_for([&] { return checkpoint_time_s() >= kCheckpointInterval_s; }, 120, "a periodic checkpoint"))
      return "";
    EXPECT_FALSE(fs::exists(path("sw/case_0/COMPLETE"))) << "the case finished before the test could stop it";
    return j[0][2];
  }

  // The case resubmitted by the follow-up and complete, the queue empty; the second round's task log.
  std::string wait_for_the_resubmitted_case(const std::string& first_array) {
    EXPECT_TRUE(wait_for([&] { return fs::exists(path("sw/case_0/COMPLETE")) && queue().empty(); }, 180,
                         "the resubmitted case to complete"));
    const auto j = jobs();
    // Round 1: the array and its follow-up; round 2: the follow-up's array and the next follow-up.
    EXPECT_EQ(j.size(), 4u) << slurp(path("sw/slurm/jobs.tsv"));
    if (j.size() < 3) return "";
    EXPECT_EQ(j[2][0], "2");
    EXPECT_EQ(j[2][1], "array");
    EXPECT_NE(j[2][2], first_array);
    return slurp(path("sw/slurm/logs/" + j[2][2] + "_0.out"));
  }

  fs::path state_;
  bool started_ = false;
  std::thread ref_;
  Result ref_result_;
};

TEST_F(SlurmClusterTest, TwoCaseSweepIsSubmittedRunAndCollected) {
  const Result sub =
      cli("sweep " + quote(kTiny) +
          " --grid stages.fixed_steps=100,200 --out sw --slurm submit --time 0:05:00 --cpus 1");
  ASSERT_EQ(sub.code, 0) << sub.output;
  ASSERT_TRUE(wait_for(
      [&] {
        return fs::exists(path("sw/case_0/COMPLETE")) && fs::exists(path("sw/case_1/COMPLETE")) &&
               queue().empty();
      },
      120, "both cases to complete"));

  // The last case and the follow-up wrote the table; collect writes it again.
  EXPECT_EQ(lines_of(slurp(path("sw/sweep.csv"))).size(), 3u) << slurp(path("sw/sweep.csv"));
  fs::remove(path("sw/sweep.csv"));
  const Result col =
      cli("sweep " + quote(kTiny) + " --grid stages.fixed_steps=100,200 --out sw --slurm collect");
  ASSERT_EQ(col.code, 0) << col.output;
  const std::vector<std::string> rows = lines_of(slurp(path("sw/sweep.csv")));
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[1].rfind("0,100,", 0), 0u) << rows[1];
  EXPECT_EQ(rows[2].rfind("1,200,", 0), 0u) << rows[2];

  const Result st =
      cli("sweep " + quote(kTiny) + " --grid stages.fixed_steps=100,200 --out sw --slurm status");
  ASSERT_EQ(st.code, 0) << st.output;
  EXPECT_TRUE(contains(st.output, "case 0: done\ncase 1: done\n2 cases: 2 done\n")) << st.output;

  // One array and its follow-up, which found nothing left; one log per task.
  const auto j = jobs();
  ASSERT_EQ(j.size(), 2u) << slurp(path("sw/slurm/jobs.tsv"));
  EXPECT_EQ(j[0][1], "array");
  EXPECT_EQ(j[1][1], "followup");
  EXPECT_TRUE(
      contains(slurp(path("sw/slurm/logs/" + j[0][2] + "_1.out")), "case 1 of 2: stages.fixed_steps=200"));
  EXPECT_TRUE(contains(slurp(path("sw/slurm/logs/followup_" + j[1][2] + ".out")), "nothing to submit"));
  // The task ran on the one core it asked for.
  EXPECT_TRUE(contains(slurp(path("sw/case_0/summary.json")), "\"threads\": 1"));
}

TEST_F(SlurmClusterTest, TaskStoppedBySignalIsResubmittedAndEndsBitwiseEqual) {
  start_reference();
  const std::string array = submit_slow_case_and_wait_for_a_checkpoint();
  if (array.empty()) {
    finish_reference();
    FAIL() << "no task to stop";
  }
  // Slurm's warning signal, now: it goes to the batch shell, which is spreadsim (exec).
  const Result sc = sh("scancel --batch --signal=TERM " + array + "_0");
  ASSERT_EQ(sc.code, 0) << sc.output;
  const std::string log2 = wait_for_the_resubmitted_case(array);
  finish_reference();

  // The first attempt stopped cleanly (INCOMPLETE "signal", exit 4: FAILED 4:0); the second resumed from the
  // checkpoint it wrote (not from the start) and knew why the first had ended.
  const std::string log1 = slurp(path("sw/slurm/logs/" + array + "_0.out"));
  EXPECT_TRUE(contains(log1, "case 0: stopped (signal)")) << log1;
  const std::string job1 = sh("scontrol show job " + array + "_0").output;
  EXPECT_TRUE(contains(job1, "JobState=FAILED")) << job1;
  EXPECT_TRUE(contains(job1, "ExitCode=4:0")) << job1;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(log2, m,
                                std::regex("case 0: resuming from .* at t = ([0-9.]+) ms .*last attempt: "
                                           "signal\\)")))
      << log2;
  EXPECT_GE(std::stod(m[1]), kCheckpointInterval_s * 1e3);
  EXPECT_EQ(slurp(path("sw/case_0/COMPLETE")), "complete\n");
  expect_same_final(path("ref/result.h5").string(), path("sw/case_0/result.h5").string());
  EXPECT_EQ(
      spreadsim::H5Reader(path("sw/case_0/result.h5").string()).read_attribute_int64("/summary", "steps"),
      spreadsim::H5Reader(path("ref/result.h5").string()).read_attribute_int64("/summary", "steps"));
}

TEST_F(SlurmClusterTest, TaskKilledMidRunResumesFromItsPeriodicCheckpoint) {
  start_reference();
  const std::string array = submit_slow_case_and_wait_for_a_checkpoint();
  if (array.empty()) {
    finish_reference();
    FAIL() << "no task to kill";
  }
  // The task's processes as slurmd sees them (listpids takes the task's own job id); spreadsim is the batch
  // step's (exec'd) process.
  const std::string job =
      first_line(sh("squeue --noheader --array --jobs=" + array + "_0 --format=%A").output);
  const Result pids = sh("scontrol listpids " + job);
  ASSERT_EQ(pids.code, 0) << pids.output;
  pid_t victim = 0;
  for (const std::string& line : lines_of(pids.output)) {
    const pid_t pid = static_cast<pid_t>(std::atol(line.c_str()));
    if (pid > 0 && contains(slurp("/proc/" + std::to_string(pid) + "/comm"), "spreadsim")) victim = pid;
  }
  ASSERT_GT(victim, 0) << "no spreadsim among the job's pids:\n" << pids.output;
  ASSERT_EQ(::kill(victim, SIGKILL), 0);
  const std::string log2 = wait_for_the_resubmitted_case(array);
  finish_reference();

  const std::string job1 = sh("scontrol show job " + array + "_0").output;
  EXPECT_TRUE(contains(job1, "ExitCode=0:9")) << job1;  // killed by signal 9
  std::smatch m;
  ASSERT_TRUE(std::regex_search(log2, m,
                                std::regex("case 0: resuming from .* at t = ([0-9.]+) ms .*last attempt: "
                                           "killed, no clean stop\\)")))
      << log2;
  EXPECT_GE(std::stod(m[1]), kCheckpointInterval_s * 1e3);
  expect_same_final(path("ref/result.h5").string(), path("sw/case_0/result.h5").string());
}

}  // namespace
