"""Copy the measured tables under paper/figures/*.md into README.md between markers
``<!-- BEGIN name -->`` and ``<!-- END name -->``, so that every number the README shows
was produced by the package.  Run after the figure scripts: `make readme`."""
from __future__ import annotations

import json
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
FIG = ROOT / "paper" / "figures"


def _linear_summary() -> str | None:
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
        "\n\n![fixalphaR](paper/figures/fixalphaR.png)\n![agcr_vs_ar](paper/figures/agcr_vs_ar.png)"
        "\n![fixalphagamma](paper/figures/fixalphagamma.png)"
        "\n![parametricplot](paper/figures/parametricplot.png)"
        "\n![confronto](paper/figures/confronto.png)")


def _g(v, computed: bool = True) -> str:
    if not computed:
        return "not computed"
    return "never" if v is None else f"{v:.5f}"


def _stable(v) -> str:
    return "not computed" if v is None else ("stable" if v else "unstable")


def _postbuckling_summary() -> str | None:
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
        "\n\n![deformazione](paper/figures/deformazione.png)"
        "\n![ampiezza](paper/figures/ampiezza.png)\n![energia](paper/figures/energia.png)"
        "\n![thick_cortex](paper/figures/thick_cortex.png)")


GENERATED = {"linear_summary": _linear_summary, "postbuckling_summary": _postbuckling_summary}


def update(readme: pathlib.Path = ROOT / "README.md") -> list[str]:
    text = readme.read_text()
    done = []
    for name in re.findall(r"<!-- BEGIN (\S+) -->", text):
        src = FIG / f"{name}.md"
        if name in GENERATED:
            block = GENERATED[name]()
        elif src.exists():
            # demote the table files' headings below the README section they sit in
            block = "\n".join("###" + ln if ln.startswith("#") else ln
                              for ln in src.read_text().strip().splitlines())
        else:
            block = None
        if block is None:
            continue
        text = re.sub(rf"(<!-- BEGIN {re.escape(name)} -->).*?(<!-- END {re.escape(name)} -->)",
                      lambda m: m.group(1) + "\n" + block + "\n" + m.group(2), text, flags=re.S)
        done.append(name)
    readme.write_text(text)
    return done


if __name__ == "__main__":
    names = update()
    print("updated README blocks:", ", ".join(names) if names else "none")
    sys.exit(0)
