// Sorted cell lists and Verlet pair lists, GPU style: a cell key per particle, a stable radix sort,
// exact-size cells found from the sorted keys (no fixed per-cell capacity), then a count / scan / fill pass
// over each particle's stencil. Deterministic: the list depends only on the positions and their order.
//
// Pair ownership (a half list without races): the pair {i, j} belongs to the larger particle (ties: the
// smaller stable id). A particle therefore searches only for partners no larger than itself, within
// 2 r_i + extra_reach, so the wide size distribution (20 to 88 um) costs a large stencil only for the few
// large particles. Cell size: 1.25 x a mean pair's reach (2 r_mean + extra), so a mean particle's stencil is
// 3 x 3 x 3 cells: few rows of cells to visit (each costs its bounds and a loop set-up), more candidates,
// which the search takes without branches (benchmarks/README.md, "The pair search": cells of half a mean
// reach scanned 49 rows a particle and were 1.4x slower).
#pragma once
#include <array>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "kernels/binning/cells.hpp"
#include "kernels/math/vec3.hpp"
#include "runtime/engine/device.hpp"

namespace spreadsim {

struct PeriodicBox {
  std::array<bool, 3> periodic{false, false, false};
  Vec3 lo{};      // lower corner of the periodic axes
  Vec3 length{};  // period of the periodic axes
  double min_image(double d, int axis) const {
    if (!periodic[axis]) return d;
    const double L = axis == 0 ? length.x : (axis == 1 ? length.y : length.z);
    return min_image_wrapped(d, L);
  }
};

// The half pair list in owner rows, and for every particle the pairs where it is the non-owner.
struct PairList {
  std::vector<std::uint32_t> row_start;  // [N + 1]: pairs owned by i are row_start[i] .. row_start[i+1]
  std::vector<std::uint32_t> other;      // [pairs]: the non-owner j of each pair
  std::vector<std::uint32_t>
      rev_start;  // [N + 1]: rev_pair[rev_start[j] ..] are the pairs where j is non-owner
  std::vector<std::uint32_t> rev_pair;  // [pairs]: pair indices, in the owner's stable-id order within each j
  std::size_t pairs() const { return other.size(); }
};

// Per-particle half-skins (numerics.skin_mode = "per_particle", kernels/binning/skins.hpp): pair (i, j) is
// listed when dist < r_i + r_j + adhesion_reach + h_i + h_j.
struct HalfSkins {
  std::span<const double> half_skin;  // [N] h_i, each in [min_m, max_m]
  double min_m = 0.0;                 // the smallest: most particles have it
  double max_m = 0.0;                 // the largest
};

class CellList {
 public:
  // Bins the (wrapped) positions; afterwards order() is the permutation of particle indices in cell order.
  void bin(Device& dev, std::span<const Vec3> x, std::span<const double> radius, const PeriodicBox& box,
           double extra_reach);
  const std::vector<std::uint32_t>& order() const { return order_; }
  // After the particles were permuted into cell order: the cells hold 0..N-1 in sequence.
  void mark_reordered();
  // Builds the pair list over the binned particles.
  void build_pairs(Device& dev, std::span<const Vec3> x, std::span<const double> radius,
                   std::span<const std::uint64_t> id, const PeriodicBox& box, double extra_reach,
                   PairList& out);
  // The same with per-particle half-skins; with max_m == min_m it is the list above for
  // extra_reach = adhesion_reach + 2 min_m, bitwise.
  void build_pairs(Device& dev, std::span<const Vec3> x, std::span<const double> radius,
                   std::span<const std::uint64_t> id, const PeriodicBox& box, double adhesion_reach,
                   const HalfSkins& skins, PairList& out);
  double cell_size(int axis) const { return 1.0 / inv_cell_[axis]; }
  std::size_t cell_count() const { return cell_start_.empty() ? 0 : cell_start_.size() - 1; }

 private:
  template <class F>
  void stencil_ranges(const Vec3& xi, double reach, const PeriodicBox& box, F&& range) const;
  template <class Listed>
  void find_fast_owners(Device& dev, std::span<const Vec3> x, std::span<const double> radius,
                        std::span<const std::uint64_t> id, const PeriodicBox& box, double extra_reach,
                        const HalfSkins& skins, const Listed& listed);
  void finish_rows(Device& dev, std::span<const std::uint64_t> id, std::size_t blocks, std::size_t block_size,
                   PairList& out);
  template <bool kPerParticle>
  void search_and_fill(Device& dev, std::span<const Vec3> x, std::span<const double> radius,
                       std::span<const std::uint64_t> id, const PeriodicBox& box, double extra_reach,
                       const HalfSkins& skins, PairList& out);
  std::array<std::int64_t, 3> n_{};
  double r_max_ = 0.0;  // the largest radius binned
  std::array<double, 3> inv_cell_{};
  Vec3 lo_{};
  std::vector<std::uint64_t> keys_;
  std::vector<std::uint32_t> order_;       // particle index at each sorted position
  std::vector<std::uint32_t> cell_start_;  // [cells + 1]: first sorted position with a key >= the cell
  std::vector<std::uint32_t> scratch_;
  // build_pairs: the particles in sorted order (what the owners' search tests, streamed a row of cells at
  // a time by one loop in vector registers), and each block's test results (kept between rebuilds).
  struct SortedParticles {
    std::vector<double> x, y, z, r, h;
    std::vector<std::uint64_t> id;
    void resize(std::size_t n);
  };
  SortedParticles sorted_;
  std::vector<std::vector<std::uint8_t>> keep_;
  std::vector<std::vector<std::uint32_t>> found_;  // build_pairs: each block's rows (kept between rebuilds)
  std::vector<std::uint32_t> rev_ids_;             // build_pairs: the owner id of each reverse-row slot
  // Per-particle skins: the fast particles (h > min), their blocks' (owner, fast non-owner) pairs, and those
  // pairs grouped by owner.
  std::vector<std::uint32_t> fast_;
  std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> fast_found_;
  std::vector<std::uint32_t> extra_start_, extra_other_;
};

}  // namespace spreadsim
