"""Linear stability of the base state: Stroh formulation and impedance method (Section 4).

Dimensionless (mu = R_o = 1), in the variable t = log r: the Stroh system d eta / dt = N eta,
the free-surface impedance Z_o, the conditional impedance Z integrated in its linearised
(projective) form, the pole-free bifurcation function, and the blocks for any tissue W(I1)
and growth law (`tissue=`, an organoid.tissue.Tissue).  The derivation is in docs/theory/model.md ("Linear stability") and
docs/extensions.md; the corrections to the paper's printed equations in docs/errata.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .base import BaseState, RadialBatch, admissible_g_max
from .params import Params, check_growth, check_mode
from . import stroh_hamiltonian as ham
from .threshold_scan import (NoRootError, adaptive_thresholds, interface_transition,
                             search_thresholds)
from .tissue import PAPER_TISSUE, Tissue, check_tissue

# Gauss-Legendre nodes of the 6th-order Magnus integrator.
_GL3 = (0.5 - math.sqrt(15) / 10, 0.5, 0.5 + math.sqrt(15) / 10)


# ----------------------------------------------------------------------------------------
# Stroh matrices
# ----------------------------------------------------------------------------------------
def _blocks(m, beta, p):
    """Stroh matrix N (..., 4, 4) for d eta/d log r, from beta and p broadcast with m."""
    m, beta, p = np.broadcast_arrays(np.asarray(m, float), np.asarray(beta, float),
                                     np.asarray(p, float))
    N = np.zeros(m.shape + (4, 4))
    m2 = m * m
    pb = p * beta
    N[..., 0, 0] = -1.0
    N[..., 0, 1] = -m
    N[..., 1, 0] = m * pb
    N[..., 1, 1] = pb
    N[..., 1, 3] = beta
    n3_12 = m * beta * (2.0 + 1.0 / beta**2 + 2.0 * p / beta - p * p)
    N[..., 2, 0] = 1.0 / beta + (1.0 + m2) * beta + p * (2.0 - m2 * pb)
    N[..., 2, 1] = n3_12
    N[..., 3, 0] = n3_12
    N[..., 3, 1] = m2 / beta + (1.0 + m2) * beta + 2.0 * m2 * p - p * pb
    N[..., 2, 2] = 1.0
    N[..., 2, 3] = -m * pb
    N[..., 3, 2] = m
    N[..., 3, 3] = -pb
    return N


def _blocks_general(m, lam2, p, a, d):
    """Stroh matrix N (..., 4, 4) of a tissue W(I1) with hoop stretch^2 lam2, multiplier p and
    moduli a = 2 W1, d = 4 W11 (docs/extensions.md); = _blocks for a = 1, d = 0."""
    m, lam2, p, a, d = np.broadcast_arrays(*(np.asarray(x, float) for x in (m, lam2, p, a, d)))
    N = np.zeros(m.shape + (4, 4))
    m2 = m * m
    A1 = a * lam2           # coefficient of Gamma_rt in chi_rt
    A2 = a / lam2           # coefficient of Gamma_tr in chi_tr
    D = a * (lam2 + 1.0 / lam2) + 2.0 * p + d * (1.0 / lam2 - lam2) ** 2
    q = p / A2
    s = A1 - p * q
    N[..., 0, 0] = -1.0
    N[..., 0, 1] = -m
    N[..., 1, 0] = m * q
    N[..., 1, 1] = q
    N[..., 1, 3] = 1.0 / A2
    N[..., 2, 0] = m2 * s + D
    N[..., 2, 1] = m * (s + D)
    N[..., 3, 0] = m * (s + D)
    N[..., 3, 1] = m2 * D + s
    N[..., 2, 2] = 1.0
    N[..., 2, 3] = -m * q
    N[..., 3, 2] = m
    N[..., 3, 3] = -q
    return N


def _hamiltonian_blocks(m, beta, p):
    """The balanced Stroh matrix of `_blocks` (stress rows / m, stress columns * m) as its
    ten Hamiltonian components (10, ...) (organoid.stroh_hamiltonian.HAM)."""
    m, beta, p = np.broadcast_arrays(np.asarray(m, float), np.asarray(beta, float),
                                     np.asarray(p, float))
    return ham.stroh_generator(_varying_blocks(m, beta, p), m)


def _hamiltonian_blocks_general(m, lam2, p, a, d):
    """`_hamiltonian_blocks` of `_blocks_general` (a tissue W(I1))."""
    m, lam2, p, a, d = np.broadcast_arrays(*(np.asarray(x, float) for x in (m, lam2, p, a, d)))
    return ham.stroh_generator(_varying_blocks_general(m, lam2, p, a, d), m)


def _varying_blocks(m, beta, p):
    """The varying components (6, ...) (organoid.stroh_hamiltonian.VARYING) of
    `_hamiltonian_blocks`, broadcast."""
    pb = p * beta
    m2 = m * m
    ib = 1.0 / beta
    V = np.empty((6,) + np.broadcast(m, beta, p).shape)
    V[0] = m * pb
    V[1] = pb
    V[2] = beta * m
    V[3] = (ib + (1.0 + m2) * beta + p * (2.0 - m2 * pb)) / m
    V[4] = beta * (2.0 + ib * ib + 2.0 * p * ib - p * p)
    V[5] = (m2 * ib + (1.0 + m2) * beta + 2.0 * m2 * p - p * pb) / m
    return V


def _varying_blocks_general(m, lam2, p, a, d):
    """The varying components of `_hamiltonian_blocks_general`, broadcast."""
    A2 = a / lam2
    D = a * (lam2 + 1.0 / lam2) + 2.0 * p + d * (1.0 / lam2 - lam2) ** 2
    q = p / A2
    s = a * lam2 - p * q
    V = np.empty((6,) + np.broadcast(m, lam2, p, a, d).shape)
    V[0] = m * q
    V[1] = q
    V[2] = m / A2
    V[3] = m * s + D / m
    V[4] = s + D
    V[5] = m * D + s / m
    return V


def stroh_matrix_cortex(m, base: BaseState, r):
    """Cortex Stroh matrix N_C(r) (eq. strohcortex; `_blocks_general` for a tissue other than
    neo-Hookean), for d eta / d log r."""
    r = np.asarray(r, float)
    if base.tissue.material.neo_hookean:
        return _blocks(m, base.beta(r), base.p_C(r))
    a, d = base.moduli(r)
    return _blocks_general(m, base.beta(r), base.p_C(r), a, d)


def stroh_matrix_lumen(m, p_L):
    """Lumen Stroh matrix N_L (eq. strohlumen): beta = 1, p = p_L."""
    return _blocks(m, 1.0, p_L)


def lumen_eigenvectors(m, p_L):
    """Columns w1, w2 (eq. w_i) of the lumen solutions regular at the centre,
    eigenvectors of N_L for the eigenvalues m - 1 and m + 1; shape (..., 4, 2)."""
    m, p = np.broadcast_arrays(np.asarray(m, float), np.asarray(p_L, float))
    W = np.empty(m.shape + (4, 2))
    W[..., 0, 0] = -1.0
    W[..., 1, 0] = 1.0
    W[..., 2, 0] = -(m - 1) * (1 + p)
    W[..., 3, 0] = (m - 1) * (1 + p)
    W[..., 0, 1] = -m
    W[..., 1, 1] = m + 2
    W[..., 2, 1] = -(m + 1) * (m * (1 + p) - 4)
    W[..., 3, 1] = (m + 1) * ((m + 2) + (m - 2) * p)
    return W


def auxiliary_impedance(m, params: Params, r_o):
    """Z_o of eq. zi with the springs of Appendix B; shape (..., 2, 2)."""
    m, r_o = np.broadcast_arrays(np.asarray(m, float), np.asarray(r_o, float))
    Z = np.empty(m.shape + (2, 2))
    a = params.alpha_gamma / r_o
    Z[..., 0, 0] = -a * m * m - params.alpha_k
    Z[..., 0, 1] = -a * m
    Z[..., 1, 0] = -a * m
    Z[..., 1, 1] = -a - params.alpha_k
    return Z


def _block_source(params: Params, g, tissue: Tissue):
    """r_o, p_L (arrays over g) and blocks(m, r, idx) -> the varying Hamiltonian components
    (6, ...) (organoid.stroh_hamiltonian.VARYING) of the balanced generator at radii r of
    batch elements idx, from organoid.base.RadialBatch
    (closed-form multiplier for neo-Hookean tissue, else quadrature)."""
    rb = RadialBatch(params, g, tissue)
    if rb.nh:
        return rb.r_o, rb.p_L, lambda m, r, idx: _varying_blocks(
            m, rb.lam2(r, idx), rb.pressure(r, idx))
    return rb.r_o, rb.p_L, lambda m, r, idx: _varying_blocks_general(
        m, *rb.coefficients(r, idx))


# Taylor coefficients 1/k!, k = 0..15, as the 4 x 4 table [j, i] -> 1/(4 j + i)! of the
# Paterson-Stockmeyer evaluation in _expm_small.
_PS = np.array([[1.0 / math.factorial(4 * j + i) for i in range(4)] for j in range(4)])


def _expm_small(A):
    """exp(A) for a batch of small matrices: scaling to a 1-norm <= 1, the degree-15 Taylor
    polynomial (truncation error 1/16! ~ 5e-14 relative) by Paterson-Stockmeyer (six
    products: A^2, A^3, A^4 and three Horner steps in A^4), and squaring back.  Vectorised
    (scipy.linalg.expm per 4x4 matrix is ~10x slower on batches)."""
    norm = np.abs(A).sum(axis=-2).max(axis=-1)  # 1-norm
    s = np.maximum(0, np.ceil(np.log2(np.maximum(norm, 1e-300)))).astype(int)
    X = np.empty((4,) + A.shape)
    X[0] = np.eye(A.shape[-1])
    np.multiply(A, (0.5 ** s)[..., None, None], out=X[1])
    np.matmul(X[1], X[1], out=X[2])
    np.matmul(X[2], X[1], out=X[3])
    A4 = X[2] @ X[2]
    B = np.tensordot(_PS, X, axes=(1, 0))  # B[j] = sum_i A^i / (4 j + i)!
    E = B[3]
    for j in (2, 1, 0):
        E = A4 @ E
        E += B[j]
    flat_s, flat_E = s.reshape(-1), E.reshape((-1,) + A.shape[-2:])
    for j in range(int(s.max()) if s.size else 0):
        sel = np.nonzero(flat_s > j)[0]
        if sel.size == flat_s.size:
            np.matmul(flat_E, flat_E.copy(), out=flat_E)
        else:
            flat_E[sel] = flat_E[sel] @ flat_E[sel]
    return E


def _magnus6(A1, A2, A3, h):
    """Sixth-order Magnus exponent from the generator at the three Gauss nodes
    (Blanes, Casas & Ros, BIT 40, 2000): exact for constant coefficients, so the step
    is limited by the variation of N across the cortex, not by its size ~ m^2."""
    a1 = h * A2
    a2 = (math.sqrt(15) / 3) * h * (A3 - A1)
    a3 = (10.0 / 3.0) * h * (A3 - 2.0 * A2 + A1)
    C1 = a1 @ a2
    C1 -= a2 @ a1
    X = 2.0 * a3
    X += C1
    C2 = X @ a1
    C2 -= a1 @ X
    C2 *= 1.0 / 60.0
    Y = C1 - 20.0 * a1 - a3
    C2 += a2
    out = Y @ C2
    out -= C2 @ Y
    out *= 1.0 / 240.0
    out += a1
    out += a3 / 12.0
    return out


def mode_steps(m, tissue: Tissue = PAPER_TISSUE):
    """Magnus steps across the cortex for mode m (array-valued): the 6th-order error is
    below 1e-8 in g_m with this count (checked against twice the steps in
    tests/test_stroh.py and, for the other materials, tests/test_stroh_general.py).  A
    tissue other than neo-Hookean gets twice the steps: its moduli a, d vary across the
    cortex (strongly at the interface near a lock-up), and with the neo-Hookean count the
    error of a strain-stiffening tissue reaches ~1e-7 at m = 60."""
    n = 20 + 2 * np.asarray(m, dtype=int)
    return n if check_tissue(tissue).material.neo_hookean else 2 * n


def default_steps(m) -> int:
    """The step count of the largest mode in m (a uniform count for a batch)."""
    return int(np.max(mode_steps(m)))


def _integrate_frame(m, params: Params, g, n_steps, store: bool | str = False,
                     tissue: Tissue = PAPER_TISSUE):
    """Integrate Phi' = N Phi from r_o down to r_i (6th-order Magnus).

    n_steps is an int or an array (steps per element, broadcast with m and g): low modes
    need far fewer steps than high ones, and the cost is the total number of steps.
    Returns Phi(r_i) (..., 4, 2) orthonormal with a positive-R orientation and p_L; with
    store=True (scalar m, g) also the t grid, the balanced orthonormal frames along it, the
    Gram-Schmidt R factors of each step and the balancing scale (for mode shapes); with
    store="blocks" the same at the ends of the block products only.
    The frame is integrated in the balanced variables [U, r Sigma / m], which makes all
    entries of N of size O(m) and keeps the matrix exponential cheap.
    """
    m, g = np.broadcast_arrays(np.asarray(m, float), np.asarray(g, float))
    shape = m.shape
    mf, gf = m.ravel(), g.ravel()
    n_e = np.broadcast_to(np.asarray(n_steps, dtype=int), shape).ravel()
    r_o, p_L, blocks = _block_source(params, gf, tissue)
    t_o = np.log(r_o)
    t_i = math.log(params.alpha_R)
    h = (t_i - t_o) / n_e  # negative: we integrate inward
    scale = np.ones(mf.shape + (4, 1))
    scale[:, 2:, :] = mf[:, None, None]
    Psi = np.zeros(mf.shape + (4, 2))
    Psi[:, 0, 0] = 1.0
    Psi[:, 1, 1] = 1.0
    Psi[:, 2:, :] = auxiliary_impedance(mf, params, r_o) / mf[:, None, None]

    def generator(r, bb):
        return blocks(mf[bb], r, bb)

    Psi, stored = _march_hamiltonian(Psi, t_o, h, n_e, generator, store, m=mf)
    Phi, _ = _qr_pos(Psi * scale)
    Phi = Phi.reshape(shape + (4, 2))
    p_L = p_L.reshape(shape)
    if store:
        return (Phi, p_L, *stored, scale[0])
    return Phi, p_L


# Step exponentials are formed in chunks of this many steps (the temporaries stay in
# cache), and without store the frame is carried through products of _BLOCK consecutive
# steps: over a block the two growing solutions separate by a factor ~ e^(4 max|Omega|)
# ~ e^8, far from aligning, so one Gram-Schmidt per block keeps the frame orthonormal to
# round-off and the sequential loop is _BLOCK times shorter.
_CHUNK = 1024
_BLOCK = 4


def _step_exponentials(t_o, h, n_e, generator, n_max, n_pad):
    """E (n_pad, n, 4, 4): exp of the Magnus exponent of step k of element i, the identity
    for k >= n_e[i]."""
    n = t_o.shape[0]
    kk, bb = np.nonzero(np.arange(n_max)[:, None] < n_e[None, :])
    E = np.empty((n_pad, n, 4, 4))
    E[...] = np.eye(4)
    nodes = np.array(_GL3)[None, :]
    for c0 in range(0, kk.size, _CHUNK):
        k, b = kk[c0:c0 + _CHUNK], bb[c0:c0 + _CHUNK]
        r = np.exp(t_o[b, None] + (k[:, None] + nodes) * h[b, None])
        A = generator(r, b)
        E[k, b] = _expm_small(_magnus6(A[:, 0], A[:, 1], A[:, 2], h[b, None, None]))
    return E


def _march(Psi, t_o, h, n_e, generator, store=False):
    """Carry the frames Psi (n, 4, 2) through n_e[i] sixth-order Magnus steps of size h[i]
    in t = log r from t_o[i]; generator(r, bb) is the generator at radii r (..., 3) (the
    Gauss nodes of the steps) of batch elements bb.  Returns Psi at the end and a tuple,
    with store=True the t grid, the frames along it and the Gram-Schmidt R factor of each
    step (of element 0), else empty."""
    n_max = int(n_e.max())
    # All step exponentials at once (vectorised over steps and batch); only the product
    # with the frame is sequential.  Elements with fewer steps get identities at the end.
    if store:
        E = _step_exponentials(t_o, h, n_e, generator, n_max, n_max)
        frames, rfac = [Psi[0].copy()], []
        for k in range(n_max):
            # Gram-Schmidt every step: in the prestressed body the two growing solutions
            # grow at rates that differ by O(m), so unorthogonalised columns would align.
            Psi, R = _gram_schmidt(E[k] @ Psi, with_r=True)
            frames.append(Psi[0])
            rfac.append(R[0])
        ts = t_o[0] + h[0] * np.arange(n_max + 1)
        return Psi, (ts, np.stack(frames), np.stack(rfac))
    n_blk = -(-n_max // _BLOCK)
    E = _step_exponentials(t_o, h, n_e, generator, n_max, n_blk * _BLOCK)
    E = E.reshape((n_blk, _BLOCK) + E.shape[1:])
    P = E[:, 0]
    for j in range(1, _BLOCK):
        P = E[:, j] @ P
    Psi = Psi.copy()
    for k in range(n_blk):
        Psi = P[k] @ Psi
        _gram_schmidt_inplace(Psi)
    return Psi, ()


# The disk's route (its generator is Hamiltonian, organoid.stroh_hamiltonian): the step
# exponentials of all steps of a batch in element-major order, in chunks of _CHUNK_HAM steps,
# multiplied together in blocks of L consecutive steps of one element (a tree of products)
# with one Gram-Schmidt per block.  L is the largest power of two with
# L * max|eigenvalue of a step's Magnus exponent| <= _GROWTH: the two growing solutions
# separate over a block by at most ~ e^_GROWTH, far from aligning, so the frame stays
# orthonormal to round-off, and the sequential loop runs over a few blocks only.  L is
# chosen per element, and at most half its step count (a last partial block is padded with
# identities, which cost products).
_CHUNK_HAM = 2048
_GROWTH = 8.0


def _hamiltonian_exponentials(t_o, h, n_e, generator, m):
    """(E, mu): the exponentials (sum(n_e), 4, 4) of the Magnus exponents of the steps
    k = 0..n_e[i]-1 of the elements i (mode m[i]), element after element, and their bounds
    on |eigenvalue|^2 (organoid.stroh_hamiltonian.eigen_bound)."""
    total = int(n_e.sum())
    b = np.repeat(np.arange(n_e.size), n_e)
    k = np.arange(total) - np.repeat(np.cumsum(n_e) - n_e, n_e)
    E = np.empty((total, 4, 4))
    mu = np.empty(total)
    nodes = np.array(_GL3)[:, None]
    for c0 in range(0, total, _CHUNK_HAM):
        sl = slice(c0, c0 + _CHUNK_HAM)
        bb = b[sl]
        # nodes first: each component at one node is a contiguous vector
        V = generator(np.exp(t_o[bb] + (k[sl] + nodes) * h[bb]), bb)
        E[sl], mu[sl] = ham.expm(ham.magnus6_stroh(V[:, 0], V[:, 1], V[:, 2], h[bb], m[bb]),
                                 bound=True)
    return E, mu


def _block_length(mu, n_e):
    """L (per element) of the block products (see above) for the steps of elements with
    n_e steps each and |eigenvalue|^2 bounds mu (element-major)."""
    rho = np.sqrt(np.maximum.reduceat(mu, np.cumsum(n_e) - n_e)) if mu.size else np.zeros(0)
    cap = np.maximum(4, n_e // 2)
    L = np.ones(n_e.shape, dtype=int)
    while True:
        grow = (2 * L <= cap) & (2 * L * rho <= _GROWTH)
        if not grow.any():
            return L
        L[grow] *= 2


def _block_products(E, n_e, L):
    """P (n_b, n, 4, 4): the products of the step exponentials E (element-major, as
    `_hamiltonian_exponentials`) over blocks of L[i] consecutive steps of element i, later
    steps on the left; block j of element i (the identity past its last step) at P[j, i]."""
    n = n_e.size
    start = np.cumsum(n_e) - n_e
    nb = -(-n_e // L)                           # blocks of each element
    P = np.empty((int(nb.max()), n, 4, 4))
    P[...] = np.eye(4)
    for Lv in np.unique(L):
        el = np.nonzero(L == Lv)[0]
        ne, nbe = n_e[el], nb[el]
        first = np.cumsum(nbe) - nbe            # first block of each element of the group
        k = np.arange(int(ne.sum())) - np.repeat(np.cumsum(ne) - ne, ne)
        if Lv == 1:
            X = E[np.repeat(start[el], ne) + k]
        else:
            blocks = np.empty((int(nbe.sum()) * Lv, 4, 4))
            blocks[...] = np.eye(4)
            blocks[np.repeat(Lv * first, ne) + k] = E[np.repeat(start[el], ne) + k]
            X = blocks.reshape((-1, Lv, 4, 4))
            while X.shape[1] > 1:
                X = X[:, 1::2] @ X[:, ::2]
            X = X[:, 0]
        P[np.arange(X.shape[0]) - np.repeat(first, nbe), np.repeat(el, nbe)] = X
    return P


def _march_hamiltonian(Psi, t_o, h, n_e, generator, store=False, *, m):
    """`_march` for the Stroh generator of mode m[i] of element i: generator(r, bb) gives
    its varying components (6, 3, ...) (organoid.stroh_hamiltonian.VARYING) at the radii r
    (3, ...) of the Gauss nodes of steps of batch elements bb.  With store=True the batch is one element; store="blocks" keeps
    the frames and R factors at the block ends only (the t grid then holds those)."""
    E, mu = _hamiltonian_exponentials(t_o, h, n_e, generator, m)
    if store:
        if n_e.size != 1:
            raise ValueError("store integrates one element")
        L = _block_length(mu, n_e) if store == "blocks" else np.ones(1, dtype=int)
        steps = _block_products(E, n_e, L)[:, 0] if L[0] > 1 else E
        frames, rfac = [Psi[0].copy()], []
        for S in steps:
            # Gram-Schmidt every step (block): in the prestressed body the two growing
            # solutions grow at rates that differ by O(m), so unorthogonalised columns
            # would align.
            Psi, R = _gram_schmidt(S @ Psi, with_r=True)
            frames.append(Psi[0])
            rfac.append(R[0])
        n = int(n_e[0])
        ts = t_o[0] + h[0] * np.minimum(n, int(L[0]) * np.arange(len(steps) + 1))
        return Psi, (ts, np.stack(frames), np.stack(rfac))
    P = _block_products(E, n_e, _block_length(mu, n_e))
    Psi = Psi.copy()
    for S in P:
        Psi = S @ Psi
        _gram_schmidt_inplace(Psi)
    return Psi, ()


def _march_dense(Psi, t_o, h, n_e, generator, store=False, *, m):
    """`_march_hamiltonian` by the general route of `_march` (4 x 4 Magnus exponent, Taylor
    exponential with scaling and squaring, products of _BLOCK steps): the reference the
    tests hold the Hamiltonian route to."""
    def dense(r, bb):
        V = generator(np.swapaxes(r, 0, 1), bb)
        return np.swapaxes(ham.to_matrix(ham.stroh_generator(V, m[bb])), 0, 1)

    return _march(Psi, t_o, h, n_e, dense, bool(store))


def _gram_schmidt(P, with_r=False):
    """Orthonormalise the two columns of a (..., n, 2) frame; the implied R factor has a
    positive diagonal, so the orientation (sign of any determinant with it) is kept."""
    n1 = np.linalg.norm(P[..., 0], axis=-1, keepdims=True)
    q1 = P[..., 0] / n1
    r12 = np.sum(q1 * P[..., 1], axis=-1, keepdims=True)
    v = P[..., 1] - r12 * q1
    n2 = np.linalg.norm(v, axis=-1, keepdims=True)
    Q = np.stack([q1, v / n2], axis=-1)
    if with_r:
        R = np.zeros(P.shape[:-2] + (2, 2))
        R[..., 0, 0], R[..., 0, 1], R[..., 1, 1] = n1[..., 0], r12[..., 0], n2[..., 0]
        return Q, R
    return Q


def _gram_schmidt_inplace(P):
    """_gram_schmidt without allocations beyond a few temporaries (the hot loop)."""
    c0, c1 = P[..., 0], P[..., 1]
    c0 /= np.sqrt(np.einsum("...i,...i->...", c0, c0))[..., None]
    c1 -= np.einsum("...i,...i->...", c0, c1)[..., None] * c0
    c1 /= np.sqrt(np.einsum("...i,...i->...", c1, c1))[..., None]


def _qr_pos(Phi):
    """QR with a positive-diagonal R, so orthonormalisation never flips a sign."""
    Q, R = np.linalg.qr(Phi)
    d = np.sign(np.diagonal(R, axis1=-2, axis2=-1))
    d = np.where(d == 0, 1.0, d)
    return Q * d[..., None, :], R * d[..., :, None]


def _normalised_lumen(m, p_L):
    W = lumen_eigenvectors(m, p_L)
    return W / np.linalg.norm(W, axis=-2, keepdims=True)


@dataclass(frozen=True)
class Criterion:
    """Bifurcation functions at (m, g): F is pole free, D is eq. stopcondition, and
    detPhiU = det(Phi_U) (orthonormal frame) vanishes at the poles of Z(r_i)."""
    F: np.ndarray
    D: np.ndarray
    detPhiU: np.ndarray
    Z: np.ndarray


def criterion(m, g, params: Params, n_steps: int | None = None,
              tissue: Tissue = PAPER_TISSUE) -> Criterion:
    """Evaluate the bifurcation criterion, vectorised over broadcast m and g."""
    m = np.asarray(m)
    if n_steps is None:
        n_steps = mode_steps(m, tissue)
    Phi, p_L = _integrate_frame(m, params, g, n_steps, tissue=tissue)
    return matching_criterion(Phi, _normalised_lumen(np.broadcast_to(m, p_L.shape), p_L))


def matching_criterion(Phi, W) -> Criterion:
    """The bifurcation functions from the frame Phi (..., 4, 2) of the outer solutions at
    the interface and the regular inner solutions W (..., 4, 2), both [U; stress].
    Elementwise: F by the Laplace expansion of det[Phi, W] in the 2 x 2 minors of its two
    column pairs, Z = Phi_S Phi_U^-1 by the adjugate (inf/NaN where Phi_U is singular, e.g.
    at alpha_R = 0.01; F is unaffected)."""
    p0, p1, w0, w1 = Phi[..., 0], Phi[..., 1], W[..., 0], W[..., 1]

    def minor(a, b, i, j):
        return a[..., i] * b[..., j] - a[..., j] * b[..., i]

    detU = minor(p0, p1, 0, 1)
    F = (detU * minor(w0, w1, 2, 3) - minor(p0, p1, 0, 2) * minor(w0, w1, 1, 3)
         + minor(p0, p1, 0, 3) * minor(w0, w1, 1, 2) + minor(p0, p1, 1, 2) * minor(w0, w1, 0, 3)
         - minor(p0, p1, 1, 3) * minor(w0, w1, 0, 2) + minor(p0, p1, 2, 3) * minor(w0, w1, 0, 1))
    PU, PS = Phi[..., :2, :], Phi[..., 2:, :]
    adj = np.empty_like(PU)
    adj[..., 0, 0], adj[..., 1, 1] = PU[..., 1, 1], PU[..., 0, 0]
    adj[..., 0, 1], adj[..., 1, 0] = -PU[..., 0, 1], -PU[..., 1, 0]
    with np.errstate(all="ignore"):
        Z = (PS @ adj) / detU[..., None, None]
        S = W[..., 2:, :] - Z @ W[..., :2, :]
        D = S[..., 0, 0] * S[..., 1, 1] - S[..., 0, 1] * S[..., 1, 0]
    return Criterion(F=F, D=D, detPhiU=detU, Z=Z)


# ----------------------------------------------------------------------------------------
# Thresholds of the modes
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ModeThresholds:
    """g_m for a set of modes; NaN where no root lies in (1, g_max]."""
    params: Params
    modes: np.ndarray
    g: np.ndarray
    g_max: float
    tissue: Tissue = PAPER_TISSUE
    g_limit: str = ""  # why g_max is below the requested one (e.g. the Gent lock-up)


def mode_thresholds(params: Params, modes, g_max: float = 4.0, dg: float = 0.05,
                    xtol: float = 1e-9, n_steps: int | None = None,
                    tissue: Tissue = PAPER_TISSUE) -> ModeThresholds:
    """First g in (1, g_max] at which the criterion vanishes, for each mode in `modes`.

    The sign changes of the pole-free F are bracketed by a cheap scan in g, confirmed with
    the accurate step count and refined to xtol; poles of Z are rejected
    (organoid.threshold_scan.scan_thresholds).  The search stops below the g at which the
    material stops being defined or strongly elliptic (ModeThresholds.g_max, .g_limit).
    """
    modes = np.array([check_mode(m) for m in np.atleast_1d(modes)], dtype=int)
    result, g_max, g_limit = search_thresholds(params, modes, criterion, mode_steps,
                                               admissible_g_max, g_max, dg, xtol, n_steps,
                                               tissue)
    return ModeThresholds(params=params, modes=modes, g=result, g_max=g_max, tissue=tissue,
                          g_limit=g_limit)


# ----------------------------------------------------------------------------------------
# Critical threshold
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Threshold:
    """Critical growth g_cr = min_m g_m, attained at m_cr (Section 4.4)."""
    params: Params
    g_cr: float
    m_cr: int
    g_m: dict = field(repr=False)
    m_max: int = 0
    g_max: float = 4.0
    no_root: tuple = ()
    tissue: Tissue = PAPER_TISSUE
    g_limit: str = ""  # non-empty if the search stopped below the requested g_max

    @property
    def alpha_R(self):
        return self.params.alpha_R

    @property
    def alpha_gamma(self):
        return self.params.alpha_gamma

    @property
    def alpha_k(self):
        return self.params.alpha_k

    def as_dict(self) -> dict:
        return {**self.params.as_dict(), "g_cr": self.g_cr, "m_cr": self.m_cr,
                "g_m": {str(m): g for m, g in sorted(self.g_m.items())},
                **self.tissue.as_dict()}


def critical_threshold(alpha_R, alpha_gamma=0.0, alpha_k=0.0, m_max: int | None = None,
                       g_max: float = 4.0, tissue: Tissue = PAPER_TISSUE) -> Threshold:
    """g_cr, m_cr and the table g_m for m = 2..m_max.

    With m_max=None the cut-off is chosen adaptively: modes are added in blocks until g_m
    has risen above g_cr and sparse probes of higher modes are above it too
    (organoid.threshold_scan.adaptive_thresholds).
    tissue: organoid.tissue.Tissue (default the paper's neo-Hookean tissue with isotropic
    growth); g stays below the material's limit (Threshold.g_max, .g_limit).
    """
    params = Params(alpha_R, alpha_gamma, alpha_k)
    kw = {"tissue": check_tissue(tissue)}
    if m_max is not None:
        m_max = check_mode(m_max)
        mt = mode_thresholds(params, np.arange(2, m_max + 1), g_max=g_max, **kw)
        return _threshold_from(params, mt.modes, mt.g, m_max, mt.g_max, mt)

    def thresholds(modes, g_max):
        return mode_thresholds(params, modes, g_max=g_max, **kw)

    modes, g, mt = adaptive_thresholds(thresholds, g_max)
    return _threshold_from(params, modes, g, int(modes[-1]), mt.g_max, mt)


def _threshold_from(params, modes, g, m_max, g_max, mt: ModeThresholds) -> Threshold:
    finite = np.isfinite(g)
    if not finite.any():
        case = "" if mt.tissue.is_paper_model else f", {mt.tissue.describe()}"
        why = f"; the search stops there: {mt.g_limit}" if mt.g_limit else "; raise g_max"
        raise NoRootError(
            f"no mode in 2..{m_max} bifurcates below g = {g_max:g} "
            f"(alpha_R={params.alpha_R:g}, alpha_gamma={params.alpha_gamma:g}, "
            f"alpha_k={params.alpha_k:g}{case}){why}")
    k = int(np.nanargmin(g))
    return Threshold(params=params, g_cr=float(g[k]), m_cr=int(modes[k]),
                     g_m={int(m): float(x) for m, x in zip(modes, g) if np.isfinite(x)},
                     m_max=int(m_max), g_max=float(g_max),
                     no_root=tuple(int(m) for m, x in zip(modes, g) if not np.isfinite(x)),
                     tissue=mt.tissue, g_limit=mt.g_limit)


# ----------------------------------------------------------------------------------------
# Incremental displacement of a mode (Table parametricplot) and its localisation
# ----------------------------------------------------------------------------------------
def localisation_of(surface_ratio: float) -> str:
    """'interface' if the radial amplitude at the free surface is less than half of that at
    the interface, else 'surface'.  At the transition the critical mode jumps from m ~ 5 with
    a ratio ~ 0.8 to m ~ 20 with a ratio ~ 0.05, so the threshold 1/2 is not critical.  The
    FE eigenvectors (organoid.numerics.stability) are classified by the same rule."""
    return "interface" if surface_ratio < 0.5 else "surface"


@dataclass(frozen=True)
class ModeShape:
    """Incremental solution u = U(r) cos(m theta), v = V(r) sin(m theta) on the base state at
    growth g (current radius r), normalised so that max |U| = 1 over the organoid."""
    params: Params
    m: int
    g: float
    r: np.ndarray
    U: np.ndarray
    V: np.ndarray
    residual: float  # smallest singular value of the matching matrix (0 at a bifurcation)
    tissue: Tissue = PAPER_TISSUE

    @property
    def base(self) -> BaseState:
        return BaseState(self.params, self.g, self.tissue)

    @property
    def surface_ratio(self) -> float:
        """|U(r_o)| / |U(r_i)|: about 1 for the global wrinkling modes of the thin cortex,
        small for modes that decay away from the lumen-cortex interface."""
        return _surface_ratio(self.r, self.U, self.params.alpha_R)

    @property
    def localisation(self) -> str:
        return localisation_of(self.surface_ratio)

    def at_reference(self, R):
        """(U, V) as functions of the reference radius R (for FE imperfections)."""
        Rr = self.base.R_of_r(self.r)
        return np.interp(R, Rr, self.U), np.interp(R, Rr, self.V)


def incremental_mode(params: Params, m: int, g: float, n_steps: int | None = None,
                     n_lumen: int = 60, tissue: Tissue = PAPER_TISSUE) -> ModeShape:
    """Mode shape at (m, g), normally g = g_m.  The cortex solution is the combination of the
    two outer-boundary solutions that matches the regular lumen solution at r_i (null vector
    of [Phi(r_i), W]); it is recovered along the inward integration by back-substitution
    through the stored Gram-Schmidt factors, which is stable for any m (re-integrating
    outward would amplify round-off like r^(2m))."""
    m = check_mode(m)
    g = check_growth(g)
    if not check_tissue(tissue).material.neo_hookean:
        BaseState(params, g, tissue)  # ParameterError beyond the material's range
    if n_steps is None:
        n_steps = 4 * int(np.max(mode_steps(m, tissue)))
    _, p_L, ts, frames, rfac, scale = _integrate_frame(
        np.array(float(m)), params, np.array(g), n_steps, store=True, tissue=tissue)
    W = _normalised_lumen(np.array(float(m)), p_L)
    # frames are balanced: eta = scale * frame
    r, U, V, residual = mode_profile(m, ts, frames, rfac, lambda x: x * scale, W,
                                     params.alpha_R, n_lumen)
    return ModeShape(params=params, m=m, g=g, r=r, U=U, V=V, residual=residual,
                     tissue=tissue)


def mode_surface_ratio(params: Params, m: int, g: float, n_steps: int | None = None,
                       tissue: Tissue = PAPER_TISSUE) -> float:
    """ModeShape.surface_ratio of incremental_mode(params, m, g, n_steps) from the same
    integration with the frames kept at the ends of its block products only (the
    back-substitution needs no more): the localisation of a mode without its profile."""
    m = check_mode(m)
    g = check_growth(g)
    if not check_tissue(tissue).material.neo_hookean:
        BaseState(params, g, tissue)
    if n_steps is None:
        n_steps = 4 * int(np.max(mode_steps(m, tissue)))
    _, p_L, ts, frames, rfac, scale = _integrate_frame(
        np.array(float(m)), params, np.array(g), n_steps, store="blocks", tissue=tissue)
    W = _normalised_lumen(np.array(float(m)), p_L)
    r, U, _, _ = mode_profile(m, ts, frames, rfac, lambda x: x * scale, W, params.alpha_R, 2)
    return _surface_ratio(r, U, params.alpha_R)


def _surface_ratio(r, U, r_i) -> float:
    U_i = abs(np.interp(r_i, r, U))
    return abs(U[-1]) / U_i if U_i > 0 else np.inf


def mode_profile(k, ts, frames, rfac, to_eta, W, r_i, n_inner):
    """(r, U, V, residual) of mode index k (m of the disk, l of the sphere) from the stored
    inward integration (t grid ts from r_o, orthonormal frames and Gram-Schmidt R factors of
    `_march`, to_eta mapping balanced columns (..., 4, j) to eta) and the regular inner
    solutions W (..., 4, 2) ~ r^(k-1), r^(k+1): the null vector of [Phi(r_i), W] gives the
    two combinations, the outer one carried back along the integration.  U, V over the
    inner region (n_inner points from 0) and the shell, max |U| = 1; residual is the
    smallest relative singular value of the matching matrix (0 at a bifurcation)."""
    M = np.concatenate([to_eta(frames[-1]), W], axis=-1)
    _, s, vt = np.linalg.svd(M)
    a, b = vt[-1, :2], vt[-1, 2:]
    # back-substitute: Psi_{k+1} R_{k+1} = E_k Psi_k, so coefficients c_k = R_{k+1}^-1 c_{k+1}
    n = len(rfac)
    coeff = np.empty((n + 1, 2))
    coeff[n] = a
    for j in range(n - 1, -1, -1):
        coeff[j] = np.linalg.solve(rfac[j], coeff[j + 1])
    eta_c = to_eta(np.einsum("kij,kj->ki", frames, coeff)[..., None])[::-1, :, 0]
    r_c = np.exp(ts)[::-1]
    r_l = np.linspace(0.0, r_i, n_inner + 1)[:-1]
    x = r_l / r_i
    eta_l = -(np.outer(x ** (k - 1), W[:, 0]) * b[0] + np.outer(x ** (k + 1), W[:, 1]) * b[1])
    r = np.concatenate([r_l, r_c])
    U = np.concatenate([eta_l[:, 0], eta_c[:, 0]])
    V = np.concatenate([eta_l[:, 1], eta_c[:, 1]])
    norm = U[int(np.argmax(np.abs(U)))]
    return r, U / norm, V / norm, float(s[-1] / s[0])


def critical_mode(th: Threshold) -> ModeShape:
    """Mode shape of the critical mode of a threshold."""
    return incremental_mode(th.params, th.m_cr, th.g_cr, tissue=th.tissue)


def transition_alpha_gamma(alpha_R: float, alpha_k: float = 0.0, lo: float = 0.0,
                           hi: float = 3.0, tol: float = 1e-4, g_max: float = 4.0,
                           tissue: Tissue = PAPER_TISSUE) -> float:
    """alpha_gamma^tr (Fig. agcr_vs_ar): the smallest alpha_gamma at which the critical mode
    localises at the lumen-cortex interface, by bisection on the localisation of the
    critical mode (surface below, interface above)."""
    Params(alpha_R, lo, alpha_k)
    Params(alpha_R, hi, alpha_k)

    def at_interface(ag):
        th = critical_threshold(alpha_R, ag, alpha_k, g_max=g_max, tissue=tissue)
        return critical_mode(th).localisation == "interface"

    return interface_transition(at_interface, lo, hi, tol, "the critical mode", alpha_R)
