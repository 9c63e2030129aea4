#!/usr/bin/python3
"""A spreadsim checkpoint of a blade scene in its spread stage -> the same start for LIGGGHTS (and LAMMPS).

    /usr/bin/python3 benchmarks/peers_spreading/ck2liggghts.py CK.h5 OUTDIR

Writes into OUTDIR:
  start.data   the particles (LAMMPS/LIGGGHTS data file, atom_style granular / sphere: id type diameter
               density x y z; Velocities: id vx vy vz wx wy wz), type 1 = powder, type 2 = the walls
  blade.stl    the blade at the checkpoint's time: its cross-section rectangle (thickness x height, front face
               at x_front, bottom at substrate + gap) extruded over y in [0, width_y], in triangles of at most
               FACET_M a side (LIGGGHTS' periodic meshes fail an assertion with elements as long as the box)
  vars.in      the variables both inputs include: dt, skin, the blade's pose and velocity, the laws' numbers
               (E, nu, e, mu, mu_r, gamma; LAMMPS' k_roll and x_gamma_t)
  lig_props.in LIGGGHTS' material properties per type, with the SJKR cohesion energy densities
  start.json   what was converted: the pose, the laws and the conversions (k_c), for the record

The walls at that moment: the substrate, the piston top (risen level with it) and the reservoir's rear wall top
all lie in z = substrate_z, so one plane stands for them (LIGGGHTS `wall/gran ... zplane`); the blade is a mesh
moved at the spread velocity. y is periodic (width_y); x and z are the scene's kept domain.

The cohesion: spreadsim's adhesion is a constant DMT pull-off 4 pi gamma R while in contact (plus a van der
Waals tail over 0.135 um outside it); LIGGGHTS' `cohesion sjkr` adds k_c x (the overlap's contact area) to the
Hertz force. k_c is chosen so that the largest pull of Hertz + SJKR (its maximum over the overlap) equals
4 pi gamma R at the powder's number-median radius: R* = r50/2 for a particle pair (type 1-1), R* = r50 against a
wall (type 1-2, with the wall's surface energy). For a small overlap the area is 2 pi R* delta and the maximum is
(2/3) pi^3 k_c^3 R*^2 / E*^2, so k_c ~ (6 gamma E*^2 / (pi^2 R*))^(1/3); the script solves it with LIGGGHTS'
exact lens area. SJKR's pull grows as R*^2 and DMT's as R*, so they agree at r50 only.
Only the keys the blade scenes use are read; a scene with other tools or surfaces that differ from the powder's
(friction, rolling friction, modulus) is refused.
"""
import json
import math
import os
import re
import sys
import tomllib

import h5py
import numpy as np

UNITS = {  # SI factor of the units a scene's quantities use here
    "m": 1.0, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "nm": 1e-9, "m/s": 1.0, "mm/s": 1e-3, "um/s": 1e-6,
    "s": 1.0, "ms": 1e-3, "us": 1e-6, "Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "GPa": 1e9, "J/m^2": 1.0,
    "mJ/m^2": 1e-3, "uJ/m^2": 1e-6, "kg/m^3": 1.0, "J": 1.0,
}
STAGES = ["fill", "settle", "piston", "spread", "final_settle", "fixed_steps", "done"]


def die(msg):
    sys.stderr.write("ck2liggghts: error: " + msg + "\n")
    sys.exit(2)


def quantity(v, what):
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return float(v)
    m = re.fullmatch(r"\s*([-+0-9.eE]+)\s*(\S+)\s*", str(v))
    if not m or m.group(2) not in UNITS:
        die(f"{what}: cannot read the quantity {v!r} (units known here: {', '.join(UNITS)})")
    return float(m.group(1)) * UNITS[m.group(2)]


def scene_with_overrides(text):
    """The scene's TOML with its '# --set K=V' lines applied (dotted keys, arrays of tables by name)."""
    doc = tomllib.loads(text)
    for line in text.splitlines():
        m = re.fullmatch(r"# --set ([^=]+)=(.*)", line.strip())
        if not m:
            continue
        key, val = m.group(1).strip(), m.group(2).strip()
        try:
            val = tomllib.loads("v = " + val)["v"]
        except tomllib.TOMLDecodeError:
            pass  # a bare string, as the scene parser takes it
        parts = key.split(".")
        node = doc
        for k, p in enumerate(parts[:-1]):
            nxt = node.get(p)
            if isinstance(nxt, list):  # [[material]] / [[tool]]: the element named parts[k+1]
                hit = [e for e in nxt if e.get("name", e.get("kind")) == parts[k + 1]]
                if not hit:
                    if p == "material" and not nxt:
                        hit = [{"name": parts[k + 1]}]
                        nxt.append(hit[0])
                    else:
                        die(f"override {key}: no {p} named {parts[k + 1]}")
                node = hit[0]
                parts_rest = parts[k + 2:-1]
                for q in parts_rest:
                    node = node.setdefault(q, {})
                break
            if nxt is None and p == "material":
                doc["material"] = [{"name": parts[k + 1]}]
                node = doc["material"][0]
                break
            node = node.setdefault(p, {})
        node[parts[-1]] = val
    return doc


def sjkr_kc(gamma, e_star, r_star, wall):
    """k_c [J/m^3] whose largest Hertz + SJKR pull equals 4 pi gamma R* (LIGGGHTS' contact area)."""
    target = 4.0 * math.pi * gamma * r_star
    if target <= 0.0:
        return 0.0

    def max_pull(kc):
        # pair: two spheres of radius 2 R* (equal radii), wall: a sphere of radius R* on a plane
        ri = r_star if wall else 2.0 * r_star
        d = np.linspace(1e-6, 0.3, 20000) * r_star
        if wall:
            area = math.pi * (ri * ri - (ri - d) ** 2)
        else:
            r = 2.0 * ri - d
            area = -math.pi / 4.0 * ((r - 2 * ri) * r * r * (r + 2 * ri)) / (r * r)
        return np.max(kc * area - 4.0 / 3.0 * e_star * math.sqrt(r_star) * d ** 1.5)

    lo, hi = 0.0, 1.0
    while max_pull(hi) < target:
        hi *= 2.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if max_pull(mid) < target else (lo, mid)
    return 0.5 * (lo + hi)


def main():
    if len(sys.argv) not in (3, 4):
        die("usage: ck2liggghts.py CHECKPOINT.h5 OUTDIR [FACET_M (the blade mesh's cell size, default 1e-4)]")
    ck, out = sys.argv[1], sys.argv[2]
    facet_m = float(sys.argv[3]) if len(sys.argv) == 4 else 1e-4
    os.makedirs(out, exist_ok=True)
    with h5py.File(ck, "r") as f:
        c = f["checkpoint"].attrs
        text = c["scene"]
        text = text.decode() if isinstance(text, bytes) else str(text)
        stage = STAGES[int(c["stage"])]
        t = float(c["time_s"])
        dt = float(c["dt_s"])
        p = {k: f["particles/" + k][()] for k in ("id", "position", "velocity", "angular_velocity", "radius",
                                                  "inv_mass", "asleep", "material")}
        motion_start = f["walls/motion_start_s"][()]
        names = [f["series"][str(b)].attrs["name"] for b in range(len(f["series"]))]
        names = [n.decode() if isinstance(n, bytes) else str(n) for n in names]
        series = {n: (f["series"][str(b)]["time_s"][()], f["series"][str(b)]["position_m"][()])
                  for b, n in enumerate(names)}
    if stage != "spread":
        die(f"checkpoint {ck} is in stage {stage}: make it in the spread (bench_scene --make-checkpoint "
            "--spread-steps K)")
    doc = scene_with_overrides(text)
    num = doc.get("numerics", {})
    geo = doc.get("geometry", {})
    stg = doc.get("stages", {})
    contact = doc.get("contact", {})
    mats = doc.get("material", []) or [{"name": "ti64"}]
    mat = mats[0]
    law = contact.get("normal_law", "linear")
    if law != "hertz_mindlin":
        die(f"the checkpoint's scene has normal_law = {law}: make it with "
            "--set contact.normal_law=hertz_mindlin (LIGGGHTS' cohesion needs Hertz)")
    E = quantity(mat.get("young_modulus", 0.0), "young_modulus")
    nu = float(mat.get("poisson_ratio", 0.342))
    rest = float(mat.get("restitution", 0.4))
    mu = float(mat.get("friction", 0.4))
    mu_r = float(mat.get("rolling_friction", 0.07))
    gamma = quantity(mat.get("surface_energy", "0.64 mJ/m^2"), "surface_energy")
    tools = doc.get("tool", [])
    if len(tools) != 1 or tools[0].get("kind") != "blade":
        die("the scene must have exactly one tool, a blade")
    tool = tools[0]
    surfaces = {"substrate": geo.get("substrate", {}), "blade": tool.get("surface", {})}
    gamma_wall = {}
    for name, s in surfaces.items():
        for key, mine in (("friction", mu), ("rolling_friction", mu_r), ("restitution", rest),
                          ("poisson_ratio", nu)):
            if key in s and float(s[key]) != mine:
                die(f"the {name} surface's {key} differs from the powder's: not converted")
        if "young_modulus" in s and quantity(s["young_modulus"], "young_modulus") != E:
            die(f"the {name} surface's young_modulus differs from the powder's: not converted")
        gamma_wall[name] = quantity(s.get("surface_energy", gamma), "surface_energy")
    if gamma_wall["substrate"] != gamma_wall["blade"]:
        die("substrate and blade surface energies differ: one wall type here")
    width_y = quantity(geo.get("width_y", "1 mm"), "width_y")
    res_len = quantity(geo.get("reservoir_length", "1 mm"), "reservoir_length")
    x0 = quantity(geo.get("reservoir_x0", -res_len), "reservoir_x0")
    z_sub = quantity(geo.get("substrate_z", 0.0), "substrate_z")
    bed = quantity(geo.get("bed_length", "12 mm"), "bed_length")
    thick = quantity(tool.get("thickness", "2 mm"), "thickness")
    height = quantity(tool.get("height", "5 mm"), "height")
    gap = quantity(tool.get("gap", "100 um"), "gap")
    start_x = quantity(tool.get("start_x", x0 - 0.5e-3), "start_x")
    motion = tool.get("motion", {})
    v = motion.get("velocity", stg.get("spread_velocity", "50 mm/s"))
    if isinstance(v, list):
        die("a vector blade velocity is not converted")
    v = quantity(v, "velocity")
    if quantity(motion.get("ramp_time", 0.0), "ramp_time") != 0.0:
        die("a ramped blade is not converted")
    t_move = motion_start[names.index(tool.get("name", "blade"))] + quantity(motion.get("start_time", 0.0),
                                                                            "start_time")
    x_front = start_x + v * max(0.0, t - t_move)
    st, sp = series[tool.get("name", "blade")]
    if len(st):  # the run's own record of the blade, carried to the checkpoint's time
        x_rec = sp[-1][0] + v * (t - st[-1]) if st[-1] >= t_move else None
        if x_rec is not None and abs(x_rec - x_front) > 1e-9:
            die(f"the blade's pose from the scene ({x_front}) and from its series ({x_rec}) differ")
    skin = quantity(num.get("skin", "8.1 um"), "skin")
    nu_fac = 2.0 * (1.0 - nu * nu) / E
    e_star = 1.0 / nu_fac  # both bodies of this material (the walls have the particle's modulus)
    n = len(p["radius"])
    r = p["radius"]
    rho = 1.0 / (p["inv_mass"] * 4.0 / 3.0 * math.pi * r ** 3)
    r50 = float(np.median(r))
    kc_pp = sjkr_kc(gamma, e_star, 0.5 * r50, wall=False)
    kc_pw = sjkr_kc(gamma_wall["substrate"], e_star, r50, wall=True)
    x, vel, w = p["position"], p["velocity"], p["angular_velocity"]
    if np.any(x[:, 2] < z_sub):
        die("particle centres below the substrate plane: the plane would not stand for the walls")
    if np.any(p["material"] != 0):
        die("particles of a second material: one powder type here")
    if np.any(p["asleep"]):
        sys.stderr.write("ck2liggghts: note: sleeping particles in the checkpoint (their velocities are 0)\n")
    # x: LIGGGHTS-PUBLIC has no load balancing, and its ranks cut the box into equal slabs along x, so the box
    # is centred on the particles' median x (its middle cut then halves the particles) and reaches past the
    # blade's rear and the farthest particle by `pad`. Particles that leave it are lost (none in a short window).
    pad = 1.0e-3
    xm = float(np.median(p["position"][:, 0]))
    half = max(xm - (x_front - thick), float(p["position"][:, 0].max()) - xm) + pad
    box = (xm - half, xm + half, 0.0, width_y, z_sub - 0.5e-3, max(z_sub + 10e-3, z_sub + gap + height + 2e-3))
    order = np.argsort(p["id"])
    with open(os.path.join(out, "start.data"), "w") as d:
        d.write(f"spreadsim checkpoint {os.path.basename(ck)}: stage spread, t = {t:.9g} s, {n} particles\n\n")
        d.write(f"{n} atoms\n2 atom types\n\n")
        d.write(f"{box[0]:.9e} {box[1]:.9e} xlo xhi\n{box[2]:.9e} {box[3]:.9e} ylo yhi\n"
                f"{box[4]:.9e} {box[5]:.9e} zlo zhi\n\nAtoms\n\n")
        for k in order:
            y = x[k, 1] % width_y
            d.write(f"{int(p['id'][k]) + 1} 1 {2 * r[k]:.12e} {rho[k]:.10g} {x[k, 0]:.12e} {y:.12e} "
                    f"{x[k, 2]:.12e}\n")
        d.write("\nVelocities\n\n")
        for k in order:
            d.write(f"{int(p['id'][k]) + 1} {vel[k, 0]:.12e} {vel[k, 1]:.12e} {vel[k, 2]:.12e} "
                    f"{w[k, 0]:.12e} {w[k, 1]:.12e} {w[k, 2]:.12e}\n")
    # The blade: front face x = x_front, bottom z = z_sub + gap, outward normals (counter-clockwise seen from
    # outside). y spans exactly the periodic width: a wrapped particle (0 <= y < width) sees a face, not an end,
    # and every element's centre lies in the box (LIGGGHTS drops elements outside it as lost).
    xb, zb = x_front, z_sub + gap
    ya, yb = 0.0, width_y
    corners = [(xb - thick, zb), (xb, zb), (xb, zb + height), (xb - thick, zb + height)]
    with open(os.path.join(out, "blade.stl"), "w") as s:
        s.write("solid blade\n")
        for k in range(4):
            (xa, za), (xc, zc) = corners[k], corners[(k + 1) % 4]
            nx, nz = zc - za, -(xc - xa)  # outward normal of the edge a -> c (polygon counter-clockwise in x-z)
            ln = math.hypot(nx, nz)
            nx, nz = nx / ln, nz / ln
            # the face in cells of at most facet_m a side (LIGGGHTS refuses a periodic mesh of long elements)
            nu_ = max(1, math.ceil(ln / facet_m))
            nv_ = max(1, math.ceil((yb - ya) / facet_m))
            for iu in range(nu_):
                for iv in range(nv_):
                    u0, u1 = iu / nu_, (iu + 1) / nu_
                    y0, y1 = ya + (yb - ya) * iv / nv_, ya + (yb - ya) * (iv + 1) / nv_
                    pa = (xa + (xc - xa) * u0, za + (zc - za) * u0)
                    pc = (xa + (xc - xa) * u1, za + (zc - za) * u1)
                    quad = [(pa[0], y0, pa[1]), (pc[0], y0, pc[1]), (pc[0], y1, pc[1]), (pa[0], y1, pa[1])]
                    for tri in ((0, 1, 2), (0, 2, 3)):
                        a, b, cc = (np.array(quad[i]) for i in tri)
                        if np.dot(np.cross(b - a, cc - a), [nx, 0.0, nz]) < 0:  # facet faces outward
                            b, cc = cc, b
                        s.write(f"  facet normal {nx:.6e} 0 {nz:.6e}\n    outer loop\n")
                        for vtx in (a, b, cc):
                            s.write(f"      vertex {vtx[0]:.12e} {vtx[1]:.12e} {vtx[2]:.12e}\n")
                        s.write("    endloop\n  endfacet\n")
        s.write("endsolid blade\n")
    g_star = E / (4.0 * (2.0 - nu) * (1.0 + nu))  # both bodies of this material
    # LAMMPS' rolling sds spring is a constant k_roll: spreadsim's k_r = S_t = 8 G* sqrt(R* delta) of a median
    # pair at an overlap of 1 % of R* (its value varies as sqrt(delta); LIGGGHTS' epsd2 follows the overlap).
    k_roll = 8.0 * g_star * math.sqrt(0.5 * r50 * 0.01 * 0.5 * r50)
    x_gamma_t = math.sqrt(8.0 * g_star / (2.0 * e_star))  # d_t / d_n = sqrt(S_t / S_n), as spreadsim's
    with open(os.path.join(out, "vars.in"), "w") as s:
        s.write(f"# written by ck2liggghts.py from {os.path.basename(ck)} (t = {t:.9g} s, stage spread)\n")
        for name, val in (("dt", dt), ("skin", skin), ("vblade", v), ("zsub", z_sub), ("xfront", x_front),
                          ("xrear", x_front - thick), ("zbot", z_sub + gap), ("ztop", z_sub + gap + height),
                          ("E", E), ("nu", nu), ("rest", rest), ("mu", mu), ("mur", mu_r), ("gamma", gamma),
                          ("gammawall", gamma_wall["substrate"]), ("kroll", k_roll), ("xgt", x_gamma_t)):
            s.write(f"variable {name} equal {val:.12e}\n")
        s.write(f"variable natoms equal {n}\n")
    with open(os.path.join(out, "lig_props.in"), "w") as s:
        s.write("# LIGGGHTS properties: type 1 = powder, type 2 = walls (substrate plane, blade mesh); one material,\n"
                "# the walls with their own surface energy (k_c for 1-2). LIGGGHTS hertz damps with\n"
                "# gamma_n = -2 sqrt(5/6) beta sqrt(S_n m*), beta from e, as spreadsim's Hertz-Mindlin\n")
        s.write(f"fix m1 all property/global youngsModulus peratomtype {E:.9e} {E:.9e}\n")
        s.write(f"fix m2 all property/global poissonsRatio peratomtype {nu} {nu}\n")
        s.write(f"fix m3 all property/global coefficientRestitution peratomtypepair 2 {rest} {rest} {rest} "
                f"{rest}\n")
        s.write(f"fix m4 all property/global coefficientFriction peratomtypepair 2 {mu} {mu} {mu} {mu}\n")
        s.write(f"fix m5 all property/global coefficientRollingFriction peratomtypepair 2 {mu_r} {mu_r} "
                f"{mu_r} {mu_r}\n")
        s.write(f"fix m6 all property/global cohesionEnergyDensity peratomtypepair 2 {kc_pp:.6e} "
                f"{kc_pw:.6e} {kc_pw:.6e} 0.0\n")
    info = {"checkpoint": os.path.abspath(ck), "time_s": t, "dt_s": dt, "particles": n,
            "stage": stage, "skin_m": skin, "blade": {"x_front_m": x_front, "bottom_z_m": z_sub + gap,
                                                     "thickness_m": thick, "height_m": height,
                                                     "velocity_m_s": v, "motion_start_s": t_move},
            "box_m": box, "substrate_z_m": z_sub, "width_y_m": width_y,
            "material": {"young_modulus_pa": E, "poisson_ratio": nu, "restitution": rest, "friction": mu,
                         "rolling_friction": mu_r, "surface_energy_j_m2": gamma,
                         "wall_surface_energy_j_m2": gamma_wall["substrate"],
                         "density_kg_m3": [float(rho.min()), float(rho.max())]},
            "e_star_pa": e_star, "g_star_pa": g_star, "r50_m": r50,
            "lammps": {"k_roll_n_m": k_roll, "x_gamma_t": x_gamma_t},
            "sjkr": {"kc_pair_j_m3": kc_pp, "kc_wall_j_m3": kc_pw,
                     "pull_off_pair_n": 4 * math.pi * gamma * 0.5 * r50,
                     "pull_off_wall_n": 4 * math.pi * gamma_wall["substrate"] * r50},
            "kinetic_energy_j": float(0.5 * np.sum(vel ** 2, axis=1) @ (1.0 / p["inv_mass"]))}
    with open(os.path.join(out, "start.json"), "w") as j:
        json.dump(info, j, indent=1)
    print(f"ck2liggghts: {n} particles at t = {t:.6g} s, blade front x = {x_front * 1e3:.4f} mm "
          f"(bottom {1e6 * (z_sub + gap):.1f} um), dt {dt:.4g} s, skin {skin:.3g} m, k_c pair "
          f"{kc_pp:.5g} / wall {kc_pw:.5g} J/m^3 (r50 {r50 * 1e6:.4f} um, E* {e_star:.6g} Pa), "
          f"KE {info['kinetic_energy_j']:.4g} J")


if __name__ == "__main__":
    main()
