#!/usr/bin/python3
"""Print what a spreadsim result says about its layer, beyond the mean: the per-column profile along the spread
direction (/field/column_*), the starvation and pile decision, where every particle of the scene went (the
/summary accounting), and where the particles kept in the domain lie along x (/particles/final).

    /usr/bin/python3 tools/layer_report.py out/roller_counter_rotation/result.h5

Reads only; works on complete and incomplete results (a run stopped by a signal or walltime writes one too).
"""
import argparse
import sys

import h5py
import numpy as np


def summary(f):
    out = {}
    if "summary" in f:
        for k, v in f["summary"].attrs.items():
            out[k] = v.decode("utf-8", "replace") if isinstance(v, bytes) else v
    return out


def tool_engagement(tools, thresholds_n=(1e-7, 1e-5)):
    """For each body that travels in x (a spreading tool): where it is at the end, where the powder's force on it
    first passed each threshold (it met the pile), and so how far it has worked the pile."""
    for name in tools:
        g = tools[name]
        if "position_m" not in g or "force_n" not in g or len(g["time_s"]) < 2:
            continue
        x = g["position_m"][()].reshape(-1, 3)[:, 0]
        if x.max() - x.min() < 1e-3:  # still bodies and the piston (it moves in z)
            continue
        t = g["time_s"][()]
        force = np.linalg.norm(g["force_n"][()].reshape(-1, 3), axis=1)
        print(f"tool {name}: at x = {1e3 * x[-1]:.3f} mm at t = {t[-1]:.4f} s (its reference point: a roller's axis)")
        for threshold in thresholds_n:
            hit = np.nonzero(force > threshold)[0]
            if len(hit) == 0:
                print(f"  force never above {threshold:g} N")
                continue
            k = hit[0]
            print(f"  force first above {threshold:g} N at x = {1e3 * x[k]:.3f} mm, t = {t[k]:.4f} s: "
                  f"worked the pile for {1e3 * (x[-1] - x[k]):.2f} mm since")
        tail = force[int(0.9 * len(force)):]
        print(f"  force over the last 10 % of the series: mean {tail.mean():.3g} N, at most {force.max():.3g} N")


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("result", help="result.h5 of a run")
    ap.add_argument("--bin-mm", type=float, default=1.0, help="x bins of the particle census, mm (default 1)")
    a = ap.parse_args(argv)
    with h5py.File(a.result, "r") as f:
        s = summary(f)
        print(f"scene {s.get('scene_name', '?')}: complete {s.get('complete', '?')}, stage {s.get('stage', '?')}, "
              f"t = {s.get('simulated_time_s', float('nan')):.4f} s, {s.get('steps', '?')} steps, "
              f"settle ended by {s.get('settle_ended_by', '?')}")
        print(f"layer: phi {s.get('packing_fraction_mean', float('nan')):.4f} +- "
              f"{s.get('packing_fraction_std', float('nan')):.4f}, H {1e6 * s.get('mean_layer_height_m', float('nan')):.1f} um, "
              f"empty bins {s.get('empty_bin_fraction', float('nan')):.3f}")
        print(f"starved {s.get('layer_starved', '?')} (from x = {1e3 * s.get('layer_starved_from_x_m', float('nan')):.2f} mm; "
              f"first thin column at {1e3 * s.get('layer_thin_from_x_m', float('nan')):.2f} mm), "
              f"pile exhausted {s.get('pile_exhausted', '?')} (checked {s.get('pile_checked', '?')})")
        if s.get("settle_ended_by") == "max_time":
            if s.get("settle_criterion") == "speed_rms":
                threshold = f"stages.settle_speed_rms {1e3 * s.get('settle_speed_rms_threshold_m_s', float('nan')):.3g} mm/s"
            else:
                threshold = f"stages.settle_kinetic_energy {s.get('settle_kinetic_energy_threshold_j', float('nan')):.3g} J"
            print(f"warning: the settle ended at its time limit, not by its criterion (kinetic energy "
                  f"{s.get('settle_end_kinetic_energy_j', float('nan')):.3g} J, rms speed "
                  f"{1e3 * s.get('settle_end_speed_rms_m_s', float('nan')):.3g} mm/s; {threshold})")
        if int(s.get("tool_count", 0)) > 0 and not s.get("tool_passed_window", True):
            print("warning: the tool had not passed the window's end: the layer fields describe powder it has not spread")
        initial = int(s.get("particles_initial", 0))
        kept = int(s.get("particles", 0))
        print(f"particles: {initial} asked for, {kept} in the domain, ejected {s.get('ejected_particles', 0)} "
              f"(bed end {s.get('ejected_bed_end', 0)}, top {s.get('ejected_top', 0)}, behind the reservoir {s.get('ejected_behind_reservoir', 0)}, "
              f"other {s.get('ejected_other', 0)}); "
              f"in the window {s.get('particles_in_window', '?')}, left out of the layer: on the tool "
              f"{s.get('excluded_on_tool', 0)}, detached {s.get('excluded_detached', 0)}")
        missing = initial - kept - int(s.get("ejected_particles", 0))
        print(f"  unaccounted: {missing}" + ("" if missing == 0 else "  <-- particles lost without a cause"))
        if "removed/cause" in f:
            rm = f["removed"]
            names = rm.attrs.get("cause_names", "bed_end,top,other")
            names = (names.decode() if isinstance(names, bytes) else str(names)).split(",")
            cause = rm["cause"][()]
            pos = rm["position_m"][()].reshape(-1, 3) if len(cause) else np.zeros((0, 3))
            t = rm["time_s"][()]
            note = "" if int(rm.attrs.get("complete", 1)) else " (the log misses removals made before a resume by an older build)"
            print(f"  removals logged: {len(cause)}{note}")
            for k, name in enumerate(names):
                sel = cause == k
                if not sel.any():
                    continue
                p = pos[sel] * 1e3
                print(f"    {name:16s} {int(sel.sum()):6d}: x {p[:, 0].min():.3f} .. {p[:, 0].max():.3f} mm, "
                      f"z {p[:, 2].min():.3f} .. {p[:, 2].max():.3f} mm, t {t[sel].min():.4f} .. {t[sel].max():.4f} s")
        print(f"overlap: max {s.get('overlap_max', float('nan')):.3f} of the smaller radius, 99.9th pct "
              f"{s.get('overlap_p999', float('nan')):.3f}, above 0.2: {s.get('overlap_above_0_2', '?')}, "
              f"deepest over the run {s.get('overlap_max_run', float('nan')):.3f}")
        if "tools" in f:
            tool_engagement(f["tools"])
        if "field/column_packing_fraction" in f:
            x = f["field/column_x_centre_m"][()]
            phi = f["field/column_packing_fraction"][()]
            h = f["field/column_layer_height_m"][()]
            depth = f["field/column_effective_depth_m"][()]
            print("\nper-column profile (x centre mm, phi, h um, effective depth um):")
            for xi, p, hi, di in zip(x, phi, h, depth):
                bar = "#" * int(round(40 * min(max(p, 0.0), 1.0)))
                print(f"  {1e3 * xi:7.2f}  {p:6.3f}  {1e6 * hi:7.1f}  {1e6 * di:7.1f}  {bar}")
        if "particles/final/position" in f:
            pos = f["particles/final/position"][()]
            r = f["particles/final/radius"][()]
            edges = np.arange(np.floor(pos[:, 0].min() * 1e3 / a.bin_mm) * a.bin_mm,
                              pos[:, 0].max() * 1e3 + a.bin_mm, a.bin_mm)
            counts, _ = np.histogram(pos[:, 0] * 1e3, edges)
            vol, _ = np.histogram(pos[:, 0] * 1e3, edges, weights=4.0 / 3.0 * np.pi * r ** 3)
            print(f"\nparticles along x ({a.bin_mm:g} mm bins: count, solid volume mm^3, top z mm):")
            for lo, c, v in zip(edges[:-1], counts, vol):
                if c == 0:
                    continue
                sel = (pos[:, 0] * 1e3 >= lo) & (pos[:, 0] * 1e3 < lo + a.bin_mm)
                print(f"  [{lo:6.1f}, {lo + a.bin_mm:6.1f})  {c:6d}  {v * 1e9:8.4f}  {pos[sel, 2].max() * 1e3:6.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
