#include "runtime/io/json.hpp"

#include <fstream>
#include <sstream>
#include <stdexcept>

#include "runtime/io/atomic_file.hpp"

namespace spreadsim {

std::string json_dump(const Json& j, int indent) {
  return j.dump(indent, ' ', /*ensure_ascii=*/false, Json::error_handler_t::replace);
}

std::string json_number(double value) { return json_dump(Json(value)); }

Json read_json_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::ostringstream text;
  text << in.rdbuf();
  try {
    return Json::parse(text.str());
  } catch (const Json::parse_error& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
}

void JsonObject::set_array(std::string_view key, std::span<const double> values) {
  Json a = Json::array();
  for (const double v : values) a.push_back(v);
  slot(key) = std::move(a);
}

std::string JsonObject::str(bool pretty) const { return pretty ? json_dump(j_, 2) + "\n" : json_dump(j_); }

void JsonObject::write(const std::string& path) const { write_file_atomic(path, str(true)); }

}  // namespace spreadsim
