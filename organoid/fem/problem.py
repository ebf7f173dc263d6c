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
from .energy import BULK_DEGREE, PAPER_MODEL, coefficients, kinematics
from .mesh import CORTEX, LUMEN, reference_cartesian
from .observables import BoundaryProbe, ObservableEvaluator
from .spaces import DEFAULT_ELEMENT, discretise


def mass_form(W, om):
    """M_uu = int du . v dV on the displacement block (reference area |det J| dxi)."""
    du, _ = ufl.split(ufl.TrialFunction(W))
    v, _ = ufl.split(ufl.TestFunction(W))
    _, J, _ = kinematics(du, om)
    dx = ufl.Measure("dx", domain=om.mesh, metadata={"quadrature_degree": BULK_DEGREE})
    return ufl.inner(du, v) * abs(ufl.det(J)) * dx


class OrganoidProblem:
    """The organoid on one mesh and element, with the model's energy.

    params: Params; om: organoid.fem.mesh.OrganoidMesh; element: a name of
    organoid.fem.spaces; model: organoid.fem.energy.OrganoidModel; imperfection: an
    organoid.fem.imperfection.Imperfection (its perturbed reference map dX) or None;
    petsc_options: user options with the package's prefixes, handed to every solver made.
    """

    def __init__(self, params: Params, om, element: str = DEFAULT_ELEMENT,
                 model=PAPER_MODEL, imperfection=None, petsc_options: dict | None = None):
        import dolfinx.fem as fem

        self.params, self.om, self.element, self.model = params, om, element, model
        self.imperfection = imperfection
        self.petsc_options = petsc_options
        self.comm = om.mesh.comm
        self.disc = discretise(om, element)
        self.W = self.disc.W
        self.w = fem.Function(self.W, name="state")
        self.coeffs = coefficients(om.mesh, params, 1.0)
        self.dX = None if imperfection is None else imperfection.dX
        u, p = ufl.split(self.w)
        self.energy = model.energy(u, p, self.coeffs, om, self.dX)
        self._probe = None
        self._evaluator = None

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
            self._probe = BoundaryProbe(self.om, self.W)
        return self._probe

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
        V, vmap = self.W.sub(0).collapse()
        Q, qmap = self.W.sub(1).collapse()
        fu = fem.Function(V)
        fu.interpolate(lambda x: base.displacement(reference_cartesian(x, comp)).T)
        fp = fem.Function(Q)
        aR = self.params.alpha_R

        def radius(x):
            return np.linalg.norm(reference_cartesian(x, comp), axis=-1)

        # per region: the pressure jumps at the interface (p_L vs p_C(r_i)), and interpolation
        # points on the interface must take their own cell's side
        ct = self.om.cell_tags
        fp.interpolate(lambda x: np.full(x.shape[1], base.p_L), cells=ct.find(LUMEN))
        fp.interpolate(lambda x: base.pressure_reference(np.maximum(radius(x), aR * (1 + 1e-14))),
                       cells=ct.find(CORTEX))
        arr = self.w.x.array
        arr[vmap] = fu.x.array
        arr[qmap] = fp.x.array
        self.w.x.scatter_forward()

    # ---- what the drivers need, made on demand ----------------------------------------
    def newton(self, options: NewtonOptions | None = None,
               prefix: str = PREFIXES["newton"]) -> EquilibriumSolver:
        """A Newton solver of the equilibrium at fixed g (SNES + MUMPS)."""
        return EquilibriumSolver(self.energy.total, self.w, self.bcs,
                                 options or NewtonOptions(), prefix=prefix,
                                 petsc_options=self.petsc_options)

    def stability(self, nev: int = 4, target: float | None = None, eps_tol: float | None = None,
                  label=None) -> Stability:
        """The Hessian of the energy at whatever state w holds: SLEPc spectrum (eigenvectors
        classified by the free-boundary wavenumber) and MUMPS inertia."""
        kwargs = {} if target is None else {"target": target}
        if eps_tol is not None:
            kwargs["eps_tol"] = eps_tol
        if label is not None:
            kwargs["label"] = label
        return Stability(self.energy.total, self.w, self.bcs, mass_form(self.W, self.om),
                         n_constrained=self.n_pressure_dofs, classify=self.probe.classify,
                         nev=nev, petsc_options=self.petsc_options, **kwargs)

    def state_stability(self, nev: int = 4) -> "StateStability":
        return StateStability(self.stability(nev=nev), self.probe)

    def observables(self) -> ObservableEvaluator:
        """The observables of the state in w (one evaluator per problem)."""
        if self._evaluator is None:
            self._evaluator = ObservableEvaluator(self.om, self.w, self.energy, self.params,
                                                  self.dX, model=self.model)
        return self._evaluator

    def continuation_problem(self) -> ParameterProblem:
        """R(w, g) = 0 with g the continuation parameter (organoid.numerics.continuation)."""
        return ParameterProblem(self.energy.total, self.w, self.coeffs.g, self.coeffs.g_var,
                                self.bcs, petsc_options=self.petsc_options)

    def lam_weight(self) -> float:
        """theta^2 of the arclength norm: with n dofs of an O(1) field the dof vector has
        norm ~ sqrt(n) |field|; theta^2 = n / 4 makes a step in s move g and the field
        alike."""
        return max(1.0, self.n_dofs / 4.0)


class StateStability:
    """The stability of the state held in w, computed once per branch point (cached by the
    point's key): inertia and the lowest eigenpairs of the Hessian."""

    def __init__(self, st: Stability, probe: BoundaryProbe):
        self.st, self.probe = st, probe
        self._key, self._value = None, None

    def parity(self, key) -> float:
        """(-1)^n of the inertia alone (no eigen-solve): the bifurcation event function,
        evaluated at every trial state of its location."""
        if key == self._key:
            return self._value["event"]
        try:
            n = self.st.inertia().unstable
        except InertiaError:
            return math.nan
        return 1.0 if n % 2 == 0 else -1.0

    def at(self, key) -> dict:
        if key == self._key:
            return self._value
        out = {"negative_directions": -1, "stable": "", "lambda_min": math.nan,
               "m_lambda_min": "", "event": math.nan}
        try:
            ine = self.st.inertia()
            n = ine.unstable
            out["negative_directions"] = n
            out["stable"] = int(ine.stable)
            # the parity of the count: a step function whose sign change (one eigenvalue
            # through zero) the driver locates by bisection in s.  (A continuous choice,
            # (-1)^n min|lambda|, jumps where another eigenvalue is the nearest to zero.)
            out["event"] = 1.0 if n % 2 == 0 else -1.0
            low = self._lowest(n)
            out["lambda_min"], out["m_lambda_min"] = low.eigenvalue, low.m
        except (EigenSolveError, InertiaError):
            pass  # recorded as unknown (empty / NaN), never fatal
        self._key, self._value = key, out
        return out

    def _lowest(self, n: int):
        """The lowest eigenpair.  Shift-and-invert finds the eigenvalues nearest its target
        (just below 0): with n negative ones ask for n + 4 pairs, and if some negative ones
        are still missing (further from 0 than positive ones), solve once more with the
        target below all found."""
        spec = self.st.spectrum(nev=max(self.st.nev, n + 4))
        neg = [p for p in spec.pairs if p.eigenvalue < 0]
        if len(neg) < n:
            low = min(p.eigenvalue for p in spec.pairs)
            spec = self.st.spectrum(nev=max(self.st.nev, n + 4),
                                    target=2.0 * min(low, 0.0) - 1.0)
        return spec.pairs[0]

    def destroy(self):
        self.st.destroy()
