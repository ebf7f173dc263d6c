"""The demo driver: thresholds of the wild-type and LIS1 presets (Section 4.4) and their
g_m curves, written as data (CSV/JSON) and one figure (`organoid demo`).  Every file is
written to a temporary name and renamed (a full disk leaves the earlier file or none)."""
from __future__ import annotations

import csv
import io
import json
import os

from . import __version__
from .params import PRESETS
from .paths import atomic_write, write_text_atomic
from .stroh import critical_mode, critical_threshold


def preset_thresholds(out: str) -> list:
    """Compute, print and write the presets' thresholds into the directory `out`; returns
    the rows (one dict per preset)."""
    os.makedirs(out, exist_ok=True)
    rows, curves = [], {}
    for name, phys in PRESETS.items():
        prm = phys.dimensionless()
        th = critical_threshold(prm.alpha_R, prm.alpha_gamma, prm.alpha_k)
        rows.append({"preset": name, "mu_Pa": phys.mu, "gamma_N_per_m": phys.gamma,
                     "R_o_m": phys.R_o, "R_i_m": phys.R_i, **prm.as_dict(),
                     "g_cr": th.g_cr, "m_cr": th.m_cr,
                     "localisation": critical_mode(th).localisation})
        curves[name] = th
    print(f"{'preset':10s} {'mu [Pa]':>8s} {'alpha_R':>8s} {'alpha_gamma':>12s} "
          f"{'g_cr':>10s} {'m_cr':>5s}  critical mode")
    for r in rows:
        print(f"{r['preset']:10s} {r['mu_Pa']:8.0f} {r['alpha_R']:8.3f} {r['alpha_gamma']:12.4f} "
              f"{r['g_cr']:10.6f} {r['m_cr']:5d}  {r['localisation']}")
    csv_path = os.path.join(out, "thresholds.csv")
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    write_text_atomic(csv_path, buf.getvalue())
    write_text_atomic(os.path.join(out, "thresholds.json"),
                      json.dumps({"version": __version__, "presets": rows,
                                  "g_m": {k: th.as_dict()["g_m"] for k, th in curves.items()}},
                                 indent=1))
    fig_path = os.path.join(out, "thresholds.png")
    _plot(curves, fig_path)
    print(f"data:   {csv_path}")
    print(f"figure: {fig_path}")
    return rows


def _plot(curves, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    try:
        for name, th in curves.items():
            ms = sorted(th.g_m)
            ax.plot(ms, [th.g_m[m] for m in ms], "o-", ms=3,
                    label=f"{name}: $\\alpha_\\gamma$={th.alpha_gamma:.3f}")
            ax.plot([th.m_cr], [th.g_cr], "s", color="tab:orange", ms=8)
        ax.set_xlabel("wavenumber m")
        ax.set_ylabel("$g_m$ (onset of mode m)")
        ax.set_title(f"Stroh thresholds, $\\alpha_R$ = {th.alpha_R:g} (squares: $g_{{cr}}$)")
        ax.legend()
        ax.grid(alpha=0.3)
        fig.tight_layout()
        with atomic_write(path) as tmp:  # a figure cut short is removed, not left
            fig.savefig(tmp, dpi=120)
    finally:
        plt.close(fig)
