"""organoid: morpho-elastic model of brain-organoid folding with tissue surface tension.

Reproduces and extends Riccobelli & Bevilacqua, "Surface tension controls the onset of
gyrification in brain organoids": the radially symmetric base state (organoid.base), the
Stroh/impedance linear stability analysis (organoid.stroh) and a DOLFINx finite-element
model of the post-buckling (organoid.fem).
"""
__version__ = "0.1.0"

from .params import Params, ParameterError, from_physical, lis1, wild_type  # noqa: F401
