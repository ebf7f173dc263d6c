"""Argument helpers shared by every command: the parameter options, exit codes, errors.

Every command module of this package provides ``add_arguments(parser)`` and
``run(args) -> int``; the table in organoid.cli lists them.  Nothing outside this
package (and organoid.cli, its entry point) imports it.

The model parameters are given either dimensionless (--alpha-R, --alpha-gamma, --alpha-k)
or physical (--mu, --gamma, --R-o, --R-i, --k-s), never both, and a swept parameter is
never given as well: `resolve_inputs` is the one rule every command applies, so that no
input is silently ignored.  Every validation message names the option it is about.

The tissue model (`add_model_options`, `tissue_from_args`): --material neo-hookean|gent|yeoh
with its parameters (--gent-Jm required for gent, --yeoh-c2 required and --yeoh-c3 optional
for yeoh; a parameter of another material is a conflict) and --growth
isotropic|tangential|radial, one organoid.tissue.Tissue; the defaults are the paper's model.
"""
from __future__ import annotations

import math

from ..materials import GROWTH_LAWS, MATERIALS, make_growth, make_material
from ..params import ParameterError, Params, PhysicalParams
from ..tissue import Tissue

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2

# field of Params / PhysicalParams -> its option
DIMENSIONLESS = {"alpha_R": "--alpha-R", "alpha_gamma": "--alpha-gamma",
                 "alpha_k": "--alpha-k"}
PHYSICAL = {"mu": "--mu", "gamma": "--gamma", "R_o": "--R-o", "R_i": "--R-i", "k_s": "--k-s"}
PHYSICAL_REQUIRED = ("mu", "gamma", "R_o", "R_i")
# which physical inputs make each dimensionless parameter (eq. par_adim, Appendix B)
MADE_FROM = {"alpha_R": ("R_i", "R_o"), "alpha_gamma": ("gamma", "mu", "R_o"),
             "alpha_k": ("k_s", "R_o", "mu")}


class UsageError(Exception):
    """Bad command-line input (exit status 2)."""


def check_sphere_springs(geometry: str, alpha_k: float, option: str = "--alpha-k/--k-s"):
    """The sphere has no Matrigel springs: alpha_k must be 0 with --geometry sphere
    (UsageError naming `option`)."""
    if geometry == "sphere" and alpha_k != 0.0:
        raise UsageError(f"{option}: the sphere has no Matrigel springs (alpha_k must be 0 "
                         "with --geometry sphere)")


def add_dimensionless(p):
    """--alpha-R/--alpha-gamma/--alpha-k, or physical --mu/--gamma/--R-o/--R-i/--k-s.
    Every default is None so that "given" can be told from "left out"; the effective
    defaults are alpha_gamma = alpha_k = 0 and k_s = 0 (resolve_inputs)."""
    p.add_argument("--alpha-R", type=float, help="R_i/R_o in (0, 1)")
    p.add_argument("--alpha-gamma", type=float,
                   help="gamma/(mu R_o) in [0, 1e3] (default 0)")
    p.add_argument("--alpha-k", type=float,
                   help="k_s R_o/mu in [0, 1e3] (Appendix B; default 0)")
    g = p.add_argument_group("physical inputs (SI) instead of alpha_*")
    g.add_argument("--mu", type=float, help="shear modulus [Pa]")
    g.add_argument("--gamma", type=float, help="surface tension [N/m]")
    g.add_argument("--R-o", type=float, help="outer radius [m]")
    g.add_argument("--R-i", type=float, help="lumen radius [m]")
    g.add_argument("--k-s", type=float, help="spring constant [N/m^3] (default 0)")


def named(option: str, error: Exception) -> ParameterError:
    """`error`'s message prefixed with the option it is about (unless it names it)."""
    msg = str(error)
    return ParameterError(msg if msg.startswith(option) else f"{option}: {msg}")


def _given(args, names) -> list:
    return [n for n in names if getattr(args, n, None) is not None]


def resolve_inputs(args, swept: str | None = None) -> dict:
    """The dimensionless parameters the command line gives, as a dict of Params fields
    (validated, defaults filled in; without `swept`, which must not be given).

    The one rule: the dimensionless and the physical inputs are exclusive; physical inputs
    need all of --mu, --gamma, --R-o, --R-i (--k-s optional); --alpha-R is required unless
    swept; a swept parameter given in any form (--alpha-gamma, or --gamma with --mu ...) is
    refused."""
    dim = _given(args, DIMENSIONLESS)
    phys = _given(args, PHYSICAL)
    if dim and phys:
        raise UsageError(
            "give either the dimensionless inputs (--alpha-R, --alpha-gamma, --alpha-k) or "
            "the physical ones (--mu, --gamma, --R-o, --R-i, --k-s), not both: got "
            + ", ".join(DIMENSIONLESS[n] for n in dim) + " with "
            + ", ".join(PHYSICAL[n] for n in phys))
    if phys:
        missing = [PHYSICAL[n] for n in PHYSICAL_REQUIRED if n not in phys]
        if missing:
            raise UsageError("physical inputs need all of --mu, --gamma, --R-o, --R-i "
                             f"(missing {', '.join(missing)})")
        values = {n: getattr(args, n) for n in PHYSICAL}
        values["k_s"] = 0.0 if values["k_s"] is None else values["k_s"]
        try:
            pp = PhysicalParams(**values)
        except ParameterError as e:
            name = str(e).split(" ", 1)[0]
            raise named(PHYSICAL.get(name, "--" + name), e) from None
        made = {"alpha_R": pp.R_i / pp.R_o, "alpha_gamma": pp.gamma / (pp.mu * pp.R_o),
                "alpha_k": pp.k_s * pp.R_o / pp.mu}
        given = {"alpha_R", "alpha_gamma"} | ({"alpha_k"} if args.k_s is not None else set())
        if swept is not None and swept in given:
            opts = ", ".join(PHYSICAL[n] for n in MADE_FROM[swept] if n in phys)
            raise UsageError(f"{swept} is swept (--from/--to) but also given by {opts}; "
                             f"leave those out or sweep another parameter")
        origin = {k: "/".join(PHYSICAL[n] for n in MADE_FROM[k]) for k in made}
    else:
        if swept is not None and swept in dim:
            raise UsageError(f"{DIMENSIONLESS[swept]} is the swept parameter; "
                             f"give its range with --from/--to only")
        if "alpha_R" not in dim and swept != "alpha_R":
            raise UsageError("--alpha-R is required (or --mu --gamma --R-o --R-i)")
        made = {n: getattr(args, n) for n in DIMENSIONLESS}
        origin = dict(DIMENSIONLESS)
    fixed = {"alpha_R": made["alpha_R"],
             "alpha_gamma": 0.0 if made["alpha_gamma"] is None else made["alpha_gamma"],
             "alpha_k": 0.0 if made["alpha_k"] is None else made["alpha_k"]}
    probe = dict(fixed)
    if swept is not None:
        probe[swept] = 0.5 if swept == "alpha_R" else 0.0  # any valid value
    try:
        Params(**probe)
    except ParameterError as e:
        name = str(e).split(" ", 1)[0]
        raise named(origin.get(name, name), e) from None
    if swept is not None:
        fixed.pop(swept)
    return {k: float(v) for k, v in fixed.items()}


def params_from_args(args) -> Params:
    """Params from the command line (see resolve_inputs for the rule)."""
    return Params(**resolve_inputs(args))


# ---- one-option checks: the message names the option -----------------------------------
def check_finite(value, option: str) -> float:
    if not math.isfinite(value):
        raise ParameterError(f"{option} must be a finite number, got {value!r}")
    return float(value)


# growth beyond this is far past every threshold of the model (the interface modes set in
# below g ~ 3.5) and only makes the g grids of the searches astronomically long
G_MAX_LIMIT = 100.0


def check_g_max(value, option: str = "--g-max") -> float:
    """A largest growth g_max in (1, G_MAX_LIMIT]."""
    if not (math.isfinite(value) and 1 < value <= G_MAX_LIMIT):
        raise ParameterError(f"{option}: g_max must be a finite number in (1, "
                             f"{G_MAX_LIMIT:g}], got {value!r}")
    return float(value)


def check_int_range(value, option: str, lo: int, hi: int | None = None) -> int:
    if value < lo or (hi is not None and value > hi):
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ParameterError(f"{option} must be {rng}, got {value}")
    return int(value)


# modes beyond a few hundred are far above any critical wavenumber of the model (the
# interface modes reach m ~ 55) and only cost time
M_MAX_LIMIT = 2000


def check_m_max(value, option: str = "--m-max"):
    return None if value is None else check_int_range(value, option, 2, M_MAX_LIMIT)


# ---- the tissue model: material and growth law (docs/extensions.md) ---------------------
# material -> {its parameter (a field of organoid.materials): its option}
MATERIAL_OPTIONS = {"neo-hookean": {}, "gent": {"J_m": "--gent-Jm"},
                    "yeoh": {"c2": "--yeoh-c2", "c3": "--yeoh-c3"}}
# parameters without a default on the command line: a result is never silently parameterised
MATERIAL_REQUIRED = {"gent": ("J_m",), "yeoh": ("c2",)}
# below this the Gent tissue locks up at a strain (I1 - 2 = J_m) that the growth searches
# cannot resolve: g would have to be told from 1 to better than 1e-12
GENT_JM_MIN = 1e-4
_DEST = {"--gent-Jm": "gent_Jm", "--yeoh-c2": "yeoh_c2", "--yeoh-c3": "yeoh_c3"}


def add_model_options(p):
    """--material, --gent-Jm, --yeoh-c2, --yeoh-c3, --growth (defaults: the paper's model,
    neo-Hookean tissue with isotropic growth)."""
    g = p.add_argument_group("tissue model (default: the paper's neo-Hookean tissue with "
                             "isotropic growth; docs/extensions.md)")
    g.add_argument("--material", default="neo-hookean", choices=tuple(MATERIALS),
                   help="strain energy W(I1): neo-hookean (the paper), gent (needs "
                        "--gent-Jm), yeoh (needs --yeoh-c2)").noun = "material"
    g.add_argument("--gent-Jm", type=float, metavar="J",
                   help="Gent lock-up J_m > 0: W = -J_m/2 log(1 - (I1 - 2)/J_m) "
                        "(required with --material gent)")
    g.add_argument("--yeoh-c2", type=float, metavar="C",
                   help="Yeoh c2: W = (I1-2)/2 + c2 (I1-2)^2 + c3 (I1-2)^3 "
                        "(required with --material yeoh)")
    g.add_argument("--yeoh-c3", type=float, metavar="C",
                   help="Yeoh c3 >= 0 (default 0; only with --material yeoh)")
    g.add_argument("--growth", default="isotropic", choices=tuple(GROWTH_LAWS),
                   help="growth law of the cortex: isotropic G = g I (the paper), "
                        "tangential (hoop growth only), radial (radial growth only)"
                   ).noun = "growth law"


def tissue_from_args(args) -> Tissue:
    """The Tissue of --material/--gent-Jm/--yeoh-c2/--yeoh-c3/--growth, validated with the
    option named in every message.  A parameter of
    another material is a conflict (UsageError); a required one missing too."""
    name = getattr(args, "material", None) or "neo-hookean"
    own = MATERIAL_OPTIONS.get(name)
    if own is None:  # argparse's choices normally catch it first
        raise UsageError(f"--material: material must be one of {', '.join(MATERIALS)}, "
                         f"got {name!r}")
    values = {}
    for mat, fields in MATERIAL_OPTIONS.items():
        for fld, option in fields.items():
            v = getattr(args, _DEST[option], None)
            if v is None:
                continue
            if mat != name:
                raise UsageError(f"{option} is a parameter of --material {mat}, not of "
                                 f"--material {name}; leave it out or choose --material {mat}")
            values[fld] = check_finite(v, option)
    if name == "gent" and "J_m" in values and 0 < values["J_m"] < GENT_JM_MIN:
        raise ParameterError(f"--gent-Jm must be >= {GENT_JM_MIN:g} (the tissue would lock "
                             f"up at I1 - 2 = J_m, a strain below the resolution of the growth "
                             f"search), got {values['J_m']!r}")
    missing = [own[f] for f in MATERIAL_REQUIRED.get(name, ()) if f not in values]
    if missing:
        raise UsageError(f"--material {name} needs {', '.join(missing)} (no default: the "
                         f"result would be silently parameterised)")
    try:
        material = make_material(name, **values)
    except ParameterError as e:
        msg = str(e)
        # the option of the parameter the message is about (Yeoh: c3 < 0 or else c2)
        if name == "yeoh":
            option = "--yeoh-c3" if values.get("c3", 0.0) < 0 else "--yeoh-c2"
        else:
            option = next((o for f, o in own.items() if f in msg), "--material")
        raise named(option, e) from None
    growth = make_growth(getattr(args, "growth", None) or "isotropic")
    return Tissue(material, growth)


# ---- commands that do not distribute their work over MPI ranks ------------------------
_TAG_STATUS = 77


def on_rank0(work) -> int:
    """work() -> exit status on rank 0 only when started under mpirun with several ranks
    (it prints and writes once); the other ranks wait and return rank 0's status, which
    is EXIT_USAGE for bad input, EXIT_FAILED for any other error, 128 + n for a signal.
    Serially: work()."""
    from ..progress import started_by_launcher
    if not started_by_launcher():
        return work()
    from mpi4py import MPI
    comm = MPI.COMM_WORLD
    if comm.Get_size() == 1:
        return work()
    if comm.Get_rank() != 0:
        return _wait_for_status(comm)
    status = EXIT_FAILED
    try:
        status = int(work())
        return status
    except (UsageError, ParameterError):
        status = EXIT_USAGE
        raise
    except KeyboardInterrupt as e:
        from ..signals import exit_status
        status = exit_status(e)
        raise
    finally:
        for r in range(1, comm.Get_size()):
            comm.send(status, dest=r, tag=_TAG_STATUS)


def _wait_for_status(comm) -> int:
    """Rank 0's status, polled (a blocking receive would spin a core at 100 %)."""
    import time
    req = comm.irecv(source=0, tag=_TAG_STATUS)
    while True:
        done, status = req.test()
        if done:
            return int(status)
        time.sleep(0.05)


__all__ = ["on_rank0", "add_model_options", "tissue_from_args", "MATERIAL_OPTIONS", "MATERIAL_REQUIRED",
           "EXIT_OK", "EXIT_FAILED", "EXIT_USAGE", "UsageError", "ParameterError",
           "add_dimensionless", "params_from_args", "resolve_inputs", "named",
           "check_finite", "check_g_max", "check_int_range", "check_m_max", "M_MAX_LIMIT",
           "G_MAX_LIMIT", "GENT_JM_MIN"]
