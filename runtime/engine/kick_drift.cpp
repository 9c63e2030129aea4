// The step's first half-kick and drift (System::kick_drift). Its own translation unit because it is compiled
// with -fno-trapping-math (CMakeLists.txt): GCC 12 if-converts kick_drift_block's selects, and so vectorises
// it, only then. That flag changes no computed value (it lets the compiler evaluate floating-point operations
// whose result is then not selected, and ignore that they might raise a flag); the checkpoint hashes of
// benchmarks/README.md are the same with it.
#include <algorithm>
#include <atomic>
#include <limits>

#include "kernels/integrate/kick_drift_block.hpp"
#include "runtime/engine/system.hpp"

namespace spreadsim {

// Every particle that moves, by runs of consecutive particles (kick_drift_block, vectorised): without the
// freeze fixed blocks, with it the awake particles' runs (a sleeper is held still: its velocities exactly
// zero, its position as it was; its checks passed on the step it fell asleep and cannot change, and its
// displacement since the rebuild was within its skin then, or the rebuild came, so it never asks for one).
// Without the freeze's lists (the tests' reference) particle by particle, each sleeper tested. Positions are
// wrapped into the periodic box at every drift (not only at rebuilds), so a trajectory does not depend on
// when the neighbour list happened to be rebuilt.
System::DriftOutcome System::kick_drift() {
  const std::size_t n = p_.size();
  KickDriftConstants c;
  c.dt = model_.dt_s;
  c.half_dt = 0.5 * model_.dt_s;
  c.gravity = model_.gravity;
  for (int a = 0; a < 3; ++a) c.periodic[a] = model_.box.periodic[a];
  c.box_lo = model_.box.lo;
  c.box_length = model_.box.length;
  c.keep_lo = model_.keep_lo;
  c.keep_hi = model_.keep_hi;
  c.bed_end_x = model_.bed_end_x;
  c.drop_z = model_.drop_z;
  c.max_speed2 = model_.max_speed_m_s > 0.0 ? model_.max_speed_m_s * model_.max_speed_m_s : 1e300;
  // The rebuild trigger: uniform, the largest squared displacement against (skin / 2)^2; per particle, the
  // largest excess d_i^2 - h_i^2 against 0.
  c.skin_weight = model_.per_particle_skins ? 1.0 : 0.0;
  const bool twice = kick_pending_;  // the last step's second half-kick first, with the same force
  kick_pending_ = false;
  Vec3* xs = p_.position.data();
  Vec3* vs = p_.velocity.data();
  Vec3* ws = p_.angular_velocity.data();
  const Vec3* fs = p_.force.data();
  const Vec3* ts = p_.torque.data();
  const double* inv_m = p_.inv_mass.data();
  const double* inv_i = p_.inv_inertia.data();
  const std::uint8_t* asleep = p_.asleep.data();
  const Vec3* x0 = x_at_rebuild_.data();
  const double* skin2 = half_skin2_.data();
  const bool freezing = freeze_.active();
  std::atomic<bool> bad{false}, left{false};
  auto note = [&](KickDriftFlags f) {
    if (f.non_finite || f.too_fast) bad.store(true, std::memory_order_relaxed);
    if (f.left) left.store(true, std::memory_order_relaxed);
  };
  auto run = [&](std::size_t b, std::size_t m, double* measure) {
    const auto block = twice ? kick_drift_block<true> : kick_drift_block<false>;
    note(block(m, xs + b, vs + b, ws + b, fs + b, ts + b, inv_m + b, inv_i + b, x0 + b, skin2 + b, c,
               measure));
  };
  double max_d2 = 0.0;  // a max is exact: any chunking gives the same
  if (freezing && !freeze_.lists()) {
    max_d2 = dev_.reduce(
        "integrate.kick_drift", n, 0.0,
        [&](std::size_t i) {
          double measure = -std::numeric_limits<double>::infinity();
          if (!asleep[i]) run(i, 1, &measure);
          return measure;
        },
        [](double a, double b) { return std::max(a, b); }, 512);
  } else {
    const std::vector<std::pair<std::uint32_t, std::uint32_t>>* runs = &drift_runs_;
    if (freezing) {
      freeze_.refresh_lists_if_stale(p_, pairs_.list());
      runs = &freeze_.awake_runs();
    } else if (drift_runs_.empty() || drift_runs_.back().first + drift_runs_.back().second != n) {
      drift_runs_.clear();
      for (std::size_t b = 0; b < n; b += kDriftRun)
        drift_runs_.push_back({static_cast<std::uint32_t>(b),
                               static_cast<std::uint32_t>(std::min<std::size_t>(kDriftRun, n - b))});
    }
    drift_measure_.resize(n);
    drift_run_max_.assign(runs->size(), 0.0);
    double* measure = drift_measure_.data();
    dev_.launch(
        "integrate.kick_drift", runs->size(),
        [&](std::size_t k) {
          const auto [b, m] = (*runs)[k];
          run(b, m, measure + b);
          double acc = 0.0;
          for (std::size_t i = b; i < std::size_t{b} + m; ++i) acc = std::max(acc, measure[i]);
          drift_run_max_[k] = acc;
        },
        1);
    for (double m : drift_run_max_) max_d2 = std::max(max_d2, m);
  }
  DriftOutcome out{max_d2, left.load(), UINT64_MAX, UINT64_MAX};
  if (bad.load())  // rare: the smallest id of each kind, as the checks after the drift find them
    for (std::size_t i = 0; i < n; ++i) {
      if (freezing && asleep[i]) continue;
      if (!is_finite(xs[i]) || !is_finite(vs[i]) || !is_finite(ws[i]))
        out.nan_id = std::min(out.nan_id, p_.id[i]);
      else if (norm2(vs[i]) > c.max_speed2)
        out.fast_id = std::min(out.fast_id, p_.id[i]);
    }
  return out;
}

}  // namespace spreadsim
