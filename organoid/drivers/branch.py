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

Events, each located in s by the arclength driver (organoid.numerics.arclength) and recorded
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
from dataclasses import dataclass, replace

import numpy as np


from ..numerics.arclength import (ArclengthNewtonError, ArclengthOptions,
                                  BorderedNewtonOptions, LinearSolveError, State)
from ..numerics.branch import (COMPLETED, FAILED, LAM_BOUND, MAX_STEPS, S_MAX, STOPPED,
                               Branch)
from ..numerics.continuation import PseudoArclength, continuation
from ..fem.energy import PAPER_MODEL
from ..numerics.koiter import koiter_coefficients
from ..fem.mesh import build_mesh
from ..fem.observables import BIOT_STRETCH, CREASE_STRETCH
from ..numerics.petsctools import PREFIXES
from ..numerics.newton import NewtonOptions
from ..stroh import critical_threshold
from .radial import RadialProblem, fe_threshold

CONTINUATIONS = ("natural", "arclength")
CONTACT_MODES = ("none", "symmetry", "full")


@dataclass(frozen=True)
class BranchStudy:
    """How a branch of an OrganoidProblem is followed: up to g_max, at most max_steps
    arclength steps, stopping at delta_r >= stop_delta_r or once g has come back below its
    largest value by fold_return; contact: the contact mode (CONTACT_MODES); stability:
    inertia and lowest eigenpairs at every state (and the bifurcation events)."""
    g_max: float
    max_steps: int = 500
    stop_delta_r: float | None = None
    fold_return: float | None = None
    secondary_stop_delta_r: float = 0.3
    contact: str = "none"
    stability: bool = True
    newton: NewtonOptions = NewtonOptions()
    arclength: ArclengthOptions | None = None    # None: scaled defaults (run_arclength)


def _key(state):
    return (round(float(state.s), 14), float(state.lam))


def make_events(problem, stability, observe):
    """Event functions f(State) -> float of the module docstring (fold is built in)."""
    events = []
    if stability is not None:
        events.append(("eigenvalue", lambda st: stability.parity(_key(st))))
    events.append(("crease_threshold", lambda st: observe(st).furrow_stretch - CREASE_STRETCH))
    events.append(("biot_threshold", lambda st: observe(st).furrow_stretch - BIOT_STRETCH))
    if not math.isnan(observe_first_gap(problem)):
        events.append(("contact", lambda st: observe(st).contact_gap))
    events.append(("self_contact", lambda st: 0.5 - observe(st).self_contact))
    return events


def observe_first_gap(problem):
    ev = problem.observables()
    return ev.contact(ev.curves())[0]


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


# Largest turn of the tangent over one arclength step.  Near the fold of the wrinkle
# branch a sideband branch passes close by: with 60 degrees (the generic default) the
# steps of 0.01 in g jumped onto it (coarse mesh, (0.9, 0): between delta_r 0.092 and
# 0.097 the path went to a state 5e-4 higher in g with one unstable direction, which read
# as a bifurcation before the fold); with 15 degrees, or with steps five times shorter,
# the branch is followed continuously to its fold (tests/test_beyond.py).
MAX_TURN_DEG = 15.0


def run_arclength(problem, study: BranchStudy, stability, recorder, log=None,
                  switch_from=None, tangent=None, polish=False) -> Branch:
    """Pseudo-arclength continuation of the OrganoidProblem from the state in problem.w at
    its g, as `study` says; stability: its StateStability (None: no stability).

    recorder.point(state, obs, stab) is called at every converged point and
    recorder.event(event, k) at every located event state.  switch_from: None (start on
    the current branch, along `tangent` = (dw, dg) if given, else growing g) or (phi,
    eps): start on the branch bifurcating at the current critical state along phi
    (organoid.numerics.arclength.switch_branch).  polish: first solve at fixed g (a state
    carried onto another mesh); else the state must be converged.  Returns the Branch, its
    status one of completed, max_steps, contact, failed; data["events"] the classified
    events, data["pre_loss"] (w vector, g) of the last stable state before the first loss
    of stability (None if it never lost it; the caller destroys the vector)."""
    back, stop_dr = study.fold_return, study.stop_delta_r
    g_top = [-math.inf]
    theta2 = problem.lam_weight()
    scale = math.sqrt(theta2)
    # steps in units of g (s ~ sqrt(theta2) g on the radial path): start small, at most
    # 0.01, so that no step cuts across to a neighbouring branch
    # events located to 2e-5 in (scaled) s, i.e. g to ~1e-5 on the branch: each trial of
    # the bisection is a corrector solve plus, for the stability events, an inertia and an
    # eigen-solve; a step whose tangent turns by more than MAX_TURN_DEG is halved
    aopt = study.arclength or ArclengthOptions(
        ds=1e-3 * scale, ds_min=1e-8 * scale, ds_max=1e-2 * scale, max_steps=study.max_steps,
        lam_min=1.0, lam_max=study.g_max, event_tol=2e-5 * scale,
        max_turn=math.radians(MAX_TURN_DEG))
    newton = study.newton
    method = PseudoArclength(
        aopt, lam_weight=theta2, polish=polish, switch=switch_from,
        tangent=None if tangent is None else (tangent[0], tangent[1]),
        # event location takes long steps from the earlier point along its tangent:
        # allow as many iterations as the natural continuation's Newton
        newton=BorderedNewtonOptions(atol=newton.atol, rtol=newton.rtol,
                                     max_it=newton.max_it, linesearch=newton.linesearch),
        prefix=PREFIXES["arclength"])
    evaluator = problem.observables()
    cache = {}

    def observe(state):
        k = _key(state)
        if k not in cache:
            cache.clear()
            cache[k] = evaluator.evaluate(state.lam)
        return cache[k]

    def stab(state):
        return stability.at(_key(state)) if stability is not None else {}

    raw, points_info = [], {}
    contact_hit = []
    # the last stable state before the first loss of stability (start of a secondary run)
    keep = {"prev": None, "pre_loss": None}

    def monitor(state):
        obs, st = observe(state), stab(state)
        points_info[state.index] = {**st, "g": state.lam, "delta_r": obs.delta_r,
                                    "s": state.s}
        recorder.point(state, obs, st)
        n = st.get("negative_directions", -1)
        prev = keep["prev"]
        if keep["pre_loss"] is None and prev is not None and prev[2] == 0 and n > 0:
            keep["pre_loss"] = (prev[0].copy(), prev[1])
        if prev is not None:
            prev[0].destroy()
        keep["prev"] = (problem.vector().copy(), state.lam, n)

    def on_event(ev, state):
        obs, st = observe(state), stab(state)
        raw.append((ev, obs, st))
        recorder.event(ev, len(raw) - 1)
        if ev.type in ("contact", "self_contact") and study.contact != "symmetry":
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

    def start(ap):
        if switch_from is not None:  # the critical state itself, before switching off it
            monitor(State(ap, -1.0, ap.lam_value, None, math.nan, 0, -1))

    try:
        branch = continuation(problem.continuation_problem(), method,
                              events=make_events(problem, stability, observe),
                              monitors=[monitor], stop=stop, on_event=on_event, log=log,
                              start=start)
    except (ArclengthNewtonError, LinearSolveError) as e:
        branch = Branch(method="switch" if switch_from is not None else "arclength",
                        status=FAILED, message=str(e), reason=getattr(e, "reason", None))
    else:
        branch.status = "contact" if contact_hit else STATUS.get(branch.status,
                                                                branch.status)
        branch.message = branch.message or ""
    finally:
        if keep["prev"] is not None:
            keep["prev"][0].destroy()
    branch.data.update(events=classify_events(raw, points_info), pre_loss=keep["pre_loss"])
    return branch


def critical_direction(problem, stability, w_vec, g: float):
    """(phi, eigenvalue, m) at the state (w_vec, g): the eigenvector of the Hessian
    eigenvalue nearest zero, scaled to largest u_r = 1 on the free boundary and the interface
    (BoundaryProbe.signed_peak_ur).  Sets problem.w."""
    problem.set_vector(w_vec)
    problem.set_g(g)
    st = stability.st
    spec = st.spectrum(nev=4, target=0.0)
    vecs = st.eigenvectors()
    lam, x = min(vecs, key=lambda t: abs(t[0]))
    for _, v in vecs:
        if v is not x:
            v.destroy()
    probe = stability.probe
    u2 = probe.displacement_p2(x)
    x.scale(1.0 / probe.signed_peak_ur(u2))
    pair = min(spec.pairs, key=lambda p: abs(p.eigenvalue))
    return x, lam, pair.m


# Branch switching: the first point off the critical state has u_r amplitude 1e-3 along
# the eigenvector (largest u_r = 1 on the free boundary and the interface), i.e. delta_r
# ~ 2e-3 for a surface mode.
SWITCH_AMPLITUDE = 1e-3


def follow_secondary(problem, study: BranchStudy, stability, recorder, log,
                     pre_loss) -> dict:
    """Switch from the last stable state before the loss of stability, pre_loss = (w
    vector, g; destroyed here), onto the branch bifurcating there, along the eigenvector of
    the eigenvalue about to cross zero (the sideband: localisation of the pattern), and
    follow it to study.secondary_stop_delta_r; recorder.point(state, obs, stab) at every
    point.  Returns {g_start, m, eigenvalue, status, message, events}."""
    w_vec, g0 = pre_loss
    phi, lam, m = critical_direction(problem, stability, w_vec, g0)
    w_vec.destroy()
    if log:
        log(f"secondary branch from g = {g0:.8g} along the mode m = {m} "
            f"(eigenvalue {lam:.3e})")
    try:
        br = run_arclength(problem, replace(study, stop_delta_r=study.secondary_stop_delta_r,
                                            fold_return=None),
                           stability, recorder, log, switch_from=(phi, SWITCH_AMPLITUDE))
    finally:
        phi.destroy()
    if br.data.get("pre_loss") is not None:
        br.data["pre_loss"][0].destroy()
    return {"g_start": g0, "m": m, "eigenvalue": lam, "status": br.status,
            "message": br.message, "events": br.data["events"]}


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


__all__ = ["BranchStudy", "koiter_at_threshold", "run_arclength",
           "follow_secondary", "SWITCH_AMPLITUDE", "critical_point",
           "koiter_analysis", "CriticalPoint", "CONTINUATIONS", "CONTACT_MODES"]
