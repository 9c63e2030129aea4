#include "runtime/setup/powder.hpp"

// GCC 12 reports a false -Wmaybe-uninitialized inside Eigen's AVX-512 reduction (predux of a dynamic
// matrix-vector product); silenced for Eigen's headers only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <Eigen/Core>
#include <unsupported/Eigen/NonLinearOptimization>
#include <unsupported/Eigen/NumericalDiff>
#pragma GCC diagnostic pop
#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <string>

#include "kernels/binning/cells.hpp"
#include "kernels/random/rng.hpp"
#include "runtime/errors.hpp"

namespace spreadsim {
namespace {

double normal_cdf(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }

[[noreturn]] void invalid(const std::string& what) { throw InputError("powder: " + what); }

// The largest radius; every radius must be finite and > 0.
double largest_radius(std::span<const double> radii, const char* who) {
  double r_max = 0.0;
  for (double r : radii) {
    if (!std::isfinite(r) || r <= 0.0) invalid(std::string(who) + ": radii must be finite and > 0");
    r_max = std::max(r_max, r);
  }
  return r_max;
}

void check_bounds(double radius_min_m, double radius_max_m) {
  if (!std::isfinite(radius_min_m) || !std::isfinite(radius_max_m)) invalid("radius bounds must be finite");
  if (radius_min_m <= 0.0) invalid("radius_min must be > 0, got " + std::to_string(radius_min_m));
  if (radius_min_m > radius_max_m)
    invalid("radius_min (" + std::to_string(radius_min_m) + ") > radius_max (" +
            std::to_string(radius_max_m) + ")");
}

void check_distribution(double radius_median_m, double sigma_ln) {
  if (!std::isfinite(radius_median_m) || radius_median_m <= 0.0)
    invalid("radius_median must be finite and > 0");
  if (!std::isfinite(sigma_ln) || sigma_ln < 0.0) invalid("sigma_ln must be finite and >= 0");
}

// Probability mass of [r_min, r_max] under the unclamped lognormal.
double in_range_probability(double mu, double sigma, double r_min, double r_max) {
  if (sigma == 0.0) return (std::exp(mu) >= r_min && std::exp(mu) <= r_max) ? 1.0 : 0.0;
  return normal_cdf((std::log(r_max) - mu) / sigma) - normal_cdf((std::log(r_min) - mu) / sigma);
}

}  // namespace

void validate_powder(const PowderSpec& spec) {
  check_distribution(spec.radius_median_m, spec.sigma_ln);
  check_bounds(spec.radius_min_m, spec.radius_max_m);
  if (spec.resample_out_of_range && in_range_probability(std::log(spec.radius_median_m), spec.sigma_ln,
                                                         spec.radius_min_m, spec.radius_max_m) < 1e-9)
    invalid("resampling: [radius_min, radius_max] holds almost none of the distribution");
  if (spec.fit_d10_d50_d90_m) {
    const auto& d = *spec.fit_d10_d50_d90_m;
    for (double v : d)
      if (!std::isfinite(v) || v <= 0.0) invalid("fit D10/D50/D90 must be finite and > 0");
    if (!(d[0] < d[1] && d[1] < d[2])) invalid("fit D10/D50/D90 must be strictly increasing");
  }
}

PowderSpec resolve_powder(const PowderSpec& spec) {
  validate_powder(spec);
  if (!spec.fit_d10_d50_d90_m) return spec;
  const LognormalFit fit = fit_lognormal_to_d10_d50_d90(*spec.fit_d10_d50_d90_m, spec.radius_min_m,
                                                        spec.radius_max_m, spec.resample_out_of_range);
  PowderSpec out = spec;
  out.radius_median_m = fit.radius_median_m;
  out.sigma_ln = fit.sigma_ln;
  out.fit_d10_d50_d90_m.reset();
  validate_powder(out);
  return out;
}

std::vector<double> generate_radii(std::uint64_t seed, std::int64_t count, const PowderSpec& spec_in) {
  if (count < 0) invalid("particle count must be >= 0, got " + std::to_string(count));
  const PowderSpec spec = resolve_powder(spec_in);
  std::vector<double> radii(static_cast<std::size_t>(count));
  Rng rng(seed, RngStream::PowderRadii);
  for (auto& r : radii) {
    double x = spec.radius_median_m * std::exp(spec.sigma_ln * rng.standard_normal());
    if (spec.resample_out_of_range) {
      // Terminates: validate_powder guarantees an in-range probability >= 1e-9.
      while (x < spec.radius_min_m || x > spec.radius_max_m)
        x = spec.radius_median_m * std::exp(spec.sigma_ln * rng.standard_normal());
    } else {
      x = std::clamp(x, spec.radius_min_m, spec.radius_max_m);
    }
    r = x;
  }
  return radii;
}

std::array<double, 3> volume_weighted_d10_d50_d90(std::span<const double> radii) {
  if (radii.empty()) invalid("volume_weighted_d10_d50_d90 of an empty sample");
  std::vector<double> sorted(radii.begin(), radii.end());
  for (double r : sorted)
    if (!std::isfinite(r) || r < 0.0) invalid("radii must be finite and >= 0");
  std::sort(sorted.begin(), sorted.end());
  std::vector<double> cumulative(sorted.size());
  double sum = 0.0;
  for (std::size_t i = 0; i < sorted.size(); ++i) {
    sum += sorted[i] * sorted[i] * sorted[i];
    cumulative[i] = sum;
  }
  if (sum <= 0.0) invalid("radii are all zero");
  std::array<double, 3> d{};
  const double q[3] = {0.1, 0.5, 0.9};
  for (int k = 0; k < 3; ++k) {
    const auto it = std::lower_bound(cumulative.begin(), cumulative.end(), q[k] * sum);
    const auto idx =
        std::min<std::size_t>(static_cast<std::size_t>(it - cumulative.begin()), sorted.size() - 1);
    d[k] = 2.0 * sorted[idx];
  }
  return d;
}

std::array<double, 3> lognormal_volume_d10_d50_d90(double radius_median_m, double sigma_ln,
                                                   double radius_min_m, double radius_max_m,
                                                   bool resample_out_of_range) {
  check_distribution(radius_median_m, sigma_ln);
  check_bounds(radius_min_m, radius_max_m);
  const double mu = std::log(radius_median_m);
  const double s = sigma_ln;
  if (s == 0.0 || radius_min_m == radius_max_m) {
    const double d = 2.0 * std::clamp(radius_median_m, radius_min_m, radius_max_m);
    return {d, d, d};
  }
  const double a = radius_min_m, b = radius_max_m;
  const double za = (std::log(a) - mu) / s, zb = (std::log(b) - mu) / s;
  // Work in units of r_med^3 (the moment factor exp(3 mu) cancels) to keep magnitudes O(1).
  const double m3 = std::exp(4.5 * s * s);
  const double phi_a3 = normal_cdf(za - 3.0 * s), phi_b3 = normal_cdf(zb - 3.0 * s);
  const double ra = a / radius_median_m, rb = b / radius_median_m;
  const double mass_a = resample_out_of_range ? 0.0 : ra * ra * ra * normal_cdf(za);
  const double mass_b = resample_out_of_range ? 0.0 : rb * rb * rb * (1.0 - normal_cdf(zb));
  const double continuous = m3 * (phi_b3 - phi_a3);
  const double total = mass_a + continuous + mass_b;
  if (!(total > 0.0)) invalid("the distribution has no volume in [radius_min, radius_max]");
  std::array<double, 3> d{};
  const double q[3] = {0.1, 0.5, 0.9};
  for (int k = 0; k < 3; ++k) {
    const double target = q[k] * total;
    double r;
    if (target <= mass_a) {
      r = a;
    } else if (target >= mass_a + continuous) {
      r = b;
    } else {
      const double p = (target - mass_a) / m3 + phi_a3;  // Phi(z_x - 3 s) = p
      r = std::clamp(std::exp(mu + s * (normal_quantile(p) + 3.0 * s)), a, b);
    }
    d[k] = 2.0 * r;
  }
  return d;
}

LognormalFit fit_lognormal_to_d10_d50_d90(const std::array<double, 3>& target, double radius_min_m,
                                          double radius_max_m, bool resample_out_of_range) {
  check_bounds(radius_min_m, radius_max_m);
  for (double v : target)
    if (!std::isfinite(v) || v <= 0.0) invalid("fit D10/D50/D90 must be finite and > 0");
  if (!(target[0] < target[1] && target[1] < target[2]))
    invalid("fit D10/D50/D90 must be strictly increasing");

  // Parameters p = (ln r_med, ln sigma): sigma stays positive without constraints. Eigen's
  // Levenberg-Marquardt (MINPACK's lmder) with a central-difference Jacobian (NumericalDiff).
  struct Residuals {
    using Scalar = double;
    using InputType = Eigen::VectorXd;  // LevenbergMarquardt works on dynamic vectors
    using ValueType = Eigen::VectorXd;
    using JacobianType = Eigen::MatrixXd;
    enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };
    const std::array<double, 3>* target;
    double radius_min_m, radius_max_m;
    bool resample_out_of_range;
    int inputs() const { return 2; }
    int values() const { return 3; }
    int operator()(const Eigen::VectorXd& p, Eigen::VectorXd& r) const {
      const auto d = lognormal_volume_d10_d50_d90(std::exp(p[0]), std::exp(p[1]), radius_min_m, radius_max_m,
                                                  resample_out_of_range);
      for (int k = 0; k < 3; ++k) r[k] = d[k] / (*target)[k] - 1.0;
      return 0;
    }
  };
  using CentralDiff = Eigen::NumericalDiff<Residuals, Eigen::Central>;
  // Difference steps of 1e-6 |p| (epsfcn = 1e-12): central differences are most accurate near eps^(1/3); the
  // default sqrt(eps) |p| leaves the Jacobian's rounding error at about 1e-8, and the minimum off by as much.
  CentralDiff functor(Residuals{&target, radius_min_m, radius_max_m, resample_out_of_range}, 1e-12);
  Eigen::LevenbergMarquardt<CentralDiff> lm(functor);
  lm.parameters.ftol = 1e-15;  // relative reductions: to rounding (a residual is reported, not forced to 0)
  lm.parameters.xtol = 1e-15;
  lm.parameters.maxfev = 2000;

  const double z90 = normal_quantile(0.9);
  const double sigma0 = std::max(std::log(target[2] / target[0]) / (2.0 * z90), 1e-3);
  Eigen::VectorXd p(2);
  p << std::log(0.5 * target[1]) - 3.0 * sigma0 * sigma0, std::log(sigma0);
  const Eigen::LevenbergMarquardtSpace::Status status = lm.minimize(p);
  LognormalFit fit;
  fit.iterations = static_cast<int>(lm.iter);
  // MINPACK's successful endings: the cost's reduction or the step below tolerance, the gradient orthogonal
  // to the residuals (a stationary point), or no further reduction possible at rounding (the *TooSmall
  // tolerance states); not the evaluation limit or an improper input.
  using Eigen::LevenbergMarquardtSpace::Status;
  fit.converged = status == Status::RelativeReductionTooSmall || status == Status::RelativeErrorTooSmall ||
                  status == Status::RelativeErrorAndReductionTooSmall || status == Status::CosinusTooSmall ||
                  status == Status::FtolTooSmall || status == Status::XtolTooSmall ||
                  status == Status::GtolTooSmall;
  Eigen::VectorXd r(3);
  functor(p, r);
  const double c = r.squaredNorm();
  fit.radius_median_m = std::exp(p[0]);
  fit.sigma_ln = std::exp(p[1]);
  fit.d10_d50_d90_m = lognormal_volume_d10_d50_d90(fit.radius_median_m, fit.sigma_ln, radius_min_m,
                                                   radius_max_m, resample_out_of_range);
  fit.rms_relative_error = std::sqrt(c / 3.0);
  return fit;
}

std::vector<Vec3> allocate_on_grid(std::uint64_t seed, std::span<const double> radii, Vec3 box_min,
                                   Vec3 box_max, double clearance_fraction) {
  if (!is_finite(box_min) || !is_finite(box_max)) invalid("allocate_on_grid: box corners must be finite");
  if (!(box_max.x > box_min.x && box_max.y > box_min.y && box_max.z > box_min.z))
    invalid("allocate_on_grid: box_max must exceed box_min on every axis");
  if (!std::isfinite(clearance_fraction) || clearance_fraction <= 0.0)
    invalid("allocate_on_grid: clearance_fraction must be > 0");
  if (radii.empty()) return {};
  const double r_max = largest_radius(radii, "allocate_on_grid");
  const double d_max = 2.0 * r_max;
  const double h = d_max * (1.0 + clearance_fraction);
  const double margin = 0.25 * (h - d_max);
  const Vec3 extent = box_max - box_min;
  auto sites_along = [h](double length) { return static_cast<std::int64_t>(std::floor(length / h)); };
  const std::int64_t nx = sites_along(extent.x), ny = sites_along(extent.y), nz = sites_along(extent.z);
  const double capacity = static_cast<double>(nx) * static_cast<double>(ny) * static_cast<double>(nz);
  const auto n = static_cast<std::int64_t>(radii.size());
  if (capacity < static_cast<double>(n)) {
    std::ostringstream msg;
    msg << "allocate_on_grid: " << n << " particles do not fit on the " << static_cast<std::int64_t>(capacity)
        << " grid sites (" << nx << " x " << ny << " x " << nz << ") of spacing " << h
        << " m (largest diameter " << d_max << " m) in the box of " << extent.x << " x " << extent.y << " x "
        << extent.z << " m";
    if (nx > 0 && ny > 0)
      msg << "; they need " << (n + nx * ny - 1) / (nx * ny) << " layers, i.e. a box height of at least "
          << static_cast<double>((n + nx * ny - 1) / (nx * ny)) * h << " m";
    throw InputError("powder: " + msg.str());
  }
  const std::int64_t per_layer = nx * ny;
  const std::int64_t full_layers = n / per_layer, top_count = n % per_layer;

  // Sites: the full layers in order, then a seeded random subset of the top layer.
  std::vector<std::int64_t> sites(static_cast<std::size_t>(n));
  std::iota(sites.begin(), sites.begin() + full_layers * per_layer, std::int64_t{0});
  Rng shuffle_rng(seed, RngStream::GridShuffle);
  if (top_count > 0) {
    std::vector<std::int64_t> top(static_cast<std::size_t>(per_layer));
    std::iota(top.begin(), top.end(), full_layers * per_layer);
    // Partial Fisher-Yates: the first top_count entries become a uniform random subset.
    for (std::int64_t i = 0; i < top_count; ++i) {
      const auto j =
          i + static_cast<std::int64_t>(shuffle_rng.uniform_index(static_cast<std::uint64_t>(per_layer - i)));
      std::swap(top[static_cast<std::size_t>(i)], top[static_cast<std::size_t>(j)]);
    }
    std::copy(top.begin(), top.begin() + top_count, sites.begin() + full_layers * per_layer);
  }
  // Random assignment of particles to sites (Fisher-Yates over the site list).
  for (std::int64_t i = n - 1; i > 0; --i) {
    const auto j = static_cast<std::int64_t>(shuffle_rng.uniform_index(static_cast<std::uint64_t>(i + 1)));
    std::swap(sites[static_cast<std::size_t>(i)], sites[static_cast<std::size_t>(j)]);
  }

  // Centre the grid in x and y; fill from the bottom in z.
  const Vec3 origin = {box_min.x + 0.5 * (extent.x - static_cast<double>(nx) * h) + 0.5 * h,
                       box_min.y + 0.5 * (extent.y - static_cast<double>(ny) * h) + 0.5 * h,
                       box_min.z + 0.5 * h};
  Rng jitter_rng(seed, RngStream::GridJitter);
  std::vector<Vec3> positions(radii.size());
  for (std::size_t i = 0; i < radii.size(); ++i) {
    const std::int64_t site = sites[i];
    const std::int64_t iz = site / per_layer, iy = (site % per_layer) / nx, ix = site % nx;
    const double amplitude = std::max(0.0, 0.5 * h - radii[i] - margin);
    const double jx = jitter_rng.uniform(-amplitude, amplitude);
    const double jy = jitter_rng.uniform(-amplitude, amplitude);
    const double jz = jitter_rng.uniform(-amplitude, amplitude);
    positions[i] = {origin.x + static_cast<double>(ix) * h + jx, origin.y + static_cast<double>(iy) * h + jy,
                    origin.z + static_cast<double>(iz) * h + jz};
  }
  return positions;
}

namespace {

// The random fill jammed: particle i (of n) found no free place at the solid fraction reached.
[[noreturn]] void fail_no_free_place(std::size_t i, std::size_t n, double r, int max_attempts,
                                     double solid_fraction) {
  std::ostringstream msg;
  msg << "powder: the random fill found no free place for particle " << i << " of " << n << " (radius " << r
      << " m) after " << max_attempts << " attempts, at a solid fraction of " << solid_fraction
      << " of the fill box; lower stages.fill_volume_fraction or enlarge the reservoir";
  throw InputError(msg.str());
}

}  // namespace

std::vector<Vec3> allocate_random_sequential(std::uint64_t seed, std::span<const double> radii, Vec3 box_min,
                                             Vec3 box_max, bool periodic_y, double clearance_fraction,
                                             int max_attempts) {
  if (!is_finite(box_min) || !is_finite(box_max))
    invalid("allocate_random_sequential: box corners must be finite");
  if (!(clearance_fraction >= 0.0) || max_attempts < 1)
    invalid("allocate_random_sequential: clearance must be >= 0 and attempts >= 1");
  if (radii.empty()) return {};
  const double r_max = largest_radius(radii, "allocate_random_sequential");
  const Vec3 extent = box_max - box_min;
  const double y_inset = periodic_y ? 0.0 : r_max;
  if (!(extent.x > 2.0 * r_max && extent.y > 2.0 * y_inset && extent.z > 2.0 * r_max))
    invalid("allocate_random_sequential: the box is smaller than the largest particle");
  // A uniform grid of cells at least one largest diameter (with clearance) wide: a sphere's overlaps lie in
  // its own and the 26 neighbouring cells.
  const double cell = 2.0 * r_max * (1.0 + clearance_fraction);
  const auto cells_along = [&](double len) {
    return std::max<std::int64_t>(1, static_cast<std::int64_t>(len / cell));
  };
  const std::int64_t nx = cells_along(extent.x), ny = cells_along(extent.y), nz = cells_along(extent.z);
  const Vec3 h{extent.x / static_cast<double>(nx), extent.y / static_cast<double>(ny),
               extent.z / static_cast<double>(nz)};
  std::vector<std::vector<std::uint32_t>> grid(static_cast<std::size_t>(nx * ny * nz));
  const auto cell_of = [&](double v, double lo, double w, std::int64_t n) {
    return std::clamp<std::int64_t>(static_cast<std::int64_t>((v - lo) / w), 0, n - 1);
  };
  Rng rng(seed, RngStream::RandomFill);
  std::vector<Vec3> at(radii.size());
  double placed_volume = 0.0;
  // Largest first: the small particles fill the gaps the large ones leave (random sequential addition of a
  // wide size distribution jams early in the other order).
  std::vector<std::size_t> order(radii.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return radii[a] > radii[b]; });
  for (std::size_t i : order) {
    const double r = radii[i];
    bool placed = false;
    for (int attempt = 0; attempt < max_attempts && !placed; ++attempt) {
      const Vec3 c{rng.uniform(box_min.x + r, box_max.x - r),
                   periodic_y ? rng.uniform(box_min.y, box_max.y) : rng.uniform(box_min.y + r, box_max.y - r),
                   rng.uniform(box_min.z + r, box_max.z - r)};
      const std::int64_t cx = cell_of(c.x, box_min.x, h.x, nx), cy = cell_of(c.y, box_min.y, h.y, ny),
                         cz = cell_of(c.z, box_min.z, h.z, nz);
      bool clear = true;
      for (std::int64_t dz = -1; dz <= 1 && clear; ++dz)
        for (std::int64_t dy = -1; dy <= 1 && clear; ++dy)
          for (std::int64_t dx = -1; dx <= 1 && clear; ++dx) {
            const std::int64_t qx = cx + dx, qz = cz + dz;
            std::int64_t qy = cy + dy;
            if (qx < 0 || qx >= nx || qz < 0 || qz >= nz) continue;
            if (qy < 0 || qy >= ny) {
              if (!periodic_y) continue;
              qy = (qy + ny) % ny;  // with fewer than 3 rows a row is visited twice: harmless for a test
            }
            for (std::uint32_t j : grid[static_cast<std::size_t>((qz * ny + qy) * nx + qx)]) {
              Vec3 d = at[j] - c;
              // both centres lie in [box_min, box_max], so |d.y| <= extent.y: the wrapped minimum image
              // gives d - L round(d / L) up to the sign at |d.y| = L / 2 exactly, and norm2 the same bits
              if (periodic_y) d.y = min_image_wrapped(d.y, extent.y);
              const double reach = (r + radii[j]) * (1.0 + clearance_fraction);
              if (norm2(d) < reach * reach) {
                clear = false;
                break;
              }
            }
          }
      if (clear) {
        at[i] = c;
        grid[static_cast<std::size_t>((cz * ny + cy) * nx + cx)].push_back(static_cast<std::uint32_t>(i));
        placed_volume += 4.0 / 3.0 * std::numbers::pi * r * r * r;
        placed = true;
      }
    }
    if (!placed)
      fail_no_free_place(i, radii.size(), r, max_attempts, placed_volume / (extent.x * extent.y * extent.z));
  }
  return at;
}

}  // namespace spreadsim
