#include "runtime/analysis/layer_membership.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_map>

namespace spreadsim {
namespace {

// Union-find over particle indices (path halving, union by index: the representative is the smallest index,
// so the partition, and everything derived from it, does not depend on the order the unions come in).
struct DisjointSets {
  std::vector<std::uint32_t> parent;
  explicit DisjointSets(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  std::uint32_t find(std::uint32_t a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  }
  void unite(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

bool touches(const WallBody& w, Vec3 x, double r, double reach) {
  WallHit hits[4];
  return w.enabled && wall_hits(w, x, r, reach, hits) > 0;
}

// The clusters of particles in contact (within reach_m), leaving out those on a tool; found on a hashed grid
// of cells one largest diameter (plus the reach) wide.
DisjointSets contact_clusters(const ParticleStore& p, const std::vector<std::uint8_t>& on_tool,
                              const PeriodicBox& box, double reach_m) {
  const std::size_t n = p.size();
  double r_max = 0.0;
  for (double r : p.radius) r_max = std::max(r_max, r);
  const double cell = 2.0 * r_max + reach_m;
  auto key_of = [&](std::int64_t ix, std::int64_t iy, std::int64_t iz) {
    return (static_cast<std::uint64_t>(ix + (1 << 20)) << 42) |
           (static_cast<std::uint64_t>(iy + (1 << 20)) << 21) | static_cast<std::uint64_t>(iz + (1 << 20));
  };
  const std::array<double, 3> L{box.length.x, box.length.y, box.length.z};
  std::array<std::int64_t, 3> cells_per_period{};
  for (int a = 0; a < 3; ++a)
    cells_per_period[a] =
        box.periodic[a] ? std::max<std::int64_t>(1, static_cast<std::int64_t>(L[a] / cell)) : 0;
  // On a periodic axis the cells divide the period exactly, so wrapped neighbours are whole cells.
  auto index = [&](double v, int a) {
    if (box.periodic[a]) {
      const double lo = a == 0 ? box.lo.x : (a == 1 ? box.lo.y : box.lo.z);
      const std::int64_t c = static_cast<std::int64_t>(std::floor((v - lo) / L[a] * cells_per_period[a]));
      return std::clamp<std::int64_t>(c, 0, cells_per_period[a] - 1);
    }
    return static_cast<std::int64_t>(std::floor(v / cell));
  };
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> grid;
  std::vector<std::array<std::int64_t, 3>> cell_of(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (on_tool[i]) continue;
    const Vec3 x = p.position[i];
    cell_of[i] = {index(x.x, 0), index(x.y, 1), index(x.z, 2)};
    grid[key_of(cell_of[i][0], cell_of[i][1], cell_of[i][2])].push_back(static_cast<std::uint32_t>(i));
  }
  DisjointSets sets(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (on_tool[i]) continue;
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          std::array<std::int64_t, 3> c{cell_of[i][0] + dx, cell_of[i][1] + dy, cell_of[i][2] + dz};
          for (int a = 0; a < 3; ++a)
            if (box.periodic[a]) c[a] = (c[a] + cells_per_period[a]) % cells_per_period[a];
          const auto it = grid.find(key_of(c[0], c[1], c[2]));
          if (it == grid.end()) continue;
          for (std::uint32_t j : it->second) {
            if (j <= i) continue;
            Vec3 d = p.position[j] - p.position[i];
            d = {box.min_image(d.x, 0), box.min_image(d.y, 1), box.min_image(d.z, 2)};
            const double reach = p.radius[i] + p.radius[j] + reach_m;
            if (norm2(d) <= reach * reach) sets.unite(static_cast<std::uint32_t>(i), j);
          }
        }
  }
  return sets;
}

// Takes out of the layer the particles (not on a tool) of every cluster that no supporting (non-tool) body
// holds: a cluster is supported when one of its particles touches such a body.
void exclude_detached_clusters(const ParticleStore& p, const std::vector<WallBody>& walls,
                               const std::vector<std::uint8_t>& is_tool, const PeriodicBox& box,
                               double reach_m, LayerMembership& out) {
  const std::size_t n = p.size();
  DisjointSets sets = contact_clusters(p, out.on_tool, box, reach_m);
  std::vector<std::uint8_t> supported(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (out.on_tool[i]) continue;
    for (std::size_t b = 0; b < walls.size(); ++b)
      if (!is_tool[b] && touches(walls[b], p.position[i], p.radius[i], reach_m)) {
        supported[sets.find(static_cast<std::uint32_t>(i))] = 1;
        break;
      }
  }
  for (std::size_t i = 0; i < n; ++i)
    if (!out.on_tool[i] && !supported[sets.find(static_cast<std::uint32_t>(i))]) out.in_layer[i] = 0;
}

// Counts and masses in stable-id order: the sums do not depend on how the particles are indexed.
void count_excluded(const ParticleStore& p, LayerMembership& out) {
  const std::size_t n = p.size();
  std::vector<std::uint32_t> by_id(n);
  std::iota(by_id.begin(), by_id.end(), 0u);
  std::sort(by_id.begin(), by_id.end(), [&](std::uint32_t a, std::uint32_t b) { return p.id[a] < p.id[b]; });
  for (std::uint32_t i : by_id) {
    if (out.on_tool[i]) {
      out.in_layer[i] = 0;
      ++out.on_tool_count;
      out.on_tool_mass_kg += 1.0 / p.inv_mass[i];
    } else if (!out.in_layer[i]) {
      ++out.detached_count;
      out.detached_mass_kg += 1.0 / p.inv_mass[i];
    }
  }
}

}  // namespace

LayerMembership classify_layer(const ParticleStore& p, const std::vector<WallBody>& walls,
                               const std::vector<std::size_t>& tool_bodies, const PeriodicBox& box,
                               double reach_m, LayerExclusion mode) {
  const std::size_t n = p.size();
  LayerMembership out;
  out.in_layer.assign(n, 1);
  out.on_tool.assign(n, 0);
  if (mode == LayerExclusion::None || n == 0) return out;
  std::vector<std::uint8_t> is_tool(walls.size(), 0);
  for (std::size_t b : tool_bodies) is_tool[b] = 1;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t b : tool_bodies)
      if (touches(walls[b], p.position[i], p.radius[i], reach_m)) out.on_tool[i] = 1;
  if (mode == LayerExclusion::ToolAndDetached)
    exclude_detached_clusters(p, walls, is_tool, box, reach_m, out);
  count_excluded(p, out);
  return out;
}

}  // namespace spreadsim
