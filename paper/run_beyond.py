"""Past the threshold: the runs behind `make figures-beyond`.

For each case (alpha_R, alpha_gamma, mesh) the branch bifurcating at the FE critical point
of the radial path is followed by pseudo-arclength continuation (no imperfection), with the
stability of every state; where it loses stability, the branch bifurcating there (the
sideband: localisation of the pattern) is followed too.  The Koiter analysis of the same
energy at the critical point gives the kind of the primary bifurcation.  Every run is kept
in paper/figures/beyond/<case>/ (observables.csv, run.json: events and status) and
summarised in paper/figures/beyond_summary.csv / .md; a rerun skips finished cases.

    python paper/run_beyond.py [--set paper|grid|gaps|convergence|imperfect|presets|all]
                               [--list]
    python paper/run_beyond.py --case NAME       # one run directory, for workflow/Snakefile
    python paper/run_beyond.py --set all --summary   # the summary from the run directories
"""
from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
OUT = HERE / "figures" / "beyond"

# The paper's two cases, the grid of the issue, and the refinement study.
PAPER = [(0.9, 0.0), (0.9, 0.5)]
GRID = [(aR, ag) for aR in (0.8, 0.9, 0.95) for ag in (0.0, 0.25, 0.5, 1.0, 1.5)]
GRID_GAPS = [(0.9, 1.5), (0.95, 1.0), (0.95, 1.5), (0.8, 1.5)]
# (resolution, extra Theta resolution: resolve this m with 8 cells per wavelength; m = 48
# gives 192 cells along Theta, twice the default mesh's 96)
MESHES = {"coarse": ("coarse", None), "default": ("default", None),
          "default-theta2x": ("default", 48), "fine": ("fine", None),
          "default-surface": ("default", None)}
# local refinement (fem.mesh.refine_near_surface): the outer half of the cortex, once
SURFACE_REFINEMENT = {"default-surface": (0.5, 1)}


# Strain stiffening: Gent tissues, J_m = 10 and 3
# The paper's cases on the default mesh whose run follows the primary branch only: at
# (0.9, 0.5) the branch bifurcating where the wrinkle loses stability is unstable in one to
# three directions that change from state to state, each change an event located by
# bisection (hours on 2 cores); what the organoid does past the loss is its snap run's
# (snap_aR0.9_ag0.5_default: the descent from there and the landed state followed both ways)
PRIMARY_ONLY = {(0.9, 0.5)}
STIFFENING = [(0.9, 0.0, 10.0), (0.9, 0.0, 3.0), (0.9, 0.5, 10.0)]
# The presets of organoid.params (wild type, LIS1+/-), by name: their alpha_R and
# alpha_gamma are the package's, resolved when the case runs (the case lists are plain
# Python, read by workflow/Snakefile without the package).
PRESETS = ("wild_type", "lis1")


def case_name(aR, ag, mesh, kind="switch", gent=None, preset=None):
    where = preset if preset else f"aR{aR:g}_ag{ag:g}"
    return f"{kind}_{where}_{mesh}" + (f"_gent{gent:g}" if gent else "")


def name_of(case) -> str:
    """The run directory's name of a case tuple of cases()."""
    aR, ag, mesh, kind, _, gent, preset = case
    return case_name(aR, ag, mesh, kind, gent, preset)


def preset_params(preset):
    """The Params of a preset of organoid.params (wild_type, lis1)."""
    from organoid import params
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}")
    return getattr(params, preset)()


def cases(which: str):
    """[(alpha_R, alpha_gamma, mesh, kind, secondary, gent J_m or None, preset or None)];
    a preset's alpha_R and alpha_gamma are None (organoid.params has them)."""
    out = []
    if which in ("paper", "all"):
        out += [(aR, ag, "default", "switch", (aR, ag) not in PRIMARY_ONLY, None)
                for aR, ag in PAPER]
    if which in ("imperfect", "all"):
        out += [(aR, ag, "default", "imperfect", False, None) for aR, ag in PAPER]
    if which in ("grid", "all"):
        out += [(aR, ag, "coarse", "switch", True, None) for aR, ag in GRID]
    if which in ("convergence", "all"):
        # (the coarse level of the refinement study is the grid's coarse run)
        out += [(aR, ag, "default-theta2x", "switch", False, None) for aR, ag in PAPER]
    if which in ("refine", "all"):  # local refinement where the furrows form
        out += [(aR, ag, "default-surface", "switch", False, None) for aR, ag in PAPER]
    if which in ("gaps", "all"):
        # the grid points whose critical mode the coarse mesh does not resolve (its FE
        # critical point more than 2 % from Stroh's, where postbuckle --switch refuses to
        # switch: run.json critical_point): default mesh, primary branch only (subcritical
        # interface modes: the run stops 0.003 below g_c)
        out += [(aR, ag, "default", "switch", False, None) for aR, ag in GRID_GAPS]
    if which == "fine":  # 236k dofs: long (not part of "all")
        out += [(aR, ag, "fine", "switch", False, None) for aR, ag in PAPER]
    if which in ("stiffening", "all"):
        out += [(aR, ag, "coarse", "switch", True, jm) for aR, ag, jm in STIFFENING]
    out = [c + (None,) for c in out]
    if which in ("presets", "all"):
        out += [(None, None, "coarse", "switch", True, None, p) for p in PRESETS]
    return out


def run_case(aR, ag, mesh, kind, secondary, gent=None, preset=None, log=print):
    """One branch (and its secondary) plus the Koiter coefficients; returns the summary row.
    preset: a preset of organoid.params, whose alpha_R and alpha_gamma replace aR, ag."""
    from organoid.drivers.branch import koiter_at_threshold
    from organoid.drivers.config import (MeshConfig, ContinuationConfig, StudyConfig,
                                         OutputConfig, PostbuckleConfig)
    from organoid.drivers.postbuckle import postbuckle
    from organoid.drivers.radial import ThresholdMismatchError
    from organoid.fem.energy import OrganoidModel
    from organoid.materials import Gent
    from organoid.params import Params

    name = case_name(aR, ag, mesh, kind, gent, preset)
    model = OrganoidModel(material=Gent(gent)) if gent else OrganoidModel()
    d = OUT / name
    res, resolve = MESHES[mesh]
    params = preset_params(preset) if preset else Params(aR, ag)
    aR, ag = params.alpha_R, params.alpha_gamma
    t0 = time.time()
    cfg = PostbuckleConfig(params=params, g_max=3.0, model=model,
                           mesh=MeshConfig(resolution=res, resolve_mode=resolve,
                                           refine_surface=SURFACE_REFINEMENT.get(mesh, ())),
                           continuation=ContinuationConfig(
                               method="arclength", switch=(kind == "switch"),
                               fold_return=0.01 if secondary else 0.003, stop_delta_r=0.3,
                               max_steps=400),
                           study=StudyConfig(imperfection=None if kind == "switch" else 1e-5,
                                             secondary=secondary),
                           output=OutputConfig(out=d, xdmf_every=-1, progress=False))
    try:
        info = postbuckle(cfg).info
    except ThresholdMismatchError:  # no switch from a mode the mesh does not resolve
        info = json.loads((d / "run.json").read_text())
    t_run = time.time() - t0
    k = {}
    if info.get("failure_reason") == "threshold_mismatch":  # Koiter refuses it the same way
        k = {"kind": "failed (threshold_mismatch)"}
    elif kind == "switch" and resolve is None and mesh not in SURFACE_REFINEMENT:
        t1 = time.time()
        try:
            k = koiter_at_threshold(params, res, model=model)
        except Exception as e:  # the branch is kept; the table says why Koiter is missing
            k = {"kind": f"failed ({getattr(e, 'reason', type(e).__name__)})"}
        k["wall_time"] = time.time() - t1
    (d / "koiter.json").write_text(json.dumps(k, indent=1, default=str))
    row = summarise(name, aR, ag, mesh, kind, info, k, t_run)
    row["material"] = model.tissue.material.describe()
    log(f"{name}: {row['status']} in {t_run:.0f} s; stable to g = {row['g_stability_lost']}, "
        f"fold at g = {row['g_fold']}")
    return row


SUMMARY_COLUMNS = ("case", "material", "alpha_R", "alpha_gamma", "mesh", "kind", "dofs", "m",
                   "g_c", "koiter", "quartic", "amplitude_coefficient", "g_stability_lost",
                   "delta_r_stability_lost", "m_lost_to", "stable_range_rel", "g_fold",
                   "delta_r_fold", "g_crease", "delta_r_crease", "g_biot",
                   "secondary_fold_g", "secondary_stable_again", "contact", "status",
                   "wall_time")


def summarise(name, aR, ag, mesh, kind, info, k, wall) -> dict:
    ev = info.get("events", [])

    def first(t, key="g"):
        e = next((e for e in ev if e["type"] == t), None)
        return e.get(key) if e else ""

    g_c = k.get("g_c", "")
    lost = first("stability_lost")
    sec = info.get("secondary")
    sec = sec if isinstance(sec, dict) else {}
    sev = sec.get("events", [])
    return {"case": name, "alpha_R": aR, "alpha_gamma": ag, "mesh": mesh, "kind": kind,
            "dofs": info.get("dofs"), "m": k.get("m", info.get("stroh", {}).get("m_cr")),
            "g_c": g_c, "koiter": k.get("kind", ""), "quartic": k.get("quartic", ""),
            "amplitude_coefficient": k.get("amplitude_coefficient", ""),
            "g_stability_lost": lost, "delta_r_stability_lost": first("stability_lost",
                                                                      "delta_r"),
            "m_lost_to": first("stability_lost", "m_lambda_min"),
            "stable_range_rel": (lost / g_c - 1) if (lost != "" and g_c != "") else "",
            "g_fold": first("fold"), "delta_r_fold": first("fold", "delta_r"),
            "g_crease": first("crease_threshold"),
            "delta_r_crease": first("crease_threshold", "delta_r"),
            "g_biot": first("biot_threshold"),
            "secondary_fold_g": next((e["g"] for e in sev if e["type"] == "fold"), ""),
            "secondary_stable_again": _stable_again(OUT / name),
            "contact": first("contact"), "status": info.get("status"), "wall_time": wall}


ROW_FILE = "summary_row.json"  # the row of run_case, written by --case next to the run


def summarise_existing(aR, ag, mesh, kind, gent=None, preset=None):
    """The summary row of a finished run on disk (None if there is none): the row --case
    wrote, else one rebuilt from run.json and koiter.json."""
    name = case_name(aR, ag, mesh, kind, gent, preset)
    d = OUT / name
    try:
        return json.loads((d / ROW_FILE).read_text())
    except OSError:
        pass
    try:
        info = json.loads((d / "run.json").read_text())
    except OSError:
        return None
    if info.get("status") in (None, "running"):
        return None
    if preset:
        aR, ag = info["params"]["alpha_R"], info["params"]["alpha_gamma"]
    try:
        k = json.loads((d / "koiter.json").read_text())
    except OSError:
        k = {}
    row = summarise(name, aR, ag, mesh, kind, info, k, info.get("wall_time", ""))
    row["material"] = f"gent(J_m={gent:g})" if gent else "neo-hookean"
    return row


def _stable_again(d: Path):
    """On the secondary branch (rows with branch = 1): the first g at which it is stable
    again after having been unstable ('' if never)."""
    try:
        rows = list(csv.DictReader(open(d / "observables.csv")))
    except OSError:
        return ""
    was_unstable = False
    for r in rows:
        if r.get("branch") != "1" or r.get("stable") == "":
            continue
        if r["stable"] == "0":
            was_unstable = True
        elif was_unstable:
            return float(r["g"])
    return ""


def read_summary(path):
    if not path.exists():
        return {}
    return {r["case"]: r for r in csv.DictReader(open(path))}


def write_summary(rows: dict, path):
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=SUMMARY_COLUMNS)
        w.writeheader()
        for name in sorted(rows):
            w.writerow({c: rows[name].get(c, "") for c in SUMMARY_COLUMNS})


def case_by_name(name):
    """The case tuple of cases("all") + cases("fine") named name."""
    for c in cases("all") + cases("fine"):
        if name_of(c) == name:
            return c
    raise SystemExit(f"no case named {name!r} (see --list)")


def run_one(name) -> int:
    """One case into its run directory plus its summary row (ROW_FILE); no shared files are
    written, so that cases can run side by side.  A failure is the exit status."""
    from mpi4py import MPI
    row = run_case(*case_by_name(name))
    if MPI.COMM_WORLD.rank == 0:
        (OUT / name / ROW_FILE).write_text(json.dumps(row, indent=1, default=str))
    return 0 if row.get("status") == "completed" else 1


# After the snap, with self-contact (postbuckle --after-snap --contact ipc, coarse): the
# state each case snaps to where its wrinkle loses stability, followed both ways in g.
# snap_<case without its start kind> (paper/findings.py reads them next to the case).
SNAP_CASES = {"snap_aR0.9_ag0_coarse": ["--alpha-R", "0.9", "--alpha-gamma", "0"],
              "snap_aR0.9_ag0.25_coarse": ["--alpha-R", "0.9", "--alpha-gamma", "0.25"],
              "snap_aR0.9_ag0.5_coarse": ["--alpha-R", "0.9", "--alpha-gamma", "0.5"],
              "snap_aR0.9_ag1_coarse": ["--alpha-R", "0.9", "--alpha-gamma", "1"],
              "snap_wild_type_coarse": ["--mu", "900", "--gamma", "0.1", "--R-o", "400e-6",
                                        "--R-i", "360e-6"],
              "snap_lis1_coarse": ["--mu", "333", "--gamma", "0.1", "--R-o", "400e-6",
                                   "--R-i", "360e-6"],
              "snap_aR0.95_ag0_coarse": ["--alpha-R", "0.95", "--alpha-gamma", "0"],
              "snap_aR0.95_ag0.5_coarse": ["--alpha-R", "0.95", "--alpha-gamma", "0.5"],
              "snap_aR0.8_ag0_coarse": ["--alpha-R", "0.8", "--alpha-gamma", "0"],
              "snap_aR0.8_ag0.5_coarse": ["--alpha-R", "0.8", "--alpha-gamma", "0.5"],
              "snap_aR0.8_ag0.25_coarse": ["--alpha-R", "0.8", "--alpha-gamma", "0.25"],
              "snap_aR0.95_ag0.25_coarse": ["--alpha-R", "0.95", "--alpha-gamma", "0.25"],
              "snap_aR0.8_ag1_coarse": ["--alpha-R", "0.8", "--alpha-gamma", "1"],
              # the mesh-convergence partners of the coarse paper cases
              "snap_aR0.9_ag0_default": ["--alpha-R", "0.9", "--alpha-gamma", "0"],
              "snap_aR0.9_ag0.5_default": ["--alpha-R", "0.9", "--alpha-gamma", "0.5"],
              # the grid points whose critical mode only the default mesh resolves
              "snap_aR0.9_ag1.5_default": ["--alpha-R", "0.9", "--alpha-gamma", "1.5"],
              "snap_aR0.8_ag1.5_default": ["--alpha-R", "0.8", "--alpha-gamma", "1.5"],
              # SNAP_SAMPLED_ONLY
              "snap_aR0.95_ag1_default": ["--alpha-R", "0.95", "--alpha-gamma", "1"],
              "snap_aR0.95_ag1.5_default": ["--alpha-R", "0.95", "--alpha-gamma", "1.5"],
              # SNAP_REFINED
              "snap_aR0.8_ag0_cortex1_coarse": ["--alpha-R", "0.8", "--alpha-gamma", "0"],
              # SNAP_KAPPA
              "snap_aR0.9_ag0_kappa1e5_coarse": ["--alpha-R", "0.9", "--alpha-gamma", "0"],
              "snap_aR0.9_ag0_kappa1e7_coarse": ["--alpha-R", "0.9", "--alpha-gamma", "0"],
              # SNAP_EIGENPAIRS
              "snap_aR0.9_ag0_eigenpairs_coarse": ["--alpha-R", "0.9", "--alpha-gamma", "0"],
              # SNAP_SAMPLES
              "snap_aR0.9_ag0_samples4_coarse": ["--alpha-R", "0.9", "--alpha-gamma", "0"],
              "snap_aR0.9_ag0_samples4_default": ["--alpha-R", "0.9", "--alpha-gamma", "0"]}
SNAP_OPTIONS = ["--switch", "--after-snap", "--contact", "ipc",
                "--stop-delta-r", "0.3", "--g-max", "3", "--max-steps", "250",
                "--xdmf-every", "-1", "--no-progress", "--overwrite"]
# Past delta_r 0.14 the default mesh's localised branch is unstable in ever more directions,
# each count change an event located by bisection (minutes a step on 2 cores): its branch
# ends after the stable stretch in contact, before the snap
# At alpha_R = 0.8 the wrinkle loses its stability in the antisymmetric sector, a direction
# the half disk cannot follow: those snaps run on the full disk
# At (0.9, 0) the landed state is also carried onto meshes refined around its furrows
# (OUT/landing.json: its mesh convergence): three times on the default mesh, where the
# windows keep the third level near 200k dofs (the whole cortex's second has 700k), twice
# on the coarse one
SNAP_EXTRA = {"snap_aR0.9_ag0_default": ["--stop-delta-r", "0.15", "--refine-landed", "3"],
              "snap_aR0.9_ag0_coarse": ["--refine-landed", "2"],
              "snap_aR0.8_ag0_coarse": ["--domain", "disk"],
              "snap_aR0.8_ag0.5_coarse": ["--domain", "disk"],
              "snap_aR0.8_ag0.25_coarse": ["--domain", "disk"],
              "snap_aR0.8_ag1_coarse": ["--domain", "disk"],
              "snap_aR0.8_ag1.5_default": ["--domain", "disk"],
              "snap_aR0.8_ag0_cortex1_coarse": ["--domain", "disk", "--refine-surface", "1.0",
                                                "1"],
              "snap_aR0.9_ag0_kappa1e5_coarse": ["--contact-kappa", "1e5"],
              "snap_aR0.9_ag0_kappa1e7_coarse": ["--contact-kappa", "1e7"],
              "snap_aR0.9_ag0_eigenpairs_coarse": ["--eigenpairs", "every"],
              "snap_aR0.9_ag0_samples4_coarse": ["--contact-samples", "4", "--refine-landed",
                                                 "4"],
              "snap_aR0.9_ag0_samples4_default": ["--stop-delta-r", "0.15", "--contact-samples",
                                                  "4", "--refine-landed", "3"]}
# The snap itself on a refined mesh, where the coarse mesh's snap is the pattern sliding
# around its cells (paper/findings.py descent_move): the case with the whole cortex refined
# once (--refine-surface 1.0 1), against the coarse snap case it refines
SNAP_REFINED = {"snap_aR0.8_ag0_cortex1_coarse": "snap_aR0.8_ag0_coarse"}
# The (0.9, 0) snap with the IPC barrier's stiffness a decade below and above its default
# (1 / dhat^3, 1.2e6 on the coarse mesh; run.json contact_barrier), on the run's own mesh:
# how much of the landed loop's ends is the barrier's stiffness, not the mesh's
SNAP_KAPPA = {"snap_aR0.9_ag0_kappa1e5_coarse": "snap_aR0.9_ag0_coarse",
              "snap_aR0.9_ag0_kappa1e7_coarse": "snap_aR0.9_ag0_coarse"}


# The (0.9, 0) coarse snap with the lowest eigenpairs of both sectors at every state
# (--eigenpairs every), not only where the inertia changes: the lowest eigenvalue along the
# landed branch followed down, up to where it loses stability (findings eigen_traces)
SNAP_EIGENPAIRS = {"snap_aR0.9_ag0_eigenpairs_coarse": "snap_aR0.9_ag0_coarse"}
# The (0.9, 0) snaps and their furrow refinement with the IPC barrier on 4 points of
# every quadratic edge of the free boundary (--contact-samples 4), against the node
# polyline's (findings samples_comparison): on the coarse mesh on four levels, where the
# node polyline's carried state starts crossing itself on the fourth; on the default mesh
# on the three levels of its node polyline's study
SNAP_SAMPLES = {"snap_aR0.9_ag0_samples4_coarse": "snap_aR0.9_ag0_coarse",
                "snap_aR0.9_ag0_samples4_default": "snap_aR0.9_ag0_default"}
ANSWER_SAMPLES = 4


def samples_name(name: str, k: int = ANSWER_SAMPLES) -> str:
    """The case `name` with the barrier on k points of every quadratic edge: samples<k>
    before its mesh (snap_<point>_samples4_<mesh>, landing_<point>_samples4_<mesh>_cortex)."""
    parts = name.split("_")
    at = max(i for i, p in enumerate(parts) if p in MESHES)
    return "_".join(parts[:at] + [f"samples{k}"] + parts[at:])


# The answer's snaps with the barrier on 4 points of every quadratic edge, where the node
# polyline lets the quadratic boundary cross itself between nodes: the answer reads them in
# place of their node polyline's case (answer_snap), on that case's options
SAMPLED_SNAPS = ("snap_aR0.9_ag0.5_coarse", "snap_aR0.9_ag0.5_default",
                 "snap_wild_type_coarse", "snap_lis1_coarse",
                 "snap_aR0.9_ag0.25_coarse", "snap_aR0.9_ag1_coarse",
                 "snap_aR0.95_ag0_coarse", "snap_aR0.95_ag0.25_coarse",
                 "snap_aR0.95_ag0.5_coarse", "snap_aR0.8_ag0_coarse",
                 "snap_aR0.8_ag0.25_coarse", "snap_aR0.8_ag0.5_coarse",
                 "snap_aR0.8_ag1_coarse")
for _base in SAMPLED_SNAPS:
    SNAP_SAMPLES[samples_name(_base)] = _base
    SNAP_CASES[samples_name(_base)] = SNAP_CASES[_base]
    SNAP_EXTRA[samples_name(_base)] = [*SNAP_EXTRA.get(_base, ()), "--contact-samples",
                                       str(ANSWER_SAMPLES)]


# Snap cases with the barrier on 4 points of every quadratic edge and no node-polyline
# partner: the grid points at alpha_R = 0.95, alpha_gamma >= 1, where only the default mesh
# resolves the critical mode (m 51 to 54).  Their onset is subcritical, so that the snap
# starts from the critical radial state whatever the primary branch does past it: that
# branch ends by the fold return of their switch cases (BEYOND), not after an hour of
# states unstable in some 70 directions.  Their relaxation at the same g_snap
# (RELAX_CASES) checks where an independent descent lands (findings relax_check).
SNAP_SAMPLED_ONLY = ("snap_aR0.95_ag1_default", "snap_aR0.95_ag1.5_default")
for _name in SNAP_SAMPLED_ONLY:
    SNAP_EXTRA[_name] = [*SNAP_EXTRA.get(_name, ()), "--fold-return", "0.003",
                         "--contact-samples", str(ANSWER_SAMPLES)]


def answer_snap(name: str) -> str:
    """The snap case the answer reads for the snap case `name`: its variant with the barrier
    on 4 points of every quadratic edge where there is one (SNAP_SAMPLES), else itself."""
    sampled = samples_name(name)
    return sampled if SNAP_SAMPLES.get(sampled) == name else name


def snap_base(name: str) -> str:
    """The snap case a variant (SNAP_REFINED, SNAP_KAPPA, SNAP_EIGENPAIRS, SNAP_SAMPLES)
    changes one choice of; a case that is no variant is its own."""
    return (SNAP_REFINED.get(name) or SNAP_KAPPA.get(name) or SNAP_EIGENPAIRS.get(name)
            or SNAP_SAMPLES.get(name) or name)


def snap_resolution(name: str) -> str:
    """The mesh of a snap case: its name's last part (coarse or default)."""
    return name.rsplit("_", 1)[1]


def snap_command(name: str) -> list[str]:
    """The organoid command line of the snap case `name` (SNAP_CASES); an option of
    SNAP_EXTRA replaces SNAP_OPTIONS' value of it."""
    if name not in SNAP_CASES:
        raise SystemExit(f"no snap case named {name!r} (one of {', '.join(SNAP_CASES)})")
    extra = SNAP_EXTRA.get(name, [])
    options = list(SNAP_OPTIONS)
    for opt in extra:
        if opt.startswith("--"):
            options = without_option(options, opt)
    return ["postbuckle", *SNAP_CASES[name], "--resolution", snap_resolution(name),
            *options, *extra, "--out", str(OUT / name)]


# The landed state of a snap case carried onto another refinement (postbuckle
# --refine-landed; the snap case again as level 0, a check that it reproduces): the whole
# cortex refined once, which prefers no furrow, against SNAP_EXTRA's windows around them.
LANDING_CASES = {"landing_aR0.9_ag0_default_cortex": ("snap_aR0.9_ag0_default", 2),
                 "landing_aR0.9_ag0_coarse_cortex": ("snap_aR0.9_ag0_coarse", 2),
                 "landing_aR0.9_ag0.5_default_cortex": ("snap_aR0.9_ag0.5_default", 1),
                 "landing_wild_type_coarse_cortex": ("snap_wild_type_coarse", 2),
                 "landing_lis1_coarse_cortex": ("snap_lis1_coarse", 2),
                 "landing_aR0.9_ag0.5_coarse_cortex": ("snap_aR0.9_ag0.5_coarse", 2),
                 "landing_aR0.9_ag1_coarse_cortex": ("snap_aR0.9_ag1_coarse", 2),
                 "landing_aR0.9_ag0.25_coarse_cortex": ("snap_aR0.9_ag0.25_coarse", 2),
                 "landing_aR0.95_ag0_coarse_cortex": ("snap_aR0.95_ag0_coarse", 2),
                 "landing_aR0.95_ag0.25_coarse_cortex": ("snap_aR0.95_ag0.25_coarse", 2),
                 "landing_aR0.95_ag0.5_coarse_cortex": ("snap_aR0.95_ag0.5_coarse", 2),
                 "landing_aR0.9_ag0_coarse_cortex_same_barrier": ("snap_aR0.9_ag0_coarse", 2),
                 "landing_aR0.9_ag0_coarse_cortex_clamped": ("snap_aR0.9_ag0_coarse", 2),
                 "landing_aR0.9_ag0_default_cortex_clamped": ("snap_aR0.9_ag0_default", 2),
                 # the barrier on 4 points of every quadratic edge (SNAP_SAMPLES); on the
                 # default mesh once, whose second level has 700k dofs
                 "landing_aR0.9_ag0_samples4_coarse_cortex": ("snap_aR0.9_ag0_samples4_coarse",
                                                              2),
                 "landing_aR0.9_ag0_samples4_default_cortex": (
                     "snap_aR0.9_ag0_samples4_default", 1),
                 # the full disk's (SNAP_EXTRA)
                 "landing_aR0.8_ag0_coarse_cortex": ("snap_aR0.8_ag0_coarse", 2),
                 "landing_aR0.8_ag0.25_coarse_cortex": ("snap_aR0.8_ag0.25_coarse", 2),
                 "landing_aR0.8_ag0.5_coarse_cortex": ("snap_aR0.8_ag0.5_coarse", 2),
                 "landing_aR0.8_ag1_coarse_cortex": ("snap_aR0.8_ag1_coarse", 2)}
# the answer's snaps on 4 points of every quadratic edge (SAMPLED_SNAPS), refined in the
# whole cortex as their node polyline's
for _name, (_snap, _levels) in list(LANDING_CASES.items()):
    if _snap in SAMPLED_SNAPS and _name.endswith("_cortex"):
        LANDING_CASES[samples_name(_name)] = (samples_name(_snap), _levels)
# The _same_barrier cases keep their snap run's IPC barrier on the refined levels
# (--refine-landed-dhat run): against the same case with each mesh's own barrier, the
# barrier's share of a change from level to level.
SAME_BARRIER = {"landing_aR0.9_ag0_coarse_cortex_same_barrier"}
# The _clamped cases judge stability with the barrier's corners clamped (--contact-corners
# clamped, organoid.fem.contact "Corners"): against the same case judged by the raw
# Hessian, where the polyline's corners decide the loop's ends and where the body does.
# Their level 0 is their snap case with that verdict: its descent can stop elsewhere.
CLAMPED = {"landing_aR0.9_ag0_coarse_cortex_clamped", "landing_aR0.9_ag0_default_cortex_clamped"}
# The cases run on more than one MPI rank (mpirun -n N python paper/run_beyond.py
# --landing NAME): the default mesh's, whose refined levels have 200k to 700k dofs.  Their
# level 0 is the snap case again on those ranks (findings rank_comparison: against the
# snap case's own run, on one rank).
MPI_RANKS = {"landing_aR0.9_ag0_default_cortex": 2, "landing_aR0.9_ag0.5_default_cortex": 2,
             "landing_aR0.9_ag0_default_cortex_clamped": 2}
# and the cases on 4 samples of those (the same meshes)
MPI_RANKS.update({samples_name(n): r for n, r in list(MPI_RANKS.items())
                  if n in LANDING_CASES and samples_name(n) in LANDING_CASES})


def without_option(cmd: list[str], option: str) -> list[str]:
    """cmd without `option` and its one value (cmd itself if it has none, or `option`
    is a flag: followed by another option or nothing)."""
    if option not in cmd:
        return cmd
    k = cmd.index(option)
    if k + 1 == len(cmd) or cmd[k + 1].startswith("--"):
        return cmd
    return cmd[:k] + cmd[k + 2:]


def landing_command(name: str) -> list[str]:
    """The organoid command line of the landing case `name` (LANDING_CASES)."""
    if name not in LANDING_CASES:
        raise SystemExit(f"no landing case named {name!r} (one of {', '.join(LANDING_CASES)})")
    snap, levels = LANDING_CASES[name]
    cmd = without_option(snap_command(snap), "--refine-landed")
    k = cmd.index("--out")
    barrier = ["--refine-landed-dhat", "run"] if name in SAME_BARRIER else []
    corners = ["--contact-corners", "clamped"] if name in CLAMPED else []
    return cmd[:k] + ["--refine-landed", str(levels), "--refine-landed-where", "cortex",
                      *barrier, *corners, "--out", str(OUT / name)]


def run_snap(name: str) -> int:
    from organoid.cli import main as organoid
    return organoid(snap_command(name))


# The state after the snap by organoid relax at the grid points whose snap cases are
# SNAP_SAMPLED_ONLY (alpha_R = 0.95, alpha_gamma >= 1, the default mesh): the relaxation
# starts where the snap case's descent does, from the radial state at g_snap (SnapOptions.
# g_snap of the switch case's critical point, written out to 10 digits) pushed along its
# lowest eigenvector, with the same barrier (4 points of every quadratic edge), so that it
# checks by another command that the snap case lands where it says (findings
# relax_check); without its snap case it gives the landed state without the loop.
RELAX_CASES = {"relax_aR0.95_ag1_default": (["--alpha-R", "0.95", "--alpha-gamma", "1"],
                                            "2.5138618228"),
               "relax_aR0.95_ag1.5_default": (["--alpha-R", "0.95", "--alpha-gamma", "1.5"],
                                              "2.5142966764")}
RELAX_OPTIONS = ["--switch", "--contact", "ipc", "--contact-samples", str(ANSWER_SAMPLES),
                 "--xdmf-every", "-1", "--no-progress", "--overwrite"]


def relax_command(name: str) -> list[str]:
    """The organoid command line of the relax case `name` (RELAX_CASES)."""
    if name not in RELAX_CASES:
        raise SystemExit(f"no relax case named {name!r} (one of {', '.join(RELAX_CASES)})")
    params, g = RELAX_CASES[name]
    return ["relax", *params, "--resolution", snap_resolution(name), "--g", g,
            *RELAX_OPTIONS, "--out", str(OUT / name)]


def run_relax(name: str) -> int:
    from organoid.cli import main as organoid
    return organoid(relax_command(name))


# The distinct states at one g (organoid distinct, by deflation) near the branches of a snap
# case: from the state of each of its branches nearest g (their states saved by a rerun of
# the snap case with --save-states in a scratch directory, 28 MB, not kept), the radial
# state, the state relax --switch lands on and the descents from the radial state pushed
# along its three lowest eigenvectors.
DISTINCT_CASES = {"distinct_aR0.9_ag0_coarse": ("snap_aR0.9_ag0_coarse", 1.78)}
DISTINCT_OPTIONS = ["--radial", "--switch", "--descents", "3", "--count", "10",
                    "--directions", "2", "--contact", "ipc", "--resolution", "coarse",
                    "--no-xdmf", "--no-progress", "--overwrite"]


def rows_near(observables: Path, g: float) -> list[int]:
    """For every branch of the run whose g range holds g, its row nearest g."""
    with open(observables) as f:
        rows = list(csv.DictReader(f))
    out = []
    for b in sorted({r["branch"] for r in rows}, key=int):
        mine = [(abs(float(r["g"]) - g), i) for i, r in enumerate(rows) if r["branch"] == b]
        gs = [float(rows[i]["g"]) for _, i in mine]
        if min(gs) <= g <= max(gs):
            out.append(min(mine)[1])
    return out


def distinct_commands(name: str, scratch: Path) -> list[list[str]]:
    """The organoid command lines of the distinct case `name` (DISTINCT_CASES): the snap
    case again with its states saved into `scratch`, then `organoid distinct`."""
    if name not in DISTINCT_CASES:
        raise SystemExit(f"no distinct case named {name!r} (one of "
                         f"{', '.join(DISTINCT_CASES)})")
    snap, g = DISTINCT_CASES[name]
    saved = scratch / snap
    # the states of the run's own mesh are what it needs: no refined levels
    pb = without_option(snap_command(snap), "--refine-landed")
    pb[pb.index("--out") + 1] = str(saved)
    rows = rows_near(OUT / snap / "observables.csv", g)
    return [pb + ["--save-states"],
            ["distinct", *SNAP_CASES[snap], "--g", repr(g), "--from", str(saved),
             *[a for r in rows for a in ("--row", str(r))], *DISTINCT_OPTIONS,
             "--out", str(OUT / name)]]


def run_distinct(name: str) -> int:
    import tempfile
    from organoid.cli import main as organoid
    with tempfile.TemporaryDirectory(prefix="organoid-distinct-") as scratch:
        for cmd in distinct_commands(name, Path(scratch)):
            rc = organoid(cmd)
            if rc != 0:
                return rc
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", default="paper",
                    choices=("paper", "grid", "gaps", "convergence", "imperfect",
                             "stiffening", "presets", "fine", "refine", "all"))
    ap.add_argument("--list", action="store_true", help="list the cases and exit")
    ap.add_argument("--only", metavar="NAME",
                    help="run only the case of this name (see --list), even if done")
    ap.add_argument("--summarise-only", action="store_true",
                    help="only add the finished runs on disk to the summary (no computing)")
    ap.add_argument("--snap", metavar="NAME",
                    help="run this after-snap case (SNAP_CASES) into its directory")
    ap.add_argument("--relax", metavar="NAME",
                    help="run this relaxation at the snap's g (RELAX_CASES) into its directory")
    ap.add_argument("--distinct", metavar="NAME",
                    help="run this distinct-states case (DISTINCT_CASES) into its directory")
    ap.add_argument("--landing", metavar="NAME",
                    help="run this refinement of a landed state (LANDING_CASES) into its "
                         "directory")
    ap.add_argument("--resume", action="store_true",
                    help="--landing: go on from the landed levels already in its directory "
                         "(postbuckle --resume-landed) instead of starting again")
    ap.add_argument("--case", metavar="NAME",
                    help="run this case into its directory only (no summary); exit status 1 "
                         "if it fails")
    ap.add_argument("--summary", action="store_true",
                    help="write the summary of the set's cases from their run directories "
                         "only (no computing, the rows of other cases dropped)")
    args = ap.parse_args(argv)
    if args.resume and not args.landing:
        ap.error("--resume needs --landing")
    OUT.mkdir(parents=True, exist_ok=True)
    summary_path = HERE / "figures" / "beyond_summary.csv"
    if args.snap:
        return run_snap(args.snap)
    if args.relax:
        return run_relax(args.relax)
    if args.distinct:
        return run_distinct(args.distinct)
    if args.landing:
        from mpi4py import MPI
        from organoid.cli import main as organoid
        cmd = landing_command(args.landing)
        if args.resume:
            cmd = [c for c in cmd if c != "--overwrite"] + ["--resume-landed"]
        ranks = MPI_RANKS.get(args.landing, 1)
        if MPI.COMM_WORLD.size != ranks:
            if MPI.COMM_WORLD.rank == 0:
                print(f"run_beyond: --landing {args.landing} runs on {ranks} MPI rank"
                      f"{'s' if ranks > 1 else ''} (mpirun -n {ranks}), not "
                      f"{MPI.COMM_WORLD.size}", file=sys.stderr)
            return 2
        return organoid(cmd)
    if args.case:
        return run_one(args.case)
    if args.summary:
        rows = [summarise_existing(aR, ag, mesh, kind, gent, preset)
                for aR, ag, mesh, kind, _, gent, preset in cases(args.set)]
        write_summary({r["case"]: r for r in rows if r is not None}, summary_path)
        return 0
    done = read_summary(summary_path)
    todo = [c for c in cases(args.set)
            if (name_of(c) == args.only if args.only else name_of(c) not in done)]
    if args.list:
        for c in cases(args.set):
            name = name_of(c)
            print(name, "done" if name in done else "to do")
        return 0
    for c in todo:
        aR, ag, mesh, kind, secondary, gent, preset = c
        try:
            row = run_case(*c) if not args.summarise_only \
                else summarise_existing(aR, ag, mesh, kind, gent, preset)
            if row is None:
                continue
        except Exception as e:  # one failed case must not lose the others: say so, go on
            print(f"{name_of(c)}: FAILED: {type(e).__name__}: {e}",
                  file=sys.stderr)
            continue
        done = {**read_summary(summary_path), row["case"]: row}  # other runners may write
        write_summary(done, summary_path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
