// The Hertz-Mindlin law against closed forms: the kernel on its own (force-overlap relation,
// stiffnesses, damping, the effective moduli), the elastic impact's Hertz contact time and restitution 1, the
// damped impact's restitution independent of speed and equal to an RK4 integration of the dimensionless
// equation of motion, the linear law's kernel bitwise as before the registry, the dispatch (a linear scene
// never runs Hertz), and the scene keys refused with FILE:LINE:COL.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>
#include <string>
#include <type_traits>

#include "kernels/laws/contact.hpp"
#include "kernels/random/rng.hpp"
#include "runtime/run/simulation.hpp"
#include "runtime/scene/scene_parser.hpp"
#include "tests/support/dem_fixture.hpp"

using namespace spreadsim;
using namespace spreadsim::testing;

namespace {

// Ti-6Al-4V: E = 110 GPa, nu = 0.342; the study's D50 radius scale.
constexpr double kYoung = 110e9, kPoisson = 0.342, kRadius = 15e-6, kDensity = 4430.0;

LawSettings hertz_settings(double restitution) {
  LawSettings s;
  s.normal_law = NormalLaw::HertzMindlin;
  s.young_modulus_pa = kYoung;
  s.poisson = kPoisson;
  s.restitution = restitution;
  s.mu = 0.0;    // a head-on impact: no tangential or rolling term
  s.mu_r = 0.0;  // (they are tested through the kernel)
  s.gamma = 0.0;
  return s;
}

// E* of two bodies of this material, written out here rather than taken from the kernel.
double e_star_like() { return kYoung / (2.0 * (1.0 - kPoisson * kPoisson)); }

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool same_bits(Vec3 a, Vec3 b) { return same_bits(a.x, b.x) && same_bits(a.y, b.y) && same_bits(a.z, b.z); }

}  // namespace

// ---- kernels

TEST(HertzKernel, EffectiveModuliOfOneMaterialAndTheirStiffnessRatioIsKappa) {
  const double e = hertz_effective_young(kYoung, kPoisson, kYoung, kPoisson);
  const double g = hertz_effective_shear(kYoung, kPoisson, kYoung, kPoisson);
  EXPECT_NEAR(e, e_star_like(), 1e-12 * e);
  EXPECT_NEAR(g, kYoung / (4.0 * (2.0 - kPoisson) * (1.0 + kPoisson)), 1e-12 * g);
  // S_t / S_n = 4 G*/E* = kappa for two bodies of one material: the linear law's k_t/k_n.
  EXPECT_NEAR(4.0 * g / e, stiffness_ratio_kappa(kPoisson), 1e-14);
  // A body without elastic constants gives none (a linear-law scene).
  EXPECT_EQ(hertz_effective_young(0.0, kPoisson, kYoung, kPoisson), 0.0);
  // Two different bodies: the series form.
  EXPECT_NEAR(hertz_effective_young(kYoung, 0.3, 2 * kYoung, 0.2),
              1.0 / ((1 - 0.09) / kYoung + (1 - 0.04) / (2 * kYoung)), 1e-6);
}

// (3) The static force-overlap relation F = (4/3) E* sqrt(R*) delta^(3/2), over three decades of overlap, and
// the stiffnesses S_n = 2 E* sqrt(R* delta), S_t = 8 G* sqrt(R* delta) with gamma = 2 sqrt(5/6) |beta| sqrt(S
// m*).
TEST(HertzKernel, StaticForceOverlapAndStiffnessesAreTheClosedForms) {
  const double e = 0.5;
  const ContactParams p = make_params(hertz_settings(e));
  const double r_eff = 0.5 * kRadius, m_eff = 0.5 * sphere_mass(kRadius);
  const double beta =
      std::log(e) / std::sqrt(std::log(e) * std::log(e) + std::numbers::pi * std::numbers::pi);
  const double g_star = kYoung / (4.0 * (2.0 - kPoisson) * (1.0 + kPoisson));
  for (double overlap : {1e-10, 1e-9, 1e-8, 1e-7}) {
    const LawContact c = HertzMindlin::evaluate(p, -overlap, 0.0, r_eff, std::sqrt(m_eff));
    const double f_closed = 4.0 / 3.0 * e_star_like() * std::sqrt(r_eff) * std::pow(overlap, 1.5);
    EXPECT_NEAR(-c.normal_force, f_closed, 1e-12 * f_closed) << overlap;
    const double s_n = 2.0 * e_star_like() * std::sqrt(r_eff * overlap);
    const double s_t = 8.0 * g_star * std::sqrt(r_eff * overlap);
    EXPECT_NEAR(c.k_t, s_t, 1e-12 * s_t);
    EXPECT_NEAR(c.k_r, s_t, 1e-12 * s_t);
    EXPECT_NEAR(c.d_t, -2.0 * std::sqrt(5.0 / 6.0) * beta * std::sqrt(s_t * m_eff), 1e-12 * c.d_t);
    // The damping force of an approach at 1 mm/s (v_n > 0: closing).
    const LawContact moving = HertzMindlin::evaluate(p, -overlap, 1e-3, r_eff, std::sqrt(m_eff));
    const double gamma_n = -2.0 * std::sqrt(5.0 / 6.0) * beta * std::sqrt(s_n * m_eff);
    EXPECT_NEAR(moving.normal_force - c.normal_force, -gamma_n * 1e-3, 1e-9 * gamma_n * 1e-3);
  }
  // Tension cut-off: a fast separation never pulls.
  EXPECT_EQ(HertzMindlin::evaluate(p, -1e-9, -10.0, r_eff, std::sqrt(m_eff)).normal_force, 0.0);
}

// (3) In a System: a sphere resting on the floor under gravity settles at the Hertz overlap of its weight,
// m g = (4/3) E* sqrt(r) delta^(3/2) (E* of the material against a wall of its own constants). A soft
// modulus (0.1 MPa) so that the overlap (16 nm) is far above the rounding of the position.
TEST(HertzStatic, ASphereOnTheFloorRestsAtTheHertzOverlapOfItsWeight) {
  LawSettings s = hertz_settings(0.1);
  s.young_modulus_pa = 1e5;
  const double m = sphere_mass(kRadius), g = 9.81;
  const double e_star = 1e5 / (2.0 * (1.0 - kPoisson * kPoisson));
  const double overlap = std::pow(3.0 * m * g / (4.0 * e_star * std::sqrt(kRadius)), 2.0 / 3.0);
  const double s_n = 2.0 * e_star * std::sqrt(kRadius * overlap);
  const double period = 2.0 * std::numbers::pi * std::sqrt(m / s_n);
  Device dev(1);
  SystemModel model = make_model(s, period / 200);
  model.gravity = {0, 0, -g};
  ParticleStore p;
  add_particle(p, sphere(1, {0, 0, kRadius + overlap}, kRadius));  // dropped from touching the floor
  System sys(dev, model, std::move(p), {floor_wall(s)});
  sys.run(200 * 40);  // 40 periods: the damped oscillation has died out
  const double measured = kRadius - sys.particles().position[0].z;
  EXPECT_NEAR(measured / overlap, 1.0, 1e-6) << measured << " m against " << overlap << " m";
  std::printf("resting overlap %.9g m, Hertz %.9g m\n", measured, overlap);
}

// The full contact kernel under Hertz: a resting (v = 0) overlap gives the Hertz force along -n.
TEST(HertzKernel, ContactForcesComposeTheHertzNormalForce) {
  LawSettings s = hertz_settings(0.4);
  s.mu = 0.4;
  s.mu_r = 0.07;
  const ContactParams p = make_params(s);
  const double overlap = 2e-8;
  const Vec3 d{2 * kRadius - overlap, 0, 0};
  const double inv_m = 1.0 / sphere_mass(kRadius);
  const ContactKinematics c = pair_kinematics(d, norm(d), kRadius, kRadius, {}, {}, {}, {}, inv_m, inv_m);
  ContactHistory h;
  constexpr Features kHertzAll{true, true, false, NormalLaw::HertzMindlin};
  const ContactForces f = contact_forces<kHertzAll>(p, c, h, 1e-9);
  const double f_closed = 4.0 / 3.0 * e_star_like() * std::sqrt(0.5 * kRadius) * std::pow(overlap, 1.5);
  EXPECT_NEAR(f.contact.x, -f_closed, 1e-9 * f_closed);
  EXPECT_EQ(f.tangential.x, 0.0);
}

// (4) The linear law through the registry: bitwise the pre-registry kernel (5f081de's contact_forces, kept
// here as the reference) over random contacts with every term on, sticking and sliding.
namespace {
ContactForces linear_reference(const ContactParams& p, const ContactKinematics& c, ContactHistory& h,
                               double dt) {
  ContactForces out;
  if (c.gap < 0.0) {
    const double d_n = p.damping_sqrt_kn * c.sqrt_m_eff;
    const double v_n = dot(c.v_rel, c.n);
    const double f_n = normal_force(p, c.gap, v_n, d_n);
    out.normal = f_n;
    out.contact = f_n * c.n;
    const double limit = -f_n;
    if (p.mu > 0.0) {
      const Vec3 v_t = c.v_rel - v_n * c.n;
      const Vec3 f_t = history_spring_force(h.tangential, c.n, v_t, dt, p.k_t, d_n, p.mu * std::abs(limit));
      out.tangential = f_t;
      out.contact += f_t;
    }
    if (p.mu_r > 0.0) {
      const Vec3 v_r = c.r_roll * cross(c.n, c.w_rel);
      const Vec3 f_r = history_spring_force(h.rolling, c.n, v_r, dt, p.k_r, d_n, p.mu_r * std::abs(limit));
      out.rolling_moment = c.r_roll * cross(f_r, c.n);
    }
  } else {
    h = ContactHistory{};
  }
  if (p.g_cut > 0.0) out.adhesion = adhesion_force(p, c.gap, c.r_adhesion) * c.n;
  return out;
}
}  // namespace

TEST(LinearLaw, RegistryKernelIsBitwiseThePreRegistryKernel) {
  LawSettings s;
  s.gamma = 0.64e-3;
  const ContactParams p = make_params(s);
  Rng rng(13);
  auto uniform = [&](double lo, double hi) { return rng.uniform(lo, hi); };
  const double inv_m = 1.0 / sphere_mass(kRadius);
  ContactHistory h_new, h_ref;
  int compared = 0;
  for (int k = 0; k < 20000; ++k) {
    const double gap = uniform(-0.05, 0.01) * kRadius;
    const Vec3 dir{uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)};
    const Vec3 n = (1.0 / norm(dir)) * dir;
    const Vec3 d = (2 * kRadius + gap) * n;
    const Vec3 v_i{uniform(-0.1, 0.1), uniform(-0.1, 0.1), uniform(-0.1, 0.1)};
    const Vec3 w_i{uniform(-1e4, 1e4), uniform(-1e4, 1e4), uniform(-1e4, 1e4)};
    const ContactKinematics c = pair_kinematics(d, norm(d), kRadius, kRadius, v_i, {}, w_i, {}, inv_m, inv_m);
    const ContactForces a = contact_forces<Features{true, true, true, NormalLaw::Linear}>(p, c, h_new, 1e-7);
    const ContactForces b = linear_reference(p, c, h_ref, 1e-7);
    ASSERT_TRUE(same_bits(a.contact, b.contact) && same_bits(a.tangential, b.tangential) &&
                same_bits(a.rolling_moment, b.rolling_moment) && same_bits(a.adhesion, b.adhesion) &&
                same_bits(a.normal, b.normal))
        << "contact " << k;
    ASSERT_TRUE(same_bits(h_new.tangential.spring, h_ref.tangential.spring) &&
                h_new.tangential.stuck == h_ref.tangential.stuck &&
                same_bits(h_new.rolling.spring, h_ref.rolling.spring));
    compared += gap < 0.0;
  }
  EXPECT_GT(compared, 10000);
}

// (4) The dispatch: every code decodes to itself, the linear law's codes are those of the first row, and a
// System runs the instantiation of its model's features (a linear model never the Hertz one).
static_assert(std::is_same_v<NormalLawType<NormalLaw::Linear>, LinearSpringDashpot>);
static_assert(std::is_same_v<NormalLawType<NormalLaw::HertzMindlin>, HertzMindlin>);
static_assert(kFeatureCodes == 16);
static_assert([] {
  for (std::size_t c = 0; c < kFeatureCodes; ++c)
    if (feature_code(features_of_code(c)) != c) return false;
  return true;
}());
static_assert(feature_code(Features{true, true, true, NormalLaw::Linear}) < 8);

TEST(LawDispatch, ASystemRunsTheInstantiationOfItsLaw) {
  Device dev(1);
  for (NormalLaw law : {NormalLaw::Linear, NormalLaw::HertzMindlin}) {
    LawSettings s = hertz_settings(0.5);
    s.normal_law = law;
    s.mu = 0.4;
    ParticleStore p;
    add_particle(p, sphere(1, {0, 0, 0}, kRadius));
    add_particle(p, sphere(2, {3 * kRadius, 0, 0}, kRadius));
    System sys(dev, make_model(s, 1e-9), std::move(p), {});
    EXPECT_EQ(sys.dispatched_features(), (Features{true, false, false, law}));
  }
}

TEST(LawDispatch, ALinearSceneDispatchesTheLinearLawAndAHertzSceneHertz) {
  const char* scene = R"(
[[material]]
name = "ti64"
young_modulus = "110 GPa"
[powder]
count = 20
[geometry]
floor_only = true
box_x = "0.5 mm"
width_y = "0.5 mm"
[stages]
fixed_steps = 1
)";
  Simulation linear(parse_scene_string(scene, "s.toml", {}), 1);
  EXPECT_EQ(linear.system().dispatched_features().normal_law, NormalLaw::Linear);
  EXPECT_EQ(linear.info().terms.front(), "normal");
  EXPECT_TRUE(linear.system().pair_lanes());  // the linear law runs in SIMD lanes
  Simulation hertz(parse_scene_string(scene, "s.toml", {"contact.normal_law=\"hertz_mindlin\""}), 1);
  EXPECT_EQ(hertz.system().dispatched_features().normal_law, NormalLaw::HertzMindlin);
  EXPECT_EQ(hertz.info().terms.front(), "normal (hertz_mindlin)");
  EXPECT_TRUE(hertz.system().pair_lanes());  // one material: the Hertz law in SIMD lanes too
  // The Hertz time step: 0.75 x 0.22 x sqrt(m_min / S_n(delta_max)) for the lightest particle hitting a wall
  // (E* of the material against a wall of its own constants, R* = r_min, m* = m_min) at the scene's speed.
  const SceneInfo& in = hertz.info();
  double r_min = 1e300;
  for (double r : hertz.system().particles().radius) r_min = std::min(r_min, r);
  const double m_min = in.m_min_kg, v = in.impact_speed_m_s;
  const double e_star = 110e9 / (2.0 * (1.0 - 0.342 * 0.342));
  const double overlap = std::pow(15.0 * m_min * v * v / (16.0 * e_star * std::sqrt(r_min)), 0.4);
  const double s_n = 2.0 * e_star * std::sqrt(r_min * overlap);
  EXPECT_NEAR(in.k_max_n_m, s_n, 1e-9 * s_n);
  EXPECT_NEAR(in.dt_critical_s, 0.75 * 0.22 * std::sqrt(m_min / s_n), 1e-9 * in.dt_critical_s);
  EXPECT_GT(v, 0.4);  // the free fall over the 10 mm domain: sqrt(2 g 10 mm) = 0.44 m/s
}

// ---- the impact (System: two spheres head on, or a sphere on the floor)

namespace {

struct Impact {
  double contact_time_s = 0.0;
  double restitution = 0.0;
};

// Relative approach speed v0; dt = t_c / steps_per_contact. The gap's zero crossings are interpolated
// linearly between steps (the gap is nearly linear in time there: the force vanishes with the overlap).
Impact run_impact(const LawSettings& s, double v0, bool on_wall, double steps_per_contact) {
  Device dev(1);
  const double m = sphere_mass(kRadius);
  const double r_eff = on_wall ? kRadius : 0.5 * kRadius, m_eff = on_wall ? m : 0.5 * m;
  const double t_c = HertzMindlin::hertz_contact_time(e_star_like(), r_eff, m_eff, v0);
  const double dt = t_c / steps_per_contact;
  const double gap0 = 5.0 * v0 * dt;
  ParticleStore p;
  std::vector<WallBody> walls;
  if (on_wall) {
    add_particle(p, sphere(1, {0, 0, kRadius + gap0}, kRadius, {0, 0, -v0}));
    walls.push_back(floor_wall(s));
  } else {
    add_particle(p, sphere(1, {0, 0, 0}, kRadius, {0.5 * v0, 0, 0}));
    add_particle(p, sphere(2, {2 * kRadius + gap0, 0, 0}, kRadius, {-0.5 * v0, 0, 0}));
  }
  System sys(dev, make_model(s, dt), std::move(p), std::move(walls));
  auto gap = [&] {
    const ParticleStore& q = sys.particles();
    if (on_wall) return q.position[0].z - kRadius;
    const std::size_t a = q.id[0] == 1 ? 0 : 1;
    return q.position[1 - a].x - q.position[a].x - 2 * kRadius;
  };
  auto speed = [&] {
    const ParticleStore& q = sys.particles();
    if (on_wall) return q.velocity[0].z;
    const std::size_t a = q.id[0] == 1 ? 0 : 1;
    return q.velocity[1 - a].x - q.velocity[a].x;  // > 0: separating
  };
  double t_in = -1.0, t_out = -1.0, g_prev = gap(), t_prev = 0.0;
  for (int k = 0; k < 20 * static_cast<int>(steps_per_contact) + 100 && t_out < 0.0; ++k) {
    sys.step();
    const double g = gap(), t = sys.time_s();
    if (t_in < 0.0 && g < 0.0) t_in = t_prev + (t - t_prev) * g_prev / (g_prev - g);
    if (t_in >= 0.0 && g >= 0.0) t_out = t_prev + (t - t_prev) * g_prev / (g_prev - g);
    g_prev = g;
    t_prev = t;
  }
  for (int k = 0; k < 5; ++k) sys.step();  // clear of the contact: the velocity is final
  return {t_out - t_in, speed() / v0};
}

// The dimensionless impact x'' = -x^(3/2) - c sqrt(3/2) x^(1/4) x' (x = delta/delta_s with (4/3) E* sqrt(R*)
// delta_s^(5/2) = m* v0^2, s = t v0/delta_s, c = 2 sqrt(5/6)|beta|), x(0) = 0, x'(0) = 1, with the force
// clamped at zero when tension_cutoff; returns -x' when x returns to 0. It does not contain v0: the
// restitution is the same at every speed. RK4 with ds = 1e-5 (the contact lasts about 3.2).
double rk4_restitution(double restitution, bool tension_cutoff) {
  const double c = std::sqrt(5.0 / 6.0) * damping_factor(restitution) * std::sqrt(1.5);
  auto accel = [&](double x, double u) {
    const double xp = std::max(x, 0.0);
    const double a = -xp * std::sqrt(xp) - c * std::sqrt(std::sqrt(xp)) * u;
    return tension_cutoff ? std::min(0.0, a) : a;
  };
  double x = 0.0, u = 1.0;
  const double h = 1e-5;
  for (int k = 0; k < 10000000; ++k) {
    const double k1x = u, k1u = accel(x, u);
    const double k2x = u + 0.5 * h * k1u, k2u = accel(x + 0.5 * h * k1x, u + 0.5 * h * k1u);
    const double k3x = u + 0.5 * h * k2u, k3u = accel(x + 0.5 * h * k2x, u + 0.5 * h * k2u);
    const double k4x = u + h * k3u, k4u = accel(x + h * k3x, u + h * k3u);
    const double x1 = x + h / 6.0 * (k1x + 2 * k2x + 2 * k3x + k4x);
    const double u1 = u + h / 6.0 * (k1u + 2 * k2u + 2 * k3u + k4u);
    if (k > 0 && x1 <= 0.0) return -u1;  // the last step's velocity change is below h x^(3/2): negligible
    x = x1;
    u = u1;
  }
  return std::nan("");
}

}  // namespace

// (1) Elastic impact: the Hertz contact time 2.868 (m*^2/(R* E*^2 v0))^(1/5) and restitution 1, head on and
// against the floor, over two decades of speed. dt = t_c/200: the zero crossings are interpolated, so the
// error is the integrator's O((dt/t_c)^2) ~ 2.5e-5 plus the rounding of 2.868 (the exact constant is
// 2.86827, 9e-5 above): 5e-4 bounds both and catches a wrong power or factor in E*, R* or m* (each >= 10 %).
TEST(HertzImpact, ElasticContactTimeIsHertzAndRestitutionIsOne) {
  const LawSettings s = hertz_settings(1.0);
  for (bool on_wall : {false, true})
    for (double v0 : {0.01, 0.1, 1.0}) {
      const Impact r = run_impact(s, v0, on_wall, 200);
      const double m = sphere_mass(kRadius);
      const double t_c =
          2.868 * std::pow((on_wall ? m * m : 0.25 * m * m) /
                               ((on_wall ? kRadius : 0.5 * kRadius) * e_star_like() * e_star_like() * v0),
                           0.2);
      const double err = r.contact_time_s / t_c - 1.0;
      EXPECT_LT(std::abs(err), 5e-4) << (on_wall ? "wall" : "pair") << " v0 = " << v0 << ": t_c "
                                     << r.contact_time_s << " s, Hertz " << t_c << " s";
      EXPECT_NEAR(r.restitution, 1.0, 1e-4) << (on_wall ? "wall" : "pair") << " v0 = " << v0;
      std::printf("elastic %s v0 = %g m/s: t_c = %.6g s (Hertz %.6g s, error %+.2e), e = %.8f\n",
                  on_wall ? "wall" : "pair", v0, r.contact_time_s, t_c, err, r.restitution);
    }
}

// (2) Damped impact: the restitution is the same over three decades of speed (Tsuji-type damping,
// gamma ~ sqrt(S_n) ~ delta^(1/4)) and equals the RK4 integration of the dimensionless equation. dt =
// t_c/1000: the damping acts on half-step velocities (physics.md section 6), an O(dt/t_c) error, 2e-4 here;
// 1e-3 is the bound. Without the tension cut-off (LIGGGHTS' default) LIGGGHTS' coefficient gives the nominal
// e exactly (the RK4 value agrees with e to 1e-6); with it (spreadsim's default) the clamped end of the
// contact returns more: 0.55 for e = 0.5, 0.25 for e = 0.1.
TEST(HertzImpact, DampedRestitutionIsIndependentOfSpeedAndMatchesTheDimensionlessEquation) {
  for (bool cutoff : {false, true})
    for (double e : {0.9, 0.5, 0.1}) {
      const double e_rk4 = rk4_restitution(e, cutoff);
      if (!cutoff) {
        EXPECT_NEAR(e_rk4, e, 1e-5) << "RK4 without cut-off, e = " << e;
      }
      LawSettings s = hertz_settings(e);
      s.tension_cutoff = cutoff;
      for (bool on_wall : {false, true})
        for (double v0 : {1e-3, 1e-2, 1e-1, 1.0}) {
          const Impact r = run_impact(s, v0, on_wall, 1000);
          EXPECT_NEAR(r.restitution, e_rk4, 1e-3)
              << "e = " << e << (on_wall ? " wall" : " pair") << " v0 = " << v0 << " cut-off " << cutoff;
          std::printf("damped e = %.2f, tension cut-off %d, %s v0 = %g m/s: restitution %.6f (RK4 %.6f)\n", e,
                      cutoff, on_wall ? "wall" : "pair", v0, r.restitution, e_rk4);
        }
      if (cutoff) {
        EXPECT_GT(e_rk4, e + 1e-3) << "the cut-off returns more than the nominal e = " << e;
      }
    }
}

// The Hertz time step (runtime/setup/contact_table's critical_time_step): the impact it is built on (the
// particle hitting a wall at the scene's speed) is resolved by it, elastic: restitution 1 and the Hertz
// contact time within the interpolation error of the few steps the contact then has.
TEST(HertzImpact, TheRuleTimeStepResolvesItsDefiningImpact) {
  const LawSettings s = hertz_settings(1.0);
  const double m = sphere_mass(kRadius);
  const SystemModel model = make_model(s, 1.0);  // its pair table and features
  for (double v : {0.05, 0.5, 5.0}) {
    // No friction here: f = 0.34 (0.22 with tangential contact gives 1.5 x more steps per contact).
    const TimeStepLimit limit =
        critical_time_step(model.features, model.pair_params, {floor_wall(s)}, {m, kRadius, v});
    const double t_c = HertzMindlin::hertz_contact_time(e_star_like(), kRadius, m, v);
    const Impact r = run_impact(s, v, true, t_c / limit.dt_critical_s);
    std::printf("rule dt at v = %g m/s: t_c / dt = %.1f, restitution %.6f, contact time error %+.2e\n", v,
                t_c / limit.dt_critical_s, r.restitution, r.contact_time_s / t_c - 1.0);
    EXPECT_EQ(limit.factor, 0.34);
    EXPECT_GT(t_c / limit.dt_critical_s, 15.0);
    EXPECT_NEAR(r.restitution, 1.0, 2e-3) << v;
    EXPECT_NEAR(r.contact_time_s / t_c, 1.0, 1e-2) << v;
  }
}

// ---- scene keys (5)

namespace {
std::string scene_error(const std::string& text, const std::vector<std::string>& sets = {}) {
  try {
    parse_scene_string(text, "hertz.toml", sets);
  } catch (const SceneError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(HertzScene, BadKeysAreRefusedWithTheirLocation) {
  // An unknown law, with a suggestion.
  std::string m = scene_error("[contact]\nnormal_law = \"hertz_mindln\"\n");
  EXPECT_NE(m.find("hertz.toml:2:14: error: contact.normal_law: unknown value 'hertz_mindln', did you mean "
                   "'hertz_mindlin'? (allowed: linear, hertz_mindlin)"),
            std::string::npos)
      << m;
  // Hertz without a Young's modulus: at the material's table.
  m = scene_error("[[material]]\nname = \"ti64\"\n[contact]\nnormal_law = \"hertz_mindlin\"\n");
  EXPECT_NE(m.find("hertz.toml:1:1: error: material.ti64.young_modulus: missing"), std::string::npos) << m;
  // The implicit default material: at the law's key.
  m = scene_error("[contact]\nnormal_law = \"hertz_mindlin\"\n");
  EXPECT_NE(m.find("hertz.toml:2:14: error: material.ti64.young_modulus: missing"), std::string::npos) << m;
  // Out of range and of the wrong dimension.
  m = scene_error("[[material]]\nname = \"ti64\"\nyoung_modulus = -1.0\n");
  EXPECT_NE(m.find("hertz.toml:3:17: error: material.ti64.young_modulus: value -1 Pa is out of range "
                   "(allowed: > 0 Pa)"),
            std::string::npos)
      << m;
  m = scene_error("[[material]]\nname = \"ti64\"\nyoung_modulus = \"110 mm\"\n");
  EXPECT_NE(m.find("hertz.toml:3:17: error: material.ti64.young_modulus:"), std::string::npos) << m;
  EXPECT_NE(m.find("a pressure"), std::string::npos) << m;
  // A surface's elastic constants.
  m = scene_error("[geometry.substrate]\npoisson_ratio = 0.7\n");
  EXPECT_NE(m.find("hertz.toml:2:17: error: geometry.substrate.poisson_ratio: value 0.7 is out of range"),
            std::string::npos)
      << m;
  // An unknown key of [contact].
  m = scene_error("[contact]\nnormal_lav = \"linear\"\n");
  EXPECT_NE(
      m.find(
          "hertz.toml:2:1: error: contact.normal_lav: unknown key 'normal_lav', did you mean 'normal_law'?"),
      std::string::npos)
      << m;
  // From an override.
  m = scene_error("", {"contact.normal_law=hertz_mindlin"});
  EXPECT_NE(
      m.find("override 'contact.normal_law=hertz_mindlin': error: material.ti64.young_modulus: missing"),
      std::string::npos)
      << m;
  // And the good keys parse.
  const SceneSpec ok = parse_scene_string(
      "[[material]]\nname = \"ti64\"\nyoung_modulus = \"110 GPa\"\n[contact]\nnormal_law = "
      "\"hertz_mindlin\"\n"
      "[geometry.substrate]\nyoung_modulus = \"200 GPa\"\npoisson_ratio = 0.3\n",
      "hertz.toml", {});
  EXPECT_EQ(ok.contact.normal_law, NormalLaw::HertzMindlin);
  EXPECT_EQ(ok.materials.front().young_modulus_pa, 110e9);
  EXPECT_EQ(ok.geometry.substrate.young_modulus_pa.value_or(0.0), 200e9);
  EXPECT_EQ(ok.geometry.substrate.poisson_ratio.value_or(0.0), 0.3);
}

// A wall's own elastic constants enter E* and G* (the surface keys), the material's otherwise.
TEST(HertzScene, WallModuliComeFromTheSurfaceOrTheMaterial) {
  MaterialSpec m;
  m.young_modulus_pa = kYoung;
  m.poisson_ratio = kPoisson;
  SurfaceSpec own;
  const ContactSettings hertz{NormalLaw::HertzMindlin, 0.0, true};
  EXPECT_NEAR(wall_contact_params(m, own, hertz).effective_young_pa, e_star_like(), 1e-6 * e_star_like());
  SurfaceSpec steel = own;
  steel.young_modulus_pa = 200e9;
  steel.poisson_ratio = 0.3;
  const double e_steel = 1.0 / ((1 - kPoisson * kPoisson) / kYoung + (1 - 0.09) / 200e9);
  EXPECT_NEAR(wall_contact_params(m, steel, hertz).effective_young_pa, e_steel, 1e-6 * e_steel);
}
