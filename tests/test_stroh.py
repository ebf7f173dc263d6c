"""organoid.stroh against an independent method and against the numbers of Section 4.4.

The independent method (organoid/stroh_compound.py, sharing only the Stroh blocks, Z_o and
the lumen vectors with organoid.stroh; its base state is an ODE of its own) is the
compound-matrix method: the 2-plane of outer solutions is carried by its Pluecker matrix
Y = phi1 phi2^T - phi2 phi1^T, which obeys the linear ODE Y' = N Y + Y N^T (no poles, no
orthonormalisation); it is integrated with scipy's adaptive DOP853 in r, and the matching
determinant det[phi1, phi2, w1, w2] is its Laplace expansion.
"""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from organoid.base import BaseState
from organoid.params import ParameterError, Params
from organoid.stroh import (NoRootError, criterion, critical_mode,
                            critical_threshold, default_steps, incremental_mode,
                            lumen_eigenvectors, mode_thresholds, stroh_matrix_cortex,
                            stroh_matrix_lumen, transition_alpha_gamma)
from organoid.stroh_compound import compound_g_m


# ---- structure ------------------------------------------------------------------------------
@pytest.mark.parametrize("m", [2, 3, 7, 25])
@pytest.mark.parametrize("p_L", [-1.3, 0.0, 0.7])
def test_lumen_eigenvectors(m, p_L):
    """eq. w_i: eigenvectors of N_L for the eigenvalues m - 1 and m + 1 (eq. sollumen)."""
    N = stroh_matrix_lumen(m, p_L)
    W = lumen_eigenvectors(m, p_L)
    scale = np.abs(N).max() * np.abs(W).max()
    np.testing.assert_allclose(N @ W[:, 0], (m - 1) * W[:, 0], atol=1e-13 * scale)
    np.testing.assert_allclose(N @ W[:, 1], (m + 1) * W[:, 1], atol=1e-13 * scale)
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(N).real),
                               [-m - 1, -m + 1, m - 1, m + 1], atol=1e-9 * m)


def test_stroh_matrix_is_hamiltonian():
    """The Stroh structure: N2, N3 symmetric and N4 = -N1^T (a check on the printed blocks)."""
    b = BaseState(Params(0.9, 0.5), 2.1)
    for r in (b.r_i, 0.5 * (b.r_i + b.r_o), b.r_o):
        N = stroh_matrix_cortex(6, b, r)
        N1, N2, N3, N4 = N[:2, :2], N[:2, 2:], N[2:, :2], N[2:, 2:]
        np.testing.assert_allclose(N2, N2.T)
        np.testing.assert_allclose(N3, N3.T)
        np.testing.assert_allclose(N4, -N1.T)


def test_pole_free_criterion_factorises():
    """F = det(Phi_U) * D (Schur complement): F has the zeros of eq. stopcondition, not its
    poles."""
    p = Params(0.9, 0.7, 0.2)
    g = np.linspace(1.05, 2.8, 25)
    C = criterion(6, g, p)
    np.testing.assert_allclose(C.F, C.detPhiU * C.D, rtol=1e-9, atol=1e-14)


# ---- against the independent method ---------------------------------------------------------
CASES = [(0.9, 0.0, 0.0, [2, 7, 20]), (0.9, 0.5, 0.0, [3, 5, 12]), (0.95, 1.5, 0.0, [4, 30]),
         (0.8, 0.25, 0.5, [2, 6]), (0.9, 1.5, 0.0, [22, 40])]


@pytest.mark.parametrize("aR,ag,ak,modes", CASES)
def test_g_m_matches_compound_matrix_method(aR, ag, ak, modes):
    p = Params(aR, ag, ak)
    mt = mode_thresholds(p, modes)
    for m, g in zip(mt.modes, mt.g):
        assert np.isfinite(g)
        g_ref = compound_g_m(int(m), p, g)
        assert g == pytest.approx(g_ref, abs=1e-6), (m, g, g_ref)


def test_step_count_converged():
    """The default Magnus step count is converged to 1e-8 (doubling it changes g_m less)."""
    p = Params(0.9, 0.5)
    modes = np.array([5, 30, 60])
    a = mode_thresholds(p, modes).g
    b = mode_thresholds(p, modes, n_steps=2 * default_steps(modes)).g
    np.testing.assert_allclose(a, b, atol=1e-8)


def test_printed_riccati_sign_is_a_typo():
    """eq. riccati as printed (+Z N1) does not reproduce the paper's own g_cr = 1.745; the
    derivation gives dZ/dr = (N3 + N4 Z - Z N1 - Z N2 Z)/r, which does (via our solver)."""
    p = Params(0.9, 0.0)

    def D(g, sign):
        b = BaseState(p, g)

        def rhs(r, z):
            Z = z.reshape(2, 2)
            N = stroh_matrix_cortex(7, b, r)
            N1, N2, N3, N4 = N[:2, :2], N[:2, 2:], N[2:, :2], N[2:, 2:]
            return ((N3 + N4 @ Z + sign * Z @ N1 - Z @ N2 @ Z) / r).ravel()
        z = solve_ivp(rhs, (b.r_o, b.r_i), np.zeros(4), method="DOP853", rtol=1e-11,
                      atol=1e-12).y[:, -1].reshape(2, 2)
        W = lumen_eigenvectors(7, b.p_L)
        return np.linalg.det(W[2:] - z @ W[:2])
    g7 = mode_thresholds(p, [7]).g[0]
    assert np.sign(D(g7 - 1e-4, -1)) != np.sign(D(g7 + 1e-4, -1))
    assert np.sign(D(g7 - 1e-4, +1)) == np.sign(D(g7 + 1e-4, +1))


# ---- Section 4.4 ----------------------------------------------------------------------------
# Riccobelli & Bevilacqua, Section 4.4 ("Discussion of the results"): "when alpha_R = 0.9,
# g_cr increases from 1.745 to 2.481 with alpha_gamma in (0, 1.34), while when alpha_R = 0.95,
# g_cr increases in approximately the same range as for alpha_R = 0.9, i.e. (1.671, 2.510),
# but alpha_gamma varies in a smaller interval, i.e. alpha_gamma in (0, 0.86)".
# alpha_R: (g_cr at alpha_gamma = 0, g_cr at the end of the surface regime, that end)
SECTION_4_4 = {0.9: (1.745, 2.481, 1.34), 0.95: (1.671, 2.510, 0.86)}


def test_paper_thresholds_without_surface_tension():
    th = critical_threshold(0.9, 0.0)
    assert th.g_cr == pytest.approx(SECTION_4_4[0.9][0], abs=5e-4)   # printed rounded
    th95 = critical_threshold(0.95, 0.0)
    # ours is 1.67181: the paper's 1.671 reads as truncated rather than rounded
    assert th95.g_cr == pytest.approx(SECTION_4_4[0.95][0], abs=1e-3)
    assert th95.m_cr > th.m_cr  # thinner cortex, shorter wrinkles (Fig. fixalphagamma a)


def test_surface_tension_delays_and_coarsens_until_transition():
    """g_cr rises monotonically with alpha_gamma while m_cr falls, then m_cr jumps up and the
    critical mode localises at the interface (Section 4.4, Fig. fixalphaR)."""
    ags = np.linspace(0.0, 1.3, 8)
    ths = [critical_threshold(0.9, ag) for ag in ags]
    g = np.array([t.g_cr for t in ths])
    m = np.array([t.m_cr for t in ths])
    assert np.all(np.diff(g) > 0)
    assert np.all(np.diff(m) <= 0) or m[-1] < m[0]
    assert all(critical_mode(t).localisation == "surface" for t in ths)
    after = critical_threshold(0.9, 1.6)
    assert after.m_cr > 3 * m[-1]
    assert critical_mode(after).localisation == "interface"
    # "g_cr remains nearly constant about 2.5" past the transition
    assert after.g_cr == pytest.approx(2.5, abs=0.03)


@pytest.mark.parametrize("aR", sorted(SECTION_4_4))
def test_transition_alpha_gamma(aR):
    """alpha_gamma^tr and the largest g_cr of the surface regime (SECTION_4_4).  The paper's
    ends of the alpha_gamma interval are approximate (1.34 reads as the last surface point of
    a grid, 0.86 lies just past our transition 0.854), so g_cr is compared at the paper's end
    or, where that is already past ours, just below ours."""
    _, g_top, paper = SECTION_4_4[aR]
    tol = 2e-3
    ag_tr = transition_alpha_gamma(aR, tol=tol)
    assert ag_tr == pytest.approx(paper, abs=0.02)
    th = critical_threshold(aR, min(paper, ag_tr - tol))
    assert critical_mode(th).localisation == "surface"
    assert th.g_cr == pytest.approx(g_top, abs=1.5e-3)


@pytest.mark.parametrize("name,aR,ag", [("fixalphaR", 0.9, 0.0), ("fixalphaR", 0.9, 0.5),
                                        ("fixalphaR", 0.9, 1.5), ("fixalphagamma", 0.95, 1.0)])
def test_cached_figure_data_is_reproduced(name, aR, ag):
    """The thresholds cached in paper/figures (what the figures show) are the solver's to
    the root tolerance (xtol 1e-9 in g)."""
    from pathlib import Path

    from organoid.sweep import parse_rows, read_table
    path = Path(__file__).resolve().parents[1] / "paper" / "figures" / f"{name}.csv"
    _, _, rows = read_table(path)
    row, = [r for r in parse_rows(rows) if (r["alpha_R"], r["alpha_gamma"], r["alpha_k"])
            == pytest.approx((aR, ag, 0.0), abs=1e-12)]
    th = critical_threshold(aR, ag)
    assert th.m_cr == row["m_cr"]
    assert th.g_cr == pytest.approx(row["g_cr"], rel=1e-8)
    assert critical_mode(th).localisation == row["localisation"]


def test_springs_change_threshold_only_slightly():
    """Appendix B: Matrigel springs alpha_k = 0.5 shift g_cr only slightly."""
    a = critical_threshold(0.9, 0.5, 0.0)
    b = critical_threshold(0.9, 0.5, 0.5)
    assert b.g_cr != a.g_cr
    assert abs(b.g_cr - a.g_cr) / a.g_cr < 0.05


def test_automatic_cutoff_agrees_with_large_explicit_cutoff():
    for ag in (0.0, 1.5):
        auto = critical_threshold(0.9, ag)
        big = critical_threshold(0.9, ag, m_max=120)
        assert (auto.m_cr, auto.g_cr) == (big.m_cr, pytest.approx(big.g_cr, abs=1e-9))
        assert min(big.g_m.values()) == pytest.approx(auto.g_cr, abs=1e-9)


def test_no_root_is_reported_not_hidden():
    with pytest.raises(NoRootError):
        critical_threshold(0.9, 0.5, g_max=1.5)
    mt = mode_thresholds(Params(0.9, 0.5), [2, 5], g_max=2.2)
    assert np.isnan(mt.g[0]) and np.isfinite(mt.g[1])  # g_2 = 2.32 > 2.2


def test_invalid_inputs():
    with pytest.raises(ParameterError):
        critical_threshold(1.2, 0.1)
    with pytest.raises(ParameterError):
        critical_threshold(0.9, -0.1)
    with pytest.raises(ParameterError):
        mode_thresholds(Params(0.9), [1])
    with pytest.raises(ParameterError):
        incremental_mode(Params(0.9), 3, 0.5)


# ---- mode shapes ------------------------------------------------------------------------------
def test_mode_shape_satisfies_incompressibility_and_continuity():
    p = Params(0.9, 0.5)
    th = critical_threshold(0.9, 0.5)
    ms = incremental_mode(p, th.m_cr, th.g_cr)
    assert ms.residual < 1e-8
    assert np.max(np.abs(ms.U)) == pytest.approx(1.0)
    m = th.m_cr
    # linearised incompressibility tr Gamma = 0: r U' + U + m V = 0 (first row of N)
    r, U, V = ms.r, ms.U, ms.V
    c = (r > ms.base.r_i * 1.01) & (r < ms.base.r_o * 0.99)
    dU = np.gradient(U, r)
    np.testing.assert_allclose((r * dU + U + m * V)[c], 0.0, atol=2e-3)
    # continuity at r_i: lumen and cortex samples meet
    k = np.searchsorted(r, ms.base.r_i)
    assert abs(U[k] - U[k - 1]) < 0.05 and abs(V[k] - V[k - 1]) < 0.05
    # regular at the centre (r^(m-1))
    assert abs(U[0]) < 1e-12
