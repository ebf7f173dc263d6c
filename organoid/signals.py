"""Ctrl-C and SIGTERM as exceptions, so that a run closes its files and says so.

Python turns SIGINT into KeyboardInterrupt; SIGTERM kills the process outright.  Within
``handle_signals()`` (organoid.cli.main runs every command in it) SIGTERM raises
`Terminated`, a KeyboardInterrupt, so that the same ``except KeyboardInterrupt`` /
``finally`` clean-up runs for both (the post-buckling driver finishes its files and
records status "interrupted"), and SIGINT is Python's own handler again (importing gmsh
resets it to the default action, which kills the process without clean-up).  The previous
handlers are restored on exit.

SIGPIPE is set back to Python's start-up choice (ignored) within the block too: PETSc's
initialisation installs a handler that prints a banner and exits 59 when a reader of stdout
goes away (``organoid inertia ... | head -1``); ignored, the closed pipe shows as
BrokenPipeError, which organoid.cli turns into a quiet exit.

`exit_status(exc)` is the conventional status of a process ended by the signal (128 + n),
`signal_name(exc)` its name for the one-line message.
"""
from __future__ import annotations

import contextlib
import signal
import threading


class Terminated(KeyboardInterrupt):
    """Raised by the SIGTERM handler of handle_signals()."""

    def __init__(self, signum: int = signal.SIGTERM):
        super().__init__(signum)
        self.signum = int(signum)


def _raise_terminated(signum, frame):
    raise Terminated(signum)


def signal_number(exc: BaseException) -> int:
    """The signal behind a KeyboardInterrupt: SIGTERM for Terminated, else SIGINT."""
    return getattr(exc, "signum", int(signal.SIGINT))


def signal_name(exc: BaseException) -> str:
    return signal.Signals(signal_number(exc)).name


def exit_status(exc: BaseException) -> int:
    """128 + the signal number (130 for SIGINT, 143 for SIGTERM)."""
    return 128 + signal_number(exc)


def restore_sigint() -> None:
    """Make SIGINT raise KeyboardInterrupt again if something (gmsh) reset it to the
    default action.  A no-op outside the main thread or if a Python handler is set."""
    if threading.current_thread() is not threading.main_thread():
        return
    if not callable(signal.getsignal(signal.SIGINT)):
        signal.signal(signal.SIGINT, signal.default_int_handler)


@contextlib.contextmanager
def handle_signals():
    """SIGINT -> KeyboardInterrupt, SIGTERM -> Terminated for the block (main thread only;
    elsewhere a no-op); the previous handlers are restored afterwards."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    managed = (signal.SIGINT, signal.SIGTERM) + ((signal.SIGPIPE,)
                                                 if hasattr(signal, "SIGPIPE") else ())
    previous = {s: signal.getsignal(s) for s in managed}
    signal.signal(signal.SIGTERM, _raise_terminated)
    if hasattr(signal, "SIGPIPE"):
        signal.signal(signal.SIGPIPE, signal.SIG_IGN)
    restore_sigint()
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h if h is not None else signal.SIG_DFL)


__all__ = ["Terminated", "handle_signals", "restore_sigint", "exit_status", "signal_name",
           "signal_number"]
