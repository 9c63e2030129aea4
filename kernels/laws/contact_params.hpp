// Parameters of one material pair (particle-particle) or of a particle material against a wall surface,
// precomputed once at set-up so the inner loop never recomputes a logarithm or a constant square root
// (../shared/docs/physics.md sections 1-4). Each normal law reads its own fields (kernels/laws/registry.hpp).
#pragma once
#include <cmath>
#include <numbers>

namespace spreadsim {

// R: double (every loop), float (the mixed lanes' copy, contact_params_as).
template <class R>
struct BasicContactParams {
  // Linear spring-dashpot (kernels/laws/normal.hpp).
  R k_n = R(0);  // normal stiffness [N/m]
  R k_t = R(0);  // tangential stiffness kappa k_n [N/m]
  R k_r = R(0);  // rolling stiffness kappa k_n [N/m]
  // d_n = damping_sqrt_kn sqrt(m_eff): 2|ln e| sqrt(k_n/(ln^2 e + pi^2)) [sqrt(N/m)]
  R damping_sqrt_kn = R(0);
  R mu = R(0);                  // Coulomb friction (<= 0: no tangential force)
  R mu_r = R(0);                // rolling friction (<= 0: no rolling resistance)
  R pulloff_per_radius = R(0);  // 4 pi gamma [N/m]: F_po = pulloff_per_radius R
  R hamaker_over_6 = R(0);      // A/6 [J]
  R g0 = R(0);                  // gap where A R/(6 g^2) = F_po [m]
  R g_cut = R(0);               // adhesion cut-off gap [m] (0: no adhesion)
  bool tension_cutoff = true;   // the spring-dashpot never pulls
  // Hertz-Mindlin (kernels/laws/hertz_mindlin.hpp); 0 when the pair has no elastic constants.
  R effective_young_pa = R(0);  // E* = 1/((1 - nu_1^2)/E_1 + (1 - nu_2^2)/E_2)
  R effective_shear_pa = R(0);  // G* = 1/(2(2 - nu_1)(1 + nu_1)/E_1 + 2(2 - nu_2)(1 + nu_2)/E_2)
  // gamma = hertz_damping sqrt(S m_eff) for S = S_n, S_t: 2 sqrt(5/6) |ln e|/sqrt(ln^2 e + pi^2)
  R hertz_damping = R(0);
  bool adhesive() const { return pulloff_per_radius > R(0) && g_cut > R(0); }
};
using ContactParams = BasicContactParams<double>;

// The same parameters in another precision, each value rounded once.
template <class To, class From>
inline BasicContactParams<To> contact_params_as(const BasicContactParams<From>& p) {
  auto c = [](From v) { return static_cast<To>(v); };
  return {c(p.k_n),
          c(p.k_t),
          c(p.k_r),
          c(p.damping_sqrt_kn),
          c(p.mu),
          c(p.mu_r),
          c(p.pulloff_per_radius),
          c(p.hamaker_over_6),
          c(p.g0),
          c(p.g_cut),
          p.tension_cutoff,
          c(p.effective_young_pa),
          c(p.effective_shear_pa),
          c(p.hertz_damping)};
}

// What one material pair (or a material against a wall) is made of, by name: the input of
// make_contact_params (runtime/setup/contact_table fills it by the mixing rules). The defaults are a contact
// without damping, friction or adhesion; zero moduli: the pair has no Hertz constants (a linear-law scene).
struct ContactLawInput {
  double stiffness_n_per_m = 0.0;  // linear law's k_n
  double poisson_ratio = 0.0;      // mixed: enters kappa = (1 - nu)/(1 - nu/2) of the linear law
  double restitution = 1.0;
  double friction = 0.0;
  double rolling_friction = 0.0;
  double surface_energy_j_m2 = 0.0;
  double hamaker_j = 0.0;
  double adhesion_cutoff_gap_m = 0.0;
  bool tension_cutoff = true;
  double effective_young_pa = 0.0;  // E* of the pair (hertz_effective_young)
  double effective_shear_pa = 0.0;  // G* of the pair (hertz_effective_shear)
};

// kappa = (1 - nu)/(1 - nu/2): ratio of tangential (and rolling) to normal stiffness.
inline double stiffness_ratio_kappa(double poisson) { return (1.0 - poisson) / (1.0 - 0.5 * poisson); }

// 2 |ln e| / sqrt(ln^2 e + pi^2); e = 0 gives 2 (critical damping).
inline double damping_factor(double restitution) {
  if (restitution <= 0.0) return 2.0;
  const double l = std::log(restitution);
  return 2.0 * std::abs(l) / std::sqrt(l * l + std::numbers::pi * std::numbers::pi);
}

// g_0 = sqrt(A / (24 pi gamma)).
inline double adhesion_g0(double hamaker_j, double gamma_j_m2) {
  return std::sqrt(hamaker_j / (24.0 * std::numbers::pi * gamma_j_m2));
}

// E* and G* of two bodies (Hertz; Mindlin's tangential modulus). A modulus <= 0 gives 0: no Hertz constants.
inline double hertz_effective_young(double young_1_pa, double poisson_1, double young_2_pa,
                                    double poisson_2) {
  if (!(young_1_pa > 0.0 && young_2_pa > 0.0)) return 0.0;
  return 1.0 / ((1.0 - poisson_1 * poisson_1) / young_1_pa + (1.0 - poisson_2 * poisson_2) / young_2_pa);
}
inline double hertz_effective_shear(double young_1_pa, double poisson_1, double young_2_pa,
                                    double poisson_2) {
  if (!(young_1_pa > 0.0 && young_2_pa > 0.0)) return 0.0;
  return 1.0 / (2.0 * (2.0 - poisson_1) * (1.0 + poisson_1) / young_1_pa +
                2.0 * (2.0 - poisson_2) * (1.0 + poisson_2) / young_2_pa);
}

inline ContactParams make_contact_params(const ContactLawInput& in) {
  ContactParams p;
  const double k_n = in.stiffness_n_per_m;
  const double kappa = stiffness_ratio_kappa(in.poisson_ratio);
  p.k_n = k_n;
  p.k_t = kappa * k_n;
  p.k_r = kappa * k_n;
  p.damping_sqrt_kn = damping_factor(in.restitution) * std::sqrt(k_n);
  p.mu = in.friction > 0.0 ? in.friction : 0.0;
  p.mu_r = in.rolling_friction > 0.0 ? in.rolling_friction : 0.0;
  const double gamma = in.surface_energy_j_m2, hamaker = in.hamaker_j, g_cut = in.adhesion_cutoff_gap_m;
  if (gamma > 0.0 && hamaker > 0.0 && g_cut > 0.0) {
    p.pulloff_per_radius = 4.0 * std::numbers::pi * gamma;
    p.hamaker_over_6 = hamaker / 6.0;
    p.g0 = adhesion_g0(hamaker, gamma);
    p.g_cut = g_cut;
  }
  p.tension_cutoff = in.tension_cutoff;
  p.effective_young_pa = in.effective_young_pa;
  p.effective_shear_pa = in.effective_shear_pa;
  // LIGGGHTS' hertz/mindlin: gamma = -2 sqrt(5/6) beta sqrt(S m*), beta = ln e/sqrt(ln^2 e + pi^2).
  p.hertz_damping = std::sqrt(5.0 / 6.0) * damping_factor(in.restitution);
  return p;
}

}  // namespace spreadsim
