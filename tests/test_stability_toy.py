"""The generic stability layer (organoid.numerics.stability.Stability) on a problem with a known
spectrum: the energy Pi(u) = 1/2 int |grad u|^2 - s/2 int u^2 on the unit square with u = 0
on the boundary.  Its Hessian pencil H x = lambda M x (M the L2 mass) has the eigenvalues
lambda_jk = (j^2 + k^2) pi^2 - s, j, k >= 1 (separation of variables), so

  * the smallest eigenvalues are 2 pi^2 - s, 5 pi^2 - s (twice), 8 pi^2 - s;
  * the inertia counts the modes with (j^2 + k^2) pi^2 < s: 3 for s = 6 pi^2
    ((1,1), (1,2), (2,1)).

Nothing in Stability knows this energy: it gets the form, the Function and the conditions.
"""
import math

import numpy as np
import pytest

pytestmark = pytest.mark.fem


def _toy(s_value, n=16, well=0.0):
    """The toy at shift s; well > 0 adds -well/2 int_D u^2 over a disk D of radius 0.01
    (inside a few cells): a stiff local term with a few very negative modes of its own."""
    import dolfinx.fem as fem
    import dolfinx.mesh as dm
    import ufl

    from organoid.fem import compat
    from organoid.numerics.stability import Stability

    mesh = dm.create_unit_square(compat.MPI.COMM_WORLD, n, n)
    V = compat.scalar_space(mesh, "Lagrange", 2)
    u = fem.Function(V)
    s = compat.constant(mesh, s_value)
    Pi = (0.5 * ufl.inner(ufl.grad(u), ufl.grad(u)) - 0.5 * s * u * u) * ufl.dx
    if well:
        x = ufl.SpatialCoordinate(mesh)
        inside = ufl.conditional(ufl.lt((x[0] - 0.53)**2 + (x[1] - 0.47)**2, 0.01**2),
                                 1.0, 0.0)
        Pi += -0.5 * well * inside * u * u * ufl.dx
    facets = dm.locate_entities_boundary(mesh, 1, lambda x: np.full(x.shape[1], True))
    zero = fem.Function(V)
    bc = fem.dirichletbc(zero, fem.locate_dofs_topological(V, 1, facets))
    mass = ufl.TrialFunction(V) * ufl.TestFunction(V) * ufl.dx
    return Stability(Pi, u, [bc], mass, n_constrained=0, label=lambda: s_value)


def test_known_spectrum():
    st = _toy(0.0)
    spec = st.spectrum(nev=4, target=0.0)
    lam = [p.eigenvalue for p in spec.pairs[:4]]
    exact = np.array([2, 5, 5, 8]) * math.pi**2
    # P2 on 16 x 16: relative error O((k h)^4), 2.3e-4 for 8 pi^2; conforming Ritz values
    # are upper bounds (min-max principle)
    assert np.allclose(lam, exact, rtol=5e-4), lam
    assert np.all(np.array(lam) >= exact * (1 - 1e-12))
    st.destroy()


def test_shift_moves_spectrum_and_inertia_counts_negative_modes():
    s = 6 * math.pi**2
    st = _toy(s)
    spec = st.spectrum(nev=4, target=-30.0)
    lam = sorted(p.eigenvalue for p in spec.pairs[:4])
    exact = np.array([2, 5, 5, 8]) * math.pi**2 - s
    assert np.allclose(lam, exact, rtol=1e-3, atol=1e-2), lam
    ine = st.inertia()
    assert ine.unstable == 3 and ine.zero == 0 and not ine.stable
    st.destroy()


def test_eigen_solver_failure_is_named():
    """One iteration to an unreachable tolerance converges nothing, not even on the wide
    retry: EigenSolveError with SLEPc's reason name."""
    from organoid.numerics.stability import EigenSolveError
    st = _toy(0.0)
    st.petsc_options = {"organoid_eps_eps_max_it": "1", "organoid_eps_eps_tol": "1e-300"}
    with pytest.raises(EigenSolveError) as e:
        st.spectrum(nev=4, target=0.0)
    assert "DIVERGED" in e.value.reason or e.value.converged < 4
    st.destroy()


def _spy_solves(monkeypatch) -> list:
    """[(nev, ncv, target, warm)] of every eigen-solve (Stability._solve) from now on."""
    from organoid.numerics import stability as S
    calls = []
    solve = S.Stability._solve

    def spy(self, H, nev, ncv, target, warm):
        calls.append((nev, ncv, target, warm))
        return solve(self, H, nev, ncv, target, warm)
    monkeypatch.setattr(S.Stability, "_solve", spy)
    return calls


def test_a_stalled_eigen_solve_is_tried_again_cold_and_wide(monkeypatch):
    """One iteration stalls the small Krylov subspace (9 vectors for 4 pairs); the retry
    from a cold start with nev + RETRY_NCV_EXTRA vectors finds the known eigenvalues."""
    from organoid.numerics import stability as S
    st = _toy(0.0)
    st.ncv_extra = 0
    st.petsc_options = {"organoid_eps_eps_max_it": "1"}
    calls = _spy_solves(monkeypatch)
    lam = [p.eigenvalue for p in st.spectrum(nev=4, target=0.0).pairs][:4]
    assert [(ncv, warm) for _, ncv, _, warm in calls] == [(9, False),
                                                         (4 + S.RETRY_NCV_EXTRA, False)]
    assert lam == pytest.approx([2 * math.pi**2, 5 * math.pi**2, 5 * math.pi**2,
                                 8 * math.pi**2], rel=2e-3)
    st.destroy()


def test_a_partly_converged_solve_serves_when_asked_to():
    """20 pairs in one iteration with a wide subspace (no retry): some converge; spectrum
    raises, unless partial, which returns the converged ones, each a true eigenvalue."""
    from organoid.numerics.stability import EigenSolveError
    st = _toy(0.0)
    st.ncv_extra = 30
    st.petsc_options = {"organoid_eps_eps_max_it": "1"}
    with pytest.raises(EigenSolveError) as e:
        st.spectrum(nev=20, target=0.0)
    assert 0 < e.value.converged < 20
    pairs = st.spectrum(nev=20, target=0.0, partial=True).pairs
    assert 0 < len(pairs) < 20
    exact = sorted((j * j + k * k) * math.pi**2 for j in range(1, 12) for k in range(1, 12))
    for p in pairs:
        assert min(abs(p.eigenvalue - x) / x for x in exact) < 5e-2
    st.destroy()


def _negative_modes(s, kmax=40):
    """(count, most negative) of the exact eigenvalues (j^2 + k^2) pi^2 - s."""
    lam = [(j * j + k * k) * math.pi**2 - s for j in range(1, kmax) for k in range(1, kmax)]
    neg = [v for v in lam if v < 0]
    return len(neg), min(lam)


def test_lowest_moves_the_target_below_the_most_negative_eigenvalue():
    """With s = 38.5 pi^2 there are 24 negative eigenvalues down to 2 pi^2 - s = -36.5 pi^2,
    and more positive ones than that within 36.5 pi^2 of 0: shift-and-invert near 0 with
    n + 4 pairs misses the most negative ones; `lowest` (target below a Sylvester lower
    bound) finds all n of them and the smallest."""
    s = 38.5 * math.pi**2
    n_exact, low_exact = _negative_modes(s)
    st = _toy(s)
    n = st.inertia().unstable
    assert n == n_exact == 24
    near_zero = st.spectrum(nev=n + 4)
    assert sum(p.eigenvalue < 0 for p in near_zero.pairs) < n  # the failure being fixed
    low = st.lowest(n)
    assert low.check and low.negative_found == n
    assert low.lower_bound is not None and low.lower_bound < low_exact
    assert low.smallest.eigenvalue == pytest.approx(low_exact, rel=1e-3)
    assert st.inertia(shift=low.lower_bound).unstable == 0
    # Sylvester: the shifted inertia counts the eigenvalues below the shift
    assert st.inertia(shift=-30 * math.pi**2).unstable == sum(
        1 for j in range(1, 40) for k in range(1, 40) if (j * j + k * k) * math.pi**2 - s
        < -30 * math.pi**2)
    st.destroy()


def test_lowest_check_fails_when_the_bound_is_not_reached():
    """No lower bound within max_shifts: the negative eigenvalues found fall short of the
    inertia count and the check says so."""
    s = 38.5 * math.pi**2
    st = _toy(s)
    n = st.inertia().unstable
    low = st.lowest(n, max_shifts=0)
    assert not low.check and low.negative_found < n
    stable = _toy(0.0)
    ok = stable.lowest(0)
    assert ok.check and ok.negative_found == 0
    assert ok.smallest.eigenvalue == pytest.approx(2 * math.pi**2, rel=1e-3)
    st.destroy()
    stable.destroy()


def test_lowest_slices_a_spectrum_spanning_orders_of_magnitude(monkeypatch):
    """A stiff local term (well 1e7) adds negative eigenvalues near -1e7 and -5e5 to the
    toy's three at s = 6 pi^2 (moved by the well, interlacing).  Seen from one target below all of
    them, the rest of the spectrum clusters to within 1e-5 of each other (the eigen-solve
    then stalls on a large mesh); `lowest` gives each octave of the negative axis its own
    solve of the few pairs near it.  Each is checked against Sylvester: the lowest found
    is bracketed by the inertia, and every eigenvector kept solves H x = lambda M x."""
    st = _toy(6 * math.pi**2, well=1e7)
    n = st.inertia().unstable
    assert n >= 5 and st.inertia(shift=-1e5).unstable >= 1  # the modes of the well
    calls = _spy_solves(monkeypatch)
    low = st.lowest(n)
    assert low.check and low.negative_found == n
    lam = [p.eigenvalue for p in low.spectrum.pairs]
    lowest = lam[0]
    assert st.inertia(shift=lowest * (1 + 1e-6)).unstable == 0
    assert st.inertia(shift=lowest * (1 - 1e-6)).unstable == 1
    # Sylvester again: as many found in each decade as the inertia counts there
    for a, b in ((-1e8, -1e5), (-1e5, -1e2), (-1e2, 0.0)):
        count = st.inertia(shift=b).unstable - st.inertia(shift=a).unstable
        assert sum(a <= v < b for v in lam) == count
    # every solve after the first asks only for pairs within a factor 2 of its target
    for nev, _, target, _ in calls[1:]:
        assert nev <= 2 and any(target <= v < (target + 1) / 2 for v in lam)
    H = st.hessian()
    vectors = st.eigenvectors()
    assert sum(v < 0 for v, _ in vectors) == n
    for v, x in vectors:
        r, hx = H.createVecLeft(), H.createVecLeft()
        H.mult(x, hx)
        st.M.mult(x, r)
        r.aypx(-v, hx)
        assert r.norm() <= 1e-6 * hx.norm()
        for y in (x, r, hx):
            y.destroy()
    st.destroy()


def test_fewer_negative_pivots_than_multipliers_is_an_inertia_error():
    """Haynsworth: with n_c full-rank multipliers the LDL^T factor has at least n_c negative
    pivots.  A count below that (here: the toy at s = 6 pi^2 has 3 negative pivots, declared
    with 4 multipliers) is no inertia of the constrained problem: a named error, never an
    `unstable` below zero."""
    from organoid.numerics.stability import InertiaError
    st = _toy(6 * math.pi**2)
    assert st.inertia().negative == 3
    st.n_constrained = 4
    with pytest.raises(InertiaError, match="fewer than the 4 multiplier unknowns"):
        st.inertia()
    st.n_constrained = 3
    assert st.inertia().unstable == 0   # a fresh factor after the error serves again
    st.destroy()


def test_target_inertia_counts_the_eigenvalues_below_the_target():
    """The eigen-solve's own factor of H - sigma M: at s = 6 pi^2 the exact eigenvalues are
    -4 pi^2 (once) and -pi^2 (twice), so one lies below sigma = -30 and three below -5."""
    s = 6 * math.pi**2
    st = _toy(s)
    st.spectrum(nev=2, target=-30.0)
    assert st.target_inertia().unstable == 1
    st.spectrum(nev=2, target=-5.0)
    assert st.target_inertia().unstable == 3 == st.inertia().unstable
    st.destroy()


def test_target_inertia_with_an_lu_shift_and_invert():
    """An LU factor (the user's option) has no inertia: the count comes from an LDL^T of
    H - sigma M instead, the same."""
    st = _toy(6 * math.pi**2)
    st.petsc_options = {"organoid_eps_st_pc_type": "lu",
                        "organoid_eps_st_pc_factor_mat_solver_type": "mumps"}
    st.spectrum(nev=2, target=-30.0)
    assert st.target_inertia().unstable == 1
    st.destroy()


def _dual(st, p):
    """The Vec of int p v dx (v the test function of st's space), 0 on the boundary."""
    import dolfinx.fem as fem
    import dolfinx.fem.petsc as fem_petsc
    import ufl

    from organoid.fem import compat
    V = st.w.function_space
    q = fem.Function(V)
    q.interpolate(p)
    b = fem_petsc.assemble_vector(compat.form(q * ufl.TestFunction(V) * ufl.dx))
    b.ghostUpdate(addv=compat.PETSc.InsertMode.ADD, mode=compat.PETSc.ScatterMode.REVERSE)
    fem_petsc.set_bc(b, st.bcs, scale=0.0)
    return b


@pytest.mark.mpi
@pytest.mark.parametrize("c, unstable", [(0.0, 2), (1.0, 2), (2.0, 3)])
def test_one_more_constraint_takes_away_the_direction_it_carries(c, unstable):
    """At s = 6 pi^2 the unstable modes are phi_11 (-4 pi^2), phi_12 and phi_21 (-pi^2),
    phi_jk = sin(j pi x) sin(k pi y), each of norm^2 1/4.  The constraint (p, x) = 0 with
    p = phi_11 + c phi_33 (phi_33: 12 pi^2) leaves phi_12, phi_21 and, of span{phi_11,
    phi_33}, the direction c phi_11 - phi_33 of curvature (1/4)(-4 c^2 + 12) pi^2: negative
    for c^2 > 3, so 3 unstable directions stay at c = 2 and 2 at c = 0 and 1.  The cosine of
    p with the unstable phi_11 is 1/sqrt(1 + c^2) at both c = 1 and c = 2 below any
    alignment threshold: only s = p^T H^{-1} p tells them apart, s = (1/4)(1/(-4 pi^2) +
    c^2/(12 pi^2)) exactly."""
    st = _toy(6 * math.pi**2)
    b = _dual(st, lambda x: np.sin(np.pi * x[0]) * np.sin(np.pi * x[1])
              + c * np.sin(3 * np.pi * x[0]) * np.sin(3 * np.pi * x[1]))
    assert st.inertia().unstable == 3
    n, s = st.unstable_orthogonal_to(b)
    assert n == unstable
    exact = 0.25 * (1.0 / (-4 * math.pi**2) + c * c / (12 * math.pi**2))
    # the terms nearly cancel at c = 2; phi_33 on P2 16 x 16 is O((3 pi h)^4) off (1.6e-3
    # of the terms' size, 1e-4 on 32 x 32)
    size = 0.25 * (1.0 / (4 * math.pi**2) + c * c / (12 * math.pi**2))
    assert s == pytest.approx(exact, abs=5e-3 * size)
    if c == 0.0:
        # an eigenvector p: (p, p) / s is its eigenvalue
        assert 0.25 / s == pytest.approx(-4 * math.pi**2, rel=2e-3)
    b.destroy()
    st.destroy()


@pytest.mark.mpi
def test_one_more_constraint_reuses_the_factor_of_the_state():
    """The factor made for the inertia serves the solve; a shifted inertia in between (the
    slicing of `lowest`) is no factor of H, so a fresh one is made: the same answer."""
    st = _toy(6 * math.pi**2)
    st.state_key = "a"
    b = _dual(st, lambda x: np.sin(np.pi * x[0]) * np.sin(np.pi * x[1]))
    st.inertia()
    first = st.unstable_orthogonal_to(b)
    st.inertia(shift=-30.0)
    assert st.unstable_orthogonal_to(b) == pytest.approx(first, rel=1e-10)
    assert first[0] == 2
    b.destroy()
    st.destroy()


class _ToyMode:
    """A ModeAlignment of the toy: psi = p interpolated in st's space."""

    def __new__(cls, st, p):
        import dolfinx.fem as fem
        import ufl

        from organoid.fem import compat
        from organoid.fem.observables import ModeAlignment

        class Mode(ModeAlignment):
            def __init__(self):
                V = st.w.function_space
                q = fem.Function(V)
                q.interpolate(p)
                self._q = q
                self._L = compat.form(q * ufl.TestFunction(V) * ufl.dx)
                self._nn = compat.form(q * q * ufl.dx)
                self.comm, self._fem, self._b = compat.MPI.COMM_WORLD, fem, None
        return Mode()


def _phi(j, k):
    return lambda x: np.sin(j * np.pi * x[0]) * np.sin(k * np.pi * x[1])


@pytest.mark.mpi
@pytest.mark.parametrize("c11, c12, unstable", [(0.3, 1.0, 1), (1.0, 0.6, 1), (1.0, 0.1, 0)])
def test_a_mode_takes_a_direction_away_only_where_an_eigenvector_is_it(c11, c12, unstable):
    """At s = 2 pi^2 + 1 the one unstable mode is phi_11 (eigenvalue -1), the next phi_12
    (3 pi^2 - 1).  A mode p = c11 phi_11 + c12 phi_12 that is mostly phi_12 (c11 = 0.3, a
    stand-in for a rotation the mesh pins with a positive curvature) still takes phi_11
    away under the constraint (p, x) = 0: s = (1/4)(c11^2 / (-1) + c12^2 / (3 pi^2 - 1)) <
    0.  But phi_11 is a genuine mode, |cos| = 0.29 with p: ModeAlignment.neutral keeps it
    unstable; so it does at c12 = 0.6 (|cos| = 0.857, a mode mixed with the rotation).
    Mostly phi_11 (c12 = 0.1, |cos| = 0.995): p is the unstable eigenvector, and its
    direction is neutral."""
    st = _toy(2 * math.pi**2 + 1.0)
    st.state_key = "toy"
    p1, p2 = _phi(1, 1), _phi(1, 2)
    mode = _ToyMode(st, lambda x: c11 * p1(x) + c12 * p2(x))
    assert st.inertia().unstable == 1
    verdict = mode.neutral(st, 1)
    assert st.unstable_orthogonal_to(mode._vector(st))[0] == 0   # the constraint alone
    assert verdict.unstable == unstable
    low = verdict.lowest
    assert verdict.quotient < 0 and low is not None and low.check
    assert verdict.alignment == pytest.approx(c11 / math.hypot(c11, c12), rel=1e-3)
    # the aligned eigenvector is the one negative eigenvector: phi_11, eigenvalue about -1
    assert verdict.eigenvalue == low.smallest.eigenvalue
    assert verdict.eigenvalue == pytest.approx(-1.0, abs=0.1)
    # nothing to take away where the constraint takes none: no eigen-solve
    far = _ToyMode(st, p2)
    none = far.neutral(st, 1)
    assert none.unstable == 1 and none.lowest is None and math.isnan(none.eigenvalue)
    for m in (mode, far):
        m.destroy()
    st.destroy()
