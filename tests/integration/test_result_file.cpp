// result.h5 holds what the README promises: /summary attributes equal to summary.json's, the field
// maps with 1D bin-centre axes of matching lengths, every particle field, the tool series, snapshots with
// XDMF.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "../support/mini_spread_scene.hpp"
#include "runtime/io/h5file.hpp"
#include "runtime/run/simulation.hpp"
#include "runtime/scene/scene_parser.hpp"

using namespace spreadsim;
namespace fs = std::filesystem;

TEST(ResultFile, HoldsSummaryFieldParticlesToolsAndSnapshots) {
  const fs::path dir = fs::temp_directory_path() / ("spreadsim_result_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  Simulation sim(
      parse_scene_string(spreadsim::testing::kMiniSpreadScene, "mini", {"output.snapshot_interval=\"5 ms\""}),
      2);
  sim.run();
  ASSERT_TRUE(sim.done());
  sim.write_result(dir.string());
  const PackingField field = sim.evaluate_packing();
  H5Reader h5((dir / "result.h5").string());
  // summary
  EXPECT_EQ(h5.read_attribute_double("/summary", "packing_fraction_mean"), field.packing_fraction_mean);
  EXPECT_EQ(h5.read_attribute_double("/summary", "packing_fraction_std"), field.packing_fraction_std);
  EXPECT_EQ(h5.read_attribute_int64("/summary", "complete"), 1);
  EXPECT_EQ(h5.read_attribute_int64("/summary", "steps"),
            static_cast<std::int64_t>(sim.system().steps_done()));
  EXPECT_NE(h5.read_attribute_string("/summary", "scene").find("mini_spread"), std::string::npos);
  // one material, the linear law: the pair law ran in SIMD lanes
  EXPECT_EQ(h5.read_attribute_string("/summary", "pair_kernel"), "simd_lanes");
  std::ifstream js(dir / "summary.json");
  std::stringstream text;
  text << js.rdbuf();
  EXPECT_NE(text.str().find("\"packing_fraction_mean\""), std::string::npos);
  EXPECT_NE(text.str().find("\"complete\": true"), std::string::npos);
  // field maps [ny][nx] and their axes
  const auto shape = h5.dataset_shape("/field/packing_fraction");
  ASSERT_EQ(shape.size(), 2u);
  EXPECT_EQ(shape[0], static_cast<std::size_t>(field.ny));
  EXPECT_EQ(shape[1], static_cast<std::size_t>(field.nx));
  EXPECT_EQ(h5.dataset_shape("/field/x_centre_m"),
            std::vector<std::size_t>{static_cast<std::size_t>(field.nx)});
  EXPECT_EQ(h5.dataset_shape("/field/y_centre_m"),
            std::vector<std::size_t>{static_cast<std::size_t>(field.ny)});
  const auto x = h5.read_dataset_double("/field/x_centre_m");
  EXPECT_NEAR(x[1] - x[0], sim.spec().packing.bin_size_m, 1e-15);
  for (const char* f : {"layer_height", "top_surface_height_m", "effective_depth_m", "mean_diameter_m"})
    EXPECT_EQ(h5.dataset_shape(std::string("/field/") + f), shape) << f;
  // particles: every field of the table, N rows
  const std::size_t n = sim.system().particles().size();
  EXPECT_EQ(h5.dataset_shape("/particles/final/position"), (std::vector<std::size_t>{n, 3}));
  for (const char* f : {"velocity", "angular_velocity", "force", "torque"})
    EXPECT_EQ(h5.dataset_shape(std::string("/particles/final/") + f), (std::vector<std::size_t>{n, 3})) << f;
  for (const char* f : {"radius", "inv_mass", "inv_inertia", "material", "id"})
    EXPECT_EQ(h5.dataset_shape(std::string("/particles/final/") + f), std::vector<std::size_t>{n}) << f;
  // tool series, and snapshots with their XDMF
  EXPECT_TRUE(h5.exists("/tools/blade/force_n"));
  EXPECT_TRUE(h5.exists("/tools/substrate/torque_nm"));
  EXPECT_GT(h5.dataset_shape("/tools/blade/time_s")[0], 10u);
  EXPECT_TRUE(h5.exists("/snapshots/0/position"));
  // each snapshot places the bodies: the blade's x at the last snapshot lies between the tool series' samples
  // around that time, and it moved since the first
  const std::vector<std::string> snaps = h5.list_group("/snapshots");
  ASSERT_GE(snaps.size(), 2u);
  const auto blade_x = [&](const std::string& k) {
    const auto c = h5.read_dataset_double("/snapshots/" + k + "/bodies/blade/centre_m");
    EXPECT_EQ(c.size(), 3u);
    return c.empty() ? 0.0 : c[0];
  };
  EXPECT_TRUE(h5.exists("/snapshots/0/bodies/substrate/angle_rad"));
  const std::string last = std::to_string(snaps.size() - 1);
  const double t_last = h5.read_attribute_double("/snapshots/" + last, "time_s");
  const auto series_t = h5.read_dataset_double("/tools/blade/time_s");
  const auto series_x = h5.read_dataset_double("/tools/blade/position_m");
  std::size_t after = 0;
  while (after < series_t.size() && series_t[after] < t_last) ++after;
  ASSERT_TRUE(after > 0 && after < series_t.size()) << t_last;
  EXPECT_GE(blade_x(last), series_x[3 * (after - 1)]);
  EXPECT_LE(blade_x(last), series_x[3 * after]);
  EXPECT_GT(blade_x(last), blade_x("0"));
  EXPECT_TRUE(fs::exists(dir / "particles.xdmf"));
  fs::remove_all(dir);
}
