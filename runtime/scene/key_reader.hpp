// What a scene section offers to the code that reads its keys outside the parser (a tool kind's own keys,
// runtime/setup/tools/): typed getters with defaults and range checks. The parser implements it, so every
// error carries the key's file:line:col, the value and the allowed range.
#pragma once
#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>
#include <string_view>

#include "runtime/scene/units.hpp"

namespace spreadsim {

namespace keys {
inline std::string fmt(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}
inline std::string with_unit(double v, Dimension d) {
  const std::string u = si_unit(d);
  return u.empty() ? fmt(v) : fmt(v) + " " + u;
}
}  // namespace keys

// Allowed interval of a number; text() gives the "(allowed: ...)" part.
struct Range {
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  double lo = -kInf;
  double hi = kInf;
  bool lo_closed = true;
  bool hi_closed = true;

  static constexpr Range any() { return {}; }
  static constexpr Range positive() { return {0.0, kInf, false, true}; }
  static constexpr Range nonnegative() { return {0.0, kInf, true, true}; }
  static constexpr Range closed(double a, double b) { return {a, b, true, true}; }
  static constexpr Range open(double a, double b) { return {a, b, false, false}; }
  static constexpr Range left_open(double a, double b) { return {a, b, false, true}; }

  constexpr bool contains(double v) const {
    const bool lo_ok = lo_closed ? v >= lo : v > lo;
    const bool hi_ok = hi_closed ? v <= hi : v < hi;
    return lo_ok && hi_ok;
  }
  std::string text(Dimension d) const {
    // (strings appended, not a C string prefixed to a temporary: GCC 12 warns falsely of -Wrestrict there)
    std::string u = si_unit(d);
    if (!u.empty()) u.insert(0, 1, ' ');
    if (hi == kInf) return std::string(lo_closed ? ">= " : "> ") + keys::fmt(lo) + u;
    if (lo == -kInf) return std::string(hi_closed ? "<= " : "< ") + keys::fmt(hi) + u;
    return std::string(lo_closed ? "[" : "(") + keys::fmt(lo) + ", " + keys::fmt(hi) +
           (hi_closed ? "]" : ")") + u;
  }
};

class KeyReader {
 public:
  // A quantity: a TOML number in SI or a string "NUMBER UNIT" of dimension d.
  virtual double quantity(std::string_view key, Dimension d, double def, Range range) = 0;
  virtual double number(std::string_view key, double def, Range range) = 0;
  virtual std::int64_t integer(std::string_view key, std::int64_t def, std::int64_t lo, std::int64_t hi) = 0;
  virtual bool boolean(std::string_view key, bool def) = 0;
  // An error at the key's place (a check between keys of the section).
  [[noreturn]] virtual void fail_at_key(std::string_view key, const std::string& message,
                                        const std::string& allowed) = 0;
  // The key's full path ("tool.roller.diameter"), for messages.
  virtual std::string key_path(std::string_view key) const = 0;

 protected:
  ~KeyReader() = default;
};

}  // namespace spreadsim
