"""The disk's Stroh route through the Hamiltonian structure (organoid/stroh_hamiltonian.py):
its arithmetic against dense 4 x 4 matrices and scipy's expm, and the thresholds it gives
against the general matrix route (stroh._march_dense: dense Magnus exponent, Taylor
exponential, products of four steps) and against one mode at a time."""
import numpy as np
import pytest
from scipy.linalg import expm as scipy_expm

import organoid.stroh as stroh
from organoid import stroh_hamiltonian as ham
from organoid.materials import Gent, IsotropicGrowth, TangentialGrowth, Yeoh
from organoid.params import Params
from organoid.tissue import Tissue

RNG = np.random.default_rng(20261223)
J = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.eye(2), np.zeros((2, 2))]])


def random_components(n, scale=1.0):
    return scale * RNG.normal(size=(10, n))


# ---- the arithmetic ------------------------------------------------------------------------
def test_components_are_hamiltonian_and_round_trip():
    H = random_components(50)
    X = ham.to_matrix(H)
    JX = J @ X
    np.testing.assert_array_equal(JX, np.swapaxes(JX, -1, -2))   # J X symmetric
    np.testing.assert_array_equal(ham.from_matrix(X), H)


@pytest.mark.parametrize("beta,p", [(0.8, 1.3), (1.2, -0.4), (0.95, 2.5)])
@pytest.mark.parametrize("m", [2, 7, 60])
def test_blocks_as_components(m, beta, p):
    """The components are the balanced Stroh matrices (stress rows / m, stress columns * m)
    of _blocks and, for a tissue W(I1), of _blocks_general."""
    D = np.diag([1.0, 1.0, 1.0 / m, 1.0 / m])
    Dinv = np.diag([1.0, 1.0, m, m])
    np.testing.assert_allclose(ham.to_matrix(stroh._hamiltonian_blocks(m, beta, p)),
                               D @ stroh._blocks(m, beta, p) @ Dinv, rtol=1e-14, atol=1e-14)
    a, d = 1.7, 0.6
    np.testing.assert_allclose(
        ham.to_matrix(stroh._hamiltonian_blocks_general(m, beta, p, a, d)),
        D @ stroh._blocks_general(m, beta, p, a, d) @ Dinv, rtol=1e-14, atol=1e-13)


def test_commutator_and_magnus_against_dense():
    X, Y = random_components(200), random_components(200)
    Xm, Ym = ham.to_matrix(X), ham.to_matrix(Y)
    np.testing.assert_allclose(ham.to_matrix(ham.commutator(X, Y)), Xm @ Ym - Ym @ Xm,
                               atol=1e-13)
    H1, H2, H3 = (random_components(200) for _ in range(3))
    h = RNG.uniform(-0.2, 0.2, 200)
    dense = stroh._magnus6(*(ham.to_matrix(H) for H in (H1, H2, H3)), h[:, None, None])
    np.testing.assert_allclose(ham.to_matrix(ham.magnus6(H1, H2, H3, h)), dense, atol=1e-14)


def test_magnus_of_stroh_generators():
    """magnus6_stroh (the generators' constant components left out of the arithmetic) =
    magnus6 of the full components."""
    n = 300
    m = RNG.uniform(2.0, 60.0, n)
    h = RNG.uniform(-0.02, -0.001, n)
    V = [RNG.normal(size=(6, n)) for _ in range(3)]
    full = [ham.stroh_generator(v, m) for v in V]
    X = ham.to_matrix(full[0])
    np.testing.assert_array_equal(X[:, 0, :2], np.stack([-np.ones(n), -m], axis=-1))
    np.testing.assert_array_equal(X[:, :2, 2], 0.0)
    np.testing.assert_allclose(ham.magnus6_stroh(*V, h, m), ham.magnus6(*full, h),
                               rtol=1e-14, atol=1e-15)


def _expm_cases():
    cases = {"random small": random_components(300, 0.3),
             "random O(1)": random_components(300, 1.0),
             # beyond MU_MAX: the exponential of X / 2^s squared back
             "random large": random_components(100, 3.0)}
    # a rotation (imaginary eigenvalues), a double pair (mu_1 = mu_2) and a nilpotent one
    rot = ham.from_matrix(np.array([[0, 0, 1.3, 0], [0, 0, 0, 1.3],
                                    [-1.3, 0, 0, 0], [0, -1.3, 0, 0]], float))
    double = ham.from_matrix(np.diag([0.7, 0.7, -0.7, -0.7]))
    nil = np.zeros(10)
    nil[ham.A01] = 5.0
    nil[ham.B11] = 3.0
    cases["special"] = np.stack([rot, double, nil], axis=1)
    # non-normal: a large off-diagonal pair with small eigenvalues, as the Stroh steps have
    nn = random_components(100, 0.2)
    nn[ham.C11] *= 150.0
    nn[ham.B11] /= 150.0
    cases["non-normal"] = nn
    return cases


@pytest.mark.parametrize("name", list(_expm_cases()))
def test_expm_against_scipy(name):
    H = _expm_cases()[name]
    X = ham.to_matrix(H)
    E = ham.expm(H)
    ref = np.stack([scipy_expm(x) for x in X])
    scale = np.abs(ref).max(axis=(-2, -1), keepdims=True)
    assert np.max(np.abs(E - ref) / scale) < 1e-13
    # exp of a Hamiltonian matrix is symplectic
    np.testing.assert_allclose(np.swapaxes(E, -1, -2) @ J @ E, np.broadcast_to(J, E.shape),
                               atol=1e-12 * float(scale.max()) ** 2)


def test_eigen_bound_bounds_the_eigenvalues():
    H = np.concatenate([random_components(400, s) for s in (0.1, 1.0, 4.0)], axis=1)
    mu = ham.eigen_bound(H)[-1]
    lam2 = np.abs(np.linalg.eigvals(ham.to_matrix(H))).max(axis=-1) ** 2
    assert np.all(mu >= lam2 * (1 - 1e-10))


# ---- the route against the general matrix route ------------------------------------------
CASES = [  # (alpha_R, alpha_gamma, alpha_k), tissue, modes
    ((0.9, 0.5, 0.0), Tissue(), range(2, 61)),
    ((0.9, 1.5, 0.0), Tissue(), range(2, 61)),            # interface modes
    ((0.97, 2.0, 0.0), Tissue(), range(80, 121, 5)),        # high interface modes
    ((0.8, 0.25, 0.5), Tissue(), range(2, 21)),            # springs
    ((0.6, 0.3, 0.0), Tissue(), range(2, 16)),             # thick cortex
    ((0.9, 0.5, 0.0), Tissue(Gent(10.0), TangentialGrowth()), range(2, 31)),
    ((0.9, 1.5, 0.0), Tissue(Yeoh(0.05, 0.01), IsotropicGrowth()), range(2, 41)),
    ((0.85, 0.3, 0.0), Tissue(Gent(3.0), TangentialGrowth()), range(2, 21)),
    ((0.8, 0.25, 0.5), Tissue(Gent(10.0), IsotropicGrowth()), range(2, 21)),
]


def _ids(case):
    (aR, ag, ak), tissue, _ = case
    return f"{aR}-{ag}-{ak}-{tissue.describe()}"


@pytest.mark.parametrize("case", CASES, ids=[_ids(c) for c in CASES])
def test_thresholds_match_the_dense_route(case, monkeypatch):
    """g_m of the whole batch of modes by the Hamiltonian route equal those of the dense
    step-by-step matrix route (the same Magnus steps, other arithmetic) to far below the
    1e-9 of the root search, and so do the bifurcation functions themselves."""
    (aR, ag, ak), tissue, modes = case
    p = Params(aR, ag, ak)
    modes = np.array(list(modes))
    fast = stroh.mode_thresholds(p, modes, tissue=tissue)
    g = np.where(np.isfinite(fast.g), fast.g, 1.5)
    F_fast = stroh.criterion(modes, g - 1e-3, p, tissue=tissue).F
    monkeypatch.setattr(stroh, "_march_hamiltonian", stroh._march_dense)
    dense = stroh.mode_thresholds(p, modes, tissue=tissue)
    F_dense = stroh.criterion(modes, g - 1e-3, p, tissue=tissue).F
    assert np.isfinite(fast.g).sum() >= len(modes) // 2
    np.testing.assert_array_equal(np.isfinite(fast.g), np.isfinite(dense.g))
    np.testing.assert_allclose(fast.g, dense.g, rtol=0, atol=2e-10, equal_nan=True)
    np.testing.assert_allclose(F_fast, F_dense, rtol=1e-9, atol=1e-12 * np.abs(F_dense).max())


def test_batch_equals_one_mode_at_a_time():
    """The batch (all modes in one integration, one block length for all) against one mode
    per call: the same g_m."""
    p = Params(0.9, 1.5)
    modes = np.array([2, 5, 9, 17, 22, 31, 45, 60])
    batch = stroh.mode_thresholds(p, np.arange(2, 61)).g[modes - 2]
    single = np.array([stroh.mode_thresholds(p, [m]).g[0] for m in modes])
    np.testing.assert_allclose(batch, single, rtol=0, atol=2e-10)


@pytest.mark.parametrize("point,tissue", [((0.9, 0.5), Tissue()), ((0.9, 1.5), Tissue()),
                                          ((0.97, 2.0), Tissue()),
                                          ((0.9, 1.0), Tissue(Gent(10.0), TangentialGrowth()))])
def test_surface_ratio_without_the_profile(point, tissue):
    """mode_surface_ratio (frames at the block ends only) = the surface ratio of the full
    mode shape of incremental_mode, for surface and interface modes."""
    th = stroh.critical_threshold(*point, tissue=tissue)
    full = stroh.incremental_mode(th.params, th.m_cr, th.g_cr, tissue=tissue).surface_ratio
    fast = stroh.mode_surface_ratio(th.params, th.m_cr, th.g_cr, tissue=tissue)
    assert fast == pytest.approx(full, rel=1e-9)
    assert stroh.localisation_of(fast) == stroh.localisation_of(full)
