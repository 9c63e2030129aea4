// Normal contact: linear spring-dashpot with tension cut-off (physics.md section 1). One row of the law
// registry (kernels/laws/registry.hpp).
#pragma once
#include <algorithm>
#include <limits>

#include "kernels/laws/contact_params.hpp"
#include "kernels/laws/law_contact.hpp"

namespace spreadsim {

// F_n = k_n g - d_n v_n (negative = repulsive); g < 0 in contact; v_n = v_rel . n (n from i to j). The
// tension cut-off as a cap (0, or none: +inf) rather than a choice between two results, so the SIMD lanes
// see a select of values only (a parameter's bool choosing between results stops GCC's vectoriser).
template <class R>
inline R normal_force(const BasicContactParams<R>& p, R gap, R v_n, R d_n) {
  const R f = p.k_n * gap - d_n * v_n;
  return std::min(f, p.tension_cutoff ? R(0) : std::numeric_limits<R>::infinity());
}

// Constant stiffnesses: k_t = k_r = kappa k_n, and one damping d_n for all three springs (physics.md 1-3).
struct LinearSpringDashpot {
  static constexpr const char* kSceneName = "linear";
  template <class R>
  static BasicLawContact<R> evaluate(const BasicContactParams<R>& p, R gap, R v_n, R r_eff, R sqrt_m_eff) {
    const R d_n = p.damping_sqrt_kn * sqrt_m_eff;
    return {normal_force(p, gap, v_n, d_n), p.k_t, d_n, p.k_r, d_n};
  }
  // The largest contact stiffness of the pair, for the stable time step.
  static double time_step_stiffness(const ContactParams& p, const ImpactScale&) { return p.k_n; }
};

}  // namespace spreadsim
