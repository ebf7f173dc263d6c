"""Where the time goes: one post-buckling run (the README's `postbuckle --alpha-R 0.9
--alpha-gamma 0.5 --g-max 2.2`: arclength with stability at every state) and one FE-threshold
check (organoid.drivers.radial.check_threshold at (0.9, 0.5)), split into phases.

    python benchmarks/profile.py [--resolution coarse|default] [--only postbuckle|threshold]
                                 [--out out/bench/profile_<resolution>.json]

Phases are timed by wrapping the package's entry points from here (the solver code is not
changed): assembly (DOLFINx assemble_*), form compilation (FFCx JIT), corrector (Newton:
EquilibriumSolver.solve, ArclengthProblem.correct / solve_lam_fixed), tangent, inertia,
eigensolves (Stability.spectrum / eigenvectors) and event location (arclength._locate).  The
phases nest (an event's trial solves are corrector calls, every phase assembles): `excl` is a
phase's own time with the phases called inside it taken out, so the exclusive column adds up
to the wall time; `incl` is the time from entering to leaving.  Each phase is also a PETSc
log stage, so the MUMPS symbolic (MatLU/CholFctrSym) and numeric (MatLU/CholFctrNum)
factorisations, the triangular solves (MatSolve) and SLEPc's EPSSolve are given per phase
(PETSc.Log, what -log_view prints).  The measurement is written as JSON first, then printed.
Always exits 0 (a measurement, not a test).
"""
from __future__ import annotations

import argparse
import functools
import json
import logging
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# (phase, [(module path, attribute path)]): the calls timed as that phase
PHASES = [
    ("form compilation", [("dolfinx.jit", "ffcx_jit")]),
    ("assembly", [("dolfinx.fem.petsc", "assemble_matrix"),
                  ("dolfinx.fem.petsc", "assemble_vector"),
                  ("dolfinx.fem.petsc", "apply_lifting"),
                  ("dolfinx.fem", "assemble_scalar")]),
    ("corrector", [("organoid.numerics.newton", "EquilibriumSolver.solve"),
                   ("organoid.numerics.arclength", "ArclengthProblem.correct"),
                   ("organoid.numerics.arclength", "ArclengthProblem.solve_lam_fixed")]),
    ("tangent", [("organoid.numerics.arclength", "ArclengthProblem.tangent")]),
    ("inertia", [("organoid.numerics.stability", "Stability.inertia")]),
    ("eigensolve", [("organoid.numerics.stability", "Stability.spectrum"),
                    ("organoid.numerics.stability", "Stability.eigenvectors")]),
    ("event location", [("organoid.numerics.arclength", "_locate")]),
]
OTHER = "other"  # everything outside the phases: meshes, observables, output, Python
# PETSc events reported per phase (a factorisation is MatLU* for LU, MatChol* for Cholesky)
EVENTS = {"symbolic factorisation": ("MatLUFactorSym", "MatCholFctrSym"),
          "numeric factorisation": ("MatLUFactorNum", "MatCholFctrNum"),
          "triangular solves": ("MatSolve",),
          "EPSSolve": ("EPSSolve",)}


class Phases:
    """Wall time per phase, inclusive and exclusive, with a PETSc log stage per phase."""

    def __init__(self, PETSc):
        self.PETSc = PETSc
        self.stack = []  # [phase, wall start, cpu start, wall and cpu of inner phases]
        self.incl = {}
        self.excl = {}
        self.cpu = {}  # exclusive CPU time: the measure that a loaded machine disturbs least
        self.calls = {}
        self.stages = {p: PETSc.Log.Stage(f"organoid: {p}") for p, _ in PHASES}
        self._undo = []

    def wrap(self, phase, fn):
        @functools.wraps(fn)
        def timed(*a, **kw):
            if self.stack and self.stack[-1][0] == phase:  # recursion inside one phase
                return fn(*a, **kw)
            self.stages[phase].push()
            self.stack.append([phase, time.perf_counter(), time.process_time(), 0.0, 0.0])
            try:
                return fn(*a, **kw)
            finally:
                _, t0, c0, inner, inner_cpu = self.stack.pop()
                self.stages[phase].pop()
                dt, dc = time.perf_counter() - t0, time.process_time() - c0
                self.incl[phase] = self.incl.get(phase, 0.0) + dt
                self.excl[phase] = self.excl.get(phase, 0.0) + dt - inner
                self.cpu[phase] = self.cpu.get(phase, 0.0) + dc - inner_cpu
                self.calls[phase] = self.calls.get(phase, 0) + 1
                if self.stack:
                    self.stack[-1][3] += dt
                    self.stack[-1][4] += dc
        return timed

    def install(self):
        import importlib
        for phase, targets in PHASES:
            for mod_name, attr in targets:
                owner = importlib.import_module(mod_name)
                *path, name = attr.split(".")
                for p in path:
                    owner = getattr(owner, p)
                orig = owner.__dict__[name] if isinstance(owner, type) else getattr(owner, name)
                setattr(owner, name, self.wrap(phase, orig))
                self._undo.append((owner, name, orig))

    def uninstall(self):
        for owner, name, orig in reversed(self._undo):
            setattr(owner, name, orig)
        self._undo.clear()

    def events(self):
        """{phase: {event group: {count, time}}} from PETSc's log, 'other' = the main
        stage."""
        ids = {OTHER: 0, **{p: s.id for p, s in self.stages.items()}}
        out = {}
        for phase, sid in ids.items():
            groups = {}
            for label, names in EVENTS.items():
                c, t = 0, 0.0
                for n in names:
                    info = self.PETSc.Log.Event(n).getPerfInfo(sid)
                    c += int(info["count"])
                    t += float(info["time"])
                groups[label] = {"count": c, "time": t}
            out[phase] = groups
        return out


def measure(label, run, PETSc):
    """Run under the phase timers and a fresh PETSc log; the phase table of that run."""
    ph = Phases(PETSc)
    ph.install()
    cpu0, t0 = time.process_time(), time.perf_counter()
    try:
        extra = run() or {}
    finally:
        wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
        ph.uninstall()
    phases = {p: {"calls": ph.calls.get(p, 0), "incl": ph.incl.get(p, 0.0),
                  "excl": ph.excl.get(p, 0.0), "cpu_excl": ph.cpu.get(p, 0.0)}
              for p, _ in PHASES}
    phases[OTHER] = {"calls": 1, "incl": wall, "excl": wall - sum(ph.excl.values()),
                     "cpu_excl": cpu - sum(ph.cpu.values())}
    return {"case": label, "wall_s": wall, "cpu_s": cpu, "phases": phases,
            "petsc_events": ph.events(), **extra}


def postbuckle_run(resolution, out_dir):
    from organoid.cli import main as cli

    def run():
        argv = ["postbuckle", "--alpha-R", "0.9", "--alpha-gamma", "0.5", "--g-max", "2.2",
                "--resolution", resolution, "--no-progress", "--xdmf-every", "-1",
                "--out", str(out_dir)]
        code = cli(argv)
        info = json.loads((Path(out_dir) / "run.json").read_text())
        return {"command": "organoid " + " ".join(argv[:-2]), "exit_code": code,
                "status": info.get("status"), "dofs": info.get("dofs"),
                "states": sum(1 for _ in open(Path(out_dir) / "observables.csv")) - 1,
                "events": len(info.get("events", []))}
    return run


def threshold_run(resolution):
    from organoid.drivers.radial import check_threshold
    from organoid.params import Params

    def run():
        fe = check_threshold(Params(0.9, 0.5), resolution)
        return {"call": f"check_threshold(Params(0.9, 0.5), {resolution!r})",
                "g_cr_fe": fe.g_cr, "g_cr_stroh": fe.g_cr_stroh, "dofs": fe.n_dofs,
                "evaluations": fe.evaluations}
    return run


def print_table(r):
    print(f"\n{r['case']}: {r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} s CPU"
          + (f", {r['dofs']} dofs" if r.get("dofs") else "")
          + (f", {r['states']} states, {r['events']} events, {r['status']}"
             if "states" in r else "")
          + (f", g_cr FE {r['g_cr_fe']:.6f} (Stroh {r['g_cr_stroh']:.6f})"
             if "g_cr_fe" in r else ""))
    head = f"  {'phase':18s}{'calls':>7s}{'excl s':>9s}{'%':>6s}{'CPU s':>8s}{'incl s':>9s}"
    head += "".join(f"{k.split()[0][:8]:>10s}" for k in EVENTS)
    print(head)
    print(f"  {'':18s}{'':7s}{'':9s}{'':6s}{'':8s}{'':9s}" + "".join(
        f"{s:>10s}" for s in ("sym s(n)", "num s(n)", "solve s", "EPS s(n)")))
    for p, v in sorted(r["phases"].items(), key=lambda kv: -kv[1]["excl"]):
        ev = r["petsc_events"][p]
        cells = []
        for k in EVENTS:
            e = ev[k]
            if not e["count"]:
                cells.append(f"{'-':>10s}")
            elif k == "triangular solves":
                cells.append(f"{e['time']:>10.2f}")
            else:
                cells.append(f"{e['time']:>6.2f}({e['count']})".rjust(10))
        print(f"  {p:18s}{v['calls']:7d}{v['excl']:9.2f}{100 * v['excl'] / r['wall_s']:6.1f}"
              f"{v['cpu_excl']:8.2f}{v['incl']:9.2f}" + "".join(cells))
    tot = {k: sum(r["petsc_events"][p][k]["time"] for p in r["petsc_events"]) for k in EVENTS}
    print("  PETSc totals: " + ", ".join(f"{k} {v:.2f} s" for k, v in tot.items()))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", default="coarse", choices=("coarse", "default"),
                    help="mesh of both runs (default: coarse, ~1/4 of the default's time)")
    ap.add_argument("--only", choices=("postbuckle", "threshold"))
    ap.add_argument("--out", type=Path, help="JSON of the measurement "
                    "(default: out/bench/profile_<resolution>.json)")
    args = ap.parse_args(argv)
    logging.getLogger().setLevel(logging.WARNING)
    from organoid.fem.compat import PETSc
    PETSc.Log.begin()
    out = args.out or ROOT / "out" / "bench" / f"profile_{args.resolution}.json"
    res = {"resolution": args.resolution, "cpu_count": os.cpu_count(),
           "load_average_before": os.getloadavg()[0], "runs": []}
    with tempfile.TemporaryDirectory() as tmp:
        if args.only in (None, "threshold"):
            res["runs"].append(measure("FE-threshold check", threshold_run(args.resolution),
                                       PETSc))
        if args.only in (None, "postbuckle"):
            res["runs"].append(measure("post-buckling run", postbuckle_run(
                args.resolution, Path(tmp) / "postbuckle"), PETSc))
    res["load_average_after"] = os.getloadavg()[0]
    res["max_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1) + "\n")
    print(f"profile, {args.resolution} mesh ({res['cpu_count']} cores, load average "
          f"{res['load_average_before']:.2f} -> {res['load_average_after']:.2f}; "
          f"peak RSS {res['max_rss_mb']:.0f} MB); data in {out}")
    for r in res["runs"]:
        print_table(r)
    print("\n  excl: wall time in the phase itself (inner phases taken out; the column adds up "
          "to the wall time); CPU: the same in CPU time;\n  incl: with its inner phases; "
          "sym/num/solve/EPS: PETSc events (MUMPS symbolic and numeric factorisations, "
          "MatSolve,\n  SLEPc EPSSolve, which includes its MatSolves) while that phase was "
          "innermost, wall time (count)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
