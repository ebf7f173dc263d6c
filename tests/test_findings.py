"""The answer past the threshold is data: paper/figures/findings.json is what
paper/findings.py computes from the committed run files, the docs page's and the README's
generated blocks are what it writes from that file, and the rules of the report hold (the
stable-segment extraction on tables with a known answer; a failed, half-disk-only or
unstable-at-start run is never reported as full-disk stable).
"""
import csv
import json
import math
import pathlib

import pytest
from _helpers import load_paper_script, load_update_readme

ROOT = pathlib.Path(__file__).resolve().parents[1]
FIG = ROOT / "paper" / "figures"


F = load_paper_script("findings")
U = load_update_readme()
COMMITTED = json.loads((FIG / "findings.json").read_text())


def test_findings_json_is_recomputed_from_the_committed_runs():
    assert F.dumps(F.compute()) == (FIG / "findings.json").read_text(), \
        "paper/figures/findings.json differs from the runs (run `python paper/findings.py`)"


def test_docs_page_and_readme_are_generated_from_findings_json():
    page = ROOT / "docs" / "results" / "answer.md"
    blocks = U.blocks(page)
    now, gen = blocks["findings_answer"]
    assert gen is not None and now == gen, "docs/results/answer.md: run `make readme`"
    # the generator's own text from the committed JSON (figure paths made relative)
    assert F.answer_markdown(COMMITTED).replace("](FIG/", "](../../paper/figures/") in now
    now, gen = U.readme_blocks()["readme_answer"]
    assert now == gen == F.readme_markdown(COMMITTED), "README.md: run `make readme`"
    now, gen = U.blocks(ROOT / "docs" / "results" / "beyond.md")["findings_convergence"]
    assert now == gen == F.convergence_markdown(COMMITTED)


def test_every_case_of_the_answer_is_covered():
    names = {c["case"] for c in COMMITTED["cases"]}
    grid = {F.run_beyond.case_name(aR, ag, "coarse") for aR in (0.8, 0.9, 0.95)
            for ag in (0, 0.25, 0.5, 1, 1.5)}
    paper = {F.run_beyond.case_name(0.9, ag, "default") for ag in (0, 0.5)}
    presets = {"switch_wild_type_coarse", "switch_lis1_coarse"}
    assert grid | paper | presets <= names
    for c in COMMITTED["cases"]:
        for key in ("alpha_R", "alpha_gamma", "mesh", "material", "runs", "koiter", "g_c",
                    "stable_ranges", "after_snap", "hysteresis"):
            assert key in c, (c["case"], key)
        if c["after_snap"] is None:
            assert c["after_snap_reason"], c["case"]
        if c["hysteresis"] is None:
            assert c["hysteresis_reason"], c["case"]
        for run in c["runs"]:
            assert (ROOT / run / "observables.csv").exists(), run
    # the presets' parameters are the package's
    from organoid.params import lis1, wild_type
    by = {c["case"]: c for c in COMMITTED["cases"]}
    assert by["switch_wild_type_coarse"]["alpha_gamma"] == wild_type().alpha_gamma
    assert by["switch_lis1_coarse"]["alpha_gamma"] == lis1().alpha_gamma


def test_every_number_traces_to_its_rows():
    for c in COMMITTED["cases"]:
        if not c["runs"]:
            continue
        checked = 0
        for key, ok in (("", {"stable"}), ("_symmetric_sector", {"stable", "symmetric_stable"})):
            segs = c.get("stable_segments" + key, [])
            assert len(segs) == len(c.get("stable_ranges" + key, []))
            for seg, rng in zip(segs, c.get("stable_ranges" + key, [])):
                # a segment of the landed state, or of the primary branch continued in the
                # snap run past this run's end, names the snap run its rows are of
                run = seg.get("run", c["runs"][0])
                assert run in c["runs"]
                assert "run" not in seg or seg["branch"] in F.LANDED or (
                    seg["branch"] == 0 and seg.get("continued"))
                if seg.get("continued"):
                    assert seg["delta_r"][1] > c["primary_continued"]["reach"]
                rows = F.run_rows(ROOT / run)
                domain = F.run_domain(json.loads((ROOT / run / "run.json").read_text()))
                sel = rows[seg["rows"][0]:seg["rows"][1] + 1]
                assert all(F.row_stability(r, domain) in ok for r in sel)
                assert {int(r.get("branch", 0)) for r in sel} == {seg["branch"]}
                g = [float(r["g"]) for r in sel]
                dr = [float(r["delta_r"]) for r in sel]
                assert rng == [min(g), max(g), min(dr), max(dr)]
                checked += 1
        assert checked or c["status"] not in (F.OK, F.HALF), c["case"]
        for e in c["events"]:
            info = json.loads((ROOT / c["runs"][0] / "run.json").read_text())
            where, k = e["source"].split()[1].rstrip("]").split("[")
            src = info["events"] if where == "events" else info["secondary"]["events"]
            assert src[int(k)]["g"] == e["g"] and src[int(k)]["type"] == e["type"]


# ---- the rules, on tables with a known answer -----------------------------------------------
def _row(g, dr, stable, anti="0", branch=0, check="1"):
    return {"g": str(g), "delta_r": str(dr), "stable": str(stable), "branch": str(branch),
            "negative_directions_antisymmetric": anti, "eigen_check": check}


def test_stable_segments_known_answer():
    rows = [_row(1.0, 0.0, 1), _row(1.1, 0.1, 1), _row(1.2, 0.2, 0, "1"),   # 0-1 stable
            _row(1.15, 0.3, 1), _row(1.3, 0.4, 1, check="0"),                # 3-4 stable
            _row(1.35, 0.5, ""),                                             # unknown: ends
            _row(1.4, 0.6, 1),                                               # 6 alone
            _row(1.4, 0.6, 1, branch=1), _row(1.5, 0.65, 1, branch=1)]       # other branch
    segs = F.stable_segments(rows)
    assert [s["rows"] for s in segs] == [[0, 1], [3, 4], [6, 6], [7, 8]]
    assert [s["branch"] for s in segs] == [0, 0, 0, 1]
    assert F.ranges(segs) == [[1.0, 1.1, 0.0, 0.1], [1.15, 1.3, 0.3, 0.4],
                              [1.4, 1.4, 0.6, 0.6], [1.4, 1.5, 0.6, 0.65]]
    assert segs[1]["eigen_check_failures"] == 1
    # without the antisymmetric sector no row is full-disk stable
    half = [{**r, "negative_directions_antisymmetric": ""} for r in rows]
    assert F.stable_segments(half) == []
    assert [s["rows"] for s in F.stable_segments(
        half, accept=("stable", "symmetric_stable"))] == [[0, 1], [3, 4], [6, 6], [7, 8]]
    assert F.stability_coverage(half) == "half_disk_only"
    assert F.stability_coverage(rows) == "full_disk"
    # a full-disk domain has no sectors: its stable column is the full disk's
    assert F.stable_segments(half, domain="disk") == segs
    assert F.monotone([1, 2, 3]) == "increasing" and F.monotone([1, 3, 2]) == "not monotone"
    assert F.monotone([0, 0, 1]).startswith("non-decreasing")
    assert F.monotone([2, 1, 1]).startswith("non-increasing")
    assert F.monotone([1, 1, 1]) == "constant"


def test_branch_contact_known_answer():
    """Contact along branch 0 only: first state with pairs, counts, the smallest distance
    over the whole branch, self-intersections and the stable stretches in contact."""
    def row(g, dr, stable, pairs, dist, branch=0, cross=0):
        return {**_row(g, dr, stable, branch=branch), "contact_pairs": str(pairs),
                "min_distance": str(dist), "self_contact": str(cross)}
    rows = [row(1.0, 0.1, 1, 0, 0.05), row(1.1, 0.2, 1, 3, 0.01), row(1.2, 0.3, 1, 5, 0.004),
            row(1.15, 0.35, 0, 8, 0.003), row(1.3, 0.4, 1, 8, 0.002),
            row(1.4, 0.5, 1, 9, 0.0001, branch=1, cross=1)]
    k = F.branch_contact(rows)
    assert k["states"] == 5 and k["states_in_contact"] == 4 and k["first_row"] == 1
    assert k["g_first"] == 1.1 and k["delta_r_first"] == 0.2 and k["pairs_max"] == 8
    assert k["min_distance"] == 0.002 and k["self_intersecting_states"] == 0
    assert [sg["rows"] for sg in k["stable_in_contact"]] == [[1, 2], [4, 4]]
    assert F.branch_contact([{"g": "1", "delta_r": "0"}]) is None


def _write_run(d: pathlib.Path, rows, status="completed", koiter=None):
    d.mkdir(parents=True)
    with open(d / "observables.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]) if rows else ["g", "delta_r"])
        w.writeheader()
        w.writerows(rows)
    info = {"status": status, "params": {"alpha_R": 0.9, "alpha_gamma": 0.0},
            "model": {"material": {"name": "neo-hookean"}},
            "events": [{"type": "stability_lost", "g": 1.12, "delta_r": 0.12,
                        "located": False, "location": "interpolated between points",
                        "at": "bifurcation"}]}
    (d / "run.json").write_text(json.dumps(info))
    (d / "koiter.json").write_text(json.dumps(koiter or {"kind": "supercritical",
                                                         "g_c": 1.0, "m": 7}))


@pytest.mark.parametrize("kind", ["failed", "half", "unstable_start", "ok"])
def test_failed_and_half_disk_runs_are_never_full_disk_stable(tmp_path, kind):
    good = [_row(1.0, 0.0, 1), _row(1.1, 0.1, 1), _row(1.2, 0.2, 0, "1")]
    rows = {"failed": good, "ok": good,
            "half": [{**r, "negative_directions_antisymmetric": ""} for r in good],
            "unstable_start": [_row(1.0, 0.0, 0, "3")] + good[1:]}[kind]
    d = tmp_path / "switch_aR0.9_ag0_coarse"
    _write_run(d, rows, status="failed" if kind == "failed" else "completed")
    c = F.case_findings(d, tmp_path, {"sets": ["grid"], "alpha_R": 0.9, "alpha_gamma": 0.0,
                                      "mesh": "coarse", "material": "neo-hookean",
                                      "preset": None})
    text = F.case_sentence(c)
    if kind == "ok":
        assert c["status"] == F.OK and c["stable_ranges"] == [[1.0, 1.1, 0.0, 0.1]]
        assert "on the full disk" in text and "interpolated" in text
        assert c["events"][0]["interpolated"]
        return
    assert c["stable_ranges"] == [] and c["stable_segments"] == []
    assert "on the full disk" not in text
    if kind == "half":
        assert c["status"] == F.HALF and "half-disk-only" in text
        assert c["stable_ranges_symmetric_sector"] == [[1.0, 1.1, 0.0, 0.1]]
    else:
        assert c["status"] == {"failed": F.FAILED, "unstable_start": F.UNSTABLE_START}[kind]
        assert c["wrinkle"] is None and "no finding" in text
    # a case without a full-disk finding takes no part in the comparisons
    assert F._extent(c) is None


def test_a_switch_the_mesh_cannot_resolve_is_answered_on_the_other_mesh(tmp_path):
    """A run refused as a critical point the mesh does not resolve (postbuckle --switch,
    failure_reason threshold_mismatch, with no row) is no failure of the solver: its
    sentence gives the critical point against Stroh's from run.json, and the case of the
    same point on the other mesh with full-disk stability answers it (the map draws it)."""
    meta = {"sets": ["grid"], "alpha_R": 0.9, "alpha_gamma": 0.0, "material": "neo-hookean",
            "preset": None}
    d = tmp_path / "switch_aR0.9_ag0_coarse"
    _write_run(d, [], status="failed")
    info = json.loads((d / "run.json").read_text())
    info.update(failure_reason="threshold_mismatch", events=[],
                critical_point={"g_c": 0.9, "m": 1, "mismatch": "far"},
                stroh={"g_cr": 1.0, "m_cr": 53})
    (d / "run.json").write_text(json.dumps(info))
    c = F.case_findings(d, tmp_path, {**meta, "mesh": "coarse"})
    assert c["status"] == F.UNRESOLVED and c["stable_ranges"] == []
    assert c["critical_point"] == {"g_c": 0.9, "m": 1, "g_cr_stroh": 1.0, "m_cr_stroh": 53}
    good = [_row(1.0, 0.0, 1), _row(1.1, 0.1, 1), _row(1.2, 0.2, 0, "1")]
    _write_run(tmp_path / "switch_aR0.9_ag0_default", good)
    other = F.case_findings(tmp_path / "switch_aR0.9_ag0_default", tmp_path,
                            {**meta, "mesh": "default", "sets": ["gaps"]})
    assert other["status"] == F.OK
    assert F.answered_by(c, [c, other]) == {"case": "switch_aR0.9_ag0_default",
                                            "mesh": "default"}
    assert F.answered_by(c, [c, {**other, "alpha_gamma": 0.5}]) is None
    c["answered_by"] = F.answered_by(c, [c, other])
    text = F.case_sentence(c)
    assert "g_c = 0.90000 (m = 1) lies 10.0 % below the Stroh threshold 1.00000 (m_cr = 53)" \
        in text
    assert "the case on the default mesh: `switch_aR0.9_ag0_default`" in text
    assert "no finding" in text and F._extent(c) is None


def test_a_missing_run_is_reported_as_missing(tmp_path):
    c = F.case_findings(tmp_path / "switch_lis1_coarse", tmp_path,
                        {"sets": ["presets"], "alpha_R": 0.9, "alpha_gamma": 0.75,
                         "mesh": "coarse", "material": "neo-hookean", "preset": "lis1"})
    assert c["status"] == F.MISSING and c["runs"] == [] and c["stable_ranges"] == []
    assert "not run" in F.case_sentence(c)


def test_the_state_after_the_snap_is_read_from_a_relax_run(tmp_path):
    good = [_row(1.0, 0.0, 1), _row(1.1, 0.1, 1), _row(1.2, 0.2, 0, "1")]
    d = tmp_path / "switch_aR0.9_ag0_coarse"
    _write_run(d, good)
    meta = {"sets": ["grid"], "alpha_R": 0.9, "alpha_gamma": 0.0, "mesh": "coarse",
            "material": "neo-hookean", "preset": None}
    c = F.case_findings(d, tmp_path, meta)
    assert c["after_snap"] is None and "not computed" in c["after_snap_reason"]
    r = tmp_path / "relax_aR0.9_ag0_coarse"
    r.mkdir()
    with open(r / "observables.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(good[0]))
        w.writeheader()
        w.writerows([_row(1.2, 0.2, 0, "1"), _row(1.2, 0.25, 1)])
    (r / "run.json").write_text(json.dumps({
        "status": "completed", "g": 1.2, "final": {"stable": True, "negative_directions": 0,
                                                   "delta_r": 0.25, "sulci": 3}}))
    a = F.case_findings(d, tmp_path, meta)["after_snap"]
    assert a["delta_r"] == 0.25 and a["g"] == 1.2 and a["row"] == 1
    assert a["stability"] == "stable" and a["run"].endswith("relax_aR0.9_ag0_coarse")


def test_the_state_after_the_snap_and_the_loop_are_read_from_a_snap_run(tmp_path):
    """postbuckle --after-snap next to the case (snap_<case>): its landed state and its
    hysteresis loop, the run listed among the case's runs; a descent that stopped short of
    a stable state gives no landed state (its last step is no equilibrium), a reason that
    says how it ended, and no loop."""
    good = [_row(1.0, 0.0, 1), _row(1.1, 0.1, 1), _row(1.2, 0.2, 0, "1")]
    d = tmp_path / "switch_aR0.9_ag0_coarse"
    _write_run(d, good)
    meta = {"sets": ["grid"], "alpha_R": 0.9, "alpha_gamma": 0.0, "mesh": "coarse",
            "material": "neo-hookean", "preset": None}
    s = tmp_path / "snap_aR0.9_ag0_coarse"
    _write_run(s, good)
    info = json.loads((s / "run.json").read_text())
    landed = {"stable": True, "negative_directions": 0, "delta_r": 0.3, "sulci": 6}
    info["after_snap"] = {"status": "done", "g_loss": 1.12, "g_snap": 1.1201, "at": "bifurcation",
                          "descent": {"status": "completed"}, "landed": landed,
                          "hysteresis": {"g_up": 1.1201, "g_down": 1.05, "width": 0.0701}}
    (s / "run.json").write_text(json.dumps(info))
    with open(s / "snap_descent.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["g", "delta_r", "contact_pairs", "min_distance"])
        w.writeheader()
        w.writerows([{"g": 1.1201, "delta_r": 0.2, "contact_pairs": 0, "min_distance": 0.05},
                     {"g": 1.1201, "delta_r": 0.3, "contact_pairs": 4, "min_distance": 0.007}])
    c = F.case_findings(d, tmp_path, meta)
    assert c["after_snap"]["delta_r"] == 0.3 and c["after_snap"]["g"] == 1.1201
    assert c["after_snap"]["contact_pairs"] == 4 and c["after_snap"]["min_distance"] == 0.007
    assert c["after_snap"]["stability"] == "stable"
    assert c["hysteresis"]["width"] == 0.0701 and c["hysteresis_reason"] == ""
    assert any(r.endswith("snap_aR0.9_ag0_coarse") for r in c["runs"])
    info["after_snap"]["landed"] = {**landed, "stable": False, "negative_directions": 2}
    info["after_snap"]["descent"] = {"status": "contact"}
    info["after_snap"]["hysteresis"] = None
    (s / "run.json").write_text(json.dumps(info))
    c = F.case_findings(d, tmp_path, meta)
    assert c["after_snap"] is None and c["hysteresis"] is None
    assert "did not land" in c["after_snap_reason"] and "contact after" in \
        c["after_snap_reason"] and "snap_aR0.9_ag0_coarse" in c["after_snap_reason"]
    assert "did not land" in c["hysteresis_reason"]
    assert any(r.endswith("snap_aR0.9_ag0_coarse") for r in c["runs"])


def test_the_answer_reads_a_snaps_sampled_variant_where_it_has_been_run(tmp_path):
    """companion(..., "snap"): a case's snap run is its variant with the barrier on the
    quadratic edges' samples (run_beyond.answer_snap) once that has a run.json, and its
    node polyline's until then; the landed state says which barrier it is on."""
    good = [_row(1.0, 0.0, 1), _row(1.1, 0.1, 1), _row(1.2, 0.2, 0, "1")]
    d = tmp_path / "switch_aR0.9_ag0.5_coarse"
    _write_run(d, good)
    meta = {"sets": ["paper"], "alpha_R": 0.9, "alpha_gamma": 0.5, "mesh": "coarse",
            "material": "neo-hookean", "preset": None}
    landed = {"stable": True, "negative_directions": 0, "delta_r": 0.3, "sulci": 6}
    for name, k, dr in (("snap_aR0.9_ag0.5_coarse", 2, 0.3),
                        ("snap_aR0.9_ag0.5_samples4_coarse", 4, 0.31)):
        s = tmp_path / name
        _write_run(s, good)
        info = json.loads((s / "run.json").read_text())
        info["after_snap"] = {"status": "done", "g_loss": 1.12, "g_snap": 1.1201,
                              "at": "bifurcation", "descent": {"status": "completed"},
                              "landed": {**landed, "delta_r": dr}}
        info["contact_barrier"] = {"samples": k} if k != 2 else {}
        (s / "run.json").write_text(json.dumps(info))
        c = F.case_findings(d, tmp_path, meta)
        assert c["after_snap"]["run"].endswith(name) and c["after_snap"]["delta_r"] == dr
        assert c["after_snap"]["samples"] == k
    assert F.run_beyond.answer_snap("snap_aR0.9_ag0.5_coarse") == \
        "snap_aR0.9_ag0.5_samples4_coarse"
    assert F.samples_where(c["after_snap"]).endswith("4 points of every quadratic edge")
    assert F.samples_where({"samples": 2}) == ""


def test_the_committed_answer_reads_the_sampled_snaps():
    """Every case whose state after the snap comes from a snap run reads it from that snap's
    variant with the barrier on 4 points of every quadratic edge where run_beyond lists one
    (answer_snap), and says so; the contact record is of the same run."""
    rb = F.run_beyond
    seen = 0
    for c in COMMITTED["cases"]:
        a = c.get("after_snap") or {}
        run = a.get("run", "")
        if not run.split("/")[-1].startswith("snap_"):
            continue
        base = "snap_" + c["case"].split("_", 1)[1]
        assert run == f"{F.RUNS_REL}/{rb.answer_snap(base)}", c["case"]
        info = json.loads((ROOT / run / "run.json").read_text())
        assert a["samples"] == (info.get("contact_barrier") or {}).get("samples", 2)
        assert (c.get("contact") or {}).get("run", run) == run, c["case"]
        seen += a["samples"] != 2
    assert seen >= 2   # at least the paper's (0.9, 0) on both meshes


def test_sampled_snaps_set_each_answer_snap_beside_its_node_polylines():
    """findings sampled_snaps: every snap the answer reads with the barrier on the quadratic
    edges' samples (answer_snap) beside its node polyline's case, their landed states and
    loop ends read from both run.json files, `same` where they agree; the text names every
    one and gives the numbers of those that differ."""
    rb = F.run_beyond
    rows = COMMITTED["sampled_snaps"]
    assert {r["case"] for r in rows} == {rb.answer_snap(b) for b in rb.SNAP_SAMPLES.values()
                                         if rb.answer_snap(b) != b}
    for r in rows:
        a, b = (json.loads((FIG / "beyond" / n / "run.json").read_text())["after_snap"]
                for n in (r["base"], r["case"]))
        assert r["delta_r"] == [a["landed"]["delta_r"], b["landed"]["delta_r"]]
        assert r["g_down"] == [a["hysteresis"]["g_down"], b["hysteresis"]["g_down"]]
        assert r["same"] == (a["landed"]["sulci"] == b["landed"]["sulci"] and all(
            x == y or abs(x - y) <= F.SAME_SNAP * max(abs(x), abs(y))
            for x, y in (r[k] for k in ("g_loss", "g_down", "g_up_lost", "width",
                                        "delta_r"))))
    text = F.sampled_snaps_text(rows)
    assert text in (ROOT / "docs" / "results" / "answer.md").read_text()
    assert f"Of the {len(rows)} snaps" in text
    for r in rows:
        if not r["same"]:
            assert "/".join(f" {v:.5f} " for v in r["delta_r"]).strip() in text
    # known answer
    row = {"case": "snap_x_samples4_coarse", "alpha_R": 0.9, "alpha_gamma": 0.0,
           "mesh": "coarse", "preset": None, "samples": 4, "same": False,
           "delta_r": [0.2, 0.21], "sulci": [3, 3], "contact_pairs": [2, 4],
           "g_down": [1.7, 1.69], "g_up_lost": [1.8, 1.8]}
    t = F.sampled_snaps_text([row, {**row, "preset": "lis1", "same": True}])
    assert t.startswith("Of the 2 snaps") and "1 lose stability" in t and ": lis1 coarse;" in t
    assert "(0.9, 0) coarse: landed delta_r 0.20000 / 0.21000" in t and "1.70000 / 1.69000" in t
    assert F.sampled_snaps_text([]) is None


def test_stable_states_below_g_c_are_found():
    segs = [{"branch": 0, "rows": [0, 3], "g": [1.0, 1.01], "delta_r": [0, 0.01]},
            {"branch": 1, "rows": [9, 12], "g": [0.95, 1.2], "delta_r": [0.2, 0.3]},
            {"branch": 1, "rows": [14, 15], "g": [1.1, 1.2], "delta_r": [0.3, 0.4]}]
    w = {"segment": segs[0]}
    assert F.below_g_c(segs, w, 1.0) == [{"branch": 1, "rows": [9, 12], "g": [0.95, 1.0]}]


def test_the_snap_runs_are_the_listed_commands():
    """Every committed snap_ run is a case of run_beyond.SNAP_CASES, made by its command:
    after the snap, IPC contact, switched, on the mesh its name ends in, with the case's
    parameters."""
    rb = F.run_beyond
    beyond = FIG / "beyond"
    on_disk = {d.name for d in beyond.iterdir() if d.name.startswith("snap_")}
    assert on_disk == set(rb.SNAP_CASES)
    for name in rb.SNAP_CASES:
        cmd = rb.snap_command(name)
        info = json.loads((beyond / name / "run.json").read_text())
        # max_steps: the primary branch ran its step budget before --stop-delta-r
        assert info["status"] in ("completed", "max_steps")
        assert info["after_snap"]["status"] == "done"
        assert info["contact"] == "ipc" and info["switch"] and info["after_snap"] is not None
        assert info["mesh"]["resolution"] == rb.snap_resolution(name) and "--after-snap" in cmd
        base = rb.snap_base(name)   # a variant's own case
        case = "switch_" + base.split("_", 1)[1]
        assert json.loads((beyond / case / "run.json").read_text())["params"] == info["params"]
        # --refine-landed N: level 0 of landing.json is the run itself, then N levels
        landing = beyond / name / "landing.json"
        if "--refine-landed" in cmd:
            study = json.loads(landing.read_text())
            n = int(cmd[cmd.index("--refine-landed") + 1])
            assert [lv["level"] for lv in study["levels"]] == list(range(n + 1))
            assert study["levels"][0]["after_snap"] == info["after_snap"]
            assert study["params"] == info["params"]
        else:
            assert not landing.exists(), name


def test_a_relaxation_that_did_not_land_is_no_landed_state(tmp_path):
    """A relax_ run next to a case gives its state after the snap only once it completed: a
    run that ran out of steps says so, with no landed state (a toy run directory)."""
    rel = tmp_path / "relax_aR0.95_ag1_default"
    rel.mkdir()
    final = {"stable": False, "negative_directions": 3, "delta_r": 0.01, "energy": 1.0,
             "sulci": 4, "m_dominant": 4, "contact_pairs": 0}
    info = {"command": "relax", "g": 2.5, "status": "max_steps", "steps": 301,
            "message": "no stable state after 300 descent steps", "final": final,
            "start": {"type": "switch"}, "contact_barrier": {"samples": 4}}
    (rel / "run.json").write_text(json.dumps(info))
    cols = "g,stable,negative_directions,negative_directions_antisymmetric"
    (rel / "observables.csv").write_text(f"{cols}\n2.5,0,3,1\n")
    snap, why = F._after_snap(None, None, tmp_path / "switch_aR0.95_ag1_default", tmp_path,
                              "switch_aR0.95_ag1_default")
    assert snap is None
    assert why.startswith("the relaxation at the snap's g did not land")
    assert "max_steps after 301 steps: no stable state after 300 descent steps" in why
    # completed and stable in both sectors: the landed state, read from its run
    final.update(stable=True, negative_directions=0)
    (rel / "run.json").write_text(json.dumps({**info, "status": "completed", "final": final}))
    (rel / "observables.csv").write_text(f"{cols}\n2.5,1,0,0\n")
    snap, why = F._after_snap(None, None, tmp_path / "switch_aR0.95_ag1_default", tmp_path,
                              "switch_aR0.95_ag1_default")
    assert why is None and snap["stability"] == "stable" and snap["samples"] == 4
    assert snap["run"] == f"{F.RUNS_REL}/{rel.name}" and snap["g"] == 2.5
    assert "organoid relax at g = 2.50000 from the radial state" in F.relaxed_where(snap)


def test_every_case_command_passes_each_option_once():
    """A case's own value of a common option replaces it (argparse would keep the last)."""
    rb = F.run_beyond
    cmds = [*map(rb.snap_command, rb.SNAP_CASES), *map(rb.landing_command, rb.LANDING_CASES),
            *map(rb.relax_command, rb.RELAX_CASES)]
    for cmd in cmds:
        options = [c for c in cmd if c.startswith("--")]
        assert len(options) == len(set(options)), cmd
    assert rb.without_option(["--a", "--b", "1"], "--a") == ["--a", "--b", "1"]
    assert rb.without_option(["--a", "-1", "--b"], "--a") == ["--b"]


def test_the_relax_runs_are_the_listed_commands():
    """Every committed relax_ run is a case of run_beyond.RELAX_CASES, made by its command:
    at the g of its switch case's snap (SnapOptions.g_snap of the case's FE critical point
    g_c, to the 10 digits the case writes), from the radial state, with the barrier on the
    quadratic edges' samples; it landed, and the answer reads its case's state after the
    snap from it."""
    from organoid.drivers.snap import SnapOptions
    rb = F.run_beyond
    beyond = FIG / "beyond"
    on_disk = {d.name for d in beyond.iterdir() if d.name.startswith("relax_")}
    assert on_disk == set(rb.RELAX_CASES)
    cases = {c["case"]: c for c in COMMITTED["cases"]}
    for name in rb.RELAX_CASES:
        cmd = rb.relax_command(name)
        info = json.loads((beyond / name / "run.json").read_text())
        assert info["command"] == "relax" and info["status"] == "completed"
        assert info["final"]["stable"] and info["final"]["negative_directions"] == 0
        assert info["g"] == float(cmd[cmd.index("--g") + 1])
        assert info["start"]["type"] == "switch" and "--switch" in cmd
        assert info["mesh"]["resolution"] == rb.snap_resolution(name)
        assert info["contact"] == "ipc"
        assert info["contact_barrier"]["samples"] == int(
            cmd[cmd.index("--contact-samples") + 1])
        case = "switch_" + name.split("_", 1)[1]
        switch = json.loads((beyond / case / "run.json").read_text())
        assert switch["params"] == {k: info["params"][k] for k in switch["params"]}
        g_snap = SnapOptions().g_snap(cases[case]["g_c"])
        assert info["g"] == pytest.approx(g_snap, abs=1e-9)
        snap = cases[case]["after_snap"]
        if (beyond / ("snap_" + name.split("_", 1)[1]) / "run.json").exists():
            # the snap case's descent gives the landed state; the relaxation is its check
            check = snap["relax_check"]
            assert check["run"] == f"{F.RUNS_REL}/{name}" and check["same_g"]
            assert check["run"] in cases[case]["runs"]
            page = (ROOT / "docs" / "results" / "answer.md").read_text()
            assert F.relax_check_text(check) in page
        else:
            assert snap["run"] == f"{F.RUNS_REL}/{name}" and snap["stable"]
            assert snap["run"] in cases[case]["runs"]


def test_a_relaxation_next_to_a_snap_is_its_check(tmp_path):
    """Where a case has both a snap case and a relax run at its g_snap, the landed state is
    the snap's and the relax run says whether it lands on the same state (a toy run
    directory): the same energy and delta_r to RELAX_SAME_*, the same sulci and m."""
    rel = tmp_path / "relax_aR0.95_ag1_default"
    rel.mkdir()
    final = {"stable": True, "negative_directions": 0, "delta_r": 0.04, "energy": 5.4,
             "sulci": 14, "m_dominant": 8, "contact_pairs": 0}
    info = {"command": "relax", "g": 2.5, "status": "completed", "steps": 166,
            "final": final, "start": {"type": "switch"}, "contact_barrier": {"samples": 4}}
    (rel / "run.json").write_text(json.dumps(info))
    landed = {**final, "g": 2.5, "source": "run.json after_snap"}
    check = F.relax_check(landed, tmp_path, "switch_aR0.95_ag1_default")
    assert check["same_state"] and check["same_g"] and check["energy_difference"] == 0
    assert "lands on the same state" in F.relax_check_text(check)
    # another state: a relative energy change above the tolerance
    (rel / "run.json").write_text(json.dumps(
        {**info, "final": {**final, "energy": 5.4 * (1 + 10 * F.RELAX_SAME_ENERGY)}}))
    check = F.relax_check(landed, tmp_path, "switch_aR0.95_ag1_default")
    assert not check["same_state"] and "lands elsewhere" in F.relax_check_text(check)
    assert check["lower"] is False and "higher than the snap case's" in F.relax_check_text(check)
    # at another g: not the same, and said so
    (rel / "run.json").write_text(json.dumps({**info, "g": 2.6}))
    check = F.relax_check(landed, tmp_path, "switch_aR0.95_ag1_default")
    assert not check["same_g"] and not check["same_state"]
    assert "at g = 2.60000" in F.relax_check_text(check)
    # the landed state is the relax run's own, or there is none: nothing to check
    assert F.relax_check({**landed, "source": "run.json final"}, tmp_path,
                         "switch_aR0.95_ag1_default") is None
    assert F.relax_check(None, tmp_path, "switch_aR0.95_ag1_default") is None


def test_the_landing_runs_are_the_listed_commands():
    """Every committed landing_ run is a case of run_beyond.LANDING_CASES, made by its
    command; its level 0 is its snap case again, and lands where that run landed."""
    rb = F.run_beyond
    beyond = FIG / "beyond"
    on_disk = {d.name for d in beyond.iterdir() if d.name.startswith("landing_")}
    assert on_disk == set(rb.LANDING_CASES)
    for name, (snap, _) in rb.LANDING_CASES.items():
        cmd = rb.landing_command(name)
        assert cmd[cmd.index("--out") + 1] == str(beyond / name)
        study = json.loads((beyond / name / "landing.json").read_text())
        snap_info = json.loads((beyond / snap / "run.json").read_text())
        assert study["params"] == snap_info["params"]
        where = cmd[cmd.index("--refine-landed-where") + 1] \
            if "--refine-landed-where" in cmd else "furrows"
        assert study["options"]["where"] == where
        dhat = cmd[cmd.index("--refine-landed-dhat") + 1] \
            if "--refine-landed-dhat" in cmd else "mesh"
        assert study["options"].get("dhat", "mesh") == dhat
        barriers = [lv.get("contact_barrier") for lv in study["levels"]]
        if dhat == "run":  # every level has level 0's barrier, the snap run's
            assert all(barriers[0][k] == snap_info["contact_barrier"][k]
                       for k in ("dhat", "kappa"))
            assert all(b["dhat"] == barriers[0]["dhat"] and b["kappa"] == barriers[0]["kappa"]
                       for b in barriers)
        elif None not in barriers:  # each mesh its own: dhat shrinks with the cells
            assert all(b["dhat"] < a["dhat"] for a, b in zip(barriers, barriers[1:]))
        levels = int(cmd[cmd.index("--refine-landed") + 1])
        assert [lv["level"] for lv in study["levels"]] == list(range(levels + 1))
        corners = cmd[cmd.index("--contact-corners") + 1] if "--contact-corners" in cmd \
            else "raw"
        assert all(b.get("corners", "raw") == corners for b in barriers if b is not None)
        if corners != "raw":   # another verdict: its descent may land elsewhere
            continue
        mine, theirs = study["levels"][0]["landed"], snap_info["after_snap"]["landed"]
        assert mine["sulci"] == theirs["sulci"]
        info = json.loads((beyond / name / "run.json").read_text())
        assert info["mpi_ranks"] == rb.MPI_RANKS.get(name, 1)
        if info["mpi_ranks"] != snap_info["mpi_ranks"]:
            # on other ranks the same command: findings sets the two landings side by side
            [pair] = [m for m in COMMITTED["rank_comparison"] if m["case"] == name]
            assert pair["ranks"] == [snap_info["mpi_ranks"], info["mpi_ranks"]]
            assert pair["delta_r"] == [theirs["delta_r"], mine["delta_r"]]
            continue
        for key in ("delta_r", "energy"):  # the same run again, to round-off
            assert mine[key] == pytest.approx(theirs[key], rel=1e-8), key


def test_the_distinct_runs_are_the_listed_commands():
    """Every committed distinct_ run is a case of run_beyond.DISTINCT_CASES, made by its
    command: the starts are the rows of its snap case's branches nearest g, the radial
    state, relax --switch's landing and the descents; every state carries its stability."""
    rb = F.run_beyond
    beyond = FIG / "beyond"
    on_disk = {d.name for d in beyond.iterdir() if d.name.startswith("distinct_")}
    assert on_disk == set(rb.DISTINCT_CASES)
    for name, (snap, g) in rb.DISTINCT_CASES.items():
        _, cmd = rb.distinct_commands(name, pathlib.Path("scratch"))
        info = json.loads((beyond / name / "run.json").read_text())
        snap_info = json.loads((beyond / snap / "run.json").read_text())
        assert info["command"] == "distinct" and info["status"] in ("completed", "exhausted")
        assert info["params"] == snap_info["params"] and info["g"] == g
        assert info["contact"] == "ipc" and info["mesh"]["resolution"] == "coarse"
        assert info["count"] == int(cmd[cmd.index("--count") + 1])
        rows = [int(cmd[i + 1]) for i, a in enumerate(cmd) if a == "--row"]
        starts = info["starts"]
        assert [s["row"] for s in starts if s["type"] == "from"] == rows
        assert sum(s["type"] == "descent" for s in starts) == \
            int(cmd[cmd.index("--descents") + 1])
        assert {"radial", "switch"} <= {s["type"] for s in starts}
        with open(beyond / name / "states.csv") as f:
            table = list(csv.DictReader(f))
        assert len(table) == len(info["states"]) == info["n_states"]
        for t, s in zip(table, info["states"]):
            assert int(t["state"]) == s["state"] and s["eigen_check"] == 1
            assert int(t["negative_directions"]) == s["negative_directions"]
            assert not s["stable"] or s["negative_directions"] == 0
            assert t["negative_directions_antisymmetric"] != ""


def test_the_distinct_statement_names_the_lowest_state():
    info = json.loads(U.DISTINCT_RUN.read_text())
    text = U.distinct_statement(info)
    low = min(info["states"], key=lambda s: s["energy"])
    assert f"the lowest in energy is the m = {low['m_dominant']} state" in text
    assert f"{low['energy']:.10f}" in text
    # another state made the lowest: the sentence follows the data
    other = max(info["states"], key=lambda s: s["energy"])
    moved = json.loads(json.dumps(info))
    next(s for s in moved["states"] if s["state"] == other["state"])["energy"] = \
        low["energy"] - 1.0
    assert f"{low['energy'] - 1.0:.10f}" in U.distinct_statement(moved)


def test_the_landed_states_refinement_study_known_answer(tmp_path):
    """landing.json of three levels: the increments between levels, whether they shrink,
    whether the sulci agree, and a level whose branch followed down ended without a loss
    of stability reported as a bound, not as the loop's end."""
    d = tmp_path / "snap_aR0.9_ag0_default"
    d.mkdir()

    def level(k, dr, energy, sulci, g_down):
        landed = {"stable": True, "negative_directions": 0, "delta_r": dr, "energy": energy,
                  "sulci": sulci, "m_dominant": 7, "contact_pairs": 20, "min_distance": 1e-3,
                  "thickness_ridge": 0.26, "thickness_furrow": 0.16}
        loop = {"g_up": 1.758, "g_down": g_down, "width": None if g_down is None
                else 1.758 - g_down, "g_stable_to": 1.72 if g_down is None else None,
                "down_status": "completed" if g_down else "failed"}
        return {"level": k, "cells": 100 * (k + 1), "dofs": 1000 * (k + 1), "h_min": 0.1 / 2 ** k,
                "furrows": [], "status": "landed", "g_snap": 1.758, "landed": landed,
                "hysteresis": loop, "descent": {"steps": 3, "status": "completed"},
                "after_snap": {"start_polished": k == 0}}
    info = {"params": {"alpha_R": 0.9, "alpha_gamma": 0.0}, "resolution": "default",
            "contact": "ipc", "status": "completed",
            "levels": [level(0, 0.30, 0.44, 3, None), level(1, 0.32, 0.43, 3, 1.69),
                       level(2, 0.325, 0.428, 3, 1.692)]}
    (d / "landing.json").write_text(json.dumps(info))
    (tmp_path / "snap_other").mkdir()  # no landing.json: not a study
    [c] = F.landing_convergence(tmp_path)
    assert c["case"] == d.name and c["same_sulci"] and c["all_stable"]
    assert c["increments_delta_r"] == pytest.approx([0.02, 0.005])
    assert c["increments_shrink_delta_r"] is True
    assert c["increments_width"][0] is None
    assert c["increments_width"][1] == pytest.approx(-0.002)
    text = F.landing_text(c)
    assert "sulci 3, 3, 3 (the same on every level)" in text
    assert "they shrink, the last two in the ratio 0.25" in text
    assert "on level 0 the branch followed down ended (failed) at g = 1.72000" in text
    info["levels"][2]["landed"]["sulci"] = 5
    info["levels"][2]["landed"]["delta_r"] = 0.36
    (d / "landing.json").write_text(json.dumps(info))
    [c] = F.landing_convergence(tmp_path)
    assert not c["same_sulci"] and c["increments_shrink_delta_r"] is False
    assert "not the same on every level" in F.landing_text(c)
    # a level whose landed branch goes back to the radial state has no loop, and says so
    info["levels"][2]["hysteresis"] = {"g_up": 1.758, "g_down": None, "width": None,
                                       "g_stable_to": None, "g_radial": 1.68,
                                       "down_status": "completed"}
    (d / "landing.json").write_text(json.dumps(info))
    [c] = F.landing_convergence(tmp_path)
    assert c["levels"][2]["width"] is None and c["levels"][2]["g_radial"] == 1.68
    assert ("on level 2 the branch followed down stays stable back to the radial state at "
            "g = 1.68000") in F.landing_text(c)
    # a level that did not land: its last descent step is no finding
    info["levels"][2]["status"] = "not_landed"
    info["levels"][2]["descent"] = {"steps": 16, "status": "failed", "message": "no push"}
    (d / "landing.json").write_text(json.dumps(info))
    [c] = F.landing_convergence(tmp_path)
    assert c["levels"][2]["delta_r"] is None and c["levels"][2]["width"] is None
    assert c["same_sulci"] is None and not c["all_stable"]
    text = F.landing_text(c)
    assert "not landed (the descent failed: no push)" in text and "0.3600" not in text


def _carried_onto_the_disk(info: dict, path, i: int, row: dict) -> bool:
    """Whether row i of a half-disk run's table is a state the snap carried onto the full
    disk (organoid.drivers.snap: the descent past its step `carried.step`, and the landed
    branches): one sector there, no antisymmetric count."""
    a = info.get("after_snap") or {}
    if a.get("domain") != "disk":
        return False
    if path.name == "snap_descent.csv":
        return i > ((a.get("descent") or {}).get("carried") or {}).get("step", math.inf)
    return path.name == "observables.csv" and F._int(row.get("branch")) in F.LANDED


def test_no_committed_row_has_unstable_directions_with_a_positive_lowest_eigenvalue():
    """Every committed state table (the runs' observables, the refinement studies, the
    descents, the crease sweeps): a row with negative directions by the inertia has a
    negative lowest eigenvalue, unless its eigen_check says the eigen-solve did not find
    them (0); and a row of a half domain with its stability has the antisymmetric sector's
    count too (the full disk's stability)."""
    beyond = FIG / "beyond"
    tables = [p for pattern in ("*/observables.csv", "*/adapt.csv", "*/landing.csv",
                                "*/snap_descent.csv", "*/*/snap_descent.csv", "*/*/up.csv")
              for p in sorted(beyond.glob(pattern))]
    assert len(tables) > 40
    checked = 0
    for path in tables:
        run = path.parent if (path.parent / "run.json").exists() else path.parent.parent
        info = json.loads((run / "run.json").read_text())
        domain = (info.get("mesh") or {}).get("domain", "half")
        for i, r in enumerate(F.read_rows(path)):
            n, lam = F._float(r.get("negative_directions")), F._float(r.get("lambda_min"))
            if n is None:
                continue
            checked += 1
            if n > 0 and lam is not None and lam > 0:
                assert r.get("eigen_check") == "0", (str(path), i)
            if domain != "disk" and not _carried_onto_the_disk(info, path, i, r):
                assert r.get("negative_directions_antisymmetric", "") != "", (str(path), i)
    assert checked > 5000


def test_landed_branches_on_the_full_disk_hold_the_pattern_s_phase():
    """Every committed snap, and every refined level of a study, whose landed state was
    followed on the full disk held the pattern's phase (organoid.drivers.snap, the
    arclength's phase condition): each landed branch has its phase record and no turn back
    along the rotation; the largest force that held the phase, as a change of g, is below
    1e-2, and on the branch followed down below the loop's width (1e-3 where there is no
    loop): no loop is narrower than the pinning that the phase condition holds against.
    findings.json's phase_hold counts them, and the answer says how large a share of its
    width the largest is."""
    checked, down = 0, 0
    beyond = FIG / "beyond"
    for d in sorted(p for p in beyond.iterdir() if p.name.startswith(("snap_", "landing_"))):
        info = json.loads((d / "run.json").read_text())
        snaps = [(d.name, info)] if d.name.startswith("snap_") else []
        if (d / "landing.json").exists():
            snaps += [(f"{d.name} level {lv['level']}", {"after_snap": lv.get("after_snap"),
                                                         "mesh": info.get("mesh")})
                      for lv in json.loads((d / "landing.json").read_text())["levels"]
                      if lv["level"] > 0]
        for where, rec in snaps:
            a = rec.get("after_snap") or {}
            if not a.get("branches") or "disk" not in (a.get("domain"),
                                                        (rec.get("mesh") or {}).get("domain")):
                continue
            width = (a.get("hysteresis") or {}).get("width")
            for way, b in a["branches"].items():
                assert b.get("phase") is not None, (where, way)
                assert not any(e["type"] == "rotation_turn" for e in b["events"]), (where, way)
                assert b["phase"]["max_force_g"] < 1e-2, (where, way, b["phase"])
                if way == "down":
                    bound = width if width else 1e-3
                    assert b["phase"]["max_force_g"] < bound, (where, b["phase"], width)
                    down += 1
                checked += 1
    assert checked >= 40 and down >= 20
    assert json.loads((FIG / "findings.json").read_text())["phase_hold"]["branches"] == checked


def test_a_descent_that_only_slides_the_pattern_is_told_apart():
    """descent_move: the pattern's ridge moved by half a cell (84 cells around the coarse
    full disk at m = 3), the energy and delta_r all but unchanged: a slide, said so; a
    descent that deepens the pattern is none, nor one that moves it by more than a cell."""
    import math
    from organoid.fem.mesh import theta_cells
    cell = 2 * math.pi / theta_cells("coarse", 3, full=True)
    info = {"mesh": {"resolution": "coarse", "resolve_mode": 3, "domain": "disk"}}

    def step(e, dr, ridge, m=3):
        return {"energy_num": str(e), "delta_r": str(dr), "theta_ridge": str(ridge),
                "m_dominant": str(m)}
    start = step(1.8696946, 0.2463, 0.0)
    move = F.descent_move([start, step(1.8696945, 0.2464, 4 * math.pi / 3 + cell / 2)], info)
    assert move["slide"] and move["shift_cells"] == pytest.approx(0.5)
    assert move["energy_drop_relative"] == pytest.approx(1e-7 / 1.8696946)
    assert "by 0.50 of a cell of the mesh" in F.slide_text(move)
    deeper = F.descent_move([start, step(1.86, 0.30, cell / 2)], info)
    assert not deeper["slide"] and F.slide_text(deeper) == ""
    far = F.descent_move([start, step(1.8696945, 0.2464, 3 * cell)], info)
    assert not far["slide"]
    assert F.descent_move([start], info) is None


def test_the_landing_table_says_what_the_last_refinement_resolved():
    """landing_table: one row per study; delta_r resolved when the last refinement moves it
    by 1 % at most, the width by 10 %; a level back at the radial state has no loop."""
    def study(case, drs, widths, radial=()):
        return {"case": case, "refined": "cortex", "barrier": "mesh",
                "levels": [{"level": k, "status": "landed" if dr is not None else "not_landed",
                            "dofs": 10 * (k + 1), "sulci": 5, "delta_r": dr, "width": w,
                            "g_radial": 1.88 if k in radial else None, "g_up_lost": None}
                           for k, (dr, w) in enumerate(zip(drs, widths))]}
    rows = F.landing_table([study("a", [0.1, 0.12, 0.1205], [0.02, 0.03, 0.031]),
                            study("b", [0.2, 0.25], [0.01, None], radial=(1,)),
                            study("c", [0.2, 0.25], [0.01, 0.02])])
    a, b, c = rows[-3:]
    assert a.startswith("| `a` |") and "| 0.1000, 0.1200, 0.1205 | yes |" in a
    assert "| 0.0200, 0.0300, 0.0310 | yes |" in a
    assert "| 0.2000, 0.2500 | no | 0.0100, 0.0000 | no |" in b
    assert "| 0.0100, 0.0200 | no |" in c
    [failed] = F.landing_table([study("e", [0.2, None], [0.01, None])])[-1:]
    assert failed.startswith("| `e` | cortex; level 1 did not land |")
    assert F.resolved([0.1, None], 0.1) is None and F.resolved([1.0], 0.1) is None
    # the README's count: cortex studies with each mesh's barrier only
    same = study("d", [0.1, 0.1], [0.02, 0.02])
    same["barrier"] = "run"
    text = F.resolved_sentence([study("a", [0.1, 0.12, 0.1205], [0.02, 0.03, 0.031]),
                                study("b", [0.2, 0.25], [0.01, None], radial=(1,)), same])
    assert text.startswith("Of the 2 landed states refined in the whole cortex")
    assert "by at most 1% in 1 and the hysteresis width by at most 10% in 1 (`a`)" in text


def test_the_two_barriers_of_a_landed_states_refinement_are_compared():
    """barrier_comparison: the cortex studies of one case with each mesh's barrier and with
    the run's are paired; the width's change from level to level splits into the mesh's
    share (run's barrier) and the barrier's (how much the two ways' difference grows), which
    add up to the change; furrow studies are not paired."""
    def study(case, barrier, widths, where="cortex", dhats=None):
        return {"case": case, "alpha_R": 0.9, "alpha_gamma": 0.0, "mesh": "coarse",
                "refined": where, "barrier": barrier,
                "levels": [{"level": k, "sulci": 7, "delta_r": 0.3 + 0.01 * k, "energy": 1.0,
                            "width": w, "g_down": None if w is None else 1.7 - w, "stable": True,
                            "dhat": None if dhats is None else dhats[k]}
                           for k, w in enumerate(widths)]}
    studies = [study("m", "mesh", [0.05, 0.06, 0.08], dhats=[4e-3, 2e-3, 1e-3]),
               study("r", "run", [0.05, 0.055], dhats=[4e-3, 4e-3]),
               study("f", "mesh", [0.05, 0.02], where="furrows")]
    [m] = F.barrier_comparison(studies)
    assert m["cases"] == {"mesh": "m", "run": "r"} and m["levels"] == [0, 1]
    assert m["width"] == {"mesh": [0.05, 0.06], "run": [0.05, 0.055]}
    [share] = m["share_width"]
    assert share["mesh"] == pytest.approx(0.005) and share["barrier"] == pytest.approx(0.005)
    assert m["sulci_agree"]
    text = F.barrier_text(m)
    assert "level 1: the mesh +0.0050, the barrier +0.0050" in text
    # level 0 without a loop: the shares of level 1 unknown; level 2's add up to its change
    [m] = F.barrier_comparison([study("m", "mesh", [None, 0.06, 0.09]),
                                study("r", "run", [None, 0.055, 0.075])])
    first, second = m["share_width"]
    assert first["mesh"] is None and first["barrier"] is None
    assert second["mesh"] == pytest.approx(0.02) and second["barrier"] == pytest.approx(0.01)
    assert second["mesh"] + second["barrier"] == pytest.approx(0.09 - 0.06)
    assert "level 1: the mesh -, the barrier -" in F.barrier_text(m)
    assert "dhat 4.00e-03, 4.00e-03)" in text
    assert F.barrier_comparison(studies[:1] + studies[2:]) == []
    # furrow studies never pair with the cortex study of another barrier
    assert [x["cases"] for x in F.landing_comparison(studies)] == [
        {"furrows": "f", "cortex": "m"}]


def test_the_two_refinements_of_a_landed_state_are_compared():
    """landing_comparison: studies of one case and mesh refined two ways are paired, their
    sulci level by level compared on the levels both have; a lone study is not."""
    def study(case, where, sulci, mesh="default"):
        return {"case": case, "alpha_R": 0.9, "alpha_gamma": 0.0, "mesh": mesh,
                "refined": where, "barrier": "mesh",
                "levels": [{"sulci": n, "delta_r": 0.3} for n in sulci]}
    pair = [study("a", "furrows", [7, 5, 2]), study("b", "cortex", [7, 7])]
    [m] = F.landing_comparison(pair + [study("c", "furrows", [3], mesh="coarse")])
    assert m["cases"] == {"furrows": "a", "cortex": "b"} and not m["sulci_agree"]
    assert m["sulci"] == {"furrows": [7, 5, 2], "cortex": [7, 7]}
    [m] = F.landing_comparison([study("a", "furrows", [3, 3, 2]), study("b", "cortex", [3, 3])])
    assert m["sulci_agree"]


def test_the_corners_share_of_the_loops_lower_end():
    """down_loss: the first unstable state of the landed branch followed down (branch 3),
    with its unstable directions and the corners' share; corner_sentence counts the levels
    where the corners make none or all of them, and says nothing for rows that do not
    record it."""
    def row(branch, stable, n, corners=None):
        r = {"branch": str(branch), "stable": str(stable), "g": "1.7",
             "negative_directions": str(n)}
        if corners is not None:
            r["corner_directions"] = str(corners)
        return r
    rows = [row(2, 1, 0, 0), row(3, 1, 0, 0), row(3, 1, 0, 0), row(3, 0, 2, 2),
            row(3, 0, 3, 1)]
    assert F.down_loss(rows) == {"down_loss_g": 1.7, "down_loss_directions": 2,
                                 "down_loss_corners": 2}
    assert F.down_loss([row(3, 1, 0), row(3, 0, 1)])["down_loss_corners"] is None
    assert F.down_loss([row(3, 1, 0)])["down_loss_g"] is None
    # with a neutral rotation the corners' direction may be the one the count leaves out
    rotated = {**row(3, 0, 1, 1), "neutral_directions": "1"}
    assert F.down_loss([row(3, 1, 0, 0), rotated])["down_loss_corners"] is None
    assert F.down_loss([row(3, 1, 0, 0), {**rotated, "corner_directions": "0"}])[
        "down_loss_corners"] == 0
    # rows of the exact rotation rule (rotation_lambda recorded) count the corners
    # orthogonal to the rotation: their share is known
    exact = {**rotated, "rotation_lambda": "-0.5"}
    assert F.down_loss([row(3, 1, 0, 0), exact])["down_loss_corners"] == 1
    study = {"alpha_R": 0.9, "alpha_gamma": 0.0, "mesh": "coarse",
             "levels": [F.down_loss(rows), F.down_loss([row(3, 1, 0, 0), row(3, 0, 1, 0)]),
                        F.down_loss([row(3, 1, 0), row(3, 0, 1)])]}
    text = F.corner_sentence([study])
    assert "on the 2 levels" in text and "none of the unstable directions on 1, all of them " \
        "on 1, some on 0" in text
    assert F.corner_sentence([{**study, "levels": study["levels"][2:]}]) is None


def test_a_snap_on_a_refined_mesh_is_set_against_its_meshs():
    """refined_snap_text: the coarse mesh's snap a slide of the pattern, the refined mesh's
    a landing with its loop and the fold going up; refined_snaps reads every SNAP_REFINED
    pair that is on disk."""
    slide = {"slide": True, "shift_cells": 0.5, "energy_drop_relative": 3e-8,
             "delta_r": [0.2463, 0.2465], "m": [3, 3]}
    coarse = {"run": "paper/figures/beyond/snap_x_coarse", "dofs": 100, "g_loss": 1.93,
              "at": "bifurcation", "g_snap": 1.931, "move": slide, "landed": None,
              "descent_status": "completed", "descent_steps": 3}
    landed = {"sulci": 3, "m_dominant": 3, "delta_r": 0.2618}
    fine = {**coarse, "run": "paper/figures/beyond/snap_x_cortex1_coarse", "dofs": 400,
            "move": {"slide": False}, "landed": landed, "descent_steps": 34,
            "width": 0.0011, "g_down": 1.93385, "g_up_lost": 1.93543, "up_lost_at": "fold"}
    text = F.refined_snap_text({"alpha_R": 0.8, "alpha_gamma": 0.0, "mesh": "coarse",
                                "coarse": coarse, "refined": fine})
    assert "slid the pattern" in text and "lands on 3 sulci" in text
    assert "width 0.00110" in text and "g = 1.93543 (fold)" in text
    # the coarse landed state carried onto the same mesh: another state, or the same
    carried = {"study": "landing_x", "level": 1, "status": "landed", "delta_r": 0.2464,
               "sulci": 3, "width": None, "g_radial": 1.8796, "overlap": None}
    r = {"alpha_R": 0.8, "alpha_gamma": 0.0, "mesh": "coarse", "coarse": coarse,
         "refined": fine, "carried": carried}
    assert "not the state the snap on that mesh reaches" in F.refined_snap_text(r)
    assert "with no loop" in F.refined_snap_text(r)
    r["carried"] = {**carried, "delta_r": 0.2618}
    assert "the same state reached two ways" in F.refined_snap_text(r)
    names = {r["case"] for r in COMMITTED["refined_snaps"]}
    on_disk = {n for n in F.run_beyond.SNAP_REFINED
               if (FIG / "beyond" / n / "run.json").exists()}
    assert names == on_disk


def test_an_order_of_convergence_is_read_from_three_halvings():
    """richardson: a sequence v(h) = L + C h^p on h, h/2, h/4 gives back p and L; increments
    of two signs, or growing, or a missing level give none."""
    for p, limit in ((1.0, 0.3), (0.5, 1.64), (2.0, -1.0)):
        values = [limit + 0.02 * (0.1 / 2 ** k) ** p for k in range(3)]
        fit = F.richardson([0.9] + values)   # only the last three count
        assert fit["order"] == pytest.approx(p) and fit["limit"] == pytest.approx(limit)
    assert F.richardson([1.0, 1.01, 1.0]) is None
    assert F.richardson([1.0, 1.01, 1.03]) is None
    assert F.richardson([1.0, None, 1.03]) is None and F.richardson([1.0, 1.01]) is None


def test_the_loops_lower_end_is_split_by_self_contact():
    """lower_ends: cortex studies with each mesh's barrier and the raw verdict, split by
    whether the landed state touches itself on every level or on none (mixed or other ways
    left out); lower_end_sentence gives the moves, the largest last move without contact
    and the order where three levels give one."""
    def study(case, pairs, downs, at="bifurcation (antisymmetric sector, m = 4)", **kw):
        return {"case": case, "alpha_R": 0.9, "alpha_gamma": 0.1 * len(case), "mesh": "coarse",
                "refined": "cortex", "barrier": "mesh", "corners": "raw",
                "levels": [{"status": "landed", "contact_pairs": n, "g_down": g,
                            "down_lost_at": at if g is not None else None,
                            "g_up_lost": 1.79 + 1e-4 * k}
                           for k, (n, g) in enumerate(zip(pairs, downs))],
                "extrapolated": {"g_down": F.richardson(downs)}, **kw}
    studies = [study("c", [10, 16, 30], [1.70, 1.705, 1.685]),
               study("cc", [10, 20], [1.69, 1.68]),
               study("f", [0, 0, 0], [2.10, 2.09, 2.0895], at="fold"),
               study("ff", [0, 0, 0], [2.20, 2.19, None], at="fold"),
               study("mixed", [0, 4, 8], [2.0, 2.0, 2.0]),
               study("r", [10, 16, 30], [1.70, 1.705, 1.685], barrier="run")]
    ends = F.lower_ends(studies)
    assert [e["case"] for e in ends["contact"]] == ["c", "cc"]
    assert [e["case"] for e in ends["free"]] == ["f", "ff"]
    c = ends["contact"][0]
    assert c["moves_down"] == pytest.approx([0.005, 0.02])
    text = F.lower_end_sentence(ends)
    assert "in self-contact on every level (2 studies)" in text
    assert "antisymmetric sector on 5 of the 5 levels" in text
    assert "(0.9, 0.1) coarse: 0.0050, 0.0200; (0.9, 0.2) coarse: 0.0100" in text
    assert "at most 0.0005 ((0.9, 0.1) coarse; 1 study has both levels)" in text
    assert "no order of convergence" in text
    # one contact study whose lower ends shrink one way: its order is given
    good = study("c", [10, 16, 30], [1.70, 1.68, 1.67])
    text = F.lower_end_sentence(F.lower_ends([good, studies[2]]))
    assert "p = 1.00, limit g = 1.66000" in text
    assert F.lower_end_sentence(F.lower_ends(studies[2:4])) is None


def test_the_answers_studies_are_on_its_barrier():
    """answer_barrier: a study with the barrier on the quadratic edges' samples takes the
    place of the node polyline's of the same point, mesh and way of refining; the node
    polyline's stays where there is none, and other samples are dropped."""
    def study(case, samples=2, ag=0.0, refined="cortex", corners="raw"):
        return {"case": case, "alpha_R": 0.9, "alpha_gamma": ag, "mesh": "coarse",
                "refined": refined, "barrier": "mesh", "corners": corners,
                "samples": samples}
    studies = [study("n"), study("s", F.run_beyond.ANSWER_SAMPLES), study("n2", ag=0.5),
               study("f"), study("fs", F.run_beyond.ANSWER_SAMPLES, refined="furrows"),
               study("c", corners="clamped"), study("e8", 8, ag=0.5)]
    studies[3]["refined"] = "furrows"
    assert [c["case"] for c in F.answer_barrier(studies)] == ["s", "n2", "fs", "c"]


def test_the_committed_lower_ends_are_the_committed_studies():
    """findings.json's lower_ends is lower_ends of its own landing_convergence."""
    assert COMMITTED["lower_ends"] == json.loads(json.dumps(
        F.lower_ends(COMMITTED["landing_convergence"])))


def test_the_snaps_over_the_barrier_stiffness_are_set_side_by_side():
    """kappa_text: the snaps of one case in the order of kappa, the default's named, each
    number in that order; kappa_snaps reads every SNAP_KAPPA case on disk beside its
    base."""
    def way(case, kappa, g_down, default=False):
        return {"case": case, "kappa": kappa, "dhat": 0.0093, "default": default,
                "g_loss": 1.76139, "landed": {"delta_r": 0.28, "sulci": 7,
                                              "contact_pairs": 10},
                "g_up_lost": 1.7919, "g_down": g_down, "down_lost_at": "fold",
                "width": None if g_down is None else 1.762 - g_down}
    text = F.kappa_text({"alpha_R": 0.9, "alpha_gamma": 0.0, "mesh": "coarse",
                         "ways": [way("lo", 1e5, 1.71), way("base", 1.2e6, 1.70, True),
                                  way("hi", 1e7, None)]})
    assert "kappa = 1e+05, 1.2e+06, 1e+07 (`lo`, `base` the default 1/dhat^3, `hi`" in text
    assert "followed down at g = 1.71000, 1.70000, -" in text
    assert "loop widths 0.0520, 0.0620, -." in text
    assert "kappa x 0.0833 moves the lower end by +0.0100 and the upper end by +0.0000; " \
        "kappa x 8.33 moves the lower end by -" in text
    on_disk = {n for n in F.run_beyond.SNAP_KAPPA if (FIG / "beyond" / n / "run.json").exists()}
    listed = {w["case"] for m in COMMITTED.get("kappa_snaps", []) for w in m["ways"]
              if not w["default"]}
    assert listed == on_disk


def test_a_landing_on_other_ranks_is_set_beside_its_snap_case():
    """rank_text: the snap case's landing and the study's level 0 side by side; round-off
    differences make the same landing, a larger one another landing."""
    def m(delta_r):
        return {"case": "landing_x", "snap": "snap_x", "ranks": [1, 2],
                "g_loss": [1.757, 1.757], "descent_steps": [34, 40],
                "delta_r": [0.2963, delta_r], "energy": [0.4394, 0.4394], "sulci": [3, 3],
                "contact_pairs": [22, 22], "g_down": [1.6874, 1.6874],
                "g_up_lost": [1.7919, 1.7919], "width": [0.0704, 0.0704],
                "differences": {"g_loss": 0.0, "delta_r": delta_r - 0.2963, "energy": 0.0,
                                "width": 0.0, "g_down": 0.0, "g_up_lost": 0.0}}
    text = F.rank_text(m(0.2963 + 1e-12))
    assert "`snap_x` on 1 rank against its level 0 in `landing_x` on 2 ranks" in text
    assert "34 / 40 descent steps" in text and text.endswith("to round-off.")
    assert "another landing" in F.rank_text(m(0.2966))


def test_the_rank_comparison_sets_only_the_same_command_beside_its_snap_case():
    """A study judged with the corners clamped runs another command at level 0: it is no
    rank comparison, whatever its ranks; the plain multi-rank studies on disk are."""
    rb = F.run_beyond
    cases = {m["case"] for m in F.rank_comparison(FIG / "beyond")}
    on_disk = {n for n in rb.MPI_RANKS if (FIG / "beyond" / n / "landing.json").exists()}
    assert cases == on_disk - rb.CLAMPED and cases
    assert any(n in rb.CLAMPED for n in on_disk)


def test_run_beyond_refuses_a_landing_on_other_ranks(capsys):
    """run_beyond --landing runs a case on its own MPI ranks (MPI_RANKS, 1 if not listed)
    and refuses others in one line, exit status 2, before any run; --resume needs
    --landing."""
    from mpi4py import MPI
    rb = F.run_beyond
    other = next(n for n in rb.LANDING_CASES
                 if rb.MPI_RANKS.get(n, 1) != MPI.COMM_WORLD.size)
    assert rb.main(["--landing", other]) == 2
    err = capsys.readouterr().err
    assert f"runs on {rb.MPI_RANKS.get(other, 1)} MPI rank" in err and "Traceback" not in err
    with pytest.raises(SystemExit) as e:
        rb.main(["--resume"])
    assert e.value.code == 2 and "--resume needs --landing" in capsys.readouterr().err


def test_the_lowest_eigenvalue_is_traced_to_the_loops_lower_end(tmp_path, monkeypatch):
    """eigen_traces: on branch 3 (the landed branch followed down) the lowest eigenvalue
    over the stable states, the last stable state and the first unstable one, the slope
    between them against the steepest between stable states; a stable state without its
    eigenvalue gives no trace; the committed traces are SNAP_EIGENPAIRS's cases on disk."""
    d = tmp_path / "snap_e"
    d.mkdir()
    (d / "run.json").write_text(json.dumps({"params": {"alpha_R": 0.9, "alpha_gamma": 0.0},
                                            "mesh": {"resolution": "coarse"},
                                            "contact_barrier": {"dhat": 0.01}}))
    head = "g,branch,stable,lambda_min,m_lambda_min,negative_directions_antisymmetric," \
           "contact_pairs,min_distance\n"
    body = ["1.80,2,1,0.5,1,0,6,0.005", "1.76,3,1,0.30,1,0,6,0.005",
            "1.74,3,1,0.28,1,0,6,0.006", "1.72,3,1,0.27,2,0,6,0.007",
            "1.719,3,0,-0.4,4,1,4,0.009"]
    (d / "observables.csv").write_text(head + "\n".join(body) + "\n")
    monkeypatch.setattr(F.run_beyond, "SNAP_EIGENPAIRS", {"snap_e": "snap_b"})
    [tr] = F.eigen_traces(tmp_path)
    assert tr["stable_states"] == 3 and tr["lambda_min_stable"] == pytest.approx(0.27)
    assert tr["last_stable"]["g"] == 1.72 and tr["first_unstable"]["lambda_min"] == -0.4
    assert tr["steepest_stable_slope"] == pytest.approx(1.0)
    assert tr["last_slope"] == pytest.approx(670.0)
    text = F.eigen_text(tr)
    assert "at least 0.270 on all 3 stable states" in text and "670 times the steepest" in text
    assert "pairs go from 6 to 4" in text
    (d / "observables.csv").write_text(head + "\n".join(body[:2] + ["1.74,3,1,nan,1,0,6,0.006"]
                                                        + body[3:]) + "\n")
    assert F.eigen_traces(tmp_path) == []
    monkeypatch.undo()
    on_disk = {n for n in F.run_beyond.SNAP_EIGENPAIRS
               if (FIG / "beyond" / n / "run.json").exists()}
    assert {t["case"] for t in COMMITTED["eigen_traces"]} == on_disk


def test_the_two_verdicts_of_one_study_are_paired():
    """corner_comparison pairs a raw and a clamped study of one case refined in the whole
    cortex; corner_text gives the raw verdict's corner share and the clamped one's count
    with the raw count beside it."""
    def level(k, g, corners, n):
        return {"level": k, "sulci": 7, "delta_r": 0.28, "energy": 0.4, "width": 0.05,
                "g_down": g, "down_loss_corners": corners, "down_loss_directions": n,
                "status": "landed"}
    base = {"alpha_R": 0.9, "alpha_gamma": 0.0, "mesh": "coarse", "refined": "cortex",
            "barrier": "mesh"}
    raw = {**base, "case": "r", "corners": "raw", "levels": [level(0, 1.70, 0, 1),
                                                             level(1, 1.75, 1, 1)]}
    clamped = {**base, "case": "c", "corners": "clamped",
               "levels": [level(0, 1.70, 0, 1), level(1, 1.69, 2, 1)]}
    other = {**base, "case": "b", "corners": "raw", "barrier": "run", "levels": []}
    (m,) = F.corner_comparison([raw, clamped, other])
    assert m["cases"] == {"raw": "r", "clamped": "c"} and m["levels"] == [0, 1]
    text = F.corner_text(m)
    assert "(the corners make 0 of 1, 1 of 1 of its unstable directions there)" in text
    assert "(unstable directions there: 1 (raw 1), 1 (raw 3))" in text
    assert F.corner_comparison([raw, other]) == []


def test_the_rotation_rule_of_every_neutral_row(tmp_path):
    """rotation_rule counts the rows with a neutral rotation by the rule that made them
    (rotation_lambda recorded or not), and names the runs whose alignment rows report no
    unstable direction with a lowest eigenvalue below -0.01."""
    def write(path, rows):
        path.parent.mkdir(parents=True, exist_ok=True)
        keys = sorted({k for r in rows for k in r})
        with open(path, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=keys)
            w.writeheader()
            w.writerows(rows)
    old = {"neutral_directions": "1", "negative_directions": "0", "lambda_min": "-0.5"}
    write(tmp_path / "snap_a" / "observables.csv",
          [old, {**old, "lambda_min": "-0.001"}, {**old, "negative_directions": "1"},
           {**old, "neutral_directions": "0"}])
    write(tmp_path / "snap_b" / "landing.csv", [{**old, "rotation_lambda": "-0.5"}])
    write(tmp_path / "snap_c" / "snap_descent.csv", [{**old, "lambda_min": ""}])
    both = {**old, "rotation_lambda": "-0.5", "rotation_alignment": "0.95"}
    write(tmp_path / "snap_d" / "observables.csv",
          [both, both, {**both, "neutral_directions": "0", "negative_directions": "1",
                        "rotation_alignment": "0.7"},
           {**both, "neutral_directions": "0", "rotation_lambda": "", "rotation_alignment": ""}])
    r = F.rotation_rule(tmp_path)
    assert r == {"both_rows": 2, "weak_rows": 2, "weak_runs": ["snap_d"], "kept_rows": 1,
                 "exact_rows": 1, "exact_runs": ["snap_b"],
                 "alignment_rows": 4, "alignment_doubtful_rows": 1,
                 "alignment_doubtful_runs": ["snap_a"]}
    text = F.rotation_text(r)
    assert "2 rows count it so" in text and "On 1 rows" in text
    assert "1 rows count it neutral by the constraint alone" in text and "`snap_b`" in text
    assert "4 rows without rotation_lambda" in text and "`snap_a`" in text
    assert "not established" not in F.rotation_text({**r, "alignment_doubtful_rows": 0})
    assert "constraint alone" not in F.rotation_text({**r, "exact_rows": 0})
    assert "2 rest on an eigenvector aligned to less than 0.99" in text
    assert "rest on" not in F.rotation_text({**r, "weak_rows": 0})


def test_a_study_with_the_barrier_on_sampled_edges_is_compared_with_the_node_polyline():
    """samples_comparison: the studies of one point, mesh and way of refining whose barrier
    is on the node polyline (samples 2) and on more points of every quadratic edge, side by
    side with how close each refined level's carried start comes to crossing itself; the
    comparisons of the node polyline's studies leave the sampled one out."""
    def level(k, status="landed", dist=None):
        return {"level": k, "status": status, "sulci": 3, "delta_r": 0.3 + 0.01 * k,
                "g_down": 1.7 - 0.01 * k, "width": 0.05, "start_min_distance": dist,
                "start_self_contact": None if dist is None else int(dist == 0.0),
                "energy": 0.44, "down_loss_corners": None, "down_loss_directions": None}
    base = {"alpha_R": 0.9, "alpha_gamma": 0.0, "mesh": "coarse", "refined": "furrows",
            "barrier": "mesh", "corners": "raw"}
    nodes = {**base, "case": "snap_a", "samples": 2,
             "levels": [level(0), level(1, dist=1e-3), level(2, "not_landed", 0.0)]}
    four = {**base, "case": "snap_b", "samples": 4,
            "levels": [level(0), level(1, dist=2e-3), level(2, dist=5e-4)]}
    [m] = F.samples_comparison([nodes, four])
    assert m["cases"] == {"2": "snap_a", "4": "snap_b"}
    assert m["start_self_contact"] == {"2": [None, 0, 1], "4": [None, 0, 0]}
    text = F.samples_text(m)
    assert "on the node polyline (`snap_a`): 2 of 3 levels landed" in text
    assert "on 4 points of every quadratic edge (`snap_b`): 3 of 3 levels landed" in text
    assert "comes within 1.00e-03, 0.00e+00 of crossing itself" in text
    assert F.samples_comparison([four]) == []
    clamped = {**nodes, "case": "snap_c", "corners": "clamped"}
    [c] = F.corner_comparison([nodes, four, clamped])
    assert c["cases"] == {"raw": "snap_a", "clamped": "snap_c"}
    assert "4 points of every quadratic edge" in F.landing_short(
        {**four, "same_sulci": True, "all_stable": True})


def test_the_sampled_barriers_lower_end_is_set_beside_on_both_meshes():
    """samples_meshes: one case refined one way with the barrier on 4 points per edge, on
    the coarse and the default mesh: the lower ends per level, each refinement's move, and
    the finest levels' distance; a level that did not land has no lower end, and a case on
    one mesh only or on the node polyline is no entry."""
    def study(mesh, downs, samples=4, status=None):
        return {"case": f"snap_{mesh}_{samples}", "alpha_R": 0.9, "alpha_gamma": 0.0,
                "mesh": mesh, "refined": "furrows", "barrier": "mesh", "corners": "raw",
                "samples": samples,
                "levels": [{"level": k, "g_down": g, "status": (status or {}).get(k, "landed")}
                           for k, g in enumerate(downs)]}
    coarse = study("coarse", [1.72, 1.70, 1.671])
    default = study("default", [1.68, 1.672, 1.668, 1.6])
    nodes = study("default", [1.69, 1.67], samples=2)
    [m] = F.samples_meshes([coarse, default, nodes])
    assert m["cases"] == {"coarse": "snap_coarse_4", "default": "snap_default_4"}
    assert m["moves"]["coarse"] == pytest.approx([0.02, 0.029])
    assert m["finest_apart"] == pytest.approx(0.071)
    text = F.samples_meshes_text(m)
    assert "on the default mesh (`snap_default_4`) g = 1.68000, 1.67200, 1.66800, 1.60000" in text
    assert "finest levels put it 0.0710 apart" in text
    [u] = F.samples_meshes([coarse, study("default", [1.68, 1.67], status={1: "not_landed"})])
    assert u["g_down"]["default"] == [1.68, None] and u["finest_apart"] is None
    assert "apart" not in F.samples_meshes_text(u)
    assert F.samples_meshes([coarse, nodes]) == []


def test_a_refined_levels_start_is_read_from_its_descent(tmp_path):
    d = tmp_path / "snap_x"
    (d / "landing_level1").mkdir(parents=True)
    (d / "landing_level1" / "snap_descent.csv").write_text(
        "g,min_distance,self_contact\n1.7,0.0,1\n1.7,0.001,0\n")
    assert F.level_start(d, 1) == {"start_min_distance": 0.0, "start_self_contact": 1}
    assert F.level_start(d, 0) == {"start_min_distance": None, "start_self_contact": None}
    assert F.level_start(d, 2)["start_min_distance"] is None


def _glance_row(aR, ag, onset, mesh="coarse", preset=None, g_c=None, landed=True, sulci=5,
                m=5, contact=False, thinner=False, width=0.01, widths=None, slide=False,
                m_landed=None):
    """A glance row (findings.glance_rows) with a known answer."""
    refined = None if widths is None else {
        "study": "s", "levels": len(widths), "landed_levels": len(widths),
        "delta_r_change": 0.0, "width_change": 0.0, "sulci": [sulci] * len(widths),
        "widths": widths, "contact": [contact] * len(widths),
        "thinner_at_sulci": [thinner] * len(widths)}
    point = F.PRESET_LABEL.get(preset, preset) if preset else f"({aR:g}, {ag:g})"
    return {"case": f"c{aR}{ag}{mesh}", "point": point, "alpha_R": aR, "alpha_gamma": ag,
            "preset": preset, "mesh": mesh, "onset": onset,
            "g_c": 1.7 + ag if g_c is None else g_c, "m": m,
            "stable_range_rel": 0.01 if onset == "supercritical" else 0.0,
            "landed": landed, "run": "r", "g_snap": 2.0, "slide": slide,
            "sulci": sulci if landed else None,
            "m_landed": (m if m_landed is None else m_landed) if landed else None,
            "delta_r": 0.2, "stable": True, "contact": contact if landed else None,
            "thickness_ridge": 0.3, "thickness_furrow": 0.2 if thinner else 0.4,
            "thinner_at_sulci": thinner if landed else None,
            "loop": "width" if landed else None, "width": width if landed else None,
            "refined": refined}


def test_the_short_answer_says_what_its_rows_show():
    """in_short / short_text on rows with a known answer: the verdicts (delays, turns
    subcritical, suppresses the self-contact, the wider loops) follow the numbers and turn
    when the numbers do."""
    rows = [_glance_row(0.9, 0, "supercritical", sulci=3, m=7, contact=True, thinner=True,
                        width=0.03, widths=[0.03, 0.09]),
            _glance_row(0.9, 0.5, "supercritical", width=0.02, widths=[0.02, 0.02]),
            _glance_row(0.9, 1, "subcritical", width=0.08, widths=[0.08, 0.07]),
            _glance_row(0.9, 0.2778, "supercritical", preset="wild_type", width=0.002,
                        widths=[0.002, 0.01]),
            _glance_row(0.9, 0.7508, "subcritical", preset="lis1", width=0.06,
                        widths=[0.06, 0.05])]
    q = F.in_short(rows)
    [o] = q["onset"]
    assert o["trend"] == "increasing" and o["one_switch"]
    assert o["supercritical"] == [0, 0.2778, 0.5] and o["subcritical"] == [0.7508, 1]
    assert q["contact"] == ["(0.9, 0) coarse"] and q["contact_alpha_gamma"] == [0]
    assert q["thinner_is_contact"] and q["refined_keep_contact"]
    assert q["fewer_sulci"] == [{"point": "(0.9, 0) coarse", "sulci": 3, "m": 7,
                                 "alpha_gamma": 0, "relax_sulci": None}]
    assert q["loops"]["subcritical_wider"] and not q["loops"]["finest"]["subcritical_wider"]
    text = "\n".join(F.short_text(q))
    assert "Surface tension delays the onset" in text
    assert "It also turns the onset subcritical" in text
    assert "surface tension suppresses the self-contact" in text
    assert "(0.9, 0) coarse (3 sulci, m = 7)" in text
    assert q["more_sulci"] == [] and q["shifted"] == []
    assert "keeps the onset's wavenumber everywhere" in text
    assert "Every subcritical onset has a wider loop (0.06000 to 0.08000" in text
    assert "so that it does not hold there" in text
    assert "LIS1's hysteresis loop (0.06000) is 30 times wild type's (0.00200)" in text
    assert "the loops are 0.05000 and 0.01000, LIS1's 5.0 times wild type's" in text
    # the verdicts turn with the numbers
    rows[1] = _glance_row(0.9, 0.5, "supercritical", g_c=1.0, contact=True, width=0.1)
    q = F.in_short(rows)
    text = "\n".join(F.short_text(q))
    assert q["onset"][0]["trend"] == "not monotone"
    assert "g_c does not rise with alpha_gamma at every alpha_R" in text
    assert "suppresses" not in text and not q["loops"]["subcritical_wider"]
    assert "Subcritical onsets do not all have wider loops" in text
    assert "so that it does not hold there either" in text
    # a landed wavenumber other than the onset's, more sulci than it
    rows[2] = _glance_row(0.9, 1, "subcritical", m=22, m_landed=5, sulci=8, width=0.08)
    text = "\n".join(F.short_text(F.in_short(rows)))
    assert "except at (0.9, 1) coarse (m = 22 at the onset, 5 landed)" in text
    assert "(a pattern of mixed wavenumbers): (0.9, 1) coarse (8 sulci, m = 5)" in text
    # a relaxation from the same start that lands elsewhere is named with it
    rows[2] = {**rows[2], "relax_sulci": 6}
    text = "\n".join(F.short_text(F.in_short(rows)))
    assert ("(0.9, 1) coarse (8 sulci, m = 5; organoid relax from the same start at the same "
            "g lands on 6)") in text


def test_the_short_answer_names_each_loop_by_how_it_ends():
    """A landed branch followed down that slides the pattern in its snap but goes back to
    the radial state is said to have no loop, not to turn along the rotation; one that
    turns along the rotation is said to turn (rows with a known answer)."""
    sup = [_glance_row(0.9, 0, "supercritical", width=0.03),
           _glance_row(0.9, 1, "subcritical", width=0.08)]
    radial = {**_glance_row(0.8, 0, "supercritical", slide=True), "loop": "radial",
              "width": 0.0}
    text = "\n".join(F.short_text(F.in_short([*sup, radial])))
    assert ("At (0.8, 0) coarse the landed branch followed down goes back to the radial "
            "state stable: no loop.") in text
    assert "turns back along the rotation" not in text
    turned = {**radial, "loop": "turns", "width": 0.001}
    text = "\n".join(F.short_text(F.in_short([*sup, turned])))
    assert "At (0.8, 0) coarse the landed branch followed down turns back along" in text
    assert "no loop." not in text


def test_the_committed_glance_rows_are_the_cases_findings():
    """Every neo-Hookean case with a full-disk finding has one row, and each cell is the
    case's own finding or its whole-cortex study's (answer_barrier's), read back here."""
    g = COMMITTED["glance"]
    cases = {c["case"]: c for c in COMMITTED["cases"]}
    assert {r["case"] for r in g["rows"]} == {
        n for n, c in cases.items() if c["status"] == F.OK and c["material"] == "neo-hookean"}
    studies = {s["case"]: s for s in COMMITTED["landing_convergence"]}
    for r in g["rows"]:
        c = cases[r["case"]]
        a = c["after_snap"] or {}
        assert (r["g_c"], r["m"], r["onset"]) == (c["g_c"], c["m"], c["koiter"]["type"])
        assert r["landed"] == bool(a)
        if not a:
            continue
        assert (r["sulci"], r["delta_r"], r["run"]) == (a["sulci"], a["delta_r"], a["run"])
        # the table's "snaps at g" is the loss the organoid snapped from, where it has one
        assert r["g_loss"] == a.get("g_loss") and r["g_snap"] == a["g"]
        at = a["g_loss"] if a.get("g_loss") is not None else a["g"]
        assert f"| {at:.5f}" in F.glance_table([r])[2]
        assert r["contact"] == (a["contact_pairs"] > 0)
        assert r["thinner_at_sulci"] == (a["thickness_furrow"] < a["thickness_ridge"])
        if (c["hysteresis"] or {}).get("width") is not None:  # None: a relax run's
            assert r["width"] == c["hysteresis"]["width"] and r["loop"] == "width"
        elif (c["hysteresis"] or {}).get("overlap") is False:
            assert r["width"] == 0.0 and r["loop"] == "above"
        if r["refined"]:
            s = studies[r["refined"]["study"]]
            assert (s["alpha_R"], s["alpha_gamma"], s["mesh"]) == (
                c["alpha_R"], c["alpha_gamma"], c["mesh"])
            assert s in F.answer_barrier(COMMITTED["landing_convergence"])
            assert r["refined"]["widths"] == F.level_widths(s)
            assert r["refined"]["sulci"] == [v["sulci"] for v in s["levels"]]
    # the README's table is the page's at the paper's two points and the presets
    readme = (ROOT / "README.md").read_text()
    for r in g["rows"]:
        line = next(x for x in F.glance_table([r])[2:])
        paper = (r["alpha_R"], r["alpha_gamma"]) in set(F.run_beyond.PAPER)
        assert (line in readme) == (paper or r["preset"] is not None), r["case"]


def test_the_landed_state_is_set_against_its_competitors(tmp_path, monkeypatch):
    """competing: the stable distinct states sorted by energy, a state started from a row of
    the snap run named by that row's branch, the landed one's distance above the lowest;
    a guess off a start is no branch's state, an unstable state no competitor."""
    runs = tmp_path
    (runs / "snap_x").mkdir()
    with open(runs / "snap_x" / "observables.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["g", "branch"])
        w.writeheader()
        w.writerows([{"g": 1.7, "branch": 0}, {"g": 1.75, "branch": 0},
                     {"g": 1.78, "branch": 2}])

    def state(k, start, energy, stable=True, guess="start", m=7):
        return {"state": k, "start": start, "guess": guess, "energy": energy,
                "delta_r": 0.3, "m_dominant": m, "sulci": m, "contact_pairs": 4,
                "stable": stable}
    (runs / "distinct_x").mkdir()
    (runs / "distinct_x" / "run.json").write_text(json.dumps({
        "g": 1.78, "status": "exhausted", "params": {"alpha_R": 0.9, "alpha_gamma": 0.0},
        "mesh": {"resolution": "coarse"}, "contact_barrier": {"samples": 2},
        "states": [state(0, "from row 1", 0.469), state(1, "from row 2", 0.470),
                   state(2, "from row 2", 0.4701, guess="-0.05 phi_0"),
                   state(3, "radial", 0.476, stable=False),
                   state(4, "descent phi_1", 0.467, m=8)]}))
    monkeypatch.setattr(F.run_beyond, "DISTINCT_CASES", {"distinct_x": ("snap_x", 1.78)})
    [c] = F.competing(runs)
    assert [s["state"] for s in c["stable"]] == [4, 0, 1, 2]
    assert c["lowest"]["state"] == 4 and c["landed"]["state"] == 1
    assert [s["branch"] for s in c["states"]] == [0, 2, None, None, None]
    assert c["landed_above_lowest"] == pytest.approx(0.003)
    text = F.competing_text(c)
    assert "finds 5 distinct equilibria, 4 of them stable" in text
    assert "energy 0.469000 (the primary branch)" in text
    assert "lies 3.00e-03 (0.64%) above the lowest (m = 8, 8 sulci)" in text
    assert "(the contact barrier on the node polyline)" in text
    # the landed state the lowest: said so
    c["landed_above_lowest"] = 0.0
    assert F.competing_text(c).endswith("the landed branch's state is the lowest in energy.")


def test_every_committed_loop_is_the_hysteresis_of_its_branch_followed_down():
    """Every after-snap record committed (run.json, and each level of landing.json) holds
    the loop organoid.drivers.snap.hysteresis gives from its own branch followed down, its
    g_snap, landed delta_r, g_c and the loss it snapped from; its width is measured from
    that loss, never from g_snap."""
    from organoid.drivers.snap import hysteresis
    records = []
    for p in sorted((FIG / "beyond").glob("*/run.json")):
        a = json.loads(p.read_text()).get("after_snap")
        if isinstance(a, dict) and a.get("hysteresis"):
            records.append((p.parent.name, a, a.get("g_c")))
            landing = p.parent / "landing.json"
            if landing.exists():
                for lv in json.loads(landing.read_text())["levels"]:
                    la = lv.get("after_snap")
                    if isinstance(la, dict) and la.get("hysteresis"):
                        records.append((f"{p.parent.name} level {lv['level']}", la, a.get("g_c")))
                        assert lv["hysteresis"] == la["hysteresis"]
    assert len(records) > 100
    for name, a, g_c in records:
        loop = hysteresis(a["branches"]["down"], a["g_snap"], a["landed"]["delta_r"],
                          a.get("g_c", g_c), a["g_loss"])
        assert a["hysteresis"] == loop, name
        h = a["hysteresis"]
        assert h["g_loss"] == a["g_loss"] < a["g_snap"] == h["g_up"], name
        if h["width"] is not None:
            assert h["width"] == pytest.approx(a["g_loss"] - h["g_down"]) and h["overlap"]


def test_a_sulci_count_that_furrow_refinement_changes_is_not_called_resolved():
    """Where the coarse and the default mesh land on different numbers of sulci, the short
    answer blames the mesh itself only if refining each around its furrows keeps its count;
    a refinement that changes it makes the count unresolved."""
    kept = {"furrow_sulci": [[7, 7], [3, 3]]}
    assert "depends on the mesh it is computed on" in F._furrow_sulci_text(kept)
    changed = {"furrow_sulci": [[7, 5, 2], [3, 3, 2]]}
    text = F._furrow_sulci_text(changed)
    assert "not when refined around its furrows (7, 5, 2 and 3, 3, 2)" in text
    assert "not resolved" in text and "depends on the mesh" not in text
    assert "depends on the mesh" in F._furrow_sulci_text({"furrow_sulci": [None, None]})


def test_a_landed_state_on_the_primary_branch_is_found_there():
    """on_primary: the landed state matches the primary branch interpolated in g between
    its two states around g_snap (rows with a known answer); another delta_r, another
    branch's rows or a g outside the branch give None; a full-disk energy is halved against
    a half-disk run."""
    rows = [{"branch": "0", "g": "1.0", "delta_r": "0.10", "energy_num": "2.0"},
            {"branch": "0", "g": "2.0", "delta_r": "0.20", "energy_num": "4.0"},
            {"branch": "1", "g": "1.5", "delta_r": "0.5", "energy_num": "3.0"}]
    a = {"g": 1.5, "delta_r": 0.15, "energy": 3.0}
    p = F.on_primary(a, rows, "half")
    assert p["rows"] == [0, 1] and p["delta_r"] == pytest.approx(0.15)
    assert "a state of the primary branch (between its rows 0 and 1" in F.primary_text(
        {**a, "on_primary": p})
    assert F.on_primary({**a, "delta_r": 0.5}, rows, "half") is None
    assert F.on_primary({**a, "g": 2.5}, rows, "half") is None
    assert F.on_primary({**a, "energy": 6.0, "domain": "disk"}, rows, "half") is not None
    assert F.on_primary({**a, "energy": 6.0}, rows, "half") is None
    assert F.primary_text({**a, "on_primary": None}) == ""


def test_an_event_s_wavenumber_is_that_of_its_own_sector():
    """A loss of stability in the symmetric sector has the wavenumber of that sector's
    lowest eigenvector, not of the lowest of both (here the antisymmetric rotation)."""
    e = {"sector": "symmetric", "m_lambda_min": 7, "m_lambda_min_symmetric": 8,
         "m_lambda_min_antisymmetric": 7}
    assert F.event_m(e) == 8
    assert F.event_m({**e, "sector": "antisymmetric"}) == 7
    assert F.event_m({"m_lambda_min": 5}) == 5 and F.event_m({"sector": "symmetric",
                                                               "m_lambda_min": 5}) == 5
    # the committed (0.9, 0) default loss of stability: run.json events[3]
    by = {c["case"]: c for c in COMMITTED["cases"]}
    lost = by["switch_aR0.9_ag0_default"]["wrinkle"]["lost"]
    info = json.loads((FIG / "beyond" / "switch_aR0.9_ag0_default" / "run.json").read_text())
    k = int(lost["source"].split("[")[1].rstrip("]"))
    src = info["events"][k]
    assert lost["m"] == src[f"m_lambda_min_{src['sector']}"]
