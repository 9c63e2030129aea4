// A whole run from a scene: the model built from the SceneSpec (only the terms, walls and outputs the scene
// uses), the stages of the study's procedure (fill, settle, piston, spread, final settle), the tool force
// series, and the packing-fraction evaluation. This is the one object the CLI and the C API drive.
#pragma once
#include <array>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "runtime/analysis/layer_sample.hpp"
#include "runtime/analysis/packing.hpp"
#include "runtime/engine/system.hpp"
#include "runtime/run/body_poses.hpp"
#include "runtime/scene/scene_spec.hpp"

namespace spreadsim {

struct SimulationState;  // runtime/run/checkpoint.hpp

enum class Stage { Fill, Settle, Piston, Spread, FinalSettle, FixedSteps, Done };
constexpr std::size_t kStageCount = 7;
const char* stage_name(Stage s);

// Quantities derived from the scene at set-up (what `spreadsim check` prints).
struct SceneInfo {
  std::size_t particles = 0;
  double dt_critical_s = 0.0;              // 0.75 f sqrt(m_min / k_max), physics.md section 6
  double dt_s = 0.0;                       // the step in use
  double k_max_n_m = 0.0, m_min_kg = 0.0;  // Hertz: k_max = S_n at the impact's deepest overlap
  double impact_speed_m_s = 0.0;  // the approach speed of the Hertz time step's impact (the scene's fastest)
  double adhesion_stiffness_max_n_m = 0.0;  // A R / (3 g_0^3) of the most adhesive pair (see dt note)
  double cohesion_number = 0.0;             // gamma / (rho g r_med^2) of the powder material
  double adhesion_cutoff_gap_m = 0.0;
  double fem_critical_dt_s =
      0.0;                     // the flexible roller's skin (it subcycles when this is below dt_s); 0: none
  double max_speed_m_s = 0.0;  // the speed guard (numerics.max_speed_factor x the scene's fastest speed)
  Features features;
  std::vector<std::string> terms;  // contact terms in use ("normal", "tangential", "rolling", "adhesion")
  std::vector<std::string> walls;  // wall and tool bodies in use
  double estimated_simulated_time_s = 0.0;
  double estimated_steps = 0.0;
  // The simulated time each stage is expected to take, indexed by Stage (their sum, capped at max_time, is
  // estimated_simulated_time_s). The settle's is a free-fall guess: it ends on kinetic energy.
  std::array<double, kStageCount> estimated_stage_time_s{};
  // Where particles are kept (outside: removed and counted by cause), the fill's top, the powder's solid
  // volume.
  Vec3 keep_lo{}, keep_hi{};
  double fill_top_z_m = 0.0;
  double solid_volume_m3 = 0.0;
};

struct Progress {
  Stage stage = Stage::Fill;
  double time_s = 0.0;
  std::uint64_t steps = 0;
  double stage_fraction = 0.0;               // 0..1 progress within the stage (spread: tool travel)
  double stage_start_time_s = 0.0;           // simulated time at which the stage began
  std::uint64_t stage_start_step = 0;        // steps done when it began
  double overall_fraction = 0.0;             // 0..1 estimate over the whole run
  double particle_steps_per_s = 0.0;         // the run's average (all its segments)
  double recent_particle_steps_per_s = 0.0;  // since the previous report (this segment's first: its start)
  double eta_s = 0.0;          // wall time left; runtime/run/eta.hpp's estimate when the run protocol reports
  bool eta_uncertain = false;  // set by the run protocol's estimator: see runtime/run/eta.hpp
  std::size_t particles = 0;
  std::size_t asleep = 0;  // frozen by numerics.freeze
  double kinetic_energy_j = 0.0;
};

// Return false to stop the run cleanly at the next step boundary.
using ProgressFn = std::function<bool(const Progress&)>;

struct ToolSeries {
  std::string name;
  std::vector<double> time_s;
  std::vector<Vec3> force_n;    // force of the particles on the body
  std::vector<Vec3> torque_nm;  // about the body's centre (the roller's drive torque is -torque.y)
  std::vector<Vec3> position_m;
};

// The particles at one output.snapshot_interval (the result's and the checkpoint's /snapshots/<k>), with the
// layer at that time (rule tool_and_detached, whose on_tool is the rule tool's) in the rows' order and what
// it left out.
struct ParticleSnapshot {
  double time_s = 0.0;
  std::vector<Vec3> position, velocity;
  std::vector<double> radius;
  std::vector<std::int64_t> id;
  std::vector<std::uint8_t> on_tool, in_layer_tool_and_detached;
  LayerExclusionTally excluded;
  std::vector<BodyPose> bodies;  // every wall body's pose then (the walls' order)
};

struct RunStatus {
  bool complete = false;
  std::string stop_reason;  // "complete", "stopped", "walltime", "numerical failure: ..."
  double wall_time_s = 0.0;
  bool pile_exhausted = false;  // the powder ran out before the end of the quality window
};

// The free pile in front of the tool when its contact line passed the window's end.
struct PileCheck {
  bool checked = false;
  double time_s = 0.0, contact_x_m = 0.0;
  std::uint64_t particles = 0;
  double solid_volume_m3 = 0.0;
  double needed_volume_m3 = 0.0;  // gap x width x packing.pile_margin_length x 0.5
};

// The runner's scalar state beyond the System: the stage clock, the output cadence, the status, the pile
// check and the deepest overlap seen. SPREADSIM_RUN_SCALARS lists every one with its checkpoint attribute
// name; the checkpoint's writer and reader iterate it, so a new scalar is a member here and one line in the
// table.
struct RunScalars {
  Stage stage = Stage::Settle;
  double stage_start_s = 0.0;
  std::uint64_t stage_start_step = 0;
  double next_sample_s = 0.0, next_snapshot_s = 0.0;
  RunStatus status;
  PileCheck pile;                // the free pile when the tool's contact line passed the window's end
  double overlap_max_run = 0.0;  // deepest contact (of the smaller radius) seen at the stage checks
  // How the settle stage ended: "kinetic_energy" or "speed_rms" (by its criterion,
  // stages.settle_kinetic_energy or stages.settle_speed_rms), "max_time" (at stages.settle_max_time, the
  // criterion not met), "none" (not ended, or no settle stage); with the kinetic energy it ended at. The rms
  // speed sqrt(2 KE / M) says the same at any particle count (the energy is a total).
  std::string settle_ended_by = "none";
  double settle_end_kinetic_energy_j = std::numeric_limits<double>::quiet_NaN();
  double settle_end_speed_rms_m_s = std::numeric_limits<double>::quiet_NaN();
};
//  X(member, checkpoint attribute)
// clang-format off
#define SPREADSIM_RUN_SCALARS(X)                    \
  X(stage, "stage")                                 \
  X(stage_start_s, "stage_start_s")                 \
  X(stage_start_step, "stage_start_step")           \
  X(next_sample_s, "next_sample_s")                 \
  X(next_snapshot_s, "next_snapshot_s")             \
  X(status.complete, "complete")                    \
  X(status.stop_reason, "stop_reason")              \
  X(status.pile_exhausted, "pile_exhausted")        \
  X(status.wall_time_s, "wall_time_s")              \
  X(pile.checked, "pile_checked")                   \
  X(pile.time_s, "pile_time_s")                     \
  X(pile.contact_x_m, "pile_contact_x_m")           \
  X(pile.particles, "pile_particles")               \
  X(pile.solid_volume_m3, "pile_solid_volume_m3")   \
  X(pile.needed_volume_m3, "pile_needed_volume_m3") \
  X(overlap_max_run, "overlap_max_run")             \
  X(settle_ended_by, "settle_ended_by")             \
  X(settle_end_kinetic_energy_j, "settle_end_kinetic_energy_j") \
  X(settle_end_speed_rms_m_s, "settle_end_speed_rms_m_s")
// clang-format on
// Calls f(attribute name, member&) for every run scalar.
template <class R, class F>
void for_each_run_scalar(R& run, F&& f) {
#define SPREADSIM_VISIT_RUN(member, name) f(name, run.member);
  SPREADSIM_RUN_SCALARS(SPREADSIM_VISIT_RUN)
#undef SPREADSIM_VISIT_RUN
}

// The runner's record of a run beyond the System, as one value: Simulation holds one, a checkpoint's
// SimulationState is one (export and import copy it whole).
struct RunRecord {
  RunScalars run;                  // run.status.wall_time_s: the run's wall time so far, all its segments
  std::vector<ToolSeries> series;  // one per wall body
  std::vector<ParticleSnapshot> snapshots;
};

class Simulation {
 public:
  // Builds the model; throws InputError (SceneError for a bad scene) or NumericalFailure
  // (runtime/errors.hpp).
  Simulation(SceneSpec spec, int threads = 0);
  ~Simulation();
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  const SceneSpec& spec() const;
  const SceneInfo& info() const;
  Stage stage() const;
  bool done() const { return stage() == Stage::Done; }
  const System& system() const;
  // With the freeze: leave the sleepers out by lists (the default) or visit every particle and pair row and
  // skip them one by one; the same trajectory bitwise (System::set_awake_lists).
  void set_awake_lists(bool on);
  const std::vector<ToolSeries>& tool_series() const;
  const RunStatus& status() const;

  // Advance by steps or simulated time (stages advance as their conditions are met); stops early when done.
  void advance_steps(std::uint64_t steps);
  void advance_time(double seconds);
  // Runs to the end; `progress` is called about every `progress_interval_s` of wall time (and returns false
  // to stop). Throws NumericalFailure on a guard.
  void run(const ProgressFn& progress = {}, double progress_interval_s = 1.0);
  // Marks the run as stopped (walltime, signal) for the result's /summary.
  void mark_stopped(const std::string& reason);

  // The layer's packing field (only the particles packing.exclude keeps) and what was left out of it:
  // evaluate_layer_sample (runtime/analysis/layer_sample.hpp) of layer_sample(), as `spreadsim measure`
  // evaluates a stored one.
  using LayerReport = spreadsim::LayerReport;
  LayerReport evaluate_layer() const;
  // The particles now in stable-id order with their in-layer flags under every packing.exclude rule.
  LayerSample layer_sample() const;
  PackingField evaluate_packing() const { return evaluate_layer().field; }
  const PileCheck& pile_check() const;
  double overlap_max_run()
      const;  // deepest contact seen at the stage checks (every 100 steps) and at the end
  // Writes DIR/result.h5, DIR/layer.h5 (the layer's particles: runtime/run/layer_file.hpp) and
  // DIR/summary.json (each atomically). Creates DIR.
  void write_result(const std::string& dir) const;

  // Checkpoints (layout in runtime/run/checkpoint.hpp; defined in checkpoint.cpp). write_checkpoint: the
  // whole run state to PATH, atomically; it reads the state only. load_checkpoint: replaces this simulation's
  // state (its scene text must be the checkpoint's). from_checkpoint: the simulation a checkpoint holds, its
  // scene re-parsed from the file. Both throw CheckpointError (a std::runtime_error) on a corrupt, foreign or
  // inconsistent file.
  void write_checkpoint(const std::string& path) const;
  void load_checkpoint(const std::string& path);
  // max_time_overrides: --set texts of stages.max_time only ("stages.max_time=1.2 s"), so a run stopped by
  // max_time goes on from its last checkpoint to a later stop; SceneError for another key or a time not after
  // the checkpoint's.
  static std::unique_ptr<Simulation> from_checkpoint(const std::string& path, int threads = 0,
                                                     const std::vector<std::string>& max_time_overrides = {});
  SimulationState export_state() const;
  // Throws CheckpointError if it does not fit this scene. By value: a moved-in state gives up its particle
  // table to the system instead of a copy of it (a resume's peak memory).
  void import_state(SimulationState state);

 private:
  // export_state() without the particle table and the pair histories (write_checkpoint reads those in place).
  SimulationState export_run_state() const;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace spreadsim
