// The device primitives: scan, stable radix sort and reductions, checked against serial references and
// for independence of the thread count.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <numeric>
#include <random>
#include <string>

#include "runtime/engine/device.hpp"
#include "runtime/errors.hpp"

using namespace spreadsim;

TEST(Device, ExclusiveScanMatchesSerial) {
  for (int threads : {1, 2, 3}) {
    Device dev(threads);
    std::vector<std::uint32_t> in(100003);
    std::mt19937 rng(7);
    for (auto& v : in) v = rng() % 17;
    std::vector<std::uint32_t> out(in.size());
    const auto total = dev.exclusive_scan(in, out);
    std::uint64_t s = 0;
    for (std::size_t i = 0; i < in.size(); ++i) {
      ASSERT_EQ(out[i], s) << i;
      s += in[i];
    }
    EXPECT_EQ(total, s);
  }
}

TEST(Device, RadixSortIsStableAndSorted) {
  for (int threads : {1, 2, 4}) {
    Device dev(threads);
    const std::size_t n = 200001;
    std::vector<std::uint64_t> keys(n);
    std::vector<std::uint32_t> vals(n);
    std::mt19937_64 rng(11);
    for (std::size_t i = 0; i < n; ++i) {
      keys[i] = rng() % 5000;  // many equal keys: stability matters
      vals[i] = static_cast<std::uint32_t>(i);
    }
    std::vector<std::pair<std::uint64_t, std::uint32_t>> ref(n);
    for (std::size_t i = 0; i < n; ++i) ref[i] = {keys[i], vals[i]};
    std::stable_sort(ref.begin(), ref.end(), [](auto a, auto b) { return a.first < b.first; });
    dev.sort_pairs(keys, vals, 13);
    for (std::size_t i = 0; i < n; ++i) {
      ASSERT_EQ(keys[i], ref[i].first);
      ASSERT_EQ(vals[i], ref[i].second);
    }
  }
}

TEST(Device, FullWidthKeysSort) {
  Device dev(2);
  std::vector<std::uint64_t> keys{~0ull, 0, 1ull << 63, 42, 1ull << 40};
  std::vector<std::uint32_t> vals{0, 1, 2, 3, 4};
  dev.sort_pairs(keys, vals);
  EXPECT_TRUE(std::is_sorted(keys.begin(), keys.end()));
  EXPECT_EQ(vals, (std::vector<std::uint32_t>{1, 3, 4, 2, 0}));
}

TEST(Device, ReductionIsBitwiseIndependentOfThreads) {
  std::vector<double> v(1'000'003);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (auto& x : v) x = u(rng) * std::pow(10.0, static_cast<int>(rng() % 12));
  double first = 0.0;
  for (int threads : {1, 2, 3, 4}) {
    Device dev(threads);
    const double s = dev.reduce(
        "sum", v.size(), 0.0, [&](std::size_t i) { return v[i]; }, [](double a, double b) { return a + b; });
    if (threads == 1) first = s;
    EXPECT_EQ(std::memcmp(&s, &first, sizeof s), 0) << threads;
  }
}

TEST(Device, LaunchVisitsEveryIndexOnce) {
  Device dev(3);
  std::vector<int> hits(12345, 0);
  dev.launch(
      "visit", hits.size(), [&](std::size_t i) { hits[i] += 1; }, 7);
  EXPECT_TRUE(std::all_of(hits.begin(), hits.end(), [](int h) { return h == 1; }));
  EXPECT_THROW(Device(100000), InputError);
}

// Launches keep their labels: time and count per label, also for the serial path (one thread, small n), the
// reductions and the scan's own labels; equal texts at different addresses are one label.
TEST(Device, KernelTimesKeepTheirLabels) {
  for (int threads : {1, 2}) {
    spreadsim::Device dev(threads);
    std::vector<double> v(10000, 1.0);
    for (int k = 0; k < 3; ++k) dev.launch("test.scale", v.size(), [&](std::size_t i) { v[i] *= 2.0; });
    dev.launch("test.small", 5, [&](std::size_t i) { v[i] += 1.0; });
    const std::string same_text = "test.scale";
    dev.launch(same_text.c_str(), v.size(), [&](std::size_t i) { v[i] *= 0.5; });
    (void)dev.reduce(
        "test.sum", v.size(), 0.0, [&](std::size_t i) { return v[i]; },
        [](double a, double b) { return a + b; });
    std::vector<std::uint32_t> in(100, 1), out(100);
    dev.exclusive_scan(in, out);
    dev.account("test.host", 0.25);
    const auto t = dev.kernel_times();
    auto find = [&](const char* label) -> const spreadsim::KernelTime* {
      for (const auto& k : t)
        if (k.label == label) return &k;
      return nullptr;
    };
    ASSERT_NE(find("test.scale"), nullptr);
    EXPECT_EQ(find("test.scale")->launches, 4u);
    EXPECT_GE(find("test.scale")->seconds, 0.0);
    ASSERT_NE(find("test.small"), nullptr);
    EXPECT_EQ(find("test.small")->launches, 1u);
    ASSERT_NE(find("test.sum"), nullptr);
    ASSERT_NE(find("scan.sum"), nullptr);
    ASSERT_NE(find("scan.fill"), nullptr);
    ASSERT_NE(find("test.host"), nullptr);
    EXPECT_DOUBLE_EQ(find("test.host")->seconds, 0.25);
    EXPECT_EQ(t.front().label, "test.scale");  // in the order first seen
    dev.reset_kernel_times();
    EXPECT_TRUE(dev.kernel_times().empty());
  }
}
