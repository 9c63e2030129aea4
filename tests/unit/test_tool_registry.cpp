// The tool registry (runtime/scene/tool_kinds.hpp, runtime/setup/tool_registry.hpp): every kind has one
// entry; a kind's own keys are read for it and refused for the others with the kinds that own them; each
// kind's body builder makes a body whose extents are the entry's (behind, ahead, height, rim radius), so the
// parser's defaults, the domain bounds, the window check and the speed guard describe the body that is
// simulated.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>
#include <string>

#include "runtime/engine/device.hpp"
#include "runtime/engine/walls.hpp"
#include "runtime/scene/scene_parser.hpp"
#include "runtime/setup/tool_registry.hpp"

namespace spreadsim {
namespace {

TEST(ToolRegistry, EveryKindHasOneEntryWithUniqueNameAndKeys) {
  std::set<std::string> names;
  std::set<int> kinds;
  for (const ToolKindEntry* e : tool_kinds()) {
    EXPECT_TRUE(names.insert(e->name).second) << e->name;
    EXPECT_TRUE(kinds.insert(static_cast<int>(e->kind)).second) << e->name;
    EXPECT_EQ(&tool_kind_entry(e->kind), e);
    std::set<std::string> keys(e->keys.begin(), e->keys.end());
    EXPECT_EQ(keys.size(), e->keys.size()) << e->name << " lists a key twice";
    for (const char* k : {"kind", "name", "gap", "start_x", "end_x", "motion", "surface"})
      EXPECT_FALSE(keys.count(k)) << e->name << " redefines the common key " << k;
  }
  for (ToolKind k : {ToolKind::Roller, ToolKind::Blade, ToolKind::FlexibleRoller})
    EXPECT_TRUE(kinds.count(static_cast<int>(k))) << "a ToolKind without an entry";
}

std::string tool_scene(const std::string& kind, const std::string& extra) {
  return "[[material]]\nname = \"ti64\"\n[[tool]]\nkind = \"" + kind + "\"\n" + extra;
}

TEST(ToolRegistry, AnotherKindsKeyIsRefusedNamingTheKindsThatOwnIt) {
  for (const ToolKindEntry* e : tool_kinds())
    for (const ToolKindEntry* other : tool_kinds())
      for (const char* k : other->keys) {
        if (std::find(e->keys.begin(), e->keys.end(), std::string_view(k)) != e->keys.end()) continue;
        try {
          parse_scene_string(tool_scene(e->name, std::string(k) + " = 1\n"), "kinds.toml");
          ADD_FAILURE() << e->name << " accepted " << k;
        } catch (const SceneError& err) {
          const std::string m = err.what();
          EXPECT_NE(m.find("kinds.toml:"), std::string::npos) << m;
          EXPECT_NE(m.find("applies to kind = "), std::string::npos) << m;
          EXPECT_NE(m.find(std::string("\"") + other->name + "\""), std::string::npos) << m;
          EXPECT_EQ(m.find(std::string("\"") + e->name + "\""), std::string::npos) << m;
        }
      }
}

TEST(ToolRegistry, OwnKeysAreReadForTheirKind) {
  const SceneSpec r = parse_scene_string(
      tool_scene("roller", "diameter = \"6 mm\"\nsegments = 64\nexact_cylinder = true\n"), "r.toml");
  EXPECT_DOUBLE_EQ(r.tools[0].diameter_m, 6e-3);
  EXPECT_EQ(r.tools[0].segments, 64);
  EXPECT_TRUE(r.tools[0].exact_cylinder);
  const SceneSpec b =
      parse_scene_string(tool_scene("blade", "thickness = \"1 mm\"\nheight = \"3 mm\"\n"), "b.toml");
  EXPECT_DOUBLE_EQ(b.tools[0].thickness_m, 1e-3);
  EXPECT_DOUBLE_EQ(b.tools[0].height_m, 3e-3);
  // The defaults come from the entry: the blade's front face 0.5 mm behind the reservoir's rear wall, its
  // rear (1 mm behind the face) past the bed's end.
  EXPECT_DOUBLE_EQ(b.tools[0].start_x_m, b.geometry.reservoir_x0_m - kToolStartClearance_m);
  EXPECT_DOUBLE_EQ(b.tools[0].end_x_m, b.geometry.bed_length_m + 1e-3);
  EXPECT_THROW(parse_scene_string(tool_scene("flexible_roller", "core_diameter = \"12 mm\"\n"), "f.toml"),
               SceneError);
}

// The body a kind builds spans what its entry says about its reference point (x = start_x, z = the tool's
// bottom at substrate + gap).
TEST(ToolRegistry, EachBuiltBodyHasTheEntrysExtents) {
  Device device(1);
  for (const ToolKindEntry* e : tool_kinds()) {
    const SceneSpec s = parse_scene_string(tool_scene(e->name, ""), "x.toml");
    const ToolSpec& t = s.tools[0];
    const ToolBuildContext ctx{device, s.geometry.substrate_z_m, s.geometry.width_y_m};
    WallBody w = build_tool_body(t, WallBody{}, ctx);
    w.update_pose(0.0);
    const double bottom = s.geometry.substrate_z_m + t.gap_m;
    double x_lo = 0, x_hi = 0, z_lo = 0, z_hi = 0, rim = 0;
    if (w.shape == WallShape::Polygon || w.shape == WallShape::RegularPolygon) {
      x_lo = z_lo = 1e300;
      x_hi = z_hi = -1e300;
      for (const walls::XZ& v : w.vertices) {
        x_lo = std::min(x_lo, w.centre0.x + v.x);
        x_hi = std::max(x_hi, w.centre0.x + v.x);
        z_lo = std::min(z_lo, w.centre0.z + v.z);
        z_hi = std::max(z_hi, w.centre0.z + v.z);
        rim = std::max(rim, std::hypot(v.x, v.z));
      }
    } else {  // a cylinder or the flexible roller's skin: a circle of radius_m about centre0
      x_lo = w.centre0.x - w.radius_m;
      x_hi = w.centre0.x + w.radius_m;
      z_lo = w.centre0.z - w.radius_m;
      z_hi = w.centre0.z + w.radius_m;
      rim = w.radius_m;
    }
    // The entry bounds the body; a regular polygon's flats lie inside its circle by the sagitta
    // R (1 - cos(pi / n)) (its bottom flat sits on the gap), any other shape is matched exactly.
    const double sagitta = w.shape == WallShape::RegularPolygon
                               ? w.radius_m * (1.0 - std::cos(std::numbers::pi / t.segments))
                               : 0.0;
    const auto bounds = [&](double extent, double actual, const char* what) {
      EXPECT_GE(extent - actual, -1e-12) << e->name << " " << what;
      EXPECT_LE(extent - actual, sagitta + 1e-12) << e->name << " " << what;
    };
    bounds(e->behind_m(t), t.start_x_m - x_lo, "behind");
    bounds(e->ahead_m(t), x_hi - t.start_x_m, "ahead");
    EXPECT_NEAR(z_lo, bottom, 1e-12) << e->name;
    bounds(e->height_m(t), z_hi - z_lo, "height");
    EXPECT_NEAR(rim, e->rim_radius_m(t), 1e-12) << e->name;
  }
}

}  // namespace
}  // namespace spreadsim
