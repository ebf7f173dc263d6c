"""Timing of the default test suite (not a test: always exits 0).

    .venv/bin/python benchmarks/test_suite.py [--target 360]

Runs `make test` in the repository (the README's test command, as CI runs it) and prints its
wall time against the target (`make test` at most 6 minutes on a 2-core machine after
set-up), with the closing lines of each pytest run.  A cold FFCx cache (a fresh machine)
adds the compilation of every form once; run it twice to see both.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--target", type=float, default=360.0, help="seconds (default 360)")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    proc = subprocess.run(["make", "test"], cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    closing = [ln for ln in proc.stdout.splitlines() if " passed" in ln or " failed" in ln]
    for ln in closing:
        print(f"  {ln.strip()}")
    verdict = "PASS" if proc.returncode == 0 and wall <= args.target else "FAIL"
    print(f"make test: {wall:.0f} s wall (target <= {args.target:.0f} s), exit "
          f"{proc.returncode}: {verdict}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
