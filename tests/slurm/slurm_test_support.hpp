// Helpers of the slurm tier: the built spreadsim binary, shell quoting, files, a temporary directory per
// test, and running a shell command line with its output.
#pragma once
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "runtime/io/h5file.hpp"

namespace spreadsim::slurm_test {

namespace fs = std::filesystem;

inline std::string quote(const std::string& s) {  // for sh
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

inline std::string binary() {
  if (const char* env = std::getenv("SPREADSIM_BIN"); env != nullptr && *env != '\0') return env;
  return (fs::read_symlink("/proc/self/exe").parent_path() / "spreadsim").string();
}

inline std::string source_path(const std::string& rel) {
  return std::string(SPREADSIM_SOURCE_DIR) + "/" + rel;
}

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline void spit(const fs::path& p, const std::string& text) {
  std::ofstream out(p);
  out << text;
}

inline std::vector<std::string> lines_of(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) out.push_back(line);
  return out;
}

inline bool contains(const std::string& hay, const std::string& needle) {
  return hay.find(needle) != std::string::npos;
}

// /particles/final of two result files, bitwise (doubles compared as stored).
inline void expect_same_final(const std::string& a, const std::string& b) {
  for (const char* f : {"position", "velocity", "angular_velocity", "force", "torque", "radius", "inv_mass"})
    EXPECT_EQ(read_dataset_double(a, std::string("/particles/final/") + f),
              read_dataset_double(b, std::string("/particles/final/") + f))
        << f << ": " << a << " vs " << b;
  for (const char* f : {"id", "material"})
    EXPECT_EQ(read_dataset_int64(a, std::string("/particles/final/") + f),
              read_dataset_int64(b, std::string("/particles/final/") + f))
        << f << ": " << a << " vs " << b;
}

struct Result {
  int code = -1;
  std::string output;  // stdout and stderr
};

// Runs a shell command line; its stdout and stderr.
inline Result sh(const std::string& cmd) {
  Result r;
  FILE* p = ::popen(("(" + cmd + ") 2>&1").c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) r.output.append(buf, n);
  const int st = ::pclose(p);
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

// A fresh directory per test, removed afterwards.
class TempDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    bin_ = binary();
    ASSERT_TRUE(fs::exists(bin_)) << "spreadsim binary not found at " << bin_
                                  << " (build the `spreadsim` target or set SPREADSIM_BIN)";
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    tmp_ = fs::temp_directory_path() / ("spreadsim_slurm_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(tmp_);
    fs::create_directories(tmp_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(tmp_, ec);
  }
  fs::path path(const std::string& rel) const { return tmp_ / rel; }

  std::string bin_;
  fs::path tmp_;
};

}  // namespace spreadsim::slurm_test
