"""Deflation: distinct solutions of F(x) = 0 from one initial guess (Farrell, Birkisson and
Funke, SIAM J. Sci. Comput. 37, A2026, 2015; the DEFCON package).

Once solutions x_1..x_k are known, Newton is applied to the deflated residual
G(x) = M(x) F(x) with the shifted deflation operator

    M(x) = prod_i ( 1 / ||x - x_i||^p + shift ),      ||v||^2 = v^T N v,

which is infinite at every known solution and tends to a constant (shift^k) far from them:
G has the zeros of F except the known ones, so Newton on G cannot converge to those again.
The Newton step of G needs no new matrix: with d = -J^{-1} F the step of F,

    d_G = tau d,    tau = 1 / (1 - (M'(x) . d) / M(x)),

(Sherman-Morrison on J_G = M J + F M'^T), and (M' . d) / M = sum_i (m_i' . d) / m_i with
m_i = n_i^(-p/2) + shift, n_i = ||x - x_i||^2, m_i' = -p n_i^(-p/2 - 1) N (x - x_i).  The
step is scaled in the SNES line-search pre-check of the package's Newton
(organoid.numerics.newton), before the extra terms' safe-step cut (organoid.numerics.terms:
a deflated step never passes through a contact either); the convergence test stays the
undeflated residual's (F(x) = 0 is what is solved), and a state the solve converges to
within `distinct_rtol` of a known one is refused (KnownSolutionError).

The norm N is the caller's: a PETSc matrix (e.g. the mass matrix of the displacement
block, zero on other fields) or the l2 norm of the dofs flagged by a weight vector
(1 on the dofs measured, 0 on the others).  Nothing here knows which problem it solves.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..fem import compat
from .newton import ConvergenceError

PETSc = compat.PETSc

# n_i below this (a state on a known solution) is taken as this: M stays finite
_TINY = 1e-300


@dataclass(frozen=True)
class DeflationOptions:
    """power p and shift of M (Farrell et al. use p = 2, shift = 1); a converged state is a
    known solution when ||x - x_i|| <= distinct_atol + distinct_rtol ||x_i||."""
    power: float = 2.0
    shift: float = 1.0
    distinct_rtol: float = 1e-6
    distinct_atol: float = 1e-10

    def __post_init__(self):
        if not (math.isfinite(self.power) and self.power > 0):
            raise ValueError(f"power must be a finite number > 0, got {self.power!r}")
        if not (math.isfinite(self.shift) and self.shift >= 0):
            raise ValueError(f"shift must be a finite number >= 0, got {self.shift!r}")
        if not (self.distinct_rtol >= 0 and self.distinct_atol >= 0):
            raise ValueError("distinct_rtol and distinct_atol must be >= 0")


class KnownSolutionError(ConvergenceError):
    """The deflated Newton converged to a solution already known (deflation too weak for
    this start: a larger power or a smaller shift)."""

    def __init__(self, index: int, distance: float, iterations: int):
        RuntimeError.__init__(self, f"deflated Newton converged to known solution {index} "
                                    f"(distance {distance:.3e}) after {iterations} iterations")
        self.reason = "KNOWN_SOLUTION"
        self.iterations = iterations
        self.residual = math.nan
        self.index = index
        self.distance = distance


class DeflationNorm:
    """||v||^2 = v^T N v: N a PETSc Mat (symmetric positive semi-definite) or, with
    `weights` (a Vec in the layout of the unknowns), the diagonal matrix of the weights (1
    on the dofs measured: the l2 norm of those dofs)."""

    def __init__(self, matrix: PETSc.Mat | None = None, weights: PETSc.Vec | None = None):
        if (matrix is None) == (weights is None):
            raise ValueError("give the norm's matrix or its dof weights, one of them")
        self.matrix, self.weights = matrix, weights

    def apply(self, v: PETSc.Vec, out: PETSc.Vec):
        """out = N v."""
        if self.matrix is not None:
            self.matrix.mult(v, out)
        else:
            out.pointwiseMult(self.weights, v)

    def squared(self, v: PETSc.Vec) -> float:
        y = v.duplicate()
        try:
            self.apply(v, y)
            return float(v.dot(y))
        finally:
            y.destroy()

    def __call__(self, v: PETSc.Vec) -> float:
        return math.sqrt(max(self.squared(v), 0.0))


class ShiftedDeflation:
    """M(x) = prod_i (||x - x_i||^-p + shift) over the known solutions x_i (copies kept)."""

    def __init__(self, norm: DeflationNorm, options: DeflationOptions = DeflationOptions()):
        self.norm, self.options = norm, options
        self.roots: list[PETSc.Vec] = []

    def __len__(self) -> int:
        return len(self.roots)

    def add(self, x: PETSc.Vec):
        self.roots.append(x.copy())

    def _terms(self, x: PETSc.Vec):
        """[(n_i, r_i = x - x_i, N r_i)] (the caller destroys the vectors)."""
        out = []
        for root in self.roots:
            r = x.copy()
            r.axpy(-1.0, root)
            nr = r.duplicate()
            self.norm.apply(r, nr)
            out.append((max(float(r.dot(nr)), _TINY), r, nr))
        return out

    def distances(self, x: PETSc.Vec) -> list[float]:
        """||x - x_i|| for every known solution."""
        out = []
        for n, r, nr in self._terms(x):
            out.append(math.sqrt(n))
            r.destroy()
            nr.destroy()
        return out

    def evaluate(self, x: PETSc.Vec) -> float:
        p, s = self.options.power, self.options.shift
        return math.prod(d ** (-p) + s if d > 0 else math.inf for d in self.distances(x))

    def log_derivative(self, x: PETSc.Vec, d: PETSc.Vec) -> float:
        """(M'(x) . d) / M(x)."""
        p, s = self.options.power, self.options.shift
        total = 0.0
        for n, r, nr in self._terms(x):
            m = n ** (-p / 2) + s
            total += -p * n ** (-p / 2 - 1) * float(nr.dot(d)) / m
            r.destroy()
            nr.destroy()
        return total

    def step_factor(self, x: PETSc.Vec, y: PETSc.Vec) -> float:
        """tau of the module docstring for the PETSc update y (x_new = x - y, d = -y)."""
        if not self.roots:
            return 1.0
        denominator = 1.0 + self.log_derivative(x, y)
        if abs(denominator) < 1e-12:
            denominator = math.copysign(1e-12, denominator)
        return 1.0 / denominator

    def is_known(self, x: PETSc.Vec):
        """(index, distance) of a known solution x is within the tolerance of, else None."""
        o = self.options
        for i, (dist, root) in enumerate(zip(self.distances(x), self.roots)):
            if dist <= o.distinct_atol + o.distinct_rtol * self.norm(root):
                return i, dist
        return None

    def destroy(self):
        for r in self.roots:
            r.destroy()
        self.roots = []


class DeflatedNewton:
    """The package's Newton (an EquilibriumSolver) with its steps deflated by `deflation`
    (module docstring).  solve() from the current state: the iteration count of a solution
    not yet known, which is added to the deflation; ConvergenceError (PETSc's reason) if
    Newton fails, KnownSolutionError if it converges to a known solution; on either, the
    state is put back as it was."""

    def __init__(self, solver, deflation: ShiftedDeflation):
        self.solver, self.deflation = solver, deflation
        self.tau: list[float] = []   # the step factors of the last solve
        terms = solver.terms

        def precheck(x, y):
            tau = self.deflation.step_factor(x, y)
            self.tau.append(tau)
            if tau != 1.0:
                y.scale(tau)
            terms.limit(x, y, -1.0)

        solver.snes.setLineSearchPreCheck(precheck)

    def solve(self) -> int:
        self.tau = []
        x = compat.vector(self.solver.w)
        saved = x.copy()
        try:
            its = self.solver.solve()
            known = self.deflation.is_known(x)
            if known is not None:
                saved.copy(x)
                x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
                raise KnownSolutionError(known[0], known[1], its)
            self.deflation.add(x)
            return its
        finally:
            saved.destroy()

    def find(self, guess: PETSc.Vec, count: int, log=None) -> list[PETSc.Vec]:
        """Up to `count` new solutions, each by deflated Newton from the same `guess`,
        until one fails; returns copies of them (also added to the deflation)."""
        found = []
        x = compat.vector(self.solver.w)
        while len(found) < count:
            guess.copy(x)
            x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
            try:
                its = self.solve()
            except ConvergenceError as e:
                if log:
                    log(f"deflated Newton from the guess: {e}")
                break
            found.append(x.copy())
            if log:
                log(f"solution {len(self.deflation)} after {its} iterations")
        return found


__all__ = ["DeflationOptions", "DeflationNorm", "ShiftedDeflation", "DeflatedNewton",
           "KnownSolutionError"]
