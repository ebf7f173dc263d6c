"""The Snakemake workflow of the studies (workflow/Snakefile, docs/workflow.md): its dry run
under the local and the SLURM profile plans one job per case of the paper scripts with the
declared resources, and one small rule runs for real and is then up to date.

Each test works in a copy of paper/*.py and workflow/ in a temporary directory (the
Snakefile's workdir is the copy's root), so nothing is written into paper/figures/.
Skipped when the `snakemake` command is missing (`make setup-workflow` installs it).
"""
import csv
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "paper"))

SNAKEMAKE = shutil.which("snakemake")
pytestmark = pytest.mark.skipif(SNAKEMAKE is None, reason="snakemake not installed "
                                "(make setup-workflow)")


@pytest.fixture
def tree(tmp_path):
    """A repository without data: the scripts, the workflow, and this interpreter as the
    .venv the Snakefile runs its jobs with."""
    shutil.copytree(ROOT / "paper", tmp_path / "paper",
                    ignore=shutil.ignore_patterns("figures", "__pycache__"))
    shutil.copytree(ROOT / "workflow", tmp_path / "workflow",
                    ignore=shutil.ignore_patterns(".done", ".snakemake"))
    if sys.prefix != sys.base_prefix:  # a venv is found from its own directory: link all of it
        (tmp_path / ".venv").symlink_to(sys.prefix, target_is_directory=True)
    else:
        (tmp_path / ".venv" / "bin").mkdir(parents=True)
        (tmp_path / ".venv" / "bin" / "python").symlink_to(sys.executable)
    return tmp_path


def snakemake(tree, *args, path=None, timeout=120):
    env = dict(os.environ)
    if path is not None:
        env["PATH"] = path
    return subprocess.run([SNAKEMAKE, "-s", str(tree / "workflow" / "Snakefile"), *args],
                          cwd=tree, env=env, capture_output=True, text=True, timeout=timeout)


def job_counts(out: str) -> dict:
    """The dry run's 'Job stats' table as {rule: count}."""
    table = out.split("Job stats:", 1)[1]
    return {m.group(1): int(m.group(2))
            for m in re.finditer(r"^(\w+)\s+(\d+)\s+\d+\s+\d+\s*$", table, re.M)}


def planned(out: str, rule: str) -> list:
    """The dry run's jobs of this rule: the text from its 'rule' line to the next job's
    timestamp line (resources, then the shell command)."""
    chunks = re.split(r"^\[[^\]\n]+\]$", out, flags=re.M)
    return [c for c in chunks if re.search(rf"^(local)?rule {rule}:", c, re.M)]


def test_local_dry_run_plans_every_case(tree):
    import run_adapt
    import run_beyond

    r = snakemake(tree, "--profile", "workflow/profiles/local", "-n", "all")
    assert r.returncode == 0, r.stderr + r.stdout
    counts = job_counts(r.stdout)
    assert counts["beyond_case"] == len(run_beyond.cases("all"))
    assert counts["adapt_case"] == len(run_adapt.CASES)
    assert counts["postbuckling_run"] == 2
    for rule in ("beyond_summary", "adapt_summary", "beyond_figures", "linear_summary",
                 "postbuckling_figures", "crossval_extensions", "phasemap", "readme"):
        assert counts[rule] == 1, rule
    # every case a job of its own, run by its script's single-case option
    names = {run_beyond.name_of(c) for c in run_beyond.cases("all")}
    jobs = planned(r.stdout, "beyond_case")
    assert {re.search(r"--case (\S+)", b).group(1) for b in jobs} == names
    # no MPI locally by default: the case runs under plain python
    assert all("mpirun" not in b and "mpi=" not in b for b in jobs)
    # the default-mesh runs ask for more memory and time than the coarse ones
    mem = {re.search(r"--case (\S+)", b).group(1): int(re.search(r"mem_mb=(\d+)", b).group(1))
           for b in jobs}
    assert mem["switch_aR0.9_ag0_default"] > mem["switch_aR0.9_ag0_coarse"]


def test_slurm_dry_run_without_sbatch(tree):
    """The dry run never calls sbatch, sinfo or sacct: it runs where SLURM is not installed
    (PATH without /usr/local, where a site's SLURM commands would usually be)."""
    r = snakemake(tree, "--profile", "workflow/profiles/slurm", "-n", "beyond",
                  path="/usr/bin:/bin")
    assert r.returncode == 0, r.stderr + r.stdout
    jobs = planned(r.stdout, "beyond_case")
    assert jobs
    # the profile's ranks as SLURM tasks, started by srun, one CPU per rank
    for b in jobs:
        assert re.search(r"\bmpi=srun\b", b) and re.search(r"\btasks=4\b", b), b
        assert re.search(r"\bcpus_per_task=1\b", b) and "runtime=" in b, b
        assert re.search(r"^\s*srun -n 4 \S+ paper/run_beyond.py --case ", b, re.M), b
    # a landing case of run_beyond.MPI_RANKS on its own ranks, whatever the profile's: as
    # many SLURM tasks as it starts; the others one task, under plain python
    import run_beyond
    landings = {re.search(r"--landing (\S+)", b).group(1): b
                for rule in ("landing_case", "landing_case_mpi")
                for b in planned(r.stdout, rule)}
    assert set(landings) == set(run_beyond.LANDING_CASES)
    for name, b in landings.items():
        n = run_beyond.MPI_RANKS.get(name, 1)
        if n > 1:
            assert re.search(rf"\btasks={n}\b", b) and re.search(r"\bmpi=srun\b", b), b
            assert re.search(rf"^\s*srun -n {n} \S+ paper/run_beyond.py --landing ", b,
                             re.M), b
        else:
            assert "tasks=" not in b and "srun" not in b, b


def test_one_rule_for_real_then_up_to_date(tree):
    """The quick Fig. fixalphagamma (a Stroh sweep of a few points) through the workflow."""
    from organoid.stroh import critical_threshold

    target = "paper/figures/fixalphagamma_quick.png"
    r = snakemake(tree, target, "--profile", "workflow/profiles/local", "-j", "2",
                  "--config", "quick=true", timeout=600)
    assert r.returncode == 0, r.stderr + r.stdout
    for name in ("fixalphagamma.csv", "fixalphagamma_quick.png", "fixalphagamma_quick.pdf"):
        assert (tree / "paper" / "figures" / name).stat().st_size > 0, name
    rows = [row for row in csv.DictReader(
        line for line in open(tree / "paper" / "figures" / "fixalphagamma.csv")
        if not line.startswith("#"))]
    ok = [row for row in rows if row["status"] == "ok"]
    assert len(ok) >= 5
    row = ok[len(ok) // 2]
    th = critical_threshold(float(row["alpha_R"]), float(row["alpha_gamma"]),
                            float(row["alpha_k"]), g_max=4.0)
    assert float(row["g_cr"]) == pytest.approx(th.g_cr, rel=1e-6)
    assert int(row["m_cr"]) == th.m_cr
    # the engine's own bookkeeping: nothing left to do, and a lost figure is one job again
    again = snakemake(tree, target, "--profile", "workflow/profiles/local", "-n",
                      "--config", "quick=true")
    assert again.returncode == 0 and "Nothing to be done" in again.stdout, again.stdout
    (tree / target).unlink()
    redo = snakemake(tree, target, "--profile", "workflow/profiles/local", "-n",
                     "--config", "quick=true")
    assert job_counts(redo.stdout) == {"fixalphagamma": 1, "total": 1}, redo.stdout
