// Injected write failures: the test seam of every file spreadsim writes (runtime/io: the atomic writer,
// H5File, the append-only line files), so that a test can make any write path fail as a full disk does and
// check what the program says and leaves, without a full disk. Nothing is injected unless armed.
//
// Armed by the environment variable SPREADSIM_FAIL_WRITES (read once, at the first write) or by
// arm_write_failures(): a comma-separated list of rules GLOB[@N|@N-|@N-M]. GLOB is matched (fnmatch, '*'
// also across '/') against the final path of each write, as given or made absolute (DIR/checkpoint.h5, not
// its temporary file); @N fails only the Nth write of a matching path (counted per rule, from 1), @N- the Nth
// and every later one,
// @N-M the Nth to the Mth; without @ every matching write fails. A write is one replacement of a file
// (write_file_atomic, one H5File) or one line appended (AppendFile).
//
// A failing write fails as on a full disk: the file's descriptor is pointed at /dev/full right after the
// file is created, so the real write calls (HDF5's included) fail with ENOSPC and every error path runs as
// it would for real. Examples: SPREADSIM_FAIL_WRITES='*/checkpoint.h5@2' (the second checkpoint),
// '*/result.h5' (every result), '*/status.jsonl@3-' (the status file from its third line on).
#pragma once
#include <string>
#include <string_view>

namespace spreadsim {

// Replaces the rules (and their counts) with SPEC; "" disarms. Throws std::invalid_argument on a bad SPEC.
void arm_write_failures(std::string_view spec);

// True when this write of PATH is to fail (counts it against every rule PATH matches).
bool write_failure_injected(const std::string& path);

// The other seam, for tests that kill a process inside a write: SPREADSIM_PAUSE_WRITES=GLOB:MS makes every
// write of a matching path wait MS milliseconds with its temporary file written, just before it is renamed
// into place (so that a test which sees PATH.tmp knows the writer is inside that write).
void pause_before_commit(const std::string& path);

// Points FD at /dev/full (dup2), so that its later writes fail with ENOSPC. False if that cannot be done.
bool point_descriptor_at_full_device(int fd);

}  // namespace spreadsim
