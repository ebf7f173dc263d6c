"""The seeded defect (organoid.fem.imperfection, perturb "defect"), the crease study's
generic pieces (organoid.drivers.crease, organoid.fem.contact.near_contact), and the
committed crease runs against their summary and its text (paper/crease.py)."""
import json
import math

import numpy as np
import pytest

from _helpers import ROOT, load_paper_script, load_update_readme, one_line_exit_2

from organoid.drivers.config import ConfigError, StudyConfig
from organoid.drivers.crease import crossing, onset
from organoid.fem.contact import near_contact
from organoid.fem.imperfection import check_width, defect_shape
from organoid.params import ParameterError

AR = 0.9


def test_defect_shape_depth_width_and_support():
    eps, w = 2e-3, 0.05
    R = np.array([1.0, 1.0, 1.0, AR, 0.5, 1.0])
    T = np.array([0.0, w, -w, 0.0, 0.0, 2 * math.pi - w])
    d = defect_shape(R, T, AR, eps, w)
    ur = d[0] * np.cos(T) + d[1] * np.sin(T)
    ut = -d[0] * np.sin(T) + d[1] * np.cos(T)
    assert ur[0] == pytest.approx(-eps, rel=1e-14)            # inward, depth eps on the axis
    assert ur[1] == pytest.approx(-eps * math.exp(-0.5), rel=1e-14)   # the width
    assert ur[2] == pytest.approx(ur[1], rel=1e-14)           # even about the axis
    assert ur[5] == pytest.approx(ur[1], rel=1e-12)           # 2 pi periodic
    assert ur[3] == 0 and ur[4] == 0                          # nothing in the lumen
    assert np.all(np.abs(ut) < 1e-18)                         # radial
    # on the symmetry edges the dent has no e_2 component (the half disk's conditions)
    edge = defect_shape(np.linspace(0, 1, 7), np.full(7, math.pi), AR, eps, w)
    assert np.all(edge[1] == 0) and np.all(defect_shape(np.ones(1), np.zeros(1), AR, eps,
                                                       w)[1] == 0)


@pytest.mark.parametrize("bad", [0.0, -0.1, 4.0, float("nan"), "x"])
def test_defect_width_validated(bad):
    with pytest.raises(ParameterError):
        check_width(bad)
    with pytest.raises(ConfigError):
        StudyConfig(perturb="defect", defect_width=bad)


def test_defect_width_needs_the_defect():
    with pytest.raises(ConfigError, match="defect"):
        StudyConfig(perturb="stroh", defect_width=0.1)


@pytest.mark.fem
@pytest.mark.parametrize("domain", ["half", "disk"])
def test_defect_imperfection_on_the_mesh(domain):
    """Compatible with the Dirichlet conditions, largest at R = 1 on the axis, amplitude
    eps, and confined to the cortex near Theta = 0."""
    from organoid.fem.imperfection import check_compatible, defect_imperfection
    from organoid.fem.mesh import build_mesh, dof_coordinates
    from organoid.params import Params
    om = build_mesh(AR, "coarse", "polar", domain=domain)
    eps, w = 3e-3, 0.1
    imp = defect_imperfection(om, Params(AR, 0.0), eps, w)
    assert imp.kind == "defect" and imp.width == w and imp.amplitude == eps
    assert check_compatible(imp, om) < 1e-14
    V = imp.dX.function_space
    xi = dof_coordinates(V, om)
    vals = imp.dX.x.array.reshape(-1, 2)
    norm = np.linalg.norm(vals, axis=1)
    k = int(np.argmax(norm))
    assert norm[k] == pytest.approx(eps, rel=1e-12)
    R, T = xi[:, 0], np.angle(np.exp(1j * xi[:, 1]))
    assert R[k] == pytest.approx(1.0) and abs(T[k]) < 1e-12
    assert np.all(norm[R < AR - 1e-12] == 0)
    assert np.all(norm[np.abs(T) > 6 * w] < 1e-6 * eps)


def test_defect_options_reach_postbuckle(capsys, tmp_path):
    base = ["postbuckle", "--alpha-R", "0.9", "--g-max", "1.2", "--resolution", "coarse",
            "--out", str(tmp_path / "o")]
    one_line_exit_2(base + ["--perturb", "defect", "--defect-width", "0"], capsys,
                    ["--defect-width"])
    one_line_exit_2(base + ["--defect-width", "0.1"], capsys, ["--defect-width"])


def test_near_contact_finds_the_touching_points_only():
    """Two long sides of a thin closed rectangle, 0.01 apart: every vertex is near the
    opposite side but those at the short ends, whose nearby segments are their neighbours
    along the polyline (which do not count)."""
    x = np.linspace(0, 1, 21)
    top = np.stack([x, np.full_like(x, 0.01)], axis=1)
    bottom = np.stack([x[::-1], np.zeros_like(x)], axis=1)
    v = np.vstack([top, bottom])
    near = near_contact(v, 0.02)
    assert np.all(near[2:19]) and np.all(near[23:40])
    assert not np.any(near[[0, 20, 21, 41]])
    assert not np.any(near_contact(v, 0.005))
    # a circle: no vertex near a segment but its own neighbours
    t = np.linspace(0, 2 * math.pi, 40, endpoint=False)
    assert not np.any(near_contact(np.stack([np.cos(t), np.sin(t)], axis=1), 0.1))


def test_crossing_interpolates_the_sign_change():
    g = np.array([1.2, 1.3, 1.4, 1.5])
    assert crossing(g, 2.0 * (g - 1.37)) == pytest.approx(1.37)
    assert crossing(g[::-1], (2.0 * (g - 1.37))[::-1]) == pytest.approx(1.37)
    assert crossing(g, g - 1.0) is None


def test_onset_is_the_first_state_in_contact():
    rows = [{"g": 1.0 + 0.1 * k, "contact_pairs": c, "depth0": 0.01 * k,
             "contact_length": 0.0} for k, c in enumerate([0, 0, 3, 0, 5])]
    o = onset(rows)
    assert o["g"] == pytest.approx(1.2) and o["g_before"] == pytest.approx(1.1)
    assert onset(rows[:2]) is None


# ---- the committed runs, their summary and its text --------------------------------------
crease = load_paper_script("crease")


def _committed():
    # the summary is committed with its runs: missing, it is a failure, not a skip
    assert crease.SUMMARY.exists(), \
        f"{crease.SUMMARY} is missing (python paper/crease.py --summary)"
    return json.loads(crease.SUMMARY.read_text())


def test_summary_is_computed_from_the_run_directories():
    assert _committed() == json.loads(json.dumps(crease.summary()))


def test_every_case_has_its_full_study():
    """Each case ran the full study (with the comparison) at the largest depth; the other
    depths are among the listed ones, each run to its onset or to g_stop."""
    data = _committed()
    assert {c["case"] for c in data["cases"]} == set(crease.CASES)
    for c in data["cases"]:
        full = [r for r in c["runs"] if r["eps"] == crease.FULL]
        assert len(full) == 1 and full[0]["compared"]
        for r in c["runs"]:
            assert r["eps"] in crease.AMPLITUDES
            assert r["status"] in ("completed", "failed")
            assert r["compared"] == (r["eps"] == crease.FULL)


def test_the_page_shows_the_summary():
    page = ROOT / "docs" / "results" / "beyond.md"
    shown, written = load_update_readme().blocks(page)["crease"]
    assert written is not None and shown == written.strip("\n")
    assert written.strip() == crease.markdown(_committed()).strip()


@pytest.mark.fem
def test_postbuckle_runs_with_the_defect(tmp_path):
    """`postbuckle --perturb defect`: the dent is the run's imperfection (run.json), it
    respects the conditions, and the boundary is deepest on the axis."""
    import csv as _csv
    from organoid.cli import main
    out = tmp_path / "o"
    rc = main(["postbuckle", "--alpha-R", "0.9", "--g-max", "1.1", "--resolution", "coarse",
               "--continuation", "natural", "--perturb", "defect", "--imperfection", "1e-3",
               "--defect-width", "0.1", "--no-stability", "--no-progress", "--xdmf-every",
               "-1", "--out", str(out)])
    assert rc == 0
    imp = json.loads((out / "run.json").read_text())["imperfection"]
    assert imp["type"] == "defect" and imp["width"] == 0.1 and imp["amplitude"] == 1e-3
    assert imp["bc_violation"] < 1e-14
    rows = list(_csv.DictReader(open(out / "observables.csv")))
    assert float(rows[-1]["theta_furrow"]) == pytest.approx(0.0, abs=1e-12)


def test_a_refined_case_is_compared_with_the_case_it_refines():
    """refinement(): the full study of the refined case against its base's, the changes
    of onset, g_E and where the crease opens; missing values give no change."""
    def case(name, h, onset, g_E, opens):
        return {"case": name, "runs": [
            {"eps": crease.FULL, "h_min": h, "dofs": int(1 / h), "onset_g": onset, "g_E": g_E,
             "opens_at": opens},
            {"eps": 1e-3, "h_min": h, "dofs": 1, "onset_g": 9.0, "g_E": None,
             "opens_at": None}]}
    base = case("b", 0.02, 1.68, 1.6772, 1.62)
    fine = case("f", 0.01, 1.70, 1.6790, None)
    r = crease.refinement(fine, base)
    assert r["of"] == "b" and r["eps"] == crease.FULL
    assert r["h_min"] == [0.02, 0.01] and r["onset_g"] == [1.68, 1.70]
    assert r["onset_g_change"] == pytest.approx(0.02)
    assert r["g_E_change"] == pytest.approx(0.0018)
    assert r["opens_at_change"] is None
    # every refined case names a case of the study and runs its full depth
    for name, c in crease.CASES.items():
        if "refinement_of" in c:
            assert c["refinement_of"] in crease.CASES
            assert crease.FULL in crease.amplitudes_of(name)
            assert crease.refine_of(name)[1] > crease.refine_of(c["refinement_of"])[1]
