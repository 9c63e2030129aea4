// The pair contacts: the pair list, the contacts' histories and flags, the per-pair constants, the reverse
// shares and the owners' sums, and the pair loop (the scalar law, or the linear law in SIMD lanes,
// kernels/laws/contact_lanes.hpp). System holds one: it rebuilds the list (remember, build, carry, prepare),
// compacts it after a removal and runs forces() in the step's order; the walls pass gathers the sums.
#pragma once
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "kernels/laws/contact.hpp"
#include "runtime/engine/device.hpp"
#include "runtime/engine/neighbors.hpp"
#include "runtime/engine/particles.hpp"
#include "runtime/engine/system_model.hpp"

namespace spreadsim {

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

// Where the lanes' pair loop stops (benchmarks: the cost of each pass, by difference). walk: the row walk
// and range test with the separations stored in the lanes; pack: also the rest of each contact's inputs
// gathered into the lanes; law: also the law; full: also the results written back (a step's pair loop).
// Stopped early, the loop changes nothing but the flags and slots of pairs just out of range (as a full pass
// would) and the owners' sums (left zero); the scalar loop always runs in full.
enum class PairLoopStop : std::uint8_t { Walk, Pack, Law, Full };

// What one pair pass reads beside the room's own state: the rows it walks (null: every row, in order) and
// whether it leaves out the pairs between two sleepers.
struct PairPass {
  const SystemModel& model;
  const ParticleStore& p;
  const std::uint32_t* rows;
  std::size_t row_count;
  bool skip_sleepers;
  PairLoopStop stop = PairLoopStop::Full;
};

class PairContacts {
 public:
  // kInteracting: within interaction range at the last evaluation; kInContact: overlapping (history kept)
  static constexpr std::uint8_t kInteracting = 1, kInContact = 2;
  struct Reverse {
    Vec3 force;   // on the non-owner
    Vec3 torque;  // on the non-owner
  };
  struct OwnerSum {
    Vec3 force, torque;
  };
  // Particle i's pair force and torque after forces(), into F and T (zero on entry): its owner's sum (none
  // where its row is empty: the pair loop does not write it) plus its reverse shares in reverse-row order,
  // the order the trajectory's bits depend on. Raw pointers, so a caller's restrict-qualified copies are what
  // the loop reads.
  static void gather(std::size_t i, const std::uint32_t* __restrict row_start,
                     const std::uint32_t* __restrict rev_start, const OwnerSum* __restrict own,
                     const Reverse* __restrict rev, Vec3& F, Vec3& T) {
    if (row_start[i] != row_start[i + 1]) F = own[i].force, T = own[i].torque;
    for (std::uint32_t q = rev_start[i], qe = rev_start[i + 1]; q < qe; ++q) {
      F += rev[q].force;
      T += rev[q].torque;
    }
  }

  explicit PairContacts(Device& dev) : dev_(dev) {}
  // The kernel for the law set `features` (feature_code): SIMD lanes where the law allows them and the scene
  // has one material (the lanes hold one parameter set), else the scalar loop. Bitwise the same trajectory
  // either way.
  // mixed: the lanes in float (numerics.pair_precision = "mixed"); without lanes the scalar loop stays
  // double.
  void dispatch(Features features, int material_count, bool mixed = false);
  bool lanes() const { return lanes_on_; }
  bool mixed_lanes() const { return lanes_on_ && mixed_on_; }
  // Every listed pair's force: the owner's sum over its row (owner_sums), the non-owner's share in its
  // reverse slot (reverse_shares). Returns the smallest id of a pair overlapping beyond
  // model.max_overlap_fraction (UINT64_MAX: none).
  std::uint64_t forces(const PairPass& pass) { return (this->*fn_)(pass); }

  // The rebuild, in this order: remember() before the list changes (the old contacts by owner row), then the
  // new list is built into list(), carry() the histories over, prepare() the per-pair buffers (with_owners:
  // the owner of each pair, for the freeze).
  void remember(const ParticleStore& p);
  PairList& list() { return list_; }
  void carry(const ParticleStore& p);
  void prepare(const ParticleStore& p, bool with_owners);
  // A removal between rebuilds: the survivors keep their rows minus the pairs with a removed partner, and
  // every pair its history, flags, constants and reverse share (keep, new_index: Removal's; first: the first
  // particle index that moves).
  void compact(const std::vector<std::uint32_t>& keep, const std::vector<std::uint32_t>& new_index,
               std::size_t first, std::size_t n_old);
  // No list (a resume lists from its records): the next rebuild carries nothing.
  void clear();
  // A resume's records, sorted by key if they are not: each listed pair takes its record (refuses a key
  // listed twice).
  void adopt_records(const ParticleStore& p, std::vector<PairHistoryRecord> records);

  const PairList& list() const { return list_; }
  std::size_t pairs() const { return list_.pairs(); }
  std::size_t contact_count() const;      // overlapping pairs
  std::size_t interacting_count() const;  // pairs within interaction range at the last evaluation
  const std::vector<Reverse>& reverse_shares() const { return rev_out_; }
  // Each owner's sum; valid only where its row holds a listed pair (list().row_start[i] < row_start[i + 1]),
  // zero elsewhere.
  const std::vector<OwnerSum>& owner_sums() const { return owner_sum_; }
  const std::vector<std::uint32_t>& owners() const { return owner_; }  // [pairs] with_owners only
  // The first evaluation (at set-up) must not advance the springs: it runs on a copy of the histories.
  std::vector<ContactHistory> histories() const { return hist_; }
  void restore_histories(std::vector<ContactHistory> h) { hist_ = std::move(h); }

  // Each in-contact pair's place in the list with its stable-id key, in key order; one record.
  std::vector<PairHistorySlot> history_order(const ParticleStore& p) const;
  PairHistoryRecord record(const ParticleStore& p, PairHistorySlot s) const {
    return {p.id[s.row], p.id[list_.other[s.slot]], hist_[s.slot]};
  }
  const ContactHistory& history_at(std::uint32_t slot) const { return hist_[slot]; }
  bool listed(const ParticleStore& p, std::uint64_t id_a, std::uint64_t id_b) const;
  const ContactHistory* history(const ParticleStore& p, std::uint64_t id_a, std::uint64_t id_b) const;
  // f(i, j, d, dist) for every listed pair: d = x_j - x_i (minimum image), dist = |d| (diagnostics, serial).
  template <class F>
  void for_each_listed(const ParticleStore& p, const PeriodicBox& box, F&& f) const {
    for (std::size_t i = 0; i + 1 < list_.row_start.size(); ++i)
      for (std::uint32_t k = list_.row_start[i]; k < list_.row_start[i + 1]; ++k) {
        const std::uint32_t j = list_.other[k];
        Vec3 d = p.position[j] - p.position[i];
        d = {box.min_image(d.x, 0), box.min_image(d.y, 1), box.min_image(d.z, 2)};
        f(i, static_cast<std::size_t>(j), d, norm(d));
      }
  }

 private:
  template <Features kF>
  std::uint64_t forces_scalar(const PairPass& pass);
  template <Features kF, class R>
  std::uint64_t forces_lanes(const PairPass& pass);
  struct Sweep;  // the row walk and range test both pair loops share

  Device& dev_;
  PairList list_;
  std::vector<ContactHistory> hist_;  // [pairs] in pair-list order
  std::vector<std::uint8_t> active_;  // [pairs] kInteracting | kInContact
  // [pairs] in reverse-row order (zero when not interacting); during a rebuild, from remember() to
  // prepare(), it holds the old contacts' springs instead
  std::vector<Reverse> rev_out_;
  std::vector<std::uint32_t> rev_pos_;  // [pairs] pair -> its position in the reverse rows
  // [N] each owner's sum over its row; not written for an empty row (the early-fall settle has few pairs
  // among tens of thousands of particles): its sum is zero, as readers take it from the row's bounds
  std::vector<OwnerSum> owner_sum_;
  std::vector<PairConstants> const_;  // [pairs] sqrt(m_eff), R_eff of each pair
  std::vector<std::uint32_t> owner_;  // [pairs] the owner i of each pair (only with the freeze)
  // The old contacts while a rebuild carries them over (remember to carry), in rows by owner in the
  // partners' id order: the rows' starts (old owner index), an owner id's old index, each contact's partner
  // id and stick flags (bit 0 tangential, 1 rolling); the springs lie in rev_out_ (dead until prepare()
  // refills it). Kept buffers, like the count scratch and a removal's pair map.
  std::vector<std::uint32_t> old_row_start_, old_index_of_id_, old_partner_, count_, pair_map_;
  std::vector<std::uint8_t> old_stuck_;
  using Fn = std::uint64_t (PairContacts::*)(const PairPass&);
  Fn fn_ = nullptr;
  bool lanes_on_ = false;
  bool mixed_on_ = false;
};

}  // namespace spreadsim
