// Cell keys for the sorted cell list: a point's cell coordinate along one axis, and the linear key.
#pragma once
#include <cmath>
#include <cstdint>

namespace spreadsim {

// Cell coordinate of position p on an axis starting at lo with cells of size `cell` and `count` cells;
// clamped to [0, count - 1] so that a particle on the upper boundary (or rounding beyond it) stays valid.
inline std::int64_t cell_coordinate(double p, double lo, double inv_cell, std::int64_t count) {
  const double c = std::floor((p - lo) * inv_cell);
  if (!(c >= 0.0)) return 0;  // also catches NaN
  const auto i = static_cast<std::int64_t>(c);
  return i < count ? i : count - 1;
}

// Wraps p into [lo, lo + length) for a periodic axis; exact for points already inside.
inline double wrap_periodic(double p, double lo, double length) {
  double q = p - lo;
  if (q >= 0.0 && q < length) return p;
  q -= length * std::floor(q / length);
  if (q >= length) q -= length;  // rounding of floor for q just below a multiple of length
  if (q < 0.0) q = 0.0;
  return lo + q;
}

// The minimum image of a separation d along a periodic axis of period `length`, for wrapped positions (both
// in [lo, lo + length), so |d| < length and one correction suffices); a d that is exactly half the period
// keeps its sign. Written as selects (no early return), so loops over it vectorise. 0.5 * length is exact, so
// a caller may hold it precomputed: the same bits.
inline double min_image_wrapped(double d, double length) {
  return d > 0.5 * length ? d - length : (d < -0.5 * length ? d + length : d);
}

}  // namespace spreadsim
