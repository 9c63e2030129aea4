// Scene parser: a full scene converts to the SI values computed by hand; every class of bad input gives a
// SceneError with a FILE:LINE:COL (or override) position and a message naming the key; overrides apply.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>

#include "runtime/scene/scene_parser.hpp"

namespace spreadsim {
namespace {

constexpr double kPi = std::numbers::pi;

void expect_rel(double v, double expected) { EXPECT_NEAR(v, expected, 1e-12 * std::abs(expected)); }

const char* kFullScene = R"toml(
[scene]
name = "roller_osc"
seed = 7

[[material]]
name = "ti64"
density = "4430 kg/m^3"
stiffness = "0.34 N/m"
poisson_ratio = 0.342
restitution = 0.4
friction = 0.4
rolling_friction = 0.07
surface_energy = "0.64 mJ/m^2"
hamaker = "40e-20 J"

[[material]]
name = "steel"
density = "7.8 g/cm^3"
friction = 0.3

[powder]
material = "ti64"
count = 42000
radius_median = "13.4968 um"
sigma_ln = 0.2253
radius_min = "10.1117 um"
radius_max = "44 um"

[[particle]]
position = ["1 mm", "0.5 mm", "200 um"]
radius = "20 um"
velocity = ["0.1 m/s", 0, 0]
material = "steel"

[particles]
unit = "um"
xyzr = [[100, 200, 300, 15], [400, 500, 600, 25]]

[geometry]
width_y = "1 mm"
reservoir_length = "3 mm"
reservoir_depth = "2 mm"
bed_length = "12 mm"
domain_top_z = "12 mm"
substrate = { surface_energy = "0.064 mJ/m^2" }

[stages]
spread_velocity = "25 mm/s"
final_settle_time = "20 ms"
piston_stroke = "auto"

[numerics]
dt = "auto"
skin = "8.1 um"
gravity = [0, 0, "-9.81 m/s^2"]

[[tool]]
kind = "roller"
name = "roller"
diameter = "10 mm"
gap = "100 um"

[tool.motion]
omega = "-500 rpm"
oscillation = { amplitude = "1 deg", equivalent_rpm = "500 rpm" }

[tool.surface]
friction = 0.8

[[tool]]
kind = "blade"
name = "blade"
thickness = "2 mm"
[tool.motion]
velocity = "50 mm/s"

[packing]
bin_size = "100 um"
voxel_size = "2.5 um"
method = "exact"
bin_height = "subbin_max"
subbin_size = "25 um"

[output]
snapshot_interval = "1 ms"
)toml";

TEST(SceneParser, FullSceneInSi) {
  const SceneSpec s = parse_scene_string(kFullScene, "full.toml");
  EXPECT_EQ(s.source_path, "full.toml");
  EXPECT_EQ(s.source_text, kFullScene);
  EXPECT_EQ(s.name, "roller_osc");
  EXPECT_EQ(s.seed, 7u);
  ASSERT_EQ(s.materials.size(), 2u);
  expect_rel(s.materials[0].density_kg_m3, 4430.0);
  expect_rel(s.materials[0].surface_energy_j_m2, 0.64e-3);
  expect_rel(s.materials[0].hamaker_j, 40e-20);
  expect_rel(s.materials[1].density_kg_m3, 7800.0);
  expect_rel(s.materials[1].friction, 0.3);
  expect_rel(s.materials[1].stiffness_n_per_m, 0.34);  // default
  ASSERT_TRUE(s.powder.has_value());
  EXPECT_EQ(s.powder->count, 42000);
  expect_rel(s.powder->radius_median_m, 13.4968e-6);
  expect_rel(s.powder->radius_max_m, 44e-6);
  ASSERT_EQ(s.particles.size(), 3u);
  expect_rel(s.particles[0].position_m[2], 200e-6);
  expect_rel(s.particles[0].velocity_m_s[0], 0.1);
  EXPECT_EQ(s.particles[0].material, "steel");
  expect_rel(s.particles[2].position_m[1], 500e-6);
  expect_rel(s.particles[2].radius_m, 25e-6);
  EXPECT_EQ(s.particles[2].material, "ti64");
  // reservoir_x0 defaults to -reservoir_length: the bed starts at x = 0.
  expect_rel(s.geometry.reservoir_x0_m, -3e-3);
  expect_rel(s.geometry.substrate.surface_energy_j_m2, 0.064e-3);
  expect_rel(s.geometry.walls.surface_energy_j_m2, 0.64e-3);  // the powder material's
  EXPECT_EQ(s.stages.piston_stroke_m, -1.0);
  expect_rel(s.stages.spread_velocity_m_s, 0.025);
  EXPECT_FALSE(s.numerics.dt_s.has_value());
  expect_rel(s.numerics.gravity_m_s2[2], -9.81);
  ASSERT_EQ(s.tools.size(), 2u);
  const ToolSpec& r = s.tools[0];
  EXPECT_EQ(r.kind, ToolKind::Roller);
  expect_rel(r.motion.omega_rad_s, -500.0 * 2.0 * kPi / 60.0);
  expect_rel(r.motion.oscillation_amplitude_rad, kPi / 180.0);
  // f = omega_eq / (2 pi A): 500 rpm at 1 degree is 477.46 Hz.
  expect_rel(r.motion.oscillation_frequency_hz, (500.0 * 2.0 * kPi / 60.0) / (2.0 * kPi * kPi / 180.0));
  EXPECT_NEAR(r.motion.oscillation_frequency_hz, 477.46, 0.01);
  expect_rel(r.motion.velocity_m_s[0], 0.025);  // from stages.spread_velocity
  EXPECT_EQ(r.motion.velocity_m_s[2], 0.0);
  // start: 0.5 mm behind the reservoir's rear wall (x0 = -3 mm) minus the radius; end: bed end + radius.
  expect_rel(r.start_x_m, -3e-3 - 0.5e-3 - 5e-3);
  expect_rel(r.end_x_m, 12e-3 + 5e-3);
  expect_rel(r.surface.friction, 0.8);
  expect_rel(r.surface.surface_energy_j_m2, 0.64e-3);
  const ToolSpec& b = s.tools[1];
  EXPECT_EQ(b.kind, ToolKind::Blade);
  expect_rel(b.motion.velocity_m_s[0], 0.05);
  expect_rel(b.start_x_m, -3.5e-3);  // the blade's front face
  expect_rel(b.end_x_m, 14e-3);
  EXPECT_EQ(s.packing.method, PackingMethod::Exact);
  EXPECT_EQ(s.packing.bin_height, BinHeight::SubbinMax);
  ASSERT_TRUE(s.packing.subbin_size_m.has_value());
  expect_rel(*s.packing.subbin_size_m, 25e-6);
  expect_rel(s.output.snapshot_interval_s, 1e-3);
}

TEST(SceneParser, EmptySceneGetsDefaults) {
  const SceneSpec s = parse_scene_string("", "empty.toml");
  ASSERT_EQ(s.materials.size(), 1u);
  EXPECT_EQ(s.materials[0].name, "ti64");
  EXPECT_FALSE(s.powder.has_value());
  EXPECT_TRUE(s.tools.empty());
  expect_rel(s.geometry.width_y_m, 1e-3);
}

TEST(SceneParser, OscillationByFrequencyAndFixedNumbers) {
  const SceneSpec s = parse_scene_string(R"(
[[tool]]
kind = "roller"
gap = 1e-4
start_x = -0.01
end_x = 0.015
motion = { omega = -52.0, oscillation = { amplitude = "10 deg", frequency = "1.2 kHz" } }
[numerics]
dt = "1 us"
)",
                                         "f.toml");
  expect_rel(s.tools[0].motion.oscillation_frequency_hz, 1200.0);
  expect_rel(s.tools[0].motion.omega_rad_s, -52.0);
  expect_rel(s.tools[0].start_x_m, -0.01);
  ASSERT_TRUE(s.numerics.dt_s.has_value());
  expect_rel(*s.numerics.dt_s, 1e-6);
}

TEST(SceneParser, Overrides) {
  const SceneSpec s = parse_scene_string(
      kFullScene, "full.toml",
      {"tool.roller.motion.omega=\"-250 rpm\"", "powder.count=5000", "material.ti64.friction=0.2",
       "tool.blade.gap=120 um", "numerics.dt=2e-7", "particle[0].radius=30 um", "tool.1.height=4 mm",
       "output.checkpoint_interval = 10 ms", "numerics.gravity=[0, 0, -1]"});
  expect_rel(s.tools[0].motion.omega_rad_s, -250.0 * 2.0 * kPi / 60.0);
  EXPECT_EQ(s.powder->count, 5000);
  expect_rel(s.materials[0].friction, 0.2);
  expect_rel(s.tools[1].gap_m, 120e-6);
  expect_rel(s.tools[1].height_m, 4e-3);
  expect_rel(*s.numerics.dt_s, 2e-7);
  expect_rel(s.particles[0].radius_m, 30e-6);
  expect_rel(s.output.checkpoint_interval_s, 10e-3);
  expect_rel(s.numerics.gravity_m_s2[2], -1.0);
  EXPECT_NE(s.source_text.find("# --set powder.count=5000"), std::string::npos);
  // An override may create a table the file lacks; a tool without a name is addressed by its kind.
  const SceneSpec t = parse_scene_string("[[tool]]\nkind = \"blade\"\n", "b.toml",
                                         {"stages.spread_velocity=10 mm/s", "tool.blade.thickness=1 mm"});
  expect_rel(t.stages.spread_velocity_m_s, 0.01);
  expect_rel(t.tools[0].motion.velocity_m_s[0], 0.01);
  expect_rel(t.tools[0].thickness_m, 1e-3);
  expect_rel(t.tools[0].end_x_m, 12e-3 + 1e-3);
}

TEST(SceneParser, ReadsFiles) {
  const std::string path = ::testing::TempDir() + "spreadsim_scene_parser_test.toml";
  {
    std::ofstream out(path);
    out << "[powder]\ncount = 12\n\n[geometry]\nwidth_y = \"-1 mm\"\n";
  }
  try {
    parse_scene_file(path);
    ADD_FAILURE() << "no SceneError";
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find(path + ":5:11: error: geometry.width_y:"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(parse_scene_file(path, {"geometry.width_y=2 mm"}).powder->count, 12);
  std::remove(path.c_str());
  EXPECT_THROW(parse_scene_file("/nonexistent/scene.toml"), SceneError);
}

TEST(SceneParser, ReadmeExampleParses) {
  std::ifstream in(std::string(SPREADSIM_SOURCE_DIR) + "/scenes/README.md");
  ASSERT_TRUE(in) << "scenes/README.md not found";
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string md = ss.str();
  const std::size_t begin = md.find("```toml\n");
  ASSERT_NE(begin, std::string::npos);
  const std::size_t end = md.find("```", begin + 8);
  const SceneSpec s = parse_scene_string(md.substr(begin + 8, end - begin - 8), "README.md",
                                         {"tool.roller.motion.oscillation.amplitude=\"10 deg\""});
  ASSERT_EQ(s.tools.size(), 1u);
  expect_rel(s.tools[0].motion.oscillation_amplitude_rad, 10.0 * kPi / 180.0);
  // f = omega_eq / (2 pi A) = (500 x 2 pi / 60) / (2 pi x 10 pi / 180) = 47.746 Hz.
  expect_rel(s.tools[0].motion.oscillation_frequency_hz, (500.0 / 60.0) / (10.0 * kPi / 180.0));
  expect_rel(s.tools[0].surface.friction, 0.8);
}

TEST(SceneParser, EveryShippedSceneAndTheReadmesFirstCommandParse) {
  // Every scene file in scenes/ parses with its own values (the set-up checks included: a tool that ends over
  // the window is refused), and the README's first command runs one of them.
  const std::string dir = std::string(SPREADSIM_SOURCE_DIR) + "/scenes/";
  int parsed = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".toml") continue;
    EXPECT_NO_THROW((void)parse_scene_file(entry.path().string())) << entry.path();
    ++parsed;
  }
  EXPECT_GE(parsed, 12);
  std::ifstream in(std::string(SPREADSIM_SOURCE_DIR) + "/README.md");
  ASSERT_TRUE(in) << "README.md not found";
  std::string line;
  std::string scene;
  while (std::getline(in, line) && scene.empty()) {
    const std::size_t run = line.find("spreadsim run scenes/");
    if (run == std::string::npos) continue;
    const std::size_t begin = line.find("scenes/", run);
    scene = line.substr(begin, line.find(' ', begin) - begin);
  }
  ASSERT_FALSE(scene.empty()) << "no `spreadsim run scenes/...` in README.md";
  const SceneSpec s = parse_scene_file(std::string(SPREADSIM_SOURCE_DIR) + "/" + scene);
  ASSERT_TRUE(s.powder.has_value()) << scene;
  EXPECT_LE(s.powder->count, 10000) << scene << ": the README's first command must stay a small scene";
  ASSERT_FALSE(s.tools.empty()) << scene;
}

// ---- bad input: each case must throw a SceneError whose message contains every listed substring
// ------------

struct BadScene {
  const char* label;
  const char* text;
  std::vector<std::string> overrides;
  std::vector<std::string> expected;
};

const char* kBase = R"(
[powder]
count = 100
[[tool]]
kind = "roller"
name = "r"
)";

void PrintTo(const BadScene& c, std::ostream* os) { *os << c.label; }

std::string with_base(const char* extra) { return std::string(kBase) + extra; }

class BadInput : public ::testing::TestWithParam<BadScene> {};

TEST_P(BadInput, ThrowsSceneErrorWithMessage) {
  const BadScene& c = GetParam();
  std::string text = c.text;
  if (text.rfind("BASE", 0) == 0) text = with_base(c.text + 4);
  try {
    parse_scene_string(text, "bad.toml", c.overrides);
    ADD_FAILURE() << c.label << ": no SceneError";
  } catch (const SceneError& e) {
    const std::string m = e.what();
    if (std::getenv("SPREADSIM_PRINT_ERRORS")) std::printf("%s\n", m.c_str());
    for (const std::string& want : c.expected)
      EXPECT_NE(m.find(want), std::string::npos) << c.label << ": " << m;
  } catch (const std::exception& e) {
    ADD_FAILURE() << c.label << ": not a SceneError: " << e.what();
  }
}

// Line numbers: kBase has 6 lines after the opening newline, so the first extra line is line 7... the extra
// text starts with a newline, so its first key is on line 8.
const BadScene kBad[] = {
    {"syntax", "[powder\ncount = 1\n", {}, {"bad.toml:1:", "error: syntax:"}},
    {"syntax_value", "[scene]\nname = 'unterminated\n", {}, {"bad.toml:2:", "error: syntax:"}},
    {"unknown_key",
     "[[material]]\nname = \"ti64\"\nfrction = 0.3\n",
     {},
     {"bad.toml:3:1: error: material.ti64.frction: unknown key 'frction', did you mean 'friction'?",
      "allowed:"}},
    {"unknown_table",
     "[powdr]\ncount = 5\n",
     {},
     {"bad.toml:1:", "unknown key 'powdr', did you mean 'powder'?"}},
    {"unknown_tool_key",
     "BASE\n[tool.motion]\nomgea = \"1 rpm\"\n",
     {},
     {"bad.toml:9:1:", "tool.r.motion.omgea", "did you mean 'omega'?"}},
    {"key_of_other_kind",
     "[[tool]]\nkind = \"blade\"\ndiameter = \"10 mm\"\n",
     {},
     {"tool.blade.diameter", "applies to kind = \"roller\" or \"flexible_roller\" only"}},
    {"wrong_type_count",
     "[powder]\ncount = \"many\"\n",
     {},
     {"bad.toml:2:9: error: powder.count: wrong type", "integer"}},
    {"wrong_type_bool", "[geometry]\nfloor_only = 1\n", {}, {"geometry.floor_only: wrong type", "boolean"}},
    {"wrong_type_quantity",
     "[geometry]\nwidth_y = true\n",
     {},
     {"geometry.width_y: wrong type", "a length (m)"}},
    {"wrong_type_vector",
     "[numerics]\ngravity = [0, -9.81]\n",
     {},
     {"numerics.gravity: wrong type", "array of 3"}},
    {"missing_kind",
     "[[tool]]\nname = \"r\"\n",
     {},
     {"bad.toml:1:1: error: tool.0.kind: missing required key 'kind'"}},
    {"missing_count", "[powder]\nradius_max = \"40 um\"\n", {}, {"powder.count: missing required key"}},
    {"missing_material_name",
     "[[material]]\ndensity = 1000\n",
     {},
     {"material.0.name: missing required key"}},
    {"missing_particle_radius",
     "[[particle]]\nposition = [0, 0, 1e-4]\n",
     {},
     {"particle.0.radius: missing"}},
    {"negative_radius",
     "[[particle]]\nposition = [0, 0, 1e-4]\nradius = \"-20 um\"\n",
     {},
     {"bad.toml:3:10: error: particle.0.radius: value -2e-05 m is out of range (allowed: > 0 m)"}},
    {"zero_radius_compact",
     "[particles]\nxyzr = [[0, 0, 0, 0]]\n",
     {},
     {"particles.xyzr[0]", "out of range"}},
    {"nan_position",
     "[[particle]]\nposition = [nan, 0, 1e-4]\nradius = 1e-5\n",
     {},
     {"particle.0.position[0]: value is not a finite number"}},
    {"restitution_above_1",
     "[[material]]\nname = \"ti64\"\nrestitution = 1.2\n",
     {},
     {"material.ti64.restitution: value 1.2 is out of range (allowed: [0, 1])"}},
    {"count_negative",
     "[powder]\ncount = -5\n",
     {},
     {"powder.count: value -5 is out of range (allowed: >= 0)"}},
    {"friction_negative",
     "[[material]]\nname = \"ti64\"\nfriction = -0.1\n",
     {},
     {"material.ti64.friction", "(allowed: >= 0)"}},
    {"dt_zero",
     "[numerics]\ndt = \"0 s\"\n",
     {},
     {"numerics.dt: value 0 s is out of range (allowed: > 0 s)"}},
    {"voxel_larger_than_bin",
     "[packing]\nvoxel_size = \"200 um\"\n",
     {},
     {"bad.toml:2:14: error: packing.voxel_size: voxel_size", "larger than bin_size",
      "(allowed: <= bin_size)"}},
    {"bin_height_unknown",
     "[packing]\nbin_height = \"median\"\n",
     {},
     {"bad.toml:2:14: error: packing.bin_height", "median", "max", "subbin_max", "surface_mean",
      "centre_max"}},
    {"pair_precision_unknown",
     "[numerics]\npair_precision = \"single\"\n",
     {},
     {"bad.toml:2:18: error: numerics.pair_precision", "single", "double", "mixed"}},
    {"subbin_not_dividing_the_bin",
     "[packing]\nsubbin_size = \"30 um\"\n",
     {},
     {"bad.toml:2:15: error: packing.subbin_size", "not a whole number of sub-bins",
      "(allowed: bin_size / subbin_size an integer)"}},
    {"subbin_not_whole_voxels",
     "[packing]\nsubbin_size = \"25 um\"\nvoxel_size = \"10 um\"\n",
     {},
     {"packing.subbin_size", "not a whole number of voxels",
      "(allowed: subbin_size / voxel_size an integer)"}},
    {"subbin_larger_than_bin",
     "[packing]\nsubbin_size = \"200 um\"\n",
     {},
     {"packing.subbin_size", "larger than bin_size", "(allowed: <= bin_size)"}},
    {"unknown_unit",
     "[geometry]\nbed_length = \"12 furlong\"\n",
     {},
     {"bad.toml:2:14: error: geometry.bed_length: unknown unit 'furlong'", "(allowed: a length (m))"}},
    {"wrong_dimension",
     "[stages]\nspread_velocity = \"25 mm\"\n",
     {},
     {"stages.spread_velocity: expected a velocity (m/s), got 'mm' (a length)"}},
    {"rpm_is_not_hz",
     "BASE\n[tool.motion]\noscillation = { amplitude = \"1 deg\", frequency = \"500 rpm\" }\n",
     {},
     {"tool.r.motion.oscillation.frequency: expected a frequency"}},
    {"unknown_material",
     "[[material]]\nname = \"ti64\"\n[powder]\nmaterial = \"ti46\"\ncount = 10\n",
     {},
     {"bad.toml:4:12: error: powder.material: unknown material 'ti46', did you mean 'ti64'?"}},
    {"duplicate_material",
     "[[material]]\nname = \"a\"\n[[material]]\nname = \"a\"\n",
     {},
     {"material.a.name: duplicate material name 'a'"}},
    {"duplicate_tool",
     "[[tool]]\nkind = \"roller\"\n[[tool]]\nkind = \"roller\"\n",
     {},
     {"bad.toml:3:1: error: tool.roller.name: duplicate tool name 'roller'"}},
    {"unknown_kind",
     "[[tool]]\nkind = \"rollr\"\n",
     {},
     {"tool.0.kind: unknown value 'rollr', did you mean 'roller'?"}},
    {"gap_below_largest_particle",
     "BASE\ngap = \"50 um\"\n",
     {},
     {"bad.toml:8:7: error: tool.r.gap: gap 5e-05 m is smaller than the largest particle diameter 8.8e-05 "
      "m"}},
    {"tool_above_domain",
     "BASE\ngap = \"20 mm\"\n[geometry]\ndomain_top_z = \"10 mm\"\n",
     {},
     {"tool.r.gap: the tool is outside the domain"}},
    {"domain_top_through_tool",
     "BASE\n[geometry]\ndomain_top_z = \"10 mm\"\n",
     {},
     {"geometry.domain_top_z", "cuts through tool 'r'", "(allowed: \"auto\" or > 0.0101 m"}},
    {"tool_ends_over_window", "BASE\nend_x = \"10 mm\"\n", {}, {"tool.r.end_x", "evaluated under the tool"}},
    {"window_of_no_bins",
     "[packing]\nwindow_length = \"50 um\"\n",
     {},
     {"packing.window_length", "whole number"}},
    {"tool_starts_beyond_bed",
     "BASE\nstart_x = \"20 mm\"\nend_x = \"30 mm\"\n",
     {},
     {"tool.r.start_x: the tool is outside the domain"}},
    {"tool_end_behind_start", "BASE\nend_x = \"-20 mm\"\n", {}, {"tool.r.end_x", "end_x > start_x"}},
    {"reservoir_length_zero",
     "[geometry]\nreservoir_length = 0\n",
     {},
     {"geometry.reservoir_length: value 0 m is out of range (allowed: > 0 m)"}},
    {"reservoir_overlaps_bed",
     "[geometry]\nreservoir_x0 = \"-0.5 mm\"\n",
     {},
     {"geometry.reservoir_x0", "overlaps the bed"}},
    {"periodic_width_too_small",
     "[powder]\ncount = 10\n[geometry]\nwidth_y = \"150 um\"\n",
     {},
     {"bad.toml:4:11: error: geometry.width_y: periodic length 0.00015 m is smaller than twice the neighbour "
      "reach",
      "(allowed: >= 0.0001922 m)"}},
    {"radius_min_above_max",
     "[powder]\ncount = 10\nradius_min = \"50 um\"\n",
     {},
     {"bad.toml:3:14: error: powder.radius_min: radius_min 5e-05 m is larger than radius_max 4.4e-05 m"}},
    {"oscillation_both",
     "BASE\n[tool.motion.oscillation]\namplitude = \"1 deg\"\nfrequency = \"477 Hz\"\nequivalent_rpm = \"500 "
     "rpm\"\n",
     {},
     {"bad.toml:11:18: error: tool.r.motion.oscillation.equivalent_rpm: the oscillation is given both"}},
    {"oscillation_neither",
     "BASE\n[tool.motion.oscillation]\namplitude = \"1 deg\"\n",
     {},
     {"tool.r.motion.oscillation.frequency: missing required key"}},
    {"equivalent_rpm_without_unit",
     "BASE\n[tool.motion.oscillation]\namplitude = \"1 deg\"\nequivalent_rpm = 500\n",
     {},
     {"equivalent_rpm: give a unit"}},
    {"blade_rotates",
     "[[tool]]\nkind = \"blade\"\nmotion = { omega = \"10 rpm\" }\n",
     {},
     {"tool.blade.motion.omega: a blade does not rotate"}},
    {"override_no_equals",
     kBase,
     {"powder.count"},
     {"override 'powder.count': error: bad override syntax: no '='"}},
    {"override_empty_key", kBase, {"=5"}, {"override '=5': error: bad override syntax: empty key"}},
    {"override_bad_path", kBase, {"powder..count=5"}, {"bad override syntax: bad key path"}},
    {"override_unknown_key",
     kBase,
     {"tool.r.motion.omgea=-250 rpm"},
     {"override 'tool.r.motion.omgea=-250 rpm': error: tool.r.motion.omgea: unknown key 'omgea', did you "
      "mean "
      "'omega'?"}},
    {"override_unknown_table",
     kBase,
     {"numerix.dt=1e-7"},
     {"override 'numerix.dt=1e-7'", "did you mean 'numerics'?"}},
    {"override_unknown_tool",
     kBase,
     {"tool.roler.gap=1e-4"},
     {"no tool named 'roler'", "(allowed: names: r; or an index 0..0)"}},
    {"override_unknown_unit",
     kBase,
     {"tool.r.motion.omega=-250 furlong"},
     {"override 'tool.r.motion.omega=-250 furlong': error: tool.r.motion.omega: unknown unit 'furlong'"}},
    {"override_wrong_type",
     kBase,
     {"powder.count=many"},
     {"override 'powder.count=many': error: powder.count: wrong type"}},
    {"override_out_of_range",
     kBase,
     {"material.ti64.friction=-1"},
     {"override 'material.ti64.friction=-1': error: material.ti64.friction: value -1 is out of range"}},
    {"override_no_such_array", kBase, {"particle.0.radius=1e-5"}, {"the scene has no [[particle]] table"}},
    {"override_through_value", kBase, {"powder.count.x=1"}, {"'powder.count' is an integer, not a table"}},
};

INSTANTIATE_TEST_SUITE_P(Scenes, BadInput, ::testing::ValuesIn(kBad),
                         [](const ::testing::TestParamInfo<BadScene>& info) {
                           return std::string(info.param.label);
                         });

TEST(SceneParser, AtLeastTwentyBadScenes) { EXPECT_GE(std::size(kBad), 20u); }

}  // namespace
}  // namespace spreadsim
