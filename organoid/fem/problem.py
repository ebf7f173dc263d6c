"""One discretised organoid: the problem object every FE driver works on.

`OrganoidProblem(params, om, element, model, imperfection)` owns the mixed space and its
Dirichlet conditions, the state w, the coefficients (g as a Constant and its
`ufl.variable`), and the model's energy on the (optionally imperfect) reference map.  It
makes what the drivers need on demand, each built from that one energy: the Newton solver,
the Hessian check at the current state (`stability`), the stability summary of a branch
point (`state_stability`), the observables and the description of the continuation problem
for organoid.numerics.continuation.  Nothing is assembled twice: the radial check, the
post-buckling run, the adaptive study, Koiter and the demo build one of these.
"""
from __future__ import annotations

import math

import numpy as np
import ufl

from ..numerics.continuation import ParameterProblem
from ..numerics.newton import EquilibriumSolver, NewtonOptions
from ..numerics.petsctools import PREFIXES
from ..numerics.stability import EigenSolveError, InertiaError, Stability
from ..params import Params, check_growth
from . import compat
from ..params import ParameterError
from ..sphere_base import check_sphere_params
from .energy import (BULK_DEGREE, DISK, PAPER_MODEL, coefficients, kinematics,
                     reference_coordinates, volume_element)
from .mesh import CORTEX, LUMEN, interpolate, reference_cartesian
from .observables import BoundaryProbe, ModeAlignment, ObservableEvaluator
from .spaces import DEFAULT_ELEMENT, discretise, has_symmetry_axis


def mass_form(W, om, geometry=DISK):
    """M_uu = int du . v dV on the displacement block (reference volume: |det J| dxi,
    times 2 pi R for the ball)."""
    du, _ = ufl.split(ufl.TrialFunction(W))
    v, _ = ufl.split(ufl.TestFunction(W))
    dx = ufl.Measure("dx", domain=om.mesh, metadata={"quadrature_degree": BULK_DEGREE})
    return ufl.inner(du, v) * volume_element(om, geometry) * dx


class OrganoidProblem:
    """The organoid on one mesh and element, with the model's energy.

    params: Params; om: organoid.fem.mesh.OrganoidMesh; element: a name of
    organoid.fem.spaces; model: organoid.fem.energy.OrganoidModel; imperfection: an
    organoid.fem.imperfection.Imperfection (its perturbed reference map dX) or None;
    petsc_options: user options with the package's prefixes, handed to every solver made;
    contact: organoid.fem.contact.ContactParams to add the IPC self-contact barrier of the
    free boundary to the energy of every solver, Hessian and descent (None: no contact term).
    """

    def __init__(self, params: Params, om, element: str = DEFAULT_ELEMENT,
                 model=PAPER_MODEL, imperfection=None, petsc_options: dict | None = None,
                 contact=None):
        import dolfinx.fem as fem

        self.params, self.om, self.element, self.model = params, om, element, model
        self.imperfection = imperfection
        self.petsc_options = petsc_options
        self.comm = om.mesh.comm
        if not model.geometry.mirror_sector:
            check_sphere_params(params)
            if not has_symmetry_axis(om):
                raise ParameterError(f"the {model.geometry.name} is meshed in its meridional "
                                     f"half plane: a half-domain mesh (polar, polar-right, "
                                     f"gmsh or halfdisk), got {om.spec.kind!r}")
        self.disc = discretise(om, element)
        self.W = self.disc.W
        self.w = fem.Function(self.W, name="state")
        self.coeffs = coefficients(om.mesh, params, 1.0)
        self.dX = None if imperfection is None else imperfection.dX
        u, p = ufl.split(self.w)
        self.energy = model.energy(u, p, self.coeffs, om, self.dX)
        self._probe = None
        self._evaluator = None
        self._subspaces = None
        self._half = None
        self.contact = None
        if contact is not None:
            from .contact import contact_term
            self.contact = contact_term(self, contact)

    # ---- discretisation ----------------------------------------------------------------
    @property
    def bcs(self):
        return self.disc.bcs

    @property
    def n_dofs(self) -> int:
        return self.disc.n_dofs

    @property
    def n_pressure_dofs(self) -> int:
        return self.disc.n_pressure_dofs

    @property
    def probe(self) -> BoundaryProbe:
        """Free-boundary and interface values of a field (wavenumber, classification)."""
        if self._probe is None:
            self._probe = BoundaryProbe(self.om, self.W,
                                        basis=self.model.geometry.wavenumber_basis)
        return self._probe

    def subspaces(self):
        """((V, vmap), (Q, qmap)): the displacement and pressure spaces collapsed from W
        with their dof maps into W (collapsed once: the radial path interpolates at every
        g)."""
        if self._subspaces is None:
            self._subspaces = (self.W.sub(0).collapse(), self.W.sub(1).collapse())
        return self._subspaces

    # ---- state -------------------------------------------------------------------------
    @property
    def g(self) -> float:
        return float(self.coeffs.g.value)

    def set_g(self, g: float):
        self.coeffs.set(g=g)

    def vector(self):
        """The PETSc vector of the state w (a view, not a copy)."""
        return compat.vector(self.w)

    def set_vector(self, x):
        x.copy(compat.vector(self.w))
        self.w.x.scatter_forward()

    def set_radial(self, g: float):
        """Interpolate the model's radial solution at g into w (displacement, pressure)."""
        import dolfinx.fem as fem
        g = check_growth(g)
        self.set_g(g)
        base = self.model.radial_state(self.params, g)
        comp = self.om.computational
        (V, vmap), (Q, qmap) = self.subspaces()
        fu = fem.Function(V)
        interpolate(fu, lambda x: base.displacement(reference_cartesian(x, comp)).T, self.om)
        fp = fem.Function(Q)
        aR = self.params.alpha_R

        def radius(x):
            return np.linalg.norm(reference_cartesian(x, comp), axis=-1)

        # per region: the pressure jumps at the interface (p_L vs p_C(r_i)), and interpolation
        # points on the interface must take their own cell's side
        ct = self.om.cell_tags
        interpolate(fp, lambda x: np.full(x.shape[1], base.p_L), self.om, cells=ct.find(LUMEN))
        interpolate(fp, lambda x: base.pressure_reference(np.maximum(radius(x), aR * (1 + 1e-14))),
                    self.om, cells=ct.find(CORTEX))
        arr = self.w.x.array
        arr[vmap] = fu.x.array
        arr[qmap] = fp.x.array
        self.w.x.scatter_forward()

    def terms(self, sector: str = "symmetric", corners: str = "raw") -> tuple:
        """The energy terms that are not UFL (organoid.numerics.terms): the contact
        barrier, its Hessian for the given symmetry sector (and corners,
        organoid.fem.contact CORNERS)."""
        return () if self.contact is None else (self.contact.for_sector(sector, corners),)

    # ---- what the drivers need, made on demand ----------------------------------------
    def newton(self, options: NewtonOptions | None = None,
               prefix: str = PREFIXES["newton"]) -> EquilibriumSolver:
        """A Newton solver of the equilibrium at fixed g (SNES + MUMPS)."""
        return EquilibriumSolver(self.energy.total, self.w, self.bcs,
                                 options or NewtonOptions(), prefix=prefix,
                                 petsc_options=self.petsc_options, terms=self.terms())

    def stability(self, nev: int = 4, target: float | None = None, eps_tol: float | None = None,
                  label=None, sector: str = "symmetric", ncv_extra: int = 15,
                  corners: str | None = None) -> Stability:
        """The Hessian of the energy at whatever state w holds: SLEPc spectrum (eigenvectors
        classified by the free-boundary wavenumber) and MUMPS inertia.  sector
        (organoid.fem.spaces.SECTORS): the perturbations symmetric about the axis (the
        state's own conditions) or antisymmetric (the complementary conditions, same w).
        ncv_extra: the eigen-solve's Krylov subspace (Stability); corners: the contact
        barrier's corners in the Hessian (organoid.fem.contact CORNERS; None: the
        verdict's, `corners`)."""
        kwargs = {} if target is None else {"target": target}
        if eps_tol is not None:
            kwargs["eps_tol"] = eps_tol
        if label is not None:
            kwargs["label"] = label
        if sector != "symmetric" and not self.model.geometry.mirror_sector:
            raise ParameterError(f"the {self.model.geometry.name} has no {sector} sector: its "
                                 f"mesh is the meridional half plane, every perturbation is "
                                 f"axisymmetric")
        disc = self.disc if sector == self.disc.sector else self.disc.with_sector(sector)
        classify = self.probe.classify if sector == "symmetric" else self.probe.classify_odd
        return Stability(self.energy.total, self.w, disc.bcs,
                         mass_form(self.W, self.om, self.model.geometry),
                         n_constrained=disc.n_multipliers, classify=classify,
                         nev=nev, petsc_options=self.petsc_options,
                         terms=self.terms(sector, corners or self.corners),
                         ncv_extra=ncv_extra, **kwargs)

    @property
    def corners(self) -> str:
        """The contact barrier's corners in the stability verdict ("raw" without
        contact; organoid.fem.contact, "Corners")."""
        return "raw" if self.contact is None else self.contact.corners

    @property
    def half_domain(self) -> bool:
        """The mesh is a half domain: its stability has an antisymmetric sector too (the
        disk's; the ball's mesh is its meridional half plane, with no such sector)."""
        if self._half is None:
            self._half = has_symmetry_axis(self.om) and self.model.geometry.mirror_sector
        return self._half

    @property
    def full_disk(self) -> bool:
        """The computational mesh covers the whole circle (domain disk): one sector, the
        whole space, which holds the pattern's rotation."""
        return bool(getattr(self.om, "full", False))

    def state_stability(self, nev: int = 4, antisymmetric: bool | None = None,
                        eigenpairs: str = "needed", orders: int = 0) -> "StateStability":
        """The stability of every branch point.  On a half domain (antisymmetric None or
        True) both symmetry sectors: the full-disk stability of a symmetric state.  On the
        full disk its one sector, the pattern's rotation told apart as neutral.
        eigenpairs: where the eigenpairs are solved for (EIGENPAIRS)."""
        anti = self.half_domain if antisymmetric is None else bool(antisymmetric)
        phase = PhaseMode(self) if (anti or self.full_disk) else None
        corners = None
        if self.contact is not None:
            other = "clamped" if self.corners == "raw" else "raw"
            corners = {name: self.stability(nev=nev, sector=name, ncv_extra=0,
                                            corners=other)
                       for name in (("symmetric", "antisymmetric") if anti else ("symmetric",))}
        # the lowest nev pairs of every state, nothing classified beyond them: the compact
        # Krylov subspace (Stability ncv_extra)
        return StateStability(self.stability(nev=nev, ncv_extra=0), self.probe,
                              self.stability(nev=nev, sector="antisymmetric", ncv_extra=0)
                              if anti else None,
                              phase=phase, eigenpairs=eigenpairs,
                              fourier=self.fourier_sectors(orders, nev),
                              jacobian=(self.disc.sector == "symmetric"
                                        and self.corners == "raw"),
                              corners=corners, clamped=self.corners == "clamped",
                              corners_active=lambda: self.corner_pairs() > 0)

    def corner_pairs(self) -> int:
        """Active vertex-vertex pairs of the contact barrier at w (0 without contact)."""
        if self.contact is None:
            return 0
        return self.contact.corner_pairs(self.contact.values_of(self.w))

    def fourier_sectors(self, orders: int, nev: int = 4) -> list:
        """The ball's non-axisymmetric sectors, the torsion and the orders m = 1..orders
        (organoid.fem.sectors), as StateStability takes them ([] for orders 0)."""
        if orders <= 0:
            return []
        from .sectors import FourierSector, sector_rotation
        out = []
        for m in range(0, int(orders) + 1):
            sec = FourierSector(self, m)
            out.append((sec.name, sec.stability(nev=nev, label=lambda: self.g),
                        sec.multiplicity, sector_rotation(sec)))
        return out

    def observables(self) -> ObservableEvaluator:
        """The observables of the state in w (one evaluator per problem)."""
        if self._evaluator is None:
            self._evaluator = ObservableEvaluator(self.om, self.w, self.energy, self.params,
                                                  self.dX, model=self.model,
                                                  contact=self.contact)
        return self._evaluator

    def phase_load(self):
        """On the full disk, the load (psi, v) of the pattern's rotation psi at the state
        in w (PhaseMode.load): a continuation holding it fixed keeps the pattern from
        wandering around the circle.  None on a half domain (whose symmetry fixes the
        phase) or where psi vanishes to round-off (a radial state leaves it as small as
        the polar map's interpolation error: no pattern to hold)."""
        return PhaseMode(self).load(self.bcs) if self.full_disk else None

    def continuation_problem(self) -> ParameterProblem:
        """R(w, g) = 0 with g the continuation parameter (organoid.numerics.continuation)."""
        return ParameterProblem(self.energy.total, self.w, self.coeffs.g, self.coeffs.g_var,
                                self.bcs, petsc_options=self.petsc_options,
                                terms=self.terms())

    def lam_weight(self) -> float:
        """theta^2 of the arclength norm: with n dofs of an O(1) field the dof vector has
        norm ~ sqrt(n) |field|; theta^2 = n / 4 makes a step in s move g and the field
        alike."""
        return max(1.0, self.n_dofs / 4.0)


class PhaseMode(ModeAlignment):
    """The rotation of the pattern: psi = d/d(eps) of the state rotated by eps about the
    centre, psi_u = e_z x u - du/dTheta (reference and current configuration rotated
    together).  The energy is invariant under it, so on a full disk it is a neutral
    direction of every state; it lies in the antisymmetric sector of a symmetric state.  A
    mesh that is not rotation invariant leaves it a small eigenvalue of either sign, which
    is no instability: StateStability reports it as neutral (0 for a radial state, where
    psi = 0)."""

    def __init__(self, problem: "OrganoidProblem"):
        import dolfinx.fem as fem
        u, _ = ufl.split(problem.w)
        v, _ = ufl.split(ufl.TestFunction(problem.W))
        xi = ufl.SpatialCoordinate(problem.om.mesh)
        # d/dTheta along the mesh coordinates: Theta is xi_2 on the computational rectangle
        # (on the full disk the true xi_2 of each cell, reoriented on the seam)
        dtheta = ufl.as_vector([0.0, 1.0]) if problem.om.computational \
            else ufl.as_vector([-xi[1], xi[0]])
        if getattr(problem.om, "xi", None) is not None:
            dtheta = ufl.inv(ufl.grad(reference_coordinates(problem.om))) * dtheta
        psi = ufl.as_vector([-u[1], u[0]]) - ufl.grad(u) * dtheta
        _, J, _ = kinematics(u, problem.om)
        dx = ufl.Measure("dx", domain=problem.om.mesh, metadata={"quadrature_degree": BULK_DEGREE})
        self._L = compat.form(ufl.inner(psi, v) * abs(ufl.det(J)) * dx)
        self._nn = compat.form(ufl.inner(psi, psi) * abs(ufl.det(J)) * dx)
        self._uu = compat.form(ufl.inner(u, u) * abs(ufl.det(J)) * dx)
        self._b = None
        self.comm = problem.comm
        self._fem = fem

    def _scalar(self, form) -> float:
        return self.comm.allreduce(self._fem.assemble_scalar(form), op=compat.MPI.SUM)

    def _norm2(self) -> float:
        """(psi, psi), 0 where psi vanishes to round-off (a radial state)."""
        nn = self._scalar(self._nn)
        return 0.0 if nn <= 1e-20 * max(self._scalar(self._uu), 1e-300) else nn

    def alignment(self, st: Stability, x) -> float:
        """|cos| of the angle between the eigenvector x and psi in st's metric M (0 when
        psi vanishes: a radial state)."""
        nn = self._norm2()
        return self._cosine(st, x, nn) if nn > 0.0 else 0.0

    def load(self, bcs):
        """A new Vec (psi, v) over the problem's space, 0 on the rows of bcs: the phase
        condition's ell (organoid.numerics.arclength, "Phase condition"); None where psi
        vanishes to round-off."""
        return None if self._norm2() == 0.0 else self._assembled(bcs).copy()


# When StateStability solves for eigenpairs (EIGENPAIRS): "needed" at the first state, at
# every state whose inertia (either sector) or rotation verdict differs from the previous
# state's (a point, or a state between points the caller reports with its eigenpairs:
# at(between=False)), and where the caller asks (event states); "every" at every state.
EIGENPAIRS = ("needed", "every")


class StateStability:
    """The stability of the state held in w, computed once per branch point (cached by the
    point's key): inertia and the lowest eigenpairs of the Hessian, in the symmetric sector
    `st` and, on a half domain, the antisymmetric sector `anti` (None: not computed).

    at(key) gives
      negative_directions    unstable directions of the full disk (both sectors);
      negative_directions_antisymmetric  those of the antisymmetric sector ("" if none);
      stable                 1 if neither sector has an unstable or a zero direction;
      lambda_min, m_lambda_min, lambda_min_sector  the lowest eigenvalue over both sectors,
                             the wavenumber of its eigenvector (cos m Theta in the symmetric
                             sector, sin m Theta in the antisymmetric one) and its sector;
      lambda_min_<sector>, m_lambda_min_<sector>  the same per sector;
      eigen_check            1 if in every sector the negative eigenvalues found are as
                             many as the inertia counts, else 0;
      eigen_solved           1 if the eigenpairs were computed at this state, 0 if the
                             inertia alone was (eigenpairs "needed", EIGENPAIRS): then the
                             lambda_min columns are NaN, m_lambda_min and eigen_check empty
                             (the same inertia in both sectors and the same rotation verdict
                             as the previous state: no eigenvalue crossed zero in between);
      neutral_directions     1 where the pattern's rotation (PhaseMode) takes an unstable
                             direction away: the constraint orthogonal to it takes one
                             (PhaseMode.orthogonal, exact) and a negative eigenvector is
                             aligned with it (PhaseMode.neutral; a symmetry's direction is
                             no instability whatever its curvature on the mesh); the
                             counts above are then one fewer, else 0;
      rotation_lambda        the rotation's harmonic Rayleigh quotient (psi, psi) / (psi,
                             H^{-1} psi) in the sector that holds it, where that sector has
                             unstable directions (NaN elsewhere, and at a radial state):
                             negative where the constraint takes a direction away (the
                             rotation is then neutral if rotation_alignment says so); its
                             eigenvalue when psi is an eigenvector (a mix of eigenvectors
                             of both signs brings (psi, H^{-1} psi) towards 0, and the
                             quotient can then lie below the lowest eigenvalue);
      rotation_alignment     where the constraint takes a direction away (rotation_lambda
                             < 0): the largest |cos| of a negative eigenvector with the
                             rotation, ALIGNED or more where the direction is counted
                             neutral, below it where it stays unstable (a genuine mode the
                             constraint would absorb); NaN elsewhere;
      event, event_antisymmetric  (-1)^n of each sector's count (the bifurcation events);
      corner_directions      with contact (`corners` given): how many unstable directions
                             the barrier's corners alone make (organoid.fem.contact,
                             "Corners"): the count with the raw Hessian minus that with the
                             corners clamped, both orthogonal to the pattern's rotation,
                             where vertex-vertex pairs are active (else 0; "" without
                             contact).  The verdict (stable, negative_directions)
                             is the raw Hessian's (the discrete energy's own) unless
                             `clamped`: then the clamped one's, which does not count them.

    The inertia of a state is factorised once for the event functions (parity) and the
    row (at), and the Hessian of a sector assembled once for its inertia and eigenpairs;
    the last INERTIA_KEPT states' inertias are kept (an event's state comes between a
    point's event functions and its row).  `pivots` given to parity: the pivot counts of
    an LDL^T of the symmetric sector's Hessian at that state made elsewhere (the
    continuation's tangent factorises the same J), used instead of factorising it again.
    """

    INERTIA_KEPT = 3

    def __init__(self, st: Stability, probe: BoundaryProbe, anti: Stability | None = None,
                 phase: PhaseMode | None = None, eigenpairs: str = "needed", fourier=(),
                 jacobian: bool = False, corners: dict | None = None,
                 clamped: bool = False, corners_active=lambda: True):
        if eigenpairs not in EIGENPAIRS:
            raise ValueError(f"eigenpairs must be one of {EIGENPAIRS}, got {eigenpairs!r}")
        self.st, self.probe, self.anti, self.phase = st, probe, anti, phase
        # the ball's non-axisymmetric Fourier sectors (organoid.fem.sectors):
        # [(name, Stability, multiplicity, SectorRotation or None)]
        self.fourier = list(fourier)
        self.eigenpairs = eigenpairs
        # the symmetric sector's Hessian is the continuation's Jacobian (same energy,
        # conditions and extra terms): pivots of J's LDL^T may be given for it
        self.jacobian = bool(jacobian)
        # {sector: Stability of the Hessian with the barrier's corners treated the other
        # way (clamped: the verdict's are clamped, these raw)}, and corners_active() ->
        # True where the barrier has vertex-vertex pairs
        self.corners, self.corners_active = corners, corners_active
        self.clamped = bool(clamped)
        self._key, self._value = None, None
        self._ine = {}      # {state key: {sector: Inertia}}, the last INERTIA_KEPT states
        self._last = None   # (raw counts, neutral directions) of the last state reported

    def sectors(self):
        """[(name, Stability)] of the sectors computed."""
        return [("symmetric", self.st)] + ([("antisymmetric", self.anti)] if self.anti else [])

    def _sector(self, name: str) -> Stability:
        if name == "symmetric":
            return self.st
        if name == "antisymmetric":
            return self.anti
        return next(st for n, st, _, _ in self.fourier if n == name)

    def _inertia(self, key, sector: str, pivots=None):
        """The inertia of one sector at the state `key` (factorised once per state; from
        `pivots` for the symmetric sector if given)."""
        known = self._ine.pop(key, {})
        self._ine[key] = known     # the most recent last
        while len(self._ine) > self.INERTIA_KEPT:
            self._ine.pop(next(iter(self._ine)))
        if sector not in known:
            st = self._sector(sector)
            if pivots is not None and sector == "symmetric" and self.jacobian:
                try:
                    known[sector] = st.inertia_of_pivots(*pivots)
                    return known[sector]
                except InertiaError:
                    pass   # not this Hessian's inertia: factorise it here
            with st.at_state(key):
                known[sector] = st.inertia()
        return known[sector]

    def parity(self, key, sector: str = "symmetric", pivots=None) -> float:
        """(-1)^n of one sector's inertia alone (no eigen-solve): the bifurcation event
        function of that sector, evaluated at every trial state of its location.  The
        symmetric sector's is the branch's own (its crossings are the bifurcations the half
        domain can follow); the antisymmetric one's marks the symmetry-breaking ones."""
        name = {"symmetric": "event", "antisymmetric": "event_antisymmetric"}.get(
            sector, "event_nonaxisymmetric")
        if key == self._key:
            return self._value.get(name, math.nan)
        try:
            if sector == "nonaxisymmetric":
                n = sum(self._inertia(key, f[0]).unstable for f in self.fourier)
            else:
                n = self._inertia(key, sector, pivots).unstable
        except InertiaError:
            return math.nan
        return 1.0 if n % 2 == 0 else -1.0

    def count(self, key, sector: str = "symmetric", pivots=None):
        """One sector's unstable count at the state `key`, whose parity `parity` gives
        (None if its inertia is not known)."""
        try:
            return self._inertia(key, sector, pivots).unstable
        except InertiaError:
            return None

    def log_abs_det(self, key, sector: str = "symmetric", pivots=None) -> float:
        """log |det| of the factor whose pivots gave one sector's inertia at the state
        `key` (NaN if not known): with parity's sign, a function continuous through a
        crossing (organoid.numerics.arclength, "Events")."""
        try:
            return self._inertia(key, sector, pivots).log_abs_det
        except InertiaError:
            return math.nan

    def at(self, key, eigenpairs: bool = False, between: bool = False, pivots=None) -> dict:
        """The stability of the state `key` (module docstring); eigenpairs: solve for them
        here whatever the mode; between: a state between two points (an event's), which
        the next point is not compared with; pivots: as for parity."""
        if key == self._key and (self._value.get("eigen_solved") == 1 or not eigenpairs):
            return self._value
        out = {"negative_directions": -1, "negative_directions_antisymmetric": "",
               "stable": "", "lambda_min": math.nan, "m_lambda_min": "",
               "lambda_min_sector": "", "eigen_check": 0, "event": math.nan,
               "event_antisymmetric": math.nan, "eigen_solved": 0}
        counts, sector_stable, zero = {}, {}, False
        last, self._last = self._last, None
        try:
            for name, st in self.sectors():
                ine = self._inertia(key, name, pivots)
                counts[name] = ine.unstable
                sector_stable[name] = ine.stable
                zero = zero or ine.zero > 0
            stable = all(sector_stable.values())
            n = sum(counts.values())
            out["negative_directions"] = n
            if self.anti is not None:
                out["negative_directions_antisymmetric"] = counts["antisymmetric"]
            out["stable"] = int(stable)
            # the parity of the count: a step function whose sign change (one eigenvalue
            # through zero) the driver locates in s, with the factor's log |det| (log_abs_det)
            # as the continuous determinant's magnitude.  ((-1)^n min|lambda| would jump
            # where another eigenvalue becomes the nearest to zero.)
            out["event"] = 1.0 if counts["symmetric"] % 2 == 0 else -1.0
            if self.anti is not None:
                out["event_antisymmetric"] = 1.0 if counts["antisymmetric"] % 2 == 0 else -1.0
            fourier = self._fourier_inertia(key)
            raw = {**counts, **{name: k for name, (k, _) in fourier.items()}}
            zero = zero or any(z for _, z in fourier.values())
            out["neutral_directions"] = 0
            out["rotation_lambda"] = out["rotation_alignment"] = math.nan
            # the pattern's rotation, a symmetry of the energy (in the antisymmetric sector
            # of a half domain, in the one of the full disk): whatever curvature the mesh
            # gives it is no instability.  A direction is the rotation's, neutral, where
            # the constraint orthogonal to it takes one away (exact, from the factor of the
            # inertia above, before any shifted factor of the eigen-solve) and a negative
            # eigenvector is aligned with it (PhaseMode.neutral: both, or the direction
            # stays unstable)
            held = "antisymmetric" if self.anti is not None else "symmetric"
            solved = {}
            if self.phase is not None and counts[held] > 0:
                with self._sector(held).at_state(key) as st:
                    verdict = self.phase.neutral(st, counts[held])
                rest = verdict.unstable
                out["rotation_lambda"], out["rotation_alignment"] = (verdict.quotient,
                                                                     verdict.alignment)
                if verdict.lowest is not None:
                    solved[held] = verdict.lowest
                if rest < counts[held]:
                    out["neutral_directions"] = 1
                    counts[held] = rest
                    n -= 1
                    out["negative_directions"] = n
                    if self.anti is not None:
                        out["negative_directions_antisymmetric"] = counts["antisymmetric"]
                    out["stable"] = int(counts[held] == 0 and all(
                        ok for name, ok in sector_stable.items() if name != held))
            if self.corners is not None:
                out["corner_directions"] = self._corner_directions(counts, key, held)
            # eigenpairs where the counts or the rotation's verdict differ from the last state's
            solve = (eigenpairs or self.eigenpairs == "every" or last is None or zero
                     or last != (raw, out["neutral_directions"]))
            lows = [(name, solved.get(name) or self._lowest(st, raw[name], key))
                    for name, st in self.sectors()] if solve else []
            if solve:
                for sec, lw in lows:
                    out[f"lambda_min_{sec}"] = lw.smallest.eigenvalue
                    out[f"m_lambda_min_{sec}"] = lw.smallest.m
                name, low = min(lows, key=lambda t: t[1].smallest.eigenvalue)
                out["lambda_min"], out["m_lambda_min"] = low.smallest.eigenvalue, low.smallest.m
                out["lambda_min_sector"] = name
                out["eigen_check"] = int(all(lw.check for _, lw in lows))
                out["eigen_solved"] = 1
            else:
                out["eigen_check"] = ""   # nothing to check: no eigen-solve here
            if self.fourier:
                self._fourier_row(out, key, fourier, solve)
            self._last = last if between else (raw, out["neutral_directions"])
        except (EigenSolveError, InertiaError):
            pass  # recorded as unknown (empty / NaN, eigen_check 0), never fatal
        self._key, self._value = key, out
        return out

    def _corner_directions(self, counts: dict, key, held: str):
        """The unstable directions that the barrier's corners alone make (class
        docstring): the verdict's counts minus those of the corners treated the other way,
        both orthogonal to the pattern's rotation in the sector `held` that holds it ("" if
        an inertia fails).  The raw count is never below the clamped one, on any subspace
        (the clamp adds a semidefinite part)."""
        n = sum(counts.values())
        if (n == 0 and not self.clamped) or not self.corners_active():
            return 0
        try:
            other = 0
            for name in counts:
                with self.corners[name].at_state(key) as st:
                    k = st.inertia().unstable
                    if name == held and self.phase is not None and k > 0:
                        k = self.phase.neutral(st, k).unstable
                other += k
        except InertiaError:
            return ""
        return other - n if self.clamped else n - other

    def _fourier_inertia(self, key) -> dict:
        """{name: (unstable count, zero count > 0)} of the Fourier sectors at `key`."""
        out = {}
        for name, _, _, _ in self.fourier:
            ine = self._inertia(key, name)
            out[name] = (ine.unstable, ine.zero > 0)
        return out

    def _fourier_row(self, out: dict, key, fourier: dict, solve: bool):
        """The ball's columns (class docstring of organoid.fem.sectors and
        docs/theory/sphere.md): the axisymmetric count, the non-axisymmetric total (each
        sector m >= 1 counted twice, its cos and sin polarisations), the orders with
        unstable directions, the per-sector counts, and the lowest eigenvalue over all
        sectors.  A sector's rigid rotation is neutral where it takes a direction away
        (ModeAlignment.neutral: the constraint orthogonal to it does, from the factor of
        its inertia before the eigen-solve's shifted one, and a negative eigenvector is
        aligned with it); the sector's lowest eigenvalue then leaves out that of the
        negative eigenvector most aligned with it.  rotation_lambda: the lowest harmonic
        Rayleigh quotient of the rotations of sectors with unstable directions."""
        axi = out["negative_directions"]
        total, orders, per, neutral, check = 0, [], [], 0, True
        lows, quotients = [], []
        for name, st, mult, rot in self.fourier:
            raw, z = fourier[name]
            k, turned = raw, False
            verdict = None
            if rot is not None and raw > 0:
                with st.at_state(key):
                    verdict = rot.neutral(st, raw)
                quotients.append(verdict.quotient)
                if verdict.unstable < raw:
                    k, turned = verdict.unstable, True
                    neutral += mult
            if solve or turned:
                lw = (verdict.lowest if verdict is not None else None) or \
                    self._lowest(st, raw, key)
                check = check and lw.check
                pairs = list(lw.spectrum.pairs)
                if turned:  # the rotation's eigenvalue is no sector's lowest
                    pairs = [p for p in pairs if abs(p.eigenvalue - verdict.eigenvalue)
                             > 1e-12 * (1 + abs(p.eigenvalue))]
                if solve and pairs:
                    lows.append((name, min(pairs, key=lambda p: p.eigenvalue)))
            if k > 0:
                orders.append(name)
            total += mult * k
            per.append(f"{name}:{k}")
            if k > 0 or z:
                out["stable"] = 0
        out["negative_directions_axisymmetric"] = axi
        out["negative_directions_nonaxisymmetric"] = total
        out["negative_directions"] = axi + total
        out["unstable_orders"] = " ".join(orders)
        out["sector_negative_directions"] = " ".join(per)
        out["neutral_directions"] = out.get("neutral_directions", 0) + neutral
        finite = [q for q in quotients if q == q]
        if finite:
            out["rotation_lambda"] = min(finite)
        out["event_nonaxisymmetric"] = 1.0 if sum(v[0] for v in fourier.values()) % 2 == 0 \
            else -1.0
        out["lambda_min_sector"] = "axisymmetric" if out["lambda_min_sector"] == "symmetric" \
            else out["lambda_min_sector"]
        if solve and lows:
            name, low = min(lows, key=lambda t: t[1].eigenvalue)
            lam = low.eigenvalue
            out["lambda_min_nonaxisymmetric"] = lam
            out["lambda_min_sector_nonaxisymmetric"] = name
            if not lam >= out["lambda_min"]:
                # m_lambda_min: the degree l of its P_l^m profile (sectors.SectorProbe)
                out["lambda_min"], out["m_lambda_min"], out["lambda_min_sector"] = \
                    lam, low.m, name
            out["eigen_check"] = int(out["eigen_check"] == 1 and check)

    def descent_stability(self):
        """The Stability a descent to a stable state reads (organoid.numerics.descent): the
        symmetric sector, on the full disk without the pattern's rotation (NeutralExcluded),
        along which a descent would only turn the pattern."""
        if self.anti is None and self.phase is not None:
            return NeutralExcluded(self.st, self.phase)
        return self.st

    def revisit(self, key) -> dict:
        """at(key) with the eigenpairs of a state visited before (the caller has put it
        back into w), the caches of the current state kept."""
        saved = (self._key, self._value, dict(self._ine), self._last)
        try:
            self._key = None
            return self.at(key, eigenpairs=True, between=True)
        finally:
            self._key, self._value, self._ine, self._last = saved

    @staticmethod
    def _lowest(st: Stability, n: int, key=None):
        """The lowest eigenpairs of one sector, the target moved below the most negative
        eigenvalue when the inertia says some are missing (Stability.lowest); the Hessian
        of the state `key` assembled for its inertia is reused.  A solve that converges
        only some pairs gives those: the row then has the lowest found, eigen_check 0."""
        with st.at_state(key):
            return st.lowest(n, partial=True)

    def destroy(self):
        for _, st in self.sectors():
            st.destroy()
        for st in (self.corners or {}).values():
            st.destroy()
        for _, st, _, rot in self.fourier:
            st.destroy()
            if rot is not None:
                rot.destroy()
        if self.phase is not None:
            self.phase.destroy()


class NeutralExcluded:
    """A Stability (organoid.numerics.stability) of the full disk with the pattern's
    rotation (PhaseMode) taken out: its inertia counts the unstable directions orthogonal
    to the rotation (PhaseMode.orthogonal) and its eigenvectors leave out those aligned
    with it (PhaseMode.ALIGNED: a descent pushed along one would only turn the pattern);
    everything else is the wrapped one's."""

    def __init__(self, st: Stability, phase: PhaseMode):
        self._st, self._phase = st, phase

    def __getattr__(self, name):
        return getattr(self._st, name)

    def _aligned(self, x) -> bool:
        return self._phase.alignment(self._st, x) >= PhaseMode.ALIGNED

    def inertia(self, shift: float = 0.0):
        import dataclasses
        ine = self._st.inertia(shift)
        if shift != 0.0 or ine.unstable <= 0:
            return ine
        rest = self._phase.neutral(self._st, ine.unstable).unstable
        if rest == ine.unstable:
            return ine
        return dataclasses.replace(ine, negative=ine.negative - 1, positive=ine.positive + 1)

    def eigenvectors(self):
        out = []
        for lam, x in self._st.eigenvectors():
            if self._aligned(x):
                x.destroy()
            else:
                out.append((lam, x))
        return out
