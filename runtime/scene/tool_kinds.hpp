// The tool kinds: one registry entry per kind with its scene name and its extents about its reference point
// (a roller's axis, a blade's front face; both at the gap above the substrate). The parser (names, default
// start and end, the domain top, the window check), the runner (speed guard, domain bounds) and `check` all
// read these, so a new kind is one entry here plus its body builder (runtime/tool_bodies.cpp), never a
// ternary.
#pragma once
#include <cmath>
#include <stdexcept>

#include "runtime/scene/scene_spec.hpp"

namespace spreadsim {

struct ToolKindEntry {
  ToolKind kind;
  const char* name;                         // the scene's [[tool]] kind value
  double (*behind_m)(const ToolSpec&);      // x extent behind (-x of) the reference point
  double (*ahead_m)(const ToolSpec&);       // x extent ahead of it
  double (*height_m)(const ToolSpec&);      // z extent above the tool's bottom
  double (*rim_radius_m)(const ToolSpec&);  // largest distance of a surface point from the rotation axis
  bool can_rotate;                          // omega and oscillation are allowed
};

inline constexpr ToolKindEntry kToolKinds[] = {
    {ToolKind::Roller, "roller", [](const ToolSpec& t) { return 0.5 * t.diameter_m; },
     [](const ToolSpec& t) { return 0.5 * t.diameter_m; }, [](const ToolSpec& t) { return t.diameter_m; },
     [](const ToolSpec& t) { return 0.5 * t.diameter_m; }, true},
    {ToolKind::Blade, "blade", [](const ToolSpec& t) { return t.thickness_m; },
     [](const ToolSpec&) { return 0.0; }, [](const ToolSpec& t) { return t.height_m; },
     [](const ToolSpec& t) { return std::hypot(t.thickness_m, t.height_m); }, false},
    {ToolKind::FlexibleRoller, "flexible_roller", [](const ToolSpec& t) { return 0.5 * t.diameter_m; },
     [](const ToolSpec& t) { return 0.5 * t.diameter_m; }, [](const ToolSpec& t) { return t.diameter_m; },
     [](const ToolSpec& t) { return 0.5 * t.diameter_m; }, true},
};

inline const ToolKindEntry& tool_kind_entry(ToolKind kind) {
  for (const ToolKindEntry& e : kToolKinds)
    if (e.kind == kind) return e;
  throw std::logic_error("tool kind without a registry entry");
}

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
