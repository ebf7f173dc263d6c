"""Timing of the ball's axisymmetric FE threshold (not a test: always exits 0).

    PYTHONPATH=. .venv/bin/python benchmarks/sphere_fe.py [--resolution default]

Prints, for (alpha_R, alpha_gamma) = (0.9, 0.5) (surface mode, l = 5) and (0.8, 1.0)
(interface mode, l = 5), the wall and CPU time of one
organoid.drivers.radial.check_threshold with the ball's model (the Stroh search, the mesh,
the form compilation, the bracketing eigen-solves, the inertia check and the secant root), the
dofs and eigen-solves, the FE/Stroh difference, the machine load, and PASS/FAIL against the
target of 60 s on the default mesh.
"""
from __future__ import annotations

import argparse
import logging
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

TARGET_S = 60.0
POINTS = ((0.9, 0.5), (0.8, 1.0))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", default="default")
    args = ap.parse_args(argv)
    logging.getLogger().setLevel(logging.WARNING)
    from organoid.drivers.radial import check_threshold
    from organoid.fem.energy import BALL, OrganoidModel
    from organoid.params import Params
    model = OrganoidModel(geometry=BALL)
    for aR, ag in POINTS:
        load = os.getloadavg()[0]
        t, c = time.perf_counter(), time.process_time()
        th = check_threshold(Params(aR, ag), args.resolution, model=model)
        wall, cpu = time.perf_counter() - t, time.process_time() - c
        print(f"ball ({aR}, {ag}), {args.resolution} mesh: g_cr_fe = {th.g_cr:.6f} (l = "
              f"{th.m_cr}, {th.localisation}), Stroh {th.g_cr_stroh:.6f}, FE/Stroh - 1 = "
              f"{th.rel_diff:+.1e}; {th.n_dofs} dofs, {th.evaluations} eigen-solves; wall "
              f"{wall:.1f} s, CPU {cpu:.1f} s (load {load:.1f})  "
              f"{'PASS' if wall <= TARGET_S else 'FAIL'} (target {TARGET_S:g} s)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
