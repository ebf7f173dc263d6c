"""Nothing lost under faults: full disks (an injected ENOSPC, /dev/full, a tiny tmpfs where
the machine allows mounting one), two runs on one output, reused run directories, damaged
caches, commands under mpirun, a closed pipe, and the last bad inputs -- each a complete
result so far, one line on stderr and a definite exit status (docs/faults.md)."""
import errno
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

import organoid.paths as paths
import organoid.sweep as sw
from organoid.cli import main
from organoid.params import ParameterError
from organoid.progress import launcher_rank, started_by_launcher

from _helpers import own_processes

FAST = ["--m-max", "20"]
ORGANOID = [sys.executable, "-m", "organoid"]
MPIRUN = ["mpirun", "--oversubscribe", "-n", "2"] + (["--allow-run-as-root"]
                                                      if os.geteuid() == 0 else [])


def _env():
    return {**os.environ, "ORGANOID_PROGRESS": "0", "OMP_NUM_THREADS": "1"}


def _one_line(capsys, rc, want_rc, words=()):
    err = capsys.readouterr().err
    assert rc == want_rc, err
    assert "Traceback" not in err
    if launcher_rank() != 0:
        return ""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("organoid:"), err
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


def _sweep(out, num="3", *extra):
    return ["sweep", "--over", "alpha_gamma", "--from", "0", "--to", "1", "--num", num,
            "--alpha-R", "0.9", "--out", str(out), *FAST, *extra]


def _data_lines(path):
    return [ln for ln in Path(path).read_text().splitlines() if ln and not ln.startswith("#")][1:]


class DiskFills:
    """Stands in for the `os` module of organoid.paths: the first `keep` writes to the file
    named `name` succeed, the next one writes half of its bytes and fails with ENOSPC (a disk
    that fills up in the middle of a row), and so does every later one."""

    def __init__(self, name, keep):
        self.name, self.keep, self.writes = name, keep, 0

    def __getattr__(self, attr):
        return getattr(os, attr)

    def write(self, fd, data):
        if Path(os.readlink(f"/proc/self/fd/{fd}")).name != self.name:
            return os.write(fd, data)
        self.writes += 1
        if self.writes <= self.keep:
            return os.write(fd, data)
        os.write(fd, bytes(data)[:max(1, len(data) // 2)])
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


@pytest.fixture
def tiny_tmpfs(tmp_path):
    """A 64 KiB tmpfs (root and a kernel that allows it; else the test is skipped)."""
    d = tmp_path / "full"
    d.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs",
                                            str(d)], capture_output=True).returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    yield d
    subprocess.run(["umount", "-l", str(d)], capture_output=True)


# ---- the machinery ----------------------------------------------------------------------
def test_append_file_keeps_only_complete_rows(tmp_path, monkeypatch):
    f = tmp_path / "rows.csv"
    monkeypatch.setattr(paths, "os", DiskFills("rows.csv", keep=2))
    log = paths.AppendFile(f)
    log.write("a,b\n")
    log.write("1,2\n")
    with pytest.raises(paths.OutputError) as e:
        log.write("3,4\n")
    log.close()
    assert e.value.errno == errno.ENOSPC and e.value.filename == str(f)
    assert f.read_text() == "a,b\n1,2\n"          # the half row is cut off again
    assert "rows.csv" in paths.describe_os_error(e.value)


def test_dev_full_is_one_named_error():
    with pytest.raises(paths.OutputError, match="No space left") as e:
        paths.AppendFile("/dev/full").write("x\n")
    assert e.value.filename == "/dev/full"


def test_atomic_write_leaves_the_old_file_or_none(tmp_path):
    f = tmp_path / "run.json"
    f.write_text("old")
    with pytest.raises(paths.OutputError):
        with paths.atomic_write(f) as tmp:
            tmp.write_text("half")
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    assert f.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["run.json"]
    paths.write_text_atomic(f, "new")
    assert f.read_text() == "new" and len(list(tmp_path.iterdir())) == 1


def test_check_complete_catches_a_truncated_mesh(tmp_path):
    good, cut = tmp_path / "a.msh", tmp_path / "b.msh"
    good.write_text("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Elements\n1\n$EndElements\n")
    cut.write_text("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Elements\n1 2 3")
    paths.check_complete(good, b"$End")
    with pytest.raises(paths.OutputError, match="b.msh"):
        paths.check_complete(cut, b"$End")


def test_cut_partial_row_touches_only_the_last_row(tmp_path):
    f = tmp_path / "c.csv"
    f.write_text("h\n1\n2\n3,")
    assert paths.cut_partial_row(f) == 2 and f.read_text() == "h\n1\n2\n"
    assert paths.cut_partial_row(f) == 0 and f.read_text() == "h\n1\n2\n"


# ---- locks: two runs on one output ------------------------------------------------------
@pytest.fixture
def other_run():
    """A live process that is not this one (the owner of a foreign lock)."""
    p = subprocess.Popen(["sleep", "60"])
    yield p.pid
    p.kill()
    p.wait()


def _foreign_lock(lock: Path, pid: int):
    lock.write_text(json.dumps({"pid": pid, "host": socket.gethostname()}) + "\n")


def test_second_sweep_on_one_file_refused(tmp_path, capsys, other_run):
    out = tmp_path / "c.csv"
    _foreign_lock(tmp_path / ".c.csv.lock", other_run)
    line = _one_line(capsys, main(_sweep(out)), 2, ["in use", f"pid {other_run}"])
    assert socket.gethostname() in line and not out.exists()


def test_stale_lock_is_taken_over_and_released(tmp_path, capsys):
    p = subprocess.Popen(["true"])
    p.wait()  # a pid that no longer runs
    lock = tmp_path / ".c.csv.lock"
    _foreign_lock(lock, p.pid)
    assert main(_sweep(tmp_path / "c.csv")) == 0
    assert not lock.exists()                        # released when the command ends


def test_second_map_on_one_directory_refused(tmp_path, capsys, other_run):
    d = tmp_path / "m"
    d.mkdir()
    _foreign_lock(d / paths.LOCK_NAME, other_run)
    rc = main(["map", "--alpha-R-from", "0.85", "--alpha-R-to", "0.9", "--num-R", "2",
               "--alpha-gamma-from", "0", "--alpha-gamma-to", "0.5", "--num-gamma", "2",
               "--out", str(d), "--no-figure"])
    _one_line(capsys, rc, 2, ["in use"])
    assert [p.name for p in d.iterdir()] == [paths.LOCK_NAME]


def test_run_directory_of_another_run(tmp_path):
    d = tmp_path / "pb"
    d.mkdir()
    (d / "run.json").write_text("{}")
    (d / "event0_01_fold.npz").write_text("stale")
    with pytest.raises(ParameterError, match="--overwrite"):
        paths.claim_output_dir(d, "postbuckle")
    paths.release_locks()
    with pytest.raises(ParameterError, match="a postbuckle/relax run"):
        paths.claim_output_dir(d, "map", resume=True)  # a map never resumes a postbuckle
    paths.release_locks()
    paths.claim_output_dir(d, "postbuckle", overwrite=True)
    assert [p.name for p in d.iterdir()] == [paths.LOCK_NAME]  # the stale event is gone
    paths.release_locks()
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("keep")
    with pytest.raises(ParameterError, match="no organoid run"):
        paths.claim_output_dir(foreign, "postbuckle", overwrite=True)
    assert (foreign / "thesis.tex").read_text() == "keep"
    paths.release_locks()


# ---- full disks -------------------------------------------------------------------------
def test_sweep_disk_full_keeps_complete_rows(tmp_path, capsys, monkeypatch):
    out = tmp_path / "c.csv"
    # header + meta go in one write, then one write per row: the second row fails
    monkeypatch.setattr(paths, "os", DiskFills("c.csv", keep=2))
    line = _one_line(capsys, main(_sweep(out, "4")), 1, ["c.csv", "No space left"])
    assert "cannot write" in line
    rows = _data_lines(out)
    assert len(rows) == 1 and out.read_text().endswith("\n")
    monkeypatch.undo()
    assert main(_sweep(out, "4")) == 0                # the resume completes the curve
    assert len(_data_lines(out)) == 4


def test_sweep_on_a_full_tmpfs(tiny_tmpfs, capsys):
    # two free pages: one for the lock, one for about 20 of the 40 rows
    (tiny_tmpfs / "filler").write_bytes(b"x" * (64 - 8) * 1024)
    rc = main(_sweep(tiny_tmpfs / "c.csv", "40"))
    _one_line(capsys, rc, 1, ["c.csv", "No space left"])
    text = (tiny_tmpfs / "c.csv").read_text()
    assert text.endswith("\n") and "\0" not in text
    assert len(_data_lines(tiny_tmpfs / "c.csv")) >= 1


def test_demo_figure_cut_short_is_removed(tmp_path, capsys, monkeypatch):
    import matplotlib.figure

    def savefig(self, fname, **kw):
        Path(fname).write_bytes(b"\x89PNG half")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", savefig)
    _one_line(capsys, main(["demo", "--out", str(tmp_path)]), 1,
              ["thresholds.png", "No space left"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["thresholds.csv", "thresholds.json"]


def test_map_disk_full_then_resume(tmp_path, capsys, monkeypatch):
    argv = ["map", "--alpha-R-from", "0.85", "--alpha-R-to", "0.9", "--num-R", "2",
            "--alpha-gamma-from", "0", "--alpha-gamma-to", "0.5", "--num-gamma", "2",
            "--out", str(tmp_path / "m"), "--no-figure"]
    monkeypatch.setattr(paths, "os", DiskFills("phasemap.csv", keep=2))
    _one_line(capsys, main(argv), 1, ["phasemap.csv", "No space left"])
    monkeypatch.undo()
    assert main(argv) == 0                          # resumes its own directory
    assert len(_data_lines(tmp_path / "m" / "phasemap.csv")) == 4


# ---- cached rows are checked before they are served -------------------------------------
def _edit(path, column, value, row=0):
    lines = path.read_text().splitlines(keepends=True)
    head = next(i for i, ln in enumerate(lines) if not ln.startswith("#"))
    cols = lines[head].strip().split(",")
    fields = lines[head + 1 + row].rstrip("\n").split(",")
    fields[cols.index(column)] = value
    lines[head + 1 + row] = ",".join(fields) + "\n"
    path.write_text("".join(lines))


@pytest.mark.parametrize("column, value, words", [
    ("g_cr", "abc", ["g_cr", "damaged"]),
    ("g_cr", "nan", ["not finite"]),
    ("g_cr", "7.5", ["not in (1, g_max"]),
    ("m_cr", "1", ["m_cr"]),
    ("status", "okay", ["status"]),
    ("g_cr", "1.8", ["spot check"]),              # plausible, but not what the model gives
])
def test_damaged_cached_row_is_refused(tmp_path, capsys, column, value, words):
    out = tmp_path / "c.csv"
    assert main(_sweep(out, "2")) == 0
    _edit(out, column, value, row=1)
    before = out.read_text()
    capsys.readouterr()
    _one_line(capsys, main(_sweep(out, "2")), 2, words)
    assert out.read_text() == before                # refused, not "repaired"


def test_duplicate_rows_are_refused(tmp_path, capsys):
    out = tmp_path / "c.csv"
    assert main(_sweep(out, "2")) == 0
    text = out.read_text()
    out.write_text(text + text.splitlines(keepends=True)[-1])
    capsys.readouterr()
    _one_line(capsys, main(_sweep(out, "2")), 2, ["repeats"])


def test_cut_off_last_row_repaired_on_resume(tmp_path, capsys):
    out = tmp_path / "c.csv"
    assert main(_sweep(out, "3")) == 0
    lines = out.read_text().splitlines(keepends=True)
    out.write_text("".join(lines[:-1]) + lines[-1][:15])   # a crash in the last row
    assert main(_sweep(out, "3")) == 0
    rows = _data_lines(out)
    assert len(rows) == 3 and all(len(r.split(",")) == len(sw.COLUMNS) for r in rows)


def test_map_cached_rows_checked(tmp_path, capsys):
    argv = ["map", "--alpha-R-from", "0.85", "--alpha-R-to", "0.9", "--num-R", "2",
            "--alpha-gamma-from", "0", "--alpha-gamma-to", "0.5", "--num-gamma", "2",
            "--out", str(tmp_path / "m"), "--no-figure"]
    assert main(argv) == 0
    _edit(tmp_path / "m" / "phasemap.csv", "regime", "bulk", row=2)
    capsys.readouterr()
    _one_line(capsys, main(argv), 2, ["regime", "damaged"])


# ---- the remaining inputs ---------------------------------------------------------------
@pytest.mark.parametrize("argv, words", [
    (["demo", "--out", "/dev/full"], ["--out", "not a directory"]),
    (["demo", "--out", ""], ["--out", "empty"]),
    (["demo", "--out", "/proc/x"], ["--out", "/proc"]),
    (["map", "--alpha-R-from", "0.8", "--alpha-R-to", "0.9", "--num-R", "2",
      "--alpha-gamma-from", "0", "--alpha-gamma-to", "1", "--num-gamma", "2", "--out", ""],
     ["--out", "empty"]),
    (["map", "--alpha-R-from", "0.8", "--alpha-R-to", "0.9", "--num-R", "2",
      "--alpha-gamma-from", "0", "--alpha-gamma-to", "1", "--num-gamma", "2",
      "--out", "/proc/m"], ["--out"]),
    (["map", "--alpha-R-from", "0.8", "--alpha-R-to", "0.9", "--num-R", "1000",
      "--alpha-gamma-from", "0", "--alpha-gamma-to", "1", "--num-gamma", "1000",
      "--out", "m"], ["at most"]),
    (["map", "--alpha-R-from", "0.8", "--alpha-R-to", "0.9", "--num-R", "2",
      "--alpha-gamma-from", "0", "--alpha-gamma-to", "1", "--num-gamma", "2",
      "--g-max", "1e308", "--out", "m"], ["--g-max"]),
    (["threshold", "--alpha-R", "0.9", "--g-max", "1e308"], ["--g-max", "100"]),
    (["sweep", "--over", "alpha_gamma", "--from", "0", "--to", "1", "--alpha-R", "0.9",
      "--g-max", "1e308", "--out", "c.csv"], ["--g-max"]),
    (["threshold", "--alpha-R", "0.9", "--material", "gent", "--gent-Jm", "1e-320"],
     ["--gent-Jm", ">="]),
])
def test_bad_inputs_one_line(argv, words, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _one_line(capsys, main(argv), 2, words)
    assert not list(tmp_path.iterdir())


def test_demo_out_is_a_file(tmp_path, capsys):
    f = tmp_path / "f"
    f.write_text("keep")
    _one_line(capsys, main(["demo", "--out", str(f)]), 2, ["not a directory"])
    assert f.read_text() == "keep"


def test_demo_refuses_another_run_unless_overwrite(tmp_path, capsys):
    (tmp_path / "run.json").write_text("{}")
    _one_line(capsys, main(["demo", "--out", str(tmp_path)]), 2, ["--overwrite"])
    assert main(["demo", "--out", str(tmp_path), "--overwrite"]) == 0
    assert not (tmp_path / "run.json").exists() and (tmp_path / "thresholds.png").exists()
    assert main(["demo", "--out", str(tmp_path)]) == 0       # its own files: rewritten


def test_singular_stroh_block_is_not_a_traceback(capsys):
    """alpha_R = 0.01 (a nearly solid organoid) makes the Stroh frame singular for some m."""
    assert main(["threshold", "--alpha-R", "0.01", "--alpha-gamma", "1", *FAST]) == 0
    assert "Traceback" not in capsys.readouterr().err


def test_long_threshold_table_says_so(capsys, monkeypatch):
    import organoid.commands.threshold as cmd
    from organoid.stroh import NoRootError

    def stub(*a, **kw):
        raise NoRootError("stub")

    monkeypatch.setattr(cmd, "critical_threshold", stub)
    assert main(["threshold", "--alpha-R", "0.9", "--m-max", "2000"]) == 1
    assert "takes minutes" in capsys.readouterr().err


# ---- commands under mpirun: each writes and prints once ---------------------------------
def _mpirun(args, cwd, timeout=180):
    return subprocess.run(MPIRUN + ORGANOID + args, cwd=cwd, env=_env(), capture_output=True,
                          text=True, timeout=timeout)


@own_processes
def test_mpirun_prints_and_writes_once(tmp_path):
    p = _mpirun(["threshold", "--alpha-R", "0.9", *FAST, "--json"], tmp_path)
    assert p.returncode == 0, p.stderr
    assert len(p.stdout.strip().splitlines()) == 1 and json.loads(p.stdout)["m_cr"] == 7
    p = _mpirun(["infer", "--folds", "5", "--alpha-R", "0.9", "--alpha-gamma-to", "0.4",
                 "--json"], tmp_path)
    assert p.returncode == 0, p.stderr
    assert len(p.stdout.strip().splitlines()) == 1
    p = _mpirun(["demo", "--out", "d"], tmp_path)
    assert p.returncode == 0, p.stderr
    assert p.stdout.count("data:") == 1
    assert sorted(f.name for f in (tmp_path / "d").iterdir()) == [
        "thresholds.csv", "thresholds.json", "thresholds.png"]


@own_processes
def test_mpirun_map_distributes_and_writes_once(tmp_path):
    args = ["map", "--alpha-R-from", "0.85", "--alpha-R-to", "0.9", "--num-R", "2",
            "--alpha-gamma-from", "0", "--alpha-gamma-to", "0.5", "--num-gamma", "2",
            "--no-figure"]
    p = _mpirun(args + ["--out", "par"], tmp_path)
    assert p.returncode == 0, p.stderr
    assert p.stdout.count("4 points") == 1
    assert main(args + ["--out", str(tmp_path / "ser")]) == 0
    par = sorted(_data_lines(tmp_path / "par" / "phasemap.csv"))
    assert par == sorted(_data_lines(tmp_path / "ser" / "phasemap.csv")) and len(par) == 4


def _interrupt_sweep(cmd, out, sig):
    """Start the sweep command `cmd` (writing `out`), send `sig` once it has written two
    rows; (exit status, stderr).  No job outlives the test."""
    p = subprocess.Popen(cmd, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    try:
        t0 = time.monotonic()
        while not (out.exists() and len(_data_lines(out)) >= 2):
            assert p.poll() is None and time.monotonic() - t0 < 120
            time.sleep(0.2)
        p.send_signal(sig)
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate()
    return p.returncode, err


@own_processes
@pytest.mark.slow
def test_mpirun_sigterm_interrupts_every_rank(tmp_path):
    """mpirun (Open MPI 4.1) forwards SIGINT and SIGTERM to the ranks as SIGTERM and itself
    exits 1 after an abort whatever the ranks return; the ranks exit 143, say so once, and
    keep every complete row."""
    out = tmp_path / "c.csv"
    rc, err = _interrupt_sweep(MPIRUN + ORGANOID + _sweep(out, "3000"), out, signal.SIGTERM)
    assert rc in (1, 143)
    assert "Traceback" not in err and err.count("organoid: interrupted (SIGTERM)") == 1, err
    assert out.read_text().endswith("\n") and len(_data_lines(out)) >= 2


@own_processes
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_organoid_mpirun_exits_with_the_interrupt_status(tmp_path, sig):
    """organoid-mpirun forwards the signal to mpirun once and exits 128 + its number (130,
    143) after the ranks have closed their files; mpirun alone would exit 1."""
    out = tmp_path / "c.csv"
    rc, err = _interrupt_sweep([sys.executable, "-m", "organoid.mpilaunch", "-n", "2",
                                *_sweep(out, "3000")], out, sig)
    assert rc == 128 + sig, err
    assert "Traceback" not in err and err.count("organoid: interrupted (SIGTERM)") == 1, err
    assert out.read_text().endswith("\n") and len(_data_lines(out)) >= 2


@pytest.mark.parametrize("argv, words", [([], "no organoid command"),
                                         (["-n", "0", "demo"], "-n must be at least 1"),
                                         (["--mpirun", "/nonexistent/mpirun", "demo"],
                                          "cannot start /nonexistent/mpirun")])
def test_organoid_mpirun_bad_input_is_one_line(capsys, argv, words):
    from organoid.mpilaunch import main as launch
    assert launch(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err


# ---- finite-element commands ------------------------------------------------------------
@pytest.fixture
def shared_tmp(tmp_path):
    """tmp_path of rank 0 on every rank (FE commands under mpirun)."""
    if not started_by_launcher():
        return tmp_path
    from mpi4py import MPI
    return Path(MPI.COMM_WORLD.bcast(str(tmp_path), root=0))


def _barrier():
    if started_by_launcher():
        from mpi4py import MPI
        MPI.COMM_WORLD.barrier()


PB = ["postbuckle", "--alpha-R", "0.9", "--g-max", "1.1", "--resolution", "coarse",
      "--continuation", "natural", "--no-stability", "--xdmf-every", "-1", "--no-progress"]


@pytest.mark.fem
@pytest.mark.parametrize("argv, words", [
    (["inertia", "--alpha-R", "0.9", "--g-step", "1e-320"], ["--g-step", "at most"]),
    (["inertia", "--alpha-R", "0.9", "--petsc-option", "organoid_newton_snes_max_it"],
     ["--petsc-option", "no value"]),
    (["inertia", "--alpha-R", "0.9", "--petsc-option", "organoid_newton_snes_max_it=abc"],
     ["--petsc-option", "snes_max_it=abc"]),
    (["check-threshold", "--alpha-R", "0.9", "--petsc-option", "organoid_eps_eps_type=nope"],
     ["--petsc-option", "eps_type=nope"]),
    (["koiter", "--alpha-R", "0.9", "--petsc-option", "organoid_koiter_pc_type=nope"],
     ["--petsc-option"]),
])
def test_fe_bad_inputs_one_line(argv, words, capsys, shared_tmp, monkeypatch):
    monkeypatch.chdir(shared_tmp)
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err and "PETSC ERROR" not in err
    if launcher_rank() == 0:
        assert len(err.strip().splitlines()) == 1 and all(w in err for w in words), err


@pytest.mark.fem
def test_postbuckle_refuses_an_earlier_run(shared_tmp, capsys):
    d = shared_tmp / "pb"
    if launcher_rank() == 0:
        d.mkdir()
        (d / "run.json").write_text('{"status": "completed"}')
    _barrier()
    rc = main(PB + ["--out", str(d)])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    if launcher_rank() == 0:
        assert "--overwrite" in err and len(err.strip().splitlines()) == 1
    assert json.loads((d / "run.json").read_text())["status"] == "completed"


@pytest.mark.fem
@pytest.mark.mpi
def test_postbuckle_disk_full_keeps_rows_and_says_failed(shared_tmp, capsys, monkeypatch):
    """observables.csv cannot take its third row (header, g = 1, then the disk is full);
    --overwrite clears the stale event file of the earlier run first."""
    d = shared_tmp / "pb"
    if launcher_rank() == 0:
        d.mkdir()
        (d / "run.json").write_text("{}")
        (d / "event0_03_fold.npz").write_text("stale")
    _barrier()
    monkeypatch.setattr(paths, "os", DiskFills("observables.csv", keep=2))
    rc = main(PB + ["--out", str(d), "--overwrite"])
    monkeypatch.undo()
    err = capsys.readouterr().err
    assert rc == 1 and "Traceback" not in err and "HDF5" not in err
    if launcher_rank() == 0:
        assert err.strip() == (f"organoid: cannot write {str(d / 'observables.csv')!r}: "
                               f"No space left on device"), err
    _barrier()
    info = json.loads((d / "run.json").read_text())
    assert info["status"] == "failed" and "observables.csv" in info["message"]
    text = (d / "observables.csv").read_text()
    assert text.endswith("\n") and len(text.splitlines()) == 2   # header and g = 1
    assert not (d / "event0_03_fold.npz").exists() and not (d / paths.LOCK_NAME).exists()


@pytest.mark.fem
@pytest.mark.skipif(started_by_launcher(), reason="mounts a tmpfs: serial only")
def test_mesh_on_a_full_disk_is_removed(tiny_tmpfs, capsys):
    (tiny_tmpfs / "filler").write_bytes(b"x" * (64 - 16) * 1024)
    out = tiny_tmpfs / "m.msh"
    rc = main(["mesh", "--alpha-R", "0.9", "--resolution", "coarse", "--out", str(out)])
    _one_line(capsys, rc, 1, ["m.msh", "No space left"])
    assert sorted(p.name for p in tiny_tmpfs.iterdir()) == ["filler"]


@pytest.mark.fem
@pytest.mark.slow
@pytest.mark.skipif(started_by_launcher(), reason="mounts a tmpfs: serial only")
def test_postbuckle_fields_on_a_full_disk(tiny_tmpfs, capsys):
    """HDF5 fails quietly in the middle of the run: the fields are removed, which frees the
    space for run.json."""
    subprocess.run(["mount", "-o", "remount,size=200k", str(tiny_tmpfs)], check=True)
    d = tiny_tmpfs / "pb"
    rc = main(["postbuckle", "--alpha-R", "0.9", "--g-max", "1.3", "--resolution", "coarse",
               "--continuation", "natural", "--no-stability", "--xdmf-every", "1",
               "--no-progress", "--out", str(d)])
    err = capsys.readouterr().err
    assert rc == 1 and "HDF5" not in err and len(err.strip().splitlines()) == 1, err
    assert "No space left" in err
    info = json.loads((d / "run.json").read_text())
    assert info["status"] == "failed" and info.get("fields", "").startswith("removed"), info
    assert not list(d.glob("*.h5")) and (d / "observables.csv").read_text().endswith("\n")
    assert len((d / "observables.csv").read_text().splitlines()) >= 3  # rows before it filled


@pytest.mark.fem
@own_processes
def test_inertia_into_a_closed_pipe_is_quiet(tmp_path):
    cmd = " ".join(ORGANOID + ["inertia", "--alpha-R", "0.9", "--resolution", "coarse",
                               "--g-to", "1.04", "--g-step", "0.02"])
    p = subprocess.run(["bash", "-c", f"{cmd} | head -1; exit ${{PIPESTATUS[0]}}"],
                       cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=300)
    assert p.returncode == 141, p.stderr
    assert "PETSC" not in p.stderr and "Traceback" not in p.stderr and p.stderr.strip() == ""
    assert p.stdout.startswith("alpha_R = 0.9")


@pytest.mark.fem
def test_threshold_mismatch_guard():
    from organoid.drivers.radial import threshold_mismatch
    assert threshold_mismatch(1.7455, 7, 1.7450, 7, "polar coarse") is None
    why = threshold_mismatch(2.288, 104, 2.4876, 25, "polar coarse")
    assert "8.0 % below" in why and "--resolution" in why


@pytest.mark.fem
@pytest.mark.slow
def test_koiter_refuses_an_unresolved_critical_point(capsys):
    rc = main(["koiter", "--alpha-R", "0.9", "--alpha-gamma", "50", "--resolution", "coarse"])
    err = capsys.readouterr().err
    assert rc == 1 and "Traceback" not in err
    if launcher_rank() == 0:
        assert "below the Stroh threshold" in err and "--resolution" in err


@pytest.mark.fem
def test_a_run_that_fails_before_its_branch_says_why(tmp_path, monkeypatch):
    """A check that gives up before the continuation (e.g. spurious modes below the FE
    threshold) leaves run.json `failed` with the exception, not `interrupted`."""
    import organoid.drivers.postbuckle as pb
    from organoid.drivers.config import ContinuationConfig, MeshConfig, OutputConfig, \
        PostbuckleConfig
    from organoid.params import Params

    def give_up(*args, **kwargs):
        raise RuntimeError("no bracketed threshold")
    monkeypatch.setattr(pb, "_arclength", give_up)
    out = tmp_path / "run"
    with pytest.raises(RuntimeError):
        pb.postbuckle(PostbuckleConfig(
            Params(0.9, 0.0), 2.0, mesh=MeshConfig(resolution="coarse"),
            continuation=ContinuationConfig(method="arclength", switch=True),
            output=OutputConfig(out=out, xdmf_every=-1, progress=False)))
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed"
    assert info["message"] == "RuntimeError: no bracketed threshold"
