// The packing-fraction field of a spread layer (docs/physics.md section 8) and its companion fields.
//
// Bins of bin_size x bin_size in x-y cover the evaluation window: x in [window_x0, window_x0 +
// window_length), y in [y0, y0 + width_y) (the full periodic width; bins are periodic in y). Per bin b:
//   h_b  layer height above the substrate. Voxel: top of the highest solid voxel. Exact: highest point of any
//        sphere over the bin rectangle. 0 for an empty bin.
//   V_b  solid volume above the substrate. Voxel: solid voxels x voxel volume; a voxel is solid if its centre
//   is
//        inside any sphere (periodic images count). Exact: sum over spheres of the exact sphere-box volume.
//   Phi_b = V_b / (A_bin H) with H = mean of h_b over all bins (the actual mean layer height, not the gap).
// Bin-height readings (docs/physics.md section 8: the study does not define one bin's height). h_b is taken
// four ways, all computed every time; options.bin_height selects the one behind layer_height_m,
// packing_fraction and every mean derived from them, the others are summarised in `readings`:
//   Max          the top of the highest solid voxel in the bin (exact: the highest sphere point over it).
//   SubbinMax    the mean over the bin's sub-bins (subbin_size_m squares) of each sub-bin's Max.
//   SurfaceMean  the mean over the bin's voxel columns of each column's top solid voxel (0 for an empty
//                column). Exact method: the spheres' top surface sampled at the centres of a voxel_size_m
//                grid.
//   CentreMax    the highest particle top (z + r) among the particles whose centre lies in the bin (0 if
//   none).
// Only H changes with the reading, so phi mean = (solid volume / window area) / H under every reading.
// Voxels are dv cubes stacked from substrate_z upwards, columns aligned with the bin corners; there is no
// upper limit (each column is counted analytically from the spheres' chords, so "up to above the highest
// particle" holds by construction).
//
// Conventions and edge cases:
//  - Standard deviations are population (divide by the bin count).
//  - Empty window (no solid in any bin): all bins empty, H = 0, every Phi_b defined as 0 (not NaN), Phi mean
//  and
//    std 0, empty_bin_fraction 1, mean_diameter NaN in every bin.
//  - Particles high above the layer (ejected dust) count as they are: one dust grain raises its bin's h_b and
//  so
//    H. Set max_height_m to ignore every particle whose bottom (z - r) is more than max_height_m above the
//    substrate.
//  - Volume below the substrate is not counted; a particle wholly below it contributes nothing.
//  - Exact method: overlapping spheres are summed, so a contact's lens volume counts twice (the voxel method
//    counts it once). In a DEM bed the lenses are ~1e-6 of the solid volume (dense_42000: 1.1e-6).
//  - mean_diameter_m: volume-weighted mean diameter of the particles with volume in the bin (weight = the
//    particle's own volume in the bin: voxel count inside that sphere, or the exact sphere-box volume); NaN
//    where the bin holds no solid.
//  - Result is identical (bitwise) for any thread count of the Device.
// Invalid options throw InputError with the reason: what check_packing_params
// (runtime/scene/packing_params.hpp) refuses, with its scene key and allowed range (non-positive or
// non-finite bin, voxel or sub-bin; voxel or sub-bin larger than the bin; bin not an integer multiple of the
// sub-bin; voxel method only, as the exact method samples only its surface mean on the voxel grid: bin or
// sub-bin not an integer multiple of the voxel); non-positive or non-finite length or width; window length or
// width not an integer multiple of the bin (no partial bins are made: choose the window to fit); non-positive
// period_x or max_height; span lengths that differ; a non-positive or non-finite radius or coordinate.
#pragma once
#include <array>
#include <optional>
#include <span>
#include <vector>

#include "kernels/metrics/linear_trend.hpp"
#include "runtime/engine/device.hpp"
#include "runtime/scene/packing_params.hpp"

namespace spreadsim {

// The parameters the scene's [packing] shares (bin, voxel and sub-bin sizes, method, bin height, starvation
// length: PackingParams, checked by check_packing_params) and the evaluation's own window.
struct PackingOptions : PackingParams {
  using Method = PackingMethod;
  double window_x0_m = 0.0;
  double window_length_m = 0.0;
  double y0_m = 0.0;
  double width_y_m = 0.0;              // the periodic width in y
  double substrate_z_m = 0.0;          // heights are measured from here
  std::optional<double> period_x_m;    // periodic images in x with this period (e.g. a periodic test bed)
  std::optional<double> max_height_m;  // ignore particles whose bottom is higher above the substrate
};

// The window's layer under one bin-height reading.
struct ReadingSummary {
  double mean_layer_height_m = 0.0, layer_height_std_m = 0.0;  // H and std(h_b)
  double packing_fraction_mean = 0.0, packing_fraction_std = 0.0;
};

struct PackingField {
  int nx = 0, ny = 0;  // bins along x and y; bin (ix, iy) is entry iy * nx + ix
  // Per bin, nx * ny entries:
  std::vector<double> x_centre_m, y_centre_m;
  std::vector<double> packing_fraction;   // Phi_b = V_b / (A_bin H), 0 when H = 0
  std::vector<double> layer_height_m;     // h_b, also the top-surface height map
  std::vector<double> effective_depth_m;  // V_b / A_bin (no height normalisation)
  std::vector<double> mean_diameter_m;    // volume-weighted mean diameter; NaN where the bin is empty
  std::vector<double> solid_volume_m3;    // V_b
  double packing_fraction_mean = 0.0, packing_fraction_std = 0.0;
  double mean_layer_height_m = 0.0, layer_height_std_m = 0.0;  // H and std(h_b)
  double roughness_sa_m = 0.0;                                 // mean |h_b - H|
  double roughness_sq_m = 0.0;                                 // rms (h_b - H) (equals layer_height_std_m)
  double empty_bin_fraction = 0.0;                             // bins with no solid
  double mean_effective_depth_m = 0.0;  // mean of V_b / A_bin = total solid volume / window area
  // Per x-column (nx entries): bin-centre x and the means over the column's ny bins.
  std::vector<double> column_x_centre_m, column_packing_fraction, column_layer_height_m,
      column_effective_depth_m;
  // The columns' straight-line trends along x (kernels/metrics/linear_trend.hpp): phi per metre, and the
  // powder laid per area (effective depth) per metre of window; a pile running out shows as a falling trend.
  LinearTrend column_packing_fraction_trend, column_effective_depth_trend;
  // Where the layer first falls below half its window mean (solid volume per area, columns from the window's
  // start): the column's left edge; NaN when it never does. A patchy layer shows this too.
  double thin_from_x_m = 0.0;
  // Where the layer starves: the left edge of the run of columns below half the mean that reaches the
  // window's end, when that run is at least starved_min_length long (the pile ran out); NaN otherwise.
  double starved_from_x_m = 0.0;
  // Every reading (index: BinHeight), the selected one included: per bin h_b, and the window's summary.
  BinHeight bin_height = BinHeight::Max;
  double subbin_size_m = 0.0;  // the sub-bin edge SubbinMax used
  std::array<std::vector<double>, kBinHeightReadings> reading_layer_height_m;
  std::array<ReadingSummary, kBinHeightReadings> readings;
  int particles_in_window = 0;  // particles (after max_height) whose centre lies in the window (x wrapped by
                                // period_x when given; y wrapped by width_y)
};

// x, y, z: particle centres [m]; radius [m]. All spans of equal length.
PackingField evaluate_packing(Device& device, std::span<const double> x, std::span<const double> y,
                              std::span<const double> z, std::span<const double> radius,
                              const PackingOptions& options);

}  // namespace spreadsim
