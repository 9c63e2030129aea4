// Prescribed wall motion (kernels/walls/kinematics.hpp) against closed forms and finite differences.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "kernels/walls/builders.hpp"
#include "kernels/walls/kinematics.hpp"
#include "runtime/scene/scene_spec.hpp"

namespace spreadsim::walls {
namespace {

constexpr double kPi = std::numbers::pi;

TEST(Kinematics, RampedTranslation) {
  Motion m;
  m.velocity = {0.05, 0.0, -0.01};
  m.start_time = 0.01;
  m.ramp_time = 0.02;
  EXPECT_EQ(displacement(m, 0.005).x, 0.0);
  EXPECT_EQ(velocity(m, 0.005).x, 0.0);
  EXPECT_NEAR(displacement(m, 0.02).x, 0.05 * 0.01 * 0.01 / (2 * 0.02), 1e-18);  // quadratic in the ramp
  EXPECT_NEAR(velocity(m, 0.02).x, 0.025, 1e-15);
  EXPECT_NEAR(displacement(m, 0.03).x, 0.05 * 0.01, 1e-17);  // end of ramp: V T / 2
  EXPECT_NEAR(displacement(m, 0.04).x, 0.05 * (0.03 - 0.01), 1e-17);
  EXPECT_NEAR(displacement(m, 0.04).z, -0.01 * (0.03 - 0.01), 1e-17);
  EXPECT_DOUBLE_EQ(velocity(m, 0.04).x, 0.05);
  // velocity = d displacement / dt (central differences away from the two kinks).
  const double h = 1e-6;
  for (double t : {0.012, 0.02, 0.029, 0.031, 0.5}) {
    const double fd = (displacement(m, t + h).x - displacement(m, t - h).x) / (2 * h);
    EXPECT_NEAR(fd, velocity(m, t).x, 1e-9) << t;
  }
  // Continuity at both kinks.
  EXPECT_NEAR(displacement(m, 0.01 + 1e-12).x, 0.0, 1e-20);
  EXPECT_NEAR(displacement(m, 0.03 - 1e-12).x, displacement(m, 0.03 + 1e-12).x, 1e-13);
  // No ramp: a velocity step at the start, linear displacement.
  Motion s;
  s.velocity = {0.025, 0.0, 0.0};
  EXPECT_DOUBLE_EQ(displacement(s, 0.2).x, 0.005);
  EXPECT_DOUBLE_EQ(velocity(s, 0.0).x, 0.025);
  EXPECT_EQ(velocity(s, -1e-9).x, 0.0);
}

TEST(Kinematics, EquivalentRpmToFrequency) {
  EXPECT_NEAR(rpm_to_rad_s(500.0), 500.0 * 2.0 * kPi / 60.0, 1e-12);
  EXPECT_NEAR(oscillation_frequency_hz(rpm_to_rad_s(500.0), deg_to_rad(1.0)), 477.4648293, 1e-6);
  // The study's range (family 3): 10 rpm at 10 degrees to 1000 rpm at 0.08 degrees.
  EXPECT_NEAR(oscillation_frequency_hz(rpm_to_rad_s(10.0), deg_to_rad(10.0)), 0.9549297, 1e-6);
  EXPECT_NEAR(oscillation_frequency_hz(rpm_to_rad_s(1000.0), deg_to_rad(0.08)), 11936.62, 1e-2);
}

TEST(Kinematics, OscillationAngleIsExact) {
  Motion m;
  m.osc_amplitude_rad = deg_to_rad(1.0);
  m.osc_frequency_hz = oscillation_frequency_hz(rpm_to_rad_s(500.0), m.osc_amplitude_rad);
  const double A = m.osc_amplitude_rad, f = m.osc_frequency_hz;
  for (int i = 0; i <= 1000; ++i) {
    const double t = 1.37e-5 * i;
    EXPECT_NEAR(angle(m, t), A * std::sin(2.0 * kPi * f * t), 1e-18) << t;
    EXPECT_NEAR(angular_velocity(m, t), A * 2.0 * kPi * f * std::cos(2.0 * kPi * f * t), 1e-12) << t;
  }
  // Quarter period: the angle peaks at A and the angular velocity crosses zero; its peak is the equivalent
  // rpm.
  EXPECT_NEAR(angle(m, 0.25 / f), A, 1e-15);
  EXPECT_NEAR(angular_velocity(m, 0.25 / f), 0.0, 1e-12);
  EXPECT_NEAR(angular_velocity(m, 0.0), rpm_to_rad_s(500.0), 1e-12);
  // Rotation superposed: omega t + A sin(2 pi f t); omega(t) is its derivative.
  m.omega = rpm_to_rad_s(-250.0);
  const double h = 1e-8;
  for (double t : {1e-4, 3.3e-3, 0.133, 0.155}) {
    EXPECT_NEAR(angle(m, t), m.omega * t + A * std::sin(2.0 * kPi * f * t), 1e-15);
    EXPECT_NEAR((angle(m, t + h) - angle(m, t - h)) / (2 * h), angular_velocity(m, t), 1e-5) << t;
  }
  // Nothing before the start; a delayed start shifts the clock.
  m.start_time = 0.01;
  EXPECT_EQ(angle(m, 0.005), 0.0);
  EXPECT_EQ(angular_velocity(m, 0.005), 0.0);
  EXPECT_NEAR(angle(m, 0.01 + 1e-4), m.omega * 1e-4 + A * std::sin(2.0 * kPi * f * 1e-4), 1e-15);
}

// Sign convention: omega < 0 with V_x > 0 is counter-rotation, the roller's bottom surface moves forward
// faster than the roller; omega = V/R is rolling without slip.
TEST(Kinematics, CounterRotationMovesTheBottomForward) {
  const double R = 5e-3, v = 0.05;
  const Vec3 C{0.0, 0.0, roller_axis_z(0.0, 100e-6, 2 * R)};
  const Vec3 bottom = C + Vec3{0.0, 0.0, -R};
  const double w = rpm_to_rad_s(-500.0);
  const Vec3 vb = contact_point_velocity({v, 0.0, 0.0}, w, C, bottom);
  EXPECT_NEAR(vb.x, v + std::abs(w) * R, 1e-15);
  EXPECT_GT(vb.x, v);
  EXPECT_NEAR(vb.x, 0.3118, 1e-4);
  EXPECT_EQ(vb.z, 0.0);
  EXPECT_NEAR(contact_point_velocity({v, 0.0, 0.0}, v / R, C, bottom).x, 0.0, 1e-17);  // rolling
  // The same from the motion of the vertices: the bottom vertex of a counter-rotating roller moves +x faster
  // than the axis (finite difference of body_to_world over a short time).
  Motion m;
  m.velocity = {v, 0.0, 0.0};
  m.omega = w;
  const Vec3 p_body{0.0, 0.0, -R};
  const double t = 0.01, h = 1e-7;
  const Vec3 x1 = body_to_world(body_state(m, C, t + h).centre, angle(m, t + h), p_body);
  const Vec3 x0 = body_to_world(body_state(m, C, t - h).centre, angle(m, t - h), p_body);
  const double fd = (x1.x - x0.x) / (2 * h);
  // The point that was at the bottom has turned by omega t, so compare with the formula at its current
  // position.
  const BodyState b = body_state(m, C, t);
  const Vec3 xc = body_to_world(b.centre, b.angle, p_body);
  EXPECT_NEAR(fd, contact_point_velocity(b, xc).x, 1e-8);
  EXPECT_GT(fd, v);
}

// v_w = V + Omega x (x - C) equals the time derivative of a moving body point, for the full superposed
// motion.
TEST(Kinematics, WallSurfaceVelocityIsTheDerivativeOfABodyPoint) {
  Motion m;
  m.velocity = {0.025, 0.0, 0.003};
  m.start_time = 1e-3;
  m.ramp_time = 2e-3;
  m.omega = rpm_to_rad_s(-500.0);
  m.osc_amplitude_rad = deg_to_rad(10.0);
  m.osc_frequency_hz = 47.7;
  const Vec3 C0{-0.5e-3, 0.0, 5.1e-3};
  const std::vector<XZ> v = roller_polygon(10e-3, 125);
  const double h = 1e-8;
  double worst = 0.0;
  for (double t : {1.5e-3, 2.7e-3, 4e-3, 0.0133, 0.0871}) {
    for (int k : {0, 17, 62, 124}) {
      const Vec3 p{v[k].x, 0.3e-3, v[k].z};
      const BodyState b = body_state(m, C0, t);
      const Vec3 xp = body_to_world(body_state(m, C0, t + h).centre, angle(m, t + h), p);
      const Vec3 xm = body_to_world(body_state(m, C0, t - h).centre, angle(m, t - h), p);
      const Vec3 fd = (1.0 / (2 * h)) * (xp - xm);
      const Vec3 vw = contact_point_velocity(b, body_to_world(b.centre, b.angle, p));
      EXPECT_NEAR(fd.x, vw.x, 1e-7);
      EXPECT_NEAR(fd.y, vw.y, 1e-12);
      EXPECT_NEAR(fd.z, vw.z, 1e-7);
      worst = std::max(worst, norm(fd - vw) / norm(vw));
    }
  }
  std::printf("worst relative |finite difference - v_w| = %.3g\n", worst);
}

TEST(Kinematics, Piston) {
  PistonMotion p;
  p.start_time = 0.1;
  p.speed = 0.02;
  p.stroke_m = 2e-3;
  EXPECT_NEAR(piston_end_time(p), 0.2, 1e-15);
  EXPECT_EQ(piston_displacement(p, 0.05).z, 0.0);
  EXPECT_EQ(piston_velocity(p, 0.05).z, 0.0);
  EXPECT_NEAR(piston_displacement(p, 0.15).z, 1e-3, 1e-17);
  EXPECT_EQ(piston_velocity(p, 0.15).z, 0.02);
  EXPECT_EQ(piston_displacement(p, 0.3).z, 2e-3);  // stopped after the stroke
  EXPECT_EQ(piston_velocity(p, 0.3).z, 0.0);
  const BodyState b = piston_state(p, {0.0, 0.0, -2e-3}, 0.3);
  EXPECT_NEAR(b.centre.z, 0.0, 1e-18);  // level with the substrate
}

TEST(Kinematics, MotionFromSpec) {
  MotionSpec s;
  s.velocity_m_s = {0.05, 0.0, 0.0};
  s.start_time_s = 0.1;
  s.ramp_time_s = 0.01;
  s.omega_rad_s = -52.36;
  s.oscillation_amplitude_rad = 0.01745;
  s.oscillation_frequency_hz = 477.0;
  const Motion m = motion_from_spec(s);
  EXPECT_EQ(m.velocity.x, 0.05);
  EXPECT_EQ(m.start_time, 0.1);
  EXPECT_EQ(m.ramp_time, 0.01);
  EXPECT_EQ(m.omega, -52.36);
  EXPECT_EQ(m.osc_amplitude_rad, 0.01745);
  EXPECT_EQ(m.osc_frequency_hz, 477.0);
}

}  // namespace
}  // namespace spreadsim::walls
