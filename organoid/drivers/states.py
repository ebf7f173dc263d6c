"""States saved along a run and read back: `postbuckle --save-states` writes the state of
every row (OUT/states/row_NNNNN.npy: the dofs of every cell, by the cell's input index, so
independent of the partition and of the number of MPI ranks), and `relax --from OUT --row
N` rebuilds the run's problem from its run.json (mesh, element, model, imperfection) and
starts from that state.  A state of the polar half disk continues on the full disk
(`load_reflected_state`): the full-disk mesh holds the half's cells and then their mirror
images, in the same order (organoid.fem.mesh.disk_arrays)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..fem.mesh import reflect_rows
from .config import ConfigError

STATES = "states"


def state_path(out, row: int) -> Path:
    return Path(out) / STATES / f"row_{int(row):05d}.npy"


def _cell_dofs(w):
    """(original index of each owned cell, its dofs in w.x.array): the layout of a state
    that does not depend on the partition (a cell keeps its input index and its vertex
    order, so its local dofs are the same dofs on any number of ranks)."""
    V = w.function_space
    topo = V.mesh.topology
    n = topo.index_map(topo.dim).size_local
    original = np.asarray(topo.original_cell_index, dtype=np.int64)[:n]
    dofs = np.array([V.dofmap.cell_dofs(c) for c in range(n)], dtype=np.int64)
    return original, dofs.reshape(n, -1)


def _gather_rows(w, comm, root=0):
    """The values of w cell by cell (rows: input cell index) on rank `root` (None on the
    others; root None: on every rank)."""
    original, dofs = _cell_dofs(w)
    part = (original, w.x.array[dofs])
    parts = comm.allgather(part) if root is None else comm.gather(part, root=root)
    if parts is None:
        return None
    n_cells = sum(len(o) for o, _ in parts)
    full = np.full((n_cells, dofs.shape[1]), np.nan)
    for o, v in parts:
        full[o] = v
    if np.isnan(full).any():
        raise ConfigError("save_states", "the cells' input indices do not cover the "
                          "mesh (a refined mesh): its states cannot be saved")
    return full


def save_state(w, path: Path, comm):
    """The values of w cell by cell (rows: input cell index), gathered on rank 0 and
    written atomically (written to a temporary name, then renamed)."""
    full = _gather_rows(w, comm)
    if comm.rank == 0:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".part.npy")
        np.save(tmp, full)
        tmp.replace(path)


def load_state(w, path: Path):
    """Set w from a saved state of the same mesh and element, on any number of ranks."""
    original, dofs = _cell_dofs(w)
    full = np.load(path, mmap_mode="r")
    n_cells = w.function_space.mesh.topology.index_map(2).size_global
    if full.shape != (n_cells, dofs.shape[1]):
        raise ConfigError("row", f"state {path} is of {full.shape[0]} cells x "
                                 f"{full.shape[1]} dofs, the problem {n_cells} x "
                                 f"{dofs.shape[1]}: not this run's mesh and element")
    w.x.array[dofs] = full[original]
    w.x.scatter_forward()


def reflection_signs(W) -> np.ndarray:
    """The reflection y -> -y on the local dofs of a cell of W = V x Q (Cartesian u, any
    pressure): -1 on u_y (odd about the axis for a state symmetric about it), +1 else."""
    cell = W.dofmap.cell_dofs(0)
    odd = np.isin(cell, W.sub(0).sub(1).dofmap.cell_dofs(0))
    return np.where(odd, -1.0, 1.0)


def _set_reflected(w, half, source: str):
    original, dofs = _cell_dofs(w)
    n_cells = w.function_space.mesh.topology.index_map(2).size_global
    if half.shape != (n_cells // 2, dofs.shape[1]):
        raise ConfigError("row", f"state {source} is of {half.shape[0]} cells x "
                                 f"{half.shape[1]} dofs, the half of the full disk "
                                 f"{n_cells // 2} x {dofs.shape[1]}: not this mesh and element")
    full = reflect_rows(half, reflection_signs(w.function_space))
    w.x.array[dofs] = full[original]
    w.x.scatter_forward()


def load_reflected_state(w, path: Path):
    """Set w on the full disk from a saved state of the polar half disk of the same
    resolution and element (organoid.fem.mesh.reflect_rows), on any number of ranks."""
    _set_reflected(w, np.load(path, mmap_mode="r"), str(path))


def reflect_state(w_half, w_disk):
    """Set w_disk on the full disk to the state w_half of the polar half disk of the same
    resolution and element, and its mirror image (collective)."""
    _set_reflected(w_disk, _gather_rows(w_half, w_half.function_space.mesh.comm, root=None),
                   "of the half disk")


__all__ = ["save_state", "load_state", "load_reflected_state", "reflect_state",
           "reflection_signs",
           "state_path", "STATES"]
