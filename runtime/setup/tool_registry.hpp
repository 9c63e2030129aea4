// The set-up's half of the tool kinds: what a kind's body builder gets (ToolBuildContext) and the tool's body
// from its entry (runtime/scene/tool_kinds.hpp, where the entries, their list and their scene-side helpers
// are declared).
#pragma once
#include "runtime/scene/scene_spec.hpp"
#include "runtime/scene/tool_kinds.hpp"

namespace spreadsim {

class Device;
struct WallBody;

struct ToolBuildContext {
  Device& device;        // the flexible roller's skin runs its loops on it
  double substrate_z_m;  // the tool's bottom is at substrate_z + gap
  double width_y_m;      // the periodic width (the skin's forces are per this depth)
};

// `base` carries the body's name and contact parameters; the result moves as the tool's motion says.
WallBody build_tool_body(const ToolSpec& tool, WallBody base, const ToolBuildContext& ctx);

}  // namespace spreadsim
