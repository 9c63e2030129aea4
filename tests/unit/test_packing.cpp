// The packing-fraction field against known answers: exact sphere-box volumes (closed forms, partitions of a
// sphere), a brute-force voxel oracle, simple cubic and FCC lattices, and the edge cases of
// runtime/analysis/packing.hpp.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "kernels/metrics/bin_heights.hpp"
#include "kernels/metrics/linear_trend.hpp"
#include "kernels/metrics/sphere_box_volume.hpp"
#include "kernels/metrics/voxel_column.hpp"
#include "runtime/analysis/packing.hpp"
#include "runtime/errors.hpp"

namespace spreadsim {
namespace {

constexpr double kPi = metrics::kPi;
constexpr double kInf = INFINITY;
constexpr double um = 1e-6;

double ball(double r) { return 4.0 * kPi / 3.0 * r * r * r; }
double cap(double r, double h) { return kPi * h * h * (3.0 * r - h) / 3.0; }  // cap of height h

struct Particles {
  std::vector<double> x, y, z, r;
  void add(double xi, double yi, double zi, double ri) {
    x.push_back(xi);
    y.push_back(yi);
    z.push_back(zi);
    r.push_back(ri);
  }
};

PackingField run(const Particles& p, PackingOptions o, int threads = 2) {
  Device dev(threads);
  return evaluate_packing(dev, p.x, p.y, p.z, p.r, o);
}

PackingOptions window(double length, double width, PackingOptions::Method m, double dv = 2.5 * um) {
  PackingOptions o;
  o.window_length_m = length;
  o.width_y_m = width;
  o.method = m;
  o.voxel_size_m = dv;
  return o;
}

// ---------------------------------------------------------------------------------------------------------
// Exact sphere-box volume.

TEST(SphereBoxVolume, ClosedFormPieces) {
  const double r = 1.7, cx = 0.3, cy = -0.2, cz = 0.5;
  const double v = ball(r);
  auto box = [&](double x0, double x1, double y0, double y1, double z0, double z1) {
    return metrics::sphere_box_volume(cx, cy, cz, r, x0, x1, y0, y1, z0, z1);
  };
  EXPECT_NEAR(box(-kInf, kInf, -kInf, kInf, -kInf, kInf), v, 1e-14 * v);
  EXPECT_NEAR(box(-10, 10, -10, 10, -10, 10), v, 1e-14 * v);
  EXPECT_NEAR(box(cx, kInf, -kInf, kInf, -kInf, kInf), v / 2, 1e-14 * v);
  EXPECT_NEAR(box(cx, kInf, cy, kInf, -kInf, kInf), v / 4, 1e-14 * v);
  EXPECT_NEAR(box(-kInf, cx, cy, kInf, cz, kInf), v / 8, 1e-14 * v);
  for (double h : {0.01, 0.4, 1.0, 1.7, 2.5, 3.39}) {
    EXPECT_NEAR(box(-kInf, kInf, -kInf, kInf, cz + r - h, kInf), cap(r, h), 1e-13 * v) << h;
    EXPECT_NEAR(box(cx, kInf, -kInf, kInf, cz + r - h, kInf), cap(r, h) / 2, 1e-13 * v) << h;
    EXPECT_NEAR(box(-kInf, cx, -kInf, cy, cz + r - h, kInf), cap(r, h) / 4, 1e-13 * v) << h;
  }
  EXPECT_EQ(box(cx + r, kInf, -kInf, kInf, -kInf, kInf), 0.0);
  EXPECT_EQ(box(2, 3, 2, 3, 2, 3), 0.0);    // corner region outside the ball
  EXPECT_EQ(box(1, 0, -1, 1, -1, 1), 0.0);  // inverted box
}

// Cutting a sphere by a grid of boxes at arbitrary offsets: the pieces sum to the sphere volume.
TEST(SphereBoxVolume, PartitionSumsToSphere) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 40; ++trial) {
    const double r = 0.5 + 2.0 * u(rng);
    const double cx = u(rng), cy = u(rng), cz = u(rng);
    const double h = (0.05 + 1.5 * u(rng)) * r;  // cell edge, from much smaller than r to larger
    const double ox = -h * u(rng), oy = -h * u(rng), oz = -h * u(rng);
    double sum = 0.0;
    const int n = static_cast<int>(std::ceil(2.0 * r / h)) + 2;
    for (int i = -n; i <= n; ++i)
      for (int j = -n; j <= n; ++j)
        for (int k = -n; k <= n; ++k) {
          const double x0 = cx + ox + i * h, y0 = cy + oy + j * h, z0 = cz + oz + k * h;
          sum += metrics::sphere_box_volume(cx, cy, cz, r, x0, x0 + h, y0, y0 + h, z0, z0 + h);
        }
    EXPECT_NEAR(sum, ball(r), 1e-12 * ball(r)) << "trial " << trial << " r " << r << " h " << h;
  }
}

// Independent check of single pieces: the chord length integrated over the rectangle by a fine 2D rule
// (its error is ~1e-7 of the ball; the closed form must agree with it to that).
TEST(SphereBoxVolume, AgreesWithQuadrature) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.2, 1.2);
  for (int trial = 0; trial < 12; ++trial) {
    const double r = 1.0;
    const double x0 = u(rng), y0 = u(rng), z0 = u(rng);
    const double x1 = x0 + 0.2 + std::abs(u(rng)), y1 = y0 + 0.2 + std::abs(u(rng)),
                 z1 = z0 + 0.2 + std::abs(u(rng));
    const int n = 1500;
    double q = 0.0;
    const double hx = (x1 - x0) / n, hy = (y1 - y0) / n;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        const double px = x0 + (i + 0.5) * hx, py = y0 + (j + 0.5) * hy;
        const double c2 = r * r - px * px - py * py;
        if (c2 <= 0) continue;
        const double c = std::sqrt(c2);
        q += std::max(0.0, std::min(z1, c) - std::max(z0, -c)) * hx * hy;
      }
    const double v = metrics::sphere_box_volume(0, 0, 0, r, x0, x1, y0, y1, z0, z1);
    EXPECT_NEAR(v, q, 2e-5 * ball(r)) << trial;
  }
}

TEST(SphereBoxVolume, TopOverRectangle) {
  EXPECT_DOUBLE_EQ(metrics::sphere_top_over_rect(0.5, 0.5, 2.0, 1.0, 0, 1, 0, 1), 3.0);  // centre inside
  EXPECT_DOUBLE_EQ(metrics::sphere_top_over_rect(1.6, 0.5, 2.0, 1.0, 0, 1, 0, 1), 2.0 + 0.8);  // 0.6 away
  EXPECT_EQ(metrics::sphere_top_over_rect(2.0, 0.5, 2.0, 1.0, 0, 1, 0, 1), -kInf);  // touching only
}

TEST(VoxelColumn, UnionCountsEachVoxelOnce) {
  // dv = 1, z0 = 0: centres at 0.5, 1.5, ...
  std::vector<metrics::VoxelRange> r = {metrics::voxel_range(3.2, 7.0, 0, 1),     // 3..6
                                        metrics::voxel_range(-5, 1.0, 0, 1),      // 0..0
                                        metrics::voxel_range(5.9, 9.6, 0, 1),     // 6..9
                                        metrics::voxel_range(12.5, 13.5, 0, 1),   // (12.5, 13.5) open: none
                                        metrics::voxel_range(20.0, 20.6, 0, 1)};  // 20
  EXPECT_EQ(r[0].lo, 3);
  EXPECT_EQ(r[0].hi, 6);
  EXPECT_LT(r[3].hi, r[3].lo);
  const metrics::ColumnCount c = metrics::union_count(r);
  EXPECT_EQ(c.solid, 1 + 7 + 1);
  EXPECT_EQ(c.top, 20);
}

// ---------------------------------------------------------------------------------------------------------
// Voxel method against a brute-force voxel oracle: every voxel centre tested against every sphere image.

struct BruteForce {
  std::vector<std::int64_t> solid;
  std::vector<int> top;
};

BruteForce brute_force(const Particles& p, const PackingOptions& o) {
  const int nx = static_cast<int>(std::lround(o.window_length_m / o.bin_size_m));
  const int ny = static_cast<int>(std::lround(o.width_y_m / o.bin_size_m));
  const int m = static_cast<int>(std::lround(o.bin_size_m / o.voxel_size_m));
  const double dv = o.bin_size_m / m;
  double zmax = 0;
  for (std::size_t i = 0; i < p.x.size(); ++i) zmax = std::max(zmax, p.z[i] + p.r[i]);
  const int nz = static_cast<int>((zmax - o.substrate_z_m) / dv) + 2;
  BruteForce bf;
  bf.solid.assign(nx * ny, 0);
  bf.top.assign(nx * ny, -1);
  const double px = o.period_x_m.value_or(0.0);
  for (int by = 0; by < ny; ++by)
    for (int bx = 0; bx < nx; ++bx)
      for (int j = 0; j < m; ++j)
        for (int i = 0; i < m; ++i)
          for (int k = 0; k < nz; ++k) {
            const double xc = o.window_x0_m + bx * o.bin_size_m + (i + 0.5) * dv;
            const double yc = o.y0_m + by * o.bin_size_m + (j + 0.5) * dv;
            const double zc = o.substrate_z_m + (k + 0.5) * dv;
            bool in = false;
            for (std::size_t s = 0; s < p.x.size() && !in; ++s)
              for (int ix = -2; ix <= 2 && !in; ++ix)
                for (int iy = -2; iy <= 2 && !in; ++iy) {
                  if (px == 0.0 && ix != 0) continue;
                  const double dx = xc - (p.x[s] + ix * px), dy = yc - (p.y[s] + iy * o.width_y_m),
                               dz = zc - p.z[s];
                  in = dx * dx + dy * dy + dz * dz < p.r[s] * p.r[s];
                }
            if (in) {
              ++bf.solid[by * nx + bx];
              bf.top[by * nx + bx] = std::max(bf.top[by * nx + bx], k);
            }
          }
  return bf;
}

Particles random_overlapping(int n, double lx, double ly, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Particles p;
  for (int i = 0; i < n; ++i)
    p.add(-0.1 * lx + 1.2 * lx * u(rng), -0.2 * ly + 1.4 * ly * u(rng), (5 + 60 * u(rng)) * um,
          (8 + 20 * u(rng)) * um);
  return p;
}

TEST(PackingVoxel, MatchesBruteForceOracle) {
  const Particles p = random_overlapping(40, 200 * um, 100 * um, 3);  // overlaps, y images, some below z0
  for (bool periodic_x : {false, true}) {
    PackingOptions o = window(200 * um, 100 * um, PackingOptions::Method::Voxel, 5 * um);
    o.window_x0_m = 0.0;
    o.substrate_z_m = 10 * um;
    if (periodic_x) o.period_x_m = 200 * um;
    const PackingField f = run(p, o);
    const BruteForce bf = brute_force(p, o);
    const double dv = 5 * um, dv3 = dv * dv * dv;
    for (int b = 0; b < f.nx * f.ny; ++b) {
      EXPECT_EQ(std::llround(f.solid_volume_m3[b] / dv3), bf.solid[b])
          << "bin " << b << " periodic " << periodic_x;
      EXPECT_NEAR(f.layer_height_m[b], (bf.top[b] + 1) * dv, 1e-15) << "bin " << b;
    }
  }
}

TEST(Packing, DeterministicForAnyThreadCount) {
  const Particles p = random_overlapping(300, 400 * um, 300 * um, 5);
  for (auto method : {PackingOptions::Method::Voxel, PackingOptions::Method::Exact}) {
    PackingOptions o = window(400 * um, 300 * um, method);
    o.period_x_m = 400 * um;
    const PackingField a = run(p, o, 1);
    for (int t : {2, 3, 4}) {
      const PackingField b = run(p, o, t);
      EXPECT_EQ(a.solid_volume_m3, b.solid_volume_m3);
      EXPECT_EQ(a.layer_height_m, b.layer_height_m);
      EXPECT_EQ(a.packing_fraction_mean, b.packing_fraction_mean);
      EXPECT_EQ(a.packing_fraction_std, b.packing_fraction_std);
    }
  }
}

// ---------------------------------------------------------------------------------------------------------
// Lattices. Every sphere of a lattice whose period is a multiple of the voxel sits identically relative to
// the voxel grid, so the voxel method's prediction is exact: V_vox = (number of spheres) x N dv^3, with N the
// voxel centres inside one sphere, counted here by brute force; the layer top is the top of the highest voxel
// of the top sphere. Its distance to the analytic value is the discretisation error, bounded rigorously: only
// voxels cut by the sphere surface can be misclassified, and they lie in the shell r +- (sqrt3/2) dv, so
// |N dv^3 - V| <= (4 pi / 3) ((r + s)^3 - (r - s)^3), s = sqrt3/2 dv; the top voxel is within dv/2 of the
// top (the lattice sphere's top lies over a voxel column centre here).

struct VoxelSphere {
  std::int64_t n = 0;  // voxel centres inside
  double top_m = 0;    // top of the highest such voxel, relative to the sphere centre
};

// Sphere at (ox, oy, oz) relative to a voxel corner (voxel centres at (i + 1/2) dv).
VoxelSphere count_voxels(double ox, double oy, double oz, double r, double dv) {
  VoxelSphere v;
  v.top_m = -kInf;
  const int k = static_cast<int>(r / dv) + 3;
  const int ix = static_cast<int>(std::floor(ox / dv)), iy = static_cast<int>(std::floor(oy / dv)),
            iz = static_cast<int>(std::floor(oz / dv));
  for (int i = ix - k; i <= ix + k; ++i)
    for (int j = iy - k; j <= iy + k; ++j)
      for (int l = iz - k; l <= iz + k; ++l) {
        const double dx = (i + 0.5) * dv - ox, dy = (j + 0.5) * dv - oy, dz = (l + 0.5) * dv - oz;
        if (dx * dx + dy * dy + dz * dz < r * r) {
          ++v.n;
          v.top_m = std::max(v.top_m, (l + 1) * dv - oz);
        }
      }
  return v;
}

double shell_bound(double r, double dv) {
  const double s = std::sqrt(3.0) / 2.0 * dv;
  return 4.0 * kPi / 3.0 * (std::pow(r + s, 3) - std::pow(r - s, 3));
}

// Simple cubic, spacing 2r = 25 um, n layers standing on the substrate: the top is flat at n 2r, so
// H = n 2r and Phi = pi/6 exactly in every bin (bins of 100 um hold 4 x 4 periods).
Particles simple_cubic(int layers, double lx, double ly) {
  const double a = 25 * um, r = a / 2;
  Particles p;
  for (int k = 0; k < layers; ++k)
    for (int j = 0; j < static_cast<int>(std::lround(ly / a)); ++j)
      for (int i = 0; i < static_cast<int>(std::lround(lx / a)); ++i)
        p.add(r + i * a, r + j * a, r + k * a, r);
  return p;
}

TEST(PackingLattice, SimpleCubic) {
  const int layers = 3;
  const Particles p = simple_cubic(layers, 200 * um, 200 * um);
  const double r = 12.5 * um;
  PackingOptions o = window(200 * um, 200 * um, PackingOptions::Method::Exact);
  o.period_x_m = 200 * um;
  const PackingField e = run(p, o);
  EXPECT_NEAR(e.packing_fraction_mean, kPi / 6.0, 1e-9);
  EXPECT_NEAR(e.packing_fraction_std, 0.0, 1e-9);
  EXPECT_NEAR(e.mean_layer_height_m, layers * 2 * r, 1e-15);
  EXPECT_EQ(e.empty_bin_fraction, 0.0);
  EXPECT_NEAR(e.mean_diameter_m[0], 2 * r, 1e-15);

  for (double dv : {5 * um, 2.5 * um, 1.25 * um}) {
    o.method = PackingOptions::Method::Voxel;
    o.voxel_size_m = dv;
    const PackingField v = run(p, o);
    const VoxelSphere one = count_voxels(r, r, r, r, dv);  // every sphere sits like the first
    const double h_vox = (layers - 1) * 2 * r + r + one.top_m;
    const double v_bin = 16.0 * layers * one.n * dv * dv * dv;  // 16 spheres per layer per bin
    const double phi_pred = v_bin / (1e-8 * h_vox);
    EXPECT_NEAR(v.packing_fraction_mean, phi_pred, 1e-12) << dv;
    EXPECT_NEAR(v.mean_layer_height_m, h_vox, 1e-15) << dv;
    // The discretisation error against pi/6, within the rigorous bound (volume shell and dv/2 in height).
    const double vol_err = std::abs(one.n * dv * dv * dv - ball(r)) / ball(r);
    const double bound = shell_bound(r, dv) / ball(r) + 0.5 * dv / (layers * 2 * r);
    EXPECT_LT(std::abs(v.packing_fraction_mean - kPi / 6.0), kPi / 6.0 * bound) << dv;
    std::printf("SC dv %.2f um: Phi %.6f (pi/6 %.6f), sphere volume error %.2e, bound %.2e\n", dv / um,
                v.packing_fraction_mean, kPi / 6.0, vol_err, bound);
  }
}

// FCC with cubic cell a = 50 um, (001) layers a/2 apart, r = a / (2 sqrt 2), n layers with the bottom one
// touching the substrate. The top of a finite lattice is not flat, so Phi_b = V_b / (A H) is not pi/(3
// sqrt2): each layer holds 2 spheres per a^2, i.e. an effective depth pi a / (6 sqrt2) per layer, and H = 2r
// + (n-1)a/2, so Phi = n pi a / (6 sqrt2) / (2r + (n-1) a / 2) (the lattice value only as n -> infinity). The
// lattice value itself is the solid fraction of the slab of n periods: effective depth / (n a/2) = pi / (3
// sqrt 2).
TEST(PackingLattice, FaceCentredCubic) {
  const double a = 50 * um, r = a / (2.0 * std::sqrt(2.0));
  const int layers = 4;
  Particles p;
  for (int k = 0; k < layers; ++k)
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 4; ++i) {
        const double s = (k % 2) * 0.5 * a;  // B layers shifted by a/2 in x
        p.add(i * a + s, j * a, r + k * a / 2, r);
        p.add(i * a + s + a / 2, j * a + a / 2, r + k * a / 2, r);
      }
  PackingOptions o = window(200 * um, 200 * um, PackingOptions::Method::Exact);
  o.period_x_m = 200 * um;
  const PackingField e = run(p, o);
  const double phi_fcc = kPi / (3.0 * std::sqrt(2.0));
  const double h = 2 * r + (layers - 1) * a / 2;
  EXPECT_NEAR(e.mean_layer_height_m, h, 1e-15);
  EXPECT_NEAR(e.packing_fraction_mean, layers * kPi * a / (6 * std::sqrt(2.0)) / h, 1e-9);
  EXPECT_NEAR(e.mean_effective_depth_m / (layers * a / 2), phi_fcc, 1e-9);
  EXPECT_NEAR(e.packing_fraction_std, 0.0, 1e-9);

  for (double dv : {2.5 * um, 1.25 * um}) {
    o.method = PackingOptions::Method::Voxel;
    o.voxel_size_m = dv;
    const PackingField v = run(p, o);
    const VoxelSphere one = count_voxels(0.0, 0.0, r, r, dv);  // centres on voxel corners in x-y, r in z
    const double h_vox = (layers - 1) * a / 2 + r + one.top_m;
    const double depth_vox = layers * 2.0 * one.n * dv * dv * dv / (a * a);
    EXPECT_NEAR(v.mean_layer_height_m, h_vox, 1e-15) << dv;
    EXPECT_NEAR(v.mean_effective_depth_m, depth_vox, 1e-12 * depth_vox) << dv;
    EXPECT_NEAR(v.packing_fraction_mean, depth_vox / h_vox, 1e-12) << dv;
    const double bound = shell_bound(r, dv) / ball(r);
    EXPECT_LT(std::abs(v.mean_effective_depth_m / (layers * a / 2) - phi_fcc), phi_fcc * bound) << dv;
    std::printf("FCC dv %.2f um: slab fraction %.6f (pi/(3 sqrt2) %.6f), bound %.2e\n", dv / um,
                v.mean_effective_depth_m / (layers * a / 2), phi_fcc, bound);
  }
}

// ---------------------------------------------------------------------------------------------------------
// One sphere cut by bin boundaries and by the periodic boundary in y.

TEST(Packing, SphereCutByBinsAndPeriodicBoundary) {
  const double r = 37 * um;
  Particles p;
  p.add(101.3 * um, 3.7 * um, 50.2 * um, r);  // crosses x = 100 um and y = 0 (wraps to y ~ 200 um)
  PackingOptions o = window(300 * um, 200 * um, PackingOptions::Method::Exact);
  const PackingField e = run(p, o);
  double sum = 0;
  int cut = 0;
  for (double v : e.solid_volume_m3) {
    sum += v;
    cut += v > 0;
  }
  EXPECT_EQ(cut, 4);
  EXPECT_NEAR(sum, ball(r), 1e-12 * ball(r));
  EXPECT_EQ(e.particles_in_window, 1);

  const double dv = 2.5 * um;
  o.method = PackingOptions::Method::Voxel;
  const PackingField v = run(p, o);
  double vsum = 0;
  for (double x : v.solid_volume_m3) vsum += x;
  const VoxelSphere one = count_voxels(101.3 * um, 3.7 * um, 50.2 * um, r, dv);
  EXPECT_NEAR(vsum, one.n * dv * dv * dv, 1e-9 * ball(r));
  EXPECT_LT(std::abs(vsum - ball(r)), shell_bound(r, dv));
}

// Shifting the bin grid on a periodic sample. Invariant: the total solid volume (mean effective depth, and so
// mean(Phi) x H). Not invariant in general: H (a mean of per-bin maxima) and therefore mean(Phi). For a
// lattice whose period divides the bin, every bin is the same for any shift, so mean(Phi) is invariant there.
TEST(Packing, BinGridShiftOnPeriodicSample) {
  const Particles p = random_overlapping(200, 400 * um, 300 * um, 9);
  PackingOptions o = window(400 * um, 300 * um, PackingOptions::Method::Exact);
  o.period_x_m = 400 * um;
  const PackingField base = run(p, o);
  const Particles sc = simple_cubic(2, 400 * um, 300 * um);
  const PackingField sc_base = run(sc, o);
  for (double shift : {13.7 * um, 50 * um, 91.1 * um}) {
    PackingOptions s = o;
    s.window_x0_m = shift;
    s.y0_m = -0.6 * shift;
    const PackingField f = run(p, s);
    EXPECT_NEAR(f.mean_effective_depth_m, base.mean_effective_depth_m, 1e-12 * base.mean_effective_depth_m);
    EXPECT_NEAR(f.packing_fraction_mean * f.mean_layer_height_m,
                base.packing_fraction_mean * base.mean_layer_height_m, 1e-12 * base.mean_effective_depth_m);
    std::printf("random sample, shift %.1f um: mean Phi %.9f (unshifted %.9f), H %.3f um\n", shift / um,
                f.packing_fraction_mean, base.packing_fraction_mean, f.mean_layer_height_m / um);
    const PackingField g = run(sc, s);
    EXPECT_NEAR(g.packing_fraction_mean, sc_base.packing_fraction_mean, 1e-9);
    EXPECT_NEAR(g.packing_fraction_mean, kPi / 6.0, 1e-9);
  }
}

// ---------------------------------------------------------------------------------------------------------
// Edge cases.

TEST(PackingEdge, EmptyWindow) {
  Particles p;
  p.add(900 * um, 50 * um, 30 * um, 20 * um);  // outside the window, no period in x
  for (auto m : {PackingOptions::Method::Voxel, PackingOptions::Method::Exact}) {
    PackingOptions o = window(300 * um, 200 * um, m);
    for (const Particles& q : {p, Particles{}}) {
      const PackingField f = run(q, o);
      EXPECT_EQ(f.nx, 3);
      EXPECT_EQ(f.ny, 2);
      EXPECT_EQ(f.mean_layer_height_m, 0.0);
      EXPECT_EQ(f.packing_fraction_mean, 0.0);
      EXPECT_EQ(f.packing_fraction_std, 0.0);
      EXPECT_EQ(f.empty_bin_fraction, 1.0);
      EXPECT_EQ(f.particles_in_window, 0);
      for (int b = 0; b < 6; ++b) {
        EXPECT_EQ(f.packing_fraction[b], 0.0);
        EXPECT_TRUE(std::isnan(f.mean_diameter_m[b]));
      }
    }
  }
}

TEST(PackingEdge, OneParticle) {
  const double r = 20 * um, zc = 21 * um, z0 = 5 * um;
  Particles p;
  p.add(150 * um, 50 * um, zc, r);  // inside bin (1, 0), cut by the substrate
  PackingOptions o = window(300 * um, 200 * um, PackingOptions::Method::Exact);
  o.substrate_z_m = z0;
  const PackingField f = run(p, o);
  const int nb = 6;
  const double v = ball(r) - cap(r, r - (zc - z0)), h = zc + r - z0, hm = h / nb;
  EXPECT_NEAR(f.solid_volume_m3[1], v, 1e-12 * v);
  EXPECT_NEAR(f.layer_height_m[1], h, 1e-15);
  EXPECT_NEAR(f.mean_layer_height_m, hm, 1e-15);
  EXPECT_NEAR(f.packing_fraction[1], v / (1e-8 * hm), 1e-12);
  EXPECT_NEAR(f.packing_fraction_mean, v / (1e-8 * hm) / nb, 1e-12);
  EXPECT_NEAR(f.empty_bin_fraction, 5.0 / 6.0, 1e-15);
  EXPECT_NEAR(f.mean_diameter_m[1], 2 * r, 1e-18);
  EXPECT_NEAR(f.roughness_sa_m, ((h - hm) + (nb - 1) * hm) / nb, 1e-15);
  EXPECT_NEAR(f.roughness_sq_m, std::sqrt(((h - hm) * (h - hm) + (nb - 1) * hm * hm) / nb), 1e-15);
  EXPECT_EQ(f.roughness_sq_m, f.layer_height_std_m);
  EXPECT_NEAR(f.effective_depth_m[1], v / 1e-8, 1e-18);
  EXPECT_EQ(f.particles_in_window, 1);
}

// Dust far above the layer counts as it is (it raises its bin's height and H); max_height_m drops it.
TEST(PackingEdge, DustAboveTheLayer) {
  Particles p = simple_cubic(2, 200 * um, 200 * um);
  const PackingOptions o = [] {
    PackingOptions q = window(200 * um, 200 * um, PackingOptions::Method::Exact);
    q.period_x_m = 200 * um;
    return q;
  }();
  const double r = 10 * um, zd = 2000 * um;
  p.add(50 * um, 50 * um, zd, r);
  const PackingField f = run(p, o);
  const double h_layer = 50 * um;
  EXPECT_NEAR(f.layer_height_m[0], zd + r, 1e-15);
  EXPECT_NEAR(f.mean_layer_height_m, (3 * h_layer + zd + r) / 4, 1e-15);
  const double v_bin = 2 * 16 * ball(12.5 * um);
  EXPECT_NEAR(f.solid_volume_m3[0], v_bin + ball(r), 1e-12 * v_bin);
  PackingOptions cut = o;
  cut.max_height_m = 500 * um;
  const PackingField g = run(p, cut);
  EXPECT_NEAR(g.mean_layer_height_m, h_layer, 1e-15);
  EXPECT_NEAR(g.packing_fraction_mean, kPi / 6.0, 1e-9);
  EXPECT_EQ(g.particles_in_window, 2 * 64);
  EXPECT_EQ(f.particles_in_window, 2 * 64 + 1);
}

void expect_invalid(const PackingOptions& o, const std::string& fragment) {
  Particles p;
  p.add(50 * um, 50 * um, 20 * um, 10 * um);
  try {
    run(p, o);
    ADD_FAILURE() << "no exception for: " << fragment;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

// ---------------------------------------------------------------------------------------------------------
// Bin-height readings (docs/physics.md section 8), each against its value worked out by hand.

double reading_h(const PackingField& f, BinHeight k) {
  return f.readings[static_cast<int>(k)].mean_layer_height_m;
}

TEST(BinHeights, SurfaceHeightsOfColumnTops) {
  // 4 x 4 column tops, row by row; sub-bins of 2 x 2 columns.
  const std::vector<double> top = {1, 0, 0, 0,  //
                                   0, 0, 0, 2,  //
                                   0, 0, 0, 0,  //
                                   3, 0, 0, 0};
  std::vector<double> scratch(4);
  const metrics::SurfaceHeights h = metrics::surface_heights(top, 4, 2, scratch);
  EXPECT_DOUBLE_EQ(h.max, 3.0);
  EXPECT_DOUBLE_EQ(h.surface_mean, 6.0 / 16.0);
  EXPECT_DOUBLE_EQ(h.subbin_mean, (1.0 + 2.0 + 3.0 + 0.0) / 4.0);
  // Three sub-bins on four columns: columns 0 | 1, 2 | 3 by their centres (0.375, 1.125, 1.875, 2.625 of 3).
  EXPECT_EQ(metrics::subbin_of_column(0, 4, 3), 0);
  EXPECT_EQ(metrics::subbin_of_column(1, 4, 3), 1);
  EXPECT_EQ(metrics::subbin_of_column(2, 4, 3), 1);
  EXPECT_EQ(metrics::subbin_of_column(3, 4, 3), 2);
  std::vector<double> scratch9(9);
  const metrics::SurfaceHeights h3 = metrics::surface_heights(top, 4, 3, scratch9);
  EXPECT_DOUBLE_EQ(h3.subbin_mean, (1.0 + 2.0 + 3.0) / 9.0);
  EXPECT_DOUBLE_EQ(metrics::sphere_top_at(0, 0, 1, 2, 0, 0), 3.0);
  EXPECT_DOUBLE_EQ(metrics::sphere_top_at(0, 0, 1, 5, 3, 0), 5.0);
  EXPECT_EQ(metrics::sphere_top_at(0, 0, 1, 5, 3, 4), -INFINITY);  // on the rim: not under it
}

// A single sphere of radius R on the substrate at the centre of one 100 um bin: max, sub-bin max and centre
// max are 2R (the sphere's top reaches every sub-bin at their common corner); the mean surface is the
// sphere's top surface averaged over the bin, (pi R^2 R + 2/3 pi R^3) / b^2, to the sampling of 0.5 um
// columns.
TEST(BinHeights, SingleSphere) {
  const double R = 20 * um, b = 100 * um;
  Particles p;
  p.add(50 * um, 50 * um, R, R);
  for (auto method : {PackingOptions::Method::Voxel, PackingOptions::Method::Exact}) {
    SCOPED_TRACE(method == PackingOptions::Method::Voxel ? "voxel" : "exact");
    PackingOptions o = window(b, b, method, 0.5 * um);
    const PackingField f = run(p, o);
    EXPECT_NEAR(reading_h(f, BinHeight::Max), 2 * R, 1e-12);
    EXPECT_NEAR(reading_h(f, BinHeight::SubbinMax), 2 * R, 1e-12);
    EXPECT_NEAR(reading_h(f, BinHeight::CentreMax), 2 * R, 1e-12);
    const double surface = (kPi * R * R * R + 2.0 / 3.0 * kPi * R * R * R) / (b * b);
    EXPECT_NEAR(reading_h(f, BinHeight::SurfaceMean), surface, 0.01 * surface);
    EXPECT_NEAR(f.subbin_size_m, 50 * um, 1e-18);
    // Only H changes with the reading: phi mean = solid volume per area / H.
    for (int k = 0; k < kBinHeightReadings; ++k)
      EXPECT_NEAR(f.readings[k].packing_fraction_mean * f.readings[k].mean_layer_height_m,
                  f.mean_effective_depth_m, 1e-12 * f.mean_effective_depth_m);
    // The selected reading drives the field: surface_mean gives its H and phi.
    o.bin_height = BinHeight::SurfaceMean;
    const PackingField g = run(p, o);
    EXPECT_EQ(g.mean_layer_height_m, reading_h(f, BinHeight::SurfaceMean));
    EXPECT_EQ(g.packing_fraction_mean,
              f.readings[static_cast<int>(BinHeight::SurfaceMean)].packing_fraction_mean);
    EXPECT_EQ(g.layer_height_m[0], g.reading_layer_height_m[static_cast<int>(BinHeight::SurfaceMean)][0]);
  }
}

// Simple-cubic slab, two layers of spheres of radius R = 12.5 um on a 25 um lattice: every bin's highest
// point, sub-bin highest and highest centred top are 4R, phi under them pi / 6; the mean surface is the top
// layer's caps over each 2R x 2R cell, pi R (3/4 + 1/6) (outside the discs the columns are empty down to the
// substrate). One more sphere, of radius r = 10 um, on top of an inner column of bin (0, 0) and of its
// sub-bin (0, 0) (centre 4R + r): that bin's max and centre max become 4R + 2r, so does that sub-bin's, and
// that cell's mean surface is (pi r^2 (4R + r) + 2/3 pi r^3 + 3R pi (R^2 - r^2) + 2/3 pi (R^2 - r^2)^(3/2)) /
// (2R)^2.
TEST(BinHeights, SimpleCubicSlabAndOneOnTop) {
  const double R = 12.5 * um, a = 2 * R, L = 200 * um, r = 10 * um;
  Particles p;
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 8; ++j)
      for (int i = 0; i < 8; ++i) p.add((i + 0.5) * a, (j + 0.5) * a, R + k * a, R);
  const double cell = kPi * R * (3.0 / 4.0 + 1.0 / 6.0);
  const double d2 = R * R - r * r;
  const double top_cell = (kPi * r * r * (4 * R + r) + 2.0 / 3.0 * kPi * r * r * r + 3 * R * kPi * d2 +
                           2.0 / 3.0 * kPi * d2 * std::sqrt(d2)) /
                          (a * a);
  for (auto method : {PackingOptions::Method::Voxel, PackingOptions::Method::Exact}) {
    SCOPED_TRACE(method == PackingOptions::Method::Voxel ? "voxel" : "exact");
    const PackingOptions o = window(L, L, method, 0.5 * um);
    const PackingField f = run(p, o);
    EXPECT_NEAR(reading_h(f, BinHeight::Max), 4 * R, 1e-12);
    EXPECT_NEAR(reading_h(f, BinHeight::SubbinMax), 4 * R, 1e-12);
    EXPECT_NEAR(reading_h(f, BinHeight::CentreMax), 4 * R, 1e-12);
    EXPECT_NEAR(reading_h(f, BinHeight::SurfaceMean), cell, 0.01 * cell);
    const double vtol = method == PackingOptions::Method::Exact ? 1e-9 : 0.005;
    EXPECT_NEAR(f.readings[static_cast<int>(BinHeight::Max)].packing_fraction_mean, kPi / 6, vtol);
    EXPECT_NEAR(f.readings[static_cast<int>(BinHeight::Max)].packing_fraction_std, 0.0, vtol);

    Particles q = p;
    q.add(1.5 * a, 1.5 * a, 4 * R + r, r);
    const PackingField g = run(q, o);
    const double h0 = 4 * R + 2 * r;  // bin (0, 0)'s max and centre max, and its sub-bin (0, 0)'s max
    EXPECT_NEAR(reading_h(g, BinHeight::Max), (h0 + 3 * 4 * R) / 4, 1e-12);
    EXPECT_NEAR(reading_h(g, BinHeight::CentreMax), (h0 + 3 * 4 * R) / 4, 1e-12);
    EXPECT_NEAR(reading_h(g, BinHeight::SubbinMax), ((h0 + 3 * 4 * R) / 4 + 3 * 4 * R) / 4, 1e-12);
    const double surface_g = ((15 * cell + top_cell) / 16 + 3 * cell) / 4;
    EXPECT_NEAR(reading_h(g, BinHeight::SurfaceMean), surface_g, 0.01 * surface_g);
    EXPECT_GT(reading_h(g, BinHeight::SurfaceMean), reading_h(f, BinHeight::SurfaceMean));
  }
}

// A sphere across the periodic edge in y: both bins of the window's column see its top (max and the two
// sub-bins at the edge: 2R in each bin's half), but only the bin holding its (wrapped) centre counts it for
// centre max.
TEST(BinHeights, SphereAcrossThePeriodicEdge) {
  const double R = 20 * um;
  for (const double yc : {0.0, -1 * um}) {
    Particles p;
    p.add(50 * um, yc, R, R);
    for (auto method : {PackingOptions::Method::Voxel, PackingOptions::Method::Exact}) {
      const PackingField f = run(p, window(100 * um, 200 * um, method));
      const auto& hmax = f.reading_layer_height_m[static_cast<int>(BinHeight::Max)];
      const auto& hcentre = f.reading_layer_height_m[static_cast<int>(BinHeight::CentreMax)];
      const auto& hsub = f.reading_layer_height_m[static_cast<int>(BinHeight::SubbinMax)];
      ASSERT_EQ(hmax.size(), 2u);
      EXPECT_NEAR(hmax[0], 2 * R, 0.02 * R);
      EXPECT_NEAR(hmax[1], 2 * R, 0.02 * R);
      EXPECT_NEAR(hsub[0], R, 0.02 * R);  // two of four sub-bins reach 2R
      EXPECT_NEAR(hsub[1], R, 0.02 * R);
      const std::size_t home = yc >= 0.0 ? 0 : 1;  // y = -1 um wraps to 199 um: bin (0, 1)
      EXPECT_NEAR(hcentre[home], 2 * R, 1e-12);
      EXPECT_EQ(hcentre[1 - home], 0.0);
      EXPECT_NEAR(reading_h(f, BinHeight::CentreMax), R, 1e-12);
    }
  }
}

// The least-squares line: worked by hand for four points, exact for points on a line, NaN where undefined.
TEST(LinearTrend, HandWorkedAndEdgeCases) {
  const std::vector<double> x = {0, 1, 2, 3}, y = {0, 1, 1, 3};
  const LinearTrend t = least_squares_line(x, y);
  EXPECT_NEAR(t.slope, 0.9, 1e-15);  // Sxy / Sxx = 4.5 / 5
  EXPECT_NEAR(t.intercept, -0.1, 1e-15);
  EXPECT_NEAR(t.slope_se, std::sqrt(0.07), 1e-15);  // residuals 0.1, 0.2, -0.7, 0.4: sqrt(0.7 / 2 / 5)
  const std::vector<double> on_line = {2.0, 1.5, 1.0, 0.5};
  const LinearTrend l = least_squares_line(x, on_line);
  EXPECT_NEAR(l.slope, -0.5, 1e-15);
  EXPECT_NEAR(l.slope_se, 0.0, 1e-15);
  const std::vector<double> two = {1, 2};
  EXPECT_TRUE(std::isnan(least_squares_line(two, two).slope_se));
  EXPECT_NEAR(least_squares_line(two, two).slope, 1.0, 1e-15);
  const std::vector<double> same_x = {1, 1, 1};
  EXPECT_TRUE(std::isnan(least_squares_line(same_x, std::vector<double>{1, 2, 3}).slope));
}

// A wedge: column ix holds ix + 1 simple-cubic layers of spheres that fill its bins edge to edge, so the
// powder laid per area rises by one layer's pi a / 6 per bin: the column trend is that slope, with no
// scatter.
TEST(LinearTrend, TheColumnsOfAWedgeRiseByOneLayerPerBin) {
  const double R = 12.5 * um, a = 2 * R, bin = 100 * um;
  Particles p;
  for (int col = 0; col < 4; ++col)
    for (int k = 0; k <= col; ++k)
      for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 4; ++i) p.add(col * bin + (i + 0.5) * a, (j + 0.5) * a, R + k * a, R);
  const PackingField f = run(p, window(4 * bin, bin, PackingOptions::Method::Exact));
  const double layer = kPi * a / 6.0;  // one layer's solid volume per area
  EXPECT_NEAR(f.column_effective_depth_trend.slope, layer / bin, 1e-9 * layer / bin);
  EXPECT_NEAR(f.column_effective_depth_trend.slope_se, 0.0, 1e-9 * layer / bin);
  EXPECT_GT(f.column_packing_fraction_trend.slope, 0.0);  // H is the window's mean, so phi rises too
  const LinearTrend direct = least_squares_line(f.column_x_centre_m, f.column_packing_fraction);
  EXPECT_EQ(f.column_packing_fraction_trend.slope, direct.slope);
}

TEST(PackingEdge, InvalidOptions) {
  const PackingOptions ok = window(300 * um, 200 * um, PackingOptions::Method::Voxel);
  PackingOptions o = ok;
  o.bin_size_m = 0;
  expect_invalid(o, "packing.bin_size: value 0 m is out of range (allowed: > 0 m, finite)");
  o = ok;
  o.bin_size_m = -1e-4;
  expect_invalid(o, "packing.bin_size: value -0.0001 m is out of range");
  o = ok;
  o.starved_min_length_m = -1e-4;
  expect_invalid(o, "packing.starved_min_length: value -0.0001 m is out of range (allowed: >= 0 m, finite)");
  o = ok;
  o.voxel_size_m = 200 * um;
  expect_invalid(o, "packing.voxel_size: voxel_size 0.0002 m is larger than bin_size 0.0001 m");
  o = ok;
  o.voxel_size_m = 3 * um;
  expect_invalid(o, "packing.voxel_size: bin_size 0.0001 m is not a whole number of voxels of 3e-06 m");
  o = ok;
  o.window_length_m = 250 * um;
  expect_invalid(o, "window_length_m is not an integer multiple of bin_size_m");
  o = ok;
  o.width_y_m = 150 * um;
  expect_invalid(o, "width_y_m is not an integer multiple of bin_size_m");
  o = ok;
  o.window_length_m = 0;
  expect_invalid(o, "window_length_m must be positive");
  o = ok;
  o.period_x_m = -1;
  expect_invalid(o, "period_x_m must be positive");
  o = ok;
  o.max_height_m = 0.0;
  expect_invalid(o, "max_height_m must be positive");
  o = ok;
  o.subbin_size_m = 30 * um;
  expect_invalid(o, "packing.subbin_size: bin_size 0.0001 m is not a whole number of sub-bins of 3e-05 m");
  o = ok;
  o.subbin_size_m = 25 * um;
  o.voxel_size_m = 10 * um;
  expect_invalid(o, "packing.subbin_size: subbin_size 2.5e-05 m is not a whole number of voxels of 1e-05 m");
  o = ok;
  o.subbin_size_m = 200 * um;
  expect_invalid(o, "packing.subbin_size: subbin_size 0.0002 m is larger than bin_size 0.0001 m");
  o = ok;
  o.subbin_size_m = 0.0;
  expect_invalid(o, "packing.subbin_size: value 0 m is out of range");
  // The exact method does not use voxels: a voxel size that would be invalid is ignored.
  o = ok;
  o.method = PackingOptions::Method::Exact;
  o.voxel_size_m = 3 * um;
  Particles p;
  EXPECT_NO_THROW(run(p, o));
  std::vector<double> one = {1e-5}, none;
  Device dev(1);
  EXPECT_THROW(evaluate_packing(dev, one, none, one, one, ok), InputError);
  std::vector<double> neg = {-1e-5};
  EXPECT_THROW(evaluate_packing(dev, one, one, one, neg, ok), InputError);
}

}  // namespace
}  // namespace spreadsim
