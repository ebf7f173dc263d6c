"""`organoid mesh`: write a mesh of the computational domain (.msh)."""
from __future__ import annotations

from pathlib import Path

from ..fem import mesh as M
from ..params import ParameterError
from .common import EXIT_OK




def add_arguments(p):
    p.add_argument("--alpha-R", type=float, required=True, help="R_i/R_o in (0, 1)")
    p.add_argument("--resolution", default="default", help="coarse | default | fine")
    p.add_argument("--kind", default="polar", help="mesh kind (organoid.fem.mesh.KINDS)")
    p.add_argument("--out", required=True, help="output .msh file")


def run(args) -> int:
    spec = M.MeshSpec(args.alpha_R, args.resolution, args.kind)  # validates
    out = Path(args.out)
    if out.suffix != ".msh":
        raise ParameterError(f"--out must end in .msh, got {args.out!r}")
    M.write_msh(spec.alpha_R, spec.resolution, spec.kind, out)
    om = M.build_mesh(spec.alpha_R, spec.resolution, spec.kind)
    line = M.describe(om)
    if om.mesh.comm.rank == 0:
        s = om.stats()
        print(f"wrote {out}")
        print(line)
        print(f"cells {s['cells']}  h_min {s['h_min']:.6g}  h_max {s['h_max']:.6g}")
    return EXIT_OK
