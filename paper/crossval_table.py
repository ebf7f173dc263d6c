"""Evidence table: FE threshold (SLEPc Hessian eigenvalue) vs Stroh threshold.

Writes paper/figures/crossval_table.csv and .md:
  grid        alpha_R in {0.8, 0.9, 0.95} x alpha_gamma in {0, 0.25, 0.5, 1, 1.5} (+ one point
              with alpha_k = 0.5) on the default polar mesh, default element;
  refinement  coarse / default / fine at a surface and an interface point, plus a mesh
              refined along Theta only (to separate the circumferential resolution).

  modes       per-mode FE thresholds g_m (eigenvalue of wavenumber m crossing zero) vs the
              Stroh g_m near m_cr (paper/figures/crossval_modes.csv, a section of the .md).

Rows already in the CSV (same parameters, mesh and element) are reused, so an interrupted
run resumes.  Usage (from the repository root; can take 15-30 min on 2 cores):

    PYTHONPATH=. /usr/bin/python3 paper/crossval_table.py [--only grid|refinement|modes]
"""
from __future__ import annotations

import argparse
import csv
import logging
import os
import time

import _common as C

HERE = os.path.dirname(os.path.abspath(__file__))
CSV = os.path.join(HERE, "figures", "crossval_table.csv")
MD = os.path.join(HERE, "figures", "crossval_table.md")
MODES_CSV = os.path.join(HERE, "figures", "crossval_modes.csv")
MODE_POINTS = [(0.9, 0.5, 0.0, "default", 2)]  # (alpha_R, alpha_gamma, alpha_k, mesh, +-dm)
COLUMNS = ("table", "alpha_R", "alpha_gamma", "alpha_k", "resolution", "n_theta", "element",
           "mesh_kind", "n_dofs", "g_cr_stroh", "m_cr_stroh", "loc_stroh", "g_cr_fe", "m_cr_fe",
           "loc_fe", "rel_diff", "g_stroh_of_m_fe", "flatness", "evaluations", "seconds")

GRID = [(aR, ag, 0.0) for aR in (0.8, 0.9, 0.95) for ag in (0.0, 0.25, 0.5, 1.0, 1.5)] \
    + [(0.9, 0.5, 0.5)]
REFINE_POINTS = [(0.9, 0.5, 0.0), (0.95, 1.5, 0.0)]
# the other interface-regime grid point that misses 0.5% on the default mesh
EXTRA_REFINE = [(0.95, 1.0, 0.0, "default"), (0.95, 1.0, 0.0, "default-theta2x")]
# Theta-only refinement of the default mesh (radial cells as "default")
THETA_ONLY = {"default-theta2x": dict(n_theta=192, n_lumen=12, n_cortex=24)}


def _key(r):
    return (r["table"], float(r["alpha_R"]), float(r["alpha_gamma"]), float(r["alpha_k"]),
            r["resolution"], r["element"], r["mesh_kind"])


def load():
    return C.load_keyed_rows(CSV, _key)


def save(rows):
    C.save_keyed_rows(CSV, rows, COLUMNS)


def measure(table, aR, ag, ak, resolution, element="cr", mesh_kind="polar"):
    """One FE threshold.  The grid uses check_threshold as a user gets it (the mesh resolves
    the Stroh critical wavenumber along Theta); the refinement table uses the plain
    resolutions, so that it shows what circumferential resolution does."""
    from organoid.fem import mesh as fem_mesh
    from organoid.drivers.radial import check_threshold, make_problem
    from organoid.params import Params
    from organoid.stroh import critical_mode, critical_threshold
    for k, v in THETA_ONLY.items():
        fem_mesh.RESOLUTIONS.setdefault(k, v)
    th = critical_threshold(aR, ag, ak)
    resolve = th.m_cr if table == "grid" else None
    t0 = time.perf_counter()
    problem = make_problem(Params(aR, ag, ak), resolution, element, mesh_kind,
                           resolve_mode=resolve)
    try:
        fe = check_threshold(Params(aR, ag, ak), resolution, element, mesh_kind,
                             problem=problem)
    finally:
        problem.destroy()
    sec = time.perf_counter() - t0
    g_mfe = th.g_m.get(fe.m_cr, float("nan"))
    return {"table": table, "alpha_R": aR, "alpha_gamma": ag, "alpha_k": ak,
            "resolution": resolution, "n_theta": fem_mesh.theta_cells(resolution, resolve),
            "element": element, "mesh_kind": mesh_kind, "n_dofs": fe.n_dofs,
            "g_cr_stroh": th.g_cr, "m_cr_stroh": th.m_cr,
            "loc_stroh": critical_mode(th).localisation, "g_cr_fe": fe.g_cr,
            "m_cr_fe": fe.m_cr, "loc_fe": fe.localisation, "rel_diff": fe.rel_diff,
            "g_stroh_of_m_fe": g_mfe, "flatness": g_mfe / th.g_cr - 1,
            "evaluations": fe.evaluations, "seconds": round(sec, 1)}


def measure_modes(aR, ag, ak, resolution, dm):
    from organoid.drivers.radial import make_problem, mode_thresholds_fe
    from organoid.params import Params
    from organoid.stroh import critical_threshold
    th = critical_threshold(aR, ag, ak)
    modes = [m for m in range(th.m_cr - dm, th.m_cr + dm + 1) if m >= 2]
    problem = make_problem(Params(aR, ag, ak), resolution)
    try:
        res = mode_thresholds_fe(problem, modes, th.g_m)
    finally:
        problem.destroy()
    return [{"alpha_R": aR, "alpha_gamma": ag, "alpha_k": ak, "resolution": resolution,
             "m": r.m, "g_m_stroh": r.g_m_stroh, "g_m_fe": r.g_m,
             "rel_diff": r.g_m / r.g_m_stroh - 1} for r in res]


def load_modes():
    if not os.path.exists(MODES_CSV):
        return []
    with open(MODES_CSV) as fh:
        return list(csv.DictReader(fh))


def write_md(rows):
    def f(x, fmt):
        try:
            return format(float(x), fmt)
        except (TypeError, ValueError):
            return str(x)
    lines = ["# FE vs Stroh threshold", "",
             "g_cr_fe: root in g of the smallest eigenvalue of the Hessian on the incompressible "
             "subspace (organoid.numerics.stability, SLEPc shift-invert + MUMPS); g_cr_stroh: "
             "organoid.stroh.  flatness = g^Stroh_{m_fe} / g_cr - 1 (how critical the FE "
             "wavenumber is in the Stroh table).  Generated by paper/crossval_table.py.", ""]
    for table, title in (("grid", "Grid, default polar mesh resolving the Stroh m_cr along "
                                  "Theta (8 cells per wavelength), element cr"),
                         ("refinement", "Refinement")):
        sel = [r for r in rows.values() if r["table"] == table]
        if not sel:
            continue
        sel.sort(key=lambda r: (float(r["alpha_R"]), float(r["alpha_gamma"]),
                                float(r["alpha_k"]), int(r["n_dofs"])))
        lines += [f"## {title}", "",
                  "| alpha_R | alpha_gamma | alpha_k | mesh | n_theta | dofs | g_cr Stroh | m | "
                  "loc | g_cr FE | m | loc | rel diff | flatness | s |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in sel:
            lines.append(
                f"| {r['alpha_R']} | {r['alpha_gamma']} | {r['alpha_k']} | {r['mesh_kind']} "
                f"{r['resolution']} | {r['n_theta']} | {r['n_dofs']} | "
                f"{f(r['g_cr_stroh'], '.6f')} | {r['m_cr_stroh']} | {r['loc_stroh']} | "
                f"{f(r['g_cr_fe'], '.6f')} | {r['m_cr_fe']} | {r['loc_fe']} | "
                f"{f(r['rel_diff'], '+.2e')} | {f(r['flatness'], '.1e')} | {r['seconds']} |")
        lines.append("")
    modes = load_modes()
    if modes:
        lines += ["## Per-mode thresholds (element cr)", "",
                  "| alpha_R | alpha_gamma | alpha_k | mesh | m | g_m Stroh | g_m FE | rel diff |",
                  "|---|---|---|---|---|---|---|---|"]
        for r in modes:
            lines.append(f"| {r['alpha_R']} | {r['alpha_gamma']} | {r['alpha_k']} | "
                         f"polar {r['resolution']} | {r['m']} | {f(r['g_m_stroh'], '.6f')} | "
                         f"{f(r['g_m_fe'], '.6f')} | {f(r['rel_diff'], '+.2e')} |")
        lines.append("")
    with open(MD, "w") as fh:
        fh.write("\n".join(lines))


def main(argv=None):
    logging.getLogger().setLevel(logging.WARNING)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", choices=("grid", "refinement", "modes"))
    args = ap.parse_args(argv)
    from mpi4py import MPI
    rank0 = MPI.COMM_WORLD.rank == 0
    rows = load()
    jobs = []
    if args.only in (None, "grid"):
        jobs += [("grid", aR, ag, ak, "default") for aR, ag, ak in GRID]
    if args.only in (None, "refinement"):
        jobs += [("refinement", aR, ag, ak, res) for aR, ag, ak in REFINE_POINTS
                 for res in ("coarse", "default", "default-theta2x", "fine")]
        jobs += [("refinement", aR, ag, ak, res) for aR, ag, ak, res in EXTRA_REFINE]
    if args.only in (None, "modes"):
        done = {(float(r["alpha_R"]), float(r["alpha_gamma"]), float(r["alpha_k"]),
                 r["resolution"]) for r in load_modes()}
        for aR, ag, ak, res, dm in MODE_POINTS:
            if (aR, ag, ak, res) in done:
                continue
            mrows = measure_modes(aR, ag, ak, res, dm)
            if rank0:
                allm = load_modes() + [{k: str(v) for k, v in r.items()} for r in mrows]
                with open(MODES_CSV, "w", newline="") as fh:
                    w = csv.DictWriter(fh, fieldnames=list(mrows[0]))
                    w.writeheader()
                    w.writerows(allm)
                for r in mrows:
                    print(f"mode {r['m']}: g_fe={r['g_m_fe']:.6f} g_stroh={r['g_m_stroh']:.6f} "
                          f"rel={r['rel_diff']:+.2e}", flush=True)
    for job in jobs:
        key = (job[0], *map(float, job[1:4]), job[4], "cr", "polar")
        if key in rows:
            continue
        r = measure(*job)
        rows[_key({k: str(v) for k, v in r.items()})] = {k: str(v) for k, v in r.items()}
        if rank0:
            print(f"{job}: g_fe={r['g_cr_fe']:.6f} m={r['m_cr_fe']} g_stroh={r['g_cr_stroh']:.6f}"
                  f" m={r['m_cr_stroh']} rel={r['rel_diff']:+.3e} ({r['seconds']} s)", flush=True)
            save(rows)
            write_md(rows)
    if rank0:
        save(rows)
        write_md(rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
