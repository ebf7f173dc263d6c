"""The layering of the package: physics -> numerics -> drivers -> commands, imports pointing
downwards only, no import cycle, and the numerics never loading the command line.

The import graph is read from the source (every `import`/`from ... import` of an organoid
module, at module level or inside functions), so a lazy import cannot hide an upward edge.
"""
import ast
import functools
import subprocess
import sys
from pathlib import Path

import pytest
from _helpers import cycles

import organoid

PKG = Path(organoid.__file__).resolve().parent

# Lowest first.  A module may import modules of its own layer or of a lower one.
LAYERS = {
    "util": ["organoid", "organoid.progress", "organoid.params", "organoid.paths",
             "organoid.signals"],
    "physics": ["organoid.materials", "organoid.tissue", "organoid.base", "organoid.stroh",
                "organoid.threshold_scan",
                "organoid.stroh_*", "organoid.sphere_*", "organoid.fem.tags",
                "organoid.fem.energy"],
    # generic numerics: know no organoid (and DOLFINx-version calls, fem.compat)
    "numerics": ["organoid.numerics", "organoid.numerics.*", "organoid.fem",
                 "organoid.fem.compat"],
    "organoid FE": ["organoid.fem.*"],
    "drivers": ["organoid.drivers", "organoid.drivers.*", "organoid.sweep", "organoid.demo",
                "organoid.phasemap", "organoid.infer"],
    "commands": ["organoid.commands", "organoid.commands.*", "organoid.cli",
                 "organoid.__main__", "organoid.mpilaunch"],
}
ORDER = list(LAYERS)


def module_name(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def layer_of(name: str) -> str:
    best = None
    for layer, patterns in LAYERS.items():
        for pat in patterns:
            exact = not pat.endswith("*")
            if (exact and name == pat) or (not exact and name.startswith(pat[:-1])
                                           and name != pat[:-2]):
                # exact names win over wildcards (organoid.fem.energy is physics)
                score = (1 if exact else 0, len(pat))
                if best is None or score > best[0]:
                    best = (score, layer)
    assert best is not None, f"{name} is in no layer: add it to LAYERS"
    return best[1]


def imports_of(path: Path, name: str) -> set:
    """organoid modules imported by the file (resolved relative imports)."""
    tree = ast.parse(path.read_text())
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] == "organoid")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod.split(".")[0] != "organoid":
                continue
            out.add(mod)
            for a in node.names:  # `from . import compat` imports a module
                if (PKG.parent / (mod.replace(".", "/") + "/" + a.name + ".py")).exists() or \
                        (PKG.parent / mod.replace(".", "/") / a.name / "__init__.py").exists():
                    out.add(f"{mod}.{a.name}")
    return out


@functools.lru_cache(maxsize=None)  # read once: the checks below ask for it per edge
def graph() -> dict:
    g = {}
    for path in PKG.rglob("*.py"):
        name = module_name(path)
        g[name] = {m for m in imports_of(path, name) if m != name}
    return g


def test_every_module_has_a_layer():
    for name in graph():
        layer_of(name)


def test_imports_point_downwards():
    bad = []
    for name, deps in graph().items():
        lo = ORDER.index(layer_of(name))
        for d in deps:
            if d not in graph():
                continue
            if ORDER.index(layer_of(d)) > lo:
                bad.append(f"{name} ({layer_of(name)}) imports {d} ({layer_of(d)})")
    assert not bad, "\n".join(sorted(bad))


def test_generic_numerics_know_no_organoid():
    """organoid.numerics imports nothing of the organoid (physics, meshes, spaces, energy):
    only itself and the DOLFINx-version calls of organoid.fem.compat."""
    allowed = {"organoid.fem.compat", "organoid.fem"}
    bad = [f"{name} imports {d}" for name, deps in graph().items()
           if name.startswith("organoid.numerics") for d in deps
           if not d.startswith("organoid.numerics") and d not in allowed]
    assert not bad, "\n".join(sorted(bad))


def test_no_import_cycle():
    g = graph()
    # a package's __init__ is imported by its submodules implicitly; only explicit edges
    found = cycles({n: {d for d in deps if d in g} for n, deps in g.items()})
    assert not found, "import cycles: " + "; ".join(" -> ".join(c) for c in found)


NUMERICS_AND_DRIVERS = sorted(n for n in graph() if layer_of(n) in ("physics", "numerics",
                                                                   "organoid FE", "drivers"))


def test_numerics_never_load_the_command_line():
    """Importing any module below the commands loads neither organoid.cli nor the commands
    package (checked in a fresh interpreter, on sys.modules).  Not marked `fem`: it runs
    once, serially (a fresh interpreter cannot initialise MPI inside an mpirun rank)."""
    pytest.importorskip("dolfinx")
    code = ("import importlib, sys\n"
            f"for name in {NUMERICS_AND_DRIVERS!r}:\n"
            "    importlib.import_module(name)\n"
            "bad = sorted(m for m in sys.modules if m == 'organoid.cli' or "
            "m.startswith('organoid.commands'))\n"
            "print(' '.join(bad))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "", f"loaded: {out}"


def test_linear_commands_do_not_load_dolfinx():
    """`organoid threshold` works without DOLFINx: its import chain never loads it."""
    code = ("import sys\nimport organoid.commands.threshold, organoid.cli\n"
            "print('dolfinx' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "False"
