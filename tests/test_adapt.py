"""Resolution at the furrows: a state carried onto a refinement of its mesh
(organoid.numerics.transfer), refinement in Theta windows (fem.mesh.refine_near_surface), the
furrow finder (fem.observables.furrow_angles) and the adaptive branch driver
(organoid.drivers.adapt) on the coarse mesh."""
import math

import numpy as np
import pytest


def test_furrow_angles_of_a_cosine():
    """r = 1 + a cos(m Theta) on (0, pi): minima at (2k + 1) pi / m; with -cos the symmetry
    axis Theta = 0 is a furrow too."""
    from organoid.fem.observables import furrow_angles
    t = np.linspace(0.0, math.pi, 2001)
    for m in (3, 7):
        got = furrow_angles(t, 1 + 0.1 * np.cos(m * t))
        want = [(2 * k + 1) * math.pi / m for k in range(m) if (2 * k + 1) / m <= 1]
        assert np.allclose(got, want, atol=2e-3)
        got = furrow_angles(t, 1 - 0.1 * np.cos(m * t))
        want = [2 * k * math.pi / m for k in range(m) if 2 * k / m <= 1]
        assert np.allclose(got, want, atol=2e-3)
    assert len(furrow_angles(t, np.ones_like(t))) == 0  # no furrow on a circle


@pytest.fixture(scope="module")
def meshes():
    from organoid.fem.mesh import build_mesh, refine_near_surface
    om = build_mesh(0.9, "coarse")
    return om, refine_near_surface(om, 0.5, 2, theta_windows=[(0.2, 0.6), (2.0, 2.3)])


@pytest.mark.mpi
@pytest.mark.fem
def test_refinement_stays_in_the_windows(meshes):
    """Cells outside the windows are not refined: their count and area are unchanged, and
    the windows' cells are 16 times as many (two levels) up to the conforming closure."""
    from organoid.fem import compat
    om, rm = meshes
    comm = om.mesh.comm

    def split(mesh):
        tdim = mesh.topology.dim
        n = mesh.topology.index_map(tdim).size_local
        mid = compat.midpoints(mesh, tdim, np.arange(n, dtype=np.int32))
        inside = (mid[:, 0] > 0.95) & (((mid[:, 1] > 0.2) & (mid[:, 1] < 0.6))
                                       | ((mid[:, 1] > 2.0) & (mid[:, 1] < 2.3)))
        far = (np.abs(mid[:, 1] - 0.4) > 0.4) & (np.abs(mid[:, 1] - 2.15) > 0.35)
        return comm.allreduce(int(inside.sum())), comm.allreduce(int(far.sum()))

    (in0, far0), (in2, far2) = split(om.mesh), split(rm.mesh)
    assert far2 == far0
    assert in2 >= 16 * in0 * 0.9
    assert rm.refinement[:2] == (0.5, 2) and len(rm.refinement[2]) == 2


@pytest.mark.mpi
@pytest.mark.fem
@pytest.mark.parametrize("element", ["cr", "th", "p2p0"])
def test_transfer_carries_p2_and_the_pressure_exactly(meshes, element):
    """A P2 displacement and a P1 (P0) pressure are reproduced exactly on the refined
    mesh (children are sub-simplices; the DG pressure is evaluated in the parent)."""
    import dolfinx.fem as fem
    from organoid.fem.spaces import discretise
    from organoid.numerics.transfer import transfer
    om, rm = meshes
    W, Wf = discretise(om, element).W, discretise(rm, element).W

    def u(x):
        return np.stack([x[0] ** 2 + x[1] ** 2 - x[0] * x[1], x[0] * x[1] + 1.0])

    def p(x):
        return 3.0 + 0 * x[0] if element == "p2p0" else 1.0 + x[0] - 2.0 * x[1]

    def p_cortex(x):  # the DG pressures jump at the interface R = alpha_R
        return p(x) + (0.0 if element == "th" else 0.3)

    from organoid.fem.mesh import CORTEX
    w, exact = fem.Function(W), fem.Function(Wf)
    for f, mesh in ((w, om), (exact, rm)):
        f.sub(0).interpolate(u)
        f.sub(1).interpolate(p)
        f.sub(1).interpolate(p_cortex, cells=mesh.cell_tags.find(CORTEX))
        f.x.scatter_forward()
    carried = transfer(w, Wf)
    err = om.mesh.comm.allreduce(float(np.max(np.abs(carried.x.array - exact.x.array),
                                              initial=0.0)), op=max_op())
    assert err < 1e-12, err
    # and the transfer is not the identity by accident: a non-P2 field differs
    w.sub(0).interpolate(lambda x: np.stack([np.cos(3 * x[1]) * x[0] ** 3, 0 * x[0]]))
    exact.sub(0).interpolate(lambda x: np.stack([np.cos(3 * x[1]) * x[0] ** 3, 0 * x[0]]))
    carried = transfer(w, Wf)
    err = om.mesh.comm.allreduce(float(np.max(np.abs(carried.x.array - exact.x.array),
                                              initial=0.0)), op=max_op())
    assert err > 1e-8


def max_op():
    from organoid.fem import compat
    return compat.MPI.MAX


@pytest.fixture(scope="module")
def disks():
    from organoid.fem.mesh import build_mesh, refine_near_surface
    om = build_mesh(0.8, "coarse", domain="disk")
    return om, refine_near_surface(om, 1.0, 1)


@pytest.mark.mpi
@pytest.mark.fem
def test_the_full_disk_refined_is_the_half_refined_and_its_mirror(disks):
    """The full disk refined in the cortex: its vertices are those of the half rectangle
    refined alike and mirrored (no midpoint of an edge across the glued line Theta = 0
    misplaced at Theta ~ pi), its seam cells are found again, and in true coordinates
    its cells cover (0, 1) x (0, 2 pi) once."""
    import dolfinx.fem as fem
    import ufl
    from organoid.fem import compat
    from organoid.fem.mesh import build_mesh, refine_near_surface
    om, fine = disks
    comm = om.mesh.comm
    half = refine_near_surface(build_mesh(0.8, "coarse", comm=compat.MPI.COMM_SELF), 1.0, 1)
    x = half.mesh.geometry.x[:, :2]
    mirror = np.vstack([x, np.column_stack([x[:, 0], np.mod(2 * np.pi - x[:, 1], 2 * np.pi)])])

    def points(a):
        a = np.round(a, 9)
        a[np.abs(a[:, 1] - round(2 * np.pi, 9)) < 1e-8, 1] = 0.0
        return set(map(tuple, a))
    mine = points(np.vstack(comm.allgather(fine.mesh.geometry.x[:, :2])))
    assert mine == points(mirror)
    n = [m.mesh.topology.index_map(2).size_global for m in (om, fine)]
    assert n[1] > 2 * n[0]
    assert comm.allreduce(len(fine.seam)) > comm.allreduce(len(om.seam)) > 0
    area = comm.allreduce(fem.assemble_scalar(fem.form(
        abs(ufl.det(ufl.grad(fine.xi))) * ufl.dx(domain=fine.mesh))))
    assert area == pytest.approx(2 * np.pi, rel=1e-12)


@pytest.mark.mpi
@pytest.mark.fem
def test_transfer_on_the_full_disk_is_right_across_the_seam(disks):
    """A P2 field carried onto the refined full disk: R^2 exactly, and R cos(Theta) to the
    coarse interpolation error everywhere, the cells at the glued line included; the
    plain transfer, blind to the glue, is wrong there."""
    import dolfinx.fem as fem
    import ufl
    from organoid.fem import compat
    from organoid.fem.mesh import dof_coordinates, interpolate, transfer_refined
    from organoid.numerics.transfer import TransferError, transfer
    om, fine = disks
    V, Vf = (compat.function_space(m.mesh, ufl.VectorElement("Lagrange", ufl.triangle, 2))
             for m in (om, fine))
    u = fem.Function(V)
    interpolate(u, lambda x: np.stack([x[0] ** 2, x[0] * np.cos(x[1])]), om)
    got = transfer_refined(u, Vf, om, fine).x.array.reshape(-1, 2)
    X = dof_coordinates(Vf, fine)

    def worst(err):
        return om.mesh.comm.allreduce(float(np.max(err, initial=0.0)), op=max_op())
    assert worst(np.abs(got[:, 0] - X[:, 0] ** 2)) < 1e-12
    h = 2 * np.pi / om.mesh.topology.index_map(2).size_global ** 0.5
    assert worst(np.abs(got[:, 1] - X[:, 0] * np.cos(X[:, 1]))) < h ** 2
    try:
        blind = transfer(u, Vf).x.array.reshape(-1, 2)
    except TransferError:
        return
    assert worst(np.abs(blind[:, 1] - X[:, 0] * np.cos(X[:, 1]))) > 0.1


def _coarse_study(tmp_path_factory, name: str, stop_delta_r: float):
    """(out, PostbuckleConfig) of the switched arclength branch at (0.9, 0) on the coarse
    mesh up to stop_delta_r, into one directory for every rank (tmp_path differs between
    the ranks of an MPI run)."""
    from organoid.drivers.config import (ContinuationConfig, MeshConfig, OutputConfig,
                                         PostbuckleConfig)
    from organoid.fem import compat
    from organoid.params import Params
    out = compat.MPI.COMM_WORLD.bcast(str(tmp_path_factory.mktemp(name)), root=0)
    return out, PostbuckleConfig(
        params=Params(0.9, 0.0), g_max=3.0, mesh=MeshConfig(resolution="coarse"),
        continuation=ContinuationConfig(method="arclength", switch=True,
                                        stop_delta_r=stop_delta_r, max_steps=100),
        output=OutputConfig(out=out, progress=False, xdmf_every=-1))


@pytest.mark.mpi
@pytest.mark.fem
def test_adaptive_branch_on_the_coarse_mesh(tmp_path_factory):
    """Level 0 on the coarse mesh and one refinement at the furrows of the m-wrinkle: the
    furrows are the Stroh pattern's (spacing 2 pi / m_cr), the refined cells are half as
    large, the carried state is corrected at the same g, and the crease-threshold event (furrow stretch 0.647) moves by less than 0.1 % in g."""
    from organoid.drivers.adapt import AdaptOptions, adaptive_branch
    from organoid.fem import compat
    from organoid.stroh import critical_threshold
    out, cfg = _coarse_study(tmp_path_factory, "adapt", stop_delta_r=0.03)
    lv = adaptive_branch(cfg, AdaptOptions(levels=1, restart_delta_r=0.01))
    assert [x.level for x in lv] == [0, 1]
    assert all(x.status == "completed" for x in lv)
    m = critical_threshold(0.9, 0.0).m_cr
    f = np.array(lv[1].furrows)
    assert len(f) >= 2 and np.allclose(np.diff(f), 2 * math.pi / m, rtol=0.02)
    assert lv[1].h_min == pytest.approx(lv[0].h_min / 2, rel=1e-6)
    assert lv[1].cells > lv[0].cells and lv[1].dofs > lv[0].dofs
    assert lv[1].rows[0]["g"] == pytest.approx(lv[1].g_start, abs=1e-12)
    assert lv[1].rows[0]["delta_r"] == pytest.approx(0.01, rel=0.5)
    g0, g1 = lv[0].first("crease_threshold"), lv[1].first("crease_threshold")
    assert g0 is not None and g1 is not None
    assert abs(g1 / g0 - 1) < 1e-3
    assert all(r["stable"] == 1 for x in lv for r in x.rows)  # before the loss of stability
    # the files: every state of both levels, the levels' summaries and the final status
    import csv
    import json
    from pathlib import Path
    compat.MPI.COMM_WORLD.barrier()
    info = json.loads((Path(out) / "adapt.json").read_text())
    assert info["status"] == "completed" and [x["level"] for x in info["levels"]] == [0, 1]
    assert info["levels"][1]["g_crease"] == pytest.approx(g1, rel=1e-12)
    rows = list(csv.DictReader(open(Path(out) / "adapt.csv")))
    assert len(rows) == len(lv[0].rows) + len(lv[1].rows)
    assert (Path(out) / "observables.csv").exists()  # level 0: the usual run files


@pytest.mark.mpi
@pytest.mark.fem
def test_a_failed_level_says_why(tmp_path_factory, monkeypatch):
    """A refined level whose arclength run fails ends the study with the run's message and
    reason on the level (adapt.json) and the finished levels kept."""
    import json
    from pathlib import Path
    from organoid.drivers import adapt
    from organoid.fem import compat
    from organoid.numerics.branch import Branch

    def fails(problem, study, stability, rows, log=None, **kw):
        return Branch(method="arclength", status="failed", message="corrector diverged",
                      reason="DIVERGED_LINE_SEARCH", data={"events": []})
    monkeypatch.setattr(adapt, "run_arclength", fails)
    out, cfg = _coarse_study(tmp_path_factory, "adapt_fail", stop_delta_r=0.02)
    lv = adapt.adaptive_branch(cfg, adapt.AdaptOptions(levels=2, restart_delta_r=0.01))
    assert [x.status for x in lv] == ["completed", "failed"]
    assert (lv[0].message, lv[1].message, lv[1].reason) == (
        "", "corrector diverged", "DIVERGED_LINE_SEARCH")
    compat.MPI.COMM_WORLD.barrier()
    info = json.loads((Path(out) / "adapt.json").read_text())
    assert info["status"] == "failed"
    assert info["levels"][1]["message"] == "corrector diverged"
    assert info["levels"][1]["reason"] == "DIVERGED_LINE_SEARCH"


@pytest.mark.parametrize("argv, message", [
    (["--refine-furrows", "0"], "--refine-furrows must be in [1, 4]"),
    (["--refine-furrows", "1", "--refine-at", "0.2", "--stop-delta-r", "0.1"],
     "must lie below --stop-delta-r"),
    (["--refine-furrows", "1", "--refine-at", "-1"], "--refine-at must be"),
    (["--refine-furrows", "1", "--continuation", "natural"], "needs --continuation arclength"),
    (["--refine-furrows", "1", "--mesh-kind", "disk"], "computational rectangle"),
    (["--refine-landed", "1"], "--refine-landed needs --after-snap"),
    (["--refine-landed", "5", "--after-snap"], "--refine-landed must be in [1, 4]"),
    (["--refine-landed", "1", "--after-snap", "--refine-furrows", "1"], "two studies"),
    (["--refine-landed", "1", "--after-snap", "--mesh-kind", "disk"],
     "computational rectangle"),
    (["--refine-furrows", "1", "--domain", "disk"], "needs the half domain"),
    (["--refine-landed-where", "cortex"], "--refine-landed-where needs --refine-landed"),
    (["--refine-landed-dhat", "run"], "--refine-landed-dhat needs --refine-landed"),
    (["--refine-landed", "1", "--after-snap", "--refine-landed-dhat", "run"],
     "--refine-landed-dhat run needs --contact ipc"),
    (["--resume-landed"], "--resume-landed needs --refine-landed"),
    (["--refine-landed", "1", "--after-snap", "--resume-landed", "--overwrite"],
     "--resume-landed goes on from the study in --out and --overwrite replaces it"),
])
def test_refine_furrows_options_are_checked(argv, message, tmp_path, capsys):
    from organoid.cli import main
    rc = main(["postbuckle", "--alpha-R", "0.9", "--alpha-gamma", "0", "--g-max", "3",
               "--out", str(tmp_path / "o"), *argv])
    assert rc == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


@pytest.mark.fem
def test_adaptive_branch_follows_the_secondary_branch_at_every_level():
    """(0.95, 0.5), coarse: the wrinkle loses stability early (delta_r ~ 0.016); on both
    levels the loss of stability is found, at the same g to 1e-4, and the branch
    bifurcating there is followed from the last stable state (rows with branch = 1)."""
    from organoid.drivers.adapt import AdaptOptions, adaptive_branch
    from organoid.drivers.config import (MeshConfig, ContinuationConfig, StudyConfig,
                                         OutputConfig, PostbuckleConfig)
    from organoid.params import Params
    cfg = PostbuckleConfig(params=Params(0.95, 0.5), g_max=3.0,
                           mesh=MeshConfig(resolution="coarse"),
                           continuation=ContinuationConfig(method="arclength", switch=True,
                                                           stop_delta_r=0.05, fold_return=0.003,
                                                           max_steps=200),
                           study=StudyConfig(secondary_stop_delta_r=0.03),
                           output=OutputConfig(progress=False))
    lv = adaptive_branch(cfg, AdaptOptions(levels=1, restart_delta_r=0.01, secondary=True))
    g_s = [x.first("stability_lost") for x in lv]
    assert None not in g_s and abs(g_s[1] / g_s[0] - 1) < 1e-4, g_s
    for x in lv:
        sec = x.secondary
        assert sec is not None and sec["status"] == "completed", sec
        # it starts from the last stable state before the loss of stability
        assert sec["g_start"] <= x.first("stability_lost") + 1e-9
        branch1 = [r for r in x.rows if r["branch"] == 1]
        assert len(branch1) >= 3
        assert max(r["delta_r"] for r in branch1) >= 0.03 - 1e-9  # followed to its stop
        # the primary rows come first, then the secondary's
        assert [r["branch"] for r in x.rows] == sorted(r["branch"] for r in x.rows)


def test_crossing_estimate_is_exact_for_quadratic_branches():
    """lambda(s) = 1 - s^2, g(s) = 2 + 0.1 s - 0.05 s^2, delta_r = s / 10 at s = 0.5, 0.9,
    1.2, 1.5: the crossing s = 1 lies between points 1 and 2; through three points the
    quadratic interpolation is exact (g = 2.05, delta_r = 0.1), the linear one is not; with
    a different wavenumber at the third point it falls back to linear."""
    from organoid.drivers.branch import crossing_estimate

    def point(s, m=8):
        return {"s": s, "lambda_min": 1 - s * s, "g": 2 + 0.1 * s - 0.05 * s * s,
                "delta_r": s / 10, "m_lambda_min": m}
    info = {k: point(s) for k, s in enumerate((0.5, 0.9, 1.2, 1.5))}
    g, dr, how = crossing_estimate(info, 2)
    assert "three points" in how
    assert g == pytest.approx(2.05, abs=1e-12) and dr == pytest.approx(0.1, abs=1e-12)
    info[0]["m_lambda_min"] = info[3]["m_lambda_min"] = 9
    g_lin, _, how = crossing_estimate(info, 2)
    assert how == "interpolated between points" and abs(g_lin - 2.05) > 1e-4


@pytest.mark.slow
@pytest.mark.mpi
@pytest.mark.fem
def test_the_landed_state_is_carried_onto_a_refined_mesh(tmp_path_factory):
    """postbuckle --after-snap --refine-landed 1 at (0.9, 0) coarse: level 0 is the snap
    run (its after_snap record in run.json and landing.json alike); on the mesh refined at
    the landed state's furrows (cells half as large there) the carried state is relaxed at
    the same g_snap without an energy increase, lands on a state stable in both sectors,
    and is followed both ways in g from there, with no self-intersection."""
    import csv
    import json
    from pathlib import Path
    from organoid.cli import main
    from organoid.fem import compat
    # one directory for every rank (tmp_path differs between the ranks of an MPI run)
    comm = compat.MPI.COMM_WORLD
    out = Path(comm.bcast(str(tmp_path_factory.mktemp("landing")), root=0)) / "o"
    rc = main(["postbuckle", "--alpha-R", "0.9", "--alpha-gamma", "0", "--resolution", "coarse",
               "--switch", "--after-snap", "--contact", "ipc", "--stop-delta-r", "0.3",
               "--g-max", "3", "--max-steps", "250", "--xdmf-every", "-1", "--no-progress",
               "--refine-landed", "1", "--out", str(out)])
    assert rc == 0
    comm.barrier()
    info = json.loads((out / "landing.json").read_text())
    run = json.loads((out / "run.json").read_text())
    assert info["status"] == "completed" and [lv["level"] for lv in info["levels"]] == [0, 1]
    lv0, lv1 = info["levels"]
    assert lv0["after_snap"] == run["after_snap"]
    assert lv1["h_min"] == pytest.approx(lv0["h_min"] / 2, rel=1e-6)
    assert lv1["dofs"] > lv0["dofs"] and len(lv1["furrows"]) >= 2
    assert lv1["g_snap"] == lv0["g_snap"] and lv1["landed"]["stable"]
    assert lv1["landed"]["negative_directions"] == 0
    steps = list(csv.DictReader(open(out / "landing_level1" / "snap_descent.csv")))
    energy = [float(r["energy_num"]) for r in steps]
    assert all(b <= a + 1e-12 * abs(a) for a, b in zip(energy, energy[1:]))
    rows = list(csv.DictReader(open(out / "landing.csv")))
    assert rows and {r["level"] for r in rows} == {"1"}
    assert {r["branch"] for r in rows} == {"2", "3"}
    first = rows[0]
    assert first["branch"] == "2" and float(first["g"]) == pytest.approx(lv1["g_snap"], abs=1e-12)
    assert float(first["delta_r"]) == pytest.approx(lv1["landed"]["delta_r"], rel=1e-12)
    assert all(r["self_contact"] in ("0", "") for r in rows)
    # every row carries both sectors' counts and the eigenpairs agree with the inertia
    assert all(r["negative_directions_antisymmetric"] != "" for r in rows)
    assert all(r["eigen_check"] in ("1", "") for r in rows)
    # one level more, resumed: levels 0 and 1 are read back, not run again (the run's own
    # files untouched), and level 2 starts from level 1's landed state
    run_text = (out / "run.json").read_text()
    comm.barrier()
    rc = main(["postbuckle", "--alpha-R", "0.9", "--alpha-gamma", "0", "--resolution", "coarse",
               "--switch", "--after-snap", "--contact", "ipc", "--stop-delta-r", "0.3",
               "--g-max", "3", "--max-steps", "250", "--xdmf-every", "-1", "--no-progress",
               "--refine-landed", "2", "--resume-landed", "--out", str(out)])
    assert rc == 0
    comm.barrier()
    again = json.loads((out / "landing.json").read_text())
    assert again["status"] == "completed" and [lv["level"] for lv in again["levels"]] == [0, 1, 2]
    assert again["levels"][:2] == info["levels"]
    assert (out / "run.json").read_text() == run_text
    lv2 = again["levels"][2]
    assert lv2["h_min"] == pytest.approx(lv1["h_min"] / 2, rel=1e-6) and lv2["landed"]["stable"]
    rows2 = list(csv.DictReader(open(out / "landing.csv")))
    assert rows2[:len(rows)] == rows and {r["level"] for r in rows2} == {"1", "2"}
    for k in (0, 1, 2):
        assert (out / f"landing_level{k}" / f"landed_state.rank{comm.rank}of{comm.size}.npy"
                ).exists()


def _landing_record(tmp_path, levels, statuses=None, params=None):
    """An earlier landing study's landing.json and landing.csv in tmp_path."""
    import json
    from organoid.drivers.adapt import LandingOptions
    from organoid.drivers.config import PostbuckleConfig, MeshConfig
    from organoid.params import Params
    cfg = PostbuckleConfig(params=Params(alpha_R=0.9, alpha_gamma=0.0), g_max=3.0,
                           mesh=MeshConfig(resolution="coarse"))
    opt = LandingOptions(levels=levels, where="cortex")
    statuses = statuses or ["landed"] * (levels + 1)
    info = {"params": params or cfg.params.as_dict(), "resolution": "coarse",
            "element": cfg.solver.element, "contact": cfg.study.contact,
            "options": {"levels": levels, "half_width": opt.half_width, "depth": opt.depth,
                        "where": "cortex", "dhat": "mesh"},
            "status": "interrupted",
            "levels": [{"level": k, "cells": 10 * (k + 1), "dofs": 100 * (k + 1),
                        "h_min": 0.1 / 2 ** k, "furrows": [0.5] if k else [],
                        "status": st, "after_snap": {"g_snap": 1.76, "k": k},
                        "wall_time": 1.0, "contact_barrier": None}
                       for k, st in enumerate(statuses)]}
    (tmp_path / "landing.json").write_text(json.dumps(info))
    (tmp_path / "landing.csv").write_text("level,g,delta_r\n1,1.76,0.3\n1,1.75,0.29\n"
                                          + ("2,1.76,0.31\n" if levels > 1 else ""))
    return cfg, opt


def test_a_landing_study_is_resumed_from_its_record(tmp_path):
    """resumed_levels: the levels of the study in OUT with their rows, as many as asked
    for and up to the first that did not land; nothing without a record; another run or
    other options refused (ResumeError, a ParameterError: one line and exit status 2 from
    the CLI)."""
    from dataclasses import replace
    from organoid.drivers.adapt import ResumeError, resumed_levels
    from organoid.params import ParameterError
    cfg, opt = _landing_record(tmp_path, 2)
    assert resumed_levels(tmp_path / "elsewhere", cfg, opt) == []
    levels = resumed_levels(tmp_path, cfg, replace(opt, levels=3))
    assert [lv.level for lv in levels] == [0, 1, 2] and levels[2].dofs == 300
    assert levels[1].rows == [{"g": "1.76", "delta_r": "0.3"}, {"g": "1.75", "delta_r": "0.29"}]
    assert levels[1].after_snap == {"g_snap": 1.76, "k": 1}
    assert [lv.level for lv in resumed_levels(tmp_path, cfg, replace(opt, levels=1))] == [0, 1]
    with pytest.raises(ResumeError, match="another study"):
        resumed_levels(tmp_path, cfg, replace(opt, where="furrows"))
    # a record without contact_samples is of the node polyline's barrier (2)
    import json
    rec = json.loads((tmp_path / "landing.json").read_text())
    (tmp_path / "landing.json").write_text(json.dumps({**rec, "contact": "ipc"}))
    ipc = replace(cfg, study=replace(cfg.study, contact="ipc"))
    assert len(resumed_levels(tmp_path, ipc, opt)) == 3
    with pytest.raises(ResumeError, match="another run .contact_samples 2"):
        resumed_levels(tmp_path, replace(ipc, study=replace(ipc.study, contact_samples=4)),
                       opt)
    _landing_record(tmp_path, 2, params={"alpha_R": 0.8})
    with pytest.raises(ResumeError, match="another run"):
        resumed_levels(tmp_path, cfg, opt)
    # a level that did not land is computed again, and the levels after it
    _landing_record(tmp_path, 2, statuses=["landed", "not_landed", "landed"])
    assert [lv.level for lv in resumed_levels(tmp_path, cfg, opt)] == [0]
    assert issubclass(ResumeError, ParameterError)


def test_a_landed_state_is_read_back_only_for_its_mesh(tmp_path):
    """save_landed / load_landed: this rank's array back as written; another size (another
    mesh) or none saved (another rank count) refused."""
    import numpy as np
    from organoid.drivers.adapt import ResumeError, load_landed, save_landed
    from organoid.fem import compat
    comm = compat.MPI.COMM_SELF
    x = np.linspace(0.0, 1.0, 7)
    save_landed(tmp_path, 1, x, comm)
    assert np.array_equal(load_landed(tmp_path, 1, 7, comm), x)
    with pytest.raises(ResumeError, match="another mesh"):
        load_landed(tmp_path, 1, 8, comm)
    with pytest.raises(ResumeError, match="no saved landed state of level 2"):
        load_landed(tmp_path, 2, 7, comm)


def test_a_study_resumes_from_its_last_saved_state(tmp_path):
    """_saved_prefix: the levels up to the first whose landed state is not saved (a study
    stopped between a level's record and its state goes on from the level before); none
    saved is refused."""
    import numpy as np
    from organoid.drivers.adapt import ResumeError, _saved_prefix, resumed_levels, save_landed
    from organoid.fem import compat
    comm = compat.MPI.COMM_SELF
    cfg, opt = _landing_record(tmp_path, 2)
    done = resumed_levels(tmp_path, cfg, opt)
    with pytest.raises(ResumeError, match="no saved landed state"):
        _saved_prefix(tmp_path, done, comm)
    for k in (0, 2):
        save_landed(tmp_path, k, np.zeros(3), comm)
    assert [lv.level for lv in _saved_prefix(tmp_path, done, comm)] == [0]
    save_landed(tmp_path, 1, np.zeros(3), comm)
    assert [lv.level for lv in _saved_prefix(tmp_path, done, comm)] == [0, 1, 2]
