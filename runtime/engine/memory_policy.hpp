// The process's allocation policy for long runs (peak memory at 105,000 particles). glibc's malloc
// raises its mmap threshold to the size of every large block freed (up to 32 MB), so once a kept buffer has
// grown, the next large buffers come from the heap, whose holes are never returned to the system: a run's
// resident set then exceeds its live heap by 20-25 MB. A fixed threshold keeps large buffers in their own
// mappings, returned when freed. A process-wide setting: the CLI and the benchmarks call it first thing; an
// embedding host decides for itself (the C API does not).
#pragma once

namespace spreadsim {

// Blocks of at least 1 MiB get their own mappings (mallopt M_MMAP_THRESHOLD) unless the environment already
// sets a threshold (MALLOC_MMAP_THRESHOLD_, or GLIBC_TUNABLES with glibc.malloc.mmap_threshold). Returns
// whether it set one (false also where malloc is not glibc's).
bool use_fixed_mmap_threshold();

}  // namespace spreadsim
