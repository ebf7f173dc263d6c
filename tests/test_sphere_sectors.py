"""The ball's non-axisymmetric Fourier sectors (organoid.fem.sectors) and its post-buckling
run (`organoid postbuckle --geometry sphere`).

The key check of the sectors' derivation: at the spherically symmetric state the spectrum
does not depend on the order m, so sector m has the axisymmetric eigenvalues of every
degree l >= m and the same threshold for m <= l_cr (the axisymmetric FE, on the same mesh),
and for m = l_cr + 1 the Stroh threshold of that degree."""
import csv
import json
import math

import numpy as np
import pytest

from _helpers import assert_one_line_naming

from organoid.cli import main

pytestmark = pytest.mark.fem

PARAMS = (0.9, 0.5)


def test_associated_legendre_amplitudes_find_the_degree():
    from scipy.special import lpmv

    from organoid.fem.observables import associated_legendre_amplitudes
    theta = np.linspace(0.0, np.pi, 241)
    for m, l in ((1, 1), (2, 5), (3, 4), (4, 11)):
        amp = associated_legendre_amplitudes(theta, 0.7 * lpmv(m, l, np.cos(theta)), m, 20)
        assert int(np.argmax(amp)) == l
        assert np.all(amp[:m] == 0)
        assert np.max(np.delete(amp, l)) < 1e-2 * amp[l]


@pytest.fixture(scope="module")
def radial_ball():
    from organoid.drivers.radial import fe_threshold, make_problem, stroh_threshold
    from organoid.fem.energy import OrganoidModel
    from organoid.params import Params
    params = Params(*PARAMS)
    model = OrganoidModel(geometry="sphere")
    th = stroh_threshold(params, model)
    rp = make_problem(params, "coarse", resolve_mode=th.l_cr, model=model)
    fth = fe_threshold(rp, th.g_cr, stroh=th)
    yield rp, th, fth
    rp.destroy()


def test_sector_thresholds_are_the_axisymmetric_ones(radial_ball):
    from organoid.drivers.radial import sector_thresholds
    rp, th, fth = radial_ball
    l_cr = th.l_cr
    got = {s.m: s.g_cr for s in sector_thresholds(rp, [2, l_cr, l_cr + 1], th.g_cr)}
    # the same crossing as the axisymmetric problem, within the distance of either to
    # Stroh (the discretisation error of this mesh)
    tol = max(abs(fth.rel_diff), 5e-4)
    for m in (2, l_cr):
        assert abs(got[m] / fth.g_cr - 1) < tol, (m, got[m], fth.g_cr)
    # without the degrees l <= l_cr the first crossing is the next degree's
    g_next = th.g_l[l_cr + 1]
    assert got[l_cr + 1] > fth.g_cr
    assert abs(got[l_cr + 1] / g_next - 1) < max(2 * abs(fth.rel_diff), 1e-3)


@pytest.mark.mpi
def test_sector_spectrum_below_threshold(radial_ball):
    """Below g_cr: the lowest eigenvalue of sector 2 is the axisymmetric l = 2 one; the
    torsion's and sector 1's lowest are their rigid rotations (neutral, of either sign at
    the interpolated radial state), the next one positive."""
    from organoid.fem.sectors import FourierSector, sector_rotation
    rp, th, _ = radial_ball
    g = 0.95 * th.g_cr
    rp.at(g)
    axi = rp.spectrum(nev=6)
    l2 = axi.for_mode(2)
    assert l2 is not None
    for m in (0, 1, 2):
        sec = FourierSector(rp.problem, m)
        st = sec.stability(nev=4)
        rot = sector_rotation(sec)
        try:
            spec = st.spectrum()
            lams = [p.eigenvalue for p in spec.pairs]
            if m == 2:
                assert rot is None
                assert lams[0] == pytest.approx(l2.eigenvalue, rel=1e-3)
                assert spec.pairs[0].m == 2 and spec.pairs[0].purity > 0.9  # its degree
                assert st.inertia().unstable == 0
            else:
                vecs = st.eigenvectors()
                assert rot.alignment(st, vecs[0][1]) > 0.99
                assert max(rot.alignment(st, x) for _, x in vecs[1:]) < 0.1
                # the rotation is near zero on the scale of the spectrum (l = 2), the
                # next eigenvalue positive (m = 1: the translation held at the centre)
                assert abs(lams[0]) < 1e-2 * l2.eigenvalue and lams[1] > 0
                # the exact rule: psi is (almost) that eigenvector, so its harmonic
                # Rayleigh quotient is its eigenvalue, and the constraint takes a direction
                # away exactly where that eigenvalue is negative
                rest, q = rot.orthogonal(st)
                assert q == pytest.approx(lams[0], rel=0.05)
                assert rest == st.inertia().unstable - (1 if lams[0] < 0 else 0)
                for _, x in vecs:
                    x.destroy()
        finally:
            st.destroy()
            if rot is not None:
                rot.destroy()


@pytest.fixture
def shared_tmp(tmp_path):
    from organoid.fem import compat
    return compat.MPI.COMM_WORLD.bcast(tmp_path, root=0)


PB = ["postbuckle", "--geometry", "sphere", "--alpha-R", "0.9", "--alpha-gamma", "0.5",
      "--resolution", "coarse", "--no-progress", "--xdmf-every", "-1", "--g-max", "1.7"]


@pytest.mark.parametrize("extra, flag", [
    (["--contact", "ipc"], "--contact"),
    (["--domain", "disk"], "--domain"),
    (["--alpha-k", "0.1"], "--alpha-k"),
    (["--imperfection", "1e-5"], "--imperfection"),
    (["--continuation", "natural"], "--continuation"),
    (["--mesh-kind", "gmsh"], "--mesh-kind"),
    (["--sectors", "-1"], "--sectors"),
    (["--contact", "symmetry"], "--contact"),
    (["--refine-surface", "0.3", "1"], "--refine-surface"),
    (["--after-snap"], "--after-snap"),
    (["--refine-furrows", "1"], "--refine-furrows"),
])
def test_sphere_postbuckle_refuses_what_the_ball_has_not(extra, flag, shared_tmp, capsys):
    rc = main([*PB, *extra, "--out", str(shared_tmp / "o")])
    assert_one_line_naming(rc, capsys, flag)


def test_sectors_are_the_balls(shared_tmp, capsys):
    rc = main(["postbuckle", "--alpha-R", "0.9", "--alpha-gamma", "0", "--g-max", "1.5",
               "--sectors", "3", "--no-progress", "--out", str(shared_tmp / "o")])
    assert_one_line_naming(rc, capsys, "--sectors")


def test_sphere_postbuckle_run_has_the_sector_columns(shared_tmp):
    from organoid.fem.sectors import multiplicity
    out = shared_tmp / "ball"
    rc = main([*PB, "--max-steps", "3", "--sectors", "2", "--out", str(out)])
    assert rc == 0
    info = json.loads((out / "run.json").read_text())
    assert info["geometry"] == "sphere"
    assert info["stability_sectors"]["fourier_orders"] == [1, 2]
    assert info["stability_sectors"]["torsion"] is True
    assert info["stroh"]["source"] == "organoid.sphere_stroh.sphere_threshold"
    with (out / "observables.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) >= 2
    for r in rows:
        per = dict(kv.split(":") for kv in r["sector_negative_directions"].split())
        assert list(per) == ["torsion", "m1", "m2"]
        orders = {0 if k == "torsion" else int(k[1:]): int(v) for k, v in per.items()}
        nonaxi = sum(multiplicity(m) * n for m, n in orders.items())
        assert int(r["negative_directions_nonaxisymmetric"]) == nonaxi
        assert int(r["negative_directions"]) == \
            int(r["negative_directions_axisymmetric"]) + nonaxi
        assert r["unstable_orders"].split() == [k for k, v in per.items() if int(v) > 0]
        assert int(r["stable"]) == int(int(r["negative_directions"]) == 0)
        if r["eigen_solved"] == "1":
            assert math.isfinite(float(r["lambda_min"]))
            assert (float(r["lambda_min"]) < 0) == (int(r["negative_directions"]) > 0)


def _koiter(args, capsys):
    rc = main(["koiter", "--geometry", "sphere", "--resolution", "coarse", "--json", *args])
    assert rc == 0
    out = capsys.readouterr().out.strip().splitlines()
    return json.loads(out[-1]) if out else None


def test_sphere_koiter_even_degree_is_transcritical(capsys):
    """An axisymmetric P_l of even degree has int P_l^3 != 0: the reduced energy has a cubic
    term (asymmetric bifurcation) — the odd degrees' is zero (below, slow)."""
    from organoid.fem import compat
    k = _koiter(["--alpha-R", "0.8", "--alpha-gamma", "0"], capsys)
    if compat.MPI.COMM_WORLD.rank == 0:
        assert k["geometry"] == "sphere" and k["l"] == k["l_cr_stroh"]
        assert k["l"] % 2 == 0
        assert k["kind"] == "asymmetric"


@pytest.mark.slow
def test_sphere_koiter_odd_degree_is_symmetric(capsys):
    """P_l of odd degree is odd under Z -> -Z, a symmetry of the ball: no cubic term."""
    from organoid.fem import compat
    k = _koiter(["--alpha-R", "0.9", "--alpha-gamma", "0.5"], capsys)
    if compat.MPI.COMM_WORLD.rank == 0:
        assert k["l"] == k["l_cr_stroh"] and k["l"] % 2 == 1
        assert k["kind"] in ("supercritical", "subcritical")
        assert abs(k["cubic"]) < 1e-6 * abs(k["quartic"])


def test_sphere_koiter_refuses_springs(capsys):
    rc = main(["koiter", "--geometry", "sphere", "--alpha-R", "0.8", "--alpha-k", "0.1"])
    assert_one_line_naming(rc, capsys, "--alpha-k")


# ---- the committed check of the sectors at the radial state (paper/sphere_sectors_table.py)
def _sector_table():
    from _helpers import load_paper_script
    return load_paper_script("sphere_sectors_table")


def test_committed_sector_table():
    """The docs table is the script's from the data, and the data say what the page does:
    for 2 <= m <= l_cr the sector crosses where the axisymmetric FE does (closer to it than
    either is to Stroh), m = l_cr + 1 at the next degree's g_l, above g_cr; every sector
    within 0.5 % of the Stroh threshold of its degrees, closer on the finer mesh."""
    mod = _sector_table()
    rows = mod.read_rows()
    assert {(float(r["alpha_R"]), float(r["alpha_gamma"])) for r in rows} == set(mod.POINTS)
    by = {mod.key(r): r for r in rows}
    for r in rows:
        m, l_cr = int(r["order"]), int(r["l_cr_stroh"])
        err = abs(float(r["sector_vs_stroh"]))
        assert err < 0.005
        if m <= l_cr:
            assert abs(float(r["sector_vs_axisymmetric"])) < \
                max(abs(float(r["axisymmetric_vs_stroh"])), err)
            assert float(r["g_stroh_expected"]) == pytest.approx(float(r["g_cr_stroh"]))
        else:
            assert float(r["g_sector"]) > float(r["g_cr_fe"])
            assert float(r["g_stroh_expected"]) > float(r["g_cr_stroh"])
        coarse = by.get((*mod.key(r)[:2], "coarse", m))
        if r["resolution"] == "default" and coarse is not None:
            assert err < abs(float(coarse["sector_vs_stroh"]))
    assert (mod.OUT.with_suffix(".md")).read_text() == mod.table(rows)


@pytest.mark.slow
def test_committed_sector_table_recomputed():
    """The coarse rows of one point recomputed."""
    mod = _sector_table()
    old = {mod.key(r): r for r in mod.read_rows()}
    for row in mod.compute_rows(*mod.POINTS[0], "coarse"):
        ref = old[mod.key(row)]
        assert float(row["g_sector"]) == pytest.approx(float(ref["g_sector"]), abs=2e-6)
