// The immutable parameters of a run (System's model), read by System and its rooms.
#pragma once
#include <vector>

#include "kernels/laws/contact.hpp"
#include "runtime/engine/freeze.hpp"
#include "runtime/engine/neighbors.hpp"

namespace spreadsim {

// Immutable parameters of a run.
struct SystemModel {
  double dt_s = 5e-7;
  Vec3 gravity{0.0, 0.0, -9.81};  // the scene default (kDefaultGravity_m_s2); set from numerics.gravity
  PeriodicBox box;
  double skin_m = 8.1e-6;
  // Per-particle skins (numerics.skin_mode = "per_particle", kernels/binning/skins.hpp): at each rebuild a
  // particle's half-skin is the travel of skin_target_steps steps at its speed, within
  // [skin_m / 2, skin_max_m / 2], so the few fast particles do not force a rebuild every few steps. Off:
  // skin_m for all.
  bool per_particle_skins = false;
  double skin_target_steps = 50.0;
  double skin_max_m = 4.0 * 8.1e-6;
  int reorder_every = 1;  // reorder particles into cell order every N rebuilds (0: never)
  int material_count = 1;
  // numerics.pair_precision = "mixed": the pair law's SIMD lanes compute in float (16 lanes instead of 8);
  // positions, velocities, the per-particle sums and the stored springs stay double. Off: bitwise the scalar
  // law.
  bool mixed_pair_lanes = false;
  std::vector<ContactParams> pair_params;  // [material_count^2], symmetric
  Features features;              // normal law and optional terms compiled into the pair and wall loops
  double adhesion_reach_m = 0.0;  // largest adhesion cut-off gap of any pair or wall (0 without adhesion)
  // Removal: particles beyond these bounds are removed before the forces of the step they leave, and counted
  // by cause (RemovalCause). A particle beyond bed_end_x whose centre is below drop_z has fallen off the
  // bed's end.
  Vec3 keep_lo{-1e300, -1e300, -1e300};
  Vec3 keep_hi{1e300, 1e300, 1e300};
  double bed_end_x = 1e300;
  double drop_z = -1e300;
  // A particle removed behind this x (not over the top) left behind the reservoir's rear wall.
  double reservoir_rear_x = -1e300;
  bool outside(const Vec3& x) const {
    return !(x.x >= keep_lo.x && x.x <= keep_hi.x && x.y >= keep_lo.y && x.y <= keep_hi.y &&
             x.z >= keep_lo.z && x.z <= keep_hi.z) ||
           (x.x > bed_end_x && x.z < drop_z);
  }
  double max_overlap_fraction = 1.0;  // guard: overlap / smaller radius beyond this is interpenetration
  double max_speed_m_s = 0.0;    // guard: a particle faster than this is a numerical failure (0: no guard)
  double speed_scale_m_s = 0.0;  // the scene's fastest physical speed (walls, free fall); 0: unknown
  FreezeModel freeze;
};

}  // namespace spreadsim
