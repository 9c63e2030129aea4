// Particle-particle contacts of the linear law in SIMD lanes. A batch of contacts is held as one
// array per quantity; the law below is pair_kinematics + contact_forces<kF> (contact.hpp) with every
// decision a select, so the compiler runs the batch loop in vector registers (8 doubles a register with
// AVX-512, 4 with AVX2, 2 with SSE2). Each lane performs the scalar law's operations in the scalar law's
// order, the build rounds every product (-ffp-contract=off), and IEEE division and square root are exact in
// a lane as in a scalar register: the results are bitwise those of the scalar law
// (tests/unit/test_contact_lanes.cpp), so the kernel changes the speed, never a trajectory.
//
// Why it pays: a contact of the scalar law is a long chain of dependent square roots and divisions, and the
// core overlaps little of one contact's chain with the next one's; in lanes, 8 chains run side by side
// (benchmarks/README.md, "The pair law in SIMD lanes": 1.8x on roller_small's pair loop).
#pragma once
#include <cmath>
#include <limits>

#include "kernels/laws/contact.hpp"

namespace spreadsim {

inline constexpr int kContactLanes = 32;  // contacts a batch holds (a few vector iterations)

// One batch. In: d = x_j - x_i (minimum image), |d|^2, the radii, velocities and angular velocities, the
// pair constants, the histories (springs; stuck flags 1 or 0). Out: the histories, the force on i (contact
// + adhesion), the torques on i and on j, the gap.
struct ContactLanes {
  template <class T>
  using Lane = T[kContactLanes];
  alignas(64) Lane<double> dx, dy, dz, dist2, ri, rj;
  alignas(64) Lane<double> vix, viy, viz, vjx, vjy, vjz, wix, wiy, wiz, wjx, wjy, wjz;
  alignas(64) Lane<double> sqrt_m_eff, r_eff;
  alignas(64) Lane<double> tx, ty, tz, t_stuck, rx, ry, rz, r_stuck;
  alignas(64) Lane<double> fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz, gap;
};

// Whether the lanes compute what contact_forces<kF> computes for these parameters: the linear law (the
// Hertz law's square roots of the overlap would be NaN in the lanes of open contacts; it stays scalar).
template <Features kF>
constexpr bool contact_lanes_supported() {
  return kF.normal_law == NormalLaw::Linear;
}

// The law for lanes [0, count) of `b`, all with the parameters `p` (a scene of one material).
template <Features kF>
inline void contact_lanes(const ContactParams& p, double dt, int count, ContactLanes& b) {
  static_assert(contact_lanes_supported<kF>());
  const bool use_t = p.mu > 0.0, use_r = p.mu_r > 0.0, use_a = p.g_cut > 0.0;
  const double tiny = std::numeric_limits<double>::min();
  // The parameters as locals: the batch's stores cannot change them, so they stay in registers.
  const double k_n = p.k_n, k_t = p.k_t, k_r = p.k_r, damping_sqrt_kn = p.damping_sqrt_kn, mu = p.mu,
               mu_r = p.mu_r, pulloff_per_radius = p.pulloff_per_radius, hamaker_over_6 = p.hamaker_over_6,
               g0 = p.g0, g_cut = p.g_cut;
  const bool tension_cutoff = p.tension_cutoff;
#pragma GCC ivdep
  for (int l = 0; l < count; ++l) {
    // pair_kinematics (coincident centres: pushed apart along +z rather than divided by zero)
    const double dist2 = b.dist2[l];
    const bool coincident = dist2 == 0.0;
    const Vec3 d = select(coincident, Vec3{0.0, 0.0, tiny}, Vec3{b.dx[l], b.dy[l], b.dz[l]});
    const double dist = coincident ? tiny : std::sqrt(dist2);
    const double ri = b.ri[l], rj = b.rj[l];
    const double inv_dist = 1.0 / dist;
    const Vec3 n = inv_dist * d;
    const double gap = dist - ri - rj;
    const double a_i = ri + 0.5 * gap, a_j = rj + 0.5 * gap;
    const Vec3 lever_i = a_i * n;
    const Vec3 lever_j = -a_j * n;
    const Vec3 v_i{b.vix[l], b.viy[l], b.viz[l]}, v_j{b.vjx[l], b.vjy[l], b.vjz[l]};
    const Vec3 w_i{b.wix[l], b.wiy[l], b.wiz[l]}, w_j{b.wjx[l], b.wjy[l], b.wjz[l]};
    const Vec3 v_rel = (v_i + cross(w_i, lever_i)) - (v_j + cross(w_j, lever_j));
    const Vec3 w_rel = w_i - w_j;
    const double r_roll = ((a_i > 0.0) & (a_j > 0.0)) ? a_i * a_j * inv_dist : 0.0;
    const double sqrt_m_eff = b.sqrt_m_eff[l], r_eff = b.r_eff[l];

    // contact_forces<kF> with LinearSpringDashpot
    const bool touching = gap < 0.0;
    const double v_n = dot(v_rel, n);
    const double d_n = damping_sqrt_kn * sqrt_m_eff;
    const double f_spring = k_n * gap - d_n * v_n;
    const double f_n = tension_cutoff ? (0.0 < f_spring ? 0.0 : f_spring) : f_spring;  // std::min(f, 0)
    Vec3 contact = f_n * n;
    const double limit = -f_n;
    Vec3 tangential{}, rolling_moment{};
    Vec3 t_spring{b.tx[l], b.ty[l], b.tz[l]}, r_spring{b.rx[l], b.ry[l], b.rz[l]};
    double t_stuck = b.t_stuck[l], r_stuck = b.r_stuck[l];
    if constexpr (kF.tangential) {
      const Vec3 v_t = v_rel - v_n * n;
      Vec3 s = t_spring;
      double st = t_stuck;
      const Vec3 f_t = history_spring_force_lane(s, st, n, v_t, dt, k_t, d_n, mu * std::abs(limit));
      tangential = select(use_t, f_t, tangential);
      contact = select(use_t, contact + f_t, contact);
      t_spring = select(use_t, s, t_spring);
      t_stuck = use_t ? st : t_stuck;
    }
    if constexpr (kF.rolling) {
      const Vec3 v_r = r_roll * cross(n, w_rel);
      Vec3 s = r_spring;
      double st = r_stuck;
      const Vec3 f_r = history_spring_force_lane(s, st, n, v_r, dt, k_r, d_n, mu_r * std::abs(limit));
      rolling_moment = select(use_r, r_roll * cross(f_r, n), rolling_moment);
      r_spring = select(use_r, s, r_spring);
      r_stuck = use_r ? st : r_stuck;
    }
    // An open contact: no contact force, and its history restarts from zero.
    contact = select(touching, contact, Vec3{});
    tangential = select(touching, tangential, Vec3{});
    rolling_moment = select(touching, rolling_moment, Vec3{});
    t_spring = select(touching, t_spring, Vec3{});
    r_spring = select(touching, r_spring, Vec3{});
    t_stuck = touching ? t_stuck : 1.0;
    r_stuck = touching ? r_stuck : 1.0;
    Vec3 adhesion{};
    if constexpr (kF.adhesion) {  // adhesion_force
      const double f_mid = hamaker_over_6 * r_eff / (gap * gap);
      const double f_a = gap >= g_cut ? 0.0 : (gap <= g0 ? pulloff_per_radius * r_eff : f_mid);
      adhesion = select(use_a, f_a * n, adhesion);
    }
    const Vec3 force = contact + adhesion;
    const Vec3 torque_i = cross(lever_i, tangential) + rolling_moment;
    const Vec3 torque_j = cross(a_j * n, tangential) - rolling_moment;

    b.tx[l] = t_spring.x, b.ty[l] = t_spring.y, b.tz[l] = t_spring.z, b.t_stuck[l] = t_stuck;
    b.rx[l] = r_spring.x, b.ry[l] = r_spring.y, b.rz[l] = r_spring.z, b.r_stuck[l] = r_stuck;
    b.fx[l] = force.x, b.fy[l] = force.y, b.fz[l] = force.z;
    b.tix[l] = torque_i.x, b.tiy[l] = torque_i.y, b.tiz[l] = torque_i.z;
    b.tjx[l] = torque_j.x, b.tjy[l] = torque_j.y, b.tjz[l] = torque_j.z;
    b.gap[l] = gap;
  }
}

}  // namespace spreadsim
