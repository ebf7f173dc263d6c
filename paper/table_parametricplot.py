"""Table parametricplot: critical-mode shapes for alpha_R = 0.9, 0.95 (rows) and
alpha_gamma = 0, 0.5, 1, 2 (columns), alpha_k = 0.

    /usr/bin/python3 paper/table_parametricplot.py [--quick] [--replot] [--jobs N]

Each panel is the base state at its own g_cr plus the critical mode
u = eps U(r) cos(m theta), v = eps V(r) sin(m theta) with eps such that the largest
incremental radial displacement is 0.05 R_o (R_o = 1: lengths are scaled by the reference
outer radius), as in the caption of the paper's table.  Colour: |incremental
displacement| / max; lines: deformed lumen-cortex interface and free surface (thick),
material circles and radii (thin).

Data: paper/figures/parametricplot.csv, long format: one row per radius of each mode
profile (r, U, V in the current radius of the base state), with g_cr, m_cr repeated.
--quick is accepted for uniformity (the table is cheap) and writes *_quick figures.
"""
from __future__ import annotations

import sys

import _common as C
import matplotlib.pyplot as plt
import numpy as np

NAME = "parametricplot"
CSV = C.FIG_DIR / f"{NAME}.csv"
ALPHA_R = (0.9, 0.95)
ALPHA_GAMMA = (0.0, 0.5, 1.0, 2.0)
AMPLITUDE = 0.05  # max incremental radial displacement / R_o (paper's caption)
COLUMNS = ("alpha_R", "alpha_gamma", "alpha_k", "g_cr", "m_cr", "localisation", "i",
           "r", "U", "V")
KEYS = ("alpha_R", "alpha_gamma", "alpha_k")


def mode_rows(point) -> list[dict]:
    """Critical threshold and critical-mode profile at point (module level: picklable)."""
    from organoid.stroh import critical_mode, critical_threshold

    aR, ag, ak = point
    th = critical_threshold(aR, ag, ak, g_max=C.G_MAX)
    mode = critical_mode(th)
    head = {"alpha_R": aR, "alpha_gamma": ag, "alpha_k": ak, "g_cr": th.g_cr,
            "m_cr": th.m_cr, "localisation": mode.localisation}
    return [{**head, "i": i, "r": float(r), "U": float(U), "V": float(V)}
            for i, (r, U, V) in enumerate(zip(mode.r, mode.U, mode.V))]


def data(quick=False, jobs=1, replot=False):
    points = [(aR, ag, 0.0) for aR in ALPHA_R for ag in ALPHA_GAMMA]
    if replot:
        rows = C.cached_rows(CSV, points)
    else:
        settings = {"kind": "critical-mode-profile", "g_max": C.G_MAX, "m_max": None}
        rows = C.run_cached(CSV, points, mode_rows, COLUMNS, KEYS, settings, jobs=jobs,
                            label="mode shapes", info={"script": "table_parametricplot.py"}
                            ).rows
    panels = {}
    for p in points:
        prof = sorted(C.select(rows, p), key=lambda r: r["i"])
        if prof:
            panels[p[:2]] = prof
    C.report_missing(CSV.name, len(points), len(panels))
    return panels


def draw_panel(ax, prof):
    """Deformed configuration x = (r + eps u_r) e_r + eps u_theta e_theta."""
    from organoid.base import BaseState
    from organoid.params import Params

    head = prof[0]
    m, g = int(head["m_cr"]), float(head["g_cr"])
    r = np.array([p["r"] for p in prof])
    U = np.array([p["U"] for p in prof])
    V = np.array([p["V"] for p in prof])
    eps = AMPLITUDE / np.max(np.abs(U))  # profiles are stored with max |U| = 1
    base = BaseState(Params(head["alpha_R"], head["alpha_gamma"], head["alpha_k"]), g)
    n_th = max(360, 12 * m)
    th = np.linspace(0.0, 2 * np.pi, n_th + 1)

    def deformed(rr, tt):
        Ur, Vr = np.interp(rr, r, U), np.interp(rr, r, V)
        rad = rr + eps * Ur * np.cos(m * tt)
        tan = eps * Vr * np.sin(m * tt)
        return (rad * np.cos(tt) - tan * np.sin(tt), rad * np.sin(tt) + tan * np.cos(tt))

    # colour map of |delta u| on a polar grid of the current base configuration
    # (denser in the cortex, where the interface modes live in a thin layer)
    rr = np.unique(np.concatenate([np.linspace(0, base.r_i, 40),
                                   np.linspace(base.r_i, base.r_o, 120)]))
    RR, TT = np.meshgrid(rr, th, indexing="ij")
    X, Y = deformed(RR, TT)
    mag = np.hypot(np.interp(RR, r, U) * np.cos(m * TT), np.interp(RR, r, V) * np.sin(m * TT))
    cell = 0.25 * (mag[:-1, :-1] + mag[1:, :-1] + mag[:-1, 1:] + mag[1:, 1:])
    ax.pcolormesh(X, Y, cell / cell.max(), cmap="viridis", vmin=0, vmax=1, shading="flat",
                  rasterized=True)
    # material circles (reference radii) and radii
    aR = head["alpha_R"]
    for R in [aR / 3, 2 * aR / 3, *np.linspace(aR, 1.0, 5)[1:-1]]:
        ax.plot(*deformed(np.full_like(th, float(base.r(R))), th), color="w", lw=0.3,
                alpha=0.8)
    rline = np.linspace(0, r[-1], 200)
    for t0 in np.linspace(0, 2 * np.pi, 16, endpoint=False):
        ax.plot(*deformed(rline, np.full_like(rline, t0)), color="w", lw=0.3, alpha=0.8)
    ax.plot(*deformed(np.full_like(th, base.r_i), th), color="k", lw=0.9)
    ax.plot(*deformed(np.full_like(th, base.r_o), th), color="k", lw=1.2)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(rf"$g_\mathrm{{cr}}={g:.3f}$, $m_\mathrm{{cr}}={m}$" + f"\n{head['localisation']}",
                 fontsize=8)


def plot(panels, quick=False):
    fig, axes = plt.subplots(len(ALPHA_R), len(ALPHA_GAMMA), figsize=(10, 5.6))
    for i, aR in enumerate(ALPHA_R):
        for j, ag in enumerate(ALPHA_GAMMA):
            ax = axes[i, j]
            if (aR, ag) in panels:
                draw_panel(ax, panels[(aR, ag)])
            else:
                ax.axis("off")
                ax.text(0.5, 0.5, "not computed", ha="center", transform=ax.transAxes)
            if i == 0:
                ax.annotate(rf"$\alpha_\gamma = {ag:g}$", (0.5, 1.28), xycoords="axes fraction",
                            ha="center", fontsize=10)
            if j == 0:
                ax.annotate(rf"$\alpha_R = {aR:g}$", (-0.12, 0.5), xycoords="axes fraction",
                            ha="right", va="center", rotation=90, fontsize=10)
    fig.subplots_adjust(wspace=0.05, hspace=0.35)
    return C.save(fig, C.stem(NAME, quick), dpi=150)  # dense colour maps: keep the PNG small


def main(argv=None) -> int:
    return C.script_main(__doc__, data, plot, argv)


if __name__ == "__main__":
    sys.exit(main())
