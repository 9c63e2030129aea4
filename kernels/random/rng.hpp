// Deterministic random numbers: the same bits for a seed on every platform and thread count.
//
// Generator: xoshiro256** (Blackman & Vigna 2018), state 4 x uint64, seeded through splitmix64. Pure integer
// arithmetic, so the raw 64-bit stream is identical everywhere. The state is a plain copyable struct: copying
// it is a checkpoint of the stream.
//
// Reproducibility caveats (honest list):
// - uniform01()/uniform_open01() are exact functions of the integer stream (53 bits times 2^-53): bitwise
//   identical on every IEEE-754 platform.
// - standard_normal() is our own inverse CDF (Wichura's AS241, ~1e-16 relative accuracy), one uniform per
// normal.
//   Its central region (0.075 <= p <= 0.925, 85% of draws) is pure + - * /, bitwise identical under IEEE-754
//   with no contraction. The tails call std::log and std::sqrt: sqrt is correctly rounded everywhere, but log
//   is only as good as the libm (glibc's is within 1 ulp and identical on x86-64 and aarch64; musl, MSVC or
//   Apple libm may differ in the last bit for some arguments, changing a tail draw by ~1 ulp).
// - Compilers that fuse a*b+c into an FMA (clang's default -ffp-contract=on, or GNU mode with GCC) change the
//   last bits of the polynomials. The project builds with -std=c++20 (no GNU extensions), where GCC does not
//   contract; keep it that way (or add -ffp-contract=off) for bit-identical powders across compilers.
// - No std:: distributions are used: their algorithms differ between standard libraries.
#pragma once
#include <cmath>
#include <cstdint>

namespace spreadsim {

// splitmix64 step: a bijective mixer, used to expand a seed into generator state and to derive stream keys.
inline constexpr std::uint64_t splitmix64_next(std::uint64_t& state) noexcept {
  state += 0x9E3779B97F4A7C15ull;
  std::uint64_t z = state;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Stream ids keep independent uses of one scene seed apart (radii, grid placement, jitter, ...).
enum class RngStream : std::uint64_t {
  PowderRadii = 1,
  GridShuffle = 2,
  GridJitter = 3,
  RandomFill = 4,
};

struct Rng {
  std::uint64_t s[4] = {0, 0, 0, 0};

  Rng() noexcept : Rng(0, 0) {}
  // The generator for (seed, stream): distinct streams of one seed are statistically independent.
  explicit Rng(std::uint64_t seed, std::uint64_t stream = 0) noexcept {
    std::uint64_t sm = seed;
    std::uint64_t key = splitmix64_next(sm) ^ (stream * 0xD1B54A32D192ED03ull);
    for (auto& word : s) word = splitmix64_next(key);
    if ((s[0] | s[1] | s[2] | s[3]) == 0)
      s[0] = 1;  // the all-zero state is a fixed point (never in practice)
  }
  Rng(std::uint64_t seed, RngStream stream) noexcept : Rng(seed, static_cast<std::uint64_t>(stream)) {}

  static constexpr std::uint64_t rotl(std::uint64_t x, int k) noexcept { return (x << k) | (x >> (64 - k)); }

  // The raw 64-bit output of xoshiro256**.
  std::uint64_t next_u64() noexcept {
    const std::uint64_t result = rotl(s[1] * 5, 7) * 9;
    const std::uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return result;
  }

  // Uniform in [0, 1): the top 53 bits, exactly representable.
  double uniform01() noexcept { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
  // Uniform in (0, 1): midpoints of the 2^53 cells, never 0 or 1 (safe for log and inverse CDFs).
  double uniform_open01() noexcept { return (static_cast<double>(next_u64() >> 11) + 0.5) * 0x1.0p-53; }
  // Uniform in [lo, hi).
  double uniform(double lo, double hi) noexcept { return lo + (hi - lo) * uniform01(); }

  // Uniform integer in [0, n), n > 0, without modulo bias: reject the lowest 2^64 mod n raw values so that
  // the accepted range is a whole number of periods of n (portable: no 128-bit arithmetic).
  std::uint64_t uniform_index(std::uint64_t n) noexcept {
    const std::uint64_t reject_below = (0 - n) % n;  // == 2^64 mod n
    std::uint64_t x = next_u64();
    while (x < reject_below) x = next_u64();
    return x % n;
  }

  double standard_normal() noexcept;
};

// Inverse of the standard normal CDF (Wichura 1988, Algorithm AS241 PPND16), accurate to about 1e-16.
// p outside (0, 1) gives -inf / +inf (p <= 0 / p >= 1); NaN gives NaN.
inline double normal_quantile(double p) noexcept {
  if (std::isnan(p)) return p;
  if (p <= 0.0) return -INFINITY;
  if (p >= 1.0) return INFINITY;
  const double q = p - 0.5;
  if (std::fabs(q) <= 0.425) {
    const double r = 0.180625 - q * q;
    const double num =
        (((((((2.5090809287301226727e+3 * r + 3.3430575583588128105e+4) * r + 6.7265770927008700853e+4) * r +
             4.5921953931549871457e+4) *
                r +
            1.3731693765509461125e+4) *
               r +
           1.9715909503065514427e+3) *
              r +
          1.3314166789178437745e+2) *
             r +
         3.3871328727963666080e+0);
    const double den =
        (((((((5.2264952788528545610e+3 * r + 2.8729085735721942674e+4) * r + 3.9307895800092710610e+4) * r +
             2.1213794301586595867e+4) *
                r +
            5.3941960214247511077e+3) *
               r +
           6.8718700749205790830e+2) *
              r +
          4.2313330701600911252e+1) *
             r +
         1.0);
    return q * num / den;
  }
  double r = q < 0.0 ? p : 1.0 - p;
  r = std::sqrt(-std::log(r));
  double value;
  if (r <= 5.0) {
    r -= 1.6;
    const double num =
        (((((((7.74545014278341407640e-4 * r + 2.27238449892691845833e-2) * r + 2.41780725177450611770e-1) *
                 r +
             1.27045825245236838258e+0) *
                r +
            3.64784832476320460504e+0) *
               r +
           5.76949722146069140550e+0) *
              r +
          4.63033784615654529590e+0) *
             r +
         1.42343711074968357734e+0);
    const double den =
        (((((((1.05075007164441684324e-9 * r + 5.47593808499534494600e-4) * r + 1.51986665636164571966e-2) *
                 r +
             1.48103976427480074590e-1) *
                r +
            6.89767334985100004550e-1) *
               r +
           1.67638483018380384940e+0) *
              r +
          2.05319162663775882187e+0) *
             r +
         1.0);
    value = num / den;
  } else {
    r -= 5.0;
    const double num =
        (((((((2.01033439929228813265e-7 * r + 2.71155556874348757815e-5) * r + 1.24266094738807843860e-3) *
                 r +
             2.65321895265761230930e-2) *
                r +
            2.96560571828504891230e-1) *
               r +
           1.78482653991729133580e+0) *
              r +
          5.46378491116411436990e+0) *
             r +
         6.65790464350110377720e+0);
    const double den =
        (((((((2.04426310338993978564e-15 * r + 1.42151175831644588870e-7) * r + 1.84631831751005468180e-5) *
                 r +
             7.86869131145613259100e-4) *
                r +
            1.48753612908506148525e-2) *
               r +
           1.36929880922735805310e-1) *
              r +
          5.99832206555887937690e-1) *
             r +
         1.0);
    value = num / den;
  }
  return q < 0.0 ? -value : value;
}

// Standard normal N(0, 1) by inversion: exactly one uniform per draw, so streams stay aligned.
inline double Rng::standard_normal() noexcept { return normal_quantile(uniform_open01()); }

}  // namespace spreadsim
