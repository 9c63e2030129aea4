#!/usr/bin/python3
"""Surface angle of the flexible roller's rubber against the core's prescribed oscillation (study family 6),
from the CSV written by test_fem_following (fem_following.csv in the build directory).

usage: /usr/bin/python3 tools/plot_fem_following.py build/fem_following.csv [-o benchmarks/fem_following.png]
"""
import argparse
import csv

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("csv", help="CSV written by test_fem_following")
    ap.add_argument("-o", "--output", default="benchmarks/fem_following.png")
    ap.add_argument("--t0-ms", type=float, default=133.0, help="start of the plotted window")
    ap.add_argument("--t1-ms", type=float, default=141.0, help="end of the plotted window (CSV goes to 155 ms)")
    args = ap.parse_args()

    with open(args.csv, newline="") as f:
        rows = list(csv.DictReader(f))
    t = [float(r["t_s"]) * 1e3 for r in rows]
    keep = [i for i, ti in enumerate(t) if args.t0_ms <= ti <= args.t1_ms]
    t = [t[i] for i in keep]

    fig, ax = plt.subplots(figsize=(9, 4.5))
    ax.plot(t, [float(rows[i]["alpha_deg"]) for i in keep], "k-", lw=2.5, label="core alpha(t) (prescribed)")
    styles = [("theta_E_deg", "E = 5.53 MPa", "C0", "--"), ("theta_E10_deg", "E/10", "C1", "-"),
              ("theta_E100_deg", "E/100", "C2", "-"), ("theta_E1000_deg", "E/1000", "C3", "-")]
    for key, label, colour, ls in styles:
        ax.plot(t, [float(rows[i][key]) for i in keep], color=colour, ls=ls, lw=1.3, label="surface, " + label)
    ax.set_xlabel("t [ms]")
    ax.set_ylabel("angle [deg]")
    ax.set_title("Rubber surface point vs core: A = 1 deg, f = 477.46 Hz (500 rpm equivalent)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8, ncol=2)
    fig.tight_layout()
    fig.savefig(args.output, dpi=130)
    print("wrote", args.output)


if __name__ == "__main__":
    main()
