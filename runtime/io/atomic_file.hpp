// Replacing a file atomically: the new contents go to a temporary file beside PATH, which is fsynced and
// renamed to PATH (and PATH's directory fsynced, best effort), so readers see either the old file or the
// complete new one, never a half-written PATH (also if the process is killed). The one way for every such
// write: text files (write_file_atomic), files shared by concurrent writers (write_file_atomic_shared) and
// HDF5 files, which HDF5 writes to the temporary path itself (H5File: commit_file_atomic).
#pragma once
#include <string>
#include <string_view>

namespace spreadsim {

// The temporary file of PATH: PATH.tmp, or PATH.tmp.<pid> when several processes may replace PATH at once.
std::string atomic_temporary_path(const std::string& path, bool per_process = false);

// Makes the completely written file TMP the new PATH: fsync TMP, rename it to PATH, fsync the directory.
// Throws std::runtime_error (with errno's text) and removes TMP on failure.
void commit_file_atomic(const std::string& tmp, const std::string& path);

// Writes CONTENTS to PATH.tmp and commits it. Throws std::runtime_error (with errno's text) if the file
// cannot be written or renamed; PATH.tmp is removed then.
void write_file_atomic(const std::string& path, std::string_view contents);

// The same through PATH.tmp.<pid>, so concurrent writers of one PATH (job-array cases finishing at the same
// moment, all writing sweep.csv) do not trample each other's temporary file: the last rename wins, each of a
// complete file.
void write_file_atomic_shared(const std::string& path, std::string_view contents);

// A file that lines are appended to (the status file's JSON lines, a job table): each append() is one
// write(2) of O_APPEND, so the lines of concurrent writers do not interleave within a line. Throws
// std::runtime_error naming PATH and errno's text when it cannot be opened or written (a full disk): a
// failed append may leave part of its text, never a gap before it.
class AppendFile {
 public:
  explicit AppendFile(std::string path);
  ~AppendFile();
  AppendFile(const AppendFile&) = delete;
  AppendFile& operator=(const AppendFile&) = delete;
  const std::string& path() const { return path_; }
  void append(std::string_view text);

 private:
  std::string path_;
  int fd_ = -1;
};

}  // namespace spreadsim
