"""Resumable, parallel threshold sweeps (organoid.sweep) and the progress bar."""
import io

import pytest

import organoid.sweep as sw
from organoid.cli import main
from organoid.progress import Progress

FAST = ["--m-max", "20"]  # critical modes at alpha_R = 0.9, alpha_gamma <= 1 are below 10


def _argv(out, num, *extra):
    return ["sweep", "--over", "alpha_gamma", "--from", "0", "--to", "1", "--num", str(num),
            "--alpha-R", "0.9", "--out", str(out), *FAST, *extra]


def _data_lines(path):
    return [ln for ln in path.read_text().splitlines()[2:] if ln]  # after meta + header


@pytest.fixture
def counted(monkeypatch):
    """Count the points actually computed (jobs=1 runs in this process); no spot checks of
    cached rows (tests/test_faults.py tests them)."""
    calls = []
    monkeypatch.setattr(sw, "SPOT_ROWS", 0)
    real = sw.threshold_row

    def counting(point, **kw):
        calls.append(tuple(point))
        return real(point, **kw)

    monkeypatch.setattr(sw, "threshold_row", counting)
    return calls


def test_rerun_computes_only_missing_points(tmp_path, counted, capsys):
    out = tmp_path / "curve.csv"
    assert main(_argv(out, 3)) == 0                      # alpha_gamma 0, 0.5, 1
    assert len(counted) == 3
    first = {ln.split(",")[2]: ln for ln in _data_lines(out)}
    assert main(_argv(out, 5)) == 0                      # 0, 0.25, 0.5, 0.75, 1
    assert sorted(p[1] for p in counted[3:]) == [0.25, 0.75]
    lines = _data_lines(out)
    assert len(lines) == 5
    again = {ln.split(",")[2]: ln for ln in lines}
    for key, line in first.items():
        assert again[key] == line                        # cached rows untouched
    assert main(_argv(out, 5)) == 0                      # nothing left to do
    assert len(counted) == 5
    assert "5 points (0 computed now, 5 cached)" in capsys.readouterr().out


def test_interrupted_sweep_keeps_finished_points(tmp_path, monkeypatch):
    out = tmp_path / "curve.csv"
    real = sw.threshold_row
    calls = []

    def dies_on_third(point, **kw):
        calls.append(point)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(point, **kw)

    monkeypatch.setattr(sw, "threshold_row", dies_on_third)
    assert main(_argv(out, 4)) == 130
    assert len(_data_lines(out)) == 2                    # both finished points on disk
    monkeypatch.setattr(sw, "threshold_row", real)
    res = sw.sweep("alpha_gamma", [0, 1 / 3, 2 / 3, 1], alpha_R=0.9, out=out, m_max=20)
    assert res.computed == 2 and len(res.rows) == 4 and res.failed == 0


def test_jobs_2_gives_the_same_rows_as_jobs_1(tmp_path):
    kw = dict(alpha_R=0.9, out=None, m_max=20)
    values = [0.0, 0.4, 0.8]
    one = sw.sweep("alpha_gamma", values, **{**kw, "out": tmp_path / "a.csv"}, jobs=1)
    two = sw.sweep("alpha_gamma", values, **{**kw, "out": tmp_path / "b.csv"}, jobs=2)
    assert one.rows == two.rows
    assert [r["value"] for r in two.rows] == values
    assert _data_lines(tmp_path / "a.csv") == _data_lines(tmp_path / "b.csv")


def test_failed_point_is_recorded_and_exit_is_nonzero(tmp_path, capsys):
    out = tmp_path / "c.csv"
    # g_max = 2: alpha_gamma = 0 buckles at g ~ 1.75, alpha_gamma = 1 only above 2
    rc = main(["sweep", "--over", "alpha_gamma", "--from", "0", "--to", "1", "--num", "2",
               "--alpha-R", "0.9", "--g-max", "2", "--out", str(out), *FAST])
    assert rc == 1
    rows = sw.parse_rows(sw.read_table(out)[2])
    assert [r["status"] for r in rows] == ["ok", "no_root"]
    assert rows[0]["g_cr"] < 2 and rows[1]["g_cr"] is None
    assert "raise g_max" in rows[1]["message"]
    assert "no_root" in capsys.readouterr().err


def test_other_settings_are_refused(tmp_path, capsys):
    out = tmp_path / "c.csv"
    assert main(_argv(out, 1)) == 0
    capsys.readouterr()
    assert main(_argv(out, 1, "--g-max", "3")) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "different settings" in err[0]


def test_sweep_over_alpha_R_and_value_column(tmp_path):
    res = sw.sweep("alpha_R", [0.85, 0.9], alpha_gamma=0.5, out=tmp_path / "r.csv", m_max=20)
    assert [r["value"] for r in res.rows] == [0.85, 0.9]
    assert all(r["alpha_gamma"] == 0.5 and r["status"] == "ok" for r in res.rows)
    assert all(r["localisation"] in ("surface", "interface") for r in res.rows)


def test_rows_are_copied_from_a_compatible_source(tmp_path, counted):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    sw.sweep("alpha_gamma", [0.0, 0.5], alpha_R=0.9, out=a, m_max=20)
    res = sw.sweep("alpha_gamma", [0.0, 0.5, 1.0], alpha_R=0.9, out=b, m_max=20, sources=[a])
    assert res.computed == 1 and len(counted) == 3
    assert _data_lines(b)[:2] == _data_lines(a)
    # a source written with other settings is ignored, not mixed in
    c = tmp_path / "c.csv"
    res = sw.sweep("alpha_gamma", [0.0], alpha_R=0.9, out=c, m_max=25, sources=[a])
    assert res.computed == 1


def test_library_validation(tmp_path):
    with pytest.raises(sw.ParameterError):
        sw.sweep("alpha_R", [0.5, 1.0], alpha_gamma=0, out=tmp_path / "x.csv")
    with pytest.raises(sw.ParameterError):
        sw.sweep("beta", [0.5], alpha_R=0.9, out=tmp_path / "x.csv")
    with pytest.raises(sw.ParameterError):
        sw.sweep("alpha_gamma", [0.5], out=tmp_path / "x.csv")  # alpha_R missing
    assert not (tmp_path / "x.csv").exists()


def test_progress_silent_unless_forced_and_rank_0():
    s = io.StringIO()  # not a TTY
    with Progress(3, "x", stream=s) as bar:
        bar.update()
    assert s.getvalue() == ""
    s = io.StringIO()
    with Progress(2, "x", stream=s, force=True) as bar:
        bar.update(g_cr=1.5)
        bar.update(g_cr=2.0)
    assert "2/2" in s.getvalue() and "g_cr=2" in s.getvalue() and s.getvalue().endswith("\n")
    s = io.StringIO()
    with Progress(2, "x", stream=s, force=True, rank=1) as bar:
        bar.update()
    assert s.getvalue() == ""
