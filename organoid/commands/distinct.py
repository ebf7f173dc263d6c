"""`organoid distinct`: the distinct equilibria at a fixed growth g, by deflation.

From rows of an earlier `postbuckle --save-states` run (--from DIR --row N, repeatable), the
radial state (--radial), the state `organoid relax --switch` lands on (--switch) and the
states its descent lands on from the radial state pushed along each of its K lowest
eigenvectors (--descents K), deflated Newton finds up to --count distinct equilibria at g (organoid.drivers.distinct), each with its stability in both
symmetry sectors, energy, delta_r, wavenumber, sulci and contact pairs.  OUT/states.csv has
one row per state, OUT/run.json the parameters and `states`, OUT/fields.xdmf their fields.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

from ..drivers.config import ConfigError, MeshConfig, OutputConfig, SolverConfig
from ..drivers.distinct import DistinctConfig, distinct
from ..fem import compat
from ..fem.mesh import DEFAULT_DOMAIN
from ..numerics.deflation import DeflationOptions
from ..numerics.descent import DescentOptions
from ..params import ParameterError
from .common import (EXIT_FAILED, EXIT_OK, add_dimensionless, add_model_options,
                     check_int_range, params_from_args)
from .fe import (SOLVER_ERRORS, add_contact_parameters, add_fe_options, add_run_dir_options,
                 check_contact_args, claim_run_dir, contact_params_from_args,
                 fe_model_from_args, flag_config_errors, petsc_options_from_args,
                 report_solver_failure, with_out_dir)
from .relax import RELAX_CONTACT

FLAGS = {"g": "--g", "start": "--from/--radial/--switch/--descents", "descents": "--descents", "row": "--row", "source": "--from",
         "count": "--count", "directions": "--directions", "push": "--push",
         "mesh.resolution": "--resolution", "mesh.kind": "--mesh-kind",
         "solver.element": "--element", "solver.petsc_options": "--petsc-option"}


def add_arguments(p):
    add_dimensionless(p)
    add_model_options(p)
    add_fe_options(p)
    p.add_argument("--g", type=float, required=True, help="the growth (> 1)")
    p.add_argument("--from", dest="source", metavar="DIR",
                   help="start from states saved by `postbuckle --save-states --out DIR` "
                        "(its mesh and element are used)")
    p.add_argument("--row", type=int, action="append", default=[],
                   help="with --from: a row of DIR/observables.csv (repeatable)")
    p.add_argument("--radial", action="store_true",
                   help="start (also) from the radial state at g: the guesses are pushes "
                        "along its lowest (unstable) eigenvectors")
    p.add_argument("--switch", action="store_true",
                   help="start (also) from the state `relax --switch` lands on")
    p.add_argument("--descents", type=int, default=0,
                   help="start (also) from the states the descent of relax lands on from the "
                        "radial state pushed along each of its K lowest eigenvectors "
                        "(default 0)")
    p.add_argument("--count", type=int, default=DistinctConfig.count,
                   help=f"largest number of distinct states (default {DistinctConfig.count})")
    p.add_argument("--directions", type=int, default=DistinctConfig.directions,
                   help="guesses: each start +- --push along this many of its lowest "
                        f"eigenvectors (default {DistinctConfig.directions})")
    p.add_argument("--push", type=float, default=DistinctConfig.push,
                   help="size of a guess's perturbation, in the largest radial displacement "
                        f"(default {DistinctConfig.push:g})")
    p.add_argument("--deflation-power", type=float, default=DeflationOptions.power,
                   help=f"power p of the deflation (default {DeflationOptions.power:g})")
    p.add_argument("--deflation-shift", type=float, default=DeflationOptions.shift,
                   help=f"shift of the deflation (default {DeflationOptions.shift:g})")
    p.add_argument("--contact", default="none", choices=RELAX_CONTACT,
                   help="none: no contact mechanics; ipc: frictionless self-contact (the IPC "
                        "Toolkit's barrier in the energy; default: none)").noun = "contact"
    add_contact_parameters(p)
    p.add_argument("--no-xdmf", action="store_true", help="no XDMF fields of the states")
    p.add_argument("--no-progress", action="store_true", help="no log of the search")
    add_run_dir_options(p)


def config_from_args(args) -> DistinctConfig:
    params = params_from_args(args)
    check_contact_args(args)
    if args.source is None and args.row:
        raise ParameterError("--row needs --from DIR")
    if args.source is not None and not args.row:
        raise ParameterError("--from needs --row N")
    check_int_range(args.descents, "--descents", 0, 10)
    if args.source is None and not (args.switch or args.radial or args.descents):
        raise ParameterError("give a start: --from DIR --row N, --radial, --switch or "
                             "--descents K")
    for row in args.row:
        check_int_range(row, "--row", 0)
    check_int_range(args.count, "--count", 1, 100)
    check_int_range(args.directions, "--directions", 0, 10)
    for flag, value in (("--push", args.push), ("--deflation-power", args.deflation_power)):
        if not (math.isfinite(value) and value > 0):
            raise ParameterError(f"{flag} must be a finite number > 0, got {value!r}")
    if not (math.isfinite(args.deflation_shift) and args.deflation_shift >= 0):
        raise ParameterError(f"--deflation-shift must be a finite number >= 0, got "
                             f"{args.deflation_shift!r}")
    model = fe_model_from_args(args)
    petsc = petsc_options_from_args(args)
    with flag_config_errors(FLAGS):
        cfg = DistinctConfig(
            params=params, g=args.g, model=model,
            mesh=MeshConfig(resolution=args.resolution, kind=args.mesh_kind,
                            domain=DEFAULT_DOMAIN),
            solver=SolverConfig(element=args.element, petsc_options=petsc),
            source=Path(args.source) if args.source is not None else None,
            rows=tuple(dict.fromkeys(args.row)), radial=args.radial,
            switch=args.switch, descents=args.descents, count=args.count,
            directions=args.directions, push=args.push,
            deflation=DeflationOptions(power=args.deflation_power,
                                       shift=args.deflation_shift),
            descent=DescentOptions(), contact=contact_params_from_args(args),
            output=OutputConfig(xdmf_every=-1 if args.no_xdmf else 0,
                                progress=not args.no_progress))
    return with_out_dir(cfg, args)


def run(args) -> int:
    cfg = config_from_args(args)
    comm = compat.MPI.COMM_WORLD
    out = claim_run_dir(args, cfg, comm, "the distinct states need a directory of their own")
    log = None
    if cfg.output.progress and comm.rank == 0:
        def log(m):
            print(f"distinct: {m}", file=sys.stderr, flush=True)
    try:
        r = distinct(cfg, comm=comm, log=log)
    except ConfigError as e:  # a --from run that does not fit: before any search
        raise ParameterError(f"{FLAGS.get(e.field, e.field)}: {e}") from None
    except SOLVER_ERRORS as e:
        if comm.rank == 0:
            print(f"organoid: distinct: the states found so far are kept in {out}",
                  file=sys.stderr)
        return report_solver_failure(e, comm)
    if comm.rank == 0:
        for s in r.info["states"]:
            print(f"state {s['state']} ({s['start']}, {s['guess']}): energy "
                  f"{s['energy']:.10g}, delta_r {s['delta_r']:.6g}, {s['sulci']} sulci, "
                  f"m {s['m_dominant']}, {'stable' if s['stable'] else 'unstable'} "
                  f"({s['negative_directions']} negative directions), "
                  f"{s['contact_pairs']} contact pairs")
        print(f"g = {cfg.g:g}: {r.info['status']}: {r.info.get('message', '')}; results in "
              f"{out}")
    if not r.ok:
        if comm.rank == 0:
            print(f"organoid: distinct: {r.info.get('message', r.info['status'])}; the states "
                  f"found are kept in {out}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK
