"""organoid.tissue: the one object for material + growth law, the one place deciding "is this
the paper's model", what run files record, and its use as the argument of the physics and
driver layers (no DOLFINx)."""
import dataclasses
import json
import pickle

import pytest

from organoid.base import BaseState
from organoid.materials import (GROWTH_LAWS, CustomMaterial, Gent, IsotropicGrowth,
                                NeoHookean, TangentialGrowth, Yeoh, make_growth)
from organoid.params import ParameterError, Params
from organoid.stroh import critical_threshold, mode_thresholds
from organoid.tissue import PAPER_TISSUE, Tissue, check_tissue

# every shipped material (one parameter set each) and a user W equal to the paper's
MATERIALS = [NeoHookean(), Gent(10.0), Gent(1e6), Yeoh(0.05, 0.01),
             CustomMaterial(lambda I1: 0.5 * (I1 - 2), name="nh-general")]


@pytest.mark.parametrize("law", sorted(GROWTH_LAWS))
@pytest.mark.parametrize("mat", MATERIALS, ids=lambda m: m.describe())
def test_is_paper_model_only_for_neo_hookean_isotropic(mat, law):
    t = Tissue(mat, make_growth(law))
    assert t.is_paper_model == (isinstance(mat, NeoHookean) and law == "isotropic")
    # the closed-form base state is taken exactly when the tissue is the paper's
    assert BaseState(Params(0.9, 0.5), 1.5, t).closed_form == t.is_paper_model


def test_defaults_are_the_papers_model():
    assert Tissue() == PAPER_TISSUE == Tissue(NeoHookean(), IsotropicGrowth())
    assert PAPER_TISSUE.is_paper_model
    assert PAPER_TISSUE.describe() == "neo-hookean, isotropic growth"
    assert Tissue(Gent(10.0), TangentialGrowth()).describe() == \
        "gent(J_m=10), tangential growth"


@pytest.mark.parametrize("law", sorted(GROWTH_LAWS))
@pytest.mark.parametrize("mat", MATERIALS[:4], ids=lambda m: m.describe())
def test_as_dict_round_trip(mat, law):
    t = Tissue(mat, make_growth(law))
    d = t.as_dict()
    assert set(d) == {"material", "growth"}
    assert d == {"material": mat.as_dict(), "growth": {"name": law}}
    assert Tissue.from_dict(json.loads(json.dumps(d))) == t
    assert pickle.loads(pickle.dumps(t)) == t
    assert hash(t) == hash(Tissue.from_dict(d))


def test_as_dict_keeps_the_run_file_keys():
    # run.json records OrganoidModel.as_dict(): material, growth, contact_stiffness
    pytest.importorskip("ufl")
    from organoid.fem.energy import OrganoidModel
    t = Tissue(Gent(3.0), TangentialGrowth())
    assert OrganoidModel(t, 2.0).as_dict() == {**t.as_dict(), "contact_stiffness": 2.0}
    assert Tissue.from_dict(OrganoidModel(t).as_dict()) == t
    assert Tissue.from_dict({}) == PAPER_TISSUE  # a record without the model: the paper's


def test_organoid_model_holds_one_tissue():
    pytest.importorskip("ufl")
    from organoid.fem.energy import PAPER_MODEL, OrganoidModel
    assert PAPER_MODEL.tissue == PAPER_TISSUE and PAPER_MODEL.is_paper_model
    # the keyword form builds the same tissue (the other part is the paper's)
    assert OrganoidModel(material=Gent(10.0)).tissue == Tissue(Gent(10.0))
    assert OrganoidModel(growth=TangentialGrowth()).tissue == Tissue(growth=TangentialGrowth())
    m = OrganoidModel(Tissue(Gent(10.0)))
    assert m == OrganoidModel(material=Gent(10.0)) and not m.is_paper_model
    assert dataclasses.replace(m, contact_stiffness=5.0).tissue == m.tissue
    with pytest.raises(ParameterError, match="not both"):
        OrganoidModel(Tissue(), material=Gent(10.0))
    with pytest.raises(ParameterError):
        OrganoidModel(Gent(10.0))   # a bare material is not a tissue


@pytest.mark.parametrize("make, words", [
    (lambda: Tissue(material="gent"), "Material"),
    (lambda: Tissue(material=IsotropicGrowth()), "Material"),
    (lambda: Tissue(growth=NeoHookean()), "GrowthLaw"),
    (lambda: Tissue(growth="isotropic"), "GrowthLaw"),
    (lambda: Tissue.from_dict({"material": {"name": "rubber"}}), "unknown material"),
    (lambda: Tissue.from_dict({"material": {"name": "gent", "c2": 1.0}}), "takes"),
    (lambda: Tissue.from_dict({"material": {"name": "gent", "J_m": -1.0}}), "> 0"),
    (lambda: Tissue.from_dict({"growth": {"name": "axial"}}), "unknown growth"),
    (lambda: Tissue.from_dict({"growth": {"name": "radial", "g": 2}}), "no parameters"),
    (lambda: Tissue.from_dict({"material": {"J_m": 3.0}}), "not a tissue record"),
    (lambda: Tissue.from_dict([1, 2]), "not a tissue record"),
    (lambda: check_tissue(Gent(10.0)), "organoid.tissue.Tissue"),
    (lambda: critical_threshold(0.9, 0.5, tissue=Gent(10.0)), "organoid.tissue.Tissue"),
    (lambda: mode_thresholds(Params(0.9), [3], tissue=None), "organoid.tissue.Tissue"),
    (lambda: BaseState(Params(0.9), 1.5, TangentialGrowth()), "organoid.tissue.Tissue"),
])
def test_invalid_inputs(make, words):
    with pytest.raises(ParameterError, match=words):
        make()


def test_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        PAPER_TISSUE.material = Gent(10.0)


def test_results_record_their_tissue():
    t = Tissue(Gent(10.0), TangentialGrowth())
    th = critical_threshold(0.9, 0.5, m_max=8, tissue=t)
    assert th.tissue == t
    d = th.as_dict()
    assert d["material"] == {"name": "gent", "J_m": 10.0} and d["growth"] == {"name": "tangential"}
    assert critical_threshold(0.9, 0.5, m_max=8).tissue == PAPER_TISSUE
