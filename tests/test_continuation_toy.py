"""Continuation (organoid.numerics.continuation: `natural` with
organoid.numerics.newton.EquilibriumSolver, and the one interface `continuation(problem,
method)` for both methods) on toys with known solutions.

Toy: Pi = int_0^1 1/2 w'^2 + w^4/4 + s w^2/2 - g w dx, P1, natural BCs; the uniform
w = c with c^3 + s c = g is an exact discrete equilibrium (see test_arclength_toy).
  * s = +1: one monotone branch (no fold); with max_it = 3 Newton fails on the large first
    steps and succeeds on halved ones;
  * s = -1: from c = -1.5 (g = -1.875) the branch folds at g = 2/(3 sqrt 3): natural
    continuation cannot pass it and must stop on dg < dg_min, reporting PETSc's reason.
"""
import math

import pytest

pytestmark = pytest.mark.fem

G_FOLD = 2 / (3 * math.sqrt(3))


def _toy(sign, c0, g0, newton):
    """(EquilibriumSolver, set_g, mean) of the toy."""
    from organoid.numerics.newton import EquilibriumSolver
    problem, mean = _toy_problem(sign, c0, g0)
    solver = EquilibriumSolver(problem.energy, problem.w, [], options=newton,
                               prefix="organoid_test_natural")
    return solver, problem.set_lam, mean


def _toy_problem(sign, c0, g0):
    """The toy as a ParameterProblem (g a ufl.variable of its Constant)."""
    import dolfinx
    import dolfinx.fem as fem
    import ufl
    from mpi4py import MPI

    from organoid.numerics.continuation import ParameterProblem
    comm = MPI.COMM_WORLD
    mesh = dolfinx.mesh.create_unit_interval(comm, 8)
    V = fem.FunctionSpace(mesh, ("CG", 1))
    w = fem.Function(V)
    w.x.array[:] = c0
    g = fem.Constant(mesh, g0)
    gv = ufl.variable(g)
    dx = ufl.dx(metadata={"quadrature_degree": 4})
    Pi = (0.5 * w.dx(0) ** 2 + w ** 4 / 4 + sign * w ** 2 / 2 - gv * w) * dx
    mean = fem.form(w * ufl.dx)
    return ParameterProblem(Pi, w, g, gv), (lambda: comm.allreduce(fem.assemble_scalar(mean)))


def test_halving_after_failure_and_landings():
    from organoid.numerics.continuation import COMPLETED, ContinuationOptions, natural
    from organoid.numerics.newton import NewtonOptions
    solver, set_g, mean = _toy(+1, 0.0, 0.0, NewtonOptions(max_it=3))
    seen, logs = [], []
    opts = ContinuationOptions(dg_initial=1.0, dg_max=1.0, dg_min=1e-4, grow=1.5)
    res = natural(solver, set_g, 3.0, g_start=0.0, landings=(0.7, 1.3, 5.0),
                  options=opts, monitors=[lambda st: seen.append((st, mean()))],
                  log=logs.append)
    assert res.status == COMPLETED and res.ok and res.lam_reached == 3.0
    assert res.method == "natural" and res.points[0].lam == 0.0 and len(res.points) == len(seen) + 1
    gs = [st.lam for st, _ in seen]
    # landings inside (g_start, g_max) are hit exactly, 5.0 is ignored, g_max is the last
    assert 0.7 in gs and 1.3 in gs and gs[-1] == 3.0 and 5.0 not in gs
    assert gs == sorted(gs)
    # a failure happened (3 Newton iterations cannot reach 1e-10 from far) and was
    # recovered by halving: that step needed > 1 attempt, its dg is a power-of-two
    # fraction of the attempted one, and the log says so
    failed = [st for st, _ in seen if st.attempts > 1]
    assert failed and any("halving" in m for m in logs)
    st = failed[0]
    assert st.step <= opts.dg_initial / 2 ** (st.attempts - 1) + 1e-14
    # every converged state is on the exact curve c^3 + c = g
    for st, c in seen:
        assert abs(c ** 3 + c - st.lam) < 1e-9
    solver.destroy()


def test_fold_stops_on_dg_min_with_reason():
    from organoid.numerics.continuation import (FAILED, ContinuationOptions, Natural,
                                                continuation)
    from organoid.numerics.newton import NewtonOptions
    problem, mean = _toy_problem(-1, -1.5, -1.875)
    opts = ContinuationOptions(dg_initial=0.2, dg_max=0.2, dg_min=1e-4)
    res = continuation(problem, Natural(1.0, opts, newton=NewtonOptions(max_it=12)))
    assert res.status == FAILED and not res.ok
    assert "step below" in res.message
    assert isinstance(res.reason, str) and res.reason.startswith("DIVERGED")
    # it got close to the fold and no further; the failed g lies beyond the last converged
    assert G_FOLD - 5e-3 < res.lam_reached < G_FOLD
    assert res.failed_lam > res.lam_reached
    # the last converged state is restored in w: c^3 - c = g_reached, c < -1/sqrt(3)
    c = mean()
    assert abs(c ** 3 - c - res.lam_reached) < 1e-9 and c < -1 / math.sqrt(3)
    assert res.data["timings"]["solves"] > 0


def test_one_interface_arclength_passes_the_fold_natural_cannot():
    """The same problem and call with PseudoArclength: the branch passes the fold, located
    at g = 2 / (3 sqrt 3) (exact for the uniform state), and returns the same Branch type."""
    from organoid.numerics.arclength import ArclengthOptions
    from organoid.numerics.branch import Branch
    from organoid.numerics.continuation import PseudoArclength, continuation
    problem, mean = _toy_problem(-1, -1.5, -1.875)
    seen = []
    res = continuation(problem, PseudoArclength(ArclengthOptions(ds=0.2, ds_max=0.3,
                                                                 event_tol=1e-10)),
                       monitors=[lambda st: seen.append(mean())],
                       stop=lambda st: mean() > 0.0)
    assert isinstance(res, Branch) and res.method == "arclength" and res.ok
    assert len(res.folds) == 1 and res.folds[0].lam == pytest.approx(G_FOLD, abs=1e-7)
    assert seen[-1] > 0.0 and len(seen) == len(res.points)
    # past the fold the state has crossed to c > -1/sqrt(3)
    assert max(seen) > -1 / math.sqrt(3)
