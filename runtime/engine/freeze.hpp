// The freeze of settled particles: its model, the decisions taken every check_every steps and the lists
// of the particles and rows a step between two checks visits. System holds one and calls it in the step's
// order (runtime/engine/system.cpp).
#pragma once
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "runtime/engine/device.hpp"
#include "runtime/engine/neighbors.hpp"
#include "runtime/engine/particles.hpp"
#include "runtime/engine/walls.hpp"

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

// Particles a run of the drift holds at most (System::kick_drift's runs of consecutive particles).
inline constexpr std::uint32_t kDriftRun = 512;

class Freeze {
 public:
  Freeze(Device& dev, const FreezeModel& model) : dev_(dev), model_(model) {}
  const FreezeModel& model() const { return model_; }
  // The freeze runs only while active and only if the model enables it; switched off, every sleeper wakes
  // (with zero velocity).
  void set_active(ParticleStore& p, bool on);
  bool active() const { return active_; }
  // Whether the step that has just counted `steps` decides (a full evaluation of every force first).
  bool check_step(std::uint64_t steps) const { return active_ && steps % model_.check_every == 0; }
  static std::size_t asleep_count(const ParticleStore& p);
  // The decisions (FreezeModel), from the state after this step's full force evaluation. All decisions read
  // the state as it is and are applied afterwards, so they do not depend on the order or the threads.
  // owners: each listed pair's owner (PairContacts::owners()).
  void decide(ParticleStore& p, const std::vector<WallBody>& walls, const PairList& pairs,
              const std::vector<std::uint32_t>& owners, double dt_s, Vec3 gravity, double time_s);

  // The lists, valid until the flags (decide) or the indices and rows (a rebuild, a removal) change, then
  // rebuilt when next needed: the awake particles (the only ones the drift and, on a step that leaves out
  // the sleepers and records no loads, the walls pass visit) and the rows such a step walks (an awake
  // owner's, or a sleeper's with an awake partner: the rows between sleepers alone are skipped whole).
  // Ascending, so every sum keeps its order.
  void mark_stale() { stale_ = true; }
  void refresh_lists_if_stale(const ParticleStore& p, const PairList& pairs) {
    if (stale_) refresh_lists(p, pairs);
  }
  // The awake particles' runs of consecutive particles, at most kDriftRun to a run (the drift's).
  const std::vector<std::pair<std::uint32_t, std::uint32_t>>& awake_runs() const { return awake_runs_; }
  // Whether the sleepers are left out by the lists (the default) or each particle and pair is visited and
  // tested: the same trajectory, bit for bit (for the tests).
  void set_lists(bool on) { lists_wanted_ = on; }
  bool lists() const { return lists_wanted_; }
  // The rows a step that skips the sleepers walks, the particles its walls pass visits (record_loads: every
  // particle, for the loads): null for all of them, in order.
  const std::uint32_t* walked_rows(bool skip_sleepers) const {
    return skip_sleepers && lists_wanted_ ? walk_rows_.data() : nullptr;
  }
  std::size_t walked_row_count() const { return walk_rows_.size(); }
  const std::uint32_t* wall_pass_particles(bool skip_sleepers, bool record_loads) const {
    return skip_sleepers && lists_wanted_ && !record_loads ? awake_.data() : nullptr;
  }
  std::size_t awake_count() const { return awake_.size(); }

 private:
  void refresh_lists(const ParticleStore& p, const PairList& pairs);

  Device& dev_;
  FreezeModel model_;
  bool active_ = false;
  std::vector<std::uint32_t> awake_, walk_rows_;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> awake_runs_;
  std::vector<std::uint8_t> awake_flag_;  // [N] scratch of refresh_lists
  bool stale_ = true;
  // off: every particle and row is visited and its sleepers skipped one by one (the tests' reference)
  bool lists_wanted_ = true;
  std::vector<std::uint8_t> next_;  // decide: the decisions, applied after all are taken
};

}  // namespace spreadsim
