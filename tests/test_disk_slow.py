"""The full computational disk against the half disk, the long checks (slow): the disk's
radial critical point located on its own, --switch on the disk, and the inertia along a
switched branch of the half carried onto the disk by reflection, at (alpha_R,
alpha_gamma) = (0.9, 0), coarse.
Reference values are computed here (the half disk's sectors, organoid.stroh, the package's
FE threshold tolerance)."""
import math

import pytest

from test_disk import COMPARED, PARAMS, _meshes

pytestmark = [pytest.mark.fem, pytest.mark.slow]


@pytest.fixture(scope="module")
def stroh():
    from organoid.stroh import critical_threshold
    return critical_threshold(*PARAMS)


def test_critical_point_is_the_half_disks(stroh):
    """The disk's radial critical point (root of its smallest Hessian eigenvalue) is the
    lower of the half disk's two sector roots (symmetric: cos(m Theta); antisymmetric:
    sin(m Theta), with the rotation pin the disk has too), of the same wavenumber, and
    within the package's tolerance of the Stroh threshold."""
    from organoid.drivers.radial import FE_THRESHOLD_TOL, RadialProblem, fe_threshold
    from organoid.params import Params
    half, disk = _meshes(stroh.m_cr)
    p = Params(*PARAMS)
    rh, ra, rd = RadialProblem(p, half), RadialProblem(p, half), RadialProblem(p, disk)
    # the antisymmetric sector's root: the same radial path, the other sector's Hessian
    ra.stability.destroy()
    ra.stability = ra.problem.stability(nev=ra.nev, target=-1e-2, eps_tol=1e-10,
                                        label=lambda: ra.g, sector="antisymmetric")
    xtol = 1e-7
    roots = {name: fe_threshold(r, stroh.g_cr, xtol=xtol)
             for name, r in (("symmetric", rh), ("antisymmetric", ra), ("disk", rd))}
    low = min(roots["symmetric"].g_cr, roots["antisymmetric"].g_cr)
    assert roots["disk"].g_cr == pytest.approx(low, abs=4 * xtol), roots
    assert {t.m_cr for t in roots.values()} == {stroh.m_cr}
    assert abs(roots["disk"].g_cr / stroh.g_cr - 1) <= FE_THRESHOLD_TOL
    for r in (rh, ra, rd):
        r.destroy()


@pytest.fixture(scope="module")
def switched_half(tmp_path_factory):
    """A short switched arclength branch on the half disk with its states saved."""
    from organoid.drivers.config import (ContinuationConfig, MeshConfig, OutputConfig,
                                         PostbuckleConfig)
    from organoid.drivers.postbuckle import postbuckle
    from organoid.params import Params
    from organoid.fem import compat
    out = compat.MPI.COMM_WORLD.bcast(tmp_path_factory.mktemp("half"), root=0)
    cfg = PostbuckleConfig(params=Params(*PARAMS), g_max=2.2,
                           mesh=MeshConfig(resolution="coarse"),
                           continuation=ContinuationConfig(method="arclength", switch=True,
                                                           max_steps=9),
                           output=OutputConfig(out=out, progress=False, xdmf_every=-1,
                                               save_states=True))
    run = postbuckle(cfg)
    return run, out


def test_inertia_on_the_disk_is_both_half_sectors(switched_half):
    """At states of the switched branch carried onto the disk by reflection: the disk's
    energy is twice the half's, its observables are the half's, its unstable count is the
    half's symmetric plus antisymmetric one, and where the half finds the pattern's
    rotation among the negative antisymmetric eigenvalues the disk finds it in its one
    sector and excludes it likewise (neutral_directions)."""
    from organoid.drivers.states import load_reflected_state, state_path
    from organoid.fem.observables import theta_span
    from organoid.fem.problem import OrganoidProblem, PhaseMode
    from organoid.params import Params
    run, out = switched_half
    rows = [{**o.as_dict(), **st} for o, st in zip(run.observables, run.stability)]
    assert len(rows) >= 8 and rows[-1]["neutral_directions"] == 1
    _, disk = _meshes(run.info["mesh"]["resolve_mode"])
    assert theta_span(disk) == pytest.approx(2 * math.pi)
    pd = OrganoidProblem(Params(*PARAMS), disk)
    ss = pd.state_stability()
    for k in (2, len(rows) - 1):
        row = rows[k]
        load_reflected_state(pd.w, state_path(out, k))
        pd.set_g(row["g"])
        obs = pd.observables().evaluate(row["g"])
        assert obs.energy_num == pytest.approx(2 * row["energy_num"], rel=1e-10)
        for name in COMPARED:
            assert getattr(obs, name) == pytest.approx(row[name], rel=1e-8, abs=1e-12), name
        d = ss.at(k)
        assert d["negative_directions"] == row["negative_directions"], (k, row, d)
        assert d["neutral_directions"] == row["neutral_directions"]
        assert d["eigen_check"] == 1
        if row["neutral_directions"]:
            # the excluded direction is the rotation: an eigenvector of the disk aligned
            # with it, with a negative eigenvalue
            st = ss.st
            aligned = []
            for lam, x in st.eigenvectors():
                aligned.append((lam, ss.phase.alignment(st, x)))
                x.destroy()
            assert any(lam < 0 and a >= PhaseMode.ALIGNED for lam, a in aligned), aligned
            assert d["stable"] == int(d["negative_directions"] == 0)
            view = ss.descent_stability()
            assert view.inertia().unstable == st.inertia().unstable - 1
    ss.destroy()




def test_switch_on_the_disk_follows_the_half_branch(switched_half):
    """--switch on the full disk: the FE critical point is the half's, the switched branch
    starts along the cos(m Theta) mode (symmetric about the axis: twice the half's energy
    at the critical state), and its first states lie on the half's branch (g against
    delta_r, interpolated between the half's states), stable, of the half's wavenumber."""
    import numpy as np

    from organoid.drivers.config import ContinuationConfig, MeshConfig, OutputConfig, \
        PostbuckleConfig
    from organoid.drivers.postbuckle import postbuckle
    from organoid.params import Params
    half, _ = switched_half
    cfg = PostbuckleConfig(params=Params(*PARAMS), g_max=2.2,
                           mesh=MeshConfig(resolution="coarse", domain="disk"),
                           continuation=ContinuationConfig(method="arclength", switch=True,
                                                           max_steps=4),
                           output=OutputConfig(progress=False, xdmf_every=-1))
    disk = postbuckle(cfg)
    assert disk.info["mesh"]["domain"] == "disk"
    h0, d0 = half.observables[0], disk.observables[0]
    assert d0.g == pytest.approx(h0.g, rel=1e-9)
    assert d0.energy_num == pytest.approx(2 * h0.energy_num, rel=1e-9)
    # g - g_c ~ delta_r^2 on the branch: the half's g interpolated in delta_r
    dr_h = np.array([o.delta_r for o in half.observables[1:]])
    g_h = np.array([o.g for o in half.observables[1:]])
    assert np.all(np.diff(dr_h) > 0)
    m = half.threshold.m_cr
    for o, st in zip(disk.observables[1:], disk.stability[1:]):
        assert o.m_dominant == m
        assert dr_h[0] <= o.delta_r <= dr_h[-1]
        assert abs(o.g - np.interp(o.delta_r, dr_h, g_h)) <= 2e-2 * (o.g - h0.g)
        # the eigenpairs are solved where needed (organoid.fem.problem.EIGENPAIRS): where
        # they are, they agree with the inertia
        assert st["negative_directions"] == 0
        assert st["eigen_check"] == 1 or not st["eigen_solved"]
    assert any(st["eigen_solved"] for st in disk.stability[1:])


def test_relax_from_a_half_state_on_the_disk(switched_half, tmp_path):
    """relax --from a half-disk run --domain disk: the saved state reflected onto the full
    disk is the half's equilibrium there (twice its energy); the descent, blind to the
    pattern's rotation, ends at once on a stable state with the half's sulci around the
    circle, as the same relaxation on the half disk does."""
    from organoid.drivers.config import OutputConfig
    from organoid.drivers.relax import RelaxConfig, relax
    from organoid.params import Params
    from organoid.fem import compat
    tmp_path = compat.MPI.COMM_WORLD.bcast(tmp_path, root=0)
    half, out = switched_half
    k = len(half.observables) - 1
    g = half.observables[k].g
    finals = {}
    for domain in ("half", "disk"):
        cfg = RelaxConfig(params=Params(*PARAMS), g=g, start="from", source=out, row=k,
                          to_domain=domain, output=OutputConfig(out=tmp_path / domain,
                                                                progress=False,
                                                                xdmf_every=-1))
        run = relax(cfg)
        assert run.ok and run.branch.status == "completed"
        finals[domain] = run.info["final"]
        assert run.info["start"].get("reflected") == ("half -> disk" if domain == "disk"
                                                       else None)
    h, d = finals["half"], finals["disk"]
    assert d["stable"] and h["stable"]
    assert d["energy"] == pytest.approx(2 * h["energy"], rel=1e-9)
    assert d["delta_r"] == pytest.approx(h["delta_r"], rel=1e-6)
    assert d["sulci"] == h["sulci"] == half.threshold.m_cr
