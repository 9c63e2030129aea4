#!/usr/bin/python3
"""tools/study_tables.py on a hand-made results tree: the study table's means and seed spreads, the budget's and
the knobs' changes paired by seed with their standard errors, the metric-only rows from `spreadsim measure` (a
stand-in binary that writes a known layer), the cases without a result named as not run, and --update replacing
exactly the marked blocks. usage: test_study_tables.py"""
import json
import statistics
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CASES = """
[[case]]
tier = 1
family = "counter_rotation"
name = "m500rpm"
scene = "scenes/roller_counter_rotation.toml"
seeds = [1, 2]
what = "headline"

[[case]]
tier = 1
family = "oscillation"
name = "a1deg_477hz"
scene = "scenes/roller_oscillation.toml"
seeds = [1, 2]
what = "oscillation"

[[case]]
tier = "budget"
family = "budget"
name = "dt_x0.5"
scene = "scenes/roller_counter_rotation.toml"
set = ["numerics.dt_safety=0.5"]
seeds = [1, 2]
what = "the headline at 0.5 x dt_crit"

[[case]]
tier = "fidelity"
family = "fidelity"
name = "fill_random"
scene = "scenes/roller_counter_rotation.toml"
set = ["stages.fill=random"]
seeds = [1]
what = "the random fill"
"""
# A stand-in for `spreadsim measure LAYER --out FILE --set ...`: the layer it "measures" has phi 0.5, std 0.05.
FAKE_MEASURE = """#!/usr/bin/python3
import json, sys
out = sys.argv[sys.argv.index("--out") + 1]
json.dump({"packing_fraction_mean": 0.5, "packing_fraction_std": 0.05, "set": sys.argv[5:]}, open(out, "w"))
open(out[:-5] + ".h5", "w").write("field")
"""


def summary(phi, std, h, laid, wall, pile=2e-11):
    return {"packing_fraction_mean": phi, "packing_fraction_std": std, "mean_layer_height_m": h,
            "mean_effective_depth_m": laid, "wall_time_s": wall, "ejected_bed_end": 700, "excluded_on_tool": 3,
            "pile_solid_volume_m3": pile, "pile_needed_volume_m3": 1e-11,
            "packing_fraction_mean_subbin_max": phi + 0.03, "packing_fraction_mean_surface_mean": phi + 0.2,
            "packing_fraction_mean_centre_max": phi + 0.01}


class StudyTables(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.res = Path(self.tmp.name) / "results"
        self.res.mkdir()
        (self.res / "campaign.toml").write_text(CASES)
        self.put("counter_rotation/m500rpm", 1, summary(0.430, 0.040, 83e-6, 36e-6, 3000))
        self.put("counter_rotation/m500rpm", 2, summary(0.440, 0.042, 82e-6, 36.5e-6, 3200))
        self.put("budget/dt_x0.5", 1, summary(0.433, 0.041, 83e-6, 36e-6, 6000))
        self.put("budget/dt_x0.5", 2, summary(0.446, 0.041, 82e-6, 36e-6, 6400))
        self.put("fidelity/fill_random", 1, summary(0.420, 0.045, 85e-6, 35.7e-6, 2700))
        # A folder without run.json is not a result yet.
        (self.res / "oscillation/a1deg_477hz/seed1").mkdir(parents=True)
        (self.res / "oscillation/a1deg_477hz/seed1/summary.json").write_text(json.dumps(summary(0.5, 0, 0, 0, 1)))

    def tearDown(self):
        self.tmp.cleanup()

    def put(self, case, seed, s):
        d = self.res / case / f"seed{seed}"
        d.mkdir(parents=True)
        (d / "summary.json").write_text(json.dumps(s))
        (d / "run.json").write_text(json.dumps({"commit": "0123456789abcdef", "status": "complete"}))
        if case == "counter_rotation/m500rpm":
            (d / "layer.h5").write_text("layer")

    def tables(self, *extra):
        r = subprocess.run([sys.executable, str(ROOT / "tools" / "study_tables.py"), "--results", str(self.res),
                            *extra], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        return r.stdout

    def row(self, out, case):
        rows = [line for line in out.splitlines() if f"| {case} |" in line]
        self.assertEqual(len(rows), 1, out)
        return rows[0]

    def test_the_tables(self):
        out = self.tables()
        headline = self.row(out, "counter_rotation/m500rpm")
        sd = statistics.stdev([0.430, 0.440])
        self.assertIn(f"| 1-2 | 0.4350 +- {sd:.4f} |", headline)
        self.assertIn("| 82.5 +- 0.7 | 36.2 +- 0.4 |", headline)
        self.assertIn("| 0.4650 / 0.6350 / 0.4450 |", headline)  # the other readings
        self.assertIn("| 700 / 3 | 0.020 +- 0.000 (2.0x) |", headline)
        self.assertIn("| 52 +- 2 | 0123456 |", headline)  # minutes; the commit
        self.assertIn("not yet run on the campaign build", self.row(out, "oscillation/a1deg_477hz"))
        # dt x 0.5, paired: differences +0.003 and +0.006 -> +0.0045 +- sd/sqrt(2); cost 2.0x.
        budget = self.row(out.split("## budget")[1].split("## fidelity")[0], "budget/dt_x0.5")
        se = statistics.stdev([0.003, 0.006]) / 2 ** 0.5
        self.assertIn(f"| +0.0045 +- {se:.4f} (seeds 1-2) |", budget)
        self.assertIn("| 2.00 |", budget)
        # The random fill, one seed: -0.0100, H +2.00 um, laid -0.30 um, cost 0.90.
        knob = self.row(out.split("## fidelity")[1], "fidelity/fill_random")
        self.assertIn("| -0.0100 (seed 1) | +0.0050 (seed 1) | +2.00 (seed 1) | -0.30 (seed 1) | 0.90 |", knob)
        # Without a binary the metric-only rows are not measured; the readings come from the runs themselves.
        self.assertIn("| window shifted by +1 mm (4 to 9 mm) | `measure` on the counter_rotation/m500rpm layers | "
                      "not yet run on the campaign build", out)
        self.assertIn("| bin-height reading subbin_max instead of max | the counter_rotation/m500rpm runs' own "
                      "readings | +0.0300 +- 0.0000 (seeds 1-2) |", out)

    def test_measured_rows_and_update(self):
        fake = Path(self.tmp.name) / "fake_measure.py"
        fake.write_text(FAKE_MEASURE)
        fake.chmod(0o755)
        readme = Path(self.tmp.name) / "README.md"
        readme.write_text("head\n<!-- table:cases -->\nold\n<!-- /table:cases -->\nmiddle\n<!-- table:budget -->\n"
                          "<!-- /table:budget -->\n<!-- table:fidelity -->\nx\n<!-- /table:fidelity -->\ntail\n")
        self.tables("--bin", str(fake), "--update", str(readme))
        text = readme.read_text()
        self.assertTrue(text.startswith("head\n<!-- table:cases -->\n| tier | case |"), text)
        self.assertIn("<!-- /table:cases -->\nmiddle\n", text)
        self.assertTrue(text.endswith("<!-- /table:fidelity -->\ntail\n"), text)
        self.assertNotIn("old", text)
        # phi 0.5 against 0.430 and 0.440: +0.0650 +- 0.0050; the window's --set passed through.
        self.assertIn("| window shifted by +1 mm (4 to 9 mm) | `measure` on the counter_rotation/m500rpm layers | "
                      "+0.0650 +- 0.0050 (seeds 1-2) |", text)
        m = json.loads((self.res / "counter_rotation/m500rpm/seed2/measure/window_plus1mm.json").read_text())
        self.assertEqual(m["set"], ["--set", "packing.window_start=4 mm"])
        self.assertFalse((self.res / "counter_rotation/m500rpm/seed2/measure/window_plus1mm.h5").exists())


if __name__ == "__main__":
    unittest.main()
