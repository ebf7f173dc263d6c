"""The ball by axisymmetric finite elements (organoid.fem.energy.BALL) against its radial
base state (organoid.sphere_base) and the spherical Stroh solver (organoid.sphere_stroh),
and the committed FE-vs-Stroh table (paper/sphere_fe_table.py)."""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from _helpers import load_paper_script

ROOT = Path(__file__).resolve().parents[1]
TABLE = ROOT / "paper" / "figures" / "sphere_fe_table.csv"


def _table_module():
    return load_paper_script("sphere_fe_table")


def _rows():
    with TABLE.open() as fh:
        return list(csv.DictReader(fh))


def _row(aR, ag, res):
    return next(r for r in _rows() if float(r["alpha_R"]) == aR
                and float(r["alpha_gamma"]) == ag and r["resolution"] == res)


# ---- pure functions ----------------------------------------------------------------------
def test_legendre_amplitudes_find_the_degree():
    from scipy.special import eval_legendre

    from organoid.fem.observables import legendre_amplitudes
    theta = np.linspace(0.0, np.pi, 193)
    for l in (2, 5, 13):
        amp = legendre_amplitudes(theta, 0.3 * eval_legendre(l, np.cos(theta)), 30)
        assert int(np.argmax(amp)) == l
        # orthonormal basis: |c_l| = 0.3 ||P_l|| = 0.3 sqrt(2 / (2 l + 1))
        assert amp[l] == pytest.approx(0.3 * math.sqrt(2.0 / (2 * l + 1)), rel=1e-3)
        assert np.max(np.delete(amp, l)) < 1e-2 * amp[l]


def test_ball_mesh_layout_resolves_degree_and_interface():
    from organoid.fem.mesh import BALL_RESOLUTIONS, ball_cells
    for res, spec in BALL_RESOLUTIONS.items():
        for aR, l in ((0.7, 10), (0.9, 24), (0.9, 3)):
            c = ball_cells(aR, res, l)
            # cells per wavelength 2 pi / (l + 1/2) of P_l on (0, pi)
            assert 2 * c["n_theta"] / (l + 0.5) >= spec["cells_per_wavelength"] - 1e-12
            assert c["n_theta"] % 2 == 0
            # radial spacing: n_theta h_r <= kappa
            assert c["n_theta"] * (1 - aR) / c["n_cortex"] <= spec["kappa"] + 1e-12


# ---- FE model ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def coarse_ball():
    from organoid.drivers.radial import RadialProblem
    from organoid.fem.energy import BALL, OrganoidModel
    from organoid.fem.mesh import build_mesh
    from organoid.params import Params
    params = Params(0.9, 0.5)
    om = build_mesh(0.9, "coarse", resolve_mode=5, geometry="sphere")
    rp = RadialProblem(params, om, model=OrganoidModel(geometry=BALL), nev=6)
    yield rp
    rp.destroy()


@pytest.mark.fem
@pytest.mark.mpi
def test_energy_of_radial_state_is_the_ball_energy(coarse_ball):
    """The assembled FE energy at the interpolated radial state equals the closed-form
    energy 4 pi [int W r^2 dr + alpha_gamma r_o^2] of organoid.sphere_base: the 2 pi R
    weights, the hoop stretch and the 3D invariant W(I1 - 1) together."""
    from organoid.fem import compat
    from organoid.sphere_base import SphereBaseState
    rp = coarse_ball
    for g in (1.2, 1.5):
        rp.set_base(g)
        e = compat.assemble_scalar(compat.form(rp.energy.total), rp.comm)
        dv = compat.assemble_scalar(compat.form(rp.energy.volume_change), rp.comm)
        ref = SphereBaseState(rp.params, g).energy()
        assert e == pytest.approx(ref, rel=1e-6)
        assert abs(dv) < 1e-6 * 4 * math.pi / 3


@pytest.mark.fem
def test_polish_keeps_the_radial_state(coarse_ball):
    rp = coarse_ball
    its = rp.at(1.4)
    assert rp.polished and its <= 3


@pytest.mark.fem
def test_spectrum_below_threshold(coarse_ball):
    """Below g_cr (Stroh 1.5932 at (0.9, 0.5)) the Hessian has no unstable direction, every
    computed eigenvalue is positive and each eigenvector is one Legendre mode (each degree
    once: the axisymmetric member of its 2 l + 1)."""
    rp = coarse_ball
    rp.at(1.55)
    spec = rp.spectrum()
    assert rp.inertia().unstable == 0
    assert all(p.eigenvalue > 0 for p in spec.pairs)
    modes = [p for p in spec.pairs if p.m >= 2]
    assert len(modes) >= 3 and all(p.purity > 0.99 for p in modes)
    assert len({p.m for p in modes}) == len(modes)


def test_no_mirror_sector():
    from organoid.fem.energy import BALL, OrganoidModel
    from organoid.params import ParameterError
    with pytest.raises(ParameterError):
        OrganoidModel(geometry=BALL, contact_stiffness=1.0)
    with pytest.raises(ParameterError):
        OrganoidModel(geometry="cube")


# ---- the threshold against Stroh ----------------------------------------------------------
# Tolerance of the coarse mesh: the committed table's coarse rows (mesh convergence in
# paper/figures/sphere_fe_table.md) have |FE/Stroh - 1| below it at every point (largest
# 1.4e-3, at the interface point (0.8, 1.0); the default mesh is within 4e-4 everywhere).
COARSE_TOL = 2e-3


@pytest.mark.fem
@pytest.mark.mpi
def test_fe_threshold_coarse_interface():
    """check_threshold on the coarse ball mesh at an interface point: FE g_cr within
    COARSE_TOL of Stroh, the same degree and localisation, and the committed table's
    coarse row reproduced (the surface point: test_check_threshold_json)."""
    from organoid.drivers.radial import check_threshold
    from organoid.fem.energy import BALL, OrganoidModel
    from organoid.params import Params
    point = (0.8, 1.0)
    th = check_threshold(Params(*point), "coarse", model=OrganoidModel(geometry=BALL))
    assert th.geometry == "sphere"
    assert abs(th.rel_diff) < COARSE_TOL
    assert th.m_cr == th.m_cr_stroh
    row = _row(*point, "coarse")
    assert row["loc_stroh"] == "interface" and th.localisation == "interface"
    assert th.g_cr == pytest.approx(float(row["g_cr_fe"]), abs=2e-6)  # brentq xtol 1e-6
    assert th.g_cr_stroh == pytest.approx(float(row["g_cr_stroh"]), abs=1e-8)


def test_committed_table_claims():
    """The docs page's claims against the data: at least 12 points with interface modes,
    FE within 0.5 % of Stroh on the finer mesh, the coarse rows within COARSE_TOL, the
    critical degree equal, and the markdown is what the script writes from the CSV."""
    mod = _table_module()
    rows = _rows()
    fine = [r for r in rows if r["resolution"] == "default"]
    assert len(fine) >= 12
    assert sum(r["loc_stroh"] == "interface" for r in fine) >= 4
    assert all(abs(float(r["rel_diff"])) <= mod.TOLERANCE for r in fine)
    assert all(abs(float(r["rel_diff"])) < COARSE_TOL for r in rows
               if r["resolution"] == "coarse")
    # the critical degree: Stroh's for every surface mode, a pure Legendre mode; where it
    # differs, an interface mode of a neighbouring degree in the flat band, whose Stroh g_l
    # is closer to g_cr than the discretisation error of the row
    assert all(float(r["purity_fe"]) > 0.9 for r in rows)
    assert all(r["l_cr_fe"] == r["l_cr_stroh"] for r in rows if r["loc_stroh"] == "surface")
    for r in (r for r in rows if r["l_cr_fe"] != r["l_cr_stroh"]):
        assert r["loc_stroh"] == "interface"
        assert abs(int(r["l_cr_fe"]) - int(r["l_cr_stroh"])) <= 2
        assert abs(float(r["g_l_stroh_at_l_fe"]) / float(r["g_cr_stroh"]) - 1) \
            < abs(float(r["rel_diff"]))
    assert all(r["loc_fe"] == r["loc_stroh"] for r in rows)
    rows.sort(key=lambda r: (mod.POINTS.index((float(r["alpha_R"]), float(r["alpha_gamma"]))),
                             mod.RESOLUTIONS.index(r["resolution"])))
    assert (ROOT / "paper" / "figures" / "sphere_fe_table.md").read_text() == mod.table(rows)


@pytest.mark.slow
@pytest.mark.fem
def test_committed_table_recomputed():
    """Every row of the committed table recomputed (both meshes)."""
    mod = _table_module()
    for r in _rows():
        new = mod.compute_row(float(r["alpha_R"]), float(r["alpha_gamma"]), r["resolution"])
        assert float(new["g_cr_fe"]) == pytest.approx(float(r["g_cr_fe"]), abs=2e-6)
        assert new["l_cr_fe"] == int(r["l_cr_fe"]) and new["loc_fe"] == r["loc_fe"]


@pytest.mark.slow
@pytest.mark.fem
def test_inertia_path_no_spurious_mode():
    """The spurious-mode check of the disk on the ball: along the radial path the discrete
    unstable count never exceeds the Stroh count of degrees with g_l < g (1 + tol), at an
    interface point, default mesh."""
    from organoid.drivers.radial import g_path, inertia_path
    from organoid.fem.energy import BALL, OrganoidModel
    from organoid.params import Params
    rows = inertia_path(Params(0.8, 1.0), g_path(1.5, 1.76, 0.04), "cr", "default", "polar",
                        m_max=60, model=OrganoidModel(geometry=BALL))
    assert not any(r["spurious"] for r in rows)
    assert rows[-1]["unstable_fe"] > 0  # past the threshold: the count is measured


# ---- command line -------------------------------------------------------------------------
BAD = {"springs": ["--alpha-R", "0.9", "--alpha-k", "1"],
       "gmsh": ["--alpha-R", "0.9", "--mesh-kind", "gmsh"],
       "geometry": ["--alpha-R", "0.9", "--geometry", "cube"],
       "alpha_R": ["--alpha-R", "1.5"]}


@pytest.mark.parametrize("argv", BAD.values(), ids=BAD.keys())
def test_check_threshold_bad_input(argv, capsys):
    from organoid.cli import main
    args = ["check-threshold", *argv]
    if "--geometry" not in argv:
        args += ["--geometry", "sphere"]
    assert main(args) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and err[0].startswith("organoid: error:")


@pytest.mark.fem
def test_check_threshold_json(capsys):
    from organoid.cli import main
    assert main(["check-threshold", "--geometry", "sphere", "--alpha-R", "0.9",
                 "--alpha-gamma", "0.5", "--resolution", "coarse", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["geometry"] == "sphere"
    assert {"g_cr_fe", "g_cr_stroh", "l_cr_fe", "l_cr_stroh", "rel_diff"} <= set(d)
    assert d["l_cr_fe"] == d["l_cr_stroh"] and abs(d["rel_diff"]) < COARSE_TOL
    row = _row(0.9, 0.5, "coarse")
    assert row["loc_stroh"] == "surface" and d["localisation_fe"] == "surface"
    assert d["g_cr_fe"] == pytest.approx(float(row["g_cr_fe"]), abs=2e-6)
