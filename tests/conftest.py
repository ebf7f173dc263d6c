"""Shared test set-up: quiet FFCx logging, a clean PETSc options database per test."""
import logging

import pytest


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
    """Skip DOLFINx tests cleanly when DOLFINx is not importable."""
    try:
        import dolfinx  # noqa: F401
    except ImportError:
        skip = pytest.mark.skip(reason="DOLFINx not available")
        for item in items:
            if "fem" in item.keywords:
                item.add_marker(skip)
