"""Benchmark of the Fig. ampiezza(b) continuation (alpha_R = 0.9, alpha_gamma = 0.5, from
g = 1 to past the threshold until Newton stops or g = 2.25), on 1 and 2 MPI ranks.

    PYTHONPATH=. /usr/bin/python3 benchmarks/fem.py [--resolution default] [--ranks 1 2]

Prints the DOF count, the time per Newton iteration split into assembly (residual +
Jacobian) and linear solve (MUMPS factorisation + solve), the total continuation time and
the peak memory (ru_maxrss, the largest rank), and PASS/FAIL against the target of the
whole diagram in <= 5 minutes on 2 cores.  Always exits 0.  The 2-rank run is this script
re-launched under `mpirun -n 2` (--child), which reports through a JSON file.
"""
from __future__ import annotations

import argparse
import json
import logging
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET_S = 300.0
ALPHA_R, ALPHA_GAMMA, G_MAX, G_FIGURE = 0.9, 0.5, 2.25, 2.1646  # as paper/run_postbuckling.py


def measure(resolution: str, element: str) -> dict:
    logging.getLogger().setLevel(logging.WARNING)
    from mpi4py import MPI

    from organoid.drivers.config import (MeshConfig, SolverConfig, ContinuationConfig,
                                         OutputConfig, PostbuckleConfig)
    from organoid.drivers.postbuckle import postbuckle
    from organoid.params import Params
    comm = MPI.COMM_WORLD
    cfg = PostbuckleConfig(params=Params(ALPHA_R, ALPHA_GAMMA), g_max=G_MAX,
                           mesh=MeshConfig(resolution=resolution),
                           solver=SolverConfig(element=element),
                           continuation=ContinuationConfig(landings=(G_FIGURE,)),
                           output=OutputConfig(progress=False, xdmf_every=-1))
    t0 = time.perf_counter()
    run = postbuckle(cfg)
    total = time.perf_counter() - t0
    t = run.info["timings"]
    its = max(1, t["newton_iterations"])
    rss_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    res = {
        "ranks": comm.size, "resolution": resolution, "element": element,
        "dofs": run.info["dofs"], "steps": run.info["steps"],
        "newton_iterations": t["newton_iterations"],
        "assembly_per_it": comm.allreduce(t["residual_assembly"] + t["jacobian_assembly"],
                                          op=MPI.MAX) / its,
        "linear_solve_per_it": comm.allreduce(t["linear_solve"], op=MPI.MAX) / its,
        "total_s": comm.allreduce(total, op=MPI.MAX),
        "peak_rss_mb_max_rank": comm.allreduce(rss_kb, op=MPI.MAX) / 1024,
        "peak_rss_mb_sum": comm.allreduce(rss_kb, op=MPI.SUM) / 1024,
        "g_reached": run.info["g_reached"], "status": run.info["status"],
        "g_cr": run.info["stroh"]["g_cr"],
    }
    return res


def report(r: dict):
    print(f"ranks {r['ranks']}: {r['dofs']} dofs ({r['resolution']}, {r['element']}), "
          f"{r['steps']} steps, {r['newton_iterations']} Newton iterations")
    print(f"  per iteration: assembly {r['assembly_per_it'] * 1e3:.1f} ms, "
          f"linear solve (MUMPS) {r['linear_solve_per_it'] * 1e3:.1f} ms")
    print(f"  continuation to g = {r['g_reached']:.6f} ({r['status']}; Stroh g_cr = "
          f"{r['g_cr']:.5f}): {r['total_s']:.1f} s; peak memory {r['peak_rss_mb_max_rank']:.0f} MB"
          f" per rank ({r['peak_rss_mb_sum']:.0f} MB all ranks)")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--resolution", default="default")
    p.add_argument("--element", default="cr")
    p.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    p.add_argument("--child", help=argparse.SUPPRESS)  # JSON file for the mpirun child
    args = p.parse_args(argv)
    if args.child:
        r = measure(args.resolution, args.element)
        from mpi4py import MPI
        if MPI.COMM_WORLD.rank == 0:
            Path(args.child).write_text(json.dumps(r))
        return 0
    results = []
    for n in args.ranks:
        if n == 1:
            results.append(measure(args.resolution, args.element))
        else:
            mpirun = shutil.which("mpirun")
            if mpirun is None:
                print(f"ranks {n}: mpirun not found, skipped")
                continue
            with tempfile.TemporaryDirectory() as tmp:
                out = Path(tmp) / "result.json"
                env = {k: v for k, v in os.environ.items()
                       if not k.startswith(("OMPI_", "PMIX_", "PMI_"))}
                cmd = [mpirun, "--allow-run-as-root", "--oversubscribe", "-n", str(n),
                       sys.executable, __file__, "--resolution", args.resolution,
                       "--element", args.element, "--child", str(out)]
                proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
                if proc.returncode or not out.is_file():
                    print(f"ranks {n}: run failed ({proc.returncode}): {proc.stderr[-500:]}")
                    continue
                results.append(json.loads(out.read_text()))
        report(results[-1])
    if results:
        best = min(results, key=lambda r: r["total_s"])
        verdict = "PASS" if best["total_s"] <= TARGET_S else "FAIL"
        print(f"{verdict}: Fig. ampiezza(b) diagram in {best['total_s']:.1f} s on "
              f"{best['ranks']} rank(s) (target <= {TARGET_S:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
