#include "runtime/run/eta.hpp"

#include <algorithm>
#include <cmath>

namespace spreadsim::run {

namespace {

// The order the stages run in (a fixed-steps scene has only its one stage).
constexpr Stage kOrder[] = {Stage::Fill, Stage::Settle, Stage::Piston, Stage::Spread, Stage::FinalSettle};

std::size_t index_of(Stage s) { return static_cast<std::size_t>(s); }

}  // namespace

EtaEstimator::EtaEstimator(const std::array<double, kStageCount>& stage_time_s, double dt_s,
                           double prior_steps_per_s, double max_time_s)
    : stage_time_s_(stage_time_s),
      dt_s_(dt_s),
      prior_steps_per_s_(prior_steps_per_s),
      max_time_s_(max_time_s) {}

double EtaEstimator::rate_since(const Mark& m) const {
  const double wall = last_.wall_s - m.wall_s;
  const std::uint64_t steps = last_.steps - m.steps;
  if (!have_stage_ || wall < kMinMeasuredWallS || steps < kMinMeasuredSteps) return 0.0;
  return static_cast<double>(steps) / wall;
}

namespace {

// The part of an estimate that rests on guesses, and why: the largest guess's reason is the estimate's note.
struct Guesses {
  double total_s = 0.0;
  double largest_s = -1.0;
  std::string largest_why;

  void note(double seconds, const std::string& why) {
    total_s += seconds;
    if (seconds > largest_s) {
      largest_s = seconds;
      largest_why = why;
    }
  }
};

// What the current stage's rate cannot yet be trusted for: each reason makes its whole estimate a guess.
void note_current_stage_guesses(const EtaSample& s, double planned_s, double measured, double stage_average,
                                double stage_eta_s, Guesses& guesses) {
  if (measured <= 0)
    guesses.note(stage_eta_s, std::string("rate not yet measured in ") + stage_name(s.stage));
  else if (s.stage == Stage::Settle)
    // its planned time is a free-fall guess
    guesses.note(stage_eta_s, "settle ends when the powder is at rest");
  // A rate still changing (the tool engaging the pile) makes the whole stage's estimate a guess.
  const bool rate_changing =
      measured > 0 && stage_average > 0 &&
      std::abs(measured - stage_average) > EtaEstimator::kRateChangeShare * stage_average;
  if (rate_changing)
    guesses.note(stage_eta_s, std::string("rate in ") + stage_name(s.stage) +
                                  (measured < stage_average ? " falling" : " rising"));
  // Early in a stage its rate says little of the rest (the tool has not reached the pile yet).
  const double done_share = s.stage == Stage::Spread ? std::clamp(s.stage_fraction, 0.0, 1.0)
                            : planned_s > 0
                                ? std::clamp((s.time_s - s.stage_start_time_s) / planned_s, 0.0, 1.0)
                                : 1.0;
  if (measured > 0 && done_share < EtaEstimator::kMinStageShare)
    guesses.note(stage_eta_s, std::string(stage_name(s.stage)) + " only " +
                                  std::to_string(static_cast<int>(100.0 * done_share)) + " % done");
}

// The stages still to come after the current one, at the guessed rate (all of it a guess), within
// budget_s of simulated time (what stages.max_time leaves).
double later_stages_eta_s(const std::array<double, kStageCount>& stage_time_s, Stage current, double dt,
                          double guess_rate, double budget_s, Guesses& guesses) {
  double later_s = 0.0;
  bool after = false;
  for (Stage st : kOrder) {
    if (st == current) {
      after = true;
      continue;
    }
    if (!after || current == Stage::FixedSteps) continue;
    const double planned = std::min(stage_time_s[index_of(st)], budget_s);
    if (planned <= 0) continue;
    budget_s -= planned;
    const double eta = guess_rate > 0 ? planned / dt / guess_rate : 0.0;
    later_s += eta;
    guesses.note(eta, std::string(stage_name(st)) + " not yet started");
  }
  return later_s;
}

}  // namespace

void EtaEstimator::record(const EtaSample& s) {
  if (!have_stage_ || s.stage != stage_) {
    // A new stage: the old one's recent rate, if trusted, bounds the guesses for the stages still to come.
    const double finished = have_stage_ ? measured_steps_per_s() : 0.0;
    if (finished > 0)
      slowest_measured_ = slowest_measured_ > 0 ? std::min(slowest_measured_, finished) : finished;
    have_stage_ = true;
    stage_ = s.stage;
    stage_start_ = {s.wall_s, s.steps};
    window_.clear();
  } else if (window_.size() >= 2) {
    const double span = last_.wall_s - window_.front().wall_s;
    const double mean_gap = span / static_cast<double>(window_.size() - 1);
    const double gap = s.wall_s - last_.wall_s;
    if (gap > kMinPauseS && gap > kPauseFactor * mean_gap) {
      // The steps of the interval took what they took at the rate before it; the rest was the pause.
      const double rate = span > 0.0 ? static_cast<double>(last_.steps - window_.front().steps) / span : 0.0;
      const double computing = rate > 0.0 ? static_cast<double>(s.steps - last_.steps) / rate : mean_gap;
      const double paused = std::clamp(gap - computing, 0.0, gap);
      stage_start_.wall_s += paused;
      for (Mark& m : window_) m.wall_s += paused;
    }
  }
  last_ = {s.wall_s, s.steps};
  window_.push_back(last_);
  // Keep one sample at or before the window's start, so that the window spans it in full.
  while (window_.size() > 2 && window_[1].wall_s <= s.wall_s - kRecentWindowS) window_.pop_front();
}

EtaEstimate EtaEstimator::update(const EtaSample& s) {
  record(s);
  EtaEstimate out;
  if (s.stage == Stage::Done) {
    out.uncertain = false;
    return out;
  }
  const double measured = measured_steps_per_s();
  // Stages to come are not faster than any measured so far (the current one included), nor than `check`'s.
  double guess_rate = prior_steps_per_s_;
  if (slowest_measured_ > 0) guess_rate = std::min(guess_rate, slowest_measured_);
  if (measured > 0) guess_rate = std::min(guess_rate, measured);
  const double stage_average = rate_since(stage_start_);
  const double rate = measured > 0 ? measured : guess_rate;
  const double dt = dt_s_ > 0 ? dt_s_ : 1.0;

  // The current stage: what is left of its simulated time (the spread's from the tool's travel).
  const double planned_s = stage_time_s_[index_of(s.stage)];
  double left_s = std::max(0.0, planned_s - (s.time_s - s.stage_start_time_s));
  if (s.stage == Stage::Spread) left_s = planned_s * (1.0 - std::clamp(s.stage_fraction, 0.0, 1.0));
  // The run ends at stages.max_time, whatever its stages still plan.
  const double budget_s = std::max(0.0, max_time_s_ - s.time_s);
  left_s = std::min(left_s, budget_s);
  out.stage_eta_s = rate > 0 ? left_s / dt / rate : 0.0;
  Guesses guesses;
  note_current_stage_guesses(s, planned_s, measured, stage_average, out.stage_eta_s, guesses);
  // A settle past its planned time has no known end (short of settle_max_time): nothing measured helps.
  const bool open_ended = s.stage == Stage::Settle && s.time_s - s.stage_start_time_s > planned_s;

  out.eta_s = out.stage_eta_s +
              later_stages_eta_s(stage_time_s_, s.stage, dt, guess_rate, budget_s - left_s, guesses);
  out.uncertain = open_ended || (guesses.total_s > 0 && guesses.total_s > kUncertainShare * out.eta_s);
  if (out.uncertain) out.note = open_ended ? "settle longer than estimated" : guesses.largest_why;
  return out;
}

}  // namespace spreadsim::run
