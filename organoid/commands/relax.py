"""`organoid relax`: the state the organoid settles in at a fixed growth g.

From the radial state at g pushed along its lowest unstable eigenvector (--switch), or
from a row of an earlier `postbuckle --save-states` run (--from DIR --row N: that run's
mesh, element and imperfection), a descent that never raises the energy until the Hessian
has no negative direction (organoid.drivers.relax).  OUT/observables.csv has one row per
accepted descent step, OUT/run.json the parameters and `final` (stable, negative
directions, delta_r, energy, sulci, contact_pairs).  Without contact mechanics (--contact
none) a descent that brings the free boundary onto itself stops there (status contact);
with --contact ipc (the IPC Toolkit's barrier in the energy) it goes on through contact.
"""
from __future__ import annotations

import math
import sys

from ..drivers.config import ConfigError, MeshConfig, OutputConfig, SolverConfig
from ..drivers.relax import RelaxConfig, relax
from ..fem import compat
from ..fem.mesh import DEFAULT_DOMAIN
from ..numerics.descent import DescentOptions
from ..params import ParameterError
from ..progress import StatusLine
from .common import (EXIT_FAILED, EXIT_OK, add_dimensionless, add_model_options,
                     check_int_range, params_from_args)
from .fe import (SOLVER_ERRORS, add_contact_parameters, add_domain_option, add_fe_options,
                 add_run_dir_options, check_contact_args, claim_run_dir,
                 contact_params_from_args, fe_model_from_args, flag_config_errors,
                 petsc_options_from_args, report_solver_failure, with_out_dir)

FLAGS = {"g": "--g", "start": "--from/--switch", "row": "--row", "source": "--from",
         "mesh.resolution": "--resolution", "mesh.kind": "--mesh-kind",
         "mesh.domain": "--domain", "to_domain": "--domain",
         "solver.element": "--element", "solver.petsc_options": "--petsc-option",
         "output.xdmf_every": "--xdmf-every"}


RELAX_CONTACT = ("none", "ipc")


def add_arguments(p):
    add_dimensionless(p)
    add_model_options(p)
    add_fe_options(p)
    add_domain_option(p, default=None, what="; with --from the source run's, a half-disk "
                                            "state continued on the full disk by reflection")
    p.add_argument("--g", type=float, required=True, help="the growth at which to relax (> 1)")
    start = p.add_mutually_exclusive_group(required=True)
    start.add_argument("--switch", action="store_true",
                       help="start from the radial state at g, pushed along its lowest "
                            "unstable eigenvector")
    start.add_argument("--from", dest="source", metavar="DIR",
                       help="start from a state saved by `postbuckle --save-states --out DIR` "
                            "(its mesh and element are used)")
    p.add_argument("--row", type=int, help="with --from: the row of DIR/observables.csv")
    p.add_argument("--side", type=int, choices=(-1, 1), default=1,
                   help="the side of the push off a saddle (default 1: the eigenvector's "
                        "largest radial displacement outwards)")
    p.add_argument("--push", type=float, default=DescentOptions.push,
                   help=f"push amplitude in u_r (default {DescentOptions.push:g})")
    p.add_argument("--max-steps", type=int, default=DescentOptions.max_steps,
                   help=f"largest number of descent steps (default {DescentOptions.max_steps})")
    p.add_argument("--contact", default="none", choices=RELAX_CONTACT,
                   help="none: stop where the free boundary touches itself; ipc: "
                        "frictionless self-contact (the IPC Toolkit's barrier in the "
                        "energy), the descent goes on (default: none)").noun = "contact"
    add_contact_parameters(p)
    p.add_argument("--xdmf-every", type=int, default=0,
                   help="XDMF fields every k steps (0: only at the end, -1: never)")
    p.add_argument("--no-progress", action="store_true", help="no status line or log of the steps")
    add_run_dir_options(p)


def config_from_args(args) -> RelaxConfig:
    params = params_from_args(args)
    check_contact_args(args)
    if args.source is None and args.row is not None:
        raise ParameterError("--row needs --from DIR")
    if args.source is not None and args.row is None:
        raise ParameterError("--from needs --row N")
    if args.row is not None:
        check_int_range(args.row, "--row", 0)
    if not (math.isfinite(args.push) and args.push > 0):
        raise ParameterError(f"--push must be a finite number > 0, got {args.push!r}")
    check_int_range(args.max_steps, "--max-steps", 1, 100_000)
    model = fe_model_from_args(args)
    petsc = petsc_options_from_args(args)
    with flag_config_errors(FLAGS):
        cfg = RelaxConfig(
            params=params, g=args.g, model=model,
            mesh=MeshConfig(resolution=args.resolution, kind=args.mesh_kind,
                            domain=args.domain or DEFAULT_DOMAIN),
            solver=SolverConfig(element=args.element, petsc_options=petsc),
            descent=DescentOptions(push=args.push, side=args.side, max_steps=args.max_steps),
            start="from" if args.source is not None else "switch",
            source=args.source, row=args.row,
            to_domain=args.domain if args.source is not None else None,
            contact=contact_params_from_args(args),
            output=OutputConfig(xdmf_every=args.xdmf_every, progress=not args.no_progress))
    return with_out_dir(cfg, args)


def run(args) -> int:
    cfg = config_from_args(args)
    comm = compat.MPI.COMM_WORLD
    claim_run_dir(args, cfg, comm, "the relaxed run needs a directory of its own")
    # the state after every step on one updating line (plain lines when not a terminal)
    line = StatusLine("relax", rank=comm.rank) \
        if (cfg.output.progress and comm.rank == 0) else None
    try:
        r = relax(cfg, comm=comm, log=(lambda m: line.message(f"relax: {m}")) if line else None,
                  show=line.update if line else None)
    except ConfigError as e:  # a --from run that does not fit: before any descent
        raise ParameterError(f"{FLAGS.get(e.field, e.field)}: {e}") from None
    except SOLVER_ERRORS as e:
        if line is not None:
            line.close()
        return report_solver_failure(e, comm)
    finally:
        if line is not None:
            line.close()
    if comm.rank == 0:
        f = r.info.get("final", {})
        print(f"g = {cfg.g:g}: {r.branch.status} after {len(r.rows) - 1} steps; "
              f"{'stable' if f.get('stable') else 'unstable'} "
              f"({f.get('negative_directions')} negative directions), delta_r = "
              f"{f.get('delta_r', math.nan):.6g}, {f.get('sulci')} sulci, energy "
              f"{f.get('energy', math.nan):.10g}; results in {cfg.output.out}")
        if r.branch.message:
            print(f"  {r.branch.message}")
    if not r.ok:
        if comm.rank == 0:
            print(f"organoid: relax did not reach a stable state ({r.branch.status}: "
                  f"{r.branch.message}); the steps so far are kept in {cfg.output.out}",
                  file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK
