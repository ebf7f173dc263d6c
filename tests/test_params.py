"""organoid.params: validation, physical conversion, presets (Sections 2.1, 4.2, 4.4, App. B)."""
import math

import pytest

from organoid.params import (ParameterError, Params, PhysicalParams, check_growth, check_mode,
                             from_physical, lis1, wild_type, young_laplace_gamma)


@pytest.mark.parametrize("kw", [dict(alpha_R=0.0), dict(alpha_R=1.0), dict(alpha_R=-0.1),
                                dict(alpha_R=0.9, alpha_gamma=-1e-3),
                                dict(alpha_R=0.9, alpha_k=-1.0),
                                dict(alpha_R=float("nan")), dict(alpha_R=0.9, alpha_gamma=math.inf),
                                dict(alpha_R="abc")])
def test_invalid_params_raise(kw):
    with pytest.raises(ParameterError):
        Params(**kw)


def test_growth_and_mode_validation():
    assert check_growth(1.0) == 1.0
    for bad in (0.99, float("nan"), "x"):
        with pytest.raises(ParameterError):
            check_growth(bad)
    assert check_mode(2) == 2
    for bad in (1, 0, 2.5, "x"):
        with pytest.raises(ParameterError):
            check_mode(bad)


def test_physical_conversion():
    # eq. par_adim: alpha_gamma = gamma/(mu R_o), alpha_R = R_i/R_o; App. B: alpha_k = k_s R_o/mu
    p = from_physical(mu=900.0, gamma=0.1, R_o=4e-4, R_i=3.6e-4, k_s=2.0e6)
    assert p.alpha_R == pytest.approx(3.6e-4 / 4e-4)
    assert p.alpha_gamma == pytest.approx(0.1 / (900.0 * 4e-4))
    assert p.alpha_k == pytest.approx(2.0e6 * 4e-4 / 900.0)
    assert PhysicalParams(900.0, 0.1, 4e-4, 3.6e-4).capillary_length == pytest.approx(0.1 / 900)
    with pytest.raises(ParameterError):
        from_physical(mu=900.0, gamma=0.1, R_o=4e-4, R_i=5e-4)
    with pytest.raises(ParameterError):
        from_physical(mu=-1.0, gamma=0.1, R_o=4e-4, R_i=3e-4)


def test_young_laplace_estimate():
    # Section 2.1: R ~ 400 um and p ~ 500 Pa give gamma ~ 0.1 N/m
    assert young_laplace_gamma(500.0, 400e-6) == pytest.approx(0.1)


def test_presets_match_section_4_4():
    # "alpha_gamma ranges between 0.25 for the wild-type organoids and 0.75 for LIS1"
    assert wild_type().alpha_gamma == pytest.approx(0.1 / (900 * 400e-6))
    assert 0.2 < wild_type().alpha_gamma < 0.3
    assert lis1().alpha_gamma == pytest.approx(0.75, abs=0.01)
    assert wild_type().alpha_R == lis1().alpha_R == 0.9
