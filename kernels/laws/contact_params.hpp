// Parameters of one material pair (particle-particle) or of a particle material against a wall surface,
// precomputed once at set-up so the inner loop never recomputes a logarithm or a constant square root
// (../shared/docs/physics.md sections 1-4).
#pragma once
#include <cmath>
#include <numbers>

namespace spreadsim {

struct ContactParams {
  double k_n = 0.0;  // normal stiffness [N/m]
  double k_t = 0.0;  // tangential stiffness kappa k_n [N/m]
  double k_r = 0.0;  // rolling stiffness kappa k_n [N/m]
  // d_n = damping_sqrt_kn sqrt(m_eff): 2|ln e| sqrt(k_n/(ln^2 e + pi^2)) [sqrt(N/m)]
  double damping_sqrt_kn = 0.0;
  double mu = 0.0;                  // Coulomb friction (<= 0: no tangential force)
  double mu_r = 0.0;                // rolling friction (<= 0: no rolling resistance)
  double pulloff_per_radius = 0.0;  // 4 pi gamma [N/m]: F_po = pulloff_per_radius R
  double hamaker_over_6 = 0.0;      // A/6 [J]
  double g0 = 0.0;                  // gap where A R/(6 g^2) = F_po [m]
  double g_cut = 0.0;               // adhesion cut-off gap [m] (0: no adhesion)
  bool tension_cutoff = true;       // the spring-dashpot never pulls
  bool adhesive() const { return pulloff_per_radius > 0.0 && g_cut > 0.0; }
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

inline ContactParams make_contact_params(double k_n, double poisson, double restitution, double mu,
                                         double mu_r, double gamma_j_m2, double hamaker_j, double g_cut,
                                         bool tension_cutoff) {
  ContactParams p;
  const double kappa = stiffness_ratio_kappa(poisson);
  p.k_n = k_n;
  p.k_t = kappa * k_n;
  p.k_r = kappa * k_n;
  p.damping_sqrt_kn = damping_factor(restitution) * std::sqrt(k_n);
  p.mu = mu > 0.0 ? mu : 0.0;
  p.mu_r = mu_r > 0.0 ? mu_r : 0.0;
  if (gamma_j_m2 > 0.0 && hamaker_j > 0.0 && g_cut > 0.0) {
    p.pulloff_per_radius = 4.0 * std::numbers::pi * gamma_j_m2;
    p.hamaker_over_6 = hamaker_j / 6.0;
    p.g0 = adhesion_g0(hamaker_j, gamma_j_m2);
    p.g_cut = g_cut;
  }
  p.tension_cutoff = tension_cutoff;
  return p;
}

}  // namespace spreadsim
