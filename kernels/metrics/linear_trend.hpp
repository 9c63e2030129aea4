// The least-squares straight line through points (x_k, y_k) and its slope's standard error, for the layer's
// column profile along the spreading direction: a pile that runs out shows as a falling trend, and the slope
// is worth reading only against its standard error.
#pragma once
#include <cmath>
#include <cstddef>
#include <limits>
#include <span>

namespace spreadsim {

struct LinearTrend {
  double slope = 0.0;      // dy/dx
  double intercept = 0.0;  // y at x = 0
  // sqrt(sum of squared residuals / (n - 2) / sum (x - mean x)^2): the ordinary least-squares standard
  // error, which takes the residuals as independent (neighbouring columns of a layer are correlated a little,
  // so it is a lower bound). NaN for fewer than 3 points or coincident x.
  double slope_se = 0.0;
};

// x and y of equal length; fewer than 2 points or coincident x give NaN slope.
inline LinearTrend least_squares_line(std::span<const double> x, std::span<const double> y) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::size_t n = x.size() < y.size() ? x.size() : y.size();
  if (n < 2) return {nan, nan, nan};
  double mean_x = 0.0, mean_y = 0.0;
  for (std::size_t k = 0; k < n; ++k) mean_x += x[k], mean_y += y[k];
  mean_x /= static_cast<double>(n);
  mean_y /= static_cast<double>(n);
  double sxx = 0.0, sxy = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const double dx = x[k] - mean_x;
    sxx += dx * dx;
    sxy += dx * (y[k] - mean_y);
  }
  if (!(sxx > 0.0)) return {nan, nan, nan};
  LinearTrend t;
  t.slope = sxy / sxx;
  t.intercept = mean_y - t.slope * mean_x;
  if (n < 3) {
    t.slope_se = nan;
    return t;
  }
  double ssr = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const double r = y[k] - (t.intercept + t.slope * x[k]);
    ssr += r * r;
  }
  t.slope_se = std::sqrt(ssr / static_cast<double>(n - 2) / sxx);
  return t;
}

}  // namespace spreadsim
