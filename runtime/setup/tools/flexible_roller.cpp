// The flexible roller: a rigid core with prescribed motion under an FEM rubber skin (physics.md section 9).
#include <memory>

#include "runtime/engine/fem_skin.hpp"
#include "runtime/engine/walls.hpp"
#include "runtime/setup/tool_registry.hpp"

namespace spreadsim {
namespace {

constexpr const char* kKeys[] = {"diameter",       "core_diameter", "rubber_youngs",  "rubber_poisson",
                                 "rubber_density", "rubber_layers", "rubber_segments"};

void read_keys(KeyReader& r, ToolSpec& t) {
  t.diameter_m = r.quantity("diameter", dim::length, t.diameter_m, Range::positive());
  t.core_diameter_m = r.quantity("core_diameter", dim::length, t.core_diameter_m, Range::positive());
  t.rubber_youngs_pa = r.quantity("rubber_youngs", dim::pressure, t.rubber_youngs_pa, Range::positive());
  t.rubber_poisson = r.number("rubber_poisson", t.rubber_poisson, Range::open(-1.0, 0.5));
  t.rubber_density_kg_m3 =
      r.quantity("rubber_density", dim::density, t.rubber_density_kg_m3, Range::positive());
  t.rubber_layers = static_cast<int>(r.integer("rubber_layers", t.rubber_layers, 1, 1000));
  t.rubber_segments = static_cast<int>(r.integer("rubber_segments", t.rubber_segments, 3, 1000000));
  if (!(t.core_diameter_m < t.diameter_m))
    r.fail_at_key("core_diameter", "the core must be smaller than the outer diameter",
                  "< diameter = " + keys::with_unit(t.diameter_m, dim::length));
}

double radius_m(const ToolSpec& t) { return 0.5 * t.diameter_m; }
double diameter_m(const ToolSpec& t) { return t.diameter_m; }

void build_body(const ToolSpec& t, const ToolBuildContext& c, WallBody& w) {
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

}  // namespace

extern const ToolKindEntry kFlexibleRollerTool;
const ToolKindEntry kFlexibleRollerTool{.kind = ToolKind::FlexibleRoller,
                                        .name = "flexible_roller",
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
