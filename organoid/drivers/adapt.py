"""Resolution at the furrows: the branch carried onto meshes refined where its furrows are.

Level 0 is the run of the configuration (organoid.drivers.postbuckle, arclength), from
g = 1 or from the FE critical point.  Its state where delta_r first reaches
`restart_delta_r` (on the wrinkle branch, before the loss of stability) is the restart
state.  Each further level

  1. finds the furrows of the restart state (local minima of the deformed radius over
     Theta, organoid.fem.observables.furrow_angles);
  2. refines the previous level's mesh once in a window of half-width `half_width` in
     Theta around every furrow, in the outer `depth` of the cortex (DOLFINx `refine` on
     the marked cells' edges, fem.mesh.refine_near_surface); every furrow is refined
     alike, so that the mesh does not prefer the furrow that will localise;
  3. carries the restart state onto the refined mesh (organoid.numerics.transfer), corrects it
     at the same g and follows the branch from there by arclength with the stability of
     every state and the events, as at level 0.

With options.secondary every level also follows the branch bifurcating where the wrinkle
loses stability (organoid.drivers.branch.follow_secondary: the localised states).

So the window is refined once more at every level (cell size h / 2^k there) and the events
(fold, loss of stability, the surface-stretch thresholds) are measured at every level: their
convergence is the evidence that they are resolved.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from ..params import ParameterError
from ..fem import compat
from ..fem.mesh import refine_near_surface, transfer_refined
from ..fem.observables import CSV_COLUMNS, furrow_angles
from ..fem.output import write_csv, write_json
from .branch import follow_secondary, run_arclength
from .config import PostbuckleConfig
from .postbuckle import branch_setup, postbuckle, stroh_threshold
from .rows import state_row
from .snap import LANDED_UP, SnapOptions, after_snap


@dataclass(frozen=True)
class AdaptOptions:
    levels: int = 2               # refinements after the base mesh
    restart_delta_r: float = 0.04  # carry the branch over where delta_r first reaches this
    half_width: float = 0.12      # Theta half-width of the window around every furrow
    depth: float = 0.5            # outer fraction of the cortex refined
    secondary: bool = False       # at every level also follow the branch where stability
                                  # is lost (drivers.branch.follow_secondary; rows branch 1)

    def validate(self):
        return _check_refinement(self, ("restart_delta_r", "half_width", "depth"))


def _check_refinement(opt, positive):
    """opt itself if its levels are an integer >= 1, the fields `positive` numbers > 0 and
    its depth a fraction of the cortex; ParameterError otherwise."""
    if int(opt.levels) != opt.levels or opt.levels < 1:
        raise ParameterError(f"levels must be an integer >= 1, got {opt.levels!r}")
    for name in positive:
        v = getattr(opt, name)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ParameterError(f"{name} must be a number > 0, got {v!r}")
    if opt.depth > 1:
        raise ParameterError(f"depth is a fraction of the cortex, got {opt.depth!r}")
    return opt


# the columns of every level's branch (adapt.csv: one row per converged state)
ROW_KEYS = ("branch", "g", "delta_r", "s", "stable", "negative_directions", "lambda_min",
            "m_lambda_min", "furrow_stretch", "energy_num", "negative_directions_antisymmetric",
            "eigen_check", "neutral_directions", "contact_pairs", "min_distance")


@dataclass
class AdaptLevel:
    level: int
    cells: int
    dofs: int
    h_min: float                  # smallest cell diameter (in the refined windows)
    furrows: list                 # Theta of the furrows refined around (level >= 1)
    g_start: float
    status: str
    events: list
    rows: list = field(default_factory=list)
    wall_time: float = math.nan
    secondary: dict | None = None  # follow_secondary's summary (options.secondary)
    message: str = ""             # why the level's run ended (its Branch's), "" if it did not fail
    reason: str | None = None     # the named reason of a failed solver, if it has one

    def first(self, kind: str, key: str = "g"):
        e = next((e for e in self.events if e["type"] == kind), None)
        return None if e is None else e.get(key)

    def first_contact(self, key: str = "g"):
        """The first state of the level's branch with active self-contact pairs (IPC)."""
        r = next((r for r in self.rows if r.get("branch") == 0
                  and (r.get("contact_pairs") or 0) not in ("", 0)), None)
        return None if r is None else r.get(key)

    def summary(self) -> dict:
        return {"level": self.level, "cells": self.cells, "dofs": self.dofs,
                "h_min": self.h_min, "furrows": self.furrows, "g_start": self.g_start,
                "status": self.status,
                "g_stability_lost": self.first("stability_lost"),
                "delta_r_stability_lost": self.first("stability_lost", "delta_r"),
                "m_lost_to": self.first("stability_lost", "m_lambda_min"),
                "g_fold": self.first("fold"), "delta_r_fold": self.first("fold", "delta_r"),
                "g_crease": self.first("crease_threshold"),
                "g_biot": self.first("biot_threshold"),
                "g_contact": self.first_contact(),
                "delta_r_contact": self.first_contact("delta_r"),
                "wall_time": self.wall_time, "events": self.events,
                "secondary": self.secondary, "message": self.message,
                "reason": self.reason}


def _row(obs, stab, s, branch=0) -> dict:
    d = {**obs.as_dict(), **{k: v for k, v in stab.items() if k != "event"}, "s": s,
         "branch": branch}
    return {k: d.get(k, "") for k in ROW_KEYS}


def _h_min(om) -> float:
    tdim = om.mesh.topology.dim
    n = om.mesh.topology.index_map(tdim).size_local
    h = compat.cell_diameters(om.mesh, np.arange(n, dtype=np.int32))
    return om.mesh.comm.allreduce(float(np.min(h, initial=np.inf)), op=compat.MPI.MIN)


def _level_info(om, disc):
    cells = om.mesh.topology.index_map(om.mesh.topology.dim).size_global
    return cells, disc.n_dofs, _h_min(om)


class NoRestartState(RuntimeError):
    """The level-0 branch ended before delta_r reached the restart value."""


def adaptive_branch(config: PostbuckleConfig, options: AdaptOptions = AdaptOptions(),
                    comm=None, log=None) -> list:
    """The branch of `config` (method arclength) at level 0 and on `options.levels` meshes
    refined at its furrows (module docstring).  Returns [AdaptLevel].  With config.output.out set,
    level 0 writes the usual observables.csv / run.json there, and OUT/adapt.csv (every
    state of every level) and OUT/adapt.json (the levels) are rewritten after every level,
    so that a failure or an interrupt keeps the finished levels; a level whose arclength
    run fails keeps its rows and events and ends the study (its status "failed")."""
    opt = options.validate()
    cfg = config.with_(continuation={"method": "arclength"}, study={"secondary": opt.secondary})
    comm = compat.MPI.COMM_WORLD if comm is None else comm
    out = cfg.output.out
    th = stroh_threshold(cfg)
    restart = {}

    def keep_restart(g, run):
        if not restart and run.observables[-1].delta_r >= opt.restart_delta_r:
            restart.update(array=run.w.x.array.copy(), g=float(g))

    t0 = time.perf_counter()
    run0 = postbuckle(cfg, on_state=keep_restart, comm=comm)
    # the restart state lives on level 0's own problem (its stability is destroyed)
    problem, stability = run0.problem, None
    study = cfg.branch_study()
    cells, dofs, h = _level_info(problem.om, problem.disc)
    levels = [AdaptLevel(0, cells, dofs, h, [], 1.0, run0.info.get("status", "failed"),
                         list(run0.info.get("events", [])),
                         [_row(o, st, math.nan, b) for o, st, b in
                          zip(run0.observables, run0.stability, run0.branches)],
                         time.perf_counter() - t0, run0.info.get("secondary"),
                         run0.info.get("message") or "", run0.info.get("failure_reason"))]

    def write(status):
        if out is not None:
            write_study(out, cfg, opt, levels, status, comm)

    def run_levels():
        nonlocal problem, stability
        if not restart:
            raise NoRestartState(f"the level-0 branch ended (status {levels[0].status}) "
                                 f"before delta_r reached {opt.restart_delta_r:g}: nothing "
                                 "to refine at")
        g = restart["g"]
        _set_state(problem, restart["array"], g)
        for k in range(1, int(opt.levels) + 1):
            t0 = time.perf_counter()
            problem, stability, furrows = _refined(problem, stability, cfg, th, opt, g)
            cells, dofs, h = _level_info(problem.om, problem.disc)
            if log:
                log(f"level {k}: {cells} cells, {dofs} dofs, h_min {h:.3g}, furrows at Theta "
                    + ", ".join(f"{t:.3f}" for t in furrows))
            rows = LevelRows(problem.w)
            br = run_arclength(problem, study, stability, rows, log, polish=True)
            level = AdaptLevel(k, cells, dofs, h, furrows, g, br.status, br.data["events"],
                               rows.rows, message=br.message or "", reason=br.reason)
            levels.append(level)
            pre_loss = br.data.pop("pre_loss", None)
            if pre_loss is not None:
                if opt.secondary and br.status != "failed":
                    rows.branch = 1
                    level.secondary = follow_secondary(problem, study, stability, rows, log,
                                                       pre_loss)
                else:
                    pre_loss[0].destroy()
            level.wall_time = time.perf_counter() - t0
            write("running")
            if br.status == "failed" or rows.start is None:
                return "failed"
            _set_state(problem, rows.start, g)
        return "completed"

    _run_study(run_levels, write, lambda: _destroy(stability))
    return levels


def _set_state(problem, array, g):
    """The state `array` (of problem.w's dofs) at growth g."""
    problem.w.x.array[:] = array
    problem.w.x.scatter_forward()
    problem.set_g(g)


def _run_study(run_levels, write, release):
    """write("running"), then run_levels() -> the study's status, "completed" or "failed";
    after it, whatever happens, release() and write(status) ("interrupted" on an
    interrupt, "failed" on an exception, raised again), so that the finished levels are
    kept."""
    status = "failed"
    try:
        write("running")
        status = run_levels()
    except KeyboardInterrupt:
        status = "interrupted"
        raise
    finally:
        release()
        write(status)


def _refined(problem, stability, cfg, th, opt, g, everywhere=False):
    """(problem, StateStability, furrows) on the mesh of `problem` refined once around
    the furrows of its state (opt.half_width, opt.depth; everywhere: the whole cortex),
    that state carried over at g; the old stability is destroyed."""
    curves = problem.observables().curves()
    furrows = [float(t) for t in furrow_angles(curves.theta_free, curves.r_free)]
    if everywhere:
        om = refine_near_surface(problem.om, 1.0, 1)
    else:
        windows = [(t - opt.half_width, t + opt.half_width) for t in furrows]
        om = refine_near_surface(problem.om, opt.depth, 1, theta_windows=windows)
    fine, fine_stability, _ = branch_setup(cfg, om, th)
    _set_state(fine, transfer_refined(problem.w, fine.disc.W, problem.om, om).x.array, g)
    _destroy(stability)
    return fine, fine_stability, furrows


def write_study(out, cfg, opt, levels, status, comm):
    """OUT/adapt.csv and OUT/adapt.json (rank 0; both rewritten whole, atomically)."""
    write_json(Path(out) / "adapt.json",
               {"params": cfg.params.as_dict(), "resolution": cfg.mesh.resolution,
                "element": cfg.solver.element, "switch": cfg.continuation.switch,
                "imperfection": cfg.imperfection, "stop_delta_r": cfg.continuation.stop_delta_r,
                "fold_return": cfg.continuation.fold_return, "options": asdict(opt), "status": status,
                "source": "organoid.drivers.adapt.adaptive_branch",
                "levels": [lv.summary() for lv in levels]}, comm)
    write_csv(Path(out) / "adapt.csv", ("level",) + ROW_KEYS,
              [{"level": lv.level, **r} for lv in levels for r in lv.rows], comm)


class LevelRows:
    """The rows of one refinement level (recorder of run_arclength / follow_secondary);
    `start` keeps the corrected restart state, where the next level starts."""

    def __init__(self, w):
        self.w, self.rows, self.start, self.branch = w, [], None, 0

    def point(self, state, obs, stab):
        if self.start is None and self.branch == 0:
            self.start = self.w.x.array.copy()
        self.rows.append(_row(obs, stab, state.s, branch=self.branch))

    def event(self, ev, k):
        pass


def _destroy(stability):
    if stability is not None:
        stability.destroy()


# The state after the snap, resolved: the landed state of an --after-snap run carried onto
# meshes refined at its furrows, relaxed again at the same g_snap and followed both ways
# on each (its sulci, depth, energy, contact and the lower end of its hysteresis loop per
# level: their mesh convergence).

LANDING_WHERE = ("furrows", "cortex")
# the IPC barrier of the refined levels: "mesh", each level's own mesh-size rule (dhat
# shrinks with the cells, as on any run); "run", level 0's dhat and kappa kept, so that
# the levels differ in the discretisation only and the barrier's share of a change is
# the difference between the two
LANDING_DHAT = ("mesh", "run")


@dataclass(frozen=True)
class LandingOptions:
    levels: int = 2               # refinements after the run's own mesh
    half_width: float = 0.12      # Theta half-width of the window around every furrow
    depth: float = 0.5            # outer fraction of the cortex refined
    # "furrows": in the windows around the furrows of the landed state; "cortex": the whole
    # cortex (half_width and depth unused), which prefers no furrow
    where: str = "furrows"
    dhat: str = "mesh"            # LANDING_DHAT
    # go on from the levels of an earlier study of the same run in OUT (their landed
    # states saved there, LANDED_STATE) instead of computing them again
    resume: bool = False

    def validate(self):
        if self.where not in LANDING_WHERE:
            raise ParameterError(f"where must be one of {', '.join(LANDING_WHERE)}, got "
                                 f"{self.where!r}")
        if self.dhat not in LANDING_DHAT:
            raise ParameterError(f"dhat must be one of {', '.join(LANDING_DHAT)}, got "
                                 f"{self.dhat!r}")
        return _check_refinement(self, ("half_width", "depth"))


class NoLandedState(RuntimeError):
    """The run has no stable landed state on its own mesh to refine (a half-domain run
    whose landing was carried onto the full disk has not)."""


@dataclass
class LandingLevel:
    level: int
    cells: int
    dofs: int
    h_min: float
    furrows: list                 # Theta of the furrows refined around (level >= 1)
    after_snap: dict              # organoid.drivers.snap.after_snap's record on this mesh
    rows: list = field(default_factory=list)   # the followed landed states (level >= 1)
    wall_time: float = math.nan
    contact_barrier: dict | None = None         # the level's IPC barrier (None: no contact)

    @property
    def status(self) -> str:
        landed = self.after_snap.get("landed") or {}
        return "landed" if landed.get("stable") else "not_landed"

    def summary(self) -> dict:
        landed = self.after_snap.get("landed") or {}
        loop = self.after_snap.get("hysteresis") or {}
        return {"level": self.level, "cells": self.cells, "dofs": self.dofs,
                "h_min": self.h_min, "furrows": self.furrows, "status": self.status,
                "g_snap": self.after_snap.get("g_snap"), "landed": landed,
                "hysteresis": loop, "descent": self.after_snap.get("descent"),
                "wall_time": self.wall_time, "contact_barrier": self.contact_barrier,
                "after_snap": self.after_snap}


class LandingRows:
    """The followed states of one level (after_snap's recorder); `landed` keeps the
    first state of the branch going up, the landed state at g_snap."""

    def __init__(self, w):
        self.w, self.rows, self.landed, self.branch = w, [], None, 0

    def point(self, state, obs, stab):
        if self.landed is None and self.branch == LANDED_UP:
            self.landed = self.w.x.array.copy()
        self.rows.append(state_row(obs, stab, state.iterations, math.nan, state.s,
                                   self.branch))

    def event(self, ev, k):
        pass

    def restart_clock(self):
        pass


# the landed state of a level (level 0: the run's), per rank, in OUT/landing_level<k>/: a
# resumed study starts from the last one (the same mesh on the same ranks: checked).  Per
# rank, not drivers.states' partition-free layout: that keys a cell by its input index,
# which the cells of a refined mesh do not have
LANDED_STATE = "landed_state.rank{rank}of{size}.npy"
# what must agree between a study and the one it resumes (landing.json)
RESUME_KEYS = ("params", "resolution", "element", "contact", "contact_samples")
# what a record without the key was made with: the node polyline's barrier
RESUME_DEFAULTS = {"contact_samples": 2}
RESUME_OPTIONS = ("half_width", "depth", "where", "dhat")


class ResumeError(ParameterError):
    """The study in OUT cannot be resumed by this one (another run, other options, a
    landed state not saved or of another mesh or rank count)."""


def _state_path(out: Path, level: int, comm) -> Path:
    return out / f"landing_level{level}" / LANDED_STATE.format(rank=comm.rank,
                                                                size=comm.size)


def save_landed(out: Path, level: int, array, comm):
    """The landed state of `level` (this rank's dofs, ghosts included), written atomically
    beside the level's other files."""
    from ..paths import atomic_write
    d = out / f"landing_level{level}"
    if comm.rank == 0:
        d.mkdir(exist_ok=True)
    comm.barrier()
    path = _state_path(out, level, comm)
    with atomic_write(path) as tmp:
        with open(tmp, "wb") as f:
            np.save(f, np.asarray(array))


def _collective_check(comm, ok: bool, message: str):
    """Raise ResumeError on every rank if any rank's check failed."""
    if not comm.allreduce(bool(ok), op=compat.MPI.LAND):
        raise ResumeError(message)


def load_landed(out: Path, level: int, size: int, comm) -> np.ndarray:
    """The saved landed state of `level` for a state of `size` local dofs (ResumeError,
    on every rank, if it is missing or of another mesh)."""
    path = _state_path(out, level, comm)
    array = np.load(path) if path.exists() else None
    _collective_check(comm, array is not None,
                      f"no saved landed state of level {level} for {comm.size} rank(s) in "
                      f"{path.parent} (the study ran on other ranks, or before states were "
                      "saved)")
    _collective_check(comm, array.shape == (size,),
                      f"the saved landed state of level {level} has {array.shape[0]} dofs "
                      f"on rank {comm.rank}, this mesh {size}: another mesh")
    return array


def resumed_levels(out: Path, cfg: PostbuckleConfig, opt: LandingOptions) -> list:
    """The landed levels of the earlier study in OUT that this one goes on from (up to the
    first that did not land), as LandingLevel records with their rows (landing.json,
    landing.csv); [] without one.  ResumeError if it is another study."""
    import csv
    import json
    path = out / "landing.json"
    if not path.exists():
        return []
    info = json.loads(path.read_text())
    mine = {"params": cfg.params.as_dict(), "resolution": cfg.mesh.resolution,
            "element": cfg.solver.element, "contact": cfg.study.contact,
            "contact_samples": cfg.study.contact_samples}
    for k in RESUME_KEYS:
        recorded = info.get(k, RESUME_DEFAULTS.get(k))
        if recorded != mine[k]:
            raise ResumeError(f"{path}: another run ({k} {recorded!r}, this one "
                              f"{mine[k]!r}); give --overwrite to replace it")
    theirs = info.get("options") or {}
    for k in RESUME_OPTIONS:
        if theirs.get(k) != getattr(opt, k):
            raise ResumeError(f"{path}: another study ({k} {theirs.get(k)!r}, this one "
                              f"{getattr(opt, k)!r}); give --overwrite to replace it")
    rows = {}
    csv_path = out / "landing.csv"
    if csv_path.exists():
        with open(csv_path, newline="") as f:
            for r in csv.DictReader(f):
                rows.setdefault(int(r.pop("level")), []).append(r)
    levels = []
    for s in info.get("levels", []):
        if s["status"] != "landed":   # it and what follows are computed again
            break
        levels.append(LandingLevel(s["level"], s["cells"], s["dofs"], s["h_min"],
                                   s["furrows"], s["after_snap"], rows.get(s["level"], []),
                                   s["wall_time"], s["contact_barrier"]))
    return levels[:int(opt.levels) + 1]


def _saved_prefix(out: Path, done: list, comm) -> list:
    """The first of the `done` levels whose landed states are saved for this rank count
    (a study stopped between a level's record and its state goes on from the level
    before); ResumeError if not even level 0's is."""
    n = 0
    while n < len(done) and comm.allreduce(_state_path(out, done[n].level, comm).exists(),
                                           op=compat.MPI.LAND):
        n += 1
    if n == 0:
        raise ResumeError(f"no saved landed state in {out} for {comm.size} rank(s) (the "
                          "study ran on other ranks, or before states were saved); give "
                          "--overwrite to run it again")
    return done[:n]


def _resume(cfg, fine_cfg, opt, th, out, done: list, comm, log):
    """(problem, stability) of the last of the `done` levels, its landed state set at
    g_snap: level 0's mesh built as the run builds it, every later one refined as the study
    refined it (checked against its record), each landed state read back."""
    from .postbuckle import branch_mesh
    g_snap = done[0].after_snap["g_snap"]
    problem, stability, _ = branch_setup(cfg, branch_mesh(cfg, th, comm), th)
    for lv in done:
        if lv.level > 0:
            problem, stability, furrows = _refined(problem, stability, fine_cfg, th, opt,
                                                   g_snap, everywhere=opt.where == "cortex")
            cells, dofs, _ = _level_info(problem.om, problem.disc)
            _collective_check(comm, (cells, dofs) == (lv.cells, lv.dofs) and np.allclose(
                furrows, lv.furrows, atol=1e-12),
                f"level {lv.level} refined again has {cells} cells and {dofs} dofs, the "
                f"study's {lv.cells} and {lv.dofs}: another mesh")
        _set_state(problem, load_landed(out, lv.level, problem.w.x.array.size, comm), g_snap)
        if log:
            log(f"resumed: level {lv.level}'s landed state read back ({lv.dofs} dofs)")
    return problem, stability


def refined_landings(config: PostbuckleConfig, options: LandingOptions = LandingOptions(),
                     comm=None, log=None) -> list:
    """The run `config` (study.after_snap; half domain or full disk) as level 0, then its
    landed state carried onto `options.levels` meshes refined once more at every level
    around the state's furrows (options.where "cortex": in the whole cortex): on each,
    after_snap from the carried state at the run's g_snap (polish, descent to a stable
    state, followed both ways).  Returns
    [LandingLevel].  With config.output.out set, level 0 writes the run's own files there,
    and OUT/landing.csv (the followed states of every refined level) and
    OUT/landing.json (every level's record) are rewritten after every level, so that a
    failure or an interrupt keeps the finished levels; a level whose descent does not land
    on a stable state ends the study.  The descents of level k go to
    OUT/landing_level<k>/snap_descent.csv.  options.dhat "run" keeps level 0's IPC
    barrier (dhat, kappa) on the refined levels instead of each mesh's own.  Every level's
    landed state is saved (LANDED_STATE); options.resume goes on from the landed levels
    of an earlier study of the same run in OUT (resumed_levels) without computing them
    again (the run's own files there are kept as they are)."""
    opt = options.validate()
    if not config.study.after_snap:
        raise ParameterError("refining the landed state needs the snap (study.after_snap)")
    if opt.dhat == "run" and config.study.contact != "ipc":
        raise ParameterError("keeping the run's barrier (dhat run) needs contact ipc")
    cfg = config
    comm = compat.MPI.COMM_WORLD if comm is None else comm
    out = None if cfg.output.out is None else Path(cfg.output.out)
    th = stroh_threshold(cfg)
    kept = {}

    def keep_landed(g, run):  # the landed state: the first state followed up from g_snap
        if not kept and run.branches[-1] == LANDED_UP:
            kept["array"] = run.problem.w.x.array.copy()

    done = resumed_levels(out, cfg, opt) if opt.resume and out is not None else []
    if done:
        done = _saved_prefix(out, done, comm)
    problem = stability = None
    t0 = time.perf_counter()
    if done:
        levels = done
        snap0 = done[0].after_snap
    else:
        run0 = postbuckle(cfg, on_state=keep_landed, comm=comm)
        problem, stability = run0.problem, None
        snap0 = run0.info.get("after_snap") or {}
        cells, dofs, h = _level_info(problem.om, problem.disc)
        levels = [LandingLevel(0, cells, dofs, h, [], snap0,
                               wall_time=time.perf_counter() - t0,
                               contact_barrier=_barrier(problem))]
    fine_cfg = cfg
    if opt.dhat == "run":
        b = levels[0].contact_barrier
        fine_cfg = replace(cfg, study=replace(cfg.study, contact_dhat=b["dhat"],
                                              contact_kappa=b["kappa"]))

    def write(status):
        if out is not None:
            write_landings(out, cfg, opt, levels, status, comm)

    def run_levels():
        nonlocal problem, stability
        landed0 = snap0.get("landed") or {}
        if not (snap0.get("status") == "done" and landed0.get("stable") and (kept or done)
                and snap0.get("domain", "half") == "half"):
            raise NoLandedState(
                "the run has no stable landed state on its own mesh to refine (after the "
                f"snap: {snap0.get('status', 'none')}, landed "
                f"{'stable' if landed0.get('stable') else 'not stable'}"
                f"{', on the full disk' if snap0.get('domain') == 'disk' else ''})")
        study = cfg.branch_study()
        g_snap = snap0["g_snap"]
        if not done:
            _set_state(problem, kept["array"], g_snap)
            if out is not None:
                save_landed(out, 0, kept["array"], comm)
        for k in range(len(levels), int(opt.levels) + 1):
            t0 = time.perf_counter()
            problem, stability, furrows = _refined(problem, stability, fine_cfg, th, opt,
                                                   g_snap, everywhere=opt.where == "cortex")
            cells, dofs, h = _level_info(problem.om, problem.disc)
            if log:
                log(f"landed state, level {k}: {cells} cells, {dofs} dofs, h_min {h:.3g}")
            level_out = None
            if out is not None:
                level_out = out / f"landing_level{k}"
                if comm.rank == 0:
                    level_out.mkdir(exist_ok=True)
                comm.barrier()
            rows = LandingRows(problem.w)
            start = problem.vector().copy()
            try:
                info = after_snap(problem, study, stability, rows, start, snap0["g_loss"],
                                  "refined_landing", SnapOptions(), out=level_out, log=log,
                                  g_c=snap0.get("g_c"))
            finally:
                start.destroy()
            level = LandingLevel(k, cells, dofs, h, furrows, info, rows.rows,
                                 time.perf_counter() - t0, _barrier(problem))
            levels.append(level)
            write("running")
            if level.status != "landed" or rows.landed is None:
                return "failed"
            if out is not None:
                save_landed(out, k, rows.landed, comm)
            _set_state(problem, rows.landed, g_snap)
        return "completed"

    if done:  # before the study's record is touched: a refusal leaves it as it was
        problem, stability = _resume(cfg, fine_cfg, opt, th, out, done, comm, log)
    _run_study(run_levels, write, lambda: _destroy(stability))
    return levels


def _barrier(problem) -> dict | None:
    return None if problem.contact is None else problem.contact.describe()


def write_landings(out, cfg, opt, levels, status, comm):
    """OUT/landing.csv and OUT/landing.json (rank 0; both rewritten whole, atomically)."""
    write_json(Path(out) / "landing.json",
               {"params": cfg.params.as_dict(), "resolution": cfg.mesh.resolution,
                "element": cfg.solver.element, "contact": cfg.study.contact,
                "contact_samples": cfg.study.contact_samples,
                "options": asdict(opt), "status": status,
                "source": "organoid.drivers.adapt.refined_landings",
                "levels": [lv.summary() for lv in levels]}, comm)
    write_csv(Path(out) / "landing.csv", ("level",) + tuple(CSV_COLUMNS),
              [{"level": lv.level, **r} for lv in levels for r in lv.rows], comm)


__all__ = ["AdaptOptions", "AdaptLevel", "adaptive_branch", "write_study", "NoRestartState",
           "ROW_KEYS", "LANDING_WHERE", "LANDING_DHAT", "LandingOptions", "LandingLevel",
           "NoLandedState", "refined_landings", "write_landings", "ResumeError",
           "resumed_levels", "save_landed", "load_landed", "LANDED_STATE"]
