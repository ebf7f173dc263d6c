"""Figures of the post-buckling study beyond the paper (`make figures-beyond`), from the runs
of paper/run_beyond.py (paper/figures/beyond/):

  beyond_ampiezza   delta_r vs g on the wrinkle branch and on the branch where it loses
                    stability, stable solid, unstable dashed, events marked (the paper's
                    Fig. ampiezza extended past the fold);
  beyond_energy     energy of the competing branches at equal g, relative to the radial
                    branch (E_num - E_th);
  beyond_shapes     deformed cortex (and pressure) at the events of the paper's two cases;
  beyond_map        over the grid alpha_R x alpha_gamma: the Koiter type and how far (in g)
                    the wrinkle branch stays stable;
  beyond_adapt      the wrinkle branch near its loss of stability and fold on the default
                    mesh and on the meshes refined at its furrows (paper/run_adapt.py), and
                    the events against the cell size there: the mesh convergence.
"""
from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
FIG = HERE / "figures"
RUNS = FIG / "beyond"
MARK = {"fold": ("X", "k"), "stability_lost": ("o", "tab:red"),
        "bifurcation": ("s", "tab:purple"), "crease_threshold": ("D", "tab:green"),
        "biot_threshold": ("^", "tab:olive"), "contact": ("*", "tab:brown")}
COLORS = {0: "tab:blue", 1: "tab:orange"}


def load(case):
    d = RUNS / case
    rows = list(csv.DictReader(open(d / "observables.csv")))
    info = json.loads((d / "run.json").read_text())
    return rows, info


def col(rows, name, branch=None):
    sel = [r for r in rows if branch is None or r.get("branch", "0") == str(branch)]
    return np.array([float(r[name]) if r[name] not in ("", "nan") else np.nan for r in sel])


def plot_stability(ax, g, v, st, color, label, lw=1.6):
    """v against g, solid where stable (st == 1), dashed where not (segments split at
    stability changes)."""
    start = 0
    for k in range(1, len(g) + 1):
        if k == len(g) or st[k] != st[start]:
            seg = slice(start, min(k + 1, len(g)))
            ax.plot(g[seg], v[seg], "-" if st[start] == 1 else "--", color=color, lw=lw,
                    label=label if start == 0 else None)
            start = k


def plot_branch(ax, rows, branch, y, label):
    """One branch of a run (rows of observables.csv), stable solid, unstable dashed."""
    g = col(rows, "g", branch)
    if len(g):
        plot_stability(ax, g, y(rows, branch), col(rows, "stable", branch), COLORS[branch],
                       label)


def events_of(info):
    out = [(0, e) for e in info.get("events", [])]
    sec = info.get("secondary")
    out += [(1, e) for e in (sec.get("events", []) if isinstance(sec, dict) else [])]
    return out


def fig_ampiezza(cases, stem):
    fig, axes = plt.subplots(1, len(cases), figsize=(5.2 * len(cases), 4.0), squeeze=False)
    for ax, (case, title) in zip(axes[0], cases):
        try:
            rows, info = load(case)
        except OSError:
            ax.set_title(f"{title}: no data")
            continue
        plot_branch(ax, rows, 0, lambda r, b: col(r, "delta_r", b), "wrinkle branch")
        plot_branch(ax, rows, 1, lambda r, b: col(r, "delta_r", b),
                    "branch from the loss of stability")
        seen = set()
        for b, e in events_of(info):
            m, c = MARK.get(e["type"], ("o", "gray"))
            ax.plot(e["g"], e["delta_r"], m, color=c, ms=7, mfc="none" if b else c,
                    label=e["type"].replace("_", " ") if e["type"] not in seen else None)
            seen.add(e["type"])
        g_c = col(rows, "g", 0)[0]
        ax.axvline(g_c, color="0.6", lw=0.8, ls=":")
        ax.set_xlabel("g")
        ax.set_ylabel(r"$\Delta r$")
        ax.set_title(title)
        ax.legend(fontsize=7, loc="upper left")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    save(fig, stem)


def fig_energy(cases, stem):
    fig, axes = plt.subplots(1, len(cases), figsize=(5.2 * len(cases), 4.0), squeeze=False)
    for ax, (case, title) in zip(axes[0], cases):
        try:
            rows, info = load(case)
        except OSError:
            continue
        for b, label in ((0, "wrinkle branch"), (1, "branch from the loss of stability")):
            plot_branch(ax, rows, b, lambda r, br: col(r, "energy_num", br) -
                        col(r, "energy_th", br), label)
        ax.axhline(0.0, color="k", lw=0.8, label="radial branch")
        ax.set_xlabel("g")
        ax.set_ylabel(r"$E - E_{radial}$ (per half domain)")
        ax.set_title(title)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    save(fig, stem)


def fig_shapes(cases, stem):
    panels = []
    for case, title in cases:
        for f in sorted((RUNS / case).glob("event*_*.npz")):
            d = np.load(f)
            if str(d["type"]) in ("fold", "stability_lost", "bifurcation", "crease_threshold",
                                  "biot_threshold", "contact"):
                panels.append((title, str(d["type"]), float(d["g"]), d["cells"]))
    if not panels:
        return
    panels = panels[:8]
    n = len(panels)
    ncol = min(4, n)
    nrow = (n + ncol - 1) // ncol
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.2 * ncol, 3.0 * nrow), squeeze=False)
    from matplotlib.collections import PolyCollection
    for ax, (title, typ, g, cells) in zip(axes.ravel(), panels):
        polys = cells[:, :6].reshape(-1, 3, 2)
        pc = PolyCollection(polys, array=cells[:, 6], cmap="viridis", edgecolors="none")
        ax.add_collection(pc)
        ax.set_xlim(-1.6, 1.6)
        # a state of the full disk (after a descent carried there) is drawn whole
        ax.set_ylim(-1.6 if polys[:, :, 1].min() < -0.05 else -0.05, 1.6)
        ax.set_aspect("equal")
        ax.set_title(f"{title}\n{typ.replace('_', ' ')}, g = {g:.5f}", fontsize=8)
        ax.axis("off")
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    fig.tight_layout()
    save(fig, stem)


def fig_map(summary_path, stem):
    if not summary_path.exists():
        return
    rows = [r for r in csv.DictReader(open(summary_path)) if r["mesh"] == "coarse"
            and r["kind"] == "switch" and (r.get("material") or "neo-hookean") == "neo-hookean"]
    if not rows:
        return
    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    for r in rows:
        aR, ag = float(r["alpha_R"]), float(r["alpha_gamma"])
        rng = float(r["stable_range_rel"]) if r["stable_range_rel"] else np.nan
        marker = "o" if r["koiter"] == "supercritical" else ("v" if r["koiter"] == "subcritical"
                                                            else "s")
        sc = ax.scatter(ag, aR, c=[100 * rng if np.isfinite(rng) else 0.0], cmap="magma_r",
                        vmin=0, vmax=2.0, marker=marker, s=160, edgecolors="k")
        how, _ = loss_and_after(r)
        note = {"never": ", stable to the end"}.get(how, ", unstable at onset"
                                                    if how.startswith("from onset") else "")
        ax.annotate(f"m={r['m']}{note}", (ag, aR), textcoords="offset points", xytext=(8, 6),
                    fontsize=7)
    fig.colorbar(sc, ax=ax, label="stable range of the wrinkle branch, 100 (g_s/g_c - 1)")
    ax.set_xlabel(r"$\alpha_\gamma$")
    ax.set_ylabel(r"$\alpha_R$")
    ax.set_title("Koiter type (o super-, v subcritical), stable range (coarse mesh)",
                 fontsize=9)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    save(fig, stem)


def _f(v, fmt):
    try:
        return format(float(v), fmt)
    except (TypeError, ValueError):
        return "-"


def unstable_at_critical(r) -> str:
    """Unstable directions at the critical state itself (0 or 1 at a simple first
    bifurcation; more: other modes are already unstable there, a flag on the row)."""
    try:
        with open(RUNS / r["case"] / "observables.csv") as f:
            first = next(csv.DictReader(f))
    except (OSError, StopIteration):
        return "-"
    return first.get("negative_directions", "-")


def loss_and_after(r):
    """How the wrinkle branch loses stability (at its fold, or at a bifurcation to the mode
    m of the eigenvector) and what the computed branches do after: the first stable state
    beyond the loss at a larger delta_r (a snap target), or the largest delta_r reached
    without one."""
    if r.get("status") == "failed":
        return "-", "the run failed (see run.json): no finding"
    n0 = unstable_at_critical(r)
    if n0 not in ("-", "", "0"):
        return "-", (f"{n0} unstable directions at the first state: not a clean primary "
                     "bifurcation, no finding")
    if not r["g_stability_lost"]:
        try:
            rows = list(csv.DictReader(open(RUNS / r["case"] / "observables.csv")))
            top = max(float(x["delta_r"]) for x in rows)
        except (OSError, ValueError):
            return "never", "-"
        first = [x for x in rows if x.get("branch", "0") == "0"][1:]  # [0]: critical state
        bad = next((x for x in first if x["stable"] == "0"), None)
        if bad is not None:  # unstable already at the first state off the critical point
            return (f"from onset, m = {bad['m_lambda_min']}",
                    f"unstable from g = {float(bad['g']):.5f} (delta_r = "
                    f"{float(bad['delta_r']):.4f}); largest delta_r {top:.3f}")
        return "never", f"stable up to delta_r = {top:.3f} (end of run)"
    at_fold = bool(r["g_fold"]) and abs(float(r["g_fold"]) - float(r["g_stability_lost"])) < 2e-4
    how = "at the fold" if at_fold else f"bifurcation, m = {r['m_lost_to']}"
    try:
        rows = list(csv.DictReader(open(RUNS / r["case"] / "observables.csv")))
    except OSError:
        return how, "-"
    dr_lost = float(r["delta_r_stability_lost"] or 0.0)
    for branch in ("0", "1"):  # each branch on its own: stable after having been unstable
        seen_unstable = False
        for x in rows:
            if x.get("branch", "0") != branch:
                continue
            if x["stable"] == "0":
                seen_unstable = True
            elif seen_unstable and x["stable"] == "1" and float(x["delta_r"]) > dr_lost:
                return how, (f"stable again at g = {float(x['g']):.5f}, delta_r = "
                             f"{float(x['delta_r']):.3f} (branch {branch})")
    top = max(float(x["delta_r"]) for x in rows)
    return how, f"no stable state found (to delta_r = {top:.3f})"


def write_summary_md(summary_path, md_path):
    """The table of docs/results/beyond.md: one row per run of paper/run_beyond.py."""
    if not summary_path.exists():
        return
    rows = list(csv.DictReader(open(summary_path)))
    order = {"default": 0, "default-theta2x": 1, "fine": 2, "coarse": 3}
    rows.sort(key=lambda r: (r["kind"] != "switch", order.get(r["mesh"], 9),
                             float(r["alpha_R"]), float(r["alpha_gamma"])))
    head = ("| material | alpha_R | alpha_gamma | start | mesh | dofs | m | FE g_c | "
            "unstable at g_c | Koiter | "
            "A (delta_r = A sqrt(g-g_c)) | stable to g_s | (g_s/g_c - 1) | lost (how, to m) | "
            "delta_r at g_s | fold g | delta_r at fold | crease (0.647) at g | "
            "Biot (0.544) at g | after g_s |")
    lines = ["# Past the threshold: the wrinkle branch, its stability and what follows", "",
             "Generated by paper/run_beyond.py and paper/fig_beyond.py.  start: switch = "
             "branch switching at the FE critical point along the critical eigenvector (no "
             "imperfection); imperfect = the paper's imperfection 1e-5 (natural continuation "
             "up to delta_r = 2e-3, then arclength).  g_s: first loss of stability on the "
             "wrinkle branch (an eigenvalue of the Hessian on the incompressible subspace "
             "crosses zero; 'lost to m' is the wavenumber of its eigenvector).  Secondary "
             "branch: followed from the last stable state along that eigenvector.  "
             "'unstable at g_c': unstable directions at the critical state itself (0 or 1 at "
             "a simple first bifurcation; more flags a row whose radial state has other "
             "modes unstable already: not a clean primary bifurcation).", "",
             head, "|" + "---|" * head.count("|")[:-1] if False else
             "|" + "|".join(["---"] * (head.count("|") - 1)) + "|"]
    for r in rows:
        how, after = loss_and_after(r)
        if r.get("status") == "failed":  # nothing of a failed run is a finding
            r = {**r, **{k: "" for k in ("m", "g_c", "koiter", "amplitude_coefficient",
                                         "g_stability_lost", "stable_range_rel",
                                         "delta_r_stability_lost", "g_fold", "delta_r_fold",
                                         "g_crease", "g_biot")}}
            r["m"] = "-"
        lines.append(
            f"| {r.get('material') or 'neo-hookean'} "
            f"| {r['alpha_R']} | {r['alpha_gamma']} | {r['kind']} | {r['mesh']} | {r['dofs']} "
            f"| {r['m']} | {_f(r['g_c'], '.6f')} | {unstable_at_critical(r)} | "
            f"{r['koiter'] or '-'} | "
            f"{_f(r['amplitude_coefficient'], '.4f')} | {_f(r['g_stability_lost'], '.6f')} | "
            f"{_f(100 * float(r['stable_range_rel']), '.3f') + ' %' if r['stable_range_rel'] else '-'}"
            f" | {how} | {_f(r['delta_r_stability_lost'], '.4f')} | "
            f"{_f(r['g_fold'], '.6f')} | {_f(r['delta_r_fold'], '.4f')} | "
            f"{_f(r['g_crease'], '.5f')} | {_f(r['g_biot'], '.5f')} | {after} |")
    lines += ["", "![beyond_ampiezza](paper/figures/beyond_ampiezza.png)",
              "![beyond_energy](paper/figures/beyond_energy.png)",
              "![beyond_shapes](paper/figures/beyond_shapes.png)",
              "![beyond_map](paper/figures/beyond_map.png)"]
    md_path.write_text("\n".join(lines) + "\n")


LEVEL_STYLE = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")


def fig_adapt(cases, stem):
    """Per case: delta_r vs g of every level near the fold (stable solid, unstable dashed,
    the loss of stability and the fold marked), and g_s, g_fold against h_min."""
    fig, axes = plt.subplots(2, len(cases), figsize=(5.2 * len(cases), 7.6), squeeze=False)
    for j, (case, title) in enumerate(cases):
        top, bottom = axes[0][j], axes[1][j]
        try:
            rows = list(csv.DictReader(open(RUNS / case / "adapt.csv")))
            info = json.loads((RUNS / case / "adapt.json").read_text())
        except OSError:
            top.set_title(f"{title}: no data")
            continue
        levels = info["levels"]
        # the branch from a little below its first event (all of it if it has none)
        marks = [lv.get("g_stability_lost") or lv.get("g_fold") for lv in levels]
        marks = [g for g in marks if g is not None]
        g_lo = min(marks) - 0.004 if marks else -np.inf
        for lv in levels:
            k = lv["level"]
            sel = [r for r in rows if r["level"] == str(k) and float(r["g"]) >= g_lo]
            c = LEVEL_STYLE[k % len(LEVEL_STYLE)]
            plot_stability(top, col(sel, "g", 0), col(sel, "delta_r", 0),
                           col(sel, "stable", 0), c, f"level {k} ({lv['dofs']} dofs)", lw=1.4)
            for kind, key in (("stability_lost", "g_stability_lost"), ("fold", "g_fold")):
                if lv.get(key) is not None:
                    m, _ = MARK[kind]
                    dr_key = "delta_r_stability_lost" if kind == "stability_lost" \
                        else "delta_r_fold"
                    top.plot(lv[key], lv[dr_key], m, color=c, ms=7)
        top.set_xlabel("g")
        top.set_ylabel(r"$\Delta r$")
        top.set_title(f"{title}: refined at the furrows")
        top.legend(fontsize=7, loc="upper left")
        top.grid(alpha=0.3)
        h = np.array([lv["h_min"] for lv in levels])
        for key, kind, label in (("g_stability_lost", "stability_lost", "loss of stability"),
                                 ("g_fold", "fold", "fold")):
            v = np.array([np.nan if lv.get(key) is None else lv[key] for lv in levels])
            m, c = MARK[kind]
            bottom.plot(h, v, "-" + m, color=c, label=label)
        bottom.set_xscale("log")
        bottom.invert_xaxis()
        bottom.set_xlabel(r"smallest cell diameter $h$ at the furrows, in $(R, \Theta)$")
        bottom.set_ylabel("g")
        bottom.legend(fontsize=8)
        bottom.grid(alpha=0.3, which="both")
    fig.tight_layout()
    save(fig, stem)


def save(fig, stem):
    for ext in ("png", "pdf"):
        fig.savefig(FIG / f"{stem}.{ext}", dpi=150, metadata={"CreationDate": None}
                    if ext == "pdf" else None)
    plt.close(fig)


def main() -> int:
    # at (0.9, 0.5) the snap run, whose states carry the full disk's stability (the switch
    # run's only the symmetric sector's; findings.py reads the same run)
    paper = [("switch_aR0.9_ag0_default", r"$\alpha_R$ = 0.9, $\alpha_\gamma$ = 0"),
             ("snap_aR0.9_ag0.5_default", r"$\alpha_R$ = 0.9, $\alpha_\gamma$ = 0.5")]
    fig_ampiezza(paper, "beyond_ampiezza")
    fig_energy(paper, "beyond_energy")
    fig_shapes(paper, "beyond_shapes")
    fig_map(FIG / "beyond_summary.csv", "beyond_map")
    fig_adapt([("adapt_aR0.9_ag0_default", r"$\alpha_R$ = 0.9, $\alpha_\gamma$ = 0"),
               ("adapt_aR0.9_ag0.5_default", r"$\alpha_R$ = 0.9, $\alpha_\gamma$ = 0.5")],
              "beyond_adapt")
    write_summary_md(FIG / "beyond_summary.csv", FIG / "beyond_summary.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
