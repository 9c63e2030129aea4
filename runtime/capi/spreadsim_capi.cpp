// The C API (spreadsim.h) over spreadsim::Simulation. Every entry point runs its body inside `guarded`, which
// turns each exception into a status and a message, so nothing is thrown across the C boundary.
//
// Handles are tokens, not addresses: a process-wide, mutex-protected table maps each live token to its state.
// Tokens come from a counter and are never reused, so a destroyed (or invented) handle is always detected and
// never dereferenced. The table is the library's only global besides the thread-local error text.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <memory>
#include <mutex>
#include <new>
#include <numeric>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "runtime/analysis/packing.hpp"
#include "runtime/capi/spreadsim.h"
#include "runtime/engine/system.hpp"
#include "runtime/errors.hpp"
#include "runtime/run/measure.hpp"
#include "runtime/run/run_protocol.hpp"
#include "runtime/run/simulation.hpp"
#include "runtime/scene/scene_parser.hpp"

// The header's version is the project's version (SPREADSIM_VERSION comes from the build).
static_assert(std::string_view(SPREADSIM_VERSION) == SPREADSIM_VERSION_STRING,
              "spreadsim.h version macros disagree with the project version in CMakeLists.txt");

namespace {

using spreadsim::Simulation;

// Thrown inside an entry point to leave with a given status.
struct ApiError {
  spreadsim_status status;
  std::string message;
};

struct Handle {
  std::string scene_text;
  std::string source_name;
  std::vector<std::string> overrides;
  int threads = 0;
  std::unique_ptr<Simulation> sim;
  bool failed = false;  // a numerical failure: readable, not advanceable
  std::string last_error;

  spreadsim_progress_fn progress_fn = nullptr;
  void* progress_user = nullptr;
  double progress_interval_s = 1.0;
  spreadsim_status_fn status_fn = nullptr;
  void* status_user = nullptr;

  // The run protocol's settings for spreadsim_run (runtime/run/run_protocol.hpp).
  double walltime_s = 0.0;      // 0: none
  std::string checkpoint_path;  // "": no checkpoints
  spreadsim::run::CheckpointCadence checkpoint_every;
  bool from_checkpoint = false;  // made by spreadsim_create_from_checkpoint: no scene text to rebuild from
  bool pile_announced = false;   // SPREADSIM_EVENT_PILE_CHECK was sent (once a handle)

  // Caches of derived data, valid while `version` is unchanged (bumped by every mutation).
  std::uint64_t version = 0;
  std::vector<std::size_t> order;  // rows in ascending id order
  std::uint64_t order_version = std::numeric_limits<std::uint64_t>::max();
  std::optional<spreadsim::PackingField> packing;
  std::uint64_t packing_version = std::numeric_limits<std::uint64_t>::max();

  bool started() const { return sim->system().steps_done() > 0; }
};

struct Registry {
  std::mutex mutex;
  std::unordered_map<std::uintptr_t, std::shared_ptr<Handle>> live;
  std::uintptr_t next_serial = 1;
};

// Never destroyed, so a call during static destruction still finds a valid table.
Registry& registry() {
  static Registry* r = new Registry;
  return *r;
}

// Tokens are serial * 16 + 8: never NULL, never reused; they only key the table.
std::uintptr_t token_of(const spreadsim_sim* sim) { return reinterpret_cast<std::uintptr_t>(sim); }

spreadsim_sim* register_handle(std::shared_ptr<Handle> h) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  const std::uintptr_t token = r.next_serial++ * 16 + 8;
  r.live.emplace(token, std::move(h));
  return reinterpret_cast<spreadsim_sim*>(token);
}

std::shared_ptr<Handle> lookup(const spreadsim_sim* sim) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  auto it = r.live.find(token_of(sim));
  return it == r.live.end() ? nullptr : it->second;
}

thread_local std::string t_last_error;

spreadsim_status record(Handle* h, spreadsim_status s, const char* fn, const std::string& what) noexcept {
  try {
    std::string msg = std::string(fn) + ": " + what;
    if (h) h->last_error = msg;
    t_last_error = std::move(msg);
  } catch (...) {
    // Out of memory while composing the message: keep the status, drop the text.
  }
  return s;
}

spreadsim_status status_of(spreadsim::ErrorKind k) noexcept {
  switch (k) {
    case spreadsim::ErrorKind::Input:
      return SPREADSIM_ERR_BAD_INPUT;
    case spreadsim::ErrorKind::Numerical:
      return SPREADSIM_ERR_NUMERICAL;
    case spreadsim::ErrorKind::Internal:
    case spreadsim::ErrorKind::Other:
      break;
  }
  return SPREADSIM_ERR_INTERNAL;
}

template <class F>
spreadsim_status guarded(const char* fn, Handle* h, F&& body) noexcept {
  try {
    const spreadsim_status s = body();
    if (s == SPREADSIM_OK) {
      t_last_error.clear();
      if (h) h->last_error.clear();
    }
    return s;
  } catch (const ApiError& e) {
    return record(h, e.status, fn, e.message);
  } catch (const std::bad_alloc&) {
    return record(h, SPREADSIM_ERR_INTERNAL, fn, "out of memory");
  } catch (const std::exception& e) {  // runtime/errors.hpp: input, numerical, internal (a bug: says so)
    return record(h, status_of(spreadsim::error_kind(e)), fn, spreadsim::error_message(e));
  } catch (...) {
    return record(h, SPREADSIM_ERR_INTERNAL, fn, "unknown exception");
  }
}

// Runs `body(Handle&)` for a live handle; NULL and stale handles are refused before anything is touched.
template <class F>
spreadsim_status with_handle(const char* fn, const spreadsim_sim* sim, F&& body) noexcept {
  if (!sim) return record(nullptr, SPREADSIM_ERR_NULL, fn, "the handle is NULL");
  std::shared_ptr<Handle> h;
  try {
    h = lookup(sim);
  } catch (...) {
    return record(nullptr, SPREADSIM_ERR_INTERNAL, fn, "handle table lookup failed");
  }
  if (!h)
    return record(nullptr, SPREADSIM_ERR_INVALID_HANDLE, fn,
                  "the handle is not live (destroyed or never created)");
  return guarded(fn, h.get(), [&] { return body(*h); });
}

void need(const void* p, const char* name) {
  if (!p) throw ApiError{SPREADSIM_ERR_NULL, std::string("argument '") + name + "' is NULL"};
}

const char* stage_text(spreadsim::Stage s) { return spreadsim::stage_name(s); }

spreadsim_stage to_c(spreadsim::Stage s) {
  using spreadsim::Stage;
  switch (s) {
    case Stage::Fill:
      return SPREADSIM_STAGE_FILL;
    case Stage::Settle:
      return SPREADSIM_STAGE_SETTLE;
    case Stage::Piston:
      return SPREADSIM_STAGE_PISTON;
    case Stage::Spread:
      return SPREADSIM_STAGE_SPREAD;
    case Stage::FinalSettle:
      return SPREADSIM_STAGE_FINAL_SETTLE;
    case Stage::FixedSteps:
      return SPREADSIM_STAGE_FIXED_STEPS;
    case Stage::Done:
      return SPREADSIM_STAGE_DONE;
  }
  return SPREADSIM_STAGE_DONE;
}

std::vector<std::string> collect_overrides(const char* const* overrides, std::size_t count) {
  if (count > 0) need(overrides, "overrides");
  std::vector<std::string> out;
  out.reserve(count);
  for (std::size_t i = 0; i < count; ++i) {
    if (!overrides[i]) throw ApiError{SPREADSIM_ERR_NULL, "overrides[" + std::to_string(i) + "] is NULL"};
    out.emplace_back(overrides[i]);
  }
  return out;
}

void check_threads(int threads) {
  if (threads < 0)
    throw ApiError{SPREADSIM_ERR_BAD_INPUT,
                   "threads = " + std::to_string(threads) + " (allowed: >= 0, 0 = all cores)"};
}

std::unique_ptr<Simulation> build(const Handle& h, const std::vector<std::string>& overrides, int threads) {
  spreadsim::SceneSpec spec = spreadsim::parse_scene_string(h.scene_text, h.source_name, overrides);
  return std::make_unique<Simulation>(std::move(spec), threads);
}

spreadsim_status create(const std::string& text, const std::string& name, const char* const* overrides,
                        std::size_t override_count, int threads, spreadsim_sim** out) {
  auto h = std::make_shared<Handle>();
  h->scene_text = text;
  h->source_name = name;
  h->overrides = collect_overrides(overrides, override_count);
  check_threads(threads);
  h->threads = threads;
  h->sim = build(*h, h->overrides, threads);
  *out = register_handle(std::move(h));
  return SPREADSIM_OK;
}

void require_configurable(const Handle& h) {
  if (h.from_checkpoint)
    throw ApiError{SPREADSIM_ERR_STATE,
                   "the simulation comes from a checkpoint: its scene, overrides and state are fixed"};
  if (h.started())
    throw ApiError{SPREADSIM_ERR_STATE,
                   "the run has started (" + std::to_string(h.sim->system().steps_done()) +
                       " steps): overrides and threads can only change before the first step"};
}

void require_advanceable(const Handle& h) {
  if (h.failed)
    throw ApiError{SPREADSIM_ERR_STATE, "the run stopped on a numerical failure (" +
                                            h.sim->status().stop_reason +
                                            "); it can be read and written but not advanced"};
}

// Runs a mutation of the state; a numerical failure marks the handle failed and the run as stopped.
template <class F>
void mutate(Handle& h, F&& f) {
  ++h.version;
  try {
    f();
  } catch (const spreadsim::NumericalFailure& e) {
    h.failed = true;
    h.sim->mark_stopped(std::string("numerical failure: ") + e.what());
    throw;
  }
  ++h.version;
}

const std::vector<std::size_t>& id_order(Handle& h) {
  if (h.order_version != h.version) {
    const auto& ids = h.sim->system().particles().id;
    h.order.resize(ids.size());
    std::iota(h.order.begin(), h.order.end(), std::size_t{0});
    std::sort(h.order.begin(), h.order.end(), [&](std::size_t a, std::size_t b) { return ids[a] < ids[b]; });
    h.order_version = h.version;
  }
  return h.order;
}

const spreadsim::PackingField& packing(Handle& h) {
  if (!h.packing || h.packing_version != h.version) {
    h.packing = h.sim->evaluate_packing();
    h.packing_version = h.version;
  }
  return *h.packing;
}

// Checks a caller buffer of `capacity` elements against `required`; reports `required` through `needed`.
void check_capacity(const void* buffer, std::size_t capacity, std::size_t required, std::size_t* needed) {
  if (needed) *needed = required;
  if (required == 0) return;
  // (NULL, 0) is a size query: it reports BUFFER_TOO_SMALL with `needed` set.
  if (capacity < required)
    throw ApiError{SPREADSIM_ERR_BUFFER_TOO_SMALL,
                   "capacity " + std::to_string(capacity) + " < needed " + std::to_string(required)};
  need(buffer, "buffer");
}

void copy_string(const std::string& s, char* buffer, std::size_t capacity, std::size_t* needed) {
  check_capacity(buffer, capacity, s.size() + 1, needed);
  std::memcpy(buffer, s.c_str(), s.size() + 1);
}

template <class Get>
spreadsim_status copy_vec3(const char* fn, const spreadsim_sim* sim, double* out, std::size_t capacity,
                           std::size_t* needed, Get get) {
  return with_handle(fn, sim, [&](Handle& h) {
    const std::vector<spreadsim::Vec3>& v = get(h.sim->system().particles());
    check_capacity(out, capacity, 3 * v.size(), needed);
    const auto& order = id_order(h);
    for (std::size_t k = 0; k < order.size(); ++k) {
      const spreadsim::Vec3& x = v[order[k]];
      out[3 * k + 0] = x.x;
      out[3 * k + 1] = x.y;
      out[3 * k + 2] = x.z;
    }
    return SPREADSIM_OK;
  });
}

spreadsim_progress to_c(const spreadsim::Progress& p, double stage_eta_s, const std::string& eta_note) {
  spreadsim_progress c{};
  c.stage = to_c(p.stage);
  c.stage_name = stage_text(p.stage);
  c.time_s = p.time_s;
  c.steps = p.steps;
  c.stage_fraction = p.stage_fraction;
  c.overall_fraction = p.overall_fraction;
  c.particle_steps_per_s = p.particle_steps_per_s;
  c.eta_s = p.eta_s;
  c.particles = p.particles;
  c.kinetic_energy_j = p.kinetic_energy_j;
  c.stage_eta_s = stage_eta_s;
  c.eta_uncertain = p.eta_uncertain ? 1 : 0;
  c.eta_note = eta_note.c_str();
  c.recent_particle_steps_per_s = p.recent_particle_steps_per_s;
  return c;
}

// The state now, for the events outside a progress report (no rates, no estimate).
spreadsim::Progress progress_now(const Simulation& sim) {
  spreadsim::Progress p;
  p.stage = sim.stage();
  p.time_s = sim.system().time_s();
  p.steps = sim.system().steps_done();
  p.particles = sim.system().particles().size();
  p.kinetic_energy_j = sim.system().kinetic_energy_j();
  p.overall_fraction =
      std::min(1.0, p.time_s / std::max(sim.info().estimated_simulated_time_s, sim.info().dt_s));
  p.eta_uncertain = !sim.done();
  return p;
}

const spreadsim::ToolSeries* series_of(const Simulation& sim, const std::string& name) {
  for (const auto& s : sim.tool_series())
    if (s.name == name) return &s;
  return nullptr;
}

const spreadsim::ToolSpec& tool_at(const Handle& h, std::size_t index) {
  const auto& tools = h.sim->spec().tools;
  if (index >= tools.size())
    throw ApiError{SPREADSIM_ERR_BAD_INPUT, "tool index " + std::to_string(index) +
                                                " out of range (the scene has " +
                                                std::to_string(tools.size()) + " tools)"};
  return tools[index];
}

}  // namespace

extern "C" {

const char* spreadsim_version(void) { return SPREADSIM_VERSION_STRING; }

int spreadsim_version_number(void) { return SPREADSIM_VERSION_NUMBER; }

const char* spreadsim_status_name(spreadsim_status status) {
  switch (status) {
    case SPREADSIM_OK:
      return "SPREADSIM_OK";
    case SPREADSIM_ERR_NULL:
      return "SPREADSIM_ERR_NULL";
    case SPREADSIM_ERR_INVALID_HANDLE:
      return "SPREADSIM_ERR_INVALID_HANDLE";
    case SPREADSIM_ERR_BAD_INPUT:
      return "SPREADSIM_ERR_BAD_INPUT";
    case SPREADSIM_ERR_NUMERICAL:
      return "SPREADSIM_ERR_NUMERICAL";
    case SPREADSIM_ERR_BUFFER_TOO_SMALL:
      return "SPREADSIM_ERR_BUFFER_TOO_SMALL";
    case SPREADSIM_ERR_STATE:
      return "SPREADSIM_ERR_STATE";
    case SPREADSIM_ERR_INTERNAL:
      return "SPREADSIM_ERR_INTERNAL";
  }
  return "SPREADSIM_(unknown status)";
}

const char* spreadsim_last_error(void) { return t_last_error.c_str(); }

const char* spreadsim_sim_last_error(const spreadsim_sim* sim) {
  if (!sim) return "spreadsim_sim_last_error: the handle is NULL";
  try {
    std::shared_ptr<Handle> h = lookup(sim);
    // The text lives in the handle, which the caller keeps alive until its next call on it.
    return h ? h->last_error.c_str()
             : "spreadsim_sim_last_error: the handle is not live (destroyed or never created)";
  } catch (...) {
    return "spreadsim_sim_last_error: handle table lookup failed";
  }
}

spreadsim_status spreadsim_create_from_file(const char* path, const char* const* overrides,
                                            size_t override_count, int threads, spreadsim_sim** out) {
  return guarded("spreadsim_create_from_file", nullptr, [&] {
    need(out, "out");
    *out = nullptr;
    need(path, "path");
    std::ifstream in(path, std::ios::binary);
    if (!in)
      throw ApiError{SPREADSIM_ERR_BAD_INPUT, std::string(path) + ": error: cannot open the scene file"};
    std::ostringstream ss;
    ss << in.rdbuf();
    return create(ss.str(), path, overrides, override_count, threads, out);
  });
}

spreadsim_status spreadsim_create_from_string(const char* scene_text, const char* source_name,
                                              const char* const* overrides, size_t override_count,
                                              int threads, spreadsim_sim** out) {
  return guarded("spreadsim_create_from_string", nullptr, [&] {
    need(out, "out");
    *out = nullptr;
    need(scene_text, "scene_text");
    return create(scene_text, source_name ? source_name : "<string>", overrides, override_count, threads,
                  out);
  });
}

spreadsim_status spreadsim_destroy(spreadsim_sim* sim) {
  const char* fn = "spreadsim_destroy";
  if (!sim) return record(nullptr, SPREADSIM_ERR_NULL, fn, "the handle is NULL");
  return guarded(fn, nullptr, [&] {
    std::shared_ptr<Handle> h;
    {
      Registry& r = registry();
      std::lock_guard<std::mutex> lock(r.mutex);
      auto it = r.live.find(token_of(sim));
      if (it == r.live.end())
        throw ApiError{SPREADSIM_ERR_INVALID_HANDLE, "the handle is not live (destroyed or never created)"};
      h = std::move(it->second);
      r.live.erase(it);
    }
    h.reset();  // the simulation is freed here, outside the lock
    return SPREADSIM_OK;
  });
}

spreadsim_status spreadsim_set_override(spreadsim_sim* sim, const char* key_equals_value) {
  return with_handle("spreadsim_set_override", sim, [&](Handle& h) {
    need(key_equals_value, "key_equals_value");
    require_configurable(h);
    std::vector<std::string> next = h.overrides;
    next.emplace_back(key_equals_value);
    // the handle is untouched until this works
    std::unique_ptr<Simulation> rebuilt = build(h, next, h.threads);
    h.overrides = std::move(next);
    h.sim = std::move(rebuilt);
    h.failed = false;
    ++h.version;
    return SPREADSIM_OK;
  });
}

spreadsim_status spreadsim_set_threads(spreadsim_sim* sim, int threads) {
  return with_handle("spreadsim_set_threads", sim, [&](Handle& h) {
    check_threads(threads);
    require_configurable(h);
    if (threads == h.threads) return SPREADSIM_OK;
    std::unique_ptr<Simulation> rebuilt = build(h, h.overrides, threads);
    h.threads = threads;
    h.sim = std::move(rebuilt);
    ++h.version;
    return SPREADSIM_OK;
  });
}

spreadsim_status spreadsim_set_progress_callback(spreadsim_sim* sim, spreadsim_progress_fn fn, void* user,
                                                 double interval_s) {
  return with_handle("spreadsim_set_progress_callback", sim, [&](Handle& h) {
    if (!(interval_s >= 0.0) || !std::isfinite(interval_s))
      throw ApiError{SPREADSIM_ERR_BAD_INPUT, "interval_s must be finite and >= 0"};
    h.progress_fn = fn;
    h.progress_user = fn ? user : nullptr;
    h.progress_interval_s = interval_s;
    return SPREADSIM_OK;
  });
}

spreadsim_status spreadsim_set_status_callback(spreadsim_sim* sim, spreadsim_status_fn fn, void* user) {
  return with_handle("spreadsim_set_status_callback", sim, [&](Handle& h) {
    h.status_fn = fn;
    h.status_user = fn ? user : nullptr;
    return SPREADSIM_OK;
  });
}

spreadsim_status spreadsim_set_walltime(spreadsim_sim* sim, double seconds) {
  return with_handle("spreadsim_set_walltime", sim, [&](Handle& h) {
    if (!(seconds >= 0.0) || !std::isfinite(seconds))
      throw ApiError{SPREADSIM_ERR_BAD_INPUT,
                     "seconds = " + std::to_string(seconds) + " (allowed: finite and >= 0, 0 = no walltime)"};
    h.walltime_s = seconds;
    return SPREADSIM_OK;
  });
}

spreadsim_status spreadsim_set_checkpointing(spreadsim_sim* sim, const char* path, uint64_t every_steps,
                                             double every_sim_s, double every_wall_s) {
  return with_handle("spreadsim_set_checkpointing", sim, [&](Handle& h) {
    for (const auto& [name, v] :
         {std::pair{"every_sim_s", every_sim_s}, std::pair{"every_wall_s", every_wall_s}})
      if (!(v >= 0.0) || !std::isfinite(v))
        throw ApiError{SPREADSIM_ERR_BAD_INPUT, std::string(name) + " = " + std::to_string(v) +
                                                    " (allowed: finite and >= 0, 0 = not by this measure)"};
    if (path && *path == '\0')
      throw ApiError{SPREADSIM_ERR_BAD_INPUT, "path is empty (NULL turns checkpoints off)"};
    h.checkpoint_path = path ? path : "";
    h.checkpoint_every = {path ? every_steps : 0, path ? every_sim_s : 0.0, path ? every_wall_s : 0.0};
    return SPREADSIM_OK;
  });
}

spreadsim_status spreadsim_run(spreadsim_sim* sim) {
  return with_handle("spreadsim_run", sim, [&](Handle& h) {
    require_advanceable(h);
    if (h.sim->done()) return SPREADSIM_OK;
    namespace run = spreadsim::run;
    run::ProtocolOptions opt;
    opt.wall_origin = run::Clock::now();
    if (h.walltime_s > 0)
      opt.deadline = opt.wall_origin + std::chrono::duration_cast<run::Clock::duration>(
                                           std::chrono::duration<double>(h.walltime_s));
    opt.checkpoint_path = h.checkpoint_path;
    opt.cadence = h.checkpoint_every;
    opt.checkpoint_at_start = !h.checkpoint_path.empty() && !h.started();
    opt.progress_interval_s = h.progress_interval_s;
    opt.threads = h.threads;
    auto emit = [&](spreadsim_event kind, const spreadsim_progress& p, const char* checkpoint,
                    const char* reason, const char* error = nullptr,
                    const spreadsim_pile_check* pile = nullptr) {
      if (!h.status_fn) return;
      const spreadsim_status_event e{
          kind,       &p,     std::chrono::duration<double>(run::Clock::now() - opt.wall_origin).count(),
          checkpoint, reason, error,
          pile};
      h.status_fn(h.status_user, &e);
    };
    auto emit_now = [&](spreadsim_event kind, const char* checkpoint, const char* reason,
                        const char* error = nullptr, const spreadsim_pile_check* pile = nullptr) {
      if (!h.status_fn) return;
      const spreadsim::Progress p = progress_now(*h.sim);
      const std::string note = p.eta_uncertain ? "no estimate outside a progress report" : "";
      emit(kind, to_c(p, 0.0, note), checkpoint, reason, error, pile);
    };
    run::ProtocolObserver observer;
    if (h.progress_fn || h.status_fn)
      observer.progress = [&](const run::ProgressReport& r) {
        const spreadsim_progress c = to_c(r.progress, r.eta.stage_eta_s, r.eta.note);
        emit(SPREADSIM_EVENT_PROGRESS, c, nullptr, nullptr);
        return !h.progress_fn || h.progress_fn(h.progress_user, &c) == 0;
      };
    if (h.status_fn) {
      observer.checkpoint_written = [&](const std::string& path) {
        emit_now(SPREADSIM_EVENT_CHECKPOINT, path.c_str(), nullptr);
      };
      observer.checkpoint_failed = [&](const std::string& path, const std::string& error) {
        emit_now(SPREADSIM_EVENT_CHECKPOINT_FAILED, path.c_str(), nullptr, error.c_str());
      };
      observer.pile_checked = [&](const spreadsim::PileCheck& pile, bool exhausted) {
        const spreadsim_pile_check c{pile.time_s,          pile.contact_x_m,      pile.particles,
                                     pile.solid_volume_m3, pile.needed_volume_m3, exhausted ? 1 : 0};
        emit_now(SPREADSIM_EVENT_PILE_CHECK, nullptr, nullptr, nullptr, &c);
      };
    }
    // Without a status callback the check is not announced, and a later callback still gets it once.
    opt.pile_announced = h.pile_announced || !h.status_fn;
    ++h.version;
    run::ProtocolOutcome out;
    try {
      out = run::run_protocol(*h.sim, opt, observer);
    } catch (...) {
      ++h.version;
      throw;
    }
    ++h.version;
    if (h.status_fn) h.pile_announced = out.pile_announced;
    if (out.end == run::RunEnd::NumericalFailure) {
      h.failed = true;  // the protocol has marked the run stopped with the failure
      emit_now(SPREADSIM_EVENT_FINISHED, nullptr, h.sim->status().stop_reason.c_str());
      throw ApiError{SPREADSIM_ERR_NUMERICAL, out.failure};
    }
    if (out.end == run::RunEnd::Stopped) {
      emit_now(SPREADSIM_EVENT_STOPPED, nullptr, out.stop_reason.c_str());
      if (!out.checkpoint_error.empty())
        throw ApiError{SPREADSIM_ERR_INTERNAL, "stopped (" + out.stop_reason + "), but the checkpoint " +
                                                   h.checkpoint_path +
                                                   " could not be written: " + out.checkpoint_error};
    }
    emit_now(SPREADSIM_EVENT_FINISHED, nullptr, h.sim->status().stop_reason.c_str());
    return SPREADSIM_OK;
  });
}

spreadsim_status spreadsim_write_checkpoint(spreadsim_sim* sim, const char* path) {
  return with_handle("spreadsim_write_checkpoint", sim, [&](Handle& h) {
    need(path, "path");
    h.sim->write_checkpoint(path);
    return SPREADSIM_OK;
  });
}

namespace {

// spreadsim_create_from_checkpoint(_until): the handle of a checkpoint, with the scene's stages.max_time
// replaced by a later one when max_time_overrides holds it.
spreadsim_status create_from_checkpoint(const char* fn, const char* path, int threads,
                                        const std::vector<std::string>& max_time_overrides,
                                        spreadsim_sim** out) {
  return guarded(fn, nullptr, [&] {
    need(out, "out");
    *out = nullptr;
    need(path, "path");
    check_threads(threads);
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec))
      throw ApiError{SPREADSIM_ERR_BAD_INPUT, std::string(path) + ": error: no such checkpoint file"};
    auto h = std::make_shared<Handle>();
    h->sim = Simulation::from_checkpoint(path, threads, max_time_overrides);
    h->scene_text = h->sim->spec().source_text;
    h->source_name = path;
    h->threads = threads;
    h->from_checkpoint = true;
    *out = register_handle(std::move(h));
    return SPREADSIM_OK;
  });
}

}  // namespace

spreadsim_status spreadsim_create_from_checkpoint(const char* path, int threads, spreadsim_sim** out) {
  return create_from_checkpoint("spreadsim_create_from_checkpoint", path, threads, {}, out);
}

spreadsim_status spreadsim_create_from_checkpoint_until(const char* path, int threads, double max_time_s,
                                                        spreadsim_sim** out) {
  constexpr const char* fn = "spreadsim_create_from_checkpoint_until";
  if (!std::isfinite(max_time_s) || !(max_time_s > 0.0)) {
    if (out) *out = nullptr;
    std::ostringstream os;
    os << "error: max_time_s = " << max_time_s << ": must be a finite time > 0 s (after the checkpoint's)";
    return record(nullptr, SPREADSIM_ERR_BAD_INPUT, fn, os.str());
  }
  std::ostringstream set;
  set << std::setprecision(17) << "stages.max_time=" << max_time_s;  // seconds, every digit
  return create_from_checkpoint(fn, path, threads, {set.str()}, out);
}

spreadsim_status spreadsim_advance_steps(spreadsim_sim* sim, uint64_t steps) {
  return with_handle("spreadsim_advance_steps", sim, [&](Handle& h) {
    require_advanceable(h);
    mutate(h, [&] { h.sim->advance_steps(steps); });
    return SPREADSIM_OK;
  });
}

spreadsim_status spreadsim_advance_time(spreadsim_sim* sim, double seconds) {
  return with_handle("spreadsim_advance_time", sim, [&](Handle& h) {
    if (!(seconds >= 0.0) || !std::isfinite(seconds))
      throw ApiError{SPREADSIM_ERR_BAD_INPUT, "seconds must be finite and >= 0"};
    require_advanceable(h);
    mutate(h, [&] { h.sim->advance_time(seconds); });
    return SPREADSIM_OK;
  });
}

spreadsim_status spreadsim_is_done(const spreadsim_sim* sim, int* done) {
  return with_handle("spreadsim_is_done", sim, [&](Handle& h) {
    need(done, "done");
    *done = h.sim->done() ? 1 : 0;
    return SPREADSIM_OK;
  });
}

spreadsim_status spreadsim_get_stage(const spreadsim_sim* sim, spreadsim_stage* stage,
                                     const char** stage_name) {
  return with_handle("spreadsim_get_stage", sim, [&](Handle& h) {
    need(stage, "stage");
    *stage = to_c(h.sim->stage());
    if (stage_name) *stage_name = stage_text(h.sim->stage());
    return SPREADSIM_OK;
  });
}

spreadsim_status spreadsim_get_time(const spreadsim_sim* sim, double* time_s, uint64_t* steps, double* dt_s) {
  return with_handle("spreadsim_get_time", sim, [&](Handle& h) {
    if (!time_s && !steps && !dt_s) throw ApiError{SPREADSIM_ERR_NULL, "time_s, steps and dt_s are all NULL"};
    if (time_s) *time_s = h.sim->system().time_s();
    if (steps) *steps = h.sim->system().steps_done();
    if (dt_s) *dt_s = h.sim->info().dt_s;
    return SPREADSIM_OK;
  });
}

spreadsim_status spreadsim_get_stop_reason(const spreadsim_sim* sim, char* buffer, size_t capacity,
                                           size_t* needed) {
  return with_handle("spreadsim_get_stop_reason", sim, [&](Handle& h) {
    copy_string(h.sim->status().stop_reason, buffer, capacity, needed);
    return SPREADSIM_OK;
  });
}

spreadsim_status spreadsim_particle_count(const spreadsim_sim* sim, size_t* count) {
  return with_handle("spreadsim_particle_count", sim, [&](Handle& h) {
    need(count, "count");
    *count = h.sim->system().particles().size();
    return SPREADSIM_OK;
  });
}

spreadsim_status spreadsim_get_positions(const spreadsim_sim* sim, double* xyz, size_t capacity,
                                         size_t* needed) {
  return copy_vec3(
      "spreadsim_get_positions", sim, xyz, capacity, needed,
      [](const spreadsim::ParticleStore& p) -> const auto& { return p.position; });
}

spreadsim_status spreadsim_get_velocities(const spreadsim_sim* sim, double* vxyz, size_t capacity,
                                          size_t* needed) {
  return copy_vec3(
      "spreadsim_get_velocities", sim, vxyz, capacity, needed,
      [](const spreadsim::ParticleStore& p) -> const auto& { return p.velocity; });
}

spreadsim_status spreadsim_get_radii(const spreadsim_sim* sim, double* radius, size_t capacity,
                                     size_t* needed) {
  return with_handle("spreadsim_get_radii", sim, [&](Handle& h) {
    const auto& r = h.sim->system().particles().radius;
    check_capacity(radius, capacity, r.size(), needed);
    const auto& order = id_order(h);
    for (std::size_t k = 0; k < order.size(); ++k) radius[k] = r[order[k]];
    return SPREADSIM_OK;
  });
}

spreadsim_status spreadsim_get_ids(const spreadsim_sim* sim, uint64_t* ids, size_t capacity, size_t* needed) {
  return with_handle("spreadsim_get_ids", sim, [&](Handle& h) {
    const auto& id = h.sim->system().particles().id;
    check_capacity(ids, capacity, id.size(), needed);
    const auto& order = id_order(h);
    for (std::size_t k = 0; k < order.size(); ++k) ids[k] = id[order[k]];
    return SPREADSIM_OK;
  });
}

spreadsim_status spreadsim_packing_summary_get(spreadsim_sim* sim, spreadsim_packing_summary* out) {
  return with_handle("spreadsim_packing_summary_get", sim, [&](Handle& h) {
    need(out, "out");
    const spreadsim::PackingField& f = packing(h);
    out->packing_fraction_mean = f.packing_fraction_mean;
    out->packing_fraction_std = f.packing_fraction_std;
    out->mean_layer_height_m = f.mean_layer_height_m;
    out->layer_height_std_m = f.layer_height_std_m;
    out->empty_bin_fraction = f.empty_bin_fraction;
    out->nx = f.nx;
    out->ny = f.ny;
    out->particles_in_window = f.particles_in_window;
    return SPREADSIM_OK;
  });
}

spreadsim_status spreadsim_packing_field(spreadsim_sim* sim, int field, double* values, size_t capacity,
                                         size_t* needed) {
  return with_handle("spreadsim_packing_field", sim, [&](Handle& h) {
    if (field != SPREADSIM_FIELD_PACKING_FRACTION && field != SPREADSIM_FIELD_LAYER_HEIGHT)
      throw ApiError{SPREADSIM_ERR_BAD_INPUT, "unknown field " + std::to_string(field)};
    const spreadsim::PackingField& f = packing(h);
    const std::vector<double>& v =
        field == SPREADSIM_FIELD_PACKING_FRACTION ? f.packing_fraction : f.layer_height_m;
    check_capacity(values, capacity, v.size(), needed);
    std::copy(v.begin(), v.end(), values);
    return SPREADSIM_OK;
  });
}

spreadsim_status spreadsim_tool_count(const spreadsim_sim* sim, size_t* count) {
  return with_handle("spreadsim_tool_count", sim, [&](Handle& h) {
    need(count, "count");
    *count = h.sim->spec().tools.size();
    return SPREADSIM_OK;
  });
}

spreadsim_status spreadsim_tool_name(const spreadsim_sim* sim, size_t index, char* buffer, size_t capacity,
                                     size_t* needed) {
  return with_handle("spreadsim_tool_name", sim, [&](Handle& h) {
    copy_string(tool_at(h, index).name, buffer, capacity, needed);
    return SPREADSIM_OK;
  });
}

spreadsim_status spreadsim_tool_last_load(const spreadsim_sim* sim, size_t index, double force_n[3],
                                          double torque_nm[3], double* sample_time_s) {
  return with_handle("spreadsim_tool_last_load", sim, [&](Handle& h) {
    const spreadsim::ToolSpec& tool = tool_at(h, index);
    const spreadsim::ToolSeries* s = series_of(*h.sim, tool.name);
    const bool have = s && !s->time_s.empty();
    const spreadsim::Vec3 f = have ? s->force_n.back() : spreadsim::Vec3{};
    const spreadsim::Vec3 m = have ? s->torque_nm.back() : spreadsim::Vec3{};
    if (force_n) force_n[0] = f.x, force_n[1] = f.y, force_n[2] = f.z;
    if (torque_nm) torque_nm[0] = m.x, torque_nm[1] = m.y, torque_nm[2] = m.z;
    if (sample_time_s) *sample_time_s = have ? s->time_s.back() : std::numeric_limits<double>::quiet_NaN();
    return SPREADSIM_OK;
  });
}

spreadsim_status spreadsim_write_result(spreadsim_sim* sim, const char* directory) {
  return with_handle("spreadsim_write_result", sim, [&](Handle& h) {
    need(directory, "directory");
    h.sim->write_result(directory);
    return SPREADSIM_OK;
  });
}

spreadsim_status spreadsim_measure(const char* path, const char* const* overrides, size_t override_count,
                                   int64_t snapshot, const char* out_json, int threads, char* json_out,
                                   size_t capacity, size_t* needed) {
  return guarded("spreadsim_measure", nullptr, [&] {
    need(path, "path");
    check_threads(threads);
    if (snapshot < -1)
      throw ApiError{SPREADSIM_ERR_BAD_INPUT, "snapshot = " + std::to_string(snapshot) +
                                                  " (allowed: -1 for the final state, or >= 0)"};
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec))
      throw ApiError{SPREADSIM_ERR_BAD_INPUT, std::string(path) + ": error: no such file"};
    spreadsim::MeasureRequest q;
    q.path = path;
    q.overrides = collect_overrides(overrides, override_count);
    if (snapshot >= 0) q.snapshot = static_cast<std::size_t>(snapshot);
    q.out_json = out_json ? out_json : "";
    q.threads = threads;
    const spreadsim::MeasureOutcome out = spreadsim::measure_layer(q);
    copy_string(out.summary.str(false), json_out, capacity, needed);
    return SPREADSIM_OK;
  });
}

spreadsim_status spreadsim_write_result_checked(spreadsim_sim* sim, const char* directory, int overwrite) {
  return with_handle("spreadsim_write_result_checked", sim, [&](Handle& h) {
    need(directory, "directory");
    spreadsim::run::claim_output_directory(directory, overwrite != 0);  // InputError: SPREADSIM_ERR_BAD_INPUT
    h.sim->write_result(directory);
    return SPREADSIM_OK;
  });
}

}  // extern "C"
