#!/usr/bin/python3
"""results/campaign.toml: the study's cases in the study's order, and every case and seed passes `spreadsim check`
with its overrides (tools/campaign.py --check); a bad override is caught and named.
usage: test_campaign_cases.py SPREADSIM_BINARY"""
import subprocess
import sys
import tempfile
import tomllib
import unittest
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BIN = None
TIER1 = ["counter_rotation/m500rpm", "oscillation/a1deg_477hz", "cohesion/blade_8g0", "cohesion/roller_0rpm_8g0"]
TIER2 = ["cohesion/roller_0rpm_16g0", "cohesion/blade_16g0", "counter_rotation/m250rpm",
         "counter_rotation/m1000rpm", "oscillation/a0.08deg_5968hz", "oscillation/a10deg_47.7hz",
         "no_adhesion/m500rpm", "no_adhesion/a1deg_477hz", "substrate_adhesion/m500rpm",
         "substrate_adhesion/a1deg_477hz", "flexible/m500rpm", "flexible/a1deg_477hz", "diameter/d5_m500rpm",
         "diameter/d5_a1deg_477hz", "diameter/d20_m500rpm", "diameter/d20_a1deg_477hz", "thick_layer/m500rpm",
         "thick_layer/a1deg_477hz"]
BUDGET = ["budget/dt_x0.5", "budget/dt_x1.5", "budget/freeze_off", "budget/skin_uniform", "budget/pair_mixed"]
FIDELITY = ["fidelity/fill_random", "fidelity/stiffness_0.13", "fidelity/rolling_relative",
            "fidelity/substrate_as_roller", "fidelity/final_settle_x2"]


def campaign(*args):
    r = subprocess.run([sys.executable, str(ROOT / "tools" / "campaign.py"), "--bin", BIN, *map(str, args)],
                       capture_output=True, text=True, cwd=ROOT)
    return r.returncode, r.stdout + r.stderr


class CampaignCases(unittest.TestCase):
    def test_order_and_seeds(self):
        with open(ROOT / "results" / "campaign.toml", "rb") as fh:
            cases = tomllib.load(fh)["case"]
        ids = lambda tier: [f"{c['family']}/{c['name']}" for c in cases if c["tier"] == tier]  # noqa: E731
        self.assertEqual(ids(1), TIER1)
        self.assertEqual(ids(2), TIER2)
        self.assertEqual(ids("budget"), BUDGET)
        self.assertEqual(ids("fidelity"), FIDELITY)
        for c in cases:
            self.assertEqual(c["seeds"], [1, 2, 3] if c["tier"] in (1, "budget") else [1], c["name"])

    def test_every_case_checks(self):
        rc, out = campaign("--check")
        self.assertEqual(rc, 0, out)
        self.assertNotIn("FAILED", out)
        n = out.count("\nok ") + out.startswith("ok ")
        self.assertEqual(n, 4 * 3 + 18 + 5 * 3 + 5, out)  # tier 1, tier 2, the budget, the knobs

    def test_a_bad_override_is_named(self):
        with tempfile.TemporaryDirectory() as tmp:
            bad = Path(tmp) / "cases.toml"
            bad.write_text('[[case]]\ntier = 2\nfamily = "f"\nname = "bad"\nscene = "scenes/roller_small.toml"\n'
                           'set = ["tool.roller.motion.omega=-500 mm"]\nseeds = [1]\n')
            rc, out = campaign("--cases", bad, "--check")
            self.assertEqual(rc, 1, out)
            self.assertIn("FAILED f/bad seed 1", out)
            self.assertIn("tool.roller.motion.omega", out)


if __name__ == "__main__":
    BIN = sys.argv.pop(1)
    unittest.main()
