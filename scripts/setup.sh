#!/usr/bin/env bash
# Idempotent set-up on Debian bookworm: Debian packages, .venv, editable install.
# Fast (a few seconds) when everything is already present.
#   scripts/setup.sh [--workflow]   --workflow: also Snakemake (workflow/Snakefile; about
#                                   2 min of unpacking on a fresh 2-core machine, so not for
#                                   `make demo`)
set -euo pipefail
cd "$(dirname "$0")/.."
WORKFLOW=0
for a in "$@"; do
    case "$a" in
        --workflow) WORKFLOW=1 ;;
        *) echo "setup.sh: unknown option $a" >&2; exit 2 ;;
    esac
done

# libopenblas0-serial: an optimised BLAS/LAPACK behind libblas.so.3 (Debian's alternatives
# pick it over the reference BLAS), which halves MUMPS' numeric factorisations; the serial
# build, so that MPI ranks and test workers do not oversubscribe the cores with threads.
# gmsh (the command) is only "recommended" by python3-gmsh, and we install without
# recommends: list it, since meshes/*.geo are meant to be run with it (and a test does).
PKGS="python3-dolfinx-real python3-petsc4py-real python3-slepc4py-real python3-gmsh gmsh \
python3-numpy python3-scipy python3-matplotlib python3-pytest python3-venv python3-setuptools \
python3-pip python3-hypothesis python3-h5py python3-sphinx python3-myst-parser \
python3-sphinx-gallery python3-pytest-xdist libopenblas0-serial"
if [ "$WORKFLOW" = 1 ]; then PKGS="$PKGS snakemake"; fi

missing=""
for p in $PKGS; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing="$missing $p"
    fi
done
if [ -n "$missing" ]; then
    echo "setup: installing Debian packages:$missing"
    SUDO=""
    if [ "$(id -u)" != "0" ]; then SUDO="sudo"; fi
    $SUDO apt-get update -q
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends $missing
fi

# The venv must come from Debian's interpreter: the dolfinx/petsc4py builds are for it.
if [ ! -x .venv/bin/python ] || ! .venv/bin/python -c "import dolfinx" 2>/dev/null; then
    rm -rf .venv
    /usr/bin/python3 -m venv --system-site-packages .venv
fi
if ! .venv/bin/python -c "import organoid, sys; sys.exit(0 if organoid.__file__.startswith('$(pwd)') else 1)" 2>/dev/null \
   || [ pyproject.toml -nt .venv/.organoid-installed ]; then
    # --no-build-isolation/--no-deps: build with Debian's setuptools, never replace Debian's numpy etc.
    .venv/bin/python -m pip install -q --no-build-isolation --no-deps -e .
    touch .venv/.organoid-installed
fi

# The IPC Toolkit (self-contact, `--contact ipc`): its cp311 manylinux wheel runs on Debian's
# numpy/scipy, so --no-deps (pip must not replace them).  Optional: without it the rest works.
if ! .venv/bin/python -c "import ipctk" 2>/dev/null; then
    .venv/bin/python -m pip install -q --no-deps "ipctk==1.6.1" \
        || echo "setup: ipctk not installed: --contact ipc unavailable" >&2
fi
