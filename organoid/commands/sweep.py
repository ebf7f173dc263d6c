"""`organoid sweep`: g_cr, m_cr along alpha_gamma, alpha_R or alpha_k (resumable CSV)."""
from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from ..params import ParameterError, Params
from ..paths import check_output_file_collective
from ..sweep import SWEEPABLE, CacheMismatchError, mpi_comm, sweep
from .common import (EXIT_FAILED, EXIT_OK, EXIT_USAGE, M_MAX_LIMIT, UsageError,
                     add_dimensionless, add_model_options, check_finite, check_g_max,
                     check_int_range, check_m_max, resolve_inputs, tissue_from_args)

MAX_POINTS = 100_000  # a sweep is a curve, not a data set


def add_arguments(p):
    p.add_argument("--over", required=True, choices=SWEEPABLE, help="parameter to sweep")
    p.add_argument("--from", dest="start", type=float, required=True, help="first value")
    p.add_argument("--to", dest="stop", type=float, required=True, help="last value")
    p.add_argument("--num", type=int, default=50,
                   help=f"number of values, 1..{MAX_POINTS} (default 50)")
    add_dimensionless(p)
    p.add_argument("--out", required=True, help="CSV file (created, or resumed if it exists)")
    p.add_argument("--jobs", type=int, default=1,
                   help="worker processes (0: all cores; ignored under mpirun)")
    p.add_argument("--m-max", type=int, help=f"largest mode, 2..{M_MAX_LIMIT} "
                                              "(default: adaptive)")
    p.add_argument("--g-max", type=float, default=4.0, help="search g in (1, g_max]")
    add_model_options(p)
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="force the progress bar on/off (default: only on a terminal)")


def run(args) -> int:
    comm = mpi_comm()
    try:
        return _run(args, comm)
    except (UsageError, ParameterError):
        if comm is not None and comm.Get_rank() != 0:
            return EXIT_USAGE  # every rank fails alike; only rank 0 reports it
        raise


def _run(args, comm) -> int:
    check_int_range(args.num, "--num", 1, MAX_POINTS)
    check_int_range(args.jobs, "--jobs", 0, 1024)
    check_m_max(args.m_max)
    check_g_max(args.g_max)
    fixed = resolve_inputs(args, swept=args.over)
    tissue = tissue_from_args(args)
    for option, end in (("--from", args.start), ("--to", args.stop)):
        check_finite(end, option)
        try:
            Params(**{**fixed, args.over: end})
        except ParameterError as e:
            raise ParameterError(f"{option}: {e}") from None
    out = check_output_file_collective(args.out, comm, option="--out")
    jobs = args.jobs or (os.cpu_count() or 1)
    values = np.linspace(args.start, args.stop, args.num)
    command = "organoid " + " ".join(sys.argv[1:]) if sys.argv[1:] else None
    grid = {"over": args.over, "from": float(args.start), "to": float(args.stop),
            "num": int(args.num)}
    info = {"grid": grid, **({"command": command} if command else {})}
    try:
        res = sweep(args.over, values, **fixed, out=out, jobs=jobs, m_max=args.m_max,
                    g_max=args.g_max, progress=args.progress, info=info, comm=comm,
                    tissue=tissue)
    except CacheMismatchError as e:
        raise UsageError(str(e)) from None
    if comm is None or comm.Get_rank() == 0:
        model = "" if tissue.is_paper_model else f" [{tissue.describe()}]"
        print(f"{res.path}{model}: {len(res.rows)} points ({res.computed} computed now, "
              f"{len(res.rows) - res.computed} cached), {res.failed} failed")
        for r in res.rows:
            if r.get("status") != "ok":
                print(f"organoid: {args.over}={r['value']:g}: {r['status']}: {r['message']}",
                      file=sys.stderr)
    return EXIT_FAILED if res.failed else EXIT_OK
