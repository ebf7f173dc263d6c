"""Materials and growth laws: the small objects the energy is built from (physics layer).

A material is an incompressible, isotropic, plane-strain tissue whose strain-energy density
per unit *grown* (intermediate) area is a function W(I1) of I1 = tr(F_e^T F_e), F_e = F G^-1,
scaled so that the shear modulus is 1 (W(2) = 0, W'(2) = 1/2).  Its energy per unit
reference area is (eq. strain_energy)

    psi(F, G) = det(G) W(tr(F_e^T F_e)),

which `Material.strain_energy` builds in UFL; the FE energy (organoid.fem.energy) calls
nothing else, so a new tissue is a new `W`.  `W` is written once with the functions `log`,
`exp`, `sqrt` of this module, which act on UFL expressions and on numpy arrays alike, so the
same definition serves the FE model and the radial base state / Stroh solver.  (In plane
strain I2 = I1, so Mooney-Rivlin is neo-Hookean.)

A growth law gives the growth tensor G of the cortex (the lumen does not grow, G = I) from
the growth ratio g; the shipped ones are diagonal in the polar basis (E_R, E_Theta) of the
reference point X:

    isotropic   G = g I                    (the paper, eq. tensG)
    tangential  G = E_R x E_R + g E_T x E_T   (hoop growth only)
    radial      G = g E_R x E_R + E_T x E_T   (radial growth only)
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


def _is_ufl(x) -> bool:
    try:
        from ufl.core.expr import Expr
    except ImportError:  # numpy-only use (no UFL installed)
        return False
    return isinstance(x, Expr)


def log(x):
    """Natural logarithm of a UFL expression or a number/array."""
    if _is_ufl(x):
        import ufl
        return ufl.ln(x)
    return np.log(x)


def exp(x):
    if _is_ufl(x):
        import ufl
        return ufl.exp(x)
    return np.exp(x)


def sqrt(x):
    if _is_ufl(x):
        import ufl
        return ufl.sqrt(x)
    return np.sqrt(x)


class Material:
    """Base class: subclasses define `name` and `W(I1)` (shear modulus 1)."""

    name = "material"

    def W(self, I1):
        raise NotImplementedError(f"{type(self).__name__} must define W(I1)")

    def strain_energy(self, F, G):
        """psi(F, G) = det(G) W(tr(F_e^T F_e)), F_e = F G^-1 (UFL)."""
        import ufl
        Fe = F * ufl.inv(G)
        return ufl.det(G) * self.W(ufl.tr(Fe.T * Fe))

    def as_dict(self) -> dict:
        return {"name": self.name, **(asdict(self) if hasattr(self, "__dataclass_fields__")
                                      else {})}

    @property
    def neo_hookean(self) -> bool:
        """True only for the paper's material (closed-form base state exists)."""
        return False


@dataclass(frozen=True)
class NeoHookean(Material):
    """The paper's tissue: W = (I1 - 2)/2."""
    name = "neo-hookean"

    def W(self, I1):
        return 0.5 * (I1 - 2)

    def strain_energy(self, F, G):
        # the expression of version 0.1.0, kept literally so that the FE numbers do not move
        import ufl
        Fe = F * ufl.inv(G)
        return ufl.det(G) * 0.5 * (ufl.tr(Fe.T * Fe) - 2)

    @property
    def neo_hookean(self) -> bool:
        return True


class GrowthLaw:
    """Base class: `stretches(g)` = (g_R, g_Theta) and `tensor(g, X)` (UFL, Cartesian)."""

    name = "growth"

    def stretches(self, g):
        raise NotImplementedError

    def tensor(self, g, X):
        """G in Cartesian components at the reference point X (a UFL 2-vector)."""
        import ufl
        gr, gt = self.stretches(g)
        R = ufl.sqrt(ufl.inner(X, X))
        eR = X / R
        eT = ufl.as_vector([-eR[1], eR[0]])
        return gr * ufl.outer(eR, eR) + gt * ufl.outer(eT, eT)

    def as_dict(self) -> dict:
        return {"name": self.name}


@dataclass(frozen=True)
class IsotropicGrowth(GrowthLaw):
    """G = g I (eq. tensG)."""
    name = "isotropic"

    def stretches(self, g):
        return g, g

    def tensor(self, g, X):
        import ufl
        return g * ufl.Identity(2)


@dataclass(frozen=True)
class TangentialGrowth(GrowthLaw):
    """Hoop growth only: G = diag(1, g) in (E_R, E_Theta)."""
    name = "tangential"

    def stretches(self, g):
        return 1.0 + 0.0 * g, g


@dataclass(frozen=True)
class RadialGrowth(GrowthLaw):
    """Radial growth only: G = diag(g, 1) in (E_R, E_Theta)."""
    name = "radial"

    def stretches(self, g):
        return g, 1.0 + 0.0 * g


GROWTH_LAWS = {"isotropic": IsotropicGrowth, "tangential": TangentialGrowth,
               "radial": RadialGrowth}
