"""Evidence table: FE threshold (SLEPc Hessian eigenvalue) vs the generalised Stroh threshold,
for tissues W(I1) and growth laws other than the paper's (docs/extensions.md).

Both sides are built from the same object: `OrganoidModel(Tissue(material, growth))` gives
the FE energy (organoid.fem.energy) and, through `.tissue`, the material's W1/W11 and the
growth stretches to organoid.stroh / organoid.base.

Writes paper/figures/crossval_extensions.csv (data, with the parameters) and .md:
  grid        Gent J_m in {3, 10, 1e6} with isotropic growth, neo-Hookean with tangential
              growth, Gent J_m = 10 with tangential growth, at alpha_R in {0.8, 0.9} x
              alpha_gamma in {0, 0.5, 1}: drivers.radial.check_threshold on the default polar
              mesh resolving the Stroh m_cr along Theta, element cr;
  radial      neo-Hookean with radial growth (Stroh: no root below g = 4): the smallest FE
              Hessian eigenvalue and the inertia at g = 1.5, 2, ..., 4 (or up to the
              admissible limit of the tissue), against the Stroh count of modes below g;
  refinement  for every grid point outside the 0.5 % band or with another FE wavenumber
              than Stroh's (flat or not): coarse vs default vs the Theta-doubled default
              mesh (build_mesh(resolve_mode=2 m_cr)).

Rows already in the CSV (same case, mesh and table) are reused, so an interrupted run resumes;
--replot only rewrites the .md from the CSV.  Usage (from the repository root; ~10-15 min of
CPU on the default mesh):

    .venv/bin/python paper/crossval_extensions.py [--replot] [--only grid|radial|refinement]
"""
from __future__ import annotations

import argparse
import logging
import math
import os
import time

import _common as C

HERE = os.path.dirname(os.path.abspath(__file__))
CSV = os.path.join(HERE, "figures", "crossval_extensions.csv")
MD = os.path.join(HERE, "figures", "crossval_extensions.md")

TOL = 5e-3        # |g_cr_fe / g_cr_stroh - 1| accepted
FLAT = 1e-4       # a neighbouring FE wavenumber counts if g^Stroh_{m_fe} / g_cr - 1 <= FLAT
RADIAL_G = (1.5, 2.0, 2.5, 3.0, 3.5, 4.0)
RADIAL_G_MAX = 4.0
RADIAL_M_MAX = 100  # Stroh modes counted along the radial path

COLUMNS = ("table", "material", "growth", "alpha_R", "alpha_gamma", "resolution",
           "resolve_mode", "n_theta", "n_dofs", "g", "g_cr_stroh", "m_cr_stroh", "loc_stroh",
           "g_cr_fe", "m_cr_fe", "loc_fe", "rel_diff", "g_stroh_of_m_fe", "flatness",
           "smallest_eigenvalue", "m_smallest", "smallest_eigenvalue_m2", "m_smallest_m2", "unstable_fe", "unstable_stroh", "polished",
           "verdict", "evaluations", "seconds", "cpu_seconds")

ALPHA_R = (0.8, 0.9)
ALPHA_GAMMA = (0.0, 0.5, 1.0)
# (material key, growth key): the grid of check_threshold points
GRID_CASES = [("gent(J_m=3)", "isotropic"), ("gent(J_m=10)", "isotropic"),
              ("gent(J_m=1e+06)", "isotropic"), ("neo-hookean", "tangential"),
              ("gent(J_m=10)", "tangential")]
RADIAL_CASES = [("neo-hookean", "radial")]


def material(key):
    from organoid.materials import Gent, NeoHookean
    table = {"neo-hookean": NeoHookean(), "gent(J_m=3)": Gent(3.0),
             "gent(J_m=10)": Gent(10.0), "gent(J_m=1e+06)": Gent(1e6)}
    mat = table[key]
    assert mat.describe() == key, (mat.describe(), key)
    return mat


def model_of(mkey, gkey):
    from organoid.fem.energy import OrganoidModel
    from organoid.materials import make_growth
    from organoid.tissue import Tissue
    return OrganoidModel(Tissue(material(mkey), make_growth(gkey)))


def _key(r):
    g = r.get("g", "")
    return (r["table"], r["material"], r["growth"], float(r["alpha_R"]),
            float(r["alpha_gamma"]), r["resolution"], str(r.get("resolve_mode", "")),
            "" if g in ("", None) else float(g))


def load():
    return C.load_keyed_rows(CSV, _key)


def save(rows):
    C.save_keyed_rows(CSV, rows, COLUMNS)


def verdict(rel, m_fe, m_stroh, flat):
    if not (abs(rel) < TOL):
        return "NO (threshold)"
    if m_fe == m_stroh:
        return "yes"
    if flat <= FLAT:
        return "yes (neighbouring m, flat)"
    return "NO (wavenumber)"


def measure(table, mkey, gkey, aR, ag, resolution="default", theta="m_cr"):
    """One FE threshold.  theta: "m_cr" (check_threshold as a user gets it: the mesh resolves
    the Stroh m_cr along Theta) or "2m_cr" (Theta-doubled)."""
    from organoid.drivers.radial import check_threshold, make_problem
    from organoid.fem import mesh as fem_mesh
    from organoid.params import Params
    from organoid.stroh import critical_mode, critical_threshold
    model = model_of(mkey, gkey)
    params = Params(aR, ag)
    th = critical_threshold(aR, ag, tissue=model.tissue)
    resolve = th.m_cr if theta == "m_cr" else 2 * th.m_cr
    t0, c0 = time.perf_counter(), time.process_time()
    from organoid.numerics.stability import StabilityError
    problem = make_problem(params, resolution, resolve_mode=resolve, model=model)
    try:
        fe = check_threshold(params, resolution, problem=problem, model=model)
    except StabilityError as exc:  # recorded, not hidden: a finding of the table
        sec, cpu = time.perf_counter() - t0, time.process_time() - c0
        return {"table": table, "material": mkey, "growth": gkey, "alpha_R": aR,
                "alpha_gamma": ag, "resolution": resolution, "resolve_mode": resolve,
                "n_theta": fem_mesh.theta_cells(resolution, resolve),
                "n_dofs": problem.disc.n_dofs, "g": "", "g_cr_stroh": th.g_cr,
                "m_cr_stroh": th.m_cr, "loc_stroh": critical_mode(th).localisation,
                "g_cr_fe": "", "m_cr_fe": "", "loc_fe": "", "rel_diff": "", "flatness": "",
                "g_stroh_of_m_fe": "", "evaluations": "",
                "verdict": f"{type(exc).__name__}: {exc}", "seconds": round(sec, 1),
                "cpu_seconds": round(cpu, 1)}
    finally:
        problem.destroy()
    sec, cpu = time.perf_counter() - t0, time.process_time() - c0
    g_mfe = th.g_m.get(fe.m_cr, math.nan)
    flat = g_mfe / th.g_cr - 1
    return {"table": table, "material": mkey, "growth": gkey, "alpha_R": aR,
            "alpha_gamma": ag, "resolution": resolution, "resolve_mode": resolve,
            "n_theta": fem_mesh.theta_cells(resolution, resolve), "n_dofs": fe.n_dofs,
            "g": "", "g_cr_stroh": th.g_cr, "m_cr_stroh": th.m_cr,
            "loc_stroh": critical_mode(th).localisation, "g_cr_fe": fe.g_cr,
            "m_cr_fe": fe.m_cr, "loc_fe": fe.localisation, "rel_diff": fe.rel_diff,
            "g_stroh_of_m_fe": g_mfe, "flatness": flat,
            "verdict": verdict(fe.rel_diff, fe.m_cr, th.m_cr, flat),
            "evaluations": fe.evaluations, "seconds": round(sec, 1),
            "cpu_seconds": round(cpu, 1)}


def measure_radial(mkey, gkey, aR, ag, resolution="default", on_row=None):
    """The radial path of a growth law without a Stroh root: per g, the smallest Hessian
    eigenvalue (with its wavenumber) and the unstable directions of the inertia, against
    the Stroh count of modes 2..RADIAL_M_MAX with g_m < g."""
    from organoid.base import admissible_g_max
    from organoid.drivers.radial import make_problem, stroh_count, stroh_table
    from organoid.fem import mesh as fem_mesh
    from organoid.params import Params
    from organoid.stroh import NoRootError, critical_threshold
    model = model_of(mkey, gkey)
    params = Params(aR, ag)
    try:
        th = critical_threshold(aR, ag, g_max=RADIAL_G_MAX, tissue=model.tissue)
        raise RuntimeError(f"{mkey}, {gkey} growth at ({aR}, {ag}): Stroh root "
                           f"g_cr = {th.g_cr} below g = {RADIAL_G_MAX}; not a no-root case")
    except NoRootError:
        pass
    g_top, _ = admissible_g_max(params, RADIAL_G_MAX, tissue=model.tissue)
    gs = [g for g in RADIAL_G if g <= g_top * (1 + 1e-12)]
    g_m = stroh_table(params, m_max=RADIAL_M_MAX, g_max=g_top, model=model)
    problem = make_problem(params, resolution, model=model)
    rows = []
    try:
        for g in gs:
            t0, c0 = time.perf_counter(), time.process_time()
            problem.at(g)
            spec = problem.spectrum()
            ine = problem.inertia()
            low = spec.smallest
            # m = 1 (a near-rigid shift of the lumen) is insensitive to surface tension; the
            # lowest m >= 2 pair shows alpha_gamma
            low2 = next((p for p in spec.pairs if p.m >= 2), None)
            row = {"table": "radial", "material": mkey, "growth": gkey, "alpha_R": aR,
                   "alpha_gamma": ag, "resolution": resolution, "resolve_mode": "",
                   "n_theta": fem_mesh.theta_cells(resolution), "n_dofs": problem.disc.n_dofs,
                   "g": g, "smallest_eigenvalue": low.eigenvalue, "m_smallest": low.m,
                   "smallest_eigenvalue_m2": "" if low2 is None else low2.eigenvalue,
                   "m_smallest_m2": "" if low2 is None else low2.m,
                   "unstable_fe": ine.unstable, "unstable_stroh": stroh_count(g_m, g),
                   "polished": int(problem.polished),
                   "verdict": "yes" if (ine.unstable == 0 and low.eigenvalue > 0
                                        and stroh_count(g_m, g) == 0) else "NO",
                   "seconds": round(time.perf_counter() - t0, 1),
                   "cpu_seconds": round(time.process_time() - c0, 1)}
            rows.append(row)
            if on_row is not None:
                on_row(row)
    finally:
        problem.destroy()
    return rows


def _f(x, fmt):
    try:
        return format(float(x), fmt)
    except (TypeError, ValueError):
        return str(x)


def _label(mkey):
    return {"gent(J_m=1e+06)": "Gent J_m = 1e6", "gent(J_m=10)": "Gent J_m = 10",
            "gent(J_m=3)": "Gent J_m = 3", "neo-hookean": "neo-Hookean"}.get(mkey, mkey)


def _order(r):
    mats = [m for m, _ in GRID_CASES + RADIAL_CASES]
    cases = GRID_CASES + RADIAL_CASES
    c = (r["material"], r["growth"])
    return (cases.index(c) if c in cases else len(cases), mats.index(r["material"])
            if r["material"] in mats else 0, float(r["alpha_R"]), float(r["alpha_gamma"]),
            int(r["n_dofs"] or 0))


def write_md(rows):
    grid = sorted((r for r in rows.values() if r["table"] == "grid"), key=_order)
    radial = [r for r in rows.values() if r["table"] == "radial"]
    refine = sorted((r for r in rows.values() if r["table"] == "refinement"), key=_order)
    lines = [
        "# Extensions: FE Hessian threshold vs the generalised Stroh threshold", "",
        "The same `OrganoidModel(Tissue(material, growth))` gives the FE energy and "
        "(`.tissue`) the W1/W11 and growth stretches of organoid.stroh.  g_cr FE: root in g of the "
        "smallest eigenvalue of the Hessian on the incompressible subspace at the polished "
        "radial state (drivers.radial.check_threshold: SLEPc shift-invert + MUMPS, default "
        "polar mesh resolving the Stroh m_cr along Theta with 8 cells per wavelength, "
        "element cr); g_cr Stroh: organoid.stroh.critical_threshold.  flatness = "
        f"g^Stroh_(m FE) / g_cr - 1.  Accepted ('ok'): |rel diff| < {100 * TOL:g} % and the "
        f"same m, or a neighbouring m where the Stroh table is flat (flatness <= {FLAT:g}).  "
        "Radial growth: Stroh has no root below g = 4; the FE check is the smallest Hessian "
        "eigenvalue and the inertia (unstable directions) along the radial path.  CPU s: "
        "process time of the FE part on a shared 2-core machine.  Generated by "
        "paper/crossval_extensions.py.", ""]
    if grid or radial:
        lines += ["## Grid", "",
                  "| material | growth | alpha_R | alpha_gamma | mesh | n_theta | dofs | "
                  "g_cr Stroh | m | loc | g_cr FE | m | loc | rel diff | flatness | ok | "
                  "CPU s |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in grid:
            lines.append(
                f"| {_label(r['material'])} | {r['growth']} | {r['alpha_R']} | "
                f"{r['alpha_gamma']} | polar {r['resolution']} | {r['n_theta']} | "
                f"{r['n_dofs']} | {_f(r['g_cr_stroh'], '.6f')} | {r['m_cr_stroh']} | "
                f"{r['loc_stroh']} | {_f(r['g_cr_fe'], '.6f')} | {r['m_cr_fe']} | "
                f"{r['loc_fe']} | {_f(r['rel_diff'], '+.2e')} | {_f(r['flatness'], '.1e')} | "
                f"{r['verdict']} | {r['cpu_seconds']} |")
        groups = {}
        for r in radial:
            groups.setdefault((r["material"], r["growth"], float(r["alpha_R"]),
                               float(r["alpha_gamma"]), r["resolution"]), []).append(r)
        for (mk, gk, aR, ag, res), rs in sorted(groups.items(), key=lambda kv: _order(
                kv[1][0])):
            rs.sort(key=lambda r: float(r["g"]))
            ok = all(r["verdict"] == "yes" for r in rs)
            stable_to = max(float(r["g"]) for r in rs) if ok else "n/a"
            lam = min(float(r["smallest_eigenvalue"]) for r in rs)
            lines.append(
                f"| {_label(mk)} | {gk} | {aR:g} | {ag:g} | polar {res} | {rs[0]['n_theta']} | "
                f"{rs[0]['n_dofs']} | no root below g = {RADIAL_G_MAX:g} (Stroh) | - | - | "
                f"stable to g = {stable_to} (FE: min eigenvalue {lam:.3g}, 0 unstable "
                f"directions at g = {', '.join(_f(r['g'], 'g') for r in rs)}) | - | - | - | - | "
                f"{'yes' if ok else 'NO'} | "
                f"{sum(float(r['cpu_seconds']) for r in rs):.1f} |")
        lines.append("")
    if radial:
        lines += ["## Radial growth: the radial path", "",
                  f"Smallest Hessian eigenvalue (mass-normalised, with the wavenumber of its "
                  f"eigenvector; the m = 1 pair is a near-rigid shift that surface tension "
                  f"does not see, so the lowest m >= 2 pair is listed too) and unstable "
                  f"directions of the inertia (FE), against the Stroh modes "
                  f"m = 2..{RADIAL_M_MAX} with g_m < g.", "",
                  "| material | growth | alpha_R | alpha_gamma | g | smallest eigenvalue | m | "
                  "lowest with m >= 2 | m | unstable FE | Stroh modes below g | CPU s |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in sorted(radial, key=lambda r: (_order(r), float(r["g"]))):
            lines.append(f"| {_label(r['material'])} | {r['growth']} | {r['alpha_R']} | "
                         f"{r['alpha_gamma']} | {_f(r['g'], 'g')} | "
                         f"{_f(r['smallest_eigenvalue'], '.4f')} | {r['m_smallest']} | "
                         f"{_f(r.get('smallest_eigenvalue_m2', ''), '.4f')} | "
                         f"{r.get('m_smallest_m2', '')} | "
                         f"{r['unstable_fe']} | {r['unstable_stroh']} | {r['cpu_seconds']} |")
        lines.append("")
    if refine:
        lines += ["## Refinement of the points outside the band or with another m", "",
                  "coarse and default: Theta resolving the Stroh m_cr (resolve_mode = m_cr); "
                  "default, resolve_mode = 2 m_cr: Theta doubled.", "",
                  "| material | growth | alpha_R | alpha_gamma | mesh | resolve_mode | n_theta | "
                  "dofs | g_cr Stroh | m | g_cr FE | m | loc | rel diff | flatness | CPU s | note |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in refine:
            lines.append(
                f"| {_label(r['material'])} | {r['growth']} | {r['alpha_R']} | "
                f"{r['alpha_gamma']} | polar {r['resolution']} | {r['resolve_mode']} | "
                f"{r['n_theta']} | {r['n_dofs']} | {_f(r['g_cr_stroh'], '.6f')} | "
                f"{r['m_cr_stroh']} | {_f(r['g_cr_fe'], '.6f')} | {r['m_cr_fe']} | "
                f"{r['loc_fe']} | {_f(r['rel_diff'], '+.2e')} | {_f(r['flatness'], '.1e')} | "
                f"{r['cpu_seconds']} |" + (f" {r['verdict']} |" if not r["g_cr_fe"] else " |"))
        if any(r["verdict"].startswith("SpuriousModeError") for r in refine):
            lines += ["", "SpuriousModeError: check_threshold refused the mesh because the "
                      "inertia already shows unstable directions below the bracket.  On the "
                      "coarse Theta-resolved mesh they are interface modes m ~ 73-142, far "
                      "below their Stroh g_m (a diagnostic run, not in the CSV): refining Theta "
                      "beyond what the radial cells at the interface resolve (an interface mode "
                      "decays over ~ r_i / m) lets the discrete problem admit spurious soft "
                      "high-m interface modes; the Theta-doubled default mesh (584 cells along "
                      "Theta, radial layout unchanged) is refused in the same way.  So the Theta-doubling check of this point needs radial "
                      "refinement as well (not run: ~7e5 dofs)."]
        lines.append("")
    with open(MD, "w") as fh:
        fh.write("\n".join(lines))


def main(argv=None):
    logging.getLogger().setLevel(logging.WARNING)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--replot", action="store_true", help="only rewrite the .md from the CSV")
    ap.add_argument("--only", choices=("grid", "radial", "refinement"))
    ap.add_argument("--cases", default="",
                    help="comma-separated 'material/growth' keys to restrict the grid to")
    args = ap.parse_args(argv)
    rows = load()
    if args.replot:
        write_md(rows)
        return 0
    from mpi4py import MPI
    rank0 = MPI.COMM_WORLD.rank == 0
    cases = GRID_CASES
    if args.cases:
        want = set(args.cases.split(","))
        cases = [c for c in GRID_CASES if "/".join(c) in want]

    def store(r):
        r = {k: ("" if v is None else str(v)) for k, v in r.items()}
        rows[_key(r)] = r
        if rank0:
            save(rows)
            write_md(rows)

    if args.only in (None, "grid"):
        for mkey, gkey in cases:
            for aR in ALPHA_R:
                for ag in ALPHA_GAMMA:
                    if any(k[:5] == ("grid", mkey, gkey, aR, ag) for k in rows):
                        continue
                    r = measure("grid", mkey, gkey, aR, ag)
                    store(r)
                    if rank0:
                        print(f"grid {mkey} {gkey} ({aR}, {ag}): g_fe={r['g_cr_fe']:.6f} "
                              f"m={r['m_cr_fe']} g_stroh={r['g_cr_stroh']:.6f} "
                              f"m={r['m_cr_stroh']} rel={r['rel_diff']:+.3e} {r['verdict']} "
                              f"({r['cpu_seconds']} s CPU)", flush=True)
    if args.only in (None, "radial"):
        for mkey, gkey in RADIAL_CASES:
            for aR in ALPHA_R:
                for ag in ALPHA_GAMMA:
                    if any(k[:5] == ("radial", mkey, gkey, aR, ag) for k in rows):
                        continue
                    rs = measure_radial(mkey, gkey, aR, ag)
                    for r in rs:
                        store(r)
                    if rank0:
                        print(f"radial {mkey} {gkey} ({aR}, {ag}): " + ", ".join(
                            f"g={r['g']} lam={r['smallest_eigenvalue']:.4f} (m={r['m_smallest']})"
                            f" unstable={r['unstable_fe']}/{r['unstable_stroh']}" for r in rs),
                            flush=True)
    if args.only in (None, "refinement"):
        # outside the band, or accepted only through the flatness of the Stroh table
        bad = [r for r in rows.values() if r["table"] == "grid" and r["verdict"] != "yes"]
        for b in bad:
            mkey, gkey = b["material"], b["growth"]
            aR, ag = float(b["alpha_R"]), float(b["alpha_gamma"])
            for res, theta in (("coarse", "m_cr"), ("default", "m_cr"), ("default", "2m_cr")):
                m = int(b["m_cr_stroh"])
                resolve = m if theta == "m_cr" else 2 * m
                key = ("refinement", mkey, gkey, aR, ag, res, str(resolve), "")
                if key in rows:
                    continue
                if res == "default" and theta == "m_cr":   # the grid row itself
                    store({**b, "table": "refinement"})
                    continue
                r = measure("refinement", mkey, gkey, aR, ag, res, theta)
                store(r)
                if rank0:
                    print(f"refinement {mkey} {gkey} ({aR}, {ag}) {res} resolve={resolve}: "
                          f"g_fe={r['g_cr_fe']} m={r['m_cr_fe']} rel={r['rel_diff']} "
                          f"{r['verdict']} ({r['cpu_seconds']} s CPU)", flush=True)
    if rank0:
        save(rows)
        write_md(rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
