"""`organoid map`: g_cr, m_cr and the surface/interface regime on an alpha_R x alpha_gamma
grid, the transition line alpha_gamma^tr(alpha_R) and a figure (resumable directory)."""
from __future__ import annotations

import argparse
import math
import os
import sys

from ..params import ParameterError
from ..phasemap import (MAP_CSV, MAP_JSON, TR_CSV, MapSettingsError, check_out_dir,
                        phase_map, plot_phase_map, validate_grid)
from .common import EXIT_FAILED, EXIT_OK, UsageError, add_model_options, tissue_from_args


def add_arguments(p):
    p.add_argument("--alpha-R-from", type=float, required=True, help="first alpha_R in (0, 1)")
    p.add_argument("--alpha-R-to", type=float, required=True, help="last alpha_R in (0, 1)")
    p.add_argument("--num-R", type=int, required=True, help="alpha_R grid points (>= 1)")
    p.add_argument("--alpha-gamma-from", type=float, required=True, help="first alpha_gamma >= 0")
    p.add_argument("--alpha-gamma-to", type=float, required=True, help="last alpha_gamma")
    p.add_argument("--num-gamma", type=int, required=True, help="alpha_gamma grid points (>= 1)")
    p.add_argument("--alpha-k", type=float, default=0.0, help="k_s R_o/mu >= 0 (fixed)")
    p.add_argument("--out", required=True,
                   help=f"output directory ({MAP_CSV}, {TR_CSV}, {MAP_JSON}, phasemap.png/pdf;"
                        " resumed if it holds a map with the same settings)")
    p.add_argument("--jobs", type=int, default=1,
                   help="worker processes over alpha_R columns (0: all cores)")
    p.add_argument("--g-max", type=float, default=4.0, help="search g in (1, g_max]")
    add_model_options(p)
    p.add_argument("--no-figure", action="store_true", help="data only")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="force the progress bar on/off (default: only on a terminal)")


def _validate(args):
    for name in ("alpha_R_from", "alpha_R_to", "alpha_gamma_from", "alpha_gamma_to",
                 "alpha_k", "g_max"):
        v = getattr(args, name)
        if not math.isfinite(v):
            raise ParameterError(f"--{name.replace('_', '-')} must be finite, got {v}")
    if args.num_R < 1 or args.num_gamma < 1:
        raise ParameterError(f"--num-R and --num-gamma must be >= 1, got "
                             f"{args.num_R}, {args.num_gamma}")
    if args.jobs < 0:
        raise ParameterError(f"--jobs must be >= 0, got {args.jobs}")
    tissue_from_args(args)
    validate_grid((args.alpha_R_from, args.alpha_R_to), args.num_R,
                  (args.alpha_gamma_from, args.alpha_gamma_to), args.num_gamma,
                  args.alpha_k, args.g_max)
    try:
        check_out_dir(args.out)
    except ParameterError as e:
        raise UsageError(str(e)) from None


def run(args) -> int:
    _validate(args)  # everything before any work
    tissue = tissue_from_args(args)
    jobs = args.jobs or (os.cpu_count() or 1)
    command = "organoid " + " ".join(sys.argv[1:]) if sys.argv[1:] else None
    try:
        pm = phase_map((args.alpha_R_from, args.alpha_R_to), args.num_R,
                       (args.alpha_gamma_from, args.alpha_gamma_to), args.num_gamma,
                       args.alpha_k, out=args.out, jobs=jobs, g_max=args.g_max,
                       progress=args.progress, info={"command": command} if command else None,
                       tissue=tissue)
    except MapSettingsError as e:
        raise UsageError(str(e)) from None
    title = None
    if not tissue.is_paper_model:
        title = (r"$g_{\rm cr}$ (contours) and $m_{\rm cr}$ (regions), "
                 rf"$\alpha_k = {pm.alpha_k:g}$; {tissue.describe()}")
    figs = [] if args.no_figure else plot_phase_map(pm, pm.out / "phasemap", title=title)
    n = pm.g_cr.size
    failed = int((pm.m_cr == 0).sum())
    print(f"{pm.out}: {n} points ({pm.computed_columns} columns computed now), "
          + ("" if tissue.is_paper_model else f"[{tissue.describe()}] ")
          + f"{pm.fallback_count} by critical_threshold fallback, {failed} without a root; "
          f"{pm.wall_time:.1f} s")
    for t in pm.transition:
        if t.get("status") == "ok":
            print(f"  alpha_R = {t['alpha_R']:.6g}: alpha_gamma^tr = {t['alpha_gamma_tr']:.5f}")
        else:
            print(f"  alpha_R = {t['alpha_R']:.6g}: {t['status']} ({t.get('message') or ''})")
    for f in figs:
        print(f"  wrote {f}")
    return EXIT_FAILED if failed else EXIT_OK
