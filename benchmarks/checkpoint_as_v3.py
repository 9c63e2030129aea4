#!/usr/bin/env python3
"""A checkpoint of format 4 or 5 rewritten as format 3, for the builds that read only 3 (those before
6084197, 2026-12-25, among them 02d2495, the speed targets' base): the A/B of today's build against them from
the very same state.

Format 4 made every field required and added fields; the state itself (particles, histories, walls, the list
reference, the run scalars) is stored as format 3 stored it. A format-3 reader ignores the added fields, so the
copy differs in two places: format_version = 3, and no /timers (format 3's reader required attributes that 4
renamed; without the group it starts the timers afresh, as for its own older files). Check the copy by the state
hash after a window: both builds must print the same (bench_scene's "state hash" line).

usage: python3 benchmarks/checkpoint_as_v3.py IN.h5 OUT.h5
"""
import shutil
import sys

import h5py
import numpy as np


def main(argv):
    if len(argv) != 3:
        sys.exit(__doc__)
    src, dst = argv[1], argv[2]
    with h5py.File(src, "r") as f:
        header = f["checkpoint"].attrs if isinstance(f.get("checkpoint"), h5py.Group) else {}
        if header.get("magic") not in (b"spreadsim-checkpoint", "spreadsim-checkpoint"):
            sys.exit(f"{src}: not a spreadsim checkpoint")
        version = int(header["format_version"])
    if version not in (4, 5):
        sys.exit(f"{src}: format version {version}; this converter reads 4 and 5")
    shutil.copyfile(src, dst)
    with h5py.File(dst, "r+") as f:
        f["checkpoint"].attrs["format_version"] = np.int64(3)
        if "timers" in f:
            del f["timers"]
    print(f"{dst}: format 3 copy of {src} (format {version})")


if __name__ == "__main__":
    main(sys.argv)
