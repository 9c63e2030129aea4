#!/usr/bin/python3
"""tools/pile_history.py on a hand-made result: the free pile per snapshot (only the layer's particles ahead of
the tool's line count, with their solid volume), the pile when the line passed a stretch's ends (linear in x
between snapshots), the stretches' means of the field's columns, and the tool named or refused.
usage: test_pile_history.py"""
import json
import math
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
TOOL = ROOT / "tools" / "pile_history.py"
R = 10e-6
VOLUME = 4.0 / 3.0 * math.pi * R ** 3


def write_result(path, extra_tool=False):
    # Ten particles on a line at x = 1..10 mm; particle 9 (x = 10 mm) is on the tool (not in the layer).
    x = np.arange(1, 11) * 1e-3
    pos = np.stack([x, np.zeros(10), np.full(10, R)], axis=1)
    in_layer = np.ones(10, dtype=np.int64)
    in_layer[9] = 0
    with h5py.File(path, "w") as f:
        for k, (t, line) in enumerate([(0.1, 2.5e-3), (0.2, 4.5e-3), (0.3, 8.5e-3)]):
            g = f.create_group(f"snapshots/{k}")
            g.attrs["time_s"] = t
            g["position"] = pos
            g["radius"] = np.full(10, R)
            g["id"] = np.arange(10, dtype=np.uint64)
            g["in_layer_tool_and_detached"] = in_layer
            g["bodies/roller/centre_m"] = np.array([line, 0.0, 1e-3])
            g["bodies/substrate/centre_m"] = np.zeros(3)
            if extra_tool:
                g["bodies/blade/centre_m"] = np.zeros(3)
        f.create_group("summary").attrs["pile_needed_volume_m3"] = 2 * VOLUME
        fld = f.create_group("field")
        fld.attrs["bin_size_m"] = 1e-3
        fld["column_x_centre_m"] = np.array([3.5, 4.5, 5.5, 6.5]) * 1e-3
        fld["column_packing_fraction"] = np.array([0.40, 0.42, 0.44, 0.50])
        fld["column_effective_depth_m"] = np.array([50, 52, 54, 60]) * 1e-6


def run(*args):
    return subprocess.run([sys.executable, str(TOOL), *map(str, args)], capture_output=True, text=True)


class PileHistory(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = Path(self.tmp.name)

    def tearDown(self):
        self.tmp.cleanup()

    def test_series_and_stretches(self):
        result, out = self.dir / "result.h5", self.dir / "pile.json"
        write_result(result)
        r = run(result, "--stretch", 2, "--json", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        j = json.loads(out.read_text())
        self.assertEqual(j["tool"], "roller")
        # Ahead of 2.5 mm: particles at 3..9 mm (7; the one at 10 mm is on the tool), of 4.5 mm: 5..9, of 8.5: 9.
        self.assertEqual([s["particles"] for s in j["series"]], [7, 5, 1])
        for s, n in zip(j["series"], [7, 5, 1]):
            self.assertAlmostEqual(s["solid_volume_m3"] / VOLUME, n, places=9)
        st = j["stretches"]
        self.assertEqual(len(st), 2)  # 4 columns of 1 mm in stretches of 2 mm
        self.assertAlmostEqual(st[0]["x_start_m"], 3e-3)
        self.assertAlmostEqual(st[0]["x_end_m"], 5e-3)
        self.assertAlmostEqual(st[0]["packing_fraction"], 0.41)
        self.assertAlmostEqual(st[1]["powder_laid_m"], 57e-6)
        # The line at 3 mm: between 2.5 mm (7) and 4.5 mm (5): 6.5 particles' volume; at 7 mm, between 4.5 (5) and
        # 8.5 (1): 2.5.
        self.assertAlmostEqual(st[0]["pile_start_m3"] / VOLUME, 6.5, places=9)
        self.assertAlmostEqual(st[1]["pile_end_m3"] / VOLUME, 2.5, places=9)
        self.assertAlmostEqual(st[1]["pile_end_x_need"], 1.25, places=9)
        self.assertIn("| 3.0-5.0 | 3.2x -> 2.2x | 0.4100 | 51.00 |", r.stdout)  # 6.5 / 2, 4.5 / 2

    def test_the_tool_is_named_when_it_is_not_clear(self):
        result = self.dir / "result.h5"
        write_result(result, extra_tool=True)
        r = run(result)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("name the tool with --tool", r.stderr)
        self.assertEqual(run(result, "--tool", "roller").returncode, 0)
        r = run(result, "--tool", "nothing")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("no body 'nothing'", r.stderr)


if __name__ == "__main__":
    unittest.main()
