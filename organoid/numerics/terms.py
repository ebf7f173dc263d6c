"""Energy terms that are not UFL forms: a few dofs, a function of their values computed by
someone else's code (e.g. a contact barrier from the IPC Toolkit), added to the energy, the
residual and the Hessian of every solver, and limiting every Newton step.

A term (`EnergyTerm`) sees only a numpy vector z = x[dofs] of the values of its dofs (global
indices of the PETSc layout, the same on every rank; gathered to every rank here) and
returns numbers: the energy E(z), its gradient dE/dz (len(dofs)), its Hessian (a scipy
sparse matrix, len(dofs) square), the largest fraction t in (0, 1] of a step z -> z + t dz
that is safe (continuous collision detection: no step passes through a state where the
term is infinite), and whether it is active (nonzero) at z.  A term must give the same
numbers on every rank from the same z; `Terms` then adds them once (rank 0, global indices,
ADD_VALUES, then assembly), skipping the Dirichlet rows and columns, so that serial and
parallel runs see the same matrix.

Higher derivatives (Koiter's cubic and quartic coefficients) are not provided: a caller
that needs them checks with `Terms.require_inactive` that every term vanishes identically
near the state (a barrier with all distances beyond its range).

`Terms.create_matrix(form)` preallocates the coupled block: a term couples its dofs with
one another whether or not they are mesh neighbours (a contact pair), so the rows of its
dofs get the columns of all its dofs (at most a few hundred free-boundary dofs).
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from ..fem import compat

PETSc = compat.PETSc

# a step is cut to this fraction of the safe one (the CCD's own answer is conservative;
# this keeps the next state strictly away from where the term is infinite)
SAFE_FRACTION = 0.9


@runtime_checkable
class EnergyTerm(Protocol):
    """An extra energy E(x[dofs]) (module docstring)."""
    dofs: np.ndarray

    def energy(self, z: np.ndarray) -> float: ...

    def gradient(self, z: np.ndarray) -> np.ndarray: ...

    def hessian(self, z: np.ndarray): ...

    def max_step(self, z: np.ndarray, dz: np.ndarray) -> float: ...

    def active(self, z: np.ndarray) -> bool: ...


class TermError(RuntimeError):
    """A term cannot be used where it is (e.g. active where its higher derivatives are
    needed, or evaluated at a state where it is infinite)."""


def owned_dirichlet_dofs(bcs) -> np.ndarray:
    """Global indices (PETSc layout) of the dofs held by the Dirichlet conditions, owned by
    this rank."""
    out = []
    for bc in bcs:
        r0 = bc.function_space.dofmap.index_map.local_range[0] \
            * bc.function_space.dofmap.index_map_bs
        dofs, n_owned = bc.dof_indices()
        out.append(r0 + np.asarray(dofs[:n_owned], dtype=np.int64))
    return np.concatenate(out) if out else np.zeros(0, dtype=np.int64)


class Terms:
    """The extra terms of one problem, with their PETSc plumbing (gather, scatter,
    preallocation).  Empty: every method is a no-op (0 energy, step 1)."""

    def __init__(self, terms=(), comm=None):
        self.items = tuple(terms)
        for t in self.items:
            if not isinstance(t, EnergyTerm):
                raise TypeError(f"{t!r} is not an EnergyTerm")
        self.comm = comm if comm is not None else compat.MPI.COMM_WORLD
        self._free = {}

    def __bool__(self) -> bool:
        return bool(self.items)

    def __len__(self) -> int:
        return len(self.items)

    @property
    def dofs(self) -> np.ndarray:
        """Every dof a term depends on (sorted, unique)."""
        if not self.items:
            return np.zeros(0, dtype=np.int64)
        return np.unique(np.concatenate([np.asarray(t.dofs, dtype=np.int64)
                                         for t in self.items]))

    # ---- gather / scatter -------------------------------------------------------------
    def values(self, x: PETSc.Vec, dofs) -> np.ndarray:
        """x[dofs] on every rank (dofs: global indices)."""
        dofs = np.asarray(dofs, dtype=np.int64)
        r0, r1 = x.getOwnershipRange()
        arr = x.getArray(readonly=True)
        mine = np.nonzero((dofs >= r0) & (dofs < r1))[0]
        parts = self.comm.allgather((mine, np.asarray(arr[dofs[mine] - r0], dtype=float)))
        z = np.zeros(len(dofs))
        seen = np.zeros(len(dofs), dtype=bool)
        for pos, val in parts:
            z[pos], seen[pos] = val, True
        if not np.all(seen):
            raise TermError("a term's dof is owned by no rank")
        return z

    def _free_mask(self, term, bcs) -> np.ndarray:
        key = (id(term), tuple(id(b) for b in bcs))
        if key not in self._free:
            fixed = np.concatenate(self.comm.allgather(owned_dirichlet_dofs(bcs)))
            self._free[key] = ~np.isin(np.asarray(term.dofs, dtype=np.int64), fixed)
        return self._free[key]

    # ---- what the solvers call ----------------------------------------------------------
    def energy(self, x: PETSc.Vec) -> float:
        return float(sum(t.energy(self.values(x, t.dofs)) for t in self.items))

    def add_gradient(self, x: PETSc.Vec, b: PETSc.Vec):
        """b += dE/dx (b: an assembled vector in x's layout; the caller applies its
        Dirichlet rows afterwards, as after its own assembly)."""
        if not self.items:
            return
        for t in self.items:
            grad = np.asarray(t.gradient(self.values(x, t.dofs)), dtype=float)
            if self.comm.rank == 0:
                b.setValues(np.asarray(t.dofs, dtype=PETSc.IntType), grad,
                            addv=PETSc.InsertMode.ADD_VALUES)
        b.assemblyBegin()
        b.assemblyEnd()
        try:  # a ghosted (dolfinx) layout: refresh the ghosts
            b.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        except PETSc.Error:
            pass

    def add_hessian(self, x: PETSc.Vec, A: PETSc.Mat, bcs=()):
        """A += d2E/dx2 outside the Dirichlet rows and columns of bcs (A assembled, with
        the coupled block preallocated by create_matrix); A is assembled again."""
        if not self.items:
            return
        for t in self.items:
            H = t.hessian(self.values(x, t.dofs)).tocoo()
            free = self._free_mask(t, bcs)  # collective: on every rank
            if self.comm.rank != 0 or H.nnz == 0:
                continue
            keep = free[H.row] & free[H.col] & (H.data != 0)
            rows, cols, vals = H.row[keep], H.col[keep], H.data[keep]
            if not len(vals):
                continue
            # the dense block of the rows and columns touched (a few contact pairs)
            idx = np.unique(np.concatenate([rows, cols]))
            block = np.zeros((len(idx), len(idx)))
            np.add.at(block, (np.searchsorted(idx, rows), np.searchsorted(idx, cols)), vals)
            g = np.asarray(t.dofs, dtype=PETSc.IntType)[idx]
            A.setValues(g, g, block.ravel(), addv=PETSc.InsertMode.ADD_VALUES)
        A.assemble()

    def max_step(self, x: PETSc.Vec, dx: PETSc.Vec) -> float:
        """The largest t in (0, 1] with x + s dx safe for every s <= t (1: no term limits
        the step), the same on every rank."""
        t_min = 1.0
        for t in self.items:
            s = float(t.max_step(self.values(x, t.dofs), self.values(dx, t.dofs)))
            t_min = min(t_min, s)
        return t_min

    def active(self, x: PETSc.Vec) -> bool:
        return any(bool(t.active(self.values(x, t.dofs))) for t in self.items)

    def require_inactive(self, x: PETSc.Vec, what: str):
        """Raise TermError if a term is active at x (its higher derivatives are needed)."""
        if self.active(x):
            raise TermError(f"{what} needs derivatives of every energy term beyond the "
                            "Hessian: an extra term (contact) is active at this state")

    def limit(self, x: PETSc.Vec, y: PETSc.Vec, sign: float = -1.0) -> float:
        """Scale the step y in place (the next state is x + sign y) to SAFE_FRACTION of the
        safe fraction if a term limits it; returns the factor applied (1: unchanged)."""
        if not self.items:
            return 1.0
        dx = y.copy()
        dx.scale(sign)
        t = self.max_step(x, dx)
        dx.destroy()
        if t >= 1.0:
            return 1.0
        factor = SAFE_FRACTION * t
        y.scale(factor)
        return factor

    def line_search_precheck(self):
        """A SNES line-search pre-check (SNES.setLineSearchPreCheck) that cuts the Newton
        update y (x_new = x - y) to the safe fraction."""
        def precheck(x, y):
            self.limit(x, y, -1.0)
        return precheck

    def create_matrix(self, form) -> PETSc.Mat:
        """The matrix of a bilinear form, with the rows and columns of the terms' dofs
        coupled (compat.create_matrix_coupled)."""
        return compat.create_matrix_coupled(form, self.dofs if self.items else None)


NO_TERMS = Terms(())


def as_terms(terms, comm=None) -> Terms:
    if isinstance(terms, Terms):
        return terms
    return Terms(tuple(terms or ()), comm)


__all__ = ["EnergyTerm", "Terms", "TermError", "NO_TERMS", "as_terms",
           "owned_dirichlet_dofs", "SAFE_FRACTION"]
