"""Past the threshold: pseudo-arclength continuation of the organoid's equilibria, the
stability of every computed state, the events along a branch, branch switching and the
Koiter analysis at the FE critical point (the paper's "future work").

Along a branch every converged state gets (BranchStability)

  negative_directions  unstable directions of the Hessian on the incompressible subspace
                       (MUMPS LDL^T inertia minus the pressure unknowns), of the full disk:
                       on a half domain the symmetric and the antisymmetric sector
                       (organoid.fem.problem.StateStability);
  negative_directions_antisymmetric  those of the antisymmetric sector;
  stable               1 if there is none (and no zero pivot) in either sector, else 0;
  lambda_min, m_lambda_min  the lowest eigenvalue of H x = lambda M x (SLEPc
                       shift-and-invert, the target moved below the most negative one) and
                       the dominant wavenumber of its eigenvector (cos(m Theta) or, in the
                       antisymmetric sector, sin(m Theta) on the half domain);
  eigen_check          1 if the negative eigenvalues found are as many as the inertia counts.

Events, each located in s by the arclength driver (organoid.numerics.arclength) and recorded
with g, delta_r and s:

  fold              dg/ds changes sign (a limit point in g);
  rotation_turn     dg/ds changes sign where the path turns back along the pattern's
                    rotation on the full disk: the states after it are those before it
                    turned (the same g and delta_r, `retraces`), so it is no limit point
                    of the branch, and no loss of stability;
  bifurcation       an eigenvalue crosses zero away from a fold: the number n of negative
                    directions of a sector changes (event function (-1)^n, located by
                    bisection in s); "sector" says which (an antisymmetric one breaks the
                    symmetry about the axis: the half domain cannot follow that branch).
                    The fold's own eigenvalue (symmetric sector, located at the fold's s
                    within the event tolerance) is the fold, not a bifurcation.  One with
                    "rotation" true: an eigenvalue of the Hessian orthogonal to the
                    pattern's rotation crosses zero while no eigenvalue of the Hessian
                    itself does (the rotation's verdict, neutral_directions, changes with
                    the inertia unchanged, organoid.fem.problem.StateStability); it is
                    not located: g where the rotation's (psi, H^{-1} psi) changes sign,
                    interpolated between the bracketing points (rotation_crossing);
  stability_lost    the first fold or bifurcation where the state becomes unstable (on the
                    full disk); "at" says which;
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
from ..fem.energy import BALL, PAPER_MODEL
from ..numerics.koiter import koiter_coefficients
from ..fem.mesh import build_mesh
from ..fem.observables import BIOT_STRETCH, CREASE_STRETCH
from ..numerics.petsctools import PREFIXES
from ..numerics.newton import NewtonOptions
from .radial import (POLISH_BALL, RadialProblem, ThresholdMismatchError, fe_threshold,
                     stroh_threshold, threshold_mismatch)

CONTINUATIONS = ("natural", "arclength")
# ipc: the IPC barrier of the whole free boundary (organoid.fem.contact) in the energy
CONTACT_MODES = ("none", "symmetry", "full", "ipc")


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
    # end the branch at its first loss of stability (the first unstable state after a
    # stable one): a landed branch followed after the snap ends where the organoid snaps
    # again, the end of the hysteresis loop
    stop_at_loss: bool = False
    contact: str = "none"
    stability: bool = True
    newton: NewtonOptions = NewtonOptions()
    arclength: ArclengthOptions | None = None    # None: scaled defaults (run_arclength)


def _key(state):
    return _key_of(state.s, state.lam)


def _key_of(s, lam):
    return (round(float(s), 14), float(lam))


def _state_only(f):
    """Mark an event function as reading the state alone, not its tangent (its location
    skips the trial states' tangent solves: organoid.numerics.arclength._locate)."""
    f.uses_tangent = False
    return f


def _inertia_event(stability, sector: str, pivots_of=lambda st: None):
    """The parity of one sector's inertia at a state as an event function, with that
    factor's log |det| and the sector's count (organoid.numerics.arclength, "Events"):
    located as the sign of the continuous determinant, each crossing in a step of its
    own.  pivots_of(state): the pivots of an LDL^T of that sector's Hessian made elsewhere
    (StateStability.parity), or None."""
    def f(st):
        return stability.parity(_key(st), sector, pivots_of(st))
    f.magnitude = lambda st: stability.log_abs_det(_key(st), sector, pivots_of(st))
    f.count = lambda st: stability.count(_key(st), sector, pivots_of(st))
    return f


def make_events(problem, stability, observe):
    """Event functions f(State) -> float of the module docstring (fold is built in)."""
    events = []
    if stability is not None:
        sym = _inertia_event(stability, "symmetric", jacobian_pivots)
        # the symmetric sector's Hessian is the continuation's J: its parity flips at folds
        sym.flips_at_fold = bool(getattr(stability, "jacobian", False))
        events.append(("eigenvalue", sym))
        if getattr(stability, "anti", None) is not None:
            events.append(("eigenvalue_antisymmetric",
                           _inertia_event(stability, "antisymmetric")))
        if getattr(stability, "fourier", None):
            events.append(("eigenvalue_nonaxisymmetric",
                           lambda st: stability.parity(_key(st), "nonaxisymmetric")))
    events.append(("crease_threshold", lambda st: observe(st).furrow_stretch - CREASE_STRETCH))
    events.append(("biot_threshold", lambda st: observe(st).furrow_stretch - BIOT_STRETCH))
    if not math.isnan(observe_first_gap(problem)):
        events.append(("contact", lambda st: observe(st).contact_gap))
    events.append(("self_contact", lambda st: 0.5 - observe(st).self_contact))
    return [(name, _state_only(f)) for name, f in events]


# events of the furrow's surface stretch alone (make_events): no eigenvalue crosses there
STRETCH_EVENTS = ("crease_threshold", "biot_threshold")


def jacobian_pivots(state):
    """The pivot counts and log |det| of the continuation Jacobian's LDL^T at the state,
    from its tangent (organoid.numerics.arclength, "Symmetric tangent"), or None."""
    ji = getattr(state.problem, "jacobian_inertia", None)
    counts = ji() if ji is not None else None
    if counts is None:
        return None
    return (*counts, state.problem.jacobian_log_determinant())


def observe_first_gap(problem):
    ev = problem.observables()
    return ev.contact(ev.curves())[0]


# the stability columns an event carries, of the state it is at (with the value an event
# records where the state lacks one), and those it carries only where the state has them
EVENT_STABILITY = {"negative_directions": None, "negative_directions_antisymmetric": "",
                   "neutral_directions": 0, "lambda_min": None, "m_lambda_min": None,
                   "eigen_check": ""}
EVENT_STABILITY_OPTIONAL = ("negative_directions_axisymmetric",
                            "negative_directions_nonaxisymmetric", "unstable_orders",
                            "corner_directions", "rotation_lambda", "rotation_alignment")


def event_stability(stab: dict, defaults: bool = True) -> dict:
    """The stability columns of an event at a state of stability dict `stab` (every
    EVENT_STABILITY key, with its default where `stab` lacks it unless defaults is False;
    the optional ones and the per-sector lowest eigenvalues where `stab` has them)."""
    out = ({k: stab.get(k, d) for k, d in EVENT_STABILITY.items()} if defaults
           else {k: stab[k] for k in EVENT_STABILITY if k in stab})
    out.update({k: v for k, v in stab.items() if k.startswith(("lambda_min_", "m_lambda_min_"))
                or k in EVENT_STABILITY_OPTIONAL})
    return out


def classify_events(raw, points_info, s_tol: float | None = None) -> list:
    """The arclength driver's located sign changes as the events of the module docstring.

    raw: [(Event, observables, stability dict)] in order; points_info: {index: stability
    dict} of the converged points (to tell a change of the inertia); s_tol: the location
    tolerance in s of the events (ArclengthOptions.event_tol): a symmetric-sector eigenvalue
    event within 2 s_tol of a fold of the same step is the fold's eigenvalue (each is
    located to s_tol; None: 1e-6 (1 + |s|))."""
    out = []
    folds = [e for e, _, _ in raw if e.type == "fold"]
    lost = False
    pending = rotation_crossings(raw, points_info)
    for ev, obs, stab in raw:
        base = {"g": ev.lam, "delta_r": obs.delta_r, "s": ev.s, "located": bool(ev.located),
                **event_stability(stab), "furrow_stretch": obs.furrow_stretch}
        before = points_info.get(ev.index - 1, {}).get("negative_directions", -1)
        after = points_info.get(ev.index, {}).get("negative_directions", -1)
        eigen = ev.type in ("eigenvalue", "eigenvalue_antisymmetric",
                            "eigenvalue_nonaxisymmetric")
        sector = {"eigenvalue_antisymmetric": "antisymmetric",
                  "eigenvalue_nonaxisymmetric": "nonaxisymmetric"}.get(ev.type, "symmetric")
        if eigen and not (ev.located and math.isfinite(ev.lam)):
            # not located (near a branch point the bordered system is singular and the
            # trial corrections can fail): interpolate the lowest eigenvalue between the
            # bracketing points, and keep the bracket
            g, dr, how = crossing_estimate(points_info, ev.index, sector=sector)
            base.update({"g": g, "delta_r": dr, "located": False, "location": how,
                         "g_bracket": [points_info.get(ev.index - 1, {}).get("g", math.nan),
                                       points_info.get(ev.index, {}).get("g", math.nan)]})
        if eigen:
            if sector == "symmetric" and any(_same_place(f, ev, s_tol) for f in folds):
                continue  # the fold's own eigenvalue: recorded as the fold
            kind = "bifurcation"
            base["sector"] = sector
            one_sector = stab.get("negative_directions_antisymmetric", "") == ""
            held = {"antisymmetric": "negative_directions_antisymmetric",
                    "nonaxisymmetric": "negative_directions_nonaxisymmetric"}.get(
                        sector, "negative_directions")
            if (sector != "symmetric" or one_sector) and _phase_crossing(
                    points_info, ev.index, held):
                # the pattern's rotation changing sign on the mesh: neutral, no branch
                kind = "neutral_rotation"
        elif ev.type == "self_contact":
            kind = "contact"
        elif ev.type == "fold" and retraces(points_info, ev.index):
            kind = "rotation_turn"
        else:
            kind = ev.type
        for extra in [p for p in pending if p[0]["s"] <= ev.s]:
            lost = _add_event(out, *extra, lost)
            pending.remove(extra)
        lost = _add_event(out, {"type": kind, **base}, before, after, lost)
    for extra in pending:
        lost = _add_event(out, *extra, lost)
    return out


def _add_event(out: list, event: dict, before: int, after: int, lost: bool) -> bool:
    """Append the event, and the stability_lost it makes if it is the first fold or
    bifurcation where the counts of the bracketing points (before, after) go from stable
    to unstable; the new `lost`."""
    out.append(event)
    if event["type"] in ("fold", "bifurcation") and not lost and before == 0 and after > 0:
        out.append({**event, "type": "stability_lost", "at": event["type"]})
        return True
    return lost


def _held_counts(st: dict):
    """(symmetric count, the raw count of the sector holding the pattern's rotation) of a
    point's stability: its inertia before the rotation is told apart (None where the point
    has no exact rotation verdict, rotation_lambda)."""
    if "rotation_lambda" not in st or st.get("negative_directions", -1) < 0:
        return None
    anti = st.get("negative_directions_antisymmetric", "")
    neutral = st.get("neutral_directions", 0)
    if anti == "":
        return 0, st["negative_directions"] + neutral
    return st["negative_directions"] - anti, anti + neutral


def rotation_crossings(raw, points_info) -> list:
    """[(event, before, after)]: the bifurcations of the Hessian orthogonal to the
    pattern's rotation that no eigenvalue event marks (module docstring, "rotation"), with
    the counts of the points bracketing each: steps between converged points
    whose neutral_directions differ while their inertia (_held_counts) is the same and no
    eigenvalue event lies in the step.  There s = (psi, H^{-1} psi) changes sign with H
    regular (organoid.numerics.stability, "One more constraint"); 1 / rotation_lambda =
    s / (psi, psi) is continuous through it, and its root, linear in s between the two
    points, places the event (the bracket's middle where a point lacks it)."""
    out = []
    for i in sorted(points_info):
        a, b = points_info.get(i - 1), points_info[i]
        if a is None or a.get("neutral_directions", 0) == b.get("neutral_directions", 0):
            continue
        ka, kb = _held_counts(a), _held_counts(b)
        if ka is None or ka != kb or any(ev.index == i and ev.type.startswith("eigenvalue")
                                         for ev, _, _ in raw):
            continue
        qa, qb = a.get("rotation_lambda", math.nan), b.get("rotation_lambda", math.nan)
        t, how = 0.5, "midpoint"
        if all(isinstance(q, float) and math.isfinite(q) and q != 0.0 for q in (qa, qb)) \
                and (1.0 / qa) * (1.0 / qb) < 0:
            t, how = (1.0 / qa) / (1.0 / qa - 1.0 / qb), "rotation_crossing"

        def at(key):
            return a[key] + t * (b[key] - a[key])
        sector = "symmetric" if b.get("negative_directions_antisymmetric", "") == "" \
            else "antisymmetric"
        event = {"type": "bifurcation", "g": at("g"), "delta_r": at("delta_r"),
                 "s": at("s"), "located": False, "location": how,
                 "g_bracket": [a["g"], b["g"]], "sector": sector, "rotation": True,
                 **event_stability(b, defaults=False)}
        out.append((event, a["negative_directions"], b["negative_directions"]))
    return out


def _unlocated_eigen_event(raw, index: int) -> bool:
    """An eigenvalue event of the step ending at point `index` was not located: its crossing
    is estimated from the bracketing points' eigenpairs (classify_events)."""
    return any(ev.index == index and ev.type.startswith("eigenvalue")
               and not (ev.located and math.isfinite(ev.lam)) for ev, _, _ in raw)


def _phase_crossing(points_info, index: int,
                    key: str = "negative_directions_antisymmetric") -> bool:
    """Between the points index - 1 and index the count `key` of the sector holding the
    pattern's rotation (the antisymmetric one of a half domain, the full disk's one),
    without that neutral direction, is unchanged and the neutral count changed: the
    crossing was the rotation's (organoid.fem.problem.PhaseMode)."""
    a, b = points_info.get(index - 1, {}), points_info.get(index, {})
    return (a.get(key) == b.get(key)
            and a.get("neutral_directions", 0) != b.get("neutral_directions", 0))


def _same_place(fold, ev, s_tol) -> bool:
    """The eigenvalue event ev is at the fold: the same step, and within twice the location
    tolerance in s (or, unlocated, the fold inside its bracket)."""
    if fold.index != ev.index:
        return False
    if not ev.located and len(ev.s_bracket) == 2:
        lo, hi = sorted(ev.s_bracket)
        return lo <= fold.s <= hi
    tol = 1e-6 * (1 + abs(ev.s)) if s_tol is None else 2.0 * s_tol
    return abs(fold.s - ev.s) <= tol


def crossing_estimate(points_info, index: int, sector: str | None = None):
    """(g, delta_r, how) where the lowest eigenvalue crosses zero between the converged
    points index - 1 and index (points_info: {index: {s, g, delta_r, lambda_min,
    m_lambda_min}}).  Through three points (these two and the nearer neighbour in s whose
    lowest eigenvector has the same wavenumber) lambda, g and delta_r are interpolated
    quadratically in s, and the root of lambda(s) in the bracket is taken; otherwise
    linearly between the two.  (Linear in g misplaces the crossing where lambda or g
    curves along the branch, as on approaching a fold, where g(s) turns.)  sector: use that
    sector's lowest eigenvalue (lambda_min_<sector>) where the points have it."""
    a, c = points_info.get(index - 1, {}), points_info.get(index, {})
    lam_key, m_key = "lambda_min", "m_lambda_min"
    if sector is not None and f"lambda_min_{sector}" in a and f"lambda_min_{sector}" in c:
        lam_key, m_key = f"lambda_min_{sector}", f"m_lambda_min_{sector}"
    la, lc = a.get(lam_key, math.nan), c.get(lam_key, math.nan)

    def lin(key, t):
        return a.get(key, math.nan) + t * (c.get(key, math.nan) - a.get(key, math.nan))

    t = la / (la - lc) if la * lc < 0 else 0.5
    linear = (lin("g", t), lin("delta_r", t), "interpolated between points")
    sa, sc = a.get("s", math.nan), c.get("s", math.nan)
    if not (la * lc < 0 and math.isfinite(sa) and math.isfinite(sc) and sa != sc):
        return linear
    m = a.get(m_key)
    third = [points_info[j] for j in (index - 2, index + 1) if j in points_info
             and points_info[j].get(m_key) == m == c.get(m_key)
             and math.isfinite(points_info[j].get(lam_key, math.nan))
             and math.isfinite(points_info[j].get("s", math.nan))]
    if not third:
        return linear
    b = min(third, key=lambda p: min(abs(p["s"] - sa), abs(p["s"] - sc)))
    pts = [a, c, b]
    ss = np.array([p["s"] for p in pts])
    if len(set(ss)) < 3:
        return linear
    coef = np.polyfit(ss, [p[lam_key] for p in pts], 2)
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
                  switch_from=None, tangent=None, polish=False, direction: int = +1,
                  phase: bool = False) -> Branch:
    """Pseudo-arclength continuation of the OrganoidProblem from the state in problem.w at
    its g, as `study` says; stability: its StateStability (None: no stability).

    recorder.point(state, obs, stab) is called at every converged point and
    recorder.event(event, k) at every located event state.  switch_from: None (start on
    the current branch, along `tangent` = (dw, dg) if given, else growing g (direction
    +1) or decreasing g (direction -1)) or (phi,
    eps): start on the branch bifurcating at the current critical state along phi
    (organoid.numerics.arclength.switch_branch).  polish: first solve at fixed g (a state
    carried onto another mesh); else the state must be converged.  Returns the Branch, its
    status one of completed, max_steps, contact, failed; data["events"] the classified
    events, data["pre_loss"] (w vector, g) of the last stable state before the first loss
    of stability (None if it never lost it; the caller destroys the vector).  phase: on
    the full disk, hold the pattern's phase at the start's (problem.phase_load, the
    arclength's phase condition; nothing where the start has no pattern), and record in
    data["phase"] the largest force that held it, also as a change of g (against
    |dR/dg|): the mesh's pinning of the pattern, which the continuum does not have."""
    back, stop_dr = study.fold_return, study.stop_delta_r
    # the fold return counts from the largest g reached (from the smallest going down)
    sense = 1.0 if direction >= 0 else -1.0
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
    ell = problem.phase_load() if phase and switch_from is None else None
    forces = []
    method = PseudoArclength(
        aopt, lam_weight=theta2, polish=polish, switch=switch_from, direction=direction,
        tangent=None if tangent is None else (tangent[0], tangent[1]),
        # event location takes long steps from the earlier point along its tangent:
        # allow as many iterations as the natural continuation's Newton
        newton=BorderedNewtonOptions(atol=newton.atol, rtol=newton.rtol,
                                     max_it=newton.max_it, linesearch=newton.linesearch),
        prefix=PREFIXES["arclength"], phase=ell)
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
    profiles = []   # (g, s, free boundary) of every point: is a secondary branch new?

    def monitor(state):
        # the start of every run carries its eigenpairs (a switched branch: the critical
        # state and the first state off it, whose mode says how the branch starts)
        obs = observe(state)
        st = ({} if stability is None else
              stability.at(_key(state), eigenpairs=state.index <= 0))
        points_info[state.index] = {**st, "g": state.lam, "delta_r": obs.delta_r,
                                    "s": state.s}
        if (keep["prev"] is not None and st.get("eigen_solved") == 1
                and _unlocated_eigen_event(raw, state.index)):
            eigenpairs_before(keep["prev"])
        profiles.append(boundary_profile(problem, state.lam, state.s))
        if ell is not None:
            forces.append((state.problem.phase_force(), state.problem.load_scale()))
        recorder.point(state, obs, st)
        n = st.get("negative_directions", -1)
        prev = keep["prev"]
        if keep["pre_loss"] is None and prev is not None and prev[2] == 0 and n > 0:
            # lost at the critical state a switched run started from: a subcritical onset
            at = "subcritical_onset" if prev[3] < 0 else None
            keep["pre_loss"] = PreLoss(prev[0].copy(), prev[1], at=at)
        if prev is not None:
            prev[0].destroy()
        keep["prev"] = (problem.vector().copy(), state.lam, n, state.index, state.s)

    def eigenpairs_before(prev):
        """The eigenpairs of the point before one whose inertia changed (not solved for
        there: the same inertia as its own predecessor), for the crossing estimate of an
        eigenvalue event of that step not located (crossing_estimate, the one reader of
        them); its row is not rewritten."""
        info = points_info.get(prev[3])
        if info is None or info.get("eigen_solved") != 0:
            return
        here = problem.vector().copy()
        g_here = problem.g
        try:
            problem.set_vector(prev[0])
            problem.set_g(prev[1])
            again = stability.revisit(_key_of(prev[4], prev[1]))
            info.update({k: v for k, v in again.items() if "lambda_min" in k
                         or k in ("eigen_check", "eigen_solved")})
        finally:
            problem.set_vector(here)
            problem.set_g(g_here)
            here.destroy()

    def on_event(ev, state):
        # an eigenvalue crossing, a fold or a contact carries its eigenpairs (the lowest
        # eigenvalue and its wavenumber: the mode of the crossing, or the one stability is
        # lost to); a furrow-stretch threshold its inertia, like any point; a located one
        # with its eigenpairs is the state the next point is compared with (the same
        # inertia there: no eigen-solve again a step later)
        obs = observe(state)
        solved = ev.type not in STRETCH_EVENTS
        st = ({} if stability is None else
              stability.at(_key(state), eigenpairs=solved,
                           between=not (solved and ev.located),
                           pivots=jacobian_pivots(state)))
        raw.append((ev, obs, st))
        recorder.event(ev, len(raw) - 1)
        if ev.type in ("contact", "self_contact") and study.contact != "symmetry":
            contact_hit.append(ev)
        if log:
            log(f"event {ev.type} at g = {ev.lam:.8g} (delta_r = {obs.delta_r:.4g})")

    def stop(state):
        if contact_hit or (study.stop_at_loss and keep["pre_loss"] is not None):
            return True
        g_top[0] = max(g_top[0], sense * state.lam)
        if back is not None and sense * state.lam < g_top[0] - back:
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
        if ell is not None:
            ell.destroy()
    if forces:
        branch.data["phase"] = {"max_force": max(f for f, _ in forces),
                                "max_force_g": max((f / q for f, q in forces if q > 0),
                                                   default=None)}
    events = classify_events(raw, points_info, s_tol=aopt.event_tol)
    pre_loss = keep["pre_loss"]
    if pre_loss is not None:
        pre_loss.primary = profiles
        if pre_loss.at is None:
            lost = next((e for e in events if e["type"] == "stability_lost"), None)
            pre_loss.at = "bifurcation" if lost is None else lost["at"]
            pre_loss.sector = None if lost is None else lost.get("sector", "symmetric")
    branch.data.update(events=events, pre_loss=pre_loss, profiles=profiles,
                       stable_stretch=stable_stretch(points_info))
    return branch


# the states past a turn of the path that lie on the curve delta_r(g) before it to this
# relative difference retrace it: linear interpolation between the points before the turn
# errs by 1e-4 there, where the two sides of a limit point differ by 1e-2 and more
RETRACE_TOL = 1e-3


def retraces(points_info, index: int, tol: float = RETRACE_TOL) -> bool:
    """Whether the points from `index` on, past a turn of the path in g between points
    index - 1 and index (points_info: {index: {g, delta_r}}), lie on the curve delta_r(g)
    of the points before it (within tol of delta_r, at two points at least, back over
    half the monotone run of g that ends at the turn at least): the path
    went back over the same states, turned along a symmetry's orbit (the pattern's
    rotation on the full disk leaves g and delta_r as they are).  At a limit point the two
    sides differ, and the branch past it is another one."""
    idx = [i for i in sorted(points_info) if "delta_r" in points_info[i]]
    before = [points_info[i] for i in idx if i < index]
    after = [points_info[i] for i in idx if i >= index]
    if len(before) < 2 or len(after) < 2:
        return False
    # the monotone run of g that ends at the turn, by increasing g
    run = [before[-1]]
    sense = math.copysign(1.0, before[-2]["g"] - before[-1]["g"])
    for p in reversed(before[:-1]):
        if p["g"] == run[-1]["g"] or math.copysign(1.0, p["g"] - run[-1]["g"]) != sense:
            break
        run.append(p)
    run.sort(key=lambda p: p["g"])
    gs = np.array([p["g"] for p in run])
    ds = np.array([p["delta_r"] for p in run])
    near = [p for p in after if gs[0] <= p["g"] <= gs[-1]]
    # near a limit point its two sides differ by O(sqrt(g - g_turn)) only: the points past
    # it must go back over half the run before it to tell
    turn = before[-1]["g"]
    if len(near) < 2 or max(abs(p["g"] - turn) for p in near) < 0.5 * (gs[-1] - gs[0]):
        return False
    return all(abs(float(np.interp(p["g"], gs, ds)) - p["delta_r"])
               <= tol * max(abs(p["delta_r"]), 1e-3) for p in near)


def stable_stretch(points_info) -> dict | None:
    """The run's leading stable stretch from its points' counts (points_info: {index:
    {g, negative_directions}}): {g_last: g of its last stable state, g_lowest: the lowest
    g in it, g_unstable: g of the first state past it that is not stable (None: the run
    ends inside it)}; None if the run's first state is not stable or has no verdict.  An
    end no event marks is bracketed by g_last and g_unstable."""
    idx = sorted(points_info)
    if not idx or points_info[idx[0]].get("negative_directions", -1) != 0:
        return None
    stretch, unstable = [idx[0]], None
    for i in idx[1:]:
        if points_info[i].get("negative_directions", -1) != 0:
            unstable = points_info[i]["g"]
            break
        stretch.append(i)
    return {"g_last": points_info[stretch[-1]]["g"],
            "g_lowest": min(points_info[i]["g"] for i in stretch), "g_unstable": unstable}


class PreLoss(tuple):
    """(w vector, g) of the last stable state before the first loss of stability, with
    where the stability is lost (`at`: "fold", "bifurcation" or "subcritical_onset"; the
    bifurcation's `sector`) and the `primary` branch's profiles (boundary_profile) to tell
    a secondary branch from the primary one."""

    def __new__(cls, w, g, at=None, sector=None, primary=None):
        obj = super().__new__(cls, (w, g))
        obj.at, obj.sector, obj.primary = at, sector, primary
        return obj


def boundary_profile(problem, g: float, s: float = math.nan) -> tuple:
    """(g, s, Theta, x) of the free boundary of the state in problem.w (sorted by Theta;
    x the current positions, shape (n, 2)), the same on every rank."""
    c = problem.observables().curves()
    return (float(g), float(s), np.asarray(c.theta_free), np.asarray(c.x_free))


def _mirror(theta, x, half: bool):
    """The reflection about the y axis, Theta -> pi - Theta (x -> -x), of a profile, at the
    nodes theta."""
    t = np.pi - np.asarray(theta)
    if not half:
        t = (t + np.pi) % (2 * np.pi) - np.pi
    px = np.interp(t, theta, x[:, 0], period=None if half else 2 * np.pi)
    py = np.interp(t, theta, x[:, 1], period=None if half else 2 * np.pi)
    return np.stack([-px, py], axis=1)


def profile_distances(profile, primary, half: bool = True) -> tuple:
    """(to the primary, to its mirror image): the largest distance between the free
    boundary of `profile` and the primary branch's at the same g (linear in g between
    consecutive primary points; the nearest over every stretch of the primary that passes
    through that g, e.g. both sides of a fold); inf where none does."""
    g, _, theta, x = profile
    best, best_m = math.inf, math.inf
    for (ga, _, ta, xa), (gb, _, tb, xb) in zip(primary[:-1], primary[1:]):
        if not (min(ga, gb) <= g <= max(ga, gb)) or len(ta) != len(theta) or len(tb) != len(theta):
            continue
        t = 0.5 if gb == ga else (g - ga) / (gb - ga)
        xp = (1 - t) * xa + t * xb
        best = min(best, float(np.max(np.linalg.norm(x - xp, axis=1))))
        best_m = min(best_m, float(np.max(np.linalg.norm(x - _mirror(theta, xp, half), axis=1))))
    return best, best_m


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


# A switched branch whose first states are nearer than this fraction of their distance
# from the switch state to the primary branch (or its mirror image) at the same g is that
# branch again, not a secondary one.
SAME_BRANCH_RATIO = 0.2
# The switched branch's states compared with the primary (the first few, off the start).
COMPARE_STATES = 5


def follow_secondary(problem, study: BranchStudy, stability, recorder, log,
                     pre_loss) -> dict:
    """Switch from the last stable state before the loss of stability, pre_loss = (w
    vector, g; destroyed here; a PreLoss says where stability is lost), onto the branch
    bifurcating there, along the eigenvector of the eigenvalue about to cross zero (the
    sideband: localisation of the pattern), and follow it to study.secondary_stop_delta_r;
    recorder.point(state, obs, stab) at every point.

    Only a bifurcation of the symmetric sector has a secondary branch the half domain can
    follow: at a fold the critical direction is the branch's own tangent, at a subcritical
    onset the bifurcating branch is the primary itself (or its mirror image), and an
    antisymmetric mode breaks the symmetry about the axis; these are not switched.  A
    switched branch whose first states lie on the primary branch or its mirror image
    (profile_distances) is not accepted as a secondary branch.

    Returns {g_start, kind, accepted, m, eigenvalue, status, message, events, distances}:
    kind "secondary" (accepted), "primary", "mirror_image", "fold", "subcritical_onset"
    or "antisymmetric_bifurcation" (not accepted)."""
    w_vec, g0 = pre_loss
    at = getattr(pre_loss, "at", None) or "bifurcation"
    sector = getattr(pre_loss, "sector", None) or "symmetric"
    primary = getattr(pre_loss, "primary", None) or []
    out = {"g_start": g0, "kind": None, "accepted": False, "m": None, "eigenvalue": None,
           "status": "not_switched", "message": "", "events": [], "distances": None}
    if at in ("fold", "subcritical_onset") or sector == "antisymmetric":
        w_vec.destroy()
        kind = at if at != "bifurcation" else "antisymmetric_bifurcation"
        why = {"fold": "stability is lost at a fold: its critical direction is the branch's "
                       "own tangent, there is no secondary branch",
               "subcritical_onset": "stability is lost at a subcritical onset: the branch "
                                    "bifurcating there is the primary one (or its mirror "
                                    "image)",
               "antisymmetric_bifurcation": "the critical mode is antisymmetric about the "
                                            "axis: its branch needs the full disk"}[kind]
        out.update(kind=kind, message=why)
        if log:
            log(f"no secondary branch from g = {g0:.8g}: {why}")
        return out
    problem.set_vector(w_vec)
    problem.set_g(g0)
    start = boundary_profile(problem, g0)
    phi, lam, m = critical_direction(problem, stability, w_vec, g0)
    w_vec.destroy()
    if log:
        log(f"secondary branch from g = {g0:.8g} along the mode m = {m} "
            f"(eigenvalue {lam:.3e})")
    first = []

    class _Watch:
        """The recorder, keeping the free boundary of the first points off the start."""
        @staticmethod
        def point(state, obs, stab):
            if state.index >= 1 and len(first) < COMPARE_STATES:
                first.append(boundary_profile(problem, state.lam, state.s))
            recorder.point(state, obs, stab)

        @staticmethod
        def event(ev, k):
            recorder.event(ev, k)

    try:
        br = run_arclength(problem, replace(study, stop_delta_r=study.secondary_stop_delta_r,
                                            fold_return=None),
                           stability, _Watch, log, switch_from=(phi, SWITCH_AMPLITUDE))
    finally:
        phi.destroy()
    if br.data.get("pre_loss") is not None:
        br.data["pre_loss"][0].destroy()
    kind, dist = classify_switch(start, first, primary, problem.probe.half)
    out.update(kind=kind, accepted=kind == "secondary", m=m, eigenvalue=lam,
               status=br.status, message=br.message, events=br.data["events"],
               distances=dist)
    if log and kind != "secondary":
        log(f"the switched branch is the {kind.replace('_', ' ')} of the primary branch: "
            "not a secondary branch")
    return out


def classify_switch(start, first, primary, half: bool = True) -> tuple:
    """(kind, distances) of a switched branch from its first profiles `first` (after the
    switch state `start`) against the primary branch's profiles: "primary" or
    "mirror_image" when the last of them is within SAME_BRANCH_RATIO of its distance from
    the start to that branch at the same g, else "secondary"."""
    if not first or not primary:
        return "secondary", None
    last = first[-1]
    d_start = float(np.max(np.linalg.norm(last[3] - start[3], axis=1)))
    d_p, d_m = profile_distances(last, primary, half)
    dist = {"g": last[0], "from_start": d_start, "to_primary": d_p, "to_mirror": d_m}
    if d_start > 0 and d_p <= SAME_BRANCH_RATIO * d_start:
        return "primary", dist
    if d_start > 0 and d_m <= SAME_BRANCH_RATIO * d_start:
        return "mirror_image", dist
    return "secondary", dist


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

    def mismatch(self, mesh: str, ball: bool = False) -> str | None:
        """threshold_mismatch's sentence where this point lies too far from the Stroh
        threshold to be its mode on the mesh `mesh` describes (a mode the mesh does not
        resolve), else None."""
        return threshold_mismatch(self.g_c, self.m, self.g_cr_stroh, self.m_cr_stroh, mesh,
                                  wavenumber="l" if ball else "m")


def refuse_unresolved(radial, cp: CriticalPoint, why: str | None):
    """Where `why` (CriticalPoint.mismatch) says the mesh does not resolve the critical
    mode: free the radial problem and the eigenvector and raise ThresholdMismatchError,
    since an analysis from that point would be of a discrete artefact."""
    if why is not None:
        radial.destroy()
        cp.phi.destroy()
        raise ThresholdMismatchError(why)


def critical_point(params, om, element, model, th, petsc_options=None,
                   xtol: float = 1e-9) -> tuple:
    """(RadialProblem at the FE critical state, CriticalPoint): the root in g of the
    smallest Hessian eigenvalue on the polished radial path (bracketed around Stroh's
    g_cr), with its eigenvector scaled to largest |u_r| = 1 (positive) on the free boundary
    and the interface: on the free boundary for a surface mode, on the interface for an
    interface mode (scaled by its free-boundary u_r, an interface mode's amplitude would be
    hundreds of times the switch amplitude and the Koiter coefficients as large)."""
    # the ball's radial path is not polished (organoid.drivers.radial.POLISH_BALL)
    kw = {"polish": POLISH_BALL} if model.geometry is BALL else {}
    problem = RadialProblem(params, om, element, model=model, petsc_options=petsc_options,
                            **kw)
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
                            petsc_options=petsc_options, terms=problem.problem.terms())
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
    ball = model.geometry is BALL
    th = stroh_threshold(params, model)
    om = build_mesh(params.alpha_R, resolution, mesh_kind, resolve_mode=th.m_cr,
                    geometry=model.geometry.name)
    problem, cp = critical_point(params, om, element, model, th, petsc_options)
    refuse_unresolved(problem, cp, cp.mismatch(f"{mesh_kind} {resolution}", ball))
    try:
        out = koiter_analysis(problem, cp, petsc_options)
    finally:
        problem.destroy()
        cp.phi.destroy()
    out.update({**params.as_dict(), "model": model.as_dict(), "element": element,
                "resolution": resolution, "mesh_kind": mesh_kind,
                "dofs": problem.disc.n_dofs})
    if ball:  # the wavenumber is the degree l of P_l(cos Theta), within axisymmetric modes
        out.update({"geometry": "sphere", "l": out.pop("m"), "l_cr_stroh": out.pop("m_cr_stroh"),
                    "perturbations": "axisymmetric"})
    return out


__all__ = ["BranchStudy", "koiter_at_threshold", "run_arclength",
           "follow_secondary", "classify_events", "classify_switch", "profile_distances",
           "PreLoss", "SWITCH_AMPLITUDE", "critical_point", "refuse_unresolved",
           "koiter_analysis", "CriticalPoint", "CONTINUATIONS", "CONTACT_MODES"]
