// The result files of a run (Simulation::write_result): DIR/result.h5 (/summary, /field, /particles/final
// with the layer's flags, /tools, /removed, /snapshots), DIR/particles.xdmf (with snapshots), DIR/layer.h5
// (runtime/run/layer_file.hpp) and DIR/summary.json, each written atomically. Layout: docs/output.md.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "runtime/analysis/layer_sample.hpp"
#include "runtime/analysis/packing.hpp"
#include "runtime/engine/device.hpp"
#include "runtime/engine/system.hpp"
#include "runtime/run/simulation.hpp"
#include "runtime/scene/scene_spec.hpp"

namespace spreadsim {

class JsonObject;
class H5File;

// What the result is made of (write_result gathers it once: the layer evaluation is not cheap).
struct ResultInputs {
  const SceneSpec& spec;
  const SceneInfo& info;
  const RunScalars& run;
  const System& sys;
  const Device& device;
  std::uint64_t peak_rss_bytes;  // the run's, all its segments (run.status.wall_time_s: their wall time)
  const LayerReport& layer;
  double mass_on_tool_kg;  // particles touching or within the adhesion reach of a tool surface
  const OverlapStatistics& overlaps;
};

// Writes the result files into DIR (which must exist): SAMPLE is the layer the report IN.layer evaluated.
void write_result_files(const std::string& dir, const ResultInputs& in, const LayerSample& sample,
                        const std::vector<ToolSeries>& series,
                        const std::vector<ParticleSnapshot>& snapshots);

// This process's peak resident set size (getrusage reports KiB on Linux); 0 where it cannot tell.
std::uint64_t peak_resident_bytes();

// The summary's layer entries of a report (the packing field's means, what the rule left out, where the
// layer thins or starves), under the same keys and in the same order as in summary.json.
JsonObject layer_summary(const LayerReport& layer, const SceneSpec& spec);
// The result's /field group of a report (as in result.h5).
void write_layer_field(H5File& f, const PackingField& field, const PackingSpec& packing,
                       double ejected_mass_kg, double mass_on_tool_kg);

}  // namespace spreadsim
