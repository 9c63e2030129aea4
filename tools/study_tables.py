#!/usr/bin/python3
"""The campaign's tables from results/, in one command: the study's table, the error budget and the fidelity knobs.

    /usr/bin/python3 tools/study_tables.py [--results results] [--bin build/spreadsim] [--update results/README.md]

From results/FAMILY/CASE/seedK/{summary.json, run.json} (tools/campaign.py's folders; a seed counts once its
run.json exists) and results/campaign.toml:
  cases     one row per tier-1 and tier-2 case: phi mean and std (each the mean over the seeds, +- the seed-to-seed
            standard deviation with two seeds or more), H, the powder laid per area, phi under the other
            bin-height readings (subbin_max / surface_mean / centre_max), particles off the bed's end and on the
            tool, the free pile at the window's end (and its multiple of the margin's need), the wall time, the
            build's commit;
  budget    the error budget on the -500 rpm case: each budget case paired by seed with counter_rotation/m500rpm
            (the change of phi mean and std, the mean over the shared seeds +- its standard error, and the cost
            ratio of the wall times), and the metric-only rows from the -500 rpm layers (layer.h5) by
            `spreadsim measure` (--bin): the exact method, the window shifted by +1 and -1 mm, and the other
            bin-height readings of the same runs;
  fidelity  the fidelity knobs (tier "fidelity" and budget/dt_x0.5), paired the same way, with H and the powder
            laid.
A case or seed without a result reads "not yet run on the campaign build"; nothing is made up. Printed as
Markdown; with --update, each table replaces the lines between `<!-- table:NAME -->` and `<!-- /table:NAME -->`
in the file given. The measured layers are written to results/.../seedK/measure/<name>.json (the run's files
are never touched) and reused when there.
"""
import argparse
import json
import math
import statistics
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HEADLINE = "counter_rotation/m500rpm"
NOT_RUN = "not yet run on the campaign build"
READINGS = ("subbin_max", "surface_mean", "centre_max")
# The metric-only rows: name, what it is, the `measure --set` arguments.
MEASURED = [("exact_method", "exact method instead of 2.5 um voxels", ["packing.method=exact"]),
            ("window_plus1mm", "window shifted by +1 mm (4 to 9 mm)", ["packing.window_start=4 mm"]),
            ("window_minus1mm", "window shifted by -1 mm (2 to 7 mm)", ["packing.window_start=2 mm"])]


def case_id(c):
    return f"{c['family']}/{c['name']}"


class Results:
    def __init__(self, results_dir, cases_file):
        self.dir = Path(results_dir)
        with open(cases_file, "rb") as fh:
            self.cases = tomllib.load(fh)["case"]

    def seeds(self, case):
        """{seed: (summary, run record)} of the case's finished seeds."""
        out = {}
        for d in sorted((self.dir / case).glob("seed*")):
            if (d / "run.json").is_file() and (d / "summary.json").is_file() and d.name[4:].isdigit():
                out[int(d.name[4:])] = (json.loads((d / "summary.json").read_text()),
                                        json.loads((d / "run.json").read_text()))
        return out


def mean_sd(values):
    """'m' for one value, 'm +- sd' for more (sd the seed-to-seed standard deviation)."""
    values = [v for v in values if v is not None]
    if not values:
        return None, None
    return statistics.fmean(values), (statistics.stdev(values) if len(values) > 1 else None)


def fmt(m, sd, scale=1.0, digits=4):
    if m is None:
        return ""
    text = f"{m * scale:.{digits}f}"
    return text + (f" +- {sd * scale:.{digits}f}" if sd is not None else "")


def seed_text(seeds):
    s = sorted(seeds)
    if not s:
        return ""
    if s == list(range(s[0], s[-1] + 1)) and len(s) > 1:
        return f"{s[0]}-{s[-1]}"
    return ", ".join(map(str, s))


def cases_table(res):
    rows = ["| tier | case | seeds | phi mean | phi std | H [um] | laid [um] | other readings (phi) | "
            "off the end / on the tool | pile [mm^3] (x need) | wall [min] | commit |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in res.cases:
        if c["tier"] not in (1, 2):
            continue
        s = res.seeds(case_id(c))
        if not s:
            rows.append(f"| {c['tier']} | {case_id(c)} | {seed_text(c['seeds'])} | {NOT_RUN} | | | | | | | | |")
            continue
        summ = [v[0] for v in s.values()]
        runs = [v[1] for v in s.values()]
        get = lambda key: [x.get(key) for x in summ]  # noqa: E731
        phi, phi_std = mean_sd(get("packing_fraction_mean")), mean_sd(get("packing_fraction_std"))
        h, laid = mean_sd(get("mean_layer_height_m")), mean_sd(get("mean_effective_depth_m"))
        others = " / ".join(fmt(mean_sd(get(f"packing_fraction_mean_{r}"))[0], None) for r in READINGS)
        off = mean_sd(get("ejected_bed_end"))[0]
        tool = mean_sd(get("excluded_on_tool"))[0]
        pile = mean_sd(get("pile_solid_volume_m3"))
        need = mean_sd(get("pile_needed_volume_m3"))[0]
        ratio = f" ({pile[0] / need:.1f}x)" if pile[0] is not None and need else ""
        wall = mean_sd(get("wall_time_s"))
        commits = sorted({(r.get("commit") or "")[:7] for r in runs})
        rows.append(f"| {c['tier']} | {case_id(c)} | {seed_text(s)} | {fmt(*phi)} | {fmt(*phi_std)} | "
                    f"{fmt(*h, 1e6, 1)} | {fmt(*laid, 1e6, 1)} | {others} | {off:.0f} / {tool:.0f} | "
                    f"{fmt(*pile, 1e9, 3)}{ratio} | {fmt(*wall, 1 / 60, 0)} | {', '.join(commits)} |")
    return "\n".join(rows)


def paired(base, other, key):
    """(mean difference over the shared seeds, its standard error or None, the seeds)."""
    shared = sorted(set(base) & set(other))
    d = [other[k][0].get(key) - base[k][0].get(key) for k in shared
         if other[k][0].get(key) is not None and base[k][0].get(key) is not None]
    if not d:
        return None, None, shared
    se = statistics.stdev(d) / math.sqrt(len(d)) if len(d) > 1 else None
    return statistics.fmean(d), se, shared


def change_text(m, se, seeds, scale=1.0, digits=4):
    if m is None:
        return NOT_RUN
    text = f"{m * scale:+.{digits}f}" + (f" +- {se * scale:.{digits}f}" if se is not None else "")
    return text + (f" (seeds {seed_text(seeds)})" if len(seeds) > 1 else f" (seed {seeds[0]})")


def cost_ratio(base, other):
    shared = sorted(set(base) & set(other))
    r = [other[k][0]["wall_time_s"] / base[k][0]["wall_time_s"] for k in shared
         if other[k][0].get("wall_time_s") and base[k][0].get("wall_time_s")]
    return f"{statistics.fmean(r):.2f}" if r else ""


def measured(res, binary, seeds, name, sets):
    """{seed: (measure's JSON, None)} for the headline's seeds with a layer.h5; measured once, then reused."""
    out = {}
    for k in seeds:
        d = res.dir / HEADLINE / f"seed{k}"
        target = d / "measure" / f"{name}.json"
        if not target.is_file() and binary and (d / "layer.h5").is_file():
            target.parent.mkdir(exist_ok=True)
            argv = [str(binary), "measure", str(d / "layer.h5"), "--out", str(target)]
            for s in sets:
                argv += ["--set", s]
            r = subprocess.run(argv, capture_output=True, text=True)
            if r.returncode != 0:
                raise SystemExit(f"study_tables: {' '.join(argv)} failed:\n{r.stderr}")
            target.with_suffix(".h5").unlink(missing_ok=True)  # the field; the JSON holds the numbers
        if target.is_file():
            out[k] = (json.loads(target.read_text()), None)
    return out


def budget_table(res, binary):
    base = res.seeds(HEADLINE)
    rows = ["| change | case | phi mean change | phi std change | cost ratio |", "|---|---|---|---|---|"]
    for c in res.cases:
        if c["tier"] != "budget":
            continue
        other = res.seeds(case_id(c))
        m, se, sh = paired(base, other, "packing_fraction_mean")
        ms, ses, _ = paired(base, other, "packing_fraction_std")
        rows.append(f"| {c['what']} | {case_id(c)} | {change_text(m, se, sh)} | "
                    f"{change_text(ms, ses, sh) if m is not None else ''} | {cost_ratio(base, other)} |")
    for name, what, sets in MEASURED:
        other = measured(res, binary, sorted(base), name, sets)
        # (measure's JSON has the summary's keys: the runs' own layers pair with it as they are)
        m, se, sh = paired(base, other, "packing_fraction_mean")
        ms, ses, _ = paired(base, other, "packing_fraction_std")
        rows.append(f"| {what} | `measure` on the {HEADLINE} layers | {change_text(m, se, sh)} | "
                    f"{change_text(ms, ses, sh) if m is not None else ''} | (no run) |")
    for r in READINGS:
        reading = {k: ({"packing_fraction_mean": v[0].get(f"packing_fraction_mean_{r}")}, None)
                   for k, v in base.items()}
        m, se, sh = paired(base, reading, "packing_fraction_mean")
        rows.append(f"| bin-height reading {r} instead of max | the {HEADLINE} runs' own readings | "
                    f"{change_text(m, se, sh)} | | (no run) |")
    return "\n".join(rows)


def fidelity_table(res):
    base = res.seeds(HEADLINE)
    rows = ["| knob | case | phi mean change | phi std change | H change [um] | laid change [um] | cost ratio |",
            "|---|---|---|---|---|---|---|"]
    knobs = [c for c in res.cases if c["tier"] == "fidelity"]
    knobs += [c for c in res.cases if c["tier"] == "budget" and c["name"] == "dt_x0.5"]
    for c in knobs:
        other = res.seeds(case_id(c))
        m, se, sh = paired(base, other, "packing_fraction_mean")
        if m is None:
            rows.append(f"| {c['what']} | {case_id(c)} | {NOT_RUN} | | | | |")
            continue
        cells = [change_text(*paired(base, other, key)[:2], sh, scale, digits)
                 for key, scale, digits in (("packing_fraction_std", 1.0, 4), ("mean_layer_height_m", 1e6, 2),
                                            ("mean_effective_depth_m", 1e6, 2))]
        rows.append(f"| {c['what']} | {case_id(c)} | {change_text(m, se, sh)} | {' | '.join(cells)} | "
                    f"{cost_ratio(base, other)} |")
    return "\n".join(rows)


def update(path, tables):
    text = Path(path).read_text()
    for name, body in tables.items():
        start, end = f"<!-- table:{name} -->", f"<!-- /table:{name} -->"
        a, b = text.find(start), text.find(end)
        if a < 0 or b < a:
            raise SystemExit(f"study_tables: {path} has no {start} ... {end} block")
        text = text[:a + len(start)] + "\n" + body + "\n" + text[b:]
    Path(path).write_text(text)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--results", default=str(ROOT / "results"))
    ap.add_argument("--cases", default=None, help="the case list (default RESULTS/campaign.toml)")
    ap.add_argument("--bin", default=None, help="spreadsim, for the metric-only rows (`spreadsim measure`)")
    ap.add_argument("--update", default=None, help="a Markdown file whose table blocks are replaced")
    a = ap.parse_args(argv)
    res = Results(a.results, a.cases or Path(a.results) / "campaign.toml")
    tables = {"cases": cases_table(res), "budget": budget_table(res, a.bin), "fidelity": fidelity_table(res)}
    if a.update:
        update(a.update, tables)
    else:
        for name, body in tables.items():
            print(f"## {name}\n{body}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
