"""The morphology map: the state the organoid snaps to over (alpha_R, alpha_gamma), coarse
mesh (the grid of paper/run_beyond.py and the presets wild type and LIS1), read from
paper/figures/findings.json only.

    python paper/fig_morphology_map.py            # morphology_map.{png,pdf,csv}
    python paper/fig_morphology_map.py --findings F --out DIR

One cell per case, in a table-like layout (columns: alpha_gamma in increasing order, the
presets at their own alpha_gamma; rows: alpha_R), so that no two labels can overlap (the
figure is checked for it before it is saved).  A case with a landed, stable state after
the snap shows a glyph: a circle with one narrow furrow of depth delta_r per sulcus (a
schematic, not the computed boundary), filled with the colour of the cortical thickness
ratio sulcus/gyrus, outlined in red when the free boundary is in self-contact, and the
numbers under it; the last of them, where the case has a landing study (REFINED_STUDY),
delta_r of the same state on the study's finest level (`refined_of`).  A case without one shows why
(findings.json's after_snap_reason, or the status of its run); where the coarse mesh does
not resolve the critical mode, its grey cell holds the default mesh's landed state, the
glyph outlined dashed (`other_landed`).

`table(data)` is the data behind the figure (also morphology_map.csv), `markdown(data)` the
docs block `morphology_map` (paper/update_readme.py writes it into docs/results/answer.md);
tests/test_morphology_map.py checks both against findings.json.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import re
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
FIG = HERE / "figures"
FINDINGS = FIG / "findings.json"
STEM = "morphology_map"

# the state of a cell: (key, legend text, marker of a cell without a landed state)
STATES = [
    ("landed", "landed on a stable state", None),
    ("slid", "the snap only slid the pattern around the circle: the mesh's, not a new state",
     "D"),
    ("not_landed", "the descent after the snap did not end on a stable state", "v"),
    ("no_snap", "no snap computed", "o"),
    ("nothing_to_snap", "stable to the end of its branch: nothing to snap from", "P"),
    ("half_disk_only", "half-disk-only run: no full-disk stability to snap from", "s"),
    ("unstable_at_start", "first computed state already unstable: no finding", "^"),
    ("mesh_unresolved", "the coarse mesh does not resolve the critical mode: no finding",
     "*"),
    ("run_failed", "the run failed: no finding", "X"),
    ("missing", "not run", "."),
]
SHORT = {"slid": "pattern slid\n(the mesh's)", "not_landed": "descent did\nnot land",
         "no_snap": "no snap\ncomputed",
         "nothing_to_snap": "nothing to\nsnap from", "half_disk_only": "half-disk\nonly",
         "unstable_at_start": "first state\nunstable", "run_failed": "run failed",
         "mesh_unresolved": "mode not\nresolved",
         "missing": "not run"}
COLUMNS = ["alpha_R", "alpha_gamma", "case", "preset", "mesh", "state", "reason", "domain",
           "g_loss", "g_snap", "m_dominant", "sulci", "delta_r", "thickness_furrow",
           "thickness_ridge", "thickness_ratio", "contact_pairs", "min_distance",
           "negative_directions", "hysteresis_width", "on_primary", "run", "default_mesh",
           "refined_levels", "refined_delta_r", "refined_sulci", "refined_thickness_ratio",
           "refined_contact_pairs", "refined_run"]
# the landing study a cell's refined line is read from (findings.json landing_convergence):
# the whole cortex refined, each mesh's own barrier, the raw Hessian's verdict, and the
# barrier on the points of the case's own landed state (its after_snap samples)
REFINED_STUDY = {"refined": "cortex", "barrier": "mesh", "corners": "raw"}


def map_cases(data: dict) -> list[dict]:
    """The cases of the map: the coarse grid and the presets (neo-Hookean)."""
    return [c for c in data["cases"] if ("grid" in c["sets"] or "presets" in c["sets"])
            and c["mesh"] == "coarse" and c["material"] == "neo-hookean"]


def state_of(c: dict) -> tuple[str, str]:
    """(state key, reason) of a case: 'landed' with an empty reason, else why not."""
    a = c.get("after_snap")
    if a:
        move = a.get("move") or {}
        if a.get("stable") and a.get("stability") == "stable" and move.get("slide"):
            return "slid", (f"the descent after the snap only slid the pattern by "
                            f"{move['shift_cells']:.2f} of a cell, the energy lowered by "
                            f"{move['energy_drop_relative']:.1e} of itself")
        if a.get("stable") and a.get("stability") == "stable":
            return "landed", ""
        return "not_landed", (f"the descent after the snap ended on a state that is "
                              f"{a.get('stability')} (descent {a.get('status')})")
    reason = c.get("after_snap_reason") or c.get("status_text") or ""
    st = c["status"]
    if st in ("run_failed", "unstable_at_start", "missing", "half_disk_only",
              "mesh_unresolved"):
        return st, reason
    if reason.startswith("the descent after the snap"):
        return "not_landed", reason
    if "nothing to snap from" in reason:
        return "nothing_to_snap", reason
    if st == "ok":
        return "no_snap", reason
    return "run_failed", reason  # running, no states: no finding either


def _finer_cases(data: dict, c: dict) -> list[dict]:
    """The cases on a mesh other than the coarse one at the coarse case c's point (same
    material, preset, alpha_R and alpha_gamma)."""
    return [o for o in data["cases"]
            if o["mesh"] != "coarse" and o["material"] == c["material"]
            and o["alpha_R"] == c["alpha_R"] and o["alpha_gamma"] == c["alpha_gamma"]
            and o.get("preset") == c.get("preset")]


def _other_mesh(data: dict, c: dict) -> str:
    """What the default-mesh case at the same point has ('' if none)."""
    out = []
    for o in _finer_cases(data, c):
        st, _ = state_of(o)
        a = o.get("after_snap") or {}
        tail = (f"; landed: m = {a.get('m_dominant')}, {a.get('sulci')} sulci, delta_r "
                f"{a['delta_r']:.4f}" if st == "landed" else
                "" if st in ("half_disk_only", "run_failed", "unstable_at_start",
                             "missing") else "; " + SHORT[st].replace("\n", " "))
        out.append(f"{o['mesh']}: {o['status_text']}{tail}")
    return "; ".join(out)


def other_landed(data: dict, c: dict) -> dict | None:
    """Where the coarse mesh does not resolve the critical mode: the landed state of the
    finer-mesh case at the same point (its after_snap and its mesh), which the map draws in
    the coarse case's cell; None elsewhere, or where that case has no landed state."""
    if c["status"] != "mesh_unresolved":
        return None
    for o in _finer_cases(data, c):
        if state_of(o)[0] == "landed":
            return {**o["after_snap"], "mesh": o["mesh"]}
    return None


def thickness_ratio(furrow, ridge):
    """Cortical thickness at the sulci over that at the gyri (None where either is not
    known)."""
    return furrow / ridge if furrow is not None and ridge else None


def refined_of(data: dict, c: dict) -> dict | None:
    """The case's landed state on the finest level of its landing study (REFINED_STUDY at
    the case's point and mesh), if every level of that study landed on a stable state and
    its level 0 is the case's own landed state (the same sulci, delta_r to 1e-6 relative):
    {levels: refinements, delta_r, sulci, thickness_ratio, contact_pairs, run}."""
    a = c.get("after_snap") or {}
    if a.get("delta_r") is None:
        return None
    for s in data.get("landing_convergence") or []:
        if any(s.get(k) != v for k, v in REFINED_STUDY.items()) or (
                s["alpha_R"], s["alpha_gamma"], s["mesh"], s.get("samples", 2)) != (
                c["alpha_R"], c["alpha_gamma"], c["mesh"], a.get("samples", 2)):
            continue
        lv = s["levels"]
        if len(lv) < 2 or not all(x.get("status") == "landed" and x.get("stable")
                                  for x in lv):
            return None
        if lv[0].get("sulci") != a.get("sulci") or abs(
                lv[0]["delta_r"] - a["delta_r"]) > 1e-6 * abs(a["delta_r"]):
            return None
        top = lv[-1]
        return {"levels": len(lv) - 1, "delta_r": top["delta_r"], "sulci": top["sulci"],
                "thickness_ratio": thickness_ratio(top.get("thickness_furrow"),
                                                   top.get("thickness_ridge")),
                "contact_pairs": top.get("contact_pairs"), "run": s["runs"][0]}
    return None


def table(data: dict) -> list[dict]:
    """One row per map case (COLUMNS), sorted by (alpha_R, alpha_gamma)."""
    rows = []
    for c in sorted(map_cases(data), key=lambda c: (c["alpha_R"], c["alpha_gamma"])):
        state, reason = state_of(c)
        a = c.get("after_snap") or {}
        h = c.get("hysteresis") or {}
        tf, tr = a.get("thickness_furrow"), a.get("thickness_ridge")
        row = {k: None for k in COLUMNS}
        row.update(alpha_R=c["alpha_R"], alpha_gamma=c["alpha_gamma"], case=c["case"],
                   preset=c.get("preset") or "", mesh=c["mesh"], state=state, reason=reason,
                   default_mesh=_other_mesh(data, c))
        if a:
            row.update(domain=a.get("domain"), g_loss=a.get("g_loss"), g_snap=a.get("g"),
                       m_dominant=a.get("m_dominant"), sulci=a.get("sulci"),
                       delta_r=a.get("delta_r"), thickness_furrow=tf, thickness_ridge=tr,
                       thickness_ratio=thickness_ratio(tf, tr),
                       contact_pairs=a.get("contact_pairs"),
                       min_distance=a.get("min_distance"),
                       negative_directions=a.get("negative_directions"),
                       hysteresis_width=h.get("width"),
                       on_primary=bool(a.get("on_primary")), run=a.get("run"))
        fine = refined_of(data, c) if state in ("landed", "slid") else None
        if fine:
            row.update({f"refined_{k}": v for k, v in fine.items()})
        rows.append(row)
    return rows


def write_csv(rows: list[dict], path: Path):
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r[k] is None else repr(r[k]) if isinstance(r[k], float)
                            else r[k]) for k in COLUMNS})


def _f(v, fmt: str) -> str:
    return "—" if v is None else format(v, fmt)


def _contact(r: dict) -> str:
    p = r["contact_pairs"]
    if p is None:
        return "—"
    return f"{p:.0f} pairs" if p > 0 else f"none ({_f(r['min_distance'], '.3f')})"


def _refined(r: dict) -> str:
    if r["refined_levels"] is None:
        return "—"
    return (f"×{r['refined_levels']}: {r['refined_sulci']} sulci, "
            f"{r['refined_delta_r']:.4f}, {_f(r['refined_thickness_ratio'], '.3f')} "
            f"(`{Path(r['refined_run']).name}`)")


def markdown(data: dict) -> str:
    """The docs block: the table behind the map and its figure."""
    rows = table(data)
    L = ["Generated by paper/fig_morphology_map.py from paper/figures/findings.json (the "
         "same rows as paper/figures/morphology_map.csv): the state after the snap "
         "(postbuckle --after-snap with IPC self-contact, coarse mesh) at each grid point "
         "and preset.  t_s/t_g is the cortical thickness at the sulci over that at the "
         "gyri (< 1: thinner at the sulci); contact: active barrier pairs of the landed "
         "state (none: the smallest distance between non-adjacent boundary segments); "
         "domain: half disk or full disk; refined: the same landed state on the finest "
         "level of its landing study (the whole cortex refined that many times, "
         "postbuckle --refine-landed): sulci, delta_r, t_s/t_g.", "",
         "| alpha_R | alpha_gamma | state | m | sulci | delta_r | t_s/t_g | contact | "
         "domain | g_snap | loop width | refined | run, or why no landed state |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ag = f"{r['alpha_gamma']:.4g}" + (f" ({r['preset']})" if r["preset"] else "")
        where = f"`{Path(r['run']).name}`" if r["run"] else r["reason"]
        if r["state"] not in ("landed", "not_landed") and r["default_mesh"]:
            where += f" (default mesh: {r['default_mesh'].split(': ', 1)[1]})"
        L.append(f"| {r['alpha_R']:g} | {ag} | {dict((k, t) for k, t, _ in STATES)[r['state']]}"
                 f" | {_f(r['m_dominant'], 'd')} | {_f(r['sulci'], 'd')} | "
                 f"{_f(r['delta_r'], '.4f')} | {_f(r['thickness_ratio'], '.3f')} | "
                 f"{_contact(r)} | {r['domain'] or '—'} | {_f(r['g_snap'], '.5f')} | "
                 f"{_f(r['hysteresis_width'], '.4f')} | {_refined(r)} | {where} |")
    L += ["", f"![{STEM}](FIG/{STEM}.png)"]
    return "\n".join(L)


# ---- the figure -----------------------------------------------------------------------------
CELL_W, CELL_H = 1.0, 1.0
GLYPH_R = 0.2
CONTACT_EDGE = "crimson"


def _glyph(sulci: int, m: int, delta_r: float, n: int = 721):
    """A circle of radius GLYPH_R with `sulci` narrow furrows of depth delta_r (relative to
    the radius) between broad gyri; without sulci, m shallow lobes of peak-to-peak delta_r."""
    import numpy as np
    t = np.linspace(0.0, 2 * math.pi, n)
    if sulci > 0:
        r = GLYPH_R * (1.0 - delta_r * np.cos(0.5 * sulci * t) ** 6)
    else:
        r = GLYPH_R * (1.0 + 0.5 * delta_r * np.cos(m * t))
    return r * np.sin(t), r * np.cos(t)


def _other_short(text: str) -> str:
    """A cell's short line for table()'s default_mesh entry."""
    mesh, rest = text.split(": ", 1)
    for long, short in (("half-disk-only", "half-disk only"), ("the run failed", "failed"),
                        ("the mesh does not resolve the critical mode", "mode not resolved"),
                        ("first computed state already unstable", "first state unstable"),
                        ("full-disk stability", "full disk")):
        if rest.startswith(long):
            return f"({mesh} mesh:\n{short})"
    return f"({mesh} mesh)"


def _cell_text(r: dict) -> str:
    lines = [f"m = {r['m_dominant']}, {r['sulci']} sulci",
             f"Δr = {r['delta_r']:.3f}",
             f"t_s/t_g = {_f(r['thickness_ratio'], '.2f')}",
             "contact: " + (f"{r['contact_pairs']:.0f} pairs" if (r["contact_pairs"] or 0) > 0
                            else "none") + (", full disk" if r["domain"] == "disk" else "")]
    if r.get("on_primary"):  # the snap landed on a stable stretch of the primary branch
        lines.append("on the primary branch")
    if r["refined_levels"] is not None:
        lines.append(_refined_short(r))
    return "\n".join(lines)


def _refined_short(r: dict) -> str:
    """A cell's line for its refined landed state (REFINED_STUDY)."""
    return f"refined ×{r['refined_levels']}: Δr = {r['refined_delta_r']:.3f}"


def overlapping_texts(fig) -> list[tuple[str, str]]:
    """The pairs of texts of fig's axes whose drawn boxes intersect (after a draw)."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    boxes = [(t.get_text(), t.get_window_extent(renderer))
             for ax in fig.axes for t in ax.texts if t.get_text().strip()]
    return [(a, b) for i, (a, ba) in enumerate(boxes) for b, bb in boxes[i + 1:]
            if ba.overlaps(bb)]


class OverlapError(RuntimeError):
    """Two labels of the map overlap."""


def figure(data: dict, out: Path = FIG, stem: str = STEM):
    """Draw the map into out/stem.{png,pdf}; the figure (closed)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import TwoSlopeNorm
    from matplotlib.lines import Line2D
    from matplotlib.patches import Polygon, Rectangle

    rows = table(data)
    by = {c["case"]: c for c in data["cases"]}
    # the finer mesh's landed state in the cells the coarse mesh leaves without a finding,
    # as the row of a landed cell
    other = {}
    for r in rows:
        a = other_landed(data, by[r["case"]])
        if a is not None:
            other[r["case"]] = {
                "mesh": a["mesh"], "m_dominant": a["m_dominant"], "sulci": a["sulci"],
                "delta_r": a["delta_r"], "contact_pairs": a.get("contact_pairs"),
                "domain": a.get("domain"), "refined_levels": None,
                "thickness_ratio": thickness_ratio(a.get("thickness_furrow"),
                                                   a.get("thickness_ridge"))}
    cols = sorted({(r["alpha_gamma"], r["preset"]) for r in rows})
    aRs = sorted({r["alpha_R"] for r in rows})
    ratios = [r["thickness_ratio"] for r in rows if r["state"] == "landed"]
    ratios = [v for v in ratios + [o["thickness_ratio"] for o in other.values()]
              if v is not None]
    lo = min(ratios + [0.8])
    hi = max(ratios + [1.2])
    span = max(1.0 - lo, hi - 1.0)
    norm = TwoSlopeNorm(vcenter=1.0, vmin=1.0 - span, vmax=1.0 + span)
    cmap = plt.get_cmap("PuOr_r")
    fig, ax = plt.subplots(figsize=(1.45 * len(cols) + 3.2, 1.45 * len(aRs) + 1.6))
    marker = {k: mk for k, _, mk in STATES}
    used = set()
    for r in rows:
        x = cols.index((r["alpha_gamma"], r["preset"])) * CELL_W
        y = aRs.index(r["alpha_R"]) * CELL_H
        landed = r["state"] == "landed"
        finer = other.get(r["case"])
        ax.add_patch(Rectangle((x - 0.48, y - 0.48), 0.96, 0.96, fc="white" if landed
                               else "0.93", ec="0.5", lw=0.6, zorder=1))
        if landed or finer:
            g = r if landed else finer
            gx, gy = _glyph(int(g["sulci"] or 0), int(g["m_dominant"]), float(g["delta_r"]))
            touch = (g["contact_pairs"] or 0) > 0
            fc = cmap(norm(g["thickness_ratio"])) if g["thickness_ratio"] is not None \
                else "0.8"
            ax.add_patch(Polygon(list(zip(x + gx, y + 0.21 + gy)), closed=True, fc=fc,
                                 ec=CONTACT_EDGE if touch else "k", lw=2.0 if touch else 0.7,
                                 ls="-" if landed else "--", zorder=3))
            text = _cell_text(g) if landed else f"{g['mesh']} mesh:\n" + _cell_text(g)
            ax.text(x, y - 0.05 if landed else y - 0.02, text, ha="center", va="top",
                    fontsize=6.3, linespacing=1.15, zorder=4)
            if not landed:
                used.add("finer")
        else:
            used.add(r["state"])
            ax.plot(x, y + 0.17, marker[r["state"]], color="0.3", mfc="none", ms=11,
                    mew=1.3, zorder=3)
            label = SHORT[r["state"]]
            how = re.search(r", (\w+) after (\d+ steps?)", r["reason"] or "")
            if r["state"] == "not_landed" and how:
                label += f"\n({how.group(1)} after\n{how.group(2)})"
            if r["default_mesh"]:  # what the finer mesh has at this point
                label += "\n" + _other_short(r["default_mesh"])
            if r["refined_levels"] is not None:
                label += "\n" + _refined_short(r)
            ax.text(x, y - 0.08, label, ha="center", va="top", fontsize=6.3,
                    linespacing=1.15, color="0.2", zorder=4)
    ax.set_xlim(-0.5, len(cols) - 0.5)
    ax.set_ylim(-0.5, len(aRs) - 0.5)
    ax.set_aspect("equal")
    names = {"wild_type": "wild type", "lis1": "LIS1"}
    ax.set_xticks(range(len(cols)), [f"{ag:.3g}" + (f"\n({names.get(p, p)})" if p else "")
                                     for ag, p in cols], fontsize=8)
    ax.set_yticks(range(len(aRs)), [f"{v:g}" for v in aRs], fontsize=8)
    ax.tick_params(length=0)
    for s in ax.spines.values():
        s.set_visible(False)
    ax.set_xlabel(r"$\alpha_\gamma$ (columns in increasing order; presets at their own "
                  r"$\alpha_\gamma$, $\alpha_R = 0.9$)", fontsize=8.5)
    ax.set_ylabel(r"$\alpha_R$", fontsize=9)
    ax.set_title("The state after the snap (coarse mesh; dashed: default mesh; IPC "
                 "self-contact): shape, cortex and contact; refined ×k: its Δr with the "
                 "whole cortex refined k times", fontsize=9.5)
    sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    cb = fig.colorbar(sm, ax=ax, fraction=0.035, pad=0.02)
    cb.set_label("cortical thickness at the sulci / at the gyri\n(< 1: thinner at the "
                 "sulci, as in the organoids)", fontsize=7.5)
    cb.ax.tick_params(labelsize=7)
    handles = [Line2D([], [], ls="", marker=(5, 1, 0), ms=11, mfc="0.85", mec="k", mew=0.7,
                      label="glyph (schematic): one furrow of depth Δr per sulcus, filled by t_s/t_g"),
               Line2D([], [], ls="", marker=(5, 1, 0), ms=11, mfc="0.85", mec=CONTACT_EDGE,
                      mew=2.0, label="red outline: in self-contact (IPC barrier pairs)")]
    handles += [Line2D([], [], ls="", marker=mk, ms=8, color="0.3", mfc="none", label=lab)
                for k, lab, mk in STATES if mk is not None and k in used]
    if "finer" in used:
        handles.append(Line2D([], [], ls="--", lw=0.9, color="k", label=(
            "dashed, grey cell: the default mesh's landed state, where the coarse mesh "
            "does not resolve the critical mode")))
    fig.legend(handles=handles, loc="lower center", ncol=2, fontsize=7.3, frameon=False,
               bbox_to_anchor=(0.5, 0.0))
    fig.tight_layout(rect=(0, 0.05 + 0.035 * math.ceil(len(handles) / 2), 1, 1))
    clash = overlapping_texts(fig)
    if clash:
        plt.close(fig)
        raise OverlapError(f"labels overlap: {clash[0]}")
    out.mkdir(parents=True, exist_ok=True)
    for ext in ("png", "pdf"):
        fig.savefig(out / f"{stem}.{ext}", dpi=150, bbox_inches="tight",
                    metadata={"CreationDate": None} if ext == "pdf" else None)
    plt.close(fig)
    return fig


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--findings", type=Path, default=FINDINGS,
                    help="the findings JSON (default paper/figures/findings.json)")
    ap.add_argument("--out", type=Path, default=FIG,
                    help="where the figure and its CSV go (default paper/figures)")
    args = ap.parse_args(argv)
    try:
        data = json.loads(args.findings.read_text())
    except (OSError, ValueError) as e:
        print(f"fig_morphology_map: --findings {args.findings}: {e}", file=sys.stderr)
        return 2
    rows = table(data)
    args.out.mkdir(parents=True, exist_ok=True)
    write_csv(rows, args.out / f"{STEM}.csv")
    figure(data, args.out)
    n = sum(r["state"] == "landed" for r in rows)
    print(f"wrote {args.out / STEM}.{{png,pdf,csv}}: {len(rows)} cases, {n} landed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
