// A tiny reader for the flat JSON objects spreadsim writes (summary.json): one top-level object whose values
// are numbers, strings, bools, null, or arrays of those. Every value keeps its raw JSON text, so a value can be
// copied into another JSON line or a CSV cell without a round trip through double (steps stay exact).
#pragma once
#include <cctype>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace spreadsim::cli {

struct JsonValue {
  enum class Kind { Null, Bool, Number, String, Array };
  Kind kind = Kind::Null;
  bool boolean = false;
  double number = 0.0;
  std::string text;  // the decoded string (String)
  std::string raw;   // the value's JSON text as written
};

class FlatJson {
 public:
  std::vector<std::pair<std::string, JsonValue>> entries;

  const JsonValue* find(std::string_view key) const {
    for (const auto& [k, v] : entries)
      if (k == key) return &v;
    return nullptr;
  }
  std::optional<double> number(std::string_view key) const {
    const JsonValue* v = find(key);
    if (v == nullptr || v->kind != JsonValue::Kind::Number) return std::nullopt;
    return v->number;
  }
  std::optional<bool> boolean(std::string_view key) const {
    const JsonValue* v = find(key);
    if (v == nullptr || v->kind != JsonValue::Kind::Bool) return std::nullopt;
    return v->boolean;
  }
  std::optional<std::string> string(std::string_view key) const {
    const JsonValue* v = find(key);
    if (v == nullptr || v->kind != JsonValue::Kind::String) return std::nullopt;
    return v->text;
  }
  // The value as a CSV/plain cell: a string decoded, null as "", anything else its raw JSON text.
  std::string cell(std::string_view key) const {
    const JsonValue* v = find(key);
    if (v == nullptr || v->kind == JsonValue::Kind::Null) return "";
    return v->kind == JsonValue::Kind::String ? v->text : v->raw;
  }
};

namespace detail {

class JsonParser {
 public:
  explicit JsonParser(std::string_view s) : s_(s) {}

  FlatJson parse_object() {
    FlatJson out;
    skip_ws();
    expect('{');
    skip_ws();
    if (peek() == '}') {
      ++i_;
    } else {
      for (;;) {
        skip_ws();
        std::string key = parse_string();
        skip_ws();
        expect(':');
        skip_ws();
        JsonValue v = parse_value(true);
        out.entries.emplace_back(std::move(key), std::move(v));
        skip_ws();
        if (peek() == ',') { ++i_; continue; }
        expect('}');
        break;
      }
    }
    skip_ws();
    if (i_ != s_.size()) fail("trailing characters after the object");
    return out;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error("JSON: " + what + " at offset " + std::to_string(i_));
  }
  char peek() const { return i_ < s_.size() ? s_[i_] : '\0'; }
  void expect(char c) {
    if (peek() != c) fail(std::string("expected '") + c + "'");
    ++i_;
  }
  void skip_ws() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\n' || s_[i_] == '\r' || s_[i_] == '\t')) ++i_;
  }
  bool take_word(std::string_view w) {
    if (s_.substr(i_, w.size()) != w) return false;
    i_ += w.size();
    return true;
  }
  static void append_utf8(std::string& out, unsigned cp) {
    if (cp < 0x80) {
      out += static_cast<char>(cp);
    } else if (cp < 0x800) {
      out += static_cast<char>(0xC0 | (cp >> 6));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    } else if (cp < 0x10000) {
      out += static_cast<char>(0xE0 | (cp >> 12));
      out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    } else {
      out += static_cast<char>(0xF0 | (cp >> 18));
      out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
      out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    }
  }
  unsigned hex4() {
    if (i_ + 4 > s_.size()) fail("short \\u escape");
    unsigned v = 0;
    for (int k = 0; k < 4; ++k) {
      const char c = s_[i_++];
      v <<= 4;
      if (c >= '0' && c <= '9') v |= static_cast<unsigned>(c - '0');
      else if (c >= 'a' && c <= 'f') v |= static_cast<unsigned>(c - 'a' + 10);
      else if (c >= 'A' && c <= 'F') v |= static_cast<unsigned>(c - 'A' + 10);
      else fail("bad \\u escape");
    }
    return v;
  }
  std::string parse_string() {
    expect('"');
    std::string out;
    for (;;) {
      if (i_ >= s_.size()) fail("unterminated string");
      const char c = s_[i_++];
      if (c == '"') break;
      if (c != '\\') { out += c; continue; }
      if (i_ >= s_.size()) fail("unterminated escape");
      const char e = s_[i_++];
      switch (e) {
        case '"': out += '"'; break;
        case '\\': out += '\\'; break;
        case '/': out += '/'; break;
        case 'b': out += '\b'; break;
        case 'f': out += '\f'; break;
        case 'n': out += '\n'; break;
        case 'r': out += '\r'; break;
        case 't': out += '\t'; break;
        case 'u': {
          unsigned cp = hex4();
          if (cp >= 0xD800 && cp < 0xDC00 && take_word("\\u")) {  // a surrogate pair
            const unsigned lo = hex4();
            cp = 0x10000 + ((cp - 0xD800) << 10) + (lo - 0xDC00);
          }
          append_utf8(out, cp);
          break;
        }
        default: fail("bad escape");
      }
    }
    return out;
  }
  JsonValue parse_value(bool allow_array) {
    JsonValue v;
    const std::size_t start = i_;
    const char c = peek();
    if (c == '"') {
      v.kind = JsonValue::Kind::String;
      v.text = parse_string();
    } else if (take_word("true")) {
      v.kind = JsonValue::Kind::Bool;
      v.boolean = true;
    } else if (take_word("false")) {
      v.kind = JsonValue::Kind::Bool;
    } else if (take_word("null")) {
      v.kind = JsonValue::Kind::Null;
    } else if (c == '[' && allow_array) {
      v.kind = JsonValue::Kind::Array;
      ++i_;
      skip_ws();
      if (peek() == ']') {
        ++i_;
      } else {
        for (;;) {
          skip_ws();
          parse_value(false);  // flat: arrays of scalars only
          skip_ws();
          if (peek() == ',') { ++i_; continue; }
          expect(']');
          break;
        }
      }
    } else if (c == '-' || (c >= '0' && c <= '9')) {
      std::size_t j = i_;
      while (j < s_.size() && (std::isdigit(static_cast<unsigned char>(s_[j])) || s_[j] == '-' || s_[j] == '+' ||
                               s_[j] == '.' || s_[j] == 'e' || s_[j] == 'E'))
        ++j;
      const std::string num(s_.substr(i_, j - i_));
      char* end = nullptr;
      v.kind = JsonValue::Kind::Number;
      v.number = std::strtod(num.c_str(), &end);
      if (end != num.c_str() + num.size()) fail("bad number '" + num + "'");
      i_ = j;
    } else {
      fail("unexpected character");
    }
    v.raw = std::string(s_.substr(start, i_ - start));
    return v;
  }

  std::string_view s_;
  std::size_t i_ = 0;
};

}  // namespace detail

// Throws std::runtime_error on malformed input.
inline FlatJson parse_flat_json(std::string_view text) { return detail::JsonParser(text).parse_object(); }

inline FlatJson read_flat_json_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::ostringstream ss;
  ss << in.rdbuf();
  try {
    return parse_flat_json(ss.str());
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
}

}  // namespace spreadsim::cli
