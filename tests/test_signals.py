"""Ctrl-C and SIGTERM (organoid.signals, organoid.cli): a post-buckling run interrupted for
real closes its files, records status "interrupted" and exits 130/143 with one line; sweep
workers never outlive their parent (SIGTERM or SIGKILL of the parent)."""
import json
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from organoid.signals import Terminated, exit_status, handle_signals, signal_name

from _helpers import own_processes

ORGANOID = [sys.executable, "-m", "organoid"]
# these tests start their own processes: not under mpirun (every rank would start them)


def _env():
    return {**os.environ, "ORGANOID_PROGRESS": "0", "OMP_NUM_THREADS": "1"}


def _wait_for(predicate, proc, timeout, what):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if predicate():
            return
        if proc.poll() is not None:
            out, err = proc.communicate()
            pytest.fail(f"process ended (status {proc.returncode}) before {what}:\n{err}")
        time.sleep(0.2)
    proc.kill()
    pytest.fail(f"timed out waiting for {what}")


def _data_rows(path: Path) -> int:
    try:
        lines = [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]
    except FileNotFoundError:
        return 0
    return max(0, len(lines) - 1)  # minus the header


# ---- unit level -------------------------------------------------------------------------
def test_terminated_is_a_keyboard_interrupt_with_its_status():
    assert issubclass(Terminated, KeyboardInterrupt)
    assert exit_status(Terminated()) == 143 and signal_name(Terminated()) == "SIGTERM"
    assert exit_status(KeyboardInterrupt()) == 130
    assert signal_name(KeyboardInterrupt()) == "SIGINT"


def test_handle_signals_installs_and_restores():
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # what importing gmsh does
    try:
        with handle_signals():
            assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
            with pytest.raises(Terminated):
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(1)  # the handler runs at the next bytecode
        assert signal.getsignal(signal.SIGINT) is signal.SIG_DFL
        assert signal.getsignal(signal.SIGTERM) is before[signal.SIGTERM]
    finally:
        for s, h in before.items():
            signal.signal(s, h)


def test_main_restores_the_handlers(capsys):
    from organoid.cli import main
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    assert main(["threshold", "--alpha-R", "0.9", "--m-max", "10"]) == 0
    assert {s: signal.getsignal(s) for s in before} == before


@pytest.mark.fem
def test_gmsh_session_keeps_python_sigint_handler():
    """Importing gmsh resets SIGINT to the default action; the session puts Python's
    handler back (the caller's, or default_int_handler if it had none)."""
    from organoid.fem.mesh import _gmsh_session
    before = signal.getsignal(signal.SIGINT)
    try:
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        with _gmsh_session():
            assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler

        def mine(signum, frame):
            raise KeyboardInterrupt

        signal.signal(signal.SIGINT, mine)
        with _gmsh_session():
            assert signal.getsignal(signal.SIGINT) is mine
        assert signal.getsignal(signal.SIGINT) is mine
    finally:
        signal.signal(signal.SIGINT, before)


# ---- a real post-buckling run, interrupted ----------------------------------------------
def _check_fields(out: Path):
    for name in ("fields.xdmf", "deformed.xdmf"):
        ET.parse(out / name)  # well-formed XML (raises otherwise)
    try:
        import h5py
    except ImportError:
        h5py = None
    for name in ("fields.h5", "deformed.h5"):
        assert (out / name).stat().st_size > 0
        if h5py is not None:
            with h5py.File(out / name, "r") as f:
                assert len(f.keys()) > 0
    if h5py is None:  # the mesh can be read back by DOLFINx
        code = ("from mpi4py import MPI; from dolfinx.io import XDMFFile\n"
                f"with XDMFFile(MPI.COMM_SELF, {str(out / 'fields.xdmf')!r}, 'r') as f:\n"
                "    m = f.read_mesh(name='mesh')\n"
                "print(m.topology.index_map(2).size_local)")
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           timeout=300)
        assert r.returncode == 0 and int(r.stdout.split()[-1]) > 0, r.stderr


@own_processes
@pytest.mark.fem
@pytest.mark.parametrize("sig, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)],
                         ids=["SIGINT", "SIGTERM"])
def test_postbuckle_interrupted(sig, status, tmp_path):
    out = tmp_path / "run"
    # radial steps below the threshold: many quick steps, so the run is still going when
    # the signal arrives, however slow the machine
    argv = ORGANOID + ["postbuckle", "--alpha-R", "0.9", "--resolution", "coarse",
                       "--g-max", "1.5", "--dg-max", "0.002", "--xdmf-every", "1",
                       "--no-progress", "--out", str(out)]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=_env())
    try:
        _wait_for(lambda: _data_rows(out / "observables.csv") >= 2, proc, 900,
                  "two rows of observables.csv")
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == status, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert "Traceback" not in err
    assert lines and lines[-1] == f"organoid: interrupted ({signal.Signals(sig).name})", err
    assert len(lines) == 1, err
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted"
    assert info["steps"] >= 1
    _check_fields(out)


# ---- sweep workers die with their parent ------------------------------------------------
def _children(pid: int) -> list:
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        if int(fields[1]) == pid:
            out.append(int(d.name))
    return out


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rindex(")") + 2:].split()[0] not in ("Z", "X")


@own_processes
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc and prctl: Linux")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_sweep_workers_die_with_the_parent(sig, tmp_path):
    out = tmp_path / "curve.csv"
    # adaptive mode cut-off: each point takes a fraction of a second; 400 points keep both
    # workers busy for minutes
    argv = ORGANOID + ["sweep", "--over", "alpha_gamma", "--from", "0", "--to", "2",
                       "--num", "400", "--alpha-R", "0.9", "--jobs", "2", "--out", str(out)]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=_env())
    workers = []
    try:
        _wait_for(lambda: _data_rows(out) >= 1, proc, 300, "the first row")
        workers = _children(proc.pid)
        assert len(workers) >= 2, workers  # the pool's workers (and its manager)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
        t0 = time.monotonic()
        while any(_alive(w) for w in workers) and time.monotonic() - t0 < 60:
            time.sleep(0.2)
        survivors = [w for w in workers if _alive(w)]
    finally:
        if proc.poll() is None:
            proc.kill()
        for w in workers:
            if _alive(w):
                try:
                    os.kill(w, signal.SIGKILL)  # our own test's processes only
                except OSError:
                    pass
    assert not survivors, f"workers {survivors} outlived the parent"
    if sig == signal.SIGTERM:
        assert proc.returncode == 143, err
        assert "Traceback" not in err
        assert err.strip().splitlines()[-1] == "organoid: interrupted (SIGTERM)", err
    else:
        assert proc.returncode == -signal.SIGKILL
    assert _data_rows(out) >= 1  # the rows written so far are kept
