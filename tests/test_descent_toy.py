"""Proximal descent to a stable state (organoid.numerics.descent) on toys with known
answers: the Allen-Cahn energy Pi = int eps^2/2 w'^2 + (w^2 - 1)^2 / 4 dx on (0, 1).

* Natural boundary conditions, from the saddle w = 0 (energy 1/4, unstable: the uniform mode
  has eigenvalue -1): pushed along the lowest eigenvector, the descent must end at the
  minimiser w = +1 (or -1 on the other side), energy 0, never raising the energy.
* w(0) = -1, w(1) = +1, from the straight line (no equilibrium): the minimiser is the
  interface w ~ tanh((x - 1/2) / (sqrt(2) eps)) of energy (2 sqrt 2 / 3) eps (the 1D
  Allen-Cahn interface energy int_{-1}^{1} sqrt(2 W(w)) eps dw).
* A state held on the unit circle by a multiplier, from a saddle just past a pitchfork: the
  push leaves the constraint, and the descent must judge it by the constrained states it
  leads to, landing on the known minimiser (below).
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


# A constrained toy: u = (u1, u2) on (0, 1) held on the unit circle by a multiplier p (one
# per cell), Pi = int |u'|^2 / 2 - A u1 + C u2^2 / 2 - p (|u|^2 - 1) dx with C = -(A + MU).
# On the circle, uniform u = (cos t, sin t): f(t) = -A cos t + C sin^2 t / 2.  t = 0 (p = -A/2)
# is a saddle of eigenvalue f''(0) = -MU (the uniform tangent mode; the others have
# (k pi)^2 - MU > 0), just past a supercritical pitchfork: the minimisers are
# cos t* = A / (A + MU), f* = -(A + MU) / 2 - A^2 / (2 (A + MU)).  Along the straight push
# u = (1, s) the functional is -A + (C + A) s^2 / 2 = -A - MU s^2 / 2, below the saddle
# for any s, while the energy of the constrained state nearest it (t = atan s) is
# -A - MU s^2 / 2 + (A / 8 + MU / 2) s^4 + O(s^6), above the saddle for s^2 > ~4 MU / A:
# the pushed state is off the constraint, and its functional value is no energy.
A_CIRCLE, MU_CIRCLE = 1.0, 1e-3


def _circle_toy(n: int = 20):
    import dolfinx
    import dolfinx.fem as fem
    import ufl
    from mpi4py import MPI

    from organoid.numerics.continuation import ParameterProblem
    from organoid.numerics.stability import Stability
    mesh = dolfinx.mesh.create_unit_interval(MPI.COMM_WORLD, n)
    cell = mesh.ufl_cell()
    W = fem.FunctionSpace(mesh, ufl.MixedElement([ufl.VectorElement("CG", cell, 1, dim=2),
                                                  ufl.FiniteElement("DG", cell, 0)]))
    w = fem.Function(W)
    u, p = ufl.split(w)
    lam = fem.Constant(mesh, 0.0)
    C = -(A_CIRCLE + MU_CIRCLE)
    Pi = (0.5 * ufl.inner(ufl.grad(u), ufl.grad(u)) - A_CIRCLE * u[0] + 0.5 * C * u[1] ** 2
          - p * (ufl.dot(u, u) - 1)) * ufl.dx
    w.sub(0).interpolate(lambda x: np.vstack([np.ones(x.shape[1]), np.zeros(x.shape[1])]))
    w.sub(1).interpolate(lambda x: np.full(x.shape[1], -A_CIRCLE / 2))
    w.x.scatter_forward()
    du, _ = ufl.split(ufl.TrialFunction(W))
    v, _ = ufl.split(ufl.TestFunction(W))
    cells = mesh.topology.index_map(mesh.topology.dim).size_global
    st = Stability(Pi, w, [], ufl.inner(du, v) * ufl.dx, n_constrained=cells, nev=4)
    problem = ParameterProblem(Pi, w, lam, ufl.variable(lam), ())
    return problem, st


def _circle_metric(w, wk):
    import ufl
    u, _ = ufl.split(w)
    uk, _ = ufl.split(wk)
    return ufl.inner(u - uk, u - uk) * ufl.dx


def test_a_push_off_the_constraint_is_judged_by_the_constrained_state_it_leads_to():
    """From the saddle t = 0 pushed by s = 0.1 (s^2 above 4 MU / A): the functional at the
    pushed state is below the saddle's energy, the energy of every constrained state near
    it above.  The descent must not take the pushed state's functional value as the energy
    to beat; it must land on the minimiser t*, never above the saddle's energy."""
    from organoid.numerics.descent import DescentOptions, descend
    push = 0.1
    e0 = -A_CIRCLE
    C = -(A_CIRCLE + MU_CIRCLE)
    t = math.atan(push)
    # the toy's premise: the pushed functional below the saddle, the constrained state
    # nearest the pushed one above it
    assert -A_CIRCLE + 0.5 * (C + A_CIRCLE) * push ** 2 < e0
    assert -A_CIRCLE * math.cos(t) + 0.5 * C * math.sin(t) ** 2 > e0
    problem, st = _circle_toy()
    energies = []
    br = descend(problem, _circle_metric, st, DescentOptions(push=push),
                 monitors=[lambda p: energies.append(p.data["energy"])])
    assert br.status == "completed", br.message
    assert energies[0] == pytest.approx(e0, rel=1e-12)
    assert all(b <= a + 1e-12 for a, b in zip(energies, energies[1:]))
    a_mu = A_CIRCLE + MU_CIRCLE
    f_star = -a_mu / 2 - A_CIRCLE ** 2 / (2 * a_mu)
    assert energies[-1] == pytest.approx(f_star, abs=1e-10)
    assert energies[-1] < e0 - 0.5 * (e0 - f_star)
    assert br.points[-1].data["negative_directions"] == 0
    u = problem.w.sub(0).collapse().x.array.reshape(-1, 2)
    t_star = math.acos(A_CIRCLE / a_mu)
    assert np.allclose(u[:, 0], math.cos(t_star), atol=1e-6)
    assert np.allclose(np.abs(u[:, 1]), math.sin(t_star), atol=1e-6)
    st.destroy()


def test_a_start_off_the_constraint_is_first_brought_onto_it():
    """From u = (1.2, 0), p = 0, off the circle: its functional, -1.2 A, lies below the
    energy of every state on the circle (at least f* > -A - MU), so a descent that compares
    steps with it can take none.  With feasible=False the first proximal step lands on the
    circle, at the saddle (1, 0) (energy -A, by symmetry), whatever its energy; from there
    the descent is monotone and lands on the minimiser."""
    import dolfinx.fem as fem

    from organoid.numerics.descent import DescentOptions, descend
    a_mu = A_CIRCLE + MU_CIRCLE
    f_star = -a_mu / 2 - A_CIRCLE ** 2 / (2 * a_mu)

    def run(feasible):
        problem, st = _circle_toy()
        u0 = fem.Function(problem.w.function_space.sub(0).collapse()[0])
        u0.interpolate(lambda x: np.vstack([np.full(x.shape[1], 1.2), np.zeros(x.shape[1])]))
        problem.w.sub(0).interpolate(u0)
        problem.w.sub(1).interpolate(lambda x: np.zeros(x.shape[1]))
        problem.w.x.scatter_forward()
        energies = []
        br = descend(problem, _circle_metric, st, DescentOptions(push=0.1, eta_max=1e6),
                     feasible=feasible, monitors=[lambda p: energies.append(p.data["energy"])])
        st.destroy()
        return br, energies
    br, energies = run(True)
    assert br.status == "failed" and "energy would rise" in br.message
    assert len(energies) == 1 and energies[0] == pytest.approx(-1.2 * A_CIRCLE, rel=1e-12)
    br, energies = run(False)
    assert br.status == "completed", br.message
    assert energies[0] == pytest.approx(-1.2 * A_CIRCLE, rel=1e-12)
    assert energies[1] == pytest.approx(-A_CIRCLE, abs=1e-10)
    assert all(b <= a + 1e-12 for a, b in zip(energies[1:], energies[2:]))
    assert energies[-1] == pytest.approx(f_star, abs=1e-10)


# A tilted double well: uniform equilibria w^3 - w = TILT, the metastable one near +0.95
# above the global minimiser near -1.05 (energy difference ~ 2 |TILT|)
TILT = -0.1


def _tilted_toy(n: int = 50):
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
    Pi = (0.5 * EPS ** 2 * w.dx(0) ** 2 + 0.25 * (w ** 2 - 1) ** 2 - TILT * w) * dx
    v, du = ufl.TestFunction(V), ufl.TrialFunction(V)
    st = Stability(Pi, w, [], du * v * ufl.dx, n_constrained=0, nev=4)
    return ParameterProblem(Pi, w, lam, ufl.variable(lam), ()), st


def _uniform_roots():
    r = np.sort(np.roots([1.0, 0.0, -1.0, -TILT]).real)
    return r[0], r[2]   # the global minimiser, the metastable state


@pytest.mark.parametrize("amount, lands", [(1.5, True), (0.05, False)])
def test_a_given_push_from_a_stable_state_is_judged_on_both_sides(amount, lands):
    """descend(push=(phi, amount)) from the metastable uniform state (stable: no saddle
    push of its own), phi the uniform mode.  A push of 1.5 lands, on the side towards the
    well (the other side falls back onto the start, not below it), on the global
    minimiser; a push of 0.05 and its halvings stay in the start's basin: no landing below
    the start, status failed, the start state kept."""
    import dolfinx.fem as fem

    from organoid.numerics.descent import DescentOptions, descend
    low, meta = _uniform_roots()
    energy = {r: 0.25 * (r * r - 1) ** 2 - TILT * r for r in (low, meta)}
    problem, st = _tilted_toy()
    problem.w.x.array[:] = meta
    phi = fem.Function(problem.w.function_space)
    phi.x.array[:] = 1.0
    energies = []
    br = descend(problem, _metric, st, DescentOptions(), push=(phi.vector, amount),
                 monitors=[lambda p: energies.append(p.data["energy"])])
    assert energies[0] == pytest.approx(energy[meta], abs=1e-12)
    assert st.inertia().unstable == 0
    if lands:
        assert br.status == "completed", br.message
        assert all(b <= a + 1e-12 for a, b in zip(energies, energies[1:]))
        assert energies[-1] == pytest.approx(energy[low], abs=1e-10)
        assert np.allclose(problem.w.x.array, low, atol=1e-8)
    else:
        assert br.status == "failed" and "no push" in br.message
        assert len(energies) == 1
        assert np.allclose(problem.w.x.array, meta, atol=1e-14)
    st.destroy()


def test_a_push_off_a_saddle_steps_with_eta_above_its_curvature():
    """From the Allen-Cahn saddle w = 0 (lowest eigenvalue W''(0) = -1 in the mass matrix
    M = int du v, which eta/2 int (w - w_k)^2 adds eta times), started with eta = 0.25:
    the push's proximal step is taken with eta >= PUSH_ETA * 1 = 2, where the proximal
    functional is convex along the push; the descent still ends on the minimiser."""
    from organoid.numerics.descent import PUSH_ETA, DescentOptions, descend
    problem, st, _ = _toy(dirichlet=False)
    etas = []
    br = descend(problem, _metric, st, DescentOptions(eta=0.25, push=0.1),
                 monitors=[lambda p: etas.append(p.data["eta"])])
    assert br.status == "completed", br.message
    assert etas[0] == pytest.approx(0.25) and etas[1] >= PUSH_ETA * 1.0
    assert np.allclose(problem.w.x.array, 1.0, atol=1e-8)
    st.destroy()


def test_a_push_whose_newton_fails_at_every_halving_is_tried_again_with_more_eta():
    """From the Allen-Cahn saddle with a Newton of one iteration: at eta = PUSH_ETA (the
    uniform mode's eigenvalue is -1) one Newton step from a push of 0.1 / 2^k leaves a
    residual of 1e-9 or more for every halving k <= PUSH_HALVINGS (above the tolerance
    1e-10), at eta grown once (x grow = 4) one below it at the last halving: the push lands
    there, below the saddle's energy, instead of failing."""
    from organoid.numerics.descent import (PUSH_ETA, PUSH_ETA_GROWTHS, DescentOptions,
                                           descend)
    from organoid.numerics.newton import NewtonOptions
    assert PUSH_ETA_GROWTHS >= 1
    problem, st, _ = _toy(dirichlet=False)
    points = []
    opt = DescentOptions(push=0.1, max_steps=1, newton=NewtonOptions(max_it=1))
    br = descend(problem, _metric, st, opt, monitors=[lambda p: points.append(p.data)])
    assert len(points) >= 2, br.message
    assert points[1]["eta"] == pytest.approx(PUSH_ETA * 1.0 * opt.grow, rel=1e-6)
    assert points[1]["energy"] < points[0]["energy"] == pytest.approx(0.25, rel=1e-12)
    assert np.allclose(problem.w.x.array, problem.w.x.array[0])  # the uniform mode
    st.destroy()


def test_after_a_rejection_eta_shrinks_back_gradually():
    """From the Allen-Cahn saddle with eta 0.25: after the push (eta 2), a quick step lets
    eta shrink to 0.5, below the curvature -1 of the still unstable state, and that
    proximal Newton fails (eta grows back to 2).  The quick step that follows from an
    unstable state is not shrunk back to the eta that failed: eta floors at the grown
    value (the floor then shrinks by FLOOR_DECAY per quick step), so the next step is
    taken with eta 2 again.  The descent still ends on the minimiser."""
    import re

    from organoid.numerics.descent import DescentOptions, descend
    problem, st, _ = _toy(dirichlet=False)
    seen = []
    br = descend(problem, _metric, st, DescentOptions(eta=0.25, push=0.1),
                 monitors=[lambda p: seen.append(("state", p.data["eta"],
                                                  p.data["negative_directions"],
                                                  p.iterations))],
                 log=lambda m: seen.append(("log", m)))
    assert br.status == "completed", br.message
    k = next(i for i, e in enumerate(seen) if e[0] == "log" and "eta ->" in e[1])
    grown = float(re.search(r"eta -> (\S+)", seen[k][1]).group(1))
    before = [e for e in seen[:k] if e[0] == "state"][-1]
    after = [e for e in seen[k:] if e[0] == "state"]
    failed = grown / DescentOptions().grow
    assert before[2] > 0  # the failed step was from an unstable state
    # the recovered step, at the grown eta, is quick and ends unstable; the next is not
    # taken at the eta that failed
    assert after[0][1] == pytest.approx(grown) and after[0][2] > 0
    assert after[0][3] <= DescentOptions().fast_iterations
    assert after[1][1] == pytest.approx(grown) and grown > failed
    assert np.allclose(problem.w.x.array, 1.0, atol=1e-8)
    st.destroy()


def test_an_eigen_solve_that_fails_ends_the_descent_with_its_reason():
    """From the Allen-Cahn saddle, with an eigen-solver that does not converge when the
    push looks for the negative eigenvector: the descent ends as failed, says why, and
    keeps the states accepted so far (the start), instead of raising."""
    from organoid.numerics.descent import descend
    from organoid.numerics.stability import EigenSolveError
    problem, st, _ = _toy(dirichlet=False)

    class NoConvergence:
        def __getattr__(self, name):
            return getattr(st, name)

        def lowest(self, n, partial=False):
            raise EigenSolveError("DIVERGED_ITS", 2, 6, 1.0)
    seen = []
    br = descend(problem, _metric, NoConvergence(),
                 monitors=[lambda p: seen.append(p.data["energy"])])
    assert br.status == "failed" and br.reason == "DIVERGED_ITS"
    assert "DIVERGED_ITS" in br.message and "no negative eigenvector" in br.message
    assert seen == [pytest.approx(0.25)] and len(br.points) == 1
    st.destroy()


def test_a_step_whose_newton_needs_more_iterations_than_allowed_is_retried_with_more_eta():
    """The Allen-Cahn interface from the straight line with a small eta (long proximal
    steps, each Newton needing several iterations) and a Newton allowed only 3: the steps
    that need more are rejected and taken again with eta grown, every accepted step
    converged within 3 iterations, and the descent ends on the same interface as with the
    default limit (DescentOptions.newton.max_it, NEWTON_MAX_IT)."""
    from organoid.numerics.descent import NEWTON_MAX_IT, DescentOptions, descend
    from organoid.numerics.newton import NewtonOptions
    assert DescentOptions().newton.max_it == NEWTON_MAX_IT
    landed = {}
    for max_it in (NEWTON_MAX_IT, 3):
        problem, st, _ = _toy(dirichlet=True)
        its, logs = [], []
        br = descend(problem, _metric, st,
                     DescentOptions(eta=1e-3, newton=NewtonOptions(max_it=max_it)),
                     monitors=[lambda p: its.append(p.iterations)], log=logs.append)
        assert br.status == "completed", br.message
        assert max(its) <= max_it
        landed[max_it] = (problem.w.x.array.copy(), its, logs)
        st.destroy()
    short, its3, logs3 = landed[3]
    assert any("proximal Newton failed (DIVERGED_MAX_IT)" in m for m in logs3), logs3
    # the default limit takes the long steps the short one rejects
    assert max(landed[NEWTON_MAX_IT][1]) > 3
    assert np.max(np.abs(short - landed[NEWTON_MAX_IT][0])) < 1e-8
