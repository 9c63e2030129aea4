// Scene files (TOML, layout in scenes/README.md) -> SceneSpec: unit conversion, defaults, validation.
// Every error is a SceneError whose message reads
//   FILE:LINE:COL: error: KEY: message (allowed: RANGE)
// or, when the offending value came from an override,
//   override 'KEY=VALUE': error: KEY: message (allowed: RANGE)
#pragma once
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "runtime/errors.hpp"
#include "runtime/scene/scene_spec.hpp"

namespace spreadsim {

class SceneError : public InputError {
 public:
  using InputError::InputError;
};

// Overrides are "KEY.PATH=VALUE" (the CLI's --set), applied to the TOML tree before conversion. The key path
// is dotted; an element of an array of tables ([[tool]], [[material]], [[particle]]) is selected by its name
// ("tool.roller.motion.omega", "material.ti64.friction"; a tool without a name is named by its kind) or by
// its index ("particle.0.radius" or "particle[0].radius"). VALUE is parsed as a TOML value (5000, 0.2, true,
// "-250 rpm", [0, 0, -9.81]); what does not parse is taken as a string (-250 rpm, auto).
SceneSpec parse_scene_file(const std::string& path, const std::vector<std::string>& overrides = {});
SceneSpec parse_scene_string(std::string_view text, const std::string& source_name,
                             const std::vector<std::string>& overrides = {});

}  // namespace spreadsim
