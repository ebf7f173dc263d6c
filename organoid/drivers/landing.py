"""What a descent at fixed g needs to know of the organoid: the metric of its proximal
steps, the number of sulci of the state it lands on, and whether the free boundary touches
itself (without contact mechanics, where the descent has to stop)."""
from __future__ import annotations

import math

import numpy as np
import ufl

from ..fem.energy import BULK_DEGREE, kinematics
from ..fem.observables import furrow_angles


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


__all__ = ["displacement_metric", "sulci", "touching"]
