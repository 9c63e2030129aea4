// Run-time guards (issue 6): an unstable time step forced past the refusal must end in a NumericalFailure
// that names the step, the particle and the likely cause, not in NaN or a silent blow-up.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "runtime/io/json.hpp"
#include "runtime/run/simulation.hpp"
#include "runtime/scene/scene_parser.hpp"

using namespace spreadsim;

namespace {
const char* kPile = R"(
[scene]
name = "unstable"
[[material]]
name = "ti64"
stiffness = "340 N/m"
[powder]
count = 200
[geometry]
floor_only = true
box_x = "0.5 mm"
width_y = "0.5 mm"
[stages]
fixed_steps = 20000
)";
}  // namespace

TEST(Guards, ExplicitDtAboveTheLimitIsRefusedWithTheLimit) {
  try {
    Simulation sim(parse_scene_string(kPile, "unstable.toml", {"numerics.dt=\"1e-6 s\""}), 1);
    FAIL() << "dt above the stable limit was accepted";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("stable limit"), std::string::npos) << m;
    EXPECT_NE(m.find("force_dt"), std::string::npos) << m;
  }
}

TEST(Guards, ForcedUnstableDtStopsWithANamedFailure) {
  // 1000 x the study's stiffness at 27 x its stable step (omega dt = 4.3 for the smallest particle, beyond
  // the Verlet limit of 2): the contacts blow up within a few hundred steps.
  Simulation sim(
      parse_scene_string(kPile, "unstable.toml", {"numerics.dt=\"1e-6 s\"", "numerics.force_dt=true"}), 1);
  ASSERT_GT(1e-6, 20.0 * sim.info().dt_critical_s);
  try {
    sim.run();
    FAIL() << "the unstable run finished";
  } catch (const NumericalFailure& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("step "), std::string::npos) << m;
    EXPECT_NE(m.find("particle id "), std::string::npos) << m;
    EXPECT_NE(m.find("time step"), std::string::npos) << m;
  }
  // the state is still finite where the guard stopped it (no NaN handed on)
  EXPECT_FALSE(sim.done());
  EXPECT_GT(sim.info().max_speed_m_s, 0.0);
}

TEST(Guards, DtSafetyAboveOneOnlyAsAForcedChoice) {
  try {
    (void)parse_scene_string(kPile, "unstable.toml", {"numerics.dt_safety=2"});
    FAIL() << "dt_safety 2 was accepted without force_dt";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("numerics.dt_safety"), std::string::npos) << m;
    EXPECT_NE(m.find("force_dt"), std::string::npos) << m;
  }
  EXPECT_THROW(
      (void)parse_scene_string(kPile, "unstable.toml", {"numerics.dt_safety=9", "numerics.force_dt=true"}),
      InputError);
  const SceneSpec spec =
      parse_scene_string(kPile, "unstable.toml", {"numerics.dt_safety=2", "numerics.force_dt=true"});
  Simulation sim(spec, 1);
  EXPECT_EQ(sim.info().dt_s, 2.0 * sim.info().dt_critical_s);
}

// The summary says whether the powder is at rest at the end (a step past the stable one leaves a bed
// simmering with no guard stopping it): the final kinetic energy and the median particle speed.
TEST(Guards, SummaryTellsWhetherThePowderIsAtRest) {
  Simulation sim(parse_scene_string(kPile, "pile.toml"), 1);
  sim.advance_steps(300);  // the grid is falling
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("spreadsim_rest_" + std::to_string(getpid()));
  sim.write_result(dir.string());
  const Json s = read_json_file((dir / "summary.json").string());
  std::filesystem::remove_all(dir);
  EXPECT_EQ(s.at("kinetic_energy_final_j").get<double>(), sim.system().kinetic_energy_j());
  std::vector<double> speed;
  for (const Vec3& v : sim.system().particles().velocity) speed.push_back(std::sqrt(norm2(v)));
  std::sort(speed.begin(), speed.end());
  EXPECT_EQ(s.at("particle_speed_median_final_m_s").get<double>(), speed[speed.size() / 2]);
  EXPECT_GT(speed[speed.size() / 2], 0.0);
}
