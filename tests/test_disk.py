"""The full computational disk (domain disk, organoid.fem.mesh) against the half disk, on
the coarse meshes at (alpha_R, alpha_gamma) = (0.9, 0).

The disk mesh is the half rectangle's cells and their mirror images, so at a state
symmetric about the axis every number of the disk is the half's: twice its energy, the
same observables, and the disk's Hessian count is the sum of the half's symmetric and
antisymmetric sectors (both with the rotation pin the disk has too).  Reference values are
computed here: the half disk's, the Stroh threshold (organoid.stroh), the package's FE
threshold tolerance (organoid.drivers.radial.FE_THRESHOLD_TOL)."""
import math

import numpy as np
import pytest

pytestmark = pytest.mark.fem

PARAMS = (0.9, 0.0)          # Stroh m_cr = 7
COMPARED = ("delta_r", "thickness_ridge", "thickness_furrow", "m_dominant")


@pytest.fixture(scope="module")
def stroh():
    from organoid.stroh import critical_threshold
    return critical_threshold(*PARAMS)


def _meshes(m, comm=None):
    from organoid.fem.mesh import build_mesh
    half = build_mesh(PARAMS[0], "coarse", "polar", comm=comm, resolve_mode=m)
    disk = build_mesh(PARAMS[0], "coarse", "polar", comm=comm, resolve_mode=m, domain="disk")
    return half, disk


def _true_centroids(om):
    """Sorted (R, Theta) of the cell centroids, in the cells' true coordinates."""
    import dolfinx.fem as fem
    import ufl

    from organoid.fem import compat
    from organoid.fem.energy import reference_coordinates
    V = compat.function_space(om.mesh, ufl.VectorElement("DG", om.mesh.ufl_cell(), 0))
    c = fem.Function(V)
    c.interpolate(compat.expression(reference_coordinates(om), V))
    n = om.mesh.topology.index_map(2).size_local
    vals = np.concatenate(om.mesh.comm.allgather(c.x.array.reshape(-1, 2)[:n]))
    return vals[np.lexsort((vals[:, 0], vals[:, 1]))]


@pytest.mark.parametrize("m", [7, 5, 12])
def test_cells_around_the_circle_are_a_multiple_of_m(m):
    """2 theta_cells around the circle, a multiple of 2 m (the pattern's dihedral symmetry
    on the alternating diagonals); every tag but the symmetry lines; the half of the disk
    at Theta < pi is the half mesh and the other half its mirror image."""
    from organoid.fem.mesh import CENTRE, FREE, INTERFACE, SYM_BOTTOM, SYM_TOP, theta_cells
    half, disk = _meshes(m)
    comm = disk.mesh.comm

    def count(om, tag):
        n_owned = om.mesh.topology.index_map(1).size_local
        return comm.allreduce(int(np.sum(om.facet_tags.find(tag) < n_owned)))
    n = count(disk, FREE)
    assert n == theta_cells("coarse", m, full=True) == 2 * count(half, FREE)
    assert n % (2 * m) == 0
    assert count(disk, CENTRE) == n and count(disk, INTERFACE) == n
    assert count(disk, SYM_BOTTOM) == count(disk, SYM_TOP) == 0
    assert disk.stats()["cells"] == 2 * half.stats()["cells"]
    # the seam's cells measured with their true coordinates: the same sizes as the half's
    assert disk.stats()["h_max"] == pytest.approx(half.stats()["h_max"], rel=1e-12)
    c_disk, c_half = _true_centroids(disk), _true_centroids(half)
    low = c_disk[c_disk[:, 1] < math.pi]
    up = c_disk[c_disk[:, 1] > math.pi]
    assert np.allclose(low, c_half, atol=1e-12)
    mirrored = np.column_stack([up[:, 0], 2 * math.pi - up[:, 1]])
    assert np.allclose(mirrored[np.lexsort((mirrored[:, 0], mirrored[:, 1]))], c_half,
                       atol=1e-12)


@pytest.mark.mpi
def test_radial_state_is_the_half_state_reflected(tmp_path):
    """At a radial state the disk's energy is twice the half's (to round-off), its
    observables are the half's, and a half state saved cell by cell (drivers.states)
    carried onto the disk by reflection is the disk's own interpolated state; past the
    threshold the disk counts the half's two sectors' unstable directions.  Under mpirun
    the 2-rank disk is compared with the serial disk too."""
    from mpi4py import MPI

    from organoid.drivers.states import load_reflected_state, reflect_state, save_state
    from organoid.fem.problem import OrganoidProblem
    from organoid.params import Params
    from pathlib import Path
    world = MPI.COMM_WORLD
    shared = Path(world.bcast(str(tmp_path), root=0))
    p, g = Params(*PARAMS), 1.6
    rows = []
    for comm in ([world, MPI.COMM_SELF] if world.size > 1 else [world]):
        half, disk = _meshes(7, comm)
        ph, pd = OrganoidProblem(p, half), OrganoidProblem(p, disk)
        ph.set_radial(g)
        pd.set_radial(g)
        oh, od = ph.observables().evaluate(g), pd.observables().evaluate(g)
        assert od.energy_num == pytest.approx(2 * oh.energy_num, rel=1e-13)
        assert od.energy_th == pytest.approx(2 * oh.energy_th, rel=1e-13)
        for k in ("delta_r", "thickness_ridge", "thickness_furrow"):
            assert getattr(od, k) == pytest.approx(getattr(oh, k), rel=1e-9, abs=1e-12), k
        name = "half_world.npy" if comm is world else f"half_self_{world.rank}.npy"
        path = shared / name
        save_state(ph.w, path, comm)
        comm.barrier()
        ref = pd.w.x.array.copy()
        pd.w.x.array[:] = 0.0
        load_reflected_state(pd.w, path)
        assert np.max(np.abs(pd.w.x.array - ref)) <= 1e-12 * np.max(np.abs(ref))
        pd.w.x.array[:] = 0.0
        reflect_state(ph.w, pd.w)  # in memory, as a descent carries its state
        assert np.max(np.abs(pd.w.x.array - ref)) <= 1e-12 * np.max(np.abs(ref))
        # past the threshold: the disk's unstable count is the half's two sectors'
        g2 = 1.76
        ph.set_radial(g2)
        pd.set_radial(g2)
        sh, sd = ph.state_stability(), pd.state_stability()
        a, b = sh.at(g2), sd.at(g2)
        assert b["negative_directions"] == a["negative_directions"] > 0
        sh.destroy()
        sd.destroy()
        rows.append((od.energy_num, b["negative_directions"]))
    assert all(r[0] == pytest.approx(rows[0][0], rel=1e-12) and r[1] == rows[0][1]
               for r in rows)


def test_disk_loses_stability_where_the_half_does(stroh):
    """The half disk's critical point (its symmetric sector's root) is the disk's: no
    unstable direction just below it, some just above, and there and further up the disk
    counts the half's symmetric plus antisymmetric unstable directions
    (tests/test_disk_slow.py locates the disk's root itself)."""
    from organoid.drivers.radial import RadialProblem, fe_threshold
    from organoid.params import Params
    half, disk = _meshes(stroh.m_cr)
    p = Params(*PARAMS)
    rh, rd = RadialProblem(p, half), RadialProblem(p, disk)
    g_c = fe_threshold(rh, stroh.g_cr, xtol=1e-6).g_cr
    sh, sd = rh.problem.state_stability(), rd.problem.state_stability()
    counts = []
    for g in (g_c * (1 - 1e-4), g_c * (1 + 1e-4), 1.76):
        rh.at(g)
        rd.at(g)
        a, b = sh.at(("h", g)), sd.at(("d", g))
        assert b["negative_directions"] == a["negative_directions"], (g, a, b)
        assert b["negative_directions_antisymmetric"] == "" and b["eigen_check"] == 1
        counts.append((b["negative_directions"], a["negative_directions_antisymmetric"]))
    assert counts[0] == (0, 0) and counts[1][0] >= 1
    assert counts[2][0] >= 2 and counts[2][1] >= 1
    for s_ in (sh, sd):
        s_.destroy()
    rh.destroy()
    rd.destroy()


def test_energy_is_chart_invariant_on_the_seam():
    """The disk's seam cells (mesh coordinates reflected against their true ones) carry the
    energy of their true cells: a non-radial state of the disk, cos(m Theta) shaped, has
    the energy of its mirror-symmetric halves, the mesh cells Theta < pi doing the same as
    the half mesh, and the observables over the full circle are the half's."""
    import dolfinx.fem as fem

    from organoid.fem import compat
    from organoid.fem.mesh import interpolate
    from organoid.fem.problem import OrganoidProblem
    from organoid.params import Params
    half, disk = _meshes(7)
    p, g, m = Params(*PARAMS), 1.7, 7
    energies, observed = [], []
    for om in (half, disk):
        pr = OrganoidProblem(p, om)
        pr.set_radial(g)
        (V, vmap), _ = pr.subspaces()
        f = fem.Function(V)

        def bump(x):
            R, T = x[0], x[1]
            ur = 0.01 * R**2 * np.cos(m * T)
            return np.vstack([ur * np.cos(T), ur * np.sin(T)])
        interpolate(f, bump, om)
        pr.w.x.array[vmap] += f.x.array
        pr.w.x.scatter_forward()
        energies.append(compat.assemble_scalar(compat.form(pr.energy.total), pr.comm))
        observed.append(pr.observables().evaluate(g))
    assert energies[1] == pytest.approx(2 * energies[0], rel=1e-12)
    # the observables of the full circle are the half's: the same ridge and furrow (up to
    # the pattern's symmetry), thicknesses and furrow stretch, the bump's wavenumber
    oh, od = observed
    for k in ("delta_r", "thickness_ridge", "thickness_furrow", "furrow_stretch"):
        assert getattr(od, k) == pytest.approx(getattr(oh, k), rel=1e-9), k
    assert od.m_dominant == oh.m_dominant == m
    for k in ("theta_ridge", "theta_furrow"):
        assert math.cos(m * getattr(od, k)) == pytest.approx(math.cos(m * getattr(oh, k)))
    assert math.isnan(od.contact_gap) and od.self_contact == oh.self_contact == 0


def test_rigid_rotation_is_pinned():
    """Unloaded (g = 1, w = 0) the disk's Hessian on the incompressible subspace is
    positive definite with its pin; without it the rigid rotation about the centre
    (alpha_k = 0: no springs hold it) is its lowest mode, u = e_z x X, with an eigenvalue
    far below the next one's and the pinned lowest."""
    import dolfinx.fem as fem
    import ufl

    from organoid.fem import compat
    from organoid.fem.energy import reference_coordinates, reference_map
    from organoid.fem.problem import OrganoidProblem, mass_form
    from organoid.numerics.stability import Stability
    from organoid.params import Params
    _, disk = _meshes(7)
    pr = OrganoidProblem(Params(*PARAMS), disk)
    pr.set_radial(1.0)
    pinned = pr.stability()
    ine = pinned.inertia()
    assert ine.unstable == 0 and ine.zero == 0
    free = Stability(pr.energy.total, pr.w, pr.bcs[:-1], mass_form(pr.W, disk),
                     n_constrained=pr.disc.n_multipliers, nev=2, target=-1e-3)
    spec = free.spectrum(nev=2, target=-1e-3)
    lam, x = free.eigenvectors()[0]
    # a near-zero mode: u = e_z x X is not in the P2 space of the polar map, so its
    # eigenvalue is not 0 but a small fraction of the next (it vanishes under refinement)
    assert 0 < lam < 0.05 * spec.pairs[1].eigenvalue
    assert pinned.spectrum(nev=2).smallest.eigenvalue > 5 * lam
    # the rotation field in W, compared with x in the mass metric
    X = reference_map(reference_coordinates(disk), True)
    (V, vmap), _ = pr.subspaces()
    rot = fem.Function(V)
    rot.interpolate(compat.expression(ufl.as_vector([-X[1], X[0]]), V))
    r = fem.Function(pr.W)
    r.x.array[vmap] = rot.x.array
    y = x.duplicate()
    free.M.mult(x, y)
    z = x.duplicate()
    free.M.mult(r.vector, z)
    cos = abs(r.vector.dot(y)) / np.sqrt(x.dot(y) * r.vector.dot(z))
    assert cos > 0.999
    for v in (x, y, z):
        v.destroy()
    for st in (pinned, free):
        st.destroy()



def test_the_phase_load_is_held_on_the_disk_only_and_where_there_is_a_pattern():
    """problem.phase_load (the arclength's phase condition): None on the half disk (its
    axis fixes the phase); on the disk the load (psi, v) of the pattern's rotation, 0 on
    the Dirichlet rows, and far smaller at a radial state (psi = 0 in the continuum; the
    polar map's P2 interpolation leaves it small) than with a pattern."""
    from organoid.fem.problem import OrganoidProblem
    from organoid.params import Params
    half, disk = _meshes(7)
    ph = OrganoidProblem(Params(*PARAMS), half)
    ph.set_radial(1.5)
    assert ph.phase_load() is None
    pr = OrganoidProblem(Params(*PARAMS), disk)
    pr.set_radial(1.5)
    at_radial = pr.phase_load()
    rng = np.random.default_rng(0)
    (V, vmap), _ = pr.subspaces()
    pr.w.x.array[vmap] += 1e-3 * rng.standard_normal(len(vmap))
    pr.w.x.scatter_forward()
    ell = pr.phase_load()
    assert ell is not None and at_radial.norm() < 1e-2 * ell.norm()
    rows = np.concatenate([bc.dof_indices()[0] for bc in pr.bcs])
    n = ell.getLocalSize()
    assert np.all(ell.getArray(readonly=True)[rows[rows < n]] == 0.0)
    ell.destroy()
    at_radial.destroy()
