"""Shared test set-up: quiet FFCx logging, a clean PETSc options database per test, and a
JIT wait long enough for the parallel (pytest-xdist) serial tier."""
import logging

import pytest

# FFCx lets one process compile a form that several need at once (the others wait for it in
# the shared cache, ~/.cache/fenics), but a waiting process gives up after DOLFINx's JIT
# "timeout", 10 s by default: less than a large form can take on a loaded 2-core machine
# when two test workers reach it together.
JIT_WAIT_S = 120


logging.getLogger("ffcx").setLevel(logging.WARNING)
logging.getLogger("UFL").setLevel(logging.WARNING)
logging.getLogger().setLevel(logging.WARNING)


@pytest.fixture(autouse=True)
def clean_petsc_options():
    """Clear the PETSc options database after each test so that no option leaks."""
    yield
    try:
        from petsc4py import PETSc
    except ImportError:
        return
    opts = PETSc.Options()
    for key in list(opts.getAll()):
        opts.delValue(key)


def pytest_collection_modifyitems(config, items):
    """Skip DOLFINx tests cleanly when DOLFINx is not importable; set the JIT wait.

    Here, not in pytest_configure: under pytest-xdist only the workers collect, and MPI
    initialised in the controlling process (by importing DOLFINx) would leave its launcher
    variables in the workers' environment, which then count as started by mpirun."""
    try:
        import dolfinx.jit
    except ImportError:
        skip = pytest.mark.skip(reason="DOLFINx not available")
        for item in items:
            if "fem" in item.keywords:
                item.add_marker(skip)
        return
    defaults = dolfinx.jit.DOLFINX_DEFAULT_JIT_PARAMETERS
    value, doc = defaults["timeout"]
    defaults["timeout"] = (max(value, JIT_WAIT_S), doc)
