"""A crease nucleated from a seeded defect, and its energy against the smooth state.

On a half-disk mesh refined near the free boundary around Theta = 0, with the IPC
self-contact barrier in the energy (a furrow on the axis touches its own mirror image):

1. up: the problem with the defect of organoid.fem.imperfection (an inward dent of depth
   eps and angular width w at R = 1, Theta = 0) is followed in g from g_start to g_stop in
   steps dg.  At each g Newton from the state of the previous g; where it fails, or lands
   on a state with a negative direction, the descent of organoid.numerics.descent (never
   raising the energy) takes it to a stable state.  Every state is recorded with its
   energy, the furrow depth at Theta = 0, the contact pairs and contact length, and its
   stability on the full disk (both symmetry sectors).  The crease onset is the first g at
   which the free boundary is in contact at the defect.
2. compare: the same mesh without the defect (the perfect problem).  Its smooth state at g
   is the radial one (Newton from the radial solution; its stability recorded: unstable
   past the wrinkle threshold).  From every creased state of (1) the perfect problem is
   relaxed at the same g; where it stays creased (in contact), it is a creased state of
   the perfect body, and its energy is compared with the radial state's, both with the
   barrier term included.  From the lowest such g the creased state is followed down in g
   until it opens (no contact; the step halved
   twice there) or g_floor.  g_E, the g where the energies cross, is
   interpolated linearly between the two computed g that bracket it (said so).

Nothing here tunes the defect or the mesh: the caller gives them and the result says what
happened, including no crease before g_stop.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from .. import __version__
from ..fem import compat
from ..fem.contact import ContactParams, near_contact
from ..fem.energy import PAPER_MODEL
from ..fem.imperfection import DEFAULT_DEFECT_WIDTH, check_compatible, defect_imperfection
from ..fem.mesh import build_mesh, refine_near_surface
from ..fem.problem import OrganoidProblem
from ..fem.spaces import DEFAULT_ELEMENT
from ..numerics.descent import DescentOptions, descend
from ..params import Params
from .config import ConfigError
from .landing import displacement_metric, polish, push_scale, sulci
from .postbuckle import stroh_threshold

# the sizes of a push off a fold (largest radial displacement, in units of the outer radius)
PUSHES = (2e-3, 5e-3, 1e-2, 2e-2)
# the proximal weights tried, in turn, to carry a state onto another g (Settler.project)
PROJECTION_ETAS = (1e2, 1e3, 1e4, 1e5, 1e6)
UP_COLUMNS = ("g", "how", "descent_steps", "energy", "depth0", "delta_r", "contact_pairs",
              "contact_length", "min_distance", "sulci", "stable", "negative_directions",
              "negative_directions_antisymmetric", "lambda_min", "eigen_check")
COMPARE_COLUMNS = ("g", "sweep", "energy_radial", "radial_stable",
                   "radial_negative_directions", "energy_crease", "crease_how", "depth0",
                   "contact_pairs", "contact_length", "crease_stable",
                   "crease_negative_directions", "energy_difference")


@dataclass(frozen=True)
class CreaseConfig:
    """One crease study (module docstring).  refine: (depth, levels) of
    fem.mesh.refine_near_surface within Theta < window (default: 4 widths)."""
    params: Params
    amplitude: float
    g_start: float
    g_stop: float
    dg: float = 0.01
    width: float = DEFAULT_DEFECT_WIDTH
    model: object = PAPER_MODEL
    resolution: str = "coarse"
    refine: tuple = (0.5, 2)
    window: float | None = None
    element: str = DEFAULT_ELEMENT
    contact: ContactParams = field(default_factory=ContactParams)
    descent: DescentOptions = DescentOptions()
    compare: bool = True
    g_floor: float | None = None   # the creased state followed down to here (None: g_start)
    # the upward sweep ends this many steps past the first state in contact (None: at g_stop)
    after_onset: int | None = None
    petsc_options: dict | None = None

    def __post_init__(self):
        for name in ("amplitude", "dg"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(name, f"must be a finite number > 0, got {v!r}")
        if self.g_floor is not None and not (1 < self.g_floor <= self.g_start):
            raise ConfigError("g_floor", f"need 1 < g_floor <= g_start, got {self.g_floor!r}")
        if not (1 < self.g_start < self.g_stop):
            raise ConfigError("g_start", f"need 1 < g_start < g_stop, got {self.g_start!r}, "
                                         f"{self.g_stop!r}")

    @property
    def theta_window(self) -> float:
        return 4 * self.width if self.window is None else float(self.window)

    def grid(self) -> np.ndarray:
        n = int(math.floor((self.g_stop - self.g_start) / self.dg + 1e-9))
        return self.g_start + self.dg * np.arange(n + 1)

    def as_dict(self) -> dict:
        d = asdict(self)
        d["params"] = self.params.as_dict()
        d["model"] = self.model.as_dict()
        d["contact"] = {"dhat": self.contact.dhat, "kappa": self.contact.kappa}
        d["window"] = self.theta_window
        d["refine"] = list(self.refine)
        return d


def crease_mesh(cfg: CreaseConfig, th, comm):
    """The half-disk polar mesh of cfg.resolution resolving the Stroh wavenumber, refined
    near the free boundary for Theta below the window."""
    om = build_mesh(cfg.params.alpha_R, cfg.resolution, "polar", comm=comm,
                    resolve_mode=th.m_cr if th else None, domain="half")
    if cfg.refine:
        om = refine_near_surface(om, float(cfg.refine[0]), int(cfg.refine[1]),
                                 theta_windows=[(-1.0, cfg.theta_window)])
    return om


def defect_observables(problem, evaluator) -> dict:
    """The state's furrow depth at Theta = 0 (mean radius of the free boundary minus its
    radius on the axis), delta_r, sulci, contact pairs, contact length (reference arc of
    the free-boundary nodes within the barrier distance of a segment not their own) and
    smallest distance between non-adjacent segments."""
    c = evaluator.curves()
    t, r = c.theta_free, c.r_free
    mean_r = float(np.sum(0.5 * (r[1:] + r[:-1]) * np.diff(t)) / (t[-1] - t[0]))
    k0 = int(np.argmin(np.abs(t)))
    obs = evaluator.evaluate(problem.g)
    length = math.nan
    if problem.contact is not None:
        closed = evaluator.closed_free_boundary(c)
        near = near_contact(closed, problem.contact.dhat)[:len(t)]
        dt = np.gradient(t)   # the reference arc of each node (R = 1)
        length = float(np.sum(dt[near]))
    return {"depth0": mean_r - float(r[k0]), "delta_r": obs.delta_r, "energy": obs.energy_num,
            "sulci": sulci(c, True), "contact_pairs": obs.contact_pairs,
            "contact_length": length, "min_distance": obs.min_distance}


def _stability_fields(stab: dict) -> dict:
    return {k: stab.get(k) for k in ("stable", "negative_directions",
                                     "negative_directions_antisymmetric", "lambda_min",
                                     "eigen_check")}


class Settler:
    """Newton continuation of the problem's state to a target g (steps halved where
    Newton fails, down to dg_min: a fold), then, where it ends on a state with a negative
    direction or cannot go on, the descent at fixed g to a stable state; the stability of
    what it ends on."""

    def __init__(self, problem, options: DescentOptions, dg_min: float = 1e-4,
                 dg_max: float = 0.05, log=None):
        self.problem, self.options, self.log = problem, options, log
        self.dg_min, self.dg_max = dg_min, dg_max
        self.stability = problem.state_stability()
        self.metric = displacement_metric(problem.om)
        self.key = 0

    def fresh(self):
        """A new StateStability of the problem: one kept across states reported, after an
        on-axis contact, an antisymmetric inertia with fewer negative pivots than pressure
        unknowns at states where a new one finds the right count (also at the radial
        state after it), so every state is judged by a stability object of its own."""
        self.stability.destroy()
        self.stability = self.problem.state_stability()

    def stab(self) -> dict:
        self.fresh()
        self.key += 1
        return self.stability.at((self.key, self.problem.g))

    def _newton_to(self, g: float) -> float | None:
        """Newton steps from problem.g up or down to g; None when there, else the g of the
        failed smallest step (problem.w, problem.g at the last converged state)."""
        pb = self.problem
        h = math.copysign(min(abs(g - pb.g), self.dg_max), g - pb.g)
        while abs(g - pb.g) > 1e-12:
            step = math.copysign(min(abs(h), abs(g - pb.g)), h)
            g0 = pb.g
            pb.set_g(g0 + step)
            if polish(pb):
                h = math.copysign(min(2 * abs(h), self.dg_max), h)
                continue
            pb.set_g(g0)
            if abs(step) <= self.dg_min:
                return g0 + step
            h = step / 2
        return None

    def project(self, g: float) -> bool:
        """From the state at another g: the stationary point at g of
        Pi_g(w) + eta/2 d(w, w_k), w_k the state, for eta in PROJECTION_ETAS (the first that
        converges): a state that satisfies the constraints at g (the multiplier term of
        the energy vanishes), near w_k, from which a descent at g is a descent of the
        physical energy.  False (state unchanged) if none converges."""
        import dolfinx.fem as fem
        from ..numerics.newton import ConvergenceError, EquilibriumSolver
        from ..numerics.petsctools import PREFIXES
        from ..numerics.terms import as_terms
        pb = self.problem
        x0 = pb.vector().copy()
        w_k = fem.Function(pb.W)
        w_k.x.array[:] = pb.w.x.array
        eta = fem.Constant(pb.om.mesh, compat.PETSc.ScalarType(1.0))
        solver = EquilibriumSolver(pb.energy.total + 0.5 * eta * self.metric(pb.w, w_k), pb.w,
                                   pb.bcs, self.options.newton, prefix=PREFIXES["descent"],
                                   petsc_options=pb.petsc_options,
                                   terms=as_terms(pb.terms(), pb.comm))
        pb.set_g(g)
        try:
            for value in PROJECTION_ETAS:
                eta.value = value
                try:
                    solver.solve()
                    if self.log:
                        self.log(f"projected onto g = {g:.6f} with eta {value:g}")
                    return True
                except ConvergenceError:
                    pb.set_vector(x0)
            return False
        finally:
            solver.destroy()
            x0.destroy()

    def descend(self, push=None):
        self.fresh()
        br = descend(self.problem.continuation_problem(), self.metric,
                     self.stability.descent_stability(), self.options,
                     scale=push_scale(self.problem.probe), push=push, log=self.log)
        return br.status == "completed", max(len(br.points) - 1, 0)

    def over_fold(self) -> bool:
        """From the state at a fold (the last g Newton reached; stable, its lowest
        eigenvalue near 0): a descent that starts with a push along that eigenvector, of
        the smallest size (PUSHES, in the largest radial displacement) that leads it to
        another state than the start; False if none does.  The descent judges each side of
        the push by the constrained state its proximal step lands on (the pushed state
        leaves the incompressibility constraint at second order: its functional value is no
        energy), strictly below the fold state's energy (organoid.numerics.descent)."""
        pb = self.problem
        self.fresh()
        st = self.stability.descent_stability()
        st.spectrum(nev=2, target=-1e-3)
        pairs = st.eigenvectors()
        lam, phi = min(pairs, key=lambda t: t[0])
        for _, x in pairs:
            if x is not phi:
                x.destroy()
        size = push_scale(pb.probe)(phi)
        x0 = pb.vector().copy()
        depth = defect_observables(pb, pb.observables())["depth0"]
        try:
            for amount in PUSHES:
                pb.set_vector(x0)
                if self.log:
                    self.log(f"push off the fold at g = {pb.g:.6f} (eigenvalue {lam:.3g}) "
                             f"by {amount:g}")
                ok, _ = self.descend(push=(phi, amount / size))
                if ok and abs(defect_observables(pb, pb.observables())["depth0"] - depth) \
                        > 0.1 * max(abs(depth), 1e-3):
                    return True
            pb.set_vector(x0)
            return False
        finally:
            x0.destroy()
            phi.destroy()

    def __call__(self, g: float) -> tuple[str, int, dict]:
        """Take the state to g: (how: newton | descent | failed, descent steps,
        stability)."""
        steps = 0
        how = "newton"
        for _ in range(20):   # a fold, a landing, on towards g
            past = self._newton_to(g)
            if past is None:
                st = self.stab()
                if st.get("stable") == 1:
                    return how, steps, st
                ok, n = self.descend()   # an unstable equilibrium at g: pushed off it
                steps += n
                return ("descent" if ok else "failed"), steps, self.stab()
            how = "descent"
            g0, x0 = self.problem.g, self.problem.vector().copy()
            try:
                if self.project(g):
                    ok, n = self.descend()
                    steps += n
                    if ok:
                        return how, steps, self.stab()
                self.problem.set_vector(x0)   # back to the last state Newton reached
                self.problem.set_g(g0)
            finally:
                x0.destroy()
            if not self.over_fold():
                return "failed", steps, self.stab()
            steps += 1
        return "failed", steps, self.stab()

    def destroy(self):
        self.stability.destroy()


def _radial(flat, settle_flat, g) -> dict:
    flat.set_radial(g)
    ok = polish(flat)
    st = settle_flat.stab()
    e = flat.observables().evaluate(g).energy_num
    return {"energy_radial": e if ok else math.nan, "radial_stable": st.get("stable"),
            "radial_negative_directions": st.get("negative_directions")}


def crossing(gs, de) -> float | None:
    """The g where de (energy_crease - energy_radial) changes sign, interpolated linearly
    between the bracketing g (sorted ascending); None if it does not."""
    pairs = sorted((float(a), float(b)) for a, b in zip(gs, de) if b == b)
    for (g0, d0), (g1, d1) in zip(pairs, pairs[1:]):
        if d0 == 0:
            return g0
        if d0 * d1 < 0:
            return g0 + (g1 - g0) * d0 / (d0 - d1)
    return None


def onset(rows) -> dict | None:
    """The first row of the upward sweep in contact, with the last one before it."""
    for k, row in enumerate(rows):
        if row["contact_pairs"] > 0:
            prev = rows[k - 1] if k else None
            return {"g": row["g"], "g_before": prev["g"] if prev else None,
                    "depth0": row["depth0"], "depth0_before": prev["depth0"] if prev else None,
                    "contact_length": row["contact_length"]}
    return None


def crease_study(cfg: CreaseConfig, comm=None, log=None, on_row=None, on_compare=None) -> dict:
    """Run the study (module docstring).  on_row(row) / on_compare(row) get every row of
    the upward sweep / the comparison as it comes.  Returns the run record (run.json):
    parameters, mesh, onset, g_E, status, and the rows."""
    comm = compat.MPI.COMM_WORLD if comm is None else comm
    t0 = time.perf_counter()
    th = stroh_threshold(cfg)
    om = crease_mesh(cfg, th, comm)
    imp = defect_imperfection(om, cfg.params, cfg.amplitude, cfg.width)
    problem = OrganoidProblem(cfg.params, om, cfg.element, cfg.model, imp, cfg.petsc_options,
                              contact=cfg.contact)
    info = {"package": "organoid", "version": __version__, "mpi_ranks": comm.size,
            "command": "crease", "config": cfg.as_dict(),
            "stroh": {"g_cr": th.g_cr if th else None, "m_cr": th.m_cr if th else None},
            "mesh": {"kind": "polar", "resolution": cfg.resolution, "domain": "half",
                     "refine_near_surface": list(om.refinement), **om.stats()},
            "dofs": problem.n_dofs, "bc_violation": check_compatible(imp, om),
            "contact_barrier": problem.contact.describe(), "status": "running"}
    up, compare, states = [], [], {}
    settle = Settler(problem, cfg.descent, log=log)
    flat = settle_flat = None
    status = "failed"
    try:
        for g in cfg.grid():
            how, steps, st = settle(float(g))
            row = {"g": float(g), "how": how, "descent_steps": steps,
                   **defect_observables(problem, problem.observables()), **_stability_fields(st)}
            up.append(row)
            if row["contact_pairs"] > 0:
                states[len(up) - 1] = problem.w.x.array.copy()
            if on_row:
                on_row(row)
            if log:
                log(f"up g = {g:.4f}: {how}, depth0 {row['depth0']:.4g}, contact pairs "
                    f"{row['contact_pairs']}, energy {row['energy']:.10g}")
            if how == "failed":
                break
            first = next((k for k, r in enumerate(up) if r["contact_pairs"] > 0), None)
            if cfg.after_onset is not None and first is not None \
                    and len(up) - 1 - first >= cfg.after_onset:
                status = "completed"
                break
        else:
            status = "completed"
        info["onset"] = onset(up)
        if cfg.compare and info["onset"] is not None:
            flat = OrganoidProblem(cfg.params, om, cfg.element, cfg.model, None,
                                   cfg.petsc_options, contact=cfg.contact)
            settle_flat = Settler(flat, cfg.descent, log=log)
            compare = _compare(flat, settle_flat, up, states, cfg, log, on_compare)
            creased = [c for c in compare if c["contact_pairs"] > 0]
            info["g_E"] = crossing([c["g"] for c in creased],
                                   [c["energy_difference"] for c in creased])
            info["g_E_interpolated"] = info["g_E"] is not None
    finally:
        settle.destroy()
        if settle_flat is not None:
            settle_flat.destroy()
        info.update(status=status, wall_time=time.perf_counter() - t0,
                    up=up, compare=compare)
    return info


def _compare(flat, settle_flat, up, states, cfg, log, on_compare) -> list:
    """The perfect problem's radial and creased states (module docstring, 2)."""
    rows = []

    def record(g, sweep, how, st):
        obs = defect_observables(flat, flat.observables())
        keep = flat.vector().copy()
        rad = _radial(flat, settle_flat, g)
        flat.set_vector(keep)
        keep.destroy()
        row = {"g": g, "sweep": sweep, **rad, "energy_crease": obs["energy"],
               "crease_how": how, "depth0": obs["depth0"], "contact_pairs": obs["contact_pairs"],
               "contact_length": obs["contact_length"], "crease_stable": st.get("stable"),
               "crease_negative_directions": st.get("negative_directions"),
               "energy_difference": obs["energy"] - rad["energy_radial"]}
        rows.append(row)
        if on_compare:
            on_compare(row)
        if log:
            log(f"compare {sweep} g = {g:.4f}: {how}, contact pairs {row['contact_pairs']}, "
                f"E_crease - E_radial = {row['energy_difference']:.4g}")
        return row

    first = None
    for k in sorted(states):
        g = up[k]["g"]
        _load(states[k], flat, g)
        how, _, st = settle_flat(g)
        row = record(g, "up", how, st)
        if first is None and row["contact_pairs"] > 0 and how != "failed":
            first = (g, flat.vector().copy())
    if first is None:
        return rows
    g, last = first
    flat.set_vector(last)
    floor = cfg.g_start if cfg.g_floor is None else cfg.g_floor
    step = cfg.dg
    try:
        while g - step > floor - 1e-12:
            how, _, st = settle_flat(g - step)
            row = record(g - step, "down", how, st)
            if how != "failed" and row["contact_pairs"] > 0:
                g = g - step
                flat.vector().copy(last)
                continue
            if step <= cfg.dg / 4 * (1 + 1e-9):
                break
            # opened (or failed): back to the last creased state, half the step
            step /= 2
            flat.set_vector(last)
            flat.set_g(g)
    finally:
        last.destroy()
    return rows


def _load(array, flat, g):
    """A state of the defected problem at g into the perfect problem (the same mesh and
    element: the same dof layout)."""
    flat.w.x.array[:] = array
    flat.w.x.scatter_forward()
    flat.set_g(g)


__all__ = ["CreaseConfig", "crease_study", "crease_mesh", "crossing", "onset",
           "UP_COLUMNS", "COMPARE_COLUMNS"]
