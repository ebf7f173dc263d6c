"""`organoid map --geometry sphere`: the sphere's map equals sphere_threshold point by point,
records its geometry, resumes, refuses springs and another geometry's directory; the docs
block of paper/sphere_map.py is checked with every other block in tests/test_docs.py."""
import json

import pytest

from _helpers import one_line_exit_2

from organoid.cli import main
from organoid.phasemap import MAP_CSV, MAP_JSON, TR_CSV
from organoid.sphere_stroh import critical_sphere_mode, sphere_threshold
from organoid.sweep import parse_rows, read_table

# one column, two points at the surface (no transition to bisect): a few seconds
TINY = ["map", "--geometry", "sphere", "--alpha-R-from", "0.9", "--alpha-R-to", "0.9",
        "--num-R", "1", "--alpha-gamma-from", "0", "--alpha-gamma-to", "0.5",
        "--num-gamma", "2", "--no-progress"]


@pytest.fixture(scope="module")
def tiny_map(tmp_path_factory):
    out = tmp_path_factory.mktemp("sphere_map") / "m"
    assert main(TINY + ["--out", str(out)]) == 0
    return out


def test_map_is_sphere_threshold_at_every_point(tiny_map):
    header, columns, raw = read_table(tiny_map / MAP_CSV)
    assert "l_cr" in columns and "m_cr" not in columns
    assert header["settings"]["geometry"] == "sphere"
    rows = parse_rows(raw)
    assert len(rows) == 2
    for r in rows:
        th = sphere_threshold(r["alpha_R"], r["alpha_gamma"])
        assert r["status"] == "ok" and r["method"] == "full"
        assert r["g_cr"] == pytest.approx(th.g_cr, abs=1e-12) and r["l_cr"] == th.l_cr
        assert r["regime"] == critical_sphere_mode(th).localisation
    tr = parse_rows(read_table(tiny_map / TR_CSV)[2])
    assert [t["status"] for t in tr] == ["none"]  # surface at both points
    meta = json.loads((tiny_map / MAP_JSON).read_text())
    assert meta["geometry"] == "sphere" and meta["settings"]["geometry"] == "sphere"
    assert (tiny_map / "phasemap.png").stat().st_size > 0


def test_resume_computes_nothing(tiny_map, capsys):
    capsys.readouterr()
    assert main(TINY + ["--out", str(tiny_map), "--no-figure"]) == 0
    out = capsys.readouterr().out
    assert "sphere, 2 points (0 columns computed now)" in out


def test_springs_and_another_geometry_are_refused(tiny_map, tmp_path, capsys):
    one_line_exit_2(TINY + ["--alpha-k", "0.5", "--out", str(tmp_path / "k")], capsys,
                     ["--alpha-k", "sphere has no Matrigel springs"])
    assert not (tmp_path / "k").exists()
    # the sphere's directory is not resumed as a disk map, nor the other way round
    disk = [a for a in TINY if a not in ("--geometry", "sphere")]
    one_line_exit_2(disk + ["--out", str(tiny_map)], capsys, ["geometry"])
    assert main(disk + ["--out", str(tmp_path / "d"), "--no-figure"]) == 0
    capsys.readouterr()
    one_line_exit_2(TINY + ["--out", str(tmp_path / "d")], capsys, ["geometry"])


def test_committed_maps_and_their_page_agree(monkeypatch):
    """paper/figures/sphere_map.md (the block of docs/results/sphere.md) is what
    paper/sphere_map.py writes from the committed maps, the two maps share their grid, and
    sampled points of the sphere's are sphere_threshold's."""
    from _helpers import ROOT, load_paper_script

    from organoid.phasemap import load_phase_map

    monkeypatch.syspath_prepend(str(ROOT / "paper"))
    S = load_paper_script("sphere_map")
    disk, sphere = (load_phase_map(S.OUT / g) for g in S.GEOMETRIES)
    assert disk.geometry == "disk" and sphere.geometry == "sphere"
    assert disk.alpha_R.tolist() == sphere.alpha_R.tolist()
    assert disk.alpha_gamma.tolist() == sphere.alpha_gamma.tolist()
    page = (S.C.FIG_DIR / "sphere_map.md").read_text()
    assert page == S.table(S.summary(disk, sphere))
    for j, i in ((0, 0), (10, 9), (20, 18)):
        th = sphere_threshold(sphere.alpha_R[i], sphere.alpha_gamma[j])
        assert sphere.g_cr[j, i] == pytest.approx(th.g_cr, abs=1e-8)
        assert sphere.m_cr[j, i] == th.l_cr
