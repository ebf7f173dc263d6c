"""Run outputs: OUT/observables.csv (one row per converged step, flushed), OUT/run.json
(parameters, mesh, solver and status; written at the start and rewritten at the end) and
XDMF fields.  CSV and JSON are written by rank 0 only; XDMF collectively.

fields.xdmf     on the mesh as computed (the computational rectangle (X1, X2) = (R, Theta)
                or the physical mesh): displacement u (Cartesian components, P1) and the
                pressure p (DG0, one value per cell).
deformed.xdmf   the same cells on the reference half disk X(xi) (polar-mapped geometry):
                the displacement u and the current position x = X + u, both P1; in ParaView
                "Warp By Vector" with u shows the deformed organoid.
"""
from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path

import numpy as np

from . import compat
from .energy import kinematics
from .mesh import reference_cartesian


def _is_root(comm) -> bool:
    return comm is None or comm.rank == 0


class CsvLog:
    """Appends rows to a CSV file, flushing each one (a crash keeps every finished row)."""

    def __init__(self, path, columns, comm=None, append=False):
        self.columns = list(columns)
        self._root = _is_root(comm)
        self._f = None
        if self._root:
            path = Path(path)
            fresh = not (append and path.exists())
            self._f = open(path, "w" if fresh else "a", newline="")
            self._w = csv.writer(self._f)
            if fresh:
                self._w.writerow(self.columns)
                self._f.flush()

    def write(self, row: dict):
        if self._f is None:
            return
        self._w.writerow([_fmt(row.get(c, "")) for c in self.columns])
        self._f.flush()
        os.fsync(self._f.fileno())

    def close(self):
        if self._f is not None:
            self._f.close()
            self._f = None


def _fmt(v):
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else str(v))
    return v


def read_csv(path) -> dict:
    """Columns of a CSV written by CsvLog as numpy arrays (float where possible)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    head, body = rows[0], rows[1:]
    out = {}
    for j, name in enumerate(head):
        col = [r[j] for r in body]
        try:  # an empty cell is a value the run did not have (e.g. no energy_th): NaN
            out[name] = np.array([float(x) if x != "" else math.nan for x in col])
        except ValueError:
            out[name] = np.array(col, dtype=object)
    return out


def write_json(path, data: dict, comm=None):
    """Atomic write (temporary file + rename) so that a reader never sees half a file."""
    if not _is_root(comm):
        return
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")
    with open(tmp, "w") as f:
        json.dump(data, f, indent=2, sort_keys=True, default=_json_default)
        f.write("\n")
    os.replace(tmp, path)


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


class FieldWriter:
    """XDMF time series of u, p (fields.xdmf) and of u, x on the polar-mapped mesh
    (deformed.xdmf).  `write(t)` writes the current state of w = (u, p) at time t (= g)."""

    def __init__(self, out_dir, om, w, dX=None):
        import dolfinx.fem as fem
        import ufl

        mesh = om.mesh
        self.comm = mesh.comm
        V1 = compat.vector_p2_space(mesh, 1)
        Q0 = compat.scalar_space(mesh, "DG", 0)
        u_ufl, p_ufl = ufl.split(w)
        _, _, x = kinematics(u_ufl, om, dX)
        self.u = fem.Function(V1, name="displacement")
        self.p = fem.Function(Q0, name="pressure")
        self.x = fem.Function(V1, name="position")
        self._pairs = [(self.u, compat.expression(u_ufl, V1)),
                       (self.p, compat.expression(p_ufl, Q0)),
                       (self.x, compat.expression(x, V1))]
        self._last = None
        out_dir = Path(out_dir)
        self.fields = compat.xdmf_file(self.comm, out_dir / "fields.xdmf", "w")
        self.fields.write_mesh(mesh)
        self.deformed = compat.xdmf_file(self.comm, out_dir / "deformed.xdmf", "w")
        geo = mesh.geometry.x
        saved = geo.copy()
        if om.computational:  # write the mesh on the reference half disk, then restore
            geo[:, :2] = reference_cartesian(saved.T, True)
        try:
            self.deformed.write_mesh(mesh)
        finally:
            geo[:] = saved

    def write(self, t: float):
        if t == self._last:  # XDMF/HDF5 refuses a second dataset at the same time
            return
        self._last = t
        for f, e in self._pairs:
            f.interpolate(e)
        self.fields.write_function(self.u, t)
        self.fields.write_function(self.p, t)
        self.deformed.write_function(self.u, t)
        self.deformed.write_function(self.x, t)

    def close(self):
        self.fields.close()
        self.deformed.close()


def deformed_cells(om, w, dX=None):
    """Deformed triangles for plotting: an array (n_cells, 7) of the current vertex
    positions x1, y1, x2, y2, x3, y3 (x = X + dX + u at the P1 vertices) and the cell's
    pressure p (DG0 interpolant), gathered on rank 0 (None on the other ranks)."""
    import dolfinx.fem as fem
    import ufl

    mesh = om.mesh
    V1 = compat.vector_p2_space(mesh, 1)
    Q0 = compat.scalar_space(mesh, "DG", 0)
    u_ufl, p_ufl = ufl.split(w)
    _, _, x = kinematics(u_ufl, om, dX)
    xf, pf = fem.Function(V1), fem.Function(Q0)
    xf.interpolate(compat.expression(x, V1))
    pf.interpolate(compat.expression(p_ufl, Q0))
    n = mesh.topology.index_map(mesh.topology.dim).size_local
    xv = xf.x.array.reshape(-1, 2)
    rows = np.empty((n, 7))
    for c in range(n):
        d = V1.dofmap.cell_dofs(c)
        rows[c, :6] = xv[d].ravel()
        rows[c, 6] = pf.x.array[Q0.dofmap.cell_dofs(c)[0]]
    parts = mesh.comm.gather(rows, root=0)
    return np.vstack(parts) if mesh.comm.rank == 0 else None
