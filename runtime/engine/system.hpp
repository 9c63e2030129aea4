// The DEM system: model (immutable scene-derived parameters) and state (particles, time, the rooms' state),
// advanced by velocity Verlet on the device. System owns the step and its order; the contacts and decisions
// live in rooms of their own, each with its state: the pair contacts (pair_contacts.hpp), the wall contacts
// (wall_contacts.hpp), the freeze (freeze.hpp) and removal (removal.hpp). Forces accumulate per particle in
// a fixed order (owner rows, then reverse rows, then walls), so the state is bitwise identical for any thread
// count.
#pragma once
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "kernels/laws/contact.hpp"
#include "runtime/engine/device.hpp"
#include "runtime/engine/freeze.hpp"
#include "runtime/engine/neighbors.hpp"
#include "runtime/engine/pair_contacts.hpp"
#include "runtime/engine/particles.hpp"
#include "runtime/engine/removal.hpp"
#include "runtime/engine/system_model.hpp"
#include "runtime/engine/wall_contacts.hpp"
#include "runtime/engine/walls.hpp"
#include "runtime/errors.hpp"

namespace spreadsim {

// What the pair list was built from: the particles' positions at the last rebuild and, with per-particle
// skins, their half-skins then (store order; empty with uniform skins), and whether a rebuild is due at the
// next step. A resumed run that lists from it holds the pairs the run it continues held and rebuilds at the
// same steps: the freeze's decisions read the listed partners, so with the freeze the list is state.
struct ListReference {
  std::vector<Vec3> x_at_rebuild;
  std::vector<double> half_skin;
  bool rebuild_pending = false;
};

// Wall-clock seconds per stage of the step (for the benchmark breakdown).
struct KernelTimers {
  double integrate = 0.0, binning = 0.0, sort_reorder = 0.0, neighbor_build = 0.0, history_merge = 0.0,
         pair_forces = 0.0, wall_forces_gather = 0.0, fem = 0.0;
  double total() const {
    return integrate + binning + sort_reorder + neighbor_build + history_merge + pair_forces +
           wall_forces_gather + fem;
  }
  // Calls f(name, seconds&) for every part; the names are /summary's time_<name>_s keys.
  template <class T, class F>
  static void for_each(T& t, F&& f) {
    f("integrate", t.integrate);
    f("binning", t.binning);
    f("sort_reorder", t.sort_reorder);
    f("neighbor_build", t.neighbor_build);
    f("history_merge", t.history_merge);
    f("pair_forces", t.pair_forces);
    f("walls_gather", t.wall_forces_gather);
    f("fem", t.fem);
  }
};

// Overlap depths of the current contacts relative to the smaller radius (particle pairs and walls).
struct OverlapStatistics {
  double max = 0.0, p999 = 0.0;  // the largest and the 99.9th percentile
  std::uint64_t contacts = 0, above_0_2 = 0;
};

class System {
 public:
  // Validates the model against the particles (periodic lengths vs the neighbour reach, ids < 2^32).
  System(Device& device, SystemModel model, ParticleStore particles, std::vector<WallBody> walls);

  void step();
  void run(std::uint64_t steps);

  double time_s() const { return time_; }
  std::uint64_t steps_done() const { return steps_; }
  // Particles integrated, summed over the steps (the rate's numerator: powder leaves during a run).
  std::uint64_t particle_steps() const { return particle_steps_; }
  void restore_particle_steps(std::uint64_t n) { particle_steps_ = n; }  // a resumed run's
  const SystemModel& model() const { return model_; }
  // The particles as of the end of the last step (a deferred second half-kick is applied first).
  const ParticleStore& particles() const {
    complete_kick();
    return p_;
  }
  ParticleStore& mutable_particles() {  // callers must call invalidate_neighbors() after moving
    complete_kick();
    return p_;
  }
  const std::vector<WallBody>& walls() const { return walls_; }
  std::vector<WallBody>& mutable_walls() { return walls_; }
  // The loads of the last step run with record_loads on (WallContacts::loads).
  const std::vector<WallLoad>& wall_loads() const { return wall_contacts_.loads(); }
  void set_record_loads(bool on) { wall_contacts_.set_record_loads(on); }
  bool record_loads() const { return wall_contacts_.record_loads(); }
  const KernelTimers& timers() const { return timers_; }
  void restore_timers(const KernelTimers& t) { timers_ = t; }  // a resumed run's, from its checkpoint
  Device& device() const { return dev_; }                      // its per-label launch times (kernel_times)
  std::uint64_t rebuilds() const { return rebuilds_; }
  std::uint64_t removal_compactions() const { return removal_.compactions(); }
  std::size_t pair_count() const { return pairs_.pairs(); }
  // The longest pair list of the run (a resumed run's includes its earlier segments' when the checkpoint
  // carried them): with the particle count, what sizes the memory.
  std::size_t pair_count_max() const { return pair_count_max_; }
  // A resumed run's counts from its checkpoint (after import_state: its own rebuild is the resume's, not the
  // run's, and is not counted).
  void restore_counters(std::uint64_t rebuilds, std::uint64_t removal_compactions,
                        std::size_t pair_count_max) {
    rebuilds_ = rebuilds;
    removal_.restore_compactions(removal_compactions);
    pair_count_max_ = std::max(pair_count_max_, pair_count_max);
  }
  std::size_t contact_count() const { return pairs_.contact_count(); }  // overlapping particle pairs
  std::size_t interacting_pair_count() const { return pairs_.interacting_count(); }
  std::uint64_t removed_count() const { return removal_.tally().total_count(); }
  double removed_mass_kg() const { return removal_.tally().total_mass_kg(); }
  const RemovalTally& removed() const { return removal_.tally(); }
  double kinetic_energy_j() const;
  double max_overlap_fraction() const;
  OverlapStatistics overlap_statistics() const;
  // FNV-1a hash of every particle field and the contact history, in stable-id order.
  std::uint64_t state_hash() const;
  void invalidate_neighbors() { need_rebuild_ = true; }
  // Bodies were switched on or off, or their motion armed: their wall candidates (and the contact slots of a
  // switched-off body) change now, so a checkpoint taken before the next step holds what the next step uses.
  void bodies_changed() {
    refresh_wall_candidates();
    need_rebuild_ = true;
  }
  void set_time(double t) { time_ = t; }
  void set_gravity(Vec3 g) {
    complete_kick();  // a deferred kick is the last step's, under the gravity it had
    model_.gravity = g;
  }
  void set_reorder_every(int n) { model_.reorder_every = n; }
  // The pair lanes' precision (numerics.pair_precision), switched for a benchmark from a checkpoint.
  void set_pair_precision(bool mixed) {
    model_.mixed_pair_lanes = mixed;
    pairs_.dispatch(dispatched_, model_.material_count, mixed);
  }
  // Whether the freeze's sleepers are left out by lists (the default: the drift and the walls pass visit the
  // awake particles, the pair loop skips the rows between sleepers alone) or each particle and pair is
  // visited and tested: the same trajectory, bit for bit (for the tests).
  void set_awake_lists(bool on) { freeze_.set_lists(on); }
  // A step's second half-kick waits for the next step's drift, which then kicks twice with the same force
  // (the walls pass neither reads nor writes the velocities), except on a freeze check step. Applies a
  // deferred second half-kick now (every accessor of the state does): half_kick with the force the step
  // ended with, as the step would have done it; the next drift then kicks once. Called after every step, it
  // gives the kick at the step's end, bit for bit (test_deferred_kick's reference).
  void complete_kick() const {
    if (kick_pending_) const_cast<System*>(this)->apply_deferred_kick();
  }
  bool kick_pending() const { return kick_pending_; }
  // The pair kernel: SIMD lanes (kernels/laws/contact_lanes.hpp) where the scene allows them (one
  // material), else the scalar loop; bitwise the same trajectory (a scene with a second, unused material
  // runs the scalar loop: the tests' and bench_dem's reference).
  bool pair_lanes() const { return pairs_.lanes(); }
  bool pair_lanes_mixed() const {
    return pairs_.mixed_lanes();
  }  // numerics.pair_precision = "mixed" in effect
  const PairContacts& pair_contacts() const { return pairs_; }
  // Benchmarks: one round of the step's pair loop stopped after each pass in turn (walk, pack, law, full:
  // PairLoopStop; `seconds` gets each one's time), on a copy of the contact springs, so the state is left as
  // it was and the owners' sums are the full pass's; and the gather of the pair forces alone (each awake
  // particle's owner sum plus its reverse row), returning a checksum of the sums so that the loop is not
  // optimised away.
  void probe_pair_passes(double seconds[4]);
  double probe_pair_gather() const;
  // Neighbour skins (SystemModel::per_particle_skins); for benchmarks, also mid-run (the trajectory does not
  // depend on them).
  void set_skins(bool per_particle, double target_steps, double skin_max_m);
  // The freeze runs only while active (the runner switches it on for the stages that move a tool) and only if
  // the model enables it; switched off, every sleeper wakes (with zero velocity).
  void set_freeze_active(bool on);
  bool freeze_active() const { return freeze_.active(); }
  std::size_t asleep_count() const { return Freeze::asleep_count(p_); }
  // The law set the pair and wall loops were instantiated for (tests: a linear scene never runs Hertz).
  Features dispatched_features() const { return dispatched_; }

  // Checkpoint support: the contact histories by id, and their restoration (forces a rebuild at the next
  // step).
  std::vector<PairHistoryRecord> export_pair_history() const;
  // The same records one at a time, in the same order, without a copy of them all (a checkpoint streams them
  // column by column: at 105,000 particles the copy was 20 MB of a 70 MB peak): pair_history_order() gives
  // each in-contact pair's place in the pair list, pair_history_record() reads one.
  std::vector<PairHistorySlot> pair_history_order() const { return pairs_.history_order(p_); }
  PairHistoryRecord pair_history_record(PairHistorySlot s) const { return pairs_.record(p_, s); }
  std::vector<WallHistoryRecord> export_wall_history() const { return wall_contacts_.export_history(p_); }
  ListReference list_reference() const;
  // By value: a moved-in table or history list is used in place (a resume's peak memory). `list`: the saved
  // run's ListReference (null, as from an older checkpoint, or not valid for these particles: the list is
  // built from the positions now, which changes nothing unless the freeze is on).
  void import_state(ParticleStore particles, double time_s, std::uint64_t steps, const RemovalTally& removed,
                    std::vector<PairHistoryRecord> pairs, const std::vector<WallHistoryRecord>& walls,
                    const ListReference* list = nullptr);
  // Removes particles that left the domain now (normally done at rebuilds), so a finished run's particle set
  // does not depend on when its last rebuild happened.
  void remove_escaped();

  // Whether the pair of stable ids (a, b) is in the current pair list (for tests).
  bool in_pair_list(std::uint64_t id_a, std::uint64_t id_b) const { return pairs_.listed(p_, id_a, id_b); }
  // Pair history access for tests: the history of the pair of stable ids (a, b), or nullptr.
  const ContactHistory* pair_history(std::uint64_t id_a, std::uint64_t id_b) const {
    return pairs_.history(p_, id_a, id_b);
  }

 private:
  // The stages of the step, in its order (step()): the first half-kick and drift, the bodies' motion, a
  // rebuild or a removal between rebuilds, the forces (pairs, then walls, gather and second half-kick), the
  // freeze's decisions.
  // What the drift leaves for the step: the rebuild trigger's largest measure, whether a particle left, the
  // smallest id of a particle with a non-finite state and of one too fast (UINT64_MAX: none).
  struct DriftOutcome {
    double max_d2 = 0.0;
    bool escaped = false;
    std::uint64_t nan_id = UINT64_MAX, fast_id = UINT64_MAX;
  };
  DriftOutcome kick_drift();  // runtime/engine/kick_drift.cpp
  double move_walls(double dt);
  // from_reference: list from x_at_rebuild_ and half_skin_ as they are (a resume's ListReference), not
  // from the positions now; no reorder.
  void rebuild(bool from_reference = false);
  void compute_forces(bool update_history);
  void apply_deferred_kick();

  bool adopt_list_reference(const ListReference& list);
  void assign_half_skins();
  void refresh_wall_candidates();
  // Removal (Removal selects and tallies): the particles' fields and the wall rows follow the survivors.
  bool remove_escaped_particles();
  void remove_escaped_in_place();  // between rebuilds: the pair list is compacted, not rebuilt
  [[noreturn]] void throw_interpenetration(std::uint64_t id) const;
  [[noreturn]] void throw_non_finite_force(std::uint64_t id) const;
  [[noreturn]] void throw_non_finite_motion(std::uint64_t id) const;  // after the drift of step steps_ + 1
  [[noreturn]] void throw_too_fast(std::uint64_t id) const;           // the speed guard, same step

  Device& dev_;
  SystemModel model_;
  ParticleStore p_;
  std::vector<WallBody> walls_;
  CellList cells_;
  // The rooms, each with its own state.
  PairContacts pairs_;
  WallContacts wall_contacts_;
  Freeze freeze_;
  Removal removal_;
  // The drift's runs of consecutive particles (first, count) without the freeze: fixed blocks of kDriftRun
  std::vector<std::pair<std::uint32_t, std::uint32_t>> drift_runs_;
  std::vector<double> drift_measure_, drift_run_max_;  // kick_drift's scratch: [N], [runs]
  std::vector<Vec3> x_at_rebuild_;
  // Per-particle skins: each particle's half-skin h_i from the last rebuild and h_i^2 (the step's trigger:
  // a rebuild when a particle moved h_i), the largest allowed (capped by the periodic lengths).
  std::vector<double> half_skin_, half_skin2_;
  double max_half_skin_ = 0.0, half_skin_max_now_ = 0.0;  // allowed; the largest at the last rebuild
  // The particle fields' permutation buffers, kept from one reorder or removal to the next.
  struct FieldScratch {
    std::vector<Vec3> vec3;
    std::vector<double> f64;
    std::vector<std::uint32_t> u32;
    std::vector<std::uint64_t> u64;
    std::vector<std::uint8_t> u8;
    std::vector<std::uint8_t>& scratch_for(const std::vector<std::uint8_t>&) { return u8; }
    std::vector<Vec3>& scratch_for(const std::vector<Vec3>&) { return vec3; }
    std::vector<double>& scratch_for(const std::vector<double>&) { return f64; }
    std::vector<std::uint32_t>& scratch_for(const std::vector<std::uint32_t>&) { return u32; }
    std::vector<std::uint64_t>& scratch_for(const std::vector<std::uint64_t>&) { return u64; }
  };
  FieldScratch scratch_;
  // this step's forces leave out the sleepers (a freeze step that is no check step)
  bool skip_sleepers_ = false;
  // The last step's second half-kick is deferred: the velocities lack it until the next drift (which kicks
  // twice) or complete_kick(). Only on a step that is no freeze check (the check reads the velocities).
  bool kick_pending_ = false;
  bool defer_this_kick_ = false;  // this step's walls pass defers its kick (set by step())
  double time_ = 0.0;
  std::uint64_t steps_ = 0, rebuilds_ = 0, particle_steps_ = 0;
  std::size_t pair_count_max_ = 0;
  bool need_rebuild_ = true;
  KernelTimers timers_;
  Features dispatched_{};  // the instantiation the pair and wall passes run
};

// Pair-parameter table of a single material.
std::vector<ContactParams> single_material_table(const ContactParams& p);

}  // namespace spreadsim
