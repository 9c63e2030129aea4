// Cell lists and pair lists against a brute-force O(N^2) search, on random polydisperse periodic sets with
// particles placed exactly on cell and periodic boundaries.
#include <gtest/gtest.h>

#include <random>
#include <set>

#include "kernels/binning/cells.hpp"
#include "runtime/engine/neighbors.hpp"

using namespace spreadsim;

namespace {

struct Sample {
  std::vector<Vec3> x;
  std::vector<double> r;
  std::vector<std::uint64_t> id;
};

Sample random_sample(std::size_t n, const PeriodicBox& box, Vec3 extent, std::uint64_t seed) {
  Sample s;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (std::size_t i = 0; i < n; ++i) {
    s.x.push_back({box.lo.x + u(rng) * extent.x, box.lo.y + u(rng) * extent.y, box.lo.z + u(rng) * extent.z});
    s.r.push_back(10e-6 + 34e-6 * std::pow(u(rng), 4.0));  // wide: 10 to 44 um, mostly small
    s.id.push_back(1000 + 7 * i);
  }
  // Exactly on boundaries: the periodic faces, the box corner, and (below) cell boundaries.
  s.x[0] = box.lo;
  s.x[1] = {box.lo.x + box.length.x * 0.5, box.lo.y, box.lo.z + 1e-4};
  s.x[2] = {box.lo.x, box.lo.y + box.length.y * 0.25, box.lo.z + 2e-4};
  s.x[3] = {box.lo.x + 1e-4, box.lo.y + 1e-4, box.lo.z};
  for (std::size_t i = 4; i < 40 && i < n; ++i) {  // on grid lines of a 20 um lattice
    s.x[i].x = box.lo.x + 20e-6 * std::floor((s.x[i].x - box.lo.x) / 20e-6);
    s.x[i].y = box.lo.y + 20e-6 * std::floor((s.x[i].y - box.lo.y) / 20e-6);
  }
  s.r[5] = s.r[6];  // equal radii: ownership falls to the smaller id
  return s;
}

std::set<std::pair<std::uint64_t, std::uint64_t>> brute_force(const Sample& s, const PeriodicBox& box,
                                                              double extra) {
  std::set<std::pair<std::uint64_t, std::uint64_t>> pairs;
  for (std::size_t i = 0; i < s.x.size(); ++i)
    for (std::size_t j = i + 1; j < s.x.size(); ++j) {
      const Vec3 d{box.min_image(s.x[j].x - s.x[i].x, 0), box.min_image(s.x[j].y - s.x[i].y, 1),
                   box.min_image(s.x[j].z - s.x[i].z, 2)};
      const double cut = s.r[i] + s.r[j] + extra;
      if (norm2(d) < cut * cut) pairs.insert({std::min(s.id[i], s.id[j]), std::max(s.id[i], s.id[j])});
    }
  return pairs;
}

// Reverse rows hold every pair exactly once, under its non-owner.
void expect_reverse_rows_hold_each_pair_once(const PairList& list, std::size_t particles) {
  std::vector<int> seen(list.pairs(), 0);
  for (std::size_t j = 0; j < particles; ++j)
    for (std::uint32_t q = list.rev_start[j]; q < list.rev_start[j + 1]; ++q) {
      EXPECT_EQ(list.other[list.rev_pair[q]], j);
      ++seen[list.rev_pair[q]];
    }
  for (int c : seen) EXPECT_EQ(c, 1);
}

void check_against_brute_force(const Sample& s, const PeriodicBox& box, double extra, int threads) {
  Device dev(threads);
  CellList cells;
  PairList list;
  cells.bin(dev, s.x, s.r, box, extra);
  cells.build_pairs(dev, s.x, s.r, s.id, box, extra, list);
  std::set<std::pair<std::uint64_t, std::uint64_t>> found;
  std::size_t count = 0;
  for (std::size_t i = 0; i < s.x.size(); ++i)
    for (std::uint32_t k = list.row_start[i]; k < list.row_start[i + 1]; ++k) {
      const std::uint32_t j = list.other[k];
      // the owner is the larger particle (ties: the smaller id)
      EXPECT_TRUE(s.r[i] > s.r[j] || (s.r[i] == s.r[j] && s.id[i] < s.id[j]));
      found.insert({std::min(s.id[i], s.id[j]), std::max(s.id[i], s.id[j])});
      ++count;
    }
  EXPECT_EQ(count, found.size()) << "a pair appears twice";
  EXPECT_EQ(found, brute_force(s, box, extra));
  expect_reverse_rows_hold_each_pair_once(list, s.x.size());
}

}  // namespace

TEST(Neighbors, PeriodicXYMatchesBruteForce) {
  PeriodicBox box;
  box.periodic = {true, true, false};
  box.lo = {-1e-4, 0.0, 0.0};
  box.length = {4e-4, 3e-4, 0.0};
  Sample s = random_sample(1500, box, {4e-4, 3e-4, 3e-4}, 1);
  for (int threads : {1, 3}) check_against_brute_force(s, box, 8.1e-6, threads);
}

TEST(Neighbors, FullyPeriodicSmallBoxMatchesBruteForce) {
  // A box only a few cells wide: stencils wrap onto themselves and must not double-count.
  PeriodicBox box;
  box.periodic = {true, true, true};
  box.lo = {0.0, 0.0, 0.0};
  box.length = {2.1e-4, 2.0e-4, 2.3e-4};
  Sample s = random_sample(400, box, box.length, 2);
  check_against_brute_force(s, box, 2e-6, 2);
}

TEST(Neighbors, OpenBoxWithAdhesionReach) {
  PeriodicBox box;  // no periodic axis
  Sample s = random_sample(1200, box, {3e-4, 2e-4, 2e-4}, 3);
  check_against_brute_force(s, box, 8.1e-6 + 0.135e-6, 2);
}

// The search scans only the cells that the sphere of its reach touches (stencil_ranges trims the rows and
// their x extent): partners just inside and just outside the cut-off, in every direction and across the
// periodic faces, around large owners whose stencils span several cells.
TEST(Neighbors, PartnersAtTheCutOffInEveryDirection) {
  for (bool periodic : {true, false}) {
    PeriodicBox box;
    if (periodic) {
      box.periodic = {true, true, false};
      box.lo = {-2e-4, 0.0, 0.0};
      box.length = {6e-4, 5e-4, 0.0};
    }
    const double extra = 8.1e-6;
    Sample s;
    std::mt19937_64 rng(periodic ? 11 : 12);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::normal_distribution<double> g(0.0, 1.0);
    for (int owner = 0; owner < 12; ++owner) {
      // owners near the faces too (their partners wrap), at least 2 cut-offs apart in z
      const Vec3 c{box.lo.x + (owner % 3 == 0 ? 1e-6 : u(rng) * 6e-4), box.lo.y + u(rng) * 5e-4,
                   2.4e-4 * owner};
      const double rc = 44e-6;
      s.x.push_back(c);
      s.r.push_back(rc);
      s.id.push_back(s.id.size());
      for (int k = 0; k < 60; ++k) {
        Vec3 n{g(rng), g(rng), g(rng)};
        n = (1.0 / std::sqrt(norm2(n))) * n;
        const double rp = 10e-6 + 2e-6 * u(rng);
        const double d = (rc + rp + extra) * (k % 2 == 0 ? 1.0 - 1e-9 : 1.0 + 1e-9);
        Vec3 x = c + d * n;
        if (periodic) {
          x.x = wrap_periodic(x.x, box.lo.x, box.length.x);
          x.y = wrap_periodic(x.y, box.lo.y, box.length.y);
        }
        s.x.push_back(x);
        s.r.push_back(rp);
        s.id.push_back(s.id.size());
      }
    }
    check_against_brute_force(s, box, extra, 2);
  }
}

TEST(Neighbors, AllParticlesInOneCell) {
  PeriodicBox box;
  Sample s;
  for (int i = 0; i < 50; ++i) {
    s.x.push_back({1e-6 * (i % 5), 1e-6 * (i / 5 % 5), 1e-6 * (i / 25)});
    s.r.push_back(20e-6);
    s.id.push_back(i);
  }
  check_against_brute_force(s, box, 1e-6, 2);
}

TEST(Neighbors, WrapPeriodicIsExactInsideAndMapsBoundary) {
  EXPECT_EQ(wrap_periodic(0.25, 0.0, 1.0), 0.25);
  EXPECT_EQ(wrap_periodic(1.0, 0.0, 1.0), 0.0);
  EXPECT_EQ(wrap_periodic(-1e-300, 0.0, 1.0) < 1.0, true);
  EXPECT_DOUBLE_EQ(wrap_periodic(2.75, 0.0, 1.0), 0.75);
  EXPECT_DOUBLE_EQ(wrap_periodic(-0.25, 0.0, 1.0), 0.75);
}

TEST(Neighbors, PerParticleSkinsMatchBruteForce) {
  // A few fast particles with large half-skins, the rest at the smallest: pair (i, j) listed when
  // dist < r_i + r_j + a + h_i + h_j. Fast owners, fast non-owners and fast pairs of both; periodic and open.
  for (bool periodic : {true, false}) {
    PeriodicBox box;
    if (periodic) {
      box.periodic = {true, true, false};
      box.lo = {-1e-4, 0.0, 0.0};
      box.length = {4e-4, 3e-4, 0.0};
    }
    const Sample s = random_sample(1500, box, {4e-4, 3e-4, 3e-4}, 11);
    const double a = 0.135e-6, h_min = 4.05e-6, h_max = 16.2e-6;
    std::vector<double> h(s.x.size(), h_min);
    for (std::size_t i = 0; i < h.size(); i += 37)
      h[i] = h_min + (h_max - h_min) * static_cast<double>(i % 5) / 4.0;
    h[5] = h[6] = h_max;  // the equal-radius pair
    std::set<std::pair<std::uint64_t, std::uint64_t>> expected;
    for (std::size_t i = 0; i < s.x.size(); ++i)
      for (std::size_t j = i + 1; j < s.x.size(); ++j) {
        const Vec3 d{box.min_image(s.x[j].x - s.x[i].x, 0), box.min_image(s.x[j].y - s.x[i].y, 1),
                     box.min_image(s.x[j].z - s.x[i].z, 2)};
        const double cut = s.r[i] + s.r[j] + a + h[i] + h[j];
        if (norm2(d) < cut * cut) expected.insert({std::min(s.id[i], s.id[j]), std::max(s.id[i], s.id[j])});
      }
    std::vector<std::uint32_t> first_rows;
    for (int threads : {1, 3}) {
      Device dev(threads);
      CellList cells;
      PairList list;
      cells.bin(dev, s.x, s.r, box, a + 2.0 * h_min);
      cells.build_pairs(dev, s.x, s.r, s.id, box, a, HalfSkins{h, h_min, h_max}, list);
      std::set<std::pair<std::uint64_t, std::uint64_t>> found;
      for (std::size_t i = 0; i < s.x.size(); ++i)
        for (std::uint32_t k = list.row_start[i]; k < list.row_start[i + 1]; ++k) {
          const std::uint32_t j = list.other[k];
          EXPECT_TRUE(s.r[i] > s.r[j] || (s.r[i] == s.r[j] && s.id[i] < s.id[j]));
          if (k > list.row_start[i]) {
            EXPECT_LT(s.id[list.other[k - 1]], s.id[j]) << "rows in id order";
          }
          found.insert({std::min(s.id[i], s.id[j]), std::max(s.id[i], s.id[j])});
        }
      EXPECT_EQ(list.pairs(), found.size()) << "a pair appears twice";
      EXPECT_EQ(found, expected);
      if (first_rows.empty())
        first_rows = list.other;
      else
        EXPECT_EQ(list.other, first_rows) << "the list depends on the threads";
      expect_reverse_rows_hold_each_pair_once(list, s.x.size());
    }
  }
}

TEST(Neighbors, PerParticleSkinsAllAtTheMinimumAreTheUniformList) {
  PeriodicBox box;
  box.periodic = {true, true, false};
  box.lo = {-1e-4, 0.0, 0.0};
  box.length = {4e-4, 3e-4, 0.0};
  const Sample s = random_sample(1500, box, {4e-4, 3e-4, 3e-4}, 12);
  const double a = 0.135e-6, skin = 8.1e-6;
  const std::vector<double> h(s.x.size(), 0.5 * skin);
  Device dev(2);
  CellList cells;
  PairList uniform, per_particle;
  cells.bin(dev, s.x, s.r, box, a + skin);
  cells.build_pairs(dev, s.x, s.r, s.id, box, a + skin, uniform);
  cells.build_pairs(dev, s.x, s.r, s.id, box, a, HalfSkins{h, 0.5 * skin, 0.5 * skin}, per_particle);
  EXPECT_EQ(uniform.row_start, per_particle.row_start);
  EXPECT_EQ(uniform.other, per_particle.other);
  EXPECT_EQ(uniform.rev_pair, per_particle.rev_pair);
}
