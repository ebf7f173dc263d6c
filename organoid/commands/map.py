"""`organoid map`: g_cr, m_cr and the surface/interface regime on an alpha_R x alpha_gamma
grid, the transition line alpha_gamma^tr(alpha_R) and a figure (resumable directory); of the
disk or, with --geometry sphere, of the sphere (g_cr, l_cr)."""
from __future__ import annotations

import argparse
import math
import os
import sys

from ..params import ParameterError
from ..paths import claim_output_dir, collective
from ..phasemap import (GEOMETRIES, MAP_CSV, MAP_JSON, MAX_GRID_POINTS, MAX_GRID_SIDE,
                        TR_CSV, MapSettingsError, check_out_dir, phase_map, plot_phase_map,
                        validate_grid)
from ..sweep import mpi_comm
from .common import (EXIT_FAILED, EXIT_OK, UsageError, add_model_options, check_g_max,
                     check_sphere_springs, tissue_from_args)


def add_arguments(p):
    p.add_argument("--geometry", default="disk", choices=GEOMETRIES,
                   help="disk (the paper's 2D organoid, default: g_cr, m_cr) or sphere (a "
                        "ball: g_cr and the degree l_cr at every point by the sphere's "
                        "Stroh solver, alpha_k = 0; docs/theory/sphere.md)").noun = "geometry"
    p.add_argument("--alpha-R-from", type=float, required=True, help="first alpha_R in (0, 1)")
    p.add_argument("--alpha-R-to", type=float, required=True, help="last alpha_R in (0, 1)")
    p.add_argument("--num-R", type=int, required=True,
                   help=f"alpha_R grid points, 1..{MAX_GRID_SIDE} (at most "
                        f"{MAX_GRID_POINTS} points in all)")
    p.add_argument("--alpha-gamma-from", type=float, required=True, help="first alpha_gamma >= 0")
    p.add_argument("--alpha-gamma-to", type=float, required=True, help="last alpha_gamma")
    p.add_argument("--num-gamma", type=int, required=True,
                   help=f"alpha_gamma grid points, 1..{MAX_GRID_SIDE}")
    p.add_argument("--alpha-k", type=float, default=0.0, help="k_s R_o/mu >= 0 (fixed)")
    p.add_argument("--out", required=True,
                   help=f"output directory ({MAP_CSV}, {TR_CSV}, {MAP_JSON}, phasemap.png/pdf;"
                        " resumed if it holds a map with the same settings; locked while "
                        "the map is computed)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the run that --out holds (its files are removed)")
    p.add_argument("--jobs", type=int, default=1,
                   help="worker processes over alpha_R columns (0: all cores)")
    p.add_argument("--g-max", type=float, default=4.0, help="search g in (1, g_max]")
    add_model_options(p)
    p.add_argument("--no-figure", action="store_true", help="data only")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="force the progress bar on/off (default: only on a terminal)")


def _validate(args, comm=None):
    for name in ("alpha_R_from", "alpha_R_to", "alpha_gamma_from", "alpha_gamma_to",
                 "alpha_k", "g_max"):
        v = getattr(args, name)
        if not math.isfinite(v):
            raise ParameterError(f"--{name.replace('_', '-')} must be finite, got {v}")
    check_g_max(args.g_max)
    check_sphere_springs(args.geometry, args.alpha_k, "--alpha-k")
    if args.num_R < 1 or args.num_gamma < 1:
        raise ParameterError(f"--num-R and --num-gamma must be >= 1, got "
                             f"{args.num_R}, {args.num_gamma}")
    if args.jobs < 0:
        raise ParameterError(f"--jobs must be >= 0, got {args.jobs}")
    tissue_from_args(args)
    validate_grid((args.alpha_R_from, args.alpha_R_to), args.num_R,
                  (args.alpha_gamma_from, args.alpha_gamma_to), args.num_gamma,
                  args.alpha_k, args.g_max, geometry=args.geometry)
    collective(comm, check_out_dir, args.out)


def run(args) -> int:
    comm = mpi_comm()
    try:
        return _run(args, comm)
    except (UsageError, ParameterError):
        if comm is not None and comm.Get_rank() != 0:
            return 2  # every rank fails alike; only rank 0 reports it
        raise


def _run(args, comm) -> int:
    _validate(args, comm)  # everything before any work
    # a map resumes its own directory; another run's is replaced only on request
    collective(comm, claim_output_dir, args.out, "map", overwrite=args.overwrite,
               resume=True)
    root = comm is None or comm.Get_rank() == 0
    tissue = tissue_from_args(args)
    jobs = args.jobs or (os.cpu_count() or 1)
    command = "organoid " + " ".join(sys.argv[1:]) if sys.argv[1:] else None
    try:
        pm = phase_map((args.alpha_R_from, args.alpha_R_to), args.num_R,
                       (args.alpha_gamma_from, args.alpha_gamma_to), args.num_gamma,
                       args.alpha_k, out=args.out, jobs=jobs, g_max=args.g_max,
                       progress=args.progress, info={"command": command} if command else None,
                       tissue=tissue, comm=comm, geometry=args.geometry)
    except MapSettingsError as e:
        raise UsageError(str(e)) from None
    title = None
    k = pm.wavenumber
    if not tissue.is_paper_model:
        title = (rf"$g_{{\rm cr}}$ (contours) and ${k}_{{\rm cr}}$ (regions), "
                 rf"$\alpha_k = {pm.alpha_k:g}$; {tissue.describe()}"
                 + (", sphere" if pm.geometry == "sphere" else ""))
    n = pm.g_cr.size
    failed = int((pm.m_cr == 0).sum())
    if not root:
        return EXIT_FAILED if failed else EXIT_OK
    figs = [] if args.no_figure else plot_phase_map(pm, pm.out / "phasemap", title=title)
    how = ("every point by sphere_threshold" if pm.geometry == "sphere"
           else f"{pm.fallback_count} by critical_threshold fallback")
    print(f"{pm.out}: {pm.geometry}, {n} points ({pm.computed_columns} columns computed now), "
          + ("" if tissue.is_paper_model else f"[{tissue.describe()}] ")
          + f"{how}, {failed} without a root; {pm.wall_time:.1f} s")
    for t in pm.transition:
        if t.get("status") == "ok":
            print(f"  alpha_R = {t['alpha_R']:.6g}: alpha_gamma^tr = {t['alpha_gamma_tr']:.5f}")
        else:
            print(f"  alpha_R = {t['alpha_R']:.6g}: {t['status']} ({t.get('message') or ''})")
    for f in figs:
        print(f"  wrote {f}")
    return EXIT_FAILED if failed else EXIT_OK
