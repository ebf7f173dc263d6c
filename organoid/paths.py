"""Output locations and how they are written: checked before any work, owned by one run at
a time, and never left half written.

    check_output_file(path, suffix=".msh", option="--out")   # a file we may create/replace
    check_output_dir(path, option="--out")                   # a directory we may write into
    claim_output_dir(path, kind, overwrite=False)             # lock it, refuse another run's
    lock_output_file(path)                                    # one writer of an appended CSV
    with atomic_write(path) as tmp: ...                       # tmp renamed onto path at the end

A bad ``--out`` costs nothing and gives one clear sentence (organoid.params.ParameterError,
exit 2) instead of a traceback after the run.  The ``*_collective`` variants decide on rank
0 of an MPI communicator (the rank that writes) and broadcast the verdict, so that every
rank raises alike and none waits for the others.  Nothing here imports mpi4py: the
communicator is passed in (None: serial).

Locks.  A lock is a file created exclusively (O_EXCL) holding the owner's pid and host:
``DIR/.organoid.lock`` for a run directory, ``.NAME.lock`` beside an appended file.  A
second run on the same output exits 2 naming the owner; a lock whose owner is gone (same
host, no such process) is taken over.  Locks are re-entrant within a process and released
by `release_locks` (organoid.cli.main) or at exit.

Run directories.  `claim_output_dir` refuses a directory that holds another run's files
unless the caller resumes that run (same kind) or passes overwrite=True, which empties it;
a directory holding files no organoid run writes is never emptied.

Write errors (a full disk, a vanished directory) are `OutputError`s: an OSError whose
message names the file (`describe_os_error`), one line on stderr and exit 1 in organoid.cli.
"""
from __future__ import annotations

import atexit
import contextlib
import errno
import json
import os
import shutil
import socket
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


def create_output_dir(path, option: str = "--out", replace=()) -> Path:
    """check_output_dir, create the directory and take its lock (re-entrant: a directory
    this process claimed already stays its own).  `replace`: glob patterns of files of an
    earlier run of the same kind that the new run would not overwrite (e.g. the event
    shapes), removed so that none of them lies beside the new run's.  Returns the Path."""
    p = check_output_dir(path, option)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ParameterError(f"{option}: cannot create {os.fspath(path)!r}: "
                             f"{e.strerror or e}") from None
    acquire_lock(p / LOCK_NAME, what=str(p), option=option)
    for pattern in replace:
        for f in p.glob(pattern):
            if f.is_file():
                f.unlink()
    return p


# ---- locks ------------------------------------------------------------------------------
LOCK_NAME = ".organoid.lock"
_held: dict = {}   # lock path -> pid of the process that took it


def _owner(lock: Path) -> dict:
    """{"pid": int, "host": str} of a lock file ({} if unreadable)."""
    try:
        d = json.loads(lock.read_text())
        return {"pid": int(d["pid"]), "host": str(d["host"])}
    except (OSError, ValueError, KeyError, TypeError):
        return {}


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by another user
        return True
    return True


def acquire_lock(lock, what: str | None = None, option: str = "--out") -> Path:
    """Create the lock file `lock` for this process (ParameterError naming the owner if
    another live process holds it).  Returns its path."""
    lock = Path(lock).absolute()
    if _held.get(lock) == os.getpid():
        return lock
    what = what or str(lock.parent)
    host = socket.gethostname()
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            owner = _owner(lock)
            stale = owner and owner["host"] == host and not _alive(owner["pid"])
            if stale or (owner.get("pid") == os.getpid() and owner.get("host") == host):
                with contextlib.suppress(FileNotFoundError):
                    lock.unlink()
                continue
            who = (f"pid {owner['pid']} on {owner['host']}" if owner
                   else "a run whose lock cannot be read")
            raise ParameterError(f"{option}: {what!r} is in use by another organoid run ("
                                 f"{who}; lock {str(lock)!r}); wait for it to finish, choose "
                                 f"another output, or delete the lock if that run is dead")
        except OSError as e:
            raise ParameterError(f"{option}: cannot lock {what!r}: {e.strerror or e}") \
                from None
        try:
            os.write(fd, (json.dumps({"pid": os.getpid(), "host": host}) + "\n").encode())
        except OSError as e:
            os.close(fd)
            with contextlib.suppress(OSError):
                lock.unlink()
            raise OutputError(e.errno, e.strerror, str(lock)) from None
        os.close(fd)
        _held[lock] = os.getpid()
        return lock
    raise ParameterError(f"{option}: cannot lock {what!r}: {str(lock)!r} keeps reappearing")


def lock_output_file(path, option: str = "--out") -> Path:
    """The lock of an appended output file: ``.NAME.lock`` in its directory (created)."""
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ParameterError(f"{option}: cannot create {str(parent)!r}: {e.strerror or e}") \
            from None
    return acquire_lock(parent / f".{path.name}.lock", what=str(path), option=option)


def release_locks() -> None:
    """Remove the lock files this process holds (a forked worker leaves its parent's)."""
    for lock, pid in list(_held.items()):
        if pid != os.getpid():
            continue
        _held.pop(lock, None)
        if _owner(lock).get("pid") == pid:
            with contextlib.suppress(OSError):
                lock.unlink()


atexit.register(release_locks)


# ---- run directories --------------------------------------------------------------------
# The files that mark a directory as an organoid run's, by kind of run (postbuckle: the
# finite-element runs, postbuckle and relax), and what the messages call them
RUN_MARKERS = {"postbuckle": ("run.json", "observables.csv", "adapt.json"),
               "map": ("phasemap.json", "phasemap.csv", "phasemap_transition.csv"),
               "demo": ("thresholds.json", "thresholds.csv")}
RUN_NAMES = {"postbuckle": "a postbuckle/relax run", "map": "a phase map",
             "demo": "a demo's files"}


def run_kind(d: Path) -> str | None:
    """The kind of organoid run whose files the directory holds (None: none)."""
    for kind, names in RUN_MARKERS.items():
        if any((d / n).exists() for n in names):
            return kind
    return None


def claim_output_dir(path, kind: str, option: str = "--out", overwrite: bool = False,
                     resume: bool = False, create: bool = True) -> Path:
    """Create and lock the run directory `path` for a run of `kind` (a RUN_MARKERS key).
    A non-empty directory is refused unless it holds a run of the same kind and `resume`
    (the caller checks that it is the same run), or `overwrite`, which empties it -- only
    if it holds an organoid run: a directory of other files is never emptied.
    create=False: a directory that does not exist yet is left to the run to create (and
    lock, create_output_dir), e.g. after its inputs have been read."""
    if not create and not Path(path).exists():
        return check_output_dir(path, option)
    p = create_output_dir(path, option)
    entries = [e for e in p.iterdir() if e.name != LOCK_NAME]
    if not entries:
        return p
    found = run_kind(p)
    if resume and found == kind:
        return p
    if found is None:
        raise ParameterError(f"{option}: {str(p)!r} is not empty and holds no organoid run "
                             f"({entries[0].name}, ...); choose a new or empty directory")
    if not overwrite:
        what = RUN_NAMES[found]
        raise ParameterError(f"{option}: {str(p)!r} holds {what} already; give --overwrite "
                             f"to replace it, or choose another directory")
    for e in entries:
        try:
            if e.is_dir() and not e.is_symlink():
                shutil.rmtree(e)
            else:
                e.unlink()
        except OSError as err:
            raise ParameterError(f"{option}: cannot clear {str(e)!r}: "
                                 f"{err.strerror or err}") from None
    return p


# ---- writing ----------------------------------------------------------------------------
class OutputError(OSError):
    """A file that could not be written (OSError with the file name)."""


def describe_os_error(e: OSError) -> str:
    """One line: which file, and what went wrong ("cannot write 'x': No space left on
    device")."""
    name = e.filename if e.filename is not None else getattr(e, "filename2", None)
    why = e.strerror or str(e) or type(e).__name__
    if name is None:
        return f"cannot write the output: {why}"
    return f"cannot write {os.fspath(name)!r}: {why}"


def disk_full(directory) -> bool:
    """Less than 1 MiB free where `directory` lives (a writer that failed without saying
    why, as gmsh and HDF5 do, most likely ran out of room)."""
    try:
        st = os.statvfs(directory)
    except OSError:
        return False
    return st.f_bavail * st.f_frsize < (1 << 20)


def as_output_error(e: OSError, path) -> OutputError:
    """`e` as an OutputError naming `path` (unless it names a file already)."""
    if isinstance(e, OutputError) and e.filename is not None:
        return e
    return OutputError(e.errno or errno.EIO, e.strerror or str(e),
                       os.fspath(e.filename if e.filename is not None else path))


def _tmp_name(path: Path) -> Path:
    # hidden, unique to the process, and with the file's suffix (gmsh and matplotlib choose
    # the format by it)
    return path.with_name(f".{path.name}.{os.getpid()}.tmp{path.suffix}")


@contextlib.contextmanager
def atomic_write(path):
    """Yield a temporary path beside `path` to write; on success it is fsync'ed and renamed
    onto `path` (a reader sees the old file or the new one, never half of one); on any
    error it is removed and an OSError raised as OutputError naming `path`."""
    path = Path(path)
    tmp = _tmp_name(path)
    try:
        yield tmp
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except BaseException as e:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if isinstance(e, OSError):
            raise as_output_error(e, path) from None
        raise


def check_complete(tmp, last_line_start: bytes, path=None) -> None:
    """OutputError naming `path` (default tmp) unless the file `tmp` exists and its last
    line starts with `last_line_start`: for writers that report no error when the disk
    fills up (gmsh)."""
    tmp = Path(tmp)
    try:
        with open(tmp, "rb") as f:
            f.seek(0, os.SEEK_END)
            f.seek(max(0, f.tell() - 4096))
            lines = f.read().rstrip(b"\n").rsplit(b"\n", 1)
    except OSError as e:
        raise as_output_error(e, path or tmp) from None
    if lines and lines[-1].startswith(last_line_start):
        return
    if disk_full(tmp.parent):
        raise OutputError(errno.ENOSPC, os.strerror(errno.ENOSPC), os.fspath(path or tmp))
    raise OutputError(errno.EIO, "the file was written incompletely", os.fspath(path or tmp))


def cut_partial_row(path) -> int:
    """Truncate `path` after its last newline (a row cut off by a crash or a full disk);
    returns the number of bytes removed.  Only the last row is touched."""
    path = Path(path)
    with open(path, "rb+") as f:
        size = f.seek(0, os.SEEK_END)
        if size == 0:
            return 0
        pos = size
        while pos > 0:
            step = min(4096, pos)
            f.seek(pos - step)
            chunk = f.read(step)
            k = chunk.rfind(b"\n")
            if k >= 0:
                keep = pos - step + k + 1
                break
            pos -= step
        else:
            keep = 0
        if keep < size:
            f.truncate(keep)
            f.flush()
            os.fsync(f.fileno())
        return size - keep


class AppendFile:
    """A text file appended to a whole row at a time: each row goes to the file in one
    os.write (no buffer to flush later) and is fsync'ed; a row that cannot be written
    completely is cut off again, so that the file always ends with a complete row, and the
    error is raised as OutputError naming the file.  fresh: start an empty file; else
    resume the existing one after cutting off a partial last row (cut_partial_row)."""

    def __init__(self, path, fresh: bool = True):
        self.path = Path(path)
        try:
            if not fresh and self.path.exists():
                cut_partial_row(self.path)
            flags = os.O_WRONLY | os.O_CREAT | os.O_APPEND | (os.O_TRUNC if fresh else 0)
            self.fd = os.open(self.path, flags, 0o644)
            self.end = os.lseek(self.fd, 0, os.SEEK_END)
        except OSError as e:
            raise as_output_error(e, self.path) from None

    def write(self, text: str) -> None:
        if self.fd is None:
            raise ValueError(f"{self.path} is closed")
        data = text.encode()
        try:
            done = 0
            while done < len(data):
                done += os.write(self.fd, data[done:])
            os.fsync(self.fd)
        except OSError as e:
            with contextlib.suppress(OSError):
                os.ftruncate(self.fd, self.end)
            raise as_output_error(e, self.path) from None
        self.end += len(data)

    def close(self) -> None:
        if self.fd is not None:
            fd, self.fd = self.fd, None
            os.close(fd)


def write_text_atomic(path, text: str) -> Path:
    """Write `text` to `path` atomically (atomic_write)."""
    with atomic_write(path) as tmp:
        with open(tmp, "w", newline="") as f:
            f.write(text)
    return Path(path)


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
           "check_output_dir_collective", "collective", "claim_output_dir", "run_kind",
           "acquire_lock", "lock_output_file", "release_locks", "LOCK_NAME", "RUN_MARKERS",
           "OutputError", "describe_os_error", "as_output_error", "atomic_write", "disk_full",
           "write_text_atomic", "check_complete", "AppendFile",
           "cut_partial_row"]
