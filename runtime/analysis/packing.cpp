#include "runtime/analysis/packing.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

#include "kernels/metrics/bin_heights.hpp"
#include "kernels/metrics/sphere_box_volume.hpp"
#include "kernels/metrics/voxel_column.hpp"
#include "runtime/errors.hpp"

namespace spreadsim {
namespace {

// A sphere image overlapping a bin, in the bin list (coordinates already shifted by the periodic image).
struct BinSphere {
  double x, y, z, r;
  bool centred;  // this image's centre is the particle's (wrapped) centre and lies in the bin
};

[[noreturn]] void fail(const std::string& what) { throw InputError("evaluate_packing: " + what); }

// n such that n * unit == length to 1e-9 relative (whole_multiple); throws otherwise.
int integer_ratio(double length, double unit, const char* what) {
  const double q = length / unit;
  const double n = whole_multiple(length, unit);
  if (n == 0.0)
    fail(std::string(what) + " (" + std::to_string(length) + " m / " + std::to_string(unit) +
         " m = " + std::to_string(q) + ")");
  if (n > kMaxPackingDivisions) fail(std::string(what) + ": too many divisions (" + std::to_string(q) + ")");
  return static_cast<int>(n);
}

void validate(const PackingOptions& o) {
  auto finite = [](double v) { return std::isfinite(v); };
  if (const auto f = check_packing_params(o))
    fail(f->key + ": " + f->message + " (allowed: " + f->allowed + ")");
  if (!(o.window_length_m > 0.0) || !finite(o.window_length_m)) fail("window_length_m must be positive");
  if (!(o.width_y_m > 0.0) || !finite(o.width_y_m)) fail("width_y_m must be positive");
  if (!finite(o.window_x0_m) || !finite(o.y0_m) || !finite(o.substrate_z_m))
    fail("window_x0_m, y0_m and substrate_z_m must be finite");
  if (o.period_x_m && (!(*o.period_x_m > 0.0) || !finite(*o.period_x_m))) fail("period_x_m must be positive");
  if (o.max_height_m && (!(*o.max_height_m > 0.0) || std::isnan(*o.max_height_m)))
    fail("max_height_m must be positive");
}

// Images k * period of an interval [lo, hi] that overlap [w0, w1): k in [k0, k1].
void image_range(double lo, double hi, double w0, double w1, double period, long& k0, long& k1) {
  k0 = static_cast<long>(std::floor((w0 - hi) / period));
  k1 = static_cast<long>(std::ceil((w1 - lo) / period));
}

void validate_particles(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                        std::span<const double> radius) {
  const std::size_t n = x.size();
  if (y.size() != n || z.size() != n || radius.size() != n) fail("x, y, z and radius differ in length");
  for (std::size_t p = 0; p < n; ++p) {
    if (!(radius[p] > 0.0) || !std::isfinite(radius[p]))
      fail("radius of particle " + std::to_string(p) + " is not positive and finite");
    if (!std::isfinite(x[p]) || !std::isfinite(y[p]) || !std::isfinite(z[p]))
      fail("position of particle " + std::to_string(p) + " is not finite");
  }
}

// The window's bins (and, with the voxel method, each bin's m x m voxel columns).
struct BinGrid {
  bool voxel = false;
  double b = 0.0;  // the bin edge
  int nx = 0, ny = 0;
  int m = 0;        // voxel columns per bin edge (voxel method)
  double dv = 0.0;  // the voxel edge used: exactly bin / m
  int nsub = 2;     // sub-bins per bin edge (the sub-bin reading)
  int ms = 1;       // surface samples per bin edge (the exact method's surface mean)
  double x0 = 0.0, x1 = 0.0, y0 = 0.0, wy = 0.0, z0 = 0.0;
  std::size_t nbins = 0;
};

BinGrid bin_grid(const PackingOptions& o) {
  BinGrid g;
  g.voxel = o.method == PackingOptions::Method::Voxel;
  g.b = o.bin_size_m;
  g.nx = integer_ratio(o.window_length_m, g.b, "window_length_m is not an integer multiple of bin_size_m");
  g.ny = integer_ratio(o.width_y_m, g.b, "width_y_m is not an integer multiple of bin_size_m");
  // the bin's voxels and sub-bins, whole numbers of them (check_packing_params, in validate)
  g.m = g.voxel ? integer_ratio(g.b, o.voxel_size_m, "bin_size_m is not an integer multiple of voxel_size_m")
                : 0;
  g.dv = g.voxel ? g.b / g.m : 0.0;
  if (o.subbin_size_m)
    g.nsub = integer_ratio(g.b, *o.subbin_size_m, "bin_size_m is not an integer multiple of subbin_size_m");
  if (g.voxel) {
    g.nsub = std::min(g.nsub, g.m);
  } else {
    g.ms = std::max(1, static_cast<int>(std::lround(std::min(g.b / o.voxel_size_m, 4096.0))));
  }
  g.x0 = o.window_x0_m;
  g.x1 = g.x0 + o.window_length_m;
  g.y0 = o.y0_m;
  g.wy = o.width_y_m;
  g.z0 = o.substrate_z_m;
  g.nbins = static_cast<std::size_t>(g.nx) * static_cast<std::size_t>(g.ny);
  return g;
}

// The sphere images of each bin: bin k's are list[start[k] .. start[k + 1]).
struct BinLists {
  std::vector<std::uint32_t> start;
  std::vector<BinSphere> list;
};

// Buckets the kept spheres' images by bin (count, scan, scatter; serial, in particle order, so bin lists are
// in a fixed order whatever the thread count).
template <class Kept>
BinLists bucket_sphere_images(const BinGrid& g, std::span<const double> x, std::span<const double> y,
                              std::span<const double> z, std::span<const double> radius,
                              const PackingOptions& o, const Kept& kept) {
  const std::size_t n = x.size();
  const double b = g.b, x0 = g.x0, y0 = g.y0, wy = g.wy;
  const int nx = g.nx, ny = g.ny;
  auto for_each_image_bin = [&](std::size_t p, auto&& emit) {
    const double r = radius[p];
    // The bin of the particle's centre, wrapped into the window's period once (not per image, where a centre
    // on the periodic edge could round into two bins): image (kxc, kyc), bin (ixc, iyc).
    const long kyc = -static_cast<long>(std::floor((y[p] - y0) / wy));
    const long kxc = o.period_x_m ? -static_cast<long>(std::floor((x[p] - x0) / *o.period_x_m)) : 0;
    const double xc = x[p] + (o.period_x_m ? kxc * *o.period_x_m : 0.0), yc = y[p] + kyc * wy;
    const long ixc = static_cast<long>(std::floor((xc - x0) / b));
    const long iyc = std::min(static_cast<long>(ny) - 1, static_cast<long>(std::floor((yc - y0) / b)));
    long kx0 = 0, kx1 = 0, ky0, ky1;
    if (o.period_x_m) image_range(x[p] - r, x[p] + r, x0, g.x1, *o.period_x_m, kx0, kx1);
    image_range(y[p] - r, y[p] + r, y0, y0 + wy, wy, ky0, ky1);
    for (long kx = kx0; kx <= kx1; ++kx) {
      const double xi = x[p] + (o.period_x_m ? kx * *o.period_x_m : 0.0);
      const long ix0 = std::max(0L, static_cast<long>(std::floor((xi - r - x0) / b)));
      const long ix1 = std::min(static_cast<long>(nx) - 1, static_cast<long>(std::floor((xi + r - x0) / b)));
      for (long ky = ky0; ky <= ky1; ++ky) {
        const double yi = y[p] + ky * wy;
        const long iy0 = std::max(0L, static_cast<long>(std::floor((yi - r - y0) / b)));
        const long iy1 =
            std::min(static_cast<long>(ny) - 1, static_cast<long>(std::floor((yi + r - y0) / b)));
        for (long iy = iy0; iy <= iy1; ++iy)
          for (long ix = ix0; ix <= ix1; ++ix)
            emit(static_cast<std::size_t>(iy) * nx + static_cast<std::size_t>(ix),
                 BinSphere{xi, yi, z[p], r, kx == kxc && ky == kyc && ix == ixc && iy == iyc});
      }
    }
  };
  BinLists out;
  std::vector<std::uint32_t>& start = out.start;
  start.assign(g.nbins + 1, 0);
  for (std::size_t p = 0; p < n; ++p)
    if (kept(p)) for_each_image_bin(p, [&](std::size_t bin, const BinSphere&) { ++start[bin + 1]; });
  for (std::size_t i = 0; i < g.nbins; ++i) start[i + 1] += start[i];
  out.list.resize(start[g.nbins]);
  std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
  for (std::size_t p = 0; p < n; ++p)
    if (kept(p))
      for_each_image_bin(p, [&](std::size_t bin, const BinSphere& s) { out.list[fill[bin]++] = s; });
  return out;
}

// One bin's measures: the solid volume, the layer height, and the volume-weighted diameter's sums.
struct BinMeasure {
  double volume = 0.0, height = 0.0, wsum = 0.0, wd = 0.0;
  double subbin_height = 0.0, surface_height = 0.0;  // the sub-bin and surface-mean readings
};

// The highest particle top among the spheres whose centre lies in the bin (0 when none does): the
// centre_max reading, the same for both methods.
double centre_max_height(std::span<const BinSphere> s, const BinGrid& g) {
  double top = 0.0;
  for (const BinSphere& e : s)
    if (e.centred) top = std::max(top, e.z + e.r - g.z0);
  return top;
}

// Exact: each sphere's volume inside the bin's column, the top from each sphere's highest point over it.
BinMeasure measure_bin_exact(std::span<const BinSphere> s, const BinGrid& g, double bx0, double by0) {
  const double b = g.b, z0 = g.z0;
  BinMeasure out;
  double top = -INFINITY;
  for (const BinSphere& e : s) {
    const double v = metrics::sphere_box_volume(e.x, e.y, e.z, e.r, bx0, bx0 + b, by0, by0 + b, z0, INFINITY);
    out.volume += v;
    out.wsum += v;
    out.wd += v * 2.0 * e.r;
    top = std::max(top, metrics::sphere_top_over_rect(e.x, e.y, e.z, e.r, bx0, bx0 + b, by0, by0 + b));
  }
  out.height = out.volume > 0.0 ? std::max(0.0, top - z0) : 0.0;
  // Sub-bins: each one's highest sphere point over it.
  const int nsub = g.nsub;
  const double sb = b / nsub;
  double ssum = 0.0;
  for (int j = 0; j < nsub; ++j)
    for (int i = 0; i < nsub; ++i) {
      const double sx0 = bx0 + i * sb, sy0 = by0 + j * sb;
      double st = -INFINITY;
      for (const BinSphere& e : s)
        st = std::max(st, metrics::sphere_top_over_rect(e.x, e.y, e.z, e.r, sx0, sx0 + sb, sy0, sy0 + sb));
      ssum += std::max(0.0, st - z0);
    }
  out.subbin_height = ssum / (static_cast<double>(nsub) * nsub);
  // The surface sampled at the centres of an ms x ms grid.
  const int ms = g.ms;
  const double ds = b / ms;
  double hsum = 0.0;
  for (int j = 0; j < ms; ++j)
    for (int i = 0; i < ms; ++i) {
      const double px = bx0 + (i + 0.5) * ds, py = by0 + (j + 0.5) * ds;
      double st = -INFINITY;
      for (const BinSphere& e : s) st = std::max(st, metrics::sphere_top_at(e.x, e.y, e.z, e.r, px, py));
      hsum += std::max(0.0, st - z0);
    }
  out.surface_height = hsum / (static_cast<double>(ms) * ms);
  return out;
}

// Voxel: row by row of voxel columns, first the spheres that reach the row (with their squared half-chord in
// the row's x-z plane), then per column the chord intervals of those spheres.
BinMeasure measure_bin_voxel(std::span<const BinSphere> s, const BinGrid& g, double bx0, double by0) {
  const int m = g.m;
  const double dv = g.dv, z0 = g.z0;
  std::vector<std::int64_t> own(s.size(), 0);  // voxels inside each sphere (for the mean diameter)
  std::vector<std::uint32_t> row;
  std::vector<double> row_r2;
  std::vector<metrics::VoxelRange> ranges;
  std::vector<double> column_top_m(static_cast<std::size_t>(m) * m, 0.0);
  std::vector<double> subbin_top_m(static_cast<std::size_t>(g.nsub) * g.nsub, 0.0);
  row.reserve(s.size());
  row_r2.reserve(s.size());
  ranges.reserve(s.size());
  std::int64_t solid = 0;
  std::int32_t top = -1;
  for (int j = 0; j < m; ++j) {
    const double yc = by0 + (j + 0.5) * dv;
    row.clear();
    row_r2.clear();
    for (std::size_t e = 0; e < s.size(); ++e) {
      const double dy = yc - s[e].y, r2 = s[e].r * s[e].r - dy * dy;
      if (r2 > 0.0) {
        row.push_back(static_cast<std::uint32_t>(e));
        row_r2.push_back(r2);
      }
    }
    if (row.empty()) continue;
    for (int i = 0; i < m; ++i) {
      const double xc = bx0 + (i + 0.5) * dv;
      ranges.clear();
      for (std::size_t k = 0; k < row.size(); ++k) {
        const BinSphere& e = s[row[k]];
        const double dx = xc - e.x;
        const metrics::VoxelRange vr = metrics::sphere_column_range(e.z, row_r2[k], dx * dx, z0, dv);
        if (vr.hi < vr.lo) continue;
        own[row[k]] += vr.hi - vr.lo + 1;
        ranges.push_back(vr);
      }
      if (ranges.empty()) continue;
      const metrics::ColumnCount c = metrics::union_count(ranges);
      solid += c.solid;
      top = std::max(top, c.top);
      column_top_m[static_cast<std::size_t>(j) * m + i] = (c.top + 1) * dv;
    }
  }
  BinMeasure out;
  const double dv3 = dv * dv * dv;
  out.volume = static_cast<double>(solid) * dv3;
  out.height = (top + 1) * dv;
  const metrics::SurfaceHeights sh = metrics::surface_heights(column_top_m, m, g.nsub, subbin_top_m);
  out.subbin_height = sh.subbin_mean;
  out.surface_height = sh.surface_mean;
  for (std::size_t e = 0; e < s.size(); ++e) {
    const double v = static_cast<double>(own[e]) * dv3;
    out.wsum += v;
    out.wd += v * 2.0 * s[e].r;
  }
  return out;
}

// The per-bin maps (parallel over bins; each bin's result depends on its own list only).
void measure_bins(Device& device, const BinGrid& g, const BinLists& lists, PackingField& f) {
  const double b = g.b, x0 = g.x0, y0 = g.y0;
  const std::size_t nx = static_cast<std::size_t>(g.nx), nbins = g.nbins;
  f.nx = g.nx;
  f.ny = g.ny;
  f.x_centre_m.resize(nbins);
  f.y_centre_m.resize(nbins);
  f.packing_fraction.assign(nbins, 0.0);
  f.layer_height_m.assign(nbins, 0.0);
  f.effective_depth_m.assign(nbins, 0.0);
  f.mean_diameter_m.assign(nbins, std::numeric_limits<double>::quiet_NaN());
  f.solid_volume_m3.assign(nbins, 0.0);
  for (auto& h : f.reading_layer_height_m) h.assign(nbins, 0.0);
  const double area = b * b;
  device.launch(
      "packing.bins", nbins,
      [&](std::size_t bin) {
        const std::size_t ix = bin % nx, iy = bin / nx;
        const double bx0 = x0 + static_cast<double>(ix) * b, by0 = y0 + static_cast<double>(iy) * b;
        f.x_centre_m[bin] = bx0 + 0.5 * b;
        f.y_centre_m[bin] = by0 + 0.5 * b;
        const std::span<const BinSphere> s(lists.list.data() + lists.start[bin],
                                           lists.start[bin + 1] - lists.start[bin]);
        if (s.empty()) return;
        const BinMeasure mb = g.voxel ? measure_bin_voxel(s, g, bx0, by0) : measure_bin_exact(s, g, bx0, by0);
        f.solid_volume_m3[bin] = mb.volume;
        f.effective_depth_m[bin] = mb.volume / area;
        f.reading_layer_height_m[static_cast<int>(BinHeight::Max)][bin] = mb.height;
        f.reading_layer_height_m[static_cast<int>(BinHeight::SubbinMax)][bin] = mb.subbin_height;
        f.reading_layer_height_m[static_cast<int>(BinHeight::SurfaceMean)][bin] = mb.surface_height;
        f.reading_layer_height_m[static_cast<int>(BinHeight::CentreMax)][bin] = centre_max_height(s, g);
        if (mb.wsum > 0.0) f.mean_diameter_m[bin] = mb.wd / mb.wsum;
      },
      1);
}

// One reading's summary from its bin heights h: H, std(h_b), phi per bin (into phi) and its mean and std;
// roughness_sa receives mean |h_b - H|. Serially, in bin order.
ReadingSummary summarize_reading(const std::vector<double>& h, const std::vector<double>& volume, double area,
                                 std::vector<double>& phi, double& roughness_sa) {
  const std::size_t nbins = h.size();
  const double inv = 1.0 / static_cast<double>(nbins);
  double hsum = 0.0;
  for (std::size_t i = 0; i < nbins; ++i) hsum += h[i];
  ReadingSummary r;
  const double hmean = hsum * inv;
  r.mean_layer_height_m = hmean;
  double sa = 0.0, sq = 0.0, psum = 0.0;
  for (std::size_t i = 0; i < nbins; ++i) {
    const double dh = h[i] - hmean;
    sa += std::abs(dh);
    sq += dh * dh;
    phi[i] = hmean > 0.0 ? volume[i] / (area * hmean) : 0.0;
    psum += phi[i];
  }
  roughness_sa = sa * inv;
  r.layer_height_std_m = std::sqrt(sq * inv);
  r.packing_fraction_mean = psum * inv;
  double pvar = 0.0;
  for (std::size_t i = 0; i < nbins; ++i) {
    const double d = phi[i] - r.packing_fraction_mean;
    pvar += d * d;
  }
  r.packing_fraction_std = std::sqrt(pvar * inv);
  return r;
}

// The window's means, roughness and packing fraction per bin under the selected reading, and the summary of
// every reading (serially, in bin order).
void summarize_bins(const BinGrid& g, BinHeight selected, PackingField& f) {
  const std::size_t nbins = g.nbins;
  const double area = g.b * g.b;
  const double inv = 1.0 / static_cast<double>(nbins);
  double dsum = 0.0;
  std::size_t empty = 0;
  for (std::size_t i = 0; i < nbins; ++i) {
    dsum += f.effective_depth_m[i];
    if (!(f.solid_volume_m3[i] > 0.0)) ++empty;
  }
  f.mean_effective_depth_m = dsum * inv;
  f.empty_bin_fraction = static_cast<double>(empty) * inv;
  f.bin_height = selected;
  f.subbin_size_m = g.b / g.nsub;
  std::vector<double> phi(nbins, 0.0);
  for (int k = 0; k < kBinHeightReadings; ++k) {
    double sa = 0.0;
    f.readings[k] = summarize_reading(f.reading_layer_height_m[k], f.solid_volume_m3, area, phi, sa);
    if (k != static_cast<int>(selected)) continue;
    f.layer_height_m = f.reading_layer_height_m[k];
    f.packing_fraction = phi;
    f.mean_layer_height_m = f.readings[k].mean_layer_height_m;
    f.roughness_sa_m = sa;
    f.roughness_sq_m = f.readings[k].layer_height_std_m;
    f.layer_height_std_m = f.roughness_sq_m;
    f.packing_fraction_mean = f.readings[k].packing_fraction_mean;
    f.packing_fraction_std = f.readings[k].packing_fraction_std;
  }
}

// Per-x-column profiles (means over the ny bins of each column), where the layer first turns thin (a column,
// from the window's start, whose solid volume per area falls below half the window's mean) and where it
// starves (the thin columns run to the window's end over at least min_length: a pile that ran out, not a
// patchy layer).
void column_profiles(double b, double min_length_m, PackingField& f) {
  const std::size_t ncol = static_cast<std::size_t>(f.nx);
  f.column_x_centre_m.assign(ncol, 0.0);
  f.column_packing_fraction.assign(ncol, 0.0);
  f.column_layer_height_m.assign(ncol, 0.0);
  f.column_effective_depth_m.assign(ncol, 0.0);
  for (std::size_t ix = 0; ix < ncol; ++ix) {
    f.column_x_centre_m[ix] = f.x_centre_m[ix];
    for (int iy = 0; iy < f.ny; ++iy) {
      const std::size_t bin = static_cast<std::size_t>(iy) * ncol + ix;
      f.column_packing_fraction[ix] += f.packing_fraction[bin];
      f.column_layer_height_m[ix] += f.layer_height_m[bin];
      f.column_effective_depth_m[ix] += f.effective_depth_m[bin];
    }
    const double inv_ny = 1.0 / static_cast<double>(f.ny);
    f.column_packing_fraction[ix] *= inv_ny;
    f.column_layer_height_m[ix] *= inv_ny;
    f.column_effective_depth_m[ix] *= inv_ny;
  }
  f.column_packing_fraction_trend = least_squares_line(f.column_x_centre_m, f.column_packing_fraction);
  f.column_effective_depth_trend = least_squares_line(f.column_x_centre_m, f.column_effective_depth_m);
  const auto thin = [&](std::size_t ix) {
    return f.column_effective_depth_m[ix] < 0.5 * f.mean_effective_depth_m;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  f.thin_from_x_m = nan;
  for (std::size_t ix = 0; ix < ncol; ++ix)
    if (thin(ix)) {
      f.thin_from_x_m = f.x_centre_m[ix] - 0.5 * b;
      break;
    }
  std::size_t tail = ncol;  // first column of the thin run that reaches the window's end
  while (tail > 0 && thin(tail - 1)) --tail;
  const double tail_length_m = static_cast<double>(ncol - tail) * b;
  const double needed_m =
      min_length_m > 0.0 ? min_length_m : std::max(b, 0.1 * static_cast<double>(ncol) * b);
  f.starved_from_x_m =
      tail < ncol && tail_length_m >= needed_m * (1.0 - 1e-9) ? f.x_centre_m[tail] - 0.5 * b : nan;
}

}  // namespace

PackingField evaluate_packing(Device& device, std::span<const double> x, std::span<const double> y,
                              std::span<const double> z, std::span<const double> radius,
                              const PackingOptions& o) {
  validate(o);
  validate_particles(x, y, z, radius);
  const std::size_t n = x.size();
  const BinGrid g = bin_grid(o);
  const double x0 = g.x0, x1 = g.x1, z0 = g.z0;
  auto kept = [&](std::size_t p) { return !o.max_height_m || z[p] - radius[p] - z0 <= *o.max_height_m; };

  PackingField f;
  measure_bins(device, g, bucket_sphere_images(g, x, y, z, radius, o, kept), f);
  summarize_bins(g, o.bin_height, f);

  int inside = 0;
  for (std::size_t p = 0; p < n; ++p) {
    if (!kept(p)) continue;
    double xp = x[p];
    if (o.period_x_m) xp = x0 + (xp - x0) - *o.period_x_m * std::floor((xp - x0) / *o.period_x_m);
    if (xp >= x0 && xp < x1) ++inside;
  }
  f.particles_in_window = inside;

  column_profiles(g.b, o.starved_min_length_m, f);
  return f;
}

}  // namespace spreadsim
