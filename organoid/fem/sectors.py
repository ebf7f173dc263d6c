"""The non-axisymmetric Fourier sectors of the ball (organoid.fem.energy.BALL).

An axisymmetric state's Hessian in 3D splits into one meridional problem per order m about
the axis: the axisymmetric one (m = 0, the state's own space), the torsion u_phi(R, Z)
(m = 0 too, decoupled from it) and, for m >= 1, the fields
u = a cos(m phi) e_R + c sin(m phi) e_phi + b cos(m phi) e_Z, delta p = q cos(m phi)
(energy.fourier_sector_energy; docs/theory/sphere.md, "Fourier sectors").  Each sector
is a mixed space on the same meridional mesh, with the regularity conditions on the axis
and the conditions that remove its rigid motions; its Hessian at the state held in the
problem's w is a generic organoid.numerics.stability.Stability (the sector's own unknown
v stays 0: the energy is quadratic-plus-higher in it and Stability differentiates at v).

Each sector m >= 1 stands for two 3D directions per eigenvector (cos and sin polarisation,
the second rotated by pi / (2 m)): MULTIPLICITY.
"""
from __future__ import annotations

import math

import numpy as np
import ufl

from ..numerics.stability import Stability
from ..params import ParameterError
from . import compat
from .energy import (BULK_DEGREE, BALL, fourier_sector_energy, reference_coordinates,
                     reference_map, sector_mass_density, sector_weight, volume_element)
from .observables import ModeAlignment
from .spaces import check_element, continuous_pressure
from .tags import CENTRE, SYM_BOTTOM, SYM_TOP

# sector names: "torsion" (m = 0, u_phi only) and "m1", "m2", ...
TORSION = "torsion"


def sector_name(m: int) -> str:
    return TORSION if m == 0 else f"m{m}"


def multiplicity(m: int) -> int:
    """3D directions per sector eigenvector: 2 for m >= 1 (cos and sin polarisations), 1
    for the torsion."""
    return 1 if m == 0 else 2


def sector_element(element: str, cell, m: int):
    """The sector's element: (b, s, d) in the displacement element of `element` and its
    pressure (m >= 1), or the scalar displacement element of the torsion (m = 0)."""
    check_element(element)
    P2 = ufl.FiniteElement("Lagrange", cell, 2)
    bubble = ufl.FiniteElement("Bubble", cell, 3)
    scalar = ufl.EnrichedElement(P2, bubble) if element in ("cr", "p2bp0") else P2
    if m == 0:
        return scalar
    Q = {"cr": ufl.FiniteElement("DG", cell, 1),
         "p2p0": ufl.FiniteElement("DG", cell, 0),
         "p2bp0": ufl.FiniteElement("DG", cell, 0),
         "th": ufl.FiniteElement("Lagrange", cell, 1)}[element]
    return ufl.MixedElement([ufl.VectorElement(scalar, dim=3), Q])


def _zero_on(sub, facets, fdim):
    import dolfinx.fem as fem
    if not sub.component():   # the whole space (the torsion's scalar one)
        dofs = fem.locate_dofs_topological(sub, fdim, facets)
        return fem.dirichletbc(fem.Function(sub), dofs)
    Vs, _ = sub.collapse()
    dofs = fem.locate_dofs_topological((sub, Vs), fdim, facets)
    return fem.dirichletbc(fem.Function(Vs), dofs, sub)


def sector_bcs(W, om, m: int) -> tuple:
    """(Dirichlet conditions, pressure dofs they fix) of sector m on the computational
    rectangle (rho, Theta), the axis Theta = 0, pi and the centre rho = 0.

    Regularity on the axis: u_Z = b cos(m phi) is smooth if b ~ R^m; u_x + i u_y =
    s exp(i (m + 1) phi) + d exp(-i (m - 1) phi) if s ~ R^(m+1), d ~ R^|m-1|.  So b = s = 0
    on the axis for m >= 1, d = 0 too for m >= 2; the torsion (u_x + i u_y = i c exp(i phi))
    has c = 0.  The centre is one point: all components vanish there (for m = 1 this fixes
    the translation perpendicular to the axis, d = 1, an exact zero mode of the discrete
    Hessian).  The rigid rotations are not removed: about an axis perpendicular to the
    symmetry axis (m = 1: b = -r, s = 0, d = z) and about the symmetry axis (torsion:
    c = r) they satisfy these conditions and are zero modes of the energy at an equilibrium
    (alpha_k = 0), which the mesh leaves small eigenvalues of either sign (the polar map
    puts them outside the discrete space): SectorRotation tells them apart as neutral, as
    the disk's PhaseMode.  A continuous pressure (th) vanishes on the axis (q ~ R^m)."""
    if not om.computational:
        raise ParameterError("the Fourier sectors need a mesh of the computational "
                             "rectangle (mesh kind polar or polar-right)")
    mesh, comm = om.mesh, om.mesh.comm
    fdim = mesh.topology.dim - 1
    ft = om.facet_tags
    centre = ft.find(CENTRE)
    axis = np.concatenate([ft.find(SYM_BOTTOM), ft.find(SYM_TOP)])
    both = np.unique(np.concatenate([centre, axis]))
    if m == 0:
        return [_zero_on(W, both, fdim)], 0
    V = W.sub(0)
    bcs = [_zero_on(V, centre, fdim)]
    for k in ((0, 1) if m == 1 else (0, 1, 2)):
        bcs.append(_zero_on(V.sub(k), axis, fdim))
    fixed = 0
    if continuous_pressure(W):
        pbc = _zero_on(W.sub(1), both, fdim)
        bcs.append(pbc)
        dofs, n_owned = pbc.dof_indices()
        fixed = int(comm.allreduce(int(n_owned)))
    return bcs, fixed


class FourierSector:
    """Sector m of the axisymmetric state held in problem.w (an OrganoidProblem of the
    ball): its space, conditions, energy E_m (fourier_sector_energy) and mass
    int |delta u|^2 dV (phi-averaged like the energy, so that its eigenvalues are those of
    the 3D Hessian in the 3D metric, as the axisymmetric sector's)."""

    def __init__(self, problem, m: int):
        import dolfinx.fem as fem
        if problem.model.geometry is not BALL:
            raise ParameterError("the Fourier sectors are the ball's (geometry sphere)")
        if not (int(m) == m and m >= 0):
            raise ParameterError(f"a Fourier order must be an integer >= 0, got {m!r}")
        self.problem, self.m = problem, int(m)
        om = problem.om
        self.name = sector_name(self.m)
        self.multiplicity = multiplicity(self.m)
        self.W = compat.function_space(om.mesh, sector_element(problem.element,
                                                               om.mesh.ufl_cell(), self.m))
        self.v = fem.Function(self.W, name=f"sector_{self.name}")
        self.bcs, fixed = sector_bcs(self.W, om, self.m)
        u, p = ufl.split(problem.w)
        if self.m == 0:
            dv, q = self.v, None
            trial, test = ufl.TrialFunction(self.W), ufl.TestFunction(self.W)
            self.n_multipliers = 0
        else:
            dv, q = ufl.split(self.v)
            trial, _ = ufl.split(ufl.TrialFunction(self.W))
            test, _ = ufl.split(ufl.TestFunction(self.W))
            Q, _ = self.W.sub(1).collapse()
            self.n_multipliers = (Q.dofmap.index_map.size_global * Q.dofmap.index_map_bs
                                  - fixed)
        self.energy = fourier_sector_energy(problem.model, u, p, dv, q, self.m,
                                            problem.coeffs, om)
        dx = ufl.Measure("dx", domain=om.mesh, metadata={"quadrature_degree": BULK_DEGREE})
        uu = sector_mass_density(trial, test, self.m)
        self.mass = uu * volume_element(om, BALL) * sector_weight(self.m) * dx

    def probe(self) -> "SectorProbe":
        return SectorProbe(self)

    def stability(self, nev: int = 4, target: float | None = None,
                  eps_tol: float | None = None, label=None) -> Stability:
        """The generic Stability of this sector's Hessian at the state in problem.w."""
        kwargs = {}
        if target is not None:
            kwargs["target"] = target
        if eps_tol is not None:
            kwargs["eps_tol"] = eps_tol
        if label is not None:
            kwargs["label"] = label
        return Stability(self.energy, self.v, self.bcs, self.mass,
                         n_constrained=self.n_multipliers, nev=nev,
                         classify=self.probe().classify,
                         petsc_options=self.problem.petsc_options, **kwargs)


class SectorProbe:
    """The classification of a sector's eigenvectors: the degree l of the meridional
    profile of its spherical radial displacement u_r = b cos(Theta) + a sin(Theta) (the
    torsion: of u_phi) in P_l^m(cos Theta), on the free boundary R = 1 or, for a mode that
    lives at the interface, on R = alpha_R (as the axisymmetric BoundaryProbe)."""

    def __init__(self, sector: FourierSector):
        import dolfinx.fem as fem
        om, self.m = sector.problem.om, sector.m
        self.comm = om.mesh.comm
        dim = 1 if self.m == 0 else 3
        el = (ufl.FiniteElement("Lagrange", om.mesh.ufl_cell(), 2) if dim == 1
              else ufl.VectorElement("Lagrange", om.mesh.ufl_cell(), 2, dim=3))
        self.V2 = compat.function_space(om.mesh, el)
        self.u2 = fem.Function(self.V2)
        self.w = fem.Function(sector.W)
        if self.m == 0:
            self.V, self.vmap = sector.W, None
        else:
            self.V, self.vmap = sector.W.sub(0).collapse()
        self.fu = fem.Function(self.V)
        xyz = self.V2.tabulate_dof_coordinates()
        rho, theta = xyz[:, 0], xyz[:, 1]
        n_owned = self.V2.dofmap.index_map.size_local
        own = np.arange(len(rho)) < n_owned
        self.free = np.nonzero((np.abs(rho - 1.0) < 1e-8) & own)[0]
        self.iface = np.nonzero((np.abs(rho - om.spec.alpha_R) < 1e-8) & own)[0]
        self.theta = theta
        self.l_max = max(8, int(self.comm.allreduce(len(self.free))) // 2)

    def _ur(self, nodes):
        t = self.theta[nodes]
        if self.m == 0:
            return t, self.u2.x.array[nodes]
        a = self.u2.x.array.reshape(-1, 3)
        return t, a[nodes, 0] * np.cos(t) + (a[nodes, 1] + a[nodes, 2]) * np.sin(t)

    def _gather(self, t, v):
        return (np.concatenate(self.comm.allgather(t)),
                np.concatenate(self.comm.allgather(v)))

    def classify(self, x) -> dict:
        from .observables import associated_legendre_amplitudes
        from ..stroh import localisation_of
        x.copy(compat.vector(self.w))
        self.w.x.scatter_forward()
        self.fu.x.array[:] = (self.w.x.array if self.vmap is None
                              else self.w.x.array[self.vmap])
        self.fu.x.scatter_forward()
        self.u2.interpolate(self.fu)
        self.u2.x.scatter_forward()
        tf, uf = self._gather(*self._ur(self.free))
        ti, ui = self._gather(*self._ur(self.iface))
        fmax = float(np.max(np.abs(uf), initial=0.0))
        imax = float(np.max(np.abs(ui), initial=0.0))
        ratio = fmax / imax if imax > 0 else math.inf
        t, u = (tf, uf) if ratio >= 1 else (ti, ui)
        # the torsion u_phi of degree l is the toroidal field ~ P_l^1(cos Theta)
        amp = associated_legendre_amplitudes(t, u, self.m if self.m else 1,
                                             self.l_max)
        l = int(np.argmax(amp))
        purity = float(amp[l] / max(np.sqrt(np.sum(amp ** 2)), 1e-300))
        return {"m": l, "purity": purity, "surface_ratio": ratio,
                "localisation": localisation_of(ratio)}


class SectorRotation(ModeAlignment):
    """The rigid rotation in sector m = 1 (about an axis perpendicular to the symmetry
    axis: b = -r, s = 0, d = z, (z, r) the current position) or the torsion (about the
    symmetry axis: c = r), at the state in problem.w.  `alignment(st, x)` is |cos| of the
    angle between an eigenvector x of the sector and it in the sector's metric M
    (PhaseMode.ALIGNED or more: it is the rotation)."""

    def __init__(self, sector: "FourierSector"):
        import dolfinx.fem as fem
        problem, m = sector.problem, sector.m
        u, _ = ufl.split(problem.w)
        om = problem.om
        X = reference_map(reference_coordinates(om), om.computational)
        z, r = X[0] + u[0], X[1] + u[1]
        psi = r if m == 0 else ufl.as_vector([-r, 0.0 * r, z])
        test = (ufl.TestFunction(sector.W) if m == 0
                else ufl.split(ufl.TestFunction(sector.W))[0])
        dx = ufl.Measure("dx", domain=om.mesh, metadata={"quadrature_degree": BULK_DEGREE})
        dV = volume_element(om, BALL) * sector_weight(m)
        self._L = compat.form(sector_mass_density(psi, test, m) * dV * dx)
        self._nn = compat.form(sector_mass_density(psi, psi, m) * dV * dx)
        self.comm = problem.comm
        self._b = None
        self._fem = fem


def sector_rotation(sector: "FourierSector"):
    """SectorRotation of the sectors that hold a rigid rotation (m = 0, 1), else None."""
    return SectorRotation(sector) if sector.m in (0, 1) else None


def default_sectors(l_cr: int) -> int:
    """The largest order computed by default for a run switched onto degree l_cr: every
    order of the critical degree's family and a margin (2 l_cr + 2)."""
    return 2 * int(l_cr) + 2


__all__ = ["FourierSector", "SectorRotation", "sector_rotation", "TORSION", "sector_name", "multiplicity", "sector_bcs",
           "sector_element", "default_sectors"]
