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
@pytest.mark.mpi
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
@pytest.mark.mpi
def test_the_3d_hessian_has_six_rigid_zeros_and_the_clusters_of_l2_and_l3(coarse_state):
    from organoid.drivers.sphere3d import cluster_of
    ms = coarse_state["modes"]
    rigid = [m for m in ms if m.is_rigid]
    assert len(rigid) == 6 and all(abs(m.eigenvalue) < 1e-6 for m in rigid)
    # the inertia: nothing below -delta, exactly the six rigid ones in (-delta, delta)
    assert coarse_state["below"] == 0 and coarse_state["below_plus"] == 6
    others = sorted((m for m in ms if not m.is_rigid), key=lambda m: m.eigenvalue)
    # at g near 1 the poloidal and the toroidal l = 2 families lie within a per cent of
    # each other, so their eigenvectors mix: the lowest ten modes are of degree 2
    # (2 x (2 l + 1)), within a per cent of one another
    deg2 = [m.eigenvalue for m in others if m.l == 2]
    assert len(deg2) == 10 and all(m.l == 2 for m in others[:10])
    assert (deg2[-1] - deg2[0]) / deg2[0] < 0.01
    # then exactly 2 l + 1 = 7 poloidal modes of degree 3, well above, within a fraction
    # of a per cent of one another
    c3 = cluster_of(ms, 3)
    assert len(c3) == 7 and (c3[-1] - c3[0]) / c3[0] < 0.005
    assert c3[0] > deg2[-1] * 1.05
    assert not [m for m in others if m.l == 3 and not m.poloidal and m.eigenvalue < c3[-1]]


def test_the_committed_3d_check_agrees_with_stroh():
    from organoid.sphere_stroh import sphere_threshold
    d = json.loads(DATA.read_text())
    th = sphere_threshold(d["alpha_R"], d["alpha_gamma"])
    assert math.isclose(d["stroh"]["g_cr"], th.g_cr, rel_tol=1e-9)
    assert d["stroh"]["l_cr"] == th.l_cr
    from organoid.drivers.sphere3d import crossing
    from organoid.fem.ball3d import Mode3D
    for m in d["meshes"]:
        ok = [s for s in m["states"] if s["status"] == "ok"]
        assert ok, m
        for s in ok:
            # the six rigid modes, seen both by the eigenvectors and by the inertia; a
            # negative count goes with a negative lowest eigenvalue
            assert s["rigid_count"] == 6 and s["zero"] == 6
            lowest = min(e["eigenvalue"] for e in s["eigenvalues"] if e["kind"] != "rigid")
            assert (s["negative"] > 0) == (lowest < 0), s["g"]
        c = m["clusters_at_last_state"]
        for key, v in c.items():
            if key.startswith("l="):
                assert v["count"] == v["expected"] == 2 * int(key[2:]) + 1, (key, v)
        # the crossing again from the stored eigenvalues
        recs = [{"g": s["g"], "status": "ok",
                 "modes": [Mode3D(e["eigenvalue"], e["rigid"], e["degree"], e["radial"])
                           for e in s["eigenvalues"]]} for s in ok]
        x = m["crossing_l_cr"]
        again = crossing(recs, d["stroh"]["l_cr"])
        assert math.isclose(again["g"], x["g"], rel_tol=1e-12) and again["kind"] == x["kind"]
        assert math.isclose(x["relative_to_stroh"], x["g"] / th.g_cr - 1, rel_tol=1e-9)
        assert x["stable_to"] == max(s["g"] for s in ok if s["negative"] == 0)
        if m.get("bracket"):
            assert m["bracket"][0] == ok[-1]["g"] < m["bracket"][1]
        # the zero of the l_cr cluster's mean, again from the states where it is whole
        l = d["stroh"]["l_cr"]
        whole = [(s["g"], sum(v) / len(v)) for s in ok
                 for v in [sorted(e["eigenvalue"] for e in s["eigenvalues"]
                                  if e["kind"] == "poloidal" and e["l"] == l)]
                 if len(v) == 2 * l + 1]
        xm = m["mean_crossing_l_cr"]
        (g0, a), (g1, b) = [p for p in whole if p[0] in xm["from"]]
        assert g1 > g0
        assert math.isclose(xm["g"], g1 + b * (g1 - g0) / (a - b), rel_tol=1e-12)
    claim = d["claim"]
    fine = d["meshes"][-1]
    rels = [fine["mean_crossing_l_cr"][k] for k in ("relative_to_stroh",
                                                     "quadratic_relative_to_stroh")]
    assert claim["mean_relative_to_stroh"] == rels
    assert claim["turn_relative_to_stroh"] == fine["crossing_l_cr"]["relative_to_stroh"]
    assert claim["within"] == (max(map(abs, rels)) <= claim["tolerance"])


def test_the_docs_block_is_what_the_script_writes():
    U = load_update_readme()
    page = ROOT / "docs" / "results" / "sphere.md"
    now, generated = U.blocks(page)["sphere_3d_check"]
    script = load_paper_script("sphere_3d_check")
    assert generated == script.markdown(json.loads(DATA.read_text())).strip()
    assert now == generated
