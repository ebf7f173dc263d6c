"""The speed-ups of the stability along a branch change no result.  A short coarse branch
(switched at the FE critical point of (0.9, 0), through the onset of the neutral rotation)
is followed twice: as the package does it (eigenpairs only where needed, warm-started
LDL^T shift-and-invert, one inertia per state for the events and the rows, event location
without trial tangents), and with every speed-up off (eigenpairs at every state, LU
shift-and-invert, cold starts, a tangent at every trial of an event location).  The path,
the stability of every state in both sectors, the events and the eigenpairs where both
runs have them agree."""
import math

import numpy as np
import pytest
from _helpers import eigenpair_references, row_counts

pytestmark = pytest.mark.fem

STOP_DELTA_R = 0.03


def _run(eigenpairs, petsc=None):
    from organoid.drivers.config import (ContinuationConfig, MeshConfig, OutputConfig,
                                         PostbuckleConfig, SolverConfig, StudyConfig)
    from organoid.drivers.postbuckle import postbuckle
    from organoid.params import Params
    return postbuckle(PostbuckleConfig(
        params=Params(0.9, 0.0), g_max=2.0, mesh=MeshConfig(resolution="coarse"),
        solver=SolverConfig(petsc_options=petsc),
        continuation=ContinuationConfig(method="arclength", switch=True,
                                        stop_delta_r=STOP_DELTA_R, max_steps=60),
        study=StudyConfig(eigenpairs=eigenpairs),
        output=OutputConfig(xdmf_every=-1, progress=False)))


@pytest.fixture(scope="module")
def runs():
    import organoid.drivers.branch as branch
    from organoid.numerics.stability import Stability
    fast = _run("needed")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Stability, "warm_start", False)
        mp.setattr(branch, "_state_only", lambda f: f)
        plain = _run("every", {"organoid_eps_st_pc_type": "lu",
                              "organoid_eps_st_pc_factor_mat_solver_type": "mumps"})
    return fast, plain


def test_same_path_and_stability(runs):
    fast, plain = runs
    assert fast.ok and plain.ok
    assert len(fast.observables) == len(plain.observables) >= 10
    np.testing.assert_allclose(fast.column("g"), plain.column("g"), rtol=0, atol=1e-10)
    np.testing.assert_allclose(fast.column("delta_r"), plain.column("delta_r"), rtol=0,
                               atol=1e-10)
    for name in ("stable", "negative_directions", "negative_directions_antisymmetric",
                 "neutral_directions"):
        assert [s[name] for s in fast.stability] == [s[name] for s in plain.stability], name
    # the branch is not trivial: the rotation's neutral direction appears on it
    assert any(s["neutral_directions"] == 1 for s in fast.stability)


def test_eigenpairs_where_needed(runs):
    fast, plain = runs
    solved = [s["eigen_solved"] for s in fast.stability]
    assert all(s["eigen_solved"] == 1 for s in plain.stability)
    # the critical state and the first state off it carry theirs (how the branch starts)
    assert solved[0] == solved[1] == 1 and sum(solved) < len(solved)
    rows = fast.stability
    refs = [None] + eigenpair_references(fast)
    for a, ref in zip(rows, refs):
        if ref is not None and row_counts(a) != ref:
            # the inertia changed since the last state with eigenpairs: solved here
            assert a["eigen_solved"] == 1
    # a change of the inertia whose located event state carries the eigenpairs (and the
    # same inertia): not solved again at the row after it
    assert any(row_counts(a) != row_counts(p) and a["eigen_solved"] == 0
               for p, a in zip(rows, rows[1:]))
    for a, b in zip(rows, plain.stability):
        if a["eigen_solved"] == 1:
            # LDL^T against LU: round-off up to ~1e-8 at the singular critical state
            assert a["lambda_min"] == pytest.approx(b["lambda_min"], rel=1e-6, abs=2e-8)
            assert a["m_lambda_min"] == b["m_lambda_min"]
            assert a["eigen_check"] == b["eigen_check"] == 1
        else:
            assert math.isnan(a["lambda_min"]) and a["eigen_check"] == ""


def test_same_events(runs):
    from organoid.drivers.branch import STRETCH_EVENTS
    fast, plain = runs
    ef, ep = fast.info["events"], plain.info["events"]
    assert [e["type"] for e in ef] == [e["type"] for e in ep]
    assert ef, "the branch has events"
    for a, b in zip(ef, ep):
        assert a["g"] == pytest.approx(b["g"], abs=1e-8)
        assert a.get("sector") == b.get("sector")
        assert a["negative_directions"] == b["negative_directions"]
        if a["type"] in STRETCH_EVENTS and math.isnan(a["lambda_min"]):
            # a furrow-stretch threshold carries its inertia only, where it has not changed
            assert a["eigen_check"] == ""
            continue
        # an eigenvalue crossing's or a fold's state carries its eigenpairs in both runs
        assert a["lambda_min"] == pytest.approx(b["lambda_min"], rel=1e-6, abs=2e-8)
        assert a["m_lambda_min"] == b["m_lambda_min"]
