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
from dataclasses import asdict, dataclass, field, replace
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
from ..fem.mesh import MeshSpec, build_mesh, refine_near_surface
from ..fem.observables import CSV_COLUMNS, ObservableEvaluator
from ..fem.output import CsvLog, FieldWriter, deformed_cells, write_json
from ..fem.petsctools import check_petsc_options
from ..fem.solver import EquilibriumSolver, NewtonOptions
from ..fem.spaces import check_element, discretise
from .branch import (CONTACT_MODES, CONTINUATIONS, SWITCH_AMPLITUDE, BranchContext,
                     BranchStability, critical_point, follow_secondary, run_arclength)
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
    method: str = "natural"            # natural | arclength (organoid.drivers.branch)
    stability: bool = True             # Hessian inertia and lowest eigenpairs at every state
    stop_delta_r: float | None = None  # arclength: stop once delta_r >= this
    max_steps: int = 500               # arclength: largest number of steps
    switch: bool = False               # arclength: start on the bifurcated branch (no imperfection)
    contact: str = "none"              # none | symmetry (penalty) | full (detect and stop)
    contact_stiffness: float = 1e3     # penalty stiffness of contact = symmetry
    arclength: object = None           # ArclengthOptions (None: scaled defaults)
    secondary: bool = False            # arclength: also follow the branch where stability is lost
    fold_return: float | None = None   # arclength: stop once g is this far below its maximum
    secondary_stop_delta_r: float = 0.3  # the secondary branch: stop at this delta_r
    resolve_mode: int | None = None    # resolve this wavenumber along Theta too (refinement)
    refine_surface: tuple = ()         # (depth, levels): fem.mesh.refine_near_surface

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
        if self.method not in CONTINUATIONS:
            raise ParameterError(f"continuation must be one of {', '.join(CONTINUATIONS)}, "
                                 f"got {self.method!r}")
        if self.contact not in CONTACT_MODES:
            raise ParameterError(f"contact must be one of {', '.join(CONTACT_MODES)}, "
                                 f"got {self.contact!r}")
        if self.stop_delta_r is not None and not (math.isfinite(self.stop_delta_r)
                                                  and self.stop_delta_r > 0):
            raise ParameterError(f"stop_delta_r must be > 0, got {self.stop_delta_r!r}")
        if int(self.max_steps) != self.max_steps or self.max_steps < 1:
            raise ParameterError(f"max_steps must be an integer >= 1, got {self.max_steps!r}")
        if self.switch and self.method != "arclength":
            raise ParameterError("branch switching needs the arclength continuation")
        if self.contact == "symmetry" and self.mesh_kind == "disk":
            raise ParameterError("symmetry contact needs a half domain (not the full disk)")
        return self


@dataclass
class PostbuckleRun:
    """What a run computed: one Observables per converged state (g = 1 first)."""
    config: PostbuckleConfig
    threshold: object
    observables: list = field(default_factory=list)
    stability: list = field(default_factory=list)  # per state: BranchStability.at dicts
    branches: list = field(default_factory=list)   # per state: 0 primary, 1 secondary
    result: object = None              # ContinuationResult or BranchResult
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
    if cfg.imperfection == 0 or cfg.switch:
        return stroh_imperfection(om, params, th.m_cr if th else 2, th.g_cr if th else 1.0, 0.0)
    if th is None:
        raise ParameterError("no Stroh threshold below g = 4 at which to shape the "
                             "imperfection; set its amplitude to 0")
    if cfg.perturb == "stroh":
        return stroh_imperfection(om, params, th.m_cr, th.g_cr, cfg.imperfection,
                                  model=cfg.model)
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
                 "resolve_mode": om.spec.resolve_mode,
                 "refine_near_surface": list(om.refinement), **om.stats()},
        "dofs": disc.n_dofs, "pressure_dofs": disc.n_pressure_dofs,
        "newton": asdict(newton), "continuation": asdict(copt),
        "petsc_options": dict(cfg.petsc_options or {}),
        "landings": list(cfg.landings),
        "continuation_method": cfg.method, "stability_every_step": cfg.stability,
        "stop_delta_r": cfg.stop_delta_r, "max_steps": cfg.max_steps, "switch": cfg.switch,
        "contact": cfg.contact, "follow_secondary": cfg.secondary, "fold_return": cfg.fold_return,
        "resolve_mode_requested": cfg.resolve_mode,
        "contact_stiffness": cfg.contact_stiffness if cfg.contact == "symmetry" else 0.0,
        "stroh": {"g_cr": th.g_cr if th else None, "m_cr": th.m_cr if th else None,
                  "source": "organoid.stroh.critical_threshold"},
        "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(started)),
        "status": "running",
    }


def stroh_threshold(cfg: PostbuckleConfig):
    """The Stroh threshold of the run's parameters and model (None: none below g = 4)."""
    p = cfg.params
    try:
        return critical_threshold(p.alpha_R, p.alpha_gamma, p.alpha_k, tissue=cfg.model.tissue)
    except NoRootError:
        return None


def branch_mesh(cfg: PostbuckleConfig, th, comm):
    """The run's mesh: the resolution's, resolving the Stroh critical wavenumber (and
    cfg.resolve_mode) along Theta, refined near the surface if cfg.refine_surface."""
    modes = [m for m in (th.m_cr if th else None, cfg.resolve_mode) if m is not None]
    om = build_mesh(cfg.params.alpha_R, cfg.resolution, cfg.mesh_kind, comm=comm,
                    resolve_mode=max(modes) if modes else None)
    if cfg.refine_surface:
        om = refine_near_surface(om, *cfg.refine_surface)
    return om


def branch_setup(cfg: PostbuckleConfig, om, th):
    """(BranchContext, imperfection, its bc violation) of the run `cfg` on the mesh om, the
    state w = 0 at g = 1: the discretisation, the model's energy with the imperfection,
    the observables and (cfg.stability) the stability of every state."""
    import dolfinx.fem as fem
    disc = discretise(om, cfg.element)
    imp = _imperfection(cfg, om, th)
    violation = check_compatible(imp, om)
    coeffs = coefficients(om.mesh, cfg.params, 1.0)
    w = fem.Function(disc.W, name="state")
    u, p = ufl.split(w)
    model = cfg.model
    if cfg.contact == "symmetry":
        model = replace(model, contact_stiffness=cfg.contact_stiffness)
    energy = model.energy(u, p, coeffs, om, imp.dX)
    evaluator = ObservableEvaluator(om, w, energy, cfg.params, imp.dX, model=model)
    stability = (BranchStability(energy.total, w, disc, om, cfg.petsc_options)
                 if cfg.stability else None)
    ctx = BranchContext(cfg=cfg, om=om, disc=disc, w=w, coeffs=coeffs, energy=energy,
                        evaluator=evaluator, stability=stability, th=th)
    return ctx, imp, violation


def postbuckle(config: PostbuckleConfig, on_state=None, comm=None) -> PostbuckleRun:
    """Run the continuation described by `config`.  on_state(g, run) is called on every
    converged state (after the observables), e.g. to keep fields for a figure."""
    quiet_jit_logs()
    cfg = config.validate()
    comm = compat.MPI.COMM_WORLD if comm is None else comm
    newton = cfg.newton or NewtonOptions()
    copt = cfg.continuation or ContinuationOptions()
    params = cfg.params
    started = time.time()
    out = Path(cfg.out) if cfg.out is not None else None
    if out is not None:  # before any work: a bad path costs nothing
        prepare_output_dir(out, comm)
    th = stroh_threshold(cfg)
    g_cr = th.g_cr if th else None
    om = branch_mesh(cfg, th, comm)
    ctx, imp, violation = branch_setup(cfg, om, th)
    disc, w, coeffs, evaluator, stability = (ctx.disc, ctx.w, ctx.coeffs, ctx.evaluator,
                                             ctx.stability)
    solver = EquilibriumSolver(ctx.energy.total, w, disc.bcs, newton,
                               petsc_options=cfg.petsc_options)
    dX = imp.dX
    if out is not None:
        def save_shape(ev, k):
            """The deformed cells and pressure at an event state (for the shape figures)."""
            import numpy as np
            cells = deformed_cells(om, w, dX)
            if comm.rank == 0:
                branch = getattr(record, "branch", 0)
                np.savez_compressed(out / f"event{branch}_{k:02d}_{ev.type}.npz", cells=cells,
                                    g=float(coeffs.g.value), type=ev.type)
        ctx.on_event = save_shape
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

    def record(g, its, wall, s=math.nan, obs=None, stab=None):
        obs = evaluator.evaluate(g) if obs is None else obs
        if stab is None:
            stab = stability.at((None, float(g))) if stability is not None else {}
        branch = getattr(record, "branch", 0)
        run.observables.append(obs)
        run.stability.append(stab)
        run.branches.append(branch)
        row = {**obs.as_dict(), "newton_iterations": its, "wall_time": wall, "s": s,
               "branch": branch,
               **{k: v for k, v in stab.items() if k != "event"}}
        if csv is not None:
            csv.write(row)
        if on_state is not None:
            on_state(g, run)
        k = len(run.observables) - 1
        if writer is not None and cfg.xdmf_every > 0 and k % cfg.xdmf_every == 0:
            writer.write(k if cfg.method == "arclength" else g)
        if bar is not None:
            frac = (g - 1) / (cfg.g_max - 1)
            if cfg.stop_delta_r:
                frac = max(frac, obs.delta_r / cfg.stop_delta_r)
            n = min(1000, int(1000 * frac))
            bar.update(max(0, n - done[0]), g=round(g, 6), dr=obs.delta_r)
            done[0] = max(done[0], n)

    record.run = run  # the natural and arclength phases read the run through the recorder

    def log(msg):
        if comm.rank == 0 and bar is None and cfg.progress:
            print(f"postbuckle: {msg}", file=sys.stderr)

    status = "failed"
    try:
        if cfg.method == "natural":
            # the state at g = 1 (w = 0) is an equilibrium: record it as the first row
            record(1.0, 0, 0.0)
            result = continuation(
                solver, lambda g: coeffs.set(g=g), cfg.g_max, g_cr=g_cr,
                landings=cfg.landings, options=copt,
                callback=lambda st: record(st.g, st.iterations, st.wall_time), log=log)
        else:
            result = _arclength(ctx, cfg, record, log, params, om, th)
        run.result = result
        status = result.status
        info["events"] = list(getattr(result, "events", []))
        if getattr(result, "secondary", None) is not None:
            info["secondary"] = result.secondary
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
                last = (len(run.observables) - 1 if cfg.method == "arclength" else
                        run.observables[-1].g if run.observables else 1.0)
                writer.write(last)
                writer.close()
            csv.close()
            write_json(out / "run.json", info, comm)
        solver.destroy()
        if stability is not None:
            stability.destroy()
    return run


@dataclass
class BranchResult:
    """The outcome of an arclength run (the counterpart of ContinuationResult)."""
    status: str
    events: list
    message: str = ""
    reason: str | None = None
    g_reached: float = math.nan
    failed_g: float | None = None
    secondary: dict | None = None   # the branch followed after the loss of stability

    @property
    def ok(self) -> bool:
        return self.status in ("completed", "contact")


class _Handover(Exception):
    """Raised by the natural phase once the imperfect branch has turned (delta_r large)."""


def _natural_phase(ctx, cfg, record, log, th):
    """Natural continuation from g = 1 up the imperfect branch until delta_r exceeds
    HANDOVER_DELTA_R (past the sharp turn of the imperfect branch near g_cr, which an
    arclength step of the size used on the rest of the path would cut across, landing on
    the unstable near-radial branch), until Newton fails (a fold), or g_max.  Returns
    (done, secant): done True if g_max was reached; else the arclength run takes over from
    the last converged state along the secant (dw, dg) of the last step (None: not enough
    steps for one, the arclength run starts along increasing g)."""
    w_vec = compat.vector(compat)(ctx.w)
    last = {"w": w_vec.copy(), "g": 1.0, "prev": None}
    solver = EquilibriumSolver(ctx.energy.total, ctx.w, ctx.disc.bcs,
                               cfg.newton or NewtonOptions(), petsc_options=cfg.petsc_options)

    def on_step(st):
        record(st.g, st.iterations, st.wall_time)
        if last["prev"] is not None:
            last["prev"][0].destroy()
        last["prev"] = (last["w"], last["g"])
        last["w"], last["g"] = w_vec.copy(), st.g
        if run_delta_r(record) >= HANDOVER_DELTA_R:
            raise _Handover()

    record(1.0, 0, 0.0)
    try:
        res = continuation(solver, lambda g: ctx.coeffs.set(g=g), cfg.g_max,
                           g_cr=th.g_cr if th else None, landings=cfg.landings,
                           options=cfg.continuation or ContinuationOptions(), callback=on_step,
                           log=log)
        if res.ok:
            return True, None
        record.natural_failed_g = res.failed_g
        # Newton failed (the natural path stops at a fold): hand over from the last state
        last["w"].copy(w_vec)
        w_vec.ghostUpdate(addv=compat.PETSc.InsertMode.INSERT,
                          mode=compat.PETSc.ScatterMode.FORWARD)
        ctx.coeffs.set(g=last["g"])
    except _Handover:
        pass
    finally:
        solver.destroy()
    if last["prev"] is None:
        last["w"].destroy()
        return False, None
    dw = last["w"].copy()
    dw.axpy(-1.0, last["prev"][0])
    dg = last["g"] - last["prev"][1]
    last["prev"][0].destroy()
    last["w"].destroy()
    return False, (dw, dg)


def run_delta_r(record) -> float:
    return record.run.observables[-1].delta_r


def _arclength(ctx, cfg, record, log, params, om, th) -> BranchResult:
    """The arclength branch: from g = 1 on the imperfect branch (natural continuation up to
    the turn, then arclength), or (switch) from the FE critical point of the radial path
    along its eigenvector, without imperfection."""
    t0 = [time.perf_counter()]

    def on_point(state, obs, stab):
        now = time.perf_counter()
        if state.index == 0 and record.run.observables and not cfg.switch:
            t0[0] = now  # the hand-over state is the last natural row already
            return
        record(state.lam, state.iterations, now - t0[0], s=state.s, obs=obs, stab=stab)
        t0[0] = now

    switch_from = tangent = None
    if cfg.switch:
        if th is None:
            raise ParameterError("no Stroh threshold below g = 4 near which to look for the "
                                 "FE critical point")
        problem, cp = critical_point(params, om, cfg.element, ctx.evaluator.model, th,
                                     cfg.petsc_options)
        try:
            ctx.w.x.array[:] = problem.w.x.array
            ctx.w.x.scatter_forward()
            ctx.coeffs.set(g=cp.g_c)
            phi = compat.vector(compat)(ctx.w).copy()
            cp.phi.copy(phi)
        finally:
            problem.destroy()
        switch_from = (phi, SWITCH_AMPLITUDE)
        if log:
            log(f"FE critical point g_c = {cp.g_c:.8g} (m = {cp.m}); switching branch")
    else:
        done, tangent = _natural_phase(ctx, cfg, record, log, th)
        if done:  # g_max reached on the natural path
            g = run_last_g(ctx)
            return BranchResult(status="completed", events=[], g_reached=g)
        if log:
            log(f"hand-over to arclength at g = {run_last_g(ctx):.8g}")
    n_before = len(record.run.observables)
    br = run_arclength(ctx, on_point, log, switch_from, tangent=tangent)
    g_last = record.run.observables[-1].g if record.run.observables else math.nan
    failed_g = None
    if br.status == "failed":
        # the g that could not be reached: the natural phase's attempt if the arclength run
        # made no progress from where that phase stopped, else where the branch ended
        natural = getattr(record, "natural_failed_g", None)
        stuck = len(record.run.observables) <= n_before + 1
        failed_g = natural if (stuck and natural is not None) else run_last_g(ctx)
    result = BranchResult(status=br.status, events=br.events, message=br.message,
                          reason=br.reason, g_reached=g_last, failed_g=failed_g)
    if cfg.secondary and br.pre_loss is not None and ctx.stability is not None:
        result.secondary = _secondary(ctx, cfg, record, log, br.pre_loss)
    elif br.pre_loss is not None:
        br.pre_loss[0].destroy()
    return result


def _secondary(ctx, cfg, record, log, pre_loss) -> dict:
    """The secondary branch (rows with branch = 1): organoid.drivers.branch.follow_secondary."""
    t0 = [time.perf_counter()]
    record.branch = 1

    def on_point(state, obs, stab):
        now = time.perf_counter()
        record(state.lam, state.iterations, now - t0[0], s=state.s, obs=obs, stab=stab)
        t0[0] = now

    try:
        return follow_secondary(ctx, on_point, log, pre_loss)
    finally:
        record.branch = 0


# The natural phase of an imperfect arclength run hands over once delta_r exceeds this
# (about 100 times the footprint 2e-5 of the default 1e-5 imperfection at g = 1).
HANDOVER_DELTA_R = 2e-3


def run_last_g(ctx) -> float:
    return float(ctx.coeffs.g.value)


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
