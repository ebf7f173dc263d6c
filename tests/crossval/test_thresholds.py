"""Cross-validation of the FE threshold (SLEPc Hessian eigenvalue) against the Stroh /
impedance threshold of organoid.stroh, on the default polar mesh with the default element.

Both sides are computed in the test.  Tolerance: |g_cr_fe / g_cr_stroh - 1| < 0.5%.
Wavenumber: m_cr_fe = m_cr_stroh, or m_cr_fe is "as critical" as m_cr_stroh by the Stroh
table itself: g^Stroh_{m_fe} / g_cr - 1 below the flatness bound FLAT (the threshold
tolerance -- the FE cannot rank modes whose Stroh thresholds differ by less than its error).

Interface regime (critical mode localised at the lumen-cortex interface, high m): on the
plain default mesh (96 cells along Theta) the modes m ~ 50-55 at alpha_R = 0.95 have < 4 cells
per wavelength and the FE threshold was measured 0.9% (0.95, 1.5) and 1.7% (0.95, 1.0) high;
refining Theta alone brings both below 0.1% (paper/figures/crossval_table.md).  So the
default mesh resolves the Stroh critical wavenumber along Theta (organoid.fem.mesh
resolve_mode, 8 cells per wavelength), which check_threshold uses;
`test_interface_threshold_needs_theta_resolution` shows the difference.
"""
import math

import pytest

pytestmark = [pytest.mark.fem, pytest.mark.slow]

TOL = 5e-3
FLAT = TOL

GRID = [(aR, ag) for aR in (0.8, 0.9, 0.95) for ag in (0.0, 0.25, 0.5, 1.0, 1.5)]


def _check(aR, ag, ak=0.0, resolution="default"):
    from organoid.drivers.radial import check_threshold
    from organoid.params import Params
    from organoid.stroh import critical_threshold
    th_s = critical_threshold(aR, ag, ak)
    fe = check_threshold(Params(aR, ag, ak), resolution)
    return th_s, fe


def _assert_match(th_s, fe):
    info = (f"alpha_R={th_s.alpha_R} alpha_gamma={th_s.alpha_gamma} alpha_k={th_s.alpha_k}: "
            f"g_cr_fe={fe.g_cr:.6f} (m={fe.m_cr}, {fe.localisation}) g_cr_stroh={th_s.g_cr:.6f} "
            f"(m={th_s.m_cr}) rel={fe.rel_diff:+.3e}")
    assert abs(fe.rel_diff) < TOL, info
    if fe.m_cr != th_s.m_cr:
        g_fe_mode = th_s.g_m.get(fe.m_cr, math.inf)
        flat = g_fe_mode / th_s.g_cr - 1
        assert flat < FLAT, info + f"; Stroh g_{fe.m_cr}/g_cr - 1 = {flat:.2e} >= {FLAT}"


@pytest.mark.parametrize("aR,ag", GRID)
def test_threshold_grid(aR, ag):
    th_s, fe = _check(aR, ag)
    _assert_match(th_s, fe)


def test_threshold_with_springs():
    th_s, fe = _check(0.9, 0.5, 0.5)
    _assert_match(th_s, fe)


def test_interface_threshold_needs_theta_resolution():
    """The interface point (0.95, 1.5), Stroh m_cr = 54: on the plain default mesh (96 cells
    along Theta, 3.6 per wavelength) the FE threshold is too high; resolving the critical
    wavenumber along Theta (what check_threshold does) brings it within tolerance, with an
    interface-localised FE mode like Stroh's."""
    from organoid.drivers.radial import check_threshold, make_problem
    from organoid.params import Params
    from organoid.stroh import critical_mode
    th_s, fe_resolved = _check(0.95, 1.5)
    problem = make_problem(Params(0.95, 1.5), "default")
    try:
        fe_plain = check_threshold(Params(0.95, 1.5), "default", problem=problem)
    finally:
        problem.destroy()
    assert critical_mode(th_s).localisation == "interface"
    assert fe_resolved.localisation == "interface"
    assert abs(fe_resolved.rel_diff) < abs(fe_plain.rel_diff)
    _assert_match(th_s, fe_resolved)
