"""The configuration of a post-buckling run (organoid.drivers.config): each group validated
once, when it is made, with the field named; the conflicts refused, not ignored; and the
command line reporting them with the flag's name, before any work."""
import pytest

from _helpers import assert_one_line_naming

from organoid.cli import main
from organoid.progress import launcher_rank

pytestmark = pytest.mark.fem


def _cfg(**groups):
    from organoid.drivers.config import PostbuckleConfig
    from organoid.params import Params
    return PostbuckleConfig(params=Params(0.9, 0.5), g_max=2.2, **groups)


@pytest.mark.parametrize("make, field", [
    (lambda c: c.MeshConfig(resolution="huge"), "mesh.resolution"),
    (lambda c: c.MeshConfig(kind="square"), "mesh.kind"),
    (lambda c: c.MeshConfig(kind="disk", refine_surface=(0.1, 1)), "mesh.refine_surface"),
    (lambda c: c.SolverConfig(element="q2"), "solver.element"),
    (lambda c: c.SolverConfig(petsc_options={"ksp_type": "cg"}), "solver.petsc_options"),
    (lambda c: c.ContinuationConfig(method="newton"), "continuation.method"),
    (lambda c: c.ContinuationConfig(method="arclength", stop_delta_r=-1.0),
     "continuation.stop_delta_r"),
    (lambda c: c.ContinuationConfig(max_steps=10), "continuation.max_steps"),
    (lambda c: c.ContinuationConfig(switch=True), "continuation.switch"),
    (lambda c: c.ContinuationConfig(method="natural", stop_delta_r=0.1),
     "continuation.stop_delta_r"),
    (lambda c: c.StudyConfig(imperfection=-1.0), "study.imperfection"),
    (lambda c: c.StudyConfig(contact="glue"), "study.contact"),
    (lambda c: c.StudyConfig(secondary_stop_delta_r=-1.0), "study.secondary_stop_delta_r"),
    (lambda c: c.OutputConfig(xdmf_every=-2), "output.xdmf_every"),
])
def test_each_group_names_the_bad_field(make, field):
    from organoid.drivers import config as c
    with pytest.raises(c.ConfigError) as e:
        make(c)
    assert e.value.field == field and field.rsplit(".", 1)[-1] in str(e.value)


def test_conflicts_between_groups_are_refused():
    from organoid.drivers import config as c
    arc = c.ContinuationConfig(method="arclength", switch=True)
    for groups, field in [
            ({"continuation": arc, "study": c.StudyConfig(imperfection=1e-5)},
             "study.imperfection"),
            ({"continuation": arc, "study": c.StudyConfig(perturb="eigenvector")},
             "study.perturb"),
            ({"mesh": c.MeshConfig(kind="disk"), "study": c.StudyConfig(contact="symmetry")},
             "study.contact"),
            ({"study": c.StudyConfig(secondary=True)}, "study.secondary"),
            ({"continuation": c.ContinuationConfig(landings=(3.0,))},
             "continuation.landings")]:
        with pytest.raises(c.ConfigError) as e:
            _cfg(**groups)
        assert e.value.field == field


def test_derived_values_say_what_runs():
    """Switching branch runs without imperfection (recorded as 0, not the default); an
    imperfect run gets the default amplitude and the Stroh shape; max_steps defaults."""
    from organoid.drivers import config as c
    sw = _cfg(continuation=c.ContinuationConfig(method="arclength", switch=True))
    assert sw.imperfection == 0.0 and sw.branch_study().max_steps == c.MAX_STEPS
    imp = _cfg()
    assert imp.imperfection == 1e-5 and imp.perturb == "stroh"
    quiet = imp.with_(output={"progress": False})
    assert quiet.output.progress is False and quiet.mesh == imp.mesh


def test_contact_fields_rebuild_the_barrier_parameters():
    """StudyConfig.contact_fields(p) makes a study whose contact_params() is p again (a
    run's barrier carried into another run's study), and no barrier from None."""
    from organoid.drivers.config import StudyConfig
    from organoid.fem.contact import ContactParams
    for p in (ContactParams(), ContactParams(1e-3, 5.0, "clamped", 4)):
        assert StudyConfig(**StudyConfig.contact_fields(p)).contact_params() == p
    assert StudyConfig(**StudyConfig.contact_fields(None)).contact_params() is None


@pytest.mark.parametrize("extra, flag", [
    (["--switch", "--imperfection", "1e-4"], "--imperfection"),
    (["--switch", "--perturb", "eigenvector"], "--perturb"),
    (["--continuation", "natural", "--stop-delta-r", "0.1"], "--stop-delta-r"),
    (["--continuation", "natural", "--max-steps", "10"], "--max-steps"),
    (["--continuation", "natural", "--fold-return", "0.01"], "--fold-return"),
    (["--fold-return", "-1"], "--fold-return"),
    (["--continuation", "natural", "--switch"], "--switch"),
    (["--refine-at", "0.05"], "--refine-at"),
    (["--max-steps", "0"], "--max-steps"),
    (["--xdmf-every", "-3"], "--xdmf-every"),
])
def test_cli_refuses_ignored_or_conflicting_options(extra, flag, tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["postbuckle", "--alpha-R", "0.9", "--g-max", "1.2", "--resolution", "coarse",
               "--out", str(out), *extra])
    assert_one_line_naming(rc, capsys, flag)
    assert not out.exists()


def test_max_steps_without_stability_ends_with_its_status(tmp_path, capsys):
    """A run stopped by --max-steps without stability says so and exits 0, keeping its rows
    (a large imperfection hands over to arclength after the first natural step)."""
    import csv
    import json

    from organoid.fem import compat
    out = compat.MPI.COMM_WORLD.bcast(tmp_path / "run", root=0)
    rc = main(["postbuckle", "--alpha-R", "0.9", "--alpha-gamma", "0.5", "--g-max", "2.2",
               "--resolution", "coarse", "--imperfection", "1e-2", "--max-steps", "2",
               "--no-stability", "--no-progress", "--xdmf-every", "-1", "--out", str(out)])
    cap = capsys.readouterr()
    assert rc == 0 and ("status max_steps" in cap.out or launcher_rank() != 0), cap
    compat.MPI.COMM_WORLD.barrier()
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "max_steps" and info["max_steps"] == 2
    with open(out / "observables.csv") as f:
        assert len(list(csv.DictReader(f))) == info["steps"] + 1
