#include "runtime/run/layer_file.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "runtime/errors.hpp"
#include "runtime/io/h5file.hpp"

namespace spreadsim {
namespace {

const H5WriteOptions kCompressed{0, 6};
const std::string kLayerGroup = "/layer";

std::vector<std::int64_t> widen(const std::vector<std::uint8_t>& v) { return {v.begin(), v.end()}; }

std::vector<std::uint8_t> read_flag(const H5Reader& r, const std::string& path, std::size_t n) {
  const std::vector<std::int64_t> v = r.read_dataset_int64(path);
  if (v.size() != n)
    throw InputError(path + ": " + std::to_string(v.size()) + " rows, expected " + std::to_string(n));
  std::vector<std::uint8_t> out(n);
  for (std::size_t k = 0; k < n; ++k) {
    if (v[k] != 0 && v[k] != 1) throw InputError(path + ": a flag other than 0 or 1");
    out[k] = static_cast<std::uint8_t>(v[k]);
  }
  return out;
}

// The rows of SAMPLE (flags included) in ascending id.
void sort_by_id(LayerSample& s) {
  std::vector<std::size_t> order(s.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return s.id[a] < s.id[b]; });
  auto permute = [&](auto& v) {
    if (v.size() != order.size()) return;
    auto copy = v;
    for (std::size_t k = 0; k < order.size(); ++k) v[k] = copy[order[k]];
  };
  permute(s.id);
  permute(s.position);
  permute(s.radius);
  permute(s.material);
  permute(s.on_tool);
  permute(s.in_layer_tool);
  permute(s.in_layer_tool_and_detached);
}

void read_rows(const H5Reader& r, const std::string& g, LayerSample& s) {
  s.id = r.read_dataset_int64(g + "/id");
  s.position = r.read_dataset_vec3(g + "/position");
  s.radius = r.read_dataset_double(g + "/radius");
  if (r.exists(g + "/material")) s.material = r.read_dataset_int64(g + "/material");
  if (s.position.size() != s.id.size() || s.radius.size() != s.id.size() ||
      (!s.material.empty() && s.material.size() != s.id.size()))
    throw InputError(g + ": id, position, radius and material differ in length");
}

StoredLayer read_layer_file(const H5Reader& r) {
  if (r.read_attribute_string(kLayerGroup, "magic") != kLayerFileMagic)
    throw InputError("not a spreadsim layer file (magic differs)");
  const std::int64_t version = r.read_attribute_int64(kLayerGroup, "format_version");
  if (version != kLayerFileVersion)
    throw InputError("layer file format version " + std::to_string(version) + ", this build reads " +
                     std::to_string(kLayerFileVersion));
  StoredLayer out;
  out.file_kind = "layer";
  out.scene_text = r.read_attribute_string(kLayerGroup, "scene");
  out.state = r.read_attribute_string(kLayerGroup, "state");
  out.ejected_mass_kg = std::numeric_limits<double>::quiet_NaN();
  out.sample.time_s = r.read_attribute_double(kLayerGroup, "time_s");
  read_rows(r, kLayerGroup, out.sample);
  if (!read_layer_flags(r, kLayerGroup, out.sample)) throw InputError("layer file without its flags");
  return out;
}

StoredLayer read_result_file(const H5Reader& r, std::optional<std::size_t> snapshot) {
  StoredLayer out;
  out.file_kind = "result";
  out.scene_text = r.read_attribute_string("/summary", "scene");
  out.ejected_mass_kg = r.has_attribute("/summary", "ejected_mass_kg")
                            ? r.read_attribute_double("/summary", "ejected_mass_kg")
                            : std::numeric_limits<double>::quiet_NaN();
  std::string g = "/particles/final";
  if (snapshot) {
    g = "/snapshots/" + std::to_string(*snapshot);
    if (!r.is_group(g)) {
      std::size_t count = 0;
      if (r.is_group("/snapshots")) count = r.list_group("/snapshots").size();
      throw InputError("--snapshot " + std::to_string(*snapshot) + ": the result has " +
                       (count == 0
                            ? std::string("no snapshots (output.snapshot_interval was 0)")
                            : std::to_string(count) + " snapshots (0.." + std::to_string(count - 1) + ")"));
    }
    out.state = "snapshot " + std::to_string(*snapshot);
    out.sample.time_s = r.read_attribute_double(g, "time_s");
  } else {
    if (!r.is_group(g)) throw InputError("the result has no /particles/final");
    out.state = "final";
    out.sample.time_s = r.read_attribute_double("/summary", "simulated_time_s");
  }
  read_rows(r, g, out.sample);
  read_layer_flags(r, g, out.sample);  // absent in an older build's result: the rows alone
  sort_by_id(out.sample);
  return out;
}

}  // namespace

void write_layer_flags(H5File& f, const std::string& group, const std::vector<std::uint8_t>& on_tool,
                       const std::vector<std::uint8_t>& in_layer_tool_and_detached,
                       const LayerExclusionTally& t) {
  std::vector<std::int64_t> in_layer_tool(on_tool.size());
  for (std::size_t k = 0; k < on_tool.size(); ++k) in_layer_tool[k] = on_tool[k] ? 0 : 1;
  f.write_dataset(group + "/on_tool", std::span<const std::int64_t>(widen(on_tool)), {}, kCompressed);
  f.write_dataset(group + "/in_layer_tool", std::span<const std::int64_t>(in_layer_tool), {}, kCompressed);
  f.write_dataset(group + "/in_layer_tool_and_detached",
                  std::span<const std::int64_t>(widen(in_layer_tool_and_detached)), {}, kCompressed);
  f.write_attribute_int64(group, "excluded_on_tool", static_cast<std::int64_t>(t.on_tool));
  f.write_attribute_double(group, "excluded_on_tool_mass_kg", t.on_tool_mass_kg);
  f.write_attribute_int64(group, "excluded_detached", static_cast<std::int64_t>(t.detached));
  f.write_attribute_double(group, "excluded_detached_mass_kg", t.detached_mass_kg);
}

bool read_layer_flags(const H5Reader& r, const std::string& group, LayerSample& s) {
  if (!r.exists(group + "/in_layer_tool_and_detached")) return false;
  const std::size_t n = s.size();
  s.on_tool = read_flag(r, group + "/on_tool", n);
  s.in_layer_tool = read_flag(r, group + "/in_layer_tool", n);
  s.in_layer_tool_and_detached = read_flag(r, group + "/in_layer_tool_and_detached", n);
  LayerExclusionTally& t = s.tool_and_detached;
  t.on_tool = static_cast<std::uint64_t>(r.read_attribute_int64(group, "excluded_on_tool"));
  t.on_tool_mass_kg = r.read_attribute_double(group, "excluded_on_tool_mass_kg");
  t.detached = static_cast<std::uint64_t>(r.read_attribute_int64(group, "excluded_detached"));
  t.detached_mass_kg = r.read_attribute_double(group, "excluded_detached_mass_kg");
  s.tool = {t.on_tool, 0, t.on_tool_mass_kg, 0.0};
  return true;
}

void write_layer_file(const std::string& path, const LayerSample& whole, const SceneSpec& spec,
                      const std::string& state) {
  double r_max = 0.0;
  for (double r : whole.radius) r_max = std::max(r_max, r);
  const double margin = kLayerFileMarginM + 2.0 * r_max;
  const bool floor_only = spec.geometry.floor_only;
  const double inf = std::numeric_limits<double>::infinity();
  const double lo = floor_only ? -inf : spec.packing.window_start_m - margin;
  const double hi = floor_only ? inf : spec.packing.window_start_m + spec.packing.window_length_m + margin;
  const LayerSample s = layer_sample_strip(whole, lo, hi);
  H5File f = H5File::create(path);
  f.create_group(kLayerGroup);
  f.write_attribute_string(kLayerGroup, "magic", kLayerFileMagic);
  f.write_attribute_int64(kLayerGroup, "format_version", kLayerFileVersion);
  f.write_attribute_string(kLayerGroup, "spreadsim_version", SPREADSIM_VERSION);
  f.write_attribute_string(kLayerGroup, "scene", spec.source_text);
  f.write_attribute_string(kLayerGroup, "scene_source", spec.source_path);
  f.write_attribute_string(kLayerGroup, "state", state);
  f.write_attribute_double(kLayerGroup, "time_s", whole.time_s);
  f.write_attribute_double(kLayerGroup, "window_start_m", spec.packing.window_start_m);
  f.write_attribute_double(kLayerGroup, "window_length_m", spec.packing.window_length_m);
  f.write_attribute_double(kLayerGroup, "width_y_m", spec.geometry.width_y_m);
  f.write_attribute_double(kLayerGroup, "substrate_z_m", spec.geometry.substrate_z_m);
  f.write_attribute_int64(kLayerGroup, "floor_only", floor_only ? 1 : 0);
  f.write_attribute_double(kLayerGroup, "strip_x_lo_m", lo);
  f.write_attribute_double(kLayerGroup, "strip_x_hi_m", hi);
  f.write_attribute_double(kLayerGroup, "r_max_m", r_max);
  f.write_attribute_int64(kLayerGroup, "particles_total", static_cast<std::int64_t>(whole.size()));
  f.write_attribute_int64(kLayerGroup, "particles", static_cast<std::int64_t>(s.size()));
  f.write_dataset(kLayerGroup + "/id", std::span<const std::int64_t>(s.id), {}, kCompressed);
  f.write_dataset_vec3(kLayerGroup + "/position", s.position, kCompressed);
  f.write_dataset(kLayerGroup + "/radius", std::span<const double>(s.radius), {}, kCompressed);
  f.write_dataset(kLayerGroup + "/material", std::span<const std::int64_t>(s.material), {}, kCompressed);
  write_layer_flags(f, kLayerGroup, s.on_tool, s.in_layer_tool_and_detached, s.tool_and_detached);
  f.commit();
}

StoredLayer read_stored_layer(const std::string& path, std::optional<std::size_t> snapshot) {
  try {
    const H5Reader r(path);
    if (r.is_group(kLayerGroup)) {
      if (snapshot) throw InputError("--snapshot: a layer file holds the final state only (use result.h5)");
      return read_layer_file(r);
    }
    if (r.is_group("/summary") && r.has_attribute("/summary", "scene")) return read_result_file(r, snapshot);
    throw InputError("neither a spreadsim result (result.h5) nor a layer file (layer.h5)");
  } catch (const InputError& e) {
    throw InputError(path + ": " + e.what());
  } catch (const std::runtime_error& e) {  // HDF5: unreadable, truncated, a missing object
    throw InputError(path + ": " + e.what());
  }
}

}  // namespace spreadsim
