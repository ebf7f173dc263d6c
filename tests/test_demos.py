"""The literate demos run top to bottom (coarse mesh), as a newcomer would run them."""
import runpy
from pathlib import Path

import pytest

pytestmark = pytest.mark.fem

DEMOS = Path(__file__).resolve().parents[1] / "demos"


def test_postbuckling_demo(monkeypatch, capsys):
    monkeypatch.setenv("ORGANOID_DEMO_RESOLUTION", "coarse")
    runpy.run_path(str(DEMOS / "demo_postbuckling.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "continuation completed" in out
    assert "the state is stable" in out or "the state is unstable" in out
