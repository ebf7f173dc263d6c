"""Creases nucleated from a seeded defect (organoid.drivers.crease): the runs, their summary
and its text.

For each case (alpha_R, alpha_gamma) and each defect depth eps, the defected problem is
followed up in g with IPC self-contact on the coarse half-disk mesh refined near the free
boundary at Theta = 0; where it creases, the same mesh without the defect is relaxed from
the creased state and its energy compared with the radial state's.  Each case is one run
directory paper/figures/beyond/crease_<case>/ (up.csv, compare.csv: one row per state, the
column eps naming the defect; run.json: the parameters and, per eps, onset, g_E, status).
The summary paper/figures/crease.json is computed from those directories, and its text
(`markdown`) is the block `crease` of docs/results/beyond.md (paper/update_readme.py).

    python paper/crease.py --case crease_aR0.9_ag0_coarse   # one case (long)
    python paper/crease.py --summary                         # crease.json from the runs
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
OUT = HERE / "figures" / "beyond"
SUMMARY = HERE / "figures" / "crease.json"

# the defect depths (in units of the outer radius; the cortex is 1 - alpha_R = 0.1 thick),
# its angular width, the mesh and the sweep in g of each case
AMPLITUDES = (4e-3, 2e-3, 1e-3)
WIDTH = 0.05
RESOLUTION = "coarse"
REFINE = (0.5, 3)
CASES = {
    "crease_aR0.9_ag0_coarse": dict(alpha_R=0.9, alpha_gamma=0.0, g_start=1.6, g_stop=1.8,
                                    dg=0.02, g_floor=1.3),
    "crease_aR0.9_ag0.5_coarse": dict(alpha_R=0.9, alpha_gamma=0.5, g_start=2.0,
                                      g_stop=2.26, dg=0.02, g_floor=1.3, after_onset=2),
}


def run_case(name: str, log=print) -> dict:
    """Run every defect depth of case `name` into OUT/name (rewritten as it goes)."""
    from organoid.drivers.crease import COMPARE_COLUMNS, UP_COLUMNS, CreaseConfig, crease_study
    from organoid.params import Params

    c = CASES[name]
    d = OUT / name
    d.mkdir(parents=True, exist_ok=True)
    record = {"case": name, "alpha_R": c["alpha_R"], "alpha_gamma": c["alpha_gamma"],
              "resolution": RESOLUTION, "refine": list(REFINE), "width": WIDTH,
              "command": f"python paper/crease.py --case {name}", "runs": []}
    files = {}
    writers = {}
    for key, cols in (("up", UP_COLUMNS), ("compare", COMPARE_COLUMNS)):
        files[key] = open(d / f"{key}.csv", "w", newline="")
        writers[key] = csv.DictWriter(files[key], fieldnames=("eps",) + cols)
        writers[key].writeheader()

    def writer(key, eps):
        def write(row):
            writers[key].writerow({"eps": eps, **row})
            files[key].flush()
        return write

    try:
        for eps in AMPLITUDES:
            cfg = CreaseConfig(Params(c["alpha_R"], c["alpha_gamma"]), amplitude=eps,
                               g_start=c["g_start"], g_stop=c["g_stop"], dg=c["dg"],
                               width=WIDTH, resolution=RESOLUTION, refine=REFINE,
                               g_floor=c["g_floor"], after_onset=c.get("after_onset"))
            info = crease_study(cfg, log=log, on_row=writer("up", eps),
                                on_compare=writer("compare", eps))
            info.pop("up")
            info.pop("compare")
            record["runs"].append({"eps": eps, **info})
            (d / "run.json").write_text(json.dumps(record, indent=1, default=str))
    finally:
        for f in files.values():
            f.close()
    return record


def _num(v):
    if v in ("", None):
        return math.nan
    try:
        return float(v)
    except ValueError:
        return math.nan


def _rows(path: Path) -> list:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _int(v):
    x = _num(v)
    return None if x != x else int(x)


def _bracket(creased, g_E):
    """The two comparison rows whose g bracket g_E (None without g_E)."""
    if g_E is None:
        return None
    rows = sorted(creased, key=lambda c: _num(c["g"]))
    for a, b in zip(rows, rows[1:]):
        if _num(a["g"]) <= g_E <= _num(b["g"]):
            return [a, b]
    return None


def summarise_case(d: Path) -> dict:
    """One case's summary from its run directory."""
    from organoid.drivers.crease import crossing
    info = json.loads((d / "run.json").read_text())
    up, comp = _rows(d / "up.csv"), _rows(d / "compare.csv")
    out = {k: info[k] for k in ("case", "alpha_R", "alpha_gamma", "resolution", "refine",
                                "width", "command")}
    out["run"] = str(d.relative_to(HERE.parent))
    runs = []
    for r in info["runs"]:
        eps = r["eps"]
        ups = [u for u in up if _num(u["eps"]) == eps]
        cs = [c for c in comp if _num(c["eps"]) == eps]
        creased = [c for c in cs if int(_num(c["contact_pairs"])) > 0]
        g_E = crossing([_num(c["g"]) for c in creased],
                       [_num(c["energy_difference"]) for c in creased])
        below = [c for c in creased if _num(c["energy_difference"]) < 0]
        first_contact = next((u for u in ups if int(_num(u["contact_pairs"])) > 0), None)
        k = ups.index(first_contact) if first_contact else None
        unstable = [u for u in ups if u["how"] == "descent"]
        # rows whose inertia failed its check (a sector with fewer negative pivots than
        # pressure unknowns: a negative count) or could not be computed
        bad = [x for x in ups + cs for key in ("negative_directions",
                                               "negative_directions_antisymmetric",
                                               "radial_negative_directions",
                                               "crease_negative_directions")
               if key in x and x[key] not in ("", None) and _num(x[key]) < 0]
        bracket = _bracket(creased, g_E)
        runs.append({
            "eps": eps, "status": r["status"], "g_reached": _num(ups[-1]["g"]) if ups else None,
            "states": len(ups), "g_c": r["stroh"]["g_cr"], "m_c": r["stroh"]["m_cr"],
            "dofs": r["dofs"], "h_min": r["mesh"]["h_min"],
            "onset_g": _num(first_contact["g"]) if first_contact else None,
            "onset_g_before": _num(ups[k - 1]["g"]) if k else None,
            "onset_depth": _num(first_contact["depth0"]) if first_contact else None,
            "onset_depth_before": _num(ups[k - 1]["depth0"]) if k else None,
            "onset_how": first_contact["how"] if first_contact else None,
            "onset_contact_length": _num(first_contact["contact_length"])
            if first_contact else None,
            "first_descent_g": _num(unstable[0]["g"]) if unstable else None,
            "creased_perfect": len(creased), "perfect_relaxed": len(cs),
            "creased_perfect_g": [_num(c["g"]) for c in creased],
            "g_E": g_E, "g_E_interpolated": g_E is not None,
            "lowest_creased_below_radial_g": min((_num(c["g"]) for c in below), default=None),
            "energy_difference_min": min((_num(c["energy_difference"]) for c in creased),
                                         default=None),
            "onset_stable": _int(first_contact["stable"]) if first_contact else None,
            "onset_negative_directions": _int(first_contact["negative_directions"])
            if first_contact else None,
            "radial_stable_at_g_E": None if bracket is None else
            all(_int(c["radial_stable"]) == 1 for c in bracket),
            "crease_stable_at_g_E": None if bracket is None else
            [_int(c["crease_stable"]) for c in bracket],
            "inertia_check_failed": len(bad),
        })
    out["runs"] = runs
    onsets = [r["onset_g"] for r in runs if r["onset_g"] is not None]
    out["onset_spread"] = (max(onsets) - min(onsets)) if len(onsets) > 1 else None
    return out


def summary() -> dict:
    cases = [summarise_case(OUT / name) for name in CASES if (OUT / name / "run.json").exists()]
    return {"source": "paper/crease.py --summary", "cases": cases}


def _g(v, digits=3):
    return "—" if v is None else f"{v:.{digits}f}"


def markdown(data: dict) -> str:
    """The block `crease` of docs/results/beyond.md."""
    out = ["Generated by paper/update_readme.py from paper/figures/crease.json "
           "(`python paper/crease.py --summary`, from the run directories named below). "
           "Seeded defect: an inward dent of depth eps at R = 1, Theta = 0; half disk, "
           "IPC self-contact on; onset = first g of the upward sweep (steps dg) at which "
           "the free boundary is in contact at the defect; g_E = where the energy of the "
           "creased state of the body without the defect crosses the radial state's "
           "(interpolated linearly between computed g).", ""]
    for c in data["cases"]:
        r0 = c["runs"][0]
        out.append(f"* alpha_R = {c['alpha_R']:g}, alpha_gamma = {c['alpha_gamma']:g} "
                   f"(`{c['run']}`, {c['resolution']} mesh refined {c['refine'][1]} times "
                   f"near the surface at Theta < {4 * c['width']:g}, h_min "
                   f"{r0['h_min']:.3g}, {r0['dofs']} dofs; Stroh g_c = {r0['g_c']:.4f}, "
                   f"m = {r0['m_c']}):")
        for r in c["runs"]:
            if r["onset_g"] is None:
                s = (f"no contact up to g = {_g(r['g_reached'])} (status {r['status']})")
            else:
                how = ("the descent, where Newton could not follow the smooth state"
                       if r["onset_how"] == "descent" else "Newton")
                s = (f"contact at g = {_g(r['onset_g'])} (furrow depth at the defect "
                     f"{_g(r['onset_depth_before'], 4)} at g = {_g(r['onset_g_before'])}, "
                     f"{_g(r['onset_depth'], 4)} there; reached by {how})")
                if r["creased_perfect"] == 0:
                    s += ("; without the defect every creased state relaxes back to the "
                          f"radial one ({r['perfect_relaxed']} tried): no creased state of "
                          "the perfect body on this mesh")
                else:
                    s += (f"; without the defect {r['creased_perfect']} of "
                          f"{r['perfect_relaxed']} relaxed states stay creased (g "
                          f"{_g(min(r['creased_perfect_g']))} to "
                          f"{_g(max(r['creased_perfect_g']))}); ")
                    if r["g_E"] is not None:
                        stab = {1: "stable", 0: "unstable", None: "unknown"}
                        s += (f"energy crossing g_E = {_g(r['g_E'], 4)} (interpolated); there "
                              f"the radial state is "
                              f"{'stable' if r['radial_stable_at_g_E'] else 'not stable'}, "
                              f"the creased state "
                              + " / ".join(stab[x] for x in r["crease_stable_at_g_E"])
                              + " at the bracketing g")
                    elif r["energy_difference_min"] is not None and \
                            r["energy_difference_min"] < 0:
                        s += ("creased below the radial state at every such g "
                              f"(from g = {_g(r['lowest_creased_below_radial_g'])}): no "
                              "crossing within them")
                    else:
                        s += "creased above the radial state at every such g"
            if r["onset_g"] is not None:
                s += (f"; at the onset the defected state is "
                      f"{'stable' if r['onset_stable'] == 1 else 'not stable'} "
                      f"({r['onset_negative_directions']} negative directions, full disk)")
            if r["inertia_check_failed"]:
                s += (f"; {r['inertia_check_failed']} stability values failed the inertia "
                      "check (negative counts)")
            out.append(f"  * eps = {r['eps']:g}: {s}.")
        if c["onset_spread"] is not None:
            out.append(f"  * spread of the onset over the defect depths: "
                       f"{c['onset_spread']:.3f}.")
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", choices=sorted(CASES))
    ap.add_argument("--summary", action="store_true")
    args = ap.parse_args(argv)
    if args.case:
        run_case(args.case, log=lambda m: print(m, flush=True))
    if args.summary or not args.case:
        SUMMARY.write_text(json.dumps(summary(), indent=1) + "\n")
        print(f"wrote {SUMMARY}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
