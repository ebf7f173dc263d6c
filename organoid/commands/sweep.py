"""`organoid sweep`: g_cr, m_cr along alpha_gamma, alpha_R or alpha_k (resumable CSV)."""
from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from ..params import ParameterError, Params
from ..sweep import SWEEPABLE, CacheMismatchError, mpi_comm, sweep
from .common import (EXIT_FAILED, EXIT_OK, EXIT_USAGE, UsageError, add_dimensionless,
                     params_from_args)




def add_arguments(p):
    p.add_argument("--over", required=True, choices=SWEEPABLE, help="parameter to sweep")
    p.add_argument("--from", dest="start", type=float, required=True, help="first value")
    p.add_argument("--to", dest="stop", type=float, required=True, help="last value")
    p.add_argument("--num", type=int, default=50, help="number of values (>= 1)")
    add_dimensionless(p)
    p.add_argument("--out", required=True, help="CSV file (created, or resumed if it exists)")
    p.add_argument("--jobs", type=int, default=1,
                   help="worker processes (0: all cores; ignored under mpirun)")
    p.add_argument("--m-max", type=int, help="largest mode (default: adaptive)")
    p.add_argument("--g-max", type=float, default=4.0, help="search g in (1, g_max]")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="force the progress bar on/off (default: only on a terminal)")


def _fixed_from_args(args) -> dict:
    """Fixed parameters; the swept one is taken from --from/--to."""
    flag = {"alpha_R": "--alpha-R", "alpha_gamma": "--alpha-gamma", "alpha_k": "--alpha-k"}
    if getattr(args, args.over) not in (None, 0.0) and args.over != "alpha_k":
        raise UsageError(f"{flag[args.over]} is the swept parameter; use --from/--to")
    physical = any(v is not None for v in (args.mu, args.gamma, args.R_o, args.R_i))
    if args.over == "alpha_R" and not physical:
        # params_from_args wants alpha_R; any valid value does, it is replaced below
        args.alpha_R = 0.5
    base = params_from_args(args)
    return base.as_dict()


def run(args) -> int:
    comm = mpi_comm()
    try:
        return _run(args, comm)
    except (UsageError, ParameterError):
        if comm is not None and comm.Get_rank() != 0:
            return EXIT_USAGE  # every rank fails alike; only rank 0 reports it
        raise


def _run(args, comm) -> int:
    if args.num < 1:
        raise ParameterError(f"--num must be >= 1, got {args.num}")
    if args.jobs < 0:
        raise ParameterError(f"--jobs must be >= 0, got {args.jobs}")
    if args.m_max is not None and args.m_max < 2:
        raise ParameterError(f"--m-max must be >= 2, got {args.m_max}")
    fixed = _fixed_from_args(args)
    for end in (args.start, args.stop):
        Params(**{**fixed, args.over: end})  # ParameterError if outside the valid range
    jobs = args.jobs or (os.cpu_count() or 1)
    values = np.linspace(args.start, args.stop, args.num)
    fixed.pop(args.over)
    command = "organoid " + " ".join(sys.argv[1:]) if sys.argv[1:] else None
    try:
        res = sweep(args.over, values, **fixed, out=args.out, jobs=jobs, m_max=args.m_max,
                    g_max=args.g_max, progress=args.progress,
                    info={"command": command} if command else None, comm=comm)
    except CacheMismatchError as e:
        raise UsageError(str(e)) from None
    if comm is None or comm.Get_rank() == 0:
        print(f"{res.path}: {len(res.rows)} points ({res.computed} computed now, "
              f"{len(res.rows) - res.computed} cached), {res.failed} failed")
        for r in res.rows:
            if r.get("status") != "ok":
                print(f"organoid: {args.over}={r['value']:g}: {r['status']}: {r['message']}",
                      file=sys.stderr)
    return EXIT_FAILED if res.failed else EXIT_OK
