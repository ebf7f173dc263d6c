"""Extra energy terms (organoid.numerics.terms) in the generic solvers, on a toy with a known
answer: an elastic bar pressed against an obstacle.

Pi(u) = int_0^1 u'^2 / 2 - f u dx + kappa b(d),  u(0) = 0,  d = gap - u(1),

b the IPC log barrier b(d) = -(d - dhat)^2 ln(d / dhat) for d < dhat (0 beyond), written here
in numpy as an EnergyTerm on the single dof u(1).  The Euler-Lagrange equations give
u = -f x^2 / 2 + c x with u'(1) = kappa b'(d), i.e. the scalar equation

    u1 = f / 2 + kappa b'(gap - u1)

whose root (bisection) the P1 solution matches at the nodes (nodally exact in 1D).  Without
the obstacle u1 = f / 2 > gap: a full Newton step from u = 0 goes through the obstacle, so
the CCD limit of the updates must keep every iterate on its side.
"""
import math

import numpy as np
import pytest

pytestmark = pytest.mark.fem

GAP, DHAT, KAPPA = 0.3, 0.1, 50.0


def barrier(d):
    return np.where(d < DHAT, -(d - DHAT) ** 2 * np.log(d / DHAT), 0.0)


def barrier_d1(d):
    return np.where(d < DHAT, -2 * (d - DHAT) * np.log(d / DHAT) - (d - DHAT) ** 2 / d, 0.0)


def barrier_d2(d):
    return np.where(d < DHAT, -2 * np.log(d / DHAT) - 4 * (d - DHAT) / d
                    + (d - DHAT) ** 2 / d ** 2, 0.0)


class Obstacle:
    """kappa b(gap - u1) on the dof u1 (global index `dof`); records every state seen."""

    def __init__(self, dof):
        self.dofs = np.array([dof], dtype=np.int64)
        self.seen = []

    def energy(self, z):
        self.seen.append(float(z[0]))
        return float(KAPPA * barrier(GAP - z[0]))

    def gradient(self, z):
        self.seen.append(float(z[0]))
        return np.array([-KAPPA * float(barrier_d1(GAP - z[0]))])

    def hessian(self, z):
        import scipy.sparse as sp
        return sp.csr_matrix(np.array([[KAPPA * float(barrier_d2(GAP - z[0]))]]))

    def max_step(self, z, dz):
        d, dd = GAP - z[0], -dz[0]
        return 1.0 if d + dd > 0 else float(d / -dd)

    def active(self, z):
        return bool(GAP - z[0] < DHAT)


def exact_u1(f):
    """Root of u1 - f/2 - kappa b'(gap - u1) in (gap - dhat, gap) or f/2 if off contact."""
    if f / 2 <= GAP - DHAT:
        return f / 2

    def r(u):
        return u - f / 2 - KAPPA * float(barrier_d1(GAP - u))
    a, b = GAP - DHAT, GAP - 1e-15
    for _ in range(200):
        m = 0.5 * (a + b)
        if r(a) * r(m) <= 0:
            b = m
        else:
            a = m
    return 0.5 * (a + b)


def _bar(n=64):
    import dolfinx
    import dolfinx.fem as fem
    import ufl
    from mpi4py import MPI

    from organoid.numerics.continuation import ParameterProblem
    comm = MPI.COMM_WORLD
    mesh = dolfinx.mesh.create_unit_interval(comm, n)
    V = fem.FunctionSpace(mesh, ("CG", 1))
    w = fem.Function(V)
    lam = fem.Constant(mesh, 0.0)
    lam_var = ufl.variable(lam)
    Pi = (0.5 * w.dx(0) ** 2 - lam_var * w) * ufl.dx
    left = dolfinx.mesh.locate_entities_boundary(mesh, 0, lambda x: np.isclose(x[0], 0))
    bc = fem.dirichletbc(0.0, fem.locate_dofs_topological(V, 0, left), V)
    right = fem.locate_dofs_geometrical(V, lambda x: np.isclose(x[0], 1))
    imap = V.dofmap.index_map
    mine = [imap.local_range[0] + int(d) for d in right if d < imap.size_local]
    dof = [d for part in comm.allgather(mine) for d in part][0]
    term = Obstacle(dof)
    return ParameterProblem(Pi, w, lam, lam_var, (bc,), terms=(term,)), term


def _u1(problem, term):
    from organoid.numerics.terms import Terms
    return float(Terms((term,)).values(problem.w.vector, term.dofs)[0])


@pytest.mark.mpi
def test_newton_with_the_obstacle_matches_the_scalar_equation_and_never_passes_it():
    from organoid.numerics.newton import EquilibriumSolver, NewtonOptions
    problem, term = _bar()
    f = 1.0                      # free end would go to f / 2 = 0.5 > gap
    problem.set_lam(f)
    solver = EquilibriumSolver(problem.energy, problem.w, problem.bcs,
                               NewtonOptions(max_it=60), terms=problem.terms)
    try:
        solver.solve()
    finally:
        solver.destroy()
    u1 = _u1(problem, term)
    assert u1 == pytest.approx(exact_u1(f), rel=1e-9)
    assert GAP - DHAT < u1 < GAP                      # in contact, not through it
    assert max(term.seen) < GAP                       # no iterate on the other side
    # the reaction of the obstacle is the bar's end force f - ... : u'(1) = kappa b'(d)
    assert KAPPA * float(barrier_d1(GAP - u1)) < 0


def test_the_step_limit_cuts_an_update_through_the_obstacle():
    """Terms.limit: x_new = x - y would put u(1) at 0.5 beyond the gap 0.3; the cut update
    stops at SAFE_FRACTION of the way to the obstacle."""
    from organoid.numerics.terms import SAFE_FRACTION, Terms
    problem, term = _bar()
    x = problem.w.vector
    y = x.copy()
    y.set(-0.5)                                  # x - y = 0.5 everywhere
    factor = Terms((term,)).limit(x, y)
    assert factor == pytest.approx(SAFE_FRACTION * GAP / 0.5)
    x.axpy(-1.0, y)
    assert _u1(problem, term) == pytest.approx(SAFE_FRACTION * GAP)
    y.set(-0.01)                                 # a step that stays clear: unchanged
    assert Terms((term,)).limit(x, y) == 1.0


@pytest.mark.mpi
def test_arclength_in_the_load_follows_the_contact_branch():
    from organoid.numerics.arclength import ArclengthOptions
    from organoid.numerics.continuation import PseudoArclength, continuation
    problem, term = _bar()
    states = []

    def monitor(st):
        states.append((st.lam, _u1(problem, term)))
    method = PseudoArclength(ArclengthOptions(ds=0.05, ds_max=0.2, lam_max=3.0,
                                              max_steps=200, detect_folds=False))
    branch = continuation(problem, method, monitors=[monitor])
    assert branch.status == "lam_bound", branch.message
    lams = np.array([s[0] for s in states])
    assert lams.max() > 3.0
    assert any(GAP - DHAT < u < GAP for _, u in states)      # it went into contact
    for f, u1 in states:
        assert u1 < GAP
        assert u1 == pytest.approx(exact_u1(f), rel=1e-7, abs=1e-10)
    assert max(term.seen) < GAP


@pytest.mark.mpi
def test_stability_hessian_and_descent_see_the_term():
    import ufl
    from organoid.numerics.descent import DescentOptions, descend
    from organoid.numerics.stability import Stability
    problem, term = _bar()
    f = 1.0
    problem.set_lam(f)
    V = problem.w.function_space
    mass = ufl.inner(ufl.TrialFunction(V), ufl.TestFunction(V)) * ufl.dx
    st = Stability(problem.energy, problem.w, problem.bcs, mass, terms=problem.terms)
    st_plain = Stability(problem.energy, problem.w, problem.bcs, mass)

    def metric(w, w_k):
        return (w - w_k) ** 2 * ufl.dx
    branch = descend(problem, metric, st, DescentOptions(max_steps=200))
    assert branch.status == "completed", branch.message
    u1 = _u1(problem, term)
    assert u1 == pytest.approx(exact_u1(f), rel=1e-6)
    energies = [p.data["energy"] for p in branch.points]
    assert all(b <= a + 1e-12 for a, b in zip(energies, energies[1:]))
    assert max(term.seen) < GAP
    # the term's Hessian is in the stability matrix: its end diagonal exceeds the plain one
    d = int(term.dofs[0])
    H, H0 = st.hessian(), st_plain.hessian()
    r0, r1 = H.getOwnershipRange()
    extra = H.getValue(d, d) - H0.getValue(d, d) if r0 <= d < r1 else None
    extra = [e for e in problem.w.function_space.mesh.comm.allgather(extra) if e is not None][0]
    assert extra == pytest.approx(KAPPA * float(barrier_d2(GAP - u1)), rel=1e-10)
    st.destroy()
    st_plain.destroy()


def test_koiter_refuses_an_active_term():
    from organoid.numerics.terms import TermError, Terms
    problem, term = _bar()
    x = problem.w.vector
    Terms((term,)).require_inactive(x, "toy")          # u = 0: far from the obstacle
    x.set(GAP - DHAT / 2)
    with pytest.raises(TermError):
        Terms((term,)).require_inactive(x, "toy")


def test_a_term_must_follow_the_protocol():
    from organoid.numerics.terms import Terms
    with pytest.raises(TypeError):
        Terms((object(),))
    assert math.isclose(exact_u1(0.2), 0.1)
