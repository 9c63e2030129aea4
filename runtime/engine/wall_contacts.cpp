#include "runtime/engine/wall_contacts.hpp"

#include <algorithm>
#include <atomic>
#include <bit>
#include <limits>
#include <stdexcept>

#include "kernels/integrate/verlet.hpp"
#include "runtime/engine/fem_skin.hpp"

namespace spreadsim {

void WallContacts::reset(Features features, std::size_t n, const std::vector<WallBody>& walls) {
  static constexpr auto table =
      dispatch_table([]<Features kF>() { return &WallContacts::forces_and_gather<kF>; });
  fn_ = table[feature_code(features)];
  has_skin_ = false;
  for (const auto& w : walls) has_skin_ = has_skin_ || w.shape == WallShape::Deformable;
  mask_.assign(n, 0);  // no candidates yet: the first rebuild finds them
  row_.assign(n + 1, 0);
  loads_.assign(walls.size(), WallLoad{});
}

void WallContacts::clear(std::size_t n) {
  mask_.assign(n, 0);
  row_.assign(n + 1, 0);
  hist_.clear();
  active_.clear();
}

template <Features kF>
std::uint64_t WallContacts::forces_and_gather(const WallPass& pass) {
  ParticleStore& p = pass.p;
  const std::vector<WallBody>& walls = pass.walls;
  const std::size_t nw = walls.size();
  const double dt = pass.model.dt_s, half = 0.5 * dt;
  const Vec3 g = pass.model.gravity;
  const double reach = kF.adhesion ? pass.model.adhesion_reach_m : 0.0;
  // Fixed chunks (the loads are exact integer sums, so the chunking changes nothing but the balance): small
  // enough that a few thousand particles still give every thread several.
  const std::size_t chunk = kChunk;
  const std::uint32_t* __restrict visit = pass.visit;
  const std::size_t visits = pass.visits;
  const std::size_t chunks = (visits + chunk - 1) / chunk;
  const bool loads_on = record_loads_;
  clear_load_buffers(chunks, nw);
  const PairContacts::Reverse* __restrict rev_out = pass.pairs.reverse_shares().data();
  const PairContacts::OwnerSum* __restrict own = pass.pairs.owner_sums().data();
  const std::uint32_t* __restrict rev_row = pass.pairs.list().rev_start.data();
  const std::uint32_t* __restrict pair_row = pass.pairs.list().row_start.data();
  const std::uint8_t* __restrict asleep = p.asleep.data();
  const bool skip_sleepers = pass.skip_sleepers, kick_sleepers = pass.kick_sleepers;
  const bool second_kick = pass.second_kick, defer_kick = pass.defer_kick;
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
          if (!held) PairContacts::gather(i, pair_row, rev_row, own, rev_out, F, T);
          const Vec3 xi = p.position[i];
          const double ri = p.radius[i];
          std::uint32_t slot = row_[i];
          for (std::uint32_t mask = mask_[i]; mask != 0; mask &= mask - 1, ++slot) {
            const std::size_t b = static_cast<std::size_t>(std::countr_zero(mask));
            const WallBody& body = walls[b];
            const int hits = wall_hits(body, xi, ri, reach, hit);
            bool touching = false;
            for (int h = 0; h < hits; ++h) {
              // History belongs to (particle, body): the first (closest) contact carries it.
              ContactHistory scratch = held && h == 0 ? hist_[slot] : ContactHistory{};
              ContactHistory& hist = h == 0 && !held ? hist_[slot] : scratch;
              const ContactParams& prm = body.params[p.material[i]];
              ContactKinematics kin =
                  wall_kinematics(hit[h].normal, hit[h].gap, ri, p.velocity[i], p.angular_velocity[i],
                                  body.hit_velocity(hit[h]), p.inv_mass[i]);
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
                    {p.id[i], static_cast<std::uint32_t>(b), hit[h].segment, hit[h].xi, -on_particle});
            }
            if (held) continue;
            if (!touching && active_[slot]) hist_[slot] = ContactHistory{};
            active_[slot] = touching;
          }
          if (held) continue;
          p.force[i] = F;
          p.torque[i] = T;
          if (!is_finite(F) || !is_finite(T) || !is_finite(xi)) record_smallest_id(nan_id, p.id[i]);
          if (second_kick && !defer_kick && (kick_sleepers || !asleep[i]))
            half_kick(p.velocity[i], p.angular_velocity[i], F, T, g, p.inv_mass[i], p.inv_inertia[i], half);
        }
      },
      1);
  if (has_skin_) apply_skin_loads(pass.walls);
  if (loads_on) sum_loads(chunks, nw);
  return nan_id.load();
}

// Per chunk: the bodies' fixed-point loads (zeroed only on the steps that record them) and the skins' loads.
void WallContacts::clear_load_buffers(std::size_t chunks, std::size_t walls) {
  if (record_loads_)
    chunk_loads_.assign(chunks * walls, FixedLoad{});
  else
    chunk_loads_.resize(chunks * walls);
  if (has_skin_) {
    skin_loads_.resize(chunks);
    for (auto& l : skin_loads_) l.clear();
  }
}

// Applied serially in stable-id order (a stable sort keeps a particle's hits in order): the skin's nodal
// loads do not depend on the thread count or on how the particles are indexed.
void WallContacts::apply_skin_loads(std::vector<WallBody>& walls) {
  std::vector<SkinLoad> all;
  for (const auto& list : skin_loads_) all.insert(all.end(), list.begin(), list.end());
  std::stable_sort(all.begin(), all.end(), [](const SkinLoad& a, const SkinLoad& b) { return a.id < b.id; });
  for (auto& w : walls)
    if (w.shape == WallShape::Deformable) w.skin->clear_external();
  for (const SkinLoad& l : all) walls[l.body].skin->add_surface_load(l.segment, l.xi, {l.force.x, l.force.z});
}

// Each body's load: the chunks' exact fixed-point sums, added in chunk order (the same for any thread count).
void WallContacts::sum_loads(std::size_t chunks, std::size_t nw) {
  for (std::size_t b = 0; b < nw; ++b) {
    FixedLoad sum{};
    for (std::size_t c = 0; c < chunks; ++c) {
      sum.force.add(chunk_loads_[c * nw + b].force);
      sum.torque.add(chunk_loads_[c * nw + b].torque);
    }
    loads_[b] = {sum.force.value(), sum.torque.value()};
  }
}

// Wall candidates: the bodies whose surface (WallBody::may_reach: the exact distance for a body that does not
// turn, the circle holding a turning one) comes within the particle's reach and two skins. Valid
// while a particle has moved less than a skin from where it was then (half a skin since the pair-list
// rebuild, on either side) and the body less than half a skin: 1.5 skins of relative motion. Per-particle
// skins: the particle moves less than 2 h_i between rebuilds, so its margin is a + 2 h_i + skin (the uniform
// one for h_i = skin / 2); the body's trigger (half a skin) is the same.
void WallContacts::refresh_candidates(const ParticleStore& p, const std::vector<WallBody>& walls,
                                      const SystemModel& model, const double* per_particle) {
  const std::size_t n = p.size(), nw = walls.size();
  const double reach = model.adhesion_reach_m + 2.0 * model.skin_m;
  size_next_rows(n);
  std::vector<std::uint32_t>& mask = next_mask_;
  std::vector<std::uint32_t>& count = next_count_;
  const std::vector<std::uint32_t>& row = next_row_;
  dev_.launch(
      "walls.candidates", n,
      [&](std::size_t i) {
        const Vec3 x = p.position[i];
        const double margin =
            per_particle ? p.radius[i] + (model.adhesion_reach_m + (2.0 * per_particle[i] + model.skin_m))
                         : p.radius[i] + reach;
        std::uint32_t m = 0;
        for (std::size_t b = 0; b < nw; ++b)
          if (walls[b].may_reach(x, margin)) m |= 1u << b;
        mask[i] = m;
        count[i] = static_cast<std::uint32_t>(std::popcount(m));
      },
      1024);
  lay_out_next_slots();
  std::vector<ContactHistory>& hist = next_hist_;
  std::vector<std::uint8_t>& active = next_active_;
  // A body that stays a candidate keeps its slot's history; a new candidate starts from zero.
  dev_.launch(
      "walls.carry_history", n,
      [&](std::size_t i) {
        const std::uint32_t old_mask = mask_[i];
        std::uint32_t q = row[i];
        for (std::uint32_t m = mask[i]; m != 0; m &= m - 1, ++q) {
          const std::uint32_t bit = m & (~m + 1u);
          if (old_mask & bit) {
            const std::uint32_t old =
                row_[i] + static_cast<std::uint32_t>(std::popcount(old_mask & (bit - 1u)));
            hist[q] = hist_[old];
            active[q] = active_[old];
          } else {
            hist[q] = ContactHistory{};
            active[q] = 0;
          }
        }
      },
      1024);
  swap_in_next_rows();
  centre_at_refresh_.resize(nw);
  for (std::size_t b = 0; b < nw; ++b) centre_at_refresh_[b] = walls[b].centre;
}

void WallContacts::gather_rows(const std::vector<std::uint32_t>& src) {
  const std::size_t n = src.size();
  size_next_rows(n);
  std::vector<std::uint32_t>& count = next_count_;
  for (std::size_t k = 0; k < n; ++k) {
    next_mask_[k] = mask_[src[k]];
    count[k] = row_[src[k] + 1] - row_[src[k]];
  }
  lay_out_next_slots();
  const std::vector<std::uint32_t>& row = next_row_;
  std::vector<ContactHistory>& hist = next_hist_;
  std::vector<std::uint8_t>& active = next_active_;
  dev_.launch(
      "reorder.wall_history", n,
      [&](std::size_t k) {
        for (std::uint32_t q = 0; q < count[k]; ++q) {
          hist[row[k] + q] = hist_[row_[src[k]] + q];
          active[row[k] + q] = active_[row_[src[k]] + q];
        }
      },
      2048);
  swap_in_next_rows();
}

void WallContacts::size_next_rows(std::size_t n) {
  next_mask_.resize(n);
  next_count_.resize(n);
  next_row_.resize(n + 1);
}

// Row i's first slot is the sum of the counts before it; the history buffers get one entry per slot.
void WallContacts::lay_out_next_slots() {
  const std::size_t n = next_count_.size();
  const std::uint64_t slots = dev_.exclusive_scan(next_count_, std::span<std::uint32_t>(next_row_.data(), n));
  if (slots >= std::numeric_limits<std::uint32_t>::max())
    throw std::logic_error("System: more than 2^32 wall contact slots");
  next_row_[n] = static_cast<std::uint32_t>(slots);
  next_hist_.resize(slots);
  next_active_.resize(slots);
}

void WallContacts::swap_in_next_rows() {
  mask_.swap(next_mask_);
  row_.swap(next_row_);
  hist_.swap(next_hist_);
  active_.swap(next_active_);
}

std::vector<WallHistoryRecord> WallContacts::export_history(const ParticleStore& p) const {
  std::vector<WallHistoryRecord> out;
  for (std::size_t i = 0; i < p.size(); ++i) {
    std::uint32_t q = row_[i];
    for (std::uint32_t m = mask_[i]; m != 0; m &= m - 1, ++q)
      if (active_[q]) out.push_back({p.id[i], static_cast<std::uint32_t>(std::countr_zero(m)), hist_[q]});
  }
  std::sort(out.begin(), out.end(),
            [](const auto& a, const auto& b) { return a.id != b.id ? a.id < b.id : a.body < b.body; });
  return out;
}

bool WallContacts::adopt(std::size_t i, const WallHistoryRecord& w) {
  if (!(mask_[i] >> w.body & 1u)) return false;
  const std::uint32_t q =
      row_[i] + static_cast<std::uint32_t>(std::popcount(mask_[i] & ((1u << w.body) - 1u)));
  hist_[q] = w.history;
  active_[q] = 1;
  return true;
}

}  // namespace spreadsim
