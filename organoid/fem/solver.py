"""Newton's method for the stationary points of an energy functional (PETSc SNES + MUMPS).

The solver knows nothing about the organoid: it gets a UFL energy Pi(w), the unknown w and
the Dirichlet conditions; residual and Jacobian are ufl.derivative of Pi.
"""
from __future__ import annotations

import itertools
import time
from dataclasses import dataclass

import dolfinx.fem as fem
import dolfinx.fem.petsc as fem_petsc
import ufl
from petsc4py import PETSc

_counter = itertools.count()


class ConvergenceError(RuntimeError):
    """Newton did not converge; `reason` is PETSc's SNES converged-reason name."""

    def __init__(self, reason: str, iterations: int, residual: float):
        super().__init__(f"Newton did not converge: {reason} after {iterations} iterations "
                         f"(residual {residual:.3e})")
        self.reason = reason
        self.iterations = iterations
        self.residual = residual


_REASONS = {v: k for k, v in vars(PETSc.SNES.ConvergedReason).items() if isinstance(v, int)}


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

    Each instance has its own options prefix (`prefix` + a counter) so that several solvers
    coexist; options given in `petsc_options` are set under that prefix.
    """

    def __init__(self, energy: ufl.Form, w: fem.Function, bcs, options=NewtonOptions(),
                 prefix: str = "organoid_newton", petsc_options: dict | None = None,
                 form_compiler_params: dict | None = None):
        self.w = w
        self.bcs = list(bcs)
        self.options = options
        V = w.function_space
        residual = ufl.derivative(energy, w, ufl.TestFunction(V))
        jacobian = ufl.derivative(residual, w, ufl.TrialFunction(V))
        fcp = form_compiler_params or {}
        self.L = fem.form(residual, form_compiler_params=fcp)
        self.a = fem.form(jacobian, form_compiler_params=fcp)
        self.A = fem_petsc.create_matrix(self.a)
        self.b = fem_petsc.create_vector(self.L)
        self.x = w.vector.copy()
        self.prefix = f"{prefix}_{next(_counter)}_"
        comm = w.function_space.mesh.comm
        snes = PETSc.SNES().create(comm)
        snes.setOptionsPrefix(self.prefix)
        snes.setFunction(self._F, self.b)
        snes.setJacobian(self._J, self.A)
        snes.setTolerances(atol=options.atol, rtol=options.rtol, stol=options.stol,
                           max_it=options.max_it)
        opts = PETSc.Options()
        defaults = {"snes_type": "newtonls", "snes_linesearch_type": options.linesearch,
                    "ksp_type": "preonly", "pc_type": "lu",
                    "pc_factor_mat_solver_type": "mumps"}
        defaults.update(petsc_options or {})
        for k, v in defaults.items():
            opts[f"{self.prefix}{k}"] = v
        snes.setFromOptions()
        ksp = snes.getKSP()
        ksp.setFromOptions()
        for k in defaults:
            del opts[f"{self.prefix}{k}"]
        pc = ksp.getPC()
        if pc.getType() in ("lu", "cholesky") and pc.getFactorSolverType() == "mumps":
            # Symmetric indefinite saddle point: allow more workspace for delayed pivots.
            # Set on the factor itself: the options database is cleaned above, before the
            # factor exists, so a mat_mumps_icntl_14 option would never reach it.
            ksp.setOperators(self.A)
            pc.setFactorSetUpSolverType()
            pc.getFactorMatrix().setMumpsIcntl(14, 80)
        self.snes = snes
        self.timings = SolverTimings()

    # SNES callbacks (the pattern of dolfinx.fem.petsc.NonlinearProblem)
    def _F(self, snes, x, b):
        t0 = time.perf_counter()
        x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        x.copy(self.w.vector)
        self.w.vector.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        with b.localForm() as b_local:
            b_local.set(0.0)
        fem_petsc.assemble_vector(b, self.L)
        fem_petsc.apply_lifting(b, [self.a], bcs=[self.bcs], x0=[x], scale=-1.0)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        fem_petsc.set_bc(b, self.bcs, x, -1.0)
        self.timings.residual += time.perf_counter() - t0

    def _J(self, snes, x, A, P):
        t0 = time.perf_counter()
        A.zeroEntries()
        fem_petsc.assemble_matrix(A, self.a, bcs=self.bcs)
        A.assemble()
        self.timings.jacobian += time.perf_counter() - t0

    def solve(self) -> int:
        """Newton from the current w.  Returns the iteration count; on failure restores w
        and raises ConvergenceError with PETSc's reason."""
        saved = self.w.vector.copy()
        self.w.vector.copy(self.x)
        t0 = time.perf_counter()
        self.snes.solve(None, self.x)
        self.timings.total += time.perf_counter() - t0
        reason = self.snes.getConvergedReason()
        its = self.snes.getIterationNumber()
        self.timings.iterations += its
        self.timings.solves += 1
        if reason <= 0:
            res = self.snes.getFunctionNorm()
            saved.copy(self.w.vector)
            self.w.vector.ghostUpdate(addv=PETSc.InsertMode.INSERT,
                                      mode=PETSc.ScatterMode.FORWARD)
            raise ConvergenceError(_REASONS.get(reason, str(reason)), its, res)
        self.x.copy(self.w.vector)
        self.w.vector.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        return its

    def hessian(self) -> PETSc.Mat:
        """The assembled Jacobian (energy Hessian) at the current w, Dirichlet rows/columns
        replaced by the identity."""
        self._J(self.snes, self.w.vector, self.A, self.A)
        return self.A

    def destroy(self):
        self.snes.destroy()
        self.A.destroy()
        self.b.destroy()
        self.x.destroy()
