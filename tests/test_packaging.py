"""Packaging: the package list of pyproject.toml covers the source tree, the gmsh sources
(meshes/, the package organoid.meshes) are found by the installed package, and a
non-editable `pip install .` into a fresh virtual environment works outside the source tree.

Not marked `fem`, so it runs once (serially), not again under mpirun.
"""
import importlib.resources
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import organoid

REPO = Path(__file__).resolve().parents[1]


def test_package_list_names_every_package_of_the_source_tree():
    config = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    on_disk = {".".join(p.parent.relative_to(REPO).parts)
               for p in (REPO / "organoid").rglob("__init__.py")}
    mapped = {name: REPO / d for name, d in config["package-dir"].items()}
    assert set(config["packages"]) == on_disk | set(mapped)
    assert all((d / "__init__.py").is_file() for d in mapped.values())


def test_mesh_sources_are_package_data():
    """Every meshes/*.geo is a resource of organoid.meshes in the environment running the
    tests (the editable install of `make setup`, or an installed copy)."""
    shipped = {p.name for p in importlib.resources.files("organoid.meshes").iterdir()}
    sources = {p.name for p in (REPO / "meshes").glob("*.geo")}
    assert sources and sources <= shipped
    if Path(organoid.__file__).resolve().is_relative_to(REPO):  # editable: the sources
        assert Path(str(importlib.resources.files("organoid.meshes"))).resolve() == \
            (REPO / "meshes").resolve()


def _sources(dest: Path):
    """Copy the tracked files (a build in a copy leaves the work tree clean)."""
    files = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True,
                           check=True).stdout.split()
    for f in files:
        src = REPO / f
        if src.is_file():
            (dest / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / f)


@pytest.mark.packaging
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
    geo = subprocess.run([str(py), "-c", "from organoid.fem import mesh; "
                          "print(mesh.geo_path('gmsh'))"],
                         capture_output=True, text=True, check=True, cwd=work, env=env)
    assert str(venv) in geo.stdout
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
