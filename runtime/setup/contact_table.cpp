#include "runtime/setup/contact_table.hpp"

#include <algorithm>
#include <cmath>

namespace spreadsim {

ContactParams pair_contact_params(const MaterialSpec& a, const MaterialSpec& b, const ContactSettings& s) {
  const double k =
      2.0 * a.stiffness_n_per_m * b.stiffness_n_per_m / (a.stiffness_n_per_m + b.stiffness_n_per_m);
  ContactLawInput in;
  in.stiffness_n_per_m = k;
  in.poisson_ratio = 0.5 * (a.poisson_ratio + b.poisson_ratio);
  in.restitution = 0.5 * (a.restitution + b.restitution);
  in.friction = 0.5 * (a.friction + b.friction);
  in.rolling_friction = 0.5 * (a.rolling_friction + b.rolling_friction);
  in.surface_energy_j_m2 =
      std::sqrt(std::max(0.0, a.surface_energy_j_m2) * std::max(0.0, b.surface_energy_j_m2));
  in.hamaker_j = std::sqrt(a.hamaker_j * b.hamaker_j);
  in.adhesion_cutoff_gap_m = s.adhesion_cutoff_gap_m;
  in.tension_cutoff = s.tension_cutoff;
  in.effective_young_pa =
      hertz_effective_young(a.young_modulus_pa, a.poisson_ratio, b.young_modulus_pa, b.poisson_ratio);
  in.effective_shear_pa =
      hertz_effective_shear(a.young_modulus_pa, a.poisson_ratio, b.young_modulus_pa, b.poisson_ratio);
  return make_contact_params(in);
}

ContactParams wall_contact_params(const MaterialSpec& m, const SurfaceSpec& surface,
                                  const ContactSettings& s) {
  ContactLawInput in;
  in.stiffness_n_per_m = m.stiffness_n_per_m;
  in.poisson_ratio = m.poisson_ratio;
  in.restitution = surface.restitution.value_or(m.restitution);
  in.friction = surface.friction;
  in.rolling_friction = surface.rolling_friction;
  in.surface_energy_j_m2 = surface.surface_energy_j_m2;
  in.hamaker_j = m.hamaker_j;
  in.adhesion_cutoff_gap_m = s.adhesion_cutoff_gap_m;
  in.tension_cutoff = s.tension_cutoff;
  const double wall_young = surface.young_modulus_pa.value_or(m.young_modulus_pa);
  const double wall_poisson = surface.poisson_ratio.value_or(m.poisson_ratio);
  in.effective_young_pa =
      hertz_effective_young(m.young_modulus_pa, m.poisson_ratio, wall_young, wall_poisson);
  in.effective_shear_pa =
      hertz_effective_shear(m.young_modulus_pa, m.poisson_ratio, wall_young, wall_poisson);
  return make_contact_params(in);
}

std::vector<ContactParams> material_pair_table(const std::vector<MaterialSpec>& materials,
                                               const ContactSettings& s) {
  const std::size_t nm = materials.size();
  std::vector<ContactParams> table(nm * nm);
  for (std::size_t a = 0; a < nm; ++a)
    for (std::size_t b = 0; b < nm; ++b)
      table[a * nm + b] = pair_contact_params(materials[a], materials[b], s);
  return table;
}

std::vector<ContactParams> wall_contact_table(const std::vector<MaterialSpec>& materials,
                                              const SurfaceSpec& surface, const ContactSettings& s) {
  std::vector<ContactParams> row;
  for (const MaterialSpec& m : materials) row.push_back(wall_contact_params(m, surface, s));
  return row;
}

Features features_in_use(NormalLaw law, const std::vector<ContactParams>& pair_table,
                         const std::vector<WallBody>& bodies) {
  Features f{false, false, false, law};
  auto consider = [&](const ContactParams& p) {
    f.tangential = f.tangential || p.mu > 0.0;
    f.rolling = f.rolling || p.mu_r > 0.0;
    f.adhesion = f.adhesion || p.adhesive();
  };
  for (const auto& p : pair_table) consider(p);
  for (const auto& b : bodies)
    for (const auto& p : b.params) consider(p);
  return f;
}

std::vector<std::string> contact_term_names(Features f) {
  std::vector<std::string> terms;
  terms.push_back(f.normal_law == NormalLaw::Linear
                      ? std::string("normal")
                      : "normal (" + std::string(normal_law_name(f.normal_law)) + ")");
  if (f.tangential) terms.push_back("tangential");
  if (f.rolling) terms.push_back("rolling");
  if (f.adhesion) terms.push_back("adhesion");
  return terms;
}

TimeStepLimit critical_time_step(Features f, const std::vector<ContactParams>& pair_table,
                                 const std::vector<WallBody>& bodies, const ImpactScale& impact) {
  TimeStepLimit out;
  out.impact = impact;
  double k_max = 0.0;
  for (const auto& p : pair_table) k_max = std::max(k_max, time_step_stiffness(f.normal_law, p, impact));
  for (const auto& b : bodies)
    for (const auto& p : b.params) k_max = std::max(k_max, time_step_stiffness(f.normal_law, p, impact));
  out.factor = f.tangential ? 0.22 : 0.34;
  out.k_max_n_m = k_max;
  out.dt_critical_s = 0.75 * out.factor * std::sqrt(impact.mass_kg / k_max);
  return out;
}

}  // namespace spreadsim
