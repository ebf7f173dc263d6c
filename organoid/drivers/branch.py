"""Past the threshold: pseudo-arclength continuation of the organoid's equilibria, the
stability of every computed state, the events along a branch, branch switching and the
Koiter analysis at the FE critical point (the paper's "future work").

Along a branch every converged state gets (BranchStability)

  negative_directions  unstable directions of the Hessian on the incompressible subspace
                       (MUMPS LDL^T inertia minus the pressure unknowns);
  stable               1 if there is none (and no zero pivot), else 0;
  lambda_min, m_lambda_min  the lowest computed eigenvalue of H x = lambda M x near 0
                       (SLEPc shift-and-invert) and the dominant wavenumber of its
                       eigenvector (symmetry class cos(m Theta) on the half domain).

Events, each located in s by the arclength driver (organoid.fem.arclength) and recorded
with g, delta_r and s:

  fold              dg/ds changes sign (a limit point in g);
  bifurcation       an eigenvalue crosses zero away from a fold: the number n of negative
                    directions changes (event function (-1)^n, located by bisection in s);
  stability_lost    the first fold or bifurcation where the state becomes unstable;
  crease_threshold  the furrow surface stretch crosses 0.647 (creasing of a neo-Hookean
                    half space in plane strain);
  biot_threshold    the furrow surface stretch crosses Biot's 0.544;
  contact           the free boundary touches its mirror image across the symmetry axis
                    (a furrow on the axis closes: contact_gap < 0) or intersects itself.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..fem import compat
from ..fem.arclength import (COMPLETED, FAILED, LAM_BOUND, MAX_STEPS, S_MAX, STOPPED, State,
                             ArclengthNewtonError, ArclengthOptions, ArclengthProblem,
                             BorderedNewtonOptions, LinearSolveError, continuation,
                             switch_branch)
from ..fem.energy import PAPER_MODEL
from ..fem.koiter import koiter_coefficients
from ..fem.mesh import build_mesh
from ..fem.observables import BIOT_STRETCH, CREASE_STRETCH, BoundaryProbe
from ..fem.petsctools import PREFIXES
from ..fem.solver import NewtonOptions
from ..fem.stability import EigenSolveError, InertiaError, Stability
from ..stroh import critical_threshold
from .radial import RadialProblem, fe_threshold, mass_form

CONTINUATIONS = ("natural", "arclength")
CONTACT_MODES = ("none", "symmetry", "full")


class BranchStability:
    """The stability of the state held in w, computed once per branch point (cached by the
    point's (s, g) key): inertia and the lowest eigenpairs of the Hessian of `energy`."""

    def __init__(self, energy, w, disc, om, petsc_options=None, nev: int = 4):
        self.probe = BoundaryProbe(om, disc.W)
        self.st = Stability(energy, w, disc.bcs, mass_form(disc.W, om),
                            n_constrained=disc.n_pressure_dofs, classify=self.probe.classify,
                            nev=nev, petsc_options=petsc_options)
        self._key, self._value = None, None

    def parity(self, key) -> float:
        """(-1)^n of the inertia alone (no eigen-solve): the bifurcation event function,
        evaluated at every trial state of its location."""
        if key == self._key:
            return self._value["event"]
        try:
            n = self.st.inertia().unstable
        except InertiaError:
            return math.nan
        return 1.0 if n % 2 == 0 else -1.0

    def at(self, key) -> dict:
        if key == self._key:
            return self._value
        out = {"negative_directions": -1, "stable": "", "lambda_min": math.nan,
               "m_lambda_min": "", "event": math.nan}
        try:
            ine = self.st.inertia()
            n = ine.unstable
            out["negative_directions"] = n
            out["stable"] = int(ine.stable)
            # the parity of the count: a step function whose sign change (one eigenvalue
            # through zero) the driver locates by bisection in s.  (A continuous choice,
            # (-1)^n min|lambda|, jumps where another eigenvalue is the nearest to zero.)
            out["event"] = 1.0 if n % 2 == 0 else -1.0
            low = self._lowest(n)
            out["lambda_min"], out["m_lambda_min"] = low.eigenvalue, low.m
        except (EigenSolveError, InertiaError):
            pass  # recorded as unknown (empty / NaN), never fatal
        self._key, self._value = key, out
        return out

    def _lowest(self, n: int):
        """The lowest eigenpair.  Shift-and-invert finds the eigenvalues nearest its target
        (just below 0): with n negative ones ask for n + 4 pairs, and if some negative ones
        are still missing (further from 0 than positive ones), solve once more with the
        target below all found."""
        spec = self.st.spectrum(nev=max(self.st.nev, n + 4))
        neg = [p for p in spec.pairs if p.eigenvalue < 0]
        if len(neg) < n:
            low = min(p.eigenvalue for p in spec.pairs)
            spec = self.st.spectrum(nev=max(self.st.nev, n + 4),
                                    target=2.0 * min(low, 0.0) - 1.0)
        return spec.pairs[0]

    def destroy(self):
        self.st.destroy()


@dataclass
class BranchContext:
    """What the branch drivers need of a post-buckling set-up (drivers.postbuckle)."""
    cfg: object
    om: object
    disc: object
    w: object
    coeffs: object
    energy: object
    evaluator: object
    stability: BranchStability | None
    th: object
    on_event: object = None   # on_event(event, k): called at every located event state


def lam_weight(ctx: BranchContext) -> float:
    """theta^2 of the arclength norm: with n dofs of an O(1) field the dof vector has norm
    ~ sqrt(n) |field|; theta^2 = n / 4 makes a step in s move g and the field alike."""
    return max(1.0, ctx.disc.n_dofs / 4.0)


def _key(state):
    return (round(float(state.s), 14), float(state.lam))


def make_events(ctx: BranchContext, observe):
    """Event functions f(State) -> float of the module docstring (fold is built in)."""
    events = []
    if ctx.stability is not None:
        events.append(("eigenvalue", lambda st: ctx.stability.parity(_key(st))))
    events.append(("crease_threshold", lambda st: observe(st).furrow_stretch - CREASE_STRETCH))
    events.append(("biot_threshold", lambda st: observe(st).furrow_stretch - BIOT_STRETCH))
    if not math.isnan(observe_first_gap(ctx)):
        events.append(("contact", lambda st: observe(st).contact_gap))
    events.append(("self_contact", lambda st: 0.5 - observe(st).self_contact))
    return events


def observe_first_gap(ctx):
    return ctx.evaluator.contact(ctx.evaluator.curves())[0]


def classify_events(raw, points_info) -> list:
    """The arclength driver's located sign changes as the events of the module docstring.

    raw: [(Event, observables, stability dict)] in order; points_info: {index: stability
    dict} of the converged points (to tell a change of the inertia)."""
    out = []
    folds = [e for e, _, _ in raw if e.type == "fold"]
    lost = False
    for ev, obs, stab in raw:
        base = {"g": ev.lam, "delta_r": obs.delta_r, "s": ev.s, "located": bool(ev.located),
                "negative_directions": stab.get("negative_directions"),
                "lambda_min": stab.get("lambda_min"), "m_lambda_min": stab.get("m_lambda_min"),
                "furrow_stretch": obs.furrow_stretch}
        before = points_info.get(ev.index - 1, {}).get("negative_directions", -1)
        after = points_info.get(ev.index, {}).get("negative_directions", -1)
        if ev.type == "eigenvalue" and not (ev.located and math.isfinite(ev.lam)):
            # not located (near a branch point the bordered system is singular and the
            # trial corrections can fail): interpolate the lowest eigenvalue between the
            # bracketing points, and keep the bracket
            g, dr, how = crossing_estimate(points_info, ev.index)
            base.update({"g": g, "delta_r": dr, "located": False, "location": how,
                         "g_bracket": [points_info.get(ev.index - 1, {}).get("g", math.nan),
                                       points_info.get(ev.index, {}).get("g", math.nan)]})
        if ev.type == "eigenvalue":
            near_fold = any(f.index == ev.index and abs(f.s - ev.s) <= 1e-6 * (1 + abs(ev.s))
                            for f in folds)
            if near_fold:
                continue  # the fold's own eigenvalue: recorded as the fold
            kind = "bifurcation"
        elif ev.type == "self_contact":
            kind = "contact"
        else:
            kind = ev.type
        out.append({"type": kind, **base})
        if kind in ("fold", "bifurcation") and not lost and before == 0 and after > 0:
            out.append({"type": "stability_lost", **base})
            lost = True
    return out


def crossing_estimate(points_info, index: int):
    """(g, delta_r, how) where the lowest eigenvalue crosses zero between the converged
    points index - 1 and index (points_info: {index: {s, g, delta_r, lambda_min,
    m_lambda_min}}).  Through three points (these two and the nearer neighbour in s whose
    lowest eigenvector has the same wavenumber) lambda, g and delta_r are interpolated
    quadratically in s, and the root of lambda(s) in the bracket is taken; otherwise
    linearly between the two.  (Linear in g misplaces the crossing where lambda or g
    curves along the branch, as on approaching a fold, where g(s) turns.)"""
    a, c = points_info.get(index - 1, {}), points_info.get(index, {})
    la, lc = a.get("lambda_min", math.nan), c.get("lambda_min", math.nan)

    def lin(key, t):
        return a.get(key, math.nan) + t * (c.get(key, math.nan) - a.get(key, math.nan))

    t = la / (la - lc) if la * lc < 0 else 0.5
    linear = (lin("g", t), lin("delta_r", t), "interpolated between points")
    sa, sc = a.get("s", math.nan), c.get("s", math.nan)
    if not (la * lc < 0 and math.isfinite(sa) and math.isfinite(sc) and sa != sc):
        return linear
    m = a.get("m_lambda_min")
    third = [points_info[j] for j in (index - 2, index + 1) if j in points_info
             and points_info[j].get("m_lambda_min") == m == c.get("m_lambda_min")
             and math.isfinite(points_info[j].get("lambda_min", math.nan))
             and math.isfinite(points_info[j].get("s", math.nan))]
    if not third:
        return linear
    b = min(third, key=lambda p: min(abs(p["s"] - sa), abs(p["s"] - sc)))
    pts = [a, c, b]
    ss = np.array([p["s"] for p in pts])
    if len(set(ss)) < 3:
        return linear
    coef = np.polyfit(ss, [p["lambda_min"] for p in pts], 2)
    roots = [r.real for r in np.roots(coef) if abs(r.imag) < 1e-12
             and min(sa, sc) <= r.real <= max(sa, sc)]
    if len(roots) != 1:
        return linear
    s0 = roots[0]

    def quad(key):
        return float(np.polyval(np.polyfit(ss, [p.get(key, math.nan) for p in pts], 2), s0))

    return quad("g"), quad("delta_r"), "interpolated in s through three points"


STATUS = {COMPLETED: "completed", LAM_BOUND: "completed", S_MAX: "completed",
          MAX_STEPS: "max_steps", STOPPED: "completed", FAILED: "failed"}


_FROM_CONFIG = object()

# Largest turn of the tangent over one arclength step.  Near the fold of the wrinkle
# branch a sideband branch passes close by: with 60 degrees (the generic default) the
# steps of 0.01 in g jumped onto it (coarse mesh, (0.9, 0): between delta_r 0.092 and
# 0.097 the path went to a state 5e-4 higher in g with one unstable direction, which read
# as a bifurcation before the fold); with 15 degrees, or with steps five times shorter,
# the branch is followed continuously to its fold (tests/test_beyond.py).
MAX_TURN_DEG = 15.0


def run_arclength(ctx: BranchContext, record, log=None, switch_from=None, tangent=None,
                  stop_delta_r=_FROM_CONFIG, fold_return=_FROM_CONFIG, polish=False):
    """Pseudo-arclength continuation from the state in ctx.w at g = ctx.coeffs.g.

    record(state, obs, stab) is called at every converged point.  switch_from: None (start
    on the current branch, along `tangent` = (dw, dg) if given, else growing g) or
    (phi, eps): start on the branch bifurcating at the current critical state along phi
    (organoid.fem.arclength.switch_branch).  Stops (besides g_max, max_steps, contact):
    delta_r >= stop_delta_r; g below its largest value by fold_return (the branch has come
    back after a fold).  Both default to the configuration's.  polish: first solve at fixed
    g (a state carried onto another mesh); else the state must be converged.  Returns a
    BranchRun."""
    cfg = ctx.cfg
    stop_dr = cfg.stop_delta_r if stop_delta_r is _FROM_CONFIG else stop_delta_r
    back = cfg.fold_return if fold_return is _FROM_CONFIG else fold_return
    g_top = [-math.inf]
    theta2 = lam_weight(ctx)
    scale = math.sqrt(theta2)
    # steps in units of g (s ~ sqrt(theta2) g on the radial path): start small, at most
    # 0.01, so that no step cuts across to a neighbouring branch
    # events located to 2e-5 in (scaled) s, i.e. g to ~1e-5 on the branch: each trial of
    # the bisection is a corrector solve plus, for the stability events, an inertia and an
    # eigen-solve; a step whose tangent turns by more than MAX_TURN_DEG is halved
    aopt = cfg.arclength or ArclengthOptions(
        ds=1e-3 * scale, ds_min=1e-8 * scale, ds_max=1e-2 * scale, max_steps=cfg.max_steps,
        lam_min=1.0, lam_max=cfg.g_max, event_tol=2e-5 * scale,
        max_turn=math.radians(MAX_TURN_DEG))
    newton = cfg.newton or NewtonOptions()
    problem = ArclengthProblem(ctx.energy.total, ctx.w, ctx.coeffs.g, ctx.coeffs.g_var,
                               ctx.disc.bcs, lam_weight=theta2,
                               # event location takes long steps from the earlier
                               # point along its tangent: allow as many iterations as the
                               # natural continuation's Newton
                               newton=BorderedNewtonOptions(
                                   atol=newton.atol, rtol=newton.rtol, max_it=newton.max_it,
                                   linesearch=newton.linesearch),
                               prefix=PREFIXES["arclength"], petsc_options=cfg.petsc_options)
    cache = {}

    def observe(state):
        k = _key(state)
        if k not in cache:
            cache.clear()
            cache[k] = ctx.evaluator.evaluate(state.lam)
        return cache[k]

    def stab(state):
        return ctx.stability.at(_key(state)) if ctx.stability is not None else {}

    raw, points_info = [], {}
    contact_hit = []
    # the last stable state before the first loss of stability (start of a secondary run)
    keep = {"prev": None, "pre_loss": None}

    def monitor(state):
        obs, st = observe(state), stab(state)
        points_info[state.index] = {**st, "g": state.lam, "delta_r": obs.delta_r,
                                    "s": state.s}
        record(state, obs, st)
        n = st.get("negative_directions", -1)
        prev = keep["prev"]
        if keep["pre_loss"] is None and prev is not None and prev[2] == 0 and n > 0:
            keep["pre_loss"] = (prev[0].copy(), prev[1])
        if prev is not None:
            prev[0].destroy()
        keep["prev"] = (compat.vector(ctx.w).copy(), state.lam, n)

    def on_event(ev, state):
        obs, st = observe(state), stab(state)
        raw.append((ev, obs, st))
        if ctx.on_event is not None:
            ctx.on_event(ev, len(raw) - 1)
        if ev.type in ("contact", "self_contact") and cfg.contact != "symmetry":
            contact_hit.append(ev)
        if log:
            log(f"event {ev.type} at g = {ev.lam:.8g} (delta_r = {obs.delta_r:.4g})")

    def stop(state):
        if contact_hit:
            return True
        g_top[0] = max(g_top[0], state.lam)
        if back is not None and state.lam < g_top[0] - back:
            return True
        return stop_dr is not None and observe(state).delta_r >= stop_dr

    kwargs = dict(events=make_events(ctx, observe), monitors=[monitor], stop=stop,
                  on_event=on_event, log=log)
    try:
        if switch_from is None:
            t = None if tangent is None else (tangent[0], tangent[1])
            result = continuation(problem, aopt, direction=+1, tangent=t, polish=polish,
                                  **kwargs)
        else:
            phi, eps = switch_from
            monitor_start(ctx, problem, monitor)
            result = switch_branch(problem, phi, eps, options=aopt, **kwargs)
    except (ArclengthNewtonError, LinearSolveError) as e:
        result = None
        status, message, reason = "failed", str(e), getattr(e, "reason", None)
    else:
        status = "contact" if contact_hit else STATUS.get(result.status, result.status)
        message, reason = result.message, result.reason
    finally:
        problem.destroy()
        if keep["prev"] is not None:
            keep["prev"][0].destroy()
    return BranchRun(status, message or "", reason, classify_events(raw, points_info), result,
                     keep["pre_loss"])


@dataclass
class BranchRun:
    """The outcome of one arclength run; pre_loss = (w vector, g) of the last stable state
    before the first loss of stability (None if the branch never lost it)."""
    status: str
    message: str
    reason: object
    events: list
    result: object
    pre_loss: object = None


def critical_direction(ctx: BranchContext, w_vec, g: float):
    """(phi, eigenvalue, m) at the state (w_vec, g): the eigenvector of the Hessian
    eigenvalue nearest zero, scaled to largest u_r = 1 on the free boundary and the interface
    (BoundaryProbe.signed_peak_ur).  Sets ctx.w."""
    w_vec.copy(compat.vector(ctx.w))
    ctx.w.x.scatter_forward()
    ctx.coeffs.set(g=g)
    st = ctx.stability.st
    spec = st.spectrum(nev=4, target=0.0)
    vecs = st.eigenvectors()
    lam, x = min(vecs, key=lambda t: abs(t[0]))
    for _, v in vecs:
        if v is not x:
            v.destroy()
    probe = ctx.stability.probe
    u2 = probe.displacement_p2(x)
    x.scale(1.0 / probe.signed_peak_ur(u2))
    pair = min(spec.pairs, key=lambda p: abs(p.eigenvalue))
    return x, lam, pair.m


# Branch switching: the first point off the critical state has u_r amplitude 1e-3 along
# the eigenvector (largest u_r = 1 on the free boundary and the interface), i.e. delta_r
# ~ 2e-3 for a surface mode.
SWITCH_AMPLITUDE = 1e-3


def follow_secondary(ctx: BranchContext, record, log, pre_loss) -> dict:
    """Switch from the last stable state before the loss of stability, pre_loss = (w
    vector, g; destroyed here), onto the branch bifurcating there, along the eigenvector of
    the eigenvalue about to cross zero (the sideband: localisation of the pattern), and
    follow it to cfg.secondary_stop_delta_r; record(state, obs, stab) at every point.
    Returns {g_start, m, eigenvalue, status, message, events}."""
    w_vec, g0 = pre_loss
    phi, lam, m = critical_direction(ctx, w_vec, g0)
    w_vec.destroy()
    if log:
        log(f"secondary branch from g = {g0:.8g} along the mode m = {m} "
            f"(eigenvalue {lam:.3e})")
    try:
        br = run_arclength(ctx, record, log, (phi, SWITCH_AMPLITUDE),
                           stop_delta_r=ctx.cfg.secondary_stop_delta_r, fold_return=None)
    finally:
        phi.destroy()
    return {"g_start": g0, "m": m, "eigenvalue": lam, "status": br.status,
            "message": br.message, "events": br.events}


def monitor_start(ctx, problem, monitor):
    """Record the critical state itself before switching off it."""
    monitor(State(problem, -1.0, problem.lam_value, None, math.nan, 0, -1))


# ----------------------------------------------------------------------------------------
# The critical point of the radial path: FE threshold, eigenvector, Koiter
# ----------------------------------------------------------------------------------------
# The critical state is extrapolated from the radial equilibria at g_c (1 - k 1e-4), k = 1, 2
# (error ~1e-8 in the state, far below the discretisation error).
CRITICAL_STATE_DG = 1e-4


@dataclass(frozen=True)
class CriticalPoint:
    g_c: float
    m: int
    phi: object          # PETSc Vec of W: the critical eigenvector, largest u_r = 1 on
                         # R = 1 and R = alpha_R (BoundaryProbe.signed_peak_ur)
    phi_range: float     # max - min of phi's u_r over the free boundary (delta_r per unit xi)
    g_cr_stroh: float
    m_cr_stroh: int


def critical_point(params, om, element, model, th, petsc_options=None,
                   xtol: float = 1e-9) -> tuple:
    """(RadialProblem at the FE critical state, CriticalPoint): the root in g of the
    smallest Hessian eigenvalue on the polished radial path (bracketed around Stroh's
    g_cr), with its eigenvector scaled to largest |u_r| = 1 (positive) on the free boundary
    and the interface: on the free boundary for a surface mode, on the interface for an
    interface mode (scaled by its free-boundary u_r, an interface mode's amplitude would be
    hundreds of times the switch amplitude and the Koiter coefficients as large)."""
    problem = RadialProblem(params, om, element, model=model, petsc_options=petsc_options)
    fth = fe_threshold(problem, th.g_cr, stroh=th, xtol=xtol)
    # the state at the critical point, without a Newton solve on its singular Jacobian
    problem.at_extrapolated(fth.g_cr, CRITICAL_STATE_DG * fth.g_cr)
    problem.spectrum()
    (lam, x), *others = problem.stability.eigenvectors()
    for _, v in others:
        v.destroy()
    u2 = problem.probe.displacement_p2(x)
    _, ur = problem.probe.free_ur(u2)
    peak = problem.probe.signed_peak_ur(u2)
    x.scale(1.0 / peak)
    rng = float(np.max(ur) - np.min(ur)) / abs(peak)
    return problem, CriticalPoint(fth.g_cr, fth.m_cr, x, rng, th.g_cr, th.m_cr)


def koiter_analysis(problem: RadialProblem, cp: CriticalPoint, petsc_options=None) -> dict:
    """Koiter coefficients of the problem's energy at its critical state (problem.w at
    g_c), with phi normalised as in critical_point.  Returns a dict with the
    keys of `organoid koiter --json`."""
    k = koiter_coefficients(problem.energy.total, problem.w, problem.coef.g, problem.coef.g_var,
                            cp.phi, problem.disc.bcs, normalise="given",
                            petsc_options=petsc_options)
    # delta_r = xi * range(phi_r) to leading order
    amp_dr = k.amplitude_coefficient * cp.phi_range if math.isfinite(k.amplitude_coefficient) \
        else math.nan
    return {"g_c": cp.g_c, "m": cp.m, "kind": k.kind, "quartic": k.b, "cubic": k.a,
            "slope": k.c, "amplitude_coefficient": amp_dr,
            "xi_amplitude_coefficient": k.amplitude_coefficient,
            "phi_range": cp.phi_range, "branch_side": k.branch_side,
            "g_cr_stroh": cp.g_cr_stroh, "m_cr_stroh": cp.m_cr_stroh,
            "pi2_phi": k.pi2_phi,
            "normalisation": ("phi: the critical eigenvector of the Hessian with largest "
                              "u_r = 1 over the free boundary R = 1 and the interface R = "
                              "alpha_R (u_r = phi . E_R; for a surface mode the largest u_r "
                              "is on R = 1); " +
                              k.normalisation + "; amplitude_coefficient A: delta_r = "
                              "A sqrt|g - g_c| = xi range(phi_r) to leading order")}


def koiter_at_threshold(params, resolution: str = "default", element: str = "cr",
                        mesh_kind: str = "polar", model=None, petsc_options=None) -> dict:
    """`organoid koiter`: the FE critical point of the radial path (bracketed around the
    Stroh threshold, on a mesh resolving its wavenumber) and the Koiter coefficients there."""
    model = PAPER_MODEL if model is None else model
    th = critical_threshold(params.alpha_R, params.alpha_gamma, params.alpha_k,
                            tissue=model.tissue)
    om = build_mesh(params.alpha_R, resolution, mesh_kind, resolve_mode=th.m_cr)
    problem, cp = critical_point(params, om, element, model, th, petsc_options)
    try:
        out = koiter_analysis(problem, cp, petsc_options)
    finally:
        problem.destroy()
        cp.phi.destroy()
    out.update({**params.as_dict(), "model": model.as_dict(), "element": element,
                "resolution": resolution, "mesh_kind": mesh_kind,
                "dofs": problem.disc.n_dofs})
    return out


__all__ = ["BranchStability", "koiter_at_threshold", "BranchContext", "run_arclength",
           "follow_secondary", "SWITCH_AMPLITUDE", "critical_point",
           "koiter_analysis", "CriticalPoint", "CONTINUATIONS", "CONTACT_MODES"]
