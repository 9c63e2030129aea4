#include "runtime/engine/system.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <sstream>

#include "kernels/binning/cells.hpp"
#include "kernels/binning/skins.hpp"
#include "kernels/integrate/verlet.hpp"
#include "runtime/engine/fem_skin.hpp"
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

}  // namespace

std::vector<ContactParams> single_material_table(const ContactParams& p) { return {p}; }

System::System(Device& device, SystemModel model, ParticleStore particles, std::vector<WallBody> walls)
    : dev_(device),
      model_(std::move(model)),
      p_(std::move(particles)),
      walls_(std::move(walls)),
      pairs_(device),
      wall_contacts_(device),
      freeze_(device, model_.freeze),
      removal_(device) {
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
  const std::size_t code = feature_code(model_.features);
  if (code >= kFeatureCodes) throw std::logic_error("System: unknown normal law");
  dispatched_ = features_of_code(code);
  pairs_.dispatch(dispatched_, model_.material_count, model_.mixed_pair_lanes);
  wall_contacts_.reset(dispatched_, p_.size(), walls_);  // no candidates yet: the first rebuild finds them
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
  const bool check_step = freeze_.check_step(steps_);
  skip_sleepers_ = freeze_.active() && !check_step;
  defer_this_kick_ = !check_step;
  compute_forces(true);
  skip_sleepers_ = false;
  defer_this_kick_ = false;
  if (check_step) {
    const auto t1 = Clock::now();
    freeze_.decide(p_, walls_, pairs_.list(), pairs_.owners(), model_.dt_s, model_.gravity, time_);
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
    wall_d2 = std::max(wall_d2, wall_contacts_.moved2(b, w.centre));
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
  const bool freezing = freeze_.active();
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
  freeze_.set_active(p_, on);
}

void System::compute_forces(bool update_history) {
  // The first evaluation (at set-up) must not advance the springs: it runs on copies of the histories. The
  // activity flags stay as evaluated (a contact flagged with a fresh history is a fresh contact), so the
  // reverse slots they describe stay consistent.
  std::vector<ContactHistory> saved_pairs, saved_walls;
  if (!update_history) {
    saved_pairs = pairs_.histories();
    saved_walls = wall_contacts_.histories();
  }
  auto t0 = Clock::now();
  if (skip_sleepers_ && freeze_.lists()) freeze_.refresh_lists_if_stale(p_, pairs_.list());
  const std::uint32_t* rows = freeze_.walked_rows(skip_sleepers_);
  const std::uint64_t overlap_id =
      pairs_.forces({model_, p_, rows, rows ? freeze_.walked_row_count() : p_.size(), skip_sleepers_});
  if (overlap_id != UINT64_MAX) throw_interpenetration(overlap_id);
  timers_.pair_forces += seconds_since(t0);
  t0 = Clock::now();
  const std::uint32_t* visit = freeze_.wall_pass_particles(skip_sleepers_, wall_contacts_.record_loads());
  // The second half-kick waits for the next drift (kick_pending_) unless this is a freeze check step.
  const bool defer_kick = update_history && defer_this_kick_;
  const std::uint64_t nan_id =
      wall_contacts_.forces({model_, p_, walls_, pairs_, visit, visit ? freeze_.awake_count() : p_.size(),
                             skip_sleepers_, !freeze_.active(), update_history, defer_kick});
  kick_pending_ = defer_kick;
  if (nan_id != UINT64_MAX) throw_non_finite_force(nan_id);
  timers_.wall_forces_gather += seconds_since(t0);
  if (!update_history) {
    pairs_.restore_histories(std::move(saved_pairs));
    wall_contacts_.restore_histories(std::move(saved_walls));
  }
}

void System::probe_pair_passes(double seconds[4]) {
  complete_kick();
  if (skip_sleepers_ && freeze_.lists()) freeze_.refresh_lists_if_stale(p_, pairs_.list());
  const std::uint32_t* rows = freeze_.walked_rows(skip_sleepers_);
  PairPass pass{model_, p_, rows, rows ? freeze_.walked_row_count() : p_.size(), skip_sleepers_};
  // Only the full pass writes the springs: one copy a round, made before the untimed walk that warms the
  // caches again, so every timed pass finds them as the one before it left them.
  std::vector<ContactHistory> saved = pairs_.histories();
  pass.stop = PairLoopStop::Walk;
  pairs_.forces(pass);
  constexpr PairLoopStop stops[] = {PairLoopStop::Walk, PairLoopStop::Pack, PairLoopStop::Law,
                                    PairLoopStop::Full};
  for (int s = 0; s < 4; ++s) {
    pass.stop = stops[s];
    const auto t0 = Clock::now();
    pairs_.forces(pass);
    seconds[s] = seconds_since(t0);
  }
  pairs_.restore_histories(std::move(saved));
}

double System::probe_pair_gather() const {
  const PairContacts::Reverse* rev = pairs_.reverse_shares().data();
  const PairContacts::OwnerSum* own = pairs_.owner_sums().data();
  const std::uint32_t* rev_row = pairs_.list().rev_start.data();
  const std::uint32_t* pair_row = pairs_.list().row_start.data();
  const std::size_t n = p_.size();
  std::vector<double> sums(n);
  dev_.launch(
      "probe.pair_gather", n,
      [&](std::size_t i) {
        if (skip_sleepers_ && p_.asleep[i]) return;
        Vec3 F{}, T{};
        PairContacts::gather(i, pair_row, rev_row, own, rev, F, T);
        sums[i] = F.x + F.y + F.z + T.x + T.y + T.z;
      },
      1024);
  double total = 0.0;
  for (double v : sums) total += v;
  return total;
}

// The guard's message says what happened: the deepest contact of the particle, how fast it closed, and
// whether that was a slow squeeze by a body (a jam the contact stiffness cannot hold) or a fast, unphysical
// approach.
void System::throw_interpenetration(std::uint64_t id) const {
  double worst = -1.0, v_n = 0.0;
  std::uint64_t other_id = 0;
  double r_small = 0.0;
  pairs_.for_each_listed(p_, model_.box, [&](std::size_t i, std::size_t j, Vec3 d, double dist) {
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
  pairs_.for_each_listed(p_, model_.box, [&](std::size_t i, std::size_t j, Vec3, double dist) {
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
  pairs_.remember(p_);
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
    p_.for_each_field(
        [&](const char*, auto& field) { permute(field, order, scratch_.scratch_for(field), dev_); });
    if (!walls_.empty()) wall_contacts_.gather_rows(order);
    cells_.mark_reordered();
  }
  timers_.sort_reorder += seconds_since(t0);
  t0 = Clock::now();
  if (model_.per_particle_skins) {
    if (!from_reference) assign_half_skins();
    const HalfSkins skins{half_skin_, 0.5 * model_.skin_m, half_skin_max_now_};
    cells_.build_pairs(dev_, x_list, p_.radius, p_.id, box, model_.adhesion_reach_m, skins, pairs_.list());
  } else {
    cells_.build_pairs(dev_, x_list, p_.radius, p_.id, box, extra, pairs_.list());
  }
  timers_.neighbor_build += seconds_since(t0);
  t0 = Clock::now();
  pairs_.carry(p_);
  pairs_.prepare(p_, model_.freeze.enabled);
  refresh_wall_candidates();
  if (!from_reference) x_at_rebuild_ = p_.position;
  ++rebuilds_;
  pair_count_max_ = std::max(pair_count_max_, pairs_.pairs());
  need_rebuild_ = false;
  freeze_.mark_stale();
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

void System::refresh_wall_candidates() {
  wall_contacts_.refresh_candidates(p_, walls_, model_,
                                    model_.per_particle_skins ? half_skin_.data() : nullptr);
}

// Particles that left the domain are removed (Removal: counted, their mass summed and each logged). Indices
// change: this runs inside rebuild() or remove_escaped_in_place(). Returns whether any left; removal_.keep()
// then holds the survivors' old indices in order.
bool System::remove_escaped_particles() {
  if (!removal_.select(p_, model_, time_)) return false;
  const std::vector<std::uint32_t>& keep = removal_.keep();
  p_.for_each_field([&](const char*, auto& field) {
    permute(field, keep, scratch_.scratch_for(field), dev_, "removal.fields");
  });
  wall_contacts_.gather_rows(keep);
  return true;
}

// Removal between rebuilds (the list is otherwise still valid): the survivors keep their rows minus the pairs
// with a removed partner, and every pair its history, flags, constants and reverse share, so no search runs
// (PairContacts::compact). The trajectory is the one a full rebuild would give. Blade and roller runs push
// thousands of particles off the bed's end, often one a step: each used to cost a rebuild.
void System::remove_escaped_in_place() {
  const std::size_t n_old = p_.size();
  if (!remove_escaped_particles()) return;
  const std::vector<std::uint32_t>& keep = removal_.keep();
  const std::size_t n = keep.size();
  // Everything before the first removed particle keeps its index (a step removes a few particles of tens
  // of thousands: the compaction starts at the first entry that moves, the rest is remapped in parallel).
  std::size_t first = 0;
  while (first < n && keep[first] == first) ++first;
  pairs_.compact(keep, removal_.new_index(n_old, first), first, n_old);
  // Per-particle state of the last rebuild: the survivors' displacements and skins go on.
  auto compact = [&](auto& v) {
    if (v.size() != n_old) return;
    for (std::size_t a = first; a < n; ++a) v[a] = v[keep[a]];
    v.resize(n);
  };
  compact(x_at_rebuild_);
  compact(half_skin_);
  compact(half_skin2_);
  removal_.count_compaction();
  freeze_.mark_stale();
}

void System::remove_escaped() {
  complete_kick();  // the removal log records the velocities
  rebuild();
}

std::vector<PairHistoryRecord> System::export_pair_history() const {
  const std::vector<PairHistorySlot> order = pair_history_order();
  std::vector<PairHistoryRecord> out;
  out.reserve(order.size());
  for (const PairHistorySlot& s : order) out.push_back(pair_history_record(s));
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
  removal_.restore(removed);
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
  pairs_.clear();
  wall_contacts_.clear(n);
  const bool from_reference = list != nullptr && adopt_list_reference(*list);
  rebuild(from_reference);
  if (from_reference) need_rebuild_ = list->rebuild_pending;
  // Wall histories go to the slots the rebuild made (a body that is no candidate: the contact has opened; a
  // particle the rebuild removed: gone with it).
  index_by_id();
  for (const WallHistoryRecord& w : walls) {
    const std::int64_t i = index_of(w.id);
    if (i >= 0) wall_contacts_.adopt(static_cast<std::size_t>(i), w);
  }
  pairs_.adopt_records(p_, std::move(pairs));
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
  pairs_.for_each_listed(p_, model_.box, [&](std::size_t i, std::size_t j, Vec3, double dist) {
    worst = std::max(worst, (p_.radius[i] + p_.radius[j] - dist) / std::min(p_.radius[i], p_.radius[j]));
  });
  return worst;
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
  // Contact history, as (key, spring vectors) sorted by key (the keys are unique).
  // Everything a step reads: spring vectors and stick flags of the pair and wall contacts.
  auto mix_history = [&](const ContactHistory& h) {
    const std::uint8_t stuck[2] = {h.tangential.stuck, h.rolling.stuck};
    mix(&h.tangential.spring, sizeof(Vec3));
    mix(&h.rolling.spring, sizeof(Vec3));
    mix(stuck, sizeof stuck);
  };
  for (const PairHistorySlot& s : pair_history_order()) {
    mix(&s.key, sizeof s.key);
    mix_history(pairs_.history_at(s.slot));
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
