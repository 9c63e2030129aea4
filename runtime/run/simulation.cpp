#include "runtime/run/simulation.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <sstream>
#include <variant>

#include "runtime/analysis/layer_membership.hpp"
#include "runtime/engine/fem_skin.hpp"
#include "runtime/io/h5file.hpp"
#include "runtime/io/json.hpp"
#include "runtime/io/xdmf.hpp"
#include "runtime/run/checkpoint.hpp"
#include "runtime/run/layer_file.hpp"
#include "runtime/scene/key_reader.hpp"
#include "runtime/scene/scene_parser.hpp"
#include "runtime/setup/body_setup.hpp"
#include "runtime/setup/contact_table.hpp"
#include "runtime/setup/guards.hpp"
#include "runtime/setup/particle_setup.hpp"
#include "runtime/setup/powder.hpp"

namespace spreadsim {

const char* stage_name(Stage s) {
  switch (s) {
    case Stage::Fill:
      return "fill";
    case Stage::Settle:
      return "settle";
    case Stage::Piston:
      return "piston";
    case Stage::Spread:
      return "spread";
    case Stage::FinalSettle:
      return "final_settle";
    case Stage::FixedSteps:
      return "fixed_steps";
    case Stage::Done:
      return "done";
  }
  return "?";
}

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kPi = std::numbers::pi;
constexpr int kCheckEvery = 100;  // steps between stage-condition checks (kinetic energy is a reduction)

}  // namespace

struct Simulation::Impl {
  SceneSpec spec;
  SceneInfo info;
  mutable Device device;  // evaluation runs parallel loops on a const simulation
  std::unique_ptr<System> sys;
  // The checkpointed scalars live in one RunScalars (the table in simulation.hpp); the names below are
  // aliases.
  RunScalars run;
  Stage& stage = run.stage;
  double& stage_start_s = run.stage_start_s;
  std::uint64_t& stage_start_step = run.stage_start_step;
  double& next_sample_s = run.next_sample_s;
  double& next_snapshot_s = run.next_snapshot_s;
  RunStatus& status = run.status;  // status.wall_time_s is written at export (wall_time_s below runs)
  PileCheck& pile = run.pile;
  double& overlap_max_run = run.overlap_max_run;
  std::string& settle_ended_by = run.settle_ended_by;
  double& settle_end_kinetic_energy_j = run.settle_end_kinetic_energy_j;
  double& settle_end_speed_rms_m_s = run.settle_end_speed_rms_m_s;
  std::vector<ToolSeries> series;
  std::vector<std::size_t> tool_bodies;  // indices of the tools among the walls
  std::vector<std::size_t> fill_bodies;  // containment walls used during the fill only
  std::size_t piston_body = SIZE_MAX;
  struct Snapshot {
    double time_s;
    std::vector<Vec3> position, velocity;
    std::vector<double> radius;
    std::vector<std::int64_t> id;
    // The layer at the snapshot (rule tool_and_detached, whose on_tool is the rule tool's), in the rows'
    // order, and what it left out; empty flags for a snapshot a checkpoint of an older build carried.
    std::vector<std::uint8_t> on_tool, in_layer_tool_and_detached;
    LayerExclusionTally excluded;
  };
  std::vector<Snapshot> snapshots;
  double wall_time_s = 0.0;
  bool timers_cover_whole_run = true;       // false after a resume from a checkpoint without the timers
  bool counts_cover_whole_run = true;       // false after a resume from a checkpoint without the counts
  std::uint64_t peak_rss_before_bytes = 0;  // the earlier segments' peak resident set (a resumed run)
  bool spreading_scene = false;
  double window_end_x = 0.0;

  explicit Impl(SceneSpec s, int threads) : spec(std::move(s)), device(threads) { build(); }

  const ToolSpec* tool_spec(std::size_t body) const {
    for (std::size_t k = 0; k < tool_bodies.size(); ++k)
      if (tool_bodies[k] == body) return &spec.tools[k];
    return nullptr;
  }

  void build();
  // The parts of build(), in its order.
  void require_something_to_simulate() const;
  void adopt_bodies(const SceneBodies& bodies, SystemModel& model);
  void describe_particles(const ParticleStore& store);
  double choose_time_step(const Features& f, const SystemModel& model, const std::vector<WallBody>& bodies,
                          const ParticleStore& store, double r_med, const SceneSpeeds& speeds);
  void enter(Stage s);
  bool stage_finished();
  void record_settle_end();
  bool settle_at_rest(double stage_time_s) const;
  double speed_rms(double kinetic_energy_j) const;
  void sample();
  void step_once();
  void check_pile();
  double estimate_total_time();  // fills info.estimated_stage_time_s
  LayerMembership layer_membership(LayerExclusion mode) const;
};

void Simulation::Impl::require_something_to_simulate() const {
  if (spec.materials.empty()) throw InputError("scene has no material");
  if (!(spec.powder && spec.powder->count > 0) && spec.particles.empty())
    throw InputError(spec.source_path +
                     ": error: the scene has no particles (no [powder] with count > 0 and no "
                     "[[particle]]): there is nothing to simulate");
}

// The bodies' roles (tools, fill walls, piston), the periodic box and one load series per body.
void Simulation::Impl::adopt_bodies(const SceneBodies& scene_bodies, SystemModel& model) {
  tool_bodies = scene_bodies.tool_bodies;
  fill_bodies = scene_bodies.fill_bodies;
  piston_body = scene_bodies.piston_body;
  model.box.periodic = scene_bodies.periodic;
  model.box.length = scene_bodies.periodic_length;
  window_end_x = scene_bodies.window_end_x_m;
  info.fem_critical_dt_s = scene_bodies.fem_critical_dt_s;
  for (const WallBody& body : scene_bodies.bodies) {
    ToolSeries s;
    s.name = body.name;
    series.push_back(s);
    info.walls.push_back(body.name);
  }
}

// The fill's top and the powder's solid volume (for check and the summary).
void Simulation::Impl::describe_particles(const ParticleStore& store) {
  info.fill_top_z_m = -1e300;
  for (std::size_t i = 0; i < store.size(); ++i) {
    info.fill_top_z_m = std::max(info.fill_top_z_m, store.position[i].z + store.radius[i]);
    info.solid_volume_m3 += 4.0 / 3.0 * kPi * store.radius[i] * store.radius[i] * store.radius[i];
  }
  info.particles = store.size();
}

// Time step: physics.md section 6, from the stiffest contact and the lightest particle
// (runtime/setup/contact_table's critical_time_step); numerics.dt above the limit needs numerics.force_dt.
double Simulation::Impl::choose_time_step(const Features& f, const SystemModel& model,
                                          const std::vector<WallBody>& bodies, const ParticleStore& store,
                                          double r_med, const SceneSpeeds& speeds) {
  const NumericsSpec& num = spec.numerics;
  double m_min = 1e300, adh_k = 0.0;
  double r_min = 1e300;
  for (std::size_t i = 0; i < store.size(); ++i) {
    m_min = std::min(m_min, 1.0 / store.inv_mass[i]);
    r_min = std::min(r_min, store.radius[i]);
  }
  if (store.size() == 0) {
    m_min = particle_mass(r_med, spec.materials[0].density_kg_m3);
    r_min = r_med;
  }
  for (const auto& p : model.pair_params) adh_k = std::max(adh_k, adhesion_stiffness(p, r_med));
  const TimeStepLimit limit =
      critical_time_step(f, model.pair_params, bodies, {m_min, r_min, speeds.scale_m_s});
  const double factor = limit.factor, k_max = limit.k_max_n_m;
  info.k_max_n_m = k_max;
  info.m_min_kg = m_min;
  info.adhesion_stiffness_max_n_m = adh_k;
  info.dt_critical_s = limit.dt_critical_s;
  info.impact_speed_m_s = limit.impact.approach_speed_m_s;
  if (num.dt_s) {
    if (*num.dt_s > info.dt_critical_s && !num.force_dt) {
      std::ostringstream os;
      os << "numerics.dt = " << *num.dt_s << " s exceeds the stable limit " << info.dt_critical_s
         << " s (0.75 x " << factor << " x sqrt(m_min / k_max), m_min = " << m_min << " kg, k_max = " << k_max
         << " N/m); choose dt <= the limit, dt = \"auto\", or numerics.force_dt = true";
      throw InputError(os.str());
    }
    info.dt_s = *num.dt_s;
  } else {
    info.dt_s = num.dt_safety * info.dt_critical_s;
  }
  return info.dt_s;
}

// Scene -> model (runtime/setup/) -> System, then the first stage.
void Simulation::Impl::build() {
  const NumericsSpec& num = spec.numerics;
  require_something_to_simulate();
  spreading_scene = !spec.geometry.floor_only;

  // Particles: generated powder, then explicit ones.
  InitialParticles initial = build_initial_particles(spec);
  ParticleStore& store = initial.store;
  const double r_med = initial.radius_median_m;
  const double g_cut = num.adhesion_cutoff_gap_m.value_or(0.01 * r_med);
  info.adhesion_cutoff_gap_m = g_cut;

  // Material pair table and the walls' parameters (the mixing rules), then the bodies.
  SystemModel model;
  const ContactSettings contact{spec.contact.normal_law, g_cut, num.tension_cutoff};
  model.material_count = static_cast<int>(spec.materials.size());
  model.pair_params = material_pair_table(spec.materials, contact);
  auto make_body = [&](const std::string& name, const SurfaceSpec& surface) {
    WallBody w;
    w.name = name;
    w.params = wall_contact_table(spec.materials, surface, contact);
    for (const auto& p : w.params) w.adhesive = w.adhesive || p.adhesive();
    w.rolling_spin_relative = surface.rolling_spin_relative;
    return w;
  };
  SceneBodies scene_bodies = build_scene_bodies(spec, store, device, make_body);
  std::vector<WallBody>& bodies = scene_bodies.bodies;
  adopt_bodies(scene_bodies, model);

  // Removal bounds: what leaves them is ejected (counted in /summary).
  set_removal_bounds(spec, scene_bodies, model);
  info.keep_lo = model.keep_lo;
  info.keep_hi = model.keep_hi;
  describe_particles(store);

  // Laws in use: only what some pair or wall needs (the feature rule).
  const Features f = features_in_use(spec.contact.normal_law, model.pair_params, bodies);
  model.features = f;
  model.adhesion_reach_m = f.adhesion ? g_cut : 0.0;
  info.features = f;
  info.terms = contact_term_names(f);

  const SceneSpeeds speeds = scene_speeds(spec, store);
  model.dt_s = choose_time_step(f, model, bodies, store, r_med, speeds);
  model.gravity = {num.gravity_m_s2[0], num.gravity_m_s2[1], num.gravity_m_s2[2]};
  model.skin_m = num.skin_m;
  model.per_particle_skins = num.per_particle_skins;
  model.skin_target_steps = num.skin_target_steps;
  model.skin_max_m = num.skin_max_m.value_or(4.0 * num.skin_m);
  model.reorder_every = num.reorder_every;
  model.max_overlap_fraction = num.max_overlap_fraction;
  // Speed guard (numerics.max_speed_factor x the fastest body, free fall and initial speed) and the freeze.
  set_speed_guard(spec, speeds, model);
  info.max_speed_m_s = model.max_speed_m_s;
  model.freeze = freeze_model(spec, store, info.dt_s);
  const MaterialSpec& pm = spec.materials[initial.powder_material];
  info.cohesion_number =
      pm.surface_energy_j_m2 /
      (pm.density_kg_m3 * std::abs(model.gravity.z == 0 ? kDefaultGravity_m_s2 : model.gravity.z) * r_med *
       r_med);
  sys = std::make_unique<System>(device, model, std::move(store), std::move(bodies));
  info.estimated_simulated_time_s = estimate_total_time();
  info.estimated_steps = info.estimated_simulated_time_s / info.dt_s;
  // The fill is the grid allocation above: the first stage that takes steps is the settle.
  enter(spec.stages.fixed_steps ? Stage::FixedSteps : Stage::Settle);
  sample();
}

double Simulation::Impl::estimate_total_time() {
  std::array<double, kStageCount>& stage_s = info.estimated_stage_time_s;
  stage_s.fill(0.0);
  auto at = [&](Stage s) -> double& { return stage_s[static_cast<std::size_t>(s)]; };
  if (spec.stages.fixed_steps) return at(Stage::FixedSteps) = *spec.stages.fixed_steps * info.dt_s;
  double top = spec.geometry.substrate_z_m;
  for (const Vec3& x : sys->particles().position) top = std::max(top, x.z);
  const double fall = top - (spec.geometry.substrate_z_m - spec.geometry.reservoir_depth_m);
  const double g = norm(sys->model().gravity) > 0.0 ? norm(sys->model().gravity) : kDefaultGravity_m_s2;
  at(Stage::Settle) =
      std::min(spec.stages.settle_max_time_s, std::sqrt(2.0 * std::max(fall, 0.0) / g) + 0.01);
  if (spreading_scene) {
    at(Stage::Piston) = spec.geometry.reservoir_depth_m / std::max(spec.stages.piston_speed_m_s, 1e-9);
    for (const ToolSpec& tool : spec.tools)
      at(Stage::Spread) +=
          (tool.end_x_m - tool.start_x_m) / std::max(std::abs(tool.motion.velocity_m_s[0]), 1e-9);
    at(Stage::FinalSettle) = spec.stages.final_settle_time_s;
  }
  double t = 0.0;
  for (double s : stage_s) t += s;
  return std::min(t, spec.stages.max_time_s);
}

// The stages of a tool's work: where the freeze runs (numerics.freeze), once the bed and the pile have
// settled.
static bool freeze_stage(Stage s) {
  return s == Stage::Spread || s == Stage::FinalSettle || s == Stage::FixedSteps;
}

void Simulation::Impl::enter(Stage s) {
  stage = s;
  stage_start_s = sys->time_s();
  stage_start_step = sys->steps_done();
  auto& bodies = sys->mutable_walls();
  if (s == Stage::Piston) {
    for (std::size_t b : fill_bodies) bodies[b].enabled = false;
    if (piston_body != SIZE_MAX) bodies[piston_body].motion_start_s = stage_start_s;
  }
  if (s == Stage::Spread || s == Stage::FixedSteps)  // the stage that moves the tools
    for (std::size_t b : tool_bodies) bodies[b].motion_start_s = stage_start_s;
  if (s != Stage::Done)
    sys->set_freeze_active(freeze_stage(s));  // Done keeps the sleepers' flags for the output
  for (auto& b : bodies) b.update_pose(sys->time_s());
  if (s == Stage::Done) sys->remove_escaped();  // the final particle set must not depend on rebuild timing
  sys->bodies_changed();                        // bodies were switched on or off: the wall candidates change
}

// Whether the powder was at rest when the settle ended, or the stage ran out of time with it moving: a
// pile that is still falling when the piston starts is not the scene's pile.
void Simulation::Impl::record_settle_end() {
  settle_end_kinetic_energy_j = sys->kinetic_energy_j();
  settle_end_speed_rms_m_s = speed_rms(settle_end_kinetic_energy_j);
  if (!settle_at_rest(sys->time_s() - stage_start_s))
    settle_ended_by = "max_time";
  else
    settle_ended_by = spec.stages.settle_speed_rms_m_s ? "speed_rms" : "kinetic_energy";
}

// The powder's rms speed at kinetic energy KE: sqrt(2 KE / M) over the particles' masses.
double Simulation::Impl::speed_rms(double kinetic_energy_j) const {
  double mass_kg = 0.0;
  for (double inv_m : sys->particles().inv_mass) mass_kg += 1.0 / inv_m;
  return mass_kg > 0.0 ? std::sqrt(2.0 * kinetic_energy_j / mass_kg) : 0.0;
}

// The settle's own criterion (checked once the stage has run for 10 checks): the rms speed below
// stages.settle_speed_rms where the scene gives it, else the kinetic energy below
// stages.settle_kinetic_energy.
bool Simulation::Impl::settle_at_rest(double stage_time_s) const {
  if (!(stage_time_s > 10 * info.dt_s * kCheckEvery)) return false;
  const double kinetic_energy_j = sys->kinetic_energy_j();
  if (const auto& rms = spec.stages.settle_speed_rms_m_s) return speed_rms(kinetic_energy_j) < *rms;
  return kinetic_energy_j < spec.stages.settle_kinetic_energy_j;
}

bool Simulation::Impl::stage_finished() {
  const double t = sys->time_s() - stage_start_s;
  switch (stage) {
    case Stage::FixedSteps:
      return static_cast<double>(sys->steps_done() - stage_start_step) >= *spec.stages.fixed_steps;
    case Stage::Settle:
    case Stage::Fill:
      return t >= spec.stages.settle_max_time_s || settle_at_rest(t);
    case Stage::Piston: {
      const auto& p = sys->walls()[piston_body].piston;
      return t >= walls::piston_end_time(p);
    }
    case Stage::Spread: {
      bool all_past = true;
      for (std::size_t k = 0; k < tool_bodies.size(); ++k)
        all_past = all_past && sys->walls()[tool_bodies[k]].centre.x >= spec.tools[k].end_x_m;
      return all_past;
    }
    case Stage::FinalSettle:
      return t >= spec.stages.final_settle_time_s;
    case Stage::Done:
      return false;
  }
  return false;
}

void Simulation::Impl::sample() {
  const double t = sys->time_s();
  if (t + 1e-15 >= next_sample_s) {
    const auto& loads = sys->wall_loads();
    const auto& bodies = sys->walls();
    for (std::size_t b = 0; b < bodies.size(); ++b) {
      series[b].time_s.push_back(t);
      series[b].force_n.push_back(loads[b].force);
      series[b].torque_nm.push_back(loads[b].torque);
      series[b].position_m.push_back(bodies[b].centre);
    }
    next_sample_s = t + spec.output.tool_force_interval_s;
  }
  if (spec.output.snapshot_interval_s > 0.0 && t + 1e-15 >= next_snapshot_s) {
    const ParticleStore& p = sys->particles();
    Snapshot s{t, p.position, p.velocity, p.radius, {}, {}, {}, {}};
    s.id.assign(p.id.begin(), p.id.end());
    // classified now, so that `spreadsim measure --snapshot K` can apply every exclusion rule later
    LayerMembership lm = layer_membership(LayerExclusion::ToolAndDetached);
    s.on_tool = std::move(lm.on_tool);
    s.in_layer_tool_and_detached = std::move(lm.in_layer);
    s.excluded = {lm.on_tool_count, lm.detached_count, lm.on_tool_mass_kg, lm.detached_mass_kg};
    snapshots.push_back(std::move(s));
    next_snapshot_s = t + spec.output.snapshot_interval_s;
  }
}

void Simulation::Impl::step_once() {
  // The tool loads are summed only on the steps whose loads sample() takes: the time after the step is the
  // time the step will compute (time + dt, the same addition), tested as sample() tests it.
  sys->set_record_loads(sys->time_s() + sys->model().dt_s + 1e-15 >= next_sample_s);
  sys->step();
  sample();
  // The pile must still exist when the tool's contact line passes the end of the quality window.
  if (stage == Stage::Spread && !pile.checked && !tool_bodies.empty() &&
      sys->walls()[tool_bodies.front()].centre.x >= window_end_x)
    check_pile();
  if ((sys->steps_done() - stage_start_step) % kCheckEvery == 0)
    overlap_max_run = std::max(overlap_max_run, sys->max_overlap_fraction());
  if ((sys->steps_done() - stage_start_step) % kCheckEvery == 0 || stage == Stage::FixedSteps ||
      stage == Stage::Spread) {
    if (sys->time_s() >= spec.stages.max_time_s) {
      status.stop_reason = std::string("max_time reached in stage ") + stage_name(stage);  // where it stopped
      stage = Stage::Done;
      return;
    }
    while (stage != Stage::Done && stage_finished()) {
      switch (stage) {
        case Stage::FixedSteps:
          enter(Stage::Done);
          break;
        case Stage::Fill:
        case Stage::Settle:
          record_settle_end();
          enter(spreading_scene ? Stage::Piston : Stage::Done);
          break;
        case Stage::Piston:
          enter(Stage::Spread);
          break;
        case Stage::Spread:
          enter(Stage::FinalSettle);
          break;
        case Stage::FinalSettle:
          enter(Stage::Done);
          break;
        case Stage::Done:
          break;
      }
    }
    if (stage == Stage::Done && status.stop_reason.empty()) {
      status.complete = true;
      status.stop_reason = "complete";
    }
  }
}

// The contact line of the (first) tool: a roller's lowest point is under its axis, a blade's front face is
// its reference point (centre.x for both). The free pile is the powder ahead of it that is part of the bed
// (connected to the substrate through contacts, not on the tool); it is exhausted when it could not lay
// packing.pile_margin_length more of layer at half density.
void Simulation::Impl::check_pile() {
  const double contact_x = sys->walls()[tool_bodies.front()].centre.x;
  const LayerMembership lm = layer_membership(LayerExclusion::ToolAndDetached);
  const ParticleStore& p = sys->particles();
  std::vector<std::uint32_t> by_id(p.size());
  for (std::size_t i = 0; i < by_id.size(); ++i) by_id[i] = static_cast<std::uint32_t>(i);
  std::sort(by_id.begin(), by_id.end(), [&](auto a, auto b) { return p.id[a] < p.id[b]; });
  pile = PileCheck{};
  pile.checked = true;
  pile.time_s = sys->time_s();
  pile.contact_x_m = contact_x;
  for (std::uint32_t i : by_id)
    if (lm.in_layer[i] && p.position[i].x > contact_x) {
      ++pile.particles;
      pile.solid_volume_m3 += 4.0 / 3.0 * kPi * p.radius[i] * p.radius[i] * p.radius[i];
    }
  pile.needed_volume_m3 =
      spec.tools.front().gap_m * spec.geometry.width_y_m * spec.packing.pile_margin_length_m * 0.5;
  status.pile_exhausted = pile.solid_volume_m3 < pile.needed_volume_m3;
}

LayerMembership Simulation::Impl::layer_membership(LayerExclusion mode) const {
  return classify_layer(sys->particles(), sys->walls(), tool_bodies, sys->model().box,
                        info.adhesion_cutoff_gap_m + 1e-9, mode);
}

Simulation::Simulation(SceneSpec spec, int threads)
    : impl_(std::make_unique<Impl>(std::move(spec), threads)) {}
Simulation::~Simulation() = default;

const SceneSpec& Simulation::spec() const { return impl_->spec; }
const SceneInfo& Simulation::info() const { return impl_->info; }
Stage Simulation::stage() const { return impl_->stage; }
const System& Simulation::system() const { return *impl_->sys; }
void Simulation::set_awake_lists(bool on) { impl_->sys->set_awake_lists(on); }
const std::vector<ToolSeries>& Simulation::tool_series() const { return impl_->series; }
const RunStatus& Simulation::status() const { return impl_->status; }

void Simulation::advance_steps(std::uint64_t steps) {
  const auto t0 = Clock::now();
  for (std::uint64_t s = 0; s < steps && !done(); ++s) impl_->step_once();
  impl_->wall_time_s += std::chrono::duration<double>(Clock::now() - t0).count();
}

void Simulation::advance_time(double seconds) {
  const double end = impl_->sys->time_s() + seconds;
  const auto t0 = Clock::now();
  while (!done() && impl_->sys->time_s() < end - 0.5 * impl_->info.dt_s) impl_->step_once();
  impl_->wall_time_s += std::chrono::duration<double>(Clock::now() - t0).count();
}

void Simulation::run(const ProgressFn& progress, double progress_interval_s) {
  Impl& m = *impl_;
  if (!done() && !m.status.complete) m.status.stop_reason.clear();  // resuming after a stop
  auto last = Clock::now();
  // The recent rate's reference: the previous report, or where this call began (a resumed run's average
  // includes the earlier segments, whose machine and load may have been other).
  std::uint64_t last_particle_steps = m.sys->particle_steps();
  double last_wall_s = m.wall_time_s;
  const double total = std::max(m.info.estimated_simulated_time_s, m.info.dt_s);
  while (!done()) {
    const auto t0 = Clock::now();
    try {
      for (int k = 0; k < 50 && !done(); ++k) m.step_once();
    } catch (...) {
      m.wall_time_s += std::chrono::duration<double>(Clock::now() - t0).count();
      throw;
    }
    const auto t1 = Clock::now();
    m.wall_time_s += std::chrono::duration<double>(t1 - t0).count();
    if (progress && (std::chrono::duration<double>(t1 - last).count() >= progress_interval_s || done())) {
      last = t1;
      Progress p;
      p.stage = m.stage;
      p.stage_start_time_s = m.stage_start_s;
      p.stage_start_step = m.stage_start_step;
      p.time_s = m.sys->time_s();
      p.steps = m.sys->steps_done();
      p.particles = m.sys->particles().size();
      p.kinetic_energy_j = m.sys->kinetic_energy_j();
      p.asleep = m.sys->asleep_count();
      p.overall_fraction = std::min(1.0, p.time_s / total);
      const std::uint64_t particle_steps = m.sys->particle_steps();
      p.particle_steps_per_s = m.wall_time_s > 0 ? static_cast<double>(particle_steps) / m.wall_time_s : 0.0;
      const double recent_wall_s = m.wall_time_s - last_wall_s;
      p.recent_particle_steps_per_s =
          recent_wall_s > 0 ? static_cast<double>(particle_steps - last_particle_steps) / recent_wall_s : 0.0;
      last_particle_steps = particle_steps;
      last_wall_s = m.wall_time_s;
      p.eta_s =
          p.overall_fraction > 0 ? m.wall_time_s * (1.0 - p.overall_fraction) / p.overall_fraction : 0.0;
      if (m.stage == Stage::Spread && !m.tool_bodies.empty()) {
        const ToolSpec& ts = m.spec.tools.front();
        p.stage_fraction = std::clamp(
            (m.sys->walls()[m.tool_bodies.front()].centre.x - ts.start_x_m) / (ts.end_x_m - ts.start_x_m),
            0.0, 1.0);
      }
      if (!progress(p)) {
        mark_stopped("stopped");
        return;
      }
    }
  }
}

void Simulation::mark_stopped(const std::string& reason) {
  impl_->status.complete = false;
  impl_->status.stop_reason = reason;
}

const PileCheck& Simulation::pile_check() const { return impl_->pile; }
double Simulation::overlap_max_run() const {
  return std::max(impl_->overlap_max_run, impl_->sys->max_overlap_fraction());
}

// One classification (the rule tool_and_detached) gives the flags of every rule: the rule tool marks the same
// particles on the tool, and "none" keeps all.
LayerSample Simulation::layer_sample() const {
  const Impl& m = *impl_;
  return make_layer_sample(m.sys->particles(), m.layer_membership(LayerExclusion::ToolAndDetached),
                           m.sys->time_s());
}

Simulation::LayerReport Simulation::evaluate_layer() const {
  return evaluate_layer_sample(impl_->device, layer_sample(), impl_->spec);
}

// ---- the result files: write_result's parts, one per output group ----

namespace {

// The summary, written as /summary attributes of result.h5 and as summary.json (the same keys and values;
// booleans are 0/1 integers in HDF5). The entries keep their order: it is the order of both files.
using SummaryValue = std::variant<double, std::int64_t, bool, std::string>;

struct SummaryEntries {
  std::vector<std::pair<std::string, SummaryValue>> entries;
  void put(const char* key, SummaryValue v) { entries.emplace_back(key, std::move(v)); }
};

SummaryValue as_count(std::uint64_t v) { return SummaryValue(static_cast<std::int64_t>(v)); }

// This process's peak resident set size (getrusage reports KiB on Linux); 0 where it cannot tell.
std::uint64_t peak_resident_bytes() {
  rusage u{};
  if (::getrusage(RUSAGE_SELF, &u) != 0 || u.ru_maxrss < 0) return 0;
  return static_cast<std::uint64_t>(u.ru_maxrss) * 1024u;
}

// What the summary is made of (write_result gathers it once: the layer evaluation is not cheap).
struct ResultInputs {
  const SceneSpec& spec;
  const SceneInfo& info;
  const RunScalars& run;
  const System& sys;
  const Device& device;
  double wall_time_s;
  bool timers_cover_whole_run;
  bool counts_cover_whole_run;
  std::uint64_t peak_rss_bytes;  // the run's (all its segments' when the counts cover it)
  const Simulation::LayerReport& layer;
  double mass_on_tool_kg;  // particles touching or within the adhesion reach of a tool surface
  const OverlapStatistics& overlaps;
};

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
  e.put("powder_laid_per_area_m", field.mean_effective_depth_m);
  e.put("nominal_gap_m", gap_m);
  e.put("packing_fraction_nominal_gap", field.mean_effective_depth_m / gap_m);
}

void put_run_progress(SummaryEntries& e, const ResultInputs& in) {
  const System& sys = in.sys;
  const ParticleStore& p = sys.particles();
  // The particles integrated, summed over the steps (not today's count times the steps: powder leaves).
  const double pss = in.wall_time_s > 0 ? static_cast<double>(sys.particle_steps()) / in.wall_time_s : 0.0;
  e.put("wall_time_s", in.wall_time_s);
  e.put("particle_steps", as_count(sys.particle_steps()));
  e.put("particle_steps_per_s", pss);
  e.put("time_step_s", in.info.dt_s);
  e.put("critical_time_step_s", in.info.dt_critical_s);
  e.put("normal_law", std::string(normal_law_name(in.info.features.normal_law)));
  // Which pair loop ran (the same trajectory either way): the SIMD lanes, or the scalar loop that the Hertz
  // law and scenes of several materials keep.
  e.put("pair_kernel", std::string(sys.pair_lanes() ? "simd_lanes" : "scalar"));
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
void put_layer_exclusion(SummaryEntries& e, const LayerReport& layer, const std::string& exclude) {
  e.put("layer_exclusion", exclude);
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
  // The counts and maxima cover the whole run across resumes (a checkpoint carries them); after a resume from
  // an older build's checkpoint they are the segments' since then, and counts_cover_whole_run says so.
  e.put("counts_cover_whole_run", in.counts_cover_whole_run);
  e.put("neighbor_rebuilds", as_count(in.sys.rebuilds()));
  // removals between rebuilds (no search: the survivors keep the list)
  e.put("removal_compactions", as_count(in.sys.removal_compactions()));
  // What sizes the memory: the listed pairs (about 140 B each) now and at most, and the peak resident set.
  e.put("listed_pairs", as_count(in.sys.pair_count()));
  e.put("listed_pairs_max", as_count(in.sys.pair_count_max()));
  e.put("peak_rss_bytes", as_count(in.peak_rss_bytes));
}

void put_timings(SummaryEntries& e, const ResultInputs& in) {
  // Wall-clock seconds per part of the step, over the whole run (a resumed run's checkpoint carries them; one
  // of an older build did not: then they are the segments' since that resume, and the flag says so).
  e.put("timers_cover_whole_run", in.timers_cover_whole_run);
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
  f.write_attribute_string("/field", "method", packing.method);
  f.write_attribute_string("/field", "bin_height", packing.bin_height);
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

void Simulation::write_result(const std::string& dir) const {
  const Impl& m = *impl_;
  std::filesystem::create_directories(dir);
  const LayerSample sample = layer_sample();
  const LayerReport layer = evaluate_layer_sample(m.device, sample, m.spec);
  const System& sys = *m.sys;
  const double mass_on_tool = sample.tool.on_tool_mass_kg;  // classify_layer's, under the rule tool too
  const OverlapStatistics overlaps = sys.overlap_statistics();
  const ResultInputs in{m.spec,
                        m.info,
                        m.run,
                        sys,
                        m.device,
                        m.wall_time_s,
                        m.timers_cover_whole_run,
                        m.counts_cover_whole_run,
                        std::max(m.peak_rss_before_bytes, peak_resident_bytes()),
                        layer,
                        mass_on_tool,
                        overlaps};

  H5File f = H5File::create(dir + "/result.h5");
  const JsonObject summary = write_summary_group(f, summary_entries(in), m.spec.source_text);
  write_field_group(f, layer.field, m.spec.packing, sys.removed_mass_kg(), mass_on_tool);
  write_final_particles_group(f, sys.particles());
  write_layer_flags(f, "/particles/final", sample.on_tool, sample.in_layer_tool_and_detached,
                    sample.tool_and_detached);
  write_tools_group(f, m.series);
  write_removal_log(f, "/removed", sys.removed());
  // /snapshots/<k>: the particles every output.snapshot_interval, with particles.xdmf to open them in
  // ParaView, and the layer's flags at that time.
  for (std::size_t k = 0; k < m.snapshots.size(); ++k) {
    const Impl::Snapshot& s = m.snapshots[k];
    const std::string g = "/snapshots/" + std::to_string(k);
    write_particle_snapshot(f, g, s.time_s, s.position, s.radius, s.velocity, s.id);
    if (s.on_tool.size() == s.id.size())
      write_layer_flags(f, g, s.on_tool, s.in_layer_tool_and_detached, s.excluded);
  }
  f.commit();
  if (!m.snapshots.empty()) write_particle_series_xdmf_for(dir + "/particles.xdmf", dir + "/result.h5");
  write_layer_file(dir + "/layer.h5", sample, m.spec, "final");
  summary.write(dir + "/summary.json");
}

// ---- checkpoint support: the Impl state out and in (the file itself is runtime/run/checkpoint.cpp) ----

SimulationState Simulation::export_state() const {
  SimulationState s = export_run_state();
  s.particles = impl_->sys->particles();
  s.pair_history = impl_->sys->export_pair_history();
  return s;
}

SimulationState Simulation::export_run_state() const {
  const Impl& m = *impl_;
  const System& sys = *m.sys;
  SimulationState s;
  s.scene_text = m.spec.source_text;
  s.scene_source = m.spec.source_path;
  s.dt_s = m.info.dt_s;
  s.particles_initial = m.info.particles;
  s.state_hash = sys.state_hash();
  s.time_s = sys.time_s();
  s.steps = sys.steps_done();
  s.removed = sys.removed();
  s.wall_history = sys.export_wall_history();
  s.list = sys.list_reference();
  s.list_present = true;
  s.freeze = m.spec.numerics.freeze;
  s.run = m.run;
  s.run.status.wall_time_s = m.wall_time_s;
  s.timers.present = true;
  s.timers.cover_whole_run = m.timers_cover_whole_run;
  s.timers.parts = sys.timers();
  s.timers.kernels = m.device.kernel_times();
  s.timers.particle_steps = sys.particle_steps();
  s.timers.counts_present = true;
  s.timers.counts_cover_whole_run = m.counts_cover_whole_run;
  s.timers.rebuilds = sys.rebuilds();
  s.timers.removal_compactions = sys.removal_compactions();
  s.timers.listed_pairs_max = sys.pair_count_max();
  s.timers.peak_rss_bytes = std::max(m.peak_rss_before_bytes, peak_resident_bytes());
  for (const WallBody& w : sys.walls()) {
    s.wall_motion_start_s.push_back(w.motion_start_s);
    s.wall_enabled.push_back(w.enabled ? 1 : 0);
    s.skin_states.push_back(w.skin ? w.skin->save_state() : std::vector<double>{});
  }
  s.series = m.series;
  for (const Impl::Snapshot& snap : m.snapshots)
    s.snapshots.push_back({snap.time_s, snap.position, snap.velocity, snap.radius, snap.id, snap.on_tool,
                           snap.in_layer_tool_and_detached, snap.excluded});
  return s;
}

void Simulation::import_state(SimulationState s) {
  Impl& m = *impl_;
  auto refuse = [](const std::string& why) {
    throw CheckpointError("checkpoint does not fit this scene: " + why);
  };
  if (s.scene_text != m.spec.source_text) refuse("the scene text differs");
  if (s.dt_s != m.info.dt_s) refuse("the time step differs (the scene was changed after parsing?)");
  if (s.particles_initial != m.info.particles) refuse("the initial particle count differs");
  // (from_checkpoint gives the spec the run's freeze; a simulation built here from the scene may differ)
  if (s.freeze.value_or(m.spec.numerics.freeze_set && m.spec.numerics.freeze) != m.spec.numerics.freeze)
    refuse(std::string("its run had the freeze ") + (m.spec.numerics.freeze ? "off" : "on") +
           " (numerics.freeze; its default changed in 2026-12), this simulation has it " +
           (m.spec.numerics.freeze ? "on" : "off"));
  if (s.wall_motion_start_s.size() != m.sys->walls().size() ||
      s.wall_enabled.size() != m.sys->walls().size() || s.series.size() != m.series.size())
    refuse("the number of wall bodies differs");
  if (s.run.stage < Stage::Fill || s.run.stage > Stage::Done) refuse("unknown stage");
  for (std::uint32_t mat : s.particles.material)
    if (mat >= m.spec.materials.size()) refuse("a particle's material index is out of range");
  auto& walls = m.sys->mutable_walls();
  for (std::size_t b = 0; b < walls.size(); ++b) {
    walls[b].motion_start_s = s.wall_motion_start_s[b];
    walls[b].enabled = s.wall_enabled[b] != 0;
    const bool has_state = b < s.skin_states.size() && !s.skin_states[b].empty();
    if (walls[b].skin.get() != nullptr) {
      if (!has_state) refuse("the flexible roller's skin state is missing");
      try {
        walls[b].skin->load_state(s.skin_states[b]);
      } catch (const std::invalid_argument& e) {
        refuse(e.what());
      }
    } else if (has_state) {
      refuse("a skin state for a rigid body");
    }
  }
  const std::size_t saved_particles = s.particles.size();  // before the table moves into the system
  try {
    m.sys->import_state(std::move(s.particles), s.time_s, s.steps, s.removed, std::move(s.pair_history),
                        s.wall_history,
                        s.list_present ? &s.list : nullptr);  // also updates the wall poses to time_s
  } catch (const std::invalid_argument& e) {
    refuse(e.what());
  }
  m.run = s.run;
  m.wall_time_s = s.run.status.wall_time_s;
  m.timers_cover_whole_run = s.timers.present && s.timers.cover_whole_run;
  if (s.timers.present) {
    m.sys->restore_timers(s.timers.parts);
    m.device.restore_kernel_times(s.timers.kernels);
  }
  // An older build's checkpoint has no particle-steps: the estimate is exact unless powder left before it.
  m.sys->restore_particle_steps(s.timers.present && s.timers.particle_steps_present
                                    ? s.timers.particle_steps
                                    : s.steps * static_cast<std::uint64_t>(saved_particles));
  const bool counts = s.timers.present && s.timers.counts_present;
  m.counts_cover_whole_run = counts && s.timers.counts_cover_whole_run;
  if (counts) {
    m.sys->restore_counters(s.timers.rebuilds, s.timers.removal_compactions, s.timers.listed_pairs_max);
    m.peak_rss_before_bytes = s.timers.peak_rss_bytes;
  }
  m.sys->set_freeze_active(freeze_stage(m.stage));
  m.series = s.series;
  m.snapshots.clear();
  for (const SimulationState::Snapshot& snap : s.snapshots)
    m.snapshots.push_back({snap.time_s, snap.position, snap.velocity, snap.radius, snap.id, snap.on_tool,
                           snap.in_layer_tool_and_detached, snap.excluded});
  if (m.sys->state_hash() != s.state_hash)
    throw CheckpointError("checkpoint is inconsistent: the restored state's hash differs from the saved one");
}

// Checkpoints: the file format is runtime/run/checkpoint; these check the scene and carry the state.
void Simulation::write_checkpoint(const std::string& path) const {
  const System& sys = *impl_->sys;
  const std::vector<PairHistorySlot> order = sys.pair_history_order();
  const CheckpointTables live{&sys.particles(), order.size(),
                              [&](std::size_t k) { return sys.pair_history_record(order[k]); }};
  write_checkpoint_file(path, export_run_state(), live);
}

void Simulation::load_checkpoint(const std::string& path) {
  SimulationState s = read_checkpoint_file(path);
  if (scene_text_hash(s.scene_text) != scene_text_hash(spec().source_text))
    throw CheckpointError("checkpoint " + path + " belongs to another scene (scene hash differs)");
  try {
    import_state(std::move(s));
  } catch (const CheckpointError& e) {
    throw CheckpointError("checkpoint " + path + ": " + e.what());
  }
}

std::unique_ptr<Simulation> Simulation::from_checkpoint(const std::string& path, int threads,
                                                        const std::vector<std::string>& max_time_overrides) {
  SimulationState s = read_checkpoint_file(path);
  std::string text;
  std::vector<std::string> overrides;
  split_scene_source(s.scene_text, &text, &overrides);
  SceneSpec spec;
  try {
    spec = parse_scene_string(text, s.scene_source, overrides);
  } catch (const std::exception& e) {
    throw CheckpointError("checkpoint " + path + ": its scene no longer parses: " + e.what());
  }
  if (spec.source_text != s.scene_text)
    throw CheckpointError("checkpoint " + path + ": its scene text cannot be rebuilt from the stored source");
  if (!max_time_overrides.empty()) {
    // A later stop is the one change a resume may make: stages.max_time decides only where the run ends, so
    // the run goes on bitwise as one started with the later limit would. The scene text records it as one
    // more override (the next checkpoint and the result carry it).
    for (const std::string& o : max_time_overrides) {
      const std::string key = o.substr(0, o.find('='));
      const std::size_t b = key.find_first_not_of(" \t"), e = key.find_last_not_of(" \t");
      if (b == std::string::npos || key.substr(b, e - b + 1) != "stages.max_time")
        throw SceneError("error: --set " + o +
                         ": a resume can change stages.max_time only (the scene comes from the checkpoint)");
      overrides.push_back(o);
    }
    if (s.run.stage == Stage::Done)
      throw SceneError("error: --set stages.max_time: checkpoint " + path +
                       " was written at the run's end (" + s.run.status.stop_reason +
                       "): there is no checkpoint before the stop to go on from");
    spec = parse_scene_string(text, s.scene_source, overrides);
    if (!(spec.stages.max_time_s > s.time_s))
      throw SceneError("error: stages.max_time: " + keys::with_unit(spec.stages.max_time_s, dim::time) +
                       " is not after the checkpoint's time " + keys::with_unit(s.time_s, dim::time) +
                       " (allowed: > " + keys::with_unit(s.time_s, dim::time) + ")");
    s.scene_text = spec.source_text;
  }
  // A checkpoint continues the run it came from, the freeze as that run had it whatever this build's default
  // (on since session 17, 2026-12-24; a checkpoint without the record comes from before, when it was off).
  spec.numerics.freeze = s.freeze.value_or(spec.numerics.freeze_set && spec.numerics.freeze);
  auto sim = std::make_unique<Simulation>(std::move(spec), threads);
  try {
    sim->import_state(std::move(s));
  } catch (const CheckpointError& e) {
    throw CheckpointError("checkpoint " + path + ": " + e.what());
  }
  return sim;
}

}  // namespace spreadsim
