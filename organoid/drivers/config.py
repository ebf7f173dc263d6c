"""The configuration of a post-buckling run: a few small frozen dataclasses, each validated
once, when it is made (`ConfigError` names the field), and `PostbuckleConfig`, which checks
what involves more than one of them.  The command line maps its flags onto these fields
(organoid.commands.postbuckle) and reports a ConfigError with the flag's name.

    PostbuckleConfig(params, g_max, model,
                     mesh=MeshConfig(resolution, kind, resolve_mode, refine_surface, domain),
                     solver=SolverConfig(element, newton, petsc_options),
                     continuation=ContinuationConfig(method, natural, arclength, landings,
                                                     max_steps, stop_delta_r, fold_return,
                                                     switch),
                     study=StudyConfig(imperfection, perturb, stability, contact,
                                       contact_stiffness, contact_dhat, contact_kappa,
                                       secondary, secondary_stop_delta_r),
                     output=OutputConfig(out, xdmf_every, progress))
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

from ..fem.contact import CORNERS, SAMPLES, ContactParams
from ..fem.energy import PAPER_MODEL
from ..fem.imperfection import DEFAULT_AMPLITUDE, PERTURBATIONS, check_amplitude, check_width
from ..fem.mesh import COMPUTATIONAL_KINDS, DEFAULT_DOMAIN, DOMAINS, MeshSpec
from ..fem.problem import EIGENPAIRS
from ..fem.spaces import DEFAULT_ELEMENT, check_element
from ..numerics.arclength import ArclengthOptions
from ..numerics.continuation import ContinuationOptions, Natural
from ..numerics.newton import NewtonOptions
from ..numerics.petsctools import PetscOptionError, check_petsc_options
from ..params import ParameterError, Params
from .branch import CONTACT_MODES, CONTINUATIONS, BranchStudy

# arclength: the default largest number of steps
MAX_STEPS = 500


class ConfigError(ParameterError):
    """A configuration value out of range; `field` is its dotted name (e.g.
    "continuation.stop_delta_r"), `detail` the message without it."""

    def __init__(self, field_: str, detail: str):
        super().__init__(f"{field_.rsplit('.', 1)[-1]} {detail}")
        self.field, self.detail = field_, detail


def _positive(name, value, allow_none=True):
    if value is None and allow_none:
        return
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ConfigError(name, f"must be a finite number > 0, got {value!r}")


def _choice(name, value, choices):
    if value not in choices:
        raise ConfigError(name, f"must be one of {', '.join(choices)}, got {value!r}")


@dataclass(frozen=True)
class MeshConfig:
    """The mesh: resolution and kind (organoid.fem.mesh), a wavenumber to resolve along
    Theta besides the Stroh critical one, (depth, levels) of refinement near the free
    boundary (fem.mesh.refine_near_surface), and the computational domain (DOMAINS: the
    half disk, symmetric about the axis, or the full disk, kind polar, unrefined)."""
    resolution: str = "default"
    kind: str = "polar"
    resolve_mode: int | None = None
    refine_surface: tuple = ()
    domain: str = DEFAULT_DOMAIN

    def __post_init__(self):
        try:
            MeshSpec(0.9, self.resolution, self.kind)
        except ParameterError as e:
            raise ConfigError("mesh.resolution" if "resolution" in str(e) else "mesh.kind",
                              str(e)) from None
        if self.resolve_mode is not None and not (int(self.resolve_mode) == self.resolve_mode
                                                  and self.resolve_mode >= 1):
            raise ConfigError("mesh.resolve_mode", f"must be an integer >= 1, got "
                                                   f"{self.resolve_mode!r}")
        if self.refine_surface:
            depth, levels = self.refine_surface
            if not (math.isfinite(depth) and 0 < depth <= 1 and levels in (1, 2, 3)):
                raise ConfigError("mesh.refine_surface", f"DEPTH must lie in (0, 1] and LEVELS "
                                  f"be 1, 2 or 3, got {depth!r} {levels!r}")
            if self.kind not in COMPUTATIONAL_KINDS:
                raise ConfigError("mesh.refine_surface", "needs a mesh of the computational "
                                  f"rectangle ({', '.join(COMPUTATIONAL_KINDS)})")
        _choice("mesh.domain", self.domain, DOMAINS)
        if self.domain == "disk" and self.kind != "polar":
            raise ConfigError("mesh.domain", f"disk needs the mesh kind polar, got "
                                             f"{self.kind!r}")


@dataclass(frozen=True)
class SolverConfig:
    """The mixed element, the Newton options and the user's prefixed PETSc options."""
    element: str = DEFAULT_ELEMENT
    newton: NewtonOptions = NewtonOptions()
    petsc_options: dict | None = None

    def __post_init__(self):
        try:
            check_element(self.element)
        except ParameterError as e:
            raise ConfigError("solver.element", str(e)) from None
        n = self.newton
        if not (int(n.max_it) == n.max_it and 1 <= n.max_it <= 10_000):
            raise ConfigError("solver.newton.max_it", f"must be in [1, 10000], got {n.max_it}")
        for name in ("rtol", "atol"):
            v = getattr(n, name)
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"solver.newton.{name}",
                                  f"must be a finite number >= 0, got {v!r}")
        try:
            check_petsc_options(self.petsc_options)
        except PetscOptionError as e:
            raise ConfigError("solver.petsc_options", str(e)) from None


@dataclass(frozen=True)
class ContinuationConfig:
    """How g is continued: "natural" (the paper's method, stops at the first fold) or
    "arclength" (natural continuation up the imperfect branch, then pseudo-arclength
    through its folds; with `switch`, from the FE critical point onto the bifurcated
    branch).  The arclength-only settings (max_steps, stop_delta_r, fold_return, switch)
    are refused under natural continuation; max_steps None means MAX_STEPS."""
    method: str = "natural"
    natural: ContinuationOptions = ContinuationOptions()
    arclength: ArclengthOptions | None = None      # None: scaled defaults (run_arclength)
    landings: tuple = ()
    max_steps: int | None = None
    stop_delta_r: float | None = None
    fold_return: float | None = None
    switch: bool = False

    def __post_init__(self):
        _choice("continuation.method", self.method, CONTINUATIONS)
        _positive("continuation.stop_delta_r", self.stop_delta_r)
        _positive("continuation.fold_return", self.fold_return)
        if self.max_steps is not None and not (int(self.max_steps) == self.max_steps
                                               and 1 <= self.max_steps <= 100_000):
            raise ConfigError("continuation.max_steps",
                              f"must be in [1, 100000], got {self.max_steps}")
        for g in self.landings:
            if not (isinstance(g, (int, float)) and math.isfinite(g) and g > 1):
                raise ConfigError("continuation.landings", f"must be numbers > 1, got {g!r}")
        if self.method != "arclength":
            given = [name for name, v in (("max_steps", self.max_steps),
                                          ("stop_delta_r", self.stop_delta_r),
                                          ("fold_return", self.fold_return),
                                          ("switch", self.switch or None)) if v is not None]
            if given:
                raise ConfigError(f"continuation.{given[0]}",
                                  "needs the arclength continuation (method natural)")

    @property
    def steps(self) -> int:
        return MAX_STEPS if self.max_steps is None else int(self.max_steps)


@dataclass(frozen=True)
class StudyConfig:
    """What the run studies: the imperfection (amplitude None: DEFAULT_AMPLITUDE, or 0 when
    switching branch; perturb None: the Stroh mode), the stability of every state (its
    eigenpairs where needed or at every state: organoid.fem.problem.EIGENPAIRS), contact
    (CONTACT_MODES), the secondary branch where stability is lost, and (after_snap) the
    state the organoid snaps to there, followed both ways (organoid.drivers.snap)."""
    imperfection: float | None = None
    perturb: str | None = None
    stability: bool = True
    eigenpairs: str = "needed"
    contact: str = "none"
    contact_stiffness: float = 1e3
    contact_dhat: float | None = None     # contact "ipc": barrier distance (None: default)
    contact_kappa: float | None = None    # contact "ipc": barrier stiffness (None: default)
    # contact "ipc": the barrier's corners in the stability verdict (fem.contact CORNERS)
    contact_corners: str = "raw"
    # contact "ipc": polyline vertices per quadratic edge of the free boundary (fem.contact
    # SAMPLES; 2: the nodes)
    contact_samples: int = 2
    secondary: bool = False
    secondary_stop_delta_r: float = 0.3
    after_snap: bool = False
    # the ball: the largest Fourier order whose sector is computed at every state
    # (organoid.fem.sectors; None: default_sectors(l_cr), 0: the axisymmetric one only)
    sectors: int | None = None
    # perturb "defect": its angular width (None: fem.imperfection.DEFAULT_DEFECT_WIDTH)
    defect_width: float | None = None

    def __post_init__(self):
        if self.defect_width is not None:
            if self.perturb != "defect":
                raise ConfigError("study.defect_width", "is the width of perturb defect")
            try:
                check_width(self.defect_width)
            except ParameterError as e:
                raise ConfigError("study.defect_width", str(e)) from None
        if self.imperfection is not None:
            try:
                check_amplitude(self.imperfection)
            except ParameterError as e:
                raise ConfigError("study.imperfection", str(e)) from None
        if self.perturb is not None:
            _choice("study.perturb", self.perturb, PERTURBATIONS)
        _choice("study.contact", self.contact, CONTACT_MODES)
        _choice("study.eigenpairs", self.eigenpairs, EIGENPAIRS)
        _positive("study.contact_stiffness", self.contact_stiffness, allow_none=False)
        _positive("study.contact_dhat", self.contact_dhat)
        _positive("study.contact_kappa", self.contact_kappa)
        if self.contact != "ipc" and (self.contact_dhat, self.contact_kappa) != (None, None):
            raise ConfigError("study.contact_dhat", "the barrier parameters need contact ipc")
        _choice("study.contact_corners", self.contact_corners, CORNERS)
        if self.contact != "ipc" and self.contact_corners != "raw":
            raise ConfigError("study.contact_corners", "the barrier's corners need contact ipc")
        _choice("study.contact_samples", self.contact_samples, SAMPLES)
        if self.contact != "ipc" and self.contact_samples != 2:
            raise ConfigError("study.contact_samples", "the barrier's polyline needs contact ipc")
        if self.sectors is not None and not (int(self.sectors) == self.sectors
                                             and 0 <= self.sectors <= 200):
            raise ConfigError("study.sectors", f"must be an integer in [0, 200], got "
                                               f"{self.sectors!r}")
        _positive("study.secondary_stop_delta_r", self.secondary_stop_delta_r,
                  allow_none=False)

    def contact_params(self) -> ContactParams | None:
        """The IPC barrier's parameters of contact "ipc" (None: no barrier)."""
        if self.contact != "ipc":
            return None
        return ContactParams(self.contact_dhat, self.contact_kappa, self.contact_corners,
                             self.contact_samples)

    @staticmethod
    def contact_fields(contact: ContactParams | None) -> dict:
        """The StudyConfig fields whose contact_params() is `contact` (None: no barrier)."""
        if contact is None:
            return {"contact": "none"}
        return {"contact": "ipc", "contact_dhat": contact.dhat, "contact_kappa": contact.kappa,
                "contact_corners": contact.corners, "contact_samples": contact.samples}


@dataclass(frozen=True)
class OutputConfig:
    """Where the run writes (None: nowhere), XDMF fields every k states (0: at the end
    only, -1: never), the state vector of every row (for `relax --from`; organoid.drivers
    .states), and the progress bar."""
    out: Path | None = None
    xdmf_every: int = 0
    progress: bool = True
    save_states: bool = False

    def __post_init__(self):
        if not (int(self.xdmf_every) == self.xdmf_every and self.xdmf_every >= -1):
            raise ConfigError("output.xdmf_every", f"must be >= -1, got {self.xdmf_every}")


@dataclass(frozen=True)
class PostbuckleConfig:
    """One post-buckling run (organoid.drivers.postbuckle.postbuckle)."""
    params: Params
    g_max: float
    model: object = PAPER_MODEL        # organoid.fem.energy.OrganoidModel
    mesh: MeshConfig = field(default_factory=MeshConfig)
    solver: SolverConfig = field(default_factory=SolverConfig)
    continuation: ContinuationConfig = field(default_factory=ContinuationConfig)
    study: StudyConfig = field(default_factory=StudyConfig)
    output: OutputConfig = field(default_factory=OutputConfig)

    def __post_init__(self):
        if not (isinstance(self.g_max, (int, float)) and math.isfinite(self.g_max)
                and self.g_max > 1):
            raise ConfigError("g_max", f"must be a finite number > 1, got {self.g_max!r}")
        for g in self.continuation.landings:
            if g > self.g_max:
                raise ConfigError("continuation.landings",
                                  f"must lie in (1, g_max = {self.g_max:g}], got {g!r}")
        st, co = self.study, self.continuation
        if co.switch and st.imperfection not in (None, 0):
            raise ConfigError("study.imperfection", "is not used when switching branch "
                              "(the switch starts from the perfect radial path)")
        if co.switch and st.perturb is not None:
            raise ConfigError("study.perturb", "is not used when switching branch")
        if st.contact == "symmetry" and (self.mesh.kind == "disk"
                                         or self.mesh.domain == "disk"):
            raise ConfigError("study.contact", "symmetry needs a half domain (not the full "
                              "disk)")
        if st.secondary and co.method != "arclength":
            raise ConfigError("study.secondary", "needs the arclength continuation")
        if st.after_snap and (co.method != "arclength" or not st.stability):
            raise ConfigError("study.after_snap", "needs the arclength continuation with "
                              "the stability of every state")
        self._check_ball()

    def _check_ball(self):
        """The ball's run: switched from its radial path (no imperfection of the disk's
        shape), on the half plane, no contact, no springs; the sectors are the ball's."""
        st, co = self.study, self.continuation
        if self.model.geometry.name != "sphere":
            if st.sectors is not None:
                raise ConfigError("study.sectors", "are the ball's Fourier sectors (geometry "
                                  "sphere)")
            return
        if self.params.alpha_k != 0.0:
            raise ConfigError("params.alpha_k", "must be 0 for the sphere (no Matrigel "
                              "springs)")
        if co.method != "arclength" or not co.switch:
            raise ConfigError("continuation.switch", "is how the sphere starts: arclength "
                              "from its radial path switched onto the critical degree")
        if self.mesh.domain != "half":
            raise ConfigError("mesh.domain", "the sphere is meshed in its meridional half "
                              "plane (domain half)")
        if self.mesh.refine_surface:
            raise ConfigError("mesh.refine_surface", "is not available for the sphere")
        if st.contact != "none":
            raise ConfigError("study.contact", "the sphere has no contact model (none only)")
        if st.after_snap or st.secondary:
            raise ConfigError("study.after_snap" if st.after_snap else "study.secondary",
                              "is not available for the sphere")

    # ---- derived -----------------------------------------------------------------------
    @property
    def imperfection(self) -> float:
        """The amplitude used: 0 when switching branch, else the study's (default 1e-5)."""
        if self.continuation.switch:
            return 0.0
        a = self.study.imperfection
        return DEFAULT_AMPLITUDE if a is None else float(a)

    @property
    def perturb(self) -> str:
        return self.study.perturb or "stroh"

    def with_(self, **groups) -> "PostbuckleConfig":
        """A copy with some groups' fields replaced: with_(output={"progress": False})."""
        return replace(self, **{k: replace(getattr(self, k), **v) for k, v in groups.items()})

    def natural_method(self, g_cr: float | None) -> Natural:
        """Natural continuation up to g_max, steps limited near g_cr (None: no limit)."""
        co = self.continuation
        return Natural(self.g_max, co.natural, tuple(co.landings), g_cr, self.solver.newton)

    def sectors(self, th) -> int:
        """The largest Fourier order computed at every state (0: none; the disk's runs
        have none), given the Stroh threshold th (None: none found)."""
        if self.model.geometry.name != "sphere":
            return 0
        if self.study.sectors is not None:
            return int(self.study.sectors)
        from ..fem.sectors import default_sectors
        return default_sectors(th.m_cr if th is not None else 2)

    def branch_study(self) -> BranchStudy:
        """How the arclength phases follow the branch."""
        co, st = self.continuation, self.study
        return BranchStudy(g_max=self.g_max, max_steps=co.steps,
                           stop_delta_r=co.stop_delta_r, fold_return=co.fold_return,
                           secondary_stop_delta_r=st.secondary_stop_delta_r,
                           contact=st.contact, stability=st.stability,
                           newton=self.solver.newton, arclength=co.arclength)

    def problem_model(self):
        """The model with the contact penalty of contact "symmetry" switched on."""
        if self.study.contact == "symmetry":
            return replace(self.model, contact_stiffness=self.study.contact_stiffness)
        return self.model


__all__ = ["ConfigError", "MeshConfig", "SolverConfig", "ContinuationConfig", "StudyConfig",
           "OutputConfig", "PostbuckleConfig", "MAX_STEPS"]
