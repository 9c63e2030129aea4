#include "runtime/run/measure.hpp"

#include <filesystem>

#include "runtime/engine/device.hpp"
#include "runtime/errors.hpp"
#include "runtime/io/h5file.hpp"
#include "runtime/run/checkpoint.hpp"
#include "runtime/run/layer_file.hpp"
#include "runtime/run/result_file.hpp"
#include "runtime/run/simulation.hpp"
#include "runtime/scene/scene_parser.hpp"

namespace fs = std::filesystem;

namespace spreadsim {
namespace {

std::string trimmed(const std::string& s) {
  const std::size_t b = s.find_first_not_of(" \t"), e = s.find_last_not_of(" \t");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

// Only the layer's evaluation can change without simulating again.
void require_packing_keys(const std::vector<std::string>& overrides) {
  for (const std::string& o : overrides) {
    const std::size_t eq = o.find('=');
    const std::string key = trimmed(o.substr(0, eq));
    if (eq == std::string::npos || key.empty())
      throw InputError("--set " + o + ": expected packing.KEY=VALUE");
    if (key.rfind("packing.", 0) != 0)
      throw InputError("--set " + key + ": measure changes only packing.* keys (the layer's evaluation); " +
                       key + " changes the simulation: run the scene again with it");
  }
}

// "packing.bin_size=200 um" -> "packing.bin_size=200um": letters, digits and ._=+- kept, others dropped.
std::string name_part(const std::string& s) {
  std::string out;
  for (char c : s)
    if (std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '=' || c == '+' ||
        c == '-')
      out += c;
  return out;
}

std::string default_name(const MeasureRequest& q, const std::string& file_kind) {
  std::string name = q.snapshot ? "snapshot_" + std::to_string(*q.snapshot) : "final";
  if (file_kind == "layer") name += ".layer";
  for (const std::string& o : q.overrides) name += "__" + name_part(o);
  if (name.size() > 200) name = name.substr(0, 180) + "__" + std::to_string(std::hash<std::string>{}(name));
  return name;
}

bool same_file(const fs::path& a, const fs::path& b) {
  std::error_code ec;
  return fs::exists(a, ec) && fs::exists(b, ec) && fs::equivalent(a, b, ec);
}

}  // namespace

MeasureOutcome measure_layer(const MeasureRequest& q) {
  require_packing_keys(q.overrides);
  StoredLayer stored = read_stored_layer(q.path, q.snapshot);
  std::string text;
  std::vector<std::string> overrides;
  split_scene_source(stored.scene_text, &text, &overrides);
  overrides.insert(overrides.end(), q.overrides.begin(), q.overrides.end());
  MeasureOutcome out;
  out.spec = parse_scene_string(text, q.path, overrides);
  Device device(q.threads);
  out.report = evaluate_layer_sample(device, stored.sample, out.spec);
  out.summary = layer_summary(out.report, out.spec);
  JsonObject& s = out.summary;
  s.set("measured_from", q.path);
  s.set("measured_file_kind", stored.file_kind);
  s.set("state", stored.state);
  s.set("state_time_s", stored.sample.time_s);
  std::string joined;
  for (const std::string& o : q.overrides) joined += (joined.empty() ? "" : "\n") + o;
  s.set("overrides", joined);
  s.set("spreadsim_version", std::string(SPREADSIM_VERSION));
  s.set("scene", out.spec.source_text);
  if (!q.write) return out;

  const fs::path source = fs::path(q.path);
  const fs::path dir = source.parent_path().empty() ? fs::path(".") : source.parent_path();
  const fs::path json = q.out_json.empty() ? dir / "measure" / (default_name(q, stored.file_kind) + ".json")
                                           : fs::path(q.out_json);
  const fs::path field = fs::path(json).replace_extension(".h5");
  for (const char* own : {"result.h5", "layer.h5", "summary.json", "checkpoint.h5", "COMPLETE", "INCOMPLETE"})
    for (const fs::path& p : {json, field})
      if (same_file(p, dir / own) || same_file(p, source))
        throw InputError("--out " + p.string() +
                         ": that is a file of the run; measure writes only new files");
  if (json == field) throw InputError("--out " + json.string() + ": give a name ending in .json");
  if (!json.parent_path().empty()) fs::create_directories(json.parent_path());
  H5File f = H5File::create(field.string());
  write_layer_field(f, out.report.field, out.spec.packing, stored.ejected_mass_kg,
                    stored.sample.tool.on_tool_mass_kg);
  f.create_group("/measure");
  f.write_attribute_string("/measure", "summary", s.str(false));
  f.commit();
  s.write(json.string());
  out.json_path = json.string();
  out.field_path = field.string();
  return out;
}

}  // namespace spreadsim
