#include "runtime/engine/removal.hpp"

#include <algorithm>

namespace spreadsim {

bool Removal::select(const ParticleStore& p, const SystemModel& model, double time_s) {
  const Vec3 hi = model.keep_hi;
  auto outside = [&](const Vec3& x) { return model.outside(x); };
  // Cause: over the top of the domain, off the bed's end (beyond it, or fallen below the substrate past it),
  // behind the reservoir's rear wall (thrown back off a tool, fallen where the scene has no floor), or
  // elsewhere (below the floor, out in y).
  auto cause = [&](const Vec3& x) {
    if (x.z > hi.z) return RemovalCause::Top;
    if (x.x > hi.x || (x.x > model.bed_end_x && x.z < model.drop_z)) return RemovalCause::BedEnd;
    if (x.x < model.reservoir_rear_x) return RemovalCause::BehindReservoir;
    return RemovalCause::Other;
  };
  std::size_t out_count = 0;
  for (const Vec3& x : p.position) out_count += outside(x);
  if (out_count == 0) return false;
  keep_.clear();
  keep_.reserve(p.size() - out_count);
  const std::size_t logged = tally_.log.size();
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (outside(p.position[i])) {
      const RemovalCause why = cause(p.position[i]);
      const int c = static_cast<int>(why);
      ++tally_.count[c];
      tally_.mass_kg[c] += 1.0 / p.inv_mass[i];
      tally_.log.push_back({p.id[i], time_s, p.position[i], p.velocity[i], p.radius[i], why});
    } else {
      keep_.push_back(static_cast<std::uint32_t>(i));
    }
  }
  std::sort(tally_.log.begin() + static_cast<std::ptrdiff_t>(logged), tally_.log.end(),
            [](const RemovalRecord& a, const RemovalRecord& b) { return a.id < b.id; });
  return true;
}

const std::vector<std::uint32_t>& Removal::new_index(std::size_t n_old, std::size_t first) {
  new_index_.resize(n_old);
  dev_.launch(
      "removal.new_index", n_old, [&](std::size_t i) { new_index_[i] = i < first ? i : kNoIndex; }, 4096);
  for (std::size_t a = first; a < keep_.size(); ++a) new_index_[keep_[a]] = static_cast<std::uint32_t>(a);
  return new_index_;
}

}  // namespace spreadsim
