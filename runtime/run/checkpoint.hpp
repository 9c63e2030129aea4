// Checkpoints: the whole state of a Simulation in one HDF5 file, written atomically (PATH.tmp, fsync,
// rename), from which a run continues bitwise identically (the pair list is rebuilt on load from the
// positions it was built from, so it lists the same pairs: with the freeze on, whose sleepers watch their
// listed partners, the trajectory depends on that).
//
// File layout (format "spreadsim-checkpoint", version kCheckpointVersion; every field required: the field
// table, for_each_checkpoint_field in checkpoint.cpp, lists each with its place and is what the writer and
// the reader both walk; a file of a version this build does not read is refused, naming its version and
// the versions this build reads):
//   /checkpoint  attributes: magic, format_version, spreadsim_version, scene_hash (FNV-1a of the scene text,
//                as int64 bits), rng = "none" (no random numbers are drawn after set-up: the powder comes
//                from the seed), particles, wall_count (the table sizes); then the state's: scene (the scene
//                text as parsed, overrides appended as "# --set" lines), scene_source, state_hash
//                (System::state_hash() at the save, checked after the load), numerics_freeze (0 or 1: the
//                freeze as the run had it), dt_s, particles_initial, time_s, steps, removed_<cause>,
//                removed_mass_<cause>_kg (cause: bed_end, top, other, behind_reservoir), every run scalar
//                (SPREADSIM_RUN_SCALARS in runtime/run/simulation.hpp; strings as strings, doubles as
//                doubles, the rest as int64)
//   /particles/<field>  every ParticleStore field in memory order (Vec3: N x 3 double, integers: uint64)
//   /walls/motion_start_s, /walls/enabled, /walls/skin_<b> (a flexible body's FemSkin state)
//   /history/pairs/{id_a,id_b,tangential_spring,tangential_stuck,rolling_spring,rolling_stuck}
//   /history/walls/{id,body,tangential_spring,tangential_stuck,rolling_spring,rolling_stuck}
//   /neighbors   attribute rebuild_pending; x_at_rebuild [N x 3], half_skin [N] (empty without
//                per-particle skins): what the pair list was built from (ListReference), so the resumed run
//                lists the same pairs
//   /series/<body index>/{time_s,force_n,torque_nm,position_m}   (attribute name)
//   /snapshots/<k>/{position,velocity,radius,id}                  (attribute time_s) and
//                {on_tool,in_layer_tool,in_layer_tool_and_detached}, attributes excluded_* (the layer's flags
//                then: write_layer_flags, runtime/run/layer_file.hpp) and bodies/<name>/{centre_m,angle_rad}
//                (every wall body's pose then: runtime/run/body_poses.hpp)
//   /removed/{id,time_s,position_m,velocity_m_s,radius_m,cause}   every removal so far (write_removal_log)
//   /timers      attributes particle_steps, neighbor_rebuilds, removal_compactions, listed_pairs_max,
//                peak_rss_bytes, <part>_s (KernelTimers), kernel_labels (newline-separated); datasets
//                kernel_seconds, kernel_launches: the run's timers and counts so far
// Doubles are stored as HDF5 native doubles, which round-trip every bit.
#pragma once
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "runtime/engine/particles.hpp"
#include "runtime/engine/system.hpp"
#include "runtime/errors.hpp"
#include "runtime/run/simulation.hpp"

namespace spreadsim {

inline constexpr const char* kCheckpointMagic = "spreadsim-checkpoint";
// 2: removal by cause, the pile check, overlap maximum; 3: the freeze's fields (asleep, quiet_checks);
// 4 (2026-12-25): every field required (the settle's ending, the timers and counts, the list reference, the
// removal log, the snapshots' layer flags, numerics_freeze); 5 (2026-12-25): the snapshots' body poses.
// Version 4 is read too (its snapshots get no poses: what a version-4 run recorded); any other is refused.
inline constexpr std::int64_t kCheckpointVersion = 5;
inline constexpr std::int64_t kOldestReadableCheckpointVersion = 4;

// A checkpoint that cannot be used: unreadable (truncated, garbage), foreign (other magic or version, another
// scene) or inconsistent (state hash mismatch): bad input (runtime/errors.hpp), exit status 2.
class CheckpointError : public InputError {
 public:
  using InputError::InputError;
};

// The whole state of a run beyond its scene (what Simulation::export_state gives and import_state takes):
// the runner's own record (RunRecord: the value Simulation holds, copied whole), the System's state (through
// its export and import) and the checks of the rebuilt model. Every field is in every checkpoint of this
// format version (the field table in checkpoint.cpp lists them with their HDF5 places).
struct SimulationState : RunRecord {
  std::string scene_text;    // SceneSpec::source_text
  std::string scene_source;  // SceneSpec::source_path
  double dt_s = 0.0;         // consistency checks of the rebuilt model
  std::uint64_t particles_initial = 0;
  std::uint64_t state_hash = 0;  // System::state_hash() of the saved state
  bool freeze = true;            // numerics.freeze as the saved run had it (a default can change)

  ParticleStore particles;
  double time_s = 0.0;
  std::uint64_t steps = 0;
  RemovalTally removed;
  std::vector<PairHistoryRecord> pair_history;
  std::vector<WallHistoryRecord> wall_history;
  ListReference list;  // what the pair list was built from (System::list_reference)
  std::vector<double> wall_motion_start_s;
  std::vector<std::uint8_t> wall_enabled;
  // [walls]: a flexible roller's FemSkin::save_state(), else empty
  std::vector<std::vector<double>> skin_states;
  // The System's timers and counts so far (they cover the whole run across resumes).
  struct Timers {
    KernelTimers parts;
    std::vector<KernelTime> kernels;
    std::uint64_t particle_steps = 0;  // System::particle_steps()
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
