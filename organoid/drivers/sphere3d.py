"""The 3D check of the spherical organoid (docs/theory/sphere.md, "A 3D check"): the radial
state on a tetrahedral mesh of the ball followed in g by Newton, and at every g the lowest
eigenvalues of the Hessian, classified (rigid, degree l, poloidal or toroidal), against the
spherical Stroh thresholds.

`radial_path(ball, gs)` yields one record per g: Newton from the previous state plus the
secant step (the first from the interpolated radial state), then the spectrum and the
inertia.  It stops at the first g where Newton fails or the state inverts a cell
(min det F <= 0).  `clusters(modes)` groups the eigenvalues of one degree; `crossing`
interpolates (or extrapolates, by a line and by a parabola: `zero_crossing`) the lowest
eigenvalue of the Stroh-critical degree to zero.
"""
from __future__ import annotations

import math
import time

import numpy as np


from ..fem.ball3d import Ball3D, ball_mesh, min_det_F, modes
from ..numerics.newton import ConvergenceError, NewtonOptions
from ..params import Params
from ..sphere_base import SphereBaseState
from ..tissue import PAPER_TISSUE

# the inertia is counted at +-INERTIA_SHIFT: the six rigid eigenvalues (|lambda| at the
# Newton tolerance) lie between, every other one outside
INERTIA_SHIFT = 1e-6


def cluster_of(ms, l: int) -> list:
    """The eigenvalues of the poloidal modes of degree l (Mode3D.l), ascending."""
    return sorted(m.eigenvalue for m in ms if m.poloidal and m.l == l)


def clusters(ms) -> dict:
    """{(kind, l): eigenvalues} of the non-rigid modes, kind poloidal or toroidal (the
    toroidal degree read off the outer sphere is not reliable: their u_R vanishes, so
    toroidal modes are grouped by eigenvalue gaps only, under l = 0)."""
    out = {}
    for m in ms:
        if m.is_rigid:
            continue
        key = ("poloidal", m.l) if m.poloidal else ("toroidal", 0)
        out.setdefault(key, []).append(m.eigenvalue)
    return {k: sorted(v) for k, v in out.items()}


def radial_path(ball: Ball3D, gs, nev: int = 30, target: float = -1e-3,
                options: NewtonOptions | None = None, halvings: int = 0):
    """Records (dicts) along g in gs (ascending), see the module docstring.  Where Newton
    fails, the step from the last state is halved up to `halvings` times before the path
    stops, so that it ends within (step / 2^halvings) of where the discrete radial path
    folds or Newton loses it; the failed record's `bracket` is [last g reached, g failed]."""
    nw = ball.newton(options or NewtonOptions(max_it=15))
    st = ball.stability(nev=nev, target=target)
    prev = cur = None
    todo = [float(g) for g in gs][::-1]
    left = int(halvings)
    while todo:
        g = todo.pop()
        t0 = time.perf_counter()
        base = SphereBaseState(ball.params, g, ball.tissue)
        if cur is None:
            ball.set_radial(g)
        else:
            x = cur[1] if prev is None else \
                cur[1] + (cur[1] - prev[1]) * (g - cur[0]) / (cur[0] - prev[0])
            ball.w.x.array[:] = x
            ball.w.x.scatter_forward()
            ball.coeffs.set(g=g)
        res0 = nw.residual_norm()
        rec = {"g": g, "residual_start": res0}
        try:
            rec["newton_iterations"] = nw.solve()
        except ConvergenceError as e:
            if cur is not None and left > 0:
                left -= 1
                todo += [g, 0.5 * (cur[0] + g)]
                continue
            rec.update(status="newton failed", reason=e.reason,
                       wall_s=time.perf_counter() - t0)
            if cur is not None:
                rec["bracket"] = [cur[0], g]
            yield rec
            return
        rec["residual"] = nw.residual_norm()
        rec["min_det_F"] = min_det_F(ball)
        rec["energy"] = ball.total_energy()
        rec["energy_radial"] = base.energy()
        if rec["min_det_F"] <= 0:
            rec.update(status="cell inverted", wall_s=time.perf_counter() - t0)
            yield rec
            return
        t1 = time.perf_counter()
        st.spectrum(nev=nev)
        ms = modes(ball, st, nev)
        below = st.inertia(shift=-INERTIA_SHIFT).unstable
        below_plus = st.inertia(shift=INERTIA_SHIFT).unstable
        rec.update(status="ok", modes=ms, negative=below, zero=below_plus - below,
                   eigen_s=time.perf_counter() - t1, wall_s=time.perf_counter() - t0)
        prev, cur = cur, (g, ball.w.x.array.copy())
        yield rec


def zero_crossing(pts) -> dict:
    """g where a quantity given at points (g, value), g ascending, vanishes: linear in g
    through the two points nearest the sign change (interpolated), or through the last two
    (extrapolated, with a parabola through the last three) if it does not change sign."""
    pts = list(pts)
    if len(pts) < 2:
        return {"g": math.nan, "kind": "not enough states"}
    for (g0, a), (g1, b) in zip(pts[:-1], pts[1:]):
        if a > 0 >= b:
            return {"g": g0 + a * (g1 - g0) / (a - b), "kind": "interpolated",
                    "bracket": [g0, g1]}
    (g0, a), (g1, b) = pts[-2:]
    if a == b:
        return {"g": math.nan, "kind": "flat"}
    out = {"g": g0 + a * (g1 - g0) / (a - b), "kind": "extrapolated", "from": [g0, g1]}
    if len(pts) >= 3:
        # the parabola through the last three: an eigenvalue's slope steepens towards
        # the threshold, so the straight line overshoots; its first root past the last g
        gs, vals = zip(*pts[-3:])
        roots = [r.real for r in np.roots(np.polyfit(gs, vals, 2))
                 if abs(r.imag) < 1e-12 and r.real > gs[-1]]
        out["g_quadratic"] = float(min(roots)) if roots else math.nan
        out["from_quadratic"] = list(gs)
    return out


def crossing(records, l: int) -> dict:
    """g where the lowest eigenvalue of degree l vanishes on the path (zero_crossing)."""
    return zero_crossing((r["g"], cluster_of(r["modes"], l)[0]) for r in records
                         if r.get("status") == "ok" and cluster_of(r["modes"], l))


def build(params: Params, h: float, h_core: float, h_interface: float,
          tissue=PAPER_TISSUE, petsc_options=None, pressure: str = "p1p0") -> Ball3D:
    return Ball3D(params, ball_mesh(params.alpha_R, h, h_core, h_interface), tissue,
                  petsc_options=petsc_options, pressure=pressure)


__all__ = ["radial_path", "crossing", "zero_crossing", "clusters", "cluster_of", "build",
           "INERTIA_SHIFT"]
