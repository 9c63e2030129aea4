#!/usr/bin/python3
"""A stand-in for the spreadsim binary in tests/tools/test_campaign_runner.py: each `run` call takes the next exit
code from the file $FAKE_PLAN (one per line, consumed in order) and leaves what spreadsim leaves for it:
  0   result.h5 (a 2 x 3 /field), summary.json and COMPLETE      0nc  exit 0 without COMPLETE
  4   checkpoint.h5 and INCOMPLETE (stopped, resumable)           3    a numerical failure's message
Every call's argv is appended to $FAKE_PLAN.calls (one JSON list a line)."""
import json
import os
import sys
from pathlib import Path


def main(argv):
    plan = Path(os.environ["FAKE_PLAN"])
    with open(str(plan) + ".calls", "a") as fh:
        fh.write(json.dumps(argv) + "\n")
    if argv[:1] == ["--version"]:
        print("spreadsim 0.0-fake")
        return 0
    if argv[:1] == ["check"]:
        print(f"scene 'fake' ({argv[1]}): valid\n  particles: 1\n  estimated steps: 1")
        return 0
    steps = plan.read_text().split()
    if not steps:
        print("fake: no plan left", file=sys.stderr)
        return 99
    plan.write_text("\n".join(steps[1:]) + "\n")
    code = steps[0]
    out = Path(argv[argv.index("--resume") + 1] if "--resume" in argv else argv[argv.index("--out") + 1])
    out.mkdir(parents=True, exist_ok=True)
    (out / "COMPLETE").unlink(missing_ok=True)
    if code == "4":
        (out / "checkpoint.h5").write_bytes(b"fake checkpoint")
        (out / "INCOMPLETE").write_text("signal\n")
        print("stopped by signal; checkpoint written", file=sys.stderr)
        return 4
    if code == "3":
        print("error: numerical failure at step 1234 (t = 1.5 ms): particle 7 moved too fast", file=sys.stderr)
        return 3
    import h5py  # only the complete case needs it

    with h5py.File(out / "result.h5", "w") as f:
        g = f.create_group("field")
        g["x_centre_m"] = [1e-4, 2e-4, 3e-4]
        g["y_centre_m"] = [5e-5, 1.5e-4]
        for name, v in (("packing_fraction", 0.4), ("layer_height_m", 8e-5), ("solid_volume_m3", 1e-12),
                        ("effective_depth_m", 3.6e-5)):
            g[name] = [[v] * 3] * 2
    (out / "summary.json").write_text(json.dumps({"packing_fraction_mean": 0.4, "packing_fraction_std": 0.0,
                                                  "wall_time_s": 1.5, "complete": code == "0"}))
    if code == "0":
        (out / "COMPLETE").write_text("complete\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
