"""After the snap (`postbuckle --after-snap`): where the branch loses stability the energy
is minimised just past it, never rising; the descent ends on a state that is stable on the
full disk (both sectors; then it is followed both ways in g and the hysteresis loop closes
below the snap), or where the free boundary touches itself (without contact mechanics the
descent cannot go on, and says so).

The case is (alpha_R, alpha_gamma) = (0.9, 0) on the coarse mesh, where the smooth wrinkle
loses stability at a bifurcation just below its fold.  Every reference value comes from the
same run, nothing is pasted in.
"""
import csv
import json

import pytest

from organoid.cli import main
from organoid.drivers.config import ConfigError, ContinuationConfig, PostbuckleConfig, \
    StudyConfig
from organoid.drivers.snap import LANDED_DOWN, LANDED_UP, SnapOptions
from organoid.params import Params


def test_snap_growth_scales_with_the_growth_and_has_a_floor():
    o = SnapOptions(dg=0.01, dg_min=1e-3)
    assert o.g_snap(2.0) == pytest.approx(2.01)
    assert o.g_snap(1.01) == pytest.approx(1.011)
    assert SnapOptions().g_snap(2.0) > 2.0


def test_the_hysteresis_loop_of_a_landed_branch_followed_down():
    """hysteresis: the loop ends where the branch followed down loses stability or folds;
    a fold at (almost) no amplitude is the branch passing through the radial state, the
    onset of a supercritical wrinkle: no loop; with neither, a bound."""
    from organoid.drivers.snap import RADIAL_FRACTION, hysteresis

    def down(*events, g_range=(1.7, 1.9)):
        return {"events": [{"type": t, "g": g, "delta_r": d} for t, g, d in events],
                "g_range": list(g_range), "status": "completed"}
    loop = hysteresis(down(("eigenvalue", 1.85, 0.2), ("stability_lost", 1.8, 0.15)),
                      1.9, 0.25)
    assert loop["g_down"] == 1.8 and loop["width"] == pytest.approx(0.1)
    assert loop["g_radial"] is None and loop["g_stable_to"] is None
    assert hysteresis(down(("fold", 1.82, 0.01)), 1.9, 0.25)["g_down"] == 1.82
    radial = hysteresis(down(("fold", 1.83, 0.5 * RADIAL_FRACTION * 0.25)), 1.9, 0.25)
    assert radial["g_radial"] == 1.83
    assert radial["g_down"] is None and radial["width"] is None
    bound = hysteresis(down(g_range=(1.75, 1.9)), 1.9, 0.25)
    assert bound["g_down"] is None and bound["g_stable_to"] == 1.75
    assert bound["g_unstable_at"] is None


def test_the_loop_spans_from_its_lower_end_to_the_loss_it_snapped_from():
    """With g_loss (where the organoid snapped) the loop is [g_down, g_loss], not measured
    from the g_snap just past it; a branch followed down that loses its stability at or
    above g_loss shares no stable g with the state before the snap: no loop."""
    from organoid.drivers.snap import hysteresis

    def down(g):
        return {"events": [{"type": "stability_lost", "g": g, "delta_r": 0.2}],
                "g_range": [g, 1.9], "status": "completed"}
    loop = hysteresis(down(1.8), 1.9, 0.25, g_loss=1.88)
    assert loop["g_loss"] == 1.88 and loop["g_up"] == 1.9 and loop["overlap"]
    assert loop["width"] == pytest.approx(0.08)
    above = hysteresis(down(1.885), 1.9, 0.25, g_loss=1.88)
    assert above["g_down"] == 1.885 and above["overlap"] is False
    assert above["width"] is None
    at = hysteresis(down(1.88), 1.9, 0.25, g_loss=1.88)
    assert at["overlap"] is False and at["width"] is None
    # without the loss the loop is measured from g_snap
    assert hysteresis(down(1.885), 1.9, 0.25)["width"] == pytest.approx(0.015)


def test_a_landed_branch_that_comes_down_to_its_wrinkle_s_onset_has_no_loop():
    """hysteresis with the radial state's critical point g_c: an end of the branch followed
    down at a small amplitude (below ONSET_FRACTION of the landed one) within ONSET_G_TOL
    (g_c - 1) of g_c is the wrinkle coming back to its onset (no loop); the same end far
    from g_c, or at g_c with a large amplitude, or without g_c, ends a loop."""
    from organoid.drivers.snap import ONSET_FRACTION, ONSET_G_TOL, hysteresis

    def down(g, d):
        return {"events": [{"type": "bifurcation", "g": g, "delta_r": d},
                           {"type": "stability_lost", "g": g, "delta_r": d}],
                "g_range": [g, 2.03], "status": "completed"}
    g_c, landed = 2.0, 0.16
    near = g_c + 0.5 * ONSET_G_TOL * (g_c - 1.0)
    small = 0.5 * ONSET_FRACTION * landed
    onset = hysteresis(down(near, small), 2.03, landed, g_c)
    assert onset["g_radial"] == near and onset["g_down"] is None and onset["width"] is None
    for g, d, gc in ((g_c + 2 * ONSET_G_TOL * (g_c - 1.0), small, g_c),
                     (near, 2 * ONSET_FRACTION * landed, g_c), (near, small, None)):
        loop = hysteresis(down(g, d), 2.03, landed, gc)
        assert loop["g_radial"] is None and loop["width"] == pytest.approx(2.03 - g)


def test_a_branch_ending_unstable_without_an_event_is_not_read_as_stable_there():
    """A landed branch followed down whose last states are unstable with no event marking
    it: the bound is its leading stable stretch's end, and the first unstable state brackets
    the loop's end with it; the branch's g range alone would call it stable to 1.75."""
    from organoid.drivers.branch import stable_stretch
    from organoid.drivers.snap import hysteresis
    pts = {0: {"g": 1.9, "negative_directions": 0}, 1: {"g": 1.85, "negative_directions": 0},
           2: {"g": 1.8, "negative_directions": 1}, 3: {"g": 1.75, "negative_directions": 2}}
    stretch = stable_stretch(pts)
    assert stretch == {"g_last": 1.85, "g_lowest": 1.85, "g_unstable": 1.8}
    loop = hysteresis({"events": [], "g_range": [1.75, 1.9], "status": "completed",
                       "stable_stretch": stretch}, 1.9, 0.25)
    assert loop["g_down"] is None and loop["width"] is None
    assert loop["g_stable_to"] == 1.85 and loop["g_unstable_at"] == 1.8
    # stable throughout: the bound is the run's end, nothing unstable brackets it
    pts = {i: {"g": 1.9 - 0.05 * i, "negative_directions": 0} for i in range(4)}
    assert stable_stretch(pts) == {"g_last": 1.75, "g_lowest": 1.75, "g_unstable": None}
    # no verdict at the first state (stability off): no stretch
    assert stable_stretch({0: {"g": 1.9}}) is None and stable_stretch({}) is None


def test_after_snap_needs_arclength_with_stability():
    with pytest.raises(ConfigError, match="arclength"):
        PostbuckleConfig(Params(0.9, 0.0), 2.0,
                         continuation=ContinuationConfig(method="natural"),
                         study=StudyConfig(after_snap=True))
    with pytest.raises(ConfigError, match="stability"):
        PostbuckleConfig(Params(0.9, 0.0), 2.0, study=StudyConfig(after_snap=True,
                                                                   stability=False))


def test_after_snap_conflict_is_one_line(tmp_path, capsys):
    rc = main(["postbuckle", "--alpha-R", "0.9", "--g-max", "2", "--continuation", "natural",
               "--after-snap",
               "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "--after-snap" in err[0], err


@pytest.fixture(scope="module")
def snapped(tmp_path_factory):
    from organoid.drivers.config import MeshConfig, OutputConfig
    from organoid.drivers.postbuckle import postbuckle
    out = tmp_path_factory.mktemp("snap")
    postbuckle(PostbuckleConfig(
        params=Params(0.9, 0.0), g_max=2.0, mesh=MeshConfig(resolution="coarse"),
        continuation=ContinuationConfig(method="arclength", switch=True, stop_delta_r=0.12,
                                        max_steps=120),
        study=StudyConfig(after_snap=True, secondary_stop_delta_r=0.12),
        output=OutputConfig(out=out, xdmf_every=-1, progress=False)))
    rows = list(csv.DictReader(open(out / "observables.csv")))
    descent = list(csv.DictReader(open(out / "snap_descent.csv")))
    return json.loads((out / "run.json").read_text()), rows, descent


@pytest.mark.fem
@pytest.mark.slow
def test_snap_starts_just_past_the_loss_of_stability(snapped):
    info, rows, descent = snapped
    snap = info["after_snap"]
    lost = next(e for e in info["events"] if e["type"] == "stability_lost")
    assert snap["status"] == "done" and snap["g_loss"] == lost["g"]
    assert snap["g_snap"] == pytest.approx(SnapOptions().g_snap(lost["g"]))
    assert snap["start_polished"]  # below the fold: the unstable continuation exists
    assert all(float(r["g"]) == snap["g_snap"] for r in descent)
    assert all(int(r["branch"]) in (0, LANDED_UP, LANDED_DOWN) for r in rows)


@pytest.mark.fem
@pytest.mark.slow
def test_descent_never_raises_the_energy(snapped):
    info, _, descent = snapped
    e = [float(r["energy_num"]) for r in descent]
    assert len(e) >= 2 and all(b <= a + 1e-9 * abs(a) for a, b in zip(e, e[1:])), e
    d = info["after_snap"]["descent"]
    assert d["energy_end"] < d["energy_start"]


@pytest.mark.fem
@pytest.mark.slow
def test_descent_lands_stable_or_stops_at_contact(snapped):
    from organoid.drivers.landing import touching
    info, rows, descent = snapped
    snap = info["after_snap"]
    last = {k: (float(v) if k == "contact_gap" else v) for k, v in descent[-1].items()}
    last["self_contact"] = int(last["self_contact"])
    if snap["landed"]["stable"]:
        assert last["stable"] == "1" and last["negative_directions_antisymmetric"] == "0"
        up = [r for r in rows if int(r["branch"]) == LANDED_UP]
        down = [r for r in rows if int(r["branch"]) == LANDED_DOWN]
        assert up and down and all(r["stable"] != "" for r in up + down)
        loop = snap["hysteresis"]
        assert loop["g_down"] is None or loop["g_down"] < loop["g_up"]
        if loop["g_down"] is None:  # stable all the way its run went down: a bound
            assert loop["g_stable_to"] == pytest.approx(min(float(r["g"]) for r in down))
    else:
        assert snap["descent"]["status"] == "contact" and touching(last)
        assert snap["hysteresis"] is None and not snap["branches"]


def test_a_turn_along_the_rotation_is_no_end_of_the_loop():
    """A landed branch followed down on the full disk whose path turns back along the
    pattern's rotation (classify_events: a fold past which the states retrace those
    before it): not a fold of the branch; the bound is the lowest g reached stable, the
    turn's g; what the path meets going up again brackets no end."""
    import math

    from organoid.drivers.branch import retraces, stable_stretch
    from organoid.drivers.snap import hysteresis
    # delta_r(g) = 0.2 + (g - 1.8): down to the turn at 1.8, then back up over the same
    # states, then past the start to an unstable state
    gs = [1.9, 1.86, 1.83, 1.81, 1.8, 1.815, 1.84, 1.88, 1.95, 2.0]
    pts = {i: {"g": g, "delta_r": 0.2 + (g - 1.8), "negative_directions": 0}
           for i, g in enumerate(gs)}
    pts[9]["negative_directions"] = 1
    assert retraces(pts, 5)
    # a limit point: past it, the other side (delta_r 0.2 - (g - 1.8)) is another branch
    fold = {i: {**p, "delta_r": p["delta_r"] if i < 5 else 0.2 - (p["g"] - 1.8)}
            for i, p in pts.items()}
    assert not retraces(fold, 5)
    assert not retraces({i: pts[i] for i in range(6)}, 5)   # one point past it: unknown
    stretch = stable_stretch(pts)
    assert stretch["g_lowest"] == 1.8 and stretch["g_unstable"] == 2.0
    # past the turn, going up again, the branch followed up loses stability at a fold:
    # not the loop's end
    events = [{"type": "rotation_turn", "g": 1.8, "delta_r": 0.2},
              {"type": "fold", "g": 1.99, "delta_r": 0.39},
              {"type": "stability_lost", "g": 1.99, "delta_r": 0.39}]
    loop = hysteresis({"events": events, "g_range": [1.8, 2.0], "status": "completed",
                       "stable_stretch": stretch}, 1.9, 0.3)
    assert loop["g_down"] is None and loop["width"] is None and loop["g_turn"] == 1.8
    assert loop["g_stable_to"] == 1.8 and loop["g_unstable_at"] is None
    assert math.isclose(loop["g_up"] - loop["g_stable_to"], 0.1)
