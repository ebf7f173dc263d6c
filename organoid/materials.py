"""Materials and growth laws: the small objects the energy is built from (physics layer).

A material is a strain-energy function W(I1) per unit grown area (shear modulus 1), written
once with this module's `log`, `exp`, `sqrt` so that it serves the UFL energy and the numpy
base state / Stroh solver alike; a growth law gives the growth tensor G of the cortex.  The
definitions, the numerical W1/W11 and the ellipticity test are described in
docs/theory/model.md ("Materials and growth laws") and docs/extensions.md.
"""

from __future__ import annotations

import abc

import math
from dataclasses import asdict, dataclass

import numpy as np

from .params import ParameterError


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


class Material(abc.ABC):
    """Base class: subclasses define `name` and `W(I1)` (shear modulus 1)."""

    name = "material"

    @abc.abstractmethod
    def W(self, I1):
        """Strain-energy density of the elastic distortion as a function of I1."""

    def strain_energy(self, F, G):
        """psi(F, G) = det(G) W(I1), F_e = F G^-1 (UFL).  A 2x2 F is plane strain,
        I1 = tr(F_e^T F_e); a 3x3 F (the axisymmetric ball) is the 3D tissue W3(I1) =
        W(I1 - 1), whose plane-strain restriction is W (W is normalised at the 2D identity;
        docs/theory/sphere.md)."""
        import ufl
        Fe = F * ufl.inv(G)
        I1 = ufl.tr(Fe.T * Fe)
        if ufl.shape(F)[0] == 3:
            I1 = I1 - 1
        return ufl.det(G) * self.W(I1)

    def as_dict(self) -> dict:
        return {"name": self.name, **(asdict(self) if hasattr(self, "__dataclass_fields__")
                                      else {})}

    @property
    def neo_hookean(self) -> bool:
        """True only for the paper's material (closed-form base state exists)."""
        return False

    # ---- derivatives on numpy arrays (the base state and the Stroh solver) ---------------
    #: W is defined (finite) only for I1 < I1_max (the Gent lock-up); inf by default
    I1_max = math.inf

    def W1(self, I1):
        """dW/dI1 on numpy arrays; subclasses may override with an exact formula."""
        return self.W1_numeric(I1)

    def W11(self, I1):
        """d^2W/dI1^2 on numpy arrays; subclasses may override with an exact formula."""
        return self.W11_numeric(I1)

    def W1_numeric(self, I1):
        """Complex-step derivative Im W(I1 + i h)/h: no cancellation, exact to round-off for
        a W analytic near the real axis (written with +, *, /, **, log, exp, sqrt, ...)."""
        x = np.asarray(I1, dtype=float)
        return np.imag(np.asarray(self.W(x + 1j * _H_CS))) / _H_CS

    def W11_numeric(self, I1):
        """Central difference of complex-step W1, Richardson-extrapolated (error O(d^4)),
        d = 2e-4: relative error ~1e-12 for a W of moderate curvature."""
        x = np.asarray(I1, dtype=float)
        d = _D_FD

        def cd(h):
            return (self.W1_numeric(x + h) - self.W1_numeric(x - h)) / (2.0 * h)
        return (4.0 * cd(d) - cd(2.0 * d)) / 3.0

    # ---- validation ------------------------------------------------------------------------
    def check_normalisation(self):
        """W(2) = 0 and W1(2) = 1/2 (shear modulus 1); ParameterError otherwise."""
        try:
            w0 = float(np.real(self.W(np.array(2.0))))
            w1 = float(self.W1(np.array(2.0)))
        except Exception as exc:  # noqa: BLE001 -- a user W that numpy cannot evaluate
            raise ParameterError(f"material {self.name!r}: W(I1) cannot be evaluated on "
                                 f"numpy arrays ({exc})") from None
        if not (abs(w0) <= 1e-10 and abs(w1 - 0.5) <= 1e-8):
            raise ParameterError(f"material {self.name!r} must be normalised to W(2) = 0 and "
                                 f"W'(2) = 1/2 (shear modulus 1), got W(2) = {w0:g}, "
                                 f"W'(2) = {w1:g}")

    def _stable(self, I1, cap=math.inf):
        """Elementwise: W defined, W1 > 0 and W1 + 2 (I1 - 2) W11 > 0 (strong ellipticity in
        plane strain), and 2 W1 < cap."""
        I1 = np.asarray(I1, dtype=float)
        ok = I1 < self.I1_max
        Ic = np.where(ok, I1, 2.0)
        with np.errstate(all="ignore"):
            w1 = np.asarray(self.W1(Ic), dtype=float)
            w11 = np.asarray(self.W11(Ic), dtype=float)
            e = w1 + 2.0 * (Ic - 2.0) * w11
        return ok & np.isfinite(w1) & np.isfinite(w11) & (w1 > 0) & (e > 0) & (2 * w1 < cap)

    def stability_limit(self, I1_hi: float, n: int = 401, cap: float = math.inf) -> float:
        """The smallest I1 in [2, I1_hi] where the material stops being defined or strongly
        elliptic (or, with cap, where 2 W1 reaches cap), to ~1e-12; inf if there is none."""
        I1_hi = float(I1_hi)
        if not np.isfinite(I1_hi):
            I1_hi = min(self.I1_max, 1e6)
        grid = np.linspace(2.0, max(I1_hi, 2.0), n)
        ok = self._stable(grid, cap)
        if ok.all():
            return math.inf if I1_hi < self.I1_max else float(self.I1_max)
        k = int(np.argmin(ok))
        if k == 0:
            return 2.0
        lo, hi = grid[k - 1], grid[k]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if self._stable(np.array([mid]), cap)[0]:
                lo = mid
            else:
                hi = mid
            if hi - lo <= 1e-12 * hi:
                break
        return float(hi)

    def check_range(self, I1_hi: float, where: str = ""):
        """ParameterError if the material is not defined / strongly elliptic on [2, I1_hi]."""
        lim = self.stability_limit(I1_hi)
        if lim <= I1_hi:
            what = ("locks up (W undefined)" if lim >= self.I1_max * (1 - 1e-12)
                    else "loses strong ellipticity (W1 > 0, W1 + 2 (I1 - 2) W11 > 0 fail)")
            raise ParameterError(f"material {self.describe()} {what} at I1 = {lim:.6g}, "
                                 f"below the I1 = {I1_hi:.6g} reached{where}")

    def describe(self) -> str:
        d = self.as_dict()
        args = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                         for k, v in d.items() if k != "name")
        return f"{d['name']}({args})" if args else d["name"]


@dataclass(frozen=True)
class NeoHookean(Material):
    """The paper's tissue: W = (I1 - 2)/2."""
    name = "neo-hookean"

    def W(self, I1):
        return 0.5 * (I1 - 2)

    @property
    def neo_hookean(self) -> bool:
        return True

    def W1(self, I1):
        return 0.5 + 0.0 * np.asarray(I1, dtype=float)

    def W11(self, I1):
        return 0.0 * np.asarray(I1, dtype=float)


_H_CS = 1e-20   # complex step
_D_FD = 2e-4    # central-difference step of W11_numeric


def _positive_finite(name, value, who):
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{who}: {name} must be a number, got {value!r}") from None
    if not math.isfinite(x) or x <= 0:
        raise ParameterError(f"{who}: {name} must be a finite number > 0, got {value!r}")
    return x


def _finite(name, value, who):
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{who}: {name} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ParameterError(f"{who}: {name} must be finite, got {value!r}")
    return x


@dataclass(frozen=True)
class Gent(Material):
    """Gent: W = -J_m/2 log(1 - (I1 - 2)/J_m), strain-stiffening, locks up at I1 = 2 + J_m;
    neo-Hookean as J_m -> inf."""
    J_m: float = 10.0
    name = "gent"

    def __post_init__(self):
        object.__setattr__(self, "J_m", _positive_finite("J_m", self.J_m, "Gent material"))

    @property
    def I1_max(self):
        return 2.0 + self.J_m

    def W(self, I1):
        return -0.5 * self.J_m * log(1 - (I1 - 2) / self.J_m)

    def W1(self, I1):
        x = np.asarray(I1, dtype=float) - 2.0
        return 0.5 * self.J_m / (self.J_m - x)

    def W11(self, I1):
        x = np.asarray(I1, dtype=float) - 2.0
        return 0.5 * self.J_m / (self.J_m - x) ** 2


@dataclass(frozen=True)
class Yeoh(Material):
    """Yeoh-type: W = (I1 - 2)/2 + c2 (I1 - 2)^2 + c3 (I1 - 2)^3.

    Strongly elliptic for every I1 >= 2 iff c3 >= 0 and (c2 >= 0 or c2^2 < 5 c3/6): then both
    W1 = 1/2 + 2 c2 x + 3 c3 x^2 and W1 + 2 x W11 = 1/2 + 6 c2 x + 15 c3 x^2 stay positive for
    x = I1 - 2 >= 0.  Other coefficients are rejected (ParameterError)."""
    c2: float = 0.05
    c3: float = 0.0
    name = "yeoh"

    def __post_init__(self):
        c2 = _finite("c2", self.c2, "Yeoh material")
        c3 = _finite("c3", self.c3, "Yeoh material")
        object.__setattr__(self, "c2", c2)
        object.__setattr__(self, "c3", c3)
        if c3 < 0 or (c2 < 0 and c2 * c2 >= 5.0 * c3 / 6.0):
            x = self._first_loss()
            raise ParameterError(
                f"Yeoh coefficients c2={c2:g}, c3={c3:g} make the tissue lose strong "
                f"ellipticity at I1 - 2 = {x:.4g} (1/2 + 6 c2 x + 15 c3 x^2 <= 0); use c3 >= 0 "
                f"and c2 >= -sqrt(5 c3/6)")

    def _first_loss(self):
        a, b = 15.0 * self.c3, 6.0 * self.c2
        roots = np.roots([a, b, 0.5]) if a != 0 else (np.array([-0.5 / b]) if b != 0 else [])
        xs = [float(np.real(r)) for r in np.atleast_1d(roots)
              if abs(np.imag(r)) < 1e-12 and np.real(r) >= 0]
        return min(xs) if xs else math.nan

    def W(self, I1):
        x = I1 - 2
        return 0.5 * x + self.c2 * x**2 + self.c3 * x**3

    def W1(self, I1):
        x = np.asarray(I1, dtype=float) - 2.0
        return 0.5 + 2.0 * self.c2 * x + 3.0 * self.c3 * x * x

    def W11(self, I1):
        x = np.asarray(I1, dtype=float) - 2.0
        return 2.0 * self.c2 + 6.0 * self.c3 * x


class CustomMaterial(Material):
    """A material given by a function W(I1) alone (written with this module's log, exp,
    sqrt so that it works on UFL and numpy); W1, W11 are numeric.  Example (Fung-type):

        CustomMaterial(lambda I1: (exp(2.0 * (I1 - 2)) - 1) / 4.0, name="fung", b=2.0)
    """

    def __init__(self, W, name: str = "custom", **params):
        self._W = W
        self.name = name
        self._params = dict(params)
        self.check_normalisation()

    def W(self, I1):
        return self._W(I1)

    def as_dict(self) -> dict:
        return {"name": self.name, **self._params}

    def __repr__(self):
        return f"CustomMaterial({self.describe()})"


MATERIALS = {"neo-hookean": NeoHookean, "gent": Gent, "yeoh": Yeoh}


def make_material(name: str = "neo-hookean", **params) -> Material:
    """MATERIALS[name](**params), with a ParameterError for an unknown name or parameter."""
    try:
        cls = MATERIALS[name]
    except KeyError:
        raise ParameterError(f"unknown material {name!r}; choose one of "
                             f"{', '.join(MATERIALS)}") from None
    try:
        return cls(**params)
    except TypeError:
        raise ParameterError(f"material {name!r} takes the parameters "
                             f"{', '.join(cls.__dataclass_fields__) or 'none'}, got "
                             f"{', '.join(params)}") from None


class GrowthLaw(abc.ABC):
    """Base class: `stretches(g)` = (g_R, g_Theta) and `tensor(g, X)` (UFL, Cartesian)."""

    name = "growth"

    @abc.abstractmethod
    def stretches(self, g):
        """(g_R, g_Theta): the polar components of G in the cortex."""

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


def make_growth(name: str = "isotropic") -> GrowthLaw:
    """GROWTH_LAWS[name](), with a ParameterError for an unknown name."""
    try:
        return GROWTH_LAWS[name]()
    except KeyError:
        raise ParameterError(f"unknown growth law {name!r}; choose one of "
                             f"{', '.join(GROWTH_LAWS)}") from None
