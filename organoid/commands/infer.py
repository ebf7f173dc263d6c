"""`organoid infer`: the alpha_gamma (and gamma or mu) ranges in which an observed number of
folds is the critical wavenumber."""
from __future__ import annotations

import json
import math

from ..infer import AG_RANGE, SCAN_STEP, TOL, infer_folds
from ..params import ParameterError
from .common import EXIT_OK, UsageError, add_model_options, tissue_from_args

FOLDS_HELP = ("number of folds counted around the whole organoid section; the critical mode "
              "u_r = U(r) cos(m Theta) on the full circle has m furrows (and m ridges), so "
              "m = folds (double a count made on a half section)")


def add_arguments(p):
    extra = ("Folds and wavenumber: m = folds N, the number of furrows of cos(m Theta) on "
             "the full circle.  alpha_gamma is searched in [%g, %g] "
             "(--alpha-gamma-from/--alpha-gamma-to)." % AG_RANGE)
    p.description = f"{p.description.rstrip('.')}.  {extra}" if p.description else extra
    p.add_argument("--folds", type=int, required=True, help=FOLDS_HELP)
    p.add_argument("--alpha-R", type=float, help="R_i/R_o in (0, 1)")
    p.add_argument("--R-o", type=float, help="outer radius [m] (with --R-i, instead of --alpha-R)")
    p.add_argument("--R-i", type=float, help="lumen radius [m] (with --R-o)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--mu", type=float, help="shear modulus [Pa]: report the gamma range [N/m]")
    g.add_argument("--gamma", type=float,
                   help="surface tension [N/m]: report the mu range [Pa]")
    p.add_argument("--alpha-k", type=float, default=0.0, help="k_s R_o/mu >= 0 (fixed)")
    p.add_argument("--alpha-gamma-from", type=float, default=AG_RANGE[0],
                   help="search range start (default %(default)g)")
    p.add_argument("--alpha-gamma-to", type=float, default=AG_RANGE[1],
                   help="search range end (default %(default)g)")
    p.add_argument("--scan-step", type=float, default=SCAN_STEP,
                   help="scan step in alpha_gamma before bisection (default %(default)g)")
    p.add_argument("--tol", type=float, default=TOL,
                   help="interval ends to this accuracy in alpha_gamma (default %(default)g)")
    add_model_options(p)
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")


def _check(args):
    for name in ("alpha_R", "R_o", "R_i", "mu", "gamma", "alpha_k", "alpha_gamma_from",
                 "alpha_gamma_to", "scan_step", "tol"):
        v = getattr(args, name)
        if v is not None and not math.isfinite(v):
            raise ParameterError(f"--{name.replace('_', '-')} must be finite, got {v}")
    if args.alpha_R is not None and (args.R_o is not None or args.R_i is not None):
        raise UsageError("give either --alpha-R or --R-o/--R-i, not both")
    if args.alpha_R is None and (args.R_o is None or args.R_i is None):
        raise UsageError("give --alpha-R, or both --R-o and --R-i")
    if (args.mu is not None or args.gamma is not None) and args.R_o is None:
        raise UsageError("--mu/--gamma need --R-o and --R-i (to convert alpha_gamma to SI)")


def run(args) -> int:
    _check(args)
    tissue = tissue_from_args(args)
    res = infer_folds(args.folds, args.alpha_R, R_o=args.R_o, R_i=args.R_i, mu=args.mu,
                      gamma=args.gamma, alpha_k=args.alpha_k,
                      alpha_gamma_range=(args.alpha_gamma_from, args.alpha_gamma_to),
                      scan_step=args.scan_step, tol=args.tol, tissue=tissue)
    if args.json:
        print(json.dumps(res.as_dict(), default=_json_default))
        return EXIT_OK
    print(f"folds N = {res.folds} -> wavenumber m = {res.m} (m furrows of cos(m Theta) on the "
          f"full circle); alpha_R = {res.alpha_R:.6g}, alpha_k = {res.alpha_k:g}; "
          f"alpha_gamma searched in [{res.alpha_gamma_range[0]:g}, "
          f"{res.alpha_gamma_range[1]:g}]")
    if not tissue.is_paper_model:
        print(f"  model: {tissue.describe()}")
    if not res.intervals:
        for n in res.notes:
            print(f"  {n}")
    for iv in res.intervals:
        a, b = iv.alpha_gamma
        line = (f"  alpha_gamma in [{a:.4f}, {b:.4f}]  g_cr in [{iv.g_cr[0]:.5f}, "
                f"{iv.g_cr[1]:.5f}]  {iv.regime}")
        if iv.gamma_SI is not None:
            line += f"  gamma in [{iv.gamma_SI[0]:.4g}, {iv.gamma_SI[1]:.4g}] N/m"
        if iv.mu_SI is not None:
            line += f"  mu in [{iv.mu_SI[0]:.4g}, {iv.mu_SI[1]:.4g}] Pa"
        if any(iv.clipped):
            line += "  (clipped at the search range)"
        print(line)
    return EXIT_OK


def _json_default(x):
    if isinstance(x, float) and math.isinf(x):
        return None
    raise TypeError(type(x).__name__)
