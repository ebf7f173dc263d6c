"""`organoid mesh`: write a mesh of the computational domain (.msh)."""
from __future__ import annotations

from ..fem import compat
from ..fem import mesh as M
from ..params import ParameterError, Params
from ..paths import check_output_file_collective
from .common import EXIT_OK, named


def add_arguments(p):
    p.add_argument("--alpha-R", type=float, required=True, help="R_i/R_o in (0, 1)")
    p.add_argument("--resolution", default="default", choices=tuple(M.RESOLUTIONS),
                   help="mesh resolution (default: default)").noun = "resolution"
    p.add_argument("--kind", default="polar", choices=M.KINDS,
                   help="mesh kind (default: polar)").noun = "mesh kind"
    p.add_argument("--out", required=True, help="output .msh file")


def run(args) -> int:
    try:
        alpha_R = Params(args.alpha_R).alpha_R
    except ParameterError as e:
        raise named("--alpha-R", e) from None
    try:
        spec = M.MeshSpec(alpha_R, args.resolution, args.kind)
    except ParameterError as e:
        raise named("--resolution/--kind", e) from None
    comm = compat.MPI.COMM_WORLD
    out = check_output_file_collective(args.out, comm, suffix=".msh", option="--out")
    M.write_msh(spec.alpha_R, spec.resolution, spec.kind, out)
    om = M.build_mesh(spec.alpha_R, spec.resolution, spec.kind)
    line = M.describe(om)
    if om.mesh.comm.rank == 0:
        s = om.stats()
        print(f"wrote {out}")
        print(line)
        print(f"cells {s['cells']}  h_min {s['h_min']:.6g}  h_max {s['h_max']:.6g}")
    return EXIT_OK
