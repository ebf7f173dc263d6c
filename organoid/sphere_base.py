"""The radial base state of the spherical organoid (dimensionless, mu = R_o = 1).

A ball: core R < alpha_R (no growth, undeformed), shell alpha_R < R < 1 growing by
G = diag(g_R, g_T, g_T), surface tension alpha_gamma on r = r_o (energy gamma * area).  The
same materials as the disk, read as the plane-strain restriction of a 3D energy: the 3D
tissue has W3(I1) = W(I1 - 1) (W normalised at the 2D identity I1 = 2), so that the disk is
the plane-strain state of the same tissue and the 3D shear modulus is 1.  Derivation in
docs/theory/sphere.md.

    r^3 = G3 R^3 - c,  G3 = g_R g_T^2,  c = (G3 - 1) alpha_R^3,
    lambda^3 = k r^3 / (r^3 + c),  k = g_R / g_T  (hoop elastic stretch; radial lambda^-2),
    T_rr(r) = -2 alpha_gamma / r_o + int_r^r_o 2 a (lambda^-4 - lambda^2) d rho / rho.

Neo-Hookean tissue with isotropic growth: the integral is -1/(2 lambda^4) - 2/lambda
between the limits (closed form); otherwise a Chebyshev series as organoid.base.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .base import STIFFENING_CAP  # noqa: F401  (the sphere's search stops there too)
from .base import admissible_bisection, cheb_antiderivative, cheb_integral_to, growth_stretches
from .params import ParameterError, Params, check_growth
from .tissue import PAPER_TISSUE, Tissue, check_tissue


def check_sphere_params(params: Params) -> Params:
    """The sphere has no Matrigel springs (alpha_k = 0)."""
    if params.alpha_k != 0.0:
        raise ParameterError(f"alpha_k must be 0 for the sphere (no springs), got "
                             f"{params.alpha_k:g}")
    return params


def shell_I1(lam):
    """The 2D-equivalent invariant I1_3D - 1 = lambda^-4 + 2 lambda^2 - 1 at which W and its
    derivatives are evaluated (W3(I1) = W(I1 - 1))."""
    lam2 = lam * lam
    return 1.0 / (lam2 * lam2) + 2.0 * lam2 - 1.0


def I1_reached(params: Params, g, tissue: Tissue = PAPER_TISSUE):
    """Largest I1 - 1 of the shell at growth g; lambda is monotone in r, so it is at r_i
    or r_o."""
    gR, gT = growth_stretches(check_tissue(tissue).growth, g)
    aR3 = params.alpha_R ** 3
    G3 = gR * gT * gT
    c = (G3 - 1.0) * aR3
    k = gR / gT
    lam_i = np.cbrt(k * aR3 / (aR3 + c))
    lam_o = np.cbrt(k * (G3 - c) / G3)
    return np.maximum(shell_I1(lam_i), shell_I1(lam_o))


def admissible_g_max(params: Params, g_max: float, tissue: Tissue = PAPER_TISSUE):
    """(g, reason): the largest g <= g_max at which the tissue is defined, passes the
    material's ellipticity test at I1 - 1 and has 2 W1 < STIFFENING_CAP in the whole shell."""
    material = check_tissue(tissue).material
    lo, lim = admissible_bisection(lambda g: I1_reached(params, g, tissue), g_max, material)
    if lim is None:
        return lo, ""
    return lo * (1 - 1e-9), (f"{material.describe()} reaches its limit at I1 - 1 = {lim:.6g} "
                             f"(g = {lo:.6g}, {tissue.growth.name} growth)")


class SphereBatch:
    """The shell base state for a batch of g (any shape): c, r_o, p_L and, at current radii
    r (`idx` selects the batch element of each r), lambda^2, the multiplier p and the moduli
    a = 2 W1, d = 4 W11 (at I1 - 1)."""

    def __init__(self, params: Params, g, tissue: Tissue = PAPER_TISSUE):
        self.params = check_sphere_params(params)
        self.tissue = check_tissue(tissue)
        self.material = tissue.material
        g = np.asarray(g, dtype=float)
        self.g = g
        aR = params.alpha_R
        self.gR, self.gT = growth_stretches(tissue.growth, g)
        self.G3 = self.gR * self.gT * self.gT
        self.k = self.gR / self.gT
        self.c = (self.G3 - 1.0) * aR ** 3
        self.r_o = np.cbrt(self.G3 - self.c)
        self.T_o = -2.0 * params.alpha_gamma / self.r_o
        self.nh = self.material.neo_hookean
        self.closed = self.nh and tissue.is_paper_model
        if not self.closed:
            self._build_table()
        r_i = np.full(g.shape, aR)
        self.T_i = self.T_rr(r_i)
        self.p_L = 1.0 - self.T_i   # core: T = (2 W1(2) - p_L) I = (1 - p_L) I

    def _sel(self, x, idx):
        return x if idx is None else x[idx]

    def lam(self, r, idx=None):
        """Hoop elastic stretch lambda (the radial one is lambda^-2)."""
        c, k = self._sel(self.c, idx), self._sel(self.k, idx)
        r3 = r * r * r
        return np.cbrt(k * r3 / (r3 + c))

    def moduli(self, r, idx=None, lam=None):
        lam = self.lam(r, idx) if lam is None else lam
        if self.nh:
            return np.ones(lam.shape), np.zeros(lam.shape)
        I1 = shell_I1(lam)
        return 2.0 * self.material.W1(I1), 4.0 * self.material.W11(I1)

    def _build_table(self):
        material, nh = self.material, self.nh

        def integrand(rho, k, c):
            r3 = rho ** 3
            lam = np.cbrt(k * r3 / (r3 + c))
            lam2 = lam * lam
            a = 2.0 * material.W1(shell_I1(lam)) if not nh else 1.0
            return 2.0 * a * (1.0 / (lam2 * lam2) - lam2) / rho

        self._inv, self._P, self._P1, _ = cheb_antiderivative(
            self.g, self.k, self.c, self.r_o, self.params.alpha_R, integrand, chop=False)

    def integral(self, r, idx=None):
        """int_r^r_o 2 a (lambda^-4 - lambda^2) d rho / rho."""
        if self.closed:
            lr, lo = self.lam(r, idx), self.lam(self._sel(self.r_o, idx), idx)

            def F(x):
                return -0.5 / x ** 4 - 2.0 / x
            return F(lo) - F(lr)
        return cheb_integral_to(self._P, self._P1, self._inv, r, self.params.alpha_R,
                                self._sel(self.r_o, idx), idx)

    def T_rr(self, r, idx=None):
        return self._sel(self.T_o, idx) + self.integral(r, idx)

    def coefficients(self, r, idx=None):
        """(b_r, b_t, p, a, d) at radius r of the shell: B_e = diag(b_r, b_t, b_t)."""
        lam = self.lam(r, idx)
        lam2 = lam * lam
        a, d = self.moduli(r, idx, lam=lam)
        b_r = 1.0 / (lam2 * lam2)
        p = a * b_r - self.T_rr(r, idx)
        return b_r, lam2, p, a, d


@dataclass(frozen=True)
class SphereBaseState:
    """The radial base state of the ball at growth g (scalar g)."""
    params: Params
    g: float
    tissue: Tissue = PAPER_TISSUE

    def __post_init__(self):
        object.__setattr__(self, "g", check_growth(self.g))
        check_sphere_params(self.params)
        tissue = check_tissue(self.tissue)
        if not tissue.material.neo_hookean:
            tissue.material.check_range(
                float(I1_reached(self.params, self.g, tissue)),
                where=f" by the sphere's base state at g = {self.g:g}")
        object.__setattr__(self, "_b", SphereBatch(self.params, np.array(self.g), tissue))

    @property
    def closed_form(self) -> bool:
        return self._b.closed

    @property
    def c(self) -> float:
        return float(self._b.c)

    @property
    def r_i(self) -> float:
        return self.params.alpha_R

    @property
    def r_o(self) -> float:
        return float(self._b.r_o)

    def r(self, R):
        """Current radius of the material sphere of reference radius R."""
        R = np.asarray(R, dtype=float)
        shell = R > self.params.alpha_R
        G3 = float(self._b.G3)
        return np.where(shell, np.cbrt(np.maximum(G3 * R ** 3 - self.c, 0.0)), R)

    def lam(self, r):
        """Hoop elastic stretch in the shell at current radius r."""
        return self._b.lam(np.asarray(r, dtype=float))

    def T_rr(self, r):
        """Radial Cauchy stress (core: uniform T_rr(r_i))."""
        r = np.asarray(r, dtype=float)
        rr = np.maximum(r, self.r_i)
        return np.where(r <= self.r_i, float(self._b.T_i), self._b.T_rr(rr))

    def T_tt(self, r):
        """Hoop Cauchy stress: T_rr + a (lambda^2 - lambda^-4) in the shell."""
        r = np.asarray(r, dtype=float)
        rr = np.maximum(r, self.r_i)
        b_r, b_t, p, a, _ = self._b.coefficients(rr)
        return np.where(r <= self.r_i, float(self._b.T_i), a * b_t - p)

    def pressure(self, r):
        """Multiplier p (core: p_L)."""
        r = np.asarray(r, dtype=float)
        rr = np.maximum(r, self.r_i)
        return np.where(r <= self.r_i, self.p_L, self._b.coefficients(rr)[2])

    @property
    def p_L(self) -> float:
        return float(self._b.p_L)

    def pressure_reference(self, R):
        """Multiplier p at reference radius R (what the FE pressure field approximates)."""
        return self.pressure(self.r(R))

    def displacement(self, X):
        """u(X) = (r(R)/R - 1) X for reference points X of shape (..., d): any plane
        through the centre, e.g. the meridional half plane of the axisymmetric FE model."""
        X = np.asarray(X, dtype=float)
        R = np.linalg.norm(X, axis=-1)
        scale = np.where(R > 0, self.r(R) / np.where(R > 0, R, 1.0), 1.0) - 1.0
        return scale[..., None] * X

    def energy(self) -> float:
        """Total energy: 4 pi [int_{r_i}^{r_o} W(I1 - 1) r^2 dr + alpha_gamma r_o^2] (the core
        is undeformed, W(2) = 0; det G dV = dv), 80-point Gauss-Legendre."""
        x, w = np.polynomial.legendre.leggauss(80)
        ri, ro = self.r_i, self.r_o
        r = ri + 0.5 * (ro - ri) * (x + 1.0)
        W = np.real(np.asarray(self.tissue.material.W(shell_I1(self.lam(r))), dtype=complex))
        bulk = 0.5 * (ro - ri) * float(np.sum(w * W * r * r))
        return 4.0 * math.pi * (bulk + self.params.alpha_gamma * ro * ro)
