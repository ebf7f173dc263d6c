"""`--domain half|disk` of `organoid postbuckle` and `organoid relax`: conflicts refused
with one line and exit 2 (before any finite-element work), the domain validated by
MeshConfig and recorded in run.json, a run on the full disk end to end."""
import csv
import json

import numpy as np
import pytest

from _helpers import assert_one_line_naming

from organoid.cli import main

pytestmark = pytest.mark.fem

PB = ["postbuckle", "--alpha-R", "0.9", "--alpha-gamma", "0", "--resolution", "coarse",
      "--no-progress", "--xdmf-every", "-1"]
RELAX = ["relax", "--alpha-R", "0.9", "--alpha-gamma", "0", "--resolution", "coarse",
         "--no-progress", "--xdmf-every", "-1", "--g", "1.8"]


@pytest.fixture
def shared_tmp(tmp_path):
    from organoid.fem import compat
    return compat.MPI.COMM_WORLD.bcast(tmp_path, root=0)


@pytest.mark.parametrize("extra, flag", [
    (["--domain", "disk", "--contact", "symmetry"], "--contact"),
    (["--domain", "disk", "--mesh-kind", "gmsh"], "--domain"),
    (["--domain", "disk", "--mesh-kind", "polar-right"], "--domain"),
    (["--domain", "disk", "--continuation", "arclength", "--refine-furrows", "1"],
     "--refine-furrows"),
    (["--domain", "ring"], "--domain"),
])
def test_postbuckle_domain_conflicts(extra, flag, shared_tmp, capsys):
    rc = main([*PB, "--g-max", "1.5", *extra, "--out", str(shared_tmp / "o")])
    assert_one_line_naming(rc, capsys, flag)
    assert not (shared_tmp / "o").exists()


def test_mesh_config_validates_the_domain():
    from organoid.drivers.config import ConfigError, MeshConfig
    assert MeshConfig().domain == "half"
    assert MeshConfig(domain="disk").domain == "disk"
    for kw in ({"domain": "ring"}, {"domain": "disk", "kind": "gmsh"}):
        with pytest.raises(ConfigError) as e:
            MeshConfig(**kw)
        assert e.value.field == "mesh.domain"
    # the full disk is refined near the surface as the half rectangle and its mirror
    assert MeshConfig(domain="disk", refine_surface=(0.3, 1)).refine_surface == (0.3, 1)


def _fake_source(folder, domain: str, kind: str = "polar"):
    """A run directory that passes relax's parameter and model checks, with one state."""
    from organoid.fem.energy import PAPER_MODEL
    from organoid.params import Params
    folder.mkdir()
    info = {"params": Params(0.9, 0.0).as_dict(), "model": PAPER_MODEL.as_dict(),
            "mesh": {"kind": kind, "resolution": "coarse", "domain": domain},
            "imperfection": {"amplitude": 0.0, "type": "stroh"}, "g_max": 2.0,
            "element": "cr", "continuation_method": "arclength", "switch": True, "dofs": 1}
    (folder / "run.json").write_text(json.dumps(info))
    (folder / "states").mkdir()
    np.save(folder / "states" / "row_00000.npy", np.zeros((1, 1)))
    return folder


@pytest.mark.parametrize("source_domain, kind, extra", [
    ("disk", "polar", ["--domain", "half"]),
    ("half", "gmsh", ["--domain", "disk"]),
])
def test_relax_refuses_a_state_it_cannot_carry(source_domain, kind, extra, shared_tmp,
                                               capsys):
    """A full-disk state is not restricted to the half disk, and only a polar half-disk
    state is carried onto the full disk (by reflection)."""
    from organoid.fem import compat
    src = shared_tmp / "src"
    if compat.MPI.COMM_WORLD.rank == 0:
        _fake_source(src, source_domain, kind)
    compat.MPI.COMM_WORLD.barrier()
    rc = main([*RELAX, "--from", str(src), "--row", "0", *extra,
               "--out", str(shared_tmp / "o")])
    assert_one_line_naming(rc, capsys, "--domain")
    assert not (shared_tmp / "o").exists()


def test_relax_switch_domain_conflict(shared_tmp, capsys):
    rc = main([*RELAX, "--switch", "--domain", "disk", "--mesh-kind", "gmsh",
               "--out", str(shared_tmp / "o")])
    assert_one_line_naming(rc, capsys, "--domain")


def test_postbuckle_on_the_disk_records_its_domain(shared_tmp):
    """A short natural continuation with the Stroh imperfection on the full disk: run.json
    says domain disk, the mesh has 2 x (a multiple of m_cr) cells around the circle, the
    states are stable below the threshold and their pattern is m_cr's; the fields are
    written, and a saved state reads back (drivers.states) as its row."""
    from organoid.stroh import critical_threshold
    out = shared_tmp / "disk"
    rc = main([*PB, "--g-max", "1.25", "--dg-max", "0.125", "--domain", "disk",
               "--xdmf-every", "0", "--save-states", "--out", str(out)])
    assert rc == 0
    info = json.loads((out / "run.json").read_text())
    m = critical_threshold(0.9, 0.0).m_cr
    assert info["mesh"]["domain"] == "disk" and info["mesh"]["resolve_mode"] == m
    with open(out / "observables.csv") as f:
        rows = list(csv.DictReader(f))
    assert float(rows[-1]["g"]) == 1.25 and len(rows) >= 3
    last = rows[-1]
    assert last["stable"] == "1" and last["negative_directions"] == "0"
    assert last["negative_directions_antisymmetric"] == ""
    assert int(last["m_dominant"]) == m
    assert (out / "deformed.xdmf").is_file() and (out / "fields.xdmf").is_file()
    # the saved state of the last row, read back on the disk, is that row's state
    from organoid.drivers.states import load_state, state_path
    from organoid.fem.imperfection import stroh_imperfection
    from organoid.fem.mesh import build_mesh
    from organoid.fem.problem import OrganoidProblem
    from organoid.params import Params
    th = critical_threshold(0.9, 0.0)
    om = build_mesh(0.9, "coarse", "polar", resolve_mode=m, domain="disk")
    imp = stroh_imperfection(om, Params(0.9, 0.0), m, th.g_cr, info["imperfection"]["amplitude"])
    pr = OrganoidProblem(Params(0.9, 0.0), om, imperfection=imp)
    load_state(pr.w, state_path(out, len(rows) - 1))
    pr.set_g(1.25)
    obs = pr.observables().evaluate(1.25)
    assert obs.delta_r == pytest.approx(float(last["delta_r"]), rel=1e-9)
    assert obs.energy_num == pytest.approx(float(last["energy_num"]), rel=1e-9)
