// Van der Waals adhesion with DMT pull-off and cut-off (physics.md section 4). Attractive magnitude. Written
// once over a control policy (control.hpp): branching in the scalar loops, selecting in the SIMD lanes.
#pragma once
#include "kernels/laws/contact_params.hpp"
#include "kernels/laws/control.hpp"

namespace spreadsim {

// R: effective radius (r_i r_j/(r_i + r_j), or r_i against a wall). Returns F_a >= 0 (pulls i towards j).
template <class C = Branching, class Real = typename C::Real>
inline Real adhesion_force(const BasicContactParams<Real>& p, Real gap, Real R) {
  return C::when(
      gap >= p.g_cut, [] { return Real(0); },
      [&] {
        return C::when(
            gap <= p.g0, [&] { return p.pulloff_per_radius * R; },
            [&] { return p.hamaker_over_6 * R / (gap * gap); });
      });
}

// Largest force gradient of the adhesion law: at g_0, dF/dg = A R/(3 g_0^3). Enters the stable time step.
inline double adhesion_stiffness(const ContactParams& p, double R) {
  if (!p.adhesive()) return 0.0;
  return 2.0 * p.hamaker_over_6 * R / (p.g0 * p.g0 * p.g0);
}

}  // namespace spreadsim
