// Particle-particle contacts of the linear law in SIMD lanes. A batch of contacts is held as one array per
// quantity, and the loop over it runs the scalar loops' own source: pair_separation, pair_kinematics,
// contact_forces<kF> and pair_loads (contact.hpp) instantiated with the Selecting control policy
// (control.hpp), every decision a select, so the compiler runs the batch loop in vector registers (8 doubles
// a register with AVX-512, 4 with AVX2, 2 with SSE2). Each lane performs the scalar law's operations in the
// scalar law's order, the build rounds every product (-ffp-contract=off), and IEEE division and square root
// are exact in a lane as in a scalar register: the results are bitwise those of the scalar law
// (tests/unit/test_contact_lanes.cpp), so the kernel changes the speed, never a trajectory. A law or term
// added to contact.hpp runs here as it is. The same source in float (SelectingIn<float>, 16 lanes a register)
// is the option numerics.pair_precision = "mixed": another trajectory, each contact within about 2e-3 of its
// force scale (the test's second part).
//
// Why it pays: a contact of the scalar law is a long chain of dependent square roots and divisions, and the
// core overlaps little of one contact's chain with the next one's; in lanes, 8 chains run side by side
// (benchmarks/README.md, "The pair law in SIMD lanes": 1.8x on roller_small's pair loop).
#pragma once
#include "kernels/laws/contact.hpp"

namespace spreadsim {

inline constexpr int kContactLanes = 32;  // contacts a batch holds (a few vector iterations)

// One batch. In: d = x_j - x_i (minimum image), |d|^2, the radii, velocities and angular velocities, the
// pair constants, the histories (springs; stuck flags 1 or 0). Out: the histories, the force on i (contact
// + adhesion), the torques on i and on j, the gap. R: double (bitwise the scalar law) or float (the mixed
// lanes, numerics.pair_precision = "mixed": 16 lanes a register instead of 8, every value rounded to float on
// the way in and computed in float; the caller keeps positions, sums and stored springs in double).
template <class R>
struct BasicContactLanes {
  using Lane = R[kContactLanes];
  alignas(64) Lane dx, dy, dz, dist2, ri, rj;
  alignas(64) Lane vix, viy, viz, vjx, vjy, vjz, wix, wiy, wiz, wjx, wjy, wjz;
  alignas(64) Lane sqrt_m_eff, r_eff;
  alignas(64) Lane tx, ty, tz, t_stuck, rx, ry, rz, r_stuck;
  alignas(64) Lane fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz, gap;
};
using ContactLanes = BasicContactLanes<double>;

// Whether the lanes compute what contact_forces<kF> computes for these parameters: every law of the
// registry (the Hertz law's overlap is taken as at least zero, so its open lanes stay finite; a contact's
// value is the scalar law's). A law whose selecting form could not give the scalar bits would be left out
// here.
template <Features kF>
constexpr bool contact_lanes_supported() {
  return kF.normal_law == NormalLaw::Linear || kF.normal_law == NormalLaw::HertzMindlin;
}

// The law for lanes [0, count) of `b`, all with the parameters `params` (a scene of one material).
// flatten: every call (the laws, the policy's lambdas) is inlined before GCC's scalar replacement of
// aggregates, so their copies live in registers and the loop touches no memory but the batch's arrays;
// without it the loops with a spring are not vectorised.
template <Features kF, class R>
[[gnu::flatten]] inline void contact_lanes(const BasicContactParams<R>& params, R dt, int count,
                                           BasicContactLanes<R>& b) {
  static_assert(contact_lanes_supported<kF>());
  using C = SelectingIn<R>;
  const BasicContactParams<R> p =
      params;  // a copy: the batch's stores cannot change it, so it stays in registers
#pragma GCC ivdep
  for (int l = 0; l < count; ++l) {
    const BasicPairSeparation<R> s = pair_separation<C>(BasicVec3<R>{b.dx[l], b.dy[l], b.dz[l]}, b.dist2[l]);
    const BasicContactKinematics<R> c = pair_kinematics(
        s.d, s.dist, b.ri[l], b.rj[l], BasicVec3<R>{b.vix[l], b.viy[l], b.viz[l]},
        BasicVec3<R>{b.vjx[l], b.vjy[l], b.vjz[l]}, BasicVec3<R>{b.wix[l], b.wiy[l], b.wiz[l]},
        BasicVec3<R>{b.wjx[l], b.wjy[l], b.wjz[l]}, BasicPairConstants<R>{b.sqrt_m_eff[l], b.r_eff[l]});
    BasicContactHistory<typename C::Flag> h{{{b.tx[l], b.ty[l], b.tz[l]}, b.t_stuck[l]},
                                            {{b.rx[l], b.ry[l], b.rz[l]}, b.r_stuck[l]}};
    const BasicPairLoads<R> out = pair_loads(c, contact_forces<kF, C>(p, c, h, dt), b.rj[l]);

    b.tx[l] = h.tangential.spring.x, b.ty[l] = h.tangential.spring.y, b.tz[l] = h.tangential.spring.z;
    b.t_stuck[l] = h.tangential.stuck;
    b.rx[l] = h.rolling.spring.x, b.ry[l] = h.rolling.spring.y, b.rz[l] = h.rolling.spring.z;
    b.r_stuck[l] = h.rolling.stuck;
    b.fx[l] = out.force.x, b.fy[l] = out.force.y, b.fz[l] = out.force.z;
    b.tix[l] = out.torque_i.x, b.tiy[l] = out.torque_i.y, b.tiz[l] = out.torque_i.z;
    b.tjx[l] = out.torque_j.x, b.tjy[l] = out.torque_j.y, b.tjz[l] = out.torque_j.z;
    b.gap[l] = c.gap;
  }
}

}  // namespace spreadsim
