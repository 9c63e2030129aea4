// Hertz-Mindlin normal and tangential stiffness with LIGGGHTS' restitution damping (its hertz/mindlin
// pair style): S_n = 2 E* sqrt(R* delta), S_t = 8 G* sqrt(R* delta),
//   F_n = -(4/3) E* sqrt(R*) delta^(3/2) - gamma_n v_n = (2/3) S_n g - gamma_n v_n,
//   gamma_{n,t} = -2 sqrt(5/6) beta sqrt(S_{n,t} m*), beta = ln e / sqrt(ln^2 e + pi^2),
// and the tangential history spring of physics.md section 2 with stiffness S_t and damping gamma_t. Rolling:
// the spring of section 3 with k_r = S_t and d_r = gamma_t, as the linear law's k_r = k_t: for two bodies of
// one material S_t = kappa S_n exactly (kappa = (1 - nu)/(1 - nu/2)), the linear law's rolling stiffness at
// the current overlap. One row of the law registry (kernels/laws/registry.hpp).
#pragma once
#include <algorithm>
#include <cmath>
#include <limits>

#include "kernels/laws/contact_params.hpp"
#include "kernels/laws/law_contact.hpp"

namespace spreadsim {

struct HertzMindlin {
  static constexpr const char* kSceneName = "hertz_mindlin";
  // gap < 0 (called for contacts only); r_eff = R*; sqrt_m_eff = sqrt(m*). The overlap is taken as at least
  // zero: a contact's value is unchanged, and an open lane of the SIMD pair loop (contact_lanes.hpp, which
  // evaluates every lane and keeps the contacts' results) computes finite numbers, not the square root of a
  // negative.
  template <class R>
  static BasicLawContact<R> evaluate(const BasicContactParams<R>& p, R gap, R v_n, R r_eff, R sqrt_m_eff) {
    const R sqrt_r_overlap = std::sqrt(std::max(-gap * r_eff, R(0)));
    const R s_n = R(2) * p.effective_young_pa * sqrt_r_overlap;
    const R s_t = R(8) * p.effective_shear_pa * sqrt_r_overlap;
    const R d_n = p.hertz_damping * std::sqrt(s_n) * sqrt_m_eff;
    const R d_t = p.hertz_damping * std::sqrt(s_t) * sqrt_m_eff;
    const R f = R(2.0 / 3.0) * s_n * gap - d_n * v_n;
    // (the cut-off as a cap, as normal_force has it: a select of values the SIMD lanes vectorise)
    return {std::min(f, p.tension_cutoff ? R(0) : std::numeric_limits<R>::infinity()), s_t, d_t, s_t, d_t};
  }
  // S_n at the deepest overlap of the scene's harshest impact (ImpactScale).
  static double time_step_stiffness(const ContactParams& p, const ImpactScale& s) {
    const double overlap =
        hertz_max_overlap(p.effective_young_pa, s.radius_m, s.mass_kg, s.approach_speed_m_s);
    return 2.0 * p.effective_young_pa * std::sqrt(s.radius_m * overlap);
  }

  // Closed forms of the elastic Hertz impact (Johnson, Contact Mechanics, 11.1), for the time step and tests.
  // Deepest overlap at approach speed v: delta_max = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5).
  static double hertz_max_overlap(double e_star_pa, double r_eff_m, double m_eff_kg, double v_m_s) {
    return std::pow(15.0 * m_eff_kg * v_m_s * v_m_s / (16.0 * e_star_pa * std::sqrt(r_eff_m)), 0.4);
  }
  // Contact time t_c = 2.868 (m*^2 / (R* E*^2 v))^(1/5).
  static double hertz_contact_time(double e_star_pa, double r_eff_m, double m_eff_kg, double v_m_s) {
    return 2.868 * std::pow(m_eff_kg * m_eff_kg / (r_eff_m * e_star_pa * e_star_pa * v_m_s), 0.2);
  }
  // The elastic force at overlap delta: (4/3) E* sqrt(R*) delta^(3/2).
  static double hertz_elastic_force(double e_star_pa, double r_eff_m, double overlap_m) {
    return 4.0 / 3.0 * e_star_pa * std::sqrt(r_eff_m) * overlap_m * std::sqrt(overlap_m);
  }
};

}  // namespace spreadsim
