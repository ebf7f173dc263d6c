"""The documentation: every generated block of a docs page is what paper/update_readme.py
writes from the committed data (a page that disagrees with its data fails here), and the site
builds with Sphinx with warnings as errors.

Not marked `fem`, so it runs once (serially), not again under mpirun; the build imports the
FE command modules (the CLI reference) and skips without DOLFINx.
"""
import pathlib
import subprocess
import sys

import pytest
from _helpers import load_update_readme

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


U = load_update_readme()
PAGES = U.pages()


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(DOCS)) for p in PAGES])
def test_generated_blocks_agree_with_the_data(page):
    for name, (now, generated) in U.blocks(page).items():
        if generated is None:  # a code example kept between markers, not generated
            continue
        assert now == generated, (f"{page.relative_to(ROOT)}: block {name} differs from "
                                  f"paper/figures (run `make readme`)")


def test_every_table_is_on_a_page():
    """Every measured table of paper/figures and every formatter has its place in the docs."""
    names = {n for p in PAGES for n, (_, gen) in U.blocks(p).items() if gen is not None}
    tables = {p.stem for p in U.FIG.glob("*.md")} | set(U.GENERATED)
    assert tables <= names, tables - names


def test_block_headings_follow_their_section():
    # a table's top heading one level below the section it sits in (Sphinx warns otherwise)
    assert U._shift_headings("# A\n\ntext\n\n## B", 2) == "### A\n\ntext\n\n#### B"
    assert U._shift_headings("no heading", 3) == "no heading"


def test_sphinx_build_has_no_warnings(tmp_path):
    for mod in ("sphinx", "myst_parser", "sphinx_gallery", "dolfinx"):
        pytest.importorskip(mod)
    # the demo itself runs in tests/test_demos.py: here the gallery is rendered, not executed
    res = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-E", "-q",
                          "-b", "html", "-D", "plot_gallery=0", "-d", str(tmp_path / "doctrees"),
                          str(DOCS), str(tmp_path / "html")],
                         cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr[-5000:]
    html = tmp_path / "html"
    for page in ("index", "cli", "api", "errata", "results/beyond", "theory/model",
                 "auto_demos/demo_postbuckling"):
        assert (html / f"{page}.html").exists(), page
    # the CLI reference is every command's own --help
    cli = (html / "cli.html").read_text()
    from organoid import cli as cli_module
    for name in cli_module.COMMANDS:
        assert f"organoid {name}" in cli, name
    assert "--petsc-option" in cli and "--folds" in cli
