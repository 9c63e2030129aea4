#!/usr/bin/python3
"""How full the tiles of a cluster-pair list (GROMACS' nbnxm scheme) would be on a spreadsim state.

    /usr/bin/python3 benchmarks/cluster_occupancy.py CHECKPOINT.h5 --period-y 1e-3 [--reach 0] [--sizes 4x4 4x8 8x8]

The particles are grouped as nbnxm groups them: columns of a square x-y grid, each column sorted by z and cut
into clusters of C consecutive particles, the column's side chosen so that a cluster is about cubic at a packing
fraction of 0.5 (side = (C x mean sphere volume / 0.5)^(1/3)). A tile is a pair of clusters (the half list) whose
bounding boxes lie within the adhesion's reach, a cluster's box being that of its spheres grown by their
half-skins (x +- (r + h) at the checkpoint's last rebuild, h the per-particle half-skins: a pair is listed within
r_i + r_j + reach + h_i + h_j, so every listed pair lies in a tile). Each tile is C_I x C_J slots evaluated at once under a mask. Printed: the
listed pairs (the half list's pairs), the pairs in range (r_i + r_j + reach at the current positions: the
contacts the law must evaluate), the tiles and their slots, and the fractions of slots that hold a listed pair
and a pair in range. A tile scheme evaluates the law on every slot of a tile, so its law costs about 1 / (the
in-range fraction) of today's law per contact (today's lanes hold contacts only).
Needs h5py, numpy and scipy (Debian: python3-h5py, python3-numpy, python3-scipy).
"""
import argparse
import sys

import h5py
import numpy as np
from scipy.spatial import cKDTree


def load(path):
    with h5py.File(path, "r") as f:
        x = f["particles/position"][...]
        r = f["particles/radius"][...]
        x0 = f["neighbors/x_at_rebuild"][...] if "neighbors/x_at_rebuild" in f else x
        h = f["neighbors/half_skin"][...] if "neighbors/half_skin" in f else np.full(len(r), 4.05e-6)
    return x, r, x0, h


def pairs_within(x, cut_of_pair, reach_max, period_y):
    """Unordered pairs (i < j) with |x_j - x_i| (minimum image in y) < cut_of_pair(i, j)."""
    lo = x.min(axis=0)
    box = None
    pts = x - lo
    if period_y > 0:
        pts[:, 1] = np.mod(pts[:, 1], period_y)
        span = pts.max(axis=0) + 1.0
        box = [span[0], period_y, span[2]]
    tree = cKDTree(pts, boxsize=box)
    ij = tree.query_pairs(reach_max, output_type="ndarray")
    d = pts[ij[:, 1]] - pts[ij[:, 0]]
    if period_y > 0:
        d[:, 1] -= period_y * np.round(d[:, 1] / period_y)
    dist = np.sqrt((d * d).sum(axis=1))
    keep = dist < cut_of_pair(ij[:, 0], ij[:, 1])
    return ij[keep]


def clusters(x, r, size):
    """Cluster index of each particle (nbnxm's columns sorted by z, cut into groups of `size`)."""
    side = (size * np.mean(4.0 / 3.0 * np.pi * r ** 3) / 0.5) ** (1.0 / 3.0)
    cx = np.floor((x[:, 0] - x[:, 0].min()) / side).astype(np.int64)
    cy = np.floor((x[:, 1] - x[:, 1].min()) / side).astype(np.int64)
    column = cx * (cy.max() + 1) + cy
    order = np.lexsort((x[:, 2], column))
    col_sorted = column[order]
    starts = np.r_[0, np.flatnonzero(np.diff(col_sorted)) + 1]
    rank = np.arange(len(order)) - np.repeat(starts, np.diff(np.r_[starts, len(order)]))
    per_column = rank // size
    key = col_sorted * (len(order) + 1) + per_column
    _, cid_sorted = np.unique(key, return_inverse=True)
    cid = np.empty(len(order), dtype=np.int64)
    cid[order] = cid_sorted
    return cid


def boxes(x0, r, h, cid):
    n_c = cid.max() + 1
    lo = np.full((n_c, 3), np.inf)
    hi = np.full((n_c, 3), -np.inf)
    e = (r + h)[:, None]  # each sphere's listing box: its centre +- (r + h)
    np.minimum.at(lo, cid, x0 - e)
    np.maximum.at(hi, cid, x0 + e)
    return lo, hi, np.bincount(cid, minlength=n_c)


def tile_count(x0, r, h, cid_i, cid_j, reach, period_y):
    """Tiles (I, J) over every ordered pair of an i-cluster and a j-cluster whose bounding boxes (of their
    spheres grown by the half-skins) lie within the adhesion's reach, and their slots; halved for a half list
    (each tile of a full list has its mirror)."""
    lo_i, hi_i, n_i = boxes(x0, r, h, cid_i)
    lo_j, hi_j, n_j = boxes(x0, r, h, cid_j)
    c_i, c_j = 0.5 * (lo_i + hi_i), 0.5 * (lo_j + hi_j)
    diag = max(np.sqrt(((hi_i - lo_i) ** 2).sum(axis=1)).max(), np.sqrt(((hi_j - lo_j) ** 2).sum(axis=1)).max())
    reach_max = diag + reach
    origin = np.minimum(c_i.min(axis=0), c_j.min(axis=0))
    pi, pj = c_i - origin, c_j - origin
    box = None
    if period_y > 0:
        pi[:, 1], pj[:, 1] = np.mod(pi[:, 1], period_y), np.mod(pj[:, 1], period_y)
        span = np.maximum(pi.max(axis=0), pj.max(axis=0)) + 1.0
        box = [span[0], period_y, span[2]]
    ti, tj = cKDTree(pi, boxsize=box), cKDTree(pj, boxsize=box)
    cand = ti.sparse_distance_matrix(tj, reach_max, output_type="ndarray")
    a, b = cand["i"], cand["j"]
    d = np.abs(c_j[b] - c_i[a])
    if period_y > 0:
        d[:, 1] = np.minimum(d[:, 1], period_y - d[:, 1])
    gap = np.maximum(d - 0.5 * (hi_i[a] - lo_i[a]) - 0.5 * (hi_j[b] - lo_j[b]), 0.0)
    within = np.sqrt((gap * gap).sum(axis=1)) <= reach
    tiles = int(within.sum())
    slots = int((n_i[a[within]] * n_j[b[within]]).sum())
    return len(n_i), len(n_j), tiles / 2.0, slots / 2.0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("checkpoint")
    ap.add_argument("--period-y", type=float, required=True, help="the scene's width_y, m (periodic in y)")
    ap.add_argument("--reach", type=float, default=0.0, help="the adhesion's reach, m (model.adhesion_reach_m)")
    ap.add_argument("--sizes", nargs="+", default=["4x4", "4x8", "8x8"], help="cluster sizes I x J")
    ap.add_argument("--awake-only", action="store_true", help="leave out the sleepers (they are not walked)")
    a = ap.parse_args()
    x, r, x0, h = load(a.checkpoint)
    if a.awake_only:
        with h5py.File(a.checkpoint, "r") as f:
            keep = f["particles/asleep"][...] == 0
        x, r, x0, h = x[keep], r[keep], x0[keep], h[keep]
    rmax, hmax = r.max(), h.max()
    listed = pairs_within(x0, lambda i, j: r[i] + r[j] + a.reach + h[i] + h[j], 2 * rmax + a.reach + 2 * hmax,
                          a.period_y)
    in_range = pairs_within(x, lambda i, j: r[i] + r[j] + a.reach, 2 * rmax + a.reach, a.period_y)
    print(f"{a.checkpoint}: {len(r)} particles, {len(listed)} listed pairs, {len(in_range)} in range "
          f"({100.0 * len(in_range) / max(1, len(listed)):.1f} % of listed)")
    print(f"{'tile':>6} {'clusters I/J':>9} {'tiles':>9} {'slots':>10} {'listed/slot':>12} {'in range/slot':>14} "
          f"{'slots/contact':>14}")
    for spec in a.sizes:
        ci, cj = (int(v) for v in spec.split("x"))
        n_i, n_j, tiles, slots = tile_count(x0, r, h, clusters(x0, r, ci), clusters(x0, r, cj), a.reach,
                                            a.period_y)
        print(f"{spec:>6} {f'{n_i}/{n_j}':>9} {tiles:>9.0f} {slots:>10.0f} {len(listed) / slots:>12.3f} "
              f"{len(in_range) / slots:>14.3f} {slots / max(1, len(in_range)):>14.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
