// The pair loop's cost by pass, for bench_scene and bench_dem (--pair-passes R): the loop stopped after
// the row walk, the packing, the law and in full (System::probe_pair_passes), R rounds with the four
// in turn in each, and the gather of the pair forces; each pass's cost by difference, in ns and cycles per
// listed pair, per pair in range and per contact.
#pragma once
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <string>

#include "runtime/engine/system.hpp"

namespace spreadsim {

inline double cpuinfo_clock_ghz() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("cpu MHz", 0) == 0) {
      const std::size_t colon = line.find(':');
      if (colon != std::string::npos) return std::stod(line.substr(colon + 1)) / 1000.0;
    }
  return 0.0;
}

// The pair loop's passes by difference (the loop stopped after each), and the gather, at the state reached.
inline void print_pair_passes(System& sys, int threads, int rounds, double clock_ghz, std::FILE* out) {
  using Clock = std::chrono::steady_clock;
  if (!sys.pair_lanes()) {
    std::fprintf(out,
                 "pair passes: the scalar pair loop has no passes to split (a scene of several materials or "
                 "the Hertz law)\n");
    return;
  }
  if (clock_ghz <= 0.0) clock_ghz = cpuinfo_clock_ghz();
  double seconds[5] = {};
  double checksum = 0.0;
  for (int r = 0; r < rounds; ++r) {
    double round[4];
    sys.probe_pair_passes(round);
    for (int s = 0; s < 4; ++s) seconds[s] += round[s];
    const auto t0 = Clock::now();  // after a Full pass: the sums are the step's
    checksum += sys.probe_pair_gather();
    seconds[4] += std::chrono::duration<double>(Clock::now() - t0).count();
  }
  const double listed = static_cast<double>(sys.pair_count());
  const double in_range = static_cast<double>(sys.interacting_pair_count());
  const double contacts = static_cast<double>(sys.contact_count());
  std::fprintf(
      out,
      "pair passes at the window's end: %.0f listed pairs, %.0f in range (%.1f %%), %.0f contacts; %d "
      "rounds, %d thread(s), cycles at %.3f GHz (x threads: core-cycles)\n",
      listed, in_range, 100.0 * in_range / std::max(1.0, listed), contacts, rounds, threads, clock_ghz);
  std::fprintf(out, "%-44s %9s %12s %14s %14s %12s\n", "pass (by difference)", "ms", "ns/listed",
               "cycles/listed", "cycles/in-range", "cycles/contact");
  const char* names[] = {"row walk + range test (+ separations stored)", "packing the contacts' inputs",
                         "the law in lanes", "write-back (histories, sums, reverse slots)"};
  auto row = [&](const char* name, double s) {
    const double per = s / rounds;
    const double core_cycles = per * 1e9 * clock_ghz * threads;
    std::fprintf(out, "%-44s %9.3f %12.2f %14.1f %14.1f %12.1f\n", name, 1e3 * per,
                 1e9 * per * threads / listed, core_cycles / listed, core_cycles / std::max(1.0, in_range),
                 core_cycles / std::max(1.0, contacts));
  };
  for (int s = 0; s < 4; ++s) row(names[s], seconds[s] - (s > 0 ? seconds[s - 1] : 0.0));
  row("the whole pair loop", seconds[3]);
  row("gather (owner sums + reverse rows)", seconds[4]);
  std::fprintf(out, "(gather checksum %.6g)\n", checksum);
}

}  // namespace spreadsim
