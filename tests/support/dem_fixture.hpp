// Small helpers for DEM tests: a single-material model and particle construction.
#pragma once
#include <cmath>
#include <numbers>

#include "runtime/system.hpp"

namespace spreadsim::testing {

struct LawSettings {
  double k_n = 0.34, poisson = 0.342, restitution = 0.4, mu = 0.4, mu_r = 0.07;
  double gamma = 0.0, hamaker = 40e-20, g_cut = 0.135e-6;
  bool tension_cutoff = true;
};

inline ContactParams make_params(const LawSettings& s) {
  return make_contact_params(s.k_n, s.poisson, s.restitution, s.mu, s.mu_r, s.gamma, s.hamaker, s.g_cut,
                             s.tension_cutoff);
}

inline SystemModel make_model(const LawSettings& s, double dt) {
  SystemModel m;
  m.dt_s = dt;
  m.gravity = {0.0, 0.0, 0.0};
  m.pair_params = single_material_table(make_params(s));
  m.features = {s.mu > 0.0, s.mu_r > 0.0, s.gamma > 0.0};
  m.adhesion_reach_m = s.gamma > 0.0 ? s.g_cut : 0.0;
  m.skin_m = 2e-6;
  return m;
}

inline WallBody floor_wall(const LawSettings& s, double z = 0.0) {
  WallBody w;
  w.name = "floor";
  w.shape = WallShape::PlaneZ;
  w.plane_z = z;
  w.params = {make_params(s)};
  w.adhesive = s.gamma > 0.0;
  return w;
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
