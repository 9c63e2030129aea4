// The first half-kick and the drift (physics.md section 6) over a run of consecutive particles that all move,
// written so the compiler vectorises it across particles: no branch per particle (the periodic wrap, the
// minimum image and the removal test are selects), the guards folded into counts. Per particle the
// arithmetic is that of half_kick, drift and wrap_periodic, operation for operation (contraction is off), so
// the result is bitwise theirs. GCC 12 if-converts the selects only without -ftrapping-math, and does not
// vectorise a select stored into an interleaved (x, y, z) group: the caller passes only particles that move
// (the freeze's sleepers are left out by runs of awake particles) and compiles it with -fno-trapping-math,
// which changes no value.
#pragma once
#include <cmath>
#include <cstddef>
#include <limits>

#include "kernels/binning/cells.hpp"
#include "kernels/math/vec3.hpp"

namespace spreadsim {

struct KickDriftConstants {
  double dt = 0.0, half_dt = 0.0;
  Vec3 gravity;
  bool periodic[3] = {false, false, false};
  Vec3 box_lo, box_length;
  // SystemModel::outside: the kept box, and the drop beyond the bed's end
  Vec3 keep_lo, keep_hi;
  double bed_end_x = 0.0, drop_z = 0.0;
  double max_speed2 = 0.0;
  double skin_weight = 0.0;  // 1: the measure is d^2 - h_i^2 (per-particle skins); 0: d^2
};

// What a block found: a particle with a non-finite state, one faster than the guard, one that left the
// domain (their ids are looked up afterwards: these are rare).
struct KickDriftFlags {
  bool non_finite = false, too_fast = false, left = false;
};

namespace detail {
// wrap_periodic (kernels/binning/cells.hpp) without its early return: the same value for every p.
inline double wrap_periodic_select(double p, double lo, double length) {
  const double q = p - lo;
  const bool inside = (q >= 0.0) & (q < length);
  double r = q - length * std::floor(q / length);
  r = r >= length ? r - length : r;
  r = r < 0.0 ? 0.0 : r;
  return inside ? p : lo + r;
}
}  // namespace detail

// Particles [0, n) of the spans: x, v, w advanced, measure[i] the rebuild trigger's measure (-inf for a
// particle that left). x0: the positions at the last rebuild; skin2: h_i^2. kTwice: the last step's second
// half-kick was deferred, so the velocities take half_kick's increment twice (bitwise two half_kicks with the
// same force). A template parameter: as a select, GCC 12 no longer vectorises the loop.
template <bool kTwice>
inline KickDriftFlags kick_drift_block(std::size_t n, Vec3* __restrict x, Vec3* __restrict v,
                                       Vec3* __restrict w, const Vec3* __restrict f, const Vec3* __restrict t,
                                       const double* __restrict inv_m, const double* __restrict inv_i,
                                       const Vec3* __restrict x0, const double* __restrict skin2,
                                       const KickDriftConstants& c, double* __restrict measure) {
  const double dt = c.dt, half = c.half_dt, gx = c.gravity.x, gy = c.gravity.y, gz = c.gravity.z;
  const bool px = c.periodic[0], py = c.periodic[1], pz = c.periodic[2];
  const double lx = c.box_lo.x, ly = c.box_lo.y, lz = c.box_lo.z;
  const double Lx = c.box_length.x, Ly = c.box_length.y, Lz = c.box_length.z;
  const double skin_weight = c.skin_weight, max_v2 = c.max_speed2;
  const double minus_inf = -std::numeric_limits<double>::infinity();
  const double klx = c.keep_lo.x, kly = c.keep_lo.y, klz = c.keep_lo.z;
  const double khx = c.keep_hi.x, khy = c.keep_hi.y, khz = c.keep_hi.z;
  const double bed_end_x = c.bed_end_x, drop_z = c.drop_z;
  int bad = 0, fast = 0, left = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double im = inv_m[i], ii = half * inv_i[i];
    // half_kick's increments, added once or (a deferred kick) twice
    const double kvx = half * (im * f[i].x + gx), kvy = half * (im * f[i].y + gy),
                 kvz = half * (im * f[i].z + gz);
    const double kwx = ii * t[i].x, kwy = ii * t[i].y, kwz = ii * t[i].z;
    double vx = v[i].x, vy = v[i].y, vz = v[i].z, wx = w[i].x, wy = w[i].y, wz = w[i].z;
    if constexpr (kTwice) {
      vx = vx + kvx, vy = vy + kvy, vz = vz + kvz;
      wx = wx + kwx, wy = wy + kwy, wz = wz + kwz;
    }
    vx = vx + kvx, vy = vy + kvy, vz = vz + kvz;
    wx = wx + kwx, wy = wy + kwy, wz = wz + kwz;
    double xx = x[i].x + dt * vx, xy = x[i].y + dt * vy, xz = x[i].z + dt * vz;
    // a - a is 0 for a finite a and NaN otherwise: one test for the nine numbers
    const double probe = ((xx - xx) + (xy - xy) + (xz - xz)) + ((vx - vx) + (vy - vy) + (vz - vz)) +
                         ((wx - wx) + (wy - wy) + (wz - wz));
    bad += !(probe == 0.0);
    fast += vx * vx + vy * vy + vz * vz > max_v2;
    xx = px ? detail::wrap_periodic_select(xx, lx, Lx) : xx;
    xy = py ? detail::wrap_periodic_select(xy, ly, Ly) : xy;
    xz = pz ? detail::wrap_periodic_select(xz, lz, Lz) : xz;
    const bool inside = (xx >= klx) & (xx <= khx) & (xy >= kly) & (xy <= khy) & (xz >= klz) & (xz <= khz);
    const bool out = (!inside) | ((xx > bed_end_x) & (xz < drop_z));
    left += out;
    double dx = xx - x0[i].x, dy = xy - x0[i].y, dz = xz - x0[i].z;
    dx = px ? min_image_wrapped(dx, Lx) : dx;
    dy = py ? min_image_wrapped(dy, Ly) : dy;
    dz = pz ? min_image_wrapped(dz, Lz) : dz;
    const double d2 = (dx * dx + dy * dy + dz * dz) - skin_weight * skin2[i];
    measure[i] = out ? minus_inf : d2;
    x[i] = {xx, xy, xz};
    v[i] = {vx, vy, vz};
    w[i] = {wx, wy, wz};
  }
  return {bad != 0, fast != 0, left != 0};
}

}  // namespace spreadsim
