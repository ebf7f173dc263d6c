"""FE linear stability of the radial base state: Hessian eigenvalues (SLEPc), inertia (MUMPS)
and the FE bifurcation threshold g_cr_fe, to cross-validate the Stroh/impedance method.

The Hessian is the Jacobian of the same UFL energy that the equilibrium solver minimises
(organoid.fem.energy.total_energy), taken at the *discrete* radial equilibrium: the analytic
base state (organoid.base) is interpolated into W and polished by Newton (2-3 iterations),
so that the residual vanishes and the Hessian is the consistent second variation of the
discrete problem (see `polish` below for the measured effect).

Eigenproblem.  The mixed Hessian is the saddle-point matrix H = [[K, B^T], [B, 0]]; we solve

    H x = lambda M x,   M = [[M_uu, 0], [0, 0]],   M_uu = int u . v dV (reference area)

so that the finite eigenvalues are those of K restricted to the discrete incompressible
subspace ker B, and pressure directions are infinite eigenvalues (never found by
shift-and-invert).  Dirichlet rows of H carry 1 on the diagonal; M is assembled with 0 there,
so they are infinite eigenvalues too (a 1 in M would plant spurious eigenvalues at 1).

Inertia.  By Sylvester's law and Haynsworth's inertia additivity, if B has full rank n_p,
inertia(H) = inertia(K on ker B) + (n_p, 0, n_p); Dirichlet identity rows add positives only.
So the negative count of the LDL^T factor of H minus n_p is the number of unstable
directions of the incompressible problem, one per unstable circumferential mode m >= 2 on
the half domain (cos(m Theta) radial displacement; the symmetry conditions exclude sin).
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np
import ufl

from ..base import BaseState
from ..params import ParameterError, Params, check_growth
from ..stroh import localisation_of
from . import compat
from .energy import coefficients, total_energy
from .mesh import build_mesh
from .observables import fourier_amplitudes
from .spaces import DEFAULT_ELEMENT, discretise

PETSc = compat.PETSc
MPI = compat.MPI
_counter = itertools.count()

# The interpolated analytic state leaves a residual O(h^k), at which the Hessian is not the
# second variation of the discrete problem.  Measured at (0.9, 0.5), element cr: g_cr_fe/g_cr
# - 1 = 2.99e-3 polished vs 2.66e-3 interpolated (coarse), 1.29e-4 vs 0.93e-4 (default): the
# choice moves g_cr_fe by less than the discretisation error, and both converge.  We polish:
# it is the state the continuation (postbuckle) follows, and the inertia along the path is
# then that of a true discrete equilibrium.
POLISH_DEFAULT = True


class StabilityError(RuntimeError):
    """Base class of the FE stability failures."""


class EigenSolveError(StabilityError):
    """SLEPc did not converge enough eigenpairs; carries the reason and the counts."""

    def __init__(self, reason: str, converged: int, requested: int, g: float):
        super().__init__(f"SLEPc eigen-solve at g = {g:.6g}: {reason}, "
                         f"{converged} of {requested} eigenpairs converged")
        self.reason, self.converged, self.requested, self.g = reason, converged, requested, g


class InertiaError(StabilityError):
    """The LDL^T factorisation failed or gave no inertia."""


class NotBracketedError(StabilityError):
    """The smallest eigenvalue does not change sign in the search interval."""


class SpuriousModeError(StabilityError):
    """The Hessian already has unstable directions below the bracketed threshold (a spurious
    discrete mode): the root of the computed eigenvalue would not be the first bifurcation."""


def _eps_reason_name(r: int) -> str:
    from slepc4py import SLEPc
    names = {v: k for k, v in vars(SLEPc.EPS.ConvergedReason).items() if isinstance(v, int)}
    return names.get(r, str(r))


# ----------------------------------------------------------------------------------------
# Results
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Eigenpair:
    """One finite eigenvalue with its circumferential wavenumber and localisation."""
    eigenvalue: float
    m: int                 # dominant cos(m Theta) coefficient of u_r on the free boundary
    surface_ratio: float   # max |u_r| at X1 = 1 over max |u_r| at X1 = alpha_R
    purity: float          # |a_m| / sqrt(sum a_k^2): 1 for a pure Fourier mode

    @property
    def localisation(self) -> str:
        return localisation_of(self.surface_ratio)


@dataclass(frozen=True)
class Spectrum:
    """Smallest eigenvalues (ascending) of H x = lambda M x at growth g."""
    g: float
    pairs: tuple
    newton_iterations: int
    polished: bool = True  # False: Newton failed, Hessian at the interpolated analytic state

    @property
    def smallest(self) -> Eigenpair:
        return self.pairs[0]

    def for_mode(self, m: int):
        """The smallest eigenpair whose dominant wavenumber is m (None if not computed)."""
        return next((p for p in self.pairs if p.m == m), None)


@dataclass(frozen=True)
class Inertia:
    """Inertia of the factorised saddle-point Hessian at growth g."""
    g: float
    negative: int
    zero: int
    positive: int
    n_pressure: int
    polished: bool = True

    @property
    def unstable(self) -> int:
        """Negative directions beyond the pressure unknowns (unstable incompressible modes)."""
        return self.negative - self.n_pressure


@dataclass(frozen=True)
class FEThreshold:
    """g_cr_fe: root in g of the smallest Hessian eigenvalue on the incompressible subspace."""
    params: Params
    element: str
    resolution: str
    mesh_kind: str
    g_cr: float
    m_cr: int
    localisation: str
    evaluations: int
    n_dofs: int
    g_cr_stroh: float = math.nan
    m_cr_stroh: int = 0
    history: tuple = field(default=(), repr=False)  # (g, smallest eigenvalue, m)

    @property
    def rel_diff(self) -> float:
        return self.g_cr / self.g_cr_stroh - 1.0

    def as_dict(self) -> dict:
        return {**self.params.as_dict(), "element": self.element, "resolution": self.resolution,
                "mesh_kind": self.mesh_kind, "n_dofs": self.n_dofs,
                "g_cr_stroh": self.g_cr_stroh, "m_cr_stroh": self.m_cr_stroh,
                "g_cr_fe": self.g_cr, "m_cr_fe": self.m_cr, "rel_diff": self.rel_diff,
                "localisation_fe": self.localisation, "evaluations": self.evaluations}


@dataclass(frozen=True)
class ModeThresholdFE:
    """g at which the eigenvalue of wavenumber m crosses zero (NaN: not found)."""
    m: int
    g_m: float
    g_m_stroh: float


# ----------------------------------------------------------------------------------------
# The problem: compiled forms and PETSc objects reused across g
# ----------------------------------------------------------------------------------------
class StabilityProblem:
    """Hessian, mass matrix, eigen- and inertia solvers for one (params, mesh, element).

    g is a dolfinx Constant: forms are compiled and matrices allocated once; `at(g)` moves
    the state to the radial equilibrium at g.
    """

    def __init__(self, params: Params, om, element: str = DEFAULT_ELEMENT,
                 polish: bool = POLISH_DEFAULT, nev: int = 6, target: float = -1e-2,
                 eps_tol: float = 1e-10, prefix: str = "organoid"):
        import dolfinx.fem as fem
        import dolfinx.fem.petsc as fem_petsc
        from .solver import EquilibriumSolver

        self.params, self.om, self.element, self.polish = params, om, element, polish
        self.disc = discretise(om, element)
        W = self.disc.W
        self.W = W
        self.comm = om.mesh.comm
        self.w = fem.Function(W)
        u, p = ufl.split(self.w)
        self.coef = coefficients(om.mesh, params, 1.0)
        self.energy = total_energy(u, p, self.coef, om)
        self.newton = EquilibriumSolver(self.energy.total, self.w, self.disc.bcs,
                                        prefix=f"{prefix}_stab_newton")
        self.V, self.vmap = W.sub(0).collapse()
        self.Q, self.qmap = W.sub(1).collapse()
        self.n_pressure = self.disc.n_pressure_dofs
        self.g = None
        self.newton_iterations = 0
        self.polished = False

        # Mass matrix on the displacement block, reference area element |det J| dxi.
        from .energy import BULK_DEGREE, kinematics
        du, _ = ufl.split(ufl.TrialFunction(W))
        v, _ = ufl.split(ufl.TestFunction(W))
        _, J, _ = kinematics(u, om)
        dx = ufl.Measure("dx", domain=om.mesh, metadata={"quadrature_degree": BULK_DEGREE})
        self._m_form = compat.form(ufl.inner(du, v) * abs(ufl.det(J)) * dx)
        self.M = fem_petsc.assemble_matrix(self._m_form, bcs=self.disc.bcs, diagonal=0.0)
        self.M.assemble()
        self.H = None
        self._hbuf = None

        self.nev, self.target, self.eps_tol = nev, target, eps_tol
        self._eps_prefix = f"{prefix}_eps_{next(_counter)}_"
        self._inertia_prefix = f"{prefix}_inertia_{next(_counter)}_"
        self._eps = None
        self._ksp = None
        self._probe = _BoundaryProbe(om, self.comm)

    @property
    def boundary_cells(self) -> int:
        """Cells along the free boundary (P2 nodes: 2 per cell)."""
        n_nodes = self.comm.allreduce(len(self._probe.free_owned))
        return (n_nodes - 1) // 2 if self._probe.half else n_nodes // 2

    @property
    def resolved_modes(self) -> int:
        """Largest m with at least 6 cells per wavelength along the free boundary; higher FE
        modes are not expected to match Stroh's g_m within 0.5%.  (With 4 cells per
        wavelength, the default mesh at (0.9, 0.5) misses one such mode at g = 2.52.)"""
        n = self.boundary_cells
        # half circle: n cells span pi, wavelength 2 pi / m; full circle: n cells span 2 pi
        return n // 3 if self._probe.half else n // 6

    # ---- state --------------------------------------------------------------------------
    def set_base(self, g: float):
        """Interpolate the analytic radial solution at g into w (displacement and pressure)."""
        import dolfinx.fem as fem
        g = check_growth(g)
        self.coef.set(g=g)
        base = BaseState(self.params, g)
        comp = self.om.computational

        def ref_point(x):
            if comp:
                return np.stack([x[0] * np.cos(x[1]), x[0] * np.sin(x[1])], axis=-1)
            return np.stack([x[0], x[1]], axis=-1)

        fu = fem.Function(self.V)
        fu.interpolate(lambda x: base.displacement(ref_point(x)).T)
        fp = fem.Function(self.Q)
        aR = self.params.alpha_R

        def radius(x):
            return np.linalg.norm(ref_point(x), axis=-1)

        # per region: the pressure jumps at the interface (p_L vs p_C(r_i)), and interpolation
        # points on the interface must take their own cell's side
        from .mesh import CORTEX, LUMEN
        ct = self.om.cell_tags
        fp.interpolate(lambda x: np.full(x.shape[1], base.p_L), cells=ct.find(LUMEN))
        fp.interpolate(lambda x: base.pressure_reference(np.maximum(radius(x), aR * (1 + 1e-14))),
                       cells=ct.find(CORTEX))
        arr = self.w.x.array
        arr[self.vmap] = fu.x.array
        arr[self.qmap] = fp.x.array
        self.w.x.scatter_forward()
        self.g = g

    def at(self, g: float) -> int:
        """Move to the (discrete, if polish) radial equilibrium at g; returns Newton iterations.

        On a mesh without rotational symmetry (gmsh) the discrete "radial" state is slightly
        asymmetric and, at a discrete bifurcation point, its Jacobian is singular: Newton can
        diverge there.  Then the interpolated analytic state is kept (`polished` False; it
        differs from the discrete equilibrium by the discretisation error only)."""
        from .solver import ConvergenceError
        self.set_base(g)
        self.polished = False
        self.newton_iterations = 0
        if self.polish:
            try:
                self.newton_iterations = self.newton.solve()
                self.polished = True
            except ConvergenceError:
                self.set_base(g)
        self.H = None
        return self.newton_iterations

    def hessian(self) -> PETSc.Mat:
        if self.H is None:
            # a copy: the Newton solver reuses its Jacobian matrix
            A = self.newton.hessian()
            if self._hbuf is None:
                self._hbuf = A.copy()
            else:
                A.copy(self._hbuf, PETSc.Mat.Structure.SAME_NONZERO_PATTERN)
            self._hbuf.setOption(PETSc.Mat.Option.SYMMETRIC, True)
            self.H = self._hbuf
        return self.H

    # ---- eigenvalues --------------------------------------------------------------------
    def _make_eps(self):
        from slepc4py import SLEPc
        eps = SLEPc.EPS().create(self.comm)
        eps.setOptionsPrefix(self._eps_prefix)
        eps.setProblemType(SLEPc.EPS.ProblemType.GHEP)
        eps.setType(SLEPc.EPS.Type.KRYLOVSCHUR)
        eps.setWhichEigenpairs(SLEPc.EPS.Which.TARGET_REAL)
        eps.setTarget(self.target)
        eps.setTolerances(self.eps_tol, 200)
        st = eps.getST()
        st.setType(SLEPc.ST.Type.SINVERT)
        # M's pattern (displacement block only) is a subset of H's
        st.setMatStructure(PETSc.Mat.Structure.SUBSET_NONZERO_PATTERN)
        ksp = st.getKSP()
        ksp.setType("preonly")
        ksp.getPC().setType("lu")
        ksp.getPC().setFactorSolverType("mumps")
        eps.setFromOptions()
        self._eps = eps
        return eps

    def spectrum(self, nev: int | None = None, target: float | None = None) -> Spectrum:
        """The nev eigenvalues of H x = lambda M x nearest the target (default: just below
        0, so that H - target M stays regular at the threshold), with their wavenumbers,
        sorted ascending."""
        nev = self.nev if nev is None else nev
        eps = self._eps or self._make_eps()
        eps.setTarget(self.target if target is None else target)
        H = self.hessian()
        eps.setOperators(H, self.M)
        eps.setDimensions(nev, max(2 * nev + 1, nev + 15))
        eps.solve()
        reason = eps.getConvergedReason()
        nconv = eps.getConverged()
        if reason < 0 or nconv < nev:
            raise EigenSolveError(_eps_reason_name(reason), nconv, nev, self.g)
        xr = H.createVecRight()
        pairs = []
        for i in range(min(nconv, max(nev, 1) + 4)):
            lam = eps.getEigenpair(i, xr)
            pairs.append(self._classify(lam.real, xr))
        pairs.sort(key=lambda p: p.eigenvalue)
        return Spectrum(g=self.g, pairs=tuple(pairs), newton_iterations=self.newton_iterations,
                        polished=self.polished or not self.polish)

    def _displacement_p2(self, x: PETSc.Vec):
        """The displacement part of a W vector as a Function on the P2 vector space."""
        import dolfinx.fem as fem
        wf = fem.Function(self.W)
        x.copy(wf.vector)
        wf.x.scatter_forward()
        fu = fem.Function(self.V)
        fu.x.array[:] = wf.x.array[self.vmap]
        return self._probe.to_p2(fu)

    def _classify(self, lam: float, x: PETSc.Vec) -> Eigenpair:
        u2 = self._displacement_p2(x)
        m, purity, ratio = self._probe.analyse(u2)
        return Eigenpair(eigenvalue=float(lam), m=m, surface_ratio=ratio, purity=purity)

    def eigenvector(self, index: int = 0, nev: int | None = None):
        """(Eigenpair, P2 displacement) of the index-th smallest computed eigenvalue,
        normalised to max |u_r| = 1 on the free boundary (largest value positive)."""
        spec = self.spectrum(nev)
        eps = self._eps
        H = self.hessian()
        xr = H.createVecRight()
        found = []
        for i in range(eps.getConverged()):
            lam = eps.getEigenpair(i, xr).real
            found.append((lam, i))
        found.sort()
        lam, i = found[index]
        eps.getEigenpair(i, xr)
        u2 = self._displacement_p2(xr)
        ur_max = self._probe.signed_max_ur(u2)
        u2.x.array[:] /= ur_max
        u2.x.scatter_forward()
        pair = next(p for p in spec.pairs if abs(p.eigenvalue - lam) <= 1e-12 * max(1, abs(lam)))
        return pair, u2

    # ---- inertia ------------------------------------------------------------------------
    def inertia(self) -> Inertia:
        """(neg, zero, pos) of the MUMPS LDL^T factor of the saddle-point Hessian."""
        H = self.hessian()
        if self._ksp is None:
            ksp = PETSc.KSP().create(self.comm)
            ksp.setOptionsPrefix(self._inertia_prefix)
            ksp.setType("preonly")
            ksp.getPC().setType("cholesky")
            ksp.getPC().setFactorSolverType("mumps")
            ksp.setFromOptions()
            self._ksp = ksp
        ksp = self._ksp
        ksp.setOperators(H)
        pc = ksp.getPC()
        # MUMPS controls go on the factor itself (options read at factor creation would have
        # to outlive this call).  ICNTL(13)=1: no ScaLAPACK on the root front, else MUMPS'
        # parallel inertia is wrong; ICNTL(24)=1: null-pivot detection, which PETSc needs to
        # report the inertia (CNTL(3)=0: only pivots at round-off level count as zero).
        pc.setFactorSetUpSolverType()
        F = pc.getFactorMatrix()
        F.setMumpsIcntl(13, 1)
        F.setMumpsIcntl(24, 1)
        F.setMumpsIcntl(14, 80)
        try:
            ksp.setUp()
            F = ksp.getPC().getFactorMatrix()
            neg, zero, pos = F.getInertia()
        except PETSc.Error as e:
            raise InertiaError(f"LDL^T factorisation at g = {self.g:.6g} failed: {e}") from e
        return Inertia(g=self.g, negative=int(neg), zero=int(zero), positive=int(pos),
                       n_pressure=self.n_pressure, polished=self.polished or not self.polish)

    def destroy(self):
        for obj in (self._eps, self._ksp, self._hbuf, self.M):
            if obj is not None:
                obj.destroy()
        self.newton.destroy()


class _BoundaryProbe:
    """Radial displacement on the free boundary (R = 1) and at the interface (R = alpha_R),
    from the nodes of a P2 vector space: Fourier analysis over Theta and amplitudes."""

    def __init__(self, om, comm):
        import dolfinx.fem as fem
        self.comm = comm
        self.V2 = fem.FunctionSpace(om.mesh, ufl.VectorElement("Lagrange", om.mesh.ufl_cell(), 2))
        xyz = self.V2.tabulate_dof_coordinates()
        if om.computational:
            R, T = xyz[:, 0], xyz[:, 1]
        else:
            R, T = np.hypot(xyz[:, 0], xyz[:, 1]), np.arctan2(xyz[:, 1], xyz[:, 0])
        aR = om.spec.alpha_R
        tol = 1e-8
        self.free = np.nonzero(np.abs(R - 1.0) < tol)[0]
        n_owned = self.V2.dofmap.index_map.size_local
        self.free_owned = self.free[self.free < n_owned]
        self.iface = np.nonzero(np.abs(R - aR) < tol)[0]
        self.theta_free = T[self.free]
        self.theta_iface = T[self.iface]
        self.half = om.computational or bool(comm.allreduce(float(np.min(T, initial=0.0)),
                                                            op=MPI.MIN) > -1e-8)
        n_free = comm.allreduce(len(self.free))
        self.m_max = max(8, n_free // 2)

    def to_p2(self, fu):
        import dolfinx.fem as fem
        u2 = fem.Function(self.V2)
        u2.interpolate(fu)
        u2.x.scatter_forward()
        return u2

    def _ur(self, u2, nodes, theta):
        a = u2.x.array.reshape(-1, 2)
        return a[nodes, 0] * np.cos(theta) + a[nodes, 1] * np.sin(theta)

    def _gather(self, theta, values):
        th = np.concatenate(self.comm.allgather(theta))
        va = np.concatenate(self.comm.allgather(values))
        th, idx = np.unique(np.round(th, 12), return_index=True)
        return th, va[idx]

    def analyse(self, u2):
        """(dominant m, purity, max|u_r| free / max|u_r| interface)."""
        th, ur = self._gather(self.theta_free, self._ur(u2, self.free, self.theta_free))
        amp = fourier_amplitudes(th, ur, self.m_max, full=not self.half)
        m = int(np.argmax(amp))
        purity = float(amp[m] / max(np.sqrt(np.sum(amp**2)), 1e-300))
        free_max = self.comm.allreduce(float(np.max(np.abs(ur), initial=0.0)), op=MPI.MAX)
        ui = self._ur(u2, self.iface, self.theta_iface)
        int_max = self.comm.allreduce(float(np.max(np.abs(ui), initial=0.0)), op=MPI.MAX)
        ratio = free_max / int_max if int_max > 0 else math.inf
        return m, purity, ratio

    def signed_max_ur(self, u2) -> float:
        th, ur = self._gather(self.theta_free, self._ur(u2, self.free, self.theta_free))
        k = int(np.argmax(np.abs(ur)))
        return float(ur[k])


# ----------------------------------------------------------------------------------------
# Functions
# ----------------------------------------------------------------------------------------
def make_problem(params: Params, resolution: str = "default", element: str = DEFAULT_ELEMENT,
                 mesh_kind: str = "polar", resolve_mode: int | None = None,
                 **kw) -> StabilityProblem:
    om = build_mesh(params.alpha_R, resolution, kind=mesh_kind, resolve_mode=resolve_mode)
    return StabilityProblem(params, om, element, **kw)


def spectrum_at(problem: StabilityProblem, g: float, nev: int | None = None) -> Spectrum:
    problem.at(g)
    return problem.spectrum(nev)


def inertia_at(problem: StabilityProblem, g: float) -> Inertia:
    problem.at(g)
    return problem.inertia()


def _brent(f, a, b, fa, fb, xtol, maxiter=40):
    """scipy's brentq on a function with cached end values (avoids re-evaluating them)."""
    from scipy.optimize import brentq
    cache = {a: fa, b: fb}

    def fc(x):
        if x not in cache:
            cache[x] = f(x)
        return cache[x]
    return brentq(fc, a, b, xtol=xtol, rtol=4 * np.finfo(float).eps, maxiter=maxiter)


def fe_threshold(problem: StabilityProblem, g_guess: float, rel_bracket: float = 0.03,
                 xtol: float = 1e-6, max_expand: int = 6, stroh=None,
                 resolution: str = "", mesh_kind: str = "") -> FEThreshold:
    """Root in g of the smallest eigenvalue, bracketed around g_guess (the Stroh g_cr)."""
    history = []

    def smallest(g):
        spec = spectrum_at(problem, g)
        p = spec.smallest
        history.append((g, p.eigenvalue, p.m, p.localisation))
        return p.eigenvalue

    width = rel_bracket * g_guess
    a, b = max(1.0, g_guess - width), g_guess + width
    fa, fb = smallest(a), smallest(b)
    k = 0
    while fa < 0 and a > 1.0 and k < max_expand:
        b, fb = a, fa
        a = max(1.0, a - width)
        fa = smallest(a)
        k += 1
    while fb > 0 and k < max_expand:
        a, fa = b, fb
        b = b + width
        fb = smallest(b)
        k += 1
    if not (fa > 0 > fb):
        raise NotBracketedError(f"smallest eigenvalue has no sign change in [{a:.6g}, {b:.6g}]"
                                f" (values {fa:.3e}, {fb:.3e})")
    # the eigen-solve sees only eigenvalues near 0: check by the inertia that nothing is
    # unstable below the bracket (spurious modes can be very negative, e.g. P2-P0, TH)
    problem.at(a)
    ine = problem.inertia()
    if ine.unstable != 0:
        raise SpuriousModeError(f"{ine.unstable} unstable direction(s) at g = {a:.6g}, below the "
                                f"bracketed threshold ({problem.element} on this mesh)")
    g_cr = _brent(smallest, a, b, fa, fb, xtol)
    spec = spectrum_at(problem, g_cr)
    # wavenumber: the eigenpair nearest zero at the root
    crit = min(spec.pairs, key=lambda p: abs(p.eigenvalue))
    history.append((g_cr, crit.eigenvalue, crit.m, crit.localisation))
    return FEThreshold(params=problem.params, element=problem.element,
                       resolution=resolution or problem.om.spec.resolution,
                       mesh_kind=mesh_kind or problem.om.spec.kind, g_cr=float(g_cr),
                       m_cr=crit.m, localisation=crit.localisation, evaluations=len(history),
                       n_dofs=problem.disc.n_dofs,
                       g_cr_stroh=float(stroh.g_cr) if stroh is not None else math.nan,
                       m_cr_stroh=int(stroh.m_cr) if stroh is not None else 0,
                       history=tuple(history))


def check_threshold(params: Params, resolution: str = "default",
                    element: str = DEFAULT_ELEMENT, mesh_kind: str = "polar",
                    problem: StabilityProblem | None = None, **kw) -> FEThreshold:
    """Stroh g_cr (organoid.stroh) and the FE g_cr_fe bracketed around it.  The mesh
    resolves the Stroh critical wavenumber along Theta (mesh.build_mesh resolve_mode)."""
    from ..stroh import critical_threshold
    th = critical_threshold(params.alpha_R, params.alpha_gamma, params.alpha_k)
    own = problem is None
    problem = problem or make_problem(params, resolution, element, mesh_kind,
                                      resolve_mode=th.m_cr)
    try:
        return fe_threshold(problem, th.g_cr, stroh=th, resolution=resolution,
                            mesh_kind=mesh_kind, **kw)
    finally:
        if own:
            problem.destroy()


def mode_thresholds_fe(problem: StabilityProblem, modes, g_stroh: dict, rel_bracket=0.03,
                       xtol: float = 1e-6, nev: int = 12) -> list:
    """Per-mode FE thresholds: the g at which the smallest eigenvalue with dominant
    wavenumber m crosses zero, bracketed around the Stroh g_m.  Spectra are cached by g."""
    cache = {}

    def spec(g):
        if g not in cache:
            cache[g] = spectrum_at(problem, g, nev)
        return cache[g]

    out = []
    for m in modes:
        gs = g_stroh.get(m, math.nan)
        if not np.isfinite(gs):
            out.append(ModeThresholdFE(m, math.nan, gs))
            continue

        def lam(g, m=m):
            p = spec(g).for_mode(m)
            return math.nan if p is None else p.eigenvalue
        a, b = gs * (1 - rel_bracket), gs * (1 + rel_bracket)
        fa, fb = lam(a), lam(b)
        if not (np.isfinite(fa) and np.isfinite(fb) and fa > 0 > fb):
            out.append(ModeThresholdFE(m, math.nan, gs))
            continue
        try:
            root = _brent(lambda g: _nan_guard(lam(g)), a, b, fa, fb, xtol)
        except (ValueError, RuntimeError):
            root = math.nan
        out.append(ModeThresholdFE(m, float(root), gs))
    return out


def _nan_guard(v):
    if not np.isfinite(v):
        raise ValueError("mode left the computed part of the spectrum")
    return v


def critical_eigenvector(params: Params, g: float, om, element: str = DEFAULT_ELEMENT):
    """Displacement of the eigenvector of the smallest Hessian eigenvalue at g, as a Function
    on a P2 vector space, normalised to max |u_r| = 1 on the free boundary."""
    problem = StabilityProblem(params, om, element)
    try:
        problem.at(g)
        _, u2 = problem.eigenvector(0)
        return u2
    finally:
        problem.destroy()


def stroh_count(g_m: dict, g: float) -> int:
    """Stroh modes m >= 2 with g_m < g (each counted once on the half domain)."""
    return int(sum(1 for m, gm in g_m.items() if m >= 2 and np.isfinite(gm) and gm < g))


def stroh_table(params: Params, m_max: int = 200, g_max: float = 2.7) -> dict:
    """Stroh g_m for m = 2..m_max below g_max (organoid.stroh.mode_thresholds)."""
    from ..stroh import mode_thresholds
    mt = mode_thresholds(params, np.arange(2, m_max + 1), g_max=g_max)
    return {int(m): float(x) for m, x in zip(mt.modes, mt.g)}


def log0(comm, *args, **kw):
    """print on rank 0 only."""
    if comm.rank == 0:
        print(*args, **kw, flush=True)


__all__ = ["StabilityProblem", "Spectrum", "Eigenpair", "Inertia", "FEThreshold",
           "ModeThresholdFE", "EigenSolveError", "InertiaError", "NotBracketedError",
           "SpuriousModeError",
           "StabilityError", "make_problem", "spectrum_at", "inertia_at", "fe_threshold",
           "check_threshold", "mode_thresholds_fe", "critical_eigenvector", "stroh_count",
           "stroh_table", "log0", "ParameterError"]
