// Checkpoints: the whole state of a Simulation in one HDF5 file, written atomically (PATH.tmp, fsync,
// rename), from which a run continues bitwise identically (the pair list is rebuilt on load from the
// positions it was built from, so it lists the same pairs: with the freeze on, whose sleepers watch their
// listed partners, the trajectory depends on that).
//
// File layout (format "spreadsim-checkpoint", version kCheckpointVersion):
//   /checkpoint  attributes: magic, format_version, spreadsim_version, scene (the scene text as parsed,
//   overrides
//                appended as "# --set" lines), scene_source, scene_hash (FNV-1a of the scene text, as int64
//                bits), state_hash (System::state_hash() at the save, checked after the load), dt_s,
//                particles_initial, wall_count, time_s, steps, removed_<cause>, removed_mass_<cause>_kg
//                (cause: bed_end, top, other, behind_reservoir), every run scalar (SPREADSIM_RUN_SCALARS in
//                runtime/run/simulation.hpp: stage, stage_start_s, ..., settle_end_kinetic_energy_j; strings
//                as strings, doubles as doubles, the rest as int64), rng = "none" (no random numbers are
//                drawn after set-up: the powder comes from the seed), numerics_freeze (0 or 1: the freeze as
//                the run had it; optional on read)
//   /particles/<field>  every ParticleStore field in memory order (Vec3: N x 3 double, integers: uint64)
//   /walls/motion_start_s, /walls/enabled           [walls]
//   /history/pairs/{id_a,id_b,tangential_spring,tangential_stuck,rolling_spring,rolling_stuck}
//   /history/walls/{id,body,tangential_spring,tangential_stuck,rolling_spring,rolling_stuck}
//   /series/<body index>/{time_s,force_n,torque_nm,position_m}   (attribute name)
//   /snapshots/<k>/{position,velocity,radius,id}                  (attribute time_s)
//   /snapshots/<k>/{on_tool,in_layer_tool,in_layer_tool_and_detached}  the layer's flags then, with
//                attributes excluded_* (write_layer_flags, runtime/run/layer_file.hpp; optional on read)
//   /timers      attributes <part>_s (KernelTimers), cover_whole_run, particle_steps, kernel_labels
//                (newline-separated);
//                datasets kernel_seconds, kernel_launches: the run's timers so far (optional on read)
//   /neighbors/x_at_rebuild [N x 3], /neighbors/half_skin [N] (per-particle skins only), attribute
//                rebuild_pending: what the pair list was built from (ListReference), so the resumed run lists
//                the same pairs (optional on read: without it the list is built from the positions, which
//                changes the trajectory only with the freeze on)
//   /removed/{id,time_s,position_m,velocity_m_s,radius_m,cause}   every removal so far (write_removal_log;
//                optional on read: a checkpoint of an older build has none, the counts above still hold)
// Doubles are stored as HDF5 native doubles, which round-trip every bit.
#pragma once
#include <cstdint>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "runtime/engine/particles.hpp"
#include "runtime/engine/system.hpp"
#include "runtime/errors.hpp"
#include "runtime/run/simulation.hpp"

namespace spreadsim {

inline constexpr const char* kCheckpointMagic = "spreadsim-checkpoint";
// 2: removal by cause, the pile check, overlap maximum; 3: the freeze's fields (asleep, quiet_checks).
inline constexpr std::int64_t kCheckpointVersion = 3;

// A checkpoint that cannot be used: unreadable (truncated, garbage), foreign (other magic or version, another
// scene) or inconsistent (state hash mismatch): bad input (runtime/errors.hpp), exit status 2.
class CheckpointError : public InputError {
 public:
  using InputError::InputError;
};

// The run state beyond the scene (what Simulation::export_state gives and import_state takes).
struct SimulationState {
  std::string scene_text;    // SceneSpec::source_text
  std::string scene_source;  // SceneSpec::source_path
  double dt_s = 0.0;         // consistency checks of the rebuilt model
  std::uint64_t particles_initial = 0;
  std::uint64_t state_hash = 0;  // System::state_hash() of the saved state

  ParticleStore particles;
  double time_s = 0.0;
  std::uint64_t steps = 0;
  RemovalTally removed;
  std::vector<PairHistoryRecord> pair_history;
  std::vector<WallHistoryRecord> wall_history;
  // numerics.freeze as the saved run had it (a default can change between builds); absent from a checkpoint
  // of a build before the freeze's default was on, whose runs had it off unless their scene set it.
  std::optional<bool> freeze;
  // What the pair list was built from (System::list_reference); absent from an older build's checkpoint.
  ListReference list;
  bool list_present = false;

  RunScalars run;  // run.status.wall_time_s: the wall time so far
  std::vector<double> wall_motion_start_s;
  std::vector<std::uint8_t> wall_enabled;
  // [walls]: a flexible roller's FemSkin::save_state(), else empty
  std::vector<std::vector<double>> skin_states;
  std::vector<ToolSeries> series;
  std::vector<ParticleSnapshot> snapshots;
  // The run's timers so far (/timers; absent in a checkpoint of an older build: present = false).
  struct Timers {
    bool present = false;
    bool cover_whole_run = true;  // false if they restarted at an earlier resume
    KernelTimers parts;
    std::vector<KernelTime> kernels;
    std::uint64_t particle_steps = 0;  // System::particle_steps()
    bool particle_steps_present = true;
    // The run's counts so far (absent before this build: counts_present = false, they restart at the resume);
    // counts_cover_whole_run false if they restarted at an earlier resume.
    bool counts_present = true;
    bool counts_cover_whole_run = true;
    std::uint64_t rebuilds = 0, removal_compactions = 0, listed_pairs_max = 0;
    std::uint64_t peak_rss_bytes = 0;  // the largest peak resident set of the run's processes so far
  };
  Timers timers;
};

// FNV-1a of the scene text (what a checkpoint's scene_hash holds).
std::uint64_t scene_text_hash(const std::string& text);

// The large tables of a checkpoint, read where they are: Simulation::write_checkpoint gives the live
// system's particle table and pair histories instead of copies of them in the state (at 105,000 particles
// those copies and the column buffers made the run's peak memory: 200 MB against 130 MB between checkpoints).
struct CheckpointTables {
  const ParticleStore* particles = nullptr;
  std::size_t pair_count = 0;
  std::function<PairHistoryRecord(std::size_t)> pair;  // the k-th pair history in checkpoint order
};

// Writes the state to PATH atomically. Throws std::runtime_error on an I/O error.
void write_checkpoint_file(const std::string& path, const SimulationState& state);
// The same, the particles and pair histories taken from TABLES (the state's own are not read).
void write_checkpoint_file(const std::string& path, const SimulationState& state,
                           const CheckpointTables& tables);
// Reads and validates (magic, version, scene hash against the stored text). Throws CheckpointError.
SimulationState read_checkpoint_file(const std::string& path);

// /removed (result.h5 and checkpoints, the same layout): one row per removed particle in the order of
// removal, cause as the RemovalCause code (attribute cause_names lists them: 0 bed_end, 1 top, 2 other,
// 3 behind_reservoir), attribute complete = 1 when the rows cover every removal the counts hold.
class H5File;
class H5Reader;
void write_removal_log(H5File& f, const std::string& group, const RemovalTally& removed);
// Fills removed.log from GROUP if it exists (else leaves it empty). Throws CheckpointError if malformed.
void read_removal_log(const H5Reader& r, const std::string& group, RemovalTally& removed);

// Splits a SceneSpec::source_text back into the scene text and its --set overrides (inverse of the parser's
// appending), so parse_scene_string(text, source, overrides) rebuilds the same spec.
void split_scene_source(const std::string& source_text, std::string* text,
                        std::vector<std::string>* overrides);

}  // namespace spreadsim
