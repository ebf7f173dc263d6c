"""PETSc/SLEPc plumbing shared by every solver: converged-reason names, options prefixes
(stable and user-visible), options pushed and cleaned, and the MUMPS factor set-up.

Prefixes.  Every solver of the package has a fixed prefix (PREFIXES), so that a user can
address it: ``--petsc-option organoid_newton_snes_max_it=40`` on the command line, or
``petsc_options={"organoid_newton_snes_max_it": 40}`` in the drivers.  Several solvers may
share a prefix: options are pushed into the database only while a solver is configured
(`pushed_options`), then removed, as in DOLFINx's NonlinearProblem and dolfiny.
"""
from __future__ import annotations

import contextlib
import math

from petsc4py import PETSc


PREFIXES = {
    "newton": "organoid_newton_",          # equilibrium Newton (SNES)
    "stability_newton": "organoid_polish_",  # Newton polishing a radial state
    "eps": "organoid_eps_",                # SLEPc eigen-solver of the Hessian
    "inertia": "organoid_inertia_",        # MUMPS LDL^T of the Hessian
    "arclength": "organoid_arclength_",    # bordered Newton of the arclength continuation
    "koiter": "organoid_koiter_",          # linear solves of the Koiter analysis
    "descent": "organoid_descent_",        # Newton of the proximal descent (relax)
    "deflation": "organoid_deflation_",    # deflated Newton (distinct)
}


def _names(enum) -> dict:
    return {v: k for k, v in vars(enum).items() if isinstance(v, int) and not k.startswith("_")}


def reason_name(kind: str, code: int) -> str:
    """PETSc's name of a converged reason: kind is "snes", "ksp" or "eps"."""
    if kind == "snes":
        table = _names(PETSc.SNES.ConvergedReason)
    elif kind == "ksp":
        table = _names(PETSc.KSP.ConvergedReason)
    elif kind == "eps":
        from slepc4py import SLEPc
        table = _names(SLEPc.EPS.ConvergedReason)
    else:
        raise ValueError(f"unknown solver kind {kind!r}")
    return table.get(int(code), str(code))


class PetscOptionError(ValueError):
    """A user PETSc option that no solver of the package would read."""


def check_petsc_options(options: dict | None) -> dict:
    """Validate user PETSc options: every key must start with one of the package's
    prefixes (PREFIXES); values are kept as strings.  Returns a new dict."""
    out = {}
    for key, value in (options or {}).items():
        k = str(key).lstrip("-")
        if not any(k.startswith(p) and len(k) > len(p) for p in PREFIXES.values()):
            raise PetscOptionError(
                f"PETSc option {key!r} must start with one of the solver prefixes "
                f"{', '.join(sorted(PREFIXES.values()))}")
        out[k] = "" if value is None else str(value)
    return out


def parse_petsc_options(items) -> dict:
    """KEY=VALUE strings (KEY= for a flag) into a validated dict.  A KEY without "=" is
    refused: PETSc would read the option as set without a value, and an option that needs
    one fails only inside the solver."""
    opts = {}
    for item in items or ():
        key, sep, value = str(item).partition("=")
        if not key:
            raise PetscOptionError(f"PETSc option must be KEY=VALUE, got {item!r}")
        if not sep:
            raise PetscOptionError(f"{item!r} has no value: give KEY=VALUE (KEY= for a flag "
                                   f"such as organoid_newton_snes_monitor=)")
        opts[key] = value
    return check_petsc_options(opts)


# the kind of PETSc object that reads each prefix's options
_READER = {"organoid_newton_": "snes", "organoid_polish_": "snes",
           "organoid_arclength_": "snes", "organoid_deflation_": "snes",
           "organoid_inertia_": "ksp",
           "organoid_koiter_": "ksp", "organoid_eps_": "eps"}


def check_petsc_values(options: dict | None) -> dict:
    """PetscOptionError unless every option's value is accepted by the kind of solver that
    reads its prefix: a throwaway SNES/KSP/EPS on COMM_SELF reads them (setFromOptions),
    so that e.g. organoid_newton_snes_max_it=abc or organoid_inertia_pc_type=nope is one
    sentence before any work, not a PETSc error in the middle of a run.  Returns options."""
    options = dict(options or {})
    for prefix, kind in _READER.items():
        mine = {k[len(prefix):]: v for k, v in options.items() if k.startswith(prefix)}
        if not mine:
            continue
        if kind == "eps":
            from slepc4py import SLEPc
            obj = SLEPc.EPS().create(PETSc.COMM_SELF)
        elif kind == "snes":
            obj = PETSc.SNES().create(PETSc.COMM_SELF)
        else:
            obj = PETSc.KSP().create(PETSc.COMM_SELF)
        try:
            with pushed_options(prefix, mine):
                obj.setOptionsPrefix(prefix)
                obj.setFromOptions()
        except PETSc.Error as e:
            given = ", ".join(f"{prefix}{k}={v}" for k, v in mine.items())
            raise PetscOptionError(f"PETSc refused the value of one of {given} (error code "
                                   f"{e.ierr}: a value of the wrong type or an unknown "
                                   f"type name)") from None
        finally:
            obj.destroy()
    return options


def options_for(prefix: str, defaults: dict, user: dict | None) -> dict:
    """The options of one solver: its defaults, overridden by the user options that carry
    its prefix (given with the prefix; returned without it)."""
    out = {k: v for k, v in defaults.items()}
    for key, value in (user or {}).items():
        if key.startswith(prefix):
            out[key[len(prefix):]] = value
    return out


@contextlib.contextmanager
def pushed_options(prefix: str, options: dict):
    """Options set under the prefix for the block (call setFromOptions inside), then
    removed again, so that nothing leaks into another solver."""
    db = PETSc.Options()
    keys = []
    try:
        for k, v in options.items():
            db[f"{prefix}{k}"] = v
            keys.append(f"{prefix}{k}")
        yield db
    finally:
        for k in keys:
            db.delValue(k)


# MUMPS controls, set on the factor itself: options read at factor creation would have to
# outlive `pushed_options`.  ICNTL(14) = 80: more workspace for the delayed pivots of the
# symmetric indefinite saddle-point matrices; ICNTL(13) = 1: no ScaLAPACK on the root front
# (else MUMPS' parallel inertia is wrong); ICNTL(24) = 1: null-pivot detection, which PETSc
# needs to report the inertia.
MUMPS_LU = {14: 80}
MUMPS_INERTIA = {13: 1, 14: 80, 24: 1}
# and ICNTL(33) = 1: the determinant, a by-product of the factorisation (ldlt_log_determinant)
MUMPS_LDLT = {**MUMPS_INERTIA, 33: 1}


def setup_mumps(pc, icntl: dict = MUMPS_LU, operators=None):
    """Create the MUMPS factor of an LU/Cholesky PC and set its ICNTL entries.  With
    `operators` (a Mat) they are set on the KSP first (the factor needs them)."""
    if operators is not None:
        pc.setOperators(operators)
    if pc.getType() not in ("lu", "cholesky") or pc.getFactorSolverType() != "mumps":
        return None
    pc.setFactorSetUpSolverType()
    F = pc.getFactorMatrix()
    for k, v in icntl.items():
        F.setMumpsIcntl(k, v)
    return F


def ldlt_solver(comm, prefix: str, petsc_options: dict | None = None):
    """A preonly KSP on the MUMPS LDL^T (Cholesky PC) of a symmetric matrix, with the
    user options of `prefix` pushed while it is configured (ldlt_factor factorises)."""
    ksp = PETSc.KSP().create(comm)
    ksp.setOptionsPrefix(prefix)
    ksp.setType("preonly")
    ksp.getPC().setType("cholesky")
    ksp.getPC().setFactorSolverType("mumps")
    with pushed_options(prefix, options_for(prefix, {}, petsc_options)):
        ksp.setFromOptions()
    return ksp


def ldlt_factor(ksp, A) -> tuple:
    """Factorise the symmetric A on the ldlt_solver `ksp` (MUMPS_LDLT controls) and
    return the (negative, zero, positive) pivot counts; PETSc.Error if it fails."""
    ksp.setOperators(A)
    setup_mumps(ksp.getPC(), MUMPS_LDLT)
    ksp.setUp()
    neg, zero, pos = ksp.getPC().getFactorMatrix().getInertia()
    return int(neg), int(zero), int(pos)


def ldlt_log_determinant(ksp) -> float:
    """log |det A| of the last ldlt_factor on `ksp` (MUMPS' mantissa RINFOG(12) times
    2^INFOG(34); its null pivots left out), NaN if MUMPS gives none.  Its sign is the
    pivots' (-1)^negative: the magnitude is what a root finder needs besides the sign."""
    try:
        F = ksp.getPC().getFactorMatrix()
        mantissa, exponent = F.getMumpsRinfog(12), F.getMumpsInfog(34)
    except (PETSc.Error, AttributeError):
        return math.nan
    if not mantissa:
        return math.nan
    return math.log(abs(mantissa)) + exponent * math.log(2.0)


def direct_solver_options(factor: str = "lu") -> dict:
    """The KSP/PC options of a MUMPS direct solve (selected explicitly)."""
    return {"ksp_type": "preonly", "pc_type": factor, "pc_factor_mat_solver_type": "mumps"}
