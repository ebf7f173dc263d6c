"""Fig. fixalphaR: g_cr and m_cr vs alpha_gamma in [0, 2] for (a) alpha_R = 0.9 and
(b) alpha_R = 0.95, with alpha_gamma^tr (surface -> interface) marked.

    /usr/bin/python3 paper/fig_fixalphaR.py [--quick] [--replot] [--jobs N]

Data: paper/figures/fixalphaR.csv (organoid.sweep rows); alpha_gamma^tr from the cache of
Fig. agcr_vs_ar (paper/figures/agcr_vs_ar.csv).
"""
from __future__ import annotations

import sys

import _common as C
import matplotlib.pyplot as plt

NAME = "fixalphaR"
CSV = C.FIG_DIR / f"{NAME}.csv"
ALPHA_R = (0.9, 0.95)


def alpha_gammas(quick: bool) -> list[float]:
    return C.grid(0.0, 2.0, 0.2 if quick else 0.025)


def data(quick=False, jobs=1, replot=False):
    """{alpha_R: rows} and {alpha_R: alpha_gamma^tr}."""
    ags = alpha_gammas(quick)
    points = [(aR, ag, 0.0) for aR in ALPHA_R for ag in ags]
    rows = C.threshold_rows(CSV, points, "alpha_gamma", jobs=jobs, replot=replot)
    curves = {aR: [r for r in rows if abs(r["alpha_R"] - aR) < 1e-12] for aR in ALPHA_R}
    tr = {aR: C.transition_of(aR, jobs=jobs, replot=replot) for aR in ALPHA_R}
    return curves, tr


def plot(curves, tr, quick=False):
    fig = plt.figure(figsize=(9, 4.2))
    gs = fig.add_gridspec(1, 2, wspace=0.28)
    for k, aR in enumerate(ALPHA_R):
        ax_g, ax_m = C.stacked_axes(fig, gs[k])
        C.plot_curve(ax_g, ax_m, curves[aR], "alpha_gamma")
        C.mark_transition((ax_g, ax_m), tr[aR])
        ax_g.set_title(f"({'ab'[k]}) " + rf"$\alpha_R = {aR:g}$", fontsize=10)
        ax_m.set_xlabel(r"$\alpha_\gamma$")
        ax_m.set_xlim(0, 2)
        if k == 0:
            C.localisation_legend(ax_g)
    return C.save(fig, C.stem(NAME, quick))


def main(argv=None) -> int:
    args = C.parser(__doc__.splitlines()[0]).parse_args(argv)
    curves, tr = data(args.quick, args.jobs, args.replot)
    plot(curves, tr, args.quick)
    return 0


if __name__ == "__main__":
    sys.exit(main())
