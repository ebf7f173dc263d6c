"""The post-buckling runs of Section 5.2 shared by paper/run_postbuckling.py and the four
fig_*.py scripts of those runs (deformazione, ampiezza, energia, thick_cortex): the
parameters, the cached data (compute, load, ensure), the summary, and the plotting helpers.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

HERE = Path(__file__).resolve().parent
FIG = HERE / "figures"

ALPHA_R = 0.9
# The g of the paper's Fig. deformazione (caption), per alpha_gamma
FIGURE_G = {0.0: 1.7556, 0.5: 2.1646}
# how far past the Stroh threshold to continue (the paper's runs stop slightly past it)
G_MAX = {0.0: 1.85, 0.5: 2.25}
ONSET_FACTOR = 100.0  # FE onset: delta_r exceeds 100 x its g = 1 value (imperfection only)


def resolution(quick: bool) -> str:
    return "coarse" if quick else "default"


def run_dir(ag, quick):
    return FIG / f"postbuckling_{resolution(quick)}_ag{ag:g}"


def cells_path(ag, quick):
    return FIG / f"deformazione_{resolution(quick)}_ag{ag:g}.csv"


def compute(ag: float, quick: bool):
    """One continuation; writes the run directory and the deformed cells of the figure g
    (or of the last converged state if Newton stops before it)."""
    import numpy as np

    from organoid.drivers.config import (ContinuationConfig, MeshConfig, OutputConfig,
                                         PostbuckleConfig, StudyConfig)
    from organoid.drivers.postbuckle import postbuckle
    from organoid.fem.output import deformed_cells
    from organoid.params import Params
    g_fig = FIGURE_G[ag]
    # the paper's method (natural continuation in g), with the stability of every state
    cfg = PostbuckleConfig(params=Params(ALPHA_R, ag), g_max=G_MAX[ag],
                           mesh=MeshConfig(resolution=resolution(quick)),
                           continuation=ContinuationConfig(method="natural", landings=(g_fig,)),
                           study=StudyConfig(stability=True),
                           output=OutputConfig(out=run_dir(ag, quick), xdmf_every=0))
    kept = {}

    def on_state(g, run):
        if g == g_fig:
            kept["g"], kept["cells"] = g, deformed_cells(run.om, run.w, run.imperfection.dX)

    run = postbuckle(cfg, on_state=on_state)
    if "cells" not in kept:
        kept["g"] = run.observables[-1].g
        kept["cells"] = deformed_cells(run.om, run.w, run.imperfection.dX)
    if run.om.mesh.comm.rank == 0:
        header = f"g={kept['g']!r},paper_g={g_fig!r}\nx1,y1,x2,y2,x3,y3,pressure"
        np.savetxt(cells_path(ag, quick), kept["cells"], delimiter=",", header=header,
                   comments="# ")
    return run


def load(ag: float, quick: bool):
    """(observables columns, run.json, (g, cells)) from the cache."""
    import numpy as np

    from organoid.fem.output import read_csv
    d = run_dir(ag, quick)
    data = read_csv(d / "observables.csv")
    info = json.loads((d / "run.json").read_text())
    path = cells_path(ag, quick)
    with open(path) as f:
        first = f.readline().lstrip("# ").strip()
    meta = dict(kv.split("=") for kv in first.split(","))
    cells = np.loadtxt(path, delimiter=",", comments="#")
    return data, info, (float(meta["g"]), float(meta["paper_g"]), cells)


def ensure(quick: bool, replot: bool = False, recompute: bool = False, ags=(0.0, 0.5)):
    """The cached data of both runs, computing what is missing (never with --replot)."""
    out = {}
    for ag in ags:
        have = (run_dir(ag, quick) / "run.json").is_file() and cells_path(ag, quick).is_file()
        if have:
            info = json.loads((run_dir(ag, quick) / "run.json").read_text())
            have = info.get("status") in ("completed", "failed")
        if recompute or not have:
            if replot:
                raise SystemExit(f"no cached data for alpha_gamma = {ag:g} "
                                 f"({run_dir(ag, quick)}); run without --replot")
            compute(ag, quick)
        out[ag] = load(ag, quick)
    return out


def summary(data, quick: bool) -> dict:
    """FE onset vs Stroh g_cr, where Newton stopped, wavenumber and thicknesses."""
    import numpy as np

    from organoid.fem.observables import dominant_wavenumber, fe_onset  # noqa: F401
    rows = {}
    for ag, (obs, info, (g_cells, g_paper, _)) in data.items():
        onset = fe_onset(obs["g"], obs["delta_r"], ONSET_FACTOR)
        k = len(obs["g"]) - 1
        g_cr = info["stroh"]["g_cr"]
        rows[f"{ag:g}"] = {
            "alpha_R": ALPHA_R, "alpha_gamma": ag, "element": info["element"],
            "mesh": info["mesh"], "dofs": info["dofs"],
            "stroh_g_cr": g_cr, "stroh_m_cr": info["stroh"]["m_cr"],
            "fe_onset": onset, "onset_definition":
                f"first g with delta_r >= {ONSET_FACTOR:g} x delta_r(g=1) (log-interpolated)",
            "onset_relative_to_stroh": None if onset is None else onset / g_cr - 1,
            "status": info["status"], "g_reached": info["g_reached"],
            "past_threshold": info["g_reached"] > g_cr,
            "failed_g": info.get("failed_g"), "failure_reason": info.get("failure_reason"),
            "m_dominant_last": int(obs["m_dominant"][k]),
            "delta_r_last": float(obs["delta_r"][k]),
            "thickness_ridge_last": float(obs["thickness_ridge"][k]),
            "thickness_furrow_last": float(obs["thickness_furrow"][k]),
            "thicker_at_last": ("ridge" if obs["thickness_ridge"][k] > obs["thickness_furrow"][k]
                                else "furrow"),
            "E_num_over_E_th_last": float(obs["energy_num"][k] / obs["energy_th"][k]),
            # every state's stability (Hessian inertia on the incompressible subspace)
            "last_state_stable": (None if "stable" not in obs or not np.isfinite(obs["stable"][k])
                                  else bool(obs["stable"][k] == 1)),
            "g_first_unstable": next((float(g) for g, s in zip(obs["g"], obs.get("stable", []))
                                      if s == 0), None),
            # d(delta_r)/dg over the last steps: it blows up when Newton stops at a fold
            # (limit point) of the branch, where natural continuation in g cannot go on
            "ddelta_r_dg_last_steps": [
                float((obs["delta_r"][i] - obs["delta_r"][i - 1]) / (obs["g"][i] - obs["g"][i - 1]))
                for i in range(max(1, k - 3), k + 1)],
            "figure_g": g_cells, "paper_figure_g": g_paper,
            "wall_time_s": info.get("wall_time"), "mpi_ranks": info["mpi_ranks"],
        }
    return {"resolution": resolution(quick), "runs": rows}


def suffix(quick: bool) -> str:
    return "_quick" if quick else ""


def save(fig, name: str, quick: bool):
    """PNG + PDF under paper/figures/."""
    for ext in ("png", "pdf"):
        fig.savefig(FIG / f"{name}{suffix(quick)}.{ext}", dpi=150, bbox_inches="tight",
                    metadata={"CreationDate": None} if ext == "pdf" else None)


def write_table(name: str, quick: bool, header, rows):
    import csv
    with open(FIG / f"{name}{suffix(quick)}.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


def figure_main(plot, argv=None, ags=(0.0, 0.5)):
    """Command line of a single figure script: --quick, --replot, --recompute."""
    p = argparse.ArgumentParser()
    p.add_argument("--quick", action="store_true", help="coarse mesh")
    p.add_argument("--replot", action="store_true", help="only redraw from cached data")
    p.add_argument("--recompute", action="store_true", help="ignore cached data")
    args = p.parse_args(argv)
    FIG.mkdir(parents=True, exist_ok=True)
    data = ensure(args.quick, args.replot, args.recompute, ags)
    from mpi4py import MPI
    if MPI.COMM_WORLD.rank == 0:
        plot(data, args.quick)
    return 0


def panels(data, figsize=(10, 4)):
    """(plt, fig, [(ax, letter, alpha_gamma, observables, info), ...]): one panel per run."""
    plt = mpl()
    fig, axes = plt.subplots(1, len(data), figsize=figsize)
    items = [(ax, letter, ag, obs, info) for ax, letter, (ag, (obs, info, _))
             in zip(axes, "abcdefgh", sorted(data.items()))]
    return plt, fig, items


def panel_title(letter, ag):
    return rf"({letter}) $\alpha_\gamma = {ag:g}$"


def mpl():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt
