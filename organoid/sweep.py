"""Resumable parameter sweeps of the critical threshold (``organoid sweep``).

    organoid sweep --over alpha_gamma --from 0 --to 2 --num 100 --alpha-R 0.9 --out curve.csv

(the command line is organoid.commands.sweep).
One CSV row per parameter point: the swept value, alpha_R, alpha_gamma, alpha_k, g_cr, m_cr,
the localisation of the critical mode (surface/interface, see stroh.ModeShape), its surface
ratio, the mode cut-off used, and status (``ok``, or ``no_root`` with the solver's message).
The first line is a comment ``# organoid <version> {json}`` recording the settings and the
command.

The file is a cache: a rerun computes only the points that are not in it yet (matched on
the parameter triple within a relative tolerance), and every row is appended whole and
fsync'ed as soon as it is computed, so an interrupted sweep (or a full disk) loses at most
the points in progress; a resume cuts off a partial last row and nothing else.  One run
writes a file at a time (a lock beside it, organoid.paths.lock_output_file).  Cached rows
are checked before they are reused: every row must parse, with finite values in range
(`check_threshold_row`), no point twice, and a few of them are recomputed and compared
(`SPOT_ROWS`); a file that fails is refused as damaged (CacheDamagedError), never served.
Points run in parallel over processes (``jobs``) or over MPI ranks when started under
mpirun; in both cases a single writer (the parent process / rank 0) owns the file.

The caching machinery (``run_cached``) is generic -- any picklable ``compute(point) -> row``
-- so that the paper scripts reuse it for other tables (e.g. alpha_gamma^tr vs alpha_R).
"""
from __future__ import annotations

import contextlib
import csv
import functools
import io
import json
import math
import os
import signal
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import __version__
from .params import ParameterError, Params
from .paths import AppendFile, OutputError, atomic_write, lock_output_file
from .progress import Progress, started_by_launcher
from .signals import Terminated
from .tissue import PAPER_TISSUE, Tissue, check_tissue

SWEEPABLE = ("alpha_R", "alpha_gamma", "alpha_k")
KEYS = ("alpha_R", "alpha_gamma", "alpha_k")
COLUMNS = ("value", "alpha_R", "alpha_gamma", "alpha_k", "g_cr", "m_cr", "localisation",
           "surface_ratio", "m_max", "status", "message")
DEFAULT_TOL = 1e-9
_MAGIC = "# organoid"
_TAG_ROW, _TAG_DONE = 11, 12


class CacheMismatchError(ValueError):
    """An existing output file was written with different settings or columns."""


class CacheDamagedError(CacheMismatchError):
    """A cached row does not parse, is out of range, repeats a point, or differs from its
    recomputation: the file is not served."""


# cached rows recomputed and compared on a resume: the last one and one at random
SPOT_ROWS = 2
SPOT_RTOL = 1e-7


@dataclass(frozen=True)
class CacheResult:
    """Rows of the requested points (in the order of the points; several rows per point if
    compute returns a list), how many points were computed now, and how many failed."""
    rows: list
    computed: int
    failed: int
    path: Path


# ----------------------------------------------------------------------------------------
# The per-point computation
# ----------------------------------------------------------------------------------------
def threshold_row(point, m_max=None, g_max=4.0, tissue: Tissue = PAPER_TISSUE) -> dict:
    """g_cr, m_cr and the localisation of the critical mode at point = (aR, ag, ak).
    A point without a root below g_max is a result (status no_root), not an error.
    tissue: organoid.tissue.Tissue (default the paper's)."""
    from .stroh import NoRootError, critical_mode, critical_threshold

    aR, ag, ak = (float(x) for x in point)
    row = {"alpha_R": aR, "alpha_gamma": ag, "alpha_k": ak}
    try:
        th = critical_threshold(aR, ag, ak, m_max=m_max, g_max=g_max, tissue=tissue)
    except NoRootError as e:
        return {**row, "g_cr": "", "m_cr": "", "localisation": "", "surface_ratio": "",
                "m_max": "", "status": "no_root", "message": str(e)}
    mode = critical_mode(th)
    msg = ""
    if th.no_root:
        # harmless for g_cr (those modes need g > g_max) but worth seeing in the data
        msg = f"no root below g={th.g_max:g} for {len(th.no_root)} mode(s): " + \
              " ".join(map(str, th.no_root[:10])) + (" ..." if len(th.no_root) > 10 else "")
    return {**row, "g_cr": th.g_cr, "m_cr": th.m_cr, "localisation": mode.localisation,
            "surface_ratio": mode.surface_ratio, "m_max": th.m_max, "status": "ok",
            "message": msg}


def _number(raw, name, integer=False):
    """The finite number in raw[name], or a reason why it is not one (str)."""
    text = raw.get(name)
    try:
        v = int(text) if integer else float(text)
    except (TypeError, ValueError):
        return f"{name} = {text!r} is not {'an integer' if integer else 'a number'}"
    if not math.isfinite(v):
        return f"{name} = {text!r} is not finite"
    return v


def check_threshold_row(raw: dict, over: str | None = None, g_max: float = 4.0):
    """Why the cached threshold row (raw strings) cannot be reused, or None: the parameters
    finite and valid (and `value` equal to the swept one), status ok or no_root, and for
    ok a finite g_cr in (1, g_max], m_cr >= 2 (<= its m_max), and the localisation that its
    surface ratio (>= 0) gives.  Used by sweeps and, with its own columns, by the phase map."""
    vals = {}
    for name in KEYS:
        v = _number(raw, name)
        if isinstance(v, str):
            return v
        vals[name] = v
    try:
        Params(vals["alpha_R"], vals["alpha_gamma"], vals["alpha_k"])
    except ParameterError as e:
        return str(e)
    if over is not None:
        v = _number(raw, "value")
        if isinstance(v, str):
            return v
        if v != vals[over]:
            return f"value = {v!r} is not its {over} = {vals[over]!r}"
    status = raw.get("status")
    if status == "no_root":
        return None if raw.get("g_cr", "") == "" else "a no_root row with a g_cr"
    if status != "ok":
        return f"status = {status!r} is not ok or no_root"
    g = _number(raw, "g_cr")
    if isinstance(g, str):
        return g
    if not 1 < g <= g_max * (1 + 1e-12):
        return f"g_cr = {g!r} is not in (1, g_max = {g_max:g}]"
    m = _number(raw, "m_cr", integer=True)
    if isinstance(m, str):
        return m
    if m < 2:
        return f"m_cr = {m} is not >= 2"
    if "m_max" in raw:
        mm = _number(raw, "m_max", integer=True)
        if isinstance(mm, str) or mm < m:
            return f"m_max = {raw.get('m_max')!r} is not an integer >= m_cr"
    loc_col = "localisation" if "localisation" in raw else "regime"
    if raw.get(loc_col) not in ("surface", "interface"):
        return f"{loc_col} = {raw.get(loc_col)!r} is not surface or interface"
    try:
        r = float(raw.get("surface_ratio"))
    except (TypeError, ValueError):
        return f"surface_ratio = {raw.get('surface_ratio')!r} is not a number"
    if not r >= 0:  # inf: no interface amplitude at all
        return f"surface_ratio = {r!r} is not >= 0"
    if ("interface" if r < 0.5 else "surface") != raw.get(loc_col):
        return f"{loc_col} = {raw.get(loc_col)!r} does not match surface_ratio = {r!r}"
    return None


def same_threshold(raw: dict, fresh: dict, rtol: float = SPOT_RTOL):
    """Why the cached row (raw strings) differs from its recomputation, or None."""
    if raw.get("status") != fresh.get("status"):
        return f"status {raw.get('status')!r}, recomputed {fresh.get('status')!r}"
    if fresh.get("status") != "ok":
        return None
    g, g_new = float(raw["g_cr"]), float(fresh["g_cr"])
    if int(raw["m_cr"]) != int(fresh["m_cr"]) or abs(g - g_new) > rtol * g_new:
        return (f"g_cr = {g!r}, m_cr = {raw['m_cr']}; recomputed g_cr = {g_new!r}, m_cr = "
                f"{fresh['m_cr']}")
    return None


def _spot_sweep_row(raw, compute):
    point = tuple(float(raw[k]) for k in KEYS)
    return same_threshold(raw, compute(point))


def _sweep_row(point, over, m_max, g_max, tissue: Tissue = PAPER_TISSUE):
    # module-level (picklable); looks threshold_row up at call time so tests can wrap it
    row = threshold_row(point, m_max=m_max, g_max=g_max, tissue=tissue)
    return {"value": row[over], **row}


# ----------------------------------------------------------------------------------------
# CSV cache
# ----------------------------------------------------------------------------------------
def _parse(text):
    if text is None or text == "":
        return None
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def _fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))  # round-trips exactly, so cached keys match exactly
    return str(v)


def read_table(path) -> tuple[dict | None, list[str] | None, list[dict]]:
    """(meta, columns, rows) of a cache file; rows are dicts of raw strings.  Rows cut short
    by an interrupted write are dropped."""
    path = Path(path)
    if not path.exists() or path.stat().st_size == 0:
        return None, None, []
    meta, body = None, []
    with open(path, newline="") as f:
        for line in f:
            if not line.endswith("\n"):
                break  # a row cut off by a crash or a full disk (cut off again on resume)
            if line.startswith("#"):
                if meta is None and line.startswith(_MAGIC) and "{" in line:
                    try:
                        meta = json.loads(line[line.index("{"):])
                    except json.JSONDecodeError:
                        pass
                continue
            body.append(line)
    if not body:
        return meta, None, []
    reader = csv.reader(io.StringIO("".join(body)))
    columns = next(reader)
    rows = [dict(zip(columns, r)) for r in reader if len(r) == len(columns)]
    return meta, columns, rows


def parse_rows(rows) -> list[dict]:
    """Raw-string rows -> ints/floats/str (empty -> None)."""
    return [{k: _parse(v) for k, v in r.items()} for r in rows]


def _key_array(rows, keys) -> np.ndarray:
    out = np.full((len(rows), len(keys)), np.nan)
    for i, r in enumerate(rows):
        for j, k in enumerate(keys):
            try:
                out[i, j] = float(r[k])
            except (KeyError, TypeError, ValueError):
                pass
    return out


def _matches(K: np.ndarray, point, tol) -> np.ndarray:
    p = np.asarray(point, float)
    if K.size == 0:
        return np.zeros(0, bool)
    return np.all(np.abs(K - p) <= tol * np.maximum(1.0, np.abs(p)), axis=1)


def model_settings(tissue: Tissue = PAPER_TISSUE) -> dict:
    """The tissue model as recorded in a cache's settings: {"material": {...}, "growth":
    {...}} (Tissue.as_dict)."""
    return check_tissue(tissue).as_dict()


def _legacy_settings(old: dict, settings: dict) -> dict:
    """Settings of a file written before the tissue model (or a phase map's geometry) was
    recorded: it was the paper's model and the disk, so a missing material/growth is
    neo-Hookean/isotropic and a missing geometry the disk (such files resume for those and
    are refused for any other)."""
    missing = [k for k in ("material", "growth", "geometry") if k in settings and k not in old]
    if not missing:
        return old
    paper = {**model_settings(), "geometry": "disk"}
    return {**old, **{k: paper[k] for k in missing}}


def _check_compatible(path, meta, columns, settings, want_columns):
    if meta is None:
        raise CacheMismatchError(f"{path} exists but is not an organoid cache file "
                                 f"(no '{_MAGIC} {{...}}' header); choose another output")
    old = _legacy_settings(meta.get("settings", {}), settings)
    if old != settings:
        diff = {k: (old.get(k), settings.get(k)) for k in set(old) | set(settings)
                if old.get(k) != settings.get(k)}
        raise CacheMismatchError(
            f"{path} was written with different settings "
            + ", ".join(f"{k}={a!r} (now {b!r})" for k, (a, b) in sorted(diff.items()))
            + "; choose another output file or delete it")
    if columns is not None and list(columns) != list(want_columns):
        raise CacheMismatchError(f"{path} has columns {columns}, expected {list(want_columns)}")


class _Writer:
    """Appends rows to the cache file, each written whole and fsync'ed (AppendFile); on a
    resume a partial last row is cut off first."""

    def __init__(self, path: Path, columns, meta: dict, new: bool):
        self.path, self.columns = path, list(columns)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.f = AppendFile(path, fresh=new)
        if new:
            self.f.write(f"{_MAGIC} {__version__} {json.dumps(meta, sort_keys=True)}\n"
                         + _csv_line(self.columns))

    def write(self, rows):
        text = "".join(_csv_line([_fmt(row.get(c)) for c in self.columns]) for row in rows)
        if text:
            self.f.write(text)

    def close(self):
        self.f.close()


def _csv_line(values) -> str:
    buf = io.StringIO()
    csv.writer(buf).writerow(values)
    return buf.getvalue()


def _as_rows(result) -> list[dict]:
    return list(result) if isinstance(result, (list, tuple)) else [result]


def _rewrite_sorted(path: Path, keys):
    """Sort the finished file by its keys (rows arrive in completion order); atomic."""
    with open(path, newline="") as f:
        lines = f.readlines()
    comments = [ln for ln in lines if ln.startswith("#")]
    body = [ln for ln in lines if not ln.startswith("#")]
    if not body:
        return
    reader = csv.reader(io.StringIO("".join(body)))
    columns = next(reader)
    rows = [r for r in reader if len(r) == len(columns)]
    idx = [columns.index(k) for k in keys]

    def sort_key(r):
        return tuple(float(r[i]) if _parse(r[i]) is not None else math.inf for i in idx)

    rows.sort(key=sort_key)  # stable: multi-row results keep their order
    with atomic_write(path) as tmp:
        with open(tmp, "w", newline="") as f:
            f.writelines(comments)
            w = csv.writer(f)
            w.writerow(columns)
            w.writerows(rows)


# ----------------------------------------------------------------------------------------
# Execution: serial, process pool, MPI
# ----------------------------------------------------------------------------------------
def mpi_comm():
    """COMM_WORLD if started under an MPI launcher with more than one rank, else None.
    mpi4py is imported only under a launcher (importing it initialises MPI)."""
    if not started_by_launcher():
        return None
    try:
        from mpi4py import MPI
    except ImportError:
        return None
    comm = MPI.COMM_WORLD
    return comm if comm.Get_size() > 1 else None


def _die_with_parent(parent_pid: int) -> None:
    """Pool worker initializer: the kernel sends SIGTERM to this worker when its parent
    dies (even by SIGKILL; Linux prctl PR_SET_PDEATHSIG), and Ctrl-C at the terminal, which
    reaches the whole process group, is left to the parent (which shuts the pool down)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            libc = ctypes.CDLL(None, use_errno=True)
            PR_SET_PDEATHSIG = 1
            libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)


def _stop_pool(ex: ProcessPoolExecutor) -> None:
    """Cancel the queued points and end the workers now (interrupt/termination: a running
    point is lost anyway, its row is not written)."""
    procs = list((getattr(ex, "_processes", None) or {}).values())
    ex.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        try:
            proc.terminate()
        except (OSError, ValueError, AttributeError):
            pass
    for proc in procs:
        try:
            proc.join(timeout=5)
        except (OSError, ValueError, AttributeError, AssertionError):
            pass


@contextlib.contextmanager
def _terminate_as_exception():
    """SIGTERM raises Terminated in the parent while the pool runs (unless a Python handler
    is installed already, e.g. organoid.cli's), so that the pool is shut down cleanly."""
    import threading
    if (threading.current_thread() is not threading.main_thread()
            or callable(signal.getsignal(signal.SIGTERM))):
        yield
        return

    def handler(signum, frame):
        raise Terminated(signum)

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _run_local(missing, compute, jobs):
    """Yield (point, result) as points complete."""
    if jobs <= 1 or len(missing) <= 1:
        for p in missing:
            yield p, compute(p)
        return
    with _terminate_as_exception():
        ex = ProcessPoolExecutor(max_workers=min(jobs, len(missing)),
                                 initializer=_die_with_parent, initargs=(os.getpid(),))
        try:
            futures = {ex.submit(compute, p): p for p in missing}
            for fut in as_completed(futures):
                yield futures[fut], fut.result()
        except BaseException:
            _stop_pool(ex)  # Ctrl-C/SIGTERM/error: do not wait for the queued points
            raise
        else:
            ex.shutdown(wait=True)
        finally:
            ex.shutdown(wait=False, cancel_futures=True)  # the generator was closed early


def _check_nested(path, K: np.ndarray, points, keys, tol):
    """The points already in the file and the requested ones are one grid and a refinement
    (or a part) of it: every old point is requested, or every requested point is there.
    Otherwise the file would hold two curves under one header."""
    if K.size == 0 or not points:
        return
    have = [_matches(K, p, tol).any() for p in points]
    if all(have):
        return  # the request is (part of) what the file has
    P = np.asarray(points, float)
    if all(_matches(P, k, tol).any() for k in K):
        return  # the request refines/extends the file's points (or resumes them)
    varying = [j for j in range(len(keys)) if np.ptp(K[:, j]) > 0 or np.ptp(P[:, j]) > 0]
    j = varying[0] if varying else 0

    def describe(a):
        return f"{len(a)} values of {keys[j]} in [{np.min(a[:, j]):g}, {np.max(a[:, j]):g}]"

    raise CacheMismatchError(
        f"{path} holds another grid ({describe(K)}; now {describe(P)}, "
        f"{len(points) - sum(have)} of them not in the file): a rerun may only resume, "
        f"refine or take part of the file's grid; choose another output file or delete it")


def _check_cached(path, raw, keys, check=None, unique=None, spot=None, points=(), tol=0.0):
    """CacheDamagedError unless every row passes check(row) (a reason or None), no two rows
    share the `unique` columns, and spot(row) (a reason or None: the row recomputed) passes
    for SPOT_ROWS of the cached rows of the requested points."""
    def where(i, r):
        return f"{path}: data row {i + 1} (" + ", ".join(f"{k}={r.get(k)}" for k in keys) + ")"

    if check is not None:
        for i, r in enumerate(raw):
            why = check(r)
            if why:
                raise CacheDamagedError(f"{where(i, r)}: {why}; the file is damaged: delete "
                                        f"that row (it is recomputed) or the file")
    if unique is not None:
        seen = {}
        for i, r in enumerate(raw):
            k = tuple(_parse(r.get(c)) for c in unique)
            if k in seen:
                raise CacheDamagedError(f"{where(i, r)} repeats data row {seen[k] + 1} (two "
                                        f"runs wrote the file?); delete one of them or the "
                                        f"file")
            seen[k] = i
    if spot is None or not raw:
        return
    K = _key_array(raw, keys)
    wanted = np.zeros(len(raw), bool)
    for p in points:
        wanted |= _matches(K, p, tol)
    cand = [i for i in np.nonzero(wanted)[0] if raw[i].get("status") == "ok"]
    if not cand:
        return
    picks = [cand[-1]]
    if len(cand) > 1:
        picks.append(int(np.random.default_rng().choice(cand[:-1])))
    for i in picks[:SPOT_ROWS]:
        why = spot(raw[i])
        if why:
            raise CacheDamagedError(f"{where(i, raw[i])}: {why} (recomputed as a spot check);"
                                    f" the file is damaged or was written by another version:"
                                    f" delete it or choose another output")


def _prepare(path, points, keys, columns, settings, tol, sources=(), nested=False,
             check=None, unique=None, spot=None):
    """Points still to compute, whether the file is new, and rows found in `sources`
    (other caches with the same settings and columns) for points missing from `path`.
    nested: refuse a file whose points and the requested ones are not nested grids.
    check, unique, spot: see _check_cached (the file's rows; a source's rows are checked
    too)."""
    meta, cols, raw = read_table(path)
    if meta is not None or raw or cols is not None:
        _check_compatible(path, meta, cols, settings, columns)
    _check_cached(path, raw, keys, check, unique, spot, points, tol)
    K = _key_array(raw, keys)
    if nested:
        _check_nested(path, K, points, keys, tol)
    missing = [p for p in points if not _matches(K, p, tol).any()]
    seeded = []
    for src in sources:
        if not missing or Path(src).resolve() == Path(path).resolve():
            continue
        s_meta, s_cols, s_raw = read_table(src)
        try:
            _check_compatible(src, s_meta, s_cols, settings, columns)
            _check_cached(src, s_raw, keys, check, unique)
        except CacheMismatchError:
            continue  # a source is only an optimisation; never mix settings or damage
        SK = _key_array(s_raw, keys)
        still = []
        for p in missing:
            hit = _matches(SK, p, tol)
            if hit.any():
                seeded.extend(r for r, h in zip(s_raw, hit) if h)
            else:
                still.append(p)
        missing = still
    return missing, meta is None and cols is None, seeded


def _collect(path, points, keys, tol, computed):
    _, _, raw = read_table(path)
    K = _key_array(raw, keys)
    rows = []
    for p in points:
        rows.extend(r for r, hit in zip(raw, _matches(K, p, tol)) if hit)
    rows = parse_rows(rows)
    failed = sum(1 for r in rows if r.get("status") not in (None, "ok"))
    return CacheResult(rows=rows, computed=computed, failed=failed, path=Path(path))


def run_cached(path, points, compute, columns, keys, settings: dict, jobs: int = 1,
               label: str = "", progress: bool | None = None, tol: float = DEFAULT_TOL,
               info: dict | None = None, comm="auto", sources=(),
               nested: bool = False, check=None, unique=None, spot=None) -> CacheResult:
    """Compute `compute(point)` for each point not yet in the CSV at `path` and append it.

    points: tuples of floats aligned with `keys` (columns of the rows compute returns).
    compute: picklable callable returning a row dict or a list of row dicts.
    settings: what the numbers depend on besides the keys; a file with other settings is
    refused (CacheMismatchError) rather than silently mixed.
    info: extra metadata for the header (command, fixed parameters).
    comm: an mpi4py communicator, None for no MPI, or "auto" (mpi_comm()).
    sources: other cache files whose rows (same settings and columns) are copied for
    points missing here instead of being recomputed.
    nested: the points are a grid (one curve): an existing file must hold the same grid, a
    part of it or a grid it refines, else CacheMismatchError (no second curve appended).
    check(raw_row) -> reason or None, unique (columns no two rows share), spot(raw_row) ->
    reason or None (the row recomputed): the validation of cached rows (_check_cached);
    a file that fails is refused with CacheDamagedError.
    The file is locked while this runs (organoid.paths.lock_output_file: ParameterError if
    another run holds it).
    """
    path = Path(path)
    points = [tuple(float(x) for x in p) for p in points]
    if jobs < 1:
        raise ParameterError(f"jobs must be >= 1, got {jobs}")
    meta = {"settings": settings, "version": __version__, "keys": list(keys),
            "created": time.strftime("%Y-%m-%dT%H:%M:%S"), **(info or {})}
    if comm == "auto":
        comm = mpi_comm()
    if comm is not None:
        return _run_mpi(comm, path, points, compute, columns, keys, settings, meta, label,
                        progress, tol, sources, nested, (check, unique, spot))
    lock_output_file(path)
    missing, new, seeded = _prepare(path, points, keys, columns, settings, tol, sources,
                                    nested, check, unique, spot)
    if missing or seeded:
        writer = _Writer(path, columns, meta, new)
        writer.write(seeded)
        try:
            with Progress(len(missing), label, force=progress) as bar:
                for _, result in _run_local(missing, compute, jobs):
                    rows = _as_rows(result)
                    writer.write(rows)
                    bar.update(**_postfix(rows))
        finally:
            writer.close()
        _rewrite_sorted(path, keys)
    return _collect(path, points, keys, tol, len(missing))


def _postfix(rows):
    r = rows[-1] if rows else {}
    out = {}
    for k in ("g_cr", "m_cr"):
        if isinstance(r.get(k), (int, float, np.floating, np.integer)):
            out[k] = r[k]
    return out


def _run_mpi(comm, path, points, compute, columns, keys, settings, meta, label, progress,
             tol, sources, nested=False, checks=(None, None, None)):
    """Round-robin over ranks; rank 0 also computes and is the only writer.  Each worker
    sends a row message per point and a final done message (with its error, if any), so
    rank 0 knows when everything has arrived even if a worker fails."""
    rank, size = comm.Get_rank(), comm.Get_size()
    plan = None
    if rank == 0:
        try:
            lock_output_file(path)
            plan = ("ok",) + _prepare(path, points, keys, columns, settings, tol, sources,
                                      nested, *checks)
        except Exception as e:  # noqa: BLE001 - re-raised on every rank below
            plan = ("error", e)
    plan = comm.bcast(plan, root=0)
    if plan[0] == "error":
        raise plan[1]
    _, missing, new, seeded = plan
    mine = missing[rank::size]
    if rank != 0:
        err = None
        try:
            for p in mine:
                comm.send((p, compute(p)), dest=0, tag=_TAG_ROW)
        except Exception as e:  # noqa: BLE001 - reported to rank 0, which raises it
            err = f"rank {rank}: {type(e).__name__}: {e}"
        comm.send(err, dest=0, tag=_TAG_DONE)
        status = comm.bcast(None, root=0)
    else:
        from mpi4py import MPI

        errors = []
        failed_write = []   # the first OSError of the writer: the others' rows still drain
        writer = None

        def put(rows):
            if failed_write:
                return
            try:
                writer.write(rows)
            except OSError as e:
                failed_write.append(e)

        try:
            writer = _Writer(path, columns, meta, new) if (missing or seeded) else None
        except OSError as e:
            failed_write.append(e)
        if seeded and writer is not None:
            put(seeded)
        try:
            with Progress(len(missing), label, force=progress) as bar:
                def drain(block):
                    st = MPI.Status()
                    while True:
                        if not block and not comm.iprobe(source=MPI.ANY_SOURCE,
                                                         tag=MPI.ANY_TAG, status=st):
                            return
                        msg = comm.recv(source=MPI.ANY_SOURCE, tag=MPI.ANY_TAG, status=st)
                        if st.Get_tag() == _TAG_DONE:
                            drain.done += 1
                            if msg:
                                errors.append(msg)
                        else:
                            rows = _as_rows(msg[1])
                            put(rows)
                            bar.update(**_postfix(rows))
                        if block:
                            return

                drain.done = 0
                try:
                    for p in mine:
                        if failed_write:
                            break  # nothing more can be saved: let the others finish
                        rows = _as_rows(compute(p))
                        put(rows)
                        bar.update(**_postfix(rows))
                        drain(block=False)
                except Exception as e:  # noqa: BLE001 - keep receiving the others' rows
                    errors.append(f"rank 0: {type(e).__name__}: {e}")
                while drain.done < size - 1:
                    drain(block=True)
        finally:
            if writer is not None:
                writer.close()
        if (missing or seeded) and not failed_write:
            try:
                _rewrite_sorted(path, keys)
            except OSError as e:
                failed_write.append(e)
        w = failed_write[0] if failed_write else None
        status = (errors, None if w is None else (w.errno, w.strerror, w.filename))
        comm.bcast(status, root=0)
    errors, write_error = status
    if write_error is not None:
        raise OutputError(*write_error)
    if errors:
        raise RuntimeError("sweep failed on some ranks (rows computed so far are saved): "
                           + "; ".join(errors))
    result = _collect(path, points, keys, tol, len(missing)) if rank == 0 else None
    return comm.bcast(result, root=0)


# ----------------------------------------------------------------------------------------
# Library entry points
# ----------------------------------------------------------------------------------------
def sweep_settings(over, m_max=None, g_max=4.0, fixed: dict | None = None,
                   tissue: Tissue = PAPER_TISSUE) -> dict:
    """What a sweep's rows depend on besides the points; `fixed` (the parameters held
    fixed along a curve) is part of it, so that a file never mixes two curves, and so is
    the tissue model (a file without it counts as the paper's model)."""
    out = {"kind": "threshold-sweep", "over": over,
           "m_max": None if m_max is None else int(m_max), "g_max": float(g_max),
           **model_settings(tissue)}
    if fixed is not None:
        out["fixed"] = {k: float(v) for k, v in sorted(fixed.items())}
    return out


def sweep_points(points, over, out, jobs=1, m_max=None, g_max=4.0, progress=None,
                 tol=DEFAULT_TOL, info=None, comm="auto", sources=(), fixed=None,
                 nested=False, tissue: Tissue = PAPER_TISSUE) -> CacheResult:
    """Threshold rows at arbitrary (alpha_R, alpha_gamma, alpha_k) points (validated);
    `over` names the parameter reported in the `value` column.  fixed, nested: see
    sweep_settings and run_cached (set by `sweep`, whose points are one curve).
    tissue: organoid.tissue.Tissue (default the paper's); picklable (frozen dataclasses) for
    the process pool."""
    if over not in SWEEPABLE:
        raise ParameterError(f"cannot sweep over {over!r}; choose one of {', '.join(SWEEPABLE)}")
    if m_max is not None and int(m_max) < 2:
        raise ParameterError(f"m_max must be >= 2, got {m_max}")
    if not g_max > 1:
        raise ParameterError(f"g_max must be > 1, got {g_max}")
    pts = []
    for p in points:
        pr = Params(*p)
        pts.append((pr.alpha_R, pr.alpha_gamma, pr.alpha_k))
    check_tissue(tissue)
    compute = functools.partial(_sweep_row, over=over, m_max=m_max, g_max=float(g_max),
                                tissue=tissue)
    return run_cached(out, pts, compute, COLUMNS, KEYS,
                      sweep_settings(over, m_max, g_max, fixed=fixed, tissue=tissue),
                      jobs=jobs,
                      label=f"sweep {over}", progress=progress, tol=tol, info=info,
                      comm=comm, sources=sources, nested=nested,
                      check=functools.partial(check_threshold_row, over=over,
                                              g_max=float(g_max)),
                      unique=KEYS, spot=functools.partial(_spot_sweep_row, compute=compute))


def sweep(over, values, alpha_R=None, alpha_gamma=0.0, alpha_k=0.0, *, out, jobs=1,
          m_max=None, g_max=4.0, progress=None, tol=DEFAULT_TOL, info=None,
          comm="auto", sources=(), tissue: Tissue = PAPER_TISSUE) -> CacheResult:
    """g_cr, m_cr along `values` of the parameter `over`, the others fixed.

    The fixed value of the swept parameter is ignored.  Returns the rows of the requested
    points in order (cached ones included); see run_cached for the caching rules.  The
    fixed parameters are part of the file's settings and its values of `over` must be
    nested with `values` (resume, refine or take part of the grid): a file holding another
    curve is refused with CacheMismatchError."""
    if over not in SWEEPABLE:
        raise ParameterError(f"cannot sweep over {over!r}; choose one of {', '.join(SWEEPABLE)}")
    values = np.atleast_1d(np.asarray(values, float))
    if values.size < 1:
        raise ParameterError("a sweep needs at least one value")
    fixed = {"alpha_R": alpha_R, "alpha_gamma": alpha_gamma, "alpha_k": alpha_k}
    for k, v in fixed.items():
        if k != over and v is None:
            raise ParameterError(f"{k} must be given when sweeping over {over}")
    points = []
    for v in values:
        p = {**fixed, over: float(v)}
        points.append((p["alpha_R"], p["alpha_gamma"], p["alpha_k"]))
    held = {k: float(v) for k, v in fixed.items() if k != over}
    info = {"fixed": held, **(info or {})}
    return sweep_points(points, over, out, jobs=jobs, m_max=m_max, g_max=g_max,
                        progress=progress, tol=tol, info=info, comm=comm, sources=sources,
                        fixed=held, nested=True, tissue=tissue)
