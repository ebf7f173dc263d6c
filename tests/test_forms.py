"""organoid.numerics.forms: the exact load derivative of a UFL form (ufl.diff of every integrand
with respect to lam_var = ufl.variable(lam)), against derivatives worked out by hand."""
import math

import pytest

pytestmark = [pytest.mark.fem, pytest.mark.mpi]


@pytest.fixture(scope="module")
def setting():
    import dolfinx
    import dolfinx.fem as fem
    import ufl
    from mpi4py import MPI
    mesh = dolfinx.mesh.create_unit_interval(MPI.COMM_WORLD, 6)
    V = fem.FunctionSpace(mesh, ("CG", 1))
    w = fem.Function(V)
    w.interpolate(lambda x: 0.3 + 0.5 * x[0])
    lam = fem.Constant(mesh, 2.0)
    return mesh, V, w, lam, ufl.variable(lam)


def _scalar(form):
    import dolfinx.fem as fem
    from mpi4py import MPI
    return MPI.COMM_WORLD.allreduce(fem.assemble_scalar(fem.form(form)), op=MPI.SUM)


def test_scalar_parameter_derivative(setting):
    import ufl
    from organoid.numerics.forms import parameter_derivative
    mesh, V, w, lam, lv = setting
    dx = ufl.dx(metadata={"quadrature_degree": 6})
    Pi = (lv ** 2 * w ** 2 / 2 + ufl.sin(lv) * w) * dx + ufl.exp(lv) * w * ufl.ds
    # by hand: dPi/dlam = int lam w^2 + cos(lam) w dx + exp(lam) (w(0) + w(1));
    # w = 0.3 + 0.5 x: int w^2 = int_0^1 (0.3 + 0.5x)^2 = 0.09 + 0.15 + 0.25/3, int w = 0.55
    l = 2.0
    expected = l * (0.09 + 0.15 + 0.25 / 3) + math.cos(l) * 0.55 + math.exp(l) * (0.3 + 0.8)
    assert _scalar(parameter_derivative(Pi, lv)) == pytest.approx(expected, rel=1e-12)
    # the measures and their metadata are kept
    d = parameter_derivative(Pi, lv)
    assert sorted(i.integral_type() for i in d.integrals()) == ["cell", "exterior_facet"]
    assert d.integrals_by_type("cell")[0].metadata()["quadrature_degree"] == 6


def test_residual_parameter_derivative_and_zero(setting):
    import dolfinx.fem as fem
    import dolfinx.fem.petsc as fem_petsc
    import ufl
    from organoid.numerics.forms import is_zero, parameter_derivative, variations
    mesh, V, w, lam, lv = setting
    Pi = (0.5 * w.dx(0) ** 2 + lv ** 3 * w ** 4 / 12 - ufl.cos(lv) * w) * ufl.dx
    R, J = variations(Pi, w)
    v = ufl.TestFunction(V)
    # by hand: R = int w' v' + lam^3 w^3/3 v - cos(lam) v, so dR/dlam = int lam^2 w^3 v + sin(lam) v
    ref = (lam ** 2 * w ** 3 * v + ufl.sin(lam) * v) * ufl.dx
    got = fem_petsc.assemble_vector(fem.form(parameter_derivative(R, lv)))
    exp = fem_petsc.assemble_vector(fem.form(ref))
    got.axpy(-1.0, exp)
    assert got.norm() < 1e-13 * exp.norm()
    assert exp.norm() > 0.1
    assert is_zero(parameter_derivative(J, lv)) is False
    assert is_zero(parameter_derivative(0.5 * w.dx(0) ** 2 * ufl.dx, lv))


def test_directional_variations(setting):
    import dolfinx.fem as fem
    import ufl
    from organoid.numerics.forms import directional
    mesh, V, w, lam, lv = setting
    phi = fem.Function(V)
    phi.interpolate(lambda x: 1.0 + 0.0 * x[0])
    dx = ufl.dx(metadata={"quadrature_degree": 4})
    Pi = w ** 4 / 4 * dx
    # Pi'''[phi^3] = int 6 w phi^3 = 6 * 0.55;  Pi''''[phi^4] = int 6 = 6
    assert _scalar(directional(Pi, w, phi, phi, phi)) == pytest.approx(3.3, rel=1e-12)
    assert _scalar(directional(Pi, w, phi, phi, phi, phi)) == pytest.approx(6.0, rel=1e-12)
