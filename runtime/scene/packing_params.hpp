// The [packing] parameters that the scene and the evaluation share, declared and checked once: PackingSpec
// (runtime/scene/scene_spec.hpp) and PackingOptions (runtime/analysis/packing.hpp) both are PackingParams,
// the parser reads them with the ranges below and refuses what check_packing_params finds with the key's
// file:line:col, evaluate_packing with an InputError. The choice keys are enums with their scene names (the
// same names summary.json and result.h5 write), indexed by the enum's value, in the order the parser lists
// them.
#pragma once
#include <array>
#include <cstddef>
#include <optional>
#include <string>

#include "runtime/scene/key_reader.hpp"

namespace spreadsim {

// packing.method: voxel columns, or the exact sphere-box volumes (docs/physics.md section 8).
enum class PackingMethod { Voxel, Exact };
inline constexpr std::array<const char*, 2> kPackingMethodNames = {"voxel", "exact"};

// packing.bin_height: how one bin's layer height is read (docs/physics.md section 8; every result reports all
// four): "max" (the highest solid voxel), "subbin_max" (the mean of the sub-bins' highest), "surface_mean"
// (the mean column top), "centre_max" (the highest top of the particles centred in the bin).
enum class BinHeight { Max, SubbinMax, SurfaceMean, CentreMax };
inline constexpr int kBinHeightReadings = 4;
inline constexpr std::array<const char*, kBinHeightReadings> kBinHeightNames = {"max", "subbin_max",
                                                                                "surface_mean", "centre_max"};

// packing.exclude: the particles left out of the layer (runtime/analysis/layer_membership.hpp):
// "tool_and_detached" (in contact with or adhering to a tool, and clusters not connected to the substrate
// through contacts), "tool" (only the former), "none".
enum class LayerExclusion { ToolAndDetached, Tool, None };
inline constexpr std::array<const char*, 3> kLayerExclusionNames = {"tool_and_detached", "tool", "none"};

template <class Enum, std::size_t N>
const char* enum_name(const std::array<const char*, N>& names, Enum value) {
  return names[static_cast<std::size_t>(value)];
}
inline const char* packing_method_name(PackingMethod m) { return enum_name(kPackingMethodNames, m); }
inline const char* bin_height_name(BinHeight b) { return enum_name(kBinHeightNames, b); }
inline const char* layer_exclusion_name(LayerExclusion e) { return enum_name(kLayerExclusionNames, e); }

// The allowed range of packing.bin_size, voxel_size and subbin_size, and of packing.starved_min_length.
inline constexpr Range kPackingCellRange = Range::positive();
inline constexpr Range kStarvedMinLengthRange = Range::nonnegative();

struct PackingParams {
  double bin_size_m = 100e-6;
  double voxel_size_m = 2.5e-6;  // the voxel method's voxel, the exact method's surface-mean samples
  PackingMethod method = PackingMethod::Voxel;
  BinHeight bin_height = BinHeight::Max;
  // SubbinMax's sub-bin edge: divides bin_size_m (voxel method: a multiple of the voxel); nullopt: half the
  // bin.
  std::optional<double> subbin_size_m;
  // The layer is starved when its columns stay below half the window's mean over at least this length at the
  // window's end (a patchy layer's thin column is not a pile that ran out); 0: 10 % of the window, at least
  // one bin.
  double starved_min_length_m = 0.0;
};

// The most voxels or sub-bins along one bin edge (and bins along one window edge) evaluate_packing makes.
inline constexpr double kMaxPackingDivisions = 1e7;

// n when `length` is a whole number n >= 1 of `unit` (to 1e-9 relative); 0 otherwise (also NaN). n may
// exceed kMaxPackingDivisions (or be infinite for a zero unit): the caller bounds it.
double whole_multiple(double length, double unit);

// What check_packing_params refuses: the scene key ("packing.voxel_size"), what is wrong (naming the value),
// and the allowed range.
struct PackingParamFault {
  std::string key;
  std::string message;
  std::string allowed;
};

// Every bin, voxel and sub-bin size in its range and finite, voxel and sub-bin no larger than the bin, the
// bin a whole number of sub-bins and (voxel method) of voxels, the sub-bin a whole number of voxels; the
// first fault found, nullopt when there is none.
std::optional<PackingParamFault> check_packing_params(const PackingParams& p);

}  // namespace spreadsim
