"""Pseudo-arclength continuation (organoid.numerics.arclength) on a toy with two folds.

Toy: Pi = int_0^1 1/2 w'^2 + w^4/4 - w^2/2 - lam w dx, P1 on 16 cells, natural BCs.  The
uniform w = c with c^3 - c = lam is an exact discrete equilibrium (R = int (c^3 - c - lam)
v = 0 for every v).  J = K + (3c^2 - 1) M is singular only when 3c^2 = 1 (the non-constant
modes have K-eigenvalues >= pi^2 > 1 on the unit interval): simple folds at
c = -+1/sqrt(3), lam = +-2/(3 sqrt 3) = +-0.38490017945975050.  From c = -1.5
(lam = -1.875) with increasing lam the branch passes lam = +0.3849 (fold 1, dlam/ds + -> -),
goes back to lam = -0.3849 (fold 2, - -> +), then up.
"""
import math

import numpy as np
import pytest

pytestmark = [pytest.mark.fem, pytest.mark.mpi]

LAM_FOLD = 2 / (3 * math.sqrt(3))


def _interval(comm, energy, w0, lam0, petsc_options=None, newton=None):
    """The ArclengthProblem of energy(w, lam) (a UFL form) for P1 on 16 cells of the unit
    interval from the uniform w = w0 at lam = lam0, and the mean of w."""
    import dolfinx
    import dolfinx.fem as fem
    import ufl
    from organoid.numerics import arclength as al
    mesh = dolfinx.mesh.create_unit_interval(comm, 16)
    V = fem.FunctionSpace(mesh, ("CG", 1))
    w = fem.Function(V)
    w.x.array[:] = w0
    lam = fem.Constant(mesh, lam0)
    lv = ufl.variable(lam)
    kw = {} if newton is None else {"newton": newton}
    pb = al.ArclengthProblem(energy(w, lv), w, lam, lv, [], lam_weight=17.0,
                             petsc_options=petsc_options, **kw)
    mean = fem.form(w * ufl.dx)
    return pb, (lambda: comm.allreduce(fem.assemble_scalar(mean)))


def _toy(comm, petsc_options=None, newton=None):
    import ufl
    dx = ufl.dx(metadata={"quadrature_degree": 4})
    return _interval(comm, lambda w, lv: (0.5 * w.dx(0) ** 2 + w ** 4 / 4 - w ** 2 / 2
                                          - lv * w) * dx,
                     -1.5, -1.875, petsc_options, newton)


def _run(comm, **kw):
    from organoid.numerics import arclength as al
    pb, mean = _toy(comm)
    seen = []
    opts = al.ArclengthOptions(ds=0.2, ds_max=1.0, lam_max=1.0)
    res = al.pseudo_arclength(pb, opts, monitors=[lambda st: seen.append((st.lam, mean()))],
                          on_event=lambda ev, st: seen.append(("event", ev.type, mean())),
                          **kw)
    return pb, mean, res, seen


def test_passes_both_folds_and_locates_them():
    from mpi4py import MPI

    from organoid.numerics import arclength as al
    pb, mean, res, seen = _run(MPI.COMM_WORLD)
    assert res.status == al.LAM_BOUND and res.ok and res.reason is None
    assert res.points[-1].lam > 1.0
    folds = res.folds
    assert len(folds) == 2
    assert [f.direction for f in folds] == [-1, +1]
    assert all(f.located for f in folds)
    assert abs(folds[0].lam - LAM_FOLD) < 1e-6 and abs(folds[1].lam + LAM_FOLD) < 1e-6
    assert abs(folds[0].dlam_ds) < 1e-8 and folds[0].s_bracket[0] <= folds[0].s
    # the state at the fold (on_event sees it; Event.w keeps a copy): c = -+1/sqrt(3)
    at_events = [x[2] for x in seen if x[0] == "event"]
    assert at_events[0] == pytest.approx(-1 / math.sqrt(3), abs=1e-5)
    assert at_events[1] == pytest.approx(1 / math.sqrt(3), abs=1e-5)
    assert folds[0].w.sum() / folds[0].w.getSize() == pytest.approx(-1 / math.sqrt(3),
                                                                     abs=1e-5)
    # every converged point is on the exact curve c^3 - c = lam; monitors saw every point
    pts = [x for x in seen if x[0] != "event"]
    assert len(pts) == len(res.points)
    for lam, c in pts:
        assert abs(c ** 3 - c - lam) < 1e-9
    # the branch really turned twice: lam increases up to the first fold, decreases between
    # the folds and increases after the second
    d = np.diff(res.lam)
    i1, i2 = folds[0].index, folds[1].index
    assert (d[:i1 - 1] > 0).all() and (d[i1:i2 - 1] < 0).all() and (d[i2:] > 0).all()
    assert i2 - i1 >= 3
    # step control: grew to ds_max, dlam/ds recorded
    assert max(p.ds for p in res.points) == pytest.approx(1.0)
    assert res.points[1].dlam_ds > 0
    pb.destroy()


def test_kept_factorisation_same_branch_fewer_factorisations():
    """The chord method (the default) and the Newton iterations preconditioned by the kept
    factorisation (fgmres) against Newton with a factorisation at every iteration: the same
    folds, every point on the exact curve, fewer factorisations; the preconditioned Newton
    takes the same steps in the same iteration counts."""
    from mpi4py import MPI

    from organoid.numerics import arclength as al
    runs = {}
    for name, petsc in (("newton", {"organoid_arclength_reuse_factor": "0"}),
                        ("chord", None),
                        ("krylov", {"organoid_arclength_ksp_type": "fgmres"})):
        pb, mean = _toy(MPI.COMM_WORLD, petsc_options=petsc)
        seen = []
        res = al.pseudo_arclength(pb, al.ArclengthOptions(ds=0.2, ds_max=1.0, lam_max=1.0),
                                  monitors=[lambda st: seen.append((st.lam, mean()))])
        assert res.status == al.LAM_BOUND and len(res.folds) == 2, name
        assert abs(res.folds[0].lam - LAM_FOLD) < 1e-6, name
        assert abs(res.folds[1].lam + LAM_FOLD) < 1e-6, name
        for lam, c in seen:
            assert abs(c ** 3 - c - lam) < 1e-9, name
        runs[name] = (res, pb.factorisations)
        pb.destroy()
    (newton, n_newton), (chord, n_chord), (krylov, n_krylov) = (
        runs[k] for k in ("newton", "chord", "krylov"))
    assert n_chord < n_newton and n_krylov < n_newton
    assert [p.iterations for p in krylov.points] == [p.iterations for p in newton.points]
    np.testing.assert_allclose(krylov.lam, newton.lam, rtol=0, atol=1e-10)


def test_symmetric_tangent_gives_the_branch_and_the_inertia_of_J():
    """The tangent from J's LDL^T (the default) against the bordered LU (tangent_ldlt
    false): the same branch and folds (not the same points: the corrector no longer starts
    from the tangent's LU, its iteration counts and so the step sizes differ); its pivot
    counts are J's inertia, known on the toy: one negative eigenvalue (the constant mode,
    3 c^2 - 1 < 0) between the folds, none outside;
    none kept after the state moves, nor with the bordered tangent."""
    from mpi4py import MPI

    from organoid.numerics import arclength as al
    runs = {}
    for name, petsc in (("ldlt", None), ("bordered", {"organoid_arclength_tangent_ldlt": "0"})):
        pb, mean = _toy(MPI.COMM_WORLD, petsc_options=petsc)
        seen = []
        res = al.pseudo_arclength(
            pb, al.ArclengthOptions(ds=0.2, ds_max=1.0, lam_max=1.0),
            monitors=[lambda st: seen.append((mean(), pb.jacobian_inertia(), st.lam))])
        assert res.status == al.LAM_BOUND and len(res.folds) == 2, name
        for c, _, lam in seen:
            assert abs(c ** 3 - c - lam) < 1e-9, name
        runs[name] = (res, seen)
        pb.set_state(None, pb.lam_value)
        assert pb.jacobian_inertia() is None
        pb.destroy()
    (ldlt, seen), (bordered, seen_b) = runs["ldlt"], runs["bordered"]
    np.testing.assert_allclose([f.lam for f in ldlt.folds], [f.lam for f in bordered.folds],
                               rtol=0, atol=1e-7)
    assert all(p is None for _, p, _ in seen_b)
    counted = [(c, p) for c, p, _ in seen if p is not None]
    assert len(counted) >= len(seen) - 2     # a null pivot only at a fold, if at all
    for c, (neg, zero, pos) in counted:
        assert zero == 0 and neg + pos == 17
        assert neg == (1 if 3 * c ** 2 < 1 else 0), c
    assert any(neg == 1 for _, (neg, _, _) in counted)


def test_parallel_matches_serial():
    from mpi4py import MPI
    world = MPI.COMM_WORLD
    if world.size == 1:
        pytest.skip("compares COMM_WORLD with COMM_SELF: run under mpirun -n 2")
    _, _, par, _ = _run(world)
    _, _, ser, _ = _run(MPI.COMM_SELF)
    assert len(par.points) == len(ser.points)
    assert np.allclose(par.lam, ser.lam, rtol=0, atol=1e-10)
    assert np.allclose([e.lam for e in par.events], [e.lam for e in ser.events], atol=1e-10)


def test_user_event_and_stop_predicate():
    from mpi4py import MPI

    from organoid.numerics import arclength as al
    pb, mean = _toy(MPI.COMM_WORLD)
    # observable minus threshold: mean(w) crosses 0 on the middle branch, at lam = 0
    res = al.pseudo_arclength(pb, al.ArclengthOptions(ds=0.3, ds_max=1.0, detect_folds=False),
                          events={"w_zero": lambda st: mean()},
                          stop=lambda st: mean() > 1.2)
    assert res.status == al.STOPPED
    assert mean() > 1.2 and res.folds == []
    (ev,) = res.events_of("w_zero")
    assert ev.direction == +1 and ev.located
    assert abs(ev.lam) < 1e-9 and abs(ev.value) < 1e-9
    pb.destroy()


def test_failure_halves_restores_and_reports_reason():
    from mpi4py import MPI

    from organoid.numerics import arclength as al
    pb, mean = _toy(MPI.COMM_WORLD, petsc_options={"organoid_arclength_snes_max_it": 0})
    logs = []
    res = al.pseudo_arclength(pb, al.ArclengthOptions(ds=0.2, ds_min=0.02, ds_max=0.2),
                          log=logs.append)
    # no Newton iteration allowed: every predictor (residual > atol) is rejected
    assert res.status == al.FAILED and not res.ok
    assert res.reason == "DIVERGED_MAX_IT"
    assert "ds_min" in res.message and any("halving" in m for m in logs)
    # the last converged state (the start, polished in 0 iterations) is restored
    assert pb.lam_value == res.points[-1].lam == -1.875
    assert mean() == pytest.approx(-1.5, abs=1e-12)
    with pytest.raises(al.ArclengthNewtonError) as info:
        pb.set_state(None, 0.0)
        pb.correct(None, 1.0, 0.0)
    assert info.value.reason == "DIVERGED_MAX_IT"
    assert pb.lam_value == 0.0 and mean() == pytest.approx(-1.5, abs=1e-12)   # restored
    pb.destroy()


def test_prefix_mumps_and_clean_options():
    from mpi4py import MPI
    from petsc4py import PETSc

    from organoid.numerics import arclength as al
    pb, _ = _toy(MPI.COMM_WORLD)
    assert pb.snes.getOptionsPrefix() == "organoid_arclength_"
    assert pb.B.getOptionsPrefix() == "organoid_arclength_"
    assert pb.ksp.getPC().getFactorSolverType() == "mumps"
    assert not [k for k in PETSc.Options().getAll() if k.startswith(pb.prefix)]
    n = pb.B.getSize()
    assert n[0] == n[1] == pb.A.getSize()[0] + 1
    pb.destroy()
    with pytest.raises(ValueError):
        al.ArclengthOptions(ds=1e-9, ds_min=1e-6)


def _jacobian_parity(magnitude: bool, flips: bool):
    """(-1)^n of J's negative pivots (the tangent's LDL^T: the same on the toy as the
    sign of det J), optionally with log |det J| and marked as flipping at folds."""
    def f(st):
        piv = st.problem.jacobian_inertia()
        return math.nan if piv is None else (1.0 if piv[0] % 2 == 0 else -1.0)
    if magnitude:
        f.magnitude = lambda st: st.problem.jacobian_log_determinant()
    f.flips_at_fold = flips
    return f


def test_parity_of_J_flips_at_the_folds_and_is_recorded_there():
    """On the toy J's negative count changes only at the folds (3 c^2 = 1).  Its parity as
    an event function marked flips_at_fold is recorded at each located fold, at the fold's
    own s, with no location of its own; unmarked, it is located on its own, to the
    tolerance of the fold, and with its log |det J| (a function through zero) in fewer
    trials than from its sign alone (bisection)."""
    from mpi4py import MPI

    from organoid.numerics import arclength as al
    opts = al.ArclengthOptions(ds=0.2, ds_max=1.0, lam_max=1.0, event_tol=1e-6)
    runs = {}
    for name, magnitude, flips in (("at_fold", True, True), ("det", True, False),
                                   ("sign", False, False)):
        pb, _ = _toy(MPI.COMM_WORLD)
        res = al.pseudo_arclength(pb, opts, events={"J": _jacobian_parity(magnitude, flips)})
        assert res.status == al.LAM_BOUND and len(res.folds) == 2, name
        js = res.events_of("J")
        assert len(js) == 2 and all(e.located for e in js), name
        for fold, ev in zip(res.folds, js):
            assert ev.index == fold.index, name
            assert abs(ev.lam - fold.lam) < 1e-6, name
        runs[name] = res
        pb.destroy()
    for fold, ev in zip(runs["at_fold"].folds, runs["at_fold"].events_of("J")):
        assert ev.s == fold.s and ev.lam == fold.lam and ev.iterations == 0
    # J's parity is + before fold 1 (no negative pivot), - between the folds
    assert [e.direction for e in runs["at_fold"].events_of("J")] == [-1, +1]
    det, sign = runs["det"].events_of("J"), runs["sign"].events_of("J")
    assert all(abs(a.s - b.s) < 2e-6 for a, b in zip(det, sign))
    assert sum(e.iterations for e in det) < sum(e.iterations for e in sign)


def test_brent_locates_a_root_without_evaluating_the_ends_again():
    """organoid.numerics.arclength.brent on f = (x - 0.3) exp(10 x), a root a secant on
    the bracket approaches slowly: within xtol, the ends never evaluated, the bracket kept
    around the root, and fewer evaluations than Illinois."""
    from organoid.numerics.arclength import brent, illinois
    calls = []

    def f(x):
        calls.append(x)
        return (x - 0.3) * math.exp(10 * x)
    fa, fb = f(0.0), f(1.0)
    calls.clear()
    x, fx, its, ok, (lo, hi) = brent(f, 0.0, fa, 1.0, fb, 1e-8, 60)
    assert ok and abs(x - 0.3) < 1e-8 and lo <= 0.3 <= hi and hi - lo < 1e-8
    assert 0.0 not in calls and 1.0 not in calls and its == len(calls)
    assert x == calls[-1] and fx == f(x)
    n_brent = len(calls)
    calls.clear()
    illinois(f, 0.0, fa, 1.0, fb, 1e-8, 60)
    assert n_brent < len(calls)


def test_two_crossings_in_one_step_are_split_and_both_located():
    """An event function that is the parity of a count, here the number of the levels
    lam = -1.0 and -0.97 that the toy's lam has passed (two crossings closer than a step):
    without its count the parity does not change across the step that holds both and
    nothing is found; with f.count the step is halved until they fall in steps of their
    own, and both are located at their levels."""
    from mpi4py import MPI

    from organoid.numerics import arclength as al
    levels = (-1.0, -0.97)

    def parity(st):
        return 1.0 if sum(st.lam > v for v in levels) % 2 == 0 else -1.0

    def counted(st):
        return sum(st.lam > v for v in levels)

    found = {}
    for name, count in (("plain", None), ("counted", counted)):
        def f(st):
            return parity(st)
        if count is not None:
            f.count = count
        pb, _ = _toy(MPI.COMM_WORLD)
        res = al.pseudo_arclength(pb, al.ArclengthOptions(ds=0.2, ds_max=1.0, lam_max=0.0,
                                                          event_tol=1e-8),
                                  events={"level": f})
        assert res.status == al.LAM_BOUND, name
        found[name] = res.events_of("level")
        pb.destroy()
    assert found["plain"] == []
    lams = sorted(e.lam for e in found["counted"])
    assert len(lams) == 2 and all(e.located for e in found["counted"])
    np.testing.assert_allclose(lams, levels, atol=1e-6)


def test_crossings_at_one_point_are_taken_in_one_step_after_max_splits():
    """Two crossings at the same lam (a double eigenvalue through zero, as symmetry makes
    them) cannot be split: halving only creeps up to them, every step stopping short and the
    next failing again.  After options.max_splits such splits, counted over the steps of the
    creep, the step is taken across both (as the docstring says), the run goes on to its
    bound, and the parity, unchanged across the step, locates nothing."""
    from mpi4py import MPI

    from organoid.numerics import arclength as al
    levels = (-0.95, -0.95)   # where the creep sets in (from the toy's start, ds = 0.2)

    def f(st):
        return 1.0 if sum(st.lam > v for v in levels) % 2 == 0 else -1.0
    f.count = lambda st: sum(st.lam > v for v in levels)
    pb, _ = _toy(MPI.COMM_WORLD)
    opts = al.ArclengthOptions(ds=0.2, ds_max=1.0, lam_max=0.0, event_tol=1e-8)
    res = al.pseudo_arclength(pb, opts, events={"level": f})
    assert res.status == al.LAM_BOUND, res.message
    assert res.events_of("level") == []
    counts = [f.count(p) for p in res.points]
    jumps = [b - a for a, b in zip(counts, counts[1:]) if b != a]
    assert jumps == [2]
    # the creep stops after max_splits splits: the points before the double crossing come
    # no nearer to it than the last split's halving allows
    before = max(p.lam for p in res.points if p.lam < -0.95)
    assert -0.95 - before > 1e-6
    pb.destroy()


def test_an_event_in_a_step_shorter_than_its_tolerance_is_recorded_at_the_step_end():
    """With the event tolerance above the step, Brent's method has nothing to do (the
    bracket is already within it) and solves no trial: the event is recorded at the
    bracket's end, whose state the problem is then made to hold, and the run goes on."""
    from mpi4py import MPI

    from organoid.numerics import arclength as al
    opts = al.ArclengthOptions(ds=0.2, ds_max=0.2, lam_max=1.0, event_tol=1.0)
    pb, _ = _toy(MPI.COMM_WORLD)
    res = al.pseudo_arclength(pb, opts, events={"J": _jacobian_parity(True, False)})
    assert res.status == al.LAM_BOUND and len(res.folds) == 2
    js = res.events_of("J")
    assert len(js) == 2
    for fold, ev in zip(res.folds, js):
        assert ev.iterations == 0 and abs(ev.s - fold.s) <= opts.ds_max
        assert math.isfinite(ev.lam) and abs(ev.lam - fold.lam) < 0.2
    pb.destroy()


def test_a_corner_of_the_path_is_stepped_across_and_recorded():
    """Pi = int 1/2 w'^2 + 1/2 w^2 + c/2 max(w, 0)^2 - lam w: C^1, its Hessian jumps at
    w = 0.  The uniform w = lam (lam < 0), lam / (1 + c) (lam > 0) is the path, with a
    corner at lam = 0 where its tangent turns by 45 - atan(1 / (1 + c)) degrees (in the
    (w, lam) plane: lam_weight = the dof count).  Every step across it turns by that much
    however short: with max_turn below it, halving alone ends at ds_min; the kink rule
    takes the step and records it, and the path beyond is exact."""
    import ufl
    from mpi4py import MPI

    from organoid.numerics import arclength as al
    c = 3.0
    corner = 45.0 - math.degrees(math.atan(1 / (1 + c)))

    def energy(w, lv):
        pos = ufl.conditional(ufl.gt(w, 0), w, 0)
        return (0.5 * w.dx(0) ** 2 + 0.5 * w ** 2 + 0.5 * c * pos ** 2 - lv * w) * ufl.dx

    def run(attempts):
        pb, mean = _interval(MPI.COMM_WORLD, energy, -0.5, -0.5)
        seen = []
        opts = al.ArclengthOptions(ds=0.05, ds_min=1e-6, ds_max=0.05, lam_max=0.5,
                                   max_turn=math.radians(corner / 2),
                                   kink_attempts=attempts)
        res = al.pseudo_arclength(pb, opts, monitors=[lambda st: seen.append((st.lam,
                                                                              mean()))])
        pb.destroy()
        return res, seen
    res, _ = run(0)
    assert res.status == al.FAILED and "TANGENT_TURNED" in res.message
    res, seen = run(6)
    assert res.status == al.LAM_BOUND and res.ok
    kinks = res.data["kinks"]
    assert len(kinks) == 1
    s, lam, turn = kinks[0]
    assert abs(lam) < 1e-3 and turn == pytest.approx(corner, abs=1.0)
    for lam, w in seen:
        assert w == pytest.approx(lam if lam < 0 else lam / (1 + c), abs=1e-9)


def test_a_corner_of_more_than_90_degrees_is_stepped_across_at_fixed_lam():
    """Two uniform fields w = (w0, w1): Pi = int 1/2 |w'|^2 + 1/2 w.A w + c/2 max(w0, 0)^2
    - lam b.w, C^1 with its Hessian jumping at w0 = 0.  The path is w = lam v1 (lam < 0),
    v1 = A^-1 b, and w = lam v2 (lam > 0), v2 = (A + c e0 e0^T)^-1 b; with A's coupling and
    b below, v1.v2 + 1 < 0 (per node, lam_weight = the node count): the tangent turns by more
    than 90 degrees.  The corrector's hyperplane beyond the corner then meets no solution and
    every step across it fails, creeping up to ds_min; the step at fixed lam crosses it, is
    recorded with its turn, and the path beyond is exact."""
    import dolfinx
    import dolfinx.fem as fem
    import ufl
    from mpi4py import MPI

    from organoid.numerics import arclength as al
    A = np.linalg.inv([[1.0, 0.9], [0.9, 1.0]])
    v1 = np.array([4.0, 2.0])
    b, c = A @ v1, 100.0
    v2 = np.linalg.solve(A + np.diag([c, 0.0]), b)
    corner = math.degrees(math.acos((v1 @ v2 + 1)
                                    / math.sqrt((v1 @ v1 + 1) * (v2 @ v2 + 1))))
    assert corner > 90

    def run(corner_steps):
        mesh = dolfinx.mesh.create_unit_interval(MPI.COMM_WORLD, 16)
        V = fem.VectorFunctionSpace(mesh, ("CG", 1), dim=2)
        w = fem.Function(V)
        w.x.array.reshape(-1, 2)[:] = -0.5 * v1
        lam = fem.Constant(mesh, -0.5)
        lv = ufl.variable(lam)
        pos = ufl.conditional(ufl.gt(w[0], 0), w[0], 0)
        energy = (0.5 * ufl.inner(w.dx(0), w.dx(0))
                  + 0.5 * ufl.dot(w, ufl.as_matrix(A.tolist()) * w) + 0.5 * c * pos ** 2
                  - lv * ufl.dot(ufl.as_vector(b.tolist()), w)) * ufl.dx
        pb = al.ArclengthProblem(energy, w, lam, lv, [], lam_weight=17.0)
        seen = []
        opts = al.ArclengthOptions(ds=0.5, ds_min=1e-6, ds_max=1.0, lam_max=0.5,
                                   corner_steps=corner_steps)
        first = fem.form(w[0] * ufl.dx)
        second = fem.form(w[1] * ufl.dx)

        def mean(f):
            return MPI.COMM_WORLD.allreduce(fem.assemble_scalar(f))
        res = al.pseudo_arclength(pb, opts, monitors=[
            lambda st: seen.append((st.lam, mean(first), mean(second)))])
        pb.destroy()
        return res, seen
    res, _ = run(0)
    assert res.status == al.FAILED and "DIVERGED" in res.message
    assert abs(float(res.message.split("lam = ")[1])) < 1e-3    # crept up to the corner
    res, seen = run(4)
    assert res.status == al.LAM_BOUND and res.ok and res.folds == []
    kinks = res.data["kinks"]
    assert len(kinks) == 1
    _, lam, turn = kinks[0]
    assert abs(lam) < 1e-3 and turn == pytest.approx(corner, abs=1.0)
    for lam, w0, w1 in seen:
        np.testing.assert_allclose([w0, w1], lam * (v1 if lam < 0 else v2), atol=1e-9)
    assert seen[-1][0] > 0.5


def test_a_turn_that_shrinks_with_the_step_is_no_corner():
    from organoid.numerics import arclength as al
    halving = [(0.1 / 2 ** k, 40.0 / 2 ** k) for k in range(8)]   # curvature: turn ~ h
    assert not al._is_kink(halving, 6)
    same = [(0.1 / 2 ** k, 31.0) for k in range(6)]
    assert al._is_kink(same, 6) and not al._is_kink(same[:5], 6)
    assert not al._is_kink([(0.1, 31.0)] * 6, 6)    # the same step: no shrinking
    assert not al._is_kink(same, 0)
