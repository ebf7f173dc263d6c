"""Evidence table: spurious discrete modes along the radial base path, per element x mesh.

For each element (cr, p2p0, p2bp0, th) x mesh kind (polar, polar-right, gmsh) x point
(0.9, 0.5: surface regime; 0.95, 1.5: interface regime) the inertia path g = 1 .. 2.6
(step 0.02) is measured (organoid.drivers.radial.inertia_path): negative Hessian
directions beyond the pressure unknowns vs the Stroh count of modes with g_m < g.

  first_spurious_g   first g with n_fe > #{m: g_m < g (1 + tol)}  (a spurious discrete mode)
  first_surplus_g    first g with n_fe > #{m: g_m < g}            (raw, no tolerance)
  first_missing_g    first g with n_fe < #{m <= m_res: g_m < g (1 - tol)} (unresolved modes)

Raw rows are cached in paper/figures/inertia_paths.csv and reused (resumable); the summary
goes to paper/figures/inertia_table.csv and .md.  Usage (from the repository root):

    PYTHONPATH=. /usr/bin/python3 paper/inertia_table.py [--resolution coarse] [--elements cr,th]
"""
from __future__ import annotations

import argparse
import csv
import logging
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))
PATHS = os.path.join(HERE, "figures", "inertia_paths.csv")
CSV = os.path.join(HERE, "figures", "inertia_table.csv")
MD = os.path.join(HERE, "figures", "inertia_table.md")
POINTS = [(0.9, 0.5), (0.95, 1.5)]
ELEMENTS = ("cr", "p2p0", "p2bp0", "th")
KINDS = ("polar", "polar-right", "gmsh")
G_FROM, G_TO, G_STEP = 1.0, 2.6, 0.02
SUMMARY = ("alpha_R", "alpha_gamma", "element", "mesh_kind", "resolution", "n_points",
           "g_cr_stroh", "first_spurious_g", "first_surplus_g", "max_surplus",
           "first_missing_g", "clean_to")


def _path_key(r):
    return (float(r["alpha_R"]), float(r["alpha_gamma"]), r["element"], r["mesh_kind"],
            r["resolution"])


def load_paths():
    if not os.path.exists(PATHS):
        return {}
    out = {}
    with open(PATHS) as fh:
        for r in csv.DictReader(fh):
            out.setdefault(_path_key(r), []).append(r)
    return out


def append_rows(rows, columns):
    """Add rows to the cache, rewriting it with the union of the columns (rows cached by an
    older version lack some columns)."""
    old = []
    cols = list(columns)
    if os.path.exists(PATHS):
        with open(PATHS) as fh:
            rd = csv.DictReader(fh)
            old = list(rd)
            cols = list(rd.fieldnames) + [c for c in columns if c not in rd.fieldnames]
    tmp = PATHS + ".tmp"
    with open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols, restval="")
        w.writeheader()
        w.writerows(old + list(rows))
    os.replace(tmp, PATHS)


_STROH = {}


def _lo_resolved(aR, ag, r, tol=0.005):
    """Resolved Stroh modes (>= 6 cells per wavelength, as StabilityProblem.resolved_modes)
    with g_m < g (1 - tol), recomputed so that rows cached with an older criterion agree."""
    from organoid.drivers.radial import stroh_count, stroh_table
    from organoid.params import Params
    if (aR, ag) not in _STROH:
        _STROH[aR, ag] = stroh_table(Params(aR, ag), m_max=200, g_max=G_TO + 0.05)
    cells = int(r["boundary_cells"]) if r.get("boundary_cells") else 2 * int(r["m_resolved"])
    m_res = cells // 3
    return stroh_count({m: x for m, x in _STROH[aR, ag].items() if m <= m_res},
                       float(r["g"]) * (1 - tol))


def summarise(key, rows):
    from organoid.stroh import critical_threshold
    aR, ag, el, kind, res = key
    rows = sorted(rows, key=lambda r: float(r["g"]))
    for r in rows:
        r["unstable_stroh_lo_resolved"] = _lo_resolved(aR, ag, r)

    def first(pred):
        return next((float(r["g"]) for r in rows if pred(r)), math.nan)
    spur = first(lambda r: int(r["unstable_fe"]) > int(r["unstable_stroh_hi"]))
    surplus = first(lambda r: int(r["unstable_fe"]) > int(r["unstable_stroh"]))
    missing = first(lambda r: int(r["unstable_fe"]) < int(r["unstable_stroh_lo_resolved"]))
    clean = [float(r["g"]) for r in rows
             if math.isnan(spur) or float(r["g"]) < spur]
    return {"alpha_R": aR, "alpha_gamma": ag, "element": el, "mesh_kind": kind,
            "resolution": res, "n_points": len(rows),
            "g_cr_stroh": round(critical_threshold(aR, ag).g_cr, 6),
            "first_spurious_g": spur, "first_surplus_g": surplus,
            "max_surplus": max(int(r["unstable_fe"]) - int(r["unstable_stroh_hi"]) for r in rows),
            "first_missing_g": missing, "clean_to": max(clean) if clean else math.nan}


def write_summary(paths):
    summ = [summarise(k, v) for k, v in sorted(paths.items())]
    with open(CSV, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=SUMMARY)
        w.writeheader()
        w.writerows(summ)

    def f(x):
        return "none" if isinstance(x, float) and math.isnan(x) else f"{x:g}"
    lines = ["# Spurious discrete modes along the radial path (inertia)", "",
             f"g = {G_FROM:g} .. {G_TO:g}, step {G_STEP:g}.  spurious: more negative Hessian "
             "directions (beyond the pressure unknowns) than Stroh modes with g_m < g (1 + tol), "
             "tol = 0.5%; surplus: the same without tolerance; missing: fewer than the resolved "
             "Stroh modes (m with >= 6 cells per wavelength) with g_m < g (1 - tol).  "
             "clean to: last g before the first spurious one.  Generated by "
             "paper/inertia_table.py.", "",
             "| alpha_R | alpha_gamma | element | mesh | g_cr Stroh | first spurious g | "
             "first surplus g | max excess | first missing g | clean to |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for s in summ:
        lines.append(f"| {s['alpha_R']:g} | {s['alpha_gamma']:g} | {s['element']} | "
                     f"{s['mesh_kind']} {s['resolution']} | {s['g_cr_stroh']:.4f} | "
                     f"{f(s['first_spurious_g'])} | {f(s['first_surplus_g'])} | "
                     f"{s['max_surplus']} | {f(s['first_missing_g'])} | {f(s['clean_to'])} |")
    short = os.path.join(HERE, "figures", "inertia_gmsh_default_short.csv")
    if os.path.exists(short):
        # the paper's gmsh mesh at "default" has 7e5 dofs: only a short path was measured
        # (organoid inertia --mesh-kind gmsh --resolution default --g-from 2.1 --g-to 2.5
        #  --g-step 0.1 --out paper/figures/inertia_gmsh_default_short.csv)
        with open(short) as fh:
            rows = list(csv.DictReader(fh))
        lines += ["", "## Paper's gmsh mesh, default resolution (cr; short path)", "",
                  "| alpha_R | alpha_gamma | g | unstable FE | Stroh count | spurious |",
                  "|---|---|---|---|---|---|"]
        for r in rows:
            lines.append(f"| {r['alpha_R']} | {r['alpha_gamma']} | {r['g']} | "
                         f"{r['unstable_fe']} | {r['unstable_stroh']} | "
                         f"{'yes' if r['spurious'] == '1' else 'no'} |")
    with open(MD, "w") as fh:
        fh.write("\n".join(lines) + "\n")


def main(argv=None):
    logging.getLogger().setLevel(logging.WARNING)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", default="coarse")
    ap.add_argument("--elements", default=",".join(ELEMENTS))
    ap.add_argument("--kinds", default=",".join(KINDS))
    ap.add_argument("--points", default=None, help="e.g. 0.9:0.5,0.95:1.5")
    args = ap.parse_args(argv)
    from mpi4py import MPI

    from organoid.drivers.radial import INERTIA_COLUMNS, g_path, inertia_path
    from organoid.params import Params
    rank0 = MPI.COMM_WORLD.rank == 0
    points = POINTS if not args.points else [tuple(map(float, p.split(":")))
                                             for p in args.points.split(",")]
    paths = load_paths()
    gs = g_path(G_FROM, G_TO, G_STEP)
    for aR, ag in points:
        for el in args.elements.split(","):
            for kind in args.kinds.split(","):
                key = (aR, ag, el, kind, args.resolution)
                if key in paths and len(paths[key]) >= len(gs):
                    continue
                rows = inertia_path(Params(aR, ag), gs, el, args.resolution, kind)
                rows = [{k: str(v) for k, v in r.items()} for r in rows]
                paths[key] = rows
                if rank0:
                    append_rows(rows, INERTIA_COLUMNS)
                    s = summarise(key, rows)
                    print(f"{key}: first spurious g = {s['first_spurious_g']}, first missing "
                          f"g = {s['first_missing_g']}", flush=True)
                    write_summary(paths)
    if rank0:
        write_summary(paths)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
