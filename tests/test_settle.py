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
