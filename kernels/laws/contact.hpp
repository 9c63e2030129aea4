// One contact, particle-particle or particle-wall: normal, then tangential, then rolling, then adhesion
// (physics.md section 0, steps 4-5). The law set is chosen at compile time (Features: the normal law and the
// optional terms, kernels/laws/registry.hpp), once per scene, so a scene without adhesion never runs the
// adhesion term and a linear-law scene never runs Hertz-Mindlin. Written once over a control policy
// (control.hpp): contact_forces<kF> branches (the wall loop, the scalar pair loop) and
// contact_forces<kF, Selecting> selects (the SIMD lanes of contact_lanes.hpp), from this one source.
#pragma once
#include <cmath>
#include <limits>

#include "kernels/laws/adhesion.hpp"
#include "kernels/laws/contact_params.hpp"
#include "kernels/laws/control.hpp"
#include "kernels/laws/history_spring.hpp"
#include "kernels/laws/registry.hpp"
#include "kernels/math/vec3.hpp"

namespace spreadsim {

// History of one contact (per particle pair, or per particle and wall body); Flag as in BasicSpringHistory.
template <class Flag>
struct BasicContactHistory {
  BasicSpringHistory<Flag> tangential;
  BasicSpringHistory<Flag> rolling;
};
using ContactHistory = BasicContactHistory<bool>;
template <class Flag>
inline constexpr BasicContactHistory<Flag> select(bool c, const BasicContactHistory<Flag>& a,
                                                  const BasicContactHistory<Flag>& b) {
  return {select(c, a.tangential, b.tangential), select(c, a.rolling, b.rolling)};
}

// Geometry and kinematics of a contact seen from particle i (R: the law's arithmetic, double but in the mixed
// lanes).
template <class R>
struct BasicContactKinematics {
  BasicVec3<R> n;        // unit normal from i's centre towards the other body
  R gap;                 // < 0: overlap
  BasicVec3<R> lever_i;  // contact point relative to i's centre
  BasicVec3<R> v_rel;    // velocity of i minus velocity of the other body, at the contact point
  BasicVec3<R> w_rel;    // w_i - w_j (against a wall: w_i)
  R r_roll;              // rolling radius
  R sqrt_m_eff;  // square root of the effective mass (the damping is d_n = damping_sqrt_kn sqrt(m_eff))
  R r_adhesion;  // effective radius R* (the pull-off force and the Hertz law)
};
using ContactKinematics = BasicContactKinematics<double>;

// Forces on particle i. `contact`: normal + tangential force; `tangential`: its tangential part (for
// moments); `rolling_moment`: the rolling resistance moment on i; `adhesion`: attractive force on i (along
// n).
template <class R>
struct BasicContactForces {
  BasicVec3<R> contact{};
  BasicVec3<R> tangential{};
  BasicVec3<R> rolling_moment{};
  BasicVec3<R> adhesion{};
  R normal = R(0);  // F_n (<= 0 with tension cut-off)
};
using ContactForces = BasicContactForces<double>;
template <class R>
inline constexpr BasicContactForces<R> select(bool c, const BasicContactForces<R>& a,
                                              const BasicContactForces<R>& b) {
  return {select(c, a.contact, b.contact), select(c, a.tangential, b.tangential),
          select(c, a.rolling_moment, b.rolling_moment), select(c, a.adhesion, b.adhesion),
          select(c, a.normal, b.normal)};
}

// Every decision goes through C (Branching or Selecting, control.hpp); each one names what it may change.
template <Features kF, class C = Branching, class R = typename C::Real>
inline BasicContactForces<R> contact_forces(const BasicContactParams<R>& p,
                                            const BasicContactKinematics<R>& c,
                                            BasicContactHistory<typename C::Flag>& h, R dt) {
  using Law = NormalLawType<kF.normal_law>;
  using V = BasicVec3<R>;
  BasicContactForces<R> out;
  const bool touching = c.gap < R(0);
  C::update(
      touching,
      [&](BasicContactForces<R>& f, BasicContactHistory<typename C::Flag>& hist) {
        const R v_n = dot(c.v_rel, c.n);
        const BasicLawContact<R> law = Law::evaluate(p, c.gap, v_n, c.r_adhesion, c.sqrt_m_eff);
        f.normal = law.normal_force;
        f.contact = law.normal_force * c.n;
        const R limit = -law.normal_force;  // mu |F_n| with F_n <= 0; adhesion is not part of the test
        if constexpr (kF.tangential) {
          C::update(
              p.mu > R(0),
              [&](V& contact, V& tangential, BasicSpringHistory<typename C::Flag>& spring) {
                const V v_t = c.v_rel - v_n * c.n;
                tangential =
                    history_spring_force<C>(spring, c.n, v_t, dt, law.k_t, law.d_t, p.mu * std::abs(limit));
                contact += tangential;
              },
              f.contact, f.tangential, hist.tangential);
        }
        if constexpr (kF.rolling) {
          C::update(
              p.mu_r > R(0),
              [&](V& rolling_moment, BasicSpringHistory<typename C::Flag>& spring) {
                const V v_r = c.r_roll * cross(c.n, c.w_rel);
                const V f_r =
                    history_spring_force<C>(spring, c.n, v_r, dt, law.k_r, law.d_r, p.mu_r * std::abs(limit));
                rolling_moment = c.r_roll * cross(f_r, c.n);
              },
              f.rolling_moment, hist.rolling);
        }
      },
      out, h);
  // The contact is open: its history restarts from zero.
  C::update(
      !touching, [](auto& hist) { hist = {}; }, h);
  if constexpr (kF.adhesion) {
    C::update(
        p.g_cut > R(0), [&](V& adhesion) { adhesion = adhesion_force<C>(p, c.gap, c.r_adhesion) * c.n; },
        out.adhesion);
  }
  return out;
}

// Constants of a particle pair, computed once per neighbour-list build rather than per contact and step.
template <class R>
struct BasicPairConstants {
  R sqrt_m_eff;  // sqrt(m_i m_j / (m_i + m_j))
  R r_eff;       // r_i r_j / (r_i + r_j)
};
using PairConstants = BasicPairConstants<double>;
inline PairConstants pair_constants(double r_i, double r_j, double inv_m_i, double inv_m_j) {
  return {std::sqrt(1.0 / (inv_m_i + inv_m_j)), r_i * r_j / (r_i + r_j)};
}

// Particle-particle kinematics. d = x_j - x_i (minimum image), dist = |d| > 0.
template <class R>
inline BasicContactKinematics<R> pair_kinematics(BasicVec3<R> d, R dist, R r_i, R r_j, BasicVec3<R> v_i,
                                                 BasicVec3<R> v_j, BasicVec3<R> w_i, BasicVec3<R> w_j,
                                                 BasicPairConstants<R> k) {
  BasicContactKinematics<R> c;
  const R inv_dist = R(1) / dist;
  c.n = inv_dist * d;
  c.gap = dist - r_i - r_j;
  const R a_i = r_i + R(0.5) * c.gap, a_j = r_j + R(0.5) * c.gap;
  c.lever_i = a_i * c.n;
  const BasicVec3<R> lever_j = -a_j * c.n;
  c.v_rel = (v_i + cross(w_i, c.lever_i)) - (v_j + cross(w_j, lever_j));
  c.w_rel = w_i - w_j;
  // a_i + a_j = dist; for a sphere deep inside another one arm turns negative: no rolling resistance then.
  c.r_roll = (a_i > R(0)) & (a_j > R(0)) ? a_i * a_j * inv_dist : R(0);
  c.sqrt_m_eff = k.sqrt_m_eff;
  c.r_adhesion = k.r_eff;
  return c;
}
inline ContactKinematics pair_kinematics(Vec3 d, double dist, double r_i, double r_j, Vec3 v_i, Vec3 v_j,
                                         Vec3 w_i, Vec3 w_j, double inv_m_i, double inv_m_j) {
  return pair_kinematics(d, dist, r_i, r_j, v_i, v_j, w_i, w_j, pair_constants(r_i, r_j, inv_m_i, inv_m_j));
}

// A listed pair's separation as pair_kinematics takes it, from d = x_j - x_i (minimum image) and |d|^2:
// coincident centres are pushed apart along +z rather than divided by zero.
template <class R>
struct BasicPairSeparation {
  BasicVec3<R> d;
  R dist;
};
using PairSeparation = BasicPairSeparation<double>;
template <class C = Branching, class R = typename C::Real>
inline BasicPairSeparation<R> pair_separation(BasicVec3<R> d, R dist2) {
  BasicPairSeparation<R> s{d, std::sqrt(dist2)};
  C::update(
      dist2 == R(0),
      [](BasicVec3<R>& dir, R& dist) {
        dir = {R(0), R(0), std::numeric_limits<R>::min()};
        dist = std::numeric_limits<R>::min();
      },
      s.d, s.dist);
  return s;
}

// What a pair contact puts on its particles: the force on i (on j: its negative) and the torques on i and j.
template <class R>
struct BasicPairLoads {
  BasicVec3<R> force, torque_i, torque_j;
};
using PairLoads = BasicPairLoads<double>;
template <class R>
inline BasicPairLoads<R> pair_loads(const BasicContactKinematics<R>& c, const BasicContactForces<R>& f,
                                    R r_j) {
  const R a_j = r_j + R(0.5) * c.gap;
  return {f.contact + f.adhesion, cross(c.lever_i, f.tangential) + f.rolling_moment,
          cross(a_j * c.n, f.tangential) - f.rolling_moment};
}

// Particle-wall kinematics. n: unit vector from the particle centre to the closest wall point, gap = distance
// minus r_i (a centre inside the wall gives gap < -r_i), v_wall: the wall's velocity at the contact point.
inline ContactKinematics wall_kinematics(Vec3 n, double gap, double r_i, Vec3 v_i, Vec3 w_i, Vec3 v_wall,
                                         double inv_m_i) {
  ContactKinematics c;
  c.n = n;
  c.gap = gap;
  c.lever_i = (r_i + c.gap) * c.n;
  c.v_rel = v_i + cross(w_i, c.lever_i) - v_wall;
  c.w_rel = w_i;
  c.r_roll = r_i + c.gap;
  c.sqrt_m_eff = std::sqrt(1.0 / inv_m_i);
  c.r_adhesion = r_i;
  return c;
}

}  // namespace spreadsim
