#include "runtime/engine/device.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstring>
#include <deque>
#include <mutex>
#include <stdexcept>

#include "runtime/engine/kept_buffers.hpp"
#include "runtime/errors.hpp"

namespace spreadsim {

struct Device::Impl {
  explicit Impl(int threads) : arena(threads) {}
  tbb::task_arena arena;
  // Per-label wall time. Labels are string literals: the lookup compares pointers first (one hit in the
  // common case), then the text (the same literal may have several addresses across translation units).
  struct Slot {
    const char* label;
    double seconds;
    std::uint64_t launches;
  };
  std::vector<Slot> slots;
  // The text of labels read back from a checkpoint (a deque: their addresses stay put).
  std::deque<std::string> restored_labels;
  std::size_t last = 0;
  std::mutex mutex;                      // launches come from one host thread; the lock only guards misuse
  std::vector<std::uint64_t> sort_keys;  // sort_pairs' buffers
  std::vector<std::uint32_t> sort_values;
  std::vector<std::array<std::uint32_t, 256>> sort_hist;
  void account(const char* label, double s) {
    std::lock_guard<std::mutex> lock(mutex);
    if (last < slots.size() && slots[last].label == label) {
      slots[last].seconds += s;
      ++slots[last].launches;
      return;
    }
    for (std::size_t k = 0; k < slots.size(); ++k)
      if (slots[k].label == label || std::strcmp(slots[k].label, label) == 0) {
        slots[k].seconds += s;
        ++slots[k].launches;
        last = k;
        return;
      }
    slots.push_back({label, s, 1});
    last = slots.size() - 1;
  }
};

Device::Device(int threads) {
  if (threads <= 0) threads = tbb::this_task_arena::max_concurrency();
  if (threads > 4096)
    throw InputError("Device: thread count " + std::to_string(threads) + " out of range [1, 4096]");
  threads_ = threads;
  impl_ = std::make_unique<Impl>(threads);
}

Device::~Device() = default;

void Device::launch_blocks_impl(const char* label, std::size_t n, std::size_t grain, BlockFn fn) {
  if (n == 0) return;
  const auto t0 = std::chrono::steady_clock::now();
  if (threads_ == 1 || n <= grain) {
    fn(0, n);
  } else {
    impl_->arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, std::max<std::size_t>(grain, 1)),
                        [&](const tbb::blocked_range<std::size_t>& r) { fn(r.begin(), r.end()); });
    });
  }
  impl_->account(label ? label : "(unlabelled)",
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
}

std::vector<KernelTime> Device::kernel_times() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  std::vector<KernelTime> out;
  out.reserve(impl_->slots.size());
  for (const auto& s : impl_->slots) out.push_back({s.label, s.seconds, s.launches});
  return out;
}

void Device::account(const char* label, double seconds) { impl_->account(label, seconds); }

void Device::reset_kernel_times() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->slots.clear();
  impl_->last = 0;
}

void Device::restore_kernel_times(const std::vector<KernelTime>& times) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->slots.clear();
  impl_->last = 0;
  for (const KernelTime& t : times) {
    impl_->restored_labels.push_back(t.label);
    impl_->slots.push_back({impl_->restored_labels.back().c_str(), t.seconds, t.launches});
  }
}

std::uint64_t Device::exclusive_scan(std::span<const std::uint32_t> in, std::span<std::uint32_t> out) {
  const std::size_t n = in.size();
  if (out.size() != n) throw std::logic_error("exclusive_scan: output size differs from input size");
  constexpr std::size_t kChunk = 1 << 14;
  const std::size_t chunks = (n + kChunk - 1) / kChunk;
  std::vector<std::uint64_t> sums(chunks + 1, 0);
  launch(
      "scan.sum", chunks,
      [&](std::size_t c) {
        std::uint64_t s = 0;
        for (std::size_t i = c * kChunk, e = std::min(n, (c + 1) * kChunk); i < e; ++i) s += in[i];
        sums[c + 1] = s;
      },
      1);
  for (std::size_t c = 0; c < chunks; ++c) sums[c + 1] += sums[c];
  if (sums[chunks] > UINT32_MAX) throw std::overflow_error("exclusive_scan: total exceeds 32 bits");
  launch(
      "scan.fill", chunks,
      [&](std::size_t c) {
        std::uint64_t s = sums[c];
        for (std::size_t i = c * kChunk, e = std::min(n, (c + 1) * kChunk); i < e; ++i) {
          const std::uint32_t v = in[i];
          out[i] = static_cast<std::uint32_t>(s);
          s += v;
        }
      },
      1);
  return sums[chunks];
}

// LSD radix sort, 8 bits a pass. Each pass is stable, so the result is the unique stable order whatever
// the chunking; passes whose digit is the same for every key are skipped.
void Device::sort_pairs(std::span<std::uint64_t> keys, std::span<std::uint32_t> values, int key_bits) {
  const std::size_t n = keys.size();
  if (values.size() != n) throw std::logic_error("sort_pairs: keys and values differ in length");
  if (n < 2) return;
  constexpr int kRadix = 256;
  constexpr std::size_t kChunk = 1 << 15;
  const std::size_t chunks = (n + kChunk - 1) / kChunk;
  // Kept buffers (no allocation per sort once they have grown).
  std::vector<std::uint64_t>& keys_tmp = impl_->sort_keys;
  std::vector<std::uint32_t>& values_tmp = impl_->sort_values;
  std::vector<std::array<std::uint32_t, kRadix>>& hist = impl_->sort_hist;
  if (keys_tmp.size() < n) resize_kept(keys_tmp, n);
  if (values_tmp.size() < n) resize_kept(values_tmp, n);
  if (hist.size() < chunks) hist.resize(chunks);
  std::uint64_t* ks = keys.data();
  std::uint32_t* vs = values.data();
  std::uint64_t* kd = keys_tmp.data();
  std::uint32_t* vd = values_tmp.data();
  for (int shift = 0; shift < key_bits; shift += 8) {
    launch(
        "sort.histogram", chunks,
        [&](std::size_t c) {
          auto& h = hist[c];
          h.fill(0);
          for (std::size_t i = c * kChunk, e = std::min(n, (c + 1) * kChunk); i < e; ++i)
            ++h[(ks[i] >> shift) & 0xff];
        },
        1);
    std::array<std::uint64_t, kRadix> total{};
    for (std::size_t c = 0; c < chunks; ++c)
      for (int d = 0; d < kRadix; ++d) total[d] += hist[c][d];
    if (std::count(total.begin(), total.end(), std::uint64_t{0}) == kRadix - 1) continue;  // one digit only
    std::uint64_t base = 0;
    for (int d = 0; d < kRadix; ++d) {
      std::uint64_t off = base;
      for (std::size_t c = 0; c < chunks; ++c) {
        const std::uint32_t count = hist[c][d];
        hist[c][d] = static_cast<std::uint32_t>(off);
        off += count;
      }
      base += total[d];
    }
    launch(
        "sort.scatter", chunks,
        [&](std::size_t c) {
          auto off = hist[c];
          for (std::size_t i = c * kChunk, e = std::min(n, (c + 1) * kChunk); i < e; ++i) {
            const std::uint32_t dst = off[(ks[i] >> shift) & 0xff]++;
            kd[dst] = ks[i];
            vd[dst] = vs[i];
          }
        },
        1);
    std::swap(ks, kd);
    std::swap(vs, vd);
  }
  if (ks != keys.data()) {
    std::copy(ks, ks + n, keys.data());
    std::copy(vs, vs + n, values.data());
  }
}

}  // namespace spreadsim
