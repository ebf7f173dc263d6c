"""The spherical Stroh blocks against the incremental equations written in Cartesian
components (sympy): div chi = 0 with chi = a Gamma B + p Gamma^T + d (B : Gamma) B - dp I,
B = b_r e_r e_r + b_t (I - e_r e_r), for a poloidal field u = U P_l e_r + V P_l' e_theta
(incompressible) and arbitrary radial profiles of b_r, b_t, p, a, d."""
import numpy as np
import pytest

sp = pytest.importorskip("sympy")

from organoid.sphere_stroh import sphere_blocks, surface_impedance  # noqa: E402


def _cartesian_residual(l, point):
    x, y, z = sp.symbols("x y z", real=True)
    X = sp.Matrix([x, y, z])
    r = sp.sqrt(x * x + y * y + z * z)
    rho = sp.sqrt(x * x + y * y)
    c, s = z / r, rho / r
    t = sp.Symbol("t")
    Pl = sp.legendre(l, t)
    P = Pl.subs(t, c)
    dP = -s * sp.diff(Pl, t).subs(t, c)           # dP/dtheta
    e_r = X / r
    e_t = sp.Matrix([x * z / (r * rho), y * z / (r * rho), -rho / r])
    L = l * (l + 1)
    rs = sp.Symbol("rs", positive=True)
    Ur = rs + sp.Rational(3, 10) * rs ** 2 - sp.Rational(1, 5) * rs ** 3
    Vr = (rs * sp.diff(Ur, rs) + 2 * Ur) / L      # r U' = -2 U + L V
    prof = {"b_r": 1.7 + 0.4 * rs, "b_t": 0.6 - 0.1 * rs ** 2, "p": 0.3 + 0.5 * rs,
            "a": 1.3 - 0.2 * rs, "d": 0.4 + 0.3 * rs ** 2, "Q": 0.7 * rs - 0.2}
    f = {k: v.subs(rs, r) for k, v in prof.items()}
    u = Ur.subs(rs, r) * P * e_r + Vr.subs(rs, r) * dP * e_t
    G = u.jacobian(X)
    B = f["b_t"] * sp.eye(3) + (f["b_r"] - f["b_t"]) * e_r * e_r.T
    BG = sum(B[i, j] * G[i, j] for i in range(3) for j in range(3))
    chi = f["a"] * G * B + f["p"] * G.T + f["d"] * BG * B - f["Q"] * P * sp.eye(3)
    div = sp.Matrix([sum(sp.diff(chi[i, j], X[j]) for j in range(3)) for i in range(3)])
    sub = dict(zip((x, y, z), point))
    num = lambda e: float(sp.N(e.subs(sub), 30))  # noqa: E731
    # tractions on r = const and the residuals, in the spherical basis
    tr_r = num((e_r.T * chi * e_r)[0] / P)
    tr_t = num((e_t.T * chi * e_r)[0] / dP)
    res_r = num((e_r.T * div)[0] / P)
    res_t = num((e_t.T * div)[0] / dP)
    tr = (e_r.T * chi * e_r)[0] / P, (e_t.T * chi * e_r)[0] / dP
    # d/d log r of the traction profiles along the ray through the point
    lam_ = sp.Symbol("lam_", positive=True)
    ray = {x: lam_ * point[0], y: lam_ * point[1], z: lam_ * point[2]}
    dS = num(sp.diff((r * tr[0]).subs(ray), lam_).subs(lam_, 1))
    dT = num(sp.diff((r * tr[1]).subs(ray), lam_).subs(lam_, 1))
    R = float(np.sqrt(np.sum(np.square(point))))
    vals = {k: float(v.subs(rs, R)) for k, v in prof.items()}
    U, V = float(Ur.subs(rs, R)), float(Vr.subs(rs, R))
    dU, dV = float((rs * sp.diff(Ur, rs)).subs(rs, R)), float((rs * sp.diff(Vr, rs)).subs(rs, R))
    return dict(res=(res_r, res_t), eta=np.array([U, V, R * tr_r, R * tr_t]),
                deta=np.array([dU, dV, dS, dT]), vals=vals, r=R)


@pytest.mark.slow  # ~2 min per degree: sympy differentiates the full Cartesian field
@pytest.mark.parametrize("l", [2, 3])
def test_blocks_reproduce_the_cartesian_equations(l):
    # the profiles are arbitrary, so the field is in equilibrium only if the residuals
    # vanish; the blocks must give d eta / d log r of the field whenever they do.  Write
    # the field's d eta/dt = N eta + (residual terms): the rows of U, V are kinematic
    # (exact for any field); the traction rows differ from N eta by r^2 times the residuals.
    pt = (0.31, 0.22, 0.47)
    out = _cartesian_residual(l, pt)
    v = out["vals"]
    N = sphere_blocks(l, v["b_r"], v["b_t"], v["p"], v["a"], v["d"])
    pred = N @ out["eta"]
    r = out["r"]
    res_r, res_t = out["res"]
    # d(r s_rr)/dt = r s_rr + r^2 s_rr' and the radial residual r^2 (div chi)_r enters
    # additively, likewise for s_rt
    np.testing.assert_allclose(pred[:2], out["deta"][:2], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(pred[2] + r * r * res_r, out["deta"][2], rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(pred[3] + r * r * res_t, out["deta"][3], rtol=1e-10, atol=1e-10)


def test_surface_impedance_of_a_translation_vanishes_and_is_symmetric():
    # l = 1, U = V: a rigid translation changes neither area nor curvature
    Z = surface_impedance(1, 0.7, 1.3)
    assert np.allclose(Z @ [1.0, 1.0], 0.0, atol=1e-15)
    # in (U, sqrt(L) V) and (r s_rr, sqrt(L) r s_rt) it is the symmetric Hessian of the area
    for l in (2, 5, 11):
        L = l * (l + 1)
        D = np.diag([1.0, np.sqrt(L)])
        Zh = D @ surface_impedance(l, 0.7, 1.3) @ np.linalg.inv(D)
        assert np.allclose(Zh, Zh.T, rtol=1e-14)
