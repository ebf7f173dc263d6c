"""Phase map of the linear stability problem: g_cr, m_cr and the surface/interface regime on
a grid alpha_R x alpha_gamma (alpha_k fixed), with the regime boundary alpha_gamma^tr(alpha_R).

    from organoid.phasemap import phase_map, plot_phase_map
    pm = phase_map((0.7, 0.97), 50, (0.0, 2.0), 50, out="map/", jobs=2)
    plot_phase_map(pm, "map/phasemap")            # map/phasemap.png, map/phasemap.pdf

Files in the output directory (all written by the package's resumable CSV cache,
organoid.sweep.run_cached: a header comment records the settings, a rerun computes only what
is missing, a file written with other settings or another grid is refused with
MapSettingsError):

* ``phasemap.csv`` -- one row per grid point: alpha_R, alpha_gamma, alpha_k, g_cr, m_cr,
  regime (surface/interface, stroh.localisation_of of the critical mode), surface_ratio,
  method (``screened`` or ``fallback``, see below), refined (modes refined at the point),
  status, message.  The unit of work (and of resumption) is an alpha_R column: a column is
  in the file completely or not at all.
* ``phasemap_transition.csv`` -- one row per alpha_R: alpha_gamma^tr located to ``tr_tol`` (1e-4) by
  bisection inside the first grid cell of the column where the regime switches from surface
  to interface, with g_cr/m_cr at both ends of the final bracket; status ``none`` when the
  column stays at the surface on [C, D], ``below`` when it is already at the interface at C.
* ``phasemap.json`` -- every parameter, the grids, the transition line and counters.

Cached rows are validated before a resume reuses them (check_map_row, check_transition_row,
one point recomputed by critical_threshold); a damaged file is refused.  Under mpirun the
ranks share the columns and rank 0 writes every file; phasemap.json and the figures are
written to a temporary name and renamed.  A grid has at most MAX_GRID_SIDE points along
each axis and MAX_GRID_POINTS in all.

How neighbouring points are exploited (``screened_threshold``).  critical_threshold computes
g_m for every mode 2..m_max by a coarse sign scan on a fixed g grid (step 0.05), then confirms
and refines every bracketed root.  Along a column the critical mode changes little from one
alpha_gamma to the next, so at each point we

1. refine only the hinted modes (the neighbour's m_cr and m_cr +- 1) with
   stroh.mode_thresholds (the very routine critical_threshold uses, so their g_m are its
   values), giving a candidate g_c, m_c; along a column (and along the transition
   bisection) each hinted mode is first bracketed around its g_m extrapolated from the
   previous points and refined by safeguarded secant iterations on the accurate F, with the
   same exclusion test at the lower bracket end (mode_thresholds where that fails);
2. exclude every other mode m of 2..M (M: the 30-mode block end of critical_threshold that
   contains m_c + 10, plus one more block) and the probes 2M, 4M, 8M (<= 2000) with one
   vectorised evaluation of the bifurcation function: the mode is excluded if the pole-free
   F(m, g) has, at g* = g_c (1 - 2e-9) (accurate integration) and at the coarse-scan grid
   points of critical_threshold in [g* - window, g*) (its coarse integration), the sign it has
   at the start of that scan (g = 1 + 1e-9).  Equal signs prove that F has an even number of
   roots below g* -- none, unless the mode became unstable and re-stabilised below g*
   (a pair of roots).  This is not a rigorous exclusion of such pairs; critical_threshold
   would see a pair only if it straddled one of its grid points, so the check is exactly as
   strong as critical_threshold inside the window and weaker below it (the assumption is
   tested against independent critical_threshold calls in tests/test_phasemap.py and over a
   whole 50 x 50 map, see benchmarks/map.py --validate);
3. modes that are not excluded have a root below g*: they are refined by mode_thresholds,
   the minimum is updated and step 2 repeated for the modes not yet excluded (an exclusion at
   a larger g* holds at a smaller one).

Ties go to the smaller m, as in critical_threshold.  Where this cannot decide -- no hint, no
finite candidate, a probe that is not excluded (critical_threshold would extend its cut-off),
the cut-off growing past 1000 -- the point falls back to critical_threshold itself (method
``fallback``).  The first point of every column is a fallback.

The sphere (``geometry="sphere"``, `organoid map --geometry sphere`): the same files, grid,
caching and transition line, with the degree ``l_cr`` for ``m_cr`` (``l_cr_lo``, ``l_cr_hi``
in the transition file), every point by organoid.sphere_stroh.sphere_threshold (method
``full``: no screened route), the regime from its critical mode (sphere_mode) and alpha_k = 0.
The settings record the geometry (a file without it is the disk's).
"""
from __future__ import annotations

import functools
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import __version__
from .base import admissible_g_max
from .params import PRESETS, ParameterError, Params
from .paths import atomic_write, check_output_dir, write_text_atomic
from .sphere_base import check_sphere_params
from .sphere_stroh import sphere_mode, sphere_threshold
from .stroh import (NoRootError, criterion, critical_threshold, localisation_of,
                    mode_steps, mode_surface_ratio, mode_thresholds)
from .sweep import (CacheMismatchError, check_threshold_row, model_settings, mpi_comm,
                    run_cached, same_threshold)
from .threshold_scan import secant_bracketed
from .tissue import PAPER_TISSUE, Tissue, check_tissue

MAP_COLUMNS = ("alpha_R", "alpha_gamma", "alpha_k", "g_cr", "m_cr", "regime", "surface_ratio",
               "method", "refined", "status", "message")
TR_COLUMNS = ("alpha_R", "alpha_k", "alpha_gamma_tr", "alpha_gamma_lo", "alpha_gamma_hi",
              "g_cr_lo", "m_cr_lo", "g_cr_hi", "m_cr_hi", "evaluations", "status", "message")
MAP_CSV, TR_CSV, MAP_JSON = "phasemap.csv", "phasemap_transition.csv", "phasemap.json"
GEOMETRIES = ("disk", "sphere")
# the sphere's critical wavenumber is the degree l (organoid.sphere_stroh)
SPHERE_MAP_COLUMNS = tuple("l_cr" if c == "m_cr" else c for c in MAP_COLUMNS)
SPHERE_TR_COLUMNS = tuple(c.replace("m_cr", "l_cr") for c in TR_COLUMNS)
TR_TOL = 1e-4
BLOCK = 30           # critical_threshold adds modes in blocks of 30 after 2..31
DG = 0.05            # critical_threshold's coarse scan step (mode_thresholds default dg)
REL_BELOW = 2e-9     # g* = g_c (1 - REL_BELOW): modes closer than this are ties anyway
WINDOW = 0.1         # coarse-grid points in [g* - WINDOW, g*) are checked as well
# a map is a figure: beyond this many points it is a data set (and hours of work)
MAX_GRID_SIDE = 1000
MAX_GRID_POINTS = 100_000


class MapSettingsError(CacheMismatchError):
    """An output directory holds a phase map computed with other settings or another grid."""


# ----------------------------------------------------------------------------------------
# One point: critical threshold from neighbouring information
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PointThreshold:
    """g_cr and m_cr at one point, how they were obtained, and how many modes were refined."""
    params: Params
    g_cr: float
    m_cr: int
    method: str          # "screened" or "fallback"
    refined: int = 0     # modes refined with mode_thresholds (fallback: the whole table)
    m_screen: int = 0    # largest mode screened (fallback: critical_threshold's m_max)
    g_m: dict = field(default_factory=dict, repr=False)  # g of the modes refined


def _scan_grid(g_max: float, dg: float = DG) -> np.ndarray:
    """The coarse g grid of stroh.mode_thresholds (same construction)."""
    n_grid = max(3, int(math.ceil((g_max - 1.0) / dg)) + 1)
    grid = np.linspace(1.0, g_max, n_grid)
    grid[0] = 1.0 + 1e-9
    return grid


def _coarse_steps(modes):
    """The coarse step counts of mode_thresholds' scan."""
    return np.maximum(12, mode_steps(modes) // 5)


def _block_end(m: int) -> int:
    """Smallest cut-off 31, 61, 91, ... of critical_threshold with m <= cut-off."""
    return 1 + BLOCK * max(1, math.ceil((m - 1) / BLOCK))


def _signs(m, g, steps, params, tissue: Tissue = PAPER_TISSUE) -> np.ndarray:
    """sign F(m_k, g_k) with n_steps_k for flat arrays, in one batch (organoid.stroh
    integrates each element with its own step count)."""
    m, g, steps = (np.asarray(x).ravel() for x in (m, g, steps))
    if m.size == 0:
        return np.empty(0)
    return np.sign(criterion(m, g, params, n_steps=steps, tissue=tissue).F)


def _refine(params, modes, g_max, tissue: Tissue = PAPER_TISSUE):
    """g_m of critical_threshold for these modes (NaN: no root below g_max)."""
    modes = sorted(set(int(m) for m in modes))
    if not modes:
        return {}
    mt = mode_thresholds(params, modes, g_max=g_max, tissue=tissue)
    return {int(m): float(x) for m, x in zip(mt.modes, mt.g)}


def _bracket_refine(params, modes, g0, s0, grid, window, g_max, xtol=1e-10,
                    tissue: Tissue = PAPER_TISSUE):
    """First roots of the hinted modes near the predicted g0, by a bracket search and
    safeguarded secant iterations (threshold_scan.secant_bracketed) on the accurate F;
    {m: g} for the modes where this succeeded with the same guarantees as the screen (the
    lower bracket end passes the exclusion test, the frame is regular at the root), the
    others are left to mode_thresholds."""
    modes = np.asarray(sorted(modes), int)
    st = mode_steps(modes, tissue)
    kw = {"tissue": tissue}
    ref = np.array([s0[m] for m in modes])
    d = 0.004 * np.ones(modes.size)
    lo, hi = np.maximum(grid[0], g0 - d), np.minimum(g_max, g0 + d)
    # F at the bracket ends (their signs decide; the values start the secant iterations)
    Flo, Fhi = criterion(np.tile(modes, 2), np.concatenate([lo, hi]), params,
                         n_steps=np.tile(st, 2), **kw).F.reshape(2, -1)
    for _ in range(4):  # widen towards the side the root is on
        below = np.sign(Flo) != ref
        above = np.sign(Fhi) == ref
        if not (below | above).any():
            break
        w = 4 * (hi - lo)
        nlo = np.where(below, np.maximum(grid[0], lo - w), lo)
        nhi = np.where(above & ~below, np.minimum(g_max, hi + w), hi)
        hi = np.where(below, lo, nhi)
        Fhi = np.where(below, Flo, Fhi)
        lo = nlo
        ib, ia = np.nonzero(below)[0], np.nonzero(above & ~below)[0]
        if ib.size or ia.size:
            both = np.concatenate([ib, ia])
            f = criterion(modes[both], np.concatenate([lo[ib], hi[ia]]), params,
                          n_steps=st[both], **kw).F
            Flo[ib], Fhi[ia] = f[:ib.size], f[ib.size:]
    good = (np.sign(Flo) == ref) & (np.sign(Fhi) != ref) & (ref != 0)
    # exclusion test at the lower end (coarse grid points in the window below it), one
    # evaluation for all modes
    wk = [(k, grid[(grid >= lo[k] - window) & (grid < lo[k])]) for k in np.nonzero(good)[0]]
    wk = [(k, w) for k, w in wk if w.size]
    if wk:
        km = np.concatenate([np.full(w.size, k) for k, w in wk])
        cs = np.sign(criterion(modes[km], np.concatenate([w for _, w in wk]), params,
                               n_steps=_coarse_steps(modes[km]), **kw).F)
        for k, _ in wk:
            good[k] = bool(np.all(cs[km == k] == ref[k]))
    out = {}
    idx = np.nonzero(good)[0]
    if idx.size == 0:
        return out
    mm, ss = modes[idx], st[idx]
    seen = [{} for _ in mm]  # det(Phi_U) at every point evaluated, per mode

    def evaluate(x, sel):
        """F at x (shape (len(sel),) or (len(sel), j)) of the modes sel."""
        x = np.asarray(x, float)
        extra = (None,) * (x.ndim - 1)
        c = criterion(mm[sel][(...,) + extra], x, params, n_steps=ss[sel][(...,) + extra],
                      **kw)
        xs, ds = x.reshape(len(sel), -1), np.reshape(c.detPhiU, (len(sel), -1))
        for j, e in enumerate(sel):
            seen[e].update(zip(xs[j].tolist(), ds[j].tolist()))
        return c.F

    x = secant_bracketed(evaluate, lo[idx], hi[idx], Flo[idx], Fhi[idx], xtol)
    det = np.array([seen[j].get(float(v), np.nan) for j, v in enumerate(x)])
    stale = np.nonzero(np.isnan(det))[0]
    if stale.size:
        det[stale] = criterion(mm[stale], x[stale], params, n_steps=ss[stale], **kw).detPhiU
    for m, xr, dU in zip(mm, x, det):
        if abs(dU) > 1e-6:
            out[int(m)] = float(xr)
    return out


def screened_threshold(params: Params, hints, g_max: float = 4.0,
                       window: float = WINDOW, g_guess: float | None = None,
                       tissue: Tissue = PAPER_TISSUE,
                       mode_guess: dict | None = None) -> PointThreshold | None:
    """g_cr, m_cr at params from hinted modes (e.g. the neighbours' m_cr), or None where the
    cheap route cannot decide (see the module docstring for the exclusion rule).
    tissue: organoid.tissue.Tissue (default the paper's); g stays below the material's
    limit, as in stroh.mode_thresholds (the same scan grid)."""
    hints = sorted({int(m) for m in hints if int(m) >= 2})
    if not hints:
        return None
    kw = {"tissue": check_tissue(tissue)}
    g_max, _ = admissible_g_max(params, float(g_max), tissue)
    if not g_max > 1.0:
        return None
    grid = _scan_grid(g_max)
    first = sorted({h + d for h in hints for d in (-1, 0, 1) if h + d >= 2})
    s0: dict[int, float] = {}
    gm = {}
    if g_guess is not None and np.isfinite(g_guess) and 1.0 < g_guess < g_max:
        s = _signs(np.array(first), np.full(len(first), grid[0]), _coarse_steps(np.array(first)),
                   params, **kw)
        s0.update(zip(first, s))
        guess = mode_guess or {}
        g0 = np.array([guess.get(m, g_guess) for m in first], float)
        g0 = np.where(np.isfinite(g0) & (g0 > 1.0) & (g0 < g_max), g0, float(g_guess))
        gm = _bracket_refine(params, first, g0, s0, grid, window, g_max, **kw)
    gm.update(_refine(params, [m for m in first if m not in gm], g_max, **kw))

    def best():
        fin = [(g, m) for m, g in gm.items() if np.isfinite(g)]
        return min(fin) if fin else (None, None)

    g_c, m_c = best()
    if g_c is None:
        return None
    excluded: set[int] = set()
    M = 0
    while True:
        # one block beyond the one containing m_c + 10: critical_threshold extends its
        # cut-off while the g_m tail decreases (a surface minimum with the interface band
        # of high modes coming down beyond the first block); for m_c beyond the first block
        # m_c is in that band, past which g_m rises
        M_new = _block_end(m_c + 10) + (BLOCK if m_c + 10 <= 1 + BLOCK else 0)
        if M_new > 1000:
            return None
        M = max(M, M_new)
        probes = [q for q in (2 * M, 4 * M, 8 * M) if q <= 2000]
        todo = [m for m in list(range(2, M + 1)) + probes
                if m not in gm and m not in excluded]
        if not todo:
            break
        new = [m for m in todo if m not in s0]
        g_star = g_c * (1.0 - REL_BELOW)
        wpts = grid[(grid >= g_star - window) & (grid < g_star)]
        # one batched evaluation: the sign at the start of the scan (coarse, new modes), at
        # g* (accurate) and at the window points of the coarse grid (coarse)
        t = np.array(todo)
        em = [np.array(new, int), t] + [t] * wpts.size
        eg = [np.full(len(new), grid[0]), np.full(t.size, g_star)] + \
            [np.full(t.size, w) for w in wpts]
        es = [_coarse_steps(np.array(new, int)), mode_steps(t, tissue)] + \
            [_coarse_steps(t)] * wpts.size
        sg = _signs(np.concatenate(em), np.concatenate(eg), np.concatenate(es), params, **kw)
        s0.update(zip(new, sg[:len(new)]))
        ref = np.array([s0[m] for m in todo])
        acc = sg[len(new):len(new) + t.size]
        ok = (ref != 0) & np.isfinite(ref) & (acc == ref)
        if wpts.size:
            cs = sg[len(new) + t.size:].reshape(wpts.size, t.size)
            ok &= np.all(cs == ref[None, :], axis=0)
        excluded.update(m for m, k in zip(todo, ok) if k)
        failed = [m for m, k in zip(todo, ok) if not k]
        if not failed:
            break
        if any(m in probes for m in failed):
            return None  # critical_threshold would extend its cut-off here
        # these modes have a root (or a rejected sign change) below g*: refine them; the
        # exclusions made at this g* hold at any smaller one, so only modes added by a
        # larger cut-off remain to be screened in the next round
        gm.update(_refine(params, failed, g_max, **kw))
        g_c, m_c = best()
    return PointThreshold(params=params, g_cr=float(g_c), m_cr=int(m_c), method="screened",
                          refined=len(gm), m_screen=M,
                          g_m={m: g for m, g in gm.items() if np.isfinite(g)})


def threshold_at(params: Params, hints=(), g_max: float = 4.0,
                 g_guess: float | None = None,
                 tissue: Tissue = PAPER_TISSUE, mode_guess: dict | None = None) -> PointThreshold:
    """screened_threshold where it decides, else critical_threshold (NoRootError if no mode
    bifurcates below g_max).  g_guess: a prediction of g_cr (e.g. extrapolated from the
    neighbours) that lets the hinted modes be refined from a tight bracket.
    tissue: organoid.tissue.Tissue (default the paper's)."""
    if hints:
        res = screened_threshold(params, hints, g_max=g_max, g_guess=g_guess, tissue=tissue,
                                 mode_guess=mode_guess)
        if res is not None:
            return res
    th = critical_threshold(params.alpha_R, params.alpha_gamma, params.alpha_k, g_max=g_max,
                            tissue=tissue)
    return PointThreshold(params=params, g_cr=th.g_cr, m_cr=th.m_cr, method="fallback",
                          refined=len(th.g_m) + len(th.no_root), m_screen=th.m_max,
                          g_m=dict(th.g_m))


def regime_of(params: Params, m: int, g: float,
              tissue: Tissue = PAPER_TISSUE) -> tuple[str, float]:
    """(surface|interface, surface ratio) of mode m at g (the ratio of
    stroh.incremental_mode, as stroh.critical_mode and the sweeps classify the critical
    mode, by stroh.mode_surface_ratio)."""
    ratio = mode_surface_ratio(params, m, g, tissue=tissue)
    return localisation_of(ratio), float(ratio)


# ----------------------------------------------------------------------------------------
# A column (the unit of work)
# ----------------------------------------------------------------------------------------
def column_rows(alpha_R: float, alpha_gammas, alpha_k: float = 0.0,
                g_max: float = 4.0, tissue: Tissue = PAPER_TISSUE) -> list[dict]:
    """Rows of one alpha_R column, marching up in alpha_gamma; each point is hinted by the
    critical modes of the two previous points, with g_cr and the g_m of the modes refined
    there extrapolated as the predictions."""
    kw = {"tissue": tissue}
    rows, prev, prev_g, prev_gm = [], [], [], []
    for ag in alpha_gammas:
        p = Params(alpha_R, float(ag), alpha_k)
        row = {"alpha_R": p.alpha_R, "alpha_gamma": p.alpha_gamma, "alpha_k": p.alpha_k}
        guess = _extrapolate(prev_g, float(ag))
        try:
            th = threshold_at(p, prev[-2:], g_max=g_max, g_guess=guess,
                              mode_guess=_extrapolate_modes(prev_gm, float(ag)), **kw)
        except NoRootError as e:
            rows.append({**row, "g_cr": "", "m_cr": "", "regime": "", "surface_ratio": "",
                         "method": "fallback", "refined": "", "status": "no_root",
                         "message": str(e)})
            continue
        regime, ratio = regime_of(p, th.m_cr, th.g_cr, **kw)
        rows.append({**row, "g_cr": th.g_cr, "m_cr": th.m_cr, "regime": regime,
                     "surface_ratio": ratio, "method": th.method, "refined": th.refined,
                     "status": "ok", "message": ""})
        prev.append(th.m_cr)
        prev_g.append((float(ag), th.g_cr, th.m_cr))
        prev_gm.append((float(ag), th.g_m))
    return rows


def _extrapolate_modes(prev, x) -> dict:
    """{m: g_m} predicted at x: linear extrapolation from the last two points where both
    refined m, else the last point's value."""
    if not prev:
        return {}
    x1, last = prev[-1]
    out = dict(last)
    if len(prev) >= 2 and prev[-2][0] != x1:
        x0, before = prev[-2]
        for m, g1 in last.items():
            if m in before:
                out[m] = g1 + (g1 - before[m]) * (x - x1) / (x1 - x0)
    return out


def _extrapolate(prev, x):
    """Linear extrapolation of g_cr from the last two points (same m), else the last one."""
    if not prev:
        return None
    if len(prev) >= 2 and prev[-1][2] == prev[-2][2] and prev[-1][0] != prev[-2][0]:
        (x0, g0, _), (x1, g1, _) = prev[-2], prev[-1]
        return g1 + (g1 - g0) * (x - x1) / (x1 - x0)
    return prev[-1][1]


def _column_task(point, alpha_gammas, g_max, tissue: Tissue = PAPER_TISSUE):
    aR, ak = point
    return column_rows(aR, alpha_gammas, ak, g_max, tissue=tissue)


# ----------------------------------------------------------------------------------------
# Transition alpha_gamma^tr by bisection inside the grid cell where the regime switches
# ----------------------------------------------------------------------------------------
def _bisected_row(alpha_R, alpha_k, lo, hi, n) -> dict:
    """The first fields of a transition row bisected down to [lo, hi] in n evaluations."""
    return {"alpha_R": alpha_R, "alpha_k": alpha_k, "alpha_gamma_tr": 0.5 * (lo + hi),
            "alpha_gamma_lo": lo, "alpha_gamma_hi": hi, "evaluations": n, "status": "ok",
            "message": ""}


def _unbracketed_row(aR, ak, bracket, columns) -> dict:
    """The transition row (of the table `columns`) of a column whose bracket failed: its
    status and message, every value empty."""
    return {"alpha_R": aR, "alpha_k": ak, **{c: "" for c in columns[2:-2]},
            "status": bracket["status"], "message": bracket["message"]}


def transition_row(alpha_R: float, alpha_k: float, lo: float, hi: float, hints,
                   tol: float = TR_TOL, g_max: float = 4.0,
                   tissue: Tissue = PAPER_TISSUE, g_ends=(None, None)) -> dict:
    """Bisect [lo, hi] (surface at lo, interface at hi) on the regime of the critical mode
    until hi - lo <= tol; thresholds are screened from the modes at the bracket ends.
    g_ends: g_cr at lo and hi if known; g_cr interpolated between the ends is the
    screen's prediction (threshold_at's g_guess)."""
    kw = {"tissue": tissue}
    ends = {}
    m_lo, m_hi = hints
    g_lo, g_hi = g_ends
    n = 0
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        p = Params(alpha_R, mid, alpha_k)
        guess = None if g_lo is None or g_hi is None else 0.5 * (g_lo + g_hi)
        th = threshold_at(p, (m_lo, m_hi), g_max=g_max, g_guess=guess, **kw)
        n += 1
        regime, _ = regime_of(p, th.m_cr, th.g_cr, **kw)
        if regime == "interface":
            hi, m_hi, g_hi, ends["hi"] = mid, th.m_cr, th.g_cr, th
        else:
            lo, m_lo, g_lo, ends["lo"] = mid, th.m_cr, th.g_cr, th
    out = _bisected_row(alpha_R, alpha_k, lo, hi, n)
    for side, ag, guess in (("lo", lo, g_lo), ("hi", hi, g_hi)):
        th = ends.get(side) or threshold_at(Params(alpha_R, ag, alpha_k), (m_lo, m_hi),
                                            g_max=g_max, g_guess=guess, **kw)
        out[f"g_cr_{side}"], out[f"m_cr_{side}"] = th.g_cr, th.m_cr
    return out


def _transition_task(point, brackets, tol, g_max, tissue: Tissue = PAPER_TISSUE):
    aR, ak = point
    b = brackets[_key(aR)]
    if b["status"] != "ok":
        return _unbracketed_row(aR, ak, b, TR_COLUMNS)
    return transition_row(aR, ak, b["lo"], b["hi"], (b["m_lo"], b["m_hi"]), tol, g_max,
                          tissue=tissue, g_ends=(b.get("g_lo"), b.get("g_hi")))


# ----------------------------------------------------------------------------------------
# The sphere (organoid.sphere_stroh): every point by sphere_threshold
# ----------------------------------------------------------------------------------------
def sphere_point(params: Params, g_max: float = 4.0,
                 tissue: Tissue = PAPER_TISSUE) -> PointThreshold:
    """g_cr, l_cr of the sphere at params by sphere_threshold (adaptive cut-off in l; the
    map's m_cr field holds l_cr).  Method "full": the sphere has no screened route."""
    th = sphere_threshold(params.alpha_R, params.alpha_gamma, g_max=g_max, tissue=tissue)
    return PointThreshold(params=params, g_cr=th.g_cr, m_cr=th.l_cr, method="full",
                          refined=len(th.g_l) + len(th.no_root), m_screen=th.l_max)


def sphere_regime_of(params: Params, l: int, g: float,
                     tissue: Tissue = PAPER_TISSUE) -> tuple[str, float]:
    """(surface|interface, surface ratio) of degree l at g (sphere_stroh.sphere_mode)."""
    ratio = sphere_mode(params, l, g, tissue=tissue).surface_ratio
    return localisation_of(ratio), float(ratio)


def sphere_column_rows(alpha_R: float, alpha_gammas, g_max: float = 4.0,
                       tissue: Tissue = PAPER_TISSUE) -> list[dict]:
    """Rows of one alpha_R column of the sphere's map (alpha_k = 0)."""
    rows = []
    for ag in alpha_gammas:
        p = check_sphere_params(Params(alpha_R, float(ag), 0.0))
        row = {"alpha_R": p.alpha_R, "alpha_gamma": p.alpha_gamma, "alpha_k": 0.0}
        try:
            th = sphere_point(p, g_max, tissue)
        except NoRootError as e:
            rows.append({**row, "g_cr": "", "l_cr": "", "regime": "", "surface_ratio": "",
                         "method": "full", "refined": "", "status": "no_root",
                         "message": str(e)})
            continue
        regime, ratio = sphere_regime_of(p, th.m_cr, th.g_cr, tissue)
        rows.append({**row, "g_cr": th.g_cr, "l_cr": th.m_cr, "regime": regime,
                     "surface_ratio": ratio, "method": "full", "refined": th.refined,
                     "status": "ok", "message": ""})
    return rows


def _sphere_column_task(point, alpha_gammas, g_max, tissue: Tissue = PAPER_TISSUE):
    return sphere_column_rows(point[0], alpha_gammas, g_max, tissue=tissue)


def sphere_transition_row(alpha_R: float, lo: float, hi: float, tol: float = TR_TOL,
                          g_max: float = 4.0, tissue: Tissue = PAPER_TISSUE) -> dict:
    """transition_row for the sphere: bisect [lo, hi] (surface at lo, interface at hi) on
    the regime of the sphere's critical mode until hi - lo <= tol."""
    ends, n = {}, 0
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        p = Params(alpha_R, mid)
        th = sphere_point(p, g_max, tissue)
        n += 1
        if sphere_regime_of(p, th.m_cr, th.g_cr, tissue)[0] == "interface":
            hi, ends["hi"] = mid, th
        else:
            lo, ends["lo"] = mid, th
    out = _bisected_row(alpha_R, 0.0, lo, hi, n)
    for side, ag in (("lo", lo), ("hi", hi)):
        th = ends.get(side) or sphere_point(Params(alpha_R, ag), g_max, tissue)
        out[f"g_cr_{side}"], out[f"l_cr_{side}"] = th.g_cr, th.m_cr
    return out


def _sphere_transition_task(point, brackets, tol, g_max, tissue: Tissue = PAPER_TISSUE):
    aR, ak = point
    b = brackets[_key(aR)]
    if b["status"] != "ok":
        return _unbracketed_row(aR, ak, b, SPHERE_TR_COLUMNS)
    return sphere_transition_row(aR, b["lo"], b["hi"], tol, g_max, tissue=tissue)


def check_sphere_map_row(raw: dict, g_max: float = 4.0):
    """check_map_row for a row of the sphere's map (l_cr, method full)."""
    why = check_threshold_row({**raw, "m_cr": raw.get("l_cr", "")}, g_max=g_max)
    if why is None and raw.get("method") != "full":
        why = f"method = {raw.get('method')!r} is not full"
    return why.replace("m_cr", "l_cr") if why else None


def _spot_sphere_row(raw, g_max, tissue):
    """A cached point of the sphere's map recomputed by sphere_threshold."""
    p = Params(float(raw["alpha_R"]), float(raw["alpha_gamma"]))
    row = {**raw, "m_cr": raw.get("l_cr", "")}
    try:
        th = sphere_point(p, g_max, tissue)
    except NoRootError:
        return same_threshold(row, {"status": "no_root"})
    return same_threshold(row, {"status": "ok", "g_cr": th.g_cr, "m_cr": th.m_cr},
                          rtol=1e-6)


def _key(x: float) -> str:
    return repr(float(x))


def _float_or_none(x):
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _brackets(rows_by_col, ag_grid, k_col: str = "m_cr"):
    """First surface -> interface switch along each column (k_col: the column of the
    critical wavenumber)."""
    out = {}
    for aR, rows in rows_by_col.items():
        reg = [r.get("regime") for r in rows]
        if reg and reg[0] == "interface":
            out[_key(aR)] = {"status": "below", "message":
                             f"interface already at alpha_gamma = {ag_grid[0]:g}"}
            continue
        for j in range(len(rows) - 1):
            if reg[j] == "surface" and reg[j + 1] == "interface":
                extra = sum(1 for k in range(j + 1, len(rows) - 1)
                            if reg[k] == "interface" and reg[k + 1] == "surface")
                out[_key(aR)] = {"status": "ok", "lo": float(rows[j]["alpha_gamma"]),
                                 "hi": float(rows[j + 1]["alpha_gamma"]),
                                 "m_lo": int(rows[j][k_col]),
                                 "m_hi": int(rows[j + 1][k_col]),
                                 "g_lo": _float_or_none(rows[j].get("g_cr")),
                                 "g_hi": _float_or_none(rows[j + 1].get("g_cr")),
                                 "message": (f"{extra} interface -> surface switch(es) above"
                                             if extra else "")}
                break
        else:
            out[_key(aR)] = {"status": "none", "message":
                             f"surface regime up to alpha_gamma = {ag_grid[-1]:g}"}
    return out


# ----------------------------------------------------------------------------------------
# The map
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PhaseMap:
    """The map as arrays indexed [i_gamma, i_R] (NaN / 0 / '' where a point has no root),
    the transition line, the settings and the files written."""
    alpha_R: np.ndarray
    alpha_gamma: np.ndarray
    alpha_k: float
    g_cr: np.ndarray
    m_cr: np.ndarray
    regime: np.ndarray
    method: np.ndarray
    transition: list = field(default_factory=list)   # dicts of transition.csv
    settings: dict = field(default_factory=dict)
    out: Path | None = None
    computed_columns: int = 0
    wall_time: float = 0.0
    geometry: str = "disk"   # sphere: m_cr holds the degree l_cr

    @property
    def wavenumber(self) -> str:
        """The name of the critical wavenumber: m (disk) or l (sphere)."""
        return "l" if self.geometry == "sphere" else "m"

    @property
    def fallback_count(self) -> int:
        return int(np.sum(self.method == "fallback"))

    def as_dict(self) -> dict:
        return {"settings": self.settings, "geometry": self.geometry,
                "alpha_k": self.alpha_k,
                "alpha_R": self.alpha_R.tolist(), "alpha_gamma": self.alpha_gamma.tolist(),
                "transition": [{k: t.get(k) for k in ("alpha_R", "alpha_gamma_tr", "status")}
                               for t in self.transition],
                "points": int(self.g_cr.size), "fallback_points": self.fallback_count}


def map_settings(alpha_R_range, num_R, alpha_gamma_range, num_gamma, alpha_k, g_max,
                 tr_tol, tissue: Tissue = PAPER_TISSUE, geometry: str = "disk") -> dict:
    """What the map's files depend on, the geometry and the tissue model included (a map
    written before they were recorded counts as the disk with the paper's model)."""
    return {"kind": "phase-map", "geometry": check_geometry(geometry), **model_settings(tissue),
            "alpha_R": [float(alpha_R_range[0]), float(alpha_R_range[1]), int(num_R)],
            "alpha_gamma": [float(alpha_gamma_range[0]), float(alpha_gamma_range[1]),
                            int(num_gamma)],
            "alpha_k": float(alpha_k), "g_max": float(g_max), "tr_tol": float(tr_tol)}


def check_geometry(geometry: str) -> str:
    """disk or sphere (ParameterError otherwise)."""
    if geometry not in GEOMETRIES:
        raise ParameterError(f"geometry must be one of {', '.join(GEOMETRIES)}, "
                             f"got {geometry!r}")
    return geometry


def validate_grid(alpha_R_range, num_R, alpha_gamma_range, num_gamma, alpha_k=0.0,
                  g_max=4.0, tr_tol=TR_TOL, geometry: str = "disk"):
    """ParameterError for a grid that is not a valid parameter range (the sphere: alpha_k
    must be 0, organoid.sphere_base.check_sphere_params)."""
    if check_geometry(geometry) == "sphere":
        check_sphere_params(Params(0.5, 0.0, alpha_k))
    for name, n in (("num_R", num_R), ("num_gamma", num_gamma)):
        if int(n) != n or not 1 <= n <= MAX_GRID_SIDE:
            raise ParameterError(f"{name} must be an integer in [1, {MAX_GRID_SIDE}], "
                                 f"got {n!r}")
    if num_R * num_gamma > MAX_GRID_POINTS:
        raise ParameterError(f"num_R x num_gamma = {num_R * num_gamma} points; at most "
                             f"{MAX_GRID_POINTS} (a map of that size takes hours)")
    (a, b), (c, d) = alpha_R_range, alpha_gamma_range
    for lo, hi, what in ((a, b, "alpha_R"), (c, d, "alpha_gamma")):
        Params(lo if what == "alpha_R" else 0.5, lo if what == "alpha_gamma" else 0.0)
        Params(hi if what == "alpha_R" else 0.5, hi if what == "alpha_gamma" else 0.0)
        if not lo <= hi:
            raise ParameterError(f"{what} range must have from <= to, got [{lo:g}, {hi:g}]")
    Params(0.5, 0.0, alpha_k)
    if not float(g_max) > 1:
        raise ParameterError(f"g_max must be > 1, got {g_max}")
    if not float(tr_tol) > 0:
        raise ParameterError(f"tr_tol must be > 0, got {tr_tol}")


def check_out_dir(out, option: str = "--out") -> Path:
    """The output directory: a writable directory or one that can be created
    (organoid.paths.check_output_dir: ParameterError for '', a file, a read-only place)."""
    return check_output_dir(out, option)


def check_map_row(raw: dict, g_max: float = 4.0):
    """Why a cached map row (raw strings) cannot be reused, or None (check_threshold_row,
    and a known method)."""
    why = check_threshold_row(raw, g_max=g_max)
    if why is None and raw.get("method") not in ("screened", "fallback"):
        why = f"method = {raw.get('method')!r} is not screened or fallback"
    return why


def check_transition_row(raw: dict):
    """Why a cached transition row cannot be reused, or None."""
    status = raw.get("status")
    if status in ("none", "below"):
        return None
    if status != "ok":
        return f"status = {status!r} is not ok, none or below"
    try:
        lo, tr, hi = (float(raw[k]) for k in ("alpha_gamma_lo", "alpha_gamma_tr",
                                               "alpha_gamma_hi"))
    except (KeyError, TypeError, ValueError):
        return "alpha_gamma_lo/tr/hi are not numbers"
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= tr <= hi):
        return f"alpha_gamma_tr = {tr!r} is not in [{lo!r}, {hi!r}]"
    return None


def _spot_map_row(raw, g_max, tissue):
    """A cached map point recomputed by critical_threshold (the fallback route)."""
    p = Params(float(raw["alpha_R"]), float(raw["alpha_gamma"]), float(raw["alpha_k"]))
    try:
        th = critical_threshold(p.alpha_R, p.alpha_gamma, p.alpha_k, g_max=g_max,
                                tissue=tissue)
    except NoRootError:
        return same_threshold(raw, {"status": "no_root"})
    # the screened route refines the same modes with the same routine as critical_threshold
    return same_threshold(raw, {"status": "ok", "g_cr": th.g_cr, "m_cr": th.m_cr},
                          rtol=1e-6)


def phase_map(alpha_R_range, num_R, alpha_gamma_range, num_gamma, alpha_k=0.0, *, out,
              jobs=1, g_max=4.0, tr_tol=TR_TOL, progress=None, info=None,
              tissue: Tissue = PAPER_TISSUE, comm="auto", geometry: str = "disk") -> PhaseMap:
    """Compute (or resume) the map into the directory `out`; see the module docstring.
    tissue: organoid.tissue.Tissue (default the paper's), recorded in the settings;
    picklable (frozen dataclasses) for the process pool.  comm: an mpi4py communicator
    whose ranks share the columns (rank 0 writes every file), None (jobs processes), or
    "auto" (organoid.sweep.mpi_comm: the ranks of mpirun).  geometry: "disk" (the paper's
    organoid) or "sphere" (organoid.sphere_stroh at every point, alpha_k = 0; the files
    have l_cr for m_cr)."""
    t0 = time.perf_counter()
    validate_grid(alpha_R_range, num_R, alpha_gamma_range, num_gamma, alpha_k, g_max, tr_tol,
                  geometry)
    sphere = geometry == "sphere"
    if int(jobs) < 1:
        raise ParameterError(f"jobs must be >= 1, got {jobs}")
    comm = mpi_comm() if comm == "auto" else comm
    root = comm is None or comm.Get_rank() == 0
    out = Path(out)
    if root:
        out = check_out_dir(out)
        out.mkdir(parents=True, exist_ok=True)
    aR = np.linspace(float(alpha_R_range[0]), float(alpha_R_range[1]), int(num_R))
    ag = np.linspace(float(alpha_gamma_range[0]), float(alpha_gamma_range[1]), int(num_gamma))
    ak = Params(0.5, 0.0, alpha_k).alpha_k
    check_tissue(tissue)
    settings = map_settings(alpha_R_range, num_R, alpha_gamma_range, num_gamma, ak, g_max,
                            tr_tol, tissue, geometry)
    cols = [(float(x), ak) for x in aR]
    ag_list = [float(x) for x in ag]
    k_col = "l_cr" if sphere else "m_cr"
    column, check, spot, transition = (
        (_sphere_column_task, check_sphere_map_row, _spot_sphere_row, _sphere_transition_task)
        if sphere else (_column_task, check_map_row, _spot_map_row, _transition_task))
    try:
        res = run_cached(out / MAP_CSV, cols,
                         functools.partial(column, alpha_gammas=ag_list,
                                           g_max=float(g_max), tissue=tissue),
                         SPHERE_MAP_COLUMNS if sphere else MAP_COLUMNS, ("alpha_R", "alpha_k"),
                         settings, jobs=int(jobs), label="phase map (columns)",
                         progress=progress, info=info, comm=comm,
                         check=functools.partial(check, g_max=float(g_max)),
                         unique=("alpha_R", "alpha_gamma", "alpha_k"),
                         spot=functools.partial(spot, g_max=float(g_max), tissue=tissue))
        by_col: dict = {}
        for r in res.rows:
            by_col.setdefault(float(r["alpha_R"]), []).append(r)
        for k in by_col:
            by_col[k].sort(key=lambda r: r["alpha_gamma"])
        brackets = _brackets({x: by_col.get(x, []) for x, _ in cols}, ag_list, k_col)
        tr = run_cached(out / TR_CSV, cols,
                        functools.partial(transition, brackets=brackets,
                                          tol=float(tr_tol), g_max=float(g_max),
                                          tissue=tissue),
                        SPHERE_TR_COLUMNS if sphere else TR_COLUMNS, ("alpha_R", "alpha_k"),
                        settings, jobs=int(jobs), label="transition line",
                        progress=progress, info=info, comm=comm,
                        check=check_transition_row, unique=("alpha_R", "alpha_k"))
    except MapSettingsError:
        raise
    except CacheMismatchError as e:
        raise MapSettingsError(str(e)) from None
    shape = (len(ag), len(aR))
    G, Mm = np.full(shape, np.nan), np.zeros(shape, int)
    Rg, Me = np.full(shape, "", dtype=object), np.full(shape, "", dtype=object)
    for i, x in enumerate(aR):
        for r in by_col.get(float(x), []):
            j = int(np.argmin(np.abs(ag - r["alpha_gamma"])))
            if r.get("status") == "ok":
                G[j, i], Mm[j, i], Rg[j, i] = r["g_cr"], r[k_col], r["regime"]
            Me[j, i] = r.get("method") or ""
    pm = PhaseMap(alpha_R=aR, alpha_gamma=ag, alpha_k=ak, g_cr=G, m_cr=Mm, regime=Rg,
                  method=Me, transition=sorted(tr.rows, key=lambda r: r["alpha_R"]),
                  settings=settings, out=out, computed_columns=res.computed,
                  wall_time=time.perf_counter() - t0, geometry=geometry)
    meta = {"version": __version__, "settings": settings, **(info or {}), **pm.as_dict(),
            "files": {"points": MAP_CSV, "transition": TR_CSV},
            "presets": preset_points()}
    if root:
        write_text_atomic(out / MAP_JSON, json.dumps(meta, indent=1, sort_keys=True) + "\n")
    return pm


def load_phase_map(out) -> PhaseMap:
    """Re-read a finished map from its directory (no computation)."""
    from .sweep import parse_rows, read_table

    out = Path(out)
    meta = json.loads((out / MAP_JSON).read_text())
    s = meta["settings"]
    aR = np.linspace(*s["alpha_R"][:2], s["alpha_R"][2])
    ag = np.linspace(*s["alpha_gamma"][:2], s["alpha_gamma"][2])
    _, _, raw = read_table(out / MAP_CSV)
    _, _, traw = read_table(out / TR_CSV)
    geometry = s.get("geometry", "disk")
    k_col = "l_cr" if geometry == "sphere" else "m_cr"
    shape = (len(ag), len(aR))
    G, Mm = np.full(shape, np.nan), np.zeros(shape, int)
    Rg, Me = np.full(shape, "", dtype=object), np.full(shape, "", dtype=object)
    for r in parse_rows(raw):
        i = int(np.argmin(np.abs(aR - r["alpha_R"])))
        j = int(np.argmin(np.abs(ag - r["alpha_gamma"])))
        if r.get("status") == "ok":
            G[j, i], Mm[j, i], Rg[j, i] = r["g_cr"], r[k_col], r["regime"]
        Me[j, i] = r.get("method") or ""
    return PhaseMap(alpha_R=aR, alpha_gamma=ag, alpha_k=s["alpha_k"], g_cr=G, m_cr=Mm,
                    regime=Rg, method=Me,
                    transition=sorted(parse_rows(traw), key=lambda r: r["alpha_R"]),
                    settings=s, out=out, geometry=geometry)


def preset_points() -> dict:
    """(alpha_R, alpha_gamma, alpha_k) of the presets of organoid.params."""
    out = {}
    for name, pp in PRESETS.items():
        d = pp.dimensionless()
        out[name] = {"alpha_R": d.alpha_R, "alpha_gamma": d.alpha_gamma, "alpha_k": d.alpha_k,
                     "mu": pp.mu, "gamma": pp.gamma, "R_o": pp.R_o, "R_i": pp.R_i}
    return out


# ----------------------------------------------------------------------------------------
# Figure
# ----------------------------------------------------------------------------------------
def plot_phase_map(pm: PhaseMap, stem, title: str | None = None) -> list[Path]:
    """g_cr contours, m_cr (sphere: l_cr) regions with labels, the transition line and the
    presets;
    writes stem.png and stem.pdf (matplotlib, Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import BoundaryNorm, ListedColormap

    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    aR, ag = pm.alpha_R, pm.alpha_gamma
    M = np.where(pm.m_cr > 0, pm.m_cr, np.nan).astype(float)
    fig, ax = plt.subplots(figsize=(7.2, 5.6))
    ms = np.unique(M[np.isfinite(M)]).astype(int)
    if ms.size:
        base = plt.get_cmap("tab20")
        cmap = ListedColormap([base(k % 20) for k in range(ms.size)])
        # colour index per distinct m (neighbouring m get distinct colours)
        idx = np.full(M.shape, np.nan)
        for k, m in enumerate(ms):
            idx[M == m] = k
        dR = (aR[1] - aR[0]) if aR.size > 1 else 0.01
        dG = (ag[1] - ag[0]) if ag.size > 1 else 0.01
        xe = np.concatenate([aR - dR / 2, [aR[-1] + dR / 2]])
        ye = np.concatenate([ag - dG / 2, [ag[-1] + dG / 2]])
        ax.pcolormesh(xe, ye, idx, cmap=cmap, norm=BoundaryNorm(np.arange(ms.size + 1) - 0.5,
                                                                 ms.size),
                      alpha=0.55, shading="flat", linewidth=0, rasterized=True)
        _label_regions(ax, aR, ag, M)
    G = pm.g_cr
    if np.isfinite(G).sum() >= 4 and aR.size > 1 and ag.size > 1:
        levels = np.round(np.arange(1.5, 2.7, 0.1), 2)
        levels = levels[(levels > np.nanmin(G)) & (levels < np.nanmax(G))]
        if levels.size:
            cs = ax.contour(aR, ag, G, levels=levels, colors="k", linewidths=0.7)
            ax.clabel(cs, fmt="%.1f", fontsize=7)
    tr = [(t["alpha_R"], t["alpha_gamma_tr"]) for t in pm.transition
          if t.get("status") == "ok" and t.get("alpha_gamma_tr") not in (None, "")]
    if tr:
        x, y = np.array(tr).T
        ax.plot(x, y, color="tab:red", lw=2.0, label=r"$\alpha_\gamma^{\rm tr}$ (surface/interface)")
    for name, p in preset_points().items():
        if abs(p["alpha_k"] - pm.alpha_k) < 1e-12:
            ax.plot(p["alpha_R"], p["alpha_gamma"], marker="*" if name == "wild_type" else "D",
                    ms=11, mfc="white", mec="k", ls="none",
                    label=f"{name} ($\\mu$ = {p['mu']:g} Pa)")
    ax.set_xlabel(r"$\alpha_R = R_i/R_o$")
    ax.set_ylabel(r"$\alpha_\gamma = \gamma/(\mu R_o)$")
    ax.set_xlim(aR[0] - (aR[1] - aR[0]) / 2 if aR.size > 1 else aR[0] - 0.01,
                aR[-1] + (aR[1] - aR[0]) / 2 if aR.size > 1 else aR[0] + 0.01)
    k = pm.wavenumber
    ax.set_title(title or (rf"$g_{{\rm cr}}$ (contours) and ${k}_{{\rm cr}}$ (regions, labels), "
                           rf"$\alpha_k = {pm.alpha_k:g}$"
                           + (", sphere" if pm.geometry == "sphere" else "")), fontsize=10)
    ax.legend(loc="lower left", fontsize=8, framealpha=0.9)
    fig.tight_layout()
    paths = []
    try:
        for ext in ("png", "pdf"):
            path = stem.with_suffix("." + ext)
            with atomic_write(path) as tmp:  # a figure cut short is removed, not left
                fig.savefig(tmp, dpi=150,
                            metadata={"CreationDate": None} if ext == "pdf" else None)
            paths.append(path)
    finally:
        plt.close(fig)
    return paths


def _label_regions(ax, aR, ag, M, min_cells: int = 4):
    """Write m at the centre of each connected region of constant m_cr (big enough)."""
    from scipy import ndimage

    for m in np.unique(M[np.isfinite(M)]).astype(int):
        lab, n = ndimage.label(M == m)
        for k in range(1, n + 1):
            jj, ii = np.nonzero(lab == k)
            if jj.size < min_cells:
                continue
            c = int(np.argmin((jj - jj.mean()) ** 2 + (ii - ii.mean()) ** 2))
            ax.text(aR[ii[c]], ag[jj[c]], str(m), ha="center", va="center", fontsize=7,
                    color="k")
