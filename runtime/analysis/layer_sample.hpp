// The layer of a state, apart from its evaluation: the particles (ids, positions, radii, materials) with
// their in-layer flags under every exclusion rule (packing.exclude), and the free function that turns such a
// sample and a scene's [packing] into the layer report. A run (Simulation::evaluate_layer) and `spreadsim
// measure` (runtime/run/measure.hpp, from result.h5 or layer.h5) both call evaluate_layer_sample, so a
// measure with the run's own keys gives the run's layer bit for bit.
//
// Order: the rows are in ascending stable id (as /particles/final), and the evaluation takes them in that
// order, so the layer does not depend on how the particles were indexed in memory.
// The tallies of what each rule leaves out cover every particle of the state (also those a layer file does
// not keep: powder on a tool far past the window), so they are part of the sample, not derived from its rows.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "kernels/math/vec3.hpp"
#include "runtime/analysis/layer_membership.hpp"
#include "runtime/analysis/packing.hpp"
#include "runtime/engine/device.hpp"
#include "runtime/scene/scene_spec.hpp"

namespace spreadsim {

// What one rule leaves out of the layer, over the whole state; masses summed in stable-id order.
struct LayerExclusionTally {
  std::uint64_t on_tool = 0, detached = 0;
  double on_tool_mass_kg = 0.0, detached_mass_kg = 0.0;
};

struct LayerSample {
  double time_s = 0.0;
  std::vector<std::int64_t> id;  // ascending
  std::vector<Vec3> position;
  std::vector<double> radius;
  std::vector<std::int64_t> material;  // index into the scene's materials; empty where not known (a snapshot)
  // 1: counted in the layer under that rule; on_tool: touching or within the adhesion reach of a tool. Empty
  // when the source did not store them (a result of an older build): only the rule "none" can be evaluated.
  std::vector<std::uint8_t> in_layer_tool, in_layer_tool_and_detached, on_tool;
  LayerExclusionTally tool, tool_and_detached;  // rule "none" leaves nothing out

  std::size_t size() const { return id.size(); }
  bool has_flags() const { return !id.empty() && in_layer_tool.size() == id.size(); }
  const LayerExclusionTally& tally(LayerExclusion rule) const;
};

// The layer's packing field (only the particles the rule keeps) and what the rule left out of it.
struct LayerReport {
  PackingField field;
  std::uint64_t excluded_on_tool = 0, excluded_detached = 0;
  double excluded_on_tool_mass_kg = 0.0, excluded_detached_mass_kg = 0.0;
};

// The sample of a particle table: its rows in stable-id order, the flags from `membership`, a classification
// of that table under the rule tool_and_detached (whose on_tool is also the rule tool's: classify_layer marks
// the same particles under both). The tallies are classify_layer's own counts (the rule tool's from
// on_tool alone, as classify_layer(..., Tool) would count them).
LayerSample make_layer_sample(const ParticleStore& particles, const LayerMembership& membership,
                              double time_s);

// The evaluation options the scene's [packing] and geometry give (a spreading scene: the window after the
// bed's start; a floor-only scene: the whole periodic box).
PackingOptions layer_packing_options(const SceneSpec& spec);

// The layer report of a sample under the scene's [packing] (packing.exclude picks the flags). Throws
// InputError when the rule needs flags the sample lacks, or (from evaluate_packing) for bad options.
LayerReport evaluate_layer_sample(Device& device, const LayerSample& sample, const SceneSpec& spec);

// The rows of a sample within [x_lo, x_hi] (centres; the layer file's strip), tallies kept.
LayerSample layer_sample_strip(const LayerSample& sample, double x_lo, double x_hi);

}  // namespace spreadsim
