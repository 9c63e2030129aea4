// The scene as plain data, in SI units: what a scene file says, after parsing, unit conversion and
// validation. The parser (scene_parser) fills it; the runner builds the model from it. Defaults here are the
// documented defaults of scenes/README.md (the study's values, ../shared/docs/study.md).
#pragma once
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "kernels/laws/registry.hpp"
#include "runtime/scene/packing_params.hpp"

namespace spreadsim {

// The default of numerics.gravity (its magnitude); also the floor of the scales derived from gravity (the
// speed guard's free-fall speed, the cohesion number) in a scene without it.
inline constexpr double kDefaultGravity_m_s2 = 9.81;
// The largest forced numerics.dt_safety (a step this many times the critical one; the error study goes to 4).
inline constexpr double kMaxForcedDtSafety = 8.0;

struct MaterialSpec {
  std::string name = "ti64";
  double density_kg_m3 = 4430.0;
  double stiffness_n_per_m = 0.34;       // normal contact stiffness k_n (the study's penalty parameter)
  double poisson_ratio = 0.342;          // enters kappa = (1 - nu)/(1 - nu/2) for k_t and k_r
  double restitution = 0.4;              // coefficient of restitution e, in [0, 1]
  double friction = 0.4;                 // Coulomb mu (particle-particle; <= 0 switches tangential off)
  double rolling_friction = 0.07;        // mu_r (<= 0 switches rolling resistance off)
  double surface_energy_j_m2 = 0.64e-3;  // gamma (<= 0 switches adhesion off)
  double hamaker_j = 40e-20;             // Hamaker constant A
  double young_modulus_pa = 0.0;         // E (Hertz-Mindlin only; 0: not given, required by that law)
};

// Size distribution of a generated powder: number-weighted lognormal in radius.
struct PowderSpec {
  std::string material = "ti64";
  std::int64_t count = 0;
  double radius_median_m = 13.4968e-6;
  double sigma_ln = 0.2253;
  double radius_min_m = 10.1117e-6;
  double radius_max_m = 44e-6;
  bool resample_out_of_range = false;  // false: clamp to the bounds (the reference model)
  // Optional: fit (radius_median_m, sigma_ln) to volume-weighted D10/D50/D90 instead.
  std::optional<std::array<double, 3>> fit_d10_d50_d90_m;
};

struct ExplicitParticle {
  std::array<double, 3> position_m{};
  std::array<double, 3> velocity_m_s{};
  std::array<double, 3> angular_velocity_rad_s{};
  double radius_m = 0.0;
  std::string material = "ti64";
};

// Prescribed rigid-body motion of a wall or tool. Superposition: translation + rotation + oscillation.
struct MotionSpec {
  std::array<double, 3> velocity_m_s{};  // translation velocity after the ramp
  double start_time_s = 0.0;             // relative to the start of the stage that moves the body
  double ramp_time_s = 0.0;              // linear ramp from 0 to velocity
  double omega_rad_s = 0.0;  // rotation about the body's own axis (+y); negative = counter-rotation
  double oscillation_amplitude_rad = 0.0;  // A in alpha(t) = A sin(2 pi f t)
  double oscillation_frequency_hz = 0.0;   // f (given directly, or from an equivalent rpm: f = w_eq/(2 pi A))
};

struct SurfaceSpec {
  double friction = 0.4;
  double rolling_friction = 0.07;
  double surface_energy_j_m2 = 0.64e-3;
  std::optional<double> restitution;  // default: the powder material's
  // Rolling resistance against this surface from the particle's absolute spin (physics.md section 3, the
  // study's code) or from its spin relative to the surface's own rotation (frame-invariant: a particle
  // co-rotating with a roller feels no rolling moment). Key surface.rolling_spin = "absolute" | "relative".
  bool rolling_spin_relative = false;
  // Hertz-Mindlin only: the wall's own elastic constants; default: the particle material's (a wall as soft
  // as the powder).
  std::optional<double> young_modulus_pa;
  std::optional<double> poisson_ratio;
};

enum class ToolKind { Roller, Blade, FlexibleRoller };

struct ToolSpec {
  std::string name = "roller";
  ToolKind kind = ToolKind::Roller;
  double diameter_m = 10e-3;    // roller outer diameter
  int segments = 125;           // roller facets
  bool exact_cylinder = false;  // roller as an exact cylinder instead of a 125-gon
  double thickness_m = 2e-3;    // blade thickness in x
  double height_m = 5e-3;       // blade height in z
  double gap_m = 100e-6;        // tool bottom above the substrate
  double start_x_m = 0.0;       // x of the tool centre (roller) or front face (blade) at the start;
                                // default: 0.5 mm behind the reservoir's rear wall (set by the parser)
  double end_x_m = 0.0;         // spreading stops when the tool passes this x; default: bed end + D/2
  MotionSpec motion;
  SurfaceSpec surface;
  // Flexible roller only: core diameter, rubber.
  double core_diameter_m = 8e-3;
  double rubber_youngs_pa = 5.53e6;
  double rubber_poisson = 0.45;
  double rubber_density_kg_m3 = 1200.0;
  int rubber_layers = 3;
  int rubber_segments = 232;
};

// Bed, reservoir and piston geometry (x is the spreading direction, z up, y periodic).
struct GeometrySpec {
  double width_y_m = 1e-3;  // periodic width
  // Reservoir in x from reservoir_x0 to reservoir_x0 + length. 1 mm (not the study's unstated 3 mm): the
  // layer left over the piston consumes powder in proportion to the length (scenes/README.md
  // "Amount of powder").
  double reservoir_length_m = 1e-3;
  double reservoir_x0_m = -3e-3;    // the bed starts at x = 0, directly after the reservoir
  double reservoir_depth_m = 2e-3;  // piston starts this far below the substrate
  double bed_length_m = 12e-3;
  double substrate_z_m = 0.0;      // the bed's floor (reference height)
  double reservoir_top_z_m = 0.0;  // height of the reservoir's rim (may differ from the substrate)
  double domain_top_z_m = 10e-3;   // particles above this are removed as ejected ("auto": resolved by the
                                   // parser above every tool's highest point plus a margin)
  bool domain_top_auto = true;     // domain_top_z absent or "auto"
  SurfaceSpec substrate;           // substrate and piston
  SurfaceSpec walls;               // reservoir side walls
  // Benchmark/simple scenes: only a floor at z = 0 in a periodic box (no reservoir, no bed).
  bool floor_only = false;
  double box_x_m = 2e-3;  // periodic length in x for floor_only scenes
};

// stages.fill: the powder placed in the reservoir before it settles. "random": random sequential addition at
// fill_volume_fraction (dense enough that large counts fit in the domain); "grid": one particle per cell of a
// cubic grid sized by the largest particle (sparse: about 2 % solid).
enum class FillMethod { Random, Grid };
inline constexpr std::array<const char*, 2> kFillMethodNames = {"random", "grid"};
inline const char* fill_method_name(FillMethod m) { return enum_name(kFillMethodNames, m); }

struct StagesSpec {
  FillMethod fill_method = FillMethod::Grid;  // the study's "randomly allocates particles on a grid"
  double fill_volume_fraction = 0.2;
  // The settle ends at rest: the kinetic energy below settle_kinetic_energy_j (a total: stricter per particle
  // the more particles a scene has), or, where a scene gives settle_speed_rms, the rms speed sqrt(2 KE / M)
  // below that (the same per particle at any count). Either way at settle_max_time at the latest.
  double settle_kinetic_energy_j = 1e-12;
  std::optional<double> settle_speed_rms_m_s;
  // A cap: the grid fill's 18 mm column of 47,000 particles is still at 6e-12 J at 0.1 s.
  double settle_max_time_s = 0.2;
  double piston_speed_m_s = 0.02;
  double piston_stroke_m = -1.0;      // < 0: until the piston top is level with the substrate
  double spread_velocity_m_s = 0.05;  // tool traverse velocity v (also motion.velocity_m_s[0] of the tool)
  double final_settle_time_s = 20e-3;
  double max_time_s = 10.0;           // hard limit of simulated time
  std::optional<double> fixed_steps;  // for benchmark scenes: run exactly this many steps, no stages
};

struct NumericsSpec {
  std::optional<double> dt_s;  // nullopt: "auto"
  double dt_safety = 1.0;      // dt = dt_safety x dt_crit for "auto"; above 1 only with force_dt
  bool force_dt = false;       // accept a dt above the stable limit
  double skin_m = 8.1e-6;
  // Neighbour skins: "uniform" (skin_m for every particle) or "per_particle" (a particle's skin covers
  // skin_target_steps steps of its travel at the rebuild, between skin_m and skin_max_m; nullopt: 4 x skin).
  // per_particle by default: the same trajectory, bitwise, and fewer rebuilds (benchmarks/README.md).
  bool per_particle_skins = true;
  double skin_target_steps = 50.0;
  std::optional<double> skin_max_m;
  int reorder_every = 1;  // reorder particles every N neighbour rebuilds (0: never)
  // "double" or "mixed": the pair law's SIMD lanes in float (SystemModel::mixed_pair_lanes); changes the
  // trajectory, so off by default (benchmarks/README.md, "Mixed precision in the pair lanes").
  bool mixed_pair_precision = false;
  bool tension_cutoff = true;
  std::optional<double> adhesion_cutoff_gap_m;  // default 0.01 x median radius
  std::array<double, 3> gravity_m_s2{0.0, 0.0, -kDefaultGravity_m_s2};
  // Guard: overlap / smaller radius beyond this is interpenetration, not a deep contact (at 1 the smaller
  // sphere's centre reaches the other's surface). Deep overlaps below it are reported in /summary, not
  // stopped.
  double max_overlap_fraction = 1.0;
  double max_speed_factor = 10.0;  // guard: particle speed / max(fastest wall speed, free-fall speed)
  // The freeze of settled particles (System's FreezeModel), active in the stages that move a tool. On by
  // default since its error was measured inside the run-to-run spread on the headline scene
  // (benchmarks/README.md, "The freeze of settled particles"); it changes the physics, so it stays a key.
  bool freeze = true;
  bool freeze_set = false;  // the scene or an override sets freeze (not the default): a resume keeps it
  double freeze_speed_m_s = 1e-3;  // slower than this (|v| and |w| r) counts as quiet
  std::optional<double>
      freeze_wake_speed_m_s;             // a partner this fast wakes a sleeper; nullopt: 10 x freeze_speed
  double freeze_quiet_time_s = 1e-3;     // quiet for this long before it sleeps
  std::int64_t freeze_check_every = 25;  // steps between two decisions (each a full force evaluation)
  std::optional<double> freeze_body_margin_m;  // nullopt: "auto", 2 x the largest particle diameter
};

// [contact]: the normal law of every contact (kernels/laws/registry.hpp lists them).
struct ContactSpec {
  NormalLaw normal_law = NormalLaw::Linear;
};

// [packing]: the parameters the evaluation shares (bin, voxel and sub-bin sizes, method, bin height, the
// starvation length: PackingParams, runtime/scene/packing_params.hpp) and the scene's own.
struct PackingSpec : PackingParams {
  double window_start_m = 3e-3;  // after the start of the bed
  double window_length_m = 5e-3;
  LayerExclusion exclude = LayerExclusion::ToolAndDetached;  // the particles left out of the layer
  // Pile check when the tool's contact line passes the window's end: the pile is exhausted when its free
  // solid volume could not lay pile_margin_length more of layer (gap x width x length x 0.5).
  double pile_margin_length_m = 0.5e-3;
};

struct OutputSpec {
  double snapshot_interval_s = 0.0;  // 0: no snapshots
  double tool_force_interval_s = 1e-4;
  double checkpoint_interval_s = 0.0;
};

struct SceneSpec {
  std::string source_path;  // file the scene came from ("<string>" for a scene string)
  std::string source_text;  // the full scene text (after --set overrides), stored in /summary
  std::string name = "scene";
  std::uint64_t seed = 1;
  std::vector<MaterialSpec> materials;  // at least one
  std::optional<PowderSpec> powder;
  std::vector<ExplicitParticle> particles;
  GeometrySpec geometry;
  std::vector<ToolSpec> tools;
  StagesSpec stages;
  NumericsSpec numerics;
  ContactSpec contact;
  PackingSpec packing;
  OutputSpec output;
};

}  // namespace spreadsim
