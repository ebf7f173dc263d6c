"""Resolution at the furrows: the paper's two cases
followed on the default mesh and then on meshes refined at the furrows of the wrinkle
branch (organoid.drivers.adapt), the state carried from each mesh to the next.  Every level
records the loss of stability, the fold and the surface-stretch thresholds; their change
from level to level is the convergence evidence.

    python paper/run_adapt.py [--case A_R A_G] [--mesh default] [--levels 2]
                              [--summarise-only] [--no-summary] [--contact-case NAME]

Writes paper/figures/beyond/adapt_<case>/adapt.csv (every state of every level) and
adapt.json (the levels' meshes, events and the options), and the table
paper/figures/adapt_summary.csv / .md over the cases on disk.  A rerun skips finished cases.
--no-summary leaves the table alone (workflow/Snakefile runs the cases side by side and the
table after them); the exit status is 1 if a case failed.
"""
from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
OUT = HERE / "figures" / "beyond"
CASES = [(0.9, 0.0), (0.9, 0.5)]
SUMMARY = ("case", "alpha_R", "alpha_gamma", "level", "cells", "dofs", "h_min",
           "g_stability_lost", "g_s_location", "delta_r_stability_lost", "m_lost_to", "g_fold", "delta_r_fold",
           "g_crease", "g_biot", "status", "wall_time", "contact", "g_contact")
# With self-contact (IPC barrier) on every level: the furrow refined as it closes.  One
# organoid command line each (postbuckle --refine-furrows), run into OUT/<name>.
CONTACT_CASES = {"adapt_contact_aR0.9_ag0_coarse": [
    "--alpha-R", "0.9", "--alpha-gamma", "0", "--resolution", "coarse", "--switch",
    "--contact", "ipc", "--refine-furrows", "2", "--stop-delta-r", "0.25", "--g-max", "3",
    "--max-steps", "400", "--xdmf-every", "-1", "--no-progress"]}


def contact_command(name: str) -> list[str]:
    """The organoid command line of the contact case `name` (CONTACT_CASES)."""
    if name not in CONTACT_CASES:
        raise SystemExit(f"no contact case named {name!r} (one of {', '.join(CONTACT_CASES)})")
    return ["postbuckle", *CONTACT_CASES[name], "--out", str(OUT / name)]


def case_dir(aR, ag, mesh) -> Path:
    return OUT / f"adapt_aR{aR:g}_ag{ag:g}_{mesh}"


def config(aR, ag, mesh):
    """The primary-branch run of paper/run_beyond.py (switch at the FE critical point, no
    imperfection, the fold return of its primary runs), stopped at delta_r = 0.2."""
    from organoid.drivers.config import (MeshConfig, ContinuationConfig, OutputConfig,
                                         PostbuckleConfig)
    from organoid.params import Params
    return PostbuckleConfig(params=Params(aR, ag), g_max=3.0, mesh=MeshConfig(resolution=mesh),
                            continuation=ContinuationConfig(
                                method="arclength", switch=True, fold_return=0.003,
                                stop_delta_r=0.2, max_steps=400),
                            output=OutputConfig(out=case_dir(aR, ag, mesh), xdmf_every=-1,
                                                progress=False))


# cases whose localised branch after the loss of stability is followed on every level too
# (AdaptOptions.secondary; long: an hour per case on 2 cores); none by default
SECONDARY = set()
# where the state is carried over: before the loss of stability, and at alpha_gamma = 0
# before the furrow's surface stretch crosses 0.647 (delta_r ~ 0.026), so that the
# crease-threshold event is measured on every level too
RESTART_DELTA_R = {(0.9, 0.0): 0.02}


def run(aR, ag, mesh, levels, log=print):
    """The study; its files (adapt.csv, adapt.json, level 0's observables.csv and run.json)
    are written by organoid.drivers.adapt into case_dir."""
    from organoid.drivers.adapt import AdaptOptions, adaptive_branch
    opts = AdaptOptions(levels=levels, secondary=(aR, ag) in SECONDARY,
                        restart_delta_r=RESTART_DELTA_R.get((aR, ag),
                                                            AdaptOptions.restart_delta_r))
    return adaptive_branch(config(aR, ag, mesh), opts, log=log)


def summary_rows(info, name, contact: str = "none") -> list:
    p = info["params"]
    return [{"case": name, "alpha_R": p["alpha_R"], "alpha_gamma": p["alpha_gamma"],
             **{k: lv.get(k) for k in SUMMARY if k in lv},
             "g_s_location": _how(lv), "contact": contact} for lv in info["levels"]]


def _how(level) -> str:
    """How the loss of stability was placed: located by bisection in s (also when it is
    the fold), else interpolated between the bracketing states."""
    e = next((e for e in level["events"] if e["type"] == "stability_lost"), None)
    if e is None:
        return ""
    return "located" if e.get("located") else "interpolated"


def fmt(v, digits=6):
    if v is None or v == "":
        return "—"
    return f"{v:.{digits}f}" if isinstance(v, float) else str(v)


def write_summary(mesh):
    rows = []
    for aR, ag in CASES:
        p = case_dir(aR, ag, mesh) / "adapt.json"
        if p.exists():
            rows += summary_rows(json.loads(p.read_text()), p.parent.name)
    for name in CONTACT_CASES:
        p = OUT / name / "adapt.json"
        if p.exists():
            rows += summary_rows(json.loads(p.read_text()), name, "ipc")
    if not rows:
        return
    base = HERE / "figures" / "adapt_summary"
    with open(base.with_suffix(".csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=SUMMARY)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in SUMMARY})
    lines = ["| alpha_R | alpha_gamma | level | cells | dofs | h_min | g stability lost "
             "(how) | delta_r there | lost to m | g fold | delta_r fold | g crease 0.647 "
             "| g Biot 0.544 | contact | g first in contact |", "|" + "---|" * 15]
    for r in rows:
        lines.append(
            f"| {r['alpha_R']:g} | {r['alpha_gamma']:g} | {r['level']} | {r['cells']} "
            f"| {r['dofs']} | {fmt(r['h_min'], 4)} | {fmt(r['g_stability_lost'])} "
            f"({r['g_s_location'] or '-'}) "
            f"| {fmt(r['delta_r_stability_lost'], 4)} | {fmt(r['m_lost_to'])} "
            f"| {fmt(r['g_fold'])} | {fmt(r['delta_r_fold'], 4)} | {fmt(r['g_crease'])} "
            f"| {fmt(r['g_biot'])} | {r['contact']} | {fmt(r.get('g_contact'))} |")
    base.with_suffix(".md").write_text(
        "Generated by paper/run_adapt.py: the primary branch on its mesh (level 0; "
        f"{mesh} unless the case's name says otherwise) and on meshes refined once more at "
        "every level around its furrows; contact ipc: with the IPC self-contact barrier on "
        "every level (CONTACT_CASES; g first in contact: the first state with active barrier "
        "pairs) (organoid.drivers.adapt; h_min: the smallest cell diameter in (R, Theta), "
        "halved in the windows at every level).  'interpolated': the bisection in s could "
        "not place the crossing (the bordered system is singular at a branch point), which "
        "is then interpolated in s through three states (drivers.branch.crossing_estimate)."
        "\n\n" + "\n".join(lines) + "\n\n![beyond_adapt](paper/figures/beyond_adapt.png)\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", nargs=2, type=float, metavar=("A_R", "A_G"),
                    help="one case (default: the paper's two)")
    ap.add_argument("--mesh", default="default", choices=("coarse", "default"))
    ap.add_argument("--levels", type=int, default=2)
    ap.add_argument("--summarise-only", action="store_true")
    ap.add_argument("--no-summary", action="store_true", help="do not write the table")
    ap.add_argument("--contact-case", metavar="NAME",
                    help="run this case of CONTACT_CASES into its directory (no table)")
    args = ap.parse_args(argv)
    if args.contact_case:
        from organoid.cli import main as organoid
        return organoid(contact_command(args.contact_case))
    todo = [tuple(args.case)] if args.case else CASES
    failed = 0
    if not args.summarise_only:
        for aR, ag in todo:
            done = case_dir(aR, ag, args.mesh) / "adapt.json"
            if done.exists() and json.loads(done.read_text()).get("status") != "running":
                continue
            try:
                run(aR, ag, args.mesh, args.levels,
                    log=lambda m, n=f"{aR:g},{ag:g}": print(f"[{n}] {m}", flush=True))
            except Exception as e:  # one failed case must not lose the other: say so
                print(f"adapt ({aR:g}, {ag:g}): FAILED: {type(e).__name__}: {e}",
                      file=sys.stderr)
                failed += 1
    if not args.no_summary:
        write_summary(args.mesh)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
