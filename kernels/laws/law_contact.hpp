// What a normal law gives the contact: its normal force and the springs and dampers of the tangential and
// rolling history springs at this overlap (kernels/laws/registry.hpp lists the laws).
#pragma once

namespace spreadsim {

template <class R>
struct BasicLawContact {
  R normal_force;  // F_n (<= 0 with tension cut-off)
  R k_t, d_t;      // tangential spring [N/m] and damper [N s/m]
  R k_r, d_r;      // rolling spring and damper
};
using LawContact = BasicLawContact<double>;

// The harshest contact a scene expects, for the time step: the lightest particle (mass and radius) hitting a
// wall (R* = r, m* = m: the largest overlap it can reach) at the fastest approach speed.
struct ImpactScale {
  double mass_kg = 0.0;
  double radius_m = 0.0;
  double approach_speed_m_s = 0.0;
};

}  // namespace spreadsim
