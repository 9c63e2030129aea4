// A small RAII wrapper over the HDF5 C API for spreadsim's outputs (result.h5, snapshots, checkpoints).
//
// Atomic commit: H5File::create(PATH) writes PATH.tmp; commit() flushes, closes, fsyncs the file, renames it
// to PATH and fsyncs the directory. A run killed before commit() leaves at most PATH.tmp (an existing PATH
// stays untouched); an H5File destroyed without commit() removes PATH.tmp. Objects are addressed by absolute
// paths
// ("/particles/final/radius"); groups on the way are created as needed. Arrays are row-major (C order) with
// the shape given; an empty shape means 1D of the data's length. Errors throw std::runtime_error with the
// HDF5 message, the file and the cause ("hdf5: DIR/result.h5.tmp: cannot write dataset /x: No space left on
// device (...)"). The first failed write ends the file: it is closed and PATH.tmp removed at once (an
// existing PATH stays as it was), and later calls on it throw; HDF5 never goes on with a broken file. HDF5 is
// not thread-safe in Debian's serial build: use one H5File/H5Reader at a time, from one thread.
#pragma once
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "kernels/math/vec3.hpp"
#include "runtime/io/atomic_file.hpp"

namespace spreadsim {

struct H5WriteOptions {
  // chunk along the first dimension (0: contiguous, or automatic when gzip is on)
  std::size_t chunk_rows = 0;
  int gzip_level = 0;  // 1..9 enables deflate (needs chunking; chosen automatically if chunk_rows is 0)
};

class H5File {
 public:
  // Creates PATH.tmp (truncating a stale one). Throws std::runtime_error if it cannot.
  static H5File create(const std::string& path);

  H5File(H5File&& other) noexcept;
  H5File& operator=(H5File&& other) noexcept;
  H5File(const H5File&) = delete;
  H5File& operator=(const H5File&) = delete;
  ~H5File();  // without commit(): closes and removes PATH.tmp

  const std::string& path() const { return path_; }  // the final PATH
  std::string temporary_path() const { return atomic_temporary_path(path_); }
  bool committed() const { return committed_; }

  // Creates the group and any missing parents; an existing group is fine.
  void create_group(const std::string& group_path);
  bool exists(const std::string& object_path) const;

  // Datasets (an existing dataset of that path is replaced). shape: {} = {data.size()}; its product must
  // equal data.size().
  void write_dataset(const std::string& dataset_path, std::span<const double> data,
                     const std::vector<std::size_t>& shape = {}, const H5WriteOptions& options = {});
  void write_dataset(const std::string& dataset_path, std::span<const std::int64_t> data,
                     const std::vector<std::size_t>& shape = {}, const H5WriteOptions& options = {});
  void write_dataset(const std::string& dataset_path, std::span<const std::uint64_t> data,
                     const std::vector<std::size_t>& shape = {}, const H5WriteOptions& options = {});
  // N x 3 double dataset from Vec3s.
  void write_dataset_vec3(const std::string& dataset_path, std::span<const Vec3> data,
                          const H5WriteOptions& options = {});

  // Attributes on a group or dataset (created if absent, replaced if present). Strings are variable-length
  // UTF-8 (h5py reads them as str).
  void write_attribute_double(const std::string& object_path, const std::string& name, double value);
  void write_attribute_int64(const std::string& object_path, const std::string& name, std::int64_t value);
  void write_attribute_string(const std::string& object_path, const std::string& name,
                              const std::string& value);

  // Flush, close, fsync, rename PATH.tmp -> PATH, fsync the directory. Further writes throw.
  void commit();

 private:
  H5File(std::string path, std::int64_t file_id) : path_(std::move(path)), file_id_(file_id) {}
  void close_and_discard() noexcept;
  std::int64_t require_open() const;
  // Runs body(file id); any exception discards the file (closed, PATH.tmp removed) and propagates.
  template <class Body>
  void guarded(Body&& body);

  std::string path_;
  // hid_t (int64 in HDF5 >= 1.10); kept as int64 so hdf5.h stays out of this header
  std::int64_t file_id_ = -1;
  bool committed_ = false;
  bool failed_ = false;  // a write failed: the file was discarded
};

// Read-only access (tests, tools, restart).
class H5Reader {
 public:
  explicit H5Reader(const std::string& path);  // throws std::runtime_error if it cannot be opened
  H5Reader(H5Reader&& other) noexcept;
  H5Reader& operator=(H5Reader&& other) noexcept;
  H5Reader(const H5Reader&) = delete;
  H5Reader& operator=(const H5Reader&) = delete;
  ~H5Reader();

  bool exists(const std::string& object_path) const;
  bool is_group(const std::string& object_path) const;
  std::vector<std::string> list_group(const std::string& group_path) const;  // member names, sorted by name
  std::vector<std::size_t> dataset_shape(const std::string& dataset_path) const;

  // Values converted to the requested type by HDF5 (e.g. an int64 dataset read as double).
  std::vector<double> read_dataset_double(const std::string& dataset_path) const;
  std::vector<std::int64_t> read_dataset_int64(const std::string& dataset_path) const;
  std::vector<std::uint64_t> read_dataset_uint64(const std::string& dataset_path) const;
  // An N x 3 dataset (write_dataset_vec3's) as points; std::runtime_error for any other length.
  std::vector<Vec3> read_dataset_vec3(const std::string& dataset_path) const;

  bool has_attribute(const std::string& object_path, const std::string& name) const;
  double read_attribute_double(const std::string& object_path, const std::string& name) const;
  std::int64_t read_attribute_int64(const std::string& object_path, const std::string& name) const;
  std::string read_attribute_string(const std::string& object_path, const std::string& name) const;

 private:
  std::string path_;
  std::int64_t file_id_ = -1;
};

// One-shot conveniences for tests.
std::vector<double> read_dataset_double(const std::string& file_path, const std::string& dataset_path);
std::vector<std::int64_t> read_dataset_int64(const std::string& file_path, const std::string& dataset_path);
std::vector<std::uint64_t> read_dataset_uint64(const std::string& file_path, const std::string& dataset_path);

}  // namespace spreadsim
