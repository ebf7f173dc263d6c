"""Options shared by the finite-element commands (they need DOLFINx, the others do not)."""
from __future__ import annotations

import contextlib
import math
import sys
from dataclasses import replace
from pathlib import Path

from ..drivers.config import ConfigError
from ..drivers.radial import StabilityError
from ..fem import compat
from ..numerics.arclength import LinearSolveError
from ..fem.contact import (CORNERS, DHAT_FRACTION, KAPPA_FACTOR, SAMPLES, ContactParams,
                           import_ipctk)
from ..fem.energy import GEOMETRIES, OrganoidModel
from ..fem.mesh import DEFAULT_DOMAIN, DOMAINS, KINDS, POLAR_KINDS, RESOLUTIONS
from ..numerics.newton import ConvergenceError
from ..numerics.petsctools import (PREFIXES, PetscOptionError, check_petsc_values,
                                   parse_petsc_options)
from ..fem.spaces import DEFAULT_ELEMENT, ELEMENTS
from ..stroh import NoRootError
from ..params import ParameterError
from ..paths import check_output_dir_collective, claim_output_dir, collective
from .common import EXIT_FAILED, UsageError, check_sphere_springs, named, tissue_from_args

# What a finite-element command reports as a failure (exit 1), not as bad input (exit 2)
SOLVER_ERRORS = (NoRootError, StabilityError, ConvergenceError, LinearSolveError)


def add_fe_options(p):
    """--resolution, --element, --mesh-kind, --petsc-option: every FE command's options."""
    p.add_argument("--resolution", default="default", choices=tuple(RESOLUTIONS),
                   help="mesh resolution (default: default)").noun = "resolution"
    p.add_argument("--element", default=DEFAULT_ELEMENT, choices=ELEMENTS,
                   help=f"mixed element (default: {DEFAULT_ELEMENT})").noun = "element"
    p.add_argument("--mesh-kind", default="polar", choices=KINDS,
                   help="mesh kind (default: polar)").noun = "mesh kind"
    p.add_argument("--petsc-option", action="append", default=[], metavar="KEY=VALUE",
                   help="PETSc option for one of the solvers, with its prefix ("
                        + ", ".join(sorted(PREFIXES.values()))
                        + "), e.g. organoid_newton_snes_linesearch_type=bt; repeatable")


def add_domain_option(p, default=DEFAULT_DOMAIN, what: str = ""):
    """--domain: the computational domain of a post-buckling computation."""
    p.add_argument("--domain", default=default, choices=DOMAINS,
                   help="half: the half disk, states symmetric about the axis (their "
                        "stability in both symmetry sectors); disk: the full disk, any state "
                        f"(mesh kind polar; default: half{what})").noun = "domain"


def add_run_dir_options(p):
    """--out DIR and --overwrite of a command that writes one run to a directory."""
    p.add_argument("--out", required=True,
                   help="output directory (new or empty; locked while the run writes it)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the earlier run that --out holds (its files are removed)")


def petsc_options_from_args(args) -> dict:
    """The --petsc-option values, each checked by the kind of solver that reads it (on
    every rank: each reads them on COMM_SELF)."""
    try:
        return check_petsc_values(parse_petsc_options(args.petsc_option))
    except PetscOptionError as e:
        raise named("--petsc-option", e) from None



def add_geometry_option(p):
    """--geometry disk|sphere (the FE commands that have the ball)."""
    p.add_argument("--geometry", default="disk", choices=tuple(GEOMETRIES),
                   help="disk (the paper's 2D organoid, default) or sphere (the ball, "
                        "axisymmetric FE in its meridional half plane; the wavenumber is "
                        "the degree l; docs/theory/sphere.md)").noun = "geometry"


def check_geometry_inputs(args, params):
    """The ball has no springs and is meshed by the structured polar kinds (UsageError)."""
    if getattr(args, "geometry", "disk") != "sphere":
        return
    check_sphere_springs("sphere", params.alpha_k)
    if args.mesh_kind not in POLAR_KINDS:
        raise UsageError(f"--mesh-kind: the sphere's meshes are {', '.join(POLAR_KINDS)}, "
                         f"got {args.mesh_kind!r}")
def add_contact_parameters(p):
    """--contact-dhat, --contact-kappa: the IPC barrier's parameters (with --contact ipc)."""
    p.add_argument("--contact-dhat", type=float,
                   help="--contact ipc: barrier distance (default "
                        f"{DHAT_FRACTION:g} x the smallest free-boundary node spacing)")
    p.add_argument("--contact-kappa", type=float,
                   help=f"--contact ipc: barrier stiffness (default {KAPPA_FACTOR:g} / "
                        "dhat^3, in units of the shear modulus)")
    p.add_argument("--contact-corners", choices=CORNERS, default="raw",
                   help="--contact ipc: the stability verdict with the barrier's Hessian as "
                        "it is (raw) or with its vertex-vertex pairs' Hessians clamped to "
                        "positive semidefinite (clamped: the polyline's corners, whose "
                        "concavity the smooth boundary has not, count no unstable direction; "
                        "Newton is unchanged); every row's corner_directions counts them "
                        "(default raw)")
    p.add_argument("--contact-samples", type=int, choices=SAMPLES, default=2,
                   help="--contact ipc: vertices of the barrier's polyline per quadratic edge "
                        "of the free boundary, each on that edge (2: its nodes; 4: also its "
                        "quarter points, so that the edges cannot cross between nodes the "
                        "barrier keeps apart, and a state carried onto a mesh refined there "
                        "starts apart; default 2)")


def check_contact_args(args):
    """--contact ipc needs the IPC Toolkit; the barrier parameters need --contact ipc."""
    if args.contact == "ipc":
        import_ipctk()  # ContactUnavailable (a ParameterError): one line, exit 2
    elif args.contact_dhat is not None or args.contact_kappa is not None:
        raise ParameterError("--contact-dhat/--contact-kappa need --contact ipc")
    elif args.contact_corners != "raw":
        raise ParameterError("--contact-corners needs --contact ipc")
    elif args.contact_samples != 2:
        raise ParameterError("--contact-samples needs --contact ipc")


def contact_params_from_args(args) -> ContactParams | None:
    """The barrier's parameters of --contact ipc (None: no contact term), validated."""
    if args.contact != "ipc":
        return None
    for flag, value in (("--contact-dhat", args.contact_dhat),
                        ("--contact-kappa", args.contact_kappa)):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise ParameterError(f"{flag} must be a finite number > 0, got {value!r}")
    return ContactParams(args.contact_dhat, args.contact_kappa, args.contact_corners,
                         args.contact_samples)


def fe_model_from_args(args) -> OrganoidModel:
    """The OrganoidModel of the --material/--growth (and --geometry) options."""
    return OrganoidModel(tissue_from_args(args), geometry=getattr(args, "geometry", "disk"))


def report_solver_failure(error, comm) -> int:
    """One line from rank 0 for a solver that failed; the exit status of a failure."""
    if comm.rank == 0:
        print(f"organoid: {error}", file=sys.stderr)
    return EXIT_FAILED


@contextlib.contextmanager
def flag_config_errors(flags: dict):
    """A ConfigError raised inside as the ParameterError naming its option (flags: the
    config field -> the option)."""
    try:
        yield
    except ConfigError as e:
        raise ParameterError(f"{flags.get(e.field, e.field)}: {e}") from None


def with_out_dir(cfg, args):
    """cfg with the checked --out directory (the same on every rank) in its output."""
    out = check_output_dir_collective(args.out, compat.MPI.COMM_WORLD, option="--out")
    return replace(cfg, output=replace(cfg.output, out=out))


def claim_run_dir(args, cfg, comm, own: str) -> Path:
    """Claim cfg's output directory for a run that may start --from another run's: not that
    run's directory (`own` says why, as "<what> needs a directory of its own"); one run per
    directory, an earlier run replaced only on request; a new directory is created once the
    --from run has been read."""
    out = cfg.output.out
    if args.source is not None and Path(args.source).resolve() == Path(out).resolve():
        raise ParameterError(f"--out: {own}, not the --from run's")
    collective(comm, claim_output_dir, out, "postbuckle", overwrite=args.overwrite,
               create=False)
    return out
