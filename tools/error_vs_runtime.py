#!/usr/bin/env python3
"""Error against run time from the sweeps of benchmarks/error_vs_runtime.sh: a Markdown table and a PNG.

For the time step the reference is the smallest dt (dt_safety 0.125 = dt/8); for the stiffness there is no
reference (a stiffer contact is another model: the table shows how the results move); for the skin the results
must be identical (the table shows run time and the largest difference)."""
import argparse
import csv
import glob
import json
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

QUANTITIES = ["packing_fraction_mean", "packing_fraction_std", "mean_layer_height_m"]


def read(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def final_motion(path):
    """Kinetic energy (translation), median and largest particle speed of /particles/final."""
    import h5py
    import numpy as np
    with h5py.File(path, "r") as f:
        p = f["particles/final"]
        v2 = (p["velocity"][:] ** 2).sum(axis=1)
        ke = 0.5 * float((v2 / p["inv_mass"][:]).sum())
    speed = np.sqrt(v2)
    return ke, float(np.median(speed)), float(speed.max())


def knob_rows(base, lines):
    """The stiffness and skin rows (optional: a study of the time step alone leaves those sweeps out)."""
    path = os.path.join(base, "stiffness", "sweep.csv")
    rows = read(path) if os.path.exists(path) else []
    if not rows:
        lines.append("Stiffness and skin: not run in this sweep.")
        return
    first = rows[0]
    for r in rows:
        diffs = [abs(float(r[q]) - float(first[q])) for q in QUANTITIES]
        lines.append(f"| stiffness (dt auto) | k_n = {r['material.ti64.stiffness']} N/m | " +
                     " | ".join(f"{d:.3g} (vs k_n = 0.34)" for d in diffs) +
                     f" | {float(r['wall_time_s']):.1f} |")
    # skin
    rows = read(os.path.join(base, "skin", "sweep.csv"))
    first = rows[0]
    for r in rows:
        diffs = [abs(float(r[q]) - float(first[q])) for q in QUANTITIES]
        lines.append(f"| skin | {r['numerics.skin']} | " + " | ".join(f"{d:.3g}" for d in diffs) +
                     f" | {float(r['wall_time_s']):.1f} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("root")
    ap.add_argument("-o", "--output", default="error_vs_runtime.png")
    ap.add_argument("--markdown", default=None)
    a = ap.parse_args()
    lines, notes = [], []
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, scene in zip(axes, ["roller_tiny", "settle_tiny"]):
        base = os.path.join(a.root, scene)
        lines.append(f"\n### {scene}\n")
        # time step
        rows = read(os.path.join(base, "dt", "sweep.csv"))
        rows.sort(key=lambda r: -float(r["numerics.dt_safety"]))
        ref = rows[-1]
        # cases that stopped (a numerical failure): no row in sweep.csv, a FAILED marker instead
        with open(os.path.join(base, "dt", "cases.json")) as f:
            overrides = {c["dir"]: " ".join(c["overrides"]) for c in json.load(f)["cases"]}
        failed = []
        for marker in sorted(glob.glob(os.path.join(base, "dt", "*", "FAILED"))):
            case = os.path.basename(os.path.dirname(marker))
            with open(marker) as f:
                failed.append((overrides.get(case, case), f.read().strip().splitlines()))
        lines.append("| knob | value | " + " | ".join(f"abs. error of {q}" for q in QUANTITIES) +
                     " | run time (s) |")
        lines.append("|---|---|" + "---:|" * (len(QUANTITIES) + 1))
        for q in QUANTITIES:
            xs, ys = [], []
            for r in rows[:-1]:
                xs.append(float(r["wall_time_s"]))
                ys.append(max(abs(float(r[q]) - float(ref[q])), 1e-17))
            ax.loglog(xs, ys, "o-", label=q)
            for x, y, r in zip(xs, ys, rows[:-1]):
                ax.annotate(f"dt x {r['numerics.dt_safety']}", (x, y), fontsize=7)
        for r in rows:
            errs = [abs(float(r[q]) - float(ref[q])) for q in QUANTITIES]
            tag = " (reference)" if r is ref else ""
            lines.append(f"| dt | dt_crit x {r['numerics.dt_safety']}{tag} | " +
                         " | ".join(f"{e:.3g}" for e in errs) + f" | {float(r['wall_time_s']):.1f} |")
        for case, text in failed:
            lines.append(f"| dt | {case}: **stopped** | " + " | ".join("-" for _ in QUANTITIES) + " | - |")
            notes.append(f"{scene} {case}: " + " ".join(text)[:400])
        # Is the bed at rest at the end? A step past the stable one can leave it simmering without any guard
        # stopping it (the adhesion law's steep gradient pumps energy in): the final state says so.
        lines.append("\n| dt | translational kinetic energy at the end (J) | median particle speed (m/s) | fastest (m/s) |")
        lines.append("|---|---:|---:|---:|")
        for r in rows:
            ke, median, fastest = final_motion(os.path.join(base, "dt", f"case_{r['case']}", "result.h5"))
            lines.append(f"| dt_crit x {r['numerics.dt_safety']} | {ke:.3g} | {median:.3g} | {fastest:.3g} |")
        lines.append("")
        knob_rows(base, lines)
        ax.set_title(f"{scene}: error against the dt/8 reference")
        ax.set_xlabel("run time (s)")
        ax.set_ylabel("absolute error")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(a.output, dpi=110)
    if notes:
        lines.append("\nStopped cases (their FAILED marker):\n")
        lines.extend(f"- {n}" for n in notes)
    text = "\n".join(lines) + "\n"
    if a.markdown:
        with open(a.markdown, "w") as f:
            f.write(text)
    print(text)


if __name__ == "__main__":
    main()
