"""Observables of a converged state (Section 5.2), the same on every MPI rank.

delta_r         max - min over the free boundary of the current radius |x|, x = X + dX + u
                (evaluated at the free-boundary nodes of a P2 interpolant of x; on the
                affine physical meshes at the nodes on the circle R = 1, i.e. the vertices).
energy_num      the assembled total energy (organoid.fem.energy) on the mesh.
energy_th       the base-state energy BaseState(params, g).energy(theta_span): pi on the
                computational rectangle and the half disk, 2 pi on the full disk.
thickness_*     cortex thickness in the current configuration at the ridge (the free-boundary
                node of largest |x|) and at the furrow (smallest |x|): the distance from
                that free-surface point to the deformed interface curve (the polyline through
                the interface nodes, mirrored across the symmetry axis on a half domain).
                The closest point is the foot of the normal to the interface, so this is the
                local layer thickness; on the radial state the nodes of both curves lie on
                concentric circles at the same angles and it is exactly r_o - r_i.
m_dominant      the wavenumber of the largest cosine coefficient of r(Theta) - mean over
                Theta in (0, pi) (trapezoidal rule on the nodes): the buckled pattern's m.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..base import BaseState
from . import compat
from .energy import kinematics
from .mesh import FREE, INTERFACE

CSV_COLUMNS = ("g", "delta_r", "energy_num", "energy_th", "thickness_ridge",
               "thickness_furrow", "newton_iterations", "wall_time", "m_dominant",
               "theta_ridge", "theta_furrow")


def theta_span(om) -> float:
    """Angle covered by the mesh: pi (computational rectangle, half disk) or 2 pi (disk)."""
    return 2 * math.pi if (not om.computational and om.spec.kind == "disk") else math.pi


@dataclass(frozen=True)
class Observables:
    g: float
    delta_r: float
    energy_num: float
    energy_th: float
    thickness_ridge: float
    thickness_furrow: float
    m_dominant: int
    theta_ridge: float
    theta_furrow: float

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


def fourier_amplitudes(theta, f, m_max: int, full: bool = False) -> np.ndarray:
    """|Fourier coefficient| of the samples f(theta), m = 0..m_max, by the trapezoid rule on
    the (sorted, possibly non-uniform) nodes.  On (0, pi) the half-range cosine series,
    a_m = 2/pi int f cos(m theta); on the full circle the modulus of the complex
    coefficient, 1/pi |int f exp(-i m theta)|, periodically closed.  a_0 is halved (the
    usual a_0/2 of the series).  Used for the buckled pattern here and for the FE
    eigenvectors in organoid.fem.stability."""
    order = np.argsort(theta)
    t = np.asarray(theta, dtype=float)[order]
    f = np.asarray(f, dtype=float)[order]
    ms = np.arange(m_max + 1)
    if full:
        d = np.diff(np.concatenate([t, [t[0] + 2 * np.pi]]))
        fw = f * 0.5 * (d + np.roll(d, 1))
        amp = np.hypot(np.cos(np.outer(ms, t)) @ fw, np.sin(np.outer(ms, t)) @ fw) / np.pi
    else:
        d = np.diff(t)
        w = np.zeros_like(t)
        w[:-1] += 0.5 * d
        w[1:] += 0.5 * d
        amp = np.abs(np.cos(np.outer(ms, t)) @ (f * w)) * 2 / np.pi
    amp[0] *= 0.5
    return amp


def dominant_wavenumber(theta, r, full: bool = False) -> int:
    m_max = max(2, min(60, len(theta) // 4))
    a = fourier_amplitudes(theta, np.asarray(r) - np.mean(r), m_max, full)
    return int(np.argmax(a[1:]) + 1) if np.any(a[1:] > 0) else 0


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

    def __init__(self, om, w, energy, params, dX=None):
        import dolfinx.fem as fem
        import ufl
        from .imperfection import p2_vector_space, polar_of

        self.om, self.w, self.params = om, w, params
        mesh = om.mesh
        u = ufl.split(w)[0]
        _, _, x = kinematics(u, om, dX)
        self.V = p2_vector_space(mesh)
        self.position = fem.Function(self.V, name="position")
        self._expr = fem.Expression(x, self.V.element.interpolation_points())
        self._energy = compat.form(energy.total)
        fdim = mesh.topology.dim - 1
        n_owned = self.V.dofmap.index_map.size_local
        coords = self.V.tabulate_dof_coordinates()

        def owned(tag, radius):
            d = fem.locate_dofs_topological(self.V, fdim, om.facet_tags.find(tag))
            d = np.asarray(d[d < n_owned], dtype=np.int64)
            R, theta = polar_of(coords[d].T, om.computational)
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

    def evaluate(self, g: float) -> Observables:
        c = self.curves()
        r = c.r_free
        kmax, kmin = int(np.argmax(r)), int(np.argmin(r))
        e_num = compat.assemble_scalar(self._energy, self.comm)
        e_th = BaseState(self.params, g).energy(theta_span=theta_span(self.om))
        return Observables(
            g=float(g), delta_r=float(r[kmax] - r[kmin]), energy_num=float(e_num),
            energy_th=float(e_th), thickness_ridge=self.thickness_at(c, kmax),
            thickness_furrow=self.thickness_at(c, kmin),
            m_dominant=dominant_wavenumber(c.theta_free, r, self.full),
            theta_ridge=float(c.theta_free[kmax]), theta_furrow=float(c.theta_free[kmin]))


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
