// Normal contact: linear spring-dashpot with tension cut-off (physics.md section 1).
#pragma once
#include <algorithm>

#include "kernels/laws/contact_params.hpp"

namespace spreadsim {

// F_n = k_n g - d_n v_n (negative = repulsive); g < 0 in contact; v_n = v_rel . n (n from i to j).
inline double normal_force(const ContactParams& p, double gap, double v_n, double d_n) {
  const double f = p.k_n * gap - d_n * v_n;
  return p.tension_cutoff ? std::min(f, 0.0) : f;
}

}  // namespace spreadsim
