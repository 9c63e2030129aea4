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

// Geometry and kinematics of a contact seen from particle i.
struct ContactKinematics {
  Vec3 n;             // unit normal from i's centre towards the other body
  double gap;         // < 0: overlap
  Vec3 lever_i;       // contact point relative to i's centre
  Vec3 v_rel;         // velocity of i minus velocity of the other body, at the contact point
  Vec3 w_rel;         // w_i - w_j (against a wall: w_i)
  double r_roll;      // rolling radius
  double sqrt_m_eff;  // square root of the effective mass (the damping is d_n = damping_sqrt_kn sqrt(m_eff))
  double r_adhesion;  // effective radius R* (the pull-off force and the Hertz law)
};

// Forces on particle i. `contact`: normal + tangential force; `tangential`: its tangential part (for
// moments); `rolling_moment`: the rolling resistance moment on i; `adhesion`: attractive force on i (along
// n).
struct ContactForces {
  Vec3 contact{};
  Vec3 tangential{};
  Vec3 rolling_moment{};
  Vec3 adhesion{};
  double normal = 0.0;  // F_n (<= 0 with tension cut-off)
};
inline constexpr ContactForces select(bool c, const ContactForces& a, const ContactForces& b) {
  return {select(c, a.contact, b.contact), select(c, a.tangential, b.tangential),
          select(c, a.rolling_moment, b.rolling_moment), select(c, a.adhesion, b.adhesion),
          select(c, a.normal, b.normal)};
}

// Every decision goes through C (Branching or Selecting, control.hpp); each one names what it may change.
template <Features kF, class C = Branching>
inline ContactForces contact_forces(const ContactParams& p, const ContactKinematics& c,
                                    BasicContactHistory<typename C::Flag>& h, double dt) {
  using Law = NormalLawType<kF.normal_law>;
  ContactForces out;
  const bool touching = c.gap < 0.0;
  C::update(
      touching,
      [&](ContactForces& f, BasicContactHistory<typename C::Flag>& hist) {
        const double v_n = dot(c.v_rel, c.n);
        const LawContact law = Law::evaluate(p, c.gap, v_n, c.r_adhesion, c.sqrt_m_eff);
        f.normal = law.normal_force;
        f.contact = law.normal_force * c.n;
        const double limit = -law.normal_force;  // mu |F_n| with F_n <= 0; adhesion is not part of the test
        if constexpr (kF.tangential) {
          C::update(
              p.mu > 0.0,
              [&](Vec3& contact, Vec3& tangential, BasicSpringHistory<typename C::Flag>& spring) {
                const Vec3 v_t = c.v_rel - v_n * c.n;
                tangential =
                    history_spring_force<C>(spring, c.n, v_t, dt, law.k_t, law.d_t, p.mu * std::abs(limit));
                contact += tangential;
              },
              f.contact, f.tangential, hist.tangential);
        }
        if constexpr (kF.rolling) {
          C::update(
              p.mu_r > 0.0,
              [&](Vec3& rolling_moment, BasicSpringHistory<typename C::Flag>& spring) {
                const Vec3 v_r = c.r_roll * cross(c.n, c.w_rel);
                const Vec3 f_r =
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
        p.g_cut > 0.0, [&](Vec3& adhesion) { adhesion = adhesion_force<C>(p, c.gap, c.r_adhesion) * c.n; },
        out.adhesion);
  }
  return out;
}

// Constants of a particle pair, computed once per neighbour-list build rather than per contact and step.
struct PairConstants {
  double sqrt_m_eff;  // sqrt(m_i m_j / (m_i + m_j))
  double r_eff;       // r_i r_j / (r_i + r_j)
};
inline PairConstants pair_constants(double r_i, double r_j, double inv_m_i, double inv_m_j) {
  return {std::sqrt(1.0 / (inv_m_i + inv_m_j)), r_i * r_j / (r_i + r_j)};
}

// Particle-particle kinematics. d = x_j - x_i (minimum image), dist = |d| > 0.
inline ContactKinematics pair_kinematics(Vec3 d, double dist, double r_i, double r_j, Vec3 v_i, Vec3 v_j,
                                         Vec3 w_i, Vec3 w_j, PairConstants k) {
  ContactKinematics c;
  const double inv_dist = 1.0 / dist;
  c.n = inv_dist * d;
  c.gap = dist - r_i - r_j;
  const double a_i = r_i + 0.5 * c.gap, a_j = r_j + 0.5 * c.gap;
  c.lever_i = a_i * c.n;
  const Vec3 lever_j = -a_j * c.n;
  c.v_rel = (v_i + cross(w_i, c.lever_i)) - (v_j + cross(w_j, lever_j));
  c.w_rel = w_i - w_j;
  // a_i + a_j = dist; for a sphere deep inside another one arm turns negative: no rolling resistance then.
  c.r_roll = (a_i > 0.0) & (a_j > 0.0) ? a_i * a_j * inv_dist : 0.0;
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
struct PairSeparation {
  Vec3 d;
  double dist;
};
template <class C = Branching>
inline PairSeparation pair_separation(Vec3 d, double dist2) {
  PairSeparation s{d, std::sqrt(dist2)};
  C::update(
      dist2 == 0.0,
      [](Vec3& dir, double& dist) {
        dir = {0.0, 0.0, std::numeric_limits<double>::min()};
        dist = std::numeric_limits<double>::min();
      },
      s.d, s.dist);
  return s;
}

// What a pair contact puts on its particles: the force on i (on j: its negative) and the torques on i and j.
struct PairLoads {
  Vec3 force, torque_i, torque_j;
};
inline PairLoads pair_loads(const ContactKinematics& c, const ContactForces& f, double r_j) {
  const double a_j = r_j + 0.5 * c.gap;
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
