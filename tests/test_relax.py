"""`organoid relax` (organoid.drivers.relax) on the coarse mesh at (0.9, 0): past the Stroh
threshold the radial state is a saddle; the descent never raises the energy and lands on a
stable state, here the wrinkle with the Stroh critical wavenumber (g = 1.76 lies inside
the stable range of the coarse wrinkle branch, tests/test_beyond.py)."""
import csv
import json

import numpy as np
import pytest

from _helpers import assert_one_line_naming

from organoid.cli import main

pytestmark = pytest.mark.fem

ARGS = ["--alpha-R", "0.9", "--resolution", "coarse", "--xdmf-every", "-1", "--no-progress"]


def _rows(out):
    with open(out / "observables.csv") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def relaxed(tmp_path_factory):
    from organoid.fem import compat
    out = tmp_path_factory.mktemp("relax") / "run"
    out = compat.MPI.COMM_WORLD.bcast(out, root=0)
    rc = main(["relax", *ARGS, "--g", "1.76", "--switch", "--out", str(out)])
    return rc, out


def test_switch_lands_on_the_stable_wrinkle(relaxed):
    from organoid.stroh import critical_threshold
    rc, out = relaxed
    assert rc == 0
    info = json.loads((out / "run.json").read_text())
    final = info["final"]
    assert info["status"] == "completed" and final["stable"] is True
    assert final["negative_directions"] == 0
    m_cr = critical_threshold(0.9, 0.0).m_cr
    assert final["sulci"] == m_cr and final["m_dominant"] == m_cr
    rows = _rows(out)
    assert len(rows) == info["steps"]
    e = np.array([float(r["energy_num"]) for r in rows])
    # the descent never raises the energy; it starts unstable and ends stable
    assert np.all(np.diff(e) <= 1e-12 * abs(e[0]))
    assert int(rows[0]["negative_directions"]) > 0 and rows[-1]["stable"] == "1"
    assert final["delta_r"] > 100 * float(rows[0]["delta_r"])


def test_from_a_saved_state_of_the_same_stable_wrinkle(relaxed, tmp_path_factory):
    """A stable state of a postbuckle run, read back with --from: the descent ends at once
    (the state is already a stable equilibrium) with the run's delta_r."""
    from organoid.fem import compat
    base = compat.MPI.COMM_WORLD.bcast(tmp_path_factory.mktemp("from"), root=0)
    pb = base / "pb"
    rc = main(["postbuckle", *ARGS, "--alpha-gamma", "0", "--g-max", "1.9", "--switch",
               "--stop-delta-r", "0.03", "--max-steps", "60", "--save-states",
               "--out", str(pb)])
    assert rc == 0
    rows = _rows(pb)
    k = max(i for i, r in enumerate(rows) if r["stable"] == "1" and float(r["delta_r"]) > 0.01)
    g = float(rows[k]["g"])
    out = base / "relax"
    rc = main(["relax", *ARGS, "--g", repr(g), "--from", str(pb), "--row", str(k),
               "--out", str(out)])
    assert rc == 0
    info = json.loads((out / "run.json").read_text())
    assert info["start"] == {"type": "from", "source": str(pb), "row": k, "polished": True}
    assert info["final"]["stable"] and info["steps"] <= 3
    assert info["final"]["delta_r"] == pytest.approx(float(rows[k]["delta_r"]), rel=1e-6)


@pytest.mark.parametrize("extra, flag", [
    (["--g", "1.76", "--switch", "--row", "3"], "--row"),
    (["--g", "1.76", "--from", "nowhere"], "--from"),
    (["--g", "0.5", "--switch"], "--g"),
    (["--g", "1.76", "--switch", "--push", "-1"], "--push"),
    (["--g", "1.76", "--from", "nowhere", "--row", "0"], "--from"),
])
def test_bad_inputs_one_line_exit_2(extra, flag, tmp_path, capsys):
    rc = main(["relax", *ARGS, *extra, "--out", str(tmp_path / "o")])
    assert_one_line_naming(rc, capsys, flag)
    assert not (tmp_path / "o").exists()
