// Saint Venant-Kirchhoff hyperelasticity in plane strain (x-z plane, extruded along y), total Lagrangian.
//   E = (F^T F - I) / 2,   S = lambda tr(E) I + 2 mu E,   W = lambda/2 tr(E)^2 + mu E:E   (per reference
//   volume)
// Plane strain: F_yy = 1, so E_yy = 0 and the in-plane 2x2 tensors carry everything the forces need
// (S_yy = lambda tr(E) only enters the out-of-plane reaction). Pure, allocation-free.
//
// The 2x2 algebra is written out (M2), not Eigen's Matrix2d: with -march=native Eigen vectorises these
// products with fused multiply-adds, which rounds differently (measured: 69 % of random 2x2 products differ
// in the last bit), so the skin, and with it every flexible-roller run, would no longer be bitwise the same
// as before.
#pragma once
#include <cmath>

#include "kernels/walls/xz.hpp"

namespace spreadsim::fem {

using walls::XZ;

// 2x2 tensor in the (x, z) basis: [[xx, xz], [zx, zz]].
struct M2 {
  double xx = 0.0, xz = 0.0, zx = 0.0, zz = 0.0;
};

inline constexpr M2 operator*(const M2& a, const M2& b) {
  return {a.xx * b.xx + a.xz * b.zx, a.xx * b.xz + a.xz * b.zz, a.zx * b.xx + a.zz * b.zx,
          a.zx * b.xz + a.zz * b.zz};
}
inline constexpr XZ operator*(const M2& a, XZ v) {
  return {a.xx * v.x + a.xz * v.z, a.zx * v.x + a.zz * v.z};
}
inline constexpr M2 transpose(const M2& a) { return {a.xx, a.zx, a.xz, a.zz}; }
inline constexpr double trace(const M2& a) { return a.xx + a.zz; }
inline constexpr double ddot(const M2& a, const M2& b) {
  return a.xx * b.xx + a.xz * b.xz + a.zx * b.zx + a.zz * b.zz;
}
// a (x) b: the dyad with components a_i b_j.
inline constexpr M2 outer(XZ a, XZ b) { return {a.x * b.x, a.x * b.z, a.z * b.x, a.z * b.z}; }

struct SvkMaterial {
  double lambda_pa = 0.0;  // first Lame constant
  double mu_pa = 0.0;      // shear modulus
  double density_kg_m3 = 0.0;
};

inline constexpr SvkMaterial svk_from_young(double youngs_pa, double poisson, double density_kg_m3) {
  return {youngs_pa * poisson / ((1.0 + poisson) * (1.0 - 2.0 * poisson)),
          youngs_pa / (2.0 * (1.0 + poisson)), density_kg_m3};
}

// Dilatational (P-) wave speed sqrt((lambda + 2 mu) / rho): the fastest wave, so it sets the explicit step.
inline double dilatational_wave_speed(const SvkMaterial& m) {
  return std::sqrt((m.lambda_pa + 2.0 * m.mu_pa) / m.density_kg_m3);
}
inline double shear_wave_speed(const SvkMaterial& m) { return std::sqrt(m.mu_pa / m.density_kg_m3); }

inline constexpr M2 green_strain(const M2& F) {
  const M2 C = transpose(F) * F;
  return {0.5 * (C.xx - 1.0), 0.5 * C.xz, 0.5 * C.zx, 0.5 * (C.zz - 1.0)};
}

// The two parts of S separately, so an element can integrate them with different rules (selective
// integration).
inline constexpr M2 svk_stress_shear(const M2& E, double mu) {
  return {2 * mu * E.xx, 2 * mu * E.xz, 2 * mu * E.zx, 2 * mu * E.zz};
}
inline constexpr M2 svk_stress_volumetric(const M2& E, double lambda) {
  const double s = lambda * trace(E);
  return {s, 0.0, 0.0, s};
}
inline constexpr M2 svk_stress(const M2& E, const SvkMaterial& m) {
  const M2 a = svk_stress_shear(E, m.mu_pa), b = svk_stress_volumetric(E, m.lambda_pa);
  return {a.xx + b.xx, a.xz, a.zx, a.zz + b.zz};
}
inline constexpr double svk_energy_shear(const M2& E, double mu) { return mu * ddot(E, E); }
inline constexpr double svk_energy_volumetric(const M2& E, double lambda) {
  const double t = trace(E);
  return 0.5 * lambda * t * t;
}

}  // namespace spreadsim::fem
