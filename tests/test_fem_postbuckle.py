"""Post-buckling continuation (Section 5): the FE onset against the Stroh threshold, the
buckled wavenumber, the mesh kinds, and the `organoid postbuckle` command."""
import json
import logging

import numpy as np
import pytest

pytestmark = pytest.mark.fem

ALPHA_R = 0.9


@pytest.fixture
def shared_tmp(tmp_path):
    """tmp_path of rank 0 on every rank (under mpirun each rank gets its own tmp_path)."""
    from mpi4py import MPI
    from pathlib import Path
    return Path(MPI.COMM_WORLD.bcast(str(tmp_path), root=0))


def _run(alpha_gamma, g_over=1.02, resolution="coarse", kind="polar", landings=(),
         element="cr", imperfection=1e-5, g_max=None):
    from organoid.drivers.config import (MeshConfig, SolverConfig, ContinuationConfig,
                                         StudyConfig, OutputConfig, PostbuckleConfig)
    from organoid.drivers.postbuckle import postbuckle
    from organoid.params import Params
    from organoid.stroh import critical_threshold
    logging.getLogger().setLevel(logging.WARNING)
    th = critical_threshold(ALPHA_R, alpha_gamma)
    cfg = PostbuckleConfig(params=Params(ALPHA_R, alpha_gamma),
                           g_max=g_max or th.g_cr * g_over,
                           mesh=MeshConfig(resolution=resolution, kind=kind),
                           solver=SolverConfig(element=element),
                           continuation=ContinuationConfig(landings=tuple(landings)),
                           study=StudyConfig(imperfection=imperfection),
                           output=OutputConfig(progress=False, xdmf_every=-1))
    return th, postbuckle(cfg)


def _check_onset(alpha_gamma, resolution):
    from organoid.fem.observables import fe_onset
    # 0.5 % past the threshold: far enough for a developed pattern, short of where Newton
    # stops on these meshes (measured 0.6-4 % past g_cr), which keeps the test quick
    th, run = _run(alpha_gamma, g_over=1.005, resolution=resolution)
    g, dr = run.column("g"), run.column("delta_r")
    onset = fe_onset(g, dr)
    last = run.observables[-1]
    print(f"alpha_gamma={alpha_gamma} {resolution}: FE onset {onset:.5f}, Stroh g_cr "
          f"{th.g_cr:.5f} (m_cr {th.m_cr}); reached g = {last.g:.5f} ({run.branch.status}) "
          f"with delta_r {last.delta_r:.3g}, m = {last.m_dominant}")
    assert onset is not None and abs(onset / th.g_cr - 1) < 0.01
    assert last.g > th.g_cr  # the run reaches the threshold and goes past it
    assert last.delta_r > 100 * dr[0]
    assert last.m_dominant == th.m_cr
    # supercritical: the buckled state has less energy than the base state
    assert last.energy_num < last.energy_th


@pytest.mark.parametrize("alpha_gamma", [0.0, 0.5])
def test_onset_and_wavenumber_coarse(alpha_gamma):
    _check_onset(alpha_gamma, "coarse")


@pytest.mark.slow
@pytest.mark.parametrize("alpha_gamma", [0.0, 0.5])
def test_onset_and_wavenumber_default(alpha_gamma):
    _check_onset(alpha_gamma, "default")


def test_landings_and_no_imperfection():
    """Every requested g is landed on exactly; without imperfection the state stays radial
    (delta_r at the discretisation level of the radial state, see test_fem_energy)."""
    land = (1.3, 1.55, 1.6)
    _, run = _run(0.0, imperfection=0.0, g_max=1.65, landings=land)
    g = run.column("g")
    for x in land + (1.65,):
        assert np.any(g == x)
    assert run.ok
    assert np.max(run.column("delta_r")) < 1e-4


@pytest.mark.slow
def test_halfdisk_agrees_with_rectangle():
    """The physical half disk and the computational rectangle give the same onset and
    buckled amplitude, within the difference of two coarse discretisations."""
    from organoid.fem.observables import fe_onset
    th, a = _run(0.0, g_over=1.01)
    _, b = _run(0.0, g_over=1.01, kind="halfdisk")
    oa = fe_onset(a.column("g"), a.column("delta_r"))
    ob = fe_onset(b.column("g"), b.column("delta_r"))
    print(f"onset rectangle {oa:.5f}, half disk {ob:.5f}, Stroh {th.g_cr:.5f}")
    assert abs(oa / ob - 1) < 5e-3
    assert b.observables[-1].m_dominant == th.m_cr


# ---- command line ----------------------------------------------------------------------
def _cli(*argv):
    from organoid.cli import main
    return main(["postbuckle", "--alpha-R", "0.9", *argv])


@pytest.mark.mpi
@pytest.mark.parametrize("argv, words", [
    (("--g-max", "1.0", "--out", "x"), "g_max"),
    (("--g-max", "2", "--imperfection", "-1", "--out", "x"), "imperfection"),
    (("--g-max", "2", "--resolution", "huge", "--out", "x"), "resolution"),
    (("--g-max", "2", "--element", "q9", "--out", "x"), "element"),
    (("--g-max", "2", "--perturb", "random", "--out", "x"), "perturbation"),
    (("--g-max", "2",), "--out"),
])
def test_cli_rejects_bad_input(argv, words, capsys, shared_tmp, monkeypatch):
    monkeypatch.chdir(shared_tmp)
    from organoid.progress import launcher_rank
    assert _cli(*argv) == 2
    err = capsys.readouterr().err
    if launcher_rank() != 0:  # under mpirun only rank 0 prints
        assert err.strip() == ""
        return
    assert words in err and len(err.strip().splitlines()) == 1


def test_cli_failure_keeps_results(shared_tmp, capsys):
    """Newton with 1 iteration cannot converge: exit 1, the g = 1 row and run.json kept."""
    out = shared_tmp / "run"
    rc = _cli("--g-max", "1.2", "--resolution", "coarse", "--newton-max-it", "1",
              "--xdmf-every", "-1", "--no-progress", "--out", str(out))
    assert rc == 1
    err = capsys.readouterr().err
    from organoid.fem import compat
    from organoid.fem.output import read_csv
    if compat.MPI.COMM_WORLD.rank == 0:  # messages come from rank 0 only
        assert "Newton failed for good at g" in err and "DIVERGED" in err
    compat.MPI.COMM_WORLD.barrier()
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and info["failure_reason"].startswith("DIVERGED")
    assert info["failed_g"] > 1 and info["mpi_ranks"] == compat.MPI.COMM_WORLD.size
    assert read_csv(out / "observables.csv")["g"][0] == 1.0


@pytest.mark.mpi
def test_cli_writes_outputs(shared_tmp, capsys):
    out = shared_tmp / "run"
    rc = _cli("--g-max", "1.3", "--resolution", "coarse", "--xdmf-every", "2",
              "--no-progress", "--out", str(out))
    assert rc == 0
    from organoid.fem import compat
    from organoid.fem.output import read_csv
    compat.MPI.COMM_WORLD.barrier()
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "completed" and info["stroh"]["m_cr"] == 7
    for key in ("alpha_R", "alpha_gamma", "alpha_k"):
        assert key in info["params"]
    assert info["mesh"]["cells"] > 0 and info["dofs"] > 0
    # the Stroh-mode imperfection satisfies u = 0 at R = 0 and u . e2 = 0 at Theta = 0, pi
    assert info["imperfection"]["type"] == "stroh" and info["imperfection"]["bc_violation"] < 1e-12
    data = read_csv(out / "observables.csv")
    assert data["g"][-1] == 1.3 and len(data["g"]) == info["steps"] + 1
    for name in ("fields.xdmf", "deformed.xdmf", "fields.h5", "deformed.h5"):
        assert (out / name).is_file()


def test_eigenvector_perturbation(shared_tmp, capsys):
    """--perturb eigenvector: the FE critical eigenvector (organoid.numerics.stability) as the
    imperfection; a clear message if that module is missing."""
    try:
        from organoid.drivers.radial import critical_eigenvector  # noqa: F401
        have = True
    except ImportError:
        have = False
    out = shared_tmp / "e"
    rc = _cli("--g-max", "1.3", "--resolution", "coarse", "--perturb", "eigenvector",
              "--xdmf-every", "-1", "--no-progress", "--out", str(out))
    if not have:
        assert rc == 2 and "critical_eigenvector" in capsys.readouterr().err
        return
    assert rc == 0
    from organoid.fem import compat
    compat.MPI.COMM_WORLD.barrier()
    info = json.loads((out / "run.json").read_text())
    assert info["imperfection"]["type"] == "eigenvector"
    assert info["imperfection"]["bc_violation"] < 1e-12
