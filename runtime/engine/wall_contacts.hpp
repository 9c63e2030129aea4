// The wall contacts: one slot per candidate (particle, body) with its history and touch flag, the bodies'
// exact load sums and the skins' nodal loads, and the walls-and-gather pass (the wall law, each particle's
// pair sums gathered, the second half-kick). System holds one and calls it in the step's order.
#pragma once
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "kernels/laws/contact.hpp"
#include "runtime/engine/device.hpp"
#include "runtime/engine/pair_contacts.hpp"
#include "runtime/engine/particles.hpp"
#include "runtime/engine/system_model.hpp"
#include "runtime/engine/walls.hpp"

namespace spreadsim {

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

struct WallHistoryRecord {
  std::uint64_t id = 0;
  std::uint32_t body = 0;
  ContactHistory history;
};

// What one walls pass reads and writes beside the room's own state: the particles it visits (null: every
// one, in order), whether it leaves the sleepers out (skip_sleepers) or kicks them (kick_sleepers: no
// freeze), and whether it applies the second half-kick (second_kick) or leaves it to the next drift
// (defer_kick).
struct WallPass {
  const SystemModel& model;
  ParticleStore& p;
  std::vector<WallBody>& walls;
  const PairContacts& pairs;
  const std::uint32_t* visit;
  std::size_t visits;
  bool skip_sleepers, kick_sleepers, second_kick, defer_kick;
};

class WallContacts {
 public:
  explicit WallContacts(Device& dev) : dev_(dev) {}
  // The instantiation of the law set `features` (feature_code) and no candidates yet for n particles.
  void reset(Features features, std::size_t n, const std::vector<WallBody>& walls);
  // No slots for n particles (a resume: the rebuild finds the candidates again).
  void clear(std::size_t n);
  // Each particle's forces and torques: its pair sums, then its wall contacts (the bodies' loads when
  // recording), then the second half-kick. Returns the smallest id of a particle with a non-finite force or
  // position (UINT64_MAX: none).
  std::uint64_t forces(const WallPass& pass) { return (this->*fn_)(pass); }
  // Candidates: the bodies whose surface comes within a particle's reach and two skins (half_skin: the
  // per-particle half-skins, null with uniform skins).
  void refresh_candidates(const ParticleStore& p, const std::vector<WallBody>& walls,
                          const SystemModel& model, const double* half_skin);
  // The squared displacement of body b (at `centre` now) since the candidates were found.
  double moved2(std::size_t b, Vec3 centre) const { return norm2(centre - centre_at_refresh_[b]); }
  // The slots follow their particles when the store is permuted or compacted: row k becomes row src[k].
  void gather_rows(const std::vector<std::uint32_t>& src);

  // The loads of the last pass run with record_loads on (the default; the runner switches it on only for the
  // steps whose loads it samples: the exact fixed-point sums are then skipped on the others).
  const std::vector<WallLoad>& loads() const { return loads_; }
  void set_record_loads(bool on) { record_loads_ = on; }
  bool record_loads() const { return record_loads_; }
  // The first evaluation (at set-up) must not advance the springs: it runs on a copy of the histories.
  std::vector<ContactHistory> histories() const { return hist_; }
  void restore_histories(std::vector<ContactHistory> h) { hist_ = std::move(h); }
  // The touching contacts by (id, body).
  std::vector<WallHistoryRecord> export_history(const ParticleStore& p) const;
  // A resume's record for particle i, into its slot (false: the body is no candidate, the contact has
  // opened).
  bool adopt(std::size_t i, const WallHistoryRecord& w);

 private:
  template <Features kF>
  std::uint64_t forces_and_gather(const WallPass& pass);
  void clear_load_buffers(std::size_t chunks, std::size_t walls);
  void apply_skin_loads(std::vector<WallBody>& walls);    // the deformable skins' nodal loads from this pass
  void sum_loads(std::size_t chunks, std::size_t walls);  // loads_ from the chunks' exact sums
  // gather_rows and refresh_candidates fill the next rows (next_*) and then swap them in: sized for n
  // particles, the slots laid out from next_count_, and finally exchanged with the live rows.
  void size_next_rows(std::size_t n);
  void lay_out_next_slots();
  void swap_in_next_rows();

  Device& dev_;
  // Sparse: rows in particle order, slots in body order; the slot of body b of particle i is row_[i] +
  // popcount(mask_[i] below bit b). A body that stops being a candidate loses its slot (the contact has
  // opened: its history restarts).
  std::vector<std::uint32_t> mask_;   // [N] candidate bodies of each particle (bit b = walls[b])
  std::vector<std::uint32_t> row_;    // [N + 1] first slot of each particle
  std::vector<ContactHistory> hist_;  // [slots]
  std::vector<std::uint8_t> active_;  // [slots] 1 while touching
  std::vector<Vec3> centre_at_refresh_;
  // The next rows (kept buffers, their contents rewritten every time).
  std::vector<std::uint32_t> next_mask_, next_row_, next_count_;
  std::vector<ContactHistory> next_hist_;
  std::vector<std::uint8_t> next_active_;
  std::vector<WallLoad> loads_;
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
  bool has_skin_ = false;
  bool record_loads_ = true;
  static constexpr std::size_t kChunk = 256;  // particles per chunk of the pass
  using Fn = std::uint64_t (WallContacts::*)(const WallPass&);
  Fn fn_ = nullptr;
};

}  // namespace spreadsim
