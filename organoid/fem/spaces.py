"""Mixed displacement-pressure discretisations and the boundary conditions of Section 5.1.

ELEMENTS
  cr      P2 + cubic bubble / discontinuous P1 (Crouzeix-Raviart 1973).  Default: its
          discontinuous pressure contains P0 and carries the pressure jump g^2 - 1 at the
          lumen-cortex interface; see docs/results/crossval.md for the measured inertia evidence.
  p2p0    P2 / P0, the paper's element (Section 5.1), for reproducing its numerics.
  p2bp0   P2 + cubic bubble / P0.
  th      P2 / P1 continuous (Taylor-Hood): its continuous pressure cannot jump at the
          interface.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import ufl

from ..params import ParameterError
from . import compat
from .mesh import CENTRE, SYM_BOTTOM, SYM_TOP

ELEMENTS = ("cr", "p2p0", "p2bp0", "th")
DEFAULT_ELEMENT = "cr"


def check_element(name: str) -> str:
    if name not in ELEMENTS:
        raise ParameterError(f"element must be one of {', '.join(ELEMENTS)}, got {name!r}")
    return name


def mixed_element(name: str, cell) -> ufl.MixedElement:
    check_element(name)
    P2 = ufl.FiniteElement("Lagrange", cell, 2)
    bubble = ufl.FiniteElement("Bubble", cell, 3)
    if name in ("cr", "p2bp0"):
        V = ufl.VectorElement(ufl.EnrichedElement(P2, bubble))
    else:
        V = ufl.VectorElement(P2)
    Q = {"cr": ufl.FiniteElement("DG", cell, 1),
         "p2p0": ufl.FiniteElement("DG", cell, 0),
         "p2bp0": ufl.FiniteElement("DG", cell, 0),
         "th": ufl.FiniteElement("Lagrange", cell, 1)}[name]
    return ufl.MixedElement([V, Q])


SECTORS = ("symmetric", "antisymmetric")


def check_sector(name: str) -> str:
    if name not in SECTORS:
        raise ParameterError(f"sector must be one of {', '.join(SECTORS)}, got {name!r}")
    return name


@dataclass
class Discretisation:
    """The mixed space W = V x Q on a mesh, with the Dirichlet conditions of one symmetry
    sector (see `dirichlet_bcs`); n_pressure_fixed: pressure dofs held by those conditions
    (the odd pressure of the antisymmetric sector vanishes on the axis)."""
    om: object
    element: str
    W: object
    bcs: list
    sector: str = "symmetric"
    n_pressure_fixed: int = 0

    @property
    def n_dofs(self) -> int:
        im = self.W.dofmap.index_map
        return im.size_global * self.W.dofmap.index_map_bs

    @property
    def n_pressure_dofs(self) -> int:
        Q, _ = self.W.sub(1).collapse()
        return Q.dofmap.index_map.size_global * Q.dofmap.index_map_bs

    @property
    def n_multipliers(self) -> int:
        """Pressure unknowns left free: the negative directions every saddle point of this
        sector has (the inertia rule's n_constrained)."""
        return self.n_pressure_dofs - self.n_pressure_fixed

    def with_sector(self, sector: str) -> "Discretisation":
        """The same space W (the same state vectors) with the conditions of another
        sector."""
        bcs, fixed = sector_bcs(self.W, self.om, sector)
        return Discretisation(self.om, self.element, self.W, bcs, sector, fixed)


def discretise(om, element: str = DEFAULT_ELEMENT, sector: str = "symmetric") -> Discretisation:
    W = compat.function_space(om.mesh, mixed_element(element, om.mesh.ufl_cell()))
    bcs, fixed = sector_bcs(W, om, sector)
    return Discretisation(om=om, element=element, W=W, bcs=bcs, sector=sector,
                          n_pressure_fixed=fixed)


def has_symmetry_axis(om) -> bool:
    """True for the half domains (computational rectangle, physical half disk): the
    symmetry lines are part of the boundary.  Collective."""
    n = len(om.facet_tags.find(SYM_BOTTOM))
    return bool(om.mesh.comm.allreduce(n))


def dirichlet_bcs(W, om, sector: str = "symmetric") -> list:
    """The Dirichlet conditions of the sector (sector_bcs without the pressure count)."""
    return sector_bcs(W, om, sector)[0]


def _zero_on(sub, facets, fdim):
    import dolfinx.fem as fem
    Vs, _ = sub.collapse()
    dofs = fem.locate_dofs_topological((sub, Vs), fdim, facets)
    return fem.dirichletbc(fem.Function(Vs), dofs, sub)


def _zero_at(sub, where):
    import dolfinx.fem as fem
    Vs, _ = sub.collapse()
    dofs = fem.locate_dofs_geometrical((sub, Vs), where)
    return fem.dirichletbc(fem.Function(Vs), dofs, sub)


def _owned_count(bc, comm) -> int:
    dofs, n_owned = bc.dof_indices()
    return int(comm.allreduce(int(n_owned)))


def _axis_pin(W, om, comm):
    """u . e2 = 0 at the one displacement node on the positive x axis (Theta = 0) nearest
    |X| = alpha_R / 2: fixes the rigid rotation about the centre, which the antisymmetric
    sector contains (an exact zero mode for alpha_k = 0).  In the lumen, where the surface
    and interface modes m >= 2 are small, so that the pin barely moves their eigenvalues."""
    import dolfinx.fem as fem
    sub = W.sub(0).sub(1)
    Vs, _ = sub.collapse()
    xyz = Vs.tabulate_dof_coordinates()
    comp = om.computational
    R = xyz[:, 0] if comp else np.hypot(xyz[:, 0], xyz[:, 1])
    T = xyz[:, 1] if comp else np.arctan2(xyz[:, 1], xyz[:, 0])
    aR = om.spec.alpha_R
    on_axis = (np.abs(T) < 1e-10) & (R > 1e-10) & (R < aR + 1e-10)
    dist = np.where(on_axis, np.abs(R - 0.5 * aR), np.inf)
    local = float(np.min(dist, initial=np.inf))
    best = comm.allreduce(local, op=compat.MPI.MIN)
    if not np.isfinite(best):
        raise ParameterError("no displacement node on the symmetry axis in the lumen")
    # one point (ties broken by the smaller radius, the same on every rank)
    target = comm.allreduce(float(np.min(np.where(dist <= best + 1e-12, R, np.inf),
                                         initial=np.inf)), op=compat.MPI.MIN)

    def where(x):  # (R, 0) on the rectangle and (x, 0) = (R, 0) on the half disk alike
        return np.isclose(x[0], target, atol=1e-10) & np.isclose(x[1], 0.0, atol=1e-10)
    dofs = fem.locate_dofs_geometrical((sub, Vs), where)
    return fem.dirichletbc(fem.Function(Vs), dofs, sub)


def sector_bcs(W, om, sector: str = "symmetric") -> tuple:
    """(Dirichlet conditions, number of pressure dofs they fix) of a symmetry sector.

    Section 5.1, symmetric sector (the state and the perturbations symmetric about the x
    axis): u = 0 on X1 = 0, u . e2 = 0 on X2 = 0 and X2 = pi.  On a physical half disk:
    u . e2 = 0 on y = 0 and u . e1 = 0 at the centre (removes the rigid translation); on a
    full disk (no symmetry line; only the symmetric sector) the centre is fixed and one
    point of the x axis has u . e2 = 0; on the full computational disk (domain disk) u = 0
    on X1 = 0 and the pin of the antisymmetric sector (`_axis_pin`) fixes the rotation.

    Antisymmetric sector (perturbations odd under the reflection y -> -y: u_x(x, -y) =
    -u_x(x, y), u_y(x, -y) = u_y(x, y), p(x, -y) = -p(x, y)).  With the Cartesian components
    of u on the computational rectangle, u_x is the radial component on X2 = 0 and minus it
    on X2 = pi, so: u . e1 = 0 on both symmetry lines, u . e2 free there.  At the centre
    u_x vanishes by oddness and u_y by the translation condition of the full disk, so
    u = 0 on X1 = 0 as in the symmetric sector.  The sector contains the rigid rotation
    about the centre, fixed by one pointwise u . e2 = 0 on the axis (`_axis_pin`).  An odd
    pressure vanishes on the axis: a discontinuous pressure needs no condition (its odd
    extension is a discontinuous field of the full mesh), a continuous one (th) is set to
    0 on the symmetry lines and at the centre.  The full-disk Hessian at a symmetric state
    is the direct sum of the two sectors' Hessians (with the pin, on the disk with u = 0 at
    the centre and u . e2 = 0 at the pinned point)."""
    check_sector(sector)
    mesh = om.mesh
    comm = mesh.comm
    fdim = mesh.topology.dim - 1
    ft = om.facet_tags
    V = W.sub(0)
    bcs = []
    half = has_symmetry_axis(om)
    if sector == "antisymmetric" and not half:
        raise ParameterError("the antisymmetric sector needs a half domain (a mesh with the "
                             "symmetry axis as boundary); the full disk has both sectors")
    along = 1 if sector == "symmetric" else 0   # the component that vanishes on the axis
    fixed = 0
    at_centre = lambda x: np.isclose(x[0], 0.0) & np.isclose(x[1], 0.0)  # noqa: E731
    if om.computational:
        bcs.append(_zero_on(V, ft.find(CENTRE), fdim))
        if half:
            sym = np.concatenate([ft.find(SYM_BOTTOM), ft.find(SYM_TOP)])
            bcs.append(_zero_on(V.sub(along), sym, fdim))
        else:
            # the full computational disk: the pin of the antisymmetric sector fixes the
            # rigid rotation, so that its Hessian is the sum of the half's two sectors
            bcs.append(_axis_pin(W, om, comm))
    elif half:
        sym = ft.find(SYM_BOTTOM)
        bcs.append(_zero_on(V.sub(along), sym, fdim))
        bcs.append(_zero_at(V.sub(1 - along), at_centre))
    else:
        bcs.append(_zero_at(V, at_centre))
        bcs.append(_zero_at(V.sub(1), lambda x: np.isclose(x[0], 1.0) & np.isclose(x[1], 0.0)))
    if sector == "antisymmetric":
        bcs.append(_axis_pin(W, om, comm))
        if continuous_pressure(W):
            facets = [ft.find(SYM_BOTTOM), ft.find(SYM_TOP)]
            if om.computational:
                facets.append(ft.find(CENTRE))
            pbc = _zero_on(W.sub(1), np.unique(np.concatenate(facets)), fdim)
            bcs.append(pbc)
            fixed = _owned_count(pbc, comm)
    return bcs, fixed


def continuous_pressure(W) -> bool:
    """True if the pressure space of W is continuous (th)."""
    return W.sub(1).ufl_element().family() not in ("Discontinuous Lagrange", "DG")
