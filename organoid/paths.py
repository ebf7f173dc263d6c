"""Output locations checked before any work: a bad ``--out`` costs nothing and gives one
clear sentence (organoid.params.ParameterError) instead of a traceback after the run.

    check_output_file(path, suffix=".msh", option="--out")   # a file we may create/replace
    check_output_dir(path, option="--out")                   # a directory we may write into

The ``*_collective`` variants decide on rank 0 of an MPI communicator (the rank that writes)
and broadcast the verdict, so that every rank raises alike and none waits for the others.
Nothing here imports mpi4py: the communicator is passed in (None: serial).
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

from .params import ParameterError


def _existing_parent(path: Path) -> Path:
    """The nearest ancestor of `path` that exists (what a mkdir -p would start from)."""
    p = path.parent
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _probe(d: Path):
    """None if a file can be created (and is removed again) in the existing directory `d`,
    else the reason (os.access says yes to root everywhere, even in /proc)."""
    try:
        fd, name = tempfile.mkstemp(prefix=".organoid-write-test-", dir=d)
        os.close(fd)
        os.unlink(name)
    except OSError as e:
        return e.strerror or str(e)
    return None


def _check_creatable_dir(d: Path, option: str) -> None:
    """`d` exists as a writable directory, or can be created under a writable ancestor."""
    if d.exists():
        if not d.is_dir():
            raise ParameterError(f"{option}: {str(d)!r} is not a directory")
        why = _probe(d)
        if why:
            raise ParameterError(f"{option}: cannot write into {str(d)!r}: {why}")
        return
    base = _existing_parent(d)
    if not base.is_dir():
        raise ParameterError(f"{option}: cannot create {str(d)!r}: {str(base)!r} is not a "
                             f"directory")
    why = _probe(base)
    if why:
        raise ParameterError(f"{option}: cannot create {str(d)!r} in {str(base)!r}: {why}")


def check_output_file(path, suffix: str | None = None, option: str = "--out") -> Path:
    """`path` names a regular file that can be written (created, appended to or replaced),
    ending in `suffix` if given; its missing parent directories can be created.  Returns it
    as a Path.  Nothing is created."""
    text = os.fspath(path)
    if not text:
        raise ParameterError(f"{option}: the output file name is empty")
    p = Path(text)
    if suffix is not None and p.suffix != suffix:
        raise ParameterError(f"{option} must end in {suffix}, got {text!r}")
    if text.endswith(os.sep) or p.is_dir():
        raise ParameterError(f"{option}: {text!r} is a directory, not a file")
    if p.exists():
        if not p.is_file():
            raise ParameterError(f"{option}: {text!r} is not a regular file")
        try:
            with open(p, "a"):  # appending nothing changes nothing
                pass
        except OSError as e:
            raise ParameterError(f"{option}: cannot write {text!r}: {e.strerror or e}") \
                from None
        return p
    parent = p.parent if str(p.parent) else Path(".")
    _check_creatable_dir(parent, option)
    return p


def check_output_dir(path, option: str = "--out") -> Path:
    """`path` is a writable directory or can be created.  Returns it as a Path."""
    text = os.fspath(path)
    if not text:
        raise ParameterError(f"{option}: the output directory name is empty")
    p = Path(text)
    if p.exists() and not p.is_dir():
        raise ParameterError(f"{option}: {text!r} exists and is not a directory")
    _check_creatable_dir(p, option)
    return p


def create_output_dir(path, option: str = "--out") -> Path:
    """check_output_dir, then create the directory.  Returns it as a Path."""
    p = check_output_dir(path, option)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ParameterError(f"{option}: cannot create {os.fspath(path)!r}: "
                             f"{e.strerror or e}") from None
    return p


def collective(comm, check, *args, **kwargs):
    """check(*args, **kwargs) on rank 0 of `comm` (None: here), its ParameterError raised
    on every rank; returns check's result on every rank."""
    if comm is None or comm.Get_size() == 1:
        return check(*args, **kwargs)
    verdict = None
    if comm.Get_rank() == 0:
        try:
            verdict = ("ok", check(*args, **kwargs))
        except ParameterError as e:
            verdict = ("error", str(e))
        except OSError as e:  # e.g. a stale NFS handle: still one sentence, on every rank
            verdict = ("error", f"cannot check the output location: {e}")
    verdict = comm.bcast(verdict, root=0)
    if verdict[0] == "error":
        raise ParameterError(verdict[1])
    return verdict[1]


def check_output_file_collective(path, comm, suffix: str | None = None,
                                 option: str = "--out") -> Path:
    return collective(comm, check_output_file, path, suffix=suffix, option=option)


def check_output_dir_collective(path, comm, option: str = "--out") -> Path:
    return collective(comm, check_output_dir, path, option=option)


__all__ = ["check_output_file", "check_output_dir", "create_output_dir",
           "check_output_file_collective",
           "check_output_dir_collective", "collective"]
