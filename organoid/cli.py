"""Command line: ``organoid <command> ...`` (also ``python -m organoid``).

The entry point of the commands package: `main(argv) -> int` parses, dispatches through the
explicit table `COMMANDS` (name -> command module, each with `add_arguments(parser)` and
`run(args) -> int`) and turns bad input into one line on stderr and exit status 2; a solver
that does not converge returns 1 after saving what it computed.  A command's module is
imported only when that command runs, so the linear-stability commands never load DOLFINx.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from . import __version__
from .commands.common import EXIT_FAILED, EXIT_USAGE, UsageError
from .params import ParameterError
from .progress import launcher_rank, quiet_jit_logs

# name -> (module of organoid.commands, one-line help).  The order is the --help order.
COMMANDS = {
    "demo": ("demo", "thresholds of the wild-type and LIS1 presets, with a figure"),
    "threshold": ("threshold", "critical growth g_cr, m_cr and the g_m table (Stroh)"),
    "sweep": ("sweep", "g_cr, m_cr along alpha_gamma or alpha_R (resumable CSV)"),
    "mesh": ("mesh", "write a mesh of the computational domain"),
    "postbuckle": ("postbuckle", "FE continuation in g past the threshold"),
    "inertia": ("inertia", "negative Hessian directions vs g (spurious-mode check)"),
    "check-threshold": ("check_threshold", "FE (SLEPc) vs Stroh threshold"),
}


class _Parser(argparse.ArgumentParser):
    """argparse that raises instead of printing usage + exiting, so errors are one line."""

    def error(self, message):
        raise UsageError(message)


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
            mod = importlib.import_module(f"organoid.commands.{modname}")
        except ImportError as e:  # e.g. DOLFINx missing: the command reports it when used
            sp.set_defaults(_missing=f"'{name}' is unavailable: {e}")
            continue
        mod.add_arguments(sp)
        sp.set_defaults(_run=mod.run)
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
