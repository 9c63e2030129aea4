// Velocity Verlet over one particle (physics.md section 6): a half kick, a drift, and after the force
// evaluation the second half kick. Forces are evaluated from the half-step velocities.
#pragma once
#include "kernels/math/vec3.hpp"

namespace spreadsim {

inline void half_kick(Vec3& v, Vec3& w, Vec3 force, Vec3 torque, Vec3 gravity, double inv_mass,
                      double inv_inertia, double half_dt) {
  v += half_dt * (inv_mass * force + gravity);
  w += (half_dt * inv_inertia) * torque;
}

inline void drift(Vec3& x, Vec3 v, double dt) { x += dt * v; }

}  // namespace spreadsim
