#include "runtime/setup/tool_registry.hpp"

#include "runtime/engine/walls.hpp"

namespace spreadsim {

WallBody build_tool_body(const ToolSpec& tool, WallBody base, const ToolBuildContext& ctx) {
  base.motion_kind = WallMotionKind::Tool;
  base.motion = walls::motion_from_spec(tool.motion);
  tool_kind_entry(tool.kind).build_body(tool, ctx, base);
  return base;
}

}  // namespace spreadsim
