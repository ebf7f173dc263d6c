"""Koiter / Lyapunov-Schmidt coefficients (organoid.numerics.koiter) and branch switching on toys
with known answers.

1. Two uniform fields (w1, w2) on the unit interval, P1, natural BCs:
       Pi = int 1/2 (lam_c - lam) w1^2 + 1/2 k w2^2 + kappa/2 w1^2 w2 + alpha/6 w1^3
              + b0/24 w1^4 + 1/2 (w1'^2 + w2'^2) dx.
   At w = 0, lam = lam_c, J = K + diag(0, k) M has the null vector phi = (1, 0) (constant;
   the non-constant modes have K-eigenvalues >= pi^2).  With ell(phi) = int w1 dx = 1:
   c = Pi2_lam[phi,phi] = -1, a = alpha, Pi3[phi,phi,.] = kappa int phi1^2 v2, so psi =
   (0, -kappa/k) and b = b0 - 3 k (kappa/k)^2 = b0 - 3 kappa^2/k (eliminating w2 =
   -kappa w1^2/(2k) by hand gives the same quartic b/24 w1^4), A = sqrt(6 |c| / |b|).
   kappa = alpha = 0 is the single-dof toy Pi = 1/2 (lam_c - lam) w^2 + b/24 w^4.

2. Half of the pinned-pinned elastica of unit length: s in [0, 1/2], theta(1/2) = 0
   (symmetry at midspan), theta'(0) = 0 (pinned end, natural), Pi = int 1/2 theta'^2 -
   lam (1 - cos theta) ds.  Linearised theta'' + lam theta = 0: phi = cos(pi s),
   lam_c = pi^2.  With theta_0 = theta(0) = xi (phi(0) = 1): c = -int_0^1/2 cos^2 = -1/4,
   a = 0 (odd in theta), psi = 0, b = lam_c int_0^1/2 cos^4(pi s) ds = 3 pi^2/16, so
   lam = lam_c - b xi^2/(6c) = pi^2 (1 + theta_0^2/8) and A = sqrt(8)/pi.
   Exact elastica (first integral theta'^2/2 = lam (cos theta - cos theta_0), length
   1/2 = K(k)/sqrt(lam), k = sin(theta_0/2)): lam = 4 K(k)^2 = pi^2 (1 + k^2/2 + ...) =
   pi^2 (1 + theta_0^2/8 + O(theta_0^4)) -- the same expansion.  P2, 16 cells.

3. The same elastica as a saddle-point Lagrangian: theta P1, q and p DG0,
   L = int 1/2 q^2 - lam (1 - cos theta) + p (q - theta') ds; q = theta' exactly in DG0,
   so its stationary points are those of the single-field P1 problem: lam_c, a, b, c must
   coincide although J is indefinite.
"""
import math

import numpy as np
import pytest

pytestmark = pytest.mark.fem

LAM_C = 2.5


def _two_field(kappa, alpha, b0, k=2.0):
    import dolfinx
    import dolfinx.fem as fem
    import ufl
    from mpi4py import MPI
    mesh = dolfinx.mesh.create_unit_interval(MPI.COMM_WORLD, 8)
    V = fem.VectorFunctionSpace(mesh, ("CG", 1), dim=2)
    w = fem.Function(V)
    lam = fem.Constant(mesh, LAM_C)
    lv = ufl.variable(lam)
    w1, w2 = w[0], w[1]
    dx = ufl.dx(metadata={"quadrature_degree": 6})
    Pi = (0.5 * (LAM_C - lv) * w1 ** 2 + 0.5 * k * w2 ** 2 + kappa / 2 * w1 ** 2 * w2
          + alpha / 6 * w1 ** 3 + b0 / 24 * w1 ** 4
          + 0.5 * (w1.dx(0) ** 2 + w2.dx(0) ** 2)) * dx
    phi = fem.Function(V)
    phi.interpolate(lambda x: np.vstack([np.full(x.shape[1], 0.7), np.zeros(x.shape[1])]))
    ell = ufl.TestFunction(V)[0] * ufl.dx
    return Pi, w, lam, lv, phi, ell


@pytest.mark.parametrize("kappa, alpha, b0, kind", [
    (0.0, 0.0, 3.0, "supercritical"),     # the single-dof toy
    (0.0, 0.0, -3.0, "subcritical"),
    (1.5, 0.0, 6.0, "supercritical"),     # b = 6 - 3 * 2.25 / 2 = 2.625
    (3.0, 0.0, 6.0, "subcritical"),       # b = 6 - 13.5 = -7.5
    (1.0, 0.8, 3.0, "asymmetric"),
])
def test_two_field_toy_exact(kappa, alpha, b0, kind):
    from organoid.numerics import koiter as ko
    Pi, w, lam, lv, phi, ell = _two_field(kappa, alpha, b0)
    k = 2.0
    r = ko.koiter_coefficients(Pi, w, lam, lv, phi, normalise=ell)
    b = b0 - 3 * kappa ** 2 / k
    assert r.lam_c == LAM_C and r.kind == kind
    assert r.c == pytest.approx(-1.0, rel=1e-12)
    assert r.a == pytest.approx(alpha, abs=1e-12)
    assert abs(r.pi2_phi) < 1e-12
    if kind != "asymmetric":   # (with a != 0, b is not part of the leading-order law)
        assert r.b == pytest.approx(b, rel=1e-12)
        assert r.pi2_psi == pytest.approx(kappa ** 2 / k, rel=1e-12, abs=1e-14)
    if kind == "asymmetric":
        assert math.isnan(r.amplitude_coefficient)
        # lam - lam_c = -a xi / (2c)
        assert r.lam_of_amplitude(0.1) == pytest.approx(LAM_C + alpha * 0.1 / 2)
    else:
        A = math.sqrt(6 * 1.0 / abs(b))
        assert r.amplitude_coefficient == pytest.approx(A, rel=1e-12)
        assert r.branch_side == (1 if b > 0 else -1)
        assert r.amplitude_of_lam(LAM_C + r.branch_side * 0.04) == pytest.approx(0.2 * A)
        assert r.lam_of_amplitude(0.2 * A) == pytest.approx(LAM_C + r.branch_side * 0.04)
    # phi normalised to ell(phi) = 1: the constant 1 in w1
    assert r.phi.max()[1] == pytest.approx(1.0) and "ell(phi) = 1" in r.normalisation
    # psi = (0, -kappa/k): its w2 entries (odd positions of the blocked vector)
    psi = r.psi.getArray()
    if kind == "asymmetric":
        return
    assert np.allclose(psi[1::2], -kappa / k, atol=1e-12) and np.allclose(psi[0::2], 0,
                                                                           atol=1e-12)


def test_null_vector_of_two_field_toy():
    import dolfinx.fem as fem
    import dolfinx.fem.petsc as fem_petsc
    import ufl
    from organoid.numerics import koiter as ko
    Pi, w, lam, lv, phi, ell = _two_field(1.0, 0.0, 3.0)
    A = fem_petsc.assemble_matrix(fem.form(ufl.derivative(ufl.derivative(Pi, w), w)))
    A.assemble()
    v, rq = ko.null_vector(A, template=w.vector)   # J exactly singular: still regular
    assert abs(rq) < 1e-12
    arr = v.getArray()
    n = v.getSize() // 2
    assert np.allclose(arr[0::2], 1 / math.sqrt(n), atol=1e-10)
    assert np.allclose(arr[1::2], 0, atol=1e-10)


# ---------------------------------------------------------------------------------------
# the elastica
# ---------------------------------------------------------------------------------------
def _elastica(mixed=False, degree=2, cells=16):
    import dolfinx
    import dolfinx.fem as fem
    import ufl
    from mpi4py import MPI
    comm = MPI.COMM_WORLD
    mesh = dolfinx.mesh.create_interval(comm, cells, [0.0, 0.5])
    dx = ufl.dx(metadata={"quadrature_degree": 8})
    lam = fem.Constant(mesh, 9.0)
    lv = ufl.variable(lam)
    if mixed:
        P1 = ufl.FiniteElement("CG", mesh.ufl_cell(), 1)
        P0 = ufl.FiniteElement("DG", mesh.ufl_cell(), 0)
        W = fem.FunctionSpace(mesh, ufl.MixedElement([P1, P0, P0]))
        w = fem.Function(W)
        th, q, p = ufl.split(w)
        Pi = (0.5 * q ** 2 - lv * (1 - ufl.cos(th)) + p * (q - th.dx(0))) * dx
        V0, _ = W.sub(0).collapse()
        end = fem.locate_dofs_geometrical((W.sub(0), V0), lambda x: np.isclose(x[0], 0.5))
        zero = fem.Function(V0)
        bcs = [fem.dirichletbc(zero, end, W.sub(0))]
        start = fem.locate_dofs_geometrical((W.sub(0), V0), lambda x: np.isclose(x[0], 0))[0]
        space = W
    else:
        space = fem.FunctionSpace(mesh, ("CG", degree))
        w = fem.Function(space)
        Pi = (0.5 * w.dx(0) ** 2 - lv * (1 - ufl.cos(w))) * dx
        end = fem.locate_dofs_geometrical(space, lambda x: np.isclose(x[0], 0.5))
        bcs = [fem.dirichletbc(0.0, end, space)]
        start = fem.locate_dofs_geometrical(space, lambda x: np.isclose(x[0], 0.0))
    # ell(w) = theta(0): the dof at s = 0 (owned by one rank)
    ell = w.vector.copy()
    ell.set(0.0)
    imap = space.dofmap.index_map
    bs = space.dofmap.index_map_bs
    own = np.asarray(start)[np.asarray(start) < imap.size_local * bs]
    ell.setValues(own + imap.local_range[0] * bs, np.ones(len(own)))
    ell.assemble()
    return Pi, w, lam, lv, bcs, ell


def _critical(Pi, w, lam, bcs):
    import dolfinx.fem as fem
    import dolfinx.fem.petsc as fem_petsc
    import ufl
    from organoid.numerics import koiter as ko
    a = fem.form(ufl.derivative(ufl.derivative(Pi, w), w))

    def eig(l):  # the trivial branch theta = 0 for every lam: only the Hessian changes
        lam.value = l
        A = fem_petsc.assemble_matrix(a, bcs=bcs)
        A.assemble()
        return ko.null_vector(A, bcs=bcs, template=w.vector)[1]

    lam_c, val, _ = ko.locate_critical(eig, 9.0, 10.5, tol=1e-12)
    lam.value = lam_c
    A = fem_petsc.assemble_matrix(a, bcs=bcs)
    A.assemble()
    phi, rq = ko.null_vector(A, bcs=bcs, template=w.vector)
    return lam_c, phi, rq


def _exact_lam(theta0):
    from scipy.special import ellipk
    return 4 * ellipk(math.sin(theta0 / 2) ** 2) ** 2   # scipy's argument is m = k^2


def test_elastica_critical_load_and_koiter():
    from organoid.numerics import koiter as ko
    Pi, w, lam, lv, bcs, ell = _elastica()
    lam_c, phi, rq = _critical(Pi, w, lam, bcs)
    assert abs(rq) < 1e-9
    assert lam_c == pytest.approx(math.pi ** 2, rel=1e-6)     # P2, h = 1/32: 1.3e-7
    r = ko.koiter_coefficients(Pi, w, lam, lv, phi, bcs, normalise=ell)
    assert r.kind == ko.SUPERCRITICAL and r.branch_side == 1
    assert abs(r.a) < 1e-10 and abs(r.pi2_psi) < 1e-14
    assert r.c == pytest.approx(-0.25, rel=1e-5)
    assert r.b == pytest.approx(3 * math.pi ** 2 / 16, rel=1e-5)
    assert r.amplitude_coefficient == pytest.approx(math.sqrt(8) / math.pi, rel=1e-5)
    # with the l2 normalisation the coefficients scale as |phi|^k, the law does not
    r2 = ko.koiter_coefficients(Pi, w, lam, lv, phi, bcs, normalise="l2")
    s = r.phi.norm()   # phi_ell = s * phi_l2
    assert r2.b == pytest.approx(r.b / s ** 4, rel=1e-9)
    assert r2.amplitude_coefficient == pytest.approx(r.amplitude_coefficient * s, rel=1e-9)


def test_elastica_branch_switching_and_amplitude_control():
    from organoid.numerics import arclength as al
    from organoid.numerics import koiter as ko
    Pi, w, lam, lv, bcs, ell = _elastica()
    lam_c, phi, _ = _critical(Pi, w, lam, bcs)
    r = ko.koiter_coefficients(Pi, w, lam, lv, phi, bcs, normalise=ell)
    pb = al.ArclengthProblem(Pi, w, lam, lv, bcs)
    theta0 = []
    res = al.switch_branch(pb, r.phi, 0.05, koiter=r,
                           options=al.ArclengthOptions(ds=0.05, ds_max=0.2, max_steps=40),
                           monitors=[lambda st: theta0.append((ell.dot(st.w.vector), st.lam))],
                           stop=lambda st: ell.dot(st.w.vector) > 0.45)
    assert res.status == al.STOPPED and res.folds == []
    # the first point: the amplitude along phi is fixed at 0.05 (phi(0) = 1, psi = 0), so
    # theta_0 = 0.05 + O(0.05^3)
    assert theta0[0][0] == pytest.approx(0.05, rel=1e-4)
    # Koiter's parabola there: (lam - lam_c)/theta_0^2 -> 1/A^2 = pi^2/8 (O(theta_0^2))
    assert (theta0[0][1] - lam_c) / 0.05 ** 2 == pytest.approx(1 / r.amplitude_coefficient ** 2,
                                                                rel=3e-3)
    # every point on the exact elastica lam = 4 K(sin(theta_0/2))^2 (discretisation 1e-7)
    for t0, l in theta0:
        assert l == pytest.approx(_exact_lam(t0), rel=1e-6)
    assert len(theta0) >= 4 and theta0[-1][0] > 0.45
    # the branch's slope dlam/ds -> 0 at the switch (symmetric bifurcation)
    assert 0 < res.points[0].dlam_ds < 0.05
    # amplitude control: prescribe theta_0, solve for (theta, lam)
    amp = al.amplitude_continuation(pb, ell, [0.6, 0.3, 0.1])
    assert amp.ok and [p.s for p in amp.points] == [0.6, 0.3, 0.1]
    for p in amp.points:
        assert p.lam == pytest.approx(_exact_lam(p.s), rel=1e-6)
    assert ell.dot(w.vector) == pytest.approx(0.1, rel=1e-12)
    pb.destroy()


def test_switch_branch_retries_a_failed_first_correction_with_a_smaller_amplitude():
    """With two Newton iterations allowed, the first correction at theta_0 = 2.5 fails; the
    switch retries with 0.25 (SWITCH_RETRY_FACTOR 10), says so, and lands on the exact
    elastica."""
    from organoid.numerics import arclength as al
    from organoid.numerics import koiter as ko
    Pi, w, lam, lv, bcs, ell = _elastica()
    lam_c, phi, _ = _critical(Pi, w, lam, bcs)
    r = ko.koiter_coefficients(Pi, w, lam, lv, phi, bcs, normalise=ell)
    pb = al.ArclengthProblem(Pi, w, lam, lv, bcs, newton=al.BorderedNewtonOptions(max_it=2))
    said, first = [], []
    try:
        al.switch_branch(pb, r.phi, 2.5, koiter=r,
                         options=al.ArclengthOptions(ds=0.05, ds_max=0.2, max_steps=3),
                         log=said.append, monitors=[
                             lambda st: first.append((ell.dot(st.w.vector), st.lam))])
    finally:
        pb.destroy()
    assert any("first correction failed; amplitude 0.25" in m for m in said), said
    theta0, lam0 = first[0]
    assert theta0 == pytest.approx(0.25, rel=2e-2)
    assert lam0 == pytest.approx(_exact_lam(theta0), rel=1e-6)


def test_mixed_lagrangian_elastica_matches_single_field():
    from organoid.numerics import koiter as ko
    out = []
    for mixed in (False, True):
        Pi, w, lam, lv, bcs, ell = _elastica(mixed=mixed, degree=1, cells=24)
        lam_c, phi, rq = _critical(Pi, w, lam, bcs)
        r = ko.koiter_coefficients(Pi, w, lam, lv, phi, bcs, normalise=ell)
        out.append(r)
    single, mixed = out
    # P1: lam_c = pi^2 (1 + O(h^2)); the two discretisations are the same discrete problem
    assert single.lam_c == pytest.approx(math.pi ** 2, rel=2e-3)
    assert mixed.lam_c == pytest.approx(single.lam_c, rel=1e-9)
    assert mixed.kind == single.kind == ko.SUPERCRITICAL
    assert mixed.c == pytest.approx(single.c, rel=1e-7)
    assert mixed.b == pytest.approx(single.b, rel=1e-7)
    assert mixed.amplitude_coefficient == pytest.approx(single.amplitude_coefficient, rel=1e-7)
    assert single.b == pytest.approx(3 * math.pi ** 2 / 16, rel=5e-3)


def test_critical_point_as_arclength_event_then_koiter():
    """The trivial elastica branch (theta = 0) continued in lam by arclength, with the
    Rayleigh quotient of the Hessian's null-vector estimate (its eigenvalue of smallest
    magnitude) as a user event: the event is the critical load, its state feeds Koiter."""
    import dolfinx.fem as fem
    import dolfinx.fem.petsc as fem_petsc
    import ufl
    from organoid.numerics import arclength as al
    from organoid.numerics import koiter as ko
    Pi, w, lam, lv, bcs, ell = _elastica()
    a = fem.form(ufl.derivative(ufl.derivative(Pi, w), w))

    def smallest(state):
        A = fem_petsc.assemble_matrix(a, bcs=bcs)
        A.assemble()
        return ko.null_vector(A, bcs=bcs, template=w.vector, iterations=3)[1]

    found = []

    def at_event(ev, state):
        A = fem_petsc.assemble_matrix(a, bcs=bcs)
        A.assemble()
        phi, _ = ko.null_vector(A, bcs=bcs, template=w.vector)
        found.append(ko.koiter_coefficients(Pi, w, lam, lv, phi, bcs, normalise=ell))

    pb = al.ArclengthProblem(Pi, w, lam, lv, bcs)
    res = al.pseudo_arclength(pb, al.ArclengthOptions(ds=0.25, ds_max=0.5, lam_max=10.5),
                          events={"critical": smallest}, on_event=at_event)
    assert res.status == al.LAM_BOUND
    (ev,) = res.events_of("critical")
    assert ev.located and ev.direction == -1
    assert ev.lam == pytest.approx(math.pi ** 2, rel=1e-6)
    assert abs(ev.value) < 1e-9
    assert found and found[0].lam_c == ev.lam
    assert found[0].b == pytest.approx(3 * math.pi ** 2 / 16, rel=1e-5)
    assert res.folds == [] and all(p.iterations == 0 for p in res.points)  # R = 0 exactly
    pb.destroy()
