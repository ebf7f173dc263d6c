"""The 3D check of the spherical organoid (docs/results/sphere.md, "A 3D check"): the radial
state on tetrahedral meshes of the ball (organoid.fem.ball3d, P2 / P0), followed in g
towards the spherical Stroh threshold, and the lowest Hessian eigenvalues at every g, with
their 2 l + 1 fold clusters (organoid.drivers.sphere3d).

    .venv/bin/python paper/sphere_3d_check.py [--replot]

Writes paper/figures/sphere_3d_check.json (parameters, meshes, every state's eigenvalues,
clusters, inertia, timings, the zero crossing of the critical degree against Stroh) and
sphere_3d_check.csv (one row per eigenvalue); `markdown` formats the JSON for the docs
page (paper/update_readme.py).  --replot: the summary, the JSON and the CSV again from
the states in the JSON.
"""
from __future__ import annotations

import argparse
import csv
import json
import logging
import math
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

OUT = HERE / "figures" / "sphere_3d_check"
ALPHA_R, ALPHA_GAMMA = 0.75, 0.0
# (h shell and outer sphere, h core, h interface)
MESHES = ((0.2, 0.4, 0.2), (0.16, 0.4, 0.13))
NEV = 30
# the degrees whose clusters the summary reports
DEGREES = (2, 3, 4)


def g_values(g_cr: float) -> list:
    """Coarse steps to 1.36, then 0.015 up to 2 % past the Stroh threshold."""
    gs = [1.1, 1.2, 1.3, 1.36]
    g = 1.375
    while g <= 1.02 * g_cr:
        gs.append(round(g, 4))
        g += 0.015
    return gs


def run_mesh(params, h, h_core, h_int, gs, log) -> dict:
    from organoid.drivers.sphere3d import build, clusters, radial_path
    t0 = time.perf_counter()
    ball = build(params, h, h_core, h_int)
    setup = time.perf_counter() - t0
    out = {"h": h, "h_core": h_core, "h_interface": h_int, "cells": ball.bm.n_cells,
           "vertices": ball.bm.n_vertices, "dofs": ball.n_dofs,
           "pressure_dofs": ball.n_pressure_dofs, "setup_s": round(setup, 1), "states": []}
    log(f"mesh h={h} h_core={h_core} h_interface={h_int}: {out['cells']} cells, "
        f"{out['dofs']} dofs")
    for rec in radial_path(ball, gs, nev=NEV):
        ms = rec.pop("modes", None)
        if ms is not None:
            rec["eigenvalues"] = [{"eigenvalue": m.eigenvalue, "rigid": m.rigid,
                                   "degree": m.degree, "l": m.l, "radial": m.radial,
                                   "kind": "rigid" if m.is_rigid else
                                   ("poloidal" if m.poloidal else "toroidal")} for m in ms]
            rec["clusters"] = {f"{k}_{l}": v for (k, l), v in clusters(ms).items()}
            rec["rigid_count"] = sum(m.is_rigid for m in ms)
        out["states"].append(rec)
        log(f"  g={rec['g']:.4f} {rec['status']} "
            + (f"lowest poloidal {min((e['eigenvalue'] for e in rec['eigenvalues'] if e['kind'] == 'poloidal'), default=math.nan):+.4f} "
               f"neg={rec['negative']} zero={rec['zero']} min detF={rec['min_det_F']:.3f} "
               if rec["status"] == "ok" else "")
            + f"{rec['wall_s']:.0f}s")
    ball_states = [s for s in out["states"] if s["status"] == "ok"]
    out["g_reached"] = ball_states[-1]["g"] if ball_states else None
    out["stopped"] = next((f"{s['status']} at g = {s['g']:g}" + (f" ({s['reason']})"
                                                                  if "reason" in s else "")
                           for s in out["states"] if s["status"] != "ok"), "")
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    return out


def summarise(data: dict) -> dict:
    """Per mesh: the clusters of DEGREES at the last state with clean clusters (degrees 2 to
    l_cr, 2 l + 1 modes each), the first state past it (its lowest mode), and the crossing
    of l_cr through the clean states."""
    from organoid.drivers.sphere3d import crossing
    l_cr = data["stroh"]["l_cr"]
    for m in data["meshes"]:
        ok = [s for s in m["states"] if s["status"] == "ok"]
        # clean: the clusters of degrees 2..l_cr hold 2 l + 1 modes each
        clean = [s for s in ok if all(len(s["clusters"].get(f"poloidal_{l}", [])) == 2 * l + 1
                                      for l in range(2, l_cr + 1))]
        first_mixed = next((s for s in ok if s not in clean and s["g"] > clean[-1]["g"]), None) \
            if clean else None
        if first_mixed is not None:
            low = min((e for e in first_mixed["eigenvalues"] if e["kind"] == "poloidal"),
                      key=lambda e: e["eigenvalue"])
            m["first_mixed_state"] = {"g": first_mixed["g"], "lowest": low["eigenvalue"],
                                      "l": low["l"]}
        ok = [s for s in clean if s["g"] <= clean[-1]["g"]]
        if not ok:
            continue
        last = ok[-1]
        summ = {"g": last["g"], "rigid_count": last["rigid_count"],
                "zero_by_inertia": last["zero"], "negative_by_inertia": last["negative"]}
        for l in DEGREES:
            v = last["clusters"].get(f"poloidal_{l}", [])
            if v:
                summ[f"l={l}"] = {"count": len(v), "expected": 2 * l + 1, "min": v[0],
                                  "max": v[-1], "spread": v[-1] - v[0],
                                  "relative_spread": (v[-1] - v[0]) / abs(0.5 * (v[0] + v[-1]))}
        if len(ok) >= 2:
            # the splitting as a spread in g: the cluster's spread over the slope of its mean
            prev = ok[-2]
            for l in DEGREES:
                a, b = (s_["clusters"].get(f"poloidal_{l}", []) for s_ in (prev, last))
                key = f"l={l}"
                if a and b and key in summ:
                    slope = (sum(b) / len(b) - sum(a) / len(a)) / (last["g"] - prev["g"])
                    summ[key]["slope"] = slope
                    summ[key]["g_splitting"] = summ[key]["spread"] / abs(slope) \
                        if slope else None
        m["clusters_at_last_state"] = summ

        recs = []
        for s in ok:
            from organoid.fem.ball3d import Mode3D
            recs.append({"g": s["g"], "status": "ok",
                         "modes": [Mode3D(e["eigenvalue"], e["rigid"], e["degree"],
                                          e["radial"]) for e in s["eigenvalues"]]})
        c = crossing(recs, l_cr)
        c["relative_to_stroh"] = (c["g"] / data["stroh"]["g_cr"] - 1
                                  if math.isfinite(c["g"]) else None)
        if math.isfinite(c.get("g_quadratic", math.nan)):
            c["quadratic_relative_to_stroh"] = c["g_quadratic"] / data["stroh"]["g_cr"] - 1
        m["crossing_l_cr"] = c
    return data


def markdown(data: dict) -> str:
    """The docs block (paper/update_readme.py, block sphere_3d_check)."""
    st = data["stroh"]
    l = st["l_cr"]
    lines = [f"Generated by paper/sphere_3d_check.py (data sphere_3d_check.json). The ball "
             f"alpha_R = {data['alpha_R']:g}, alpha_gamma = {data['alpha_gamma']:g} on "
             f"tetrahedral meshes (P2 / P0, gmsh), neo-Hookean tissue, isotropic growth. "
             f"Spherical Stroh: g_cr = {st['g_cr']:.5f} at l_cr = {l} (next: "
             + ", ".join(f"g_{k} = {st['g_l'][str(k)]:.5f}" for k in DEGREES if k != l)
             + "). The lowest eigenvalues are those of H x = lambda M x, M the mass "
             "matrix of the displacement.", "",
             "| mesh (h shell, core, interface) | cells | dofs | g reached (last clean) | stopped by | "
             "rigid zeros (inertia) | poloidal clusters at the last clean g (l: count / 2 l + 1, "
             "eigenvalues min..max, spread / slope of the mean in g) | lowest l_cr "
             "eigenvalue = 0 at g | vs Stroh | wall |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for m in data["meshes"]:
        c = m.get("clusters_at_last_state", {})
        cl = "; ".join(f"{k[2:]}: {c[k]['count']}/{c[k]['expected']}, "
                       f"{c[k]['min']:.4f}..{c[k]['max']:.4f}"
                       + (f" (spread {c[k]['g_splitting']:.1e} in g)"
                          if c[k].get("g_splitting") is not None else "")
                       for k in (f"l={d}" for d in DEGREES) if k in c)
        x = m.get("crossing_l_cr", {})
        gx = x.get("g", math.nan)
        rel = x.get("relative_to_stroh")
        lines.append(
            f"| {m['h']:g}, {m['h_core']:g}, {m['h_interface']:g} | {m['cells']} | "
            f"{m['dofs']} | {m['g_reached']} ({c.get('g', '')}) | "
            f"{m['stopped'] or 'end of the path'} | "
            f"{c.get('rigid_count', '')} ({c.get('zero_by_inertia', '')}) | {cl} | "
            + (f"{gx:.4f} ({x['kind']}, line)" if math.isfinite(gx) else x.get("kind", ""))
            + (f"; {x['g_quadratic']:.4f} (parabola)" if "quadratic_relative_to_stroh" in x
               else "")
            + f" | {'' if rel is None else f'{100 * rel:+.1f} %'}"
            + (f"; {100 * x['quadratic_relative_to_stroh']:+.1f} %"
               if "quadratic_relative_to_stroh" in x else "")
            + f" | {m['wall_s']:.0f} s |")
    for m in data["meshes"]:
        fm = m.get("first_mixed_state")
        if fm:
            gl = st["g_l"].get(str(fm["l"]))
            lines += ["", f"Mesh {m['h']:g}, {m['h_core']:g}, {m['h_interface']:g}: at g = "
                          f"{fm['g']:g}, past the last state with clean clusters, the "
                          f"poloidal modes no longer group into 2 l + 1; the lowest "
                          f"eigenvalue, {fm['lowest']:.4f}, is of degree {fm['l']}"
                      + (f" (Stroh g_{fm['l']} = {gl:.5f})" if gl is not None else "")
                      + "."]
    kinds = [m.get("crossing_l_cr", {}).get("kind") for m in data["meshes"]]
    last = data["meshes"][-1].get("crossing_l_cr", {})
    if last.get("kind") == "interpolated":
        lines += ["", f"On the finest mesh the lowest l_cr eigenvalue changes sign between "
                      f"g = {last['bracket'][0]:g} and {last['bracket'][1]:g}: the 3D "
                      f"threshold is {100 * last['relative_to_stroh']:+.1f} % from Stroh's."]
    elif all(k != "interpolated" for k in kinds):
        lines += ["", "On no mesh does the radial path reach the Stroh threshold (it stops "
                      "first, column stopped by): the zero crossings in the table "
                      "are a straight line through the last two clean states and a parabola "
                      "through the last three, extrapolations, not a 3D threshold."]
    return "\n".join(lines) + "\n"


def write(data: dict) -> None:
    """The JSON and the CSV (one row per eigenvalue of every state)."""
    OUT.with_suffix(".json").write_text(json.dumps(data, indent=1) + "\n")
    with OUT.with_suffix(".csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["h", "h_core", "h_interface", "dofs", "g", "index", "eigenvalue", "kind",
                    "l", "degree", "radial", "rigid"])
        for m in data["meshes"]:
            for s in m["states"]:
                for i, e in enumerate(s.get("eigenvalues", [])):
                    w.writerow([m["h"], m["h_core"], m["h_interface"], m["dofs"], s["g"], i,
                                f"{e['eigenvalue']:.8e}", e["kind"], e["l"],
                                f"{e['degree']:.3f}",
                                f"{e['radial']:.3f}", f"{e['rigid']:.4f}"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--replot", action="store_true")
    args = ap.parse_args(argv)
    if args.replot:
        data = summarise(json.loads(OUT.with_suffix(".json").read_text()))
        write(data)
        print(markdown(data))
        return 0
    logging.getLogger().setLevel(logging.WARNING)
    from organoid.params import Params
    from organoid.sphere_stroh import sphere_threshold
    th = sphere_threshold(ALPHA_R, ALPHA_GAMMA)
    params = Params(ALPHA_R, ALPHA_GAMMA)
    gs = g_values(th.g_cr)
    data = {"alpha_R": ALPHA_R, "alpha_gamma": ALPHA_GAMMA, "element": "p2p0",
            "tissue": th.tissue.as_dict(), "g_values": gs, "nev": NEV,
            "stroh": {"g_cr": th.g_cr, "l_cr": th.l_cr,
                      "g_l": {str(k): v for k, v in th.g_l.items() if k <= 8}},
            "meshes": []}
    OUT.parent.mkdir(parents=True, exist_ok=True)
    for h, hc, hi in MESHES:
        data["meshes"].append(run_mesh(params, h, hc, hi, gs, lambda s: print(s, flush=True)))
        write(summarise(data))
    print(markdown(data))
    return 0


if __name__ == "__main__":
    sys.exit(main())
