#include "runtime/scene/packing_params.hpp"

#include <algorithm>
#include <cmath>

namespace spreadsim {

double whole_multiple(double length, double unit) {
  const double q = length / unit;
  const double n = std::round(q);
  if (!(n >= 1.0) || !(std::abs(q - n) <= 1e-9 * std::max(1.0, q))) return 0.0;
  return n;
}

namespace {

using keys::with_unit;

std::optional<PackingParamFault> out_of_range(const char* key, double v, Range range) {
  if (range.contains(v) && std::isfinite(v)) return std::nullopt;
  return PackingParamFault{key, "value " + with_unit(v, dim::length) + " is out of range",
                           range.text(dim::length) + ", finite"};
}

// `whole` (named `whole_name`) a whole number, at most kMaxPackingDivisions, of `unit` (`unit_name`, its
// pieces `pieces`).
std::optional<PackingParamFault> whole(const char* key, const char* whole_name, double whole_m,
                                       const char* pieces, const char* unit_name, double unit_m) {
  const double n = whole_multiple(whole_m, unit_m);
  const std::string ratio = std::string(whole_name) + " / " + unit_name;
  if (n == 0.0)
    return PackingParamFault{key,
                             std::string(whole_name) + " " + with_unit(whole_m, dim::length) +
                                 " is not a whole number of " + pieces + " of " +
                                 with_unit(unit_m, dim::length),
                             ratio + " an integer"};
  if (n > kMaxPackingDivisions)
    return PackingParamFault{key,
                             std::string(whole_name) + " " + with_unit(whole_m, dim::length) + " is " +
                                 keys::fmt(n) + " " + pieces + " of " + with_unit(unit_m, dim::length),
                             ratio + " <= " + keys::fmt(kMaxPackingDivisions)};
  return std::nullopt;
}

}  // namespace

std::optional<PackingParamFault> check_packing_params(const PackingParams& p) {
  if (auto f = out_of_range("packing.bin_size", p.bin_size_m, kPackingCellRange)) return f;
  if (auto f = out_of_range("packing.voxel_size", p.voxel_size_m, kPackingCellRange)) return f;
  if (p.subbin_size_m)
    if (auto f = out_of_range("packing.subbin_size", *p.subbin_size_m, kPackingCellRange)) return f;
  if (auto f = out_of_range("packing.starved_min_length", p.starved_min_length_m, kStarvedMinLengthRange))
    return f;
  const double bin_limit_m = p.bin_size_m * (1.0 + 1e-12);
  if (p.voxel_size_m > bin_limit_m)
    return PackingParamFault{"packing.voxel_size",
                             "voxel_size " + with_unit(p.voxel_size_m, dim::length) +
                                 " is larger than bin_size " + with_unit(p.bin_size_m, dim::length),
                             "<= bin_size"};
  if (p.subbin_size_m && *p.subbin_size_m > bin_limit_m)
    return PackingParamFault{"packing.subbin_size",
                             "subbin_size " + with_unit(*p.subbin_size_m, dim::length) +
                                 " is larger than bin_size " + with_unit(p.bin_size_m, dim::length),
                             "<= bin_size"};
  const bool voxel = p.method == PackingMethod::Voxel;
  if (voxel)
    if (auto f =
            whole("packing.voxel_size", "bin_size", p.bin_size_m, "voxels", "voxel_size", p.voxel_size_m))
      return f;
  if (p.subbin_size_m) {
    if (auto f = whole("packing.subbin_size", "bin_size", p.bin_size_m, "sub-bins", "subbin_size",
                       *p.subbin_size_m))
      return f;
    if (voxel)
      if (auto f = whole("packing.subbin_size", "subbin_size", *p.subbin_size_m, "voxels", "voxel_size",
                         p.voxel_size_m))
        return f;
  }
  return std::nullopt;
}

}  // namespace spreadsim
