"""organoid.base: the radial solution of Section 3.3 checked against its defining equations
with independent numerics (finite differences, quadrature)."""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from organoid.base import BaseState
from organoid.params import Params

CASES = [(0.9, 0.0, 0.0, 1.5), (0.9, 0.5, 0.0, 2.16), (0.8, 1.2, 0.5, 2.4), (0.95, 0.25, 0.05, 1.3)]


@pytest.mark.parametrize("aR,ag,ak,g", CASES)
def test_incompressibility(aR, ag, ak, g):
    b = BaseState(Params(aR, ag, ak), g)
    R = np.linspace(0.01, 1.0, 200)
    lr, lt = b.stretches(R)
    np.testing.assert_allclose(lr * lt, 1.0, rtol=1e-13)
    # det F = r r'/R equals det G (finite-difference r')
    Rc = np.linspace(aR + 1e-3, 1.0 - 1e-3, 50)
    h = 1e-6
    dr = (b.r(Rc + h) - b.r(Rc - h)) / (2 * h)
    np.testing.assert_allclose(b.r(Rc) * dr / Rc, g**2, rtol=1e-8)


@pytest.mark.parametrize("aR,ag,ak,g", CASES)
def test_radial_equilibrium(aR, ag, ak, g):
    """dT_rr/dr + (T_rr - T_tt)/r = 0 (eq. divTrad), derivative by central differences."""
    b = BaseState(Params(aR, ag, ak), g)
    r = np.linspace(b.r_i * 1.001, b.r_o * 0.999, 80)
    h = 1e-6
    dT = (b.cauchy(r + h)[0] - b.cauchy(r - h)[0]) / (2 * h)
    Trr, Ttt = b.cauchy(r)
    np.testing.assert_allclose(dT + (Trr - Ttt) / r, 0.0, atol=1e-7)


@pytest.mark.parametrize("aR,ag,ak,g", CASES)
def test_boundary_and_interface(aR, ag, ak, g):
    b = BaseState(Params(aR, ag, ak), g)
    # Young-Laplace plus springs (App. B): T_rr(r_o) = -gamma/r_o - k_s R_o (1 - R_o/r_o)
    assert b.cauchy(b.r_o)[0] == pytest.approx(-ag / b.r_o - ak * (1 - 1 / b.r_o), abs=1e-12)
    # continuity of T_rr at r_i (eq. cont_stress), hydrostatic lumen
    inside = b.cauchy(b.r_i * (1 - 1e-12))
    outside = b.cauchy(b.r_i * (1 + 1e-12))
    assert inside[0] == pytest.approx(outside[0], abs=1e-9)
    assert inside[0] == pytest.approx(inside[1])


def test_pressure_matches_printed_fp():
    """Our p_C agrees with the paper's printed f_p (eq. pCortex) and p_L with eq. r<ri."""
    b = BaseState(Params(0.9, 0.5), 2.0)
    c, ro, ag = b.c, b.r_o, 0.5
    r = np.linspace(b.r_i, ro, 7)
    fp = 0.5 * ((c / r**2 + 2) + (-np.log(c + r**2) + np.log(c + ro**2) + 2 * np.log(r / ro))
                + (c + 2 * ag * ro) / ro**2)
    np.testing.assert_allclose(b.p_C(r), fp, rtol=1e-13)
    assert b.p_L == pytest.approx(fp[0] + 1 - 4.0)


@pytest.mark.parametrize("aR,ag,ak,g", CASES)
def test_energy_closed_form(aR, ag, ak, g):
    """Bulk energy c/2 log r_o per radian against quadrature of psi = 1/2(l1^2 + l2^2 - 2) g^2."""
    b = BaseState(Params(aR, ag, ak), g)

    def psi(R):
        lr, lt = b.stretches(R)
        return g**2 * 0.5 * (lr**2 + lt**2 - 2) * R
    bulk, _ = quad(psi, aR, 1.0, epsabs=1e-14, epsrel=1e-12)
    assert b.energy_bulk(1.0) == pytest.approx(bulk, rel=1e-10)
    assert b.energy(2 * math.pi) == pytest.approx(
        2 * math.pi * (bulk + ag * b.r_o + 0.5 * ak * (b.r_o - 1) ** 2), rel=1e-10)


def test_no_growth_is_stress_free_up_to_surface_pressure():
    b = BaseState(Params(0.9, 0.3), 1.0)
    assert b.r_o == pytest.approx(1.0)
    np.testing.assert_allclose(b.displacement(np.array([[0.5, 0.2], [0.95, 0.0]])), 0.0,
                               atol=1e-15)
    Trr, Ttt = b.cauchy(np.array([0.3, 0.95]))
    np.testing.assert_allclose(Trr, -0.3, atol=1e-13)
    np.testing.assert_allclose(Ttt, -0.3, atol=1e-13)


@pytest.mark.parametrize("aR,ag,ak,g", CASES)
def test_closed_form_against_the_stroh_solver_routes(aR, ag, ak, g):
    """The closed forms of BaseState (eqs. r, pCortex, r<ri) against the two batch routes the
    Stroh solver takes: RadialBatch for neo-Hookean tissue (elementary integral of the radial
    equilibrium, written for any growth law) and the Chebyshev quadrature of a tissue given by
    W alone (the same W = (I1 - 2)/2, numerical W1/W11)."""
    from organoid.base import RadialBatch
    from organoid.materials import CustomMaterial
    from organoid.tissue import Tissue
    p = Params(aR, ag, ak)
    b = BaseState(p, g)
    assert b.closed_form
    gs = np.array([g, g])
    nh = RadialBatch(p, gs)
    quad_route = RadialBatch(p, gs, Tissue(CustomMaterial(lambda I1: 0.5 * (I1 - 2))))
    assert nh.nh and not quad_route.nh
    r = np.linspace(b.r_i, b.r_o, 9)
    idx = np.zeros(r.size, int)
    for rb, tol in ((nh, 1e-14), (quad_route, 1e-12)):
        np.testing.assert_allclose(rb.r_o, b.r_o, rtol=1e-15)
        np.testing.assert_allclose(rb.lam2(r, idx), b.beta(r), rtol=1e-15)
        np.testing.assert_allclose(rb.pressure(r, idx), b.p_C(r), rtol=0,
                                   atol=tol * np.abs(b.p_C(r)).max())
        np.testing.assert_allclose(rb.p_L, b.p_L, rtol=0, atol=tol * max(1.0, abs(b.p_L)))
