// Helpers of the slurm tier: a temporary directory per test, result files compared. Shell quoting, files, the
// spreadsim binary and running a shell command line with its output come from tests/support/process.hpp.
#pragma once
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "../support/process.hpp"
#include "runtime/io/h5file.hpp"

namespace spreadsim::slurm_test {

namespace fs = std::filesystem;

using spreadsim::testing::lines_of;
using spreadsim::testing::quote;
using spreadsim::testing::Result;
using spreadsim::testing::sh;
using spreadsim::testing::slurp;
using spreadsim::testing::spit;

inline std::string source_path(const std::string& rel) {
  return std::string(SPREADSIM_SOURCE_DIR) + "/" + rel;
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

// A fresh directory per test, removed afterwards.
class TempDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    bin_ = spreadsim::testing::spreadsim_binary();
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
