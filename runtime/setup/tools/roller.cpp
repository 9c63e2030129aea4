// The rigid roller: the study's regular polygon (125 facets) or an exact cylinder, its axis above the gap.
#include "kernels/walls/builders.hpp"
#include "runtime/engine/walls.hpp"
#include "runtime/setup/tool_registry.hpp"

namespace spreadsim {
namespace {

constexpr const char* kKeys[] = {"diameter", "segments", "exact_cylinder"};

void read_keys(KeyReader& r, ToolSpec& t) {
  t.diameter_m = r.quantity("diameter", dim::length, t.diameter_m, Range::positive());
  t.segments = static_cast<int>(r.integer("segments", t.segments, 3, 1000000));
  t.exact_cylinder = r.boolean("exact_cylinder", t.exact_cylinder);
}

double radius_m(const ToolSpec& t) { return 0.5 * t.diameter_m; }
double diameter_m(const ToolSpec& t) { return t.diameter_m; }

void build_body(const ToolSpec& t, const ToolBuildContext& c, WallBody& w) {
  w.radius_m = 0.5 * t.diameter_m;
  if (t.exact_cylinder) {
    w.shape = WallShape::Cylinder;
  } else {
    w.shape = WallShape::RegularPolygon;
    w.vertices = walls::roller_polygon(t.diameter_m, t.segments);
  }
  w.centre0 = {t.start_x_m, 0.0, walls::roller_axis_z(c.substrate_z_m, t.gap_m, t.diameter_m)};
}

}  // namespace

extern const ToolKindEntry kRollerTool;
const ToolKindEntry kRollerTool{.kind = ToolKind::Roller,
                                .name = "roller",
                                .keys = kKeys,
                                .read_keys = read_keys,
                                .behind_m = radius_m,
                                .ahead_m = radius_m,
                                .height_m = diameter_m,
                                .rim_radius_m = radius_m,
                                .can_rotate = true,
                                .default_start_x_m = start_behind_reservoir_m,
                                .default_end_x_m = end_past_bed_m,
                                .build_body = build_body};

}  // namespace spreadsim
