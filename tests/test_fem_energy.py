"""The FE radial state against the analytic base state (Section 3.3): convergence of the
displacement and pressure under refinement, the energy E_num/E_th, delta_r at round-off
and the cortex thickness r_o - r_i, without imperfection and below the threshold."""
import logging
import math

import numpy as np
import pytest

pytestmark = [pytest.mark.fem, pytest.mark.mpi]

G = 1.5  # below the Stroh threshold for both alpha_gamma (g_cr = 1.745, 2.160 at alpha_R 0.9)


def _radial(resolution, alpha_gamma, g=G, element="cr"):
    import dolfinx.fem as fem
    import ufl

    from organoid.base import BaseState
    from organoid.fem import compat
    from organoid.fem.energy import coefficients, total_energy
    from organoid.fem.mesh import CORTEX, LUMEN, build_mesh
    from organoid.fem.observables import ObservableEvaluator
    from organoid.numerics.newton import EquilibriumSolver
    from organoid.fem.spaces import discretise
    from organoid.params import Params
    logging.getLogger().setLevel(logging.WARNING)

    params = Params(0.9, alpha_gamma)
    om = build_mesh(params.alpha_R, resolution)
    d = discretise(om, element)
    w = fem.Function(d.W)
    u, p = ufl.split(w)
    c = coefficients(om.mesh, params, g)
    E = total_energy(u, p, c, om)
    solver = EquilibriumSolver(E.total, w, d.bcs, prefix="test_radial")
    its = solver.solve()
    solver.destroy()
    base = BaseState(params, g)
    xi = ufl.SpatialCoordinate(om.mesh)
    X1, X2 = xi[0], xi[1]
    er = ufl.as_vector([ufl.cos(X2), ufl.sin(X2)])
    cc, ro = base.c, base.r_o
    r = ufl.sqrt(g**2 * X1**2 - cc)
    pC = (1 + cc / (2 * r**2) + cc / (2 * ro**2) + ufl.ln(r / ro)
          + 0.5 * ufl.ln((ro**2 + cc) / (r**2 + cc)) + alpha_gamma / ro)
    dx = ufl.Measure("dx", domain=om.mesh, subdomain_data=om.cell_tags,
                     metadata={"quadrature_degree": 8})
    comm = om.mesh.comm

    def integral(form):
        return compat.assemble_scalar(compat.form(form), comm)

    eu = u - (r - X1) * er
    err_u = integral(ufl.inner(eu, eu) * X1 * dx(CORTEX) + ufl.inner(u, u) * X1 * dx(LUMEN))
    err_p = integral((p - pC) ** 2 * X1 * dx(CORTEX) + (p - base.p_L) ** 2 * X1 * dx(LUMEN))
    obs = ObservableEvaluator(om, w, E, params).evaluate(g)
    return dict(its=its, h=om.stats()["h_max"], err_u=math.sqrt(err_u), err_p=math.sqrt(err_p),
                obs=obs, base=base)


def _rate(a, b, key):
    return math.log(a[key] / b[key]) / math.log(a["h"] / b["h"])


@pytest.mark.parametrize("alpha_gamma", [0.0, 0.5])
def test_radial_state_converges(alpha_gamma):
    """L2 errors of u and p on the coarse and default meshes; E_num/E_th and delta_r."""
    coarse, default = _radial("coarse", alpha_gamma), _radial("default", alpha_gamma)
    ru, rp = _rate(coarse, default, "err_u"), _rate(coarse, default, "err_p")
    print(f"alpha_gamma={alpha_gamma}: |u-u_th| {coarse['err_u']:.3e} -> {default['err_u']:.3e} "
          f"(rate {ru:.2f}), |p-p_th| {coarse['err_p']:.3e} -> {default['err_p']:.3e} "
          f"(rate {rp:.2f})")
    assert ru >= 1.5
    assert rp >= 0.9  # discontinuous P1 pressure of a smooth field: at least first order
    hr = coarse["h"] / default["h"]
    rel = [abs(r["obs"].energy_num / r["obs"].energy_th - 1) for r in (coarse, default)]
    # The energy of a stationary point converges at twice the H1 rate of P2 (order 4): the
    # coarse-mesh bound is the paper-level 1e-6 at the default mesh scaled by hr^4.
    bound = 1e-6 * hr**4
    dr = [r["obs"].delta_r for r in (coarse, default)]
    th_err = [abs(r["obs"].thickness_ridge - (r["base"].r_o - r["base"].r_i))
              for r in (coarse, default)]
    print(f"  E_num/E_th-1: {rel[0]:.2e} (bound {bound:.2e}) -> {rel[1]:.2e}; delta_r "
          f"{dr[0]:.2e} -> {dr[1]:.2e}; thickness error {th_err[0]:.2e} -> {th_err[1]:.2e}")
    assert rel[0] <= bound and rel[1] < rel[0]
    # Without imperfection delta_r is not round-off: the alternating-diagonal mesh is not
    # invariant under rotation by one cell, so the FE radial state varies with Theta at the
    # level of the discretisation error.  It must converge (at least like h^2) and stay far
    # below the buckled amplitudes (> 1e-2).
    assert dr[1] <= dr[0] / hr**2 and dr[0] < 1e-4
    assert th_err[1] <= th_err[0] / hr**2 and th_err[0] < 1e-4
    for r in (coarse, default):
        assert abs(r["obs"].thickness_ridge - r["obs"].thickness_furrow) < 10 * r["obs"].delta_r


@pytest.mark.slow
def test_radial_state_fine():
    """Three meshes; E_num/E_th = 1 to 1e-6 at the default mesh."""
    res = [_radial(r, 0.5) for r in ("coarse", "default", "fine")]
    for a, b in zip(res, res[1:]):
        ru = _rate(a, b, "err_u")
        print(f"rate u {ru:.2f}, rate p {_rate(a, b, 'err_p'):.2f}")
        assert ru >= 1.5
    o = res[1]["obs"]
    assert abs(o.energy_num / o.energy_th - 1) < 1e-6


def test_thickness_polyline_exact():
    """The thickness definition is exactly r_o - r_i on concentric circles (no FE)."""
    from organoid.fem.observables import _distance_to_polyline
    t = np.linspace(0, np.pi, 41)
    inner = 0.9 * np.c_[np.cos(t), np.sin(t)]
    poly = np.vstack([inner, inner[::-1] * [1, -1], inner[:1]])
    for k in (0, 7, 40):
        p = 1.3 * np.array([np.cos(t[k]), np.sin(t[k])])
        assert abs(_distance_to_polyline(p, poly) - 0.4) < 1e-14
