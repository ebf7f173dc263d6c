"""Dimensionless parameters of the organoid model and their physical origin.

Lengths are scaled by the outer radius R_o and stresses by the shear modulus mu
(Section 4.2, eq. par_adim):

    alpha_R     = R_i / R_o            lumen radius, in (0, 1)
    alpha_gamma = gamma / (mu R_o)     capillary length l_c = gamma/mu over R_o, in [0, 1e3]
    alpha_k     = k_s R_o / mu         Matrigel springs (Appendix B), in [0, 1e3]
"""
from __future__ import annotations

import math
from dataclasses import dataclass


class ParameterError(ValueError):
    """An input parameter is outside its physical range."""


def _finite(name: str, value) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ParameterError(f"{name} must be finite, got {value!r}")
    return x


# Upper bounds of the physical range (far beyond the paper's alpha_gamma <= ~2 and the
# stiff-Matrigel alpha_k of Appendix B); beyond them the Stroh matrices overflow.
ALPHA_GAMMA_MAX = 1e3
ALPHA_K_MAX = 1e3


@dataclass(frozen=True)
class Params:
    """Validated dimensionless parameters (alpha_R, alpha_gamma, alpha_k)."""

    alpha_R: float
    alpha_gamma: float = 0.0
    alpha_k: float = 0.0

    def __post_init__(self):
        aR = _finite("alpha_R", self.alpha_R)
        ag = _finite("alpha_gamma", self.alpha_gamma)
        ak = _finite("alpha_k", self.alpha_k)
        if not 0.0 < aR < 1.0:
            raise ParameterError(f"alpha_R must lie in (0, 1), got {aR:g}")
        if not 0.0 <= ag <= ALPHA_GAMMA_MAX:
            raise ParameterError(f"alpha_gamma must lie in [0, {ALPHA_GAMMA_MAX:g}] (a "
                                 f"capillary length above {ALPHA_GAMMA_MAX:g} R_o is not "
                                 f"physical), got {ag:g}")
        if not 0.0 <= ak <= ALPHA_K_MAX:
            raise ParameterError(f"alpha_k must lie in [0, {ALPHA_K_MAX:g}] (springs stiffer "
                                 f"than {ALPHA_K_MAX:g} mu/R_o are not physical), got {ak:g}")
        object.__setattr__(self, "alpha_R", aR)
        object.__setattr__(self, "alpha_gamma", ag)
        object.__setattr__(self, "alpha_k", ak)

    def as_dict(self) -> dict:
        return {"alpha_R": self.alpha_R, "alpha_gamma": self.alpha_gamma, "alpha_k": self.alpha_k}


def check_growth(g) -> float:
    """Validate the cortex growth ratio g (>= 1: the cortex grows faster than the lumen)."""
    x = _finite("g", g)
    if x < 1.0:
        raise ParameterError(f"growth g must be >= 1, got {x:g}")
    return x


def check_mode(m) -> int:
    """Validate a circumferential wavenumber (integer >= 2; m = 0, 1 are rigid/radial)."""
    try:
        mi = int(m)
    except (TypeError, ValueError):
        raise ParameterError(f"wavenumber must be an integer, got {m!r}") from None
    if mi != m or mi < 2:
        raise ParameterError(f"wavenumber must be an integer >= 2, got {m!r}")
    return mi


@dataclass(frozen=True)
class PhysicalParams:
    """Physical inputs in SI units: shear modulus mu [Pa], surface tension gamma [N/m],
    radii R_o, R_i [m], spring constant per unit length k_s [N/m^3] (Appendix B)."""

    mu: float
    gamma: float
    R_o: float
    R_i: float
    k_s: float = 0.0

    def __post_init__(self):
        for name in ("mu", "gamma", "R_o", "R_i", "k_s"):
            object.__setattr__(self, name, _finite(name, getattr(self, name)))
        if self.mu <= 0:
            raise ParameterError(f"mu must be > 0 Pa, got {self.mu:g}")
        if self.R_o <= 0:
            raise ParameterError(f"R_o must be > 0 m, got {self.R_o:g}")
        if not 0 < self.R_i < self.R_o:
            raise ParameterError(f"R_i must lie in (0, R_o), got R_i={self.R_i:g}, R_o={self.R_o:g}")
        if self.gamma < 0:
            raise ParameterError(f"gamma must be >= 0 N/m, got {self.gamma:g}")
        if self.k_s < 0:
            raise ParameterError(f"k_s must be >= 0, got {self.k_s:g}")

    @property
    def capillary_length(self) -> float:
        """l_c = gamma / mu (Section 2)."""
        return self.gamma / self.mu

    def dimensionless(self) -> Params:
        """alpha_R = R_i/R_o, alpha_gamma = gamma/(mu R_o) (eq. par_adim),
        alpha_k = k_s R_o / mu (Appendix B)."""
        return Params(
            alpha_R=self.R_i / self.R_o,
            alpha_gamma=self.gamma / (self.mu * self.R_o),
            alpha_k=self.k_s * self.R_o / self.mu,
        )


def from_physical(mu, gamma, R_o, R_i, k_s=0.0) -> Params:
    """Dimensionless parameters from SI inputs (see PhysicalParams.dimensionless)."""
    return PhysicalParams(mu=mu, gamma=gamma, R_o=R_o, R_i=R_i, k_s=k_s).dimensionless()


def young_laplace_gamma(pressure, radius) -> float:
    """Surface tension from the Young-Laplace law of a 3D spheroid, gamma = p R / 2
    (Section 2.1, eq. surf_tens_spheroid_2)."""
    p = _finite("pressure", pressure)
    R = _finite("radius", radius)
    if R <= 0:
        raise ParameterError(f"radius must be > 0, got {R:g}")
    return p * R / 2.0


# Presets of Section 4.4.  Shear moduli from Karzbrun et al. (2018): 900 Pa for wild-type
# organoids and 333 Pa for LIS1+/- (lissencephalic) ones; gamma = 0.1 N/m (Section 2.1),
# R_o = 400 um.  The paper does not fix R_i for these presets; we take alpha_R = 0.9
# (R_i = 360 um), the value of its post-buckling study (Section 5.2) and of Fig. fixalphaR(a).
PRESET_ALPHA_R = 0.9
PRESETS: dict[str, PhysicalParams] = {
    "wild_type": PhysicalParams(mu=900.0, gamma=0.1, R_o=400e-6, R_i=PRESET_ALPHA_R * 400e-6),
    "lis1": PhysicalParams(mu=333.0, gamma=0.1, R_o=400e-6, R_i=PRESET_ALPHA_R * 400e-6),
}


def wild_type(alpha_R: float = PRESET_ALPHA_R) -> Params:
    """Wild-type organoid: mu = 900 Pa, gamma = 0.1 N/m, R_o = 400 um (alpha_gamma ~ 0.28)."""
    return from_physical(900.0, 0.1, 400e-6, alpha_R * 400e-6)


def lis1(alpha_R: float = PRESET_ALPHA_R) -> Params:
    """LIS1+/- organoid: mu = 333 Pa, gamma = 0.1 N/m, R_o = 400 um (alpha_gamma ~ 0.75)."""
    return from_physical(333.0, 0.1, 400e-6, alpha_R * 400e-6)
