"""``organoid check-threshold`` and ``organoid inertia`` (FE stability of the radial state).

check-threshold  Stroh g_cr, m_cr; the FE g_cr_fe, m_cr_fe (root of the smallest Hessian
                 eigenvalue on the incompressible subspace) and their relative difference.
inertia          along the radial base path g_from..g_to: the negative Hessian directions
                 beyond the pressure unknowns (MUMPS LDL^T inertia), the Stroh count of
                 modes m >= 2 with g_m < g, and the surplus (discrete minus Stroh).  A discrete
                 count above the Stroh count at g (1 + tol) -- more negative directions than
                 modes whose Stroh threshold lies below g even allowing the FE threshold error
                 tol -- is a spurious discrete mode: the row is flagged SPURIOUS and the
                 command still exits 0 (it is a measurement, not a failure); the CSV has the
                 column `spurious`.  A surplus of +-1 right at a Stroh g_m is the FE threshold
                 error, not a spurious mode.  A negative surplus means modes the mesh does not
                 resolve (high m, above the interface-instability limit g_m -> g_inf).
"""
from __future__ import annotations

import csv
import json
import math
import os
import sys

from ..cli import EXIT_FAILED, EXIT_OK, UsageError, add_dimensionless, params_from_args
from ..params import ParameterError, check_growth
from .commands import add_fe_options

INERTIA_COLUMNS = ("alpha_R", "alpha_gamma", "alpha_k", "element", "resolution", "mesh_kind",
                   "g", "negative", "n_pressure", "unstable_fe", "unstable_stroh",
                   "unstable_stroh_hi", "unstable_stroh_lo_resolved", "m_resolved",
                   "boundary_cells", "surplus",
                   "spurious", "tol", "polished")


# The FE thresholds converge to the Stroh ones within 0.5% (tests/crossval): a discrete mode
# crossing up to that much before its Stroh g_m is discretisation error, not a spurious mode.
SPURIOUS_TOL = 0.005


# ---- check-threshold ------------------------------------------------------------------
def add_check_threshold_arguments(p):
    add_dimensionless(p)
    add_fe_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run_check_threshold(args) -> int:
    from mpi4py import MPI

    from ..stroh import NoRootError
    from .solver import ConvergenceError
    from .stability import StabilityError, check_threshold

    params = params_from_args(args)
    comm = MPI.COMM_WORLD
    try:
        th = check_threshold(params, args.resolution, args.element, args.mesh_kind)
    except (NoRootError, StabilityError, ConvergenceError) as e:
        if comm.rank == 0:
            print(f"organoid: {e}", file=sys.stderr)
        return EXIT_FAILED
    if comm.rank != 0:
        return EXIT_OK
    if args.json:
        d = th.as_dict()
        print(json.dumps({k: d[k] for k in ("g_cr_stroh", "m_cr_stroh", "g_cr_fe", "m_cr_fe",
                                            "rel_diff", "element", "resolution", "mesh_kind",
                                            "n_dofs", "alpha_R", "alpha_gamma", "alpha_k")}))
        return EXIT_OK
    print(f"alpha_R = {params.alpha_R:.6g}  alpha_gamma = {params.alpha_gamma:.6g}  "
          f"alpha_k = {params.alpha_k:.6g}")
    print(f"Stroh:  g_cr = {th.g_cr_stroh:.8f}   m_cr = {th.m_cr_stroh}")
    print(f"FE:     g_cr = {th.g_cr:.8f}   m_cr = {th.m_cr}   ({th.localisation}; "
          f"{args.element}, {args.mesh_kind} {args.resolution}, {th.n_dofs} dofs, "
          f"{th.evaluations} eigen-solves)")
    print(f"relative difference g_cr_fe/g_cr_stroh - 1 = {th.rel_diff:+.3e}")
    return EXIT_OK


# ---- inertia --------------------------------------------------------------------------
def add_inertia_arguments(p):
    add_dimensionless(p)
    add_fe_options(p)
    p.add_argument("--g-from", type=float, default=1.0, help="first g (default 1.0)")
    p.add_argument("--g-to", type=float, default=2.6, help="last g (default 2.6)")
    p.add_argument("--g-step", type=float, default=0.02, help="step in g (default 0.02)")
    p.add_argument("--m-max", type=int, default=200,
                   help="largest Stroh mode counted (default 200)")
    p.add_argument("--tol", type=float, default=SPURIOUS_TOL,
                   help=f"relative FE threshold error allowed before a surplus counts as "
                        f"spurious (default {SPURIOUS_TOL:g})")
    p.add_argument("--out", help="CSV file, written row by row")


def g_path(g_from: float, g_to: float, g_step: float) -> list:
    g_from, g_to = check_growth(g_from), check_growth(g_to)
    if not (g_step > 0 and math.isfinite(g_step)):
        raise ParameterError(f"--g-step must be > 0, got {g_step:g}")
    if g_to < g_from:
        raise ParameterError(f"--g-to ({g_to:g}) must be >= --g-from ({g_from:g})")
    n = int(math.floor((g_to - g_from) / g_step + 1e-9))
    return [round(g_from + k * g_step, 12) for k in range(n + 1)]


def inertia_path(params, gs, element, resolution, mesh_kind, m_max=200, on_row=None,
                 tol=SPURIOUS_TOL):
    """Rows (dicts with INERTIA_COLUMNS) along the radial path; on_row(row) after each g."""
    from .stability import inertia_at, make_problem, stroh_count, stroh_table
    g_m = stroh_table(params, m_max=m_max, g_max=max(gs) + 0.05)
    problem = make_problem(params, resolution, element, mesh_kind)
    rows = []
    try:
        for g in gs:
            ine = inertia_at(problem, g)
            n_stroh = stroh_count(g_m, g)
            n_hi = stroh_count(g_m, g * (1 + tol))
            m_res = problem.resolved_modes
            n_lo = stroh_count({m: x for m, x in g_m.items() if m <= m_res}, g * (1 - tol))
            surplus = ine.unstable - n_stroh
            row = {**params.as_dict(), "element": element, "resolution": resolution,
                   "mesh_kind": mesh_kind, "g": g, "negative": ine.negative,
                   "n_pressure": ine.n_pressure, "unstable_fe": ine.unstable,
                   "unstable_stroh": n_stroh, "unstable_stroh_hi": n_hi,
                   "unstable_stroh_lo_resolved": n_lo, "m_resolved": m_res,
                   "boundary_cells": problem.boundary_cells, "surplus": surplus,
                   "spurious": int(ine.unstable > n_hi), "tol": tol,
                   "polished": int(ine.polished)}
            rows.append(row)
            if on_row is not None:
                on_row(row)
    finally:
        problem.destroy()
    return rows


def run_inertia(args) -> int:
    from mpi4py import MPI

    from .solver import ConvergenceError
    from .stability import StabilityError

    params = params_from_args(args)
    gs = g_path(args.g_from, args.g_to, args.g_step)
    if not 0 <= args.tol < 1:
        raise UsageError(f"--tol must lie in [0, 1), got {args.tol:g}")
    if args.m_max < 2:
        raise UsageError(f"--m-max must be >= 2, got {args.m_max}")
    comm = MPI.COMM_WORLD
    rank0 = comm.rank == 0
    fh = writer = None
    if args.out and rank0:
        d = os.path.dirname(os.path.abspath(args.out))
        os.makedirs(d, exist_ok=True)
        fh = open(args.out, "w", newline="")
        writer = csv.DictWriter(fh, fieldnames=INERTIA_COLUMNS)
        writer.writeheader()
        fh.flush()
    if rank0:
        print(f"alpha_R = {params.alpha_R:.6g}  alpha_gamma = {params.alpha_gamma:.6g}  "
              f"alpha_k = {params.alpha_k:.6g}  ({args.element}, {args.mesh_kind} "
              f"{args.resolution})")
        print("       g   unstable_fe  unstable_stroh  surplus")
    spurious = []

    def on_row(row):
        if row["spurious"]:
            spurious.append(row["g"])
        if not rank0:
            return
        flag = "  SPURIOUS" if row["spurious"] else ""
        print(f"{row['g']:8.4f}  {row['unstable_fe']:11d}  {row['unstable_stroh']:14d}  "
              f"{row['surplus']:7d}{flag}", flush=True)
        if writer is not None:
            writer.writerow(row)
            fh.flush()

    try:
        inertia_path(params, gs, args.element, args.resolution, args.mesh_kind,
                     m_max=args.m_max, on_row=on_row, tol=args.tol)
    except (StabilityError, ConvergenceError) as e:
        if rank0:
            print(f"organoid: {e}", file=sys.stderr)
        return EXIT_FAILED
    finally:
        if fh is not None:
            fh.close()
    if rank0:
        if spurious:
            print(f"SPURIOUS: discrete negative directions exceed the Stroh count from "
                  f"g = {spurious[0]:g} on ({len(spurious)} of {len(gs)} values)")
        else:
            print("no spurious mode: discrete count <= Stroh count on the whole path")
    return EXIT_OK
