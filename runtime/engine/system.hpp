// The DEM system: model (immutable scene-derived parameters) and state (particles, pair list with contact
// history, wall history, time), advanced by velocity Verlet on the device. Forces accumulate per particle in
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
#include "runtime/engine/neighbors.hpp"
#include "runtime/engine/particles.hpp"
#include "runtime/engine/walls.hpp"
#include "runtime/errors.hpp"

namespace spreadsim {

// The freeze of settled particles (numerics.freeze; physics.md's approximation, on by default since its error
// was measured). Every check_every steps all forces are evaluated in full and each particle decides, from
// that state alone (so any thread count decides alike): an awake particle falls asleep when it has been slow
// (|v| and |w| r below speed_m_s) for quiet_checks checks in a row, its net force would not make it that fast
// within a check interval, every listed partner is slow, and no moving body comes within body_margin_m; a
// sleeper wakes when any of these fails (a partner only when faster than wake_speed_m_s: the vibrations of a
// soft bed would otherwise wake it all). A sleeper is held still (velocities exactly zero): the integrator,
// its walls and its gather skip it, and so do the pairs between two sleepers, except on check steps and
// load-recording steps (full evaluation).
struct FreezeModel {
  bool enabled = false;
  double speed_m_s = 1e-3;
  double wake_speed_m_s = 1e-2;  // a sleeper wakes for a listed partner faster than this (>= speed_m_s)
  std::uint32_t quiet_checks = 40;
  std::uint32_t check_every = 25;
  double body_margin_m = 0.0;  // includes the distance a body can move between two checks
};

// What the pair list was built from: the particles' positions at the last rebuild and, with per-particle
// skins, their half-skins then (store order; empty with uniform skins), and whether a rebuild is due at the
// next step. A resumed run that lists from it holds the pairs the run it continues held and rebuilds at the
// same steps: the freeze's decisions read the listed partners, so with the freeze the list is state.
struct ListReference {
  std::vector<Vec3> x_at_rebuild;
  std::vector<double> half_skin;
  bool rebuild_pending = false;
};

// Immutable parameters of a run.
struct SystemModel {
  double dt_s = 5e-7;
  Vec3 gravity{0.0, 0.0, -9.81};  // the scene default (kDefaultGravity_m_s2); set from numerics.gravity
  PeriodicBox box;
  double skin_m = 8.1e-6;
  // Per-particle skins (numerics.skin_mode = "per_particle", kernels/binning/skins.hpp): at each rebuild a
  // particle's half-skin is the travel of skin_target_steps steps at its speed, within
  // [skin_m / 2, skin_max_m / 2], so the few fast particles do not force a rebuild every few steps. Off:
  // skin_m for all.
  bool per_particle_skins = false;
  double skin_target_steps = 50.0;
  double skin_max_m = 4.0 * 8.1e-6;
  int reorder_every = 1;  // reorder particles into cell order every N rebuilds (0: never)
  int material_count = 1;
  std::vector<ContactParams> pair_params;  // [material_count^2], symmetric
  Features features;              // normal law and optional terms compiled into the pair and wall loops
  double adhesion_reach_m = 0.0;  // largest adhesion cut-off gap of any pair or wall (0 without adhesion)
  // Removal: particles beyond these bounds are removed before the forces of the step they leave, and counted
  // by cause (RemovalCause). A particle beyond bed_end_x whose centre is below drop_z has fallen off the
  // bed's end.
  Vec3 keep_lo{-1e300, -1e300, -1e300};
  Vec3 keep_hi{1e300, 1e300, 1e300};
  double bed_end_x = 1e300;
  double drop_z = -1e300;
  // A particle removed behind this x (not over the top) left behind the reservoir's rear wall.
  double reservoir_rear_x = -1e300;
  bool outside(const Vec3& x) const {
    return !(x.x >= keep_lo.x && x.x <= keep_hi.x && x.y >= keep_lo.y && x.y <= keep_hi.y &&
             x.z >= keep_lo.z && x.z <= keep_hi.z) ||
           (x.x > bed_end_x && x.z < drop_z);
  }
  double max_overlap_fraction = 1.0;  // guard: overlap / smaller radius beyond this is interpenetration
  double max_speed_m_s = 0.0;    // guard: a particle faster than this is a numerical failure (0: no guard)
  double speed_scale_m_s = 0.0;  // the scene's fastest physical speed (walls, free fall); 0: unknown
  FreezeModel freeze;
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

// Why a particle left the simulation (the keys of /summary's ejected_* counts).
// Codes are stable (result files store them): a new cause takes the next code.
enum class RemovalCause : int { BedEnd = 0, Top = 1, Other = 2, BehindReservoir = 3 };
inline constexpr int kRemovalCauses = 4;
inline constexpr const char* kRemovalCauseNames[kRemovalCauses] = {"bed_end", "top", "other",
                                                                   "behind_reservoir"};
// One removed particle: which, when, where and why (result.h5's /removed). The counts say how much powder
// left; the log says where, so a cause such as "other" can be traced to the wall or the corner it left by.
struct RemovalRecord {
  std::uint64_t id = 0;
  double time_s = 0.0;
  Vec3 position_m{}, velocity_m_s{};
  double radius_m = 0.0;
  RemovalCause cause = RemovalCause::Other;
};
struct RemovalTally {
  std::array<std::uint64_t, kRemovalCauses> count{};
  std::array<double, kRemovalCauses> mass_kg{};
  // In the order of removal (a run resumed from an older build's checkpoint lacks the earlier ones).
  std::vector<RemovalRecord> log;
  std::uint64_t total_count() const {
    std::uint64_t n = 0;
    for (std::uint64_t c : count) n += c;
    return n;
  }
  double total_mass_kg() const {
    double m = 0.0;
    for (double c : mass_kg) m += c;  // in cause order: the same sum on every run
    return m;
  }
};

// Overlap depths of the current contacts relative to the smaller radius (particle pairs and walls).
struct OverlapStatistics {
  double max = 0.0, p999 = 0.0;  // the largest and the 99.9th percentile
  std::uint64_t contacts = 0, above_0_2 = 0;
};

struct WallLoad {
  Vec3 force{};   // total force exerted by the particles on the body [N]
  Vec3 torque{};  // about the body's centre [N m]
};

// Exact, order-independent sums for the wall loads: 128-bit fixed point with 2^-100 resolution (about 1e-30 N
// or N m; range 1e8). Integer addition is associative, so a load does not depend on the particle order (which
// changes with reordering) or the chunking: tool force series are bitwise reproducible, also after a restart.
struct FixedVec3 {
  __int128 x = 0, y = 0, z = 0;
  static __int128 fixed(double v) { return static_cast<__int128>(std::ldexp(v, 100)); }
  void add(Vec3 v) {
    x += fixed(v.x);
    y += fixed(v.y);
    z += fixed(v.z);
  }
  void add(const FixedVec3& o) {
    x += o.x;
    y += o.y;
    z += o.z;
  }
  Vec3 value() const {
    return {std::ldexp(static_cast<double>(x), -100), std::ldexp(static_cast<double>(y), -100),
            std::ldexp(static_cast<double>(z), -100)};
  }
};

// Contact history keyed by stable ids: what a checkpoint stores (the pair list itself is rebuilt on load;
// trajectories do not depend on when the list is rebuilt).
struct PairHistoryRecord {
  std::uint64_t id_a = 0, id_b = 0;  // id_a: the owner (larger particle; ties: smaller id)
  ContactHistory history;
};
// Where an in-contact pair lives in the pair list (owner row, slot), with its stable-id key.
struct PairHistorySlot {
  std::uint64_t key = 0;
  std::uint32_t row = 0, slot = 0;
};
struct WallHistoryRecord {
  std::uint64_t id = 0;
  std::uint32_t body = 0;
  ContactHistory history;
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
  // The loads of the last step run with record_loads on (the default; the runner switches it on only for the
  // steps whose loads it samples: the exact fixed-point sums are then skipped on the others).
  const std::vector<WallLoad>& wall_loads() const { return wall_loads_; }
  void set_record_loads(bool on) { record_loads_ = on; }
  bool record_loads() const { return record_loads_; }
  const KernelTimers& timers() const { return timers_; }
  void restore_timers(const KernelTimers& t) { timers_ = t; }  // a resumed run's, from its checkpoint
  Device& device() const { return dev_; }                      // its per-label launch times (kernel_times)
  std::uint64_t rebuilds() const { return rebuilds_; }
  std::uint64_t removal_compactions() const { return removal_compactions_; }
  std::size_t pair_count() const { return pairs_.pairs(); }
  // The longest pair list of the run (a resumed run's includes its earlier segments' when the checkpoint
  // carried them): with the particle count, what sizes the memory.
  std::size_t pair_count_max() const { return pair_count_max_; }
  // A resumed run's counts from its checkpoint (after import_state: its own rebuild is the resume's, not the
  // run's, and is not counted).
  void restore_counters(std::uint64_t rebuilds, std::uint64_t removal_compactions,
                        std::size_t pair_count_max) {
    rebuilds_ = rebuilds;
    removal_compactions_ = removal_compactions;
    pair_count_max_ = std::max(pair_count_max_, pair_count_max);
  }
  std::size_t contact_count() const;  // overlapping particle pairs
  std::uint64_t removed_count() const { return removed_.total_count(); }
  double removed_mass_kg() const { return removed_.total_mass_kg(); }
  const RemovalTally& removed() const { return removed_; }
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
  // The pair kernel: SIMD lanes (kernels/laws/contact_lanes.hpp) where the scene allows them (the linear law,
  // one material), else the scalar loop. Bitwise the same trajectory either way; the switch is for tests and
  // benchmarks.
  void set_pair_lanes(bool on);
  // Whether the freeze's sleepers are left out by lists (the default: the drift and the walls pass visit the
  // awake particles, the pair loop skips the rows between sleepers alone) or each particle and pair is
  // visited and tested: the same trajectory, bit for bit (for the tests).
  void set_awake_lists(bool on) { awake_lists_wanted_ = on; }
  // Whether a step's second half-kick waits for the next step's drift, which then kicks twice with the same
  // force (the default: the walls pass neither reads nor writes the velocities), or is done at the step's
  // end. The same trajectory and the same state for every reader, bit for bit (for the tests and benchmarks).
  void set_deferred_kick(bool on) {
    complete_kick();
    defer_kick_wanted_ = on;
  }
  // Applies a deferred second half-kick now (every accessor of the state does): half_kick with the force the
  // step ended with, as the step would have done it; the next drift then kicks once.
  void complete_kick() const {
    if (kick_pending_) const_cast<System*>(this)->apply_deferred_kick();
  }
  bool kick_pending() const { return kick_pending_; }
  bool pair_lanes() const { return pair_lanes_on_; }
  // Neighbour skins (SystemModel::per_particle_skins); for benchmarks, also mid-run (the trajectory does not
  // depend on them).
  void set_skins(bool per_particle, double target_steps, double skin_max_m);
  // The freeze runs only while active (the runner switches it on for the stages that move a tool) and only if
  // the model enables it; switched off, every sleeper wakes (with zero velocity).
  void set_freeze_active(bool on);
  bool freeze_active() const { return freeze_active_; }
  std::size_t asleep_count() const;
  // The law set the pair and wall loops were instantiated for (tests: a linear scene never runs Hertz).
  Features dispatched_features() const { return dispatched_; }

  // Checkpoint support: the contact histories by id, and their restoration (forces a rebuild at the next
  // step).
  std::vector<PairHistoryRecord> export_pair_history() const;
  // The same records one at a time, in the same order, without a copy of them all (a checkpoint streams them
  // column by column: at 105,000 particles the copy was 20 MB of a 70 MB peak): pair_history_order() gives
  // each in-contact pair's place in the pair list, pair_history_record() reads one.
  std::vector<PairHistorySlot> pair_history_order() const;
  PairHistoryRecord pair_history_record(PairHistorySlot s) const {
    return {p_.id[s.row], p_.id[pairs_.other[s.slot]], pair_hist_[s.slot]};
  }
  std::vector<WallHistoryRecord> export_wall_history() const;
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
  bool in_pair_list(std::uint64_t id_a, std::uint64_t id_b) const;
  // Pair history access for tests: the history of the pair of stable ids (a, b), or nullptr.
  const ContactHistory* pair_history(std::uint64_t id_a, std::uint64_t id_b) const;

 private:
  // from_reference: list from x_at_rebuild_ and half_skin_ as they are (a resume's ListReference), not
  // from the positions now; no reorder.
  void rebuild(bool from_reference = false);
  bool adopt_list_reference(const ListReference& list);
  bool remove_escaped_particles();
  void remove_escaped_in_place();
  [[noreturn]] void throw_interpenetration(std::uint64_t id) const;
  [[noreturn]] void throw_non_finite_force(std::uint64_t id) const;
  [[noreturn]] void throw_non_finite_motion(std::uint64_t id) const;  // after the drift of step steps_ + 1
  [[noreturn]] void throw_too_fast(std::uint64_t id) const;           // the speed guard, same step
  // What the drift leaves for the step: the rebuild trigger's largest measure, whether a particle left, the
  // smallest id of a particle with a non-finite state and of one too fast (UINT64_MAX: none).
  struct DriftOutcome {
    double max_d2 = 0.0;
    bool escaped = false;
    std::uint64_t nan_id = UINT64_MAX, fast_id = UINT64_MAX;
  };
  DriftOutcome kick_drift();                       // runtime/engine/kick_drift.cpp
  static constexpr std::uint32_t kDriftRun = 512;  // particles a run of the drift holds at most
  // The drift's runs of consecutive particles (first, count): fixed blocks, or the awake particles' runs
  std::vector<std::pair<std::uint32_t, std::uint32_t>> drift_runs_, awake_runs_;
  std::vector<double> drift_measure_, drift_run_max_;  // kick_drift's scratch: [N], [runs]
  double move_walls(double dt);
  void clear_load_buffers(std::size_t chunks);
  void apply_skin_loads();                  // the deformable skins' nodal loads from this step's contacts
  void sum_wall_loads(std::size_t chunks);  // wall_loads_ from the chunks' exact sums
  // f(i, j, d, dist) for every listed pair: d = x_j - x_i (minimum image), dist = |d| (diagnostics, serial).
  template <class F>
  void for_each_listed_pair(F&& f) const;
  void remember_active_pairs();  // rebuild, before the list changes: the old contacts by owner row
  void carry_pair_histories();   // rebuild, after the new list
  void prepare_pair_buffers();   // rebuild: the new list's per-pair buffers
  void refresh_wall_candidates();
  // The wall slots follow their particles when the store is permuted or compacted: row k becomes row src[k].
  void gather_wall_rows(const std::vector<std::uint32_t>& src);
  // The two above fill the rebuild buffers (rb_.wall_*) and then swap them in: sized for n particles,
  // the slots laid out from rb_.wall_slot_count, and finally exchanged with the live rows.
  void size_wall_row_buffers(std::size_t n);
  void lay_out_wall_slots();
  void swap_in_wall_rows();
  void freeze_check();
  void compute_forces(bool update_history);
  template <Features kF>
  void pair_forces();
  template <Features kF>
  void pair_forces_lanes();
  struct PairSweep;  // the row walk and range test both pair loops share
  void dispatch_pair_kernel();
  template <Features kF>
  void wall_forces_and_gather(bool second_kick);

  Device& dev_;
  SystemModel model_;
  ParticleStore p_;
  std::vector<WallBody> walls_;
  CellList cells_;
  PairList pairs_;
  std::vector<ContactHistory> pair_hist_;  // [pairs] in pair-list order
  // [pairs] kPairInteracting: within interaction range at the last evaluation; kPairInContact: overlapping
  // (history kept)
  std::vector<std::uint8_t> pair_active_;
  static constexpr std::uint8_t kPairInteracting = 1, kPairInContact = 2;
  struct PairReverse {
    Vec3 force;   // on the non-owner
    Vec3 torque;  // on the non-owner
  };
  struct OwnerSum {
    Vec3 force, torque;
  };
  // [pairs] in reverse-row order (zero when not interacting); during a rebuild, from remember_active_pairs to
  // prepare_pair_buffers, it holds the old contacts' springs instead
  std::vector<PairReverse> pair_rev_out_;
  std::vector<std::uint32_t> pair_rev_pos_;  // [pairs] pair -> its position in the reverse rows
  std::vector<OwnerSum> owner_sum_;          // [N] each owner's sum over its row
  std::vector<PairConstants> pair_const_;    // [pairs] sqrt(m_eff), R_eff of each pair
  std::vector<std::uint32_t>
      pair_owner_;  // [pairs] the owner i of each pair (only with the freeze: partners via reverse rows)
  // Wall contacts, sparse: one slot per candidate (particle, body), rows in particle order, slots in body
  // order; the slot of body b of particle i is wall_row_[i] + popcount(wall_mask_[i] below bit b). A body
  // that stops being a candidate loses its slot (the contact has opened: its history restarts).
  std::vector<std::uint32_t> wall_mask_;   // [N] candidate bodies of each particle (bit b = walls_[b])
  std::vector<std::uint32_t> wall_row_;    // [N + 1] first slot of each particle
  std::vector<ContactHistory> wall_hist_;  // [slots]
  std::vector<std::uint8_t> wall_active_;  // [slots] 1 while touching
  std::vector<Vec3> x_at_rebuild_;
  // Per-particle skins: each particle's half-skin h_i from the last rebuild and h_i^2 (the step's trigger:
  // a rebuild when a particle moved h_i), the largest allowed (capped by the periodic lengths).
  std::vector<double> half_skin_, half_skin2_;
  double max_half_skin_ = 0.0, half_skin_max_now_ = 0.0;  // allowed; the largest at the last rebuild
  void assign_half_skins();
  std::vector<Vec3> wall_centre_at_rebuild_;
  std::vector<WallLoad> wall_loads_;
  struct FixedLoad {
    FixedVec3 force, torque;
  };
  std::vector<FixedLoad> chunk_loads_;  // [chunks x walls]
  struct SkinLoad {
    std::uint64_t id;  // of the particle
    std::uint32_t body;
    int segment;
    double xi;
    Vec3 force;  // on the skin
  };
  std::vector<std::vector<SkinLoad>> skin_loads_;  // [chunks]: contact reactions for deformable bodies
  // Buffers of the rebuild, kept from one rebuild to the next (their contents are rewritten every time).
  struct RebuildScratch {
    // The old contacts while a rebuild carries them over (remember_active_pairs to carry_pair_histories), in
    // rows by owner in the partners' id order: the rows' starts (old owner index), an owner id's old index,
    // each contact's partner id and stick flags (bit 0 tangential, 1 rolling); the springs lie in the
    // reverse-share buffer (dead until prepare_pair_buffers refills it).
    std::vector<std::uint32_t> old_row_start, old_index_of_id, old_partner;
    std::vector<std::uint8_t> old_stuck;
    std::vector<std::uint32_t> keep, new_index, pair_map;  // a removal: survivors, their new indices, pairs
    std::vector<ContactHistory> wall_hist;
    std::vector<std::uint8_t> wall_active;
    std::vector<std::uint32_t> wall_mask, wall_row, wall_slot_count;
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
  RebuildScratch rb_;
  bool has_skin_ = false;
  bool record_loads_ = true;
  bool freeze_active_ = false;
  // this step's forces leave out the sleepers (a freeze step that is no check step)
  bool skip_sleepers_ = false;
  // The freeze's lists, valid until the flags (freeze_check) or the indices and rows (a rebuild, a removal)
  // change, then rebuilt when next needed: the awake particles (the only ones the drift and, on a step that
  // leaves out the sleepers and records no loads, the walls pass visit) and the rows such a step walks (an
  // awake owner's, or a sleeper's with an awake partner: the rows between sleepers alone are skipped whole).
  // Ascending, so every sum keeps its order.
  std::vector<std::uint32_t> awake_, walk_rows_;
  std::vector<std::uint8_t> awake_flag_;  // [N] scratch of refresh_awake_lists
  bool awake_lists_stale_ = true;
  // off: every particle and row is visited and its sleepers skipped one by one (the tests' reference)
  bool awake_lists_wanted_ = true;
  void refresh_awake_lists();
  void apply_deferred_kick();
  // The last step's second half-kick is deferred: the velocities lack it until the next drift (which kicks
  // twice) or complete_kick(). Only on a step that is no freeze check (the check reads the velocities).
  bool kick_pending_ = false, defer_kick_wanted_ = true;
  bool defer_this_kick_ = false;  // this step's walls pass defers its kick (set by step())
  // The rows this step's pair loop walks, the particles this step's walls pass visits: null for all of them,
  // in order (the drift visits awake_runs_).
  const std::uint32_t* walked_rows() const {
    return skip_sleepers_ && awake_lists_wanted_ ? walk_rows_.data() : nullptr;
  }
  const std::uint32_t* wall_pass_particles() const {
    return skip_sleepers_ && awake_lists_wanted_ && !record_loads_ ? awake_.data() : nullptr;
  }
  std::vector<std::uint8_t> freeze_next_;         // freeze_check: the decisions, applied after all are taken
  static constexpr std::size_t kWallChunk = 256;  // particles per chunk of the walls-and-gather pass
  double time_ = 0.0;
  std::uint64_t steps_ = 0, rebuilds_ = 0, particle_steps_ = 0;
  std::uint64_t removal_compactions_ = 0;  // removals between rebuilds (remove_escaped_in_place)
  std::size_t pair_count_max_ = 0;
  RemovalTally removed_;
  bool need_rebuild_ = true;
  KernelTimers timers_;
  using PairFn = void (System::*)();
  using WallFn = void (System::*)(bool);
  PairFn pair_fn_ = nullptr;
  WallFn wall_fn_ = nullptr;
  Features dispatched_{};  // the instantiation pair_fn_ and wall_fn_ point to
  bool pair_lanes_wanted_ = true, pair_lanes_on_ = false;
};

// Pair-parameter table of a single material.
std::vector<ContactParams> single_material_table(const ContactParams& p);

}  // namespace spreadsim
