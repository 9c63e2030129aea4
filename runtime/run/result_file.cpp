#include "runtime/run/result_file.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <variant>

#include "runtime/io/h5file.hpp"
#include "runtime/io/json.hpp"
#include "runtime/io/xdmf.hpp"
#include "runtime/run/checkpoint.hpp"
#include "runtime/run/layer_file.hpp"

namespace spreadsim {

std::uint64_t peak_resident_bytes() {
  rusage u{};
  if (::getrusage(RUSAGE_SELF, &u) != 0 || u.ru_maxrss < 0) return 0;
  return static_cast<std::uint64_t>(u.ru_maxrss) * 1024u;
}

namespace {

// The summary, written as /summary attributes of result.h5 and as summary.json (the same keys and values;
// booleans are 0/1 integers in HDF5). The entries keep their order: it is the order of both files.
using SummaryValue = std::variant<double, std::int64_t, bool, std::string>;

struct SummaryEntries {
  std::vector<std::pair<std::string, SummaryValue>> entries;
  void put(const char* key, SummaryValue v) { entries.emplace_back(key, std::move(v)); }
};

SummaryValue as_count(std::uint64_t v) { return SummaryValue(static_cast<std::int64_t>(v)); }

void put_run_identity(SummaryEntries& e, const ResultInputs& in) {
  e.put("spreadsim_version", std::string(SPREADSIM_VERSION));
  e.put("scene_name", in.spec.name);
  e.put("complete", in.run.status.complete);
  e.put("stop_reason",
        in.run.status.stop_reason.empty() ? std::string("incomplete") : in.run.status.stop_reason);
  e.put("stage", std::string(stage_name(in.run.stage)));
  e.put("settle_ended_by", in.run.settle_ended_by);
  e.put("settle_end_kinetic_energy_j", in.run.settle_end_kinetic_energy_j);
  e.put("settle_end_speed_rms_m_s", in.run.settle_end_speed_rms_m_s);
  // The criterion the scene's settle used, and its threshold (the other one null).
  const std::optional<double>& rms = in.spec.stages.settle_speed_rms_m_s;
  e.put("settle_criterion", std::string(rms ? "speed_rms" : "kinetic_energy"));
  e.put("settle_kinetic_energy_threshold_j",
        rms ? std::numeric_limits<double>::quiet_NaN() : in.spec.stages.settle_kinetic_energy_j);
  e.put("settle_speed_rms_threshold_m_s", rms.value_or(std::numeric_limits<double>::quiet_NaN()));
}

void put_layer_quality(SummaryEntries& e, const PackingField& field, const SceneSpec& spec) {
  e.put("packing_fraction_mean", field.packing_fraction_mean);
  e.put("packing_fraction_std", field.packing_fraction_std);
  e.put("mean_layer_height_m", field.mean_layer_height_m);
  e.put("layer_height_std_m", field.layer_height_std_m);
  e.put("roughness_sa_m", field.roughness_sa_m);
  e.put("roughness_sq_m", field.roughness_sq_m);
  e.put("empty_bin_fraction", field.empty_bin_fraction);
  e.put("mean_effective_depth_m", field.mean_effective_depth_m);
  e.put("particles_in_window", as_count(static_cast<std::uint64_t>(field.particles_in_window)));
  // The layer under every bin-height reading (docs/physics.md section 8), the powder laid per area (needs no
  // height) and phi over the nominal gap (the tool's gap; NaN without a tool).
  e.put("bin_height", std::string(kBinHeightNames[static_cast<int>(field.bin_height)]));
  e.put("subbin_size_m", field.subbin_size_m);
  for (int k = 0; k < kBinHeightReadings; ++k) {
    const std::string name = kBinHeightNames[k];
    const ReadingSummary& r = field.readings[k];
    e.put(("packing_fraction_mean_" + name).c_str(), r.packing_fraction_mean);
    e.put(("packing_fraction_std_" + name).c_str(), r.packing_fraction_std);
    e.put(("mean_layer_height_m_" + name).c_str(), r.mean_layer_height_m);
    e.put(("layer_height_std_m_" + name).c_str(), r.layer_height_std_m);
  }
  const double gap_m =
      spec.tools.empty() ? std::numeric_limits<double>::quiet_NaN() : spec.tools.front().gap_m;
  // The column profile's trend along x with its standard error (is the layer's density steady along the
  // window, or does it fall as the pile runs out?).
  e.put("column_packing_fraction_slope_per_m", field.column_packing_fraction_trend.slope);
  e.put("column_packing_fraction_slope_se_per_m", field.column_packing_fraction_trend.slope_se);
  e.put("column_effective_depth_slope", field.column_effective_depth_trend.slope);
  e.put("column_effective_depth_slope_se", field.column_effective_depth_trend.slope_se);
  e.put("powder_laid_per_area_m", field.mean_effective_depth_m);
  e.put("nominal_gap_m", gap_m);
  e.put("packing_fraction_nominal_gap", field.mean_effective_depth_m / gap_m);
}

void put_run_progress(SummaryEntries& e, const ResultInputs& in) {
  const System& sys = in.sys;
  const ParticleStore& p = sys.particles();
  // The particles integrated, summed over the steps (not today's count times the steps: powder leaves).
  const double wall_time_s = in.run.status.wall_time_s;
  const double pss = wall_time_s > 0 ? static_cast<double>(sys.particle_steps()) / wall_time_s : 0.0;
  e.put("wall_time_s", wall_time_s);
  e.put("particle_steps", as_count(sys.particle_steps()));
  e.put("particle_steps_per_s", pss);
  e.put("time_step_s", in.info.dt_s);
  e.put("critical_time_step_s", in.info.dt_critical_s);
  e.put("normal_law", std::string(normal_law_name(in.info.features.normal_law)));
  // Which pair loop ran (the same trajectory either way): the SIMD lanes, or the scalar loop that the Hertz
  // law and scenes of several materials keep.
  e.put("pair_kernel", std::string(sys.pair_lanes_mixed() ? "simd_lanes_mixed"
                                   : sys.pair_lanes()     ? "simd_lanes"
                                                          : "scalar"));
  e.put("steps", as_count(sys.steps_done()));
  e.put("simulated_time_s", sys.time_s());
  e.put("particles", as_count(p.size()));
  e.put("particles_initial", as_count(in.info.particles));
  e.put("ejected_particles", as_count(sys.removed_count()));
  e.put("ejected_mass_kg", sys.removed_mass_kg());
  for (int c = 0; c < kRemovalCauses;
       ++c) {  // where the powder went: off the bed's end, over the top, elsewhere
    e.put((std::string("ejected_") + kRemovalCauseNames[c]).c_str(), as_count(sys.removed().count[c]));
    e.put((std::string("ejected_") + kRemovalCauseNames[c] + "_mass_kg").c_str(), sys.removed().mass_kg[c]);
  }
}

// What the exclusion rule left out, and where the layer thins or starves (`measure` reports these too).
void put_layer_exclusion(SummaryEntries& e, const LayerReport& layer, LayerExclusion exclude) {
  e.put("layer_exclusion", std::string(layer_exclusion_name(exclude)));
  e.put("excluded_on_tool", as_count(layer.excluded_on_tool));
  e.put("excluded_on_tool_mass_kg", layer.excluded_on_tool_mass_kg);
  e.put("excluded_detached", as_count(layer.excluded_detached));
  e.put("excluded_detached_mass_kg", layer.excluded_detached_mass_kg);
  e.put("layer_starved", !std::isnan(layer.field.starved_from_x_m));
  e.put("layer_starved_from_x_m", layer.field.starved_from_x_m);
  e.put("layer_thin_from_x_m", layer.field.thin_from_x_m);
}

void put_layer_exclusion_and_pile(SummaryEntries& e, const ResultInputs& in) {
  const PileCheck& pile = in.run.pile;
  e.put("mass_on_tool_kg", in.mass_on_tool_kg);
  put_layer_exclusion(e, in.layer, in.spec.packing.exclude);
  e.put("pile_exhausted", in.run.status.pile_exhausted);
  // A run stopped before its (first) tool's contact line passed the window's end (max_time, a signal) has
  // fields of powder the tool has not spread: bins normalised by that window's mean H, phi per bin above 1.
  e.put("tool_count", as_count(in.spec.tools.size()));
  e.put("tool_passed_window", !in.spec.tools.empty() && pile.checked);
  e.put("pile_checked", pile.checked);
  e.put("pile_check_time_s", pile.time_s);
  e.put("pile_contact_x_m", pile.contact_x_m);
  e.put("pile_particles", as_count(pile.particles));
  e.put("pile_solid_volume_m3", pile.solid_volume_m3);
  e.put("pile_needed_volume_m3", pile.needed_volume_m3);
}

double median_speed(const std::vector<Vec3>& velocity) {
  if (velocity.empty()) return 0.0;
  std::vector<double> speed(velocity.size());
  for (std::size_t i = 0; i < velocity.size(); ++i) speed[i] = std::sqrt(norm2(velocity[i]));
  const auto mid = speed.begin() + static_cast<std::ptrdiff_t>(speed.size() / 2);
  std::nth_element(speed.begin(), mid, speed.end());
  return *mid;  // the upper median: one of the speeds, whatever the order
}

void put_numerics(SummaryEntries& e, const ResultInputs& in) {
  const OverlapStatistics& overlaps = in.overlaps;
  e.put("overlap_max", overlaps.max);
  e.put("overlap_p999", overlaps.p999);
  e.put("overlap_contacts", as_count(overlaps.contacts));
  e.put("overlap_above_0_2", as_count(overlaps.above_0_2));
  e.put("overlap_max_run", std::max(in.run.overlap_max_run, overlaps.max));
  e.put("freeze", in.spec.numerics.freeze);
  e.put("asleep_final", as_count(in.sys.asleep_count()));  // frozen particles at the end (numerics.freeze)
  // Is the powder at rest at the end? A step past the stable one leaves a bed simmering (energy pumped in by
  // the adhesion law's steep gradient) that no guard stops: benchmarks/README.md, "Error against run time".
  e.put("kinetic_energy_final_j", in.sys.kinetic_energy_j());
  e.put("particle_speed_median_final_m_s", median_speed(in.sys.particles().velocity));
  e.put("threads", as_count(static_cast<std::uint64_t>(in.device.threads())));
  e.put("seed", as_count(in.spec.seed));
  // The counts and maxima cover the whole run across resumes (a checkpoint carries them).
  e.put("neighbor_rebuilds", as_count(in.sys.rebuilds()));
  // removals between rebuilds (no search: the survivors keep the list)
  e.put("removal_compactions", as_count(in.sys.removal_compactions()));
  // What sizes the memory: the listed pairs (about 140 B each) now and at most, and the peak resident set.
  e.put("listed_pairs", as_count(in.sys.pair_count()));
  e.put("listed_pairs_max", as_count(in.sys.pair_count_max()));
  e.put("peak_rss_bytes", as_count(in.peak_rss_bytes));
}

void put_timings(SummaryEntries& e, const ResultInputs& in) {
  // Wall-clock seconds per part of the step, over the whole run (a resumed run's checkpoint carries them).
  KernelTimers::for_each(in.sys.timers(), [&](const char* name, double s) {
    e.put((std::string("time_") + name + "_s").c_str(), s);
  });
  // Per-kernel wall time by launch label (the device's own accounting: every parallel region of the run).
  for (const KernelTime& k : in.device.kernel_times())
    e.put(("time_kernel_" + k.label + "_s").c_str(), k.seconds);
}

SummaryEntries summary_entries(const ResultInputs& in) {
  SummaryEntries e;
  put_run_identity(e, in);
  put_layer_quality(e, in.layer.field, in.spec);
  put_run_progress(e, in);
  put_layer_exclusion_and_pile(e, in);
  put_numerics(e, in);
  put_timings(e, in);
  return e;
}

// /summary: the entries as attributes, and the full scene text (with overrides). Returns the same entries as
// the summary.json object.
JsonObject write_summary_group(H5File& f, const SummaryEntries& e, const std::string& scene_text) {
  f.create_group("/summary");
  JsonObject summary;
  for (const auto& [key, value] : e.entries) {
    std::visit(
        [&, &k = key](const auto& v) {
          using T = std::decay_t<decltype(v)>;
          summary.set(k, v);
          if constexpr (std::is_same_v<T, double>)
            f.write_attribute_double("/summary", k, v);
          else if constexpr (std::is_same_v<T, std::string>)
            f.write_attribute_string("/summary", k, v);
          else
            f.write_attribute_int64("/summary", k, static_cast<std::int64_t>(v));
        },
        value);
  }
  f.write_attribute_string("/summary", "scene", scene_text);
  return summary;
}

JsonObject summary_json(const SummaryEntries& e) {
  JsonObject summary;
  for (const auto& [key, value] : e.entries)
    std::visit([&, &k = key](const auto& v) { summary.set(k, v); }, value);
  return summary;
}

// /field: 2D [ny][nx] maps with bin-centre coordinates.
void write_field_group(H5File& f, const PackingField& field, const PackingSpec& packing,
                       double ejected_mass_kg, double mass_on_tool_kg) {
  const std::vector<std::size_t> shape{static_cast<std::size_t>(field.ny),
                                       static_cast<std::size_t>(field.nx)};
  f.create_group("/field");
  // Bin-centre axes (1D: x along the nx columns, y along the ny rows) for plotting and ParaView/h5py users.
  std::vector<double> x_axis(static_cast<std::size_t>(field.nx)), y_axis(static_cast<std::size_t>(field.ny));
  for (int ix = 0; ix < field.nx; ++ix) x_axis[ix] = field.x_centre_m[ix];
  for (int iy = 0; iy < field.ny; ++iy)
    y_axis[iy] = field.y_centre_m[static_cast<std::size_t>(iy) * field.nx];
  f.write_dataset("/field/x_centre_m", x_axis);
  f.write_dataset("/field/y_centre_m", y_axis);
  f.write_dataset("/field/packing_fraction", field.packing_fraction, shape);
  f.write_dataset("/field/layer_height", field.layer_height_m, shape);
  f.write_dataset("/field/layer_height_m", field.layer_height_m, shape);
  f.write_dataset("/field/top_surface_height_m", field.layer_height_m, shape);
  f.write_dataset("/field/effective_depth_m", field.effective_depth_m, shape);
  f.write_dataset("/field/mean_diameter_m", field.mean_diameter_m, shape);
  f.write_dataset("/field/solid_volume_m3", field.solid_volume_m3, shape);
  // h_b under every reading (layer_height_m above is the selected one's).
  for (int k = 0; k < kBinHeightReadings; ++k)
    f.write_dataset(std::string("/field/layer_height_m_") + kBinHeightNames[k],
                    field.reading_layer_height_m[k], shape);
  // Per-x-column means (starvation shows as a falling profile towards the window's end).
  f.write_dataset("/field/column_x_centre_m", field.column_x_centre_m);
  f.write_dataset("/field/column_packing_fraction", field.column_packing_fraction);
  f.write_dataset("/field/column_layer_height_m", field.column_layer_height_m);
  f.write_dataset("/field/column_effective_depth_m", field.column_effective_depth_m);
  f.write_attribute_double("/field", "ejected_mass_kg", ejected_mass_kg);
  f.write_attribute_double("/field", "mass_on_tool_kg", mass_on_tool_kg);
  f.write_attribute_double("/field", "bin_size_m", packing.bin_size_m);
  f.write_attribute_double("/field", "voxel_size_m", packing.voxel_size_m);
  f.write_attribute_string("/field", "method", packing_method_name(packing.method));
  f.write_attribute_string("/field", "bin_height", bin_height_name(packing.bin_height));
  f.write_attribute_double("/field", "subbin_size_m", field.subbin_size_m);
}

// /particles/final: every field of the particle table, in stable-id order.
void write_final_particles_group(H5File& f, const ParticleStore& p) {
  std::vector<std::uint32_t> order(p.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<std::uint32_t>(i);
  std::sort(order.begin(), order.end(), [&](auto a, auto b) { return p.id[a] < p.id[b]; });
  f.create_group("/particles/final");
  p.for_each_field([&](const char* name, const auto& field_data) {
    using T = typename std::decay_t<decltype(field_data)>::value_type;
    const std::string path = std::string("/particles/final/") + name;
    if constexpr (std::is_same_v<T, Vec3>) {
      std::vector<Vec3> v(order.size());
      for (std::size_t k = 0; k < order.size(); ++k) v[k] = field_data[order[k]];
      f.write_dataset_vec3(path, v);
    } else if constexpr (std::is_same_v<T, double>) {
      std::vector<double> v(order.size());
      for (std::size_t k = 0; k < order.size(); ++k) v[k] = field_data[order[k]];
      f.write_dataset(path, v);
    } else {
      std::vector<std::int64_t> v(order.size());
      for (std::size_t k = 0; k < order.size(); ++k) v[k] = static_cast<std::int64_t>(field_data[order[k]]);
      f.write_dataset(path, v);
    }
  });
}

// /tools/<name>: force and torque series of every body.
void write_tools_group(H5File& f, const std::vector<ToolSeries>& series) {
  f.create_group("/tools");
  for (const ToolSeries& s : series) {
    const std::string g = "/tools/" + s.name;
    f.create_group(g);
    f.write_dataset(g + "/time_s", s.time_s);
    f.write_dataset_vec3(g + "/force_n", s.force_n);
    f.write_dataset_vec3(g + "/torque_nm", s.torque_nm);
    f.write_dataset_vec3(g + "/position_m", s.position_m);
  }
}

}  // namespace

JsonObject layer_summary(const LayerReport& layer, const SceneSpec& spec) {
  SummaryEntries e;
  put_layer_quality(e, layer.field, spec);
  put_layer_exclusion(e, layer, spec.packing.exclude);
  return summary_json(e);
}

void write_layer_field(H5File& f, const PackingField& field, const PackingSpec& packing,
                       double ejected_mass_kg, double mass_on_tool_kg) {
  write_field_group(f, field, packing, ejected_mass_kg, mass_on_tool_kg);
}

void write_result_files(const std::string& dir, const ResultInputs& in, const LayerSample& sample,
                        const std::vector<ToolSeries>& series,
                        const std::vector<ParticleSnapshot>& snapshots) {
  const System& sys = in.sys;
  const LayerReport& layer = in.layer;
  H5File f = H5File::create(dir + "/result.h5");
  const JsonObject summary = write_summary_group(f, summary_entries(in), in.spec.source_text);
  write_field_group(f, layer.field, in.spec.packing, sys.removed_mass_kg(), in.mass_on_tool_kg);
  write_final_particles_group(f, sys.particles());
  write_layer_flags(f, "/particles/final", sample.on_tool, sample.in_layer_tool_and_detached,
                    sample.tool_and_detached);
  write_tools_group(f, series);
  write_removal_log(f, "/removed", sys.removed());
  // /snapshots/<k>: the particles every output.snapshot_interval, with particles.xdmf to open them in
  // ParaView, the layer's flags and the bodies' poses at that time.
  for (std::size_t k = 0; k < snapshots.size(); ++k) {
    const ParticleSnapshot& s = snapshots[k];
    const std::string g = "/snapshots/" + std::to_string(k);
    write_particle_snapshot(f, g, s.time_s, s.position, s.radius, s.velocity, s.id);
    if (s.on_tool.size() == s.id.size())
      write_layer_flags(f, g, s.on_tool, s.in_layer_tool_and_detached, s.excluded);
    write_body_poses(f, g, s.bodies);
  }
  f.commit();
  if (!snapshots.empty()) write_particle_series_xdmf_for(dir + "/particles.xdmf", dir + "/result.h5");
  write_layer_file(dir + "/layer.h5", sample, in.spec, "final");
  summary.write(dir + "/summary.json");
}

}  // namespace spreadsim
