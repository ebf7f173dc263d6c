"""Post-buckling continuations of Section 5.2 (alpha_R = 0.9, alpha_gamma = 0 and 0.5) and
all four figures: deformazione, ampiezza, energia, thick_cortex (`make figures-postbuckling`).

    PYTHONPATH=. /usr/bin/python3 paper/run_postbuckling.py [--quick] [--replot] [--recompute]
                                                           [--case ALPHA_GAMMA]

--quick uses the coarse mesh (data files carry the resolution in their names); --replot only
redraws from the cached data; cached data are reused unless --recompute.  Data first:
paper/figures/postbuckling_<res>_ag<alpha_gamma>/ holds the run (observables.csv, run.json,
XDMF), deformazione_<res>_ag<alpha_gamma>.csv the deformed cells of the figure state, and
postbuckling_summary.json the FE onset next to the Stroh threshold.  --case computes that one
run only (its directory and cells, no summary or figures: a rule of workflow/Snakefile).
"""
import argparse
import json
import sys

import _postbuckling as pb
import fig_ampiezza
import fig_deformazione
import fig_energia
import fig_thick_cortex


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="coarse mesh")
    p.add_argument("--replot", action="store_true", help="only redraw from cached data")
    p.add_argument("--recompute", action="store_true", help="ignore cached data")
    p.add_argument("--case", type=float, choices=sorted(pb.G_MAX), metavar="ALPHA_GAMMA",
                   help="compute this run only (%(choices)s)")
    args = p.parse_args(argv)
    pb.FIG.mkdir(parents=True, exist_ok=True)
    if args.case is not None:
        pb.compute(args.case, args.quick)
        return 0
    data = pb.ensure(args.quick, args.replot, args.recompute)
    from mpi4py import MPI
    if MPI.COMM_WORLD.rank != 0:
        return 0
    s = pb.summary(data, args.quick)
    name = "postbuckling_summary.json" if not args.quick else "postbuckling_summary_quick.json"
    (pb.FIG / name).write_text(json.dumps(s, indent=2) + "\n")
    for ag, r in s["runs"].items():
        onset = "none" if r["fe_onset"] is None else f"{r['fe_onset']:.5f}"
        print(f"alpha_gamma = {ag}: FE onset {onset} vs Stroh g_cr {r['stroh_g_cr']:.5f} "
              f"(m_cr {r['stroh_m_cr']}); reached g = {r['g_reached']:.6f} ({r['status']}"
              f"{', ' + str(r['failure_reason']) + ' at g = ' + format(r['failed_g'], '.6f') if r['failed_g'] else ''}); "
              f"m = {r['m_dominant_last']}; thicker at the {r['thicker_at_last']}")
    for mod in (fig_deformazione, fig_ampiezza, fig_energia, fig_thick_cortex):
        mod.plot(data, args.quick)
    print(f"wrote {pb.FIG / name} and the figures in {pb.FIG}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
