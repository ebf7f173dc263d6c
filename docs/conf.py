"""Sphinx configuration of the organoid documentation (`make docs`).

Markdown pages via myst-parser, the literate demos of demos/ via sphinx-gallery (executed
unless the build passes `-D plot_gallery=0`), the API pages via autodoc.  Two pages are
written at build time from the code, so that they cannot drift from it: cli.md from the
argparse parsers of organoid.cli, and _generated/benchmarks.md from the docstrings of the
scripts in benchmarks/.
"""
from __future__ import annotations

import ast
import pathlib
import sys

DOCS = pathlib.Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))

project = "organoid"
author = "organoid contributors"
copyright = "organoid contributors, MIT License"

extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx_gallery.gen_gallery"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "_generated", "**.ipynb_checkpoints", "auto_demos/*.ipynb",
                    "auto_demos/*.py", "auto_demos/*.md5", "auto_demos/*.zip"]
html_theme = "alabaster"
html_static_path: list[str] = []
myst_heading_anchors = 3

# The API pages: one list, written into api.md at build time.  A module that does not exist
# (yet, or any more) is left out, so that the list can name both sides of a move.
API_MODULES = {
    "Physics": ["organoid.params", "organoid.materials", "organoid.tissue", "organoid.base",
                "organoid.stroh", "organoid.stroh_hamiltonian", "organoid.stroh_compound",
                "organoid.threshold_scan",
                "organoid.fem.energy"],
    "Numerics": [f"organoid.numerics.{m}" for m in
                 ("newton", "continuation", "arclength", "branch", "koiter", "stability",
                  "forms", "petsctools", "transfer")]
               + ["organoid.fem.problem", "organoid.fem.mesh", "organoid.fem.spaces",
                  "organoid.fem.solver",
                  "organoid.fem.continuation", "organoid.fem.arclength", "organoid.fem.koiter",
                  "organoid.fem.stability", "organoid.fem.forms", "organoid.fem.observables",
                  "organoid.fem.imperfection", "organoid.fem.transfer",
                  "organoid.fem.petsctools", "organoid.fem.compat"],
    "Drivers": ["organoid.drivers.postbuckle", "organoid.drivers.branch",
                "organoid.drivers.radial", "organoid.drivers.adapt", "organoid.sweep",
                "organoid.phasemap", "organoid.infer", "organoid.demo"],
    "Command line": ["organoid.cli"],
}


def _exists(module: str) -> bool:
    import importlib.util
    try:
        return importlib.util.find_spec(module) is not None
    except ModuleNotFoundError:
        return False


autodoc_default_options = {"members": True, "undoc-members": False}
autodoc_member_order = "bysource"

sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "demos"),
    "gallery_dirs": str(DOCS / "auto_demos"),
    "filename_pattern": r"demo_",  # execute every demo (the default runs only plot_*.py)
    "download_all_examples": False,
    "remove_config_comments": True,
    "matplotlib_animations": False,
}


def _cli_page() -> str:
    """The reference of every command, from the parsers the command line itself builds."""
    from organoid import cli

    lines = ["# Command-line reference", "",
             "Generated at build time from the argparse parsers (`organoid.cli.COMMANDS`, "
             "one module of `organoid.commands` per command); `organoid COMMAND --help` "
             "prints the same text.", "", "```text", cli.build_parser().format_help().rstrip(),
             "```", ""]
    for name in cli.COMMANDS:
        parser = cli.build_parser(name)
        sub = next(a for a in parser._actions if a.dest == "command").choices[name]
        lines += [f"## organoid {name}", "", "```text", sub.format_help().rstrip(), "```", ""]
    return "\n".join(lines)


def _benchmarks_page() -> str:
    """What each benchmark script measures: its own docstring."""
    lines = []
    for script in sorted((ROOT / "benchmarks").glob("*.py")):
        doc = ast.get_docstring(ast.parse(script.read_text())) or ""
        lines += [f"### benchmarks/{script.name}", "", "```text", doc.rstrip(), "```", ""]
    return "\n".join(lines)


def _api_page() -> str:
    lines = ["# API", "", "The main modules, with their docstrings (module lists: "
             "`API_MODULES` in docs/conf.py).", ""]
    for section, modules in API_MODULES.items():
        lines += [f"## {section}", ""]
        for mod in filter(_exists, modules):
            lines += [f"### {mod}", "", "```{eval-rst}", f".. automodule:: {mod}", "```", ""]
    return "\n".join(lines)


def _write_if_changed(path: pathlib.Path, text: str) -> None:
    # unchanged files keep their mtime, so that incremental builds do not re-read them
    if not path.exists() or path.read_text() != text:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def generate_pages(app=None) -> None:
    _write_if_changed(DOCS / "cli.md", _cli_page())
    _write_if_changed(DOCS / "api.md", _api_page())
    _write_if_changed(DOCS / "_generated" / "benchmarks.md", _benchmarks_page())


def literal_docstring(app, what, name, obj, options, lines):
    """Docstrings are plain text written for `help()`: show them verbatim, not as reST."""
    if lines:
        lines[:] = ["::", ""] + ["    " + ln for ln in lines] + [""]


def gallery_flag_as_bool(app, config):
    """`-D plot_gallery=0` arrives as a string; make it the bool the option is declared as,
    before Sphinx's type check warns (an error under -W)."""
    if isinstance(config.plot_gallery, str):
        config.plot_gallery = config.plot_gallery.strip().lower() not in ("0", "false", "no", "")


def setup(app):
    app.connect("config-inited", gallery_flag_as_bool, priority=100)
    app.connect("autodoc-process-docstring", literal_docstring)
    # priority < 500: before sphinx-gallery's own builder-inited handler
    app.connect("builder-inited", generate_pages, priority=400)
