"""Second, independent route to the bifurcation criterion: the compound-matrix method.

The 2-plane of outer-boundary solutions is carried by its Pluecker matrix
Y = phi1 phi2^T - phi2 phi1^T, which obeys the linear ODE Y' = N Y + Y N^T (no poles, no
orthonormalisation); it is integrated with scipy's adaptive DOP853 in r, and the matching
determinant det[phi1, phi2, w1, w2] is its Laplace expansion.

What it shares with organoid.stroh: the Stroh blocks (`_blocks_general`, whose entries are
checked separately: Hamiltonian structure, reduction to eq. strohcortex, moduli against a
finite-difference linearisation of the stress), Z_o and the lumen vectors w_i.  What it does
not share: the base state -- the radial stress T_rr is integrated as a 17th ODE component
from the free surface inward (dT_rr/dr = -2 W1 (lambda^-2 - lambda^2)/r), instead of the
closed forms / Chebyshev quadrature of organoid.base -- the derivatives of W, always
the numerical ones (Material.W1_numeric, W11_numeric; complex step) rather than a material's
exact formulas, and the integrator (adaptive Runge-Kutta in r instead of Magnus in log r).
Slow (~0.1-1 s per evaluation): meant for tests.
"""
from __future__ import annotations

import itertools

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from .params import Params
from .stroh import _blocks_general, auxiliary_impedance, lumen_eigenvectors
from .tissue import PAPER_TISSUE, Tissue, check_tissue


def _laplace_det(Y, W):
    """det[phi1, phi2, w1, w2] from the Pluecker matrix Y of (phi1, phi2)."""
    total = 0.0
    for i, j in itertools.combinations(range(4), 2):
        k, l = [x for x in range(4) if x not in (i, j)]
        perm = [i, j, k, l]
        sign = np.linalg.det(np.eye(4)[perm])
        total += sign * Y[i, j] * (W[k, 0] * W[l, 1] - W[l, 0] * W[k, 1])
    return total


def _kinematics(params: Params, g, growth):
    gR, gT = (float(x) for x in growth.stretches(g))
    aR = params.alpha_R
    r_o = float(np.sqrt(aR * aR + gR * gT * (1.0 - aR * aR)))

    def lam2(r):
        # hoop elastic stretch r / (g_T R), R from r^2 = aR^2 + g_R g_T (R^2 - aR^2)
        R2 = aR * aR + (r * r - aR * aR) / (gR * gT)
        return r * r / (gT * gT * R2)
    return r_o, lam2


def compound_criterion(m, g, params: Params, tissue: Tissue = PAPER_TISSUE,
                       rtol: float = 1e-12, atol: float = 1e-14) -> float:
    """det[phi1(r_i), phi2(r_i), w1, w2] (normalised), a function with the zeros of
    organoid.stroh.criterion(...).F."""
    material = check_tissue(tissue).material
    r_o, lam2 = _kinematics(params, g, tissue.growth)
    r_i = params.alpha_R
    T_o = -params.alpha_gamma / r_o - params.alpha_k * (1.0 - 1.0 / r_o)
    phi = np.vstack([np.eye(2), auxiliary_impedance(m, params, r_o)])

    def generator(r, T):
        l2 = lam2(r)
        I1 = l2 + 1.0 / l2
        a = 2.0 * float(material.W1_numeric(I1))
        d = 4.0 * float(material.W11_numeric(I1))
        p = a / l2 - T
        return _blocks_general(m, l2, p, a, d) / r, -a * (1.0 / l2 - l2) / r

    return pluecker_criterion(generator, phi, T_o, r_o, r_i,
                              lambda p_L: lumen_eigenvectors(m, p_L), rtol, atol)


def pluecker_criterion(generator, phi, T_o, r_o, r_i, inner_vectors, rtol, atol) -> float:
    """det[phi1(r_i), phi2(r_i), w1, w2] (normalised) for any geometry: the Pluecker matrix
    of the columns phi (4, 2) at r_o and T_rr = T_o there integrated to r_i, with
    generator(r, T_rr) -> (N, dT_rr/dr) (N for d eta / dr) and inner_vectors(p_L) -> the
    regular inner solutions (4, 2)."""
    Y0 = np.outer(phi[:, 0], phi[:, 1]) - np.outer(phi[:, 1], phi[:, 0])

    def rhs(r, y):
        Y = y[:16].reshape(4, 4)
        N, dT = generator(r, y[16])
        return np.concatenate([(N @ Y + Y @ N.T).ravel(), [dT]])
    y0 = np.concatenate([Y0.ravel(), [T_o]])
    sol = solve_ivp(rhs, (r_o, r_i), y0, method="DOP853", rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f"compound-matrix integration failed: {sol.message}")
    Y = sol.y[:16, -1].reshape(4, 4)
    p_L = 1.0 - sol.y[16, -1]   # T_rr continuous at r_i, T = (1 - p_L) I inside
    W = inner_vectors(p_L)
    return _laplace_det(Y / np.abs(Y).max(), W / np.abs(W).max())


def compound_g_m(m, params: Params, guess, width=0.01,
                 tissue: Tissue = PAPER_TISSUE) -> float:
    """The root of compound_criterion in [guess - width, guess + width] (brentq, 1e-13)."""
    return brentq(lambda g: compound_criterion(m, g, params, tissue),
                  guess - width, guess + width, xtol=1e-13)
