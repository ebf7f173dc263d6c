"""The distinct equilibria at a fixed growth g (`organoid distinct`), by deflation
(organoid.numerics.deflation: Farrell, Birkisson and Funke 2015).

Starts: states of an earlier `postbuckle --save-states` run (rows of its observables.csv,
continued to g by Newton), the radial state at g (radial), (switch) the state
`organoid relax --switch` lands on (the energy descent of organoid.numerics.descent from
the radial state, pushed off it along a negative eigenvector), and (descents = K) the states
the same descent lands on from the radial state pushed along each of its K lowest
eigenvectors (symmetric sector; relax's push): the unstable modes of distinct wavenumbers,
whose m-fold symmetry the descent keeps until a push breaks it.  Each start is made an equilibrium at g by Newton and
is the first known solution; then from the guesses start +- push phi_k (phi_k the
eigenvectors of the `directions` lowest eigenvalues of the start's Hessian, symmetric
sector; push in units of the largest radial displacement of phi_k, as relax's pushes),
deflated Newton is run again and again, each converged state a new equilibrium deflated in
its turn, until it fails from that guess; the run ends when `count` states are known or
every guess has failed.  The deflation norm is int |u - u_i|^2 dV (the displacement: the
pressure is a multiplier of the incompressibility).

Every state found gets the stability of the full disk (both symmetry sectors of the half
disk: OrganoidProblem.state_stability), its energy (with the contact barrier), delta_r, its
wavenumber and sulci, its contact pairs, and its distance to the nearest other state in the
deflation norm (distinctness).  OUT/states.csv: one row per state (the observables.csv
columns, s = the state's index, plus STATE_COLUMNS); OUT/run.json: the parameters, the
starts, `attempts` (every Newton solve: start, guess, outcome new / known / failed, the
state found or met again, or the PETSc reason), `states` (one record each) and `distances`
(the matrix of the norms of the differences); the fields of every state in OUT/fields.xdmf
(time = the state's index).
"""
from __future__ import annotations

import contextlib
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..fem import compat
from ..fem.contact import ContactParams
from ..fem.energy import PAPER_MODEL
from ..fem.observables import CSV_COLUMNS
from ..fem.output import CsvLog, FieldWriter, write_json
from ..fem.problem import mass_form
from ..numerics.deflation import (DeflatedNewton, DeflationNorm, DeflationOptions,
                                  KnownSolutionError, ShiftedDeflation)
from ..numerics.descent import DescentOptions, descend
from ..numerics.newton import ConvergenceError, NewtonOptions
from ..numerics.petsctools import PREFIXES
from ..params import Params
from ..paths import collective, create_output_dir, describe_os_error
from .config import ConfigError, MeshConfig, OutputConfig, SolverConfig
from .landing import displacement_metric, landed_state, polish, push_scale
from .postbuckle import stroh_threshold
from .relax import RelaxConfig, load_run_state, own_problem, run_head, run_solver
from .rows import state_row
from .states import load_state, state_path

# the columns of states.csv beyond those of observables.csv
STATE_COLUMNS = ("state", "start", "guess", "energy", "sulci", "distance_nearest",
                 "nearest_state")


@dataclass(frozen=True)
class DistinctConfig:
    """Distinct equilibria at growth g: from the rows `rows` of the run in `source`, the
    radial state (radial), the state relax --switch lands on (switch) and the descents from
    the radial state pushed along its `descents` lowest eigenvectors, any of them; up to
    `count` states; guesses start +- push phi_k for the `directions` lowest eigenvectors of
    each start."""
    params: Params
    g: float
    model: object = PAPER_MODEL
    mesh: MeshConfig = field(default_factory=MeshConfig)
    solver: SolverConfig = field(default_factory=SolverConfig)
    source: Path | None = None
    rows: tuple = ()
    radial: bool = False
    switch: bool = False
    descents: int = 0
    count: int = 4
    directions: int = 1
    push: float = 0.05
    deflation: DeflationOptions = DeflationOptions()
    # the l2 line search (a secant minimisation of |F|^2 along the deflated step): with full
    # steps the deflated Newton of the organoid leaves the basins it is pushed into
    newton: NewtonOptions = NewtonOptions(max_it=50, linesearch="l2")
    descent: DescentOptions = DescentOptions()
    contact: ContactParams | None = None
    output: OutputConfig = field(default_factory=OutputConfig)

    def __post_init__(self):
        if not (isinstance(self.g, (int, float)) and math.isfinite(self.g) and self.g > 1):
            raise ConfigError("g", f"must be a finite number > 1, got {self.g!r}")
        if not (self.rows or self.radial or self.switch or self.descents):
            raise ConfigError("start", "needs rows of a source run, radial, switch or "
                                       "descents")
        if not (int(self.descents) == self.descents and 0 <= self.descents <= 10):
            raise ConfigError("descents", f"must be an integer in [0, 10], got "
                                          f"{self.descents!r}")
        if self.rows and self.source is None:
            raise ConfigError("source", "rows need the source run's directory")
        if not (int(self.count) == self.count and 1 <= self.count <= 100):
            raise ConfigError("count", f"must be an integer in [1, 100], got {self.count!r}")
        if not (int(self.directions) == self.directions and 0 <= self.directions <= 10):
            raise ConfigError("directions", f"must be an integer in [0, 10], got "
                                            f"{self.directions!r}")
        if not (math.isfinite(self.push) and self.push > 0):
            raise ConfigError("push", f"must be a finite number > 0, got {self.push!r}")

    def relax_config(self, row: int) -> RelaxConfig:
        """The relax configuration that reads row `row` of the source run."""
        return RelaxConfig(params=self.params, g=self.g, model=self.model, mesh=self.mesh,
                           solver=self.solver, start="from", source=self.source, row=row,
                           contact=self.contact)


@dataclass
class DistinctRun:
    config: DistinctConfig
    problem: object = None
    rows: list = field(default_factory=list)
    info: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """Every start was made an equilibrium and the search ran its course."""
        return self.info.get("status") in ("completed", "exhausted")


def _build(cfg: DistinctConfig, comm, th):
    """(problem, start records): the source run's problem with its first row's state, or a
    new one on cfg.mesh."""
    if cfg.rows:
        problem, first, _ = load_run_state(cfg.relax_config(cfg.rows[0]), comm, th)
        return problem, first
    return own_problem(cfg, th, comm), None


def _deflation_norm(problem):
    """int |u|^2 dV on the displacement block (zero on the pressure)."""
    import dolfinx.fem.petsc as fem_petsc
    mat = fem_petsc.assemble_matrix(compat.form(mass_form(problem.W, problem.om,
                                                          problem.model.geometry)))
    mat.assemble()
    return mat


def _directions(stability, k: int):
    """The eigenvectors of the k lowest eigenvalues of the symmetric sector at w."""
    if k <= 0:
        return []
    st = stability.st
    st.lowest(max(st.inertia().unstable, k))
    pairs = sorted(st.eigenvectors(), key=lambda t: t[0])
    for _, x in pairs[k:]:
        x.destroy()
    return [x for _, x in pairs[:k]]


def distinct(cfg: DistinctConfig, comm=None, log=None) -> DistinctRun:
    """The distinct equilibria at cfg.g (module docstring).  log(text): progress messages."""
    comm = compat.MPI.COMM_WORLD if comm is None else comm
    say = log or (lambda m: None)
    out = cfg.output.out
    th = stroh_threshold(cfg)
    problem, first = _build(cfg, comm, th)
    for row in cfg.rows[1:]:
        if not state_path(cfg.source, row).is_file():
            raise ConfigError("row", f"no saved state {state_path(cfg.source, row)} (run "
                                     "postbuckle --save-states)")
    if out is not None:  # after the source is read: a bad --from leaves nothing behind
        collective(comm, create_output_dir, out)
    problem.set_g(cfg.g)
    run = DistinctRun(config=cfg, problem=problem)
    info = run.info = {
        **run_head("distinct", cfg, problem, comm), "count": cfg.count,
        "directions": cfg.directions, "push": cfg.push,
        "deflation": {**asdict(cfg.deflation), "norm": "int |u - u_i|^2 dV (displacement)"},
        "newton": asdict(cfg.newton), "descent": asdict(cfg.descent),
        **run_solver(cfg, problem, th),
        "starts": [], "attempts": [], "states": [], "distances": [],
        "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "status": "running"}
    csv = writer = None
    if out is not None:
        write_json(Path(out) / "run.json", info, comm)
        csv = CsvLog(Path(out) / "states.csv", CSV_COLUMNS + STATE_COLUMNS, comm)
        if cfg.output.xdmf_every >= 0:
            writer = FieldWriter(Path(out), problem.om, problem.w, problem.dX)
    stability = problem.state_stability()
    evaluator = problem.observables()
    probe = problem.probe
    norm_mat = _deflation_norm(problem)
    deflation = ShiftedDeflation(DeflationNorm(matrix=norm_mat), cfg.deflation)
    solver = problem.newton(cfg.newton, prefix=PREFIXES["deflation"])
    newton = DeflatedNewton(solver, deflation)
    x = problem.vector()
    found = []        # (Vec, record) of every state
    status, write_error = "failed", None

    def record(start: str, guess: str, its: int, wall: float):
        """The state in w, a new distinct one: its row (written at once, with its distance
        to the nearest state found before it) and its record."""
        i = len(found)
        obs = evaluator.evaluate(cfg.g)
        stab = stability.at((("distinct", i), cfg.g), eigenpairs=True)
        row = state_row(obs, stab, its, wall, float(i))
        energy = row["energy_num"]  # with the contact barrier's (organoid.fem.observables)
        land = landed_state(row, energy, evaluator.curves(), probe.half)
        earlier = [(_distance(x, v), j) for j, (v, _) in enumerate(found)]
        near = min(earlier) if earlier else (math.nan, "")
        row.update(state=i, start=start, guess=guess, energy=energy, sulci=land["sulci"],
                   distance_nearest=near[0], nearest_state=near[1])
        found.append((x.copy(), row))
        run.rows.append(row)
        if csv is not None:
            csv.write(row)
        info["states"].append({"state": i, "start": start, "guess": guess,
                               "newton_iterations": its, **land,
                               "lambda_min": stab.get("lambda_min"),
                               "lambda_min_sector": stab.get("lambda_min_sector"),
                               "m_lambda_min": stab.get("m_lambda_min"),
                               "negative_directions_antisymmetric":
                                   stab.get("negative_directions_antisymmetric"),
                               "eigen_check": stab.get("eigen_check"),
                               "distance_nearest_earlier": near[0],
                               "nearest_earlier_state": near[1]})
        if writer is not None:
            writer.write(float(i))
        say(f"state {i} ({start}, {guess}): energy {energy:.10g}, delta_r "
            f"{obs.delta_r:.4g}, {land['sulci']} sulci, "
            f"{'stable' if land['stable'] else 'unstable'} "
            f"({land['negative_directions']} negative directions)"
            + ("" if not earlier else f", {near[0]:.3g} from state {near[1]}"))

    def _distance(a, b) -> float:
        d = a.copy()
        d.axpy(-1.0, b)
        try:
            return deflation.norm(d)
        finally:
            d.destroy()

    def attempt(start: str, guess: str) -> str:
        """Deflated Newton from the state in w: "new" (recorded), "known" (it converged to
        a state found before) or "failed"."""
        t0 = time.perf_counter()
        entry = {"start": start, "guess": guess}
        info["attempts"].append(entry)
        try:
            its = newton.solve()
        except KnownSolutionError as e:
            say(f"{start}, {guess}: {e}")
            entry.update(outcome="known", state=e.index, iterations=e.iterations)
            return "known"
        except ConvergenceError as e:
            say(f"{start}, {guess}: {e}")
            entry.update(outcome="failed", reason=e.reason, iterations=e.iterations,
                         residual=e.residual)
            return "failed"
        entry.update(outcome="new", state=len(found), iterations=its)
        record(start, guess, its, time.perf_counter() - t0)
        return "new"

    try:
        starts = []   # (label, Vec) of the equilibria the guesses are made from
        for row in cfg.rows:
            if row != cfg.rows[0]:
                load_state(problem.w, state_path(cfg.source, row))
            label = f"from row {row}"
            info["starts"].append({**(first if row == cfg.rows[0] else
                                      {"type": "from", "source": str(cfg.source),
                                       "row": int(row)})})
            starts.append((label, x.copy()))
        if cfg.radial:
            problem.set_radial(cfg.g)
            info["starts"].append({"type": "radial", "g": cfg.g})
            starts.append(("radial", x.copy()))
        failed_starts = []

        def land(label: str, record: dict):
            """The energy descent from the state in w (relax's, with its stability record
            at every step: the eigen-solver's history, and so its pushes, are relax's); its
            landed state a start, or a failed start."""
            say(f"{label}: descent at g = {cfg.g:g}")
            br = descend(problem.continuation_problem(), displacement_metric(problem.om),
                         stability.descent_stability(), cfg.descent, scale=push_scale(probe),
                         monitors=[lambda pt: stability.at(((label, pt.index), cfg.g))],
                         log=say)
            info["starts"].append({**record, "descent_status": br.status,
                                   "descent_steps": len(br.points) - 1,
                                   "descent_message": br.message})
            if br.status == "completed":
                starts.append((label, x.copy()))
            else:
                failed_starts.append(f"{label} (descent {br.status})")

        if cfg.switch:
            problem.set_radial(cfg.g)
            polish(problem, say)
            land("switch", {"type": "switch"})
        if cfg.descents:
            problem.set_radial(cfg.g)
            polish(problem, say)
            radial = x.copy()
            phis = _directions(stability, cfg.descents)
            try:
                for k, phi in enumerate(phis):
                    radial.copy(x)
                    x.axpy(cfg.descent.push / push_scale(probe)(phi), phi)
                    x.ghostUpdate(addv=compat.PETSc.InsertMode.INSERT,
                                  mode=compat.PETSc.ScatterMode.FORWARD)
                    land(f"descent phi_{k}", {"type": "descent", "direction": k,
                                              "push": cfg.descent.push})
            finally:
                radial.destroy()
                for phi in phis:
                    phi.destroy()
        for label, vec in starts:
            if len(found) >= cfg.count:
                break
            vec.copy(x)
            x.ghostUpdate(addv=compat.PETSc.InsertMode.INSERT,
                          mode=compat.PETSc.ScatterMode.FORWARD)
            outcome = attempt(label, "start")
            if outcome != "new":
                if outcome == "failed":
                    failed_starts.append(label)
                continue
            phis = _directions(stability, cfg.directions)
            base = x.copy()
            try:
                for k, phi in enumerate(phis):
                    size = push_scale(probe)(phi)
                    for side in (+1, -1):
                        guess = f"{'+' if side > 0 else '-'}{cfg.push:g} phi_{k}"
                        while len(found) < cfg.count:
                            base.copy(x)
                            x.axpy(side * cfg.push / size, phi)
                            x.ghostUpdate(addv=compat.PETSc.InsertMode.INSERT,
                                          mode=compat.PETSc.ScatterMode.FORWARD)
                            if attempt(label, guess) != "new":
                                break
            finally:
                base.destroy()
                for phi in phis:
                    phi.destroy()
        for _, vec in starts:
            vec.destroy()
        status = "completed" if len(found) >= cfg.count else "exhausted"
        info["message"] = (f"{len(found)} distinct state(s)"
                           + ("" if status == "completed" else
                              f" of the {cfg.count} asked for: deflated Newton failed from "
                              "every guess after them"))
        if failed_starts:
            status = "failed"
            info["message"] += (f"; Newton at g = {cfg.g:g} failed from "
                                f"{', '.join(failed_starts)}")
    except KeyboardInterrupt:
        status = "interrupted"
        raise
    except ConvergenceError as e:
        info.update(failure_reason=e.reason, message=str(e))
        raise
    except OSError as e:
        write_error = e
        info.update(failure_reason="output", message=describe_os_error(e))
        raise
    finally:
        info["distances"] = [[_distance(a, b) for b, _ in found] for a, _ in found]
        info.update(status=status, n_states=len(found),
                    finished=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()))
        if out is not None:
            quiet = contextlib.suppress(OSError) if write_error else contextlib.nullcontext()
            if writer is not None:
                writer.close()
            csv.close()
            with quiet:
                write_json(Path(out) / "run.json", info, comm)
        for vec, _ in found:
            vec.destroy()
        solver.destroy()
        deflation.destroy()
        norm_mat.destroy()
        stability.destroy()
    return run


__all__ = ["DistinctConfig", "DistinctRun", "distinct", "STATE_COLUMNS"]
