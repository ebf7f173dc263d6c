"""The imperfection that triggers the instability (Section 5.1): a reference perturbation
dX of amplitude ~1e-5 shaped as the critical mode.

stroh       dX = eps (U(R) cos(m Theta) E_R + V(R) sin(m Theta) E_Theta), the Stroh
            incremental mode at (m_cr, g_cr) (organoid.stroh.incremental_mode; max |U| = 1).
eigenvector the displacement part of a given field, normally the critical FE eigenvector
            of the Hessian (computed by the driver with organoid.numerics.stability), scaled to
            max |dX| = eps over the nodes.
defect      a dent localised at the outer surface on the symmetry axis Theta = 0, the seed
            of a crease (as in the FE crease studies of Cai, Chen, Hayward and Suo):
            dX = -eps f(R) exp(-Theta^2 / (2 w^2)) E_R, f(R) = ((R - alpha_R) /
            (1 - alpha_R))^2 in the cortex and 0 in the lumen (so |dX| = eps at R = 1,
            Theta = 0, with the Gaussian's angular width w; Theta taken in (-pi, pi]).

dX lives in a P2 vector space (Cartesian components) and enters organoid.fem.energy as the
perturbation of the reference position X.  It is compatible with the boundary conditions:
U, V ~ R^(m-1) vanish at R = 0, and on the symmetry edges Theta = 0, pi, sin(m Theta) = 0
and E_R = (+-1, 0), so dX . e_2 = 0 there (checked by `check_compatible`); the defect is
radial, so the same holds for it, and it vanishes in the lumen.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..params import ParameterError
from ..stroh import incremental_mode
from ..tissue import PAPER_TISSUE
from . import compat
from .mesh import CENTRE, SYM_BOTTOM, SYM_TOP, interpolate, reference_polar

PERTURBATIONS = ("stroh", "eigenvector", "defect")
DEFAULT_AMPLITUDE = 1e-5
# the defect's default angular width (radians): a few cortex thicknesses at alpha_R = 0.9
DEFAULT_DEFECT_WIDTH = 0.05


@dataclass(frozen=True)
class Imperfection:
    dX: object            # dolfinx Function (P2 vector) or None when amplitude = 0
    amplitude: float
    kind: str
    m: int | None
    g: float | None       # growth at which the mode was computed
    width: float | None = None   # the defect's angular width


def check_amplitude(eps) -> float:
    try:
        x = float(eps)
    except (TypeError, ValueError):
        raise ParameterError(f"imperfection amplitude must be a number, got {eps!r}") from None
    if not np.isfinite(x) or x < 0:
        raise ParameterError(f"imperfection amplitude must be finite and >= 0, got {eps!r}")
    return x


def check_width(width) -> float:
    try:
        x = float(width)
    except (TypeError, ValueError):
        raise ParameterError(f"defect width must be a number, got {width!r}") from None
    if not (np.isfinite(x) and 0 < x <= np.pi):
        raise ParameterError(f"defect width must lie in (0, pi], got {width!r}")
    return x


def defect_shape(R, Theta, alpha_R: float, amplitude: float, width: float) -> np.ndarray:
    """The defect's dX (Cartesian, shape (2, n)) at reference points (R, Theta): the
    inward dent of the module docstring."""
    t = np.angle(np.exp(1j * np.asarray(Theta, dtype=float)))   # in (-pi, pi]
    s = np.clip((np.asarray(R, dtype=float) - alpha_R) / (1.0 - alpha_R), 0.0, None)
    ur = -amplitude * s ** 2 * np.exp(-0.5 * (t / width) ** 2)
    return np.vstack([ur * np.cos(Theta), ur * np.sin(Theta)])


def defect_imperfection(om, params, amplitude=DEFAULT_AMPLITUDE, width=DEFAULT_DEFECT_WIDTH,
                        V=None) -> Imperfection:
    """The seeded defect of the module docstring: an inward dent of depth eps at R = 1,
    Theta = 0, of angular width `width`."""
    eps = check_amplitude(amplitude)
    w = check_width(width)
    if eps == 0:
        return Imperfection(None, 0.0, "defect", None, None, w)
    V = compat.vector_p2_space(om.mesh) if V is None else V

    def shape(xi):
        R, T = reference_polar(xi, om.computational)
        return defect_shape(R, T, params.alpha_R, eps, w)

    import dolfinx.fem as fem
    dX = fem.Function(V, name="imperfection")
    interpolate(dX, shape, om)
    dX.x.scatter_forward()
    return Imperfection(dX, eps, "defect", None, None, w)


def stroh_imperfection(om, params, m: int, g: float, amplitude=DEFAULT_AMPLITUDE,
                       V=None, model=None) -> Imperfection:
    """dX = eps (U cos(m Theta) E_R + V sin(m Theta) E_Theta) from the Stroh mode (m, g)."""
    eps = check_amplitude(amplitude)
    if eps == 0:
        return Imperfection(None, 0.0, "stroh", m, g)
    mode = incremental_mode(params, m, g,
                            tissue=PAPER_TISSUE if model is None else model.tissue)
    V = compat.vector_p2_space(om.mesh) if V is None else V

    def shape(xi):
        R, T = reference_polar(xi, om.computational)
        U, W = mode.at_reference(np.clip(R, 0.0, 1.0))
        ur, ut = U * np.cos(m * T), W * np.sin(m * T)
        return eps * np.vstack([ur * np.cos(T) - ut * np.sin(T), ur * np.sin(T) + ut * np.cos(T)])

    import dolfinx.fem as fem
    dX = fem.Function(V, name="imperfection")
    interpolate(dX, shape, om)
    dX.x.scatter_forward()
    return Imperfection(dX, eps, "stroh", m, g)


def eigenvector_imperfection(om, field, amplitude=DEFAULT_AMPLITUDE, m=None, g=None,
                             V=None) -> Imperfection:
    """dX = eps * field / max|field| for a displacement-shaped Function `field` (any vector
    element on om.mesh; interpolated into P2 through a UFL Expression, which also handles
    the enriched P2+bubble space)."""
    import dolfinx.fem as fem
    eps = check_amplitude(amplitude)
    if eps == 0:
        return Imperfection(None, 0.0, "eigenvector", m, g)
    V = compat.vector_p2_space(om.mesh) if V is None else V
    dX = fem.Function(V, name="imperfection")
    dX.interpolate(compat.expression(field, V))
    vals = dX.x.array.reshape(-1, 2)
    n_owned = V.dofmap.index_map.size_local
    peak = om.mesh.comm.allreduce(float(np.max(np.linalg.norm(vals[:n_owned], axis=1),
                                               initial=0.0)), op=compat.MPI.MAX)
    if peak == 0:
        raise ParameterError("the eigenvector imperfection is identically zero")
    dX.x.array[:] *= eps / peak
    dX.x.scatter_forward()
    return Imperfection(dX, eps, "eigenvector", m, g)


def check_compatible(imp: Imperfection, om, tol=1e-12) -> float:
    """Largest violation of the Dirichlet conditions by dX (u = 0 at R = 0, dX . e_2 = 0 on
    the symmetry edges); global over ranks."""
    if imp.dX is None:
        return 0.0
    import dolfinx.fem as fem
    V = imp.dX.function_space
    ft = om.facet_tags
    fdim = om.mesh.topology.dim - 1
    vals = imp.dX.x.array.reshape(-1, 2)
    worst = 0.0
    sym = np.concatenate([ft.find(SYM_BOTTOM), ft.find(SYM_TOP)])
    d = fem.locate_dofs_topological(V, fdim, sym)
    if len(d):
        worst = max(worst, float(np.max(np.abs(vals[d, 1]))))
    if om.computational:
        d = fem.locate_dofs_topological(V, fdim, ft.find(CENTRE))
        if len(d):
            worst = max(worst, float(np.max(np.abs(vals[d]))))
    return om.mesh.comm.allreduce(worst, op=compat.MPI.MAX)
