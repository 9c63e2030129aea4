#!/usr/bin/python3
"""The campaign's pictures, all from results/ (tools/campaign.py's case folders), in one command.

    /usr/bin/python3 tools/plot_study.py results/ -o results/figures/ [--scratch /work/runs/campaign]

Writes, from results/FAMILY/CASE/seedK/{summary.json,field.csv} (the cases of results/campaign.toml):
  phi_vs_omega.png       phi against the 10 mm roller's omega (v = 25 mm/s, mu = 0.8), with the 5 and 20 mm
                         rollers at -500 rpm placed at the 10 mm roller's omega of equal surface speed
  phi_vs_amplitude.png   phi against the oscillation amplitude at 500 rpm equivalent
  blade_vs_rollers.png   phi of the blade and the rollers, every tier-1 and tier-2 case as one bar
  column_profiles.png    the per-column packing fraction along x (mean over y and seeds), one panel per family
  field_maps.png         the packing-fraction maps of the -500 rpm and 477 Hz cases (seed 1) side by side
and, with --scratch (the runs' own folders, where result.h5 with its snapshots stays), the x-z cross-sections
and animations of those two cases by tools/plot_cross_section.py (cross_section_<case>.png/.gif).

A point is the mean over the case's seeds, its band (or error bar) the seed-to-seed standard deviation (only
with 2 or more seeds; the single-seed spread is unknown and not drawn). A case without a result is skipped
with a line naming it, and a picture none of whose cases has a result is not written: nothing is made up.
"""
import argparse
import csv
import json
import math
import statistics
import subprocess
import sys
import tomllib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
HEADLINE, OSCILLATION = "counter_rotation/m500rpm", "oscillation/a1deg_477hz"


class Results:
    def __init__(self, results_dir, cases_file):
        self.dir = Path(results_dir)
        with open(cases_file, "rb") as fh:
            self.cases = {f"{c['family']}/{c['name']}": c for c in tomllib.load(fh)["case"]}
        self.skipped = []

    def seeds(self, case):
        """{seed: summary} of the case's complete seeds (run.json written by tools/campaign.py)."""
        out = {}
        for d in sorted((self.dir / case).glob("seed*")):
            if (d / "run.json").is_file() and (d / "summary.json").is_file():
                out[int(d.name[4:])] = json.loads((d / "summary.json").read_text())
        return out

    def phi(self, case, why):
        """(mean over seeds, seed std or None, per-seed values), or None with a line naming the case."""
        s = self.seeds(case)
        vals = [v["packing_fraction_mean"] for v in s.values() if v.get("packing_fraction_mean") is not None]
        if not vals:
            self.skip(case, why)
            return None
        return statistics.fmean(vals), (statistics.stdev(vals) if len(vals) > 1 else None), vals

    def field(self, case, seed):
        path = self.dir / case / f"seed{seed}" / "field.csv"
        if not (self.dir / case / f"seed{seed}" / "run.json").is_file() or not path.is_file():
            return None
        with open(path, newline="") as fh:
            return list(csv.DictReader(fh))

    def skip(self, case, why):
        line = f"skip: {case} ({why}): no complete run under {self.dir / case}"
        if line not in self.skipped:
            self.skipped.append(line)
            print(line)


def point(ax, x, p, label=None, color=None, marker="o"):
    mean, sd, vals = p
    ax.plot([x] * len(vals), vals, ".", color="0.6", ms=4, zorder=2)
    ax.errorbar([x], [mean], yerr=[sd] if sd is not None else None, fmt=marker, color=color, capsize=4,
                label=label, zorder=3)


def save(fig, path, what):
    fig.savefig(path, dpi=130)
    plt.close(fig)
    print(f"wrote {path} ({what})")


def phi_vs_omega(res, out):
    rows = [("counter_rotation/m250rpm", -250), (HEADLINE, -500), ("counter_rotation/m1000rpm", -1000)]
    diam = [("diameter/d5_m500rpm", -250, "5 mm roller at -500 rpm"),
            ("diameter/d20_m500rpm", -1000, "20 mm roller at -500 rpm")]
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    xs, ms, sds = [], [], []
    for case, w in rows:
        p = res.phi(case, "phi vs omega")
        if p:
            point(ax, w, p, color="tab:blue")
            xs.append(w), ms.append(p[0]), sds.append(p[1])
    n = len(xs)
    if xs:
        ax.plot(xs, ms, "-", color="tab:blue", label="10 mm roller (mean over seeds)")
        if all(s is not None for s in sds) and len(xs) > 1:
            ax.fill_between(xs, [m - s for m, s in zip(ms, sds)], [m + s for m, s in zip(ms, sds)],
                            color="tab:blue", alpha=0.15, label="seed-to-seed std")
    for (case, w, label), mk in zip(diam, ("s", "D")):
        p = res.phi(case, "phi vs omega, equal surface speed")
        if p:
            point(ax, w, p, label=label + " (equal surface speed)", color="tab:orange", marker=mk)
            n += 1
    if n == 0:
        plt.close(fig)
        return print("skip: phi_vs_omega.png: none of its cases has a result")
    ax.set_xlabel("omega of the 10 mm roller [rpm] (negative: counter-rotation)")
    ax.set_ylabel("packing fraction (window mean)")
    ax.set_title("v = 25 mm/s, mu = 0.8, gamma = 8 gamma0", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    fig.tight_layout()
    save(fig, out / "phi_vs_omega.png", "phi against omega")


def phi_vs_amplitude(res, out):
    rows = [("oscillation/a0.08deg_5968hz", 0.08), (OSCILLATION, 1.0), ("oscillation/a10deg_47.7hz", 10.0)]
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    got = []
    for case, a in rows:
        p = res.phi(case, "phi vs amplitude")
        if p:
            point(ax, a, p, color="tab:purple")
            got.append((a, p))
    if not got:
        plt.close(fig)
        return print("skip: phi_vs_amplitude.png: none of its cases has a result")
    ax.plot([a for a, _ in got], [p[0] for _, p in got], "-", color="tab:purple", label="oscillating roller")
    p = res.phi(HEADLINE, "the rotating reference on phi vs amplitude")
    if p:
        ax.axhspan(p[0] - (p[1] or 0), p[0] + (p[1] or 0), color="tab:blue", alpha=0.12)
        ax.axhline(p[0], color="tab:blue", lw=1, label="-500 rpm rotation (mean, seed std)")
    ax.set_xscale("log")
    ax.set_xlabel("oscillation amplitude A [deg] at 500 rpm equivalent (f = 5968, 477, 47.7 Hz)")
    ax.set_ylabel("packing fraction (window mean)")
    ax.set_title("10 mm roller, v = 25 mm/s, mu = 0.8", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize="small")
    fig.tight_layout()
    save(fig, out / "phi_vs_amplitude.png", "phi against amplitude")


def blade_vs_rollers(res, out):
    labels, ps, colors = [], [], []
    for case, c in res.cases.items():
        if c["tier"] not in (1, 2):
            continue
        p = res.phi(case, "blade vs rollers")
        if p:
            labels.append(case)
            ps.append(p)
            colors.append("tab:gray" if "blade" in case else "tab:blue" if "rpm" in case.split("/")[1]
                          and "a1deg" not in case else "tab:purple")
    if not ps:
        return print("skip: blade_vs_rollers.png: none of its cases has a result")
    fig, ax = plt.subplots(figsize=(7.5, 0.8 + 0.32 * len(ps)))
    ys = range(len(ps))
    ax.barh(ys, [p[0] for p in ps], xerr=[p[1] or 0 for p in ps], color=colors, alpha=0.8, capsize=3)
    for y, p in zip(ys, ps):
        ax.plot(p[2], [y] * len(p[2]), "k.", ms=3)
    ax.set_yticks(list(ys), labels, fontsize=8)
    ax.invert_yaxis()
    lo = min(min(p[2]) for p in ps)
    ax.set_xlim(max(0.0, lo - 0.05), max(max(p[2]) for p in ps) + 0.03)
    ax.set_xlabel("packing fraction (window mean; bar: mean over seeds, error bar: seed std, dots: seeds)")
    ax.set_title("blade (grey), rotating rollers (blue), oscillating (purple)", fontsize=10)
    ax.grid(alpha=0.3, axis="x")
    fig.tight_layout()
    save(fig, out / "blade_vs_rollers.png", "every case's phi")


def column_profile(rows):
    by_x = {}
    for r in rows:
        by_x.setdefault(float(r["x_centre_m"]), []).append(float(r["packing_fraction"]))
    xs = sorted(by_x)
    return xs, [statistics.fmean(by_x[x]) for x in xs]


def column_profiles(res, out):
    families = {}
    for case, c in res.cases.items():
        seeds = res.seeds(case)
        profiles = [column_profile(f) for f in (res.field(case, s) for s in seeds) if f]
        if not profiles:
            res.skip(case, "column profiles")
            continue
        xs = profiles[0][0]
        mean = [statistics.fmean(p[1][i] for p in profiles) for i in range(len(xs))]
        families.setdefault(c["family"], []).append((c["name"], xs, mean, len(profiles)))
    if not families:
        return print("skip: column_profiles.png: none of its cases has a result")
    n = len(families)
    cols = 2 if n > 1 else 1
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6 * cols, 2.8 * rows), squeeze=False, sharey=True)
    for ax, (fam, lines) in zip(axes.flat, families.items()):
        for name, xs, mean, k in lines:
            ax.plot([x * 1e3 for x in xs], mean, marker=".", label=f"{name} ({k} seed{'s' if k > 1 else ''})")
        ax.set_title(fam, fontsize=10)
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("column packing fraction")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="x-small")
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.tight_layout()
    save(fig, out / "column_profiles.png", "per-column profiles")


def grid(rows, key):
    xs = sorted({float(r["x_centre_m"]) for r in rows})
    ys = sorted({float(r["y_centre_m"]) for r in rows})
    z = [[math.nan] * len(xs) for _ in ys]
    for r in rows:
        z[ys.index(float(r["y_centre_m"]))][xs.index(float(r["x_centre_m"]))] = float(r[key])
    return xs, ys, z


def field_maps(res, out):
    panels = []
    for case in (HEADLINE, OSCILLATION):
        rows = res.field(case, 1)
        if rows is None:
            res.skip(case, "field map, seed 1")
            continue
        panels.append((case, grid(rows, "packing_fraction")))
    if not panels:
        return print("skip: field_maps.png: none of its cases has a result")
    vals = [v for _, (_, _, z) in panels for row in z for v in row if not math.isnan(v)]
    vmin, vmax = min(vals), max(vals)
    fig, axes = plt.subplots(1, len(panels), figsize=(6.5 * len(panels), 3.0), squeeze=False,
                             layout="constrained")
    for ax, (case, (xs, ys, z)) in zip(axes[0], panels):
        dx = xs[1] - xs[0] if len(xs) > 1 else 1e-4
        dy = ys[1] - ys[0] if len(ys) > 1 else 1e-4
        im = ax.imshow(z, origin="lower", aspect="equal", vmin=vmin, vmax=vmax, cmap="viridis",
                       extent=[(xs[0] - dx / 2) * 1e3, (xs[-1] + dx / 2) * 1e3, (ys[0] - dy / 2) * 1e3,
                               (ys[-1] + dy / 2) * 1e3])
        flat = [v for row in z for v in row if not math.isnan(v)]
        ax.set_title(f"{case}, seed 1: mean {statistics.fmean(flat):.4f}, std {statistics.pstdev(flat):.4f} "
                     "(over bins)", fontsize=9)
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
    fig.colorbar(im, ax=axes[0].tolist(), label="packing fraction", shrink=0.9)
    save(fig, out / "field_maps.png", "field maps")


def cross_sections(res, out, scratch):
    for case in (HEADLINE, OSCILLATION):
        result = Path(scratch) / case / "seed1" / "result.h5"
        if not result.is_file():
            print(f"skip: cross-section of {case}: no {result} (the particle dumps stay in the scratch folder)")
            continue
        stem = out / f"cross_section_{case.replace('/', '_')}"
        r = subprocess.run([sys.executable, str(ROOT / "tools" / "plot_cross_section.py"), str(result),
                            "-o", f"{stem}.png", "--gif", f"{stem}.gif"], capture_output=True, text=True)
        print((r.stdout + r.stderr).strip())
        if r.returncode != 0:
            print(f"skip: cross-section of {case}: tools/plot_cross_section.py exited {r.returncode}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n".join(__doc__.splitlines()[2:]))
    ap.add_argument("results", help="the results folder (tools/campaign.py --results)")
    ap.add_argument("-o", "--output", required=True, help="folder for the PNGs")
    ap.add_argument("--cases", default=None, help="case list (default RESULTS/campaign.toml)")
    ap.add_argument("--scratch", default=None, help="the runs' folder (tools/campaign.py --scratch): "
                    "cross-sections and animations from its result.h5 snapshots")
    args = ap.parse_args(argv)
    cases = Path(args.cases) if args.cases else Path(args.results) / "campaign.toml"
    if not cases.is_file():
        sys.stderr.write(f"error: no case list {cases}\n")
        return 2
    res = Results(args.results, cases)
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    for make in (phi_vs_omega, phi_vs_amplitude, blade_vs_rollers, column_profiles, field_maps):
        make(res, out)
    if args.scratch:
        cross_sections(res, out, args.scratch)
    print(f"{len(res.skipped)} case(s) skipped for want of a result")
    return 0


if __name__ == "__main__":
    sys.exit(main())
