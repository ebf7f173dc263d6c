"""The 3D check of the spherical organoid (docs/results/sphere.md, "A 3D check"): the radial
state on tetrahedral meshes of the ball (organoid.fem.ball3d, P2 / (P1 + P0)), followed in
g towards the spherical Stroh threshold, and the lowest Hessian eigenvalues at every g, with
their 2 l + 1 fold clusters (organoid.drivers.sphere3d).

    .venv/bin/python paper/sphere_3d_check.py [--replot] [--meshes K]

Writes paper/figures/sphere_3d_check.json (parameters, meshes, every state's eigenvalues,
clusters, inertia, timings, the zero crossing of the critical degree against Stroh) and
sphere_3d_check.csv (one row per eigenvalue); `markdown` formats the JSON for the docs
page (paper/update_readme.py).  --replot: the summary, the JSON and the CSV again from
the states in the JSON.  --meshes K: the first K meshes of MESHES only.

The claim checked: on the finest mesh the threshold of the symmetric problem, the zero of
the mean of the l_cr cluster (line and parabola, `mean_crossing`), lies within TOLERANCE of
the spherical Stroh g_cr.  The discrete radial path on an unstructured mesh is an
imperfect one (the mesh breaks the ball's symmetry), so it turns before the threshold
instead of crossing a bifurcation; where it turns (the zero of its lowest l_cr eigenvalue,
extrapolated over the distance in g that the summary reports, the path's end bracketed by
its last state and the g where Newton lost it after halving the step) is reported beside
the claim, with the cluster's splitting, mesh by mesh.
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
PRESSURE = "p1p0"
# the steps near the threshold are halved this often where Newton fails
HALVINGS = 4
# the tolerance of the claim (module docstring): two cells or fewer across the shell on
# the affordable meshes, so a per cent
TOLERANCE = 0.01
NEV = 30
# the degrees whose clusters the summary reports
DEGREES = (2, 3, 4)


def g_values(g_cr: float) -> list:
    """Coarse steps to 2.5 % below the Stroh threshold, then 0.01 up to 2 % past it."""
    gs = [1.1, 1.3, 1.4, 1.45]
    g = 0.975 * g_cr
    while g <= 1.02 * g_cr:
        gs.append(round(g, 4))
        g += 0.01
    return gs


def run_mesh(params, h, h_core, h_int, gs, log) -> dict:
    from organoid.drivers.sphere3d import build, clusters, radial_path
    t0 = time.perf_counter()
    ball = build(params, h, h_core, h_int, pressure=PRESSURE)
    setup = time.perf_counter() - t0
    out = {"h": h, "h_core": h_core, "h_interface": h_int, "cells": ball.bm.n_cells,
           "vertices": ball.bm.n_vertices, "dofs": ball.n_dofs,
           "pressure_dofs": ball.n_pressure_dofs, "setup_s": round(setup, 1), "states": []}
    log(f"mesh h={h} h_core={h_core} h_interface={h_int}: {out['cells']} cells, "
        f"{out['dofs']} dofs")
    for rec in radial_path(ball, gs, nev=NEV, halvings=HALVINGS):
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
    out["bracket"] = next((s["bracket"] for s in out["states"] if "bracket" in s), None)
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

        # the crossing through every state of the path: near the threshold the clusters
        # mix, but the lowest l_cr mode stays the lowest mode
        from organoid.fem.ball3d import Mode3D
        every = [s for s in m["states"] if s["status"] == "ok"]
        recs = [{"g": s["g"], "status": "ok",
                 "modes": [Mode3D(e["eigenvalue"], e["rigid"], e["degree"], e["radial"])
                           for e in s["eigenvalues"]]} for s in every]
        c = _against_stroh(crossing(recs, l_cr), data["stroh"]["g_cr"])
        def lowest(s):
            return min(e["eigenvalue"] for e in s["eigenvalues"] if e["kind"] != "rigid")
        last = every[-1]
        c["last_g"] = last["g"]
        c["last_lowest"] = lowest(last)
        if len(every) >= 2:
            c["falling"] = c["last_lowest"] < lowest(every[-2])
        c["stable_to"] = max((s["g"] for s in every if s["negative"] == 0), default=None)
        if c["kind"] == "extrapolated":
            c["distance"] = c["g"] - last["g"]
        m["crossing_l_cr"] = c
        m["mean_crossing_l_cr"] = mean_crossing(clean, l_cr, data["stroh"]["g_cr"])
    fine = data["meshes"][-1] if data["meshes"] else {}
    xm = fine.get("mean_crossing_l_cr", {})
    rels = [xm.get(k) for k in ("relative_to_stroh", "quadratic_relative_to_stroh")]
    data["claim"] = {"tolerance": TOLERANCE, "mesh": len(data["meshes"]) - 1,
                     "mean_relative_to_stroh": rels,
                     "turn_relative_to_stroh":
                         fine.get("crossing_l_cr", {}).get("relative_to_stroh"),
                     "within": None not in rels and max(map(abs, rels)) <= TOLERANCE}
    return data


def mean_crossing(clean: list, l: int, g_cr: float) -> dict:
    """The zero of the mean of the degree-l cluster (organoid.drivers.sphere3d.zero_crossing)
    through the states where the cluster holds its 2 l + 1 modes.  The mesh splits the
    cluster, and the path's own departure from the radial state splits it further near the
    threshold; to first order in the mesh's asymmetry the mean moves as the eigenvalue of
    the symmetric problem does."""
    from organoid.drivers.sphere3d import zero_crossing
    pts = [(s["g"], sum(v) / len(v)) for s in clean
           for v in [s["clusters"].get(f"poloidal_{l}", [])] if len(v) == 2 * l + 1]
    out = _against_stroh(zero_crossing(pts), g_cr)
    if out["kind"] == "extrapolated":
        out["distance"] = out["g"] - out["from"][1]
    return out


def _against_stroh(c: dict, g_cr: float) -> dict:
    """A zero_crossing record with its roots relative to the Stroh g_cr (None: no root)."""
    c["relative_to_stroh"] = c["g"] / g_cr - 1 if math.isfinite(c["g"]) else None
    if math.isfinite(c.get("g_quadratic", math.nan)):
        c["quadratic_relative_to_stroh"] = c["g_quadratic"] / g_cr - 1
    return c


def _mesh_name(m: dict) -> str:
    return f"{m['h']:g}, {m['h_core']:g}, {m['h_interface']:g}"


def _mean_cell(x: dict) -> str:
    if not math.isfinite(x.get("g", math.nan)):
        return f"{x.get('kind', '')} | "
    quad = x.get("quadratic_relative_to_stroh")
    how = (f"line from g = {x['from'][0]:g}, {x['from'][1]:g}; by {x['distance']:.4f}"
           if x["kind"] == "extrapolated" else
           f"between g = {x['bracket'][0]:g} and {x['bracket'][1]:g}")
    return (f"{x['g']:.4f} ({how})" + (f"; {x['g_quadratic']:.4f} (parabola)"
                                       if quad is not None else "")
            + f" | {100 * x['relative_to_stroh']:+.2f} %"
            + (f"; {100 * quad:+.2f} %" if quad is not None else ""))


def markdown(data: dict) -> str:
    """The docs block (paper/update_readme.py, block sphere_3d_check)."""
    st = data["stroh"]
    l = st["l_cr"]
    lines = [f"Generated by paper/sphere_3d_check.py (data sphere_3d_check.json). The ball "
             f"alpha_R = {data['alpha_R']:g}, alpha_gamma = {data['alpha_gamma']:g} on "
             f"tetrahedral meshes ({data['element']}, gmsh), neo-Hookean tissue, isotropic "
             f"growth. Spherical Stroh: g_cr = {st['g_cr']:.5f} at l_cr = {l} (next: "
             + ", ".join(f"g_{k} = {st['g_l'][str(k)]:.5f}" for k in DEGREES if k != l)
             + "). The lowest eigenvalues are those of H x = lambda M x, M the mass "
             "matrix of the displacement.", "",
             "| mesh (h shell, core, interface) | cells | dofs | stable to (inertia) | "
             "path ends (Newton lost it at) | rigid zeros (inertia) | poloidal clusters at "
             "the last clean g (l: count / 2 l + 1, eigenvalues min..max, spread / slope of "
             "the mean in g) | lowest l_cr eigenvalue = 0 at g | vs Stroh | mean of the l_cr "
             "cluster = 0 at g (clean states) | vs Stroh | wall |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for m in data["meshes"]:
        c = m.get("clusters_at_last_state", {})
        cl = f"at g = {c['g']:g}: " if "g" in c else ""
        cl += "; ".join(f"{k[2:]}: {c[k]['count']}/{c[k]['expected']}, "
                        f"{c[k]['min']:.4f}..{c[k]['max']:.4f}"
                        + (f" (spread {c[k]['g_splitting']:.1e} in g)"
                           if c[k].get("g_splitting") is not None else "")
                        for k in (f"l={d}" for d in DEGREES) if k in c)
        x = m.get("crossing_l_cr", {})
        gx = x.get("g", math.nan)
        rel = x.get("relative_to_stroh")
        end = f"{m['g_reached']}" + (f" ({m['bracket'][1]:g}, {m['stopped'].split(' (')[-1]}"
                                     if m.get("bracket") else f" ({m['stopped'] or 'end'})")
        how = x.get("kind", "")
        if how == "extrapolated":
            how += f" by {x['distance']:.4f} from g = {x['last_g']:g}, line"
        lines.append(
            f"| {_mesh_name(m)} | {m['cells']} | {m['dofs']} | {x.get('stable_to', '')} | "
            f"{end} | {c.get('rigid_count', '')} ({c.get('zero_by_inertia', '')}) | {cl} | "
            + (f"{gx:.4f} ({how})" if math.isfinite(gx) else how)
            + (f"; {x['g_quadratic']:.4f} (parabola)" if "quadratic_relative_to_stroh" in x
               else "")
            + f" | {'' if rel is None else f'{100 * rel:+.2f} %'}"
            + (f"; {100 * x['quadratic_relative_to_stroh']:+.2f} %"
               if "quadratic_relative_to_stroh" in x else "")
            + " | " + _mean_cell(m.get("mean_crossing_l_cr", {}))
            + f" | {m['wall_s']:.0f} s |")
    for m in data["meshes"]:
        fm = m.get("first_mixed_state")
        if fm:
            gl = st["g_l"].get(str(fm["l"]))
            lines += ["", f"Mesh {_mesh_name(m)}: at g = {fm['g']:g}, past the last state "
                          f"with clean clusters, the poloidal modes no longer group into "
                          f"2 l + 1; the lowest eigenvalue, {fm['lowest']:.4f}, is of degree "
                          f"{fm['l']}" + (f" (Stroh g_{fm['l']} = {gl:.5f})"
                                          if gl is not None else "") + "."]
    claim = data.get("claim", {})
    if data["meshes"] and claim.get("turn_relative_to_stroh") is not None:
        m = data["meshes"][-1]
        x = m["crossing_l_cr"]
        xm = m.get("mean_crossing_l_cr", {})
        if x["kind"] == "interpolated":
            where = (f"the lowest l_cr eigenvalue changes sign between g = "
                     f"{x['bracket'][0]:g} and {x['bracket'][1]:g}")
        else:
            where = (f"the radial path is stable (inertia) to g = {x['stable_to']:g} and "
                     f"ends at g = {m['g_reached']:g}, where its lowest eigenvalue is "
                     f"{x['last_lowest']:.4f}" + (" and falling" if x.get("falling") else "")
                     + f"; Newton loses it at g = {m['bracket'][1]:g}, and its lowest "
                     f"eigenvalue extrapolates to zero {x['distance']:.4f} further on"
                     if m.get("bracket") else "the path stops first")
        lines += ["", f"On the finest mesh ({_mesh_name(m)}) {where}: the discrete path "
                      f"turns at g = {x['g']:.4f}, "
                      f"{100 * claim['turn_relative_to_stroh']:+.2f} % from Stroh's "
                      f"threshold. The mesh breaks the ball's symmetry, so the discrete "
                      f"radial path is an imperfect one: it turns before the threshold, by "
                      f"an amount set by the asymmetry, instead of crossing a bifurcation."]
        if math.isfinite(xm.get("g", math.nan)):
            rels = [r for r in claim["mean_relative_to_stroh"] if r is not None]
            verdict = "within" if claim["within"] else "outside"
            lines += ["", f"The threshold of the symmetric problem is the zero of the mean "
                          f"of the l_cr cluster (the mesh's asymmetry moves the mean at "
                          f"second order only): from the states where the cluster holds its "
                          f"2 l + 1 modes it extrapolates to g = {xm['g']:.4f} (line)"
                          + (f" and {xm['g_quadratic']:.4f} (parabola)"
                             if "g_quadratic" in xm else "")
                          + ", " + " and ".join(f"{100 * r:+.2f} %" for r in rels)
                          + f" from Stroh's, {verdict} the stated tolerance of "
                            f"{100 * claim['tolerance']:g} %."]
        spl = [(mm["clusters_at_last_state"].get(f"l={l}", {}).get("g_splitting"),
                mm["crossing_l_cr"].get("relative_to_stroh"),
                mm.get("mean_crossing_l_cr", {}).get("relative_to_stroh"))
               for mm in data["meshes"] if "clusters_at_last_state" in mm]
        if len(spl) >= 2 and None not in [v for t in spl for v in t]:
            lines += ["", "Mesh by mesh: the splitting of the l_cr cluster as a spread in g "
                          + ", ".join(f"{a:.1e}" for a, _, _ in spl)
                          + "; the turn of the path " + ", ".join(f"{100 * b:+.2f} %"
                                                                for _, b, _ in spl)
                          + "; the zero of the cluster's mean (line) "
                          + ", ".join(f"{100 * c:+.2f} %" for _, _, c in spl) + "."]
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
    ap.add_argument("--meshes", type=int, default=len(MESHES),
                    help="run the first K meshes of MESHES")
    ap.add_argument("--mesh", type=int, metavar="K",
                    help="run mesh K of MESHES only, into PART/mesh_K.json (with --part)")
    ap.add_argument("--part", type=Path, metavar="DIR",
                    help="with --mesh: where the mesh's states go; alone: merge the parts "
                         "of DIR into the JSON")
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
    if not 1 <= args.meshes <= len(MESHES):
        ap.error(f"--meshes must lie in 1..{len(MESHES)}")
    if args.mesh is not None and (args.part is None or not 0 <= args.mesh < len(MESHES)):
        ap.error(f"--mesh K needs --part DIR and K in 0..{len(MESHES) - 1}")
    data = {"alpha_R": ALPHA_R, "alpha_gamma": ALPHA_GAMMA,
            "element": "P2 / (P1 + P0)" if PRESSURE == "p1p0" else "P2 / P0",
            "tissue": th.tissue.as_dict(), "g_values": gs, "nev": NEV,
            "pressure": PRESSURE, "halvings": HALVINGS,
            "stroh": {"g_cr": th.g_cr, "l_cr": th.l_cr,
                      "g_l": {str(k): v for k, v in th.g_l.items() if k <= 8}},
            "meshes": []}
    OUT.parent.mkdir(parents=True, exist_ok=True)
    if args.mesh is not None:
        args.part.mkdir(parents=True, exist_ok=True)
        m = run_mesh(params, *MESHES[args.mesh], gs, lambda s: print(s, flush=True))
        (args.part / f"mesh_{args.mesh}.json").write_text(json.dumps(m, indent=1) + "\n")
        return 0
    if args.part is not None:
        # the parts of the meshes run one by one, in the order of MESHES
        for k in range(args.meshes):
            f = args.part / f"mesh_{k}.json"
            if not f.exists():
                ap.error(f"{f} is missing: run --mesh {k} --part {args.part} first")
            data["meshes"].append(json.loads(f.read_text()))
        write(summarise(data))
        print(markdown(data))
        return 0
    for h, hc, hi in MESHES[:args.meshes]:
        data["meshes"].append(run_mesh(params, h, hc, hi, gs, lambda s: print(s, flush=True)))
        write(summarise(data))
    print(markdown(data))
    return 0


if __name__ == "__main__":
    sys.exit(main())
