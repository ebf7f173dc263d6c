"""Write the generated parts of the documentation and of README.md, between the markers
``<!-- BEGIN name -->`` and ``<!-- END name -->``, so that every number they show was
produced by the package (`make readme`, after the figure scripts).

* docs/**/*.md: block NAME is the measured table paper/figures/NAME.md (or a formatter of
  paper/figures/NAME.json, `GENERATED`), with its figure paths made relative to the page and
  its headings shifted below the section the block sits in.  Blocks with neither (code
  examples kept between markers so that tests can run them) are left alone.
* README.md: block `readme_commands` is the commands of `README_COMMANDS` with what they
  print now (`--no-commands` skips them: two need DOLFINx and take ~20 s); the blocks of
  `README_GENERATED` are formatters of the committed data (the answer past the threshold,
  from paper/figures/findings.json by paper/findings.py).

tests/test_docs.py checks that every page's blocks are what this script writes from the
committed data; tests/test_readme.py that the README's commands still print what it shows.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import re
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[1]
FIG = ROOT / "paper" / "figures"
DOCS = ROOT / "docs"
README = ROOT / "README.md"
MARKERS = re.compile(r"<!-- BEGIN (\S+) -->\n?(.*?)<!-- END \1 -->", re.S)

# (what it shows, arguments of `organoid`): cheap commands, deterministic output
README_COMMANDS = [
    ("The threshold of the paper's model (Stroh, Section 4): g_cr, m_cr and the g_m table",
     ["threshold", "--alpha-R", "0.9", "--alpha-gamma", "0.5", "--m-max", "8"]),
    ("Another tissue and growth law: a strain-stiffening Gent tissue growing in the hoop "
     "direction only", ["threshold", "--alpha-R", "0.9", "--material", "gent", "--gent-Jm",
                        "10", "--growth", "tangential", "--m-max", "12"]),
    ("The surface tension of an organoid of the wild-type's size and stiffness with 5 folds",
     ["infer", "--folds", "5", "--R-o", "400e-6", "--R-i", "360e-6", "--mu", "900"]),
    ("The finite-element check: the Hessian's threshold (DOLFINx, SLEPc) against Stroh's",
     ["check-threshold", "--alpha-R", "0.9", "--alpha-gamma", "0.5", "--resolution",
      "coarse"]),
    ("Past the threshold: Koiter's weakly nonlinear analysis at the FE critical point",
     ["koiter", "--alpha-R", "0.9", "--alpha-gamma", "0.5", "--resolution", "coarse"]),
]
FE_COMMANDS = {"check-threshold", "koiter"}  # need DOLFINx


def _linear_summary(fig: str) -> str | None:
    src = FIG / "linear_summary.json"
    if not src.exists():
        return None
    d = json.loads(src.read_text())
    rows = ["| quantity | alpha_R | organoid | paper (Sec. 4.4 text) |", "|---|---|---|---|"]
    labels = {"g_cr_at_alpha_gamma_0": "g_cr at alpha_gamma = 0",
              "alpha_gamma_tr": "alpha_gamma^tr (surface -> interface)",
              "g_cr_below_transition": "g_cr just below the transition"}
    for key, label in labels.items():
        for aR in ("alpha_R=0.9", "alpha_R=0.95"):
            ours = d["computed"][aR].get(key)
            quote = d["paper_quotes"][aR].get(key)
            rows.append(f"| {label} | {aR.split('=')[1]} | {ours:.4f} | {quote} |")
    return "\n".join(rows) + (
        "\n\n![fixalphaR](FIG/fixalphaR.png)\n![agcr_vs_ar](FIG/agcr_vs_ar.png)"
        "\n![fixalphagamma](FIG/fixalphagamma.png)"
        "\n![parametricplot](FIG/parametricplot.png)"
        "\n![confronto](FIG/confronto.png)")


def _g(v, computed: bool = True) -> str:
    if not computed:
        return "not computed"
    return "never" if v is None else f"{v:.5f}"


def _stable(v) -> str:
    return "not computed" if v is None else ("stable" if v else "unstable")


def _postbuckling_summary(fig: str) -> str | None:
    src = FIG / "postbuckling_summary.json"
    if not src.exists():
        return None
    d = json.loads(src.read_text())
    rows = ["| alpha_gamma | element, mesh | dofs | Stroh g_cr (m) | FE onset | rel. | "
            "m of buckled state | Newton stops at (reason) | unstable from g | "
            "last state | thicker at | E_num/E_th at end |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for ag, r in sorted(d["runs"].items(), key=lambda kv: float(kv[0])):
        rows.append(
            f"| {float(ag):g} | {r['element']}, {r['mesh']['kind']} {r['mesh']['resolution']} | "
            f"{r['dofs']} | {r['stroh_g_cr']:.5f} ({r['stroh_m_cr']}) | {r['fe_onset']:.5f} | "
            f"{100 * r['onset_relative_to_stroh']:+.2f} % | {r['m_dominant_last']} | "
            f"{r['g_reached']:.5f} ({r.get('failure_reason') or r['status']}) | "
            f"{_g(r.get('g_first_unstable'), 'g_first_unstable' in r)} | "
            f"{_stable(r.get('last_state_stable'))} | "
            f"{r['thicker_at_last']} | {r['E_num_over_E_th_last']:.5f} |")
    onset = next(iter(d["runs"].values()))["onset_definition"]
    return "\n".join(rows) + f"\n\nFE onset: {onset}." + (
        "\n\n![deformazione](FIG/deformazione.png)"
        "\n![ampiezza](FIG/ampiezza.png)\n![energia](FIG/energia.png)"
        "\n![thick_cortex](FIG/thick_cortex.png)")


DISTINCT_RUN = FIG / "beyond" / "distinct_aR0.9_ag0_coarse" / "run.json"
# below this delta_r a state's wavenumber and furrows are the mesh's ripple, not shown
FLAT_DELTA_R = 1e-3


def _num(v, fmt: str) -> str:
    return "—" if v is None or v == "" or v != v else format(v, fmt)


def distinct_statement(info: dict) -> str:
    """The sentence on the distinct states of a `organoid distinct` run.json: the state of
    lowest energy, and how far the next stable state's energy lies above it."""
    states = sorted(info["states"], key=lambda s: s["energy"])
    low = states[0]
    text = (f"Of the {len(states)} distinct states found, the lowest in energy is the "
            f"m = {low['m_dominant']} state with {low['sulci']} sulci (delta_r "
            f"{low['delta_r']:.4f}; from {low['start']}; "
            f"{'stable' if low['stable'] else 'unstable'}), energy {low['energy']:.10f}")
    nxt = next((t for t in states[1:] if t["stable"]), None)
    if nxt is not None:
        text += (f"; the next stable state, m = {nxt['m_dominant']} with {nxt['sulci']} sulci "
                 f"(delta_r {nxt['delta_r']:.4f}; from {nxt['start']}), lies "
                 f"{nxt['energy'] - low['energy']:.3e} above it")
    return text + "."


def _distinct_states(fig: str) -> str | None:
    if not DISTINCT_RUN.exists():
        return None
    info = json.loads(DISTINCT_RUN.read_text())
    p = info["params"]
    rows = [f"Generated by paper/update_readme.py from "
            f"paper/figures/beyond/{DISTINCT_RUN.parent.name}/run.json "
            f"(`python paper/run_beyond.py --distinct {DISTINCT_RUN.parent.name}`): the "
            f"distinct equilibria `organoid distinct` finds by deflation at g = {info['g']:g}, "
            f"alpha_R = {p['alpha_R']:g}, alpha_gamma = {p['alpha_gamma']:g}, "
            f"{info['mesh']['resolution']} mesh, contact {info['contact']}, status "
            f"{info['status']}, in the order found.  Stability: both symmetry sectors of the "
            f"half disk (negative directions symmetric + antisymmetric); distance: to the "
            f"nearest state found before it, in the deflation norm "
            f"(int |u - u_i|^2 dV)^(1/2); m and sulci not shown where delta_r < "
            f"{FLAT_DELTA_R:g}.",
            "",
            "| state | start | guess | energy | delta_r | m | sulci | stable | negative "
            "directions | lambda_min (sector) | contact pairs | distance |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for t in info["states"]:
        anti = t.get("negative_directions_antisymmetric") or 0
        flat = t["delta_r"] < FLAT_DELTA_R
        rows.append(
            f"| {t['state']} | {t['start']} | {t['guess']} | {t['energy']:.10f} | "
            f"{t['delta_r']:.2e} | {'—' if flat else t['m_dominant']} | "
            f"{'—' if flat else t['sulci']} | "
            f"{'yes' if t['stable'] else 'no'} | {t['negative_directions'] - anti} + {anti} | "
            f"{_num(t.get('lambda_min'), '.4g')} ({t.get('lambda_min_sector') or '—'}) | "
            f"{t['contact_pairs']} | {_num(t.get('distance_nearest_earlier'), '.4f')} |")
    return "\n".join(rows) + "\n\n" + distinct_statement(info)


def _script(name: str):
    """paper/NAME.py as a module (its formatter of paper/figures/NAME.json)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location(name, ROOT / "paper" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _from_findings(formatter: str, script: str = "findings"):
    """A formatter of paper/figures/findings.json by <script>.<formatter> (paper/SCRIPT.py)."""
    def block(fig: str) -> str | None:
        src = FIG / "findings.json"
        if not src.exists():
            return None
        return getattr(_script(script), formatter)(json.loads(src.read_text()))
    return block


def _from_json(name: str):
    """The block `markdown(data)` of paper/NAME.py writes from paper/figures/NAME.json."""
    def block(fig: str) -> str | None:
        src = FIG / f"{name}.json"
        if not src.exists():
            return None
        return _script(name).markdown(json.loads(src.read_text())).strip()
    return block


GENERATED = {"linear_summary": _linear_summary, "postbuckling_summary": _postbuckling_summary,
             "sphere_3d_check": _from_json("sphere_3d_check"),
             "findings_answer": _from_findings("answer_markdown"),
             "findings_convergence": _from_findings("convergence_markdown"),
             "morphology_map": _from_findings("markdown", "fig_morphology_map"),
             "distinct_states": _distinct_states, "crease": _from_json("crease")}
# README.md's blocks generated from the data (paths relative to the repository root)
README_GENERATED = {"readme_answer": _from_findings("readme_markdown")}


def pages() -> list[pathlib.Path]:
    """The documentation's Markdown sources (not the build output)."""
    skip = {"_build", "auto_demos", "_generated"}
    return sorted(p for p in DOCS.rglob("*.md") if not skip & set(p.relative_to(DOCS).parts))


def _heading_level(line: str) -> int:
    m = re.match(r"(#{1,6}) ", line)
    return len(m.group(1)) if m else 0


def _headings(text: str):
    """(line index, level) of the Markdown headings outside code fences."""
    fence = False
    for i, ln in enumerate(text.splitlines()):
        if ln.startswith("```"):
            fence = not fence
        elif not fence and _heading_level(ln):
            yield i, _heading_level(ln)


def _shift_headings(block: str, below: int) -> str:
    """Shift the block's headings so that its top one sits one level below `below`."""
    heads = dict(_headings(block))
    if not heads:
        return block
    shift = below + 1 - min(heads.values())
    lines = block.splitlines()
    for i, level in heads.items():
        lines[i] = "#" * (level + shift) + lines[i][level:]
    return "\n".join(lines)


def table_block(name: str, page: pathlib.Path, section_level: int) -> str | None:
    """The generated text of block `name` on `page`, or None if it has no data."""
    fig = os.path.relpath(FIG, page.parent)
    if name in GENERATED:
        block = GENERATED[name]("FIG")
    elif (FIG / f"{name}.md").exists():
        block = (FIG / f"{name}.md").read_text().strip()
    else:
        return None
    if block is None:
        return None
    block = block.replace("](FIG/", f"]({fig}/").replace("](paper/figures/", f"]({fig}/")
    return _shift_headings(block, section_level)


def blocks(page: pathlib.Path) -> dict[str, tuple[str, str | None]]:
    """name -> (the block's text on the page now, what this script writes there)."""
    text = page.read_text()
    spans = [(text.count("\n", 0, m.start()), text.count("\n", 0, m.end()))
             for m in MARKERS.finditer(text)]
    # the page's own headings: not those of the generated blocks
    heads = [(i, lv) for i, lv in _headings(text) if not any(a <= i <= b for a, b in spans)]
    out = {}
    for m in MARKERS.finditer(text):
        line = text.count("\n", 0, m.start())
        level = ([lv for i, lv in heads if i < line] or [0])[-1]
        out[m.group(1)] = (m.group(2).strip("\n"), table_block(m.group(1), page, level))
    return out


def _replace(text: str, name: str, block: str) -> str:
    return re.sub(rf"(<!-- BEGIN {re.escape(name)} -->).*?(<!-- END {re.escape(name)} -->)",
                  lambda m: m.group(1) + "\n" + block + "\n" + m.group(2), text, flags=re.S)


def _write_blocks(path: pathlib.Path, found: dict) -> list[str]:
    """Write into path the generated blocks `found` (name -> (now, new or None)); the names
    written."""
    text, done = path.read_text(), []
    for name, (_, new) in found.items():
        if new is not None:
            text = _replace(text, name, new)
            done.append(name)
    path.write_text(text)
    return done


def update_page(page: pathlib.Path) -> list[str]:
    return _write_blocks(page, blocks(page))


def run_command(args: list[str]) -> str:
    """What `organoid ARGS` prints on stdout, run from an empty directory."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("OMPI_", "PMIX_", "PMI_", "HYDRA_"))}  # not an MPI rank
    with tempfile.TemporaryDirectory() as cwd:
        res = subprocess.run([sys.executable, "-m", "organoid", *args], cwd=cwd, env=env,
                             capture_output=True, text=True, timeout=600)
    if res.returncode != 0:
        raise RuntimeError(f"organoid {' '.join(args)} exited {res.returncode}: {res.stderr}")
    return res.stdout.rstrip()


def command_block(outputs: dict[str, str] | None = None) -> str:
    """The README's `readme_commands` block: each command, then what it prints."""
    parts = []
    for what, args in README_COMMANDS:
        out = run_command(args) if outputs is None else outputs[" ".join(args)]
        parts.append(f"{what}:\n\n```console\n$ .venv/bin/organoid {' '.join(args)}\n{out}\n```")
    return "\n\n".join(parts)


def readme_blocks(readme: pathlib.Path = README) -> dict[str, tuple[str, str | None]]:
    """name -> (the README's block now, what README_GENERATED writes there)."""
    out = {}
    for m in MARKERS.finditer(readme.read_text()):
        if m.group(1) in README_GENERATED:
            out[m.group(1)] = (m.group(2).strip("\n"),
                               README_GENERATED[m.group(1)]("paper/figures"))
    return out


def update_readme_data(readme: pathlib.Path = README) -> list[str]:
    """Write the README's data blocks (README_GENERATED); the names written."""
    return _write_blocks(readme, readme_blocks(readme))


def update_readme(readme: pathlib.Path = README) -> bool:
    text = readme.read_text()
    if "<!-- BEGIN readme_commands -->" not in text:
        return False
    readme.write_text(_replace(text, "readme_commands", command_block()))
    return True


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-commands", action="store_true",
                    help="do not rerun the README's commands")
    args = ap.parse_args(argv)
    for page in pages():
        names = update_page(page)
        if names:
            print(f"{page.relative_to(ROOT)}: {', '.join(names)}")
    names = update_readme_data()
    if names:
        print(f"README.md: {', '.join(names)}")
    if not args.no_commands and update_readme():
        print("README.md: readme_commands")
    return 0


if __name__ == "__main__":
    sys.exit(main())
