#include "runtime/engine/system.hpp"

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>

#include "kernels/binning/cells.hpp"
#include "kernels/binning/skins.hpp"
#include "kernels/integrate/verlet.hpp"
#include "kernels/laws/contact_lanes.hpp"
#include "runtime/engine/fem_skin.hpp"
#include "runtime/engine/kept_buffers.hpp"
#include "runtime/hash.hpp"

namespace spreadsim {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// v becomes v[order[0]], v[order[1]], ...: a reordering (order a permutation) or a removal (order the
// survivors, ascending). tmp is a kept buffer: after the swap it holds v's old storage, reused by the next
// field of its type (no fresh zero-filled temporary per field, rebuild and removal).
template <class T>
void permute(std::vector<T>& v, const std::vector<std::uint32_t>& order, std::vector<T>& tmp, Device& dev,
             const char* label = "reorder.permute") {
  tmp.resize(order.size());
  dev.launch(
      label, order.size(), [&](std::size_t k) { tmp[k] = v[order[k]]; }, 4096);
  v.swap(tmp);
}

std::uint64_t pair_key(std::uint64_t a, std::uint64_t b) { return a < b ? (a << 32) | b : (b << 32) | a; }

// Faults found inside kernels: the smallest offending stable id (deterministic whatever the threads).
struct FaultFlags {
  static void record(std::atomic<std::uint64_t>& slot, std::uint64_t id) {
    std::uint64_t cur = slot.load(std::memory_order_relaxed);
    while (id < cur && !slot.compare_exchange_weak(cur, id, std::memory_order_relaxed)) {
    }
  }
};

}  // namespace

std::vector<ContactParams> single_material_table(const ContactParams& p) { return {p}; }

System::System(Device& device, SystemModel model, ParticleStore particles, std::vector<WallBody> walls)
    : dev_(device), model_(std::move(model)), p_(std::move(particles)), walls_(std::move(walls)) {
  const std::size_t m = static_cast<std::size_t>(model_.material_count);
  if (model_.material_count < 1 || model_.pair_params.size() != m * m)
    throw std::logic_error("System: pair parameter table must hold material_count^2 entries");
  if (!(model_.dt_s > 0.0) || !std::isfinite(model_.dt_s)) throw InputError("System: time step must be > 0");
  if (!(model_.skin_m >= 0.0)) throw std::logic_error("System: neighbour skin must be >= 0");
  double r_max = 0.0;
  for (std::size_t i = 0; i < p_.size(); ++i) {
    r_max = std::max(r_max, p_.radius[i]);
    if (p_.material[i] >= m) throw std::logic_error("System: particle material index out of range");
    if (p_.id[i] >= (std::uint64_t{1} << 32)) throw InputError("System: particle ids must be < 2^32");
  }
  p_.for_each_field([&](const char* name, const auto& field) {
    if (field.size() != p_.size())
      throw std::logic_error(std::string("System: particle field '") + name + "' has " +
                             std::to_string(field.size()) + " rows, not " + std::to_string(p_.size()));
  });
  if (model_.freeze.enabled &&
      (model_.freeze.check_every < 1 || !(model_.freeze.speed_m_s > 0.0) ||
       !(model_.freeze.wake_speed_m_s >= model_.freeze.speed_m_s) || !(model_.freeze.body_margin_m >= 0.0)))
    throw std::logic_error("System: freeze needs check_every >= 1, a speed > 0 and a body margin >= 0");
  if (walls_.size() > 32) throw InputError("System: at most 32 wall bodies");
  for (const auto& w : walls_) has_skin_ = has_skin_ || w.shape == WallShape::Deformable;
  for (const auto& w : walls_)
    if (w.params.size() != m)
      throw std::logic_error("System: wall '" + w.name + "' lacks material parameters");
  const double reach = 2.0 * r_max + model_.adhesion_reach_m + model_.skin_m;
  const std::array<double, 3> L{model_.box.length.x, model_.box.length.y, model_.box.length.z};
  for (int a = 0; a < 3; ++a) {
    if (model_.box.periodic[a] && !(L[a] > 2.0 * reach)) {
      std::ostringstream os;
      os << "System: periodic length " << L[a] << " m along axis "
         << "xyz"[a] << " must exceed twice the neighbour reach (2 x " << reach
         << " m = 2 r_max + adhesion cut-off + skin)";
      throw InputError(os.str());
    }
  }
  set_skins(model_.per_particle_skins, model_.skin_target_steps, model_.skin_max_m);
  // Dispatch once: every combination of normal law and optional terms is compiled (the law registry,
  // kernels/laws/registry.hpp), the scene picks one.
  static constexpr auto wall_table =
      dispatch_table([]<Features kF>() { return &System::wall_forces_and_gather<kF>; });
  const std::size_t code = feature_code(model_.features);
  if (code >= kFeatureCodes) throw std::logic_error("System: unknown normal law");
  wall_fn_ = wall_table[code];
  dispatched_ = features_of_code(code);
  dispatch_pair_kernel();
  wall_mask_.assign(p_.size(), 0);  // no candidates yet: the first rebuild finds them
  wall_row_.assign(p_.size() + 1, 0);
  wall_loads_.assign(walls_.size(), WallLoad{});
  for (auto& w : walls_) {
    w.update_pose(time_);
    if (w.shape == WallShape::Deformable) w.update_skin_reach();
  }
  rebuild();
  compute_forces(false);
}

// Per-particle skins: the pair cut-off grows to 2 r_max + a + 2 h_max, which must stay below half of each
// period (one minimum image); the cap costs only rebuilds. Switching keeps the current list: it is valid for
// h_i = skin / 2 (what every particle gets until the next rebuild), and a per-particle list is valid for the
// uniform rule (each h_i >= skin / 2, the wall margins too).
void System::set_skins(bool per_particle, double target_steps, double skin_max_m) {
  if (per_particle && (!(skin_max_m >= model_.skin_m) || !(target_steps > 0.0)))
    throw std::logic_error("System: per-particle skins need skin_max >= skin and target steps > 0");
  model_.per_particle_skins = per_particle;
  model_.skin_target_steps = target_steps;
  model_.skin_max_m = skin_max_m;
  const double h_min = 0.5 * model_.skin_m;
  max_half_skin_ = h_min;
  if (per_particle) {
    double r_max = 0.0;
    for (double r : p_.radius) r_max = std::max(r_max, r);
    double cap = 0.5 * skin_max_m;
    const std::array<double, 3> L{model_.box.length.x, model_.box.length.y, model_.box.length.z};
    for (int a = 0; a < 3; ++a)
      if (model_.box.periodic[a])
        cap = std::min(cap, 0.5 * (1.0 - 1e-9) * (0.5 * L[a] - 2.0 * r_max - model_.adhesion_reach_m));
    max_half_skin_ = std::max(h_min, cap);
  }
  half_skin_.assign(p_.size(), h_min);
  half_skin2_.assign(p_.size(), h_min * h_min);
  half_skin_max_now_ = h_min;
}

void System::run(std::uint64_t steps) {
  for (std::uint64_t s = 0; s < steps; ++s) step();
}

void System::step() {
  const double dt = model_.dt_s;
  auto t0 = Clock::now();
  const std::size_t n = p_.size();
  const bool freezing = freeze_active_;
  const DriftOutcome drifted = kick_drift();
  if (drifted.nan_id != UINT64_MAX) throw_non_finite_motion(drifted.nan_id);
  if (drifted.fast_id != UINT64_MAX) throw_too_fast(drifted.fast_id);
  const double max_d2 = drifted.max_d2;
  time_ += dt;
  ++steps_;
  particle_steps_ += n;
  timers_.integrate += seconds_since(t0);
  // A wall that moved half a skin since the candidates were found invalidates them (not the pair list).
  const double wall_d2 = move_walls(dt);
  const double half_skin = 0.5 * model_.skin_m;
  // A particle that left the domain is removed before this step's forces (by the rebuild), whenever it
  // happens: the trajectory must not depend on when the pair list would otherwise have been rebuilt.
  const double trigger = model_.per_particle_skins ? 0.0 : half_skin * half_skin;
  if (need_rebuild_ || !(max_d2 <= trigger)) {
    rebuild();
  } else {
    if (drifted.escaped) {
      const auto t1 = Clock::now();
      remove_escaped_in_place();
      timers_.history_merge += seconds_since(t1);
    }
    if (!(wall_d2 <= half_skin * half_skin)) {
      const auto t1 = Clock::now();
      refresh_wall_candidates();
      timers_.wall_forces_gather += seconds_since(t1);
    }
  }
  // Freeze: full evaluation on check steps (the decisions need every particle's net force); the sleepers are
  // left out otherwise (their wall loads are still summed on the steps that record them).
  const bool check_step = freezing && steps_ % model_.freeze.check_every == 0;
  skip_sleepers_ = freezing && !check_step;
  defer_this_kick_ = defer_kick_wanted_ && !check_step;
  compute_forces(true);
  skip_sleepers_ = false;
  defer_this_kick_ = false;
  if (check_step) {
    const auto t1 = Clock::now();
    freeze_check();
    timers_.integrate += seconds_since(t1);
  }
}

// The bodies to their poses at the new time (a deformable skin steps under the last contact loads); returns
// the largest squared displacement of a body since the wall candidates were found.
double System::move_walls(double dt) {
  double wall_d2 = 0.0;
  for (std::size_t b = 0; b < walls_.size(); ++b) {
    WallBody& w = walls_[b];
    w.update_pose(time_);
    wall_d2 = std::max(wall_d2, norm2(w.centre - wall_centre_at_rebuild_[b]));
    if (w.shape == WallShape::Deformable) {
      // The skin goes to t + dt under the contact loads of the last evaluation; the particles then meet the
      // new surface (physics.md section 9, one-way-per-step coupling; the skin subcycles if it needs a
      // smaller step).
      const auto t1 = Clock::now();
      w.skin->set_core_pose({w.centre.x, w.centre.z}, w.angle, {w.velocity.x, w.velocity.z}, w.omega);
      w.skin->step(dt);
      w.update_skin_reach();
      timers_.fem += seconds_since(t1);
    }
  }
  return wall_d2;
}

void System::throw_non_finite_motion(std::uint64_t id) const {
  std::ostringstream os;
  os << "step " << steps_ + 1 << ", t = " << time_ + model_.dt_s << " s: particle id " << id
     << ": NaN or Inf in position or velocity; likely cause: time step too large for the contact stiffness";
  throw NumericalFailure(os.str());
}

void System::throw_too_fast(std::uint64_t id) const {
  std::ostringstream os;
  os << "step " << steps_ + 1 << ", t = " << time_ + model_.dt_s << " s: particle id " << id
     << ": speed above " << model_.max_speed_m_s
     << " m/s (the guard: a multiple of the fastest wall speed and the free-fall speed); kinetic energy is "
        "growing without a source; likely cause: time step too large for the contact stiffness or the "
        "adhesion force gradient";
  throw NumericalFailure(os.str());
}

// The deferred second half-kick of the last step (complete_kick): the particles the walls pass would have
// kicked, with the force and torque it left.
void System::apply_deferred_kick() {
  kick_pending_ = false;
  const double half = 0.5 * model_.dt_s;
  const Vec3 g = model_.gravity;
  const bool freezing = freeze_active_;
  dev_.launch(
      "integrate.deferred_kick", p_.size(),
      [&](std::size_t i) {
        if (freezing && p_.asleep[i]) return;
        half_kick(p_.velocity[i], p_.angular_velocity[i], p_.force[i], p_.torque[i], g, p_.inv_mass[i],
                  p_.inv_inertia[i], half);
      },
      4096);
}

void System::set_freeze_active(bool on) {
  complete_kick();  // its particles are those of the freeze as it was
  on = on && model_.freeze.enabled;
  if (freeze_active_ && !on)
    for (std::size_t i = 0; i < p_.size(); ++i) {
      p_.asleep[i] = 0;
      p_.quiet_checks[i] = 0;
    }
  freeze_active_ = on;
  awake_lists_stale_ = true;
}

std::size_t System::asleep_count() const {
  std::size_t c = 0;
  for (std::uint8_t a : p_.asleep) c += a != 0;
  return c;
}

// The freeze decisions (FreezeModel), from the state after this step's full force evaluation. All decisions
// read the state as it is and are applied afterwards, so they do not depend on the order or the threads.
void System::freeze_check() {
  const FreezeModel& fz = model_.freeze;
  const std::size_t n = p_.size(), nw = walls_.size();
  const double interval_s = static_cast<double>(fz.check_every) * model_.dt_s;
  const double vs2 = fz.speed_m_s * fz.speed_m_s;
  const double dv_max = fz.speed_m_s / interval_s;  // the acceleration that reaches the speed in one interval
  const Vec3 g = model_.gravity;
  std::uint32_t moving = 0;  // the bodies in motion now or before the next check, and the deforming skin
  for (std::size_t b = 0; b < nw; ++b)
    if (walls_[b].in_motion(time_, interval_s)) moving |= 1u << b;
  const double wake2 = fz.wake_speed_m_s * fz.wake_speed_m_s;
  auto slower_than = [&](std::size_t j, double v2) {
    return norm2(p_.velocity[j]) < v2 && norm2(p_.angular_velocity[j]) * p_.radius[j] * p_.radius[j] < v2;
  };
  freeze_next_.resize(n);
  dev_.launch(
      "freeze.decide", n,
      [&](std::size_t i) {
        const Vec3 x = p_.position[i];
        const double r = p_.radius[i];
        bool near_body = false;
        for (std::uint32_t mask = moving; mask != 0 && !near_body; mask &= mask - 1)
          near_body =
              walls_[static_cast<std::size_t>(std::countr_zero(mask))].may_reach(x, r + fz.body_margin_m);
        const Vec3 a = p_.inv_mass[i] * p_.force[i] + g;
        const bool would_move =
            !(norm2(a) <= dv_max * dv_max) ||
            !(norm2(p_.torque[i]) * p_.inv_inertia[i] * p_.inv_inertia[i] * r * r <= dv_max * dv_max);
        // Hysteresis: a sleeper wakes for a partner faster than the wake speed (slower approaches show in its
        // force within an interval), an awake particle sleeps only when all its partners are slower than the
        // freeze speed.
        const double partner2 = p_.asleep[i] ? wake2 : vs2;
        bool partners_slow = true;
        for (std::uint32_t k = pairs_.row_start[i], e = pairs_.row_start[i + 1]; k < e && partners_slow; ++k)
          partners_slow = slower_than(pairs_.other[k], partner2);
        for (std::uint32_t q = pairs_.rev_start[i], e = pairs_.rev_start[i + 1]; q < e && partners_slow; ++q)
          partners_slow = slower_than(pair_owner_[pairs_.rev_pair[q]], partner2);
        const bool settled = !near_body && !would_move && partners_slow;
        if (p_.asleep[i]) {
          freeze_next_[i] = settled;
        } else {
          const bool quiet = slower_than(i, vs2) && !would_move;
          const std::uint32_t q = quiet ? std::min(p_.quiet_checks[i] + 1, fz.quiet_checks) : 0;
          p_.quiet_checks[i] = q;  // read by no other particle's decision
          freeze_next_[i] = settled && quiet && q >= fz.quiet_checks;
        }
      },
      512);
  dev_.launch(
      "freeze.apply", n,
      [&](std::size_t i) {
        const bool sleep = freeze_next_[i] != 0;
        if (sleep && !p_.asleep[i]) {
          p_.velocity[i] = {};
          p_.angular_velocity[i] = {};
        }
        if (!sleep && p_.asleep[i]) p_.quiet_checks[i] = 0;
        p_.asleep[i] = sleep;
      },
      4096);
  awake_lists_stale_ = true;
}

void System::compute_forces(bool update_history) {
  // The first evaluation (at set-up) must not advance the springs: it runs on copies of the histories. The
  // activity flags stay as evaluated (a contact flagged with a fresh history is a fresh contact), so the
  // reverse slots they describe stay consistent.
  std::vector<ContactHistory> saved_pairs, saved_walls;
  if (!update_history) {
    saved_pairs = pair_hist_;
    saved_walls = wall_hist_;
  }
  auto t0 = Clock::now();
  if (skip_sleepers_ && awake_lists_wanted_ && awake_lists_stale_) refresh_awake_lists();
  (this->*pair_fn_)();
  timers_.pair_forces += seconds_since(t0);
  t0 = Clock::now();
  (this->*wall_fn_)(update_history);
  timers_.wall_forces_gather += seconds_since(t0);
  if (!update_history) {
    pair_hist_ = std::move(saved_pairs);
    wall_hist_ = std::move(saved_walls);
  }
}

// The freeze's lists (see awake_): one parallel pass for the flags, then the ascending lists.
void System::refresh_awake_lists() {
  const std::size_t n = p_.size();
  awake_flag_.resize(n);
  const std::uint8_t* __restrict asleep = p_.asleep.data();
  const std::uint32_t* __restrict row = pairs_.row_start.data();
  const std::uint32_t* __restrict other = pairs_.other.data();
  std::uint8_t* __restrict flag = awake_flag_.data();
  constexpr std::uint8_t kAwake = 1, kWalk = 2;
  const bool rows_known = pairs_.row_start.size() == n + 1;  // else no rows yet: the first rebuild is due
  dev_.launch(
      "freeze.awake_lists", n,
      [&](std::size_t i) {
        if (!rows_known) {
          flag[i] = (asleep[i] ? 0 : kAwake) | kWalk;
          return;
        }
        bool walk = !asleep[i];
        for (std::uint32_t k = row[i], e = row[i + 1]; k < e && !walk; ++k) walk = !asleep[other[k]];
        flag[i] = (asleep[i] ? 0 : kAwake) | (walk ? kWalk : 0);
      },
      1024);
  awake_.clear();
  walk_rows_.clear();
  awake_runs_.clear();
  for (std::size_t i = 0; i < n; ++i) {
    if (flag[i] & kAwake) {
      // the drift's runs: consecutive awake particles, at most kDriftRun to a run
      const auto k = static_cast<std::uint32_t>(i);
      if (awake_runs_.empty() || awake_runs_.back().first + awake_runs_.back().second != k ||
          awake_runs_.back().second == kDriftRun)
        awake_runs_.push_back({k, 0});
      ++awake_runs_.back().second;
      awake_.push_back(k);
    }
    if (flag[i] & kWalk) walk_rows_.push_back(static_cast<std::uint32_t>(i));
  }
  awake_lists_stale_ = false;
}

// The part both pair loops share: the arrays they read and write, as local restrict pointers (the compiler
// may keep them in registers across the history and output stores), and the walk along a row: prefetch, the
// sleeper skip, the minimum image and the range test. A pair that has just left the range gets its history
// and reverse slot reset; every pair goes to the caller with whether it is to be evaluated (row_pairs).
struct System::PairSweep {
  const double Lx, Ly, Lz, hLx, hLy, hLz;
  const bool px, py, pz;
  const double reach;
  const Vec3* __restrict x;
  const double* __restrict r;
  const std::uint32_t* __restrict row;
  const std::uint32_t* __restrict other;
  ContactHistory* __restrict hist;
  std::uint8_t* __restrict state;
  PairReverse* __restrict rev_out;
  const std::uint32_t* __restrict rev_pos;
  const std::uint8_t* __restrict asleep;
  const bool skip_sleepers;
  const std::size_t last_pair;
  static constexpr std::size_t kPrefetchAhead = 8;

  PairSweep(System& s, double reach_m)
      : Lx(s.model_.box.length.x),
        Ly(s.model_.box.length.y),
        Lz(s.model_.box.length.z),
        hLx(0.5 * Lx),
        hLy(0.5 * Ly),
        hLz(0.5 * Lz),
        px(s.model_.box.periodic[0]),
        py(s.model_.box.periodic[1]),
        pz(s.model_.box.periodic[2]),
        reach(reach_m),
        x(s.p_.position.data()),
        r(s.p_.radius.data()),
        row(s.pairs_.row_start.data()),
        other(s.pairs_.other.data()),
        hist(s.pair_hist_.data()),
        state(s.pair_active_.data()),
        rev_out(s.pair_rev_out_.data()),
        rev_pos(s.pair_rev_pos_.data()),
        asleep(s.p_.asleep.data()),
        skip_sleepers(s.skip_sleepers_),
        last_pair(s.pairs_.pairs() > 0 ? s.pairs_.pairs() - 1 : 0) {}

  // The partner k's separation d = x_j - x_i (minimum image) and whether the pair is in range; the prefetch
  // for the pair 8 ahead (later rows too): the loop waits on memory.
  struct Separation {
    std::uint32_t j;
    Vec3 d;
    double dist2, rj;
    bool in_range;
  };
  Separation separation(std::size_t k, Vec3 xi, double ri, const Vec3* __restrict v,
                        const Vec3* __restrict w) const {
    const std::uint32_t j = other[k];
    {
      const std::size_t kp = std::min<std::size_t>(k + kPrefetchAhead, last_pair);
      const std::uint32_t jp = other[kp];
      __builtin_prefetch(&x[jp]);
      __builtin_prefetch(&v[jp]);
      __builtin_prefetch(&w[jp]);
      __builtin_prefetch(&rev_out[rev_pos[kp]], 1);  // its reverse slot, for writing
      // its history's last line (the first is the previous pair's last); the constants' stream needs none
      __builtin_prefetch(reinterpret_cast<const char*>(&hist[kp]) + sizeof(ContactHistory) - 1);
    }
    Vec3 d = x[j] - xi;
    // minimum image (positions are wrapped, so one correction suffices)
    if (px) d.x = d.x > hLx ? d.x - Lx : (d.x < -hLx ? d.x + Lx : d.x);
    if (py) d.y = d.y > hLy ? d.y - Ly : (d.y < -hLy ? d.y + Ly : d.y);
    if (pz) d.z = d.z > hLz ? d.z - Lz : (d.z < -hLz ? d.z + Lz : d.z);
    const double rj = r[j];
    const double cut = ri + rj + reach;
    const double dist2 = norm2(d);
    return {j, d, dist2, rj, dist2 < cut * cut};
  }
  // The pair just separated: its history restarts, its reverse slot returns to zero.
  void reset_pair(std::size_t k) const {
    hist[k] = ContactHistory{};
    state[k] = 0;
    rev_out[rev_pos[k]] = PairReverse{};
  }

  // The walk along row i without a branch on the range test (whether a listed pair is in range is close to
  // a coin toss, and a mispredicted branch costs more than a few stores): every pair goes to
  // candidate(k, s, keep), keep = in range and not between two sleepers (the pair then keeps its history,
  // flags and last forces: nothing changes between sleepers). The lanes write each pair at their batch's end
  // and advance the end by keep. Only the rare resets branch.
  template <class Candidate>
  void row_pairs(std::size_t i, const Vec3* __restrict v, const Vec3* __restrict w,
                 Candidate&& candidate) const {
    const Vec3 xi = x[i];
    const double ri = r[i];
    const bool skip_sleeping_partners = skip_sleepers && asleep[i];
    for (std::uint32_t k = row[i], e = row[i + 1]; k < e; ++k) {
      const Separation s = separation(k, xi, ri, v, w);
      const bool awake = !(skip_sleeping_partners && asleep[s.j]);
      if ((!s.in_range) & awake & (state[k] != 0)) reset_pair(k);
      candidate(k, s, s.in_range & awake);
    }
  }
};

template <Features kF>
void System::pair_forces() {
  const double dt = model_.dt_s;
  const PairSweep sweep(*this, kF.adhesion ? model_.adhesion_reach_m : 0.0);
  const std::size_t m = static_cast<std::size_t>(model_.material_count);
  const ContactParams* __restrict table = model_.pair_params.data();
  const Vec3* __restrict v = p_.velocity.data();
  const Vec3* __restrict w = p_.angular_velocity.data();
  const PairConstants* __restrict pconst = pair_const_.data();
  const std::uint32_t* __restrict mat = p_.material.data();
  const std::uint64_t* __restrict ids = p_.id.data();
  ContactHistory* __restrict hist = pair_hist_.data();
  std::uint8_t* __restrict state = pair_active_.data();
  PairReverse* __restrict rev_out = pair_rev_out_.data();
  const std::uint32_t* __restrict rev_pos = pair_rev_pos_.data();
  OwnerSum* __restrict own = owner_sum_.data();
  const double max_overlap = model_.max_overlap_fraction;
  std::atomic<std::uint64_t> overlap_id{UINT64_MAX};
  const std::uint32_t* __restrict rows = walked_rows();
  dev_.launch(
      "contacts.pairs", rows ? walk_rows_.size() : p_.size(),
      [&](std::size_t row_index) {
        const std::size_t i = rows ? rows[row_index] : row_index;
        const double ri = p_.radius[i];
        Vec3 F_own{}, T_own{};  // the owner's sum, in row (partner-id) order
        sweep.row_pairs(i, v, w, [&](std::uint32_t k, const PairSweep::Separation& s, bool keep) {
          if (!keep) return;
          const std::uint32_t j = s.j;
          const double rj = s.rj, dist2 = s.dist2;
          Vec3 d = s.d;
          double dist = std::sqrt(dist2);
          if (dist2 == 0.0) {  // coincident centres: push apart along +z rather than divide by zero
            d = {0.0, 0.0, std::numeric_limits<double>::min()};
            dist = std::numeric_limits<double>::min();
          }
          const ContactParams& prm = table[mat[i] * m + mat[j]];
          const ContactKinematics c = pair_kinematics(d, dist, ri, rj, v[i], v[j], w[i], w[j], pconst[k]);
          const ContactForces f = contact_forces<kF>(prm, c, hist[k], dt);
          state[k] = kPairInteracting | (c.gap < 0.0 ? kPairInContact : 0);
          if (-c.gap > max_overlap * rj) FaultFlags::record(overlap_id, std::min(ids[i], ids[j]));
          const Vec3 force = f.contact + f.adhesion;
          const double a_j = rj + 0.5 * c.gap;
          F_own += force;
          T_own += cross(c.lever_i, f.tangential) + f.rolling_moment;
          // The non-owner's share goes to its slot in reverse-row order, so the gather reads it contiguously.
          rev_out[rev_pos[k]] = {-force, cross(a_j * c.n, f.tangential) - f.rolling_moment};
        });
        own[i] = {F_own, T_own};
      },
      128);
  if (const std::uint64_t bad = overlap_id.load(); bad != UINT64_MAX) throw_interpenetration(bad);
}

void System::set_pair_lanes(bool on) {
  pair_lanes_wanted_ = on;
  dispatch_pair_kernel();
}

void System::dispatch_pair_kernel() {
  static constexpr auto scalar_table = dispatch_table([]<Features kF>() { return &System::pair_forces<kF>; });
  static constexpr auto lanes_table = dispatch_table([]<Features kF>() {
    if constexpr (contact_lanes_supported<kF>())
      return &System::pair_forces_lanes<kF>;
    else
      return &System::pair_forces<kF>;
  });
  const std::size_t code = feature_code(dispatched_);
  // The lanes hold one parameter set: a scene of one material.
  pair_lanes_on_ =
      pair_lanes_wanted_ && model_.material_count == 1 && scalar_table[code] != lanes_table[code];
  pair_fn_ = pair_lanes_on_ ? lanes_table[code] : scalar_table[code];
}

// pair_forces with the law in SIMD lanes: the range test and the packing per pair as in pair_forces, the law
// for a batch of kContactLanes contacts at once (contact_lanes), then the results written back in pair
// order. The owner's sums take the same additions in the same order, so every bit is pair_forces'.
template <Features kF>
void System::pair_forces_lanes() {
  const double dt = model_.dt_s;
  const PairSweep sweep(*this, kF.adhesion ? model_.adhesion_reach_m : 0.0);
  const ContactParams prm = model_.pair_params.front();
  const Vec3* __restrict v = p_.velocity.data();
  const Vec3* __restrict w = p_.angular_velocity.data();
  const PairConstants* __restrict pconst = pair_const_.data();
  const std::uint64_t* __restrict ids = p_.id.data();
  const double* __restrict r = p_.radius.data();
  ContactHistory* __restrict hist = pair_hist_.data();
  std::uint8_t* __restrict state = pair_active_.data();
  PairReverse* __restrict rev_out = pair_rev_out_.data();
  const std::uint32_t* __restrict rev_pos = pair_rev_pos_.data();
  OwnerSum* __restrict own = owner_sum_.data();
  const double max_overlap = model_.max_overlap_fraction;
  std::atomic<std::uint64_t> overlap_id{UINT64_MAX};
  const std::uint32_t* __restrict rows = walked_rows();
  dev_.launch_blocks(
      "contacts.pairs", rows ? walk_rows_.size() : p_.size(),
      [&](std::size_t begin, std::size_t end) {
        ContactLanes b;
        std::uint32_t lane_pair[kContactLanes], lane_owner[kContactLanes], lane_other[kContactLanes];
        int count = 0;
        auto run_batch = [&] {
          for (int l = 0; l < count; ++l) {  // the rest of each contact's inputs
            const std::uint32_t k = lane_pair[l], i = lane_owner[l], j = lane_other[l];
            const Vec3 vi = v[i], wi = w[i], vj = v[j], wj = w[j];
            const ContactHistory& h = hist[k];
            b.ri[l] = r[i];
            b.vix[l] = vi.x, b.viy[l] = vi.y, b.viz[l] = vi.z;
            b.vjx[l] = vj.x, b.vjy[l] = vj.y, b.vjz[l] = vj.z;
            b.wix[l] = wi.x, b.wiy[l] = wi.y, b.wiz[l] = wi.z;
            b.wjx[l] = wj.x, b.wjy[l] = wj.y, b.wjz[l] = wj.z;
            b.sqrt_m_eff[l] = pconst[k].sqrt_m_eff, b.r_eff[l] = pconst[k].r_eff;
            b.tx[l] = h.tangential.spring.x, b.ty[l] = h.tangential.spring.y;
            b.tz[l] = h.tangential.spring.z, b.t_stuck[l] = h.tangential.stuck ? 1.0 : 0.0;
            b.rx[l] = h.rolling.spring.x, b.ry[l] = h.rolling.spring.y;
            b.rz[l] = h.rolling.spring.z, b.r_stuck[l] = h.rolling.stuck ? 1.0 : 0.0;
          }
          contact_lanes<kF>(prm, dt, count, b);
          for (int l = 0; l < count; ++l) {
            const std::uint32_t k = lane_pair[l], i = lane_owner[l];
            hist[k] = {{{b.tx[l], b.ty[l], b.tz[l]}, b.t_stuck[l] != 0.0},
                       {{b.rx[l], b.ry[l], b.rz[l]}, b.r_stuck[l] != 0.0}};
            const double gap = b.gap[l];
            state[k] = kPairInteracting | (gap < 0.0 ? kPairInContact : 0);
            if (-gap > max_overlap * b.rj[l])
              FaultFlags::record(overlap_id, std::min(ids[i], ids[lane_other[l]]));
            const Vec3 force{b.fx[l], b.fy[l], b.fz[l]};
            own[i].force += force;
            own[i].torque += Vec3{b.tix[l], b.tiy[l], b.tiz[l]};
            rev_out[rev_pos[k]] = {-force, {b.tjx[l], b.tjy[l], b.tjz[l]}};
          }
          count = 0;
        };
        for (std::size_t row_index = begin; row_index < end; ++row_index) {
          const std::size_t i = rows ? rows[row_index] : row_index;
          own[i] = {};  // the owner's sum, in row (partner-id) order, as the batches come back
          sweep.row_pairs(i, v, w, [&](std::uint32_t k, const PairSweep::Separation& s, bool keep) {
            b.dx[count] = s.d.x, b.dy[count] = s.d.y, b.dz[count] = s.d.z, b.dist2[count] = s.dist2;
            b.rj[count] = s.rj;
            lane_pair[count] = k;
            lane_owner[count] = static_cast<std::uint32_t>(i);
            lane_other[count] = s.j;
            count += keep;
            if (count == kContactLanes) run_batch();
          });
        }
        if (count > 0) run_batch();
      },
      128);
  if (const std::uint64_t bad = overlap_id.load(); bad != UINT64_MAX) throw_interpenetration(bad);
}

template <class F>
void System::for_each_listed_pair(F&& f) const {
  for (std::size_t i = 0; i + 1 < pairs_.row_start.size(); ++i)
    for (std::uint32_t k = pairs_.row_start[i]; k < pairs_.row_start[i + 1]; ++k) {
      const std::uint32_t j = pairs_.other[k];
      Vec3 d = p_.position[j] - p_.position[i];
      d = {model_.box.min_image(d.x, 0), model_.box.min_image(d.y, 1), model_.box.min_image(d.z, 2)};
      f(i, static_cast<std::size_t>(j), d, norm(d));
    }
}

// The guard's message says what happened: the deepest contact of the particle, how fast it closed, and
// whether that was a slow squeeze by a body (a jam the contact stiffness cannot hold) or a fast, unphysical
// approach.
void System::throw_interpenetration(std::uint64_t id) const {
  double worst = -1.0, v_n = 0.0;
  std::uint64_t other_id = 0;
  double r_small = 0.0;
  for_each_listed_pair([&](std::size_t i, std::size_t j, Vec3 d, double dist) {
    if (p_.id[i] != id && p_.id[j] != id) return;
    const double rs = std::min(p_.radius[i], p_.radius[j]);
    const double f = (p_.radius[i] + p_.radius[j] - dist) / rs;
    if (f > worst) {
      worst = f;
      other_id = p_.id[i] == id ? p_.id[j] : p_.id[i];
      r_small = rs;
      v_n = dist > 0.0 ? dot(p_.velocity[i] - p_.velocity[j], (1.0 / dist) * d) : 0.0;
    }
  });
  const double scene_speed = model_.speed_scale_m_s;
  std::ostringstream os;
  os << "step " << steps_ << ", t = " << time_ << " s: particles " << id << " and " << other_id
     << " overlap by " << worst << " of the smaller radius (" << r_small
     << " m), beyond numerics.max_overlap_fraction = " << model_.max_overlap_fraction
     << ": they interpenetrate. Approach speed " << std::abs(v_n) << " m/s";
  if (steps_ == 0)
    os << "; they overlap this deep in the initial state: check the scene's particle positions";
  else if (scene_speed > 0.0 && std::abs(v_n) < scene_speed)
    os << ", slower than the scene's fastest body (" << scene_speed
       << " m/s): a slow squeeze, not a blow-up; likely cause: a rigid tool or wall pressing the particle "
          "into "
          "another harder than the contact stiffness can resist (a jam); raise the normal stiffness, or "
          "numerics.max_overlap_fraction to let the contact through";
  else if (scene_speed > 0.0)
    os << ", faster than anything in the scene moves: likely cause: time step too large for the contact "
          "stiffness, or velocities far beyond the scene's";
  else
    os << "; likely cause: a body pressing the particle harder than the contact stiffness can resist, or a "
          "time "
          "step too large for the contact stiffness";
  throw NumericalFailure(os.str());
}

OverlapStatistics System::overlap_statistics() const {
  std::vector<double> f;
  for_each_listed_pair([&](std::size_t i, std::size_t j, Vec3, double dist) {
    const double overlap = p_.radius[i] + p_.radius[j] - dist;
    if (overlap > 0.0) f.push_back(overlap / std::min(p_.radius[i], p_.radius[j]));
  });
  for (std::size_t i = 0; i < p_.size(); ++i)
    for (std::size_t b = 0; b < walls_.size(); ++b) {
      if (!walls_[b].enabled) continue;
      WallHit hits[4];
      const int nh = wall_hits(walls_[b], p_.position[i], p_.radius[i], 0.0, hits);
      for (int h = 0; h < nh; ++h)
        if (hits[h].gap < 0.0) f.push_back(-hits[h].gap / p_.radius[i]);
    }
  OverlapStatistics st;
  st.contacts = f.size();
  if (f.empty()) return st;
  std::sort(f.begin(), f.end());
  st.max = f.back();
  st.p999 = f[static_cast<std::size_t>(std::floor(0.999 * static_cast<double>(f.size() - 1)))];
  for (double v : f) st.above_0_2 += v > 0.2;
  return st;
}

template <Features kF>
void System::wall_forces_and_gather(bool second_kick) {
  const std::size_t n = p_.size();
  const std::size_t nw = walls_.size();
  const double dt = model_.dt_s, half = 0.5 * dt;
  const Vec3 g = model_.gravity;
  const double reach = kF.adhesion ? model_.adhesion_reach_m : 0.0;
  // Fixed chunks (the loads are exact integer sums, so the chunking changes nothing but the balance): small
  // enough that a few thousand particles still give every thread several.
  const std::size_t chunk = kWallChunk;
  const std::uint32_t* __restrict visit = wall_pass_particles();
  const std::size_t visits = visit ? awake_.size() : n;
  const std::size_t chunks = (visits + chunk - 1) / chunk;
  const bool loads_on = record_loads_;
  clear_load_buffers(chunks);
  const PairReverse* __restrict rev_out = pair_rev_out_.data();
  const OwnerSum* __restrict own = owner_sum_.data();
  const std::uint32_t* __restrict rev_row = pairs_.rev_start.data();
  const std::uint8_t* __restrict asleep = p_.asleep.data();
  const bool skip_sleepers = skip_sleepers_, kick_sleepers = !freeze_active_;
  // The second half-kick waits for the next drift (kick_pending_) unless this is a freeze check step.
  const bool defer_kick = second_kick && defer_this_kick_;
  std::atomic<std::uint64_t> nan_id{UINT64_MAX};
  dev_.launch(
      "contacts.walls_gather_kick", chunks,
      [&](std::size_t c) {
        FixedLoad* loads = chunk_loads_.data() + c * nw;
        WallHit hit[4];  // once per chunk: wall_hits writes every field that is read of the hits it returns
        for (std::size_t a = c * chunk, e = std::min(visits, (c + 1) * chunk); a < e; ++a) {
          const std::size_t i = visit ? visit[a] : a;
          // A sleeper's force stays that of the last full evaluation; on a load-recording step its wall
          // contacts are evaluated for the loads alone, on copies of their histories (outputs never change
          // the state).
          const bool held = skip_sleepers && asleep[i];
          if (held && !loads_on) continue;
          // (a held sleeper's sums are not used: its row may not have been walked)
          Vec3 F{}, T{};
          if (!held) {
            F = own[i].force, T = own[i].torque;
            for (std::uint32_t q = rev_row[i], qe = rev_row[i + 1]; q < qe; ++q) {
              F += rev_out[q].force;
              T += rev_out[q].torque;
            }
          }
          const Vec3 xi = p_.position[i];
          const double ri = p_.radius[i];
          std::uint32_t slot = wall_row_[i];
          for (std::uint32_t mask = wall_mask_[i]; mask != 0; mask &= mask - 1, ++slot) {
            const std::size_t b = static_cast<std::size_t>(std::countr_zero(mask));
            const WallBody& body = walls_[b];
            const int hits = wall_hits(body, xi, ri, reach, hit);
            bool touching = false;
            for (int h = 0; h < hits; ++h) {
              // History belongs to (particle, body): the first (closest) contact carries it.
              ContactHistory scratch = held && h == 0 ? wall_hist_[slot] : ContactHistory{};
              ContactHistory& hist = h == 0 && !held ? wall_hist_[slot] : scratch;
              const ContactParams& prm = body.params[p_.material[i]];
              ContactKinematics kin =
                  wall_kinematics(hit[h].normal, hit[h].gap, ri, p_.velocity[i], p_.angular_velocity[i],
                                  body.hit_velocity(hit[h]), p_.inv_mass[i]);
              // 0 unless the surface's rolling_spin is "relative"
              kin.w_rel.y -= body.rolling_reference_omega;
              const ContactForces f = contact_forces<kF>(prm, kin, hist, dt);
              touching = touching || kin.gap < 0.0;
              const Vec3 on_particle = f.contact + f.adhesion;
              F += on_particle;
              T += cross(kin.lever_i, f.tangential) + f.rolling_moment;
              if (loads_on) {
                loads[b].force.add(-on_particle);
                loads[b].torque.add(-cross(hit[h].point - body.centre, on_particle));
              }
              // The reaction goes to the skin's nodes (physics.md 9).
              if (body.shape == WallShape::Deformable)
                skin_loads_[c].push_back(
                    {p_.id[i], static_cast<std::uint32_t>(b), hit[h].segment, hit[h].xi, -on_particle});
            }
            if (held) continue;
            if (!touching && wall_active_[slot]) wall_hist_[slot] = ContactHistory{};
            wall_active_[slot] = touching;
          }
          if (held) continue;
          p_.force[i] = F;
          p_.torque[i] = T;
          if (!is_finite(F) || !is_finite(T) || !is_finite(xi)) FaultFlags::record(nan_id, p_.id[i]);
          if (second_kick && !defer_kick && (kick_sleepers || !asleep[i]))
            half_kick(p_.velocity[i], p_.angular_velocity[i], F, T, g, p_.inv_mass[i], p_.inv_inertia[i],
                      half);
        }
      },
      1);
  kick_pending_ = defer_kick;
  if (has_skin_) apply_skin_loads();
  if (loads_on) sum_wall_loads(chunks);
  if (const std::uint64_t bad = nan_id.load(); bad != UINT64_MAX) throw_non_finite_force(bad);
}

// Per chunk: the bodies' fixed-point loads (zeroed only on the steps that record them) and the skins' loads.
void System::clear_load_buffers(std::size_t chunks) {
  if (record_loads_)
    chunk_loads_.assign(chunks * walls_.size(), FixedLoad{});
  else
    chunk_loads_.resize(chunks * walls_.size());
  if (has_skin_) {
    skin_loads_.resize(chunks);
    for (auto& l : skin_loads_) l.clear();
  }
}

// Applied serially in stable-id order (a stable sort keeps a particle's hits in order): the skin's nodal
// loads do not depend on the thread count or on how the particles are indexed.
void System::apply_skin_loads() {
  std::vector<SkinLoad> all;
  for (const auto& list : skin_loads_) all.insert(all.end(), list.begin(), list.end());
  std::stable_sort(all.begin(), all.end(), [](const SkinLoad& a, const SkinLoad& b) { return a.id < b.id; });
  for (auto& w : walls_)
    if (w.shape == WallShape::Deformable) w.skin->clear_external();
  for (const SkinLoad& l : all)
    walls_[l.body].skin->add_surface_load(l.segment, l.xi, {l.force.x, l.force.z});
}

// Each body's load: the chunks' exact fixed-point sums, added in chunk order (the same for any thread count).
void System::sum_wall_loads(std::size_t chunks) {
  const std::size_t nw = walls_.size();
  for (std::size_t b = 0; b < nw; ++b) {
    FixedLoad sum{};
    for (std::size_t c = 0; c < chunks; ++c) {
      sum.force.add(chunk_loads_[c * nw + b].force);
      sum.torque.add(chunk_loads_[c * nw + b].torque);
    }
    wall_loads_[b] = {sum.force.value(), sum.torque.value()};
  }
}

void System::throw_non_finite_force(std::uint64_t id) const {
  std::ostringstream os;
  os << "step " << steps_ << ", t = " << time_ << " s: particle id " << id
     << ": NaN or Inf in position, force or torque; likely cause: time step too large for the contact "
        "stiffness (or the adhesion force gradient)";
  throw NumericalFailure(os.str());
}

// The stages of a rebuild, each timed: remember the contacts, remove the escaped, wrap and bin, reorder,
// build the list, carry the histories over, then the per-pair constants and the wall candidates.
void System::rebuild(bool from_reference) {
  auto t0 = Clock::now();
  remember_active_pairs();
  timers_.history_merge += seconds_since(t0);
  t0 = Clock::now();
  remove_escaped_particles();
  const PeriodicBox& box = model_.box;
  dev_.launch(
      "rebuild.wrap", p_.size(),
      [&](std::size_t i) {
        Vec3& x = p_.position[i];
        if (box.periodic[0]) x.x = wrap_periodic(x.x, box.lo.x, box.length.x);
        if (box.periodic[1]) x.y = wrap_periodic(x.y, box.lo.y, box.length.y);
        if (box.periodic[2]) x.z = wrap_periodic(x.z, box.lo.z, box.length.z);
      },
      4096);
  const std::vector<Vec3>& x_list = from_reference ? x_at_rebuild_ : p_.position;
  const double extra = model_.adhesion_reach_m + model_.skin_m;
  cells_.bin(dev_, x_list, p_.radius, box, extra);
  timers_.binning += seconds_since(t0);
  t0 = Clock::now();
  // Reorder into cell order every reorder_every rebuilds; everything keyed to particles follows.
  if (!from_reference && model_.reorder_every > 0 &&
      rebuilds_ % static_cast<std::uint64_t>(model_.reorder_every) == 0) {
    const auto& order = cells_.order();
    p_.for_each_field([&](const char*, auto& field) { permute(field, order, rb_.scratch_for(field), dev_); });
    if (!walls_.empty()) gather_wall_rows(order);
    cells_.mark_reordered();
  }
  timers_.sort_reorder += seconds_since(t0);
  t0 = Clock::now();
  if (model_.per_particle_skins) {
    if (!from_reference) assign_half_skins();
    const HalfSkins skins{half_skin_, 0.5 * model_.skin_m, half_skin_max_now_};
    cells_.build_pairs(dev_, x_list, p_.radius, p_.id, box, model_.adhesion_reach_m, skins, pairs_);
  } else {
    cells_.build_pairs(dev_, x_list, p_.radius, p_.id, box, extra, pairs_);
  }
  timers_.neighbor_build += seconds_since(t0);
  t0 = Clock::now();
  carry_pair_histories();
  prepare_pair_buffers();
  refresh_wall_candidates();
  if (!from_reference) x_at_rebuild_ = p_.position;
  ++rebuilds_;
  pair_count_max_ = std::max(pair_count_max_, pairs_.pairs());
  need_rebuild_ = false;
  awake_lists_stale_ = true;
  timers_.history_merge += seconds_since(t0);
}

ListReference System::list_reference() const {
  return {x_at_rebuild_, model_.per_particle_skins ? half_skin_ : std::vector<double>{}, need_rebuild_};
}

// Takes a resume's ListReference if it is one this run could have made: one entry per particle, skins within
// their bounds, and every particle still within its half-skin of where it was listed (what the rebuild
// trigger keeps true between steps), so the list holds every pair in range.
bool System::adopt_list_reference(const ListReference& list) {
  const std::size_t n = p_.size();
  const double h_min = 0.5 * model_.skin_m;
  if (list.x_at_rebuild.size() != n || (model_.per_particle_skins && list.half_skin.size() != n) ||
      (!model_.per_particle_skins && !list.half_skin.empty()))
    return false;
  const PeriodicBox& box = model_.box;
  double h_max = h_min;
  for (std::size_t i = 0; i < n; ++i) {
    const double h = model_.per_particle_skins ? list.half_skin[i] : h_min;
    if (!(h >= h_min && h <= max_half_skin_) || !is_finite(list.x_at_rebuild[i])) return false;
    const Vec3 d = p_.position[i] - list.x_at_rebuild[i];
    const Vec3 m{box.min_image(d.x, 0), box.min_image(d.y, 1), box.min_image(d.z, 2)};
    if (!(norm2(m) <= h * h)) return false;
    h_max = std::max(h_max, h);
  }
  x_at_rebuild_ = list.x_at_rebuild;
  if (model_.per_particle_skins) {
    half_skin_ = list.half_skin;
    for (std::size_t i = 0; i < n; ++i) half_skin2_[i] = half_skin_[i] * half_skin_[i];
    half_skin_max_now_ = h_max;
  }
  return true;
}

// An index that is not there: a particle or pair removed, an id with no old row.
constexpr std::uint32_t kNoIndex = std::numeric_limits<std::uint32_t>::max();

// The contacts of the old list (about 60 % of the listed pairs), before the removal and the reorder change
// the indices: per owner row, in the row's order (the partners' ids), with the owners' old indices by id.
// Counted, scanned and filled in parallel; the springs go into the reverse-share buffer, which is dead from
// here until prepare_pair_buffers refills it and at least as long (every contact is a listed pair), so the
// rebuild holds no second history buffer (5 bytes a contact and 4 an id beside it, kept buffers).
void System::remember_active_pairs() {
  const std::size_t n = p_.size();
  std::vector<std::uint32_t>& start = rb_.old_row_start;
  if (pairs_.row_start.size() != n + 1 || pair_active_.size() != pairs_.pairs()) {
    start.clear();  // no list to carry (set-up, a resume: the histories come from its records)
    return;
  }
  std::uint64_t max_id = 0;
  for (std::uint64_t id : p_.id) max_id = std::max(max_id, id);
  std::vector<std::uint32_t>& index_of_id = rb_.old_index_of_id;
  resize_kept(index_of_id, max_id + 1);
  std::fill(index_of_id.begin(), index_of_id.end(), kNoIndex);
  std::vector<std::uint32_t>& count = rb_.u32;  // free scratch until the reorder
  resize_kept(count, n);
  dev_.launch(
      "rebuild.count_contacts", n,
      [&](std::size_t i) {
        std::uint32_t c = 0;
        for (std::uint32_t k = pairs_.row_start[i]; k < pairs_.row_start[i + 1]; ++k)
          c += (pair_active_[k] & kPairInContact) != 0;
        count[i] = c;
        index_of_id[p_.id[i]] = static_cast<std::uint32_t>(i);
      },
      1024);
  resize_kept(start, n + 1);
  const std::uint64_t contacts = dev_.exclusive_scan(count, std::span(start).first(n));
  start[n] = static_cast<std::uint32_t>(contacts);
  if (contacts > pair_rev_out_.size())
    throw std::logic_error("remember_active_pairs: more contacts than pairs");
  resize_kept(rb_.old_partner, contacts);
  resize_kept(rb_.old_stuck, contacts);
  PairReverse* springs = pair_rev_out_.data();
  dev_.launch(
      "rebuild.remember_contacts", n,
      [&](std::size_t i) {
        std::uint32_t q = start[i];
        for (std::uint32_t k = pairs_.row_start[i]; k < pairs_.row_start[i + 1]; ++k) {
          if (!(pair_active_[k] & kPairInContact)) continue;
          const ContactHistory& h = pair_hist_[k];
          springs[q] = {h.tangential.spring, h.rolling.spring};
          rb_.old_stuck[q] =
              static_cast<std::uint8_t>((h.tangential.stuck ? 1 : 0) | (h.rolling.stuck ? 2 : 0));
          rb_.old_partner[q] = static_cast<std::uint32_t>(p_.id[pairs_.other[k]]);  // ids < 2^32 (checked)
          ++q;
        }
      },
      1024);
}

// Carry the contacts' histories over: the owner of a pair depends only on radius and id, so an old contact
// lies in its owner's old row, and the new row and the old one are both in the partners' id order: one merge
// walk over the two finds each new pair's history. Every new pair is written (no fill before).
void System::carry_pair_histories() {
  const std::size_t n = p_.size(), np = pairs_.pairs();
  resize_kept(pair_hist_, np);
  resize_kept(pair_active_, np);
  const std::vector<std::uint32_t>& start = rb_.old_row_start;
  const std::uint32_t* index_of_id = rb_.old_index_of_id.data();
  const std::uint64_t ids = start.empty() ? 0 : rb_.old_index_of_id.size();
  const std::uint32_t* partner = rb_.old_partner.data();
  const std::uint8_t* stuck = rb_.old_stuck.data();
  const PairReverse* springs = pair_rev_out_.data();  // the old springs, in the old contacts' order
  dev_.launch(
      "rebuild.history_merge", n,
      [&](std::size_t i) {
        const std::uint64_t a = p_.id[i];
        const std::uint32_t o = a < ids ? index_of_id[a] : kNoIndex;
        std::uint32_t q = o != kNoIndex ? start[o] : 0;
        const std::uint32_t qe = o != kNoIndex ? start[o + 1] : 0;
        for (std::uint32_t k = pairs_.row_start[i]; k < pairs_.row_start[i + 1]; ++k) {
          const std::uint64_t b = p_.id[pairs_.other[k]];
          while (q < qe && partner[q] < b) ++q;
          if (q < qe && partner[q] == b) {
            pair_hist_[k] = {{springs[q].force, (stuck[q] & 1) != 0},
                             {springs[q].torque, (stuck[q] & 2) != 0}};
            pair_active_[k] = kPairInContact;
          } else {
            pair_hist_[k] = ContactHistory{};
            pair_active_[k] = 0;
          }
        }
      },
      256);
}

// The per-pair buffers of the new list: reverse slots, owner sums, constants and owners.
void System::prepare_pair_buffers() {
  const std::size_t n = p_.size(), np = pairs_.pairs();
  assign_kept(pair_rev_out_, np, PairReverse{});
  resize_kept(pair_rev_pos_, np);
  owner_sum_.resize(n);
  dev_.launch(
      "rebuild.reverse_positions", np, [&](std::size_t q) { pair_rev_pos_[pairs_.rev_pair[q]] = q; }, 4096);
  resize_kept(pair_const_, np);
  if (model_.freeze.enabled) resize_kept(pair_owner_, np);  // only the freeze reads the owners
  dev_.launch(
      "rebuild.pair_constants", n,
      [&](std::size_t i) {
        for (std::uint32_t k = pairs_.row_start[i]; k < pairs_.row_start[i + 1]; ++k) {
          const std::uint32_t j = pairs_.other[k];
          pair_const_[k] = pair_constants(p_.radius[i], p_.radius[j], p_.inv_mass[i], p_.inv_mass[j]);
          if (model_.freeze.enabled) pair_owner_[k] = static_cast<std::uint32_t>(i);
        }
      },
      256);
}

// Per-particle skins from the velocities at this rebuild (after any reorder: indexed like the particles).
void System::assign_half_skins() {
  const std::size_t n = p_.size();
  const double dt = model_.dt_s, steps = model_.skin_target_steps, h_min = 0.5 * model_.skin_m;
  const Vec3 g = model_.gravity;
  half_skin_.resize(n);
  half_skin2_.resize(n);
  half_skin_max_now_ = dev_.reduce(
      "rebuild.half_skins", n, h_min,
      [&](std::size_t i) {
        // the acceleration of the last force evaluation (what the next kick applies)
        const double accel = std::sqrt(norm2(p_.inv_mass[i] * p_.force[i] + g));
        const double h =
            per_particle_half_skin(std::sqrt(norm2(p_.velocity[i])), accel, dt, steps, h_min, max_half_skin_);
        half_skin_[i] = h;
        half_skin2_[i] = h * h;
        return h;
      },
      [](double a, double b) { return std::max(a, b); }, 4096);
}

// Wall candidates: the bodies whose surface (WallBody::may_reach: the exact distance for a body that does not
// turn, the circle holding a turning one) comes within the particle's reach and two skins. Valid
// while a particle has moved less than a skin from where it was then (half a skin since the pair-list
// rebuild, on either side) and the body less than half a skin: 1.5 skins of relative motion. Per-particle
// skins: the particle moves less than 2 h_i between rebuilds, so its margin is a + 2 h_i + skin (the uniform
// one for h_i = skin / 2); the body's trigger (half a skin) is the same.
void System::refresh_wall_candidates() {
  const std::size_t n = p_.size(), nw = walls_.size();
  const double reach = model_.adhesion_reach_m + 2.0 * model_.skin_m;
  const double* per_particle = model_.per_particle_skins ? half_skin_.data() : nullptr;
  size_wall_row_buffers(n);
  std::vector<std::uint32_t>& mask = rb_.wall_mask;
  std::vector<std::uint32_t>& count = rb_.wall_slot_count;
  const std::vector<std::uint32_t>& row = rb_.wall_row;
  dev_.launch(
      "walls.candidates", n,
      [&](std::size_t i) {
        const Vec3 x = p_.position[i];
        const double margin =
            per_particle ? p_.radius[i] + (model_.adhesion_reach_m + (2.0 * per_particle[i] + model_.skin_m))
                         : p_.radius[i] + reach;
        std::uint32_t m = 0;
        for (std::size_t b = 0; b < nw; ++b)
          if (walls_[b].may_reach(x, margin)) m |= 1u << b;
        mask[i] = m;
        count[i] = static_cast<std::uint32_t>(std::popcount(m));
      },
      1024);
  lay_out_wall_slots();
  std::vector<ContactHistory>& hist = rb_.wall_hist;
  std::vector<std::uint8_t>& active = rb_.wall_active;
  // A body that stays a candidate keeps its slot's history; a new candidate starts from zero.
  dev_.launch(
      "walls.carry_history", n,
      [&](std::size_t i) {
        const std::uint32_t old_mask = wall_mask_[i];
        std::uint32_t q = row[i];
        for (std::uint32_t m = mask[i]; m != 0; m &= m - 1, ++q) {
          const std::uint32_t bit = m & (~m + 1u);
          if (old_mask & bit) {
            const std::uint32_t old =
                wall_row_[i] + static_cast<std::uint32_t>(std::popcount(old_mask & (bit - 1u)));
            hist[q] = wall_hist_[old];
            active[q] = wall_active_[old];
          } else {
            hist[q] = ContactHistory{};
            active[q] = 0;
          }
        }
      },
      1024);
  swap_in_wall_rows();
  wall_centre_at_rebuild_.resize(nw);
  for (std::size_t b = 0; b < nw; ++b) wall_centre_at_rebuild_[b] = walls_[b].centre;
}

void System::gather_wall_rows(const std::vector<std::uint32_t>& src) {
  const std::size_t n = src.size();
  size_wall_row_buffers(n);
  std::vector<std::uint32_t>& count = rb_.wall_slot_count;
  for (std::size_t k = 0; k < n; ++k) {
    rb_.wall_mask[k] = wall_mask_[src[k]];
    count[k] = wall_row_[src[k] + 1] - wall_row_[src[k]];
  }
  lay_out_wall_slots();
  const std::vector<std::uint32_t>& row = rb_.wall_row;
  std::vector<ContactHistory>& hist = rb_.wall_hist;
  std::vector<std::uint8_t>& active = rb_.wall_active;
  dev_.launch(
      "reorder.wall_history", n,
      [&](std::size_t k) {
        for (std::uint32_t q = 0; q < count[k]; ++q) {
          hist[row[k] + q] = wall_hist_[wall_row_[src[k]] + q];
          active[row[k] + q] = wall_active_[wall_row_[src[k]] + q];
        }
      },
      2048);
  swap_in_wall_rows();
}

void System::size_wall_row_buffers(std::size_t n) {
  rb_.wall_mask.resize(n);
  rb_.wall_slot_count.resize(n);
  rb_.wall_row.resize(n + 1);
}

// Row i's first slot is the sum of the counts before it; the history buffers get one entry per slot.
void System::lay_out_wall_slots() {
  const std::size_t n = rb_.wall_slot_count.size();
  const std::uint64_t slots =
      dev_.exclusive_scan(rb_.wall_slot_count, std::span<std::uint32_t>(rb_.wall_row.data(), n));
  if (slots >= std::numeric_limits<std::uint32_t>::max())
    throw std::logic_error("System: more than 2^32 wall contact slots");
  rb_.wall_row[n] = static_cast<std::uint32_t>(slots);
  rb_.wall_hist.resize(slots);
  rb_.wall_active.resize(slots);
}

void System::swap_in_wall_rows() {
  wall_mask_.swap(rb_.wall_mask);
  wall_row_.swap(rb_.wall_row);
  wall_hist_.swap(rb_.wall_hist);
  wall_active_.swap(rb_.wall_active);
}

// Particles that left the domain are removed, counted, their mass summed and each logged: never silently
// lost. Indices change: this runs inside rebuild() or remove_escaped_in_place(). Returns whether any left;
// rb_.keep then holds the survivors' old indices in order.
bool System::remove_escaped_particles() {
  const Vec3 hi = model_.keep_hi;
  auto outside = [&](const Vec3& x) { return model_.outside(x); };
  // Cause: over the top of the domain, off the bed's end (beyond it, or fallen below the substrate past it),
  // behind the reservoir's rear wall (thrown back off a tool, fallen where the scene has no floor), or
  // elsewhere (below the floor, out in y).
  auto cause = [&](const Vec3& x) {
    if (x.z > hi.z) return RemovalCause::Top;
    if (x.x > hi.x || (x.x > model_.bed_end_x && x.z < model_.drop_z)) return RemovalCause::BedEnd;
    if (x.x < model_.reservoir_rear_x) return RemovalCause::BehindReservoir;
    return RemovalCause::Other;
  };
  std::size_t out_count = 0;
  for (const Vec3& x : p_.position) out_count += outside(x);
  if (out_count == 0) return false;
  std::vector<std::uint32_t>& keep = rb_.keep;
  keep.clear();
  keep.reserve(p_.size() - out_count);
  const std::size_t logged = removed_.log.size();
  for (std::size_t i = 0; i < p_.size(); ++i) {
    if (outside(p_.position[i])) {
      const RemovalCause why = cause(p_.position[i]);
      const int c = static_cast<int>(why);
      ++removed_.count[c];
      removed_.mass_kg[c] += 1.0 / p_.inv_mass[i];
      removed_.log.push_back({p_.id[i], time_, p_.position[i], p_.velocity[i], p_.radius[i], why});
    } else {
      keep.push_back(static_cast<std::uint32_t>(i));
    }
  }
  p_.for_each_field([&](const char*, auto& field) {
    permute(field, keep, rb_.scratch_for(field), dev_, "removal.fields");
  });
  gather_wall_rows(keep);
  // One step's removals in id order: the log does not depend on the store's order (that is, on when the
  // list was last rebuilt).
  std::sort(removed_.log.begin() + static_cast<std::ptrdiff_t>(logged), removed_.log.end(),
            [](const RemovalRecord& a, const RemovalRecord& b) { return a.id < b.id; });
  return true;
}

// Compacts rows of a CSR table in place (entries only move down): row a becomes old row keep[a] (keep
// increasing), holding the entries for which move(old entry, new entry, a) returns true after copying the
// entry's payload. Rows before FIRST stay where they are, untouched (the caller knows keep[a] == a there and
// that none of their entries goes). START gets keep.size() + 1 offsets; returns the entry count.
namespace {
template <class Move>
std::uint32_t compact_rows(std::vector<std::uint32_t>& start, const std::vector<std::uint32_t>& keep,
                           std::size_t first, Move&& move) {
  std::uint32_t count = start[first];
  for (std::size_t a = first; a < keep.size(); ++a) {
    const std::uint32_t begin = start[keep[a]], end = start[keep[a] + 1];  // read before row a is written
    start[a] = count;
    for (std::uint32_t k = begin; k < end; ++k) count += move(k, count, a) ? 1u : 0u;
  }
  start[keep.size()] = count;
  start.resize(keep.size() + 1);
  return count;
}

// The row of a CSR table that holds entry k (the last row starting at or before it), among rows [0, limit].
std::size_t row_holding(const std::vector<std::uint32_t>& start, std::size_t limit, std::uint32_t k) {
  const auto end = start.begin() + static_cast<std::ptrdiff_t>(limit) + 1;
  return static_cast<std::size_t>(std::upper_bound(start.begin(), end, k) - start.begin()) - 1;
}
}  // namespace

// Removal between rebuilds (the list is otherwise still valid): the survivors keep their rows minus the pairs
// with a removed partner, and every pair its history, flags, constants and reverse share, so no search runs.
// The trajectory is the one a full rebuild would give: the sums run in stable-id order (rows by partner id,
// reverse rows by owner id), and a dropped pair is one the full rebuild would not have listed. Blade and
// roller runs push thousands of particles off the bed's end, often one a step: each used to cost a rebuild.
void System::remove_escaped_in_place() {
  const std::size_t n_old = p_.size();
  if (!remove_escaped_particles()) return;
  const std::vector<std::uint32_t>& keep = rb_.keep;
  const std::size_t n = keep.size();
  std::vector<std::uint32_t>& new_index = rb_.new_index;  // old particle -> new, kNoIndex if removed
  // Everything before the first removed particle keeps its index (a step removes a few particles of tens
  // of thousands: the compaction starts at the first entry that moves, the rest is remapped in parallel).
  std::size_t first = 0;
  while (first < n && keep[first] == first) ++first;
  new_index.resize(n_old);
  dev_.launch(
      "removal.new_index", n_old, [&](std::size_t i) { new_index[i] = i < first ? i : kNoIndex; }, 4096);
  for (std::size_t a = first; a < n; ++a) new_index[keep[a]] = static_cast<std::uint32_t>(a);
  // The first pair and reverse entry that move or go: the rows and reverse rows of the removed particles,
  // and the pairs with a removed partner (in the partner's reverse row) or owner (in the owner's row).
  std::uint32_t k0 = pairs_.row_start[first], r0 = pairs_.rev_start[first];
  for (std::size_t i = first; i < n_old; ++i) {
    if (new_index[i] != kNoIndex) continue;
    for (std::uint32_t r = pairs_.rev_start[i]; r < pairs_.rev_start[i + 1]; ++r)
      k0 = std::min(k0, pairs_.rev_pair[r]);
    for (std::uint32_t k = pairs_.row_start[i]; k < pairs_.row_start[i + 1]; ++k)
      r0 = std::min(r0, pair_rev_pos_[k]);
  }
  const std::size_t row0 = row_holding(pairs_.row_start, first, k0);
  const std::size_t rev_row0 = row_holding(pairs_.rev_start, first, r0);
  const std::uint32_t kept_pairs = pairs_.row_start[row0], kept_rev = pairs_.rev_start[rev_row0];
  // Rows, in place (a survivor's entries only move down): the pairs of removed owners or partners go.
  std::vector<std::uint32_t>& pair_map = rb_.pair_map;  // old pair -> new, kNoIndex if dropped
  resize_kept(pair_map, pairs_.pairs());
  const bool owners = pair_owner_.size() == pairs_.pairs();
  dev_.launch(
      "removal.pair_map", pairs_.pairs(),
      [&](std::size_t k) {
        if (k < kept_pairs) {  // in place; only the partner's index may change
          pair_map[k] = static_cast<std::uint32_t>(k);
          pairs_.other[k] = new_index[pairs_.other[k]];
        } else {
          pair_map[k] = kNoIndex;
        }
      },
      4096);
  const std::uint32_t q =
      compact_rows(pairs_.row_start, keep, row0, [&](std::uint32_t k, std::uint32_t q_new, std::size_t a) {
        const std::uint32_t j = new_index[pairs_.other[k]];
        if (j == kNoIndex) return false;
        pair_map[k] = q_new;
        pairs_.other[q_new] = j;
        pair_hist_[q_new] = pair_hist_[k];
        pair_active_[q_new] = pair_active_[k];
        pair_const_[q_new] = pair_const_[k];
        if (owners) pair_owner_[q_new] = static_cast<std::uint32_t>(a);
        return true;
      });
  // Reverse rows, in place, in their order (owner id within each row); the reverse shares move with them.
  dev_.launch(
      "removal.reverse_map", kept_rev,
      [&](std::size_t r) { pairs_.rev_pair[r] = pair_map[pairs_.rev_pair[r]]; }, 4096);
  const std::uint32_t w =
      compact_rows(pairs_.rev_start, keep, rev_row0, [&](std::uint32_t r, std::uint32_t w_new, std::size_t) {
        const std::uint32_t k = pair_map[pairs_.rev_pair[r]];
        if (k == kNoIndex) return false;
        pairs_.rev_pair[w_new] = k;
        pair_rev_out_[w_new] = pair_rev_out_[r];
        return true;
      });
  if (w != q) throw std::logic_error("remove_escaped_in_place: reverse rows and rows disagree");
  for (auto* v : {&pairs_.other, &pair_rev_pos_, &pairs_.rev_pair}) v->resize(q);
  pair_hist_.resize(q);
  pair_active_.resize(q);
  pair_const_.resize(q);
  pair_rev_out_.resize(q);
  if (owners) pair_owner_.resize(q);
  dev_.launch(
      "removal.reverse_positions", q,
      [&](std::size_t r) { pair_rev_pos_[pairs_.rev_pair[r]] = static_cast<std::uint32_t>(r); }, 4096);
  owner_sum_.resize(n);  // rewritten by every pair evaluation
  // Per-particle state of the last rebuild: the survivors' displacements and skins go on.
  auto compact = [&](auto& v) {
    if (v.size() != n_old) return;
    for (std::size_t a = first; a < n; ++a) v[a] = v[keep[a]];
    v.resize(n);
  };
  compact(x_at_rebuild_);
  compact(half_skin_);
  compact(half_skin2_);
  ++removal_compactions_;
  awake_lists_stale_ = true;
}

void System::remove_escaped() {
  complete_kick();  // the removal log records the velocities
  rebuild();
}

std::vector<PairHistorySlot> System::pair_history_order() const {
  std::vector<PairHistorySlot> order;
  order.reserve(contact_count());
  for (std::size_t i = 0; i + 1 < pairs_.row_start.size(); ++i)
    for (std::uint32_t k = pairs_.row_start[i]; k < pairs_.row_start[i + 1]; ++k)
      if (pair_active_[k] & kPairInContact)
        order.push_back({pair_key(p_.id[i], p_.id[pairs_.other[k]]), static_cast<std::uint32_t>(i), k});
  // Each pair is listed once (on its owner's row), so the keys are unique and the order is the ids' alone.
  std::sort(order.begin(), order.end(), [](const auto& a, const auto& b) { return a.key < b.key; });
  return order;
}

std::vector<PairHistoryRecord> System::export_pair_history() const {
  const std::vector<PairHistorySlot> order = pair_history_order();
  std::vector<PairHistoryRecord> out;
  out.reserve(order.size());
  for (const PairHistorySlot& s : order) out.push_back(pair_history_record(s));
  return out;
}

std::vector<WallHistoryRecord> System::export_wall_history() const {
  std::vector<WallHistoryRecord> out;
  for (std::size_t i = 0; i < p_.size(); ++i) {
    std::uint32_t q = wall_row_[i];
    for (std::uint32_t m = wall_mask_[i]; m != 0; m &= m - 1, ++q)
      if (wall_active_[q])
        out.push_back({p_.id[i], static_cast<std::uint32_t>(std::countr_zero(m)), wall_hist_[q]});
  }
  std::sort(out.begin(), out.end(),
            [](const auto& a, const auto& b) { return a.id != b.id ? a.id < b.id : a.body < b.body; });
  return out;
}

void System::import_state(ParticleStore particles, double time_s, std::uint64_t steps,
                          const RemovalTally& removed, std::vector<PairHistoryRecord> pairs,
                          const std::vector<WallHistoryRecord>& walls, const ListReference* list) {
  kick_pending_ = false;  // the state is replaced whole
  p_ = std::move(particles);
  set_skins(model_.per_particle_skins, model_.skin_target_steps, model_.skin_max_m);  // new radii, new cap
  time_ = time_s;
  steps_ = steps;
  removed_ = removed;
  const std::size_t n = p_.size(), nw = walls_.size();
  for (auto& w : walls_) {
    w.update_pose(time_);
    if (w.shape == WallShape::Deformable)
      w.update_skin_reach();  // the skin's state was restored by the caller
  }
  std::vector<std::pair<std::uint64_t, std::uint32_t>> by_id(n);
  auto index_by_id = [&] {
    by_id.resize(p_.size());
    for (std::size_t i = 0; i < p_.size(); ++i) by_id[i] = {p_.id[i], static_cast<std::uint32_t>(i)};
    std::sort(by_id.begin(), by_id.end());
  };
  auto index_of = [&](std::uint64_t id) -> std::int64_t {
    auto it = std::lower_bound(by_id.begin(), by_id.end(), std::pair<std::uint64_t, std::uint32_t>{id, 0});
    return it != by_id.end() && it->first == id ? it->second : -1;
  };
  index_by_id();
  for (const WallHistoryRecord& w : walls)
    if (index_of(w.id) < 0 || w.body >= nw)
      throw std::invalid_argument("checkpoint: wall history of an unknown particle or body");
  // Pair histories: the rebuild lists the pairs from an empty old list (it carries none), then each listed
  // pair takes its record by key.
  pairs_ = PairList{};
  pair_hist_.clear();
  pair_active_.clear();
  wall_mask_.assign(n, 0);
  wall_row_.assign(n + 1, 0);
  wall_hist_.clear();
  wall_active_.clear();
  const bool from_reference = list != nullptr && adopt_list_reference(*list);
  rebuild(from_reference);
  if (from_reference) need_rebuild_ = list->rebuild_pending;
  // Wall histories go to the slots the rebuild made (a body that is no candidate: the contact has opened; a
  // particle the rebuild removed: gone with it).
  index_by_id();
  for (const WallHistoryRecord& w : walls) {
    const std::int64_t i = index_of(w.id);
    if (i < 0 || !(wall_mask_[i] >> w.body & 1u)) continue;
    const std::uint32_t q =
        wall_row_[i] + static_cast<std::uint32_t>(std::popcount(wall_mask_[i] & ((1u << w.body) - 1u)));
    wall_hist_[q] = w.history;
    wall_active_[q] = 1;
  }
  // The records are looked up by key where they are (a checkpoint holds them in key order; no key array
  // beside them: at 105,000 particles that was 4 MB of a resume's peak).
  auto key_of = [](const PairHistoryRecord& r) { return pair_key(r.id_a, r.id_b); };
  auto by_key = [&](const PairHistoryRecord& a, const PairHistoryRecord& b) { return key_of(a) < key_of(b); };
  if (!std::is_sorted(pairs.begin(), pairs.end(), by_key)) std::sort(pairs.begin(), pairs.end(), by_key);
  for (std::size_t r = 1; r < pairs.size(); ++r)
    if (key_of(pairs[r]) == key_of(pairs[r - 1]))
      throw std::invalid_argument("checkpoint: the pair history of ids " + std::to_string(pairs[r].id_a) +
                                  ", " + std::to_string(pairs[r].id_b) + " is listed twice");
  for (std::size_t i = 0; i + 1 < pairs_.row_start.size(); ++i)
    for (std::uint32_t k = pairs_.row_start[i]; k < pairs_.row_start[i + 1]; ++k) {
      const std::uint64_t key = pair_key(p_.id[i], p_.id[pairs_.other[k]]);
      auto it = std::lower_bound(pairs.begin(), pairs.end(), key,
                                 [&](const PairHistoryRecord& r, std::uint64_t v) { return key_of(r) < v; });
      if (it != pairs.end() && key_of(*it) == key) {
        pair_hist_[k] = it->history;
        pair_active_[k] = kPairInContact;
      }
    }
}

std::size_t System::contact_count() const {
  std::size_t c = 0;
  for (auto a : pair_active_) c += (a & kPairInContact) != 0;
  return c;
}

double System::kinetic_energy_j() const {
  complete_kick();
  return dev_.reduce(
      "diag.kinetic_energy", p_.size(), 0.0,
      [&](std::size_t i) {
        const double m = 1.0 / p_.inv_mass[i], I = 1.0 / p_.inv_inertia[i];
        return 0.5 * m * norm2(p_.velocity[i]) + 0.5 * I * norm2(p_.angular_velocity[i]);
      },
      [](double a, double b) { return a + b; });
}

double System::max_overlap_fraction() const {
  double worst = 0.0;
  for_each_listed_pair([&](std::size_t i, std::size_t j, Vec3, double dist) {
    worst = std::max(worst, (p_.radius[i] + p_.radius[j] - dist) / std::min(p_.radius[i], p_.radius[j]));
  });
  return worst;
}

bool System::in_pair_list(std::uint64_t a, std::uint64_t b) const {
  const std::uint64_t key = pair_key(a, b);
  for (std::size_t i = 0; i + 1 < pairs_.row_start.size(); ++i)
    for (std::uint32_t k = pairs_.row_start[i]; k < pairs_.row_start[i + 1]; ++k)
      if (pair_key(p_.id[i], p_.id[pairs_.other[k]]) == key) return true;
  return false;
}

const ContactHistory* System::pair_history(std::uint64_t a, std::uint64_t b) const {
  const std::uint64_t key = pair_key(a, b);
  for (std::size_t i = 0; i + 1 < pairs_.row_start.size(); ++i)
    for (std::uint32_t k = pairs_.row_start[i]; k < pairs_.row_start[i + 1]; ++k)
      if ((pair_active_[k] & kPairInContact) && pair_key(p_.id[i], p_.id[pairs_.other[k]]) == key)
        return &pair_hist_[k];
  return nullptr;
}

std::uint64_t System::state_hash() const {
  complete_kick();
  std::vector<std::uint32_t> by_id(p_.size());
  for (std::size_t i = 0; i < by_id.size(); ++i) by_id[i] = static_cast<std::uint32_t>(i);
  std::sort(by_id.begin(), by_id.end(), [&](auto a, auto b) { return p_.id[a] < p_.id[b]; });
  Fnv1a hash;
  auto mix = [&](const void* data, std::size_t bytes) { hash.add(data, bytes); };
  p_.for_each_field([&](const char*, const auto& field) {
    for (std::uint32_t i : by_id) mix(&field[i], sizeof(field[i]));
  });
  // Contact history, as (key, spring vectors) sorted by key.
  std::vector<std::pair<std::uint64_t, std::uint32_t>> active;
  for (std::size_t i = 0; i + 1 < pairs_.row_start.size(); ++i)
    for (std::uint32_t k = pairs_.row_start[i]; k < pairs_.row_start[i + 1]; ++k)
      if (pair_active_[k] & kPairInContact) active.push_back({pair_key(p_.id[i], p_.id[pairs_.other[k]]), k});
  std::sort(active.begin(), active.end());
  // Everything a step reads: spring vectors and stick flags of the pair and wall contacts.
  auto mix_history = [&](const ContactHistory& h) {
    const std::uint8_t stuck[2] = {h.tangential.stuck, h.rolling.stuck};
    mix(&h.tangential.spring, sizeof(Vec3));
    mix(&h.rolling.spring, sizeof(Vec3));
    mix(stuck, sizeof stuck);
  };
  for (auto [key, k] : active) {
    mix(&key, sizeof key);
    mix_history(pair_hist_[k]);
  }
  for (const WallHistoryRecord& w : export_wall_history()) {
    mix(&w.id, sizeof w.id);
    mix(&w.body, sizeof w.body);
    mix_history(w.history);
  }
  mix(&time_, sizeof time_);
  return hash.value;
}

}  // namespace spreadsim
