// Unit parsing: conversions against hand-computed SI values (1e-12 relative), and rejections.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "runtime/scene/units.hpp"

namespace spreadsim {
namespace {

constexpr double kPi = std::numbers::pi;

void expect_si(const char* text, Dimension d, double expected) {
  const double v = parse_quantity(text, d);
  EXPECT_NEAR(v, expected, 1e-12 * std::abs(expected)) << text;
}

std::string error_of(const char* text, Dimension d) {
  try {
    parse_quantity(text, d);
  } catch (const UnitError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no UnitError for '" << text << "'";
  return {};
}

TEST(Units, StudyQuantities) {
  expect_si("25 mm/s", dim::velocity, 0.025);
  expect_si("-500 rpm", dim::angular_velocity, -500.0 * 2.0 * kPi / 60.0);
  expect_si("1 deg", dim::angle, kPi / 180.0);
  expect_si("0.08 degrees", dim::angle, 0.08 * kPi / 180.0);
  expect_si("10 degree", dim::angle, 10.0 * kPi / 180.0);
  expect_si("477 Hz", dim::frequency, 477.0);
  expect_si("1.2 kHz", dim::frequency, 1200.0);
  expect_si("0.64 mJ/m^2", dim::surface_energy, 0.64e-3);
  expect_si("100 um", dim::length, 100e-6);
  expect_si("100 \xC2\xB5m", dim::length, 100e-6);  // micro sign
  expect_si("100 \xCE\xBCm", dim::length, 100e-6);  // Greek mu
  expect_si("0.34 N/m", dim::stiffness, 0.34);
  expect_si("5.53 MPa", dim::pressure, 5.53e6);
  expect_si("4430 kg/m^3", dim::density, 4430.0);
  expect_si("4.43 g/cm^3", dim::density, 4430.0);
  expect_si("40e-20 J", dim::energy, 40e-20);
  expect_si("20 ms", dim::time, 0.020);
  expect_si("9.81 m/s^2", dim::acceleration, 9.81);
  expect_si("-9.81 m/s^2", dim::acceleration, -9.81);
  expect_si("2 min", dim::time, 120.0);
  expect_si("3 rps", dim::angular_velocity, 3.0 * 2.0 * kPi);
  expect_si("1 rev/s", dim::angular_velocity, 2.0 * kPi);
  expect_si("5 rad/s", dim::angular_velocity, 5.0);
  expect_si("13.4968 um", dim::length, 13.4968e-6);
  expect_si("2.5 nm", dim::length, 2.5e-9);
  expect_si("3 cm", dim::length, 0.03);
  expect_si("1 GPa", dim::pressure, 1e9);
  expect_si("8 mrad", dim::angle, 8e-3);
  expect_si("1e-12 J", dim::energy, 1e-12);
  expect_si("1.5 \xC2\xB0", dim::angle, 1.5 * kPi / 180.0);
}

TEST(Units, ProductsQuotientsPowers) {
  expect_si("2 N*m", dim::energy, 2.0);
  expect_si("2 N.m", dim::energy, 2.0);
  expect_si("3 kg*m/s^2", dim::force, 3.0);
  expect_si("3 kg*m^-3", dim::density, 3.0);
  expect_si("7 1/s", dim::frequency, 7.0);
  expect_si("7 s^-1", dim::frequency, 7.0);
  expect_si("2 kg/(m*s^2)", dim::pressure, 2.0);
  expect_si("1 mm^3", Dimension{3, 0, 0, 0}, 1e-9);
  expect_si("1 m\xC2\xB2", Dimension{2, 0, 0, 0}, 1.0);
  expect_si("25mm/s", dim::velocity, 0.025);
  expect_si("  25 mm / s  ", dim::velocity, 0.025);
  expect_si("1 J/m^2", dim::stiffness, 1.0);  // surface energy and stiffness share a dimension
}

TEST(Units, BareNumbersAreSi) {
  expect_si("0.025", dim::velocity, 0.025);
  expect_si("-52.3", dim::angular_velocity, -52.3);
  expect_si("+4e-3", dim::length, 4e-3);
  expect_si("0.4", dim::dimensionless, 0.4);
}

TEST(Units, QuantityWithoutExpectedDimension) {
  const Quantity q = parse_quantity("500 rpm");
  EXPECT_EQ(q.dimension, dim::angular_velocity);
  EXPECT_NEAR(q.value_si, 500.0 * kPi / 30.0, 1e-12 * q.value_si);
  EXPECT_EQ(parse_quantity("3").dimension, dim::dimensionless);
}

TEST(Units, WrongDimensionNamesExpectedAndGot) {
  const std::string e = error_of("25 mm", dim::velocity);
  EXPECT_NE(e.find("expected a velocity (m/s), got 'mm' (a length)"), std::string::npos) << e;
  // Angle is a base dimension: Hz is not rpm, and deg is not a plain number.
  EXPECT_NE(error_of("477 Hz", dim::angular_velocity).find("got 'Hz' (a frequency)"), std::string::npos);
  EXPECT_NE(error_of("500 rpm", dim::frequency).find("expected a frequency"), std::string::npos);
  EXPECT_NE(error_of("1 deg", dim::dimensionless).find("expected a plain number"), std::string::npos);
  EXPECT_NE(error_of("1 kg", dim::density).find("expected a density (kg/m^3)"), std::string::npos);
}

TEST(Units, Rejections) {
  EXPECT_NE(error_of("3 furlong", dim::length).find("unknown unit 'furlong'"), std::string::npos);
  EXPECT_NE(error_of("3 xm", dim::length).find("unknown unit 'xm'"), std::string::npos);
  EXPECT_NE(error_of("3 kdeg", dim::angle).find("unknown unit 'kdeg'"),
            std::string::npos);  // no prefix on deg
  EXPECT_NE(error_of("", dim::length).find("empty"), std::string::npos);
  EXPECT_NE(error_of("mm", dim::length).find("does not start with a number"), std::string::npos);
  EXPECT_NE(error_of("nan m", dim::length).find("not a finite number"), std::string::npos);
  EXPECT_NE(error_of("inf", dim::length).find("not a finite number"), std::string::npos);
  EXPECT_NE(error_of("1e400 m", dim::length).find("not a finite"), std::string::npos);
  EXPECT_NE(error_of("3 m/", dim::velocity).find("missing"), std::string::npos);
  EXPECT_NE(error_of("3 m^", dim::length).find("integer power"), std::string::npos);
  EXPECT_NE(error_of("3 (m/s", dim::velocity).find("missing ')'"), std::string::npos);
  EXPECT_NE(error_of("3 m s", dim::length).find("unexpected"), std::string::npos);
  EXPECT_THROW(parse_quantity("1.2.3 m", dim::length), UnitError);
  EXPECT_THROW(parse_quantity("1 m^99999999999", dim::length), UnitError);
}

TEST(Units, DescribeDimension) {
  EXPECT_EQ(describe_dimension(dim::length), "a length (m)");
  EXPECT_EQ(describe_dimension(dim::angular_velocity), "an angular velocity (rad/s)");
  EXPECT_EQ(describe_dimension(Dimension{4, 0, 0, 0}), "a quantity in m^4");
  EXPECT_EQ(si_unit(dim::surface_energy), "N/m");
  EXPECT_EQ(si_unit(dim::dimensionless), "");
}

}  // namespace
}  // namespace spreadsim
