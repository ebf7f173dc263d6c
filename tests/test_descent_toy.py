"""Proximal descent to a stable state (organoid.numerics.descent) on toys with known
answers: the Allen-Cahn energy Pi = int eps^2/2 w'^2 + (w^2 - 1)^2 / 4 dx on (0, 1).

* Natural boundary conditions, from the saddle w = 0 (energy 1/4, unstable: the uniform mode
  has eigenvalue -1): pushed along the lowest eigenvector, the descent must end at the
  minimiser w = +1 (or -1 on the other side), energy 0, never raising the energy.
* w(0) = -1, w(1) = +1, from the straight line (no equilibrium): the minimiser is the
  interface w ~ tanh((x - 1/2) / (sqrt(2) eps)) of energy (2 sqrt 2 / 3) eps (the 1D
  Allen-Cahn interface energy int_{-1}^{1} sqrt(2 W(w)) eps dw).
"""
import math

import numpy as np
import pytest

pytestmark = pytest.mark.fem

EPS = 0.1


def _toy(dirichlet: bool, n: int = 200):
    import dolfinx
    import dolfinx.fem as fem
    import ufl
    from mpi4py import MPI

    from organoid.numerics.continuation import ParameterProblem
    from organoid.numerics.stability import Stability
    mesh = dolfinx.mesh.create_unit_interval(MPI.COMM_WORLD, n)
    V = fem.FunctionSpace(mesh, ("CG", 1))
    w = fem.Function(V)
    lam = fem.Constant(mesh, 0.0)
    dx = ufl.dx(metadata={"quadrature_degree": 6})
    Pi = (0.5 * EPS ** 2 * w.dx(0) ** 2 + 0.25 * (w ** 2 - 1) ** 2) * dx
    bcs = []
    if dirichlet:
        facets = dolfinx.mesh.locate_entities_boundary(
            mesh, 0, lambda x: np.isclose(x[0], 0) | np.isclose(x[0], 1))
        dofs = fem.locate_dofs_topological(V, 0, facets)
        ub = fem.Function(V)
        ub.interpolate(lambda x: 2 * x[0] - 1)
        bcs = [fem.dirichletbc(ub, dofs)]
        w.interpolate(lambda x: 2 * x[0] - 1)
    v, du = ufl.TestFunction(V), ufl.TrialFunction(V)
    st = Stability(Pi, w, bcs, du * v * ufl.dx, n_constrained=0, nev=4)
    problem = ParameterProblem(Pi, w, lam, ufl.variable(lam), bcs)
    return problem, st, mesh


def _metric(w, wk):
    import ufl
    return ufl.inner(w - wk, w - wk) * ufl.dx


@pytest.mark.parametrize("side", [+1, -1])
def test_from_the_saddle_to_the_uniform_minimiser(side):
    from organoid.numerics.descent import DescentOptions, descend
    problem, st, _ = _toy(dirichlet=False)
    energies = []
    br = descend(problem, _metric, st, DescentOptions(side=side, push=0.1),
                 monitors=[lambda p: energies.append(p.data["energy"])])
    assert br.ok and br.status == "completed", br.message
    assert energies[0] == pytest.approx(0.25, rel=1e-12)
    assert all(b <= a + 1e-12 for a, b in zip(energies, energies[1:]))
    assert energies[-1] < 1e-12 and br.points[-1].data["negative_directions"] == 0
    arr = problem.w.x.array
    assert np.allclose(arr, side, atol=1e-8)
    st.destroy()


def test_interface_energy_of_the_kink():
    from organoid.numerics.descent import descend
    problem, st, mesh = _toy(dirichlet=True)
    energies = []
    br = descend(problem, _metric, st, monitors=[lambda p: energies.append(p.data["energy"])])
    assert br.status == "completed", br.message
    assert all(b <= a + 1e-12 for a, b in zip(energies, energies[1:]))
    sigma = 2 * math.sqrt(2) / 3 * EPS
    assert energies[-1] == pytest.approx(sigma, rel=1e-2)
    # the interface sits at x = 1/2 and has the tanh profile
    x = mesh.geometry.x[:, 0]
    w = problem.w.x.array[:len(x)]
    exact = np.tanh((x - 0.5) / (math.sqrt(2) * EPS))
    assert np.max(np.abs(w - exact)) < 1e-2
    st.destroy()
