// Writing a small text file atomically: PATH.tmp is written, fsynced and renamed to PATH, so readers see either
// the old file or the complete new one, never a half-written PATH (also if the process is killed).
#pragma once
#include <string>
#include <string_view>

namespace spreadsim {

// Throws std::runtime_error (with errno's text) if the file cannot be written or renamed; PATH.tmp is removed then.
void write_file_atomic(const std::string& path, std::string_view contents);

}  // namespace spreadsim
