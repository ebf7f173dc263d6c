"""The DOLFINx 0.5 specific calls, in one place (the rest of organoid.fem goes through here
where an API differs between DOLFINx releases)."""
from __future__ import annotations

import dolfinx
import dolfinx.fem
import dolfinx.fem.petsc
import dolfinx.io
import dolfinx.mesh
import ufl
from mpi4py import MPI
from petsc4py import PETSc

DOLFINX_VERSION = dolfinx.__version__


def function_space(mesh, element):
    """dolfinx.fem.FunctionSpace (0.5 name; later releases: functionspace)."""
    return dolfinx.fem.FunctionSpace(mesh, element)


def rectangle(comm, p0, p1, n, diagonal: str = "left_right"):
    """Structured triangle mesh of a rectangle; diagonal in {left, right, crossed,
    left_right (alternating), right_left}."""
    return dolfinx.mesh.create_rectangle(
        comm, [p0, p1], n, cell_type=dolfinx.mesh.CellType.triangle,
        diagonal=getattr(dolfinx.mesh.DiagonalType, diagonal))


def meshtags(mesh, dim, indices, values):
    return dolfinx.mesh.meshtags(mesh, dim, indices, values)


def read_gmsh_model(model, comm=MPI.COMM_WORLD, rank=0, gdim=2):
    """(mesh, cell_tags, facet_tags) from an in-memory gmsh model."""
    # a submodule dolfinx.io does not import, and it loads gmsh (0.4 s): only when used
    import dolfinx.io.gmshio
    return dolfinx.io.gmshio.model_to_mesh(model, comm, rank, gdim=gdim)


def quiet_hdf5_errors() -> None:
    """Switch off HDF5's automatic error printing (dozens of diagnostic lines per failed
    call, e.g. on a full disk): DOLFINx raises RuntimeError for the failure anyway.  Uses
    the HDF5 library DOLFINx loaded (H5Eset_auto2(H5E_DEFAULT, NULL, NULL)); a no-op where
    it cannot be found."""
    import ctypes
    try:
        with open("/proc/self/maps") as f:
            libs = {ln.split()[-1] for ln in f if "libhdf5" in ln and "_hl" not in ln
                    and ".so" in ln}
    except OSError:
        return
    for lib in libs:
        try:
            h5 = ctypes.CDLL(lib)
            h5.H5Eset_auto2.argtypes = [ctypes.c_int64, ctypes.c_void_p, ctypes.c_void_p]
            h5.H5Eset_auto2(0, None, None)
        except (OSError, AttributeError):
            pass


def xdmf_file(comm, filename, mode="w"):
    return dolfinx.io.XDMFFile(comm, str(filename), mode)


def form(expr, form_compiler_params: dict | None = None, **kw):
    """dolfinx.fem.form (0.5 keyword form_compiler_params; later: form_compiler_options)."""
    return dolfinx.fem.form(expr, form_compiler_params=form_compiler_params or {}, **kw)


def vector(f):
    """The PETSc vector of a Function (0.5: f.vector; later releases: f.x.petsc_vec)."""
    return f.vector


def expression(expr, V):
    """A dolfinx Expression evaluated at the interpolation points of V's element (0.5: a
    method; later releases: a property)."""
    return dolfinx.fem.Expression(expr, V.element.interpolation_points())


def constant(mesh, value):
    return dolfinx.fem.Constant(mesh, PETSc.ScalarType(value))


def vector_p2_space(mesh, degree: int = 2):
    """The continuous Lagrange vector space of the given degree (0.5 element syntax)."""
    return function_space(mesh, ufl.VectorElement("Lagrange", mesh.ufl_cell(), degree))


def scalar_space(mesh, family: str, degree: int):
    return function_space(mesh, ufl.FiniteElement(family, mesh.ufl_cell(), degree))


def assemble_scalar(form_, comm):
    """Global value of an assembled scalar form."""
    return comm.allreduce(dolfinx.fem.assemble_scalar(form_), op=MPI.SUM)


def mumps_available() -> bool:
    return "mumps" in PETSc.Sys.getPackageNames() if hasattr(PETSc.Sys, "getPackageNames") else True


__all__ = ["DOLFINX_VERSION", "function_space", "rectangle", "meshtags", "read_gmsh_model",
           "xdmf_file", "form", "vector", "expression", "constant", "vector_p2_space",
           "scalar_space", "assemble_scalar", "ufl", "MPI", "PETSc"]


def cpp_mesh(mesh):
    """The C++ mesh behind a dolfinx.mesh.Mesh (Debian's 0.5.2 wraps it as ``_mesh``)."""
    return getattr(mesh, "_mesh", mesh)


def cell_diameters(mesh, cells):
    """Largest vertex distance of each cell (dolfinx.cpp.mesh.h)."""
    import dolfinx.cpp.mesh as cm
    import numpy as np
    return cm.h(cpp_mesh(mesh), mesh.topology.dim, np.asarray(cells, dtype=np.int32))


def entity_nodes(mesh, dim, entities):
    """The geometry nodes (n, vertices per entity) of mesh entities of dimension dim
    (dolfinx.cpp.mesh.entities_to_geometry, unoriented)."""
    import dolfinx.cpp.mesh as cm
    import numpy as np
    return cm.entities_to_geometry(cpp_mesh(mesh), dim, np.asarray(entities, dtype=np.int32),
                                   False)


def midpoints(mesh, dim, entities):
    """Midpoints (n, 3) of mesh entities (0.5: dolfinx.mesh.compute_midpoints)."""
    return dolfinx.mesh.compute_midpoints(mesh, dim, entities)


def create_matrix_coupled(form_, coupled=None):
    """dolfinx.fem.petsc.create_matrix(form_) with, if `coupled` (global dof indices, the
    same on every rank) is given, every coupled row also preallocated in every coupled
    column (a dense block for couplings that are not mesh neighbours, e.g. contact).  The
    form's own pattern is read off one assembly; the matrix keeps dolfinx's local-to-global
    maps, so dolfinx assembles into it as into its own."""
    import numpy as np
    A = dolfinx.fem.petsc.create_matrix(form_)
    if coupled is None or len(coupled) == 0:
        return A
    if A.getBlockSize() != 1:
        # a blocked layout cannot take the scalar CSR below: allow extra nonzeros instead
        A.setOption(PETSc.Mat.Option.NEW_NONZERO_ALLOCATION_ERR, False)
        return A
    dolfinx.fem.petsc.assemble_matrix(A, form_)
    A.assemble()
    ia, ja, _ = A.getValuesCSR()
    r0, r1 = A.getOwnershipRange()
    coupled = np.unique(np.asarray(coupled, dtype=PETSc.IntType))
    mine = coupled[(coupled >= r0) & (coupled < r1)] - r0
    rows = [ja[ia[i]:ia[i + 1]] for i in range(r1 - r0)]
    for i in mine:
        rows[i] = np.union1d(rows[i], coupled)
    lengths = np.array([len(r) for r in rows], dtype=PETSc.IntType)
    ia2 = np.concatenate([[0], np.cumsum(lengths)]).astype(PETSc.IntType)
    ja2 = (np.concatenate(rows) if rows else np.zeros(0)).astype(PETSc.IntType)
    B = PETSc.Mat().createAIJ(size=A.getSizes(), csr=(ia2, ja2, np.zeros(len(ja2))),
                              comm=A.getComm())
    B.setLGMap(*A.getLGMap())
    B.setOption(PETSc.Mat.Option.NEW_NONZERO_ALLOCATION_ERR, True)
    B.assemble()
    A.destroy()
    return B
