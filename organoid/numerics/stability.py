"""Stability of any state: the Hessian of an energy at the state held in a Function, its
lowest eigenpairs (SLEPc) and its inertia (MUMPS LDL^T).

Nothing here knows the organoid: the caller passes the energy form Pi(w), the Function w
holding the state (a converged equilibrium, e.g. from Newton or the continuation), the
Dirichlet conditions, a mass form and the number of constraint (multiplier) unknowns.  The
Hessian is the second variation ufl.derivative(ufl.derivative(Pi, w), w) assembled at w,
plus the Hessian of any extra energy terms (organoid.numerics.terms).

Eigenproblem.  For a mixed (displacement, multiplier) energy the Hessian is the
saddle-point matrix H = [[K, B^T], [B, 0]]; we solve

    H x = lambda M x,   M = [[M_uu, 0], [0, 0]]   (the caller's mass form)

so that the finite eigenvalues are those of K restricted to the discrete constrained
subspace ker B, and multiplier directions are infinite eigenvalues (never found by
shift-and-invert).  Dirichlet rows of H carry 1 on the diagonal; M is assembled with 0 there,
so they are infinite eigenvalues too (a 1 in M would plant spurious eigenvalues at 1).

Inertia.  By Sylvester's law and Haynsworth's inertia additivity, if B has full rank n_c,
inertia(H) = inertia(K on ker B) + (n_c, 0, n_c); Dirichlet identity rows add positives
only.  So the negative count of the LDL^T factor of H minus n_c is the number of unstable
directions of the constrained problem (`Inertia.unstable`).

Solvers: SLEPc Krylov-Schur with shift-and-invert, prefix organoid_eps_ (H - sigma M is
symmetric: MUMPS LDL^T, a cheaper factorisation and solve than LU); the inertia
factorisation MUMPS Cholesky (LDL^T), prefix organoid_inertia_.  User
options with these prefixes are pushed while the solvers are configured
(organoid.numerics.petsctools).  M is assembled on H's sparsity pattern, so that H - sigma
M keeps one pattern for every sigma and MUMPS' symbolic analysis is done once per solver.
An eigen-solve starts from the previous solve's eigenvectors (their sum: Krylov-Schur
takes one start vector) when the Hessian has changed since, e.g. at the next state of a
continuation; the converged eigenpairs are those nearest the target to eps_tol
whatever the start.

A caller that asks several questions of one state (inertia, then the spectrum) sets
`state_key` to a value naming that state: the Hessian is then assembled once for it
(None, the default: assembled at every call).

One more constraint.  The unstable directions orthogonal to a given direction (a dual
vector b: b^T x = 0, e.g. a symmetry's neutral mode to be left out) follow from the same
factor: by Haynsworth again, inertia([[H, b], [b^T, 0]]) = inertia(H) + inertia(-s) with
s = b^T H^{-1} b, and the bordered matrix counts the constrained Hessian on ker B and b^T x
= 0 with one more multiplier.  So the constraint takes away one unstable direction when
s < 0 and none when s > 0 (`unstable_orthogonal_to`); by Cauchy's interlacing it never
takes more.  With b = M p for a direction p, (p, M p) / s is the eigenvalue of p when p is
an eigenvector, and its sign is that of the eigenvalue p's direction carries away.  The
count is exact for the constraint; whether the constraint is the right one is the
caller's question (a mode p that is only nearly a null vector of H absorbs any eigenvalue
that crosses zero with an overlap with p, while it is small: organoid.fem.observables
ModeAlignment.neutral).
"""
from __future__ import annotations

import math
from contextlib import contextmanager
from dataclasses import dataclass

import ufl

from ..fem import compat
from .terms import as_terms
from .petsctools import (MUMPS_INERTIA, MUMPS_LU, PREFIXES, ldlt_factor, ldlt_log_determinant,
                         ldlt_solver, options_for, pushed_options, reason_name)

# the MUMPS controls of the shift-and-invert factor, as options of its prefix under the
# EPS's (SLEPc creates that factor inside the solve, out of reach of setup_mumps): those of
# the inertia factor, without which MUMPS gives no inertia of it (target_inertia)
EPS_MUMPS = {f"st_mat_mumps_icntl_{k}": v for k, v in MUMPS_INERTIA.items()}
# an eigen-solve that fails with a Krylov subspace smaller than nev + this is tried once
# more from a cold start with this many vectors beyond nev
RETRY_NCV_EXTRA = 30

PETSc = compat.PETSc


class StabilityError(RuntimeError):
    """Base class of the FE stability failures."""


class EigenSolveError(StabilityError):
    """SLEPc did not converge enough eigenpairs; carries the reason and the counts."""

    def __init__(self, reason: str, converged: int, requested: int, g: float):
        super().__init__(f"SLEPc eigen-solve at g = {g:.6g}: {reason}, "
                         f"{converged} of {requested} eigenpairs converged")
        self.reason, self.converged, self.requested, self.g = reason, converged, requested, g


class InertiaError(StabilityError):
    """The LDL^T factorisation failed or gave no inertia."""


# ----------------------------------------------------------------------------------------
# Results
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Eigenpair:
    """One finite eigenvalue with the classification of its eigenvector by the caller's
    `classify` (for the organoid: circumferential wavenumber and localisation)."""
    eigenvalue: float
    m: int = 0               # dominant cos(m Theta) coefficient of u_r on the free boundary
    surface_ratio: float = math.nan  # max |u_r| at the free boundary over the interface
    purity: float = math.nan  # |a_m| / sqrt(sum a_k^2): 1 for a pure Fourier mode
    localisation: str = ""   # the caller's label of where the eigenvector lives


@dataclass(frozen=True)
class Spectrum:
    """Smallest eigenvalues (ascending) of H x = lambda M x at the state labelled g."""
    g: float
    pairs: tuple
    newton_iterations: int = 0
    polished: bool = True  # False: Newton failed, Hessian at a non-equilibrium state

    @property
    def smallest(self) -> Eigenpair:
        return self.pairs[0]

    def for_mode(self, m: int):
        """The smallest eigenpair whose dominant wavenumber is m (None if not computed)."""
        return next((p for p in self.pairs if p.m == m), None)


@dataclass(frozen=True)
class Inertia:
    """Inertia of the factorised saddle-point Hessian at the state labelled g."""
    g: float
    negative: int
    zero: int
    positive: int
    n_pressure: int
    polished: bool = True
    # log |det| of the factor (NaN: not known): with the sign (-1)^negative a function
    # continuous through a crossing, whose root a secant can locate
    log_abs_det: float = math.nan

    @property
    def unstable(self) -> int:
        """Negative directions beyond the multiplier unknowns (unstable constrained modes)."""
        return self.negative - self.n_pressure

    @property
    def stable(self) -> bool:
        return self.unstable == 0 and self.zero == 0


@dataclass(frozen=True)
class Lowest:
    """The lowest eigenpairs (Stability.lowest): the spectrum, the number of negative
    eigenvalues in it, whether that number equals the inertia count, and the lower bound
    of the spectrum used as target (None: the default target sufficed)."""
    spectrum: Spectrum
    negative_found: int
    check: bool
    lower_bound: float | None = None

    @property
    def smallest(self) -> Eigenpair:
        return self.spectrum.pairs[0]


# ----------------------------------------------------------------------------------------
# The Hessian of an energy at the state in w
# ----------------------------------------------------------------------------------------
class Stability:
    """Hessian, mass matrix, eigen- and inertia solvers for an energy at the state in w.

    energy: UFL form Pi(w); w: the Function holding the state (read at every call, so the
    same object follows a continuation); bcs: Dirichlet conditions of w; mass: bilinear UFL
    form (trial, test of w's space) defining the eigenproblem's metric; n_constrained: the
    number of multiplier unknowns (negative directions every saddle point has);
    classify(x) -> dict with keys of Eigenpair (m, surface_ratio, purity) for an eigenvector
    x (a PETSc Vec of w's space), optional; ncv_extra: the Krylov subspace of an eigen-solve
    is max(2 nev + 1, nev + ncv_extra) vectors (wide: more than nev pairs converge, for a
    caller that looks through the classified spectrum; 0: SLEPc's 2 nev + 1, the cheapest
    for the nev nearest the target, each vector a triangular solve).
    """

    warm_start = True   # start an eigen-solve from the previous one's eigenvectors

    def __init__(self, energy: ufl.Form, w, bcs, mass: ufl.Form, n_constrained: int = 0,
                 classify=None, nev: int = 6, target: float = -1e-2, eps_tol: float = 1e-10,
                 petsc_options: dict | None = None, form_compiler_params: dict | None = None,
                 label=lambda: math.nan, terms=(), ncv_extra: int = 15):
        import dolfinx.fem.petsc as fem_petsc
        self.w, self.bcs = w, list(bcs)
        self.comm = w.function_space.mesh.comm
        self.terms = as_terms(terms, self.comm)
        V = w.function_space
        fcp = form_compiler_params or {}
        residual = ufl.derivative(energy, w, ufl.TestFunction(V))
        self._a = compat.form(ufl.derivative(residual, w, ufl.TrialFunction(V)),
                              form_compiler_params=fcp)
        self._hbuf = self.terms.create_matrix(self._a)
        # on H's pattern (the mass form's is a subset): H - sigma M in place, one pattern
        self.M = self.terms.create_matrix(self._a)
        self.M.zeroEntries()
        fem_petsc.assemble_matrix(self.M, compat.form(mass, form_compiler_params=fcp),
                                  bcs=self.bcs, diagonal=0.0)
        self.M.assemble()
        self.n_constrained = int(n_constrained)
        self.classify = classify
        self.nev, self.target, self.eps_tol = nev, target, eps_tol
        self.ncv_extra = int(ncv_extra)
        self.petsc_options = petsc_options
        self.label = label           # the load-parameter value reported with results
        self.polished = True         # set by drivers that know the state is no equilibrium
        self.newton_iterations = 0
        self._eps = None
        self._ksp = None
        self.state_key = None        # names the state in w (module docstring)
        self._h_key = None           # the state_key H was last assembled for
        self._start = None           # start vector of the next eigen-solve
        self._h_count = 0            # Hessian assemblies (the start vector's age)
        self._start_count = -1
        self._kept = None            # the pairs of a sliced `lowest` (eigenvectors)
        self._factored = None        # (_h_count, Inertia) of the factor of H in _ksp

    @contextmanager
    def at_state(self, key):
        """`state_key` set to `key` inside the block (module docstring), None after it."""
        self.state_key = key
        try:
            yield self
        finally:
            self.state_key = None

    def hessian(self) -> PETSc.Mat:
        """The Hessian assembled at the current w (Dirichlet rows/columns: identity); with
        `state_key` set and unchanged since the last assembly, the one assembled then."""
        import dolfinx.fem.petsc as fem_petsc
        H = self._hbuf
        if self.state_key is not None and self.state_key == self._h_key:
            return H
        H.zeroEntries()
        fem_petsc.assemble_matrix(H, self._a, bcs=self.bcs)
        H.assemble()
        self.terms.add_hessian(compat.vector(self.w), H, self.bcs)
        H.setOption(PETSc.Mat.Option.SYMMETRIC, True)
        self._h_key = self.state_key
        self._h_count += 1
        return H

    # ---- eigenvalues --------------------------------------------------------------------
    def _make_eps(self):
        from slepc4py import SLEPc
        prefix = PREFIXES["eps"]
        eps = SLEPc.EPS().create(self.comm)
        eps.setOptionsPrefix(prefix)
        eps.setProblemType(SLEPc.EPS.ProblemType.GHEP)
        eps.setType(SLEPc.EPS.Type.KRYLOVSCHUR)
        eps.setWhichEigenpairs(SLEPc.EPS.Which.TARGET_REAL)
        eps.setTarget(self.target)
        eps.setTolerances(self.eps_tol, 200)
        st = eps.getST()
        st.setType(SLEPc.ST.Type.SINVERT)
        # M is assembled on H's pattern
        st.setMatStructure(PETSc.Mat.Structure.SAME_NONZERO_PATTERN)
        ksp = st.getKSP()
        ksp.setType("preonly")
        ksp.getPC().setType("cholesky")
        ksp.getPC().setFactorSolverType("mumps")
        with pushed_options(prefix, options_for(prefix, {}, self.petsc_options)):
            eps.setFromOptions()
        self._eps = eps
        return eps

    def spectrum(self, nev: int | None = None, target: float | None = None,
                 warm: bool = True, partial: bool = False) -> Spectrum:
        """The nev eigenvalues of H x = lambda M x nearest the target (default: just below
        0, so that H - target M stays regular at a threshold), classified, ascending.
        warm: start from the previous solve's eigenvectors (module docstring).  partial:
        a solve that converges fewer than nev pairs (but some) returns those instead of
        raising EigenSolveError (for a caller that needs any negative direction)."""
        nev = self.nev if nev is None else nev
        target = self.target if target is None else target
        self._keep_vectors(None)
        H = self.hessian()
        ncv = max(2 * nev + 1, nev + self.ncv_extra)
        # warm start from the last solve's eigenvectors, unless they are H's own (a
        # second solve at one state: an invariant start space would break Krylov down)
        warm = (warm and self.warm_start and self._start is not None
                and self._start_count != self._h_count)
        try:
            eps = self._solve(H, nev, ncv, target, warm)
        except EigenSolveError as first:
            eps, error = None, first
            if ncv < nev + RETRY_NCV_EXTRA:
                # a clustered spectrum stalls a small Krylov subspace: once more, cold and
                # wide
                self._eps.destroy()
                self._eps = None
                try:
                    eps = self._solve(H, nev, nev + RETRY_NCV_EXTRA, target, False)
                except EigenSolveError as second:
                    error = second
            if eps is None:
                if not (partial and self._eps.getConverged() > 0):
                    raise error
                eps = self._eps
        nconv = eps.getConverged()
        xr = H.createVecRight()
        start = H.createVecRight() if self.warm_start else None
        if start is not None:
            start.set(0.0)
        pairs = []
        for i in range(min(nconv, max(nev, 1) + 4)):
            lam = eps.getEigenpair(i, xr)
            pairs.append(self._pair(lam.real, xr))
            if start is not None and i < max(nev, 1):
                start.axpy(1.0 / max(xr.norm(), 1e-300), xr)
        xr.destroy()
        if start is not None:
            if self._start is not None:
                self._start.destroy()
            self._start, self._start_count = start, self._h_count
        pairs.sort(key=lambda p: p.eigenvalue)
        return Spectrum(g=self.label(), pairs=tuple(pairs),
                        newton_iterations=self.newton_iterations, polished=self.polished)

    def _solve(self, H, nev: int, ncv: int, target: float, warm: bool):
        """One shift-and-invert solve for nev pairs near target with a Krylov subspace of
        ncv vectors (warm: from the last solve's eigenvectors); the EPS, or
        EigenSolveError."""
        eps = self._eps or self._make_eps()
        eps.setTarget(target)
        eps.setOperators(H, self.M)
        eps.setDimensions(nev, ncv)
        if warm:
            eps.setInitialSpace([self._start])
        prefix = PREFIXES["eps"]
        with pushed_options(prefix, options_for(prefix, EPS_MUMPS, self.petsc_options)):
            eps.solve()
        reason = eps.getConvergedReason()
        nconv = eps.getConverged()
        if reason < 0 or nconv < nev:
            raise EigenSolveError(reason_name("eps", reason), nconv, nev, self.label())
        return eps

    def _pair(self, lam: float, x) -> Eigenpair:
        info = self.classify(x) if self.classify is not None else {}
        return Eigenpair(eigenvalue=float(lam), **info)

    def eigenvectors(self):
        """(eigenvalue, Vec) of every converged pair of the last `spectrum` call, or of
        every solve of the last `lowest` that sliced the spectrum, ascending (copies: the
        caller destroys them)."""
        if self._kept is not None:
            return [(lam, x.copy()) for lam, x in self._kept]
        return self._eps_vectors()

    def _eps_vectors(self):
        eps = self._eps
        if eps is None:
            raise StabilityError("no eigen-solve yet: call spectrum() first")
        out = []
        for i in range(eps.getConverged()):
            x = self._hbuf.createVecRight()
            lam = eps.getEigenpair(i, x).real
            out.append((float(lam), x))
        out.sort(key=lambda t: t[0])
        return out

    def target_inertia(self) -> Inertia:
        """The inertia of the last `spectrum` call's shift-and-invert factor, H - sigma M
        (sigma its target), read off the factor at no cost: `unstable` counts the
        eigenvalues below sigma (Sylvester), where shift-and-invert does not look."""
        if self._eps is None:
            raise StabilityError("no eigen-solve yet: call spectrum() first")
        pc = self._eps.getST().getKSP().getPC()
        if pc.getType() != "cholesky" or pc.getFactorSolverType() != "mumps":
            # a factor without an inertia (e.g. LU chosen by the user's options): its own
            return self.inertia(shift=self._eps.getTarget())
        try:
            neg, zero, pos = pc.getFactorMatrix().getInertia()
        except PETSc.Error as e:
            raise InertiaError(f"no inertia from the shift-and-invert factor at g = "
                               f"{self.label():.6g}: {e}") from e
        return self._as_inertia(int(neg), int(zero), int(pos), "the shift-and-invert factor")

    # ---- inertia ------------------------------------------------------------------------
    def inertia(self, shift: float = 0.0) -> Inertia:
        """(neg, zero, pos) of the MUMPS LDL^T factor of the saddle-point Hessian, or of
        H - shift M: then `unstable` counts the eigenvalues below `shift` (Sylvester)."""
        H = self.hessian()
        if shift != 0.0:
            H.axpy(-float(shift), self.M, structure=PETSc.Mat.Structure.SAME_NONZERO_PATTERN)
            self._h_key = None  # H - shift M is no Hessian to reuse
        counts = self._factor_inertia(H)
        if counts[0] < self.n_constrained:
            # the factor does not hold this matrix's inertia (_as_inertia): an analysis, a
            # pivot order or a null-pivot threshold kept from another matrix; a fresh one
            self._ksp.destroy()
            self._ksp = None
            counts = self._factor_inertia(H)
        ine = self._as_inertia(*counts, "LDL^T", ldlt_log_determinant(self._ksp))
        self._factored = (self._h_count, ine) if shift == 0.0 else None
        return ine

    def unstable_orthogonal_to(self, b) -> tuple:
        """(unstable directions x with b^T x = 0, s = b^T H^{-1} b) at the current state
        (module docstring, "One more constraint"); b: a Vec of w's space, 0 on the
        Dirichlet rows and the multipliers, or None: no constraint.  The factor of H made
        by `inertia` is reused while H is unchanged.  No b, or a singular H (a zero pivot),
        gives (the unstable count, NaN): no s to read.  InertiaError if the factorisation
        or the solve fails."""
        self.hessian()
        if self._factored is None or self._factored[0] != self._h_count:
            self.inertia()
        ine = self._factored[1]
        if b is None or ine.zero > 0:
            return ine.unstable, math.nan
        y = b.duplicate()
        try:
            self._ksp.solve(b, y)
            reason = self._ksp.getConvergedReason()
            if reason < 0:
                raise InertiaError(f"LDL^T solve at g = {self.label():.6g}: "
                                   f"{reason_name('ksp', reason)}")
            s = float(b.dot(y))
        finally:
            y.destroy()
        return ine.unstable - (1 if s < 0 else 0), s

    def inertia_of_pivots(self, neg: int, zero: int, pos: int,
                          log_abs_det: float = math.nan) -> Inertia:
        """The Inertia of the pivot counts (and log |det|) of an LDL^T of this Hessian at
        the current state made elsewhere (the same matrix: e.g. a continuation's
        Jacobian); InertiaError if they cannot be its inertia (_as_inertia)."""
        return self._as_inertia(int(neg), int(zero), int(pos), "the given LDL^T",
                                float(log_abs_det))

    def _as_inertia(self, neg: int, zero: int, pos: int, what: str,
                    log_abs_det: float = math.nan) -> Inertia:
        """The Inertia of a factor's pivot counts.  Fewer negative pivots than multiplier
        unknowns contradicts Haynsworth (full-rank B): InertiaError, never a negative
        unstable count."""
        if neg < self.n_constrained:
            raise InertiaError(
                f"{what} at g = {self.label():.6g}: {neg} negative pivots (and {zero} null "
                f"ones), fewer than the {self.n_constrained} multiplier unknowns: no "
                "inertia of the constrained Hessian")
        return Inertia(g=self.label(), negative=neg, zero=zero, positive=pos,
                       n_pressure=self.n_constrained, polished=self.polished,
                       log_abs_det=log_abs_det)

    def _factor_inertia(self, H) -> tuple:
        """(neg, zero, pos) of the MUMPS LDL^T factor of H (prefix organoid_inertia_)."""
        if self._ksp is None:
            self._ksp = ldlt_solver(self.comm, PREFIXES["inertia"], self.petsc_options)
        try:
            return ldlt_factor(self._ksp, H)
        except PETSc.Error as e:
            raise InertiaError(f"LDL^T factorisation at g = {self.label():.6g} failed: {e}") from e

    # ---- the lowest eigenpairs, checked against the inertia ------------------------------
    def lowest(self, n: int, extra: int = 4, max_shifts: int = 40,
               partial: bool = False) -> "Lowest":
        """The lowest eigenpairs when the inertia counts n negative eigenvalues.

        Shift-and-invert finds the eigenvalues nearest its target: near 0 it can miss the
        most negative ones when positive ones are nearer.  The first solve's n + extra
        pairs are all the eigenvalues within its reach (the distance of the farthest from
        the target); if fewer than n negative ones are among them, the rest lie below
        `top`, the target minus that reach, and are sliced by Sylvester's law: with
        count(s) the unstable count of H - s M (the eigenvalues below s), the shifts
        s_0 = top, s_k+1 = 2 s_k - 1 go down until count(s_K) = 0 (the lower bound), and
        each octave [s_k+1, s_k) holding eigenvalues gets a solve of its own at target
        s_k+1 for the count(s_k) - count(s_k+2) pairs nearest it, which hold every one of
        the octave's (the nearer ones all lie in [s_k+2, s_k)).  No solve then has to
        resolve eigenvalues far from its target: a spectrum spanning orders of magnitude
        (e.g. a stiff penalty's few very negative modes beside the body's) clusters, seen
        from a target below all of it, to within round-off of each other.  `check` is True
        when the negative eigenvalues found are exactly n; `eigenvectors()` then gives the
        pairs of every solve.  partial: as spectrum's (the pairs that converged)."""
        n = int(n)
        spec = self.spectrum(nev=max(self.nev, n + extra), partial=partial)
        found = sum(p.eigenvalue < 0 for p in spec.pairs)
        if found >= n or not spec.pairs:
            return Lowest(spec, found, found == n, self.target if n == 0 else None)
        reach = max(abs(p.eigenvalue - self.target) for p in spec.pairs)
        top = min(self.target - reach, -1e-8)
        shifts, counts = [top], [self.inertia(shift=top).unstable]
        while counts[-1] > 0:
            if len(shifts) > max_shifts:
                return Lowest(spec, found, False, None)
            shifts.append(2.0 * shifts[-1] - 1.0)
            counts.append(self.inertia(shift=shifts[-1]).unstable)
        kept = self._solved_pairs()
        counts.append(0)
        try:
            for k in range(len(shifts) - 1):
                if counts[k] == counts[k + 1]:
                    continue
                lo, hi = shifts[k + 1], shifts[k]
                self.spectrum(nev=counts[k] - counts[k + 2], target=lo, warm=False,
                              partial=partial)
                for p, x in self._solved_pairs():
                    if lo <= p.eigenvalue < hi:
                        kept.append((p, x))
                    else:
                        x.destroy()
        except EigenSolveError:
            for _, x in kept:
                x.destroy()
            raise
        self._keep_vectors([(p.eigenvalue, x) for p, x in kept])
        pairs = tuple(sorted((p for p, _ in kept), key=lambda p: p.eigenvalue))
        found = sum(p.eigenvalue < 0 for p in pairs)
        spec = Spectrum(g=spec.g, pairs=pairs, newton_iterations=spec.newton_iterations,
                        polished=spec.polished)
        return Lowest(spec, found, found == n, shifts[-1])

    def _solved_pairs(self):
        """[(Eigenpair, Vec)] of the last eigen-solve's converged pairs (classified)."""
        return [(self._pair(lam, x), x) for lam, x in self._eps_vectors()]

    def _keep_vectors(self, pairs):
        """Hold pairs [(eigenvalue, Vec)] as the ones `eigenvectors()` gives (None: the
        last eigen-solve's)."""
        for _, x in self._kept or ():
            x.destroy()
        self._kept = None if pairs is None else sorted(pairs, key=lambda t: t[0])

    def destroy(self):
        self._keep_vectors(None)
        for obj in (self._eps, self._ksp, self._hbuf, self.M, self._start):
            if obj is not None:
                obj.destroy()


__all__ = ["Stability", "Spectrum", "Eigenpair", "Inertia", "Lowest", "StabilityError",
           "EigenSolveError", "InertiaError", "MUMPS_LU"]
