// Small helpers for DEM tests: a single-material model and particle construction.
#pragma once
#include <cmath>
#include <numbers>

#include "runtime/engine/system.hpp"
#include "runtime/setup/contact_table.hpp"

namespace spreadsim::testing {

// One material and its walls (of the same friction and adhesion), built by the runtime's own table builder
// (runtime/setup/contact_table: mixing rules and feature rule).
struct LawSettings {
  double k_n = 0.34, poisson = 0.342, restitution = 0.4, mu = 0.4, mu_r = 0.07;
  double gamma = 0.0, hamaker = 40e-20, g_cut = 0.135e-6;
  bool tension_cutoff = true;
  NormalLaw normal_law = NormalLaw::Linear;
  double young_modulus_pa = 0.0;  // Hertz-Mindlin only
};

inline MaterialSpec material_of(const LawSettings& s) {
  MaterialSpec m;
  m.stiffness_n_per_m = s.k_n;
  m.poisson_ratio = s.poisson;
  m.restitution = s.restitution;
  m.friction = s.mu;
  m.rolling_friction = s.mu_r;
  m.surface_energy_j_m2 = s.gamma;
  m.hamaker_j = s.hamaker;
  m.young_modulus_pa = s.young_modulus_pa;
  return m;
}
inline SurfaceSpec surface_of(const LawSettings& s) {
  SurfaceSpec w;
  w.friction = s.mu;
  w.rolling_friction = s.mu_r;
  w.surface_energy_j_m2 = s.gamma;
  return w;
}
inline ContactSettings contact_settings_of(const LawSettings& s) {
  return {s.normal_law, s.g_cut, s.tension_cutoff};
}

// The particle-particle parameters of the material with itself.
inline ContactParams make_params(const LawSettings& s) {
  return pair_contact_params(material_of(s), material_of(s), contact_settings_of(s));
}

inline WallBody floor_wall(const LawSettings& s, double z = 0.0) {
  WallBody w;
  w.name = "floor";
  w.shape = WallShape::PlaneZ;
  w.plane_z = z;
  w.params = wall_contact_table({material_of(s)}, surface_of(s), contact_settings_of(s));
  for (const auto& p : w.params) w.adhesive = w.adhesive || p.adhesive();
  return w;
}

// The features come from the runtime's rule over the pair table and a wall of the same settings.
inline SystemModel make_model(const LawSettings& s, double dt) {
  SystemModel m;
  m.dt_s = dt;
  m.gravity = {0.0, 0.0, 0.0};
  m.pair_params = material_pair_table({material_of(s)}, contact_settings_of(s));
  m.features = features_in_use(s.normal_law, m.pair_params, {floor_wall(s)});
  m.adhesion_reach_m = m.features.adhesion ? s.g_cut : 0.0;
  m.skin_m = 2e-6;
  return m;
}

inline ParticleInit sphere(std::uint64_t id, Vec3 x, double r, Vec3 v = {}, Vec3 w = {},
                           double rho = 4430.0) {
  ParticleInit p;
  p.id = id;
  p.position = x;
  p.velocity = v;
  p.angular_velocity = w;
  p.radius = r;
  p.density = rho;
  return p;
}

inline double sphere_mass(double r, double rho = 4430.0) {
  return rho * 4.0 / 3.0 * std::numbers::pi * r * r * r;
}

// One sphere of radius r resting on the floor at its equilibrium overlap m g / k_n, launched with velocity v
// and spin w; gravity on, dt = contact time / 100.
inline System sphere_on_floor(Device& dev, const LawSettings& s, double r, Vec3 v, Vec3 w) {
  const double m = sphere_mass(r);
  SystemModel model = make_model(s, std::numbers::pi * std::sqrt(m / s.k_n) / 100);
  model.gravity = {0, 0, -9.81};
  ParticleStore p;
  add_particle(p, sphere(1, {0, 0, r - m * 9.81 / s.k_n}, r, v, w));
  return System(dev, model, std::move(p), {floor_wall(s)});
}

}  // namespace spreadsim::testing
