#!/usr/bin/python3
"""The campaign end to end on a micro scene, with the real binary: tools/campaign.py runs two stand-in cases
(the -500 rpm case at seeds 1 and 2, the 477 Hz case at seed 1, both on tests/tools/data/micro_spread.toml) into a
temporary results/, tools/plot_study.py makes the pictures from it (the cases without a result named as
skipped, their pictures not written), tools/plot_cross_section.py draws the snapshots and the animation, and
tools/plot_sweep.py plots a sweep.csv with units. usage: test_study_plots.py SPREADSIM_BINARY"""
import csv
import json
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

import numpy as np
from matplotlib import image
from PIL import Image

ROOT = Path(__file__).resolve().parents[2]
BIN = None
OSC = 'tool.roller.motion.oscillation={amplitude="1 deg", equivalent_rpm="500 rpm"}'
CASES = f"""
[[case]]
tier = 1
family = "counter_rotation"
name = "m500rpm"
scene = "tests/tools/data/micro_spread.toml"
seeds = [1, 2]
snapshot_interval = "2 ms"
snapshot_seeds = [1]
what = "micro stand-in"

[[case]]
tier = 1
family = "oscillation"
name = "a1deg_477hz"
scene = "tests/tools/data/micro_spread.toml"
set = ["tool.roller.motion.omega=0 rpm", '{OSC}']
seeds = [1]
snapshot_interval = "2 ms"
what = "micro stand-in"

[[case]]
tier = 2
family = "counter_rotation"
name = "m250rpm"
scene = "tests/tools/data/micro_spread.toml"
set = ["tool.roller.motion.omega=-250 rpm"]
seeds = [1]
what = "never run here: its pictures must say it is missing"
"""


def py(*args):
    r = subprocess.run(["/usr/bin/python3", *map(str, args)], capture_output=True, text=True, cwd=ROOT)
    return r.returncode, r.stdout + r.stderr


def assert_picture(test, path, min_bytes=5000):
    test.assertTrue(path.is_file(), path)
    test.assertGreater(path.stat().st_size, min_bytes, path)
    pixels = image.imread(path)
    test.assertGreater(float(np.std(pixels)), 0.02, f"{path} is blank")


class StudyPlots(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.dir = Path(cls.tmp.name)
        (cls.dir / "results").mkdir()
        (cls.dir / "results" / "campaign.toml").write_text(CASES)
        cls.rc, cls.out = py(ROOT / "tools" / "campaign.py", "--cases", cls.dir / "results" / "campaign.toml",
                             "--results", cls.dir / "results", "--scratch",
                             cls.dir / "scratch", "--bin", BIN, "--threads", "2", "--tier", "1")

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_runs_land_in_results(self):
        self.assertEqual(self.rc, 0, self.out)
        for case, seed in (("counter_rotation/m500rpm", 1), ("counter_rotation/m500rpm", 2),
                           ("oscillation/a1deg_477hz", 1)):
            d = self.dir / "results" / case / f"seed{seed}"
            run = json.loads((d / "run.json").read_text())
            self.assertEqual(run["status"], "complete")
            self.assertEqual(run["segments"][-1]["exit_code"], 0)
            summary = json.loads((d / "summary.json").read_text())
            self.assertEqual(summary["seed"], seed)
            self.assertTrue(0.0 < summary["packing_fraction_mean"] < 1.0)
            with open(d / "field.csv", newline="") as fh:
                rows = list(csv.DictReader(fh))
            self.assertEqual(len(rows), 6 * 2)  # the 0.6 mm x 0.2 mm window in 100 um bins
            self.assertFalse((d / "result.h5").exists())  # the particle dumps stay in the scratch folder
            self.assertTrue((self.dir / "scratch" / case / f"seed{seed}" / "result.h5").is_file())

    def test_study_pictures(self):
        self.assertEqual(self.rc, 0, self.out)
        figs = self.dir / "figures"
        rc, out = py(ROOT / "tools" / "plot_study.py", self.dir / "results", "-o", figs, "--scratch",
                     self.dir / "scratch")
        self.assertEqual(rc, 0, out)
        for name in ("phi_vs_omega.png", "phi_vs_amplitude.png", "blade_vs_rollers.png", "column_profiles.png",
                     "field_maps.png", "cross_section_counter_rotation_m500rpm.png"):
            assert_picture(self, figs / name)
        self.assertIn("skip: counter_rotation/m250rpm", out)
        with Image.open(figs / "cross_section_oscillation_a1deg_477hz.gif") as gif:
            self.assertGreater(gif.n_frames, 10)
        self.assertLess((figs / "cross_section_oscillation_a1deg_477hz.gif").stat().st_size, 5e6)

    def test_picture_of_nothing_is_not_written(self):
        empty = self.dir / "empty"
        (empty / "results").mkdir(parents=True)
        (empty / "results" / "campaign.toml").write_text(CASES)
        rc, out = py(ROOT / "tools" / "plot_study.py", empty / "results", "-o", empty / "figures")
        self.assertEqual(rc, 0, out)
        self.assertIn("skip: phi_vs_omega.png: none of its cases has a result", out)
        self.assertEqual(list((empty / "figures").iterdir()), [])

    def test_cross_section_times_and_errors(self):
        self.assertEqual(self.rc, 0, self.out)
        result = self.dir / "scratch" / "counter_rotation" / "m500rpm" / "seed1" / "result.h5"
        png = self.dir / "cs.png"
        rc, out = py(ROOT / "tools" / "plot_cross_section.py", result, "-o", png, "--times", "0.004,0.03")
        self.assertEqual(rc, 0, out)
        self.assertIn("t = 4.0, 30.0 ms", out)
        assert_picture(self, png)
        rc, out = py(ROOT / "tools" / "plot_cross_section.py", result, "-o", png, "--times", "9")
        self.assertEqual(rc, 2, out)
        # Seed 2 ran without snapshots (snapshot_seeds = [1]): a clear error, no picture.
        rc, out = py(ROOT / "tools" / "plot_cross_section.py", self.dir / "scratch" / "counter_rotation" /
                     "m500rpm" / "seed2" / "result.h5", "-o", self.dir / "none.png")
        self.assertEqual(rc, 2, out)
        self.assertIn("has no /snapshots", out)
        self.assertFalse((self.dir / "none.png").exists())

    def test_plot_sweep_reads_units(self):
        table = self.dir / "sweep.csv"
        table.write_text("case,stages.spread_velocity,tool.roller.motion.omega,packing_fraction_mean,"
                         "packing_fraction_std\n0,25 mm/s,-1000 rpm,0.40,0.03\n1,25 mm/s,-250 rpm,0.42,0.03\n"
                         "2,50 mm/s,-250 rpm,0.30,0.03\n3,25 mm/s,-25 rpm,0.41,0.03\n")
        png = self.dir / "sweep.png"
        rc, out = py(ROOT / "tools" / "plot_sweep.py", table, "--x", "tool.roller.motion.omega", "--where",
                     "stages.spread_velocity=25 mm/s", "-o", png)
        self.assertEqual(rc, 0, out)
        assert_picture(self, png, 2000)
        rc, out = py(ROOT / "tools" / "plot_sweep.py", table, "--x", "tool.roller.motion.omega", "--where",
                     "stages.spread_velocity=5 mm/s", "-o", png)
        self.assertNotEqual(rc, 0, out)


if __name__ == "__main__":
    BIN = sys.argv.pop(1)
    unittest.main()
