"""Step exponentials of the Stroh system from its Hamiltonian structure (4 x 4, vectorised).

The Stroh matrix of the disk is Hamiltonian: N = [[A, B], [C, -A^T]] with B, C symmetric
(tests/test_stroh.py), and so are the diagonal rebalancings of organoid.stroh, the Gauss-node
combinations of the Magnus exponent and their commutators.  Such a matrix is held as its ten
independent entries, an array (10, n) in the order of HAM (structure of arrays: the
commutators and powers are elementwise operations on vectors of length n).

Its exponential needs no scaling and squaring: the characteristic polynomial of a
Hamiltonian 4 x 4 matrix X is even, lambda^4 - t lambda^2 + d with t = tr(X^2) / 2 and
d = det X, so M = X^2 satisfies M^2 = t M - d I and every power M^k = alpha_k I + beta_k M
follows from a scalar recurrence.  Then exp(X) = sum_k M^k / (2k)! + X sum_k M^k / (2k+1)!
= c_a I + c_b M + s_a X + s_b X^3, the four coefficients summed (by Horner) over as many
terms as take the next one below round-off for the largest |eigenvalue| of the batch: the
series converges with the eigenvalues of X, not with its norm, which a non-normal X exceeds
by far.
"""
from __future__ import annotations

import math

import numpy as np

# Entries of a Hamiltonian matrix [[A, B], [C, -A^T]] (B, C symmetric) along axis 0.
# (the four constant components of a Stroh generator first, see VARYING)
HAM = ("A00", "A01", "B00", "B01", "A10", "A11", "B11", "C00", "C01", "C11")
A00, A01, B00, B01, A10, A11, B11, C00, C01, C11 = range(10)

_SQ15 = math.sqrt(15.0)
# beyond this |eigenvalue|^2 the exponential is taken of X / 2^s and squared back: the
# series would need many terms, and the cancellations between them grow like e^|lambda|
MU_MAX = 16.0
_TINY = 2.0 ** -56
_MAX_TERMS = 60
# 1/(2k)! and 1/(2k+1)!, the coefficients of cosh(sqrt(mu)) and sinh(sqrt(mu))/sqrt(mu)
_COEF = np.array([[1.0 / math.factorial(2 * k + j) for k in range(_MAX_TERMS + 1)]
                  for j in (0, 1)])


def to_matrix(H):
    """The 4 x 4 matrices (n, 4, 4) of the components H (10, n)."""
    H = np.asarray(H)
    X = np.empty(H.shape[1:] + (4, 4))
    X[..., 0, 0], X[..., 0, 1], X[..., 1, 0], X[..., 1, 1] = H[A00], H[A01], H[A10], H[A11]
    X[..., 0, 2], X[..., 0, 3] = H[B00], H[B01]
    X[..., 1, 2], X[..., 1, 3] = H[B01], H[B11]
    X[..., 2, 0], X[..., 2, 1] = H[C00], H[C01]
    X[..., 3, 0], X[..., 3, 1] = H[C01], H[C11]
    X[..., 2, 2], X[..., 2, 3] = -H[A00], -H[A10]
    X[..., 3, 2], X[..., 3, 3] = -H[A01], -H[A11]
    return X


def from_matrix(X):
    """The components (10, ...) of Hamiltonian matrices X (..., 4, 4) (their A, upper B and
    lower C entries; the rest is implied)."""
    X = np.asarray(X)
    return np.stack([X[..., 0, 0], X[..., 0, 1], X[..., 0, 2], X[..., 0, 3],
                     X[..., 1, 0], X[..., 1, 1], X[..., 1, 3],
                     X[..., 2, 0], X[..., 2, 1], X[..., 3, 1]])


def commutator(X, Y):
    """[X, Y] = XY - YX of Hamiltonian matrices (10, n) each: Hamiltonian, with blocks
    A = AA' - A'A + BC' - B'C, B = S + S^T (S = AB' - A'B), C = T + T^T (T = CA' - C'A)."""
    a00, a01, b00, b01, a10, a11, b11, c00, c01, c11 = X
    e00, e01, f00, f01, e10, e11, f11, g00, g01, g11 = Y
    Z = np.empty((10,) + np.broadcast(X[0], Y[0]).shape)
    k00 = a01 * e10 - e01 * a10
    Z[A00] = k00 + (b00 * g00 + b01 * g01) - (f00 * c00 + f01 * c01)
    Z[A11] = (b01 * g01 + b11 * g11) - (f01 * c01 + f11 * c11) - k00
    Z[A01] = (a01 * (e11 - e00) - e01 * (a11 - a00)
              + (b00 * g01 + b01 * g11) - (f00 * c01 + f01 * c11))
    Z[A10] = (a10 * (e00 - e11) - e10 * (a00 - a11)
              + (b01 * g00 + b11 * g01) - (f01 * c00 + f11 * c01))
    Z[B00] = 2.0 * ((a00 * f00 + a01 * f01) - (e00 * b00 + e01 * b01))
    Z[B11] = 2.0 * ((a10 * f01 + a11 * f11) - (e10 * b01 + e11 * b11))
    Z[B01] = ((a00 * f01 + a01 * f11) - (e00 * b01 + e01 * b11)
              + (a10 * f00 + a11 * f01) - (e10 * b00 + e11 * b01))
    Z[C00] = 2.0 * ((c00 * e00 + c01 * e10) - (g00 * a00 + g01 * a10))
    Z[C11] = 2.0 * ((c01 * e01 + c11 * e11) - (g01 * a01 + g11 * a11))
    Z[C01] = ((c00 * e01 + c01 * e11) - (g00 * a01 + g01 * a11)
              + (c01 * e00 + c11 * e10) - (g01 * a00 + g11 * a10))
    return Z


def magnus6(H1, H2, H3, h):
    """Sixth-order Magnus exponent (Blanes, Casas & Ros, BIT 40, 2000) from the generator at
    the three Gauss nodes of a step of size h (all (10, n), h broadcast with n)."""
    a1 = h * H2
    a2 = (_SQ15 / 3.0 * h) * (H3 - H1)
    a3 = (10.0 / 3.0 * h) * (H3 - 2.0 * H2 + H1)
    C1 = commutator(a1, a2)
    C2 = commutator(2.0 * a3 + C1, a1)
    C2 *= 1.0 / 60.0
    C2 += a2
    out = commutator(C1 - 20.0 * a1 - a3, C2)
    out *= 1.0 / 240.0
    out += a1
    out += a3 / 12.0
    return out


# The Stroh generators have A00 = -1, A01 = -m and B00 = B01 = 0 at every radius: only
# these six components vary (the Magnus combinations of the nodes' generators other than
# the middle one have zeros in the four others).
VARYING = (A10, A11, B11, C00, C01, C11)
_VAR = slice(A10, C11 + 1)


def stroh_generator(V, m):
    """The components (10, ...) of a Stroh generator from its varying ones V (6, ...)."""
    V = np.asarray(V)
    H = np.empty((10,) + V.shape[1:])
    H[A00], H[A01], H[B00], H[B01] = -1.0, -np.asarray(m, float), 0.0, 0.0
    H[_VAR] = V
    return H


def _commutator_first(a1, a2v):
    """[a1, a2] for a1 with B00 = B01 = 0 and a2 zero but for its VARYING components a2v
    (the first commutator of the Magnus exponent of a Stroh generator)."""
    a00, a01, _, _, a10, a11, b11, c00, c01, c11 = a1
    e10, e11, f11, g00, g01, g11 = a2v
    Z = np.empty((10,) + a2v.shape[1:])
    k00 = a01 * e10
    Z[A00] = k00
    Z[A11] = b11 * g11 - f11 * c11 - k00
    Z[A01] = a01 * e11
    Z[A10] = b11 * g01 - f11 * c01 - a10 * e11 - e10 * (a00 - a11)
    Z[B00] = 0.0
    Z[B11] = 2.0 * (a11 * f11 - e11 * b11)
    Z[B01] = a01 * f11
    Z[C00] = 2.0 * (c01 * e10 - g00 * a00 - g01 * a10)
    Z[C11] = 2.0 * (c11 * e11 - g01 * a01 - g11 * a11)
    Z[C01] = (c01 * e11 + c11 * e10) - (g00 * a01 + g01 * a11) - (g01 * a00 + g11 * a10)
    return Z


def magnus6_stroh(V1, V2, V3, h, m):
    """magnus6 of Stroh generators given by their VARYING components V1, V2, V3 (6, n) at
    the three Gauss nodes (A00 = -1, A01 = -m, B00 = B01 = 0): the same exponent with the
    known zeros left out of the arithmetic."""
    var = _VAR
    a1 = stroh_generator(V2, m)
    a1 *= h
    a2 = (_SQ15 / 3.0 * h) * (V3 - V1)
    a3 = (10.0 / 3.0 * h) * (V3 - 2.0 * V2 + V1)
    C1 = _commutator_first(a1, a2)
    X = C1.copy()
    X[var] += 2.0 * a3
    C2 = commutator(X, a1)
    C2 *= 1.0 / 60.0
    C2[var] += a2
    Y = C1
    Y -= 20.0 * a1
    Y[var] -= a3
    out = commutator(Y, C2)
    out *= 1.0 / 240.0
    out += a1
    out[var] += a3 / 12.0
    return out


def eigen_bound(H):
    """(t, d, P, q, r, mu): t, d of the characteristic polynomial, the blocks of M = X^2 =
    [[P, Q], [R, P^T]] (Q = [[0, q], [-q, 0]], R = [[0, r], [-r, 0]]; P as (4, n) in the
    order 00, 01, 10, 11) and the largest |eigenvalue|^2 of X."""
    a00, a01, b00, b01, a10, a11, b11, c00, c01, c11 = H
    tr = a00 + a11
    P = np.stack([a00 * a00 + a01 * a10 + b00 * c00 + b01 * c01,
                  a01 * tr + b00 * c01 + b01 * c11,
                  a10 * tr + b01 * c00 + b11 * c01,
                  a11 * a11 + a01 * a10 + b01 * c01 + b11 * c11])
    q = (a00 * b01 + a01 * b11) - (a10 * b00 + a11 * b01)
    r = (c00 * a01 + c01 * a11) - (c01 * a00 + c11 * a10)
    t = P[0] + P[3]
    d = (P[0] * P[3] - P[1] * P[2]) + q * r
    mu = 0.5 * np.abs(t) + np.sqrt(np.abs(0.25 * t * t - d))
    return t, d, P, q, r, mu


def series_terms(mu_max: float) -> int:
    """Terms of the coefficient series for eigenvalues |lambda|^2 <= mu_max: the first k
    with (k + 1) mu^(k+1) / (2k+2)! below 2^-56 (the tail beyond is smaller still)."""
    k = 1
    while (k + 1) * mu_max ** (k + 1) / math.factorial(2 * k + 2) > _TINY and k < _MAX_TERMS:
        k += 1
    return k


def expm(H, bound: bool = False):
    """exp(X) (n, 4, 4) of Hamiltonian matrices with components H (10, n) (see the module
    docstring); where |eigenvalue|^2 exceeds MU_MAX, of X / 2^s squared s times.  bound:
    return (exp(X), mu) with mu >= |eigenvalue|^2 of each X (eigen_bound)."""
    t, d, P, q, r, mu = eigen_bound(H)
    big = mu > MU_MAX
    if not big.any():
        E = _expm_series(H, t, d, P, q, r, mu)
        return (E, mu) if bound else E
    s = np.where(big, np.ceil(0.5 * np.log2(np.maximum(mu, 1.0) / MU_MAX)), 0).astype(int)
    Hs = H * (0.5 ** s)
    E = _expm_series(Hs, *eigen_bound(Hs))
    for j in range(int(s.max())):
        sel = np.nonzero(s > j)[0]
        E[sel] = E[sel] @ E[sel]
    return (E, mu) if bound else E


def _expm_series(H, t, d, P, q, r, mu):
    K = series_terms(float(mu.max()) if mu.size else 0.0)
    # C(M) = sum_k M^k / (2k)! and S(M) = sum_k M^k / (2k+1)! together as alpha I + beta M
    # (rows C, S), by Horner: M (alpha I + beta M) = -d beta I + (alpha + t beta) M
    al = np.empty((2,) + t.shape)
    al[0], al[1] = _COEF[0, K], _COEF[1, K]
    be = np.zeros_like(al)
    nd = -d
    for k in range(K - 1, -1, -1):
        al, be = nd * be, al + t * be
        al[0] += _COEF[0, k]
        al[1] += _COEF[1, k]
    (ca, sa), (cb, sb) = al, be
    a00, a01, b00, b01, a10, a11, b11, c00, c01, c11 = H
    p00, p01, p10, p11 = P
    # X^3 = X M, Hamiltonian: blocks A P + B R, A Q + B P^T, C P - A^T R
    x00 = a00 * p00 + a01 * p10 - b01 * r
    x01 = a00 * p01 + a01 * p11 + b00 * r
    x10 = a10 * p00 + a11 * p10 - b11 * r
    x11 = a10 * p01 + a11 * p11 + b01 * r
    y00 = b00 * p00 + b01 * p01 - a01 * q
    y01 = b00 * p10 + b01 * p11 + a00 * q
    y11 = b01 * p10 + b11 * p11 + a10 * q
    z00 = c00 * p00 + c01 * p10 + a10 * r
    z01 = c00 * p01 + c01 * p11 - a00 * r
    z11 = c01 * p01 + c11 * p11 - a01 * r
    E = np.empty(t.shape + (4, 4))
    # E = c_a I + c_b M + s_a X + s_b X^3, block by block
    u00, u01 = sa * a00 + sb * x00, sa * a01 + sb * x01
    u10, u11 = sa * a10 + sb * x10, sa * a11 + sb * x11
    w00, w01 = ca + cb * p00, cb * p01
    w10, w11 = cb * p10, ca + cb * p11
    E[..., 0, 0], E[..., 0, 1] = w00 + u00, w01 + u01
    E[..., 1, 0], E[..., 1, 1] = w10 + u10, w11 + u11
    E[..., 2, 2], E[..., 2, 3] = w00 - u00, w10 - u10
    E[..., 3, 2], E[..., 3, 3] = w01 - u01, w11 - u11
    cq, cr = cb * q, cb * r
    v01 = sa * b01 + sb * y01
    E[..., 0, 2], E[..., 0, 3] = sa * b00 + sb * y00, v01 + cq
    E[..., 1, 2], E[..., 1, 3] = v01 - cq, sa * b11 + sb * y11
    v01 = sa * c01 + sb * z01
    E[..., 2, 0], E[..., 2, 1] = sa * c00 + sb * z00, v01 + cr
    E[..., 3, 0], E[..., 3, 1] = v01 - cr, sa * c11 + sb * z11
    return E
