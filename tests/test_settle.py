"""organoid.drivers.landing.settle: a half-disk descent sees the symmetric sector only, so
a state it lands on can be unstable in the antisymmetric one; settle then carries the
state and its mirror image onto the full disk and goes on there.  The plumbing on the
coarse mesh at (0.9, 0), below the Stroh threshold (the radial state is stable, so each
descent ends at its start): the half's row is made to report an antisymmetric unstable
direction, as such a landing does."""
import pytest

pytestmark = [pytest.mark.fem, pytest.mark.mpi]

G = 1.5  # below g_cr = 1.75 of (0.9, 0): the radial state is stable


def _problem(domain):
    from organoid.fem.mesh import build_mesh
    from organoid.fem.problem import OrganoidProblem
    from organoid.params import Params
    from organoid.stroh import critical_threshold
    p = Params(0.9, 0.0)
    om = build_mesh(0.9, "coarse", "polar", resolve_mode=critical_threshold(0.9, 0.0).m_cr,
                    domain=domain)
    from organoid.drivers.landing import polish
    problem = OrganoidProblem(p, om)
    problem.set_radial(G)
    assert polish(problem)  # the discrete equilibrium, where a descent may start
    return problem


def _settle(report_antisymmetric):
    from organoid.drivers.landing import settle
    from organoid.drivers.rows import state_row
    from organoid.numerics.descent import DescentOptions
    half = _problem("half")
    stab = half.state_stability()
    rows, built = [], []

    def monitor_for(prob, st, offset):
        ev = prob.observables()

        def monitor(pt):
            row = state_row(ev.evaluate(G), st.at((pt.index + offset, G)), pt.iterations,
                            pt.wall_time, pt.index + offset)
            if report_antisymmetric and not prob.full_disk:
                row["negative_directions_antisymmetric"] = 1
            rows.append({**row, "energy": pt.data["energy"], "full_disk": prob.full_disk})
        return monitor

    def full_disk():
        disk = _problem("disk")
        built.append(disk)
        return disk, disk.state_stability()
    branch, problem, st, carried = settle(half, stab, DescentOptions(), monitor_for, rows,
                                          full_disk=full_disk)
    return half, stab, branch, problem, st, carried, rows, built


def test_a_landing_unstable_off_the_axis_goes_on_on_the_full_disk():
    half, stab, branch, problem, st, carried, rows, built = _settle(True)
    try:
        assert len(built) == 1 and problem is built[0] and problem.full_disk
        assert branch.status == "completed"
        assert carried["antisymmetric"] == 1
        # the rows go on from the half's last, which is the step carried over; the disk's
        # start, the half's landed state and its mirror image, is not recorded again: twice
        # the energy
        k = carried["step"]
        assert [r["s"] for r in rows] == list(range(len(rows)))
        assert not any(r["full_disk"] for r in rows[:k + 1])
        assert all(r["full_disk"] for r in rows[k + 1:])
        assert carried["energy_half"] == pytest.approx(rows[k]["energy"], rel=1e-14)
        assert branch.points[0].data["energy"] == pytest.approx(2 * carried["energy_half"],
                                                                rel=1e-10)
        assert problem.observables().evaluate(G).delta_r == pytest.approx(
            half.observables().evaluate(G).delta_r, rel=1e-9, abs=1e-12)
        assert problem.g == half.g == G
    finally:
        st.destroy()
        stab.destroy()


def test_a_landing_stable_on_both_sectors_stays_on_the_half_disk():
    half, stab, branch, problem, st, carried, rows, built = _settle(False)
    try:
        assert carried is None and not built and problem is half and st is stab
        assert branch.status == "completed" and rows[-1]["stable"] == 1
        assert not any(r["full_disk"] for r in rows)
    finally:
        stab.destroy()


@pytest.mark.slow
def test_relax_from_a_state_stable_on_the_axis_only_lands_stable_on_the_full_disk(tmp_path):
    """The real case on the coarse mesh at (0.9, 0): the secondary branch past the loss of
    stability of the wrinkle has states stable in the symmetric sector and unstable in the
    antisymmetric one (the committed switch_aR0.9_ag0_coarse, branch 1).  relax --from
    such a state has nothing to do on the half disk; on the full disk, with the contact
    barrier (its furrows close), it lands on a stable state of lower energy."""
    import csv
    import json

    from organoid.cli import main
    from organoid.drivers.config import (ContinuationConfig, MeshConfig, OutputConfig,
                                         PostbuckleConfig, StudyConfig)
    from organoid.drivers.postbuckle import postbuckle
    from organoid.params import Params
    pb = tmp_path / "pb"
    postbuckle(PostbuckleConfig(
        params=Params(0.9, 0.0), g_max=3.0, mesh=MeshConfig(resolution="coarse"),
        continuation=ContinuationConfig(method="arclength", switch=True, fold_return=0.01,
                                        stop_delta_r=0.3, max_steps=400),
        study=StudyConfig(secondary=True),
        output=OutputConfig(out=pb, xdmf_every=-1, progress=False, save_states=True)))
    with open(pb / "observables.csv") as f:
        rows = list(csv.DictReader(f))
    k = next((i for i, r in enumerate(rows) if r["branch"] == "1"
              and int(r["negative_directions_antisymmetric"]) > 0
              and int(r["negative_directions"]) == int(r["negative_directions_antisymmetric"])
              ), None)
    assert k is not None, "no state stable in the symmetric sector only on branch 1"
    out = tmp_path / "relax"
    assert main(["relax", "--alpha-R", "0.9", "--resolution", "coarse", "--no-progress",
                 "--g", repr(float(rows[k]["g"])), "--from", str(pb), "--row", str(k),
                 "--contact", "ipc", "--out", str(out)]) == 0
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "completed"
    assert info["carried"]["antisymmetric"] == int(rows[k]["negative_directions_antisymmetric"])
    assert info["final"]["domain"] == "disk" and info["final"]["stable"] is True
    assert info["final"]["negative_directions"] == 0
    assert (out / "disk" / "fields.xdmf").exists()
    with open(out / "observables.csv") as f:
        steps = list(csv.DictReader(f))
    # the energy never rises; on the full disk it is the whole disk's (twice the half's)
    j = info["carried"]["step"]
    e = [float(r["energy_num"]) * (0.5 if i > j else 1.0) for i, r in enumerate(steps)]
    assert all(b <= a + 1e-12 * abs(a) for a, b in zip(e, e[1:]))
    assert e[-1] < e[j]
