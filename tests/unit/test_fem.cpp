// The rubber skin's finite elements (kernels/fem/) and the explicit skin (runtime/engine/fem_skin) against
// analytic answers: patch test, F = dU/dx, objectivity, energy conservation at order dt^2, the Lame
// pressurised ring, load distribution and thread-count determinism.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>
#include <vector>

#include "kernels/fem/quad.hpp"
#include "runtime/engine/fem_skin.hpp"

namespace spreadsim::fem {
namespace {

constexpr double kPi = std::numbers::pi;
const SvkMaterial kRubber = svk_from_young(5.53e6, 0.45, 1200.0);
constexpr double kDepth = 1e-3;

// A 3 x 3-node irregular patch on the square [0, 2h]^2: four quads, interior node and edge nodes moved.
struct Patch {
  std::vector<XZ> X;
  std::vector<std::array<int, 4>> elems;
  int interior = 4;
};

Patch irregular_patch(double h) {
  Patch p;
  p.X = {{0, 0},           {1.15 * h, 0}, {2 * h, 0},       {0, 0.9 * h},  {1.1 * h, 0.93 * h},
         {2 * h, 1.2 * h}, {0, 2 * h},    {0.8 * h, 2 * h}, {2 * h, 2 * h}};
  p.elems = {{0, 1, 4, 3}, {1, 2, 5, 4}, {3, 4, 7, 6}, {4, 5, 8, 7}};
  return p;
}

M2 svk_stress_of(const M2& F) { return svk_stress(green_strain(F), kRubber); }

class PatchTest : public ::testing::TestWithParam<QuadRule> {};

TEST_P(PatchTest, HomogeneousDeformationGivesExactStressAndNoInteriorForce) {
  const double h = 0.5e-3;
  const Patch p = irregular_patch(h);
  const M2 F{1.08, 0.13, -0.05, 0.93};  // stretch, shear and rotation, 10 % strains
  const XZ t{3e-4, -1e-4};
  std::vector<XZ> x(p.X.size()), f(p.X.size());
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = F * p.X[i] + t;
  const M2 S = svk_stress_of(F);
  const double W = svk_energy_shear(green_strain(F), kRubber.mu_pa) +
                   svk_energy_volumetric(green_strain(F), kRubber.lambda_pa);
  double energy = 0.0, area = 0.0;
  for (const auto& en : p.elems) {
    const Quad Xe{p.X[en[0]], p.X[en[1]], p.X[en[2]], p.X[en[3]]};
    const Quad xe{x[en[0]], x[en[1]], x[en[2]], x[en[3]]};
    const QuadRef r = quad_reference(Xe);
    ASSERT_TRUE(r.valid);
    for (int gp = 0; gp <= 4; ++gp) {  // F and S at every Gauss point and at the centroid
      const M2 Fg = quad_deformation_gradient(r, xe, gp);
      const M2 Sg = svk_stress_of(Fg);
      EXPECT_NEAR(Fg.xx, F.xx, 1e-13);
      EXPECT_NEAR(Fg.xz, F.xz, 1e-13);
      EXPECT_NEAR(Fg.zx, F.zx, 1e-13);
      EXPECT_NEAR(Fg.zz, F.zz, 1e-13);
      EXPECT_NEAR(Sg.xx, S.xx, 1e-9 * std::abs(S.xx));
      EXPECT_NEAR(Sg.xz, S.xz, 1e-9 * std::abs(S.xz));
      EXPECT_NEAR(Sg.zz, S.zz, 1e-9 * std::abs(S.zz));
    }
    const QuadResponse q = quad_internal_force(r, xe, kRubber, GetParam(), kDepth);
    for (int a = 0; a < 4; ++a) f[en[a]] = f[en[a]] + q.force[a];
    energy += q.energy_j;
    area += r.area_m2;
  }
  EXPECT_NEAR(area, 4 * h * h, 1e-20);
  EXPECT_NEAR(energy, W * area * kDepth, 1e-12 * W * area * kDepth);
  const M2 P = F * S;
  const double scale = std::sqrt(ddot(P, P)) * h * kDepth;  // a typical nodal force
  EXPECT_LT(norm(f[p.interior]), 1e-12 * scale);
  // Nodes on the right edge (X = 2h) carry the nominal traction P N of the boundary pieces they interpolate:
  // the whole right edge (N = +x, length 2h), half of the last bottom piece (N = -z, 0.85 h), half of the
  // last top piece (N = +z, 1.2 h).
  const XZ right = f[2] + f[5] + f[8];
  const XZ expect = kDepth * (2 * h * XZ{P.xx, P.zx} - 0.425 * h * XZ{P.xz, P.zz} + 0.6 * h * XZ{P.xz, P.zz});
  EXPECT_NEAR(right.x, expect.x, 1e-12 * scale);
  EXPECT_NEAR(right.z, expect.z, 1e-12 * scale);
  XZ sum{};
  for (const XZ& fi : f) sum = sum + fi;
  EXPECT_LT(norm(sum), 1e-12 * scale);
}

TEST_P(PatchTest, InternalForceIsTheEnergyGradient) {
  const Quad X{XZ{0, 0}, XZ{3.1e-4, 0.2e-4}, XZ{2.7e-4, 1.3e-4}, XZ{-0.2e-4, 0.9e-4}};
  Quad x{XZ{0.1e-4, 0.0}, XZ{3.4e-4, 0.5e-4}, XZ{2.5e-4, 1.6e-4},
         XZ{-0.4e-4, 0.8e-4}};  // large, non-homogeneous
  const QuadRef r = quad_reference(X);
  const QuadResponse q = quad_internal_force(r, x, kRubber, GetParam(), kDepth);
  const double d = 1e-10;
  for (int a = 0; a < 4; ++a)
    for (int c = 0; c < 2; ++c) {
      Quad xp = x, xm = x;
      (c == 0 ? xp[a].x : xp[a].z) += d;
      (c == 0 ? xm[a].x : xm[a].z) -= d;
      const double fd = (quad_internal_force(r, xp, kRubber, GetParam(), kDepth).energy_j -
                         quad_internal_force(r, xm, kRubber, GetParam(), kDepth).energy_j) /
                        (2 * d);
      const double fa = c == 0 ? q.force[a].x : q.force[a].z;
      EXPECT_NEAR(fa, fd, 1e-6 * std::abs(fa) + 1e-9);
    }
}

TEST_P(PatchTest, LumpedMassSumsToElementMass) {
  const Quad X{XZ{0, 0}, XZ{3.1e-4, 0.2e-4}, XZ{2.7e-4, 1.3e-4}, XZ{-0.2e-4, 0.9e-4}};
  const QuadRef r = quad_reference(X);
  const auto m = quad_lumped_mass(r, 1200.0, kDepth);
  // Shoelace area of the quad.
  const double A = 0.5 * ((X[2].x - X[0].x) * (X[3].z - X[1].z) - (X[3].x - X[1].x) * (X[2].z - X[0].z));
  EXPECT_NEAR(m[0] + m[1] + m[2] + m[3], 1200.0 * A * kDepth, 1e-12 * 1200.0 * A * kDepth);
  for (double mi : m) EXPECT_GT(mi, 0.0);
}

INSTANTIATE_TEST_SUITE_P(Rules, PatchTest, ::testing::Values(QuadRule::Full, QuadRule::Selective));

TEST(Quad, CriticalStepOfARectangleIsTheClassicalBound) {
  const double hx = 1e-4, hz = 3e-4, c = dilatational_wave_speed(kRubber);
  const Quad X{XZ{0, 0}, XZ{hx, 0}, XZ{hx, hz}, XZ{0, hz}};
  EXPECT_NEAR(quad_critical_dt(X, c, 1.0), 1.0 / (c * std::sqrt(1 / (hx * hx) + 1 / (hz * hz))), 1e-20);
}

// ---------------------------------------------------------------------------------------------------------------
// The skin.

FemSkinParams small_ring() {
  FemSkinParams p;
  p.segments = 48;
  p.layers = 2;
  return p;
}

TEST(FemSkin, MeshCountsMassAndOrientation) {
  Device dev(1);
  FemSkin s(dev, FemSkinParams{});
  EXPECT_EQ(s.element_count(), 696u);
  EXPECT_EQ(s.node_count(), 232u * 4);
  double m = 0;
  for (double mi : s.masses()) m += mi;
  // Mass of the polygonal annulus (232-gons inscribed in the two circles).
  const double n = 232, area = 0.5 * n * std::sin(2 * kPi / n) * (25e-6 - 16e-6);
  EXPECT_NEAR(m, 1200.0 * area * 1e-3, 1e-12 * m);
  const auto o = s.outer_nodes();
  double signed_area = 0;  // counter-clockwise in (x, z): positive shoelace sum
  for (std::size_t i = 0; i < o.size(); ++i) {
    const XZ a = o[i], b = o[(i + 1) % o.size()];
    signed_area += a.x * b.z - b.x * a.z;
  }
  EXPECT_GT(signed_area, 0.0);
  EXPECT_GT(s.critical_dt(), 1e-7);
}

TEST(FemSkin, RigidMotionGivesNoInternalForce) {
  Device dev(1);
  FemSkinParams p;
  p.centre_m = {2e-3, 6e-3};
  FemSkin s(dev, p);
  s.reset_rigid({-7e-3, 11e-3}, 37.0 * kPi / 180.0, {0.3, -0.1}, 50.0);
  const double scale = p.youngs_modulus_pa * (1e-3 / p.layers) * p.depth_m;  // nodal force at unit strain
  double fmax = 0;
  for (const XZ& f : s.internal_forces()) fmax = std::max(fmax, norm(f));
  EXPECT_LT(fmax, 1e-11 * scale);
  EXPECT_LT(s.strain_energy(), 1e-20);
}

// Free ring (no core, no damping): a breathing + ovalisation deformation and a non-rigid velocity, about 1 %
// strain.
double energy_drift(double dt, double t_end) {
  Device dev(1);
  FemSkinParams p = small_ring();
  p.inner_dirichlet = false;
  p.mass_damping_1_s = 0.0;
  FemSkin s(dev, p);
  auto x = s.positions_mut();
  auto v = s.velocities_mut();
  const auto X = s.reference_positions();
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double r = norm(X[i]), th = std::atan2(X[i].z, X[i].x);
    const double ur = 0.01 * (r - 4.5e-3) * (1 + std::cos(2 * th)) + 0.004 * r * std::sin(3 * th);
    x[i] = X[i] + (ur / r) * X[i];
    v[i] = {0.5 * std::sin(2 * th) * (r / 5e-3), -0.3 * std::cos(th) * (r - 4e-3) / 1e-3};
  }
  s.update_forces();
  const double e0 = s.kinetic_energy() + s.strain_energy();
  double worst = 0;
  const int n = static_cast<int>(std::lround(t_end / dt));
  for (int k = 0; k < n; ++k) {
    s.step(dt);
    worst = std::max(worst, std::abs(s.kinetic_energy() + s.strain_energy() - e0));
  }
  return worst / e0;
}

TEST(FemSkin, FreeVibrationConservesEnergyToSecondOrder) {
  Device dev(1);
  FemSkinParams p = small_ring();
  const double dtc = FemSkin(dev, p).critical_dt();
  const double t_end = 400 * dtc;
  const double e1 = energy_drift(dtc, t_end), e2 = energy_drift(dtc / 2, t_end),
               e4 = energy_drift(dtc / 4, t_end);
  std::printf(
      "energy error max|E - E0|/E0 over %.3g s: dt_c %.3e, dt_c/2 %.3e, dt_c/4 %.3e (ratios %.2f, %.2f)\n",
      t_end, e1, e2, e4, e1 / e2, e2 / e4);
  // Stable at the critical step: the error stays bounded. (Its size there is the Verlet phase error of the
  // through-thickness modes of this coarse 2-layer ring, omega dt ~ 1, (omega dt)^2 / 8 ~ 0.13.)
  EXPECT_LT(e1, 0.3);
  EXPECT_LT(e4, 0.02);
  EXPECT_GT(e1 / e2, 3.5);
  EXPECT_LT(e1 / e2, 4.5);
  EXPECT_GT(e2 / e4, 3.5);
  EXPECT_LT(e2 / e4, 4.5);
}

// Lame: a thick ring a < r < b, u(a) = 0, pressure p on r = b, plane strain, small strain.
//   u(r) = C1 (r - a^2 / r),  C1 = -p / (2 (lambda + mu) + 2 mu a^2 / b^2).
struct LameResult {
  double u_fem, u_exact, seconds;
};

LameResult lame(int layers, QuadRule rule) {
  Device dev(1);
  FemSkinParams p;
  p.layers = layers;
  p.rule = rule;
  p.mass_damping_1_s = 2.5e5;  // dynamic relaxation: about critical for the breathing mode (~33 kHz)
  p.dt_safety = 0.8;
  FemSkin s(dev, p);
  const double pressure = 500.0;  // Pa: strains ~1e-5, so SVK is linear to 1e-5
  const auto t0 = std::chrono::steady_clock::now();
  for (int j = 0; j < p.segments; ++j) {
    const XZ a = s.reference_surface_point(j, 0.0), b = s.reference_surface_point(j, 1.0);
    const XZ inward = -1.0 * walls::right_normal(b - a);  // |right_normal| = segment length
    s.add_surface_load(j, 0.5, (pressure * p.depth_m) * inward);
  }
  const double dt = s.critical_dt();
  for (int k = 0; k < static_cast<int>(1.2e-3 / dt); ++k) s.step(dt);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  double u = 0;
  const auto X = s.reference_positions();
  const std::size_t o = static_cast<std::size_t>(layers) * p.segments;
  for (int j = 0; j < p.segments; ++j) {
    const XZ d = s.outer_nodes()[j] - X[o + j];
    u += dot(d, (1.0 / norm(X[o + j])) * X[o + j]);
  }
  u /= p.segments;
  const SvkMaterial m = s.material();
  const double a = p.inner_radius_m, b = p.outer_radius_m;
  const double c1 = -pressure / (2 * (m.lambda_pa + m.mu_pa) + 2 * m.mu_pa * a * a / (b * b));
  return {u, c1 * (b - a * a / b), secs};
}

TEST(FemSkin, PressurisedRingMatchesLame) {
  std::printf("Lame ring (a = 4 mm, b = 5 mm, p = 500 Pa, 232 segments): radial displacement at r = b\n");
  std::printf(
      "| layers | rule | u_fem [m] | u_exact [m] | rel. error | run time [s] |\n|---|---|---|---|---|---|\n");
  double err3 = 1, err6 = 1, err1 = 1;
  for (QuadRule rule : {QuadRule::Full, QuadRule::Selective})
    for (int layers : {1, 3, 6}) {
      const LameResult r = lame(layers, rule);
      const double err = (r.u_fem - r.u_exact) / r.u_exact;
      std::printf("| %d | %s | %.6e | %.6e | %+.3e | %.3f |\n", layers,
                  rule == QuadRule::Full ? "full" : "selective", r.u_fem, r.u_exact, err, r.seconds);
      if (rule == QuadRule::Selective) (layers == 1 ? err1 : layers == 3 ? err3 : err6) = std::abs(err);
    }
  EXPECT_LT(err3, 1e-3);  // the skin's default mesh (measured 3e-5)
  EXPECT_LT(err6, 1e-3);
  EXPECT_LE(err6, err1);  // refinement through the thickness does not make it worse
}

TEST(FemSkin, SurfaceLoadsSumToTheAppliedForceAndMoment) {
  Device dev(1);
  FemSkin s(dev, small_ring());
  const int N = s.segments();
  struct Load {
    int seg;
    double xi;
    XZ f;
  };
  const Load loads[] = {{0, 0.0, {1.0, 2.0}},
                        {5, 0.3, {-0.5, 0.25}},
                        {N - 1, 0.75, {0.1, -3.0}},
                        {N - 1, 1.0, {2, 2}},
                        {17, 0.5, {0.0, 1.5}}};
  XZ sum{};
  double moment = 0;  // about the origin: (x, z) x F, y component = z F_x - x F_z
  for (const Load& l : loads) {
    s.add_surface_load(l.seg, l.xi, l.f);
    sum = sum + l.f;
    const XZ c = s.surface_point(l.seg, l.xi);
    moment += c.z * l.f.x - c.x * l.f.z;
  }
  XZ got{};
  double got_m = 0;
  const auto f = s.outer_external_loads();
  const auto o = s.outer_nodes();
  for (int j = 0; j < N; ++j) {
    got = got + f[j];
    got_m += o[j].z * f[j].x - o[j].x * f[j].z;
  }
  EXPECT_NEAR(got.x, sum.x, 1e-15);
  EXPECT_NEAR(got.z, sum.z, 1e-15);
  EXPECT_NEAR(got_m, moment, 1e-17);
  EXPECT_DOUBLE_EQ(f[0].x, 1.0 + 2.0 + 0.75 * 0.1);  // xi = 0 on node 0, and the wrapped last segment
  s.clear_external();
  for (int j = 0; j < N; ++j) EXPECT_EQ(norm(s.outer_external_loads()[j]), 0.0);
}

std::vector<XZ> driven_run(int threads) {
  Device dev(threads);
  FemSkinParams p;
  p.youngs_modulus_pa /= 100;  // larger motion
  FemSkin s(dev, p);
  const double dt = 1.0e-5, w = 2 * kPi * 477.46, A = kPi / 180.0;
  for (int k = 1; k <= 150; ++k) {
    const double t = k * dt;
    s.clear_external();
    for (int j = 0; j < 20; ++j) s.add_surface_load(200 + j, 0.37, {1e-3 * j, -2e-3});
    s.set_core_pose({1e-3 * t, 0.0}, A * std::sin(w * t), {1e-3, 0.0}, A * w * std::cos(w * t));
    s.step(dt);
  }
  return {s.positions().begin(), s.positions().end()};
}

TEST(FemSkin, DeterministicForOneAndTwoThreads) {
  const std::vector<XZ> a = driven_run(1), b = driven_run(2);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(XZ)), 0);
}

}  // namespace
}  // namespace spreadsim::fem
