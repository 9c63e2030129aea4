#include "runtime/engine/neighbors.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "kernels/binning/cells.hpp"
#include "runtime/engine/kept_buffers.hpp"

namespace spreadsim {

namespace {
double axis(Vec3 v, int a) { return a == 0 ? v.x : (a == 1 ? v.y : v.z); }
constexpr double kCellPerMeanReach = 1.25;
}  // namespace

void CellList::bin(Device& dev, std::span<const Vec3> x, std::span<const double> radius,
                   const PeriodicBox& box, double extra_reach) {
  const std::size_t n = x.size();
  struct Bounds {
    Vec3 lo{std::numeric_limits<double>::max(), std::numeric_limits<double>::max(),
            std::numeric_limits<double>::max()};
    Vec3 hi{-std::numeric_limits<double>::max(), -std::numeric_limits<double>::max(),
            -std::numeric_limits<double>::max()};
    double r_sum = 0.0, r_max = 0.0;
  };
  const Bounds b = dev.reduce(
      "cells.bounds", n, Bounds{},
      [&](std::size_t i) {
        Bounds o;
        o.lo = o.hi = x[i];
        o.r_sum = o.r_max = radius[i];
        return o;
      },
      [](Bounds a, const Bounds& c) {
        a.lo = {std::min(a.lo.x, c.lo.x), std::min(a.lo.y, c.lo.y), std::min(a.lo.z, c.lo.z)};
        a.hi = {std::max(a.hi.x, c.hi.x), std::max(a.hi.y, c.hi.y), std::max(a.hi.z, c.hi.z)};
        a.r_sum += c.r_sum;
        a.r_max = std::max(a.r_max, c.r_max);
        return a;
      });
  const double r_mean = n ? b.r_sum / static_cast<double>(n) : 1.0;
  r_max_ = b.r_max;
  // Cells of 1.25 x the reach of a pair of mean particles: a search then scans few rows of cells (each row
  // costs its bounds and a loop), more candidates (cheap, branch-free). Measured on the headline's spread
  // checkpoint (benchmarks/README.md, "The pair search"): 1.38x faster than cells of half that reach.
  double cell = kCellPerMeanReach * (2.0 * r_mean + extra_reach);
  // Keep the dense cell arrays bounded (16 cells a particle): a sparse spreading domain gets larger cells.
  // (Measured, benchmarks/README.md: keeping the designed cells in roller_small's late spread, 1.95x smaller,
  // does not make the search faster: it is not bound by the candidates it scans.)
  const double max_cells = 16.0 * static_cast<double>(n) + 4096.0;
  for (int attempt = 0; attempt < 64; ++attempt) {
    double total = 1.0;
    for (int a = 0; a < 3; ++a) {
      double extent = box.periodic[a] ? axis(box.length, a) : (n ? axis(b.hi, a) - axis(b.lo, a) : 0.0);
      total *= std::max(1.0, std::floor(extent / cell) + (box.periodic[a] ? 0.0 : 1.0));
    }
    if (total <= max_cells) break;
    cell *= 1.25;
  }
  for (int a = 0; a < 3; ++a) {
    if (box.periodic[a]) {
      const double L = axis(box.length, a);
      n_[a] = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::floor(L / cell)));
      inv_cell_[a] = static_cast<double>(n_[a]) / L;
    } else {
      const double extent = n ? axis(b.hi, a) - axis(b.lo, a) : 0.0;
      n_[a] = static_cast<std::int64_t>(std::floor(extent / cell)) + 1;
      inv_cell_[a] = 1.0 / cell;
    }
  }
  lo_ = {box.periodic[0] ? box.lo.x : b.lo.x, box.periodic[1] ? box.lo.y : b.lo.y,
         box.periodic[2] ? box.lo.z : b.lo.z};
  const std::uint64_t cells = static_cast<std::uint64_t>(n_[0] * n_[1] * n_[2]);
  keys_.resize(n);
  order_.resize(n);
  dev.launch(
      "cells.key", n,
      [&](std::size_t i) {
        const std::int64_t cx = cell_coordinate(x[i].x, lo_.x, inv_cell_[0], n_[0]);
        const std::int64_t cy = cell_coordinate(x[i].y, lo_.y, inv_cell_[1], n_[1]);
        const std::int64_t cz = cell_coordinate(x[i].z, lo_.z, inv_cell_[2], n_[2]);
        keys_[i] = static_cast<std::uint64_t>((cz * n_[1] + cy) * n_[0] + cx);
        order_[i] = static_cast<std::uint32_t>(i);
      },
      2048);
  int bits = 1;
  while (bits < 64 && (std::uint64_t{1} << bits) < cells) ++bits;
  dev.sort_pairs(keys_, order_, bits);
  // cell_start_[c] = the first sorted position whose key is >= c, for every cell (empty ones too), so the
  // particles of consecutive cells along x form one contiguous range [cell_start_[a], cell_start_[b + 1]).
  cell_start_.resize(cells + 1);
  if (n == 0) std::fill(cell_start_.begin(), cell_start_.end(), 0u);
  dev.launch(
      "cells.starts", n,
      [&](std::size_t k) {
        const std::uint64_t key = keys_[k];
        const std::uint64_t from = k == 0 ? 0 : keys_[k - 1] + 1;
        if (k == 0 || keys_[k - 1] != key)
          for (std::uint64_t c = from; c <= key; ++c) cell_start_[c] = static_cast<std::uint32_t>(k);
        if (k + 1 == n)
          for (std::uint64_t c = key + 1; c <= cells; ++c) cell_start_[c] = static_cast<std::uint32_t>(n);
      },
      4096);
}

void CellList::SortedParticles::resize(std::size_t n) {
  for (auto* v : {&x, &y, &z, &r, &h}) v->resize(n);
  id.resize(n);
}

void CellList::mark_reordered() {
  for (std::size_t k = 0; k < order_.size(); ++k) order_[k] = static_cast<std::uint32_t>(k);
}

void CellList::build_pairs(Device& dev, std::span<const Vec3> x, std::span<const double> radius,
                           std::span<const std::uint64_t> id, const PeriodicBox& box, double extra_reach,
                           PairList& out) {
  search_and_fill<false>(dev, x, radius, id, box, extra_reach, HalfSkins{}, out);
}

void CellList::build_pairs(Device& dev, std::span<const Vec3> x, std::span<const double> radius,
                           std::span<const std::uint64_t> id, const PeriodicBox& box, double adhesion_reach,
                           const HalfSkins& skins, PairList& out) {
  if (skins.half_skin.size() != x.size() || !(skins.max_m >= skins.min_m))
    throw std::logic_error("CellList::build_pairs: one half-skin a particle, max >= min");
  if (skins.max_m == skins.min_m)  // nobody fast: the uniform list, bitwise (min + min = the whole skin)
    search_and_fill<false>(dev, x, radius, id, box, adhesion_reach + (skins.min_m + skins.min_m), HalfSkins{},
                           out);
  else
    search_and_fill<true>(dev, x, radius, id, box, adhesion_reach, skins, out);
}

// The cells of the stencil of reach `reach` around xi, as ranges [k, e) of sorted positions (order_[k] is
// the particle): range(k, e).
template <class F>
void CellList::stencil_ranges(const Vec3& xi, double reach, const PeriodicBox& box, F&& range) const {
  const std::array<double, 3> p{xi.x, xi.y, xi.z};
  const std::array<double, 3> lo{lo_.x, lo_.y, lo_.z};
  std::array<std::int64_t, 3> c0, c1;
  std::array<bool, 3> all;
  for (int a = 0; a < 3; ++a) {
    const std::int64_t c = cell_coordinate(p[a], lo[a], inv_cell_[a], n_[a]);
    const auto s = static_cast<std::int64_t>(std::ceil(reach * inv_cell_[a]));
    all[a] = box.periodic[a] && 2 * s + 1 >= n_[a];
    if (all[a]) {
      c0[a] = 0;
      c1[a] = n_[a] - 1;
    } else if (box.periodic[a]) {
      c0[a] = c - s;
      c1[a] = c + s;
    } else {
      c0[a] = std::max<std::int64_t>(0, c - s);
      c1[a] = std::min<std::int64_t>(n_[a] - 1, c + s);
    }
  }
  auto wrap = [&](std::int64_t c, int a) {
    if (!box.periodic[a] || all[a]) return c;
    return c < 0 ? c + n_[a] : (c >= n_[a] ? c - n_[a] : c);
  };
  // The particles in cells cx in [x0, x1] of one row (x0 <= x1, no wrap): one contiguous sorted range.
  const std::uint32_t* __restrict start = cell_start_.data();
  auto scan = [&range, start](std::int64_t row, std::int64_t x0, std::int64_t x1) {
    const std::uint32_t k = start[row + x0], e = start[row + x1 + 1];
    if (k < e) range(k, e);
  };
  // The stencil trimmed to the sphere of the reach: a row of cells (cy, cz) is scanned only where its slab
  // comes within the reach, and only over the cells along x that the sphere's chord at that row's distance
  // crosses (the corners of a 5 x 5 x 5 stencil hold no partner). Conservative by a slack far above the
  // binning's rounding, so the same pairs are found: the trimming saves candidate tests only. Unwrapped cell
  // coordinates: the stencil's image of a cell is the only one within the reach (2 s + 1 < n).
  // A point outside the grid (binned into an end cell by the clamp) is measured from the grid's edge (q),
  // which is never farther from any cell.
  std::array<double, 3> cell, slack, q;
  for (int a = 0; a < 3; ++a) {
    cell[a] = 1.0 / inv_cell_[a];
    slack[a] = 1e-9 * cell[a];
    q[a] = box.periodic[a] ? p[a] : std::clamp(p[a], lo[a], lo[a] + static_cast<double>(n_[a]) * cell[a]);
  }
  // the distance from q to the slab of (unwrapped) cell c along axis a, less the slack (0 inside, or when
  // the stencil spans the whole periodic axis)
  auto slab_gap = [&](int a, std::int64_t c) {
    if (all[a]) return 0.0;
    const double from = lo[a] + static_cast<double>(c) * cell[a], to = from + cell[a];
    const double g = q[a] < from ? from - q[a] : (q[a] > to ? q[a] - to : 0.0);
    return g > slack[a] ? g - slack[a] : 0.0;
  };
  const double reach2 = reach * reach;
  for (std::int64_t cz = c0[2]; cz <= c1[2]; ++cz) {
    const std::int64_t wz = wrap(cz, 2);
    const double gz = slab_gap(2, cz);
    const double rem_z2 = reach2 - gz * gz;
    if (rem_z2 < 0.0) continue;
    for (std::int64_t cy = c0[1]; cy <= c1[1]; ++cy) {
      const double gy = slab_gap(1, cy);
      const double rem2 = rem_z2 - gy * gy;
      if (rem2 < 0.0) continue;
      std::int64_t x0 = c0[0], x1 = c1[0];
      if (!all[0]) {  // the cells along x that the chord [p.x - rem, p.x + rem] touches
        const double rem = std::sqrt(rem2) + slack[0];
        x0 = std::max(x0, static_cast<std::int64_t>(std::floor((q[0] - rem - lo[0]) * inv_cell_[0])));
        x1 = std::min(x1, static_cast<std::int64_t>(std::floor((q[0] + rem - lo[0]) * inv_cell_[0])));
        if (x0 > x1) continue;
      }
      const std::int64_t row = (wz * n_[1] + wrap(cy, 1)) * n_[0];
      if (x1 < 0) {  // periodic x, the trimmed range lies wholly below 0
        scan(row, x0 + n_[0], x1 + n_[0]);
      } else if (x0 >= n_[0]) {  // or wholly above n - 1
        scan(row, x0 - n_[0], x1 - n_[0]);
      } else if (x0 < 0) {  // periodic x, the stencil wraps below 0
        scan(row, x0 + n_[0], n_[0] - 1);
        scan(row, 0, x1);
      } else if (x1 >= n_[0]) {  // wraps above n - 1
        scan(row, x0, n_[0] - 1);
        scan(row, 0, x1 - n_[0]);
      } else {
        scan(row, x0, x1);
      }
    }
  }
}

// The fast particles (h_j above the minimum) search for their owners with the largest half-skin; the pairs
// found are grouped by owner in extra_start_ / extra_other_.
template <class Listed>
void CellList::find_fast_owners(Device& dev, std::span<const Vec3> x, std::span<const double> radius,
                                std::span<const std::uint64_t> id, const PeriodicBox& box, double extra_reach,
                                const HalfSkins& skins, const Listed& listed) {
  const std::size_t n = x.size();
  const double* h = skins.half_skin.data();
  const double h_min = skins.min_m;
  extra_start_.assign(n + 1, 0);
  extra_other_.clear();
  fast_.clear();
  for (std::size_t j = 0; j < n; ++j)
    if (h[j] > h_min) fast_.push_back(static_cast<std::uint32_t>(j));
  constexpr std::size_t kFastBlock = 32;
  const std::size_t fast_blocks = (fast_.size() + kFastBlock - 1) / kFastBlock;
  if (fast_found_.size() < fast_blocks) fast_found_.resize(fast_blocks);
  const std::uint32_t* __restrict order = order_.data();
  const double* __restrict rp = radius.data();
  const std::uint64_t* __restrict idp = id.data();
  dev.launch(
      "pairs.search_fast", fast_blocks,
      [&](std::size_t blk) {
        std::vector<std::pair<std::uint32_t, std::uint32_t>>& buf = fast_found_[blk];
        std::size_t end = 0;  // the block's pairs are buf[0, end); buf's size only grows (as in visit)
        for (std::size_t q = blk * kFastBlock, e = std::min(fast_.size(), (blk + 1) * kFastBlock); q < e;
             ++q) {
          const std::uint32_t j = fast_[q];
          const double rj = rp[j];
          const std::uint64_t idj = idp[j];
          // an owner is at least as large: r_i + r_j + a + h_i + h_j <= r_max + r_j + a + h_max + h_j
          const double reach = r_max_ + rj + (extra_reach + (h[j] + skins.max_m));
          stencil_ranges(x[j], reach, box, [&](std::uint32_t k, std::uint32_t ke) {
            if (buf.size() < end + (ke - k)) buf.resize(2 * (end + (ke - k)));
            std::pair<std::uint32_t, std::uint32_t>* __restrict out = buf.data();
            for (; k < ke; ++k) {  // branch-free, as the owners' search
              const std::uint32_t i = order[k];
              const double ri = rp[i];
              const bool owns = (ri > rj) | ((ri == rj) & (idp[i] < idj));  // i owns j (and i != j)
              const bool in = listed(i, j);
              out[end] = {i, j};
              end += owns & in;
            }
          });
        }
        buf.resize(end);
      },
      1);
  for (std::size_t blk = 0; blk < fast_blocks; ++blk)
    for (const auto& [i, j] : fast_found_[blk]) ++extra_start_[i + 1];
  for (std::size_t i = 0; i < n; ++i) extra_start_[i + 1] += extra_start_[i];
  extra_other_.resize(extra_start_[n]);
  std::vector<std::uint32_t>& cursor = scratch_;
  cursor.assign(extra_start_.begin(), extra_start_.begin() + static_cast<std::ptrdiff_t>(n));
  for (std::size_t blk = 0; blk < fast_blocks; ++blk)
    for (const auto& [i, j] : fast_found_[blk]) extra_other_[cursor[i]++] = j;
}

namespace {
// The owner i's test of its candidates (visit in search_and_fill): listed(i, j) and the ownership test, the
// same expressions, written out over plain arrays so the loop runs in vector registers.
struct CandidateTest {
  double xi, yi, zi, ri;
  std::uint64_t idi;
  double hi, extra_reach, h_min, Lx, Ly, Lz, hx, hy, hz;
  bool px, py, pz;
};
template <bool kPerParticle>
void test_candidates(const CandidateTest t, std::size_t count, const double* __restrict cx,
                     const double* __restrict cy, const double* __restrict cz, const double* __restrict cr,
                     const double* __restrict ch, const std::uint64_t* __restrict cid,
                     std::uint8_t* __restrict keep) {
  for (std::size_t m = 0; m < count; ++m) {
    double dx = cx[m] - t.xi, dy = cy[m] - t.yi, dz = cz[m] - t.zi;
    dx = t.px ? (dx > t.hx ? dx - t.Lx : (dx < -t.hx ? dx + t.Lx : dx)) : dx;
    dy = t.py ? (dy > t.hy ? dy - t.Ly : (dy < -t.hy ? dy + t.Ly : dy)) : dy;
    dz = t.pz ? (dz > t.hz ? dz - t.Lz : (dz < -t.hz ? dz + t.Lz : dz)) : dz;
    const double rj = cr[m];
    const bool owned = (rj < t.ri) | ((rj == t.ri) & (cid[m] > t.idi));  // not owned by j, nor j == i
    // (per-particle: a fast j is found by j's own search)
    bool slow = true;
    double cut = t.ri + rj + t.extra_reach;
    if constexpr (kPerParticle) {
      slow = !(ch[m] > t.h_min);
      cut = t.ri + rj + (t.extra_reach + (t.hi + ch[m]));
    }
    keep[m] = owned & slow & (dx * dx + dy * dy + dz * dz < cut * cut);
  }
}
}  // namespace

// kPerParticle = false: one reach for all (extra_reach = adhesion + skin; skins unused). kPerParticle = true:
// pair (i, j) listed when dist < r_i + r_j + (a + (h_i + h_j)), a = extra_reach. The owners search with their
// own half-skin plus the smallest (h_j = min for all but a few); the pairs with a fast non-owner j
// (h_j > min) are found by j itself, searching for its owners with the largest half-skin, and added to the
// owners' rows. The cut-off has the same expression in both searches, with (owner, non-owner) in that order.
template <bool kPerParticle>
void CellList::search_and_fill(Device& dev, std::span<const Vec3> x, std::span<const double> radius,
                               std::span<const std::uint64_t> id, const PeriodicBox& box, double extra_reach,
                               const HalfSkins& skins, PairList& out) {
  const std::size_t n = x.size();
  const std::array<double, 3> period{box.length.x, box.length.y, box.length.z};
  const std::array<double, 3> half_period{0.5 * box.length.x, 0.5 * box.length.y, 0.5 * box.length.z};
  const double* h = kPerParticle ? skins.half_skin.data() : nullptr;
  const double h_min = kPerParticle ? skins.min_m : 0.0;
  // Raw pointers, copied into each lambda: the candidate loop then reads the arrays without going through
  // the spans' references.
  const Vec3* __restrict xp = x.data();
  const double* __restrict rp = radius.data();
  const std::uint64_t* __restrict idp = id.data();
  // The reach beyond r_i + r_j: the uniform one, or a + (h_i + h_j).
  auto beyond = [extra_reach, h](std::size_t i, std::size_t j) {
    if constexpr (kPerParticle) return extra_reach + (h[i] + h[j]);
    return extra_reach;
  };
  // positions are wrapped into the box: one minimum-image correction suffices
  auto dist2 = [box, period, half_period](const Vec3& xi, const Vec3& xj) {
    double dx = xj.x - xi.x, dy = xj.y - xi.y, dz = xj.z - xi.z;
    if (box.periodic[0])
      dx = dx > half_period[0] ? dx - period[0] : (dx < -half_period[0] ? dx + period[0] : dx);
    if (box.periodic[1])
      dy = dy > half_period[1] ? dy - period[1] : (dy < -half_period[1] ? dy + period[1] : dy);
    if (box.periodic[2])
      dz = dz > half_period[2] ? dz - period[2] : (dz < -half_period[2] ? dz + period[2] : dz);
    return dx * dx + dy * dy + dz * dz;
  };
  // The pair of owner i and non-owner j is listed (the same expression in both searches).
  auto listed = [xp, rp, beyond, dist2](std::size_t i, std::size_t j) {
    const double cut = rp[i] + rp[j] + beyond(i, j);
    return dist2(xp[i], xp[j]) < cut * cut;
  };
  // The particles in sorted order: a row of cells is then a contiguous range of each array.
  const std::uint32_t* __restrict order = order_.data();
  sorted_.resize(n);
  dev.launch(
      "pairs.sorted_copy", n,
      [&, xp, rp, idp, h, order](std::size_t k) {
        const std::uint32_t j = order[k];
        sorted_.x[k] = xp[j].x, sorted_.y[k] = xp[j].y, sorted_.z[k] = xp[j].z;
        sorted_.r[k] = rp[j], sorted_.id[k] = idp[j];
        if constexpr (kPerParticle) sorted_.h[k] = h[j];
      },
      4096);
  // visit(i, keep, buf, end): writes from buf[end] every j owned by i within reach (per-particle: every such
  // j that is not fast) and returns the new end; buf's size only grows (a capacity, not the count). Per
  // row of cells of the stencil, one loop tests the candidates (test_candidates: in vector registers, on
  // the sorted arrays), then a branch-free pass keeps the listed ones: each is written at the end, and the
  // end advances by its test (about half the candidates fail the ownership test, at random: a branch there
  // was mispredicted half the time). Measured: the search 1.18x faster than testing each candidate through
  // order_ (benchmarks/README.md, "The pair search").
  auto visit = [&, xp, rp, idp, h, h_min, box, period, half_period](
                   std::size_t i, std::vector<std::uint8_t>& keep_buf, std::vector<std::uint32_t>& buf,
                   std::size_t end) {
    const double ri = rp[i];
    const std::uint64_t idi = idp[i];
    const Vec3 xi = xp[i];
    double reach = 2.0 * ri + extra_reach;
    if constexpr (kPerParticle) reach = 2.0 * ri + (extra_reach + (h[i] + h_min));
    const CandidateTest test{xi.x,
                             xi.y,
                             xi.z,
                             ri,
                             idi,
                             kPerParticle ? h[i] : 0.0,
                             extra_reach,
                             h_min,
                             period[0],
                             period[1],
                             period[2],
                             half_period[0],
                             half_period[1],
                             half_period[2],
                             box.periodic[0],
                             box.periodic[1],
                             box.periodic[2]};
    stencil_ranges(xi, reach, box, [&](std::uint32_t k, std::uint32_t e) {
      const std::size_t m = e - k;
      if (keep_buf.size() < m) keep_buf.resize(2 * m);
      if (buf.size() < end + m) buf.resize(2 * (end + m));
      std::uint8_t* __restrict keep = keep_buf.data();
      test_candidates<kPerParticle>(test, m, sorted_.x.data() + k, sorted_.y.data() + k, sorted_.z.data() + k,
                                    sorted_.r.data() + k, sorted_.h.data() + k, sorted_.id.data() + k, keep);
      std::uint32_t* __restrict out = buf.data();
      const std::uint32_t* __restrict ci = order + k;  // the candidates' particle indices
      std::size_t at = end;                            // a local copy: end's address went to this lambda
      for (std::size_t c = 0; c < m; ++c) {
        out[at] = ci[c];
        at += keep[c];
      }
      end = at;
    });
    return end;
  };
  // Per-particle: the pairs of the fast particles with their owners, grouped by owner (extra_start_ /
  // extra_other_), in an order that depends only on the positions and their order.
  if constexpr (kPerParticle) find_fast_owners(dev, x, radius, id, box, extra_reach, skins, listed);
  // One search pass: fixed blocks of particles (independent of the thread count) collect their rows into
  // block-local buffers, then the rows are copied into place after a scan of the counts.
  constexpr std::size_t kBlock = 256;
  const std::size_t blocks = (n + kBlock - 1) / kBlock;
  std::vector<std::vector<std::uint32_t>>& found = found_;  // kept: each block's buffer keeps its capacity
  if (found.size() < blocks) found.resize(blocks);
  if (keep_.size() < blocks) keep_.resize(blocks);
  out.row_start.assign(n + 1, 0);
  scratch_.assign(n, 0);
  dev.launch(
      "pairs.search", blocks,
      [&](std::size_t blk) {
        std::vector<std::uint32_t>& buf = found[blk];
        if (buf.size() < kBlock * 8) buf.resize(kBlock * 8);
        std::size_t end = 0;  // the block's rows are buf[0, end)
        for (std::size_t i = blk * kBlock, e = std::min(n, (blk + 1) * kBlock); i < e; ++i) {
          const std::size_t before = end;
          end = visit(i, keep_[blk], buf, end);
          if constexpr (kPerParticle) {
            const std::uint32_t* extra = extra_other_.data();
            const std::size_t count = extra_start_[i + 1] - extra_start_[i];
            if (buf.size() < end + count) buf.resize(2 * (end + count));
            std::copy(extra + extra_start_[i], extra + extra_start_[i + 1], buf.begin() + end);
            end += count;
          }
          scratch_[i] = static_cast<std::uint32_t>(end - before);
        }
        buf.resize(end);  // the rows (finish_rows copies the whole buffer); the capacity stays
      },
      1);
  const std::uint64_t total = dev.exclusive_scan(scratch_, std::span(out.row_start).first(n));
  out.row_start[n] = static_cast<std::uint32_t>(total);
  resize_kept(out.other, total);
  finish_rows(dev, id, blocks, kBlock, out);
}

// The rows into place (each block's buffer at its scanned offset), each row in the partners' stable-id order,
// then the reverse rows.
void CellList::finish_rows(Device& dev, std::span<const std::uint64_t> id, std::size_t blocks,
                           std::size_t block_size, PairList& out) {
  const std::size_t n = out.row_start.size() - 1;
  const std::uint32_t total = out.row_start[n];
  std::vector<std::vector<std::uint32_t>>& found = found_;
  // Reverse rows: the pairs grouped by their non-owner (a counting sort), each group in the owner's stable-id
  // order (an insertion sort: groups are short), the order a stable sort of (non-owner, owner id) keys gives.
  // Rows and reverse rows are both in stable-id order, so the force sums do not depend on how the particles
  // are indexed (reordering is invisible).
  resize_kept(out.rev_pair, total);
  dev.launch(
      "pairs.fill", blocks,
      [&](std::size_t blk) {
        const std::size_t first = blk * block_size;
        std::copy(found[blk].begin(), found[blk].end(), out.other.begin() + out.row_start[first]);
      },
      1);
  dev.launch(
      "pairs.sort_rows", n,
      [&](std::size_t i) {
        const std::uint32_t begin = out.row_start[i], k = out.row_start[i + 1];
        for (std::uint32_t a = begin + 1; a < k; ++a) {  // insertion sort by id: rows are short
          const std::uint32_t j = out.other[a];
          std::uint32_t b = a;
          for (; b > begin && id[out.other[b - 1]] > id[j]; --b) out.other[b] = out.other[b - 1];
          out.other[b] = j;
        }
      },
      64);
  const auto t_rev = std::chrono::steady_clock::now();
  out.rev_start.assign(n + 1, 0);
  for (std::size_t k = 0; k < total; ++k) ++out.rev_start[out.other[k] + 1];
  for (std::size_t j = 0; j < n; ++j) out.rev_start[j + 1] += out.rev_start[j];
  std::vector<std::uint32_t>& cursor = scratch_;  // free again after the scan above
  std::copy(out.rev_start.begin(), out.rev_start.begin() + static_cast<std::ptrdiff_t>(n), cursor.begin());
  std::vector<std::uint32_t>& owner_id = rev_ids_;
  resize_kept(owner_id, total);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t idi = static_cast<std::uint32_t>(id[i]);  // ids are < 2^32 (System checks)
    for (std::uint32_t k = out.row_start[i]; k < out.row_start[i + 1]; ++k) {
      const std::uint32_t q = cursor[out.other[k]]++;
      out.rev_pair[q] = k;
      owner_id[q] = idi;
    }
  }
  dev.account("pairs.reverse_count_scatter",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t_rev).count());
  dev.launch(
      "pairs.reverse_rows", n,
      [&](std::size_t j) {
        const std::uint32_t begin = out.rev_start[j], e = out.rev_start[j + 1];
        for (std::uint32_t a = begin + 1; a < e; ++a) {  // by owner id
          const std::uint32_t key = owner_id[a], pair = out.rev_pair[a];
          std::uint32_t b = a;
          for (; b > begin && owner_id[b - 1] > key; --b) {
            owner_id[b] = owner_id[b - 1];
            out.rev_pair[b] = out.rev_pair[b - 1];
          }
          owner_id[b] = key;
          out.rev_pair[b] = pair;
        }
      },
      256);
}

}  // namespace spreadsim
