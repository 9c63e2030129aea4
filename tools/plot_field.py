#!/usr/bin/python3
"""Draw the packing-fraction field of a spreadsim result as a heat map PNG.

Reads result.h5: /field/packing_fraction (2D, [ny][nx]), /field/x_centre_m and /field/y_centre_m (1D bin
centres), the layer height map if present (/field/layer_height_m, same shape) as a second panel, and the scalar
attributes of /summary (packing_fraction_mean/std, mean layer height) for the title.

    /usr/bin/python3 tools/plot_field.py result.h5 -o field.png
"""
import argparse
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

HEIGHT_NAMES = ("layer_height_m", "height_m", "layer_height")


def read_summary(f):
    if "summary" not in f:
        return {}
    out = {}
    for k, v in f["summary"].attrs.items():
        if isinstance(v, bytes):
            v = v.decode("utf-8", "replace")
        out[k] = v
    return out


def edges(centres):
    """Bin edges from bin centres (uniform or not)."""
    c = np.asarray(centres, dtype=float)
    if c.size == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("result", help="result.h5 written by spreadsim")
    ap.add_argument("-o", "--output", default="field.png", help="PNG to write (default: field.png)")
    ap.add_argument("--vmin", type=float, default=None, help="colour scale minimum of the packing fraction")
    ap.add_argument("--vmax", type=float, default=None, help="colour scale maximum of the packing fraction")
    ap.add_argument("--dpi", type=int, default=150)
    args = ap.parse_args(argv)

    with h5py.File(args.result, "r") as f:
        if "field/packing_fraction" not in f:
            sys.exit(f"{args.result}: no /field/packing_fraction dataset")
        phi = np.asarray(f["field/packing_fraction"][...], dtype=float)
        if phi.ndim != 2:
            sys.exit(f"/field/packing_fraction must be 2D [ny][nx], got shape {phi.shape}")
        ny, nx = phi.shape
        x = f["field/x_centre_m"][...] if "field/x_centre_m" in f else np.arange(nx) + 0.5
        y = f["field/y_centre_m"][...] if "field/y_centre_m" in f else np.arange(ny) + 0.5
        height = None
        for name in HEIGHT_NAMES:
            if f"field/{name}" in f and f[f"field/{name}"].shape == phi.shape:
                height = np.asarray(f[f"field/{name}"][...], dtype=float)
                break
        summary = read_summary(f)

    if len(x) != nx or len(y) != ny:
        sys.exit(f"bin centres ({len(x)} x, {len(y)} y) do not match the field's shape {phi.shape}")
    xe_mm, ye_mm = edges(x) * 1e3, edges(y) * 1e3
    panels = 2 if height is not None else 1
    fig, axes = plt.subplots(panels, 1, figsize=(10, 2.6 * panels + 0.6), squeeze=False)

    ax = axes[0][0]
    mesh = ax.pcolormesh(xe_mm, ye_mm, phi, cmap="viridis", vmin=args.vmin, vmax=args.vmax, shading="flat")
    fig.colorbar(mesh, ax=ax, label="packing fraction")
    ax.set_ylabel("y [mm]")
    ax.set_aspect("equal")
    title = "packing fraction"
    mean = summary.get("packing_fraction_mean", np.nanmean(phi))
    std = summary.get("packing_fraction_std", np.nanstd(phi))
    title += f": mean {float(mean):.4f}, std {float(std):.4f}"
    ax.set_title(title)

    if height is not None:
        ax = axes[1][0]
        mesh = ax.pcolormesh(xe_mm, ye_mm, height * 1e6, cmap="magma", shading="flat")
        fig.colorbar(mesh, ax=ax, label="layer height [um]")
        ax.set_ylabel("y [mm]")
        ax.set_aspect("equal")
        h_mean = None
        for key in ("layer_height_mean_m", "mean_layer_height_m", "layer_height_m"):
            if key in summary:
                h_mean = float(summary[key])
                break
        if h_mean is None:
            h_mean = float(np.nanmean(height))
        ax.set_title(f"layer height: mean {h_mean * 1e6:.1f} um")
    axes[-1][0].set_xlabel("x [mm]")
    name = summary.get("name") or summary.get("scene_name")
    if name:
        fig.suptitle(str(name))
    fig.tight_layout()
    fig.savefig(args.output, dpi=args.dpi)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
