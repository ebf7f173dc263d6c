"""A small progress bar on stderr for long loops (sweeps, continuation).

    with Progress(len(points), "sweep") as bar:
        for p in points:
            ...
            bar.update(g_cr=th.g_cr)

It draws only on MPI rank 0 and only when the stream is a terminal (so logs and CI output
stay clean), unless forced with ``force=True`` or ``ORGANOID_PROGRESS=1`` (``=0`` silences
it everywhere).  The rank is read from the launcher's environment so that importing this
module never initialises MPI.
"""
from __future__ import annotations

import os
import sys
import time

# Rank variables set by Open MPI, MPICH/Hydra, PMIx and MVAPICH launchers.
_RANK_VARS = ("OMPI_COMM_WORLD_RANK", "PMIX_RANK", "PMI_RANK", "MV2_COMM_WORLD_RANK")


def quiet_jit_logs() -> None:
    """FFCx/distutils log every JIT compilation at INFO level (on the root logger too):
    keep the terminal for the package's own output."""
    import logging
    for name in ("", "ffcx", "UFL"):
        logging.getLogger(name).setLevel(logging.WARNING)


def started_by_launcher() -> bool:
    """True under mpirun/mpiexec (any of the launchers above)."""
    return any(var in os.environ for var in _RANK_VARS)


def launcher_rank() -> int:
    """MPI rank from the launcher's environment (0 when not started under mpirun)."""
    for var in _RANK_VARS:
        value = os.environ.get(var)
        if value is not None:
            try:
                return int(value)
            except ValueError:
                pass
    return 0


def _fmt_time(seconds: float) -> str:
    if not seconds < 360000:  # also catches inf/nan
        return "--:--"
    s = int(round(seconds))
    h, rem = divmod(s, 3600)
    mnt, sec = divmod(rem, 60)
    return f"{h}:{mnt:02d}:{sec:02d}" if h else f"{mnt:02d}:{sec:02d}"


def _fmt_value(v) -> str:
    return f"{v:.5g}" if isinstance(v, float) else str(v)


class Progress:
    """Progress bar: ``Progress(total, label)``; ``update(n=1, **postfix)``; ``close()``.

    force: True/False to override the terminal test (None: ORGANOID_PROGRESS, else isatty).
    rank: MPI rank (default: from the launcher environment); nothing is drawn unless 0.
    min_interval: seconds between redraws (the final state is always drawn).
    """

    def __init__(self, total: int, label: str = "", *, stream=None, force: bool | None = None,
                 rank: int | None = None, width: int = 28, min_interval: float = 0.2):
        self.total = max(0, int(total))
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.width = width
        self.min_interval = min_interval
        self.count = 0
        self.postfix: dict = {}
        self._start = time.monotonic()
        self._last_draw = -1e300
        self._closed = False
        self._line_len = 0
        rank = launcher_rank() if rank is None else rank
        if force is None:
            env = os.environ.get("ORGANOID_PROGRESS", "").strip()
            if env in ("0", "1"):
                force = env == "1"
        if force is None:
            isatty = getattr(self.stream, "isatty", None)
            force = bool(isatty and isatty())
        self.enabled = bool(force) and rank == 0

    def __enter__(self):
        self._draw(final=False, now=True)
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def update(self, n: int = 1, **postfix) -> None:
        self.count += n
        if postfix:
            self.postfix.update(postfix)
        self._draw(final=False)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self.enabled:
            self._draw(final=True)
            self.stream.write("\n")
            self.stream.flush()

    def line(self) -> str:
        """The text of the bar in its current state."""
        elapsed = time.monotonic() - self._start
        frac = min(1.0, self.count / self.total) if self.total else 1.0
        filled = int(round(frac * self.width))
        bar = "#" * filled + "." * (self.width - filled)
        eta = elapsed / self.count * (self.total - self.count) if self.count else float("inf")
        text = (f"{self.label + ' ' if self.label else ''}[{bar}] {self.count}/{self.total} "
                f"{100 * frac:3.0f}% {_fmt_time(elapsed)}<{_fmt_time(eta)}")
        if self.postfix:
            text += " " + " ".join(f"{k}={_fmt_value(v)}" for k, v in self.postfix.items())
        return text

    def _draw(self, final: bool, now: bool = False) -> None:
        if not self.enabled:
            return
        t = time.monotonic()
        if not (final or now or self.count >= self.total
                or t - self._last_draw >= self.min_interval):
            return
        self._last_draw = t
        text = self.line()
        # pad with blanks so a shorter line fully overwrites the previous one
        pad = max(0, self._line_len - len(text))
        self._line_len = len(text)
        self.stream.write("\r" + text + " " * pad)
        self.stream.flush()


class StatusLine:
    """The state of a long run on one line: ``update(g=..., delta_r=...)`` rewrites it in
    place on a terminal (carriage return, padded over the previous text), or prints it as
    a plain line when the stream is no terminal (a log file, a pipe: one line per update);
    ``message(text)`` prints a line of its own above it (an event, a warning) and redraws;
    ``close()`` ends the line.  Drawn on MPI rank 0 only (nothing elsewhere); force: True
    or False for a terminal or not (None: isatty); ORGANOID_PROGRESS=0 leaves the
    messages only, =1 draws as on a terminal."""

    def __init__(self, label: str = "", *, stream=None, force: bool | None = None,
                 rank: int | None = None, min_interval: float = 0.2):
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.min_interval = min_interval
        self.fields: dict = {}
        self._start = time.monotonic()
        self._last_draw = -1e300
        self._line_len = 0
        self._pending = False
        rank = launcher_rank() if rank is None else rank
        self.enabled = rank == 0
        env = os.environ.get("ORGANOID_PROGRESS", "").strip()
        self.quiet = force is None and env == "0"
        if force is None and env == "1":
            force = True
        if force is None:
            isatty = getattr(self.stream, "isatty", None)
            force = bool(isatty and isatty())
        self.terminal = bool(force)

    def line(self) -> str:
        """The text of the line: the label, the fields (key=value) and the elapsed time."""
        parts = [self.label] if self.label else []
        parts += [f"{k}={_fmt_value(v)}" for k, v in self.fields.items()
                  if v is not None and v != ""]
        parts.append(_fmt_time(time.monotonic() - self._start))
        return "  ".join(parts)

    def update(self, **fields) -> None:
        """Set fields (None or "" hides one) and show the line."""
        self.fields.update(fields)
        if not self.enabled or self.quiet:
            return
        if not self.terminal:
            self._write(self.line() + "\n")
            return
        t = time.monotonic()
        if t - self._last_draw < self.min_interval:
            self._pending = True
            return
        self._draw(t)

    def message(self, text: str) -> None:
        """A line of its own (on a terminal above the status line, which is redrawn)."""
        if not self.enabled:
            return
        if self.terminal and self._line_len:
            self._write("\r" + " " * self._line_len + "\r" + text + "\n")
            self._line_len = 0
            self._draw(time.monotonic())
        else:
            self._write(text + "\n")

    def close(self) -> None:
        if self.enabled and self.terminal and (self._line_len or self._pending):
            self._draw(time.monotonic())
            self._write("\n")
            self._line_len = 0
        self.enabled = False

    def _draw(self, t: float) -> None:
        self._last_draw, self._pending = t, False
        text = self.line()
        pad = max(0, self._line_len - len(text))
        self._line_len = len(text)
        self._write("\r" + text + " " * pad)

    def _write(self, text: str) -> None:
        self.stream.write(text)
        self.stream.flush()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
