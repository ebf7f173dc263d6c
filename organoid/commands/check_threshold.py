"""`organoid check-threshold`: Stroh g_cr, m_cr against the FE g_cr_fe, m_cr_fe (root of the
smallest Hessian eigenvalue on the incompressible subspace) and their relative difference.
--geometry sphere: the ball's spherical Stroh g_cr, l_cr against its axisymmetric FE."""
from __future__ import annotations

import json
import sys

from ..drivers.radial import check_threshold, threshold_mismatch
from ..fem import compat
from .common import EXIT_OK, add_dimensionless, add_model_options, params_from_args
from .fe import (SOLVER_ERRORS, add_fe_options, add_geometry_option, check_geometry_inputs,
                 fe_model_from_args, petsc_options_from_args, report_solver_failure)


def add_arguments(p):
    add_geometry_option(p)
    add_dimensionless(p)
    add_fe_options(p)
    add_model_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args) -> int:
    params = params_from_args(args)
    check_geometry_inputs(args, params)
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
    k = th.wavenumber
    why = threshold_mismatch(th.g_cr, th.m_cr, th.g_cr_stroh, th.m_cr_stroh,
                             f"{args.mesh_kind} {args.resolution}", wavenumber=k)
    if why is not None:  # the measurement stands; say what it means
        print(f"organoid: warning: {why}", file=sys.stderr)
    sphere = th.geometry == "sphere"
    if args.json:
        d = th.as_dict()
        keys = ("g_cr_stroh", f"{k}_cr_stroh", "g_cr_fe", f"{k}_cr_fe", "rel_diff",
                "element", "resolution", "mesh_kind", "n_dofs", "alpha_R", "alpha_gamma",
                "alpha_k") + (("localisation_fe",) if sphere else ())
        out = {"geometry": th.geometry} if sphere else {}
        out.update({key: d[key] for key in keys})
        print(json.dumps({**out, **model.tissue.as_dict()}))
        return EXIT_OK
    print(("sphere: " if sphere else "") + f"alpha_R = {params.alpha_R:.6g}  "
          f"alpha_gamma = {params.alpha_gamma:.6g}"
          + ("" if sphere else f"  alpha_k = {params.alpha_k:.6g}"))
    if not model.is_paper_model:
        print(f"model: {model.tissue.describe()}")
    w = 18 if sphere else 8
    print(f"{'Stroh:':<{w}}g_cr = {th.g_cr_stroh:.8f}   {k}_cr = {th.m_cr_stroh}")
    print(f"{'FE (axisymmetric):' if sphere else 'FE:':<{w}}g_cr = {th.g_cr:.8f}   "
          f"{k}_cr = {th.m_cr}   ({th.localisation}; "
          f"{args.element}, {args.mesh_kind} {args.resolution}, {th.n_dofs} dofs, "
          f"{th.evaluations} eigen-solves)")
    print(f"relative difference g_cr_fe/g_cr_stroh - 1 = {th.rel_diff:+.3e}")
    return EXIT_OK
