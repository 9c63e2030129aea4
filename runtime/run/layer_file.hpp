// The layer of a finished run, kept for later readings (`spreadsim measure`, runtime/run/measure.hpp).
//
// DIR/layer.h5 (written by every run beside result.h5, atomically; format "spreadsim-layer", version 1):
//   /layer  attributes: magic, format_version, spreadsim_version, scene (the scene text with its overrides,
//           as /summary's "scene"), scene_source, state ("final"), time_s, window_start_m, window_length_m,
//           width_y_m, substrate_z_m, floor_only (0/1), strip_x_lo_m, strip_x_hi_m (the rows kept: centres
//           within the window and 1 mm + 2 r_max either side in x, the full width in y; a floor-only scene
//           keeps every particle), r_max_m, particles_total (in the state), particles (rows here), and the
//           tallies below (of every particle of the state, not only the rows)
//   /layer/{id, position (N x 3, m), radius (m), material (index into the scene's materials), on_tool,
//           in_layer_tool, in_layer_tool_and_detached (0/1)}, rows in ascending id, gzip-compressed
//   flag attributes (on /layer, on result.h5's /particles/final and /snapshots/<k>): excluded_on_tool,
//           excluded_on_tool_mass_kg, excluded_detached, excluded_detached_mass_kg: what the rule
//           tool_and_detached leaves out (the rule tool leaves out the same on_tool part and nothing
//           detached; "none" leaves out nothing).
// A result.h5 of this build carries the same flags in /particles/final (id order) and /snapshots/<k> (the
// snapshot's row order); an older result has none, and only packing.exclude=none can be measured from it.
#pragma once
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "runtime/analysis/layer_sample.hpp"
#include "runtime/scene/scene_spec.hpp"

namespace spreadsim {

class H5File;
class H5Reader;

inline constexpr const char* kLayerFileMagic = "spreadsim-layer";
inline constexpr std::int64_t kLayerFileVersion = 1;
inline constexpr double kLayerFileMarginM = 1e-3;  // beside the window, plus 2 r_max

// GROUP/{on_tool, in_layer_tool, in_layer_tool_and_detached} and the tally attributes (gzip-compressed).
void write_layer_flags(H5File& f, const std::string& group, const std::vector<std::uint8_t>& on_tool,
                       const std::vector<std::uint8_t>& in_layer_tool_and_detached,
                       const LayerExclusionTally& tool_and_detached);
// Reads them into SAMPLE (rows in GROUP's order, which must have SAMPLE's size); false when GROUP has none.
// Throws InputError when they are malformed.
bool read_layer_flags(const H5Reader& r, const std::string& group, LayerSample& sample);

// Writes PATH (atomically): the rows of SAMPLE (a whole state in id order) in the strip the scene's window
// gives. STATE names the state ("final").
void write_layer_file(const std::string& path, const LayerSample& sample, const SceneSpec& spec,
                      const std::string& state);

// A layer as stored in a result.h5 (/particles/final or /snapshots/<k>) or a layer.h5.
struct StoredLayer {
  LayerSample sample;      // rows in ascending id
  std::string scene_text;  // with the run's overrides ("# --set" lines)
  std::string file_kind;   // "result" or "layer"
  std::string state;       // "final" or "snapshot K"
  double ejected_mass_kg;  // the run's (a layer file: NaN)
};
// Throws InputError (the path named) for a file that is neither, a snapshot that is not there (or asked of a
// layer file), malformed contents.
StoredLayer read_stored_layer(const std::string& path, std::optional<std::size_t> snapshot);

}  // namespace spreadsim
