#include "runtime/run/checkpoint.hpp"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <functional>
#include <iterator>
#include <string_view>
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

std::vector<Vec3> read_vec3(const H5Reader& r, const std::string& path) {
  const std::vector<double> v = r.read_dataset_double(path);
  if (v.size() % 3 != 0) throw CheckpointError(path + ": not an N x 3 array");
  std::vector<Vec3> out(v.size() / 3);
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = {v[3 * i], v[3 * i + 1], v[3 * i + 2]};
  return out;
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

// ---- the checkpoint's groups: each group's writer and reader side by side (same names, same order) ----

namespace {

const std::string kHeader = "/checkpoint";
// The removal causes the first checkpoints held (bed_end, top, other); later ones are optional on reading.
constexpr int kRemovalCausesInEveryCheckpoint = 3;

// /checkpoint attributes: what the file is (magic, version) and which scene and state it holds.
void write_identity(H5File& f, const SimulationState& s) {
  const std::string& c = kHeader;
  f.write_attribute_string(c, "magic", kCheckpointMagic);
  f.write_attribute_int64(c, "format_version", kCheckpointVersion);
  f.write_attribute_string(c, "spreadsim_version", SPREADSIM_VERSION);
  f.write_attribute_string(c, "scene", s.scene_text);
  f.write_attribute_string(c, "scene_source", s.scene_source);
  f.write_attribute_int64(c, "scene_hash", as_i64(scene_text_hash(s.scene_text)));
  f.write_attribute_int64(c, "state_hash", as_i64(s.state_hash));
  f.write_attribute_string(c, "rng", "none");
  if (s.freeze.has_value()) f.write_attribute_int64(c, "numerics_freeze", *s.freeze ? 1 : 0);
}

void read_identity(const H5Reader& r, SimulationState& s) {
  const std::string& c = kHeader;
  if (!r.is_group(c) || !r.has_attribute(c, "magic") ||
      r.read_attribute_string(c, "magic") != kCheckpointMagic)
    throw CheckpointError("not a spreadsim checkpoint (no '" + std::string(kCheckpointMagic) + "' magic)");
  const std::int64_t version = r.read_attribute_int64(c, "format_version");
  if (version != kCheckpointVersion)
    throw CheckpointError("checkpoint format version " + std::to_string(version) +
                          ", this build reads version " + std::to_string(kCheckpointVersion));
  s.scene_text = r.read_attribute_string(c, "scene");
  s.scene_source = r.read_attribute_string(c, "scene_source");
  if (as_u64(r.read_attribute_int64(c, "scene_hash")) != scene_text_hash(s.scene_text))
    throw CheckpointError("the stored scene text does not match its hash (corrupt checkpoint)");
  s.state_hash = as_u64(r.read_attribute_int64(c, "state_hash"));
  if (r.has_attribute(c, "numerics_freeze")) s.freeze = r.read_attribute_int64(c, "numerics_freeze") != 0;
}

// /checkpoint attributes: the step, the sizes of the tables below, and the removed particles by cause.
struct TableSizes {
  std::size_t particles = 0, walls = 0;
};

void write_step_scalars(H5File& f, const SimulationState& s, std::size_t particles) {
  const std::string& c = kHeader;
  f.write_attribute_double(c, "dt_s", s.dt_s);
  f.write_attribute_int64(c, "particles_initial", as_i64(s.particles_initial));
  f.write_attribute_int64(c, "particles", static_cast<std::int64_t>(particles));
  f.write_attribute_int64(c, "wall_count", static_cast<std::int64_t>(s.wall_motion_start_s.size()));
  f.write_attribute_double(c, "time_s", s.time_s);
  f.write_attribute_int64(c, "steps", as_i64(s.steps));
  for (int k = 0; k < kRemovalCauses; ++k) {
    f.write_attribute_int64(c, std::string("removed_") + kRemovalCauseNames[k], as_i64(s.removed.count[k]));
    f.write_attribute_double(c, std::string("removed_mass_") + kRemovalCauseNames[k] + "_kg",
                             s.removed.mass_kg[k]);
  }
}

TableSizes read_step_scalars(const H5Reader& r, SimulationState& s) {
  const std::string& c = kHeader;
  s.dt_s = r.read_attribute_double(c, "dt_s");
  s.particles_initial = as_u64(r.read_attribute_int64(c, "particles_initial"));
  TableSizes sizes;
  sizes.particles = static_cast<std::size_t>(r.read_attribute_int64(c, "particles"));
  sizes.walls = static_cast<std::size_t>(r.read_attribute_int64(c, "wall_count"));
  s.time_s = r.read_attribute_double(c, "time_s");
  s.steps = as_u64(r.read_attribute_int64(c, "steps"));
  for (int k = 0; k < kRemovalCauses; ++k) {
    const std::string count_name = std::string("removed_") + kRemovalCauseNames[k];
    // A checkpoint older than a cause has none of it: its removals are counted under the causes it knew.
    if (k >= kRemovalCausesInEveryCheckpoint && !r.has_attribute(c, count_name)) {
      s.removed.count[k] = 0;
      s.removed.mass_kg[k] = 0.0;
      continue;
    }
    s.removed.count[k] = as_u64(r.read_attribute_int64(c, count_name));
    s.removed.mass_kg[k] =
        r.read_attribute_double(c, std::string("removed_mass_") + kRemovalCauseNames[k] + "_kg");
  }
  return sizes;
}

// /checkpoint attributes: the Simulation's run scalars (RunScalars, simulation.hpp).
void write_run_scalars(H5File& f, const RunScalars& run) {
  for_each_run_scalar(run, [&](const char* name, const auto& v) {
    using T = std::decay_t<decltype(v)>;
    if constexpr (std::is_same_v<T, double>)
      f.write_attribute_double(kHeader, name, v);
    else if constexpr (std::is_same_v<T, std::string>)
      f.write_attribute_string(kHeader, name, v);
    else if constexpr (std::is_same_v<T, std::uint64_t>)
      f.write_attribute_int64(kHeader, name, as_i64(v));
    else
      f.write_attribute_int64(kHeader, name, static_cast<std::int64_t>(v));  // Stage, bool
  });
}

void read_run_scalars(const H5Reader& r, RunScalars& run) {
  bool older_checkpoint = false;  // one without the run scalars added later
  for_each_run_scalar(run, [&](const char* name, auto& v) {
    using T = std::decay_t<decltype(v)>;
    if (!r.has_attribute(kHeader, name) &&
        std::find_if(std::begin(kRunScalarsAddedLater), std::end(kRunScalarsAddedLater),
                     [&](const char* later) { return std::string_view(later) == name; }) !=
            std::end(kRunScalarsAddedLater)) {
      older_checkpoint = true;
      return;  // an older build's checkpoint: the default stays
    }
    if constexpr (std::is_same_v<T, double>) {
      v = r.read_attribute_double(kHeader, name);
    } else if constexpr (std::is_same_v<T, std::string>) {
      v = r.read_attribute_string(kHeader, name);
    } else if constexpr (std::is_same_v<T, std::uint64_t>) {
      v = as_u64(r.read_attribute_int64(kHeader, name));
    } else if constexpr (std::is_same_v<T, Stage>) {
      const std::int64_t k = r.read_attribute_int64(kHeader, name);
      if (k < 0 || k > static_cast<std::int64_t>(Stage::Done))
        throw CheckpointError("unknown stage " + std::to_string(k));
      v = static_cast<Stage>(k);
    } else {
      v = r.read_attribute_int64(kHeader, name) != 0;  // bool
    }
  });
  // Past the settle, an older checkpoint cannot say how the settle ended.
  if (older_checkpoint && run.stage != Stage::Settle && run.stage != Stage::Fill &&
      run.stage != Stage::FixedSteps)
    run.settle_ended_by = "unknown";
}

// /particles: every field of the particle table, in the table's order.
void write_particles(H5File& f, const ParticleStore& particles) {
  f.create_group("/particles");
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
      field = read_vec3(r, p);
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

// /walls: each body's motion start and enabled flag, and the FEM skin state of the flexible ones.
void write_walls(H5File& f, const SimulationState& s) {
  f.create_group("/walls");
  f.write_dataset("/walls/motion_start_s", std::span<const double>(s.wall_motion_start_s));
  std::vector<std::int64_t> en(s.wall_enabled.begin(), s.wall_enabled.end());
  f.write_dataset("/walls/enabled", std::span<const std::int64_t>(en));
  for (std::size_t b = 0; b < s.skin_states.size(); ++b)
    if (!s.skin_states[b].empty())
      f.write_dataset("/walls/skin_" + std::to_string(b), std::span<const double>(s.skin_states[b]));
}

void read_walls(const H5Reader& r, std::size_t nw, SimulationState& s) {
  s.wall_motion_start_s = r.read_dataset_double("/walls/motion_start_s");
  for (std::int64_t e : r.read_dataset_int64("/walls/enabled")) s.wall_enabled.push_back(e != 0);
  if (s.wall_motion_start_s.size() != nw || s.wall_enabled.size() != nw)
    throw CheckpointError("/walls: expected " + std::to_string(nw) + " bodies");
  s.skin_states.assign(nw, {});
  for (std::size_t b = 0; b < nw; ++b)
    if (r.exists("/walls/skin_" + std::to_string(b)))
      s.skin_states[b] = r.read_dataset_double("/walls/skin_" + std::to_string(b));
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
  f.create_group("/history/pairs");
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
  f.create_group("/history/walls");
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
  f.create_group("/series");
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
  for (std::size_t b = 0; b < ns; ++b) {
    const std::string g = "/series/" + std::to_string(b);
    ToolSeries t;
    t.name = r.read_attribute_string(g, "name");
    t.time_s = r.read_dataset_double(g + "/time_s");
    t.force_n = read_vec3(r, g + "/force_n");
    t.torque_nm = read_vec3(r, g + "/torque_nm");
    t.position_m = read_vec3(r, g + "/position_m");
    if (t.force_n.size() != t.time_s.size() || t.torque_nm.size() != t.time_s.size() ||
        t.position_m.size() != t.time_s.size())
      throw CheckpointError(g + ": arrays of different lengths");
    series.push_back(std::move(t));
  }
}

// /snapshots/<k>: the particle snapshots taken so far (the result's /snapshots, written at the end).
void write_snapshots(H5File& f, const std::vector<ParticleSnapshot>& snapshots) {
  f.create_group("/snapshots");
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
    if (n.on_tool.size() == n.id.size())
      write_layer_flags(f, g, n.on_tool, n.in_layer_tool_and_detached, n.excluded);
  }
}

void read_snapshots(const H5Reader& r, std::vector<ParticleSnapshot>& snapshots) {
  const auto nsnap = static_cast<std::size_t>(r.read_attribute_int64("/snapshots", "count"));
  for (std::size_t k = 0; k < nsnap; ++k) {
    const std::string g = "/snapshots/" + std::to_string(k);
    ParticleSnapshot n;
    n.time_s = r.read_attribute_double(g, "time_s");
    n.position = read_vec3(r, g + "/position");
    n.velocity = read_vec3(r, g + "/velocity");
    n.radius = r.read_dataset_double(g + "/radius");
    n.id = r.read_dataset_int64(g + "/id");
    // The layer's flags (optional: a checkpoint of an older build has none, its snapshots then have none).
    LayerSample flags;
    flags.id = n.id;
    try {
      if (read_layer_flags(r, g, flags)) {
        n.on_tool = std::move(flags.on_tool);
        n.in_layer_tool_and_detached = std::move(flags.in_layer_tool_and_detached);
        n.excluded = flags.tool_and_detached;
      }
    } catch (const InputError& e) {
      throw CheckpointError(g + ": " + e.what());
    }
    snapshots.push_back(std::move(n));
  }
}

// /neighbors: the pair list's reference (ListReference).
void write_list_reference(H5File& f, const ListReference& list) {
  f.create_group("/neighbors");
  f.write_attribute_int64("/neighbors", "rebuild_pending", list.rebuild_pending ? 1 : 0);
  f.write_dataset_vec3("/neighbors/x_at_rebuild", list.x_at_rebuild);
  if (!list.half_skin.empty())
    f.write_dataset("/neighbors/half_skin", std::span<const double>(list.half_skin));
}

void read_list_reference(const H5Reader& r, SimulationState& s) {
  s.list_present = r.exists("/neighbors");
  if (!s.list_present) return;
  s.list.rebuild_pending = r.read_attribute_int64("/neighbors", "rebuild_pending") != 0;
  s.list.x_at_rebuild = read_vec3(r, "/neighbors/x_at_rebuild");
  if (r.exists("/neighbors/half_skin")) s.list.half_skin = r.read_dataset_double("/neighbors/half_skin");
}

// /timers: the run's wall-clock timers so far, so a resumed run's summary times cover the whole run.
void write_timers(H5File& f, const SimulationState::Timers& t) {
  const std::string g = "/timers";
  f.create_group(g);
  f.write_attribute_int64(g, "cover_whole_run", t.cover_whole_run ? 1 : 0);
  if (t.particle_steps_present) f.write_attribute_int64(g, "particle_steps", as_i64(t.particle_steps));
  if (t.counts_present) {
    f.write_attribute_int64(g, "counts_cover_whole_run", t.counts_cover_whole_run ? 1 : 0);
    f.write_attribute_int64(g, "neighbor_rebuilds", as_i64(t.rebuilds));
    f.write_attribute_int64(g, "removal_compactions", as_i64(t.removal_compactions));
    f.write_attribute_int64(g, "listed_pairs_max", as_i64(t.listed_pairs_max));
    f.write_attribute_int64(g, "peak_rss_bytes", as_i64(t.peak_rss_bytes));
  }
  KernelTimers::for_each(
      t.parts, [&](const char* name, double s) { f.write_attribute_double(g, std::string(name) + "_s", s); });
  std::string labels;
  std::vector<double> seconds;
  std::vector<std::uint64_t> launches;
  for (const KernelTime& k : t.kernels) {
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

void read_timers(const H5Reader& r, SimulationState::Timers& t) {
  const std::string g = "/timers";
  t = {};
  if (!r.is_group(g)) return;  // an older build's checkpoint
  t.present = true;
  t.cover_whole_run = r.read_attribute_int64(g, "cover_whole_run") != 0;
  // 053fd98 wrote /timers without particle_steps: then it is estimated at the resume, as for older builds.
  t.particle_steps_present = r.has_attribute(g, "particle_steps");
  if (t.particle_steps_present) t.particle_steps = as_u64(r.read_attribute_int64(g, "particle_steps"));
  // Checkpoints before the counts (b4b9a79 and older) restart them at the resume.
  t.counts_present = r.has_attribute(g, "neighbor_rebuilds");
  if (t.counts_present) {
    t.counts_cover_whole_run = r.read_attribute_int64(g, "counts_cover_whole_run") != 0;
    t.rebuilds = as_u64(r.read_attribute_int64(g, "neighbor_rebuilds"));
    t.removal_compactions = as_u64(r.read_attribute_int64(g, "removal_compactions"));
    t.listed_pairs_max = as_u64(r.read_attribute_int64(g, "listed_pairs_max"));
    t.peak_rss_bytes = as_u64(r.read_attribute_int64(g, "peak_rss_bytes"));
  }
  KernelTimers::for_each(t.parts, [&](const char* name, double& s) {
    s = r.read_attribute_double(g, std::string(name) + "_s");
  });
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
  for (std::size_t k = 0; k < names.size(); ++k) t.kernels.push_back({names[k], seconds[k], launches[k]});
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
  const std::vector<Vec3> position = read_vec3(r, group + "/position_m"),
                          velocity = read_vec3(r, group + "/velocity_m_s");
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
  f.create_group(kHeader);
  write_identity(f, s);
  write_step_scalars(f, s, tables.particles->size());
  write_run_scalars(f, s.run);
  write_particles(f, *tables.particles);
  write_walls(f, s);
  write_pair_history(f, tables.pair_count, tables.pair);
  write_wall_history(f, s.wall_history);
  if (s.list_present) write_list_reference(f, s.list);
  write_series(f, s.series);
  write_snapshots(f, s.snapshots);
  write_removal_log(f, "/removed", s.removed);
  if (s.timers.present) write_timers(f, s.timers);
  f.commit();
}

SimulationState read_checkpoint_file(const std::string& path) {
  SimulationState s;
  try {
    const H5Reader r(path);
    read_identity(r, s);  // first: what is not a checkpoint of this format is refused as such
    const TableSizes sizes = read_step_scalars(r, s);
    read_run_scalars(r, s.run);
    read_particles(r, sizes.particles, s.particles);
    read_walls(r, sizes.walls, s);
    read_pair_history(r, s.pair_history);
    read_wall_history(r, s.wall_history);
    read_list_reference(r, s);
    read_series(r, s.series);
    read_snapshots(r, s.snapshots);
    read_removal_log(r, "/removed", s.removed);  // after the counts (read_step_scalars)
    read_timers(r, s.timers);
  } catch (const CheckpointError& e) {
    throw CheckpointError("checkpoint " + path + ": " + e.what());
  } catch (const std::exception& e) {  // HDF5 errors: truncated, garbage, missing objects
    throw CheckpointError("checkpoint " + path + ": unreadable or incomplete (" + e.what() + ")");
  }
  return s;
}

}  // namespace spreadsim
