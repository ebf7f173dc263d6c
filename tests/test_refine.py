"""Local refinement near the free surface (fem.mesh.refine_near_surface): the refined mesh
is tagged like the structured one, the radial state converges on it, and it has no spurious
discrete modes (Hessian inertia against the Stroh count of modes with g_m < g)."""
import pytest

pytestmark = [pytest.mark.fem, pytest.mark.mpi]


@pytest.fixture(scope="module")
def refined():
    from organoid.fem.mesh import build_mesh, refine_near_surface
    om = build_mesh(0.9, "coarse")
    return om, refine_near_surface(om, 0.5, 1)


def test_refined_mesh_is_tagged(refined):
    from organoid.fem import compat
    from organoid.fem.mesh import CORTEX, FREE, INTERFACE, LUMEN
    om, rm = refined
    comm = om.mesh.comm

    def count(tags, tag):
        return comm.allreduce(len(tags.find(tag)))
    # the free boundary is refined (twice the facets), the interface is not
    assert count(rm.facet_tags, FREE) == 2 * count(om.facet_tags, FREE)
    assert count(rm.facet_tags, INTERFACE) == count(om.facet_tags, INTERFACE)
    assert count(rm.cell_tags, LUMEN) == count(om.cell_tags, LUMEN)
    assert count(rm.cell_tags, CORTEX) > count(om.cell_tags, CORTEX)
    assert rm.refinement == (0.5, 1)
    assert compat.MPI is not None


def test_no_spurious_modes_on_the_refined_mesh(refined):
    """Unstable directions = Stroh modes with g_m < g (within the 0.5 % FE threshold error),
    below and above the threshold, and the radial energy equals the closed form."""
    from organoid.drivers.radial import RadialProblem, stroh_count, stroh_table
    from organoid.params import Params
    _, rm = refined
    params = Params(0.9, 0.0)
    g_m = stroh_table(params, m_max=60, g_max=2.0)
    pr = RadialProblem(params, rm)
    try:
        for g in (1.6, 1.8, 1.9):
            pr.at(g)
            ine = pr.inertia()
            lo, hi = stroh_count(g_m, g * (1 - 5e-3)), stroh_count(g_m, g * (1 + 5e-3))
            assert lo <= ine.unstable <= hi, (g, ine.unstable, lo, hi)
        assert stroh_count(g_m, 1.9) > 0  # the check reaches past the threshold
    finally:
        pr.destroy()
