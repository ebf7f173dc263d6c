"""`organoid postbuckle`: FE continuation in g past the threshold (Section 5)."""
from __future__ import annotations

import math
import sys
from dataclasses import replace

from ..drivers.adapt import (LANDING_DHAT, LANDING_WHERE, AdaptOptions, LandingOptions,
                             NoLandedState, NoRestartState, adaptive_branch, refined_landings)
from ..drivers.branch import CONTACT_MODES, CONTINUATIONS
from ..drivers.config import (MAX_STEPS, ConfigError, ContinuationConfig, MeshConfig,
                              OutputConfig, PostbuckleConfig, SolverConfig, StudyConfig)
from ..drivers.postbuckle import postbuckle
from ..drivers.radial import FE_THRESHOLD_TOL
from ..fem import compat
from ..fem.energy import OrganoidModel
from ..fem.imperfection import DEFAULT_DEFECT_WIDTH, PERTURBATIONS
from ..fem.mesh import COMPUTATIONAL_KINDS
from ..fem.problem import EIGENPAIRS
from ..numerics.continuation import ContinuationOptions
from ..numerics.newton import NewtonOptions
from ..params import ParameterError
from ..paths import check_output_dir_collective, claim_output_dir, collective
from .common import (EXIT_FAILED, EXIT_OK, UsageError, add_dimensionless,
                     add_model_options, check_int_range, params_from_args, tissue_from_args)
from .fe import (SOLVER_ERRORS, add_contact_parameters, add_domain_option, add_fe_options,
                 add_geometry_option, add_run_dir_options, check_contact_args,
                 check_geometry_inputs, petsc_options_from_args, report_solver_failure)

LINESEARCHES = ("basic", "bt", "l2", "cp")


def add_arguments(p):
    add_geometry_option(p)
    add_dimensionless(p)
    p.add_argument("--g-max", type=float, required=True, help="continue up to g = g_max > 1")
    p.add_argument("--imperfection", type=float,
                   help="amplitude of the reference perturbation (>= 0; default 1e-5; "
                        "not with --switch)")
    p.add_argument("--perturb", choices=PERTURBATIONS,
                   help="imperfection shape (default: stroh; not with --switch)"
                   ).noun = "perturbation"
    p.add_argument("--defect-width", type=float, metavar="W",
                   help="--perturb defect: the dent's angular width in radians (default "
                        f"{DEFAULT_DEFECT_WIDTH:g}); its depth is --imperfection")
    add_fe_options(p)
    add_domain_option(p)
    add_model_options(p)
    # the run's own options, grouped as --help shows them
    out = p.add_argument_group("output")
    cont = p.add_argument_group("continuation and Newton")
    contact = p.add_argument_group("contact of the free boundary")
    stab = p.add_argument_group("stability of every state")
    snap = p.add_argument_group("after the snap, and refined meshes")
    out.add_argument("--xdmf-every", type=int, default=0,
                     help="write XDMF fields every k converged steps (0: only at the end, "
                          "-1: never)")
    out.add_argument("--save-states", action="store_true",
                     help="write the state of every row (OUT/states/row_NNNNN.npy), to start "
                          "`organoid relax --from OUT --row N` from it")
    cont.add_argument("--land", type=float, nargs="*", default=(),
                      help="g values the continuation must land on exactly")
    cont.add_argument("--dg-max", type=float, help="largest continuation step")
    cont.add_argument("--newton-max-it", type=int, default=25,
                      help="Newton iterations of a solve at fixed g (a natural-continuation "
                           "step takes at most 12 of them: a step that needs more is halved)")
    cont.add_argument("--newton-rtol", type=float, default=1e-10)
    cont.add_argument("--newton-atol", type=float, default=1e-10)
    cont.add_argument("--newton-linesearch", default="basic", choices=LINESEARCHES,
                      help="SNES line search: basic (full steps, as the paper) | bt | l2 | cp"
                      ).noun = "line search"
    cont.add_argument("--continuation", default="arclength", choices=CONTINUATIONS,
                      help="arclength (default: natural continuation up the imperfect branch, "
                           "then pseudo-arclength through folds) or natural (in g, as the "
                           "paper: stops at the first fold)").noun = "continuation"
    cont.add_argument("--stop-delta-r", type=float,
                      help="arclength: stop once delta_r reaches this value")
    cont.add_argument("--fold-return", type=float,
                      help="arclength: stop once g has come back this far from the largest g "
                           "reached (from the smallest going down): past a fold")
    cont.add_argument("--max-steps", type=int,
                      help=f"arclength: largest number of steps (default {MAX_STEPS})")
    cont.add_argument("--switch", action="store_true",
                      help="arclength: start on the bifurcated branch at the FE critical point "
                           "of the radial path, along the critical eigenvector (no "
                           f"imperfection); refused where that point lies more than "
                           f"{100 * FE_THRESHOLD_TOL:g} %% from the Stroh threshold (a mode "
                           "the mesh does not resolve)")
    contact.add_argument("--contact", default="none", choices=CONTACT_MODES,
                         help="none: record contact of the free boundary and stop; symmetry: "
                              "penalty contact of the furrow on the symmetry axis with its mirror "
                              "image (the run goes on); full: detect any self-contact and stop; "
                              "ipc: frictionless self-contact of the whole free boundary (the IPC "
                              "Toolkit's barrier in the energy; the run goes on) "
                              "(default: none)").noun = "contact"
    snap.add_argument("--after-snap", action="store_true",
                      help="arclength: where the branch loses stability, minimise the energy "
                           "just past it (the state the organoid snaps to) and follow that "
                           "state both ways in g (branches 2 and 3 of observables.csv; "
                           "OUT/snap_descent.csv the descent; run.json after_snap: the landed "
                           "state and the hysteresis loop)")
    add_contact_parameters(contact)
    stab.add_argument("--sectors", type=int, metavar="M",
                      help="--geometry sphere: the stability of every state in the Fourier "
                           "sectors m = 1..M about the axis and the torsion besides the "
                           "axisymmetric one (default 2 l_cr + 2; 0: within axisymmetric "
                           "perturbations only)")
    stab.add_argument("--no-stability", action="store_true",
                      help="skip the Hessian inertia and eigenvalues at every state")
    stab.add_argument("--eigenpairs", default="needed", choices=EIGENPAIRS,
                      help="where the lowest eigenpairs are computed: needed (the first state, "
                           "where the inertia changes, at eigenvalue, fold and contact events; "
                           "the inertia at every state) or every state (default: needed)")
    snap.add_argument("--refine-surface", type=float, nargs=2, metavar=("DEPTH", "LEVELS"),
                      help="refine the cortex within DEPTH (fraction of its thickness) of the "
                           "free boundary LEVELS times (local refinement where furrows form)")
    snap.add_argument("--refine-furrows", type=int, metavar="LEVELS",
                      help="arclength: then carry the branch onto meshes refined LEVELS times "
                           "(1-4) around its furrows, once more at every level, and follow it "
                           "again from --refine-at on each (OUT/adapt.csv, OUT/adapt.json: the "
                           "events of every level, i.e. their mesh convergence)")
    snap.add_argument("--refine-at", type=float,
                      help="--refine-furrows: the delta_r of the wrinkle branch at which the "
                           "state is carried onto the refined mesh (default "
                           f"{AdaptOptions.restart_delta_r:g}; before the loss of stability)")
    snap.add_argument("--refine-landed", type=int, metavar="LEVELS",
                      help="--after-snap: then carry the landed state onto meshes refined "
                           "LEVELS times (1-4) around its furrows, once more at every level, and "
                           "relax and follow it again at the same g_snap on each "
                           "(OUT/landing.csv, OUT/landing.json: the landed state and its "
                           "hysteresis loop per level, i.e. their mesh convergence)")
    snap.add_argument("--refine-landed-where", choices=LANDING_WHERE,
                      help="--refine-landed: refine in windows around the furrows (default) or "
                           "in the whole cortex, which prefers no furrow")
    snap.add_argument("--refine-landed-dhat", choices=LANDING_DHAT,
                      help="--refine-landed with --contact ipc: the barrier distance of the "
                           "refined levels, each mesh's own (mesh, the default: dhat shrinks "
                           "with the cells) or the run's (run: dhat and kappa of level 0 kept, so "
                           "that the levels differ in the mesh only)")
    snap.add_argument("--resume-landed", action="store_true",
                      help="--refine-landed: go on from the landed levels of the same study in "
                           "--out (interrupted, or asked for fewer levels) instead of running "
                           "them again; their landed states are saved there, per rank, so that "
                           "it resumes on as many MPI ranks as it ran on")
    out.add_argument("--no-progress", action="store_true", help="no status line or log")
    add_run_dir_options(p)


# the flag of every configuration field (ConfigError.field) the command line sets
FLAGS = {
    "g_max": "--g-max", "mesh.resolution": "--resolution", "mesh.kind": "--mesh-kind",
    "mesh.domain": "--domain",
    "mesh.refine_surface": "--refine-surface", "solver.element": "--element",
    "solver.newton.max_it": "--newton-max-it", "solver.newton.rtol": "--newton-rtol",
    "solver.newton.atol": "--newton-atol", "solver.petsc_options": "--petsc-option",
    "continuation.method": "--continuation", "continuation.landings": "--land",
    "continuation.max_steps": "--max-steps", "continuation.stop_delta_r": "--stop-delta-r",
    "continuation.fold_return": "--fold-return",
    "continuation.switch": "--switch", "study.imperfection": "--imperfection",
    "study.perturb": "--perturb", "study.defect_width": "--defect-width",
    "study.contact": "--contact",
    "study.after_snap": "--after-snap",
    "study.contact_dhat": "--contact-dhat", "study.contact_kappa": "--contact-kappa",
    "study.contact_corners": "--contact-corners", "study.contact_samples": "--contact-samples",
    "output.xdmf_every": "--xdmf-every", "study.sectors": "--sectors",
    "params.alpha_k": "--alpha-k", "study.secondary": "--after-snap",
}


def config_from_args(args) -> PostbuckleConfig:
    """The run's configuration: the flags mapped onto the configuration's dataclasses,
    which validate them (a ConfigError is reported with its flag), before any
    finite-element work (the output directory too: on rank 0, for every rank)."""
    params = params_from_args(args)
    sphere = args.geometry == "sphere"
    if sphere:
        check_geometry_inputs(args, params)
        if args.contact == "ipc":
            raise UsageError("--contact ipc: the sphere has no contact model")
        if args.refine_furrows is not None:
            raise UsageError("--refine-furrows is not available for the sphere")
        if args.imperfection is not None or args.perturb is not None:
            raise UsageError("--imperfection/--perturb: the sphere starts from its radial "
                             "path switched onto the critical degree (--switch), without "
                             "an imperfection")
        if args.continuation != "arclength":
            raise UsageError("--continuation: the sphere's run is arclength (switched)")
        args.switch = True
    check_contact_args(args)
    copt = ContinuationOptions()
    if args.dg_max is not None:
        if not (math.isfinite(args.dg_max) and args.dg_max > 0):
            raise ParameterError(f"--dg-max must be a finite number > 0, got {args.dg_max!r}")
        copt = replace(copt, dg_max=args.dg_max, dg_initial=min(copt.dg_initial, args.dg_max),
                       dg_near=min(copt.dg_near, args.dg_max))
    petsc = petsc_options_from_args(args)
    tissue = tissue_from_args(args)
    refine = () if args.refine_surface is None else (float(args.refine_surface[0]),
                                                     args.refine_surface[1])
    try:
        cfg = PostbuckleConfig(
            params=params, g_max=args.g_max,
            model=OrganoidModel(tissue, geometry=args.geometry),
            mesh=MeshConfig(resolution=args.resolution, kind=args.mesh_kind,
                            refine_surface=refine, domain=args.domain),
            solver=SolverConfig(
                element=args.element, petsc_options=petsc,
                newton=NewtonOptions(atol=args.newton_atol, rtol=args.newton_rtol,
                                     max_it=args.newton_max_it,
                                     linesearch=args.newton_linesearch)),
            continuation=ContinuationConfig(
                method=args.continuation, natural=copt, landings=tuple(args.land),
                max_steps=args.max_steps, stop_delta_r=args.stop_delta_r,
                fold_return=args.fold_return, switch=args.switch),
            study=StudyConfig(imperfection=args.imperfection, perturb=args.perturb,
                              defect_width=args.defect_width,
                              stability=not args.no_stability, contact=args.contact,
                              after_snap=args.after_snap, contact_dhat=args.contact_dhat,
                              contact_kappa=args.contact_kappa,
                              contact_corners=args.contact_corners,
                              contact_samples=args.contact_samples, eigenpairs=args.eigenpairs,
                              sectors=args.sectors),
            output=OutputConfig(xdmf_every=args.xdmf_every, progress=not args.no_progress,
                                save_states=args.save_states))
    except ConfigError as e:
        raise ParameterError(f"{FLAGS.get(e.field, e.field)}: {e}") from None
    adapt_options(args)
    out = check_output_dir_collective(args.out, compat.MPI.COMM_WORLD, option="--out")
    return cfg.with_(output={"out": out})


def _check_computational(args, option: str, disk: bool = False):
    """Local refinement works on meshes of the computational rectangle only (disk: and
    on the full disk made of two of them)."""
    if args.mesh_kind not in COMPUTATIONAL_KINDS:
        raise ParameterError(f"{option} needs a mesh of the computational rectangle "
                             f"(--mesh-kind {', '.join(COMPUTATIONAL_KINDS)})")
    if args.domain != "half" and not disk:
        raise ParameterError(f"{option} needs the half domain (--domain half)")


def adapt_options(args) -> AdaptOptions | None:
    """The --refine-furrows study's options (None: not asked for), validated."""
    if args.refine_furrows is None:
        if args.refine_at is not None:
            raise ParameterError("--refine-at needs --refine-furrows")
        return None
    check_int_range(args.refine_furrows, "--refine-furrows", 1, 4)
    refine_at = AdaptOptions.restart_delta_r if args.refine_at is None else args.refine_at
    if not (math.isfinite(refine_at) and refine_at > 0):
        raise ParameterError(f"--refine-at must be a finite number > 0, got {refine_at!r}")
    if args.continuation != "arclength":
        raise ParameterError("--refine-furrows needs --continuation arclength")
    _check_computational(args, "--refine-furrows")
    if args.stop_delta_r is not None and args.stop_delta_r <= refine_at:
        raise ParameterError(f"--refine-at ({refine_at:g}) must lie below "
                             f"--stop-delta-r ({args.stop_delta_r:g})")
    return AdaptOptions(levels=args.refine_furrows, restart_delta_r=refine_at)


def _levels(study, cfg, opts, nothing_to_refine):
    """study(cfg, opts, comm=, log=) -> its levels (drivers.adapt), logged on rank 0; None
    where level 0 left nothing to refine (the exception nothing_to_refine, said) or a
    solver gave up outside a branch (said in one line; the files written say where)."""
    comm = compat.MPI.COMM_WORLD
    log = (lambda m: print(f"postbuckle: {m}", file=sys.stderr)) \
        if (cfg.output.progress and comm.rank == 0) else None
    try:
        return study(cfg.with_(output={"progress": False}), opts, comm=comm, log=log)
    except SOLVER_ERRORS as e:
        report_solver_failure(e, comm)
        return None
    except nothing_to_refine as e:
        if comm.rank == 0:
            print(f"organoid: {e}; level 0 kept in {cfg.output.out}", file=sys.stderr)
        return None


def landing_options(args) -> LandingOptions | None:
    """The --refine-landed study's options (None: not asked for), validated."""
    if args.refine_landed is None:
        for flag, value in (("--refine-landed-where", args.refine_landed_where),
                            ("--refine-landed-dhat", args.refine_landed_dhat),
                            ("--resume-landed", args.resume_landed or None)):
            if value is not None:
                raise ParameterError(f"{flag} needs --refine-landed")
        return None
    check_int_range(args.refine_landed, "--refine-landed", 1, 4)
    if not args.after_snap:
        raise ParameterError("--refine-landed needs --after-snap")
    if args.refine_furrows is not None:
        raise ParameterError("--refine-landed and --refine-furrows are two studies: ask "
                             "for one")
    if args.continuation != "arclength":
        raise ParameterError("--refine-landed needs --continuation arclength")
    _check_computational(args, "--refine-landed", disk=True)
    if args.refine_landed_dhat == "run" and args.contact != "ipc":
        raise ParameterError("--refine-landed-dhat run needs --contact ipc")
    if args.resume_landed and args.overwrite:
        raise ParameterError("--resume-landed goes on from the study in --out and "
                             "--overwrite replaces it: give one")
    return LandingOptions(levels=args.refine_landed,
                          where=args.refine_landed_where or LandingOptions.where,
                          dhat=args.refine_landed_dhat or LandingOptions.dhat,
                          resume=bool(args.resume_landed))


def run_landings(cfg, opts) -> int:
    """--refine-landed: the run as level 0, then its landed state on the refined meshes
    (drivers.adapt.refined_landings)."""
    comm = compat.MPI.COMM_WORLD
    levels = _levels(refined_landings, cfg, opts, NoLandedState)
    if levels is None:
        return EXIT_FAILED
    if comm.rank == 0:
        print("level  cells   dofs     h_min    landed  sulci  delta_r    energy        "
              "g_down")
        for lv in levels:
            s = lv.summary()
            landed, loop = s["landed"], s["hysteresis"]
            print(f"{lv.level:>5d}  {lv.cells:>6d}  {lv.dofs:>7d}  {lv.h_min:.4g}  "
                  f"{'stable' if landed.get('stable') else 'no':>6s}  "
                  f"{landed.get('sulci', '-')!s:>5s}  {_g(landed.get('delta_r')):>9s}  "
                  f"{_g(landed.get('energy')):>12s}  {_g(loop.get('g_down')):>11s}")
        print(f"results in {cfg.output.out} (landing.csv, landing.json)")
    failed = [lv for lv in levels if lv.status != "landed"]
    if failed and comm.rank == 0:
        print(f"organoid: level {failed[0].level} did not land on a stable state; the "
              f"finished levels are kept in {cfg.output.out}", file=sys.stderr)
    return EXIT_FAILED if failed else EXIT_OK


def run_adaptive(cfg, opts) -> int:
    """--refine-furrows: level 0 as a plain run, then the refined levels (drivers.adapt)."""
    comm = compat.MPI.COMM_WORLD
    levels = _levels(adaptive_branch, cfg, opts, NoRestartState)
    if levels is None:
        return EXIT_FAILED
    if comm.rank == 0:
        print("level  cells   dofs     h_min    g_stability_lost  g_fold       status")
        for lv in levels:
            s = lv.summary()
            print(f"{lv.level:>5d}  {lv.cells:>6d}  {lv.dofs:>7d}  {lv.h_min:.4g}  "
                  f"{_g(s['g_stability_lost']):>16s}  {_g(s['g_fold']):>11s}  {lv.status}")
        print(f"results in {cfg.output.out} (adapt.csv, adapt.json)")
    failed = [lv for lv in levels if lv.status == "failed"]
    if failed and comm.rank == 0:
        why = failed[0].message or failed[0].reason
        print(f"organoid: level {failed[0].level} failed" + (f" ({why})" if why else "")
              + f"; the finished levels are kept in {cfg.output.out}", file=sys.stderr)
    return EXIT_FAILED if failed else EXIT_OK


def _g(v) -> str:
    return "-" if v is None else f"{v:.8g}"


def run(args) -> int:
    cfg = config_from_args(args)
    opts = adapt_options(args)
    landings = landing_options(args)
    # one run per directory: locked, and an earlier run's files only replaced on request
    collective(compat.MPI.COMM_WORLD, claim_output_dir, cfg.output.out, "postbuckle",
               overwrite=args.overwrite, resume=bool(landings and landings.resume))
    if opts is not None:
        return run_adaptive(cfg, opts)
    if landings is not None:
        return run_landings(cfg, landings)
    try:
        run_ = postbuckle(cfg)
    except SOLVER_ERRORS as e:  # before the branch (e.g. the critical point): in run.json
        return report_solver_failure(e, compat.MPI.COMM_WORLD)
    rank0 = run_.om.mesh.comm.rank == 0
    last = run_.observables[-1]
    th = run_.threshold
    if rank0:
        k = "l" if cfg.model.geometry.name == "sphere" else "m"
        ref = f" (Stroh g_cr = {th.g_cr:.6g}, {k}_cr = {th.m_cr})" if th is not None else ""
        ratio = (f"{last.energy_num / last.energy_th:.8g}" if last.energy_th else "n/a")
        if not cfg.model.is_paper_model:
            print(f"model: {cfg.model.tissue.describe()}")
        print(f"reached g = {last.g:.8g}{ref}: delta_r = {last.delta_r:.6g}, "
              f"m = {last.m_dominant}, E_num/E_th = {ratio}; "
              f"{len(run_.observables) - 1} steps, results in {cfg.output.out}")
    if rank0:
        for ev in run_.info.get("events", []):
            print(f"event {ev['type']:<17s} g = {ev['g']:.8g}  delta_r = {ev['delta_r']:.5g}")
        status = run_.info.get("status")
        if run_.stability and run_.stability[-1]:
            st = run_.stability[-1]
            print(f"last state: {'stable' if st.get('stable') == 1 else 'unstable'} "
                  f"({st.get('negative_directions')} negative directions); status {status}")
        elif status != "completed":
            print(f"status {status} (stability not computed)")
    if not run_.ok:
        if rank0:
            br = run_.branch
            failed = "?" if br.failed_lam is None else f"{br.failed_lam:.8g}"
            print(f"organoid: Newton failed for good at g = {failed} "
                  f"({br.reason}); last converged g = {last.g:.8g}; "
                  f"results so far kept in {cfg.output.out}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK
