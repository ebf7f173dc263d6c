"""`organoid check-threshold`: Stroh g_cr, m_cr against the FE g_cr_fe, m_cr_fe (root of the
smallest Hessian eigenvalue on the incompressible subspace) and their relative difference."""
from __future__ import annotations

import json

from ..drivers.radial import check_threshold
from ..fem import compat
from .common import EXIT_OK, add_dimensionless, add_model_options, params_from_args
from .fe import (SOLVER_ERRORS, add_fe_options, fe_model_from_args, petsc_options_from_args,
                 report_solver_failure)


def add_arguments(p):
    add_dimensionless(p)
    add_fe_options(p)
    add_model_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args) -> int:
    params = params_from_args(args)
    opts = petsc_options_from_args(args)
    model = fe_model_from_args(args)
    comm = compat.MPI.COMM_WORLD
    try:
        th = check_threshold(params, args.resolution, args.element, args.mesh_kind,
                             petsc_options=opts, model=model)
    except SOLVER_ERRORS as e:
        return report_solver_failure(e, comm)
    if comm.rank != 0:
        return EXIT_OK
    if args.json:
        d = th.as_dict()
        out = {k: d[k] for k in ("g_cr_stroh", "m_cr_stroh", "g_cr_fe", "m_cr_fe",
                                 "rel_diff", "element", "resolution", "mesh_kind",
                                 "n_dofs", "alpha_R", "alpha_gamma", "alpha_k")}
        print(json.dumps({**out, **model.tissue.as_dict()}))
        return EXIT_OK
    print(f"alpha_R = {params.alpha_R:.6g}  alpha_gamma = {params.alpha_gamma:.6g}  "
          f"alpha_k = {params.alpha_k:.6g}")
    if not model.is_paper_model:
        print(f"model: {model.tissue.describe()}")
    print(f"Stroh:  g_cr = {th.g_cr_stroh:.8f}   m_cr = {th.m_cr_stroh}")
    print(f"FE:     g_cr = {th.g_cr:.8f}   m_cr = {th.m_cr}   ({th.localisation}; "
          f"{args.element}, {args.mesh_kind} {args.resolution}, {th.n_dofs} dofs, "
          f"{th.evaluations} eigen-solves)")
    print(f"relative difference g_cr_fe/g_cr_stroh - 1 = {th.rel_diff:+.3e}")
    return EXIT_OK
