#!/usr/bin/env python3
"""The study's campaign as a resumable queue: runs results/campaign.toml's cases one at a time.

    python3 tools/campaign.py                      # every case and seed not yet done, in the list's order
    python3 tools/campaign.py --tier 1             # a subset: --tier T, --case FAMILY/NAME (or NAME), --seed K
    python3 tools/campaign.py --list               # the cases, their state and their commands; runs nothing
    python3 tools/campaign.py --check              # `spreadsim check` on every selected case; runs nothing

Each case and seed runs as `spreadsim run SCENE --set ... --set scene.seed=K --out SCRATCH/FAMILY/NAME/seedK
--threads N --checkpoint-every wall:10m --status .../status.jsonl` (the particle dumps, result.h5 and
checkpoint.h5, stay in the scratch directory, outside the repository). A case with a checkpoint and no
COMPLETE continues with `spreadsim run --resume`. A case is done only when spreadsim exits 0 and leaves
COMPLETE: then results/FAMILY/NAME/seedK/ gets summary.json, field.csv (tools/field_csv.py), layer.h5 (when
the run wrote one) and run.json (every command run for it, with the commit and dirty flag of the binary's source
tree, the binary's sha256, the machine, the threads and the wall times). Exit 4 (a signal or a pause: stopped,
resumable) stops the queue; run it again to go on. Any other exit fails the case: results/.../failed.json
records the exit code and the message, and the case is not run again unless --retry-failed is given.
SIGTERM or SIGINT to this script stops the running case cleanly (it checkpoints) and ends the queue.

Only the standard library (tools/field_csv.py, run as a child, needs h5py).
Exit status: 0 all selected cases done, 4 stopped, 1 a case failed, 2 bad input (the case list, the options).
"""
import argparse
import datetime
import fcntl
import hashlib
import json
import os
import platform
import shlex
import shutil
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_STOPPED = 0, 1, 2, 4
TIERS = (1, 2, "budget", "fidelity")


class BadInput(Exception):
    pass


# ---- the case list ----

def load_cases(path):
    try:
        with open(path, "rb") as fh:
            doc = tomllib.load(fh)
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise BadInput(f"{path}: {e}")
    cases, seen = [], set()
    for i, c in enumerate(doc.get("case", [])):
        where = f"{path}: case {i + 1}"
        for key in ("tier", "family", "name", "scene", "seeds"):
            if key not in c:
                raise BadInput(f"{where}: missing '{key}'")
        where = f"{path}: case {c['family']}/{c['name']}"
        unknown = set(c) - {"tier", "family", "name", "scene", "set", "seeds", "what", "snapshot_interval",
                            "snapshot_seeds"}
        if unknown:
            raise BadInput(f"{where}: unknown key(s) {', '.join(sorted(unknown))}")
        if c["tier"] not in TIERS:
            raise BadInput(f"{where}: tier {c['tier']!r} (allowed: 1, 2, \"budget\", \"fidelity\")")
        for key in ("family", "name"):
            v = c[key]
            if not isinstance(v, str) or not v or "/" in v or v.startswith(".") or " " in v:
                raise BadInput(f"{where}: {key} {v!r} must be a plain folder name")
        if (c["family"], c["name"]) in seen:
            raise BadInput(f"{where}: listed twice")
        seen.add((c["family"], c["name"]))
        sets = c.get("set", [])
        if not isinstance(sets, list) or not all(isinstance(s, str) and "=" in s for s in sets):
            raise BadInput(f"{where}: set must be a list of \"KEY=VALUE\" strings")
        seeds = c["seeds"]
        if not isinstance(seeds, list) or not seeds or not all(isinstance(s, int) and s >= 0 for s in seeds):
            raise BadInput(f"{where}: seeds must be a non-empty list of integers >= 0")
        snap_seeds = c.get("snapshot_seeds", seeds if "snapshot_interval" in c else [])
        if snap_seeds and "snapshot_interval" not in c:
            raise BadInput(f"{where}: snapshot_seeds without snapshot_interval")
        if not (ROOT / c["scene"]).is_file():
            raise BadInput(f"{where}: no scene file {c['scene']}")
        cases.append({"tier": c["tier"], "family": c["family"], "name": c["name"], "scene": c["scene"],
                      "set": sets, "seeds": seeds, "what": c.get("what", ""),
                      "snapshot_interval": c.get("snapshot_interval"), "snapshot_seeds": snap_seeds})
    if not cases:
        raise BadInput(f"{path}: no [[case]]")
    return cases


def case_id(c):
    return f"{c['family']}/{c['name']}"


def parse_tier(text):
    return int(text) if text.isdigit() else text


def select(cases, tiers, names, seeds):
    """(case, seed) pairs in the list's order. A --seed outside a case's seeds runs only for a case --case names."""
    chosen = cases
    named = set()
    if names:
        chosen = []
        for n in names:
            hits = [c for c in cases if case_id(c) == n] or [c for c in cases if c["name"] == n]
            if not hits:
                raise BadInput(f"--case {n}: no such case (see --list)")
            if len(hits) > 1:
                raise BadInput(f"--case {n}: ambiguous, give FAMILY/NAME: {', '.join(map(case_id, hits))}")
            named.add(case_id(hits[0]))
        chosen = [c for c in cases if case_id(c) in named]
    if tiers:
        chosen = [c for c in chosen if c["tier"] in tiers]
    pairs = []
    for c in chosen:
        for s in (seeds if seeds else c["seeds"]):
            if s in c["seeds"] or case_id(c) in named:
                pairs.append((c, s))
    return pairs


def overrides(c, seed):
    sets = list(c["set"]) + [f"scene.seed={seed}"]
    if c["snapshot_interval"] and seed in c["snapshot_seeds"]:
        sets.append(f"output.snapshot_interval={c['snapshot_interval']}")
    return sets


# ---- where things go, and what a case's state is ----

def result_dir(results, c, seed):
    return Path(results) / c["family"] / c["name"] / f"seed{seed}"


def scratch_dir(scratch, c, seed):
    return Path(scratch) / c["family"] / c["name"] / f"seed{seed}"


def state(results, scratch, c, seed):
    rd, sd = result_dir(results, c, seed), scratch_dir(scratch, c, seed)
    if (rd / "run.json").is_file():
        return "done"
    if (rd / "failed.json").is_file():
        return "failed"
    if (sd / "COMPLETE").is_file():
        return "complete, not collected"
    if (sd / "checkpoint.h5").is_file():
        return "resumable"
    return "not started"


def run_argv(binary, c, seed, out, threads, cadence):
    argv = [str(binary), "run", c["scene"]]
    for s in overrides(c, seed):
        argv += ["--set", s]
    return argv + ["--out", str(out), "--threads", str(threads), "--checkpoint-every", cadence,
                   "--status", str(out / "status.jsonl")]


def resume_argv(binary, c, out, threads, cadence):
    # SCENE with --resume: spreadsim refuses a checkpoint of another scene file.
    return [str(binary), "run", c["scene"], "--resume", str(out), "--threads", str(threads),
            "--checkpoint-every", cadence, "--status", str(out / "status.jsonl")]


# ---- provenance: the binary's source tree, the machine ----

def source_tree(binary):
    """The source folder of the build holding BINARY (its CMakeCache.txt), else this repository."""
    cache = Path(binary).resolve().parent / "CMakeCache.txt"
    try:
        for line in cache.read_text().splitlines():
            if line.startswith("CMAKE_HOME_DIRECTORY:"):
                return Path(line.split("=", 1)[1])
    except OSError:
        pass
    return ROOT


def git(tree, *args):
    r = subprocess.run(["git", "-C", str(tree), *args], capture_output=True, text=True)
    return r.stdout.strip() if r.returncode == 0 else None


def provenance(binary):
    tree = source_tree(binary)
    status = git(tree, "status", "--porcelain", "--untracked-files=no")
    h = hashlib.sha256()
    with open(binary, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    st = os.stat(binary)
    return {"source_tree": str(tree), "commit": git(tree, "rev-parse", "HEAD"),
            "dirty": None if status is None else bool(status),
            "binary": str(Path(binary).resolve()), "binary_sha256": h.hexdigest(),
            "binary_mtime_utc": utc(st.st_mtime), "version": first_line([str(binary), "--version"])}


def first_line(argv):
    try:
        r = subprocess.run(argv, capture_output=True, text=True, timeout=60)
        return (r.stdout or r.stderr).strip().splitlines()[0]
    except (OSError, subprocess.SubprocessError, IndexError):
        return None


def machine():
    model = None
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = None
    try:
        for line in open("/proc/meminfo"):
            if line.startswith("MemTotal:"):
                mem = int(line.split()[1]) * 1024
                break
    except OSError:
        pass
    return {"cpu_model": model or platform.processor() or None, "cores": os.cpu_count(),
            "memory_bytes": mem, "hostname": platform.node(), "system": platform.platform()}


def utc(t=None):
    return datetime.datetime.fromtimestamp(time.time() if t is None else t, datetime.timezone.utc).strftime(
        "%Y-%m-%dT%H:%M:%SZ")


# ---- running one case ----

class Stop:
    """SIGTERM/SIGINT/SIGHUP: the running spreadsim gets one SIGTERM (it checkpoints), the queue ends."""

    def __init__(self):
        self.requested = False
        self.child = None
        for s in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
            signal.signal(s, self.handle)

    def handle(self, signum, frame):
        if not self.requested and self.child is not None and self.child.poll() is None:
            self.child.send_signal(signal.SIGTERM)
        self.requested = True


def read_json(path, default):
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return default


def write_json(path, obj):
    tmp = Path(str(path) + ".tmp")
    tmp.write_text(json.dumps(obj, indent=2) + "\n")
    os.replace(tmp, path)


def error_message(log_path, lines=6):
    """The log's lines that say what went wrong (error, failure, warning), else its last lines."""
    try:
        text = Path(log_path).read_text(errors="replace").splitlines()
    except OSError:
        return ""
    hits = [l for l in text if any(w in l.lower() for w in ("error", "failure", "failed", "exception"))]
    return "\n".join((hits or text)[-lines:])


def run_case(c, seed, args, prov, stop):
    sd = scratch_dir(args.scratch, c, seed)
    rd = result_dir(args.results, c, seed)
    sd.mkdir(parents=True, exist_ok=True)
    attempts_path = sd / "attempts.json"
    attempts = read_json(attempts_path, {"case": case_id(c), "seed": seed, "set": overrides(c, seed),
                                         "segments": []})
    if attempts.get("set") != overrides(c, seed) and (sd / "checkpoint.h5").is_file():
        return fail(c, seed, args, prov, attempts, None,
                    f"the checkpoint in {sd} was made with other overrides ({attempts.get('set')}); remove {sd} "
                    "to start the case afresh")
    if (sd / "COMPLETE").is_file():
        return collect(c, seed, args, attempts)
    resumed = (sd / "checkpoint.h5").is_file()
    if resumed:
        argv = resume_argv(args.bin, c, sd, args.threads, args.checkpoint_every)
    else:
        argv = run_argv(args.bin, c, seed, sd, args.threads, args.checkpoint_every)
    (sd / "FAILED.json").unlink(missing_ok=True)
    print(f"[{utc()}] {case_id(c)} seed {seed}: {'resuming' if resumed else 'starting'}: {shlex.join(argv)}",
          flush=True)
    seg = {"argv": argv, "cwd": str(ROOT), "resumed": resumed, "started_utc": utc(), "threads": args.threads,
           "machine": machine(), **prov}
    t0 = time.monotonic()
    with open(sd / "log.txt", "a") as log:
        log.write(f"\n==== {seg['started_utc']} {shlex.join(argv)}\n")
        log.flush()
        child = subprocess.Popen(argv, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        stop.child = child
        rc = child.wait()
        stop.child = None
    seg.update({"ended_utc": utc(), "wall_s": round(time.monotonic() - t0, 3), "exit_code": rc})
    attempts["segments"].append(seg)
    write_json(attempts_path, attempts)
    if rc == 0 and (sd / "COMPLETE").is_file():
        return collect(c, seed, args, attempts)
    if rc == EXIT_STOPPED:
        print(f"  stopped (exit 4, resumable: run again to continue from {sd / 'checkpoint.h5'})", flush=True)
        return EXIT_STOPPED
    msg = error_message(sd / "log.txt")
    if rc == 0:
        msg = f"exit 0 without {sd / 'COMPLETE'}\n{msg}"
    return fail(c, seed, args, prov, attempts, rc, msg)


def fail(c, seed, args, prov, attempts, rc, msg):
    sd, rd = scratch_dir(args.scratch, c, seed), result_dir(args.results, c, seed)
    record = {"case": case_id(c), "seed": seed, "status": "failed", "exit_code": rc, "message": msg,
              "scratch": str(sd), "when_utc": utc(), "segments": attempts["segments"],
              "rerun": f"python3 tools/campaign.py --case {case_id(c)} --seed {seed} --retry-failed"}
    rd.mkdir(parents=True, exist_ok=True)
    write_json(rd / "failed.json", record)
    write_json(sd / "FAILED.json", record)
    print(f"  FAILED (exit {rc}): {msg.splitlines()[-1] if msg else ''}\n  recorded in {rd / 'failed.json'}",
          flush=True)
    return EXIT_FAILED


def collect(c, seed, args, attempts):
    """Copies what the campaign keeps into results/: summary, field, layer file, the record of the run."""
    sd, rd = scratch_dir(args.scratch, c, seed), result_dir(args.results, c, seed)
    rd.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(sd / "summary.json", rd / "summary.json")
    r = subprocess.run([args.python, str(ROOT / "tools" / "field_csv.py"), str(sd / "result.h5")],
                       capture_output=True, text=True)
    if r.returncode != 0:
        print(f"  collecting failed: tools/field_csv.py: {r.stderr.strip()}\n  (the run is complete in {sd}; "
              "run again to collect)", flush=True)
        return EXIT_FAILED
    (rd / "field.csv").write_text(r.stdout)
    if (sd / "layer.h5").is_file():
        shutil.copyfile(sd / "layer.h5", rd / "layer.h5")
    summary = read_json(sd / "summary.json", {})
    segs = attempts["segments"]
    record = {
        "case": case_id(c), "tier": c["tier"], "seed": seed, "what": c["what"], "status": "complete",
        "scene": c["scene"], "set": overrides(c, seed),
        "command": shlex.join(run_argv("spreadsim", c, seed, Path("OUT"), args.threads, args.checkpoint_every)),
        "rerun": f"python3 tools/campaign.py --case {case_id(c)} --seed {seed}",
        "segments": segs,
        "wall_time_s": summary.get("wall_time_s"),
        "runner_wall_s": round(sum(s["wall_s"] for s in segs), 3) if segs else None,
        "collected_utc": utc(),
        "same_binary_throughout": len({s["binary_sha256"] for s in segs}) <= 1,
    }
    if segs:
        for key in ("commit", "dirty", "binary_sha256", "version", "machine", "threads"):
            record[key] = segs[-1][key]
    write_json(rd / "run.json", record)
    (rd / "failed.json").unlink(missing_ok=True)
    print(f"  done: phi {summary.get('packing_fraction_mean')} +- {summary.get('packing_fraction_std')}, "
          f"wall {summary.get('wall_time_s')} s -> {rd}", flush=True)
    return EXIT_OK


# ---- the commands ----

def cmd_list(pairs, args):
    for c, seed in pairs:
        sd = scratch_dir(args.scratch, c, seed)
        print(f"tier {c['tier']}  {case_id(c)} seed {seed}: {state(args.results, args.scratch, c, seed)}")
        print(f"    {c['what']}")
        print(f"    {shlex.join(run_argv('spreadsim', c, seed, sd, args.threads, args.checkpoint_every))}")
    return EXIT_OK


def cmd_check(pairs, args):
    bad = 0
    for c, seed in pairs:
        argv = [str(args.bin), "check", c["scene"], "--threads", "1"]
        for s in overrides(c, seed):
            argv += ["--set", s]
        r = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True)
        ok = r.returncode == 0 and "valid" in r.stdout
        est = [l.strip() for l in r.stdout.splitlines() if l.strip().startswith(("particles:", "estimated steps"))]
        print(f"{'ok    ' if ok else 'FAILED'} {case_id(c)} seed {seed}: " +
              ("; ".join(est) if ok else f"exit {r.returncode}: {(r.stderr or r.stdout).strip()}"), flush=True)
        bad += not ok
    print(f"{len(pairs) - bad} of {len(pairs)} cases valid")
    return EXIT_OK if bad == 0 else EXIT_FAILED


def cmd_run(pairs, args):
    Path(args.scratch).mkdir(parents=True, exist_ok=True)
    lock = open(Path(args.scratch) / "queue.lock", "w")
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        print(f"error: another campaign runner holds {args.scratch}/queue.lock", file=sys.stderr)
        return EXIT_BAD_INPUT
    prov = provenance(args.bin)
    if prov["dirty"]:
        print(f"warning: {prov['source_tree']} has uncommitted changes: the runs record dirty = true",
              file=sys.stderr)
    stop = Stop()
    code = EXIT_OK
    for c, seed in pairs:
        if stop.requested:
            return EXIT_STOPPED
        st = state(args.results, args.scratch, c, seed)
        if st == "done":
            continue
        if st == "failed":
            if not args.retry_failed:
                print(f"{case_id(c)} seed {seed}: failed before, skipped "
                      f"({result_dir(args.results, c, seed) / 'failed.json'}; --retry-failed runs it again)")
                code = EXIT_FAILED
                continue
            (result_dir(args.results, c, seed) / "failed.json").unlink()
        rc = run_case(c, seed, args, prov, stop)
        if rc == EXIT_STOPPED or stop.requested:
            return EXIT_STOPPED
        if rc != EXIT_OK:
            code = EXIT_FAILED
    return code


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n".join(__doc__.splitlines()[2:]))
    ap.add_argument("--cases", default=None, help="the case list (default RESULTS/campaign.toml)")
    ap.add_argument("--results", default=str(ROOT / "results"), help="where finished cases go (default results/)")
    ap.add_argument("--scratch", default="/work/runs/campaign",
                    help="where the runs and their particle dumps live (default /work/runs/campaign)")
    ap.add_argument("--bin", default=str(ROOT / "build" / "spreadsim"), help="spreadsim (default build/spreadsim)")
    ap.add_argument("--threads", type=int, default=2, help="spreadsim --threads (default 2; results do not "
                    "depend on it)")
    ap.add_argument("--checkpoint-every", default="wall:10m", help="spreadsim --checkpoint-every (default wall:10m)")
    ap.add_argument("--python", default="/usr/bin/python3" if Path("/usr/bin/python3").is_file() else sys.executable,
                    help="python with h5py for tools/field_csv.py (default /usr/bin/python3, as the tools use)")
    ap.add_argument("--tier", action="append", type=parse_tier, help="1, 2, budget or fidelity (repeatable)")
    ap.add_argument("--case", action="append", help="FAMILY/NAME, or NAME when unique (repeatable)")
    ap.add_argument("--seed", action="append", type=int, help="seed K only (repeatable); a seed the list does not "
                    "give a case runs only for a case --case names")
    ap.add_argument("--retry-failed", action="store_true", help="run failed cases again")
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--list", action="store_true", help="print the cases, their state and commands")
    mode.add_argument("--check", action="store_true", help="`spreadsim check` every selected case")
    args = ap.parse_args(argv)
    try:
        if args.threads < 1:
            raise BadInput(f"--threads {args.threads}: at least 1")
        for t in args.tier or []:
            if t not in TIERS:
                raise BadInput(f"--tier {t}: allowed 1, 2, budget, fidelity")
        cases = load_cases(args.cases or str(Path(args.results) / "campaign.toml"))
        pairs = select(cases, args.tier, args.case, args.seed)
        if not pairs:
            raise BadInput("no case and seed selected")
        if not args.list and not Path(args.bin).is_file():
            raise BadInput(f"no spreadsim binary at {args.bin} (build it, or give --bin)")
    except BadInput as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    args.bin = Path(args.bin).resolve()
    if args.list:
        return cmd_list(pairs, args)
    if args.check:
        return cmd_check(pairs, args)
    return cmd_run(pairs, args)


if __name__ == "__main__":
    sys.exit(main())
