"""Observables of a converged state (Section 5.2), the same on every MPI rank.

delta_r         max - min over the free boundary of the current radius |x|, x = X + dX + u
                (evaluated at the free-boundary nodes of a P2 interpolant of x; on the
                affine physical meshes at the nodes on the circle R = 1, i.e. the vertices).
energy_num      the assembled total energy (organoid.fem.energy) on the mesh, with the
                contact barrier's energy when the problem has one (organoid.fem.contact).
energy_th       the base-state energy of the model's closed-form reference state
                (OrganoidModel.reference_state(params, g).energy(theta_span): pi on the
                computational rectangle and the half disk, 2 pi on the full disk); None
                (an empty CSV cell) when the model has no closed form.
thickness_*     cortex thickness in the current configuration at the ridge (the free-boundary
                node of largest |x|) and at the furrow (smallest |x|): the distance from
                that free-surface point to the deformed interface curve (the polyline through
                the interface nodes, mirrored across the symmetry axis on a half domain).
                The closest point is the foot of the normal to the interface, so this is the
                local layer thickness; on the radial state the nodes of both curves lie on
                concentric circles at the same angles and it is exactly r_o - r_i.
m_dominant      the wavenumber of the largest cosine coefficient of r(Theta) - mean over
                Theta in (0, pi) (trapezoidal rule on the nodes; on the full disk the
                complex coefficient over the circle): the buckled pattern's m.
furrow_stretch  the elastic stretch of the free surface at the furrow: deformed arclength
                over grown reference arclength (g_Theta dS) of the boundary segments next to
                the furrow node.  A neo-Hookean half space creases below 0.647 (plane-strain
                surface stretch at the creasing threshold, Hong, Zhao & Suo 2009) and wrinkles
                below Biot's 0.544.
contact_gap     on half domains: the smallest distance to the symmetry axis y = 0 of the
                free-boundary nodes off the axis, signed (< 0: the surface crosses its
                mirror image, i.e. a furrow on the axis has closed); NaN on the full disk.
self_contact    1 if the deformed free boundary (closed with its mirror image on a half
                domain) intersects itself anywhere, else 0: the polyline of its P2 nodes,
                or the contact barrier's when that samples every quadratic edge at more
                points (organoid.fem.contact, samples > 2), the polyline the barrier keeps
                apart and nearer the quadratic boundary than the nodes'.
min_distance    the smallest distance between two segments of that closed polyline that
                share no vertex (organoid.fem.contact.min_segment_distance; 0 if two cross).
contact_pairs   active collision pairs of the IPC contact barrier (organoid.fem.contact;
                0 without contact mechanics).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..numerics.stability import Stability
from ..stroh import localisation_of
from . import compat
from .contact import min_segment_distance
from .energy import PAPER_MODEL, kinematics
from .mesh import FREE, INTERFACE, dof_coordinates, reference_polar

CSV_COLUMNS = ("g", "delta_r", "energy_num", "energy_th", "thickness_ridge",
               "thickness_furrow", "newton_iterations", "wall_time", "m_dominant",
               "theta_ridge", "theta_furrow", "s", "stable", "negative_directions",
               "lambda_min", "m_lambda_min", "furrow_stretch", "contact_gap", "self_contact",
               "branch", "negative_directions_antisymmetric", "eigen_check",
               "neutral_directions", "contact_pairs", "min_distance", "eigen_solved",
               "corner_directions", "rotation_lambda", "rotation_alignment",
               # the ball (geometry sphere): its axisymmetric sector and its Fourier
               # sectors (organoid.fem.sectors); empty for the disk
               "negative_directions_axisymmetric", "negative_directions_nonaxisymmetric",
               "unstable_orders", "sector_negative_directions")

# Surface stretches of a neo-Hookean half space in plane strain: creasing (Hong, Zhao & Suo,
# Appl. Phys. Lett. 95, 111901, 2009) and Biot's surface wrinkling instability.
CREASE_STRETCH = 0.647
BIOT_STRETCH = 0.544


def theta_span(om) -> float:
    """Angle covered by the mesh: pi (computational rectangle, half disk) or 2 pi (the
    physical disk, the full computational disk)."""
    full = (not om.computational and om.spec.kind == "disk") or getattr(om, "full", False)
    return 2 * math.pi if full else math.pi


@dataclass(frozen=True)
class Observables:
    g: float
    delta_r: float
    energy_num: float
    energy_th: float | None
    thickness_ridge: float
    thickness_furrow: float
    m_dominant: int
    theta_ridge: float
    theta_furrow: float
    furrow_stretch: float = math.nan
    contact_gap: float = math.nan
    self_contact: int = 0
    min_distance: float = math.nan
    contact_pairs: int = 0

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class BoundaryCurves:
    """Current positions on the free boundary and on the interface, sorted by the reference
    angle Theta, gathered on every rank."""
    theta_free: np.ndarray
    x_free: np.ndarray      # (n, 2)
    theta_interface: np.ndarray
    x_interface: np.ndarray

    @property
    def r_free(self) -> np.ndarray:
        return np.linalg.norm(self.x_free, axis=1)


def _trapezoid_nodes(theta, f):
    """The samples f(theta) sorted by theta, as (t, f, w): w the trapezoid weights of the
    open interval's nodes."""
    order = np.argsort(theta)
    t = np.asarray(theta, dtype=float)[order]
    f = np.asarray(f, dtype=float)[order]
    d = np.diff(t)
    w = np.zeros_like(t)
    w[:-1] += 0.5 * d
    w[1:] += 0.5 * d
    return t, f, w


def fourier_amplitudes(theta, f, m_max: int, full: bool = False, odd: bool = False) -> np.ndarray:
    """|Fourier coefficient| of the samples f(theta), m = 0..m_max, by the trapezoid rule on
    the (sorted, possibly non-uniform) nodes.  On (0, pi) the half-range cosine series,
    a_m = 2/pi int f cos(m theta); on the full circle the modulus of the complex
    coefficient, 1/pi |int f exp(-i m theta)|, periodically closed.  a_0 is halved (the
    usual a_0/2 of the series).  odd (half range only): the sine series, a_m = 2/pi int f
    sin(m theta), of a field odd about the axis (the antisymmetric sector).  Used for the
    buckled pattern here and for the FE eigenvectors in organoid.numerics.stability."""
    t, f, w = _trapezoid_nodes(theta, f)
    ms = np.arange(m_max + 1)
    if full:
        d = np.diff(np.concatenate([t, [t[0] + 2 * np.pi]]))
        fw = f * 0.5 * (d + np.roll(d, 1))
        amp = np.hypot(np.cos(np.outer(ms, t)) @ fw, np.sin(np.outer(ms, t)) @ fw) / np.pi
    else:
        basis = np.sin if odd else np.cos
        amp = np.abs(basis(np.outer(ms, t)) @ (f * w)) * 2 / np.pi
    amp[0] *= 0.5
    return amp


def associated_legendre_amplitudes(theta, f, m: int, l_max: int) -> np.ndarray:
    """|c_l|, l = 0..l_max (0 for l < m), of the samples f(theta) on (0, pi) in the
    basis P_l^m(cos theta), each normalised on the nodes with the weight sin theta
    (trapezoid rule): the degree of the meridional profile of an order-m field on a sphere
    (the ball's Fourier sectors).  m = 0 is legendre_amplitudes."""
    from scipy.special import lpmv
    t, f, w = _trapezoid_nodes(theta, f)
    w *= np.sin(t)
    amp = np.zeros(l_max + 1)
    for l in range(m, l_max + 1):
        P = lpmv(m, l, np.cos(t))
        norm = math.sqrt(max(float(np.sum(P * P * w)), 1e-300))
        amp[l] = abs(float(np.sum(P * f * w))) / norm
    return amp


def legendre_amplitudes(theta, f, l_max: int) -> np.ndarray:
    """|c_l|, l = 0..l_max, of the samples f(theta) on (0, pi) (sorted or not) in the
    orthonormal Legendre basis sqrt((2 l + 1)/2) P_l(cos theta) with the sphere's weight
    sin theta (trapezoid rule on the nodes): sum c_l^2 = int f^2 sin theta dtheta.  The
    degree of an axisymmetric field u_r(theta) on a sphere (the ball's eigenvectors)."""
    from scipy.special import eval_legendre
    t, f, w = _trapezoid_nodes(theta, f)
    ls = np.arange(l_max + 1)
    P = eval_legendre(ls[:, None], np.cos(t)[None, :])
    return np.abs(P @ (f * np.sin(t) * w)) * np.sqrt((2 * ls + 1) / 2.0)


def dominant_wavenumber(theta, r, full: bool = False) -> int:
    m_max = max(2, min(60, len(theta) // 4))
    a = fourier_amplitudes(theta, np.asarray(r) - np.mean(r), m_max, full)
    return int(np.argmax(a[1:]) + 1) if np.any(a[1:] > 0) else 0


def furrow_angles(theta, r, periodic: bool = False) -> np.ndarray:
    """Reference angles Theta of the furrows of a free boundary r(Theta) sampled at sorted
    nodes: the local minima of r below its mean (an end of a half domain counts when r
    rises from it: a furrow on the symmetry axis; periodic: the nodes go round the full
    circle, the last one next to the first)."""
    t, r = np.asarray(theta, dtype=float), np.asarray(r, dtype=float)
    if len(r) < 3:
        return np.array([])
    if periodic:
        left, right = np.roll(r, 1), np.roll(r, -1)
    else:
        left = np.concatenate([[np.inf], r[:-1]])
        right = np.concatenate([r[1:], [np.inf]])
    is_min = (r <= left) & (r <= right) & (r < np.mean(r))
    return t[is_min]


def _distance_to_polyline(p, poly):
    """Smallest distance from point p to the segments of a polyline (n, 2)."""
    a, b = poly[:-1], poly[1:]
    ab = b - a
    L2 = np.einsum("ij,ij->i", ab, ab)
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
    q = a + t[:, None] * ab
    return float(np.min(np.linalg.norm(p - q, axis=1)))


class ObservableEvaluator:
    """Evaluates the Observables of the state w = (u, p) on om; build once per run."""

    def __init__(self, om, w, energy, params, dX=None, model=PAPER_MODEL, contact=None):
        import dolfinx.fem as fem
        import ufl

        self.om, self.w, self.params, self.model = om, w, params, model
        self.barrier = contact
        mesh = om.mesh
        u = ufl.split(w)[0]
        _, _, x = kinematics(u, om, dX)
        self.V = compat.vector_p2_space(mesh)
        self.position = fem.Function(self.V, name="position")
        self._expr = compat.expression(x, self.V)
        self._energy = compat.form(energy.total)
        fdim = mesh.topology.dim - 1
        n_owned = self.V.dofmap.index_map.size_local
        coords = dof_coordinates(self.V, om)

        def owned(tag, radius):
            d = fem.locate_dofs_topological(self.V, fdim, om.facet_tags.find(tag))
            d = np.asarray(d[d < n_owned], dtype=np.int64)
            R, theta = reference_polar(coords[d].T, om.computational)
            if radius is not None and not om.computational:
                # affine physical meshes: the P2 edge midpoints lie inside the circle (by
                # 1 - cos(h/2)); keep the nodes on it (the vertices) so that delta_r
                # measures the deformation, not the polygonal geometry
                on = np.abs(np.asarray(R) - radius) < 1e-8
                d, theta = d[on], np.asarray(theta)[on]
            return d, np.asarray(theta)

        self._free, self._theta_free = owned(FREE, 1.0)
        self._iface, self._theta_iface = owned(INTERFACE, None)  # all nodes: the FE curve
        self.full = theta_span(om) > 4
        self.comm = mesh.comm

    def curves(self) -> BoundaryCurves:
        self.position.interpolate(self._expr)
        vals = self.position.x.array.reshape(-1, 2)

        def gather(d, theta):
            parts = self.comm.allgather((theta, vals[d]))
            t = np.concatenate([p[0] for p in parts])
            xy = np.concatenate([p[1] for p in parts]).reshape(-1, 2)
            order = np.argsort(t, kind="stable")
            return t[order], xy[order]

        tf, xf = gather(self._free, self._theta_free)
        ti, xi = gather(self._iface, self._theta_iface)
        return BoundaryCurves(tf, xf, ti, xi)

    def thickness_at(self, c: BoundaryCurves, k: int) -> float:
        poly = c.x_interface
        if not self.full:  # close the curve with its mirror image across the symmetry axis
            poly = np.vstack([poly, poly[::-1] * np.array([1.0, -1.0])])
        poly = np.vstack([poly, poly[:1]])
        return _distance_to_polyline(c.x_free[k], poly)

    def furrow_stretch(self, c: BoundaryCurves, k: int, g: float) -> float:
        """Deformed over grown reference arclength of the segments next to node k."""
        g_theta = float(self.model.tissue.growth.stretches(g)[1])
        lo, hi = max(k - 1, 0), min(k + 1, len(c.theta_free) - 1)
        if self.full and (k == 0 or k == len(c.theta_free) - 1):
            lo, hi = k - 1, k + 1  # periodic neighbours on the full circle
            idx = np.array([lo, k, hi]) % len(c.theta_free)
        else:
            idx = np.array([lo, k, hi])
        xs = c.x_free[idx]
        ts = np.unwrap(c.theta_free[idx])
        length = np.sum(np.linalg.norm(np.diff(xs, axis=0), axis=1))
        ref = g_theta * np.sum(np.abs(np.diff(ts)))  # R = 1 on the free boundary
        return float(length / ref) if ref > 0 else math.nan

    def contact(self, c: BoundaryCurves, polyline: np.ndarray | None = None):
        """(contact_gap, self_contact) of the deformed free boundary (module docstring);
        polyline: its contact_polyline, when computed already (collective)."""
        x = c.x_free
        gap = math.nan
        if not self.full:
            off = (c.theta_free > 1e-9) & (c.theta_free < math.pi - 1e-9)
            gap = float(np.min(x[off, 1])) if np.any(off) else math.nan
        if polyline is None:
            polyline = self.contact_polyline(c)
        return gap, int(self_intersects(polyline))

    def contact_polyline(self, c: BoundaryCurves, z=None) -> np.ndarray:
        """The closed polyline self_contact and min_distance measure (module docstring):
        the barrier's where it samples the quadratic edges, else the nodes' (collective;
        z: the barrier's dofs, when gathered already)."""
        if self.barrier is not None and self.barrier.boundary.samples != 2:
            return np.asarray(self.barrier.vertices(self._barrier_dofs(z)))
        # the nodes on the axis once: twice, their round-off off the axis (y ~ 1e-16, of
        # either sign) and its mirror image make two segments cross there
        return self.closed_free_boundary(c)

    def closed_free_boundary(self, c: BoundaryCurves) -> np.ndarray:
        """The deformed free boundary as a closed polyline (N, 2), with its mirror image on
        a half domain (the nodes on the axis once)."""
        return close_free_boundary(c.x_free, self.full)

    def _barrier_dofs(self, z=None):
        """The barrier's dofs of the state in w: z where given (gathered already), else
        gathered (collective)."""
        return self.barrier.values_of(self.w) if z is None else z

    def contact_pairs(self, z=None) -> int:
        """Active pairs of the contact barrier (0 without one)."""
        return 0 if self.barrier is None else self.barrier.pairs(self._barrier_dofs(z))

    def barrier_energy(self, z=None) -> float:
        return 0.0 if self.barrier is None else self.barrier.energy(self._barrier_dofs(z))

    def total_energy(self, z=None) -> float:
        """energy_num of the state in w: the assembled energy and the barrier's."""
        return compat.assemble_scalar(self._energy, self.comm) + self.barrier_energy(z)

    def evaluate(self, g: float) -> Observables:
        c = self.curves()
        r = c.r_free
        kmax, kmin = first_extreme(r), first_extreme(-r)
        # the barrier's dofs gathered once for the polyline, the energy and the pairs
        z = None if self.barrier is None else self._barrier_dofs()
        polyline = self.contact_polyline(c, z)
        gap, touching = self.contact(c, polyline)
        e_num = self.total_energy(z)
        ref = self.model.reference_state(self.params, g)
        e_th = None if ref is None else float(ref.energy(theta_span=theta_span(self.om)))
        return Observables(
            g=float(g), delta_r=float(r[kmax] - r[kmin]), energy_num=float(e_num),
            energy_th=e_th, thickness_ridge=self.thickness_at(c, kmax),
            thickness_furrow=self.thickness_at(c, kmin),
            m_dominant=dominant_wavenumber(c.theta_free, r, self.full),
            theta_ridge=float(c.theta_free[kmax]), theta_furrow=float(c.theta_free[kmin]),
            furrow_stretch=self.furrow_stretch(c, kmin, g), contact_gap=gap,
            self_contact=touching,
            min_distance=min_segment_distance(polyline),
            contact_pairs=self.contact_pairs(z))


def close_free_boundary(x, full: bool) -> np.ndarray:
    """The closed polyline (N, 2) of the free-boundary nodes x ordered by Theta: x itself on
    the full disk; on a half domain x and its mirror image in y = 0, the nodes on the axis
    (the first and the last) once."""
    return x if full else np.vstack([x, x[-2:0:-1] * np.array([1.0, -1.0])])


def self_intersects(closed) -> bool:
    """True if two segments of the closed polyline (N, 2) that share no vertex cross."""
    poly = np.vstack([closed, closed[:1]])
    a, b = poly[:-1], poly[1:]
    n = len(a)
    if n < 4:
        return False
    d = b - a

    def cross(u, v):
        return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
    # orientation tests of every segment pair (vectorised; n ~ 10^2..10^3)
    ab_c = cross(d[:, None], a[None, :] - a[:, None])
    ab_d = cross(d[:, None], b[None, :] - a[:, None])
    cd_a = cross(d[None, :], a[:, None] - a[None, :])
    cd_b = cross(d[None, :], b[:, None] - a[None, :])
    hit = (ab_c * ab_d < 0) & (cd_a * cd_b < 0)
    i, j = np.triu_indices(n, k=2)
    keep = ~((i == 0) & (j == n - 1))  # the closing segment touches the first one
    return bool(np.any(hit[i[keep], j[keep]]))


class BoundaryProbe:
    """Radial displacement on the free boundary (R = 1) and at the interface (R = alpha_R),
    from the nodes of a P2 vector space: Fourier analysis over Theta (basis "fourier", the
    disk: the wavenumber m of cos(m Theta)) or Legendre analysis (basis "legendre", the
    axisymmetric ball: the degree l of P_l(cos Theta)) and amplitudes.  Its `classify(x)`
    is the eigenvector classification of organoid.numerics.stability.Stability for vectors
    x of the mixed space W (displacement = W.sub(0)); its "m" is l for the ball."""

    def __init__(self, om, W=None, basis: str = "fourier"):
        import dolfinx.fem as fem
        self.comm = comm = om.mesh.comm
        self.V2 = compat.vector_p2_space(om.mesh)
        xyz = dof_coordinates(self.V2, om)
        R, T = reference_polar(xyz.T, om.computational)
        aR = om.spec.alpha_R
        tol = 1e-8
        self.free = np.nonzero(np.abs(R - 1.0) < tol)[0]
        n_owned = self.V2.dofmap.index_map.size_local
        self.free_owned = self.free[self.free < n_owned]
        self.iface = np.nonzero(np.abs(R - aR) < tol)[0]
        self.theta_free = T[self.free]
        self.theta_iface = T[self.iface]
        if getattr(om, "full", False):
            self.half = False
        else:
            self.half = om.computational or bool(comm.allreduce(
                float(np.min(T, initial=0.0)), op=compat.MPI.MIN) > -1e-8)
        n_free = comm.allreduce(len(self.free))
        self.m_max = max(8, n_free // 2)
        self.W = W
        self.basis = basis
        if W is not None:
            self.V, self.vmap = W.sub(0).collapse()
            self._wf = fem.Function(W)
            self._fu = fem.Function(self.V)

    @property
    def boundary_cells(self) -> int:
        """Cells along the free boundary (P2 nodes: 2 per cell)."""
        n_nodes = self.comm.allreduce(len(self.free_owned))
        return (n_nodes - 1) // 2 if self.half else n_nodes // 2

    def to_p2(self, fu):
        import dolfinx.fem as fem
        u2 = fem.Function(self.V2)
        u2.interpolate(fu)
        u2.x.scatter_forward()
        return u2

    def displacement_p2(self, x):
        """The displacement part of a W vector as a Function on the P2 vector space."""
        x.copy(compat.vector(compat)(self._wf))
        self._wf.x.scatter_forward()
        self._fu.x.array[:] = self._wf.x.array[self.vmap]
        return self.to_p2(self._fu)

    def classify(self, x, odd: bool = False) -> dict:
        m, purity, ratio = self.analyse(self.displacement_p2(x), odd=odd)
        return {"m": m, "purity": purity, "surface_ratio": ratio,
                "localisation": localisation_of(ratio)}

    def classify_odd(self, x) -> dict:
        """classify for a vector of the antisymmetric sector: u_r ~ sin(m Theta)."""
        return self.classify(x, odd=True)

    def _ur(self, u2, nodes, theta):
        a = u2.x.array.reshape(-1, 2)
        return a[nodes, 0] * np.cos(theta) + a[nodes, 1] * np.sin(theta)

    def _gather(self, theta, values):
        th = np.concatenate(self.comm.allgather(theta))
        va = np.concatenate(self.comm.allgather(values))
        th, idx = np.unique(np.round(th, 12), return_index=True)
        return th, va[idx]

    def free_ur(self, u2):
        """(Theta, u_r) on the free boundary, gathered on every rank, sorted by Theta."""
        return self._gather(self.theta_free, self._ur(u2, self.free, self.theta_free))

    def analyse(self, u2, odd: bool = False):
        """(dominant m, purity, max|u_r| free / max|u_r| interface); odd: u_r of the
        antisymmetric sector, analysed in sin(m Theta) on a half domain."""
        th, ur = self.free_ur(u2)
        free_max = self.comm.allreduce(float(np.max(np.abs(ur), initial=0.0)), op=compat.MPI.MAX)
        ui = self._ur(u2, self.iface, self.theta_iface)
        int_max = self.comm.allreduce(float(np.max(np.abs(ui), initial=0.0)), op=compat.MPI.MAX)
        ratio = free_max / int_max if int_max > 0 else math.inf
        if self.basis == "legendre":
            # the degree where the mode lives: an interface mode of high l is exponentially
            # small at the free surface, where the slight coupling of the meridional mesh to
            # the soft l = 1 (the pinned translation) would outweigh it
            if ratio < 1:
                th, ur = self._gather(self.theta_iface, ui)
            amp = legendre_amplitudes(th, ur, self.m_max)
        else:
            amp = fourier_amplitudes(th, ur, self.m_max, full=not self.half,
                                     odd=odd and self.half)
        m = int(np.argmax(amp))
        purity = float(amp[m] / max(np.sqrt(np.sum(amp**2)), 1e-300))
        return m, purity, ratio

    def signed_max_ur(self, u2) -> float:
        """The u_r of largest modulus on the free boundary (signed_peak)."""
        _, ur = self.free_ur(u2)
        return signed_peak(ur)

    def signed_peak_ur(self, u2) -> float:
        """The u_r of largest modulus on the free boundary and the interface: the scale of
        a mode wherever it lives (a surface mode peaks on R = 1, where this equals
        signed_max_ur; an interface mode on R = alpha_R, where its free-boundary u_r can be
        hundreds of times smaller).  Its sign: signed_peak."""
        _, ur = self.free_ur(u2)
        _, ui = self._gather(self.theta_iface, self._ur(u2, self.iface, self.theta_iface))
        return signed_peak(np.concatenate([ur, ui]))


# entries within this relative distance of the largest modulus count as tied for it
PEAK_TIE = 1e-6


def signed_peak(values) -> float:
    """The largest modulus of `values` (ordered: the free boundary by Theta, then the
    interface), with the sign of the first entry tied for it.  A mode on a mesh with the
    pattern's symmetry has several peaks equal to round-off (for odd m, cos m Theta peaks
    at Theta = 0 and pi with opposite signs): the sign of the plain argmax would be decided
    by round-off, and a branch switched along the mode would be its mirror image from one
    run to the next."""
    v = np.asarray(values, dtype=float)
    if not v.size:
        return 0.0
    peak = float(np.max(np.abs(v)))
    k = int(np.argmax(np.abs(v) >= (1.0 - PEAK_TIE) * peak))
    return math.copysign(peak, v[k])


def first_extreme(values) -> int:
    """The index of the largest of `values` (ordered by Theta), the first of those tied for
    it to PEAK_TIE of their spread: the ridges (or furrows) of a pattern on a mesh with its
    symmetry are equal to round-off, and the plain argmax would pick one by round-off (a
    ridge's Theta then jumps from one run, or one number of ranks, to the next)."""
    v = np.asarray(values, dtype=float)
    if not v.size:
        return 0
    top, spread = float(np.max(v)), float(np.max(v) - np.min(v))
    return int(np.argmax(v >= top - PEAK_TIE * spread))


def fe_onset(g, delta_r, factor: float = 100.0):
    """FE onset of buckling: the first g at which delta_r exceeds `factor` times its value
    at the first state (g = 1, where delta_r is the imperfection's own footprint), linearly
    interpolated in log(delta_r) between the bracketing states; None if never reached.
    With an imperfection-free run delta_r(1) is round-off and this is meaningless."""
    g = np.asarray(g, dtype=float)
    d = np.asarray(delta_r, dtype=float)
    if len(d) < 2 or not d[0] > 0:
        return None
    level = factor * d[0]
    above = np.nonzero(d >= level)[0]
    if not len(above) or above[0] == 0:
        return None
    k = above[0]
    a, b = np.log(d[k - 1]), np.log(d[k])
    t = (np.log(level) - a) / (b - a) if b > a else 1.0
    return float(g[k - 1] + t * (g[k] - g[k - 1]))


@dataclass(frozen=True)
class Neutrality:
    """ModeAlignment.neutral's verdict: `unstable`, the unstable directions that are not
    psi's; `quotient`, psi's harmonic Rayleigh quotient; `alignment`, the largest |cos| of
    a negative eigenvector with psi, and `eigenvalue`, that eigenvector's (NaN where the
    constraint takes nothing away, where no eigen-solve is made); `lowest`, the
    Lowest solved for it (None there)."""

    unstable: int
    quotient: float
    alignment: float = math.nan
    eigenvalue: float = math.nan
    lowest: object = None


class ModeAlignment:
    """A mode psi of the state (a symmetry's neutral direction) against the Hessian of a
    Stability st, for a subclass that holds the forms self._L = (psi, test) and self._nn =
    (psi, psi), self.comm, self._fem (dolfinx.fem) and a cached vector self._b (None
    until the first use): the |cos| of the angle between an eigenvector and psi in the
    eigenproblem's metric, the unstable directions orthogonal to psi, and the verdict
    that takes both (`neutral`)."""

    # an eigenvector this aligned with psi (cosine in the eigenproblem's metric) is it.  No
    # cosine tells a rotation the mesh pins from a mode mixed with it: the rotations of the
    # half disk's coarse mesh lie anywhere from 0.9 to 0.999, and a genuine mode of the full
    # disk crossing zero beside the rotation drifts through 0.9 from step to step.  Hence
    # `neutral` asks the constraint as well, and rows record the cosine
    ALIGNED = 0.9

    def _vector(self, st: Stability):
        """b = (psi, v) over w's space, 0 on st's Dirichlet rows (and the multipliers:
        psi has no multiplier component)."""
        return self._assembled(st.bcs)

    def _assembled(self, bcs):
        """The cached vector (psi, v) at the current state, 0 on the rows of bcs."""
        import dolfinx.fem.petsc as fem_petsc
        if self._b is None:
            self._b = fem_petsc.create_vector(self._L)
        with self._b.localForm() as loc:
            loc.set(0.0)
        fem_petsc.assemble_vector(self._b, self._L)
        self._b.ghostUpdate(addv=compat.PETSc.InsertMode.ADD,
                            mode=compat.PETSc.ScatterMode.REVERSE)
        fem_petsc.set_bc(self._b, bcs, scale=0.0)
        return self._b

    def _norm2(self) -> float:
        return self.comm.allreduce(self._fem.assemble_scalar(self._nn), op=compat.MPI.SUM)

    def _cosine(self, st: Stability, x, nn: float) -> float:
        """|(psi, x)| / sqrt((psi, psi) x^T M x), nn = (psi, psi)."""
        b = self._vector(st)
        y = x.duplicate()
        st.M.mult(x, y)
        xx = x.dot(y)
        y.destroy()
        return abs(b.dot(x)) / math.sqrt(max(nn * xx, 1e-300))

    def alignment(self, st: Stability, x) -> float:
        """|cos| of the angle between the eigenvector x and psi in st's metric M."""
        return self._cosine(st, x, self._norm2())

    def neutral(self, st: Stability, unstable: int) -> "Neutrality":
        """The verdict on psi of st's Hessian with `unstable` unstable directions, at the
        current state (st.state_key set by the caller): Neutrality.

        Psi takes one direction away only where both tests say so.  The constraint
        orthogonal to psi must take one away (`orthogonal`, exact for that constraint);
        and a negative eigenvector must be psi (|cos| >= ALIGNED).  The constraint alone
        is not enough, because psi is only nearly a null vector of the discrete Hessian.
        Where the mesh pins the rotation with a positive curvature eps, a genuine mode
        that crosses zero with an overlap c with psi is absorbed while |lambda| < c^2
        eps: the quotient then has lambda's sign, whatever c.  The alignment alone cannot
        tell a rotation the mesh pins from a mode mixed with it.  A state both tests do
        not clear keeps the direction: it is not called stable on a direction that may be
        a genuine mode."""
        rest, q = self.orthogonal(st)
        if rest == unstable:
            return Neutrality(unstable, q)
        low = st.lowest(unstable, partial=True)
        vecs = st.eigenvectors()
        try:
            best, lam = max(((self.alignment(st, x), lam) for lam, x in vecs if lam < 0),
                            default=(0.0, math.nan))
        finally:
            for _, x in vecs:
                x.destroy()
        return Neutrality(rest if best >= self.ALIGNED else unstable, q, best, lam, low)

    def orthogonal(self, st: Stability) -> tuple:
        """(the unstable directions of st's Hessian orthogonal to psi, psi's harmonic
        Rayleigh quotient (psi, psi) / s with s = (psi, H^{-1} psi)), by the exact rule of
        organoid.numerics.stability ("One more constraint"): the constraint takes away one
        unstable direction iff the quotient is negative; it is psi's eigenvalue when psi
        is an eigenvector.  (st's count, NaN) where psi vanishes (a radial state) or H is
        singular.  st's Hessian and its factor at the current state are reused
        (st.state_key)."""
        nn = self._norm2()
        n, s = st.unstable_orthogonal_to(self._vector(st) if nn > 0.0 else None)
        return n, (nn / s if s == s and s != 0.0 else math.nan)

    def destroy(self):
        if self._b is not None:
            self._b.destroy()
