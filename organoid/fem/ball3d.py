"""The spherical organoid on a tetrahedral mesh of the whole ball: a 3D check of the
axisymmetric model and of the spherical Stroh threshold (docs/theory/sphere.md, "A 3D
check").

`ball_mesh(alpha_R, h)` meshes the unit ball with gmsh (OpenCASCADE): the core R < alpha_R
(cell tag LUMEN) and the shell (CORTEX), the interface sphere (INTERFACE) and the outer
sphere (FREE) tagged, three points of the core embedded as vertices for the rigid-motion
pins.  `Ball3D(params, mesh, tissue, pressure=...)` holds the mixed space of a continuous
quadratic displacement and a multiplier p, the energy of organoid.fem.energy.energy_3d, the
radial base state interpolated (`set_radial`), Newton and the Hessian
(organoid.numerics.stability.Stability).  The multiplier is `p1p0` (default): continuous P1
plus one constant per tetrahedron, which carries the jump of the base state's multiplier at
the interface; P2 / P1 is inf-sup stable in 3D and the P0 part adds one volume constraint
per cell (the constant is in both parts, so one P0 value is pinned).  `p0` is P2 / P0
alone: one mean volume constraint per cell, a weaker constraint on meshes with two cells
or fewer across the shell.

Rigid motions.  The energy is invariant under translations and rotations of the deformed
body: at an equilibrium they are six null vectors of the Hessian.  Newton pins them (u = 0
at the centre, u . e_y = u . e_z = 0 at (a, 0, 0), u . e_z = 0 at (0, a, 0), a = alpha_R /
2: the radial state satisfies all six, its core being undeformed).  The Hessian is taken
without pins, so that nothing breaks the 2 l + 1 fold symmetry of a degree-l mode; the six
rigid modes are then eigenvalues 0, identified by their projection on the rigid motions
of the deformed body (`rigid_fraction`), and the inertia is counted at shifts -delta and
+delta around them.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import ufl

from ..numerics.newton import EquilibriumSolver, NewtonOptions
from ..numerics.petsctools import PREFIXES
from ..numerics.stability import Stability
from ..params import ParameterError, Params
from ..sphere_base import SphereBaseState, check_sphere_params
from ..tissue import PAPER_TISSUE, Tissue, check_tissue
from . import compat
from .energy import BULK_DEGREE_3D, SURFACE_DEGREE_3D, coefficients, energy_3d
from .mesh import _gmsh_session
from .tags import CORTEX, FREE, INTERFACE, LUMEN


@dataclass
class BallMesh:
    """A tetrahedral mesh of the reference ball with its tags and its size parameter."""
    mesh: object
    cell_tags: object
    facet_tags: object
    alpha_R: float
    h: float
    h_core: float
    h_interface: float

    @property
    def n_cells(self) -> int:
        im = self.mesh.topology.index_map(3)
        return int(im.size_global)

    @property
    def n_vertices(self) -> int:
        return int(self.mesh.topology.index_map(0).size_global)


def pin_points(alpha_R: float) -> np.ndarray:
    """The three core points of the rigid-motion pins (rows)."""
    a = 0.5 * alpha_R
    return np.array([[0.0, 0.0, 0.0], [a, 0.0, 0.0], [0.0, a, 0.0]])


def _make_ball(gmsh, alpha_R: float, h: float, h_core: float, h_interface: float):
    occ = gmsh.model.occ
    outer = occ.addSphere(0, 0, 0, 1.0)
    inner = occ.addSphere(0, 0, 0, alpha_R)
    out, _ = occ.fragment([(3, outer)], [(3, inner)])
    occ.synchronize()
    vols = [t for d, t in out if d == 3]
    # the core is the volume whose mass is that of the inner ball
    mass = {t: occ.getMass(3, t) for t in vols}
    core = min(vols, key=lambda t: mass[t])
    shell = max(vols, key=lambda t: mass[t])
    pts = [occ.addPoint(*x, h_core) for x in pin_points(alpha_R)]
    occ.synchronize()
    gmsh.model.mesh.embed(0, pts, 3, core)
    bnd_shell = {t for d, t in gmsh.model.getBoundary([(3, shell)], oriented=False)}
    bnd_core = {t for d, t in gmsh.model.getBoundary([(3, core)], oriented=False)}
    interface = sorted(bnd_core)
    free = sorted(bnd_shell - bnd_core)
    gmsh.model.addPhysicalGroup(3, [core], LUMEN)
    gmsh.model.addPhysicalGroup(3, [shell], CORTEX)
    gmsh.model.addPhysicalGroup(2, interface, INTERFACE)
    gmsh.model.addPhysicalGroup(2, free, FREE)
    # size h in the shell and on the outer sphere, h_core inside the core, graded down to
    # h_interface at the interface, where the radial stretch of the base state jumps from 1
    # to g_R g_T^2 (a coarse cell there lets det F change sign inside it: P0 holds only
    # its mean)
    field = gmsh.model.mesh.field
    ball = field.add("Ball")
    field.setNumber(ball, "Radius", alpha_R)
    field.setNumber(ball, "VIn", h_core)
    field.setNumber(ball, "VOut", h)
    dist = field.add("Distance")
    field.setNumbers(dist, "SurfacesList", interface)
    thr = field.add("Threshold")
    field.setNumber(thr, "InField", dist)
    field.setNumber(thr, "SizeMin", h_interface)
    field.setNumber(thr, "SizeMax", max(h, h_core))
    field.setNumber(thr, "DistMin", 0.5 * h_interface)
    field.setNumber(thr, "DistMax", 0.5 * h_interface + 2.0 * max(h, h_core))
    both = field.add("Min")
    field.setNumbers(both, "FieldsList", [ball, thr])
    field.setAsBackgroundMesh(both)
    for name in ("Mesh.MeshSizeExtendFromBoundary", "Mesh.MeshSizeFromPoints",
                 "Mesh.MeshSizeFromCurvature"):
        gmsh.option.setNumber(name, 0)
    gmsh.option.setNumber("Mesh.Algorithm3D", 1)   # Delaunay
    gmsh.option.setNumber("General.NumThreads", 1)
    gmsh.model.mesh.generate(3)


def ball_mesh(alpha_R: float, h: float, h_core: float | None = None,
              h_interface: float | None = None, comm=compat.MPI.COMM_WORLD) -> BallMesh:
    """The unit ball with its core of radius alpha_R: tetrahedra of size h in the shell,
    h_core (default h) in the core, h_interface (default h) at the interface sphere.
    Generated on rank 0, distributed over comm.  Collective."""
    alpha_R = Params(alpha_R).alpha_R
    h = float(h)
    h_core = h if h_core is None else float(h_core)
    h_int = h if h_interface is None else float(h_interface)
    if not all(0.01 <= x <= 1.0 for x in (h, h_core, h_int)):
        raise ParameterError(f"mesh sizes must lie in [0.01, 1], got h = {h:g}, "
                             f"h_core = {h_core:g}, h_interface = {h_int:g}")
    root = comm.rank == 0
    import contextlib
    with _gmsh_session() if root else contextlib.nullcontext() as gmsh:
        error = None
        if root:
            try:
                _make_ball(gmsh, alpha_R, h, h_core, h_int)
            except Exception as exc:  # told to every rank below
                error = RuntimeError(f"gmsh could not mesh the ball: {exc}")
        error = comm.bcast(error)
        if error is not None:
            raise error
        mesh, ct, ft = compat.read_gmsh_model(gmsh.model if root else None, comm, 0, gdim=3)
    mesh.topology.create_connectivity(2, 3)
    return BallMesh(mesh, ct, ft, alpha_R, h, h_core, h_int)


def _pin(sub, point):
    import dolfinx.fem as fem
    Vs, _ = sub.collapse()

    def where(x):
        return np.isclose(x[0], point[0]) & np.isclose(x[1], point[1]) \
            & np.isclose(x[2], point[2])
    dofs = fem.locate_dofs_geometrical((sub, Vs), where)
    return fem.dirichletbc(fem.Function(Vs), dofs, sub)


def rigid_pins(W, alpha_R: float) -> list:
    """The six scalar conditions that fix the rigid motions (module docstring)."""
    V = W.sub(0)
    c, a, b = pin_points(alpha_R)
    bcs = [_pin(V, c), _pin(V.sub(1), a), _pin(V.sub(2), a), _pin(V.sub(2), b)]
    comm = W.mesh.comm
    n = comm.allreduce(sum(int(bc.dof_indices()[1]) for bc in bcs))
    if n != 6:
        raise ParameterError(f"the rigid-motion pins hold {n} dofs, not 6: the mesh lacks "
                             f"the vertices {pin_points(alpha_R).tolist()}")
    return bcs


def _pressure_pin(W, bm: BallMesh) -> list:
    """p0 = 0 in one shell cell (the lowest-numbered one owned by rank 0): the constant
    pressure is in both the P1 and the P0 part of the p1p0 multiplier."""
    import dolfinx.fem as fem
    Q = W.sub(1)
    Qs, _ = Q.collapse()
    owned = bm.mesh.topology.index_map(3).size_local
    shell = bm.cell_tags.find(CORTEX)
    cells = shell[shell < owned][:1] if W.mesh.comm.rank == 0 else np.zeros(0, np.int32)
    dofs = fem.locate_dofs_topological((Q, Qs), W.mesh.topology.dim, cells)
    return [fem.dirichletbc(fem.Function(Qs), dofs, Q)]


# the multiplier: P0 alone, or continuous P1 enriched by P0 (the default)
PRESSURES = ("p0", "p1p0")


def rigid_motions(X: np.ndarray) -> np.ndarray:
    """(6, n, 3): the translations e_i and the rotations e_i x X at the points X (n, 3)."""
    out = np.zeros((6,) + X.shape)
    for i in range(3):
        out[i, :, i] = 1.0
        e = np.zeros(3)
        e[i] = 1.0
        out[3 + i] = np.cross(e, X)
    return out


class Ball3D:
    """The ball on a BallMesh: space, state, energy, Newton and Hessian (module
    docstring).  Neo-Hookean or any organoid.materials material and growth law."""

    def __init__(self, params: Params, bm: BallMesh, tissue: Tissue = PAPER_TISSUE,
                 petsc_options: dict | None = None, pressure: str = "p1p0"):
        import dolfinx.fem as fem
        self.params = check_sphere_params(params)
        if abs(params.alpha_R - bm.alpha_R) > 1e-12:
            raise ParameterError(f"the mesh is for alpha_R = {bm.alpha_R:g}, the parameters "
                                 f"have {params.alpha_R:g}")
        self.tissue = check_tissue(tissue)
        self.bm = bm
        self.petsc_options = petsc_options
        mesh = bm.mesh
        self.comm = mesh.comm
        cell = mesh.ufl_cell()
        if pressure not in PRESSURES:
            raise ParameterError(f"pressure must be one of {', '.join(PRESSURES)}, "
                                 f"got {pressure!r}")
        self.pressure = pressure
        parts = [ufl.VectorElement("Lagrange", cell, 2), ufl.FiniteElement("DG", cell, 0)]
        if pressure == "p1p0":
            # p = p1 + p0: continuous P1 enriched by cellwise constants, which carry the jump
            # at the interface (Taylor-Hood with P0, inf-sup stable in 3D); the constant
            # is in both parts, so one P0 value is pinned
            parts.append(ufl.FiniteElement("Lagrange", cell, 1))
        self.W = compat.function_space(mesh, ufl.MixedElement(parts))
        self.w = fem.Function(self.W, name="state")
        self.coeffs = coefficients(mesh, params, 1.0)
        fields = ufl.split(self.w)
        u, p = fields[0], sum(fields[1:])
        self.energy = energy_3d(self.tissue, u, p, self.coeffs, mesh, bm.cell_tags, bm.facet_tags)
        self.pressure_pins = _pressure_pin(self.W, bm) if pressure == "p1p0" else []
        self.pins = rigid_pins(self.W, params.alpha_R) + self.pressure_pins
        self.V, self.vmap = self.W.sub(0).collapse()
        self.Q, self.qmap = self.W.sub(1).collapse()
        self.Q1, self.q1map = self.W.sub(2).collapse() if pressure == "p1p0" else (None, None)
        self._rigid = None
        self._surface = None

    # ---- sizes ----------------------------------------------------------------------------
    @property
    def n_dofs(self) -> int:
        im = self.W.dofmap.index_map
        return int(im.size_global * self.W.dofmap.index_map_bs)

    @property
    def n_pressure_dofs(self) -> int:
        """The multipliers that are unknowns (a pinned one is not)."""
        n = int(self.Q.dofmap.index_map.size_global)
        if self.Q1 is not None:
            n += int(self.Q1.dofmap.index_map.size_global) - 1
        return n

    # ---- state -----------------------------------------------------------------------------
    @property
    def g(self) -> float:
        return float(self.coeffs.g.value)

    def set_radial(self, g: float) -> SphereBaseState:
        """The radial base state at g into w: u = (r(R)/R - 1) X at the P2 nodes, p the
        base state's multiplier at each cell's centroid (p_L in the core)."""
        import dolfinx.fem as fem
        base = SphereBaseState(self.params, g, self.tissue)
        self.coeffs.set(g=base.g)
        fu = fem.Function(self.V)
        fu.interpolate(lambda x: base.displacement(x.T).T)
        fp = fem.Function(self.Q)
        ct = self.bm.cell_tags
        aR = self.params.alpha_R

        def shell(x):
            return base.pressure_reference(np.maximum(np.linalg.norm(x, axis=0),
                                                      aR * (1 + 1e-14)))
        arr = self.w.x.array
        if self.Q1 is None:
            fp.interpolate(lambda x: np.full(x.shape[1], base.p_L), cells=ct.find(LUMEN))
            fp.interpolate(shell, cells=ct.find(CORTEX))
        else:
            # p1: the shell's multiplier continued as its interface value into the core;
            # p0: the jump to p_L in the core, 0 in the shell (the pinned cell is there)
            f1 = fem.Function(self.Q1)
            f1.interpolate(shell)
            jump = base.p_L - float(shell(np.array([[aR], [0.0], [0.0]]))[0])
            fp.interpolate(lambda x: np.full(x.shape[1], jump), cells=ct.find(LUMEN))
            arr[self.q1map] = f1.x.array
        arr[self.vmap] = fu.x.array
        arr[self.qmap] = fp.x.array
        self.w.x.scatter_forward()
        return base

    def newton(self, options: NewtonOptions | None = None) -> EquilibriumSolver:
        """Newton (SNES + MUMPS) at fixed g with the rigid-motion pins, prefix
        organoid_polish_."""
        return EquilibriumSolver(self.energy.total, self.w, self.pins,
                                 options or NewtonOptions(),
                                 prefix=PREFIXES["stability_newton"],
                                 petsc_options=self.petsc_options)

    def total_energy(self) -> float:
        return compat.assemble_scalar(compat.form(self.energy.total), self.comm)

    def volume_change(self) -> float:
        return compat.assemble_scalar(compat.form(self.energy.volume_change), self.comm)

    # ---- the Hessian -----------------------------------------------------------------------
    def mass_form(self):
        """M_uu = int du . v dX (the pressure block 0)."""
        du = ufl.split(ufl.TrialFunction(self.W))[0]
        v = ufl.split(ufl.TestFunction(self.W))[0]
        dx = ufl.Measure("dx", domain=self.bm.mesh,
                         metadata={"quadrature_degree": BULK_DEGREE_3D})
        return ufl.inner(du, v) * dx

    def stability(self, nev: int, target: float) -> Stability:
        """The Hessian at the state in w, with no Dirichlet condition (module docstring):
        SLEPc shift-invert and MUMPS inertia of organoid.numerics.stability."""
        return Stability(self.energy.total, self.w, self.pressure_pins, self.mass_form(),
                         n_constrained=self.n_pressure_dofs, nev=nev, target=target,
                         petsc_options=self.petsc_options, label=lambda: self.g)

    def rigid_basis(self):
        """The rigid motions of the deformed body at the state in w, a + omega x (X + u) at
        the owned P2 nodes (the null vectors of the Hessian at an equilibrium; exact in P2,
        since X + u is): (indices of their values in a W vector, (6, 3 n) values, their
        Gram matrix over all ranks)."""
        if self._rigid is None:
            n_owned = self.V.dofmap.index_map.size_local
            X = self.V.tabulate_dof_coordinates()[:n_owned]
            idx = np.asarray(self.vmap[:3 * n_owned])
            self._rigid = (idx, X)
        idx, X = self._rigid
        R = rigid_motions(X + self.w.x.array[idx].reshape(-1, 3)).reshape(6, -1)
        return idx, R, self.comm.allreduce(R @ R.T)

    def rigid_fraction(self, x, basis=None) -> float:
        """The share of the displacement of x (nodal values, Euclidean) in the rigid
        motions of the deformed body (`rigid_basis`, or `basis` from it at this state): 1
        for a translation or rotation, 0 for a vector orthogonal to them."""
        idx, R, A = self.rigid_basis() if basis is None else basis
        xu = x.getArray()[idx]
        b = self.comm.allreduce(R @ xu)
        xx = self.comm.allreduce(float(xu @ xu))
        return float(b @ np.linalg.solve(A, b) / max(xx, 1e-300))

    def surface_degree(self, x) -> dict:
        """Where the eigenvector x sits on the outer sphere: with u_R = u . X / |X|,
        L = int |grad_s u_R|^2 dA / int u_R^2 dA is l (l + 1) for a degree-l poloidal
        mode (the surface spherical harmonic's eigenvalue); `radial` the share of u_R in
        int |u|^2 dA (0 for a toroidal mode, whose displacement is tangential)."""
        import dolfinx.fem as fem
        if self._surface is None:
            f = fem.Function(self.W)
            u = ufl.split(f)[0]
            X = ufl.SpatialCoordinate(self.bm.mesh)
            n = X / ufl.sqrt(ufl.inner(X, X))
            uR = ufl.inner(u, n)
            grad_s = ufl.grad(uR) - ufl.inner(ufl.grad(uR), n) * n
            ds = ufl.Measure("ds", domain=self.bm.mesh, subdomain_data=self.bm.facet_tags,
                             metadata={"quadrature_degree": SURFACE_DEGREE_3D})(FREE)
            forms = [compat.form(e * ds) for e in
                     (ufl.inner(grad_s, grad_s), uR * uR, ufl.inner(u, u))]
            self._surface = (f, forms)
        f, forms = self._surface
        x.copy(compat.vector(f))
        f.x.scatter_forward()
        gg, rr, uu = (compat.assemble_scalar(a, self.comm) for a in forms)
        L = gg / max(rr, 1e-300)
        return {"L": float(L), "l": float(0.5 * (np.sqrt(1.0 + 4.0 * L) - 1.0)),
                "radial": float(rr / max(uu, 1e-300))}



@dataclass(frozen=True)
class Mode3D:
    """One eigenpair of the Hessian: eigenvalue, its share in the rigid motions, the
    degree read off the outer sphere (Ball3D.surface_degree) and the share of u_R there."""
    eigenvalue: float
    rigid: float
    degree: float
    radial: float

    @property
    def is_rigid(self) -> bool:
        return self.rigid > RIGID_SHARE

    @property
    def poloidal(self) -> bool:
        return not self.is_rigid and self.radial > POLOIDAL_SHARE

    @property
    def l(self) -> int:
        """The degree whose l (l + 1) is nearest the surface quotient: under-resolved
        short waves add to the quotient, so it is read in l (l + 1), not in l."""
        L = self.degree * (self.degree + 1.0)
        lo = int(self.degree)
        return min((lo, lo + 1), key=lambda k: abs(k * (k + 1.0) - L))


RIGID_SHARE = 0.99     # an eigenvector this much in the rigid motions is one
POLOIDAL_SHARE = 0.3   # u_R's share of |u|^2 on the outer sphere: 0 for a toroidal mode


def modes(ball: Ball3D, st: Stability, nev: int) -> list:
    """The nev + 4 eigenpairs of st's last solve nearest its target, as Mode3D, ascending."""
    out = []
    basis = ball.rigid_basis()   # one state: one basis for all its eigenvectors
    for lam, x in st.eigenvectors()[:nev + 4]:
        sd = ball.surface_degree(x)
        out.append(Mode3D(lam, ball.rigid_fraction(x, basis), sd["l"], sd["radial"]))
        x.destroy()
    return out


def min_det_F(ball: Ball3D) -> float:
    """The smallest det F at the interpolation points of DG3 (det F of P2 is cubic per
    cell): negative when a cell is inverted somewhere, which P0 pressure (one volume
    constraint per cell) does not prevent on a coarse mesh."""
    import dolfinx.fem as fem
    cache = getattr(ball, "_detF", None)
    if cache is None:
        u = ufl.split(ball.w)[0]
        D = compat.scalar_space(ball.bm.mesh, "DG", 3)
        cache = (fem.Function(D),
                 compat.expression(ufl.det(ufl.Identity(3) + ufl.grad(u)), D))
        ball._detF = cache
    f, expr = cache
    f.interpolate(expr)
    return float(ball.comm.allreduce(float(np.min(f.x.array, initial=np.inf)),
                                     op=compat.MPI.MIN))
