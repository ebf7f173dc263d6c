"""Fig. agcr_vs_ar: alpha_gamma^tr, where the critical mode moves from the free surface to
the lumen-cortex interface, vs alpha_R (alpha_k = 0).

    /usr/bin/python3 paper/fig_agcr_vs_ar.py [--quick] [--replot] [--jobs N]

alpha_gamma^tr is found by organoid.stroh.transition_alpha_gamma (bisection on the
localisation of the critical mode, tolerance _common.TR_TOL); the CSV also holds g_cr and
m_cr just below and above it.  Data: paper/figures/agcr_vs_ar.csv.
"""
from __future__ import annotations

import sys

import _common as C
import matplotlib.pyplot as plt
import numpy as np

NAME = "agcr_vs_ar"
# 0.90 and 0.95 are the alpha_R of Fig. fixalphaR; 0.85 completes the quick subset.
FULL = sorted({*C.grid(0.80, 0.96, 0.02), 0.85, 0.95, 0.97})
QUICK = [0.80, 0.85, 0.90, 0.95]


def data(quick=False, jobs=1, replot=False):
    return C.transition_rows(QUICK if quick else FULL, jobs=jobs, replot=replot)


def plot(rows, quick=False):
    ok = sorted((r for r in rows if r["status"] == "ok"), key=lambda r: r["alpha_R"])
    fig, (ax, ax_g) = plt.subplots(2, 1, figsize=(4.6, 5.0), sharex=True,
                                   gridspec_kw={"height_ratios": (1.6, 1), "hspace": 0.08})
    aR = np.array([r["alpha_R"] for r in ok])
    ax.plot(aR, [r["alpha_gamma_tr"] for r in ok], "o-", color="k", ms=4)
    ax.set_ylabel(r"$\alpha_\gamma^\mathrm{tr}$")
    ax.text(0.97, 0.95, "interface modes above\nsurface modes below", ha="right", va="top",
            transform=ax.transAxes, fontsize=7, color="0.3")
    ax_g.plot(aR, [r["g_cr_below"] for r in ok], "o-", ms=3, color=C.COLORS["surface"],
              label=r"$g_\mathrm{cr}$ just below")
    ax_g.plot(aR, [r["g_cr_above"] for r in ok], "s--", ms=3, mfc="none",
              color=C.COLORS["interface"], label=r"$g_\mathrm{cr}$ just above")
    ax_g.set_ylabel(r"$g_\mathrm{cr}$ at $\alpha_\gamma^\mathrm{tr}$")
    ax_g.set_xlabel(r"$\alpha_R$")
    ax_g.legend(fontsize=7, frameon=False)
    for r in rows:
        if r["status"] != "ok":
            ax.plot([r["alpha_R"]], [0], "x", color="k", clip_on=False)
    return C.save(fig, C.stem(NAME, quick))


def main(argv=None) -> int:
    return C.script_main(__doc__, data, plot, argv)


if __name__ == "__main__":
    sys.exit(main())
