// What a run will need, known from its scene before anything is allocated: its peak memory against the
// memory available to the process (refused when it does not fit), and its files against the free space of
// the output directory (a warning). The CLI (run, sweep, check) asks before it builds the model.
//
// The peak memory is a model fitted to measured peak resident sets (`/usr/bin/time -v`, 1 thread, the
// fixed mmap threshold of runtime/engine/memory_policy.hpp), each within 25 %:
//   base 20 MB (code, libraries, the device, HDF5's buffers while the result is written)
//   + 1150 B per particle (the particle table 165 B; about 4 listed pairs a particle when packed at 145 B
//     each; the rebuild's copies, cells, sorts, the packing field's per-particle lists)
//   + the tool-load series (80 B per body and sample, output.tool_force_interval over the run's simulated
//     time, with vector growth: x 1.5) and the snapshots kept for the result (64 B per particle each).
// Measured (2026-12-25, this build's code): roller_tiny (2000 particles, whole run) 21.2 MB, model 22.9;
// roller_oscillation_small (5000, whole run) 24.6 MB, model 27.1; the 105,000-particle thick layer (to 0.045
// s, benchmarks/README.md "Peak memory") 139 MB, model 141; the 42,000-particle headline runs (whole,
// summary.json peak_rss_bytes) 78-91 MB, model 79.
#pragma once
#include <cstdint>
#include <string>

#include "runtime/scene/scene_spec.hpp"

namespace spreadsim {

struct RunEstimate {
  std::uint64_t particles = 0;
  double simulated_time_s = 0.0;  // the stages' expected time, capped at stages.max_time (0 with fixed_steps)
  double peak_memory_bytes = 0.0;
  double checkpoint_bytes = 0.0;  // one checkpoint file
  double result_bytes = 0.0;      // result.h5 (with its snapshots)
  // What a run into a directory needs on disk at most: two checkpoints (the new one is written beside the
  // old) and the result.
  double disk_bytes(bool checkpoints) const {
    return (checkpoints ? 2.0 * checkpoint_bytes : 0.0) + result_bytes;
  }
};

// From the scene alone (no particle is generated).
RunEstimate estimate_run(const SceneSpec& spec);

struct MemoryLimit {
  double bytes = 0.0;  // 0: unknown (no limit is checked)
  std::string source;  // "MemAvailable", "cgroup memory.max", "SLURM_MEM_PER_NODE", "--memory-limit", ...
};

// The memory available to this process: the smallest of /proc/meminfo's MemAvailable, the cgroup's limit
// (v2 memory.max, v1 memory.limit_in_bytes) and Slurm's (SLURM_MEM_PER_NODE, or SLURM_MEM_PER_CPU times
// SLURM_CPUS_ON_NODE or SLURM_CPUS_PER_TASK), each where set.
MemoryLimit available_memory();

// A size such as "8G", "512M", "300k", "1.5GiB" or plain bytes, in bytes (k, M, G, T: powers of 1024).
// Throws InputError.
double parse_byte_size(const std::string& text);

// "139 MB", "1.2 GB": bytes for people (powers of 1000, as the estimates' precision deserves).
std::string format_bytes(double bytes);

// The free bytes of the file system that holds DIR (or its nearest existing parent); -1 if unknown.
double free_disk_bytes(const std::string& dir);

}  // namespace spreadsim
