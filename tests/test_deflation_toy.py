"""Deflation (organoid.numerics.deflation) on toys with known answers.

* The step factor tau: the deflated step tau d is the Newton step of G = M F, computed here
  directly from M and its finite-difference derivative, for the scalar F(x) = x^3 - x.
* x^3 - x = 0 (the stationary points of int x^4/4 - x^2/2 on one cell): from one initial
  guess, deflated Newton finds the three roots of numpy.roots, then fails.
* The 1D Bratu problem -u'' = lambda e^u on (0, 1), u(0) = u(1) = 0 (the stationary points of
  int u'^2/2 - lambda e^u): for lambda below 3.51 two solutions, u = 2 ln(cosh(theta/4) /
  cosh((x - 1/2) theta / 2)) with theta = sqrt(2 lambda) cosh(theta / 4) (Bratu's closed
  form, e.g. Boyd, Appl. Math. Comput. 142, 189, 2003); from u = 0 deflation finds both.
"""
import math

import numpy as np
import pytest

from organoid.fem import compat

pytestmark = pytest.mark.fem

PETSc = compat.PETSc


def _seq(values):
    v = PETSc.Vec().createSeq(len(values), comm=PETSc.COMM_SELF)
    v.setArray(np.asarray(values, dtype=float))
    return v


@pytest.mark.parametrize("power,shift", [(2.0, 1.0), (1.0, 0.5), (3.0, 0.0)])
def test_step_factor_is_the_newton_step_of_the_deflated_residual(power, shift):
    from organoid.numerics.deflation import (DeflationNorm, DeflationOptions,
                                             ShiftedDeflation)
    weights = _seq([1.0])
    defl = ShiftedDeflation(DeflationNorm(weights=weights), DeflationOptions(power, shift))
    defl.add(_seq([1.0]))
    defl.add(_seq([-0.3]))

    def F(x):
        return x ** 3 - x

    def M(x):
        return defl.evaluate(_seq([x]))

    x0 = 0.4
    d = -F(x0) / (3 * x0 ** 2 - 1)             # Newton step of F
    h = 1e-6
    dG = (M(x0 + h) * F(x0 + h) - M(x0 - h) * F(x0 - h)) / (2 * h)
    step_G = -M(x0) * F(x0) / dG               # Newton step of G = M F
    tau = defl.step_factor(_seq([x0]), _seq([-d]))  # PETSc's update y = -d
    assert tau * d == pytest.approx(step_G, rel=1e-7)
    assert tau != pytest.approx(1.0, abs=1e-3)  # deflation changes the step here
    defl.destroy()


def _one_cell_cubic():
    import dolfinx
    import dolfinx.fem as fem
    import ufl
    mesh = dolfinx.mesh.create_unit_interval(compat.MPI.COMM_SELF, 1)
    V = fem.FunctionSpace(mesh, ("DG", 0))
    w = fem.Function(V)
    Pi = (w ** 4 / 4 - w ** 2 / 2) * ufl.dx
    return Pi, w


def _solver(Pi, w, bcs=()):
    from organoid.numerics.newton import EquilibriumSolver, NewtonOptions
    return EquilibriumSolver(Pi, w, bcs, NewtonOptions(max_it=100),
                             prefix="organoid_newton_")


def _deflated_cubic(options=None):
    """(solver, x, deflation, DeflatedNewton) of the one-cell cubic, the deflation's norm
    with unit weights (options None: ShiftedDeflation's default)."""
    from organoid.numerics.deflation import DeflatedNewton, DeflationNorm, ShiftedDeflation
    Pi, w = _one_cell_cubic()
    solver = _solver(Pi, w)
    x = compat.vector(w)
    weights = x.duplicate()
    weights.set(1.0)
    norm = DeflationNorm(weights=weights)
    defl = ShiftedDeflation(norm) if options is None else ShiftedDeflation(norm, options)
    return solver, x, defl, DeflatedNewton(solver, defl)


@pytest.mark.parametrize("guess", [0.6, -2.0, 0.3])
def test_all_roots_of_the_cubic_from_one_guess(guess):
    solver, x, defl, newton = _deflated_cubic()
    start = x.copy()
    start.set(guess)
    found = newton.find(start, count=10)
    roots = sorted(float(v.getArray()[0]) for v in found)
    exact = sorted(np.real(np.roots([1.0, 0.0, -1.0, 0.0])))
    assert len(roots) == 3
    assert np.allclose(roots, exact, atol=1e-9)
    # a fourth attempt fails (no root left) and leaves the state as it was
    start.copy(x)
    from organoid.numerics.newton import ConvergenceError
    with pytest.raises(ConvergenceError):
        newton.solve()
    assert x.getArray()[0] == guess
    solver.destroy()
    defl.destroy()


def test_a_known_solution_is_refused():
    """Without deflation (power tiny, shift huge: M almost constant) Newton from the same
    guess converges to the same root again: KnownSolutionError, state put back."""
    from organoid.numerics.deflation import DeflationOptions, KnownSolutionError
    solver, x, defl, newton = _deflated_cubic(DeflationOptions(1e-12, 1e12))
    x.set(0.6)
    newton.solve()
    assert x.getArray()[0] == pytest.approx(1.0, abs=1e-10)
    x.set(0.6)
    with pytest.raises(KnownSolutionError) as e:
        newton.solve()
    assert e.value.index == 0 and e.value.reason == "KNOWN_SOLUTION"
    assert x.getArray()[0] == 0.6
    solver.destroy()
    defl.destroy()


def _bratu_theta(lam):
    """The two roots theta of theta = sqrt(2 lam) cosh(theta / 4)."""
    from scipy.optimize import brentq

    def f(t):
        return t - math.sqrt(2 * lam) * math.cosh(t / 4)
    # f has its minimum where 1 = sqrt(2 lam) sinh(t/4) / 4
    t_min = 4 * math.asinh(4 / math.sqrt(2 * lam))
    return brentq(f, 1e-12, t_min), brentq(f, t_min, 50.0)


@pytest.mark.mpi
def test_both_bratu_solutions_from_zero():
    import dolfinx
    import dolfinx.fem as fem
    import ufl
    from organoid.numerics.deflation import (DeflatedNewton, DeflationNorm,
                                             ShiftedDeflation)
    lam = 2.0
    mesh = dolfinx.mesh.create_unit_interval(compat.MPI.COMM_WORLD, 100)
    V = fem.FunctionSpace(mesh, ("CG", 2))
    w = fem.Function(V)
    facets = dolfinx.mesh.locate_entities_boundary(
        mesh, 0, lambda x: np.isclose(x[0], 0) | np.isclose(x[0], 1))
    bc = fem.dirichletbc(PETSc.ScalarType(0.0), fem.locate_dofs_topological(V, 0, facets), V)
    dx = ufl.dx(metadata={"quadrature_degree": 8})
    Pi = (0.5 * w.dx(0) ** 2 - lam * ufl.exp(w)) * dx
    solver = _solver(Pi, w, [bc])
    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    import dolfinx.fem.petsc as fem_petsc
    mass = fem_petsc.assemble_matrix(compat.form(u * v * ufl.dx))
    mass.assemble()
    defl = ShiftedDeflation(DeflationNorm(matrix=mass))
    newton = DeflatedNewton(solver, defl)
    start = compat.vector(w).copy()
    start.set(0.0)
    found = newton.find(start, count=4)
    assert len(found) == 2
    peaks = []
    for x in found:
        w.x.array[:] = 0.0
        x.copy(compat.vector(w))
        w.x.scatter_forward()
        peaks.append(_value_at_half(w))
    exact = sorted(2 * math.log(math.cosh(t / 4)) for t in _bratu_theta(lam))
    assert np.allclose(sorted(peaks), exact, rtol=1e-5)
    solver.destroy()
    defl.destroy()
    mass.destroy()


def _value_at_half(w) -> float:
    """w(1/2), gathered: the dof at x = 1/2 on the rank that owns it."""
    V = w.function_space
    x = V.tabulate_dof_coordinates()
    n = V.dofmap.index_map.size_local
    at = np.nonzero(np.isclose(x[:n, 0], 0.5))[0]
    local = [float(w.x.array[i]) for i in at]
    values = [v for part in V.mesh.comm.allgather(local) for v in part]
    return values[0]
