"""The tissue model: a material W(I1) and a growth law of the cortex, as one object.

    from organoid.tissue import Tissue
    from organoid.materials import Gent, TangentialGrowth
    tissue = Tissue(material=Gent(J_m=10), growth=TangentialGrowth())
    critical_threshold(0.9, 0.5, tissue=tissue)

Every function of the physics and driver layers that depends on the tissue (organoid.base,
organoid.stroh, organoid.stroh_compound, organoid.sweep, organoid.phasemap, organoid.infer)
takes one ``tissue: Tissue = PAPER_TISSUE``; the FE model (organoid.fem.energy.OrganoidModel)
holds one; the command line builds one from --material/--growth.  `Tissue.is_paper_model` is
the one place that decides whether a tissue is the paper's (neo-Hookean, isotropic growth):
the base state takes its closed forms from it, and the text outputs name the model only when
it is not the paper's.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from .materials import (GrowthLaw, IsotropicGrowth, Material, NeoHookean, make_growth,
                        make_material)
from .params import ParameterError


@dataclass(frozen=True)
class Tissue:
    """A material (organoid.materials.Material) and a growth law of the cortex
    (organoid.materials.GrowthLaw); the defaults are the paper's."""
    material: Material = field(default_factory=NeoHookean)
    growth: GrowthLaw = field(default_factory=IsotropicGrowth)

    def __post_init__(self):
        if not isinstance(self.material, Material):
            raise ParameterError(f"material must be an organoid.materials.Material, got "
                                 f"{self.material!r}")
        if not isinstance(self.growth, GrowthLaw):
            raise ParameterError(f"growth must be an organoid.materials.GrowthLaw, got "
                                 f"{self.growth!r}")

    @property
    def is_paper_model(self) -> bool:
        """Neo-Hookean tissue with isotropic growth G = g I (eqs. strain_energy, tensG)."""
        return bool(self.material.neo_hookean) and isinstance(self.growth, IsotropicGrowth)

    def describe(self) -> str:
        """One line for logs, e.g. 'gent(J_m=10), tangential growth'."""
        return f"{self.material.describe()}, {self.growth.name} growth"

    def as_dict(self) -> dict:
        """What run files record: {"material": {"name": ..., params}, "growth": {"name": ...}}."""
        return {"material": self.material.as_dict(), "growth": self.growth.as_dict()}

    @classmethod
    def from_dict(cls, d: dict) -> "Tissue":
        """The inverse of as_dict for the shipped materials and growth laws (a missing key is
        the paper's choice); ParameterError for anything else."""
        try:
            mat = dict(d.get("material") or {"name": "neo-hookean"})
            growth = dict(d.get("growth") or {"name": "isotropic"})
            name = mat.pop("name")
            gname = growth.pop("name")
        except (AttributeError, KeyError, TypeError):
            raise ParameterError(f"not a tissue record (as_dict of a Tissue): {d!r}") from None
        if growth:
            raise ParameterError(f"growth law {gname!r} takes no parameters, got "
                                 f"{', '.join(growth)}")
        return cls(make_material(name, **mat), make_growth(gname))


PAPER_TISSUE = Tissue()


def check_tissue(tissue) -> Tissue:
    """`tissue` itself if it is a Tissue; ParameterError otherwise (e.g. a bare material)."""
    if not isinstance(tissue, Tissue):
        raise ParameterError(f"tissue must be an organoid.tissue.Tissue (material and growth "
                             f"law), got {tissue!r}")
    return tissue
