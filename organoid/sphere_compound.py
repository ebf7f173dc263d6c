"""Second, independent route to the sphere's bifurcation criterion: the compound matrix.

The 2-plane of solutions leaving the free surface is carried by its Pluecker matrix
Y = phi1 phi2^T - phi2 phi1^T, Y' = N Y + Y N^T (linear, no poles, no orthonormalisation),
integrated by scipy's adaptive DOP853 in r; the matching determinant det[phi1, phi2, w1, w2]
is its Laplace expansion.  Shared with organoid.sphere_stroh: the block formula
(`sphere_blocks`, checked against the Cartesian equations in
tests/test_sphere_derivation.py), Z_o and the core vectors.  Not shared: the base state
(T_rr integrated as a 17th component from r_o inward instead of the closed form /
Chebyshev quadrature of organoid.sphere_base, the stretch from the reference radius), the
derivatives of W (always the complex-step ones) and the integrator.  Slow: for tests.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from .params import Params
from .sphere_stroh import core_vectors, sphere_blocks, surface_impedance
from .stroh_compound import pluecker_criterion
from .tissue import PAPER_TISSUE, Tissue, check_tissue


def compound_sphere_criterion(l, g, params: Params, tissue: Tissue = PAPER_TISSUE,
                              rtol: float = 1e-12, atol: float = 1e-14) -> float:
    """det[phi1(r_i), phi2(r_i), w1, w2] (normalised); zeros of sphere_stroh.criterion.F."""
    material = check_tissue(tissue).material
    gR, gT = (float(x) for x in tissue.growth.stretches(g))
    aR = params.alpha_R
    G3 = gR * gT * gT
    r_o = (aR ** 3 + G3 * (1.0 - aR ** 3)) ** (1.0 / 3.0)

    def lam(r):
        R = (aR ** 3 + (r ** 3 - aR ** 3) / G3) ** (1.0 / 3.0)
        return r / (gT * R)

    T_o = -2.0 * params.alpha_gamma / r_o
    phi = np.vstack([np.eye(2), surface_impedance(l, params.alpha_gamma, r_o)])

    def generator(r, T):
        lm = lam(r)
        b_t = lm * lm
        b_r = 1.0 / (b_t * b_t)
        I1 = b_r + 2.0 * b_t - 1.0
        a = 2.0 * float(material.W1_numeric(I1))
        d = 4.0 * float(material.W11_numeric(I1))
        p = a * b_r - T
        return sphere_blocks(l, b_r, b_t, p, a, d) / r, -2.0 * a * (b_r - b_t) / r

    return pluecker_criterion(generator, phi, T_o, r_o, aR,
                              lambda p_L: core_vectors(l, p_L), rtol, atol)


def compound_sphere_g_l(l, params: Params, guess, width=0.01,
                        tissue: Tissue = PAPER_TISSUE) -> float:
    """The root of compound_sphere_criterion in [guess - width, guess + width]."""
    return brentq(lambda g: compound_sphere_criterion(l, g, params, tissue),
                  guess - width, guess + width, xtol=1e-13)
