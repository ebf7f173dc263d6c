"""Fig. confronto (Appendix B): g_cr (top) and m_cr (bottom) vs alpha_gamma for
alpha_R = 0.9 without (alpha_k = 0) and with (alpha_k = 0.5) the Matrigel springs.

    /usr/bin/python3 paper/fig_confronto.py [--quick] [--replot] [--jobs N]

Data: paper/figures/confronto.csv (organoid.sweep rows); alpha_k = 0 points already in
the cache of Fig. fixalphaR are copied from it rather than recomputed.
"""
from __future__ import annotations

import sys

import _common as C
import fig_fixalphaR
import matplotlib.pyplot as plt
from matplotlib.lines import Line2D

NAME = "confronto"
CSV = C.FIG_DIR / f"{NAME}.csv"
ALPHA_R = 0.9
ALPHA_K = (0.0, 0.5)
STYLE = {0.0: ("k", "-"), 0.5: ("tab:green", "--")}


def data(quick=False, jobs=1, replot=False):
    ags = fig_fixalphaR.alpha_gammas(quick)
    points = [(ALPHA_R, ag, ak) for ak in ALPHA_K for ag in ags]
    rows = C.threshold_rows(CSV, points, "alpha_gamma", jobs=jobs, replot=replot,
                            sources=[fig_fixalphaR.CSV])
    return {ak: [r for r in rows if abs(r["alpha_k"] - ak) < 1e-12] for ak in ALPHA_K}


def max_difference(curves):
    """Largest |g_cr(alpha_k = 0.5) - g_cr(0)| over the common alpha_gamma points."""
    a, b = ({round(r["alpha_gamma"], 12): r["g_cr"] for r in curves[ak] if r["status"] == "ok"}
            for ak in ALPHA_K)
    common = sorted(set(a) & set(b))
    return max(abs(b[x] - a[x]) for x in common) if common else None


def plot(curves, quick=False):
    fig = plt.figure(figsize=(4.8, 4.6))
    ax_g, ax_m = C.stacked_axes(fig, fig.add_gridspec(1, 1)[0])
    for ak in ALPHA_K:
        color, ls = STYLE[ak]
        C.plot_curve(ax_g, ax_m, curves[ak], "alpha_gamma", color=color, linestyle=ls,
                     open_markers=ak != ALPHA_K[0])
    dg = max_difference(curves)
    if dg is not None:
        ax_g.text(0.97, 0.05, rf"max $|\Delta g_\mathrm{{cr}}| = {dg:.4f}$", ha="right",
                  transform=ax_g.transAxes, fontsize=7, color="0.3")
    ax_g.set_title(rf"$\alpha_R = {ALPHA_R:g}$", fontsize=10)
    ax_m.set_xlabel(r"$\alpha_\gamma$")
    ax_m.set_xlim(0, 2)
    lines = [Line2D([], [], color=STYLE[ak][0], ls=STYLE[ak][1], label=rf"$\alpha_k = {ak:g}$")
             for ak in ALPHA_K]
    C.localisation_legend(ax_g, extra=lines)
    return C.save(fig, C.stem(NAME, quick))


def main(argv=None) -> int:
    return C.script_main(__doc__, data, plot, argv)


if __name__ == "__main__":
    sys.exit(main())
