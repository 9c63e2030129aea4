// Tools as walls through the System: friction drag by a rotating roller, the faceted roller's
// segment boundaries against the exact cylinder, the momentum balance of wall_loads(), wall surface energy,
// and the oscillating tool's pose.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "../support/dem_fixture.hpp"

using namespace spreadsim;
using namespace spreadsim::testing;

namespace {

constexpr double kPi = std::numbers::pi;
const double kR = 13.5e-6;

WallBody roller(const LawSettings& s, bool exact, double diameter, Vec3 centre, double omega) {
  WallBody w;
  w.name = exact ? "cylinder" : "roller";
  w.radius_m = 0.5 * diameter;
  w.shape = exact ? WallShape::Cylinder : WallShape::RegularPolygon;
  if (!exact) w.vertices = walls::roller_polygon(diameter, 125);
  w.centre0 = centre;
  w.motion_kind = WallMotionKind::Tool;
  w.motion.omega = omega;
  w.motion_start_s = 0.0;
  w.params = {make_params(s)};
  w.adhesive = s.gamma > 0.0;
  return w;
}

// Distance from c to the closed polygon v (c outside), brute force over every segment: the reference
// geometry.
double polygon_distance(const std::vector<walls::XZ>& v, walls::XZ c) {
  double best = 1e300;
  for (std::size_t s = 0; s < v.size(); ++s) {
    const walls::XZ a = v[s], b = v[(s + 1) % v.size()];
    const double ex = b.x - a.x, ez = b.z - a.z;
    double t = ((c.x - a.x) * ex + (c.z - a.z) * ez) / (ex * ex + ez * ez);
    t = std::clamp(t, 0.0, 1.0);
    best = std::min(best, std::hypot(c.x - (a.x + t * ex), c.z - (a.z + t * ez)));
  }
  return best;
}

}  // namespace

// A particle on top of a rotating roller, pressed on by gravity, mu = 0.8, no rolling friction: friction
// drags its contact point to the surface velocity omega x (x_c - C). Sticking also fixes how the velocity
// splits (flat-surface rigid body result, the top's curvature is 5 mm vs r = 13.5 um): v_centre = 2/7 of the
// surface speed. The surface speed is 1 mm/s, so in 2 ms the particle moves 0.6 um over the top and the slope
// it reaches (2e-4 rad) adds a tangential gravity of 2e-3 m/s^2: the residual slip is below 1e-2 of the
// surface speed after the tangential spring has rung down (period ~40 us).
class RollerDrag : public ::testing::TestWithParam<bool> {};

TEST_P(RollerDrag, ContactPointReachesSurfaceVelocity) {
  const bool exact = GetParam();
  LawSettings s;
  s.mu = 0.8;
  s.mu_r = 0.0;
  const double D = 5e-3, R = 0.5 * D, omega = 0.4;  // u = omega R = 1 mm/s at the top, +x for omega > 0
  const double sag = exact ? 0.0 : walls::roller_sagitta(D, 125);  // N odd: a face is at the top
  SystemModel model = make_model(s, 2e-7);
  model.gravity = {0.0, 0.0, -9.81};
  model.box.periodic = {false, true, false};
  model.box.length = {0.0, 1e-3, 0.0};
  ParticleStore p;
  add_particle(p, sphere(1, {0.0, 0.5e-3, R - sag + kR}, kR));
  Device dev(1);
  System sys(dev, model, std::move(p), {roller(s, exact, D, {0.0, 0.0, 0.0}, omega)});
  sys.run(10000);  // 2 ms
  const auto& q = sys.particles();
  const WallBody& body = sys.walls()[0];
  WallHit hit[4];
  ASSERT_EQ(wall_hits(body, q.position[0], kR, 0.0, hit), 1);
  const Vec3 lever = hit[0].point - q.position[0];
  const Vec3 v_contact = q.velocity[0] + cross(q.angular_velocity[0], lever);
  const Vec3 v_surface = body.point_velocity(hit[0].point);
  const double u = omega * R;
  EXPECT_NEAR(v_surface.x, u, 1e-3 * u);
  EXPECT_NEAR(v_contact.x, v_surface.x, 1e-2 * u);
  EXPECT_NEAR(v_contact.z, v_surface.z, 1e-2 * u);
  EXPECT_NEAR(q.velocity[0].x, 2.0 / 7.0 * u, 2e-2 * u);
  EXPECT_NEAR(q.angular_velocity[0].y, -5.0 / 7.0 * u / kR, 2e-2 * u / kR);
}

INSTANTIATE_TEST_SUITE_P(ExactAndFaceted, RollerDrag, ::testing::Values(true, false),
                         [](const auto& info) { return info.param ? "ExactCylinder" : "Gon125"; });

namespace {

struct SweepResult {
  std::vector<double> force, expected, angle;
};

// A particle held at a fixed world point (mass 1e30 kg: it does not move) at distance R + r - delta from the
// axis of a roller rotating under it, so its facets and vertices pass beneath it. No friction, restitution 1
// (no dashpot): the force is k_n x overlap exactly, one value per step.
SweepResult sweep(bool exact, double delta, double omega, int steps, double dt) {
  LawSettings s;
  s.mu = 0.0;
  s.mu_r = 0.0;
  s.restitution = 1.0;
  const double D = 10e-3, R = 0.5 * D;
  SystemModel model = make_model(s, dt);
  model.box.periodic = {false, true, false};
  model.box.length = {0.0, 1e-3, 0.0};
  ParticleStore p;
  const double d = R + kR - delta;
  const double theta = 0.3;  // polar angle of the particle about the axis, from +x towards +z
  add_particle(p, sphere(1, {d * std::cos(theta), 0.5e-3, d * std::sin(theta)}, kR));
  p.inv_mass[0] = 1e-30;
  p.inv_inertia[0] = 1e-30;
  Device dev(1);
  System sys(dev, model, std::move(p), {roller(s, exact, D, {0.0, 0.0, 0.0}, omega)});
  const std::vector<walls::XZ> v = walls::roller_polygon(D, 125);
  SweepResult out;
  for (int k = 0; k < steps; ++k) {
    sys.step();
    const Vec3 x = sys.particles().position[0];
    const double a = sys.walls()[0].angle;
    // body-frame centre: rotate by -alpha (xz.hpp: rotate_y(p, a) = (x cos a + z sin a, -x sin a + z cos a))
    const walls::XZ c{x.x * std::cos(a) - x.z * std::sin(a), x.x * std::sin(a) + x.z * std::cos(a)};
    const double dist = exact ? std::hypot(c.x, c.z) - R : polygon_distance(v, c);
    out.force.push_back(norm(sys.particles().force[0]));
    out.expected.push_back(s.k_n * std::max(0.0, kR - dist));
    out.angle.push_back(a);
  }
  return out;
}

}  // namespace

// The faceted roller rotates by 3.5 facets under a held particle that penetrates the exact circle by 2 um
// (sagitta 1.58 um for D = 10 mm, N = 125). Checks:
//  - the force is k_n x (r - distance to the polygon) at every step (reference: brute-force distance over all
//  125
//    segments), to rounding (1e-9 relative: the overlap is a difference of lengths ~5 mm, 2e-16 x 5e-3 /
//    4e-7);
//  - k_n (delta - sagitta) <= F <= k_n delta: faceted and exact agree within k_n x sagitta;
//  - continuity across the vertices: the distance to a convex body is 1-Lipschitz, so a step can change the
//  force
//    by at most k_n x (arc travelled per step); a vertex counted twice would jump by ~F.
TEST(RollerFacets, ForceAcrossSegmentBoundariesIsContinuousAndWithinSagitta) {
  const double delta = 2e-6, dt = 1e-7, omega = 500.0;
  const int steps = 3500;  // 0.175 rad = 3.5 facets of 0.0503 rad
  const double k_n = LawSettings{}.k_n;
  const double sag = walls::roller_sagitta(10e-3, 125);
  ASSERT_NEAR(sag, 1.58e-6, 0.01e-6);
  const SweepResult poly = sweep(false, delta, omega, steps, dt);
  const SweepResult cyl = sweep(true, delta, omega, steps, dt);
  const double tol = 1e-9 * k_n * delta;
  const double max_jump = k_n * (5e-3 + kR) * omega * dt * (1.0 + 1e-6);
  int vertex_crossings = 0;
  double worst_jump = 0.0;
  for (int k = 0; k < steps; ++k) {
    EXPECT_NEAR(cyl.force[k], k_n * delta, tol) << "step " << k;
    EXPECT_NEAR(poly.force[k], poly.expected[k], tol) << "step " << k;
    EXPECT_LE(poly.force[k], k_n * delta + tol);
    EXPECT_GE(poly.force[k], k_n * (delta - sag) - tol);
    if (k > 0) {
      worst_jump = std::max(worst_jump, std::abs(poly.force[k] - poly.force[k - 1]));
      const double ext = 2.0 * kPi / 125;
      // vertices of the rotated polygon pass the particle's polar angle
      vertex_crossings += std::floor((0.3 + poly.angle[k] + 0.5 * kPi) / ext) !=
                          std::floor((0.3 + poly.angle[k - 1] + 0.5 * kPi) / ext);
    }
  }
  EXPECT_LE(worst_jump, max_jump);
  EXPECT_GE(vertex_crossings, 3);
  // The force did reach both ends of the band: at a vertex (F = k_n delta) and mid-face (k_n (delta -
  // sagitta)).
  const auto [lo, hi] = std::minmax_element(poly.force.begin(), poly.force.end());
  EXPECT_NEAR(*hi, k_n * delta, 1e-3 * k_n * delta);
  EXPECT_NEAR(*lo, k_n * (delta - sag), 1e-3 * k_n * delta);
}

// Momentum balance of the wall loads: velocity Verlet gives, over one step,
//   sum_i m_i (v_i(n+1) - v_i(n)) = (dt/2) sum_i (F_i(n) + F_i(n+1)) + M g dt,
// and particle-particle forces cancel in the sum, so the momentum the particles of a group gain from a wall
// over one step is -(dt/2) (L(n) + L(n+1)) with L = wall_loads()[b].force. Group A (two particles in contact,
// one on the floor) touches only the floor, group B (one particle) only the static cylinder, with friction,
// rolling friction and adhesion on. Tolerance: rounding of the momentum differences (1e-9 of the impulse).
TEST(WallLoads, MomentumBalancePerBody) {
  LawSettings s;
  s.gamma = 0.64e-3;
  SystemModel model = make_model(s, 2e-7);
  model.gravity = {0.0, 0.0, -9.81};
  model.adhesion_reach_m = s.g_cut;
  model.box.periodic = {false, true, false};
  model.box.length = {0.0, 1e-3, 0.0};
  ParticleStore p;
  add_particle(p, sphere(1, {0.0, 0.5e-3, kR - 0.2e-6}, kR, {1e-3, 0, -2e-3}, {0, 30.0, 0}));
  add_particle(p, sphere(2, {0.3e-6, 0.5e-3, 3 * kR - 0.6e-6}, kR, {0, 2e-3, -1e-3}));
  const double D = 5e-3;
  const Vec3 c{1e-3 + 0.5 * D, 0.0, 2e-3};
  const double ang = 2.5;  // the particle sits on the cylinder's left-upper side
  add_particle(p, sphere(3, c + (0.5 * D + kR - 0.3e-6) * Vec3{std::cos(ang), 0.0, std::sin(ang)}, kR,
                         {4e-3, 0, 1e-3}, {0, -20.0, 0}));
  WallBody cyl = roller(s, true, D, c, 0.0);
  cyl.motion_kind = WallMotionKind::Static;
  Device dev(2);
  System sys(dev, model, std::move(p), {floor_wall(s), cyl});
  auto group_momentum = [&](bool group_a) {
    Vec3 sum{};
    const auto& q = sys.particles();
    for (std::size_t i = 0; i < q.size(); ++i)
      if ((q.id[i] != 3) == group_a) sum += (1.0 / q.inv_mass[i]) * q.velocity[i];
    return sum;
  };
  const double m = sphere_mass(kR), dt = model.dt_s;
  int checked = 0;
  for (int k = 0; k < 200; ++k) {
    const Vec3 pa = group_momentum(true), pb = group_momentum(false);
    const Vec3 la = sys.wall_loads()[0].force, lb = sys.wall_loads()[1].force;
    sys.step();
    const Vec3 dpa = group_momentum(true) - pa - (2.0 * m * dt) * model.gravity;
    const Vec3 dpb = group_momentum(false) - pb - (m * dt) * model.gravity;
    const Vec3 ia = -0.5 * dt * (la + sys.wall_loads()[0].force);
    const Vec3 ib = -0.5 * dt * (lb + sys.wall_loads()[1].force);
    const double scale = 1e-9 * (norm(ia) + norm(ib) + m * 9.81 * dt);
    EXPECT_NEAR(dpa.x, ia.x, scale);
    EXPECT_NEAR(dpa.y, ia.y, scale);
    EXPECT_NEAR(dpa.z, ia.z, scale);
    EXPECT_NEAR(dpb.x, ib.x, scale);
    EXPECT_NEAR(dpb.y, ib.y, scale);
    EXPECT_NEAR(dpb.z, ib.z, scale);
    checked += norm(ia) > 0.0 && norm(ib) > 0.0;
  }
  EXPECT_GT(checked, 100);  // both walls were loaded during most of the steps
}

// Torque of the wall load about the body centre: for the single particle on a static cylinder the contact
// point lies on the cylinder, so torque = (x_c - C) x (force on the body); with the particle's known contact
// force (particle 1 alone, its force is all from the wall) this is checked to rounding.
TEST(WallLoads, SingleParticleForceAndTorque) {
  LawSettings s;
  SystemModel model = make_model(s, 2e-7);
  model.box.periodic = {false, true, false};
  model.box.length = {0.0, 1e-3, 0.0};
  const double D = 5e-3;
  const Vec3 c{0.0, 0.0, 0.0};
  ParticleStore p;
  add_particle(
      p, sphere(1, (0.5 * D + kR - 0.5e-6) * Vec3{std::cos(1.0), 0.0, std::sin(1.0)} + Vec3{0, 0.5e-3, 0}, kR,
                {1e-3, 0, -1e-3}, {0, 50.0, 0}));
  WallBody cyl = roller(s, true, D, c, 0.0);
  Device dev(1);
  System sys(dev, model, std::move(p), {cyl});
  for (int k = 0; k < 20; ++k) {
    sys.step();
    const Vec3 f = sys.particles().force[0];
    const Vec3 x = sys.particles().position[0];
    const Vec3 load = sys.wall_loads()[0].force;
    EXPECT_GT(norm(f), 0.1 * 0.34 * 0.5e-6) << "no contact force with the cylinder at step " << k;
    EXPECT_NEAR(load.x, -f.x, 1e-15 * norm(f));
    EXPECT_NEAR(load.z, -f.z, 1e-15 * norm(f));
    const Vec3 xc = (0.5 * D / std::hypot(x.x, x.z)) * Vec3{x.x, 0.0, x.z} + Vec3{0.0, x.y, 0.0};
    const Vec3 torque = cross(xc - sys.walls()[0].centre, load);
    EXPECT_NEAR(sys.wall_loads()[0].torque.y, torque.y, 1e-12 * norm(load) * D);
  }
}

namespace {

// A particle resting on the floor under gravity reversed (+9.81 m/s^2, pulling it away) with the particle
// material's surface energy gamma = 0.64 mJ/m^2 (pair table) and the given wall surface energy.
// Returns the final height of the centre above r.
double pulled_particle(double gamma_wall, double& final_vz) {
  LawSettings s;
  s.gamma = 0.64e-3;
  SystemModel model = make_model(s, 5e-7);
  model.gravity = {0.0, 0.0, 9.81};
  LawSettings ws = s;
  ws.gamma = gamma_wall;
  ParticleStore p;
  add_particle(p, sphere(1, {0, 0, kR}, kR));
  Device dev(1);
  System sys(dev, model, std::move(p), {floor_wall(ws)});
  sys.run(2000);  // 1 ms
  final_vz = sys.particles().velocity[0].z;
  return sys.particles().position[0].z - kR;
}

}  // namespace

// Pull-off 4 pi gamma r = 1.09e-7 N against a pull of m g = 4.5e-10 N. With gamma_wall = gamma the particle
// stays: the equilibrium overlap is (F_po - m g)/k_n = 3.2e-7 m (to 1e-3 after 14 contact periods with e =
// 0.4). With gamma_wall = 0 the wall does not adhere (the pair table's gamma is not used for walls): the
// particle starts at gap 0 and leaves in free flight, z - r = g t^2 / 2 exactly (Verlet is exact for a
// constant force).
TEST(WallAdhesion, ZeroWallSurfaceEnergyDoesNotStick) {
  const double m = sphere_mass(kR), t = 2000 * 5e-7;
  double vz = 0.0;
  const double h_free = pulled_particle(0.0, vz);
  EXPECT_NEAR(h_free, 0.5 * 9.81 * t * t, 1e-12 * 0.5 * 9.81 * t * t + 1e-20);
  EXPECT_NEAR(vz, 9.81 * t, 1e-12);
  const double h_stuck = pulled_particle(0.64e-3, vz);
  const double f_po = 4.0 * kPi * 0.64e-3 * kR;
  EXPECT_NEAR(h_stuck, -(f_po - m * 9.81) / 0.34, 1e-3 * f_po / 0.34);
  EXPECT_LT(std::abs(vz), 1e-6);
}

// The oscillating tool's pose through the System: a WallBody with motion_kind Tool, A = 0.08 deg, f = 11.9
// kHz (the study's extreme oscillation), armed at motion_start_s = 10 us. At step n (t = n dt) the body's
// angle is A sin(2 pi f (t - t0)) and its angular velocity 2 pi f A cos(...), 0 before the start. Tolerance:
// the System's time is a sum of n steps (rounding n eps t), which shifts the phase by ~1e-16 x 2 pi f n dt:
// 1e-12 A.
TEST(ToolKinematics, OscillationAngleThroughTheSystem) {
  LawSettings s;
  const double dt = 1e-7, t0 = 1e-5;
  const double A = 0.08 * kPi / 180.0, f = 11.9e3;
  SystemModel model = make_model(s, dt);
  ParticleStore p;
  add_particle(p, sphere(1, {0.0, 0.0, 1.0}, kR));  // far from the tool
  WallBody w = roller(s, false, 10e-3, {0.0, 0.0, 0.0}, 0.0);
  w.motion.osc_amplitude_rad = A;
  w.motion.osc_frequency_hz = f;
  w.motion_start_s = t0;
  Device dev(1);
  System sys(dev, model, std::move(p), {w});
  for (int n = 1; n <= 1000; ++n) {
    sys.step();
    const double t = n * dt;
    const WallBody& b = sys.walls()[0];
    if (t < t0 - 0.5 * dt) {
      EXPECT_EQ(b.angle, 0.0);
      EXPECT_EQ(b.omega, 0.0);
    } else if (t > t0 + 0.5 * dt) {
      const double ph = 2.0 * kPi * f * (t - t0);
      EXPECT_NEAR(b.angle, A * std::sin(ph), 1e-12 * A) << "step " << n;
      EXPECT_NEAR(b.omega, 2.0 * kPi * f * A * std::cos(ph), 1e-12 * 2.0 * kPi * f * A) << "step " << n;
      EXPECT_EQ(b.centre.x, 0.0);
    }
  }
}

// A particle carried round by a roller, rigidly co-rotating with it (its centre moves with the surface and it
// spins at the roller's omega): the contact point does not slide, so no tangential force; physics.md's
// rolling resistance from the absolute spin still sees a rolling velocity r (n x w_i) and gives a moment, the
// frame-invariant variant (surface.rolling_spin = "relative") gives none.
TEST(RollingSpin, CoRotatingParticleFeelsNoRollingMomentInTheRelativeVariant) {
  LawSettings s;
  s.mu = 0.8;
  s.mu_r = 0.07;
  const double omega = -52.36, R = 2.5e-3, r = 20e-6, overlap = 0.2e-6;
  const double m = sphere_mass(r);
  auto torque_on = [&](bool relative) {
    Device dev(1);
    SystemModel model = make_model(s, 0.01 * std::sqrt(m / s.k_n));
    WallBody w = roller(s, true, 2.0 * R, {0, 0, 0}, omega);
    w.rolling_spin_relative = relative;
    const Vec3 x{0.3 * R, 0.0, std::sqrt(std::pow(R + r - overlap, 2) - std::pow(0.3 * R, 2))};
    const Vec3 v = cross(Vec3{0, omega, 0}, x);  // the roller's rigid-body velocity at the centre
    ParticleStore p;
    add_particle(p, sphere(1, x, r, v, {0, omega, 0}));
    System sys(dev, model, std::move(p), {w});
    return sys.particles().torque[0];
  };
  const Vec3 absolute = torque_on(false), relative = torque_on(true);
  EXPECT_GT(norm(absolute), 1e-16);  // saturated or springing: a moment of order mu_r k delta r
  EXPECT_LT(norm(relative), 1e-9 * norm(absolute));
}
