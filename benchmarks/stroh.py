"""Timing of the Stroh threshold solver (not a test: always exits 0).

    /usr/bin/python3 benchmarks/stroh.py [--repeat 5] [--num 100] [--profile]

Prints the median wall and CPU (time.process_time) time of one critical_threshold(0.9,
0.5) with m_max=60 (m = 2..60, g_m to 1e-8; target <= 0.1 s) and with the adaptive
cut-off (target <= 1 s), and of a --num point alpha_gamma curve (alpha_R = 0.9,
alpha_gamma in [0, 2], organoid.sweep, fresh cache) with 1 and 2 processes (target
<= 60 s per 100 points), with PASS/FAIL.  The verdict is on wall time; CPU times and an
idle-machine estimate (CPU / workers) are printed alongside because other jobs on a shared
machine inflate wall times.  --profile adds a cProfile of one threshold (m_max=60) and of a
few curve points.
"""
from __future__ import annotations

import argparse
import io
import os
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path


import numpy as np  # noqa: E402

from organoid.stroh import critical_mode, critical_threshold  # noqa: E402
from organoid.sweep import sweep, threshold_row  # noqa: E402

TARGET_THRESHOLD_60 = 0.1   # s, one critical_threshold with m = 2..60
TARGET_THRESHOLD = 1.0      # s, one critical_threshold with the adaptive cut-off
TARGET_CURVE = 60.0         # s, 100-point alpha_gamma curve


def _median_time(fn, repeat):
    """Median wall time, all wall times, median CPU time of this process."""
    times, cpu = [], []
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        fn()
        times.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return statistics.median(times), times, statistics.median(cpu)


def _cpu_all():
    """CPU seconds of this process and of its finished children (pool workers)."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def _verdict(t, target):
    return "PASS" if t <= target else "FAIL"


def _curve(num, jobs):
    with tempfile.TemporaryDirectory() as d:
        t, c = time.perf_counter(), _cpu_all()
        res = sweep("alpha_gamma", np.linspace(0.0, 2.0, num), alpha_R=0.9,
                    out=Path(d) / "curve.csv", jobs=jobs, progress=False)
        return time.perf_counter() - t, _cpu_all() - c, res


def _profile(points):
    # this directory's profile.py would shadow the standard library's, which cProfile imports
    here = os.path.dirname(os.path.abspath(__file__))
    saved = sys.path[:]
    sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != here]
    try:
        import cProfile
        import pstats
    finally:
        sys.path[:] = saved
    prof = cProfile.Profile()
    prof.enable()
    critical_threshold(0.9, 0.5, m_max=60)
    for ag in points:
        threshold_row((0.9, ag, 0.0))
    prof.disable()
    s = io.StringIO()
    pstats.Stats(prof, stream=s).sort_stats("tottime").print_stats(12)
    return s.getvalue()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--num", type=int, default=100, help="points of the curve")
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args(argv)

    # other jobs on the machine inflate wall times; CPU times are printed alongside, and
    # CPU / min(jobs, cores) estimates the wall time on an idle machine
    print(f"os.cpu_count() = {os.cpu_count()}; load average {os.getloadavg()[0]:.2f}")
    critical_threshold(0.9, 0.5, m_max=60)  # warm-up (imports, caches)
    for label, kw, target in (("m_max=60", {"m_max": 60}, TARGET_THRESHOLD_60),
                              ("m_max=None (adaptive)", {}, TARGET_THRESHOLD)):
        med, times, cpu = _median_time(lambda kw=kw: critical_threshold(0.9, 0.5, **kw),
                                       args.repeat)
        print(f"critical_threshold(0.9, 0.5, {label}): median {med:.3f} s "
              f"(min {min(times):.3f}, max {max(times):.3f}, n={args.repeat}; CPU {cpu:.3f} s)"
              f"  target <= {target:g} s: {_verdict(med, target)} "
              f"(CPU: {_verdict(cpu, target)})")
    th = critical_threshold(0.9, 0.5)
    med, _, _ = _median_time(lambda: critical_mode(th), args.repeat)
    print(f"critical_mode (localisation, per sweep point): median {med:.3f} s")

    scale = 100.0 / args.num  # the target is for 100 points
    for jobs in (1, 2):
        t, cpu, res = _curve(args.num, jobs)
        m = [r["m_max"] for r in res.rows if r["m_max"]]
        idle = cpu / min(jobs, os.cpu_count() or 1)
        print(f"{args.num}-point alpha_gamma curve, jobs={jobs}: {t:.1f} s "
              f"({t / args.num:.2f} s/point; CPU {cpu:.1f} s -> ~{idle:.1f} s on an idle "
              f"machine; adaptive m_max {min(m)}..{max(m)}; load {os.getloadavg()[0]:.2f})  "
              f"target <= {TARGET_CURVE:g} s per 100 points: "
              f"{_verdict(t * scale, TARGET_CURVE)} (idle estimate: "
              f"{_verdict(idle * scale, TARGET_CURVE)})")
    if args.profile:
        print(_profile([0.0, 0.5, 1.0, 1.5, 2.0]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
