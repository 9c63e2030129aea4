// The material-pair table: ContactParams for every pair of materials and for every material against a wall
// surface (the mixing rules), which terms a scene needs (the feature rule) and the stable time step from the
// stiffest contact (physics.md section 6). Simulation's set-up and the tests' fixture both build their models
// here.
#pragma once
#include <string>
#include <vector>

#include "kernels/laws/contact.hpp"
#include "runtime/engine/walls.hpp"
#include "runtime/scene/scene_spec.hpp"

namespace spreadsim {

// Scene-wide contact settings (not per material).
struct ContactSettings {
  NormalLaw normal_law = NormalLaw::Linear;
  double adhesion_cutoff_gap_m = 0.0;
  bool tension_cutoff = true;
};

// Two particle materials. Mixing rules (physics.md has one powder material; these are spreadsim's documented
// reading for mixtures): springs in series (harmonic mean) for k_n, arithmetic means for nu, e, mu, mu_r,
// geometric means (Berthelot) for gamma and A; Hertz: E* and G* of the two bodies' own constants.
ContactParams pair_contact_params(const MaterialSpec& a, const MaterialSpec& b, const ContactSettings& s);
// A wall surface against a particle material: the material's stiffness and Poisson ratio, the surface's
// friction, rolling friction, surface energy and (optionally) restitution; R = r_i in the adhesion law.
// Hertz: a wall of the surface's Young's modulus and Poisson ratio, by default the material's own.
ContactParams wall_contact_params(const MaterialSpec& m, const SurfaceSpec& surface,
                                  const ContactSettings& s);

// [a * n + b] for n materials.
std::vector<ContactParams> material_pair_table(const std::vector<MaterialSpec>& materials,
                                               const ContactSettings& s);
// [material] against one surface (WallBody::params).
std::vector<ContactParams> wall_contact_table(const std::vector<MaterialSpec>& materials,
                                              const SurfaceSpec& surface, const ContactSettings& s);

// The feature rule: only the terms some pair or wall needs (friction, rolling friction, adhesion > 0).
Features features_in_use(NormalLaw law, const std::vector<ContactParams>& pair_table,
                         const std::vector<WallBody>& bodies);
// "normal" (with the law's name for a law other than the linear one), then the optional terms in use.
std::vector<std::string> contact_term_names(Features f);

// dt_crit = 0.75 f sqrt(m_min / k_max), f = 0.22 with tangential contact, 0.34 without. k_max: the largest
// stiffness of any pair or wall under the scene's law (linear: k_n; Hertz: S_n at the deepest overlap of the
// lightest particle hitting a wall at the scene's fastest speed, `impact`).
struct TimeStepLimit {
  double dt_critical_s = 0.0;
  double k_max_n_m = 0.0;
  double factor = 0.0;  // f
  ImpactScale impact;
};
TimeStepLimit critical_time_step(Features f, const std::vector<ContactParams>& pair_table,
                                 const std::vector<WallBody>& bodies, const ImpactScale& impact);

}  // namespace spreadsim
