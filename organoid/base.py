"""The radially symmetric base state (Section 3.3), dimensionless (mu = R_o = 1).

Lumen (R < alpha_R): undeformed, r = R, uniform multiplier p_L.
Cortex: incompressibility det F_e = 1 with F = diag(r', r/R) and G = g I gives r r' = g^2 R,
hence (eq. r)

    r(R)^2 = g^2 R^2 - c,        c = (g^2 - 1) alpha_R^2.

Cauchy stress T = B_e - p I (eq. stress_tensors), so in the cortex (eq. Tcortex)

    T_rr = (r^2 + c)/r^2 - p,     T_tt = r^2/(r^2 + c) - p.

Integrating dT_rr/dr + (T_rr - T_tt)/r = 0 from the free surface, where
T_rr(r_o) = -alpha_gamma/r_o - alpha_k (1 - 1/r_o) (Young-Laplace plus the Matrigel springs of
Appendix B), gives the multiplier (eq. pCortex, re-derived; it agrees with the printed f_p)

    p_C(r) = 1 + c/(2 r^2) + c/(2 r_o^2) + log(r/r_o) + 1/2 log((r_o^2 + c)/(r^2 + c))
             + alpha_gamma/r_o + alpha_k (1 - 1/r_o).

Continuity of T_rr at r_i = alpha_R (eq. cont_stress) with T = (1 - p_L) I in the lumen gives
p_L = p_C(r_i) + 1 - g^2 (eq. r<ri).  Note p is the Lagrange multiplier, so the lumen Cauchy
stress is (1 - p_L) I, not the "-p_L I" printed below eq. pCortex.

Energy (per radian; a full disk is 2 pi times it): the bulk integral has the closed form
c/2 log(r_o), the surface term is alpha_gamma r_o (deformed length), the springs
alpha_k/2 (r_o - 1)^2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .params import Params, check_growth


@dataclass(frozen=True)
class BaseState:
    params: Params
    g: float

    def __post_init__(self):
        object.__setattr__(self, "g", check_growth(self.g))

    # ---- geometry -------------------------------------------------------------------
    @property
    def c(self) -> float:
        return (self.g**2 - 1.0) * self.params.alpha_R**2

    @property
    def r_i(self) -> float:
        return self.params.alpha_R

    @property
    def r_o(self) -> float:
        return math.sqrt(self.g**2 - self.c)

    def r(self, R):
        """Current radius of the material circle of reference radius R (eq. r)."""
        R = np.asarray(R, dtype=float)
        cortex = R > self.params.alpha_R
        return np.where(cortex, np.sqrt(np.maximum(self.g**2 * R**2 - self.c, 0.0)), R)

    def R_of_r(self, r):
        """Inverse map (eq. Rr')."""
        r = np.asarray(r, dtype=float)
        return np.where(r > self.r_i, np.sqrt(r**2 + self.c) / self.g, r)

    def stretches(self, R):
        """Elastic stretches (radial, hoop) of F_e = F G^-1; their product is 1."""
        R = np.asarray(R, dtype=float)
        r = self.r(R)
        cortex = R > self.params.alpha_R
        lam_r = np.where(cortex, self.g * R / np.where(r > 0, r, 1.0), 1.0)
        lam_t = np.where(cortex, r / (self.g * np.where(R > 0, R, 1.0)), 1.0)
        return lam_r, lam_t

    def beta(self, r):
        """beta_C = r^2 / (r^2 + c) = hoop component of B_e (Section 4.2)."""
        r = np.asarray(r, dtype=float)
        return r**2 / (r**2 + self.c)

    # ---- multiplier and stresses ----------------------------------------------------
    def p_C(self, r):
        """Multiplier in the cortex as a function of the current radius (eq. pCortex)."""
        r = np.asarray(r, dtype=float)
        c, ro = self.c, self.r_o
        ag, ak = self.params.alpha_gamma, self.params.alpha_k
        return (1.0 + c / (2 * r**2) + c / (2 * ro**2) + np.log(r / ro)
                + 0.5 * np.log((ro**2 + c) / (r**2 + c)) + ag / ro + ak * (1.0 - 1.0 / ro))

    @property
    def p_L(self) -> float:
        """Multiplier in the lumen (eq. r<ri)."""
        return float(self.p_C(self.r_i)) + 1.0 - self.g**2

    def pressure(self, r):
        """Multiplier p at current radius r (lumen and cortex)."""
        r = np.asarray(r, dtype=float)
        inside = r <= self.r_i
        rr = np.where(inside, self.r_i, r)
        return np.where(inside, self.p_L, self.p_C(rr))

    def pressure_reference(self, R):
        """Multiplier p at reference radius R (what the FE pressure field approximates)."""
        return self.pressure(self.r(R))

    def cauchy(self, r):
        """(T_rr, T_tt) at current radius r (eq. Tcortex; T = (1 - p_L) I in the lumen)."""
        r = np.asarray(r, dtype=float)
        inside = r <= self.r_i
        rr = np.where(inside, self.r_i, r)
        p = self.pressure(r)
        T_rr = np.where(inside, 1.0, (rr**2 + self.c) / rr**2) - p
        T_tt = np.where(inside, 1.0, rr**2 / (rr**2 + self.c)) - p
        return T_rr, T_tt

    # ---- fields in Cartesian reference coordinates ------------------------------------
    def displacement(self, X):
        """u(X) = (r(R)/R - 1) X for reference points X of shape (..., 2)."""
        X = np.asarray(X, dtype=float)
        R = np.linalg.norm(X, axis=-1)
        scale = np.where(R > 0, self.r(R) / np.where(R > 0, R, 1.0), 1.0) - 1.0
        return scale[..., None] * X

    # ---- energy ----------------------------------------------------------------------
    def energy_bulk(self, theta_span: float = 2 * math.pi) -> float:
        """int psi dV over the sector of angle theta_span; closed form c/2 log(r_o) per radian."""
        return theta_span * 0.5 * self.c * math.log(self.r_o)

    def energy_surface(self, theta_span: float = 2 * math.pi) -> float:
        """alpha_gamma times the deformed length of the free boundary."""
        return theta_span * self.params.alpha_gamma * self.r_o

    def energy_springs(self, theta_span: float = 2 * math.pi) -> float:
        """alpha_k/2 int |u|^2 dS on R = 1 (Appendix B)."""
        return theta_span * 0.5 * self.params.alpha_k * (self.r_o - 1.0) ** 2

    def energy(self, theta_span: float = 2 * math.pi) -> float:
        """Total energy E_th of the base state (the FE half domain uses theta_span = pi)."""
        return (self.energy_bulk(theta_span) + self.energy_surface(theta_span)
                + self.energy_springs(theta_span))
