// Study family 6 check (study.md): how well a point on the rubber surface follows the core's angular
// oscillation alpha(t) = A sin(2 pi f t), A = 1 degree, f = 477.46 Hz (500 rpm equivalent), no particles, for
// E, E/10, E/100 and E/1000, recorded between 133 and 155 ms.
//
// Analytic reference: the steady in-plane torsional response of an elastic annulus a < r < b driven by a
// rigid core (plane strain, linear). The circumferential displacement u(r) e^{i w t} solves u'' + u'/r -
// u/r^2 + k^2 u = 0, k = w / c_s, c_s = sqrt(mu / rho), with u(a) = a A and a traction-free surface, u'(b) -
// u(b)/b = 0:
//   u = P J1(k r) + Q Y1(k r).
// The surface angle is G A sin(w t), G = u(b) / (b A): G -> 1 for a stiff layer, |G| > 1 below the first
// torsional eigenfrequency f1 (the root of the determinant), G < 0 (anti-phase) above it. f1 scales with
// sqrt(E): 8.66 kHz at E, 2.74 kHz at E/10, 0.87 kHz at E/100 and 0.27 kHz at E/1000, so f / f1 = 0.055,
// 0.17, 0.55 and 1.74. The skin's damping (100 1/s, relative to the core) removes the start-up transient and
// changes G by < 1e-3 off resonance; at E/1000 the shear strain reaches ~0.15 and SVK's nonlinearity shows,
// so the linear answer is checked there at a small amplitude.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <string>
#include <vector>

#include "kernels/walls/kinematics.hpp"
#include "runtime/engine/fem_skin.hpp"

namespace spreadsim {
namespace {

constexpr double kPi = std::numbers::pi;

// Bessel determinant pieces for the annulus; traction term p(k) J-part, q(k) Y-part at r = b.
struct Annulus {
  double a, b, cs;
  double det(double k) const {
    const double p = k * std::cyl_bessel_j(0, k * b) - 2 * std::cyl_bessel_j(1, k * b) / b;
    const double q = k * std::cyl_neumann(0, k * b) - 2 * std::cyl_neumann(1, k * b) / b;
    return std::cyl_neumann(1, k * a) * p - std::cyl_bessel_j(1, k * a) * q;
  }
  double gain(double w) const {
    const double k = w / cs;
    const double p = k * std::cyl_bessel_j(0, k * b) - 2 * std::cyl_bessel_j(1, k * b) / b;
    const double q = k * std::cyl_neumann(0, k * b) - 2 * std::cyl_neumann(1, k * b) / b;
    // P p + Q q = 0, P J1(ka) + Q Y1(ka) = a
    const double Q = a / (std::cyl_neumann(1, k * a) - q / p * std::cyl_bessel_j(1, k * a));
    const double P = -Q * q / p;
    return (P * std::cyl_bessel_j(1, k * b) + Q * std::cyl_neumann(1, k * b)) / b;
  }
  double first_eigenfrequency_hz() const {  // first sign change of det(k), refined by bisection
    double k0 = 1.0, d0 = det(k0);
    for (double k1 = k0 * 1.01;; k0 = k1, k1 *= 1.01) {
      const double d1 = det(k1);
      if ((d0 < 0) != (d1 < 0)) {
        for (int it = 0; it < 100; ++it) {
          const double km = 0.5 * (k0 + k1), dm = det(km);
          ((d0 < 0) == (dm < 0) ? k0 : k1) = km;
          if ((d0 < 0) == (dm < 0)) d0 = dm;
        }
        return 0.5 * (k0 + k1) * cs / (2 * kPi);
      }
      d0 = d1;
    }
  }
};

struct Following {
  double factor;              // E / E_study
  std::vector<double> theta;  // surface angle (rad) at the window's samples
  double gain_in_phase = 0, gain_quadrature = 0, max_error = 0;  // relative to A
  double gain_exact = 0, f1_hz = 0, seconds = 0, sim_ms = 0;
  int subcycles = 0;
};

constexpr double kT0 = 133e-3, kT1 = 155e-3, kDtOut = 1e-5;

Following run_case(double factor, std::vector<double>* times, std::vector<double>* alphas,
                   double amplitude_deg = 1.0, double damping_1_s = FemSkinParams{}.mass_damping_1_s) {
  Device dev(2);
  FemSkinParams p;
  p.youngs_modulus_pa *= factor;
  p.mass_damping_1_s = damping_1_s;
  FemSkin skin(dev, p);
  walls::Motion m;
  m.osc_amplitude_rad = walls::deg_to_rad(amplitude_deg);
  m.osc_frequency_hz = walls::oscillation_frequency_hz(walls::rpm_to_rad_s(500.0), walls::deg_to_rad(1.0));
  const double A = m.osc_amplitude_rad, w = 2 * kPi * m.osc_frequency_hz;
  const XZ q = skin.outer_nodes()[0] - p.centre_m;  // reference position of the tracked surface point
  Following out;
  out.factor = factor;
  const auto t_start = std::chrono::steady_clock::now();
  double ss = 0, sc = 0, cc = 0, ys = 0, yc = 0;  // least squares theta ~ a sin + b cos
  const int n = static_cast<int>(std::lround(kT1 / kDtOut));
  for (int k = 1; k <= n; ++k) {
    const double t = k * kDtOut;
    skin.set_core_pose(p.centre_m, walls::angle(m, t), {}, walls::angular_velocity(m, t));
    skin.step(kDtOut);
    if (t < kT0 - 1e-12) continue;
    const XZ r = skin.outer_nodes()[0] - p.centre_m;
    const double theta = std::atan2(q.z * r.x - q.x * r.z, dot(q, r));  // rotate_y sense, as alpha
    const double alpha = walls::angle(m, t), s = std::sin(w * t), c = std::cos(w * t);
    out.theta.push_back(theta);
    out.max_error = std::max(out.max_error, std::abs(theta - alpha) / A);
    ss += s * s, sc += s * c, cc += c * c, ys += theta * s, yc += theta * c;
    if (times) times->push_back(t), alphas->push_back(alpha);
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  out.sim_ms = kT1 * 1e3;
  out.subcycles = skin.last_subcycles();
  const double det = ss * cc - sc * sc;
  out.gain_in_phase = (ys * cc - yc * sc) / det / A;
  out.gain_quadrature = (yc * ss - ys * sc) / det / A;
  const fem::SvkMaterial mat = skin.material();
  const Annulus an{p.inner_radius_m, p.outer_radius_m, fem::shear_wave_speed(mat)};
  out.gain_exact = an.gain(w);
  out.f1_hz = an.first_eigenfrequency_hz();
  return out;
}

TEST(FemFollowing, SurfacePointFollowsTheOscillationForStiffRubberOnly) {
  std::vector<double> times, alphas;
  std::vector<Following> cases;
  for (double factor : {1.0, 0.1, 0.01, 0.001})
    cases.push_back(run_case(factor, cases.empty() ? &times : nullptr, cases.empty() ? &alphas : nullptr));
  // E/1000 again in the linear regime (A = 0.01 degree, same f), where the linear annulus answer applies.
  const Following lin = run_case(0.001, nullptr, nullptr, 0.01);

  std::printf(
      "| E / 5.53 MPa | f1 [Hz] | f / f1 | gain exact | gain FEM (in phase) | quadrature | "
      "max|theta-alpha|/A "
      "| subcycles per 10 us | run time [s] | s per simulated ms "
      "|\n|---|---|---|---|---|---|---|---|---|---|\n");
  for (const Following& c : cases)
    std::printf("| %g | %.1f | %.3f | %+.4f | %+.4f | %+.4f | %.4f | %d | %.2f | %.4f |\n", c.factor, c.f1_hz,
                477.46 / c.f1_hz, c.gain_exact, c.gain_in_phase, c.gain_quadrature, c.max_error, c.subcycles,
                c.seconds, c.seconds / c.sim_ms);
  std::printf("E/1000 at A = 0.01 deg: gain exact %+.4f, FEM %+.4f, quadrature %+.4f\n", lin.gain_exact,
              lin.gain_in_phase, lin.gain_quadrature);

  const char* env = std::getenv("SPREADSIM_FEM_FOLLOWING_CSV");
  const std::string path = env ? env : "fem_following.csv";
  if (FILE* f = std::fopen(path.c_str(), "w")) {
    std::fprintf(f, "t_s,alpha_deg,theta_E_deg,theta_E10_deg,theta_E100_deg,theta_E1000_deg\n");
    for (std::size_t i = 0; i < times.size(); ++i) {
      std::fprintf(f, "%.8e,%.8e", times[i], alphas[i] * 180 / kPi);
      for (const Following& c : cases) std::fprintf(f, ",%.8e", c.theta[i] * 180 / kPi);
      std::fprintf(f, "\n");
    }
    std::fclose(f);
    std::printf("wrote %s\n", path.c_str());
  }

  // E and E/10 follow: the surface angle stays within 1 % (E) and 5 % (E/10) of A of the core's angle (the
  // exact steady overshoot G - 1 is 0.36 % and 3.7 %), and the FEM reproduces the analytic gain to 0.01.
  EXPECT_LT(cases[0].max_error, 0.01);
  EXPECT_LT(cases[1].max_error, 0.05);
  EXPECT_NEAR(cases[0].gain_in_phase, cases[0].gain_exact, 0.01);
  EXPECT_NEAR(cases[1].gain_in_phase, cases[1].gain_exact, 0.01);
  // E/100 (f / f1 ~ 0.5): visibly amplified, > 20 % of A away from the core, with the analytic gain to 5 %.
  EXPECT_GT(cases[2].max_error, 0.2);
  EXPECT_NEAR(cases[2].gain_in_phase, cases[2].gain_exact, 0.05 * std::abs(cases[2].gain_exact));
  // E/1000 (above the first torsional resonance): the surface moves against the core (anti-phase), so it is
  // more than A away from it. At A = 1 degree the shear strain reaches ~0.15 and SVK stiffens (its lambda
  // tr(E) term grows as gamma^2 with lambda = 9 mu), so |gain| drops below the linear value (measured -0.71
  // vs -0.89); in the linear regime the FEM gives the annulus answer to 10 % (measured 5 %: the damping ratio
  // of 2.9 % and the lumped-mass dispersion of 3 layers at k h ~ 2.7 both lower |G|).
  EXPECT_GT(cases[3].max_error, 1.0);
  EXPECT_LT(cases[3].gain_in_phase, 0.0);
  EXPECT_LT(lin.gain_in_phase, 0.0);
  EXPECT_NEAR(lin.gain_in_phase, lin.gain_exact, 0.1 * std::abs(lin.gain_exact));
}

}  // namespace
}  // namespace spreadsim
