"""The "Changing the physics" page (docs/theory/changing-physics.md), as tests: a material or
growth law is an object passed in (organoid.fem.energy.OrganoidModel); the solvers take it
unchanged, and the observables report no closed-form energy_th for it (absent, not wrong).
The page's example is extracted from it (between the `stiffening_example` markers) and run."""
import math
import pathlib
import re

import pytest

pytestmark = pytest.mark.fem

PAGE = pathlib.Path(__file__).resolve().parents[1] / "docs" / "theory" / "changing-physics.md"


def coarse_perfect() -> dict:
    """The groups of a coarse run without imperfection, no files, no progress bar."""
    from organoid.drivers.config import MeshConfig, OutputConfig, StudyConfig
    return {"mesh": MeshConfig(resolution="coarse"), "study": StudyConfig(imperfection=0.0),
            "output": OutputConfig(xdmf_every=-1, progress=False)}


def page_example() -> str:
    sec = re.search(r"<!-- BEGIN stiffening_example -->(.*?)<!-- END stiffening_example -->",
                    PAGE.read_text(), re.S)
    assert sec, f"{PAGE.name} has no stiffening_example block"
    code = re.search(r"```python\n(.*?)```", sec.group(1), re.S)
    assert code, "no python code block in the page's stiffening_example section"
    return code.group(1)


def test_page_yeoh_example_runs():
    import ufl

    from organoid.drivers.config import PostbuckleConfig
    from organoid.drivers.postbuckle import postbuckle
    from organoid.params import Params

    # the page's example, verbatim: it defines `model`
    ns = {}
    exec(compile(page_example(), f"{PAGE.name} stiffening_example", "exec"), ns)  # noqa: S102
    model = ns["model"]
    run = postbuckle(PostbuckleConfig(params=Params(0.9, 0.5), g_max=1.2, model=model,
                                      **coarse_perfect()))
    assert run.ok and run.observables[-1].g == 1.2
    assert all(o.energy_th is None for o in run.observables)
    assert run.info["model"]["material"]["name"] == "yeoh-example"
    # W(I1) is the paper's neo-Hookean one to first order in I1 - 2: below the threshold the
    # state is close to, but not equal to, the neo-Hookean one
    ref = postbuckle(PostbuckleConfig(params=Params(0.9, 0.5), g_max=1.2, **coarse_perfect()))
    e, e0 = run.observables[-1].energy_num, ref.observables[-1].energy_num
    assert ref.observables[-1].energy_th is not None
    assert e > e0 and abs(e / e0 - 1) < 0.2
    del ufl


def test_growth_law_is_an_argument():
    """Hoop-only growth, G = diag(1, g): the area grows by g, not g^2, so at the same g the
    outer radius of the radial state is sqrt(1 + (g - 1)(1 - alpha_R^2)) (incompressible
    cortex of grown area g pi (1 - alpha_R^2) around an undeformed lumen)."""
    from organoid.drivers.config import PostbuckleConfig
    from organoid.drivers.postbuckle import postbuckle
    from organoid.fem.energy import OrganoidModel
    from organoid.materials import TangentialGrowth
    from organoid.params import Params

    g, aR = 1.3, 0.9
    run = postbuckle(PostbuckleConfig(params=Params(aR, 0.0), g_max=g,
                                      model=OrganoidModel(growth=TangentialGrowth()),
                                      **coarse_perfect()))
    assert run.ok
    evaluator_r = _outer_radius(run)
    exact = math.sqrt(aR**2 + g * (1 - aR**2))
    assert abs(evaluator_r - exact) < 1e-4, (evaluator_r, exact)  # coarse-mesh error ~1e-5
    # neo-Hookean with hoop growth: closed-form base state (organoid.base), energy_th
    # present and the FE energy converges to it (coarse mesh: 1e-6 relative)
    last = run.observables[-1]
    assert last.energy_th is not None
    assert abs(last.energy_num / last.energy_th - 1) < 1e-5


def _outer_radius(run):
    from organoid.fem.observables import ObservableEvaluator
    ev = ObservableEvaluator(run.om, run.w, _energy(run), run.config.params)
    c = ev.curves()
    return float(c.r_free.mean())


def _energy(run):
    import ufl

    from organoid.fem.energy import coefficients
    u, p = ufl.split(run.w)
    return run.config.model.energy(u, p, coefficients(run.om.mesh, run.config.params, 1.0),
                                   run.om)
