"""Timing of the phase map (not a test: always exits 0).

    .venv/bin/python benchmarks/map.py [--num 50] [--jobs 2] [--validate N]

Runs the num x num map alpha_R in [0.7, 0.97] x alpha_gamma in [0, 2] (alpha_k = 0) into a
temporary directory with organoid.phasemap.phase_map and prints the wall time (target:
50 x 50 with 2 jobs in <= 120 s on 2 cores), the CPU time of this process and its workers,
and per-point statistics: how many points the screen decided and how many fell back to
critical_threshold, the modes refined per point.  --validate N compares N random points (0: none, -1: all) with
independent critical_threshold calls (g_cr to 1e-7, m_cr exactly).
"""
from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from organoid.phasemap import MAP_CSV, phase_map  # noqa: E402
from organoid.stroh import critical_threshold  # noqa: E402
from organoid.sweep import parse_rows, read_table  # noqa: E402

TARGET = 120.0


def _cpu_all():
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--num", type=int, default=50)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--validate", type=int, default=0)
    args = ap.parse_args(argv)
    print(f"os.cpu_count() = {os.cpu_count()}; load average {os.getloadavg()[0]:.2f}")
    with tempfile.TemporaryDirectory() as d:
        t, c = time.perf_counter(), _cpu_all()
        pm = phase_map((0.7, 0.97), args.num, (0.0, 2.0), args.num, out=d, jobs=args.jobs,
                       progress=False)
        wall, cpu = time.perf_counter() - t, _cpu_all() - c
        rows = parse_rows(read_table(Path(d) / MAP_CSV)[2])
    n = len(rows)
    fb = sum(r["method"] == "fallback" for r in rows)
    ref = np.array([r["refined"] for r in rows if r["method"] == "screened"])
    interface = sum(r["regime"] == "interface" for r in rows)
    tr = [t for t in pm.transition if t.get("status") == "ok"]
    print(f"{args.num} x {args.num} map, jobs={args.jobs}: {wall:.1f} s wall "
          f"({wall / n * 1e3:.0f} ms/point; CPU {cpu:.1f} s, ~{cpu / args.jobs:.1f} s on an idle "
          f"machine; load {os.getloadavg()[0]:.2f})  target <= {TARGET:g} s: "
          f"{'PASS' if wall <= TARGET else 'FAIL'} (idle estimate: "
          f"{'PASS' if cpu / args.jobs <= TARGET else 'FAIL'})")
    print(f"points: {n}; screened {n - fb}, fallback to critical_threshold {fb} "
          f"({fb / n:.1%}; the first point of each of the {args.num} columns is one); "
          f"interface regime {interface}")
    if ref.size:
        print(f"modes refined per screened point: median {np.median(ref):.0f}, "
              f"mean {ref.mean():.1f}, max {ref.max()}")
    print(f"transition line: {len(tr)} of {len(pm.transition)} columns switch inside "
          f"[0, 2]; {sum(t['evaluations'] for t in tr)} bisection thresholds")
    if args.validate:
        rng = np.random.default_rng(0)
        pick = range(n) if args.validate < 0 else rng.choice(n, min(n, args.validate),
                                                            replace=False)
        bad = 0
        t = time.perf_counter()
        for k in pick:
            r = rows[k]
            th = critical_threshold(r["alpha_R"], r["alpha_gamma"], r["alpha_k"])
            if abs(th.g_cr - r["g_cr"]) > 1e-7 or th.m_cr != r["m_cr"]:
                bad += 1
                print(f"  MISMATCH at alpha_R={r['alpha_R']:.6g} alpha_gamma="
                      f"{r['alpha_gamma']:.6g}: map {r['g_cr']:.9f} ({r['m_cr']}), "
                      f"critical_threshold {th.g_cr:.9f} ({th.m_cr})")
        print(f"validation: {len(pick)} points against critical_threshold, {bad} mismatches "
              f"({time.perf_counter() - t:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
