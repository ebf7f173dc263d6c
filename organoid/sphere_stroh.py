"""Linear stability of the spherical organoid: Stroh formulation and impedance method.

Poloidal modes of degree l (the spectrum does not depend on the order m, so the
axisymmetric Y_l^0 = P_l(cos theta) stands for all 2l + 1):

    u = U(r) P_l e_r + V(r) dP_l/dtheta e_theta,   delta p = Q(r) P_l,
    chi e_r = s_rr(r) P_l e_r + s_rt(r) dP_l/dtheta e_theta,

eta = [U, V, r s_rr, r s_rt], d eta / d log r = N eta with L = l (l + 1) and, for
B_e = diag(b_r, b_t, b_t), a = 2 W1, d = 4 W11 (at I1 - 1, see organoid.sphere_base),

    A1 = a b_t, A2 = a b_r, q = p / A2, s = A1 - p q,
    K = A1 + 2 A2 + 3 p + 2 d (b_r - b_t)^2,  M = A2 + p + d (b_r - b_t)^2,
    N = [[-2, L, 0, 0], [-q, q, 0, 1/A2],
         [L s + 2 K, -L (s + K), 1, L q],
         [-(A1 + p) - 2 M - s, L M - (A1 + p)(1 - L) + s, -1, -1 - q]],

the surface impedance (r s = Z_o U at r_o, from delta(-gamma 2H n da)) Z_o =
-(alpha_gamma / r_o) [[L + 2, -2 L], [-2, 2]], the regular core solutions r^(l-1), r^(l+1),
the Riccati equation integrated in its projective (frame) form from r_o to r_i and the
pole-free bifurcation function det[Phi(r_i), W_core].  l = 1 is a rigid translation (the
function vanishes identically); the modes are l >= 2.  Derivation: docs/theory/sphere.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .params import ParameterError, Params, check_growth
from .sphere_base import SphereBaseState, SphereBatch, admissible_g_max, check_sphere_params
from .stroh import (Criterion, _gram_schmidt_inplace, _march, _qr_pos, localisation_of,
                    matching_criterion, mode_profile)
from .threshold_scan import (NoRootError, adaptive_thresholds, interface_transition,
                             search_thresholds)
from .tissue import PAPER_TISSUE, Tissue, check_tissue


def check_degree(l) -> int:
    """A spherical-harmonic degree: integer >= 2 (l = 0 is radial, l = 1 a translation)."""
    try:
        li = int(l)
    except (TypeError, ValueError):
        raise ParameterError(f"degree l must be an integer, got {l!r}") from None
    if li != l or li < 2:
        raise ParameterError(f"degree l must be an integer >= 2, got {l!r}")
    return li


# ----------------------------------------------------------------------------------------
# Stroh matrices
# ----------------------------------------------------------------------------------------
def sphere_blocks(l, b_r, b_t, p, a=1.0, d=0.0):
    """Stroh matrix N (..., 4, 4) of a poloidal mode of degree l for d eta / d log r."""
    l, b_r, b_t, p, a, d = np.broadcast_arrays(
        *(np.asarray(x, float) for x in (l, b_r, b_t, p, a, d)))
    L = l * (l + 1.0)
    A1, A2 = a * b_t, a * b_r
    q = p / A2
    s = A1 - p * q
    e2 = d * (b_r - b_t) ** 2
    K = A1 + 2.0 * A2 + 3.0 * p + 2.0 * e2
    M = A2 + p + e2
    N = np.zeros(l.shape + (4, 4))
    N[..., 0, 0] = -2.0
    N[..., 0, 1] = L
    N[..., 1, 0] = -q
    N[..., 1, 1] = q
    N[..., 1, 3] = 1.0 / A2
    N[..., 2, 0] = L * s + 2.0 * K
    N[..., 2, 1] = -L * (s + K)
    N[..., 2, 2] = 1.0
    N[..., 2, 3] = L * q
    N[..., 3, 0] = -(A1 + p) - 2.0 * M - s
    N[..., 3, 1] = L * M - (A1 + p) * (1.0 - L) + s
    N[..., 3, 2] = -1.0
    N[..., 3, 3] = -1.0 - q
    return N


def surface_impedance(l, alpha_gamma, r_o):
    """Z_o with [r s_rr, r s_rt] = Z_o [U, V] at r = r_o; shape (..., 2, 2)."""
    l, r_o = np.broadcast_arrays(np.asarray(l, float), np.asarray(r_o, float))
    L = l * (l + 1.0)
    f = -alpha_gamma / r_o
    Z = np.empty(l.shape + (2, 2))
    Z[..., 0, 0] = f * (L + 2.0)
    Z[..., 0, 1] = -2.0 * f * L
    Z[..., 1, 0] = -2.0 * f
    Z[..., 1, 1] = 2.0 * f
    return Z


def core_vectors(l, p_L):
    """Columns w1, w2 (..., 4, 2): the core solutions w r^lambda regular at the centre,
    lambda = l - 1 (u = grad(r^l P_l)) and l + 1.  U, V from incompressibility
    (lambda U = -2 U + L V), r s_rt from the V row and r s_rr from the s_rt row of N_L."""
    l, p = np.broadcast_arrays(np.asarray(l, float), np.asarray(p_L, float))
    N = sphere_blocks(l, 1.0, 1.0, p)
    L = l * (l + 1.0)
    W = np.empty(l.shape + (4, 2))
    for j, lam in enumerate((l - 1.0, l + 1.0)):
        U, V = L, lam + 2.0
        T = lam * V + p * (U - V)
        S = N[..., 3, 0] * U + N[..., 3, 1] * V - (1.0 + p + lam) * T
        W[..., 0, j], W[..., 1, j], W[..., 2, j], W[..., 3, j] = U, V, S, T
    return W


def _balance(l):
    """Diagonal scaling (..., 4) making every entry of N O(sqrt L)."""
    rl = np.sqrt(np.asarray(l, float) * (np.asarray(l, float) + 1.0))
    return np.stack([np.ones_like(rl), rl, 1.0 / rl, np.ones_like(rl)], axis=-1)


def mode_steps(l, tissue: Tissue = PAPER_TISSUE):
    """Magnus steps across the shell for degree l (error below 1e-8 in g_l, tested against
    twice the count); other materials get twice the neo-Hookean count (as the disk)."""
    n = 20 + 2 * np.asarray(l, dtype=int)
    return n if check_tissue(tissue).material.neo_hookean else 2 * n


def _integrate_frame(l, params: Params, g, n_steps, store: bool = False,
                     tissue: Tissue = PAPER_TISSUE):
    """Phi' = N Phi from r_o (Phi = [I; Z_o]) down to r_i, 6th-order Magnus, Gram-Schmidt
    every step, in the balanced variables.  Returns Phi(r_i) orthonormal (positive R) and
    p_L; with store=True (scalar l, g) also the t grid, frames, R factors and scale."""
    l, g = np.broadcast_arrays(np.asarray(l, float), np.asarray(g, float))
    shape = l.shape
    lf, gf = l.ravel(), g.ravel()
    n_e = np.broadcast_to(np.asarray(n_steps, dtype=int), shape).ravel()
    sb = SphereBatch(params, gf, tissue)
    t_o = np.log(sb.r_o)
    t_i = math.log(params.alpha_R)
    h = (t_i - t_o) / n_e
    scale = _balance(lf)[..., None]          # (n, 4, 1)
    col = np.swapaxes(scale, -1, -2)
    Psi = np.zeros(lf.shape + (4, 2))
    Psi[:, 0, 0] = 1.0
    Psi[:, 1, 1] = 1.0
    Psi[:, 2:, :] = surface_impedance(lf, params.alpha_gamma, sb.r_o)
    Psi = Psi * scale
    _gram_schmidt_inplace(Psi)

    balance = scale / col  # (n, 4, 4): row scale over column scale

    def generator(r, bb):
        N = sphere_blocks(lf[bb, None], *sb.coefficients(r, bb[:, None]))
        N *= balance[bb, None]
        return N

    Psi, stored = _march(Psi, t_o, h, n_e, generator, store)
    Phi, _ = _qr_pos(Psi / scale)
    Phi = Phi.reshape(shape + (4, 2))
    p_L = sb.p_L.reshape(shape)
    if store:
        return (Phi, p_L, *stored, scale[0])
    return Phi, p_L


def _normalised_core(l, p_L):
    W = core_vectors(l, p_L)
    return W / np.linalg.norm(W, axis=-2, keepdims=True)


def criterion(l, g, params: Params, n_steps=None, tissue: Tissue = PAPER_TISSUE) -> Criterion:
    """The bifurcation functions at broadcast (l, g)."""
    l = np.asarray(l)
    if n_steps is None:
        n_steps = mode_steps(l, tissue)
    Phi, p_L = _integrate_frame(l, params, g, n_steps, tissue=tissue)
    return matching_criterion(Phi, _normalised_core(np.broadcast_to(l, p_L.shape), p_L))


# ----------------------------------------------------------------------------------------
# Thresholds
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DegreeThresholds:
    """g_l for a set of degrees; NaN where no root lies in (1, g_max]."""
    params: Params
    degrees: np.ndarray
    g: np.ndarray
    g_max: float
    tissue: Tissue = PAPER_TISSUE
    g_limit: str = ""


def degree_thresholds(params: Params, degrees, g_max: float = 4.0, dg: float = 0.05,
                      xtol: float = 1e-9, n_steps=None,
                      tissue: Tissue = PAPER_TISSUE) -> DegreeThresholds:
    """First g in (1, g_max] where the criterion changes sign at a genuine root (not a pole
    of Z), for each degree: a coarse scan in g brackets the sign changes of F, each is
    confirmed with the accurate step count on a tight bracket and refined by safeguarded
    secant iterations (organoid.threshold_scan.scan_thresholds)."""
    ls = np.array([check_degree(x) for x in np.atleast_1d(degrees)], dtype=int)
    check_sphere_params(params)
    result, g_max, g_limit = search_thresholds(params, ls, criterion, mode_steps,
                                               admissible_g_max, g_max, dg, xtol, n_steps,
                                               tissue)
    return DegreeThresholds(params=params, degrees=ls, g=result, g_max=g_max, tissue=tissue,
                            g_limit=g_limit)


@dataclass(frozen=True)
class SphereThreshold:
    """g_cr = min_l g_l of the sphere, attained at l_cr."""
    params: Params
    g_cr: float
    l_cr: int
    g_l: dict = field(repr=False)
    l_max: int = 0
    g_max: float = 4.0
    no_root: tuple = ()
    tissue: Tissue = PAPER_TISSUE
    g_limit: str = ""

    @property
    def m_cr(self) -> int:
        """l_cr under the disk threshold's name: the critical wavenumber the FE drivers
        read of either geometry."""
        return self.l_cr

    def as_dict(self) -> dict:
        return {"geometry": "sphere", "alpha_R": self.params.alpha_R,
                "alpha_gamma": self.params.alpha_gamma, "g_cr": self.g_cr, "l_cr": self.l_cr,
                "g_l": {str(k): v for k, v in sorted(self.g_l.items())},
                **self.tissue.as_dict()}


def sphere_threshold(alpha_R, alpha_gamma=0.0, l_max: int | None = None, g_max: float = 4.0,
                     tissue: Tissue = PAPER_TISSUE) -> SphereThreshold:
    """g_cr, l_cr and g_l for l = 2..l_max; l_max=None: blocks of 30 degrees are added until
    the last ten rise above g_cr and probes at 2x, 4x, 8x the cut-off are above it too."""
    params = check_sphere_params(Params(alpha_R, alpha_gamma))
    kw = {"tissue": check_tissue(tissue)}
    if l_max is not None:
        l_max = check_degree(l_max)
        dt = degree_thresholds(params, np.arange(2, l_max + 1), g_max=g_max, **kw)
        return _threshold_from(params, dt.degrees, dt.g, l_max, dt)

    def thresholds(ls, g_max):
        return degree_thresholds(params, ls, g_max=g_max, **kw)

    ls, g, dt = adaptive_thresholds(thresholds, g_max)
    return _threshold_from(params, ls, g, int(ls[-1]), dt)


def _threshold_from(params, ls, g, l_max, dt: DegreeThresholds) -> SphereThreshold:
    finite = np.isfinite(g)
    if not finite.any():
        why = f"; the search stops there: {dt.g_limit}" if dt.g_limit else "; raise g_max"
        raise NoRootError(f"no degree in 2..{l_max} bifurcates below g = {dt.g_max:g} "
                          f"(sphere, alpha_R={params.alpha_R:g}, "
                          f"alpha_gamma={params.alpha_gamma:g}){why}")
    k = int(np.nanargmin(g))
    return SphereThreshold(params=params, g_cr=float(g[k]), l_cr=int(ls[k]),
                           g_l={int(a): float(b) for a, b in zip(ls, g) if np.isfinite(b)},
                           l_max=int(l_max), g_max=float(dt.g_max),
                           no_root=tuple(int(a) for a, b in zip(ls, g) if not np.isfinite(b)),
                           tissue=dt.tissue, g_limit=dt.g_limit)


# ----------------------------------------------------------------------------------------
# Mode shape and localisation
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SphereMode:
    """u = U(r) P_l e_r + V(r) P_l' e_theta at (l, g), max |U| = 1."""
    params: Params
    l: int
    g: float
    r: np.ndarray
    U: np.ndarray
    V: np.ndarray
    residual: float

    @property
    def surface_ratio(self) -> float:
        """|U(r_o)| / |U(r_i)|."""
        U_i = abs(np.interp(self.params.alpha_R, self.r, self.U))
        return abs(self.U[-1]) / U_i if U_i > 0 else np.inf

    @property
    def localisation(self) -> str:
        """'interface' or 'surface', by the rule of the disk (organoid.stroh.localisation_of)."""
        return localisation_of(self.surface_ratio)


def sphere_mode(params: Params, l: int, g: float, n_steps=None, n_core: int = 60,
                tissue: Tissue = PAPER_TISSUE) -> SphereMode:
    """Mode shape: the null vector of [Phi(r_i), W_core], carried back along the inward
    integration through the stored Gram-Schmidt factors (stable for any l)."""
    l, g = check_degree(l), check_growth(g)
    SphereBaseState(params, g, tissue)
    if n_steps is None:
        n_steps = 4 * int(np.max(mode_steps(l, tissue)))
    _, p_L, ts, frames, rfac, scale = _integrate_frame(
        np.array(float(l)), params, np.array(g), n_steps, store=True, tissue=tissue)
    W = _normalised_core(np.array(float(l)), p_L)
    r, U, V, residual = mode_profile(l, ts, frames, rfac, lambda x: x / scale, W,
                                     params.alpha_R, n_core)
    return SphereMode(params=params, l=l, g=g, r=r, U=U, V=V, residual=residual)


def critical_sphere_mode(th: SphereThreshold) -> SphereMode:
    return sphere_mode(th.params, th.l_cr, th.g_cr, tissue=th.tissue)


def sphere_transition(alpha_R: float, lo: float = 0.0, hi: float = 3.0, tol: float = 1e-3,
                      g_max: float = 4.0, tissue: Tissue = PAPER_TISSUE) -> float:
    """The smallest alpha_gamma at which the sphere's critical mode localises at the
    core-shell interface (bisection on the localisation, surface below)."""
    def at_interface(ag):
        th = sphere_threshold(alpha_R, ag, g_max=g_max, tissue=tissue)
        return critical_sphere_mode(th).localisation == "interface"

    return interface_transition(at_interface, lo, hi, tol, "the sphere's critical mode",
                                alpha_R)


# ----------------------------------------------------------------------------------------
# Flat (large-degree) limits: frozen coefficients at the surface or at the interface
# ----------------------------------------------------------------------------------------
def _decaying(N, sign):
    """Orthonormal basis (4, 2) of the solutions w r^mu of the constant-coefficient system N
    with sign * Re(mu) > 0 (decaying towards r -> 0 for sign = +1, away from it for -1):
    the leading columns of the sorted real Schur form (real also for a complex pair)."""
    from scipy.linalg import schur
    _, Q, dim = schur(np.asarray(N, float), output="real", sort="rhp" if sign > 0 else "lhp")
    if dim != 2:
        raise ValueError(f"frozen system has {dim} decaying solutions, not 2")
    Q = Q[:, :2].copy()
    # Schur fixes the plane, not its orientation: orient it by the displacement block so
    # that the criteria below change sign at roots only (and at poles, det Q_U = 0)
    if np.linalg.det(Q[:2]) < 0:
        Q[:, 1] *= -1.0
    return Q


def frozen_surface_criterion(N, Z):
    """det(Phi_S - Z Phi_U) of the solutions decaying into the body (r < r_o) of the
    frozen system N at the surface, normalised by the frame."""
    Phi = _decaying(N, +1)
    M = Phi[..., 2:, :] - Z @ Phi[..., :2, :]
    return np.linalg.det(M)


def frozen_interface_criterion(N_out, N_in):
    """det[Phi_out, Phi_in]: solutions decaying away from the interface on both sides."""
    return np.linalg.det(np.concatenate([_decaying(N_out, -1), _decaying(N_in, +1)], axis=-1))
