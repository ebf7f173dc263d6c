"""Past the threshold on the coarse mesh (alpha_R = 0.9, alpha_gamma = 0): the branch
switched at the FE critical point is followed by pseudo-arclength through its fold, every
state carries its stability, the events are where their functions change sign, and the
Koiter amplitude law of the same energy matches the switched branch near onset.

Reference values are computed here: the FE critical point by organoid.drivers.radial, the
Koiter coefficients by organoid.numerics.koiter; nothing is pasted in.
"""
import math

import numpy as np
import pytest
from _helpers import eigenpair_carrier, eigenpair_references, row_counts

pytestmark = pytest.mark.fem

PARAMS = (0.9, 0.0)


@pytest.fixture(scope="module")
def branch():
    from organoid.drivers.config import (MeshConfig, ContinuationConfig, OutputConfig,
                                         PostbuckleConfig)
    from organoid.drivers.postbuckle import postbuckle
    from organoid.params import Params
    run = postbuckle(PostbuckleConfig(
        params=Params(*PARAMS), g_max=2.0, mesh=MeshConfig(resolution="coarse"),
        continuation=ContinuationConfig(method="arclength", switch=True, stop_delta_r=0.11,
                                        max_steps=120),
        output=OutputConfig(xdmf_every=-1, progress=False)))
    return run


@pytest.fixture(scope="module")
def koiter():
    from organoid.drivers.branch import koiter_at_threshold
    from organoid.params import Params
    return koiter_at_threshold(Params(*PARAMS), "coarse")


def test_switched_branch_passes_its_fold(branch):
    assert branch.ok, branch.info.get("message")
    g = branch.column("g")
    folds = [e for e in branch.info["events"] if e["type"] == "fold"]
    assert len(folds) == 1 and folds[0]["located"]
    gf = folds[0]["g"]
    k = int(np.argmax(g))
    # g rises to the fold and falls after it: the limit point is passed, not stopped at
    assert 0 < k < len(g) - 1 and g[-1] < g[k]
    assert abs(gf - g[k]) < 1e-3 and gf >= g[k] - 1e-12
    assert branch.column("delta_r")[-1] >= 0.11


def test_stability_flag_follows_the_inertia_and_the_eigenvalue(branch):
    st = branch.stability
    stable = np.array([s["stable"] for s in st[1:]])  # [0]: the critical state itself
    neg = np.array([s["negative_directions"] for s in st[1:]])
    lam = np.array([s["lambda_min"] for s in st[1:]])
    neutral = np.array([s["neutral_directions"] for s in st[1:]])
    solved = np.array([s["eigen_solved"] == 1 for s in st[1:]])
    assert np.all((stable == 1) == (neg == 0))
    # eigenpairs where the inertia changes (and at the first state), checked there
    assert solved.any() and all(s["eigen_check"] == 1 for s in st[1:] if s["eigen_solved"])
    # (solved where the counts differ from those of the last state with eigenpairs: the
    # row before, or a located event between)
    refs = eigenpair_references(branch)[1:]
    changed = np.array([row_counts(a) != r for a, r in zip(st[2:], refs)])
    assert np.all(solved[1:][changed])
    # the lowest eigenvalue is negative exactly where the inertia counts a negative
    # direction: an unstable one, or the pattern's rotation (neutral, slightly negative on
    # a mesh that is not rotation invariant)
    assert np.all((lam[solved] < 0) == (neg + neutral > 0)[solved])
    assert np.all(np.isnan(lam[~solved]))
    assert np.all(neutral <= 1)
    # The branch starts stable (supercritical) and stays stable on the full disk up to a
    # bifurcation of the symmetric sector at or before its fold; the fold itself is no
    # bifurcation.  (With tangent turns of up to 60 degrees per step the path jumped, near
    # delta_r = 0.093, onto a nearby unstable branch; see drivers.branch.MAX_TURN_DEG.)
    fold = [e for e in branch.info["events"] if e["type"] == "fold"][0]
    g = branch.column("g")[1:]
    assert neg[0] == 0 and neg[-1] > 0
    first_unstable = int(np.argmax(neg > 0))
    assert np.all(np.diff(g[:first_unstable]) > 0)  # stable all the way up to the loss
    assert g[first_unstable] <= fold["g"] + 1e-12
    sym_bif = [e for e in branch.info["events"] if e["type"] == "bifurcation"
               and e["sector"] == "symmetric"]
    assert not any(abs(e["g"] - fold["g"]) < 1e-6 for e in sym_bif)  # the fold is no bifurcation
    lost = [e for e in branch.info["events"] if e["type"] == "stability_lost"]
    assert len(lost) == 1 and lost[0]["sector"] == "symmetric"
    # On the stable segment the antisymmetric sector's one negative eigenvalue is the
    # pattern's rotation (m = 7, neutral in the continuum, slightly negative on the mesh):
    # orders of magnitude below the symmetric sector's lowest, reported as neutral, and its
    # crossing as a neutral_rotation event, not a bifurcation.
    k = int(np.argmax(neutral > 0))
    assert neutral[k] == 1 and stable[k] == 1 and k < first_unstable
    # its eigenpairs: the row's, or those of the located event state before it with the
    # same inertia (then not solved again at the row)
    at = st[k + 1] if st[k + 1]["eigen_solved"] == 1 else eigenpair_carrier(branch, k + 1)
    assert at["neutral_directions"] == 1
    assert at["m_lambda_min_antisymmetric"] == 7
    assert abs(at["lambda_min_antisymmetric"]) < 1e-2 * at["lambda_min_symmetric"]
    assert [e["type"] for e in branch.info["events"]].count("neutral_rotation") >= 1
    # the verdict: the constraint orthogonal to the rotation takes a direction away (the
    # quotient is negative) and a negative eigenvector is aligned with it, both where it
    # is counted neutral; NaN where the antisymmetric sector has nothing to take away
    from organoid.fem.observables import ModeAlignment
    rot = np.array([s["rotation_lambda"] for s in st[1:]])
    cos = np.array([s["rotation_alignment"] for s in st[1:]])
    anti = np.array([s["negative_directions_antisymmetric"] for s in st[1:]])
    assert np.all(rot[neutral == 1] < 0)
    assert np.all(cos[neutral == 1] >= ModeAlignment.ALIGNED)
    assert np.all(np.isnan(rot[(neutral == 0) & (anti == 0)]))
    kept = (neutral == 0) & (anti > 0)
    assert np.all((rot[kept] > 0) | (cos[kept] < ModeAlignment.ALIGNED))
    assert np.all(np.isnan(cos[rot > 0]))
    # and where psi is the eigenvector (the neutral rotation's event, located where the
    # eigenvalue crosses zero), it is that eigenvalue
    ev = next(e for e in branch.info["events"] if e["type"] == "neutral_rotation")
    assert ev["rotation_lambda"] < 0 and ev["eigen_check"] == 1
    assert ev["rotation_lambda"] == pytest.approx(ev["lambda_min_antisymmetric"], rel=2e-2)


def test_threshold_events_bracket_the_stretch(branch):
    from organoid.fem.observables import CREASE_STRETCH
    ev = [e for e in branch.info["events"] if e["type"] == "crease_threshold"]
    assert len(ev) == 1 and abs(ev[0]["furrow_stretch"] - CREASE_STRETCH) < 1e-4
    s = branch.column("furrow_stretch")
    g = branch.column("g")
    k = int(np.argmax(s < CREASE_STRETCH))
    assert g[k - 1] <= ev[0]["g"] <= g[k]


def test_koiter_matches_the_switched_branch(branch, koiter):
    """delta_r^2 / (g - g_c) -> A^2 as delta_r -> 0 on the switched branch (points with
    delta_r < 0.02), within the O(g - g_c) correction of the leading-order law."""
    assert koiter["kind"] == "supercritical" and koiter["branch_side"] == 1
    assert koiter["m"] == 7
    g_c = koiter["g_c"]
    g = branch.column("g")[1:]
    dr = branch.column("delta_r")[1:]
    near = (dr < 0.02) & (g > g_c)
    assert near.sum() >= 3
    ratio = dr[near] / np.sqrt(g[near] - g_c)
    A = koiter["amplitude_coefficient"]
    assert np.all(np.abs(ratio / A - 1) < 0.03), (ratio, A)
    # and the critical point of the switched run is the Koiter one
    assert abs(branch.observables[0].g - g_c) < 1e-9


def test_run_json_and_columns(branch):
    from organoid.fem.observables import CSV_COLUMNS
    for name in ("s", "stable", "negative_directions", "lambda_min", "m_lambda_min",
                 "furrow_stretch"):
        assert name in CSV_COLUMNS
    for e in branch.info["events"]:
        assert {"type", "g", "delta_r", "s"} <= set(e)
        assert e["type"] in ("fold", "bifurcation", "stability_lost", "crease_threshold",
                             "biot_threshold", "contact", "neutral_rotation")
        assert math.isfinite(e["g"])


@pytest.mark.mpi
def test_koiter_command_json(capsys):
    """`organoid koiter --json`: one object with the documented keys, the same numbers as
    the driver (the kind and the amplitude law)."""
    import json

    from organoid.cli import main
    from organoid.progress import launcher_rank
    rc = main(["koiter", "--alpha-R", "0.9", "--resolution", "coarse", "--json"])
    assert rc == 0
    out = capsys.readouterr().out
    if launcher_rank() != 0:
        assert out.strip() == ""
        return
    d = json.loads(out)
    assert {"g_c", "m", "kind", "quartic", "amplitude_coefficient", "material",
            "growth"} <= set(d)
    assert d["kind"] == "supercritical" and d["quartic"] > 0 and d["m"] == 7
    assert d["material"]["name"] == "neo-hookean" and d["growth"]["name"] == "isotropic"


def test_contact_observables_and_penalty():
    """The contact measures on a free boundary pushed across the symmetry axis, and the
    symmetry-contact penalty: zero while x_2 >= 0, k/2 int x_2^2 where x_2 < 0."""
    import dolfinx.fem as fem
    import ufl

    from organoid.fem import compat
    from organoid.fem.energy import OrganoidModel, coefficients
    from organoid.fem.mesh import build_mesh
    from organoid.fem.observables import ObservableEvaluator
    from organoid.fem.spaces import discretise
    from organoid.params import Params

    params = Params(0.9, 0.0)
    om = build_mesh(0.9, "coarse")
    W = discretise(om).W
    w = fem.Function(W)
    u, p = ufl.split(w)
    c = coefficients(om.mesh, params)
    model = OrganoidModel(contact_stiffness=10.0)
    E = model.energy(u, p, c, om)
    ev = ObservableEvaluator(om, w, E, params)
    gap, touching = ev.contact(ev.curves())
    assert gap > 0 and touching == 0
    assert compat.assemble_scalar(compat.form(E.contact), om.mesh.comm) == 0.0
    # push everything down by 0.1: the free boundary crosses y = 0 near both axes
    V, vmap = W.sub(0).collapse()
    fu = fem.Function(V)
    fu.interpolate(lambda x: np.vstack([0 * x[0], np.full(x.shape[1], -0.1)]))
    w.x.array[vmap] = fu.x.array
    w.x.scatter_forward()
    gap, touching = ev.contact(ev.curves())
    assert gap < 0 and touching == 1
    pen = compat.assemble_scalar(compat.form(E.contact), om.mesh.comm)
    assert pen > 0
