// Physical quantities as text ("25 mm/s", "-500 rpm", "0.64 mJ/m^2") converted to SI with a dimension check.
// Angle is its own base dimension so that "rpm" (rev/min -> rad/s) and "deg" cannot be mistaken for Hz or a
// plain number. A number without a unit is taken as SI of the expected dimension.
#pragma once
#include <stdexcept>
#include <string>
#include <string_view>

#include "runtime/errors.hpp"

namespace spreadsim {

// Exponents of the base dimensions: metre, kilogram, second, radian.
struct Dimension {
  int length = 0;
  int mass = 0;
  int time = 0;
  int angle = 0;

  friend constexpr bool operator==(const Dimension&, const Dimension&) = default;
  friend constexpr Dimension operator*(Dimension a, Dimension b) {
    return {a.length + b.length, a.mass + b.mass, a.time + b.time, a.angle + b.angle};
  }
  friend constexpr Dimension operator/(Dimension a, Dimension b) {
    return {a.length - b.length, a.mass - b.mass, a.time - b.time, a.angle - b.angle};
  }
  constexpr Dimension pow(int p) const { return {length * p, mass * p, time * p, angle * p}; }
};

namespace dim {
inline constexpr Dimension dimensionless{};
inline constexpr Dimension length{1, 0, 0, 0};
inline constexpr Dimension mass{0, 1, 0, 0};
inline constexpr Dimension time{0, 0, 1, 0};
inline constexpr Dimension angle{0, 0, 0, 1};
inline constexpr Dimension velocity{1, 0, -1, 0};
inline constexpr Dimension acceleration{1, 0, -2, 0};
inline constexpr Dimension frequency{0, 0, -1, 0};
inline constexpr Dimension angular_velocity{0, 0, -1, 1};
inline constexpr Dimension density{-3, 1, 0, 0};
inline constexpr Dimension force{1, 1, -2, 0};
inline constexpr Dimension stiffness{0, 1, -2, 0};  // N/m, the same dimension as J/m^2
inline constexpr Dimension surface_energy = stiffness;
inline constexpr Dimension pressure{-1, 1, -2, 0};
inline constexpr Dimension energy{2, 1, -2, 0};
}  // namespace dim

class UnitError : public InputError {
 public:
  using InputError::InputError;
};

struct Quantity {
  double value_si = 0.0;
  Dimension dimension;
};

// "a velocity (m/s)", "a length (m)", ... or "a quantity in m^2 kg s^-2" for unnamed dimensions.
std::string describe_dimension(Dimension d);
// The SI unit of a dimension as text: "m/s", "kg/m^3", "rad/s", "" for dimensionless.
std::string si_unit(Dimension d);

// Parses "NUMBER [UNIT]" to SI. UNIT: symbols with optional prefix (p n u µ m c k M G on m, g, s, Hz, N, Pa,
// J, W, rad), joined by '*' or '.' (product) and '/' (quotient, binds to the next factor only: "m/s^2" = m
// s^-2), with powers '^2', '^-1' (or ² ³) and parentheses; plus min, rev, rpm, rps, deg, degree(s), °.
// Without a unit the number is SI. Throws UnitError on a malformed number, an unknown unit, a non-finite
// value or a wrong dimension.
double parse_quantity(std::string_view text, Dimension expected);
// The same without a dimension check: the value in SI and its dimension.
Quantity parse_quantity(std::string_view text);

}  // namespace spreadsim
