"""`organoid threshold`: critical growth g_cr, m_cr and the g_m table (Stroh, Section 4)."""
from __future__ import annotations

import json
import sys

from ..stroh import NoRootError, critical_threshold
from .common import (EXIT_FAILED, EXIT_OK, M_MAX_LIMIT, add_dimensionless, add_model_options,
                     check_g_max, check_m_max, params_from_args, tissue_from_args)


def add_arguments(p):
    add_dimensionless(p)
    p.add_argument("--m-max", type=int,
                   help=f"largest mode, 2..{M_MAX_LIMIT} (default: chosen automatically)")
    p.add_argument("--g-max", type=float, default=4.0, help="search g in (1, g_max]")
    add_model_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args) -> int:
    params = params_from_args(args)
    check_m_max(args.m_max)
    check_g_max(args.g_max)
    tissue = tissue_from_args(args)
    try:
        th = critical_threshold(params.alpha_R, params.alpha_gamma, params.alpha_k,
                                m_max=args.m_max, g_max=args.g_max, tissue=tissue)
    except NoRootError as e:
        print(f"organoid: {e}", file=sys.stderr)
        return EXIT_FAILED
    if args.json:
        print(json.dumps(th.as_dict()))
        return EXIT_OK
    print(f"alpha_R = {params.alpha_R:.6g}  alpha_gamma = {params.alpha_gamma:.6g}  "
          f"alpha_k = {params.alpha_k:.6g}")
    if not tissue.is_paper_model:
        print(f"model: {tissue.describe()}")
    print(f"g_cr = {th.g_cr:.8f}   m_cr = {th.m_cr}")
    print("   m        g_m")
    for m, g in sorted(th.g_m.items()):
        mark = "  <- critical" if m == th.m_cr else ""
        print(f"{m:4d}  {g:.8f}{mark}")
    if th.no_root:
        print(f"no root below g = {th.g_max:g} for m = {', '.join(map(str, th.no_root))}")
    if th.g_limit:
        print(f"search stopped at g = {th.g_max:g}: {th.g_limit}")
    return EXIT_OK
