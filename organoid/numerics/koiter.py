"""Weakly nonlinear (Koiter / Lyapunov-Schmidt) analysis at a simple critical point of an
energy Pi(w; lam), and helpers to find that point.  Generic: any UFL energy.

Setting.  (w_c, lam_c) is an equilibrium, R(w_c, lam_c) = 0, at which the Hessian
J = Pi2 = d2Pi/dw2 has a one-dimensional kernel spanned by phi (Dirichlet entries 0).
With Pi2, Pi3, Pi4 the second to fourth variations at (w_c, lam_c) (ufl.derivative in the
directions given) and Pi2_lam = d/dlam Pi2 (organoid.numerics.forms.parameter_derivative), write

    w = w_c + xi phi + xi^2/2 psi + ...,   psi: J psi = -Pi3[phi, phi, .],  psi.phi = 0

(psi from the bordered system [[J, phi], [phi^T, 0]] [psi; mu] = [-Pi3[phi,phi,.]; 0],
regular although J is singular; if a != 0 the equation is solved in the complement of phi,
mu absorbing the phi component).  The reduced energy (the energy on the "slave" solution of
the complementary equations, a potential because the problem is variational) is

    E(xi, lam) = 1/2 c (lam - lam_c) xi^2 + a/6 xi^3 + b/24 xi^4 + ...   with

    c = Pi2_lam[phi, phi] + Pi3[phi, phi, w0']   (= d/dlam of phi^T J phi along the
                                      fundamental path w0(lam), J w0' = -R_lam, w0'.phi = 0)
    a = Pi3[phi, phi, phi]
    b = Pi4[phi, phi, phi, phi] - 3 Pi2[psi, psi]

(Check: inserting w = xi phi + xi^2 v, the quartic term is xi^4 (Pi2[v,v]/2 + Pi3[phi,phi,v]/2
+ Pi4/24), minimal for Pi2 v = -Pi3[phi,phi,.]/2, i.e. v = psi/2, with value xi^4/24 (Pi4 -
3 Pi2[psi,psi]).)  All coefficients scale with phi: a ~ |phi|^3, b ~ |phi|^4, c ~ |phi|^2,
xi ~ 1/|phi|; the normalisation used is returned in KoiterResult.normalisation.

Bifurcation equation dE/dxi = 0 besides xi = 0:
  * a != 0 (asymmetric, transcritical): lam - lam_c = -a xi / (2 c);
  * a = 0 (symmetric pitchfork): xi^2 = -6 c (lam - lam_c) / b, so
    xi = A sqrt(|lam - lam_c|), A = sqrt(6 |c| / |b|), on the side sign(lam - lam_c) =
    -sign(b c) (branch_side).  b > 0: supercritical (stable, the branch exists beyond the
    critical load when the trivial branch loses stability there); b < 0: subcritical
    (unstable, imperfection-sensitive).

Mixed (saddle-point) problems, w = (u, p) with a Lagrange multiplier p: Pi is then a
Lagrangian, the equilibria are its stationary points and J is indefinite (n_p negative
eigenvalues from p).  The Lyapunov-Schmidt reduction needs only the symmetric Jacobian and
a simple zero eigenvalue of the full J, so the expansion and the formulas above hold
verbatim for the stationary branch: phi = (phi_u, phi_p) is the null vector of the full
saddle-point Hessian (its p part is the multiplier increment), psi solves the full bordered
system, and E(xi, lam) is the Lagrangian evaluated on the constrained equilibria of the
complementary directions.  Since the constraint is satisfied on those states, E equals
the *energy restricted to the constraint manifold* there: b > 0 still means a stable
(supercritical) branch of the constrained problem, although the full J has n_p negative
eigenvalues (count instabilities as negatives minus n_p, as the inertia in stability.py).
For a constraint bilinear in (u, p) (incompressibility written as p (det F - 1) is not:
then Pi3 and Pi4 carry p-terms, taken into account automatically by ufl.derivative).

Critical point.  `locate_critical` finds lam_c as a root of a caller-supplied eigenvalue
function along a branch (e.g. the smallest eigenvalue from the stability module, or the
Rayleigh quotient of `null_vector`); with organoid.numerics.arclength the same function can be
passed as an event.  `null_vector` computes phi by bordered inverse iteration
[[J, b], [b^T, 0]] [phi; mu] = [0; 1], b <- phi/|phi| (regular even where J is exactly
singular; converges to the eigenvector of the smallest |eigenvalue| of J).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import dolfinx.fem as fem
import dolfinx.fem.petsc as fem_petsc
import ufl
from mpi4py import MPI
from petsc4py import PETSc

from ..fem import compat
from .arclength import BorderedSolver, as_vector, illinois
from .forms import directional, is_zero, parameter_derivative
from .terms import as_terms
from .petsctools import PREFIXES

_INSERT, _ADD = PETSc.InsertMode.INSERT, PETSc.InsertMode.ADD
_FORWARD, _REVERSE = PETSc.ScatterMode.FORWARD, PETSc.ScatterMode.REVERSE

SUPERCRITICAL, SUBCRITICAL, ASYMMETRIC, DEGENERATE = (
    "supercritical", "subcritical", "asymmetric", "degenerate")


class NotBracketedError(RuntimeError):
    """The eigenvalue function has no sign change on the interval."""


@dataclass(frozen=True)
class KoiterResult:
    lam_c: float
    a: float                       # Pi3[phi,phi,phi]
    b: float                       # Pi4[phi^4] - 3 Pi2[psi,psi]
    c: float                       # Pi2_lam[phi,phi]
    kind: str                      # supercritical | subcritical | asymmetric | degenerate
    amplitude_coefficient: float   # A: xi = A sqrt(|lam - lam_c|) (nan unless symmetric)
    normalisation: str
    branch_side: int = 0           # symmetric: sign(lam - lam_c) on the bifurcated branch
    pi4: float = math.nan          # Pi4[phi^4]
    pi2_psi: float = math.nan      # Pi2[psi, psi]
    pi2_phi: float = math.nan      # Pi2[phi, phi] (~0: check of the critical point)
    phi: PETSc.Vec | None = field(default=None, repr=False, compare=False)
    psi: PETSc.Vec | None = field(default=None, repr=False, compare=False)

    def lam_of_amplitude(self, xi: float) -> float:
        """lam on the bifurcated branch at amplitude xi (leading order)."""
        if self.kind == ASYMMETRIC:
            return self.lam_c - self.a * xi / (2 * self.c)
        if self.kind == DEGENERATE:
            return self.lam_c
        return self.lam_c - self.b * xi ** 2 / (6 * self.c)

    def amplitude_of_lam(self, lam: float) -> float:
        """|xi| on the bifurcated branch at lam (leading order; nan on the wrong side)."""
        if self.kind == ASYMMETRIC:
            return abs(2 * self.c * (lam - self.lam_c) / self.a)
        if self.kind == DEGENERATE or np.sign(lam - self.lam_c) != self.branch_side:
            return math.nan
        return self.amplitude_coefficient * math.sqrt(abs(lam - self.lam_c))


def _scalar(form, comm, fcp):
    return comm.allreduce(fem.assemble_scalar(fem.form(form, form_compiler_params=fcp)),
                          op=MPI.SUM)


def _global_absmax_signed(vec: PETSc.Vec, comm) -> float:
    arr = vec.getArray(readonly=True)
    loc = float(arr[np.argmax(np.abs(arr))]) if arr.size else 0.0
    vals = comm.allgather(loc)
    return max(vals, key=abs)


def normalise_mode(phi: PETSc.Vec, how, V, bcs=(), comm=None, fcp=None) -> str:
    """Scale phi in place; returns the description.  how: "l2" (Euclidean dof norm 1,
    largest-magnitude entry positive), "max" (largest-magnitude entry = +1), "given"
    (unchanged), or a linear functional ell (PETSc Vec, fem.Function or UFL linear form):
    ell(phi) = 1."""
    comm = comm or V.mesh.comm
    if isinstance(how, str):
        if how == "given":
            return "phi as given"
        m = _global_absmax_signed(phi, comm)
        if how == "l2":
            phi.scale(math.copysign(1.0, m) / phi.norm())
            return "phi: unit Euclidean norm of the dof vector, largest entry positive"
        if how == "max":
            phi.scale(1.0 / m)
            return "phi: largest-magnitude dof = +1"
        raise ValueError(f"unknown normalisation {how!r}")
    ell = as_vector(how, V, bcs, fcp)
    val = ell.dot(phi)
    ell.destroy()
    if val == 0:
        raise ValueError("ell(phi) = 0: cannot normalise phi with this functional")
    phi.scale(1.0 / val)
    return "phi: ell(phi) = 1 for the given linear functional ell"


def koiter_coefficients(energy: ufl.Form, w: fem.Function, lam: fem.Constant, lam_var, phi,
                        bcs=(), *, normalise="l2", symmetric_tol: float = 1e-8,
                        prefix: str = PREFIXES["koiter"], petsc_options: dict | None = None,
                        form_compiler_params: dict | None = None, terms=()) -> KoiterResult:
    """Koiter coefficients at the critical point held in (w, lam) with null vector phi
    (PETSc Vec of w's layout, or fem.Function; copied, Dirichlet entries zeroed, scaled by
    `normalise`, see normalise_mode).  kind: "asymmetric" if |a| > symmetric_tol *
    max(|b|, |c|, 1) (phi normalised), "degenerate" if b = 0, else super/subcritical by
    the sign of b.  psi by one MUMPS solve of the bordered system (module docstring).
    terms: the problem's extra energy terms (organoid.numerics.terms), which give no third
    and fourth derivatives: they must vanish identically near the critical state (a contact
    barrier with every distance beyond its range), else TermError."""
    V = w.function_space
    comm = V.mesh.comm
    as_terms(terms, comm).require_inactive(compat.vector(w), "Koiter's analysis")
    fcp = form_compiler_params or {}
    bcs = list(bcs)
    phi_f, psi_f = fem.Function(V), fem.Function(V)
    src = compat.vector(phi) if isinstance(phi, fem.Function) else phi
    compat.vector(phi_f).setArray(src.getArray(readonly=True)[:compat.vector(phi_f).getLocalSize()])
    fem_petsc.set_bc(compat.vector(phi_f), bcs, scale=0.0)
    compat.vector(phi_f).ghostUpdate(addv=_INSERT, mode=_FORWARD)
    norm_text = normalise_mode(compat.vector(phi_f), normalise, V, bcs, comm, fcp)
    compat.vector(phi_f).ghostUpdate(addv=_INSERT, mode=_FORWARD)

    P2 = directional(energy, w, phi_f, phi_f)
    P3 = directional(P2, w, phi_f)
    P4 = directional(P3, w, phi_f)
    pi2_phi = _scalar(P2, comm, fcp)
    P2_lam = parameter_derivative(P2, lam_var)
    c = _scalar(P2_lam, comm, fcp) if not is_zero(P2_lam) else 0.0
    a = _scalar(P3, comm, fcp)
    pi4 = _scalar(P4, comm, fcp)

    # psi: [[J, phi], [phi^T, 0]] [psi; mu] = [-Pi3[phi, phi, .]; 0]
    v, du = ufl.TestFunction(V), ufl.TrialFunction(V)
    R = ufl.derivative(energy, w, v)
    a_form = fem.form(ufl.derivative(R, w, du), form_compiler_params=fcp)
    A = fem_petsc.assemble_matrix(a_form, bcs=bcs)
    A.assemble()

    def rhs(form):
        f = fem_petsc.assemble_vector(fem.form(form, form_compiler_params=fcp))
        f.ghostUpdate(addv=_ADD, mode=_REVERSE)
        fem_petsc.set_bc(f, bcs, scale=0.0)
        f.scale(-1.0)
        return f

    f = rhs(ufl.derivative(P2, w, v))
    R_lam = parameter_derivative(R, lam_var)
    f_lam = None if is_zero(R_lam) else rhs(R_lam)
    solver = BorderedSolver(comm, prefix, petsc_options)
    try:
        psi, _ = solver.solve(A, compat.vector(phi_f), compat.vector(phi_f), 0.0, f, 0.0,
                              template=compat.vector(w), what="Koiter psi solve")
        # the fundamental path through the critical point: J w0' = -R_lam, w0'.phi = 0
        # (solvable at a symmetric bifurcation, R_lam orthogonal to phi)
        w0dot = None if f_lam is None else solver.solve(
            A, compat.vector(phi_f), compat.vector(phi_f), 0.0, f_lam, 0.0, template=compat.vector(w),
            what="Koiter fundamental-path solve")[0]
    finally:
        solver.destroy()
        A.destroy()
        f.destroy()
        if f_lam is not None:
            f_lam.destroy()
    if w0dot is not None:
        # c is the derivative of Pi2[phi, phi] ALONG the fundamental path w0(lam):
        # c = Pi2_lam[phi, phi] + Pi3[phi, phi, w0'] (the second term vanishes for a trivial
        # path, where R_lam = 0; for a prestressed path it can carry all of c, e.g. the
        # organoid's neo-Hookean energy depends on g only through the state)
        w0_f = fem.Function(V)
        w0dot.copy(compat.vector(w0_f))
        compat.vector(w0_f).ghostUpdate(addv=_INSERT, mode=_FORWARD)
        c += _scalar(directional(P2, w, w0_f), comm, fcp)
        w0dot.destroy()
    psi.copy(compat.vector(psi_f))
    compat.vector(psi_f).ghostUpdate(addv=_INSERT, mode=_FORWARD)
    pi2_psi = _scalar(directional(energy, w, psi_f, psi_f), comm, fcp)
    b = pi4 - 3.0 * pi2_psi

    scale = max(abs(b), abs(c), 1.0)
    side = 0
    if abs(a) > symmetric_tol * scale:
        kind, A_coef = ASYMMETRIC, math.nan
    elif b == 0.0 or c == 0.0:
        kind, A_coef = DEGENERATE, math.nan
    else:
        kind = SUPERCRITICAL if b > 0 else SUBCRITICAL
        A_coef = math.sqrt(6.0 * abs(c) / abs(b))
        side = -int(np.sign(b * c))
    text = (f"E(xi, lam) = 1/2 c (lam - lam_c) xi^2 + a/6 xi^3 + b/24 xi^4, "
            f"w = w_c + xi phi + xi^2/2 psi, psi.phi = 0; {norm_text}")
    return KoiterResult(lam_c=float(lam.value), a=a, b=b, c=c, kind=kind,
                        amplitude_coefficient=A_coef, normalisation=text, branch_side=side,
                        pi4=pi4, pi2_psi=pi2_psi, pi2_phi=pi2_phi,
                        phi=compat.vector(phi_f).copy(), psi=psi)


def null_vector(A: PETSc.Mat, *, guess: PETSc.Vec | None = None, bcs=(), template=None,
                iterations: int = 4, seed: int = 1, prefix: str = PREFIXES["koiter"],
                petsc_options: dict | None = None):
    """Approximate null vector of a (nearly) singular symmetric A by bordered inverse
    iteration: [[A, b], [b^T, 0]] [phi; mu] = [0; 1], b <- phi/|phi|.  Returns (phi, rq):
    phi of unit Euclidean norm (largest entry positive), in the layout of `template`
    (e.g. compat.vector(w)) if given, and its Rayleigh quotient rq = phi^T A phi (the eigenvalue
    of smallest magnitude of A once converged).  The start is `guess` or a seeded random
    vector (the same on any number of ranks); Dirichlet entries (bcs) are zeroed."""
    comm = A.getComm().tompi4py()
    b = template.copy() if template is not None else A.createVecRight()
    if guess is not None:
        b.setArray(guess.getArray(readonly=True)[:b.getLocalSize()])
    else:
        r0, r1 = b.getOwnershipRange()
        full = np.random.default_rng(seed).standard_normal(b.getSize())
        b.setArray(full[r0:r1])
    if bcs:
        fem_petsc.set_bc(b, list(bcs), scale=0.0)
    b.scale(1.0 / b.norm())
    solver = BorderedSolver(comm, prefix, petsc_options)
    try:
        for _ in range(max(1, iterations)):
            phi, _mu = solver.solve(A, b, b, 0.0, None, 1.0, template=template,
                                    what="null-vector solve")
            phi.scale(1.0 / phi.norm())
            b.destroy()
            b = phi
    finally:
        solver.destroy()
    m = _global_absmax_signed(b, comm)
    if m < 0:
        b.scale(-1.0)
    y = b.duplicate()
    A.mult(b, y)
    rq = b.dot(y)
    y.destroy()
    return b, rq


def locate_critical(eigenvalue: Callable[[float], float], lam_a: float, lam_b: float, *,
                    tol: float = 1e-10, max_it: int = 60):
    """lam_c in [lam_a, lam_b] where eigenvalue(lam) changes sign (Illinois method).
    eigenvalue(lam) must put the state on the branch at lam (e.g. a Newton solve) and return
    the relevant (smallest) eigenvalue of the Hessian there; the state is left at the last
    evaluation, i.e. at lam_c.  Returns (lam_c, eigenvalue at lam_c, evaluations).
    Raises NotBracketedError without a sign change."""
    fa, fb = eigenvalue(lam_a), eigenvalue(lam_b)
    if fa * fb > 0:
        raise NotBracketedError(f"no sign change of the eigenvalue on [{lam_a}, {lam_b}]: "
                                f"{fa:.3e}, {fb:.3e}")
    if fa == 0.0:
        return lam_a, fa, 2
    if fb == 0.0:
        return lam_b, fb, 2
    x, fx, it, ok, br = illinois(eigenvalue, lam_a, fa, lam_b, fb, tol, max_it)
    if not ok:
        raise NotBracketedError(f"critical point not located to {tol:g} in {max_it} "
                                f"evaluations (bracket {br})")
    return x, fx, it + 2


__all__ = ["KoiterResult", "koiter_coefficients", "null_vector", "locate_critical",
           "normalise_mode", "NotBracketedError", "SUPERCRITICAL", "SUBCRITICAL",
           "ASYMMETRIC", "DEGENERATE"]
