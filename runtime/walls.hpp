// Walls and tools as rigid bodies that particles touch through the same contact laws as particle pairs
// (physics.md section 5). A body has a shape in its own frame, a prescribed motion, and contact parameters
// per particle material (its own friction, rolling friction and surface energy).
#pragma once
#include <string>
#include <vector>

#include "kernels/laws/contact_params.hpp"
#include "kernels/math/vec3.hpp"

namespace spreadsim {

enum class WallShape {
  PlaneZ,    // the half-space z < plane_z (a floor facing +z), optionally limited to x in [x_min, x_max]
};

struct WallBody {
  std::string name;
  WallShape shape = WallShape::PlaneZ;
  double plane_z = 0.0;
  double x_min = -1e300, x_max = 1e300;  // PlaneZ extent in x
  Vec3 centre0{};                        // body origin at t = 0 (world)
  std::vector<ContactParams> params;     // [material] contact parameters against this body
  bool adhesive = false;                 // any material adheres to it

  // Pose at the current time (set by update_pose).
  Vec3 centre{};
  double angle = 0.0;
  Vec3 velocity{};
  double omega = 0.0;
  double bound_x_lo = -1e300, bound_x_hi = 1e300, bound_z_lo = -1e300, bound_z_hi = 1e300;  // world AABB

  void update_pose(double t);
  // Velocity of the body's material point at world position p.
  Vec3 point_velocity(Vec3 p) const { return velocity + cross(Vec3{0.0, omega, 0.0}, p - centre); }
};

struct WallHit {
  Vec3 normal;   // unit vector from the particle centre towards the wall
  double gap;    // distance to the surface minus the radius (< 0: overlap)
  Vec3 point;    // contact point on the surface (world)
};

// Contacts of a sphere (centre x, radius r) with a body, within the extra reach (adhesion); at most 4.
int wall_hits(const WallBody& body, Vec3 x, double r, double reach, WallHit* out);

}  // namespace spreadsim
