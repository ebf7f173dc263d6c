"""The literate demos run top to bottom (coarse mesh), as a newcomer would run them, and
compute what they say: checked on the demo's own results (its module namespace)."""
import runpy
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.fem

DEMOS = Path(__file__).resolve().parents[1] / "demos"


@pytest.fixture(scope="module")
def postbuckling_demo():
    mp = pytest.MonkeyPatch()
    mp.setenv("ORGANOID_DEMO_RESOLUTION", "coarse")
    try:
        yield runpy.run_path(str(DEMOS / "demo_postbuckling.py"), run_name="__main__")
    finally:
        mp.undo()


def test_demo_continues_past_the_stroh_threshold(postbuckling_demo):
    d = postbuckling_demo
    assert d["result"].ok and d["result"].status == "completed"
    assert d["result"].lam_reached == pytest.approx(d["g_max"], abs=1e-12)
    assert d["g_max"] > d["th"].g_cr
    assert [o.g for o in d["rows"]][-1] == pytest.approx(d["g_max"], abs=1e-12)


def test_demo_amplitude_grows_through_the_threshold(postbuckling_demo):
    d = postbuckling_demo
    g = np.array([o.g for o in d["rows"]])
    delta_r = np.array([o.delta_r for o in d["rows"]])
    assert np.all(np.diff(delta_r) > 0)
    past = g > d["th"].g_cr
    assert past.sum() >= 2
    # the onset criterion of the demo (100 x the first amplitude) is met
    assert delta_r[-1] > 100 * delta_r[0]
    # the pattern is the Stroh critical mode all along
    assert {o.m_dominant for o in d["rows"]} == {d["th"].m_cr}


def test_demo_onset_agrees_with_stroh_within_its_tolerance(postbuckling_demo):
    d = postbuckling_demo
    assert d["onset"] is not None
    assert abs(d["onset"] / d["th"].g_cr - 1) < d["ONSET_TOL"]


def test_demo_stability_checks_agree(postbuckling_demo):
    d = postbuckling_demo
    spec, ine = d["spec"], d["ine"]
    # inertia (LDL^T) and eigenvalues (SLEPc) count the same unstable directions
    assert ine.unstable == sum(p.eigenvalue < 0 for p in spec.pairs)
    # the softest direction near the threshold is the critical Stroh mode
    assert spec.smallest.m == d["th"].m_cr
    # below g_cr the state is stable
    assert d["below"]["g"] < d["th"].g_cr
    assert d["ine_below"].unstable == 0 and d["ine_below"].stable
