// The spreadsim CLI end to end: the built binary is run as a child process (SPREADSIM_BIN, or `spreadsim`
// next to this test executable) on tiny scenes in tests/integration/data. Checked: the files and markers a
// run leaves, exit codes, "bad input writes nothing", sweep products, resumption and job-array cases,
// clean stops by walltime and by SIGTERM, and `measure` of a finished run. The numbers asserted are analytic
// (fixed step counts, particle mass, a resting layer).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <vector>

#include "../support/mini_spread_scene.hpp"
#include "../support/process.hpp"
#include "runtime/io/json.hpp"

namespace fs = std::filesystem;
using spreadsim::Json;
using spreadsim::read_json_file;

namespace {

using namespace spreadsim::testing;

constexpr double kPi = 3.14159265358979323846;

std::string data(const std::string& name) {
  return std::string(SPREADSIM_SOURCE_DIR) + "/tests/integration/data/" + name;
}

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    bin_ = spreadsim_binary();
    ASSERT_TRUE(fs::exists(bin_)) << "spreadsim binary not found at " << bin_
                                  << " (build the `spreadsim` target or set SPREADSIM_BIN)";
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    tmp_ = fs::temp_directory_path() / ("spreadsim_cli_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(tmp_);
    fs::create_directories(tmp_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(tmp_, ec);
  }

  // Runs `spreadsim ARGS` in the temporary directory.
  Result cli(const std::string& args) const {
    return sh("cd " + quote(tmp_) + " && " + quote(bin_) + " " + args);
  }

  fs::path path(const std::string& rel) const { return tmp_ / rel; }

  std::string bin_;
  fs::path tmp_;
};

// ---- run ----

TEST_F(CliTest, RunWritesResultSummaryAndCompleteMarker) {
  const Result r = cli("run " + quote(data("tiny.toml")) + " --out run --threads 1 --status st.jsonl");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(path("run/result.h5")));
  EXPECT_TRUE(fs::exists(path("run/COMPLETE")));
  EXPECT_FALSE(fs::exists(path("run/INCOMPLETE")));

  const Json s = read_json_file(path("run/summary.json").string());
  EXPECT_EQ(s.at("complete"), true);
  EXPECT_EQ(s.at("steps"), 2000);  // stages.fixed_steps of tiny.toml, exactly
  EXPECT_EQ(s.at("particles"), 6);
  // 100 um apart, 40 um wide: no two are within reach of each other, so none is ever listed.
  EXPECT_EQ(s.at("listed_pairs"), 0);
  EXPECT_EQ(s.at("listed_pairs_max"), 0);
  // The process's own peak: more than its code and libraries, far less than a gigabyte for six spheres.
  EXPECT_GT(s.at("peak_rss_bytes").get<double>(), 1e6);
  EXPECT_LT(s.at("peak_rss_bytes").get<double>(), 1e9);
  // Six spheres of r = 20 um resting on the floor, none on another (their x-y spacing is 100 um): the layer
  // is one diameter high (to within a 5 um voxel), and the mean packing fraction is the solid volume over box
  // area x H.
  const double r_m = 20e-6, h = s.at("mean_layer_height_m").get<double>();
  EXPECT_NEAR(h, 2 * r_m, 5e-6);
  const double phi = 6 * 4.0 / 3.0 * kPi * r_m * r_m * r_m / (0.4e-3 * 0.4e-3 * 2 * r_m);
  EXPECT_NEAR(s.at("packing_fraction_mean").get<double>(), phi, 0.1 * phi);

  EXPECT_NE(r.output.find("packing fraction: mean"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("mean layer height"), std::string::npos);
  EXPECT_NE(r.output.find("particle-steps/s"), std::string::npos);

  // Status lines: progress objects, then one "finished" line carrying the summary.
  const std::vector<std::string> lines = lines_of(slurp(path("st.jsonl")));
  ASSERT_GE(lines.size(), 2u);
  for (std::size_t i = 0; i + 1 < lines.size(); ++i) {
    const Json p = Json::parse(lines[i]);
    EXPECT_EQ(p.at("event"), "progress");
    for (const char* k : {"stage", "time_s", "steps", "fraction", "eta_s", "eta_uncertain", "eta_note",
                          "stage_eta_s", "particle_steps_per_s", "recent_particle_steps_per_s", "particles"})
      EXPECT_TRUE(p.contains(k)) << k << " in " << lines[i];
    // Every report follows at least one batch of steps, so the rate since the previous one is measured.
    EXPECT_GT(p.at("recent_particle_steps_per_s").get<double>(), 0.0) << lines[i];
    // A note exactly when the estimate is uncertain.
    EXPECT_EQ(p.at("eta_uncertain").get<bool>(), !p.at("eta_note").get<std::string>().empty()) << lines[i];
  }
  const Json fin = Json::parse(lines.back());
  EXPECT_EQ(fin.at("event"), "finished");
  EXPECT_EQ(fin.at("complete"), true);
  EXPECT_EQ(fin.at("steps"), 2000);
  // The finished line carries every value of summary.json unchanged (doubles bitwise, null as null).
  EXPECT_EQ(fin.at("exit_code"), 0);
  EXPECT_EQ(fin.at("result_dir"), "run");
  for (const auto& item : s.items()) EXPECT_EQ(fin.at(item.key()), item.value()) << item.key();

  // tools/layer_report.py reads the result: the accounting (six asked for, six kept, none lost) and the
  // per-column profile (one line per column of the field).
  const Result rep =
      sh("/usr/bin/python3 " + quote(std::string(SPREADSIM_SOURCE_DIR) + "/tools/layer_report.py") + " " +
         quote(path("run/result.h5").string()));
  ASSERT_EQ(rep.code, 0) << rep.output;
  EXPECT_NE(rep.output.find("particles: 6 asked for, 6 in the domain, ejected 0"), std::string::npos)
      << rep.output;
  EXPECT_NE(rep.output.find("unaccounted: 0\n"), std::string::npos) << rep.output;
  EXPECT_NE(rep.output.find("per-column profile"), std::string::npos) << rep.output;
}

// A checkpoint every 500 of tiny's 2000 steps: the run is as without (the summary's values), and the last
// periodic checkpoint is left.
TEST_F(CliTest, CheckpointsEveryNSteps) {
  ASSERT_EQ(cli("run " + quote(data("tiny.toml")) + " --out plain -q").code, 0);
  const Result r = cli("run " + quote(data("tiny.toml")) + " --out ckpt -q --checkpoint-every steps:500");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(path("ckpt/checkpoint.h5")));
  EXPECT_FALSE(fs::exists(path("plain/checkpoint.h5")));
  const Json a = read_json_file(path("plain/summary.json").string());
  const Json b = read_json_file(path("ckpt/summary.json").string());
  for (const char* k : {"steps", "packing_fraction_mean", "mean_layer_height_m", "particles"})
    EXPECT_EQ(a.at(k), b.at(k)) << k;
  // tools/pile_profile.py reads the checkpoint: tiny's six equal spheres stand two to a column at x = 100,
  // 200 and 300 um, and nothing pushes them sideways, so their centre of mass stays at x = 200 um.
  const Result pile =
      sh("/usr/bin/python3 " + quote(std::string(SPREADSIM_SOURCE_DIR) + "/tools/pile_profile.py") + " " +
         quote(path("ckpt/checkpoint.h5").string()) + " --x-from-mm 0.05 --x-to-mm 0.35 --column-mm 0.1");
  ASSERT_EQ(pile.code, 0) << pile.output;
  EXPECT_NE(pile.output.find(": 6 particles"), std::string::npos) << pile.output;
  EXPECT_NE(pile.output.find("  count           2       2       2\n"), std::string::npos) << pile.output;
  EXPECT_NE(pile.output.find("centre of mass x 0.2000 mm"), std::string::npos) << pile.output;
}

TEST_F(CliTest, CheckPrintsTimeStepTermsAndEstimate) {
  const Result r = cli("check " + quote(data("tiny.toml")) + " --threads 1");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("particles: 6"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("time step: critical"), std::string::npos);
  EXPECT_NE(r.output.find("contact terms: normal"), std::string::npos);
  EXPECT_NE(r.output.find("walls: substrate"), std::string::npos);
  EXPECT_NE(r.output.find("cohesion number"), std::string::npos);
  EXPECT_NE(r.output.find("estimated steps: 2000"), std::string::npos);
  EXPECT_NE(r.output.find("estimated stages: fixed_steps 6.895 ms (2e+03 steps)"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("estimate"), std::string::npos);
  // The freeze changes the physics: check says whether it is on (the default) or off.
  EXPECT_NE(r.output.find("freeze of settled particles: on"), std::string::npos) << r.output;
  const Result off = cli("check " + quote(data("tiny.toml")) + " --set numerics.freeze=false");
  EXPECT_NE(off.output.find("freeze of settled particles: off"), std::string::npos) << off.output;
  // The smallest mass is that of one r = 20 um sphere of 4430 kg/m^3.
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.output, m, std::regex("m_min: ([0-9.eE+-]+) kg"))) << r.output;
  const double m_min = 4430.0 * 4.0 / 3.0 * kPi * 20e-6 * 20e-6 * 20e-6;
  EXPECT_NEAR(std::stod(m[1]), m_min, 1e-3 * m_min);
  // The chosen step with dt_safety = 0.5 is half the critical one.
  const Result half = cli("check " + quote(data("tiny.toml")) + " --set numerics.dt_safety=0.5");
  ASSERT_EQ(half.code, 0) << half.output;
  EXPECT_NE(half.output.find("(0.5 x critical)"), std::string::npos) << half.output;
}

TEST_F(CliTest, BadInputExitsTwoAndWritesNothing) {
  struct Case {
    std::string args, expect;
  };
  const std::vector<Case> cases = {
      {"run " + quote(data("bad_syntax.toml")), "bad_syntax.toml:6:9: error"},  // file:line:col
      {"run " + quote(data("unknown_key.toml")), "unknown_key.toml:6:1: error: geometry.box_length"},
      {"run " + quote(data("tiny.toml")) + " --set geometry.nope=3", "override 'geometry.nope=3': error"},
      {"run " + quote(data("tiny.toml")) + " --set garbage", "override 'garbage'"},
      {"run " + quote(data("no_such_scene.toml")), "no such scene file"},
      {"run " + quote(data("tiny.toml")) + " --walltime 1:xx",
       "--walltime: '1:xx' is not a wall time: expected H:MM:SS"},
      {"run " + quote(data("tiny.toml")) + " --checkpoint-every steps:0", "--checkpoint-every: 'steps:0'"},
      {"run " + quote(data("tiny.toml")) + " --checkpoint-every wall:0s", "wall:10m"},  // what is allowed
      {"sweep " + quote(data("tiny.toml")) + " --grid stages.fixed_steps=1 --checkpoint-every '5 m'",
       "'5 m' is not a checkpoint interval"},
      {"run " + quote(data("tiny.toml")) + " --threads=-1", "--threads: Value -1 not in range 0 to 4096"},
      {"run " + quote(data("tiny.toml")) + " --no-such-option", "--no-such-option"},
      {"check " + quote(data("unknown_key.toml")), "geometry.box_length"},
      {"run " + quote(data("empty.toml")),
       "empty.toml: error: the scene has no particles"},  // a zero-byte file
      {"check " + quote(data("empty.toml")), "nothing to simulate"},
      {"sweep " + quote(data("tiny.toml")) + " --grid stages.fixed_steps=1,oops", "case 1: override"},
      {"sweep " + quote(data("tiny.toml")) + " --grid stages.fixed_steps=", "empty value"},
  };
  for (const Case& c : cases) {
    const bool writes = c.args.rfind("check", 0) != 0;  // run and sweep take --out
    const Result r = cli(c.args + (writes ? " --out bad" : ""));
    EXPECT_EQ(r.code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.expect), std::string::npos) << c.args << "\n" << r.output;
    EXPECT_FALSE(fs::exists(path("bad"))) << c.args;
    EXPECT_FALSE(fs::exists(path("out"))) << c.args;
  }
  EXPECT_EQ(cli("").code, 2);  // no subcommand
  const Result v = cli("--version");
  EXPECT_EQ(v.code, 0);
  EXPECT_NE(v.output.find("spreadsim " SPREADSIM_VERSION), std::string::npos) << v.output;
}

TEST_F(CliTest, DefaultOutputDirectoryIsOutSceneName) {
  const Result r =
      cli("run " + quote(data("tiny.toml")) + " --threads 1 --quiet --set stages.fixed_steps=10");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(path("out/tiny/COMPLETE")));
}

// ---- measure ----

// The line of OUTPUT that begins with PREFIX (after its indent), "" when none does.
std::string line_starting(const std::string& output, const std::string& prefix) {
  for (const std::string& l : lines_of(output))
    if (l.find(prefix) != std::string::npos) return l;
  return "";
}

TEST_F(CliTest, MeasurePrintsTheRunsLayerLinesAndWritesOnlyNewFiles) {
  const Result run = cli("run " + quote(data("tiny.toml")) + " --out run --threads 1");
  ASSERT_EQ(run.code, 0) << run.output;
  ASSERT_TRUE(fs::exists(path("run/layer.h5")));
  const std::string summary_before = slurp(path("run/summary.json"));
  for (const char* file : {"run/result.h5", "run/layer.h5"}) {
    const Result m = cli(std::string("measure ") + file + " --threads 1");
    ASSERT_EQ(m.code, 0) << m.output;
    for (const char* line : {"packing fraction: mean", "mean layer height:"}) {
      EXPECT_FALSE(line_starting(run.output, line).empty()) << line;
      EXPECT_EQ(line_starting(m.output, line), line_starting(run.output, line)) << file << "\n" << m.output;
    }
  }
  EXPECT_TRUE(fs::exists(path("run/measure/final.json")));
  EXPECT_TRUE(fs::exists(path("run/measure/final.h5")));
  EXPECT_TRUE(fs::exists(path("run/measure/final.layer.json")));
  const Json own = read_json_file(path("run/summary.json").string());
  EXPECT_EQ(read_json_file(path("run/measure/final.json").string()).at("packing_fraction_mean"),
            own.at("packing_fraction_mean"));

  // another bin size, to a file of its choice
  const Result wide = cli("measure run/result.h5 --set 'packing.bin_size=200 um' --out wide.json");
  ASSERT_EQ(wide.code, 0) << wide.output;
  const Json w = read_json_file(path("wide.json").string());
  EXPECT_EQ(w.at("overrides"), "packing.bin_size=200 um");
  EXPECT_NE(w.at("packing_fraction_std"), own.at("packing_fraction_std"));
  EXPECT_TRUE(fs::exists(path("wide.h5")));

  // bad input: exit 2 with the reason, nothing of the run touched
  const Result physics = cli("measure run/result.h5 --set numerics.freeze=false");
  EXPECT_EQ(physics.code, 2) << physics.output;
  EXPECT_NE(physics.output.find("numerics.freeze"), std::string::npos) << physics.output;
  const Result snap = cli("measure run/result.h5 --snapshot 0");
  EXPECT_EQ(snap.code, 2) << snap.output;
  EXPECT_NE(snap.output.find("no snapshots"), std::string::npos) << snap.output;
  EXPECT_EQ(cli("measure run/nothing.h5").code, 2);
  EXPECT_EQ(cli("measure run/summary.json").code, 2);
  EXPECT_EQ(cli("measure run/result.h5 --out run/summary.json").code, 2);
  EXPECT_EQ(slurp(path("run/summary.json")), summary_before);
}

// ---- sweep ----

const std::string kGrid = " --grid stages.fixed_steps=100,200 --grid numerics.dt_safety=0.5,1";

TEST_F(CliTest, SweepRunsTheProductWritesTableAndResumes) {
  const Result r = cli("sweep " + quote(data("tiny.toml")) + kGrid + " --out sw --threads 1 --quiet");
  ASSERT_EQ(r.code, 0) << r.output;
  ASSERT_TRUE(fs::exists(path("sw/cases.json")));
  const std::vector<std::string> rows = lines_of(slurp(path("sw/sweep.csv")));
  ASSERT_EQ(rows.size(), 5u) << slurp(path("sw/sweep.csv"));
  EXPECT_EQ(rows[0],
            "case,stages.fixed_steps,numerics.dt_safety,packing_fraction_mean,packing_fraction_std,"
            "mean_layer_height_m,wall_time_s,particle_steps_per_s,steps,complete");
  // First grid slowest; each case ran exactly its fixed_steps.
  const char* const expect_prefix[] = {"0,100,0.5,", "1,100,1,", "2,200,0.5,", "3,200,1,"};
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(rows[k + 1].rfind(expect_prefix[k], 0), 0u) << rows[k + 1];
    const std::string steps = k < 2 ? ",100,true" : ",200,true";
    EXPECT_EQ(rows[k + 1].substr(rows[k + 1].size() - steps.size()), steps) << rows[k + 1];
    EXPECT_TRUE(fs::exists(path("sw/case_" + std::to_string(k) + "/COMPLETE")));
  }
  const Json c2 = read_json_file(path("sw/case_2/summary.json").string());
  EXPECT_EQ(c2.at("steps"), 200);
  // cases.json: the grids and every case's overrides (nested arrays in objects in an array).
  const Json cases = read_json_file(path("sw/cases.json").string());
  EXPECT_EQ(cases.at("scene"), data("tiny.toml"));
  EXPECT_EQ(cases.at("set"), Json::array());
  ASSERT_EQ(cases.at("grids").size(), 2u);
  EXPECT_EQ(cases.at("grids")[1].at("key"), "numerics.dt_safety");
  EXPECT_EQ(cases.at("grids")[1].at("values"), Json::array({"0.5", "1"}));
  ASSERT_EQ(cases.at("cases").size(), 4u);
  EXPECT_EQ(cases.at("cases")[2].at("case"), 2);
  EXPECT_EQ(cases.at("cases")[2].at("dir"), "case_2");
  EXPECT_EQ(cases.at("cases")[2].at("overrides"),
            Json::array({"stages.fixed_steps=200", "numerics.dt_safety=0.5"}));

  // Rerun after un-completing case 3: cases 0..2 are skipped (their summaries untouched), case 3 runs again.
  std::vector<fs::file_time_type> before;
  for (int k = 0; k < 3; ++k)
    before.push_back(fs::last_write_time(path("sw/case_" + std::to_string(k) + "/summary.json")));
  fs::remove(path("sw/case_3/COMPLETE"));
  const Result again = cli("sweep " + quote(data("tiny.toml")) + kGrid + " --out sw --threads 1 --quiet");
  ASSERT_EQ(again.code, 0) << again.output;
  for (int k = 0; k < 3; ++k) {
    EXPECT_NE(again.output.find("case " + std::to_string(k) + ": complete, skipped"), std::string::npos)
        << again.output;
    EXPECT_EQ(fs::last_write_time(path("sw/case_" + std::to_string(k) + "/summary.json")), before[k]);
  }
  EXPECT_NE(again.output.find("case 3 of 4"), std::string::npos) << again.output;
  EXPECT_TRUE(fs::exists(path("sw/case_3/COMPLETE")));
  EXPECT_EQ(lines_of(slurp(path("sw/sweep.csv"))).size(), 5u);
}

TEST_F(CliTest, SweepListAndSingleCase) {
  const Result list = cli("sweep " + quote(data("tiny.toml")) + kGrid + " --out sw --list");
  ASSERT_EQ(list.code, 0) << list.output;
  EXPECT_NE(list.output.find("4 cases"), std::string::npos) << list.output;
  EXPECT_NE(list.output.find("case 0: stages.fixed_steps=100 numerics.dt_safety=0.5"), std::string::npos);
  EXPECT_NE(list.output.find("case 3: stages.fixed_steps=200 numerics.dt_safety=1"), std::string::npos);
  EXPECT_FALSE(fs::exists(path("sw")));  // listing runs nothing

  const Result one =
      cli("sweep " + quote(data("tiny.toml")) + kGrid + " --out sw --case 2 --threads 1 --quiet");
  ASSERT_EQ(one.code, 0) << one.output;
  EXPECT_TRUE(fs::exists(path("sw/case_2/COMPLETE")));
  for (int k : {0, 1, 3}) EXPECT_FALSE(fs::exists(path("sw/case_" + std::to_string(k))));
  EXPECT_FALSE(fs::exists(path("sw/sweep.csv")));  // not every case is complete yet
  EXPECT_EQ(read_json_file(path("sw/case_2/summary.json").string()).at("steps"), 200);

  // The last job-array case to finish writes the table.
  for (int k : {0, 1, 3})
    ASSERT_EQ(cli("sweep " + quote(data("tiny.toml")) + kGrid + " --out sw --threads 1 -q --case " +
                  std::to_string(k))
                  .code,
              0);
  EXPECT_EQ(lines_of(slurp(path("sw/sweep.csv"))).size(), 5u);

  const Result out_of_range = cli("sweep " + quote(data("tiny.toml")) + kGrid + " --out sw --case 4");
  EXPECT_EQ(out_of_range.code, 2) << out_of_range.output;
  EXPECT_FALSE(fs::exists(path("sw/case_4")));
}

// ---- clean stops ----

// Far longer than the stops (the tiny scene's six particles fall asleep and then run about 3 million steps a
// second: the simulated-time limit must not end the run first).
const std::string kLong =
    " --set stages.fixed_steps=1000000000 --set stages.max_time=1e6 --threads 1 --quiet";

void expect_incomplete(const fs::path& dir, const std::string& reason) {
  EXPECT_FALSE(fs::exists(dir / "COMPLETE"));
  ASSERT_TRUE(fs::exists(dir / "INCOMPLETE"));
  EXPECT_EQ(slurp(dir / "INCOMPLETE"), reason + "\n");
  EXPECT_TRUE(fs::exists(dir / "result.h5"));
  const Json s = read_json_file((dir / "summary.json").string());
  EXPECT_EQ(s.at("complete"), false);
  EXPECT_EQ(s.at("stop_reason"), reason);
  EXPECT_GT(s.at("steps").get<double>(), 0);
  EXPECT_LT(s.at("steps").get<double>(), 1e9);
}

// The pile check is announced when it is made: one "pile_check" status line with the summary's pile values,
// and a line of the CLI's output.
TEST_F(CliTest, ThePileCheckIsAnnouncedOnceWithTheSummarysValues) {
  { std::ofstream(path("mini.toml")) << spreadsim::testing::kMiniSpreadScene; }
  const Result r = cli("run mini.toml --out run --threads 1 --status st.jsonl");
  ASSERT_EQ(r.code, 0) << r.output;
  const Json s = read_json_file(path("run/summary.json").string());
  ASSERT_EQ(s.at("pile_checked"), true);
  int announced = 0;
  for (const std::string& line : lines_of(slurp(path("st.jsonl")))) {
    const Json j = Json::parse(line);
    if (j.at("event") != "pile_check") continue;
    ++announced;
    for (const char* k : {"pile_check_time_s", "pile_contact_x_m", "pile_particles", "pile_solid_volume_m3",
                          "pile_needed_volume_m3", "pile_exhausted"})
      EXPECT_EQ(j.at(k), s.at(k)) << k;
  }
  EXPECT_EQ(announced, 1);
  EXPECT_NE(r.output.find("pile at the window's end (t = "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("the margin needs"), std::string::npos) << r.output;
}

TEST_F(CliTest, WalltimeStopsCleanlyAndMarksIncomplete) {
  const Result r =
      cli("run " + quote(data("tiny.toml")) + kLong + " --walltime 0:00:01 --out wt --status st.jsonl");
  EXPECT_EQ(r.code, 4) << r.output;
  expect_incomplete(path("wt"), "walltime");
  const std::vector<std::string> lines = lines_of(slurp(path("st.jsonl")));
  ASSERT_FALSE(lines.empty());
  const Json fin = Json::parse(lines.back());
  EXPECT_EQ(fin.at("event"), "finished");
  EXPECT_EQ(fin.at("complete"), false);
}

TEST_F(CliTest, SigtermStopsCleanlyAndMarksIncomplete) {
  // Started in the background, sent SIGTERM after a second; the exit status lands in rc.txt.
  const std::string cmd = "cd " + quote(tmp_.string()) + " && (" + quote(bin_) + " run " +
                          quote(data("tiny.toml")) + kLong +
                          " --out sg > log.txt 2>&1 & pid=$!; sleep 1; kill -TERM $pid; wait $pid; "
                          "echo $? > rc.txt)";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  EXPECT_EQ(slurp(path("rc.txt")), "4\n") << slurp(path("log.txt"));
  expect_incomplete(path("sg"), "signal");
}

TEST_F(CliTest, NumericalFailureExitsThreeAndWritesIncompleteResult) {
  // collision.toml: two particles closing at 60 um per step overlap by more than half a radius at step 3.
  const Result r = cli("run " + quote(data("collision.toml")) + " --out nf --threads 1 --quiet");
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("numerical failure"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(path("nf/COMPLETE")));
  EXPECT_EQ(slurp(path("nf/INCOMPLETE")).rfind("numerical failure", 0), 0u);
  const Json s = read_json_file(path("nf/summary.json").string());
  EXPECT_EQ(s.at("complete"), false);
  EXPECT_EQ(s.at("stop_reason").get<std::string>().rfind("numerical failure", 0), 0u);
  EXPECT_EQ(s.at("steps"), 3);
}

}  // namespace
