"""Argument helpers shared by every command: the parameter options, exit codes, errors.

Every command module of this package provides ``add_arguments(parser)`` and
``run(args) -> int``; the table in organoid.cli lists them.  Nothing outside this
package (and organoid.cli, its entry point) imports it.

The model parameters are given either dimensionless (--alpha-R, --alpha-gamma, --alpha-k)
or physical (--mu, --gamma, --R-o, --R-i, --k-s), never both, and a swept parameter is
never given as well: `resolve_inputs` is the one rule every command applies, so that no
input is silently ignored.  Every validation message names the option it is about.
"""
from __future__ import annotations

import math

from ..params import ParameterError, Params, PhysicalParams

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


def check_g_max(value, option: str = "--g-max") -> float:
    """A largest growth g_max: finite and > 1."""
    if not (math.isfinite(value) and value > 1):
        raise ParameterError(f"{option}: g_max must be a finite number > 1, got {value!r}")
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


__all__ = ["EXIT_OK", "EXIT_FAILED", "EXIT_USAGE", "UsageError", "ParameterError",
           "add_dimensionless", "params_from_args", "resolve_inputs", "named",
           "check_finite", "check_g_max", "check_int_range", "check_m_max", "M_MAX_LIMIT"]
