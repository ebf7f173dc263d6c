"""`organoid demo`: thresholds of the wild-type and LIS1 presets, with a figure."""
from __future__ import annotations

from ..demo import preset_thresholds
from .common import EXIT_OK




def add_arguments(p):
    p.add_argument("--out", default="out/demo", help="output directory")


def run(args) -> int:
    preset_thresholds(args.out)
    return EXIT_OK
