"""Natural-parameter continuation in the growth ratio g (Section 5.1).

From g = 1 (w = 0) g is increased step by step; each step solves dPi/dw = 0 by Newton from
a secant prediction of the last two converged states.  The step

  * grows (x `grow`) after a quick convergence (<= `fast_iterations` Newton iterations),
  * is halved after a failure, with the last converged state restored,
  * is limited near the Stroh threshold g_cr: at most `near_fraction` of the distance to
    g_cr, and at most `dg_near` within `near_window` of g_cr (the amplitude grows like
    sqrt(g - g_cr) past the bifurcation, so the path bends sharply there),

lands exactly on every requested g (`landings`) and on g_max, and stops at g_max or when the
step falls below dg_min = 1e-6 (the paper's criterion).  Nothing here knows about the
organoid: the caller passes the solver, the unknown w and a function setting g.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

from petsc4py import PETSc

from . import compat
from .solver import ConvergenceError

_INSERT = PETSc.InsertMode.INSERT
_FORWARD = PETSc.ScatterMode.FORWARD

COMPLETED, FAILED = "completed", "failed"


@dataclass(frozen=True)
class ContinuationOptions:
    dg_initial: float = 0.05
    dg_max: float = 0.1
    dg_min: float = 1e-6           # stop criterion (Section 5.1)
    grow: float = 1.5
    fast_iterations: int = 4
    near_fraction: float = 0.25
    near_window: float = 0.02
    dg_near: float = 2e-3
    predictor: bool = True          # secant extrapolation of the initial guess

    def __post_init__(self):
        if not 0 < self.dg_min <= self.dg_initial <= self.dg_max:
            raise ValueError("need 0 < dg_min <= dg_initial <= dg_max")


@dataclass(frozen=True)
class Step:
    g: float
    iterations: int
    wall_time: float   # seconds spent on this step, failed attempts included
    dg: float          # the increment that reached g
    attempts: int      # Newton solves tried for this step (1 = no failure)


@dataclass
class ContinuationResult:
    status: str                     # COMPLETED or FAILED
    steps: list = field(default_factory=list)
    g_reached: float = 1.0          # last converged g
    failed_g: float | None = None   # the g Newton could not reach (last attempt)
    reason: str | None = None       # PETSc converged reason of the last failure
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.status == COMPLETED


def _cap(g, dg, g_cr, opt: ContinuationOptions):
    """Step limit near the threshold."""
    if g_cr is None:
        return dg
    dist = abs(g_cr - g)
    if dist <= opt.near_window:
        return min(dg, opt.dg_near)
    return min(dg, max(opt.near_fraction * dist, opt.dg_near))


def continuation(solver, set_g, g_max: float, *, g_start: float = 1.0, g_cr=None,
                 landings=(), options: ContinuationOptions = ContinuationOptions(),
                 callback=None, log=None) -> ContinuationResult:
    """Continue the equilibrium of `solver` (organoid.fem.solver.EquilibriumSolver, whose
    w holds the converged state at g_start) up to g_max.

    set_g(g): sets the continuation parameter in the forms.  callback(step) is called after
    every converged step (with w converged at step.g).  log(msg): optional, rank 0 logging.
    Returns a ContinuationResult; never raises on non-convergence.
    """
    opt = options
    w = solver.w
    targets = sorted({float(x) for x in landings if g_start < x < g_max} | {float(g_max)})
    g = float(g_start)
    dg = opt.dg_initial
    prev = None  # (g, vector) of the converged state before the current one
    result = ContinuationResult(status=COMPLETED, g_reached=g)
    vec = compat.vector(compat)(w)
    current = vec.copy()
    guess = vec.copy()
    try:
        while g < g_max - 1e-14:
            t0 = time.perf_counter()
            attempts = 0
            while True:
                nxt = next(t for t in targets if t > g + 1e-14)
                step = _cap(g, dg, g_cr, opt)
                g_new = min(g + step, nxt)
                if nxt - g_new < 1e-3 * step:  # do not leave a sliver before a landing
                    g_new = nxt
                h = g_new - g
                # secant predictor w(g_new) ~ w_k + h/(g_k - g_{k-1}) (w_k - w_{k-1})
                current.copy(guess)
                if opt.predictor and prev is not None:
                    guess.axpy(h / (g - prev[0]), current)
                    guess.axpy(-h / (g - prev[0]), prev[1])
                guess.copy(vec)
                vec.ghostUpdate(addv=_INSERT, mode=_FORWARD)
                set_g(g_new)
                attempts += 1
                try:
                    its = solver.solve()
                    break
                except ConvergenceError as e:
                    current.copy(vec)  # solver restored the guess; we want w_k
                    vec.ghostUpdate(addv=_INSERT, mode=_FORWARD)
                    set_g(g)
                    result.failed_g, result.reason = g_new, e.reason
                    if log:
                        log(f"Newton failed at g = {g_new:.8g} ({e.reason}, {e.iterations} it, "
                            f"residual {e.residual:.2e}); halving dg = {h:.3g}")
                    dg = h / 2
                    if dg < opt.dg_min:
                        result.status = FAILED
                        result.message = (f"Newton failed at g = {g_new:.8g} ({e.reason}); "
                                          f"step below {opt.dg_min:g}, last converged "
                                          f"g = {g:.8g}")
                        return result
            if prev is None:
                prev = (g, current.copy())
            else:
                current.copy(prev[1])
                prev = (g, prev[1])
            vec.copy(current)
            g = g_new
            result.g_reached = g
            result.failed_g = result.reason = None
            st = Step(g=g, iterations=its, wall_time=time.perf_counter() - t0, dg=h,
                      attempts=attempts)
            result.steps.append(st)
            if callback:
                callback(st)
            # grow only after an undisturbed quick step; otherwise keep the step
            if its <= opt.fast_iterations and attempts == 1:
                dg = min(opt.dg_max, max(dg, h) * opt.grow)
        return result
    finally:
        current.destroy()
        guess.destroy()
        if prev is not None:
            prev[1].destroy()
