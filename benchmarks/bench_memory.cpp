// The machine's memory, the denominators of benchmarks/README.md's "what limits each kernel": the streaming
// bandwidth (a triad c = a + s b over arrays far larger than the caches, per thread and for all threads at
// once) and the latency of dependent random loads (a pointer chase through a random cycle of cache lines) for
// working sets from L2-sized to DRAM-sized. The VMs this project runs on expose no hardware counters (perf
// stat: "not supported"), so the kernels' bytes and their memory-level parallelism are judged against these.
// With AVX-512, also the cost of a value loaded by an 8-lane gather against a scalar load, indices as a pair
// list's partners (within 4,000 particles of the owner, the working set in L2): what a kernel built on
// gathers would pay for the loads the pair loop now makes one by one.
#include <CLI/CLI.hpp>
#if defined(__AVX512F__)
#include <immintrin.h>
#endif
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <numeric>
#include <random>
#include <thread>
#include <vector>

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Best of `reps` triads over n doubles a thread, `threads` threads at once; returns GB/s counted as the
// three arrays' bytes (the write-allocate read of c not counted, as STREAM does).
double triad_gb_s(int threads, std::size_t n, int reps) {
  std::vector<std::vector<double>> a(threads), b(threads), c(threads);
  for (int t = 0; t < threads; ++t) a[t].assign(n, 1.0), b[t].assign(n, 2.0), c[t].assign(n, 0.0);
  double best = 1e300;
  for (int r = 0; r < reps; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t)
      pool.emplace_back([&, t] {
        double* __restrict cc = c[t].data();
        const double* __restrict aa = a[t].data();
        const double* __restrict bb = b[t].data();
        for (std::size_t i = 0; i < n; ++i) cc[i] = aa[i] + 1.5 * bb[i];
      });
    for (auto& th : pool) th.join();
    best = std::min(best, seconds_since(t0));
  }
  double check = 0.0;
  for (int t = 0; t < threads; ++t) check += c[t][n / 2];
  if (check != 4.0 * threads) std::printf("(triad check failed: %g)\n", check);
  return 3.0 * 8.0 * static_cast<double>(n) * threads / best / 1e9;
}

// Nanoseconds per load of a chase through a random cycle over `bytes` (one load per 64-byte line).
double chase_ns(std::size_t bytes, std::size_t loads) {
  const std::size_t lines = bytes / 64;
  std::vector<std::uint32_t> order(lines);
  std::iota(order.begin(), order.end(), 0u);
  std::mt19937 rng(12345);
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<std::uint64_t> next(lines * 8);
  for (std::size_t i = 0; i < lines; ++i) next[order[i] * 8ull] = order[(i + 1) % lines] * 8ull;
  std::uint64_t p = 0;
  for (std::size_t i = 0; i < lines; ++i) p = next[p];  // warm
  const auto t0 = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < loads; ++i) p = next[p];
  const double s = seconds_since(t0);
  if (p == UINT64_MAX) std::printf("-");  // keeps the chase
  return s / static_cast<double>(loads) * 1e9;
}

#if defined(__AVX512F__)
// Nanoseconds per value: five 8-lane gathers of AoS fields (stride 3 doubles) for each block of 8 listed
// pairs, against the same five values of each pair by scalar loads; best of `reps`.
void gather_vs_scalar_ns(int reps, double& gather_ns, double& scalar_ns) {
  const std::size_t particles = 42'000, pairs = 150'000;
  std::vector<double> x(3 * particles + 8, 1.0);
  std::vector<std::uint32_t> idx(pairs);
  std::mt19937 rng(1);
  for (std::size_t k = 0; k < pairs; ++k) {
    const std::size_t owner = static_cast<std::size_t>(static_cast<double>(k) / 3.5);
    idx[k] = static_cast<std::uint32_t>(3 * std::min(particles - 1, owner + rng() % 4000));
  }
  gather_ns = scalar_ns = 1e30;
  double keep = 0.0;
  for (int r = 0; r < reps; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    __m512d acc = _mm512_setzero_pd();
    for (std::size_t k = 0; k + 8 <= pairs; k += 8) {
      const __m256i vi = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(&idx[k]));
      for (int f = 0; f < 5; ++f)  // (the masked form: the plain one trips GCC 12's uninitialised warning)
        acc = _mm512_add_pd(acc, _mm512_mask_i32gather_pd(_mm512_setzero_pd(), 0xFF, vi, x.data() + f, 8));
    }
    alignas(64) double lanes[8];
    _mm512_store_pd(lanes, acc);
    for (double l : lanes) keep += l;
    gather_ns = std::min(gather_ns, seconds_since(t0) * 1e9 / (5.0 * static_cast<double>(pairs / 8 * 8)));
    t0 = std::chrono::steady_clock::now();
    double sum = 0.0;
    for (std::size_t k = 0; k < pairs; ++k) {
      const double* p = &x[idx[k]];
      sum += p[0] + p[1] + p[2] + p[3] + p[4];
    }
    keep += sum;
    scalar_ns = std::min(scalar_ns, seconds_since(t0) * 1e9 / (5.0 * static_cast<double>(pairs)));
  }
  if (keep == 0.0) std::printf("-");  // keeps the loads
}
#endif

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"spreadsim benchmark: the machine's streaming bandwidth and load latency"};
  int max_threads = 2;
  std::size_t mb = 128;
  app.add_option("--threads", max_threads, "the most threads for the triad (1 .. this)")
      ->check(CLI::Range(1, 256));
  app.add_option("--mb", mb, "each triad array's size a thread, MiB")->check(CLI::Range(8, 4096));
  CLI11_PARSE(app, argc, argv);
  const std::size_t n = mb * (1u << 20) / 8;
  std::printf("| triad threads | GB/s | GB/s a thread |\n|---:|---:|---:|\n");
  for (int t = 1; t <= max_threads; ++t) {
    const double g = triad_gb_s(t, n, 5);
    std::printf("| %d | %.1f | %.1f |\n", t, g, g / t);
  }
  std::printf("\n| chase working set | ns a dependent load |\n|---:|---:|\n");
  for (std::size_t kib : {64u, 256u, 1024u, 4096u, 16384u, 65536u, 262144u})
    std::printf("| %zu KiB | %.1f |\n", kib, chase_ns(kib * 1024, 20'000'000));
#if defined(__AVX512F__)
  double gather_ns = 0.0, scalar_ns = 0.0;
  gather_vs_scalar_ns(20, gather_ns, scalar_ns);
  std::printf(
      "\n| a value loaded by | ns |\n|---|---:|\n| 8-lane gather (vgatherdpd) | %.3f |\n"
      "| scalar load | %.3f |\n",
      gather_ns, scalar_ns);
#endif
  return 0;
}
