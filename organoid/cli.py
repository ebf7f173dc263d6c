"""Command line: ``organoid <command> ...`` (also ``python -m organoid``).

The entry point of the commands package: `main(argv) -> int` parses, dispatches through the
explicit table `COMMANDS` (name -> command module, each with `add_arguments(parser)` and
`run(args) -> int`) and turns bad input into one line on stderr and exit status 2; a solver
that does not converge returns 1 after saving what it computed.  Ctrl-C and SIGTERM end a
command through KeyboardInterrupt (organoid.signals), so that it closes its files: one line
"organoid: interrupted (SIGINT)" and status 130 (143 for SIGTERM).  A closed stdout pipe
(``organoid threshold ... | head``) ends the command quietly with status 141 (SIGPIPE is
ignored again after PETSc's initialisation installed its handler, so the closed pipe shows
as BrokenPipeError).  A file that cannot be written (a full disk) is one line naming it and
status 1 (organoid.paths.OutputError).  The output locks a command took are released when
it ends.  A command's
module is imported only when that command runs, so the linear-stability commands never
load DOLFINx.
"""
from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import sys
import warnings

from . import __version__
from .commands.common import EXIT_FAILED, EXIT_USAGE, UsageError
from .params import ParameterError
from .paths import describe_os_error, release_locks
from .progress import launcher_rank, quiet_jit_logs
from .signals import exit_status, handle_signals, signal_name

EXIT_BROKEN_PIPE = 128 + 13  # as a shell reports a process killed by SIGPIPE

# name -> (module of organoid.commands, one-line help).  The order is the --help order.
COMMANDS = {
    "demo": ("demo", "thresholds of the wild-type and LIS1 presets, with a figure"),
    "threshold": ("threshold", "critical growth g_cr, m_cr and the g_m table (Stroh)"),
    "sweep": ("sweep", "g_cr, m_cr along alpha_gamma, alpha_R or alpha_k (resumable CSV)"),
    "mesh": ("mesh", "write a mesh of the computational domain"),
    "postbuckle": ("postbuckle", "FE continuation in g past the threshold"),
    "inertia": ("inertia", "negative Hessian directions vs g (spurious-mode check)"),
    "check-threshold": ("check_threshold", "FE (SLEPc) vs Stroh threshold"),
    "koiter": ("koiter", "Koiter (weakly nonlinear) analysis at the FE critical point"),
    "relax": ("relax", "the state the organoid settles in at a fixed g (energy descent)"),
    "distinct": ("distinct", "the distinct equilibria at a fixed g (deflated Newton)"),
    "map": ("map", "g_cr, m_cr and the regime on an alpha_R x alpha_gamma grid"),
    "infer": ("infer", "alpha_gamma (gamma, mu) ranges where a fold count is critical"),
}


class _Parser(argparse.ArgumentParser):
    """argparse that raises instead of printing usage + exiting, so errors are one line."""

    def error(self, message):
        raise UsageError(message)

    def _check_value(self, action, value):
        # "--perturb: perturbation must be one of stroh, eigenvector, got 'x'" (the option,
        # and the noun of the quantity when the command sets action.noun)
        if action.choices is not None and value not in action.choices:
            opt = "/".join(action.option_strings) or action.dest
            noun = getattr(action, "noun", None)
            choices = ", ".join(map(str, action.choices))
            what = f"{opt}: {noun}" if noun else opt
            raise argparse.ArgumentError(None, f"{what} must be one of {choices}, got "
                                               f"{value!r}")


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
        try:
            print(message, file=sys.stderr, flush=True)
        except (OSError, ValueError):  # stderr closed too: nothing more to say
            pass


def _silence_stdout() -> None:
    """After EPIPE: point stdout at /dev/null so that the interpreter's final flush does not
    fail again (Python docs, "Note on SIGPIPE")."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # not a real file (tests capture it)
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
    finally:
        os.close(devnull)


@contextlib.contextmanager
def _numerical_warnings():
    """Numerical RuntimeWarnings (numpy overflow/invalid value, by the hundred near the ends
    of the parameter range) as one summary line on stderr instead of one line each."""
    seen = []
    previous = warnings.showwarning

    def count(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, RuntimeWarning):
            seen.append(f"{os.path.basename(filename)}:{lineno}: {message}")
        else:
            previous(message, category, filename, lineno, file, line)

    with warnings.catch_warnings():
        warnings.simplefilter("always", RuntimeWarning)
        warnings.showwarning = count
        try:
            yield
        finally:
            warnings.showwarning = previous
            if seen:
                _error(f"organoid: warning: {len(seen)} numerical warning(s), e.g. {seen[0]} "
                       f"(results near the ends of the parameter range may be inaccurate)")


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        selected = next((a for a in argv if a in COMMANDS), None)
        parser = build_parser(selected)
        # after the command's imports (importing gmsh resets SIGINT to the default action)
        with handle_signals(), _numerical_warnings():
            args = parser.parse_args(argv)
            if args.command is None:
                raise UsageError("a command is required: one of " + ", ".join(COMMANDS)
                                 + " (organoid --help lists them)")
            quiet_jit_logs()
            if getattr(args, "_missing", None):
                _error(f"organoid: {args._missing}")
                return EXIT_FAILED
            status = int(args._run(args))
            sys.stdout.flush()  # a closed pipe shows here, not at interpreter exit
            return status
    except (UsageError, ParameterError) as e:
        _error(f"organoid: error: {e}")
        return EXIT_USAGE
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except KeyboardInterrupt as e:  # Ctrl-C, or SIGTERM (organoid.signals.Terminated)
        _error(f"organoid: interrupted ({signal_name(e)})")
        return exit_status(e)
    except OSError as e:  # a full disk, a vanished directory: every complete row is kept
        _error(f"organoid: {describe_os_error(e)}")
        return EXIT_FAILED
    finally:
        release_locks()


def entry_point() -> int:
    return main()
