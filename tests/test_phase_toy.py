"""The phase condition of the pseudo-arclength continuation (organoid.numerics.arclength,
"Phase condition") on a toy with a rotation invariance, exact and broken.

Toy: w = (w1, w2), P1 on 8 cells of the unit interval, natural BCs,

    Pi = int 1/2 |w'|^2 + 1/4 |w|^4 - lam/2 |w|^2 + eps/2 w1^2 dx.

For eps = 0 every rotation of w is a symmetry: the uniform states w = r (cos phi, sin phi)
with r^2 = lam are equilibria for every phi, and J has the null vector psi = (-w2, w1) at
each (the bordered system without a phase condition is singular).  With the phase
condition ell.w = ell.w0, ell the vector of (psi0, v) at the start phi0, the path keeps
phi = phi0.  For a uniform w the residual is m (x) f with m_i = int v_i dx and
f = (|w|^2 - lam) w + eps w1 e1, and ell = m (x) psi0, so R + mu ell = 0 and the phase
condition give phi = phi0, r^2 = lam - eps cos^2 phi0 and mu = eps r cos phi0 sin phi0 / r0:
the force |mu ell| = eps r |cos phi0 sin phi0| |m| holds the phase against the broken
invariance (the equilibria of eps > 0 have phi = 0 or pi/2).
"""
import math

import numpy as np
import pytest

pytestmark = [pytest.mark.fem, pytest.mark.mpi]

PHI0 = 0.7


def _toy(comm, eps: float, lam0: float = 1.0):
    """(problem pieces, ell, observe) for the toy from its uniform state at lam0, phase PHI0:
    observe() -> (mean w1, mean w2, max deviation from uniform)."""
    import dolfinx
    import dolfinx.fem as fem
    import ufl
    from organoid.fem import compat
    mesh = dolfinx.mesh.create_unit_interval(comm, 8)
    V = fem.VectorFunctionSpace(mesh, ("CG", 1), dim=2)
    w = fem.Function(V)
    r = math.sqrt(lam0 - eps * math.cos(PHI0) ** 2)
    w.x.array.reshape(-1, 2)[:] = [r * math.cos(PHI0), r * math.sin(PHI0)]
    lam = fem.Constant(mesh, lam0)
    lv = ufl.variable(lam)
    dx = ufl.dx(metadata={"quadrature_degree": 4})
    ww = ufl.inner(w, w)
    energy = (0.5 * ufl.inner(w.dx(0), w.dx(0)) + ww ** 2 / 4 - lv / 2 * ww
              + eps / 2 * w[0] ** 2) * dx
    psi = ufl.as_vector([-w[1], w[0]])
    ell = fem.petsc.assemble_vector(fem.form(ufl.inner(psi, ufl.TestFunction(V)) * dx))
    ell.ghostUpdate(addv=compat.PETSc.InsertMode.ADD, mode=compat.PETSc.ScatterMode.REVERSE)
    means = [fem.form(w[i] * dx) for i in (0, 1)]

    def observe():
        c = [comm.allreduce(fem.assemble_scalar(f)) for f in means]
        arr = w.x.array.reshape(-1, 2)
        dev = comm.allreduce(float(np.abs(arr - c).max()) if arr.size else 0.0,
                             op=compat.MPI.MAX)
        return c[0], c[1], dev

    m = fem.petsc.assemble_vector(fem.form(ufl.TestFunction(
        fem.FunctionSpace(mesh, ("CG", 1))) * dx))
    m.ghostUpdate(addv=compat.PETSc.InsertMode.ADD, mode=compat.PETSc.ScatterMode.REVERSE)
    return (energy, w, lam, lv), ell, observe, m.norm(), r


def _follow(comm, eps):
    from organoid.numerics import arclength as al
    (energy, w, lam, lv), ell, observe, m_norm, r0 = _toy(comm, eps)
    pb = al.ArclengthProblem(energy, w, lam, lv, [], lam_weight=18.0, phase=ell)
    seen = []
    res = al.pseudo_arclength(
        pb, al.ArclengthOptions(ds=0.3, ds_max=1.0, lam_max=2.0, max_turn=None),
        monitors=[lambda st: seen.append((st.lam, *observe(), pb.phase_force()))])
    return pb, res, seen, m_norm, r0


def test_the_phase_is_held_on_an_orbit_of_equilibria():
    """eps = 0: the path runs along r^2 = lam at the start's phase, with no force."""
    from mpi4py import MPI

    from organoid.numerics import arclength as al
    pb, res, seen, _, _ = _follow(MPI.COMM_WORLD, 0.0)
    assert res.status == al.LAM_BOUND and len(seen) >= 3
    assert seen[-1][0] > 2.0
    for lam, c1, c2, dev, force in seen:
        assert dev < 1e-10
        assert c1 ** 2 + c2 ** 2 == pytest.approx(lam, rel=1e-9)
        assert math.atan2(c2, c1) == pytest.approx(PHI0, abs=1e-9)
        assert force < 1e-9
    pb.destroy()


def test_a_broken_invariance_shows_as_the_force_holding_the_phase():
    """eps = 0.01: phi stays phi0, r^2 = lam - eps cos^2 phi0, and phase_force is
    eps r |cos phi0 sin phi0| |m| (module docstring)."""
    from mpi4py import MPI

    from organoid.numerics import arclength as al
    eps = 0.01
    pb, res, seen, m_norm, _ = _follow(MPI.COMM_WORLD, eps)
    assert res.status == al.LAM_BOUND and len(seen) >= 3
    c, s = math.cos(PHI0), math.sin(PHI0)
    for lam, c1, c2, dev, force in seen:
        assert dev < 1e-10
        r2 = c1 ** 2 + c2 ** 2
        assert r2 == pytest.approx(lam - eps * c ** 2, rel=1e-9)
        assert math.atan2(c2, c1) == pytest.approx(PHI0, abs=1e-9)
        assert force == pytest.approx(eps * math.sqrt(r2) * abs(c * s) * m_norm, rel=1e-6)
    pb.destroy()


def test_a_phase_condition_is_refused_with_a_switch_and_when_it_fixes_nothing():
    from mpi4py import MPI

    from organoid.numerics import arclength as al
    from organoid.numerics.continuation import PseudoArclength
    (energy, w, lam, lv), ell, _, _, _ = _toy(MPI.COMM_WORLD, 0.0)
    with pytest.raises(ValueError, match="not with a switch"):
        PseudoArclength(phase=ell, switch=(ell, 1e-3))
    ell.set(0.0)
    with pytest.raises(ValueError, match="fixes nothing"):
        al.ArclengthProblem(energy, w, lam, lv, [], phase=ell)
