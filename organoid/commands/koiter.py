"""`organoid koiter`: weakly nonlinear (Koiter) analysis at the FE critical point.

Prints the FE critical growth g_c (root of the smallest Hessian eigenvalue on the radial
path), its wavenumber m, the kind of the bifurcation (supercritical / subcritical), the
quartic coefficient and the amplitude law delta_r ~ A sqrt|g - g_c|.
"""
from __future__ import annotations

import json
import math

from ..drivers.branch import koiter_at_threshold
from ..fem import compat
from .common import (EXIT_OK, add_dimensionless, add_model_options,
                     params_from_args)
from .fe import (SOLVER_ERRORS, add_fe_options, add_geometry_option, check_geometry_inputs,
                 fe_model_from_args, petsc_options_from_args, report_solver_failure)

NORMALISATION = (
    "Normalisation: phi is the critical eigenvector of the Hessian scaled to largest u_r = 1 "
    "over the free boundary and the interface (on the free boundary for a surface mode, on "
    "the interface for an interface mode); the reduced energy is E(xi, g) = c/2 (g - g_c) xi^2 + b/24 xi^4 with "
    "w = w_c + xi phi + xi^2/2 psi, psi.phi = 0.  `quartic` is b = Pi''''[phi^4] - "
    "3 Pi''[psi, psi] (b > 0: supercritical); `amplitude_coefficient` is A in "
    "delta_r = A sqrt|g - g_c| = xi (max - min of phi's u_r on the free boundary), "
    "xi = sqrt(6 |c| / |b|) sqrt|g - g_c|.")


def add_arguments(p):
    p.description = (p.description or "") + ".  " + NORMALISATION
    add_geometry_option(p)
    add_dimensionless(p)
    add_model_options(p)
    add_fe_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args) -> int:
    params = params_from_args(args)
    check_geometry_inputs(args, params)
    model = fe_model_from_args(args)
    opts = petsc_options_from_args(args)
    comm = compat.MPI.COMM_WORLD
    try:
        k = koiter_at_threshold(params, args.resolution, args.element, args.mesh_kind,
                                model=model, petsc_options=opts)
    except SOLVER_ERRORS as e:
        return report_solver_failure(e, comm)
    if comm.rank != 0:
        return EXIT_OK
    if args.json:
        k = {**k, **model.tissue.as_dict()}
        print(json.dumps({key: (None if isinstance(v, float) and not math.isfinite(v) else v)
                          for key, v in k.items()}))
        return EXIT_OK
    w = "l" if k.get("geometry") == "sphere" else "m"
    print(("sphere (axisymmetric modes): " if w == "l" else "")
          + f"alpha_R = {params.alpha_R:.6g}  alpha_gamma = {params.alpha_gamma:.6g}  "
          f"alpha_k = {params.alpha_k:.6g}  ({args.element}, {args.mesh_kind} "
          f"{args.resolution}, {k['dofs']} dofs)")
    print(f"FE critical point g_c = {k['g_c']:.8f}, {w} = {k[w]}  (Stroh g_cr = "
          f"{k['g_cr_stroh']:.8f}, {w}_cr = {k[w + '_cr_stroh']})")
    print(f"{k['kind']}: quartic b = {k['quartic']:.6g}, slope c = {k['slope']:.6g}, "
          f"cubic a = {k['cubic']:.3g}")
    print(f"delta_r ~ {k['amplitude_coefficient']:.6g} sqrt|g - g_c| "
          f"(on the side g {'>' if k['branch_side'] > 0 else '<'} g_c)")
    return EXIT_OK

