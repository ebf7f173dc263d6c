"""Timing of the generalised Stroh threshold (not a test: always exits 0).

    .venv/bin/python benchmarks/stroh_general.py [--repeat 3]

Prints the median wall and CPU time of one critical_threshold(0.9, 0.5, m_max=60) for the
paper's case and for the extensions (organoid.materials), with PASS/FAIL against the targets:
<= 1 s when the base state is in closed form (neo-Hookean tissue, any growth law), <= 2 s
otherwise (multiplier by Chebyshev quadrature, doubled Magnus steps).  Other jobs on a shared
machine inflate wall times; the CPU time is printed alongside.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from organoid.materials import (CustomMaterial, Gent, IsotropicGrowth, NeoHookean,  # noqa: E402
                                RadialGrowth, TangentialGrowth, Yeoh, exp)
from organoid.stroh import critical_threshold  # noqa: E402
from organoid.tissue import Tissue  # noqa: E402

CASES = [
    ("neo-hookean, isotropic (paper)", NeoHookean(), None, 1.0),
    ("neo-hookean, tangential (closed form)", NeoHookean(), TangentialGrowth(), 1.0),
    ("neo-hookean, radial (closed form, no root)", NeoHookean(), RadialGrowth(), 1.0),
    ("neo-hookean forced general (quadrature)",
     CustomMaterial(lambda I1: 0.5 * (I1 - 2), name="nh-general"), None, 2.0),
    ("gent J_m=10, isotropic", Gent(10.0), None, 2.0),
    ("gent J_m=3, isotropic", Gent(3.0), None, 2.0),
    ("gent J_m=10, tangential", Gent(10.0), TangentialGrowth(), 2.0),
    ("yeoh c2=0.05 c3=0.01, isotropic", Yeoh(0.05, 0.01), None, 2.0),
    ("fung b=2 (user W, numerical W1/W11), isotropic",
     CustomMaterial(lambda I1: (exp(2.0 * (I1 - 2)) - 1) / 4.0, name="fung", b=2.0), None, 2.0),
]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    print(f"os.cpu_count() = {os.cpu_count()}; load average {os.getloadavg()[0]:.2f}")
    critical_threshold(0.9, 0.5, m_max=60)  # warm-up
    for label, mat, law, target in CASES:
        wall, cpu = [], []
        for _ in range(args.repeat):
            t, c = time.perf_counter(), time.process_time()
            try:
                th = critical_threshold(0.9, 0.5, m_max=60,
                                        tissue=Tissue(mat or NeoHookean(),
                                                      law or IsotropicGrowth()))
                res = f"g_cr = {th.g_cr:.6f}, m_cr = {th.m_cr}"
            except Exception as e:  # noqa: BLE001 -- NoRootError for radial growth
                res = type(e).__name__
            wall.append(time.perf_counter() - t)
            cpu.append(time.process_time() - c)
        w, c = statistics.median(wall), statistics.median(cpu)
        print(f"{label:50s} wall {w:.3f} s  CPU {c:.3f} s  target <= {target:g} s: "
              f"{'PASS' if w <= target else 'FAIL'} (CPU: {'PASS' if c <= target else 'FAIL'})"
              f"  [{res}]")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
