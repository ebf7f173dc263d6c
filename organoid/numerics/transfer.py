"""A state carried from a mesh onto a refinement of it (DOLFINx 0.5 has no interpolation
between non-matching meshes).

`refine(..., redistribute=False)` keeps every child cell on the rank of its parent, so a
cell of the refined mesh lies inside a local cell of the coarse one: its parent, found by
locating the child's midpoint (interior, hence in one parent only).  The coarse function
is then evaluated in the parent at the child's interpolation points; evaluating in the
parent, not in whichever cell a point falls into, keeps discontinuous fields (the DG
pressure of the default element) exact up to the child's own degree.  A P2 field is carried
exactly (a child is a sub-simplex, the restriction is P2); a cubic bubble is interpolated.
"""
from __future__ import annotations

import numpy as np

from ..fem import compat


class TransferError(RuntimeError):
    """A cell of the target mesh lies in no local cell of the source mesh."""


def _all_cells(mesh) -> np.ndarray:
    imap = mesh.topology.index_map(mesh.topology.dim)
    return np.arange(imap.size_local + imap.num_ghosts, dtype=np.int32)


def parent_cells(source_mesh, target_mesh, cells=None, exclude=None) -> np.ndarray:
    """For every local cell (owned and ghost) of target_mesh, or for `cells` of them, a
    local cell of source_mesh containing its midpoint, none of the source cells `exclude`
    (cells whose coordinates are not their true ones at the moment).  Collective: raises
    TransferError on every rank if any rank has a cell without a parent."""
    import dolfinx.geometry as geo
    tdim = target_mesh.topology.dim
    cells = _all_cells(target_mesh) if cells is None else np.asarray(cells, dtype=np.int32)
    mid = compat.midpoints(target_mesh, tdim, cells)
    tree = geo.BoundingBoxTree(source_mesh, source_mesh.topology.dim)
    hits = geo.compute_colliding_cells(source_mesh, geo.compute_collisions(tree, mid), mid)
    banned = set() if exclude is None else set(np.asarray(exclude).tolist())
    parent = np.full(len(cells), -1, dtype=np.int32)
    for i in range(len(cells)):
        links = [c for c in hits.links(i) if c not in banned]
        if len(links):
            parent[i] = links[0]
    missing = source_mesh.comm.allreduce(int(np.sum(parent < 0)))
    if missing:
        raise TransferError(f"{missing} cells of the refined mesh lie in no local cell of the "
                            "coarse mesh (refine with redistribute=False keeps them local)")
    return parent


def _pieces(space):
    """[(subspace, dof map into space)] of a mixed space, or [(space, None)]."""
    if not _is_mixed(space):
        return [(space, None)]
    return [space.sub(i).collapse() for i in range(space.num_sub_spaces)]


def _is_mixed(space) -> bool:
    import ufl
    return isinstance(space.ufl_element(), ufl.MixedElement) and not isinstance(
        space.ufl_element(), (ufl.VectorElement, ufl.TensorElement))


def transfer(w_from, target_space, parent=None, cells=None, out=None, exclude=None):
    """The Function of target_space interpolating w_from (a Function on a mesh of which
    target_space's mesh is a refinement; mixed spaces piece by piece).  parent: the
    parent_cells of the two meshes (of `cells`), if already known.  cells: interpolate on
    these local cells of the target only, into `out` (a Function of target_space, whose
    other dofs are kept; None: a new one).  exclude: source cells no parent may be."""
    import dolfinx.fem as fem
    source = w_from.function_space
    if parent is None:
        parent = parent_cells(source.mesh, target_space.mesh, cells, exclude)
    w_from.x.scatter_forward()
    if out is None:
        out = fem.Function(target_space, name=w_from.name)
    for (Vs, ms), (Vt, mt) in zip(_pieces(source), _pieces(target_space)):
        fs = fem.Function(Vs)
        fs.x.array[:] = w_from.x.array if ms is None else w_from.x.array[ms]
        fs.x.scatter_forward()
        n_pts = Vt.element.interpolation_points().shape[0]
        at = np.repeat(parent, n_pts)

        # interpolation_coords lists the points cell by cell, n_pts per cell, over the
        # cells passed (see Function.interpolate)
        def values(x, fs=fs, at=at):
            return np.ascontiguousarray(fs.eval(np.ascontiguousarray(x.T), at).T)

        ft = fem.Function(Vt)
        if cells is None:
            ft.interpolate(values)
            dofs = slice(None)
        else:
            ft.interpolate(values, cells=np.asarray(cells, dtype=np.int32))
            dofs = _cell_dofs(Vt, cells)
        if mt is None:
            out.x.array[dofs] = ft.x.array[dofs]
        else:
            out.x.array[np.asarray(mt)[dofs]] = ft.x.array[dofs]
    out.x.scatter_forward()
    return out


def _cell_dofs(V, cells) -> np.ndarray:
    """The local dof indices (unrolled over the block size) of the cells `cells` of V."""
    bs = V.dofmap.index_map_bs
    blocks = np.unique(np.concatenate([V.dofmap.cell_dofs(c) for c in cells]
                                      + [np.zeros(0, dtype=np.int32)]))
    return (bs * blocks[:, None] + np.arange(bs)[None, :]).ravel()


__all__ = ["TransferError", "parent_cells", "transfer"]
