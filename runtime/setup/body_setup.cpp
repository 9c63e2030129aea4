#include "runtime/setup/body_setup.hpp"

#include <algorithm>

#include "kernels/walls/builders.hpp"
#include "runtime/engine/fem_skin.hpp"
#include "runtime/setup/tool_registry.hpp"

namespace spreadsim {

SceneBodies build_scene_bodies(const SceneSpec& spec, const ParticleStore& particles, Device& device,
                               const SurfaceBodyFactory& make_body) {
  const GeometrySpec& geo = spec.geometry;
  SceneBodies out;
  std::vector<WallBody>& bodies = out.bodies;
  auto box_body = [&](const std::string& name, const SurfaceSpec& surface, walls::XZ lo, walls::XZ hi) {
    WallBody w = make_body(name, surface);
    w.shape = WallShape::Polygon;
    w.centre0 = {0.5 * (lo.x + hi.x), 0.0, 0.5 * (lo.z + hi.z)};
    const walls::XZ c{w.centre0.x, w.centre0.z};
    w.vertices = walls::box_polygon(lo - c, hi - c);
    return w;
  };
  out.domain_x_lo_m = 0.0;
  out.domain_x_hi_m = geo.box_x_m;
  if (geo.floor_only) {
    WallBody floor = make_body("substrate", geo.substrate);
    floor.shape = WallShape::PlaneZ;
    floor.plane_z = geo.substrate_z_m;
    bodies.push_back(floor);
    out.periodic = {true, true, false};
    out.periodic_length = {geo.box_x_m, geo.width_y_m, 0.0};
  } else {
    const double x0 = geo.reservoir_x0_m, x1 = geo.reservoir_x0_m + geo.reservoir_length_m;
    const double z_sub = geo.substrate_z_m, z_rim = geo.reservoir_top_z_m;
    const double piston_top = z_sub - geo.reservoir_depth_m;
    const double bottom = piston_top - kWallThickness_m;
    // The substrate block also forms the reservoir's front wall (x = x1 = 0 by default, the bed's start).
    bodies.push_back(
        box_body("substrate", geo.substrate, {x1, bottom - kWallThickness_m}, {geo.bed_length_m, z_sub}));
    bodies.push_back(box_body("reservoir_rear_wall", geo.walls,
                              {x0 - kWallThickness_m, bottom - kWallThickness_m}, {x0, z_rim}));
    WallBody piston = box_body("piston", geo.substrate, {x0, bottom}, {x1, piston_top});
    piston.motion_kind = WallMotionKind::Piston;
    piston.piston.speed = spec.stages.piston_speed_m_s;
    piston.piston.stroke_m =
        spec.stages.piston_stroke_m >= 0.0 ? spec.stages.piston_stroke_m : z_sub - piston_top;
    out.piston_body = bodies.size();
    bodies.push_back(piston);
    // Containment above the rim while the powder falls from its grid (removed before the piston rises).
    double fill_top = z_rim;
    for (const Vec3& x : particles.position) fill_top = std::max(fill_top, x.z + 50e-6);
    out.fill_bodies.push_back(bodies.size());
    bodies.push_back(box_body("fill_rear", geo.walls, {x0 - kWallThickness_m, z_rim}, {x0, fill_top}));
    out.fill_bodies.push_back(bodies.size());
    bodies.push_back(box_body("fill_front", geo.walls, {x1, z_sub}, {x1 + kWallThickness_m, fill_top}));
    out.periodic = {false, true, false};
    out.periodic_length = {0.0, geo.width_y_m, 0.0};
    out.domain_x_lo_m = x0 - kWallThickness_m;
    out.domain_x_hi_m = geo.bed_length_m;
    out.window_end_x_m = spec.packing.window_start_m + spec.packing.window_length_m;
  }
  const ToolBuildContext tool_context{device, geo.substrate_z_m, geo.width_y_m};
  for (const ToolSpec& t : spec.tools) {
    WallBody w = build_tool_body(t, make_body(t.name, t.surface), tool_context);
    if (w.skin) out.fem_critical_dt_s = w.skin->critical_dt();
    out.domain_x_lo_m = std::min(out.domain_x_lo_m, t.start_x_m - tool_kind_entry(t.kind).behind_m(t));
    out.tool_bodies.push_back(bodies.size());
    bodies.push_back(w);
  }
  return out;
}

}  // namespace spreadsim
