"""Event hygiene (organoid.drivers.branch): a fold is not also a bifurcation, a switched
branch that retraces the primary one (or its mirror image) is no secondary branch, and no
switch is made at a fold or at a subcritical onset.  Synthetic events and profiles."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from organoid.numerics.branch import Event

OBS = SimpleNamespace(delta_r=0.1, furrow_stretch=0.7)
TOL = 2e-5   # the location tolerance in s


def _ev(type_, s, index=5, located=True, bracket=()):
    return Event(type_, s, 1.8, 0.0, index, 1, located, 3, bracket)


def _info(before, after):
    return {4: {"negative_directions": before, "g": 1.79, "s": 0.9},
            5: {"negative_directions": after, "g": 1.8, "s": 1.1}}


def test_the_folds_eigenvalue_is_the_fold_at_the_event_tolerance():
    """Located 1e-5 apart in s (inside twice the tolerance 2e-5, far outside the old 1e-6):
    one fold, no bifurcation; the loss of stability is at the fold."""
    from organoid.drivers.branch import classify_events
    raw = [(_ev("fold", 1.0), OBS, {}), (_ev("eigenvalue", 1.0 + 1e-5), OBS, {})]
    out = classify_events(raw, _info(0, 1), s_tol=TOL)
    assert [e["type"] for e in out] == ["fold", "stability_lost"]
    assert out[1]["at"] == "fold"
    # a genuine bifurcation further along the same step stays one
    raw = [(_ev("fold", 1.0), OBS, {}), (_ev("eigenvalue", 1.0 + 1e-3), OBS, {})]
    out = classify_events(raw, _info(0, 2), s_tol=TOL)
    assert [e["type"] for e in out] == ["fold", "stability_lost", "bifurcation"]
    # unlocated: the fold inside its bracket
    raw = [(_ev("fold", 1.0), OBS, {}),
           (_ev("eigenvalue", 1.01, located=False, bracket=(0.99, 1.02)), OBS, {})]
    assert [e["type"] for e in classify_events(raw, _info(0, 1), s_tol=TOL)] == \
        ["fold", "stability_lost"]


def test_a_turn_back_over_the_same_states_is_a_rotation_turn():
    """A fold past which the points retrace the curve delta_r(g) of those before it (the
    full disk's path turned along the pattern's rotation) is a rotation_turn, and loses
    no stability; where the far side differs it stays a fold."""
    from organoid.drivers.branch import classify_events
    gs = [1.9, 1.85, 1.81, 1.8, 1.82, 1.86]
    info = {i: {"negative_directions": 0, "g": g, "s": float(i), "delta_r": 0.2 + g - 1.8}
            for i, g in enumerate(gs)}
    raw = [(Event("fold", 3.5, 1.8, 0.0, 4, 1, True, 3, ()), OBS, {})]
    assert [e["type"] for e in classify_events(raw, info, s_tol=TOL)] == ["rotation_turn"]
    other = {i: {**p, "delta_r": 0.2 - (p["g"] - 1.8) if i >= 4 else p["delta_r"],
                 "negative_directions": 1 if i >= 4 else 0} for i, p in info.items()}
    assert [e["type"] for e in classify_events(raw, other, s_tol=TOL)] == \
        ["fold", "stability_lost"]


def test_an_antisymmetric_eigenvalue_at_a_fold_is_a_bifurcation():
    from organoid.drivers.branch import classify_events
    raw = [(_ev("eigenvalue_antisymmetric", 1.0 + 1e-6), OBS, {}), (_ev("fold", 1.0), OBS, {})]
    out = classify_events(raw, _info(0, 1), s_tol=TOL)
    assert out[0]["type"] == "bifurcation" and out[0]["sector"] == "antisymmetric"
    assert out[1]["type"] == "stability_lost" and out[1]["at"] == "bifurcation"
    assert out[2]["type"] == "fold"


def _profiles(amp, gs, m=7, phase=0.0):
    """Free boundaries r = 1 + a(g) cos(m Theta + phase) on the half domain."""
    theta = np.linspace(0, np.pi, 85)
    out = []
    for k, g in enumerate(gs):
        r = 1 + amp(g) * np.cos(m * theta + phase) + 0.3 * (g - 1.7)
        out.append((g, float(k), theta, np.stack([r * np.cos(theta), r * np.sin(theta)], 1)))
    return out


def test_a_switched_branch_on_the_primary_or_its_mirror_is_rejected():
    from organoid.drivers.branch import classify_switch
    gs = np.linspace(1.70, 1.80, 21)
    primary = _profiles(lambda g: 0.05 + 0.5 * (g - 1.7), gs)
    start = _profiles(lambda g: 0.05 + 0.5 * (g - 1.7), [1.75])[0]
    on_primary = _profiles(lambda g: 0.05 + 0.5 * (g - 1.7), [1.751, 1.752, 1.753])
    kind, d = classify_switch(start, on_primary, primary)
    assert kind == "primary" and d["to_primary"] < 1e-3 * d["from_start"]
    # m = 7 is odd: the mirror image Theta -> pi - Theta flips the sign of cos(7 Theta)
    mirror = _profiles(lambda g: -(0.05 + 0.5 * (g - 1.7)), [1.751, 1.752, 1.753])
    kind, d = classify_switch(start, mirror, primary)
    assert kind == "mirror_image" and d["to_mirror"] < 1e-3 * d["from_start"]
    # a localised (sideband) state: neither
    theta = start[2]
    new = []
    for g in (1.751, 1.752, 1.753):
        g0, s0, t, x = _profiles(lambda g: 0.05 + 0.5 * (g - 1.7), [g])[0]
        r = np.linalg.norm(x, axis=1) + 0.02 * np.exp(-(theta / 0.3) ** 2)
        new.append((g, s0, t, np.stack([r * np.cos(t), r * np.sin(t)], 1)))
    kind, d = classify_switch(start, new, primary)
    assert kind == "secondary" and d["to_primary"] > 0.5 * d["from_start"]


class _Vec:
    destroyed = False

    def destroy(self):
        self.destroyed = True


@pytest.mark.parametrize("at,sector,kind", [("fold", None, "fold"),
                                            ("subcritical_onset", None, "subcritical_onset"),
                                            ("bifurcation", "antisymmetric",
                                             "antisymmetric_bifurcation")])
def test_no_switch_at_a_fold_or_a_subcritical_onset(at, sector, kind):
    """Nothing is followed (no problem is touched) and the result says why."""
    from organoid.drivers.branch import PreLoss, follow_secondary
    v = _Vec()
    res = follow_secondary(None, None, None, None, None, PreLoss(v, 1.8, at=at, sector=sector))
    assert res["kind"] == kind and res["accepted"] is False
    assert res["status"] == "not_switched" and res["events"] == [] and v.destroyed
    assert math.isfinite(res["g_start"])


def _rotation_points():
    """Three points of a branch followed down (the counts of a half domain): stable; the
    pattern's rotation negative and neutral; then one unstable antisymmetric direction
    with the same inertia, the rotation no longer carrying it (rotation_lambda > 0)."""
    nan = math.nan
    return {
        1: {"negative_directions": 0, "negative_directions_antisymmetric": 0,
            "neutral_directions": 0, "rotation_lambda": nan, "g": 1.70, "s": 1.0,
            "delta_r": 0.22},
        2: {"negative_directions": 0, "negative_directions_antisymmetric": 0,
            "neutral_directions": 1, "rotation_lambda": -200.0, "g": 1.69, "s": 1.1,
            "delta_r": 0.21},
        3: {"negative_directions": 1, "negative_directions_antisymmetric": 1,
            "neutral_directions": 0, "rotation_lambda": 25.0, "g": 1.68, "s": 1.2,
            "delta_r": 0.20}}


def test_the_rotations_verdict_changing_at_a_fixed_inertia_is_a_bifurcation():
    """Where neutral_directions changes with the inertia unchanged and no eigenvalue event
    in the step, an eigenvalue of the Hessian orthogonal to the rotation crossed zero: a
    bifurcation (rotation, not located) where 1 / rotation_lambda changes sign, linear in
    s, and the loss of stability there."""
    from organoid.drivers.branch import classify_events
    info = _rotation_points()
    # the rotation's own eigenvalue crossing zero in the step to point 2: an event
    raw = [(_ev("eigenvalue_antisymmetric", 1.05, index=2), OBS, {})]
    out = classify_events(raw, info, s_tol=TOL)
    assert [e["type"] for e in out] == ["neutral_rotation", "bifurcation", "stability_lost"]
    bif = out[1]
    assert bif["rotation"] and not bif["located"] and bif["sector"] == "antisymmetric"
    t = (1 / -200.0) / (1 / -200.0 - 1 / 25.0)
    assert bif["location"] == "rotation_crossing"
    assert bif["g"] == pytest.approx(1.69 - 0.01 * t) and bif["s"] == pytest.approx(1.1 + 0.1 * t)
    assert bif["g_bracket"] == [1.69, 1.68] and out[2]["at"] == "bifurcation"
    assert "before" not in bif and "after" not in out[2]
    # the counts are those of the point after the crossing, never a default
    assert (bif["negative_directions_antisymmetric"], bif["rotation_lambda"]) == (1, 25.0)
    assert "eigen_check" not in bif and "lambda_min" not in bif


def test_an_events_stability_columns():
    """event_stability: every column with its default, or only those the state has; the
    per-sector lowest eigenvalues and the optional columns where the state has them."""
    from organoid.drivers.branch import EVENT_STABILITY, event_stability
    stab = {"negative_directions": 2, "lambda_min_antisymmetric": -0.5,
            "m_lambda_min_antisymmetric": 4, "rotation_alignment": 0.95, "g": 1.7}
    full = event_stability(stab)
    assert set(full) == set(EVENT_STABILITY) | {"lambda_min_antisymmetric",
                                               "m_lambda_min_antisymmetric",
                                               "rotation_alignment"}
    assert full["negative_directions"] == 2 and full["neutral_directions"] == 0
    assert full["eigen_check"] == "" and full["lambda_min"] is None
    assert event_stability(stab, defaults=False) == {
        "negative_directions": 2, "lambda_min_antisymmetric": -0.5,
        "m_lambda_min_antisymmetric": 4, "rotation_alignment": 0.95}


def test_no_rotation_event_where_the_inertia_or_an_event_explains_the_change():
    from organoid.drivers.branch import classify_events
    info = _rotation_points()
    # an eigenvalue event in the same step: that event is the crossing
    raw = [(_ev("eigenvalue_antisymmetric", 1.05, index=2), OBS, {}),
           (_ev("eigenvalue_antisymmetric", 1.15, index=3), OBS, {})]
    assert not any(e.get("rotation") for e in classify_events(raw, info, s_tol=TOL))
    # another inertia: the raw counts differ
    info[3]["negative_directions"] = info[3]["negative_directions_antisymmetric"] = 2
    raw = [(_ev("eigenvalue_antisymmetric", 1.05, index=2), OBS, {})]
    assert not any(e.get("rotation") for e in classify_events(raw, info, s_tol=TOL))
    # points judged by an eigenvector's alignment (no rotation_lambda): nothing to tell
    info = {k: {key: v for key, v in p.items() if key != "rotation_lambda"}
            for k, p in _rotation_points().items()}
    assert not any(e.get("rotation") for e in classify_events(raw, info, s_tol=TOL))
    # a point lacking the quotient: the bracket's middle
    info = _rotation_points()
    info[3]["rotation_lambda"] = math.nan
    [bif] = [e for e in classify_events(raw, info, s_tol=TOL)
             if e.get("rotation") and e["type"] == "bifurcation"]
    assert bif["location"] == "midpoint" and bif["g"] == pytest.approx(1.685)
