"""The total energy of the organoid in UFL: the one place where the physics lives.

`OrganoidModel(Tissue(material, growth)).energy` is the bulk strain energy with growth, the
incompressibility multiplier, surface tension times the deformed length and the Matrigel
springs, on the computational rectangle or a physical mesh.  The formulas, next to the
paper's equation labels, are in docs/theory/model.md ("The finite-element energy"); how to
change them in docs/theory/changing-physics.md.

The geometry says what the 2-D mesh stands for: `DISK` (plane strain, the paper's organoid)
or `BALL` (the body of revolution about the X1 axis, meshed in its meridional half plane:
the hoop stretch in F, volume and area weighted by 2 pi times the distance to the axis;
docs/theory/sphere.md, "Axisymmetric finite elements").  The energy is the same code for
both.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import ufl

from ..base import BaseState
from ..materials import GrowthLaw, IsotropicGrowth, Material, NeoHookean
from ..params import ParameterError
from ..sphere_base import SphereBaseState
from ..tissue import PAPER_TISSUE, Tissue, check_tissue
from .tags import CORTEX, FREE, LUMEN

# Quadrature degrees, set explicitly: the polar map puts sin/cos and 1/X1 into F, and the
# surface term a square root, for which UFL's degree estimate explodes (or is meaningless).
# P2 displacements make F linear in xi up to the smooth map factors; degree 6 integrates
# the bulk terms to well below the discretisation error (checked in tests/test_fem_energy.py).
BULK_DEGREE = 6
SURFACE_DEGREE = 8


def cof2(A):
    """Cofactor of a 2x2 matrix, det(A) A^-T, without inverting."""
    return ufl.as_matrix([[A[1, 1], -A[1, 0]], [-A[0, 1], A[0, 0]]])


def reference_map(xi, computational: bool, dX=None):
    """Reference position X(xi) (Section 5.1 polar map on the computational rectangle)."""
    X = ufl.as_vector([xi[0] * ufl.cos(xi[1]), xi[0] * ufl.sin(xi[1])]) if computational \
        else ufl.as_vector([xi[0], xi[1]])
    return X if dX is None else X + dX


@dataclass(frozen=True)
class Disk:
    """Plane strain: the mesh is the body (per unit thickness)."""
    name = "disk"
    # the half domain's mirror image y -> -y is a second sector of perturbations
    mirror_sector = True
    # the eigenvectors' wavenumber: cos(m Theta) on the free boundary
    wavenumber_basis = "fourier"

    def deformation_gradient(self, F, X, x):
        return F

    def growth_tensor(self, G, hoop):
        return G

    def weight(self, X):
        """Volume (area) of the body per mesh area, and area per mesh length, at X."""
        return 1


@dataclass(frozen=True)
class Ball:
    """The body of revolution about the X1 axis: the mesh is its meridional half plane
    (X1, X2) = (Z, R), R >= 0 the distance to the axis.  Orthonormal frame (e_Z, e_R,
    e_phi): F = diag(F_meridional, (R + u_R) / R), the growth tensor gets its hoop
    stretch g_T, and a meridional area dA (length ds) sweeps the volume 2 pi R dA (area
    2 pi r ds).  Every perturbation is axisymmetric: at the radial state each degree l
    appears once, as P_l(cos Theta) (Theta the polar angle from the axis)."""
    name = "sphere"
    mirror_sector = False
    wavenumber_basis = "legendre"

    def deformation_gradient(self, F, X, x):
        return ufl.as_matrix([[F[0, 0], F[0, 1], 0], [F[1, 0], F[1, 1], 0],
                              [0, 0, x[1] / X[1]]])

    def growth_tensor(self, G, hoop):
        return ufl.as_matrix([[G[0, 0], G[0, 1], 0], [G[1, 0], G[1, 1], 0], [0, 0, hoop]])

    def weight(self, X):
        return 2 * math.pi * X[1]


DISK, BALL = Disk(), Ball()
GEOMETRIES = {"disk": DISK, "sphere": BALL}


def make_geometry(name: str):
    try:
        return GEOMETRIES[name]
    except KeyError:
        raise ParameterError(f"geometry must be one of {', '.join(GEOMETRIES)}, "
                             f"got {name!r}") from None


@dataclass(frozen=True)
class Energy:
    """The total energy and its parts, as UFL forms (integrated over the mesh)."""
    total: ufl.Form
    bulk: ufl.Form
    constraint: ufl.Form
    surface: ufl.Form
    springs: ufl.Form
    volume_change: ufl.Form  # int (det F - det G) dV, zero for an incompressible state
    contact: object = 0      # the symmetry-contact penalty (0 unless enabled)


def reference_coordinates(om):
    """The coordinates xi the reference map takes: the mesh's own, or on the full disk its
    field of true (X1, X2) per cell (OrganoidMesh.xi; F and the measures below are chart
    invariant, so the seam cells integrate as their true cells)."""
    xi = getattr(om, "xi", None)
    return ufl.SpatialCoordinate(om.mesh) if xi is None else xi


def orientation(om):
    """1, or on the full disk the sign of the chart's orientation per cell (the seam cells'
    mesh coordinates are reflected against their true ones): det J times it is the
    reference area element."""
    xi = getattr(om, "xi", None)
    return 1 if xi is None else ufl.sign(ufl.det(ufl.grad(xi)))


def kinematics(u, om, dX=None):
    """(F, J, x) for displacement u on the mesh `om` (organoid.fem.mesh.OrganoidMesh):
    the in-plane deformation gradient, dX/dxi and the current position."""
    xi = reference_coordinates(om)
    X = reference_map(xi, om.computational, dX)
    J = ufl.grad(X)
    F = ufl.Identity(2) + ufl.grad(u) * ufl.inv(J)
    return F, J, X + u


def volume_element(om, geometry, dX=None):
    """Reference volume per mesh measure dxi: |det dX/dxi| times the geometry's weight."""
    X = reference_map(reference_coordinates(om), om.computational, dX)
    return abs(ufl.det(ufl.grad(X))) * geometry.weight(X)


@dataclass(frozen=True)
class Coefficients:
    """g, alpha_gamma, alpha_k as dolfinx Constants, so that one compiled form serves every
    continuation step and parameter value (set `.value`, or `set`, to change them).
    `g_var` is g wrapped as a UFL Variable: the energy is written in it, so that the exact
    derivative with respect to the load parameter (arclength continuation, Koiter) is
    ufl.diff of the integrands (ufl.derivative does not take a Constant)."""
    g: object
    alpha_gamma: object
    alpha_k: object
    g_var: object = None

    def set(self, g=None, params=None):
        if g is not None:
            self.g.value = float(g)
        if params is not None:
            self.alpha_gamma.value = params.alpha_gamma
            self.alpha_k.value = params.alpha_k


def coefficients(mesh, params, g=1.0) -> Coefficients:
    import dolfinx.fem
    from petsc4py import PETSc

    def const(v):
        return dolfinx.fem.Constant(mesh, PETSc.ScalarType(v))
    g_const = const(g)
    return Coefficients(g_const, const(params.alpha_gamma), const(params.alpha_k),
                        ufl.variable(g_const))


@dataclass(frozen=True, init=False)
class OrganoidModel:
    """The physics of the FE model: a tissue (organoid.tissue.Tissue: a material with
    `strain_energy(F, G)` and a growth law of the cortex with `tensor(g, X)`), the optional
    contact penalty, and the energy built from them.  Frozen and cheap: build one per
    variant, e.g. ``OrganoidModel(Tissue(material=Gent(J_m=10)))``, or with the keywords
    ``OrganoidModel(material=Gent(J_m=10))`` (the other part the paper's)."""
    tissue: Tissue
    # penalty stiffness of the symmetry contact (0: off); see `energy`
    contact_stiffness: float
    # what the mesh stands for: DISK (plane strain) or BALL (axisymmetric)
    geometry: object

    def __init__(self, tissue: Tissue | None = None, contact_stiffness: float = 0.0, *,
                 material: Material | None = None, growth: GrowthLaw | None = None,
                 geometry=DISK):
        if material is not None or growth is not None:
            if tissue is not None:
                raise ParameterError("OrganoidModel takes a tissue or material/growth, not both")
            tissue = Tissue(material if material is not None else NeoHookean(),
                            growth if growth is not None else IsotropicGrowth())
        object.__setattr__(self, "tissue", PAPER_TISSUE if tissue is None
                           else check_tissue(tissue))
        object.__setattr__(self, "contact_stiffness", float(contact_stiffness))
        if isinstance(geometry, str):
            geometry = make_geometry(geometry)
        if geometry not in GEOMETRIES.values():
            raise ParameterError(f"geometry must be one of {', '.join(GEOMETRIES)}, "
                                 f"got {geometry!r}")
        if geometry is BALL and self.contact_stiffness > 0:
            raise ParameterError("the symmetry contact is the disk's (its mirror line); "
                                 "the ball has none")
        object.__setattr__(self, "geometry", geometry)

    @property
    def is_paper_model(self) -> bool:
        """The paper's model (Tissue.is_paper_model)."""
        return self.tissue.is_paper_model

    def as_dict(self) -> dict:
        d = {**self.tissue.as_dict(), "contact_stiffness": self.contact_stiffness}
        if self.geometry is not DISK:
            d["geometry"] = self.geometry.name
        return d

    def growth_tensor(self, g, region: int, X):
        """G of eq. tensG: identity in the lumen, the growth law in the cortex."""
        return ufl.Identity(2) if region == LUMEN else self.tissue.growth.tensor(g, X)

    def radial_state(self, params, g):
        """The radial base state at g (organoid.base for the disk, organoid.sphere_base for
        the ball): closed form for neo-Hookean tissue, multiplier by quadrature otherwise.
        The initial state of the radial-path checks."""
        if self.geometry is BALL:
            return SphereBaseState(params, g, self.tissue)
        return BaseState(params, g, self.tissue)

    def reference_state(self, params, g):
        """The disk's radial base state when its multiplier has a closed form (neo-Hookean
        tissue, any of the growth laws), else None: the observables then report no
        energy_th rather than one computed by a quadrature of the same model.  None for
        the ball (its energy is SphereBaseState.energy, checked in tests/test_sphere_fe.py)."""
        if not self.tissue.material.neo_hookean or self.geometry is not DISK:
            return None
        return BaseState(params, g, self.tissue)

    def energy(self, u, p, c: Coefficients, om, dX=None) -> Energy:
        """Pi(u, p) above.  c holds g (the continuation parameter), alpha_gamma and alpha_k;
        om is the OrganoidMesh with cell/facet tags; dX an optional reference perturbation
        (vector Function) for the imperfection."""
        mesh = om.mesh
        geo = self.geometry
        g = c.g_var if c.g_var is not None else c.g
        F2, J, x = kinematics(u, om, dX)
        xi = reference_coordinates(om)
        X_ref = reference_map(xi, om.computational, dX)
        F = geo.deformation_gradient(F2, X_ref, x)
        X = reference_map(xi, om.computational)  # growth directions
        dV = ufl.det(J) * orientation(om) * geo.weight(X_ref)
        dx = ufl.Measure("dx", domain=mesh, subdomain_data=om.cell_tags,
                         metadata={"quadrature_degree": BULK_DEGREE})
        ds = ufl.Measure("ds", domain=mesh, subdomain_data=om.facet_tags,
                         metadata={"quadrature_degree": SURFACE_DEGREE})
        n = ufl.FacetNormal(mesh)
        bulk = 0
        constraint = 0
        volume_change = 0
        for region in (LUMEN, CORTEX):
            G2 = self.growth_tensor(g, region, X)
            hoop = 1 if region == LUMEN else self.tissue.growth.stretches(g)[1]
            G = geo.growth_tensor(G2, hoop)
            bulk += self.tissue.material.strain_energy(F, G) * dV * dx(region)
            # disk: det F dV = det(dx/dxi) dxi is polynomial in xi for P2 u (exact quadrature)
            change = (ufl.det(F) - ufl.det(G)) * dV
            constraint += -p * change * dx(region)
            volume_change += change * dx(region)
        dxdxi = ufl.grad(x)
        # deformed length (disk) or area (ball) of the free boundary
        surface = c.alpha_gamma * ufl.sqrt(ufl.inner(cof2(dxdxi) * n, cof2(dxdxi) * n)) \
            * geo.weight(x) * ds(FREE)
        dS_ref = ufl.sqrt(ufl.inner(cof2(J) * n, cof2(J) * n)) * geo.weight(X_ref)
        springs = 0.5 * c.alpha_k * ufl.inner(u, u) * dS_ref * ds(FREE)
        total = bulk + constraint + surface + springs
        contact = 0
        if self.contact_stiffness > 0:
            # Symmetry contact: on a half domain the body is its own mirror image across
            # y = 0, so a furrow on the axis closes when the free surface reaches y = 0.
            # Unilateral constraint x_2 >= 0 on the free boundary by the penalty
            # k/2 int (min(x_2, 0))^2 dS (zero until contact: states before it unchanged).
            x2_neg = ufl.conditional(ufl.lt(x[1], 0), x[1], 0)
            contact = 0.5 * self.contact_stiffness * x2_neg**2 * dS_ref * ds(FREE)
            total = total + contact
        return Energy(total=total, bulk=bulk, constraint=constraint, surface=surface,
                      springs=springs, volume_change=volume_change, contact=contact)


PAPER_MODEL = OrganoidModel()


def total_energy(u, p, c: Coefficients, om, dX=None, model: OrganoidModel = PAPER_MODEL) -> Energy:
    """The energy of `model` (default: the paper's neo-Hookean tissue, isotropic growth)."""
    return model.energy(u, p, c, om, dX)


# ---- the non-axisymmetric Fourier sectors of an axisymmetric state of the ball ------------
# The order-m perturbation u = a cos(m phi) e_R + c sin(m phi) e_phi + b cos(m phi) e_Z,
# delta p = q cos(m phi) about an axisymmetric state (docs/theory/sphere.md, "Fourier
# sectors").  Its unknowns are (b, s, d) with a = s + d, c = s - d: s and d multiply
# exp(i (m + 1) phi) and exp(-i (m - 1) phi) in u_x + i u_y, so that the regularity on the
# axis is a Dirichlet condition on each of them (SECTOR_COMPONENTS).
SECTOR_COMPONENTS = ("b", "s", "d")


def sector_gradients(v, m: int, om):
    """(Hc, Hs): Grad(delta u) = Hc cos(m phi) + Hs sin(m phi) in the Ball frame
    (e_Z, e_R, e_phi) for the sector-m field v = (b, s, d) (m >= 1), or for m = 0 the
    torsion u_phi = v (a scalar; Hc = 0)."""
    xi = reference_coordinates(om)
    X = reference_map(xi, om.computational)
    Jinv = ufl.inv(ufl.grad(X))
    R = X[1]
    if m == 0:
        dc = ufl.dot(ufl.grad(v), Jinv)
        Hs = ufl.as_matrix([[0, 0, 0], [0, 0, -v / R], [dc[0], dc[1], 0]])
        return ufl.zero(3, 3), Hs
    b, s, d = v[0], v[1], v[2]
    a, c = s + d, s - d
    Dv = ufl.grad(ufl.as_vector([b, a])) * Jinv
    dc = ufl.dot(ufl.grad(c), Jinv)
    # m c + a = (m + 1) s - (m - 1) d and m a + c = (m + 1) s + (m - 1) d, written so
    # (for m = 1 without the d term: FFCx cannot generate a block whose factor folds to 0)
    hoop = (m + 1) * s if m == 1 else (m + 1) * s - (m - 1) * d
    shear = (m + 1) * s if m == 1 else (m + 1) * s + (m - 1) * d
    Hc = ufl.as_matrix([[Dv[0, 0], Dv[0, 1], 0], [Dv[1, 0], Dv[1, 1], 0],
                        [0, 0, hoop / R]])
    Hs = ufl.as_matrix([[0, 0, -m * b / R], [0, 0, -shear / R], [dc[0], dc[1], 0]])
    return Hc, Hs


def sector_mass_density(trial, test, m: int):
    """The polar form of b^2 + a^2 + c^2 (u_Z, u_R, u_phi amplitudes; a = s + d,
    c = s - d, so a^2 + c^2 = 2 (s^2 + d^2)) of the sector-m fields, or u_phi^2 (the
    torsion, m = 0): |u|^2 averaged over phi is sector_weight(m) times it."""
    if m == 0:
        return trial * test
    return trial[0] * test[0] + 2 * (trial[1] * test[1] + trial[2] * test[2])


def sector_weight(m: int) -> float:
    """int_0^2pi cos^2(m phi) dphi / 2 pi: 1/2 for m >= 1, 1 for the torsion (m = 0)."""
    return 1.0 if m == 0 else 0.5


def fourier_sector_energy(model: "OrganoidModel", u, p, v, q, m: int, c: Coefficients,
                          om) -> ufl.Form:
    """E_m(v, q): the ball's energy at the axisymmetric state (u, p) perturbed by the
    order-m field, averaged over phi:
        int [L(F0 + Hc, p + q) + L(F0 + Hs, p)] dV / 2      (m >= 1),
        int L(F0 + Hs, p) dV                                  (m = 0, torsion; q None),
    L the Lagrangian density of `model.energy` (bulk, multiplier and the surface tension
    times the 3D area element |cof(F) N|) of a full 3x3 F.  Its second derivative in
    (v, q) at v = q = 0 is the sector-m Hessian (the mixed terms of cos and sin, and the
    pressure with Hs, integrate to zero over phi; docs/theory/sphere.md)."""
    if model.geometry is not BALL:
        raise ParameterError("the Fourier sectors are the ball's (geometry sphere)")
    mesh = om.mesh
    g = c.g_var if c.g_var is not None else c.g
    F2, J, x = kinematics(u, om)
    xi = reference_coordinates(om)
    X = reference_map(xi, om.computational)
    F0 = BALL.deformation_gradient(F2, X, x)
    Hc, Hs = sector_gradients(v, m, om)
    parts = [(Hs, p)] if m == 0 else [(Hc, p + q), (Hs, p)]
    wt = sector_weight(m)
    dV = ufl.det(J) * orientation(om) * BALL.weight(X) * wt
    dx = ufl.Measure("dx", domain=mesh, subdomain_data=om.cell_tags,
                     metadata={"quadrature_degree": BULK_DEGREE})
    ds = ufl.Measure("ds", domain=mesh, subdomain_data=om.facet_tags,
                     metadata={"quadrature_degree": SURFACE_DEGREE})
    n = ufl.FacetNormal(mesh)
    # the reference normal times the reference length per mesh length, in 3D
    Nds = cof2(J) * n
    N3 = ufl.as_vector([Nds[0], Nds[1], 0])
    total = 0
    for H, pres in parts:
        F = F0 + H
        for region in (LUMEN, CORTEX):
            G2 = model.growth_tensor(g, region, X)
            hoop = 1 if region == LUMEN else model.tissue.growth.stretches(g)[1]
            G = BALL.growth_tensor(G2, hoop)
            total += (model.tissue.material.strain_energy(F, G)
                      - pres * (ufl.det(F) - ufl.det(G))) * dV * dx(region)
        cofF = ufl.det(F) * ufl.inv(F).T
        total += c.alpha_gamma * ufl.sqrt(ufl.inner(cofF * N3, cofF * N3)) \
            * BALL.weight(X) * wt * ds(FREE)
    return total

# ----------------------------------------------------------------------------------------
# The ball meshed in 3D (organoid.fem.ball3d): the same tissue on a tetrahedral mesh
# ----------------------------------------------------------------------------------------
BULK_DEGREE_3D = 4      # P2 on affine tetrahedra: W, det F and their derivatives are
SURFACE_DEGREE_3D = 6   # polynomials of degree <= 4 in the cell; the area element a root


def growth_tensor_3d(growth: GrowthLaw, g, X):
    """G of the shell in 3D Cartesian components: g_R E_R (x) E_R + g_T (I - E_R (x) E_R)
    from the law's stretches (GrowthLaw.tensor is the plane one); g I for isotropic
    growth, with no E_R."""
    if isinstance(growth, IsotropicGrowth):
        return g * ufl.Identity(3)
    gr, gt = growth.stretches(g)
    eR = X / ufl.sqrt(ufl.inner(X, X))
    P = ufl.outer(eR, eR)
    return gr * P + gt * (ufl.Identity(3) - P)


def energy_3d(tissue: Tissue, u, p, c: Coefficients, mesh, cell_tags, facet_tags) -> Energy:
    """Pi(u, p) of the ball on a 3D mesh of the reference ball (core LUMEN, shell CORTEX,
    outer sphere FREE): sum over the regions of int W3(F G^-1) det G - p (det F - det G)
    dX, plus alpha_gamma times the deformed area int |cof(F) N| dA of the outer sphere.
    F = I + grad u is 3x3, so Material.strain_energy is the 3D tissue W3(I1) = W(I1 - 1)
    of organoid.sphere_base."""
    g = c.g_var if c.g_var is not None else c.g
    X = ufl.SpatialCoordinate(mesh)
    F = ufl.Identity(3) + ufl.grad(u)
    dx = ufl.Measure("dx", domain=mesh, subdomain_data=cell_tags,
                     metadata={"quadrature_degree": BULK_DEGREE_3D})
    ds = ufl.Measure("ds", domain=mesh, subdomain_data=facet_tags,
                     metadata={"quadrature_degree": SURFACE_DEGREE_3D})
    bulk = constraint = volume_change = 0
    for region in (LUMEN, CORTEX):
        G = ufl.Identity(3) if region == LUMEN else growth_tensor_3d(tissue.growth, g, X)
        bulk += tissue.material.strain_energy(F, G) * dx(region)
        change = ufl.det(F) - ufl.det(G)
        constraint += -p * change * dx(region)
        volume_change += change * dx(region)
    N = ufl.FacetNormal(mesh)
    cofN = ufl.cofac(F) * N
    surface = c.alpha_gamma * ufl.sqrt(ufl.inner(cofN, cofN)) * ds(FREE)
    return Energy(total=bulk + constraint + surface, bulk=bulk, constraint=constraint,
                  surface=surface, springs=0, volume_change=volume_change)
