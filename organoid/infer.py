"""Inference from the number of folds seen on an organoid: which alpha_gamma (and, with units,
which surface tension gamma or shear modulus mu) make the observed fold count critical.

    from organoid.infer import infer_folds
    res = infer_folds(5, alpha_R=0.9)
    res.as_dict()["intervals"]       # [{"alpha_gamma": [lo, hi], "g_cr": [lo, hi], ...}, ...]

Folds and wavenumber.  The critical mode of the linear analysis is u_r = U(r) cos(m Theta) on
the whole circle 0 <= Theta < 2 pi: it has m ridges (maxima of the outward displacement) and m
furrows (minima) alternating around the organoid, so N folds (furrows, or equivalently
ridges) counted around the whole organoid section means m = N.  A count on a half section
(e.g. the computational half disk 0 <= Theta <= pi of Section 5) must be doubled first.

What is inferred.  For fixed alpha_R and alpha_k the critical wavenumber m_cr(alpha_gamma) is
scanned over [0, 3] (default; the paper's estimates are alpha_gamma ~ 0.25 for wild-type and
~ 0.75 for LIS1+/- organoids), with step ``scan_step``; every run of scan points with
m_cr = N is an interval, and each of its ends is located to ``tol`` (1e-4) by bisection on
"m_cr == N" between the last scan point inside and the first outside.  m_cr is not monotone
in alpha_gamma (at alpha_R = 0.9 it goes 7 -> 4 -> 5 before jumping to the interface modes
~ 22), so N can be critical on several separate intervals; a scan cell across which m_cr
jumps over N (e.g. 6 -> 4) is bisected as well, so that a short interval of m_cr = N inside
it is not missed (a cell is given up when it is narrower than tol).  An interval touching an
end of the search range is reported clipped there (``clipped``).

For every interval: the g_cr range over it (g_cr at its ends and at the scan points inside),
the regime of the critical mode (surface/interface, stroh.localisation_of; ``mixed`` if it
changes inside), and with units gamma = alpha_gamma mu R_o (mu given) or
mu = gamma / (alpha_gamma R_o) (gamma given; +inf at alpha_gamma = 0).

The thresholds come from organoid.phasemap.threshold_at: the screened route from the
neighbouring scan point's critical mode, which equals stroh.critical_threshold (tested), with
critical_threshold itself as the fallback.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from .params import ParameterError, Params, PhysicalParams
from .phasemap import regime_of, threshold_at
from .stroh import NoRootError
from .tissue import PAPER_TISSUE, Tissue, check_tissue

AG_RANGE = (0.0, 3.0)
SCAN_STEP = 0.02
TOL = 1e-4


def folds_to_mode(folds) -> int:
    """Wavenumber m of N folds counted on the whole organoid: m = N (cos(m Theta) has m
    furrows on the full circle).  ParameterError unless N is an integer >= 2."""
    try:
        n = int(folds)
    except (TypeError, ValueError):
        raise ParameterError(f"folds must be an integer, got {folds!r}") from None
    if n != folds or n < 2:
        raise ParameterError(f"folds must be an integer >= 2 (m = folds, and the modes "
                             f"m = 0, 1 are not folds), got {folds!r}")
    return n


@dataclass(frozen=True)
class Interval:
    """alpha_gamma in [lo, hi] gives m_cr = m."""
    alpha_gamma: tuple
    g_cr: tuple
    regime: str
    clipped: tuple = (False, False)     # an end is the end of the search range
    gamma_SI: tuple | None = None       # [N/m], when mu (and R_o) are given
    mu_SI: tuple | None = None          # [Pa], when gamma (and R_o) are given

    def as_dict(self) -> dict:
        d = {"alpha_gamma": list(self.alpha_gamma), "g_cr": list(self.g_cr),
             "regime": self.regime, "clipped": list(self.clipped)}
        if self.gamma_SI is not None:
            d["gamma_SI"] = list(self.gamma_SI)
        if self.mu_SI is not None:
            # +inf (alpha_gamma = 0: any mu) as None, so that the dict is valid JSON
            d["mu_SI"] = [None if math.isinf(x) else x for x in self.mu_SI]
        return d


@dataclass(frozen=True)
class Inference:
    """Intervals of alpha_gamma where m_cr equals the observed fold count."""
    folds: int
    m: int
    alpha_R: float
    alpha_k: float
    intervals: tuple
    alpha_gamma_range: tuple = AG_RANGE
    scan_step: float = SCAN_STEP
    tol: float = TOL
    R_o: float | None = None
    R_i: float | None = None
    mu: float | None = None
    gamma: float | None = None
    evaluations: int = 0
    notes: tuple = field(default=())
    tissue: Tissue = PAPER_TISSUE

    def as_dict(self) -> dict:
        return {"folds": self.folds, "m": self.m,
                "intervals": [iv.as_dict() for iv in self.intervals],
                "alpha_R": self.alpha_R, "alpha_k": self.alpha_k,
                "alpha_gamma_range": list(self.alpha_gamma_range),
                "scan_step": self.scan_step, "tol": self.tol, "R_o": self.R_o, "R_i": self.R_i,
                "mu": self.mu, "gamma": self.gamma, "evaluations": self.evaluations,
                "folds_to_m": "m = folds (cos(m Theta) on the full circle has m furrows)",
                "notes": list(self.notes),
                **self.tissue.as_dict()}


class _Curve:
    """m_cr, g_cr along alpha_gamma with memo and neighbour hints."""

    def __init__(self, alpha_R, alpha_k, g_max, tissue: Tissue = PAPER_TISSUE):
        self.aR, self.ak, self.g_max = alpha_R, alpha_k, g_max
        self.tissue = tissue
        self.pts: dict[float, tuple] = {}
        self.evaluations = 0

    def at(self, ag: float):
        ag = float(ag)
        if ag not in self.pts:
            near = sorted(self.pts, key=lambda x: abs(x - ag))[:2]
            hints = [self.pts[x][1] for x in near if self.pts[x][1] is not None]
            p = Params(self.aR, ag, self.ak)
            try:
                th = threshold_at(p, hints, g_max=self.g_max, tissue=self.tissue)
                self.pts[ag] = (th.g_cr, th.m_cr)
            except NoRootError:
                self.pts[ag] = (math.nan, None)
            self.evaluations += 1
        return self.pts[ag]

    def m(self, ag):
        return self.at(ag)[1]


def _edge(curve: _Curve, inside: float, outside: float, m: int, tol: float) -> tuple:
    """Bisect between a point with m_cr == m and one without; returns (inner, outer)."""
    while abs(outside - inside) > tol:
        mid = 0.5 * (inside + outside)
        if curve.m(mid) == m:
            inside = mid
        else:
            outside = mid
    return inside, outside


def _find_inside(curve: _Curve, a: float, b: float, m: int, tol: float):
    """A point with m_cr == m strictly inside (a, b), whose ends have m_cr on opposite sides
    of m, or None (bisection on the side of m; gives up below width tol)."""
    ma = curve.m(a)
    while b - a > tol:
        mid = 0.5 * (a + b)
        mm = curve.m(mid)
        if mm == m:
            return mid
        if mm is None or ma is None:
            return None
        if (mm - m) * (ma - m) > 0:
            a, ma = mid, mm
        else:
            b = mid
    return None


def infer_folds(folds, alpha_R=None, *, R_o=None, R_i=None, mu=None, gamma=None,
                alpha_k=0.0, alpha_gamma_range=AG_RANGE, scan_step=SCAN_STEP, tol=TOL,
                g_max=4.0, tissue: Tissue = PAPER_TISSUE) -> Inference:
    """The alpha_gamma intervals where m_cr = folds (see the module docstring).

    Give alpha_R, or R_o and R_i [m]; optionally mu [Pa] (then the gamma range is reported) or
    gamma [N/m] (then the mu range), both of which need R_o.  tissue: organoid.tissue.Tissue
    (default the paper's), recorded in the result."""
    m = folds_to_mode(folds)
    notes = []
    if alpha_R is not None and (R_o is not None or R_i is not None):
        raise ParameterError("give alpha_R or R_o and R_i, not both")
    if alpha_R is None:
        if R_o is None or R_i is None:
            raise ParameterError("give alpha_R, or both R_o and R_i")
        # validate through PhysicalParams (mu, gamma placeholders)
        PhysicalParams(mu=1.0, gamma=0.0, R_o=R_o, R_i=R_i)
        alpha_R = float(R_i) / float(R_o)
    if mu is not None and gamma is not None:
        raise ParameterError("give mu or gamma, not both (the other is what is inferred)")
    if (mu is not None or gamma is not None) and R_o is None:
        raise ParameterError("mu or gamma need R_o (and R_i) to convert alpha_gamma to SI")
    if mu is not None:
        PhysicalParams(mu=mu, gamma=0.0, R_o=R_o, R_i=R_i)
    if gamma is not None:
        PhysicalParams(mu=1.0, gamma=gamma, R_o=R_o, R_i=R_i)
        if float(gamma) == 0:
            raise ParameterError("gamma must be > 0 to infer mu (alpha_gamma = 0 for any mu)")
    lo, hi = (float(x) for x in alpha_gamma_range)
    Params(alpha_R, lo, alpha_k)
    Params(alpha_R, hi, alpha_k)
    if not hi > lo:
        raise ParameterError(f"alpha_gamma range must have lo < hi, got [{lo:g}, {hi:g}]")
    if not (scan_step > 0 and math.isfinite(scan_step)):
        raise ParameterError(f"scan_step must be > 0, got {scan_step}")
    if not (tol > 0 and tol < scan_step):
        raise ParameterError(f"tol must be in (0, scan_step), got {tol}")
    aR = Params(alpha_R, lo, alpha_k).alpha_R
    ak = Params(alpha_R, lo, alpha_k).alpha_k

    curve = _Curve(aR, ak, g_max, check_tissue(tissue))
    n = max(2, int(math.ceil((hi - lo) / scan_step - 1e-9)) + 1)
    grid = [lo + (hi - lo) * k / (n - 1) for k in range(n)]
    ms = [curve.m(x) for x in grid]
    # runs of m_cr == N on the scan, plus runs hidden inside cells that jump over N
    seeds = []   # (left_outside, inside_points..., right_outside) as index ranges on x
    k = 0
    while k < n:
        if ms[k] == m:
            j = k
            while j + 1 < n and ms[j + 1] == m:
                j += 1
            seeds.append((grid[k - 1] if k > 0 else None, grid[k], grid[j],
                          grid[j + 1] if j + 1 < n else None))
            k = j + 1
            continue
        if k + 1 < n and ms[k] is not None and ms[k + 1] is not None and \
                (ms[k] - m) * (ms[k + 1] - m) < 0:
            x = _find_inside(curve, grid[k], grid[k + 1], m, tol)
            if x is not None:
                seeds.append((grid[k], x, x, grid[k + 1]))
        k += 1
    intervals = []
    for left, a, b, right in seeds:
        a_in = a if left is None else _edge(curve, a, left, m, tol)[0]
        b_in = b if right is None else _edge(curve, b, right, m, tol)[0]
        inside = sorted(x for x in curve.pts if a_in <= x <= b_in and curve.pts[x][1] == m)
        gs = [curve.pts[x][0] for x in inside]
        regs = {regime_of(Params(aR, x, ak), m, curve.pts[x][0], tissue=tissue)[0]
                for x in {a_in, b_in, 0.5 * (a_in + b_in)}
                if curve.m(x) == m}
        regime = regs.pop() if len(regs) == 1 else "mixed"
        gamma_SI = mu_SI = None
        if mu is not None:
            gamma_SI = (a_in * mu * R_o, b_in * mu * R_o)
        if gamma is not None:
            mu_SI = (gamma / (b_in * R_o) if b_in > 0 else math.inf,
                     gamma / (a_in * R_o) if a_in > 0 else math.inf)
        intervals.append(Interval(alpha_gamma=(a_in, b_in), g_cr=(min(gs), max(gs)),
                                  regime=regime, clipped=(left is None, right is None),
                                  gamma_SI=gamma_SI, mu_SI=mu_SI))
    intervals.sort(key=lambda iv: iv.alpha_gamma[0])
    if not intervals:
        seen = sorted({x for x in ms if x is not None})
        notes.append(f"m_cr = {m} does not occur for alpha_gamma in [{lo:g}, {hi:g}] "
                     f"(scan m_cr values: {', '.join(map(str, seen))})")
    return Inference(folds=int(folds), m=m, alpha_R=aR, alpha_k=ak,
                     intervals=tuple(intervals), alpha_gamma_range=(lo, hi),
                     scan_step=(hi - lo) / (n - 1), tol=tol,
                     R_o=None if R_o is None else float(R_o),
                     R_i=None if R_i is None else float(R_i),
                     mu=None if mu is None else float(mu),
                     gamma=None if gamma is None else float(gamma),
                     evaluations=curve.evaluations, notes=tuple(notes),
                     tissue=tissue)
