"""Argument helpers shared by every command: the parameter options, exit codes, errors.

Every command module of this package provides ``add_arguments(parser)`` and
``run(args) -> int``; the table in organoid.commands lists them.  Nothing outside this
package (and organoid.cli, its entry point) imports it.
"""
from __future__ import annotations

from ..params import ParameterError, Params, PhysicalParams

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


class UsageError(Exception):
    """Bad command-line input (exit status 2)."""


def add_dimensionless(p, alpha_gamma_default=None):
    """--alpha-R/--alpha-gamma/--alpha-k, or physical --mu/--gamma/--R-o/--R-i/--k-s."""
    p.add_argument("--alpha-R", type=float, help="R_i/R_o in (0, 1)")
    p.add_argument("--alpha-gamma", type=float, default=alpha_gamma_default,
                   help="gamma/(mu R_o) >= 0")
    p.add_argument("--alpha-k", type=float, default=0.0, help="k_s R_o/mu >= 0 (Appendix B)")
    g = p.add_argument_group("physical inputs (SI) instead of alpha_*")
    g.add_argument("--mu", type=float, help="shear modulus [Pa]")
    g.add_argument("--gamma", type=float, help="surface tension [N/m]")
    g.add_argument("--R-o", type=float, help="outer radius [m]")
    g.add_argument("--R-i", type=float, help="lumen radius [m]")
    g.add_argument("--k-s", type=float, default=0.0, help="spring constant [N/m^3]")


def params_from_args(args) -> Params:
    phys = [args.mu, args.gamma, args.R_o, args.R_i]
    if any(v is not None for v in phys):
        if any(v is None for v in phys):
            raise UsageError("physical inputs need all of --mu, --gamma, --R-o, --R-i")
        if args.alpha_R is not None:
            raise UsageError("give either --alpha-R/--alpha-gamma or physical inputs, not both")
        return PhysicalParams(args.mu, args.gamma, args.R_o, args.R_i, args.k_s).dimensionless()
    if args.alpha_R is None:
        raise UsageError("--alpha-R is required (or --mu --gamma --R-o --R-i)")
    ag = 0.0 if args.alpha_gamma is None else args.alpha_gamma
    return Params(args.alpha_R, ag, args.alpha_k)


__all__ = ["EXIT_OK", "EXIT_FAILED", "EXIT_USAGE", "UsageError", "ParameterError",
           "add_dimensionless", "params_from_args"]
