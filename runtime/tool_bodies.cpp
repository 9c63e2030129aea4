#include "runtime/tool_bodies.hpp"

#include <memory>
#include <stdexcept>

#include "runtime/fem_skin.hpp"

namespace spreadsim {
namespace {

// A blade: a 2D rectangle behind its front face (the reference point), its bottom at the gap.
void build_blade(const ToolSpec& t, const ToolBuildContext& c, WallBody& w) {
  w.shape = WallShape::Polygon;
  w.vertices = walls::blade_polygon(t.thickness_m, t.height_m);
  w.centre0 = {t.start_x_m, 0.0, c.substrate_z_m + t.gap_m};
}

// A rigid roller: the study's regular polygon (125 facets) or an exact cylinder, its axis above the gap.
void build_roller(const ToolSpec& t, const ToolBuildContext& c, WallBody& w) {
  w.radius_m = 0.5 * t.diameter_m;
  if (t.exact_cylinder) {
    w.shape = WallShape::Cylinder;
  } else {
    w.shape = WallShape::RegularPolygon;
    w.vertices = walls::roller_polygon(t.diameter_m, t.segments);
  }
  w.centre0 = {t.start_x_m, 0.0, walls::roller_axis_z(c.substrate_z_m, t.gap_m, t.diameter_m)};
}

// A flexible roller: a rigid core with prescribed motion under an FEM rubber skin (physics.md section 9).
void build_flexible_roller(const ToolSpec& t, const ToolBuildContext& c, WallBody& w) {
  FemSkinParams fp;
  fp.inner_radius_m = 0.5 * t.core_diameter_m;
  fp.outer_radius_m = 0.5 * t.diameter_m;
  fp.segments = t.rubber_segments;
  fp.layers = t.rubber_layers;
  fp.youngs_modulus_pa = t.rubber_youngs_pa;
  fp.poisson_ratio = t.rubber_poisson;
  fp.density_kg_m3 = t.rubber_density_kg_m3;
  fp.depth_m = c.width_y_m;
  const double R = 0.5 * t.diameter_m;
  w.centre0 = {t.start_x_m, 0.0, c.substrate_z_m + t.gap_m + R};
  fp.centre_m = {w.centre0.x, w.centre0.z};
  w.shape = WallShape::Deformable;
  w.radius_m = R;
  w.skin = std::make_shared<FemSkin>(c.device, fp);
  w.skin->reset_rigid({w.centre0.x, w.centre0.z}, 0.0, {0.0, 0.0}, 0.0);
}

struct ToolBuilder {
  ToolKind kind;
  void (*build)(const ToolSpec&, const ToolBuildContext&, WallBody&);
};
constexpr ToolBuilder kBuilders[] = {
    {ToolKind::Roller, build_roller},
    {ToolKind::Blade, build_blade},
    {ToolKind::FlexibleRoller, build_flexible_roller},
};

}  // namespace

WallBody build_tool_body(const ToolSpec& tool, WallBody base, const ToolBuildContext& ctx) {
  base.motion_kind = WallMotionKind::Tool;
  base.motion = walls::motion_from_spec(tool.motion);
  for (const ToolBuilder& b : kBuilders)
    if (b.kind == tool.kind) {
      b.build(tool, ctx, base);
      return base;
    }
  throw std::logic_error("tool kind '" + tool.name + "' has no body builder");
}

}  // namespace spreadsim
