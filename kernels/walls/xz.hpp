// Points and vectors in the x-z plane, the cross-section plane of every tool (tools are prisms extruded
// along the periodic y axis), and the rotation about +y that turns a body's cross-section.
//
// Conventions (used by every header in kernels/walls/):
// - A polygon's vertices are listed counter-clockwise in the (x, z) plane drawn with x to the right and z up
//   (that is, as seen looking along +y). The outward normal of the edge a -> b is then right_normal(b - a).
// - rotate_y(p, alpha) is the right-handed rotation by alpha about +y: x -> -z for alpha = +pi/2 (z -> +x).
//   On the drawing above a positive alpha turns the body clockwise. The angular velocity vector is
//   (0, omega, 0); the velocity of a body point is v = V + (0, omega, 0) x (x - C), whose x-component at the
//   body's bottom point (x - C = (0, 0, -R)) is V_x - omega R. So omega > 0 is the sense in which a roller
//   rolls forward (+x) on the substrate, and omega < 0 is counter-rotation (bottom surface moving +x).
#pragma once
#include <cmath>

#include "kernels/math/vec3.hpp"

namespace spreadsim::walls {

struct XZ {
  double x = 0.0, z = 0.0;
};

inline constexpr XZ operator+(XZ a, XZ b) { return {a.x + b.x, a.z + b.z}; }
inline constexpr XZ operator-(XZ a, XZ b) { return {a.x - b.x, a.z - b.z}; }
inline constexpr XZ operator-(XZ a) { return {-a.x, -a.z}; }
inline constexpr XZ operator*(double s, XZ a) { return {s * a.x, s * a.z}; }
inline constexpr XZ operator*(XZ a, double s) { return {s * a.x, s * a.z}; }
inline constexpr double dot(XZ a, XZ b) { return a.x * b.x + a.z * b.z; }
inline constexpr double norm2(XZ a) { return dot(a, a); }
inline double norm(XZ a) { return std::sqrt(dot(a, a)); }

// Outward normal direction (not normalised) of a counter-clockwise edge with direction e.
inline constexpr XZ right_normal(XZ e) { return {e.z, -e.x}; }

// A rotation about +y by alpha as its cosine and sine (computed once per body and step; rotate_y is the same
// arithmetic with them computed on the spot, so both give bitwise the same point).
struct RotY {
  double c = 1.0, s = 0.0;
};
inline RotY rot_y(double alpha_rad) { return {std::cos(alpha_rad), std::sin(alpha_rad)}; }
inline XZ rotate(XZ p, RotY r) { return {r.c * p.x + r.s * p.z, -r.s * p.x + r.c * p.z}; }

// Right-handed rotation by alpha about +y, restricted to the x-z plane (see the header comment).
inline XZ rotate_y(XZ p, double alpha_rad) { return rotate(p, rot_y(alpha_rad)); }

inline constexpr XZ to_xz(Vec3 v) { return {v.x, v.z}; }
inline constexpr Vec3 to_vec3(XZ v, double y = 0.0) { return {v.x, y, v.z}; }

}  // namespace spreadsim::walls
