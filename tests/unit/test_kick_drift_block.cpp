// kick_drift_block (kernels/integrate/kick_drift_block.hpp), the vectorised first half-kick and drift,
// against the scalar functions it stands for (half_kick, drift, wrap_periodic, PeriodicBox::min_image,
// SystemModel::outside), bit for bit. This file is compiled with -fno-trapping-math like the runtime's drift
// (CMakeLists.txt), so the kernel here is the vectorised loop the runtime runs.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "kernels/binning/cells.hpp"
#include "kernels/integrate/kick_drift_block.hpp"
#include "kernels/integrate/verlet.hpp"
#include "kernels/random/rng.hpp"
#include "runtime/engine/system.hpp"

namespace spreadsim {
namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool same_bits(Vec3 a, Vec3 b) { return same_bits(a.x, b.x) && same_bits(a.y, b.y) && same_bits(a.z, b.z); }

struct Particles {
  std::vector<Vec3> x, v, w, f, t, x0;
  std::vector<double> inv_m, inv_i, skin2;
};

// Particles in a 2 x 1 x 1 mm box, some beyond its faces by up to 1.5 periods (the wrap's both branches and
// its multiples), some past the bed's end and low (removed), speeds up to 0.3 m/s.
Particles random_particles(std::size_t n, std::uint64_t seed) {
  Rng rng(seed);
  Particles p;
  for (std::size_t i = 0; i < n; ++i) {
    Vec3 x{rng.uniform(-1e-3, 1e-3), rng.uniform(0.0, 1e-3), rng.uniform(0.0, 1e-3)};
    if (i % 7 == 0) x.y += rng.uniform(-1.5e-3, 1.5e-3);
    if (i % 11 == 0) x.x += rng.uniform(-3e-3, 3e-3);
    p.x.push_back(x);
    p.v.push_back({rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3)});
    p.w.push_back({rng.uniform(-3e4, 3e4), rng.uniform(-3e4, 3e4), rng.uniform(-3e4, 3e4)});
    p.f.push_back({rng.uniform(-1e-6, 1e-6), rng.uniform(-1e-6, 1e-6), rng.uniform(-1e-6, 1e-6)});
    p.t.push_back({rng.uniform(-1e-11, 1e-11), rng.uniform(-1e-11, 1e-11), rng.uniform(-1e-11, 1e-11)});
    p.x0.push_back({x.x + rng.uniform(-5e-6, 5e-6), rng.uniform(0.0, 1e-3), x.z + rng.uniform(-5e-6, 5e-6)});
    p.inv_m.push_back(1.0 / rng.uniform(1e-11, 1e-9));
    p.inv_i.push_back(1.0 / rng.uniform(1e-21, 1e-19));
    p.skin2.push_back(std::pow(rng.uniform(2e-6, 8e-6), 2));
  }
  return p;
}

struct Reference {
  std::vector<Vec3> x, v, w;
  std::vector<double> measure;
  bool non_finite = false, too_fast = false, left = false;
};

// The drift as the step wrote it before the block kernel: per particle, with the scalar functions (kicks:
// 2 for a step whose last second half-kick was deferred).
Reference reference(const Particles& p, const KickDriftConstants& c, const SystemModel& model,
                    int kicks = 1) {
  Reference r;
  for (std::size_t i = 0; i < p.x.size(); ++i) {
    Vec3 x = p.x[i], v = p.v[i], w = p.w[i];
    for (int k = 0; k < kicks; ++k)
      half_kick(v, w, p.f[i], p.t[i], c.gravity, p.inv_m[i], p.inv_i[i], c.half_dt);
    drift(x, v, c.dt);
    if (!is_finite(x) || !is_finite(v) || !is_finite(w))
      r.non_finite = true;
    else if (norm2(v) > c.max_speed2)
      r.too_fast = true;
    const PeriodicBox& box = model.box;
    if (box.periodic[0]) x.x = wrap_periodic(x.x, box.lo.x, box.length.x);
    if (box.periodic[1]) x.y = wrap_periodic(x.y, box.lo.y, box.length.y);
    if (box.periodic[2]) x.z = wrap_periodic(x.z, box.lo.z, box.length.z);
    r.x.push_back(x);
    r.v.push_back(v);
    r.w.push_back(w);
    if (model.outside(x)) {
      r.left = true;
      r.measure.push_back(-std::numeric_limits<double>::infinity());
      continue;
    }
    const Vec3 d = x - p.x0[i];
    const double d2 = norm2(Vec3{box.min_image(d.x, 0), box.min_image(d.y, 1), box.min_image(d.z, 2)});
    r.measure.push_back(c.skin_weight != 0.0 ? d2 - p.skin2[i] : d2);
  }
  return r;
}

struct DriftCase {
  KickDriftConstants c;
  SystemModel model;
};

DriftCase drift_case(std::array<bool, 3> periodic, bool per_particle_skins) {
  DriftCase s;
  s.model.box.periodic = periodic;
  s.model.box.lo = {-1e-3, 0.0, 0.0};
  s.model.box.length = {2e-3, 1e-3, 1e-3};
  s.model.keep_lo = {-2.5e-3, -1e300, -5e-4};
  s.model.keep_hi = {2.5e-3, 1e300, 1.5e-3};
  s.model.bed_end_x = 8e-4;
  s.model.drop_z = 4e-4;
  s.c.dt = 1.2394440237876151e-6;
  s.c.half_dt = 0.5 * s.c.dt;
  s.c.gravity = {0.0, 0.0, -9.81};
  for (int a = 0; a < 3; ++a) s.c.periodic[a] = periodic[static_cast<std::size_t>(a)];
  s.c.box_lo = s.model.box.lo;
  s.c.box_length = s.model.box.length;
  s.c.keep_lo = s.model.keep_lo;
  s.c.keep_hi = s.model.keep_hi;
  s.c.bed_end_x = s.model.bed_end_x;
  s.c.drop_z = s.model.drop_z;
  s.c.max_speed2 = 1e300;
  s.c.skin_weight = per_particle_skins ? 1.0 : 0.0;
  return s;
}

template <bool kTwice = false>
KickDriftFlags run_block(Particles& p, const KickDriftConstants& c, std::vector<double>& measure) {
  measure.assign(p.x.size(), 0.0);
  return kick_drift_block<kTwice>(p.x.size(), p.x.data(), p.v.data(), p.w.data(), p.f.data(), p.t.data(),
                                  p.inv_m.data(), p.inv_i.data(), p.x0.data(), p.skin2.data(), c,
                                  measure.data());
}

TEST(KickDriftBlock, BitwiseTheScalarDriftWrapAndTriggerForEveryPeriodicityAndSkinRule) {
  const std::array<std::array<bool, 3>, 4> periodicities{
      {{false, true, false}, {true, true, false}, {false, false, false}, {true, true, true}}};
  for (const auto& periodic : periodicities)
    for (bool per_particle : {false, true}) {
      const DriftCase s = drift_case(periodic, per_particle);
      Particles p = random_particles(1037, 7);  // odd: the vector loop's tail
      const Reference r = reference(p, s.c, s.model);
      std::vector<double> measure;
      const KickDriftFlags flags = run_block(p, s.c, measure);
      int wrapped = 0, removed = 0;
      for (std::size_t i = 0; i < p.x.size(); ++i) {
        ASSERT_TRUE(same_bits(p.x[i], r.x[i])) << "x of " << i;
        ASSERT_TRUE(same_bits(p.v[i], r.v[i])) << "v of " << i;
        ASSERT_TRUE(same_bits(p.w[i], r.w[i])) << "w of " << i;
        ASSERT_TRUE(same_bits(measure[i], r.measure[i])) << "measure of " << i;
        removed += std::isinf(measure[i]);
      }
      for (std::size_t i = 0; i < p.x.size(); i += 7) wrapped += p.x[i].y >= 0.0 && p.x[i].y < 1e-3;
      EXPECT_EQ(flags.left, r.left);
      EXPECT_FALSE(flags.non_finite);
      EXPECT_FALSE(flags.too_fast);
      EXPECT_GT(removed, 0) << "some particles must leave (beyond x = 2.5 mm, or past the bed's end and low)";
      if (periodic[1]) {
        EXPECT_EQ(wrapped, (1037 + 6) / 7) << "every displaced particle wrapped back in y";
      }
    }
}

TEST(KickDriftBlock, ADeferredKickIsTwoHalfKicksWithTheSameForce) {
  const DriftCase s = drift_case({false, true, false}, true);
  Particles p = random_particles(517, 11);
  const Reference twice = reference(p, s.c, s.model, 2), once = reference(p, s.c, s.model, 1);
  std::vector<double> measure;
  run_block<true>(p, s.c, measure);
  int differ_from_once = 0;
  for (std::size_t i = 0; i < p.x.size(); ++i) {
    ASSERT_TRUE(same_bits(p.x[i], twice.x[i])) << "x of " << i;
    ASSERT_TRUE(same_bits(p.v[i], twice.v[i])) << "v of " << i;
    ASSERT_TRUE(same_bits(p.w[i], twice.w[i])) << "w of " << i;
    ASSERT_TRUE(same_bits(measure[i], twice.measure[i])) << "measure of " << i;
    differ_from_once += !same_bits(p.v[i], once.v[i]);
  }
  EXPECT_EQ(differ_from_once, 517);
}

TEST(KickDriftBlock, FlagsANonFiniteStateAndASpeedBeyondTheGuard) {
  const DriftCase base = drift_case({false, true, false}, true);
  {
    Particles p = random_particles(64, 3);
    p.f[17].x = std::numeric_limits<double>::infinity();
    std::vector<double> measure;
    const KickDriftFlags flags = run_block(p, base.c, measure);
    EXPECT_TRUE(flags.non_finite);
    EXPECT_FALSE(std::isfinite(p.v[17].x));
  }
  {
    Particles p = random_particles(64, 3);
    p.t[40].z = std::numeric_limits<double>::quiet_NaN();  // only the angular velocity goes bad
    std::vector<double> measure;
    EXPECT_TRUE(run_block(p, base.c, measure).non_finite);
  }
  {
    DriftCase s = base;
    s.c.max_speed2 = 0.29 * 0.29 * 3.0;
    Particles p = random_particles(64, 3);
    p.v[5] = {0.3, 0.3, 0.3};
    const Reference r = reference(p, s.c, s.model);
    std::vector<double> measure;
    const KickDriftFlags flags = run_block(p, s.c, measure);
    EXPECT_TRUE(r.too_fast);
    EXPECT_TRUE(flags.too_fast);
    EXPECT_FALSE(flags.non_finite);
  }
  {
    Particles p = random_particles(64, 3);
    std::vector<double> measure;
    EXPECT_FALSE(run_block(p, base.c, measure).too_fast);
  }
}

}  // namespace
}  // namespace spreadsim
