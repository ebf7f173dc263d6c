"""The tissue model on the command line: --material neo-hookean|gent|yeoh with
--gent-Jm / --yeoh-c2 / --yeoh-c3, and --growth isotropic|tangential|radial, on every
command.  Defaults are the paper's model (numbers unchanged); the other models give the
numbers of organoid.stroh called directly; conflicts and bad values are one line and exit
status 2 (naming the option); every machine-readable output records the model.  Fast: the
linear commands with a small mode cut-off, the FE commands only with inputs that fail
validation, plus one coarse FE check (marked fem)."""
import json
import pickle

import numpy as np
import pytest

from _helpers import one_line_exit_2

from organoid import sweep as sw
from organoid.cli import main
from organoid.materials import Gent, IsotropicGrowth, NeoHookean, TangentialGrowth, Yeoh
from organoid.progress import started_by_launcher
from organoid.stroh import critical_threshold
from organoid.tissue import Tissue

pytestmark = pytest.mark.skipif(started_by_launcher(), reason="serial command line")

FAST = ["--m-max", "10"]
POINT = ["--alpha-R", "0.9", "--alpha-gamma", "0.5"]


def _json(capsys, *argv):
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


# ---- defaults: the paper's model, numbers unchanged --------------------------------------
def test_defaults_are_the_papers_model(capsys):
    plain = _json(capsys, "threshold", *POINT, *FAST, "--json")
    explicit = _json(capsys, "threshold", *POINT, *FAST, "--material", "neo-hookean",
                     "--growth", "isotropic", "--json")
    assert plain == explicit
    assert plain["material"] == {"name": "neo-hookean"}
    assert plain["growth"] == {"name": "isotropic"}
    th = critical_threshold(0.9, 0.5, m_max=10)  # the paper's call, no material
    assert plain["g_cr"] == th.g_cr and plain["m_cr"] == th.m_cr


def test_default_text_output_has_no_model_line(capsys):
    assert main(["threshold", *POINT, *FAST]) == 0
    out = capsys.readouterr().out
    assert "model:" not in out
    assert main(["threshold", *POINT, *FAST, "--growth", "tangential"]) == 0
    assert "model: neo-hookean, tangential growth" in capsys.readouterr().out
    # radial growth does not buckle below g = 4 here: a result (exit 1), named in one line
    assert main(["threshold", *POINT, *FAST, "--growth", "radial"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "radial growth" in err[0]


# ---- other models: the numbers of organoid.stroh called directly ------------------------
MODELS = {
    "gent": (["--material", "gent", "--gent-Jm", "10"], Gent(J_m=10.0), IsotropicGrowth()),
    "yeoh": (["--material", "yeoh", "--yeoh-c2", "0.1"], Yeoh(c2=0.1), IsotropicGrowth()),
    "yeoh c3": (["--material", "yeoh", "--yeoh-c2", "-0.05", "--yeoh-c3", "0.01"],
                Yeoh(c2=-0.05, c3=0.01), IsotropicGrowth()),
    "tangential": (["--growth", "tangential"], NeoHookean(), TangentialGrowth()),
    "gent tangential": (["--material", "gent", "--gent-Jm", "5", "--growth", "tangential"],
                        Gent(J_m=5.0), TangentialGrowth()),
}


@pytest.mark.parametrize("name", sorted(MODELS))
def test_options_build_one_tissue(name):
    import argparse

    from organoid.commands.common import add_model_options, tissue_from_args
    p = argparse.ArgumentParser()
    add_model_options(p)
    opts, material, growth = MODELS[name]
    tissue = tissue_from_args(p.parse_args(opts))
    assert tissue == Tissue(material, growth) and not tissue.is_paper_model
    assert tissue_from_args(p.parse_args([])) == Tissue()


@pytest.mark.parametrize("name", sorted(MODELS))
def test_threshold_equals_stroh(name, capsys):
    opts, material, growth = MODELS[name]
    d = _json(capsys, "threshold", *POINT, *FAST, *opts, "--json")
    th = critical_threshold(0.9, 0.5, m_max=10, tissue=Tissue(material, growth))
    assert d["g_cr"] == th.g_cr and d["m_cr"] == th.m_cr
    assert d["g_m"] == {str(m): g for m, g in sorted(th.g_m.items())}
    assert d["material"] == material.as_dict() and d["growth"] == growth.as_dict()
    paper = critical_threshold(0.9, 0.5, m_max=10)
    assert d["g_cr"] != paper.g_cr  # the option did change the model


def test_yeoh_c3_defaults_to_zero(capsys):
    d = _json(capsys, "threshold", *POINT, *FAST, "--material", "yeoh", "--yeoh-c2", "0.1",
              "--json")
    assert d["material"] == {"name": "yeoh", "c2": 0.1, "c3": 0.0}


# ---- conflicts and bad values: one line, exit 2, the option named -----------------------
BAD = {
    "Jm without gent": (["--gent-Jm", "10"], ["--gent-Jm", "--material gent"]),
    "c2 with gent": (["--material", "gent", "--gent-Jm", "10", "--yeoh-c2", "0.1"],
                     ["--yeoh-c2", "--material yeoh"]),
    "c3 without yeoh": (["--yeoh-c3", "0.1"], ["--yeoh-c3"]),
    "Jm with yeoh": (["--material", "yeoh", "--yeoh-c2", "0.1", "--gent-Jm", "3"],
                     ["--gent-Jm"]),
    "gent needs Jm": (["--material", "gent"], ["--gent-Jm", "no default"]),
    "yeoh needs c2": (["--material", "yeoh", "--yeoh-c3", "0.1"], ["--yeoh-c2"]),
    "Jm zero": (["--material", "gent", "--gent-Jm", "0"], ["--gent-Jm", "> 0"]),
    "Jm negative": (["--material", "gent", "--gent-Jm", "-1"], ["--gent-Jm", "> 0"]),
    "Jm nan": (["--material", "gent", "--gent-Jm", "nan"], ["--gent-Jm", "finite"]),
    "Jm inf": (["--material", "gent", "--gent-Jm", "inf"], ["--gent-Jm", "finite"]),
    "Jm text": (["--material", "gent", "--gent-Jm", "ten"], ["--gent-Jm"]),
    "c2 unstable": (["--material", "yeoh", "--yeoh-c2", "-1"],
                    ["--yeoh-c2", "strong ellipticity"]),
    "c3 negative": (["--material", "yeoh", "--yeoh-c2", "0.1", "--yeoh-c3", "-0.1"],
                    ["--yeoh-c3", "strong ellipticity"]),
    "c2 nan": (["--material", "yeoh", "--yeoh-c2", "nan"], ["--yeoh-c2", "finite"]),
    "c3 -inf": (["--material", "yeoh", "--yeoh-c2", "0.1", "--yeoh-c3=-inf"],
                ["--yeoh-c3", "finite"]),
    "unknown material": (["--material", "rubber"], ["--material", "gent"]),
    "unknown growth": (["--growth", "axial"], ["--growth", "tangential"]),
}
LINEAR = {
    "threshold": ["threshold", *POINT, *FAST],
    "sweep": ["sweep", "--over", "alpha_gamma", "--from", "0", "--to", "1", "--num", "2",
              "--alpha-R", "0.9", *FAST, "--out", "{tmp}/s.csv"],
    "map": ["map", "--alpha-R-from", "0.9", "--alpha-R-to", "0.9", "--num-R", "1",
            "--alpha-gamma-from", "0", "--alpha-gamma-to", "0.5", "--num-gamma", "2",
            "--out", "{tmp}/map", "--no-figure"],
    "infer": ["infer", "--folds", "5", "--alpha-R", "0.9"],
}
FE = {
    "check-threshold": ["check-threshold", *POINT, "--resolution", "coarse", "--json"],
    "inertia": ["inertia", *POINT, "--resolution", "coarse", "--out", "{tmp}/i.csv"],
    "postbuckle": ["postbuckle", *POINT, "--g-max", "1.2", "--resolution", "coarse",
                   "--out", "{tmp}/pb"],
}


def _argv(template, tmp_path):
    return [a.replace("{tmp}", str(tmp_path)) for a in template]


@pytest.mark.parametrize("bad", sorted(BAD))
@pytest.mark.parametrize("cmd", sorted(LINEAR))
def test_linear_commands_refuse_bad_models(cmd, bad, capsys, tmp_path):
    opts, words = BAD[bad]
    one_line_exit_2(_argv(LINEAR[cmd], tmp_path) + opts, capsys, words)
    assert list(tmp_path.iterdir()) == []  # nothing written


@pytest.mark.fem
@pytest.mark.parametrize("bad", ["Jm without gent", "gent needs Jm", "Jm negative", "Jm nan",
                                 "c2 unstable", "c3 negative", "unknown growth"])
@pytest.mark.parametrize("cmd", sorted(FE))
def test_fe_commands_refuse_bad_models_before_any_work(cmd, bad, capsys, tmp_path):
    opts, words = BAD[bad]
    one_line_exit_2(_argv(FE[cmd], tmp_path) + opts, capsys, words)
    assert list(tmp_path.iterdir()) == []


# ---- sweep: settings record the model; resuming across models is refused ------------------
def _sweep(out, *extra):
    return ["sweep", "--over", "alpha_gamma", "--from", "0", "--to", "0.5", "--num", "2",
            "--alpha-R", "0.9", "--m-max", "8", "--no-progress", "--out", str(out), *extra]


def test_sweep_records_the_model_and_refuses_another(tmp_path, capsys):
    out = tmp_path / "c.csv"
    gent = ["--material", "gent", "--gent-Jm", "10"]
    assert main(_sweep(out, *gent)) == 0
    meta, _, rows = sw.read_table(out)
    assert meta["settings"]["material"] == {"name": "gent", "J_m": 10.0}
    assert meta["settings"]["growth"] == {"name": "isotropic"}
    th = critical_threshold(0.9, 0.5, m_max=8, tissue=Tissue(Gent(J_m=10.0)))
    assert float(rows[-1]["g_cr"]) == th.g_cr and int(rows[-1]["m_cr"]) == th.m_cr
    capsys.readouterr()
    assert main(_sweep(out, *gent)) == 0   # the same model resumes: nothing computed
    assert "0 computed now" in capsys.readouterr().out
    for other in ([], ["--material", "gent", "--gent-Jm", "20"],
                  [*gent, "--growth", "tangential"]):
        one_line_exit_2(_sweep(out, *other), capsys, ["different settings", "material"
                                                       if "--growth" not in other
                                                       else "growth"])


def test_old_paper_csv_resumes_for_the_papers_model_only(tmp_path, capsys):
    out = tmp_path / "old.csv"
    assert main(_sweep(out)) == 0
    meta, _, _ = sw.read_table(out)
    assert meta["settings"]["material"] == {"name": "neo-hookean"}
    # a header without material/growth in its settings (a file that predates the tissue record)
    lines = out.read_text().splitlines(keepends=True)
    head = json.loads(lines[0][lines[0].index("{"):])
    for k in ("material", "growth"):
        del head["settings"][k]
    lines[0] = lines[0][:lines[0].index("{")] + json.dumps(head, sort_keys=True) + "\n"
    out.write_text("".join(lines))
    capsys.readouterr()
    assert main(_sweep(out)) == 0
    assert "0 computed now" in capsys.readouterr().out
    assert main(_sweep(out, "--material", "neo-hookean", "--growth", "isotropic")) == 0
    capsys.readouterr()
    one_line_exit_2(_sweep(out, "--material", "yeoh", "--yeoh-c2", "0.1"), capsys,
                     ["different settings"])
    one_line_exit_2(_sweep(out, "--growth", "radial"), capsys, ["different settings"])


def test_sweep_compute_is_picklable_with_a_model():
    import functools
    f = functools.partial(sw._sweep_row, over="alpha_gamma", m_max=6, g_max=4.0,
                          tissue=Tissue(Gent(J_m=10.0), TangentialGrowth()))
    g = pickle.loads(pickle.dumps(f))
    row = g((0.9, 0.5, 0.0))
    th = critical_threshold(0.9, 0.5, m_max=6,
                            tissue=Tissue(Gent(J_m=10.0), TangentialGrowth()))
    assert row["g_cr"] == th.g_cr and row["value"] == 0.5


# ---- map and infer: the model threaded through and recorded ------------------------------
def test_map_with_gent_equals_stroh_and_records_the_model(tmp_path, capsys):
    out = tmp_path / "map"
    argv = ["map", "--alpha-R-from", "0.9", "--alpha-R-to", "0.9", "--num-R", "1",
            "--alpha-gamma-from", "0", "--alpha-gamma-to", "0.6", "--num-gamma", "3",
            "--out", str(out), "--no-figure", "--no-progress",
            "--material", "gent", "--gent-Jm", "10"]
    assert main(argv) == 0
    meta = json.loads((out / "phasemap.json").read_text())
    assert meta["settings"]["material"] == {"name": "gent", "J_m": 10.0}
    assert meta["settings"]["growth"] == {"name": "isotropic"}
    header, _, rows = sw.read_table(out / "phasemap.csv")
    assert header["settings"]["material"] == {"name": "gent", "J_m": 10.0}
    rows = sw.parse_rows(rows)
    assert {r["method"] for r in rows} >= {"screened"}  # the screened route ran on Gent
    for r in rows:
        th = critical_threshold(0.9, r["alpha_gamma"], tissue=Tissue(Gent(J_m=10.0)))
        assert abs(r["g_cr"] - th.g_cr) <= 1e-7 and r["m_cr"] == th.m_cr, r
    capsys.readouterr()
    one_line_exit_2(argv[:-4] + ["--no-figure"], capsys, ["material"])  # paper model now


def test_infer_json_records_the_model(capsys):
    base = ["infer", "--folds", "4", "--alpha-R", "0.9", "--alpha-gamma-from", "0.4",
            "--alpha-gamma-to", "0.6", "--scan-step", "0.1", "--tol", "0.01", "--json"]
    d = _json(capsys, *base, "--material", "gent", "--gent-Jm", "10")
    assert d["material"] == {"name": "gent", "J_m": 10.0} and d["growth"] == {"name": "isotropic"}
    # m_cr = 4 at alpha_gamma = 0.5 for Gent(10) (test_threshold_equals_stroh), not for the
    # paper's tissue (m_cr = 5)
    assert d["intervals"] and d["intervals"][0]["alpha_gamma"][0] <= 0.5
    paper = _json(capsys, *base)
    assert paper["material"] == {"name": "neo-hookean"}
    assert not any(iv["alpha_gamma"][0] <= 0.5 <= iv["alpha_gamma"][1]
                   for iv in paper["intervals"])


# ---- one coarse FE run: the FE model is the Stroh model ----------------------------------
@pytest.mark.fem
def test_check_threshold_gent_fe_matches_stroh(capsys):
    # alpha_gamma = 0.25 (about the wild-type preset): the coarse mesh is within 0.34 % there
    # (at alpha_gamma = 0.5 within 0.55 %, the paper's tissue 0.30 %)
    d = _json(capsys, "check-threshold", "--alpha-R", "0.9", "--alpha-gamma", "0.25",
              "--material", "gent", "--gent-Jm", "10", "--resolution", "coarse", "--json")
    assert d["material"] == {"name": "gent", "J_m": 10.0} and d["growth"] == {"name": "isotropic"}
    th = critical_threshold(0.9, 0.25, tissue=Tissue(Gent(J_m=10.0)))
    assert d["g_cr_stroh"] == pytest.approx(th.g_cr, rel=1e-12)
    assert d["m_cr_stroh"] == th.m_cr
    assert abs(d["rel_diff"]) < 5e-3 and np.isfinite(d["g_cr_fe"])
    assert d["m_cr_fe"] == d["m_cr_stroh"]
