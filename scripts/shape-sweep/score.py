#!/usr/bin/env python3
"""Score one case: score.py CASE_DIR OUT_DIR EXIT ELAPSED
Reads OUT_DIR/{floor.json, floor_scan.vtu, compare.json, scan.vtu, report.json, morphed.inp}
and CASE_DIR/truth.inp; writes OUT_DIR/score.json and prints one table row (tab separated)."""
import json
import math
import os
import sys

import numpy as np

REGION = {0: "interior", 1: "outline", 2: "corner", 3: "beside"}


def block_lines(path, keyword):
    """the data lines (split at commas) of every block of the deck opened by *KEYWORD exactly
    (so *NODE, not *NODE PRINT / FILE / OUTPUT)."""
    on = False
    with open(path) as f:
        for line in f:
            s = line.strip()
            if not s or s.startswith("**"):
                continue
            if s.startswith("*"):
                on = s[1:].split(",")[0].strip().upper() == keyword
                continue
            if on:
                yield [v for v in s.split(",") if v.strip()]


def read_nodes(path):
    """id -> (x, y, z) from every *NODE block."""
    return {int(p[0]): tuple(float(v) for v in p[1:4]) + (0.0,) * (3 - len(p[1:4])) for p in block_lines(path, "NODE")}


def deck_elements(path):
    """the node ids of every element line in the deck's *ELEMENT blocks."""
    return ([int(v) for v in p[1:]] for p in block_lines(path, "ELEMENT"))


def boundary_nodes(path):
    """node ids on free edges (edges used by one element) of the deck's *ELEMENT blocks."""
    from collections import Counter
    edges = Counter()
    for e in deck_elements(path):
        for a, b in zip(e, e[1:] + e[:1]):
            edges[(min(a, b), max(a, b))] += 1
    return {v for k, c in edges.items() if c == 1 for v in k}


def node_normals(path, nodes):
    """area-weighted node normals (id -> unit vector) of the deck's shell elements."""
    acc = {}
    for e in deck_elements(path):
        P = np.array([nodes[i] for i in e])
        n = np.cross(P[2] - P[0], P[-1] - P[1]) if len(e) == 4 else np.cross(P[1] - P[0], P[2] - P[0])
        for i in e:
            acc[i] = acc.get(i, 0) + n
    return {i: v / (np.linalg.norm(v) or 1) for i, v in acc.items()}


def load(path):
    try:
        with open(path) as f:
            return json.load(f)
    except Exception:
        return None


def vtu_peak(path):
    """(max, xyz, region) of the per-vertex scan_to_model distance in a compare --scan-vtu file."""
    try:
        import meshio
        m = meshio.read(path)
        d = np.asarray(m.point_data["scan_to_model"]).ravel()
        i = int(np.nanargmax(d))
        reg = int(np.asarray(m.point_data["region"]).ravel()[i])
        return float(d[i]), [round(float(v), 1) for v in m.points[i]], REGION.get(reg, str(reg))
    except Exception as e:  # noqa
        return None


def stm(c):
    if not c:
        return None
    s = c["scan_to_model"]
    o = s["over_model"]
    return dict(max=o["max"], p99=o["p99"], rms=o["rms"], peak=s.get("peak"),
                interior_max=s.get("interior_max"), outline_max=s.get("outline_max"),
                corner_max=s.get("corner_max"), beyond_outline=s.get("beyond_outline"))


def main():
    case, out, rc, elapsed = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4])
    name = os.path.basename(case.rstrip("/"))
    floor = load(os.path.join(out, "floor.json"))
    comp = load(os.path.join(out, "compare.json"))
    rep = load(os.path.join(out, "report.json"))
    sc = dict(case=name, exit=rc, elapsed_s=elapsed)
    sc["floor"] = stm(floor)
    sc["floor_peak_at"] = vtu_peak(os.path.join(out, "floor_scan.vtu"))
    sc["morphed"] = stm(comp)
    sc["morphed_peak_at"] = vtu_peak(os.path.join(out, "scan.vtu"))
    if comp:
        sc["node_to_scan"] = comp["distance"]
        q = comp.get("quality", {})
        sc["table4"] = dict(checked=q.get("checked"), failing=q.get("failing"),
                            per_criterion=q.get("per_criterion"))
    if rep:
        its = rep.get("iterations") or []
        sc["iterations"] = len(its)
        sc["best_iteration"] = rep.get("best_iteration")
        sc["stop"] = rep.get("stop")
        sc["solver"] = rep.get("solver")
        sc["warnings"] = rep.get("warnings")
    mp = os.path.join(out, "morphed.inp")
    if os.path.exists(mp):
        a = read_nodes(mp)
        b = read_nodes(os.path.join(case, "truth.inp"))
        n0 = read_nodes(os.path.join(case, "model.inp"))
        ids = sorted(set(a) & set(b))
        A = np.array([a[i] for i in ids])
        B = np.array([b[i] for i in ids])
        d = np.linalg.norm(A - B, axis=1)
        k = int(np.argmax(d))
        sc["node_to_truth"] = dict(nodes=len(ids), missing=len(b) - len(ids), max=float(d.max()),
                                   rms=float(math.sqrt((d ** 2).mean())), p99=float(np.percentile(d, 99)),
                                   worst_node=int(ids[k]), worst_at=[round(v, 1) for v in B[k]])
        bnd = boundary_nodes(os.path.join(case, "model.inp"))
        isb = np.array([i in bnd for i in ids])
        sc["node_to_truth"]["outline_max"] = float(d[isb].max()) if isb.any() else None
        sc["node_to_truth"]["outline_rms"] = float(math.sqrt((d[isb] ** 2).mean())) if isb.any() else None
        sc["node_to_truth"]["interior_max"] = float(d[~isb].max()) if (~isb).any() else None
        N0 = np.array([n0[i] for i in ids])
        u = np.linalg.norm(B - N0, axis=1)
        nrm = node_normals(os.path.join(case, "model.inp"), n0)
        Nn = np.array([nrm[i] for i in ids])
        U = B - N0
        tang = np.linalg.norm(U - (U * Nn).sum(1)[:, None] * Nn, axis=1)
        # tang: the part of the truth move along the nominal surface, which no normal-only
        # morph can see; node_to_truth well above it means nodes slid the wrong way.
        sc["truth_move"] = dict(max=float(u.max()), rms=float(math.sqrt((u ** 2).mean())),
                                tangential_max=float(tang.max()),
                                tangential_rms=float(math.sqrt((tang ** 2).mean())))
    with open(os.path.join(out, "score.json"), "w") as f:
        json.dump(sc, f, indent=1)

    def g(x, fmt="{:.3f}"):
        return "-" if x is None else fmt.format(x)
    fl = sc["floor"] or {}
    mo = sc["morphed"] or {}
    n2s = (sc.get("node_to_scan") or {}).get("max")
    nt = sc.get("node_to_truth") or {}
    t4 = (sc.get("table4") or {}).get("failing")
    row = [name, str(rc), str(sc.get("iterations", "-")), g(n2s),
           f"{g(mo.get('max'))}/{g(mo.get('p99'))} ({mo.get('peak', '-')})",
           f"{g(fl.get('max'))} ({fl.get('peak', '-')})",
           g(None if mo.get("max") is None or fl.get("max") is None else mo["max"] - fl["max"], "{:+.3f}"),
           f"{mo.get('beyond_outline', '-')}({fl.get('beyond_outline', '-')})",
           f"{g(nt.get('max'))}/{g(nt.get('rms'))}", g(nt.get("outline_max")), g(t4, "{}"), f"{elapsed:.1f}",
           "-" if not sc["morphed_peak_at"] else ",".join(f"{v:g}" for v in sc["morphed_peak_at"][1])]
    print("\t".join(row))


if __name__ == "__main__":
    main()
