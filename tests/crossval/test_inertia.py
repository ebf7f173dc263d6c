"""Inertia of the saddle-point Hessian along the radial base path vs the Stroh mode count.

For g = 1 .. 2.6 (step 0.02) the negative Hessian directions beyond the pressure unknowns
(MUMPS LDL^T inertia; Haynsworth) must equal the number of Stroh modes m >= 2 with g_m < g
(organoid.stroh, computed in the test), up to the FE threshold error TOL:

  upper bound (spurious modes): n_fe <= #{m : g_m < g (1 + TOL)}        -- must never fail
  lower bound (resolved modes): n_fe >= #{m <= m_res : g_m < g (1 - TOL)}

m_res is the largest wavenumber with >= 6 cells per wavelength along the free boundary
(StabilityProblem.resolved_modes; with 4 cells per wavelength the default mesh at (0.9, 0.5)
misses one mode at g = 2.52, 46 vs 47: discretisation error of m ~ 45, not a spurious mode).
Above the interface-instability limit (g_m -> g_inf ~ 2.5 as m -> infinity, measured in
the Stroh table) the continuum has infinitely many unstable modes and the mesh resolves only
part of them: there the FE count is below the Stroh count, which is expected.
"""
import pytest

pytestmark = pytest.mark.fem

TOL = 5e-3
POINTS = [(0.9, 0.5), (0.95, 1.5)]  # surface regime; interface regime


def check_rows(rows):
    """(spurious rows, unresolved rows) of an inertia path."""
    spurious = [r for r in rows if r["unstable_fe"] > r["unstable_stroh_hi"]]
    missing = [r for r in rows if r["unstable_fe"] < r["unstable_stroh_lo_resolved"]]
    return spurious, missing


def test_inertia_short_path_coarse():
    """Quick version (default `make test`): coarse mesh, through the first crossings."""
    from organoid.drivers.radial import g_path, inertia_path
    from organoid.params import Params
    rows = inertia_path(Params(0.9, 0.5), g_path(2.1, 2.3, 0.04), "cr", "coarse", "polar",
                        m_max=60, tol=TOL)
    spurious, missing = check_rows(rows)
    assert not spurious and not missing
    assert max(r["unstable_fe"] for r in rows) >= 1


@pytest.mark.slow
@pytest.mark.parametrize("aR,ag", POINTS)
def test_inertia_path_default(aR, ag):
    from organoid.drivers.radial import g_path, inertia_path
    from organoid.params import Params
    rows = inertia_path(Params(aR, ag), g_path(1.0, 2.6, 0.02), "cr", "default", "polar",
                        tol=TOL)
    spurious, missing = check_rows(rows)
    assert not spurious, [(r["g"], r["unstable_fe"], r["unstable_stroh_hi"]) for r in spurious]
    assert not missing, [(r["g"], r["unstable_fe"], r["unstable_stroh_lo_resolved"])
                         for r in missing]
    # the path does cross the Stroh threshold: the check is not vacuous
    assert max(r["unstable_fe"] for r in rows) >= 1
