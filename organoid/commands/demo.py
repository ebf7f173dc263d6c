"""`organoid demo`: thresholds of the wild-type and LIS1 presets, with a figure."""
from __future__ import annotations

from ..demo import preset_thresholds
from ..paths import claim_output_dir
from .common import EXIT_OK, on_rank0


def add_arguments(p):
    p.add_argument("--out", default="out/demo",
                   help="output directory (default out/demo; a rerun rewrites its files)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace another run that --out holds (its files are removed)")


def run(args) -> int:
    def work():
        # the demo rewrites its own files; another command's run is replaced on request
        claim_output_dir(args.out, "demo", overwrite=args.overwrite, resume=True)
        preset_thresholds(args.out)
        return EXIT_OK

    return on_rank0(work)
