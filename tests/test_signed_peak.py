"""The scale and sign of a mode (organoid.fem.observables.signed_peak): the largest modulus,
with the sign of the first peak tied for it, so that round-off between tied peaks never
flips the mode (and the branch switched along it onto its mirror image)."""
import math

import numpy as np
import pytest


@pytest.mark.parametrize("m", [3, 7, 8])
@pytest.mark.parametrize("noise", [-1e-12, 1e-12])
def test_sign_of_the_first_tied_peak(m, noise):
    from organoid.fem.observables import signed_peak
    theta = np.linspace(0.0, math.pi, 8 * m + 1)   # a grid with the pattern's symmetry
    u = np.cos(m * theta)
    # round-off that makes the last peak (at pi, sign (-1)^m) the plain argmax
    u[-1] *= 1.0 + abs(noise)
    u[0] *= 1.0 - abs(noise)
    assert int(np.argmax(np.abs(u))) == len(u) - 1
    assert signed_peak(u) == pytest.approx(1.0, abs=1e-11)       # the peak at Theta = 0
    assert signed_peak(-u) == pytest.approx(-1.0, abs=1e-11)


def test_a_single_peak_keeps_its_sign():
    from organoid.fem.observables import signed_peak
    u = np.array([0.1, -0.3, 0.9, -2.0, 0.5])
    assert signed_peak(u) == -2.0
    assert signed_peak(np.array([])) == 0.0


@pytest.mark.parametrize("m", [4, 5])
def test_ridge_and_furrow_are_the_first_tied_ones(m):
    """A pattern's ridges (furrows) equal to round-off: the first by Theta, whichever
    round-off makes the plain argmax (argmin); a ridge higher by more than the tie is it."""
    from organoid.fem.observables import first_extreme
    theta = np.linspace(0.0, math.pi, 8 * m + 1)
    r = 1.0 + 1e-3 * np.cos(m * theta)
    ridges = np.flatnonzero(np.isclose(np.cos(m * theta), 1.0))
    r[ridges[-1]] += 1e-15                          # round-off favouring the last ridge
    assert int(np.argmax(r)) == ridges[-1]
    assert first_extreme(r) == ridges[0] == 0
    furrows = np.flatnonzero(np.isclose(np.cos(m * theta), -1.0))
    r[furrows[-1]] -= 1e-15
    assert first_extreme(-r) == furrows[0]
    r[ridges[-1]] += 1e-6                           # a real difference: that ridge
    assert first_extreme(r) == ridges[-1]
