"""The generic stability layer (organoid.numerics.stability.Stability) on a problem with a known
spectrum: the energy Pi(u) = 1/2 int |grad u|^2 - s/2 int u^2 on the unit square with u = 0
on the boundary.  Its Hessian pencil H x = lambda M x (M the L2 mass) has the eigenvalues
lambda_jk = (j^2 + k^2) pi^2 - s, j, k >= 1 (separation of variables), so

  * the smallest eigenvalues are 2 pi^2 - s, 5 pi^2 - s (twice), 8 pi^2 - s;
  * the inertia counts the modes with (j^2 + k^2) pi^2 < s: 3 for s = 6 pi^2
    ((1,1), (1,2), (2,1)).

Nothing in Stability knows this energy: it gets the form, the Function and the conditions.
"""
import math

import numpy as np
import pytest

pytestmark = pytest.mark.fem


def _toy(s_value, n=16):
    import dolfinx.fem as fem
    import dolfinx.mesh as dm
    import ufl

    from organoid.fem import compat
    from organoid.numerics.stability import Stability

    mesh = dm.create_unit_square(compat.MPI.COMM_WORLD, n, n)
    V = compat.scalar_space(mesh, "Lagrange", 2)
    u = fem.Function(V)
    s = compat.constant(mesh, s_value)
    Pi = (0.5 * ufl.inner(ufl.grad(u), ufl.grad(u)) - 0.5 * s * u * u) * ufl.dx
    facets = dm.locate_entities_boundary(mesh, 1, lambda x: np.full(x.shape[1], True))
    zero = fem.Function(V)
    bc = fem.dirichletbc(zero, fem.locate_dofs_topological(V, 1, facets))
    mass = ufl.TrialFunction(V) * ufl.TestFunction(V) * ufl.dx
    return Stability(Pi, u, [bc], mass, n_constrained=0, label=lambda: s_value)


def test_known_spectrum():
    st = _toy(0.0)
    spec = st.spectrum(nev=4, target=0.0)
    lam = [p.eigenvalue for p in spec.pairs[:4]]
    exact = np.array([2, 5, 5, 8]) * math.pi**2
    # P2 on 16 x 16: relative error O((k h)^4), 2.3e-4 for 8 pi^2; conforming Ritz values
    # are upper bounds (min-max principle)
    assert np.allclose(lam, exact, rtol=5e-4), lam
    assert np.all(np.array(lam) >= exact * (1 - 1e-12))
    st.destroy()


def test_shift_moves_spectrum_and_inertia_counts_negative_modes():
    s = 6 * math.pi**2
    st = _toy(s)
    spec = st.spectrum(nev=4, target=-30.0)
    lam = sorted(p.eigenvalue for p in spec.pairs[:4])
    exact = np.array([2, 5, 5, 8]) * math.pi**2 - s
    assert np.allclose(lam, exact, rtol=1e-3, atol=1e-2), lam
    ine = st.inertia()
    assert ine.unstable == 3 and ine.zero == 0 and not ine.stable
    st.destroy()


def test_eigen_solver_failure_is_named():
    """One iteration cannot converge 4 pairs: EigenSolveError with SLEPc's reason name."""
    from organoid.numerics.stability import EigenSolveError
    st = _toy(0.0)
    st.petsc_options = {"organoid_eps_eps_max_it": "1", "organoid_eps_eps_ncv": "5"}
    with pytest.raises(EigenSolveError) as e:
        st.spectrum(nev=4, target=0.0)
    assert "DIVERGED" in e.value.reason or e.value.converged < 4
    st.destroy()
