// JSON for spreadsim's outputs (summary.json, the CLI's status lines and sweep files), through nlohmann::json
// (Debian's nlohmann-json3-dev).
//
// - Json is nlohmann::ordered_json: keys keep insertion order; setting a key again replaces its value in
// place.
// - Doubles are written in the shortest form that parses back to the identical double ("0.1", "2.0",
//   "1e+20", "-0.0"). NaN and +-Inf have no JSON spelling and are written as null (read back as null).
// - Integers are exact (int64/uint64: a 64-bit hash survives). Strings are escaped per RFC 8259 (\" \\ \b
//   \f \n \r \t, other control characters as \u00XX); other bytes pass through, and bytes that are not
//   valid UTF-8 are written as U+FFFD (json_dump never throws on a bad string).
#pragma once
#include <concepts>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <string_view>

namespace spreadsim {

using Json = nlohmann::ordered_json;

// The JSON text of j: compact with indent < 0, else pretty with that indent (no final newline).
std::string json_dump(const Json& j, int indent = -1);
std::string json_number(double value);  // json_dump(value): shortest round-trip form, "null" for NaN/Inf

// The JSON text in PATH. Throws std::runtime_error naming PATH when it cannot be read or is not JSON.
Json read_json_file(const std::string& path);

// A flat object of numbers, strings, bools, null and arrays of numbers (summary.json, status lines).
class JsonObject {
 public:
  void set(std::string_view key, bool value) { slot(key) = value; }
  void set(std::string_view key, double value) { slot(key) = value; }
  void set(std::string_view key, std::string_view value) { slot(key) = value; }
  void set(std::string_view key, const char* value) { set(key, std::string_view(value)); }
  void set(std::string_view key, const std::string& value) { set(key, std::string_view(value)); }
  template <std::signed_integral T>
  void set(std::string_view key, T value) {
    slot(key) = static_cast<std::int64_t>(value);
  }
  template <std::unsigned_integral T>
  requires(!std::same_as<T, bool>) void set(std::string_view key, T value) {
    slot(key) = static_cast<std::uint64_t>(value);
  }
  void set(std::string_view key, float value) { set(key, static_cast<double>(value)); }
  void set_null(std::string_view key) { slot(key) = nullptr; }
  // An array of numbers (NaN/Inf as null), e.g. D10/D50/D90.
  void set_array(std::string_view key, std::span<const double> values);

  bool contains(std::string_view key) const { return j_.contains(key); }
  std::size_t size() const { return j_.size(); }

  // Pretty (indent 2) with a final newline, or compact "{"key":value,...}" with pretty = false.
  std::string str(bool pretty = true) const;
  // Writes str() atomically (write_file_atomic).
  void write(const std::string& path) const;

 private:
  Json& slot(std::string_view key) { return j_[std::string(key)]; }
  Json j_ = Json::object();
};

}  // namespace spreadsim
