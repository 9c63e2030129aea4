// The history spring with a Coulomb limit shared by tangential friction and rolling resistance
// (physics.md sections 2 and 3): project onto the tangent plane keeping the length, increment after a stick
// step, trial force, Coulomb test, reset on slip.
#pragma once
#include <cstdint>

#include "kernels/math/vec3.hpp"

namespace spreadsim {

// Per-contact history: spring vector and the stick flag of the previous step.
struct SpringHistory {
  Vec3 spring{};
  bool stuck = true;
};

// Returns the force; `h` is updated. v_rel_t: the relative (tangential or rolling) velocity in the tangent
// plane, k, d: stiffness and damping, limit: the Coulomb bound mu |F_n| (> 0).
inline Vec3 history_spring_force(SpringHistory& h, Vec3 n, Vec3 v_rel_t, double dt, double k, double d,
                                 double limit) {
  // 1. Rotate the spring into the current tangent plane, keeping its length.
  const double len2_old = norm2(h.spring);
  if (len2_old > 0.0) {
    Vec3 s = h.spring - dot(h.spring, n) * n;
    const double len2_new = norm2(s);
    if (len2_old >= 1e-28 && len2_new > 0.0) s = std::sqrt(len2_old / len2_new) * s;
    h.spring = s;
  }
  // 2. Increment only after a stick step.
  if (h.stuck) h.spring += dt * v_rel_t;
  // 3. Trial force, 4. Coulomb test.
  Vec3 f = -k * h.spring - d * v_rel_t;
  const double f2 = norm2(f);
  if (f2 <= limit * limit) {
    h.stuck = true;
  } else {
    f = (limit / std::sqrt(f2)) * f;
    h.spring = (-1.0 / k) * (f + d * v_rel_t);
    h.stuck = false;
  }
  return f;
}

// The same operations as history_spring_force with every decision a select, for the SIMD lanes of
// contact_lanes.hpp (a lane cannot branch); the stick flag is a double (1 or 0) like every lane quantity.
// Bitwise history_spring_force's result (tests/unit/test_branch_free_laws.cpp): x * 1.0 == x and a select
// keeps the untouched value, so computing both sides changes no bit. In a scalar loop it is slower than the
// branching form (it computes both sides of each decision, and the branches are well predicted: +45 % on
// the pair loop of roller_small, measured).
inline Vec3 history_spring_force_lane(Vec3& spring, double& stuck, Vec3 n, Vec3 v_rel_t, double dt, double k,
                                      double d, double limit) {
  const Vec3 s_old = spring;
  const double len2_old = norm2(s_old);
  Vec3 s = s_old - dot(s_old, n) * n;
  const double len2_new = norm2(s);
  const double rescale = std::sqrt(len2_old / len2_new);
  s = (((len2_old >= 1e-28) & (len2_new > 0.0)) ? rescale : 1.0) * s;
  s = select(len2_old > 0.0, s, s_old);
  s = select(stuck != 0.0, s + dt * v_rel_t, s);
  Vec3 f = -k * s - d * v_rel_t;
  const double f2 = norm2(f);
  const bool stick = f2 <= limit * limit;
  const double slip_scale = limit / std::sqrt(f2);
  f = (stick ? 1.0 : slip_scale) * f;
  spring = select(stick, s, (-1.0 / k) * (f + d * v_rel_t));
  stuck = stick ? 1.0 : 0.0;
  return f;
}

}  // namespace spreadsim
