"""Continuation of the equilibria R(w, lam) = dPi/dw = 0 of an energy in its parameter lam:
one call, `continuation(problem, method, ...) -> Branch`, for both methods.

* `Natural` (Section 5.1 of the paper, lam = g): from the state in problem.w lam is
  increased step by step; each step solves R = 0 by Newton from a secant prediction of the
  last two converged states.  The step grows (x `grow`) after a quick convergence (<=
  `fast_iterations` Newton iterations), is halved after a failure with the last converged
  state restored, and is limited near a given critical value lam_near (at most
  `near_fraction` of the distance to it, at most `dg_near` within `near_window`: the
  amplitude grows like sqrt(lam - lam_c) past a bifurcation, so the path bends sharply
  there).  It lands exactly on every requested value (`landings`) and on lam_max, and
  stops at lam_max or when the step falls below dg_min = 1e-6 (the paper's criterion): it
  cannot pass a fold.  A step's Newton gets at most `step_max_it` iterations (fewer than a
  plain solve's): from the secant predictor a step converges in a few, and one that needs
  many is better halved, as the fold is approached by ever shorter failing steps.
* `PseudoArclength` (organoid.numerics.arclength): Keller's method through folds, with
  events (special points) located in s, from the current state along a tangent, or off a
  critical state onto the bifurcating branch (`switch`).

The problem is a `ParameterProblem`: the energy, the state, the parameter (a Constant and
its ufl.variable) and the Dirichlet conditions; each method builds its own solvers from it
and destroys them.  monitors(point) run after every converged point, stop(point) -> True
ends the run (status "stopped").  Nothing here knows which energy it handles.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace

from petsc4py import PETSc

from ..fem import compat
from .arclength import (ArclengthOptions, ArclengthProblem, BorderedNewtonOptions,
                        pseudo_arclength, switch_branch)
from .branch import COMPLETED, FAILED, STOPPED, Branch, Point
from .newton import ConvergenceError, EquilibriumSolver, NewtonOptions
from .petsctools import PREFIXES


@dataclass(frozen=True)
class ParameterProblem:
    """R(w, lam) = dPi/dw = 0: energy Pi written with lam_var = ufl.variable(lam), w the
    fem.Function holding the state, lam the fem.Constant, Dirichlet conditions independent
    of lam, the user's prefixed PETSc options for every solver built from it, and the extra
    energy terms that are not UFL (organoid.numerics.terms; independent of lam), added by
    every solver built from it."""
    energy: object
    w: object
    lam: object
    lam_var: object
    bcs: tuple = ()
    petsc_options: dict | None = None
    terms: tuple = ()

    @property
    def lam_value(self) -> float:
        return float(self.lam.value)

    def set_lam(self, value: float):
        self.lam.value = float(value)


_INSERT = PETSc.InsertMode.INSERT
_FORWARD = PETSc.ScatterMode.FORWARD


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
    step_max_it: int = 12           # Newton iterations per step, at most (module docstring)

    def __post_init__(self):
        if not 0 < self.dg_min <= self.dg_initial <= self.dg_max:
            raise ValueError("need 0 < dg_min <= dg_initial <= dg_max")
        if self.step_max_it < 1:
            raise ValueError("need step_max_it >= 1")


def _cap(g, dg, g_cr, opt: ContinuationOptions):
    """Step limit near the threshold."""
    if g_cr is None:
        return dg
    dist = abs(g_cr - g)
    if dist <= opt.near_window:
        return min(dg, opt.dg_near)
    return min(dg, max(opt.near_fraction * dist, opt.dg_near))


def natural(solver, set_g, g_max: float, *, g_start: float = 1.0, g_cr=None,
            landings=(), options: ContinuationOptions = ContinuationOptions(),
            monitors=(), stop=None, log=None) -> Branch:
    """Natural continuation of the equilibrium of `solver`
    (organoid.numerics.newton.EquilibriumSolver, whose w holds the converged state at
    g_start) up to g_max; set_g(g) sets the parameter in the forms.  The start is point 0;
    monitors(point) run after every converged step (with w converged at point.lam), then
    stop(point).  log(msg): optional, rank 0 logging.  Never raises on non-convergence."""
    opt = options
    w = solver.w
    targets = sorted({float(x) for x in landings if g_start < x < g_max} | {float(g_max)})
    g = float(g_start)
    dg = opt.dg_initial
    prev = None  # (g, vector) of the converged state before the current one
    result = Branch(method="natural", points=[Point(0, g)])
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
                    result.failed_lam, result.reason = g_new, e.reason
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
            result.failed_lam = result.reason = None
            pt = Point(len(result.points), g, its, step=h, attempts=attempts,
                       wall_time=time.perf_counter() - t0)
            result.points.append(pt)
            for m in monitors:
                m(pt)
            if stop is not None and stop(pt):
                result.status = STOPPED
                return result
            # grow only after an undisturbed quick step; otherwise keep the step
            if its <= opt.fast_iterations and attempts == 1:
                dg = min(opt.dg_max, max(dg, h) * opt.grow)
        return result
    finally:
        current.destroy()
        guess.destroy()
        if prev is not None:
            prev[1].destroy()


@dataclass(frozen=True)
class Natural:
    """Natural-parameter continuation up to lam_max (cannot pass a fold)."""
    lam_max: float
    options: ContinuationOptions = ContinuationOptions()
    landings: tuple = ()
    lam_near: float | None = None      # a critical value near which steps are limited
    newton: NewtonOptions = NewtonOptions()
    prefix: str = PREFIXES["newton"]


@dataclass(frozen=True)
class PseudoArclength:
    """Pseudo-arclength continuation.  Start on the current branch, polished at fixed lam
    first if `polish`, along `tangent` = (t_w, t_lam) or growing lam (direction); or, with
    switch = (phi, eps), off the critical state in w onto the branch bifurcating along phi
    (organoid.numerics.arclength.switch_branch).  events: {name: f} or [(name, f)], f(State)
    -> float, located in s; on_event(Event, State) at each located event.  phase: a Vec
    ell, the phase condition ell.w = ell.w0 at the start w0 (organoid.numerics.arclength,
    "Phase condition"; not with a switch)."""
    options: ArclengthOptions = ArclengthOptions()
    newton: BorderedNewtonOptions = BorderedNewtonOptions()
    lam_weight: float = 1.0
    direction: int = +1
    tangent: tuple | None = None
    polish: bool = True
    switch: tuple | None = None
    prefix: str = PREFIXES["arclength"]
    phase: object | None = None

    def __post_init__(self):
        if self.phase is not None and self.switch is not None:
            raise ValueError("a phase condition holds the start's phase: not with a switch "
                             "off a critical state")


def continuation(problem: ParameterProblem, method, *, events=None, monitors=(), stop=None,
                 on_event=None, log=None, start=None) -> Branch:
    """Follow the equilibria of `problem` from the state in problem.w with `method`
    (Natural or PseudoArclength).  monitors: callables on every converged point (Natural:
    Point; PseudoArclength: organoid.numerics.arclength.State, the start included); start:
    a callable on the solver problem before the first step (PseudoArclength: e.g. to record
    the critical state a switch leaves).  Never raises on non-convergence of a step: the
    Branch says how it ended and the last converged state is in problem.w."""
    if isinstance(method, Natural):
        newton = replace(method.newton,
                         max_it=min(method.newton.max_it, method.options.step_max_it))
        solver = EquilibriumSolver(problem.energy, problem.w, problem.bcs, newton,
                                   prefix=method.prefix, petsc_options=problem.petsc_options,
                                   terms=problem.terms)
        try:
            branch = natural(solver, problem.set_lam, method.lam_max,
                             g_start=problem.lam_value, g_cr=method.lam_near,
                             landings=method.landings, options=method.options,
                             monitors=monitors, stop=stop, log=log)
        finally:
            t = solver.timings
            solver.destroy()
        branch.data["timings"] = {"newton_iterations": t.iterations, "solves": t.solves,
                                  "residual_assembly": t.residual,
                                  "jacobian_assembly": t.jacobian,
                                  "linear_solve": t.linear_solve, "newton_total": t.total}
        return branch
    if isinstance(method, PseudoArclength):
        ap = ArclengthProblem(problem.energy, problem.w, problem.lam, problem.lam_var,
                              problem.bcs, lam_weight=method.lam_weight, newton=method.newton,
                              prefix=method.prefix, petsc_options=problem.petsc_options,
                              terms=problem.terms, phase=method.phase)
        kwargs = dict(events=events, monitors=monitors, stop=stop, on_event=on_event, log=log)
        try:
            if start is not None:
                start(ap)
            if method.switch is None:
                return pseudo_arclength(ap, method.options, direction=method.direction,
                                        tangent=method.tangent, polish=method.polish,
                                        **kwargs)
            phi, eps = method.switch
            return switch_branch(ap, phi, eps, options=method.options, **kwargs)
        finally:
            ap.destroy()
    raise TypeError(f"unknown continuation method {method!r}")


__all__ = ["ParameterProblem", "Natural", "PseudoArclength", "ContinuationOptions",
           "continuation", "natural", "COMPLETED", "FAILED"]
