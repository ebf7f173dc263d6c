"""Benchmark of `organoid relax` (organoid.drivers.relax) at alpha_R = 0.9, alpha_gamma = 0,
g = 1.75 (past the Stroh threshold, inside the stable range of the wrinkle on both meshes):
from the radial state pushed along its lowest unstable eigenvector down to the stable
wrinkle, with the full-disk stability of every accepted step.  Targets (2 cores): <= 120 s on the coarse
mesh, <= 900 s on the default mesh.

    python benchmarks/relax.py [--resolution coarse|default|both] [--g 1.75 | --at-snap
                               | --from-loss]

--at-snap: a hard case instead, at the g just past the loss of stability of the committed
after-snap run of that mesh (paper/figures/beyond/snap_aR0.9_ag0_<mesh>, its run.json
after_snap g_snap), with the IPC self-contact barrier, from the radial state: the descent
goes from the radial state into the folded, self-contacting state.

--from-loss: relax from the loss of stability (the issue's case): the last stable state of
a `postbuckle --switch --save-states` run to g_snap (made first, not timed), relaxed at
g_snap with the IPC barrier, as `postbuckle --after-snap` does.

Prints the wall and CPU time, the number of descent steps, the landed state and
PASS/FAIL against the target.  Always exits 0.
"""
from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import time
from pathlib import Path

TARGETS = {"coarse": 120.0, "default": 900.0}
ROOT = Path(__file__).resolve().parents[1]


def snap_g(resolution: str) -> float:
    """g_snap of the committed after-snap run at (0.9, 0) on this mesh."""
    info = json.loads((ROOT / "paper" / "figures" / "beyond" / f"snap_aR0.9_ag0_{resolution}"
                       / "run.json").read_text())
    return float(info["after_snap"]["g_snap"])


def last_stable_state(resolution: str, g_snap: float, scratch: Path) -> int:
    """Run `postbuckle --switch --save-states` at (0.9, 0) to g_snap on this mesh into
    scratch; the row of the last stable state of its branch before stability is lost."""
    import csv

    from organoid.cli import main as organoid
    organoid(["postbuckle", "--alpha-R", "0.9", "--alpha-gamma", "0", "--resolution",
              resolution, "--switch", "--g-max", repr(g_snap), "--stop-delta-r", "0.3",
              "--save-states", "--xdmf-every", "-1", "--no-progress", "--overwrite",
              "--out", str(scratch)])
    with open(scratch / "observables.csv") as f:
        rows = list(csv.DictReader(f))
    first_lost = next(i for i, r in enumerate(rows) if i > 0 and r["stable"] == "0"
                      and rows[i - 1]["stable"] == "1")
    return first_lost - 1


def run(resolution: str, g: float, contact: bool = False, source=None) -> None:
    from organoid.drivers.config import MeshConfig, OutputConfig
    from organoid.drivers.relax import RelaxConfig, relax
    from organoid.fem.contact import ContactParams
    from organoid.params import Params
    start = {} if source is None else {"start": "from", "source": source[0],
                                       "row": source[1]}
    t0, c0 = time.perf_counter(), time.process_time()
    r = relax(RelaxConfig(Params(0.9, 0.0), g=g, mesh=MeshConfig(resolution=resolution),
                          output=OutputConfig(xdmf_every=-1, progress=False),
                          contact=ContactParams() if contact else None, **start))
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    f = r.info.get("final", {})
    target = TARGETS[resolution]
    print(f"relax ({resolution}, {r.info['dofs']} dofs, g = {g:g}"
          f"{', contact ipc' if contact else ''}"
          f"{'' if source is None else f', from row {source[1]}'}): {r.branch.status}, "
          f"{len(r.rows) - 1} steps, {'stable' if f.get('stable') else 'unstable'}, "
          f"delta_r = {f.get('delta_r', float('nan')):.5g}, {f.get('sulci')} sulci; "
          f"{wall:.1f} s wall, {cpu:.1f} s CPU (target <= {target:.0f} s): "
          f"{'PASS' if wall <= target and r.ok else 'FAIL'}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", default="coarse", choices=("coarse", "default", "both"))
    ap.add_argument("--g", type=float, default=1.75)
    how = ap.add_mutually_exclusive_group()
    how.add_argument("--at-snap", action="store_true",
                     help="at the committed after-snap run's g_snap, with IPC contact, "
                          "from the radial state")
    how.add_argument("--from-loss", action="store_true",
                     help="at that g_snap, with IPC contact, from the last stable state "
                          "before the loss of stability")
    args = ap.parse_args(argv)
    logging.getLogger().setLevel(logging.WARNING)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    for res in (("coarse", "default") if args.resolution == "both" else (args.resolution,)):
        if args.from_loss:
            import tempfile
            with tempfile.TemporaryDirectory() as tmp:
                g = snap_g(res)
                row = last_stable_state(res, g, Path(tmp) / "branch")
                run(res, g, contact=True, source=(Path(tmp) / "branch", row))
        else:
            run(res, snap_g(res) if args.at_snap else args.g, contact=args.at_snap)
    return 0


if __name__ == "__main__":
    sys.exit(main())
