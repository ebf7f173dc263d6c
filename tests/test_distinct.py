"""`organoid distinct` (organoid.drivers.distinct): distinct equilibria at a fixed g by
deflated Newton, on the coarse mesh at (0.9, 0) without contact.  Just past the Stroh
threshold, from the radial state (an unstable equilibrium) pushed along its lowest
eigenvector, deflation must find a state other than the radial one: the radial state is
the first known solution, and the deflated Newton cannot converge to it again."""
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


@pytest.mark.slow
def test_from_the_radial_state_deflation_finds_another_state(tmp_path):
    from organoid.fem import compat
    from organoid.numerics.deflation import DeflationOptions
    out = compat.MPI.COMM_WORLD.bcast(tmp_path / "d", root=0)
    rc = main(["distinct", *ARGS, "--g", "1.77", "--radial", "--count", "2",
               "--out", str(out)])
    info = json.loads((out / "run.json").read_text())
    assert rc == 0, info.get("message")
    states = info["states"]
    assert info["status"] == "completed" and len(states) == 2
    radial, other = states
    assert radial["guess"] == "start" and radial["negative_directions"] > 0
    assert not radial["stable"]
    assert other["delta_r"] > 100 * radial["delta_r"]
    # distinct in the deflation norm: far beyond its tolerance of a known state
    d = info["distances"]
    assert d[0][1] == d[1][0] and d[0][0] == 0.0
    assert d[0][1] > 1e3 * DeflationOptions().distinct_rtol
    assert other["distance_nearest_earlier"] == pytest.approx(d[0][1])
    with open(out / "states.csv") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["state"]) for r in rows] == [0, 1]
    assert float(rows[1]["delta_r"]) == pytest.approx(other["delta_r"])
    assert int(rows[1]["negative_directions"]) == other["negative_directions"]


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
