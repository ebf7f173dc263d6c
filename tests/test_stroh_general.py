"""The generalised base state and Stroh solver (docs/extensions.md): materials W(I1) and
growth laws, against the paper's closed forms, their defining equations and the second,
independent route (organoid.stroh_compound).  No DOLFINx."""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from organoid.base import BaseState, admissible_g_max
from organoid.materials import (CustomMaterial, Gent, IsotropicGrowth, NeoHookean, RadialGrowth,
                                TangentialGrowth, Yeoh, exp)
from organoid.params import Params
from organoid.stroh import (_blocks, _blocks_general, critical_threshold, criterion,
                            default_steps, incremental_mode, mode_steps, mode_thresholds,
                            stroh_matrix_cortex, transition_alpha_gamma)
from organoid.stroh_compound import compound_criterion, compound_g_m
from organoid.tissue import Tissue

LAWS = [IsotropicGrowth(), TangentialGrowth(), RadialGrowth()]
MATS = [Gent(3.0), Gent(10.0), Yeoh(0.05, 0.01)]


def nh_general():
    """The neo-Hookean tissue, not flagged as such: forces the general code path
    (quadrature base state, numerical W1/W11, general Stroh blocks)."""
    return CustomMaterial(lambda I1: 0.5 * (I1 - 2), name="nh-general")


def fung(b=2.0):
    return CustomMaterial(lambda I1: (exp(b * (I1 - 2)) - 1) / (2 * b), name="fung", b=b)


# ---- base state ---------------------------------------------------------------------------
@pytest.mark.parametrize("law", LAWS, ids=lambda x: x.name)
@pytest.mark.parametrize("mat", [NeoHookean(), Gent(3.0), Yeoh(0.05, 0.01), fung()],
                         ids=lambda m: m.describe())
def test_base_state_solves_its_equations(mat, law):
    """Incompressibility det F = det G, radial equilibrium (eq. divTrad, finite differences),
    Young-Laplace + springs at r_o, continuity of T_rr at r_i, hydrostatic lumen."""
    aR, ag, ak, g = 0.9, 0.5, 0.2, 1.8
    b = BaseState(Params(aR, ag, ak), g, tissue=Tissue(mat, law))
    gR, gT = b.growth_stretches
    Rc = np.linspace(aR + 1e-3, 1.0 - 1e-3, 30)
    h = 1e-6
    dr = (b.r(Rc + h) - b.r(Rc - h)) / (2 * h)
    np.testing.assert_allclose(b.r(Rc) * dr / Rc, gR * gT, rtol=1e-8)
    lr, lt = b.stretches(Rc)
    np.testing.assert_allclose(lr * lt, 1.0, rtol=1e-13)
    r = np.linspace(b.r_i * 1.001, b.r_o * 0.999, 40)
    dT = (b.cauchy(r + h)[0] - b.cauchy(r - h)[0]) / (2 * h)
    Trr, Ttt = b.cauchy(r)
    np.testing.assert_allclose(dT + (Trr - Ttt) / r, 0.0, atol=1e-7)
    assert b.cauchy(b.r_o)[0] == pytest.approx(-ag / b.r_o - ak * (1 - 1 / b.r_o), abs=1e-12)
    inside, outside = b.cauchy(b.r_i * (1 - 1e-12)), b.cauchy(b.r_i * (1 + 1e-12))
    assert inside[0] == pytest.approx(outside[0], abs=1e-9)
    assert inside[0] == pytest.approx(inside[1])


@pytest.mark.parametrize("law", LAWS, ids=lambda x: x.name)
@pytest.mark.parametrize("mat", [NeoHookean(), Gent(3.0), Yeoh(0.05, 0.01)],
                         ids=lambda m: m.describe())
def test_base_energy_against_reference_quadrature(mat, law):
    """Bulk energy = int det(G) W(I1) R dR in the reference configuration (scipy quad)."""
    b = BaseState(Params(0.9, 0.5, 0.2), 1.9, tissue=Tissue(mat, law))
    gR, gT = b.growth_stretches

    def psi(R):
        lr, lt = b.stretches(R)
        return gR * gT * float(np.real(mat.W(lr**2 + lt**2))) * R
    bulk, _ = quad(psi, 0.9, 1.0, epsabs=1e-14, epsrel=1e-12)
    assert b.energy_bulk(1.0) == pytest.approx(bulk, rel=1e-10)
    assert b.energy(math.pi) == pytest.approx(
        math.pi * (bulk + 0.5 * b.r_o + 0.1 * (b.r_o - 1) ** 2), rel=1e-10)


@pytest.mark.parametrize("law", [TangentialGrowth(), RadialGrowth()], ids=lambda x: x.name)
@pytest.mark.parametrize("mat", [NeoHookean(), Gent(3.0), Yeoh(0.05)], ids=lambda m: m.describe())
def test_no_growth_is_the_unstressed_state(mat, law):
    """At g = 1 the anisotropic laws are G = I: no deformation, T = -alpha_gamma I."""
    b = BaseState(Params(0.9, 0.3), 1.0, tissue=Tissue(mat, law))
    assert b.r_o == pytest.approx(1.0, abs=1e-15)
    R = np.array([0.3, 0.92, 0.99])
    np.testing.assert_allclose(b.stretches(R), 1.0, atol=1e-15)
    np.testing.assert_allclose(b.displacement(np.array([[0.5, 0.2], [0.95, 0.0]])), 0.0,
                               atol=1e-15)
    Trr, Ttt = b.cauchy(np.array([0.3, 0.95]))
    np.testing.assert_allclose(Trr, -0.3, atol=1e-13)
    np.testing.assert_allclose(Ttt, -0.3, atol=1e-13)


@pytest.mark.parametrize("law", LAWS, ids=lambda x: x.name)
def test_general_base_state_reduces_to_closed_form(law):
    """Quadrature (forced) against the neo-Hookean closed forms (organoid.base: the paper's
    eq. pCortex for isotropic growth, the elementary integral for the other laws)."""
    p = Params(0.9, 0.5, 0.2)
    a = BaseState(p, 2.3, tissue=Tissue(growth=law))
    b = BaseState(p, 2.3, tissue=Tissue(nh_general(), law))
    assert isinstance(law, IsotropicGrowth) == a.closed_form and not b.closed_form
    r = np.linspace(a.r_i, a.r_o, 11)
    np.testing.assert_allclose(b.p_C(r), a.p_C(r), rtol=0, atol=1e-13)
    assert b.p_L == pytest.approx(a.p_L, abs=1e-13)
    assert b.energy() == pytest.approx(a.energy(), rel=1e-13)


# ---- incremental moduli and Stroh blocks ----------------------------------------------------
@pytest.mark.parametrize("mat", [NeoHookean(), Gent(3.0), Yeoh(0.05, 0.01), fung()],
                         ids=lambda m: m.describe())
def test_incremental_moduli_against_finite_differences(mat):
    """chi = dT - T Gamma^T (dp = 0) for T = 2 W1 B_e - p I, by central differences of T
    along F_e -> (I + eps Gamma) F_e, equals a Gamma B + p Gamma^T + d (B : Gamma) B, the form
    the Stroh blocks are derived from.  At B = I (the lumen) the d-term is zero."""
    rng = np.random.default_rng(1)
    lam, p = 0.7, 0.37
    Fe = np.diag([1 / lam, lam])

    def T(F):
        B = F @ F.T
        return 2.0 * float(mat.W1(np.trace(B))) * B - p * np.eye(2)
    for _ in range(3):
        Gam = rng.normal(size=(2, 2))
        Gam[1, 1] = -Gam[0, 0]
        eps = 1e-5
        dT = (T((np.eye(2) + eps * Gam) @ Fe) - T((np.eye(2) - eps * Gam) @ Fe)) / (2 * eps)
        chi_fd = dT - T(Fe) @ Gam.T
        B = Fe @ Fe.T
        I1 = np.trace(B)
        a, d = 2 * float(mat.W1(I1)), 4 * float(mat.W11(I1))
        chi = a * Gam @ B + p * Gam.T + d * np.sum(B * Gam) * B
        np.testing.assert_allclose(chi_fd, chi, atol=1e-8 * np.abs(chi).max())
        assert np.sum(np.eye(2) * Gam) == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize("law", LAWS, ids=lambda x: x.name)
@pytest.mark.parametrize("mat", MATS + [fung()], ids=lambda m: m.describe())
def test_generalised_blocks_are_hamiltonian(mat, law):
    b = BaseState(Params(0.9, 0.5), 1.8, tissue=Tissue(mat, law))
    for r in (b.r_i, 0.5 * (b.r_i + b.r_o), b.r_o):
        for m in (2, 9, 40):
            N = stroh_matrix_cortex(m, b, r)
            N1, N2, N3, N4 = N[:2, :2], N[:2, 2:], N[2:, :2], N[2:, 2:]
            np.testing.assert_allclose(N2, N2.T, atol=0)
            np.testing.assert_allclose(N3, N3.T, atol=0)
            np.testing.assert_allclose(N4, -N1.T, atol=0)


def test_generalised_blocks_reduce_to_the_paper_blocks():
    rng = np.random.default_rng(2)
    m = rng.integers(2, 60, 50)
    beta, p = rng.uniform(0.2, 1.5, 50), rng.uniform(-3, 3, 50)
    ref = _blocks(m, beta, p)
    np.testing.assert_allclose(_blocks_general(m, beta, p, 1.0, 0.0), ref,
                               rtol=1e-13, atol=1e-12 * np.abs(ref).max())


# ---- the general code path against the closed-form path (neo-Hookean) -----------------------
@pytest.mark.parametrize("law", LAWS, ids=lambda x: x.name)
def test_forced_general_path_reproduces_closed_form(law):
    """Same criterion and same g_m (1e-10) when the neo-Hookean tissue goes through the
    general code (quadrature multiplier, numerical W1/W11, general Stroh blocks) as through
    the closed-form multiplier and the blocks of eq. strohcortex."""
    p = Params(0.9, 0.5, 0.1)
    m = np.arange(2, 9)[:, None]
    g = np.linspace(1.1, 2.5, 5)[None, :]
    n = mode_steps(m)
    a = criterion(m, g, p, n_steps=n, tissue=Tissue(growth=law))
    b = criterion(m, g, p, n_steps=n, tissue=Tissue(nh_general(), law))
    np.testing.assert_allclose(b.F, a.F, rtol=1e-10, atol=1e-13)
    if isinstance(law, RadialGrowth):
        return  # no root below g = 4 (test_radial_growth_does_not_wrinkle)
    modes = [3, 5, 12, 30]
    kw = {"xtol": 1e-13, "n_steps": mode_steps(np.array(modes))}
    ga = mode_thresholds(p, modes, tissue=Tissue(growth=law), **kw).g
    gb = mode_thresholds(p, modes, tissue=Tissue(nh_general(), law), **kw).g
    assert np.all(np.isfinite(ga))
    np.testing.assert_allclose(gb, ga, rtol=0, atol=1e-10)


@pytest.mark.parametrize("ag", [0.0, 0.5])
def test_gent_with_large_J_m_is_neo_hookean(ag):
    nh = critical_threshold(0.9, ag, m_max=30)
    gent = critical_threshold(0.9, ag, m_max=30, tissue=Tissue(Gent(1e6)))
    assert gent.m_cr == nh.m_cr
    assert gent.g_cr == pytest.approx(nh.g_cr, abs=1e-6)
    assert gent.as_dict()["material"] == {"name": "gent", "J_m": 1e6}
    assert nh.as_dict()["material"] == {"name": "neo-hookean"}
    assert nh.as_dict()["growth"] == {"name": "isotropic"}


# ---- the two routes ---------------------------------------------------------------------------
CROSS = [(Gent(3.0), IsotropicGrowth(), [2, 5, 12]), (Gent(10.0), IsotropicGrowth(), [4, 30]),
         (Gent(3.0), TangentialGrowth(), [3, 10]), (Gent(10.0), TangentialGrowth(), [6, 45]),
         (Yeoh(0.05, 0.01), IsotropicGrowth(), [4, 25]),
         (Yeoh(0.05, 0.01), TangentialGrowth(), [5, 40]),
         (fung(), IsotropicGrowth(), [3])]


@pytest.mark.parametrize("mat,law,modes", CROSS,
                         ids=[f"{c[0].describe()}-{c[1].name}" for c in CROSS])
def test_g_m_matches_compound_matrix_method(mat, law, modes):
    p = Params(0.9, 0.5)
    mt = mode_thresholds(p, modes, tissue=Tissue(mat, law))
    for m, g in zip(mt.modes, mt.g):
        assert np.isfinite(g), (m, mt.g_limit)
        g_ref = compound_g_m(int(m), p, g, tissue=Tissue(mat, law))
        assert g == pytest.approx(g_ref, abs=1e-6), (m, g, g_ref)


@pytest.mark.parametrize("mat", [NeoHookean(), Gent(3.0)], ids=lambda m: m.describe())
def test_radial_growth_does_not_wrinkle(mat):
    """Radial growth stretches the hoop direction (lambda^2 = r^2/R^2 >= 1): no mode
    bifurcates below g = 4 by either route (no sign change of either criterion)."""
    p = Params(0.9, 0.5)
    mt = mode_thresholds(p, [2, 5, 20, 60], tissue=Tissue(mat, RadialGrowth()))
    assert np.all(np.isnan(mt.g))
    g = np.linspace(1.05, 4.0, 7)
    for m in (2, 20):
        F = criterion(m, g, p, tissue=Tissue(mat, RadialGrowth())).F
        C = np.array([compound_criterion(m, x, p, Tissue(mat, RadialGrowth())) for x in g])
        assert len(set(np.sign(F))) == 1 and len(set(np.sign(C))) == 1


def test_step_count_converged_for_general_materials():
    """Doubling the (doubled) Magnus step count changes g_m by < 1e-8."""
    p = Params(0.9, 0.0)
    modes = np.array([5, 20, 60])
    for mat, law in [(Gent(3.0), IsotropicGrowth()), (Gent(10.0), TangentialGrowth())]:
        a = mode_thresholds(p, modes, tissue=Tissue(mat, law), xtol=1e-12)
        b = mode_thresholds(p, modes, tissue=Tissue(mat, law), xtol=1e-12,
                            n_steps=2 * mode_steps(modes, Tissue(mat)))
        assert np.all(np.isfinite(a.g) == np.isfinite(b.g))
        np.testing.assert_allclose(a.g, b.g, atol=1e-8)
    assert default_steps(modes) == 140


# ---- limits of the material, API ------------------------------------------------------------
def test_search_stops_before_the_gent_lock_up():
    g_lim, why = admissible_g_max(Params(0.9, 0.5), 4.0, Tissue(Gent(3.0)))
    # isotropic: I1 - 2 = (g - 1/g)^2 at the interface; the search stops at 0.9 J_m
    assert (g_lim - 1 / g_lim) ** 2 == pytest.approx(0.9 * 3.0, rel=1e-8)
    assert "lock-up" in why
    th = critical_threshold(0.9, 0.5, m_max=20, tissue=Tissue(Gent(3.0)))
    assert th.g_max == pytest.approx(g_lim) and th.g_limit == why
    assert th.g_cr < g_lim
    assert admissible_g_max(Params(0.9, 0.5), 4.0) == (4.0, "")


def test_general_mode_shape_and_transition_api():
    p = Params(0.9, 0.5)
    th = critical_threshold(0.9, 0.5, m_max=20, tissue=Tissue(Gent(10.0), TangentialGrowth()))
    ms = incremental_mode(p, th.m_cr, th.g_cr, tissue=th.tissue)
    assert ms.residual < 1e-8 and ms.base.tissue.growth == TangentialGrowth()
    r, U, V = ms.r, ms.U, ms.V
    c = (r > ms.base.r_i * 1.01) & (r < ms.base.r_o * 0.99)
    np.testing.assert_allclose((r * np.gradient(U, r) + U + th.m_cr * V)[c], 0.0, atol=2e-3)
    assert ms.localisation == "surface"


@pytest.mark.slow
@pytest.mark.parametrize("law", [IsotropicGrowth(), TangentialGrowth()], ids=lambda x: x.name)
def test_transition_exists_for_gent(law):
    ag = transition_alpha_gamma(0.9, tol=2e-2, tissue=Tissue(Gent(10.0), law))
    assert 0.0 < ag < 3.0
