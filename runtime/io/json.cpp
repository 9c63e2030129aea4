#include "runtime/io/json.hpp"

#include <charconv>
#include <cmath>

#include "runtime/io/atomic_file.hpp"

namespace spreadsim {

std::string json_escape(std::string_view s) {
  std::string out;
  out.reserve(s.size() + 2);
  out.push_back('"');
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\b': out += "\\b"; break;
      case '\f': out += "\\f"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      default:
        if (c < 0x20) {
          static const char hex[] = "0123456789abcdef";
          out += "\\u00";
          out.push_back(hex[c >> 4]);
          out.push_back(hex[c & 0xF]);
        } else {
          out.push_back(ch);
        }
    }
  }
  out.push_back('"');
  return out;
}

std::string json_number(double value) {
  if (!std::isfinite(value)) return "null";
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, value, std::chars_format::general, 17);
  return std::string(buf, res.ptr);
}

void JsonObject::set_raw(std::string_view key, std::string json_value) {
  for (auto& [k, v] : entries_)
    if (k == key) {
      v = std::move(json_value);
      return;
    }
  entries_.emplace_back(std::string(key), std::move(json_value));
}

void JsonObject::set(std::string_view key, bool value) { set_raw(key, value ? "true" : "false"); }
void JsonObject::set(std::string_view key, double value) { set_raw(key, json_number(value)); }
void JsonObject::set(std::string_view key, std::string_view value) { set_raw(key, json_escape(value)); }

void JsonObject::set_array(std::string_view key, std::span<const double> values) {
  std::string s = "[";
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (i) s += ", ";
    s += json_number(values[i]);
  }
  s += "]";
  set_raw(key, std::move(s));
}

bool JsonObject::contains(std::string_view key) const {
  for (const auto& e : entries_)
    if (e.first == key) return true;
  return false;
}

std::string JsonObject::str(bool pretty) const {
  if (entries_.empty()) return pretty ? "{}\n" : "{}";
  std::string out = pretty ? "{\n" : "{";
  for (std::size_t i = 0; i < entries_.size(); ++i) {
    if (pretty) out += "  ";
    out += json_escape(entries_[i].first);
    out += pretty ? ": " : ":";
    out += entries_[i].second;
    if (i + 1 < entries_.size()) out += ",";
    if (pretty) out += "\n";
  }
  out += pretty ? "}\n" : "}";
  return out;
}

void JsonObject::write(const std::string& path) const { write_file_atomic(path, str(true)); }

}  // namespace spreadsim
