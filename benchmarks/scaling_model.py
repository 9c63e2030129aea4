#!/usr/bin/env python3
"""A thread-scaling model from two bench_scene runs of one checkpoint, at 1 and 2 threads.

    python3 benchmarks/scaling_model.py T1.txt T2.txt [--threads 4 8 16] [--bandwidth-gbs B --pair-bytes-per-step M]

Each device launch label of bench_scene's table is one kernel: from its times at 1 and 2 threads, t1 and t2, its
parallel fraction p follows Amdahl's law, t2 = t1 ((1 - p) + p / 2), so p = 2 (1 - t2 / t1) (clipped to [0, 1]);
the time outside launches (the serial glue: stage logic, the freeze's decisions, removals) is taken as serial.
The model's time at n threads is the sum over kernels of t1 ((1 - p) + p / n). With --bandwidth-gbs and
--pair-bytes-per-step the pair loop is also kept above its memory floor (its bytes a step over the machine's
bandwidth at n threads, taken as given: a 2-core VM cannot measure a 16-core machine's). What the model leaves out:
the gathers' and sums' cache behaviour at more threads, and imbalance of the row blocks; it is an upper bound on the
speed-up.
"""
import argparse
import re
import sys


def parse(path):
    labels, outside, steps, threads = {}, None, None, None
    with open(path) as fh:
        text = fh.read()
    m = re.search(r"(\d+) thread\(s\), stage \w+, freeze \w+, (\d+) steps", text)
    if not m:
        raise SystemExit(f"{path}: not a bench_scene output (no 'N thread(s), ... steps' line)")
    threads, steps = int(m.group(1)), int(m.group(2))
    in_table = False
    for line in text.splitlines():
        if line.startswith("kernel (device launch label)"):
            in_table = True
            continue
        if not in_table:
            continue
        if line.startswith("(outside launches)"):
            outside = float(line.split()[2])
            break
        parts = line.split()
        if len(parts) >= 5:
            labels[parts[0]] = float(parts[1])
    if outside is None:
        raise SystemExit(f"{path}: no kernel table")
    return threads, steps, labels, outside


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("one_thread")
    ap.add_argument("two_threads")
    ap.add_argument("--threads", type=int, nargs="+", default=[4, 8, 16])
    ap.add_argument("--bandwidth-gbs", type=float, nargs="+", default=None,
                    help="the machine's bandwidth at each of --threads, GB/s (one value: the same for all)")
    ap.add_argument("--pair-bytes-per-step", type=float, default=None, help="the pair loop's bytes a step")
    a = ap.parse_args()
    n1, s1, l1, o1 = parse(a.one_thread)
    n2, s2, l2, o2 = parse(a.two_threads)
    if (n1, n2) != (1, 2) or s1 != s2:
        raise SystemExit(f"need 1 and 2 threads over the same steps (got {n1} / {n2} threads, {s1} / {s2} steps)")
    rows = []
    for label, t1 in sorted(l1.items(), key=lambda kv: -kv[1]):
        t2 = l2.get(label, t1)
        p = min(1.0, max(0.0, 2.0 * (1.0 - t2 / t1))) if t1 > 0 else 0.0
        rows.append((label, t1, t2, p))
    rows.append(("(outside launches)", o1, o2, 0.0))
    total1 = sum(r[1] for r in rows)
    total2 = sum(r[2] for r in rows)
    serial = sum(r[1] * (1.0 - r[3]) for r in rows) / total1
    print(f"{a.one_thread} / {a.two_threads}: {s1} steps; measured {1e3 * total1 / s1:.3f} / {1e3 * total2 / s1:.3f} "
          f"ms a step ({total1 / total2:.2f}x on 2 threads); serial fraction at 1 thread {serial:.3f}")
    print(f"{'kernel':<34} {'t1 [s]':>8} {'t2 [s]':>8} {'p':>6}")
    for label, t1, t2, p in rows[:12]:
        print(f"{label:<34} {t1:>8.3f} {t2:>8.3f} {p:>6.3f}")
    bw = a.bandwidth_gbs
    if bw is not None and len(bw) == 1:
        bw = bw * len(a.threads)
    print(f"{'threads':>8} {'ms a step':>10} {'speed-up':>9} {'efficiency':>11}" +
          ("  (pair loop at its memory floor)" if bw else ""))
    for idx, n in enumerate(a.threads):
        t = 0.0
        floor_hit = False
        for label, t1, t2, p in rows:
            tn = t1 * ((1.0 - p) + p / n)
            if bw and a.pair_bytes_per_step and label == "contacts.pairs":
                floor = a.pair_bytes_per_step * s1 / (bw[idx] * 1e9)
                if floor > tn:
                    tn, floor_hit = floor, True
            t += tn
        print(f"{n:>8} {1e3 * t / s1:>10.3f} {total1 / t:>9.2f} {total1 / t / n:>11.2f}" +
              ("  yes" if floor_hit else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
