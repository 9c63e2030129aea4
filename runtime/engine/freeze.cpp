#include "runtime/engine/freeze.hpp"

#include <algorithm>
#include <bit>

namespace spreadsim {

void Freeze::set_active(ParticleStore& p, bool on) {
  on = on && model_.enabled;
  if (active_ && !on)
    for (std::size_t i = 0; i < p.size(); ++i) {
      p.asleep[i] = 0;
      p.quiet_checks[i] = 0;
    }
  active_ = on;
  stale_ = true;
}

std::size_t Freeze::asleep_count(const ParticleStore& p) {
  std::size_t c = 0;
  for (std::uint8_t a : p.asleep) c += a != 0;
  return c;
}

void Freeze::decide(ParticleStore& p, const std::vector<WallBody>& walls, const PairList& pairs,
                    const std::vector<std::uint32_t>& owners, double dt_s, Vec3 gravity, double time_s) {
  const FreezeModel& fz = model_;
  const std::size_t n = p.size(), nw = walls.size();
  const double interval_s = static_cast<double>(fz.check_every) * dt_s;
  const double vs2 = fz.speed_m_s * fz.speed_m_s;
  const double dv_max = fz.speed_m_s / interval_s;  // the acceleration that reaches the speed in one interval
  const Vec3 g = gravity;
  std::uint32_t moving = 0;  // the bodies in motion now or before the next check, and the deforming skin
  for (std::size_t b = 0; b < nw; ++b)
    if (walls[b].in_motion(time_s, interval_s)) moving |= 1u << b;
  const double wake2 = fz.wake_speed_m_s * fz.wake_speed_m_s;
  auto slower_than = [&](std::size_t j, double v2) {
    return norm2(p.velocity[j]) < v2 && norm2(p.angular_velocity[j]) * p.radius[j] * p.radius[j] < v2;
  };
  next_.resize(n);
  dev_.launch(
      "freeze.decide", n,
      [&](std::size_t i) {
        const Vec3 x = p.position[i];
        const double r = p.radius[i];
        bool near_body = false;
        for (std::uint32_t mask = moving; mask != 0 && !near_body; mask &= mask - 1)
          near_body =
              walls[static_cast<std::size_t>(std::countr_zero(mask))].may_reach(x, r + fz.body_margin_m);
        const Vec3 a = p.inv_mass[i] * p.force[i] + g;
        const bool would_move =
            !(norm2(a) <= dv_max * dv_max) ||
            !(norm2(p.torque[i]) * p.inv_inertia[i] * p.inv_inertia[i] * r * r <= dv_max * dv_max);
        // Hysteresis: a sleeper wakes for a partner faster than the wake speed (slower approaches show in its
        // force within an interval), an awake particle sleeps only when all its partners are slower than the
        // freeze speed.
        const double partner2 = p.asleep[i] ? wake2 : vs2;
        bool partners_slow = true;
        for (std::uint32_t k = pairs.row_start[i], e = pairs.row_start[i + 1]; k < e && partners_slow; ++k)
          partners_slow = slower_than(pairs.other[k], partner2);
        for (std::uint32_t q = pairs.rev_start[i], e = pairs.rev_start[i + 1]; q < e && partners_slow; ++q)
          partners_slow = slower_than(owners[pairs.rev_pair[q]], partner2);
        const bool settled = !near_body && !would_move && partners_slow;
        if (p.asleep[i]) {
          next_[i] = settled;
        } else {
          const bool quiet = slower_than(i, vs2) && !would_move;
          const std::uint32_t q = quiet ? std::min(p.quiet_checks[i] + 1, fz.quiet_checks) : 0;
          p.quiet_checks[i] = q;  // read by no other particle's decision
          next_[i] = settled && quiet && q >= fz.quiet_checks;
        }
      },
      512);
  dev_.launch(
      "freeze.apply", n,
      [&](std::size_t i) {
        const bool sleep = next_[i] != 0;
        if (sleep && !p.asleep[i]) {
          p.velocity[i] = {};
          p.angular_velocity[i] = {};
        }
        if (!sleep && p.asleep[i]) p.quiet_checks[i] = 0;
        p.asleep[i] = sleep;
      },
      4096);
  stale_ = true;
}

// One parallel pass for the flags, then the ascending lists.
void Freeze::refresh_lists(const ParticleStore& p, const PairList& pairs) {
  const std::size_t n = p.size();
  awake_flag_.resize(n);
  const std::uint8_t* __restrict asleep = p.asleep.data();
  const std::uint32_t* __restrict row = pairs.row_start.data();
  const std::uint32_t* __restrict other = pairs.other.data();
  std::uint8_t* __restrict flag = awake_flag_.data();
  constexpr std::uint8_t kAwake = 1, kWalk = 2;
  const bool rows_known = pairs.row_start.size() == n + 1;  // else no rows yet: the first rebuild is due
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
  stale_ = false;
}

}  // namespace spreadsim
