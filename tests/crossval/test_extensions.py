"""Cross-validation of the extensions (docs/extensions.md): the FE threshold (SLEPc Hessian
eigenvalue) of `OrganoidModel(Tissue(material, growth))` against the generalised Stroh
threshold of the same objects, on the default polar mesh resolving the Stroh m_cr along Theta.  A few
points of the grid of paper/crossval_extensions.py (which has the full table).

Tolerance: |g_cr_fe / g_cr_stroh - 1| < 0.5 %, the same m (or a neighbouring m where the
Stroh table is flat, g^Stroh_{m_fe} / g_cr - 1 <= 1e-4).  Radial growth: no Stroh root
below g = 4, and the FE Hessian has no unstable direction up to g = 4."""
import math

import pytest

pytestmark = [pytest.mark.fem, pytest.mark.slow]

TOL = 5e-3
FLAT = 1e-4


def _model(material, growth):
    from organoid.fem.energy import OrganoidModel
    from organoid.materials import Gent, NeoHookean, make_growth
    mat = NeoHookean() if material == "neo-hookean" else Gent(float(material))
    return OrganoidModel(material=mat, growth=make_growth(growth))


@pytest.mark.parametrize("material,growth,aR,ag", [
    ("3", "isotropic", 0.8, 1.0),        # strong stiffening, m = 2
    ("10", "isotropic", 0.9, 0.5),
    ("neo-hookean", "tangential", 0.9, 0.0),   # m = 12
    ("10", "tangential", 0.9, 0.5),
])
def test_extension_threshold(material, growth, aR, ag):
    from organoid.drivers.radial import check_threshold
    from organoid.params import Params
    from organoid.stroh import critical_threshold
    model = _model(material, growth)
    th = critical_threshold(aR, ag, tissue=model.tissue)
    fe = check_threshold(Params(aR, ag), "default", model=model)
    info = (f"{model.tissue.describe()} ({aR}, {ag}): g_fe={fe.g_cr:.6f} "
            f"(m={fe.m_cr}) g_stroh={th.g_cr:.6f} (m={th.m_cr}) rel={fe.rel_diff:+.3e}")
    assert fe.g_cr_stroh == th.g_cr
    assert abs(fe.rel_diff) < TOL, info
    if fe.m_cr != th.m_cr:
        assert th.g_m.get(fe.m_cr, math.inf) / th.g_cr - 1 <= FLAT, info


def test_radial_growth_stays_stable_to_g4():
    from organoid.drivers.radial import make_problem, stroh_count, stroh_table
    from organoid.params import Params
    from organoid.stroh import NoRootError, critical_threshold
    model = _model("neo-hookean", "radial")
    params = Params(0.9, 0.5)
    with pytest.raises(NoRootError):
        critical_threshold(0.9, 0.5, g_max=4.0, tissue=model.tissue)
    assert stroh_count(stroh_table(params, m_max=60, g_max=4.0, model=model), 4.0) == 0
    problem = make_problem(params, "coarse", model=model)
    try:
        for g in (2.0, 4.0):
            problem.at(g)
            assert problem.polished
            assert problem.spectrum().smallest.eigenvalue > 0
            assert problem.inertia().unstable == 0
    finally:
        problem.destroy()
