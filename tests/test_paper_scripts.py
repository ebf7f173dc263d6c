"""The paper scripts (paper/*.py, run as `python paper/<name>.py`, importing each other as
top-level modules): no import cycle among them, and nothing defined below a main guard (a
script importing another would otherwise see a module that depends on how it was run).

The graph is read from the source, imports inside functions included, so a lazy import
cannot hide an edge.  Nothing is imported or run.
"""
import ast
from pathlib import Path

from _helpers import cycles

PAPER = Path(__file__).resolve().parents[1] / "paper"
SCRIPTS = {p.stem: p for p in sorted(PAPER.glob("*.py"))}


def paper_imports(path: Path) -> set:
    """The paper modules that the file imports."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and not node.level:
            names = [node.module or ""]
        else:
            continue
        out.update(n.split(".")[0] for n in names if n.split(".")[0] in SCRIPTS)
    return out


def test_cycle_finder_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c", "a"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_paper_scripts_import_each_other():
    # the graph is not empty: the check below is about real edges
    graph = {name: paper_imports(path) - {name} for name, path in SCRIPTS.items()}
    assert "_common" in set().union(*graph.values())


def test_no_import_cycle_among_paper_scripts():
    graph = {name: paper_imports(path) - {name} for name, path in SCRIPTS.items()}
    found = cycles(graph)
    assert not found, "import cycles: " + "; ".join(" -> ".join(c) for c in found)


def _is_main_guard(node) -> bool:
    return (isinstance(node, ast.If) and isinstance(node.test, ast.Compare)
            and ast.unparse(node.test).replace("'", '"') == '__name__ == "__main__"')


def test_nothing_below_a_main_guard():
    bad = []
    for name, path in SCRIPTS.items():
        body = ast.parse(path.read_text()).body
        guards = [i for i, node in enumerate(body) if _is_main_guard(node)]
        if guards:
            bad += [f"{name}.py:{node.lineno}" for node in body[guards[0] + 1:]]
    assert not bad, "statements below `if __name__ == \"__main__\"`: " + ", ".join(bad)
