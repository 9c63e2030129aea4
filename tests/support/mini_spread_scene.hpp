// A small spreading scene shared by tests: a blade spreads 300 cohesive particles over a 0.6 mm bed (stages,
// walls, particles pushed off the bed end), a few thousand steps, seconds to run.
#pragma once
#include <stdexcept>
#include <string>

namespace spreadsim::testing {

inline constexpr const char* kMiniSpreadScene = R"(
[scene]
name = "mini_spread"
seed = 3

[[material]]
name = "ti64"
surface_energy = "0.64 mJ/m^2"

[powder]
count = 300
radius_median = "30 um"
sigma_ln = 0.1
radius_min = "25 um"
radius_max = "35 um"

[geometry]
width_y = "0.3 mm"
reservoir_length = "0.4 mm"
reservoir_depth = "0.3 mm"
bed_length = "0.6 mm"
domain_top_z = "2 mm"

[stages]
# a short settle: the random fill's short column (the study's scenes use the default grid fill, whose tall
# column needs about 74 ms to fall)
fill = "random"
spread_velocity = "0.1 m/s"
settle_max_time = "2 ms"
piston_speed = "0.1 m/s"
final_settle_time = "1 ms"

[[tool]]
kind = "blade"
name = "blade"
thickness = "0.2 mm"
height = "0.5 mm"
gap = "80 um"
start_x = "-0.5 mm"
end_x = "0.9 mm"

[packing]
window_start = "0.1 mm"
window_length = "0.4 mm"
bin_size = "100 um"
voxel_size = "5 um"
)";

// SCENE (the mini scene, or one built on it) with its [[tool]] tables replaced by TOOL (TOML, ending in a
// blank line): the same powder and stages under another tool.
inline std::string with_tool(std::string scene, const std::string& tool) {
  const std::size_t begin = scene.find("[[tool]]"), end = scene.find("[packing]");
  if (begin == std::string::npos || end == std::string::npos || end < begin)
    throw std::logic_error("with_tool: the scene has no [[tool]] before its [packing]");
  scene.replace(begin, end - begin, tool);
  return scene;
}

}  // namespace spreadsim::testing
