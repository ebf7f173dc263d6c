"""The FE threshold (organoid.drivers.radial.fe_threshold) is the first root of the lowest
eigenvalue, also where many modes cross zero close together and the lowest falls below the
shift-and-invert target, out of the eigen-solve's sight (the inertia of its factor counts
it).  A synthetic spectrum with a known answer stands in for the organoid's."""
from types import SimpleNamespace

import pytest

TARGET = -1e-2
# (g at which the mode's eigenvalue crosses zero, slope -d lambda/dg, wavenumber)
MODES = [(2.0, 50.0, 50), (2.0015, 0.5, 46), (2.5, 0.0, 10)]


def _eigenvalues(g):
    return [(s * (g0 - g) if s else 0.02, m) for g0, s, m in MODES]


class _Stability:
    target = TARGET

    def __init__(self):
        self.g = None

    def target_inertia(self):
        return SimpleNamespace(unstable=sum(lam < TARGET for lam, _ in _eigenvalues(self.g)))


def _problem():
    geometry = SimpleNamespace(name="disk")
    return SimpleNamespace(params=None, element="P2-P1", stability=_Stability(),
                           om=SimpleNamespace(spec=SimpleNamespace(resolution="synthetic",
                                                                   kind="polar")),
                           disc=SimpleNamespace(n_dofs=0),
                           model=SimpleNamespace(geometry=geometry))


def _spectrum_at(problem, g, nev=None):
    """What shift-and-invert at the target returns: the nev eigenvalues nearest it."""
    from organoid.numerics.stability import Eigenpair, Spectrum
    problem.stability.g = g
    near = sorted(_eigenvalues(g), key=lambda t: abs(t[0] - TARGET))[:nev or 2]
    pairs = sorted((Eigenpair(eigenvalue=lam, m=m, purity=1.0) for lam, m in near),
                   key=lambda p: p.eigenvalue)
    return Spectrum(g=g, pairs=tuple(pairs))


def test_the_threshold_is_the_first_crossing(monkeypatch):
    from organoid.drivers import radial
    monkeypatch.setattr(radial, "spectrum_at", _spectrum_at)
    # at the bracket's upper end the m = 50 eigenvalue is far below the target and the two
    # nearest it are m = 46's (slightly negative) and m = 10's: the smallest found crosses
    # zero at 2.0015, the lowest at 2.0
    upper = _spectrum_at(_problem(), 2.005, 2)
    assert [p.m for p in upper.pairs] == [46, 10] and upper.pairs[0].eigenvalue < 0
    fe = radial.fe_threshold(_problem(), 2.001, xtol=1e-9)
    assert fe.g_cr == pytest.approx(2.0, abs=1e-8)
    assert fe.m_cr == 50
