// The pair law in SIMD lanes (kernels/laws/contact_lanes.hpp) against the scalar law it transcribes
// (pair_kinematics + contact_forces<kF>, kernels/laws/contact.hpp): bitwise the same histories, forces and
// torques for every feature code of the linear and the Hertz-Mindlin laws and every regime of a contact.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <random>
#include <utility>

#include "../support/dem_fixture.hpp"
#include "kernels/laws/contact_lanes.hpp"

using namespace spreadsim;
using namespace spreadsim::testing;

namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool same_bits(Vec3 a, Vec3 b) { return same_bits(a.x, b.x) && same_bits(a.y, b.y) && same_bits(a.z, b.z); }

struct Case {
  Vec3 d;
  double ri, rj;
  Vec3 vi, vj, wi, wj;
  PairConstants k;
  ContactHistory h;
};

// Contacts in every regime: deep overlaps (an arm a_i < 0), ordinary ones, the adhesion zone, beyond the
// cut-off, coincident centres; fresh, tiny, stuck and sliding histories.
Case random_case(std::mt19937_64& rng, double g_cut) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto sym = [&](double s) { return s * (2.0 * u(rng) - 1.0); };
  auto unit = [&] {
    std::normal_distribution<double> g;
    const Vec3 v{g(rng), g(rng), g(rng)};
    return (1.0 / norm(v)) * v;
  };
  Case c;
  c.ri = 10e-6 + 25e-6 * u(rng);
  c.rj = 10e-6 + 25e-6 * u(rng);
  const double sum = c.ri + c.rj;
  double dist;
  switch (static_cast<int>(6 * u(rng))) {
    case 0:  // deep: the centre of the smaller sphere near or inside the other's surface
      dist = sum * u(rng) * 0.6;
      break;
    case 1:  // adhesion zone
      dist = sum + g_cut * u(rng);
      break;
    case 2:  // beyond the cut-off (listed, not interacting: the lanes must give zero forces)
      dist = sum + g_cut * (1.0 + u(rng));
      break;
    default:  // an ordinary overlap of up to 20 % of the smaller radius
      dist = sum - 0.2 * std::min(c.ri, c.rj) * u(rng);
  }
  c.d = u(rng) < 0.01 ? Vec3{} : dist * unit();
  c.vi = {sym(0.05), sym(0.05), sym(0.05)};
  c.vj = {sym(0.05), sym(0.05), sym(0.05)};
  c.wi = {sym(3e3), sym(3e3), sym(3e3)};
  c.wj = {sym(3e3), sym(3e3), sym(3e3)};
  c.k = pair_constants(c.ri, c.rj, 1.0 / sphere_mass(c.ri), 1.0 / sphere_mass(c.rj));
  auto spring = [&] {
    SpringHistory s;
    const double pick = u(rng);
    if (pick < 0.2) return s;  // fresh
    if (pick < 0.3)
      s.spring = 1e-15 * unit();  // too short to rescale
    else
      s.spring = std::pow(10.0, -10.0 + 4.0 * u(rng)) * unit();
    s.stuck = u(rng) < 0.7;
    return s;
  };
  c.h = {spring(), spring()};
  return c;
}

template <Features kF>
int compare_lanes_with_scalar(const ContactParams& p, std::mt19937_64& rng, int batches) {
  const double dt = 1.2e-6;
  int touching = 0;
  for (int batch = 0; batch < batches; ++batch) {
    const int count = 1 + static_cast<int>(rng() % kContactLanes);  // full and partial batches
    ContactLanes b;
    Case cs[kContactLanes];
    for (int l = 0; l < count; ++l) {
      const Case& c = cs[l] = random_case(rng, p.g_cut > 0.0 ? p.g_cut : 0.1e-6);
      b.dx[l] = c.d.x, b.dy[l] = c.d.y, b.dz[l] = c.d.z, b.dist2[l] = norm2(c.d);
      b.ri[l] = c.ri, b.rj[l] = c.rj;
      b.vix[l] = c.vi.x, b.viy[l] = c.vi.y, b.viz[l] = c.vi.z, b.vjx[l] = c.vj.x, b.vjy[l] = c.vj.y;
      b.vjz[l] = c.vj.z, b.wix[l] = c.wi.x, b.wiy[l] = c.wi.y, b.wiz[l] = c.wi.z, b.wjx[l] = c.wj.x;
      b.wjy[l] = c.wj.y, b.wjz[l] = c.wj.z;
      b.sqrt_m_eff[l] = c.k.sqrt_m_eff, b.r_eff[l] = c.k.r_eff;
      b.tx[l] = c.h.tangential.spring.x, b.ty[l] = c.h.tangential.spring.y, b.tz[l] = c.h.tangential.spring.z;
      b.t_stuck[l] = c.h.tangential.stuck ? 1.0 : 0.0;
      b.rx[l] = c.h.rolling.spring.x, b.ry[l] = c.h.rolling.spring.y, b.rz[l] = c.h.rolling.spring.z;
      b.r_stuck[l] = c.h.rolling.stuck ? 1.0 : 0.0;
    }
    contact_lanes<kF>(p, dt, count, b);
    for (int l = 0; l < count; ++l) {
      // The scalar loop's steps for this pair (System::pair_forces).
      Case c = cs[l];
      const double dist2 = norm2(c.d);
      double dist = std::sqrt(dist2);
      if (dist2 == 0.0) {
        c.d = {0.0, 0.0, std::numeric_limits<double>::min()};
        dist = std::numeric_limits<double>::min();
      }
      const ContactKinematics kin = pair_kinematics(c.d, dist, c.ri, c.rj, c.vi, c.vj, c.wi, c.wj, c.k);
      ContactHistory h = c.h;
      const ContactForces f = contact_forces<kF>(p, kin, h, dt);
      const Vec3 force = f.contact + f.adhesion;
      const double a_j = c.rj + 0.5 * kin.gap;
      const Vec3 torque_i = cross(kin.lever_i, f.tangential) + f.rolling_moment;
      const Vec3 torque_j = cross(a_j * kin.n, f.tangential) - f.rolling_moment;
      touching += kin.gap < 0.0;
      SCOPED_TRACE(::testing::Message() << "batch " << batch << " lane " << l << " gap " << kin.gap);
      EXPECT_TRUE(same_bits(b.gap[l], kin.gap));
      EXPECT_TRUE(same_bits({b.fx[l], b.fy[l], b.fz[l]}, force));
      EXPECT_TRUE(same_bits({b.tix[l], b.tiy[l], b.tiz[l]}, torque_i));
      EXPECT_TRUE(same_bits({b.tjx[l], b.tjy[l], b.tjz[l]}, torque_j));
      EXPECT_TRUE(same_bits({b.tx[l], b.ty[l], b.tz[l]}, h.tangential.spring));
      EXPECT_TRUE(same_bits({b.rx[l], b.ry[l], b.rz[l]}, h.rolling.spring));
      EXPECT_EQ(b.t_stuck[l] != 0.0, h.tangential.stuck);
      EXPECT_EQ(b.r_stuck[l] != 0.0, h.rolling.stuck);
      if (::testing::Test::HasFailure()) return touching;
    }
  }
  return touching;
}

template <std::size_t kFirst, std::size_t... I>
void compare_every_code_of_law(const ContactParams& p, std::mt19937_64& rng, std::index_sequence<I...>) {
  (
      [&] {
        constexpr Features kF = features_of_code(kFirst + I);
        static_assert(contact_lanes_supported<kF>());
        SCOPED_TRACE(::testing::Message() << "feature code " << I);
        const int touching = compare_lanes_with_scalar<kF>(p, rng, 400);
        EXPECT_GT(touching, 1000);  // most of the 400 batches' contacts overlap
      }(),
      ...);
}

// Every code of `law` in every parameter regime: cohesive, frictionless, without rolling resistance,
// without the tension cut-off, dry (the law's own settings from `cohesive`).
template <NormalLaw kLaw>
void compare_every_regime(LawSettings cohesive, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  cohesive.normal_law = kLaw;
  LawSettings frictionless = cohesive, no_rolling = cohesive, tension = cohesive, dry = cohesive;
  frictionless.mu = 0.0;
  no_rolling.mu_r = 0.0;
  tension.tension_cutoff = false;
  dry.gamma = 0.0;
  for (const LawSettings& s : {cohesive, frictionless, no_rolling, tension, dry}) {
    SCOPED_TRACE(::testing::Message() << "mu " << s.mu << ", mu_r " << s.mu_r << ", gamma " << s.gamma
                                      << ", tension cut-off " << s.tension_cutoff);
    constexpr std::size_t kFirst = static_cast<std::size_t>(kLaw) << kOptionalTerms;
    compare_every_code_of_law<kFirst>(make_params(s), rng, std::make_index_sequence<8>{});
  }
}

}  // namespace

TEST(ContactLanes, BitwiseTheScalarLawForEveryLinearFeatureCode) {
  LawSettings cohesive;
  cohesive.gamma = 0.64e-3;
  compare_every_regime<NormalLaw::Linear>(cohesive, 2026);
}

// The Hertz-Mindlin law (the peers' spreading scene's): E = 0.2 MPa as there, the same regimes.
TEST(ContactLanes, BitwiseTheScalarLawForEveryHertzMindlinFeatureCode) {
  LawSettings cohesive;
  cohesive.young_modulus_pa = 0.2e6;
  cohesive.gamma = 0.64e-3;
  compare_every_regime<NormalLaw::HertzMindlin>(cohesive, 2027);
}

// The mixed lanes (numerics.pair_precision = "mixed": the law in float) against the double scalar law on the
// same random contacts: each result within a small fraction of the contact's force scale (its force, or at
// least its pull-off force 4 pi gamma R*, or k_n x 1 nm without adhesion). Float keeps 24 bits: the gap
// dist - r_i - r_j loses about 3e-12 m to the rounding of a 50 um distance, a 1e-3 share of a 3 nm overlap;
// the tolerance below (2e-2) is 10x the largest error seen over these cases (1.9e-3, Hertz-Mindlin), far
// below what an error in the law would give (of order 1).
namespace {

template <Features kF>
double worst_mixed_error(const ContactParams& p, std::mt19937_64& rng, int batches, int* flag_changes,
                         int* contacts) {
  const double dt = 1.2e-6;
  const BasicContactParams<float> pf = contact_params_as<float>(p);
  double worst = 0.0;
  for (int batch = 0; batch < batches; ++batch) {
    const int count = 1 + static_cast<int>(rng() % kContactLanes);
    BasicContactLanes<float> b;
    Case cs[kContactLanes];
    auto f = [](double v) { return static_cast<float>(v); };
    for (int l = 0; l < count; ++l) {
      const Case& c = cs[l] = random_case(rng, p.g_cut > 0.0 ? p.g_cut : 0.1e-6);
      b.dx[l] = f(c.d.x), b.dy[l] = f(c.d.y), b.dz[l] = f(c.d.z), b.dist2[l] = f(norm2(c.d));
      b.ri[l] = f(c.ri), b.rj[l] = f(c.rj);
      b.vix[l] = f(c.vi.x), b.viy[l] = f(c.vi.y), b.viz[l] = f(c.vi.z);
      b.vjx[l] = f(c.vj.x), b.vjy[l] = f(c.vj.y), b.vjz[l] = f(c.vj.z);
      b.wix[l] = f(c.wi.x), b.wiy[l] = f(c.wi.y), b.wiz[l] = f(c.wi.z);
      b.wjx[l] = f(c.wj.x), b.wjy[l] = f(c.wj.y), b.wjz[l] = f(c.wj.z);
      b.sqrt_m_eff[l] = f(c.k.sqrt_m_eff), b.r_eff[l] = f(c.k.r_eff);
      b.tx[l] = f(c.h.tangential.spring.x), b.ty[l] = f(c.h.tangential.spring.y);
      b.tz[l] = f(c.h.tangential.spring.z), b.t_stuck[l] = c.h.tangential.stuck ? 1.0f : 0.0f;
      b.rx[l] = f(c.h.rolling.spring.x), b.ry[l] = f(c.h.rolling.spring.y);
      b.rz[l] = f(c.h.rolling.spring.z), b.r_stuck[l] = c.h.rolling.stuck ? 1.0f : 0.0f;
    }
    contact_lanes<kF>(pf, static_cast<float>(dt), count, b);
    for (int l = 0; l < count; ++l) {
      Case c = cs[l];
      if (norm2(c.d) == 0.0) continue;  // coincident centres: a guard's direction, not a contact to compare
      const double dist = std::sqrt(norm2(c.d));
      const ContactKinematics kin = pair_kinematics(c.d, dist, c.ri, c.rj, c.vi, c.vj, c.wi, c.wj, c.k);
      ContactHistory h = c.h;
      const ContactForces fd = contact_forces<kF>(p, kin, h, dt);
      const Vec3 force = fd.contact + fd.adhesion;
      const Vec3 torque_i = cross(kin.lever_i, fd.tangential) + fd.rolling_moment;
      const double floor_n = p.g_cut > 0.0 ? p.pulloff_per_radius * c.k.r_eff : p.k_n * 1e-9;
      const double scale = std::max(norm(force), floor_n);
      const Vec3 df = Vec3{b.fx[l], b.fy[l], b.fz[l]} - force;
      const Vec3 dt_i = Vec3{b.tix[l], b.tiy[l], b.tiz[l]} - torque_i;
      worst = std::max({worst, norm(df) / scale, norm(dt_i) / (scale * (c.ri + c.rj))});
      *flag_changes += (b.t_stuck[l] != 0.0f) != h.tangential.stuck;
      *contacts += kin.gap < 0.0;
    }
  }
  return worst;
}

template <std::size_t kFirst, std::size_t... I>
double worst_over_codes(const ContactParams& p, std::mt19937_64& rng, int* flag_changes, int* contacts,
                        std::index_sequence<I...>) {
  double worst = 0.0;
  ((worst = std::max(worst,
                     worst_mixed_error<features_of_code(kFirst + I)>(p, rng, 200, flag_changes, contacts))),
   ...);
  return worst;
}

template <NormalLaw kLaw>
void expect_mixed_close(LawSettings s, std::uint64_t seed, double tolerance) {
  std::mt19937_64 rng(seed);
  s.normal_law = kLaw;
  int flag_changes = 0, contacts = 0;
  constexpr std::size_t kFirst = static_cast<std::size_t>(kLaw) << kOptionalTerms;
  const double worst =
      worst_over_codes<kFirst>(make_params(s), rng, &flag_changes, &contacts, std::make_index_sequence<8>{});
  std::printf("mixed lanes: worst error %.3g of the force scale over %d contacts, %d stick flags flipped\n",
              worst, contacts, flag_changes);
  EXPECT_GT(contacts, 5000);
  EXPECT_LT(worst, tolerance);
  EXPECT_LT(flag_changes, contacts / 1000 + 1);  // only contacts at the Coulomb bound may flip
}

}  // namespace

TEST(ContactLanes, MixedLanesStayCloseToTheDoubleLaw) {
  LawSettings cohesive;
  cohesive.gamma = 0.64e-3;
  expect_mixed_close<NormalLaw::Linear>(cohesive, 2028, 2e-2);
  LawSettings dry;
  expect_mixed_close<NormalLaw::Linear>(dry, 2029, 2e-2);
  LawSettings hertz = cohesive;
  hertz.young_modulus_pa = 0.2e6;
  expect_mixed_close<NormalLaw::HertzMindlin>(hertz, 2030, 2e-2);
}
