"""States saved along a run and read back: `postbuckle --save-states` writes the state
vector of every row (OUT/states/row_NNNNN.npy, in the global dof numbering of the run's
mesh and partition), and `relax --from OUT --row N` rebuilds the run's problem from its
run.json (mesh, element, model, imperfection) and starts from that state.  The numbering
depends on the partition, so a state is read back with the number of MPI ranks that wrote
it (checked, with the number of dofs)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .config import ConfigError

STATES = "states"


def state_path(out, row: int) -> Path:
    return Path(out) / STATES / f"row_{int(row):05d}.npy"


def _owned(w):
    imap = w.function_space.dofmap.index_map
    bs = w.function_space.dofmap.index_map_bs
    start = imap.local_range[0] * bs
    return start, imap.size_local * bs, imap.size_global * bs


def save_state(w, path: Path, comm):
    """The owned values of w gathered on rank 0 in global order, written atomically."""
    start, n, size = _owned(w)
    parts = comm.gather((start, w.x.array[:n].copy()), root=0)
    if comm.rank == 0:
        full = np.empty(size)
        for s, v in parts:
            full[s:s + len(v)] = v
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".part.npy")
        np.save(tmp, full)
        tmp.replace(path)


def load_state(w, path: Path):
    """Set w from a saved state of the same size (every rank reads its owned block)."""
    start, n, size = _owned(w)
    full = np.load(path, mmap_mode="r")
    if full.shape != (size,):
        raise ConfigError("row", f"state {path} has {full.shape[0]} values, the problem "
                                 f"{size}: not this run's mesh and element")
    w.x.array[:n] = full[start:start + n]
    w.x.scatter_forward()


__all__ = ["save_state", "load_state", "state_path", "STATES"]
