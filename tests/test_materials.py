"""organoid.materials: derivatives, normalisation, validation, growth laws (no DOLFINx)."""
import math

import numpy as np
import pytest

from organoid.base import BaseState
from organoid.materials import (GROWTH_LAWS, MATERIALS, CustomMaterial, Gent, IsotropicGrowth,
                                NeoHookean, RadialGrowth, TangentialGrowth, Yeoh, exp,
                                make_growth, make_material)
from organoid.params import ParameterError, Params
from organoid.tissue import Tissue

SHIPPED = [NeoHookean(), Gent(3.0), Gent(10.0), Gent(1e6), Yeoh(0.05), Yeoh(0.05, 0.01),
           Yeoh(-0.2, 0.1)]


def fung(b=2.0):
    """A user material defined by W alone (Fung-type), exact derivatives known."""
    return CustomMaterial(lambda I1: (exp(b * (I1 - 2)) - 1) / (2 * b), name="fung", b=b)


@pytest.mark.parametrize("mat", SHIPPED, ids=lambda m: m.describe())
def test_normalised_to_unit_shear_modulus(mat):
    assert float(mat.W(np.array(2.0))) == pytest.approx(0.0, abs=1e-15)
    assert float(mat.W1(2.0)) == pytest.approx(0.5, rel=1e-14)
    mat.check_normalisation()


@pytest.mark.parametrize("mat", SHIPPED, ids=lambda m: m.describe())
def test_exact_derivatives_match_numerical_ones(mat):
    """Shipped W1/W11 formulas against the complex-step machinery applied to W alone."""
    top = min(mat.I1_max - 0.2 * (mat.I1_max - 2), 8.0) if math.isfinite(mat.I1_max) else 8.0
    I1 = np.linspace(2.0, top, 23)
    np.testing.assert_allclose(mat.W1_numeric(I1), mat.W1(I1), rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(mat.W11_numeric(I1), mat.W11(I1), rtol=1e-9, atol=1e-11)


def test_user_material_gets_derivatives_from_W_alone():
    b = 2.0
    f = fung(b)
    I1 = np.linspace(2.0, 6.0, 17)
    np.testing.assert_allclose(f.W1(I1), 0.5 * np.exp(b * (I1 - 2)), rtol=1e-13)
    np.testing.assert_allclose(f.W11(I1), 0.5 * b * np.exp(b * (I1 - 2)), rtol=1e-10)
    assert f.as_dict() == {"name": "fung", "b": 2.0}


def test_gent_tends_to_neo_hookean():
    I1 = np.linspace(2.0, 5.0, 7)
    for J in (1e4, 1e6):
        np.testing.assert_allclose(Gent(J).W1(I1), NeoHookean().W1(I1), rtol=10.0 / J)
        np.testing.assert_allclose(Gent(J).W(I1), NeoHookean().W(I1), rtol=10.0 / J)


def test_yeoh_stability_condition_agrees_with_numerical_check():
    """Accepted coefficients are strongly elliptic on a long range of I1 (numerical test of
    W1 > 0, W1 + 2 (I1 - 2) W11 > 0); the boundary c2 = -sqrt(5 c3 / 6) is sharp."""
    for c2, c3 in [(0.0, 0.0), (0.05, 0.0), (-0.2, 0.1), (0.3, 0.02)]:
        assert Yeoh(c2, c3).stability_limit(200.0) == math.inf
    c3 = 0.1
    edge = -math.sqrt(5 * c3 / 6)
    assert Yeoh(edge * (1 - 1e-6), c3).stability_limit(200.0) == math.inf
    with pytest.raises(ParameterError, match="strong ellipticity"):
        Yeoh(edge * (1 + 1e-6), c3)


@pytest.mark.parametrize("make, match", [
    (lambda: Gent(0.0), "J_m"), (lambda: Gent(-1.0), "J_m"), (lambda: Gent(float("nan")), "J_m"),
    (lambda: Gent("x"), "J_m"),
    (lambda: Yeoh(-0.1), "strong ellipticity"), (lambda: Yeoh(0.1, -0.01), "strong ellipticity"),
    (lambda: Yeoh(float("inf")), "c2"),
    (lambda: make_material("mooney"), "unknown material"),
    (lambda: make_material("gent", c2=1.0), "takes the parameters"),
    (lambda: make_growth("volumetric"), "unknown growth law"),
    (lambda: CustomMaterial(lambda I1: I1 - 2), "normalised"),
])
def test_validation_errors_are_one_clear_sentence(make, match):
    with pytest.raises(ParameterError, match=match) as err:
        make()
    msg = str(err.value)
    assert "\n" not in msg and msg.count(". ") == 0


def test_base_state_beyond_the_material_range_is_rejected():
    # isotropic growth: I1 at the interface is g^2 + g^-2, Gent J_m = 3 locks up at
    # (g - 1/g)^2 = 3
    g_lock = (math.sqrt(3) + math.sqrt(7)) / 2
    BaseState(Params(0.9, 0.5), 0.99 * g_lock, tissue=Tissue(Gent(3.0)))
    with pytest.raises(ParameterError, match="locks up"):
        BaseState(Params(0.9, 0.5), 1.01 * g_lock, tissue=Tissue(Gent(3.0)))
    soft = CustomMaterial(lambda I1: (1 - exp(-0.5 * (I1 - 2))), name="softening")
    with pytest.raises(ParameterError, match="strong ellipticity"):
        BaseState(Params(0.9), 2.5, tissue=Tissue(soft))   # W1 + 2 x W11 < 0 beyond I1 = 3


def test_tables_and_factories():
    assert set(MATERIALS) == {"neo-hookean", "gent", "yeoh"}
    assert make_material("gent", J_m=10) == Gent(10.0)
    assert make_material("yeoh", c2=0.1).as_dict() == {"name": "yeoh", "c2": 0.1, "c3": 0.0}
    assert make_material().neo_hookean and not Gent(1e6).neo_hookean
    assert set(GROWTH_LAWS) == {"isotropic", "tangential", "radial"}
    assert isinstance(make_growth("radial"), RadialGrowth)


@pytest.mark.parametrize("law, expect", [(IsotropicGrowth(), (1.7, 1.7)),
                                         (TangentialGrowth(), (1.0, 1.7)),
                                         (RadialGrowth(), (1.7, 1.0))])
def test_growth_stretches(law, expect):
    assert tuple(float(x) for x in law.stretches(1.7)) == expect
    gR, gT = law.stretches(np.array([1.0, 2.0]))
    assert np.shape(gR) == np.shape(gT) == (2,)


def test_energy_works_in_ufl():
    ufl = pytest.importorskip("ufl")
    F = ufl.as_matrix([[1.2, 0.1], [0.0, 0.9]])
    G = ufl.as_matrix([[1.1, 0.0], [0.0, 1.0]])
    for mat in (Gent(3.0), Yeoh(0.05, 0.01), fung()):
        e = mat.strain_energy(F, G)
        assert isinstance(e, ufl.core.expr.Expr)
