// runtime/engine/kept_buffers.hpp: growth by an eighth (not doubling), no reallocation within the capacity.
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "runtime/engine/kept_buffers.hpp"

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
