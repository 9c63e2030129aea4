// Tool bodies: one builder per tool kind (the kinds' extents are in runtime/scene/tool_kinds.hpp). A builder
// gives a body its shape, its rest pose from the scene and, for the flexible roller, its FEM skin.
#pragma once
#include "runtime/device.hpp"
#include "runtime/scene/scene_spec.hpp"
#include "runtime/walls.hpp"

namespace spreadsim {

struct ToolBuildContext {
  Device& device;        // the flexible roller's skin runs its loops on it
  double substrate_z_m;  // the tool's bottom is at substrate_z + gap
  double width_y_m;      // the periodic width (the skin's forces are per this depth)
};

// `base` carries the body's name and contact parameters; the result moves as the tool's motion says.
WallBody build_tool_body(const ToolSpec& tool, WallBody base, const ToolBuildContext& ctx);

}  // namespace spreadsim
