"""What a descent at fixed g needs to know of the organoid: its start polished by Newton,
the metric of its proximal steps, the size of a push, whether the free boundary touches
itself (without contact mechanics, where the descent has to stop), and the state it lands
on (its number of sulci)."""
from __future__ import annotations

import math

import numpy as np
import ufl

from ..fem.energy import BULK_DEGREE, kinematics
from ..fem.observables import furrow_angles
from ..numerics.newton import ConvergenceError


def polish(problem, log=None) -> bool:
    """Newton at the fixed g from the state in problem.w (the radial state past the
    threshold, the unstable continuation of a branch past a bifurcation).  Where it does
    not converge (past a fold there is no equilibrium nearby) w is put back as it was and
    the descent starts from there; False then."""
    backup = problem.vector().copy()
    solver = problem.newton()
    try:
        solver.solve()
        return True
    except ConvergenceError as e:
        problem.set_vector(backup)
        if log:
            log(f"the start at g = {problem.g:g} is not an equilibrium ({e.reason}): "
                "descending from it as it is")
        return False
    finally:
        solver.destroy()
        backup.destroy()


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


__all__ = ["polish", "displacement_metric", "push_scale", "sulci", "touching",
           "landed_state"]
