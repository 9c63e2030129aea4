// The 4-node bilinear quadrilateral in plane strain, total Lagrangian, Saint Venant-Kirchhoff (svk.hpp).
//
// Nodes are counter-clockwise in the (x, z) drawing (x right, z up); natural coordinates (xi, eta) in [-1,
// 1]^2 with node 0 at (-1,-1), 1 at (1,-1), 2 at (1,1), 3 at (-1,1); N_a = (1 + xi_a xi)(1 + eta_a eta) / 4.
// Internal force f_a = depth * integral over the reference element of P grad_X N_a, P = F S; it is the
// gradient of the strain energy U = depth * integral W (tested by finite differences).
//
// Integration rules:
//  - Full: 2x2 Gauss for all of S.
//  - Selective (default of the skin): 2x2 Gauss for the shear part 2 mu E, one centroid point for the
//  volumetric part
//    lambda tr(E) I. At nu = 0.45 (lambda = 9 mu) fully integrated bilinear quads stiffen in bending-like
//    modes (volumetric locking: 2x2 points impose near-incompressibility at 4 places per element); the
//    one-point volumetric term removes that while the fully integrated shear part keeps the element free of
//    hourglass modes. Both parts are proper energies, so the scheme stays conservative, objective and passes
//    the patch test.
// Everything an element needs of its reference geometry is precomputed once (QuadRef). Pure, allocation-free.
#pragma once
#include <algorithm>
#include <array>
#include <cmath>

#include "kernels/fem/svk.hpp"

namespace spreadsim::fem {

enum class QuadRule { Full, Selective };

inline constexpr double kNodeXi[4] = {-1.0, 1.0, 1.0, -1.0};
inline constexpr double kNodeEta[4] = {-1.0, -1.0, 1.0, 1.0};
inline constexpr double kGauss = 0.57735026918962576451;  // 1/sqrt(3)
inline constexpr double kGaussXi[4] = {-kGauss, kGauss, kGauss, -kGauss};
inline constexpr double kGaussEta[4] = {-kGauss, -kGauss, kGauss, kGauss};

using Quad = std::array<XZ, 4>;

inline constexpr double shape(int a, double xi, double eta) {
  return 0.25 * (1.0 + kNodeXi[a] * xi) * (1.0 + kNodeEta[a] * eta);
}

// Reference-configuration data of one element: shape-function gradients dN_a/dX and weights.
struct QuadRef {
  XZ grad[4][4];   // grad[g][a] = dN_a/dX at Gauss point g (1/m)
  double wdet[4];  // Gauss weight (1) * det J0 at point g (m^2)
  XZ grad_c[4];    // dN_a/dX at the centroid (1/m)
  double area_m2;  // reference area (det J0 is linear in xi, eta, so 4 det J0(0) is exact)
  bool valid;      // false if det J0 <= 0 anywhere checked (inverted or clockwise element)
};

// dN/dX at (xi, eta) and det J0 (J0 = dX/d(xi, eta)).
inline double quad_gradients(const Quad& X, double xi, double eta, XZ (&g)[4]) {
  double dNdxi[4], dNdeta[4];
  for (int a = 0; a < 4; ++a) {
    dNdxi[a] = 0.25 * kNodeXi[a] * (1.0 + kNodeEta[a] * eta);
    dNdeta[a] = 0.25 * kNodeEta[a] * (1.0 + kNodeXi[a] * xi);
  }
  double j11 = 0, j12 = 0, j21 = 0, j22 = 0;  // j11 = dx/dxi, j12 = dx/deta, j21 = dz/dxi, j22 = dz/deta
  for (int a = 0; a < 4; ++a) {
    j11 += X[a].x * dNdxi[a];
    j12 += X[a].x * dNdeta[a];
    j21 += X[a].z * dNdxi[a];
    j22 += X[a].z * dNdeta[a];
  }
  const double det = j11 * j22 - j12 * j21;
  const double inv = 1.0 / det;
  for (int a = 0; a < 4; ++a) {  // [dN/dx, dN/dz] = J^-T [dN/dxi, dN/deta]
    g[a].x = inv * (j22 * dNdxi[a] - j21 * dNdeta[a]);
    g[a].z = inv * (-j12 * dNdxi[a] + j11 * dNdeta[a]);
  }
  return det;
}

inline QuadRef quad_reference(const Quad& X) {
  QuadRef r{};
  r.valid = true;
  for (int gp = 0; gp < 4; ++gp) {
    const double det = quad_gradients(X, kGaussXi[gp], kGaussEta[gp], r.grad[gp]);
    r.wdet[gp] = det;  // 2x2 Gauss weights are 1
    r.valid = r.valid && det > 0.0;
  }
  const double det_c = quad_gradients(X, 0.0, 0.0, r.grad_c);
  r.area_m2 = 4.0 * det_c;
  r.valid = r.valid && det_c > 0.0;
  return r;
}

// F = sum_a x_a (x) dN_a/dX with the given gradients.
inline M2 deformation_gradient(const Quad& x, const XZ (&g)[4]) {
  M2 F;
  for (int a = 0; a < 4; ++a) {
    F.xx += x[a].x * g[a].x;
    F.xz += x[a].x * g[a].z;
    F.zx += x[a].z * g[a].x;
    F.zz += x[a].z * g[a].z;
  }
  return F;
}

// F at Gauss point gp (0..3) or, for gp = 4, at the centroid.
inline M2 quad_deformation_gradient(const QuadRef& r, const Quad& x, int gp) {
  return deformation_gradient(x, gp < 4 ? r.grad[gp] : r.grad_c);
}

struct QuadResponse {
  XZ force[4];      // internal force on each node (N): the force the element's stress exerts is -force
  double energy_j;  // strain energy of the element (J)
};

// Internal nodal forces f_a = dU/dx_a and the strain energy, for an element of out-of-plane depth depth_m.
inline QuadResponse quad_internal_force(const QuadRef& r, const Quad& x, const SvkMaterial& m, QuadRule rule,
                                        double depth_m) noexcept {
  QuadResponse out{};
  const bool selective = rule == QuadRule::Selective;
  for (int gp = 0; gp < 4; ++gp) {
    const M2 F = deformation_gradient(x, r.grad[gp]);
    const M2 E = green_strain(F);
    const M2 S = selective ? svk_stress_shear(E, m.mu_pa) : svk_stress(E, m);
    const M2 P = F * S;
    const double w = r.wdet[gp] * depth_m;
    for (int a = 0; a < 4; ++a) out.force[a] = out.force[a] + w * (P * r.grad[gp][a]);
    out.energy_j += w * (selective ? svk_energy_shear(E, m.mu_pa)
                                   : svk_energy_shear(E, m.mu_pa) + svk_energy_volumetric(E, m.lambda_pa));
  }
  if (selective) {
    const M2 F = deformation_gradient(x, r.grad_c);
    const M2 E = green_strain(F);
    const M2 P = F * svk_stress_volumetric(E, m.lambda_pa);
    const double w = r.area_m2 * depth_m;
    for (int a = 0; a < 4; ++a) out.force[a] = out.force[a] + w * (P * r.grad_c[a]);
    out.energy_j += w * svk_energy_volumetric(E, m.lambda_pa);
  }
  return out;
}

// Row-sum lumped mass: m_a = rho depth integral N_a dA (2x2 Gauss, exact for the bilinear quad).
inline std::array<double, 4> quad_lumped_mass(const QuadRef& r, double density_kg_m3, double depth_m) {
  std::array<double, 4> m{};
  for (int gp = 0; gp < 4; ++gp)
    for (int a = 0; a < 4; ++a)
      m[a] += density_kg_m3 * depth_m * r.wdet[gp] * shape(a, kGaussXi[gp], kGaussEta[gp]);
  return m;
}

// Critical step of an explicit central-difference update with lumped mass: dt = safety * h / c, c the
// dilatational wave speed and h = 1 / sqrt(1/a^2 + 1/b^2), where a, b are the element's two heights (area /
// the longer of each pair of opposite edges). For a rectangle hx x hz this is the classical bound 2/omega_max
// with omega_max = 2 c sqrt(1/hx^2 + 1/hz^2) of the lumped bilinear element; it tends to the 1D bound h/c for
// a slender element. safety < 1 covers distortion, damping and the softening of the current configuration.
inline double quad_critical_dt(const Quad& X, double wave_speed_m_s, double safety) {
  const double area =
      0.5 * std::abs((X[2].x - X[0].x) * (X[3].z - X[1].z) - (X[3].x - X[1].x) * (X[2].z - X[0].z));
  const double l01 = norm(X[1] - X[0]), l12 = norm(X[2] - X[1]), l23 = norm(X[3] - X[2]),
               l30 = norm(X[0] - X[3]);
  const double a = area / std::max(l01, l23), b = area / std::max(l12, l30);
  const double h = 1.0 / std::sqrt(1.0 / (a * a) + 1.0 / (b * b));
  return safety * h / wave_speed_m_s;
}

}  // namespace spreadsim::fem
