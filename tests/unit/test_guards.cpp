// Run-time guards: an unstable time step forced past the refusal must end in a NumericalFailure
// that names the step, the particle and the likely cause, not in NaN or a silent blow-up.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <sstream>
#include <string>
#include <vector>

#include "runtime/io/json.hpp"
#include "runtime/run/checkpoint.hpp"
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

// The summary says how the settle ended: at rest (kinetic energy below stages.settle_kinetic_energy) or at
// its time limit with the powder still moving, with the kinetic energy it ended at; a checkpoint carries it.
TEST(Guards, SummarySaysWhetherTheSettleEndedAtRest) {
  const std::string pile = std::string(kPile).substr(0, std::string(kPile).find("[stages]"));
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("spreadsim_settle_" + std::to_string(getpid()));
  auto settle_record = [&](const std::vector<std::string>& sets) {
    Simulation sim(parse_scene_string(pile, "pile.toml", sets), 1);
    EXPECT_EQ(sim.export_state().run.settle_ended_by, "none");
    sim.run();
    sim.write_result(dir.string());
    sim.write_checkpoint((dir / "checkpoint.h5").string());
    const Json s = read_json_file((dir / "summary.json").string());
    const auto back = Simulation::from_checkpoint((dir / "checkpoint.h5").string(), 1);
    EXPECT_EQ(back->export_state().run.settle_ended_by, s.at("settle_ended_by").get<std::string>());
    EXPECT_EQ(back->export_state().run.settle_end_kinetic_energy_j,
              s.at("settle_end_kinetic_energy_j").get<double>());
    std::filesystem::remove_all(dir);
    return s;
  };
  // Still falling after 0.5 ms, far above a threshold of 1e-20 J: the time limit ends the settle.
  const Json by_time =
      settle_record({"stages.settle_max_time=\"0.5 ms\"", "stages.settle_kinetic_energy=\"1e-20 J\""});
  EXPECT_EQ(by_time.at("settle_ended_by").get<std::string>(), "max_time");
  EXPECT_GE(by_time.at("settle_end_kinetic_energy_j").get<double>(), 1e-20);
  EXPECT_EQ(by_time.at("settle_kinetic_energy_threshold_j").get<double>(), 1e-20);
  // The rms speed of the powder at the end: sqrt(2 KE / M) over the particles' masses.
  const Simulation fresh(parse_scene_string(pile, "pile.toml"), 1);
  double mass_kg = 0.0;
  for (double inv_m : fresh.system().particles().inv_mass) mass_kg += 1.0 / inv_m;
  EXPECT_NEAR(by_time.at("settle_end_speed_rms_m_s").get<double>(),
              std::sqrt(2.0 * by_time.at("settle_end_kinetic_energy_j").get<double>() / mass_kg),
              1e-12 * by_time.at("settle_end_speed_rms_m_s").get<double>());
  // A threshold the falling grid is below from the start: it ends at its first check, by the energy.
  const Json by_energy =
      settle_record({"stages.settle_kinetic_energy=\"1 J\"", "stages.settle_max_time=\"1 s\""});
  EXPECT_EQ(by_energy.at("settle_ended_by").get<std::string>(), "kinetic_energy");
  EXPECT_LT(by_energy.at("settle_end_kinetic_energy_j").get<double>(), 1.0);
  EXPECT_LT(by_energy.at("simulated_time_s").get<double>(), 0.01);
  EXPECT_EQ(by_energy.at("settle_criterion").get<std::string>(), "kinetic_energy");
  EXPECT_TRUE(by_energy.at("settle_speed_rms_threshold_m_s").is_null());

  // The per-particle criterion: the rms speed, not the total energy. 1 m/s is far above the falling grid's
  // speed (it ends at its first check); 1 um/s is far below it (the time limit ends it).
  const Json by_speed =
      settle_record({"stages.settle_speed_rms=\"1 m/s\"", "stages.settle_max_time=\"1 s\""});
  EXPECT_EQ(by_speed.at("settle_ended_by").get<std::string>(), "speed_rms");
  EXPECT_EQ(by_speed.at("settle_criterion").get<std::string>(), "speed_rms");
  EXPECT_EQ(by_speed.at("settle_speed_rms_threshold_m_s").get<double>(), 1.0);
  EXPECT_TRUE(by_speed.at("settle_kinetic_energy_threshold_j").is_null());
  EXPECT_LT(by_speed.at("settle_end_speed_rms_m_s").get<double>(), 1.0);
  EXPECT_GT(by_speed.at("settle_end_speed_rms_m_s").get<double>(), 0.0);
  EXPECT_LT(by_speed.at("simulated_time_s").get<double>(), 0.01);
  const Json slow =
      settle_record({"stages.settle_speed_rms=\"1 um/s\"", "stages.settle_max_time=\"0.5 ms\""});
  EXPECT_EQ(slow.at("settle_ended_by").get<std::string>(), "max_time");
  EXPECT_GE(slow.at("settle_end_speed_rms_m_s").get<double>(), 1e-6);
  // The threshold is the rms speed itself: the falling grid speeds up, so a threshold just above its speed at
  // the first check ends the settle there and one just below it does not (the time limit ends it).
  const double v_first = by_speed.at("settle_end_speed_rms_m_s").get<double>();
  auto with_rms = [&](double rms_m_s, double max_time_s) {
    std::ostringstream rms, max_time;
    rms << std::setprecision(17) << "stages.settle_speed_rms=" << rms_m_s;
    max_time << std::setprecision(17) << "stages.settle_max_time=" << max_time_s;
    return settle_record({rms.str(), max_time.str()});
  };
  const double t_first = by_speed.at("simulated_time_s").get<double>();
  const Json above = with_rms(v_first * (1.0 + 1e-9), 2.0 * t_first);
  EXPECT_EQ(above.at("settle_ended_by").get<std::string>(), "speed_rms");
  EXPECT_EQ(above.at("steps").get<std::int64_t>(), by_speed.at("steps").get<std::int64_t>());
  const Json below = with_rms(v_first * (1.0 - 1e-9), 2.0 * t_first);
  EXPECT_EQ(below.at("settle_ended_by").get<std::string>(), "max_time");
  EXPECT_GT(below.at("steps").get<std::int64_t>(), by_speed.at("steps").get<std::int64_t>());
}

// One criterion or the other: a scene that gives both is refused, with the key's place in the file.
TEST(Guards, SettleTakesOneCriterion) {
  const std::string pile = std::string(kPile).substr(0, std::string(kPile).find("[stages]"));
  try {
    parse_scene_string(
        pile + "[stages]\nsettle_kinetic_energy = \"1e-12 J\"\nsettle_speed_rms = \"1 mm/s\"\n", "both.toml");
    FAIL() << "both settle criteria accepted";
  } catch (const SceneError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("both.toml:"), std::string::npos) << what;
    EXPECT_NE(what.find("stages.settle_speed_rms"), std::string::npos) << what;
    EXPECT_NE(what.find("not both"), std::string::npos) << what;
  }
  EXPECT_THROW(parse_scene_string(pile + "[stages]\nsettle_speed_rms = \"-1 mm/s\"\n", "neg.toml"),
               SceneError);
}
