#!/usr/bin/env python3
"""The packing-fraction field of a result file as CSV (the results under benchmarks/results/ keep theirs so).

usage: /usr/bin/python3 tools/field_csv.py result.h5 > field.csv
One row per bin, y outer and x inner: x_centre_m, y_centre_m, packing_fraction, layer_height_m, solid_volume_m3,
effective_depth_m (the /field datasets of the result file, README "Output").
"""
import sys

import h5py


def main(path):
    with h5py.File(path, "r") as f:
        g = f["field"]
        xs, ys = g["x_centre_m"][()], g["y_centre_m"][()]
        cols = ["packing_fraction", "layer_height_m", "solid_volume_m3", "effective_depth_m"]
        data = [g[c][()] for c in cols]  # each (y, x)
    out = sys.stdout
    out.write("x_centre_m,y_centre_m," + ",".join(cols) + "\n")
    for iy, y in enumerate(ys):
        for ix, x in enumerate(xs):
            vals = [data[0][iy, ix]] + [d[iy, ix] for d in data[1:]]
            out.write("%.6e,%.6e,%.6f,%s\n" % (x, y, vals[0], ",".join("%.6e" % v for v in vals[1:])))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
