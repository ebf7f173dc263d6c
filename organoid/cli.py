"""Command line: ``organoid <command> ...`` (also ``python -m organoid``).

Every command is ``main(argv) -> int``-style: bad input prints one line on stderr and
returns 2; a solver that does not converge returns 1 after saving what it computed.
Commands that need DOLFINx are imported lazily so that the linear-stability commands work
without it.
"""
from __future__ import annotations

import argparse
import importlib
import json
import sys

from . import __version__
from .params import ParameterError, PhysicalParams, Params
from .progress import launcher_rank, quiet_jit_logs

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


class UsageError(Exception):
    """Bad command-line input (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    """argparse that raises instead of printing usage + exiting, so errors are one line."""

    def error(self, message):
        raise UsageError(message)


# name -> (module, help).  Each module provides add_arguments(parser) and run(args) -> int.
COMMANDS = {
    "demo": ("organoid.demo", "thresholds of the wild-type and LIS1 presets, with a figure"),
    "threshold": ("organoid.cli", "critical growth g_cr, m_cr and the g_m table (Stroh)"),
    "sweep": ("organoid.sweep", "g_cr, m_cr along alpha_gamma or alpha_R (resumable CSV)"),
    "mesh": ("organoid.fem.commands", "write a mesh of the computational domain"),
    "postbuckle": ("organoid.fem.commands", "FE continuation in g past the threshold"),
    "inertia": ("organoid.fem.stability_commands",
                "negative Hessian directions vs g (spurious-mode check)"),
    "check-threshold": ("organoid.fem.stability_commands", "FE (SLEPc) vs Stroh threshold"),
}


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


# ---- threshold ------------------------------------------------------------------------
def add_arguments(p):
    add_dimensionless(p)
    p.add_argument("--m-max", type=int, help="largest mode (default: chosen automatically)")
    p.add_argument("--g-max", type=float, default=4.0, help="search g in (1, g_max]")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args) -> int:
    from .stroh import NoRootError, critical_threshold

    params = params_from_args(args)
    if args.m_max is not None and args.m_max < 2:
        raise ParameterError(f"--m-max must be >= 2, got {args.m_max}")
    try:
        th = critical_threshold(params.alpha_R, params.alpha_gamma, params.alpha_k,
                                m_max=args.m_max, g_max=args.g_max)
    except NoRootError as e:
        print(f"organoid: {e}", file=sys.stderr)
        return EXIT_FAILED
    if args.json:
        print(json.dumps(th.as_dict()))
        return EXIT_OK
    print(f"alpha_R = {params.alpha_R:.6g}  alpha_gamma = {params.alpha_gamma:.6g}  "
          f"alpha_k = {params.alpha_k:.6g}")
    print(f"g_cr = {th.g_cr:.8f}   m_cr = {th.m_cr}")
    print("   m        g_m")
    for m, g in sorted(th.g_m.items()):
        mark = "  <- critical" if m == th.m_cr else ""
        print(f"{m:4d}  {g:.8f}{mark}")
    if th.no_root:
        print(f"no root below g = {th.g_max:g} for m = {', '.join(map(str, th.no_root))}")
    return EXIT_OK


# ---- dispatch ---------------------------------------------------------------------------
def build_parser(selected: str | None = None) -> _Parser:
    """The parser; only the selected command's module is imported (DOLFINx is slow to load
    and not needed by the linear-stability commands)."""
    parser = _Parser(prog="organoid", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"organoid {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, (modname, help_) in COMMANDS.items():
        sp = sub.add_parser(name, help=help_, description=help_)
        if name != selected:
            continue
        try:
            mod = importlib.import_module(modname)
        except ImportError as e:  # e.g. DOLFINx missing: the command reports it when used
            sp.set_defaults(_missing=f"'{name}' is unavailable: {e}")
            continue
        adder = getattr(mod, f"add_{name.replace('-', '_')}_arguments", None) or mod.add_arguments
        runner = getattr(mod, f"run_{name.replace('-', '_')}", None) or mod.run
        adder(sp)
        sp.set_defaults(_run=runner)
    return parser


def _error(message: str) -> None:
    """One line on stderr, from rank 0 only when started under mpirun."""
    if launcher_rank() == 0:
        print(message, file=sys.stderr)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        selected = next((a for a in argv if a in COMMANDS), None)
        parser = build_parser(selected)
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return EXIT_USAGE
        quiet_jit_logs()
        if getattr(args, "_missing", None):
            _error(f"organoid: {args._missing}")
            return EXIT_FAILED
        return int(args._run(args))
    except (UsageError, ParameterError) as e:
        _error(f"organoid: error: {e}")
        return EXIT_USAGE
    except KeyboardInterrupt:
        _error("organoid: interrupted")
        return 130


def entry_point() -> int:
    return main()
