"""Run outputs: OUT/observables.csv (one row per converged step, written whole and
fsync'ed), OUT/run.json (parameters, mesh, solver and status; written at the start and
rewritten at the end, atomically) and XDMF fields.  CSV and JSON are written by rank 0 only;
XDMF collectively.  A CSV row that rank 0 cannot write (a full disk) is cut off again and
raised as organoid.paths.OutputError on every rank alike, so that no rank waits for another.

fields.xdmf     on the mesh as computed (the computational rectangle (X1, X2) = (R, Theta)
                or the physical mesh): displacement u (Cartesian components, P1) and the
                pressure p (DG0, one value per cell).
deformed.xdmf   the same cells on the reference half disk X(xi) (polar-mapped geometry):
                the displacement u and the current position x = X + u, both P1; in ParaView
                "Warp By Vector" with u shows the deformed organoid.
"""
from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np

from ..paths import AppendFile, OutputError, as_output_error, atomic_write, disk_full
from . import compat
from .energy import kinematics
from .mesh import reference_cartesian


def _is_root(comm) -> bool:
    return comm is None or comm.rank == 0


def _line(values) -> str:
    buf = io.StringIO()
    csv.writer(buf).writerow(values)
    return buf.getvalue()


def agree(comm, error):
    """Raise rank 0's OutputError (None: none) on every rank of comm alike."""
    if comm is not None and comm.size > 1:
        args = None if error is None else (error.errno, error.strerror, error.filename)
        args = comm.bcast(args, root=0)
        error = None if args is None else OutputError(*args)
    if error is not None:
        raise error


def write_csv(path, columns, rows, comm=None):
    """A whole CSV rewritten at once (rank 0), to a temporary name and renamed: a reader or
    a full disk never leaves half a table.  Collective: an OSError is raised on every rank
    alike (OutputError)."""
    error = None
    if _is_root(comm):
        text = _line(columns) + "".join(_line([_fmt(r.get(c, "")) for c in columns])
                                        for r in rows)
        try:
            with atomic_write(Path(path)) as tmp:
                with open(tmp, "w", newline="") as f:
                    f.write(text)
        except OSError as e:
            error = as_output_error(e, path)
    agree(comm, error)


class CsvLog:
    """Appends rows to a CSV file, each written whole and fsync'ed (a crash or a full disk
    keeps every finished row, and never half of one).  Collective (rank 0 writes)."""

    def __init__(self, path, columns, comm=None, append=False):
        self.columns = list(columns)
        self.path = Path(path)
        self._comm = comm
        self._f = None
        error = None
        if _is_root(comm):
            try:
                fresh = not (append and self.path.exists())
                self._f = AppendFile(self.path, fresh=fresh)
                if fresh:
                    self._f.write(_line(self.columns))
            except OSError as e:
                error = as_output_error(e, self.path)
        agree(comm, error)

    def write(self, row: dict):
        error = None
        if self._f is not None:
            try:
                self._f.write(_line([_fmt(row.get(c, "")) for c in self.columns]))
            except OSError as e:
                error = as_output_error(e, self.path)
        agree(self._comm, error)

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
    """Atomic write (temporary file + rename) so that a reader never sees half a file; an
    OSError is raised as OutputError naming the file (rank 0 only: not collective)."""
    if not _is_root(comm):
        return
    text = json.dumps(data, indent=2, sort_keys=True, default=_json_default) + "\n"
    with atomic_write(Path(path)) as tmp:
        with open(tmp, "w") as f:
            f.write(text)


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
        self.failed = None
        self._closed = False
        out_dir = Path(out_dir)
        self._dir = out_dir
        compat.quiet_hdf5_errors()
        self.fields = self.deformed = None

        def open_files():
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

        try:
            self._guard(open_files)
        except OutputError:
            self.close()
            raise

    def write(self, t: float):
        if self.failed is not None or t == self._last:
            # XDMF/HDF5 refuses a second dataset at the same time; a broken file takes no more
            return
        self._last = t
        for f, e in self._pairs:
            f.interpolate(e)
        self._guard(lambda: (self.fields.write_function(self.u, t),
                             self.fields.write_function(self.p, t),
                             self.deformed.write_function(self.u, t),
                             self.deformed.write_function(self.x, t)))

    def close(self):
        """Close both files; if a write failed, remove them (an HDF5 file cut short by a
        full disk is not readable) and free their space for run.json."""
        if self._closed:
            return
        self._closed = True
        if self.failed is None:
            try:
                self._guard(lambda: (self.fields.close(), self.deformed.close()))
            except OutputError:
                pass  # self.failed is set: the files are removed below, the caller reports
            if self.failed is None:
                return
        else:
            for f in (self.fields, self.deformed):
                try:
                    if f is not None:
                        f.close()
                except (RuntimeError, OSError):
                    pass
        if self.comm.rank == 0:
            for name in FIELD_FILES:
                (self._dir / name).unlink(missing_ok=True)

    def _guard(self, action):
        """Run the collective HDF5 action; an error on any rank is the same OutputError
        on every rank (HDF5 reports a full disk as RuntimeError)."""
        error = None
        try:
            action()
        except (RuntimeError, OSError) as e:
            error = e
        failed = self.comm.allreduce(error is not None, op=compat.MPI.LOR)
        if not failed:
            return
        self.failed = _hdf5_error(self._dir / "fields.h5", error)
        raise self.failed


FIELD_FILES = ("fields.xdmf", "fields.h5", "deformed.xdmf", "deformed.h5")


def _hdf5_error(path: Path, error) -> OutputError:
    """An HDF5 failure as OutputError naming the file: ENOSPC if the disk is full."""
    import errno
    import os
    if isinstance(error, OSError):
        return as_output_error(error, path)
    if disk_full(path.parent):
        return OutputError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
    return OutputError(errno.EIO, f"HDF5 write failed ({error or 'on another rank'})",
                       str(path))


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
