#include "runtime/scene/tool_kinds.hpp"

#include <stdexcept>

namespace spreadsim {

// One row per kind; each entry lives in runtime/setup/tools/<kind>.cpp.
extern const ToolKindEntry kRollerTool;
extern const ToolKindEntry kBladeTool;
extern const ToolKindEntry kFlexibleRollerTool;

namespace {
constexpr const ToolKindEntry* kToolKinds[] = {&kRollerTool, &kBladeTool, &kFlexibleRollerTool};
}  // namespace

std::span<const ToolKindEntry* const> tool_kinds() { return kToolKinds; }

const ToolKindEntry& tool_kind_entry(ToolKind kind) {
  for (const ToolKindEntry* e : kToolKinds)
    if (e->kind == kind) return *e;
  throw std::logic_error("tool kind without a registry entry");
}

double start_behind_reservoir_m(const ToolSpec& t, const GeometrySpec& g) {
  return g.reservoir_x0_m - kToolStartClearance_m - tool_kind_entry(t.kind).ahead_m(t);
}

double end_past_bed_m(const ToolSpec& t, const GeometrySpec& g) {
  return g.bed_length_m + tool_kind_entry(t.kind).behind_m(t);
}

}  // namespace spreadsim
