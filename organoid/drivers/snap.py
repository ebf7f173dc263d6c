"""After the snap (`organoid postbuckle --after-snap`): where a followed branch loses its
stability, the organoid cannot stay on it as g grows.  From the last stable state before
the loss (at a subcritical onset: the critical radial state) the growth is raised just past
the loss, to g_snap, and the energy is minimised at that fixed g (organoid.numerics.descent:
never an energy increase, pushes off saddles along a negative eigenvector) until a stable
state is reached: the state the organoid snaps to.  That landed state is then followed by
arclength with stability both ways: growing g (rows of branch LANDED_UP) and decreasing g
(branch LANDED_DOWN) until it loses stability in its turn (where the organoid snaps back:
the lower end of the hysteresis loop) or comes back by the fold return.  On the full disk
both hold the pattern's phase (the arclength's phase condition): without it the path can
slide around the circle along the rotation the mesh nearly keeps, instead of going on in
g (branches.<way>.phase: the largest force that held it).

Returns a dict for run.json: g_snap, the descent (steps, energy drop, status), the landed
state (stable, negative_directions, delta_r, energy, m_dominant, sulci), the two followed
branches (status, events, g_range) and the hysteresis loop {g_up: g_snap, g_loss, g_down:
where the landed branch loses stability going down (None: not within the run), overlap
(g_down below g_loss), width g_loss - g_down where it is (else None), g_stable_to: the
lowest g the landed branch was followed to without losing stability (when g_down is None),
g_unstable_at: the first state past it not stable where no event marks the end (else None),
g_radial: where it passes through the radial state instead (no loop), down_status}.
The descent's steps (not equilibria) go to OUT/snap_descent.csv, never into
observables.csv.

On the half domain a descent that lands on a state unstable in the antisymmetric sector
goes on on the full disk (organoid.drivers.landing.settle); the landed state is then
followed there, and the record says so (domain "disk", carried: the descent step where
the state was carried over).  Energies on the full disk are the whole disk's, twice a
half domain's for a state symmetric about the axis.
"""
from __future__ import annotations

from contextlib import nullcontext
from dataclasses import dataclass, replace

from ..fem.observables import CSV_COLUMNS
from ..fem.output import CsvLog
from ..numerics.descent import DescentOptions
from .branch import run_arclength
from .landing import landed_state, polish, settle, touching
from .rows import state_row

LANDED_UP, LANDED_DOWN = 2, 3
# going up in g the landed state is followed to study.secondary_stop_delta_r, and at least
# this far past its own delta_r (a landing deeper than that stop is followed too)
LANDED_UP_DELTA_R = 0.05
# A fold of the landed branch going down at a delta_r below this fraction of the landed
# state's is the branch passing through the radial state (|delta_r| turns there): the
# landed state lies on a wrinkle that grows continuously from its onset, and going down it
# returns to the radial state without a jump: no hysteresis loop
RADIAL_FRACTION = 1e-3
# So is an end (fold or loss of stability) at a delta_r below ONSET_FRACTION of the landed
# state's within ONSET_G_TOL (g_c - 1) of the radial state's critical point g_c: the branch
# has come down to the onset of its wrinkle, where the amplitude is too small for a jump
ONSET_FRACTION = 0.05
ONSET_G_TOL = 1e-4


@dataclass(frozen=True)
class SnapOptions:
    """g_snap = g_loss + dg (dg relative to g_loss - 1, so that it scales with the growth
    that built the stress; at least dg_min): close enough that the unstable continuation of
    a branch past a bifurcation still exists there (the fold of the smooth wrinkle can be
    a few 1e-3 above), so that the descent starts from an equilibrium; the descent's
    options."""
    dg: float = 1e-3
    dg_min: float = 1e-4
    descent: DescentOptions = DescentOptions()

    def g_snap(self, g_loss: float) -> float:
        return g_loss + max(self.dg_min, self.dg * (g_loss - 1.0))


def after_snap(problem, study, stability, recorder, w_vec, g_loss: float, at: str,
               options: SnapOptions = SnapOptions(), out=None, log=None,
               full_disk=None, g_c: float | None = None) -> dict:
    """Snap from the state w_vec (a PETSc Vec of problem.w's space, not destroyed here)
    that loses stability at g_loss (`at`: how: fold, bifurcation, subcritical_onset) and
    follow the landed state both ways; recorder.point(...) receives the followed states
    with recorder.branch set to LANDED_UP / LANDED_DOWN (recorder.on(problem, stability)
    while they are on the full disk).  stability: the problem's StateStability (both
    sectors); full_disk: settle's (None: a landing unstable in the antisymmetric sector is
    not carried over); g_c: the radial state's critical point (hysteresis; None: unknown)."""
    g_snap = options.g_snap(g_loss)
    if at == "subcritical_onset":  # the radial state, unstable past the critical point
        problem.set_radial(g_snap)
    else:
        problem.set_vector(w_vec)
        problem.set_g(g_snap)
    polished = polish(problem)
    rows = []
    csv = CsvLog(out / "snap_descent.csv", CSV_COLUMNS, problem.comm) if out else None

    def monitor_for(prob, stab, offset):
        evaluator = prob.observables()

        def monitor(pt):
            k = pt.index + offset
            obs = evaluator.evaluate(g_snap)
            row = state_row(obs, stab.at((("descent", k), g_snap)), pt.iterations,
                            pt.wall_time, k, branch=-1)
            rows.append(row)
            if csv is not None:
                csv.write(row)
        return monitor

    def stop(pt):
        return study.contact != "ipc" and touching(rows[-1])

    info = {"g_loss": g_loss, "at": at, "g_snap": g_snap, "g_c": g_c,
            "start_polished": polished,
            "landed": None, "descent_newton_linesearch": options.descent.newton.linesearch,
            "branches": {}, "hysteresis": None}
    if log:
        log(f"after the snap: descent at g = {g_snap:.8g} from the state losing stability "
            f"at g = {g_loss:.8g} ({at})")
    try:
        descent, problem, stability, carried = settle(
            problem, stability, options.descent, monitor_for, rows, stop=stop, log=log,
            full_disk=full_disk, feasible=polished)
    finally:
        if csv is not None:
            csv.close()
    try:
        return _landed(info, problem, stability, descent, carried, rows, study, recorder,
                       g_snap, log)
    finally:
        if carried is not None:
            stability.destroy()


def _landed(info, problem, stability, descent, carried, rows, study, recorder, g_snap,
            log) -> dict:
    """after_snap's record of the descent's end, and the landed state followed both ways
    (on the full disk if the descent was carried there)."""
    energies = [p.data["energy"] for p in descent.points]
    last = rows[-1]
    landed_stable = descent.status == "completed" and last.get("stable") == 1
    info["descent"] = {"status": "contact" if descent.status == "stopped" else descent.status,
                       "message": descent.message, "steps": len(rows) - 1,
                       "energy_start": (carried or {}).get("energy_start", energies[0]),
                       "energy_end": energies[-1]}
    # landed: a descent that ran its course to a state stable on the full disk
    info["landed"] = {**landed_state(last, energies[-1], problem.observables().curves(),
                                     problem.probe.half),
                      "stable": landed_stable}
    if carried is not None:
        info["descent"]["carried"] = carried
        info["landed"]["domain"] = info["domain"] = "disk"
    if not landed_stable:
        if log:
            log(f"after the snap: the descent ended without a stable state "
                f"({info['descent']['status']}): the landed state is not followed")
        return info
    landed = problem.vector().copy()
    # going down delta_r shrinks: that branch ends where it loses stability, by the fold
    # return or at g = 1, never at a delta_r stop
    stops = {LANDED_UP: max(study.secondary_stop_delta_r, last["delta_r"] + LANDED_UP_DELTA_R),
             LANDED_DOWN: None}
    on_disk = recorder.on(problem, stability) if carried is not None else nullcontext()
    try:
        with on_disk:
            for branch_id, direction in ((LANDED_UP, +1), (LANDED_DOWN, -1)):
                problem.set_vector(landed)
                problem.set_g(g_snap)
                recorder.branch = branch_id
                recorder.restart_clock()
                sub = replace(study, stop_delta_r=stops[branch_id], stop_at_loss=True)
                br = run_arclength(problem, sub, stability, recorder, log,
                                   direction=direction, phase=True)
                if br.data.get("pre_loss") is not None:
                    br.data["pre_loss"][0].destroy()
                lams = [p.lam for p in br.points]
                info["branches"]["up" if direction > 0 else "down"] = {
                    "branch": branch_id, "status": br.status, "message": br.message,
                    "events": br.data.get("events", []),
                    "kinks": [list(k) for k in br.data.get("kinks", [])],
                    "g_range": [min(lams), max(lams)] if lams else None,
                    "stable_stretch": br.data.get("stable_stretch"),
                    "phase": br.data.get("phase")}
    finally:
        landed.destroy()
        recorder.branch = 0
    info["hysteresis"] = hysteresis(info["branches"]["down"], g_snap, last["delta_r"],
                                    info.get("g_c"), info.get("g_loss"))
    return info


def hysteresis(down: dict, g_snap: float, delta_r: float, g_c: float | None = None,
               g_loss: float | None = None) -> dict:
    """The loop of a landed state (at g_snap, delta_r) from its branch followed down: g_down
    where it loses stability or folds (the organoid jumps back there).  The loop spans
    [g_down, g_loss], where both the state before the snap and the landed one are stable:
    width g_loss - g_down, with g_loss where the organoid snapped (None: g_snap), not the
    g_snap just past it that the descent ran at.  A branch followed down that loses its
    stability at or above g_loss (overlap False: it is stable only where the state before
    the snap is not) makes no loop (width None).  Without an end, g_stable_to, the lowest g
    it was followed to stable (a bound of the loop, not its end; from the branch's leading
    stable stretch when it records one, so that a branch ending on unstable states no
    event marks is not read as stable there),
    and g_unstable_at, the first state past that stretch not stable (None: the run ended
    stable), between which the unmarked end lies; g_radial where it passes through the
    radial state instead, or ends at the onset g_c of its wrinkle (no loop:
    RADIAL_FRACTION, ONSET_FRACTION); g_turn where the path turned back
    along the pattern's rotation (a rotation_turn, no end: past it the run retraces the
    states before it)."""
    # past a turn along the rotation the path is the branch followed up again: its events
    # are not the loop's, and what it meets there brackets no end of the loop
    events, turn = [], None
    for e in down["events"]:
        if e["type"] == "rotation_turn":
            turn = e["g"]
            break
        events.append(e)
    end = next((e for e in events if e["type"] in ("stability_lost", "fold")), None)
    radial = end is not None and (
        (end["type"] == "fold" and abs(end["delta_r"]) < RADIAL_FRACTION * abs(delta_r))
        or (g_c is not None and abs(end["delta_r"]) < ONSET_FRACTION * abs(delta_r)
            and abs(end["g"] - g_c) <= ONSET_G_TOL * (g_c - 1.0)))
    g_down = None if end is None or radial else end["g"]
    top = g_snap if g_loss is None else g_loss
    overlap = None if g_down is None else g_down < top
    stretch = down.get("stable_stretch")
    bound = unstable = None
    if end is None and stretch is not None:
        bound = stretch.get("g_lowest", stretch["g_last"])
        if turn is None:
            unstable = stretch["g_unstable"]
        else:   # the turn itself, located between points, is the lowest g reached stable
            bound = min(bound, turn)
    elif end is None and down["g_range"] and "stable_stretch" not in down:
        bound = down["g_range"][0]
    return {"g_up": g_snap, "g_loss": top, "g_down": g_down, "overlap": overlap,
            "width": top - g_down if overlap else None,
            "g_stable_to": bound, "g_unstable_at": unstable,
            "g_radial": end["g"] if radial else None,
            "g_turn": turn,
            "down_status": down["status"]}


__all__ = ["SnapOptions", "after_snap", "hysteresis", "LANDED_UP", "LANDED_DOWN",
           "RADIAL_FRACTION", "ONSET_FRACTION", "ONSET_G_TOL"]
