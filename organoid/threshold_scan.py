"""The search in g for the first bifurcation of each mode, for any geometry.

organoid.stroh (modes m of the disk) and organoid.sphere_stroh (degrees l of the sphere)
pass their own criterion; what is shared is the scan that brackets the sign changes of the
pole-free function F, their confirmation with the accurate step count, the safeguarded
secant refinement and the rejection of the poles of Z, the adaptive cut-off of the mode table and
the bisection for the surface-to-interface transition in alpha_gamma.
"""
from __future__ import annotations

import math

import numpy as np

from .params import ParameterError, check_growth
from .tissue import check_tissue


class NoRootError(RuntimeError):
    """A mode has no bifurcation below the requested growth limit."""


def search_thresholds(params, indices, criterion, mode_steps, admissible_g_max, g_max,
                      dg: float, xtol: float, n_steps, tissue):
    """(g, g_max, g_limit): the first bifurcation g of each mode index in `indices` (NaN if
    none in (1, g_max]), the g_max searched to and, if it is below the requested one, why.

    The geometry's functions: criterion(k, g, params, n_steps, tissue=tissue) (the
    bifurcation functions, see scan_thresholds), mode_steps(k, tissue) (the accurate Magnus
    step counts, used where n_steps is None) and admissible_g_max(params, g_max, tissue)
    (where the material stops being defined or elliptic)."""
    g_max = check_growth(g_max)
    if g_max <= 1.0:
        raise ParameterError("g_max must be > 1")
    check_tissue(tissue)
    g_max, g_limit = admissible_g_max(params, g_max, tissue)
    n_acc = np.broadcast_to(n_steps if n_steps is not None else mode_steps(indices, tissue),
                            indices.shape)
    # the scan only brackets sign changes: the neo-Hookean count suffices for every material
    n_coarse = np.maximum(12, (n_acc if tissue.material.neo_hookean else n_acc // 2) // 5)

    def crit(k, g, n):
        return criterion(k, g, params, n, tissue=tissue)

    return scan_thresholds(indices, crit, g_max, dg, n_coarse, n_acc, xtol), g_max, g_limit


def secant_bracketed(fun, a, b, fa, fb, xtol, maxiter=60):
    """Vectorised safeguarded secant (Dekker's method) on brackets [a, b] with fa*fb <= 0;
    fun(x, sel) is the function at x of the elements sel (indices of the still active ones).

    Each element keeps its best iterate b, the previous one c and a contrapoint a with
    f(a) f(b) <= 0; the secant step through b and c is taken where it falls between b and
    the midpoint of [a, b], else the midpoint (and never a step below xtol/2), so the
    bracket always holds the root.  Stops per element when the bracket is narrower than
    xtol or the last secant step was below xtol/4 (superlinear convergence: the iterate is
    then far closer to the root than xtol)."""
    a, b, fa, fb = (np.array(x, float) for x in (a, b, fa, fb))
    swap = np.abs(fa) < np.abs(fb)
    a, b = np.where(swap, b, a), np.where(swap, a, b)
    fa, fb = np.where(swap, fb, fa), np.where(swap, fa, fb)
    c, fc = a.copy(), fa.copy()
    step = np.full(a.shape, np.inf)
    done = fb == 0
    for _ in range(maxiter):
        scale = np.maximum(1.0, np.abs(b))
        done |= (np.abs(b - a) <= xtol * scale) | (np.abs(step) <= 0.25 * xtol * scale)
        sel = np.nonzero(~done)[0]
        if not sel.size:
            break
        aa, bb, cc, fa_, fb_, fc_ = a[sel], b[sel], c[sel], fa[sel], fb[sel], fc[sel]
        mid = 0.5 * (aa + bb)
        with np.errstate(all="ignore"):
            s = bb - fb_ * (bb - cc) / (fb_ - fc_)
        s = np.where(np.isfinite(s) & ((s - bb) * (s - mid) < 0), s, mid)
        tiny = 0.5 * xtol * scale[sel]
        s = np.where(np.abs(s - bb) < tiny, bb + np.copysign(tiny, mid - bb), s)
        fs = np.asarray(fun(s, sel), float)
        step[sel] = s - bb
        # the root stays between the contrapoint and the new iterate
        moved = np.sign(fs) == np.sign(fa_)
        aa, fa_ = np.where(moved, bb, aa), np.where(moved, fb_, fa_)
        cc, fc_ = bb, fb_
        bb, fb_ = s, fs
        sw = np.abs(fa_) < np.abs(fb_)
        aa, bb = np.where(sw, bb, aa), np.where(sw, aa, bb)
        fa_, fb_ = np.where(sw, fb_, fa_), np.where(sw, fa_, fb_)
        cc, fc_ = np.where(sw, aa, cc), np.where(sw, fa_, fc_)
        a[sel], b[sel], c[sel], fa[sel], fb[sel], fc[sel] = aa, bb, cc, fa_, fb_, fc_
        done[sel] |= fs == 0
    return b


def _sign_changes(F):
    s = np.sign(F)
    return np.nonzero(s[:-1] * s[1:] <= 0)[0]


def scan_thresholds(indices, criterion, g_max: float, dg: float, n_coarse, n_acc,
                    xtol: float) -> np.ndarray:
    """First g in (1, g_max] at which criterion vanishes, for each mode index in `indices`
    (NaN where none does).

    criterion(k, g, n_steps) evaluates the bifurcation functions at broadcast mode indices
    k, growth g and Magnus step counts n_steps; it returns an object with the pole-free F
    and detPhiU = det(Phi_U), which vanishes at the poles of Z.  n_coarse, n_acc: step
    counts per mode of the scan and of the confirmation.

    A scan in g with the cheap count locates the sign changes of F; each candidate is
    confirmed with the accurate count on a tight bracket around the interpolated root
    (if the root is outside it, a bracket from the accurate secant through its ends; else
    the scan cell and its neighbours) and refined by safeguarded secant iterations
    (secant_bracketed) to xtol.  Candidates that do not confirm, or where the frame is singular,
    are rejected and the next sign change is tried.
    """
    indices = np.asarray(indices)
    n = len(indices)
    n_grid = max(3, int(math.ceil((g_max - 1.0) / dg)) + 1)
    grid = np.linspace(1.0, g_max, n_grid)
    grid[0] = 1.0 + 1e-9
    # Scan in chunks of g so that modes drop out of the (cheap) scan once bracketed.
    F = np.full((n, n_grid), np.nan)
    cells = [[] for _ in range(n)]
    chunk = 8
    open_ = np.arange(n)
    for j0 in range(0, n_grid, chunk):
        j1 = min(n_grid, j0 + chunk)
        F[np.ix_(open_, np.arange(j0, j1))] = criterion(
            indices[open_, None], grid[None, j0:j1], n_coarse[open_, None]).F
        still = []
        for i in open_:
            cells[i] = list(_sign_changes(F[i, :j1]))
            if not cells[i]:
                still.append(i)
        open_ = np.array(still, dtype=int)
        if j1 == n_grid or open_.size == 0:
            break
    # modes bracketed early may still need later cells if their first candidate is
    # rejected; those are scanned on demand below.
    scanned_to = np.full(n, 0)
    for i in range(n):
        scanned_to[i] = np.max(np.nonzero(np.isfinite(F[i]))[0]) if np.isfinite(F[i]).any() else 0
    result = np.full(indices.shape, np.nan)
    pending = [i for i in range(n) if cells[i]]
    while pending:
        idx = np.array(pending)
        k = np.array([cells[i].pop(0) for i in pending])
        ga, gb = grid[k], grid[k + 1]
        fa, fb = F[idx, k], F[idx, k + 1]
        with np.errstate(all="ignore"):
            x0 = np.where(fb != fa, (ga * fb - gb * fa) / (fb - fa), 0.5 * (ga + gb))
        x0 = np.clip(np.where(np.isfinite(x0), x0, 0.5 * (ga + gb)), ga, gb)
        kk, nn = indices[idx], n_acc[idx]
        # det(Phi_U) at every point each element was evaluated at: the root is such a
        # point, so the pole check below needs no evaluation of its own
        seen = [{} for _ in pending]

        def evaluate(x, sel, kk=kk, nn=nn, seen=seen):
            """F at x (shape (len(sel),) or (len(sel), j)) of the batch elements sel."""
            sel = np.asarray(sel)
            x = np.asarray(x, float)
            extra = (None,) * (x.ndim - 1)
            c = criterion(kk[sel][(...,) + extra], x, nn[sel][(...,) + extra])
            xs, ds = x.reshape(len(sel), -1), np.reshape(c.detPhiU, (len(sel), -1))
            for j, e in enumerate(sel):
                seen[e].update(zip(xs[j].tolist(), ds[j].tolist()))
            return c.F

        def pair(lo, hi, sel):
            Flo, Fhi = np.moveaxis(evaluate(np.stack([lo, hi], axis=-1), sel), -1, 0)
            return Flo, Fhi

        delta = 0.02 * dg
        lo = np.maximum(1.0 + 1e-9, x0 - delta)
        hi = np.minimum(g_max, x0 + delta)
        Flo, Fhi = pair(lo, hi, np.arange(idx.size))
        ok = np.sign(Flo) * np.sign(Fhi) <= 0
        w_lo = np.maximum(1.0 + 1e-9, ga - dg)
        w_hi = np.minimum(g_max, gb + dg)
        miss = np.nonzero(~ok)[0]
        if miss.size:
            # the root of the accurate F lies outside the tight bracket (the scan's count
            # shifts it): extrapolate the accurate secant through lo, hi to x1 and bracket
            # with the nearer end or a point a quarter of the way further on
            l, h, fl, fh = lo[miss], hi[miss], Flo[miss], Fhi[miss]
            with np.errstate(all="ignore"):
                x1 = (l * fh - h * fl) / (fh - fl)
            x1 = np.clip(np.where(np.isfinite(x1), x1, 0.5 * (l + h)), w_lo[miss], w_hi[miss])
            near = np.where(x1 > h, h, l)
            f_near = np.where(x1 > h, fh, fl)
            x2 = np.clip(x1 + 0.25 * (x1 - near), w_lo[miss], w_hi[miss])
            f1, f2 = pair(x1, x2, miss)
            first = np.sign(f1) * np.sign(f_near) <= 0
            second = ~first & (np.sign(f1) * np.sign(f2) <= 0)
            lo[miss] = np.where(first, np.minimum(near, x1), np.minimum(x1, x2))
            hi[miss] = np.where(first, np.maximum(near, x1), np.maximum(x1, x2))
            Flo[miss] = np.where(first, np.where(x1 > near, f_near, f1),
                                 np.where(x2 > x1, f1, f2))
            Fhi[miss] = np.where(first, np.where(x1 > near, f1, f_near),
                                 np.where(x2 > x1, f2, f1))
            ok[miss] = first | second
        miss = np.nonzero(~ok)[0]
        if miss.size:
            # fall back to the scan cell widened by one cell each side
            lo[miss], hi[miss] = w_lo[miss], w_hi[miss]
            Flo[miss], Fhi[miss] = pair(lo[miss], hi[miss], miss)
            ok = np.sign(Flo) * np.sign(Fhi) <= 0

        # refine the confirmed candidates only (the others are rejected below)
        root = np.full(idx.shape, np.nan)
        okx = np.nonzero(ok)[0]
        if okx.size:
            root[okx] = secant_bracketed(lambda x, sel: evaluate(x, okx[sel]), lo[okx],
                                         hi[okx], Flo[okx], Fhi[okx], xtol)
        det = np.array([seen[j].get(x, np.nan) for j, x in enumerate(root.tolist())])
        stale = np.nonzero(ok & np.isnan(det))[0]
        if stale.size:
            det[stale] = criterion(kk[stale], root[stale], nn[stale]).detPhiU
        genuine = ok & (np.abs(np.nan_to_num(det)) > 1e-6)
        for j, i in enumerate(pending):
            if genuine[j] and not np.isfinite(result[i]):
                result[i] = root[j]
        pending = [i for i in pending if not np.isfinite(result[i])]
        for i in pending:
            if not cells[i] and scanned_to[i] < n_grid - 1:
                # first candidate rejected: extend the scan of this mode to the end
                j0 = scanned_to[i]
                F[i, j0:] = criterion(indices[i], grid[j0:], n_coarse[i]).F
                scanned_to[i] = n_grid - 1
                cells[i] = [j0 + c for c in _sign_changes(F[i, j0:])]
        pending = [i for i in pending if cells[i]]
    return result


def adaptive_thresholds(thresholds, g_max: float, block: int = 30):
    """(indices, g, first): the thresholds of the mode indices 2, 3, ... up to a cut-off
    chosen adaptively, and the result of the first block (its g_max, g_limit, tissue hold
    for all).  thresholds(indices, g_max) is the geometry's search (an object with .g and
    .g_max, as organoid.stroh.mode_thresholds).

    Blocks of indices are added until g has risen above g_cr = min g over the last ten and
    sparse probes at 2x, 4x and 8x the cut-off are above g_cr as well (high modes localise
    at the free surface or at the interface and tend to a finite limit, which the probes
    sample)."""
    ks = np.arange(2, block + 2)
    first = thresholds(ks, g_max)
    g_max = first.g_max
    gk, allk = list(first.g), list(ks)
    while True:
        arr = np.array(gk)
        g_cr = np.inf if np.all(np.isnan(arr)) else np.nanmin(arr)
        tail = arr[-10:]
        ft = tail[np.isfinite(tail)]
        if np.all(np.isnan(tail) | (tail > g_cr)) and np.all(np.diff(ft) >= -1e-12):
            top = allk[-1]
            probes = np.array([2 * top, 4 * top, 8 * top])
            probes = probes[probes <= 2000]
            if not probes.size:
                pr = np.array([])
            elif np.isfinite(g_cr):
                # only "is any probe below g_cr?" matters: search each up to g_cr, one by
                # one (a batch would step every probe with the count of the highest)
                pr = np.array([thresholds([q], min(g_max, g_cr * (1 + 1e-9))).g[0]
                               for q in probes])
            else:
                pr = thresholds(probes, g_max).g
            if np.all(np.isnan(pr) | (pr > g_cr)):
                break
        if allk[-1] >= 1000:
            break
        new = np.arange(allk[-1] + 1, allk[-1] + 1 + block)
        gk.extend(thresholds(new, g_max).g)
        allk.extend(new)
    return np.array(allk), np.array(gk), first


def interface_transition(at_interface, lo: float, hi: float, tol: float, who: str,
                         alpha_R: float) -> float:
    """The smallest alpha_gamma in [lo, hi] at which at_interface(alpha_gamma) (the
    critical mode localises at the interface; surface below), by bisection to tol; `who`
    names the critical mode in the NoRootError if it is at the surface up to hi."""
    if at_interface(lo):
        return lo
    if not at_interface(hi):
        raise NoRootError(f"{who} stays at the free surface up to alpha_gamma = {hi:g} "
                          f"(alpha_R = {alpha_R:g})")
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if at_interface(mid):
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)
