"""Options shared by the finite-element commands (they need DOLFINx, the others do not)."""
from __future__ import annotations

from ..fem.mesh import KINDS, RESOLUTIONS
from ..fem.petsctools import PREFIXES, parse_petsc_options
from ..fem.spaces import DEFAULT_ELEMENT, ELEMENTS
from ..params import ParameterError
from .common import named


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


def petsc_options_from_args(args) -> dict:
    try:
        return parse_petsc_options(args.petsc_option)
    except ParameterError as e:
        raise named("--petsc-option", e) from None

