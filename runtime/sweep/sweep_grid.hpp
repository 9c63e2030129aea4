// Sweeps (`spreadsim sweep`, runtime/sweep/slurm.hpp on a cluster): --grid parsing, the Cartesian product of
// the grids, CSV cells, and the concurrency-safe atomic file write (write_file_atomic_shared: job-array cases
// may finish at the same moment and all write sweep.csv).
#pragma once
#include <cstdio>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "runtime/io/atomic_file.hpp"

namespace spreadsim::sweep {

struct Grid {
  std::string key;
  std::vector<std::string> values;  // as written, each a TOML value or bare text (the override's VALUE)
};

inline std::string trim(std::string_view s) {
  std::size_t b = 0, e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t')) --e;
  return std::string(s.substr(b, e - b));
}

// "key=v1,v2,..." -> Grid. The values split at commas outside brackets and quotes, so a TOML array or a
// quoted string holding a comma is one value ("numerics.gravity=[0, 0, -9.81],[0, 0, -4.9]"). Throws
// std::invalid_argument on a missing '=', an empty key, an empty value or an unclosed bracket or quote.
inline Grid parse_grid(std::string_view text) {
  const std::size_t eq = text.find('=');
  if (eq == std::string_view::npos)
    throw std::invalid_argument("--grid '" + std::string(text) + "': expected KEY=V1,V2,...");
  Grid g;
  g.key = trim(text.substr(0, eq));
  if (g.key.empty()) throw std::invalid_argument("--grid '" + std::string(text) + "': empty key");
  const std::string_view rest = text.substr(eq + 1);
  int depth = 0;
  char quote = 0;
  std::size_t begin = 0;
  const auto take = [&](std::size_t end) {
    std::string v = trim(rest.substr(begin, end - begin));
    if (v.empty()) throw std::invalid_argument("--grid '" + std::string(text) + "': empty value");
    g.values.push_back(std::move(v));
    begin = end + 1;
  };
  for (std::size_t i = 0; i < rest.size(); ++i) {
    const char c = rest[i];
    if (quote != 0) {
      if (c == quote) quote = 0;
    } else if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == '[' || c == '{') {
      ++depth;
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    } else if (c == ',' && depth == 0) {
      take(i);
    }
  }
  if (quote != 0 || depth != 0)
    throw std::invalid_argument("--grid '" + std::string(text) + "': unclosed " +
                                (quote != 0 ? "quote" : "bracket"));
  take(rest.size());
  return g;
}

// Case k of the product (first grid varies slowest): the index of each grid's value.
inline std::vector<std::size_t> case_indices(const std::vector<Grid>& grids, std::size_t k) {
  std::vector<std::size_t> idx(grids.size(), 0);
  for (std::size_t g = grids.size(); g-- > 0;) {
    idx[g] = k % grids[g].values.size();
    k /= grids[g].values.size();
  }
  return idx;
}

inline std::size_t case_count(const std::vector<Grid>& grids) {
  std::size_t n = 1;
  for (const Grid& g : grids) n *= g.values.size();
  return n;
}

// The grid's overrides of case k ("key=value"), in grid order.
inline std::vector<std::string> case_overrides(const std::vector<Grid>& grids, std::size_t k) {
  const std::vector<std::size_t> idx = case_indices(grids, k);
  std::vector<std::string> out;
  for (std::size_t g = 0; g < grids.size(); ++g) out.push_back(grids[g].key + "=" + grids[g].values[idx[g]]);
  return out;
}

// A TOML string value "..." or '...' loses its quotes for display and CSV ("-250 rpm" -> -250 rpm).
inline std::string unquote(const std::string& v) {
  if (v.size() >= 2 && (v.front() == '"' || v.front() == '\'') && v.back() == v.front())
    return v.substr(1, v.size() - 2);
  return v;
}

// RFC 4180 cell: quoted when it holds a comma, a quote or a line break.
inline std::string csv_cell(const std::string& v) {
  if (v.find_first_of(",\"\r\n") == std::string::npos) return v;
  std::string out = "\"";
  for (char c : v) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

}  // namespace spreadsim::sweep
