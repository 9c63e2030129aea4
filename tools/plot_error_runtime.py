#!/usr/bin/python3
"""Error vs run time (log-log) of the voxel packing-fraction method, from bench_packing --csv.

usage: /usr/bin/python3 tools/plot_error_runtime.py packing.csv [-o benchmarks/packing_error_runtime.png]
"""
import argparse
import csv

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("csv", help="CSV written by bench_packing --csv")
    ap.add_argument("-o", "--output", default="benchmarks/packing_error_runtime.png")
    args = ap.parse_args()

    with open(args.csv, newline="") as f:
        rows = list(csv.DictReader(f))
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    markers = {1: "o", 2: "s"}
    for threads in sorted({int(r["threads"]) for r in rows}):
        vox = [r for r in rows if r["method"] == "voxel" and int(r["threads"]) == threads]
        vox.sort(key=lambda r: -float(r["voxel_um"]))
        t = [float(r["time_s"]) for r in vox]
        for key, style, label in (("abs_err_mean", "-", "mean"), ("abs_err_std", "--", "std")):
            e = [float(r[key]) for r in vox]
            ax.loglog(t, e, style, marker=markers.get(threads, "^"), label=f"|{label} Phi - exact|, {threads} thr")
            if threads == 1 and key == "abs_err_mean":
                for ti, ei, r in zip(t, e, vox):
                    ax.annotate(f"{float(r['voxel_um']):g} um", (ti, ei), textcoords="offset points", xytext=(4, 4),
                                fontsize=8)
        ex = [r for r in rows if r["method"] == "exact" and int(r["threads"]) == threads]
        for r in ex:
            ax.axvline(float(r["time_s"]), color="grey", lw=0.8, ls=":" if threads == 1 else "-.")
    ax.set_xlabel("run time [s] (best of repeats)")
    ax.set_ylabel("absolute error against the exact method")
    ax.set_title("Packing-fraction field: voxel error vs run time\n(vertical lines: exact method run time)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.output, dpi=120)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
