"""The barrier's polyline through k points of every quadratic edge of the free boundary
(organoid.fem.contact FreeBoundary.sampled, ContactParams.samples), against known answers:
the points are the P2 interpolant of the edge's three nodes (exact for a quadratic
displacement; on the unit circle for the reference arc of the computational rectangle), the
pull-back is the linear map that gives them, and two quadratic edges that cross between
nodes the node polyline keeps apart are seen to cross."""
import numpy as np
import pytest

from organoid.fem.contact import FreeBoundary, min_segment_distance


def _line(p=9, computational=False):
    """Nodes vertex, midpoint, vertex, ... on a straight mesh edge from x = 0 to 1 (an open
    boundary: half, without its mirror image's use here)."""
    xi = np.stack([np.linspace(0.0, 1.0, p), np.zeros(p)])
    if computational:   # R = 1, Theta from 0 to pi
        xi = np.stack([np.ones(p), np.linspace(0.0, np.pi, p)])
    from organoid.fem.mesh import reference_cartesian, reference_polar
    base = reference_cartesian(xi, computational)
    _, theta = reference_polar(xi, computational)
    return FreeBoundary(np.asarray(theta, float), base, np.arange(2 * p).reshape(-1, 2), True,
                        xi, computational)


def test_two_samples_are_the_nodes():
    fb = _line()
    assert fb.sampled(2) is fb and fb.weights is None
    s = fb.sampled(4)
    assert s.sampled(4) is s
    with pytest.raises(ValueError, match="sampled already"):
        s.sampled(8)


@pytest.mark.parametrize("k", [4, 8])
def test_the_samples_interpolate_a_quadratic_displacement_exactly(k):
    """u = (0, x^2 - x) is quadratic along the edge: its P2 interpolant is itself, so every
    sample lies on y = x^2 - x (the chords of the node polyline do not)."""
    fb = _line()
    x = fb.base[:, 0]
    z = np.stack([np.zeros_like(x), x**2 - x], axis=1).reshape(-1)
    s = fb.sampled(k)
    v = s.positions(z)
    assert s.n == (fb.n - 1) // 2 * k + 1 and s.samples == k
    assert np.allclose(v[:, 1], v[:, 0] ** 2 - v[:, 0], atol=1e-14)
    assert np.allclose(v[::k // 2], fb.positions(z), atol=1e-15)   # the nodes among them
    # the node polyline's chord midpoints lie above the parabola, by h^2 / 4 (h = 1/8)
    mid = 0.5 * (fb.positions(z)[:-1] + fb.positions(z)[1:])
    assert np.allclose(mid[:, 1] - (mid[:, 0] ** 2 - mid[:, 0]), (1 / 8) ** 2 / 4)


def test_the_reference_samples_of_the_rectangle_lie_on_the_circle():
    fb = _line(computational=True)
    s = fb.sampled(4)
    assert np.allclose(np.linalg.norm(s.base, axis=1), 1.0, atol=1e-14)
    assert np.all(np.diff(s.theta) > 0) and s.theta[0] == 0.0 and s.theta[-1] == np.pi


def test_the_pullback_gives_the_sampled_polyline_and_its_mirror_image():
    fb = _line(computational=True)
    s = fb.sampled(4)
    rng = np.random.default_rng(0)
    z = 0.01 * rng.standard_normal(2 * fb.n)
    V = s.closed(s.positions(z))
    V0 = s.closed(s.base)
    assert np.allclose((s.pullback() @ z).reshape(-1, 2), V - V0, atol=1e-15)
    # odd: the mirrored vertices' displacement -(x, -y) of the original's
    odd = (s.pullback(odd=True) @ z).reshape(-1, 2)
    n = s.n
    assert np.allclose(odd[:n], (V - V0)[:n])
    assert np.allclose(odd[n:], -(V - V0)[n:])


def _crossing():
    """A closed loop of 12 nodes (vertex, midpoint, ...; Cartesian mesh coordinates): the
    bottom edge from (0, 0) to (2, 0) with its midpoint pushed up by d, so that its quadratic
    is at 0.75 d at x = 0.5 while the node polyline's chord is at 0.5 d; and a vertex of the
    top wall pushed down to (0.5, 0.6 d), between the two."""
    X = np.array([[0, 0], [1, 0], [2, 0], [2, 0.5], [2, 1], [1.5, 1], [1, 1], [0.75, 1],
                  [0.5, 1], [0.25, 1], [0, 1], [0, 0.5]], float)
    d = 0.8
    U = np.zeros_like(X)
    U[1] = [0.0, d]
    U[8] = [0.0, -1.0 + 0.6 * d]
    fb = FreeBoundary(np.arange(len(X), dtype=float), X.copy(),
                      np.arange(2 * len(X)).reshape(-1, 2), False, X.T.copy(), False)
    return fb, U.reshape(-1), d


def test_quadratic_edges_that_cross_between_nodes_the_polyline_keeps_apart():
    fb, z, d = _crossing()
    nodes = fb.closed(fb.positions(z))
    assert min_segment_distance(nodes) > 0.05          # the node polyline: apart
    for k in (4, 8):
        s = fb.sampled(k)
        assert s.n == 6 * k
        assert min_segment_distance(s.closed(s.positions(z))) == 0.0   # the edges: cross
    # the quarter point of the bottom edge is the quadratic's 0.75 d
    s = fb.sampled(4)
    assert s.positions(z)[1] == pytest.approx([0.5, 0.75 * d])


def test_nodes_out_of_vertex_midpoint_order_are_refused():
    fb, _, _ = _crossing()
    xi = fb.xi.copy()
    xi[:, 1] += 0.1   # the first midpoint off its edge's middle
    bad = FreeBoundary(fb.theta, fb.base, fb.dofs, False, xi, False)
    with pytest.raises(ValueError, match="vertex, midpoint"):
        bad.sampled(4)


def test_samples_are_validated():
    from organoid.fem.contact import SAMPLES, ContactParams
    from organoid.params import ParameterError
    assert ContactParams(samples=4).samples == 4 and 2 in SAMPLES
    with pytest.raises(ParameterError, match="samples"):
        ContactParams(samples=3)


def test_the_committed_runs_use_the_node_polyline():
    """docs/theory/contact.md says the committed runs' barrier is on the node polyline but
    for paper/run_beyond.py's SNAP_SAMPLES cases and their landing cases, the
    SNAP_SAMPLED_ONLY snaps and the RELAX_CASES relaxations: every run.json with an IPC
    barrier records no other `samples`, and those cases their own (the --contact-samples of
    their command)."""
    import json
    import pathlib
    import sys
    root = pathlib.Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(root / "paper"))
    import run_beyond as rb
    text = (root / "docs" / "theory" / "contact.md").read_text()
    assert "The committed runs use the node polyline" in text and "SNAP_SAMPLES" in text
    seen = {}
    for p in (root / "paper" / "figures").rglob("run.json"):
        barrier = json.loads(p.read_text()).get("contact_barrier")
        if barrier:
            seen[p.parent.name] = barrier.get("samples", 2)
    assert seen and rb.SNAP_SAMPLES
    # the SNAP_SAMPLES cases, the landing cases that refine them, the snaps sampled only,
    # and the relaxations
    assert "RELAX_CASES" in text and "SNAP_SAMPLED_ONLY" in text
    sampled = {**{n: rb.snap_command for n in (*rb.SNAP_SAMPLES, *rb.SNAP_SAMPLED_ONLY)},
               **{n: rb.landing_command for n, (snap, _) in rb.LANDING_CASES.items()
                  if snap in rb.SNAP_SAMPLES},
               **{n: rb.relax_command for n in rb.RELAX_CASES}}
    for name, k in seen.items():
        if name in sampled:
            cmd = sampled[name](name)
            assert k == int(cmd[cmd.index("--contact-samples") + 1]) != 2, name
        else:
            assert k == 2, name
