// Set-up of the wall bodies: the substrate (a plane for floor-only beds; a block that is also the reservoir's
// front wall for spreading scenes), the reservoir's rear wall and piston, the fill's containment walls, and
// one body per tool (its registry entry in runtime/scene/tool_kinds.hpp, built by
// runtime/setup/tool_registry.hpp).
#pragma once
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "runtime/engine/device.hpp"
#include "runtime/engine/particles.hpp"
#include "runtime/engine/walls.hpp"
#include "runtime/scene/scene_spec.hpp"

namespace spreadsim {

inline constexpr double kWallThickness_m = 1e-3;  // solid walls are boxes this thick behind their surface

struct SceneBodies {
  std::vector<WallBody> bodies;
  std::vector<std::size_t> tool_bodies;  // the tools among the bodies, in the scene's [[tool]] order
  std::vector<std::size_t> fill_bodies;  // containment walls of the fill, switched off when the piston starts
  std::size_t piston_body = SIZE_MAX;
  std::array<bool, 3> periodic{false, false, false};
  Vec3 periodic_length{};                           // lengths of the periodic axes (0 elsewhere)
  double domain_x_lo_m = 0.0, domain_x_hi_m = 0.0;  // the x range the bodies span (tools at their start)
  double window_end_x_m = 0.0;                      // the packing window's end (spreading scenes)
  double fem_critical_dt_s = 0.0;                   // the flexible roller's skin (0: none)
};

// A body's name and surface -> the body with its contact parameters (the contact set-up owns the laws).
using SurfaceBodyFactory = std::function<WallBody(const std::string& name, const SurfaceSpec& surface)>;

SceneBodies build_scene_bodies(const SceneSpec& spec, const ParticleStore& particles, Device& device,
                               const SurfaceBodyFactory& make_body);

}  // namespace spreadsim
