"""Shared helpers of the paper scripts (paper/fig_*.py, paper/table_*.py).

Every script computes its data with the package into a CSV under paper/figures/ (a cache:
only missing parameter points are computed, each row is appended as soon as it is known;
see organoid.sweep.run_cached), then plots from that CSV to PNG + PDF.  Common flags:
--replot (plot from the CSV only), --quick (coarse grids, figures named *_quick), --jobs.
"""
from __future__ import annotations

import argparse
import csv
import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from organoid.sweep import (DEFAULT_TOL, parse_rows, read_table, run_cached,  # noqa: E402
                            sweep_points)

FIG_DIR = HERE / "figures"
G_MAX = 4.0
COLORS = {"surface": "tab:blue", "interface": "tab:red"}

# alpha_gamma^tr (Fig. agcr_vs_ar): bisection bracket and tolerance.  1e-3 resolves the two
# decimals the paper quotes at ~15 thresholds per alpha_R.
TR_LO, TR_HI, TR_TOL = 0.0, 3.0, 1e-3
TR_COLUMNS = ("alpha_R", "alpha_k", "alpha_gamma_tr", "g_cr_below", "m_cr_below",
              "g_cr_above", "m_cr_above", "status", "message")
TR_KEYS = ("alpha_R", "alpha_k")
TR_CSV = FIG_DIR / "agcr_vs_ar.csv"


# ---- command line -------------------------------------------------------------------------
def parser(description: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--replot", action="store_true", help="only plot from the cached CSV")
    p.add_argument("--quick", action="store_true", help="coarse grids (figures *_quick)")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="worker processes")
    return p


def grid(start: float, stop: float, step: float) -> list[float]:
    """start, start+step, ..., stop as k*step rounded to 12 digits, so that a coarse grid
    is an exact subset of a finer one and shares its cached points."""
    n = int(round((stop - start) / step))
    return [round(start + k * step, 12) for k in range(n + 1)]


def stem(name: str, quick: bool) -> str:
    return f"{name}_quick" if quick else name


def report_missing(name: str, wanted: int, got: int) -> None:
    if got < wanted:
        print(f"{name}: {wanted - got} of {wanted} points are not in the cache "
              f"(run without --replot to compute them)", file=sys.stderr)


# ---- cached data ----------------------------------------------------------------------------
def select(rows, point, keys=("alpha_R", "alpha_gamma", "alpha_k"), tol=DEFAULT_TOL):
    """Rows whose keys match point (same tolerance as the cache)."""
    p = np.asarray(point, float)
    out = []
    for r in rows:
        try:
            k = np.array([float(r[c]) for c in keys])
        except (TypeError, ValueError):
            continue
        if np.all(np.abs(k - p) <= tol * np.maximum(1.0, np.abs(p))):
            out.append(r)
    return out


def cached_rows(csv_path, points, keys=("alpha_R", "alpha_gamma", "alpha_k")) -> list[dict]:
    """The cached rows of `points` (for --replot), in the order of the points."""
    _, _, raw = read_table(csv_path)
    rows = parse_rows(raw)
    out = []
    for p in points:
        out.extend(select(rows, p, keys))
    return out


def threshold_rows(csv_path, points, over, jobs=1, replot=False, sources=()) -> list[dict]:
    """Threshold rows (organoid.sweep columns) of (alpha_R, alpha_gamma, alpha_k) points,
    computed if missing unless replot."""
    if replot:
        rows = cached_rows(csv_path, points)
    else:
        rows = sweep_points(points, over, csv_path, jobs=jobs, g_max=G_MAX,
                            info={"script": Path(sys.argv[0]).name}, sources=sources).rows
    report_missing(Path(csv_path).name, len(points), len(rows))
    return rows


def transition_row(point) -> dict:
    """alpha_gamma^tr at (alpha_R, alpha_k) and g_cr, m_cr just below/above it.
    Module level so that worker processes can run it."""
    from organoid.stroh import NoRootError, critical_threshold, transition_alpha_gamma

    aR, ak = point
    row = {"alpha_R": aR, "alpha_k": ak}
    try:
        tr = transition_alpha_gamma(aR, ak, lo=TR_LO, hi=TR_HI, tol=TR_TOL, g_max=G_MAX)
        # the bisection leaves the transition inside [tr - tol/2, tr + tol/2]
        below = critical_threshold(aR, max(0.0, tr - TR_TOL), ak, g_max=G_MAX)
        above = critical_threshold(aR, tr + TR_TOL, ak, g_max=G_MAX)
    except NoRootError as e:
        return {**row, "status": "no_root", "message": str(e)}
    return {**row, "alpha_gamma_tr": tr, "g_cr_below": below.g_cr, "m_cr_below": below.m_cr,
            "g_cr_above": above.g_cr, "m_cr_above": above.m_cr, "status": "ok", "message": ""}


def transition_rows(alpha_Rs, alpha_k=0.0, jobs=1, replot=False) -> list[dict]:
    """Cached alpha_gamma^tr rows (agcr_vs_ar.csv) for the given alpha_R."""
    points = [(float(a), float(alpha_k)) for a in alpha_Rs]
    if replot:
        rows = cached_rows(TR_CSV, points, TR_KEYS)
    else:
        settings = {"kind": "alpha_gamma_tr", "lo": TR_LO, "hi": TR_HI, "tol": TR_TOL,
                    "g_max": G_MAX, "criterion": "ModeShape.localisation"}
        rows = run_cached(TR_CSV, points, transition_row, TR_COLUMNS, TR_KEYS, settings,
                          jobs=jobs, label="alpha_gamma^tr",
                          info={"script": Path(sys.argv[0]).name}).rows
    report_missing(TR_CSV.name, len(points), len(rows))
    return rows


def transition_of(alpha_R, alpha_k=0.0, jobs=1, replot=False):
    """alpha_gamma^tr (or None if unavailable)."""
    rows = [r for r in transition_rows([alpha_R], alpha_k, jobs=jobs, replot=replot)
            if r.get("status") == "ok"]
    return rows[0]["alpha_gamma_tr"] if rows else None


# ---- plotting -----------------------------------------------------------------------------
def stacked_axes(fig, spec):
    """Two stacked axes (g_cr over m_cr) sharing x, in a SubplotSpec."""
    sub = spec.subgridspec(2, 1, hspace=0.08, height_ratios=(1.2, 1))
    ax_g = fig.add_subplot(sub[0])
    ax_m = fig.add_subplot(sub[1], sharex=ax_g)
    ax_g.tick_params(labelbottom=False)
    ax_g.set_ylabel(r"$g_\mathrm{cr}$")
    ax_m.set_ylabel(r"$m_\mathrm{cr}$")
    return ax_g, ax_m


def plot_curve(ax_g, ax_m, rows, x_key, label=None, color="k", marker_by_loc=True,
               linestyle="-", open_markers=False):
    """g_cr and m_cr of ok rows vs x_key; markers coloured by the critical mode's
    localisation (surface / interface).  Failed rows are marked at the bottom with 'x'."""
    ok = sorted((r for r in rows if r.get("status") == "ok"), key=lambda r: r[x_key])
    bad = [r for r in rows if r.get("status") != "ok"]
    if ok:
        x = np.array([r[x_key] for r in ok])
        g = np.array([r["g_cr"] for r in ok])
        m = np.array([r["m_cr"] for r in ok])
        ax_g.plot(x, g, linestyle, color=color, lw=1.2, label=label)
        ax_m.plot(x, m, linestyle, color=color, lw=0.8, drawstyle="steps-mid")
        if marker_by_loc:
            for loc, c in COLORS.items():
                sel = np.array([r["localisation"] == loc for r in ok])
                if sel.any():
                    kw = dict(ms=3.5, mfc="none", mew=0.7) if open_markers else dict(ms=2.5)
                    ax_g.plot(x[sel], g[sel], "o", color=c, **kw)
                    ax_m.plot(x[sel], m[sel], "o", color=c, **kw)
    for r in bad:
        ax_m.plot([r[x_key]], [0], "x", color="k", ms=5, clip_on=False)


def localisation_legend(ax, extra=()):
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], ls="", marker="o", ms=4, color=c, label=f"{loc} mode")
               for loc, c in COLORS.items()]
    ax.legend(handles=list(extra) + handles, fontsize=7, loc="best", frameon=False)


def mark_transition(axes, ag_tr, label=True):
    if ag_tr is None:
        return
    for ax in axes:
        ax.axvline(ag_tr, color="0.5", ls="--", lw=0.8)
    if label:
        axes[0].annotate(rf"$\alpha_\gamma^\mathrm{{tr}}={ag_tr:.3f}$", (ag_tr, 0.04),
                         xycoords=("data", "axes fraction"), xytext=(3, 0),
                         textcoords="offset points", fontsize=7, color="0.3")


def save(fig, name: str, dpi: int = 200) -> list[Path]:
    """PNG and PDF under paper/figures/ (dpi also sets the rasterized parts of the PDF)."""
    FIG_DIR.mkdir(parents=True, exist_ok=True)
    out = []
    for ext in ("png", "pdf"):
        path = FIG_DIR / f"{name}.{ext}"
        # no CreationDate in PDFs: a replot with the same data gives the same file
        fig.savefig(path, dpi=dpi, bbox_inches="tight",
                    metadata={"CreationDate": None} if ext == "pdf" else None)
        out.append(path)
    plt.close(fig)
    print("wrote " + ", ".join(str(p.relative_to(ROOT)) for p in out))
    return out


def script_main(doc: str, data, plot, argv=None) -> int:
    """The main() of a linear-stability figure script: parse --quick/--jobs/--replot, compute
    (or load) the data, plot."""
    args = parser(doc.splitlines()[0]).parse_args(argv)
    plot(data(args.quick, args.jobs, args.replot), args.quick)
    return 0


def load_keyed_rows(csv_path, key) -> dict:
    """The rows of a cached CSV table keyed by key(row) ({} if there is none yet)."""
    if not os.path.exists(csv_path):
        return {}
    with open(csv_path) as fh:
        return {key(r): r for r in csv.DictReader(fh)}


def save_keyed_rows(csv_path, rows: dict, columns) -> None:
    """Write the rows atomically (temporary file + rename): a crash keeps the old table."""
    os.makedirs(os.path.dirname(csv_path), exist_ok=True)
    tmp = str(csv_path) + ".tmp"
    with open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=columns)
        w.writeheader()
        for r in rows.values():
            w.writerow({k: r.get(k, "") for k in columns})
    os.replace(tmp, csv_path)


def read_csv_rows(csv_path) -> list[dict]:
    """The rows of a CSV table ([] if there is none yet)."""
    if not os.path.exists(csv_path):
        return []
    with open(csv_path) as fh:
        return list(csv.DictReader(fh))


def append_csv_rows(csv_path, columns, points, compute, show) -> None:
    """Append the rows compute(*point) (a list) of every point to the CSV table csv_path
    (its header first when the file is new), show(row) each, the file flushed after every
    point: a run stopped midway keeps what it computed."""
    path = Path(csv_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fresh = not path.exists()
    with path.open("a", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=columns)
        if fresh:
            w.writeheader()
        for point in points:
            for row in compute(*point):
                w.writerow(row)
                show(row)
            fh.flush()
