"""FE stability along the radial path: the Hessian check of the Stroh thresholds.

The radial base state is one initial state for the generic stability layer
(organoid.numerics.stability.Stability): the model's radial state (OrganoidModel.radial_state,
organoid.base: closed form for the paper's model) is interpolated into W
and polished by Newton (2-3 iterations), so that the residual vanishes and the Hessian is
the consistent second variation of the discrete problem.  Then

  * `RadialProblem.spectrum()` / `.inertia()`: lowest eigenpairs with their wavenumbers and
    the number of unstable directions (one per unstable mode m >= 2 on the half domain:
    cos(m Theta) radial displacement; the symmetry conditions exclude sin);
  * `fe_threshold`: the root in g of the smallest eigenvalue, bracketed around Stroh's g_cr;
  * `inertia_path`: inertia against the Stroh count of modes with g_m < g along the path
    (the spurious-mode check of the mixed elements).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..params import ParameterError, Params, check_growth
from ..sphere_stroh import degree_thresholds, sphere_threshold
from ..stroh import critical_threshold, mode_thresholds
from ..fem import compat
from ..fem.energy import BALL, PAPER_MODEL
from ..fem.mesh import build_mesh
from ..fem.problem import OrganoidProblem
from ..fem.spaces import DEFAULT_ELEMENT
from ..numerics.newton import ConvergenceError
from ..numerics.petsctools import PREFIXES
from ..numerics.roots import bracketed_secant
from ..numerics.stability import (Eigenpair, EigenSolveError, Inertia, InertiaError,
                                  Spectrum, StabilityError)

# The interpolated analytic state leaves a residual O(h^k), at which the Hessian is not the
# second variation of the discrete problem.  Measured at (0.9, 0.5), element cr: g_cr_fe/g_cr
# - 1 = 2.99e-3 polished vs 2.66e-3 interpolated (coarse), 1.29e-4 vs 0.93e-4 (default): the
# choice moves g_cr_fe by less than the discretisation error, and both converge.  We polish:
# it is the state the continuation (postbuckle) follows, and the inertia along the path is
# then that of a true discrete equilibrium.
POLISH_DEFAULT = True
# The ball (fem.energy.BALL) is not polished: its interface modes form a flat band (g_l
# within ~1e-4 of each other near g_cr), and near the band's crossing the polishing Newton
# moves the state along the nearly null, axis-localised mixtures of those degrees (the
# meridional mesh is not spherically symmetric), so that the smallest eigenvalue jumps
# between neighbouring g and its root is no clean crossing (measured at (0.7, 2.0), coarse:
# eigenvalues +1.37, -6.8, -0.6 at g = 1.67820, 1.67824, 1.67830).  The interpolated radial
# state is smooth in g and differs from the discrete equilibrium by the discretisation error.
POLISH_BALL = False
# Largest change of a displacement dof by the polishing Newton accepted as the
# discretisation error of the analytic state (a jump to another solution moves the free
# boundary by O(0.1 - 1); the pressure, whose error is larger and material dependent, is
# not compared).
POLISH_MAX_CHANGE = 0.05
MPI_MAX = compat.MPI.MAX

# The FE thresholds converge to the Stroh ones within 0.5% (tests/crossval): a discrete mode
# crossing up to that much before its Stroh g_m is discretisation error, not a spurious mode.
SPURIOUS_TOL = 0.005

# Bound on the number of g values of one inertia path (each is a factorisation).
MAX_PATH_POINTS = 10_000


class NotBracketedError(StabilityError):
    """The smallest eigenvalue does not change sign in the search interval."""


# An FE threshold further than this from the Stroh one is not discretisation error (that
# is below 0.5 %, tests/crossval) but a mode the mesh does not resolve, e.g. an interface
# mode of high m on a coarse mesh at large alpha_gamma
FE_THRESHOLD_TOL = 0.02


class ThresholdMismatchError(StabilityError):
    """The FE critical point lies too far from the Stroh threshold to be the same mode."""

    reason = "threshold_mismatch"


def threshold_mismatch(g_fe: float, m_fe: int, g_stroh: float, m_stroh: int, mesh: str,
                       tol: float = FE_THRESHOLD_TOL, wavenumber: str = "m") -> str | None:
    """A sentence if the FE threshold g_fe (mode m_fe) is more than tol away from the Stroh
    g_stroh (m_stroh) on the mesh described by `mesh`, else None.  wavenumber: its name,
    "m" (disk) or "l" (ball)."""
    if not (math.isfinite(g_fe) and math.isfinite(g_stroh)) or abs(g_fe / g_stroh - 1) <= tol:
        return None
    side = "below" if g_fe < g_stroh else "above"
    k = wavenumber
    return (f"the FE critical point g_c = {g_fe:.6g} ({k} = {m_fe}) lies "
            f"{100 * abs(g_fe / g_stroh - 1):.1f} % {side} the Stroh threshold g_cr = "
            f"{g_stroh:.6g} ({k}_cr = {m_stroh}): the {mesh} mesh does not resolve the critical "
            f"mode (more than {100 * tol:g} % is not discretisation error); use a finer "
            f"--resolution")


class SpuriousModeError(StabilityError):
    """The Hessian already has unstable directions below the bracketed threshold (a spurious
    discrete mode): the root of the computed eigenvalue would not be the first bifurcation."""


@dataclass(frozen=True)
class FEThreshold:
    """g_cr_fe: root in g of the smallest Hessian eigenvalue on the incompressible subspace.
    m_cr (m_cr_stroh) is the critical wavenumber: the mode m of the disk, the degree l of
    the ball (geometry "sphere"; as_dict then names them l_cr_fe, l_cr_stroh)."""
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
    geometry: str = "disk"
    purity: float = math.nan  # of the critical eigenvector's wavenumber (Eigenpair.purity)

    @property
    def rel_diff(self) -> float:
        return self.g_cr / self.g_cr_stroh - 1.0

    @property
    def wavenumber(self) -> str:
        """"l" (the ball's degree) or "m" (the disk's mode)."""
        return "l" if self.geometry == "sphere" else "m"

    def as_dict(self) -> dict:
        k = self.wavenumber
        d = {**self.params.as_dict(), "element": self.element, "resolution": self.resolution,
             "mesh_kind": self.mesh_kind, "n_dofs": self.n_dofs,
             "g_cr_stroh": self.g_cr_stroh, f"{k}_cr_stroh": self.m_cr_stroh,
             "g_cr_fe": self.g_cr, f"{k}_cr_fe": self.m_cr, "rel_diff": self.rel_diff,
             "localisation_fe": self.localisation, "evaluations": self.evaluations}
        return {"geometry": self.geometry, **d} if self.geometry != "disk" else d


@dataclass(frozen=True)
class ModeThresholdFE:
    """g at which the eigenvalue of wavenumber m crosses zero (NaN: not found)."""
    m: int
    g_m: float
    g_m_stroh: float


class RadialProblem:
    """The radial state of a model on one (params, mesh, element), with its Hessian check.

    g is a dolfinx Constant: forms are compiled and matrices allocated once; `at(g)` moves
    the state to the (polished) radial equilibrium at g; `stability` is the generic
    organoid.numerics.stability.Stability of the energy at that state.
    """

    def __init__(self, params: Params, om, element: str = DEFAULT_ELEMENT,
                 polish: bool = POLISH_DEFAULT, nev: int = 6, target: float = -1e-2,
                 eps_tol: float = 1e-10, model=PAPER_MODEL, petsc_options: dict | None = None):
        self.problem = pb = OrganoidProblem(params, om, element, model,
                                            petsc_options=petsc_options)
        self.params, self.om, self.element, self.polish = params, om, element, polish
        self.model = model
        self.disc, self.W, self.comm, self.w = pb.disc, pb.W, pb.comm, pb.w
        self.coef, self.energy = pb.coeffs, pb.energy
        self.newton = pb.newton(prefix=PREFIXES["stability_newton"])
        (self.V, self.vmap), _ = pb.subspaces()
        self.n_pressure = self.disc.n_pressure_dofs
        self.g = None
        self.probe = pb.probe
        self.stability = pb.stability(nev=nev, target=target, eps_tol=eps_tol,
                                      label=lambda: self.g)
        self.nev = nev

    @property
    def newton_iterations(self) -> int:
        return self.stability.newton_iterations

    @property
    def polished(self) -> bool:
        return self.stability.polished

    @property
    def boundary_cells(self) -> int:
        return self.probe.boundary_cells

    @property
    def resolved_modes(self) -> int:
        """Largest m with at least 6 cells per wavelength along the free boundary; higher FE
        modes are not expected to match Stroh's g_m within 0.5%.  (With 4 cells per
        wavelength, the default mesh at (0.9, 0.5) misses one such mode at g = 2.52.)
        The ball's P_l(cos Theta) has the wavelength 2 pi / (l + 1/2) in Theta."""
        n = self.boundary_cells
        if self.model.geometry is BALL:
            return int(n / 3 - 0.5)
        # half circle: n cells span pi, wavelength 2 pi / m; full circle: n cells span 2 pi
        return n // 3 if self.probe.half else n // 6

    # ---- state --------------------------------------------------------------------------
    def set_base(self, g: float):
        """Interpolate the closed-form radial solution at g into w (displacement, pressure)."""
        self.problem.set_radial(g)
        self.g = float(self.problem.g)

    def at(self, g: float) -> int:
        """Move to the (discrete, if polish) radial equilibrium at g; returns Newton iterations.

        On a mesh without rotational symmetry (gmsh) the discrete "radial" state is slightly
        asymmetric and, at a discrete bifurcation point, its Jacobian is singular: Newton can
        diverge there.  Then the interpolated analytic state is kept (`polished` False; it
        differs from the discrete equilibrium by the discretisation error only)."""
        self.set_base(g)
        st = self.stability
        st.polished = not self.polish
        st.newton_iterations = 0
        if self.polish:
            base = self.w.x.array.copy()
            try:
                st.newton_iterations = self.newton.solve()
                st.polished = True
            except ConvergenceError:
                self.set_base(g)
            else:
                # Within round-off of a discrete bifurcation point the Jacobian is singular:
                # the residual of the interpolated state has a component along the critical
                # mode (the alternating-diagonal mesh is not rotation invariant), which
                # Newton then amplifies by 1/lambda onto another solution.  The polished
                # state differs from the analytic one by the discretisation error only;
                # anything larger is such a jump: keep the analytic state.
                du = (self.w.x.array - base)[self.vmap]  # the displacement only: the
                # pressure's discretisation error is larger, e.g. for stiffening tissues
                jump = self.comm.allreduce(float(np.max(np.abs(du), initial=0.0)), op=MPI_MAX)
                if jump > POLISH_MAX_CHANGE:
                    self.set_base(g)
                    st.polished = False
        return st.newton_iterations

    def at_extrapolated(self, g: float, dg: float) -> None:
        """The discrete radial equilibrium at g extrapolated linearly from the polished states
        at g - 2 dg and g - dg (error O(dg^2)): for g at a discrete bifurcation point, where
        Newton on the singular Jacobian cannot be trusted (see `at`)."""
        self.at(g - 2 * dg)
        w2 = self.w.x.array.copy()
        self.at(g - dg)
        w1 = self.w.x.array.copy()
        self.w.x.array[:] = 2 * w1 - w2
        self.w.x.scatter_forward()
        self.coef.set(g=g)
        self.g = g

    def hessian(self):
        return self.stability.hessian()

    def spectrum(self, nev: int | None = None, target: float | None = None) -> Spectrum:
        return self.stability.spectrum(nev, target)

    def inertia(self) -> Inertia:
        return self.stability.inertia()

    def eigenvector(self, index: int = 0, nev: int | None = None):
        """(Eigenpair, P2 displacement) of the index-th smallest computed eigenvalue,
        normalised to max |u_r| = 1 on the free boundary (largest value positive)."""
        spec = self.spectrum(nev)
        vecs = self.stability.eigenvectors()
        lam, x = vecs[index]
        u2 = self.probe.displacement_p2(x)
        for _, v in vecs:
            v.destroy()
        u2.x.array[:] /= self.probe.signed_max_ur(u2)
        u2.x.scatter_forward()
        pair = next(p for p in spec.pairs if abs(p.eigenvalue - lam) <= 1e-12 * max(1, abs(lam)))
        return pair, u2

    def destroy(self):
        self.stability.destroy()
        self.newton.destroy()


# ----------------------------------------------------------------------------------------
# Functions
# ----------------------------------------------------------------------------------------
def make_problem(params: Params, resolution: str = "default", element: str = DEFAULT_ELEMENT,
                 mesh_kind: str = "polar", resolve_mode: int | None = None,
                 **kw) -> RadialProblem:
    model = kw.get("model", PAPER_MODEL)
    if model.geometry is BALL:
        kw.setdefault("polish", POLISH_BALL)
    om = build_mesh(params.alpha_R, resolution, kind=mesh_kind, resolve_mode=resolve_mode,
                    geometry=model.geometry.name)
    return RadialProblem(params, om, element, **kw)


def spectrum_at(problem: RadialProblem, g: float, nev: int | None = None) -> Spectrum:
    problem.at(g)
    return problem.spectrum(nev)


def inertia_at(problem: RadialProblem, g: float) -> Inertia:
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


# the eigenpairs an FE threshold computes at each g: the smallest one and its neighbour (the
# target just below 0 finds them first; the inertia below the bracket covers the rest)
THRESHOLD_NEV = 2


def fe_threshold(problem: RadialProblem, g_guess: float, rel_bracket: float = 0.002,
                 xtol: float = 1e-6, max_expand: int = 6, stroh=None,
                 resolution: str = "", mesh_kind: str = "") -> FEThreshold:
    """Root in g of the smallest eigenvalue, bracketed around g_guess (the Stroh g_cr).
    The bracket is narrow (FE and Stroh agree to about 1e-3 on the default meshes) and
    widened, doubling, while it holds no sign change: fewer eigen-solves, and the
    smallest eigenvalue is smooth near the root (further away another mode can take over).
    Inside it, secant steps (organoid.numerics.roots.bracketed_secant) to within xtol on
    the lowest eigenvalue: where the inertia counts eigenvalues below the eigen-solve's
    target, it is one of those (negative), not the smallest one found."""
    history = []
    spectra = {}   # every spectrum computed, by g: the root is one of the secant's points
    below = {}     # by g: the eigenvalues below the eigen-solve's target (its factor's inertia)

    def smallest(g):
        spec = spectrum_at(problem, g, THRESHOLD_NEV)
        spectra[g] = spec
        below[g] = problem.stability.target_inertia().unstable
        p = spec.smallest
        lam = p.eigenvalue
        if below[g] > 0:
            # eigenvalues below the target, which shift-and-invert does not see: the lowest
            # is one of them, negative, and the target stands in for its value (else, where
            # many modes cross together, the root found can be a later one's)
            lam = min(lam, problem.stability.target)
        history.append((g, lam, p.m, p.localisation))
        return lam

    width = rel_bracket * g_guess
    a, b = max(1.0, g_guess - width), g_guess + width
    fa, fb = smallest(a), smallest(b)
    k = 0
    while fa < 0 and a > 1.0 and k < max_expand:
        b, fb = a, fa
        width *= 2
        a = max(1.0, a - width)
        fa = smallest(a)
        k += 1
    while fb > 0 and k < max_expand:
        a, fa = b, fb
        width *= 2
        b = b + width
        fb = smallest(b)
        k += 1
    if not (fa > 0 > fb):
        raise NotBracketedError(f"smallest eigenvalue has no sign change in [{a:.6g}, {b:.6g}]"
                                f" (values {fa:.3e}, {fb:.3e})")
    # the eigen-solve sees only eigenvalues near its target: check by the inertia that
    # nothing is unstable below the bracket (spurious modes can be very negative, e.g.
    # P2-P0, TH).  The smallest eigenvalue found there is fa > 0, so none lies between the
    # target (below 0) and fa: the unstable ones are those below the target.
    if below[a] != 0:
        raise SpuriousModeError(f"{below[a]} unstable direction(s) at g = {a:.6g}, below the "
                                f"bracketed threshold ({problem.element} on this mesh)")
    g_cr, _, _ = bracketed_secant(smallest, a, fa, b, fb, xtol)
    spec = spectra[g_cr] if g_cr in spectra else spectrum_at(problem, g_cr)
    # wavenumber: the eigenpair nearest zero at the root
    crit = min(spec.pairs, key=lambda p: abs(p.eigenvalue))
    history.append((g_cr, crit.eigenvalue, crit.m, crit.localisation))
    return FEThreshold(params=problem.params, element=problem.element,
                       resolution=resolution or problem.om.spec.resolution,
                       mesh_kind=mesh_kind or problem.om.spec.kind, g_cr=float(g_cr),
                       m_cr=crit.m, localisation=crit.localisation, evaluations=len(history),
                       n_dofs=problem.disc.n_dofs,
                       g_cr_stroh=float(stroh.g_cr) if stroh is not None else math.nan,
                       m_cr_stroh=critical_wavenumber(stroh) if stroh is not None else 0,
                       history=tuple(history), geometry=problem.model.geometry.name,
                       purity=float(crit.purity))


def critical_wavenumber(th) -> int:
    """m_cr of a disk threshold (organoid.stroh), l_cr of a ball's (organoid.sphere_stroh)."""
    return int(th.l_cr if hasattr(th, "l_cr") else th.m_cr)


def stroh_threshold(params: Params, model=PAPER_MODEL):
    """The Stroh threshold of the model's geometry: organoid.stroh.critical_threshold (disk)
    or organoid.sphere_stroh.sphere_threshold (ball)."""
    if model.geometry is BALL:
        return sphere_threshold(params.alpha_R, params.alpha_gamma, tissue=model.tissue)
    return critical_threshold(params.alpha_R, params.alpha_gamma, params.alpha_k,
                              tissue=model.tissue)


def check_threshold(params: Params, resolution: str = "default",
                    element: str = DEFAULT_ELEMENT, mesh_kind: str = "polar",
                    problem: RadialProblem | None = None, model=PAPER_MODEL,
                    petsc_options: dict | None = None, **kw) -> FEThreshold:
    """Stroh g_cr (organoid.stroh, or organoid.sphere_stroh for the ball) and the FE g_cr_fe
    bracketed around it.  The mesh resolves the Stroh critical wavenumber along Theta
    (mesh.build_mesh resolve_mode; for the ball's P_l the same count of cells per
    wavelength within 1/(2 l))."""
    th = stroh_threshold(params, model)
    own = problem is None
    problem = problem or make_problem(params, resolution, element, mesh_kind,
                                      resolve_mode=critical_wavenumber(th), model=model,
                                      petsc_options=petsc_options)
    try:
        return fe_threshold(problem, th.g_cr, stroh=th, resolution=resolution,
                            mesh_kind=mesh_kind, **kw)
    finally:
        if own:
            problem.destroy()


@dataclass(frozen=True)
class SectorThreshold:
    """The root in g of the lowest eigenvalue of the ball's Fourier sector m
    (organoid.fem.sectors; "torsion" for m = 0) on the radial path, NaN if it has no
    sign change in the bracket."""
    m: int
    g_cr: float
    evaluations: int


def sector_thresholds(problem: RadialProblem, orders, g_guess: float,
                      rel_bracket: float = 0.03, xtol: float = 1e-6, nev: int = 4) -> list:
    """SectorThreshold of each order m in `orders` on the ball's radial path of `problem`
    (bracketed in g_guess (1 -+ rel_bracket)).  At the spherically symmetric state the
    spectrum does not depend on the order: sector m has the degrees l >= m, each with its
    g_l, so its root is the axisymmetric one for every m <= l_cr (the check of the
    sectors' derivation, tests/test_sphere_sectors.py)."""
    from ..fem.sectors import FourierSector
    if problem.model.geometry is not BALL:
        raise ParameterError("the Fourier sectors are the ball's (geometry sphere)")
    out = []
    for m in orders:
        st = FourierSector(problem.problem, m).stability(nev=nev, label=lambda: problem.g)
        count = [0]

        def lowest(g, st=st):
            problem.at(g)
            count[0] += 1
            return st.spectrum().smallest.eigenvalue
        try:
            a, b = g_guess * (1 - rel_bracket), g_guess * (1 + rel_bracket)
            fa, fb = lowest(a), lowest(b)
            root = _brent(lowest, a, b, fa, fb, xtol) if fa > 0 > fb else math.nan
        finally:
            st.destroy()
        out.append(SectorThreshold(int(m), float(root), count[0]))
    return out


def mode_thresholds_fe(problem: RadialProblem, modes, g_stroh: dict, rel_bracket=0.03,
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


def critical_eigenvector(params: Params, g: float, om, element: str = DEFAULT_ELEMENT,
                         model=PAPER_MODEL):
    """Displacement of the eigenvector of the smallest Hessian eigenvalue at g, as a Function
    on a P2 vector space, normalised to max |u_r| = 1 on the free boundary."""
    problem = RadialProblem(params, om, element, model=model)
    try:
        problem.at(g)
        _, u2 = problem.eigenvector(0)
        return u2
    finally:
        problem.destroy()


def stroh_count(g_m: dict, g: float) -> int:
    """Stroh modes m >= 2 with g_m < g (each counted once on the half domain; for the ball
    each degree l once in the axisymmetric subspace)."""
    return int(sum(1 for m, gm in g_m.items() if m >= 2 and np.isfinite(gm) and gm < g))


def stroh_table(params: Params, m_max: int = 200, g_max: float = 2.7,
                model=PAPER_MODEL) -> dict:
    """Stroh g_m for m = 2..m_max below g_max (organoid.stroh.mode_thresholds), or the
    ball's g_l for l = 2..m_max (organoid.sphere_stroh.degree_thresholds)."""
    if model.geometry is BALL:
        dt = degree_thresholds(params, np.arange(2, m_max + 1), g_max=g_max,
                               tissue=model.tissue)
        return {int(m): float(x) for m, x in zip(dt.degrees, dt.g)}
    mt = mode_thresholds(params, np.arange(2, m_max + 1), g_max=g_max, tissue=model.tissue)
    return {int(m): float(x) for m, x in zip(mt.modes, mt.g)}


# ----------------------------------------------------------------------------------------
# The inertia path (spurious-mode check)
# ----------------------------------------------------------------------------------------
INERTIA_COLUMNS = ("alpha_R", "alpha_gamma", "alpha_k", "element", "resolution", "mesh_kind",
                   "g", "negative", "n_pressure", "unstable_fe", "unstable_stroh",
                   "unstable_stroh_hi", "unstable_stroh_lo_resolved", "m_resolved",
                   "boundary_cells", "surplus",
                   "spurious", "tol", "polished")


def g_path(g_from: float, g_to: float, g_step: float) -> list:
    """g_from, g_from + g_step, ... <= g_to (at most MAX_PATH_POINTS values)."""
    g_from, g_to = check_growth(g_from), check_growth(g_to)
    if not (g_step > 0 and math.isfinite(g_step)):
        raise ParameterError(f"the step in g must be > 0, got {g_step:g}")
    if g_to < g_from:
        raise ParameterError(f"the last g ({g_to:g}) must be >= the first ({g_from:g})")
    n = int(math.floor((g_to - g_from) / g_step + 1e-9))
    if n + 1 > MAX_PATH_POINTS:
        raise ParameterError(f"the path has {n + 1} values of g; at most {MAX_PATH_POINTS} "
                             f"(use a larger step)")
    return [round(g_from + k * g_step, 12) for k in range(n + 1)]


def inertia_path(params, gs, element, resolution, mesh_kind, m_max=200, on_row=None,
                 tol=SPURIOUS_TOL, model=PAPER_MODEL, petsc_options=None):
    """Rows (dicts with INERTIA_COLUMNS) along the radial path; on_row(row) after each g."""
    g_m = stroh_table(params, m_max=m_max, g_max=max(gs) + 0.05, model=model)
    problem = make_problem(params, resolution, element, mesh_kind, model=model,
                           petsc_options=petsc_options)
    rows = []
    try:
        for g in gs:
            ine = inertia_at(problem, g)
            n_stroh = stroh_count(g_m, g)
            n_hi = stroh_count(g_m, g * (1 + tol))
            m_res = problem.resolved_modes
            n_lo = stroh_count({m: x for m, x in g_m.items() if m <= m_res}, g * (1 - tol))
            surplus = ine.unstable - n_stroh
            row = {**params.as_dict(), "element": element, "resolution": resolution,
                   "mesh_kind": mesh_kind, "g": g, "negative": ine.negative,
                   "n_pressure": ine.n_pressure, "unstable_fe": ine.unstable,
                   "unstable_stroh": n_stroh, "unstable_stroh_hi": n_hi,
                   "unstable_stroh_lo_resolved": n_lo, "m_resolved": m_res,
                   "boundary_cells": problem.boundary_cells, "surplus": surplus,
                   "spurious": int(ine.unstable > n_hi), "tol": tol,
                   "polished": int(ine.polished)}
            rows.append(row)
            if on_row is not None:
                on_row(row)
    finally:
        problem.destroy()
    return rows


__all__ = ["FE_THRESHOLD_TOL", "ThresholdMismatchError", "threshold_mismatch",
           "RadialProblem", "Spectrum", "Eigenpair", "Inertia", "FEThreshold",
           "ModeThresholdFE", "SectorThreshold", "sector_thresholds", "EigenSolveError", "InertiaError", "NotBracketedError",
           "SpuriousModeError", "StabilityError", "make_problem", "spectrum_at", "inertia_at",
           "fe_threshold", "check_threshold", "stroh_threshold", "critical_wavenumber", "mode_thresholds_fe", "critical_eigenvector",
           "stroh_count", "stroh_table", "g_path", "inertia_path", "INERTIA_COLUMNS",
           "SPURIOUS_TOL", "ParameterError", "compat"]
