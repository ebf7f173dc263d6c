"""Worked example of the docs: a tissue that is not shipped (Fung-type exponential W).

Runs CODE (the code block of docs/theory/changing-physics.md, written into
paper/figures/fung_example.md together with its output, so that paper/update_readme.py puts
code and numbers on that page between the `fung_example` markers) and, for reference, the
same FE threshold on the default mesh.  tests/test_fung_example.py extracts the code block
from the page and runs it.

    .venv/bin/python paper/fung_example.py [--replot]
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import logging
import os
import time

HERE = os.path.dirname(os.path.abspath(__file__))
MD = os.path.join(HERE, "figures", "fung_example.md")
JSON = os.path.join(HERE, "figures", "fung_example.json")

CODE = '''\
from organoid.drivers.radial import check_threshold
from organoid.fem.energy import OrganoidModel
from organoid.materials import CustomMaterial, exp
from organoid.params import Params
from organoid.stroh import critical_threshold
from organoid.tissue import Tissue

b = 2.0  # Fung-type tissue W = (exp(b (I1 - 2)) - 1) / (2 b): W(2) = 0, W'(2) = 1/2
fung = Tissue(CustomMaterial(lambda I1: (exp(b * (I1 - 2)) - 1) / (2 * b), name="fung", b=b))

stroh = critical_threshold(0.9, 0.5, tissue=fung)  # W1, W11 numeric (complex step)
fe = check_threshold(Params(0.9, 0.5), "coarse", model=OrganoidModel(fung))
print(f"Stroh g_cr = {stroh.g_cr:.6f} (m = {stroh.m_cr}), "
      f"FE g_cr = {fe.g_cr:.6f} (m = {fe.m_cr}), rel. diff {fe.rel_diff:+.2e}")
'''


def run_code():
    ns = {}
    out = io.StringIO()
    c0 = time.process_time()
    with contextlib.redirect_stdout(out):
        exec(compile(CODE, "fung_example", "exec"), ns)  # noqa: S102 -- our own code
    return ns, out.getvalue().strip(), time.process_time() - c0


def default_mesh(ns):
    from organoid.drivers.radial import check_threshold
    from organoid.fem.energy import OrganoidModel
    from organoid.params import Params
    c0 = time.process_time()
    fe = check_threshold(Params(0.9, 0.5), "default", model=OrganoidModel(ns["fung"]))
    return fe, time.process_time() - c0


def row(mesh, fe, cpu):
    return {"mesh": mesh, "n_dofs": fe.n_dofs, "g_cr_stroh": fe.g_cr_stroh,
            "m_cr_stroh": fe.m_cr_stroh, "g_cr_fe": fe.g_cr, "m_cr_fe": fe.m_cr,
            "loc_fe": fe.localisation, "rel_diff": fe.rel_diff, "cpu_seconds": round(cpu, 1)}


def write_md(d):
    lines = ["```python", CODE.rstrip(), "```", "",
             "prints (`paper/fung_example.py`, which also runs the default mesh):", "",
             "```", d["output"], "```", "",
             "| mesh | dofs | g_cr Stroh | m | g_cr FE | m | loc | rel diff | CPU s |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in d["rows"]:
        lines.append(f"| polar {r['mesh']} | {r['n_dofs']} | {r['g_cr_stroh']:.6f} | "
                     f"{r['m_cr_stroh']} | {r['g_cr_fe']:.6f} | {r['m_cr_fe']} | {r['loc_fe']} | "
                     f"{r['rel_diff']:+.2e} | {r['cpu_seconds']} |")
    lines += ["", f"(neo-Hookean at the same point: g_cr = {d['neo_hookean_g_cr']:.6f}, "
              f"m = {d['neo_hookean_m_cr']}; the stiffening tissue buckles earlier, with longer "
              "wrinkles.)", ""]
    with open(MD, "w") as fh:
        fh.write("\n".join(lines))


def main(argv=None):
    logging.getLogger().setLevel(logging.WARNING)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--replot", action="store_true", help="only rewrite the .md from the JSON")
    args = ap.parse_args(argv)
    if args.replot:
        with open(JSON) as fh:
            write_md(json.load(fh))
        return 0
    from organoid.stroh import critical_threshold
    ns, output, cpu = run_code()
    print(output, flush=True)
    assert ns["stroh"].g_cr == ns["fe"].g_cr_stroh and ns["stroh"].m_cr == ns["fe"].m_cr_stroh
    fe_def, cpu_def = default_mesh(ns)
    nh = critical_threshold(0.9, 0.5)
    d = {"output": output, "code": CODE,
         "rows": [row("coarse", ns["fe"], cpu), row("default", fe_def, cpu_def)],
         "neo_hookean_g_cr": nh.g_cr, "neo_hookean_m_cr": nh.m_cr}
    with open(JSON, "w") as fh:
        json.dump(d, fh, indent=1)
    write_md(d)
    for r in d["rows"]:
        print(r, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
