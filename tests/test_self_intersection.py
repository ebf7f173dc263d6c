"""The self-intersection flag of the deformed free boundary (observables.self_contact) on a
half domain: the boundary closed with its mirror image, the nodes on the symmetry axis
once.  Closed with those nodes twice, their round-off off the axis (y ~ 1e-16) and its
mirror image cross: every state of a run was flagged."""
import math

import numpy as np


def _half_circle(n=40, y_axis=-1e-16):
    th = np.linspace(0.0, math.pi, n + 1)
    x = np.column_stack([np.cos(th), np.sin(th)])
    x[0, 1] = x[-1, 1] = y_axis
    return x


def test_round_off_on_the_axis_is_no_crossing():
    from organoid.fem.observables import close_free_boundary, self_intersects
    x = _half_circle()
    twice = np.vstack([x, x[::-1] * np.array([1.0, -1.0])])
    assert self_intersects(twice)                          # the premise: a false crossing
    assert not self_intersects(close_free_boundary(x, full=False))
    assert not self_intersects(close_free_boundary(_half_circle(y_axis=1e-16), False))


def test_a_furrow_through_the_axis_crosses():
    from organoid.fem.observables import close_free_boundary, self_intersects
    x = _half_circle(y_axis=0.0)
    # the node next to Theta = 0 pushed below the axis: the surface crosses its mirror image
    x[1, 1] = -0.05
    assert self_intersects(close_free_boundary(x, full=False))


def test_full_disk_polyline_is_taken_as_it_is():
    from organoid.fem.observables import close_free_boundary, self_intersects
    th = np.linspace(0.0, 2 * math.pi, 80, endpoint=False)
    circle = np.column_stack([np.cos(th), np.sin(th)])
    assert close_free_boundary(circle, full=True) is circle
    assert not self_intersects(circle)
    eight = np.column_stack([np.sin(2 * th), np.sin(th)])   # a figure eight
    assert self_intersects(eight)
