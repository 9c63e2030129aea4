#include "runtime/engine/walls.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "runtime/engine/fem_skin.hpp"

namespace spreadsim {

void WallBody::refresh_view() {
  switch (shape) {
    case WallShape::PlaneZ:
      view_ = walls::floor_view(plane_z);
      bound_radius_ = 0.0;
      return;
    case WallShape::Polygon:
      view_ = walls::polygon_view(vertices, closed);
      box_ = walls::is_axis_aligned_box(vertices, closed);
      break;
    case WallShape::RegularPolygon:
      view_ = walls::roller_view(vertices, radius_m);
      break;
    case WallShape::Cylinder:
      view_ = walls::cylinder_view(radius_m);
      break;
    case WallShape::Deformable:
      view_ = walls::polygon_view(skin->outer_nodes(), true);
      // the outer radius plus a generous allowance for the rubber's deformation
      bound_radius_ = radius_m * 1.25;
      return;
  }
  // The segments' outward normals, once per pose instead of once per particle and segment (bitwise the
  // values the contact search would compute).
  const std::size_t n = vertices.size();
  const std::size_t n_seg = n < 2 ? 0 : (view_.closed ? n : n - 1);
  normals_.resize(n_seg);
  walls::outward_normals(vertices, view_.closed, normals_);
  view_.normals = normals_;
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
  rot_ = walls::rot_y(angle);
  rot_inv_ = walls::rot_y(-angle);
  velocity = s.velocity;
  omega = s.omega;
  rolling_reference_omega = rolling_spin_relative ? omega : 0.0;
  if (shape == WallShape::PlaneZ) {
    bound_x_lo = x_min;
    bound_x_hi = x_max;
    bound_z_lo = -1e300;
    bound_z_hi = plane_z;
  } else if (shape != WallShape::Deformable && (motion_kind != WallMotionKind::Tool ||
                                                (motion.omega == 0.0 && motion.osc_amplitude_rad == 0.0))) {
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

void WallBody::update_skin_reach() {
  double r2 = 0.0, r2_min = 1e300;
  for (const walls::XZ& v : skin->outer_nodes()) {
    const double d2 = walls::norm2(v - walls::XZ{centre.x, centre.z});
    r2 = std::max(r2, d2);
    r2_min = std::min(r2_min, d2);
  }
  skin_reach_m = std::sqrt(r2) * (1.0 + 1e-9);
  skin_inner_m = std::sqrt(r2_min) * (1.0 - 1e-9);
}

bool WallBody::may_reach(Vec3 x, double margin) const {
  if (!enabled) return false;
  // The bounding box first (what the candidate test was before it was exact): cheap, and never too tight.
  if (!(x.x >= bound_x_lo - margin && x.x <= bound_x_hi + margin && x.z >= bound_z_lo - margin &&
        x.z <= bound_z_hi + margin))
    return false;
  if (shape == WallShape::PlaneZ || shape == WallShape::Deformable) return true;
  const walls::XZ rel{x.x - centre.x, x.z - centre.z};
  if (shape == WallShape::Cylinder || rotating()) {
    const double R = bound_radius_ + margin;
    return walls::norm2(rel) < R * R;
  }
  const walls::XZ c = walls::rotate(rel, rot_inv_);  // body frame
  const std::span<const walls::XZ> v = vertices;
  const double m2 = margin * margin;
  if (box_) {
    const double dx = std::max({v[0].x - c.x, 0.0, c.x - v[2].x}),
                 dz = std::max({v[0].z - c.z, 0.0, c.z - v[2].z});
    return dx * dx + dz * dz < m2;
  }
  if (closed && v.size() >= 3 && walls::inside_polygon(v, c)) return true;
  const std::size_t n = v.size(), n_seg = closed ? n : (n > 0 ? n - 1 : 0);
  if (n == 1) return walls::norm2(v[0] - c) < m2;
  for (std::size_t k = 0; k < n_seg; ++k)
    if (walls::norm2(walls::closest_on_segment(v[k], v[(k + 1) % n], c).point - c) < m2) return true;
  return false;
}

bool WallBody::in_motion(double t, double horizon_s) const {
  if (!enabled) return false;
  if (shape == WallShape::Deformable) return true;
  if (motion_kind == WallMotionKind::Static || t + horizon_s < motion_start_s) return false;
  if (rotating())
    return true;  // an oscillation's rate passes through zero: rotating counts as moving throughout
  auto moving_at = [&](double tt) {
    if (tt < motion_start_s) return false;
    const walls::BodyState s = motion_kind == WallMotionKind::Tool
                                   ? walls::body_state(motion, centre0, tt - motion_start_s)
                                   : walls::piston_state(piston, centre0, tt - motion_start_s);
    return s.velocity.x != 0.0 || s.velocity.y != 0.0 || s.velocity.z != 0.0 || s.omega != 0.0;
  };
  // A motion with constant pieces (the piston's stroke, a tool's ramp and traverse) moves in between only if
  // it moves at either end, or starts in between.
  return moving_at(t) || moving_at(t + horizon_s) || (t < motion_start_s && motion_start_s <= t + horizon_s);
}

Vec3 WallBody::hit_velocity(const WallHit& h) const {
  if (shape == WallShape::Deformable) {
    const walls::XZ v = skin->surface_velocity(h.segment, h.xi);
    return {v.x, 0.0, v.z};
  }
  return point_velocity(h.point);
}

namespace {

// The skin's outer surface in world coordinates, visited only near the particle: node j sits near polar angle
// 2 pi j / N - alpha about the core centre (the skin turns with the core; rotate_y's sense), so a window of
// segments around that index holds every point within reach; a centre that may be inside the surface (deeper
// than the rubber layer) falls back to the whole polygon.
int deformable_hits(const WallBody& body, Vec3 x, double r, double reach, WallHit* out) {
  const std::span<const walls::XZ> v = body.skin->outer_nodes();
  const int n = static_cast<int>(v.size());
  const walls::XZ c{x.x, x.z}, centre{body.centre.x, body.centre.z};
  const walls::XZ rel = c - centre;
  const double d = walls::norm(rel);
  const double R = body.radius_m;
  if (d - body.skin_reach_m >= r + reach) return 0;  // beyond every node: no segment is within reach
  walls::Contacts hits;
  const double ext = 2.0 * std::numbers::pi / n;
  const double span_angle = (r + reach) / std::max(d, 1e-300);
  // A centre that may be inside the surface (a deep overlap) takes the whole-polygon path, which pushes it
  // out.
  if (d <= body.skin_reach_m || d < 0.8 * R || span_angle >= 0.5) {
    hits = walls::polygon_contacts(v, true, c, r, reach);
  } else {
    int j0 = static_cast<int>(std::floor((std::atan2(rel.z, rel.x) + body.angle) / ext));
    j0 = (j0 % n + n) % n;
    const int w = static_cast<int>(std::ceil(std::asin(std::min(1.0, span_angle)) / ext)) + 3;
    hits = walls::polygon_contacts_window(v, true, c, r, reach, j0 - w, 2 * w + 1);
  }
  for (int k = 0; k < hits.count; ++k) {
    const walls::Contact& h = hits.items[k];
    out[k].normal = {h.normal.x, 0.0, h.normal.z};
    out[k].gap = h.gap_m;
    out[k].point = {h.point_m.x, x.y, h.point_m.z};
    if (h.feature == walls::Feature::Vertex) {
      out[k].segment = h.element;
      out[k].xi = 0.0;
    } else {
      const walls::XZ a = v[h.element], b = v[(h.element + 1) % n];
      const walls::XZ e = b - a;
      out[k].segment = h.element;
      out[k].xi = std::clamp(walls::dot(h.point_m - a, e) / walls::norm2(e), 0.0, 1.0);
    }
  }
  return hits.count;
}

}  // namespace

int wall_hits(const WallBody& body, Vec3 x, double r, double reach, WallHit* out) {
  if (!body.enabled) return 0;
  if (body.shape == WallShape::Deformable) {
    const int count = deformable_hits(body, x, r, reach, out);
    for (int a = 1; a < count; ++a)
      for (int b = a; b > 0 && out[b].gap < out[b - 1].gap; --b) std::swap(out[b], out[b - 1]);
    return count;
  }
  if (body.shape == WallShape::PlaneZ) {  // the floor of the benchmark scenes: no frame change
    const double h = x.z - body.plane_z;
    if (h - r >= reach || x.x < body.x_min || x.x > body.x_max) return 0;
    out[0].normal = {0.0, 0.0, -1.0};  // a centre below the plane still pushes up
    out[0].gap = h - r;
    out[0].point = {x.x, x.y, body.plane_z};
    return 1;
  }
  const walls::XZ c_world{body.centre.x, body.centre.z};
  const walls::XZ c = walls::to_body_with({x.x, x.z}, c_world, body.rot_inv_);
  const walls::Contacts hits = body.box_ ? walls::box_contacts(body.view_, c, r, reach)
                                         : walls::shape_contacts(body.view_, c, r, reach);
  for (int k = 0; k < hits.count; ++k) {
    const walls::Contact w = walls::to_world_with(hits.items[k], c_world, body.rot_);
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
