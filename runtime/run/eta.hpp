// The run's estimated wall time left, stage by stage. A whole-run average misleads: the first
// stages are sparse and fast and the rate falls as the tool works the pile, so an ETA taken from the fill and
// the settle promised minutes for a run of hours. Here each stage's remaining steps (from SceneInfo's
// per-stage simulated times) are divided by a rate that belongs to it:
//   - the current stage: the rate measured over its last kRecentWindowS of wall time (the rate falls as the
//     tool engages the pile, and a shared machine slows down: the stage's average would lag); until it is
//     measured long enough, the best guess below;
//   - a stage not yet started: the slower of `check`'s a priori rate and the slowest stage rate measured so
//     far (later stages are not faster than earlier ones in a spreading run).
// The estimate says it is uncertain, and why, while a guessed part (an unstarted stage, an unmeasured rate,
// the settle's end, which comes on kinetic energy) carries more than a tenth of it, or while the stage's
// recent rate differs from its average by more than kRateChangeShare (the rate is still changing), or while
// less than kMinStageShare of the stage is done (roller_small's spread, on a shared machine, lost half to
// four fifths of its first rate within its first tenth of travel).
#pragma once
#include <array>
#include <cstdint>
#include <deque>
#include <limits>
#include <string>

#include "runtime/run/simulation.hpp"

namespace spreadsim::run {

// What the estimator is told at one progress report.
struct EtaSample {
  Stage stage = Stage::Settle;
  double time_s = 0.0;              // simulated time
  double stage_start_time_s = 0.0;  // simulated time at which the stage began
  std::uint64_t steps = 0;          // steps done in all
  double stage_fraction = 0.0;      // the spread's tool travel, 0..1 (other stages: unused)
  double wall_s = 0.0;              // wall time on any monotonic clock (only differences count)
};

struct EtaEstimate {
  double eta_s = 0.0;        // wall time left for the whole run
  double stage_eta_s = 0.0;  // of it, the current stage's
  bool uncertain = true;
  std::string note;  // why it is uncertain ("spread not yet started"); "" when it is not
};

class EtaEstimator {
 public:
  // Below these a stage's own rate is not yet trusted: too little wall time or too few steps measured.
  static constexpr double kMinMeasuredWallS = 5.0;
  static constexpr std::uint64_t kMinMeasuredSteps = 200;
  // A guessed part below this share of the estimate does not make it uncertain.
  static constexpr double kUncertainShare = 0.1;
  // The window of the current stage's rate, and the change of rate (recent against the stage's average) that
  // makes the estimate uncertain.
  static constexpr double kRecentWindowS = 30.0;
  static constexpr double kRateChangeShare = 0.3;
  static constexpr double kMinStageShare = 0.15;
  // A pause (the process stopped by SIGSTOP, the machine suspended): a gap between two samples longer than
  // kMinPauseS and kPauseFactor times the window's mean gap. Its wall time leaves the rates (the marks before
  // it move forward by the gap less the time its steps took at the rate before it), so the estimate counts
  // only time the run could compute.
  static constexpr double kMinPauseS = 5.0;
  static constexpr double kPauseFactor = 10.0;

  // stage_time_s: SceneInfo::estimated_stage_time_s; dt_s: the time step; prior_steps_per_s: the step rate
  // assumed before any is measured (`check`'s particle-steps/s over the particle count); max_time_s: the
  // scene's stages.max_time (the run ends there whatever its stages still plan).
  EtaEstimator(const std::array<double, kStageCount>& stage_time_s, double dt_s, double prior_steps_per_s,
               double max_time_s = std::numeric_limits<double>::infinity());

  EtaEstimate update(const EtaSample& s);

  // The current stage's recent rate in steps/s (0 until it is trusted).
  double measured_steps_per_s() const { return rate_since(window_.empty() ? Mark{} : window_.front()); }

 private:
  struct Mark {
    double wall_s = 0.0;
    std::uint64_t steps = 0;
  };
  double rate_since(const Mark& m) const;  // steps/s from m to the last sample; 0 if too little is measured
  void record(const EtaSample& s);         // the sample into the stage's marks and the rate window

  std::array<double, kStageCount> stage_time_s_;
  double dt_s_, prior_steps_per_s_, max_time_s_;
  bool have_stage_ = false;
  Stage stage_ = Stage::Settle;
  Mark stage_start_, last_;
  std::deque<Mark> window_;        // the current stage's samples of the last kRecentWindowS (and one before)
  double slowest_measured_ = 0.0;  // steps/s of the slowest finished stage whose rate was trusted; 0: none
};

// `check`'s a priori throughput (and the ETA's until a stage's rate is measured): an assumption, not a
// measurement. 5e6 a thread is the headline's slowest stretch, the roller pushing the awake heap (1.0-1.3e7
// particle-steps/s on 2 threads, 2026-12-24); the whole headline averaged 8e6 a thread with the freeze.
inline constexpr double kAssumedParticleStepsPerSecondPerThread = 5e6;

}  // namespace spreadsim::run
