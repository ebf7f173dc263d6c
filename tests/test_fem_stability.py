"""FE linear stability (organoid.numerics.stability): quick checks on the coarse polar mesh.

Reference values are computed in the tests: Stroh thresholds by organoid.stroh, the
pressure-unknown count by the discretisation.  Correct under ``mpirun -n 2 python -m pytest``
(collective calls on every rank, output checked on rank 0).
"""
import csv
import io
import json
from contextlib import redirect_stdout

import numpy as np
import pytest

pytestmark = pytest.mark.fem

P_SURFACE = (0.9, 0.5)  # surface-wrinkling regime, Stroh m_cr = 5


@pytest.fixture(scope="module")
def problem():
    from organoid.drivers.radial import make_problem
    from organoid.params import Params
    pr = make_problem(Params(*P_SURFACE), "coarse")
    yield pr
    pr.destroy()


@pytest.fixture(scope="module")
def stroh():
    from organoid.stroh import critical_threshold
    return critical_threshold(*P_SURFACE)


def test_unloaded_state_is_stable_and_B_has_full_rank(problem):
    """At g = 1 (stress free) K is positive on ker B: the inertia has exactly n_p negative
    directions (Haynsworth), so B has full rank and there is no unstable mode."""
    problem.at(1.0)
    ine = problem.inertia()
    assert ine.zero == 0
    assert ine.negative == problem.n_pressure
    assert ine.unstable == 0
    spec = problem.spectrum()
    assert spec.smallest.eigenvalue > 0


@pytest.mark.mpi
def test_spectrum_and_inertia_agree(problem, stroh):
    """Sylvester: the negative eigenvalues of H x = lambda M x (infinite ones excluded: the
    pressure and Dirichlet directions) are the unstable directions counted by the inertia."""
    g = stroh.g_cr * 1.02
    problem.at(g)
    ine = problem.inertia()
    spec = problem.spectrum(nev=ine.unstable + 4)
    negative = [p for p in spec.pairs if p.eigenvalue < 0]
    assert ine.unstable >= 1
    assert len(negative) == ine.unstable
    # eigenvectors are Fourier modes: distinct dominant wavenumbers, high purity
    assert len({p.m for p in negative}) == len(negative)
    assert min(p.purity for p in negative) > 0.9


@pytest.mark.mpi
def test_dirichlet_rows_add_no_eigenvalue(problem):
    """The Dirichlet rows have 1 in H and 0 in M (infinite eigenvalues): no eigenvalue sits
    at 1 as it would with a unit diagonal in M."""
    problem.at(1.0)
    spec = problem.spectrum(nev=4, target=1.0)
    assert all(abs(p.eigenvalue - 1.0) > 1e-6 for p in spec.pairs)


@pytest.mark.mpi
def test_fe_threshold_coarse(problem, stroh):
    """g_cr_fe on the coarse mesh within 0.5% of Stroh, same wavenumber (surface regime)."""
    from organoid.drivers.radial import fe_threshold
    th = fe_threshold(problem, stroh.g_cr, stroh=stroh)
    assert abs(th.rel_diff) < 5e-3, th.as_dict()
    assert th.m_cr == stroh.m_cr
    assert th.localisation == "surface"
    # the root: the smallest eigenvalue changes sign across g_cr_fe
    problem.at(th.g_cr * (1 - 1e-3))
    lo = problem.spectrum().smallest
    problem.at(th.g_cr * (1 + 1e-3))
    hi = problem.spectrum().smallest
    assert lo.eigenvalue > 0 > hi.eigenvalue


def test_not_bracketed_raises(problem):
    from organoid.drivers.radial import NotBracketedError, fe_threshold
    with pytest.raises(NotBracketedError):
        fe_threshold(problem, 1.3, rel_bracket=0.01, max_expand=0)


@pytest.mark.mpi
def test_inertia_counts_short_path(problem):
    """Negative directions beyond the pressure unknowns = Stroh modes with g_m < g, on a
    short path through the first crossings (g chosen off the Stroh g_m by more than the
    coarse-mesh threshold error, which is measured here)."""
    from organoid.drivers.radial import stroh_count, stroh_table
    from organoid.params import Params
    g_m = stroh_table(Params(*P_SURFACE), m_max=40, g_max=2.4)
    crossings = np.sort([gm for gm in g_m.values() if np.isfinite(gm) and gm < 2.35])
    # midpoints of the widest gaps between consecutive Stroh thresholds, and one g below all
    mids = 0.5 * (crossings[1:] + crossings[:-1])
    gaps = np.diff(crossings) / mids
    path = [0.97 * crossings[0]] + sorted(mids[np.argsort(gaps)[-3:]])
    for g in path:
        nearest = min(abs(gm / g - 1) for gm in g_m.values() if np.isfinite(gm))
        assert nearest > 3e-3, f"g = {g} too close to a Stroh g_m for the coarse mesh"
        problem.at(g)
        assert problem.inertia().unstable == stroh_count(g_m, g), g


def test_critical_eigenvector(stroh):
    from organoid.fem.mesh import build_mesh
    from organoid.drivers.radial import critical_eigenvector
    from organoid.params import Params
    om = build_mesh(P_SURFACE[0], "coarse")
    u = critical_eigenvector(Params(*P_SURFACE), stroh.g_cr, om)
    xy = u.function_space.tabulate_dof_coordinates()
    free = np.isclose(xy[:, 0], 1.0)
    a = u.x.array.reshape(-1, 2)[free]
    theta = xy[free, 1]
    ur = a[:, 0] * np.cos(theta) + a[:, 1] * np.sin(theta)
    comm = om.mesh.comm
    from mpi4py import MPI
    assert comm.allreduce(float(np.max(ur, initial=-np.inf)), op=MPI.MAX) == pytest.approx(1.0)
    assert comm.allreduce(float(np.max(np.abs(ur), initial=0)), op=MPI.MAX) == pytest.approx(1.0)
    # cos(m_cr Theta): the projection on the Stroh critical mode dominates
    th_all = np.concatenate(comm.allgather(theta))
    ur_all = np.concatenate(comm.allgather(ur))
    th_all, k = np.unique(np.round(th_all, 12), return_index=True)
    ur_all = ur_all[k]
    coef = [abs(np.trapz(ur_all * np.cos(m * th_all), th_all)) for m in range(0, 15)]
    assert int(np.argmax(coef)) == stroh.m_cr


def _run(argv):
    from mpi4py import MPI

    from organoid.cli import main
    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = main(argv)
    return rc, buf.getvalue(), MPI.COMM_WORLD.rank


def test_check_threshold_json(stroh):
    rc, out, rank = _run(["check-threshold", "--alpha-R", str(P_SURFACE[0]), "--alpha-gamma",
                          str(P_SURFACE[1]), "--resolution", "coarse", "--json"])
    assert rc == 0
    if rank == 0:
        d = json.loads(out)
        assert {"g_cr_stroh", "m_cr_stroh", "g_cr_fe", "m_cr_fe", "rel_diff"} <= set(d)
        assert d["g_cr_stroh"] == pytest.approx(stroh.g_cr, rel=1e-9)
        assert abs(d["rel_diff"]) < 5e-3
    else:
        assert out == ""


def test_inertia_command_writes_csv(tmp_path_factory):
    from mpi4py import MPI
    out = MPI.COMM_WORLD.bcast(str(tmp_path_factory.mktemp("inertia") / "path.csv"))
    rc, text, rank = _run(["inertia", "--alpha-R", "0.9", "--alpha-gamma", "0.5",
                           "--g-from", "2.0", "--g-to", "2.2", "--g-step", "0.2",
                           "--resolution", "coarse", "--m-max", "40", "--out", out])
    assert rc == 0
    if rank == 0:
        rows = list(csv.DictReader(open(out)))
        assert [float(r["g"]) for r in rows] == [2.0, 2.2]
        assert all(r["spurious"] == "0" for r in rows)
        assert "SPURIOUS" not in text


@pytest.mark.parametrize("argv", [
    ["check-threshold", "--alpha-R", "1.5", "--alpha-gamma", "0.5"],
    ["check-threshold", "--alpha-R", "0.9", "--element", "nope"],
    ["inertia", "--alpha-R", "0.9", "--g-from", "2", "--g-to", "1"],
    ["inertia", "--alpha-R", "0.9", "--g-step", "0"],
])
def test_bad_input_exit_2(argv, capsys):
    from organoid.cli import main
    from organoid.progress import launcher_rank
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    if launcher_rank() != 0:  # under mpirun only rank 0 prints
        assert err == []
        return
    assert len(err) == 1 and err[0].startswith("organoid: error:")


def test_mode_thresholds_coarse(problem, stroh):
    """Per-mode FE thresholds near m_cr follow the Stroh g_m (coarse mesh: within 1%) and
    keep their order (the critical mode is the lowest)."""
    from organoid.drivers.radial import mode_thresholds_fe
    modes = [stroh.m_cr - 1, stroh.m_cr, stroh.m_cr + 1]
    res = mode_thresholds_fe(problem, modes, stroh.g_m)
    for r in res:
        assert np.isfinite(r.g_m), r
        assert abs(r.g_m / r.g_m_stroh - 1) < 1e-2, r
    fe = {r.m: r.g_m for r in res}
    assert min(fe, key=fe.get) == stroh.m_cr


def test_continuation_tangent_pivots_are_the_symmetric_sector_inertia(problem, stroh):
    """The arclength tangent's LDL^T of the continuation Jacobian (organoid.numerics.
    arclength, "Symmetric tangent") has the pivot counts of the symmetric sector's Hessian,
    which the branch driver takes for that sector's inertia: checked past the threshold,
    where the radial state is unstable."""
    from organoid.numerics.arclength import ArclengthProblem
    problem.at(stroh.g_cr * 1.02)
    op = problem.problem
    cp = op.continuation_problem()
    ap = ArclengthProblem(cp.energy, cp.w, cp.lam, cp.lam_var, cp.bcs, terms=cp.terms,
                          lam_weight=op.lam_weight())
    try:
        t_w, _ = ap.tangent(None, 1.0)
        t_w.destroy()
        pivots = ap.jacobian_inertia()
    finally:
        ap.destroy()
    st = op.stability()
    try:
        ine = st.inertia()
    finally:
        st.destroy()
    assert ine.unstable > 0
    assert pivots == (ine.negative, ine.zero, ine.positive)
