// The device: a GPU-style execution model on CPU threads. Every parallel loop of the engine goes through
// here (one door to threads); the implementation (oneTBB, a task_arena) lives in device.cpp, so nothing
// outside runtime/ sees TBB. All primitives are deterministic: results never depend on the thread count.
#pragma once
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace spreadsim {

// Wall time of the launches that carried one label (launch, launch_blocks, reduce, and the scan and sort
// primitives' own labels), accumulated since the device was made or reset_kernel_times().
struct KernelTime {
  std::string label;
  double seconds = 0.0;
  std::uint64_t launches = 0;
};

// A non-owning reference to a callable taking (begin, end): one indirect call per block, not per index.
class BlockFn {
 public:
  template <class F>
  BlockFn(F& f)
      : obj_(&f), call_([](void* o, std::size_t b, std::size_t e) { (*static_cast<F*>(o))(b, e); }) {}
  void operator()(std::size_t b, std::size_t e) const { call_(obj_, b, e); }

 private:
  void* obj_;
  void (*call_)(void*, std::size_t, std::size_t);
};

class Device {
 public:
  // threads <= 0: all cores of the machine.
  explicit Device(int threads = 0);
  ~Device();
  Device(const Device&) = delete;
  Device& operator=(const Device&) = delete;

  int threads() const { return threads_; }

  // kernel(i) for i in [0, n). `label` names the parallel region for profiling.
  template <class F>
  void launch(const char* label, std::size_t n, F&& kernel, std::size_t grain = 256) {
    auto body = [&](std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) kernel(i);
    };
    launch_blocks_impl(label, n, grain, BlockFn(body));
  }
  // kernel(begin, end) over blocks of [0, n).
  template <class F>
  void launch_blocks(const char* label, std::size_t n, F&& kernel, std::size_t grain = 256) {
    launch_blocks_impl(label, n, grain, BlockFn(kernel));
  }

  // Deterministic reduction: map(i) combined over fixed-size chunks in index order, then the chunk results
  // in chunk order. The association never depends on the thread count, so floating-point sums are bitwise
  // reproducible.
  // `chunk` changes the association: keep the default for floating-point sums (their bits depend on it); an
  // exact combine (max, min, integer sums) may take finer chunks for balance.
  template <class T, class Map, class Combine>
  T reduce(const char* label, std::size_t n, T identity, Map&& map, Combine&& combine,
           std::size_t chunk = kReduceChunk) {
    const std::size_t chunks = (n + chunk - 1) / chunk;
    std::vector<T> partial(chunks, identity);
    launch(
        label, chunks,
        [&](std::size_t c) {
          T acc = identity;
          const std::size_t b = c * chunk, e = std::min(n, b + chunk);
          for (std::size_t i = b; i < e; ++i) acc = combine(acc, map(i));
          partial[c] = acc;
        },
        1);
    T acc = identity;
    for (const T& p : partial) acc = combine(acc, p);
    return acc;
  }

  // Exclusive prefix sum of `in` into `out` (may alias); returns the total.
  std::uint64_t exclusive_scan(std::span<const std::uint32_t> in, std::span<std::uint32_t> out);

  // Stable radix sort of (key, value) pairs by key, in place. `key_bits` limits the passes.
  void sort_pairs(std::span<std::uint64_t> keys, std::span<std::uint32_t> values, int key_bits = 64);

  static constexpr std::size_t kReduceChunk = 2048;

  // Per-label wall time of every launch so far, in the order the labels were first seen (one steady_clock
  // reading before and after each launch; launches come from the one host thread that drives the device).
  std::vector<KernelTime> kernel_times() const;
  // Adds host (serial) work to a label's time, as if it were a launch.
  void account(const char* label, double seconds);
  void reset_kernel_times();
  // Replaces the per-label times with TIMES (a resumed run's, from its checkpoint): the summary's times then
  // cover the whole run, not only its last segment.
  void restore_kernel_times(const std::vector<KernelTime>& times);

 private:
  void launch_blocks_impl(const char* label, std::size_t n, std::size_t grain, BlockFn fn);
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int threads_;
};

// Faults found inside kernels: the smallest offending stable id goes to slot (deterministic whatever the
// threads).
inline void record_smallest_id(std::atomic<std::uint64_t>& slot, std::uint64_t id) {
  std::uint64_t cur = slot.load(std::memory_order_relaxed);
  while (id < cur && !slot.compare_exchange_weak(cur, id, std::memory_order_relaxed)) {
  }
}

}  // namespace spreadsim
