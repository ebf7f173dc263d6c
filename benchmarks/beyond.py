"""Benchmark of the post-buckling tools beyond the paper:

  * the arclength run at alpha_R = 0.9, alpha_gamma = 0, from g = 1 (the paper's
    imperfection) to delta_r = 0.15 (or until the branch has come back 0.01 in g after its
    fold), with the Hessian inertia and lowest eigenpairs at every state; target <= 10 min
    on 2 cores;
  * one Koiter analysis at the FE critical point (threshold bracketing included); target
    <= 60 s.

    python benchmarks/beyond.py [--resolution default]

Prints the wall and CPU time of each, the number of states and events, PASS/FAIL against the
targets and the machine load.  Always exits 0.
"""
from __future__ import annotations

import argparse
import logging
import os
import sys
import time

TARGET_ARCLENGTH_S, TARGET_KOITER_S = 600.0, 60.0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", default="default")
    args = ap.parse_args(argv)
    logging.getLogger().setLevel(logging.WARNING)
    from organoid.drivers.branch import koiter_at_threshold
    from organoid.drivers.config import (MeshConfig, ContinuationConfig, OutputConfig,
                                         PostbuckleConfig)
    from organoid.drivers.postbuckle import postbuckle
    from organoid.params import Params

    params = Params(0.9, 0.0)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    t0, c0 = time.perf_counter(), time.process_time()
    run = postbuckle(PostbuckleConfig(
        params=params, g_max=3.0, mesh=MeshConfig(resolution=args.resolution),
        continuation=ContinuationConfig(method="arclength", stop_delta_r=0.15,
                                        fold_return=0.01, max_steps=400),
        output=OutputConfig(xdmf_every=-1, progress=False)))
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    last = run.observables[-1]
    print(f"arclength ({args.resolution}, {run.info['dofs']} dofs): {len(run.observables)} "
          f"states, {len(run.info.get('events', []))} events, status {run.info['status']}, "
          f"last g = {last.g:.6f}, delta_r = {last.delta_r:.4f}")
    print(f"  wall {wall:.1f} s, CPU {cpu:.1f} s -> "
          f"{'PASS' if wall <= TARGET_ARCLENGTH_S else 'FAIL'} (target {TARGET_ARCLENGTH_S:.0f} s)")
    t0, c0 = time.perf_counter(), time.process_time()
    k = koiter_at_threshold(params, args.resolution)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    print(f"koiter ({args.resolution}): g_c = {k['g_c']:.6f}, m = {k['m']}, {k['kind']}, "
          f"A = {k['amplitude_coefficient']:.4f}")
    print(f"  wall {wall:.1f} s, CPU {cpu:.1f} s -> "
          f"{'PASS' if wall <= TARGET_KOITER_S else 'FAIL'} (target {TARGET_KOITER_S:.0f} s)")
    print(f"load average {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
