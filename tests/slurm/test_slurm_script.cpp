// `spreadsim sweep --slurm` without a cluster: the generated job script against a golden file, and fake
// `sbatch`, `squeue` and `scontrol` (shell scripts on PATH that log their arguments and print what the test
// gives them): the arguments of every submission, array ranges, splitting past MaxArraySize, only unfinished
// cases, the follow-up job, case states, the last round, bad input; and the task side (SIGUSR1,
// SLURM_CPUS_PER_TASK, resuming a case from its checkpoint, refusing another scene's checkpoint) run
// directly.
#include <signal.h>

#include <chrono>
#include <thread>

#include "runtime/io/json.hpp"
#include "runtime/sweep/slurm.hpp"
#include "slurm_test_support.hpp"

namespace {

using namespace spreadsim::slurm_test;
namespace sl = spreadsim::sweep::slurm;

const std::string kTiny = source_path("tests/integration/data/tiny.toml");

// sbatch: logs its arguments (one per line, "--" after each call), checks that the script it is given exists,
// prints the next job id (100, 101, ...); fails with Slurm's message when FAKE/sbatch_fails exists.
constexpr const char* kFakeSbatch = R"SH(#!/bin/sh
d="$FAKE_SLURM_DIR"
{ for a in "$@"; do printf '%s\n' "$a"; done; echo --; } >> "$d/sbatch.calls"
for a in "$@"; do
  case "$a" in *.sbatch) [ -r "$a" ] || { echo "sbatch: error: Unable to open file $a" >&2; exit 1; } ;; esac
done
if [ -f "$d/sbatch_fails" ]; then echo "sbatch: error: Batch job submission failed: Invalid account" >&2; exit 1; fi
n=$(cat "$d/next_id" 2>/dev/null || echo 100)
echo $((n + 1)) > "$d/next_id"
echo "$n"
)SH";
// squeue: prints FAKE/squeue.out (lines "%F|%K|%T|%r").
constexpr const char* kFakeSqueue = R"SH(#!/bin/sh
d="$FAKE_SLURM_DIR"
echo "$*" >> "$d/squeue.calls"
[ -f "$d/squeue_fails" ] && { echo "squeue: error: Unable to contact slurm controller" >&2; exit 1; }
cat "$d/squeue.out" 2>/dev/null
exit 0
)SH";
// scontrol show config: MaxArraySize from FAKE/max_array_size; without that file it fails like a host without
// a controller.
constexpr const char* kFakeScontrol = R"SH(#!/bin/sh
d="$FAKE_SLURM_DIR"
if [ "$1 $2" = "show config" ] && [ -f "$d/max_array_size" ]; then
  echo "Configuration data as of 2026-01-01T00:00:00"
  echo "MailProg                = /bin/mail"
  echo "MaxArraySize            = $(cat "$d/max_array_size")"
  echo "MaxJobCount             = 10000"
  exit 0
fi
echo "scontrol: error: resolve_ctls_from_dns_srv: res_nsearch error: Unknown host" >&2
exit 1
)SH";

class SlurmScriptTest : public TempDirTest {
 protected:
  void SetUp() override {
    TempDirTest::SetUp();
    fs::create_directories(path("fakebin"));
    fs::create_directories(path("fake"));
    for (auto [name, text] :
         {std::pair{"sbatch", kFakeSbatch}, {"squeue", kFakeSqueue}, {"scontrol", kFakeScontrol}}) {
      spit(path("fakebin") / name, text);
      fs::permissions(path("fakebin") / name, fs::perms::owner_all);
    }
  }

  // `spreadsim ARGS` in the test directory with the fakes first on PATH (and no real Slurm configuration).
  Result cli(const std::string& args, const std::string& env = "") const {
    return sh("cd " + quote(tmp_.string()) + " && env -u SLURM_CONF -u SLURM_CPUS_PER_TASK PATH=" +
              quote(path("fakebin").string()) + ":\"$PATH\" FAKE_SLURM_DIR=" + quote(path("fake").string()) +
              " " + env + " " + quote(bin_) + " " + args);
  }

  // The sbatch calls, each its argument list.
  std::vector<std::vector<std::string>> sbatch_calls() const {
    std::vector<std::vector<std::string>> calls(1);
    std::istringstream in(slurp(path("fake/sbatch.calls")));
    for (std::string line; std::getline(in, line);) {
      if (line == "--")
        calls.emplace_back();
      else
        calls.back().push_back(line);
    }
    calls.pop_back();
    return calls;
  }

  // The fixed paths of the generated text as placeholders.
  std::string generic(std::string text) const {
    const std::vector<std::pair<std::string, std::string>> subs = {
        {bin_, "@SPREADSIM@"}, {kTiny, "@SCENE@"}, {path("sw").string(), "@SWEEP@"}};
    for (const auto& [from, to] : subs)
      for (std::size_t p; (p = text.find(from)) != std::string::npos;) text.replace(p, from.size(), to);
    return text;
  }

  void expect_golden(const std::string& text, const std::string& name) const {
    const fs::path golden = source_path("tests/slurm/data/" + name);
    if (const char* up = std::getenv("SPREADSIM_UPDATE_GOLDEN"); up != nullptr && *up == '1')
      spit(golden, text);
    EXPECT_EQ(text, slurp(golden)) << "differs from " << golden
                                   << " (SPREADSIM_UPDATE_GOLDEN=1 rewrites it after a deliberate change)";
  }

  void make_marker(const std::string& rel, const std::string& text) const {
    fs::create_directories(path(rel).parent_path());
    spit(path(rel), text);
  }
};

const std::string kGrid4 = " --grid stages.fixed_steps=100,200 --grid numerics.dt_safety=0.5,1";

// ---- the script ----

TEST_F(SlurmScriptTest, ScriptMatchesTheGoldenFileAndSubmitsNothing) {
  // Case 1 is complete and case 4 failed: the script runs the other four.
  make_marker("sw/case_1/COMPLETE", "complete\n");
  make_marker("sw/case_4/FAILED", "numerical failure: step 3: overlap\n");
  const Result r =
      cli("sweep " + quote(kTiny) +
          " --set scene.seed=2 --grid stages.fixed_steps=100,200,300 --grid 'numerics.dt_safety=0.5,1'"
          " --out sw --slurm script --time 1:30:00 --cpus 8 --partition compute --max-running 4"
          " --sbatch-arg=--account=study --sbatch-arg=--mem=8G --checkpoint-every 'wall:15m'");
  ASSERT_EQ(r.code, 0) << r.output;
  expect_golden(generic(slurp(path("sw/slurm/array.sbatch"))), "array.sbatch.golden");
  expect_golden(generic(slurp(path("sw/slurm/followup.sbatch"))), "followup.sbatch.golden");
  EXPECT_TRUE(contains(r.output, "sbatch --array=0,2-3,5%4 " + path("sw/slurm/array.sbatch").string() + " 0"))
      << r.output;
  EXPECT_TRUE(contains(r.output, "case 4: not submitted: failed: numerical failure")) << r.output;
  EXPECT_FALSE(fs::exists(path("fake/sbatch.calls")));  // script submits nothing
  EXPECT_FALSE(fs::exists(path("sw/slurm/jobs.tsv")));
  EXPECT_TRUE(fs::is_directory(path("sw/slurm/logs")));  // Slurm does not create --output folders
  EXPECT_TRUE(fs::exists(path("sw/cases.json")));
  EXPECT_NE(fs::status(path("sw/slurm/array.sbatch")).permissions() & fs::perms::owner_exec, fs::perms::none);
  // A shell reads it (bash -n: syntax only).
  EXPECT_EQ(sh("bash -n " + quote(path("sw/slurm/array.sbatch").string())).code, 0);
  EXPECT_EQ(sh("bash -n " + quote(path("sw/slurm/followup.sbatch").string())).code, 0);
}

TEST_F(SlurmScriptTest, TheScriptsTaskCommandRunsItsCase) {
  // The script's own exec line, run as Slurm would run task 1 of the array with offset 2: case 3.
  ASSERT_EQ(cli("sweep " + quote(kTiny) + kGrid4 + " --out sw --slurm script --time 0:10:00 --cpus 1").code,
            0);
  const Result r = sh("cd " + quote(tmp_.string()) + " && SLURM_ARRAY_TASK_ID=1 SLURM_CPUS_PER_TASK=1 bash " +
                      quote(path("sw/slurm/array.sbatch").string()) + " 2");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(path("sw/case_3/COMPLETE"))) << r.output;
  EXPECT_FALSE(fs::exists(path("sw/case_1")));
  EXPECT_TRUE(contains(r.output, "case 3 of 4: stages.fixed_steps=200 numerics.dt_safety=1")) << r.output;
  // The default checkpoint interval under --slurm: the case wrote its start checkpoint.
  EXPECT_TRUE(fs::exists(path("sw/case_3/checkpoint.h5")));
}

// ---- submit ----

TEST_F(SlurmScriptTest, SubmitSubmitsOnlyUnfinishedCasesAndAFollowUp) {
  make_marker("sw/case_1/COMPLETE", "complete\n");
  make_marker("sw/case_2/FAILED", "bad input: checkpoint of another scene\n");
  const Result r = cli("sweep " + quote(kTiny) + kGrid4 + " --out sw --slurm submit --time 0:20:00 --cpus 2");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto calls = sbatch_calls();
  ASSERT_EQ(calls.size(), 2u) << slurp(path("fake/sbatch.calls"));
  const std::string script = path("sw/slurm/array.sbatch").string();
  EXPECT_EQ(calls[0], (std::vector<std::string>{"--parsable", "--array=0,3", script, "0"}));
  EXPECT_EQ(calls[1], (std::vector<std::string>{"--parsable", "--dependency=afterany:100",
                                                path("sw/slurm/followup.sbatch").string(), "2"}));
  const std::vector<std::string> jobs = lines_of(slurp(path("sw/slurm/jobs.tsv")));
  ASSERT_EQ(jobs.size(), 3u);
  EXPECT_EQ(jobs[0], "round\tkind\tjob_id\tcase_offset\tarray\tsubmitted_utc");
  EXPECT_EQ(jobs[1].rfind("1\tarray\t100\t0\t0,3\t", 0), 0u) << jobs[1];
  EXPECT_EQ(jobs[2].rfind("1\tfollowup\t101\t0\t\t", 0), 0u) << jobs[2];
  EXPECT_EQ(slurp(path("sw/slurm/failed.tsv")), "case\treason\n2\tbad input: checkpoint of another scene\n");
  EXPECT_TRUE(contains(r.output, "case 2: not submitted: failed: bad input")) << r.output;
  const std::string text = slurp(script);
  EXPECT_TRUE(contains(text, "#SBATCH --time=0:20:00\n"));
  EXPECT_TRUE(contains(text, "#SBATCH --cpus-per-task=2\n"));
  EXPECT_TRUE(contains(text, "#SBATCH --signal=B:TERM@60\n"));
  EXPECT_TRUE(contains(text, "--walltime 0:19:00 --checkpoint-every wall:10m\n"));
}

TEST_F(SlurmScriptTest, SubmitSplitsArraysPastMaxArraySize) {
  spit(path("fake/max_array_size"), "4");
  make_marker("sw/case_5/COMPLETE", "complete\n");
  const Result r = cli("sweep " + quote(kTiny) +
                       " --grid stages.fixed_steps=1,2,3,4,5,6,7,8,9,10 --out sw"
                       " --slurm submit --time 0:05:00 --cpus 1 --max-running 2 --partition short");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto calls = sbatch_calls();
  ASSERT_EQ(calls.size(), 4u) << slurp(path("fake/sbatch.calls"));
  const std::string script = path("sw/slurm/array.sbatch").string();
  // Cases 0-3 | 4,6,7 | 8,9: indices below 4, the argument is the case of index 0.
  EXPECT_EQ(calls[0], (std::vector<std::string>{"--parsable", "--array=0-3%2", script, "0"}));
  EXPECT_EQ(calls[1], (std::vector<std::string>{"--parsable", "--array=0,2-3%2", script, "4"}));
  EXPECT_EQ(calls[2], (std::vector<std::string>{"--parsable", "--array=0-1%2", script, "8"}));
  EXPECT_EQ(calls[3][1], "--dependency=afterany:100:101:102");
  EXPECT_TRUE(contains(r.output, "cases 4,6-7")) << r.output;
  const std::string text = slurp(script);
  EXPECT_TRUE(contains(text, "MaxArraySize = 4")) << text;
  EXPECT_TRUE(contains(text, "#SBATCH --partition=short\n"));
  EXPECT_TRUE(contains(text, "case_index=$(( ${1:-0} + SLURM_ARRAY_TASK_ID ))"));
  EXPECT_TRUE(contains(slurp(path("sw/slurm/followup.sbatch")), "--max-running 2"));
  const std::vector<std::string> jobs = lines_of(slurp(path("sw/slurm/jobs.tsv")));
  ASSERT_EQ(jobs.size(), 5u);
  EXPECT_EQ(jobs[2].rfind("1\tarray\t101\t4\t0,2-3%2\t", 0), 0u) << jobs[2];
  EXPECT_EQ(jobs[3].rfind("1\tarray\t102\t8\t0-1%2\t", 0), 0u) << jobs[3];
}

TEST_F(SlurmScriptTest, StatusAndResubmissionFollowMarkersAndTheQueue) {
  ASSERT_EQ(cli("sweep " + quote(kTiny) + kGrid4 + " --out sw --slurm submit --time 0:05:00 --cpus 1").code,
            0);
  // Job 100 (cases 0-3): case 0 runs, 3 waits, 1 was stopped by the warning signal, 2 finished; the follow-up
  // 101 waits for the array.
  make_marker("sw/case_0/INCOMPLETE", "running\n");
  make_marker("sw/case_1/INCOMPLETE", "signal\n");
  make_marker("sw/case_2/COMPLETE", "complete\n");
  spit(path("fake/squeue.out"), "100|0|RUNNING|None\n100|3|PENDING|Resources\n101|N/A|PENDING|Dependency\n");
  Result st = cli("sweep " + quote(kTiny) + kGrid4 + " --out sw --slurm status");
  ASSERT_EQ(st.code, 0) << st.output;
  EXPECT_TRUE(contains(st.output, "case 0: running (job 100_0)\n")) << st.output;
  EXPECT_TRUE(contains(st.output, "case 1: stopped (signal)\n")) << st.output;
  EXPECT_TRUE(contains(st.output, "case 2: done\n")) << st.output;
  EXPECT_TRUE(contains(st.output, "case 3: pending (job 100_3, PENDING: Resources)\n")) << st.output;
  EXPECT_TRUE(contains(st.output, "4 cases: 1 done, 1 running, 1 pending, 1 stopped\n")) << st.output;
  EXPECT_TRUE(contains(st.output, "follow-up job 101 (round 2): PENDING (Dependency)")) << st.output;
  EXPECT_TRUE(contains(slurp(path("fake/squeue.calls")), "--array --noheader --format=%F|%K|%T|%r"))
      << slurp(path("fake/squeue.calls"));

  // Submitting again meanwhile: only case 1 (0 runs, 3 is queued, 2 is done).
  fs::remove(path("fake/sbatch.calls"));
  ASSERT_EQ(cli("sweep " + quote(kTiny) + kGrid4 + " --out sw --slurm submit --time 0:05:00 --cpus 1").code,
            0);
  ASSERT_EQ(sbatch_calls().size(), 2u);
  EXPECT_EQ(sbatch_calls()[0][1], "--array=1");

  // The queue empties: case 0 was killed outright (its marker still says running), case 3 failed.
  spit(path("fake/squeue.out"), "");
  make_marker("sw/case_3/FAILED", "numerical failure: step 7\n");
  make_marker("sw/case_1/INCOMPLETE", "numerical failure: step 9\n");  // without FAILED: failed all the same
  st = cli("sweep " + quote(kTiny) + kGrid4 + " --out sw --slurm status");
  EXPECT_TRUE(
      contains(st.output, "case 0: stopped (killed: no clean stop; resumes from its last checkpoint)"))
      << st.output;
  EXPECT_TRUE(contains(st.output, "case 3: failed (numerical failure: step 7)")) << st.output;
  EXPECT_TRUE(contains(st.output, "case 1: failed (numerical failure: step 9)")) << st.output;

  // squeue failing: a warning, states from the markers alone.
  spit(path("fake/squeue_fails"), "");
  st = cli("sweep " + quote(kTiny) + kGrid4 + " --out sw --slurm status");
  EXPECT_EQ(st.code, 0) << st.output;
  EXPECT_TRUE(contains(st.output, "warning: `squeue")) << st.output;
  EXPECT_TRUE(contains(st.output, "Unable to contact slurm controller")) << st.output;
  EXPECT_TRUE(contains(st.output, "case 0: stopped (running or killed (queue unknown))")) << st.output;
  // ... but no submission: a case might run twice at once.
  fs::remove(path("fake/sbatch.calls"));
  const Result blind =
      cli("sweep " + quote(kTiny) + kGrid4 + " --out sw --slurm submit --time 0:05:00 --cpus 1");
  EXPECT_EQ(blind.code, 1) << blind.output;
  EXPECT_TRUE(contains(blind.output, "squeue failed); nothing submitted")) << blind.output;
  EXPECT_FALSE(fs::exists(path("fake/sbatch.calls")));
}

TEST_F(SlurmScriptTest, TheLastRoundSubmitsNothingAndCollects) {
  make_marker("sw/case_0/INCOMPLETE", "walltime\n");
  ASSERT_EQ(cli("sweep " + quote(kTiny) + kGrid4 + " --out sw --case 1 --threads 1 -q").code, 0);
  const Result r = cli("sweep " + quote(kTiny) + kGrid4 +
                       " --out sw --slurm submit --slurm-round 4 --max-rounds 3 --time 0:05:00 --cpus 1");
  EXPECT_EQ(r.code, 4) << r.output;
  EXPECT_TRUE(contains(r.output, "no more rounds (--max-rounds 3): 3 cases unfinished: 0,2-3")) << r.output;
  EXPECT_FALSE(fs::exists(path("fake/sbatch.calls")));
  EXPECT_EQ(lines_of(slurp(path("sw/sweep.csv"))).size(), 2u);  // the header and case 1

  // Everything finished: nothing submitted, the table written, exit 0.
  for (int k : {0, 2, 3})
    ASSERT_EQ(
        cli("sweep " + quote(kTiny) + kGrid4 + " --out sw --threads 1 -q --case " + std::to_string(k)).code,
        0);
  fs::remove(path("sw/sweep.csv"));
  const Result done = cli("sweep " + quote(kTiny) + kGrid4 + " --out sw --slurm submit --slurm-round 2");
  EXPECT_EQ(done.code, 0) << done.output;
  EXPECT_TRUE(contains(done.output, "nothing to submit")) << done.output;
  EXPECT_EQ(lines_of(slurp(path("sw/sweep.csv"))).size(), 5u);
  fs::remove(path("sw/sweep.csv"));
  ASSERT_EQ(cli("sweep " + quote(kTiny) + kGrid4 + " --out sw --slurm collect").code, 0);
  EXPECT_EQ(lines_of(slurp(path("sw/sweep.csv"))).size(), 5u);
}

TEST_F(SlurmScriptTest, SbatchFailureIsReported) {
  spit(path("fake/sbatch_fails"), "");
  const Result r = cli("sweep " + quote(kTiny) + kGrid4 + " --out sw --slurm submit --time 0:05:00");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_TRUE(contains(r.output, "error: `sbatch --parsable --array=0-3")) << r.output;
  EXPECT_TRUE(contains(r.output, "Invalid account")) << r.output;
  EXPECT_FALSE(fs::exists(path("sw/slurm/jobs.tsv")));
}

TEST_F(SlurmScriptTest, BadInputExitsTwoAndWritesNothing) {
  const std::string base = "sweep " + quote(kTiny) + kGrid4 + " --out sw ";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--slurm bogus", "--slurm 'bogus': expected submit, script, status or collect"},
      {"--slurm submit --time 90", "--time '90': expected [D-]H:MM:SS"},
      {"--slurm submit --time 1:75:00", "--time '1:75:00'"},
      {"--slurm script --time 0:01:00", "--time 0:01:00 is too short"},
      {"--slurm submit --cpus 0", "--cpus 0: at least 1"},
      {"--slurm submit --max-rounds 0", "--max-rounds 0"},
      {"--slurm submit --sbatch-arg=account=x", "--sbatch-arg 'account=x'"},
      {"--slurm submit --threads 2", "--threads with --slurm"},
      {"--slurm submit --walltime 1:00:00", "--walltime with --slurm"},
      {"--slurm submit --case 1", "--case runs one case here"},
      {"--slurm submit --checkpoint-every '5 m'", "--checkpoint-every: '5 m' is not a checkpoint interval"},
      {"--slurm submit --set stages.nope=1", "override 'stages.nope=1'"},
      {"--slurm status", "no sweep in sw"},
      {"--slurm collect", "no sweep in sw"},
  };
  for (const auto& [args, expect] : cases) {
    const Result r = cli(base + args);
    EXPECT_EQ(r.code, 2) << args << "\n" << r.output;
    EXPECT_TRUE(contains(r.output, expect)) << args << "\n" << r.output;
    EXPECT_FALSE(fs::exists(path("sw"))) << args;
  }
  // A directory holding another sweep (case K would be another case).
  ASSERT_EQ(
      cli("sweep " + quote(kTiny) + " --grid stages.fixed_steps=100,200 --out other -q --threads 1").code, 0);
  const Result other = cli("sweep " + quote(kTiny) + kGrid4 + " --out other --slurm submit");
  EXPECT_EQ(other.code, 2) << other.output;
  EXPECT_TRUE(contains(other.output, "holds another sweep")) << other.output;
  EXPECT_FALSE(fs::exists(path("other/slurm")));
  // The same sweep with the scene spelled otherwise is the same sweep.
  const Result same = cli("sweep " + quote(fs::relative(kTiny, tmp_).string()) +
                          " --grid stages.fixed_steps=100,200 --out other --slurm status");
  EXPECT_EQ(same.code, 0) << same.output;

  const Result bad_grid =
      cli("sweep " + quote(kTiny) + " --grid stages.fixed_steps=1,oops --out sw --slurm submit");
  EXPECT_EQ(bad_grid.code, 2) << bad_grid.output;
  EXPECT_FALSE(fs::exists(path("sw")));
  EXPECT_FALSE(fs::exists(path("fake/sbatch.calls")));
}

// ---- inside a task ----

TEST_F(SlurmScriptTest, TaskThreadsComeFromSlurmCpusPerTask) {
  ASSERT_EQ(cli("sweep " + quote(kTiny) + kGrid4 + " --out sw --case 0 -q", "SLURM_CPUS_PER_TASK=3").code, 0);
  EXPECT_EQ(spreadsim::read_json_file(path("sw/case_0/summary.json").string()).at("threads"), 3);
  ASSERT_EQ(
      cli("sweep " + quote(kTiny) + kGrid4 + " --out sw --case 1 -q --threads 2", "SLURM_CPUS_PER_TASK=3")
          .code,
      0);
  EXPECT_EQ(spreadsim::read_json_file(path("sw/case_1/summary.json").string()).at("threads"), 2);
}

TEST_F(SlurmScriptTest, UserSignalsStopACaseCleanly) {
  for (const char* sig : {"USR1", "USR2"}) {
    const std::string dir = std::string("sw_") + sig;
    // Signalled once it runs (INCOMPLETE says "running"; at most 30 s of waiting).
    const Result r =
        sh("cd " + quote(tmp_.string()) + " && { " + quote(bin_) + " sweep " + quote(kTiny) +
           " --grid stages.fixed_steps=1000000000 --grid stages.max_time=1e6 --threads 1 -q --out " + dir +
           " > log.txt 2>&1 & pid=$!; for i in $(seq 600); do [ -f " + dir +
           "/case_0/INCOMPLETE ] && break; sleep 0.05; done; sleep 0.2; kill -" + sig +
           " $pid; wait $pid; echo rc=$?; }");
    EXPECT_TRUE(contains(r.output, "rc=4")) << sig << " " << r.output << slurp(path("log.txt"));
    EXPECT_EQ(slurp(path(dir + "/case_0/INCOMPLETE")), "signal\n") << sig;
    EXPECT_TRUE(fs::exists(path(dir + "/case_0/checkpoint.h5"))) << sig;
  }
}

TEST_F(SlurmScriptTest, ACaseResumesFromItsCheckpointAndRefusesAnotherScenes) {
  // Stopped by a signal mid-run, the case resumes from its checkpoint (not afresh) and finishes with the same
  // particles as an uninterrupted run of the same case.
  // The signal must arrive before the case ends, however fast the machine: the run is lengthened until it
  // does (a run that finished first is discarded with its directory).
  std::string grid;
  std::string steps;
  Result stopped;
  for (long n = 1000000; n <= 64000000; n *= 2) {
    steps = std::to_string(n);
    // (and far more simulated time than the scene's 10 s limit: its six particles fall asleep, and the run
    // then covers that in about a second)
    grid = " --grid stages.fixed_steps=" + steps + " --grid stages.max_time=1e6";
    fs::remove_all(path("sw"));
    stopped = sh("cd " + quote(tmp_.string()) + " && { " + quote(bin_) + " sweep " + quote(kTiny) + grid +
                 " --threads 1 -q --out sw > log.txt 2>&1 & pid=$!; for i in $(seq 600); do "
                 "[ -f sw/case_0/INCOMPLETE ] && break; sleep 0.05; done; sleep 0.2; kill -TERM $pid; "
                 "wait $pid; echo rc=$?; }");
    if (!contains(stopped.output, "rc=0")) break;
  }
  ASSERT_TRUE(contains(stopped.output, "rc=4")) << stopped.output << slurp(path("log.txt"));
  ASSERT_TRUE(fs::exists(path("sw/case_0/checkpoint.h5")));
  const Result resumed = cli("sweep " + quote(kTiny) + grid + " --out sw --threads 1");
  ASSERT_EQ(resumed.code, 0) << resumed.output;
  EXPECT_TRUE(contains(resumed.output, "case 0: resuming from")) << resumed.output;
  ASSERT_EQ(cli("sweep " + quote(kTiny) + grid + " --out ref --threads 1 -q").code, 0);
  expect_same_final(path("sw/case_0/result.h5").string(), path("ref/case_0/result.h5").string());
  EXPECT_EQ(spreadsim::read_json_file(path("sw/case_0/summary.json").string()).at("steps").dump(), steps);

  // The scene changes under an unfinished case: its checkpoint is refused (exit 2), kept, and the case
  // FAILED.
  fs::remove(path("sw/case_0/COMPLETE"));
  const auto before = fs::last_write_time(path("sw/case_0/checkpoint.h5"));
  const Result foreign =
      cli("sweep " + quote(kTiny) + grid + " --set numerics.dt_safety=0.5 --out sw --threads 1 -q");
  EXPECT_EQ(foreign.code, 2) << foreign.output;
  EXPECT_TRUE(contains(foreign.output, "belongs to another scene")) << foreign.output;
  EXPECT_EQ(fs::last_write_time(path("sw/case_0/checkpoint.h5")), before);
  EXPECT_EQ(slurp(path("sw/case_0/FAILED")).rfind("bad input: checkpoint ", 0), 0u)
      << slurp(path("sw/case_0/FAILED"));
}

// ---- pieces ----

TEST(SlurmPieces, RangesTimesAndSplitting) {
  EXPECT_EQ(sl::format_ranges({0, 1, 2, 5, 7, 8}), "0-2,5,7-8");
  EXPECT_EQ(sl::format_ranges({4}), "4");
  EXPECT_EQ(sl::parse_ranges("[0-2,5,7-8%4]"), (std::vector<std::size_t>{0, 1, 2, 5, 7, 8}));
  EXPECT_EQ(sl::parse_ranges("13"), (std::vector<std::size_t>{13}));
  EXPECT_THROW(sl::parse_ranges("3-1"), std::invalid_argument);
  EXPECT_THROW(sl::parse_ranges("N/A"), std::invalid_argument);
  EXPECT_EQ(sl::parse_time_limit("2:00:00"), 7200);
  EXPECT_EQ(sl::parse_time_limit("1-00:30:05"), 88205);
  EXPECT_THROW(sl::parse_time_limit("30"), std::invalid_argument);  // Slurm would read minutes: ambiguous
  EXPECT_THROW(sl::parse_time_limit("0:00:00"), std::invalid_argument);
  EXPECT_EQ(sl::format_hms(88205), "24:30:05");
  // 5 % of the limit, at least 1 and at most 10 minutes; --walltime the limit less that.
  EXPECT_EQ(sl::stop_times(7200).signal_s, 360);
  EXPECT_EQ(sl::stop_times(7200).walltime_s, 6840);
  EXPECT_EQ(sl::stop_times(600).signal_s, 60);
  EXPECT_EQ(sl::stop_times(86400).signal_s, 600);
  EXPECT_THROW(sl::stop_times(179), std::invalid_argument);
  const auto chunks = sl::split_into_arrays({0, 1, 999, 1000, 1001, 2500}, 1000);
  ASSERT_EQ(chunks.size(), 3u);
  EXPECT_EQ(chunks[0].offset, 0u);
  EXPECT_EQ(chunks[0].indices, (std::vector<std::size_t>{0, 1, 999}));
  EXPECT_EQ(chunks[1].offset, 1000u);
  EXPECT_EQ(chunks[1].indices, (std::vector<std::size_t>{0, 1}));
  EXPECT_EQ(chunks[2].offset, 2000u);
  EXPECT_EQ(chunks[2].indices, (std::vector<std::size_t>{500}));
  EXPECT_EQ(sl::shell_quote("a b'c"), "'a b'\\''c'");
  EXPECT_EQ(sl::shell_quote("stages.fixed_steps=1,2"), "stages.fixed_steps=1,2");
}

}  // namespace
