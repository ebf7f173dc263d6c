"""The radially symmetric base state (Section 3.3), dimensionless (mu = R_o = 1).

Closed form for the paper's case (neo-Hookean tissue, isotropic growth); for another
material W(I1) or growth law G = diag(g_R, g_T), the multiplier by Chebyshev quadrature and
the bulk energy by Gauss-Legendre.  The derivation is in docs/theory/model.md ("The radial
base state") and docs/extensions.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .materials import GrowthLaw
from .params import ParameterError, Params, check_growth
from .tissue import PAPER_TISSUE, Tissue, check_tissue


def growth_stretches(growth: GrowthLaw, g):
    """(g_R, g_T) as float arrays of the shape of g, validated (> 0, finite)."""
    g = np.asarray(g, dtype=float)
    gR, gT = (np.broadcast_to(np.asarray(x, dtype=float), g.shape) for x in growth.stretches(g))
    if not (np.all(np.isfinite(gR)) and np.all(np.isfinite(gT)) and np.all(gR > 0)
            and np.all(gT > 0)):
        raise ParameterError(f"growth law {growth.name!r} must give finite positive stretches")
    return gR, gT


def I1_reached(params: Params, g, tissue: Tissue = PAPER_TISSUE):
    """Largest I1 in the cortex of the base state at growth g (array-valued).  lambda^2 is
    monotone in r, so the maximum of I1 = lambda^2 + lambda^-2 is at r_i or r_o."""
    gR, gT = growth_stretches(check_tissue(tissue).growth, g)
    aR = params.alpha_R
    gg = gR * gT
    c = (gg - 1.0) * aR * aR
    k = gR / gT
    ro2 = gg - c
    l_i = k * aR * aR / (aR * aR + c)
    l_o = k * ro2 / (ro2 + c)
    return np.maximum(l_i + 1.0 / l_i, l_o + 1.0 / l_o)


def admissible_g_max(params: Params, g_max: float, tissue: Tissue = PAPER_TISSUE):
    """(g, reason): the largest g <= g_max at which the material is defined and strongly
    elliptic over the whole cortex (g_max itself and reason "" if nothing stops it before);
    reason names the limit.  The search also stops where the tissue has stiffened to
    2 W1 = STIFFENING_CAP (ten times its shear modulus at rest; Gent: I1 - 2 = 0.9 J_m, before
    the lock-up): beyond, the moduli vary in a boundary layer at the interface that the Magnus
    step count does not resolve, and the step exponentials overflow (docs/extensions.md)."""
    material, growth = check_tissue(tissue).material, tissue.growth
    lo, lim = admissible_bisection(lambda g: I1_reached(params, g, tissue), g_max, material)
    if lim is None:
        return lo, ""
    with np.errstate(all="ignore"):
        a_lim = 2.0 * float(material.W1(np.array(lim * (1 - 1e-9))))
    if a_lim >= 0.999 * STIFFENING_CAP:
        what = (f"stiffens to 2 W1 = {STIFFENING_CAP:g} (the search limit) at I1 = {lim:.6g}"
                + (f", before its lock-up I1 = {material.I1_max:.6g}"
                   if math.isfinite(material.I1_max) else ""))
    else:
        what = f"loses strong ellipticity at I1 = {lim:.6g}"
    return lo * (1 - 1e-9), (f"{material.describe()} {what}, reached at g = {lo:.6g} "
                             f"({growth.name} growth)")


STIFFENING_CAP = 10.0


def admissible_bisection(I1_reached, g_max: float, material):
    """(g, lim): lim the I1 at which `material` stops being admissible (defined, elliptic,
    2 W1 below STIFFENING_CAP) and g the largest growth with I1_reached(g) < lim, by
    bisection to 1e-12; (g_max, None) if I1_reached(g_max) (the largest I1 of the body at
    growth g, increasing in g) stays below it.  I1 is the argument of the material's W."""
    if material.neo_hookean:
        return float(g_max), None
    hi_I1 = float(I1_reached(g_max))
    lim = material.stability_limit(hi_I1, cap=STIFFENING_CAP)
    if lim > hi_I1:
        return float(g_max), None
    lo, hi = 1.0, float(g_max)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if float(I1_reached(mid)) < lim:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-12:
            break
    return lo, lim


# ----------------------------------------------------------------------------------------
# Vectorised base-state coefficients (a batch of g), shared with organoid.stroh
# ----------------------------------------------------------------------------------------
def _cheb_matrix(n):
    """Values at the n Chebyshev points of the first kind -> Chebyshev coefficients."""
    j = np.arange(n)
    k = j[:, None]
    C = (2.0 / n) * np.cos(np.pi * k * (j[None, :] + 0.5) / n)
    C[0] *= 0.5
    return np.cos(np.pi * (j + 0.5) / n), C


def _clenshaw(coef, x):
    """sum_k coef[..., k] T_k(x), coef broadcast against x[..., None]."""
    b1 = np.zeros(np.broadcast(x, coef[..., 0]).shape)
    b2 = np.zeros_like(b1)
    for k in range(coef.shape[-1] - 1, 0, -1):
        b1, b2 = 2.0 * x * b1 - b2 + coef[..., k], b1
    return x * b1 - b2 + coef[..., 0]


def _cheb_integral(coef):
    """Coefficients of an antiderivative (in x) of sum_k coef_k T_k."""
    n = coef.shape[-1]
    out = np.zeros(coef.shape[:-1] + (n + 1,))
    c = np.concatenate([coef, np.zeros(coef.shape[:-1] + (2,))], axis=-1)
    out[..., 1] = c[..., 0] - 0.5 * c[..., 2]
    for k in range(2, n + 1):
        out[..., k] = (c[..., k - 1] - c[..., k + 1]) / (2.0 * k)
    return out


def cheb_antiderivative(g, k, c, r_o, r_i: float, integrand, chop: bool):
    """(inv, P, P1, n): for each distinct g of the batch g (k, c, r_o of its shape), the
    Chebyshev series on [r_i, r_o] of integrand(rho, k, c) (rho of shape (n_g, n), k and c
    (n_g, 1)), of degree n doubled from 32 until the tail is below 1e-13 relative;
    P the coefficients of its antiderivative (zero at r_i), one row per distinct g, P1 their
    value at r_o and inv the row of each g.  chop drops the coefficients below round-off
    for every g."""
    # one series per distinct g (a batch over modes x g repeats each g)
    ug, inv = np.unique(g.ravel(), return_inverse=True)
    first = np.zeros(ug.shape, dtype=int)
    first[inv[::-1]] = np.arange(inv.size)[::-1]
    k, c, r_o = k.ravel()[first], c.ravel()[first], r_o.ravel()[first]
    h = r_o - r_i
    n = 32
    while True:
        x, C = _cheb_matrix(n)
        rho = r_i + 0.5 * h[:, None] * (x + 1.0)
        coef = integrand(rho, k[:, None], c[:, None]) @ C.T
        # absolute floor 1: the integrand is O(1) or larger where it matters
        scale = np.maximum(np.max(np.abs(coef), axis=-1, initial=0.0), 1.0)
        tail = np.max(np.abs(coef[:, -3:]), axis=-1, initial=0.0)
        if np.all(tail <= 1e-13 * scale) or n >= 1024 or not np.all(np.isfinite(coef)):
            break
        n *= 2
    if chop:
        big = np.nonzero(np.any(np.abs(coef) > 1e-16 * scale[:, None], axis=0))[0]
        coef = coef[:, :max(int(big[-1]) + 1 if big.size else 1, 2)]
    P = _cheb_integral(coef) * (0.5 * h[:, None])  # d/dx = (h/2) d/d rho
    return inv.reshape(g.shape), P, P.sum(axis=-1), n


def cheb_integral_to(P, P1, inv, r, r_i: float, r_o, idx=None):
    """int_r^{r_o} of the integrand of the series (P, P1, inv) of cheb_antiderivative at
    radius r, `idx` selecting the batch element of each r (r_o already selected)."""
    x = 2.0 * (r - r_i) / (r_o - r_i) - 1.0
    u = inv if idx is None else inv[idx]
    return P1[u] - _clenshaw(P[u], x)


class RadialBatch:
    """The cortex base state for a batch of g (any shape), as arrays: c, r_o, k, p_L and, at
    current radii r (with `idx` selecting the batch element of each r), the hoop stretch
    squared lambda^2, the multiplier p and the moduli a = 2 W1(I1), d = 4 W11(I1).

    The multiplier is in closed form for neo-Hookean tissue; otherwise the integral
    I(r) = int_r^r_o 2 W1 (lambda^-2 - lambda^2) d rho/rho is represented by its Chebyshev
    series on [r_i, r_o] (degree doubled from 32 until the tail is below 1e-13 relative)."""

    def __init__(self, params: Params, g, tissue: Tissue = PAPER_TISSUE):
        self.params, self.tissue = params, check_tissue(tissue)
        self.material = material = tissue.material
        g = np.asarray(g, dtype=float)
        self.g = g
        aR, ag, ak = params.alpha_R, params.alpha_gamma, params.alpha_k
        self.gR, self.gT = growth_stretches(tissue.growth, g)
        self.gg = self.gR * self.gT
        self.k = self.gR / self.gT
        self.c = (self.gg - 1.0) * aR * aR
        self.r_o = np.sqrt(self.gg - self.c)
        self.T_o = -ag / self.r_o - ak * (1.0 - 1.0 / self.r_o)
        self.nh = material.neo_hookean
        if not self.nh:
            self._build_table()
        r_i = np.full(g.shape, aR)
        lam2_i = self.lam2(r_i)
        a_i, _ = self.moduli(r_i, lam2=lam2_i)
        self.p_i = self.pressure(r_i, lam2=lam2_i, a=a_i)
        self.p_L = self.p_i + 1.0 - a_i / lam2_i

    def _sel(self, x, idx):
        return x if idx is None else x[idx]

    def lam2(self, r, idx=None):
        """Hoop elastic stretch squared, = B_e hoop component (beta of Section 4.2)."""
        c, k = self._sel(self.c, idx), self._sel(self.k, idx)
        return k * r * r / (r * r + c)

    def moduli(self, r, idx=None, lam2=None):
        """a = 2 W1(I1), d = 4 W11(I1) at radius r."""
        if self.nh:
            shape = np.broadcast(r, self._sel(self.c, idx)).shape
            return np.ones(shape), np.zeros(shape)
        lam2 = self.lam2(r, idx) if lam2 is None else lam2
        I1 = lam2 + 1.0 / lam2
        return 2.0 * self.material.W1(I1), 4.0 * self.material.W11(I1)

    def _build_table(self):
        material = self.material

        def integrand(rho, k, c):
            lam2 = k * rho * rho / (rho * rho + c)
            I1 = lam2 + 1.0 / lam2
            return 2.0 * material.W1(I1) * (1.0 / lam2 - lam2) / rho

        self._inv, self._P, self._P1, self.n_cheb = cheb_antiderivative(
            self.g, self.k, self.c, self.r_o, self.params.alpha_R, integrand, chop=True)

    def integral(self, r, idx=None):
        """I(r) = int_r^{r_o} 2 W1 (lambda^-2 - lambda^2) d rho / rho (general materials)."""
        return cheb_integral_to(self._P, self._P1, self._inv, r, self.params.alpha_R,
                                self._sel(self.r_o, idx), idx)

    def pressure(self, r, idx=None, lam2=None, a=None):
        """Multiplier p in the cortex at current radius r."""
        c, ro, k = self._sel(self.c, idx), self._sel(self.r_o, idx), self._sel(self.k, idx)
        T_o = self._sel(self.T_o, idx)
        if self.nh:
            # T_rr = T_o + [F(r_o) - F(r)], F = (log rho - c/(2 rho^2))/k - k/2 log(rho^2 + c)
            return ((1.0 + c / (2 * r * r) + c / (2 * ro * ro) + np.log(r / ro)) / k
                    + 0.5 * k * np.log((ro * ro + c) / (r * r + c)) - T_o)
        lam2 = self.lam2(r, idx) if lam2 is None else lam2
        if a is None:
            a, _ = self.moduli(r, idx, lam2=lam2)
        return a / lam2 - T_o - self.integral(r, idx)

    def coefficients(self, r, idx=None):
        """(lambda^2, p, a, d) at radius r: everything the Stroh blocks need."""
        lam2 = self.lam2(r, idx)
        a, d = self.moduli(r, idx, lam2=lam2)
        return lam2, self.pressure(r, idx, lam2=lam2, a=a), a, d


@dataclass(frozen=True)
class BaseState:
    """The radial base state at growth g of a tissue (default the paper's, for which every
    formula is the closed form above)."""
    params: Params
    g: float
    tissue: Tissue = PAPER_TISSUE

    def __post_init__(self):
        object.__setattr__(self, "g", check_growth(self.g))
        tissue = check_tissue(self.tissue)
        closed = tissue.is_paper_model
        object.__setattr__(self, "_closed", closed)
        if not closed:
            if not tissue.material.neo_hookean:
                tissue.material.check_range(
                    float(I1_reached(self.params, self.g, tissue)),
                    where=f" by the base state at g = {self.g:g} ({tissue.growth.name} growth)")
            object.__setattr__(self, "_batch", RadialBatch(self.params, np.array(self.g),
                                                           tissue))

    @property
    def closed_form(self) -> bool:
        """True for the paper's case (neo-Hookean, isotropic growth)."""
        return self._closed

    # ---- geometry -------------------------------------------------------------------
    @property
    def growth_stretches(self):
        """(g_R, g_T): the polar components of G in the cortex."""
        gR, gT = growth_stretches(self.tissue.growth, self.g)
        return float(gR), float(gT)

    @property
    def c(self) -> float:
        if self._closed:
            return (self.g**2 - 1.0) * self.params.alpha_R**2
        return float(self._batch.c)

    @property
    def r_i(self) -> float:
        return self.params.alpha_R

    @property
    def r_o(self) -> float:
        if self._closed:
            return math.sqrt(self.g**2 - self.c)
        return float(self._batch.r_o)

    @property
    def _gg(self) -> float:
        return self.g**2 if self._closed else float(self._batch.gg)

    def r(self, R):
        """Current radius of the material circle of reference radius R (eq. r)."""
        R = np.asarray(R, dtype=float)
        cortex = R > self.params.alpha_R
        return np.where(cortex, np.sqrt(np.maximum(self._gg * R**2 - self.c, 0.0)), R)

    def R_of_r(self, r):
        """Inverse map (eq. Rr')."""
        r = np.asarray(r, dtype=float)
        if self._closed:
            return np.where(r > self.r_i, np.sqrt(r**2 + self.c) / self.g, r)
        return np.where(r > self.r_i, np.sqrt((r**2 + self.c) / self._gg), r)

    def stretches(self, R):
        """Elastic stretches (radial, hoop) of F_e = F G^-1; their product is 1."""
        R = np.asarray(R, dtype=float)
        r = self.r(R)
        cortex = R > self.params.alpha_R
        gT = self.g if self._closed else self.growth_stretches[1]
        lam_r = np.where(cortex, gT * R / np.where(r > 0, r, 1.0), 1.0)
        lam_t = np.where(cortex, r / (gT * np.where(R > 0, R, 1.0)), 1.0)
        return lam_r, lam_t

    def beta(self, r):
        """beta_C = hoop component of B_e (Section 4.2): r^2/(r^2 + c) for isotropic growth,
        (g_R/g_T) r^2/(r^2 + c) in general."""
        r = np.asarray(r, dtype=float)
        if self._closed:
            return r**2 / (r**2 + self.c)
        return self._batch.lam2(r)

    def I1(self, r):
        """I1 = tr B_e in the cortex at current radius r."""
        b = self.beta(r)
        return b + 1.0 / b

    def moduli(self, r):
        """(a, d) = (2 W1(I1), 4 W11(I1)) at current radius r in the cortex (1, 0 for the
        neo-Hookean tissue)."""
        r = np.asarray(r, dtype=float)
        if self._closed:
            return np.ones(r.shape), np.zeros(r.shape)
        return self._batch.moduli(r)

    # ---- multiplier and stresses ----------------------------------------------------
    def p_C(self, r):
        """Multiplier in the cortex as a function of the current radius (eq. pCortex)."""
        r = np.asarray(r, dtype=float)
        if not self._closed:
            return self._batch.pressure(r)
        c, ro = self.c, self.r_o
        ag, ak = self.params.alpha_gamma, self.params.alpha_k
        return (1.0 + c / (2 * r**2) + c / (2 * ro**2) + np.log(r / ro)
                + 0.5 * np.log((ro**2 + c) / (r**2 + c)) + ag / ro + ak * (1.0 - 1.0 / ro))

    @property
    def p_L(self) -> float:
        """Multiplier in the lumen (eq. r<ri)."""
        if not self._closed:
            return float(self._batch.p_L)
        return float(self.p_C(self.r_i)) + 1.0 - self.g**2

    def pressure(self, r):
        """Multiplier p at current radius r (lumen and cortex)."""
        r = np.asarray(r, dtype=float)
        inside = r <= self.r_i
        rr = np.where(inside, self.r_i, r)
        return np.where(inside, self.p_L, self.p_C(rr))

    def pressure_reference(self, R):
        """Multiplier p at reference radius R (what the FE pressure field approximates)."""
        return self.pressure(self.r(R))

    def cauchy(self, r):
        """(T_rr, T_tt) at current radius r (eq. Tcortex; T = (1 - p_L) I in the lumen)."""
        r = np.asarray(r, dtype=float)
        inside = r <= self.r_i
        rr = np.where(inside, self.r_i, r)
        p = self.pressure(r)
        if self._closed:
            T_rr = np.where(inside, 1.0, (rr**2 + self.c) / rr**2) - p
            T_tt = np.where(inside, 1.0, rr**2 / (rr**2 + self.c)) - p
            return T_rr, T_tt
        lam2 = self.beta(rr)
        a, _ = self.moduli(rr)
        T_rr = np.where(inside, 1.0, a / lam2) - p
        T_tt = np.where(inside, 1.0, a * lam2) - p
        return T_rr, T_tt

    # ---- fields in Cartesian reference coordinates ------------------------------------
    def displacement(self, X):
        """u(X) = (r(R)/R - 1) X for reference points X of shape (..., 2)."""
        X = np.asarray(X, dtype=float)
        R = np.linalg.norm(X, axis=-1)
        scale = np.where(R > 0, self.r(R) / np.where(R > 0, R, 1.0), 1.0) - 1.0
        return scale[..., None] * X

    # ---- energy ----------------------------------------------------------------------
    def energy_bulk(self, theta_span: float = 2 * math.pi) -> float:
        """int psi dV over the sector of angle theta_span; closed form c/2 log(r_o) per radian
        in the paper's case, else int_{r_i}^{r_o} W(I1(r)) r dr by 80-point Gauss-Legendre
        (the lumen is undeformed, W(2) = 0)."""
        if self._closed:
            return theta_span * 0.5 * self.c * math.log(self.r_o)
        x, w = np.polynomial.legendre.leggauss(80)
        ri, ro = self.r_i, self.r_o
        r = ri + 0.5 * (ro - ri) * (x + 1.0)
        W = np.real(np.asarray(self.tissue.material.W(self.I1(r)), dtype=complex))
        return theta_span * 0.5 * (ro - ri) * float(np.sum(w * W * r))

    def energy_surface(self, theta_span: float = 2 * math.pi) -> float:
        """alpha_gamma times the deformed length of the free boundary."""
        return theta_span * self.params.alpha_gamma * self.r_o

    def energy_springs(self, theta_span: float = 2 * math.pi) -> float:
        """alpha_k/2 int |u|^2 dS on R = 1 (Appendix B)."""
        return theta_span * 0.5 * self.params.alpha_k * (self.r_o - 1.0) ** 2

    def energy(self, theta_span: float = 2 * math.pi) -> float:
        """Total energy E_th of the base state (the FE half domain uses theta_span = pi)."""
        return (self.energy_bulk(theta_span) + self.energy_surface(theta_span)
                + self.energy_springs(theta_span))
