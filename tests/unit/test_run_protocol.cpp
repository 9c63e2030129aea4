// The run protocol's pieces on constructed inputs (runtime/run/): the option parsers (what they accept, what
// they refuse and that the message names the value and what is allowed), the FAILED marker's kinds, and the
// ETA estimator on made-up stage plans and rates (no simulation runs, no clock is read).
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "runtime/errors.hpp"
#include "runtime/run/eta.hpp"
#include "runtime/run/run_protocol.hpp"

using namespace spreadsim;
using namespace spreadsim::run;
namespace fs = std::filesystem;

namespace {

std::string refusal(void (*parse)(const std::string&), const std::string& text) {
  try {
    parse(text);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

void wall(const std::string& t) { (void)parse_wall_duration(t); }
void cadence(const std::string& t) { (void)parse_checkpoint_cadence(t); }

}  // namespace

TEST(RunProtocolOptions, WallDurations) {
  EXPECT_DOUBLE_EQ(parse_wall_duration("1:30:00"), 5400.0);
  EXPECT_DOUBLE_EQ(parse_wall_duration("1:30"), 90.0);
  EXPECT_DOUBLE_EQ(parse_wall_duration("90"), 90.0);
  EXPECT_DOUBLE_EQ(parse_wall_duration("0:00:00.05"), 0.05);
  EXPECT_DOUBLE_EQ(parse_wall_duration("0"), 0.0);
  for (const std::string bad : {"1:xx", "", "-5", "1:2:3:4", "1: 00", "1::0", "inf", "nan", "5s"}) {
    const std::string msg = refusal(wall, bad);
    EXPECT_NE(msg.find("'" + bad + "'"), std::string::npos) << bad << ": " << msg;
    EXPECT_NE(msg.find("H:MM:SS"), std::string::npos) << msg;
  }
}

TEST(RunProtocolOptions, CheckpointCadences) {
  EXPECT_DOUBLE_EQ(parse_checkpoint_cadence("5 ms").simulated_s, 5e-3);
  EXPECT_DOUBLE_EQ(parse_checkpoint_cadence("wall:30s").wall_s, 30.0);
  EXPECT_DOUBLE_EQ(parse_checkpoint_cadence("wall:10m").wall_s, 600.0);
  EXPECT_DOUBLE_EQ(parse_checkpoint_cadence("wall:2h").wall_s, 7200.0);
  EXPECT_DOUBLE_EQ(parse_checkpoint_cadence("wall:1:30:00").wall_s, 5400.0);
  EXPECT_EQ(parse_checkpoint_cadence("steps:1000").steps, 1000u);
  EXPECT_DOUBLE_EQ(parse_checkpoint_cadence("0.5").simulated_s, 0.5);  // a bare number: seconds, as in scenes
  const CheckpointCadence c = parse_checkpoint_cadence("wall:10m");
  EXPECT_EQ(c.steps, 0u);
  EXPECT_EQ(c.simulated_s, 0.0);
  EXPECT_TRUE(c.any());
  EXPECT_FALSE(CheckpointCadence{}.any());
  for (const std::string bad : {"5 m", "wall:x", "wall:0", "wall:0s", "wall:-1m", "steps:0", "steps:-1",
                                "steps:1.5", "steps:", "0 ms", "-5 ms", ""}) {
    const std::string msg = refusal(cadence, bad);
    EXPECT_NE(msg.find("'" + bad + "'"), std::string::npos) << bad << ": " << msg;
    EXPECT_NE(msg.find("wall:10m"), std::string::npos) << msg;  // what is allowed
    EXPECT_NE(msg.find("> 0"), std::string::npos) << msg;
  }
}

// A case that cannot succeed on another attempt gets FAILED; an internal error (exit 5) too: a bug fails the
// same way again.
TEST(RunProtocolMarkers, FailedMarkerKinds) {
  EXPECT_EQ(futile_retry_kind(kExitBadInput), "bad input");
  EXPECT_EQ(futile_retry_kind(kExitNumerical), "numerical failure");
  EXPECT_EQ(futile_retry_kind(kExitInternal), "internal error");
  EXPECT_EQ(futile_retry_kind(kExitOk), "");
  EXPECT_EQ(futile_retry_kind(kExitOther), "");       // I/O: another node may do
  EXPECT_EQ(futile_retry_kind(kExitIncomplete), "");  // stopped: resumable

  const fs::path dir = fs::temp_directory_path() / ("spreadsim_failed_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  write_failed_marker((dir / "case_3").string(), "internal error", "boom\nsecond line", "(log: x.out)");
  std::ifstream in(dir / "case_3" / "FAILED");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, "internal error: boom (log: x.out)\n");
  fs::remove_all(dir);
}

// The CLI's "last attempt" of a resumed sweep case, from the INCOMPLETE marker the protocol leaves.
TEST(RunProtocolMarkers, LastAttempt) {
  const fs::path dir = fs::temp_directory_path() / ("spreadsim_last_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  EXPECT_EQ(last_attempt(dir.string()), "");
  std::ofstream(dir / "INCOMPLETE") << "running\n";  // the marker while a run is under way: it was killed
  EXPECT_EQ(last_attempt(dir.string()), "killed, no clean stop");
  std::ofstream(dir / "INCOMPLETE") << "walltime\n";
  EXPECT_EQ(last_attempt(dir.string()), "walltime");
  EXPECT_EQ(checkpoint_path_in(dir.string()), (dir / "checkpoint.h5").string());
  fs::remove_all(dir);
}

// ---- the ETA ----

namespace {

// A spreading run's plan: settle 20 ms, piston 10 ms, spread 40 ms, final settle 10 ms at dt = 10 us, i.e.
// 2000, 1000, 4000 and 1000 steps.
constexpr double kDt = 1e-5;
std::array<double, kStageCount> plan() {
  std::array<double, kStageCount> t{};
  t[static_cast<std::size_t>(Stage::Settle)] = 0.020;
  t[static_cast<std::size_t>(Stage::Piston)] = 0.010;
  t[static_cast<std::size_t>(Stage::Spread)] = 0.040;
  t[static_cast<std::size_t>(Stage::FinalSettle)] = 0.010;
  return t;
}

// Drives an estimator through a stage at a constant rate (steps/s), one sample per wall second; returns the
// last estimate. `steps` and `wall` carry over between calls; the stage starts at `stage_start_time_s`.
struct Driver {
  EtaEstimator eta;
  std::uint64_t steps = 0;
  double wall = 0.0;
  double stage_start_time_s = 0.0;
  std::uint64_t stage_start_step = 0;
  Stage stage = Stage::Settle;

  void enter(Stage s) {
    stage = s;
    stage_start_time_s = steps * kDt;
    stage_start_step = steps;
  }
  void run(double rate, double seconds, double spread_steps = 4000) {
    for (double t = 0; t < seconds; t += 1.0) {
      sample(spread_steps);
      wall += 1.0;
      steps += static_cast<std::uint64_t>(rate);
    }
  }
  EtaEstimate sample(double spread_steps = 4000) {
    const double frac = stage == Stage::Spread ? (steps - stage_start_step) / spread_steps : 0.0;
    return eta.update({stage, steps * kDt, stage_start_time_s, steps, frac, wall});
  }
};

}  // namespace

TEST(Eta, BeforeAnyMeasurementItIsCheckEstimateAndUncertain) {
  Driver d{EtaEstimator(plan(), kDt, 100.0)};
  const EtaEstimate e = d.sample();
  // 8000 steps at the prior 100 steps/s.
  EXPECT_NEAR(e.eta_s, 80.0, 1e-9);
  EXPECT_NEAR(e.stage_eta_s, 20.0, 1e-9);
  EXPECT_TRUE(e.uncertain);
  EXPECT_EQ(e.note, "spread not yet started");  // the largest guessed part
}

// The headline problem: the settle and the piston run fast, the spread ten times slower. An average over the
// run so far would promise the rest at the early rate; the estimate stays uncertain until the spread is
// measured and then follows the spread's own rate.
TEST(Eta, FastEarlyStagesDoNotMakeTheSpreadLookFast) {
  Driver d{EtaEstimator(plan(), kDt, 1000.0)};
  d.run(1000.0, 2);  // settle: 2000 steps in 2 s
  d.enter(Stage::Piston);
  d.run(1000.0, 1);
  d.enter(Stage::Spread);
  EtaEstimate e = d.sample();
  EXPECT_TRUE(e.uncertain);
  EXPECT_EQ(e.note, "rate not yet measured in spread");
  d.run(100.0, 10);  // 1000 of the spread's 4000 steps at 100 steps/s
  e = d.sample();
  ASSERT_EQ(d.steps - d.stage_start_step, 1000u);
  // The spread's remaining 3000 steps at 100 steps/s, the final settle's 1000 steps at no more than it.
  EXPECT_NEAR(e.stage_eta_s, 30.0, 1e-6);
  EXPECT_NEAR(e.eta_s, 40.0, 1e-6);
  // Still uncertain: the final settle's 10 s are guessed, a quarter of the total.
  EXPECT_TRUE(e.uncertain);
  EXPECT_EQ(e.note, "final_settle not yet started");
  // A whole-run average would have said 13 s: 4000 steps done in 13 s, 4000 to go.
  EXPECT_GT(e.eta_s, 2.0 * 13.0);
}

// A run that stages.max_time ends in its spread (a pile measured to t = 0.72 s) has only the time to that
// limit left, not the rest of the spread and the final settle that its stages plan.
TEST(Eta, MaxTimeEndsTheEstimate) {
  // The plan's spread runs from t = 30 ms to 70 ms; max_time stops the run at 50 ms, half way through it.
  Driver d{EtaEstimator(plan(), kDt, 1000.0, 0.050)};
  d.run(1000.0, 2);
  d.enter(Stage::Piston);
  d.run(1000.0, 1);
  d.enter(Stage::Spread);
  d.run(100.0, 10);  // t = 40 ms: 1000 of the spread's steps, 1000 to go before max_time
  EtaEstimate e = d.sample();
  EXPECT_NEAR(e.stage_eta_s, 10.0, 1e-6);
  EXPECT_NEAR(e.eta_s, 10.0, 1e-6);  // without max_time: 30 s of spread and 10 s of final settle
  EXPECT_FALSE(e.uncertain) << e.note;
  d.run(100.0, 10);  // at the limit
  e = d.sample();
  EXPECT_NEAR(e.eta_s, 0.0, 1e-6);
  // Before the spread: the settle's own rest, the piston, and the spread only up to max_time.
  Driver early{EtaEstimator(plan(), kDt, 100.0, 0.050)};
  EXPECT_NEAR(early.sample().eta_s, 50.0, 1e-9);  // 5000 steps at the prior 100 steps/s (not 8000)
}

TEST(Eta, ASteadyLastStageIsCertain) {
  Driver d{EtaEstimator(plan(), kDt, 1000.0)};
  d.enter(Stage::FinalSettle);
  d.run(40.0, 10);  // 400 of its 1000 steps
  const EtaEstimate e = d.sample();
  EXPECT_FALSE(e.uncertain) << e.note;
  EXPECT_EQ(e.note, "");
  EXPECT_NEAR(e.eta_s, (1000.0 - 400.0) / 40.0, 1e-6);
  EXPECT_NEAR(e.stage_eta_s, e.eta_s, 1e-12);
}

// Within a stage the rate falls (the tool reaches the pile): the estimate takes the recent rate, not the
// stage's average, and says the rate is falling.
TEST(Eta, AFallingRateIsFollowedAndFlagged) {
  std::array<double, kStageCount> only_spread{};
  only_spread[static_cast<std::size_t>(Stage::Spread)] = 0.2;  // 20000 steps
  Driver d{EtaEstimator(only_spread, kDt, 1000.0)};
  d.enter(Stage::Spread);
  d.run(200.0, 60, 20000);  // 12000 steps
  EtaEstimate e = d.sample(20000);
  EXPECT_FALSE(e.uncertain) << e.note;
  EXPECT_NEAR(e.eta_s, 8000.0 / 200.0, 1e-6);
  d.run(50.0, 40, 20000);  // 2000 more steps: the last 30 s at 50 steps/s
  e = d.sample(20000);
  EXPECT_NEAR(e.eta_s, 6000.0 / 50.0, 1e-6);
  EXPECT_TRUE(e.uncertain);
  EXPECT_EQ(e.note, "rate in spread falling");
}

// A pause (SIGSTOP for a measurement, a suspended laptop) is not a slow stretch of the run: the estimate
// after it is the one before it (a 10-minute stop once gave "ETA 400:00:00" for half a minute). A rate that
// falls while samples keep coming at their pace is still followed.
TEST(Eta, APauseIsNotASlowdown) {
  std::array<double, kStageCount> only_spread{};
  only_spread[static_cast<std::size_t>(Stage::Spread)] = 0.2;  // 20000 steps
  Driver d{EtaEstimator(only_spread, kDt, 1000.0)};
  d.enter(Stage::Spread);
  d.run(200.0, 60, 20000);  // 12000 steps, one sample a second
  const double before = d.sample(20000).eta_s;
  EXPECT_NEAR(before, 8000.0 / 200.0, 1e-6);
  d.wall += 600.0;  // stopped for 10 minutes
  d.run(200.0, 3, 20000);
  EtaEstimate e = d.sample(20000);
  EXPECT_NEAR(e.eta_s, 7400.0 / 200.0, 1e-6);
  EXPECT_FALSE(e.uncertain) << e.note;
  d.run(50.0, 40, 20000);  // then slower for real
  e = d.sample(20000);
  EXPECT_NEAR(e.eta_s, (7400.0 - 2000.0) / 50.0, 1e-6);
  EXPECT_EQ(e.note, "rate in spread falling");
}

// A steady rate early in the spread is used, but the estimate stays uncertain: the tool may not have reached
// the pile yet.
TEST(Eta, EarlyInAStageTheEstimateIsUncertain) {
  std::array<double, kStageCount> only_spread{};
  only_spread[static_cast<std::size_t>(Stage::Spread)] = 0.2;  // 20000 steps
  Driver d{EtaEstimator(only_spread, kDt, 1000.0)};
  d.enter(Stage::Spread);
  d.run(100.0, 10, 20000);  // 1000 steps: 5 %
  EtaEstimate e = d.sample(20000);
  EXPECT_NEAR(e.eta_s, 19000.0 / 100.0, 1e-6);
  EXPECT_TRUE(e.uncertain);
  EXPECT_EQ(e.note, "spread only 5 % done");
  d.run(100.0, 20, 20000);  // 3000 steps: 15 %
  e = d.sample(20000);
  EXPECT_FALSE(e.uncertain) << e.note;
  EXPECT_NEAR(e.eta_s, 17000.0 / 100.0, 1e-6);
}

TEST(Eta, ASettleLongerThanPlannedIsOpenEnded) {
  Driver d{EtaEstimator(plan(), kDt, 1000.0)};
  d.run(1000.0, 3);  // 3000 steps: 30 ms of a settle planned at 20 ms
  const EtaEstimate e = d.sample();
  EXPECT_TRUE(e.uncertain);
  EXPECT_EQ(e.note, "settle longer than estimated");
  EXPECT_EQ(e.stage_eta_s, 0.0);
}

TEST(Eta, FixedStepsAndDone) {
  std::array<double, kStageCount> fixed{};
  fixed[static_cast<std::size_t>(Stage::FixedSteps)] = 0.01;  // 1000 steps
  Driver d{EtaEstimator(fixed, kDt, 1e6)};
  d.enter(Stage::FixedSteps);
  d.run(50.0, 6);
  EtaEstimate e = d.sample();
  EXPECT_FALSE(e.uncertain) << e.note;
  EXPECT_NEAR(e.eta_s, (1000.0 - 300.0) / 50.0, 1e-6);
  d.enter(Stage::Done);
  e = d.sample();
  EXPECT_EQ(e.eta_s, 0.0);
  EXPECT_FALSE(e.uncertain);
}
