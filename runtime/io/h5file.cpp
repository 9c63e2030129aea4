#include "runtime/io/h5file.hpp"

#include <hdf5.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <type_traits>
#include <utility>

#include "runtime/io/write_faults.hpp"

namespace spreadsim {
namespace {

static_assert(std::is_same_v<hid_t, std::int64_t>, "HDF5 >= 1.10 with 64-bit hid_t expected");

// Silences HDF5's automatic error printing for the duration of one call and restores the previous handler:
// our exceptions carry the message instead. (HDF5 keeps the handler per thread in thread-safe builds.)
class ErrorSilencer {
 public:
  ErrorSilencer() {
    H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~ErrorSilencer() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }
  ErrorSilencer(const ErrorSilencer&) = delete;
  ErrorSilencer& operator=(const ErrorSilencer&) = delete;

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

// What HDF5's error stack says: its messages (outermost first, the file driver's long one left out) and the
// errno the file driver reported (0 if none), e.g. ENOSPC from a write to a full disk.
struct StackReport {
  std::string text;
  int errno_value = 0;
  int messages = 0;
};

herr_t collect_error(unsigned, const H5E_error2_t* err, void* client) {
  auto* out = static_cast<StackReport*>(client);
  if (err->desc == nullptr || *err->desc == '\0') return 0;
  const std::string desc = err->desc;
  if (const auto e = desc.find("errno = "); e != std::string::npos) {
    out->errno_value = std::atoi(desc.c_str() + e + 8);
    return 0;
  }
  if (out->messages < 3) {  // the outermost few messages are enough
    if (!out->text.empty()) out->text += "; ";
    out->text += desc;
  }
  ++out->messages;
  return 0;
}

// The file an H5File call works on, for the messages (set by H5File's guarded calls).
thread_local const std::string* t_current_file = nullptr;

// "hdf5: [FILE: ]WHAT[: CAUSE] (HDF5's messages)": CAUSE is errno's text when the driver reported one.
[[noreturn]] void fail(const std::string& what) {
  StackReport report;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_DOWNWARD, collect_error, &report);
  H5Eclear2(H5E_DEFAULT);
  std::string message = "hdf5: ";
  if (t_current_file != nullptr) message += *t_current_file + ": ";
  message += what;
  if (report.errno_value != 0) message += std::string(": ") + std::strerror(report.errno_value);
  if (!report.text.empty()) message += " (" + report.text + ")";
  throw std::runtime_error(message);
}

// Names FILE in the messages of fail() for the scope.
class ScopedFile {
 public:
  explicit ScopedFile(const std::string& file) : previous_(std::exchange(t_current_file, &file)) {}
  ~ScopedFile() { t_current_file = previous_; }
  ScopedFile(const ScopedFile&) = delete;
  ScopedFile& operator=(const ScopedFile&) = delete;

 private:
  const std::string* previous_;
};

// Closes an HDF5 identifier by its kind's own close (H5Dclose, ...): unlike H5Idec_ref, which keeps an object
// whose close failed (a dataset whose last data could not be written) as a half-freed zombie that crashes
// the library's exit handler, these drop the identifier whatever happens.
herr_t close_id(hid_t id) {
  switch (H5Iget_type(id)) {
    case H5I_DATASET:
      return H5Dclose(id);
    case H5I_GROUP:
      return H5Gclose(id);
    case H5I_ATTR:
      return H5Aclose(id);
    case H5I_DATATYPE:
      return H5Tclose(id);
    case H5I_DATASPACE:
      return H5Sclose(id);
    case H5I_GENPROP_LST:
      return H5Pclose(id);
    default:
      return H5Idec_ref(id);
  }
}

// Closes an HDF5 handle of any kind at scope exit. Where a close may write (a dataset, an attribute, a group
// of a file being written), close() checks it: a close that fails (a full disk) is an error like any other.
class Handle {
 public:
  explicit Handle(hid_t id = -1) : id_(id) {}
  ~Handle() {
    if (id_ >= 0) close_id(id_);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  hid_t get() const { return id_; }
  operator hid_t() const { return id_; }
  void close(const std::string& what) {
    const hid_t id = std::exchange(id_, -1);
    if (id >= 0 && close_id(id) < 0) fail(what);
  }

 private:
  hid_t id_;
};

hid_t checked(hid_t id, const std::string& what) {
  if (id < 0) fail(what);
  return id;
}
void checked_status(herr_t status, const std::string& what) {
  if (status < 0) fail(what);
}

void require_absolute(const std::string& p) {
  if (p.empty() || p[0] != '/')
    throw std::invalid_argument("hdf5: object paths must be absolute, got '" + p + "'");
}

// True when every component of the absolute path exists (H5Lexists needs its parents to exist).
bool path_exists(hid_t file, const std::string& p) {
  require_absolute(p);
  if (p == "/") return true;
  std::size_t pos = 0;
  while (pos != std::string::npos) {
    pos = p.find('/', pos + 1);
    const std::string prefix = p.substr(0, pos);
    if (prefix.size() > 1 && prefix.back() != '/') {
      const htri_t e = H5Lexists(file, prefix.c_str(), H5P_DEFAULT);
      if (e <= 0) {
        H5Eclear2(H5E_DEFAULT);
        return false;
      }
    }
  }
  return true;
}

std::string parent_of(const std::string& p) {
  const auto slash = p.find_last_of('/');
  return slash == 0 ? "/" : p.substr(0, slash);
}

void make_groups(hid_t file, const std::string& group_path) {
  require_absolute(group_path);
  std::size_t pos = 0;
  while (pos != std::string::npos) {
    pos = group_path.find('/', pos + 1);
    const std::string prefix = group_path.substr(0, pos);
    if (prefix.size() <= 1 || prefix.back() == '/') continue;
    if (!path_exists(file, prefix)) {
      Handle g(checked(H5Gcreate2(file, prefix.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                       "cannot create group " + prefix));
      g.close("cannot write group " + prefix);
    }
  }
}

template <class T>
struct H5Types;
template <>
struct H5Types<double> {
  static hid_t memory() { return H5T_NATIVE_DOUBLE; }
  static hid_t file() { return H5T_IEEE_F64LE; }
};
template <>
struct H5Types<std::int64_t> {
  static hid_t memory() { return H5T_NATIVE_INT64; }
  static hid_t file() { return H5T_STD_I64LE; }
};
template <>
struct H5Types<std::uint64_t> {
  static hid_t memory() { return H5T_NATIVE_UINT64; }
  static hid_t file() { return H5T_STD_U64LE; }
};

template <class T>
void write_dataset_impl(hid_t file, const std::string& path, std::span<const T> data,
                        const std::vector<std::size_t>& shape_in, const H5WriteOptions& options) {
  require_absolute(path);
  std::vector<hsize_t> dims;
  if (shape_in.empty())
    dims.push_back(data.size());
  else
    dims.assign(shape_in.begin(), shape_in.end());
  hsize_t total = 1;
  for (hsize_t d : dims) total *= d;
  if (total != data.size())
    throw std::invalid_argument("hdf5: dataset " + path + ": shape holds " + std::to_string(total) +
                                " values but " + std::to_string(data.size()) + " were given");
  if (options.gzip_level < 0 || options.gzip_level > 9)
    throw std::invalid_argument("hdf5: gzip level must be in 0..9");
  make_groups(file, parent_of(path));
  if (path_exists(file, path))
    checked_status(H5Ldelete(file, path.c_str(), H5P_DEFAULT), "cannot replace " + path);

  Handle space(checked(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), "dataspace"));
  Handle dcpl(checked(H5Pcreate(H5P_DATASET_CREATE), "property list"));
  const bool chunked = (options.chunk_rows > 0 || options.gzip_level > 0) && total > 0;
  if (chunked) {
    std::vector<hsize_t> chunk = dims;
    const hsize_t row = total / dims[0];
    hsize_t rows =
        options.chunk_rows > 0 ? options.chunk_rows : std::max<hsize_t>(1, 65536 / std::max<hsize_t>(row, 1));
    chunk[0] = std::min(rows, dims[0]);
    checked_status(H5Pset_chunk(dcpl, static_cast<int>(chunk.size()), chunk.data()), "chunking of " + path);
    if (options.gzip_level > 0) {
      if (H5Zfilter_avail(H5Z_FILTER_DEFLATE) <= 0)
        throw std::runtime_error("hdf5: deflate filter not available");
      checked_status(H5Pset_shuffle(dcpl), "shuffle filter");
      checked_status(H5Pset_deflate(dcpl, static_cast<unsigned>(options.gzip_level)), "deflate filter");
    }
  }
  Handle dset(
      checked(H5Dcreate2(file, path.c_str(), H5Types<T>::file(), space, H5P_DEFAULT, dcpl, H5P_DEFAULT),
              "cannot create dataset " + path));
  static const T dummy{};
  checked_status(H5Dwrite(dset, H5Types<T>::memory(), H5S_ALL, H5S_ALL, H5P_DEFAULT,
                          data.empty() ? &dummy : data.data()),
                 "cannot write dataset " + path);
  dset.close("cannot write dataset " + path);
}

template <class T>
std::vector<T> read_dataset_impl(hid_t file, const std::string& path) {
  if (!path_exists(file, path)) throw std::runtime_error("hdf5: no dataset " + path);
  Handle dset(checked(H5Dopen2(file, path.c_str(), H5P_DEFAULT), "cannot open dataset " + path));
  Handle space(checked(H5Dget_space(dset), "dataspace of " + path));
  const hssize_t n = H5Sget_simple_extent_npoints(space);
  if (n < 0) fail("extent of " + path);
  std::vector<T> out(static_cast<std::size_t>(n));
  if (n > 0)
    checked_status(H5Dread(dset, H5Types<T>::memory(), H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()),
                   "cannot read dataset " + path);
  return out;
}

// Opens an object for attributes; with create_missing a missing path is created as a group.
hid_t open_object(hid_t file, const std::string& path, bool create_missing) {
  if (!path_exists(file, path)) {
    if (!create_missing) throw std::runtime_error("hdf5: no object " + path);
    make_groups(file, path);
  }
  return checked(H5Oopen(file, path.c_str(), H5P_DEFAULT), "cannot open " + path);
}

template <class T>
void write_scalar_attribute(hid_t file, const std::string& obj_path, const std::string& name, hid_t file_type,
                            hid_t mem_type, const T* value) {
  Handle obj(open_object(file, obj_path, true));
  if (H5Aexists(obj, name.c_str()) > 0)
    checked_status(H5Adelete(obj, name.c_str()), "cannot replace attribute");
  Handle space(checked(H5Screate(H5S_SCALAR), "scalar dataspace"));
  Handle attr(checked(H5Acreate2(obj, name.c_str(), file_type, space, H5P_DEFAULT, H5P_DEFAULT),
                      "cannot create attribute " + name + " on " + obj_path));
  checked_status(H5Awrite(attr, mem_type, value), "cannot write attribute " + name + " on " + obj_path);
  attr.close("cannot write attribute " + name + " on " + obj_path);
  obj.close("cannot write " + obj_path);
}

}  // namespace

// ---- H5File ----

namespace {

// The sec2 driver's file descriptor of an open file (-1 if it cannot be had).
int file_descriptor(hid_t file) {
  void* handle = nullptr;
  if (H5Fget_vfd_handle(file, H5P_DEFAULT, &handle) < 0 || handle == nullptr) {
    H5Eclear2(H5E_DEFAULT);
    return -1;
  }
  return *static_cast<int*>(handle);
}

// Points the file's descriptor at an anonymous in-memory copy of what it holds, so that whatever HDF5 still
// writes while it closes the file succeeds and goes nowhere. HDF5 1.10 cannot close a file whose writes fail:
// the failed H5Fclose leaves a freed file under a live identifier, and the next HDF5 call on it, or the
// library's exit handler, crashes (a segmentation fault after "cannot flush ... checkpoint.h5.tmp" on a full
// disk). The copy (the bytes written so far, in memory for the moment of the close) keeps what HDF5 may
// read back while it closes; without the memory for it the copy is left sparse (zeros), which the closes
// tried on a full tmpfs also survived. False when the descriptor cannot be replaced.
bool detach_from_disk(hid_t file) {
  const int fd = file_descriptor(file);
  if (fd < 0) return false;
  const int mem = ::memfd_create("spreadsim-discarded-h5", MFD_CLOEXEC);
  if (mem < 0) return false;
  // At most the file's size (a descriptor the test seam pointed at /dev/full reads zeros without end).
  struct stat st {};
  const off_t size = ::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) ? st.st_size : 0;
  char buf[1 << 16];
  bool copied = true;
  for (off_t offset = 0; offset < size && copied;) {
    const ssize_t n =
        ::pread(fd, buf, static_cast<std::size_t>(std::min<off_t>(sizeof buf, size - offset)), offset);
    copied = n > 0 && ::write(mem, buf, static_cast<std::size_t>(n)) == n;
    offset += n > 0 ? n : 0;
  }
  if (!copied) (void)::ftruncate(mem, size);
  const bool ok = ::dup2(mem, fd) >= 0;
  ::close(mem);
  return ok;
}

}  // namespace

H5File H5File::create(const std::string& path) {
  ErrorSilencer quiet;
  const std::string tmp = atomic_temporary_path(path);
  const ScopedFile context(tmp);
  Handle fapl(checked(H5Pcreate(H5P_FILE_ACCESS), "file access properties"));
  checked_status(H5Pset_fapl_sec2(fapl), "file driver");  // detach_from_disk needs its descriptor
  checked_status(H5Pset_fclose_degree(fapl, H5F_CLOSE_STRONG), "close degree");
  const hid_t id = H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
  if (id < 0) fail("cannot create the file");
  H5File f(path, id);
  // The test seam (runtime/io/write_faults.hpp): this file's writes fail as on a full disk.
  if (write_failure_injected(path)) {
    const int fd = file_descriptor(id);
    if (fd < 0 || !point_descriptor_at_full_device(fd)) throw std::logic_error("cannot inject into " + tmp);
  }
  return f;
}

H5File::H5File(H5File&& other) noexcept
    : path_(std::move(other.path_)),
      file_id_(std::exchange(other.file_id_, -1)),
      committed_(other.committed_),
      failed_(other.failed_) {}

H5File& H5File::operator=(H5File&& other) noexcept {
  if (this != &other) {
    close_and_discard();
    path_ = std::move(other.path_);
    file_id_ = std::exchange(other.file_id_, -1);
    committed_ = other.committed_;
    failed_ = other.failed_;
  }
  return *this;
}

H5File::~H5File() { close_and_discard(); }

void H5File::close_and_discard() noexcept {
  if (file_id_ < 0) return;
  {
    ErrorSilencer quiet;
    // Nothing of a discarded file need reach the disk, and its close must not fail (see detach_from_disk).
    detach_from_disk(file_id_);
    H5Fclose(file_id_);
    H5Eclear2(H5E_DEFAULT);
  }
  file_id_ = -1;
  std::error_code ec;
  std::filesystem::remove(temporary_path(), ec);
}

std::int64_t H5File::require_open() const {
  if (file_id_ < 0) {
    if (failed_)
      throw std::runtime_error("hdf5: " + temporary_path() + " was discarded after a failed write");
    throw std::logic_error("H5File " + path_ + ": " + (committed_ ? "already committed" : "not open"));
  }
  return file_id_;
}

template <class Body>
void H5File::guarded(Body&& body) {
  const hid_t id = require_open();
  const std::string tmp = temporary_path();
  const ScopedFile context(tmp);
  try {
    ErrorSilencer quiet;
    body(id);
  } catch (const std::logic_error&) {
    throw;  // a caller's bad argument (a relative path, a shape that does not fit), found before HDF5 writes
  } catch (...) {
    // The first failure ends the file: nothing more is written into it (HDF5 does not recover from a failed
    // write), it is closed and PATH.tmp removed; an existing PATH stays as it was.
    failed_ = true;
    close_and_discard();
    throw;
  }
}

void H5File::create_group(const std::string& group_path) {
  guarded([&](hid_t id) { make_groups(id, group_path); });
}

bool H5File::exists(const std::string& object_path) const {
  ErrorSilencer quiet;
  return path_exists(require_open(), object_path);
}

void H5File::write_dataset(const std::string& p, std::span<const double> data,
                           const std::vector<std::size_t>& shape, const H5WriteOptions& options) {
  guarded([&](hid_t id) { write_dataset_impl(id, p, data, shape, options); });
}
void H5File::write_dataset(const std::string& p, std::span<const std::int64_t> data,
                           const std::vector<std::size_t>& shape, const H5WriteOptions& options) {
  guarded([&](hid_t id) { write_dataset_impl(id, p, data, shape, options); });
}
void H5File::write_dataset(const std::string& p, std::span<const std::uint64_t> data,
                           const std::vector<std::size_t>& shape, const H5WriteOptions& options) {
  guarded([&](hid_t id) { write_dataset_impl(id, p, data, shape, options); });
}

void H5File::write_dataset_vec3(const std::string& p, std::span<const Vec3> data,
                                const H5WriteOptions& options) {
  // The Vec3s' memory is the N x 3 array HDF5 reads (no flat copy: a checkpoint's 240k pair springs were 6 MB
  // of its peak); the pointer goes only to H5Dwrite, which reads bytes.
  static_assert(sizeof(Vec3) == 3 * sizeof(double) && std::is_standard_layout_v<Vec3>);
  write_dataset(p, std::span<const double>(reinterpret_cast<const double*>(data.data()), 3 * data.size()),
                {data.size(), 3}, options);
}

void H5File::write_attribute_double(const std::string& obj, const std::string& name, double value) {
  guarded(
      [&](hid_t id) { write_scalar_attribute(id, obj, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &value); });
}

void H5File::write_attribute_int64(const std::string& obj, const std::string& name, std::int64_t value) {
  guarded([&](hid_t id) { write_scalar_attribute(id, obj, name, H5T_STD_I64LE, H5T_NATIVE_INT64, &value); });
}

void H5File::write_attribute_string(const std::string& obj, const std::string& name,
                                    const std::string& value) {
  guarded([&](hid_t id) {
    Handle type(checked(H5Tcopy(H5T_C_S1), "string type"));
    checked_status(H5Tset_size(type, H5T_VARIABLE), "string size");
    checked_status(H5Tset_cset(type, H5T_CSET_UTF8), "string charset");
    const char* c = value.c_str();
    write_scalar_attribute(id, obj, name, type.get(), type.get(), &c);
  });
}

void H5File::commit() {
  // Everything is written to the disk before the close, so that the close itself has nothing left to write
  // (a close that fails cannot be recovered from: detach_from_disk).
  guarded([&](hid_t id) { checked_status(H5Fflush(id, H5F_SCOPE_GLOBAL), "cannot flush"); });
  pause_before_commit(path_);  // a test seam (write_faults.hpp); nothing without SPREADSIM_PAUSE_WRITES
  const std::string tmp = temporary_path();
  {
    ErrorSilencer quiet;
    const ScopedFile context(tmp);
    const hid_t id = std::exchange(file_id_, -1);
    if (H5Fclose(id) < 0) {
      failed_ = true;
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      fail("cannot close");
    }
  }
  commit_file_atomic(tmp, path_);
  committed_ = true;
}

// ---- H5Reader ----

H5Reader::H5Reader(const std::string& path) : path_(path) {
  ErrorSilencer quiet;
  Handle fapl(checked(H5Pcreate(H5P_FILE_ACCESS), "file access properties"));
  checked_status(H5Pset_fclose_degree(fapl, H5F_CLOSE_STRONG), "close degree");
  file_id_ = H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl);
  if (file_id_ < 0) fail("cannot open " + path);
}

H5Reader::H5Reader(H5Reader&& other) noexcept
    : path_(std::move(other.path_)), file_id_(std::exchange(other.file_id_, -1)) {}

H5Reader& H5Reader::operator=(H5Reader&& other) noexcept {
  if (this != &other) {
    if (file_id_ >= 0) H5Fclose(file_id_);
    path_ = std::move(other.path_);
    file_id_ = std::exchange(other.file_id_, -1);
  }
  return *this;
}

H5Reader::~H5Reader() {
  if (file_id_ >= 0) {
    ErrorSilencer quiet;
    H5Fclose(file_id_);
  }
}

bool H5Reader::exists(const std::string& p) const {
  ErrorSilencer quiet;
  return path_exists(file_id_, p);
}

bool H5Reader::is_group(const std::string& p) const {
  ErrorSilencer quiet;
  if (!path_exists(file_id_, p)) return false;
  H5O_info_t info;
  checked_status(H5Oget_info_by_name(file_id_, p.c_str(), &info, H5P_DEFAULT), "info of " + p);
  return info.type == H5O_TYPE_GROUP;
}

std::vector<std::string> H5Reader::list_group(const std::string& p) const {
  ErrorSilencer quiet;
  if (!path_exists(file_id_, p)) throw std::runtime_error("hdf5: no group " + p + " in " + path_);
  Handle g(checked(H5Gopen2(file_id_, p.c_str(), H5P_DEFAULT), "cannot open group " + p));
  H5G_info_t info;
  checked_status(H5Gget_info(g, &info), "group info of " + p);
  std::vector<std::string> names;
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    const ssize_t len = H5Lget_name_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
    if (len < 0) fail("member names of " + p);
    std::string name(static_cast<std::size_t>(len) + 1, '\0');
    H5Lget_name_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, i, name.data(), name.size(), H5P_DEFAULT);
    name.resize(static_cast<std::size_t>(len));
    names.push_back(std::move(name));
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::vector<std::size_t> H5Reader::dataset_shape(const std::string& p) const {
  ErrorSilencer quiet;
  if (!path_exists(file_id_, p)) throw std::runtime_error("hdf5: no dataset " + p + " in " + path_);
  Handle dset(checked(H5Dopen2(file_id_, p.c_str(), H5P_DEFAULT), "cannot open dataset " + p));
  Handle space(checked(H5Dget_space(dset), "dataspace of " + p));
  const int rank = H5Sget_simple_extent_ndims(space);
  if (rank < 0) fail("rank of " + p);
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  return {dims.begin(), dims.end()};
}

std::vector<double> H5Reader::read_dataset_double(const std::string& p) const {
  ErrorSilencer quiet;
  return read_dataset_impl<double>(file_id_, p);
}
std::vector<std::int64_t> H5Reader::read_dataset_int64(const std::string& p) const {
  ErrorSilencer quiet;
  return read_dataset_impl<std::int64_t>(file_id_, p);
}
std::vector<std::uint64_t> H5Reader::read_dataset_uint64(const std::string& p) const {
  ErrorSilencer quiet;
  return read_dataset_impl<std::uint64_t>(file_id_, p);
}
std::vector<Vec3> H5Reader::read_dataset_vec3(const std::string& p) const {
  const std::vector<double> flat = read_dataset_double(p);
  if (flat.size() % 3 != 0) throw std::runtime_error("hdf5: dataset " + p + ": not an N x 3 array");
  std::vector<Vec3> out(flat.size() / 3);
  for (std::size_t k = 0; k < out.size(); ++k) out[k] = {flat[3 * k], flat[3 * k + 1], flat[3 * k + 2]};
  return out;
}

bool H5Reader::has_attribute(const std::string& obj, const std::string& name) const {
  ErrorSilencer quiet;
  if (!path_exists(file_id_, obj)) return false;
  const htri_t e = H5Aexists_by_name(file_id_, obj.c_str(), name.c_str(), H5P_DEFAULT);
  return e > 0;
}

namespace {
hid_t open_attribute(hid_t file, const std::string& obj, const std::string& name) {
  if (!path_exists(file, obj)) throw std::runtime_error("hdf5: no object " + obj);
  if (H5Aexists_by_name(file, obj.c_str(), name.c_str(), H5P_DEFAULT) <= 0)
    throw std::runtime_error("hdf5: no attribute " + name + " on " + obj);
  return checked(H5Aopen_by_name(file, obj.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT),
                 "cannot open attribute " + name + " on " + obj);
}
}  // namespace

double H5Reader::read_attribute_double(const std::string& obj, const std::string& name) const {
  ErrorSilencer quiet;
  Handle attr(open_attribute(file_id_, obj, name));
  double v = 0.0;
  checked_status(H5Aread(attr, H5T_NATIVE_DOUBLE, &v), "cannot read attribute " + name);
  return v;
}

std::int64_t H5Reader::read_attribute_int64(const std::string& obj, const std::string& name) const {
  ErrorSilencer quiet;
  Handle attr(open_attribute(file_id_, obj, name));
  std::int64_t v = 0;
  checked_status(H5Aread(attr, H5T_NATIVE_INT64, &v), "cannot read attribute " + name);
  return v;
}

std::string H5Reader::read_attribute_string(const std::string& obj, const std::string& name) const {
  ErrorSilencer quiet;
  Handle attr(open_attribute(file_id_, obj, name));
  Handle type(checked(H5Aget_type(attr), "attribute type"));
  if (H5Tget_class(type) != H5T_STRING)
    throw std::runtime_error("hdf5: attribute " + name + " is not a string");
  if (H5Tis_variable_str(type) > 0) {
    Handle mem(checked(H5Tcopy(H5T_C_S1), "string type"));
    H5Tset_size(mem, H5T_VARIABLE);
    H5Tset_cset(mem, H5Tget_cset(type));
    char* c = nullptr;
    checked_status(H5Aread(attr, mem, &c), "cannot read attribute " + name);
    std::string out = c ? c : "";
    H5free_memory(c);
    return out;
  }
  const std::size_t size = H5Tget_size(type);
  Handle mem(checked(H5Tcopy(H5T_C_S1), "string type"));
  H5Tset_size(mem, size);
  std::string out(size, '\0');
  checked_status(H5Aread(attr, mem, out.data()), "cannot read attribute " + name);
  out.resize(std::strlen(out.c_str()));
  return out;
}

std::vector<double> read_dataset_double(const std::string& file_path, const std::string& dataset_path) {
  return H5Reader(file_path).read_dataset_double(dataset_path);
}
std::vector<std::int64_t> read_dataset_int64(const std::string& file_path, const std::string& dataset_path) {
  return H5Reader(file_path).read_dataset_int64(dataset_path);
}
std::vector<std::uint64_t> read_dataset_uint64(const std::string& file_path,
                                               const std::string& dataset_path) {
  return H5Reader(file_path).read_dataset_uint64(dataset_path);
}

}  // namespace spreadsim
