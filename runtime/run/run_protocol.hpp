// The run protocol: how a Simulation is run to its end as a job, shared by the CLI and the C API.
//   - checkpoints at a cadence (steps, simulated time, wall time; the scene's output.checkpoint_interval as
//     the simulated-time default), at the start on request, and always when a run stops early;
//   - stops: a walltime (a deadline), a caller's "stop requested" (the CLI's signals: signals stay in the
//     CLI), or a progress observer saying stop, each at the next step boundary with its reason;
//   - progress reports with an honest ETA (runtime/run/eta.hpp);
//   - a run into a directory: the INCOMPLETE/COMPLETE markers, result.h5 and summary.json, the status file's
//     JSON lines ("progress", "finished") and the exit status (README "Exit codes").
// Option values given as text (walltime, checkpoint cadence) are parsed here, so that the CLI and any other
// front end refuse the same texts with the same messages (InputError: the value and what is allowed).
#pragma once
#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>

#include "runtime/io/json.hpp"
#include "runtime/run/eta.hpp"
#include "runtime/run/simulation.hpp"

namespace spreadsim::run {

using Clock = std::chrono::steady_clock;

// The run ended incomplete (walltime, stop request): its result is written, marked incomplete. The error
// kinds' exit statuses are in runtime/errors.hpp.
inline constexpr int kExitOk = 0;
inline constexpr int kExitIncomplete = 4;

// ---- option values ----

// A wall-time duration "H:MM:SS", "M:SS" or "S" (seconds may have a fraction) in seconds. Throws InputError.
double parse_wall_duration(std::string_view text);

// When checkpoints are written (each 0: not by that measure). Several measures: whichever comes first.
struct CheckpointCadence {
  std::uint64_t steps = 0;
  double simulated_s = 0.0;
  double wall_s = 0.0;
  bool any() const { return steps > 0 || simulated_s > 0 || wall_s > 0; }
};

// The CLI's --checkpoint-every text: a simulated time with a unit ("5 ms"), "wall:" and a wall time ("30s",
// "10m", "2h", "1:30:00") or "steps:" and a step count. Throws InputError.
CheckpointCadence parse_checkpoint_cadence(std::string_view text);

// ---- running ----

struct ProtocolOptions {
  std::string checkpoint_path;  // "": no checkpoints at all
  CheckpointCadence cadence;    // simulated_s 0: the scene's output.checkpoint_interval
  bool checkpoint_at_start = false;
  std::optional<Clock::time_point> deadline;  // the walltime: stop at the first step boundary past it
  // Asked at every step boundary the protocol sees; a non-empty reason stops the run ("signal").
  std::function<std::string()> stop_requested;
  double progress_interval_s = 1.0;  // wall time between progress reports (0: at every check, 50 steps)
  int threads = 0;                   // the run's threads (0: all cores), for the ETA's a priori rate
  Clock::time_point wall_origin = Clock::now();  // ProgressReport::wall_s counts from here
  // The pile check was announced by an earlier call on this run (a handle run again after a stop).
  bool pile_announced = false;
};

struct ProgressReport {
  Progress progress;  // eta_s and eta_uncertain from `eta`
  EtaEstimate eta;
  double wall_s = 0.0;  // since ProtocolOptions::wall_origin
};

// What a run tells its front end while it runs. Return false from progress to stop (reason "stopped").
struct ProtocolObserver {
  std::function<bool(const ProgressReport&)> progress;
  std::function<void(const std::string& path)> checkpoint_written;
  // A checkpoint during the run could not be written (a full disk): the run goes on, and the previous
  // checkpoint file, if any, is as it was (the new one is written beside it and only then renamed over it).
  std::function<void(const std::string& path, const std::string& error)> checkpoint_failed;
  // The pile check has been made (the tool's contact line passed the window's end): called once, at the first
  // progress report after it or at the call's end, whichever comes first (a run resumed past it: at its first
  // report), unless ProtocolOptions::pile_announced.
  std::function<void(const PileCheck& pile, bool exhausted)> pile_checked;
};

// Finished: the stages ran out (complete, or "max_time reached": see Simulation::status()).
enum class RunEnd { Finished, Stopped, NumericalFailure };

struct ProtocolOutcome {
  RunEnd end = RunEnd::Finished;
  std::string stop_reason;  // Stopped: "walltime", "stopped" or the stop request's reason
  std::string failure;      // NumericalFailure: the guard's message
  // Stopped with a checkpoint path: the final checkpoint, or why it could not be written.
  bool final_checkpoint_written = false;
  std::string checkpoint_error;
  std::uint64_t checkpoints_written = 0;  // by this call, the final one included
  std::uint64_t checkpoints_failed = 0;   // the periodic ones that could not be written (warned)
  bool pile_announced = false;            // by this call or an earlier one (ProtocolOptions::pile_announced)
};

// The stop reason now: the stop request's, else "walltime" past the deadline, else "".
std::string pending_stop(const ProtocolOptions& opt);

// Runs `sim` to its end or to a stop. A stop marks the run stopped with its reason and writes the final
// checkpoint (when a path is given); a numerical failure marks it "numerical failure: ..." and is returned,
// not thrown (the state stays readable). A periodic checkpoint that cannot be written (an I/O error, not a
// bug) goes to observer.checkpoint_failed and the run goes on; the next one is tried at the next interval.
ProtocolOutcome run_protocol(Simulation& sim, const ProtocolOptions& opt,
                             const ProtocolObserver& observer = {});

// The ETA estimator for `sim` at `threads` (0: all cores), primed with `check`'s a priori rate.
EtaEstimator make_eta_estimator(const Simulation& sim, int threads);

// ---- a run into a directory ----

struct DirectoryRunOptions {
  ProtocolOptions protocol;  // checkpoint_path is set to DIR/checkpoint.h5 when the cadence asks for any
  std::string status_file;   // "": none; else JSON lines appended
  std::optional<std::size_t> case_index;  // a sweep's case: tagged onto the status lines
  bool resumed = false;                   // the simulation came from DIR/checkpoint.h5: no start checkpoint
};

// What the directory run tells the front end (each may be empty): the CLI prints these.
struct DirectoryRunObserver {
  std::function<void(const ProgressReport&)> progress;
  std::function<void(const std::string& checkpoint_path)> checkpoint_written;
  std::function<void(const std::string& checkpoint_path, const std::string& error)> checkpoint_failed;
  std::function<void(const ProtocolOutcome&, double time_s, const std::string& checkpoint_path)> stopped;
  std::function<void(const std::string& failure)> numerical_failure;
  // The result (or its marker) could not be written; `kept` says what DIR keeps to finish from (the last
  // checkpoint, with the command that finishes it), "" when nothing.
  std::function<void(const std::string& error, const std::string& kept)> result_not_written;
  std::function<void(const Json& summary)> result_written;  // summary.json as read back
  // The pile check has been made (the tool's contact line passed the window's end), announced once, at the
  // first progress report after it or at the run's end, whichever comes first (a resumed run past it: at its
  // first report).
  std::function<void(const PileCheck& pile, bool exhausted)> pile_checked;
  std::function<void(const std::string& warning)> warning;
};

struct DirectoryRunOutcome {
  int exit_code = kExitOk;  // 0, 1 (result not written), 3 (numerical failure), 4 (stopped)
  bool complete = false;
  bool stop_requested = false;  // walltime or a stop request: a sweep stops after this case
  std::string error;            // numerical failure: what went wrong (one line)
};

// Runs `sim` into DIR (created): INCOMPLETE ("running") while it runs and with the reason after an early
// end; COMPLETE only once the result is written; checkpoints in DIR/checkpoint.h5; the status file's lines.
// When the result cannot be written (a full disk: exit 1), the run's end state is written as
// DIR/checkpoint.h5 if it can be, else the last checkpoint stays: `spreadsim run --resume DIR` finishes once
// there is space. A status file that cannot be written is a warning (its lines stop; the run goes on).
DirectoryRunOutcome run_into_directory(Simulation& sim, const std::string& dir, DirectoryRunOptions opt,
                                       const DirectoryRunObserver& observer = {});

// What DIR holds of a run ("a complete result (COMPLETE, result.h5)", "a checkpoint (checkpoint.h5)", ...,
// joined by " and "); "" when it holds none of a run's outputs (or does not exist).
std::string run_outputs_in(const std::string& dir);

// A fresh run into DIR must not replace what an earlier one left: throws InputError naming DIR, what it holds
// (run_outputs_in) and the ways on (`spreadsim run --resume DIR`, --overwrite, another --out) when it holds
// anything; with `overwrite`, removes those outputs instead (the files a run writes, nothing else).
void claim_output_directory(const std::string& dir, bool overwrite);

// DIR/checkpoint.h5: where a run into DIR keeps its checkpoint.
std::string checkpoint_path_in(const std::string& dir);

// How the last attempt of a run into DIR ended, from its INCOMPLETE marker: the stop reason, "killed, no
// clean stop" when it was still "running" (killed, node lost), "" without a marker.
std::string last_attempt(const std::string& dir);

// ---- the FAILED marker ----

// What failed, when another attempt of the same run cannot succeed, so that a scheduler does not resubmit it:
// "bad input" (exit 2), "numerical failure" (3) or "internal error" (5: a bug fails the same way again).
// "" for the others (0 success; 1 I/O and the like, 4 stopped: another attempt may succeed).
std::string futile_retry_kind(int exit_code);

// Writes DIR/FAILED atomically (creating DIR): "KIND: ERROR's first line" and `note` after it. Throws on I/O
// errors.
void write_failed_marker(const std::string& dir, const std::string& kind, const std::string& error,
                         const std::string& note = "");

}  // namespace spreadsim::run
