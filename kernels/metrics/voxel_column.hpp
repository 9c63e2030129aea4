// Voxel counting along one vertical voxel column, analytically: each sphere cuts the column's centre line in
// a z-interval; the solid voxels of the column are those whose centre lies in the union of the intervals.
// This replaces testing every voxel against every sphere (physics.md section 8, the voxel rule).
#pragma once
#include <cmath>
#include <cstdint>
#include <span>

namespace spreadsim::metrics {

// Voxel k of a column spans [z0 + k dv, z0 + (k+1) dv]; its centre is z0 + (k + 1/2) dv. k >= 0 only
// (nothing below the substrate).
struct VoxelRange {
  std::int32_t lo = 0, hi = -1;  // inclusive; empty when hi < lo
};

// Voxels whose centre lies strictly inside the open interval (z_lo, z_hi).
inline VoxelRange voxel_range(double z_lo, double z_hi, double z0, double dv) {
  const double a = (z_lo - z0) / dv - 0.5, b = (z_hi - z0) / dv - 0.5;
  VoxelRange r;
  if (!(b > 0.0)) return r;  // entirely below the first centre
  r.lo = a < 0.0 ? 0 : static_cast<std::int32_t>(std::floor(a)) + 1;
  r.hi = static_cast<std::int32_t>(std::ceil(b)) - 1;
  return r;
}

// Voxel range of a sphere (centre z, radius r) on a column at horizontal distance^2 d2 from its centre.
inline VoxelRange sphere_column_range(double cz, double r2, double d2, double z0, double dv) {
  const double h2 = r2 - d2;
  if (!(h2 > 0.0)) return {};
  const double h = std::sqrt(h2);
  return voxel_range(cz - h, cz + h, z0, dv);
}

struct ColumnCount {
  std::int64_t solid = 0;  // voxels in the union
  std::int32_t top = -1;   // index of the highest solid voxel; -1 when none
};

// Union of ranges (sorted in place by lower end; insertion sort, the lists are short).
inline ColumnCount union_count(std::span<VoxelRange> ranges) {
  for (std::size_t i = 1; i < ranges.size(); ++i) {
    const VoxelRange v = ranges[i];
    std::size_t j = i;
    while (j > 0 && ranges[j - 1].lo > v.lo) {
      ranges[j] = ranges[j - 1];
      --j;
    }
    ranges[j] = v;
  }
  ColumnCount c;
  std::int32_t cur_lo = 0, cur_hi = -1;
  bool open = false;
  for (const VoxelRange& r : ranges) {
    if (r.hi < r.lo) continue;
    if (open && r.lo <= cur_hi + 1) {
      if (r.hi > cur_hi) cur_hi = r.hi;
      continue;
    }
    if (open) c.solid += cur_hi - cur_lo + 1;
    cur_lo = r.lo;
    cur_hi = r.hi;
    open = true;
  }
  if (open) {
    c.solid += cur_hi - cur_lo + 1;
    c.top = cur_hi;
  }
  return c;
}

}  // namespace spreadsim::metrics
