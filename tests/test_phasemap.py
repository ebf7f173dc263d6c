"""organoid.phasemap: the screened map equals independent critical_threshold calls; resume;
refusal of mismatched settings; the command module's input checks."""
import argparse
import json

import numpy as np
import pytest

from organoid.commands import map as map_cmd
from organoid.commands.common import UsageError
from organoid.params import ParameterError, Params
from organoid.phasemap import (MAP_CSV, MAP_JSON, MapSettingsError, phase_map,
                               screened_threshold, threshold_at)
from organoid.stroh import critical_mode, critical_threshold

# a small map across the surface -> interface transition of alpha_R = 0.9 (alpha_gamma^tr
# = 1.3502 there, docs/results/linear.md / paper/figures/agcr_vs_ar.csv)
GRID = dict(alpha_R_range=(0.86, 0.92), num_R=4, alpha_gamma_range=(0.0, 1.6), num_gamma=5)


@pytest.fixture(scope="module")
def small_map(tmp_path_factory):
    out = tmp_path_factory.mktemp("map")
    pm = phase_map(GRID["alpha_R_range"], GRID["num_R"], GRID["alpha_gamma_range"],
                   GRID["num_gamma"], out=out, jobs=1, progress=False)
    return pm, out


def test_map_equals_critical_threshold_at_sampled_points(small_map):
    pm, _ = small_map
    assert pm.g_cr.shape == (5, 4) and np.all(pm.m_cr >= 2)
    assert pm.fallback_count < pm.g_cr.size // 2  # the cheap route decides most points
    rng = np.random.default_rng(9)
    picks = {(4, 3), (4, 0)}  # interface corner and a surface point at the top
    picks |= {(int(j), int(i)) for j, i in zip(rng.integers(1, 5, 4), rng.integers(0, 4, 4))}
    for j, i in sorted(picks):
        th = critical_threshold(pm.alpha_R[i], pm.alpha_gamma[j])
        assert abs(pm.g_cr[j, i] - th.g_cr) <= 1e-7, (j, i)
        assert pm.m_cr[j, i] == th.m_cr, (j, i)
    assert "interface" in set(pm.regime.ravel()) and "surface" in set(pm.regime.ravel())


def test_transition_line_bracketed_and_to_tolerance(small_map):
    pm, _ = small_map
    tr = {round(t["alpha_R"], 12): t for t in pm.transition}
    i = len(pm.alpha_R) - 1
    t = tr[round(pm.alpha_R[i], 12)]  # alpha_R = 0.92
    assert t["status"] == "ok"
    assert t["alpha_gamma_hi"] - t["alpha_gamma_lo"] <= 1e-4
    j = int(np.searchsorted(pm.alpha_gamma, t["alpha_gamma_tr"]))  # inside grid cell j-1, j
    assert pm.regime[j - 1, i] == "surface" and pm.regime[j, i] == "interface"
    assert t["m_cr_hi"] > 10 > t["m_cr_lo"]  # interface modes are high
    # the regime of independent critical_threshold calls on either side of the line
    for ag, want in ((t["alpha_gamma_lo"] - 1e-4, "surface"),
                     (t["alpha_gamma_hi"] + 1e-4, "interface")):
        assert critical_mode(critical_threshold(pm.alpha_R[i], ag)).localisation == want


def test_resume_computes_nothing_and_refuses_other_settings(small_map, tmp_path):
    pm, out = small_map
    again = phase_map(GRID["alpha_R_range"], GRID["num_R"], GRID["alpha_gamma_range"],
                      GRID["num_gamma"], out=out, jobs=1, progress=False)
    assert again.computed_columns == 0
    np.testing.assert_array_equal(again.m_cr, pm.m_cr)
    meta = json.loads((out / MAP_JSON).read_text())
    assert meta["settings"]["alpha_gamma"] == [0.0, 1.6, 5]
    with pytest.raises(MapSettingsError):
        phase_map(GRID["alpha_R_range"], GRID["num_R"], GRID["alpha_gamma_range"], 6,
                  out=out, jobs=1, progress=False)
    with pytest.raises(MapSettingsError):
        phase_map(GRID["alpha_R_range"], GRID["num_R"], GRID["alpha_gamma_range"],
                  GRID["num_gamma"], alpha_k=0.5, out=out, jobs=1, progress=False)
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ParameterError):
        phase_map((0.8, 0.9), 2, (0, 1), 2, out=f)


def test_partial_file_is_resumed(tmp_path):
    """A map with one column removed (as after an interruption) computes only that column."""
    out = tmp_path / "m"
    phase_map((0.8, 0.82), 2, (0.0, 0.3), 2, out=out, progress=False)
    lines = (out / MAP_CSV).read_text().splitlines()
    kept = [ln for ln in lines if not ln.startswith("0.82,")]
    (out / MAP_CSV).write_text("\n".join(kept) + "\n")
    pm = phase_map((0.8, 0.82), 2, (0.0, 0.3), 2, out=out, progress=False)
    assert pm.computed_columns == 1 and np.all(pm.m_cr >= 2)


def test_screen_finds_the_jump_to_the_interface_band():
    """Hinted with the surface mode 5 just above the transition at alpha_R = 0.9, the screen
    must find the interface mode (m_cr = 22, critical_threshold)."""
    p = Params(0.9, 1.36)
    res = screened_threshold(p, [5], g_guess=2.48)
    th = critical_threshold(0.9, 1.36)
    assert res is not None and res.m_cr == th.m_cr and abs(res.g_cr - th.g_cr) < 1e-7
    assert th.m_cr > 20
    # a wrong hint far from the answer still gives the right result (or the fallback)
    res2 = threshold_at(Params(0.9, 0.5), [30])
    assert res2.m_cr == 5 and abs(res2.g_cr - 2.160158) < 1e-6  # docs/results/crossval.md


def _parser():
    p = argparse.ArgumentParser()
    map_cmd.add_arguments(p)
    return p


def test_command_validates_before_work(tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("")
    base = ["--alpha-R-from", "0.8", "--alpha-R-to", "0.82", "--num-R", "2",
            "--alpha-gamma-from", "0", "--alpha-gamma-to", "0.3", "--num-gamma", "2"]
    with pytest.raises(UsageError):
        map_cmd.run(_parser().parse_args(base + ["--out", str(f)]))
    for bad in (["--num-R", "0"], ["--alpha-R-to", "1.2"], ["--alpha-gamma-from", "-1"],
                ["--alpha-k", "-0.1"], ["--jobs", "-1"], ["--alpha-R-to", "nan"]):
        args = _parser().parse_args(base + bad + ["--out", str(tmp_path / "o")])
        with pytest.raises((UsageError, ParameterError)):
            map_cmd.run(args)
    assert not (tmp_path / "o").exists()
    out = tmp_path / "ok"
    assert map_cmd.run(_parser().parse_args(base + ["--out", str(out), "--no-figure"])) == 0
    assert (out / MAP_CSV).exists() and "4 points" in capsys.readouterr().out
    with pytest.raises(UsageError):  # resume with another grid is refused
        map_cmd.run(_parser().parse_args(base[:-1] + ["3", "--out", str(out)]))


def test_figure_written(small_map, tmp_path):
    from organoid.phasemap import load_phase_map, plot_phase_map

    pm = load_phase_map(small_map[1])
    np.testing.assert_array_equal(pm.m_cr, small_map[0].m_cr)
    paths = plot_phase_map(pm, tmp_path / "fig")
    assert [p.suffix for p in paths] == [".png", ".pdf"] and all(p.stat().st_size for p in paths)
