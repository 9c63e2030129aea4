#include "runtime/run/simulation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <sstream>

#include "runtime/analysis/layer_membership.hpp"
#include "runtime/engine/fem_skin.hpp"
#include "runtime/run/checkpoint.hpp"
#include "runtime/run/layer_file.hpp"
#include "runtime/run/result_file.hpp"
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
  // The run's record beyond the System (the stage clock, the status, the series, the snapshots): one value,
  // which a checkpoint's SimulationState is (export and import copy it).
  RunRecord record;
  std::vector<std::size_t> tool_bodies;  // indices of the tools among the walls
  std::vector<std::size_t> fill_bodies;  // containment walls used during the fill only
  std::size_t piston_body = SIZE_MAX;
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
    record.series.push_back(s);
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
  model.mixed_pair_lanes = num.mixed_pair_precision;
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
  record.run.stage = s;
  record.run.stage_start_s = sys->time_s();
  record.run.stage_start_step = sys->steps_done();
  auto& bodies = sys->mutable_walls();
  if (s == Stage::Piston) {
    for (std::size_t b : fill_bodies) bodies[b].enabled = false;
    if (piston_body != SIZE_MAX) bodies[piston_body].motion_start_s = record.run.stage_start_s;
  }
  if (s == Stage::Spread || s == Stage::FixedSteps)  // the stage that moves the tools
    for (std::size_t b : tool_bodies) bodies[b].motion_start_s = record.run.stage_start_s;
  if (s != Stage::Done)
    sys->set_freeze_active(freeze_stage(s));  // Done keeps the sleepers' flags for the output
  for (auto& b : bodies) b.update_pose(sys->time_s());
  if (s == Stage::Done) sys->remove_escaped();  // the final particle set must not depend on rebuild timing
  sys->bodies_changed();                        // bodies were switched on or off: the wall candidates change
}

// Whether the powder was at rest when the settle ended, or the stage ran out of time with it moving: a
// pile that is still falling when the piston starts is not the scene's pile.
void Simulation::Impl::record_settle_end() {
  record.run.settle_end_kinetic_energy_j = sys->kinetic_energy_j();
  record.run.settle_end_speed_rms_m_s = speed_rms(record.run.settle_end_kinetic_energy_j);
  if (!settle_at_rest(sys->time_s() - record.run.stage_start_s))
    record.run.settle_ended_by = "max_time";
  else
    record.run.settle_ended_by = spec.stages.settle_speed_rms_m_s ? "speed_rms" : "kinetic_energy";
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
  const double t = sys->time_s() - record.run.stage_start_s;
  switch (record.run.stage) {
    case Stage::FixedSteps:
      return static_cast<double>(sys->steps_done() - record.run.stage_start_step) >= *spec.stages.fixed_steps;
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
  if (t + 1e-15 >= record.run.next_sample_s) {
    const auto& loads = sys->wall_loads();
    const auto& bodies = sys->walls();
    for (std::size_t b = 0; b < bodies.size(); ++b) {
      record.series[b].time_s.push_back(t);
      record.series[b].force_n.push_back(loads[b].force);
      record.series[b].torque_nm.push_back(loads[b].torque);
      record.series[b].position_m.push_back(bodies[b].centre);
    }
    record.run.next_sample_s = t + spec.output.tool_force_interval_s;
  }
  if (spec.output.snapshot_interval_s > 0.0 && t + 1e-15 >= record.run.next_snapshot_s) {
    const ParticleStore& p = sys->particles();
    ParticleSnapshot s{t, p.position, p.velocity, p.radius, {}, {}, {}, {}, {}};
    s.id.assign(p.id.begin(), p.id.end());
    // classified now, so that `spreadsim measure --snapshot K` can apply every exclusion rule later
    LayerMembership lm = layer_membership(LayerExclusion::ToolAndDetached);
    s.on_tool = std::move(lm.on_tool);
    s.in_layer_tool_and_detached = std::move(lm.in_layer);
    s.excluded = {lm.on_tool_count, lm.detached_count, lm.on_tool_mass_kg, lm.detached_mass_kg};
    for (const WallBody& b : sys->walls()) s.bodies.push_back({b.name, b.centre, b.angle});
    record.snapshots.push_back(std::move(s));
    record.run.next_snapshot_s = t + spec.output.snapshot_interval_s;
  }
}

void Simulation::Impl::step_once() {
  // The tool loads are summed only on the steps whose loads sample() takes: the time after the step is the
  // time the step will compute (time + dt, the same addition), tested as sample() tests it.
  sys->set_record_loads(sys->time_s() + sys->model().dt_s + 1e-15 >= record.run.next_sample_s);
  sys->step();
  sample();
  // The pile must still exist when the tool's contact line passes the end of the quality window.
  if (record.run.stage == Stage::Spread && !record.run.pile.checked && !tool_bodies.empty() &&
      sys->walls()[tool_bodies.front()].centre.x >= window_end_x)
    check_pile();
  if ((sys->steps_done() - record.run.stage_start_step) % kCheckEvery == 0)
    record.run.overlap_max_run = std::max(record.run.overlap_max_run, sys->max_overlap_fraction());
  if ((sys->steps_done() - record.run.stage_start_step) % kCheckEvery == 0 ||
      record.run.stage == Stage::FixedSteps || record.run.stage == Stage::Spread) {
    if (sys->time_s() >= spec.stages.max_time_s) {
      record.run.status.stop_reason =
          std::string("max_time reached in stage ") + stage_name(record.run.stage);  // where it stopped
      record.run.stage = Stage::Done;
      return;
    }
    while (record.run.stage != Stage::Done && stage_finished()) {
      switch (record.run.stage) {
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
    if (record.run.stage == Stage::Done && record.run.status.stop_reason.empty()) {
      record.run.status.complete = true;
      record.run.status.stop_reason = "complete";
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
  record.run.pile = PileCheck{};
  record.run.pile.checked = true;
  record.run.pile.time_s = sys->time_s();
  record.run.pile.contact_x_m = contact_x;
  for (std::uint32_t i : by_id)
    if (lm.in_layer[i] && p.position[i].x > contact_x) {
      ++record.run.pile.particles;
      record.run.pile.solid_volume_m3 += 4.0 / 3.0 * kPi * p.radius[i] * p.radius[i] * p.radius[i];
    }
  record.run.pile.needed_volume_m3 =
      spec.tools.front().gap_m * spec.geometry.width_y_m * spec.packing.pile_margin_length_m * 0.5;
  record.run.status.pile_exhausted = record.run.pile.solid_volume_m3 < record.run.pile.needed_volume_m3;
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
Stage Simulation::stage() const { return impl_->record.run.stage; }
const System& Simulation::system() const { return *impl_->sys; }
void Simulation::set_awake_lists(bool on) { impl_->sys->set_awake_lists(on); }
const std::vector<ToolSeries>& Simulation::tool_series() const { return impl_->record.series; }
const RunStatus& Simulation::status() const { return impl_->record.run.status; }

void Simulation::advance_steps(std::uint64_t steps) {
  const auto t0 = Clock::now();
  for (std::uint64_t s = 0; s < steps && !done(); ++s) impl_->step_once();
  impl_->record.run.status.wall_time_s += std::chrono::duration<double>(Clock::now() - t0).count();
}

void Simulation::advance_time(double seconds) {
  const double end = impl_->sys->time_s() + seconds;
  const auto t0 = Clock::now();
  while (!done() && impl_->sys->time_s() < end - 0.5 * impl_->info.dt_s) impl_->step_once();
  impl_->record.run.status.wall_time_s += std::chrono::duration<double>(Clock::now() - t0).count();
}

void Simulation::run(const ProgressFn& progress, double progress_interval_s) {
  Impl& m = *impl_;
  double& wall_s = m.record.run.status.wall_time_s;  // the run's, all its segments
  if (!done() && !m.record.run.status.complete)
    m.record.run.status.stop_reason.clear();  // resuming after a stop
  auto last = Clock::now();
  // The recent rate's reference: the previous report, or where this call began (a resumed run's average
  // includes the earlier segments, whose machine and load may have been other).
  std::uint64_t last_particle_steps = m.sys->particle_steps();
  double last_wall_s = wall_s;
  const double total = std::max(m.info.estimated_simulated_time_s, m.info.dt_s);
  while (!done()) {
    const auto t0 = Clock::now();
    try {
      for (int k = 0; k < 50 && !done(); ++k) m.step_once();
    } catch (...) {
      wall_s += std::chrono::duration<double>(Clock::now() - t0).count();
      throw;
    }
    const auto t1 = Clock::now();
    wall_s += std::chrono::duration<double>(t1 - t0).count();
    if (progress && (std::chrono::duration<double>(t1 - last).count() >= progress_interval_s || done())) {
      last = t1;
      Progress p;
      p.stage = m.record.run.stage;
      p.stage_start_time_s = m.record.run.stage_start_s;
      p.stage_start_step = m.record.run.stage_start_step;
      p.time_s = m.sys->time_s();
      p.steps = m.sys->steps_done();
      p.particles = m.sys->particles().size();
      p.kinetic_energy_j = m.sys->kinetic_energy_j();
      p.asleep = m.sys->asleep_count();
      p.overall_fraction = std::min(1.0, p.time_s / total);
      const std::uint64_t particle_steps = m.sys->particle_steps();
      p.particle_steps_per_s = wall_s > 0 ? static_cast<double>(particle_steps) / wall_s : 0.0;
      const double recent_wall_s = wall_s - last_wall_s;
      p.recent_particle_steps_per_s =
          recent_wall_s > 0 ? static_cast<double>(particle_steps - last_particle_steps) / recent_wall_s : 0.0;
      last_particle_steps = particle_steps;
      last_wall_s = wall_s;
      p.eta_s = p.overall_fraction > 0 ? wall_s * (1.0 - p.overall_fraction) / p.overall_fraction : 0.0;
      if (m.record.run.stage == Stage::Spread && !m.tool_bodies.empty()) {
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
  impl_->record.run.status.complete = false;
  impl_->record.run.status.stop_reason = reason;
}

const PileCheck& Simulation::pile_check() const { return impl_->record.run.pile; }
double Simulation::overlap_max_run() const {
  return std::max(impl_->record.run.overlap_max_run, impl_->sys->max_overlap_fraction());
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

void Simulation::write_result(const std::string& dir) const {
  const Impl& m = *impl_;
  std::filesystem::create_directories(dir);
  const LayerSample sample = layer_sample();
  const LayerReport layer = evaluate_layer_sample(m.device, sample, m.spec);
  const System& sys = *m.sys;
  const double mass_on_tool = sample.tool.on_tool_mass_kg;  // classify_layer's, under the rule tool too
  const OverlapStatistics overlaps = sys.overlap_statistics();
  const ResultInputs in{m.spec, m.info,       m.record.run,
                        sys,    m.device,     std::max(m.peak_rss_before_bytes, peak_resident_bytes()),
                        layer,  mass_on_tool, overlaps};
  write_result_files(dir, in, sample, m.record.series, m.record.snapshots);
}

// ---- checkpoint support: the state out and in (the file itself is runtime/run/checkpoint.cpp) ----

SimulationState Simulation::export_state() const {
  SimulationState s = export_run_state();
  s.particles = impl_->sys->particles();
  s.pair_history = impl_->sys->export_pair_history();
  return s;
}

// The run's record is copied whole; the System's state comes through its export interface.
SimulationState Simulation::export_run_state() const {
  const Impl& m = *impl_;
  const System& sys = *m.sys;
  SimulationState s;
  static_cast<RunRecord&>(s) = m.record;
  s.scene_text = m.spec.source_text;
  s.scene_source = m.spec.source_path;
  s.dt_s = m.info.dt_s;
  s.particles_initial = m.info.particles;
  s.freeze = m.spec.numerics.freeze;
  s.state_hash = sys.state_hash();
  s.time_s = sys.time_s();
  s.steps = sys.steps_done();
  s.removed = sys.removed();
  s.wall_history = sys.export_wall_history();
  s.list = sys.list_reference();
  for (const WallBody& w : sys.walls()) {
    s.wall_motion_start_s.push_back(w.motion_start_s);
    s.wall_enabled.push_back(w.enabled ? 1 : 0);
    s.skin_states.push_back(w.skin ? w.skin->save_state() : std::vector<double>{});
  }
  s.timers.parts = sys.timers();
  s.timers.kernels = m.device.kernel_times();
  s.timers.particle_steps = sys.particle_steps();
  s.timers.rebuilds = sys.rebuilds();
  s.timers.removal_compactions = sys.removal_compactions();
  s.timers.listed_pairs_max = sys.pair_count_max();
  s.timers.peak_rss_bytes = std::max(m.peak_rss_before_bytes, peak_resident_bytes());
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
  if (s.freeze != m.spec.numerics.freeze)
    refuse(std::string("its run had the freeze ") + (s.freeze ? "on" : "off") +
           " (numerics.freeze), this simulation has it " + (m.spec.numerics.freeze ? "on" : "off"));
  if (s.wall_motion_start_s.size() != m.sys->walls().size() ||
      s.wall_enabled.size() != m.sys->walls().size() || s.series.size() != m.record.series.size())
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
  // The freeze as the saved stage runs it, switched before the particles are replaced: switching it off
  // wakes every sleeper, which must touch the old table only. (Switched after, it woke the restored
  // sleepers of a run saved at its end, where the freeze keeps its flags for the output, whenever this
  // simulation's own stage ran the freeze: tiny.toml's fixed steps. The other stages that have it off have
  // no sleepers.)
  m.sys->set_freeze_active(freeze_stage(s.run.stage));
  try {
    m.sys->import_state(std::move(s.particles), s.time_s, s.steps, s.removed, std::move(s.pair_history),
                        s.wall_history, &s.list);  // also updates the wall poses to time_s
  } catch (const std::invalid_argument& e) {
    refuse(e.what());
  }
  m.sys->restore_timers(s.timers.parts);
  m.device.restore_kernel_times(s.timers.kernels);
  m.sys->restore_particle_steps(s.timers.particle_steps);
  m.sys->restore_counters(s.timers.rebuilds, s.timers.removal_compactions, s.timers.listed_pairs_max);
  m.peak_rss_before_bytes = s.timers.peak_rss_bytes;
  m.record = std::move(static_cast<RunRecord&>(s));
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
  // A checkpoint continues the run it came from, the freeze as that run had it whatever this build's default.
  spec.numerics.freeze = s.freeze;
  auto sim = std::make_unique<Simulation>(std::move(spec), threads);
  try {
    sim->import_state(std::move(s));
  } catch (const CheckpointError& e) {
    throw CheckpointError("checkpoint " + path + ": " + e.what());
  }
  return sim;
}

}  // namespace spreadsim
