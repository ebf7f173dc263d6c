"""The state the organoid settles in at a fixed growth g (`organoid relax`): from an unstable
equilibrium (the radial state past the threshold, or a state of an earlier run), a descent
that never raises the energy (organoid.numerics.descent: proximal-point steps, pushes off
saddles along a negative eigenvector) until the Hessian has no negative direction.

Writes, as it goes, OUT/observables.csv (one row per accepted descent step: the columns of
`organoid postbuckle`, s = the step index) and OUT/run.json (the parameters, the start, and
at the end `final`: stable, negative_directions, delta_r, energy, sulci, contact_pairs).

On the half disk the descent sees the symmetric sector; a state it lands on that is
unstable in the antisymmetric sector is carried onto the full disk, where the descent goes
on (organoid.drivers.landing.settle): its rows continue in observables.csv, its fields go
to OUT/disk/, run.json has `carried`.

Without contact mechanics (contact None) the descent stops where the free boundary would
pass through itself (status "contact").  With contact (organoid.fem.contact.ContactParams:
the IPC barrier in the energy, its continuous collision detection limiting every step) it
goes on through contact to a stable state.
"""
from __future__ import annotations

import contextlib
import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from .. import __version__
from ..fem import compat
from ..fem.contact import ContactParams
from ..fem.energy import PAPER_MODEL
from ..fem.mesh import DEFAULT_DOMAIN, build_mesh
from ..fem.observables import CSV_COLUMNS
from ..fem.output import CsvLog, FieldWriter, write_json
from ..fem.problem import OrganoidProblem
from ..numerics.descent import DescentOptions
from ..params import Params
from ..paths import collective, create_output_dir, describe_os_error
from .config import (ConfigError, ContinuationConfig, MeshConfig, OutputConfig,
                     PostbuckleConfig, SolverConfig, StudyConfig)
from .landing import landed_state, polish, settle, touching
from .postbuckle import (branch_mesh, branch_setup, full_disk_of, stability_text,
                         stroh_threshold)
from .rows import state_row
from .states import load_reflected_state, load_state, state_path

STARTS = ("switch", "from")


@dataclass(frozen=True)
class RelaxConfig:
    """One relaxation at growth g.  start "switch": the radial equilibrium at g (perfect
    problem), pushed along the eigenvector of its lowest eigenvalue; "from": row `row` of
    the states saved by an earlier `postbuckle --save-states` run in `source` (same mesh,
    element and model, rebuilt from its run.json), polished by Newton at g (the row may be
    at another g: e.g. the last stable state before a loss of stability, relaxed just past
    it, as after the snap)."""
    params: Params
    g: float
    model: object = PAPER_MODEL
    mesh: MeshConfig = field(default_factory=MeshConfig)
    solver: SolverConfig = field(default_factory=SolverConfig)
    descent: DescentOptions = DescentOptions()
    start: str = "switch"
    source: Path | None = None
    row: int | None = None
    output: OutputConfig = field(default_factory=OutputConfig)
    # start "from": the domain to continue the state on (None: the source run's; a
    # half-disk state is carried onto the full disk by reflection)
    to_domain: str | None = None
    contact: ContactParams | None = None

    def __post_init__(self):
        if not (isinstance(self.g, (int, float)) and math.isfinite(self.g) and self.g > 1):
            raise ConfigError("g", f"must be a finite number > 1, got {self.g!r}")
        if self.start not in STARTS:
            raise ConfigError("start", f"must be one of {', '.join(STARTS)}, got "
                                       f"{self.start!r}")
        if self.start == "from" and (self.source is None or self.row is None):
            raise ConfigError("start", "from needs a source run directory and a row")
        if self.to_domain is not None:
            if self.start != "from":
                raise ConfigError("to_domain", "is the domain of a state read --from a run")
            MeshConfig(domain=self.to_domain)  # validates


@dataclass
class RelaxRun:
    config: RelaxConfig
    problem: object = None
    branch: object = None
    rows: list = field(default_factory=list)
    info: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """Landed on a stable state, or stopped at contact (a limit of the model, said so)."""
        return self.branch is not None and self.branch.status in ("completed", "contact")


def _start_switch(problem, cfg, log):
    problem.set_radial(cfg.g)
    polish(problem, log)
    return {"type": "switch", "g": cfg.g}


def load_run_state(cfg, comm, th):
    """(OrganoidProblem of the run in cfg.source with the state of row cfg.row, start
    record, the PostbuckleConfig it was rebuilt from); th: the Stroh threshold of cfg
    (None: none).  The run's parameters and model must be the relaxation's."""
    src = Path(cfg.source)
    try:
        info = json.loads((src / "run.json").read_text())
    except (OSError, ValueError) as e:
        raise ConfigError("source", f"cannot read {src / 'run.json'}: {e}") from None
    if info.get("params") != cfg.params.as_dict():
        raise ConfigError("source", f"{src} was run with other parameters "
                                    f"({info.get('params')})")
    if info.get("model") != cfg.model.as_dict():
        raise ConfigError("source", f"{src} was run with another model ({info.get('model')})")
    path = state_path(src, cfg.row)
    if not path.is_file():
        raise ConfigError("row", f"no saved state {path} (run postbuckle --save-states)")
    mesh, imp = info["mesh"], info["imperfection"]
    refine = info["mesh"].get("refine_near_surface") or ()
    source_domain = mesh.get("domain", DEFAULT_DOMAIN)
    domain = cfg.to_domain or source_domain
    reflect = domain != source_domain
    if reflect and not (source_domain == "half" and domain == "disk"):
        raise ConfigError("to_domain", f"a state of the {source_domain} domain is not carried "
                                       f"onto the {domain} domain (only a half-disk state "
                                       "onto the full disk, by reflection)")
    if reflect and (mesh["kind"] != "polar" or refine):
        raise ConfigError("to_domain", f"{src} ran on a {mesh['kind']} mesh"
                                       f"{' refined near the surface' if refine else ''}: only "
                                       "a state of the unrefined polar half mesh is carried "
                                       "onto the full disk")
    pcfg = PostbuckleConfig(
        params=cfg.params, g_max=info["g_max"], model=cfg.model,
        mesh=MeshConfig(resolution=mesh["resolution"], kind=mesh["kind"],
                        resolve_mode=info.get("resolve_mode_requested"),
                        refine_surface=tuple(refine[:2]) if refine else (), domain=domain),
        solver=SolverConfig(element=info["element"], petsc_options=cfg.solver.petsc_options),
        continuation=ContinuationConfig(method=info["continuation_method"],
                                        switch=bool(info.get("switch"))),
        study=StudyConfig(imperfection=None if info.get("switch") else imp["amplitude"],
                          perturb=None if info.get("switch") else imp["type"],
                          defect_width=None if info.get("switch") else imp.get("width"),
                          stability=False, **StudyConfig.contact_fields(cfg.contact)))
    om = branch_mesh(pcfg, th, comm)
    problem, _, _ = branch_setup(pcfg, om, th)
    if reflect:
        load_reflected_state(problem.w, path)
    else:
        if problem.n_dofs != info["dofs"]:
            raise ConfigError("source", f"the rebuilt mesh has {problem.n_dofs} dofs, the run "
                                        f"{info['dofs']}")
        load_state(problem.w, path)
    start = {"type": "from", "source": str(src), "row": int(cfg.row)}
    if reflect:  # the half-disk state and its mirror image
        start["reflected"] = f"{source_domain} -> {domain}"
    return problem, start, pcfg


def _full_disk(cfg: RelaxConfig, th, problem, source_cfg):
    """settle's full_disk of a relaxation on a half domain: the source run's problem on the
    full disk (--from), or the relaxation's own."""
    if source_cfg is not None:
        return full_disk_of(source_cfg, th, problem)
    if not (problem.half_domain and problem.om.spec.kind == "polar"):
        return None

    def make():
        disk = own_problem(cfg, th, problem.comm, domain="disk")
        return disk, disk.state_stability()
    return make


def own_problem(cfg, th, comm, domain: str | None = None) -> OrganoidProblem:
    """The problem of a run at a fixed g that starts from no saved state (relax, distinct):
    cfg's parameters, mesh (resolving the Stroh critical wavenumber of th), element, model
    and contact, on cfg.mesh.domain or `domain`."""
    om = build_mesh(cfg.params.alpha_R, cfg.mesh.resolution, cfg.mesh.kind, comm=comm,
                    resolve_mode=th.m_cr if th else None, domain=domain or cfg.mesh.domain)
    return OrganoidProblem(cfg.params, om, cfg.solver.element, cfg.model,
                           petsc_options=cfg.solver.petsc_options, contact=cfg.contact)


def run_head(command: str, cfg, problem, comm) -> dict:
    """The first fields of run.json of a run at a fixed g (relax, distinct): package, ranks,
    command, parameters, model, element, the mesh solved on (with --from, the source
    run's) and the dofs."""
    return {
        "package": "organoid", "version": __version__, "mpi_ranks": comm.size,
        "command": command, "params": cfg.params.as_dict(), "g": cfg.g,
        "model": cfg.model.as_dict(), "element": problem.element,
        "mesh": {"kind": problem.om.spec.kind, "resolution": problem.om.spec.resolution,
                 "domain": problem.om.spec.domain, **problem.om.stats()},
        "dofs": problem.n_dofs}


def run_solver(cfg, problem, th) -> dict:
    """The fields of run.json of a run at a fixed g on the Stroh threshold th (or None),
    the PETSc options and the contact."""
    return {
        "stroh": {"g_cr": th.g_cr if th else None, "m_cr": th.m_cr if th else None},
        "petsc_options": dict(cfg.solver.petsc_options or {}),
        "contact": "none" if problem.contact is None else "ipc",
        "contact_barrier": None if problem.contact is None else problem.contact.describe()}


def relax(cfg: RelaxConfig, comm=None, log=None, show=None) -> RelaxRun:
    """Relax at cfg.g (module docstring).  log(text): a message (a push, a failed step);
    show(**fields): the state after every accepted step (step, g, delta_r, energy,
    stability, last event), e.g. organoid.progress.StatusLine.update; without it every step
    is a log message."""
    comm = compat.MPI.COMM_WORLD if comm is None else comm
    out = cfg.output.out
    th = stroh_threshold(cfg)
    source_cfg = None
    if cfg.start == "from":
        problem, start, source_cfg = load_run_state(cfg, comm, th)
    else:
        problem = own_problem(cfg, th, comm)
        start = None
    if out is not None:  # after the source is read: a bad --from leaves nothing behind
        collective(comm, create_output_dir, out)
    problem.set_g(cfg.g)
    if start is None:
        start = _start_switch(problem, cfg, log)
    else:  # the saved state made an equilibrium at g (its row may be at another g)
        start["polished"] = polish(problem, log)
    run = RelaxRun(config=cfg, problem=problem)
    info = run.info = {
        **run_head("relax", cfg, problem, comm), "start": start,
        "descent": asdict(cfg.descent), **run_solver(cfg, problem, th),
        "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "status": "running"}
    csv = writer = None
    if out is not None:
        write_json(Path(out) / "run.json", info, comm)
        csv = CsvLog(Path(out) / "observables.csv", CSV_COLUMNS, comm)
        if cfg.output.xdmf_every >= 0:
            writer = FieldWriter(Path(out), problem.om, problem.w, problem.dX)
    point_stability = problem.state_stability()
    last_event = [None]
    fields = {"writer": writer}

    def monitor_for(prob, stab, offset):
        evaluator = prob.observables()
        if offset and out is not None and cfg.output.xdmf_every >= 0:
            # the full disk's fields (settle carried the state there), beside the half's
            fields["writer"].write(offset)
            fields["writer"].close()
            if comm.rank == 0:
                (Path(out) / "disk").mkdir(exist_ok=True)
            comm.barrier()
            fields["writer"] = FieldWriter(Path(out) / "disk", prob.om, prob.w, prob.dX)

        def monitor(pt):
            k = pt.index + offset
            obs = evaluator.evaluate(cfg.g)
            stab_row = stab.at((k, cfg.g))
            row = state_row(obs, stab_row, pt.iterations, pt.wall_time, k)
            run.rows.append(row)
            if csv is not None:
                csv.write(row)
            w = fields["writer"]
            if w is not None and cfg.output.xdmf_every > 0 and k % cfg.output.xdmf_every == 0:
                w.write(k)
            if show is not None:
                show(step=k, g=f"{cfg.g:g}", delta_r=f"{obs.delta_r:.5f}",
                     energy=f"{pt.data['energy']:.10g}", stability=stability_text(stab_row),
                     event=last_event[0])
            elif log:
                log(f"step {k}: energy {pt.data['energy']:.10g}, delta_r "
                    f"{obs.delta_r:.4g}, {pt.data['negative_directions']} unstable "
                    f"directions, eta {pt.data['eta']:.3g}")
        return monitor

    def note(msg):
        """A message of the descent; a push off a saddle is its event."""
        if msg.startswith("push"):
            last_event[0] = msg.split(":")[0]
        if log:
            log(msg)

    status = "failed"
    write_error = None
    stability = point_stability
    try:
        branch, problem, stability, carried = settle(
            problem, point_stability, cfg.descent, monitor_for, run.rows,
            stop=lambda pt: touching(run.rows[-1]), log=note,
            full_disk=_full_disk(cfg, th, problem, source_cfg),
            feasible=start.get("polished", True))
        run.problem = problem
        if branch.status == "stopped":
            branch.status = "contact"
            branch.message = ("the free boundary touches itself: stopped there" +
                              (" (no contact mechanics in the model)" if problem.contact is None
                               else " (through the contact barrier: a failure)"))
            if problem.contact is not None:
                branch.status = "failed"
        run.branch = branch
        status = branch.status
        last = run.rows[-1]
        info["final"] = landed_state(last, branch.points[-1].data["energy"],
                                     problem.observables().curves(), problem.probe.half)
        if carried is not None:
            info["carried"] = {**carried, "domain": "disk",
                               "fields": "disk/" if fields["writer"] is not None else None}
            info["final"]["domain"] = "disk"
        info["message"] = branch.message
    except KeyboardInterrupt:
        status = "interrupted"
        raise
    except OSError as e:  # a full disk: the complete rows stay, run.json names the file
        write_error = e
        info.update(failure_reason="output", message=describe_os_error(e))
        raise
    finally:
        info.update(status=status, steps=len(run.rows),
                    finished=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()))
        if out is not None:
            # with a write error pending, the others are not allowed to hide it
            quiet = contextlib.suppress(OSError) if write_error else contextlib.nullcontext()
            if fields["writer"] is not None:
                with quiet:
                    fields["writer"].write(max(len(run.rows) - 1, 0))
                fields["writer"].close()
            csv.close()
            with quiet:
                write_json(Path(out) / "run.json", info, comm)
        if stability is not point_stability:
            stability.destroy()
        point_stability.destroy()
    return run


__all__ = ["RelaxConfig", "RelaxRun", "relax", "own_problem", "STARTS"]
