"""The post-buckling run (Section 5): continuation in g from the unstressed state g = 1 past
the Stroh threshold, with the imperfection of Section 5.1, observables at every converged
state, and incremental output (OUT/observables.csv, OUT/run.json, XDMF fields).

A Newton failure with the step below dg_min ends the run: everything computed is kept,
run.json says where and why (`status` failed), and the caller decides the exit status.
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import ufl

from .. import __version__
from ..params import ParameterError, Params
from ..progress import Progress, quiet_jit_logs
from ..stroh import NoRootError, critical_threshold
from ..fem import compat
from ..fem.continuation import ContinuationOptions, continuation
from ..fem.energy import PAPER_MODEL, coefficients
from ..fem.imperfection import (PERTURBATIONS, check_amplitude, check_compatible,
                                eigenvector_imperfection, stroh_imperfection)
from ..fem.mesh import MeshSpec, build_mesh
from ..fem.observables import CSV_COLUMNS, ObservableEvaluator
from ..fem.output import CsvLog, FieldWriter, write_json
from ..fem.petsctools import check_petsc_options
from ..fem.solver import EquilibriumSolver, NewtonOptions
from ..fem.spaces import check_element, discretise
from .radial import critical_eigenvector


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
    model: object = PAPER_MODEL        # organoid.fem.energy.OrganoidModel
    petsc_options: dict | None = None  # prefixed PETSc options (organoid.fem.petsctools)

    def validate(self):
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
        check_petsc_options(self.petsc_options)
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


def _imperfection(cfg, om, th):
    """The reference perturbation of Section 5.1 (Stroh mode or FE critical eigenvector)."""
    params = cfg.params
    if cfg.imperfection == 0:
        return stroh_imperfection(om, params, th.m_cr if th else 2, th.g_cr if th else 1.0, 0.0)
    if th is None:
        raise ParameterError("no Stroh threshold below g = 4 at which to shape the "
                             "imperfection; set its amplitude to 0")
    if cfg.perturb == "stroh":
        return stroh_imperfection(om, params, th.m_cr, th.g_cr, cfg.imperfection)
    field_ = critical_eigenvector(params, th.g_cr, om, element=cfg.element, model=cfg.model)
    return eigenvector_imperfection(om, field_, cfg.imperfection, m=th.m_cr, g=th.g_cr)


def run_info(cfg, comm, om, disc, imp, violation, th, newton, copt, started) -> dict:
    """Everything that made the run (run.json before the first step)."""
    return {
        "package": "organoid", "version": __version__,
        "dolfinx": compat.DOLFINX_VERSION, "mpi_ranks": comm.size,
        "params": cfg.params.as_dict(), "g_max": cfg.g_max,
        "model": cfg.model.as_dict(),
        "imperfection": {"amplitude": cfg.imperfection, "type": cfg.perturb, "m": imp.m,
                         "g": imp.g, "bc_violation": violation},
        "element": cfg.element,
        "mesh": {"kind": cfg.mesh_kind, "resolution": cfg.resolution,
                 "resolve_mode": om.spec.resolve_mode, **om.stats()},
        "dofs": disc.n_dofs, "pressure_dofs": disc.n_pressure_dofs,
        "newton": asdict(newton), "continuation": asdict(copt),
        "petsc_options": dict(cfg.petsc_options or {}),
        "landings": list(cfg.landings),
        "stroh": {"g_cr": th.g_cr if th else None, "m_cr": th.m_cr if th else None,
                  "source": "organoid.stroh.critical_threshold"},
        "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(started)),
        "status": "running",
    }


def postbuckle(config: PostbuckleConfig, on_state=None, comm=None) -> PostbuckleRun:
    """Run the continuation described by `config`.  on_state(g, run) is called on every
    converged state (after the observables), e.g. to keep fields for a figure."""
    quiet_jit_logs()
    import dolfinx.fem as fem

    cfg = config.validate()
    comm = compat.MPI.COMM_WORLD if comm is None else comm
    newton = cfg.newton or NewtonOptions()
    copt = cfg.continuation or ContinuationOptions()
    params = cfg.params
    started = time.time()
    out = Path(cfg.out) if cfg.out is not None else None
    if out is not None:  # before any work: a bad path costs nothing
        prepare_output_dir(out, comm)
    try:
        th = critical_threshold(params.alpha_R, params.alpha_gamma, params.alpha_k)
    except NoRootError:
        th = None
    g_cr = th.g_cr if th else None
    # resolve the Stroh critical wavenumber along Theta (a no-op unless m_cr is large)
    om = build_mesh(params.alpha_R, cfg.resolution, cfg.mesh_kind, comm=comm,
                    resolve_mode=th.m_cr if th else None)
    disc = discretise(om, cfg.element)
    imp = _imperfection(cfg, om, th)
    violation = check_compatible(imp, om)
    dX = imp.dX
    coeffs = coefficients(om.mesh, params, 1.0)
    w = fem.Function(disc.W, name="state")
    u, p = ufl.split(w)
    energy = cfg.model.energy(u, p, coeffs, om, dX)
    solver = EquilibriumSolver(energy.total, w, disc.bcs, newton,
                               petsc_options=cfg.petsc_options)
    evaluator = ObservableEvaluator(om, w, energy, params, dX, model=cfg.model)
    run = PostbuckleRun(config=cfg, threshold=th, om=om, w=w, imperfection=imp)
    info = run.info = run_info(cfg, comm, om, disc, imp, violation, th, newton, copt, started)
    csv = writer = None
    if out is not None:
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
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM: close the files, say so in run.json
        status = "interrupted"
        raise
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


def prepare_output_dir(out: Path, comm):
    """Create the output directory on rank 0; a failure (e.g. `out` is a file) is raised as
    ParameterError on every rank, so that no rank waits for the others."""
    error = None
    if comm.rank == 0:
        try:
            out.mkdir(parents=True, exist_ok=True)
            probe = out / ".organoid-write-test"
            probe.write_text("")
            probe.unlink()
        except OSError as e:
            error = f"cannot write the output directory {str(out)!r}: {e.strerror or e}"
    error = comm.bcast(error, root=0)
    if error:
        raise ParameterError(error)


def _progress(cfg, comm):
    if not cfg.progress or comm.rank != 0:
        return None
    bar = Progress(1000, "postbuckle")
    return bar if bar.enabled else None
