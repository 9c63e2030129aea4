#include "runtime/walls.hpp"

namespace spreadsim {

void WallBody::update_pose(double /*t*/) {
  centre = centre0;
  angle = 0.0;
  velocity = {};
  omega = 0.0;
  if (shape == WallShape::PlaneZ) {
    bound_x_lo = x_min;
    bound_x_hi = x_max;
    bound_z_lo = -1e300;
    bound_z_hi = plane_z;
  }
}

int wall_hits(const WallBody& body, Vec3 x, double r, double reach, WallHit* out) {
  switch (body.shape) {
    case WallShape::PlaneZ: {
      const double h = x.z - body.plane_z;
      if (h >= r + reach || x.x < body.x_min || x.x > body.x_max) return 0;
      // A centre below the plane (deep penetration) still pushes up: the normal stays -z.
      out[0].normal = {0.0, 0.0, -1.0};
      out[0].gap = h - r;
      out[0].point = {x.x, x.y, body.plane_z};
      return 1;
    }
  }
  return 0;
}

}  // namespace spreadsim
