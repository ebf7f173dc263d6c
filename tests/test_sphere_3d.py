"""The ball on a tetrahedral mesh (organoid.fem.ball3d, organoid.drivers.sphere3d): the
radial base state is a 3D equilibrium, the Hessian there has the six rigid zero modes and
the 2 l + 1 fold clusters of the spherical harmonics, and the committed 3D check
(paper/sphere_3d_check.py) agrees with the package's Stroh thresholds and its docs block."""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from _helpers import load_paper_script, load_update_readme

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "paper" / "figures" / "sphere_3d_check.json"
ALPHA_R, G = 0.75, 1.1
# the coarse mesh of the fast checks: (h shell, h core, h interface)
COARSE = (0.3, 0.4, 0.3)


@pytest.fixture(scope="module")
def coarse_state():
    """The radial state at G interpolated on the coarse mesh, the Newton polish from it,
    and the Hessian's lowest modes at the polished state."""
    from organoid.drivers.sphere3d import INERTIA_SHIFT
    from organoid.fem.ball3d import modes
    from organoid.params import Params
    from organoid.drivers.sphere3d import build
    ball = build(Params(ALPHA_R, 0.0), *COARSE)
    base = ball.set_radial(G)
    nw = ball.newton()
    out = {"ball": ball, "base": base, "energy_interp": ball.total_energy(),
           "residual_interp": nw.residual_norm()}
    out["iterations"] = nw.solve()
    out["residual"] = nw.residual_norm()
    out["energy"] = ball.total_energy()
    out["volume_change"] = ball.volume_change()
    st = ball.stability(nev=20, target=-1e-3)
    st.spectrum()
    out["modes"] = modes(ball, st, 20)
    out["below"] = st.inertia(shift=-INERTIA_SHIFT).unstable
    out["below_plus"] = st.inertia(shift=INERTIA_SHIFT).unstable
    return out


@pytest.mark.fem
def test_the_interpolated_radial_state_is_a_3d_equilibrium(coarse_state):
    s = coarse_state
    # Newton from the interpolant converges fast and barely moves the energy: the
    # interpolant is the discrete equilibrium up to the mesh error
    assert s["iterations"] <= 5 and s["residual"] < 1e-9
    assert abs(s["volume_change"]) < 1e-9
    e_th = s["base"].energy()
    assert abs(s["energy"] / e_th - 1) < 0.05
    assert abs(s["energy_interp"] / e_th - 1) < 0.05


@pytest.mark.fem
def test_the_3d_hessian_has_six_rigid_zeros_and_a_five_fold_l2_cluster(coarse_state):
    from organoid.drivers.sphere3d import cluster_of
    ms = coarse_state["modes"]
    rigid = [m for m in ms if m.is_rigid]
    assert len(rigid) == 6 and all(abs(m.eigenvalue) < 1e-6 for m in rigid)
    # the inertia: nothing below -delta, exactly the six rigid ones in (-delta, delta)
    assert coarse_state["below"] == 0 and coarse_state["below_plus"] == 6
    others = sorted((m for m in ms if not m.is_rigid), key=lambda m: m.eigenvalue)
    # the lowest mode is poloidal of degree 2, and so are exactly 2 l + 1 = 5 of the
    # computed ones, within a fraction of a per cent of one another
    assert others[0].poloidal and others[0].l == 2
    c2 = cluster_of(ms, 2)
    assert len(c2) == 5
    assert (c2[-1] - c2[0]) / c2[0] < 0.01
    # the next poloidal degree lies well above the cluster
    c3 = cluster_of(ms, 3)
    assert c3 and c3[0] > c2[-1] * 1.05


def test_the_committed_3d_check_agrees_with_stroh():
    from organoid.sphere_stroh import sphere_threshold
    d = json.loads(DATA.read_text())
    th = sphere_threshold(d["alpha_R"], d["alpha_gamma"])
    assert math.isclose(d["stroh"]["g_cr"], th.g_cr, rel_tol=1e-9)
    assert d["stroh"]["l_cr"] == th.l_cr
    for m in d["meshes"]:
        ok = [s for s in m["states"] if s["status"] == "ok"]
        assert ok, m
        for s in ok:
            # the six rigid modes, seen both by the eigenvectors and by the inertia
            assert s["rigid_count"] == 6 and s["zero"] == 6 and s["negative"] == 0
        c = m["clusters_at_last_state"]
        for key, v in c.items():
            if key.startswith("l="):
                assert v["count"] == v["expected"] == 2 * int(key[2:]) + 1, (key, v)
        x = m["crossing_l_cr"]
        if x["relative_to_stroh"] is not None:
            assert math.isclose(x["relative_to_stroh"], x["g"] / th.g_cr - 1, rel_tol=1e-9)


def test_the_docs_block_is_what_the_script_writes():
    U = load_update_readme()
    page = ROOT / "docs" / "results" / "sphere.md"
    now, generated = U.blocks(page)["sphere_3d_check"]
    script = load_paper_script("sphere_3d_check")
    assert generated == script.markdown(json.loads(DATA.read_text())).strip()
    assert now == generated
