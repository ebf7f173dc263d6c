"""organoid.numerics.roots on functions with known roots: within xtol, fewer evaluations
than Brent's method to the same tolerance, and the errors it raises."""
from __future__ import annotations

import math

import pytest
from scipy.optimize import brentq

from organoid.numerics.roots import RootError, bracketed_secant

CASES = [  # f, bracket, root
    (lambda x: 2.0 - x * x, (1.0, 2.0), math.sqrt(2.0)),
    (lambda x: math.exp(-x) - 0.2, (0.0, 5.0), math.log(5.0)),
    (lambda x: (x - 1.3) ** 3 + 0.1 * (x - 1.3), (1.0, 2.0), 1.3),
    (lambda x: math.tanh(4 * (x - 2.1)), (1.9, 2.2), 2.1),
]


def _counted(f):
    calls = []

    def g(x):
        calls.append(x)
        return f(x)
    return g, calls


@pytest.mark.parametrize("f, bracket, root", CASES)
@pytest.mark.parametrize("xtol", [1e-6, 1e-9])
def test_the_root_is_found_within_xtol(f, bracket, root, xtol):
    a, b = bracket
    g, calls = _counted(f)
    x, fx, n = bracketed_secant(g, a, f(a), b, f(b), xtol)
    assert abs(x - root) < xtol and fx == f(x) and n == len(calls)
    assert all(min(a, b) < c < max(a, b) for c in calls)


def test_a_smooth_function_costs_fewer_evaluations_than_brent():
    # a threshold-like function: an eigenvalue linear in g with a small curvature,
    # bracketed narrowly around its root
    def f(g):
        return -0.8 * (g - 2.1604) + 0.3 * (g - 2.1604) ** 2
    a, b = 2.156, 2.165
    g, calls = _counted(f)
    bracketed_secant(g, a, f(a), b, f(b), 1e-6)
    h, brent_calls = _counted(f)
    brentq(h, a, b, xtol=1e-6)
    assert len(calls) < len(brent_calls) - 2  # brentq evaluates both ends itself


def test_no_sign_change_and_no_convergence_raise():
    with pytest.raises(ValueError):
        bracketed_secant(lambda x: x, 1.0, 1.0, 2.0, 2.0, 1e-6)
    # a jump, not a root: the bracket shrinks only as fast as regula falsi allows
    with pytest.raises(RootError):
        bracketed_secant(lambda x: 1.0 if x < 0.3 else -1e-3, 0.0, 1.0, 1.0, -1e-3, 1e-12,
                         max_it=5)


def test_a_steep_end_does_not_hold_the_bracket():
    """f = exp(20 x) - 2 on [0, 1] (root ln 2 / 20): f(1) = 5e8 makes every secant and
    regula falsi step from the far end land next to x = 0, so without a safeguard the
    bracket barely shrinks and the root is not reached in the evaluations allowed.  With
    the bisection where the bracket has not halved in two steps it is found to xtol."""
    from organoid.numerics.roots import bracketed_secant

    def f(x):
        return math.exp(20 * x) - 2
    x, _, its = bracketed_secant(f, 0.0, f(0.0), 1.0, f(1.0), 1e-10)
    assert abs(x - math.log(2) / 20) < 1e-10
    assert its <= 2 * math.ceil(math.log2(1.0 / 1e-10))
