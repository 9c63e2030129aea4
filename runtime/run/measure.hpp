// `spreadsim measure`: the layer of a finished run evaluated again, without simulating, under any packing.*
// settings: from a result.h5 (/particles/final or /snapshots/<k>) or a layer.h5 (runtime/run/layer_file.hpp).
// The evaluation is the run's own (evaluate_layer_sample), so the run's keys give the run's summary layer
// entries bit for bit. Shared by the CLI and the C API.
//
// What it writes (never a file of the run): the summary's layer entries plus what was measured, as JSON, and
// the field (result.h5's /field layout) as HDF5 beside it; by default DIR/measure/<name>.json and .h5, DIR
// the measured file's directory, <name> from the state and the settings ("final", "final.layer",
// "snapshot_2__packing.bin_size=200um", ...); out_json overrides the JSON's path (the field goes beside it,
// extension .h5).
#pragma once
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "runtime/analysis/layer_sample.hpp"
#include "runtime/io/json.hpp"
#include "runtime/scene/scene_spec.hpp"

namespace spreadsim {

struct MeasureRequest {
  std::string path;                     // DIR/result.h5 or DIR/layer.h5
  std::vector<std::string> overrides;   // "packing.KEY=VALUE" only
  std::optional<std::size_t> snapshot;  // result.h5's /snapshots/<k> instead of the final state
  std::string out_json;                 // "" : DIR/measure/<name>.json
  int threads = 0;                      // 0: all cores
  bool write = true;                    // false: evaluate only
};

struct MeasureOutcome {
  SceneSpec spec;  // the run's scene with the requested overrides
  LayerReport report;
  JsonObject summary;  // layer_summary's entries, then measured_from, state, time_s, overrides, ...
  std::string json_path, field_path;  // what was written ("" when write = false)
};

// Throws InputError (exit 2) for a key outside packing.*, a file that is not a result or layer file, a
// missing snapshot, settings the parser or the evaluation refuses, and a rule other than "none" asked of a
// state without stored flags (an older build's result); std::runtime_error for I/O failures.
MeasureOutcome measure_layer(const MeasureRequest& request);

}  // namespace spreadsim
