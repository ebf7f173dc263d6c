"""What a descent at fixed g needs to know of the organoid: its start polished by Newton,
the metric of its proximal steps, the size of a push, whether the free boundary touches
itself (without contact mechanics, where the descent has to stop), the state it lands
on (its number of sulci), and (`settle`) the full disk, where a half-disk descent lands on
a state unstable in the antisymmetric sector."""
from __future__ import annotations

import math

import numpy as np
import ufl

from ..fem.energy import BULK_DEGREE, kinematics
from ..fem.observables import furrow_angles
from ..numerics.descent import DescentOptions, descend
from ..numerics.newton import ConvergenceError, NewtonOptions
from .states import reflect_state


# the relative energy rise a line-searched polish may have (round-off): the descent's own
ENERGY_TOL = DescentOptions.energy_tol


def polish(problem, log=None) -> bool:
    """Newton at the fixed g from the state in problem.w (the radial state past the
    threshold, the unstable continuation of a branch past a bifurcation, a state carried
    onto a refined mesh): full steps first, then, where they diverge, with a backtracking
    line search on the residual (a carried state whose full steps overshoot).  That
    search knows neither contact nor energy: its equilibrium is kept only if its free
    boundary does not cross itself and its energy is not above the start's (a search that
    climbs to another equilibrium, a saddle above the start, is no polish of it, and a
    descent never raises the energy).  Where neither serves (past a fold there is no
    equilibrium nearby) w is put back as it was and the descent starts from there; False
    then."""
    backup = problem.vector().copy()
    energy = problem.observables().total_energy
    e_start = None
    reasons = []
    try:
        for options in (None, NewtonOptions(linesearch="bt")):
            if options is not None:  # w is the start again: its energy, for the check
                e_start = energy()
            solver = problem.newton(options)
            try:
                solver.solve()
                if options is None:
                    return True
                if crosses_itself(problem):
                    reasons.append("the line-searched one crosses the free boundary")
                elif (rise := energy() - e_start) > ENERGY_TOL * max(1.0, abs(e_start)):
                    reasons.append(f"the line-searched one lies above the start by "
                                   f"{rise:.3e} in energy")
                else:
                    return True
            except ConvergenceError as e:
                reasons.append(e.reason)
            finally:
                solver.destroy()
            problem.set_vector(backup)
        if log:
            log(f"the start at g = {problem.g:g} is not an equilibrium "
                f"({', '.join(reasons)}): descending from it as it is")
        return False
    finally:
        backup.destroy()


def crosses_itself(problem) -> bool:
    """The free boundary of the state in problem.w (closed with its mirror image on a half
    domain) intersects itself (ObservableEvaluator.contact's self_contact)."""
    ev = problem.observables()
    return bool(ev.contact(ev.curves())[1])


def push_scale(probe):
    """scale(x) of the descent's pushes: the signed largest radial displacement of x on the
    free boundary and the interface (BoundaryProbe.signed_peak_ur)."""
    return lambda x: probe.signed_peak_ur(probe.displacement_p2(x))


def displacement_metric(om):
    """d(w, w_k) = int |u - u_k|^2 dV: the metric of the proximal steps."""
    dx = ufl.Measure("dx", domain=om.mesh, metadata={"quadrature_degree": BULK_DEGREE})

    def metric(w, w_k):
        u, _ = ufl.split(w)
        u_k, _ = ufl.split(w_k)
        _, J, _ = kinematics(u, om)
        return ufl.inner(u - u_k, u - u_k) * abs(ufl.det(J)) * dx
    return metric


def sulci(curves, half: bool) -> int:
    """Furrows around the whole circle: on a half domain a furrow inside (0, pi) has a
    mirror image, one on the symmetry axis does not."""
    t = furrow_angles(curves.theta_free, curves.r_free, periodic=not half)
    if not half:
        return int(len(t))
    on_axis = np.sum((t < 1e-9) | (t > math.pi - 1e-9))
    return int(2 * (len(t) - on_axis) + on_axis)


def touching(row: dict) -> bool:
    """The free boundary of the state of `row` (an observables row) touches itself or its
    mirror image across the axis."""
    gap = row.get("contact_gap")
    return bool(row.get("self_contact")) or (gap is not None and gap == gap and gap < 0)


def landed_state(row: dict, energy: float, curves, half: bool) -> dict:
    """The state a descent ended on, from its observables row, its energy and its free
    boundary curves (ObservableEvaluator.curves)."""
    return {"stable": bool(row.get("stable") == 1),
            "negative_directions": row.get("negative_directions"),
            "delta_r": row["delta_r"], "energy": energy, "sulci": sulci(curves, half),
            "m_dominant": row.get("m_dominant"),
            "contact_pairs": row.get("contact_pairs"), "min_distance": row.get("min_distance"),
            "self_contact": row.get("self_contact"),
            "thickness_ridge": row.get("thickness_ridge"),
            "thickness_furrow": row.get("thickness_furrow")}


def antisymmetric_unstable(row: dict) -> int:
    """The unstable directions of an observables row in the antisymmetric sector of a half
    domain (0: none, or not computed)."""
    n = row.get("negative_directions_antisymmetric")
    return int(n) if n is not None and n == n and n != "" and int(n) > 0 else 0


def settle(problem, stability, options, monitor_for, rows: list, *, stop=None, log=None,
           full_disk=None, feasible=True):
    """Descend (organoid.numerics.descent) from the state in problem.w, at its g, to a
    stable state.  stability: the problem's StateStability; monitor_for(problem,
    stability, offset) -> the descent's monitor on that problem, which appends the row of
    each accepted step (index + offset) to `rows`; stop(point) and feasible as descend's
    (False: a start that `polish` did not make an equilibrium).

    On a half domain the descent sees the symmetric sector only: a state it lands on can
    be unstable in the antisymmetric one, along directions that break the symmetry about
    the axis and that no state of the half domain can follow.  There, with full_disk
    (() -> (problem, StateStability) of the same model on the full disk, or None: not
    possible), the landed state and its mirror image are carried onto the full disk
    (organoid.drivers.states.reflect_state) and the descent goes on there, pushed along
    the full disk's negative directions, its start not recorded again.

    Returns (branch, problem, stability, carried): the last descent's Branch, the problem
    and stability it ran on (the caller destroys a full-disk StateStability), and carried =
    {step: the row at which the state was carried onto the full disk, antisymmetric: its
    unstable directions there, energy_start and energy_half: the half-domain descent's
    first and last energies} or None."""
    branch = descend(problem.continuation_problem(), displacement_metric(problem.om),
                     stability.descent_stability(), options, scale=push_scale(problem.probe),
                     feasible=feasible, monitors=[monitor_for(problem, stability, 0)],
                     stop=stop, log=log)
    anti = antisymmetric_unstable(rows[-1]) if rows else 0
    if branch.status != "completed" or not anti or full_disk is None:
        return branch, problem, stability, None
    step = len(rows) - 1
    if log:
        log(f"the state landed on is unstable in {anti} antisymmetric direction"
            f"{'' if anti == 1 else 's'}: carried onto the full disk, where the descent "
            "goes on")
    first = branch
    disk, disk_stability = full_disk()
    reflect_state(problem.w, disk.w)
    disk.set_g(problem.g)
    monitor = monitor_for(disk, disk_stability, step)

    def after_start(pt):
        if pt.index > 0:  # the start is the half's landed state, a row already
            monitor(pt)
    branch = descend(disk.continuation_problem(), displacement_metric(disk.om),
                     disk_stability.descent_stability(), options,
                     scale=push_scale(disk.probe), monitors=[after_start], stop=stop, log=log)
    return branch, disk, disk_stability, {"step": step, "antisymmetric": anti,
                                          "energy_start": first.points[0].data["energy"],
                                          "energy_half": first.points[-1].data["energy"]}


__all__ = ["polish", "displacement_metric", "push_scale", "sulci", "touching",
           "landed_state", "settle", "antisymmetric_unstable"]
