"""Meshes of the computational domain (0, 1) x (0, pi) of Section 5.1 and of the physical
half disk / disk.  Facet and cell tags are the module constants below.

kinds
  polar        structured triangles on the computational rectangle, alternating diagonals
               (default; lumen graded towards X1 = alpha_R, cortex uniform)
  polar-right  the same with all diagonals one way
  gmsh         the paper's mesh (Fig. mesh), meshes/computational.geo: unstructured lumen
               refined linearly from X1 = 0 up to X1 = alpha_R, transfinite cortex
  halfdisk     physical half disk {|x| < 1, y > 0}, meshes/halfdisk.geo; tags SYM_BOTTOM
               (all of y = 0), INTERFACE, FREE.  No CENTRE facet: the centre condition must
               be imposed pointwise at the origin, which is a mesh vertex
  disk         full physical disk, meshes/disk.geo; tags INTERFACE, FREE.  The diameter
               y = 0 is an untagged internal curve, so the origin, (+-alpha_R, 0) and
               (+-1, 0) are mesh vertices (for pointwise rigid-motion constraints)

domains (the structured polar kinds)
  half         the computational rectangle (0, 1) x (0, pi): the half disk, symmetric about
               the x axis (SYM_BOTTOM, SYM_TOP); default
  disk         the whole circle (0, 1) x (0, 2 pi), kind polar only: the half rectangle's
               cells (the same arrays, in the same order) and their mirror images
               Theta -> 2 pi - Theta, glued along Theta = 0 = 2 pi into one periodic mesh.
               Its restriction to Theta <= pi is the half mesh, so a state symmetric about
               the axis carries over by reflection (`reflect_rows`) and both compare
               exactly.  A vertex has one coordinate, so the glued vertices sit at
               Theta = 0 and the cells of the last column (the `seam`) span Theta in
               (0, 2 pi - h) in the mesh coordinates; `OrganoidMesh.xi`, a DG1 field of
               the true (R, Theta) of every cell (Theta = 2 pi at the seam's glued
               vertices), is the reference coordinate the energy is written in (the
               kinematics are chart invariant, so the seam cells integrate exactly as
               their true cells), and `interpolate`, `dof_coordinates` evaluate the seam
               cells with the true coordinates.  No symmetry lines: tags CENTRE,
               INTERFACE, FREE.

The gmsh kinds are generated on rank 0 of the communicator from the .geo sources in
meshes/ (package data organoid.meshes; parameters set through ONELAB, so `gmsh -2
-setnumber alpha_R 0.9 meshes/<name>.geo` gives the same mesh) and distributed by dolfinx.  Sizes are measured
by `mesh_stats` in the mesh's own coordinates (computational for polar*/gmsh).

`write_msh` writes every kind: the gmsh kinds straight from gmsh, the structured polar
kinds as a discrete gmsh model with the same physical groups; `read_msh` reads such a file
back (dolfinx.io.gmshio.read_from_msh is broken in Debian's DOLFINx 0.5.2).  `describe`
gives the one-line summary (cells, h_min, h_max) for the `organoid mesh` command.
"""
from __future__ import annotations

import math

import contextlib
import importlib.resources
import re
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..params import ParameterError, Params
from ..paths import atomic_write, check_complete
from . import compat

from .tags import (CELL_NAMES, CENTRE, CORTEX, FACET_NAMES, FREE, INTERFACE,  # noqa: F401
                   LUMEN, SYM_BOTTOM, SYM_TOP)

RESOLUTIONS = {
    # n_theta: cells along X2 in (0, pi); n_lumen / n_cortex: cells across each layer
    "coarse": dict(n_theta=40, n_lumen=6, n_cortex=8),
    "default": dict(n_theta=96, n_lumen=12, n_cortex=24),
    "fine": dict(n_theta=192, n_lumen=20, n_cortex=48),
}
# kind "gmsh" (meshes/computational.geo).  "default" is tuned to the paper's Fig. mesh
# caption at alpha_R = 0.9 (h_max 0.2488, h_min 0.0017; measured here 0.2455, 0.00172):
# h_centre sets h_max, and h_min is set by the lumen triangles on the interface, whose
# spacing pi/n_theta is shared with the cortex.  "fine" halves every size.
GMSH_RESOLUTIONS = {
    "coarse": dict(h_centre=0.4, n_theta=48, h_radial=0.025),
    "default": dict(h_centre=0.24, n_theta=1550, h_radial=0.005),
    "fine": dict(h_centre=0.12, n_theta=3100, h_radial=0.0025),
}
# The ball (geometry "sphere", organoid.fem.energy.BALL) has a flat band of interface modes:
# g_l within a few per cent of g_cr for every l up to the flat-interface limit
# (docs/theory/sphere.md).  Every degree the mesh represents along Theta (l up to ~ n_theta/3)
# must then be resolved across the interface too, where it decays over ~ alpha_R / l: a
# radial spacing h_r with n_theta h_r > ~0.5 puts under-resolved high-l interface modes below
# g_cr (spurious negative directions; measured at (0.8, 1.0): n_theta h_r = 1.0 has them
# from g = 1.63, 0.5 and 0.12 none below the Stroh g_cr = 1.6744).  So the radial spacing is
# kappa / n_theta; n_theta resolves the critical degree (cells_per_wavelength of P_l, whose
# wavelength in Theta is 2 pi / (l + 1/2)); the lumen is graded with ratio <= LUMEN_RATIO.
BALL_RESOLUTIONS = {
    "coarse": dict(n_theta=24, cells_per_wavelength=8, kappa=0.5),
    "default": dict(n_theta=32, cells_per_wavelength=8, kappa=0.25),
    "fine": dict(n_theta=48, cells_per_wavelength=12, kappa=0.125),
}
LUMEN_RATIO = 1.2
GEOMETRIES = ("disk", "sphere")
POLAR_KINDS = ("polar", "polar-right")
GMSH_KINDS = ("gmsh", "halfdisk", "disk")
KINDS = POLAR_KINDS + GMSH_KINDS
COMPUTATIONAL_KINDS = ("polar", "polar-right", "gmsh")
DOMAINS = ("half", "disk")
DEFAULT_DOMAIN = "half"


def check_domain(domain: str, kind: str = "polar") -> str:
    """The computational domain, validated against the mesh kind (the full disk is
    built from the structured polar mesh only)."""
    if domain not in DOMAINS:
        raise ParameterError(f"domain must be one of {', '.join(DOMAINS)}, got {domain!r}")
    if domain == "disk" and kind != "polar":
        raise ParameterError(f"the full-disk domain needs mesh kind polar, got {kind!r}")
    return domain

# The .geo sources ship as the package organoid.meshes (meshes/ in the source tree), so that
# installed and editable packages alike find them.
MESH_DIR = Path(str(importlib.resources.files("organoid.meshes")))
_GEO_FILES = {"gmsh": "computational.geo", "halfdisk": "halfdisk.geo", "disk": "disk.geo"}


@dataclass(frozen=True)
class MeshSpec:
    alpha_R: float
    resolution: str = "default"
    kind: str = "polar"
    resolve_mode: int | None = None  # polar kinds: refine along Theta for this wavenumber
    geometry: str = "disk"   # "sphere": the ball's layout (BALL_RESOLUTIONS, polar kinds)
    domain: str = DEFAULT_DOMAIN     # half (the computational rectangle) or disk

    def __post_init__(self):
        if self.geometry not in GEOMETRIES:
            raise ParameterError(f"mesh geometry must be one of {', '.join(GEOMETRIES)}, got "
                                 f"{self.geometry!r}")
        if self.geometry == "sphere" and self.kind not in POLAR_KINDS:
            raise ParameterError(f"the ball's meshes are the structured polar kinds "
                                 f"({', '.join(POLAR_KINDS)}), got {self.kind!r}")
        object.__setattr__(self, "alpha_R", Params(self.alpha_R).alpha_R)  # validates
        if self.resolve_mode is not None and (int(self.resolve_mode) != self.resolve_mode
                                              or self.resolve_mode < 2):
            raise ParameterError(f"resolve_mode must be an integer >= 2, got {self.resolve_mode!r}")
        if self.resolution not in RESOLUTIONS:
            raise ParameterError(
                f"resolution must be one of {', '.join(RESOLUTIONS)}, got {self.resolution!r}")
        if self.kind not in KINDS:
            raise ParameterError(f"mesh kind must be one of {', '.join(KINDS)}, got {self.kind!r}")
        check_domain(self.domain, self.kind)
        if self.geometry == "sphere" and self.domain != "half":
            raise ParameterError("the ball's meridional half plane has no full-disk domain")

    @property
    def computational(self) -> bool:
        return self.kind in COMPUTATIONAL_KINDS

    @property
    def full(self) -> bool:
        """The computational mesh covers the whole circle (domain disk)."""
        return self.domain == "disk"


@dataclass
class OrganoidMesh:
    mesh: object
    cell_tags: object
    facet_tags: object
    spec: MeshSpec
    computational: bool  # True: coordinates are (X1, X2) = (R, Theta); False: physical x, y
    # (depth, levels[, Theta windows]) of the last refine_near_surface, () if none
    refinement: tuple = ()
    # domain disk: the true (R, Theta) of every cell (DG1 vector Function) and the local
    # cells of the seam (owned and ghost); None on every other mesh
    xi: object = None
    seam: object = None

    def stats(self) -> dict:
        return mesh_stats(self.mesh, self)

    @property
    def full(self) -> bool:
        return self.spec.full


def refine_near_surface(om: OrganoidMesh, depth: float, levels: int = 1,
                        theta_windows=None) -> OrganoidMesh:
    """Local refinement where the furrows form: the cells of the cortex within `depth`
    (a fraction of the cortex thickness 1 - alpha_R) of the free boundary, optionally only
    for Theta in any of theta_windows [(lo, hi), ...], are
    refined `levels` times (DOLFINx `refine`, marked edges: conforming, no hanging nodes;
    redistribute=False, so that every child stays on its parent's rank, which
    organoid.numerics.transfer relies on), and the tags are recomputed from the geometry.
    Computational meshes only: the half rectangle, or the full disk (whose Theta windows
    then lie in [0, 2 pi)).  Collective."""
    import dolfinx.mesh as dm
    if not om.computational:
        raise ParameterError("refine_near_surface needs a computational mesh ((R, Theta) "
                             "coordinates: the half rectangle or the full disk)")
    if not (0 < depth <= 1) or int(levels) != levels or levels < 1:
        raise ParameterError(f"need 0 < depth <= 1 and an integer levels >= 1, got "
                             f"{depth!r}, {levels!r}")
    windows = list(theta_windows) if theta_windows is not None else [(-1.0, 7.0)]
    if any(not (lo < hi) for lo, hi in windows):
        raise ParameterError(f"each Theta window needs lo < hi, got {windows!r}")
    aR = om.spec.alpha_R
    r0 = 1.0 - depth * (1.0 - aR)

    def marked(x):
        inside = np.zeros(x.shape[1], dtype=bool)
        for lo, hi in windows:  # a window across Theta = 0 of the full disk too
            for t in (x[1], x[1] + 2 * np.pi, x[1] - 2 * np.pi):
                inside |= (t >= lo - 1e-12) & (t <= hi + 1e-12)
        return (x[0] >= r0 - 1e-12) & inside

    mesh = om.mesh
    for _ in range(int(levels)):
        tdim = mesh.topology.dim
        cells = dm.locate_entities(mesh, tdim, marked)
        mesh.topology.create_entities(1)
        edges = dm.compute_incident_entities(mesh, cells, tdim, 1)
        mesh = _refine_glued(mesh, edges) if om.full else \
            dm.refine(mesh, edges, redistribute=False)
    cell_tags, facet_tags = _tag(mesh, aR)
    record = (float(depth), int(levels))
    if theta_windows is not None:
        record += ([[float(lo), float(hi)] for lo, hi in windows],)
    if not om.full:
        return OrganoidMesh(mesh, cell_tags, facet_tags, om.spec, computational=True,
                            refinement=record)
    fine = OrganoidMesh(mesh, cell_tags, facet_tags, om.spec, computational=True,
                        refinement=record, seam=_seam_cells(mesh))
    fine.xi = _true_coordinates(fine)
    return fine


def _annulus(polar):
    """The points (R, Theta) (n, 2) at (1 + R) e^{i Theta}: an embedding of the disk's
    computational coordinates without the cut at Theta = 0 (and without R = 0 collapsed)."""
    return (1.0 + polar[:, :1]) * np.column_stack([np.cos(polar[:, 1]), np.sin(polar[:, 1])])


def _refine_glued(mesh, edges):
    """dolfinx refine (redistribute=False) of the full disk's glued mesh at `edges`, every
    new vertex at the (R, Theta) midpoint of its edge.  Refined in the glued coordinates
    themselves, an edge across Theta = 0 (from 0 to 2 pi - h) would get its midpoint at
    Theta ~ pi; so the mesh is refined in the annulus embedding, where no edge crosses a
    cut, and each vertex of the refined mesh is then matched (to round-off) with an old
    vertex or with the chord midpoint of an old edge, and given its (R, Theta)."""
    import dolfinx.mesh as dm
    from scipy.spatial import cKDTree
    geo = mesh.geometry.x
    polar = geo[:, :2].copy()
    mesh.topology.create_entities(1)
    imap = mesh.topology.index_map(1)
    all_edges = np.arange(imap.size_local + imap.num_ghosts, dtype=np.int32)
    ends = polar[compat.entity_nodes(mesh, 1, all_edges)]   # (n, 2 ends, 2)
    T = ends[:, :, 1].copy()
    across = np.abs(T[:, 0] - T[:, 1]) > np.pi       # an edge of the glue: its 0 is 2 pi
    T[across] = np.where(T[across] < _ON_AXIS, 2 * np.pi, T[across])
    mid = np.column_stack([ends[:, :, 0].mean(axis=1), np.mod(T.mean(axis=1), 2 * np.pi)])
    chord = 0.5 * (_annulus(ends[:, 0]) + _annulus(ends[:, 1]))
    known = np.vstack([polar, mid])
    tree = cKDTree(np.vstack([_annulus(polar), chord]))
    geo[:, :2] = _annulus(polar)
    try:
        fine = dm.refine(mesh, edges, redistribute=False)
    finally:
        geo[:, :2] = polar
    x = fine.geometry.x
    dist, which = tree.query(x[:, :2])
    if x.shape[0] and float(np.max(dist)) > 1e-9:
        raise RuntimeError("refining the full disk: a new vertex matches no old vertex or "
                           f"edge midpoint (distance {float(np.max(dist)):.3g})")
    x[:, :2] = known[which]
    x[np.abs(x[:, 1] - 2 * np.pi) < _ON_AXIS, 1] = 0.0
    return fine


def _glued_cells(mesh):
    """(touching, across): for every local cell of the full disk, whether it has a vertex
    on the glued line Theta = 0, and whether it lies across it (its other vertices near
    2 pi: the seam)."""
    nodes = mesh.geometry.dofmap.array.reshape(-1, 3)
    T = mesh.geometry.x[nodes, 1]
    touching = np.min(T, axis=1) < _ON_AXIS
    return touching, touching & (np.max(T, axis=1) > np.pi)


def _seam_cells(mesh):
    """The local cells of the full disk across the glued line Theta = 0 (2 pi)."""
    return np.nonzero(_glued_cells(mesh)[1])[0].astype(np.int32)


# Cells per circumferential wavelength asked for by resolve_mode.  The cross-validation
# (paper/figures/crossval_table.md) measured the interface modes m ~ 53 at alpha_R = 0.95:
# 3.6 cells per wavelength put the FE threshold 0.9-1.7 % high, 7.2 cells within 0.1 %.
CELLS_PER_WAVELENGTH = 8


def reference_polar(xi, computational: bool):
    """(R, Theta) of mesh points xi (shape (3, n) or (2, n), as dolfinx passes them): the
    numpy twin of organoid.fem.energy.reference_map."""
    if computational:
        return xi[0], xi[1]
    return np.hypot(xi[0], xi[1]), np.arctan2(xi[1], xi[0])


def reference_cartesian(xi, computational: bool):
    """Reference positions X(xi), shape (n, 2) (numpy twin of energy.reference_map)."""
    if computational:
        return np.stack([xi[0] * np.cos(xi[1]), xi[0] * np.sin(xi[1])], axis=-1)
    return np.stack([xi[0], xi[1]], axis=-1)


def theta_cells(resolution: str, resolve_mode: int | None = None, full: bool = False) -> int:
    """Cells along X2: on (0, pi) (full False) or around the whole circle (0, 2 pi).

    Without resolve_mode the resolution's count (doubled on the full circle).  With it, the
    count is raised so that a mode cos(m X2) gets CELLS_PER_WAVELENGTH cells per wavelength,
    and made a multiple of 2 m on the circle (of lcm(m, 2) on the half), so that the
    discrete problem keeps the pattern's dihedral symmetry: the alternating diagonals have
    period two cells, a rotation by 2 pi / m shifts them by an even number of cells, and
    the rotation by pi (with the reflection about the axis: Theta -> pi - Theta) too.  With
    a count that is no multiple of m the pattern's symmetry is broken and its pitchfork
    bifurcations unfold."""
    n = RESOLUTIONS[resolution]["n_theta"]
    if resolve_mode is not None:
        m = int(resolve_mode)
        need = max(n, math.ceil(CELLS_PER_WAVELENGTH * m / 2))
        step = math.lcm(m, 2)
        n = step * math.ceil(need / step)
    return 2 * n if full else n


def ball_cells(alpha_R: float, resolution: str = "default",
               resolve_degree: int | None = None) -> dict:
    """(n_theta, n_lumen, n_cortex) of the ball's polar mesh (BALL_RESOLUTIONS): n_theta
    cells on (0, pi) resolving the degree resolve_degree (even count), the radial spacing
    kappa / n_theta in the cortex and at the interface, the lumen graded geometrically
    (ratio <= LUMEN_RATIO) towards the centre."""
    res = BALL_RESOLUTIONS[resolution]
    n = res["n_theta"]
    if resolve_degree is not None:
        n = max(n, math.ceil(res["cells_per_wavelength"] * (resolve_degree + 0.5) / 2))
    n += n % 2
    h = res["kappa"] / n
    n_cortex = math.ceil((1.0 - alpha_R) / h)
    h_c = (1.0 - alpha_R) / n_cortex
    q = LUMEN_RATIO
    n_lumen = max(2, math.ceil(math.log(1 + alpha_R * (q - 1) / h_c) / math.log(q)))
    return dict(n_theta=n, n_lumen=n_lumen, n_cortex=n_cortex)


def build_mesh(alpha_R: float, resolution: str = "default", kind: str = "polar",
               comm=None, resolve_mode: int | None = None,
               geometry: str = "disk", domain: str = DEFAULT_DOMAIN) -> OrganoidMesh:
    """Deterministic tagged mesh of the given kind (see the module docstring).  Collective.

    resolve_mode (polar kinds): refine along Theta so that the wavenumber resolve_mode has
    CELLS_PER_WAVELENGTH cells per wavelength (the interface modes reach m ~ 55), with a
    cell count that is a multiple of it (theta_cells); the radial layout is unchanged.
    Ignored by the gmsh kinds.  geometry "sphere": the meridional half plane of the ball,
    laid out by `ball_cells` (resolve_mode is then the critical degree l).  domain
    (DOMAINS): the half rectangle or the full disk (kind polar; 2 theta_cells cells around
    the circle, a multiple of 2 resolve_mode)."""
    comm = compat.MPI.COMM_WORLD if comm is None else comm
    spec = MeshSpec(alpha_R, resolution, kind, resolve_mode, geometry=geometry, domain=domain)
    if kind in GMSH_KINDS:
        mesh, cell_tags, facet_tags = _on_root_with_gmsh(comm, lambda g: _generate(g, spec),
                                                         to_dolfinx=True)
        return OrganoidMesh(mesh, cell_tags, facet_tags, spec, computational=spec.computational)
    if spec.full:
        return _disk_mesh(spec, comm)
    mesh = _half_rectangle(spec, comm)
    cell_tags, facet_tags = _tag(mesh, spec.alpha_R)
    return OrganoidMesh(mesh, cell_tags, facet_tags, spec, computational=True)


def _half_rectangle(spec: MeshSpec, comm):
    """The structured mesh of (0, 1) x (0, pi), the X1 lattice graded (_radial_nodes; the
    ball's layout by ball_cells)."""
    if spec.geometry == "sphere":
        res = ball_cells(spec.alpha_R, spec.resolution, spec.resolve_mode)
        n_theta = res["n_theta"]
    else:
        res = RESOLUTIONS[spec.resolution]
        n_theta = theta_cells(spec.resolution, spec.resolve_mode)
    nodes = _radial_nodes(spec.alpha_R, res["n_lumen"], res["n_cortex"])
    n1 = len(nodes) - 1
    diag = "left_right" if spec.kind == "polar" else "right"
    mesh = compat.rectangle(comm, [0.0, 0.0], [1.0, np.pi], [n1, n_theta], diagonal=diag)
    # Map the uniform X1 lattice onto the graded nodes (piecewise linear, exact at nodes).
    x = mesh.geometry.x
    x[:, 0] = np.interp(x[:, 0], np.linspace(0.0, 1.0, n1 + 1), nodes)
    return mesh


# a vertex with |Theta| below this lies on Theta = 0 (the glued line of the full disk)
_ON_AXIS = 1e-10


def disk_arrays(spec: MeshSpec):
    """(x (n, 2), cells (2 N, 3), N) of the full-disk mesh: the half rectangle's vertices
    and its cells in their input order and vertex order (cells[:N]), then the mirror image
    of each (cells[N:], the same order), vertices on Theta = 0 and pi shared (Theta = 2 pi
    is Theta = 0)."""
    half = _half_rectangle(replace(spec, domain="half"), compat.MPI.COMM_SELF)
    x = half.geometry.x[:, :2].copy()
    local = half.geometry.dofmap.array.reshape(-1, 3)
    cells = np.empty_like(local)
    cells[np.asarray(half.topology.original_cell_index)] = local
    T = x[:, 1]
    inner = np.nonzero((T > _ON_AXIS) & (T < np.pi - 1e-10))[0]
    mirror = np.arange(len(x))
    mirror[inner] = len(x) + np.arange(len(inner))
    x = np.vstack([x, np.column_stack([x[inner, 0], 2 * np.pi - x[inner, 1]])])
    return x, np.vstack([cells, mirror[cells]]).astype(np.int64), len(cells)


def _disk_mesh(spec: MeshSpec, comm) -> OrganoidMesh:
    import ufl
    import dolfinx.mesh as dm
    if comm.rank == 0:
        x, cells, _ = disk_arrays(spec)
    else:
        x, cells = np.zeros((0, 2)), np.zeros((0, 3), dtype=np.int64)
    domain = ufl.Mesh(ufl.VectorElement("Lagrange", ufl.triangle, 1))
    mesh = dm.create_mesh(comm, cells, x, domain)
    cell_tags, facet_tags = _tag(mesh, spec.alpha_R)
    om = OrganoidMesh(mesh, cell_tags, facet_tags, spec, computational=True,
                      seam=_seam_cells(mesh))
    om.xi = _true_coordinates(om)
    return om


@contextlib.contextmanager
def unwrapped(om: OrganoidMesh):
    """The mesh geometry with the glued vertices at Theta = 2 pi for the block: the seam
    cells then have their true coordinates (and the first column does not: use it on the
    seam cells only).  A no-op on every mesh but the full disk."""
    if om.seam is None:
        yield
        return
    geo = om.mesh.geometry.x
    glued = np.nonzero(np.abs(geo[:, 1]) < _ON_AXIS)[0]
    geo[glued, 1] = 2 * np.pi
    try:
        yield
    finally:
        geo[glued, 1] = 0.0


def interpolate(f, values, om: OrganoidMesh, cells=None):
    """f.interpolate(values) of a callable of the reference coordinates (X1, X2) (or x, y)
    that is right on the full disk's seam too (values must be 2 pi periodic in X2 there).
    cells: the local cells to interpolate on (None: all)."""
    if cells is None:
        f.interpolate(values)
    else:
        f.interpolate(values, cells=cells)
    if om.seam is not None:
        seam = om.seam if cells is None else np.intersect1d(om.seam, cells).astype(np.int32)
        with unwrapped(om):
            f.interpolate(values, cells=seam)


def transfer_refined(w, V, om_from: OrganoidMesh, om_to: OrganoidMesh):
    """organoid.numerics.transfer.transfer of w (on om_from) onto V (on om_to, a
    refine_near_surface of om_from), right on the full disk's seam too: there the cells
    whose true midpoint has Theta < pi are carried in the glued coordinates from parents
    off the seam, the rest in the unwrapped ones (glued vertices at 2 pi) from parents
    that do not touch the glue from the other side (Theta near 0), so that every cell is
    carried in coordinates that are true on it and on its parent."""
    from ..numerics.transfer import transfer
    if om_from.seam is None:
        return transfer(w, V)
    mesh = om_to.mesh
    tdim = mesh.topology.dim
    imap = mesh.topology.index_map(tdim)
    cells = np.arange(imap.size_local + imap.num_ghosts, dtype=np.int32)
    mid = compat.midpoints(mesh, tdim, cells)[:, 1]
    with unwrapped(om_to):  # the seam cells' true midpoints
        mid[om_to.seam] = compat.midpoints(mesh, tdim, om_to.seam)[:, 1]
    low, high = cells[mid < np.pi], cells[mid >= np.pi]
    touching, across = _glued_cells(om_from.mesh)
    first = np.nonzero(touching & ~across)[0]    # the glue's other side: Theta in [0, h]
    out = transfer(w, V, cells=low, exclude=om_from.seam)
    with unwrapped(om_from), unwrapped(om_to):
        return transfer(w, V, cells=high, exclude=first, out=out)


def dof_coordinates(V, om: OrganoidMesh):
    """V.tabulate_dof_coordinates() with the true coordinates of the seam cells' dofs on
    the full disk (Theta in [0, 2 pi))."""
    xyz = V.tabulate_dof_coordinates()
    if om.seam is None:
        return xyz
    with unwrapped(om):
        true = V.tabulate_dof_coordinates()
    dofs = np.unique(np.concatenate([V.dofmap.cell_dofs(c) for c in om.seam]
                                    + [np.zeros(0, dtype=np.int32)]))
    xyz[dofs] = true[dofs]
    xyz[:, 1] = np.mod(xyz[:, 1], 2 * np.pi)
    xyz[np.abs(xyz[:, 1] - 2 * np.pi) < _ON_AXIS, 1] = 0.0
    return xyz


def _true_coordinates(om: OrganoidMesh):
    """The DG1 vector field (R, Theta) of every cell of the full disk, Theta = 2 pi at the
    seam cells' glued vertices."""
    import dolfinx.fem as fem
    import ufl
    V = compat.function_space(om.mesh, ufl.VectorElement("DG", om.mesh.ufl_cell(), 1))
    xi = fem.Function(V, name="xi")
    xi.x.array[:] = dof_coordinates(V, om)[:, :2].ravel()
    # dof_coordinates folds Theta into [0, 2 pi); the seam cells need 2 pi at the glue
    vals = xi.x.array.reshape(-1, 2)
    for c in om.seam:
        d = V.dofmap.cell_dofs(c)
        on = d[np.abs(vals[d, 1]) < _ON_AXIS]
        vals[on, 1] = 2 * np.pi
    xi.x.scatter_forward()
    return xi


def reflect_rows(rows: np.ndarray, sign: np.ndarray) -> np.ndarray:
    """A state saved cell by cell on the half rectangle (organoid.drivers.states: one row
    of local dofs per input cell) carried onto the full disk by the reflection y -> -y:
    the half's rows, then each row times `sign` (the reflection's action on a cell's local
    dofs: -1 on u_y, the component odd about the axis) for the mirror cells (disk_arrays
    builds them in the same order with the same local vertex order)."""
    rows = np.asarray(rows)
    return np.vstack([rows, rows * np.asarray(sign)[None, :]])


def write_msh(alpha_R: float, resolution: str, kind: str, path, *, comm=None) -> Path:
    """Write the mesh of the given kind to a gmsh .msh file (MSH 4.1) with the organoid
    tags as physical groups; returns the path.  Collective; rank 0 writes."""
    comm = compat.MPI.COMM_WORLD if comm is None else comm
    spec = MeshSpec(alpha_R, resolution, kind)
    path = Path(path)
    if path.suffix != ".msh":
        raise ParameterError(f"mesh file must end in .msh, got {str(path)!r}")
    make = _generate if kind in GMSH_KINDS else _polar_to_gmsh

    def generate_and_write(gmsh):
        make(gmsh, spec)
        path.parent.mkdir(parents=True, exist_ok=True)
        gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
        # gmsh reports no write error (a full disk leaves a truncated file behind): write a
        # temporary file, check that it is complete, then rename it
        with atomic_write(path) as tmp:
            gmsh.write(str(tmp))
            check_complete(tmp, b"$End", path)

    _on_root_with_gmsh(comm, generate_and_write, to_dolfinx=False)
    return path


def read_msh(path, comm=None):
    """(mesh, cell_tags, facet_tags) from a .msh file written by `write_msh` (a working
    stand-in for dolfinx.io.gmshio.read_from_msh, which is broken in DOLFINx 0.5.2)."""
    comm = compat.MPI.COMM_WORLD if comm is None else comm
    path = Path(path)

    def load(gmsh):
        if not path.is_file():  # checked on rank 0, raised on every rank
            raise FileNotFoundError(f"no mesh file {str(path)!r}")
        gmsh.merge(str(path))

    return _on_root_with_gmsh(comm, load, to_dolfinx=True)


def describe(om: OrganoidMesh) -> str:
    """One line with the kind, cell count, h_min and h_max.  Collective."""
    s = om.stats()
    coords = "computational (X1, X2)" if om.computational else "physical (x, y)"
    return (f"{om.spec.kind} mesh, alpha_R = {om.spec.alpha_R:g}, resolution "
            f"{om.spec.resolution}: {s['cells']} triangles, h_min = {s['h_min']:.4g}, "
            f"h_max = {s['h_max']:.4g} (max vertex distance, {coords} coordinates)")


def mesh_stats(mesh, om: OrganoidMesh | None = None) -> dict:
    """Global cell count and min/max cell diameter (in the mesh's own coordinates; the full
    disk's seam cells with their true coordinates)."""
    tdim = mesh.topology.dim
    imap = mesh.topology.index_map(tdim)
    n = imap.size_local
    h = compat.cell_diameters(mesh, np.arange(n)) if n else np.array([np.inf, -np.inf])
    if om is not None and om.seam is not None and n:
        seam = om.seam[om.seam < n]
        with unwrapped(om):
            h[seam] = compat.cell_diameters(mesh, seam) if len(seam) else h[seam]
    comm = mesh.comm
    return {"cells": comm.allreduce(n),
            "h_min": comm.allreduce(float(np.min(h)), op=compat.MPI.MIN),
            "h_max": comm.allreduce(float(np.max(h)), op=compat.MPI.MAX)}


def geo_parameters(spec: MeshSpec) -> dict:
    """The ONELAB parameters ("Parameters/<name>") of the .geo source of a gmsh kind."""
    if spec.kind == "gmsh":
        return {"alpha_R": spec.alpha_R, **GMSH_RESOLUTIONS[spec.resolution]}
    if spec.kind in ("halfdisk", "disk"):
        # boundary spacing of the structured polar mesh at the same resolution
        return {"alpha_R": spec.alpha_R, "n_theta": RESOLUTIONS[spec.resolution]["n_theta"]}
    raise ParameterError(f"mesh kind {spec.kind!r} has no .geo source; gmsh kinds are "
                         f"{', '.join(GMSH_KINDS)}")


def geo_path(kind: str) -> Path:
    if kind not in _GEO_FILES:
        raise ParameterError(f"mesh kind {kind!r} has no .geo source; gmsh kinds are "
                             f"{', '.join(GMSH_KINDS)}")
    path = MESH_DIR / _GEO_FILES[kind]
    if not path.is_file():
        raise FileNotFoundError(f"gmsh source {path} not found (package data organoid.meshes; "
                                f"reinstall the package)")
    return path


# ---------------------------------------------------------------------------------------
# structured polar kinds

def _radial_nodes(alpha_R, n_lumen, n_cortex):
    """Node positions in X1: geometric grading in the lumen so that its last cell matches
    the cortex spacing, uniform in the cortex (the structured cortex of Section 5.1)."""
    h_c = (1.0 - alpha_R) / n_cortex
    # solve for the ratio q with sum_{k<n} h_c q^k = alpha_R (cells shrink towards alpha_R)
    lo, hi = 1.0 + 1e-12, 10.0
    for _ in range(200):
        q = 0.5 * (lo + hi)
        if h_c * (q**n_lumen - 1) / (q - 1) > alpha_R:
            hi = q
        else:
            lo = q
    sizes = h_c * q ** np.arange(n_lumen)[::-1]
    lumen = np.concatenate([[0.0], np.cumsum(sizes)])
    lumen *= alpha_R / lumen[-1]
    cortex = np.linspace(alpha_R, 1.0, n_cortex + 1)
    return np.concatenate([lumen, cortex[1:]])


def _tag(mesh, alpha_R):
    import dolfinx.mesh as dm
    tdim = mesh.topology.dim
    mesh.topology.create_connectivity(tdim - 1, tdim)
    eps = 1e-10
    markers = [
        (CENTRE, lambda x: np.isclose(x[0], 0.0, atol=eps)),
        (SYM_BOTTOM, lambda x: np.isclose(x[1], 0.0, atol=eps)),
        (SYM_TOP, lambda x: np.isclose(x[1], np.pi, atol=eps)),
        (FREE, lambda x: np.isclose(x[0], 1.0, atol=eps)),
    ]
    idx, val = [], []
    for tag, f in markers:
        facets = dm.locate_entities_boundary(mesh, tdim - 1, f)
        idx.append(facets)
        val.append(np.full(len(facets), tag, dtype=np.int32))
    interface = dm.locate_entities(mesh, tdim - 1, lambda x: np.isclose(x[0], alpha_R, atol=1e-9))
    idx.append(interface)
    val.append(np.full(len(interface), INTERFACE, dtype=np.int32))
    idx = np.concatenate(idx).astype(np.int32)
    val = np.concatenate(val)
    order = np.argsort(idx, kind="stable")
    idx, val = idx[order], val[order]
    # a facet at a corner can be found by two markers; keep the first (np.unique keeps first)
    idx, first = np.unique(idx, return_index=True)
    facet_tags = compat.meshtags(mesh, tdim - 1, idx, val[first])
    cells_c = dm.locate_entities(mesh, tdim, lambda x: x[0] >= alpha_R - 1e-12)
    n_local = mesh.topology.index_map(tdim).size_local + mesh.topology.index_map(tdim).num_ghosts
    cv = np.full(n_local, LUMEN, dtype=np.int32)
    cv[cells_c] = CORTEX
    cell_tags = compat.meshtags(mesh, tdim, np.arange(n_local, dtype=np.int32), cv)
    return cell_tags, facet_tags


def _polar_to_gmsh(gmsh, spec: MeshSpec):
    """Load a structured polar mesh into the current gmsh model as discrete entities (one
    surface per cell tag, one curve per facet tag) with the organoid physical groups."""
    om = build_mesh(spec.alpha_R, spec.resolution, spec.kind, comm=compat.MPI.COMM_SELF)
    mesh, tdim = om.mesh, om.mesh.topology.dim
    x = mesh.geometry.x
    cell_nodes = mesh.geometry.dofmap.array.reshape(-1, 3)
    mesh.topology.create_connectivity(tdim, 0)
    mesh.topology.create_connectivity(tdim - 1, 0)
    # P1 geometry: the i-th vertex of a cell is its i-th geometry node
    imap = mesh.topology.index_map(0)
    vertex_node = np.empty(imap.size_local + imap.num_ghosts, dtype=np.int64)
    vertex_node[mesh.topology.connectivity(tdim, 0).array] = cell_nodes.ravel()
    facet_nodes = vertex_node[mesh.topology.connectivity(tdim - 1, 0).array.reshape(-1, 2)]
    cell_value = np.empty(len(cell_nodes), dtype=np.int32)
    cell_value[om.cell_tags.indices] = om.cell_tags.values

    for tag in CELL_NAMES:
        gmsh.model.addDiscreteEntity(2, tag)
    gmsh.model.mesh.addNodes(2, LUMEN, np.arange(1, len(x) + 1), x[:, :3].ravel())
    next_element = 1
    for tag, name in CELL_NAMES.items():
        tri = cell_nodes[cell_value == tag] + 1
        gmsh.model.mesh.addElementsByType(tag, 2, np.arange(next_element, next_element + len(tri)),
                                          tri.ravel())
        next_element += len(tri)
        gmsh.model.addPhysicalGroup(2, [tag], tag)
        gmsh.model.setPhysicalName(2, tag, name)
    for tag, name in FACET_NAMES.items():
        seg = facet_nodes[om.facet_tags.indices[om.facet_tags.values == tag]] + 1
        gmsh.model.addDiscreteEntity(1, tag)
        gmsh.model.mesh.addElementsByType(tag, 1, np.arange(next_element, next_element + len(seg)),
                                          seg.ravel())
        next_element += len(seg)
        gmsh.model.addPhysicalGroup(1, [tag], tag)
        gmsh.model.setPhysicalName(1, tag, name)


# ---------------------------------------------------------------------------------------
# gmsh kinds

def _generate(gmsh, spec: MeshSpec):
    """Parse the kind's .geo into the current (empty) gmsh model and mesh it."""
    params = geo_parameters(spec)
    names = [f"Parameters/{k}" for k in params]
    try:
        # DefineConstant[... Name "Parameters/<k>"] takes an existing ONELAB value
        for name, value in zip(names, params.values()):
            gmsh.onelab.setNumber(name, [float(value)])
        gmsh.merge(str(geo_path(spec.kind)))
    finally:
        # ONELAB values outlive gmsh.finalize(): never let them leak into a later parse
        for name in names:
            gmsh.onelab.clear(name)
    gmsh.model.mesh.generate(2)


def _geo_options() -> list:
    """Numeric options set by the .geo sources (restored after use in a caller's session)."""
    names = {"General.Terminal", "Mesh.MshFileVersion"}
    for geo in MESH_DIR.glob("*.geo"):
        names.update(re.findall(r"^\s*((?:General|Mesh)\.\w+)\s*=", geo.read_text(), re.M))
    return sorted(names)


@contextlib.contextmanager
def _gmsh_session():
    """gmsh with a fresh current model for the block, terminal output off.  If gmsh is not
    running it is initialised (without config files) and finalised afterwards; a caller's
    running session is left running with its current model and options restored."""
    import signal
    import threading

    # importing gmsh 4.8 (and initialising it) resets SIGINT to the default action, which
    # kills the process without clean-up: put the caller's handler back (Python's default)
    main_thread = threading.current_thread() is threading.main_thread()
    sigint = signal.getsignal(signal.SIGINT) if main_thread else None
    import gmsh

    python_handler = sigint if callable(sigint) else signal.default_int_handler

    def restore_sigint():
        if main_thread and signal.getsignal(signal.SIGINT) is not python_handler:
            signal.signal(signal.SIGINT, python_handler)

    owned = not _gmsh_running(gmsh)
    if owned:
        gmsh.initialize(readConfigFiles=False)
        previous, saved = None, {}
    else:
        previous = gmsh.model.getCurrent()
        saved = {name: gmsh.option.getNumber(name) for name in _geo_options()}
    restore_sigint()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("organoid")
    try:
        yield gmsh
    finally:
        if owned:
            gmsh.finalize()
            restore_sigint()
        else:
            gmsh.model.remove()
            for name, value in saved.items():
                gmsh.option.setNumber(name, value)
            if previous in gmsh.model.list():
                gmsh.model.setCurrent(previous)


def _picklable(error):
    """error itself if it can be sent to the other ranks, else a RuntimeError with its text."""
    import pickle
    if error is None:
        return None
    try:
        pickle.dumps(error)
        return error
    except Exception:
        return RuntimeError(f"mesh generation failed on rank 0: {type(error).__name__}: {error}")


def _gmsh_running(gmsh) -> bool:
    # gmsh 4.8 has no isInitialized(): an initialised session always holds a model, before
    # the first initialize() the list is empty, after finalize() the call raises (and gmsh
    # prints "Gmsh has not been initialized" on fd 2, which is not an error here).
    with _quiet_fd2():
        try:
            return len(gmsh.model.list()) > 0
        except Exception:
            return False


@contextlib.contextmanager
def _quiet_fd2():
    """Silence the C-level stderr for the block (gmsh writes there directly)."""
    import os
    import sys
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)


def _on_root_with_gmsh(comm, make, to_dolfinx: bool):
    """Run make(gmsh) on rank 0 inside a gmsh session; with to_dolfinx, distribute the
    resulting gmsh model as (mesh, cell_tags, facet_tags).  A failure on rank 0 is raised
    on every rank (instead of leaving the others blocked in a collective call)."""
    root = comm.rank == 0
    with _gmsh_session() if root else contextlib.nullcontext() as gmsh:
        error = None
        if root:
            try:
                make(gmsh)
            except Exception as exc:  # re-raised below, after telling the other ranks
                error = exc
        shared = comm.bcast(_picklable(error))
        if error is not None:
            raise error
        if shared is not None:
            raise shared
        if to_dolfinx:
            mesh, cell_tags, facet_tags = compat.read_gmsh_model(
                gmsh.model if root else None, comm, 0, gdim=2)
            mesh.topology.create_connectivity(mesh.topology.dim - 1, mesh.topology.dim)
            return mesh, cell_tags, facet_tags
    comm.barrier()  # the file exists on return, on every rank
    return None


def triangle_arrays(om: OrganoidMesh):
    """(x, cells, cell_tag) of a mesh held on one process (for plotting): vertex
    coordinates (n, 2), triangle vertex indices (n_cells, 3) and the LUMEN/CORTEX tag."""
    x = om.mesh.geometry.x[:, :2]
    cells = om.mesh.geometry.dofmap.array.reshape(-1, 3)
    tag = np.zeros(len(cells), dtype=np.int32)
    tag[om.cell_tags.indices] = om.cell_tags.values
    return x, cells, tag
