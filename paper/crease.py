"""Creases nucleated from a seeded defect (organoid.drivers.crease): the runs, their summary
and its text.

For each case (alpha_R, alpha_gamma) and each defect depth eps, the defected problem is
followed up in g with IPC self-contact on the coarse half-disk mesh refined near the free
boundary at Theta = 0; where it creases, the same mesh without the defect is relaxed from
the creased state and its energy compared with the radial state's.  Each case is one run
directory paper/figures/beyond/crease_<case>/, with a directory eps<EPS> per defect depth
(up.csv, compare.csv: one row per state; run.json: the parameters, onset, g_E, status).
The summary paper/figures/crease.json is computed from those directories, and its text
(`markdown`) is the block `crease` of docs/results/beyond.md (paper/update_readme.py).

    python paper/crease.py --case crease_aR0.9_ag0_coarse [--eps EPS]   # one case (long)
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
# its angular width, the mesh and the sweep in g of each case.  The largest depth is the
# full study (up to one step past the onset, the comparison without the defect, the creased
# state followed down); the smaller ones go up to the onset only (does it move with eps?).
AMPLITUDES = (4e-3, 2e-3, 1e-3)
FULL = 4e-3
WIDTH = 0.05
RESOLUTION = "coarse"
REFINE = (0.5, 3)
CASES = {
    "crease_aR0.9_ag0_coarse": dict(alpha_R=0.9, alpha_gamma=0.0, g_start=1.6, g_stop=1.8,
                                    dg=0.02, g_floor=1.3),
    "crease_aR0.9_ag0.5_coarse": dict(alpha_R=0.9, alpha_gamma=0.5, g_start=2.0,
                                      g_stop=2.26, dg=0.02, g_floor=1.3),
    # the mesh convergence of the full study: the same case refined once more near the
    # surface (cells half as large at the defect)
    "crease_aR0.9_ag0_coarse_refined": dict(alpha_R=0.9, alpha_gamma=0.0, g_start=1.6,
                                            g_stop=1.8, dg=0.02, g_floor=1.3,
                                            refine=(0.5, 4), amplitudes=(FULL,),
                                            refinement_of="crease_aR0.9_ag0_coarse"),
}


def refine_of(name: str) -> tuple:
    """(depth, levels) of the near-surface refinement of case `name`."""
    return tuple(CASES[name].get("refine", REFINE))


def amplitudes_of(name: str) -> tuple:
    """The defect depths run for case `name` (the largest is the full study)."""
    return tuple(CASES[name].get("amplitudes", AMPLITUDES))


def eps_dir(name: str, eps: float) -> Path:
    return OUT / name / f"eps{eps:g}"


def run_case(name: str, eps: float, log=print) -> dict:
    """Run defect depth eps of case `name` into OUT/name/eps<eps> (rows written as they
    come; run.json at the end)."""
    from organoid.drivers.crease import COMPARE_COLUMNS, UP_COLUMNS, CreaseConfig, crease_study
    from organoid.params import Params

    c = CASES[name]
    d = eps_dir(name, eps)
    d.mkdir(parents=True, exist_ok=True)
    full = eps == FULL
    files, writers = {}, {}
    for key, cols in (("up", UP_COLUMNS), ("compare", COMPARE_COLUMNS)):
        files[key] = open(d / f"{key}.csv", "w", newline="")
        writers[key] = csv.DictWriter(files[key], fieldnames=cols)
        writers[key].writeheader()

    def writer(key):
        def write(row):
            writers[key].writerow(row)
            files[key].flush()
        return write

    try:
        cfg = CreaseConfig(Params(c["alpha_R"], c["alpha_gamma"]), amplitude=eps,
                           g_start=c["g_start"], g_stop=c["g_stop"], dg=c["dg"],
                           width=WIDTH, resolution=RESOLUTION, refine=refine_of(name),
                           g_floor=c["g_floor"], after_onset=1 if full else 0, compare=full)
        info = crease_study(cfg, log=log, on_row=writer("up"), on_compare=writer("compare"))
    finally:
        for f in files.values():
            f.close()
    info.pop("up")
    info.pop("compare")
    record = {"case": name, "eps": eps, "alpha_R": c["alpha_R"],
              "alpha_gamma": c["alpha_gamma"], "resolution": RESOLUTION,
              "refine": list(refine_of(name)),
              "width": WIDTH, "command": f"python paper/crease.py --case {name} --eps {eps:g}",
              **info}
    (d / "run.json").write_text(json.dumps(record, indent=1, default=str))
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
    """One case's summary from its run directory (a directory eps<eps> per defect depth,
    those that finished)."""
    from organoid.drivers.crease import crossing
    done = [json.loads((e / "run.json").read_text()) for e in sorted(d.glob("eps*"))
            if (e / "run.json").exists()]
    done.sort(key=lambda r: -r["eps"])
    out = {k: done[0][k] for k in ("case", "alpha_R", "alpha_gamma", "resolution", "refine",
                                   "width")}
    out["run"] = str(d.relative_to(HERE.parent))
    runs = []
    for r in done:
        eps = r["eps"]
        e = d / f"eps{eps:g}"
        ups, cs = _rows(e / "up.csv"), _rows(e / "compare.csv")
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
            "eps": eps, "command": r["command"], "compared": bool(r["config"]["compare"]),
            "status": r["status"], "g_reached": _num(ups[-1]["g"]) if ups else None,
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
            "final_depth": _num(ups[-1]["depth0"]) if ups else None,
            "final_sulci": _int(ups[-1]["sulci"]) if ups else None,
            "final_stable": _int(ups[-1]["stable"]) if ups else None,
            "onset_negative_antisymmetric": _int(first_contact[
                "negative_directions_antisymmetric"]) if first_contact else None,
            "creased_perfect_negative_directions": sorted({_int(c["crease_negative_directions"])
                                                          for c in creased}),
            "creased_perfect_stable": [_int(c["crease_stable"]) for c in creased],
            "opens_at": max((_num(c["g"]) for c in cs
                             if c["sweep"] == "down" and int(_num(c["contact_pairs"])) == 0),
                            default=None),
        })
    out["runs"] = runs
    onsets = [r["onset_g"] for r in runs if r["onset_g"] is not None]
    out["onset_spread"] = (max(onsets) - min(onsets)) if len(onsets) > 1 else None
    return out


def refinement(case: dict, base: dict) -> dict:
    """The full study (eps = FULL) of `case`, a refinement of `base`, against base's."""
    def full(c):
        return next((r for r in c["runs"] if r["eps"] == FULL), None)
    a, b = full(base), full(case)
    keys = ("h_min", "dofs", "onset_g", "g_E", "opens_at")
    out = {"of": base["case"], "eps": FULL,
           **{k: [None if r is None else r[k] for r in (a, b)] for k in keys}}
    for k in ("onset_g", "g_E", "opens_at"):
        x, y = out[k]
        out[f"{k}_change"] = None if x is None or y is None else y - x
    return out


def summary() -> dict:
    cases = [summarise_case(OUT / name) for name in CASES
             if any((e / "run.json").exists() for e in (OUT / name).glob("eps*"))]
    by = {c["case"]: c for c in cases}
    for c in cases:
        base = CASES[c["case"]].get("refinement_of")
        if base in by:
            c["refinement"] = refinement(c, by[base])
    return {"source": "paper/crease.py --summary", "cases": cases}


def _g(v, digits=3):
    return "—" if v is None else f"{v:.{digits}f}"


def markdown(data: dict) -> str:
    """The block `crease` of docs/results/beyond.md."""
    out = ["Generated by paper/update_readme.py from paper/figures/crease.json "
           "(`python paper/crease.py --summary`, from the run directories named below). "
           "Seeded defect: an inward dent of depth eps at R = 1, Theta = 0; half disk, "
           "IPC self-contact on; onset = first g of the upward sweep (steps dg) at which "
           "the free boundary is in contact at the defect (the sweep ends one step past it); "
           "g_E = where the energy of the "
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
                s = f"no contact up to g = {_g(r['g_reached'])} (status {r['status']})"
                if r["first_descent_g"] is not None:
                    s += (f"; the smooth state was left at g = {_g(r['first_descent_g'])} "
                          "(by the descent)")
                s += (f"; at g = {_g(r['g_reached'])} the furrow depth at the defect is "
                      f"{_g(r['final_depth'], 4)}"
                      + (" (negative: a crest at the defect)" if r["final_depth"] < 0 else "")
                      + f", {r['final_sulci']} sulci, "
                      f"{'stable' if r['final_stable'] == 1 else 'not stable'}")
            else:
                how = ("the descent: Newton from the previous state gave no stable state"
                       if r["onset_how"] == "descent" else "Newton")
                s = (f"contact at g = {_g(r['onset_g'])} (furrow depth at the defect "
                     f"{_g(r['onset_depth_before'], 4)} at g = {_g(r['onset_g_before'])}, "
                     f"{_g(r['onset_depth'], 4)} there; reached by {how})")
                if not r["compared"]:
                    s += "; up to the onset only (not compared without the defect)"
                elif r["creased_perfect"] == 0:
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
                    nd = ", ".join(map(str, r["creased_perfect_negative_directions"]))
                    ok = all(x == 1 for x in r["creased_perfect_stable"])
                    s += (f"; these creased states are {'stable' if ok else 'not stable'} on "
                          f"the full disk ({nd} negative directions)")
                    if r["opens_at"] is not None:
                        s += ("; followed down, the crease opens (no contact) at g = "
                              f"{_g(r['opens_at'])}")
            if r["onset_g"] is not None:
                s += (f"; at the onset the defected state is "
                      f"{'stable' if r['onset_stable'] == 1 else 'not stable'} "
                      f"({r['onset_negative_directions']} negative directions on the full disk, "
                      f"{r['onset_negative_antisymmetric']} of them antisymmetric)")
            if r["inertia_check_failed"]:
                s += (f"; {r['inertia_check_failed']} stability values failed the inertia "
                      "check (negative counts)")
            out.append(f"  * eps = {r['eps']:g}: {s}.")
        ref = c.get("refinement")
        if ref is not None:
            step = CASES[c["case"]]["dg"]

            def two(k, d=4):
                return " / ".join(_g(v, d) for v in ref[k])

            def change(k):
                v = ref[f"{k}_change"]
                return "-" if v is None else f"{v:+.4f}"
            onset = ref["onset_g_change"]
            verdict = ("-" if onset is None else "within the step dg" if abs(onset) <=
                       step + 1e-9 else "more than the step dg: not converged")
            out.append(f"  * mesh refinement of `{ref['of']}` at eps = {ref['eps']:g} "
                       f"(h_min {two('h_min', 4)}, {ref['dofs'][0]} / {ref['dofs'][1]} "
                       f"dofs): onset at g = {two('onset_g', 3)} (change "
                       f"{change('onset_g')}, {verdict}); g_E = {two('g_E')} (change "
                       f"{change('g_E')}); followed down, the crease opens at g = "
                       f"{two('opens_at', 3)} (change {change('opens_at')}).")
        if c["onset_spread"] is not None:
            step = CASES[c["case"]]["dg"]
            verdict = ("more than the step dg: the onset has not converged over these depths"
                       if c["onset_spread"] > step + 1e-9 else "within the step dg")
            out.append(f"  * spread of the onset over the defect depths: "
                       f"{c['onset_spread']:.3f}, {verdict}.")
    lines = []
    for c in data["cases"]:
        if c.get("refinement") is not None:
            continue  # said above, against the case it refines
        onsets = [r["onset_g"] for r in c["runs"] if r["onset_g"] is not None]
        g_c = c["runs"][0]["g_c"]
        top = max(r["g_reached"] for r in c["runs"])
        if onsets:
            lines.append(f"at alpha_gamma = {c['alpha_gamma']:g} the defects crease the "
                         f"surface at g = {min(onsets):.3f} to {max(onsets):.3f} "
                         f"({min(onsets) / g_c:.3f} to {max(onsets) / g_c:.3f} g_c)")
        else:
            lines.append(f"at alpha_gamma = {c['alpha_gamma']:g} none of them creases it up "
                         f"to g = {top:.3f} ({top / g_c:.3f} g_c)")
    if lines:
        out += ["", "In short, on this mesh and with these defects: " + "; ".join(lines) + "."]
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", choices=sorted(CASES))
    ap.add_argument("--eps", type=float, choices=AMPLITUDES,
                    help="one defect depth of the case's (default: all of them)")
    ap.add_argument("--summary", action="store_true")
    args = ap.parse_args(argv)
    if args.case:
        if args.eps is not None and args.eps not in amplitudes_of(args.case):
            ap.error(f"--eps {args.eps:g} is not a depth of {args.case} "
                     f"({', '.join(f'{e:g}' for e in amplitudes_of(args.case))})")
        for eps in (amplitudes_of(args.case) if args.eps is None else (args.eps,)):
            run_case(args.case, eps, log=lambda m: print(m, flush=True))
    if args.summary or not args.case:
        SUMMARY.write_text(json.dumps(summary(), indent=1) + "\n")
        print(f"wrote {SUMMARY}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
