#include "runtime/engine/pair_contacts.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <stdexcept>
#include <string>

#include "kernels/laws/contact_lanes.hpp"
#include "runtime/engine/kept_buffers.hpp"

namespace spreadsim {

namespace {

std::uint64_t pair_key(std::uint64_t a, std::uint64_t b) { return a < b ? (a << 32) | b : (b << 32) | a; }

// Compacts rows of a CSR table in place (entries only move down): row a becomes old row keep[a] (keep
// increasing), holding the entries for which move(old entry, new entry, a) returns true after copying the
// entry's payload. Rows before FIRST stay where they are, untouched (the caller knows keep[a] == a there and
// that none of their entries goes). START gets keep.size() + 1 offsets; returns the entry count.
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

// The part both pair loops share: the arrays they read and write, as local restrict pointers (the compiler
// may keep them in registers across the history and output stores), and the walk along a row: prefetch, the
// sleeper skip, the minimum image and the range test. A pair that has just left the range gets its history
// and reverse slot reset; every pair goes to the caller with whether it is to be evaluated (row_pairs).
struct PairContacts::Sweep {
  const double Lx, Ly, Lz;
  const bool px, py, pz;
  const double reach;
  const Vec3* __restrict x;
  const double* __restrict r;
  const std::uint32_t* __restrict row;
  const std::uint32_t* __restrict other;
  ContactHistory* __restrict hist;
  std::uint8_t* __restrict state;
  Reverse* __restrict rev_out;
  const std::uint32_t* __restrict rev_pos;
  const std::uint8_t* __restrict asleep;
  const bool skip_sleepers;
  const std::size_t last_pair;
  static constexpr std::size_t kPrefetchAhead = 8;

  Sweep(PairContacts& c, const PairPass& pass, double reach_m)
      : Lx(pass.model.box.length.x),
        Ly(pass.model.box.length.y),
        Lz(pass.model.box.length.z),
        px(pass.model.box.periodic[0]),
        py(pass.model.box.periodic[1]),
        pz(pass.model.box.periodic[2]),
        reach(reach_m),
        x(pass.p.position.data()),
        r(pass.p.radius.data()),
        row(c.list_.row_start.data()),
        other(c.list_.other.data()),
        hist(c.hist_.data()),
        state(c.active_.data()),
        rev_out(c.rev_out_.data()),
        rev_pos(c.rev_pos_.data()),
        asleep(pass.p.asleep.data()),
        skip_sleepers(pass.skip_sleepers),
        last_pair(c.list_.pairs() > 0 ? c.list_.pairs() - 1 : 0) {}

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
    if (px) d.x = min_image_wrapped(d.x, Lx);
    if (py) d.y = min_image_wrapped(d.y, Ly);
    if (pz) d.z = min_image_wrapped(d.z, Lz);
    const double rj = r[j];
    const double cut = ri + rj + reach;
    const double dist2 = norm2(d);
    return {j, d, dist2, rj, dist2 < cut * cut};
  }
  // The pair just separated: its history restarts, its reverse slot returns to zero.
  void reset_pair(std::size_t k) const {
    hist[k] = ContactHistory{};
    state[k] = 0;
    rev_out[rev_pos[k]] = Reverse{};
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
std::uint64_t PairContacts::forces_scalar(const PairPass& pass) {
  const SystemModel& model = pass.model;
  const ParticleStore& p = pass.p;
  const double dt = model.dt_s;
  const Sweep sweep(*this, pass, kF.adhesion ? model.adhesion_reach_m : 0.0);
  const std::size_t m = static_cast<std::size_t>(model.material_count);
  const ContactParams* __restrict table = model.pair_params.data();
  const Vec3* __restrict v = p.velocity.data();
  const Vec3* __restrict w = p.angular_velocity.data();
  const PairConstants* __restrict pconst = const_.data();
  const std::uint32_t* __restrict mat = p.material.data();
  const std::uint64_t* __restrict ids = p.id.data();
  ContactHistory* __restrict hist = hist_.data();
  std::uint8_t* __restrict state = active_.data();
  Reverse* __restrict rev_out = rev_out_.data();
  const std::uint32_t* __restrict rev_pos = rev_pos_.data();
  OwnerSum* __restrict own = owner_sum_.data();
  const double max_overlap = model.max_overlap_fraction;
  std::atomic<std::uint64_t> overlap_id{UINT64_MAX};
  const std::uint32_t* __restrict rows = pass.rows;
  dev_.launch(
      "contacts.pairs", rows ? pass.row_count : p.size(),
      [&](std::size_t row_index) {
        const std::size_t i = rows ? rows[row_index] : row_index;
        if (sweep.row[i] == sweep.row[i + 1]) return;  // no listed pair: its sum is not written (zero)
        const double ri = p.radius[i];
        Vec3 F_own{}, T_own{};  // the owner's sum, in row (partner-id) order
        sweep.row_pairs(i, v, w, [&](std::uint32_t k, const Sweep::Separation& s, bool keep) {
          if (!keep) return;
          const std::uint32_t j = s.j;
          const double rj = s.rj;
          const PairSeparation sep = pair_separation(s.d, s.dist2);
          const ContactParams& prm = table[mat[i] * m + mat[j]];
          const ContactKinematics c =
              pair_kinematics(sep.d, sep.dist, ri, rj, v[i], v[j], w[i], w[j], pconst[k]);
          const PairLoads f = pair_loads(c, contact_forces<kF>(prm, c, hist[k], dt), rj);
          state[k] = kInteracting | (c.gap < 0.0 ? kInContact : 0);
          if (-c.gap > max_overlap * rj) record_smallest_id(overlap_id, std::min(ids[i], ids[j]));
          F_own += f.force;
          T_own += f.torque_i;
          // The non-owner's share goes to its slot in reverse-row order, so the gather reads it contiguously.
          rev_out[rev_pos[k]] = {-f.force, f.torque_j};
        });
        own[i] = {F_own, T_own};
      },
      128);
  return overlap_id.load();
}

void PairContacts::dispatch(Features features, int material_count, bool mixed) {
  static constexpr auto scalar_table =
      dispatch_table([]<Features kF>() { return &PairContacts::forces_scalar<kF>; });
  static constexpr auto lanes_table = dispatch_table([]<Features kF>() {
    if constexpr (contact_lanes_supported<kF>())
      return &PairContacts::forces_lanes<kF, double>;
    else
      return &PairContacts::forces_scalar<kF>;
  });
  static constexpr auto mixed_table = dispatch_table([]<Features kF>() {
    if constexpr (contact_lanes_supported<kF>())
      return &PairContacts::forces_lanes<kF, float>;
    else
      return &PairContacts::forces_scalar<kF>;
  });
  const std::size_t code = feature_code(features);
  // The lanes hold one parameter set: a scene of one material.
  lanes_on_ = material_count == 1 && scalar_table[code] != lanes_table[code];
  mixed_on_ = mixed;
  fn_ = !lanes_on_ ? scalar_table[code] : mixed ? mixed_table[code] : lanes_table[code];
}

// forces_scalar with the law in SIMD lanes: the range test and the packing per pair as in forces_scalar, the
// law for a batch of kContactLanes contacts at once (contact_lanes), then the results written back in pair
// order. The owner's sums take the same additions in the same order, so with R = double every bit is
// forces_scalar's. R = float (numerics.pair_precision = "mixed"): each input rounded to float on the way in
// (d = x_j - x_i is taken in double first), the law in float, the results back in double; the sums, the
// stored springs and the range test stay double, so the run is still the same bits at any thread count.
template <Features kF, class R>
std::uint64_t PairContacts::forces_lanes(const PairPass& pass) {
  const SystemModel& model = pass.model;
  const ParticleStore& p = pass.p;
  const R dt = static_cast<R>(model.dt_s);
  const Sweep sweep(*this, pass, kF.adhesion ? model.adhesion_reach_m : 0.0);
  const BasicContactParams<R> prm = contact_params_as<R>(model.pair_params.front());
  const Vec3* __restrict v = p.velocity.data();
  const Vec3* __restrict w = p.angular_velocity.data();
  const PairConstants* __restrict pconst = const_.data();
  const std::uint64_t* __restrict ids = p.id.data();
  const double* __restrict r = p.radius.data();
  ContactHistory* __restrict hist = hist_.data();
  std::uint8_t* __restrict state = active_.data();
  Reverse* __restrict rev_out = rev_out_.data();
  const std::uint32_t* __restrict rev_pos = rev_pos_.data();
  OwnerSum* __restrict own = owner_sum_.data();
  const double max_overlap = model.max_overlap_fraction;
  std::atomic<std::uint64_t> overlap_id{UINT64_MAX};
  const std::uint32_t* __restrict rows = pass.rows;
  const bool pack = pass.stop >= PairLoopStop::Pack, law = pass.stop >= PairLoopStop::Law,
             write_back = pass.stop == PairLoopStop::Full;  // all true in a step (benchmarks stop earlier)
  dev_.launch_blocks(
      "contacts.pairs", rows ? pass.row_count : p.size(),
      [&](std::size_t begin, std::size_t end) {
        BasicContactLanes<R> b;
        const auto in = [](double v) { return static_cast<R>(v); };
        std::uint32_t lane_pair[kContactLanes], lane_owner[kContactLanes], lane_other[kContactLanes];
        int count = 0;
        auto run_batch = [&] {
          if (!pack) count = 0;
          for (int l = 0; l < count; ++l) {  // the rest of each contact's inputs
            const std::uint32_t k = lane_pair[l], i = lane_owner[l], j = lane_other[l];
            const Vec3 vi = v[i], wi = w[i], vj = v[j], wj = w[j];
            const ContactHistory& h = hist[k];
            b.ri[l] = in(r[i]);
            b.vix[l] = in(vi.x), b.viy[l] = in(vi.y), b.viz[l] = in(vi.z);
            b.vjx[l] = in(vj.x), b.vjy[l] = in(vj.y), b.vjz[l] = in(vj.z);
            b.wix[l] = in(wi.x), b.wiy[l] = in(wi.y), b.wiz[l] = in(wi.z);
            b.wjx[l] = in(wj.x), b.wjy[l] = in(wj.y), b.wjz[l] = in(wj.z);
            b.sqrt_m_eff[l] = in(pconst[k].sqrt_m_eff), b.r_eff[l] = in(pconst[k].r_eff);
            b.tx[l] = in(h.tangential.spring.x), b.ty[l] = in(h.tangential.spring.y);
            b.tz[l] = in(h.tangential.spring.z), b.t_stuck[l] = h.tangential.stuck ? R(1) : R(0);
            b.rx[l] = in(h.rolling.spring.x), b.ry[l] = in(h.rolling.spring.y);
            b.rz[l] = in(h.rolling.spring.z), b.r_stuck[l] = h.rolling.stuck ? R(1) : R(0);
          }
          if (law) contact_lanes<kF>(prm, dt, count, b);
          if (!write_back) count = 0;
          for (int l = 0; l < count; ++l) {
            const std::uint32_t k = lane_pair[l], i = lane_owner[l];
            hist[k] = {{{b.tx[l], b.ty[l], b.tz[l]}, b.t_stuck[l] != R(0)},
                       {{b.rx[l], b.ry[l], b.rz[l]}, b.r_stuck[l] != R(0)}};
            const double gap = b.gap[l];
            state[k] = kInteracting | (gap < 0.0 ? kInContact : 0);
            if (-gap > max_overlap * static_cast<double>(b.rj[l]))
              record_smallest_id(overlap_id, std::min(ids[i], ids[lane_other[l]]));
            const Vec3 force{b.fx[l], b.fy[l], b.fz[l]};
            own[i].force += force;
            own[i].torque += Vec3{b.tix[l], b.tiy[l], b.tiz[l]};
            rev_out[rev_pos[k]] = {-force, {b.tjx[l], b.tjy[l], b.tjz[l]}};
          }
          count = 0;
        };
        for (std::size_t row_index = begin; row_index < end; ++row_index) {
          const std::size_t i = rows ? rows[row_index] : row_index;
          if (sweep.row[i] == sweep.row[i + 1]) continue;  // no listed pair: its sum is not written (zero)
          own[i] = {};  // the owner's sum, in row (partner-id) order, as the batches come back
          sweep.row_pairs(i, v, w, [&](std::uint32_t k, const Sweep::Separation& s, bool keep) {
            b.dx[count] = in(s.d.x), b.dy[count] = in(s.d.y), b.dz[count] = in(s.d.z);
            b.dist2[count] = in(s.dist2);
            b.rj[count] = in(s.rj);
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
  return overlap_id.load();
}

// The contacts of the old list (about 60 % of the listed pairs), before the removal and the reorder change
// the indices: per owner row, in the row's order (the partners' ids), with the owners' old indices by id.
// Counted, scanned and filled in parallel; the springs go into the reverse-share buffer, which is dead from
// here until prepare() refills it and at least as long (every contact is a listed pair), so the rebuild holds
// no second history buffer (5 bytes a contact and 4 an id beside it, kept buffers).
void PairContacts::remember(const ParticleStore& p) {
  const std::size_t n = p.size();
  std::vector<std::uint32_t>& start = old_row_start_;
  if (list_.row_start.size() != n + 1 || active_.size() != list_.pairs()) {
    start.clear();  // no list to carry (set-up, a resume: the histories come from its records)
    return;
  }
  std::uint64_t max_id = 0;
  for (std::uint64_t id : p.id) max_id = std::max(max_id, id);
  std::vector<std::uint32_t>& index_of_id = old_index_of_id_;
  resize_kept(index_of_id, max_id + 1);
  std::fill(index_of_id.begin(), index_of_id.end(), kNoIndex);
  std::vector<std::uint32_t>& count = count_;
  resize_kept(count, n);
  dev_.launch(
      "rebuild.count_contacts", n,
      [&](std::size_t i) {
        std::uint32_t c = 0;
        for (std::uint32_t k = list_.row_start[i]; k < list_.row_start[i + 1]; ++k)
          c += (active_[k] & kInContact) != 0;
        count[i] = c;
        index_of_id[p.id[i]] = static_cast<std::uint32_t>(i);
      },
      1024);
  resize_kept(start, n + 1);
  const std::uint64_t contacts = dev_.exclusive_scan(count, std::span(start).first(n));
  start[n] = static_cast<std::uint32_t>(contacts);
  if (contacts > rev_out_.size()) throw std::logic_error("remember_active_pairs: more contacts than pairs");
  resize_kept(old_partner_, contacts);
  resize_kept(old_stuck_, contacts);
  Reverse* springs = rev_out_.data();
  dev_.launch(
      "rebuild.remember_contacts", n,
      [&](std::size_t i) {
        std::uint32_t q = start[i];
        for (std::uint32_t k = list_.row_start[i]; k < list_.row_start[i + 1]; ++k) {
          if (!(active_[k] & kInContact)) continue;
          const ContactHistory& h = hist_[k];
          springs[q] = {h.tangential.spring, h.rolling.spring};
          old_stuck_[q] = static_cast<std::uint8_t>((h.tangential.stuck ? 1 : 0) | (h.rolling.stuck ? 2 : 0));
          old_partner_[q] = static_cast<std::uint32_t>(p.id[list_.other[k]]);  // ids < 2^32 (checked)
          ++q;
        }
      },
      1024);
}

// Carry the contacts' histories over: the owner of a pair depends only on radius and id, so an old contact
// lies in its owner's old row, and the new row and the old one are both in the partners' id order: one merge
// walk over the two finds each new pair's history. Every new pair is written (no fill before).
void PairContacts::carry(const ParticleStore& p) {
  const std::size_t n = p.size(), np = list_.pairs();
  resize_kept(hist_, np);
  resize_kept(active_, np);
  const std::vector<std::uint32_t>& start = old_row_start_;
  const std::uint32_t* index_of_id = old_index_of_id_.data();
  const std::uint64_t ids = start.empty() ? 0 : old_index_of_id_.size();
  const std::uint32_t* partner = old_partner_.data();
  const std::uint8_t* stuck = old_stuck_.data();
  const Reverse* springs = rev_out_.data();  // the old springs, in the old contacts' order
  dev_.launch(
      "rebuild.history_merge", n,
      [&](std::size_t i) {
        const std::uint64_t a = p.id[i];
        const std::uint32_t o = a < ids ? index_of_id[a] : kNoIndex;
        std::uint32_t q = o != kNoIndex ? start[o] : 0;
        const std::uint32_t qe = o != kNoIndex ? start[o + 1] : 0;
        for (std::uint32_t k = list_.row_start[i]; k < list_.row_start[i + 1]; ++k) {
          const std::uint64_t b = p.id[list_.other[k]];
          while (q < qe && partner[q] < b) ++q;
          if (q < qe && partner[q] == b) {
            hist_[k] = {{springs[q].force, (stuck[q] & 1) != 0}, {springs[q].torque, (stuck[q] & 2) != 0}};
            active_[k] = kInContact;
          } else {
            hist_[k] = ContactHistory{};
            active_[k] = 0;
          }
        }
      },
      256);
}

// The per-pair buffers of the new list: reverse slots, owner sums, constants and owners.
void PairContacts::prepare(const ParticleStore& p, bool with_owners) {
  const std::size_t n = p.size(), np = list_.pairs();
  assign_kept(rev_out_, np, Reverse{});
  resize_kept(rev_pos_, np);
  owner_sum_.resize(n);
  dev_.launch(
      "rebuild.reverse_positions", np, [&](std::size_t q) { rev_pos_[list_.rev_pair[q]] = q; }, 4096);
  resize_kept(const_, np);
  if (with_owners) resize_kept(owner_, np);  // only the freeze reads the owners
  dev_.launch(
      "rebuild.pair_constants", n,
      [&](std::size_t i) {
        for (std::uint32_t k = list_.row_start[i]; k < list_.row_start[i + 1]; ++k) {
          const std::uint32_t j = list_.other[k];
          const_[k] = pair_constants(p.radius[i], p.radius[j], p.inv_mass[i], p.inv_mass[j]);
          if (with_owners) owner_[k] = static_cast<std::uint32_t>(i);
        }
      },
      256);
}

// The trajectory is the one a full rebuild would give: the sums run in stable-id order (rows by partner id,
// reverse rows by owner id), and a dropped pair is one the full rebuild would not have listed.
void PairContacts::compact(const std::vector<std::uint32_t>& keep,
                           const std::vector<std::uint32_t>& new_index, std::size_t first,
                           std::size_t n_old) {
  const std::size_t n = keep.size();
  // The first pair and reverse entry that move or go: the rows and reverse rows of the removed particles,
  // and the pairs with a removed partner (in the partner's reverse row) or owner (in the owner's row).
  std::uint32_t k0 = list_.row_start[first], r0 = list_.rev_start[first];
  for (std::size_t i = first; i < n_old; ++i) {
    if (new_index[i] != kNoIndex) continue;
    for (std::uint32_t r = list_.rev_start[i]; r < list_.rev_start[i + 1]; ++r)
      k0 = std::min(k0, list_.rev_pair[r]);
    for (std::uint32_t k = list_.row_start[i]; k < list_.row_start[i + 1]; ++k)
      r0 = std::min(r0, rev_pos_[k]);
  }
  const std::size_t row0 = row_holding(list_.row_start, first, k0);
  const std::size_t rev_row0 = row_holding(list_.rev_start, first, r0);
  const std::uint32_t kept_pairs = list_.row_start[row0], kept_rev = list_.rev_start[rev_row0];
  // Rows, in place (a survivor's entries only move down): the pairs of removed owners or partners go.
  std::vector<std::uint32_t>& pair_map = pair_map_;  // old pair -> new, kNoIndex if dropped
  resize_kept(pair_map, list_.pairs());
  const bool owners = owner_.size() == list_.pairs();
  dev_.launch(
      "removal.pair_map", list_.pairs(),
      [&](std::size_t k) {
        if (k < kept_pairs) {  // in place; only the partner's index may change
          pair_map[k] = static_cast<std::uint32_t>(k);
          list_.other[k] = new_index[list_.other[k]];
        } else {
          pair_map[k] = kNoIndex;
        }
      },
      4096);
  const std::uint32_t q =
      compact_rows(list_.row_start, keep, row0, [&](std::uint32_t k, std::uint32_t q_new, std::size_t a) {
        const std::uint32_t j = new_index[list_.other[k]];
        if (j == kNoIndex) return false;
        pair_map[k] = q_new;
        list_.other[q_new] = j;
        hist_[q_new] = hist_[k];
        active_[q_new] = active_[k];
        const_[q_new] = const_[k];
        if (owners) owner_[q_new] = static_cast<std::uint32_t>(a);
        return true;
      });
  // Reverse rows, in place, in their order (owner id within each row); the reverse shares move with them.
  dev_.launch(
      "removal.reverse_map", kept_rev,
      [&](std::size_t r) { list_.rev_pair[r] = pair_map[list_.rev_pair[r]]; }, 4096);
  const std::uint32_t w =
      compact_rows(list_.rev_start, keep, rev_row0, [&](std::uint32_t r, std::uint32_t w_new, std::size_t) {
        const std::uint32_t k = pair_map[list_.rev_pair[r]];
        if (k == kNoIndex) return false;
        list_.rev_pair[w_new] = k;
        rev_out_[w_new] = rev_out_[r];
        return true;
      });
  if (w != q) throw std::logic_error("remove_escaped_in_place: reverse rows and rows disagree");
  for (auto* v : {&list_.other, &rev_pos_, &list_.rev_pair}) v->resize(q);
  hist_.resize(q);
  active_.resize(q);
  const_.resize(q);
  rev_out_.resize(q);
  if (owners) owner_.resize(q);
  dev_.launch(
      "removal.reverse_positions", q,
      [&](std::size_t r) { rev_pos_[list_.rev_pair[r]] = static_cast<std::uint32_t>(r); }, 4096);
  owner_sum_.resize(n);  // rewritten by every pair evaluation
}

void PairContacts::clear() {
  list_ = PairList{};
  hist_.clear();
  active_.clear();
}

void PairContacts::adopt_records(const ParticleStore& p, std::vector<PairHistoryRecord> pairs) {
  // The records are looked up by key where they are (a checkpoint holds them in key order; no key array
  // beside them: at 105,000 particles that was 4 MB of a resume's peak).
  auto key_of = [](const PairHistoryRecord& r) { return pair_key(r.id_a, r.id_b); };
  auto by_key = [&](const PairHistoryRecord& a, const PairHistoryRecord& b) { return key_of(a) < key_of(b); };
  if (!std::is_sorted(pairs.begin(), pairs.end(), by_key)) std::sort(pairs.begin(), pairs.end(), by_key);
  for (std::size_t r = 1; r < pairs.size(); ++r)
    if (key_of(pairs[r]) == key_of(pairs[r - 1]))
      throw std::invalid_argument("checkpoint: the pair history of ids " + std::to_string(pairs[r].id_a) +
                                  ", " + std::to_string(pairs[r].id_b) + " is listed twice");
  for (std::size_t i = 0; i + 1 < list_.row_start.size(); ++i)
    for (std::uint32_t k = list_.row_start[i]; k < list_.row_start[i + 1]; ++k) {
      const std::uint64_t key = pair_key(p.id[i], p.id[list_.other[k]]);
      auto it = std::lower_bound(pairs.begin(), pairs.end(), key,
                                 [&](const PairHistoryRecord& r, std::uint64_t v) { return key_of(r) < v; });
      if (it != pairs.end() && key_of(*it) == key) {
        hist_[k] = it->history;
        active_[k] = kInContact;
      }
    }
}

std::vector<PairHistorySlot> PairContacts::history_order(const ParticleStore& p) const {
  std::vector<PairHistorySlot> order;
  order.reserve(contact_count());
  for (std::size_t i = 0; i + 1 < list_.row_start.size(); ++i)
    for (std::uint32_t k = list_.row_start[i]; k < list_.row_start[i + 1]; ++k)
      if (active_[k] & kInContact)
        order.push_back({pair_key(p.id[i], p.id[list_.other[k]]), static_cast<std::uint32_t>(i), k});
  // Each pair is listed once (on its owner's row), so the keys are unique and the order is the ids' alone.
  std::sort(order.begin(), order.end(), [](const auto& a, const auto& b) { return a.key < b.key; });
  return order;
}

std::size_t PairContacts::contact_count() const {
  std::size_t c = 0;
  for (auto a : active_) c += (a & kInContact) != 0;
  return c;
}

std::size_t PairContacts::interacting_count() const {
  std::size_t c = 0;
  for (auto a : active_) c += (a & kInteracting) != 0;
  return c;
}

bool PairContacts::listed(const ParticleStore& p, std::uint64_t a, std::uint64_t b) const {
  const std::uint64_t key = pair_key(a, b);
  for (std::size_t i = 0; i + 1 < list_.row_start.size(); ++i)
    for (std::uint32_t k = list_.row_start[i]; k < list_.row_start[i + 1]; ++k)
      if (pair_key(p.id[i], p.id[list_.other[k]]) == key) return true;
  return false;
}

const ContactHistory* PairContacts::history(const ParticleStore& p, std::uint64_t a, std::uint64_t b) const {
  const std::uint64_t key = pair_key(a, b);
  for (std::size_t i = 0; i + 1 < list_.row_start.size(); ++i)
    for (std::uint32_t k = list_.row_start[i]; k < list_.row_start[i + 1]; ++k)
      if ((active_[k] & kInContact) && pair_key(p.id[i], p.id[list_.other[k]]) == key) return &hist_[k];
  return nullptr;
}

}  // namespace spreadsim
