// DEM against analytic results (physics.md sections 1-6): head-on impacts, free flight, energy and momentum
// conservation, sliding to 5/7, rolling deceleration, DMT pull-off, deep overlap.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "../support/dem_fixture.hpp"

using namespace spreadsim;
using namespace spreadsim::testing;

namespace {

constexpr double kPi = std::numbers::pi;
const double kR = 13.5e-6;  // about the median radius

// Contact time and restitution of the linear spring-dashpot (no tension cut-off): the damped oscillator.
struct Oscillator {
  double m_eff, k, d;
  double omega0() const { return std::sqrt(k / m_eff); }
  double beta() const { return d / (2.0 * m_eff); }
  double contact_time() const { return kPi / std::sqrt(omega0() * omega0() - beta() * beta()); }
  double restitution() const { return std::exp(-beta() * contact_time()); }
};

struct ImpactResult {
  double restitution, contact_time;
};

// Two spheres (or a sphere and the floor) approaching head-on at relative speed v0; measures the rebound.
ImpactResult head_on(bool wall, double e, bool tension_cutoff, double dt_fraction, bool mixed = false) {
  LawSettings s;
  s.restitution = e;
  s.mu = 0.0;
  s.mu_r = 0.0;
  s.tension_cutoff = tension_cutoff;
  const double m = sphere_mass(kR);
  const double m_eff = wall ? m : 0.5 * m;
  const double t_c = kPi * std::sqrt(m_eff / s.k_n);
  SystemModel model = make_model(s, t_c * dt_fraction);
  model.mixed_pair_lanes = mixed;
  ParticleStore p;
  const double v0 = 0.01;
  std::vector<WallBody> walls;
  if (wall) {
    add_particle(p, sphere(1, {0, 0, kR + 0.5e-6}, kR, {0, 0, -v0}));
    walls.push_back(floor_wall(s));
  } else {
    add_particle(p, sphere(1, {0, 0, 0}, kR, {0.5 * v0, 0, 0}));
    add_particle(p, sphere(2, {2 * kR + 0.5e-6, 0, 0}, kR, {-0.5 * v0, 0, 0}));
  }
  Device dev(1);
  System sys(dev, model, std::move(p), walls);
  double t_start = -1, t_end = -1;
  auto gap = [&] {
    const auto& q = sys.particles();
    return wall ? q.position[0].z - q.radius[0] : q.position[1].x - q.position[0].x - 2 * kR;
  };
  // Contact times interpolated linearly to the gap's zero crossing (or the force's end with the cut-off).
  double prev_gap = gap();
  for (int step = 0; step < 200000 && t_end < 0; ++step) {
    sys.step();
    const double g = gap();
    const double force = wall ? sys.particles().force[0].z : sys.particles().force[1].x;
    if (t_start < 0 && g < 0) t_start = sys.time_s() - model.dt_s * g / (g - prev_gap);
    if (t_start >= 0 && t_end < 0) {
      if (!tension_cutoff && g >= 0) t_end = sys.time_s() - model.dt_s * g / (g - prev_gap);
      if (tension_cutoff && std::abs(force) == 0.0) t_end = sys.time_s() - 0.5 * model.dt_s;
    }
    prev_gap = g;
  }
  for (int step = 0; step < 2000; ++step) sys.step();  // leave the adhesion-free range
  const auto& q = sys.particles();
  const double v_after = wall ? q.velocity[0].z : q.velocity[1].x - q.velocity[0].x;
  return {std::abs(v_after) / v0, t_end - t_start};
}

}  // namespace

TEST(HeadOnImpact, ParticleParticleRestitutionAndDuration) {
  const double m_eff = 0.5 * sphere_mass(kR);
  LawSettings s;
  const Oscillator osc{m_eff, s.k_n, make_params(s).damping_sqrt_kn * std::sqrt(m_eff)};
  const ImpactResult r = head_on(false, 0.4, false, 1.0 / 400);
  EXPECT_NEAR(r.restitution, 0.4, 0.004);
  EXPECT_NEAR(r.contact_time, osc.contact_time(), 0.01 * osc.contact_time());
  EXPECT_NEAR(osc.restitution(), 0.4, 1e-12);  // the damping formula of physics.md gives e exactly
}

TEST(HeadOnImpact, ParticleWallRestitutionAndDuration) {
  const double m = sphere_mass(kR);
  LawSettings s;
  const Oscillator osc{m, s.k_n, make_params(s).damping_sqrt_kn * std::sqrt(m)};
  const ImpactResult r = head_on(true, 0.4, false, 1.0 / 400);
  EXPECT_NEAR(r.restitution, 0.4, 0.004);
  EXPECT_NEAR(r.contact_time, osc.contact_time(), 0.01 * osc.contact_time());
}

TEST(HeadOnImpact, UndampedDurationIsHalfPeriod) {
  const double m_eff = 0.5 * sphere_mass(kR);
  const ImpactResult r = head_on(false, 1.0, false, 1.0 / 400);
  const double t_c = kPi * std::sqrt(m_eff / 0.34);
  EXPECT_NEAR(r.contact_time, t_c, 0.01 * t_c);
  EXPECT_NEAR(r.restitution, 1.0, 0.01);
}

TEST(HeadOnImpact, TensionCutoffEndsContactEarlierAndNeverPulls) {
  // With the cut-off the spring-dashpot stops when F_n reaches zero: a shorter contact, and e above the
  // oscillator's value (the dashpot no longer pulls at the end). Both bounds follow from the oscillator.
  const double m_eff = 0.5 * sphere_mass(kR);
  LawSettings s;
  const Oscillator osc{m_eff, s.k_n, make_params(s).damping_sqrt_kn * std::sqrt(m_eff)};
  const ImpactResult r = head_on(false, 0.4, true, 1.0 / 400);
  EXPECT_LT(r.contact_time, osc.contact_time());
  EXPECT_GT(r.restitution, 0.4);
  EXPECT_LT(r.restitution, 1.0);
}

TEST(FreeFlight, ExactParabola) {
  LawSettings s;
  SystemModel model = make_model(s, 1e-6);
  model.gravity = {0.0, 0.0, -9.81};
  ParticleStore p;
  const Vec3 x0{1e-3, 2e-3, 3e-3}, v0{0.1, -0.2, 0.3};
  add_particle(p, sphere(1, x0, kR, v0, {5.0, 0, 0}));
  Device dev(1);
  System sys(dev, model, std::move(p), {});
  const int n = 5000;
  sys.run(n);
  const double t = n * 1e-6;
  const Vec3 x = sys.particles().position[0];
  EXPECT_NEAR(x.x, x0.x + v0.x * t, 1e-15);
  EXPECT_NEAR(x.y, x0.y + v0.y * t, 1e-15);
  EXPECT_NEAR(x.z, x0.z + v0.z * t - 0.5 * 9.81 * t * t, 1e-14);
  EXPECT_NEAR(sys.particles().velocity[0].z, v0.z - 9.81 * t, 1e-13);
  EXPECT_EQ(sys.particles().angular_velocity[0].x, 5.0);
}

namespace {
// A periodic gas of elastic frictionless spheres, many impacts.
System make_gas(Device& dev, double e, double mu, double mu_r, int n_side, double dt_fraction,
                bool mixed = false) {
  LawSettings s;
  s.restitution = e;
  s.mu = mu;
  s.mu_r = mu_r;
  const double m = sphere_mass(kR);
  SystemModel model = make_model(s, kPi * std::sqrt(0.5 * m / s.k_n) * dt_fraction);
  model.mixed_pair_lanes = mixed;
  const double L = n_side * 3.0 * kR;
  model.box.periodic = {true, true, true};
  model.box.length = {L, L, L};
  ParticleStore p;
  std::uint64_t id = 1;
  std::uint64_t state = 12345;
  auto rnd = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) * 0x1.0p-53 - 0.5;
  };
  for (int i = 0; i < n_side; ++i)
    for (int j = 0; j < n_side; ++j)
      for (int k = 0; k < n_side; ++k) {
        const double r = kR * (0.8 + 0.4 * (rnd() + 0.5));
        add_particle(
            p, sphere(id++, {(i + 0.5) * 3 * kR, (j + 0.5) * 3 * kR, (k + 0.5) * 3 * kR}, r,
                      {0.05 * rnd(), 0.05 * rnd(), 0.05 * rnd()}, {1e3 * rnd(), 1e3 * rnd(), 1e3 * rnd()}));
      }
  return System(dev, model, std::move(p), {});
}

Vec3 momentum(const System& s) {
  Vec3 P{};
  const auto& p = s.particles();
  for (std::size_t i = 0; i < p.size(); ++i) P += (1.0 / p.inv_mass[i]) * p.velocity[i];
  return P;
}

// The elastic gas's kinetic energy after 20,000 steps over its start, measured at a moment without contacts
// (so the energy is all kinetic); `impacts` counts the contacts sampled every 50 steps.
double elastic_energy_ratio(System& sys, std::size_t& impacts) {
  const double e0 = sys.kinetic_energy_j();
  impacts = 0;
  for (int i = 0; i < 20000; ++i) {
    sys.step();
    if (i % 50 == 0) impacts += sys.contact_count();
  }
  for (int i = 0; i < 5000 && sys.contact_count() > 0; ++i) sys.step();
  EXPECT_EQ(sys.contact_count(), 0u);
  return sys.kinetic_energy_j() / e0;
}
}  // namespace

TEST(Conservation, ElasticCollisionsConserveEnergy) {
  Device dev(2);
  System sys = make_gas(dev, 1.0, 0.0, 0.0, 5, 1.0 / 400);
  std::size_t impacts = 0;
  const double ratio = elastic_energy_ratio(sys, impacts);
  EXPECT_GT(impacts, 100u) << "too few impacts to test anything";
  EXPECT_NEAR(ratio, 1.0, 1e-6);
}

TEST(Conservation, LinearMomentumInAPeriodicGasWithFrictionAndRolling) {
  Device dev(2);
  System sys = make_gas(dev, 0.4, 0.4, 0.07, 5, 1.0 / 100);
  const Vec3 P0 = momentum(sys);
  sys.run(5000);
  const Vec3 P1 = momentum(sys);
  const double scale = 1e-12 * sphere_mass(kR) * 125 * 0.05;  // rounding of 125 particle momenta
  EXPECT_NEAR(P1.x, P0.x, scale);
  EXPECT_NEAR(P1.y, P0.y, scale);
  EXPECT_NEAR(P1.z, P0.z, scale);
}

TEST(Conservation, AngularMomentumInAnObliqueSpinningImpact) {
  // Open box: L = sum m x cross v + I w is conserved by the tangential and rolling laws (the contact point
  // is the same seen from both particles; rolling moments are equal and opposite).
  LawSettings s;
  s.mu = 0.5;
  s.mu_r = 0.1;
  const double r1 = kR, r2 = 0.6 * kR;
  SystemModel model = make_model(s, kPi * std::sqrt(sphere_mass(r2) / s.k_n) / 200);
  ParticleStore p;
  add_particle(p, sphere(1, {0, 0, 0}, r1, {0.01, 0.002, 0}, {0, 3e3, -1e3}));
  add_particle(p, sphere(2, {r1 + r2 + 1e-6, 0.3 * r1, 0.2 * r1}, r2, {-0.01, 0, 0.001}, {2e3, 0, 5e3}));
  Device dev(1);
  System sys(dev, model, std::move(p), {});
  auto L = [&] {
    Vec3 l{}, P{};
    const auto& q = sys.particles();
    for (std::size_t i = 0; i < q.size(); ++i) {
      const double m = 1.0 / q.inv_mass[i];
      l += m * cross(q.position[i], q.velocity[i]) + (1.0 / q.inv_inertia[i]) * q.angular_velocity[i];
      P += m * q.velocity[i];
    }
    return std::pair{l, P};
  };
  const auto [L0, P0] = L();
  std::size_t contact_steps = 0;
  for (int i = 0; i < 3000; ++i) {
    sys.step();
    contact_steps += sys.contact_count();
  }
  ASSERT_GT(contact_steps, 50u);
  const auto [L1, P1] = L();
  const double lscale = norm(L0) * 1e-12, pscale = norm(P0) * 1e-12;
  EXPECT_NEAR(L1.x, L0.x, lscale);
  EXPECT_NEAR(L1.y, L0.y, lscale);
  EXPECT_NEAR(L1.z, L0.z, lscale);
  EXPECT_NEAR(P1.x, P0.x, pscale);
  EXPECT_NEAR(P1.z, P0.z, pscale);
}

TEST(Friction, SlidingSphereReachesFiveSevenths) {
  // A sphere launched sliding without spin: friction decelerates it and spins it up until it rolls at
  // 5/7 of the launch speed (rolling resistance off, so the rolling speed is then constant).
  LawSettings s;
  s.mu = 0.3;
  s.mu_r = 0.0;
  const double v0 = 0.02;
  Device dev(1);
  System sys = sphere_on_floor(dev, s, kR, {v0, 0, 0}, {});
  double worst_ratio = 0.0;
  const double t_roll = 2.0 * v0 / (7.0 * s.mu * 9.81);  // time to reach rolling
  const int steps = static_cast<int>(3.0 * t_roll / sys.model().dt_s);
  for (int i = 0; i < steps; ++i) {
    sys.step();
    const Vec3 f = sys.particles().force[0];
    if (f.z > 0) worst_ratio = std::max(worst_ratio, std::hypot(f.x, f.y) / f.z);
  }
  const double v = sys.particles().velocity[0].x;
  EXPECT_NEAR(v / v0, 5.0 / 7.0, 0.005 * 5.0 / 7.0);
  EXPECT_LE(worst_ratio, s.mu * (1 + 1e-12));
  EXPECT_NEAR(sys.particles().angular_velocity[0].y * kR, v, 1e-3 * v);  // rolls without slip
}

TEST(Rolling, DecelerationFollowsTheRollingLaw) {
  // Rolling without slip against a saturated rolling moment mu_r r_R F_n decelerates at
  // a = 5/7 mu_r g r_R / r (from m a = F_t and I a / r = -r F_t - M_r).
  LawSettings s;
  s.mu = 0.5;
  s.mu_r = 0.07;
  const double v0 = 0.005;
  Device dev(1);
  System sys = sphere_on_floor(dev, s, kR, {v0, 0, 0}, {0, v0 / kR, 0});
  const double overlap = sphere_mass(kR) * 9.81 / s.k_n;
  const double r_R = kR - overlap;
  const double a_expected = 5.0 / 7.0 * s.mu_r * 9.81 * r_R / kR;
  sys.run(2000);  // let the rolling spring saturate
  const double t1 = sys.time_s(), v1 = sys.particles().velocity[0].x;
  sys.run(10000);
  const double a = (v1 - sys.particles().velocity[0].x) / (sys.time_s() - t1);
  ASSERT_GT(sys.particles().velocity[0].x, 0.0);
  EXPECT_NEAR(a, a_expected, 0.01 * a_expected);
}

TEST(Adhesion, DmtPullOffIsFourPiGammaR) {
  // The largest net attraction of two adhering spheres, over all gaps (contact spring plus van der Waals),
  // is the DMT pull-off 4 pi gamma R.
  LawSettings s;
  s.gamma = 0.64e-3;
  const ContactParams prm = make_params(s);
  const double r1 = 15e-6, r2 = 11e-6, R = r1 * r2 / (r1 + r2);
  double strongest = 0.0;
  for (int k = 0; k <= 20000; ++k) {
    const double gap = -50e-9 + k * (s.g_cut + 50e-9) / 20000.0;
    ContactHistory h;
    ContactKinematics c = pair_kinematics({r1 + r2 + gap, 0, 0}, r1 + r2 + gap, r1, r2, {}, {}, {}, {},
                                          1.0 / sphere_mass(r1), 1.0 / sphere_mass(r2));
    const ContactForces f = contact_forces<Features{true, true, true}>(prm, c, h, 1e-7);
    strongest = std::max(strongest, dot(f.contact + f.adhesion, c.n));
  }
  const double F_po = 4 * kPi * s.gamma * R;
  EXPECT_NEAR(strongest, F_po, 0.02 * F_po);
  // g_0 = sqrt(A/(24 pi gamma)) = 2.9 nm for the study's numbers
  EXPECT_NEAR(prm.g0, 2.9e-9, 0.05e-9);
}

TEST(Adhesion, ParticleLeavesTheWallWhenPulledHarderThanPullOff) {
  // Quasi-static: "gravity" pulling away from the wall ramps up slowly; the particle lets go when
  // m g exceeds 4 pi gamma r (R = r against a flat wall).
  LawSettings s;
  s.gamma = 0.64e-3;
  s.mu = 0.0;
  s.mu_r = 0.0;
  s.restitution = 0.05;
  const double m = sphere_mass(kR);
  SystemModel model = make_model(s, kPi * std::sqrt(m / s.k_n) / 100);
  ParticleStore p;
  add_particle(p, sphere(1, {0, 0, kR - 10e-9}, kR));
  Device dev(1);
  System sys(dev, model, std::move(p), {floor_wall(s)});
  const double F_po = 4 * kPi * s.gamma * kR;
  const double g_po = F_po / m;
  double g_release = -1;
  for (int i = 0; i < 400000 && g_release < 0; ++i) {
    const double g = 0.9 * g_po + 0.2 * g_po * i / 400000.0;
    sys.set_gravity({0, 0, g});
    sys.step();
    if (sys.particles().position[0].z - kR > s.g_cut) g_release = g;
  }
  ASSERT_GT(g_release, 0.0);
  EXPECT_NEAR(g_release, g_po, 0.02 * g_po);
}

TEST(Robustness, SmallSphereDeepInsideLargeOneIsPushedOut) {
  LawSettings s;
  s.mu = 0.4;
  SystemModel model = make_model(s, 2e-8);
  model.max_overlap_fraction = 10.0;  // this test creates the overlap on purpose
  ParticleStore p;
  add_particle(p, sphere(1, {0, 0, 0}, 40e-6));
  add_particle(p, sphere(2, {3e-6, 1e-6, 0}, 10e-6));
  Device dev(1);
  System sys(dev, model, std::move(p), {});
  for (int i = 0; i < 20; ++i) {
    sys.step();
    const auto& q = sys.particles();
    ASSERT_TRUE(is_finite(q.force[0]) && is_finite(q.force[1]));
    EXPECT_EQ(q.force[0].x, -q.force[1].x);
    EXPECT_EQ(q.force[0].y, -q.force[1].y);
    EXPECT_EQ(q.force[0].z, -q.force[1].z);
  }
  EXPECT_LT(sys.particles().force[0].x, 0.0);  // the large one is pushed to -x, the small one to +x
  sys.run(200000);
  const auto& q = sys.particles();
  EXPECT_GT(norm(q.position[1] - q.position[0]), 50e-6 - 1e-7);  // separated
}

TEST(Robustness, CoincidentCentresGiveFiniteForces) {
  LawSettings s;
  SystemModel model = make_model(s, 1e-8);
  model.max_overlap_fraction = 10.0;
  ParticleStore p;
  add_particle(p, sphere(1, {0, 0, 0}, 20e-6));
  add_particle(p, sphere(2, {0, 0, 0}, 10e-6));
  Device dev(1);
  System sys(dev, model, std::move(p), {});
  sys.step();
  EXPECT_TRUE(is_finite(sys.particles().force[0]));
  EXPECT_EQ(sys.particles().force[0].z, -sys.particles().force[1].z);
}

TEST(Robustness, OverlapGuardReportsStepAndParticle) {
  LawSettings s;
  SystemModel model = make_model(s, 1e-8);
  ParticleStore p;
  add_particle(p, sphere(7, {0, 0, 0}, 20e-6));
  add_particle(p, sphere(9, {15e-6, 0, 0}, 10e-6));
  Device dev(1);
  try {
    System sys(dev, model, std::move(p), {});
    FAIL() << "the overlap guard did not fire";
  } catch (const NumericalFailure& e) {
    // 15 um between centres: the 10 um sphere's centre lies 5 um inside the 20 um one (1.5 of its radius).
    EXPECT_NE(std::string(e.what()).find("particles 7 and 9 overlap by 1.5"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("interpenetrate"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("initial state"), std::string::npos) << e.what();
  }
}

TEST(InvalidInput, RefusedWithClearErrors) {
  ParticleStore p;
  auto message = [&](ParticleInit q) {
    try {
      add_particle(p, q);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message(sphere(3, {0, 0, 0}, -1e-6)).find("radius"), std::string::npos);
  EXPECT_NE(message(sphere(3, {0, 0, 0}, 1e-5, {}, {}, 0.0)).find("zero mass"), std::string::npos);
  EXPECT_NE(message(sphere(3, {NAN, 0, 0}, 1e-5)).find("position"), std::string::npos);
  EXPECT_NE(message(sphere(3, {0, 0, 0}, 1e-5, {INFINITY, 0, 0})).find("velocity"), std::string::npos);
  EXPECT_EQ(p.size(), 0u);
  // A periodic box too small for the neighbour reach is refused.
  LawSettings s;
  SystemModel model = make_model(s, 1e-7);
  model.box.periodic = {true, false, false};
  model.box.length = {50e-6, 0, 0};
  add_particle(p, sphere(1, {0, 0, 0}, 20e-6));
  Device dev(1);
  EXPECT_THROW(System(dev, model, p, {}), InputError);
}

// numerics.pair_precision = "mixed" (the pair law's lanes in float) on the analytic cases of the particle
// pairs, to the same tolerances as double: the restitution and the contact time of a head-on impact, momentum
// conserved to rounding (the pair's two forces stay exact negatives of each other, summed in double), and the
// energy of elastic collisions.
TEST(MixedPrecision, ThePairCasesMeetTheirTolerances) {
  const double m_eff = 0.5 * sphere_mass(kR);
  LawSettings s;
  const Oscillator osc{m_eff, s.k_n, make_params(s).damping_sqrt_kn * std::sqrt(m_eff)};
  const ImpactResult r = head_on(false, 0.4, false, 1.0 / 400, true);
  EXPECT_NEAR(r.restitution, 0.4, 0.004);
  EXPECT_NEAR(r.contact_time, osc.contact_time(), 0.01 * osc.contact_time());
  const ImpactResult d = head_on(false, 0.4, false, 1.0 / 400, false);
  EXPECT_NE(r.restitution, d.restitution);  // the float law ran

  Device dev(2);
  System gas = make_gas(dev, 0.4, 0.4, 0.07, 5, 1.0 / 100, true);
  ASSERT_TRUE(gas.pair_lanes_mixed());
  const Vec3 P0 = momentum(gas);
  gas.run(5000);
  const Vec3 P1 = momentum(gas);
  const double scale = 1e-12 * sphere_mass(kR) * 125 * 0.05;
  EXPECT_NEAR(P1.x, P0.x, scale);
  EXPECT_NEAR(P1.y, P0.y, scale);
  EXPECT_NEAR(P1.z, P0.z, scale);

  System elastic = make_gas(dev, 1.0, 0.0, 0.0, 5, 1.0 / 400, true);
  std::size_t impacts = 0;
  const double ratio = elastic_energy_ratio(elastic, impacts);
  EXPECT_GT(impacts, 100u);
  std::printf("mixed: elastic energy ratio - 1 = %.3g over %zu impact samples\n", ratio - 1.0, impacts);
  EXPECT_NEAR(ratio, 1.0, 1e-6);
}
