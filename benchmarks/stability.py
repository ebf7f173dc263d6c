"""Benchmark of the FE stability solver: one eigen-solve and one full FE threshold on the
default polar mesh with the default element (target: one threshold <= 60 s on 2 cores).
Also the cost of the rotation's exact rule (organoid.numerics.stability, "One more
constraint"): the back-solve with the inertia's LDL^T factor that counts the unstable
directions orthogonal to one vector, against the factorisation itself (the vector here is
a random one: the cost does not depend on it).

    PYTHONPATH=. /usr/bin/python3 benchmarks/stability.py [--alpha-R 0.9 --alpha-gamma 0.5]
    PYTHONPATH=. mpirun -n 2 /usr/bin/python3 benchmarks/stability.py

Prints PASS/FAIL against the target and always exits 0 (a measurement, not a test).
"""
from __future__ import annotations

import argparse
import json
import logging
import time

TARGET_THRESHOLD_S = 60.0


def main(argv=None):
    logging.getLogger().setLevel(logging.WARNING)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--alpha-R", type=float, default=0.9)
    ap.add_argument("--alpha-gamma", type=float, default=0.5)
    ap.add_argument("--resolution", default="default")
    ap.add_argument("--element", default=None)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    from mpi4py import MPI

    import dolfinx.fem.petsc as fem_petsc

    from organoid.fem.spaces import DEFAULT_ELEMENT
    from organoid.drivers.radial import fe_threshold, make_problem
    from organoid.params import Params
    from organoid.stroh import critical_threshold
    comm = MPI.COMM_WORLD
    element = args.element or DEFAULT_ELEMENT
    params = Params(args.alpha_R, args.alpha_gamma)
    th = critical_threshold(params.alpha_R, params.alpha_gamma)

    t0 = time.perf_counter()
    problem = make_problem(params, args.resolution, element)
    t_setup = time.perf_counter() - t0
    problem.at(th.g_cr)            # warm-up (JIT, symbolic factorisation)
    problem.spectrum()
    t0 = time.perf_counter()
    problem.at(th.g_cr * 1.01)
    t_newton = time.perf_counter() - t0
    t0 = time.perf_counter()
    problem.spectrum()
    t_eig = time.perf_counter() - t0
    t0 = time.perf_counter()
    problem.inertia()
    t_inertia = time.perf_counter() - t0
    # the verdict's way: the state marked, so that the count reuses its Hessian and factor
    st = problem.stability
    with st.at_state("benchmark"):
        b = st.hessian().createVecRight()
        b.setRandom()
        fem_petsc.set_bc(b, st.bcs, scale=0.0)
        t0 = time.perf_counter()
        st.inertia()
        t_factor = time.perf_counter() - t0
        t0 = time.perf_counter()
        st.unstable_orthogonal_to(b)
        t_orth = time.perf_counter() - t0
    b.destroy()
    t0 = time.perf_counter()
    fe = fe_threshold(problem, th.g_cr, stroh=th)
    t_thr = time.perf_counter() - t0
    problem.destroy()
    ok = t_thr <= TARGET_THRESHOLD_S
    res = {"alpha_R": params.alpha_R, "alpha_gamma": params.alpha_gamma, "element": element,
           "resolution": args.resolution, "ranks": comm.size, "n_dofs": fe.n_dofs,
           "setup_s": t_setup, "newton_polish_s": t_newton, "eigen_solve_s": t_eig,
           "inertia_s": t_inertia, "factor_s": t_factor, "orthogonal_s": t_orth, "threshold_s": t_thr, "evaluations": fe.evaluations,
           "g_cr_fe": fe.g_cr, "g_cr_stroh": th.g_cr, "rel_diff": fe.rel_diff,
           "target_threshold_s": TARGET_THRESHOLD_S, "pass": ok}
    if comm.rank == 0:
        if args.json:
            print(json.dumps(res))
        else:
            print(f"FE stability benchmark: ({params.alpha_R:g}, {params.alpha_gamma:g}), "
                  f"{element}, polar {args.resolution}, {fe.n_dofs} dofs, {comm.size} rank(s)")
            print(f"  setup (mesh, forms, mass matrix)   {t_setup:7.2f} s")
            print(f"  Newton polish of the radial state  {t_newton:7.2f} s")
            print(f"  one eigen-solve (SLEPc, nev=6)     {t_eig:7.2f} s")
            print(f"  one inertia (MUMPS LDL^T)          {t_inertia:7.2f} s")
            print(f"  the count orthogonal to a vector   {t_orth:7.3f} s   "
                  f"(one back-solve with the inertia's factor, made in {t_factor:.3f} s)")
            print(f"  one FE threshold ({fe.evaluations:2d} solves)      {t_thr:7.2f} s   "
                  f"g_cr_fe = {fe.g_cr:.6f} (Stroh {th.g_cr:.6f}, rel {fe.rel_diff:+.2e})")
            print(f"{'PASS' if ok else 'FAIL'}: one FE threshold {t_thr:.1f} s "
                  f"(target <= {TARGET_THRESHOLD_S:g} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
