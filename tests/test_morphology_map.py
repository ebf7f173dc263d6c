"""The morphology map after the snap (paper/fig_morphology_map.py): its table is what
paper/figures/findings.json says case by case, the committed CSV and the docs block are that
table, and the figure is drawn from the committed data without overlapping labels."""
import csv
import json
import pathlib

import pytest
from _helpers import load_paper_script, load_update_readme

ROOT = pathlib.Path(__file__).resolve().parents[1]
FIG = ROOT / "paper" / "figures"

M = load_paper_script("fig_morphology_map")
DATA = json.loads((FIG / "findings.json").read_text())


def _cases():
    return {c["case"]: c for c in DATA["cases"]}


def test_the_table_is_findings_json():
    rows = M.table(DATA)
    by = _cases()
    grid = [c for c in DATA["cases"] if "grid" in c["sets"]]
    presets = [c for c in DATA["cases"] if "presets" in c["sets"]]
    assert {r["case"] for r in rows} == {c["case"] for c in grid + presets}
    assert sum(r["state"] in ("landed", "slid") for r in rows) == sum(
        1 for c in grid + presets if (c["after_snap"] or {}).get("stability") == "stable")
    for r in rows:
        c = by[r["case"]]
        assert (r["alpha_R"], r["alpha_gamma"]) == (c["alpha_R"], c["alpha_gamma"])
        a = c["after_snap"]
        # a descent that only slid the pattern (findings descent_move) is no new state
        assert (r["state"] == "slid") == bool(((a or {}).get("move") or {}).get("slide")
                                              and (a or {}).get("stability") == "stable")
        if r["state"] == "slid":
            assert a["stable"] and "only slid the pattern" in r["reason"]
        elif r["state"] == "landed":
            assert a["stable"] and r["reason"] == ""
            for key in ("m_dominant", "sulci", "delta_r", "contact_pairs", "min_distance",
                        "thickness_furrow", "thickness_ridge", "domain", "run"):
                assert r[key] == a[key], (r["case"], key)
            assert r["g_snap"] == a["g"] and r["g_loss"] == a["g_loss"]
            assert r["thickness_ratio"] == pytest.approx(
                a["thickness_furrow"] / a["thickness_ridge"], rel=1e-15)
            assert r["hysteresis_width"] == (c["hysteresis"] or {}).get("width")
            assert r["on_primary"] == bool(a.get("on_primary"))
            assert ("on the primary branch" in M._cell_text(r)) == r["on_primary"]
        else:
            # no landed state: the reason is findings.json's own
            assert not (a or {}).get("stable")
            if a is None:
                assert r["reason"] in (c["after_snap_reason"], c["status_text"]) and r["reason"]
                assert r["m_dominant"] is None
            else:
                assert r["state"] == "not_landed"
            if c["status"] in ("run_failed", "unstable_at_start", "half_disk_only",
                               "mesh_unresolved"):
                assert r["state"] == c["status"]


def test_a_cell_with_a_landing_study_carries_its_finest_level():
    """The refined columns are the last level of the case's landing study (the whole
    cortex refined, each mesh's barrier, raw corners, the barrier on the points of the
    case's own landed state) where its level 0 is the case's own landed state, and are
    empty elsewhere."""
    studies = {(s["alpha_R"], s["alpha_gamma"], s["mesh"], s["samples"]): s
               for s in DATA["landing_convergence"]
               if (s["refined"], s["barrier"], s["corners"]) == ("cortex", "mesh", "raw")}
    by = _cases()
    carried = 0
    for r in M.table(DATA):
        a = by[r["case"]]["after_snap"] or {}
        s = studies.get((r["alpha_R"], r["alpha_gamma"], r["mesh"], a.get("samples", 2)))
        same = (s is not None and r["state"] in ("landed", "slid")
                and all(x["status"] == "landed" and x["stable"] for x in s["levels"])
                and s["levels"][0]["sulci"] == a.get("sulci")
                and s["levels"][0]["delta_r"] == pytest.approx(a.get("delta_r"), rel=1e-6))
        if not same:
            assert r["refined_levels"] is None and r["refined_delta_r"] is None, r["case"]
            continue
        carried += 1
        top = s["levels"][-1]
        assert r["refined_levels"] == len(s["levels"]) - 1
        assert (r["refined_delta_r"], r["refined_sulci"], r["refined_contact_pairs"]) == (
            top["delta_r"], top["sulci"], top["contact_pairs"])
        assert r["refined_thickness_ratio"] == pytest.approx(
            top["thickness_furrow"] / top["thickness_ridge"], rel=1e-15)
        assert r["refined_run"] == s["runs"][0]
    # the coarse grid's landing studies reach the map
    assert carried >= 1


def test_committed_csv_and_docs_block_are_the_table(tmp_path):
    M.write_csv(M.table(DATA), tmp_path / "t.csv")
    assert (tmp_path / "t.csv").read_text() == (FIG / "morphology_map.csv").read_text(), \
        "paper/figures/morphology_map.csv differs from findings.json (run " \
        "`python paper/fig_morphology_map.py`)"
    committed = list(csv.DictReader(open(FIG / "morphology_map.csv")))
    landed = [r for r in committed if r["state"] == "landed"]
    U = load_update_readme()
    now, gen = U.blocks(ROOT / "docs" / "results" / "answer.md")["morphology_map"]
    assert now == gen, "docs/results/answer.md: run `make readme`"
    for r in landed:  # every landed state's row is in the page, with its numbers
        assert f"`{pathlib.Path(r['run']).name}`" in now
        assert f"{float(r['delta_r']):.4f}" in now and f"{float(r['thickness_ratio']):.3f}" in now


def test_the_figure_is_drawn_without_overlapping_labels(tmp_path):
    fig = M.figure(DATA, tmp_path)
    assert (tmp_path / "morphology_map.png").stat().st_size > 10_000
    assert (tmp_path / "morphology_map.pdf").exists()
    assert M.overlapping_texts(fig) == []
    # one label per case: the landed states' numbers, the others' reasons
    texts = [t.get_text() for t in fig.axes[0].texts]
    assert len(texts) == len(M.table(DATA))
    # a cell the coarse mesh leaves without a finding carries the finer mesh's landed state
    by = _cases()
    finer = [M.other_landed(DATA, by[r["case"]]) for r in M.table(DATA)]
    for a in filter(None, finer):
        assert any(t.startswith(f"{a['mesh']} mesh:\nm = {a['m_dominant']}, {a['sulci']} "
                                f"sulci\nΔr = {a['delta_r']:.3f}") for t in texts), a


def test_the_finer_mesh_fills_only_the_cells_it_resolves():
    by = _cases()
    for r in M.table(DATA):
        c = by[r["case"]]
        a = M.other_landed(DATA, c)
        if c["status"] != "mesh_unresolved":
            assert a is None
            continue
        finer = c.get("answered_by") or {}
        o = by.get(finer.get("case"))
        if a is None:
            assert o is None or not (o["after_snap"] or {}).get("stable")
        else:
            assert o is not None and a["mesh"] == o["mesh"] == finer["mesh"] != "coarse"
            assert a["delta_r"] == o["after_snap"]["delta_r"] and a["stable"]


def test_the_overlap_check_sees_overlapping_labels():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots()
    ax.text(0.5, 0.5, "one label")
    ax.text(0.5, 0.5, "another label")
    ax.text(0.1, 0.9, "apart")
    assert M.overlapping_texts(fig) == [("one label", "another label")]
    plt.close(fig)
