#include "runtime/engine/fem_skin.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "runtime/errors.hpp"

namespace spreadsim {

namespace {
XZ rigid_velocity(XZ v_centre, double omega, XZ r) {
  // (0, omega, 0) x (r.x, 0, r.z) = (omega r.z, 0, -omega r.x)
  return {v_centre.x + omega * r.z, v_centre.z - omega * r.x};
}
}  // namespace

FemSkin::FemSkin(Device& device, const FemSkinParams& params) : dev_(device), p_(params) {
  if (p_.segments < 3 || p_.layers < 1 || !(p_.outer_radius_m > p_.inner_radius_m) ||
      !(p_.inner_radius_m > 0.0) || !(p_.youngs_modulus_pa > 0.0) ||
      !(p_.poisson_ratio > -1.0 && p_.poisson_ratio < 0.5) || !(p_.density_kg_m3 > 0.0) ||
      !(p_.depth_m > 0.0) || !(p_.mass_damping_1_s >= 0.0) || !(p_.dt_safety > 0.0 && p_.dt_safety <= 1.0))
    throw InputError("FemSkinParams: invalid geometry, material or step settings");
  mat_ = fem::svk_from_young(p_.youngs_modulus_pa, p_.poisson_ratio, p_.density_kg_m3);
  const int N = p_.segments, L = p_.layers;
  const std::size_t nn = static_cast<std::size_t>(N) * (L + 1);
  X_.resize(nn);
  for (int l = 0; l <= L; ++l) {
    const double r = p_.inner_radius_m + (p_.outer_radius_m - p_.inner_radius_m) * l / L;
    for (int j = 0; j < N; ++j) {
      const double th = 2.0 * std::numbers::pi * j / N;
      X_[l * N + j] = p_.centre_m + XZ{r * std::cos(th), r * std::sin(th)};
    }
  }
  x_ = X_;
  v_.assign(nn, XZ{});
  fint_.assign(nn, XZ{});
  fdamp_.assign(nn, XZ{});
  fext_.assign(nn, XZ{});
  m_.assign(nn, 0.0);
  n_free_begin_ = p_.inner_dirichlet ? static_cast<std::size_t>(N) : 0;

  const double c = fem::dilatational_wave_speed(mat_);
  dt_crit_ = 1e300;
  for (int l = 0; l < L; ++l)
    for (int j = 0; j < N; ++j) {
      const int jn = (j + 1) % N;
      const std::array<int, 4> en = {l * N + j, (l + 1) * N + j, (l + 1) * N + jn, l * N + jn};
      const fem::Quad Xe = {X_[en[0]], X_[en[1]], X_[en[2]], X_[en[3]]};
      const fem::QuadRef ref = fem::quad_reference(Xe);
      if (!ref.valid) throw std::logic_error("FemSkin: inverted element in the ring mesh");
      const auto me = fem::quad_lumped_mass(ref, p_.density_kg_m3, p_.depth_m);
      for (int a = 0; a < 4; ++a) m_[en[a]] += me[a];
      dt_crit_ = std::min(dt_crit_, fem::quad_critical_dt(Xe, c, p_.dt_safety));
      elem_nodes_.push_back(en);
      elem_ref_.push_back(ref);
    }
  elem_force_.assign(elem_nodes_.size() * 4, XZ{});
  elem_energy_.assign(elem_nodes_.size(), 0.0);

  // Node -> (element, corner) lists in increasing element order: the gather order, fixed at construction.
  std::vector<int> count(nn + 1, 0);
  for (const auto& en : elem_nodes_)
    for (int a = 0; a < 4; ++a) ++count[en[a] + 1];
  node_adj_begin_.assign(nn + 1, 0);
  for (std::size_t i = 0; i < nn; ++i) node_adj_begin_[i + 1] = node_adj_begin_[i] + count[i + 1];
  node_adj_.assign(node_adj_begin_[nn], 0);
  std::vector<int> fill(node_adj_begin_.begin(), node_adj_begin_.end() - 1);
  for (std::size_t e = 0; e < elem_nodes_.size(); ++e)
    for (int a = 0; a < 4; ++a) node_adj_[fill[elem_nodes_[e][a]]++] = static_cast<int>(e * 4 + a);

  pose0_ = pose1_ = Pose{p_.centre_m, 0.0, {}, 0.0};
}

void FemSkin::set_core_pose(XZ centre, double angle_rad, XZ velocity, double omega_rad_s) {
  pose1_ = Pose{centre, angle_rad, velocity, omega_rad_s};
}

void FemSkin::reset_rigid(XZ centre, double angle_rad, XZ velocity, double omega_rad_s) {
  pose0_ = pose1_ = Pose{centre, angle_rad, velocity, omega_rad_s};
  for (std::size_t i = 0; i < x_.size(); ++i) {
    const XZ r = walls::rotate_y(X_[i] - p_.centre_m, angle_rad);
    x_[i] = centre + r;
    v_[i] = rigid_velocity(velocity, omega_rad_s, r);
  }
  update_forces();
}

void FemSkin::clear_external() { std::fill(fext_.begin(), fext_.end(), XZ{}); }

void FemSkin::add_surface_load(int segment, double xi, XZ force_n) {
  const int N = p_.segments;
  const std::size_t o = static_cast<std::size_t>(p_.layers) * N;
  const int s = ((segment % N) + N) % N;
  fext_[o + s] = fext_[o + s] + (1.0 - xi) * force_n;
  fext_[o + (s + 1) % N] = fext_[o + (s + 1) % N] + xi * force_n;
}

XZ FemSkin::surface_point(int segment, double xi) const {
  const auto o = outer_nodes();
  const int N = p_.segments, s = ((segment % N) + N) % N;
  return (1.0 - xi) * o[s] + xi * o[(s + 1) % N];
}

XZ FemSkin::surface_velocity(int segment, double xi) const {
  const std::size_t o = static_cast<std::size_t>(p_.layers) * p_.segments;
  const int N = p_.segments, s = ((segment % N) + N) % N;
  return (1.0 - xi) * v_[o + s] + xi * v_[o + (s + 1) % N];
}

XZ FemSkin::reference_surface_point(int segment, double xi) const {
  const std::size_t o = static_cast<std::size_t>(p_.layers) * p_.segments;
  const int N = p_.segments, s = ((segment % N) + N) % N;
  return (1.0 - xi) * X_[o + s] + xi * X_[o + (s + 1) % N];
}

std::span<const XZ> FemSkin::outer_nodes() const {
  return std::span<const XZ>(x_).subspan(static_cast<std::size_t>(p_.layers) * p_.segments, p_.segments);
}
std::span<const XZ> FemSkin::outer_external_loads() const {
  return std::span<const XZ>(fext_).subspan(static_cast<std::size_t>(p_.layers) * p_.segments, p_.segments);
}

FemSkin::Pose FemSkin::interpolate(double s, double dt) const {
  // Cubic Hermite on [0, 1] for the centre and the angle; rates are the derivative of the same cubic.
  const double s2 = s * s, s3 = s2 * s;
  const double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s, h01 = -2 * s3 + 3 * s2, h11 = s3 - s2;
  const double d00 = 6 * s2 - 6 * s, d10 = 3 * s2 - 4 * s + 1, d01 = -6 * s2 + 6 * s, d11 = 3 * s2 - 2 * s;
  const Pose& a = pose0_;
  const Pose& b = pose1_;
  Pose p;
  p.centre = h00 * a.centre + (h10 * dt) * a.velocity + h01 * b.centre + (h11 * dt) * b.velocity;
  p.angle = h00 * a.angle + h10 * dt * a.omega + h01 * b.angle + h11 * dt * b.omega;
  p.velocity = (1.0 / dt) * (d00 * a.centre + d01 * b.centre) + d10 * a.velocity + d11 * b.velocity;
  p.omega = (d00 * a.angle + d01 * b.angle) / dt + d10 * a.omega + d11 * b.omega;
  return p;
}

void FemSkin::apply_dirichlet(const Pose& pose) {
  dev_.launch("fem_dirichlet", n_free_begin_, [&](std::size_t i) {
    const XZ r = walls::rotate_y(X_[i] - p_.centre_m, pose.angle);
    x_[i] = pose.centre + r;
    v_[i] = rigid_velocity(pose.velocity, pose.omega, r);
  });
}

void FemSkin::compute_forces(const Pose& pose) {
  dev_.launch(
      "fem_element_forces", elem_nodes_.size(),
      [&](std::size_t e) {
        const auto& en = elem_nodes_[e];
        const fem::Quad xe = {x_[en[0]], x_[en[1]], x_[en[2]], x_[en[3]]};
        const fem::QuadResponse r = fem::quad_internal_force(elem_ref_[e], xe, mat_, p_.rule, p_.depth_m);
        for (int a = 0; a < 4; ++a) elem_force_[e * 4 + a] = r.force[a];
        elem_energy_[e] = r.energy_j;
      },
      64);
  const double am = p_.mass_damping_1_s;
  dev_.launch("fem_node_gather", x_.size(), [&](std::size_t i) {
    XZ f{};
    for (int k = node_adj_begin_[i]; k < node_adj_begin_[i + 1]; ++k) f = f + elem_force_[node_adj_[k]];
    fint_[i] = f;
    const XZ vrel =
        p_.inner_dirichlet ? v_[i] - rigid_velocity(pose.velocity, pose.omega, x_[i] - pose.centre) : v_[i];
    fdamp_[i] = (-am * m_[i]) * vrel;
  });
}

void FemSkin::update_forces() { compute_forces(pose0_); }

void FemSkin::step(double dt_s) {
  if (!(dt_s > 0.0)) return;
  const int n = std::max(1, static_cast<int>(std::ceil(dt_s / dt_crit_ * (1.0 - 1e-12))));
  last_subcycles_ = n;
  const double h = dt_s / n;
  const std::size_t nn = x_.size(), b = n_free_begin_;
  for (int k = 0; k < n; ++k) {
    // Half kick and drift of the free nodes; a_n = (f_ext - f_int + f_damp) / m with the forces of the last
    // evaluation (t_n, half-step velocity of the last step for the damping) and the current loads.
    dev_.launch("fem_kick_drift", nn - b, [&](std::size_t q) {
      const std::size_t i = q + b;
      const XZ a = (1.0 / m_[i]) * (fext_[i] - fint_[i] + fdamp_[i]);
      v_[i] = v_[i] + (0.5 * h) * a;
      x_[i] = x_[i] + h * v_[i];
    });
    const Pose pose = p_.inner_dirichlet ? interpolate(static_cast<double>(k + 1) / n, dt_s) : pose0_;
    apply_dirichlet(pose);
    compute_forces(pose);  // damping from the half-step velocities (physics.md section 6)
    dev_.launch("fem_kick", nn - b, [&](std::size_t q) {
      const std::size_t i = q + b;
      const XZ a = (1.0 / m_[i]) * (fext_[i] - fint_[i] + fdamp_[i]);
      v_[i] = v_[i] + (0.5 * h) * a;
    });
  }
  pose0_ = pose1_;
}

std::vector<double> FemSkin::save_state() const {
  std::vector<double> out;
  for (const std::vector<XZ>* a : {&x_, &v_, &fint_, &fdamp_, &fext_})
    for (const XZ& q : *a) {
      out.push_back(q.x);
      out.push_back(q.z);
    }
  for (const Pose* pose : {&pose0_, &pose1_})
    for (double d :
         {pose->centre.x, pose->centre.z, pose->angle, pose->velocity.x, pose->velocity.z, pose->omega})
      out.push_back(d);
  return out;
}

void FemSkin::load_state(std::span<const double> state) {
  const std::size_t expected = 5 * 2 * x_.size() + 12;
  if (state.size() != expected)
    throw std::invalid_argument("FemSkin::load_state: " + std::to_string(state.size()) +
                                " values, expected " + std::to_string(expected) + " (another mesh?)");
  std::size_t k = 0;
  for (std::vector<XZ>* a : {&x_, &v_, &fint_, &fdamp_, &fext_})
    for (XZ& q : *a) {
      q.x = state[k++];
      q.z = state[k++];
    }
  for (Pose* pose : {&pose0_, &pose1_}) {
    pose->centre = {state[k], state[k + 1]};
    pose->angle = state[k + 2];
    pose->velocity = {state[k + 3], state[k + 4]};
    pose->omega = state[k + 5];
    k += 6;
  }
}

double FemSkin::strain_energy() {
  return dev_.reduce(
      "fem_strain_energy", elem_energy_.size(), 0.0, [&](std::size_t e) { return elem_energy_[e]; },
      [](double a, double c) { return a + c; });
}

double FemSkin::kinetic_energy() {
  return dev_.reduce(
      "fem_kinetic_energy", x_.size(), 0.0, [&](std::size_t i) { return 0.5 * m_[i] * norm2(v_[i]); },
      [](double a, double c) { return a + c; });
}

}  // namespace spreadsim
