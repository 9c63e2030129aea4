// Powder generator and the deterministic RNG: closed forms (normal CDF), the study's D10/D50/D90, the inverse
// fit, determinism, and the grid allocation's no-overlap guarantee (checked against brute force).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "kernels/random/rng.hpp"
#include "runtime/errors.hpp"
#include "runtime/setup/powder.hpp"

using namespace spreadsim;

namespace {
PowderSpec study_powder() { return PowderSpec{}; }  // the defaults are the study's powder
double phi(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }
}  // namespace

TEST(Rng, KnownSplitmix64Values) {
  // Reference outputs of splitmix64 seeded with 0 (Vigna's reference implementation).
  std::uint64_t s = 0;
  EXPECT_EQ(splitmix64_next(s), 0xE220A8397B1DCDAFull);
  EXPECT_EQ(splitmix64_next(s), 0x6E789E6AA1B965F4ull);
  EXPECT_EQ(splitmix64_next(s), 0x06C45D188009454Full);
}

TEST(Rng, CopyIsACheckpointAndStreamsDiffer) {
  Rng a(42, RngStream::PowderRadii);
  for (int i = 0; i < 10; ++i) a.next_u64();
  Rng b = a;  // checkpoint
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.next_u64(), b.next_u64());
  Rng c(42, RngStream::GridShuffle), d(42, RngStream::PowderRadii);
  EXPECT_NE(c.next_u64(), d.next_u64());
}

TEST(Rng, UniformMomentsAndRange) {
  Rng rng(7);
  const int n = 200000;
  double sum = 0.0, sum2 = 0.0;
  for (int i = 0; i < n; ++i) {
    const double u = rng.uniform01();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
    sum2 += u * u;
  }
  // Mean 1/2, variance 1/12; 5 standard errors.
  EXPECT_NEAR(sum / n, 0.5, 5.0 * std::sqrt(1.0 / 12.0 / n));
  EXPECT_NEAR(sum2 / n - (sum / n) * (sum / n), 1.0 / 12.0, 5e-3 / 12.0 * 10);
  for (int i = 0; i < 1000; ++i) {
    const auto k = rng.uniform_index(7);
    ASSERT_LT(k, 7u);
  }
}

TEST(Rng, NormalQuantileInvertsTheCdf) {
  // Phi(ndtri(p)) = p against the libm erfc, across the centre and both tails (AS241 is ~1e-16 accurate).
  for (double p : {1e-300, 1e-20, 1e-8, 1e-3, 0.02, 0.074, 0.076, 0.2, 0.5, 0.7, 0.93, 0.999, 1.0 - 1e-12}) {
    const double z = normal_quantile(p);
    // Compare the smaller tail, where the probability is known to full relative precision.
    const double tail = p < 0.5 ? phi(z) : phi(-z);
    EXPECT_NEAR(tail / (p < 0.5 ? p : 1.0 - p), 1.0, 1e-12) << "p = " << p;
  }
  EXPECT_EQ(normal_quantile(0.5), 0.0);
  EXPECT_NEAR(normal_quantile(0.975), 1.959963984540054, 1e-15);
  EXPECT_EQ(normal_quantile(0.0), -std::numeric_limits<double>::infinity());
  EXPECT_EQ(normal_quantile(1.0), std::numeric_limits<double>::infinity());
}

TEST(Rng, NormalMoments) {
  Rng rng(123);
  const int n = 200000;
  double m1 = 0, m2 = 0, m4 = 0;
  int below = 0;
  for (int i = 0; i < n; ++i) {
    const double z = rng.standard_normal();
    m1 += z;
    m2 += z * z;
    m4 += z * z * z * z;
    below += z < -1.0;
  }
  m1 /= n;
  m2 /= n;
  m4 /= n;
  EXPECT_NEAR(m1, 0.0, 5.0 / std::sqrt(n));
  EXPECT_NEAR(m2, 1.0, 5.0 * std::sqrt(2.0 / n));
  EXPECT_NEAR(m4, 3.0, 5.0 * std::sqrt(96.0 / n));
  const double p = phi(-1.0);
  EXPECT_NEAR(static_cast<double>(below) / n, p, 5.0 * std::sqrt(p * (1 - p) / n));
}

TEST(Powder, AnalyticQuantilesOfTheStudyPowder) {
  // physics.md section 7: the clamped model reproduces volume-weighted D10/D50/D90 = 23.3/31.4/41.9 um.
  const PowderSpec s = study_powder();
  const auto d = lognormal_volume_d10_d50_d90(s.radius_median_m, s.sigma_ln, s.radius_min_m, s.radius_max_m);
  EXPECT_NEAR(d[0] * 1e6, 23.3, 0.05);
  EXPECT_NEAR(d[1] * 1e6, 31.4, 0.05);
  EXPECT_NEAR(d[2] * 1e6, 41.9, 0.05);
}

TEST(Powder, UnboundedLimitIsTheVolumeLognormal) {
  // Without effective bounds the r^3-weighted distribution is lognormal with mu + 3 sigma^2: closed form.
  const double rmed = 10e-6, s = 0.3;
  const auto d = lognormal_volume_d10_d50_d90(rmed, s, 1e-9, 1.0);
  const double mu_v = std::log(rmed) + 3.0 * s * s;
  EXPECT_NEAR(d[0] / (2.0 * std::exp(mu_v - 1.2815515655446004 * s)), 1.0, 1e-12);
  EXPECT_NEAR(d[1] / (2.0 * std::exp(mu_v)), 1.0, 1e-12);
  EXPECT_NEAR(d[2] / (2.0 * std::exp(mu_v + 1.2815515655446004 * s)), 1.0, 1e-12);
}

TEST(Powder, SampleReproducesStudyQuantilesWithinOnePercent) {
  const auto radii = generate_radii(2024, 100000, study_powder());
  ASSERT_EQ(radii.size(), 100000u);
  const auto d = volume_weighted_d10_d50_d90(radii);
  EXPECT_NEAR(d[0] / 23.3e-6, 1.0, 0.01) << d[0];
  EXPECT_NEAR(d[1] / 31.4e-6, 1.0, 0.01) << d[1];
  EXPECT_NEAR(d[2] / 41.9e-6, 1.0, 0.01) << d[2];
  // About 10% sit at the lower bound: P(z < ln(r_min/r_med)/sigma) = Phi(-1.2816) = 0.1000.
  const auto at_min = std::count(radii.begin(), radii.end(), study_powder().radius_min_m);
  EXPECT_NEAR(static_cast<double>(at_min) / 1e5, phi(std::log(10.1117 / 13.4968) / 0.2253), 0.005);
  for (double r : radii) {
    ASSERT_GE(r, study_powder().radius_min_m);
    ASSERT_LE(r, study_powder().radius_max_m);
  }
}

TEST(Powder, ResamplingStaysInRangeWithNoPointMass) {
  PowderSpec s = study_powder();
  s.resample_out_of_range = true;
  const auto radii = generate_radii(5, 20000, s);
  EXPECT_EQ(std::count(radii.begin(), radii.end(), s.radius_min_m), 0);
  for (double r : radii) {
    ASSERT_GE(r, s.radius_min_m);
    ASSERT_LE(r, s.radius_max_m);
  }
  const auto d = volume_weighted_d10_d50_d90(radii);
  const auto model =
      lognormal_volume_d10_d50_d90(s.radius_median_m, s.sigma_ln, s.radius_min_m, s.radius_max_m, true);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(d[k] / model[k], 1.0, 0.02);
}

TEST(Powder, Determinism) {
  const auto a = generate_radii(99, 5000, study_powder());
  const auto b = generate_radii(99, 5000, study_powder());
  const auto c = generate_radii(100, 5000, study_powder());
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  // Prefix-stable: the first radii do not depend on the count.
  const auto prefix = generate_radii(99, 100, study_powder());
  EXPECT_TRUE(std::equal(prefix.begin(), prefix.end(), a.begin()));
  EXPECT_TRUE(generate_radii(1, 0, study_powder()).empty());
}

TEST(Powder, FitRecoversParametersFromItsOwnQuantiles) {
  for (auto [rmed, sigma] : {std::pair{13.4968e-6, 0.2253}, std::pair{8e-6, 0.4}, std::pair{20e-6, 0.1}}) {
    const double rmin = 10.1117e-6, rmax = 44e-6;
    const auto d = lognormal_volume_d10_d50_d90(rmed, sigma, rmin, rmax);
    const auto fit = fit_lognormal_to_d10_d50_d90(d, rmin, rmax);
    EXPECT_TRUE(fit.converged);
    EXPECT_NEAR(fit.radius_median_m / rmed, 1.0, 1e-6) << rmed;
    EXPECT_NEAR(fit.sigma_ln / sigma, 1.0, 1e-6) << sigma;
    EXPECT_LT(fit.rms_relative_error, 1e-9);
  }
}

TEST(Powder, FitOfTheUnboundedLognormalIsItsClosedForm) {
  // Without effective bounds the volume-weighted quantiles are D_q = 2 r_med exp(3 sigma^2 + z_q sigma): the
  // fit must return sigma = ln(D90/D10) / (2 z_0.9) and r_med = D50/2 exp(-3 sigma^2), to rounding.
  const double z90 = 1.2815515655446004;
  for (auto [rmed, sigma] : {std::pair{13.4968e-6, 0.2253}, std::pair{3e-6, 0.6}, std::pair{40e-6, 0.05}}) {
    const std::array<double, 3> d = {2.0 * rmed * std::exp(3.0 * sigma * sigma - z90 * sigma),
                                     2.0 * rmed * std::exp(3.0 * sigma * sigma),
                                     2.0 * rmed * std::exp(3.0 * sigma * sigma + z90 * sigma)};
    const auto fit = fit_lognormal_to_d10_d50_d90(d, 1e-12, 1.0);
    EXPECT_TRUE(fit.converged);
    const double sigma_closed = std::log(d[2] / d[0]) / (2.0 * z90);
    const double rmed_closed = 0.5 * d[1] * std::exp(-3.0 * sigma_closed * sigma_closed);
    EXPECT_NEAR(fit.sigma_ln / sigma_closed, 1.0, 1e-12) << sigma;
    EXPECT_NEAR(fit.radius_median_m / rmed_closed, 1.0, 1e-12) << rmed;
    EXPECT_NEAR(fit.sigma_ln / sigma, 1.0, 1e-12) << sigma;
    EXPECT_NEAR(fit.radius_median_m / rmed, 1.0, 1e-12) << rmed;
    EXPECT_LT(fit.rms_relative_error, 1e-14);
  }
}

TEST(Powder, FitWithoutAnExactSolutionIsALeastSquaresMinimum) {
  // The study's stated quantiles have no exact solution in the clamped model: the fit must be a stationary
  // point of the cost sum (D_model / D_target - 1)^2 over (ln r_med, ln sigma) and lower than every point
  // around it.
  const std::array<double, 3> t = {23.4e-6, 31.5e-6, 43.4e-6};
  const double rmin = 10.1117e-6, rmax = 44e-6;
  const auto cost = [&](double ln_rmed, double ln_sigma) {
    const auto d = lognormal_volume_d10_d50_d90(std::exp(ln_rmed), std::exp(ln_sigma), rmin, rmax);
    double c = 0.0;
    for (int k = 0; k < 3; ++k) c += (d[k] / t[k] - 1.0) * (d[k] / t[k] - 1.0);
    return c;
  };
  const auto fit = fit_lognormal_to_d10_d50_d90(t, rmin, rmax);
  ASSERT_TRUE(fit.converged);
  const double p0 = std::log(fit.radius_median_m), p1 = std::log(fit.sigma_ln), c0 = cost(p0, p1);
  EXPECT_NEAR(std::sqrt(c0 / 3.0), fit.rms_relative_error, 1e-15);
  EXPECT_GT(c0, 1e-8);  // really no exact solution
  const double h = 1e-5;
  const double g0 = (cost(p0 + h, p1) - cost(p0 - h, p1)) / (2.0 * h);
  const double g1 = (cost(p0, p1 + h) - cost(p0, p1 - h)) / (2.0 * h);
  EXPECT_LT(std::hypot(g0, g1), 1e-9) << g0 << " " << g1;
  for (double d0 : {-1e-3, 0.0, 1e-3})
    for (double d1 : {-1e-3, 0.0, 1e-3})
      if (d0 != 0.0 || d1 != 0.0) {
        EXPECT_GT(cost(p0 + d0, p1 + d1), c0) << d0 << " " << d1;
      }
}

TEST(Powder, FitToStatedStudyQuantilesIsClose) {
  // The study states 23.4/31.5/43.4 um (cut-off 88 um): no exact solution, but a close least-squares fit.
  const auto fit = fit_lognormal_to_d10_d50_d90({23.4e-6, 31.5e-6, 43.4e-6}, 10.1117e-6, 44e-6);
  EXPECT_TRUE(fit.converged);
  EXPECT_LT(fit.rms_relative_error, 0.02);
  PowderSpec s = study_powder();
  s.fit_d10_d50_d90_m = std::array<double, 3>{23.4e-6, 31.5e-6, 43.4e-6};
  const PowderSpec resolved = resolve_powder(s);
  EXPECT_DOUBLE_EQ(resolved.radius_median_m, fit.radius_median_m);
  EXPECT_FALSE(resolved.fit_d10_d50_d90_m.has_value());
}

TEST(Powder, InvalidInputThrows) {
  const PowderSpec good = study_powder();
  EXPECT_THROW(generate_radii(1, -1, good), InputError);
  PowderSpec s = good;
  s.radius_min_m = 50e-6;
  EXPECT_THROW(generate_radii(1, 10, s), InputError);
  s = good;
  s.sigma_ln = -0.1;
  EXPECT_THROW(generate_radii(1, 10, s), InputError);
  s = good;
  s.radius_median_m = std::nan("");
  EXPECT_THROW(generate_radii(1, 10, s), InputError);
  s = good;
  s.fit_d10_d50_d90_m = std::array<double, 3>{30e-6, 20e-6, 40e-6};
  EXPECT_THROW(generate_radii(1, 10, s), InputError);
  s = good;
  s.resample_out_of_range = true;
  s.radius_min_m = 1e-3;
  s.radius_max_m = 2e-3;
  EXPECT_THROW(generate_radii(1, 10, s), InputError);
  EXPECT_THROW(fit_lognormal_to_d10_d50_d90({std::nan(""), 2e-6, 3e-6}, 1e-7, 1e-5), InputError);
}

TEST(Powder, GridAllocationInsideAndNonOverlapping) {
  const auto radii = generate_radii(11, 3000, study_powder());
  const Vec3 lo{-3e-3, 0.0, -2e-3}, hi{0.0, 1e-3, 3e-3};
  const auto pos = allocate_on_grid(11, radii, lo, hi);
  ASSERT_EQ(pos.size(), radii.size());
  for (std::size_t i = 0; i < pos.size(); ++i) {
    const double r = radii[i];
    ASSERT_GE(pos[i].x - r, lo.x);
    ASSERT_LE(pos[i].x + r, hi.x);
    ASSERT_GE(pos[i].y - r, lo.y);
    ASSERT_LE(pos[i].y + r, hi.y);
    ASSERT_GE(pos[i].z - r, lo.z);
    ASSERT_LE(pos[i].z + r, hi.z);
  }
  // Brute force over all pairs, including the periodic image in y.
  const double width_y = hi.y - lo.y;
  double min_gap = 1.0, z_top = lo.z;
  for (std::size_t i = 0; i < pos.size(); ++i) {
    z_top = std::max(z_top, pos[i].z + radii[i]);
    for (std::size_t j = i + 1; j < pos.size(); ++j) {
      Vec3 d = pos[i] - pos[j];
      d.y -= width_y * std::round(d.y / width_y);
      min_gap = std::min(min_gap, norm(d) - radii[i] - radii[j]);
    }
  }
  EXPECT_GT(min_gap, 0.0);
  // Filled from the bottom: 3000 particles need only the lower part of the 5 mm tall box.
  EXPECT_LT(z_top, lo.z + 0.5 * (hi.z - lo.z));
  // Deterministic for a seed, different for another.
  const auto again = allocate_on_grid(11, radii, lo, hi);
  const auto other = allocate_on_grid(12, radii, lo, hi);
  EXPECT_EQ(again[17].x, pos[17].x);
  EXPECT_NE(other[17].x, pos[17].x);
}

TEST(Powder, GridAllocationReportsWhenTooSmall) {
  // Spacing 1.05 x 40 um = 42 um: a 0.2 mm cube holds 4 x 4 x 4 = 64 sites, fewer than 1000 particles.
  const std::vector<double> radii(1000, 20e-6);
  try {
    allocate_on_grid(1, radii, {0, 0, 0}, {0.2e-3, 0.2e-3, 0.2e-3});
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("1000 particles"), std::string::npos) << msg;
    EXPECT_NE(msg.find("64 grid sites"), std::string::npos) << msg;
  }
  EXPECT_THROW(allocate_on_grid(1, radii, {0, 0, 0}, {0, 1, 1}), InputError);
}
