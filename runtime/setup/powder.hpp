// Powder generation: per-particle radii from a number-weighted lognormal in radius (physics.md section 7),
// the volume-weighted D10/D50/D90 of a sample or of the model distribution, the inverse fit (D's -> r_med,
// sigma), and the allocation of particles on a grid in the reservoir.
//
// Determinism: radii and positions are a function of (seed, inputs) alone, drawn sequentially from the
// project's own generator (kernels/random/rng.hpp, one normal per draw by inverse CDF). A radius is r_med *
// exp(sigma z), so beyond the caveats listed in rng.hpp, std::exp from libm enters too (glibc: identical on
// x86-64/aarch64; another libm may change a radius in its last bit). Radius i does not depend on the count
// (prefix-stable).
#pragma once
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "kernels/math/vec3.hpp"
#include "runtime/scene/scene_spec.hpp"

namespace spreadsim {

// Throws InputError for NaN/inf, r_med <= 0, sigma < 0, r_min <= 0, r_min > r_max, or (when
// resampling) a range [r_min, r_max] that holds less than 1e-9 of the distribution.
void validate_powder(const PowderSpec& spec);

// The spec with (radius_median_m, sigma_ln) replaced by the fit when spec.fit_d10_d50_d90_m is set
// (fit_d10_d50_d90_m is then reset); otherwise the spec unchanged. Validates.
PowderSpec resolve_powder(const PowderSpec& spec);

// count radii [m]: ln r ~ N(ln r_med, sigma), clamped to [r_min, r_max] (or redrawn when
// resample_out_of_range). Applies the D10/D50/D90 fit first when the spec asks for it (resolve_powder).
// count < 0 or an invalid spec -> InputError.
std::vector<double> generate_radii(std::uint64_t seed, std::int64_t count, const PowderSpec& spec);

// Volume-weighted D10/D50/D90 of a sample, as DIAMETERS [m]: D_q = 2 r_k for the smallest sorted radius r_k
// at which the cumulative volume (sum r^3) reaches q of the total. Empty, NaN or negative radii ->
// InputError.
std::array<double, 3> volume_weighted_d10_d50_d90(std::span<const double> radii);

// The same quantiles (diameters [m]) of the model distribution, analytically: for a lognormal the
// r^3-weighted partial moment is again a normal CDF, E[r^3; r <= x] = exp(3 mu + 9 sigma^2/2) Phi((ln x -
// mu)/sigma - 3 sigma), and the clamped model adds point masses r_min^3 P(r <= r_min) and r_max^3 P(r >=
// r_max); the quantile is then closed form through the inverse normal CDF (a quantile falling into a point
// mass returns that bound). resample_out_of_range: the truncated distribution (no point masses) instead.
std::array<double, 3> lognormal_volume_d10_d50_d90(double radius_median_m, double sigma_ln,
                                                   double radius_min_m, double radius_max_m,
                                                   bool resample_out_of_range = false);

struct LognormalFit {
  double radius_median_m = 0.0;
  double sigma_ln = 0.0;
  std::array<double, 3> d10_d50_d90_m{};  // the fitted model's quantiles
  double rms_relative_error = 0.0;        // sqrt(mean((D_model / D_target - 1)^2))
  int iterations = 0;
  bool converged = false;
};

// Least squares on the three relative residuals D_model/D_target - 1 of the clamped (or truncated) model's
// analytic volume-weighted quantiles, over (ln r_med, ln sigma), by Eigen's Levenberg-Marquardt
// (unsupported/Eigen/NonLinearOptimization, MINPACK's algorithm) with a central-difference Jacobian, started
// from the unbounded lognormal's closed form (sigma = ln(D90/D10)/(2 z_0.9), r_med = D50/2 exp(-3 sigma^2)).
// Targets must be positive, increasing, finite, and bounds valid (InputError otherwise). Three quantiles and
// two parameters: a residual is reported, not forced to 0.
LognormalFit fit_lognormal_to_d10_d50_d90(const std::array<double, 3>& d10_d50_d90_m, double radius_min_m,
                                          double radius_max_m, bool resample_out_of_range = false);

// Positions for the radii on a cubic grid of spacing h = (1 + clearance_fraction) * (largest diameter),
// filling the box [box_min, box_max] from the bottom layer up (grid centred in x and y). Which sites of the
// partly filled top layer are used and which particle goes to which site are shuffled by the seed; each
// particle is jittered uniformly per axis by up to h/2 - r_i - (h - d_max)/4, so every sphere stays inside
// its own grid cell with a margin: no two overlap and all lie inside the box (also across a periodic box
// face). Too few sites -> InputError naming the sites (nx x ny x nz) and the particles.
std::vector<Vec3> allocate_on_grid(std::uint64_t seed, std::span<const double> radii, Vec3 box_min,
                                   Vec3 box_max, double clearance_fraction = 0.05);

// Positions by random sequential addition: particle after particle (largest first), a uniform random
// centre in the box (x and z inset by the radius, so every sphere lies inside; y periodic over
// [box_min.y, box_max.y) when periodic_y, else inset too), redrawn until it overlaps none placed before (with
// a clearance of clearance_fraction x the radii sum). Dense enough (up to about 0.3 solid) that large counts
// fit in a short column, and a function of (seed, radii, box) alone. A particle that finds no free place in
// max_attempts draws -> InputError naming it and the volume fraction reached.
std::vector<Vec3> allocate_random_sequential(std::uint64_t seed, std::span<const double> radii, Vec3 box_min,
                                             Vec3 box_max, bool periodic_y, double clearance_fraction = 0.02,
                                             int max_attempts = 5000);

}  // namespace spreadsim
