"""The speed targets of the package, one table: each target's measured figure next to it
with a pass/miss mark (not a test: always exits 0).

    python benchmarks/targets.py [--quick | --only NAME ...] [--resolution default|coarse]
                                 [--baseline DIR] [--read] [--out out/bench/targets.json]

Targets (2 cores):

  stroh        one Stroh threshold, critical_threshold(0.9, 0.5, m_max=60) (m = 2..60,
               g_m to 1e-8): median of 5 after a warm-up              <= 0.1 s    quick
  threshold    `organoid check-threshold --alpha-R 0.9 --alpha-gamma 0.5`, default mesh
               (mesh, forms, FE threshold bracketed around Stroh's)   <= 10 s     quick
  map          the 50 x 50 phase map (organoid.phasemap, 2 jobs)      <= 120 s
  postbuckle   the README's `organoid postbuckle --alpha-R 0.9 --alpha-gamma 0.5
               --g-max 2.2` (arclength, stability at every state), default mesh, as
               docs/getting-started.md runs it on 2 cores: `mpirun -n 2 organoid
               postbuckle ...`; the events are checked against the serial run's
                                                                      <= 120 s
  postbuckle-serial  the same on one rank (one core): reported beside it, no target
  arclength    arclength at (0.9, 0) from g = 1 past the fold with stability, default
               mesh (benchmarks/beyond.py's run)                     <= 120 s
  figures      `make figures-linear figures-postbuckling` from a clean clone (its
               caches deleted: a fresh clone, every job forced)       <= 180 s

Each target runs in a process of its own (this script with --worker NAME), so that one
target's PETSc state or caches do not reach another.  --baseline DIR runs every selected
target a second time with the package of DIR (a checkout of the code to compare with, e.g.
the main branch) in the same conditions, one after the other, and prints new/old ratios:
on a shared machine the ratio is the steadier figure.  --resolution coarse measures the FE
targets on the coarse mesh (a smoke check: the targets are for the default mesh, and the
table says so).  Results go to --out (JSON, merged with the targets not run this time,
which keep their date); --read prints that file's table without running anything.  The
wall time decides pass/miss; the CPU time of the measured process (and its children; for
the stroh target the median CPU time of one call) and the machine's load average are
printed alongside, because other jobs inflate wall times.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable

# name: (target in s, what, quick, FE target measured on the chosen mesh)
TARGETS = {
    "stroh": (0.1, "one Stroh threshold (m = 2..60, 1e-8)", True, False),
    "threshold": (10.0, "check-threshold (0.9, 0.5)", True, True),
    "map": (120.0, "50 x 50 phase map, 2 jobs", False, False),
    "postbuckle": (120.0, "README postbuckle (0.9, 0.5), 2 ranks", False, True),
    "postbuckle-serial": (None, "README postbuckle (0.9, 0.5), 1 rank", False, True),
    "arclength": (120.0, "arclength (0.9, 0) past the fold, stability", False, True),
    "figures": (180.0, "figures-linear + figures-postbuckling, clean", False, False),
}


def _cpu_all() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


# ----------------------------------------------------------------------------------------
# The measurements (run in the worker process)
# ----------------------------------------------------------------------------------------
def measure_stroh(resolution):
    from organoid.stroh import critical_threshold
    critical_threshold(0.9, 0.5, m_max=60)  # warm-up: imports, caches
    times, cpu = [], []
    for _ in range(5):
        t, c = time.perf_counter(), time.process_time()
        th = critical_threshold(0.9, 0.5, m_max=60)
        times.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    # the CPU figure of this target is that of one call (median), not of the worker
    return statistics.median(times), {"g_cr": th.g_cr, "m_cr": th.m_cr,
                                      "min_s": min(times), "max_s": max(times),
                                      "cpu_s": statistics.median(cpu)}


def measure_threshold(resolution):
    import contextlib
    import io

    from organoid.cli import main
    buf = io.StringIO()
    t = time.perf_counter()
    with contextlib.redirect_stdout(buf):
        rc = main(["check-threshold", "--alpha-R", "0.9", "--alpha-gamma", "0.5",
                   "--resolution", resolution, "--json"])
    wall = time.perf_counter() - t
    try:
        info = json.loads(buf.getvalue().strip().splitlines()[-1])
    except (ValueError, IndexError):
        info = {"output": buf.getvalue()[-300:]}
    keep = {k: info[k] for k in ("g_cr_fe", "g_cr_stroh", "n_dofs", "evaluations") if k in info}
    return wall, {"exit_code": rc, **keep}


def measure_map(resolution):
    from organoid.phasemap import phase_map
    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        phase_map((0.7, 0.97), 50, (0.0, 2.0), 50, out=d, jobs=2, progress=False)
        return time.perf_counter() - t, {}


def _run_summary(out: Path) -> dict:
    info = json.loads((out / "run.json").read_text())
    ev = info.get("events", [])
    return {"status": info.get("status"), "dofs": info.get("dofs"),
            "states": info.get("steps", 0) + 1, "events": len(ev),
            "event_g": [[e["type"], round(e["g"], 7)] for e in ev]}


POSTBUCKLE = ["postbuckle", "--alpha-R", "0.9", "--alpha-gamma", "0.5", "--g-max", "2.2",
              "--xdmf-every", "-1", "--no-progress"]


def measure_postbuckle_serial(resolution):
    from organoid.cli import main
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "run"
        t = time.perf_counter()
        rc = main(POSTBUCKLE + ["--resolution", resolution, "--out", str(out)])
        wall = time.perf_counter() - t
        return wall, {"exit_code": rc, **_run_summary(out)}


def measure_postbuckle(resolution):
    """The example on 2 MPI ranks (organoid.mpilaunch's mpirun command line)."""
    from organoid.mpilaunch import mpirun_command
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "run"
        cmd = mpirun_command("mpirun", 2, POSTBUCKLE + ["--resolution", resolution,
                                                      "--out", str(out)])
        t = time.perf_counter()
        p = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t
        extra = {"exit_code": p.returncode, "command": " ".join(cmd[:-2])}  # without --out
        if p.returncode == 0:
            extra.update(_run_summary(out))
        else:
            extra["tail"] = p.stderr.strip().splitlines()[-3:]
        return wall, extra


def measure_arclength(resolution):
    from organoid.drivers.config import (ContinuationConfig, MeshConfig, OutputConfig,
                                         PostbuckleConfig)
    from organoid.drivers.postbuckle import postbuckle
    from organoid.params import Params
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "run"
        t = time.perf_counter()
        postbuckle(PostbuckleConfig(
            params=Params(0.9, 0.0), g_max=3.0, mesh=MeshConfig(resolution=resolution),
            continuation=ContinuationConfig(method="arclength", stop_delta_r=0.15,
                                            fold_return=0.01, max_steps=400),
            output=OutputConfig(out=out, xdmf_every=-1, progress=False)))
        wall = time.perf_counter() - t
        return wall, _run_summary(out)


def measure_figures(resolution):
    """A fresh clone of the committed tree; the workflow's linear and post-buckling
    targets forced (every job run, nothing taken from a cache)."""
    with tempfile.TemporaryDirectory() as d:
        clone = Path(d) / "clone"
        subprocess.run(["git", "clone", "-q", "--no-hardlinks", str(ROOT), str(clone)],
                       check=True)
        # the targets before --config (which takes the words after it): the profile's
        # options are appended to the command line, so nothing may end the options here
        cmd = ["snakemake", "--profile", "workflow/profiles/local", "-j", "2", "--forceall",
               "linear", "postbuckling", "--config", f"python={PY}"]
        t = time.perf_counter()
        p = subprocess.run(cmd, cwd=clone, capture_output=True, text=True)
        wall = time.perf_counter() - t
        return wall, {"exit_code": p.returncode, "command": " ".join(cmd),
                      "tail": p.stderr.strip().splitlines()[-3:]}


MEASURE = {"stroh": measure_stroh, "threshold": measure_threshold, "map": measure_map,
           "postbuckle": measure_postbuckle, "postbuckle-serial": measure_postbuckle_serial,
           "arclength": measure_arclength,
           "figures": measure_figures}


def blas_library() -> str:
    """The BLAS this process has loaded (Debian's libblas.so.3 alternative resolved), or
    "" if none is mapped: the figures depend on it (MUMPS' dense kernels)."""
    try:
        maps = Path("/proc/self/maps").read_text().splitlines()
    except OSError:
        return ""
    libs = {line.split()[-1] for line in maps if "blas" in line.rsplit("/", 1)[-1]}
    return ", ".join(sorted(os.path.realpath(p) for p in libs))


def worker(name: str, resolution: str, out: Path) -> int:
    import logging
    logging.getLogger().setLevel(logging.WARNING)
    c0 = _cpu_all()
    load0 = os.getloadavg()[0]
    try:
        wall, extra = MEASURE[name](resolution)
        res = {"wall_s": wall, **extra}
    except Exception as e:  # a measurement that fails is reported, not raised
        res = {"wall_s": None, "error": f"{type(e).__name__}: {e}"}
    res.setdefault("cpu_s", _cpu_all() - c0)
    res.update(load_before=load0, load_after=os.getloadavg()[0], blas=blas_library())
    out.write_text(json.dumps(res))
    return 0


# ----------------------------------------------------------------------------------------
# The table
# ----------------------------------------------------------------------------------------
def run_target(name: str, resolution: str, code: Path) -> dict:
    with tempfile.TemporaryDirectory() as d:
        res_file = Path(d) / "result.json"
        env = {k: v for k, v in os.environ.items()
               if not k.startswith(("OMPI_", "PMIX_", "PMI_"))}
        env.update(PYTHONPATH=str(code), ORGANOID_PROGRESS="0")
        p = subprocess.run([PY, str(Path(__file__).resolve()), "--worker", name,
                            "--resolution", resolution, "--result", str(res_file)],
                           cwd=code, env=env, capture_output=True, text=True)
        if not res_file.is_file():
            return {"wall_s": None, "error": f"worker exit {p.returncode}: "
                                             f"{p.stderr.strip()[-300:]}"}
        return json.loads(res_file.read_text())


def verdict(name: str, r: dict) -> str:
    wall = r.get("wall_s")
    if wall is None:
        return "ERROR"
    if r.get("resolution", "default") != "default" and TARGETS[name][3]:
        return "n/a (coarse)"
    if r.get("exit_code", 0) not in (0, None):
        return "MISS (failed)"
    if TARGETS[name][0] is None:
        return "reported"
    return "PASS" if wall <= TARGETS[name][0] else "MISS"


def _target(target) -> str:
    return f"{'-':>8s}" if target is None else f"{target:>7.4g}s"


def print_table(results: dict):
    print(f"{'target':17s} {'what':46s} {'measured':>9s} {'target':>8s}  {'mark':13s}"
          f" {'CPU s':>7s} {'load':>9s}  {'baseline':>9s} {'new/old':>7s} {'CPU n/o':>7s}"
          f"  measured at")
    for name, (target, what, _, fe) in TARGETS.items():
        r = results.get(name)
        if r is None:
            print(f"{name:17s} {what:46s} {'-':>9s} {_target(target)}  {'not run':13s}")
            continue
        wall = r.get("wall_s")
        meas = f"{wall:8.3g}s" if wall is not None else f"{'-':>9s}"
        base = r.get("baseline", {}).get("wall_s")
        ratio = f"{wall / base:7.2f}" if (wall and base) else f"{'':7s}"
        bcpu, cpu = r.get("baseline", {}).get("cpu_s"), r.get("cpu_s")
        cratio = f"{cpu / bcpu:7.2f}" if (wall and base and cpu and bcpu) else f"{'':7s}"
        bs = f"{base:8.3g}s" if base else f"{'':9s}"
        mesh = f" [{r.get('resolution')}]" if fe else ""
        load = f"{r.get('load_before', 0):.1f}-{r.get('load_after', 0):.1f}"
        print(f"{name:17s} {(what + mesh)[:46]:46s} {meas} {_target(target)}  "
              f"{verdict(name, r):13s} {cpu if cpu is None else round(cpu, 1)!s:>7s} "
              f"{load:>9s}  {bs} {ratio} {cratio}  {r.get('date', '')}")
        if r.get("error"):
            print(f"{'':17s} error: {r['error']}")
    print("\nPASS/MISS on wall time on this machine (other jobs inflate it: see CPU and "
          "load); new/old: wall time against --baseline in the same run, CPU n/o: CPU "
          "time (the\nmeasured process and its children; the steadier ratio on a loaded "
          "machine)")
    a, b = (results.get(k, {}).get("event_g") for k in ("postbuckle", "postbuckle-serial"))
    if a is not None and b is not None:
        same = len(a) == len(b) and all(x[0] == y[0] and abs(x[1] - y[1]) <= 1e-6
                                        for x, y in zip(a, b))
        print(f"postbuckle on 2 ranks and on 1: {len(a)} and {len(b)} events, "
              + ("the same types and g (to 1e-6)" if same else "NOT the same events"))
    blas = sorted({r.get("blas") for r in results.values() if r.get("blas")})
    if blas:
        print("BLAS: " + "; ".join(blas))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help=f"only the quick targets ({', '.join(n for n, t in TARGETS.items() if t[2])})")
    ap.add_argument("--only", nargs="+", choices=list(TARGETS), help="only these targets")
    ap.add_argument("--resolution", default="default", choices=("default", "coarse"),
                    help="mesh of the FE targets (the targets are for the default mesh)")
    ap.add_argument("--baseline", type=Path,
                    help="a checkout of the code to compare with (ratios new/old)")
    ap.add_argument("--read", action="store_true", help="print the table of --out only")
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "bench" / "targets.json")
    ap.add_argument("--worker", choices=list(TARGETS), help=argparse.SUPPRESS)
    ap.add_argument("--result", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        return worker(args.worker, args.resolution, args.result)
    results = json.loads(args.out.read_text()) if args.out.is_file() else {}
    if not args.read:
        names = args.only or [n for n, t in TARGETS.items() if t[2] or not args.quick]
        print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}; "
              f"running {', '.join(names)}", flush=True)
        for name in names:
            r = run_target(name, args.resolution, ROOT)
            r.update(resolution=args.resolution,
                     date=time.strftime("%Y-%m-%d %H:%M", time.gmtime()))
            if args.baseline is not None:
                r["baseline"] = run_target(name, args.resolution, args.baseline.resolve())
                r["baseline"]["code"] = str(args.baseline)
            results[name] = r
            w = r.get("wall_s")
            print(f"  {name}: {'-' if w is None else f'{w:.3g} s'} ({verdict(name, r)})",
                  flush=True)
            args.out.parent.mkdir(parents=True, exist_ok=True)
            args.out.write_text(json.dumps(results, indent=1) + "\n")
        print()
    print_table(results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
