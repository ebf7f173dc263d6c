"""Frictionless self-contact of the free boundary: the Incremental Potential Contact barrier
of the IPC Toolkit (`ipctk`, imported only when contact is asked for), as an extra energy
term of the problem (organoid.numerics.terms).

Geometry.  The deformed free boundary is the polyline through its P2 displacement nodes
(vertices and edge midpoints of the cells on R = 1) in the order of the reference angle,
x = X + dX + u at the nodes (X the reference position, dX the imperfection).  On the full
disk it is closed.  On a half domain the body is its own mirror image across the axis
y = 0: the polyline is closed with the reflected nodes (the two nodes on the axis are not
repeated), so that a furrow on the axis contacts its own mirror image.  That polyline is
not the boundary: each edge is quadratic, and where two walls press together within a
fraction of a segment, the quadratic edges can cross between nodes that keep apart (seen
where a state is carried onto a mesh refined there: the new nodes lie on those edges).
`samples` k (SAMPLES; 2: the nodes) puts k vertices on every quadratic edge (t = j / k
along it, the nodes among them), each the P2 interpolant of its edge's three nodes: the
segments are k / 2 times shorter and lie (k / 2)^2 times closer to the quadratic edge, and
a state carried onto the edges' halves starts from vertices that the barrier kept apart
(k = 4).  The vertices, mirrored ones included, are the reference ones plus a linear map S
of the nodes' displacements z; the barrier B of the closed polyline is pulled back
through it: E = w B, grad = w S^T grad B, Hess = w S^T Hess B S, with w = 1/2 on the
half domain (the half of the full disk's energy, as for every other term of the half
domain's energy: each contact pair is met twice in the closed polyline) and 1 on the disk.
The Hessian of the antisymmetric sector (perturbations odd about the axis, the full-disk
stability of a symmetric state) uses the odd reflection (-R) instead.

Barrier.  B = kappa sum_k w_k b(d_k^2; dhat^2) over the IPC collision set (point-edge pairs
closer than dhat, incident pairs excluded by IPC), b(s; s_hat) = -(s - s_hat)^2 ln(s/s_hat)
(Li et al. 2020, on squared distances in ipctk 1.6), w_k the reference length of the point
(area weighting): B ~ kappa int b dS.  It is identically zero while every distance exceeds
dhat: states away from contact are unchanged, and so is Koiter's analysis at the onset.

Parameters (nondimensional, lengths in units of the outer radius, the shear modulus 1):
  dhat   = DHAT_FRACTION x the smallest reference distance between consecutive free-
           boundary nodes (the barrier acts within a fraction of a segment, below the
           length of a neighbouring segment, so that neighbours along a smooth curve never
           interact);
  kappa  = KAPPA_FACTOR / dhat^3: the contact pressure kappa d(b)/d(d) ~ 4 kappa dhat^3 at
           half the barrier distance is then a few times the shear modulus, whatever dhat.
Both can be given instead (validated positive and finite); run.json records the values
used.

Corners.  A point whose nearest feature of the polyline is a vertex (a vertex-vertex pair)
sees the distance field of that vertex, a circle of radius d: the barrier's Hessian there
has the tangential term 2 kappa w b'(d^2) < 0, a concavity of magnitude contact force / d
that the smooth boundary the polyline stands for does not have (its curvature is O(1), not
1/d, and a point near an edge sees none).  It switches on and off as a point crosses from
an edge's region into a vertex's, a jump of the Hessian along a branch.  The energy keeps
it (it is the discrete energy's); `corners` "clamped" gives the Hessian with each
vertex-vertex pair's own Hessian projected to positive semidefinite (ipctk's CLAMP: its
normal stiffness kept, the tangential concavity dropped), the point-edge pairs' exact: the
stability that counts it out (the organoid's `corner_directions`, the unstable directions
the corners alone make).

Step.  max_step is the IPC Toolkit's continuous collision detection along the straight
path from z to z + dz, the largest fraction of it that no vertex crosses an edge on.  Its
broad phase pairs every edge and vertex whose swept boxes overlap, so that a step moving
the vertices by far more than the body's size (a Newton update from a nearly singular
Jacobian) makes every pair a candidate, each resolved by the narrow phase.  The path is
first cut to move no vertex by more than MAX_SWEEP (the outer radius), and the fraction of
the cut path is returned as one of the whole: a safe step, the same as the full path's
whenever no vertex moves by more.

Under MPI the free-boundary dofs are gathered to every rank (a few hundred), IPC runs on
every rank on the same data, and rank 0 adds the values (organoid.numerics.terms): the
same matrix as a serial run.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..numerics.terms import Terms
from ..params import ParameterError
from . import compat
from .mesh import FREE, dof_coordinates, reference_cartesian, reference_polar

DHAT_FRACTION = 0.25
KAPPA_FACTOR = 1.0
# the longest vertex path the collision detection sweeps (module docstring, "Step")
MAX_SWEEP = 1.0
IPCTK_VERSION = "1.6.1"
# the Hessian of the vertex-vertex pairs (module docstring, "Corners")
CORNERS = ("raw", "clamped")
# polyline vertices per quadratic edge of the free boundary (module docstring, "Geometry")
SAMPLES = (2, 4, 8)


class ContactUnavailable(ParameterError):
    """Contact is asked for but the IPC Toolkit (ipctk) is not installed."""


def import_ipctk():
    """The ipctk module, or ContactUnavailable with a one-line message.  Its TBB pool is
    set to one thread: a threaded sum over the pairs adds them in the order the threads
    happen to take them, so that the barrier's value, gradient and Hessian would differ in
    round-off from run to run, and a decision at a solver's limit (a Newton solve that
    converges in 24 of 25 iterations or not) with them; the polyline's few hundred pairs
    gain nothing from threads."""
    try:
        import ipctk
    except ImportError:
        raise ContactUnavailable(
            f"--contact ipc needs the IPC Toolkit: pip install --no-deps "
            f"ipctk=={IPCTK_VERSION} (scripts/setup.sh installs it)") from None
    if ipctk.get_num_threads() != 1:
        ipctk.set_num_threads(1)
    return ipctk


def ipctk_available() -> bool:
    try:
        import_ipctk()
    except ContactUnavailable:
        return False
    return True


def _check_positive(name, value):
    if value is None:
        return None
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, got {value!r}") from None
    if not (math.isfinite(x) and x > 0):
        raise ParameterError(f"{name} must be finite and > 0, got {value!r}")
    return x


@dataclass(frozen=True)
class ContactParams:
    """Barrier distance and stiffness (None: the mesh-size defaults of the module
    docstring)."""
    dhat: float | None = None
    kappa: float | None = None
    # the corners' Hessian in the stability verdict (CORNERS, module docstring "Corners");
    # Newton and the continuation always use the energy's own
    corners: str = "raw"
    # polyline vertices per quadratic edge of the free boundary (SAMPLES, module docstring
    # "Geometry"): 2, its nodes
    samples: int = 2

    def __post_init__(self):
        object.__setattr__(self, "dhat", _check_positive("contact dhat", self.dhat))
        object.__setattr__(self, "kappa", _check_positive("contact kappa", self.kappa))
        if self.corners not in CORNERS:
            raise ParameterError(f"contact corners must be one of {', '.join(CORNERS)}, "
                                 f"got {self.corners!r}")
        if self.samples not in SAMPLES:
            raise ParameterError(f"contact samples must be one of "
                                 f"{', '.join(map(str, SAMPLES))}, got {self.samples!r}")

    def resolve(self, segment: float) -> tuple[float, float]:
        """(dhat, kappa) for a free boundary whose smallest reference segment is
        `segment`."""
        dhat = self.dhat if self.dhat is not None else DHAT_FRACTION * segment
        kappa = self.kappa if self.kappa is not None else KAPPA_FACTOR / dhat**3
        return float(dhat), float(kappa)


# ----------------------------------------------------------------------------------------
# The free boundary as a closed polyline
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class FreeBoundary:
    """The vertices of the free-boundary polyline in the order of the reference angle, the
    same on every rank: theta (n,), base = X + dX (n, 2); dofs (p, 2) the global indices of
    (u_x, u_y) of the p P2 nodes in the problem's layout; weights None (the vertices are
    the nodes) or (n, p) scipy CSR, the vertices' displacements from the nodes' (the P2
    shape functions at the samples, `sampled`); half: closed with the mirror image across
    y = 0.  xi (2, n): the vertices' mesh coordinates; computational: of the rectangle."""
    theta: np.ndarray
    base: np.ndarray
    dofs: np.ndarray
    half: bool
    xi: np.ndarray | None = None
    computational: bool = True
    weights: object = None
    samples: int = 2

    @property
    def n(self) -> int:
        return len(self.theta)

    def closure(self) -> np.ndarray:
        """Vertex indices of the closed polyline (the mirrored ones as -1 - k for vertex k)."""
        if not self.half:
            return np.arange(self.n)
        return np.concatenate([np.arange(self.n), -1 - np.arange(self.n - 2, 0, -1)])

    def pullback(self, odd: bool = False):
        """S (2N x 2p, scipy CSR): the closed polyline's coordinates from the p nodes'
        displacements (interleaved x, y): the vertices' (weights), mirrored ones reflected,
        (x, y) -> (x, -y) (odd: -(x, -y), the perturbations of the antisymmetric sector)."""
        import scipy.sparse as sp
        order = self.closure()
        rows, cols, vals = [], [], []
        for i, k in enumerate(order):
            node = k if k >= 0 else -1 - k
            sx, sy = (1.0, 1.0) if k >= 0 else ((-1.0, 1.0) if odd else (1.0, -1.0))
            rows += [2 * i, 2 * i + 1]
            cols += [2 * node, 2 * node + 1]
            vals += [sx, sy]
        S = sp.csr_matrix((vals, (rows, cols)), shape=(2 * len(order), 2 * self.n))
        if self.weights is None:
            return S
        return (S @ sp.kron(self.weights, sp.identity(2), format="csr")).tocsr()

    def positions(self, z: np.ndarray) -> np.ndarray:
        """(n, 2) current vertex positions from the nodes' dof values z (interleaved u_x,
        u_y)."""
        u = np.asarray(z).reshape(-1, 2)
        return self.base + (u if self.weights is None else self.weights @ u)

    def closed(self, x: np.ndarray) -> np.ndarray:
        """(N, 2) vertices of the closed polyline from the n current positions x."""
        if not self.half:
            return np.asarray(x)
        return np.vstack([x, x[-2:0:-1] * np.array([1.0, -1.0])])

    def segment(self) -> float:
        """Smallest reference distance between consecutive vertices of the closed
        polyline."""
        v = self.closed(self.base)
        return float(np.min(np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1)))

    def sampled(self, k: int) -> "FreeBoundary":
        """The polyline through k points of every quadratic edge of this node polyline
        (k = 2: itself; k even: its nodes among them, t = j / k, j = 0 .. k - 1, of each
        edge, vertex t = 0, midpoint t = 1/2, the next vertex t = 1): the reference edge
        straight in the mesh coordinates, its displacement the P2 interpolant of its three
        nodes, so that the points lie on the quadratic boundary the nodes stand for."""
        import scipy.sparse as sp
        if k == self.samples:
            return self
        if self.weights is not None:
            raise ValueError("the boundary is sampled already")
        if self.xi is None:
            raise ValueError("sampling the boundary needs the nodes' mesh coordinates")
        p = self.n
        closed_loop = not self.half
        edges = [(e, e + 1, (e + 2) % p) for e in range(0, p - (0 if closed_loop else 2), 2)]
        xi = self.xi
        # the full circle's last edge ends at Theta = 2 pi, its first node's angle plus 2 pi
        wrap = np.array([0.0, 2 * np.pi]) if closed_loop and self.computational else 0.0
        rows, cols, vals, pts = [], [], [], []
        for a, m, b in edges:
            xb = xi[:, b] + (wrap if b == 0 else 0.0)
            # the midpoint nodes halve their edge in mesh coordinates (vertex, mid, ...)
            if not np.allclose(xi[:, m], 0.5 * (xi[:, a] + xb), atol=1e-9):
                raise ValueError("free-boundary nodes are not vertex, midpoint, vertex")
            for j in range(k):
                t = j / k
                w = ((1 - t) * (1 - 2 * t), 4 * t * (1 - t), t * (2 * t - 1))
                i = len(pts)
                for node, wt in zip((a, m, b), w):
                    if wt != 0.0:
                        rows.append(i), cols.append(node), vals.append(wt)
                pts.append(xi[:, a] + t * (xb - xi[:, a]))
        if not closed_loop:   # the last vertex, on the axis
            rows.append(len(pts)), cols.append(p - 1), vals.append(1.0)
            pts.append(xi[:, p - 1])
        W = sp.csr_matrix((vals, (rows, cols)), shape=(len(pts), p))
        xs = np.array(pts).T
        X_nodes = reference_cartesian(xi, self.computational)
        # the imperfection dX = base - X at the nodes, a P2 field: interpolated as u is
        base = reference_cartesian(xs, self.computational) + W @ (self.base - X_nodes)
        _, theta = reference_polar(xs, self.computational)
        return FreeBoundary(np.asarray(theta, dtype=float), np.asarray(base), self.dofs,
                            self.half, xs, self.computational, W, k)


def free_boundary(problem) -> FreeBoundary:
    """The FreeBoundary of an organoid.fem.problem.OrganoidProblem (its displacement
    dofs on the facets tagged FREE)."""
    import dolfinx.fem as fem
    om, W, comm = problem.om, problem.W, problem.comm
    imap = W.dofmap.index_map
    bs = W.dofmap.index_map_bs
    n_owned = imap.size_local * bs
    facets = om.facet_tags.find(FREE)
    parts = []
    for c in range(2):
        Vc, _ = W.sub(0).sub(c).collapse()
        wd, vd = fem.locate_dofs_topological((W.sub(0).sub(c), Vc), om.mesh.topology.dim - 1,
                                             facets)
        keep = wd < n_owned
        wd, vd = wd[keep], vd[keep]
        # the true coordinates: the full disk's seam cells span the glue in mesh coordinates
        xi = dof_coordinates(Vc, om)[vd]
        glob = imap.local_range[0] * bs + np.asarray(wd, dtype=np.int64)
        parts.append((xi, glob))
    gathered = comm.allgather(parts)
    # node key: its reference position, rounded (the same point for both components)
    nodes = {}
    for rank_parts in gathered:
        for c, (xi, glob) in enumerate(rank_parts):
            for p, gi in zip(xi, glob):
                key = (round(float(p[0]), 10), round(float(p[1]), 10))
                nodes.setdefault(key, [None, None, p[:2]])[c] = int(gi)
    keys = list(nodes)
    xi = np.array([nodes[k][2] for k in keys]).T
    _, theta = reference_polar(xi, om.computational)
    theta = np.asarray(theta, dtype=float)
    order = np.argsort(theta, kind="stable")
    dofs = np.array([[nodes[keys[i]][0], nodes[keys[i]][1]] for i in order], dtype=np.int64)
    if np.any(dofs < 0):
        raise RuntimeError("a free-boundary node without both displacement dofs")
    base = reference_cartesian(xi[:, order], om.computational)
    if problem.dX is not None:
        base = base + _values_at(problem.dX, xi[:, order], om, comm)
    return FreeBoundary(theta[order], np.asarray(base), dofs, problem.half_domain,
                        np.asarray(xi[:, order]), bool(om.computational))


def _values_at(f, xi, om, comm) -> np.ndarray:
    """(n, 2) values of the P2 vector Function f at its nodes with true mesh coordinates xi
    (2, n; organoid.fem.mesh.dof_coordinates), gathered from the owners."""
    V = f.function_space
    n_owned = V.dofmap.index_map.size_local
    coords = dof_coordinates(V, om)[:n_owned, :2]
    vals = f.x.array.reshape(-1, 2)[:n_owned]
    table = {}
    for cs, vs in comm.allgather((coords, vals)):
        for p, v in zip(cs, vs):
            table[(round(float(p[0]), 10), round(float(p[1]), 10))] = v
    return np.array([table[(round(float(a), 10), round(float(b), 10))]
                     for a, b in zip(xi[0], xi[1])])


# ----------------------------------------------------------------------------------------
# Diagnostics without ipctk
# ----------------------------------------------------------------------------------------
def _point_segment(p, a, b):
    ab = b - a
    L2 = np.einsum("...i,...i->...", ab, ab)
    t = np.clip(np.einsum("...i,...i->...", p - a, ab) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1)


def near_contact(v: np.ndarray, dist: float, skip: int = 2) -> np.ndarray:
    """Which vertices of the closed polyline v (n, 2) lie within `dist` of a segment whose
    end points are more than `skip` vertices away from them along the polyline."""
    n = len(v)
    d = _point_segment(v[:, None, :], v[None, :, :], np.roll(v, -1, axis=0)[None, :, :])
    i, j = np.arange(n)[:, None], np.arange(n)[None, :]

    def along(k):   # vertices apart along the closed polyline
        k = np.abs(k) % n
        return np.minimum(k, n - k)
    d[np.minimum(along(i - j), along(i - j - 1)) <= skip] = np.inf
    return np.min(d, axis=1) < dist


def min_segment_distance(v: np.ndarray) -> float:
    """The smallest distance between two segments of the closed polyline v (N, 2) that share
    no vertex (0 if two of them cross)."""
    n = len(v)
    if n < 4:
        return math.inf
    i, j = np.triu_indices(n, k=2)
    keep = ~((i == 0) & (j == n - 1))
    i, j = i[keep], j[keep]
    a, b = v[i], v[(i + 1) % n]
    c, d = v[j], v[(j + 1) % n]

    def cross(u, w):
        return u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0]
    hit = (cross(b - a, c - a) * cross(b - a, d - a) < 0) & \
          (cross(d - c, a - c) * cross(d - c, b - c) < 0)
    dist = np.minimum.reduce([_point_segment(a, c, d), _point_segment(b, c, d),
                              _point_segment(c, a, b), _point_segment(d, a, b)])
    dist[hit] = 0.0
    return float(np.min(dist))


# ----------------------------------------------------------------------------------------
# The barrier term
# ----------------------------------------------------------------------------------------
class ContactBarrier:
    """The IPC barrier of the free boundary as an organoid.numerics.terms.EnergyTerm:
    dofs the boundary's displacement dofs (interleaved u_x, u_y per node, in angular
    order); energy, gradient, Hessian, CCD step, active (module docstring).  `sector`
    "antisymmetric": the Hessian of the odd perturbations (the same energy and gradient);
    `corners` (CORNERS): the vertex-vertex pairs' Hessian as it is or clamped (module
    docstring)."""

    def __init__(self, boundary: FreeBoundary, dhat: float, kappa: float,
                 sector: str = "symmetric", ipctk=None, corners: str = "raw"):
        if corners not in CORNERS:
            raise ValueError(f"corners must be one of {CORNERS}, got {corners!r}")
        self.ipctk = ipctk if ipctk is not None else import_ipctk()
        self.boundary = boundary
        self.dhat, self.kappa = float(dhat), float(kappa)
        self.sector = sector
        self.corners = corners
        self.dofs = boundary.dofs.reshape(-1)
        self.weight = 0.5 if boundary.half else 1.0
        self.S = boundary.pullback()
        self.S_hess = boundary.pullback(odd=True) if sector == "antisymmetric" else self.S
        n_closed = len(boundary.closure())
        edges = np.stack([np.arange(n_closed), (np.arange(n_closed) + 1) % n_closed],
                         axis=1).astype(np.int32)
        self.mesh = self.ipctk.CollisionMesh(np.asfortranarray(boundary.closed(boundary.base)),
                                             np.asfortranarray(edges))
        self.potential = self.ipctk.BarrierPotential(self.dhat, self.kappa)

    def for_sector(self, sector: str, corners: str = "raw") -> "ContactBarrier":
        """This barrier with the Hessian of `sector` and `corners`."""
        if sector == self.sector and corners == self.corners:
            return self
        return ContactBarrier(self.boundary, self.dhat, self.kappa, sector, self.ipctk,
                              corners)

    def describe(self) -> dict:
        return {"type": "ipc", "dhat": self.dhat, "kappa": self.kappa, "corners": self.corners,
                "dhat_fraction_of_segment": self.dhat / self.boundary.segment(),
                "nodes": int(len(self.boundary.dofs)), "ipctk": IPCTK_VERSION,
                **({"samples": self.boundary.samples, "vertices": int(self.boundary.n)}
                   if self.boundary.samples != 2 else {})}

    # ---- geometry ---------------------------------------------------------------------
    def vertices(self, z) -> np.ndarray:
        return np.asfortranarray(self.boundary.closed(self.boundary.positions(z)))

    def collisions(self, V):
        c = self.ipctk.NormalCollisions()
        c.use_area_weighting = True
        c.build(self.mesh, V, self.dhat)
        return c

    # ---- EnergyTerm ---------------------------------------------------------------------
    def energy(self, z) -> float:
        V = self.vertices(z)
        return self.weight * float(self.potential(self.collisions(V), self.mesh, V))

    def gradient(self, z) -> np.ndarray:
        V = self.vertices(z)
        g = self.potential.gradient(self.collisions(V), self.mesh, V)
        return self.weight * (self.S.T @ np.asarray(g))

    def hessian(self, z):
        V = self.vertices(z)
        c = self.collisions(V)
        if self.corners == "clamped" and len(c.vv_collisions):
            corners = self.collisions(V)   # the vertex-vertex pairs alone, clamped
            corners.ev_collisions = []
            c.vv_collisions = []
            H = self.potential.hessian(c, self.mesh, V) + self.potential.hessian(
                corners, self.mesh, V, self.ipctk.PSDProjectionMethod.CLAMP)
        else:
            H = self.potential.hessian(c, self.mesh, V)
        return (self.weight * (self.S_hess.T @ H @ self.S_hess)).tocsr()

    def values_of(self, w) -> np.ndarray:
        """The barrier's dofs (z) of the Function w, the same on every rank (collective)."""
        return Terms((self,), w.function_space.mesh.comm).values(compat.vector(w), self.dofs)

    def corner_pairs(self, z) -> int:
        """Active vertex-vertex pairs (module docstring, "Corners")."""
        return int(len(self.collisions(self.vertices(z)).vv_collisions))

    def max_step(self, z, dz) -> float:
        """The collision-free fraction of the step dz from z, its path cut to MAX_SWEEP
        (module docstring, "Step")."""
        V0 = self.vertices(z)
        V1 = self.vertices(np.asarray(z) + np.asarray(dz))
        sweep = float(np.max(np.linalg.norm(V1 - V0, axis=1), initial=0.0))
        cut = 1.0 if sweep <= MAX_SWEEP else MAX_SWEEP / sweep
        if cut < 1.0:
            V1 = np.asfortranarray(V0 + cut * (V1 - V0))
        return cut * float(self.ipctk.compute_collision_free_stepsize(self.mesh, V0, V1))

    def active(self, z) -> bool:
        return self.pairs(z) > 0

    def pairs(self, z) -> int:
        """Active collision pairs of the closed polyline (on a half domain a pair and its
        mirror image count once each)."""
        return int(len(self.collisions(self.vertices(z))))


def contact_term(problem, params: ContactParams = ContactParams()) -> ContactBarrier:
    """The contact barrier of the problem's free boundary (dhat, kappa: params or the
    mesh-size defaults)."""
    ipctk = import_ipctk()
    boundary = free_boundary(problem).sampled(params.samples)
    dhat, kappa = params.resolve(boundary.segment())
    return ContactBarrier(boundary, dhat, kappa, ipctk=ipctk, corners=params.corners)


__all__ = ["ContactParams", "ContactBarrier", "ContactUnavailable", "FreeBoundary",
           "near_contact", "free_boundary", "contact_term", "min_segment_distance", "import_ipctk",
           "ipctk_available", "DHAT_FRACTION", "KAPPA_FACTOR", "CORNERS", "SAMPLES"]
