#!/usr/bin/python3
"""Plot a spreadsim sweep: packing fraction against one swept key, one curve per value of another.

Reads the sweep CSV (one row per case; columns include the swept keys and packing_fraction_mean/std) and writes
a PNG, with the std as error bars (the seed-to-seed spread when the rows are averaged over seeds).

    /usr/bin/python3 tools/plot_sweep.py sweep.csv --x omega_rpm --curve friction -o sweep.png
    /usr/bin/python3 tools/plot_sweep.py sweep.csv --x tool.roller.motion.omega --curve tool.roller.surface.friction \
        --where "stages.spread_velocity=25 mm/s" -o omega_v25.png

Values written with a unit ("-500 rpm", as spreadsim sweep's grids give them) are plotted as numbers when every
value of the column has the same unit, which then labels the axis; --where KEY=VALUE (repeatable) keeps the rows
whose column KEY holds VALUE.
"""
import re
import argparse
import csv
import math
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def split_unit(text):
    """"-500 rpm" -> (-500.0, "rpm"); "0.8" -> (0.8, ""); text that is no number -> (None, None)."""
    m = re.match(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*$", text or "")
    if not m:
        return None, None
    return float(m.group(1)), m.group(2)


def unit_of(rows, col):
    """The unit every value of column col shares, "" for plain numbers, None when they do not share one."""
    units = {split_unit(r[col])[1] for r in rows}
    return units.pop() if len(units) == 1 and None not in units else None


def as_number(text):
    try:
        return float(text)
    except (TypeError, ValueError):
        return None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("csv", help="sweep table, one row per case")
    ap.add_argument("--x", required=True, help="column for the horizontal axis (a swept key)")
    ap.add_argument("--curve", default=None, help="column whose values get one curve each (optional)")
    ap.add_argument("--y", default="packing_fraction_mean", help="column to plot (default packing_fraction_mean)")
    ap.add_argument("--err", default="packing_fraction_std",
                    help="column for error bars (default packing_fraction_std; 'none' to omit)")
    ap.add_argument("--logx", action="store_true", help="logarithmic x axis")
    ap.add_argument("--title", default=None)
    ap.add_argument("-o", "--output", default="sweep.png", help="PNG to write (default: sweep.png)")
    ap.add_argument("--where", action="append", default=[], help="KEY=VALUE: only the rows with this value "
                    "(repeatable)")
    ap.add_argument("--dpi", type=int, default=150)
    args = ap.parse_args(argv)

    with open(args.csv, newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        sys.exit(f"{args.csv}: no rows")
    columns = rows[0].keys()
    wheres = []
    for w in args.where:
        if "=" not in w:
            sys.exit(f"--where {w}: expected KEY=VALUE")
        wheres.append(tuple(w.split("=", 1)))
    for col in [args.x, args.y] + ([args.curve] if args.curve else []) + [k for k, _ in wheres]:
        if col not in columns:
            sys.exit(f"{args.csv}: no column '{col}' (columns: {', '.join(columns)})")
    for k, v in wheres:
        rows = [r for r in rows if r[k].strip() == v.strip()]
    if not rows:
        sys.exit(f"{args.csv}: no rows with {', '.join(args.where)}")
    use_err = args.err.lower() != "none" and args.err in columns
    x_unit = unit_of(rows, args.x)

    curves = defaultdict(list)
    for row in rows:
        y = as_number(row[args.y])
        if y is None or math.isnan(y):
            continue  # a failed case: no value to plot
        x_text = row[args.x]
        x = split_unit(x_text)[0] if x_unit is not None else None
        err = as_number(row[args.err]) if use_err else None
        curves[row[args.curve] if args.curve else ""].append((x if x is not None else x_text, y, err))
    if not curves:
        sys.exit(f"{args.csv}: no numeric values in column '{args.y}'")

    def curve_order(key):
        v = split_unit(key)[0]
        return (0, v, "") if v is not None else (1, 0.0, key)

    fig, ax = plt.subplots(figsize=(7, 4.5))
    categorical = any(isinstance(p[0], str) for pts in curves.values() for p in pts)
    categories = sorted({str(p[0]) for pts in curves.values() for p in pts}) if categorical else None
    for key in sorted(curves, key=curve_order):
        pts = curves[key]
        if categorical:
            pts = sorted(pts, key=lambda p: categories.index(str(p[0])))
            xs = [categories.index(str(p[0])) for p in pts]
        else:
            pts = sorted(pts, key=lambda p: p[0])
            xs = [p[0] for p in pts]
        ys = [p[1] for p in pts]
        errs = [p[2] if p[2] is not None and not math.isnan(p[2]) else 0.0 for p in pts]
        label = f"{args.curve} = {key}" if args.curve else None
        if use_err:
            ax.errorbar(xs, ys, yerr=errs, marker="o", capsize=3, label=label)
        else:
            ax.plot(xs, ys, marker="o", label=label)
    if categorical:
        ax.set_xticks(range(len(categories)), categories)
    if args.logx and not categorical:
        ax.set_xscale("log")
    ax.set_xlabel(args.x + (f" [{x_unit}]" if x_unit else ""))
    ax.set_ylabel(args.y.replace("_", " "))
    ax.grid(True, alpha=0.3)
    if args.curve:
        ax.legend(fontsize="small")
    ax.set_title(args.title or f"{args.y} vs {args.x}" + (f" for each {args.curve}" if args.curve else "") +
                 (f" ({', '.join(args.where)})" if args.where else ""), fontsize=9)
    fig.tight_layout()
    fig.savefig(args.output, dpi=args.dpi)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
