// Removal: the particles beyond the model's bounds leave the simulation, counted by cause, their mass
// summed and each logged (never silently lost). System holds one and calls it at rebuilds and between them.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "runtime/engine/device.hpp"
#include "runtime/engine/particles.hpp"
#include "runtime/engine/system_model.hpp"

namespace spreadsim {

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

class Removal {
 public:
  explicit Removal(Device& dev) : dev_(dev) {}
  // The particles of p outside the model's bounds at time_s: counted, their mass summed, logged (one step's
  // removals in id order: the log does not depend on the store's order, that is, on when the list was last
  // rebuilt). Returns whether any left; keep() then holds the survivors' old indices in order, and the caller
  // compacts every field by it.
  bool select(const ParticleStore& p, const SystemModel& model, double time_s);
  const std::vector<std::uint32_t>& keep() const { return keep_; }
  // After select(): each old index's new one (kNoIndex: removed) for n_old particles, the identity before
  // `first` (the first index that moves).
  const std::vector<std::uint32_t>& new_index(std::size_t n_old, std::size_t first);
  const RemovalTally& tally() const { return tally_; }
  void restore(const RemovalTally& t) { tally_ = t; }  // a resumed run's
  // Removals between rebuilds (System::remove_escaped_in_place).
  std::uint64_t compactions() const { return compactions_; }
  void count_compaction() { ++compactions_; }
  void restore_compactions(std::uint64_t n) { compactions_ = n; }

 private:
  Device& dev_;
  RemovalTally tally_;
  std::vector<std::uint32_t> keep_, new_index_;  // kept buffers
  std::uint64_t compactions_ = 0;
};

}  // namespace spreadsim
