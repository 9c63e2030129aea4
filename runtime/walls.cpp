#include "runtime/walls.hpp"

#include <algorithm>
#include <cmath>

namespace spreadsim {

void WallBody::refresh_view() {
  switch (shape) {
    case WallShape::PlaneZ:
      view_ = walls::floor_view(plane_z);
      bound_radius_ = 0.0;
      return;
    case WallShape::Polygon:
      view_ = walls::polygon_view(vertices, closed);
      break;
    case WallShape::RegularPolygon:
      view_ = walls::roller_view(vertices, radius_m);
      break;
    case WallShape::Cylinder:
      view_ = walls::cylinder_view(radius_m);
      break;
  }
  double r2 = radius_m * radius_m;
  for (const auto& v : vertices) r2 = std::max(r2, walls::norm2(v));
  bound_radius_ = std::sqrt(r2) * (1.0 + 1e-12);
}

void WallBody::update_pose(double t) {
  refresh_view();  // cheap (O(vertices)), and always consistent with the shape fields
  walls::BodyState s{centre0, 0.0, {}, 0.0};
  if (t >= motion_start_s) {
    if (motion_kind == WallMotionKind::Tool) s = walls::body_state(motion, centre0, t - motion_start_s);
    if (motion_kind == WallMotionKind::Piston) s = walls::piston_state(piston, centre0, t - motion_start_s);
  }
  centre = s.centre;
  angle = s.angle;
  velocity = s.velocity;
  omega = s.omega;
  if (shape == WallShape::PlaneZ) {
    bound_x_lo = x_min;
    bound_x_hi = x_max;
    bound_z_lo = -1e300;
    bound_z_hi = plane_z;
  } else if (motion_kind != WallMotionKind::Tool || (motion.omega == 0.0 && motion.osc_amplitude_rad == 0.0)) {
    // not rotating: the vertices' own box
    bound_x_lo = bound_z_lo = 1e300;
    bound_x_hi = bound_z_hi = -1e300;
    for (const auto& v : vertices) {
      bound_x_lo = std::min(bound_x_lo, centre.x + v.x);
      bound_x_hi = std::max(bound_x_hi, centre.x + v.x);
      bound_z_lo = std::min(bound_z_lo, centre.z + v.z);
      bound_z_hi = std::max(bound_z_hi, centre.z + v.z);
    }
    if (vertices.empty()) {  // cylinder
      bound_x_lo = centre.x - radius_m;
      bound_x_hi = centre.x + radius_m;
      bound_z_lo = centre.z - radius_m;
      bound_z_hi = centre.z + radius_m;
    }
  } else {  // rotating: a circle about the body origin holds every pose
    bound_x_lo = centre.x - bound_radius_;
    bound_x_hi = centre.x + bound_radius_;
    bound_z_lo = centre.z - bound_radius_;
    bound_z_hi = centre.z + bound_radius_;
  }
}

int wall_hits(const WallBody& body, Vec3 x, double r, double reach, WallHit* out) {
  if (!body.enabled) return 0;
  if (body.shape == WallShape::PlaneZ) {  // the floor of the benchmark scenes: no frame change
    const double h = x.z - body.plane_z;
    if (h - r >= reach || x.x < body.x_min || x.x > body.x_max) return 0;
    out[0].normal = {0.0, 0.0, -1.0};  // a centre below the plane still pushes up
    out[0].gap = h - r;
    out[0].point = {x.x, x.y, body.plane_z};
    return 1;
  }
  const walls::XZ c_world{body.centre.x, body.centre.z};
  const walls::XZ c = walls::to_body({x.x, x.z}, c_world, body.angle);
  const walls::Contacts hits = walls::shape_contacts(body.view_, c, r, reach);
  for (int k = 0; k < hits.count; ++k) {
    const walls::Contact w = walls::to_world(hits.items[k], c_world, body.angle);
    out[k].normal = {w.normal.x, 0.0, w.normal.z};
    out[k].gap = w.gap_m;
    out[k].point = {w.point_m.x, x.y, w.point_m.z};
  }
  // Deepest first: the first hit carries the (particle, body) history.
  for (int a = 1; a < hits.count; ++a)
    for (int b = a; b > 0 && out[b].gap < out[b - 1].gap; --b) std::swap(out[b], out[b - 1]);
  return hits.count;
}

}  // namespace spreadsim
