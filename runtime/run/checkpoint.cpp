#include "runtime/run/checkpoint.hpp"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <functional>
#include <type_traits>

#include "runtime/hash.hpp"
#include "runtime/io/h5file.hpp"
#include "runtime/run/layer_file.hpp"

namespace spreadsim {

namespace {

constexpr const char* kOverrideMarker = "\n# Overrides (--set), applied to the scene above:\n";
constexpr const char* kOverridePrefix = "# --set ";

std::int64_t as_i64(std::uint64_t v) {
  std::int64_t out;
  std::memcpy(&out, &v, sizeof out);
  return out;
}
std::uint64_t as_u64(std::int64_t v) {
  std::uint64_t out;
  std::memcpy(&out, &v, sizeof out);
  return out;
}

// A history table's four columns, one at a time through one buffer of each kind, from HISTORY(k) for k < N:
// the records themselves are never copied (at 105,000 particles a table is 240,000 rows, 15 MB as columns).
template <class HistoryOf>
void write_history_columns(H5File& f, const std::string& g, std::size_t n, const HistoryOf& history) {
  std::vector<Vec3> springs(n);
  std::vector<std::int64_t> stuck(n);
  for (SpringHistory ContactHistory::*part : {&ContactHistory::tangential, &ContactHistory::rolling}) {
    const char* name = part == &ContactHistory::tangential ? "tangential" : "rolling";
    for (std::size_t k = 0; k < n; ++k) {
      const SpringHistory h = history(k).*part;
      springs[k] = h.spring;
      stuck[k] = h.stuck ? 1 : 0;
    }
    f.write_dataset_vec3(g + "/" + name + "_spring", springs);
    f.write_dataset(g + "/" + name + "_stuck", std::span<const std::int64_t>(stuck));
  }
}

// The four history columns of table G into RECORDS[k].history, one column at a time.
template <class Record>
void read_history_columns(const H5Reader& r, const std::string& g, std::vector<Record>& records) {
  const std::size_t n = records.size();
  for (SpringHistory ContactHistory::*part : {&ContactHistory::tangential, &ContactHistory::rolling}) {
    const std::string name = g + (part == &ContactHistory::tangential ? "/tangential" : "/rolling");
    {
      const std::vector<double> v = r.read_dataset_double(name + "_spring");
      if (v.size() != 3 * n) throw CheckpointError(g + ": arrays of different lengths");
      for (std::size_t k = 0; k < n; ++k)
        (records[k].history.*part).spring = {v[3 * k], v[3 * k + 1], v[3 * k + 2]};
    }
    const std::vector<std::int64_t> v = r.read_dataset_int64(name + "_stuck");
    if (v.size() != n) throw CheckpointError(g + ": arrays of different lengths");
    for (std::size_t k = 0; k < n; ++k) (records[k].history.*part).stuck = v[k] != 0;
  }
}

}  // namespace

std::uint64_t scene_text_hash(const std::string& text) {
  Fnv1a hash;
  hash.add(text);
  return hash.value;
}

void split_scene_source(const std::string& source_text, std::string* text,
                        std::vector<std::string>* overrides) {
  overrides->clear();
  const std::size_t at = source_text.rfind(kOverrideMarker);
  if (at == std::string::npos) {
    *text = source_text;
    return;
  }
  *text = source_text.substr(0, at);
  std::size_t pos = at + std::strlen(kOverrideMarker);
  const std::size_t prefix = std::strlen(kOverridePrefix);
  while (pos < source_text.size()) {
    const std::size_t nl = source_text.find('\n', pos);
    const std::string line = source_text.substr(pos, nl == std::string::npos ? std::string::npos : nl - pos);
    if (line.compare(0, prefix, kOverridePrefix) == 0) overrides->push_back(line.substr(prefix));
    if (nl == std::string::npos) break;
    pos = nl + 1;
  }
}

// ---- the checkpoint's tables: each one's writer and reader side by side (same names, same order) ----

namespace {

const std::string kHeader = "/checkpoint";

// /particles: every field of the particle table, in the table's order.
void write_particles(H5File& f, const ParticleStore& particles) {
  particles.for_each_field([&](const char* name, const auto& field) {
    using T = typename std::decay_t<decltype(field)>::value_type;
    const std::string p = std::string("/particles/") + name;
    if constexpr (std::is_same_v<T, Vec3>) {
      f.write_dataset_vec3(p, field);
    } else if constexpr (std::is_same_v<T, double>) {
      f.write_dataset(p, std::span<const double>(field));
    } else {
      std::vector<std::uint64_t> v(field.begin(), field.end());
      f.write_dataset(p, std::span<const std::uint64_t>(v));
    }
  });
}

void read_particles(const H5Reader& r, std::size_t n, ParticleStore& particles) {
  particles.for_each_field([&](const char* name, auto& field) {
    using T = typename std::decay_t<decltype(field)>::value_type;
    const std::string p = std::string("/particles/") + name;
    if constexpr (std::is_same_v<T, Vec3>) {
      field = r.read_dataset_vec3(p);
    } else if constexpr (std::is_same_v<T, double>) {
      field = r.read_dataset_double(p);
    } else {
      const std::vector<std::uint64_t> v = r.read_dataset_uint64(p);
      field.assign(v.begin(), v.end());
    }
    if (field.size() != n)
      throw CheckpointError(p + ": " + std::to_string(field.size()) + " rows, expected " + std::to_string(n));
  });
}

// /walls/skin_<b>: the FEM skin state of each flexible body (a rigid one has none).
void write_skins(H5File& f, const std::vector<std::vector<double>>& skins) {
  for (std::size_t b = 0; b < skins.size(); ++b)
    if (!skins[b].empty())
      f.write_dataset("/walls/skin_" + std::to_string(b), std::span<const double>(skins[b]));
}

void read_skins(const H5Reader& r, std::size_t nw, std::vector<std::vector<double>>& skins) {
  skins.assign(nw, {});
  for (std::size_t b = 0; b < nw; ++b)
    if (r.exists("/walls/skin_" + std::to_string(b)))
      skins[b] = r.read_dataset_double("/walls/skin_" + std::to_string(b));
}

// An integer column of N rows from VALUE(k), through one buffer.
template <class ValueOf>
void write_id_column(H5File& f, const std::string& path, std::size_t n, const ValueOf& value) {
  std::vector<std::uint64_t> column(n);
  for (std::size_t k = 0; k < n; ++k) column[k] = value(k);
  f.write_dataset(path, std::span<const std::uint64_t>(column));
}

// An integer column into SET(k, value) for each of its rows; the first one read sizes the table (RESIZE(n)).
template <class Resize, class Set>
void read_id_column(const H5Reader& r, const std::string& group, const std::string& name, std::size_t* n,
                    const Resize& resize, const Set& set) {
  const std::vector<std::uint64_t> column = r.read_dataset_uint64(group + "/" + name);
  if (*n == SIZE_MAX) {
    *n = column.size();
    resize(*n);
  } else if (column.size() != *n) {
    throw CheckpointError(group + ": arrays of different lengths");
  }
  for (std::size_t k = 0; k < column.size(); ++k) set(k, column[k]);
}

// /history/pairs: the contact history of every particle pair, by stable ids.
void write_pair_history(H5File& f, std::size_t n, const std::function<PairHistoryRecord(std::size_t)>& pair) {
  write_id_column(f, "/history/pairs/id_a", n, [&](std::size_t k) { return pair(k).id_a; });
  write_id_column(f, "/history/pairs/id_b", n, [&](std::size_t k) { return pair(k).id_b; });
  write_history_columns(f, "/history/pairs", n, [&](std::size_t k) { return pair(k).history; });
}

void read_pair_history(const H5Reader& r, std::vector<PairHistoryRecord>& pairs) {
  const std::string g = "/history/pairs";
  std::size_t n = SIZE_MAX;
  auto resize = [&](std::size_t rows) { pairs.assign(rows, {}); };
  read_id_column(r, g, "id_a", &n, resize, [&](std::size_t k, std::uint64_t v) { pairs[k].id_a = v; });
  read_id_column(r, g, "id_b", &n, resize, [&](std::size_t k, std::uint64_t v) { pairs[k].id_b = v; });
  read_history_columns(r, g, pairs);
}

// /history/walls: the contact history of every particle-wall contact (stable id, body index).
void write_wall_history(H5File& f, const std::vector<WallHistoryRecord>& contacts) {
  const std::size_t n = contacts.size();
  write_id_column(f, "/history/walls/id", n, [&](std::size_t k) { return contacts[k].id; });
  write_id_column(f, "/history/walls/body", n,
                  [&](std::size_t k) { return std::uint64_t{contacts[k].body}; });
  write_history_columns(f, "/history/walls", n, [&](std::size_t k) { return contacts[k].history; });
}

void read_wall_history(const H5Reader& r, std::vector<WallHistoryRecord>& contacts) {
  const std::string g = "/history/walls";
  std::size_t n = SIZE_MAX;
  auto resize = [&](std::size_t rows) { contacts.assign(rows, {}); };
  read_id_column(r, g, "id", &n, resize, [&](std::size_t k, std::uint64_t v) { contacts[k].id = v; });
  read_id_column(r, g, "body", &n, resize,
                 [&](std::size_t k, std::uint64_t v) { contacts[k].body = static_cast<std::uint32_t>(v); });
  read_history_columns(r, g, contacts);
}

// /series/<b>: the force, torque and position series of every tool so far.
void write_series(H5File& f, const std::vector<ToolSeries>& series) {
  f.write_attribute_int64("/series", "count", static_cast<std::int64_t>(series.size()));
  for (std::size_t b = 0; b < series.size(); ++b) {
    const ToolSeries& t = series[b];
    const std::string g = "/series/" + std::to_string(b);
    f.create_group(g);
    f.write_attribute_string(g, "name", t.name);
    f.write_dataset(g + "/time_s", std::span<const double>(t.time_s));
    f.write_dataset_vec3(g + "/force_n", t.force_n);
    f.write_dataset_vec3(g + "/torque_nm", t.torque_nm);
    f.write_dataset_vec3(g + "/position_m", t.position_m);
  }
}

void read_series(const H5Reader& r, std::vector<ToolSeries>& series) {
  const auto ns = static_cast<std::size_t>(r.read_attribute_int64("/series", "count"));
  series.clear();
  for (std::size_t b = 0; b < ns; ++b) {
    const std::string g = "/series/" + std::to_string(b);
    ToolSeries t;
    t.name = r.read_attribute_string(g, "name");
    t.time_s = r.read_dataset_double(g + "/time_s");
    t.force_n = r.read_dataset_vec3(g + "/force_n");
    t.torque_nm = r.read_dataset_vec3(g + "/torque_nm");
    t.position_m = r.read_dataset_vec3(g + "/position_m");
    if (t.force_n.size() != t.time_s.size() || t.torque_nm.size() != t.time_s.size() ||
        t.position_m.size() != t.time_s.size())
      throw CheckpointError(g + ": arrays of different lengths");
    series.push_back(std::move(t));
  }
}

// /snapshots/<k>: the particle snapshots taken so far with the layer's flags then (the result's /snapshots,
// written at the end).
void write_snapshots(H5File& f, const std::vector<ParticleSnapshot>& snapshots) {
  f.write_attribute_int64("/snapshots", "count", static_cast<std::int64_t>(snapshots.size()));
  for (std::size_t k = 0; k < snapshots.size(); ++k) {
    const ParticleSnapshot& n = snapshots[k];
    const std::string g = "/snapshots/" + std::to_string(k);
    f.create_group(g);
    f.write_attribute_double(g, "time_s", n.time_s);
    f.write_dataset_vec3(g + "/position", n.position);
    f.write_dataset_vec3(g + "/velocity", n.velocity);
    f.write_dataset(g + "/radius", std::span<const double>(n.radius));
    f.write_dataset(g + "/id", std::span<const std::int64_t>(n.id));
    write_layer_flags(f, g, n.on_tool, n.in_layer_tool_and_detached, n.excluded);
    write_body_poses(f, g, n.bodies);
  }
}

void read_snapshots(const H5Reader& r, std::vector<ParticleSnapshot>& snapshots, std::int64_t version) {
  const auto nsnap = static_cast<std::size_t>(r.read_attribute_int64("/snapshots", "count"));
  snapshots.clear();
  for (std::size_t k = 0; k < nsnap; ++k) {
    const std::string g = "/snapshots/" + std::to_string(k);
    ParticleSnapshot n;
    n.time_s = r.read_attribute_double(g, "time_s");
    n.position = r.read_dataset_vec3(g + "/position");
    n.velocity = r.read_dataset_vec3(g + "/velocity");
    n.radius = r.read_dataset_double(g + "/radius");
    n.id = r.read_dataset_int64(g + "/id");
    LayerSample flags;
    flags.id = n.id;
    try {
      if (!read_layer_flags(r, g, flags)) throw CheckpointError("the layer's flags are missing");
    } catch (const InputError& e) {
      throw CheckpointError(g + ": " + e.what());
    }
    n.on_tool = std::move(flags.on_tool);
    n.in_layer_tool_and_detached = std::move(flags.in_layer_tool_and_detached);
    n.excluded = flags.tool_and_detached;
    if (version >= 5) n.bodies = read_body_poses(r, g);  // (version 4 recorded none)
    snapshots.push_back(std::move(n));
  }
}

// /timers: the device's per-label kernel times (labels newline-separated, seconds, launches).
void write_kernel_times(H5File& f, const std::vector<KernelTime>& kernels) {
  const std::string g = "/timers";
  std::string labels;
  std::vector<double> seconds;
  std::vector<std::uint64_t> launches;
  for (const KernelTime& k : kernels) {
    if (k.label.find('\n') != std::string::npos) throw std::logic_error("kernel label with a newline");
    if (!labels.empty()) labels += '\n';
    labels += k.label;
    seconds.push_back(k.seconds);
    launches.push_back(k.launches);
  }
  f.write_attribute_string(g, "kernel_labels", labels);
  f.write_dataset(g + "/kernel_seconds", std::span<const double>(seconds));
  f.write_dataset(g + "/kernel_launches", std::span<const std::uint64_t>(launches));
}

void read_kernel_times(const H5Reader& r, std::vector<KernelTime>& kernels) {
  const std::string g = "/timers";
  const std::string labels = r.read_attribute_string(g, "kernel_labels");
  const std::vector<double> seconds = r.read_dataset_double(g + "/kernel_seconds");
  const std::vector<std::uint64_t> launches = r.read_dataset_uint64(g + "/kernel_launches");
  std::vector<std::string> names;
  for (std::size_t pos = 0; !labels.empty() && pos <= labels.size();) {
    const std::size_t nl = labels.find('\n', pos);
    names.push_back(labels.substr(pos, nl == std::string::npos ? std::string::npos : nl - pos));
    if (nl == std::string::npos) break;
    pos = nl + 1;
  }
  if (names.size() != seconds.size() || names.size() != launches.size())
    throw CheckpointError(g + ": " + std::to_string(names.size()) + " kernel labels, " +
                          std::to_string(seconds.size()) + " times");
  kernels.clear();
  for (std::size_t k = 0; k < names.size(); ++k) kernels.push_back({names[k], seconds[k], launches[k]});
}

// ---- the field table ----

// Where a field lives: the attribute NAME of the group OBJECT, or (NAME empty) the dataset or group OBJECT.
struct Place {
  std::string object, name;
};
Place attribute(const std::string& object, const std::string& name) { return {object, name}; }
Place at(const std::string& path) { return {path, {}}; }

// Every field of a SimulationState with its place in the file, in the file's order; the writer and the
// reader below both walk it, so a new field is one line here. Scalars are attributes (doubles as doubles,
// strings as strings, the rest as int64: uint64 by its bits), vectors datasets; a table (the particles, the
// histories, the series, the snapshots, the removal log, the kernel times, the skins) has its own writer
// and reader above. The reader reads each table after the fields above it (the removal log after the counts,
// the skins after the walls).
template <class State, class F>
void for_each_checkpoint_field(State& s, F&& f) {
  const std::string& c = kHeader;
  f(attribute(c, "scene"), s.scene_text);
  f(attribute(c, "scene_source"), s.scene_source);
  f(attribute(c, "state_hash"), s.state_hash);
  f(attribute(c, "numerics_freeze"), s.freeze);
  f(attribute(c, "dt_s"), s.dt_s);
  f(attribute(c, "particles_initial"), s.particles_initial);
  f(attribute(c, "time_s"), s.time_s);
  f(attribute(c, "steps"), s.steps);
  for (int k = 0; k < kRemovalCauses; ++k) {
    f(attribute(c, std::string("removed_") + kRemovalCauseNames[k]), s.removed.count[k]);
    f(attribute(c, std::string("removed_mass_") + kRemovalCauseNames[k] + "_kg"), s.removed.mass_kg[k]);
  }
  for_each_run_scalar(s.run, [&](const char* name, auto& v) { f(attribute(c, name), v); });
  f(at("/particles"), s.particles);
  f(at("/walls/motion_start_s"), s.wall_motion_start_s);
  f(at("/walls/enabled"), s.wall_enabled);
  f(at("/walls"), s.skin_states);
  f(at("/history/pairs"), s.pair_history);
  f(at("/history/walls"), s.wall_history);
  f(attribute("/neighbors", "rebuild_pending"), s.list.rebuild_pending);
  f(at("/neighbors/x_at_rebuild"), s.list.x_at_rebuild);
  f(at("/neighbors/half_skin"), s.list.half_skin);
  f(at("/series"), s.series);
  f(at("/snapshots"), s.snapshots);
  f(at("/removed"), s.removed);
  f(attribute("/timers", "particle_steps"), s.timers.particle_steps);
  f(attribute("/timers", "neighbor_rebuilds"), s.timers.rebuilds);
  f(attribute("/timers", "removal_compactions"), s.timers.removal_compactions);
  f(attribute("/timers", "listed_pairs_max"), s.timers.listed_pairs_max);
  f(attribute("/timers", "peak_rss_bytes"), s.timers.peak_rss_bytes);
  KernelTimers::for_each(s.timers.parts, [&](const char* name, auto& v) {
    f(attribute("/timers", std::string(name) + "_s"), v);
  });
  f(at("/timers"), s.timers.kernels);
}

std::string parent_of(const std::string& path) { return path.substr(0, path.rfind('/')); }

// Writes each field of the table; the particles and pair histories come from TABLES (the live system's).
struct FieldWriter {
  H5File& f;
  const CheckpointTables& tables;

  void group(const std::string& g) {
    if (g.empty() || f.exists(g)) return;
    group(parent_of(g));
    f.create_group(g);
  }
  template <class T>
  void operator()(const Place& p, const T& v) {
    group(p.name.empty() && !is_table<T> ? parent_of(p.object) : p.object);
    if constexpr (std::is_same_v<T, double>) {
      f.write_attribute_double(p.object, p.name, v);
    } else if constexpr (std::is_same_v<T, std::string>) {
      f.write_attribute_string(p.object, p.name, v);
    } else if constexpr (std::is_same_v<T, std::uint64_t>) {
      f.write_attribute_int64(p.object, p.name, as_i64(v));
    } else if constexpr (std::is_same_v<T, bool> || std::is_same_v<T, Stage>) {
      f.write_attribute_int64(p.object, p.name, static_cast<std::int64_t>(v));
    } else if constexpr (std::is_same_v<T, std::vector<double>>) {
      f.write_dataset(p.object, std::span<const double>(v));
    } else if constexpr (std::is_same_v<T, std::vector<Vec3>>) {
      f.write_dataset_vec3(p.object, v);
    } else if constexpr (std::is_same_v<T, std::vector<std::uint8_t>>) {
      const std::vector<std::int64_t> wide(v.begin(), v.end());
      f.write_dataset(p.object, std::span<const std::int64_t>(wide));
    } else if constexpr (std::is_same_v<T, ParticleStore>) {
      write_particles(f, *tables.particles);
    } else if constexpr (std::is_same_v<T, std::vector<std::vector<double>>>) {
      write_skins(f, v);
    } else if constexpr (std::is_same_v<T, std::vector<PairHistoryRecord>>) {
      write_pair_history(f, tables.pair_count, tables.pair);
    } else if constexpr (std::is_same_v<T, std::vector<WallHistoryRecord>>) {
      write_wall_history(f, v);
    } else if constexpr (std::is_same_v<T, std::vector<ToolSeries>>) {
      write_series(f, v);
    } else if constexpr (std::is_same_v<T, std::vector<ParticleSnapshot>>) {
      write_snapshots(f, v);
    } else if constexpr (std::is_same_v<T, RemovalTally>) {
      write_removal_log(f, p.object, v);
    } else {
      static_assert(std::is_same_v<T, std::vector<KernelTime>>, "a field type without a writer");
      write_kernel_times(f, v);
    }
  }
  // A table's writer makes its own group (write_removal_log) or writes into the one made here.
  template <class T>
  static constexpr bool is_table =
      !std::is_arithmetic_v<T> && !std::is_enum_v<T> && !std::is_same_v<T, std::string> &&
      !std::is_same_v<T, std::vector<double>> && !std::is_same_v<T, std::vector<Vec3>> &&
      !std::is_same_v<T, std::vector<std::uint8_t>> && !std::is_same_v<T, RemovalTally>;
};

// Reads each field of the table (every one is required: a missing one is an HDF5 error, "incomplete").
struct FieldReader {
  const H5Reader& r;
  std::size_t particles = 0;  // the header's row count
  std::int64_t version = kCheckpointVersion;

  template <class T>
  void operator()(const Place& p, T& v) const {
    if constexpr (std::is_same_v<T, double>) {
      v = r.read_attribute_double(p.object, p.name);
    } else if constexpr (std::is_same_v<T, std::string>) {
      v = r.read_attribute_string(p.object, p.name);
    } else if constexpr (std::is_same_v<T, std::uint64_t>) {
      v = as_u64(r.read_attribute_int64(p.object, p.name));
    } else if constexpr (std::is_same_v<T, bool>) {
      v = r.read_attribute_int64(p.object, p.name) != 0;
    } else if constexpr (std::is_same_v<T, Stage>) {
      const std::int64_t k = r.read_attribute_int64(p.object, p.name);
      if (k < 0 || k > static_cast<std::int64_t>(Stage::Done))
        throw CheckpointError("unknown stage " + std::to_string(k));
      v = static_cast<Stage>(k);
    } else if constexpr (std::is_same_v<T, std::vector<double>>) {
      v = r.read_dataset_double(p.object);
    } else if constexpr (std::is_same_v<T, std::vector<Vec3>>) {
      v = r.read_dataset_vec3(p.object);
    } else if constexpr (std::is_same_v<T, std::vector<std::uint8_t>>) {
      v.clear();
      for (std::int64_t e : r.read_dataset_int64(p.object)) v.push_back(e != 0 ? 1 : 0);
    } else if constexpr (std::is_same_v<T, ParticleStore>) {
      read_particles(r, particles, v);
    } else if constexpr (std::is_same_v<T, std::vector<std::vector<double>>>) {
      read_skins(r, static_cast<std::size_t>(r.read_attribute_int64(kHeader, "wall_count")), v);
    } else if constexpr (std::is_same_v<T, std::vector<PairHistoryRecord>>) {
      read_pair_history(r, v);
    } else if constexpr (std::is_same_v<T, std::vector<WallHistoryRecord>>) {
      read_wall_history(r, v);
    } else if constexpr (std::is_same_v<T, std::vector<ToolSeries>>) {
      read_series(r, v);
    } else if constexpr (std::is_same_v<T, std::vector<ParticleSnapshot>>) {
      read_snapshots(r, v, version);
    } else if constexpr (std::is_same_v<T, RemovalTally>) {
      if (!r.exists(p.object + "/id")) throw CheckpointError(p.object + ": the removal log is missing");
      read_removal_log(r, p.object, v);
    } else {
      static_assert(std::is_same_v<T, std::vector<KernelTime>>, "a field type without a reader");
      read_kernel_times(r, v);
    }
  }
};

// /checkpoint attributes that say what the file is (magic, version) and check it (the scene text's hash,
// the table sizes); the state's own fields are the table's.
void write_identity(H5File& f, const SimulationState& s, const CheckpointTables& tables) {
  const std::string& c = kHeader;
  f.create_group(c);
  f.write_attribute_string(c, "magic", kCheckpointMagic);
  f.write_attribute_int64(c, "format_version", kCheckpointVersion);
  f.write_attribute_string(c, "spreadsim_version", SPREADSIM_VERSION);
  f.write_attribute_int64(c, "scene_hash", as_i64(scene_text_hash(s.scene_text)));
  f.write_attribute_string(c, "rng", "none");
  f.write_attribute_int64(c, "particles", static_cast<std::int64_t>(tables.particles->size()));
  f.write_attribute_int64(c, "wall_count", static_cast<std::int64_t>(s.wall_motion_start_s.size()));
}

// Refuses what is not a checkpoint of a format this build reads (first: nothing else is read from it);
// returns the particle rows and the format version.
struct CheckpointIdentity {
  std::size_t particles;
  std::int64_t version;
};
CheckpointIdentity read_identity(const H5Reader& r) {
  const std::string& c = kHeader;
  if (!r.is_group(c) || !r.has_attribute(c, "magic") ||
      r.read_attribute_string(c, "magic") != kCheckpointMagic)
    throw CheckpointError("not a spreadsim checkpoint (no '" + std::string(kCheckpointMagic) + "' magic)");
  const std::int64_t version = r.read_attribute_int64(c, "format_version");
  if (version < kOldestReadableCheckpointVersion || version > kCheckpointVersion)
    throw CheckpointError("checkpoint format version " + std::to_string(version) +
                          ", this build (spreadsim " + SPREADSIM_VERSION + ") reads versions " +
                          std::to_string(kOldestReadableCheckpointVersion) + " to " +
                          std::to_string(kCheckpointVersion) + ": resume it with the build that wrote it" +
                          (r.has_attribute(c, "spreadsim_version")
                               ? " (spreadsim " + r.read_attribute_string(c, "spreadsim_version") + ")"
                               : std::string()));
  return {static_cast<std::size_t>(r.read_attribute_int64(c, "particles")), version};
}

void check_read_state(const H5Reader& r, const SimulationState& s) {
  if (as_u64(r.read_attribute_int64(kHeader, "scene_hash")) != scene_text_hash(s.scene_text))
    throw CheckpointError("the stored scene text does not match its hash (corrupt checkpoint)");
  const auto nw = static_cast<std::size_t>(r.read_attribute_int64(kHeader, "wall_count"));
  if (s.wall_motion_start_s.size() != nw || s.wall_enabled.size() != nw)
    throw CheckpointError("/walls: expected " + std::to_string(nw) + " bodies");
}

}  // namespace

void write_removal_log(H5File& f, const std::string& group, const RemovalTally& removed) {
  const std::vector<RemovalRecord>& log = removed.log;
  std::vector<std::uint64_t> id;
  std::vector<std::int64_t> cause;
  std::vector<double> time, radius;
  std::vector<Vec3> position, velocity;
  for (const RemovalRecord& e : log) {
    id.push_back(e.id);
    cause.push_back(static_cast<std::int64_t>(e.cause));
    time.push_back(e.time_s);
    radius.push_back(e.radius_m);
    position.push_back(e.position_m);
    velocity.push_back(e.velocity_m_s);
  }
  f.create_group(group);
  f.write_dataset(group + "/id", std::span<const std::uint64_t>(id));
  f.write_dataset(group + "/time_s", std::span<const double>(time));
  f.write_dataset_vec3(group + "/position_m", position);
  f.write_dataset_vec3(group + "/velocity_m_s", velocity);
  f.write_dataset(group + "/radius_m", std::span<const double>(radius));
  f.write_dataset(group + "/cause", std::span<const std::int64_t>(cause));
  std::string names;
  for (int k = 0; k < kRemovalCauses; ++k) {
    if (k > 0) names += ',';
    names += kRemovalCauseNames[k];
  }
  f.write_attribute_string(group, "cause_names", names);
  f.write_attribute_int64(group, "complete", log.size() == removed.total_count() ? 1 : 0);
}

void read_removal_log(const H5Reader& r, const std::string& group, RemovalTally& removed) {
  removed.log.clear();
  if (!r.exists(group + "/id")) return;
  const std::vector<std::uint64_t> id = r.read_dataset_uint64(group + "/id");
  const std::vector<double> time = r.read_dataset_double(group + "/time_s"),
                            radius = r.read_dataset_double(group + "/radius_m");
  const std::vector<Vec3> position = r.read_dataset_vec3(group + "/position_m"),
                          velocity = r.read_dataset_vec3(group + "/velocity_m_s");
  const std::vector<std::int64_t> cause = r.read_dataset_int64(group + "/cause");
  const std::size_t n = id.size();
  if (time.size() != n || radius.size() != n || position.size() != n || velocity.size() != n ||
      cause.size() != n)
    throw CheckpointError(group + ": arrays of different lengths");
  if (n > removed.total_count())
    throw CheckpointError(group + ": " + std::to_string(n) + " removals logged, " +
                          std::to_string(removed.total_count()) + " counted");
  for (std::size_t i = 0; i < n; ++i) {
    if (cause[i] < 0 || cause[i] >= kRemovalCauses)
      throw CheckpointError(group + "/cause: unknown cause " + std::to_string(cause[i]));
    removed.log.push_back(
        {id[i], time[i], position[i], velocity[i], radius[i], static_cast<RemovalCause>(cause[i])});
  }
}

void write_checkpoint_file(const std::string& path, const SimulationState& s) {
  const CheckpointTables own{&s.particles, s.pair_history.size(),
                             [&](std::size_t k) { return s.pair_history[k]; }};
  write_checkpoint_file(path, s, own);
}

void write_checkpoint_file(const std::string& path, const SimulationState& s,
                           const CheckpointTables& tables) {
  H5File f = H5File::create(path);
  write_identity(f, s, tables);
  FieldWriter writer{f, tables};
  for_each_checkpoint_field(s, writer);
  f.commit();
}

SimulationState read_checkpoint_file(const std::string& path) {
  SimulationState s;
  try {
    const H5Reader r(path);
    const CheckpointIdentity id = read_identity(r);  // first: what is not a checkpoint it reads is refused
    FieldReader reader{r, id.particles, id.version};
    for_each_checkpoint_field(s, reader);
    check_read_state(r, s);
  } catch (const CheckpointError& e) {
    throw CheckpointError("checkpoint " + path + ": " + e.what());
  } catch (const std::exception& e) {  // HDF5 errors: truncated, garbage, missing objects
    throw CheckpointError("checkpoint " + path + ": unreadable or incomplete (" + e.what() + ")");
  }
  return s;
}

}  // namespace spreadsim
