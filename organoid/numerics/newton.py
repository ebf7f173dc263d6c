"""Newton's method for the stationary points of an energy functional (PETSc SNES + MUMPS).

The solver knows nothing about the organoid: it gets a UFL energy Pi(w), the unknown w and
the Dirichlet conditions; residual and Jacobian are ufl.derivative of Pi, plus the gradient
and Hessian of any extra terms (organoid.numerics.terms), whose safe step fraction (e.g.
continuous collision detection) cuts every Newton update in a line-search pre-check.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import dolfinx.fem as fem
import dolfinx.fem.petsc as fem_petsc
import ufl
from petsc4py import PETSc

from ..fem import compat
from .terms import as_terms
from .petsctools import (MUMPS_LU, PREFIXES, direct_solver_options, options_for,
                         pushed_options, reason_name, setup_mumps)


class ConvergenceError(RuntimeError):
    """Newton did not converge; `reason` is PETSc's SNES converged-reason name."""

    def __init__(self, reason: str, iterations: int, residual: float):
        super().__init__(f"Newton did not converge: {reason} after {iterations} iterations "
                         f"(residual {residual:.3e})")
        self.reason = reason
        self.iterations = iterations
        self.residual = residual


@dataclass(frozen=True)
class NewtonOptions:
    atol: float = 1e-10
    rtol: float = 1e-10
    stol: float = 0.0
    max_it: int = 25
    linesearch: str = "basic"  # full Newton steps, as the paper (no damping)


@dataclass
class SolverTimings:
    """Accumulated wall time [s] of this rank: residual and Jacobian assembly, and the whole
    SNES solve; total - residual - jacobian is the linear solve (MUMPS factorisation and
    back-substitution, dominated by the factorisation)."""
    residual: float = 0.0
    jacobian: float = 0.0
    total: float = 0.0
    iterations: int = 0
    solves: int = 0

    @property
    def assembly(self) -> float:
        return self.residual + self.jacobian

    @property
    def linear_solve(self) -> float:
        return max(0.0, self.total - self.assembly)


class EquilibriumSolver:
    """SNES Newton on dPi/dw = 0 with an LU (MUMPS) linear solver.

    The SNES has the stable options prefix `prefix` (default organoid_newton_); user
    options in `petsc_options` (keys with their prefix, e.g. organoid_newton_snes_max_it)
    override the defaults for the solver whose prefix they carry.  They are pushed into the
    options database only while the solver is configured.
    """

    def __init__(self, energy: ufl.Form, w: fem.Function, bcs, options=NewtonOptions(),
                 prefix: str = PREFIXES["newton"], petsc_options: dict | None = None,
                 form_compiler_params: dict | None = None, terms=()):
        self.w = w
        self.terms = as_terms(terms, w.function_space.mesh.comm)
        self.bcs = list(bcs)
        self.options = options
        V = w.function_space
        residual = ufl.derivative(energy, w, ufl.TestFunction(V))
        jacobian = ufl.derivative(residual, w, ufl.TrialFunction(V))
        fcp = form_compiler_params or {}
        self.L = compat.form(residual, form_compiler_params=fcp)
        self.a = compat.form(jacobian, form_compiler_params=fcp)
        self.A = self.terms.create_matrix(self.a)
        self.b = fem_petsc.create_vector(self.L)
        self.x = compat.vector(compat)(w).copy()
        self.prefix = prefix if prefix.endswith("_") else prefix + "_"
        comm = w.function_space.mesh.comm
        snes = PETSc.SNES().create(comm)
        snes.setOptionsPrefix(self.prefix)
        snes.setFunction(self._F, self.b)
        snes.setJacobian(self._J, self.A)
        snes.setTolerances(atol=options.atol, rtol=options.rtol, stol=options.stol,
                           max_it=options.max_it)
        defaults = {"snes_type": "newtonls", "snes_linesearch_type": options.linesearch,
                    **direct_solver_options("lu")}
        with pushed_options(self.prefix, options_for(self.prefix, defaults, petsc_options)):
            snes.setFromOptions()
            ksp = snes.getKSP()
            ksp.setFromOptions()
        setup_mumps(ksp.getPC(), MUMPS_LU, operators=self.A)
        if self.terms:
            snes.setLineSearchPreCheck(self.terms.line_search_precheck())
        self.snes = snes
        self.timings = SolverTimings()

    # SNES callbacks (the pattern of dolfinx.fem.petsc.NonlinearProblem)
    def _F(self, snes, x, b):
        t0 = time.perf_counter()
        x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        x.copy(compat.vector(compat)(self.w))
        compat.vector(compat)(self.w).ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        with b.localForm() as b_local:
            b_local.set(0.0)
        fem_petsc.assemble_vector(b, self.L)
        fem_petsc.apply_lifting(b, [self.a], bcs=[self.bcs], x0=[x], scale=-1.0)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        self.terms.add_gradient(x, b)
        fem_petsc.set_bc(b, self.bcs, x, -1.0)
        self.timings.residual += time.perf_counter() - t0

    def _J(self, snes, x, A, P):
        t0 = time.perf_counter()
        A.zeroEntries()
        fem_petsc.assemble_matrix(A, self.a, bcs=self.bcs)
        A.assemble()
        self.terms.add_hessian(x, A, self.bcs)
        self.timings.jacobian += time.perf_counter() - t0

    def residual_norm(self) -> float:
        """|R(w)| (2-norm, Dirichlet rows as in the Newton solve) at the current w."""
        x = compat.vector(compat)(self.w)
        self._F(self.snes, x, self.b)
        return self.b.norm()

    def solve(self) -> int:
        """Newton from the current w.  Returns the iteration count; on failure restores w
        and raises ConvergenceError with PETSc's reason."""
        saved = compat.vector(compat)(self.w).copy()
        compat.vector(compat)(self.w).copy(self.x)
        t0 = time.perf_counter()
        self.snes.solve(None, self.x)
        self.timings.total += time.perf_counter() - t0
        reason = self.snes.getConvergedReason()
        its = self.snes.getIterationNumber()
        self.timings.iterations += its
        self.timings.solves += 1
        if reason <= 0:
            res = self.snes.getFunctionNorm()
            saved.copy(compat.vector(compat)(self.w))
            compat.vector(compat)(self.w).ghostUpdate(addv=PETSc.InsertMode.INSERT,
                                      mode=PETSc.ScatterMode.FORWARD)
            raise ConvergenceError(reason_name("snes", reason), its, res)
        self.x.copy(compat.vector(compat)(self.w))
        compat.vector(compat)(self.w).ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        return its

    def hessian(self) -> PETSc.Mat:
        """The assembled Jacobian (energy Hessian) at the current w, Dirichlet rows/columns
        replaced by the identity."""
        self._J(self.snes, compat.vector(compat)(self.w), self.A, self.A)
        return self.A

    def destroy(self):
        self.snes.destroy()
        self.A.destroy()
        self.b.destroy()
        self.x.destroy()
