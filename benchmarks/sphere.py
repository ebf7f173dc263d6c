"""Timing of one sphere threshold (not a test: always exits 0).

    .venv/bin/python benchmarks/sphere.py [--repeat 5]

Prints the median wall and CPU time of organoid.sphere_stroh.sphere_threshold at
(alpha_R, alpha_gamma) = (0.9, 0.5) (surface mode) and (0.9, 2.0) (interface mode, higher
degrees), adaptive cut-off in l, with PASS/FAIL against the target of 1 s.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from organoid.sphere_stroh import sphere_threshold  # noqa: E402

TARGET = 1.0  # s


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    sphere_threshold(0.9, 0.5)  # imports, caches
    for ag in (0.5, 2.0):
        wall, cpu = [], []
        for _ in range(args.repeat):
            t, c = time.perf_counter(), time.process_time()
            th = sphere_threshold(0.9, ag)
            wall.append(time.perf_counter() - t)
            cpu.append(time.process_time() - c)
        w = statistics.median(wall)
        print(f"sphere_threshold(0.9, {ag}): g_cr = {th.g_cr:.6f}, l_cr = {th.l_cr}, "
              f"l up to {th.l_max}; median wall {w:.3f} s, CPU {statistics.median(cpu):.3f} s"
              f"  {'PASS' if w <= TARGET else 'FAIL'} (target {TARGET:g} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
