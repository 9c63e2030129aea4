#include "runtime/io/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "runtime/io/write_faults.hpp"

namespace spreadsim {
namespace {

// Removes TMP and throws "WHAT: errno's text" (errno read first: the removal may change it).
[[noreturn]] void fail(const std::string& tmp, const std::string& what) {
  const std::string err = std::strerror(errno);
  std::error_code ec;
  std::filesystem::remove(tmp, ec);
  throw std::runtime_error(what + ": " + err);
}

// Renames TMP to PATH and persists the rename itself (the directory's fsync, best effort).
void rename_into_place(const std::string& tmp, const std::string& path) {
  if (std::rename(tmp.c_str(), path.c_str()) != 0) fail(tmp, "cannot rename " + tmp + " to " + path);
  const auto dir = std::filesystem::path(path).parent_path();
  const int dfd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

void write_and_commit(const std::string& tmp, const std::string& path, std::string_view contents) {
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) fail(tmp, "cannot create " + tmp);
  if (write_failure_injected(path)) point_descriptor_at_full_device(fd);
  std::size_t written = 0;
  while (written < contents.size()) {
    const ssize_t n = ::write(fd, contents.data() + written, contents.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      errno = err;
      fail(tmp, "cannot write " + tmp);
    }
    written += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) {
    const int err = errno;
    ::close(fd);
    errno = err;
    fail(tmp, "cannot fsync " + tmp);
  }
  if (::close(fd) != 0) fail(tmp, "cannot close " + tmp);
  pause_before_commit(path);  // a test seam (write_faults.hpp); nothing without SPREADSIM_PAUSE_WRITES
  rename_into_place(tmp, path);
}

}  // namespace

AppendFile::AppendFile(std::string path) : path_(std::move(path)) {
  fd_ = ::open(path_.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw std::runtime_error("cannot open " + path_ + " for appending: " + std::strerror(errno));
}

AppendFile::~AppendFile() {
  if (fd_ >= 0) ::close(fd_);
}

void AppendFile::append(std::string_view text) {
  if (fd_ < 0) throw std::logic_error("AppendFile " + path_ + ": not open");
  if (write_failure_injected(path_)) point_descriptor_at_full_device(fd_);
  std::size_t written = 0;
  while (written < text.size()) {
    const ssize_t n = ::write(fd_, text.data() + written, text.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error("cannot write " + path_ + ": " + std::strerror(errno));
    }
    written += static_cast<std::size_t>(n);
  }
}

std::string atomic_temporary_path(const std::string& path, bool per_process) {
  return per_process ? path + ".tmp." + std::to_string(::getpid()) : path + ".tmp";
}

void commit_file_atomic(const std::string& tmp, const std::string& path) {
  const int fd = ::open(tmp.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) fail(tmp, "cannot open " + tmp + " for fsync");
  if (::fsync(fd) != 0) {
    const int err = errno;
    ::close(fd);
    errno = err;
    fail(tmp, "cannot fsync " + tmp);
  }
  ::close(fd);
  rename_into_place(tmp, path);
}

void write_file_atomic(const std::string& path, std::string_view contents) {
  write_and_commit(atomic_temporary_path(path), path, contents);
}

void write_file_atomic_shared(const std::string& path, std::string_view contents) {
  write_and_commit(atomic_temporary_path(path, true), path, contents);
}

}  // namespace spreadsim
