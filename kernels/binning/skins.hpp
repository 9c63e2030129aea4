// Per-particle neighbour skins (numerics.skin_mode = "per_particle"). Pair (i, j) is listed when
// dist < r_i + r_j + a + h_i + h_j (a: the adhesion reach, h: half-skins chosen at the rebuild); the list
// stays valid while every particle has moved less than its own h_i since the rebuild: an unlisted pair had
// dist0 >= r_i + r_j + a + h_i + h_j and now dist >= dist0 - d_i - d_j > r_i + r_j + a. With h_i = skin / 2
// for all this is the uniform rule.
#pragma once
namespace spreadsim {

// A particle's half-skin: the distance it travels in `target_steps` steps from its speed and acceleration at
// the rebuild (|v| T + |a| T^2 / 2, T = target_steps dt), within [min_half_skin_m, max_half_skin_m]. Only the
// centre's displacement matters (a spinning particle's surface speed does not), so the resting majority keeps
// the minimum and the few fast ones (carried or struck by a tool) get a skin that lasts about target_steps.
inline double per_particle_half_skin(double speed_m_s, double accel_m_s2, double dt_s, double target_steps,
                                     double min_half_skin_m, double max_half_skin_m) {
  const double t = target_steps * dt_s;
  const double travel = speed_m_s * t + 0.5 * accel_m_s2 * t * t;
  if (!(travel > min_half_skin_m)) return min_half_skin_m;  // also a NaN (the step's guard reports it)
  return travel < max_half_skin_m ? travel : max_half_skin_m;
}

}  // namespace spreadsim
