#!/usr/bin/env python3
"""Independent verification cases for twinmorph: parts meshed by gmsh, not by twinmorph's
own generator. Usage: make_cases.py OUTDIR. For every case, OUTDIR/NAME/ gets
  model.inp  nominal shell deck (S4R quads and/or S3 triangles, t = 1 mm, steel)
  truth.inp  the same deck, every node moved by the case's known displacement field u(X)
  scan.stl   binary STL: the nominal geometry meshed AGAIN with gmsh at half the element
             size (triangles only), then its vertices moved by the same u(X)
  case.json  description, mesh sizes, element counts, largest |u| components

How the geometry is made
  * Flat parts (plate, panel, polygon) are meshed in the plane (x, y) with gmsh/OCC and then
    mapped to 3D (identity for flat plates, a sphere of R 2000 for the crowned panel).
  * Profile parts (L bracket, filleted bracket, hat rail) are meshed UNROLLED: a rectangle
    (s, y) with s the arc length along the mid-surface profile and y along the extrusion.
    Lines at every tangent point / sharp corner of the profile are fragmented into the
    rectangle, so element edges lie exactly on the bend lines and on the ends of every arc.
    The (s, y) mesh is then mapped onto the profile (x(s), z(s)) extruded along y.
  * Model and scan use the same geometry but independent meshes (size h and h/2; the scan is
    triangles, the model quads / triangles as stated), so scan vertices are not model nodes
    (except the few geometric corner points that any mesher must keep).
  * Element orientation is made consistent (positive area in the (u, v) meshing plane).

Displacement fields (X = nominal 3D position, mm; all smooth functions of X, deterministic)
  plate_bump   c = (560, 330): w = 8 exp(-|X-c|^2 / (2*150^2)) along z (~8e-5 mm at the
               corners); in-plane u_x = 0.2 sin(pi x/900), u_y = 0.2 sin(pi y/780)
               (0 at the corners, edges only slide along themselves).
  l_bracket    bend line = y axis (x = z = 0). Rotation about it by
               beta = (2deg/2) tanh((z - x)/2 mm): flange A (z = 0) turns by -1deg, flange B
               (x = 0) by +1deg, so the bend opens by 2deg. Plus a twist (bilinear, smooth):
               u_z += 1.5 s x/60, u_x += 1.5 s z/50 with s = (y - 40)/40 (1.5 mm at the
               far corners).
  fillet_bracket  mid-surface radius 6.5 (inner 6, t 1). Rotation about the axis parallel
               to y through the arc's middle point by beta = (3deg/2) tanh((z - x)/4 mm)
               (the opening happens mostly inside the bend). Plus a bow
               u += 2 sin(pi y/80) (1, 0, 1)/sqrt(2).
  hat_rail     u_z += 4 sin(pi y/300) (bow), then a rotation about the rail axis
               (x = 0, z = 20, along y) by gamma = 2deg (y/300 - 1/2) (2deg end to end).
  crowned_panel_cutout  w along the crowned surface normal-ish direction z:
               w = 3.9 cos(pi x/400) sin(pi (y + 150)/300 + 0.4) + 2 exp(-((x+90)^2 + (y-40)^2)/(2*70^2))
               in-plane u_x = 0.8 sin(pi (y + 150)/300) cos(pi x/800),
                        u_y = 0.6 sin(pi (x + 200)/400 + 0.3).
  polygon_plate  (xc, yc) = centroid, Wx, Wy = half extents:
               w = 6 * cos(0.5 pi (x - xc)/Wx) * sin(0.5 pi (y - yc)/Wy + 0.6) / 1.0 (<= 6 mm)
               u_x = 1.5 sin(0.5 pi (y - yc)/Wy)  (shear, moves the corners)
               u_y = 0.5 cos(0.5 pi (x - xc)/Wx) sin(0.5 pi (y - yc)/Wy)
"""
import json
import math
import os
import sys

import gmsh
import numpy as np

OUT = sys.argv[1] if len(sys.argv) > 1 else "cases"
DEG = math.pi / 180.0


# --------------------------------------------------------------------------- meshing
def mesh2d(build, size_fn, mode):
    """build(occ) makes a planar OCC geometry in z = 0. size_fn(x, y) -> mesh size.
    mode: 'tri' (triangles), 'quad' (full quads), 'mixed' (blossom recombination).
    Returns (uv nodes (N,2), tris (T,3), quads (Q,4)) with 0-based indices."""
    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.option.setNumber("General.NumThreads", 1)
    gmsh.option.setNumber("Mesh.MaxNumThreads2D", 1)
    gmsh.model.add("m")
    build(gmsh.model.occ)
    gmsh.model.occ.synchronize()
    opts = dict(MeshSizeFromPoints=0, MeshSizeFromCurvature=0, MeshSizeExtendFromBoundary=0,
                RandomSeed=1)
    if mode == "tri":
        opts.update(Algorithm=6, RecombineAll=0)
    elif mode == "quad":
        opts.update(Algorithm=8, RecombineAll=1, RecombinationAlgorithm=3)
    else:
        opts.update(Algorithm=6, RecombineAll=1, RecombinationAlgorithm=0)  # alg 8 + simple recombination was not deterministic
    for k, v in opts.items():
        gmsh.option.setNumber("Mesh." + k, v)
    gmsh.model.mesh.setSizeCallback(lambda dim, tag, x, y, z, lc: float(size_fn(x, y)))
    gmsh.model.mesh.generate(2)
    gmsh.model.mesh.removeDuplicateNodes()
    tags, coords, _ = gmsh.model.mesh.getNodes()
    coords = coords.reshape(-1, 3)
    etypes, _, enodes = gmsh.model.mesh.getElements(2)
    gmsh.finalize()
    tris, quads = [], []
    for t, en in zip(etypes, enodes):
        if t == 2:
            tris.append(en.reshape(-1, 3))
        elif t == 3:
            quads.append(en.reshape(-1, 4))
        else:
            raise RuntimeError(f"unexpected element type {t}")
    tris = np.vstack(tris) if tris else np.zeros((0, 3), np.int64)
    quads = np.vstack(quads) if quads else np.zeros((0, 4), np.int64)
    # keep only nodes used by 2D elements, renumber compactly
    used = np.unique(np.concatenate([tris.ravel(), quads.ravel()]))
    pos = {int(t): i for i, t in enumerate(tags)}
    xyz = np.array([coords[pos[int(t)]] for t in used])
    remap = {int(t): i for i, t in enumerate(used)}
    f = np.vectorize(lambda t: remap[int(t)])
    tris = f(tris) if len(tris) else tris
    quads = f(quads) if len(quads) else quads
    uv = xyz[:, :2]

    def orient(el):
        if not len(el):
            return el
        p = uv[el]
        a = 0.0
        n = el.shape[1]
        for i in range(n):
            j = (i + 1) % n
            a = a + p[:, i, 0] * p[:, j, 1] - p[:, j, 0] * p[:, i, 1]
        el = el.copy()
        neg = a < 0
        el[neg] = el[neg][:, ::-1]
        return el

    return uv, orient(tris).astype(np.int64), orient(quads).astype(np.int64)


# --------------------------------------------------------------------------- profiles
class Profile:
    """Mid-surface profile in the (x, z) plane from virtual sharp corners and fillet radii.
    Produces a list of segments with their arc-length ranges."""

    def __init__(self, corners, radii):
        P = [np.array(c, float) for c in corners]
        self.segs = []  # (kind, s0, s1, data)
        s = 0.0
        n = len(P)
        # tangent trimming at each interior corner
        trims = [0.0] * n
        turns = [0.0] * n
        for i in range(1, n - 1):
            d0 = P[i] - P[i - 1]
            d1 = P[i + 1] - P[i]
            a0 = math.atan2(d0[1], d0[0])
            a1 = math.atan2(d1[1], d1[0])
            t = (a1 - a0 + math.pi) % (2 * math.pi) - math.pi
            turns[i] = t
            trims[i] = radii[i - 1] * math.tan(abs(t) / 2)
        for i in range(n - 1):
            d = P[i + 1] - P[i]
            L = np.linalg.norm(d)
            e = d / L
            a = P[i] + e * trims[i]
            b = P[i + 1] - e * trims[i + 1]
            Ls = np.linalg.norm(b - a)
            self.segs.append(("line", s, s + Ls, (a, e)))
            s += Ls
            if i + 1 < n - 1:
                R = radii[i]
                t = turns[i + 1]
                if R > 0:
                    psi0 = math.atan2(e[1], e[0])
                    sig = 1.0 if t > 0 else -1.0
                    nrm = np.array([-math.sin(psi0), math.cos(psi0)])
                    c = b + sig * R * nrm
                    La = R * abs(t)
                    self.segs.append(("arc", s, s + La, (c, R, psi0, sig)))
                    s += La
        self.length = s
        self.breaks = sorted({round(sg[1], 9) for sg in self.segs[1:]})
        self.arcs = [(sg[1], sg[2]) for sg in self.segs if sg[0] == "arc"]

    def eval(self, s):
        s = np.asarray(s, float)
        out = np.zeros((len(s), 2))
        done = np.zeros(len(s), bool)
        for k, (kind, s0, s1, data) in enumerate(self.segs):
            last = k == len(self.segs) - 1
            m = (~done) & ((s <= s1 + 1e-9) | last)
            t = s[m] - s0
            if kind == "line":
                a, e = data
                out[m] = a + t[:, None] * e
            else:
                c, R, psi0, sig = data
                psi = psi0 + sig * t / R
                nv = np.stack([-np.sin(psi), np.cos(psi)], 1)
                out[m] = c - sig * R * nv
            done |= m
        return out


def strip_mesh(prof, L, h, n_across, mode):
    S = prof.length

    def build(occ):
        r = occ.addRectangle(0, 0, 0, S, L)
        lines = []
        for sb in prof.breaks:
            p0 = occ.addPoint(sb, 0, 0)
            p1 = occ.addPoint(sb, L, 0)
            lines.append(occ.addLine(p0, p1))
        occ.fragment([(2, r)], [(1, l) for l in lines])

    def size(x, y):
        v = h
        for s0, s1 in prof.arcs:
            hb = min(h, (s1 - s0) / n_across)
            d = max(0.0, s0 - x, x - s1)
            v = min(v, hb + 0.5 * d)
        return v

    uv, tris, quads = mesh2d(build, size, mode)
    xz = prof.eval(uv[:, 0])
    X = np.stack([xz[:, 0], uv[:, 1], xz[:, 1]], 1)
    return X, tris, quads


# --------------------------------------------------------------------------- fields
def rot_y(X, beta, ax, az):
    """rotate points about the axis parallel to y through (ax, az) by beta (array):
    x' = x cos b - z sin b, z' = x sin b + z cos b (relative to the axis)."""
    dx = X[:, 0] - ax
    dz = X[:, 2] - az
    c, s = np.cos(beta), np.sin(beta)
    Y = X.copy()
    Y[:, 0] = ax + dx * c - dz * s
    Y[:, 2] = az + dx * s + dz * c
    return Y


def f_plate_bump(X):
    x, y = X[:, 0], X[:, 1]
    U = np.zeros_like(X)
    U[:, 2] = 8.0 * np.exp(-((x - 560) ** 2 + (y - 330) ** 2) / (2 * 150.0 ** 2))
    U[:, 0] = 0.2 * np.sin(np.pi * x / 900)
    U[:, 1] = 0.2 * np.sin(np.pi * y / 780)
    return X + U


def f_l_bracket(X):
    beta = (2 * DEG / 2) * np.tanh((X[:, 2] - X[:, 0]) / 2.0)
    Y = rot_y(X, beta, 0.0, 0.0)
    s = (X[:, 1] - 40) / 40
    Y[:, 2] += 1.5 * s * X[:, 0] / 60
    Y[:, 0] += 1.5 * s * X[:, 2] / 50
    return Y


R_FIL = 6.5


def f_fillet_bracket(X):
    m = R_FIL * (1 - 1 / math.sqrt(2))
    beta = (3 * DEG / 2) * np.tanh((X[:, 2] - X[:, 0]) / 4.0)
    Y = rot_y(X, beta, m, m)
    b = 2.0 * np.sin(np.pi * X[:, 1] / 80)
    Y[:, 0] += b / math.sqrt(2)
    Y[:, 2] += b / math.sqrt(2)
    return Y


def f_hat_rail(X):
    Y = X.copy()
    Y[:, 2] += 4.0 * np.sin(np.pi * X[:, 1] / 300)
    g = 2 * DEG * (X[:, 1] / 300 - 0.5)
    return rot_y(Y, g, 0.0, 20.0)


RC = 2000.0


def crown(uv):
    x, y = uv[:, 0], uv[:, 1]
    return np.stack([x, y, RC - np.sqrt(RC ** 2 - x ** 2 - y ** 2)], 1)


def f_crowned(X):
    x, y = X[:, 0], X[:, 1]
    U = np.zeros_like(X)
    U[:, 2] = 3.9 * np.cos(np.pi * x / 400) * np.sin(np.pi * (y + 150) / 300 + 0.4) \
        + 2 * np.exp(-((x + 90) ** 2 + (y - 40) ** 2) / (2 * 70.0 ** 2))
    U[:, 0] = 0.8 * np.sin(np.pi * (y + 150) / 300) * np.cos(np.pi * x / 800)
    U[:, 1] = 0.6 * np.sin(np.pi * (x + 200) / 400 + 0.3)
    return X + U


def hexagon():
    """convex hexagon with interior angles 150, 60, 150, 120, 110, 130 deg (sum 720) at its
    vertices 0..5; edge lengths are the closest to 200 mm (least squares) that close it."""
    ang = [150, 60, 150, 120, 110, 130]
    psi = 0.0
    dirs = []
    for i in range(6):
        dirs.append([math.cos(psi), math.sin(psi)])
        psi += (180 - ang[(i + 1) % 6]) * DEG  # turn at the next vertex
    D = np.array(dirs).T
    l0 = 200.0 * np.ones(6)
    lens = l0 - D.T @ np.linalg.solve(D @ D.T, D @ l0)
    assert (lens > 50).all(), lens
    pts = [np.zeros(2)]
    for i in range(5):
        pts.append(pts[-1] + lens[i] * D[:, i])
    return np.array(pts), [float(v) for v in lens], ang


HEX, HEX_EDGES, HEX_ANG = hexagon()
HW = (HEX[:, 0].max() - HEX[:, 0].min()) / 2
HH = (HEX[:, 1].max() - HEX[:, 1].min()) / 2
HXC = np.array([(HEX[:, 0].max() + HEX[:, 0].min()) / 2, (HEX[:, 1].max() + HEX[:, 1].min()) / 2])


def f_polygon(X):
    x, y = X[:, 0], X[:, 1]
    a = 0.5 * np.pi * (x - HXC[0]) / HW
    b = 0.5 * np.pi * (y - HXC[1]) / HH
    U = np.zeros_like(X)
    U[:, 2] = 6 * np.cos(a) * np.sin(b + 0.6)
    U[:, 0] = 1.5 * np.sin(b)
    U[:, 1] = 0.5 * np.cos(a) * np.sin(b)
    return X + U


# --------------------------------------------------------------------------- writers
def write_deck(path, title, X, tris, quads):
    with open(path, "w") as f:
        f.write("*HEADING\n")
        f.write(title + "\n")
        f.write("** independent twinmorph test case, units mm N MPa\n")
        f.write("*NODE\n")
        for i, p in enumerate(X):
            f.write(f"{i + 1}, {p[0]:.6f}, {p[1]:.6f}, {p[2]:.6f}\n")
        eid = 1
        if len(quads):
            f.write("*ELEMENT, TYPE=S4R, ELSET=PART\n")
            for q in quads:
                f.write(f"{eid}, {q[0] + 1}, {q[1] + 1}, {q[2] + 1}, {q[3] + 1}\n")
                eid += 1
        if len(tris):
            f.write("*ELEMENT, TYPE=S3, ELSET=PART\n")
            for t in tris:
                f.write(f"{eid}, {t[0] + 1}, {t[1] + 1}, {t[2] + 1}\n")
                eid += 1
        f.write("*SHELL SECTION, ELSET=PART, MATERIAL=STEEL\n1.0\n")
        f.write("*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., 0.3\n")


def write_stl(path, V, T):
    V = V.astype(np.float64)
    a, b, c = V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]
    n = np.cross(b - a, c - a)
    ln = np.linalg.norm(n, axis=1)
    n = n / np.where(ln > 0, ln, 1)[:, None]
    rec = np.zeros(len(T), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    rec["n"] = n
    rec["v"] = np.stack([a, b, c], 1)
    with open(path, "wb") as f:
        f.write(b"independent twinmorph scan".ljust(80, b" "))
        f.write(np.uint32(len(T)).tobytes())
        f.write(rec.tobytes())


# --------------------------------------------------------------------------- cases
def flat(build, h, mode, to3d=lambda uv: np.column_stack([uv, np.zeros(len(uv))])):
    uv, tris, quads = mesh2d(build, lambda x, y: h, mode)
    return to3d(uv), tris, quads


def case_defs():
    defs = {}

    def plate(h, mode):
        return flat(lambda occ: occ.addRectangle(0, 0, 0, 900, 780), h, mode)
    defs["plate_bump"] = dict(
        h=25.0, model_mode="tri", mesh=plate, field=f_plate_bump,
        how="flat 900x780 plate, gmsh S3 h=25 (scan 12.5), Gaussian bump 8 mm at (560,330) "
            "sigma 150 + in-plane 0.2 sin")

    pl = Profile([(60, 0), (0, 0), (0, 50)], [0.0])
    defs["l_bracket"] = dict(
        h=5.0, model_mode="quad", mesh=lambda h, mode: strip_mesh(pl, 80, h, 1 * 5.0 / h, mode),
        field=f_l_bracket,
        how="L bracket 60x80 + 50x80 flanges, sharp 90deg bend on the y axis, gmsh full-quad S4R "
            "h=5, bend opens 2deg (tanh blend, w 2 mm) + twist 1.5 mm")

    pf = Profile([(60, 0), (0, 0), (0, 50)], [R_FIL])
    defs["fillet_bracket"] = dict(
        h=5.0, model_mode="quad", mesh=lambda h, mode: strip_mesh(pf, 80, h, 3.5 * 5.0 / h, mode),
        field=f_fillet_bracket,
        how="same bracket with mid-surface bend radius 6.5 (inner 6), >=3 elements across the "
            "arc, S4R h=5, opening 3deg (tanh w 4 mm about the arc middle) + bow 2 mm")

    ph = Profile([(-45, 0), (-25, 0), (-25, 40), (25, 40), (25, 0), (45, 0)], [3.0] * 4)
    defs["hat_rail"] = dict(
        h=5.0, model_mode="quad", mesh=lambda h, mode: strip_mesh(ph, 300, h, 2 * 5.0 / h, mode),
        field=f_hat_rail,
        how="hat rail 300 long, flanges 20, walls 40, top 50, mid-surface R3 bends (2 elements "
            "across), S4R h=5, bow 4 mm + twist 2deg end to end")

    def crowned(h, mode):
        def build(occ):
            r = occ.addRectangle(-200, -150, 0, 400, 300)
            c = occ.addRectangle(70 - 30, -40 - 20, 0, 60, 40, roundedRadius=5.0)
            occ.cut([(2, r)], [(2, c)])
        return flat(build, h, mode, crown)
    defs["crowned_panel_cutout"] = dict(
        h=5.0, model_mode="mixed", mesh=crowned, field=f_crowned,
        how="400x300 panel on a sphere R2000, 60x40 cutout (R5 corners) at (70,-40), gmsh "
            "blossom quads+tris h=5, out-of-plane <=5 mm, in-plane <=1 mm")

    def poly(h, mode):
        def build(occ):
            pts = [occ.addPoint(p[0], p[1], 0) for p in HEX]
            lines = [occ.addLine(pts[i], pts[(i + 1) % 6]) for i in range(6)]
            occ.addPlaneSurface([occ.addCurveLoop(lines)])
        return flat(build, h, mode)
    defs["polygon_plate"] = dict(
        h=5.0, model_mode="mixed", mesh=poly, field=f_polygon,
        how="flat hexagon, corner angles 150/60/150/120/110/130 deg, edges %s mm, "
            "gmsh quads+tris h=5, out-of-plane 6 mm, shear 1.5 mm moving the corners"
            % "/".join("%.0f" % e for e in HEX_EDGES))
    return defs


def main():
    only = set(sys.argv[2:])
    defs = case_defs()
    os.makedirs(OUT, exist_ok=True)
    for name, d in defs.items():
        if only and name not in only:
            continue
        h = d["h"]
        X, tris, quads = d["mesh"](h, d["model_mode"])
        Xt = d["field"](X)
        Vs, Ts, Qs = d["mesh"](h / 2, "tri")
        assert len(Qs) == 0
        Vd = d["field"](Vs)
        dd = os.path.join(OUT, name)
        os.makedirs(dd, exist_ok=True)
        write_deck(os.path.join(dd, "model.inp"), f"{name} nominal", X, tris, quads)
        write_deck(os.path.join(dd, "truth.inp"), f"{name} truth (nominal + known field)", Xt,
                   tris, quads)
        write_stl(os.path.join(dd, "scan.stl"), Vd, Ts)
        U = Xt - X
        info = dict(name=name, how=d["how"], h=h, scan_h=h / 2, nodes=len(X),
                    s4r=len(quads), s3=len(tris), scan_vertices=len(Vs), scan_triangles=len(Ts),
                    max_abs_u=[float(v) for v in np.abs(U).max(0)],
                    max_norm_u=float(np.linalg.norm(U, axis=1).max()))
        if name == "polygon_plate":
            info["hexagon"] = dict(vertices=HEX.tolist(), edges=HEX_EDGES, angles=HEX_ANG)
        with open(os.path.join(dd, "case.json"), "w") as f:
            json.dump(info, f, indent=1)
        print(f"{name:22s} nodes {len(X):6d} S4R {len(quads):6d} S3 {len(tris):6d} "
              f"scan tris {len(Ts):7d} max|u| xyz {np.round(info['max_abs_u'], 3)}")


if __name__ == "__main__":
    main()
