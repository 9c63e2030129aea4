// One bin's layer height read from its surface (docs/physics.md section 8, the bin-height readings): from the
// tops of the bin's m x m voxel columns (voxel method) or of surface samples (exact method), the bin's
// highest point, the mean of its sub-bins' highest points and its mean surface height.
#pragma once
#include <cmath>
#include <cstdint>
#include <span>

namespace spreadsim::metrics {

struct SurfaceHeights {
  double max = 0.0;           // the highest column top
  double subbin_mean = 0.0;   // the mean over nsub x nsub sub-bins of each sub-bin's highest column top
  double surface_mean = 0.0;  // the mean column top
};

// Sub-bin (along one edge) of column i of m when the edge is split into nsub sub-bins: the sub-bin that holds
// the column's centre, (i + 1/2) nsub / m, in integers (exact whether or not nsub divides m).
inline int subbin_of_column(int i, int m, int nsub) { return ((2 * i + 1) * nsub) / (2 * m); }

// top_m: m * m column tops above the substrate [m], row j = column index / m, 0 for an empty column.
// subbin_top_m: nsub * nsub scratch entries. Sums run in column and sub-bin order (bitwise reproducible).
inline SurfaceHeights surface_heights(std::span<const double> top_m, int m, int nsub,
                                      std::span<double> subbin_top_m) {
  SurfaceHeights h;
  for (double& t : subbin_top_m) t = 0.0;
  double sum = 0.0;
  for (int j = 0; j < m; ++j) {
    const int sj = subbin_of_column(j, m, nsub);
    for (int i = 0; i < m; ++i) {
      const double t = top_m[static_cast<std::size_t>(j) * m + i];
      sum += t;
      if (t > h.max) h.max = t;
      double& s = subbin_top_m[static_cast<std::size_t>(sj) * nsub + subbin_of_column(i, m, nsub)];
      if (t > s) s = t;
    }
  }
  double ssum = 0.0;
  for (const double s : subbin_top_m) ssum += s;
  h.surface_mean = sum / (static_cast<double>(m) * m);
  h.subbin_mean = ssum / (static_cast<double>(nsub) * nsub);
  return h;
}

// The height of a sphere's upper surface above (px, py); -infinity where the point is not under the sphere.
inline double sphere_top_at(double cx, double cy, double cz, double r, double px, double py) {
  const double dx = px - cx, dy = py - cy, h2 = r * r - dx * dx - dy * dy;
  return h2 > 0.0 ? cz + std::sqrt(h2) : -INFINITY;
}

}  // namespace spreadsim::metrics
