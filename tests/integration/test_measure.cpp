// `spreadsim measure` (runtime/run/measure.hpp) against runs: with the run's own keys the layer entries of
// summary.json come back bit for bit from result.h5 and from layer.h5; a changed packing key gives what a run
// with that key gives; a snapshot gives the layer a run stopped at that step has; an older result without the
// flags is refused unless packing.exclude=none; keys outside packing.* are refused; the run's files stay.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "../support/mini_spread_scene.hpp"
#include "runtime/errors.hpp"
#include "runtime/io/h5file.hpp"
#include "runtime/io/json.hpp"
#include "runtime/run/layer_file.hpp"
#include "runtime/run/measure.hpp"
#include "runtime/run/simulation.hpp"
#include "runtime/scene/scene_parser.hpp"

using namespace spreadsim;
namespace fs = std::filesystem;

namespace {

fs::path fresh_dir(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("spreadsim_measure_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir;
}

// A finished mini run written to DIR (the scene's [packing] with OVERRIDES).
void run_into(const fs::path& dir, const std::vector<std::string>& overrides) {
  Simulation sim(parse_scene_string(spreadsim::testing::kMiniSpreadScene, "mini", overrides), 2);
  sim.run();
  ASSERT_TRUE(sim.done());
  sim.write_result(dir.string());
}

Json parsed(const JsonObject& o) { return Json::parse(o.str(false)); }

// Every layer entry of MEASURED equals the summary's, as JSON text (shortest round-trip: bit for bit).
void expect_layer_entries_equal(const Json& measured, const Json& summary) {
  const char* layer_keys[] = {"packing_fraction_mean",  "packing_fraction_std", "mean_layer_height_m",
                              "layer_height_std_m",     "roughness_sa_m",       "empty_bin_fraction",
                              "mean_effective_depth_m", "particles_in_window",  "layer_exclusion",
                              "excluded_on_tool",       "excluded_detached",    "excluded_detached_mass_kg",
                              "layer_thin_from_x_m"};
  for (const char* k : layer_keys) ASSERT_TRUE(measured.contains(k)) << k;
  std::size_t compared = 0;
  for (const auto& [key, value] : measured.items()) {
    if (!summary.contains(key) || key == "spreadsim_version" || key == "scene") continue;
    EXPECT_EQ(json_dump(value), json_dump(summary[key])) << key;
    ++compared;
  }
  EXPECT_GE(compared, 17u);
}

MeasureOutcome measure(const fs::path& file, std::vector<std::string> overrides = {},
                       std::optional<std::size_t> snapshot = {}) {
  MeasureRequest q;
  q.path = file.string();
  q.overrides = std::move(overrides);
  q.snapshot = snapshot;
  q.threads = 1;
  q.write = false;
  return measure_layer(q);
}

}  // namespace

TEST(Measure, RunsOwnKeysGiveTheSummaryBitForBitFromResultAndLayerFile) {
  const fs::path dir = fresh_dir("own");
  run_into(dir, {});
  const Json summary = read_json_file((dir / "summary.json").string());
  ASSERT_GT(summary["excluded_on_tool"].get<int>() + summary["excluded_detached"].get<int>(), 0)
      << "the scene should leave something out, so that the flags matter";
  expect_layer_entries_equal(parsed(measure(dir / "result.h5").summary), summary);
  expect_layer_entries_equal(parsed(measure(dir / "layer.h5").summary), summary);
  // layer.h5 holds the window's strip (here the whole small bed), the tallies of the whole state
  H5Reader layer((dir / "layer.h5").string());
  const double r_max = layer.read_attribute_double("/layer", "r_max_m");
  EXPECT_GE(r_max, 25e-6);
  EXPECT_LE(r_max, 35e-6);
  EXPECT_DOUBLE_EQ(layer.read_attribute_double("/layer", "strip_x_lo_m"), 0.1e-3 - 1e-3 - 2 * r_max);
  EXPECT_DOUBLE_EQ(layer.read_attribute_double("/layer", "strip_x_hi_m"), 0.5e-3 + 1e-3 + 2 * r_max);
  EXPECT_EQ(layer.read_attribute_int64("/layer", "particles"), summary["particles"].get<int>());
  EXPECT_EQ(layer.read_attribute_int64("/layer", "excluded_on_tool"), summary["excluded_on_tool"].get<int>());
  // a strip keeps the rows whose centres lie in it, the whole state's tallies
  const LayerSample whole = read_stored_layer((dir / "result.h5").string(), {}).sample;
  const LayerSample strip = layer_sample_strip(whole, 0.2e-3, 0.3e-3);
  EXPECT_GT(strip.size(), 0u);
  EXPECT_LT(strip.size(), whole.size());
  for (const Vec3& x : strip.position) EXPECT_TRUE(x.x >= 0.2e-3 && x.x <= 0.3e-3);
  EXPECT_EQ(strip.tool_and_detached.detached_mass_kg, whole.tool_and_detached.detached_mass_kg);
  fs::remove_all(dir);
}

TEST(Measure, AChangedPackingKeyGivesWhatARunWithThatKeyGives) {
  const fs::path base = fresh_dir("base"), other = fresh_dir("other");
  run_into(base, {});
  for (const std::vector<std::string>& keys :
       {std::vector<std::string>{"packing.bin_size=50 um"},
        {"packing.exclude=tool"},
        {"packing.exclude=none"},
        {"packing.bin_height=subbin_max", "packing.subbin_size=20 um"},
        {"packing.method=exact", "packing.window_start=0.2 mm", "packing.window_length=0.3 mm"}}) {
    fs::remove_all(other);
    run_into(other, keys);
    const Json want = read_json_file((other / "summary.json").string());
    for (const char* file : {"result.h5", "layer.h5"}) {
      SCOPED_TRACE(keys.front() + " from " + file);
      const Json got = parsed(measure(base / file, keys).summary);
      expect_layer_entries_equal(got, want);
    }
  }
  // and differs from the run's own (the comparison can fail)
  const Json own = read_json_file((base / "summary.json").string());
  EXPECT_NE(parsed(measure(base / "result.h5", {"packing.bin_size=50 um"}).summary)["packing_fraction_std"],
            own["packing_fraction_std"]);
  fs::remove_all(base);
  fs::remove_all(other);
}

TEST(Measure, ASnapshotGivesTheLayerOfTheRunAtThatStep) {
  const std::vector<std::string> keys{"output.snapshot_interval=\"4 ms\""};
  const fs::path dir = fresh_dir("snap");
  run_into(dir, keys);
  const std::size_t k = 3;  // during the spread
  const MeasureOutcome m = measure(dir / "result.h5", {}, k);
  const Json got = parsed(m.summary);
  // The same scene stepped to the snapshot's time: its layer, evaluated as the run evaluates it.
  Simulation sim(parse_scene_string(spreadsim::testing::kMiniSpreadScene, "mini", keys), 1);
  const double t = got["state_time_s"].get<double>();
  while (sim.system().time_s() < t && !sim.done()) sim.advance_steps(1);
  ASSERT_EQ(sim.system().time_s(), t);
  const LayerReport want = sim.evaluate_layer();
  EXPECT_GT(want.excluded_on_tool + want.excluded_detached, 0u);
  EXPECT_EQ(m.report.field.packing_fraction_mean, want.field.packing_fraction_mean);
  EXPECT_EQ(m.report.field.mean_layer_height_m, want.field.mean_layer_height_m);
  EXPECT_EQ(m.report.excluded_on_tool, want.excluded_on_tool);
  EXPECT_EQ(m.report.excluded_detached, want.excluded_detached);
  EXPECT_EQ(m.report.excluded_detached_mass_kg, want.excluded_detached_mass_kg);
  EXPECT_THROW(measure(dir / "result.h5", {}, 99), InputError);
  EXPECT_THROW(measure(dir / "layer.h5", {}, 0), InputError);
  fs::remove_all(dir);
}

TEST(Measure, SnapshotFlagsSurviveACheckpoint) {
  const std::vector<std::string> keys{"output.snapshot_interval=\"4 ms\""};
  const fs::path a = fresh_dir("ck_a"), b = fresh_dir("ck_b");
  fs::create_directories(b);
  Simulation whole(parse_scene_string(spreadsim::testing::kMiniSpreadScene, "mini", keys), 1);
  whole.run();
  whole.write_result(a.string());
  Simulation part(parse_scene_string(spreadsim::testing::kMiniSpreadScene, "mini", keys), 1);
  part.advance_time(0.013);
  part.write_checkpoint((b / "checkpoint.h5").string());
  auto resumed = Simulation::from_checkpoint((b / "checkpoint.h5").string(), 2);
  resumed->run();
  resumed->write_result(b.string());
  H5Reader ra((a / "result.h5").string()), rb((b / "result.h5").string());
  for (int k = 0; k < 5; ++k) {
    const std::string g = "/snapshots/" + std::to_string(k);
    ASSERT_TRUE(rb.exists(g + "/in_layer_tool_and_detached")) << g;
    EXPECT_EQ(ra.read_dataset_int64(g + "/in_layer_tool_and_detached"),
              rb.read_dataset_int64(g + "/in_layer_tool_and_detached"));
    EXPECT_EQ(ra.read_attribute_int64(g, "excluded_detached"),
              rb.read_attribute_int64(g, "excluded_detached"));
  }
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST(Measure, AnOlderResultWithoutFlagsIsRefusedUnlessExcludeNone) {
  const fs::path dir = fresh_dir("old"), none = fresh_dir("none");
  run_into(dir, {});
  run_into(none, {"packing.exclude=none"});
  // result.h5 as a build before the flags wrote it: the summary and the particle rows only
  const fs::path old = dir / "old" / "result.h5";
  fs::create_directories(old.parent_path());
  {
    H5Reader r((dir / "result.h5").string());
    H5File f = H5File::create(old.string());
    f.create_group("/summary");
    f.write_attribute_string("/summary", "scene", r.read_attribute_string("/summary", "scene"));
    f.write_attribute_double("/summary", "simulated_time_s",
                             r.read_attribute_double("/summary", "simulated_time_s"));
    f.write_dataset("/particles/final/id", r.read_dataset_int64("/particles/final/id"));
    const std::vector<double> x = r.read_dataset_double("/particles/final/position");
    f.write_dataset("/particles/final/position", x, {x.size() / 3, 3});
    f.write_dataset("/particles/final/radius", r.read_dataset_double("/particles/final/radius"));
    f.commit();
  }
  try {
    measure(old);
    ADD_FAILURE() << "a result without flags was measured under tool_and_detached";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("packing.exclude=none"), std::string::npos) << e.what();
  }
  expect_layer_entries_equal(parsed(measure(old, {"packing.exclude=none"}).summary),
                             read_json_file((none / "summary.json").string()));
  fs::remove_all(dir);
  fs::remove_all(none);
}

TEST(Measure, RefusesKeysOutsidePackingAndWritesOnlyNewFiles) {
  const fs::path dir = fresh_dir("files");
  run_into(dir, {});
  try {
    measure(dir / "result.h5", {"packing.bin_size=50 um", "tool.blade.gap=60 um"});
    ADD_FAILURE() << "a tool key was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("tool.blade.gap"), std::string::npos) << e.what();
  }
  EXPECT_THROW(measure(dir / "summary.json"), InputError);  // neither a result nor a layer file
  const auto stamp = fs::last_write_time(dir / "result.h5");
  MeasureRequest q;
  q.path = (dir / "result.h5").string();
  q.overrides = {"packing.bin_size=50 um"};
  const MeasureOutcome out = measure_layer(q);
  EXPECT_EQ(fs::path(out.json_path), dir / "measure" / "final__packing.bin_size=50um.json");
  EXPECT_EQ(fs::path(out.field_path), dir / "measure" / "final__packing.bin_size=50um.h5");
  EXPECT_EQ(read_json_file(out.json_path)["packing_fraction_mean"],
            parsed(out.summary)["packing_fraction_mean"]);
  H5Reader field(out.field_path);
  EXPECT_EQ(field.read_dataset_double("/field/packing_fraction"), out.report.field.packing_fraction);
  EXPECT_EQ(fs::last_write_time(dir / "result.h5"), stamp);
  for (const char* own : {"result.h5", "summary.json", "layer.h5"}) {
    q.out_json = (dir / own).string();
    EXPECT_THROW(measure_layer(q), InputError) << own;
  }
  fs::remove_all(dir);
}
