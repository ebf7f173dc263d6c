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


@dataclass
class Discretisation:
    """The mixed space W = V x Q on a mesh, with its Dirichlet conditions."""
    om: object
    element: str
    W: object
    bcs: list

    @property
    def n_dofs(self) -> int:
        im = self.W.dofmap.index_map
        return im.size_global * self.W.dofmap.index_map_bs

    @property
    def n_pressure_dofs(self) -> int:
        Q, _ = self.W.sub(1).collapse()
        return Q.dofmap.index_map.size_global * Q.dofmap.index_map_bs


def discretise(om, element: str = DEFAULT_ELEMENT) -> Discretisation:
    W = compat.function_space(om.mesh, mixed_element(element, om.mesh.ufl_cell()))
    return Discretisation(om=om, element=element, W=W, bcs=dirichlet_bcs(W, om))


def dirichlet_bcs(W, om) -> list:
    """Section 5.1: u = 0 on X1 = 0, u . e2 = 0 on X2 = 0 and X2 = pi.  On a physical half
    disk: u . e2 = 0 on y = 0 and u . e1 = 0 at the centre (removes the rigid translation);
    on a full disk the centre is fixed and one point of the x axis has u . e2 = 0."""
    import dolfinx.fem as fem
    mesh = om.mesh
    fdim = mesh.topology.dim - 1
    ft = om.facet_tags
    V = W.sub(0)
    bcs = []

    def zero_on(sub, facets):
        Vs, _ = sub.collapse()
        dofs = fem.locate_dofs_topological((sub, Vs), fdim, facets)
        zero = fem.Function(Vs)
        return fem.dirichletbc(zero, dofs, sub)

    def zero_at(sub, where):
        Vs, _ = sub.collapse()
        dofs = fem.locate_dofs_geometrical((sub, Vs), where)
        zero = fem.Function(Vs)
        return fem.dirichletbc(zero, dofs, sub)

    if om.computational:
        bcs.append(zero_on(V, ft.find(CENTRE)))
        sym = np.concatenate([ft.find(SYM_BOTTOM), ft.find(SYM_TOP)])
        bcs.append(zero_on(V.sub(1), sym))
    else:
        at_centre = lambda x: np.isclose(x[0], 0.0) & np.isclose(x[1], 0.0)  # noqa: E731
        sym = ft.find(SYM_BOTTOM)
        if len(sym) or mesh.comm.allreduce(len(sym)):
            bcs.append(zero_on(V.sub(1), sym))
            bcs.append(zero_at(V.sub(0), at_centre))
        else:
            bcs.append(zero_at(V, at_centre))
            bcs.append(zero_at(V.sub(1), lambda x: np.isclose(x[0], 1.0) & np.isclose(x[1], 0.0)))
    return bcs
