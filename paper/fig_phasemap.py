"""Phase map: g_cr contours, m_cr regions, the surface/interface transition line
and the wild-type/LIS1 presets on alpha_R in [0.7, 0.97] x alpha_gamma in [0, 2] (50 x 50).

    .venv/bin/python paper/fig_phasemap.py [--quick] [--replot] [--jobs N]

Data: paper/figures/phasemap.csv (one row per point), phasemap_transition.csv
(alpha_gamma^tr per alpha_R, to 1e-4), phasemap.json (parameters); organoid.phasemap, a
resumable cache (a rerun only replots).  --quick: a 10 x 10 map under
paper/figures/phasemap_quick/.
"""
from __future__ import annotations

import sys

import _common as C

from organoid.phasemap import load_phase_map, phase_map, plot_phase_map

RANGE_R, RANGE_G = (0.7, 0.97), (0.0, 2.0)


def main(argv=None) -> int:
    args = C.parser(__doc__.splitlines()[0]).parse_args(argv)
    n = 10 if args.quick else 50
    out = C.FIG_DIR / "phasemap_quick" if args.quick else C.FIG_DIR
    if args.replot:
        pm = load_phase_map(out)
    else:
        pm = phase_map(RANGE_R, n, RANGE_G, n, out=out, jobs=args.jobs,
                       info={"script": "paper/fig_phasemap.py"})
        print(f"{n} x {n} map: {pm.computed_columns} columns computed, "
              f"{pm.fallback_count} fallback points, {pm.wall_time:.1f} s")
    for p in plot_phase_map(pm, out / "phasemap"):
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
