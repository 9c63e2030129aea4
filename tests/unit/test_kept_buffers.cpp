// runtime/engine/kept_buffers.hpp: growth by an eighth (not doubling), no reallocation within the capacity;
// runtime/engine/memory_policy.hpp.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "runtime/engine/kept_buffers.hpp"
#include "runtime/engine/memory_policy.hpp"

namespace spreadsim {
namespace {

TEST(KeptBuffers, GrowByAnEighthAndKeepTheirStorageWhenShrinking) {
  std::vector<std::uint32_t> v;
  resize_kept(v, 800);
  EXPECT_EQ(v.size(), 800u);
  EXPECT_EQ(v.capacity(), 900u);  // 800 + 800 / 8
  const std::uint32_t* storage = v.data();
  resize_kept(v, 900);  // within the capacity: no new storage
  EXPECT_EQ(v.data(), storage);
  resize_kept(v, 100);
  EXPECT_EQ(v.data(), storage);
  EXPECT_EQ(v.capacity(), 900u);
  resize_kept(v, 1000);  // beyond it: 1000 + 125, not std::vector's 2 x 900
  EXPECT_EQ(v.size(), 1000u);
  EXPECT_EQ(v.capacity(), 1125u);
}

TEST(KeptBuffers, AssignFillsEveryElement) {
  std::vector<double> v(10, 1.0);
  assign_kept(v, 4, 2.5);
  ASSERT_EQ(v.size(), 4u);
  for (double x : v) EXPECT_EQ(x, 2.5);
  assign_kept(v, 40, -1.0);  // grown
  ASSERT_EQ(v.size(), 40u);
  EXPECT_EQ(v.capacity(), 45u);
  for (double x : v) EXPECT_EQ(x, -1.0);
}

}  // namespace
}  // namespace spreadsim

// runtime/engine/memory_policy.hpp: the threshold is set unless the environment sets one, and then a large
// block that is freed leaves the resident set (glibc's own malloc; the sanitizers replace it).
#if defined(__GLIBC__) && !defined(__SANITIZE_ADDRESS__)
namespace spreadsim {
namespace {

std::size_t resident_bytes() {
  std::ifstream statm("/proc/self/statm");
  std::size_t pages = 0, resident = 0;
  statm >> pages >> resident;
  return resident * static_cast<std::size_t>(::sysconf(_SC_PAGESIZE));
}

// Written, and seen to escape, so the allocation is neither elided nor left unbacked.
std::uint8_t* touched(std::uint8_t* p, std::size_t n) {
  std::memset(p, 1, n);
  asm volatile("" : : "r"(p) : "memory");
  return p;
}

TEST(MemoryPolicy, FixedMmapThresholdUnlessTheEnvironmentSetsOne) {
  ::setenv("MALLOC_MMAP_THRESHOLD_", "65536", 1);
  EXPECT_FALSE(use_fixed_mmap_threshold());
  ::unsetenv("MALLOC_MMAP_THRESHOLD_");
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  const std::string saved = tunables != nullptr ? tunables : "";
  ::setenv("GLIBC_TUNABLES", "glibc.malloc.mmap_threshold=65536", 1);
  EXPECT_FALSE(use_fixed_mmap_threshold());
  if (tunables != nullptr)
    ::setenv("GLIBC_TUNABLES", saved.c_str(), 1);
  else
    ::unsetenv("GLIBC_TUNABLES");
  ASSERT_TRUE(use_fixed_mmap_threshold());
  // glibc's dynamic threshold would rise to 16 MiB when this block is freed, and the 8 MiB block after it
  // would come from the heap and stay resident when freed; with the fixed threshold its pages go back.
  delete[] touched(new std::uint8_t[16u << 20], 16u << 20);
  constexpr std::size_t kBytes = 8u << 20;
  std::uint8_t* block = touched(new std::uint8_t[kBytes], kBytes);
  const std::size_t with_block = resident_bytes();
  delete[] block;
  EXPECT_LT(resident_bytes() + kBytes / 2, with_block);
}
}  // namespace
}  // namespace spreadsim
#endif
