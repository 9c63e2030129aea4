#!/usr/bin/python3
"""The free pile ahead of the tool over a run, from its snapshots, and the layer each stretch of the window got:
whether the layer changes as the pile runs down (scenes/README.md, "The particle count of the roller scenes").

For every snapshot of DIR/result.h5: the time, the tool's contact line (its centre's x, as the run's own pile
check takes it) and the free pile, the particles of the layer (the snapshot's in_layer_tool_and_detached flags:
on the bed, not on the tool, not detached) ahead of that line, with their solid volume and its multiple of the
run's pile_needed_volume_m3. Then, for the field's columns grouped into stretches of --stretch along x: the free
pile when the contact line passed the stretch's start and its end (linear in x between the snapshots around),
the stretch's mean packing fraction and powder laid per area (/field/column_packing_fraction and
column_effective_depth_m).

    /usr/bin/python3 tools/pile_history.py results/oscillation/a1deg_477hz/seed1/result.h5
    /usr/bin/python3 tools/pile_history.py DIR/result.h5 --stretch 1 --json pile.json

Needs snapshots (output.snapshot_interval) that carry the layer flags and the bodies' poses (results of
2026-12-25 and later). Reads only.
"""
import argparse
import json
import sys

import h5py
import numpy as np

# The bodies every scene's set-up makes (runtime/setup); the tools are the others.
SETUP_BODIES = {"substrate", "piston", "fill_front", "fill_rear", "reservoir_rear_wall", "reservoir_front_wall"}


def pick_tool(f, name):
    bodies = list(f["snapshots"][snapshot_keys(f)[0]]["bodies"].keys())
    if name:
        if name not in bodies:
            sys.exit(f"no body {name!r} in the snapshots (bodies: {', '.join(bodies)})")
        return name
    tools = [b for b in bodies if b not in SETUP_BODIES]
    if len(tools) != 1:
        sys.exit(f"name the tool with --tool (bodies: {', '.join(bodies)})")
    return tools[0]


def snapshot_keys(f):
    if "snapshots" not in f or len(f["snapshots"]) == 0:
        sys.exit("the result has no snapshots (run it with output.snapshot_interval)")
    return sorted(f["snapshots"].keys(), key=int)


def pile_series(f, tool):
    """Per snapshot: (time, contact x, free-pile particles, free-pile solid volume)."""
    rows = []
    for k in snapshot_keys(f):
        g = f["snapshots"][k]
        if "in_layer_tool_and_detached" not in g or "bodies" not in g:
            sys.exit(f"snapshot {k} has no layer flags or body poses (a result older than 2026-12-25)")
        x_contact = float(g["bodies"][tool]["centre_m"][0])
        x = g["position"][:, 0]
        r = g["radius"][()]
        ahead = (g["in_layer_tool_and_detached"][()] != 0) & (x > x_contact)
        rows.append((float(g.attrs["time_s"]), x_contact, int(ahead.sum()),
                     float(np.sum(4.0 / 3.0 * np.pi * r[ahead] ** 3))))
    return rows


def pile_at(series, x):
    """The free pile's volume when the contact line was at x: linear between the snapshots around (the line
    moves forward); None outside the snapshots' reach."""
    xs = np.array([s[1] for s in series])
    vs = np.array([s[3] for s in series])
    order = np.argsort(xs, kind="stable")
    xs, vs = xs[order], vs[order]
    if x < xs[0] or x > xs[-1]:
        return None
    return float(np.interp(x, xs, vs))


def stretches(f, series, width_m, need):
    x_col = f["field"]["column_x_centre_m"][()]
    phi = f["field"]["column_packing_fraction"][()]
    laid = f["field"]["column_effective_depth_m"][()]
    bin_m = float(f["field"].attrs["bin_size_m"])
    per = max(1, int(round(width_m / bin_m)))
    out = []
    for a in range(0, len(x_col) - per + 1, per):
        x0, x1 = x_col[a] - 0.5 * bin_m, x_col[a + per - 1] + 0.5 * bin_m
        p0, p1 = pile_at(series, x0), pile_at(series, x1)
        out.append({"x_start_m": float(x0), "x_end_m": float(x1),
                    "pile_start_m3": p0, "pile_end_m3": p1,
                    "pile_start_x_need": p0 / need if p0 is not None and need > 0 else None,
                    "pile_end_x_need": p1 / need if p1 is not None and need > 0 else None,
                    "packing_fraction": float(np.mean(phi[a:a + per])),
                    "powder_laid_m": float(np.mean(laid[a:a + per]))})
    return out


def fmt(v, spec):
    return "-" if v is None else format(v, spec)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("result", help="DIR/result.h5 of a run with snapshots")
    ap.add_argument("--tool", help="the tool's body name (default: the one body that is not the set-up's)")
    ap.add_argument("--stretch", type=float, default=0.5, help="stretch of the window along x [mm] (0.5)")
    ap.add_argument("--json", help="also write the series and the stretches here")
    a = ap.parse_args()
    with h5py.File(a.result, "r") as f:
        tool = pick_tool(f, a.tool)
        need = float(f["summary"].attrs["pile_needed_volume_m3"])
        series = pile_series(f, tool)
        rows = stretches(f, series, a.stretch * 1e-3, need)
    print(f"{a.result}: tool {tool}, the margin's need {need * 1e9:.4f} mm^3")
    print("| t [s] | contact x [mm] | free pile: particles | mm^3 | x the need |")
    print("|---:|---:|---:|---:|---:|")
    for t, x, n, v in series:
        print(f"| {t:.3f} | {x * 1e3:.3f} | {n} | {v * 1e9:.4f} | {v / need:.2f} |" if need > 0 else
              f"| {t:.3f} | {x * 1e3:.3f} | {n} | {v * 1e9:.4f} | - |")
    print()
    print("| stretch (x) [mm] | free pile when the line passed (x the need) | phi | laid [um] |")
    print("|---|---|---:|---:|")
    for s in rows:
        print(f"| {s['x_start_m'] * 1e3:.1f}-{s['x_end_m'] * 1e3:.1f} | {fmt(s['pile_start_x_need'], '.1f')}x -> "
              f"{fmt(s['pile_end_x_need'], '.1f')}x | {s['packing_fraction']:.4f} | {s['powder_laid_m'] * 1e6:.2f} |")
    if a.json:
        with open(a.json, "w") as out:
            json.dump({"result": a.result, "tool": tool, "pile_needed_volume_m3": need,
                       "series": [{"time_s": t, "contact_x_m": x, "particles": n, "solid_volume_m3": v}
                                  for t, x, n, v in series],
                       "stretches": rows}, out, indent=1)


if __name__ == "__main__":
    main()
