#!/usr/bin/python3
"""benchmarks/checkpoint_as_v3.py on a real checkpoint (a tiny scene run by the spreadsim given): the copy has
format_version 3 and no /timers, and every other group, dataset and attribute is the original's, bit for bit;
a format-3 file and a file that is no checkpoint are refused. usage: test_checkpoint_as_v3.py SPREADSIM"""
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
CONVERT = ROOT / "benchmarks" / "checkpoint_as_v3.py"
BIN = sys.argv.pop(1) if len(sys.argv) > 1 else str(ROOT / "build" / "spreadsim")


def contents(path):
    """Every object of the file but the root: name -> (kind, data or None, attributes)."""
    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            attrs = {k: np.asarray(v).tobytes() for k, v in obj.attrs.items()}
            data = np.asarray(obj[()]).tobytes() if isinstance(obj, h5py.Dataset) else None
            out[name] = (type(obj).__name__, data, attrs)
        f.visititems(visit)
    return out


class CheckpointAsV3(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        run = Path(cls.tmp.name) / "run"
        scene = ROOT / "tests" / "integration" / "data" / "tiny.toml"
        subprocess.run([BIN, "run", str(scene), "--out", str(run), "--threads", "1", "--checkpoint-every",
                        "steps:100"], check=True, capture_output=True)
        cls.original = run / "checkpoint.h5"

    def convert(self, src, dst):
        return subprocess.run([sys.executable, str(CONVERT), str(src), str(dst)], capture_output=True, text=True)

    def test_only_the_version_and_the_timers_change(self):
        copy = Path(self.tmp.name) / "v3.h5"
        r = self.convert(self.original, copy)
        self.assertEqual(r.returncode, 0, r.stderr)
        a, b = contents(self.original), contents(copy)
        self.assertIn("timers", a)
        self.assertTrue(any(k.startswith("particles/") for k in a))
        with h5py.File(copy, "r") as f:
            self.assertEqual(int(f["checkpoint"].attrs["format_version"]), 3)
        with h5py.File(self.original, "r") as f:
            self.assertIn(int(f["checkpoint"].attrs["format_version"]), (4, 5))
        expected = {k: v for k, v in a.items() if k != "timers" and not k.startswith("timers/")}
        header_a, header_b = dict(expected.pop("checkpoint")[2]), dict(b.pop("checkpoint")[2])
        header_a.pop("format_version"), header_b.pop("format_version")
        self.assertEqual(header_a, header_b)
        self.assertEqual(expected.keys(), b.keys())
        for name in expected:
            self.assertEqual(expected[name], b[name], name)

    def test_refuses_what_it_does_not_read(self):
        v3 = Path(self.tmp.name) / "already_v3.h5"
        self.assertEqual(self.convert(self.original, v3).returncode, 0)
        r = self.convert(v3, Path(self.tmp.name) / "again.h5")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("format version 3", r.stderr)
        other = Path(self.tmp.name) / "other.h5"
        with h5py.File(other, "w") as f:
            f.create_group("checkpoint").attrs["magic"] = "something else"
        r = self.convert(other, Path(self.tmp.name) / "x.h5")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("not a spreadsim checkpoint", r.stderr)
        self.assertFalse((Path(self.tmp.name) / "x.h5").exists())


if __name__ == "__main__":
    unittest.main()
