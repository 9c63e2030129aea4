#include "runtime/run/run_protocol.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <thread>
#include <vector>

#include "runtime/engine/system.hpp"
#include "runtime/errors.hpp"
#include "runtime/io/atomic_file.hpp"
#include "runtime/scene/units.hpp"

namespace fs = std::filesystem;

namespace spreadsim::run {

namespace {

double seconds_since(Clock::time_point t0, Clock::time_point t1) {
  return std::chrono::duration<double>(t1 - t0).count();
}

// A finite number >= 0 that is all of `piece` (strtod accepts a prefix).
bool parse_nonnegative(const std::string& piece, double* out) {
  if (piece.empty() || piece.find_first_of(" \t") != std::string::npos) return false;
  char* end = nullptr;
  const double v = std::strtod(piece.c_str(), &end);
  if (end != piece.c_str() + piece.size() || !std::isfinite(v) || v < 0) return false;
  *out = v;
  return true;
}

void remove_quietly(const fs::path& p) {
  std::error_code ec;
  fs::remove(p, ec);
}

}  // namespace

double parse_wall_duration(std::string_view text_view) {
  const std::string text(text_view);
  const std::string bad = "'" + text + "' is not a wall time: expected H:MM:SS, M:SS or S (seconds, >= 0)";
  std::vector<double> parts;
  std::size_t pos = 0;
  for (;;) {
    const std::size_t colon = text.find(':', pos);
    double v = 0.0;
    if (!parse_nonnegative(text.substr(pos, colon == std::string::npos ? std::string::npos : colon - pos),
                           &v))
      throw InputError(bad);
    parts.push_back(v);
    if (colon == std::string::npos) break;
    pos = colon + 1;
  }
  if (parts.size() > 3) throw InputError(bad);
  double s = 0;
  for (double p : parts) s = s * 60 + p;
  return s;
}

CheckpointCadence parse_checkpoint_cadence(std::string_view text_view) {
  const std::string text(text_view);
  const std::string bad = "'" + text +
                          "' is not a checkpoint interval: expected a simulated time (\"5 ms\"), wall:TIME "
                          "(wall:30s, wall:10m, wall:2h, wall:1:30:00) or steps:N, each > 0";
  CheckpointCadence c;
  if (text.rfind("steps:", 0) == 0) {
    const std::string n = text.substr(6);
    char* end = nullptr;
    const unsigned long long v = n.empty() || n[0] == '-' ? 0 : std::strtoull(n.c_str(), &end, 10);
    if (v == 0 || end != n.c_str() + n.size()) throw InputError(bad);
    c.steps = v;
    return c;
  }
  if (text.rfind("wall:", 0) == 0) {
    std::string w = text.substr(5);
    if (!w.empty() && (w.back() == 's' || w.back() == 'm' || w.back() == 'h')) {
      const double scale = w.back() == 'h' ? 3600.0 : w.back() == 'm' ? 60.0 : 1.0;
      w.pop_back();
      double v = 0.0;
      if (!parse_nonnegative(w, &v)) throw InputError(bad);
      c.wall_s = v * scale;
    } else {
      try {
        c.wall_s = parse_wall_duration(w);
      } catch (const InputError&) {
        throw InputError(bad);
      }
    }
    if (!(c.wall_s > 0)) throw InputError(bad);
    return c;
  }
  try {
    c.simulated_s = parse_quantity(text, dim::time);
  } catch (const std::exception&) {
    throw InputError(bad);
  }
  if (!(c.simulated_s > 0) || !std::isfinite(c.simulated_s)) throw InputError(bad);
  return c;
}

std::string pending_stop(const ProtocolOptions& opt) {
  if (opt.stop_requested) {
    std::string reason = opt.stop_requested();
    if (!reason.empty()) return reason;
  }
  if (opt.deadline && Clock::now() >= *opt.deadline) return "walltime";
  return "";
}

EtaEstimator make_eta_estimator(const Simulation& sim, int threads) {
  const SceneInfo& info = sim.info();
  const int n = threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const double prior = kAssumedParticleStepsPerSecondPerThread * n /
                       static_cast<double>(std::max<std::size_t>(info.particles, 1));
  return EtaEstimator(info.estimated_stage_time_s, info.dt_s, prior, sim.spec().stages.max_time_s);
}

ProtocolOutcome run_protocol(Simulation& sim, const ProtocolOptions& opt, const ProtocolObserver& observer) {
  ProtocolOutcome out;
  const bool checkpointing = !opt.checkpoint_path.empty();
  const CheckpointCadence& cad = opt.cadence;
  const double every_sim_s = cad.simulated_s > 0 ? cad.simulated_s : sim.spec().output.checkpoint_interval_s;
  // Only with a cadence do checkpoints come during the run (the final one of a stop comes regardless).
  const bool periodic = checkpointing && (every_sim_s > 0 || cad.wall_s > 0 || cad.steps > 0);
  double next_sim_s = sim.system().time_s() + every_sim_s;
  std::uint64_t next_step = sim.system().steps_done() + cad.steps;
  auto last_wall = Clock::now();
  // A periodic checkpoint that cannot be written is a warning: the run goes on (the previous file is
  // untouched) and the next interval tries again. A bug (std::logic_error) is not an I/O failure.
  auto checkpoint = [&] {
    bool written = false;
    try {
      sim.write_checkpoint(opt.checkpoint_path);
      written = true;
    } catch (const std::logic_error&) {
      throw;
    } catch (const std::exception& e) {
      ++out.checkpoints_failed;
      if (observer.checkpoint_failed) observer.checkpoint_failed(opt.checkpoint_path, e.what());
    }
    next_sim_s = sim.system().time_s() + every_sim_s;
    next_step = sim.system().steps_done() + cad.steps;
    last_wall = Clock::now();
    if (written) {
      ++out.checkpoints_written;
      if (observer.checkpoint_written) observer.checkpoint_written(opt.checkpoint_path);
    }
  };
  // A run killed before its first interval can resume too.
  if (checkpointing && opt.checkpoint_at_start) checkpoint();

  out.pile_announced = opt.pile_announced;
  auto announce_pile = [&] {
    if (out.pile_announced || !sim.pile_check().checked) return;
    out.pile_announced = true;
    if (observer.pile_checked) observer.pile_checked(sim.pile_check(), sim.status().pile_exhausted);
  };

  EtaEstimator eta = make_eta_estimator(sim, opt.threads);
  std::string stop_reason;
  auto last_progress = Clock::now() - std::chrono::hours(1);
  const auto callback = [&](const Progress& p) -> bool {
    if (periodic && !sim.done() &&
        ((every_sim_s > 0 && p.time_s >= next_sim_s) || (cad.steps > 0 && p.steps >= next_step) ||
         (cad.wall_s > 0 && seconds_since(last_wall, Clock::now()) >= cad.wall_s)))
      checkpoint();
    // A stop at the very end is no stop.
    auto go_on = [&] {
      if (sim.done()) return true;
      stop_reason = pending_stop(opt);
      return stop_reason.empty();
    };
    // With checkpoints the callback comes every 50 steps; progress reports keep their own pace.
    const auto now = Clock::now();
    if (periodic && !sim.done() && seconds_since(last_progress, now) < opt.progress_interval_s)
      return go_on();
    last_progress = now;
    ProgressReport r;
    r.progress = p;
    r.wall_s = seconds_since(opt.wall_origin, now);
    r.eta = eta.update({p.stage, p.time_s, p.stage_start_time_s, p.steps, p.stage_fraction, r.wall_s});
    r.progress.eta_s = r.eta.eta_s;
    r.progress.eta_uncertain = r.eta.uncertain;
    const bool keep_going = !observer.progress || observer.progress(r);
    announce_pile();
    if (!keep_going && !sim.done()) {
      stop_reason = "stopped";
      return false;
    }
    return go_on();
  };

  stop_reason = pending_stop(opt);  // a stop may have come while the model was built
  if (stop_reason.empty() && !sim.done()) {
    try {
      sim.run(callback, periodic ? 0.0 : opt.progress_interval_s);
    } catch (const NumericalFailure& e) {
      out.end = RunEnd::NumericalFailure;
      out.failure = e.what();
      sim.mark_stopped("numerical failure: " + out.failure);
      announce_pile();
      return out;
    }
  }
  announce_pile();  // (a check made after the last progress report)
  if (stop_reason.empty() && sim.done()) return out;
  out.end = RunEnd::Stopped;
  out.stop_reason = stop_reason.empty() ? "stopped" : stop_reason;
  sim.mark_stopped(out.stop_reason);
  if (checkpointing) {
    try {
      sim.write_checkpoint(opt.checkpoint_path);
      out.final_checkpoint_written = true;
      ++out.checkpoints_written;
      if (observer.checkpoint_written) observer.checkpoint_written(opt.checkpoint_path);
    } catch (const std::exception& e) {
      out.checkpoint_error = e.what();
    }
  }
  return out;
}

namespace {

// The status file's lines (--status FILE), appended; a line that cannot be written (a full disk) is warned
// about once and the lines stop there: the run goes on.
class StatusLines {
 public:
  StatusLines(const std::string& path, const std::function<void(const std::string&)>& warn) : warn_(warn) {
    if (!path.empty()) file_.emplace(path);  // cannot be opened: an error before the run starts
  }
  explicit operator bool() const { return file_.has_value() && !failed_; }
  void append(const std::string& line) {
    if (!*this) return;
    try {
      file_->append(line);
    } catch (const std::exception& e) {
      failed_ = true;
      if (warn_) warn_(std::string(e.what()) + "; no more status lines");
    }
  }

 private:
  std::optional<AppendFile> file_;
  bool failed_ = false;
  std::function<void(const std::string&)> warn_;
};

// A --status "progress" line: {"event":"progress", "case" (a sweep's), the stage, time, ETA, rate...}.
void write_progress_status_line(StatusLines& status, const ProgressReport& r,
                                const std::optional<std::size_t>& case_index) {
  const Progress& p = r.progress;
  JsonObject line;
  line.set("event", "progress");
  if (case_index) line.set("case", *case_index);
  line.set("stage", stage_name(p.stage));
  line.set("time_s", p.time_s);
  line.set("steps", p.steps);
  line.set("fraction", p.overall_fraction);
  line.set("stage_fraction", p.stage_fraction);
  line.set("eta_s", r.eta.eta_s);
  line.set("eta_uncertain", r.eta.uncertain);
  line.set("eta_note", r.eta.note);
  line.set("stage_eta_s", r.eta.stage_eta_s);
  line.set("particle_steps_per_s", p.particle_steps_per_s);
  line.set("recent_particle_steps_per_s", p.recent_particle_steps_per_s);
  line.set("particles", p.particles);
  line.set("asleep", p.asleep);
  line.set("kinetic_energy_j", p.kinetic_energy_j);
  line.set("wall_s", r.wall_s);
  status.append(line.str(false) + "\n");
}

// A --status "pile_check" line, once: the free pile when the tool's contact line passed the window's end
// (the summary's pile_* keys, as they will be).
void write_pile_status_line(StatusLines& status, const PileCheck& pile, bool exhausted,
                            const std::optional<std::size_t>& case_index) {
  JsonObject line;
  line.set("event", "pile_check");
  if (case_index) line.set("case", *case_index);
  line.set("pile_check_time_s", pile.time_s);
  line.set("pile_contact_x_m", pile.contact_x_m);
  line.set("pile_particles", pile.particles);
  line.set("pile_solid_volume_m3", pile.solid_volume_m3);
  line.set("pile_needed_volume_m3", pile.needed_volume_m3);
  line.set("pile_exhausted", exhausted);
  status.append(line.str(false) + "\n");
}

// The --status "finished" line: {"event":"finished", ...the summary's values, copied as read: integers
// exact, doubles round-trip}.
void write_finished_status_line(StatusLines& status, const std::optional<std::size_t>& case_index, int code,
                                const std::string& dir, bool have_summary, const Json& summary) {
  Json line = Json::object();
  line["event"] = "finished";
  if (case_index) line["case"] = *case_index;
  line["exit_code"] = code;
  line["result_dir"] = dir;
  if (!have_summary) line["complete"] = false;
  if (summary.is_object()) line.update(summary);
  status.append(json_dump(line) + "\n");
}

// DIR/COMPLETE when the run is complete and its result written, else DIR/INCOMPLETE with the reason.
void write_end_marker(const fs::path& complete_marker, const fs::path& incomplete_marker, bool complete,
                      bool written, const RunStatus& st) {
  if (complete) {
    write_file_atomic(complete_marker.string(), "complete\n");
    remove_quietly(incomplete_marker);
  } else {
    const std::string reason = !written                 ? "result not written"
                               : st.stop_reason.empty() ? "incomplete"
                                                        : st.stop_reason;
    write_file_atomic(incomplete_marker.string(), reason + "\n");
  }
}

}  // namespace

DirectoryRunOutcome run_into_directory(Simulation& sim, const std::string& dir, DirectoryRunOptions opt,
                                       const DirectoryRunObserver& observer) {
  // The input is good: from here on DIR exists. INCOMPLETE stays until the run has finished and its result is
  // written, so a killed process never leaves a stale COMPLETE.
  fs::create_directories(dir);
  const fs::path complete_marker = fs::path(dir) / "COMPLETE";
  const fs::path incomplete_marker = fs::path(dir) / "INCOMPLETE";
  remove_quietly(complete_marker);
  write_file_atomic(incomplete_marker.string(), "running\n");

  StatusLines status(opt.status_file, observer.warning);

  // Checkpoints: DIR/checkpoint.h5, replaced atomically, so a killed run always leaves a readable one. A
  // stopped run always writes one; with a cadence (or the scene's interval) also one at the start.
  const std::string checkpoint_path = checkpoint_path_in(dir);
  ProtocolOptions& po = opt.protocol;
  po.checkpoint_path = checkpoint_path;
  po.checkpoint_at_start = (po.cadence.any() || sim.spec().output.checkpoint_interval_s > 0) && !opt.resumed;

  ProtocolObserver proto_observer;
  proto_observer.checkpoint_written = observer.checkpoint_written;
  proto_observer.checkpoint_failed = observer.checkpoint_failed;
  proto_observer.pile_checked = [&](const PileCheck& pile, bool exhausted) {
    if (status) write_pile_status_line(status, pile, exhausted, opt.case_index);
    if (observer.pile_checked) observer.pile_checked(pile, exhausted);
  };
  proto_observer.progress = [&](const ProgressReport& r) {
    if (observer.progress) observer.progress(r);
    if (status) write_progress_status_line(status, r, opt.case_index);
    return true;
  };

  const ProtocolOutcome run = run_protocol(sim, po, proto_observer);

  int code = kExitOk;
  if (run.end == RunEnd::NumericalFailure) {
    if (observer.numerical_failure) observer.numerical_failure(run.failure);
    code = kExitNumerical;
  } else if (run.end == RunEnd::Stopped) {
    if (observer.stopped) observer.stopped(run, sim.system().time_s(), checkpoint_path);
  }

  const RunStatus& st = sim.status();
  DirectoryRunOutcome out;
  out.stop_requested = run.end == RunEnd::Stopped;
  out.error = run.failure;
  bool written = true;
  std::string write_error;
  try {
    sim.write_result(dir);
    out.complete = code == kExitOk && st.complete;
    write_end_marker(complete_marker, incomplete_marker, out.complete, true, st);
  } catch (const std::logic_error&) {
    throw;  // a bug, not a full disk
  } catch (const std::exception& e) {
    written = false;
    out.complete = false;
    write_error = e.what();
  }
  if (!written) {
    // The last checkpoint stays as it was (a new one replaces it only once written whole): --resume runs
    // from it to the end again and writes the result. (A checkpoint of the finished state is not written
    // here: a finished run's checkpoint does not restore to its saved state hash, 2026-12-25.)
    std::string kept;
    std::error_code ec;
    if (fs::is_regular_file(checkpoint_path, ec))
      kept = "the last checkpoint " + checkpoint_path +
             " is kept: free space and run `spreadsim run --resume " + dir + "` to finish";
    if (observer.result_not_written) observer.result_not_written(write_error, kept);
    try {
      write_end_marker(complete_marker, incomplete_marker, false, false, st);
    } catch (const std::exception&) {  // DIR/INCOMPLETE still says "running": also not complete
    }
  }
  if (code == kExitOk) code = !written ? kExitOther : out.complete ? kExitOk : kExitIncomplete;
  out.exit_code = code;

  Json summary = Json::object();
  bool have_summary = false;
  if (written) {
    try {
      summary = read_json_file((fs::path(dir) / "summary.json").string());
      have_summary = true;
      if (observer.result_written) observer.result_written(summary);
    } catch (const std::exception& e) {
      if (observer.warning) observer.warning(e.what());
    }
  }
  if (status) write_finished_status_line(status, opt.case_index, code, dir, have_summary, summary);
  return out;
}

namespace {

// The files a run into DIR writes (the CLI's and the C API's), in the order run_outputs_in names them.
const char* const kRunOutputs[] = {"COMPLETE", "INCOMPLETE",   "FAILED",         "result.h5",
                                   "layer.h5", "summary.json", "particles.xdmf", "checkpoint.h5"};

}  // namespace

std::string run_outputs_in(const std::string& dir) {
  std::error_code ec;
  auto has = [&](const char* name) { return fs::exists(fs::path(dir) / name, ec); };
  std::vector<std::string> parts;
  if (has("COMPLETE")) {
    parts.push_back("a complete result (COMPLETE" + std::string(has("result.h5") ? ", result.h5" : "") + ")");
  } else if (has("INCOMPLETE")) {
    std::string reason;
    if (std::ifstream in(fs::path(dir) / "INCOMPLETE"); in) std::getline(in, reason);
    const std::string why = reason == "running" ? "killed or still running" : reason;
    parts.push_back("an incomplete result (INCOMPLETE: " + why + (has("result.h5") ? ", result.h5" : "") +
                    ")");
  } else if (has("result.h5")) {
    parts.push_back("a result (result.h5)");
  }
  if (has("FAILED")) parts.push_back("a failed run (FAILED)");
  if (has("checkpoint.h5")) parts.push_back("a checkpoint (checkpoint.h5)");
  std::string out;
  for (std::size_t k = 0; k < parts.size(); ++k) out += (k ? " and " : "") + parts[k];
  return out;
}

void claim_output_directory(const std::string& dir, bool overwrite) {
  const std::string held = run_outputs_in(dir);
  if (held.empty()) return;
  if (!overwrite)
    throw InputError(dir + " holds " + held + ": continue that run with `spreadsim run --resume " + dir +
                     "`, replace it with --overwrite, or give another --out");
  for (const char* name : kRunOutputs) {
    std::error_code ec;
    fs::remove(fs::path(dir) / name, ec);
    if (ec)
      throw std::runtime_error("--overwrite: cannot remove " + (fs::path(dir) / name).string() + ": " +
                               ec.message());
  }
}

std::string checkpoint_path_in(const std::string& dir) { return (fs::path(dir) / "checkpoint.h5").string(); }

std::string last_attempt(const std::string& dir) {
  std::string last;
  if (std::ifstream in(fs::path(dir) / "INCOMPLETE"); in) std::getline(in, last);
  return last == "running" ? "killed, no clean stop" : last;
}

std::string futile_retry_kind(int exit_code) {
  switch (exit_code) {
    case kExitBadInput:
      return "bad input";
    case kExitNumerical:
      return "numerical failure";
    case kExitInternal:
      return "internal error";
    default:
      return "";
  }
}

void write_failed_marker(const std::string& dir, const std::string& kind, const std::string& error,
                         const std::string& note) {
  std::string why = kind + ": " + error.substr(0, error.find('\n'));
  if (!note.empty()) why += " " + note;
  fs::create_directories(dir);
  write_file_atomic((fs::path(dir) / "FAILED").string(), why + "\n");
}

}  // namespace spreadsim::run
