// The loops' branch-free history spring (kernels/laws/history_spring.hpp) against its reference form: bitwise
// the same force, spring and stick flag in every regime (fresh, tiny and rotated springs; stick and slip;
// a zero Coulomb bound), so the change is one of speed only.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "kernels/laws/history_spring.hpp"

using namespace spreadsim;

namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool same_bits(Vec3 a, Vec3 b) { return same_bits(a.x, b.x) && same_bits(a.y, b.y) && same_bits(a.z, b.z); }

Vec3 random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  const Vec3 v{g(rng), g(rng), g(rng)};
  return (1.0 / norm(v)) * v;
}

}  // namespace

TEST(BranchFreeSpring, BitwiseEqualToTheReferenceInEveryRegime) {
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> pick(0, 5);
  int stick = 0, slip = 0, fresh = 0, tiny = 0;
  for (int trial = 0; trial < 200000; ++trial) {
    const Vec3 n = random_unit(rng);
    SpringHistory h;
    switch (pick(rng)) {
      case 0:  // a fresh contact
        break;
      case 1:  // a spring too short to rescale (|s|^2 < 1e-28)
        h.spring = 1e-15 * random_unit(rng);
        break;
      case 2:  // a spring lying in the tangent plane already
        h.spring = 1e-7 * (random_unit(rng) - dot(random_unit(rng), n) * n);
        break;
      default:  // a general spring of 0.1 nm to 1 um
        h.spring = std::pow(10.0, -10.0 + 4.0 * (0.5 + 0.5 * u(rng))) * random_unit(rng);
    }
    h.stuck = u(rng) > -0.4;
    const Vec3 v{1e-3 * u(rng), 1e-3 * u(rng), 1e-3 * u(rng)};
    const double dt = 1.2e-6, k = 0.3 * (1.5 + u(rng)), d = 1e-7 * (1.5 + u(rng));
    // Coulomb bounds from zero to far above the trial force: both branches, often.
    const double limit = pick(rng) == 0 ? 0.0 : std::pow(10.0, -11.0 + 5.0 * (0.5 + 0.5 * u(rng)));
    SpringHistory a = h, b = h;
    const Vec3 f_ref = history_spring_force(a, n, v, dt, k, d, limit);
    double stuck = b.stuck ? 1.0 : 0.0;
    const Vec3 f = history_spring_force_lane(b.spring, stuck, n, v, dt, k, d, limit);
    b.stuck = stuck != 0.0;
    ASSERT_TRUE(same_bits(f_ref, f)) << "trial " << trial;
    ASSERT_TRUE(same_bits(a.spring, b.spring)) << "trial " << trial;
    ASSERT_EQ(a.stuck, b.stuck) << "trial " << trial;
    (a.stuck ? stick : slip) += 1;
    fresh += norm2(h.spring) == 0.0;
    tiny += norm2(h.spring) > 0.0 && norm2(h.spring) < 1e-28;
  }
  // Every regime was visited many times.
  EXPECT_GT(stick, 10000);
  EXPECT_GT(slip, 10000);
  EXPECT_GT(fresh, 10000);
  EXPECT_GT(tiny, 10000);
}

TEST(BranchFreeSpring, NonFiniteInputsGiveTheReferenceBits) {
  // A NaN velocity (a blow-up the guards report afterwards) must not turn into a different NaN pattern or a
  // finite value in one form and not the other.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Vec3 n{0.0, 0.0, 1.0};
  for (const Vec3 v : {Vec3{nan, 0.0, 0.0}, Vec3{0.0, INFINITY, 0.0}, Vec3{1e-3, 0.0, 0.0}})
    for (const double limit : {0.0, 1e-9, nan}) {
      SpringHistory a{{1e-8, 0.0, 2e-9}, true}, b = a;
      const Vec3 f_ref = history_spring_force(a, n, v, 1e-6, 0.34, 1e-7, limit);
      double stuck = 1.0;
      const Vec3 f = history_spring_force_lane(b.spring, stuck, n, v, 1e-6, 0.34, 1e-7, limit);
      b.stuck = stuck != 0.0;
      EXPECT_EQ(std::isnan(f_ref.x), std::isnan(f.x));
      EXPECT_EQ(std::isnan(a.spring.x), std::isnan(b.spring.x));
      EXPECT_EQ(a.stuck, b.stuck);
      if (!std::isnan(f_ref.x)) {
        EXPECT_TRUE(same_bits(f_ref, f));
      }
    }
}
