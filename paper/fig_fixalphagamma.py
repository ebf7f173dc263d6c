"""Fig. fixalphagamma: g_cr and m_cr vs alpha_R for alpha_gamma = (a) 0, (b) 0.5, (c) 1,
(d) 1.5 (alpha_k = 0).

    /usr/bin/python3 paper/fig_fixalphagamma.py [--quick] [--replot] [--jobs N]

Data: paper/figures/fixalphagamma.csv (organoid.sweep rows).
"""
from __future__ import annotations

import sys

import _common as C
import matplotlib.pyplot as plt

NAME = "fixalphagamma"
CSV = C.FIG_DIR / f"{NAME}.csv"
ALPHA_GAMMA = (0.0, 0.5, 1.0, 1.5)


def alpha_Rs(quick: bool) -> list[float]:
    return C.grid(0.70, 0.95, 0.05) + [0.97] if quick else C.grid(0.70, 0.97, 0.01)


def data(quick=False, jobs=1, replot=False):
    aRs = alpha_Rs(quick)
    points = [(aR, ag, 0.0) for ag in ALPHA_GAMMA for aR in aRs]
    rows = C.threshold_rows(CSV, points, "alpha_R", jobs=jobs, replot=replot)
    return {ag: [r for r in rows if abs(r["alpha_gamma"] - ag) < 1e-12] for ag in ALPHA_GAMMA}


def plot(curves, quick=False):
    fig = plt.figure(figsize=(9, 8))
    gs = fig.add_gridspec(2, 2, wspace=0.28, hspace=0.3)
    for k, ag in enumerate(ALPHA_GAMMA):
        ax_g, ax_m = C.stacked_axes(fig, gs[k // 2, k % 2])
        C.plot_curve(ax_g, ax_m, curves[ag], "alpha_R")
        ax_g.set_title(f"({'abcd'[k]}) " + rf"$\alpha_\gamma = {ag:g}$", fontsize=10)
        ax_m.set_xlabel(r"$\alpha_R$")
        if k == 0:
            C.localisation_legend(ax_g)
    return C.save(fig, C.stem(NAME, quick))


def main(argv=None) -> int:
    return C.script_main(__doc__, data, plot, argv)


if __name__ == "__main__":
    sys.exit(main())
