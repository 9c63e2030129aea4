// Prescribed rigid-body motion of a wall or tool: ramped translation + constant rotation + angular
// oscillation (study.md "Tools"), and the piston's stroke. Exact closed forms, no time stepping, so a body's
// pose at any time does not depend on the step history. Pure, allocation-free.
//
// Frames and signs (see xz.hpp):
//   world point of a body point p:   x(t) = C(t) + R_y(alpha(t)) p,   C(t) = C0 + displacement(t)
//   R_y is the right-handed rotation about +y through the body origin C: (x, z) -> (x cos a + z sin a, -x sin
//   a + z cos a) angular velocity vector:          Omega = (0, omega(t), 0),  omega(t) = d alpha/dt velocity
//   of a body point:         v = V(t) + Omega x (x - C(t))          (= d x/dt exactly, tested) bottom of a
//   roller (x - C = (0, 0, -R)):  v_x = V_x - omega R
// So omega < 0 with V_x > 0 gives v_bottom = V_x + |omega| R > V_x: counter-rotation, the bottom surface
// moving forward with the travel (study.md); omega = +V_x / R is rolling without slip on the substrate.
#pragma once
#include <numbers>

#include "kernels/math/vec3.hpp"
#include "kernels/walls/xz.hpp"

namespace spreadsim::walls {

// Mirrors MotionSpec (runtime/scene/scene_spec.hpp); motion_from_spec() copies one into the other.
// Times are local to the stage that moves the body; nothing moves before start_time. Decision: the rotation
// and the oscillation start at start_time too (tau = t - start_time) and are not ramped; only the translation
// is ramped.
struct Motion {
  Vec3 velocity;                   // m/s, translation velocity after the ramp
  double start_time = 0.0;         // s
  double ramp_time = 0.0;          // s, translation velocity rises linearly from 0 to `velocity` (0: a step)
  double omega = 0.0;              // rad/s about +y; negative = counter-rotation
  double osc_amplitude_rad = 0.0;  // A in alpha(tau) = omega tau + A sin(2 pi f tau)
  double osc_frequency_hz = 0.0;   // f
};

template <class MotionSpecT>
inline Motion motion_from_spec(const MotionSpecT& s) {
  return {{s.velocity_m_s[0], s.velocity_m_s[1], s.velocity_m_s[2]},
          s.start_time_s,
          s.ramp_time_s,
          s.omega_rad_s,
          s.oscillation_amplitude_rad,
          s.oscillation_frequency_hz};
}

inline constexpr double rpm_to_rad_s(double rpm) { return rpm * (2.0 * std::numbers::pi / 60.0); }
inline constexpr double deg_to_rad(double deg) { return deg * (std::numbers::pi / 180.0); }

// Oscillation frequency from an equivalent maximal rotational velocity: the peak of A 2 pi f cos(2 pi f t)
// equals omega_eq, so f = omega_eq / (2 pi A). (500 rpm at A = 1 degree: 477.46 Hz.)
inline constexpr double oscillation_frequency_hz(double omega_eq_rad_s, double amplitude_rad) {
  return omega_eq_rad_s / (2.0 * std::numbers::pi * amplitude_rad);
}

// Translation: 0 before start, V tau^2 / (2 T) during the ramp, V (tau - T/2) after it. Continuous in time.
inline Vec3 displacement(const Motion& m, double t) noexcept {
  const double tau = t - m.start_time;
  if (tau <= 0.0) return {};
  if (m.ramp_time > 0.0 && tau < m.ramp_time) return (tau * tau / (2.0 * m.ramp_time)) * m.velocity;
  return (tau - 0.5 * m.ramp_time) * m.velocity;
}

// d displacement / dt (right-continuous at the start when there is no ramp).
inline Vec3 velocity(const Motion& m, double t) noexcept {
  const double tau = t - m.start_time;
  if (tau < 0.0) return {};
  if (m.ramp_time > 0.0 && tau < m.ramp_time) return (tau / m.ramp_time) * m.velocity;
  return m.velocity;
}

inline double angle(const Motion& m, double t) noexcept {
  const double tau = t - m.start_time;
  if (tau <= 0.0) return 0.0;
  return m.omega * tau + m.osc_amplitude_rad * std::sin(2.0 * std::numbers::pi * m.osc_frequency_hz * tau);
}

inline double angular_velocity(const Motion& m, double t) noexcept {
  const double tau = t - m.start_time;
  if (tau < 0.0) return 0.0;
  const double w = 2.0 * std::numbers::pi * m.osc_frequency_hz;
  return m.omega + m.osc_amplitude_rad * w * std::cos(w * tau);
}

// Everything the wall loop needs about one rigid body at time t.
struct BodyState {
  Vec3 centre;         // world position of the body origin C(t) (the rotation axis passes through it along y)
  double angle = 0.0;  // alpha(t), rad
  Vec3 velocity;       // V(t)
  double omega = 0.0;  // alpha'(t), rad/s about +y
};

inline BodyState body_state(const Motion& m, Vec3 centre0, double t) noexcept {
  return {centre0 + displacement(m, t), angle(m, t), velocity(m, t), angular_velocity(m, t)};
}

// World position of a body-frame point p (p.y is carried along unchanged: the rotation axis is y).
inline Vec3 body_to_world(Vec3 centre, double angle_rad, Vec3 p_body) noexcept {
  const XZ q = rotate_y(to_xz(p_body), angle_rad);
  return {centre.x + q.x, centre.y + p_body.y, centre.z + q.z};
}

// Rigid-body wall velocity at a world point x_c: v_w = V + (0, omega, 0) x (x_c - C)  (physics.md section 5).
inline constexpr Vec3 contact_point_velocity(Vec3 body_velocity, double omega_y, Vec3 centre,
                                             Vec3 x_c) noexcept {
  return body_velocity + cross(Vec3{0.0, omega_y, 0.0}, x_c - centre);
}
inline constexpr Vec3 contact_point_velocity(const BodyState& b, Vec3 x_c) noexcept {
  return contact_point_velocity(b.velocity, b.omega, b.centre, x_c);
}

// Piston: rises along +z at a constant speed from start_time until it has travelled the stroke, then stops.
// (No ramp: the piston pushes a settled pile slowly; its velocity steps at both ends.)
struct PistonMotion {
  double start_time = 0.0;  // s
  double speed = 0.0;       // m/s, > 0 up
  double stroke_m = 0.0;    // m, distance travelled in total
};

inline double piston_end_time(const PistonMotion& p) noexcept {
  return p.speed > 0.0 ? p.start_time + p.stroke_m / p.speed : p.start_time;
}

inline Vec3 piston_displacement(const PistonMotion& p, double t) noexcept {
  const double tau = t - p.start_time;
  if (tau <= 0.0 || p.speed <= 0.0) return {};
  const double dz = p.speed * tau;
  return {0.0, 0.0, dz < p.stroke_m ? dz : p.stroke_m};
}

inline Vec3 piston_velocity(const PistonMotion& p, double t) noexcept {
  const double tau = t - p.start_time;
  if (tau < 0.0 || p.speed <= 0.0 || p.speed * tau >= p.stroke_m) return {};
  return {0.0, 0.0, p.speed};
}

inline BodyState piston_state(const PistonMotion& p, Vec3 centre0, double t) noexcept {
  return {centre0 + piston_displacement(p, t), 0.0, piston_velocity(p, t), 0.0};
}

}  // namespace spreadsim::walls
