#include "runtime/scene/units.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <numbers>

namespace spreadsim {
namespace {

struct NamedDimension {
  Dimension d;
  const char* name;
  const char* unit;
};

constexpr std::array kNamed{
    NamedDimension{dim::dimensionless, "a plain number", ""},
    NamedDimension{dim::length, "a length", "m"},
    NamedDimension{dim::mass, "a mass", "kg"},
    NamedDimension{dim::time, "a time", "s"},
    NamedDimension{dim::angle, "an angle", "rad"},
    NamedDimension{dim::velocity, "a velocity", "m/s"},
    NamedDimension{dim::acceleration, "an acceleration", "m/s^2"},
    NamedDimension{dim::frequency, "a frequency", "Hz"},
    NamedDimension{dim::angular_velocity, "an angular velocity", "rad/s"},
    NamedDimension{dim::density, "a density", "kg/m^3"},
    NamedDimension{dim::force, "a force", "N"},
    NamedDimension{dim::stiffness, "a stiffness or surface energy", "N/m = J/m^2"},
    NamedDimension{dim::pressure, "a pressure", "Pa"},
    NamedDimension{dim::energy, "an energy", "J"},
    NamedDimension{Dimension{2, 0, 0, 0}, "an area", "m^2"},
    NamedDimension{Dimension{3, 0, 0, 0}, "a volume", "m^3"},
    NamedDimension{Dimension{2, 1, -3, 0}, "a power", "W"},
};

std::string generic_unit(Dimension d) {
  std::string out;
  auto add = [&](const char* sym, int p) {
    if (p == 0) return;
    if (!out.empty()) out += ' ';
    out += sym;
    if (p != 1) {
      out += '^';
      out += std::to_string(p);
    }
  };
  add("m", d.length);
  add("kg", d.mass);
  add("s", d.time);
  add("rad", d.angle);
  return out;
}

struct UnitSymbol {
  std::string_view symbol;
  double factor;
  Dimension d;
  bool prefixable;
};

constexpr double kPi = std::numbers::pi;
constexpr std::array kSymbols{
    UnitSymbol{"m", 1.0, dim::length, true},
    UnitSymbol{"g", 1e-3, dim::mass, true},
    UnitSymbol{"s", 1.0, dim::time, true},
    UnitSymbol{"Hz", 1.0, dim::frequency, true},
    UnitSymbol{"N", 1.0, dim::force, true},
    UnitSymbol{"Pa", 1.0, dim::pressure, true},
    UnitSymbol{"J", 1.0, dim::energy, true},
    UnitSymbol{"W", 1.0, Dimension{2, 1, -3, 0}, true},
    UnitSymbol{"rad", 1.0, dim::angle, true},
    UnitSymbol{"min", 60.0, dim::time, false},
    UnitSymbol{"rev", 2.0 * kPi, dim::angle, false},
    UnitSymbol{"rpm", 2.0 * kPi / 60.0, dim::angular_velocity, false},
    UnitSymbol{"rps", 2.0 * kPi, dim::angular_velocity, false},
    UnitSymbol{"deg", kPi / 180.0, dim::angle, false},
    UnitSymbol{"degree", kPi / 180.0, dim::angle, false},
    UnitSymbol{"degrees", kPi / 180.0, dim::angle, false},
    UnitSymbol{"\xC2\xB0", kPi / 180.0, dim::angle, false},  // °
};

struct Prefix {
  std::string_view text;
  double factor;
};
constexpr std::array kPrefixes{
    Prefix{"p", 1e-12},
    Prefix{"n", 1e-9},
    Prefix{"u", 1e-6},
    Prefix{"\xC2\xB5", 1e-6},  // µ (micro sign)
    Prefix{"\xCE\xBC", 1e-6} /* μ (Greek mu) */,
    Prefix{"m", 1e-3},
    Prefix{"c", 1e-2},
    Prefix{"k", 1e3},
    Prefix{"M", 1e6},
    Prefix{"G", 1e9},
};

constexpr const char* kKnownList =
    "known units: m, g, s, Hz, N, Pa, J, W, rad (with prefixes p n u µ m c k M G), min, rev, rpm, rps, deg, "
    "degree(s), °; combine with '*', '.', '/', '^N', parentheses";

struct Unit {
  double factor = 1.0;
  Dimension d;
};

// Recursive-descent parser of a unit expression.
class UnitParser {
 public:
  UnitParser(std::string_view unit, std::string_view whole) : s_(unit), whole_(whole) {}

  Unit parse() {
    Unit u = expression();
    skip_space();
    if (pos_ != s_.size()) fail("unexpected '" + std::string(s_.substr(pos_)) + "'");
    return u;
  }

 private:
  std::string_view s_;
  std::string_view whole_;
  std::size_t pos_ = 0;

  [[noreturn]] void fail(const std::string& what) const {
    throw UnitError("bad unit '" + std::string(s_) + "' in '" + std::string(whole_) + "': " + what);
  }
  void skip_space() {
    while (pos_ < s_.size() && (s_[pos_] == ' ' || s_[pos_] == '\t')) ++pos_;
  }
  bool at(std::string_view t) const { return s_.substr(pos_, t.size()) == t; }

  Unit expression() {
    Unit u = factor();
    for (;;) {
      skip_space();
      if (pos_ >= s_.size()) return u;
      const char op = s_[pos_];
      if (op != '*' && op != '.' && op != '/') return u;
      ++pos_;
      const Unit rhs = factor();
      if (op == '/') {
        u.factor /= rhs.factor;
        u.d = u.d / rhs.d;
      } else {
        u.factor *= rhs.factor;
        u.d = u.d * rhs.d;
      }
    }
  }

  Unit factor() {
    Unit u = primary();
    skip_space();
    int p = 1;
    if (at("^")) {
      ++pos_;
      skip_space();
      bool neg = false;
      if (at("-") || at("+")) {
        neg = s_[pos_] == '-';
        ++pos_;
      }
      const std::size_t start = pos_;
      while (pos_ < s_.size() && s_[pos_] >= '0' && s_[pos_] <= '9') ++pos_;
      if (start == pos_) fail("'^' must be followed by an integer power");
      if (pos_ - start > 2) fail("power too large");
      p = std::stoi(std::string(s_.substr(start, pos_ - start)));
      if (neg) p = -p;
    } else if (at("\xC2\xB2")) {  // ²
      pos_ += 2;
      p = 2;
    } else if (at("\xC2\xB3")) {  // ³
      pos_ += 2;
      p = 3;
    }
    if (p != 1) {
      u.factor = std::pow(u.factor, p);
      u.d = u.d.pow(p);
    }
    return u;
  }

  static bool symbol_byte(unsigned char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c >= 0x80;
  }

  Unit primary() {
    skip_space();
    if (pos_ >= s_.size()) fail("a unit symbol is missing");
    if (at("(")) {
      ++pos_;
      Unit u = expression();
      skip_space();
      if (!at(")")) fail("missing ')'");
      ++pos_;
      return u;
    }
    if (at("1")) {  // "1/s"
      ++pos_;
      return {};
    }
    const std::size_t start = pos_;
    while (pos_ < s_.size() && symbol_byte(static_cast<unsigned char>(s_[pos_])) && !at("\xC2\xB2") &&
           !at("\xC2\xB3"))
      ++pos_;
    if (start == pos_) fail("expected a unit symbol at '" + std::string(s_.substr(pos_)) + "'");
    return symbol(s_.substr(start, pos_ - start));
  }

  Unit symbol(std::string_view sym) const {
    for (const UnitSymbol& u : kSymbols)
      if (u.symbol == sym) return {u.factor, u.d};
    for (const Prefix& p : kPrefixes) {
      if (sym.size() <= p.text.size() || sym.substr(0, p.text.size()) != p.text) continue;
      const std::string_view base = sym.substr(p.text.size());
      for (const UnitSymbol& u : kSymbols)
        if (u.prefixable && u.symbol == base) return {p.factor * u.factor, u.d};
    }
    throw UnitError("unknown unit '" + std::string(sym) + "' in '" + std::string(whole_) + "' (" +
                    kKnownList + ")");
  }
};

struct Parsed {
  Quantity q;
  bool has_unit = false;
  std::string unit_text;
};

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

Parsed parse(std::string_view text) {
  const std::string_view t = trim(text);
  if (t.empty()) throw UnitError("empty quantity (expected a number with an optional unit, e.g. '100 um')");
  std::string_view num = t;
  bool negate = false;
  if (num.front() == '+' || num.front() == '-') {
    negate = num.front() == '-';
    num.remove_prefix(1);
  }
  double v = 0.0;
  const auto [end, ec] = std::from_chars(num.data(), num.data() + num.size(), v);
  if (ec == std::errc::result_out_of_range)
    throw UnitError("'" + std::string(t) + "' is not a finite number (out of the range of a double)");
  if (ec != std::errc() || end == num.data())
    throw UnitError("'" + std::string(t) + "' does not start with a number");
  if (!std::isfinite(v)) throw UnitError("'" + std::string(t) + "' is not a finite number");
  if (negate) v = -v;
  const std::string_view unit = trim(std::string_view(end, num.data() + num.size() - end));
  Parsed p;
  p.q.value_si = v;
  if (!unit.empty()) {
    const Unit u = UnitParser(unit, t).parse();
    p.q.value_si = v * u.factor;
    p.q.dimension = u.d;
    p.has_unit = true;
    p.unit_text = std::string(unit);
  }
  if (!std::isfinite(p.q.value_si))
    throw UnitError("'" + std::string(t) + "' overflows to a non-finite value");
  return p;
}

}  // namespace

std::string describe_dimension(Dimension d) {
  for (const NamedDimension& n : kNamed)
    if (n.d == d) return d == dim::dimensionless ? n.name : std::string(n.name) + " (" + n.unit + ")";
  return "a quantity in " + generic_unit(d);
}

std::string si_unit(Dimension d) {
  for (const NamedDimension& n : kNamed)
    if (n.d == d) return d == dim::stiffness ? "N/m" : n.unit;
  return generic_unit(d);
}

double parse_quantity(std::string_view text, Dimension expected) {
  const Parsed p = parse(text);
  if (p.has_unit && p.q.dimension != expected) {
    std::string got = describe_dimension(p.q.dimension);
    // "(a length)" reads better than "(a length (m))" after the unit the user wrote.
    if (const auto paren = got.find(" ("); paren != std::string::npos) got.resize(paren);
    throw UnitError("expected " + describe_dimension(expected) + ", got '" + p.unit_text + "' (" + got + ")");
  }
  return p.q.value_si;
}

Quantity parse_quantity(std::string_view text) { return parse(text).q; }

}  // namespace spreadsim
