"""organoid.infer: intervals of alpha_gamma where m_cr equals the fold count, checked against
independent critical_threshold calls at their midpoints and just outside their ends."""
import argparse
import json

import pytest

from organoid.commands import infer as infer_cmd
from organoid.commands.common import UsageError
from organoid.infer import folds_to_mode, infer_folds
from organoid.params import ParameterError
from organoid.stroh import critical_threshold

RANGE = (0.0, 1.5)   # contains both m = 5 ranges of alpha_R = 0.9 (m_cr 7 -> 4 -> 5 -> 22)


@pytest.fixture(scope="module")
def five_at_09():
    return infer_folds(5, 0.9, alpha_gamma_range=RANGE, scan_step=0.1)


def test_two_separate_intervals_for_m5_at_alpha_R_09(five_at_09):
    res = five_at_09
    assert res.m == 5 and len(res.intervals) == 2
    (a1, b1), (a2, b2) = (iv.alpha_gamma for iv in res.intervals)
    assert a1 < b1 < a2 < b2
    for iv in res.intervals:
        assert iv.regime == "surface" and iv.clipped == (False, False)
        assert 1 < iv.g_cr[0] <= iv.g_cr[1] < 4
    d = res.as_dict()
    assert d["folds"] == 5 and d["m"] == 5
    assert set(d["intervals"][0]) >= {"alpha_gamma", "g_cr", "regime"}
    json.dumps(d)


def test_agrees_with_critical_threshold_inside_and_just_outside(five_at_09):
    for iv in five_at_09.intervals:
        lo, hi = iv.alpha_gamma
        assert critical_threshold(0.9, 0.5 * (lo + hi)).m_cr == 5
        th_lo = critical_threshold(0.9, lo)
        assert th_lo.m_cr == 5 and iv.g_cr[0] - 1e-7 <= th_lo.g_cr <= iv.g_cr[1] + 1e-7
        # the ends are located to 1e-4: 2e-4 outside the critical mode is another one
        assert critical_threshold(0.9, lo - 2e-4).m_cr != 5
        assert critical_threshold(0.9, hi + 2e-4).m_cr != 5


def test_si_ranges_and_clipping():
    # R_i/R_o = 0.9; m = 7 is critical from alpha_gamma = 0 (clipped at the range start)
    res = infer_folds(7, R_o=400e-6, R_i=360e-6, mu=900.0, alpha_gamma_range=(0.0, 0.3),
                      scan_step=0.1)
    iv = res.intervals[0]
    assert iv.clipped[0] and iv.alpha_gamma[0] == 0.0
    assert iv.gamma_SI == pytest.approx((0.0, iv.alpha_gamma[1] * 900.0 * 400e-6))
    res = infer_folds(7, R_o=400e-6, R_i=360e-6, gamma=0.1, alpha_gamma_range=(0.0, 0.3),
                      scan_step=0.1)
    mu = res.intervals[0].as_dict()["mu_SI"]
    assert mu[1] is None  # alpha_gamma = 0: any mu
    assert mu[0] == pytest.approx(0.1 / (res.intervals[0].alpha_gamma[1] * 400e-6))


def test_no_interval_is_reported_with_a_note():
    res = infer_folds(2, 0.9, alpha_gamma_range=(0.0, 0.2), scan_step=0.1)
    assert res.intervals == () and "does not occur" in res.notes[0]


@pytest.mark.parametrize("kw", [dict(folds=1, alpha_R=0.9), dict(folds=2.5, alpha_R=0.9),
                                dict(folds=5), dict(folds=5, alpha_R=0.9, R_o=1e-3, R_i=9e-4),
                                dict(folds=5, alpha_R=0.9, mu=900.0),
                                dict(folds=5, R_o=1e-3, R_i=2e-3),
                                dict(folds=5, R_o=1e-3, R_i=9e-4, mu=900.0, gamma=0.1),
                                dict(folds=5, alpha_R=0.9, alpha_gamma_range=(1.0, 0.5))])
def test_bad_input(kw):
    with pytest.raises(ParameterError):
        infer_folds(**kw)


def test_folds_are_the_wavenumber():
    assert folds_to_mode(12) == 12


def _parser():
    p = argparse.ArgumentParser(description="infer")
    infer_cmd.add_arguments(p)
    return p


def test_command(capsys):
    h = " ".join(_parser().format_help().split())
    assert "m = folds" in h and "cos(m Theta)" in h
    for bad in (["--folds", "5", "--alpha-R", "0.9", "--R-o", "1e-3"],
                ["--folds", "5"], ["--folds", "5", "--alpha-R", "0.9", "--mu", "900"],
                ["--folds", "5", "--R-o", "1e-3"]):
        with pytest.raises((UsageError, ParameterError)):
            infer_cmd.run(_parser().parse_args(bad))
    with pytest.raises(SystemExit):  # --mu and --gamma are mutually exclusive (argparse)
        _parser().parse_args(["--folds", "5", "--alpha-R", "0.9", "--mu", "1", "--gamma", "1"])
    args = _parser().parse_args(["--folds", "7", "--alpha-R", "0.9", "--alpha-gamma-to", "0.2",
                                 "--scan-step", "0.1", "--json"])
    assert infer_cmd.run(args) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["m"] == 7 and d["intervals"][0]["alpha_gamma"][0] == 0.0
