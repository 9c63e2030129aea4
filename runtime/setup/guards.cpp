#include "runtime/setup/guards.hpp"

#include <algorithm>
#include <cmath>

#include "runtime/scene/tool_kinds.hpp"

namespace spreadsim {

void set_removal_bounds(const SceneSpec& spec, const SceneBodies& bodies, SystemModel& model) {
  const GeometrySpec& geo = spec.geometry;
  const bool spreading_scene = !geo.floor_only;
  // Below the piston's lowest wall and beyond the bodies' x range (with room for what a tool pushes out).
  const double z_floor = geo.substrate_z_m - geo.reservoir_depth_m - 3.0 * kWallThickness_m;
  model.keep_lo = {spreading_scene ? bodies.domain_x_lo_m - 1e-3 : -1e300, -1e300, z_floor};
  model.keep_hi = {spreading_scene ? bodies.domain_x_hi_m + 0.5e-3 : 1e300, 1e300, geo.domain_top_z_m};
  if (spreading_scene) {  // past the bed's end and below its surface: fallen off the end
    model.bed_end_x = geo.bed_length_m;
    model.drop_z = geo.substrate_z_m;
    model.reservoir_rear_x = geo.reservoir_x0_m;  // the rear wall's inner face
  }
}

double fastest_body_speed_m_s(const SceneSpec& spec) {
  double v_wall = spec.stages.piston_speed_m_s;
  for (const ToolSpec& t : spec.tools) v_wall = std::max(v_wall, tool_rim_speed(t));
  return v_wall;
}

SceneSpeeds scene_speeds(const SceneSpec& spec, const ParticleStore& particles) {
  const GeometrySpec& geo = spec.geometry;
  SceneSpeeds out;
  out.wall_m_s = fastest_body_speed_m_s(spec);
  double v_init = 0.0;
  for (const Vec3& v : particles.velocity) v_init = std::max(v_init, norm(v));
  // a floor: zero-g scenes still get a guard
  const auto& g_vec = spec.numerics.gravity_m_s2;
  const double g = std::max(norm(Vec3{g_vec[0], g_vec[1], g_vec[2]}), kDefaultGravity_m_s2);
  const double v_fall =
      std::sqrt(2.0 * g * std::max(geo.domain_top_z_m - (geo.substrate_z_m - geo.reservoir_depth_m), 1e-3));
  out.scale_m_s = std::max({out.wall_m_s, v_fall, v_init});
  return out;
}

void set_speed_guard(const SceneSpec& spec, const SceneSpeeds& speeds, SystemModel& model) {
  model.speed_scale_m_s = speeds.scale_m_s;
  model.max_speed_m_s = spec.numerics.max_speed_factor * model.speed_scale_m_s;
}

FreezeModel freeze_model(const SceneSpec& spec, const ParticleStore& particles, double dt_s) {
  const NumericsSpec& num = spec.numerics;
  FreezeModel fz;
  if (!num.freeze) return fz;
  fz.enabled = true;
  fz.speed_m_s = num.freeze_speed_m_s;
  fz.wake_speed_m_s = num.freeze_wake_speed_m_s.value_or(10.0 * num.freeze_speed_m_s);
  fz.check_every = static_cast<std::uint32_t>(num.freeze_check_every);
  const double interval_s = fz.check_every * dt_s;
  fz.quiet_checks =
      static_cast<std::uint32_t>(std::max(1.0, std::ceil(num.freeze_quiet_time_s / interval_s)));
  double r_max = 0.0;
  for (double r : particles.radius) r_max = std::max(r_max, r);
  // The margin a sleeper keeps from every moving body, plus the way the fastest body can go in one interval.
  fz.body_margin_m =
      num.freeze_body_margin_m.value_or(4.0 * r_max) + fastest_body_speed_m_s(spec) * interval_s;
  return fz;
}

}  // namespace spreadsim
