// The flexible roller's rubber skin (physics.md section 9): a ring of plane-strain SVK quads (kernels/fem/)
// on a rigid core whose pose is prescribed, integrated by explicit central differences (velocity Verlet form)
// with row-sum lumped mass.
//
// Mesh: a structured ring, `segments` nodes around x (layers + 1) radii, node (l, j) = l * segments + j, l =
// 0 the inner (core) radius, j counter-clockwise from +x in the (x, z) drawing: X = C0 + r_l (cos th_j, sin
// th_j), th_j = 2 pi j / segments. Element (l, j) has nodes (l, j), (l+1, j), (l+1, j+1), (l, j+1)
// (counter-clockwise). The outer surface is nodes l = layers, j = 0..segments-1; segment s runs from outer
// node s to outer node s+1 (mod segments), so it is a counter-clockwise polygon as kernels/walls/ expects; xi
// in [0, 1] along it.
//
// Core (Dirichlet): inner nodes sit at C(t) + R_y(alpha(t)) (X - C0) with velocity V + (0, omega, 0) x (x -
// C). set_core_pose() gives the pose at the END of the next step(); inside a step (subcycles) the pose is the
// cubic Hermite interpolant of the start and end poses and their rates (exact for a pose linear or cubic in
// time).
//
// Damping (key mass_damping_1_s, default 100 1/s): f_d = -alpha_M m_a (v_a - v_core(x_a)), mass-proportional
// but relative to the rigid motion of the core, so a roller turning rigidly feels no drag (absolute mass
// damping would make a spinning skin lag and twist). Every mode decays as exp(-alpha_M t / 2): with 100 1/s
// the start-up transient is down to e^-6.6 after 133 ms, while the damping ratio of the first torsional mode
// stays small (0.08 % at E, 2.5 % at E/1000).
//
// Loads: add_surface_load() accumulates point loads on the outer nodes with the segment's shape functions
// ((1 - xi) on node s, xi on node s+1); they stay constant over the next step() (all its subcycles) until
// clear_external(). Not thread-safe: call it from one thread, in a fixed order, for a deterministic result.
//
// Assembly: one parallel launch computes every element's 4 nodal forces into per-element slots, a second one
// gathers them per node in a fixed (element, corner) order: no races, bitwise identical for any thread count.
#pragma once
#include <span>
#include <vector>

#include "kernels/fem/quad.hpp"
#include "kernels/walls/xz.hpp"
#include "runtime/engine/device.hpp"

namespace spreadsim {

using walls::XZ;

struct FemSkinParams {
  double inner_radius_m = 4e-3;  // rigid core
  double outer_radius_m = 5e-3;  // rubber surface
  int segments = 232;            // nodes (and surface segments) around; 232 x 3 = 696 elements
  int layers = 3;                // elements through the thickness
  double youngs_modulus_pa = 5.53e6;
  double poisson_ratio = 0.45;
  double density_kg_m3 = 1200.0;
  double depth_m = 1e-3;  // out-of-plane depth (the periodic width); forces and masses are per this depth
  double mass_damping_1_s = 100.0;  // alpha_M, see the header comment; 0 = undamped
  double dt_safety = 0.9;           // factor on the element estimate in kernels/fem/quad.hpp
  fem::QuadRule rule = fem::QuadRule::Selective;
  bool inner_dirichlet = true;  // false: a free ring (no core), for tests
  XZ centre_m{};                // reference centre C0
};

class FemSkin {
 public:
  FemSkin(Device& device, const FemSkinParams& params);

  // Pose of the core at the end of the next step(): centre (m), angle alpha (rad, rotate_y sense), centre
  // velocity (m/s), omega (rad/s about +y).
  void set_core_pose(XZ centre, double angle_rad, XZ velocity, double omega_rad_s);
  // Put the whole skin rigidly in this pose (no strain, velocities of the rigid motion); start and end pose
  // both.
  void reset_rigid(XZ centre, double angle_rad, XZ velocity, double omega_rad_s);

  void clear_external();
  void add_surface_load(int segment, double xi, XZ force_n);

  XZ surface_point(int segment, double xi) const;
  XZ surface_velocity(int segment, double xi) const;
  XZ reference_surface_point(int segment, double xi) const;
  std::span<const XZ> outer_nodes() const;           // current positions, counter-clockwise
  std::span<const XZ> outer_external_loads() const;  // accumulated loads on the outer nodes (N)

  // Advance by dt, in n = ceil(dt / critical_dt()) equal subcycles.
  void step(double dt_s);
  // Last step()'s subcycle count.
  int last_subcycles() const { return last_subcycles_; }

  double critical_dt() const { return dt_crit_; }
  double strain_energy();
  double kinetic_energy();

  // Whole state, for tests and coupling.
  int segments() const { return p_.segments; }
  int layers() const { return p_.layers; }
  std::size_t node_count() const { return x_.size(); }
  std::size_t element_count() const { return elem_nodes_.size(); }
  std::span<const XZ> positions() const { return x_; }
  std::span<const XZ> velocities() const { return v_; }
  std::span<const XZ> reference_positions() const { return X_; }
  std::span<const double> masses() const { return m_; }
  std::span<const XZ> internal_forces() const {
    return fint_;
  }                                             // dU/dx at the current positions (no damping)
  std::span<XZ> positions_mut() { return x_; }  // tests: set a state, then call update_forces()
  std::span<XZ> velocities_mut() { return v_; }
  void update_forces();  // internal forces (and damping) from the current positions and velocities
  // The whole mutable state (positions, velocities, the forces the next step starts from, loads, poses) as a
  // flat array, for checkpoints; load_state() restores it bitwise (std::invalid_argument on a wrong length).
  std::vector<double> save_state() const;
  void load_state(std::span<const double> state);
  const FemSkinParams& params() const { return p_; }
  const fem::SvkMaterial& material() const { return mat_; }

 private:
  struct Pose {
    XZ centre;
    double angle = 0.0;
    XZ velocity;
    double omega = 0.0;
  };
  Pose interpolate(double s, double dt) const;  // Hermite between pose0_ and pose1_, s in [0, 1]
  void apply_dirichlet(const Pose& pose);
  void compute_forces(const Pose& pose);

  Device& dev_;
  FemSkinParams p_;
  fem::SvkMaterial mat_;
  double dt_crit_ = 0.0;
  int last_subcycles_ = 0;
  // nodes [0, n_free_begin_) are Dirichlet (the inner ring) when inner_dirichlet
  std::size_t n_free_begin_ = 0;

  std::vector<XZ> X_, x_, v_;            // reference, current position (m), velocity (m/s), per node
  std::vector<double> m_;                // lumped mass (kg), per node
  std::vector<XZ> fint_, fdamp_, fext_;  // internal (dU/dx), damping and external forces (N), per node
  std::vector<std::array<int, 4>> elem_nodes_;
  std::vector<fem::QuadRef> elem_ref_;
  std::vector<XZ> elem_force_;  // 4 per element
  std::vector<double> elem_energy_;
  std::vector<int> node_adj_begin_, node_adj_;  // CSR: node -> element * 4 + corner, fixed order
  Pose pose0_, pose1_;
};

}  // namespace spreadsim
