"""The command line's front door: bad output paths, conflicting inputs, resumes
into another curve, broken pipes, overflowing parameters, choices and option names -- each
one line on stderr and exit status 2 (on every MPI rank), never a traceback."""
import subprocess
import sys

import pytest

from organoid.cli import main
from organoid.params import ParameterError, Params
from organoid.progress import launcher_rank, started_by_launcher

from _helpers import own_processes

FAST = ["--m-max", "20"]
PHYS = ["--mu", "900", "--gamma", "0.1", "--R-o", "4e-4", "--R-i", "3.6e-4"]


@pytest.fixture
def shared_tmp(tmp_path):
    """tmp_path of rank 0 on every rank (FE commands under mpirun)."""
    if not started_by_launcher():
        return tmp_path
    from mpi4py import MPI
    from pathlib import Path
    return Path(MPI.COMM_WORLD.bcast(str(tmp_path), root=0))


def _one_line_exit_2(argv, capsys, words=()):
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "Traceback" not in err
    if launcher_rank() != 0:  # under mpirun only rank 0 prints
        assert err.strip() == ""
        return ""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("organoid: error:"), err
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


def _sweep(out, *extra, over="alpha_gamma", start="0", stop="1", num="2"):
    return ["sweep", "--over", over, "--from", start, "--to", stop, "--num", num,
            "--out", str(out), *FAST, *extra]


# ---- 1./2. bad output paths, checked before any work (collectively under mpirun) -------
def test_sweep_out_directory(tmp_path, capsys):
    _one_line_exit_2(_sweep(tmp_path, "--alpha-R", "0.9"), capsys, ["--out", "directory"])


def test_sweep_out_under_a_file(tmp_path, capsys):
    (tmp_path / "f").write_text("")
    _one_line_exit_2(_sweep(tmp_path / "f" / "x.csv", "--alpha-R", "0.9"), capsys, ["--out"])


@pytest.mark.fem
def test_postbuckle_out_file(shared_tmp, capsys):
    f = shared_tmp / "file"
    if launcher_rank() == 0:
        f.write_text("keep")
    if started_by_launcher():
        from mpi4py import MPI
        MPI.COMM_WORLD.barrier()
    _one_line_exit_2(["postbuckle", "--alpha-R", "0.9", "--g-max", "1.2", "--resolution",
                      "coarse", "--out", str(f)], capsys, ["--out", "not a directory"])
    assert f.read_text() == "keep"


@pytest.mark.fem
def test_inertia_out_in_proc(capsys):
    _one_line_exit_2(["inertia", "--alpha-R", "0.9", "--resolution", "coarse",
                      "--out", "/proc/x.csv"], capsys, ["--out"])


@pytest.mark.fem
def test_mesh_out_directory(shared_tmp, capsys):
    d = shared_tmp / "d.msh"
    d.mkdir(exist_ok=True)
    _one_line_exit_2(["mesh", "--alpha-R", "0.9", "--resolution", "coarse", "--out", str(d)],
                     capsys, ["--out", "directory"])
    _one_line_exit_2(["mesh", "--alpha-R", "0.9", "--out", str(shared_tmp / "m.vtk")],
                     capsys, ["--out", ".msh"])


def test_paths_helpers(tmp_path):
    from organoid.paths import check_output_dir, check_output_file
    assert check_output_file(tmp_path / "a" / "b.csv") == tmp_path / "a" / "b.csv"
    assert not (tmp_path / "a").exists()  # nothing created
    assert check_output_dir(tmp_path / "new") == tmp_path / "new"
    (tmp_path / "f").write_text("")
    for call in (lambda: check_output_file(tmp_path), lambda: check_output_dir(tmp_path / "f"),
                 lambda: check_output_file(tmp_path / "x.txt", suffix=".msh"),
                 lambda: check_output_file("/proc/x.csv"),
                 lambda: check_output_dir(tmp_path / "f" / "sub")):
        with pytest.raises(ParameterError, match="--out"):
            call()


# ---- 3. conflicting inputs --------------------------------------------------------------
CONFLICTS = {
    "physical + alpha-gamma": ["threshold", *PHYS, "--alpha-gamma", "0.5"],
    "physical + alpha-k": ["threshold", *PHYS, "--alpha-k", "0.5"],
    "alpha-R + k-s": ["threshold", "--alpha-R", "0.9", "--k-s", "100"],
    "alpha-R + mu": ["threshold", "--alpha-R", "0.9", *PHYS],
    "half physical": ["threshold", "--mu", "900", "--gamma", "0.1", "--R-o", "4e-4"],
}


@pytest.mark.parametrize("argv", CONFLICTS.values(), ids=CONFLICTS.keys())
def test_conflicting_inputs_refused(argv, capsys):
    _one_line_exit_2(argv + FAST, capsys)


@pytest.mark.parametrize("over, extra", [
    ("alpha_k", ["--alpha-R", "0.9", "--alpha-k", "0.5"]),
    ("alpha_gamma", ["--alpha-R", "0.9", "--alpha-gamma", "0.5"]),
    ("alpha_R", ["--alpha-R", "0.9"]),
    ("alpha_gamma", PHYS),
    ("alpha_R", PHYS),
    ("alpha_k", PHYS + ["--k-s", "10"]),
])
def test_swept_parameter_must_not_be_given(over, extra, tmp_path, capsys):
    start, stop = ("0.5", "0.9") if over == "alpha_R" else ("0", "1")
    _one_line_exit_2(_sweep(tmp_path / "x.csv", *extra, over=over, start=start, stop=stop),
                     capsys, ["swept"])
    assert not (tmp_path / "x.csv").exists()


def test_sweep_over_alpha_k_with_physical_inputs_runs(tmp_path, capsys):
    assert main(_sweep(tmp_path / "k.csv", *PHYS, over="alpha_k")) == 0


def test_defaults_still_zero(capsys):
    import json
    assert main(["threshold", "--alpha-R", "0.9", *FAST, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["alpha_gamma"] == 0 and d["alpha_k"] == 0
    assert main(["threshold", *PHYS, *FAST, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["alpha_k"] == 0


@pytest.mark.fem
def test_postbuckle_conflict(shared_tmp, capsys):
    _one_line_exit_2(["postbuckle", *PHYS, "--alpha-gamma", "0.5", "--g-max", "1.2",
                      "--out", str(shared_tmp / "pb")], capsys, ["not both"])


# ---- 6. resuming into another curve -----------------------------------------------------
def test_resume_into_another_curve_refused(tmp_path, capsys):
    out = tmp_path / "c.csv"
    assert main(_sweep(out, "--alpha-R", "0.9", num="3")) == 0
    before = out.read_text()
    capsys.readouterr()
    _one_line_exit_2(_sweep(out, "--alpha-R", "0.8", num="3"), capsys, ["different settings"])
    _one_line_exit_2(_sweep(out, "--alpha-R", "0.9", "--alpha-k", "0.1", num="3"), capsys)
    _one_line_exit_2(_sweep(out, "--alpha-R", "0.9", num="4"), capsys, ["grid"])
    assert out.read_text() == before
    assert main(_sweep(out, "--alpha-R", "0.9", num="5")) == 0   # a refinement is fine
    assert main(_sweep(out, "--alpha-R", "0.9", num="2")) == 0   # so is a part of it


# ---- 7. a closed stdout pipe ------------------------------------------------------------
@own_processes
def test_broken_pipe_is_quiet():
    p = subprocess.Popen([sys.executable, "-m", "organoid", "threshold", "--alpha-R", "0.9",
                          "--m-max", "30"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()  # like `| head -0`: the reader is gone before anything is written
    err = p.stderr.read().decode()
    assert p.wait(timeout=120) in (0, 141), err
    assert "Traceback" not in err and "BrokenPipe" not in err and err.strip() == ""


# ---- 8. smaller ones --------------------------------------------------------------------
@pytest.mark.parametrize("argv, words", [
    (["threshold", "--alpha-R", "0.9", "--alpha-gamma", "1e308"], ["--alpha-gamma", "1000"]),
    (["threshold", "--alpha-R", "0.9", "--alpha-k", "1e308"], ["--alpha-k", "1000"]),
    (["threshold", "--mu", "1e-300", "--gamma", "1", "--R-o", "1", "--R-i", "0.5"],
     ["--gamma"]),
    (["threshold", "--alpha-R", "0.9", "--g-max", "1"], ["--g-max"]),
    (["threshold", "--alpha-R", "0.9", "--g-max", "nan"], ["--g-max"]),
    (["threshold", "--alpha-R", "nan"], ["--alpha-R"]),
    (["threshold", "--alpha-R", "0.9", "--m-max", "100000000"], ["--m-max"]),
    (["sweep", "--over", "alpha_gamma", "--from", "0", "--to", "inf", "--alpha-R", "0.9",
      "--out", "x.csv"], ["--to"]),
    (["sweep", "--over", "alpha_gamma", "--from", "0", "--to", "1", "--num", "1000000000",
      "--alpha-R", "0.9", "--out", "x.csv"], ["--num"]),
    (["sweep", "--over", "alpha_gamma", "--from", "0", "--to", "1", "--g-max", "0.5",
      "--alpha-R", "0.9", "--out", "x.csv"], ["--g-max"]),
])
def test_messages_name_the_option(argv, words, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _one_line_exit_2(argv, capsys, words)
    assert not list(tmp_path.iterdir())


def test_bounds_in_params():
    Params(0.9, 1e3, 1e3)
    for bad in ((0.9, 1.001e3, 0), (0.9, 0, 1.001e3)):
        with pytest.raises(ParameterError, match="1000"):
            Params(*bad)


def test_stroh_quiet_over_the_allowed_range(capsys):
    """At the bounds the solver gives a result or NoRootError, without numpy warnings."""
    for extra in (["--alpha-gamma", "1e3"], ["--alpha-k", "1e3"],
                  ["--alpha-gamma", "1e3", "--alpha-k", "1e3"]):
        rc = main(["threshold", "--alpha-R", "0.9", *FAST, *extra])
        err = capsys.readouterr().err
        assert rc in (0, 1) and "warning" not in err.lower() and len(err.splitlines()) <= 1


def test_no_command_is_one_line_on_stderr(capsys):
    assert main([]) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and len(cap.err.strip().splitlines()) == 1


@pytest.mark.fem
@pytest.mark.parametrize("argv, words", [
    (["mesh", "--alpha-R", "0.9", "--kind", "square", "--out", "m.msh"], ["--kind"]),
    (["mesh", "--alpha-R", "0.9", "--resolution", "huge", "--out", "m.msh"],
     ["--resolution"]),
    (["mesh", "--alpha-R", "1.5", "--out", "m.msh"], ["--alpha-R"]),
    (["postbuckle", "--alpha-R", "0.9", "--g-max", "2", "--perturb", "x", "--out", "o"],
     ["--perturb", "perturbation"]),
    (["postbuckle", "--alpha-R", "0.9", "--g-max", "1", "--out", "o"], ["--g-max", "g_max"]),
    (["postbuckle", "--alpha-R", "0.9", "--g-max", "2", "--land", "3", "--out", "o"],
     ["--land"]),
    (["postbuckle", "--alpha-R", "0.9", "--g-max", "2", "--dg-max", "0", "--out", "o"],
     ["--dg-max"]),
    (["postbuckle", "--alpha-R", "0.9", "--g-max", "2", "--petsc-option", "x=1", "--out",
      "o"], ["--petsc-option"]),
    (["inertia", "--alpha-R", "0.9", "--g-step", "1e-9"], ["--g-step"]),
    (["inertia", "--alpha-R", "0.9", "--g-to", "0.5"], ["--g-to"]),
    (["inertia", "--alpha-R", "0.9", "--g-from", "2", "--g-to", "1.5"], ["--g-to"]),
    (["inertia", "--alpha-R", "0.9", "--tol", "1"], ["--tol"]),
    (["check-threshold", "--alpha-R", "0.9", "--mesh-kind", "x"], ["--mesh-kind"]),
])
def test_fe_messages_name_the_option(argv, words, capsys, shared_tmp, monkeypatch):
    monkeypatch.chdir(shared_tmp)
    _one_line_exit_2(argv, capsys, words)
    assert not (shared_tmp / "o").exists() and not (shared_tmp / "m.msh").exists()
