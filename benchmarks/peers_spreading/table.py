#!/usr/bin/python3
"""table.py OUT: the runs of peers_spreading.sh (OUT/runs.tsv: code variant np steps log time_file) as a
Markdown table: wall time of the stepping loop, particle-steps/s, per core, spreadsim's ratio to each peer at the
same thread / rank count (freeze off), and the state after the window (kinetic energy, contacts, blade force)."""
import re
import sys

out = sys.argv[1]
rows = []
for line in open(f"{out}/runs.tsv"):
    code, variant, np_, steps, log, tfile = line.rstrip("\n").split("\t")
    np_, steps = int(np_), int(steps)
    txt = open(log, errors="replace").read()
    r = {"code": code, "variant": variant, "np": np_, "steps": steps, "loop": float("nan"), "n": float("nan"),
         "ke": "", "cont": "", "fx": "", "foreign": ""}
    if code == "spreadsim":
        m = re.search(r"wall ([0-9.]+) s, ([0-9.e+]+) particle-steps/s", txt)
        n = re.search(r"steps, ([0-9]+) particles", txt)
        k = re.search(r"kinetic energy ([-0-9.e+]+) J, ([0-9]+) contacts", txt)
        f = re.search(r"tool \S+ at t = \S+ s: x = \S+ m, force on it \(([-0-9.e+]+),", txt)
        if m and n:
            r["loop"], r["n"] = float(m.group(1)), int(n.group(1))
        if k:
            r["ke"], r["cont"] = k.group(1), k.group(2)
        if f:
            r["fx"] = f.group(1)
    else:
        m = re.findall(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", txt)
        if m:
            r["loop"], r["n"] = float(m[-1][0]), int(m[-1][3])
        thermo = [ln.split() for ln in txt.splitlines() if ln.split()[:1] == [str(steps)]]
        if thermo:
            t = thermo[-1]  # step atoms ke ncont [contacts] fbx fbz ...
            r["ke"], r["cont"] = t[2], "%.0f" % float(t[3])
            r["fx"] = t[4] if code == "liggghts" else t[5]
    try:
        t = open(tfile).read()
        u = float(re.search(r"User time \(seconds\): ([0-9.]+)", t).group(1))
        s = float(re.search(r"System time \(seconds\): ([0-9.]+)", t).group(1))
        b = int(re.search(r"machine_busy_cpu_s: (-?\d+)", t).group(1))
        r["foreign"] = "%.0f" % (b - u - s)
    except (OSError, AttributeError):
        pass
    r["ps"] = r["n"] * steps / r["loop"]
    rows.append(r)

base = {}
for r in rows:
    if r["code"] == "spreadsim" and r["variant"] == "freeze off":
        base.setdefault(r["np"], []).append(r["ps"])
print("| code | variant | threads / ranks | steps | loop wall (s) | particle-steps/s | per core | spreadsim "
      "(freeze off) / this | KE at end (J) | contacts at end | force on the blade x (N) | foreign CPU (s) |")
print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
for r in rows:
    s = base.get(r["np"])
    ratio = "%.2f" % (sum(s) / len(s) / r["ps"]) if s else ""
    print(f"| {r['code']} | {r['variant']} | {r['np']} | {r['steps']} | {r['loop']:.2f} | {r['ps']:.3g} | "
          f"{r['ps'] / r['np']:.3g} | {ratio} | {r['ke']} | {r['cont']} | {r['fx']} | {r['foreign']} |")
