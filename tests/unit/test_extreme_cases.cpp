// Extreme parameters and degenerate configurations: stiff contacts and the time-step guard, the
// corners of the study's parameter space, extreme tool kinematics, tiny and singular particle sets, adhesion
// at the auto dt, and NaN detection. Small scenes (Simulation + parse_scene_string) or the System directly.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>

#include "../support/dem_fixture.hpp"
#include "runtime/run/simulation.hpp"
#include "runtime/scene/scene_parser.hpp"

using namespace spreadsim;
using namespace spreadsim::testing;

namespace {

constexpr double kPi = std::numbers::pi;
const double kR = 13.5e-6;
constexpr double kGamma0 = 0.08e-3;  // J/m^2, the study's unit of surface energy

// A periodic floor-only box (0.15 mm x 0.15 mm) with explicit particles and a fixed step count.
std::string floor_scene(const std::string& particles, const std::string& material,
                        const std::string& numerics, long steps, double box = 0.15e-3) {
  std::ostringstream os;
  os.precision(17);
  os << "[scene]\nname = \"extreme\"\n[[material]]\nname = \"ti64\"\n"
     << material << "\n"
     << "[geometry]\nfloor_only = true\nbox_x = " << box << "\nwidth_y = " << box << "\n"
     << "[stages]\nfixed_steps = " << steps << "\n[packing]\nbin_size = " << box << "\n[numerics]\n"
     << numerics << "\n"
     << particles;
  return os.str();
}

std::string particle(Vec3 x, double r, Vec3 v = {}) {
  std::ostringstream os;
  os.precision(17);
  os << "[[particle]]\nposition = [" << x.x << ", " << x.y << ", " << x.z << "]\nradius = " << r
     << "\nvelocity = [" << v.x << ", " << v.y << ", " << v.z << "]\n";
  return os.str();
}

bool all_finite(const System& sys) {
  const auto& p = sys.particles();
  for (std::size_t i = 0; i < p.size(); ++i)
    if (!is_finite(p.position[i]) || !is_finite(p.velocity[i]) || !is_finite(p.angular_velocity[i]))
      return false;
  return true;
}

// Kinetic plus gravitational potential energy (z up, g along -z).
double mechanical_energy(const System& sys) {
  const auto& p = sys.particles();
  double e = sys.kinetic_energy_j();
  for (std::size_t i = 0; i < p.size(); ++i)
    e -= (1.0 / p.inv_mass[i]) * sys.model().gravity.z * p.position[i].z;
  return e;
}

// Eight particles on a 2 x 2 x 2 lattice above the floor, some moving at 0.1 m/s towards each other.
std::string eight_particles() {
  std::string s;
  int k = 0;
  for (int iz = 0; iz < 2; ++iz)
    for (int iy = 0; iy < 2; ++iy)
      for (int ix = 0; ix < 2; ++ix, ++k) {
        const Vec3 x{30e-6 + 40e-6 * ix + 3e-6 * iz, 30e-6 + 40e-6 * iy, 20e-6 + 35e-6 * iz};
        const Vec3 v{ix ? -0.1 : 0.1, (k % 3) * 0.02, iz ? -0.1 : 0.0};
        s += particle(x, kR, v);
      }
  return s;
}

}  // namespace

// Contact stiffness x1000 (340 N/m). The explicit dt that the default stiffness accepts (its auto dt,
// 0.75 x 0.22 x sqrt(m/k) = 1.9 us) is refused with an InputError naming the stable limit; with
// dt = "auto" the step scales as 1/sqrt(1000) (exactly: same masses, k x 1000), and 8 particles colliding at
// 0.1 m/s and falling onto the floor stay finite, their overlap stays below 2 v sqrt(m_eff/k) (the undamped
// impact's peak overlap v sqrt(m_eff/k) with a factor 2 for the wall, m_eff = m), and the mechanical energy
// never exceeds its start (+1e-6 relative for the O((w dt)^2) energy wobble of Verlet inside a contact).
TEST(StiffContacts, RefusedAtExplicitDtAndStableAtAutoDt) {
  const std::string soft = "stiffness = 0.34", stiff = "stiffness = 340.0";
  Simulation base(parse_scene_string(floor_scene(eight_particles(), soft, "dt = \"auto\"", 10), "base.toml"));
  const double dt_default = base.info().dt_s;
  EXPECT_NEAR(dt_default, 0.75 * 0.22 * std::sqrt(sphere_mass(kR) / 0.34), 1e-12 * dt_default);
  std::ostringstream explicit_dt;
  explicit_dt.precision(17);
  explicit_dt << "dt = " << dt_default;
  // the default stiffness accepts it
  EXPECT_NO_THROW(
      Simulation(parse_scene_string(floor_scene(eight_particles(), soft, explicit_dt.str(), 10), "a")));
  try {
    Simulation s(
        parse_scene_string(floor_scene(eight_particles(), stiff, explicit_dt.str(), 10), "stiff.toml"));
    ADD_FAILURE() << "stiff contacts at dt = " << dt_default << " s were accepted";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("stable limit"), std::string::npos) << msg;
    std::ostringstream lim;
    lim << dt_default / std::sqrt(1000.0);
    EXPECT_NE(msg.find(lim.str().substr(0, 4)), std::string::npos) << msg << " (limit " << lim.str() << ")";
  }
  Simulation sim(
      parse_scene_string(floor_scene(eight_particles(), stiff, "dt = \"auto\"", 20000), "stiff.toml"));
  EXPECT_NEAR(sim.info().dt_s, dt_default / std::sqrt(1000.0), 1e-12 * dt_default);
  const double e0 = mechanical_energy(sim.system());
  const double m = sphere_mass(kR);
  const double overlap_bound = 2.0 * 0.2 * std::sqrt(m / 340.0);  // relative speed 0.2 m/s at most
  double worst_overlap = 0.0, worst_e = -1e300;
  for (int chunk = 0; chunk < 100; ++chunk) {
    sim.advance_steps(200);
    ASSERT_TRUE(all_finite(sim.system()));
    worst_overlap = std::max(worst_overlap, sim.system().max_overlap_fraction() * kR);
    worst_e = std::max(worst_e, mechanical_energy(sim.system()));
  }
  EXPECT_TRUE(sim.done());
  EXPECT_LT(worst_overlap, overlap_bound);
  EXPECT_LE(worst_e, e0 * (1.0 + 1e-6));
  EXPECT_LT(sim.system().kinetic_energy_j(), 0.5 * sim.system().kinetic_energy_j() + e0);  // finite, sane
}

// Corners of the parameter space: surface energy 0 and 32 gamma0, friction 0 and 1, rolling friction 0 and
// the default 0.07. 40 particles of the study's powder fall from their grid (5 layers, 0.46 mm) onto the
// floor and settle for 30 ms. Checks: no NaN; overlap below 0.1 r (the guard is 0.5; gravity + adhesion need
// F/k ~ 1e-6 r to 3e-2 r); kinetic energy decays below 5 % of its peak (not further: without friction or
// rolling friction a particle sliding or rolling on the flat floor keeps its horizontal energy, only
// collisions remove it: measured 3 % frictionless, 0.5 % with mu = 1 and mu_r = 0, < 1e-5 cohesive); kinetic
// + gravitational energy never exceeds its start without adhesion (1e-9 relative: measured equal to the
// start), and with adhesion by no more than the adhesion work bound (F_a <= F_po over at most g_cut + overlap
// per interacting pair).
struct Corner {
  double gamma, mu, mu_r;
};
class ParameterCorners : public ::testing::TestWithParam<Corner> {};

TEST_P(ParameterCorners, CohesiveBedSettles) {
  const Corner c = GetParam();
  std::ostringstream mat;
  mat << "surface_energy = " << c.gamma << "\nfriction = " << c.mu << "\nrolling_friction = " << c.mu_r;
  std::string text = floor_scene("[powder]\ncount = 40\n", mat.str(), "dt = \"auto\"", 1, 0.3e-3);
  text.replace(text.find("fixed_steps = 1"), 15, "settle_max_time = 0.03\nsettle_kinetic_energy = 1e-30");
  Simulation sim(parse_scene_string(text, "corner.toml"));
  const System& sys = sim.system();
  ASSERT_EQ(sys.particles().size(), 40u);
  const double e0 = mechanical_energy(sys);
  double ke_peak = 0.0, e_max = -1e300, worst_overlap = 0.0;
  std::size_t pairs_max = 0;
  while (!sim.done()) {
    sim.advance_steps(100);
    ASSERT_TRUE(all_finite(sys));
    ke_peak = std::max(ke_peak, sys.kinetic_energy_j());
    e_max = std::max(e_max, mechanical_energy(sys));
    worst_overlap = std::max(worst_overlap, sys.max_overlap_fraction());
    pairs_max = std::max(pairs_max, sys.pair_count());
  }
  EXPECT_GT(sys.time_s(), 0.0299);
  // The list only changes at a rebuild, so every length sampled here is one the maximum has seen.
  EXPECT_GE(sys.pair_count_max(), pairs_max);
  EXPECT_GE(sys.pair_count_max(), sys.pair_count());
  EXPECT_EQ(sys.removed_count(), 0u);
  EXPECT_LT(worst_overlap, 0.1);
  EXPECT_GT(ke_peak, 0.0);
  EXPECT_LT(sys.kinetic_energy_j(), 0.05 * ke_peak) << "peak " << ke_peak;
  if (c.gamma == 0.0) {
    EXPECT_LE(e_max, e0 + 1e-9 * std::abs(e0));
  } else {
    // adhesion work: at most F_po (g_cut + deepest overlap) per interacting pair or wall contact (F_a <=
    // F_po); g_cut = 0.01 r_med = 0.135 um, doubled for margin
    const double r_max = 44e-6;
    const double f_po = 4.0 * kPi * c.gamma * r_max;
    const double w_max = static_cast<double>(pairs_max + 40) * f_po * (6.75e-8 * 2 + worst_overlap * r_max);
    EXPECT_LE(e_max, e0 + w_max);
  }
}

INSTANTIATE_TEST_SUITE_P(Extremes, ParameterCorners,
                         ::testing::Values(Corner{0.0, 0.0, 0.0}, Corner{0.0, 1.0, 0.0},
                                           Corner{32 * kGamma0, 0.0, 0.0}, Corner{32 * kGamma0, 1.0, 0.0},
                                           Corner{0.0, 1.0, 0.07}, Corner{32 * kGamma0, 1.0, 0.07}),
                         [](const auto& info) {
                           const Corner c = info.param;
                           return std::string(c.gamma > 0 ? "Gamma32" : "Gamma0") +
                                  (c.mu > 0 ? "_Mu1" : "_Mu0") + (c.mu_r > 0 ? "_MuR007" : "_MuR0");
                         });

// Extreme tool kinematics: a 5 mm roller (125-gon, mu = 0.8 surface) at 50 mm/s over a heap of 18 particles
// (3 columns of 6, 0.16 mm high, gap 0.1 mm), for 16 ms. Motions: -1000 rpm; oscillation 0.08 deg at 11.9
// kHz; translation only; 10 deg at 0.955 Hz. The fastest wall point moves at u = |V| + (|omega| + 2 pi f A)
// R. A particle struck by a wall point of speed u leaves at most at (1 + e) u <= 2 u, and friction drags a
// contact point to at most u; gravity adds g t = 0.16 m/s: particle speeds must stay below 2 u + g t (a chain
// of particles relays no more than the wall's speed with e < 1).
struct ToolCase {
  const char* name;
  double omega, amplitude, frequency;
};
class ExtremeTools : public ::testing::TestWithParam<ToolCase> {};

TEST_P(ExtremeTools, RunsWithBoundedParticleSpeeds) {
  const ToolCase tc = GetParam();
  LawSettings s;
  s.gamma = 0.64e-3;
  const double m = sphere_mass(kR);
  SystemModel model = make_model(s, 0.75 * 0.22 * std::sqrt(m / s.k_n));
  model.gravity = {0.0, 0.0, -9.81};
  model.box.periodic = {false, true, false};
  model.box.length = {0.0, 0.1e-3, 0.0};
  ParticleStore p;
  std::uint64_t id = 1;
  for (int col = 0; col < 3; ++col)
    for (int layer = 0; layer < 6; ++layer)
      add_particle(
          p, sphere(id++, {0.3e-3 + col * 28e-6 + 0.5e-6 * layer, 0.05e-3 + 1e-6 * col, kR + layer * 27.5e-6},
                    kR));
  const double D = 5e-3, R = 0.5 * D, V = 0.05;
  WallBody tool;
  tool.name = "roller";
  tool.shape = WallShape::RegularPolygon;
  tool.radius_m = R;
  tool.vertices = walls::roller_polygon(D, 125);
  tool.centre0 = {0.3e-3 - 0.6e-3, 0.0, walls::roller_axis_z(0.0, 0.1e-3, D)};  // touching the heap's top
  tool.motion_kind = WallMotionKind::Tool;
  tool.motion = {{V, 0.0, 0.0}, 0.0, 0.0, tc.omega, tc.amplitude, tc.frequency};
  tool.motion_start_s = 0.0;
  LawSettings ts = s;
  ts.mu = 0.8;
  tool.params = {make_params(ts)};
  tool.adhesive = true;
  Device dev(2);
  System sys(dev, model, std::move(p), {floor_wall(s), tool});
  const double u = V + (std::abs(tc.omega) + 2.0 * kPi * tc.frequency * tc.amplitude) * R;
  const double t_end = 16e-3;  // the axis travels 0.8 mm, past the heap
  const double bound = 2.0 * u + 9.81 * t_end;
  double v_max = 0.0;
  while (sys.time_s() < t_end) {
    sys.run(50);
    ASSERT_TRUE(all_finite(sys));
    for (const Vec3& v : sys.particles().velocity) v_max = std::max(v_max, norm(v));
  }
  EXPECT_GT(sys.walls()[1].centre.x, 0.4e-3);  // the roller passed over the heap
  EXPECT_LT(v_max, bound) << "u = " << u;
  EXPECT_GT(v_max, 0.1 * V);  // and did push it
  RecordProperty("v_max_over_u", std::to_string(v_max / u));
}

INSTANTIATE_TEST_SUITE_P(StudyExtremes, ExtremeTools,
                         ::testing::Values(ToolCase{"Minus1000rpm", walls::rpm_to_rad_s(-1000.0), 0.0, 0.0},
                                           ToolCase{"Osc11900Hz_0p08deg", 0.0, walls::deg_to_rad(0.08),
                                                    11.9e3},
                                           ToolCase{"TranslationOnly", 0.0, 0.0, 0.0},
                                           ToolCase{"Osc0p955Hz_10deg", 0.0, walls::deg_to_rad(10.0), 0.955}),
                         [](const auto& info) { return std::string(info.param.name); });

// A single particle: free fall in a floor-only scene is the exact parabola (Verlet is exact for constant
// force).
TEST(Degenerate, SingleParticleFreeFallExact) {
  const Vec3 x0{50e-6, 60e-6, 1e-3}, v0{0.01, -0.02, 0.03};
  Simulation sim(parse_scene_string(floor_scene(particle(x0, kR, v0), "", "dt = 1e-6", 400), "one.toml"));
  sim.run();
  ASSERT_TRUE(sim.done());
  const double t = sim.system().time_s();
  EXPECT_NEAR(t, 400e-6, 1e-15);
  const Vec3 x = sim.system().particles().position[0];
  EXPECT_NEAR(x.x, x0.x + v0.x * t, 1e-17);
  EXPECT_NEAR(x.y, x0.y + v0.y * t, 1e-17);
  EXPECT_NEAR(x.z, x0.z + v0.z * t - 0.5 * 9.81 * t * t, 1e-16);
  EXPECT_NEAR(sim.system().particles().velocity[0].z, v0.z - 9.81 * t, 1e-15);
}

// No particles: the scene builds, runs its steps and evaluates an empty field (H = 0, packing fraction 0).
// A scene without particles has nothing to simulate: refused at set-up, not run to an empty field.
TEST(Degenerate, NoParticlesIsRefused) {
  try {
    Simulation sim(parse_scene_string(floor_scene("", "", "dt = \"auto\"", 20, 0.2e-3), "empty.toml"));
    FAIL() << "a scene without particles was built";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("nothing to simulate"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("empty.toml"), std::string::npos) << e.what();
  }
}

// All particles in one cell: a cluster of 6 small spheres (r = 4 um, one 20 um sphere elsewhere sets the cell
// size) with velocities, zero gravity, no walls touched. Every pair of the cluster is in the neighbour list,
// and the total momentum is conserved to rounding (pair forces are equal and opposite) through the
// collisions.
TEST(Degenerate, AllParticlesInOneCell) {
  LawSettings s;
  SystemModel model = make_model(s, 1e-7);
  ParticleStore p;
  const double r = 4e-6;
  const Vec3 c{100e-6, 100e-6, 100e-6};
  const Vec3 off[6] = {{0, 0, 0},      {8.2e-6, 0, 0},      {0, 8.3e-6, 0},
                       {0, 0, 8.4e-6}, {8.1e-6, 8.2e-6, 0}, {0, 8e-6, 8.5e-6}};
  for (int k = 0; k < 6; ++k)
    add_particle(p,
                 sphere(k + 1, c + off[k], r, {0.01 * (k % 2 ? 1 : -1), 0.005 * (k - 2), 0.003 * (3 - k)}));
  add_particle(p, sphere(7, {400e-6, 100e-6, 100e-6}, 20e-6));
  Device dev(2);
  System sys(dev, model, std::move(p), {});
  // every pair within the neighbour reach r_i + r_j + skin is listed (brute force over the cluster)
  std::size_t within = 0;
  for (int a = 0; a < 6; ++a)
    for (int b = a + 1; b < 6; ++b) within += norm(off[a] - off[b]) < 2 * r + model.skin_m;
  EXPECT_GE(within, 6u);
  EXPECT_EQ(sys.pair_count(), within);
  auto momentum = [&] {
    Vec3 sum{};
    for (std::size_t i = 0; i < sys.particles().size(); ++i)
      sum += (1.0 / sys.particles().inv_mass[i]) * sys.particles().velocity[i];
    return sum;
  };
  const Vec3 p0 = momentum();
  const double scale = sphere_mass(r) * 0.01;
  std::size_t contacts = 0;
  for (int k = 0; k < 40; ++k) {
    sys.run(100);
    ASSERT_TRUE(all_finite(sys));
    contacts = std::max(contacts, sys.contact_count());
    const Vec3 dp = momentum() - p0;
    EXPECT_LT(norm(dp), 1e-12 * scale);
  }
  EXPECT_GT(contacts, 0u);
  EXPECT_LT(sys.max_overlap_fraction(), 0.5);
}

// Particles exactly on the periodic boundary (L = 0.15 mm): A at x = 0, B at x = L fall vertically onto the
// floor (x stays on the boundary, modulo L); C at x = L and D at x = 2r - 0.2 um overlap across the boundary
// and push each other apart along x with equal and opposite momenta (equal masses: v_C.x = -v_D.x to
// rounding).
TEST(Degenerate, ParticlesOnThePeriodicBoundary) {
  const double L = 0.15e-3;
  std::string parts = particle({0.0, 20e-6, 40e-6}, kR) + particle({L, 70e-6, 40e-6}, kR) +
                      particle({L, 120e-6, 100e-6}, kR) + particle({2 * kR - 0.2e-6, 120e-6, 100e-6}, kR);
  Simulation sim(parse_scene_string(floor_scene(parts, "", "dt = \"auto\"", 8000, L), "periodic.toml"));
  sim.run();
  ASSERT_TRUE(sim.done());
  const System& sys = sim.system();
  ASSERT_TRUE(all_finite(sys));
  ASSERT_EQ(sys.particles().size(), 4u);
  const auto& q = sys.particles();
  const double m = sphere_mass(kR);
  auto by_id = [&](std::uint64_t id) {
    for (std::size_t i = 0; i < q.size(); ++i)
      if (q.id[i] == id) return i;
    return std::size_t{0};
  };
  for (std::uint64_t id : {1u, 2u}) {
    const std::size_t i = by_id(id);
    const double dx = std::remainder(q.position[i].x, L);
    EXPECT_LT(std::abs(dx), 1e-18) << "particle " << id;
    EXPECT_GE(q.position[i].x, 0.0);
    EXPECT_LT(q.position[i].x, L);
    // resting on the floor (default wall surface energy 0.64 mJ/m^2): overlap (m g + 4 pi gamma r) / k_n, to
    // 1e-3
    const double overlap = (m * 9.81 + 4.0 * kPi * 0.64e-3 * kR) / 0.34;
    EXPECT_NEAR(q.position[i].z, kR - overlap, 1e-3 * overlap) << "particle " << id;
  }
  const std::size_t ic = by_id(3), id_ = by_id(4);
  EXPECT_NEAR(q.velocity[ic].x, -q.velocity[id_].x, 1e-12 * std::abs(q.velocity[id_].x) + 1e-25);
  // The overlap across the boundary was pushed out: their minimum-image distance is now at least the start's
  // (they may end at rest in adhesive contact, so the sign of a ~1e-32 m/s velocity is not a test).
  const double dx = std::remainder(q.position[id_].x - q.position[ic].x, L);
  EXPECT_GT(dx, 2 * kR - 0.2e-6);
}

// A particle pressed (gravity +z) against the bottom vertex of a static 125-gon: vertex 0 is exactly (0, -R),
// so the contact normal is exactly vertical and the particle stays on the axis line x = 0; it comes to rest
// at the overlap m g / k_n below the vertex.
TEST(Degenerate, ParticleOnARollerVertex) {
  LawSettings s;
  const double D = 5e-3, R = 0.5 * D;
  SystemModel model = make_model(s, 1e-6);
  model.gravity = {0.0, 0.0, 9.81};
  model.box.periodic = {false, true, false};
  model.box.length = {0.0, 0.1e-3, 0.0};
  ParticleStore p;
  add_particle(p, sphere(1, {0.0, 0.05e-3, -R - kR - 0.1e-6}, kR));
  WallBody w;
  w.name = "roller";
  w.shape = WallShape::RegularPolygon;
  w.radius_m = R;
  w.vertices = walls::roller_polygon(D, 125);
  w.params = {make_params(s)};
  Device dev(1);
  System sys(dev, model, std::move(p), {w});
  sys.run(5000);
  ASSERT_TRUE(all_finite(sys));
  const Vec3 x = sys.particles().position[0];
  EXPECT_EQ(x.x, 0.0);
  const double m = sphere_mass(kR);
  EXPECT_NEAR(x.z, -R - kR + m * 9.81 / s.k_n, 1e-3 * m * 9.81 / s.k_n);
  EXPECT_LT(norm(sys.particles().velocity[0]), 1e-9);
  WallHit hit[4];
  ASSERT_EQ(wall_hits(sys.walls()[0], x, kR, 0.0, hit), 1);
  EXPECT_EQ(hit[0].point.x, 0.0);
  EXPECT_EQ(hit[0].point.z, -R);
}

// Touching two walls at once: in the spreading geometry a particle in the corner of the reservoir between the
// piston top (z = -depth) and the substrate block's face (x = 0, the reservoir's front wall), with gravity
// tilted by 30 degrees towards +x and frictionless surfaces. At rest the substrate carries the x component of
// the weight and the piston the z component: loads (m g_x, 0, 0) and (0, 0, m g_z) to 1e-3 (a settled
// particle).
TEST(Degenerate, ParticleTouchingTwoWalls) {
  const double depth = 0.3e-3;
  const double gx = 9.81 * 0.5, gz = -9.81 * std::sqrt(3.0) / 2;
  std::ostringstream os;
  os.precision(17);
  os << "[scene]\nname = \"corner\"\n[geometry]\nwidth_y = 0.1e-3\nreservoir_length = "
        "0.5e-3\nreservoir_depth = "
     << depth << "\nbed_length = 1e-3\ndomain_top_z = 1e-3\n"
     << "[geometry.substrate]\nfriction = 0.0\nrolling_friction = 0.0\nsurface_energy = 0.0\n"
     << "[geometry.walls]\nfriction = 0.0\nrolling_friction = 0.0\nsurface_energy = 0.0\n"
     << "[packing]\nwindow_start = 0.0\nwindow_length = 1e-3\n"
     << "[stages]\nfixed_steps = 20000\n[numerics]\ngravity = [" << gx << ", 0, " << gz << "]\n"
     << particle({-kR - 0.5e-6, 50e-6, -depth + kR + 0.5e-6}, kR);
  Simulation sim(parse_scene_string(os.str(), "corner.toml"));
  sim.run();
  ASSERT_TRUE(sim.done());
  const System& sys = sim.system();
  ASSERT_TRUE(all_finite(sys));
  const double m = sphere_mass(kR);
  std::size_t sub = 99, piston = 99;
  for (std::size_t b = 0; b < sys.walls().size(); ++b) {
    if (sys.walls()[b].name == "substrate") sub = b;
    if (sys.walls()[b].name == "piston") piston = b;
  }
  ASSERT_LT(sub, 99u);
  ASSERT_LT(piston, 99u);
  const Vec3 ls = sys.wall_loads()[sub].force, lp = sys.wall_loads()[piston].force;
  EXPECT_NEAR(ls.x, m * gx, 1e-3 * m * 9.81);
  EXPECT_NEAR(ls.z, 0.0, 1e-3 * m * 9.81);
  EXPECT_NEAR(lp.z, m * gz, 1e-3 * m * 9.81);
  EXPECT_NEAR(lp.x, 0.0, 1e-3 * m * 9.81);
  const Vec3 x = sys.particles().position[0];
  EXPECT_NEAR(x.x, -kR + m * gx / 0.34, 1e-3 * m * 9.81 / 0.34);
  EXPECT_NEAR(x.z, -depth + kR + m * gz / 0.34, 1e-3 * m * 9.81 / 0.34);
}

// An adhesive pair (32 gamma0) resting in contact, zero gravity, at the auto dt. The adhesion law's largest
// gradient A R/(3 g0^3) (info().adhesion_stiffness_max_n_m) is ~100 k_n, and dt x sqrt(k_adh / m_eff) > 2
// (the Verlet limit): if that gradient acted in contact the pair would blow up. In contact the adhesion force
// is the constant F_po = 4 pi gamma R_eff, so the pair oscillates about delta_eq = F_po / k_n and settles
// there. Checks: finite; overlap <= 2 delta_eq (the undamped peak from rest at gap 0) + 1 %; final overlap
// delta_eq to 1e-3.
TEST(Adhesion, AdhesivePairInContactIsStableAtAutoDt) {
  const double gamma = 32 * kGamma0;
  std::ostringstream mat;
  mat << "surface_energy = " << gamma;
  const std::string parts =
      particle({50e-6, 75e-6, 100e-6}, kR) + particle({50e-6 + 2 * kR, 75e-6, 100e-6}, kR);
  Simulation sim(parse_scene_string(
      floor_scene(parts, mat.str(), "dt = \"auto\"\ngravity = [0, 0, 0]", 20000), "pair.toml"));
  const SceneInfo& info = sim.info();
  const double m_eff = 0.5 * sphere_mass(kR);
  EXPECT_GT(info.adhesion_stiffness_max_n_m, 30.0 * 0.34);
  EXPECT_GT(info.dt_s * std::sqrt(info.adhesion_stiffness_max_n_m / m_eff), 2.0);
  const double f_po = 4.0 * kPi * gamma * 0.5 * kR;
  const double delta_eq = f_po / 0.34;
  double worst = 0.0;
  while (!sim.done()) {
    sim.advance_steps(100);
    ASSERT_TRUE(all_finite(sim.system()));
    worst = std::max(worst, sim.system().max_overlap_fraction() * kR);
  }
  const auto& q = sim.system().particles();
  const double overlap = 2 * kR - norm(q.position[1] - q.position[0]);
  EXPECT_GT(worst, delta_eq);
  EXPECT_LE(worst, 2.01 * delta_eq);
  EXPECT_NEAR(overlap, delta_eq, 1e-3 * delta_eq);
}

namespace {

// Three particles in a row (ids 1..3, 1 and 2 within each other's neighbour reach, 3 far away); the particle
// with stable id `bad` gets a NaN velocity. The next step must raise NumericalFailure naming "particle id
// <bad>" and NaN.
std::string nan_message(std::uint64_t bad) {
  LawSettings s;
  SystemModel model = make_model(s, 1e-7);
  ParticleStore p;
  add_particle(p, sphere(1, {0, 0, 0}, kR));
  add_particle(p, sphere(2, {2 * kR + 0.1e-6, 0, 0}, kR));
  add_particle(p, sphere(3, {1e-3, 0, 0}, kR));
  Device dev(1);
  System sys(dev, model, std::move(p), {floor_wall(s, -1.0)});
  sys.run(3);
  auto& q = sys.mutable_particles();
  for (std::size_t i = 0; i < q.size(); ++i)
    if (q.id[i] == bad) q.velocity[i].x = std::numeric_limits<double>::quiet_NaN();
  try {
    sys.run(5);
  } catch (const NumericalFailure& e) {
    return e.what();
  }
  return "no NumericalFailure";
}

}  // namespace

// An isolated particle (id 3) and a particle with a lower-id neighbour (id 2, neighbour 1): the message names
// the particle whose state is NaN, not a neighbour that its NaN reached through a pair force.
TEST(NaNGuard, NumericalFailureNamesTheParticle) {
  for (std::uint64_t bad : {3u, 2u}) {
    const std::string msg = nan_message(bad);
    EXPECT_NE(msg.find("particle id " + std::to_string(bad) + ":"), std::string::npos) << msg;
    EXPECT_NE(msg.find("NaN"), std::string::npos) << msg;
  }
}
