// A tiny JSON writer for flat objects of numbers, strings and bools (summary.json).
//
// - Keys keep insertion order; setting an existing key replaces its value in place.
// - Doubles are written with 17 significant digits ("%.17g", via std::to_chars: locale-independent), so they
//   parse back to the identical double. NaN and +-Inf have no JSON spelling and are written as null.
// - Integers are exact (int64/uint64). Strings are escaped per RFC 8259 (\" \\ \b \f \n \r \t, other control
//   characters as \u00XX); other bytes pass through unchanged, so the caller supplies valid UTF-8.
#pragma once
#include <concepts>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace spreadsim {

std::string json_escape(std::string_view s);     // the quoted JSON string literal of s
std::string json_number(double value);           // "%.17g", or "null" for NaN/Inf

class JsonObject {
 public:
  void set(std::string_view key, bool value);
  void set(std::string_view key, double value);
  void set(std::string_view key, std::string_view value);
  void set(std::string_view key, const char* value) { set(key, std::string_view(value)); }
  void set(std::string_view key, const std::string& value) { set(key, std::string_view(value)); }
  template <std::signed_integral T>
  void set(std::string_view key, T value) { set_raw(key, std::to_string(static_cast<std::int64_t>(value))); }
  template <std::unsigned_integral T>
    requires(!std::same_as<T, bool>)
  void set(std::string_view key, T value) { set_raw(key, std::to_string(static_cast<std::uint64_t>(value))); }
  void set(std::string_view key, float value) { set(key, static_cast<double>(value)); }
  void set_null(std::string_view key) { set_raw(key, "null"); }
  // An array of numbers (NaN/Inf as null), e.g. D10/D50/D90.
  void set_array(std::string_view key, std::span<const double> values);

  bool contains(std::string_view key) const;
  std::size_t size() const { return entries_.size(); }

  // "{\n  \"key\": value,\n  ...\n}\n" (indent 2), or compact "{"key":value,...}" with pretty = false.
  std::string str(bool pretty = true) const;
  // Writes str() atomically (write_file_atomic).
  void write(const std::string& path) const;

 private:
  void set_raw(std::string_view key, std::string json_value);
  std::vector<std::pair<std::string, std::string>> entries_;  // key, serialized value
};

}  // namespace spreadsim
