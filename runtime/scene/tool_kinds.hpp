// The tool kinds: one entry per kind, in its own file (runtime/setup/tools/<kind>.cpp), with its scene name,
// its own scene keys, its extents about its reference point (a roller's axis, a blade's front face; both at
// the gap above the substrate), its default start and end, and its body builder. The parser (names, keys,
// defaults, the domain top, the window check), the set-up (bodies, domain bounds, the speed guard) and
// `check` all read the entry, so a new kind is a ToolKind value, one file and one row in the list
// (runtime/scene/tool_kinds.cpp), never a ternary. The entry is declared here, beside the scene it reads, so
// the parser needs nothing from runtime/setup/; its body builder works on types it only names (WallBody,
// ToolBuildContext: runtime/engine/walls.hpp, runtime/setup/tool_registry.hpp).
#pragma once
#include <algorithm>
#include <cmath>
#include <span>

#include "runtime/scene/key_reader.hpp"
#include "runtime/scene/scene_spec.hpp"

namespace spreadsim {

struct WallBody;
struct ToolBuildContext;

struct ToolKindEntry {
  ToolKind kind;
  const char* name;                          // the scene's [[tool]] kind value
  std::span<const char* const> keys;         // its own keys (read by read_keys; refused for the other kinds)
  void (*read_keys)(KeyReader&, ToolSpec&);  // reads and checks them
  double (*behind_m)(const ToolSpec&);       // x extent behind (-x of) the reference point
  double (*ahead_m)(const ToolSpec&);        // x extent ahead of it
  double (*height_m)(const ToolSpec&);       // z extent above the tool's bottom
  double (*rim_radius_m)(const ToolSpec&);   // largest distance of a surface point from the rotation axis
  bool can_rotate;                           // omega and oscillation are allowed
  // Default start and end x of its reference point (the scene's start_x / end_x when absent).
  double (*default_start_x_m)(const ToolSpec&, const GeometrySpec&);
  double (*default_end_x_m)(const ToolSpec&, const GeometrySpec&);
  // Its shape, its rest pose from the scene and, for the flexible roller, its FEM skin (called by
  // build_tool_body, runtime/setup/tool_registry.hpp).
  void (*build_body)(const ToolSpec&, const ToolBuildContext&, WallBody&);
};

std::span<const ToolKindEntry* const> tool_kinds();
const ToolKindEntry& tool_kind_entry(ToolKind kind);

// The defaults most kinds use: start clear behind the reservoir's rear wall (kToolStartClearance_m), end
// with the tool's rear past the bed's end.
inline constexpr double kToolStartClearance_m = 0.5e-3;
double start_behind_reservoir_m(const ToolSpec& t, const GeometrySpec& g);
double end_past_bed_m(const ToolSpec& t, const GeometrySpec& g);

// Highest point of a tool over its whole motion (it translates; turning keeps a roller's top).
inline double tool_top_z(const ToolSpec& t, double substrate_z_m) {
  const double travel_s = (t.end_x_m - t.start_x_m) / std::max(t.motion.velocity_m_s[0], 1e-12);
  return substrate_z_m + t.gap_m + tool_kind_entry(t.kind).height_m(t) +
         std::max(0.0, t.motion.velocity_m_s[2] * travel_s);
}

// Fastest speed of a tool's surface: translation plus rotation and oscillation at its rim.
inline double tool_rim_speed(const ToolSpec& t) {
  const MotionSpec& m = t.motion;
  return std::hypot(m.velocity_m_s[0], m.velocity_m_s[1], m.velocity_m_s[2]) +
         tool_kind_entry(t.kind).rim_radius_m(t) *
             (std::abs(m.omega_rad_s) +
              2.0 * 3.14159265358979323846 * m.oscillation_frequency_hz * m.oscillation_amplitude_rad);
}

}  // namespace spreadsim
