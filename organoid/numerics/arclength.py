"""Pseudo-arclength continuation (Keller) of the stationary points of an energy Pi(w; lam),
through limit points (folds) in lam, with event location, branch switching and amplitude
control.  Generic: nothing here knows which energy it handles.

Conventions.  ``lam`` is a dolfinx.fem.Constant, ``lam_var = ufl.variable(lam)`` and the
energy is written with ``lam_var``; R = dPi/dw, J = dR/dw (ufl.derivative) and the exact
R_lam = dR/dlam (organoid.numerics.forms.parameter_derivative of the UFL residual).  Dirichlet
conditions must not depend on lam; J carries 1 on the diagonal of the Dirichlet rows, R_lam
and every constraint row are 0 there, so the continuation lives on the free dofs.

Bordered system.  Every Newton correction solves the (n+1) x (n+1) system

    [ J(w, lam)   R_lam(w, lam) ] [dw  ]     [ R(w, lam)                 ]
    [ c_w^T       c_lam         ] [dlam] = - [ c_w.w + c_lam lam - target ]

assembled as ONE PETSc AIJ matrix (J's CSR, R_lam as an extra column, the dense row
(c_w, c_lam); the extra unknown is owned by the last rank) and factorised by MUMPS (LU).
It stays regular at a fold, where J is singular but [J R_lam] has full rank and the tangent
is not orthogonal to the constraint row: no corrector solves with J alone.

Kept factorisation.  A numeric factorisation costs several assemblies, and consecutive
bordered matrices of a continuation differ little, so the corrector keeps the MUMPS LU it
holds from one correction to the next and refactorises only when that stops paying.  The
SNES convergence test (atol, rtol) is untouched: a converged state passes the same test as
with Newton.

* Chord (the default, ksp_type preonly): a Newton iteration on a kept factorisation solves
  with it and assembles nothing but the residual.  The bordered matrix is assembled and
  refactorised at the current iterate when the residual ratio of the last iteration exceeds
  `chord_max_ratio` (0.5), or when that ratio could not reach the tolerance within the
  iterations left (snes_max_it).  The converged state is the chord's: it differs from
  Newton's by what the tolerance allows (the residual of the last iterate is nearer atol).
* Preconditioned Newton (ksp_type gmres or fgmres): every iteration assembles the bordered
  matrix and solves with it by the Krylov method (right preconditioned, to ksp_rtol = 1e-9
  or ksp_atol = 1e-3 snes atol) preconditioned by the kept LU: the iterates are Newton's to
  that tolerance.  Refactorised when the previous solve on it took more than
  `reuse_max_its` (10) Krylov iterations.

In both, the first iteration of a correction refactorises when the new constraint row makes
a cosine below `reuse_min_cos` (0.9) with the factorised one (a branch switch, a fixed-lam
solve), and nothing is kept after a failed correction.  The one-off bordered solves (and
the tangent where it is not the symmetric one below) use the LU of their own matrix (a
preonly KSP on the same factorisation).
Options, under the prefix: reuse_factor (bool, default true; false: a factorisation at every
Newton iteration), chord_max_ratio, reuse_max_its, reuse_min_cos, and the KSP's own.

Scaling.  The state y = (w, lam) is measured in the weighted inner product

    <y1, y2> = w1 . w2 + theta^2 lam1 lam2       (Euclidean on the dof vector, theta^2 =
                                                  `lam_weight`, default 1)

and s is the arclength in that norm (|t|^2 = t_w.t_w + theta^2 t_lam^2 = 1).  With n free
dofs of a field of size O(1) |w| ~ sqrt(n) |field|: a lam_weight of order n makes s measure
lam and the field amplitude alike.  dlam/ds is t_lam in that norm.

Pseudo-arclength step from a converged point y_k with unit tangent t_k and step h:
predictor y_pred = y_k + h t_k, constraint <y - y_pred, t_k> = 0, i.e. the row
(c_w, c_lam) = (t_k,w, theta^2 t_k,lam) and target <y_pred, t_k>.  The new tangent solves

    [ J  R_lam ; t_k,w^T  theta^2 t_k,lam ] t = [0; 1],   t <- t / |t|

at the converged point, so that <t, t_k> > 0: the direction of travel is kept through folds.

Symmetric tangent.  J is the Hessian of an energy: symmetric.  By default the tangent
comes from the MUMPS LDL^T factor of J itself, t ~ (-J^-1 R_lam, 1) oriented along t_k (the
same line as the bordered solution), and that factor's pivot counts, the inertia of J at
the converged point, are kept for the caller (jacobian_inertia): a stability analysis
whose Hessian is this J reads them instead of factorising J again.  Where the factor has a
null pivot (J singular to MUMPS' threshold: at a fold or a bifurcation point) the bordered
LU above gives the tangent.  Option tangent_ldlt (bool, default true; false: the bordered
LU always).  The factor's log |det J| is kept with its pivots (jacobian_log_determinant).

Phase condition.  An energy invariant under a continuous group (a pattern's rotation on a
disk) has a neutral direction psi at every state off the group's fixed points: its path
of equilibria is a sheet of orbits, along which a pseudo-arclength path may wander (J is
nearly singular along psi, and the bordered system with it).  `phase` = ell (psi's load,
the vector of (psi, v)) adds the unknown mu and the row ell.w = ell.w0 (w0: the start):

    [ J      R_lam   ell ] [dw  ]     [ R + mu ell              ]
    [ c_w^T  c_lam   0   ] [dlam] = - [ c_w.w + c_lam lam - target ]
    [ ell^T  0       0   ] [dmu ]     [ ell.w - ell.w0          ]

regular where psi is J's only near-null direction and (ell, psi) != 0.  For an exact
invariance every state of an orbit of equilibria is one, and the orbit crosses the plane
ell.w = ell.w0: that crossing with mu = 0 is the system's solution (unique where it is
regular), one equilibrium per orbit.  Where a
discretisation breaks the invariance (a mesh that is not rotation invariant) mu ell is
the force holding the phase against the pinning; phase_force() reports |mu ell|, which
phase_force / |R_lam| reads as a change of lam.  The tangent keeps ell.t_w = 0 and comes
from the bordered LU (J's LDL^T gives none that does).

Events.  An event function f(State) -> float is evaluated at every converged point; a sign
change between two points is located in s by the Illinois method, each trial a corrector
solve.  Optional attributes of f make that cheaper, or surer:
* f.magnitude(State) -> log |q|, for an f that gives the sign of a continuous q (a parity
  (-1)^n of the negative pivots of an LDL^T: the sign of its determinant, q = det).  The
  root located is then that of f |q| scaled by the mean of the two points' log |q|, by
  Brent's method: a function through zero, which its interpolation steps follow, instead
  of a step function, which they can only bisect.  (|det| varies by orders of magnitude
  within a step where other eigenvalues are near zero: Illinois creeps there, Brent's
  bisection safeguard does not.)
* f.count(State) -> int (or None: unknown), for an f that is the parity (-1)^count: two
  crossings in one step leave the parity unchanged and would go unseen, so a step across
  which the count changes by more than one is halved (up to options.max_splits times,
  then taken as it is).  Crossings at one point (an eigenvalue that symmetry makes
  multiple) cannot be split: each split step that stops short of them is taken, and the
  next one from nearer fails again, creeping up to them until ds_min.  So once the steps
  have shrunk by 2^options.max_creep from the first one split since the count last
  changed, the next is taken as it is.
* f.flips_at_fold = True, for an f that changes sign at every fold (the parity of J's
  negative eigenvalues: det J vanishes where dlam/ds does, and changes sign with it).  In
  a step where the fold is located, f's sign change is that fold's: it is recorded at the
  fold's state, not located again.  (A step whose fold leaves f's sign unchanged holds
  another sign change of det J as well: not located here.)

Kinks.  A step whose tangent turns by more than max_turn is halved: on a smooth path the
turn shrinks with the step, and a step that cut across to another branch is halved until
it does not.  Where the energy is C^1 but not C^2 (a penalty or barrier whose Hessian
jumps, e.g. as a contact point crosses from a segment's region into a vertex's) the path
itself has a corner: its tangent jumps, and every step across the corner turns by the
same angle however short; the steps that stop short of it are taken, and the next one
from nearer the corner is rejected again.  When `kink_attempts` turned rejections since
the last step taken at its first attempt turn within KINK_RATIO of each other while the
step shrank by 2^(kink_attempts - 1) or more, the step is taken across the corner and
recorded in result.data["kinks"] ([(s, lam, turn in degrees)]); 0: never.
A step across such a jump of J can fail however short it is: the corrector's Newton
cycles between the Jacobians on either side, at a residual that shrinks with the step (and
beyond a corner of 90 degrees or more the corrector's hyperplane, normal to the tangent
before it, meets no state of the path at all); the steps creep up to the jump until they
fall below ds_min.  Where J is regular the path is a graph over lam there, so before
failing the step is taken at fixed lam instead (`corner_steps` tries: lam_k + h t_lam for
h the first step that failed since the last step taken at its first attempt, halved after
each failure), from the last state.  It is kept if it lies within CORNER_REACH h of that
state: where J is regular the solution at fixed lam near the state is unique (the
implicit function theorem, for a J that jumps as well), so a state that near is taken to
be on the path.  Its tangent is oriented along the secant, and the step is recorded in
result.data["kinks"].

Extra energy terms that are not UFL (organoid.numerics.terms, independent of lam) add
their gradient to R and their Hessian to J; their safe step fraction (continuous collision
detection) cuts every corrector update (a line-search pre-check), and a predictor that would
pass through a state where a term is infinite is rejected like a failed corrector (the step
is halved).

Every PETSc object has a stable options prefix (organoid.numerics.petsctools.PREFIXES:
organoid_arclength_ for the bordered Newton and tangent solves, organoid_koiter_ for the
Koiter / null-vector solves); user options are given with it, e.g. petsc_options=
{"organoid_arclength_snes_max_it": 20}, pushed into the database only while the object is
configured (setFromOptions), then deleted; MUMPS is selected explicitly.  Failures raise
named exceptions with PETSc's reason name (ArclengthNewtonError, LinearSolveError); the
driver catches them, restores the last converged state, halves the step and reports
status/reason.

Under MPI all decisions use global reductions (dot products, norms, lam broadcast from the
last rank): every rank takes the same steps.  User callables (events, stop predicates)
must return the same value on every rank (use global reductions inside them).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
import dolfinx.fem as fem
import dolfinx.fem.petsc as fem_petsc
import ufl
from petsc4py import PETSc

from .branch import FAILED, LAM_BOUND, MAX_STEPS, S_MAX, STOPPED, Branch, Event, Point
from .forms import is_zero, parameter_derivative
from .petsctools import (MUMPS_LU, PREFIXES, direct_solver_options, ldlt_factor,
                         ldlt_log_determinant, ldlt_solver, options_for, pushed_options,
                         reason_name, setup_mumps)
from .newton import ConvergenceError, NewtonOptions
from .terms import as_terms
from ..fem import compat

_INSERT, _ADD = PETSc.InsertMode.INSERT, PETSc.InsertMode.ADD
_FORWARD, _REVERSE = PETSc.ScatterMode.FORWARD, PETSc.ScatterMode.REVERSE




def snes_reason_name(reason: int) -> str:
    return reason_name("snes", reason)


def ksp_reason_name(reason: int) -> str:
    return reason_name("ksp", reason)


class ArclengthNewtonError(ConvergenceError):
    """The bordered Newton corrector did not converge; `reason` is PETSc's SNES reason name
    (a subclass of organoid.numerics.newton.ConvergenceError)."""


class LinearSolveError(RuntimeError):
    """A bordered linear solve (tangent, Koiter psi, null vector) failed; `reason` is PETSc's
    KSP reason name."""

    def __init__(self, reason: str, what: str = "bordered solve"):
        super().__init__(f"{what} failed: {reason}")
        self.reason = reason


class StepRejected(RuntimeError):
    """A converged step was rejected (e.g. the tangent turned by more than max_turn, by
    `turn` degrees)."""

    def __init__(self, reason: str, turn: float | None = None):
        super().__init__(reason)
        self.reason, self.turn = reason, turn


# the turns of successive halvings within this ratio of each other: the path's corner
KINK_RATIO = 0.8


def _is_kink(turns: list, attempts: int) -> bool:
    """turns [(h, degrees)] of turned rejections: the last `attempts` all within
    KINK_RATIO of each other over steps h that shrank by 2^(attempts - 1) or more: a
    corner of the path, not its curvature (under which the turn shrinks with the step)."""
    if attempts <= 0 or len(turns) < attempts:
        return False
    last = turns[-attempts:]
    hs, ts = [h for h, _ in last], [t for _, t in last]
    return min(ts) >= KINK_RATIO * max(ts) and max(hs) >= 2 ** (attempts - 1) * min(hs)


# a step at fixed lam across a corner (Kinks) may end this many times the step tried away
CORNER_REACH = 10.0


def _prefix(p: str) -> str:
    return p if p.endswith("_") else p + "_"


def as_vector(ell, V, bcs=(), form_compiler_params=None) -> PETSc.Vec:
    """A linear functional of w as a PETSc Vec in w's layout, Dirichlet entries zeroed:
    `ell` is a PETSc Vec (copied), a fem.Function (its dof vector) or a UFL linear form in a
    TestFunction of V (assembled)."""
    if isinstance(ell, PETSc.Vec):
        out = ell.copy()
    elif isinstance(ell, fem.Function):
        out = compat.vector(ell).copy()
    else:
        f = fem.form(ell, form_compiler_params=form_compiler_params or {})
        out = fem_petsc.create_vector(f)
        with out.localForm() as loc:
            loc.set(0.0)
        fem_petsc.assemble_vector(out, f)
        out.ghostUpdate(addv=_ADD, mode=_REVERSE)
    fem_petsc.set_bc(out, list(bcs), scale=0.0)
    out.ghostUpdate(addv=_INSERT, mode=_FORWARD)
    return out


# ----------------------------------------------------------------------------------------
# The bordered matrix [[A, b], [c^T, d]] as one MPIAIJ
# ----------------------------------------------------------------------------------------
class BorderedMatrix:
    """[[A, B], [C^T, D]] for an assembled square MPIAIJ A (n x n), k columns B and rows C
    (vectors in A's row layout) and a k x k corner D: an (n+k) x (n+k) MPIAIJ whose extra
    rows/columns (global indices n..n+k-1) are owned by the last rank.  A's global
    numbering is kept (the extra indices come after every rank's range).  The sparsity is
    fixed at the first `update`; later updates refill the values (same nonzero pattern:
    MUMPS redoes only the numeric factorisation).  With k = 1, b, c are single Vecs, d and
    the extra entry of split / join scalars."""

    def __init__(self, comm, prefix: str, k: int = 1):
        self.comm = comm
        self.rank, self.size = comm.rank, comm.size
        self.last = self.size - 1
        self.prefix = prefix
        self.k = int(k)
        self.mat = None

    @property
    def owns_extra(self) -> bool:
        return self.rank == self.last

    def _borders(self, b, c, d):
        if self.k == 1:
            return [b], [c], np.array([[float(d)]])
        return list(b), list(c), np.asarray(d, dtype=float).reshape(self.k, self.k)

    def _csr(self, A, b, c, d):
        cols, rows, D = self._borders(b, c, d)
        k = self.k
        ia, ja, av = A.getValuesCSR()
        n = A.getLocalSize()[0]
        N = A.getSize()[0]
        self.n, self.N = n, N
        it = PETSc.IntType
        ia = np.asarray(ia, dtype=it)
        # columns N..N+k-1 end each row
        at = np.repeat(ia[1:], k)
        ja2 = np.insert(np.asarray(ja, dtype=it), at,
                        np.tile(np.arange(N, N + k, dtype=it), n))
        vals = np.stack([v.getArray(readonly=True)[:n] for v in cols], axis=1).ravel()
        av2 = np.insert(np.asarray(av), at, vals)
        ia2 = ia + k * np.arange(n + 1, dtype=it)
        parts = [self.comm.gather(np.asarray(v.getArray(readonly=True)[:n]).copy(),
                                  root=self.last) for v in rows]
        if self.owns_extra:
            dense = [np.concatenate(p + [D[j].astype(av2.dtype)]) for j, p in enumerate(parts)]
            ja2 = np.concatenate([ja2] + [np.arange(N + k, dtype=it)] * k)
            av2 = np.concatenate([av2] + dense)
            ia2 = np.append(ia2, ia2[-1] + (N + k) * np.arange(1, k + 1, dtype=it))
        return ia2, ja2, av2

    def _local(self) -> int:
        return self.n + (self.k if self.owns_extra else 0)

    def update(self, A: PETSc.Mat, b, c, d) -> PETSc.Mat:
        ia, ja, av = self._csr(A, b, c, d)
        nb, K = self._local(), self.N + self.k
        if self.mat is None:
            self.mat = PETSc.Mat().createAIJ(size=((nb, K), (nb, K)),
                                             csr=(ia, ja, av), comm=self.comm)
            self.mat.setOptionsPrefix(self.prefix)
            self.mat.setOption(PETSc.Mat.Option.NEW_NONZERO_ALLOCATION_ERR, True)
            self.rstart = self.mat.getOwnershipRange()[0]
            self.mat.assemble()
            return self.mat
        # petsc4py's setValuesCSR takes the CSR row index as the global row: go through a
        # local-to-global map (rows: rstart + i, columns: identity)
        if not hasattr(self, "_lg"):
            rows = PETSc.LGMap().create(np.arange(self.rstart, self.rstart + nb,
                                                  dtype=PETSc.IntType), comm=self.comm)
            cols = PETSc.LGMap().create(np.arange(K, dtype=PETSc.IntType),
                                        comm=self.comm)
            self.mat.setLGMap(rows, cols)
            self._lg = (rows, cols)
        self.mat.zeroEntries()
        self.mat.setValuesLocalCSR(ia, ja, av, addv=_INSERT)
        self.mat.assemble()
        return self.mat

    def create_vec(self) -> PETSc.Vec:
        v = PETSc.Vec().createMPI((self._local(), self.N + self.k), comm=self.comm)
        v.set(0.0)
        return v

    def split(self, x: PETSc.Vec):
        """(owned part of the n-block, extra entries broadcast to every rank: a float for
        k = 1, else a tuple)."""
        arr = x.getArray(readonly=True)
        extra = tuple(float(e) for e in arr[self.n:self.n + self.k]) \
            if self.owns_extra else None
        extra = self.comm.bcast(extra, root=self.last)
        return arr[:self.n], (extra[0] if self.k == 1 else extra)

    def join(self, x: PETSc.Vec, head, extra):
        arr = np.empty(self._local())
        arr[:self.n] = head
        if self.owns_extra:
            arr[self.n:] = [extra] if self.k == 1 else extra
        x.setArray(arr)

    def destroy(self):
        if self.mat is not None:
            self.mat.destroy()


class BorderedSolver:
    """One-shot solves of [[A, b], [c^T, d]] [x; mu] = [f; g] (MUMPS LU on the bordered AIJ),
    with its own KSP under the stable options prefix `prefix` (user options in
    petsc_options carry it).  A: assembled square MPIAIJ;
    b, c, f: Vecs in A's row layout (None: zero); x is returned in the layout of
    `template` (default: A.createVecRight())."""

    def __init__(self, comm, prefix: str = PREFIXES["arclength"],
                 petsc_options: dict | None = None):
        self.comm = comm
        self.prefix = _prefix(prefix)
        self.bordered = BorderedMatrix(comm, self.prefix)
        self.ksp = None
        self.petsc_options = options_for(self.prefix, direct_solver_options("lu"),
                                         petsc_options)

    def solve(self, A, b, c, d, f, g, template=None, what="bordered solve"):
        zero = None
        if b is None or c is None or f is None:
            zero = A.createVecRight()
            zero.set(0.0)
        mat = self.bordered.update(A, b if b is not None else zero,
                                   c if c is not None else zero, d)
        if self.ksp is None:
            ksp = PETSc.KSP().create(self.comm)
            ksp.setOperators(mat)
            ksp.setOptionsPrefix(self.prefix)
            with pushed_options(self.prefix, self.petsc_options):
                ksp.setFromOptions()
            setup_mumps(ksp.getPC(), MUMPS_LU, operators=mat)
            self.ksp = ksp
        rhs, sol = self.bordered.create_vec(), self.bordered.create_vec()
        n = self.bordered.n
        self.bordered.join(rhs, np.zeros(n) if f is None else f.getArray(readonly=True)[:n], g)
        self.ksp.setOperators(mat)
        self.ksp.solve(rhs, sol)
        reason = self.ksp.getConvergedReason()
        if reason < 0:
            raise LinearSolveError(ksp_reason_name(reason), what)
        head, mu = self.bordered.split(sol)
        out = template.copy() if template is not None else A.createVecRight()
        out.setArray(head)
        if template is not None:
            try:  # a ghosted (dolfinx) layout: refresh the ghosts
                out.ghostUpdate(addv=_INSERT, mode=_FORWARD)
            except PETSc.Error:
                pass
        for v in (rhs, sol) + ((zero,) if zero is not None else ()):
            v.destroy()
        return out, mu

    def destroy(self):
        if self.ksp is not None:
            self.ksp.destroy()
        self.bordered.destroy()


# ----------------------------------------------------------------------------------------
# The problem: forms, bordered Newton (SNES), tangent
# ----------------------------------------------------------------------------------------
# kept factorisation (module docstring): the defaults of its rules, and of the Krylov
# method that the preconditioned variant puts around it (on a fresh factorisation it
# converges in one iteration)
REUSE_MAX_ITS = 10
REUSE_MIN_COS = 0.9
CHORD_MAX_RATIO = 0.5
REUSE_KSP = {"ksp_type": "preonly", "ksp_pc_side": "right", "ksp_rtol": 1e-9,
             "ksp_max_it": 30, "ksp_gmres_restart": 30}
# the linear residual a Newton solve may leave, relative to the SNES's atol
REUSE_KSP_ATOL = 1e-3


@dataclass(frozen=True)
class BorderedNewtonOptions(NewtonOptions):
    """The equilibrium Newton's options, with fewer iterations by default (an arclength
    step that needs more is better halved)."""
    max_it: int = 12


class ArclengthProblem:
    """The equilibrium equations R(w, lam) = 0 of an energy plus one linear constraint
    c_w.w + c_lam lam = target, solved by SNES Newton on the bordered system (MUMPS).

    energy: UFL energy in w and lam_var = ufl.variable(lam); w: fem.Function (holds the
    current state); lam: the fem.Constant; bcs: Dirichlet conditions (independent of lam);
    lam_weight: theta^2 of the inner product (module docstring); prefix: the stable options
    prefix; petsc_options: user options, keys carrying the prefix (others are ignored);
    phase: a Vec ell in w's layout (None: none), the phase condition (module docstring,
    "Phase condition") ell.w = ell.w0 at the state w0 held at construction.
    """

    def __init__(self, energy: ufl.Form, w: fem.Function, lam: fem.Constant, lam_var,
                 bcs=(), *, lam_weight: float = 1.0,
                 newton: BorderedNewtonOptions = BorderedNewtonOptions(),
                 prefix: str = PREFIXES["arclength"], petsc_options: dict | None = None,
                 form_compiler_params: dict | None = None, terms=(), phase=None):
        self.w, self.lam, self.lam_var = w, lam, lam_var
        self.terms = as_terms(terms, w.function_space.mesh.comm)
        self.bcs = list(bcs)
        self.theta2 = float(lam_weight)
        self.comm = w.function_space.mesh.comm
        V = w.function_space
        fcp = form_compiler_params or {}
        self.fcp = fcp
        self.energy = energy
        R = ufl.derivative(energy, w, ufl.TestFunction(V))
        J = ufl.derivative(R, w, ufl.TrialFunction(V))
        R_lam = parameter_derivative(R, lam_var)
        self.L = fem.form(R, form_compiler_params=fcp)
        self.a = fem.form(J, form_compiler_params=fcp)
        self.L_lam = None if is_zero(R_lam) else fem.form(R_lam, form_compiler_params=fcp)
        self.A = self.terms.create_matrix(self.a)
        self.b = fem_petsc.create_vector(self.L)
        self.r_lam = fem_petsc.create_vector(self.L)
        self.c_w = compat.vector(w).copy()
        self.c_w.set(0.0)
        self.c_lam, self.target = 1.0, float(lam.value)
        self.prefix = _prefix(prefix)
        self._user_options = petsc_options
        self.ell = self.mu = None
        if phase is not None:
            self.ell = compat.vector(w).copy()
            self.ell.setArray(phase.getArray(readonly=True)[:compat.vector(w).getLocalSize()])
            fem_petsc.set_bc(self.ell, self.bcs, scale=0.0)
            if self.ell.norm() == 0.0:
                raise ValueError("the phase condition's vector vanishes off the Dirichlet "
                                 "rows: it fixes nothing")
            self.phase_target = self.ell.dot(compat.vector(w))
            self.mu = 0.0
        self.bordered = BorderedMatrix(self.comm, self.prefix, 1 if phase is None else 2)
        self._assemble_jacobian()
        self.B = self.bordered.update(self.A, *self._borders())
        self.P = self.B.duplicate(copy=True)  # the matrix MUMPS factorises
        self.x = self.bordered.create_vec()
        self.F = self.bordered.create_vec()
        self.rhs = self.bordered.create_vec()
        self.sol = self.bordered.create_vec()
        snes = PETSc.SNES().create(self.comm)
        snes.setFunction(self._F, self.F)
        snes.setJacobian(self._J, self.B, self.P)
        snes.setTolerances(atol=newton.atol, rtol=newton.rtol, stol=newton.stol,
                           max_it=newton.max_it)
        defaults = {"snes_type": "newtonls", "snes_linesearch_type": newton.linesearch,
                    **direct_solver_options("lu"), **REUSE_KSP,
                    "ksp_atol": REUSE_KSP_ATOL * newton.atol}
        snes.setOptionsPrefix(self.prefix)
        with pushed_options(self.prefix, options_for(self.prefix, defaults, petsc_options)):
            snes.setFromOptions()
            ksp = snes.getKSP()
            ksp.setFromOptions()
            db = PETSc.Options(self.prefix)
            self.reuse = db.getBool("reuse_factor", True)
            # preonly on a kept factorisation: the chord method
            self.chord = self.reuse and ksp.getType() == PETSc.KSP.Type.PREONLY
            self.chord_max_ratio = db.getReal("chord_max_ratio", CHORD_MAX_RATIO)
            self.reuse_max_its = db.getInt("reuse_max_its", REUSE_MAX_ITS)
            self.reuse_min_cos = db.getReal("reuse_min_cos", REUSE_MIN_COS)
            self.tangent_ldlt = db.getBool("tangent_ldlt", True)
        ksp.setOperators(self.B, self.P)
        setup_mumps(ksp.getPC(), MUMPS_LU)
        if self.terms:
            snes.setLineSearchPreCheck(self.terms.line_search_precheck())
        self.snes, self.ksp = snes, ksp
        # the tangent and other one-off solves: the LU of B itself, on the corrector's PC
        self.direct = PETSc.KSP().create(self.comm)
        self.direct.setType(PETSc.KSP.Type.PREONLY)
        self.direct.setPC(ksp.getPC())
        # the constraint row (c_w, c_lam) of the matrix whose factorisation the KSP holds
        # (None: no factorisation the corrector may reuse)
        self._factored_row = None
        self._prev_norm = self._norm0 = math.nan
        self.factorisations = 0  # bordered matrices handed to MUMPS to factorise
        self._ldlt = None        # the LDL^T KSP of J (symmetric tangent)
        self._pivots = None      # (neg, zero, pos) of its last factor, until the state moves
        self._log_det = math.nan  # and its log |det J|

    # -- state ------------------------------------------------------------------------
    @property
    def lam_value(self) -> float:
        return float(self.lam.value)

    def _borders(self):
        """(columns, rows, corner) of the bordered matrix (BorderedMatrix.update): R_lam and
        the constraint row, and with a phase condition ell as a column and a row."""
        if self.ell is None:
            return self.r_lam, self.c_w, self.c_lam
        return [self.r_lam, self.ell], [self.c_w, self.ell], [[self.c_lam, 0.0], [0.0, 0.0]]

    def _extras(self, lam: float, phase: float):
        """The extra entries of a bordered vector: lam's (and the multiplier's)."""
        return lam if self.ell is None else (lam, phase)

    def phase_force(self) -> float:
        """|mu ell| = |ell.R| / |ell| at the current state: the force that holds its phase
        (0 without a phase condition; module docstring, "Phase condition")."""
        if self.ell is None:
            return 0.0
        self._assemble_residual()
        return abs(self.ell.dot(self.b)) / self.ell.norm()

    def load_scale(self) -> float:
        """|R_lam| at the current state: the force of a unit change of lam, against which
        phase_force reads as a change of lam."""
        self._assemble_r_lam()
        return self.r_lam.norm()

    def set_state(self, w_vec: PETSc.Vec | None, lam: float):
        self._pivots = None
        if w_vec is not None:
            compat.vector(self.w).setArray(w_vec.getArray(readonly=True)[:self.bordered.n])
            compat.vector(self.w).ghostUpdate(addv=_INSERT, mode=_FORWARD)
        self.lam.value = float(lam)

    def save(self):
        """(copy of w's vector, lam): restore with set_state(*saved)."""
        return compat.vector(self.w).copy(), self.lam_value

    def _from_x(self, x):
        self._pivots = None
        head, extra = self.bordered.split(x)
        compat.vector(self.w).setArray(head)
        compat.vector(self.w).ghostUpdate(addv=_INSERT, mode=_FORWARD)
        if self.ell is None:
            self.lam.value = extra
        else:
            self.lam.value, self.mu = extra

    def inner(self, a_w, a_lam, b_w, b_lam) -> float:
        """Weighted inner product <(a_w, a_lam), (b_w, b_lam)> (global)."""
        return a_w.dot(b_w) + self.theta2 * a_lam * b_lam

    # -- assembly ---------------------------------------------------------------------
    def _assemble_residual(self):
        b = self.b
        with b.localForm() as loc:
            loc.set(0.0)
        fem_petsc.assemble_vector(b, self.L)
        fem_petsc.apply_lifting(b, [self.a], bcs=[self.bcs], x0=[compat.vector(self.w)], scale=-1.0)
        b.ghostUpdate(addv=_ADD, mode=_REVERSE)
        self.terms.add_gradient(compat.vector(self.w), b)
        fem_petsc.set_bc(b, self.bcs, compat.vector(self.w), -1.0)

    def _assemble_jacobian(self):
        self.A.zeroEntries()
        fem_petsc.assemble_matrix(self.A, self.a, bcs=self.bcs)
        self.A.assemble()
        self.terms.add_hessian(compat.vector(self.w), self.A, self.bcs)
        self._assemble_r_lam()

    def _assemble_r_lam(self):
        r = self.r_lam
        with r.localForm() as loc:
            loc.set(0.0)
        if self.L_lam is not None:
            fem_petsc.assemble_vector(r, self.L_lam)
            r.ghostUpdate(addv=_ADD, mode=_REVERSE)
            fem_petsc.set_bc(r, self.bcs, scale=0.0)

    def residual_norm(self) -> float:
        """|R(w, lam)| at the current state (Dirichlet rows: w - g)."""
        self._assemble_residual()
        return self.b.norm()

    def _F(self, snes, x, F):
        self._from_x(x)
        self._assemble_residual()
        g = self.c_w.dot(compat.vector(self.w)) + self.c_lam * self.lam_value - self.target
        if self.ell is not None:
            self.b.axpy(self.mu, self.ell)
        self.bordered.join(F, self.b.getArray(readonly=True)[:self.bordered.n],
                           self._extras(g, None if self.ell is None else
                                        self.ell.dot(compat.vector(self.w)) - self.phase_target))

    def _J(self, snes, x, A, P):
        it, fnorm = snes.getIterationNumber(), snes.getFunctionNorm()
        prev, self._prev_norm = self._prev_norm, fnorm
        if it == 0:
            self._norm0 = fnorm
        if self.chord:
            if self._keep_chord(snes, it, fnorm, prev):
                return  # B and P untouched: the PC keeps its factorisation
        self._from_x(x)
        self._assemble_bordered()
        if self.chord or not self._keep_factor(it):
            self._refactor()

    def _keep_chord(self, snes, it, fnorm, prev) -> bool:
        if self._factored_row is None:
            return False
        if it == 0:
            return self._row_close()
        ratio = fnorm / prev if prev > 0 else math.inf
        if not ratio <= self.chord_max_ratio:
            return False
        # the iterations this contraction needs to reach the tolerance must fit the budget
        rtol, atol, _, max_it = snes.getTolerances()
        tol = max(atol, rtol * self._norm0)
        if fnorm <= tol or ratio == 0.0:
            return True
        return it + math.log(tol / fnorm) / math.log(ratio) <= max_it - 1

    def _assemble_bordered(self):
        self._assemble_jacobian()
        self.bordered.update(self.A, *self._borders())

    def _refactor(self):
        """P <- B: the next solve factorises the bordered matrix at the current state."""
        self.B.copy(self.P, structure=PETSc.Mat.Structure.SAME_NONZERO_PATTERN)
        if self._factored_row is None:
            self._factored_row = (self.c_w.copy(), self.c_lam)
        else:
            self.c_w.copy(self._factored_row[0])
            self._factored_row = (self._factored_row[0], self.c_lam)
        self.factorisations += 1

    def _keep_factor(self, it: int) -> bool:
        """Whether the solve at Newton iteration `it` keeps the factorisation the KSP holds
        as its preconditioner (module docstring, "Kept factorisation")."""
        if not self.reuse or self._factored_row is None:
            return False
        if it > 0:
            # the last solve on it converged slowly
            return self.ksp.getIterationNumber() <= self.reuse_max_its
        return self._row_close()

    def _row_close(self) -> bool:
        f_w, f_lam = self._factored_row
        dot = self.c_w.dot(f_w) + self.c_lam * f_lam
        nrm = math.sqrt((self.c_w.dot(self.c_w) + self.c_lam ** 2)
                        * (f_w.dot(f_w) + f_lam ** 2))
        return nrm > 0 and dot >= self.reuse_min_cos * nrm

    def set_constraint(self, c_w: PETSc.Vec | None, c_lam: float, target: float):
        if c_w is None:
            self.c_w.set(0.0)
        else:
            self.c_w.setArray(c_w.getArray(readonly=True)[:self.bordered.n])
            fem_petsc.set_bc(self.c_w, self.bcs, scale=0.0)
        self.c_lam, self.target = float(c_lam), float(target)

    # -- solves -----------------------------------------------------------------------
    def correct(self, c_w: PETSc.Vec | None, c_lam: float, target: float) -> int:
        """Newton from the current state on R = 0, c_w.w + c_lam lam = target.  Returns the
        iteration count; on failure restores the initial state and raises
        ArclengthNewtonError(reason, iterations, residual)."""
        self.set_constraint(c_w, c_lam, target)
        saved, mu = self.save(), self.mu
        self.bordered.join(self.x, compat.vector(self.w).getArray(readonly=True)[:self.bordered.n],
                           self._extras(self.lam_value, mu))
        self.snes.solve(None, self.x)
        reason = self.snes.getConvergedReason()
        its = self.snes.getIterationNumber()
        if reason <= 0:
            res = self.snes.getFunctionNorm()
            self.set_state(*saved)
            self.mu = mu
            # the factorisation may be of a diverged iterate: not for the next attempt
            self._forget_factorisation()
            raise ArclengthNewtonError(snes_reason_name(reason), its, res)
        self._from_x(self.x)
        saved[0].destroy()
        return its

    def _forget_factorisation(self):
        if self._factored_row is not None:
            self._factored_row[0].destroy()
        self._factored_row = None

    def solve_lam_fixed(self, lam: float | None = None) -> int:
        """Newton at fixed lam (J must be regular), through the bordered system."""
        lam = self.lam_value if lam is None else float(lam)
        self.lam.value = lam
        return self.correct(None, 1.0, lam)

    def bordered_solve(self, rhs_head: PETSc.Vec | None, rhs_extra: float,
                       c_w: PETSc.Vec | None, c_lam: float, what: str = "bordered solve"):
        """Solve [J R_lam; c_w^T c_lam] [x; mu] = [rhs_head; rhs_extra] at the current state
        (MUMPS; with a phase condition its row and column as well, x.ell = 0).  Returns (x
        as a Vec in w's layout, mu)."""
        self.set_constraint(c_w, c_lam, self.target)
        self._assemble_bordered()
        self._refactor()
        head = (np.zeros(self.bordered.n) if rhs_head is None
                else rhs_head.getArray(readonly=True)[:self.bordered.n])
        self.bordered.join(self.rhs, head, self._extras(rhs_extra, 0.0))
        self.direct.setOperators(self.B, self.P)
        self.direct.solve(self.rhs, self.sol)
        reason = self.direct.getConvergedReason()
        if reason < 0:
            self._forget_factorisation()
            raise LinearSolveError(ksp_reason_name(reason), what)
        h, mu = self.bordered.split(self.sol)
        mu = mu if self.ell is None else mu[0]
        out = compat.vector(self.w).copy()
        out.setArray(h)
        out.ghostUpdate(addv=_INSERT, mode=_FORWARD)
        return out, mu

    def tangent(self, t_prev_w: PETSc.Vec | None, t_prev_lam: float):
        """Unit tangent (t_w, t_lam) at the current (converged) state, oriented so that
        <t, t_prev> > 0: from J's LDL^T (module docstring, "Symmetric tangent"), else by
        solving [J R_lam; t_prev_w^T theta^2 t_prev_lam] t = [0; 1]."""
        # J's own factor gives no tangent that keeps a phase condition
        out = self._tangent_ldlt(t_prev_w, t_prev_lam) \
            if self.tangent_ldlt and self.ell is None else None
        if out is None:
            pivots = self._pivots
            out = self.bordered_solve(None, 1.0, t_prev_w, self.theta2 * t_prev_lam,
                                      what="tangent solve")
            self._pivots = pivots  # the state has not moved
        t_w, t_lam = out
        nrm = math.sqrt(self.inner(t_w, t_lam, t_w, t_lam))
        t_w.scale(1.0 / nrm)
        return t_w, t_lam / nrm

    def _tangent_ldlt(self, t_prev_w, t_prev_lam):
        """(-J^-1 R_lam, 1) oriented along t_prev (not normalised), from the LDL^T of J at
        the current state, whose pivot counts it keeps; None where that factor has a null
        pivot or fails (the caller takes the bordered solve)."""
        self._assemble_jacobian()
        if self._ldlt is None:
            self._ldlt = ldlt_solver(self.comm, self.prefix + "tangent_", self._user_options)
        ksp = self._ldlt
        self.A.setOption(PETSc.Mat.Option.SYMMETRIC, True)
        try:
            self._pivots = ldlt_factor(ksp, self.A)
        except PETSc.Error:
            self._pivots = None
            return None
        self._log_det = ldlt_log_determinant(ksp)
        if self._pivots[1] > 0:
            return None
        z = self.A.createVecRight()
        ksp.solve(self.r_lam, z)
        if ksp.getConvergedReason() < 0:
            z.destroy()
            return None
        t_w = compat.vector(self.w).copy()
        t_w.setArray(z.getArray(readonly=True)[:self.bordered.n])
        t_w.scale(-1.0)
        t_w.ghostUpdate(addv=_INSERT, mode=_FORWARD)
        z.destroy()
        t_lam = 1.0
        dot = self.theta2 * t_prev_lam * t_lam + (0.0 if t_prev_w is None
                                                  else t_prev_w.dot(t_w))
        if dot < 0:
            t_w.scale(-1.0)
            t_lam = -1.0
        return t_w, t_lam

    def jacobian_inertia(self):
        """(negative, zero, positive) pivots of the LDL^T of J at the current state, from
        its last tangent; None if that tangent did not factorise J or the state has moved
        since (module docstring, "Symmetric tangent")."""
        return self._pivots

    def jacobian_log_determinant(self) -> float:
        """log |det J| of the factor jacobian_inertia counts the pivots of (NaN if none)."""
        return math.nan if self._pivots is None else self._log_det

    def check_move(self, w_from: PETSc.Vec, step: PETSc.Vec, scale: float = 1.0):
        """Raise ArclengthNewtonError (reason TERM_UNSAFE_PREDICTOR) if the straight move
        w_from -> w_from + scale*step passes through a state where an extra term is
        infinite (its continuous collision detection allows less than the whole move)."""
        if not self.terms:
            return
        d = step.copy()
        d.scale(scale)
        t = self.terms.max_step(w_from, d)
        d.destroy()
        if t < 1.0:
            raise ArclengthNewtonError("TERM_UNSAFE_PREDICTOR", 0, math.nan)

    def step_from(self, w_k: PETSc.Vec, lam_k: float, t_w: PETSc.Vec, t_lam: float,
                  h: float) -> int:
        """Pseudo-arclength step h from (w_k, lam_k) along the unit tangent t: predictor
        y_k + h t, corrector on <y - y_pred, t> = 0.  Restores (w_k, lam_k) on failure."""
        self.check_move(w_k, t_w, h)
        w_pred = w_k.copy()
        w_pred.axpy(h, t_w)
        lam_pred = lam_k + h * t_lam
        self.set_state(w_pred, lam_pred)
        target = t_w.dot(w_pred) + self.theta2 * t_lam * lam_pred
        w_pred.destroy()
        try:
            return self.correct(t_w, self.theta2 * t_lam, target)
        except ArclengthNewtonError:
            self.set_state(w_k, lam_k)
            raise

    def destroy(self):
        self._forget_factorisation()
        if self._ldlt is not None:
            self._ldlt.destroy()
        self.direct.destroy()
        self.snes.destroy()
        self.bordered.destroy()
        for v in (self.A, self.P, self.b, self.r_lam, self.c_w, self.x, self.F, self.rhs,
                  self.sol) + (() if self.ell is None else (self.ell,)):
            v.destroy()


# ----------------------------------------------------------------------------------------
# The driver
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ArclengthOptions:
    ds: float = 0.1                  # initial step in s
    ds_min: float = 1e-6             # failure when the step falls below
    ds_max: float = 1.0
    grow: float = 1.5                # after <= fast_iterations Newton its at first attempt
    shrink: float = 0.5              # after a failure
    fast_iterations: int = 4
    max_steps: int = 200
    lam_min: float = -math.inf       # stop (status lam_bound) once lam leaves [min, max]
    lam_max: float = math.inf
    s_max: float = math.inf
    max_turn: float | None = math.radians(60)  # reject a step whose tangent turns more
    kink_attempts: int = 6           # turned rejections with one turn: a corner (Kinks)
    corner_steps: int = 4            # steps at fixed lam where no corrector crosses (Kinks)
    detect_folds: bool = True        # built-in event "fold": sign change of dlam/ds
    event_tol: float = 1e-9          # location tolerance in s
    event_max_it: int = 40
    # a step across which an event function's count changes by more than one is halved,
    # up to this many times, so that the sign changes are located one at a time
    max_splits: int = 4
    # ... and no step is split that is 2^max_creep times shorter than the first one split
    # since the count last changed (the steps creep up to crossings at one point)
    max_creep: int = 12

    def __post_init__(self):
        if not 0 < self.ds_min <= self.ds <= self.ds_max:
            raise ValueError("need 0 < ds_min <= ds <= ds_max")
        if not 0 < self.shrink < 1 or self.grow < 1:
            raise ValueError("need 0 < shrink < 1 <= grow")
        if self.max_splits < 0 or self.max_creep < 0:
            raise ValueError("need max_splits >= 0 and max_creep >= 0")


@dataclass
class State:
    """What monitors, event functions and stop predicates see; problem.w holds the state."""
    problem: ArclengthProblem
    s: float
    lam: float
    t_w: PETSc.Vec
    t_lam: float
    iterations: int = 0
    index: int = 0

    @property
    def w(self):
        return self.problem.w

    @property
    def dlam_ds(self) -> float:
        return self.t_lam


def fold_event(state: State) -> float:
    """dlam/ds: changes sign at a limit point in lam."""
    return state.t_lam


def _as_items(events):
    if events is None:
        return []
    if isinstance(events, dict):
        return list(events.items())
    return [e if isinstance(e, tuple) else (getattr(e, "__name__", "event"), e)
            for e in events]


def illinois(f, a, fa, b, fb, xtol, max_it):
    """Root of f in [a, b] with fa fb < 0 by the Illinois (modified regula falsi) method.
    Returns (x, f(x), iterations, converged, bracket)."""
    side = 0
    x, fx = (a, fa) if abs(fa) < abs(fb) else (b, fb)
    for it in range(1, max_it + 1):
        x = (a * fb - b * fa) / (fb - fa)
        if not min(a, b) < x < max(a, b):
            x = 0.5 * (a + b)
        fx = f(x)
        if fx == 0.0:
            return x, fx, it, True, (x, x)
        if fx * fb < 0:
            a, fa = b, fb
            side = 0
        else:
            fa *= 0.5 if side == 1 else 1.0
            side = 1
        b, fb = x, fx
        if abs(b - a) < xtol:
            return x, fx, it, True, (min(a, b), max(a, b))
    return x, fx, max_it, False, (min(a, b), max(a, b))


def _scaled(value: float, log_abs: float, ref: float) -> float:
    """sign(value) exp(log_abs - ref), kept within the floating-point range."""
    return math.copysign(math.exp(max(-700.0, min(700.0, log_abs - ref))), value)


def brent(f, a, fa, b, fb, xtol, max_it):
    """Root of f in [a, b] with fa fb < 0 by Brent's method (scipy's brentq: inverse
    quadratic interpolation safeguarded by bisection), fa and fb not evaluated again.
    Returns (x, f(x), iterations, converged, bracket) as illinois does."""
    from scipy.optimize import brentq
    seen = {a: fa, b: fb}
    lo, hi = sorted((a, b))
    bracket = [lo, hi, fa if lo == a else fb]
    last = [None, None]

    def fun(x):
        if x in seen:
            return seen[x]
        fx = f(x)
        last[:] = [x, fx]
        if (fx > 0) == (bracket[2] > 0):
            bracket[0], bracket[2] = x, fx
        else:
            bracket[1] = x
        return fx

    # brentq ends on its last evaluation (the state the problem holds), within xtol / 2 of
    # the other end of its bracket
    _, res = brentq(fun, a, b, xtol=0.5 * xtol, rtol=4 * np.finfo(float).eps,
                    maxiter=max_it, full_output=True, disp=False)
    if last[0] is None:   # no trial: a root at an end
        x = a if fa == 0 else b
        return x, 0.0, 0, True, (x, x)
    return (last[0], last[1], res.function_calls - 2, bool(res.converged),
            (bracket[0], bracket[1]))


def pseudo_arclength(problem: ArclengthProblem, options: ArclengthOptions = ArclengthOptions(),
                 *, direction: int = +1, tangent=None, polish: bool = True, events=None,
                 monitors=(), stop: Callable | None = None, on_event: Callable | None = None,
                 log: Callable | None = None) -> Branch:
    """Pseudo-arclength continuation from the state in problem.w / problem.lam.

    polish: first Newton at fixed lam (J must be regular there); otherwise the state must
    already be converged.  The first tangent is oriented along `tangent` = (t_w, t_lam)
    if given, else along increasing (direction=+1) or decreasing (-1) lam.
    events: {name: f} or [(name, f)] with f(State) -> float, evaluated at every converged
    point; a sign change between two consecutive points is located in s (Illinois on the
    step length from the earlier point, each trial a corrector solve) to options.event_tol
    and recorded as an Event; the run then continues from the later point (module
    docstring, "Events": f.magnitude, f.count, f.flips_at_fold).  With
    options.detect_folds the event "fold" (f = dlam/ds) is built in.
    monitors: callables monitor(State) after every converged point (the start included);
    on_event(Event, State) with the problem at the event state; stop(State) -> True ends
    the run (status "stopped").  Other stops: lam outside [lam_min, lam_max] ("lam_bound",
    the point outside is kept), max_steps, s_max; step below ds_min ("failed", with the
    PETSc reason; the last converged state is restored in problem.w).
    Never raises on non-convergence of a step (the polish at the start may raise).
    """
    opt = options
    result = Branch(method="arclength")
    evs = _as_items(events)
    if opt.detect_folds and not any(name == "fold" for name, _ in evs):
        evs.insert(0, ("fold", fold_event))
    its0 = problem.solve_lam_fixed() if polish else 0
    if tangent is None:
        t_w, t_lam = problem.tangent(None, float(np.sign(direction) or 1) / problem.theta2)
    else:
        t_w, t_lam = problem.tangent(tangent[0], float(tangent[1]))
    s = 0.0
    state = State(problem, s, problem.lam_value, t_w, t_lam, its0, 0)
    result.points.append(Point(0, state.lam, its0, s, t_lam))
    f_prev = [f(state) for _, f in evs]
    m_prev = [_magnitude(f, state) for _, f in evs]
    counted = [(i, f.count) for i, (_, f) in enumerate(evs)
               if getattr(f, "count", None) is not None]
    n_prev = {i: c(state) for i, c in counted}
    for m in monitors:
        m(state)
    if stop is not None and stop(state):
        result.status = STOPPED
        return result
    ds = opt.ds
    turns = []     # [(h, degrees)] of the turned rejections since a first-attempt step
    failed_h = None  # the first step that failed since a first-attempt step
    creep_h = None  # the first split step since the count last changed (Events)
    while True:
        k = len(result.points) - 1
        if k >= opt.max_steps:
            result.status = MAX_STEPS
            break
        w_k, lam_k = problem.save()
        h = ds
        attempts = splits = 0
        kink = False
        while True:
            attempts += 1
            n_new = None   # the counts at the new point, where the split test read them
            try:
                its = problem.step_from(w_k, lam_k, t_w, t_lam, h)
                t_new_w, t_new_lam = problem.tangent(t_w, t_lam)
                cos = problem.inner(t_w, t_lam, t_new_w, t_new_lam)
                turn = math.degrees(math.acos(max(-1.0, min(1.0, cos))))
                turned = opt.max_turn is not None and cos < math.cos(opt.max_turn)
                if turned and not kink:
                    t_new_w.destroy()
                    raise StepRejected(f"TANGENT_TURNED_{turn:.0f}_DEG", turn)
                if counted and splits < opt.max_splits and (
                        creep_h is None or h > creep_h * 2.0 ** -opt.max_creep):
                    trial = State(problem, s + h, problem.lam_value, t_new_w, t_new_lam, its,
                                  k + 1)
                    n_new = {i: c(trial) for i, c in counted}
                    jump = max(_count_change(n_new[i], n_prev[i]) for i, _ in counted)
                    if jump > 1:
                        t_new_w.destroy()
                        splits += 1
                        creep_h = h if creep_h is None else creep_h
                        raise StepRejected(f"COUNT_CHANGED_BY_{jump}")
                if kink and turned:
                    result.data.setdefault("kinks", []).append((s, lam_k, turn))
                    if log:
                        log(f"a corner of the path at lam = {lam_k:.8g}: the tangent turns "
                            f"by {turn:.0f} degrees however short the step; taken")
                break
            except (ArclengthNewtonError, LinearSolveError, StepRejected) as e:
                problem.set_state(w_k, lam_k)
                result.reason = e.reason
                turn = getattr(e, "turn", None)
                turns = turns + [(h, turn)] if turn is not None else []
                failed_h = h if failed_h is None else failed_h
                if _is_kink(turns, opt.kink_attempts):
                    kink = True    # the same step again, across the corner
                    continue
                if log:
                    log(f"arclength step h = {h:.3g} from lam = {lam_k:.8g} failed "
                        f"({e.reason}); halving")
                h *= opt.shrink
                if h < opt.ds_min and isinstance(e, ArclengthNewtonError):
                    across = _across_corner(problem, opt, w_k, lam_k, t_w, t_lam, failed_h,
                                            log)
                    if across is not None:
                        its, h, t_new_w, t_new_lam, turn = across
                        result.data.setdefault("kinks", []).append((s, lam_k, turn))
                        kink = True
                        break
                if h < opt.ds_min:
                    result.status = FAILED
                    result.message = (f"step below ds_min = {opt.ds_min:g} after {e.reason} "
                                      f"at s = {s:.8g}, lam = {lam_k:.8g}")
                    w_k.destroy()
                    return result
        if attempts == 1 or kink:
            turns, failed_h = [], None
        s_new = s + h
        state = State(problem, s_new, problem.lam_value, t_new_w, t_new_lam, its, k + 1)
        f_new = [f(state) for _, f in evs]
        m_new = [_magnitude(f, state) for _, f in evs]
        # event location (each sign change separately, from the earlier point)
        crossings = [i for i in range(len(evs)) if f_prev[i] * f_new[i] < 0]
        if crossings:
            w_next, lam_next = problem.save()
            fold = None
            for i in crossings:
                if fold is not None and getattr(evs[i][1], "flips_at_fold", False):
                    ev = _at_fold(problem, fold, evs[i][0], f_prev[i], f_new[i])
                else:
                    ev = _locate(problem, opt, evs[i], w_k, lam_k, t_w, t_lam, s, h,
                                 f_prev[i], f_new[i], k + 1, chord=(w_next, lam_next),
                                 magnitudes=(m_prev[i], m_new[i]))
                if ev.type == "fold" and ev.located and ev.w is not None:
                    fold = ev
                result.events.append(ev)
                if log:
                    log(f"event {ev.type} at s = {ev.s:.10g}, lam = {ev.lam:.10g}"
                        f"{'' if ev.located else ' (not located to tolerance)'}")
                if on_event is not None:
                    on_event(ev, State(problem, ev.s, problem.lam_value, ev.t_w,
                                       ev.dlam_ds, ev.iterations, k + 1))
            problem.set_state(w_next, lam_next)
            w_next.destroy()
        result.points.append(Point(k + 1, state.lam, its, s_new, t_new_lam, h, attempts))
        for m in monitors:
            m(state)
        t_w.destroy()
        w_k.destroy()
        t_w, t_lam, s, f_prev, m_prev = t_new_w, t_new_lam, s_new, f_new, m_new
        n_new = n_new if n_new is not None else {i: c(state) for i, c in counted}
        if any(n_new[i] != n_prev[i] for i, _ in counted):
            creep_h = None   # across a crossing
        n_prev = n_new
        if not opt.lam_min <= state.lam <= opt.lam_max:
            result.status = LAM_BOUND
            break
        if s >= opt.s_max:
            result.status = S_MAX
            break
        if stop is not None and stop(state):
            result.status = STOPPED
            break
        if its <= opt.fast_iterations and attempts == 1:
            ds = min(opt.ds_max, h * opt.grow)
        else:
            ds = h
    result.reason = None if result.status != FAILED else result.reason
    return result


def _across_corner(problem, opt, w_k, lam_k, t_w, t_lam, h0, log):
    """The step at fixed lam across a jump of J that no corrector crosses (module
    docstring, "Kinks"), from (w_k, lam_k) with the tangent t before it: Newton at
    lam_k + h t_lam from w_k, for h = h0, h0/2, ... (opt.corner_steps tries).  Returns
    (iterations, secant length, t_w, t_lam, turn in degrees from t) of the first kept one,
    or None with the problem at (w_k, lam_k)."""
    h = h0
    for _ in range(opt.corner_steps):
        problem.set_state(w_k, lam_k)
        try:
            its = problem.solve_lam_fixed(lam_k + h * t_lam)
        except (ArclengthNewtonError, LinearSolveError) as e:
            if log:
                log(f"step at fixed lam = {lam_k + h * t_lam:.8g} failed ({e.reason})")
            h *= opt.shrink
            continue
        d_w, d_lam = problem.save()
        d_w.axpy(-1.0, w_k)
        d_lam -= lam_k
        reach = math.sqrt(problem.inner(d_w, d_lam, d_w, d_lam))
        if 0 < reach <= CORNER_REACH * h:
            d_w.scale(1.0 / reach)
            t_new_w, t_new_lam = problem.tangent(d_w, d_lam / reach)
            d_w.destroy()
            cos = problem.inner(t_w, t_lam, t_new_w, t_new_lam)
            turn = math.degrees(math.acos(max(-1.0, min(1.0, cos))))
            if log:
                log(f"a jump of J at lam = {lam_k:.8g} that no corrector crosses: "
                    f"stepped across at fixed lam = {problem.lam_value:.8g}, the tangent "
                    f"turned by {turn:.0f} degrees")
            return its, reach, t_new_w, t_new_lam, turn
        if log:
            log(f"step at fixed lam = {problem.lam_value:.8g} ends {reach / h:.3g} steps "
                f"away: not kept")
        d_w.destroy()
        h *= opt.shrink
    problem.set_state(w_k, lam_k)
    return None


def _count_change(new, old) -> int:
    """|new - old| of an event function's count, 0 where either is unknown (None)."""
    return 0 if new is None or old is None else abs(int(new) - int(old))


def _magnitude(f, state) -> float:
    """log |q| of the continuous q whose sign the event function f gives (module docstring,
    "Events"), NaN if f has none."""
    m = getattr(f, "magnitude", None)
    return math.nan if m is None else float(m(state))


def _at_fold(problem, fold: Event, name: str, fa: float, fb: float) -> Event:
    """The sign change of an event function that flips at every fold (module docstring,
    "Events"), in the step where `fold` was located: that fold's, recorded at its state
    (put back into the problem for the caller's on_event)."""
    problem.set_state(fold.w, fold.lam)
    return Event(name, fold.s, fold.lam, 0.0, fold.index, int(np.sign(fb - fa)), True, 0,
                 fold.s_bracket, fold.dlam_ds, fold.w.copy(),
                 None if fold.t_w is None else fold.t_w.copy())


def _locate(problem, opt, named, w_k, lam_k, t_w, t_lam, s_k, h, fa, fb, index,
            chord=None, magnitudes=(math.nan, math.nan)) -> Event:
    """Locate the sign change of the event function between the points k and k+1.

    With `magnitudes` (log |q| at the two points, both finite) the root is that of the
    continuous q = f |q|, scaled by their mean, instead of the function's sign alone
    (module docstring, "Events").

    With `chord` = (w_{k+1}, lam_{k+1}) the trial states are on the hyperplanes orthogonal to
    the chord y_{k+1} - y_k, through y_k + x/h (y_{k+1} - y_k): parallel hyperplanes that
    sweep the arc between the two points, each started from its point on the chord.  (The
    tangent hyperplanes of step_from, started from y_k + x t_k, cross a strongly curved arc
    far from the predictor, and near a bifurcation the corrector can then converge to the
    other branch.)"""
    name, f = named
    cache = {}
    if chord is not None:
        d_w = chord[0].copy()
        d_w.axpy(-1.0, w_k)
        d_lam = chord[1] - lam_k
        nrm = math.sqrt(problem.inner(d_w, d_lam, d_w, d_lam))
        d_w.scale(1.0 / nrm)
        d_lam /= nrm

    def solve_at(x):
        if chord is None:
            problem.step_from(w_k, lam_k, t_w, t_lam, x)
            return
        w_pred = w_k.copy()
        w_pred.axpy(x / h, chord[0])
        w_pred.axpy(-x / h, w_k)
        move = w_pred.copy()
        move.axpy(-1.0, w_k)
        try:
            problem.check_move(w_k, move)
        except ArclengthNewtonError:
            w_pred.destroy()
            raise
        finally:
            move.destroy()
        lam_pred = lam_k + x / h * (chord[1] - lam_k)
        problem.set_state(w_pred, lam_pred)
        target = problem.inner(d_w, d_lam, w_pred, lam_pred)
        w_pred.destroy()
        try:
            problem.correct(d_w, problem.theta2 * d_lam, target)
        except ArclengthNewtonError:
            problem.set_state(w_k, lam_k)
            raise

    # an event function marked `uses_tangent = False` sees trial states without their
    # tangent (a bordered solve each): the tangent is solved at the located state only
    lazy = getattr(f, "uses_tangent", True) is False
    scaled = all(math.isfinite(m) for m in magnitudes)
    ref = 0.5 * (magnitudes[0] + magnitudes[1]) if scaled else 0.0
    if scaled:
        fa, fb = _scaled(fa, magnitudes[0], ref), _scaled(fb, magnitudes[1], ref)

    def g(x):
        solve_at(x)
        tw, tl = (None, math.nan) if lazy else problem.tangent(t_w, t_lam)
        trial = State(problem, s_k + x, problem.lam_value, tw, tl, 0, index)
        val = f(trial)
        if scaled:
            m = _magnitude(f, trial)
            # a trial without a magnitude: its sign at the bracket's scale
            val = _scaled(val, m if math.isfinite(m) else ref, ref)
        old = cache.pop("t", None)
        if old is not None and old[0] is not None:
            old[0].destroy()
        cache["t"] = (tw, tl)
        # the last converged trial: the estimate kept if a later trial fails (near a
        # bifurcation point the bordered system itself becomes singular)
        best = cache.pop("best", None)
        if best is not None:
            best[2].destroy()
        cache["best"] = (x, val, compat.vector(problem.w).copy(), problem.lam_value)
        return val

    try:
        root = brent if scaled else illinois
        x, fx, it, ok, br = root(g, 0.0, fa, h, fb, opt.event_tol, opt.event_max_it)
        if "t" not in cache:
            # the root at an end of the bracket, where no trial was solved (the bracket
            # already within the tolerance): solve there, so that the problem holds it
            g(x)
    except (ArclengthNewtonError, LinearSolveError):
        # a trial solve failed: keep the last converged trial as the (unlocated) estimate,
        # or the secant estimate of s with lam unknown if none converged
        old = cache.pop("t", None)
        best = cache.pop("best", None)
        if best is None:
            if old is not None and old[0] is not None:
                old[0].destroy()
            problem.set_state(w_k, lam_k)
            return Event(name, s_k + h * fa / (fa - fb), math.nan, math.nan, index,
                         int(np.sign(fb - fa)), False, 0, (s_k, s_k + h))
        bx, bval, bw, blam = best
        problem.set_state(bw, blam)
        if old is not None and old[0] is None:
            try:
                old = problem.tangent(t_w, t_lam)
            except LinearSolveError:
                old = None
        ev = Event(name, s_k + bx, blam, bval, index, int(np.sign(fb - fa)), False, 0,
                   (s_k, s_k + h), old[1] if old else math.nan, bw,
                   old[0] if old else None)
        return ev
    finally:
        if chord is not None:
            d_w.destroy()
    best = cache.pop("best", None)
    if best is not None:
        best[2].destroy()
    tw, tl = cache["t"]
    if tw is None:  # at the last trial, the located state
        tw, tl = problem.tangent(t_w, t_lam)
    return Event(name, s_k + x, problem.lam_value, fx, index, int(np.sign(fb - fa)), ok,
                 it, (s_k + br[0], s_k + br[1]), tl, compat.vector(problem.w).copy(), tw)


# ----------------------------------------------------------------------------------------
# Branch switching and amplitude control
# ----------------------------------------------------------------------------------------
def switch_branch(problem: ArclengthProblem, phi: PETSc.Vec, eps: float, *,
                  lam_predicted: float | None = None, koiter=None, side: int = +1,
                  options: ArclengthOptions = ArclengthOptions(), **kwargs) -> Branch:
    """Continue the branch bifurcating at the critical state in problem.w/problem.lam
    (a simple critical point with null vector phi of J).

    Predictor w = w_c + side*eps*phi (phi as given; Dirichlet entries zeroed), lam =
    lam_predicted, else Koiter's law (koiter: organoid.numerics.koiter.KoiterResult, its
    amplitude converted to the given phi's scale), else lam_c.  Corrector: R = 0 with
    phi_hat.(w - w_pred) = 0 (phi_hat = phi/|phi|, the tangent (phi, 0) of the bifurcated
    branch at the critical point): no imperfection needed.  Then pseudo-arclength
    continuation (pseudo_arclength(..., polish=False)) from that point, its tangent oriented
    along side*phi.  kwargs go to `pseudo_arclength`.  The Newton failure of the first
    correction raises ArclengthNewtonError (nothing to restore but the critical state,
    which is restored)."""
    w_c, lam_c = problem.save()
    ph = phi.copy()
    fem_petsc.set_bc(ph, problem.bcs, scale=0.0)
    nrm = ph.norm()
    ph_hat = ph.copy()
    ph_hat.scale(1.0 / nrm)
    # a strongly nonlinear branch (an interface mode of large quartic coefficient bends
    # away from lam_c fast) may leave the first correction's basin: retry with the
    # amplitude divided by SWITCH_RETRY_FACTOR, SWITCH_RETRIES times
    for attempt in range(SWITCH_RETRIES + 1):
        if lam_predicted is None and koiter is not None:
            ratio = ph.dot(koiter.phi) / koiter.phi.dot(koiter.phi)  # phi = ratio koiter.phi
            lam_pred = koiter.lam_of_amplitude(side * eps * ratio)
        else:
            lam_pred = lam_c if lam_predicted is None else float(lam_predicted)
        w_pred = w_c.copy()
        w_pred.axpy(side * eps, ph)
        problem.set_state(w_pred, lam_pred)
        try:
            problem.check_move(w_c, ph, side * eps)
            problem.correct(ph_hat, 0.0, ph_hat.dot(w_pred))
            break
        except ArclengthNewtonError:
            problem.set_state(w_c, lam_c)
            if attempt == SWITCH_RETRIES:
                raise
            eps /= SWITCH_RETRY_FACTOR
            log = kwargs.get("log")
            if log:
                log(f"branch switch: first correction failed; amplitude {eps:.3g}")
        finally:
            w_pred.destroy()
    ph.destroy()
    ph_hat.scale(float(side))
    branch = pseudo_arclength(problem, options, tangent=(ph_hat, 0.0), polish=False, **kwargs)
    branch.method = "switch"
    return branch


SWITCH_RETRIES = 3
SWITCH_RETRY_FACTOR = 10.0


def amplitude_continuation(problem: ArclengthProblem, ell, targets, *, ds_min: float = 1e-6,
                           monitors=(), stop: Callable | None = None,
                           log: Callable | None = None) -> Branch:
    """Amplitude control: for each value a of `targets` (in order) solve R(w, lam) = 0 with
    ell(w) = a for (w, lam); ell is a PETSc Vec, a fem.Function or a UFL linear form
    (organoid.numerics.arclength.as_vector).  Predictor: secant in (w, lam) from the last two
    points; after a failure the step in a is halved (last converged state restored) down
    to ds_min (status "failed").  Points carry s = a, dlam_ds = dlam/da (secant)."""
    ell_vec = as_vector(ell, problem.w.function_space, problem.bcs, problem.fcp)
    result = Branch(method="amplitude")
    a_k = ell_vec.dot(compat.vector(problem.w))
    prev = None
    queue = [float(t) for t in targets]
    k = 0
    while queue:
        a = queue[0]
        w_k, lam_k = problem.save()
        guess = w_k.copy()
        lam_guess = lam_k
        if prev is not None and prev[0] != a_k:
            r = (a - a_k) / (a_k - prev[0])
            guess.axpy(r, w_k)
            guess.axpy(-r, prev[1])
            lam_guess = lam_k + r * (lam_k - prev[2])
        problem.set_state(guess, lam_guess)
        guess.destroy()
        try:
            its = problem.correct(ell_vec, 0.0, a)
        except ArclengthNewtonError as e:
            problem.set_state(w_k, lam_k)
            result.reason = e.reason
            mid = 0.5 * (a_k + a)
            if abs(a - a_k) / 2 < ds_min:
                result.status = FAILED
                result.message = f"amplitude step below {ds_min:g} at ell = {a:.8g} ({e.reason})"
                w_k.destroy()
                return result
            if log:
                log(f"amplitude {a:.6g} failed ({e.reason}); inserting {mid:.6g}")
            queue.insert(0, mid)
            w_k.destroy()
            continue
        queue.pop(0)
        k += 1
        lam = problem.lam_value
        slope = (lam - lam_k) / (a - a_k) if a != a_k else math.nan
        if prev is not None:
            prev[1].destroy()
        prev = (a_k, w_k, lam_k)
        a_k = a
        result.points.append(Point(k, lam, its, a, slope))
        state = State(problem, a, lam, None, math.nan, its, k)
        for m in monitors:
            m(state)
        if stop is not None and stop(state):
            result.status = STOPPED
            break
    result.reason = None if result.status != FAILED else result.reason
    if prev is not None:
        prev[1].destroy()
    return result


__all__ = ["ArclengthProblem", "ArclengthOptions", "BorderedNewtonOptions", "BorderedMatrix",
           "BorderedSolver", "State", "ArclengthNewtonError",
           "LinearSolveError", "StepRejected", "pseudo_arclength", "switch_branch",
           "amplitude_continuation", "fold_event", "as_vector", "illinois",
           "snes_reason_name", "ksp_reason_name"]
