"""The spherical organoid: base state, Stroh blocks, the two routes to g_l, the flat limits
and the command line (organoid.sphere_base, organoid.sphere_stroh, organoid.sphere_compound;
derivation in docs/theory/sphere.md)."""
import json

import numpy as np
import pytest
from scipy.optimize import brentq

from organoid.cli import main
from organoid.materials import CustomMaterial, Gent, TangentialGrowth, IsotropicGrowth
from organoid.params import ParameterError, Params
from organoid.sphere_base import SphereBaseState
from organoid.sphere_compound import compound_sphere_g_l
from organoid.sphere_stroh import (core_vectors, criterion, critical_sphere_mode,
                                   degree_thresholds, frozen_interface_criterion,
                                   frozen_surface_criterion, mode_steps, sphere_blocks,
                                   sphere_threshold)
from organoid.stroh import _blocks_general
from organoid.tissue import Tissue

NH_CUSTOM = Tissue(CustomMaterial(lambda I1: 0.5 * (I1 - 2), name="nh-as-custom"))


# ---- base state -----------------------------------------------------------------------
@pytest.mark.parametrize("ag", [0.0, 0.7])
def test_base_state_volume_equilibrium_and_surface_condition(ag):
    b = SphereBaseState(Params(0.8, ag), 1.6)
    assert b.closed_form
    # volume of the grown shell: r_o^3 - r_i^3 = g^3 (1 - alpha_R^3)
    assert b.r_o ** 3 - 0.8 ** 3 == pytest.approx(1.6 ** 3 * (1 - 0.8 ** 3), rel=1e-14)
    assert float(b.T_rr(b.r_o)) == pytest.approx(-2 * ag / b.r_o, abs=1e-14)
    # dT_rr/dr + 2 (T_rr - T_tt)/r = 0 by central differences of the closed form
    r = np.linspace(0.83, b.r_o - 0.01, 7)
    h = 1e-5
    dT = (b.T_rr(r + h) - b.T_rr(r - h)) / (2 * h)
    np.testing.assert_allclose(dT + 2 * (b.T_rr(r) - b.T_tt(r)) / r, 0.0, atol=1e-8)
    # incompressible: radial elastic stretch (dr/dR)/g times lambda^2 is 1
    R = np.linspace(0.82, 0.99, 5)
    drdR = (b.r(R + h) - b.r(R - h)) / (2 * h)
    np.testing.assert_allclose(drdR / 1.6 * b.lam(b.r(R)) ** 2, 1.0, rtol=1e-8)
    # traction continuous at the interface, core uniform: p_L = 1 - T_rr(r_i)
    assert b.p_L == pytest.approx(1 - float(b.T_rr(0.8 + 1e-13)), abs=1e-10)


@pytest.mark.parametrize("growth", [IsotropicGrowth(), TangentialGrowth()])
def test_quadrature_matches_closed_form(growth):
    # neo-Hookean written as a CustomMaterial: Chebyshev multiplier, complex-step W1
    params = Params(0.85, 0.4)
    a = SphereBaseState(params, 1.7, Tissue(growth=growth))
    c = SphereBaseState(params, 1.7, Tissue(NH_CUSTOM.material, growth))
    assert not c.closed_form
    r = np.linspace(0.85, a.r_o, 9)
    np.testing.assert_allclose(c.T_rr(r), a.T_rr(r), atol=1e-12)
    np.testing.assert_allclose(c.pressure(r), a.pressure(r), atol=1e-12)
    assert c.energy() == pytest.approx(a.energy(), rel=1e-12)


def test_springs_are_refused():
    with pytest.raises(ParameterError, match="alpha_k"):
        SphereBaseState(Params(0.9, 0.0, 1.0), 1.2)


# ---- blocks ---------------------------------------------------------------------------
@pytest.mark.parametrize("l", [2, 3, 9])
def test_core_vectors_are_the_regular_powers(l):
    N = sphere_blocks(l, 1.0, 1.0, 0.37)
    W = core_vectors(l, 0.37)
    for j, lam in enumerate((l - 1, l + 1)):
        assert np.abs(N @ W[:, j] - lam * W[:, j]).max() < 1e-12 * np.abs(W[:, j]).max() * l
    assert np.allclose(np.sort(np.linalg.eigvals(N).real), [-l - 2, -l, l - 1, l + 1])


def test_blocks_are_hamiltonian_in_the_symmetric_variables():
    rng = np.random.default_rng(3)
    J = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.eye(2), np.zeros((2, 2))]])
    for _ in range(5):
        l = int(rng.integers(2, 40))
        br, bt, p, a, d, r = rng.uniform(0.2, 2.0, 6)
        L = l * (l + 1)
        D = np.diag([1, np.sqrt(L), r, np.sqrt(L) * r])
        H = D @ sphere_blocks(l, br, bt, p, a, d) @ np.linalg.inv(D) + np.diag([0, 0, 1, 1])
        assert np.abs(J @ H + H.T @ J).max() < 1e-12 * np.abs(H).max()


def test_degree_one_is_a_translation_not_a_buckling_mode():
    params = Params(0.9, 0.5)
    g = np.linspace(1.05, 3.0, 12)
    F1 = criterion(np.ones_like(g), g, params, n_steps=40).F
    F2 = criterion(2 * np.ones_like(g), g, params, n_steps=40).F
    assert np.abs(F1).max() < 1e-12           # vanishes identically in g
    assert np.abs(F2).max() > 1e-2 and np.any(np.sign(F2[:-1]) != np.sign(F2[1:]))


# ---- thresholds and the second route ----------------------------------------------------
# (alpha_R, alpha_gamma, tissue, degrees): surface and interface modes, two tissues
ROUTES = [(0.9, 0.0, None, (2, 7)), (0.9, 2.0, None, (24,)),
          (0.7, 1.5, Tissue(Gent(J_m=10.0), TangentialGrowth()), (3,))]


@pytest.mark.parametrize("aR, ag, tissue, degrees", ROUTES)
def test_two_routes_agree(aR, ag, tissue, degrees):
    kw = {} if tissue is None else {"tissue": tissue}
    params = Params(aR, ag)
    dt = degree_thresholds(params, list(degrees), **kw)
    for l, g in zip(dt.degrees, dt.g):
        assert np.isfinite(g)
        assert compound_sphere_g_l(l, params, g, **kw) == pytest.approx(g, abs=1e-6)


def test_magnus_steps_converged():
    params = Params(0.7, 1.5)
    ls = np.array([3, 11, 40])
    g1 = degree_thresholds(params, ls, xtol=1e-12).g
    g2 = degree_thresholds(params, ls, xtol=1e-12, n_steps=2 * mode_steps(ls)).g
    np.testing.assert_allclose(g1, g2, atol=1e-8)


def test_threshold_and_localisation():
    th = sphere_threshold(0.9, 0.0)
    assert th.l_cr == min(th.g_l, key=th.g_l.get) and th.g_cr == min(th.g_l.values())
    assert critical_sphere_mode(th).localisation == "surface"
    th2 = sphere_threshold(0.9, 2.0)
    assert critical_sphere_mode(th2).localisation == "interface" and th2.l_cr > 3 * th.l_cr


# ---- flat limits -------------------------------------------------------------------------
def test_surface_flat_limit_is_biot_equibiaxial():
    # frozen coefficients at a free surface, alpha_gamma = 0, equibiaxial lambda: Biot's
    # ratio lambda_1 / lambda_3 = lambda^3 = xi, xi^3 + xi^2 + 3 xi - 1 = 0; the disk's
    # blocks in plane strain give lambda^2 = xi
    xi = brentq(lambda x: x ** 3 + x ** 2 + 3 * x - 1, 0.1, 0.5)
    Z = np.zeros((2, 2))
    lam_s = brentq(lambda x: frozen_surface_criterion(
        sphere_blocks(3000, x ** -4, x ** 2, x ** -4), Z), 0.6, 0.7)
    lam_d = brentq(lambda x: frozen_surface_criterion(
        _blocks_general(3000, x ** 2, x ** -2, 1.0, 0.0), Z), 0.5, 0.6)
    assert lam_s == pytest.approx(xi ** (1 / 3), abs=1e-4)
    assert lam_d == pytest.approx(xi ** 0.5, abs=1e-3)


def _flat_interface_g(blocks_shell, blocks_core):
    return brentq(lambda g: frozen_interface_criterion(blocks_shell(g), blocks_core), 1.3, 2.2)


def test_interface_flat_limit_matches_disk_blocks_and_the_solver():
    # the same local state (B_e = diag(g^4, g^-2) against an unstressed core) through the
    # sphere's blocks (large l) and the disk's general blocks (a = sqrt(b_r b_t),
    # lambda^2 = sqrt(b_t / b_r), m = sqrt(L)): one flat problem
    l = 1000
    m = np.sqrt(l * (l + 1.0))
    g_s = _flat_interface_g(lambda g: sphere_blocks(l, g ** 4, g ** -2, g ** 4),
                            sphere_blocks(l, 1.0, 1.0, 1.0))
    g_d = _flat_interface_g(lambda g: _blocks_general(m, g ** -3, g ** 4, g, 0.0),
                            _blocks_general(m, 1.0, 1.0, 1.0, 0.0))
    assert g_s == pytest.approx(g_d, abs=1e-3)
    # the full solver's g_l approaches it like 1/l (Richardson from l = 200, 400)
    g = degree_thresholds(Params(0.9, 0.5), [200, 400], g_max=3.0).g
    assert g[0] < g[1] < g_s
    assert 2 * g[1] - g[0] == pytest.approx(g_s, abs=2e-3)


# ---- command line ---------------------------------------------------------------------
def test_cli_sphere_json(capsys):
    assert main(["threshold", "--geometry", "sphere", "--alpha-R", "0.9", "--alpha-gamma",
                 "0.5", "--l-max", "10", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["geometry"] == "sphere" and {"g_cr", "l_cr", "g_l"} <= set(d)
    assert d["g_l"][str(d["l_cr"])] == d["g_cr"] == min(d["g_l"].values())
    assert sorted(map(int, d["g_l"])) == list(range(2, 11))


BAD = {"m-max with sphere": ["--geometry", "sphere", "--alpha-R", "0.9", "--m-max", "5"],
       "springs": ["--geometry", "sphere", "--alpha-R", "0.9", "--alpha-k", "1"],
       "l-max with disk": ["--alpha-R", "0.9", "--l-max", "5"],
       "l-max 1": ["--geometry", "sphere", "--alpha-R", "0.9", "--l-max", "1"],
       "geometry": ["--geometry", "cube", "--alpha-R", "0.9"],
       "alpha_R": ["--geometry", "sphere", "--alpha-R", "1.2"]}


@pytest.mark.parametrize("argv", BAD.values(), ids=BAD.keys())
def test_cli_bad_input(argv, capsys):
    assert main(["threshold", *argv]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and err[0].startswith("organoid: error:")


# ---- the claims of docs/results/sphere.md against the committed data --------------------
def test_results_page_claims_hold_in_the_data():
    import csv
    from pathlib import Path
    path = Path(__file__).resolve().parents[1] / "paper" / "figures" / "sphere_compare.csv"
    rows = list(csv.DictReader(path.open()))
    # "the sphere folds earlier than the disk at every point"
    assert all(float(r["g_cr_sphere"]) < float(r["g_cr_disk"]) for r in rows)
    # "the second route": within the 1e-6 of the brief
    assert all(abs(float(r["route_diff"])) < 1e-6 for r in rows)
    grid = [r for r in rows if r["case"] == "grid"]
    # "surface modes alike at alpha_R = 0.9": l_cr = m_cr where both are surface modes
    both = [r for r in grid if r["alpha_R"] == "0.9" and r["loc_disk"] == r["loc_sphere"]
            == "surface"]
    assert both and all(r["l_cr"] == r["m_cr"] for r in both)
    # "the disk keeps m = 2 at alpha_R = 0.7", the sphere moves to the interface
    thick = [r for r in grid if r["alpha_R"] == "0.7"]
    assert all(r["m_cr"] == "2" for r in thick)
    assert any(r["loc_sphere"] == "interface" and r["loc_disk"] == "surface" for r in thick)
    # "the sphere's transition is at a lower alpha_gamma": first interface point per alpha_R
    for aR in ("0.7", "0.8", "0.9"):
        rr = sorted((r for r in grid if r["alpha_R"] == aR), key=lambda r: float(r["alpha_gamma"]))
        first = [next((float(r["alpha_gamma"]) for r in rr if r[k] == "interface"), np.inf)
                 for k in ("loc_sphere", "loc_disk")]
        assert first[0] < first[1]
    # presets: surface modes of similar degree, a smaller difference than for the disk
    pre = {r["case"]: r for r in rows if r["case"] != "grid"}
    assert all(r["loc_sphere"] == "surface" for r in pre.values())
    assert abs(int(pre["lis1"]["l_cr"]) - int(pre["wild_type"]["l_cr"])) <= 1
    ds = float(pre["lis1"]["g_cr_sphere"]) - float(pre["wild_type"]["g_cr_sphere"])
    dd = float(pre["lis1"]["g_cr_disk"]) - float(pre["wild_type"]["g_cr_disk"])
    assert 0 < ds < dd
