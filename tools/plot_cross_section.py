#!/usr/bin/python3
"""The spreading seen from the side: x-z cross-sections of a run's particle snapshots, and an animation.

    /usr/bin/python3 tools/plot_cross_section.py RESULT.h5 -o cross_section.png [--times 0.3,0.5,0.7]
    /usr/bin/python3 tools/plot_cross_section.py RESULT.h5 --gif spreading.gif [--every 2 --fps 8]

The run needs snapshots (`--set output.snapshot_interval=20 ms` before it starts): /snapshots/<k> of result.h5
hold each particle's position, velocity, radius and id at time_s. A slab of the periodic width (--slab-um,
centred on the width) is drawn, each particle as a disc of its radius coloured by its speed. The tools and the
piston are placed at the pose each snapshot stores (/snapshots/<k>/bodies/<name>/centre_m; a result of an older
build has none, and then their /tools/<name>/position_m sample interpolated at the snapshot's time), their shapes
taken from the scene text of /summary (with its --set overrides): the roller as its outer circle (a flexible
roller as its undeformed core and outer circles: the rubber's deformation is not recorded), the blade as
its rectangle, the substrate, the reservoir's rear wall and the piston as boxes; the fill's side walls while the
piston has not yet moved.

Moments (the PNG): --times in seconds, or by default the snapshots nearest the moments the tool's reference
point (a roller's centre, a blade's front face) passes the quality window's start, middle and end.
Exit status: 0, 2 for a file without snapshots or a time outside them.
"""
import argparse
import re
import sys
import tomllib

import h5py
import numpy as np

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.collections import EllipseCollection  # noqa: E402
from matplotlib.patches import Circle, Rectangle  # noqa: E402

WALL_THICKNESS_M = 1e-3  # runtime/setup/body_setup.hpp kWallThickness_m: walls are boxes this thick
LENGTH_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "μm": 1e-6, "nm": 1e-9}


# ---- the scene, from the text /summary stores (its --set overrides are comments: applied here) ----

def toml_value(text):
    try:
        return tomllib.loads("v = " + text)["v"]
    except tomllib.TOMLDecodeError:
        return text.strip()  # spreadsim takes text that is not a TOML value as a string


def apply_override(doc, key, value):
    parts = re.sub(r"\[(\d+)\]", r".\1", key).split(".")
    node = doc
    for i, p in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(node, list):
            hit = [e for e in node if e.get("name", e.get("kind")) == p]
            if not hit and p.isdigit() and int(p) < len(node):
                hit = [node[int(p)]]
            if not hit:
                raise KeyError(key)
            node = hit[0]
            if last:
                raise KeyError(key)
            continue
        if last:
            node[p] = value
        else:
            node = node.setdefault(p, {})


def scene_from_text(text):
    doc = tomllib.loads(text)
    for line in text.splitlines():
        m = re.match(r"#\s*--set\s+([^=\s]+)=(.*)$", line)
        if m:
            try:
                apply_override(doc, m.group(1), toml_value(m.group(2)))
            except KeyError:
                pass  # a key this picture does not need
    return doc


def length(v, default):
    if v is None:
        return default
    if isinstance(v, (int, float)):
        return float(v)
    m = re.match(r"\s*([-+0-9.eE]+)\s*(\S+)\s*$", str(v))
    if not m or m.group(2) not in LENGTH_UNITS:
        raise ValueError(f"not a length: {v!r}")
    return float(m.group(1)) * LENGTH_UNITS[m.group(2)]


def geometry(scene):
    g = scene.get("geometry", {})
    res_len = length(g.get("reservoir_length"), 1e-3)
    x0 = length(g.get("reservoir_x0"), -res_len)
    z_sub = length(g.get("substrate_z"), 0.0)
    pk = scene.get("packing", {})
    w0 = length(pk.get("window_start"), 3e-3)
    return {"width": length(g.get("width_y"), 1e-3), "x0": x0, "x1": x0 + res_len,
            "depth": length(g.get("reservoir_depth"), 2e-3), "bed": length(g.get("bed_length"), 12e-3),
            "z_sub": z_sub, "z_rim": length(g.get("reservoir_top_z"), z_sub),
            "window": (w0, w0 + length(pk.get("window_length"), 5e-3))}


def tools(scene):
    out = []
    for t in scene.get("tool", []):
        kind = t.get("kind")
        out.append({"kind": kind, "name": t.get("name", kind), "gap": length(t.get("gap"), 100e-6),
                    "diameter": length(t.get("diameter"), 10e-3),
                    "core": length(t.get("core_diameter"), 8e-3),
                    "thickness": length(t.get("thickness"), 2e-3), "height": length(t.get("height"), 5e-3)})
    return out


# ---- the run ----

class Run:
    def __init__(self, path):
        self.path = path
        self.f = h5py.File(path, "r")
        if "snapshots" not in self.f or len(self.f["snapshots"]) == 0:
            sys.stderr.write(f"error: {path} has no /snapshots: run the case with "
                             "--set output.snapshot_interval=... (README \"Output\")\n")
            sys.exit(2)
        keys = sorted((int(k) for k in self.f["snapshots"] if k.isdigit()))
        self.snaps = [(float(self.f[f"snapshots/{k}"].attrs["time_s"]), k) for k in keys]
        text = self.f["summary"].attrs["scene"]
        self.scene = scene_from_text(text.decode() if isinstance(text, bytes) else str(text))
        self.geo = geometry(self.scene)
        self.tools = tools(self.scene)

    def body_position(self, name, t, k=None):
        """The body's reference point at time t: snapshot k's stored pose where it has one (results since
        2026-12-25), else interpolated in its /tools series (None: not recorded)."""
        if k is not None:
            stored = self.f.get(f"snapshots/{k}/bodies/{name}/centre_m")
            if stored is not None:
                return np.asarray(stored[()], dtype=float)
        g = self.f.get(f"tools/{name}")
        if g is None or len(g["time_s"]) == 0:
            return None
        ts, pos = g["time_s"][()], g["position_m"][()]
        return np.array([np.interp(t, ts, pos[:, i]) for i in range(3)])

    def piston_start_time(self):
        g = self.f.get("tools/piston")
        if g is None:
            return None
        z = g["position_m"][:, 2]
        moved = np.nonzero(np.abs(z - z[0]) > 1e-9)[0]
        return float(g["time_s"][moved[0]]) if len(moved) else float("inf")

    def snapshot(self, k):
        g = self.f[f"snapshots/{k}"]
        return g["position"][()], g["velocity"][()], g["radius"][()]

    def nearest(self, t):
        return min(self.snaps, key=lambda s: abs(s[0] - t))

    def default_moments(self):
        """Snapshots nearest the tool's passage over the window's start, middle and end."""
        if not self.tools:
            return [self.snaps[len(self.snaps) * i // 4] for i in (1, 2, 3)]
        g = self.f.get(f"tools/{self.tools[0]['name']}")
        w0, w1 = self.geo["window"]
        out = []
        for x in (w0, 0.5 * (w0 + w1), w1):
            past = np.nonzero(g["position_m"][:, 0] >= x)[0] if g is not None else []
            t = float(g["time_s"][past[0]]) if len(past) else self.snaps[-1][0]
            out.append(self.nearest(t))
        return out


# ---- drawing ----

def draw(ax, run, k, t, slab_m, vmax, xlim, zlim):
    geo = run.geo
    mm = 1e3

    def box(x_lo, z_lo, x_hi, z_hi, **style):
        style = {"facecolor": "0.75", "edgecolor": "0.35", "lw": 0.8, "zorder": 1, **style}
        ax.add_patch(Rectangle((x_lo * mm, z_lo * mm), (x_hi - x_lo) * mm, (z_hi - z_lo) * mm, **style))

    bottom = geo["z_sub"] - geo["depth"] - WALL_THICKNESS_M
    box(geo["x1"], bottom - WALL_THICKNESS_M, geo["bed"], geo["z_sub"])  # substrate (and reservoir front)
    box(geo["x0"] - WALL_THICKNESS_M, bottom - WALL_THICKNESS_M, geo["x0"], geo["z_rim"])  # rear wall
    piston = run.body_position("piston", t, k)
    if piston is not None:
        top = piston[2] + 0.5 * WALL_THICKNESS_M
        box(geo["x0"], top - WALL_THICKNESS_M, geo["x1"], top, facecolor="0.55")
    if t < run.piston_start_time():
        for name in ("fill_rear", "fill_front"):
            p = run.body_position(name, t, k)
            if p is not None:
                box(p[0] - 0.5 * WALL_THICKNESS_M, geo["z_rim"], p[0] + 0.5 * WALL_THICKNESS_M, zlim[1],
                    facecolor="0.9", ls="--", lw=0.5)
    w0, w1 = geo["window"]
    ax.axvspan(w0 * mm, w1 * mm, color="tab:green", alpha=0.06, zorder=0)

    pos, vel, rad = run.snapshot(k)
    yc = 0.5 * geo["width"]
    keep = np.abs(pos[:, 1] - yc) <= 0.5 * slab_m
    pos, vel, rad = pos[keep], vel[keep], rad[keep]
    speed = np.linalg.norm(vel, axis=1) * 1e3
    order = np.argsort(-pos[:, 1])  # nearer the viewer (smaller y) drawn last
    discs = EllipseCollection(2e3 * rad[order], 2e3 * rad[order], np.zeros(len(order)), units="xy",
                              offsets=pos[order][:, [0, 2]] * 1e3, offset_transform=ax.transData, cmap="viridis",
                              linewidths=0, zorder=2)
    discs.set_array(speed[order])
    discs.set_clim(0.0, vmax)
    ax.add_collection(discs)

    for tool in run.tools:
        p = run.body_position(tool["name"], t, k)
        if p is None:
            continue
        style = dict(facecolor="tab:red", edgecolor="darkred", alpha=0.35, lw=1.0, zorder=3)
        if tool["kind"] == "blade":
            ax.add_patch(Rectangle(((p[0] - tool["thickness"]) * 1e3, p[2] * 1e3), tool["thickness"] * 1e3,
                                   tool["height"] * 1e3, **style))
        else:
            ax.add_patch(Circle((p[0] * 1e3, p[2] * 1e3), 0.5e3 * tool["diameter"], **style))
            if tool["kind"] == "flexible_roller":
                ax.add_patch(Circle((p[0] * 1e3, p[2] * 1e3), 0.5e3 * tool["core"], fill=False, ls="--",
                                    edgecolor="darkred", lw=0.8, zorder=3))
    ax.set_xlim(*(v * 1e3 for v in xlim))
    ax.set_ylim(*(v * 1e3 for v in zlim))
    ax.set_aspect("equal")
    ax.set_ylabel("z [mm]")
    ax.set_title(f"t = {t * 1e3:.1f} ms ({len(pos)} particles in a {slab_m * 1e6:.0f} um slab)", fontsize=9)
    return discs


def limits(run, args):
    geo = run.geo
    xlim = (args.xlim_mm[0] * 1e-3, args.xlim_mm[1] * 1e-3) if args.xlim_mm else (
        geo["x0"] - 0.3e-3, geo["bed"] + 0.2e-3)
    zlim = (args.zlim_mm[0] * 1e-3, args.zlim_mm[1] * 1e-3) if args.zlim_mm else (
        geo["z_sub"] - 0.3e-3, geo["z_sub"] + 1.5e-3)
    return xlim, zlim


def speed_scale(run, frames, args):
    if args.vmax_mm_s:
        return args.vmax_mm_s
    speeds = np.concatenate([np.linalg.norm(run.snapshot(k)[1], axis=1) for _, k in frames]) * 1e3
    return max(float(np.percentile(speeds, 99)), 1e-3)


def figure_size(xlim, zlim, width_in, panels):
    aspect = (zlim[1] - zlim[0]) / (xlim[1] - xlim[0])
    return width_in, panels * (0.88 * width_in * aspect + 0.5) + 0.5


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n".join(__doc__.splitlines()[2:]))
    ap.add_argument("result", help="result.h5 of a run with snapshots")
    ap.add_argument("-o", "--output", default=None, help="PNG of the moments (default: cross_section.png "
                    "unless only --gif is given)")
    ap.add_argument("--times", default=None, help="moments in seconds, comma-separated (nearest snapshots)")
    ap.add_argument("--gif", default=None, help="write an animation of every --every-th snapshot here")
    ap.add_argument("--every", type=int, default=1, help="animation: every N-th snapshot (default 1)")
    ap.add_argument("--fps", type=float, default=8.0, help="animation frames per second (default 8)")
    ap.add_argument("--slab-um", type=float, default=100.0, help="slab of the width drawn, um (default 100)")
    ap.add_argument("--xlim-mm", type=float, nargs=2, default=None, help="x range, mm")
    ap.add_argument("--zlim-mm", type=float, nargs=2, default=None, help="z range, mm")
    ap.add_argument("--vmax-mm-s", type=float, default=None, help="speed colour scale top (default: 99th pct)")
    ap.add_argument("--width-in", type=float, default=10.0, help="figure width, inches (default 10)")
    ap.add_argument("--dpi", type=int, default=130, help="PNG dpi (default 130)")
    ap.add_argument("--gif-dpi", type=int, default=70, help="animation dpi (default 70)")
    args = ap.parse_args(argv)
    if args.every < 1:
        ap.error("--every must be at least 1")
    if args.output is None and args.gif is None:
        args.output = "cross_section.png"

    run = Run(args.result)
    slab = min(args.slab_um * 1e-6, run.geo["width"])
    xlim, zlim = limits(run, args)

    if args.output:
        if args.times:
            t_first, t_last = run.snaps[0][0], run.snaps[-1][0]
            moments = []
            for text in args.times.split(","):
                t = float(text)
                if not t_first - 1e-9 <= t <= t_last + 1e-9:
                    sys.stderr.write(f"error: --times {t}: the snapshots span {t_first:.4g} to {t_last:.4g} s\n")
                    return 2
                moments.append(run.nearest(t))
        else:
            moments = run.default_moments()
        vmax = speed_scale(run, moments, args)
        fig, axes = plt.subplots(len(moments), 1, figsize=figure_size(xlim, zlim, args.width_in, len(moments)),
                                 squeeze=False, layout="constrained")
        for ax, (t, k) in zip(axes[:, 0], moments):
            discs = draw(ax, run, k, t, slab, vmax, xlim, zlim)
        axes[-1, 0].set_xlabel("x [mm] (spreading direction; the bed starts at 0, the window shaded)")
        fig.colorbar(discs, ax=axes[:, 0].tolist(), label="speed [mm/s]", shrink=0.9, aspect=30, pad=0.01)
        fig.suptitle(f"{run.scene.get('scene', {}).get('name', '')}: x-z cross-section", fontsize=10)
        fig.savefig(args.output, dpi=args.dpi)
        plt.close(fig)
        print(f"wrote {args.output} (snapshots at t = {', '.join(f'{t * 1e3:.1f}' for t, _ in moments)} ms)")

    if args.gif:
        from matplotlib.animation import PillowWriter

        frames = run.snaps[::args.every]
        vmax = speed_scale(run, frames, args)
        fig, ax = plt.subplots(figsize=figure_size(xlim, zlim, args.width_in * 0.8, 1), layout="constrained")
        writer = PillowWriter(fps=args.fps)
        with writer.saving(fig, args.gif, dpi=args.gif_dpi):
            for t, k in frames:
                ax.clear()
                draw(ax, run, k, t, slab, vmax, xlim, zlim)
                ax.set_xlabel(f"x [mm]; colour: speed 0 to {vmax:.0f} mm/s")
                writer.grab_frame()
        plt.close(fig)
        print(f"wrote {args.gif} ({len(frames)} frames)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
