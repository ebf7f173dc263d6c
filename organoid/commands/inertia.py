"""`organoid inertia`: negative Hessian directions along the radial path (spurious modes).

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
import io
import math
import sys

from ..drivers.radial import (INERTIA_COLUMNS, MAX_PATH_POINTS, SPURIOUS_TOL, StabilityError,
                              g_path, inertia_path)
from ..fem import compat
from ..numerics.newton import ConvergenceError
from ..params import ParameterError, check_growth
from ..fem.output import agree
from ..paths import AppendFile, check_output_file_collective, collective, lock_output_file
from .common import (EXIT_FAILED, EXIT_OK, M_MAX_LIMIT, add_dimensionless, add_model_options,
                     check_int_range,
                     named, params_from_args)
from .fe import (add_fe_options, add_geometry_option, check_geometry_inputs,
                 fe_model_from_args, petsc_options_from_args)


def add_arguments(p):
    add_geometry_option(p)
    add_dimensionless(p)
    add_fe_options(p)
    add_model_options(p)
    p.add_argument("--g-from", type=float, default=1.0, help="first g (default 1.0)")
    p.add_argument("--g-to", type=float, default=2.6, help="last g (default 2.6)")
    p.add_argument("--g-step", type=float, default=0.02, help="step in g (default 0.02)")
    p.add_argument("--m-max", type=int, default=200,
                   help="largest Stroh mode counted (the sphere: degree l; default 200)")
    p.add_argument("--tol", type=float, default=SPURIOUS_TOL,
                   help=f"relative FE threshold error allowed before a surplus counts as "
                        f"spurious (default {SPURIOUS_TOL:g})")
    p.add_argument("--out", help="CSV file, written row by row")


def path_from_args(args) -> list:
    """The values of g, every option checked by name (at most MAX_PATH_POINTS values)."""
    for option, value in (("--g-from", args.g_from), ("--g-to", args.g_to)):
        try:
            check_growth(value)
        except ParameterError as e:
            raise named(option, e) from None
    if not (math.isfinite(args.g_step) and args.g_step > 0):
        raise ParameterError(f"--g-step must be a finite number > 0, got {args.g_step!r}")
    if args.g_to < args.g_from:
        raise ParameterError(f"--g-to ({args.g_to:g}) must be >= --g-from ({args.g_from:g})")
    steps = (args.g_to - args.g_from) / args.g_step + 1e-9  # inf for a denormal step
    if not steps < MAX_PATH_POINTS:
        n = math.floor(steps) + 1 if math.isfinite(steps) else "too many"
        raise ParameterError(f"--g-step {args.g_step:g} gives {n} values of g from --g-from "
                             f"to --g-to; at most {MAX_PATH_POINTS} (use a larger step)")
    try:
        return g_path(args.g_from, args.g_to, args.g_step)
    except ParameterError as e:
        raise named("--g-from/--g-to/--g-step", e) from None


def _csv_line(values) -> str:
    buf = io.StringIO()
    csv.writer(buf).writerow(values)
    return buf.getvalue()


def run(args) -> int:
    params = params_from_args(args)
    check_geometry_inputs(args, params)
    gs = path_from_args(args)
    if not (math.isfinite(args.tol) and 0 <= args.tol < 1):
        raise ParameterError(f"--tol must lie in [0, 1), got {args.tol:g}")
    check_int_range(args.m_max, "--m-max", 2, M_MAX_LIMIT)
    opts = petsc_options_from_args(args)
    model = fe_model_from_args(args)
    comm = compat.MPI.COMM_WORLD
    rank0 = comm.rank == 0
    out = None
    if args.out:
        out = check_output_file_collective(args.out, comm, option="--out")
    fh = None
    if out is not None:
        # one run per file; each row written whole (a full disk keeps the finished rows)
        collective(comm, lock_output_file, out)
        error = None
        if rank0:
            try:
                fh = AppendFile(out, fresh=True)
                fh.write(_csv_line(INERTIA_COLUMNS))
            except OSError as e:
                error = e
        agree(comm, error)
    if rank0:
        # flushed at once: the mesh, the JIT compilation and the first factorisation take a
        # while, and the rows then follow one by one (flushed too)
        if model.geometry.name == "sphere":
            print("sphere (axisymmetric FE; Stroh: organoid.sphere_stroh, degrees l)")
        print(f"alpha_R = {params.alpha_R:.6g}  alpha_gamma = {params.alpha_gamma:.6g}  "
              f"alpha_k = {params.alpha_k:.6g}  ({args.element}, {args.mesh_kind} "
              f"{args.resolution}; {len(gs)} values of g)")
        if not model.is_paper_model:
            print(f"model: {model.tissue.describe()}")
        print("       g   unstable_fe  unstable_stroh  surplus", flush=True)
    spurious = []

    def on_row(row):
        if row["spurious"]:
            spurious.append(row["g"])
        if not rank0:
            return
        flag = "  SPURIOUS" if row["spurious"] else ""
        print(f"{row['g']:8.4f}  {row['unstable_fe']:11d}  {row['unstable_stroh']:14d}  "
              f"{row['surplus']:7d}{flag}", flush=True)

    def on_row_saved(row):
        on_row(row)
        error = None
        if fh is not None:
            try:
                fh.write(_csv_line([row[c] for c in INERTIA_COLUMNS]))
            except OSError as e:
                error = e
        agree(comm, error)  # every rank stops alike

    try:
        inertia_path(params, gs, args.element, args.resolution, args.mesh_kind,
                     m_max=args.m_max, on_row=on_row_saved, tol=args.tol,
                     petsc_options=opts, model=model)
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
