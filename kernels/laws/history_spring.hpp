// The history spring with a Coulomb limit shared by tangential friction and rolling resistance
// (physics.md sections 2 and 3): project onto the tangent plane keeping the length, increment after a stick
// step, trial force, Coulomb test, reset on slip. Written once over a control policy (control.hpp): branching
// in the scalar loops, selecting in the SIMD lanes.
#pragma once
#include <cmath>

#include "kernels/laws/control.hpp"
#include "kernels/math/vec3.hpp"

namespace spreadsim {

// Per-contact history: spring vector and the stick flag of the previous step. Flag: bool in the scalar loops
// and the store, the lanes' double 1 or 0 in the SIMD lanes (control.hpp).
template <class Flag>
struct BasicSpringHistory {
  BasicVec3<RealOfFlag<Flag>> spring{};
  Flag stuck = Flag(1);
};
using SpringHistory = BasicSpringHistory<bool>;
template <class Flag>
inline constexpr BasicSpringHistory<Flag> select(bool c, const BasicSpringHistory<Flag>& a,
                                                 const BasicSpringHistory<Flag>& b) {
  return {select(c, a.spring, b.spring), select(c, a.stuck, b.stuck)};
}

// Returns the force; `h` is updated. v_rel_t: the relative (tangential or rolling) velocity in the tangent
// plane, k, d: stiffness and damping, limit: the Coulomb bound mu |F_n| (> 0).
template <class C = Branching, class R = typename C::Real>
inline BasicVec3<R> history_spring_force(BasicSpringHistory<typename C::Flag>& h, BasicVec3<R> n,
                                         BasicVec3<R> v_rel_t, R dt, R k, R d, R limit) {
  using V = BasicVec3<R>;
  // 1. Rotate the spring into the current tangent plane, keeping its length.
  const R len2_old = norm2(h.spring);
  C::update(
      len2_old > R(0),
      [&](V& s) {
        s = s - dot(s, n) * n;
        const R len2_new = norm2(s);
        C::update((len2_old >= R(1e-28)) & (len2_new > R(0)),
                  [&](V& t) { t = std::sqrt(len2_old / len2_new) * t; }, s);
      },
      h.spring);
  // 2. Increment only after a stick step.
  C::update(
      C::test(h.stuck), [&](V& s) { s += dt * v_rel_t; }, h.spring);
  // 3. Trial force, 4. Coulomb test: on a slip, the force at the bound and the spring that gives it.
  V f = -k * h.spring - d * v_rel_t;
  const R f2 = norm2(f);
  const bool stick = f2 <= limit * limit;
  C::update(
      !stick,
      [&](V& force, V& s) {
        force = (limit / std::sqrt(f2)) * force;
        s = (R(-1) / k) * (force + d * v_rel_t);
      },
      f, h.spring);
  h.stuck = C::flag(stick);
  return f;
}

// The selecting instantiation on its own, as the SIMD lanes run it (tests/unit/test_branch_free_laws.cpp
// checks it against the branching one bit for bit).
inline Vec3 history_spring_force_lane(Vec3& spring, double& stuck, Vec3 n, Vec3 v_rel_t, double dt, double k,
                                      double d, double limit) {
  BasicSpringHistory<double> h{spring, stuck};
  const Vec3 f = history_spring_force<Selecting>(h, n, v_rel_t, dt, k, d, limit);
  spring = h.spring;
  stuck = h.stuck;
  return f;
}

}  // namespace spreadsim
