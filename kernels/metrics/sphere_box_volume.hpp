// Exact volume of a sphere intersected with an axis-aligned box, and the highest point of a sphere over a
// rectangle: the reference ("exact") method of the packing-fraction field (physics.md section 8).
//
// Method: for the unit ball B, F3(a,b,c) = vol(B and {x>a, y>b, z>c}) in closed form; the box volume is the
// inclusion-exclusion sum over its 8 corners. For a, b, c >= 0 the region is a curvilinear triangle on the
// sphere plus three flat faces, so the divergence theorem gives
//   vol = (S - a A_x - b A_y - c A_z) / 3,
// with A_x the area of the flat face x = a (a disc quadrant, closed form) and S the spherical area, from
// Gauss-Bonnet: S = sum of corner angles - pi - sum over arcs of (geodesic curvature x length) = a dphi_a +
// ... Negative corner coordinates reduce to fewer planes by reflection (F3(a<0,b,c) = F2(b,c) - F3(-a,b,c)).
// Every angle is written as atan2 of two non-negative terms, so there is no acos near +-1 (no loss of digits
// for slivers); the absolute error is a few ulp of the sphere volume.
#pragma once
#include <algorithm>
#include <cmath>

namespace spreadsim::metrics {

inline constexpr double kPi = 3.14159265358979323846;

namespace detail {

inline double sqrt_pos(double v) { return v > 0.0 ? std::sqrt(v) : 0.0; }

// vol(B and {z > c}): a spherical cap.
inline double ball_above_1(double c) {
  if (c >= 1.0) return 0.0;
  if (c <= -1.0) return 4.0 * kPi / 3.0;
  return kPi * (1.0 - c) * (1.0 - c) * (2.0 + c) / 3.0;
}

// Area of the disc of radius rho (centre at origin) with p > u and q > v, for u, v >= 0; w2 = rho^2 - u^2 -
// v^2.
inline double disc_quadrant(double rho2, double u, double v) {
  const double w2 = rho2 - u * u - v * v;
  if (w2 <= 0.0) return 0.0;
  const double pu = sqrt_pos(rho2 - u * u), pv = sqrt_pos(rho2 - v * v);  // chord ends
  // 0.5 rho^2 (acos(v/rho) - asin(u/rho)) - 0.5 v pv - 0.5 u pu + u v
  return 0.5 * rho2 * (std::atan2(pv, v) - std::atan2(u, pu)) - 0.5 * v * pv - 0.5 * u * pu + u * v;
}

// vol(B and {y > b, z > c}).
inline double ball_above_2(double b, double c) {
  if (b >= 1.0 || c >= 1.0) return 0.0;
  if (b <= -1.0) return ball_above_1(c);
  if (c <= -1.0) return ball_above_1(b);
  if (b < 0.0) return ball_above_1(c) - ball_above_2(-b, c);
  if (c < 0.0) return ball_above_1(b) - ball_above_2(b, -c);
  const double w2 = 1.0 - b * b - c * c;
  if (w2 <= 0.0) return 0.0;
  const double w = std::sqrt(w2);
  const double rb2 = 1.0 - b * b, rc2 = 1.0 - c * c;
  // Two corners at (+-w, b, c) with interior angle atan2(w, b c); arcs on circles y = b and z = c.
  const double corner = std::atan2(w, b * c);
  const double arc_b = 2.0 * std::atan2(w, c);  // angle subtended by the arc z > c on the circle y = b
  const double arc_c = 2.0 * std::atan2(w, b);
  const double s = 2.0 * corner - b * arc_b - c * arc_c;
  const double face_b = rb2 * std::atan2(w, c) - c * w;  // disc segment of radius sqrt(rb2) beyond c
  const double face_c = rc2 * std::atan2(w, b) - b * w;
  return (s - b * face_b - c * face_c) / 3.0;
}

// vol(B and {x > a, y > b, z > c}).
inline double ball_above_3(double a, double b, double c) {
  if (a >= 1.0 || b >= 1.0 || c >= 1.0) return 0.0;
  if (a <= -1.0) return ball_above_2(b, c);
  if (b <= -1.0) return ball_above_2(a, c);
  if (c <= -1.0) return ball_above_2(a, b);
  if (a < 0.0) return ball_above_2(b, c) - ball_above_3(-a, b, c);
  if (b < 0.0) return ball_above_2(a, c) - ball_above_3(a, -b, c);
  if (c < 0.0) return ball_above_2(a, b) - ball_above_3(a, b, -c);
  if (a * a + b * b + c * c >= 1.0) return 0.0;
  const double wab = std::sqrt(1.0 - a * a - b * b), wac = std::sqrt(1.0 - a * a - c * c),
               wbc = std::sqrt(1.0 - b * b - c * c);
  // Corner angles between the circles x = a and y = b etc.: cos = ab / (rho_a rho_b), sin = w_ab / (rho_a
  // rho_b).
  const double corners = std::atan2(wab, a * b) + std::atan2(wac, a * c) + std::atan2(wbc, b * c);
  // Arc on the circle x = a (radius rho_a) between its corners: acos(b/rho_a) - asin(c/rho_a).
  const double arc_a = std::atan2(wab, b) - std::atan2(c, wac);
  const double arc_b = std::atan2(wab, a) - std::atan2(c, wbc);
  const double arc_c = std::atan2(wac, a) - std::atan2(b, wbc);
  const double s = corners - kPi - a * arc_a - b * arc_b - c * arc_c;
  const double face_a = disc_quadrant(1.0 - a * a, b, c);
  const double face_b = disc_quadrant(1.0 - b * b, a, c);
  const double face_c = disc_quadrant(1.0 - c * c, a, b);
  return (s - a * face_a - b * face_b - c * face_c) / 3.0;
}

}  // namespace detail

// Volume of the sphere (centre cx, cy, cz; radius r) inside the box [x0,x1] x [y0,y1] x [z0,z1] [m^3].
// Infinite box faces are allowed. Empty or inverted boxes give 0.
inline double sphere_box_volume(double cx, double cy, double cz, double r, double x0, double x1, double y0,
                                double y1, double z0, double z1) {
  if (!(r > 0.0) || !(x1 > x0) || !(y1 > y0) || !(z1 > z0)) return 0.0;
  auto unit = [r](double v) { return std::clamp(v / r, -1.0, 1.0); };
  const double xs[2] = {unit(x0 - cx), unit(x1 - cx)};
  const double ys[2] = {unit(y0 - cy), unit(y1 - cy)};
  const double zs[2] = {unit(z0 - cz), unit(z1 - cz)};
  if (xs[0] >= xs[1] || ys[0] >= ys[1] || zs[0] >= zs[1]) return 0.0;
  double v = 0.0;
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j)
      for (int k = 0; k < 2; ++k) {
        // A face at +1 contributes nothing; skip it without evaluating.
        if (xs[i] >= 1.0 || ys[j] >= 1.0 || zs[k] >= 1.0) continue;
        const double sign = ((i + j + k) & 1) ? -1.0 : 1.0;
        v += sign * detail::ball_above_3(xs[i], ys[j], zs[k]);
      }
  return std::max(0.0, v) * r * r * r;
}

// Highest z of the sphere over the closed rectangle [x0,x1] x [y0,y1]; returns -inf if the sphere's
// footprint misses the rectangle (touching at one point counts as missing).
inline double sphere_top_over_rect(double cx, double cy, double cz, double r, double x0, double x1, double y0,
                                   double y1) {
  const double dx = cx - std::clamp(cx, x0, x1), dy = cy - std::clamp(cy, y0, y1);
  const double h2 = r * r - dx * dx - dy * dy;
  if (!(h2 > 0.0)) return -INFINITY;
  return cz + std::sqrt(h2);
}

}  // namespace spreadsim::metrics
