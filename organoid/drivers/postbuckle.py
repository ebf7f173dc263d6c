"""The post-buckling run (Section 5): continuation in g from the unstressed state g = 1 past
the Stroh threshold, with the imperfection of Section 5.1, observables at every converged
state, and incremental output (OUT/observables.csv, OUT/run.json, XDMF fields).

A Newton failure with the step below dg_min ends the run: everything computed is kept,
run.json says where and why (`status` failed), and the caller decides the exit status.
"""
from __future__ import annotations

import contextlib
import math
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from .. import __version__
from ..params import ParameterError
from ..paths import collective, create_output_dir
from ..progress import StatusLine, quiet_jit_logs
from ..sphere_stroh import sphere_threshold
from ..stroh import NoRootError, critical_threshold
from ..fem.energy import BALL
from ..fem import compat
from ..fem.imperfection import (DEFAULT_DEFECT_WIDTH, check_compatible, defect_imperfection,
                                eigenvector_imperfection, stroh_imperfection)
from ..fem.mesh import build_mesh, refine_near_surface
from ..fem.observables import CSV_COLUMNS
from ..fem.output import CsvLog, FieldWriter, deformed_cells, write_json
from ..fem.problem import OrganoidProblem
from ..numerics.branch import Branch
from ..numerics.continuation import continuation
from .branch import (SWITCH_AMPLITUDE, critical_point, follow_secondary, refuse_unresolved,
                     run_arclength)
from .config import PostbuckleConfig
from .radial import critical_eigenvector
from .rows import state_row
from .snap import after_snap
from .states import save_state, state_path


@dataclass
class PostbuckleRun:
    """What a run computed: the problem it ran on, the Branch that the continuation
    returned, and one row per converged state of every phase (g = 1 first): its
    Observables, its stability (StateStability.at dicts), its branch (0 the followed
    branch, 1 the one taken where it loses stability) and its arclength s (NaN off an
    arclength run; the events carry theirs)."""
    config: PostbuckleConfig
    threshold: object
    problem: object = None             # OrganoidProblem
    branch: Branch | None = None
    observables: list = field(default_factory=list)
    stability: list = field(default_factory=list)
    branches: list = field(default_factory=list)
    arclength: list = field(default_factory=list)
    info: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.branch is not None and self.branch.ok

    @property
    def om(self):
        return self.problem.om

    @property
    def w(self):
        return self.problem.w

    @property
    def imperfection(self):
        return self.problem.imperfection

    def column(self, name):
        import numpy as np
        return np.array([getattr(o, name) for o in self.observables])


def _imperfection(cfg, om, th):
    """The reference perturbation of Section 5.1 (Stroh mode or FE critical eigenvector),
    or the seeded defect at Theta = 0."""
    params = cfg.params
    if cfg.imperfection == 0 or cfg.continuation.switch:
        return stroh_imperfection(om, params, th.m_cr if th else 2, th.g_cr if th else 1.0, 0.0)
    if cfg.perturb == "defect":
        width = cfg.study.defect_width
        return defect_imperfection(om, params, cfg.imperfection,
                                   DEFAULT_DEFECT_WIDTH if width is None else width)
    if th is None:
        raise ParameterError("no Stroh threshold below g = 4 at which to shape the "
                             "imperfection; set its amplitude to 0")
    if cfg.perturb == "stroh":
        return stroh_imperfection(om, params, th.m_cr, th.g_cr, cfg.imperfection,
                                  model=cfg.model)
    field_ = critical_eigenvector(params, th.g_cr, om, element=cfg.solver.element,
                                  model=cfg.model)
    return eigenvector_imperfection(om, field_, cfg.imperfection, m=th.m_cr, g=th.g_cr)


def run_info(cfg, comm, problem, violation, th, newton, copt, started) -> dict:
    """Everything that made the run (run.json before the first step)."""
    om, disc, imp = problem.om, problem.disc, problem.imperfection
    co, st = cfg.continuation, cfg.study
    ball = cfg.model.geometry is BALL
    return {
        "package": "organoid", "version": __version__,
        "dolfinx": compat.DOLFINX_VERSION, "mpi_ranks": comm.size,
        "params": cfg.params.as_dict(), "g_max": cfg.g_max,
        "model": cfg.model.as_dict(),
        "imperfection": {"amplitude": cfg.imperfection, "type": cfg.perturb, "m": imp.m,
                         "g": imp.g, "bc_violation": violation,
                         **({"width": imp.width} if imp.width is not None else {})},
        "element": cfg.solver.element,
        "mesh": {"kind": cfg.mesh.kind, "resolution": cfg.mesh.resolution,
                 "domain": om.spec.domain, "resolve_mode": om.spec.resolve_mode,
                 "refine_near_surface": list(om.refinement), **om.stats()},
        "dofs": disc.n_dofs, "pressure_dofs": disc.n_pressure_dofs,
        "newton": asdict(newton), "continuation": asdict(copt),
        "petsc_options": dict(cfg.solver.petsc_options or {}),
        "landings": list(cfg.continuation.landings),
        "continuation_method": co.method, "stability_every_step": st.stability,
        "eigenpairs": st.eigenpairs,
        "stop_delta_r": co.stop_delta_r, "max_steps": co.steps, "switch": co.switch,
        "contact": st.contact, "follow_secondary": st.secondary, "fold_return": co.fold_return,
        "after_snap": st.after_snap,
        "resolve_mode_requested": cfg.mesh.resolve_mode,
        "contact_stiffness": st.contact_stiffness if st.contact == "symmetry" else 0.0,
        "contact_barrier": None if problem.contact is None else problem.contact.describe(),
        "stroh": {"g_cr": th.g_cr if th else None, "m_cr": th.m_cr if th else None,
                  "source": ("organoid.sphere_stroh.sphere_threshold" if ball
                             else "organoid.stroh.critical_threshold")},
        **({"geometry": "sphere", "stability_sectors": ball_sectors(cfg, th)} if ball else {}),
        "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(started)),
        "status": "running",
    }


def ball_sectors(cfg, th) -> dict:
    """What the stability columns of a ball's run cover (run.json stability_sectors)."""
    M = cfg.sectors(th) if cfg.study.stability else 0
    return {"axisymmetric": "the meridional problem: stability within axisymmetric "
                            "perturbations (negative_directions_axisymmetric)",
            "fourier_orders": list(range(1, M + 1)), "torsion": M > 0,
            "counting": "negative_directions = negative_directions_axisymmetric + "
                        "negative_directions_nonaxisymmetric; each order m >= 1 counted "
                        "twice (its cos and sin polarisations), the torsion once; the rigid "
                        "rotations (torsion, m = 1) are neutral_directions; stable: in every "
                        "sector computed (docs/theory/sphere.md, Fourier sectors)"}


def stroh_threshold(cfg):
    """The Stroh threshold of a configuration's params and model (a PostbuckleConfig or a
    RelaxConfig; None: none below g = 4)."""
    p = cfg.params
    try:
        if cfg.model.geometry is BALL:
            return sphere_threshold(p.alpha_R, p.alpha_gamma, tissue=cfg.model.tissue)
        return critical_threshold(p.alpha_R, p.alpha_gamma, p.alpha_k, tissue=cfg.model.tissue)
    except NoRootError:
        return None


def branch_mesh(cfg: PostbuckleConfig, th, comm):
    """The run's mesh: the resolution's, resolving the Stroh critical wavenumber (and
    cfg.mesh.resolve_mode) along Theta, refined near the surface if cfg.mesh.refine_surface."""
    modes = [m for m in (th.m_cr if th else None, cfg.mesh.resolve_mode) if m is not None]
    om = build_mesh(cfg.params.alpha_R, cfg.mesh.resolution, cfg.mesh.kind, comm=comm,
                    resolve_mode=max(modes) if modes else None, domain=cfg.mesh.domain,
                    geometry=cfg.model.geometry.name)
    if cfg.mesh.refine_surface:
        om = refine_near_surface(om, *cfg.mesh.refine_surface)
    return om


def branch_setup(cfg: PostbuckleConfig, om, th):
    """(OrganoidProblem, its StateStability or None, bc violation of the imperfection) of
    the run `cfg` on the mesh om, the state w = 0 at g = 1: the model's energy with the
    imperfection, and (cfg.study.stability) the stability of every state."""
    imp = _imperfection(cfg, om, th)
    violation = check_compatible(imp, om)
    problem = OrganoidProblem(cfg.params, om, cfg.solver.element, cfg.problem_model(), imp,
                              cfg.solver.petsc_options, contact=cfg.study.contact_params())
    stability = (problem.state_stability(eigenpairs=cfg.study.eigenpairs,
                                         orders=cfg.sectors(th))
                 if cfg.study.stability else None)
    return problem, stability, violation


class Recorder:
    """Writes every converged state of a run as it comes: the run's rows, observables.csv,
    the XDMF fields, the shapes at events, the progress bar.  `branch` is the branch the
    rows belong to (0 the followed one, 1 the secondary)."""

    def __init__(self, run: PostbuckleRun, cfg: PostbuckleConfig, problem, stability,
                 csv=None, writer=None, bar=None, out: Path | None = None, on_state=None):
        self.run, self.cfg, self.problem, self.stability = run, cfg, problem, stability
        self.csv, self.writer, self.bar, self.out = csv, writer, bar, out
        self.on_state = on_state
        self.branch = 0
        self.natural_failed_g = None   # where the natural phase of an arclength run stopped
        self.skip_start = False        # the next start point is a row already (hand-over)
        self.last_event = None         # "type at g = ..." of the last event (progress)
        self.save_states = cfg.output.save_states
        self._t0 = time.perf_counter()

    @contextlib.contextmanager
    def on(self, problem, stability):
        """Record the states of another problem of the run (the full disk, where a
        half-disk descent after the snap was carried over) for the duration: its rows go
        into observables.csv, its event shapes are saved; the fields and saved states of
        the run's own mesh are not written meanwhile."""
        saved = self.problem, self.stability, self.writer, self.save_states
        self.problem, self.stability, self.writer, self.save_states = \
            problem, stability, None, False
        try:
            yield self
        finally:
            self.problem, self.stability, self.writer, self.save_states = saved

    def state(self, g, its, wall, s=math.nan, obs=None, stab=None):
        """One converged state (observables and stability computed unless given)."""
        if obs is None:
            obs = self.problem.observables().evaluate(g)
        if stab is None:
            stab = self.stability.at((None, float(g))) if self.stability is not None else {}
        run, cfg = self.run, self.cfg
        run.observables.append(obs)
        run.stability.append(stab)
        run.branches.append(self.branch)
        run.arclength.append(float(s))
        row = state_row(obs, stab, its, wall, s, self.branch)
        if self.csv is not None:
            self.csv.write(row)
        if self.on_state is not None:
            self.on_state(g, run)
        k = len(run.observables) - 1
        if self.save_states and self.out is not None:
            save_state(self.problem.w, state_path(self.out, k), self.problem.comm)
        if self.writer is not None and cfg.output.xdmf_every > 0 \
                and k % cfg.output.xdmf_every == 0:
            self.writer.write(k if cfg.continuation.method == "arclength" else g)
        if self.bar is not None:
            self.bar.update(state=k, g=f"{g:.6f}", delta_r=f"{obs.delta_r:.5f}",
                            stability=stability_text(stab), event=self.last_event)

    def point(self, state, obs, stab):
        """An arclength point (organoid.numerics.arclength.State); with skip_start set, its
        start point (index 0) is not recorded again."""
        if self.skip_start and state.index == 0:
            self.skip_start = False
            self.restart_clock()
            return
        now = time.perf_counter()
        self.state(state.lam, state.iterations, now - self._t0, s=state.s, obs=obs, stab=stab)
        self._t0 = now

    def restart_clock(self):
        self._t0 = time.perf_counter()

    def event(self, ev, k):
        """The deformed cells and pressure at an event state (for the shape figures)."""
        self.last_event = f"{ev.type} at g {ev.lam:.6f}"
        if self.out is None:
            return
        import numpy as np
        from ..fem.output import agree
        from ..paths import as_output_error, atomic_write
        cells = deformed_cells(self.problem.om, self.problem.w, self.problem.dX)
        error = None
        if self.problem.comm.rank == 0:
            path = self.out / f"event{self.branch}_{k:02d}_{ev.type}.npz"
            try:
                with atomic_write(path) as tmp:  # a shape cut short is removed, not left
                    np.savez_compressed(tmp, cells=cells, g=self.problem.g, type=ev.type)
            except OSError as e:
                error = as_output_error(e, path)
        agree(self.problem.comm, error)

    @property
    def delta_r(self) -> float:
        return self.run.observables[-1].delta_r


def postbuckle(config: PostbuckleConfig, on_state=None, comm=None) -> PostbuckleRun:
    """Run the continuation described by `config`.  on_state(g, run) is called on every
    converged state (after the observables), e.g. to keep fields for a figure."""
    quiet_jit_logs()
    cfg = config
    comm = compat.MPI.COMM_WORLD if comm is None else comm
    newton = cfg.solver.newton
    copt = cfg.continuation.natural
    started = time.time()
    out = Path(cfg.output.out) if cfg.output.out is not None else None
    if out is not None:  # before any work: a bad path costs nothing
        prepare_output_dir(out, comm)
    th = stroh_threshold(cfg)
    om = branch_mesh(cfg, th, comm)
    problem, stability, violation = branch_setup(cfg, om, th)
    run = PostbuckleRun(config=cfg, threshold=th, problem=problem)
    info = run.info = run_info(cfg, comm, problem, violation, th, newton, copt, started)
    csv = writer = None
    if out is not None:
        try:
            write_json(out / "run.json", info, comm)
            csv = CsvLog(out / "observables.csv", CSV_COLUMNS, comm)
            if cfg.output.xdmf_every >= 0:
                writer = FieldWriter(out, om, problem.w, problem.dX)
        except OSError as e:  # a full disk before the first step
            from ..paths import describe_os_error
            if csv is not None:
                csv.close()
                if cfg.output.xdmf_every >= 0:  # FieldWriter removed its incomplete files
                    info["fields"] = f"removed: incomplete ({describe_os_error(e)})"
            info.update(status="failed", failure_reason="output", message=describe_os_error(e))
            with contextlib.suppress(OSError):
                write_json(out / "run.json", info, comm)
            raise
    bar = _progress(cfg, comm)
    rec = Recorder(run, cfg, problem, stability, csv, writer, bar, out, on_state)
    t_start = time.perf_counter()

    def log(msg):
        if bar is not None:
            bar.message(f"postbuckle: {msg}")

    status = "failed"
    timings = {}
    write_error = None   # the first file that could not be written (a full disk)
    failure = None       # what ended the run before it had a branch
    failure_reason = None
    try:
        if cfg.continuation.method == "natural":
            # the state at g = 1 (w = 0) is an equilibrium: record it as the first row
            rec.state(1.0, 0, 0.0)
            branch = continuation(
                problem.continuation_problem(), cfg.natural_method(th.g_cr if th else None),
                monitors=[lambda pt: rec.state(pt.lam, pt.iterations, pt.wall_time)], log=log)
        else:
            branch = _arclength(problem, stability, cfg, rec, log, th)
        timings = branch.data.get("timings", {})
        run.branch = branch
        status = branch.status
        info["events"] = list(branch.data.get("events", []))
        # corners of the path stepped across (numerics.arclength, "Kinks"): [s, g, turn]
        info["kinks"] = [list(k) for k in branch.data.get("kinks", [])]
        if branch.data.get("secondary") is not None:
            info["secondary"] = branch.data["secondary"]
        if branch.data.get("after_snap") is not None:
            info["after_snap"] = branch.data["after_snap"]
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM: close the files, say so in run.json
        status = "interrupted"
        raise
    except OSError as e:  # a full disk: keep every complete row, say so in run.json
        write_error = e
        raise
    except Exception as e:  # a solver or a check gave up before the branch: say which
        failure = f"{type(e).__name__}: {e}"
        failure_reason = getattr(e, "reason", None)
        raise
    finally:
        if bar is not None:
            bar.close()
        br = run.branch
        info.update({
            "status": status,
            "g_reached": run.observables[-1].g if run.observables else None,
            "steps": len(run.observables) - 1,
            "failed_g": br.failed_lam if br is not None else None,
            "failure_reason": br.reason if br is not None else failure_reason,
            "message": (br.message if br is not None else failure if failure is not None
                        else "interrupted"),
            "wall_time": time.perf_counter() - t_start,
            "timings": {"newton_iterations": timings.get("newton_iterations", 0),
                        "solves": timings.get("solves", 0),
                        "residual_assembly": timings.get("residual_assembly", 0.0),
                        "jacobian_assembly": timings.get("jacobian_assembly", 0.0),
                        "linear_solve": timings.get("linear_solve", 0.0),
                        "newton_total": timings.get("newton_total", 0.0)},
            "finished": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        })
        if out is not None:
            write_error = _close_outputs(cfg, run, writer, csv, out, info, comm, write_error)
        if stability is not None:
            stability.destroy()
    if write_error is not None:  # the run finished, its last files did not
        raise write_error
    return run


def _natural_phase(problem, cfg, rec: Recorder, log, th):
    """Natural continuation from g = 1 up the imperfect branch until delta_r exceeds
    HANDOVER_DELTA_R (past the sharp turn of the imperfect branch near g_cr, which an
    arclength step of the size used on the rest of the path would cut across, landing on
    the unstable near-radial branch), until Newton fails (a fold), or g_max.  Returns
    (done, secant, branch): done True if g_max was reached; else the arclength run takes
    over from the last converged state along the secant (dw, dg) of the last step (None:
    not enough steps for one, the arclength run starts along increasing g)."""
    w_vec = problem.vector()
    last = {"w": w_vec.copy(), "g": 1.0, "prev": None}

    def on_step(pt):
        rec.state(pt.lam, pt.iterations, pt.wall_time)
        if last["prev"] is not None:
            last["prev"][0].destroy()
        last["prev"] = (last["w"], last["g"])
        last["w"], last["g"] = w_vec.copy(), pt.lam

    rec.state(1.0, 0, 0.0)
    res = continuation(problem.continuation_problem(),
                       cfg.natural_method(th.g_cr if th else None),
                       monitors=[on_step], stop=lambda pt: rec.delta_r >= HANDOVER_DELTA_R,
                       log=log)
    if res.status == "completed":
        last["w"].destroy()
        if last["prev"] is not None:
            last["prev"][0].destroy()
        return True, None, res
    if not res.ok:
        rec.natural_failed_g = res.failed_lam
        # Newton failed (the natural path stops at a fold): hand over from the last state
        problem.set_vector(last["w"])
        problem.set_g(last["g"])
    if last["prev"] is None:
        last["w"].destroy()
        return False, None, res
    dw = last["w"].copy()
    dw.axpy(-1.0, last["prev"][0])
    dg = last["g"] - last["prev"][1]
    last["prev"][0].destroy()
    last["w"].destroy()
    return False, (dw, dg), res


def _arclength(problem, stability, cfg, rec: Recorder, log, th) -> Branch:
    """The arclength branch: from g = 1 on the imperfect branch (natural continuation up to
    the turn, then arclength), or (switch) from the FE critical point of the radial path
    along its eigenvector, without imperfection."""
    switch_from = tangent = None
    study = cfg.branch_study()
    if cfg.continuation.switch:
        if th is None:
            raise ParameterError("no Stroh threshold below g = 4 near which to look for the "
                                 "FE critical point")
        radial, cp = critical_point(cfg.params, problem.om, cfg.solver.element, problem.model, th,
                                    cfg.solver.petsc_options)
        # no branch switched from a mode the mesh does not resolve (as koiter_at_threshold)
        why = cp.mismatch(f"{cfg.mesh.kind} {cfg.mesh.resolution}",
                          ball=problem.model.geometry is BALL)
        rec.run.info["critical_point"] = {"g_c": cp.g_c, "m": cp.m, "mismatch": why}
        refuse_unresolved(radial, cp, why)
        try:
            problem.w.x.array[:] = radial.w.x.array
            problem.w.x.scatter_forward()
            problem.set_g(cp.g_c)
            phi = problem.vector().copy()
            cp.phi.copy(phi)
        finally:
            radial.destroy()
        switch_from = (phi, SWITCH_AMPLITUDE)
        if log:
            log(f"FE critical point g_c = {cp.g_c:.8g} (m = {cp.m}); switching branch")
    else:
        done, tangent, natural = _natural_phase(problem, cfg, rec, log, th)
        if done:  # g_max reached on the natural path
            natural.data["events"] = []
            return natural
        if log:
            log(f"hand-over to arclength at g = {problem.g:.8g}")
    n_before = len(rec.run.observables)
    # the hand-over state is the last natural row already
    rec.skip_start = not cfg.continuation.switch and bool(rec.run.observables)
    rec.restart_clock()
    br = run_arclength(problem, study, stability, rec, log, switch_from, tangent=tangent)
    rec.skip_start = False
    if tangent is not None:
        tangent[0].destroy()
    if br.status == "failed":
        # the g that could not be reached: the natural phase's attempt if the arclength run
        # made no progress from where that phase stopped, else where the branch ended
        stuck = len(rec.run.observables) <= n_before + 1
        br.failed_lam = (rec.natural_failed_g if (stuck and rec.natural_failed_g is not None)
                         else problem.g)
    pre_loss = br.data.pop("pre_loss", None)
    snap_from = None
    if cfg.study.after_snap and pre_loss is not None and stability is not None:
        # (the secondary branch consumes pre_loss)
        snap_from = (pre_loss[0].copy(), pre_loss[1], getattr(pre_loss, "at", None))
    if cfg.study.secondary and pre_loss is not None and stability is not None:
        br.data["secondary"] = _secondary(problem, study, stability, rec, log, pre_loss)
    elif pre_loss is not None:
        pre_loss[0].destroy()
    if cfg.study.after_snap:
        br.data["after_snap"] = _after_snap(problem, study, stability, rec, log, snap_from,
                                            br, cfg.output.out,
                                            full_disk_of(cfg, th, problem))
    return br


def full_disk_of(cfg: PostbuckleConfig, th, problem):
    """() -> (OrganoidProblem, StateStability) of the run cfg on the full disk, where a
    state of its half domain is carried by reflection (organoid.drivers.landing.settle);
    None where the run's mesh is no unrefined polar half disk (reflect_rows' layout)."""
    if not (problem.half_domain and problem.om.spec.kind == "polar"
            and not cfg.mesh.refine_surface):
        return None

    def make():
        dcfg = replace(cfg, mesh=replace(cfg.mesh, domain="disk"))
        disk, disk_stability, _ = branch_setup(dcfg, branch_mesh(dcfg, th, problem.comm), th)
        return disk, disk_stability or disk.state_stability()
    return make


def _after_snap(problem, study, stability, rec: Recorder, log, snap_from, br, out,
                full_disk=None) -> dict:
    """organoid.drivers.snap.after_snap from the last stable state before the loss of
    stability (None: the branch never lost it; nothing to snap from)."""
    if snap_from is None:
        return {"status": "not_needed", "message": "the branch stays stable to its end"}
    w_vec, g0, at = snap_from
    lost = next((e for e in br.data.get("events", []) if e["type"] == "stability_lost"),
                None)
    # the snap starts just past where stability is lost (the critical state's g at a
    # subcritical onset)
    g_loss = lost["g"] if (lost is not None and at != "subcritical_onset") else g0
    try:
        g_c = (rec.run.info.get("critical_point") or {}).get("g_c")
        return {"status": "done", **after_snap(problem, study, stability, rec, w_vec, g_loss,
                                               at or "bifurcation", out=out, log=log,
                                               full_disk=full_disk, g_c=g_c)}
    finally:
        w_vec.destroy()


def _secondary(problem, study, stability, rec: Recorder, log, pre_loss) -> dict:
    """The secondary branch (rows with branch = 1): organoid.drivers.branch.follow_secondary."""
    rec.branch = 1
    rec.restart_clock()
    try:
        return follow_secondary(problem, study, stability, rec, log, pre_loss)
    finally:
        rec.branch = 0


def _close_outputs(cfg, run, writer, csv, out: Path, info: dict, comm, error):
    """Close observables.csv, write the last fields and close them, rewrite run.json.  A
    file that cannot be written (error: the first such OSError, or None) does not stop the
    others; the run is then `failed` with the file named in run.json (removed fields free
    their space for it).  Returns the first write error (None: none)."""
    from ..paths import describe_os_error
    csv.close()
    if writer is not None:
        last = (len(run.observables) - 1 if cfg.continuation.method == "arclength" else
                run.observables[-1].g if run.observables else 1.0)
        try:
            writer.write(last)
        except OSError as e:
            error = error or e
        writer.close()
        error = error or writer.failed
        if writer.failed is not None:
            info["fields"] = "removed: incomplete (" + describe_os_error(writer.failed) + ")"
    if error is not None:
        info.update(status="failed", failure_reason="output", message=describe_os_error(error))
    try:
        write_json(out / "run.json", info, comm)
    except OSError as e:
        error = error or e
    return error


# The natural phase of an imperfect arclength run hands over once delta_r exceeds this
# (about 100 times the footprint 2e-5 of the default 1e-5 imperfection at g = 1).
HANDOVER_DELTA_R = 2e-3


# the files of a run that a new run in the same directory would not overwrite
STALE_RUN_FILES = ("event*_*.npz", "adapt.csv", "adapt.json", "fields.*", "deformed.*",
                   "states/row_*.npy", "landing.csv", "landing.json",
                   "landing_level*/snap_descent.csv", "landing_level*/landed_state.*.npy")


def prepare_output_dir(out: Path, comm):
    """Create and lock the output directory on rank 0, removing the files of an earlier run
    there that this one would not overwrite; a failure (e.g. `out` is a file, another run
    holds it) is raised as ParameterError on every rank, so that no rank waits for the
    others."""
    collective(comm, create_output_dir, out, replace=STALE_RUN_FILES)


def _progress(cfg, comm):
    """The run's status line on stderr (rank 0; organoid.progress.StatusLine: updated in
    place on a terminal, plain lines otherwise), None without progress."""
    if not cfg.output.progress or comm.rank != 0:
        return None
    return StatusLine("postbuckle", rank=comm.rank)


def stability_text(stab: dict) -> str:
    """"stable", "unstable(n)" or "" (not computed) of a stability row."""
    n = stab.get("negative_directions", -1) if stab else -1
    if n is None or n == "" or n < 0:
        return ""
    return "stable" if stab.get("stable") == 1 else f"unstable({n})"
