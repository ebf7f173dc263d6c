"""Full-disk stability on the half domain: the antisymmetric sector (organoid.fem.spaces,
sector="antisymmetric") next to the symmetric one, on the coarse meshes.

At a state symmetric about the axis the full-disk Hessian is the direct sum of the two
sectors.  On the radial path (alpha_R, alpha_gamma) = (0.9, 0) the modes cos(m Theta)
(symmetric) and sin(m Theta) (antisymmetric) are degenerate for m >= 2, so every unstable
mode counts twice on the full disk; the full physical disk (mesh kind "disk", no symmetry
conditions) gives the same counts.  Reference values are computed here (Stroh thresholds,
the symmetric sector's own spectrum, the disk mesh)."""
import numpy as np
import pytest

pytestmark = pytest.mark.fem

PARAMS = (0.9, 0.0)          # Stroh m_cr = 7, g_cr = 1.745


@pytest.fixture(scope="module")
def radial():
    from organoid.drivers.radial import RadialProblem
    from organoid.fem.mesh import build_mesh
    from organoid.params import Params
    from organoid.stroh import critical_threshold
    th = critical_threshold(*PARAMS)
    om = build_mesh(PARAMS[0], "coarse", "polar", resolve_mode=th.m_cr)
    rp = RadialProblem(Params(*PARAMS), om)
    ss = rp.problem.state_stability(nev=8)
    yield rp, ss, th
    ss.destroy()
    rp.destroy()


def test_antisymmetric_conditions():
    """u_x = 0 on the symmetry lines, u_y free there (but at the one rotation pin), u = 0 at
    the centre; the continuous pressure of th vanishes on the axis."""
    import dolfinx.fem as fem

    from organoid.fem.mesh import build_mesh
    from organoid.fem.spaces import discretise
    om = build_mesh(0.9, "coarse", "polar")
    for element in ("cr", "th"):
        sym = discretise(om, element)
        anti = sym.with_sector("antisymmetric")
        assert anti.W is sym.W and anti.sector == "antisymmetric"
        w = fem.Function(sym.W)
        w.x.array[:] = 1.0
        fem.set_bc(w.vector, anti.bcs)
        w.x.scatter_forward()
        V, vmap = sym.W.sub(0).collapse()
        xyz = V.tabulate_dof_coordinates()
        u = w.x.array[vmap].reshape(-1, 2)
        axis = (np.isclose(xyz[:, 1], 0) | np.isclose(xyz[:, 1], np.pi)) & (xyz[:, 0] > 1e-9)
        centre = np.isclose(xyz[:, 0], 0)
        assert np.all(u[axis, 0] == 0)
        # the pin: u_y free elsewhere on the axis (one node over all ranks; owned dofs only)
        n_owned = V.dofmap.index_map.size_local
        owned = np.arange(len(u)) < n_owned
        pinned = int(np.sum((u[:, 1] == 0) & axis & owned))
        assert om.mesh.comm.allreduce(pinned) == 1
        assert np.all(u[centre] == 0)
        if element == "th":
            assert anti.n_pressure_fixed > 0 and sym.n_pressure_fixed == 0
            Q, qmap = sym.W.sub(1).collapse()
            qx = Q.tabulate_dof_coordinates()
            on = np.isclose(qx[:, 1], 0) | np.isclose(qx[:, 1], np.pi) | np.isclose(qx[:, 0], 0)
            assert np.all(w.x.array[qmap][on] == 0)
            assert anti.n_pressure_fixed == om.mesh.comm.allreduce(
                int(np.sum(on[:Q.dofmap.index_map.size_local])))
        else:
            assert anti.n_pressure_fixed == 0


def test_unloaded_antisymmetric_sector_is_stable_for_every_element():
    """At g = 1 both sectors are positive definite on ker B: the rotation is pinned and the
    pressure count (with the odd pressure's fixed dofs) is right (Haynsworth)."""
    from organoid.drivers.radial import RadialProblem
    from organoid.fem.mesh import build_mesh
    from organoid.params import Params
    om = build_mesh(0.9, "coarse", "polar")
    for element in ("cr", "th"):
        rp = RadialProblem(Params(*PARAMS), om, element)
        ss = rp.problem.state_stability()
        rp.at(1.0)
        for _, st in ss.sectors():
            ine = st.inertia()
            assert ine.zero == 0 and ine.unstable == 0
            assert ine.negative == st.n_constrained
        ss.destroy()
        rp.destroy()


def test_sectors_are_degenerate_on_the_radial_path(radial):
    """Above the threshold the unstable modes of the two sectors pair up, m by m: the same
    wavenumbers, eigenvalues equal to 2e-3 (the rotation pin in the lumen shifts the
    eigenvalues a little, most for low m, but not their signs), the full-disk count twice the
    half-disk count, the most negative eigenvalue found (eigen_check)."""
    rp, ss, th = radial
    rp.at(1.2)
    d = ss.at(("r", 1.2))
    assert d["negative_directions"] == 0 and d["stable"] == 1 and d["eigen_check"] == 1
    g = 1.76
    rp.at(g)
    d = ss.at(("r", g))
    n_anti = d["negative_directions_antisymmetric"]
    assert n_anti >= 3
    assert d["negative_directions"] == 2 * n_anti
    assert d["stable"] == 0 and d["eigen_check"] == 1 and d["lambda_min"] < 0
    spec = {name: st.spectrum(nev=n_anti + 4) for name, st in ss.sectors()}
    neg = {name: {p.m: p.eigenvalue for p in sp.pairs if p.eigenvalue < 0}
           for name, sp in spec.items()}
    assert set(neg["symmetric"]) == set(neg["antisymmetric"])
    assert len(neg["symmetric"]) == n_anti
    assert th.m_cr in neg["symmetric"]
    for m, lam in neg["symmetric"].items():
        assert neg["antisymmetric"][m] == pytest.approx(lam, rel=5e-3, abs=2e-3), (m, neg)
    assert d["lambda_min"] == pytest.approx(min(neg["symmetric"].values()), rel=1e-3)


def test_half_domain_counts_match_the_full_disk(radial):
    """Symmetric + antisymmetric counts on the half polar mesh against the full physical
    disk (no symmetry conditions) at states between the coarse thresholds."""
    from organoid.drivers.radial import RadialProblem
    from organoid.fem.mesh import build_mesh
    from organoid.params import Params
    rp, ss, _ = radial
    disk = RadialProblem(Params(*PARAMS), build_mesh(PARAMS[0], "coarse", "disk"))
    dss = disk.problem.state_stability()
    assert dss.anti is None
    counts = []
    for g in (1.5, 1.76, 1.81):
        rp.at(g)
        disk.at(g)
        half, full = ss.at(("h", g)), dss.at(("d", g))
        counts.append((half["negative_directions"], full["negative_directions"]))
        assert full["negative_directions_antisymmetric"] == ""
    assert counts[0] == (0, 0)
    assert all(h == f for h, f in counts), counts
    assert counts[2][0] > counts[1][0] > 0
    dss.destroy()
    disk.destroy()
