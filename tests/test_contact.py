"""Frictionless self-contact of the free boundary (organoid.fem.contact, the IPC Toolkit's
barrier): the distance diagnostic, the half domain's mirror pull-back against the full
closed polyline, the barrier's gradient and Hessian through the PETSc scatter against finite
differences, continuous collision detection, serial against 2 ranks, the FE problem with an
active barrier, and the command line without ipctk."""
import math
import sys

import numpy as np
import pytest

from organoid.fem.contact import min_segment_distance


def _need_ipctk():
    return pytest.importorskip("ipctk")


# ---- the distance diagnostic (numpy only) --------------------------------------------------
def test_min_segment_distance_known_answers():
    # a 1 x 0.3 rectangle: the two long sides are 0.3 apart, every other pair shares a vertex
    rect = np.array([[0, 0], [1, 0], [1, 0.3], [0, 0.3]], float)
    assert min_segment_distance(rect) == pytest.approx(0.3)
    # a bow tie crosses itself: distance 0
    bow = np.array([[0, 0], [1, 1], [1, 0], [0, 1]], float)
    assert min_segment_distance(bow) == 0.0
    # a regular 12-gon of radius 1: non-adjacent segments are at least the distance between
    # segments two apart, the chord gap: |v_{i+1} - v_{i+2}| (shared-vertex pairs excluded)
    t = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    ring = np.stack([np.cos(t), np.sin(t)], axis=1)
    side = np.linalg.norm(ring[1] - ring[0])
    assert min_segment_distance(ring) == pytest.approx(side)


# ---- synthetic free boundaries ------------------------------------------------------------
def _furrow_half(n=61, depth=0.55, width=0.12):
    """A half boundary on (0, pi) with a deep narrow furrow at the axis theta = pi, whose
    walls come close to their mirror images."""
    from organoid.fem.contact import FreeBoundary
    theta = np.linspace(0, np.pi, n)
    r = 1 - depth * np.exp(-((theta - np.pi) / width) ** 2)
    base = np.stack([r * np.cos(theta), r * np.sin(theta)], axis=1)
    base[-1, 1] = base[0, 1] = 0.0
    dofs = np.arange(2 * n, dtype=np.int64).reshape(n, 2)
    return FreeBoundary(theta, base, dofs, half=True)


def _full_of(half):
    """The same curve as one closed polyline of a full disk (explicit mirror image)."""
    from organoid.fem.contact import FreeBoundary
    v = np.vstack([half.base, half.base[-2:0:-1] * [1.0, -1.0]])
    n = len(v)
    return FreeBoundary(np.arange(n, dtype=float), v,
                        np.arange(2 * n, dtype=np.int64).reshape(n, 2), half=False)


def _mirror_z(z, odd=False):
    u = z.reshape(-1, 2)
    m = u[-2:0:-1] * ([-1.0, 1.0] if odd else [1.0, -1.0])
    return np.vstack([u, m]).reshape(-1)


def test_half_domain_mirror_pullback_equals_the_full_polyline():
    _need_ipctk()
    from organoid.fem.contact import ContactBarrier
    half = _furrow_half()
    full = _full_of(half)
    dhat, kappa = 0.08, 10.0
    bh = ContactBarrier(half, dhat, kappa)
    bf = ContactBarrier(full, dhat, kappa)
    rng = np.random.default_rng(1)
    z = 1e-3 * rng.standard_normal(2 * half.n)
    z[1] = z[-1] = 0.0                      # the axis nodes stay on the axis
    zf = _mirror_z(z)
    assert bh.pairs(z) > 0                  # the furrow walls feel their mirror images
    # each contact is met twice in the closed polyline: the half domain has half the energy
    assert bh.energy(z) == pytest.approx(0.5 * bf.energy(zf), rel=1e-12)
    # gradient: a symmetric variation dz of the half is the variation mirror(dz) of the full
    dz = rng.standard_normal(2 * half.n)
    dz[1] = dz[-1] = 0.0
    assert bh.gradient(z) @ dz == pytest.approx(0.5 * bf.gradient(zf) @ _mirror_z(dz), rel=1e-10)
    # Hessians of both sectors against second differences of the full energy along the
    # even and odd mirror images of a perturbation
    h = 1e-5
    for sector, odd in (("symmetric", False), ("antisymmetric", True)):
        d = rng.standard_normal(2 * half.n)
        if odd:
            d[0] = d[-2] = 0.0              # odd perturbations: u_x = 0 on the axis
        else:
            d[1] = d[-1] = 0.0
        df = _mirror_z(d, odd)
        fd = (bf.energy(zf + h * df) - 2 * bf.energy(zf) + bf.energy(zf - h * df)) / h**2
        H = bh.for_sector(sector).hessian(z)
        assert d @ (H @ d) == pytest.approx(0.5 * fd, rel=1e-4)


def _polygon(points):
    from organoid.fem.contact import FreeBoundary
    v = np.asarray(points, float)
    n = len(v)
    return FreeBoundary(np.arange(n, dtype=float), v,
                        np.arange(2 * n, dtype=np.int64).reshape(n, 2), half=False)


# a closed polygon whose node 0 sits 0.05 above its convex corner, node 5 at the origin
# (both of the corner's edges point away below it); shifted right, node 0 lies over the
# interior of the corner's right edge instead
_CORNER = [(0, 0.05), (0, 1), (2, 1), (2, -2), (1, -1), (0, 0), (-1, -1), (-2, -2),
           (-2, 1), (-0.3, 1)]


def test_clamped_corners_drop_the_vertex_concavity_only():
    """A point over a polyline vertex sees its circular distance field: the raw barrier
    Hessian is negative along the tangent (2 kappa w b'(d^2) < 0, module docstring
    "Corners"); clamped, the vertex-vertex pair's Hessian is positive semidefinite, its
    normal stiffness unchanged.  Over an edge's interior there is no vertex pair and both
    Hessians are the same matrix."""
    _need_ipctk()
    from organoid.fem.contact import ContactBarrier
    dhat, kappa = 0.1, 1.0
    corner = _polygon(_CORNER)
    raw = ContactBarrier(corner, dhat, kappa)
    clamped = raw.for_sector("symmetric", corners="clamped")
    z = np.zeros(2 * corner.n)
    assert raw.corner_pairs(z) > 0 and raw.pairs(z) == raw.corner_pairs(z)
    H, Hc = raw.hessian(z).toarray(), clamped.hessian(z).toarray()
    tangent = np.zeros(2 * corner.n)
    tangent[0] = 1.0                         # node 0 along x, across the vertex's normal
    normal = np.zeros(2 * corner.n)
    normal[1] = 1.0                          # node 0 along y, towards the vertex
    assert tangent @ H @ tangent < 0
    assert np.linalg.eigvalsh(H)[0] < 0
    assert np.linalg.eigvalsh(Hc)[0] >= -1e-10 * np.abs(Hc).max()
    assert normal @ Hc @ normal == pytest.approx(normal @ H @ normal, rel=1e-10)
    assert normal @ H @ normal > 0
    # the energy and its gradient are the barrier's whatever the corners' Hessian
    assert clamped.energy(z) == raw.energy(z)
    assert np.array_equal(clamped.gradient(z), raw.gradient(z))
    edge = _polygon([(0.5, -0.45)] + _CORNER[1:])   # 0.035 over the right edge's interior
    raw_e = ContactBarrier(edge, dhat, kappa)
    z = np.zeros(2 * edge.n)
    assert raw_e.pairs(z) > 0 and raw_e.corner_pairs(z) == 0
    assert np.array_equal(raw_e.hessian(z).toarray(),
                          raw_e.for_sector("symmetric", "clamped").hessian(z).toarray())


def test_ccd_cuts_a_move_through_the_mirror_image():
    _need_ipctk()
    from organoid.fem.contact import ContactBarrier
    half = _furrow_half()
    b = ContactBarrier(half, 0.02, 10.0)
    z = np.zeros(2 * half.n)
    # pull every node of the furrow wall down through the axis (y -> y - 0.2)
    dz = np.zeros_like(z)
    near = np.nonzero((half.theta > np.pi - 0.4) & (half.theta < np.pi))[0]
    dz[2 * near + 1] = -0.2
    v_end = half.closed(half.positions(z + dz))
    assert min_segment_distance(v_end) == 0.0           # the full move crosses
    t = b.max_step(z, dz)
    assert 0 < t < 1
    v_cut = half.closed(half.positions(z + 0.9 * t * dz))
    assert min_segment_distance(v_cut) > 0.0             # the cut one does not
    assert b.max_step(z, 0.1 * t * dz) == 1.0            # a short move is not limited


def test_ccd_cuts_a_step_longer_than_the_body_to_a_safe_one():
    """A step moving the vertices by far more than MAX_SWEEP (a Newton update from a nearly
    singular Jacobian): its path is cut to MAX_SWEEP before the collision detection, and
    the step returned is safe on the whole path; a step within MAX_SWEEP is the full
    path's fraction, as the cut one's is where they meet."""
    _need_ipctk()
    from organoid.fem.contact import MAX_SWEEP, ContactBarrier
    half = _furrow_half()
    b = ContactBarrier(half, 0.02, 10.0)
    z = np.zeros(2 * half.n)
    rng = np.random.default_rng(0)
    wild = 1e5 * rng.standard_normal(z.size)           # every vertex swept far and wide
    t = b.max_step(z, wild)
    move = np.linalg.norm(half.closed(half.positions(z + wild))
                          - half.closed(half.positions(z)), axis=1).max()
    assert 0 < t <= MAX_SWEEP / move
    for s in np.linspace(0.0, t, 9):                   # no crossing along the cut path
        assert min_segment_distance(half.closed(half.positions(z + s * wild))) > 0.0
    # a rigid translation along the axis never collides: its step is the cut itself
    slide = np.zeros_like(z)
    slide[0::2] = 1e5
    assert b.max_step(z, slide) == pytest.approx(MAX_SWEEP / 1e5, rel=1e-12)
    # through the mirror image, with the path within MAX_SWEEP: unchanged by the cut
    near = np.nonzero((half.theta > np.pi - 0.4) & (half.theta < np.pi))[0]
    dz = np.zeros_like(z)
    dz[2 * near + 1] = -0.2
    t0 = b.max_step(z, dz)
    assert 0 < t0 < 1
    # 10 dz sweeps 2 > MAX_SWEEP: the cut path is 5 dz; equal to the CCD's tolerance
    assert b.max_step(z, 10.0 * dz) == pytest.approx(t0 / 10.0, rel=1e-4)


# ---- the FE problem ---------------------------------------------------------------------
def _problem(comm=None, dhat=0.1, g=1.5, corners="raw", samples=2):
    from organoid.fem.contact import ContactParams
    from organoid.fem.mesh import build_mesh
    from organoid.fem.problem import OrganoidProblem
    from organoid.params import Params
    om = build_mesh(0.9, "coarse", "polar", comm=comm)
    pr = OrganoidProblem(Params(alpha_R=0.9, alpha_gamma=0.0), om,
                         contact=ContactParams(dhat, corners=corners, samples=samples))
    pr.set_radial(g)
    return pr


def _barrier_alone(pr):
    """(Terms, x, gradient Vec, Hessian Mat) of the problem's barrier alone at its state
    (no Dirichlet rows: the whole block)."""
    from organoid.numerics.terms import Terms
    T = Terms(pr.terms(), pr.comm)
    x = pr.vector()
    b = x.duplicate()
    b.set(0.0)
    T.add_gradient(x, b)
    A = T.create_matrix(pr.newton().a)
    A.zeroEntries()
    A.assemble()
    T.add_hessian(x, A)
    return T, x, b, A


@pytest.mark.fem
@pytest.mark.mpi
@pytest.mark.parametrize("samples", [2, 4])
def test_barrier_gradient_and_hessian_through_the_petsc_scatter(samples):
    """dhat larger than the node spacing: pairs of near neighbours along the circle are
    active, the barrier is smooth there; its scattered gradient and Hessian against central
    differences of its energy (PETSc vectors, any number of ranks), on the polyline of the
    nodes and on the one of 4 points per quadratic edge (pulled back through the P2
    interpolant)."""
    _need_ipctk()
    pr = _problem(samples=samples)
    assert pr.contact.boundary.samples == samples
    assert pr.observables().contact_pairs() > 0
    T, x, b, A = _barrier_alone(pr)
    d = x.duplicate()
    rng = np.random.default_rng(3)  # the same direction on every rank
    r0, r1 = d.getOwnershipRange()
    d.setArray(rng.standard_normal(pr.n_dofs)[r0:r1])
    h = 1e-6
    xp, xm = x.copy(), x.copy()
    xp.axpy(h, d)
    xm.axpy(-h, d)
    fd = (T.energy(xp) - T.energy(xm)) / (2 * h)
    assert b.dot(d) == pytest.approx(fd, rel=1e-6)
    gp, gm = b.duplicate(), b.duplicate()
    for v, y in ((gp, xp), (gm, xm)):
        v.set(0.0)
        T.add_gradient(y, v)
    fdh = gp.copy()
    fdh.axpy(-1.0, gm)
    fdh.scale(1 / (2 * h))
    Ad = A.createVecLeft()
    A.mult(d, Ad)
    fdh.axpy(-1.0, Ad)
    assert fdh.norm() <= 1e-5 * Ad.norm()


@pytest.mark.fem
@pytest.mark.mpi
def test_min_distance_is_measured_on_the_sampled_polyline():
    """With 4 samples per quadratic edge the observables measure the polyline the barrier
    keeps apart: min_distance is the barrier polyline's, shorter than the node polyline's
    (its neighbours but one lie closer along the circle), and self_contact is its
    crossing."""
    _need_ipctk()
    from organoid.fem.contact import min_segment_distance
    pr = _problem(samples=4)
    ev = pr.observables()
    obs = ev.evaluate(1.5)
    sampled = min_segment_distance(np.asarray(pr.contact.vertices(ev._barrier_dofs())))
    nodes = min_segment_distance(ev.closed_free_boundary(ev.curves()))
    assert obs.min_distance == pytest.approx(sampled, rel=1e-14)
    assert 0 < obs.min_distance < 0.75 * nodes and obs.self_contact == 0
    assert _problem(samples=2).observables().evaluate(1.5).min_distance == pytest.approx(
        nodes, rel=1e-12)


@pytest.mark.fem
@pytest.mark.mpi
def test_two_ranks_give_the_serial_numbers():
    """The distributed barrier (gathered dofs, values added once by rank 0) against the same
    problem built on one process (on every rank): energy, gradient and Hessian norms (norms
    do not depend on the dof numbering)."""
    _need_ipctk()
    from mpi4py import MPI

    def numbers(comm):
        pr = _problem(comm)
        T, x, b, A = _barrier_alone(pr)
        return T.energy(x), b.norm(), A.norm(MPI_NORM), pr.observables().contact_pairs()
    from petsc4py import PETSc
    MPI_NORM = PETSc.NormType.FROBENIUS
    par = numbers(MPI.COMM_WORLD)
    ser = numbers(MPI.COMM_SELF)
    assert par[3] == ser[3]
    for a, s in zip(par[:3], ser[:3]):
        assert a == pytest.approx(s, rel=1e-12)


@pytest.mark.fem
def test_newton_and_stability_with_an_active_barrier():
    """The FE problem with an active barrier (dhat above the node spacing): Newton converges
    (the coupled block preallocated, MUMPS), the free boundary does not cross itself, and
    the stability Hessian is Newton's Jacobian, barrier included."""
    _need_ipctk()
    from petsc4py import PETSc
    pr = _problem(g=1.3)
    solver = pr.newton()
    try:
        solver.solve()
        J = solver.hessian().copy()
    finally:
        solver.destroy()
    obs = pr.observables().evaluate(1.3)
    assert obs.contact_pairs > 0 and obs.self_contact == 0 and obs.min_distance > 0
    fro = PETSc.NormType.FROBENIUS
    st = pr.stability()
    H = st.hessian()
    D = H.copy()
    D.axpy(-1.0, J)
    assert D.norm(fro) <= 1e-12 * J.norm(fro)
    plain = pr.stability()
    plain.terms = type(plain.terms)(())
    D = plain.hessian().copy()
    D.axpy(-1.0, J)
    assert D.norm(fro) > 1e-6 * J.norm(fro)      # the barrier is in it
    assert st.inertia().negative >= 0
    # the corners clamped: the Hessian differs from J where vertex-vertex pairs are active
    # and has no more negative pivots (the clamp only adds a semidefinite part)
    clamped = pr.stability(corners="clamped")
    D = clamped.hessian().copy()
    D.axpy(-1.0, J)
    corner = pr.corner_pairs()
    assert (D.norm(fro) > 1e-9 * J.norm(fro)) == (corner > 0)
    assert clamped.inertia().negative <= st.inertia().negative
    row = pr.state_stability().at("the state")
    assert row["corner_directions"] == row["negative_directions"] - (
        clamped.inertia().unstable + pr.stability(sector="antisymmetric",
                                                  corners="clamped").inertia().unstable
        if row["negative_directions"] > 0 and corner > 0 else row["negative_directions"])
    for obj in (st, plain, clamped):
        obj.destroy()


@pytest.mark.fem
def test_the_clamped_verdict_does_not_count_the_corners():
    """With dhat above the node spacing every boundary node feels a neighbouring vertex:
    the raw Hessian is unstable in directions that the corners alone make.  The verdict
    with the corners clamped counts the raw count minus those, and both rows name the
    same corner_directions; Newton's state is the same."""
    _need_ipctk()
    rows = {}
    for corners in ("raw", "clamped"):
        pr = _problem(g=1.3, corners=corners)
        solver = pr.newton()
        try:
            solver.solve()
        finally:
            solver.destroy()
        assert pr.contact.describe()["corners"] == corners
        ss = pr.state_stability()
        rows[corners] = (ss.at("the state"), pr.vector().copy())
        ss.destroy()
    raw, clamped = rows["raw"][0], rows["clamped"][0]
    assert raw["corner_directions"] > 0
    assert clamped["corner_directions"] == raw["corner_directions"]
    assert clamped["negative_directions"] == (raw["negative_directions"]
                                              - raw["corner_directions"])
    d = rows["raw"][1].copy()
    d.axpy(-1.0, rows["clamped"][1])
    assert d.norm() <= 1e-12 * rows["raw"][1].norm()


def test_contact_corners_are_validated():
    from organoid.fem.contact import ContactParams
    from organoid.params import ParameterError
    with pytest.raises(ParameterError, match="corners"):
        ContactParams(corners="smooth")
    assert ContactParams(corners="clamped").corners == "clamped"


@pytest.mark.fem
def test_free_boundary_nodes_in_angular_order_on_the_circle():
    _need_ipctk()
    pr = _problem(g=1.2)
    fb = pr.contact.boundary
    assert np.all(np.diff(fb.theta) > 0)
    assert np.allclose(np.linalg.norm(fb.base, axis=1), 1.0)
    assert fb.half and fb.n == 2 * pr.probe.boundary_cells + 1
    d = pr.contact.describe()
    assert d["dhat"] == 0.1 and d["kappa"] == pytest.approx(1 / 0.1**3)


@pytest.mark.fem
@pytest.mark.mpi
def test_the_full_disks_free_boundary_has_every_node_of_the_circle():
    """On the full disk the glued seam's edge has its midpoint too (its true coordinate,
    not the seam cell's mesh one, which would fall on another node): 2 nodes per cell
    around the circle, equally spaced, each with its own dofs; and 4 samples per quadratic
    edge close the loop across the seam on the unit circle."""
    from organoid.fem.contact import free_boundary
    from organoid.fem.mesh import build_mesh, theta_cells
    from organoid.fem.problem import OrganoidProblem
    from organoid.params import Params
    om = build_mesh(0.8, "coarse", "polar", domain="disk", resolve_mode=3)
    pr = OrganoidProblem(Params(alpha_R=0.8, alpha_gamma=0.0), om)
    fb = free_boundary(pr)
    cells = theta_cells("coarse", 3, full=True)
    assert not fb.half and fb.n == 2 * cells
    assert np.allclose(np.diff(fb.theta), np.pi / cells)
    assert len(np.unique(fb.dofs)) == fb.dofs.size
    s = fb.sampled(4)
    assert s.n == 4 * cells and np.allclose(np.diff(s.theta), np.pi / (2 * cells))
    assert np.allclose(np.linalg.norm(s.base, axis=1), 1.0)


def test_default_parameters_follow_the_mesh():
    from organoid.fem.contact import DHAT_FRACTION, KAPPA_FACTOR, ContactParams
    from organoid.params import ParameterError
    dhat, kappa = ContactParams().resolve(0.04)
    assert dhat == pytest.approx(DHAT_FRACTION * 0.04)
    assert kappa == pytest.approx(KAPPA_FACTOR / dhat**3)
    for bad in (0, -1, math.inf, math.nan, "x"):
        with pytest.raises(ParameterError):
            ContactParams(dhat=bad)


# ---- the command line without ipctk -------------------------------------------------------
@pytest.mark.parametrize("argv", [
    ["postbuckle", "--alpha-R", "0.9", "--alpha-gamma", "0", "--g-max", "1.9",
     "--resolution", "coarse", "--contact", "ipc"],
    ["relax", "--alpha-R", "0.9", "--alpha-gamma", "0", "--g", "1.78", "--switch",
     "--resolution", "coarse", "--contact", "ipc"],
])
def test_contact_ipc_without_ipctk_is_one_line_and_exit_2(argv, monkeypatch, tmp_path, capsys):
    from organoid.cli import main
    monkeypatch.setitem(sys.modules, "ipctk", None)   # import ipctk raises ImportError
    rc = main([*argv, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and "ipctk" in err[0] and "Traceback" not in err[0]
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("extra", [["--contact-dhat", "0.01"], ["--contact-corners", "clamped"],
                                   ["--contact-samples", "4"]])
def test_barrier_parameters_need_contact_ipc(extra, tmp_path, capsys):
    from organoid.cli import main
    for cmd in (["relax", "--g", "1.78", "--switch"], ["postbuckle", "--g-max", "1.9"]):
        rc = main([*cmd, "--alpha-R", "0.9", "--alpha-gamma", "0", "--resolution", "coarse",
                   *extra, "--out", str(tmp_path / "o")])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1 and "--contact ipc" in err[0], err
        assert not (tmp_path / "o").exists()


# ---- through contact at (0.9, 0) ----------------------------------------------------------
@pytest.mark.fem
@pytest.mark.slow
def test_relax_at_0_9_0_goes_through_contact_to_a_stable_state(tmp_path):
    """relax --switch at g = 1.78 (coarse), where the descent without contact mechanics stops
    at contact: with the barrier it lands on a stable state with active contact pairs, and
    no accepted state crosses itself."""
    _need_ipctk()
    import csv
    import json
    from organoid.cli import main
    out = tmp_path / "r"
    rc = main(["relax", "--alpha-R", "0.9", "--alpha-gamma", "0", "--g", "1.78", "--switch",
               "--resolution", "coarse", "--contact", "ipc", "--no-progress", "--out", str(out)])
    assert rc == 0
    rows = list(csv.DictReader(open(out / "observables.csv")))
    assert all(r["self_contact"] == "0" and float(r["min_distance"]) > 0 for r in rows)
    assert all(not float(r["contact_gap"]) < 0 for r in rows)
    info = json.loads((out / "run.json").read_text())
    assert info["final"]["stable"] and info["final"]["contact_pairs"] > 0
    assert info["contact_barrier"]["type"] == "ipc"


@pytest.mark.fem
@pytest.mark.slow
def test_switched_branch_at_0_9_0_runs_through_contact(tmp_path):
    """postbuckle --switch at (0.9, 0), coarse: the localised branch that ends at
    self-contact without contact mechanics goes on with the barrier, its furrow walls in
    contact (active pairs), no accepted state crossing itself."""
    _need_ipctk()
    import csv
    from organoid.cli import main
    out = tmp_path / "b"
    rc = main(["postbuckle", "--alpha-R", "0.9", "--alpha-gamma", "0", "--g-max", "1.9",
               "--switch", "--continuation", "arclength", "--resolution", "coarse",
               "--contact", "ipc", "--max-steps", "250", "--stop-delta-r", "0.25",
               "--no-progress", "--out", str(out)])
    assert rc == 0
    rows = list(csv.DictReader(open(out / "observables.csv")))
    assert all(r["self_contact"] == "0" and float(r["min_distance"]) > 0 for r in rows)
    touching = [r for r in rows if int(r["contact_pairs"]) > 0]
    assert touching and float(rows[-1]["delta_r"]) >= 0.25


@pytest.mark.parametrize("extra,flag", [(["--contact-dhat", "-1"], "--contact-dhat"),
                                        (["--contact-kappa", "nan"], "--contact-kappa")])
def test_bad_barrier_parameters_one_line_exit_2(extra, flag, tmp_path, capsys):
    _need_ipctk()
    from organoid.cli import main
    for cmd in (["relax", "--g", "1.78", "--switch"], ["postbuckle", "--g-max", "1.9"]):
        rc = main([*cmd, "--alpha-R", "0.9", "--alpha-gamma", "0", "--resolution", "coarse",
                   "--contact", "ipc", *extra, "--out", str(tmp_path / "o")])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1 and flag in err[0], err


def test_the_barrier_is_summed_on_one_thread():
    """import_ipctk sets the IPC Toolkit's thread pool to one thread, so that the barrier's
    sums over the pairs are added in one order: the same bits on every evaluation."""
    ipctk = _need_ipctk()
    from organoid.fem.contact import import_ipctk
    ipctk.set_num_threads(2)
    assert import_ipctk().get_num_threads() == 1
    # many pairs of a polyline folded onto itself within the barrier distance
    n = 400
    s = np.linspace(0.0, 1.0, n)
    V = np.concatenate([np.stack([s, np.zeros(n)], 1), np.stack([s[::-1], 1e-3 + 0 * s], 1)])
    E = np.stack([np.arange(2 * n), (np.arange(2 * n) + 1) % (2 * n)], 1).astype(np.int32)
    mesh = ipctk.CollisionMesh(np.asfortranarray(V), np.asfortranarray(E))
    c = ipctk.NormalCollisions()
    c.build(mesh, V, 2e-3)
    B = ipctk.BarrierPotential(2e-3, 1.0)
    g = [B.gradient(c, mesh, V) for _ in range(5)]
    assert len(c) > 100 and all(np.array_equal(g[0], x) for x in g[1:])
