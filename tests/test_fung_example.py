"""The docs' worked example ("a tissue that is not shipped", a Fung-type exponential W),
run verbatim: the code block is extracted from docs/theory/changing-physics.md (between the
`fung_example` markers, filled by paper/update_readme.py from paper/figures/fung_example.md)
and must be the CODE of paper/fung_example.py, which produced the numbers shown next to it.

FE (coarse polar mesh, Hessian eigenvalue) within 0.5 % of the generalised Stroh threshold
(the same W1/W11 route), with the same wavenumber."""
import contextlib
import io
import pathlib
import re
import sys

import pytest

pytestmark = pytest.mark.fem

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "theory" / "changing-physics.md"


def page_block() -> str:
    text = PAGE.read_text()
    sec = re.search(r"<!-- BEGIN fung_example -->(.*?)<!-- END fung_example -->", text, re.S)
    assert sec, f"{PAGE.name} has no fung_example block (run paper/update_readme.py)"
    code = re.search(r"```python\n(.*?)```", sec.group(1), re.S)
    assert code, "no python code block in the page's fung_example section"
    return code.group(1)


def test_page_block_is_the_script_code():
    sys.path.insert(0, str(ROOT / "paper"))
    try:
        import fung_example
    finally:
        sys.path.remove(str(ROOT / "paper"))
    code = page_block()
    assert code == fung_example.CODE
    assert len(code.strip().splitlines()) <= 15


def test_fung_example_fe_matches_stroh():
    ns = {}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(page_block(), f"{PAGE.name} fung_example", "exec"), ns)  # noqa: S102
    stroh, fe = ns["stroh"], ns["fe"]
    info = out.getvalue()
    # the W1/W11 route: the Stroh threshold check_threshold compared with is the same one
    assert fe.g_cr_stroh == stroh.g_cr and fe.m_cr_stroh == stroh.m_cr
    assert abs(fe.rel_diff) < 5e-3, info
    assert fe.m_cr == stroh.m_cr, info
    # a stiffening tissue: buckles before the neo-Hookean one at the same point
    from organoid.stroh import critical_threshold
    assert stroh.g_cr < critical_threshold(0.9, 0.5).g_cr
    # the numbers the page shows are those the block prints
    text = PAGE.read_text()
    assert info.strip() in text
