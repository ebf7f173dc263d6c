"""`organoid threshold` / `organoid sweep` command line: JSON schema, input errors,
physical vs dimensionless inputs."""
import json

import pytest

from organoid.cli import main

FAST = ["--m-max", "20"]  # the critical modes tested here are below 10


def _threshold_json(capsys, *args):
    assert main(["threshold", *args, *FAST, "--json"]) == 0
    out = capsys.readouterr().out
    return json.loads(out)


def test_json_has_exactly_the_documented_keys(capsys):
    d = _threshold_json(capsys, "--alpha-R", "0.9", "--alpha-gamma", "0.5")
    assert set(d) == {"geometry", "alpha_R", "alpha_gamma", "alpha_k", "g_cr", "m_cr", "g_m",
                      "material", "growth"}
    assert d["geometry"] == "disk"
    assert d["material"] == {"name": "neo-hookean"} and d["growth"] == {"name": "isotropic"}
    assert isinstance(d["m_cr"], int)
    assert d["g_m"][str(d["m_cr"])] == d["g_cr"]
    assert min(d["g_m"].values()) == d["g_cr"]
    assert sorted(map(int, d["g_m"])) == list(range(2, 21))


BAD = {
    "alpha_R 1.5": ["threshold", "--alpha-R", "1.5"],
    "alpha_gamma -1": ["threshold", "--alpha-R", "0.9", "--alpha-gamma", "-1"],
    "m-max 1": ["threshold", "--alpha-R", "0.9", "--m-max", "1"],
    "unknown --over": ["sweep", "--over", "beta", "--from", "0", "--to", "1",
                       "--alpha-R", "0.9", "--out", "x.csv"],
    "sweep --m-max 1": ["sweep", "--over", "alpha_gamma", "--from", "0", "--to", "1",
                        "--alpha-R", "0.9", "--m-max", "1", "--out", "x.csv"],
    "sweep --num 0": ["sweep", "--over", "alpha_gamma", "--from", "0", "--to", "1",
                      "--num", "0", "--alpha-R", "0.9", "--out", "x.csv"],
    "sweep to outside range": ["sweep", "--over", "alpha_R", "--from", "0.5", "--to", "1.2",
                               "--alpha-gamma", "0", "--out", "x.csv"],
    "sweep from outside range": ["sweep", "--over", "alpha_gamma", "--from", "-0.1",
                                 "--to", "1", "--alpha-R", "0.9", "--out", "x.csv"],
    "half physical inputs": ["threshold", "--mu", "900", "--gamma", "0.1"],
}


@pytest.mark.parametrize("argv", BAD.values(), ids=BAD.keys())
def test_bad_input_is_one_line_exit_2(argv, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a sweep must not get far enough to write, but be safe
    assert main(argv) == 2
    cap = capsys.readouterr()
    lines = [ln for ln in cap.err.splitlines() if ln.strip()]
    assert len(lines) == 1, cap.err
    assert lines[0].startswith("organoid: error:")
    assert "Traceback" not in cap.err
    assert not list(tmp_path.iterdir())


def test_physical_inputs_match_dimensionless(capsys):
    mu, gamma, R_o, R_i = 900.0, 0.1, 400e-6, 360e-6
    phys = _threshold_json(capsys, "--mu", str(mu), "--gamma", str(gamma),
                           "--R-o", str(R_o), "--R-i", str(R_i))
    dimless = _threshold_json(capsys, "--alpha-R", "0.9",
                              "--alpha-gamma", repr(gamma / (mu * R_o)))
    assert phys["alpha_R"] == pytest.approx(0.9, rel=1e-14)
    assert phys["alpha_gamma"] == pytest.approx(dimless["alpha_gamma"], rel=1e-14)
    assert phys["m_cr"] == dimless["m_cr"]
    assert phys["g_cr"] == pytest.approx(dimless["g_cr"], rel=1e-9)
    assert phys["g_m"].keys() == dimless["g_m"].keys()
    for m in phys["g_m"]:
        assert phys["g_m"][m] == pytest.approx(dimless["g_m"][m], rel=1e-9)
