// The blade: a 2D rectangle behind its front face (the reference point), its bottom at the gap.
#include <cmath>

#include "kernels/walls/builders.hpp"
#include "runtime/engine/walls.hpp"
#include "runtime/setup/tool_registry.hpp"

namespace spreadsim {
namespace {

constexpr const char* kKeys[] = {"thickness", "height"};

void read_keys(KeyReader& r, ToolSpec& t) {
  t.thickness_m = r.quantity("thickness", dim::length, t.thickness_m, Range::positive());
  t.height_m = r.quantity("height", dim::length, t.height_m, Range::positive());
}

double thickness_m(const ToolSpec& t) { return t.thickness_m; }
double nothing_ahead_m(const ToolSpec&) { return 0.0; }
double height_m(const ToolSpec& t) { return t.height_m; }
double rim_radius_m(const ToolSpec& t) { return std::hypot(t.thickness_m, t.height_m); }

void build_body(const ToolSpec& t, const ToolBuildContext& c, WallBody& w) {
  w.shape = WallShape::Polygon;
  w.vertices = walls::blade_polygon(t.thickness_m, t.height_m);
  w.centre0 = {t.start_x_m, 0.0, c.substrate_z_m + t.gap_m};
}

}  // namespace

extern const ToolKindEntry kBladeTool;
const ToolKindEntry kBladeTool{.kind = ToolKind::Blade,
                               .name = "blade",
                               .keys = kKeys,
                               .read_keys = read_keys,
                               .behind_m = thickness_m,
                               .ahead_m = nothing_ahead_m,
                               .height_m = height_m,
                               .rim_radius_m = rim_radius_m,
                               .can_rotate = false,
                               .default_start_x_m = start_behind_reservoir_m,
                               .default_end_x_m = end_past_bed_m,
                               .build_body = build_body};

}  // namespace spreadsim
