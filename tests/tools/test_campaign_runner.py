#!/usr/bin/python3
"""tools/campaign.py's queue protocol, against a stand-in binary (tests/tools/fake_spreadsim.py): a case is done only
on exit 0 with COMPLETE; exit 4 stops the queue and the next round resumes the case with --resume; another exit
fails the case (failed.json with the exit code and the message) and it is not run again without --retry-failed;
what results/ gets; the selection options. usage: test_campaign_runner.py (no arguments)."""
import json
import os
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FAKE = ROOT / "tests" / "tools" / "fake_spreadsim.py"
CASES = """
[[case]]
tier = 1
family = "fam"
name = "one"
scene = "tests/tools/data/micro_spread.toml"
set = ["tool.roller.motion.omega=-250 rpm"]
seeds = [1, 2]
snapshot_interval = "2 ms"
snapshot_seeds = [1]

[[case]]
tier = 2
family = "other"
name = "one"
scene = "tests/tools/data/micro_spread.toml"
seeds = [1]
"""


class CampaignRunner(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = Path(self.tmp.name)
        (self.dir / "cases.toml").write_text(CASES)
        self.plan = self.dir / "plan"

    def tearDown(self):
        self.tmp.cleanup()

    def campaign(self, *args, plan=None):
        if plan is not None:
            self.plan.write_text("\n".join(plan) + "\n")
        env = dict(os.environ, FAKE_PLAN=str(self.plan))
        r = subprocess.run([sys.executable, str(ROOT / "tools" / "campaign.py"), "--cases", str(self.dir / "cases.toml"),
                            "--results", str(self.dir / "results"), "--scratch", str(self.dir / "scratch"),
                            "--bin", str(FAKE), "--threads", "1", *args], capture_output=True, text=True, env=env)
        return r.returncode, r.stdout + r.stderr

    def calls(self):
        path = Path(str(self.plan) + ".calls")
        return [json.loads(l) for l in path.read_text().splitlines()] if path.exists() else []

    def run_calls(self):
        return [c for c in self.calls() if c[:1] == ["run"]]

    def test_stop_then_resume_then_done(self):
        rc, out = self.campaign("--case", "fam/one", "--seed", "1", plan=["4"])
        self.assertEqual(rc, 4, out)
        res = self.dir / "results" / "fam" / "one" / "seed1"
        self.assertFalse((res / "run.json").exists(), out)
        first = self.run_calls()[0]
        self.assertNotIn("--resume", first)
        for expected in ("tool.roller.motion.omega=-250 rpm", "scene.seed=1", "output.snapshot_interval=2 ms"):
            self.assertIn(expected, first)
        self.assertEqual(first[first.index("--checkpoint-every") + 1], "wall:10m")
        self.assertEqual(first[first.index("--threads") + 1], "1")
        rc, out = self.campaign("--case", "fam/one", "--seed", "1", "--list")
        self.assertIn("fam/one seed 1: resumable", out)

        rc, out = self.campaign("--case", "fam/one", "--seed", "1", plan=["0"])
        self.assertEqual(rc, 0, out)
        second = self.run_calls()[1]
        self.assertIn("--resume", second)
        self.assertEqual(sorted(p.name for p in res.iterdir()), ["field.csv", "run.json", "summary.json"])
        run = json.loads((res / "run.json").read_text())
        self.assertEqual(run["status"], "complete")
        self.assertEqual([s["exit_code"] for s in run["segments"]], [4, 0])
        self.assertEqual(run["seed"], 1)
        self.assertTrue(run["machine"]["cores"] >= 1)
        self.assertTrue(run["binary_sha256"])
        self.assertIn("commit", run)
        self.assertIn("dirty", run)
        self.assertIn("--set 'tool.roller.motion.omega=-250 rpm'", run["command"])
        self.assertEqual(len((res / "field.csv").read_text().splitlines()), 1 + 6)  # header + 2 x 3 bins
        # Done: not run again.
        rc, out = self.campaign("--case", "fam/one", "--seed", "1", plan=["3"])
        self.assertEqual(rc, 0, out)
        self.assertEqual(len(self.run_calls()), 2)

    def test_failure_is_recorded_and_not_retried(self):
        rc, out = self.campaign("--tier", "2", plan=["3"])
        self.assertEqual(rc, 1, out)
        failed = json.loads((self.dir / "results" / "other" / "one" / "seed1" / "failed.json").read_text())
        self.assertEqual(failed["exit_code"], 3)
        self.assertIn("numerical failure at step 1234", failed["message"])
        rc, out = self.campaign("--tier", "2", plan=["0"])
        self.assertEqual(rc, 1, out)
        self.assertIn("failed before, skipped", out)
        self.assertEqual(len(self.run_calls()), 1)
        rc, out = self.campaign("--tier", "2", "--retry-failed", plan=["0"])
        self.assertEqual(rc, 0, out)
        self.assertTrue((self.dir / "results" / "other" / "one" / "seed1" / "run.json").exists())
        self.assertFalse((self.dir / "results" / "other" / "one" / "seed1" / "failed.json").exists())

    def test_exit_0_without_complete_is_a_failure(self):
        rc, out = self.campaign("--tier", "2", plan=["0nc"])
        self.assertEqual(rc, 1, out)
        failed = json.loads((self.dir / "results" / "other" / "one" / "seed1" / "failed.json").read_text())
        self.assertEqual(failed["exit_code"], 0)
        self.assertIn("without", failed["message"])
        self.assertFalse((self.dir / "results" / "other" / "one" / "seed1" / "run.json").exists())

    def test_queue_order_and_selection(self):
        rc, out = self.campaign(plan=["0", "0", "0"])
        self.assertEqual(rc, 0, out)
        seeds = [(c[c.index("--out") + 1].split("/")[-3:]) for c in self.run_calls()]
        self.assertEqual(seeds, [["fam", "one", "seed1"], ["fam", "one", "seed2"], ["other", "one", "seed1"]])
        self.assertNotIn("output.snapshot_interval=2 ms", self.run_calls()[1])  # snapshots for seed 1 only
        rc, out = self.campaign("--case", "one", "--list")
        self.assertEqual(rc, 2, out)
        self.assertIn("ambiguous", out)
        rc, out = self.campaign("--case", "nope", "--list")
        self.assertEqual(rc, 2, out)
        # A seed the list does not give runs only for a case --case names.
        rc, out = self.campaign("--seed", "3", "--list")
        self.assertEqual(rc, 2, out)
        rc, out = self.campaign("--case", "other/one", "--seed", "3", "--list")
        self.assertEqual(rc, 0, out)
        self.assertIn("other/one seed 3: not started", out)


if __name__ == "__main__":
    unittest.main()
