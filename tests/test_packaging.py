"""A non-editable `pip install .` into a fresh virtual environment works outside the source
tree: the gmsh sources ship as package data (importlib.resources), and the FE commands run.

Not marked `fem`, so it runs once (serially), not again under mpirun.
"""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.packaging

REPO = Path(__file__).resolve().parents[1]


def _sources(dest: Path):
    """Copy the tracked files (a build in a copy leaves the work tree clean)."""
    files = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True,
                           check=True).stdout.split()
    for f in files:
        src = REPO / f
        if src.is_file():
            (dest / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / f)


def test_installed_package_runs_mesh_and_postbuckle(tmp_path):
    pytest.importorskip("dolfinx")
    if shutil.which("git") is None or not (REPO / ".git").exists():
        pytest.skip("needs the git checkout to copy the sources")
    src, venv, work = tmp_path / "src", tmp_path / "venv", tmp_path / "work"
    src.mkdir()
    work.mkdir()
    _sources(src)
    # the same interpreter the project's venv comes from (Debian's, with its dolfinx)
    base = getattr(sys, "_base_executable", sys.executable)
    subprocess.run([base, "-m", "venv", "--system-site-packages", str(venv)], check=True)
    py = venv / "bin" / "python"
    subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-build-isolation", "--no-deps",
                    str(src)], check=True, cwd=work)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    loc = subprocess.run([str(py), "-c", "import organoid; print(organoid.__file__)"],
                         capture_output=True, text=True, check=True, cwd=work, env=env)
    assert str(venv) in loc.stdout  # the installed copy, not the source tree
    exe = str(venv / "bin" / "organoid")
    r = subprocess.run([exe, "mesh", "--alpha-R", "0.9", "--resolution", "coarse", "--kind",
                        "gmsh", "--out", "m.msh"], capture_output=True, text=True, cwd=work,
                       env=env)
    assert r.returncode == 0, r.stderr
    assert (work / "m.msh").stat().st_size > 0
    r = subprocess.run([exe, "postbuckle", "--alpha-R", "0.9", "--resolution", "coarse",
                        "--g-max", "1.2", "--no-progress", "--out", "run"],
                       capture_output=True, text=True, cwd=work, env=env)
    assert r.returncode == 0, r.stderr
    assert "reached g = 1.2" in r.stdout
    assert (work / "run" / "observables.csv").is_file()
