"""Two MPI ranks reproduce the serial observables of a short coarse continuation to 1e-8.

Serial pytest: the 2-rank run is `mpirun -n 2 python -m organoid postbuckle` in a
subprocess, compared with the same run in this process.  Under `mpirun -n 2 python -m
pytest`: the run on COMM_WORLD is compared with a serial run on COMM_SELF on each rank.
"""
import logging
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

pytestmark = [pytest.mark.fem, pytest.mark.mpi]

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ALPHA_R, ALPHA_GAMMA, G_MAX = 0.9, 0.5, 2.15   # up to just below the threshold (2.160)
LANDINGS = (1.5, 2.0, 2.1)
COMPARED = ("delta_r", "energy_num", "thickness_ridge", "thickness_furrow")


def _config(out=None):
    from organoid.drivers.config import (MeshConfig, ContinuationConfig, OutputConfig,
                                         PostbuckleConfig)
    from organoid.params import Params
    return PostbuckleConfig(params=Params(ALPHA_R, ALPHA_GAMMA), g_max=G_MAX,
                            mesh=MeshConfig(resolution="coarse"),
                            continuation=ContinuationConfig(landings=LANDINGS),
                            output=OutputConfig(out=out, progress=False, xdmf_every=-1))


def _table(run):
    return {"g": run.column("g"), **{k: run.column(k) for k in COMPARED}}


def _compare(a, b):
    for g in LANDINGS + (G_MAX,):
        i, j = int(np.nonzero(a["g"] == g)[0][0]), int(np.nonzero(b["g"] == g)[0][0])
        for k in COMPARED:
            assert abs(a[k][i] - b[k][j]) <= 1e-8 * max(1.0, abs(a[k][i])), (g, k, a[k][i],
                                                                              b[k][j])


def test_two_ranks_reproduce_serial(tmp_path):
    from mpi4py import MPI

    from organoid.drivers.postbuckle import postbuckle
    from organoid.fem.output import read_csv
    logging.getLogger().setLevel(logging.WARNING)
    world = MPI.COMM_WORLD
    serial = _table(postbuckle(_config(), comm=MPI.COMM_SELF))
    if world.size > 1:
        parallel = _table(postbuckle(_config(), comm=world))
        _compare(serial, parallel)
        return
    mpirun = shutil.which("mpirun")
    if mpirun is None:
        pytest.skip("mpirun not found")
    out = tmp_path / "np2"
    # a clean environment: the singleton MPI of this process must not leak into mpirun
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("OMPI_", "PMIX_", "PMI_", "HYDRA_"))}
    env["PYTHONPATH"] = ROOT + os.pathsep + env.get("PYTHONPATH", "")
    # the timeout only guards against a hang: on 2 cores shared with the other test worker
    # and a load of 6, the run took 2 to 5 minutes
    cmd = [mpirun, "--allow-run-as-root", "--oversubscribe", "-n", "2", sys.executable, "-m",
           "organoid", "postbuckle", "--alpha-R", str(ALPHA_R), "--alpha-gamma",
           str(ALPHA_GAMMA), "--g-max", str(G_MAX), "--resolution", "coarse", "--land",
           *map(str, LANDINGS), "--xdmf-every", "-1", "--no-progress", "--out", str(out)]
    proc = subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    data = read_csv(out / "observables.csv")
    import json
    assert json.loads((out / "run.json").read_text())["mpi_ranks"] == 2
    _compare(serial, data)
