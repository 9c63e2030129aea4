// spreadsim: the command-line front end. `run` a scene, `check` it (derived quantities, no run), `sweep` a
// Cartesian grid of overrides over it (resumable, one case per job-array task with --case), `measure` a
// finished run's layer again under other packing.* settings. The run protocol
// (checkpoints, walltime, markers, status lines, ETA) is the runtime's (runtime/run/run_protocol.hpp); this
// file handles the arguments, the signals and the printing.
//
// Checkpoints: `run SCENE --checkpoint-every T` writes DIR/checkpoint.h5 (atomically) at the start, every T
// (simulated time "5 ms", wall time "wall:30s", "wall:10m", "wall:2h", "wall:1:30:00", or "steps:N") and when
// stopped by SIGTERM/SIGINT or --walltime (a stopped run always writes one); `run --resume DIR` continues
// from DIR/checkpoint.h5 with the scene stored in it and finishes with the same result as an uninterrupted
// run (bitwise).
//
// Sweeps on a cluster: `sweep --slurm submit|script|status|collect` (runtime/sweep/slurm.hpp) writes and
// submits Slurm job arrays whose tasks run `sweep --case K`; a sweep case resumes from
// DIR/case_K/checkpoint.h5 when one exists, and one that cannot succeed on another attempt (bad input,
// numerical failure, internal error) leaves DIR/case_K/FAILED.
//
// Exit codes (runtime/errors.hpp maps the errors): 0 success; 1 other error (I/O); 2 bad input (scene,
// override, option, checkpoint); 3 numerical failure (the result is still written, marked incomplete); 4 the
// run ended incomplete (walltime, SIGTERM/SIGINT/SIGUSR1/SIGUSR2; result written, marked incomplete); 5
// internal error (a bug in spreadsim, whatever the input; the message says so). Bad input writes nothing: the
// scene is parsed and the model built before DIR is created.
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "runtime/engine/memory_policy.hpp"
#include "runtime/engine/system.hpp"
#include "runtime/errors.hpp"
#include "runtime/io/atomic_file.hpp"
#include "runtime/io/json.hpp"
#include "runtime/run/checkpoint.hpp"
#include "runtime/run/measure.hpp"
#include "runtime/run/resource_estimate.hpp"
#include "runtime/run/run_protocol.hpp"
#include "runtime/run/simulation.hpp"
#include "runtime/scene/scene_parser.hpp"
#include "runtime/scene/units.hpp"
#include "runtime/sweep/slurm.hpp"
#include "runtime/sweep/sweep_grid.hpp"

namespace fs = std::filesystem;
using namespace spreadsim;
using namespace spreadsim::sweep;

namespace {

using Clock = run::Clock;

// kExitOther (1), kExitBadInput (2), kExitNumerical (3), kExitInternal (5): runtime/errors.hpp.
using run::kExitIncomplete;  // 4, and kExitOk 0: runtime/run/run_protocol.hpp
using run::kExitOk;

// `check`'s run-time estimate: an assumed throughput, not a measurement (the ETA's prior too).
constexpr double kParticleStepsPerSecondPerThread = run::kAssumedParticleStepsPerSecondPerThread;

const Clock::time_point g_start = Clock::now();

// Set by SIGTERM/SIGINT/SIGUSR1/SIGUSR2 (batch systems warn with any of them); the progress callback sees it
// and stops the run at the next step boundary. A second signal while the first is pending kills the process
// the default way (an impatient Ctrl-C).
std::atomic<int> g_signal{0};
static_assert(std::atomic<int>::is_always_lock_free);

extern "C" void on_stop_signal(int sig) {
  if (g_signal.exchange(sig) != 0) {
    ::signal(sig, SIG_DFL);
    ::raise(sig);
  }
}

void install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGUSR1, &sa, nullptr);
  sigaction(SIGUSR2, &sa, nullptr);
}

// ---- formatting ----

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::string fmt_hms(double s) {
  if (!std::isfinite(s) || s < 0) return "--:--:--";
  const auto t = static_cast<long long>(std::llround(s));
  char buf[48];
  std::snprintf(buf, sizeof buf, "%lld:%02lld:%02lld", t / 3600, (t / 60) % 60, t % 60);
  return buf;
}

std::string fmt_seconds(double s) {  // a duration for people: "0.42 s", "12.3 s", "1:02:03"
  if (!std::isfinite(s)) return "n/a";
  if (s < 60) return fmt("%.3g s", s);
  return fmt_hms(s) + " (" + fmt("%.0f s", s) + ")";
}

std::string fmt_sim_time(double s) {  // simulated time: s, ms or us
  if (!std::isfinite(s)) return "n/a";
  if (s >= 1.0) return fmt("%.4f s", s);
  if (s >= 1e-3) return fmt("%.3f ms", s * 1e3);
  return fmt("%.3f us", s * 1e6);
}

std::string fmt_length(double m) {
  if (!std::isfinite(m)) return "n/a";
  if (std::abs(m) >= 1e-3) return fmt("%.4g mm", m * 1e3);
  return fmt("%.4g um", m * 1e6);
}

std::string join(const std::vector<std::string>& v, const char* sep) {
  std::string out;
  for (std::size_t i = 0; i < v.size(); ++i) out += (i ? sep : "") + v[i];
  return out;
}

// ---- progress ----

class ProgressPrinter {
 public:
  ProgressPrinter(bool quiet, std::string prefix)
      : quiet_(quiet), tty_(::isatty(STDERR_FILENO) == 1), prefix_(std::move(prefix)) {}
  bool tty() const { return tty_; }

  void update(const run::ProgressReport& r) {
    if (quiet_) return;
    const Progress& p = r.progress;
    const auto now = Clock::now();
    const double pct = 100.0 * std::clamp(p.overall_fraction, 0.0, 1.0);
    const std::string eta = eta_text(r.eta);
    if (tty_) {
      constexpr int kBar = 20;
      const int filled = static_cast<int>(pct / 100.0 * kBar);
      std::string bar(static_cast<std::size_t>(filled), '#');
      bar.resize(kBar, '.');
      std::fprintf(stderr, "\r%s[%s] %5.1f%% %-12s t = %s  ETA %s  %.3g p-steps/s\033[K", prefix_.c_str(),
                   bar.c_str(), pct, stage_name(p.stage), fmt_sim_time(p.time_s).c_str(), eta.c_str(),
                   p.recent_particle_steps_per_s);
      std::fflush(stderr);
      drawn_ = true;
    } else if (!printed_ || now - last_ >= std::chrono::seconds(10)) {
      // Plain lines for logs: one every ~10 s.
      std::fprintf(stderr,
                   "%sprogress: %5.1f %% | stage %s | t = %s | %llu steps | ETA %s | %.3g particle-steps/s "
                   "(run average %.3g)\n",
                   prefix_.c_str(), pct, stage_name(p.stage), fmt_sim_time(p.time_s).c_str(),
                   static_cast<unsigned long long>(p.steps), eta.c_str(), p.recent_particle_steps_per_s,
                   p.particle_steps_per_s);
      std::fflush(stderr);
      printed_ = true;
      last_ = now;
    }
  }
  // "0:12:34", or "~2:10:00 (uncertain: spread not yet started)" when the estimate rests on guesses.
  static std::string eta_text(const run::EtaEstimate& e) {
    if (!e.uncertain) return fmt_hms(e.eta_s);
    return "~" + fmt_hms(e.eta_s) + " (uncertain: " + e.note + ")";
  }
  void finish() {
    if (tty_ && drawn_) std::fputc('\n', stderr);
    drawn_ = false;
  }

 private:
  bool quiet_, tty_;
  std::string prefix_;
  bool drawn_ = false, printed_ = false;
  Clock::time_point last_{};
};

// ---- one run ----

struct RunOptions {
  int threads = 0;
  std::string status_file;
  std::optional<Clock::time_point> deadline;
  bool quiet = false;
  std::optional<std::size_t> case_index;  // set by sweep: tagged onto status lines and messages
  run::CheckpointCadence checkpoint_every;
  bool resumed = false;  // the simulation came from DIR/checkpoint.h5
  bool overwrite =
      false;  // `run --overwrite`: an earlier run's outputs in DIR are removed once the model is built
};

using RunOutcome = run::DirectoryRunOutcome;

// The run protocol's options for the CLI: the walltime, and the signals as its stop request.
run::ProtocolOptions protocol_options(const RunOptions& o) {
  run::ProtocolOptions p;
  p.cadence = o.checkpoint_every;
  p.deadline = o.deadline;
  p.stop_requested = [] { return g_signal.load() != 0 ? std::string("signal") : std::string(); };
  p.threads = o.threads;
  p.wall_origin = g_start;
  return p;
}

void remove_quietly(const fs::path& p) {
  std::error_code ec;
  fs::remove(p, ec);
}

// A value of a summary read back (summary.json): a number (NaN when null, as NaN and Inf are written, or
// missing), a flag (false unless true), or a cell for a table or a message (a string as is, null or missing
// "", anything else its JSON text: integers exact).
double summary_number(const Json& s, const char* key) {
  const auto it = s.find(key);
  return it != s.end() && it->is_number() ? it->get<double>() : std::nan("");
}
bool summary_flag(const Json& s, const char* key) {
  const auto it = s.find(key);
  return it != s.end() && it->is_boolean() && it->get<bool>();
}
std::string summary_cell(const Json& s, const char* key) {
  const auto it = s.find(key);
  if (it == s.end() || it->is_null()) return "";
  return it->is_string() ? it->get<std::string>() : json_dump(*it);
}

// The layer under every bin-height reading (docs/physics.md section 8), the powder laid per area and phi over
// the nominal gap; nothing for a summary without them.
void print_layer_readings(const Json& s) {
  if (summary_cell(s, "bin_height").empty()) return;
  auto num = [&](const std::string& k) { return summary_number(s, k.c_str()); };
  const std::string selected = summary_cell(s, "bin_height");
  std::printf("  bin-height reading (* reported above)  phi mean  phi std  H\n");
  for (const char* name : {"max", "subbin_max", "surface_mean", "centre_max"}) {
    const std::string n = name;
    const std::string label =
        n + (n == "subbin_max" ? " " + fmt_length(num("subbin_size_m")) : "") + (n == selected ? " *" : "");
    std::printf("    %-34s %8.4f %8.4f  %s\n", label.c_str(), num("packing_fraction_mean_" + n),
                num("packing_fraction_std_" + n), fmt_length(num("mean_layer_height_m_" + n)).c_str());
  }
  std::printf("  powder laid per area: %s", fmt_length(num("powder_laid_per_area_m")).c_str());
  if (std::isfinite(num("nominal_gap_m")))
    std::printf(" (phi over the nominal gap of %s: %.4f)", fmt_length(num("nominal_gap_m")).c_str(),
                num("packing_fraction_nominal_gap"));
  std::printf("\n");
  // The column profile's trend over the window: a change across it larger than about twice its standard
  // error is a trend, not noise.
  const double slope = num("column_packing_fraction_slope_per_m"),
               se = num("column_packing_fraction_slope_se_per_m");
  if (std::isfinite(slope))
    std::printf("  column trend along x: phi %+.4f +- %.4f per mm, powder laid %+.2f +- %.2f um per mm\n",
                slope * 1e-3, se * 1e-3, num("column_effective_depth_slope") * 1e3,
                num("column_effective_depth_slope_se") * 1e3);
}

// The layer's lines of a summary (run's or measure's: the same keys).
void print_layer_lines(const Json& s) {
  auto num = [&](const char* k) { return summary_number(s, k); };
  std::printf("  packing fraction: mean %.4f, std %.4f\n", num("packing_fraction_mean"),
              num("packing_fraction_std"));
  std::printf("  mean layer height: %s\n", fmt_length(num("mean_layer_height_m")).c_str());
  print_layer_readings(s);
}

void print_result_summary(const std::string& dir, const Json& s) {
  auto num = [&](const char* k) { return summary_number(s, k); };
  const bool complete = summary_flag(s, "complete");
  const std::string reason = summary_cell(s, "stop_reason");
  std::printf("result: %s (%s)\n", dir.c_str(),
              complete ? "complete" : ("incomplete: " + (reason.empty() ? "?" : reason)).c_str());
  print_layer_lines(s);
  // Where every particle went: in the simulation (layer or left out of it) or removed, by cause.
  std::printf(
      "  particles: %s of %s kept (left out of the layer: %s on the tool, %s detached); ejected: %s "
      "(bed end %s, top %s, behind the reservoir %s, other %s)\n",
      summary_cell(s, "particles").c_str(), summary_cell(s, "particles_initial").c_str(),
      summary_cell(s, "excluded_on_tool").c_str(), summary_cell(s, "excluded_detached").c_str(),
      summary_cell(s, "ejected_particles").c_str(), summary_cell(s, "ejected_bed_end").c_str(),
      summary_cell(s, "ejected_top").c_str(), summary_cell(s, "ejected_behind_reservoir").c_str(),
      summary_cell(s, "ejected_other").c_str());
  if (summary_cell(s, "settle_ended_by") == "max_time") {
    const bool by_speed = summary_cell(s, "settle_criterion") == "speed_rms";
    std::printf(
        "  warning: the settle stage ended at stages.settle_max_time, not by its criterion (kinetic energy "
        "%.3g J, rms speed %.3g mm/s; %s %.3g %s): the powder may not have been at rest when the next stage "
        "began\n",
        num("settle_end_kinetic_energy_j"), 1e3 * num("settle_end_speed_rms_m_s"),
        by_speed ? "stages.settle_speed_rms" : "stages.settle_kinetic_energy",
        by_speed ? 1e3 * num("settle_speed_rms_threshold_m_s") : num("settle_kinetic_energy_threshold_j"),
        by_speed ? "mm/s" : "J");
  }
  if (num("tool_count") > 0 && !summary_flag(s, "tool_passed_window"))
    std::printf(
        "  warning: the tool had not passed the window's end: the layer fields describe powder it has not "
        "spread\n");
  if (summary_flag(s, "pile_checked"))
    std::printf("  pile at the window's end: %.3g mm^3 of solid (%s)\n", num("pile_solid_volume_m3") * 1e9,
                summary_flag(s, "pile_exhausted") ? "exhausted: the layer is starved" : "lasts");
  if (summary_flag(s, "layer_starved"))
    std::printf("  the layer starves: below half its mean from x = %s to the window's end\n",
                fmt_length(num("layer_starved_from_x_m")).c_str());
  std::printf("  deepest overlap: %.3g of the smaller radius (over the run %.3g)\n", num("overlap_max"),
              num("overlap_max_run"));
  std::printf("  wall time: %s\n", fmt_seconds(num("wall_time_s")).c_str());
  std::printf("  particle-steps/s: %.3g (%s steps)\n", num("particle_steps_per_s"),
              summary_cell(s, "steps").c_str());
  std::fflush(stdout);
}

// An error as one line of stderr: a scene error as it reads (FILE:LINE:COL: error: ...), a numerical failure
// after "numerical failure: ", an internal error saying it is a bug, anything else after "error: ".
std::string error_line(const std::exception& e, const std::string& where = "") {
  if (dynamic_cast<const SceneError*>(&e) != nullptr) return e.what();
  const std::string at = where.empty() ? "" : where + ": ";
  switch (error_kind(e)) {
    case ErrorKind::Numerical:
      return at + "numerical failure: " + e.what();
    case ErrorKind::Internal:
      return at + error_message(e);
    case ErrorKind::Input:
    case ErrorKind::Other:
      break;
  }
  return at + "error: " + e.what();
}

RunOutcome run_simulation(std::unique_ptr<Simulation> sim, const std::string& dir, const RunOptions& opt);

// Builds the model, runs it into DIR and writes the result and the marker. The scene is already parsed.
RunOutcome run_case(SceneSpec spec, const std::string& dir, const RunOptions& opt) {
  const std::string tag = opt.case_index ? "case " + std::to_string(*opt.case_index) + ": " : "";
  std::unique_ptr<Simulation> sim;
  try {
    sim = std::make_unique<Simulation>(std::move(spec), opt.threads);
  } catch (const std::exception& e) {
    if (error_kind(e) == ErrorKind::Other) throw;  // I/O and the like: main's "error:", exit 1
    std::fprintf(stderr, "%s%s\n", tag.c_str(), error_line(e).c_str());
    return {exit_code(error_kind(e)), false, false, e.what()};
  }
  if (opt.overwrite) run::claim_output_directory(dir, true);  // the input is good: the old outputs go
  return run_simulation(std::move(sim), dir, opt);
}

RunOutcome run_simulation(std::unique_ptr<Simulation> sim, const std::string& dir, const RunOptions& opt) {
  const std::string tag = opt.case_index ? "case " + std::to_string(*opt.case_index) + ": " : "";
  const SceneInfo& info = sim->info();
  if (!opt.quiet) {
    std::printf("%srunning '%s': %zu particles, dt = %.4g s, about %.3g steps -> %s\n", tag.c_str(),
                sim->spec().name.c_str(), info.particles, info.dt_s, info.estimated_steps, dir.c_str());
    std::fflush(stdout);
  }
  // The files against the free space of DIR: a warning now rather than a failed write at the end.
  const RunEstimate need = estimate_run(sim->spec());
  const bool checkpoints = opt.checkpoint_every.any() || sim->spec().output.checkpoint_interval_s > 0;
  const double free_bytes = free_disk_bytes(dir);
  if (free_bytes >= 0 && need.disk_bytes(checkpoints) > free_bytes)
    std::fprintf(
        stderr,
        "%swarning: %s has %s free, but this run's %s need about %s: it may fail at a checkpoint or at "
        "its end (a failed checkpoint is a warning; a failed result keeps the last checkpoint for "
        "--resume)\n",
        tag.c_str(), dir.c_str(), format_bytes(free_bytes).c_str(),
        checkpoints ? "checkpoints (two while one replaces the other) and result" : "result",
        format_bytes(need.disk_bytes(checkpoints)).c_str());
  ProgressPrinter printer(opt.quiet, tag);
  run::DirectoryRunOptions dro;
  dro.protocol = protocol_options(opt);
  dro.protocol.progress_interval_s = printer.tty() ? 0.5 : 1.0;
  dro.status_file = opt.status_file;
  dro.case_index = opt.case_index;
  dro.resumed = opt.resumed;
  run::DirectoryRunObserver obs;
  obs.progress = [&](const run::ProgressReport& r) { printer.update(r); };
  obs.numerical_failure = [&](const std::string& failure) {
    printer.finish();
    std::fprintf(stderr, "%snumerical failure: %s\n", tag.c_str(), failure.c_str());
  };
  obs.stopped = [&](const run::ProtocolOutcome& r, double time_s, const std::string& checkpoint_path) {
    printer.finish();
    std::fprintf(stderr, "%sstopped (%s) at t = %s; writing a checkpoint and the incomplete result\n",
                 tag.c_str(), r.stop_reason.c_str(), fmt_sim_time(time_s).c_str());
    if (r.final_checkpoint_written)
      std::fprintf(stderr, "%scheckpoint: %s (continue with `spreadsim run --resume %s`)\n", tag.c_str(),
                   checkpoint_path.c_str(), dir.c_str());
    else
      std::fprintf(stderr, "%swarning: cannot write the checkpoint %s: %s\n", tag.c_str(),
                   checkpoint_path.c_str(), r.checkpoint_error.c_str());
  };
  obs.checkpoint_failed = [&](const std::string& path, const std::string& error) {
    printer.finish();
    std::fprintf(stderr,
                 "%swarning: cannot write the checkpoint %s: %s; the run goes on (the previous checkpoint, "
                 "if any, is kept as it was)\n",
                 tag.c_str(), path.c_str(), error.c_str());
  };
  obs.result_not_written = [&](const std::string& error, const std::string& kept) {
    printer.finish();
    std::fprintf(stderr, "%serror: cannot write the result to %s: %s\n", tag.c_str(), dir.c_str(),
                 error.c_str());
    std::fprintf(stderr, "%s%s\n", tag.c_str(),
                 kept.empty() ? "nothing of the run could be kept (no checkpoint): run it again once there "
                                "is space"
                              : kept.c_str());
  };
  obs.result_written = [&](const Json& summary) {
    printer.finish();
    print_result_summary(dir, summary);
    // A run stopped by stages.max_time can go on from its last checkpoint.
    std::error_code ec;
    if (summary_cell(summary, "stop_reason").rfind("max_time", 0) == 0 &&
        fs::is_regular_file(run::checkpoint_path_in(dir), ec))
      std::printf(
          "  stopped by stages.max_time: to go on from the last checkpoint, `spreadsim run --resume %s "
          "--set 'stages.max_time=LATER'`\n",
          dir.c_str());
  };
  obs.warning = [&](const std::string& w) {
    std::fprintf(stderr, "%swarning: %s\n", tag.c_str(), w.c_str());
  };
  obs.pile_checked = [&](const PileCheck& pile, bool exhausted) {
    if (opt.quiet) return;
    printer.finish();
    const double ratio = pile.needed_volume_m3 > 0.0 ? pile.solid_volume_m3 / pile.needed_volume_m3 : 0.0;
    std::fprintf(
        stderr,
        "%spile at the window's end (t = %s, the tool's contact line at x = %.3f mm): %llu particles, "
        "%.4g mm^3 of solid, %.2fx the %.4g mm^3 the margin needs%s\n",
        tag.c_str(), fmt_sim_time(pile.time_s).c_str(), 1e3 * pile.contact_x_m,
        static_cast<unsigned long long>(pile.particles), 1e9 * pile.solid_volume_m3, ratio,
        1e9 * pile.needed_volume_m3,
        exhausted ? " (exhausted: the powder ran out before the window's end)" : "");
  };
  const RunOutcome out = run::run_into_directory(*sim, dir, std::move(dro), obs);
  printer.finish();
  return out;
}

// ---- input ----

// Parses the scene; prints the error and returns nullopt on bad input. Nothing is written.
std::optional<SceneSpec> load_scene(const std::string& path, const std::vector<std::string>& overrides,
                                    const std::string& tag = "") {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    std::fprintf(stderr, "%s%s: error: no such scene file\n", tag.c_str(), path.c_str());
    return std::nullopt;
  }
  try {
    return parse_scene_file(path, overrides);
  } catch (const InputError& e) {  // anything else the parser throws is not about the input: main reports it
    std::fprintf(stderr, "%s%s\n", tag.c_str(), error_line(e, path).c_str());
  }
  return std::nullopt;
}

std::string default_out_dir(const SceneSpec& spec) { return (fs::path("out") / spec.name).string(); }

// ---- commands ----

struct MeasureArgs {
  std::string path;
  std::vector<std::string> sets;
  std::optional<std::size_t> snapshot;
  std::string out;
  int threads = 0;
};

// `measure DIR/result.h5|DIR/layer.h5`: the layer evaluated again under packing.* settings
// (runtime/run/measure.hpp); prints the run's layer lines and writes DIR/measure/<name>.json and .h5.
int default_threads();

int cmd_measure(const MeasureArgs& a) {
  MeasureRequest q;
  q.path = a.path;
  q.overrides = a.sets;
  q.snapshot = a.snapshot;
  q.out_json = a.out;
  q.threads = a.threads > 0 ? a.threads : default_threads();
  std::error_code ec;
  if (!fs::is_regular_file(a.path, ec)) {
    std::fprintf(stderr, "%s: error: no such file\n", a.path.c_str());
    return kExitBadInput;
  }
  MeasureOutcome out;
  try {
    out = measure_layer(q);
  } catch (const std::exception& e) {
    if (error_kind(e) == ErrorKind::Other) throw;  // I/O: main's "error:", exit 1
    std::fprintf(stderr, "%s\n", error_line(e).c_str());
    return exit_code(error_kind(e));
  }
  const Json s = Json::parse(out.summary.str(false));
  std::printf("measure: %s (%s, t = %s; packing.exclude = %s%s%s)\n", a.path.c_str(),
              summary_cell(s, "state").c_str(), fmt_sim_time(summary_number(s, "state_time_s")).c_str(),
              layer_exclusion_name(out.spec.packing.exclude), a.sets.empty() ? "" : "; ",
              join(a.sets, ", ").c_str());
  print_layer_lines(s);
  std::printf("  left out of the layer: %s on the tool, %s detached\n",
              summary_cell(s, "excluded_on_tool").c_str(), summary_cell(s, "excluded_detached").c_str());
  if (summary_flag(s, "layer_starved"))
    std::printf("  the layer starves: below half its mean from x = %s to the window's end\n",
                fmt_length(summary_number(s, "layer_starved_from_x_m")).c_str());
  std::printf("  written: %s, %s\n", out.json_path.c_str(), out.field_path.c_str());
  std::fflush(stdout);
  return kExitOk;
}

struct CommonArgs {
  std::string scene;
  std::vector<std::string> sets;
  std::string out;
  int threads = 0;
  std::string status_file;
  std::string walltime;
  bool quiet = false;
  std::string checkpoint_every;
  std::string resume;        // run only: DIR
  bool overwrite = false;    // run only
  std::string memory_limit;  // --memory-limit SIZE: assumed available instead of what the system says
  bool ignore_memory_limit = false;
};

// The memory a scene's run needs against what is available (resource_estimate.hpp): false, with the
// refusal printed, when it does not fit (unless --ignore-memory-limit). Before any particle is allocated.
bool memory_fits(const SceneSpec& spec, const CommonArgs& a, const std::string& tag = "") {
  const RunEstimate e = estimate_run(spec);
  MemoryLimit limit;
  if (!a.memory_limit.empty())
    limit = {parse_byte_size(a.memory_limit), "--memory-limit"};  // checked by the option's validator
  else
    limit = available_memory();
  if (limit.bytes <= 0 || e.peak_memory_bytes <= limit.bytes || a.ignore_memory_limit) return true;
  std::fprintf(
      stderr,
      "%s%s: error: the run needs about %s of memory (estimated peak for %llu particles), more than the "
      "%s available (%s); use fewer particles (powder.count), another machine, or "
      "--ignore-memory-limit to try anyway\n",
      tag.c_str(), spec.source_path.c_str(), format_bytes(e.peak_memory_bytes).c_str(),
      static_cast<unsigned long long>(e.particles), format_bytes(limit.bytes).c_str(), limit.source.c_str());
  return false;
}

// `run --resume DIR`: the simulation DIR/checkpoint.h5 holds (SCENE, if given, must be its scene).
// --set may give a later stages.max_time only: a run stopped there goes on from its last checkpoint.
int cmd_resume(const CommonArgs& a, RunOptions opt) {
  const fs::path dir = a.resume;
  const std::string dir_out = a.out.empty() ? dir.string() : a.out;
  if (fs::exists(fs::path(dir_out) / "COMPLETE")) {
    std::printf("%s: the run is complete, nothing to resume\n", dir_out.c_str());
    return kExitOk;
  }
  const std::string path = run::checkpoint_path_in(dir.string());
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    std::fprintf(stderr, "error: --resume %s: no checkpoint %s\n", dir.c_str(), path.c_str());
    return kExitBadInput;
  }
  std::unique_ptr<Simulation> sim;
  try {
    sim = Simulation::from_checkpoint(path, opt.threads, a.sets);
  } catch (const std::exception& e) {  // CheckpointError, SceneError: the input is bad
    if (error_kind(e) == ErrorKind::Other) throw;
    std::fprintf(stderr, "%s\n", error_line(e).c_str());
    return exit_code(error_kind(e));
  }
  if (!a.scene.empty()) {
    std::optional<SceneSpec> spec = load_scene(a.scene, {});
    if (!spec) return kExitBadInput;
    // The file's text against the checkpoint's without the run's overrides (--set lines).
    std::string checkpoint_text;
    std::vector<std::string> checkpoint_sets;
    split_scene_source(sim->spec().source_text, &checkpoint_text, &checkpoint_sets);
    if (scene_text_hash(spec->source_text) != scene_text_hash(checkpoint_text)) {
      std::fprintf(stderr, "error: checkpoint %s belongs to another scene than %s (scene hash differs)\n",
                   path.c_str(), a.scene.c_str());
      return kExitBadInput;
    }
  }
  if (!opt.quiet) {
    std::printf("resuming '%s' from %s at t = %s (step %llu, stage %s)\n", sim->spec().name.c_str(),
                path.c_str(), fmt_sim_time(sim->system().time_s()).c_str(),
                static_cast<unsigned long long>(sim->system().steps_done()), stage_name(sim->stage()));
    std::fflush(stdout);
  }
  opt.resumed = true;
  return run_simulation(std::move(sim), dir_out, opt).exit_code;
}

// Threads when --threads is not given: SLURM_CPUS_PER_TASK inside a Slurm job (set by --cpus-per-task; the
// cores the job owns), else 0 (all cores).
int default_threads() {
  const char* env = std::getenv("SLURM_CPUS_PER_TASK");
  if (env == nullptr || *env == '\0') return 0;
  char* end = nullptr;
  const long n = std::strtol(env, &end, 10);
  if (*end != '\0' || n < 1 || n > 4096) {
    std::fprintf(stderr, "warning: SLURM_CPUS_PER_TASK='%s' is not a core count; using all cores\n", env);
    return 0;
  }
  return static_cast<int>(n);
}

// The run options shared by `run` and `sweep`; false (after printing the error) for a bad --walltime or
// --checkpoint-every.
bool make_run_options(const CommonArgs& a, RunOptions& opt) {
  opt.threads = a.threads > 0 ? a.threads : default_threads();
  opt.status_file = a.status_file;
  opt.quiet = a.quiet;
  // CLI11 has checked both texts with the same parsers (wall_time_option, cadence_option).
  try {
    if (!a.walltime.empty())
      opt.deadline = g_start + std::chrono::duration_cast<Clock::duration>(
                                   std::chrono::duration<double>(run::parse_wall_duration(a.walltime)));
    if (!a.checkpoint_every.empty()) opt.checkpoint_every = run::parse_checkpoint_cadence(a.checkpoint_every);
  } catch (const InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return false;
  }
  return true;
}

int cmd_run(const CommonArgs& a) {
  RunOptions opt;
  if (!make_run_options(a, opt)) return kExitBadInput;
  if (!a.resume.empty()) {
    if (a.overwrite) {
      std::fprintf(stderr, "error: --overwrite starts a run afresh; it cannot go with --resume\n");
      return kExitBadInput;
    }
    return cmd_resume(a, opt);
  }
  if (a.scene.empty()) {
    std::fprintf(stderr, "error: run needs a SCENE file (or --resume DIR)\n");
    return kExitBadInput;
  }
  std::optional<SceneSpec> spec = load_scene(a.scene, a.sets);
  if (!spec) return kExitBadInput;
  if (!memory_fits(*spec, a)) return kExitBadInput;
  const std::string dir = a.out.empty() ? default_out_dir(*spec) : a.out;
  // A finished or interrupted run in DIR is not replaced without --overwrite (removed after the model is
  // built, so that bad input leaves it as it was).
  if (!a.overwrite) {
    try {
      run::claim_output_directory(dir, false);
    } catch (const InputError& e) {
      std::fprintf(stderr, "error: %s\n", e.what());
      return kExitBadInput;
    }
  }
  opt.overwrite = a.overwrite;
  return run_case(std::move(*spec), dir, opt).exit_code;
}

int cmd_check(const CommonArgs& a) {
  std::optional<SceneSpec> spec = load_scene(a.scene, a.sets);
  if (!spec) return kExitBadInput;
  const RunEstimate estimate = estimate_run(*spec);
  if (!memory_fits(*spec, a)) return kExitBadInput;
  std::unique_ptr<Simulation> sim;
  try {
    sim = std::make_unique<Simulation>(std::move(*spec), a.threads);
  } catch (const std::exception& e) {
    if (error_kind(e) == ErrorKind::Other) throw;
    std::fprintf(stderr, "%s\n", error_line(e, a.scene).c_str());
    return exit_code(error_kind(e));
  }
  const SceneInfo& in = sim->info();
  const int threads = a.threads > 0 ? a.threads : std::max(1u, std::thread::hardware_concurrency());
  const double est_s =
      static_cast<double>(in.particles) * in.estimated_steps / (kParticleStepsPerSecondPerThread * threads);
  std::printf("scene '%s' (%s): valid\n", sim->spec().name.c_str(), a.scene.c_str());
  std::printf("  particles: %zu\n", in.particles);
  std::printf("  time step: critical %.4g s, chosen %.4g s (%.3g x critical)\n", in.dt_critical_s, in.dt_s,
              in.dt_critical_s > 0 ? in.dt_s / in.dt_critical_s : std::nan(""));
  std::printf("  k_max: %.4g N/m, m_min: %.4g kg, max adhesion stiffness: %.4g N/m\n", in.k_max_n_m,
              in.m_min_kg, in.adhesion_stiffness_max_n_m);
  if (in.features.normal_law == NormalLaw::HertzMindlin)
    std::printf(
        "  normal law: hertz_mindlin; k_max = S_n = 2 E* sqrt(R* delta_max) of the lightest particle hitting "
        "a "
        "wall at %.4g m/s (the scene's fastest speed)\n",
        in.impact_speed_m_s);
  std::printf("  cohesion number: %.4g\n", in.cohesion_number);
  std::printf("  adhesion cut-off gap: %s\n", fmt_length(in.adhesion_cutoff_gap_m).c_str());
  std::printf("  contact terms: %s\n", in.terms.empty() ? "none" : join(in.terms, ", ").c_str());
  std::printf(
      "  freeze of settled particles: %s\n",
      sim->spec().numerics.freeze
          ? "on (numerics.freeze, the default since 2026-12-24: settled particles are held still while a "
            "tool works; false gives the full model)"
          : "off (numerics.freeze = false: the full model)");
  std::printf("  walls: %s\n", in.walls.empty() ? "none" : join(in.walls, ", ").c_str());
  std::printf("  powder: %.4g mm^3 of solid; the fill reaches z = %s\n", in.solid_volume_m3 * 1e9,
              fmt_length(in.fill_top_z_m).c_str());
  if (in.keep_hi.x < 1e299)
    std::printf(
        "  kept: x in [%s, %s], z in [%s, %s] (domain_top_z%s); beyond the bed's end below the substrate: "
        "removed as ejected_bed_end\n",
        fmt_length(in.keep_lo.x).c_str(), fmt_length(in.keep_hi.x).c_str(), fmt_length(in.keep_lo.z).c_str(),
        fmt_length(in.keep_hi.z).c_str(), sim->spec().geometry.domain_top_auto ? " auto" : "");
  std::printf("  estimated simulated time: %s\n", fmt_sim_time(in.estimated_simulated_time_s).c_str());
  // The stage plan the ETA divides by each stage's own rate (runtime/run/eta.hpp).
  std::vector<std::string> plan;
  for (std::size_t k = 0; k < kStageCount; ++k)
    if (in.estimated_stage_time_s[k] > 0)
      plan.push_back(std::string(stage_name(static_cast<Stage>(k))) + " " +
                     fmt_sim_time(in.estimated_stage_time_s[k]) + " (" +
                     fmt("%.3g", in.estimated_stage_time_s[k] / in.dt_s) + " steps)");
  std::printf("  estimated stages: %s\n", plan.empty() ? "none" : join(plan, ", ").c_str());
  std::printf("  estimated steps: %.4g\n", in.estimated_steps);
  std::printf(
      "  estimated run time: %s on %d thread%s (an estimate: particles x steps / (%.0e particle-steps/s "
      "per thread x threads), not a measurement)\n",
      fmt_seconds(est_s).c_str(), threads, threads == 1 ? "" : "s", kParticleStepsPerSecondPerThread);
  const MemoryLimit limit = a.memory_limit.empty()
                                ? available_memory()
                                : MemoryLimit{parse_byte_size(a.memory_limit), "--memory-limit"};
  std::printf("  estimated peak memory: %s (%s available: %s)\n",
              format_bytes(estimate.peak_memory_bytes).c_str(),
              limit.bytes > 0 ? format_bytes(limit.bytes).c_str() : "unknown", limit.source.c_str());
  std::printf("  estimated files: checkpoint %s, result %s\n",
              format_bytes(estimate.checkpoint_bytes).c_str(), format_bytes(estimate.result_bytes).c_str());
  return kExitOk;
}

struct SweepArgs {
  CommonArgs common;
  std::vector<std::string> grid_texts;
  long long case_index = -1;  // -1: all
  bool case_given = false;
  bool list = false;
  slurm::Options slurm;  // slurm.mode empty: no --slurm
};

std::string case_dir_name(std::size_t k) { return "case_" + std::to_string(k); }

// DIR/cases.json: {"scene", "set": [...], "grids": [{"key", "values": [...]}...], "cases": [{"case", "dir",
// "overrides": [...]}...]}.
Json cases_json(const std::string& scene, const std::vector<std::string>& sets,
                const std::vector<Grid>& grids) {
  Json out = Json::object();
  out["scene"] = scene;
  out["set"] = sets;
  out["grids"] = Json::array();
  for (const Grid& g : grids) {
    Json grid = Json::object();
    grid["key"] = g.key;
    grid["values"] = g.values;
    out["grids"].push_back(std::move(grid));
  }
  out["cases"] = Json::array();
  const std::size_t n = case_count(grids);
  for (std::size_t k = 0; k < n; ++k) {
    std::vector<std::string> all = sets;
    for (std::string& o : case_overrides(grids, k)) all.push_back(std::move(o));
    Json c = Json::object();
    c["case"] = k;
    c["dir"] = case_dir_name(k);
    c["overrides"] = std::move(all);
    out["cases"].push_back(std::move(c));
  }
  return out;
}

void write_cases_json(const fs::path& dir, const std::string& scene, const std::vector<std::string>& sets,
                      const std::vector<Grid>& grids) {
  const std::string text = json_dump(cases_json(scene, sets, grids), 2) + "\n";
  write_file_atomic_shared((dir / "cases.json").string(), text);
}

// One row per complete case (its COMPLETE marker and summary.json), columns as documented in cmd_sweep.
void write_sweep_csv(const fs::path& dir, const std::vector<Grid>& grids) {
  static const char* const kColumns[] = {"packing_fraction_mean",
                                         "packing_fraction_std",
                                         "mean_layer_height_m",
                                         "wall_time_s",
                                         "particle_steps_per_s",
                                         "steps",
                                         "complete"};
  std::string csv = "case";
  for (const Grid& g : grids) csv += "," + csv_cell(g.key);
  for (const char* c : kColumns) csv += std::string(",") + c;
  csv += "\n";
  std::size_t rows = 0;
  const std::size_t n = case_count(grids);
  for (std::size_t k = 0; k < n; ++k) {
    const fs::path cdir = dir / case_dir_name(k);
    if (!fs::exists(cdir / "COMPLETE")) continue;
    Json s;
    try {
      s = read_json_file((cdir / "summary.json").string());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "warning: case %zu left out of sweep.csv: %s\n", k, e.what());
      continue;
    }
    const std::vector<std::size_t> idx = case_indices(grids, k);
    std::string row = std::to_string(k);
    for (std::size_t g = 0; g < grids.size(); ++g) row += "," + csv_cell(unquote(grids[g].values[idx[g]]));
    for (const char* c : kColumns) row += "," + csv_cell(summary_cell(s, c));
    csv += row + "\n";
    ++rows;
  }
  write_file_atomic_shared((dir / "sweep.csv").string(), csv);
  std::printf("sweep table: %s (%zu of %zu cases)\n", (dir / "sweep.csv").c_str(), rows, n);
}

// Writes CDIR/FAILED (runtime/run/run_protocol.hpp) when this case cannot succeed by running it again (bad
// input, numerical failure, internal error), so a scheduler does not resubmit it. Under Slurm the reason
// names the task's log.
void write_failed_marker(const fs::path& cdir, int exit_code, const std::string& error) {
  const std::string kind = run::futile_retry_kind(exit_code);
  if (kind.empty()) return;
  std::string note;
  const char* job = std::getenv("SLURM_ARRAY_JOB_ID");
  const char* task = std::getenv("SLURM_ARRAY_TASK_ID");
  if (job != nullptr && task != nullptr)
    note = "(log: " +
           (cdir.parent_path() / "slurm" / "logs" / (std::string(job) + "_" + task + ".out")).string() + ")";
  try {
    run::write_failed_marker(cdir.string(), kind, error, note);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "warning: cannot write %s: %s\n", (cdir / "FAILED").c_str(), e.what());
  }
}

// One case of a sweep. An earlier attempt's checkpoint (a job cut off by its time limit, killed, stopped) is
// resumed, never overwritten by a fresh start: a checkpoint of another scene is refused (bad input).
RunOutcome run_sweep_case_attempt(SceneSpec spec, const fs::path& cdir, RunOptions opt) {
  const std::string tag = "case " + std::to_string(*opt.case_index) + ": ";
  remove_quietly(cdir / "FAILED");
  const fs::path ckpt = run::checkpoint_path_in(cdir.string());
  RunOutcome out;
  std::error_code ec;
  if (!fs::exists(ckpt, ec)) {
    out = run_case(std::move(spec), cdir.string(), opt);
  } else {
    std::unique_ptr<Simulation> sim;
    try {
      sim = Simulation::from_checkpoint(ckpt.string(), opt.threads);
      if (scene_text_hash(sim->spec().source_text) != scene_text_hash(spec.source_text))
        out = {kExitBadInput, false, false,
               "checkpoint " + ckpt.string() +
                   " belongs to another scene (scene hash differs: the scene file or the "
                   "overrides changed); remove it to start the case afresh"};
    } catch (const NumericalFailure& e) {
      out = {kExitNumerical, false, false, e.what()};
    } catch (const InputError& e) {  // CheckpointError, SceneError: unusable input
      out = {kExitBadInput, false, false,
             std::string("cannot resume from ") + ckpt.string() + ": " + e.what()};
    }
    if (!out.error.empty()) {
      std::fprintf(stderr, "%s%s: %s\n", tag.c_str(),
                   out.exit_code == kExitNumerical ? "numerical failure" : "error", out.error.c_str());
    } else {
      if (!opt.quiet) {
        const std::string last = run::last_attempt(cdir.string());
        std::printf("%sresuming from %s at t = %s (step %llu, stage %s; last attempt: %s)\n", tag.c_str(),
                    ckpt.c_str(), fmt_sim_time(sim->system().time_s()).c_str(),
                    static_cast<unsigned long long>(sim->system().steps_done()), stage_name(sim->stage()),
                    last.empty() ? "unknown" : last.c_str());
        std::fflush(stdout);
      }
      opt.resumed = true;
      out = run_simulation(std::move(sim), cdir.string(), opt);
    }
  }
  write_failed_marker(cdir, out.exit_code, out.error);
  return out;
}

// An internal error thrown during the case (a bug: exit 5 from main) fails the same way on every attempt:
// FAILED too, so that Slurm does not resubmit it.
RunOutcome run_sweep_case(SceneSpec spec, const fs::path& cdir, const RunOptions& opt) {
  try {
    return run_sweep_case_attempt(std::move(spec), cdir, opt);
  } catch (const std::exception& e) {
    if (error_kind(e) == ErrorKind::Internal) write_failed_marker(cdir, kExitInternal, e.what());
    throw;
  }
}

// `sweep --slurm MODE`: the cases are parsed and good. collect is the sweep table; the others are
// runtime/sweep/slurm's.
int cmd_sweep_slurm(const SweepArgs& a, const std::vector<Grid>& grids, const SceneSpec& base,
                    const fs::path& dir) {
  const CommonArgs& c = a.common;
  const std::string& mode = a.slurm.mode;
  if (mode == "collect" || mode == "status") {
    if (!fs::is_directory(dir)) {
      std::fprintf(stderr, "error: --slurm %s: no sweep in %s\n", mode.c_str(), dir.c_str());
      return kExitBadInput;
    }
    if (mode == "collect") {
      write_sweep_csv(dir, grids);
      return kExitOk;
    }
  }
  // Case K must mean the same case in every round: DIR may not hold another sweep (cases.json lists the
  // cases; the scene's path may be spelled differently, so "scene" is left out of the comparison).
  if (fs::exists(dir / "cases.json")) {
    Json old, now = cases_json(c.scene, c.sets, grids);
    try {
      old = read_json_file((dir / "cases.json").string());
    } catch (const std::exception&) {  // unreadable: not this sweep's
    }
    if (old.is_object()) old.erase("scene");
    now.erase("scene");
    if (old != now) {
      std::fprintf(stderr,
                   "error: %s holds another sweep (its cases.json lists other cases: other --grid or --set); "
                   "give the sweep's own arguments or another --out\n",
                   dir.c_str());
      return kExitBadInput;
    }
  }
  slurm::Sweep s;
  s.binary = fs::read_symlink("/proc/self/exe").string();
  s.scene = fs::absolute(c.scene).lexically_normal().string();
  s.out_dir = fs::absolute(dir).lexically_normal().string();
  s.name = base.name;
  s.sets = c.sets;
  s.grids = a.grid_texts;
  s.cases = case_count(grids);
  s.checkpoint_every = c.checkpoint_every.empty() ? "wall:10m" : c.checkpoint_every;  // on by default
  const fs::path abs_dir = s.out_dir;
  s.collect = [abs_dir, &grids] { write_sweep_csv(abs_dir, grids); };
  if (mode != "status") {
    fs::create_directories(dir);
    write_cases_json(dir, s.scene, c.sets, grids);
  }
  return slurm::run(s, a.slurm);
}

// The --grid options, each parsed; false (the error printed) when one is bad or a key is given twice.
bool parse_grids(const std::vector<std::string>& grid_texts, std::vector<Grid>& grids) {
  try {
    for (const std::string& t : grid_texts) {
      grids.push_back(parse_grid(t));
      for (std::size_t g = 0; g + 1 < grids.size(); ++g)
        if (grids[g].key == grids.back().key)
          throw std::invalid_argument("--grid: key '" + grids.back().key + "' given twice");
    }
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return false;
  }
  return true;
}

// The options that cannot go together (--slurm with --case, --threads or --walltime) and a --case outside
// the sweep's n cases; false with the error printed.
bool check_sweep_options(const SweepArgs& a, std::size_t n) {
  const CommonArgs& c = a.common;
  if (!a.slurm.mode.empty()) {
    std::string error = slurm::validate(a.slurm);
    const bool writes_jobs = a.slurm.mode == "submit" || a.slurm.mode == "script";
    if (error.empty() && a.case_given)
      error = "--case runs one case here; it cannot be combined with --slurm";
    if (error.empty() && writes_jobs && c.threads > 0)
      error = "--threads with --slurm: a task's threads are its --cpus (SLURM_CPUS_PER_TASK)";
    if (error.empty() && writes_jobs && !c.walltime.empty())
      error = "--walltime with --slurm: the script sets each task's --walltime from --time";
    if (!error.empty()) {
      std::fprintf(stderr, "error: %s\n", error.c_str());
      return false;
    }
  }
  if (a.case_given && (a.case_index < 0 || static_cast<std::size_t>(a.case_index) >= n)) {
    std::fprintf(stderr, "error: --case %lld is out of range: the sweep has %zu cases (0 to %zu)\n",
                 a.case_index, n, n - 1);
    return false;
  }
  return true;
}

// `sweep --list`.
void print_sweep_cases(const CommonArgs& c, const std::vector<Grid>& grids) {
  const std::size_t n = case_count(grids);
  std::printf("%zu cases", n);
  if (!c.sets.empty()) std::printf(" (each with --set %s first)", join(c.sets, " --set ").c_str());
  std::printf("\n");
  for (std::size_t k = 0; k < n; ++k)
    std::printf("case %zu: %s\n", k, join(case_overrides(grids, k), " ").c_str());
}

// Every case's scene (the --set overrides, then the case's grid values), parsed; false when one is bad (a
// bad grid value is bad input for the whole sweep, found before anything is written).
bool load_case_scenes(const CommonArgs& c, const std::vector<Grid>& grids, std::vector<SceneSpec>& specs) {
  const std::size_t n = case_count(grids);
  for (std::size_t k = 0; k < n; ++k) {
    std::vector<std::string> all = c.sets;
    for (std::string& o : case_overrides(grids, k)) all.push_back(std::move(o));
    std::optional<SceneSpec> s = load_scene(c.scene, all, "case " + std::to_string(k) + ": ");
    if (!s) return false;
    if (!memory_fits(*s, c, "case " + std::to_string(k) + ": ")) return false;
    specs.push_back(std::move(*s));
  }
  return true;
}

// Runs the cases here (all, or --case K's), skipping the complete ones; a stop request ends the sweep.
int run_sweep_cases(const SweepArgs& a, const fs::path& dir, const std::vector<Grid>& grids,
                    std::vector<SceneSpec>& specs, RunOptions& opt) {
  const std::size_t n = case_count(grids);
  int code = kExitOk;
  const std::size_t first = a.case_given ? static_cast<std::size_t>(a.case_index) : 0;
  const std::size_t last = a.case_given ? first + 1 : n;
  for (std::size_t k = first; k < last; ++k) {
    const fs::path cdir = dir / case_dir_name(k);
    if (fs::exists(cdir / "COMPLETE")) {
      std::printf("case %zu: complete, skipped (%s)\n", k, cdir.c_str());
      continue;
    }
    const std::string reason = run::pending_stop(protocol_options(opt));
    if (!reason.empty()) {
      std::fprintf(stderr, "sweep stopped (%s) before case %zu\n", reason.c_str(), k);
      code = kExitIncomplete;
      break;
    }
    std::printf("case %zu of %zu: %s\n", k, n, join(case_overrides(grids, k), " ").c_str());
    opt.case_index = k;
    const RunOutcome r = run_sweep_case(std::move(specs[k]), cdir, opt);
    if (code == kExitOk) code = r.exit_code;
    if (r.stop_requested) break;
  }
  return code;
}

bool all_cases_complete(const fs::path& dir, std::size_t n) {
  bool all_complete = true;
  for (std::size_t k = 0; k < n && all_complete; ++k)
    all_complete = fs::exists(dir / case_dir_name(k) / "COMPLETE");
  return all_complete;
}

int cmd_sweep(const SweepArgs& a) {
  const CommonArgs& c = a.common;
  std::vector<Grid> grids;
  if (!parse_grids(a.grid_texts, grids)) return kExitBadInput;
  const std::size_t n = case_count(grids);
  if (!check_sweep_options(a, n)) return kExitBadInput;
  if (a.list) {
    print_sweep_cases(c, grids);
    return kExitOk;
  }

  RunOptions opt;
  if (!make_run_options(c, opt)) return kExitBadInput;

  // Every case must parse before anything is written.
  std::optional<SceneSpec> base = load_scene(c.scene, c.sets);
  if (!base) return kExitBadInput;
  std::vector<SceneSpec> specs;
  if (!load_case_scenes(c, grids, specs)) return kExitBadInput;

  const fs::path dir = c.out.empty() ? fs::path(default_out_dir(*base)) : fs::path(c.out);
  if (!a.slurm.mode.empty()) return cmd_sweep_slurm(a, grids, *base, dir);
  fs::create_directories(dir);
  write_cases_json(dir, c.scene, c.sets, grids);

  const int code = run_sweep_cases(a, dir, grids, specs, opt);
  if (!a.case_given || all_cases_complete(dir, n)) write_sweep_csv(dir, grids);
  return code;
}

// CLI11 validators over the run protocol's parsers: a bad value is refused as CLI11 refuses any other (the
// option, the value and what is allowed; exit 2), before anything is read or written.
CLI::Validator protocol_validator(void (*parse)(const std::string&), const char* description) {
  return CLI::Validator(
      [parse](std::string& text) {
        try {
          parse(text);
        } catch (const InputError& e) {
          return std::string(e.what());
        }
        return std::string();
      },
      description);
}
const CLI::Validator& wall_time_option() {
  static const CLI::Validator v =
      protocol_validator([](const std::string& t) { (void)run::parse_wall_duration(t); }, "H:MM:SS");
  return v;
}
const CLI::Validator& cadence_option() {
  static const CLI::Validator v =
      protocol_validator([](const std::string& t) { (void)run::parse_checkpoint_cadence(t); }, "T");
  return v;
}
// Threads: 0 (all cores) to 4096, as SLURM_CPUS_PER_TASK is read.
const CLI::Validator kThreadCount = CLI::Range(0, 4096);

// Sizes: parse_byte_size's.
const CLI::Validator& byte_size_option() {
  static const CLI::Validator v =
      protocol_validator([](const std::string& t) { (void)parse_byte_size(t); }, "SIZE");
  return v;
}

// The scene and its overrides, the threads and the memory check (run, check, sweep).
void add_scene_options(CLI::App* sub, CommonArgs& a, bool required = true) {
  CLI::Option* o = sub->add_option("scene", a.scene, "scene file (TOML, see scenes/README.md)");
  if (required) o->required();
  sub->add_option(
         "--memory-limit", a.memory_limit,
         "the memory the run may use (8G, 512M; default: MemAvailable, or the cgroup's or Slurm's limit)")
      ->check(byte_size_option())
      ->type_name("SIZE");
  sub->add_flag("--ignore-memory-limit", a.ignore_memory_limit,
                "run even when the estimated peak memory exceeds the memory available");
  sub->add_option("--set", a.sets, "override KEY=VALUE (repeatable, applied in order)")
      ->allow_extra_args(false)
      ->type_name("KEY=VALUE");
  sub->add_option("--threads", a.threads, "worker threads (0: all cores)")->check(kThreadCount);
}

// Where a run writes and how it reports and stops (run, sweep).
void add_run_options(CLI::App* sub, CommonArgs& a, const char* out_help) {
  sub->add_option("--out", a.out, out_help)->type_name("DIR");
  sub->add_option("--status", a.status_file, "append JSON progress lines to FILE")->type_name("FILE");
  sub->add_option("--walltime", a.walltime, "stop cleanly after this wall time (H:MM:SS), result incomplete")
      ->check(wall_time_option())
      ->type_name("H:MM:SS");
  sub->add_flag("--quiet,-q", a.quiet, "no progress output");
}

CLI::App* add_run_command(CLI::App& app, CommonArgs& a) {
  CLI::App* run = app.add_subcommand("run",
                                     "run a scene; writes DIR/result.h5, DIR/summary.json and "
                                     "DIR/COMPLETE (or DIR/INCOMPLETE with the reason)");
  add_scene_options(run, a, false);
  add_run_options(run, a, "output directory (default: out/<scene name>; with --resume: the resumed DIR)");
  run->add_option(
         "--checkpoint-every", a.checkpoint_every,
         "write DIR/checkpoint.h5 every T of simulated time (\"5 ms\") or wall time (wall:30s, wall:10m, "
         "wall:2h, wall:H:MM:SS) or steps (steps:N); also at the start and when stopped")
      ->check(cadence_option())
      ->type_name("T");
  run->add_option("--resume", a.resume,
                  "continue the run from DIR/checkpoint.h5 (its scene; SCENE, if given, must match)")
      ->type_name("DIR");
  run->add_flag(
      "--overwrite", a.overwrite,
      "replace what an earlier run left in DIR (result, markers, checkpoint); without it such a DIR "
      "is refused");
  return run;
}

CLI::App* add_check_command(CLI::App& app, CommonArgs& a) {
  CLI::App* check = app.add_subcommand("check", "validate a scene and print its derived quantities");
  add_scene_options(check, a);
  return check;
}

// `sweep --slurm MODE` and the job arrays' settings (runtime/sweep/slurm.hpp).
void add_slurm_options(CLI::App* sweep, slurm::Options& so) {
  sweep
      ->add_option(
          "--slurm", so.mode,
          "run the sweep as Slurm job arrays: submit, script (write DIR/slurm/array.sbatch only), status, "
          "collect (sweep.csv)")
      ->type_name("MODE");
  sweep->add_option("--time", so.time, "--slurm: each task's time limit (default 2:00:00)")
      ->type_name("[D-]H:MM:SS");
  sweep->add_option("--cpus", so.cpus, "--slurm: cores and threads per case (default 4)")->type_name("N");
  sweep->add_option("--partition", so.partition, "--slurm: the partition (default: the cluster's)")
      ->type_name("P");
  sweep->add_option("--max-running", so.max_running, "--slurm: at most K tasks of an array at once")
      ->type_name("K");
  sweep
      ->add_option("--sbatch-arg", so.sbatch_args,
                   "--slurm: one more sbatch option, written as an #SBATCH line (repeatable; "
                   "--sbatch-arg=--account=NAME)")
      ->allow_extra_args(false)
      ->type_name("ARG");
  sweep
      ->add_option("--max-rounds", so.max_rounds,
                   "--slurm submit: submissions in all, follow-up resubmissions included (default 3)")
      ->type_name("N");
  sweep->add_option("--slurm-round", so.round, "set by the follow-up job")->group("");
}

CLI::App* add_measure_command(CLI::App& app, MeasureArgs& a) {
  CLI::App* m = app.add_subcommand(
      "measure",
      "evaluate a finished run's layer again under packing.* settings, without simulating (from "
      "DIR/result.h5 or DIR/layer.h5); writes DIR/measure/<name>.json and .h5, never the run's files");
  m->add_option("file", a.path, "DIR/result.h5 or DIR/layer.h5")->required();
  m->add_option("--set", a.sets, "packing.KEY=VALUE (repeatable; other keys are refused)")
      ->allow_extra_args(false)
      ->type_name("packing.KEY=VALUE");
  m->add_option("--snapshot", a.snapshot, "measure result.h5's /snapshots/<K> instead of the final state")
      ->type_name("K");
  m->add_option("--out", a.out, "the JSON file to write (the field goes beside it as .h5)")
      ->type_name("FILE");
  m->add_option("--threads", a.threads, "worker threads (0: all cores)")->check(kThreadCount);
  return m;
}

// *case_opt: the --case option (its count says whether it was given: any K, even out of range, is).
CLI::App* add_sweep_command(CLI::App& app, SweepArgs& a, CLI::Option** case_opt) {
  CLI::App* sweep = app.add_subcommand("sweep", "run the Cartesian product of --grid values (resumable)");
  add_scene_options(sweep, a.common);
  add_run_options(sweep, a.common, "sweep directory, cases in DIR/case_<k> (default: out/<scene name>)");
  sweep->add_option("--grid", a.grid_texts, "KEY=V1,V2,... (repeatable; the first varies slowest)")
      ->allow_extra_args(false)
      ->required()
      ->type_name("KEY=V1,V2,...");
  *case_opt = sweep->add_option("--case", a.case_index, "run only case K (0-based)")->type_name("K");
  sweep->add_flag("--list", a.list, "print the cases without running");
  sweep
      ->add_option(
          "--checkpoint-every", a.common.checkpoint_every,
          "write DIR/case_K/checkpoint.h5 every T (as for run; with --slurm default wall:10m); a case "
          "resumes from its checkpoint")
      ->check(cadence_option())
      ->type_name("T");
  add_slurm_options(sweep, a.slurm);
  return sweep;
}

}  // namespace

int main(int argc, char** argv) {
  // First thing: a SIGTERM that comes while the scene is parsed or the model built is a clean stop too (it is
  // looked at before the first step), not a kill without a checkpoint.
  install_stop_handlers();
  spreadsim::use_fixed_mmap_threshold();  // the resident set follows the live heap (memory_policy.hpp)
  CLI::App app{
      "spreadsim: DEM simulation of powder spreading for metal additive manufacturing.\n"
      "Exit codes: 0 success, 1 other error, 2 bad input, 3 numerical failure, 4 run incomplete "
      "(walltime or signal), 5 internal error (a bug)."};
  app.set_version_flag("--version", std::string("spreadsim ") + SPREADSIM_VERSION);
  app.require_subcommand(1);

  CommonArgs run_args, check_args;
  SweepArgs sweep_args;
  CLI::App* run = add_run_command(app, run_args);
  CLI::App* check = add_check_command(app, check_args);
  CLI::Option* case_opt = nullptr;
  CLI::App* sweep = add_sweep_command(app, sweep_args, &case_opt);
  MeasureArgs measure_args;
  CLI::App* measure = add_measure_command(app, measure_args);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);  // prints help, the version or the error
    return rc == 0 ? kExitOk : kExitBadInput;
  }
  sweep_args.case_given = case_opt->count() > 0;

  try {
    if (run->parsed()) return cmd_run(run_args);
    if (check->parsed()) return cmd_check(check_args);
    if (sweep->parsed()) return cmd_sweep(sweep_args);
    if (measure->parsed()) return cmd_measure(measure_args);
  } catch (const std::exception& e) {  // what no command caught: exit status by kind (runtime/errors.hpp)
    std::fprintf(stderr, "%s\n", error_line(e).c_str());
    return exit_code(error_kind(e));
  }
  return kExitOther;
}
