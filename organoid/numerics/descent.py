"""Descent to a stable state at a fixed parameter: where an equilibrium has lost its
stability, the state the system settles in (the state "after the snap").

Proximal-point minimisation.  From an accepted state w_k each step solves, by Newton, the
stationary point of

    Pi(w) + eta / 2 d(w, w_k)                 (d: the caller's metric, e.g. int |u - u_k|^2)

subject to the energy's own constraints (multiplier unknowns in w).  For eta larger than
minus the lowest eigenvalue of the constrained Hessian (in the metric d) the proximal
functional is convex on the constraint set, its stationary point is its minimiser, and

    Pi(w_{k+1}) <= Pi(w_{k+1}) + eta / 2 d(w_{k+1}, w_k) <= Pi(w_k):

the energy never increases (from a start on the constraints: descend's `feasible`; Pi
includes the problem's extra terms, organoid.numerics.terms, whose safe step fraction also
cuts every Newton update: no step passes through a contact;
at converged states the multiplier term vanishes, so Pi is the
physical energy there).  A step whose energy rises (eta too small for the curvature met) or
whose Newton fails is retried with eta x grow; an accepted quick step lets eta shrink, so
that the steps become Newton steps on Pi near a minimum.  After a rejection, while the
states stay unstable, eta shrinks back only gradually: its floor, the eta that the
rejection made necessary, halves at each quick step (the proximal functional is convex only
for eta above minus the lowest eigenvalue, and a step cut by a contact needs a larger eta
for a while, so shrinking at once to the eta that failed brings the rejection back, each at
the cost of a failed Newton); the floor goes once a state is stable or a push sets eta.
A proximal step's Newton gets at most NEWTON_MAX_IT (12) iterations: on a convex proximal
functional it converges in a few; one that needs many more wanders (its updates cut by a
contact's safe step fraction as the contact engages), and whether and where it ends is
sensitive to round-off (the rank count, say): near the limit, two runs of one descent can
part and land on neighbouring states.  Such a step is rejected like any failed Newton and
retried with a larger eta: shorter steps, of quicker Newtons.  (A limit moves that edge;
it cannot remove it.)
An equilibrium that is a saddle (R = 0: the proximal step would be 0) is first pushed
along an eigenvector of a negative eigenvalue by `push` (in the caller's `scale` of that
vector), on the side chosen by `side`.
The pushed state is only the anchor of the next proximal step: it leaves the constraint set
at second order, where the multiplier term does not vanish and the functional is no energy
(it can lie below the saddle's energy while every constrained state near it lies above).
The push is halved until the constrained state that step lands on is below the saddle.
Its proximal step is taken with eta at least PUSH_ETA times minus the push's eigenvalue
(measured in the Stability's mass matrix, which the caller's metric is expected to share:
the metric's Hessian is eta times it), so that the proximal functional is convex along
the push and its Newton cannot fall back onto the saddle.  Where the caller's metric is
not that mass matrix (or the push's eigenvalue not the lowest), that eta can leave the
proximal functional non-convex and every halving's Newton fail: then the halvings are
tried again with eta grown by `grow`, up to PUSH_ETA_GROWTHS times.
A caller may start the descent with a push along a direction of its own (`push`), judged
the same way on both sides: e.g. off a fold, a stable state beyond which the branch turns
back.

The run ends (status "completed") once the Hessian of Pi at an accepted state has no
negative direction and Newton on Pi alone, from there, converges to a stable equilibrium
without raising the energy and within `polish_tol` (relative, in the metric) of it;
otherwise the proximal steps go on.  It fails (status
"failed") after `max_steps` accepted steps or when eta exceeds eta_max.  Nothing here knows
which energy it handles.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass


from ..fem import compat
from .branch import FAILED, MAX_STEPS, STOPPED, Branch, Point
from .newton import ConvergenceError, EquilibriumSolver, NewtonOptions
from .petsctools import PREFIXES
from .stability import EigenSolveError
from .terms import as_terms

PETSc = compat.PETSc

# a push whose proximal step does not land below the saddle's energy is halved this many
# times before the descent gives up
PUSH_HALVINGS = 6
# eta of a push's proximal step: at least this times minus the push's eigenvalue
PUSH_ETA = 2.0
# a push none of whose halvings lands is tried again with eta grown, this many times
PUSH_ETA_GROWTHS = 3
# after a rejection, the floor of eta is multiplied by this at each quick step
FLOOR_DECAY = 0.5
# Newton iterations of a proximal step, at most (module docstring)
NEWTON_MAX_IT = 12


@dataclass(frozen=True)
class DescentOptions:
    eta: float = 1.0          # initial proximal weight
    eta_min: float = 1e-8
    eta_max: float = 1e10
    grow: float = 4.0         # after a rejected step
    shrink: float = 0.25      # after a quick accepted one
    fast_iterations: int = 6
    max_steps: int = 300
    polish_tol: float = 1e-2  # largest relative move of the final Newton on Pi
    energy_tol: float = 1e-12  # relative increase of Pi tolerated (round-off)
    push: float = 1e-2        # push off a saddle along the negative eigenvector
    side: int = +1
    max_pushes: int = 10
    # a proximal step's Newton, at most NEWTON_MAX_IT iterations (module docstring)
    newton: NewtonOptions = NewtonOptions(max_it=NEWTON_MAX_IT)

    def __post_init__(self):
        if not 0 < self.eta_min <= self.eta <= self.eta_max:
            raise ValueError("need 0 < eta_min <= eta <= eta_max")
        if not (self.grow > 1 and 0 < self.shrink < 1):
            raise ValueError("need grow > 1 and 0 < shrink < 1")


def descend(problem, metric, stability, options: DescentOptions = DescentOptions(), *,
            scale=None, push=None, feasible=True, monitors=(), stop=None, log=None) -> Branch:
    """Descend from the state in problem.w (organoid.numerics.continuation.ParameterProblem,
    its parameter fixed) to a stable equilibrium.

    metric(w, w_k) -> UFL scalar form of the distance between the Function w and the
    Function w_k (same space); stability: an organoid.numerics.stability.Stability of
    problem.energy at problem.w (its inertia says stable or not, its eigenvectors give the
    push direction); scale(x) -> the signed size of a Vec x that `push` refers to
    (default: its entry of largest magnitude, with its sign: side +1 pushes that entry
    up).  monitors(point) run after every accepted state with point.data =
    {energy, eta, negative_directions, step}; the start is point 0; stop(point) -> True
    ends the descent there (status "stopped", e.g. where the caller's model stops being
    valid).  push = (phi, amount): the descent starts with a push of the start state by
    +-amount phi (a Vec of w's space), stable or not (e.g. at a fold, where the caller
    knows a lower state lies along phi): each side judged by the constrained state its
    proximal step lands on, as a push off a saddle is, the lower landing taken; status
    "failed" if neither lands below the start.  feasible=False: the start is off the
    energy's constraints (not an equilibrium: a state carried onto another mesh, or moved
    to another parameter value), where the multiplier term does not vanish and its
    functional value is no energy, so that no comparison with it means anything; the first
    proximal step, which lands on the constraints, is taken whatever its energy, and the
    descent is monotone from there.  Returns a Branch (method "descent"); problem.w holds
    its last accepted state."""
    import dolfinx.fem as fem
    opt = options
    w = problem.w
    V = w.function_space
    comm = V.mesh.comm
    w_k = fem.Function(V)
    eta = fem.Constant(V.mesh, PETSc.ScalarType(opt.eta))
    prox = problem.energy + 0.5 * eta * metric(w, w_k)
    terms = as_terms(problem.terms, comm)
    prox_solver = EquilibriumSolver(prox, w, problem.bcs, opt.newton,
                                    prefix=PREFIXES["descent"],
                                    petsc_options=problem.petsc_options, terms=terms)
    plain_solver = EquilibriumSolver(problem.energy, w, problem.bcs, opt.newton,
                                     prefix=PREFIXES["descent"],
                                     petsc_options=problem.petsc_options, terms=terms)
    energy_form = compat.form(problem.energy)
    dist_form = compat.form(metric(w, w_k))
    norm_form = compat.form(metric(w, _zero_like(w_k)))

    def scalar(form):
        return comm.allreduce(fem.assemble_scalar(form), op=compat.MPI.SUM)

    vec, vec_k = compat.vector(w), compat.vector(w_k)

    def total_energy():
        return scalar(energy_form) + terms.energy(vec)

    def safe_move() -> bool:
        """The straight move from the accepted state to w passes through no state where
        an extra term is infinite."""
        if not terms:
            return True
        d = vec.copy()
        d.axpy(-1.0, vec_k)
        t = terms.max_step(vec_k, d)
        d.destroy()
        return t >= 1.0

    def accept():
        vec.copy(vec_k)
        w_k.x.scatter_forward()

    def restore():
        vec_k.copy(vec)
        w.x.scatter_forward()

    branch = Branch(method="descent")
    lam = problem.lam_value
    pushes = 0
    # the smallest eta the accepted unstable states allow (class docstring)
    eta_floor = opt.eta_min
    t0 = time.perf_counter()

    def record(its, step, n, e):
        nonlocal t0
        pt = Point(len(branch.points), lam, its, s=float(len(branch.points)),
                   step=step, wall_time=time.perf_counter() - t0,
                   data={"energy": e, "eta": float(eta.value), "negative_directions": n,
                         "step": step})
        branch.points.append(pt)
        for m in monitors:
            m(pt)
        t0 = time.perf_counter()
        return stop is not None and stop(pt)

    def unstable() -> int:
        return stability.inertia().unstable

    def rises(e_new) -> bool:
        return e_new > e_k + opt.energy_tol * max(1.0, abs(e_k))

    def relative_step() -> float:
        """|w - w_k| / |w_k| in the metric, before the state is accepted."""
        return math.sqrt(max(scalar(dist_form), 0.0) / max(scalar(norm_form), 1e-300))

    def take(its, step, e_new):
        """Accept the state in w (energy e_new) and record it; True if stop() ends here."""
        nonlocal e_k, n
        accept()
        e_k = e_new
        n = unstable()
        return record(its, step, n, e_k)

    def push_step(phi, amount):
        """From the saddle in w: w + amount phi is the anchor of one proximal step, the
        push halved until that step lands below the saddle's energy.  The pushed state
        itself is off the energy's constraints (a push along the tangent of the constraint
        set leaves it at second order), where the multiplier term does not vanish: its
        functional value is no energy.  Only the constrained state the step lands on is
        compared with the saddle, strictly below it (so that the descent cannot settle
        back on the saddle).  Returns (its, step, energy) of that state, left in w with
        the anchor on the saddle, or None (w and the anchor on the saddle)."""
        saddle = vec_k.copy()
        floor = opt.energy_tol * max(1.0, abs(e_k))
        try:
            for _ in range(PUSH_HALVINGS + 1):
                vec.axpy(amount, phi)
                w.x.scatter_forward()
                landed = None
                if safe_move():  # no push passes through a contact
                    accept()
                    try:
                        its = prox_solver.solve()
                    except ConvergenceError:
                        its = None
                    saddle.copy(vec_k)
                    w_k.x.scatter_forward()
                    if its is not None:
                        e_new = total_energy()
                        if e_new < e_k - floor:
                            landed = (its, relative_step(), e_new)
                if landed is not None:
                    return landed
                restore()
                amount /= 2
            return None
        finally:
            saddle.destroy()

    def pushed_start(phi, amount):
        """Both sides of the caller's push (docstring): the lower landing, left in w and
        recorded, or None (w on the start)."""
        best = None
        for sign in (1.0, -1.0):
            landed = push_step(phi, sign * amount)
            if landed is not None and (best is None or landed[2] < best[0][2]):
                if best is not None:
                    best[1].destroy()
                best = (landed, vec.copy(), sign)
            restore()
        if best is None:
            return None
        landed, x, sign = best
        x.copy(vec)
        w.x.scatter_forward()
        x.destroy()
        if log:
            log(f"push by {sign * amount:.3g} along the given direction: energy "
                f"{e_k:.10g} -> {landed[2]:.10g}")
        return landed

    e_k, n = math.nan, -1
    try:
        accept()
        e_k = total_energy()
        n = unstable()
        if record(0, 0.0, n, e_k):
            branch.status = STOPPED
            return branch
        if push is not None:
            landed = pushed_start(*push)
            if landed is None:
                branch.status = FAILED
                branch.message = "no push along the given direction lowers the energy"
                return branch
            if take(*landed):
                branch.status = STOPPED
                return branch
        while True:
            if len(branch.points) > opt.max_steps:
                branch.status = MAX_STEPS
                branch.message = f"no stable state after {opt.max_steps} descent steps"
                return branch
            if n > 0 and _is_stationary(plain_solver):
                # a saddle: no proximal step leaves it; push along a negative eigenvector
                if pushes >= opt.max_pushes:
                    branch.status, branch.message = FAILED, "too many pushes off saddles"
                    return branch
                pushes += 1
                try:
                    lam_push, phi = negative_eigenvector(stability, n)
                except EigenSolveError as e:
                    # the accepted states are kept; the run says why it ends here
                    branch.status, branch.reason = FAILED, e.reason
                    branch.message = (f"no negative eigenvector: {e} ({n} unstable "
                                      "directions by the inertia)")
                    return branch
                if phi is None:
                    # the inertia's negative pivots have no eigenvalue the solver resolves
                    # below 0: a marginal state, where no push has a direction
                    branch.status = FAILED
                    branch.message = (f"no negative eigenvector found ({n} unstable "
                                      f"directions by the inertia, the lowest eigenvalue "
                                      f"found {lam_push:.3e})")
                    return branch
                eta.value = max(float(eta.value), -PUSH_ETA * lam_push)
                eta_floor = opt.eta_min
                try:
                    amount = opt.push * opt.side / (scale(phi) if scale is not None
                                                    else _signed_peak(phi))
                    landed = push_step(phi, amount)
                    for _ in range(PUSH_ETA_GROWTHS):
                        if landed is not None:
                            break
                        eta.value = float(eta.value) * opt.grow
                        landed = push_step(phi, amount)
                finally:
                    phi.destroy()
                if log:
                    log(f"push {pushes} off a saddle with {n} unstable directions "
                        f"(eigenvalue {lam_push:.3e}): " + (
                            f"energy {e_k:.10g} -> {landed[2]:.10g}" if landed else
                            "no push lowers the energy"))
                if landed is None:
                    branch.status = FAILED
                    branch.message = (f"no push along a negative direction lowers the energy "
                                      f"({n} unstable directions by the inertia)")
                    return branch
                if take(*landed):
                    branch.status = STOPPED
                    return branch
                continue
            try:
                its = prox_solver.solve()
            except ConvergenceError as e:
                restore()
                eta.value = float(eta.value) * opt.grow
                eta_floor = float(eta.value)
                if log:
                    log(f"proximal Newton failed ({e.reason}); eta -> {float(eta.value):.3g}")
                if float(eta.value) > opt.eta_max:
                    branch.status, branch.reason = FAILED, e.reason
                    branch.message = f"eta above {opt.eta_max:g} after {e.reason}"
                    return branch
                continue
            e_new = total_energy()
            if not feasible:
                feasible = True
                if log:
                    log(f"the start is off the constraints: its first proximal step (eta "
                        f"{float(eta.value):.3g}) is taken whatever its energy, "
                        f"{e_k:.10g} -> {e_new:.10g}")
            elif rises(e_new):
                restore()
                eta.value = float(eta.value) * opt.grow
                eta_floor = float(eta.value)
                if log:
                    log(f"proximal step raises the energy by {e_new - e_k:.3e}; "
                        f"eta -> {float(eta.value):.3g}")
                if float(eta.value) > opt.eta_max:
                    branch.status = FAILED
                    branch.message = f"eta above {opt.eta_max:g}: the energy would rise"
                    return branch
                continue
            if take(its, relative_step(), e_new):
                branch.status = STOPPED
                return branch
            if n == 0:
                eta_floor = opt.eta_min
            if its <= opt.fast_iterations:
                eta.value = max(eta_floor, opt.eta_min, float(eta.value) * opt.shrink)
                eta_floor *= FLOOR_DECAY
            if n == 0:
                # in the basin of a stable state: Newton on Pi itself ends the descent if it
                # converges without raising the energy and the state stays stable
                try:
                    its = plain_solver.solve()
                except ConvergenceError:
                    restore()
                    continue
                e_new = total_energy()
                step = relative_step()
                if rises(e_new) or step > opt.polish_tol or unstable() > 0:
                    restore()
                    continue
                take(its, step, e_new)  # the end either way: stop() has nothing to cut
                return branch
    finally:
        prox_solver.destroy()
        plain_solver.destroy()


def _signed_peak(x) -> float:
    """The entry of largest magnitude, with its sign (the same on every rank): the
    eigenvector's orientation, so that `side` means the same whatever sign SLEPc returns."""
    import numpy as np
    a = x.getArray(readonly=True)
    i = int(np.argmax(np.abs(a))) if a.size else -1
    local = (abs(a[i]), a[i]) if a.size else (0.0, 0.0)
    return max(x.getComm().tompi4py().allgather(local))[1]


def _zero_like(f):
    import dolfinx.fem as fem
    return fem.Function(f.function_space)


def _is_stationary(solver) -> bool:
    """True if the residual of the solver's energy is already at its tolerance."""
    return solver.residual_norm() <= max(solver.options.atol, 1e-8)


def negative_eigenvector(stability, n: int):
    """(lambda, phi) of the lowest eigenvalue of the Hessian at the current state, where the
    inertia counts n > 0 negative ones: Stability.lowest moves the shift-and-invert target
    below the most negative eigenvalue when the ones nearest 0 are not all of them; any
    negative one is a direction to push along, so that the pairs of a solve that converged
    only some of them serve.  phi is None (and lambda the lowest eigenvalue found, or nan)
    if no negative one is found."""
    stability.lowest(max(int(n), 1), partial=True)
    pairs = stability.eigenvectors()
    if not pairs:
        return math.nan, None
    lam, phi = min(pairs, key=lambda t: t[0])
    for _, x in pairs:
        if x is not phi:
            x.destroy()
    if lam < 0:
        return lam, phi
    phi.destroy()
    return lam, None


__all__ = ["DescentOptions", "descend"]
