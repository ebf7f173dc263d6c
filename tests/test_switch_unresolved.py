"""`organoid postbuckle --switch` from an FE critical point the mesh does not resolve
(organoid.drivers.radial.threshold_mismatch: more than 2 % from the Stroh threshold, e.g.
m = 1 at 2.30183 against Stroh's m = 53 at 2.51075 at (0.95, 1) on the coarse mesh) refuses
to switch, as `organoid koiter` does: one line, exit status 1, and run.json says why
(failure_reason threshold_mismatch, critical_point with the sentence).  The coarse mesh
resolves the critical mode at (0.9, 0), so the mismatch is made to hold there: the test is
of what the run does with it (the sentence itself: tests of threshold_mismatch)."""
import json

import pytest

from _helpers import assert_one_line_naming

from organoid.cli import main

pytestmark = [pytest.mark.fem, pytest.mark.mpi]

WHY = "the FE critical point lies far from the Stroh threshold (made to)"


def test_a_switch_from_an_unresolved_mode_is_refused(tmp_path, capsys, monkeypatch):
    import organoid.drivers.branch as branch
    from organoid.fem import compat
    seen = []

    def mismatch(g_fe, m_fe, g_stroh, m_stroh, mesh, **kw):
        seen.append((g_fe, m_fe, g_stroh, m_stroh, mesh))
        return WHY

    monkeypatch.setattr(branch, "threshold_mismatch", mismatch)
    out = compat.MPI.COMM_WORLD.bcast(tmp_path / "run", root=0)
    rc = main(["postbuckle", "--alpha-R", "0.9", "--alpha-gamma", "0", "--resolution",
               "coarse", "--switch", "--g-max", "1.9", "--xdmf-every", "-1", "--no-progress",
               "--out", str(out)])
    assert_one_line_naming(rc, capsys, WHY, status=1)
    [(g_fe, m_fe, g_stroh, m_stroh, mesh)] = seen
    assert mesh == "polar coarse" and m_stroh == 7
    assert g_fe == pytest.approx(g_stroh, rel=0.02)   # the coarse mesh's own, resolved
    compat.MPI.COMM_WORLD.barrier()   # rank 0 writes run.json
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and info["failure_reason"] == "threshold_mismatch"
    assert info["critical_point"] == {"g_c": g_fe, "m": m_fe, "mismatch": WHY}
    assert WHY in info["message"] and info["g_reached"] is None
