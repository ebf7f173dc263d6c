"""Root finding for expensive scalar functions (each value an eigen-solve).

`bracketed_secant(f, a, fa, b, fb, xtol)`: the root of f in [a, b] (fa fb < 0) by secant
steps through the two latest points, each kept inside the current bracket (else the
regula falsi step of the bracket; a bisection where the bracket has not halved in two
steps, so that a kink or a jump of f cannot hold one end for ever).  It stops at the first
evaluated point whose next secant correction is smaller than xtol, and returns that
point: near a simple root of a smooth f the correction is the error to leading order, so
the returned point is within xtol of the root without the closing step of width xtol that
bracketing methods (Brent) spend to prove it.
"""
from __future__ import annotations

import math


class RootError(RuntimeError):
    """The root finder did not converge within its evaluations."""


def bracketed_secant(f, a: float, fa: float, b: float, fb: float, xtol: float,
                     max_it: int = 60):
    """(x, f(x), evaluations) with x within xtol of the root (module docstring)."""
    if not fa * fb < 0:
        raise ValueError(f"no sign change in [{a:g}, {b:g}] ({fa:g}, {fb:g})")
    lo, flo, hi, fhi = a, fa, b, fb
    x0, f0, x1, f1 = (a, fa, b, fb) if abs(fa) >= abs(fb) else (b, fb, a, fa)
    widths = [math.inf, math.inf]  # the bracket's width before each step
    for it in range(1, max_it + 1):
        x = x1 - f1 * (x1 - x0) / (f1 - f0) if f1 != f0 else math.nan
        if not min(lo, hi) < x < max(lo, hi):
            x = (lo * fhi - hi * flo) / (fhi - flo)
        if abs(hi - lo) > 0.5 * widths[-2]:
            # the bracket has not halved in two steps (one end kept, as regula falsi does
            # near a kink or a jump of f): bisect
            x = 0.5 * (lo + hi)
        widths.append(abs(hi - lo))
        fx = f(x)
        if fx == 0.0:
            return x, fx, it
        if (fx > 0) == (flo > 0):
            lo, flo = x, fx
        else:
            hi, fhi = x, fx
        x0, f0, x1, f1 = x1, f1, x, fx
        correction = f1 * (x1 - x0) / (f1 - f0) if f1 != f0 else math.inf
        if abs(correction) < xtol and min(lo, hi) <= x1 - correction <= max(lo, hi):
            return x1, f1, it
        if abs(hi - lo) < xtol:
            return x1, f1, it
    raise RootError(f"no root within {xtol:g} after {max_it} evaluations "
                    f"(bracket [{min(lo, hi):.10g}, {max(lo, hi):.10g}])")
