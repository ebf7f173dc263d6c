"""Natural continuation (organoid.fem.continuation.continuation) with
organoid.fem.solver.EquilibriumSolver on toys with known solutions.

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
    import dolfinx
    import dolfinx.fem as fem
    import ufl
    from mpi4py import MPI

    from organoid.fem.solver import EquilibriumSolver
    comm = MPI.COMM_WORLD
    mesh = dolfinx.mesh.create_unit_interval(comm, 8)
    V = fem.FunctionSpace(mesh, ("CG", 1))
    w = fem.Function(V)
    w.x.array[:] = c0
    g = fem.Constant(mesh, g0)
    dx = ufl.dx(metadata={"quadrature_degree": 4})
    Pi = (0.5 * w.dx(0) ** 2 + w ** 4 / 4 + sign * w ** 2 / 2 - g * w) * dx
    solver = EquilibriumSolver(Pi, w, [], options=newton, prefix="organoid_test_natural")
    mean = fem.form(w * ufl.dx)

    def set_g(x):
        g.value = x
    return solver, set_g, (lambda: comm.allreduce(fem.assemble_scalar(mean)))


def test_halving_after_failure_and_landings():
    from organoid.fem.continuation import COMPLETED, ContinuationOptions, continuation
    from organoid.fem.solver import NewtonOptions
    solver, set_g, mean = _toy(+1, 0.0, 0.0, NewtonOptions(max_it=3))
    seen, logs = [], []
    opts = ContinuationOptions(dg_initial=1.0, dg_max=1.0, dg_min=1e-4, grow=1.5)
    res = continuation(solver, set_g, 3.0, g_start=0.0, landings=(0.7, 1.3, 5.0),
                       options=opts, callback=lambda st: seen.append((st, mean())),
                       log=logs.append)
    assert res.status == COMPLETED and res.ok and res.g_reached == 3.0
    gs = [st.g for st, _ in seen]
    # landings inside (g_start, g_max) are hit exactly, 5.0 is ignored, g_max is the last
    assert 0.7 in gs and 1.3 in gs and gs[-1] == 3.0 and 5.0 not in gs
    assert gs == sorted(gs)
    # a failure happened (3 Newton iterations cannot reach 1e-10 from far) and was
    # recovered by halving: that step needed > 1 attempt, its dg is a power-of-two
    # fraction of the attempted one, and the log says so
    failed = [st for st, _ in seen if st.attempts > 1]
    assert failed and any("halving" in m for m in logs)
    st = failed[0]
    assert st.dg <= opts.dg_initial / 2 ** (st.attempts - 1) + 1e-14
    # every converged state is on the exact curve c^3 + c = g
    for st, c in seen:
        assert abs(c ** 3 + c - st.g) < 1e-9
    solver.destroy()


def test_fold_stops_on_dg_min_with_reason():
    from organoid.fem.continuation import FAILED, ContinuationOptions, continuation
    from organoid.fem.solver import NewtonOptions
    solver, set_g, mean = _toy(-1, -1.5, -1.875, NewtonOptions(max_it=12))
    opts = ContinuationOptions(dg_initial=0.2, dg_max=0.2, dg_min=1e-4)
    res = continuation(solver, set_g, 1.0, g_start=-1.875, options=opts)
    assert res.status == FAILED and not res.ok
    assert "step below" in res.message
    assert isinstance(res.reason, str) and res.reason.startswith("DIVERGED")
    # it got close to the fold and no further; the failed g lies beyond the last converged
    assert G_FOLD - 5e-3 < res.g_reached < G_FOLD
    assert res.failed_g > res.g_reached
    # the last converged state is restored in w: c^3 - c = g_reached, c < -1/sqrt(3)
    c = mean()
    assert abs(c ** 3 - c - res.g_reached) < 1e-9 and c < -1 / math.sqrt(3)
    solver.destroy()
