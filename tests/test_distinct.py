"""`organoid distinct` (organoid.drivers.distinct): distinct equilibria at a fixed g by
deflated Newton, on the coarse mesh at (0.9, 0) without contact: bad input, a start
Newton cannot solve, and from the radial state the wrinkle and its mirror image."""
import csv
import json

import pytest

from _helpers import assert_one_line_naming

from organoid.cli import main

pytestmark = pytest.mark.fem

ARGS = ["--alpha-R", "0.9", "--alpha-gamma", "0", "--resolution", "coarse", "--no-progress",
        "--no-xdmf"]


@pytest.mark.parametrize("extra, flag", [
    (["--g", "1.76"], "--radial"),
    (["--g", "1.76", "--radial", "--row", "3"], "--row"),
    (["--g", "1.76", "--from", "nowhere"], "--from"),
    (["--g", "0.5", "--radial"], "--g"),
    (["--g", "1.76", "--radial", "--count", "0"], "--count"),
    (["--g", "1.76", "--radial", "--directions", "-1"], "--directions"),
    (["--g", "1.76", "--radial", "--push", "nan"], "--push"),
    (["--g", "1.76", "--radial", "--deflation-shift", "-1"], "--deflation-shift"),
    (["--g", "1.76", "--radial", "--deflation-power", "0"], "--deflation-power"),
    (["--g", "1.76", "--from", "nowhere", "--row", "0"], "--from"),
])
def test_bad_inputs_one_line_exit_2(extra, flag, tmp_path, capsys):
    rc = main(["distinct", *ARGS, *extra, "--out", str(tmp_path / "o")])
    assert_one_line_naming(rc, capsys, flag)
    assert not (tmp_path / "o").exists()


@pytest.mark.mpi
def test_from_the_radial_state_deflation_finds_the_wrinkle_and_its_mirror_image(tmp_path):
    """Just past the threshold (g = 1.76, where the coarse wrinkle is stable), the radial
    state pushed either way along its lowest eigenvector (cos 7 Theta): deflated Newton
    finds the wrinkle from both sides, the second time its mirror image across the
    vertical axis (7 is odd: -cos 7 Theta is cos 7 Theta reflected), which the radial state
    and the first wrinkle, deflated, let it reach: the same energy and amplitude, a
    distinct field."""
    from organoid.fem import compat
    from organoid.numerics.deflation import DeflationOptions
    from organoid.stroh import critical_threshold
    out = compat.MPI.COMM_WORLD.bcast(tmp_path / "d", root=0)
    rc = main(["distinct", *ARGS, "--g", "1.76", "--radial", "--count", "3",
               "--out", str(out)])
    info = json.loads((out / "run.json").read_text())
    assert rc == 0, info.get("message")
    assert info["status"] == "completed" and info["n_states"] == 3
    radial, up, down = info["states"]
    assert radial["guess"] == "start" and not radial["stable"]
    assert radial["negative_directions"] > 0 and radial["eigen_check"] == 1
    assert up["guess"].startswith("+") and down["guess"].startswith("-")
    m_cr = critical_threshold(0.9, 0.0).m_cr
    for w in (up, down):
        assert w["stable"] and w["m_dominant"] == m_cr and w["sulci"] == m_cr
        assert w["delta_r"] > 1e3 * radial["delta_r"] and w["energy"] < radial["energy"]
    assert down["energy"] == pytest.approx(up["energy"], rel=1e-9)
    assert down["delta_r"] == pytest.approx(up["delta_r"], rel=1e-6)
    # distinct in the deflation norm: far beyond its tolerance of a known state
    d = info["distances"]
    tol = DeflationOptions().distinct_rtol
    assert all(d[i][j] == d[j][i] and (d[i][j] > 0) == (i != j)
               for i in range(3) for j in range(3))
    assert min(d[0][1], d[0][2], d[1][2]) > 1e3 * tol
    assert down["distance_nearest_earlier"] == pytest.approx(min(d[2][0], d[2][1]))
    with open(out / "states.csv") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["state"]) for r in rows] == [0, 1, 2]
    assert float(rows[1]["delta_r"]) == pytest.approx(up["delta_r"])
    assert [a["outcome"] for a in info["attempts"]].count("new") == 3


def test_a_start_newton_cannot_solve_is_a_failure_said_so(tmp_path, capsys):
    """Newton limited to one iteration cannot make the interpolated radial state an FE
    equilibrium: status failed, exit 1, one line naming the output that is kept."""
    from organoid.fem import compat
    out = compat.MPI.COMM_WORLD.bcast(tmp_path / "d", root=0)
    rc = main(["distinct", *ARGS, "--g", "1.77", "--radial", "--count", "2",
               "--petsc-option", "organoid_deflation_snes_max_it=1", "--out", str(out)])
    assert rc == 1
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and info["states"] == []
    assert "radial" in info["message"]
    err = capsys.readouterr().err.strip().splitlines()
    if compat.MPI.COMM_WORLD.rank == 0:
        assert len(err) == 1 and str(out) in err[0], err
    with open(out / "states.csv") as f:
        assert len(list(csv.DictReader(f))) == 0
