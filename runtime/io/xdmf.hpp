// XDMF 3 index of particle snapshots stored in an HDF5 file, so ParaView (and VTK's vtkXdmf3Reader) opens the
// time series directly. Layout in the HDF5 file, one group per snapshot k (written by
// write_particle_snapshot):
//   /snapshots/<k>/position  N x 3 double [m]      -> Geometry XYZ of a Polyvertex topology (one vertex each)
//   /snapshots/<k>/radius    N double [m]          -> Attribute "radius" (Scalar)
//   /snapshots/<k>/velocity  N x 3 double [m/s]    -> Attribute "velocity" (Vector)
//   /snapshots/<k>/id        N int64               -> Attribute "id" (Scalar)
//   /snapshots/<k>/vertex    N int64 = 0..N-1      -> the Polyvertex connectivity (Xdmf3 needs it for cells)
//   attributes on /snapshots/<k>: time_s (double), count (int64)
// In ParaView: open the .xdmf (Xdmf3 reader), choose the "Point Gaussian" representation, enable "Scale by
// array" with radius (Gaussian radius 1, shader "Sphere"); or apply a Glyph filter (Sphere, scale by radius,
// factor 2 since the glyph's size is a diameter). The HDF5 path inside the XDMF is relative to the XDMF
// file's folder.
#pragma once
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "kernels/math/vec3.hpp"
#include "runtime/io/h5file.hpp"

namespace spreadsim {

struct XdmfSnapshot {
  double time_s = 0.0;
  std::string group;       // e.g. "/snapshots/3"
  std::int64_t count = 0;  // number of particles
};

// Writes the four datasets of one snapshot into group (e.g. "/snapshots/3") plus its time_s/count attributes.
// All spans must have the same length (std::invalid_argument otherwise).
void write_particle_snapshot(H5File& file, const std::string& group, double time_s,
                             std::span<const Vec3> position_m, std::span<const double> radius_m,
                             std::span<const Vec3> velocity_m_s, std::span<const std::int64_t> id,
                             const H5WriteOptions& options = {});

// The snapshots found under parent (default "/snapshots") of an HDF5 file: subgroups with a position dataset,
// sorted numerically by name, time from the time_s attribute (0 if absent), count from position's shape.
std::vector<XdmfSnapshot> list_particle_snapshots(const H5Reader& file,
                                                  const std::string& parent = "/snapshots");

// The XDMF text: a Temporal collection of Uniform grids, one per snapshot; h5_reference is the HDF5 file name
// as the XDMF's reader should find it (relative to the XDMF file, e.g. "result.h5").
std::string particle_series_xdmf(const std::string& h5_reference, std::span<const XdmfSnapshot> snapshots);

// Writes particle_series_xdmf atomically to xdmf_path.
void write_particle_series_xdmf(const std::string& xdmf_path, const std::string& h5_reference,
                                std::span<const XdmfSnapshot> snapshots);

// Convenience: reads the snapshots of a committed HDF5 file and writes xdmf_path beside it (the reference is
// the HDF5 file's path relative to the XDMF's folder).
void write_particle_series_xdmf_for(const std::string& xdmf_path, const std::string& h5_path,
                                    const std::string& parent = "/snapshots");

}  // namespace spreadsim
