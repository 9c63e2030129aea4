#!/usr/bin/python3
"""The pile in front of the tool, from checkpoints: per column along x, the particle count and the top height
(the highest sphere point), and the solid's centre of mass. Used to ask whether a set-up choice (the piston's
speed, the fill) changes the pile that the tool meets, against what another seed changes.

    ./build/bench_scene scenes/roller_counter_rotation.toml --make-checkpoint /tmp/p20.h5 --spread-steps 30000
    ./build/bench_scene scenes/roller_counter_rotation.toml --set 'stages.piston_speed="50 mm/s"' \\
        --make-checkpoint /tmp/p50.h5 --spread-steps 30000
    /usr/bin/python3 tools/pile_profile.py /tmp/p20.h5 /tmp/p50.h5

Reads only.
"""
import argparse

import h5py
import numpy as np


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoints", nargs="+", help="checkpoint.h5 files (spreadsim or bench_scene)")
    ap.add_argument("--x-from-mm", type=float, default=-1.5, help="first column's left edge [mm]")
    ap.add_argument("--x-to-mm", type=float, default=1.5, help="last column's right edge [mm]")
    ap.add_argument("--column-mm", type=float, default=0.25, help="column width along x [mm]")
    args = ap.parse_args()
    edges = np.arange(args.x_from_mm, args.x_to_mm + 1e-9, args.column_mm)
    for path in args.checkpoints:
        with h5py.File(path, "r") as f:
            x = f["particles/position"][:]
            r = f["particles/radius"][:]
            v = f["particles/velocity"][:]
            asleep = f["particles/asleep"][:] if "particles/asleep" in f else np.zeros(len(r))
        volume = 4.0 / 3.0 * np.pi * r**3
        x_mm = x[:, 0] * 1e3
        print(f"{path}: {len(r)} particles, {int(asleep.sum())} asleep, median speed "
              f"{np.median(np.linalg.norm(v, axis=1)):.2e} m/s")
        counts, tops = [], []
        for lo, hi in zip(edges[:-1], edges[1:]):
            m = (x_mm >= lo) & (x_mm < hi)
            counts.append(int(m.sum()))
            tops.append((x[m, 2] + r[m]).max() * 1e3 if m.any() else 0.0)
        print("  x [mm]    " + " ".join(f"{e:7.2f}" for e in edges[:-1]))
        print("  count     " + " ".join(f"{c:7d}" for c in counts))
        print("  top [mm]  " + " ".join(f"{t:7.3f}" for t in tops))
        print(f"  solid {volume.sum() * 1e9:.4f} mm^3, centre of mass x {np.average(x[:, 0], weights=volume) * 1e3:.4f} mm,"
              f" z {np.average(x[:, 2], weights=volume) * 1e3:.4f} mm")


if __name__ == "__main__":
    main()
