"""All linear-stability figures of the paper (``make figures-linear``) and a summary of
the numbers the paper quotes, ours next to theirs.

    /usr/bin/python3 paper/run_linear.py [--quick] [--replot] [--jobs N] [--summary-only]

Runs fig_agcr_vs_ar, fig_fixalphaR, fig_fixalphagamma, table_parametricplot and
fig_confronto (data cached in paper/figures/*.csv, so a rerun only plots), then prints the
comparison and writes it to paper/figures/linear_summary.json.  --summary-only writes the
summary from the caches alone, without the figures (a rule of workflow/Snakefile).
"""
from __future__ import annotations

import json
import sys
import time

import _common as C
import fig_agcr_vs_ar
import fig_confronto
import fig_fixalphagamma
import fig_fixalphaR
import table_parametricplot

from organoid import __version__

# Quoted from the text of organoid_R1.tex, Section 4.4 ("Discussion of the results"):
# "when alpha_R = 0.9, g_cr increases from 1.745 to 2.481 with alpha_gamma in (0, 1.34),
# while when alpha_R = 0.95, g_cr increases [...] (1.671, 2.510), [...] alpha_gamma in
# (0, 0.86)".  These are the paper's numbers, used only for comparison.
PAPER_QUOTES = {
    0.9: {"g_cr_at_alpha_gamma_0": 1.745, "alpha_gamma_tr": 1.34,
          "g_cr_below_transition": 2.481},
    0.95: {"g_cr_at_alpha_gamma_0": 1.671, "alpha_gamma_tr": 0.86,
           "g_cr_below_transition": 2.510},
}
SOURCE = "organoid_R1.tex, Sec. 4.4 'Discussion of the results' (text quotes)"
SUMMARY = C.FIG_DIR / "linear_summary.json"

FIGURES = (fig_agcr_vs_ar, fig_fixalphaR, fig_fixalphagamma, table_parametricplot,
           fig_confronto)


def summary(jobs=1, replot=False) -> dict:
    """Our values of the quoted numbers, from the caches (computed if missing)."""
    aRs = tuple(PAPER_QUOTES)
    at0 = C.threshold_rows(fig_fixalphaR.CSV, [(aR, 0.0, 0.0) for aR in aRs], "alpha_gamma",
                           jobs=jobs, replot=replot)
    tr = C.transition_rows(aRs, jobs=jobs, replot=replot)
    ours = {}
    for aR in aRs:
        r0 = C.select(at0, (aR, 0.0, 0.0))
        rt = [r for r in C.select(tr, (aR, 0.0), C.TR_KEYS) if r["status"] == "ok"]
        ours[aR] = {
            "g_cr_at_alpha_gamma_0": r0[0]["g_cr"] if r0 else None,
            "m_cr_at_alpha_gamma_0": r0[0]["m_cr"] if r0 else None,
            "alpha_gamma_tr": rt[0]["alpha_gamma_tr"] if rt else None,
            "g_cr_below_transition": rt[0]["g_cr_below"] if rt else None,
            "m_cr_below_transition": rt[0]["m_cr_below"] if rt else None,
            "m_cr_above_transition": rt[0]["m_cr_above"] if rt else None,
        }
    return {
        "organoid_version": __version__,
        "computed": {f"alpha_R={aR:g}": v for aR, v in ours.items()},
        "paper_quotes": {"source": SOURCE,
                         **{f"alpha_R={aR:g}": v for aR, v in PAPER_QUOTES.items()}},
        "notes": {
            "alpha_gamma_tr": f"bisection on the localisation of the critical mode, "
                              f"tolerance {C.TR_TOL:g} (organoid.stroh.transition_alpha_gamma)",
            "g_cr_below_transition": f"g_cr at alpha_gamma_tr - {C.TR_TOL:g}",
        },
    }


def print_summary(s: dict) -> None:
    print("\nnumbers quoted in the paper (Sec. 4.4) vs organoid:")
    print(f"{'':28s}{'alpha_R':>8s}{'organoid':>12s}{'paper':>10s}")
    for key, label in (("g_cr_at_alpha_gamma_0", "g_cr at alpha_gamma = 0"),
                       ("alpha_gamma_tr", "alpha_gamma^tr"),
                       ("g_cr_below_transition", "g_cr just below transition")):
        for aR in PAPER_QUOTES:
            ours = s["computed"][f"alpha_R={aR:g}"][key]
            paper = s["paper_quotes"][f"alpha_R={aR:g}"][key]
            txt = "n/a" if ours is None else f"{ours:.4f}"
            print(f"{label:28s}{aR:8g}{txt:>12s}{paper:10g}")


def main(argv=None) -> int:
    ap = C.parser(__doc__.splitlines()[0])
    ap.add_argument("--summary-only", action="store_true",
                    help="only the summary, from the cached CSVs")
    args = ap.parse_args(argv)
    if args.summary_only:
        s = summary(args.jobs, replot=True)
        SUMMARY.write_text(json.dumps(s, indent=2) + "\n")
        print_summary(s)
        return 0
    flags = (["--quick"] if args.quick else []) + (["--replot"] if args.replot else []) + \
        ["--jobs", str(args.jobs)]
    t0 = time.perf_counter()
    for mod in FIGURES:
        t = time.perf_counter()
        mod.main(flags)
        print(f"  {mod.__name__}: {time.perf_counter() - t:.1f} s")
    s = summary(args.jobs, args.replot)
    SUMMARY.write_text(json.dumps(s, indent=2) + "\n")
    print_summary(s)
    print(f"wrote {SUMMARY.relative_to(C.ROOT)}; total {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
