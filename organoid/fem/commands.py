"""`organoid mesh` and `organoid postbuckle` (Section 5), and the post-buckling driver used
by the paper scripts, the benchmark and the tests (`postbuckle(config)`).

postbuckle: the continuation in g from the unstressed state g = 1 past the Stroh threshold,
with the imperfection of Section 5.1, writing OUT/observables.csv, OUT/run.json and XDMF
fields (organoid.fem.output).  A Newton failure with the step below 1e-6 ends the run:
everything computed is kept, run.json says where and why, the command exits 1.
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from .. import __version__
from ..params import ParameterError, Params
from ..progress import quiet_jit_logs

EXIT_OK, EXIT_FAILED = 0, 1
RESOLUTION_NAMES = ("coarse", "default", "fine")


# ---- mesh -------------------------------------------------------------------------------
def add_mesh_arguments(p):
    p.add_argument("--alpha-R", type=float, required=True, help="R_i/R_o in (0, 1)")
    p.add_argument("--resolution", default="default", help="coarse | default | fine")
    p.add_argument("--kind", default="polar", help="mesh kind (organoid.fem.mesh.KINDS)")
    p.add_argument("--out", required=True, help="output .msh file")


def run_mesh(args) -> int:
    from . import mesh as M
    spec = M.MeshSpec(args.alpha_R, args.resolution, args.kind)  # validates
    out = Path(args.out)
    if out.suffix != ".msh":
        raise ParameterError(f"--out must end in .msh, got {args.out!r}")
    M.write_msh(spec.alpha_R, spec.resolution, spec.kind, out)
    om = M.build_mesh(spec.alpha_R, spec.resolution, spec.kind)
    line = M.describe(om)
    if om.mesh.comm.rank == 0:
        s = om.stats()
        print(f"wrote {out}")
        print(line)
        print(f"cells {s['cells']}  h_min {s['h_min']:.6g}  h_max {s['h_max']:.6g}")
    return EXIT_OK


# ---- postbuckle: configuration and driver ------------------------------------------------
@dataclass(frozen=True)
class PostbuckleConfig:
    params: Params
    g_max: float
    out: Path | None = None            # None: no files (tests)
    imperfection: float = 1e-5
    perturb: str = "stroh"             # stroh | eigenvector
    element: str = "cr"
    resolution: str = "default"
    mesh_kind: str = "polar"
    xdmf_every: int = 0                # 0: fields only at the end; < 0: never
    newton: object = None              # NewtonOptions (None: defaults)
    continuation: object = None        # ContinuationOptions (None: defaults)
    landings: tuple = ()
    progress: bool = True

    def validate(self):
        from .imperfection import PERTURBATIONS, check_amplitude
        from .mesh import MeshSpec
        from .spaces import check_element
        if not (isinstance(self.g_max, (int, float)) and math.isfinite(self.g_max)
                and self.g_max > 1):
            raise ParameterError(f"g_max must be a number > 1, got {self.g_max!r}")
        check_amplitude(self.imperfection)
        if self.perturb not in PERTURBATIONS:
            raise ParameterError(f"perturbation must be one of {', '.join(PERTURBATIONS)}, "
                                 f"got {self.perturb!r}")
        check_element(self.element)
        MeshSpec(self.params.alpha_R, self.resolution, self.mesh_kind)
        for g in self.landings:
            if not (1 < g <= self.g_max):
                raise ParameterError(f"landing values must lie in (1, g_max], got {g!r}")
        return self


@dataclass
class PostbuckleRun:
    """What a run computed: one Observables per converged state (g = 1 first)."""
    config: PostbuckleConfig
    threshold: object
    observables: list = field(default_factory=list)
    result: object = None              # ContinuationResult
    info: dict = field(default_factory=dict)
    om: object = None
    w: object = None
    imperfection: object = None

    @property
    def ok(self) -> bool:
        return self.result is not None and self.result.ok

    def column(self, name):
        import numpy as np
        return np.array([getattr(o, name) for o in self.observables])


def postbuckle(config: PostbuckleConfig, on_state=None, comm=None) -> PostbuckleRun:
    """Run the continuation described by `config`.  on_state(g, run) is called on every
    converged state (after the observables), e.g. to keep fields for a figure."""
    quiet_jit_logs()
    import dolfinx.fem as fem
    import ufl

    from ..stroh import NoRootError, critical_threshold
    from . import compat
    from .continuation import ContinuationOptions, continuation
    from .energy import coefficients, total_energy
    from .imperfection import (check_compatible, critical_eigenvector_imperfection,
                               stroh_imperfection)
    from .mesh import build_mesh
    from .observables import CSV_COLUMNS, ObservableEvaluator
    from .output import CsvLog, FieldWriter, write_json
    from .solver import EquilibriumSolver, NewtonOptions
    from .spaces import discretise

    cfg = config.validate()
    comm = compat.MPI.COMM_WORLD if comm is None else comm
    newton = cfg.newton or NewtonOptions()
    copt = cfg.continuation or ContinuationOptions()
    params = cfg.params
    started = time.time()
    try:
        th = critical_threshold(params.alpha_R, params.alpha_gamma, params.alpha_k)
        g_cr, m_cr = th.g_cr, th.m_cr
    except NoRootError:
        th, g_cr, m_cr = None, None, None
    # resolve the Stroh critical wavenumber along Theta (a no-op unless m_cr is large)
    om = build_mesh(params.alpha_R, cfg.resolution, cfg.mesh_kind, comm=comm, resolve_mode=m_cr)
    disc = discretise(om, cfg.element)
    if cfg.imperfection > 0 and cfg.perturb == "stroh":
        if th is None:
            raise ParameterError("no Stroh threshold below g = 4: cannot shape the "
                                 "imperfection; use --imperfection 0")
        imp = stroh_imperfection(om, params, m_cr, g_cr, cfg.imperfection)
    elif cfg.imperfection > 0:
        if th is None:
            raise ParameterError("no Stroh threshold below g = 4 at which to compute the "
                                 "critical eigenvector; use --imperfection 0")
        imp = critical_eigenvector_imperfection(om, params, cfg.element, g_cr,
                                                cfg.imperfection, m=m_cr)
    else:
        imp = stroh_imperfection(om, params, m_cr or 2, g_cr or 1.0, 0.0)
    violation = check_compatible(imp, om)
    dX = imp.dX
    coeffs = coefficients(om.mesh, params, 1.0)
    w = fem.Function(disc.W, name="state")
    u, p = ufl.split(w)
    energy = total_energy(u, p, coeffs, om, dX)
    solver = EquilibriumSolver(energy.total, w, disc.bcs, newton, prefix="postbuckle")
    evaluator = ObservableEvaluator(om, w, energy, params, dX)
    run = PostbuckleRun(config=cfg, threshold=th, om=om, w=w, imperfection=imp)
    info = {
        "package": "organoid", "version": __version__,
        "dolfinx": compat.DOLFINX_VERSION, "mpi_ranks": comm.size,
        "params": params.as_dict(), "g_max": cfg.g_max,
        "imperfection": {"amplitude": cfg.imperfection, "type": cfg.perturb, "m": imp.m,
                         "g": imp.g, "bc_violation": violation},
        "element": cfg.element,
        "mesh": {"kind": cfg.mesh_kind, "resolution": cfg.resolution,
                 "resolve_mode": om.spec.resolve_mode, **om.stats()},
        "dofs": disc.n_dofs, "pressure_dofs": disc.n_pressure_dofs,
        "newton": asdict(newton), "continuation": asdict(copt),
        "landings": list(cfg.landings),
        "stroh": {"g_cr": g_cr, "m_cr": m_cr,
                  "source": "organoid.stroh.critical_threshold"},
        "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(started)),
        "status": "running",
    }
    run.info = info
    out = Path(cfg.out) if cfg.out is not None else None
    csv = writer = None
    if out is not None:
        if comm.rank == 0:
            out.mkdir(parents=True, exist_ok=True)
        comm.barrier()
        write_json(out / "run.json", info, comm)
        csv = CsvLog(out / "observables.csv", CSV_COLUMNS, comm)
        if cfg.xdmf_every >= 0:
            writer = FieldWriter(out, om, w, dX)
    bar = _progress(cfg, comm)
    done = [0]
    t_start = time.perf_counter()

    def record(g, its, wall):
        obs = evaluator.evaluate(g)
        run.observables.append(obs)
        if csv is not None:
            csv.write({**obs.as_dict(), "newton_iterations": its, "wall_time": wall})
        if on_state is not None:
            on_state(g, run)
        k = len(run.observables) - 1
        if writer is not None and cfg.xdmf_every > 0 and k % cfg.xdmf_every == 0:
            writer.write(g)
        if bar is not None:
            n = int(1000 * (g - 1) / (cfg.g_max - 1))
            bar.update(n - done[0], g=round(g, 6), dr=obs.delta_r)
            done[0] = n

    def log(msg):
        if comm.rank == 0 and bar is None and cfg.progress:
            print(f"postbuckle: {msg}", file=sys.stderr)

    status = "failed"
    try:
        # the state at g = 1 (w = 0) is an equilibrium: record it as the first row
        record(1.0, 0, 0.0)
        result = continuation(solver, lambda g: coeffs.set(g=g), cfg.g_max, g_cr=g_cr,
                              landings=cfg.landings, options=copt,
                              callback=lambda st: record(st.g, st.iterations, st.wall_time),
                              log=log)
        run.result = result
        status = result.status
    finally:
        if bar is not None:
            bar.close()
        t = solver.timings
        info.update({
            "status": status,
            "g_reached": run.observables[-1].g if run.observables else None,
            "steps": len(run.observables) - 1,
            "failed_g": getattr(run.result, "failed_g", None),
            "failure_reason": getattr(run.result, "reason", None),
            "message": getattr(run.result, "message", "interrupted" if run.result is None
                               else ""),
            "wall_time": time.perf_counter() - t_start,
            "timings": {"newton_iterations": t.iterations, "solves": t.solves,
                        "residual_assembly": t.residual, "jacobian_assembly": t.jacobian,
                        "linear_solve": t.linear_solve, "newton_total": t.total},
            "finished": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        })
        if out is not None:
            if writer is not None:
                writer.write(run.observables[-1].g if run.observables else 1.0)
                writer.close()
            csv.close()
            write_json(out / "run.json", info, comm)
        solver.destroy()
    return run


def _progress(cfg, comm):
    if not cfg.progress or comm.rank != 0:
        return None
    try:
        from ..progress import Progress
    except ImportError:  # the shared progress module is optional
        return None
    bar = Progress(1000, "postbuckle")
    return bar if bar.enabled else None


# ---- postbuckle: command line -----------------------------------------------------------
def add_fe_options(p):
    """--resolution, --element, --mesh-kind: the discretisation options of every FE command."""
    from .mesh import KINDS, RESOLUTIONS
    from .spaces import DEFAULT_ELEMENT, ELEMENTS
    p.add_argument("--resolution", default="default", choices=tuple(RESOLUTIONS),
                   help="mesh resolution (default: default)")
    p.add_argument("--element", default=DEFAULT_ELEMENT, choices=ELEMENTS,
                   help=f"mixed element (default: {DEFAULT_ELEMENT})")
    p.add_argument("--mesh-kind", default="polar", choices=KINDS,
                   help="mesh kind (default: polar)")


def add_postbuckle_arguments(p):
    from ..cli import add_dimensionless
    add_dimensionless(p)
    p.add_argument("--g-max", type=float, required=True, help="continue up to g = g_max > 1")
    p.add_argument("--imperfection", type=float, default=1e-5,
                   help="amplitude of the reference perturbation (>= 0; default 1e-5)")
    p.add_argument("--perturb", default="stroh", help="imperfection shape: stroh | eigenvector")
    add_fe_options(p)
    p.add_argument("--xdmf-every", type=int, default=0,
                   help="write XDMF fields every k converged steps (0: only at the end, "
                        "-1: never)")
    p.add_argument("--land", type=float, nargs="*", default=(),
                   help="g values the continuation must land on exactly")
    p.add_argument("--dg-max", type=float, help="largest continuation step")
    p.add_argument("--newton-max-it", type=int, default=25)
    p.add_argument("--newton-rtol", type=float, default=1e-10)
    p.add_argument("--newton-atol", type=float, default=1e-10)
    p.add_argument("--newton-linesearch", default="basic",
                   help="SNES line search: basic (full steps, as the paper) | bt | l2 | cp")
    p.add_argument("--no-progress", action="store_true", help="no progress bar or log")
    p.add_argument("--out", required=True, help="output directory")


def run_postbuckle(args) -> int:
    from ..cli import params_from_args
    from .continuation import ContinuationOptions
    from .solver import NewtonOptions
    params = params_from_args(args)
    if args.newton_max_it < 1:
        raise ParameterError(f"--newton-max-it must be >= 1, got {args.newton_max_it}")
    if not (args.newton_rtol >= 0 and args.newton_atol >= 0):
        raise ParameterError("--newton-rtol/--newton-atol must be >= 0")
    if args.newton_linesearch not in ("basic", "bt", "l2", "cp"):
        raise ParameterError(f"--newton-linesearch must be basic, bt, l2 or cp, got "
                             f"{args.newton_linesearch!r}")
    copt = ContinuationOptions()
    if args.dg_max is not None:
        if not args.dg_max > 0:
            raise ParameterError(f"--dg-max must be > 0, got {args.dg_max}")
        copt = replace(copt, dg_max=args.dg_max, dg_initial=min(copt.dg_initial, args.dg_max),
                       dg_near=min(copt.dg_near, args.dg_max))
    cfg = PostbuckleConfig(
        params=params, g_max=args.g_max, out=Path(args.out), imperfection=args.imperfection,
        perturb=args.perturb, element=args.element, resolution=args.resolution,
        mesh_kind=args.mesh_kind, xdmf_every=args.xdmf_every,
        newton=NewtonOptions(atol=args.newton_atol, rtol=args.newton_rtol,
                             max_it=args.newton_max_it, linesearch=args.newton_linesearch),
        continuation=copt, landings=tuple(args.land), progress=not args.no_progress)
    run = postbuckle(cfg)
    rank0 = run.om.mesh.comm.rank == 0
    last = run.observables[-1]
    th = run.threshold
    if rank0:
        ref = f" (Stroh g_cr = {th.g_cr:.6g}, m_cr = {th.m_cr})" if th is not None else ""
        print(f"reached g = {last.g:.8g}{ref}: delta_r = {last.delta_r:.6g}, "
              f"m = {last.m_dominant}, E_num/E_th = "
              f"{last.energy_num / last.energy_th if last.energy_th else float('nan'):.8g}; "
              f"{len(run.observables) - 1} steps, results in {cfg.out}")
    if not run.ok:
        if rank0:
            print(f"organoid: Newton failed for good at g = {run.result.failed_g:.8g} "
                  f"({run.result.reason}); last converged g = {run.result.g_reached:.8g}; "
                  f"results so far kept in {cfg.out}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK
