"""Copy the measured tables under paper/figures/*.md into README.md between markers
``<!-- BEGIN name -->`` and ``<!-- END name -->``, so that every number the README shows
was produced by the package.  Run after the figure scripts: `make readme`."""
from __future__ import annotations

import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
FIG = ROOT / "paper" / "figures"


def update(readme: pathlib.Path = ROOT / "README.md") -> list[str]:
    text = readme.read_text()
    done = []
    for name in re.findall(r"<!-- BEGIN (\S+) -->", text):
        src = FIG / f"{name}.md"
        if not src.exists():
            continue
        block = src.read_text().strip()
        text = re.sub(rf"(<!-- BEGIN {re.escape(name)} -->\n).*?(\n<!-- END {re.escape(name)} -->)",
                      lambda m: m.group(1) + block + m.group(2), text, flags=re.S)
        done.append(name)
    readme.write_text(text)
    return done


if __name__ == "__main__":
    names = update()
    print("updated README blocks:", ", ".join(names) if names else "none")
    sys.exit(0)
