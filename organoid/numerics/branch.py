"""The one branch type of the continuation methods: the converged points, the located events
(special points), and how the run ended.

Natural and pseudo-arclength continuation (organoid.numerics.continuation.continuation)
both return a `Branch`; so do branch switching and amplitude control
(organoid.numerics.arclength).  A driver that attaches data to the points (observables,
stability) puts it in `Point.data`; `Branch.column(name)` reads a point attribute or a data
key along the branch.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

COMPLETED, FAILED, STOPPED = "completed", "failed", "stopped"
MAX_STEPS, LAM_BOUND, S_MAX = "max_steps", "lam_bound", "s_max"


@dataclass
class Point:
    """A converged point of a branch.  s and dlam_ds are NaN on a natural branch (no
    arclength); step is the increment that reached the point (in s, or in lam)."""
    index: int
    lam: float
    iterations: int = 0
    s: float = math.nan
    dlam_ds: float = math.nan
    step: float = 0.0
    attempts: int = 1          # corrector / Newton runs for this step (1 = no failure)
    wall_time: float = 0.0     # seconds spent on this step, failed attempts included
    data: dict = field(default_factory=dict, repr=False)

    @property
    def ds(self) -> float:
        return self.step


@dataclass
class Event:
    """A located sign change of an event function between points index-1 and index."""
    type: str
    s: float
    lam: float
    value: float          # the event function at the located point (~0)
    index: int            # the point after the event
    direction: int        # +1: function increased through 0, -1: decreased
    located: bool         # False: location stopped early (bracket kept in s_bracket)
    iterations: int = 0
    s_bracket: tuple = ()
    dlam_ds: float = math.nan
    w: object = field(default=None, repr=False)     # PETSc Vec: the state at the event
    t_w: object = field(default=None, repr=False)   # PETSc Vec: the tangent there


@dataclass
class Branch:
    """What one continuation call computed.

    method: "natural" | "arclength" | "switch" | "amplitude"; status: completed, failed,
    stopped, max_steps, lam_bound, s_max (or a driver's own, e.g. "contact"); reason: the
    PETSc reason of the last failure; failed_lam: the lam that could not be reached (a
    failed natural run); data: what a method or driver adds (timings, classified events,
    a restart state)."""
    method: str
    status: str = COMPLETED
    points: list = field(default_factory=list)
    events: list = field(default_factory=list)
    reason: str | None = None
    message: str = ""
    failed_lam: float | None = None
    data: dict = field(default_factory=dict, repr=False)

    @property
    def ok(self) -> bool:
        return self.status != FAILED

    @property
    def lam_reached(self) -> float:
        return self.points[-1].lam if self.points else math.nan

    @property
    def lam(self) -> np.ndarray:
        return np.array([p.lam for p in self.points])

    @property
    def s(self) -> np.ndarray:
        return np.array([p.s for p in self.points])

    def column(self, name: str) -> np.ndarray:
        """A point attribute or a data entry along the branch."""
        return np.array([p.data[name] if name in p.data else getattr(p, name)
                         for p in self.points])

    def events_of(self, type_: str) -> list:
        return [e for e in self.events if e.type == type_]

    @property
    def folds(self) -> list:
        return self.events_of("fold")


__all__ = ["Branch", "Point", "Event", "COMPLETED", "FAILED", "STOPPED", "MAX_STEPS",
           "LAM_BOUND", "S_MAX"]
