// Cross-sections of the study's tools and walls (SET-UP ONLY: call these when the model is built from the
// scene, never inside a step; the std::vector versions allocate). Vertices are counter-clockwise in the body
// frame (xz.hpp); where each body's origin sits is stated per builder, since the body rotates about its
// origin.
#pragma once
#include <algorithm>
#include <numbers>
#include <span>
#include <vector>

#include "kernels/walls/prism.hpp"

namespace spreadsim::walls {

// Regular N-gon roller, body origin at the roller's axis, vertices on the circle of radius R = D/2.
// Decision: vertex 0 sits exactly at the bottom, (0, -R); vertex k at angle -pi/2 + 2 pi k/N. Then
//  - the lowest point is at distance R below the axis, as for the exact cylinder, so the faceted and the
//  exact roller
//    share the same axis height roller_axis_z() and differ only by the inward faceting (at most the sagitta);
//  - a rotating roller never comes lower than the gap: its lowest point rises by at most the sagitta
//    R (1 - cos(pi/N)) (1.58 um for D = 10 mm, N = 125) when a flat turns to the bottom.
inline void fill_regular_polygon(std::span<XZ> out, double circumradius_m) noexcept {
  const std::size_t n = out.size();
  for (std::size_t k = 0; k < n; ++k) {
    const double th =
        -0.5 * std::numbers::pi + 2.0 * std::numbers::pi * static_cast<double>(k) / static_cast<double>(n);
    out[k] = {circumradius_m * std::cos(th), circumradius_m * std::sin(th)};
  }
  if (n > 0) out[0] = {0.0, -circumradius_m};  // exactly, not cos(-pi/2) = 6e-17
}

inline std::vector<XZ> roller_polygon(double diameter_m, int segments = 125) {
  std::vector<XZ> v(static_cast<std::size_t>(std::max(segments, 3)));
  fill_regular_polygon(v, 0.5 * diameter_m);
  return v;
}

// Height of the roller axis (body origin) that puts its lowest point (vertex 0, or the exact cylinder's
// bottom) at the gap above the substrate.
inline double roller_axis_z(double substrate_z_m, double gap_m, double diameter_m) noexcept {
  return substrate_z_m + gap_m + 0.5 * diameter_m;
}

// Largest distance between the faceted roller and the exact circle through its vertices (at a face's middle).
inline double roller_sagitta(double diameter_m, int segments) noexcept {
  return 0.5 * diameter_m * (1.0 - std::cos(std::numbers::pi / segments));
}

// Blade: a rectangle thickness_m long in x (2 mm in the study) and height_m tall, with square (90 degree)
// edges. Body origin at the front-bottom edge: the front face (the leading side, facing +x, the direction of
// travel) is x = 0, the bottom face z = 0, the body extends to x = -thickness and z = +height. Place the
// origin at (front_x, substrate_z + gap): the bottom is then at the gap.
inline void fill_blade_polygon(std::span<XZ, 4> out, double thickness_m, double height_m) noexcept {
  out[0] = {-thickness_m, 0.0};
  out[1] = {0.0, 0.0};
  out[2] = {0.0, height_m};
  out[3] = {-thickness_m, height_m};
}

inline std::vector<XZ> blade_polygon(double thickness_m, double height_m) {
  std::vector<XZ> v(4);
  fill_blade_polygon(std::span<XZ, 4>(v.data(), 4), thickness_m, height_m);
  return v;
}

// Axis-aligned box [lo, hi] (a reservoir wall or the piston as a solid body), in whatever frame lo and hi are
// given.
inline std::vector<XZ> box_polygon(XZ lo, XZ hi) {
  return {{lo.x, lo.z}, {hi.x, lo.z}, {hi.x, hi.z}, {lo.x, hi.z}};
}

// A polygon (closed) or a chain (open, two-sided: a thin wall) as a ShapeView with its bounding circle.
// The view refers to v: keep v alive and unmoved while the view is used.
inline ShapeView polygon_view(std::span<const XZ> v, bool closed) noexcept {
  ShapeView s;
  s.kind = ShapeKind::Polygon;
  s.vertices = v;
  s.closed = closed;
  if (v.empty()) return s;
  XZ lo = v[0], hi = v[0];
  for (const XZ& p : v) {
    lo = {std::min(lo.x, p.x), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.z, p.z)};
  }
  s.bound_centre = 0.5 * (lo + hi);
  double r2 = 0.0;
  for (const XZ& p : v) r2 = std::max(r2, norm2(p - s.bound_centre));
  s.bound_radius_m = std::sqrt(r2) * (1.0 + 1e-12) + 1e-15;  // a hair larger: never reject a touching sphere
  return s;
}

// The faceted roller: v from roller_polygon / fill_regular_polygon (keep it alive), R = D/2. Visits only the
// few facets near the particle (regular_polygon_contacts).
inline ShapeView roller_view(std::span<const XZ> v, double circumradius_m) noexcept {
  ShapeView s;
  s.kind = ShapeKind::RegularPolygon;
  s.vertices = v;
  s.closed = true;
  s.radius_m = circumradius_m;
  return s;
}

inline ShapeView cylinder_view(double radius_m) noexcept {
  ShapeView s;
  s.kind = ShapeKind::Cylinder;
  s.radius_m = radius_m;
  return s;
}

// The substrate (or any one-sided flat floor): solid below z = surface_z, outward normal +z.
inline ShapeView floor_view(double surface_z_m) noexcept {
  ShapeView s;
  s.kind = ShapeKind::HalfPlane;
  s.plane_point = {0.0, surface_z_m};
  s.plane_normal = {0.0, 1.0};
  return s;
}

}  // namespace spreadsim::walls
