#!/usr/bin/env python3
"""The whole headline's wall time by phase, from the status file(s) of `spreadsim run ... --status FILE`.

usage: python3 benchmarks/headline_phases.py RUN.status[.gz] [MORE.status ...]
  e.g. the two whole runs kept in benchmarks/results/full_scenes/roller_counter_rotation_seed1_whole_{b75d,25a1}/

Phases: the stages settle, piston and final_settle; the spread cut where its sleepers first exceed 40,000 (the
roller's approach, the heap at rest) and fall below 20,000 again (the roller pushes the heap), and where the
particle count last changes (the heap gone off the bed's end: the layer only). The thresholds fit the headline
(42,000 particles, freeze on); with the freeze off the spread is one phase. Wall times include any pause of the
run (subtract logged pauses yourself).
"""
import gzip
import json
import sys


def load(path):
    opener = gzip.open if path.endswith(".gz") else open
    with opener(path, "rt") as f:
        rows = [json.loads(line) for line in f if line.startswith("{")]
    return [r for r in rows if "steps" in r and "wall_s" in r]


def phase_names(rows):
    spread = [r for r in rows if r["stage"] == "spread"]
    heap0 = layer0 = None
    peak = next((i for i, r in enumerate(spread) if r["asleep"] > 40000), None)
    if peak is not None:
        heap0 = next((r["steps"] for r in spread[peak:] if r["asleep"] < 20000), None)
    if spread:
        last_n = spread[-1]["particles"]
        layer0 = next(r["steps"] for r in spread if r["particles"] == last_n)

    def name(r):
        if r["stage"] != "spread":
            return r["stage"]
        if heap0 is not None and r["steps"] < heap0:
            return "approach"
        if layer0 is not None and r["steps"] >= layer0:
            return "layer only"
        return "heap push" if heap0 is not None else "spread"

    return name


def main(paths):
    for path in paths:
        rows = load(path)
        name = phase_names(rows)
        order, acc = [], {}
        for prev, r in zip(rows, rows[1:]):
            p = name(r)
            if p not in acc:
                acc[p] = [0, 0.0]
                order.append(p)
            acc[p][0] += r["steps"] - prev["steps"]
            acc[p][1] += r["wall_s"] - prev["wall_s"]
        print(f"{path}: {rows[-1]['wall_s']:.0f} s, {rows[-1]['steps']} steps")
        for p in order:
            steps, wall = acc[p]
            print(f"  {p:<12} {steps:8d} steps {wall:7.0f} s {1000 * wall / max(steps, 1):5.2f} ms/step")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
