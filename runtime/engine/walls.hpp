// Walls and tools as rigid bodies that particles touch through the same contact laws as particle pairs
// (physics.md section 5). A body has a prism shape (a polygon, a regular polygon, an exact cylinder, or a
// flat floor) in its own x-z frame, a prescribed motion, and contact parameters per particle material.
// The geometry is in kernels/walls/ (pure functions); this file holds the body state and the dispatch.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "kernels/laws/contact_params.hpp"
#include "kernels/math/vec3.hpp"
#include "kernels/walls/builders.hpp"
#include "kernels/walls/kinematics.hpp"
#include "kernels/walls/prism.hpp"

namespace spreadsim {

class FemSkin;
struct WallHit;

enum class WallShape {
  PlaneZ,          // the half-space below z = plane_z (a floor facing +z) for x in [x_min, x_max]
  Polygon,         // a closed polygon (solid body) or an open chain (two-sided thin wall)
  RegularPolygon,  // the faceted roller (vertices from walls::roller_polygon), circumradius radius_m
  Cylinder,        // an exact cylinder of radius radius_m
  Deformable,      // the outer surface of an FEM skin (the flexible roller), moving with its nodes
};

enum class WallMotionKind { Static, Tool, Piston };

struct WallBody {
  std::string name;
  WallShape shape = WallShape::PlaneZ;
  double plane_z = 0.0;
  double x_min = -1e300, x_max = 1e300;  // PlaneZ extent in x
  std::vector<walls::XZ> vertices;       // Polygon / RegularPolygon, body frame, counter-clockwise
  bool closed = true;
  double radius_m = 0.0;
  Vec3 centre0{};  // body origin at rest (world)
  WallMotionKind motion_kind = WallMotionKind::Static;
  walls::Motion motion;                // Tool: times relative to motion_start_s
  walls::PistonMotion piston;          // Piston: times relative to motion_start_s
  double motion_start_s = 1e300;       // the body rests at centre0 until then (armed by the stage runner)
  bool enabled = true;                 // disabled bodies (fill walls after the fill) touch nothing
  std::shared_ptr<FemSkin> skin;       // Deformable: the skin whose outer nodes are the surface
  double skin_reach_m = 0.0;           // Deformable: largest distance of an outer node from the core centre
  double skin_inner_m = 0.0;           // Deformable: smallest such distance
  std::vector<ContactParams> params;   // [material] contact parameters against this body
  bool rolling_spin_relative = false;  // rolling resistance from the particle's spin relative to the body's
  bool adhesive = false;               // any material adheres to it

  // Pose at the current time (update_pose).
  Vec3 centre{};
  double angle = 0.0;
  Vec3 velocity{};
  double omega = 0.0;
  double rolling_reference_omega = 0.0;  // omega when rolling_spin_relative, else 0 (subtracted from w_i.y)
  double bound_x_lo = -1e300, bound_x_hi = 1e300, bound_z_lo = -1e300, bound_z_hi = 1e300;  // world AABB

  void update_pose(double t);
  // Whether the body can turn (a tool with a rotation or an oscillation): then only a circle about its origin
  // bounds the surface between two poses.
  bool rotating() const {
    return motion_kind == WallMotionKind::Tool && (motion.omega != 0.0 || motion.osc_amplitude_rad != 0.0);
  }
  // The exact candidate test of the wall-candidate refresh: false only if no point of the body's surface
  // (over every pose it can take while its centre stays within the refresh's allowance) lies within `margin`
  // of x: the distance to the polygon (boxes: the box distance) for a body that does not turn, to the circle
  // about the origin that holds the shape for one that does (the rotating roller), the old bounding box for
  // the deformable skin.
  bool may_reach(Vec3 x, double margin) const;
  // Whether the body moves (or deforms) at any time in [t, t + horizon_s]: false for a static wall, a piston
  // at the end of its stroke, a tool resting until after t + horizon_s (the freeze's test for a moving body).
  bool in_motion(double t, double horizon_s) const;
  // Deformable: after the skin moved, the largest node distance from the centre (the contact search's bound).
  void update_skin_reach();
  // Velocity of the body's material point at world position p (a Deformable body: use hit_velocity).
  Vec3 point_velocity(Vec3 p) const { return walls::contact_point_velocity(velocity, omega, centre, p); }
  // Velocity of the surface at a hit: rigid-body motion, or the skin's nodes interpolated by the shape
  // functions.
  Vec3 hit_velocity(const WallHit& h) const;

 private:
  walls::ShapeView view_;
  std::vector<walls::XZ> normals_;  // Polygon / RegularPolygon: the segments' outward normals (view_.normals)
  double bound_radius_ = 0.0;       // circle about the body origin holding the shape
  walls::RotY rot_{}, rot_inv_{};   // rot_y(angle), rot_y(-angle) of the current pose (once per update_pose)
  bool box_ = false;                // a closed axis-aligned rectangle (walls::box_contacts' fast path)
  void refresh_view();
  friend int wall_hits(const WallBody&, Vec3, double, double, struct WallHit*);
};

struct WallHit {
  Vec3 normal;       // unit vector from the particle centre towards the wall
  double gap;        // distance to the surface minus the radius (< 0: overlap)
  Vec3 point;        // contact point on the surface (world)
  int segment = -1;  // Deformable: surface segment of the contact point
  double xi = 0.0;   // Deformable: position along the segment, 0..1 (shape functions 1 - xi, xi)
};

// Contacts of a sphere (centre x, radius r) with a body, within the extra reach (adhesion); at most 4.
// The first hit is the deepest-first order of the geometry kernel (it carries the body's contact history).
int wall_hits(const WallBody& body, Vec3 x, double r, double reach, WallHit* out);

}  // namespace spreadsim
