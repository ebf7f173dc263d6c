"""organoid.fem.mesh: tags, measures, determinism, gmsh sources, input validation.
Coarse meshes only; every check is a global reduction, so the file also runs under
`mpirun -n 2 python -m pytest tests/test_mesh.py`."""
import math
import re
import shutil
import subprocess

import numpy as np
import pytest

pytestmark = [pytest.mark.fem, pytest.mark.mpi]

dolfinx = pytest.importorskip("dolfinx")

from organoid.params import ParameterError  # noqa: E402
from organoid.fem import compat  # noqa: E402
from organoid.fem import mesh as om_mesh  # noqa: E402
from organoid.fem.mesh import (  # noqa: E402
    CENTRE, CORTEX, FREE, INTERFACE, LUMEN, SYM_BOTTOM, SYM_TOP, build_mesh, describe)

ALPHA_R = 0.9
COMM = compat.MPI.COMM_WORLD


def _measure(om, kind, tag):
    import ufl
    data = om.cell_tags if kind == "dx" else om.facet_tags
    m = ufl.Measure(kind, domain=om.mesh, subdomain_data=data)
    one = dolfinx.fem.Constant(om.mesh, compat.PETSc.ScalarType(1.0))
    return compat.assemble_scalar(compat.form(one * m(tag)), om.mesh.comm)


def _length(om, tag):
    # the interface is interior: dS; the other tags are on the boundary: ds
    return _measure(om, "dS" if tag == INTERFACE else "ds", tag)


def _count_facets(om, tag):
    fdim = om.mesh.topology.dim - 1
    owned = om.mesh.topology.index_map(fdim).size_local
    ft = om.facet_tags
    return COMM.allreduce(int(np.sum((ft.values == tag) & (ft.indices < owned))))


def _count_cells(om, tag):
    owned = om.mesh.topology.index_map(om.mesh.topology.dim).size_local
    ct = om.cell_tags
    return COMM.allreduce(int(np.sum((ct.values == tag) & (ct.indices < owned))))


def _tag_set(om):
    return set().union(*COMM.allgather(set(np.unique(om.facet_tags.values).tolist())))


def _global_coordinates(om):
    """All owned geometry nodes, gathered and sorted (partition independent)."""
    g = om.mesh.geometry
    x = g.x[: g.index_map().size_local, :2]
    allx = COMM.gather(x, root=0)
    if COMM.rank != 0:
        return None
    x = np.vstack(allx)
    return x[np.lexsort(x.T[::-1])]


def _chord_deficit(h, radius):
    """Relative length deficit bound of an inscribed polygon whose chords are <= h."""
    phi = 2.0 * math.asin(min(1.0, h / (2.0 * radius)))
    return phi**2 / 24.0


COMPUTATIONAL = ["polar", "polar-right", "gmsh"]


@pytest.mark.parametrize("kind", COMPUTATIONAL)
def test_computational_tags_lengths_areas(kind):
    om = build_mesh(ALPHA_R, "coarse", kind)
    assert om.computational
    assert _tag_set(om) == {CENTRE, SYM_BOTTOM, SYM_TOP, INTERFACE, FREE}
    exact = {CENTRE: math.pi, SYM_BOTTOM: 1.0, SYM_TOP: 1.0, INTERFACE: math.pi, FREE: math.pi}
    for tag, length in exact.items():
        assert _length(om, tag) == pytest.approx(length, rel=1e-12), tag
    assert _measure(om, "dx", LUMEN) == pytest.approx(ALPHA_R * math.pi, rel=1e-12)
    assert _measure(om, "dx", CORTEX) == pytest.approx((1 - ALPHA_R) * math.pi, rel=1e-12)
    # every owned cell carries exactly one region tag
    assert _count_cells(om, LUMEN) + _count_cells(om, CORTEX) == om.stats()["cells"]


@pytest.mark.parametrize("kind", ["polar", "polar-right"])
def test_polar_counts(kind):
    om = build_mesh(ALPHA_R, "coarse", kind)
    res = om_mesh.RESOLUTIONS["coarse"]
    for tag in (CENTRE, INTERFACE, FREE):
        assert _count_facets(om, tag) == res["n_theta"]
    assert _count_facets(om, SYM_BOTTOM) == res["n_lumen"] + res["n_cortex"]
    assert _count_cells(om, CORTEX) == 2 * res["n_theta"] * res["n_cortex"]


def test_gmsh_structured_cortex():
    om = build_mesh(ALPHA_R, "coarse", "gmsh")
    p = om_mesh.GMSH_RESOLUTIONS["coarse"]
    n_cortex = max(1, round((1 - ALPHA_R) / p["h_radial"]))
    assert _count_facets(om, INTERFACE) == p["n_theta"]
    assert _count_facets(om, FREE) == p["n_theta"]
    # transfinite: two triangles per cortex quadrilateral
    assert _count_cells(om, CORTEX) == 2 * p["n_theta"] * n_cortex
    # the lumen is refined towards the interface: its smallest cells are there
    stats = om.stats()
    assert stats["h_min"] < math.pi / p["n_theta"] * 1.5 < stats["h_max"]


@pytest.mark.parametrize("kind,copies", [("halfdisk", 1), ("disk", 2)])
def test_physical_tags_lengths_areas(kind, copies):
    om = build_mesh(ALPHA_R, "coarse", kind)
    assert not om.computational
    expected_tags = {INTERFACE, FREE} | ({SYM_BOTTOM} if kind == "halfdisk" else set())
    assert _tag_set(om) == expected_tags
    h = om.stats()["h_max"]
    # inscribed polygons: shorter than the circles, by at most the chord deficit
    for tag, radius in ((FREE, 1.0), (INTERFACE, ALPHA_R)):
        exact = copies * math.pi * radius
        length = _length(om, tag)
        assert exact * (1 - _chord_deficit(h, radius)) < length < exact, tag
    if kind == "halfdisk":
        assert _length(om, SYM_BOTTOM) == pytest.approx(2.0, rel=1e-12)
    lumen, cortex = _measure(om, "dx", LUMEN), _measure(om, "dx", CORTEX)
    area_lumen = copies * math.pi * ALPHA_R**2 / 2
    area_all = copies * math.pi / 2
    # polygon area deficit ~ 4x the length deficit
    assert area_lumen * (1 - 4 * _chord_deficit(h, ALPHA_R)) < lumen < area_lumen
    assert area_all * (1 - 4 * _chord_deficit(h, 1.0)) < lumen + cortex < area_all
    assert _count_cells(om, LUMEN) + _count_cells(om, CORTEX) == om.stats()["cells"]


@pytest.mark.parametrize("kind", om_mesh.KINDS)
def test_deterministic(kind):
    a = _global_coordinates(build_mesh(ALPHA_R, "coarse", kind))
    b = _global_coordinates(build_mesh(ALPHA_R, "coarse", kind))
    same = COMM.bcast(bool(np.array_equal(a, b)) if COMM.rank == 0 else None, root=0)
    assert same


def test_stats_and_describe():
    om = build_mesh(ALPHA_R, "coarse", "gmsh")
    s = om.stats()
    assert s == om_mesh.mesh_stats(om.mesh)
    assert 0 < s["h_min"] < s["h_max"] < math.pi
    assert s["cells"] == COMM.allreduce(om.mesh.topology.index_map(2).size_local)
    text = describe(om)
    assert str(s["cells"]) in text and "h_min" in text and "h_max" in text


def _geo_constants(kind):
    """name -> default of the DefineConstant block of the kind's .geo source."""
    text = om_mesh.geo_path(kind).read_text()
    return {name: float(value) for name, value in
            re.findall(r"(\w+)\s*=\s*\{\s*([-+0-9.eE]+)\s*,[^}]*Name \"Parameters/\1\"", text)}


@pytest.mark.parametrize("kind", om_mesh.GMSH_KINDS)
def test_geo_defaults_are_default_resolution(kind):
    # `gmsh -2 -setnumber alpha_R 0.9 meshes/<name>.geo` is the "default" mesh, and Python
    # sets every parameter of the .geo (none is left to a stale ONELAB value)
    spec = om_mesh.MeshSpec(0.9, "default", kind)
    assert _geo_constants(kind) == pytest.approx(om_mesh.geo_parameters(spec))


@pytest.mark.skipif(shutil.which("gmsh") is None, reason="gmsh executable not available")
@pytest.mark.parametrize("kind", om_mesh.GMSH_KINDS)
def test_geo_cli_gives_same_mesh(kind, tmp_path_factory):
    tmp = COMM.bcast(str(tmp_path_factory.mktemp("msh")) if COMM.rank == 0 else None, root=0)
    ours = om_mesh.write_msh(ALPHA_R, "coarse", kind, f"{tmp}/python.msh")
    same = None
    if COMM.rank == 0:
        args = ["gmsh", "-2", "-format", "msh41", "-o", f"{tmp}/cli.msh"]
        spec = om_mesh.MeshSpec(ALPHA_R, "coarse", kind)
        for name, value in om_mesh.geo_parameters(spec).items():
            args += ["-setnumber", name, repr(float(value))]
        subprocess.run(args + [str(om_mesh.geo_path(kind))], check=True, capture_output=True)
        same = _msh_body(f"{tmp}/cli.msh") == _msh_body(str(ours))
    assert COMM.bcast(same, root=0)


def _msh_body(path):
    # nodes and elements; the header blocks are equal by construction
    text = open(path).read()
    return text[text.index("$Nodes"):]


@pytest.mark.parametrize("kind", ["polar", "halfdisk"])
def test_write_and_read_msh(kind, tmp_path_factory):
    tmp = COMM.bcast(str(tmp_path_factory.mktemp("msh")) if COMM.rank == 0 else None, root=0)
    path = om_mesh.write_msh(ALPHA_R, "coarse", kind, f"{tmp}/{kind}.msh")
    mesh, cell_tags, facet_tags = om_mesh.read_msh(path)
    built = build_mesh(ALPHA_R, "coarse", kind)
    read = om_mesh.OrganoidMesh(mesh, cell_tags, facet_tags, built.spec, built.computational)
    assert read.stats()["cells"] == built.stats()["cells"]
    assert read.stats()["h_max"] == pytest.approx(built.stats()["h_max"], rel=1e-12)
    assert _tag_set(read) == _tag_set(built)
    for tag in _tag_set(built):
        assert _count_facets(read, tag) == _count_facets(built, tag)
        assert _length(read, tag) == pytest.approx(_length(built, tag), rel=1e-12)
    for tag in (LUMEN, CORTEX):
        assert _measure(read, "dx", tag) == pytest.approx(_measure(built, "dx", tag), rel=1e-12)


def test_caller_gmsh_session_left_intact():
    import gmsh
    gmsh.initialize(readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("caller")
        gmsh.option.setNumber("Mesh.Algorithm", 5)
        gmsh.model.geo.addPoint(0, 0, 0)
        gmsh.model.geo.synchronize()
        build_mesh(ALPHA_R, "coarse", "halfdisk")
        assert gmsh.model.getCurrent() == "caller"
        assert gmsh.model.getEntities() == [(0, 1)]
        assert gmsh.option.getNumber("Mesh.Algorithm") == 5
        assert not [n for n in gmsh.onelab.getNames() if n.startswith("Parameters/")]
    finally:
        gmsh.finalize()
    # and a later call owns (initialises and finalises) its own session
    assert build_mesh(ALPHA_R, "coarse", "halfdisk").stats()["cells"] > 0


@pytest.mark.parametrize("alpha_R", [0.0, 1.0, -0.2, 1.5, float("nan"), "abc"])
def test_bad_alpha_R(alpha_R):
    for kind in ("polar", "gmsh"):
        with pytest.raises(ParameterError, match="alpha_R"):
            build_mesh(alpha_R, "coarse", kind)
    with pytest.raises(ParameterError, match="alpha_R"):
        om_mesh.write_msh(alpha_R, "coarse", "gmsh", "never.msh")


def test_bad_resolution_kind_path():
    with pytest.raises(ParameterError, match="resolution"):
        build_mesh(ALPHA_R, "medium", "gmsh")
    with pytest.raises(ParameterError, match="kind"):
        build_mesh(ALPHA_R, "coarse", "square")
    with pytest.raises(ParameterError, match="kind"):
        om_mesh.write_msh(ALPHA_R, "coarse", "square", "never.msh")
    with pytest.raises(ParameterError, match=".msh"):
        om_mesh.write_msh(ALPHA_R, "coarse", "gmsh", "mesh.vtk")


def test_read_missing_msh_raises_everywhere(tmp_path_factory):
    tmp = COMM.bcast(str(tmp_path_factory.mktemp("msh")) if COMM.rank == 0 else None, root=0)
    with pytest.raises(FileNotFoundError):
        om_mesh.read_msh(f"{tmp}/missing.msh")


def test_theta_cells_resolve_the_requested_mode():
    """resolve_mode raises the circumferential count to >= 8 cells per wavelength (a
    wavelength of cos(m X2) spans 2 pi / m, i.e. 2 n_theta / m cells), never lowers it, and
    makes the count around the circle a multiple of 2 m (an even number of cells per
    wavelength: the alternating diagonals keep the pattern's dihedral symmetry)."""
    from organoid.fem.mesh import CELLS_PER_WAVELENGTH, RESOLUTIONS, theta_cells
    base = RESOLUTIONS["default"]["n_theta"]
    assert theta_cells("default") == base
    assert theta_cells("default", full=True) == 2 * base
    assert theta_cells("default", 6) == base            # 96 = 16 * 6
    assert theta_cells("default", 5) == 100             # the next multiple of 10
    assert theta_cells("coarse", 7) == 42               # was 40: not a multiple of 7
    for m in (2, 5, 7, 30, 53, 54, 101):
        for res in ("coarse", "default", "fine"):
            n = theta_cells(res, m)
            assert n >= RESOLUTIONS[res]["n_theta"]
            assert 2 * n / m >= CELLS_PER_WAVELENGTH and n % m == 0 and n % 2 == 0
            full = theta_cells(res, m, full=True)
            assert full == 2 * n and full % (2 * m) == 0
    with pytest.raises(ParameterError):
        build_mesh(ALPHA_R, "coarse", "polar", resolve_mode=1)


@pytest.mark.fem
def test_resolved_mesh_has_more_theta_cells():
    om = build_mesh(ALPHA_R, "coarse", "polar", resolve_mode=30)
    plain = build_mesh(ALPHA_R, "coarse", "polar")
    assert om.stats()["cells"] > plain.stats()["cells"]
    assert om.spec.resolve_mode == 30
