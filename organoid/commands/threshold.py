"""`organoid threshold`: critical growth and the table of thresholds (Stroh, Section 4), of
the disk (g_cr, m_cr, g_m) or of the sphere (--geometry sphere: g_cr, l_cr, g_l)."""
from __future__ import annotations

import json
import sys

from ..stroh import NoRootError, critical_threshold
from .common import (EXIT_FAILED, EXIT_OK, M_MAX_LIMIT, UsageError, add_dimensionless,
                     add_model_options, check_g_max, check_int_range, check_m_max,
                     check_sphere_springs, on_rank0, params_from_args, tissue_from_args)

GEOMETRIES = ("disk", "sphere")
# beyond this cut-off the table takes minutes: say so before starting
M_MAX_NOTICE = 500


def add_arguments(p):
    p.add_argument("--geometry", default="disk", choices=GEOMETRIES,
                   help="disk (the paper's 2D organoid, default) or sphere (a ball: "
                        "spherical-harmonic degree l instead of m; docs/theory/sphere.md)"
                   ).noun = "geometry"
    add_dimensionless(p)
    p.add_argument("--m-max", type=int,
                   help=f"disk: largest mode, 2..{M_MAX_LIMIT} (default: chosen automatically)")
    p.add_argument("--l-max", type=int,
                   help=f"sphere: largest degree, 2..{M_MAX_LIMIT} (default: chosen "
                        "automatically)")
    p.add_argument("--g-max", type=float, default=4.0, help="search g in (1, g_max]")
    add_model_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _check_geometry_options(args, params):
    if args.geometry == "sphere":
        if args.m_max is not None:
            raise UsageError("--m-max is the disk's cut-off; the sphere's is --l-max")
        check_sphere_springs(args.geometry, params.alpha_k)
        if args.l_max is not None:
            check_int_range(args.l_max, "--l-max", 2, M_MAX_LIMIT)
    elif args.l_max is not None:
        raise UsageError("--l-max is the sphere's cut-off; the disk's is --m-max "
                         "(or give --geometry sphere)")


def run(args) -> int:
    params = params_from_args(args)
    _check_geometry_options(args, params)
    check_m_max(args.m_max)
    check_g_max(args.g_max)
    tissue = tissue_from_args(args)
    return on_rank0(lambda: _work(args, params, tissue))


def _work(args, params, tissue) -> int:
    sphere = args.geometry == "sphere"
    cut = args.l_max if sphere else args.m_max
    if cut is not None and cut > M_MAX_NOTICE:
        k = "l" if sphere else "m"
        print(f"organoid: threshold: g_{k} of {cut - 1} modes ({k} = 2..{cut}); this takes "
              f"minutes", file=sys.stderr, flush=True)
    try:
        if sphere:
            from ..sphere_stroh import sphere_threshold
            th = sphere_threshold(params.alpha_R, params.alpha_gamma, l_max=args.l_max,
                                  g_max=args.g_max, tissue=tissue)
        else:
            th = critical_threshold(params.alpha_R, params.alpha_gamma, params.alpha_k,
                                    m_max=args.m_max, g_max=args.g_max, tissue=tissue)
    except NoRootError as e:
        print(f"organoid: {e}", file=sys.stderr)
        return EXIT_FAILED
    if args.json:
        print(json.dumps({"geometry": args.geometry, **th.as_dict()}))
        return EXIT_OK
    if sphere:
        print(f"sphere: alpha_R = {params.alpha_R:.6g}  alpha_gamma = {params.alpha_gamma:.6g}")
    else:
        print(f"alpha_R = {params.alpha_R:.6g}  alpha_gamma = {params.alpha_gamma:.6g}  "
              f"alpha_k = {params.alpha_k:.6g}")
    if not tissue.is_paper_model:
        print(f"model: {tissue.describe()}")
    k, crit, table = ("l", th.l_cr, th.g_l) if sphere else ("m", th.m_cr, th.g_m)
    print(f"g_cr = {th.g_cr:.8f}   {k}_cr = {crit}")
    print(f"   {k}        g_{k}")
    for m, g in sorted(table.items()):
        mark = "  <- critical" if m == crit else ""
        print(f"{m:4d}  {g:.8f}{mark}")
    if th.no_root:
        print(f"no root below g = {th.g_max:g} for {k} = {', '.join(map(str, th.no_root))}")
    if th.g_limit:
        print(f"search stopped at g = {th.g_max:g}: {th.g_limit}")
    return EXIT_OK
