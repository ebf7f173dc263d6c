"""The answer past the threshold, computed from the run files of paper/run_beyond.py and
paper/run_adapt.py: paper/figures/findings.json, the text generated from it (the docs page
docs/results/answer.md and the README's summary, blocks written by paper/update_readme.py)
and its figures (findings_bifurcation, findings_map, findings_convergence).

    python paper/findings.py                      # findings.json and the figures
    python paper/findings.py --runs DIR --out F   # from the run directories in DIR
    python paper/findings.py --no-figures

Per case (one run directory: alpha_R, alpha_gamma, mesh, material) findings.json has the
Koiter type, the FE critical point, the stable segments of every branch on the full disk
(both symmetry sectors of the half disk), the events, the state after the snap and the
hysteresis, each number with the rows of observables.csv (0-based data rows) or the entry
of run.json it comes from.  Event hygiene:

* a case whose run failed, is missing or whose first computed state is already unstable
  is reported with that status and gives no finding;
* a run whose rows lack the antisymmetric sector's count is half-disk-only: its stable
  segments are those of the symmetric sector alone (`stable_ranges_symmetric_sector`), a
  necessary condition, and its full-disk `stable_ranges` stay empty;
* an event crossing that was interpolated (not located by bisection) says so.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
FIG = HERE / "figures"
RUNS_REL = "paper/figures/beyond"
OUT = FIG / "findings.json"

sys.path.insert(0, str(HERE))
import run_beyond  # noqa: E402  (plain Python: the case lists)

# The case sets whose runs the answer reads, in the order of the page.
SETS = ("paper", "grid", "gaps", "stiffening", "presets")
ANTI = "negative_directions_antisymmetric"
LANDED = (2, 3)  # the branches of the landed state after the snap (drivers.snap)
# statuses of a case; only "ok" is a finding
OK, HALF, MISSING, RUNNING, FAILED, NO_STATES, UNSTABLE_START, UNRESOLVED = (
    "ok", "half_disk_only", "missing", "running", "run_failed", "no_states",
    "unstable_at_start", "mesh_unresolved")
STATUS_TEXT = {
    OK: "full-disk stability",
    HALF: "half-disk-only (symmetric sector): no full-disk stability",
    MISSING: "not run",
    RUNNING: "still running",
    FAILED: "the run failed",
    NO_STATES: "no computed state",
    UNSTABLE_START: "first computed state already unstable",
    UNRESOLVED: "the mesh does not resolve the critical mode (no switch)",
}


# ---- reading the runs -----------------------------------------------------------------------
def _float(v):
    if v is None or v == "":
        return None
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _int(v):
    x = _float(v)
    return None if x is None else int(x)


def read_rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def descent_rows(d: Path) -> list[dict]:
    """The rows of the run d's descent after the snap (snap_descent.csv; [] if none)."""
    return read_rows(d / "snap_descent.csv") if (d / "snap_descent.csv").exists() else []


def run_rows(d: Path) -> list[dict]:
    """The rows of the run d's observables.csv; those of the landed branches after the
    snap (2 and 3) carry domain "disk" where the descent went on on the full disk
    (run.json after_snap domain), whose stability is the full disk's itself."""
    rows = read_rows(d / "observables.csv")
    snap = (_json(d / "run.json") or {}).get("after_snap")
    if isinstance(snap, dict) and snap.get("domain") == "disk":
        for r in rows:
            if r.get("branch") in ("2", "3"):
                r["domain"] = "disk"
    return rows


def _json(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


# ---- the stability of one row ---------------------------------------------------------------
def row_stability(row: dict, domain: str = "half") -> str:
    """'stable' (on the full disk), 'unstable' (in a sector, hence on the full disk),
    'symmetric_stable' (stable in the symmetric sector, the antisymmetric one not computed)
    or 'unknown'.  domain 'disk' (the row's own domain, run_rows, else this): the row's
    stability is the full disk's itself."""
    st = row.get("stable", "")
    domain = row.get("domain") or domain
    if st not in ("0", "1", 0, 1):
        return "unknown"
    if int(st) == 0:
        return "unstable"
    if domain == "disk":
        return "stable"
    return "stable" if row.get(ANTI, "") not in ("", None) else "symmetric_stable"


def stability_coverage(rows: list[dict], domain: str = "half") -> str:
    """'full_disk' if every row with a stability has both sectors, 'half_disk_only' if none
    has the antisymmetric one, else 'partial'."""
    if domain == "disk":
        return "full_disk"
    known = [r for r in rows if r.get("stable", "") in ("0", "1")
             and (r.get("domain") or domain) != "disk"]
    anti = [r for r in known if r.get(ANTI, "") not in ("", None)]
    if known and len(anti) == len(known):
        return "full_disk"
    return "half_disk_only" if not anti else "partial"


def stable_segments(rows: list[dict], domain: str = "half",
                    accept=("stable",)) -> list[dict]:
    """The maximal runs of consecutive rows of one branch whose stability is in `accept`
    ('stable': full disk; ('stable', 'symmetric_stable'): the symmetric sector).  Each:
    {branch, rows: [first, last] (indices into rows), states, g: [lo, hi], delta_r: [lo,
    hi], eigen_check_failures}.  A row of unknown stability ends a segment."""
    out, cur = [], None

    def close():
        if cur:
            seg = [rows[i] for i in range(cur[0], cur[1] + 1)]
            g = [float(r["g"]) for r in seg]
            dr = [float(r["delta_r"]) for r in seg]
            out.append({"branch": _int(seg[0].get("branch", 0)) or 0,
                        "rows": [cur[0], cur[1]], "states": len(seg),
                        "g": [min(g), max(g)], "delta_r": [min(dr), max(dr)],
                        "eigen_check_failures": sum(1 for r in seg
                                                    if r.get("eigen_check") in ("0", 0))})

    for i, r in enumerate(rows):
        ok = row_stability(r, domain) in accept
        same = cur is not None and rows[cur[1]].get("branch", "0") == r.get("branch", "0")
        if ok and same and cur[1] == i - 1:
            cur[1] = i
            continue
        close()
        cur = [i, i] if ok else None
    close()
    return out


def ranges(segments: list[dict]) -> list[list[float]]:
    """[g_lo, g_hi, delta_r_lo, delta_r_hi] of each segment."""
    return [[s["g"][0], s["g"][1], s["delta_r"][0], s["delta_r"][1]] for s in segments]


# ---- events ---------------------------------------------------------------------------------
def event_m(e: dict):
    """The wavenumber of an event's mode: the lowest eigenvector of the sector the event
    names (where stability is lost), not the lowest of both sectors, which can be the
    pattern's neutral rotation in the other one."""
    sector = e.get("sector")
    own = e.get(f"m_lambda_min_{sector}") if sector else None
    return own if own not in (None, "") else e.get("m_lambda_min")


def events_of(info: dict) -> list[dict]:
    """Every event of run.json (branch 0) and of its switched branch (branch 1), with where it
    is in run.json and whether its crossing was interpolated."""
    sec = info.get("secondary") if isinstance(info.get("secondary"), dict) else {}
    out = []
    for branch, evs, where in ((0, info.get("events") or [], "events"),
                               (1, sec.get("events") or [], "secondary.events")):
        for k, e in enumerate(evs):
            interpolated = (not e.get("located", True)) or "interpolated" in str(
                e.get("location", ""))
            out.append({"branch": branch, "type": e.get("type"), "g": _float(e.get("g")),
                        "delta_r": _float(e.get("delta_r")),
                        "interpolated": bool(interpolated),
                        "location": e.get("location", "located" if not interpolated
                                          else "interpolated"),
                        "at": e.get("at"), "sector": e.get("sector"),
                        "m": event_m(e),
                        "negative_directions": e.get("negative_directions"),
                        "source": f"run.json {where}[{k}]"})
    return out


def switched_branch(info: dict) -> dict | None:
    """What the run says of its switched branch (rows with branch = 1)."""
    sec = info.get("secondary")
    if not isinstance(sec, dict):
        return None
    kind = sec.get("kind")
    return {"kind": kind if kind else "unclassified",
            "accepted": sec.get("accepted") if kind else None,
            "g_start": _float(sec.get("g_start")), "m": sec.get("m"),
            "status": sec.get("status"), "message": sec.get("message", "")}


# ---- one case -------------------------------------------------------------------------------
def _material(info: dict) -> str:
    mat = (info.get("model") or {}).get("material") or {}
    name = mat.get("name", "neo-hookean")
    return f"gent(J_m={mat['J_m']:g})" if name == "gent" and "J_m" in mat else name


def _koiter(k: dict | None) -> dict | None:
    if not k or "kind" not in k:
        return None
    return {"type": k.get("kind"), "g_c": _float(k.get("g_c")), "m": k.get("m"),
            "quartic": _float(k.get("quartic")), "cubic": _float(k.get("cubic")),
            "slope": _float(k.get("slope")),
            "amplitude_coefficient": _float(k.get("amplitude_coefficient")),
            "g_cr_stroh": _float(k.get("g_cr_stroh")), "m_cr_stroh": k.get("m_cr_stroh"),
            "source": "koiter.json"}


def companion(runs: Path, name: str, kind: str) -> Path:
    """The run made for case `name` next to it: kind_<case without its start kind>
    (snap_ for postbuckle --after-snap, relax_ for organoid relax); for a snap, its variant
    with the barrier on the quadratic edges' samples where that has been run
    (run_beyond.answer_snap)."""
    d = runs / (f"{kind}_" + name.split("_", 1)[1])
    if kind != "snap":
        return d
    sampled = runs / run_beyond.answer_snap(d.name)
    return sampled if (sampled / "run.json").exists() else d


def snap_record(info: dict, runs: Path, name: str) -> tuple:
    """(run.json's after_snap record, its run directory) of the case: the run's own
    (postbuckle --after-snap), else that of a run next to it made for it
    (snap_<case without its start kind>); (None, None) if neither has one."""
    if isinstance(info.get("after_snap"), dict):
        return info["after_snap"], None
    other = companion(runs, name, "snap")
    oinfo = _json(other / "run.json")
    if oinfo and isinstance(oinfo.get("after_snap"), dict):
        return oinfo["after_snap"], other
    return None, None


def _after_snap(snap, where, d: Path, runs: Path, name: str) -> tuple:
    """(the landed state, reason if none): from the after-snap record `snap` of the run
    d or of its snap_ run `where` (snap_record), else from a relax run next to it
    (relax_<case without its start kind>)."""
    d = where or d
    snap = snap if isinstance(snap, dict) else {}
    d_ = snap.get("descent") or {}
    if isinstance(snap.get("landed"), dict) and d_.get("status") != "completed":
        # a descent that stopped short (Newton failure, contact without the barrier): its
        # last step is no equilibrium, not a landed state
        why = f": {d_['message']}" if d_.get("message") else ""
        return None, (f"the descent after the snap did not land ({RUNS_REL}/{d.name}: from "
                      f"the loss of stability at g = {snap.get('g_loss'):.5f}, at g = "
                      f"{snap.get('g_snap'):.5f}, {d_.get('status')} after "
                      f"{d_.get('steps')} step{'' if d_.get('steps') == 1 else 's'}{why})")
    if isinstance(snap.get("landed"), dict):
        # postbuckle --after-snap: the descent just past the loss of stability
        steps = descent_rows(d)
        touch = {k: _float(steps[-1].get(k)) for k in ("contact_pairs", "min_distance")} \
            if steps else {}
        dinfo = _json(d / "run.json") or {}
        return {"run": f"{RUNS_REL}/{d.name}", "status": d_.get("status"), **touch,
                "domain": run_domain(dinfo),
                "samples": barrier_samples(dinfo),
                "move": descent_move(steps, dinfo),
                "g": snap.get("g_snap"), "g_loss": snap.get("g_loss"), "at": snap.get("at"),
                **snap["landed"],
                "stability": "stable" if snap["landed"].get("stable") else "unstable",
                "source": "run.json after_snap"}, None
    if snap.get("status") == "not_needed":
        return None, "the branch stays stable to its end: nothing to snap from"
    rel = companion(runs, name, "relax")
    rinfo = _json(rel / "run.json")
    if rinfo and rinfo.get("status") != "completed":
        # a relaxation that ran out of steps or failed: its last step is no landed state
        why = f": {rinfo['message']}" if rinfo.get("message") else ""
        return None, (f"the relaxation at the snap's g did not land ({RUNS_REL}/{rel.name}: "
                      f"at g = {_float(rinfo.get('g')):.5f}, {rinfo.get('status')} after "
                      f"{rinfo.get('steps')} steps{why})")
    if rinfo and isinstance(rinfo.get("final"), dict):
        rows = run_rows(rel) if (rel / "observables.csv").exists() \
            else []
        last = rows[-1] if rows else {}
        return {"run": f"{RUNS_REL}/{rel.name}", "status": rinfo.get("status"),
                "domain": run_domain(rinfo), "samples": barrier_samples(rinfo),
                "g": _float((rinfo.get("params") or {}).get("g", rinfo.get("g"))),
                "start": (rinfo.get("start") or {}).get("type"),
                **rinfo["final"],
                "stability": row_stability(last, run_domain(rinfo)) if last
                else "unknown", "row": len(rows) - 1 if rows else None,
                "source": "run.json final"}, None
    return None, ("no relax run for this case (organoid relax, or postbuckle --after-snap): "
                  "the state after the snap is not computed")


# A relaxation (organoid relax) at the snap's g lands on the state the snap case's descent
# landed on when the energies agree to this fraction of it and delta_r to this, with the
# same sulci and wavenumber: the same descent from the same start, by another command
RELAX_SAME_ENERGY, RELAX_SAME_DELTA_R = 1e-8, 1e-6
# the two descents' steps agree while their energies do to this fraction
RELAX_SAME_STEPS = 1e-7


def relax_check(snap: dict | None, runs: Path, name: str) -> dict | None:
    """The relax run next to the case (relax_<case without its start kind>) set against the
    landed state of its snap case: its g, start, final state and whether it is the same
    state (RELAX_SAME_ENERGY, RELAX_SAME_DELTA_R); None where the landed state is the relax
    run's own or there is none to compare."""
    if snap is None or snap.get("source") == "run.json final":
        return None
    rel = companion(runs, name, "relax")
    rinfo = _json(rel / "run.json")
    if not rinfo or not isinstance(rinfo.get("final"), dict):
        return None
    f = rinfo["final"]
    g = _float(rinfo.get("g"))
    e, e0 = _float(f.get("energy")), _float(snap.get("energy"))
    dr, dr0 = _float(f.get("delta_r")), _float(snap.get("delta_r"))
    de = None if None in (e, e0) else abs(e - e0) / abs(e0)
    ddr = None if None in (dr, dr0) else abs(dr - dr0)
    same_g = g is not None and snap.get("g") is not None and abs(g - snap["g"]) <= 1e-9
    same = (rinfo.get("status") == "completed" and same_g and de is not None
            and de <= RELAX_SAME_ENERGY and ddr <= RELAX_SAME_DELTA_R
            and f.get("sulci") == snap.get("sulci")
            and f.get("m_dominant") == snap.get("m_dominant"))
    # how long the two descents' steps agree: both start at the same state
    steps = descent_rows(runs / snap["run"].rsplit("/", 1)[1]) if snap.get("run") else []
    mine = run_rows(rel) if (rel / "observables.csv").exists() else []
    both = [(_float(x.get("energy_num")), _float(y.get("energy_num")))
            for x, y in zip(steps, mine)]
    agree = next((k for k, (x, y) in enumerate(both) if None in (x, y)
                  or abs(x - y) > RELAX_SAME_STEPS * abs(x)), len(both))
    return {"run": f"{RUNS_REL}/{rel.name}", "status": rinfo.get("status"), "g": g,
            "same_g": same_g, "start": (rinfo.get("start") or {}).get("type"),
            "g_difference": None if g is None or snap.get("g") is None else g - snap["g"],
            "steps_agree": agree, "steps_compared": len(both),
            "steps": rinfo.get("steps"), "samples": barrier_samples(rinfo),
            **{k: f.get(k) for k in ("stable", "energy", "delta_r", "sulci", "m_dominant")},
            "energy_difference": de, "delta_r_difference": ddr, "same_state": same,
            "lower": None if None in (e, e0) else e < e0,
            "source": "run.json final"}


def relax_check_text(check: dict | None) -> str:
    """The sentence on a relaxation at the snap's g set against the snap's landed state."""
    if not check:
        return ""
    dg = check.get("g_difference")
    at = (f"at the same g (to {abs(dg):.1e})" if check["same_g"] and dg else "at the same g"
          if check["same_g"] else f"at g = {_n(check.get('g'), 5)}")
    head = (f" organoid relax {at} from the same start ({check['run']}, {check['steps']} "
            f"steps, {check['status']})")
    de, ddr = check.get("energy_difference"), check.get("delta_r_difference")
    side = {True: ", lower than the snap case's", False: ", higher than the snap case's",
            None: ""}[check.get("lower")] if not check["same_state"] else ""
    nums = (f"energy {_n(check.get('energy'), 6)}{side}, relative difference "
            f"{'-' if de is None else format(de, '.1e')}; delta_r differs by "
            f"{'-' if ddr is None else format(ddr, '.1e')}")
    if check["same_state"]:
        return f"{head} lands on the same state ({nums})."
    return (f"{head} lands elsewhere: {check.get('sulci')} sulci, m = "
            f"{check.get('m_dominant')}, {'stable' if check.get('stable') else 'unstable'} "
            f"({nums}): two states after the snap at the same g from one start; the two "
            f"descents' energies agree to {RELAX_SAME_STEPS:.0e} of themselves on their first "
            f"{check.get('steps_agree')} states (the start included) of the "
            f"{check.get('steps_compared')} they both have, and first differ by more at the "
            "next.")


# A descent that lowers the energy by less than this fraction, keeps delta_r to
# SLIDE_DELTA_R and its wavenumber, and moves the pattern around the circle by at most a
# cell has found the pattern rotated on the mesh, not another state: the continuum's energy
# does not change under a rotation; the mesh's cells make it a small periodic potential
SLIDE_ENERGY, SLIDE_DELTA_R = 1e-6, 0.01


def descent_move(steps: list[dict], info: dict) -> dict | None:
    """What the descent after the snap did to the state (its first and last steps, rows of
    snap_descent.csv): the relative energy drop, delta_r before and after, the wavenumber,
    the shift of the pattern's ridge around the circle (modulo the pattern's period 2 pi /
    m) in cells of the mesh, and whether that makes it a slide (SLIDE_ENERGY)."""
    if len(steps) < 2:
        return None
    from organoid.fem.mesh import theta_cells
    first, last = steps[0], steps[-1]
    e0, e1 = _float(first.get("energy_num")), _float(last.get("energy_num"))
    r0, r1 = _float(first.get("delta_r")), _float(last.get("delta_r"))
    t0, t1 = _float(first.get("theta_ridge")), _float(last.get("theta_ridge"))
    m0, m1 = _float(first.get("m_dominant")), _float(last.get("m_dominant"))
    mesh = info.get("mesh") or {}
    if None in (e0, e1, r0, r1, t0, t1, m0, m1) or not m1 or "resolution" not in mesh:
        return None
    full = run_domain(info) == "disk"
    cell = (2 * math.pi if full else math.pi) / theta_cells(
        mesh["resolution"], mesh.get("resolve_mode"), full=full)
    period = 2 * math.pi / m1
    shift = abs((t1 - t0 + period / 2) % period - period / 2)
    drop = (e0 - e1) / abs(e0) if e0 else None
    slide = (drop is not None and drop < SLIDE_ENERGY and m0 == m1
             and abs(r1 - r0) <= SLIDE_DELTA_R * abs(r0) and 0 < shift <= cell * 1.001)
    return {"energy_drop_relative": drop, "delta_r": [r0, r1], "m": [int(m0), int(m1)],
            "ridge_shift": shift, "cell": cell, "shift_cells": shift / cell,
            "slide": bool(slide)}


# The landed state is a state of the primary branch when, at g_snap, delta_r and the energy
# agree with the branch interpolated between its two states around g_snap to these
# fractions: the snap lands on a stable stretch of the primary branch (past a short
# unstable stretch, or past the fold of a subcritical branch), no other state
PRIMARY_DELTA_R, PRIMARY_ENERGY = 5e-3, 1e-5


def on_primary(a: dict, rows: list[dict], domain: str) -> dict | None:
    """The primary branch's state (rows of branch 0 of the case's run, on `domain`) that
    the landed state `a` is, interpolated linearly in g at a["g"]: {rows, delta_r, energy}
    of the nearest such pair within PRIMARY_DELTA_R and PRIMARY_ENERGY, else None.  An
    energy of the full disk is twice the half disk's."""
    g, dr, e = _float(a.get("g")), _float(a.get("delta_r")), _float(a.get("energy"))
    if None in (g, dr, e) or not dr:
        return None
    scale = 0.5 if a.get("domain") == "disk" and domain != "disk" else 1.0
    prim = [(i, r) for i, r in enumerate(rows) if r.get("branch", "0") == "0"]
    best = None
    for (i, r0), (j, r1) in zip(prim, prim[1:]):
        g0, g1 = _float(r0.get("g")), _float(r1.get("g"))
        if None in (g0, g1) or g0 == g1 or not min(g0, g1) <= g <= max(g0, g1):
            continue
        t = (g - g0) / (g1 - g0)
        vals = []
        for key in ("delta_r", "energy_num"):
            v0, v1 = _float(r0.get(key)), _float(r1.get(key))
            vals.append(None if None in (v0, v1) else v0 + t * (v1 - v0))
        if None in vals:
            continue
        ddr, de = abs(vals[0] - dr) / abs(dr), abs(vals[1] - scale * e) / abs(scale * e)
        if ddr <= PRIMARY_DELTA_R and de <= PRIMARY_ENERGY and (best is None
                                                                or ddr < best["delta_r_rel"]):
            best = {"rows": [i, j], "delta_r": vals[0], "energy": vals[1],
                    "delta_r_rel": ddr, "energy_rel": de}
    return best


def primary_text(a: dict) -> str:
    """The sentence on a landed state that is a state of the primary branch (on_primary)."""
    p = a.get("on_primary")
    if not p or (a.get("move") or {}).get("slide"):
        return ""
    of = f" of {p['run']}" if p.get("run") else ""
    return (f" It is a state of the primary branch (between its rows {p['rows'][0]} and "
            f"{p['rows'][1]}{of}: delta_r {p['delta_r']:.4f}, differing by "
            f"{p['delta_r_rel']:.1e} of itself): the snap lands on a stable stretch of the "
            "primary branch, not on another state.")


def slide_text(move: dict | None) -> str:
    """The sentence on a descent that only slid the pattern (descent_move), else ''."""
    if not move or not move.get("slide"):
        return ""
    r0, r1 = move["delta_r"]
    return (f" The descent only slid the pattern around the circle, by "
            f"{move['shift_cells']:.2f} of a cell of the mesh, lowering the energy by "
            f"{move['energy_drop_relative']:.1e} of itself (delta_r {r0:.4f} to {r1:.4f}, "
            f"m = {move['m'][1]} kept): the landed state is the state it left, rotated. "
            "The loss of stability it came from moved the pattern, not its shape: on the "
            "mesh a rotation costs energy (its cells are no continuum), in the continuum it "
            "costs none, so that this snap is the mesh's, not the organoid's.")


def branch_contact(rows: list[dict], domain: str = "half") -> dict | None:
    """Self-contact along the primary branch (branch 0) of an IPC run: where the barrier
    first has active pairs, how many states are in contact, the most pairs, the smallest
    distance between non-adjacent free-boundary segments over every state of the branch,
    the states flagged as self-intersecting (self_contact, which the barrier must keep at
    0) and the stable stretches in contact (full disk).  None without the columns."""
    rb = [(i, r) for i, r in enumerate(rows) if r.get("branch", "0") == "0"]
    if not rb or "contact_pairs" not in rb[0][1]:
        return None
    touching = [(i, r) for i, r in rb if (_float(r.get("contact_pairs")) or 0) > 0]
    dist = [_float(r.get("min_distance")) for _, r in rb]
    dist = [d for d in dist if d is not None]
    first = touching[0] if touching else None
    in_contact = [r for _, r in touching]
    segs = [sg for sg in stable_segments(in_contact, domain) if sg["branch"] == 0]
    idx = [i for i, _ in touching]
    return {"states": len(rb), "states_in_contact": len(touching),
            "first_row": None if first is None else first[0],
            "g_first": None if first is None else _float(first[1]["g"]),
            "delta_r_first": None if first is None else _float(first[1]["delta_r"]),
            "pairs_max": max((_float(r["contact_pairs"]) for r in in_contact), default=0),
            "min_distance": min(dist) if dist else None,
            "self_intersecting_states": sum(1 for _, r in rb
                                            if r.get("self_contact") in ("1", 1)),
            "stable_in_contact": [{"rows": [idx[sg["rows"][0]], idx[sg["rows"][1]]],
                                   "g": sg["g"], "delta_r": sg["delta_r"]} for sg in segs]}


def barrier_samples(record: dict) -> int:
    """The contact samples per quadratic edge of a run or level record (its contact_barrier;
    2, the node polyline, where it records none)."""
    return (record.get("contact_barrier") or {}).get("samples", 2)


def run_domain(info: dict) -> str:
    """The computational domain of a run ('half' or 'disk'; run.json's mesh says)."""
    return info.get("domain") or (info.get("mesh") or {}).get("domain") or "half"


def full_disk_snap_run(d: Path, runs: Path) -> Path | None:
    """The snap_ run made for case d (snap_record's) when d's own run is half-disk-only and
    the snap run, on the same mesh with the same parameters, has full-disk stability: its
    primary branch is then the case's branch, with both sectors (None otherwise)."""
    info = _json(d / "run.json")
    other = companion(runs, d.name, "snap")
    oinfo = _json(other / "run.json")
    if info is None or oinfo is None or not (d / "observables.csv").exists() \
            or not (other / "observables.csv").exists():
        return None
    same = oinfo.get("params") == info.get("params") and \
        (oinfo.get("mesh") or {}).get("resolution") == (info.get("mesh") or {}).get("resolution")
    if not same or oinfo.get("status") != "completed":
        return None
    own = stability_coverage(run_rows(d), run_domain(info))
    theirs = stability_coverage(run_rows(other), run_domain(oinfo))
    return other if own != "full_disk" and theirs == "full_disk" else None


def case_findings(d: Path, runs: Path, meta: dict, koiter_dir: Path | None = None) -> dict:
    """The findings of one run directory d (meta: name, sets, alpha_R, alpha_gamma, mesh,
    material, preset as the case lists say).  A half-disk-only run whose snap_ run has
    full-disk stability is read from that run (full_disk_snap_run; `replaces` names it),
    with the case's Koiter analysis (koiter_dir, where d has none)."""
    name = d.name
    alt = full_disk_snap_run(d, runs)
    if alt is not None:
        out = case_findings(alt, runs, meta, koiter_dir=d)
        out.update(case=name, replaces=f"{RUNS_REL}/{name}")
        return out
    out = {"case": name, **meta, "runs": [f"{RUNS_REL}/{name}"], "status": MISSING,
           "status_text": "", "koiter": None, "g_c": None, "m": None, "dofs": None,
           "domain": None, "stability_coverage": None, "stable_ranges": [],
           "stable_segments": [], "wrinkle": None, "events": [], "switched_branch": None,
           "after_snap": None, "after_snap_reason": "", "hysteresis": None,
           "hysteresis_reason": "", "contact": None}
    info = _json(d / "run.json")
    if info is None or not (d / "observables.csv").exists():
        out["status_text"] = STATUS_TEXT[MISSING]
        out["runs"] = []
        out["after_snap_reason"] = out["hysteresis_reason"] = "the case has no run"
        return out
    rows = run_rows(d)
    domain = run_domain(info)
    params = info.get("params") or {}
    out.update(alpha_R=_float(params.get("alpha_R", meta.get("alpha_R"))),
               alpha_gamma=_float(params.get("alpha_gamma", meta.get("alpha_gamma"))),
               material=_material(info), dofs=info.get("dofs"), domain=domain,
               run_status=info.get("status"), rows=len(rows),
               failure_reason=info.get("failure_reason"), message=info.get("message", ""))
    # the Koiter analysis of the case (paper/run_beyond.py's, next to its own run)
    k = _koiter(_json((d if (d / "koiter.json").exists() or koiter_dir is None
                       else koiter_dir) / "koiter.json"))
    out["koiter"] = k
    out["g_c"] = k["g_c"] if k else None
    out["m"] = k["m"] if k else (info.get("stroh") or {}).get("m_cr")
    out["events"] = events_of(info)
    out["switched_branch"] = switched_branch(info)
    primary = [r for r in rows if r.get("branch", "0") == "0"]
    out["first_row_switched"] = next((i for i, r in enumerate(rows)
                                      if r.get("branch", "0") == "1"), None)
    if primary:
        idx = [i for i, r in enumerate(rows) if r.get("branch", "0") == "0"]
        g = [float(rows[i]["g"]) for i in idx]
        dr = [float(rows[i]["delta_r"]) for i in idx]
        out["primary_branch"] = {"rows": [idx[0], idx[-1]], "g": [min(g), max(g)],
                                 "delta_r_max": max(dr), "g_last": g[-1]}
    if info.get("status") in (None, "running"):
        status = RUNNING
    elif info.get("status") == "failed" and info.get("failure_reason") == "threshold_mismatch":
        # postbuckle --switch refused a critical point the mesh does not resolve
        status = UNRESOLVED
        cp = info.get("critical_point") or {}
        stroh = info.get("stroh") or {}
        out["critical_point"] = {"g_c": _float(cp.get("g_c")), "m": _int(cp.get("m")),
                                 "g_cr_stroh": _float(stroh.get("g_cr")),
                                 "m_cr_stroh": _int(stroh.get("m_cr"))}
    elif info.get("status") == "failed":
        status = FAILED
    elif not primary:
        status = NO_STATES
    elif row_stability(primary[0], domain) == "unstable":
        status = UNSTABLE_START
        out["first_state"] = {"row": 0, "g": _float(primary[0]["g"]),
                              "negative_directions": _int(primary[0].get(
                                  "negative_directions"))}
    else:
        cov = stability_coverage(rows, domain)
        out["stability_coverage"] = cov
        status = OK if cov == "full_disk" else HALF
    out["status"], out["status_text"] = status, STATUS_TEXT[status]
    if status in (OK, HALF):
        # the switched branch's start alone is the primary's last stable state again
        start = out["first_row_switched"]

        def own(segs):
            return [s for s in segs if s["rows"] != [start, start]]

        segs_sym = own(stable_segments(rows, domain, accept=("stable", "symmetric_stable")))
        if status == OK:
            segs = own(stable_segments(rows, domain))
            out["stable_segments"], out["stable_ranges"] = segs, ranges(segs)
        else:
            out["stable_segments_symmetric_sector"] = segs_sym
            out["stable_ranges_symmetric_sector"] = ranges(segs_sym)
        out["wrinkle"] = wrinkle(rows, segs if status == OK else segs_sym, out["events"],
                                 out["g_c"], full_disk=status == OK)
        if status == OK and out["g_c"] is not None:
            out["below_g_c"] = below_g_c(segs, out["wrinkle"], out["g_c"])
        out["eigen_check_failures"] = sum(1 for r in rows if r.get("eigen_check") in ("0",))
        record, where = snap_record(info, runs, name)
        # the snap_ run's rows and domain, read once
        srows = run_rows(where) if where is not None else None
        sdomain = run_domain(_json(where / "run.json") or {}) if where is not None else None
        # the contact record of the run with the IPC barrier: the case's own, else its
        # snap_ run's
        src = d if info.get("contact") == "ipc" else where
        if src is not None:
            out["contact"] = branch_contact(rows if src is d else srows,
                                            domain if src is d else sdomain)
            if out["contact"] is not None:
                out["contact"]["run"] = f"{RUNS_REL}/{src.name}"
        if status == OK and where is not None:
            # the landed state's branches (2 up, 3 down in g) of the snap run are branches
            # of the case too: their stable segments, rows of that run's observables.csv
            ssegs = [{**sg, "run": f"{RUNS_REL}/{where.name}"}
                     for sg in stable_segments(srows, sdomain)]
            landed = [sg for sg in ssegs if sg["branch"] in LANDED]
            # the snap run's primary branch goes on past where this run stopped it (no fold
            # return there): its stable segments beyond this run's largest delta_r, and
            # its first row beyond it (from_row, where the figure draws it from)
            reach = max((abs(_float(r.get("delta_r")) or 0.0) for r in rows
                         if r.get("branch", "0") == "0"), default=0.0)
            bound = reach * (1 + CONTINUED_MARGIN)
            continued = [{**sg, "continued": True} for sg in ssegs if sg["branch"] == 0
                         and sg["delta_r"][1] > bound]
            first = next((i for i, r in enumerate(srows) if r.get("branch", "0") == "0"
                          and abs(_float(r.get("delta_r")) or 0.0) > bound), None)
            out["primary_continued"] = {"run": f"{RUNS_REL}/{where.name}", "reach": reach,
                                        "from_row": first, "segments": continued}
            out["stable_segments"] = out["stable_segments"] + landed + continued
            out["stable_ranges"] = ranges(out["stable_segments"])
            if out["g_c"] is not None:  # the landed branches' states below g_c too
                out["below_g_c"] = below_g_c(out["stable_segments"], out["wrinkle"],
                                             out["g_c"])
        snap, why = _after_snap(record, where, d, runs, name)
        out["after_snap"], out["after_snap_reason"] = snap, why or ""
        if snap is not None:
            # the primary branch of this run, else its continuation in the snap run
            prim = on_primary(snap, rows, domain)
            if prim is not None:
                prim["run"] = f"{RUNS_REL}/{d.name}"
            elif where is not None:
                prim = on_primary(snap, srows, sdomain)
                if prim is not None:
                    prim["run"] = f"{RUNS_REL}/{where.name}"
            snap["on_primary"] = prim
        check = relax_check(snap, runs, name)
        if check is not None:
            snap["relax_check"] = check
            out["runs"].append(check["run"])
        if where is not None:
            out["runs"].append(f"{RUNS_REL}/{where.name}")
        elif snap is not None and snap["run"] not in out["runs"]:  # a relax run's
            out["runs"].append(snap["run"])
        loop = (record or {}).get("hysteresis") if snap else None
        out["hysteresis"] = turned_loop(loop, record, srows if where is not None else rows) \
            if isinstance(loop, dict) else None
        landed_none = snap is None and why and why.startswith(("the descent", "the relax"))
        out["hysteresis_reason"] = "" if out["hysteresis"] else (
            "not computed: the descent after the snap did not land on a state to follow "
            "back in g" if landed_none else
            "not computed: needs the landed state after the snap followed back in g by "
            "arclength (the state after the snap is not computed)" if snap is None else
            "not computed: the descent did not land on a stable state to follow back in g"
            if not snap.get("stable") else
            "not computed: the landed state has not been followed back in g")
    else:
        out["after_snap_reason"] = out["hysteresis_reason"] = (
            f"no finding: {STATUS_TEXT[status]}")
    return out


# A stable segment of the snap run's primary branch is one this case's run did not reach
# when its largest delta_r exceeds the run's by this fraction
CONTINUED_MARGIN = 1e-6


def below_g_c(segs, wrinkle_: dict, g_c: float) -> list[dict]:
    """The stable segments (full disk; not the wrinkle's own, which starts at g_c) with
    states below g_c, where the radial state is stable too: two stable states at the same
    g.  Each: {branch, rows, g: [lo, min(hi, g_c)]}."""
    own = wrinkle_.get("segment") if wrinkle_ else None
    return [{"branch": s["branch"], "rows": s["rows"], "g": [s["g"][0], min(s["g"][1], g_c)],
             **({"run": s["run"]} if s.get("run") else {})}
            for s in segs if s is not own and s["g"][0] < g_c]


def wrinkle(rows, segs, events, g_c, full_disk: bool) -> dict:
    """The smooth wrinkle: the stable segment of the primary branch that starts at its
    first computed state, how it ends (the branch's first stability_lost event, or the end
    of the computed branch), and the primary branch's further stable segments."""
    first = next(i for i, r in enumerate(rows) if r.get("branch", "0") == "0")
    last = max(i for i, r in enumerate(rows) if r.get("branch", "0") == "0")
    prim = [s for s in segs if s["branch"] == 0]
    seg = next((s for s in prim if s["rows"][0] == first), None)
    lost = next((e for e in events if e["branch"] == 0 and e["type"] == "stability_lost"),
                None)
    out = {"full_disk": full_disk, "segment": seg,
           "later_segments": [s for s in prim if s is not seg]}
    if seg is None or seg["rows"][1] == first:
        # at most the first state (the critical state itself) is stable
        out.update(stable=False, segment=seg, ends="unstable past the first state", rel_to=0.0,
                   delta_r_to=seg["delta_r"][1] if seg else None)
        if lost is not None:
            out["lost"] = lost
        return out
    out.update(stable=True, g_to=seg["g"][1], delta_r_to=seg["delta_r"][1],
               rel_to=(seg["g"][1] / g_c - 1) if g_c else None,
               ends="end of the computed branch" if seg["rows"][1] == last else
               "stability lost")
    if lost is not None and seg["rows"][1] != last:
        out["lost"] = lost
    return out


# ---- all cases ------------------------------------------------------------------------------
def case_list() -> list[tuple[str, dict]]:
    """(run directory name, meta) of every case of SETS (start: switch), each once."""
    seen = {}
    for which in SETS:
        for c in run_beyond.cases(which):
            aR, ag, mesh, kind, _, gent, preset = c
            if kind != "switch":
                continue
            name = run_beyond.name_of(c)
            if name in seen:
                seen[name]["sets"].append(which)
                continue
            if preset:
                pp = run_beyond.preset_params(preset)
                aR, ag = pp.alpha_R, pp.alpha_gamma
            seen[name] = {"sets": [which], "alpha_R": aR, "alpha_gamma": ag, "mesh": mesh,
                          "material": f"gent(J_m={gent:g})" if gent else "neo-hookean",
                          "preset": preset}
    return list(seen.items())


def convergence(runs: Path, summary: Path) -> list[dict]:
    """The refinement study (paper/run_adapt.py, adapt_summary.csv): per case the levels'
    loss of stability and fold and their increments between levels."""
    if not summary.exists():
        return []
    by = {}
    for i, r in enumerate(read_rows(summary)):
        by.setdefault(r["case"], []).append((i, r))
    out = []
    for case, rs in by.items():
        d = runs / case
        header = read_rows(d / "adapt.csv")[:1] if (d / "adapt.csv").exists() else []
        full = bool(header) and ANTI in header[0] and header[0][ANTI] != ""
        levels = [{"level": _int(r["level"]), "row": i, "dofs": _int(r["dofs"]),
                   "h_min": _float(r["h_min"]),
                   "g_stability_lost": _float(r["g_stability_lost"]),
                   "stability_lost_interpolated": r.get("g_s_location") == "interpolated",
                   "m_lost_to": _int(r.get("m_lost_to")), "g_fold": _float(r["g_fold"]),
                   "g_contact": _float(r.get("g_contact")),
                   "status": r.get("status")} for i, r in rs]
        levels.sort(key=lambda v: v["level"])

        def inc(key):
            vals = [v[key] for v in levels]
            return [None if a is None or b is None else b - a
                    for a, b in zip(vals, vals[1:])]

        out.append({"case": case, "runs": [f"{RUNS_REL}/{case}"],
                    "alpha_R": _float(rs[0][1]["alpha_R"]),
                    "alpha_gamma": _float(rs[0][1]["alpha_gamma"]),
                    "stability": "full disk" if full else "symmetric sector only",
                    "contact": rs[0][1].get("contact") or "none",
                    "source": "paper/figures/adapt_summary.csv", "levels": levels,
                    "increments_stability_lost": inc("g_stability_lost"),
                    "increments_fold": inc("g_fold"),
                    "increments_contact": inc("g_contact")})
    return out


LANDED_KEYS = ("stable", "negative_directions", "delta_r", "energy", "sulci", "m_dominant",
               "contact_pairs", "min_distance", "thickness_ridge", "thickness_furrow")


def loop_top(h: dict) -> float:
    """The upper end of a hysteresis loop: where the organoid snapped (g_loss), or the
    g_snap the descent ran at in a record without it."""
    return h["g_loss"] if h.get("g_loss") is not None else h["g_up"]


def turned_loop(loop: dict, after_snap: dict, rows: list[dict]) -> dict:
    """The loop `loop` of a landed state whose branch followed down ends at a fold past
    which its rows (LANDED_DOWN of `rows`) retrace the states before it
    (organoid.drivers.branch.retraces): the full disk's path turned back along the
    pattern's rotation there, no end of the loop.  Then g_down and width are None and the
    turn is a bound (g_stable_to, g_turn); runs that label the turn (rotation_turn, whose
    loop has g_turn) are as they are."""
    from organoid.drivers.branch import retraces
    if not loop or loop.get("g_down") is None or "g_turn" in loop:
        return loop
    events = (((after_snap or {}).get("branches") or {}).get("down") or {}).get("events", [])
    end = next((e for e in events if e["type"] in ("stability_lost", "fold")), None)
    if end is None or end["type"] != "fold":
        return loop
    down = [r for r in rows if _int(r.get("branch")) == LANDED[1]]
    info = {i: {"g": _float(r["g"]), "delta_r": _float(r["delta_r"])}
            for i, r in enumerate(down)}
    if len(down) < 3 or any(v["g"] is None or v["delta_r"] is None for v in info.values()):
        return loop
    turn = min(info, key=lambda i: info[i]["g"])
    if not retraces(info, turn + 1):
        return loop
    return {**loop, "g_down": None, "width": None, "overlap": None,
            "g_stable_to": end["g"], "g_unstable_at": None, "g_turn": end["g"]}


def landing_convergence(runs: Path) -> list[dict]:
    """The landed state after the snap on meshes refined at its furrows (postbuckle
    --after-snap --refine-landed, OUT/landing.json next to a snap run): per case and level
    the landed state, the lower end of its hysteresis loop, and the increments between
    levels."""
    out = []
    for d in sorted(runs.iterdir()):
        info = _json(d / "landing.json") if d.name.startswith(("snap_", "landing_")) \
            else None
        if not info:
            continue
        levels = []
        level_rows = _level_rows(d)
        for lv in info["levels"]:
            a = lv.get("after_snap") or {}
            desc = lv.get("descent") or {}
            # a level whose descent did not land has no landed state: its last descent
            # step is no finding
            ok = lv["status"] == "landed"
            landed = (lv.get("landed") or {}) if ok else {"stable": False}
            loop = turned_loop(lv.get("hysteresis") or {}, a,
                               level_rows.get(lv["level"], [])) if ok else {}
            if not ok:
                a = {k: v for k, v in a.items() if k not in ("branches", "hysteresis")}
            levels.append({"level": lv["level"], "cells": lv["cells"], "dofs": lv["dofs"],
                           "h_min": lv["h_min"], "status": lv["status"],
                           "g_snap": lv.get("g_snap"),
                           "start_polished": a.get("start_polished"),
                           "descent_steps": desc.get("steps"),
                           "descent_status": desc.get("status"),
                           "descent_message": desc.get("message") or "",
                           **{k: landed.get(k) for k in LANDED_KEYS},
                           **_landed_ends(a),
                           "g_down": loop.get("g_down"), "width": loop.get("width"),
                           "g_loss": loop.get("g_loss"), "overlap": loop.get("overlap"),
                           "g_stable_to": loop.get("g_stable_to"),
                           "g_unstable_at": loop.get("g_unstable_at"),
                           "g_radial": loop.get("g_radial"),
                           "g_turn": loop.get("g_turn"),
                           "down_status": loop.get("down_status"),
                           "dhat": (lv.get("contact_barrier") or {}).get("dhat"),
                           **level_start(d, lv["level"]),
                           **(down_loss(level_rows.get(lv["level"], [])) if ok else
                              down_loss([]))})

        def inc(key):
            vals = [v[key] for v in levels]
            return [None if a is None or b is None else b - a
                    for a, b in zip(vals, vals[1:])]

        sulci = [v["sulci"] for v in levels]
        out.append({"case": d.name, "runs": [f"{RUNS_REL}/{d.name}"],
                    "alpha_R": info["params"]["alpha_R"],
                    "alpha_gamma": info["params"]["alpha_gamma"],
                    "mesh": info["resolution"], "contact": info.get("contact"),
                    "refined": (info.get("options") or {}).get("where", "furrows"),
                    "barrier": (info.get("options") or {}).get("dhat", "mesh"),
                    "corners": ((info["levels"][0].get("contact_barrier") or {})
                                .get("corners", "raw")),
                    "samples": barrier_samples(info["levels"][0]),
                    "status": info["status"], "source": "landing.json",
                    "levels": levels,
                    "all_stable": all(v["stable"] for v in levels),
                    "same_sulci": None if None in sulci else len(set(sulci)) == 1,
                    "increments_delta_r": inc("delta_r"), "increments_energy": inc("energy"),
                    "increments_width": inc("width"),
                    "increments_shrink_delta_r": shrink(inc("delta_r")),
                    "increment_ratio_delta_r": ratio(inc("delta_r")),
                    "extrapolated": {k: richardson([v[k] for v in levels])
                                     if same_end(levels, k) else None
                                     for k in ("delta_r", "energy", "g_up_lost", "g_down")}})
    return out


def same_end(levels: list[dict], key: str) -> bool:
    """Whether the last three levels' loop ends `key` (g_down, g_up_lost) are the same event
    (kind, sector, wavenumber): a fit of C h^p only goes through those, a change of mode
    from level to level being no discretisation error.  Other quantities: always."""
    at = {"g_down": "down_lost_at", "g_up_lost": "up_lost_at"}.get(key)
    return at is None or len({v.get(at) for v in levels[-3:]}) == 1


def richardson(values: list) -> dict | None:
    """The observed order and the extrapolated limit of the last three values of a
    sequence on meshes whose h halves from each to the next: with e1, e2 the last two
    increments, order p = log2(e1 / e2) and limit = v2 + e2^2 / (e1 - e2) (the error taken
    as C h^p).  None where the three are not all known or the increments do not have one
    sign and shrink (the sequence is not where one power of h rules its error)."""
    if len(values) < 3 or None in values[-3:]:
        return None
    v0, v1, v2 = values[-3:]
    e1, e2 = v1 - v0, v2 - v1
    if e1 == 0 or e2 == 0 or (e1 > 0) != (e2 > 0) or abs(e2) >= abs(e1):
        return None
    return {"order": math.log2(e1 / e2), "limit": v2 + e2 * e2 / (e1 - e2),
            "levels": len(values)}


def answer_barrier(studies: list[dict]) -> list[dict]:
    """The studies on the barrier the answer reads: the node polyline's, but where the same
    point, mesh and way of refining has a study with the barrier on the quadratic edges'
    samples (run_beyond.ANSWER_SAMPLES), that one in its place."""
    def way(c):
        return tuple(c.get(k) for k in ("alpha_R", "alpha_gamma", "mesh", "refined",
                                        "barrier")) + (c.get("corners", "raw"),)
    sampled = {way(c) for c in studies if c.get("samples", 2) == run_beyond.ANSWER_SAMPLES}
    return [c for c in studies if c.get("samples", 2) == run_beyond.ANSWER_SAMPLES
            or (node_polyline(c) and way(c) not in sampled)]


def answer_studies(studies: list[dict], refined: str | None = None) -> list[dict]:
    """answer_barrier's studies with each mesh's own barrier, judged by the raw Hessian
    (refined: only those refined that way, "cortex" or "furrows")."""
    return [c for c in answer_barrier(studies) if c.get("barrier") != "run"
            and c.get("corners", "raw") == "raw" and refined in (None, c["refined"])]


def answer_barrier_text(studies: list[dict]) -> str:
    """answer_barrier's choice in words, for a set of its studies ("" where every one is on
    the node polyline)."""
    counts = sampled_counts(studies)
    return (f" (the contact barrier on {', '.join(map(str, counts))} points of every "
            "quadratic edge where that study exists, else on the node polyline)"
            if counts else "")


def lower_ends(studies: list[dict]) -> dict:
    """The loop's lower end under refinement of the whole cortex (the studies with each
    mesh's own barrier, judged by the raw Hessian), split by whether the landed state is in
    self-contact on every level or on none: per study how the lower end is reached and how
    far each refinement moves it, and the same for the upper end."""
    def moves(xs):
        return [None if a is None or b is None else abs(b - a) for a, b in zip(xs, xs[1:])]

    out = {"contact": [], "free": []}
    for c in answer_studies(studies, "cortex"):
        pairs = [v.get("contact_pairs") for v in c["levels"] if v["status"] == "landed"]
        if not pairs or None in pairs or (0 < len([p for p in pairs if p > 0]) < len(pairs)):
            continue
        down = [v["g_down"] for v in c["levels"]]
        up = [v["g_up_lost"] for v in c["levels"]]
        out["contact" if pairs[0] > 0 else "free"].append({
            "case": c["case"], "alpha_R": c["alpha_R"], "alpha_gamma": c["alpha_gamma"],
            "mesh": c["mesh"], "g_down": down, "down_lost_at": [v["down_lost_at"]
                                                               for v in c["levels"]],
            "moves_down": moves(down), "g_up_lost": up, "moves_up": moves(up),
            "extrapolated_down": c.get("extrapolated", {}).get("g_down"),
            "samples": c.get("samples", 2)})
    return out


def level_start(d: Path, level: int) -> dict:
    """The state a refined level's descent starts from, the landed state of the level
    before carried onto its mesh (landing_level<k>/snap_descent.csv, row 0): its smallest
    distance between non-adjacent segments and whether it crosses itself, on the polyline
    its barrier keeps apart (the nodes', or with contact samples k the k points of every
    quadratic edge: organoid.fem.observables; None on level 0, and where the file is
    missing)."""
    path = d / f"landing_level{level}" / "snap_descent.csv"
    rows = read_rows(path) if level > 0 and path.exists() else []
    r = rows[0] if rows else {}
    return {"start_min_distance": _float(r.get("min_distance")),
            "start_self_contact": _int(r.get("self_contact"))}


def node_polyline(c: dict) -> bool:
    """The study's barrier is on the node polyline (contact samples 2): the one every
    comparison but samples_comparison sets side by side."""
    return c.get("samples", 2) == 2


def _level_rows(d: Path) -> dict:
    """{level: rows} of a refinement study: level 0 the run's own observables.csv, the
    refined levels landing.csv's."""
    out = {0: read_rows(d / "observables.csv") if (d / "observables.csv").exists() else []}
    if (d / "landing.csv").exists():
        for r in read_rows(d / "landing.csv"):
            out.setdefault(int(r["level"]), []).append(r)
    return out


def down_loss(rows: list[dict]) -> dict:
    """Where the landed branch followed down (drivers.snap LANDED_DOWN) first has an
    unstable state: its unstable directions and how many of them the contact barrier's
    corners alone make (corner_directions, organoid.fem.contact "Corners"; None where the
    rows do not record it, and where the state also has a neutral rotation told apart by
    an eigenvector's alignment, rows without rotation_lambda: their corners' count is
    taken before the rotation is told apart, so the direction they make can be the one
    counted as the rotation, which negative_directions leaves out)."""
    down = [r for r in rows if _int(r.get("branch")) == LANDED[1]]
    first = next((r for r in down[1:] if r.get("stable") == "0"), None)
    corners = None if first is None else _int(first.get("corner_directions"))
    if corners and _int(first.get("neutral_directions")) and "rotation_lambda" not in first:
        corners = None
    return {"down_loss_g": None if first is None else _float(first["g"]),
            "down_loss_directions": None if first is None else
            _int(first.get("negative_directions")),
            "down_loss_corners": corners}


def corner_sentence(studies: list[dict]) -> str | None:
    """Over every refined level whose rows record corner_directions where its landed
    branch followed down loses stability: in how many the barrier's corners make none of
    those unstable directions, some, or all (None: no level records it)."""
    levels = [(c, v) for c in studies for v in c["levels"]
              if v.get("down_loss_corners") is not None]
    if not levels:
        return None
    none_ = [x for x in levels if x[1]["down_loss_corners"] == 0]
    all_ = [x for x in levels if x[1]["down_loss_corners"] == x[1]["down_loss_directions"]]
    where = sorted({f"({c['alpha_R']:g}, {c['alpha_gamma']:g}) {c['mesh']}" for c, _ in levels})
    return (f"Where the landed branch followed down first loses stability (the loop's lower "
            f"end), on the {len(levels)} levels whose rows record it ({', '.join(where)}): "
            f"the contact barrier's polyline corners make none of the unstable directions on "
            f"{len(none_)}, all of them on {len(all_)}, some on "
            f"{len(levels) - len(none_) - len(all_)}. "
            + ("So the lower end is an instability of the body, not of the discrete "
               "contact's corners." if len(none_) == len(levels) else
               "Where they make all of them, the lower end may be the discrete contact's "
               "rather than the body's (organoid.fem.contact, \"Corners\"): the study with "
               "the corners clamped, where there is one, says whether it moves."))


def last_move(e: dict, key: str):
    """The move of the last refinement in a lower_ends record (key moves_down or
    moves_up; None where the last two levels do not both have the end)."""
    return e[key][-1] if e[key] else None


def _studies(n: int) -> str:
    return f"{n} stud{'y' if n == 1 else 'ies'}"


def lower_end_sentence(ends: dict) -> str | None:
    """lower_ends in words: how far refinement moves the loop's ends with self-contact and
    without (None: no study on either side)."""
    if not ends or not ends.get("contact") or not ends.get("free"):
        return None

    def where(e):
        return f"({e['alpha_R']:g}, {e['alpha_gamma']:g}) {e['mesh']}"

    def most(side, key):
        """The largest move of the last refinement over one side's studies that have it,
        with its study and how many have it."""
        known = [(last_move(e, key), e) for e in ends[side]
                 if last_move(e, key) is not None]
        m, e = max(known, key=lambda x: x[0]) if known else (None, None)
        return m, e, len(known)

    contact = ends["contact"]
    at = [a for e in contact for a in e["down_lost_at"] if a]
    anti = sum("antisymmetric" in a for a in at)

    def span(e):
        """From the first level with a lower end to the last, where no two successive
        levels have one."""
        known = [(k, g) for k, g in enumerate(e["g_down"]) if g is not None]
        if len(known) < 2 or any(m is not None for m in e["moves_down"]):
            return ""
        (a, ga), (b, gb) = known[0], known[-1]
        return f" (level {a} to {b}: {abs(gb - ga):.4f})"

    per = "; ".join(f"{where(e)}: " + ", ".join("-" if m is None else f"{m:.4f}"
                                                for m in e["moves_down"]) + span(e)
                    for e in contact)
    free_most, free_case, free_n = most("free", "moves_down")
    up_c, _, up_cn = most("contact", "moves_up")
    up_f, _, up_fn = most("free", "moves_up")
    text = ("The loop's lower end under refinement of the whole cortex"
            + answer_barrier_text([e for side in ("contact", "free") for e in ends[side]])
            + ": where the landed "
            f"state is in self-contact on every level ({len(contact)} studies), it is a "
            f"bifurcation in the antisymmetric sector on {anti} of the {len(at)} levels that "
            f"have it, and the refinements move it by {per} (level to level; -: a level "
            f"without it); where the landed state touches itself on no level "
            f"({len(ends['free'])} studies), the last refinement moves it by at most "
            + ("-" if free_most is None else
               f"{free_most:.4f} ({where(free_case)}; {_studies(free_n)} "
               f"{'has' if free_n == 1 else 'have'} both levels)")
            + ". The last refinement moves the upper end by at most "
            + ("-" if up_c is None else f"{up_c:.4f} ({_studies(up_cn)})")
            + " with self-contact and "
            + ("-" if up_f is None else f"{up_f:.4f} ({_studies(up_fn)})") + " without.")
    fits = [(e, e["extrapolated_down"]) for e in contact if e.get("extrapolated_down")]
    if fits:
        text += " " + "; ".join(
            f"{where(e)}: the last three levels' lower ends fit C h^p with p = "
            f"{x['order']:.2f}, limit g = {x['limit']:.5f}" for e, x in fits) + "."
    else:
        text += (" No study in contact has three levels whose lower ends are the same event "
                 "and move one way by shrinking steps: no order of convergence can be read "
                 "from them.")
    return text


def landing_comparison(studies: list[dict]) -> list[dict]:
    """The landed state of one case and mesh refined two ways (at its furrows, in the whole
    cortex): per way the sulci and delta_r by level, and whether the sulci agree on the
    levels both have."""
    by = {}
    for c in studies:
        if c["barrier"] == "mesh" and c.get("corners", "raw") == "raw" and node_polyline(c):
            by.setdefault((c["alpha_R"], c["alpha_gamma"], c["mesh"]), []).append(c)
    out = []
    for (aR, ag, mesh), cs in sorted(by.items()):
        ways = {c["refined"]: c for c in cs}
        if len(ways) < 2:
            continue
        sulci = {w: [v["sulci"] for v in c["levels"]] for w, c in ways.items()}
        n = min(len(v) for v in sulci.values())
        out.append({"alpha_R": aR, "alpha_gamma": ag, "mesh": mesh,
                    "cases": {w: c["case"] for w, c in ways.items()}, "sulci": sulci,
                    "m": {w: [v.get("m_dominant") for v in c["levels"]]
                          for w, c in ways.items()},
                    "delta_r": {w: [v["delta_r"] for v in c["levels"]]
                                for w, c in ways.items()},
                    "sulci_agree": len({tuple(v[:n]) for v in sulci.values()}) == 1})
    return out


def _pairs(studies: list[dict], keep, way, ways: set, by: tuple) -> list[tuple]:
    """The studies `keep` selects, grouped by their values of the keys `by`: for every
    group whose ways (way(study)) are exactly `ways`, (those values, {way: study}, {way:
    its levels, as many as every way of the group has}), sorted."""
    groups = {}
    for c in studies:
        if keep(c):
            groups.setdefault(tuple(c[k] for k in by), {})[way(c)] = c
    out = []
    for key, group in sorted(groups.items()):
        if set(group) == ways:
            n = min(len(c["levels"]) for c in group.values())
            out.append((key, group, {w: c["levels"][:n] for w, c in group.items()}))
    return out


# how a landing study refines its mesh, in words
REFINED_WHERE = {"furrows": "at its furrows", "cortex": "in the whole cortex"}


def samples_where(a: dict) -> str:
    """Where the landed state's barrier is not on the node polyline, on what it is."""
    k = a.get("samples", 2)
    return "" if k == 2 else f", the contact barrier on {k} points of every quadratic edge"


def relaxed_where(a: dict) -> str:
    """Where the landed state is an organoid relax run's, from what it relaxed."""
    if a.get("source") != "run.json final":
        return ""
    start = "the radial state pushed along its lowest eigenvector" \
        if a.get("start") == "switch" else "a state of an earlier run"
    return f", organoid relax at g = {_n(a.get('g'), 5)} from {start}"


def _nums(xs, fmt, sep=", ") -> str:
    """The numbers xs formatted with fmt, sep-separated ("-" for None)."""
    return sep.join("-" if x is None else format(x, fmt) for x in xs)


def sampled_counts(studies: list[dict]) -> list[int]:
    """The contact samples per quadratic edge of the studies that are not on the node
    polyline, sorted."""
    return sorted({c.get("samples", 2) for c in studies} - {2})


def barrier_comparison(studies: list[dict]) -> list[dict]:
    """The landed state of one case refined in the whole cortex twice over: with each
    mesh's own IPC barrier (dhat shrinking with the cells) and with the run's barrier kept
    (postbuckle --refine-landed-dhat run).  Per level both ways' sulci, delta_r, energy and
    loop width; on each refined level the change from the level before with the run's
    barrier is the mesh's share, and the difference of the two ways the barrier's."""
    out = []
    for (aR, ag, mesh), ways, by in _pairs(
            studies, lambda c: (c["refined"] == "cortex" and c.get("corners", "raw") == "raw"
                                and node_polyline(c)),
            lambda c: c["barrier"], {"mesh", "run"}, ("alpha_R", "alpha_gamma", "mesh")):

        def col(way, key):
            return [v[key] for v in by[way]]

        def share(key):
            """Per refined level k, the change from level k - 1 with each mesh's own
            barrier split into the mesh's share (the same change with the run's barrier
            kept) and the barrier's (how much the two ways' difference grows from level
            k - 1 to k), so that the two add up to the change; None where a level has
            none."""
            run, mesh_ = by["run"], by["mesh"]

            def gap(k):
                return None if None in (run[k][key], mesh_[k][key]) \
                    else mesh_[k][key] - run[k][key]
            return [{"mesh": None if None in (run[k][key], run[k - 1][key])
                     else run[k][key] - run[k - 1][key],
                     "barrier": None if None in (gap(k), gap(k - 1)) else gap(k) - gap(k - 1)}
                    for k in range(1, len(run))]
        out.append({"alpha_R": aR, "alpha_gamma": ag, "mesh": mesh,
                    "cases": {w: c["case"] for w, c in ways.items()},
                    "levels": [v["level"] for v in by["run"]],
                    "dhat": {w: col(w, "dhat") for w in by},
                    **{key: {w: col(w, key) for w in by}
                       for key in ("sulci", "delta_r", "energy", "width", "g_down",
                                   "stable")},
                    "share_width": share("width"), "share_delta_r": share("delta_r"),
                    "sulci_agree": len({tuple(col(w, "sulci")) for w in by}) == 1})
    return out


def samples_comparison(studies: list[dict]) -> list[dict]:
    """The landed state of one case refined one way with the contact barrier on the node
    polyline and on k points of every quadratic edge (postbuckle --contact-samples k): per
    level both ways' status, delta_r, where the landed branch followed down loses
    stability, the loop width, and how close the state each refined level starts from
    comes to crossing itself (the carried state; 0: it crosses)."""
    out = []
    for k in sampled_counts(studies):
        for (aR, ag, mesh, refined), ways, _ in _pairs(
                studies, lambda c: c["barrier"] == "mesh" and c.get("corners", "raw") == "raw",
                lambda c: c.get("samples", 2), {2, k},
                ("alpha_R", "alpha_gamma", "mesh", "refined")):
            # every level of each way: the node polyline's may have fewer
            ways = dict(sorted(ways.items()))
            out.append({"alpha_R": aR, "alpha_gamma": ag, "mesh": mesh, "refined": refined,
                        "cases": {str(w): c["case"] for w, c in ways.items()},
                        "levels": {str(w): [v["level"] for v in c["levels"]]
                                   for w, c in ways.items()},
                        **{key: {str(w): [v[key] for v in c["levels"]]
                                 for w, c in ways.items()}
                           for key in ("status", "sulci", "delta_r", "g_down", "width",
                                       "start_min_distance", "start_self_contact")}})
    return out


def samples_text(m: dict) -> str:
    """One samples comparison in words, every number from it."""
    where = REFINED_WHERE[m["refined"]]
    parts = []
    for k, case in m["cases"].items():
        how = "the node polyline" if k == "2" else f"{k} points of every quadratic edge"
        landed = sum(st == "landed" for st in m["status"][k])
        parts.append(
            f"on {how} (`{case}`): {landed} of {len(m['status'][k])} levels landed, "
            f"delta_r {_nums(m['delta_r'][k], '.4f')}, followed down it loses stability at "
            f"g = {_nums(m['g_down'][k], '.5f')}, widths {_nums(m['width'][k], '.4f')}; the "
            f"carried state each refined level starts from comes within "
            f"{_nums(m['start_min_distance'][k][1:], '.2e')} of crossing itself (on "
            f"{'its nodes' if k == '2' else 'its samples'})")
    return (f"The contact barrier at ({m['alpha_R']:g}, {m['alpha_gamma']:g}) {m['mesh']}, "
            f"refined {where}: " + "; ".join(parts) + ".")


def samples_meshes(studies: list[dict]) -> list[dict]:
    """The loop's lower end of one case refined one way with the contact barrier on k
    points of every quadratic edge (k > 2), on the coarse and on the default mesh: per mesh
    the lower end level by level (None where a level has none) and how far each refinement
    moves it, and how far apart the two meshes' finest levels put it."""
    out = []
    for k in sampled_counts(studies):
        for (aR, ag, refined), ways, _ in _pairs(
                studies, lambda c: (c["barrier"] == "mesh" and c.get("corners", "raw") == "raw"
                                    and c.get("samples", 2) == k),
                lambda c: c["mesh"], {"coarse", "default"},
                ("alpha_R", "alpha_gamma", "refined")):
            down = {w: [v["g_down"] if v["status"] == "landed" else None
                        for v in c["levels"]] for w, c in sorted(ways.items())}
            last = {w: xs[-1] for w, xs in down.items()}
            out.append({"samples": k, "alpha_R": aR, "alpha_gamma": ag, "refined": refined,
                        "cases": {w: c["case"] for w, c in sorted(ways.items())},
                        "g_down": down,
                        "moves": {w: [None if a is None or b is None else abs(b - a)
                                      for a, b in zip(xs, xs[1:])]
                                  for w, xs in down.items()},
                        "finest_apart": (None if None in last.values()
                                         else abs(last["default"] - last["coarse"]))})
    return out


def samples_meshes_text(m: dict) -> str:
    """One samples_meshes entry in words, every number from it."""
    where = REFINED_WHERE[m["refined"]]
    meshes = "; ".join(
        f"on the {w} mesh (`{m['cases'][w]}`) g = {_nums(m['g_down'][w], '.5f')}, each "
        f"refinement moving it by {_nums(m['moves'][w], '.4f')}" for w in m["g_down"])
    apart = ("" if m["finest_apart"] is None else
             f"; the two meshes' finest levels put it {m['finest_apart']:.4f} apart")
    return (f"The loop's lower end at ({m['alpha_R']:g}, {m['alpha_gamma']:g}) with the "
            f"contact barrier on {m['samples']} points of every quadratic edge, refined "
            f"{where}: {meshes}{apart}.")


def corner_comparison(studies: list[dict]) -> list[dict]:
    """The landed state of one case refined one way, judged twice: by the raw Hessian and
    with the barrier's corners clamped (organoid.fem.contact "Corners").  Per
    level both verdicts' sulci, delta_r, where the landed branch followed down loses
    stability and how many of its unstable directions there the corners make, and the
    loop width."""
    out = []
    for (aR, ag, mesh, refined), ways, by in _pairs(
            studies, lambda c: c["barrier"] == "mesh" and node_polyline(c),
            lambda c: c.get("corners", "raw"),
            {"raw", "clamped"}, ("alpha_R", "alpha_gamma", "mesh", "refined")):
        out.append({"alpha_R": aR, "alpha_gamma": ag, "mesh": mesh, "refined": refined,
                    "cases": {w: c["case"] for w, c in ways.items()},
                    "levels": [v["level"] for v in by["raw"]],
                    **{key: {w: [v[key] for v in by[w]] for w in by}
                       for key in ("sulci", "delta_r", "energy", "width", "g_down",
                                   "down_loss_corners", "down_loss_directions", "status")}})
    return out


def corner_text(m: dict) -> str:
    """One corner comparison (corner_comparison) in words."""
    def share(way):
        """raw: the corners' k of the n unstable directions; clamped: the n unstable
        directions of the verdict, with the raw Hessian's n + k."""
        return ", ".join("-" if k is None or n is None else
                         (f"{k} of {n}" if way == "raw" else f"{n} (raw {n + k})")
                         for k, n in zip(m["down_loss_corners"][way],
                                         m["down_loss_directions"][way]))
    where = REFINED_WHERE[m["refined"]]
    return (f"({m['alpha_R']:g}, {m['alpha_gamma']:g}) {m['mesh']}, refined {where}, "
            f"levels {', '.join(str(k) for k in m['levels'])}, judged by the raw "
            f"Hessian (`{m['cases']['raw']}`) and with the barrier's corners clamped "
            f"(`{m['cases']['clamped']}`): sulci {_nums(m['sulci']['raw'], 'd')} and "
            f"{_nums(m['sulci']['clamped'], 'd')}; delta_r {_nums(m['delta_r']['raw'], '.4f')} "
            f"and {_nums(m['delta_r']['clamped'], '.4f')}; the landed branch followed down "
            f"loses stability at g = {_nums(m['g_down']['raw'], '.5f')} (the corners make "
            f"{share('raw')} of its unstable directions there) and "
            f"{_nums(m['g_down']['clamped'], '.5f')} (unstable directions there: "
            f"{share('clamped')}); loop widths {_nums(m['width']['raw'], '.4f')} and "
            f"{_nums(m['width']['clamped'], '.4f')}.")


def _landed_ends(after_snap: dict) -> dict:
    """Where the landed branch followed up and down in g loses stability, and how (the
    event there: fold, or the bifurcation's sector), from the after-snap record."""
    out = {}
    radial = (after_snap.get("hysteresis") or {}).get("g_radial")
    for way in ("up", "down"):
        events = ((after_snap.get("branches") or {}).get(way) or {}).get("events", [])
        through = next((e for e in events if way == "down" and radial is not None
                        and e["type"] == "fold" and e["g"] == radial), None)
        if through is not None:  # past the radial state it is the mirror image's branch
            events = [e for e in events if e["s"] < through["s"]]
        e = next((e for e in events if e["type"] == "stability_lost"), None)
        out[f"g_{way}_lost"] = None if e is None else e["g"]
        out[f"{way}_lost_at"] = None if e is None else (
            f"{e.get('at')} ({e['sector']} sector, m = {event_m(e)})"
            if e.get("at") == "bifurcation" and e.get("sector") else e.get("at"))
    return out


def shrink(incs: list) -> bool | None:
    """Whether each increment is smaller in size than the one before (None: fewer than two
    increments, or one missing)."""
    if len(incs) < 2 or None in incs:
        return None
    return all(abs(b) < abs(a) for a, b in zip(incs, incs[1:]))


def ratio(incs: list) -> float | None:
    """|last increment / the one before| (None: fewer than two, one missing or zero)."""
    if len(incs) < 2 or None in incs[-2:] or incs[-2] == 0:
        return None
    return abs(incs[-1] / incs[-2])


def monotone(xs: list[float]) -> str:
    if len(xs) < 3:
        return "fewer than three values"
    d = [b - a for a, b in zip(xs, xs[1:])]
    if all(v > 0 for v in d):
        return "increasing"
    if all(v < 0 for v in d):
        return "decreasing"
    if all(v == 0 for v in d):
        return "constant"
    if all(v >= 0 for v in d):
        return "non-decreasing (equal values in a row)"
    if all(v <= 0 for v in d):
        return "non-increasing (equal values in a row)"
    return "not monotone"


def _extent(c):
    """(g_to / g_c - 1, delta_r_to) of a finding's smooth wrinkle (0 if unstable from its
    first state), None without a finding."""
    w = c.get("wrinkle")
    if c["status"] != OK or w is None:
        return None
    return (w.get("rel_to") or 0.0, w.get("delta_r_to") or 0.0) if w["stable"] else (0.0, 0.0)


def comparisons(cases: list[dict]) -> dict:
    """The comparisons the text states, each computed from the cases' findings."""
    by = {c["case"]: c for c in cases}
    grid = [c for c in cases if "grid" in c["sets"]]
    out = {"alpha_gamma_at_fixed_alpha_R": [], "stiffening": [], "presets": None,
           "mesh": [], "snap_mesh": []}
    # where the coarse mesh does not resolve the critical mode, the default mesh's case
    default = {(c["alpha_R"], c["alpha_gamma"]): c for c in cases
               if c["mesh"] == "default" and c["material"] == "neo-hookean"
               and not c.get("preset")}

    def resolved_case(c):
        d = default.get((c["alpha_R"], c["alpha_gamma"]))
        return d if c["status"] == UNRESOLVED and d is not None and _extent(d) else c
    for aR in sorted({c["alpha_R"] for c in grid if c["alpha_R"] is not None}):
        row = sorted((resolved_case(c) for c in grid if c["alpha_R"] == aR),
                     key=lambda c: c["alpha_gamma"])
        pts = [(c["alpha_gamma"], _extent(c), c["case"]) for c in row]
        ok = [(ag, e, n) for ag, e, n in pts if e is not None]
        out["alpha_gamma_at_fixed_alpha_R"].append({
            "alpha_R": aR, "cases": [n for _, _, n in pts],
            "alpha_gamma": [ag for ag, _, _ in ok],
            "stable_range_rel": [e[0] for _, e, _ in ok],
            "delta_r_to": [e[1] for _, e, _ in ok],
            "trend": monotone([e[0] for _, e, _ in ok]),
            "below_g_c": [c["alpha_gamma"] for c in row
                          if _extent(c) is not None and c.get("below_g_c")],
            "no_finding": [n for _, e, n in pts if e is None],
            "default_mesh": [c["alpha_gamma"] for c in row if c["mesh"] == "default"]})
    for base in ("switch_aR0.9_ag0_coarse", "switch_aR0.9_ag0.5_coarse"):
        stiff = [n for n in by if n.startswith(base + "_gent")]
        if base in by and stiff:
            ref = _extent(by[base])
            out["stiffening"].append({
                "reference": base, "cases": [base] + sorted(stiff),
                "materials": [by[n]["material"] for n in [base] + sorted(stiff)],
                "stable_range_rel": [None if _extent(by[n]) is None else _extent(by[n])[0]
                                     for n in [base] + sorted(stiff)],
                "longer_than_reference": [
                    None if ref is None or _extent(by[n]) is None
                    else _extent(by[n])[0] > ref[0] for n in sorted(stiff)]})
    wt, li = by.get("switch_wild_type_coarse"), by.get("switch_lis1_coarse")
    if wt and li:
        out["presets"] = {"cases": [wt["case"], li["case"]],
                          "alpha_gamma": [wt["alpha_gamma"], li["alpha_gamma"]],
                          "status": [wt["status"], li["status"]],
                          "koiter": [(c["koiter"] or {}).get("type") for c in (wt, li)],
                          "m": [c["m"] for c in (wt, li)], "g_c": [c["g_c"] for c in (wt, li)],
                          "stable_range_rel": [None if _extent(c) is None else _extent(c)[0]
                                               for c in (wt, li)]}
    out["snap_mesh"] = []
    for aR, ag in run_beyond.PAPER:
        names = [run_beyond.case_name(aR, ag, m) for m in ("coarse", "default")]
        if all(n in by and by[n].get("after_snap") for n in names):
            a = [by[n]["after_snap"] for n in names]
            k = [by[n].get("contact") or {} for n in names]
            h = [by[n].get("hysteresis") or {} for n in names]
            keys = ("g_loss", "g", "delta_r", "sulci", "m_dominant", "thickness_ridge",
                    "thickness_furrow", "contact_pairs", "min_distance", "negative_directions")
            out["snap_mesh"].append({
                "alpha_R": aR, "alpha_gamma": ag, "cases": names,
                "runs": [x["run"] for x in a], "dofs": [by[n]["dofs"] for n in names],
                "landed": {key: [x.get(key) for x in a] for key in keys},
                "stable": [bool(x.get("stable")) for x in a],
                "thinner_at_sulci": [None if x.get("thickness_furrow") is None else
                                     x["thickness_furrow"] < x["thickness_ridge"] for x in a],
                "g_contact_first": [x.get("g_first") for x in k],
                "self_intersecting_states": [x.get("self_intersecting_states") for x in k],
                "g_stable_to": [x.get("g_down") if x.get("g_down") is not None
                                else x.get("g_stable_to") for x in h]})
    for aR, ag in run_beyond.PAPER:
        names = [run_beyond.case_name(aR, ag, m) for m in ("coarse", "default")]
        if all(n in by for n in names):
            e = [_extent(by[n]) for n in names]
            out["mesh"].append({"alpha_R": aR, "alpha_gamma": ag, "cases": names,
                                "status": [by[n]["status"] for n in names],
                                "stable_range_rel": [None if x is None else x[0] for x in e]})
    return out


# ---- the answer at a glance -----------------------------------------------------------------
PRESET_LABEL = {"wild_type": "wild type", "lis1": "LIS1"}


def point_label(c: dict) -> str:
    """A case's point: the preset's name, else (alpha_R, alpha_gamma)."""
    return PRESET_LABEL.get(c.get("preset"), c.get("preset")) if c.get("preset") \
        else f"({c['alpha_R']:g}, {c['alpha_gamma']:g})"


def _study_at(studies: list[dict], c: dict) -> dict | None:
    """Of the refinement studies the answer reads (answer_studies, refined one way), the
    one of a case's point and mesh."""
    return next((s for s in studies if s["mesh"] == c["mesh"]
                 and s["alpha_R"] == c["alpha_R"] and s["alpha_gamma"] == c["alpha_gamma"]),
                None)


def _last_change(values: list):
    """|last - the one before| / |last| of a sequence (None: fewer than two, or missing)."""
    if len(values) < 2 or values[-1] is None or values[-2] is None or values[-1] == 0:
        return None
    return abs(values[-1] - values[-2]) / abs(values[-1])


def glance_rows(cases: list[dict], studies: list[dict]) -> list[dict]:
    """One row per neo-Hookean case with a full-disk finding: the onset, the smooth
    wrinkle's stable range, the state after the snap, the loop, and how far the last
    refinement of the whole cortex moves the landed state."""
    rows = []
    cortex = answer_studies(studies, "cortex")
    furrows = answer_studies(studies, "furrows")
    for c in cases:
        if c["status"] != OK or c["material"] != "neo-hookean":
            continue
        a, h, ext = c.get("after_snap") or {}, c.get("hysteresis") or {}, _extent(c)
        s = _study_at(cortex, c) if a else None
        fs = _study_at(furrows, c) if a else None
        widths = None if s is None else level_widths(s)
        tr, tf = a.get("thickness_ridge"), a.get("thickness_furrow")
        loop = ("width" if h.get("width") is not None else
                "above" if h.get("overlap") is False else
                "turns" if h.get("g_turn") is not None else
                "radial" if h.get("g_radial") is not None else None) if h else None
        rows.append({
            "case": c["case"], "point": point_label(c), "alpha_R": c["alpha_R"],
            "alpha_gamma": c["alpha_gamma"], "preset": c.get("preset"), "mesh": c["mesh"],
            "onset": (c.get("koiter") or {}).get("type"), "g_c": c["g_c"], "m": c["m"],
            "stable_range_rel": None if ext is None else ext[0],
            "landed": bool(a), "run": a.get("run"), "g_snap": a.get("g"),
            "g_loss": a.get("g_loss"),
            "slide": bool((a.get("move") or {}).get("slide")),
            "on_primary": bool(a.get("on_primary")),
            # a relaxation from the same start that landed elsewhere: its sulci
            "relax_sulci": None if (a.get("relax_check") or {}).get("same_state", True)
            else a["relax_check"].get("sulci"),
            "sulci": a.get("sulci"), "m_landed": a.get("m_dominant"),
            "delta_r": a.get("delta_r"), "stable": a.get("stable"),
            "contact": None if a.get("contact_pairs") is None else a["contact_pairs"] > 0,
            "thickness_ridge": tr, "thickness_furrow": tf,
            "thinner_at_sulci": None if tr is None or tf is None else tf < tr,
            "loop": loop, "width": h.get("width") if loop == "width" else
            (loop_top(h) - h["g_turn"]) if loop == "turns" else
            0.0 if loop in ("radial", "above") else None,
            "furrow_sulci": None if fs is None else [v["sulci"] for v in fs["levels"]],
            "refined": None if s is None else {
                "study": s["case"], "levels": len(s["levels"]),
                "landed_levels": sum(v["status"] == "landed" for v in s["levels"]),
                "delta_r_change": _last_change([v["delta_r"] for v in s["levels"]]),
                "width_change": _last_change(widths),
                "sulci": [v["sulci"] for v in s["levels"]],
                "widths": widths,
                "contact": [None if v.get("contact_pairs") is None else v["contact_pairs"] > 0
                            for v in s["levels"]],
                "thinner_at_sulci": [
                    None if v.get("thickness_ridge") is None or v.get("thickness_furrow")
                    is None else v["thickness_furrow"] < v["thickness_ridge"]
                    for v in s["levels"]]}})
    return sorted(rows, key=lambda r: (r["preset"] is not None, r["alpha_R"],
                                       r["alpha_gamma"], r["mesh"] != "default"))


def _coarse_first(rows: list[dict]) -> list[dict]:
    """Per point the coarse mesh's row, the default mesh's where the coarse has none."""
    out = {}
    for r in sorted(rows, key=lambda r: r["mesh"] != "coarse"):
        out.setdefault((r["alpha_R"], r["alpha_gamma"]), r)
    return sorted(out.values(), key=lambda r: r["alpha_gamma"])


# the loops whose width is known: a width, or none (0: back to the radial state, or lost
# above the snap's g); a path turned along the rotation gives a bound only
LOOP_KNOWN = ("width", "radial", "above")
LOOP_MESHES = "the coarse mesh, the default where the coarse one does not resolve the critical mode"


def in_short(rows: list[dict]) -> dict:
    """The claims of the short answer, each computed from the glance rows: the onset against
    alpha_gamma at each alpha_R (the grid and the presets), where the landed state is in
    self-contact, thinner at its sulci or has fewer sulci than its wavenumber, the loops of
    super- against subcritical onsets, and wild type against LIS1."""
    def label(r):
        return f"{r['point']} {r['mesh']}"

    def names(rs):
        return [label(r) for r in rs]
    grid = [r for r in rows if r["preset"] is None]
    onset = []
    for aR in sorted({r["alpha_R"] for r in grid}):
        pts = _coarse_first([r for r in rows if r["alpha_R"] == aR])
        sup = [r["alpha_gamma"] for r in pts if r["onset"] == "supercritical"]
        sub = [r["alpha_gamma"] for r in pts if r["onset"] == "subcritical"]
        onset.append({"alpha_R": aR, "alpha_gamma": [r["alpha_gamma"] for r in pts],
                      "g_c": [r["g_c"] for r in pts], "meshes": [r["mesh"] for r in pts],
                      "trend": monotone([r["g_c"] for r in pts]),
                      "supercritical": sup, "subcritical": sub,
                      "one_switch": bool(sup and sub) and max(sup) < min(sub)})
    landed = [r for r in rows if r["landed"]]
    touch = [r for r in landed if r["contact"]]
    free = [r for r in landed if r["contact"] is False]
    thin = [r for r in landed if r["thinner_at_sulci"]]

    def sulci_against_m(keep):  # the landed states whose sulci and wavenumber `keep` picks
        return [{"point": label(r), "sulci": r["sulci"], "m": r["m_landed"],
                 "alpha_gamma": r["alpha_gamma"], "relax_sulci": r.get("relax_sulci")}
                for r in landed
                if r["sulci"] is not None and r["m_landed"] is not None
                and keep(r["sulci"], r["m_landed"])]
    meshes = []
    for key in sorted({(r["alpha_R"], r["alpha_gamma"]) for r in landed if not r["preset"]}):
        both = [r for r in landed if (r["alpha_R"], r["alpha_gamma"]) == key
                and not r["preset"]]
        if {r["mesh"] for r in both} == {"coarse", "default"}:
            both.sort(key=lambda r: r["mesh"] != "coarse")
            meshes.append({"point": both[0]["point"], "sulci": [r["sulci"] for r in both],
                           "contact": [r["contact"] for r in both],
                           "refined_sulci": [(r["refined"] or {}).get("sulci")
                                             for r in both],
                           "furrow_sulci": [r.get("furrow_sulci") for r in both],
                           "same": len({r["sulci"] for r in both}) == 1})
    loops = {t: [r for r in _coarse_first(landed) if r["onset"] == t
                 and r["loop"] in LOOP_KNOWN] for t in ("supercritical", "subcritical")}
    sup, sub = ([r["width"] for r in loops[t]] for t in ("supercritical", "subcritical"))

    def finest(r):  # the loop width on the finest level of the row's refinement study
        w = (r["refined"] or {}).get("widths") or [r["width"]]
        return w[-1]
    fsup, fsub = ([finest(r) for r in loops[t]] for t in ("supercritical", "subcritical"))

    def kept(key):  # every refined level agrees with the row's own landed state
        return all(r["refined"] is None or all(x == r[key] for x in r["refined"][key])
                   for r in landed)
    by = {r["preset"]: r for r in rows if r["preset"]}
    return {
        "onset": onset,
        "landed": len(landed), "slides": names(r for r in landed if r["slide"]),
        "turns": names(r for r in landed if r["loop"] == "turns"),
        "radial": names(r for r in landed if r["loop"] == "radial"),
        "above": names(r for r in landed if r["loop"] == "above"),
        "contact": names(touch), "contact_alpha_gamma": sorted({r["alpha_gamma"] for r in touch}),
        "free_alpha_gamma": sorted({r["alpha_gamma"] for r in free}),
        "all_stable": all(r["stable"] for r in landed),
        "zero_tension_free": names(r for r in free if r["alpha_gamma"] == 0),
        "stable_range": [{"alpha_R": o["alpha_R"], "trend": monotone(
            [r["stable_range_rel"] for r in _coarse_first(
                [r for r in grid if r["alpha_R"] == o["alpha_R"] and r["mesh"] == "coarse"])]),
            # where the range ends at a slide of the pattern along the mesh: a lower bound
            "lower_bounds": [r["alpha_gamma"] for r in grid if r["alpha_R"] == o["alpha_R"]
                             and r["mesh"] == "coarse" and r["slide"]]}
            for o in onset],
        "widest": max(((r["stable_range_rel"], label(r), r["slide"]) for r in rows
                       if r["stable_range_rel"] is not None), default=None),
        "thinner": names(thin), "thinner_is_contact": names(thin) == names(touch),
        "fewer_sulci": sulci_against_m(lambda n, m: n < m),
        "more_sulci": sulci_against_m(lambda n, m: n > m),
        "shifted": [{"point": label(r), "m_onset": r["m"],
                     "m_landed": r["m_landed"]} for r in landed
                    if r["m_landed"] is not None and r["m_landed"] != r["m"]],
        "meshes": meshes,
        "refined_keep_contact": kept("contact"),
        "refined_keep_thinner": kept("thinner_at_sulci"),
        "loops": {"supercritical": sup, "subcritical": sub,
                  "cases": {t: names(loops[t]) for t in loops},
                  "subcritical_wider": bool(sup and sub) and min(sub) > max(sup),
                  "finest": {"supercritical": fsup, "subcritical": fsub,
                             "subcritical_wider": bool(fsup and fsub) and None not in
                             fsup + fsub and min(fsub) > max(fsup)}},
        "presets": None if not {"wild_type", "lis1"} <= set(by) else {
            p: {key: by[p][key] for key in ("case", "onset", "g_c", "m", "stable_range_rel",
                                             "sulci", "delta_r", "contact", "thinner_at_sulci",
                                             "width", "loop")}
            | {"width_finest": finest(by[p]) if by[p]["loop"] == "width" else None}
            for p in ("wild_type", "lis1")}}


BRANCH_NAME = {0: "the primary branch", 1: "the secondary branch", 2: "the landed branch",
               3: "the landed branch"}


def phase_hold(runs: Path) -> dict | None:
    """The landed branches followed on the full disk with the pattern's phase held
    (organoid.drivers.snap: the arclength's phase condition), over the snap runs and every
    level of the refinement studies: how many, the largest force that held a phase as a
    change of g, and that of a branch followed down (whose end is the loop's) against the
    width of its loop (None: no such branch)."""
    records = []
    for d in sorted(runs.iterdir()):
        info = _json(d / "run.json") if d.name.startswith("snap_") else None
        snaps = [(d.name, (info or {}).get("after_snap"))]
        study = _json(d / "landing.json") if d.name.startswith(("snap_", "landing_")) \
            else None
        snaps += [(f"{d.name} level {lv['level']}", lv.get("after_snap"))
                  for lv in (study or {}).get("levels", []) if lv["level"] > 0]
        for where, a in snaps:
            if not isinstance(a, dict):
                continue
            width = (a.get("hysteresis") or {}).get("width")
            for way, b in (a.get("branches") or {}).items():
                ph = b.get("phase")
                if ph and ph.get("max_force_g") is not None:
                    records.append({"where": where, "way": way, "force_g": ph["max_force_g"],
                                    "width": width})
    if not records:
        return None
    worst = max(records, key=lambda r: r["force_g"])
    widths = [r for r in records if r["width"] and r["way"] == "down"]
    ratio = max(widths, key=lambda r: r["force_g"] / r["width"]) if widths else None
    return {"branches": len(records), "runs": len({r["where"] for r in records}),
            "max_force_g": worst["force_g"], "max_force_g_at": worst["where"],
            "max_width_share": ratio["force_g"] / ratio["width"] if ratio else None,
            "max_width_share_at": ratio["where"] if ratio else None}


def phase_hold_text(p: dict) -> str:
    return (f"On the full disk the landed branches hold the pattern's phase (the "
            f"arclength's phase condition: without it a path can slide around the circle "
            f"along the rotation the mesh nearly keeps, and g stands still).  Over "
            f"{p['branches']} branches of {p['runs']} runs and refined levels the force that "
            f"held the phase is worth at most {p['max_force_g']:.2g} in g "
            f"({p['max_force_g_at']}); on a branch followed down, whose end is the loop's, "
            + (f"at most {100 * p['max_width_share']:.2g} % of its loop's width "
               f"({p['max_width_share_at']})" if p.get("max_width_share") is not None
               else "with no loop") + ".")


def competing(runs: Path) -> list[dict]:
    """The distinct equilibria `organoid distinct` found at one g near a snap
    (run_beyond.DISTINCT_CASES): the stable ones with their energies, the lowest, and for a
    state started from a row of the snap run the branch that row is on, so that the landed
    state's energy is set against its competitors'."""
    out = []
    for name, (snap, g) in run_beyond.DISTINCT_CASES.items():
        info = _json(runs / name / "run.json")
        if info is None:
            continue
        snap_rows = read_rows(runs / snap / "observables.csv") \
            if (runs / snap / "observables.csv").exists() else []

        def branch_of(start: str):
            if not start.startswith("from row "):
                return None
            k = int(start.split()[-1])
            return _int(snap_rows[k]["branch"]) if k < len(snap_rows) else None
        states = [{"state": s["state"], "start": s["start"], "guess": s["guess"],
                   "energy": s["energy"], "delta_r": s["delta_r"], "m": s["m_dominant"],
                   "sulci": s["sulci"], "contact_pairs": s["contact_pairs"],
                   "stable": bool(s["stable"]),
                   "branch": branch_of(s["start"]) if s["guess"] == "start" else None}
                  for s in info["states"]]
        stable = sorted((s for s in states if s["stable"]), key=lambda s: s["energy"])
        landed = next((s for s in stable if s["branch"] in LANDED), None)
        p = info["params"]
        out.append({"case": name, "run": f"{RUNS_REL}/{name}", "snap": f"{RUNS_REL}/{snap}",
                    "g": info["g"], "alpha_R": p["alpha_R"], "alpha_gamma": p["alpha_gamma"],
                    "mesh": info["mesh"]["resolution"], "status": info["status"],
                    "samples": barrier_samples(info), "states": states, "stable": stable,
                    "lowest": stable[0] if stable else None, "landed": landed,
                    "landed_above_lowest": None if landed is None or not stable
                    else landed["energy"] - stable[0]["energy"]})
    return out


def competing_text(c: dict) -> str:
    """One distinct-states study in words: the stable states, the lowest, the landed one."""
    st = c["stable"]
    head = (f"At ({c['alpha_R']:g}, {c['alpha_gamma']:g}) {c['mesh']}, g = {c['g']:g}, "
            f"deflation (`{c['case']}`"
            + ("; every guess tried" if c["status"] == "exhausted" else f"; {c['status']}")
            + f") finds {len(c['states'])} distinct equilibria, {len(st)} of them stable: "
            + "; ".join(f"m = {s['m']} with {s['sulci']} sulci, energy {s['energy']:.6f}"
                        + ("" if s["branch"] is None else f" ({BRANCH_NAME[s['branch']]})")
                        for s in st))
    if c["landed"] is None:
        return head + "; none of them is the landed branch's."
    low = c["lowest"]
    if c["landed_above_lowest"] == 0:
        return head + "; the landed branch's state is the lowest in energy."
    return (head + f"; the landed branch's state lies {c['landed_above_lowest']:.2e} "
            f"({c['landed_above_lowest'] / abs(low['energy']):.2%}) above the lowest "
            f"(m = {low['m']}, {low['sulci']} sulci): the state after the snap is a local, "
            "not the global, minimum of the energy on that mesh"
            + (" (the contact barrier on the node polyline)" if c["samples"] == 2
               else samples_where(c)) + ".")


def _snap_summary(d: Path, info: dict | None = None) -> dict | None:
    """The snap of one run directory (run.json after_snap, or `info`, its run.json already
    read): where the branch loses stability, the descent, the landed state, its loop and
    how it ends going up."""
    info = info if info is not None else (_json(d / "run.json") or {})
    a = info.get("after_snap")
    if not isinstance(a, dict):
        return None
    steps = descent_rows(d)
    desc = a.get("descent") or {}
    loop = a.get("hysteresis") or {}
    landed = a.get("landed") or {}
    ok = desc.get("status") == "completed" and landed.get("stable")
    return {"run": f"{RUNS_REL}/{d.name}", "dofs": info.get("dofs"),
            "refine_surface": (info.get("mesh") or {}).get("refine_surface"),
            "g_loss": a.get("g_loss"), "at": a.get("at"), "g_snap": a.get("g_snap"),
            "descent_status": desc.get("status"), "descent_steps": desc.get("steps"),
            "move": descent_move(steps, info),
            "landed": {k: landed.get(k) for k in LANDED_KEYS} if ok else None,
            "g_down": loop.get("g_down") if ok else None,
            "width": loop.get("width") if ok else None,
            **(_landed_ends(a) if ok else {})}


def refined_snaps(runs: Path, studies: list[dict] = ()) -> list[dict]:
    """The snaps computed on a refined mesh (run_beyond.SNAP_REFINED) against the snap of
    the mesh they refine: each one's loss of stability, descent, landed state and loop; and
    the level of the coarse landed state carried onto the same mesh by its whole-cortex
    study (`studies`, landing_convergence, on the node polyline like them), where there is
    one: the same mesh reached two ways."""
    out = []
    for name, base in run_beyond.SNAP_REFINED.items():
        fine, coarse = _snap_summary(runs / name), _snap_summary(runs / base)
        if fine is None or coarse is None:
            continue
        info = _json(runs / name / "run.json")
        aR, ag = info["params"]["alpha_R"], info["params"]["alpha_gamma"]
        mesh = (info.get("mesh") or {}).get("resolution")
        carried = next(({"study": c["case"], **v} for c in studies
                        if (c["alpha_R"], c["alpha_gamma"], c["mesh"]) == (aR, ag, mesh)
                        and c["refined"] == "cortex" and c.get("barrier") != "run"
                        and c.get("corners", "raw") == "raw" and node_polyline(c)
                        for v in c["levels"] if v["dofs"] == fine["dofs"]), None)
        out.append({"case": name, "base": base, "alpha_R": aR, "alpha_gamma": ag,
                    "mesh": mesh, "refined": fine, "coarse": coarse, "carried": carried})
    return out


def rank_comparison(runs: Path) -> list[dict]:
    """The refinement studies run on other MPI ranks than their snap case (run.json
    mpi_ranks): their level 0 is the same command again, so that the two landings and their
    loops are set side by side, [snap case's, study's], with the differences."""
    out = []
    for name, (snap, _) in sorted(run_beyond.LANDING_CASES.items()):
        mine, theirs = _json(runs / name / "run.json"), _json(runs / snap / "run.json")
        study = _json(runs / name / "landing.json")
        # a study judged with the corners clamped runs another command at level 0
        if (not (mine and theirs and study) or name in run_beyond.CLAMPED
                or mine.get("mpi_ranks") == theirs.get("mpi_ranks")):
            continue
        a, b = theirs["after_snap"], study["levels"][0]["after_snap"]
        la, lb = a.get("landed") or {}, b.get("landed") or {}
        ha, hb = a.get("hysteresis") or {}, b.get("hysteresis") or {}
        ea, eb = _landed_ends(a), _landed_ends(b)
        row = {"case": name, "snap": snap,
               "ranks": [theirs.get("mpi_ranks"), mine.get("mpi_ranks")],
               "g_loss": [a.get("g_loss"), b.get("g_loss")],
               "descent_steps": [(a.get("descent") or {}).get("steps"),
                                 (b.get("descent") or {}).get("steps")]}
        for key, x, y in (("delta_r", la, lb), ("energy", la, lb), ("sulci", la, lb),
                          ("contact_pairs", la, lb), ("width", ha, hb), ("g_down", ha, hb),
                          ("g_up_lost", ea, eb)):
            row[key] = [x.get(key), y.get(key)]
        row["differences"] = {k: None if None in row[k] else row[k][1] - row[k][0]
                              for k in ("g_loss", "delta_r", "energy", "width", "g_down",
                                        "g_up_lost")}
        out.append(row)
    return out


def rank_text(m: dict) -> str:
    """One study's level 0 on other ranks against its snap case, in words."""
    def pair(key, fmt):
        return " / ".join("-" if v is None else format(v, fmt) for v in m[key])
    d = m["differences"]
    known = [abs(d[k]) for k in ("delta_r", "energy", "g_down") if d[k] is not None]
    same = max(known) if known else None
    verdict = ("the same landing, to round-off" if same is not None and same < 1e-8 else
               "another landing: the descent, which follows the lowest eigenvector from "
               "each saddle it meets, took another path on the other ranks' round-off and "
               "ended on a neighbouring equilibrium")
    return (f"`{m['snap']}` on {m['ranks'][0]} rank{'s' if m['ranks'][0] > 1 else ''} "
            f"against its level 0 in `{m['case']}` on {m['ranks'][1]} ranks (the same "
            f"command): stability lost at g = {pair('g_loss', '.7f')}; "
            f"{pair('descent_steps', 'd')} descent steps; landed delta_r "
            f"{pair('delta_r', '.6f')}, energy {pair('energy', '.8f')}, sulci "
            f"{pair('sulci', 'd')}, barrier pairs {pair('contact_pairs', 'd')}; the loop's "
            f"lower end g = {pair('g_down', '.5f')}, upper end {pair('g_up_lost', '.5f')}, "
            f"width {pair('width', '.5f')}: {verdict}.")


def eigen_traces(runs: Path) -> list[dict]:
    """Along the landed branch followed down of every snap with the eigenpairs of every
    state (run_beyond.SNAP_EIGENPAIRS): the lowest eigenvalue of either sector over its
    stable states, at the last of them and at the first unstable state, with the barrier
    pairs and the smallest distance at both and the barrier distance dhat."""
    out = []
    for name in sorted(run_beyond.SNAP_EIGENPAIRS):
        info = _json(runs / name / "run.json")
        if not info:
            continue
        rows = [r for r in read_rows(runs / name / "observables.csv")
                if _int(r.get("branch")) == LANDED[1]]
        k = next((i for i, r in enumerate(rows) if i and r.get("stable") == "0"), None)
        if k is None:
            continue
        stable = rows[:k]
        lams = [_float(r["lambda_min"]) for r in stable]
        if None in lams or any(x != x for x in lams):
            continue   # a stable state without its eigenvalue: no trace to give

        def state(r):
            return {"g": _float(r["g"]), "lambda_min": _float(r["lambda_min"]),
                    "m": _int(r.get("m_lambda_min")),
                    "antisymmetric": _int(r.get("negative_directions_antisymmetric")),
                    "contact_pairs": _int(r.get("contact_pairs")),
                    "min_distance": _float(r.get("min_distance"))}
        gs = [_float(r["g"]) for r in stable]
        slopes = [abs((b - a) / (gb - ga)) for a, b, ga, gb in zip(lams, lams[1:], gs, gs[1:])
                  if gb != ga]
        last = abs((_float(rows[k]["lambda_min"]) - lams[-1]) / (_float(rows[k]["g"]) - gs[-1]))
        out.append({"case": name, "base": run_beyond.SNAP_EIGENPAIRS[name],
                    "steepest_stable_slope": max(slopes) if slopes else None,
                    "last_slope": last,
                    "alpha_R": info["params"]["alpha_R"],
                    "alpha_gamma": info["params"]["alpha_gamma"],
                    "mesh": (info.get("mesh") or {}).get("resolution"),
                    "dhat": (info.get("contact_barrier") or {}).get("dhat"),
                    "stable_states": len(stable), "lambda_min_stable": min(lams),
                    "last_stable": state(stable[-1]), "first_unstable": state(rows[k])})
    return out


def eigen_text(t: dict) -> str:
    """One eigen_traces record in words."""
    a, b = t["last_stable"], t["first_unstable"]
    return (f"({t['alpha_R']:g}, {t['alpha_gamma']:g}) {t['mesh']} (`{t['case']}`, the "
            f"eigenpairs of every state): on the landed branch followed down, the lowest "
            f"eigenvalue of either sector is at least {t['lambda_min_stable']:.3f} on all "
            f"{t['stable_states']} stable states, down to g = {a['g']:.5f}; at the next state "
            f"(g = {b['g']:.5f}) it is {b['lambda_min']:.3f} (m = {b['m']}, "
            f"{b['antisymmetric']} unstable direction(s) in the antisymmetric sector): "
            f"|d lambda / d g| {t['last_slope']:.3g} between the two, "
            + (f"{t['last_slope'] / t['steepest_stable_slope']:.3g} times the steepest between "
               f"two stable states of the branch ({t['steepest_stable_slope']:.3g})"
               if t["steepest_stable_slope"] else "-")
            + f". Between the two the barrier pairs go from "
            f"{a['contact_pairs']} to {b['contact_pairs']}, the smallest distance from "
            f"{a['min_distance']:.5f} to {b['min_distance']:.5f} against the barrier distance "
            f"dhat {t['dhat']:.5f}.")


def kappa_snaps(runs: Path) -> list[dict]:
    """The snaps with another IPC barrier stiffness (run_beyond.SNAP_KAPPA) beside the snap
    they vary, per case in the order of kappa: the barrier (run.json contact_barrier), where
    the branch loses stability, the landed state and its loop's ends."""
    by_base = {}
    for name, base in run_beyond.SNAP_KAPPA.items():
        by_base.setdefault(base, []).append(name)
    out = []
    for base, names in sorted(by_base.items()):
        ways, infos = [], {name: _json(runs / name / "run.json") or {}
                           for name in [base, *names]}
        for name, info in infos.items():
            s = _snap_summary(runs / name, info)
            if s is None:
                continue
            barrier = info.get("contact_barrier") or {}
            ways.append({"case": name, "kappa": barrier.get("kappa"),
                         "dhat": barrier.get("dhat"), "default": name == base, **s})
        if len(ways) < 2 or not any(w["default"] for w in ways):
            continue
        info = infos[base]
        out.append({"base": base, "alpha_R": info["params"]["alpha_R"],
                    "alpha_gamma": info["params"]["alpha_gamma"],
                    "mesh": (info.get("mesh") or {}).get("resolution"),
                    "ways": sorted(ways, key=lambda w: w["kappa"])})
    return out


# the relative difference below which two snaps' landed states and loop ends are the same
SAME_SNAP = 1e-6
SNAP_KEYS = ("g_loss", "g_down", "g_up_lost", "width")


def sampled_snaps(runs: Path) -> list[dict]:
    """The answer's snaps with the barrier on 4 points of every quadratic edge
    (run_beyond.answer_snap) against the same snap on the node polyline: each one's loss of
    stability, landed state (delta_r, sulci, barrier pairs) and loop ends, [node polyline's,
    sampled], and whether they are the same (to SAME_SNAP relative, the sulci exactly)."""
    out = []
    for name, base in sorted(run_beyond.SNAP_SAMPLES.items()):
        if run_beyond.answer_snap(base) != name:
            continue
        info = _json(runs / name / "run.json") or {}
        pair = [_snap_summary(runs / base), _snap_summary(runs / name, info)]
        if None in pair:
            continue
        row = {"case": name, "base": base, "alpha_R": info["params"]["alpha_R"],
               "alpha_gamma": info["params"]["alpha_gamma"],
               "mesh": (info.get("mesh") or {}).get("resolution"),
               "preset": next((p for p in run_beyond.PRESETS if base.startswith(f"snap_{p}_")),
                              None),
               "samples": barrier_samples(info)}
        for key in SNAP_KEYS:
            row[key] = [x.get(key) for x in pair]
        for key in ("delta_r", "sulci", "contact_pairs"):
            row[key] = [(x["landed"] or {}).get(key) if x["landed"] else None for x in pair]

        def close(a, b):
            return a == b or (a is not None and b is not None
                              and abs(a - b) <= SAME_SNAP * max(abs(a), abs(b)))
        row["same"] = (row["sulci"][0] == row["sulci"][1] and all(
            close(*row[k]) for k in (*SNAP_KEYS, "delta_r")))
        out.append(row)
    return out


def sampled_snaps_text(rows: list[dict]) -> str | None:
    """The sampled snaps against the node polyline's, in one sentence: which land on the
    same state and loop, and the numbers of those that do not."""
    if not rows:
        return None
    same_ = [r for r in rows if r["same"]]
    other = [r for r in rows if not r["same"]]

    def where(r):
        return (r["preset"] or f"({r['alpha_R']:g}, {r['alpha_gamma']:g})") + f" {r['mesh']}"

    def pair(r, key, fmt):
        return _nums(r[key], fmt, " / ")
    txt = (f"Of the {len(rows)} snaps the answer reads with the contact barrier on "
           f"{rows[0]['samples']} points of every quadratic edge, {len(same_)} lose stability, "
           f"land and end their loop where the same snap on the node polyline does (to "
           f"{SAME_SNAP:g} relative, the same sulci)")
    txt += (": " + ", ".join(where(r) for r in same_)) if same_ else ""
    if other:
        txt += ("; where they differ (node polyline / samples): " + "; ".join(
            f"{where(r)}: landed delta_r {pair(r, 'delta_r', '.5f')}, sulci "
            f"{pair(r, 'sulci', 'd')}, barrier pairs {pair(r, 'contact_pairs', 'd')}, the "
            f"loop's lower end g = {pair(r, 'g_down', '.5f')}, upper end "
            f"{pair(r, 'g_up_lost', '.5f')}" for r in other))
    return txt + "."


def kappa_text(m: dict) -> str:
    """One case's snaps over the barrier stiffness, in words."""
    w = m["ways"]

    def seq(get, fmt):
        vals = [get(x) for x in w]
        return ", ".join("-" if v is None else format(v, fmt) for v in vals)

    def landed(key):
        return lambda x: (x["landed"] or {}).get(key)
    return (f"({m['alpha_R']:g}, {m['alpha_gamma']:g}) {m['mesh']}, the IPC barrier's "
            f"stiffness kappa = {seq(lambda x: x['kappa'], '.3g')} ("
            + ", ".join(f"`{x['case']}`" + (" the default 1/dhat^3" if x["default"] else "")
                        for x in w)
            + f"; dhat {seq(lambda x: x['dhat'], '.3g')}): stability lost at g = "
            f"{seq(lambda x: x['g_loss'], '.5f')}; landed delta_r "
            f"{seq(landed('delta_r'), '.4f')}, sulci {seq(landed('sulci'), 'd')}, barrier "
            f"pairs {seq(landed('contact_pairs'), 'd')}; followed up it loses stability at "
            f"g = {seq(lambda x: x.get('g_up_lost'), '.5f')}, followed down at g = "
            f"{seq(lambda x: x['g_down'], '.5f')} ("
            + ", ".join(x.get("down_lost_at") or "-" for x in w)
            + f"): loop widths {seq(lambda x: x['width'], '.4f')}. "
            + kappa_moves(w))


def kappa_moves(ways: list[dict]) -> str:
    """Against the default stiffness, how far each other kappa moves the loop's ends."""
    base = next(x for x in ways if x["default"])

    def move(x, key):
        a, b = x.get(key), base.get(key)
        return "-" if a is None or b is None else f"{a - b:+.4f}"
    return "; ".join(
        f"kappa x {x['kappa'] / base['kappa']:.3g} moves the lower end by "
        f"{move(x, 'g_down')} and the upper end by {move(x, 'g_up_lost')}"
        for x in ways if not x["default"]) + "."


def refined_snap_text(r: dict) -> str:
    """One snap on a refined mesh against its mesh's, in words."""
    def side(s, what):
        move = s.get("move") or {}
        head = (f"{what} ({s['dofs']} dofs, `{s['run'].rsplit('/', 1)[1]}`) stability is "
                f"lost at g = {_n(s['g_loss'])} ({s['at']})")
        if move.get("slide"):
            return head + "." + slide_text(move)
        if s["landed"] is None:
            return head + (f"; the descent at g = {_n(s['g_snap'])} did not land "
                           f"({s['descent_status']}).")
        lv = s["landed"]
        loop = (f"a loop of width {_n(s['width'])} (followed down it loses stability at "
                f"g = {_n(s['g_down'])})" if s["width"] is not None else "no loop computed")
        up = ("" if s.get("g_up_lost") is None else
              f"; followed up it loses stability at g = {_n(s['g_up_lost'])} "
              f"({s.get('up_lost_at')}), where it snaps again")
        return head + (f"; the descent at g = {_n(s['g_snap'])} ({s['descent_steps']} steps) "
                       f"lands on {lv['sulci']:.0f} sulci (m = {lv['m_dominant']:.0f}), "
                       f"delta_r {_n(lv['delta_r'], 4)}, stable, with {loop}{up}.")
    v = r.get("carried")
    carried = "" if not v else (
        f" On the same mesh the coarse landed state carried over (`{v['study']}` level "
        f"{v['level']}) is "
        + (f"stable at delta_r {_n(v['delta_r'], 4)}, {v['sulci']} sulci, "
           + (f"with a loop of width {_n(v['width'])}" if v.get("width") is not None else
              "with no loop" if v.get("g_radial") is not None or v.get("overlap") is False
              else "with no loop computed")
           if v.get("status") == "landed" else f"not landed ({v.get('status')})")
        + ": " + ("the same state reached two ways."
                  if v.get("status") == "landed" and (r["refined"].get("landed") or {})
                  and abs(v["delta_r"] - r["refined"]["landed"]["delta_r"])
                  <= RESOLVED_DELTA_R * abs(v["delta_r"]) else
                  "not the state the snap on that mesh reaches, so that on that mesh the "
                  "state after the snap depends on the path to it."))
    return (f"({r['alpha_R']:g}, {r['alpha_gamma']:g}) {r['mesh']}: "
            + side(r["coarse"], "On its own mesh") + " "
            + side(r["refined"], "With the whole cortex refined once") + carried)


# ---- how the pattern's rotation is told apart ---------------------------------------------
ROW_FILES = ("observables.csv", "snap_descent.csv", "landing.csv", "adapt.csv")


# a rotation counted neutral on an eigenvector aligned to less than this is reported as
# such: the (0.9, 0) coarse switched branch's rotation is an eigenvector to 0.999
WEAKLY_ALIGNED = 0.99


def rotation_rule(runs: Path) -> dict:
    """Over every row file of every run directory, the rows by the rule that judged the
    pattern's rotation (organoid.fem.observables ModeAlignment.neutral).
    'both': the row records rotation_alignment; its rotation is neutral only where the
    constraint orthogonal to it takes a direction away and a negative eigenvector is
    aligned with it.  'kept' counts those rows where the constraint would take one away
    but no eigenvector is the rotation, so the direction stays unstable.
    'exact': rotation_lambda without rotation_alignment, the constraint alone.  It absorbs
    a genuine mode mixed with a rotation the mesh pins; the runs are named.
    'alignment': neither, an eigenvector's alignment alone (|cos| >= 0.9).  It cannot tell
    a rotation the mesh pins from a mode mixed with it.  For these rows, how many have a
    lowest eigenvalue below -0.01 with no unstable direction left, and their runs.
    'weak': the 'both' rows whose eigenvector is aligned to less than WEAKLY_ALIGNED, where
    a mode mixed with the rotation is not ruled out.  Every class but 'kept' counts the
    rows that count a neutral rotation (neutral_directions 1)."""
    from organoid.fem.observables import ModeAlignment
    both = kept = exact = alignment = doubtful = weak = 0
    exact_runs, where, weak_runs = set(), set(), set()
    for d in sorted(p for p in runs.iterdir() if p.is_dir()):
        for name in ROW_FILES:
            f = d / name
            if not f.exists():
                continue
            for r in read_rows(f):
                cos = _float(r.get("rotation_alignment"))
                if cos is not None and cos < ModeAlignment.ALIGNED:
                    kept += 1
                if _int(r.get("neutral_directions")) != 1:
                    continue
                if "rotation_alignment" in r:
                    both += 1
                    if cos is not None and cos < WEAKLY_ALIGNED:
                        weak += 1
                        weak_runs.add(d.name)
                elif "rotation_lambda" in r:
                    exact += 1
                    exact_runs.add(d.name)
                else:
                    alignment += 1
                    lam = _float(r.get("lambda_min"))
                    if _int(r.get("negative_directions")) == 0 and lam is not None \
                            and lam < -0.01:
                        doubtful += 1
                        where.add(d.name)
    return {"both_rows": both, "weak_rows": weak, "weak_runs": sorted(weak_runs),
            "kept_rows": kept, "exact_rows": exact,
            "exact_runs": sorted(exact_runs), "alignment_rows": alignment,
            "alignment_doubtful_rows": doubtful, "alignment_doubtful_runs": sorted(where)}


def rotation_text(r: dict) -> str:
    text = (f"The pattern's rotation, a symmetry of the energy, is neutral. {r['both_rows']} "
            f"rows count it so where the constraint orthogonal to it takes a direction away "
            f"and a negative eigenvector is aligned with it (rotation_alignment recorded). "
            f"On {r['kept_rows']} rows the constraint would take one away but no "
            f"eigenvector is the rotation: a genuine mode mixed with a rotation the mesh "
            f"pins, kept unstable.")
    if r["weak_rows"]:
        text += (f" Of the rows counted neutral, {r['weak_rows']} rest on an eigenvector "
                 f"aligned to less than {WEAKLY_ALIGNED:g}, where a mode mixed with the "
                 "rotation is not ruled out: " + ", ".join(f"`{n}`" for n in r["weak_runs"])
                 + ".")
    if r["exact_rows"]:
        text += (f" {r['exact_rows']} rows count it neutral by the constraint alone "
                 f"(rotation_lambda without rotation_alignment), which absorbs such a "
                 f"mode: " + ", ".join(f"`{n}`" for n in r["exact_runs"])
                 + "; their \"stable\" is not checked against the eigenvectors.")
    if r["alignment_rows"]:
        text += (f" {r['alignment_rows']} rows without rotation_lambda count it neutral by "
                 f"an eigenvector's alignment alone.")
    if r["alignment_doubtful_rows"]:
        text += (f" Of these, {r['alignment_doubtful_rows']} report no unstable direction "
                 f"with a lowest eigenvalue below -0.01, where that rule cannot tell a "
                 f"rotation the mesh pins from a mode mixed with it: "
                 + ", ".join(f"`{n}`" for n in r["alignment_doubtful_runs"])
                 + "; their \"stable\" is stable up to that rotation, not established.")
    return text


def answered_by(c: dict, cases: list) -> dict | None:
    """{case, mesh} of the case of the same point and material on another mesh with
    full-disk stability (the grid's gaps on the default mesh), None without one."""
    return next(({"case": o["case"], "mesh": o["mesh"]} for o in cases
                 if o["status"] == OK and o["mesh"] != c["mesh"] and o.get("material") ==
                 c.get("material") and (o["alpha_R"], o["alpha_gamma"]) ==
                 (c["alpha_R"], c["alpha_gamma"])), None)


def compute(runs: Path = FIG / "beyond", adapt_summary: Path = FIG / "adapt_summary.csv",
            ) -> dict:
    cases = [case_findings(runs / name, runs, {"case": name, **meta})
             for name, meta in case_list()]
    counts = {}
    for c in cases:
        counts[c["status"]] = counts.get(c["status"], 0) + 1
        if c["status"] == UNRESOLVED:
            c["answered_by"] = answered_by(c, cases)
    landings = landing_convergence(runs)
    rows = glance_rows(cases, landings)
    glance = {"rows": rows, "in_short": in_short(rows)}
    return {"generated_by": "paper/findings.py", "runs": RUNS_REL,
            "statuses": STATUS_TEXT, "counts": counts, "cases": cases,
            "convergence": convergence(runs, adapt_summary),
            "landing_convergence": landings,
            "landing_comparison": landing_comparison(landings),
            "barrier_comparison": barrier_comparison(landings),
            "corner_comparison": corner_comparison(landings),
            "samples_comparison": samples_comparison(landings),
            "samples_meshes": samples_meshes(landings),
            "lower_ends": lower_ends(landings),
            "refined_snaps": refined_snaps(runs, landings),
            "kappa_snaps": kappa_snaps(runs),
            "sampled_snaps": sampled_snaps(runs),
            "rank_comparison": rank_comparison(runs),
            "eigen_traces": eigen_traces(runs),
            "rotation_rule": rotation_rule(runs),
            "competing": competing(runs),
            "phase_hold": phase_hold(runs),
            "comparisons": comparisons(cases),
            "glance": glance}


def dumps(data: dict) -> str:
    return json.dumps(data, indent=1, sort_keys=False) + "\n"


# ---- the text -------------------------------------------------------------------------------
def _n(v, digits=5):
    return "-" if v is None else f"{v:.{digits}f}"


def _small(v) -> str:
    """delta_r to 4 decimals, or to 2 significant digits where that would read 0."""
    return "-" if v is None else f"{v:.4f}" if abs(v) >= 1e-3 or v == 0 else f"{v:.1e}"


def _pct(v):
    return "-" if v is None else f"{100 * v:.2f} %"


def _where(c) -> str:
    p = f"{c['preset']}, " if c.get("preset") else ""
    return (f"{p}alpha_R = {c['alpha_R']:g}, alpha_gamma = {c['alpha_gamma']:.4g}, "
            f"{c['mesh']} mesh, {c['material']}")


def _seg_text(s) -> str:
    g0, g1 = s["g"]
    r0, r1 = s["delta_r"]
    rows = f"rows {s['rows'][0]}-{s['rows'][1]}"
    of = f" of {s['run']}" if s.get("run") else ""
    if s["states"] == 1:
        return f"g = {g0:.5f} (delta_r {r0:.4f}; one state, row {s['rows'][0]}{of})"
    return f"g = {g0:.5f} to {g1:.5f} (delta_r {r0:.4f} to {r1:.4f}; {rows}{of})"


def _event_text(e) -> str:
    how = "interpolated" if e["interpolated"] else "located"
    at = f" at a {e['at']}" if e.get("at") else ""
    if e.get("sector"):
        at += f" ({e['sector']} sector)"
    m = (f", lowest eigenvector{' of that sector' if e.get('sector') else ''} m = {e['m']}"
         if e.get("m") not in (None, "") else "")
    return f"g = {e['g']:.5f}{at}{m} ({how}; {e['source']})"


def case_sentence(c: dict) -> str:
    """One case in words, every number from its findings."""
    head = f"**{_where(c)}** (`{c['case']}`)"
    if c.get("replaces"):
        head = (f"**{_where(c)}** (`{Path(c['runs'][0]).name}`, the full-disk run of "
                f"`{c['case']}`)")
    if c["status"] not in (OK, HALF):
        extra = ""
        if c["status"] == FAILED:
            extra = f" ({c.get('failure_reason') or c.get('message') or 'see run.json'})"
        if c["status"] == UNSTABLE_START:
            fs = c["first_state"]
            extra = (f": {fs['negative_directions']} unstable directions at g = "
                     f"{fs['g']:.5f} (row 0)")
        if c["status"] == UNRESOLVED:
            cp = c["critical_point"]
            rel = cp["g_c"] / cp["g_cr_stroh"] - 1
            extra = (f": its FE critical point g_c = {cp['g_c']:.5f} (m = {cp['m']}) lies "
                     f"{100 * abs(rel):.1f} % {'below' if rel < 0 else 'above'} the Stroh "
                     f"threshold {cp['g_cr_stroh']:.5f} (m_cr = {cp['m_cr_stroh']}), no "
                     f"discretisation error but a mode of the mesh (run.json critical_point)")
            if c.get("answered_by"):
                a = c["answered_by"]
                extra += f"; the case on the {a['mesh']} mesh: `{a['case']}`"
        return f"{head}: {c['status_text']}{extra}; no finding."
    k = c["koiter"]
    if k and k["g_c"] is not None:
        b = f" (Koiter quartic b = {k['quartic']:.4g})" if k["quartic"] is not None else ""
        onset = f"the onset at g_c = {c['g_c']:.5f} (m = {c['m']}) is {k['type']}{b}"
    else:
        onset = f"no Koiter analysis ({k['type']})" if k else "no Koiter analysis"
    w = c["wrinkle"]
    sector = "on the full disk" if c["status"] == OK else \
        "in the symmetric sector only (half-disk-only run: not a full-disk result)"
    if w["stable"]:
        s = w["segment"]
        txt = (f"the smooth wrinkle is stable {sector} from {_seg_text(s)}, "
               f"{_pct(w['rel_to'])} past g_c")
        if "lost" in w:
            txt += f"; stability is lost at {_event_text(w['lost'])}"
        else:
            txt += f" ({w['ends']})"
    else:
        txt = f"the primary branch is unstable {sector} past its first state"
        if w["segment"]:
            txt += f" (the critical state, row {w['segment']['rows'][0]})"
        if "lost" in w:
            txt += f"; stability is lost at {_event_text(w['lost'])}"
    pb = c.get("primary_branch")
    if pb:
        txt += (f"; the primary branch is computed over g = {pb['g'][0]:.5f} to "
                f"{pb['g'][1]:.5f}, delta_r up to {_small(pb['delta_r_max'])} (rows "
                f"{pb['rows'][0]}-{pb['rows'][1]}, run {c['run_status']})")
    later = w["later_segments"]
    if later:
        txt += ("; the primary branch is stable again at " +
                "; ".join(_seg_text(s) for s in later))
    segs = c["stable_segments"] if c["status"] == OK else \
        c["stable_segments_symmetric_sector"]
    sec = [s for s in segs if s["branch"] == 1]
    sb = c["switched_branch"]
    if sb and sb["kind"] in ("fold", "subcritical_onset", "antisymmetric_bifurcation"):
        txt += f"; no switched branch ({sb['kind'].replace('_', ' ')}: {sb['message']})"
    elif sb:
        kind = sb["kind"]
        label = "secondary branch" if kind in ("secondary", "unclassified") else \
            f"switched branch (retraces the {kind.replace('_', ' ')})"
        if kind == "unclassified":
            label += " (not checked against the primary)"
        touch = next((e for e in c["events"] if e["branch"] == 1 and e["type"] == "contact"),
                      None)
        if touch is not None and touch["g"] is not None:
            label += (f" (its run ended: {sb['status']}; the free boundary touches itself at "
                      f"g = {touch['g']:.5f}, delta_r {touch['delta_r']:.4f}, "
                      f"{touch['source']})")
        elif sb.get("status"):
            label += f" (its run ended: {sb['status']})"
        if sec:
            txt += f"; {label}: stable at " + "; ".join(_seg_text(s) for s in sec)
        elif c.get("first_row_switched") is not None:
            txt += f"; {label}: no stable state past its start"
    cont = (c.get("primary_continued") or {}).get("segments")
    if cont:
        txt += (f"; the primary branch followed on in the snap run past this run's end (delta_r "
                f"{c['primary_continued']['reach']:.4f}) is stable again at "
                + "; ".join(_seg_text(s) for s in cont))
    land = [s for s in segs if s["branch"] in LANDED]
    if land:
        barrier = samples_where(c.get("after_snap") or {})
        txt += (f"; the landed state after the snap (followed up and down in g{barrier}) is "
                f"stable at " + "; ".join(_seg_text(s) for s in land))
    if c.get("below_g_c"):
        low = min(c["below_g_c"], key=lambda b: b["g"][0])
        txt += (f"; stable buckled states below g_c, where the radial state is stable too, on "
                f"{len(c['below_g_c'])} segment(s), down to g = {low['g'][0]:.5f} (branch "
                f"{low['branch']}, within rows {low['rows'][0]}-{low['rows'][1]}"
                + (f" of {low['run']}" if low.get("run") else "") + ")")
    if c.get("eigen_check_failures"):
        n = c["eigen_check_failures"]
        txt += (f"; {n} state{'' if n == 1 else 's'} with eigen_check 0 (the negative "
                "eigenvalues found are not as many as the inertia counts)")
    interp = [e for e in c["events"] if e["interpolated"]]
    if interp:
        txt += (f"; {len(interp)} event crossing(s) interpolated, not located")
    return f"{head}: {onset}; {txt}."


def _trend_text(t: dict) -> str:
    missing = f"; no finding at {', '.join(t['no_finding'])}" if t["no_finding"] else ""
    if not t["alpha_gamma"]:
        return f"alpha_R = {t['alpha_R']:g}: no full-disk finding{missing}."
    pairs = ", ".join(f"{ag:g}: {_pct(r)}"
                      + (" (default mesh)" if ag in t.get("default_mesh", ()) else "")
                      for ag, r in zip(t["alpha_gamma"], t["stable_range_rel"]))
    low = ", ".join(f"{ag:g}" for ag in t["below_g_c"]) or "none"
    return (f"alpha_R = {t['alpha_R']:g}: stable range of the smooth wrinkle (g_to/g_c - 1) "
            f"against alpha_gamma ({pairs}): {t['trend']}; stable buckled states below g_c "
            f"at alpha_gamma: {low}{missing}.")


def answer_markdown(data: dict) -> str:
    """The docs page's generated block: the answer, case by case, and the comparisons."""
    L = ["Generated by paper/findings.py from the run files (paper/figures/findings.json); "
         "stability is that of the full disk (both symmetry sectors of the half disk); a run "
         "without the antisymmetric sector is reported as half-disk-only, a failed run or one "
         "whose first state is already unstable as such, never as a finding.  Rows are the "
         "0-based data rows of the run's observables.csv.", ""]
    counts = ", ".join(f"{n} {STATUS_TEXT[s]}" for s, n in sorted(data["counts"].items()))
    L += ["## The answer in short", ""] + glance_markdown(data) + [""]
    L += ["## Cases", "", f"Cases: {len(data['cases'])} ({counts}).", ""]
    L += [rotation_text(data["rotation_rule"]), ""]
    groups = [("The paper's two cases", "paper"), ("The grid (coarse mesh)", "grid"),
              ("Grid points on the default mesh", "gaps"),
              ("Strain stiffening (Gent)", "stiffening"),
              ("The presets wild type and LIS1", "presets")]
    for title, s in groups:
        L += [f"## {title}", ""]
        L += [f"* {case_sentence(c)}" for c in data["cases"] if c["sets"][0] == s]
        L.append("")
    comp = data["comparisons"]
    L += ["## Comparisons, as computed", ""]
    L += [f"* {_trend_text(t)}" for t in comp["alpha_gamma_at_fixed_alpha_R"]]
    for st in comp["stiffening"]:
        vals = ", ".join(f"{m}: {_pct(r)}" for m, r in zip(st["materials"],
                                                          st["stable_range_rel"]))
        longer = ", ".join(
            f"{m} {'longer' if b else 'not longer' if b is not None else 'no finding'}"
            for m, b in zip(st["materials"][1:], st["longer_than_reference"]))
        L.append(f"* Strain stiffening at `{st['reference']}`: stable range {vals}; "
                 f"against neo-Hookean: {longer}.")
    p = comp["presets"]
    if p is None or OK not in p["status"] or p["status"][0] != p["status"][1]:
        st = "not computed" if p is None else ", ".join(
            f"{n}: {STATUS_TEXT[s]}" for n, s in zip(p["cases"], p["status"]))
        L.append(f"* Wild type against LIS1: no comparison ({st}).")
    else:
        L.append(
            f"* Wild type (alpha_gamma = {p['alpha_gamma'][0]:.4g}) against LIS1 "
            f"(alpha_gamma = {p['alpha_gamma'][1]:.4g}): onset {p['koiter'][0]} / "
            f"{p['koiter'][1]}, m = {p['m'][0]} / {p['m'][1]}, g_c = {_n(p['g_c'][0])} / "
            f"{_n(p['g_c'][1])}, stable range {_pct(p['stable_range_rel'][0])} / "
            f"{_pct(p['stable_range_rel'][1])}.")
    for m in comp["mesh"]:
        where = f"({m['alpha_R']:g}, {m['alpha_gamma']:g})"
        if None in m["stable_range_rel"]:
            L.append(f"* Mesh at {where}: no comparison (coarse: "
                     f"{STATUS_TEXT[m['status'][0]]}; default: {STATUS_TEXT[m['status'][1]]}).")
        else:
            L.append(f"* Mesh at {where}: stable range of the smooth wrinkle "
                     f"{_pct(m['stable_range_rel'][0])} (coarse), "
                     f"{_pct(m['stable_range_rel'][1])} (default).")
    L.append("")
    L += ["## After the snap, hysteresis", ""]
    snaps = [c for c in data["cases"] if c.get("after_snap")]
    if snaps:
        for c in snaps:
            a = c["after_snap"]
            tr, tf = a.get("thickness_ridge"), a.get("thickness_furrow")
            cortex = "" if tr is None or tf is None else (
                f"; cortical thickness {_n(tr, 4)} at the gyri, {_n(tf, 4)} at the sulci: "
                + ("thinner at the sulci" if tf < tr else "not thinner at the sulci"))
            pairs = a.get("contact_pairs")
            touch = "" if pairs is None else (
                f"; in self-contact ({pairs:.0f} barrier pairs active, smallest distance "
                f"{_n(a.get('min_distance'), 3)})" if pairs > 0 else
                f"; no self-contact (smallest distance {_n(a.get('min_distance'), 3)})")
            L.append(f"* {_where(c)}: landed at delta_r = {_n(a.get('delta_r'), 4)}, "
                     f"{a.get('negative_directions')} unstable directions "
                     f"({a.get('stability')}), {a.get('sulci')} sulci (furrows deeper than "
                     f"the mean radius; wavenumber m = {a.get('m_dominant')}){touch}{cortex} "
                     f"({a.get('run')}"
                     + (", on the full disk" if a.get("domain") == "disk" else "")
                     + samples_where(a) + relaxed_where(a) + ")." + slide_text(a.get("move"))
                     + primary_text(a)
                     + relax_check_text(a.get("relax_check")))
    reasons = sorted({c["after_snap_reason"] for c in data["cases"]
                      if c["status"] in (OK, HALF) and not c.get("after_snap")})
    for r in reasons:
        n = sum(1 for c in data["cases"] if c["after_snap_reason"] == r)
        L.append(f"* {n} case{'' if n == 1 else 's'}: {r}.")
    for c in data["cases"]:
        h = c.get("hysteresis")
        if h:
            if h.get("width") is not None:
                L.append(f"* {_where(c)}: the organoid snaps at g = {_n(loop_top(h))}; the "
                         f"landed state, followed down in g, loses stability at g = "
                         f"{_n(h['g_down'])}: a hysteresis loop of width {_n(h['width'])} "
                         "in g (both states stable in between).")
            elif h.get("overlap") is False:
                L.append(f"* {_where(c)}: the organoid snaps at g = {_n(loop_top(h))}; the "
                         f"landed state, followed down in g, loses stability at g = "
                         f"{_n(h['g_down'])}, above that: the two are never stable at the "
                         "same g, no hysteresis loop.")
            elif h.get("g_turn") is not None:
                L.append(f"* {_where(c)}: the organoid snaps at g = {_n(loop_top(h))}; the "
                         "landed state, followed down in g, stays stable to g = "
                         f"{_n(h['g_turn'])}, where the full disk's path turns back along "
                         "the pattern's rotation (its states past it retrace those before "
                         "it): no end of the loop there, which is at least "
                         f"{_n(loop_top(h) - h['g_turn'])} wide in g.")
            elif h.get("g_unstable_at") is not None:
                L.append(f"* {_where(c)}: the organoid snaps at g = {_n(loop_top(h))}; the "
                         "landed state, followed down in g, is stable to g = "
                         f"{_n(h['g_stable_to'])} and unstable at its next state, g = "
                         f"{_n(h['g_unstable_at'])}, with no event located between: the "
                         "loop's lower end lies in that bracket.")
            elif h.get("g_stable_to") is not None:
                L.append(f"* {_where(c)}: the organoid snaps at g = {_n(loop_top(h))}; the "
                         "landed state, followed down in g, stays stable to g = "
                         f"{_n(h['g_stable_to'])}, where that run ended "
                         f"({h.get('down_status')}): the loop is at least "
                         f"{_n(loop_top(h) - h['g_stable_to'])} wide in g.")
            elif h.get("g_radial") is not None:
                L.append(f"* {_where(c)}: the landed state at g = {_n(h.get('g_up'))}, "
                         "followed down in g, stays stable back to the radial state at g = "
                         f"{_n(h['g_radial'])}: it lies on the wrinkle that grows from the "
                         "onset continuously, no hysteresis loop.")
    hr = sorted({c["hysteresis_reason"] for c in data["cases"]
                 if c["status"] in (OK, HALF) and c.get("hysteresis") is None})
    for r in hr:
        L.append(f"* Hysteresis: {r}.")
    if data.get("phase_hold"):
        L.append(f"* {phase_hold_text(data['phase_hold'])}")
    loops = sorted((r["alpha_R"], r["alpha_gamma"], r["width"])
                   for r in _coarse_first([r for r in data["glance"]["rows"] if r["landed"]])
                   if r["loop"] in LOOP_KNOWN)
    for aR in sorted({a for a, _, _ in loops}):
        row = [(ag, w) for a, ag, w in loops if a == aR]
        L.append(f"* Width of the hysteresis loop against alpha_gamma at alpha_R = {aR:g} "
                 f"({LOOP_MESHES}, the presets included; 0: no loop): "
                 + ", ".join(f"{ag:.4g}: {_n(w)}" for ag, w in row)
                 + f": {monotone([w for _, w in row])}.")
    L += ["", "## Self-contact along the branch (IPC barrier)", ""]
    for c in data["cases"]:
        k = c.get("contact")
        if not k:
            continue
        if not k["states_in_contact"]:
            L.append(f"* {_where(c)}: no state of the branch in contact ({k['states']} "
                     f"states, smallest distance {_n(k['min_distance'], 4)}; {k['run']}).")
            continue
        stable = "; ".join(f"g = {_n(sg['g'][0])} to {_n(sg['g'][1])} (rows {sg['rows'][0]}"
                           f"-{sg['rows'][1]})" for sg in k["stable_in_contact"]) or "none"
        L.append(f"* {_where(c)}: in contact from g = {_n(k['g_first'])} (delta_r "
                 f"{_n(k['delta_r_first'], 4)}, row {k['first_row']}); "
                 f"{k['states_in_contact']} of {k['states']} states in contact, up to "
                 f"{k['pairs_max']:.0f} barrier pairs, smallest distance "
                 f"{_n(k['min_distance'], 4)}, {k['self_intersecting_states']} states "
                 f"self-intersecting; stable in contact (full disk): {stable} ({k['run']}).")
    comp_snap = data["comparisons"].get("snap_mesh") or []
    if comp_snap:
        L += ["", "## After the snap: coarse against default mesh", ""]
    for m in comp_snap:
        a = m["landed"]

        def pair(key, digits=5):
            return " / ".join("-" if v is None else (f"{v:.0f}" if key in (
                "sulci", "m_dominant", "contact_pairs", "negative_directions")
                else f"{v:.{digits}f}") for v in a[key])
        L.append(f"* ({m['alpha_R']:g}, {m['alpha_gamma']:g}), coarse / default "
                 f"({m['dofs'][0]} / {m['dofs'][1]} dofs): stability lost at g = "
                 f"{pair('g_loss')}; landed at g = {pair('g')} with delta_r "
                 f"{pair('delta_r', 4)}, {pair('sulci')} sulci deeper than the mean radius "
                 f"(wavenumber m = {pair('m_dominant')}), "
                 f"{pair('negative_directions')} unstable directions, cortex "
                 f"{pair('thickness_ridge', 3)} at the gyri and {pair('thickness_furrow', 3)} "
                 f"at the sulci ("
                 + " / ".join("thinner at the sulci" if t else "not thinner at the sulci"
                              if t is not None else "-" for t in m["thinner_at_sulci"])
                 + f"), {pair('contact_pairs')} barrier pairs; followed down in g, stable to "
                 f"g = " + " / ".join(_n(v) for v in m["g_stable_to"]) + ".")
    if data.get("landing_convergence"):
        L += ["", "## After the snap: the landed state on refined meshes", ""]
        L += landing_table(data["landing_convergence"]) + [""]
        L += [f"* {resolved_sentence(data['landing_convergence'], 'above')}"]
    for c in data.get("landing_convergence", []):
        L.append(f"* {landing_text(c)}")
    for m in data.get("landing_comparison", []):
        ways = " against ".join(
            f"refined {'at the furrows' if w == 'furrows' else 'in the whole cortex'}: "
            + ", ".join(str(x) for x in m["sulci"][w]) for w in sorted(m["sulci"],
                                                                   reverse=True))
        L.append(f"* ({m['alpha_R']:g}, {m['alpha_gamma']:g}) {m['mesh']}, the sulci of the "
                 f"landed state level by level, {ways}: "
                 + ("the same on the levels both have." if m["sulci_agree"] else
                    "not the same: refining only around the furrows changes the number of "
                    "sulci (furrows deeper than the mean radius), refining the whole cortex "
                    + ("keeps it" if len(set(m["sulci"].get("cortex", [0, 1]))) == 1
                       else "changes it too")
                    + _m_kept(m) + "."))
    L += [f"* {barrier_text(m)}" for m in data.get("barrier_comparison", [])]
    corners = corner_sentence([c for c in data.get("landing_convergence", [])
                               if c.get("corners", "raw") == "raw"])
    if corners:
        L.append(f"* {corners}")
    L += [f"* {corner_text(m)}" for m in data.get("corner_comparison", [])]
    L += [f"* {samples_text(m)}" for m in data.get("samples_comparison", [])]
    L += [f"* {samples_meshes_text(m)}" for m in data.get("samples_meshes", [])]
    snaps = sampled_snaps_text(data.get("sampled_snaps"))
    if snaps:
        L.append(f"* {snaps}")
    ends = lower_end_sentence(data.get("lower_ends"))
    if ends:
        L.append(f"* {ends}")
    for key, title, text in (
            ("refined_snaps", "The snap on a refined mesh", refined_snap_text),
            ("rank_comparison", "The same landing on other MPI ranks", rank_text),
            ("kappa_snaps", "The snap with another barrier stiffness", kappa_text),
            ("eigen_traces", "The lowest eigenvalue up to the loop's lower end", eigen_text)):
        if data.get(key):
            L += ["", f"## {title}", ""] + [f"* {text(r)}" for r in data[key]]
    L += ["", "![findings_bifurcation](FIG/findings_bifurcation.png)",
          "![findings_map](FIG/findings_map.png)",
          "![findings_convergence](FIG/findings_convergence.png)"]
    return "\n".join(L)


def same(flag, where: str) -> str:
    """Whether the sulci are the same on every level/mesh, in words."""
    return {True: f"the same on every {where}", False: f"not the same on every {where}",
            None: f"not known on every {where}: one did not land"}[flag]


def _fit_text(fit: dict, digits: int) -> str:
    """richardson's fit in words."""
    return (f"the last three levels fit an error C h^p with p = {fit['order']:.2f}, "
            f"extrapolated limit {fit['limit']:.{digits}f}")


def landing_text(c: dict) -> str:
    """One case of the landed state's refinement study in words."""
    lv = c["levels"]

    def seq(key, digits=5):
        return ", ".join("-" if v[key] is None else (
            f"{v[key]:.0f}" if key in ("sulci", "contact_pairs", "dofs", "m_dominant")
            else f"{v[key]:.{digits}f}") for v in lv)

    def incs(key, digits=1):
        return ", ".join("-" if x is None else f"{x:+.{digits}e}" for x in c[key])

    stable = ", ".join("stable" if v["stable"] else "not stable" if v["status"] == "landed"
                       else f"not landed (the descent {v['descent_status']}"
                       + (f": {v['descent_message']}" if v["descent_message"] else "") + ")"
                       for v in lv)

    def at(way):
        return ", ".join(v[f"{way}_lost_at"] or "-" for v in lv)
    polished = ", ".join(("an equilibrium" + (f" ({v['descent_steps']} descent steps)"
                                               if v["descent_steps"] else ""))
                         if v["start_polished"] else
                         f"no equilibrium ({v['descent_steps']} descent steps)"
                         for v in lv[1:])
    shrink_ = {True: "they shrink", False: "they do not shrink",
               None: "too few to say whether they shrink"}[c["increments_shrink_delta_r"]]
    q = c.get("increment_ratio_delta_r")
    if q is not None:
        shrink_ += (f", the last two in the ratio {q:.2f}; h halves from level to level, so "
                    "that a ratio of 0.5 or less is first-order convergence")
    fit = (c.get("extrapolated") or {}).get("delta_r")
    if fit:
        shrink_ += f"; {_fit_text(fit, 4)}"
    fit_down = (c.get("extrapolated") or {}).get("g_down")
    fit_down = f"; the lower ends: {_fit_text(fit_down, 5)}" if fit_down else ""
    thinner = ", ".join("-" if v["thickness_furrow"] is None or v["thickness_ridge"] is None
                        else ("yes" if v["thickness_furrow"] < v["thickness_ridge"] else "no")
                        for v in lv)
    where = {"furrows": "refined at the landed state's furrows",
             "cortex": "refined in the whole cortex"}[c.get("refined", "furrows")]
    if c.get("barrier") == "run":
        where += ", the run's IPC barrier kept on every level"
    if c.get("corners") == "clamped":
        where += ", stability judged with the barrier's corners clamped"
    share = [v for v in lv if v.get("down_loss_corners") is not None]
    share = "" if not share else (
        "; where the landed branch followed down first has an unstable state, the "
        "barrier's corners alone make "
        + ", ".join("-" if v.get("down_loss_corners") is None else
                    f"{v['down_loss_corners']} of its {v['down_loss_directions']}"
                    if c.get("corners") == "raw" else
                    f"{v['down_loss_corners']} more than its {v['down_loss_directions']}"
                    for v in lv) + " unstable directions (level by level)")
    return (f"({c['alpha_R']:g}, {c['alpha_gamma']:g}) {c['mesh']} `{c['case']}` ({where}), "
            "levels "
            f"{', '.join(str(v['level']) for v in lv)} ({seq('dofs')} dofs, h_min "
            f"{seq('h_min', 4)}; study {c['status']}): at g = {_n(lv[0]['g_snap'])} the "
            f"landed state is {stable}; the carried state is {polished or '-'} on the refined "
            f"meshes; sulci {seq('sulci')} ({same(c['same_sulci'], 'level')}); delta_r "
            f"{seq('delta_r', 4)} (increments "
            f"{incs('increments_delta_r')}: {shrink_}); energy {seq('energy', 6)} "
            f"(increments {incs('increments_energy')}); cortex at the gyri "
            f"{seq('thickness_ridge', 3)}, at the sulci {seq('thickness_furrow', 3)} (thinner "
            f"at the sulci: {thinner}); barrier pairs {seq('contact_pairs')}; followed up in "
            f"g it loses stability at g = {seq('g_up_lost')} ({at('up')}); followed down "
            f"in g it loses stability at g = {seq('g_down')} ({at('down')}), a loop of width "
            f"{seq('width')} (increments {incs('increments_width')}{fit_down})"
            + "".join(f"; on level {v['level']} the branch followed down ended "
                      f"({v['down_status']}) at g = {_n(v['g_stable_to'])}, stable to there"
                      for v in lv if v["g_down"] is None and v["g_stable_to"] is not None
                      and v.get("g_unstable_at") is None and v.get("g_turn") is None)
            + "".join(f"; on level {v['level']} the branch followed down is stable to g = "
                      f"{_n(v['g_turn'])}, where its path turns back along the pattern's "
                      "rotation (no end of the loop)"
                      for v in lv if v.get("g_turn") is not None)
            + "".join(f"; on level {v['level']} the branch followed down is stable to g = "
                      f"{_n(v['g_stable_to'])} and unstable at its next state, g = "
                      f"{_n(v['g_unstable_at'])}, no event located between"
                      for v in lv if v["g_down"] is None and v.get("g_unstable_at") is not None)
            + "".join(f"; on level {v['level']} the branch followed down stays stable back "
                      f"to the radial state at g = {_n(v['g_radial'])} (no loop: the landed "
                      "state lies on the wrinkle grown from the onset continuously)"
                      for v in lv if v.get("g_radial") is not None)
            + share + ".")


# the last refinement changes a number by at most this fraction of it: resolved
RESOLVED_DELTA_R, RESOLVED_WIDTH = 0.01, 0.1


def resolved(values: list, fraction: float) -> bool | None:
    """Whether the last two levels' values agree to `fraction` of the last (None: fewer
    than two, or one of them missing)."""
    if len(values) < 2 or values[-1] is None or values[-2] is None:
        return None
    return abs(values[-1] - values[-2]) <= fraction * abs(values[-1])


def level_widths(c: dict) -> list:
    """The loop width of every level of a study (0 where its landed branch goes back to the
    radial state or loses its stability above the snap's g: no loop)."""
    return [0.0 if v.get("g_radial") is not None or v.get("overlap") is False else v["width"]
            for v in c["levels"]]


def resolved_sentence(studies: list[dict], table: str = "on the answer page") -> str:
    """How many of the refinement studies of the landed state resolve its delta_r and its
    loop width; where their table is."""
    cortex = answer_studies(studies, "cortex")
    dr = [c["case"] for c in cortex
          if resolved([v["delta_r"] for v in c["levels"]], RESOLVED_DELTA_R)]
    w = [c["case"] for c in cortex if resolved(level_widths(c), RESOLVED_WIDTH)]
    return (f"Of the {len(cortex)} landed states refined in the whole cortex"
            + answer_barrier_text(cortex) + ", the last "
            f"refinement moves delta_r by at most {RESOLVED_DELTA_R:.0%} in {len(dr)} and "
            f"the hysteresis width by at most {RESOLVED_WIDTH:.0%} in {len(w)}"
            + (f" ({', '.join(f'`{n}`' for n in w)})" if w else "") + f"; the table is {table}.")


def _m_kept(m: dict) -> str:
    """Of a landing comparison: whether the dominant wavenumber stays on every level."""
    ms = {x for w in m.get("m", {}).values() for x in w}
    return (f"; the dominant wavenumber is m = {ms.pop()} on every level of both"
            if len(ms) == 1 and None not in ms else "")


def landing_table(studies: list[dict]) -> list[str]:
    """The refinement studies of the landed state, one row each (the answer page)."""
    def seq(c, key, fmt):
        return ", ".join("-" if v[key] is None else format(v[key], fmt) for v in c["levels"])

    def mark(ok):
        return {True: "yes", False: "no", None: "-"}[ok]
    L = [f"The last refinement resolves delta_r when it changes it by at most "
         f"{RESOLVED_DELTA_R:.0%}, the loop width by at most {RESOLVED_WIDTH:.0%}; a level "
         "whose landed branch goes back to the radial state, or loses its stability above "
         "the loss the organoid snapped from, has no loop (0 here).  The refined levels "
         "relax the landed state at level 0's g_snap and measure their loop from level 0's "
         "loss (the branch before the snap is not recomputed on them): their widths test "
         "the loop's lower end.", "",
         "| case | refined | dofs | sulci | delta_r | resolved | loop width | resolved | "
         "loses stability going up at g |", "|---|---|---|---|---|---|---|---|---|"]
    for c in studies:
        widths = level_widths(c)
        width = ", ".join("-" if w is None else f"{w:.4f}" for w in widths)
        how = c["refined"] + (", run's barrier" if c.get("barrier") == "run" else "") + (
            ", corners clamped" if c.get("corners", "raw") == "clamped" else "")
        how += "".join(f"; level {v['level']} did not land" for v in c["levels"]
                       if v["status"] != "landed")
        L.append(f"| `{c['case']}` | {how} | {seq(c, 'dofs', 'd')} | {seq(c, 'sulci', 'd')} "
                 f"| {seq(c, 'delta_r', '.4f')} "
                 f"| {mark(resolved([v['delta_r'] for v in c['levels']], RESOLVED_DELTA_R))} "
                 f"| {width} | {mark(resolved(widths, RESOLVED_WIDTH))} "
                 f"| {seq(c, 'g_up_lost', '.5f')} |")
    return L


def barrier_text(m: dict) -> str:
    """One barrier comparison (barrier_comparison) in words."""
    def shares(key):
        def part(v, what):
            return f"{what} -" if v is None else f"{what} {v:+.4f}"
        return "; ".join(f"level {k}: " + part(x["mesh"], "the mesh") + ", "
                         + part(x["barrier"], "the barrier")
                         for k, x in zip(m["levels"][1:], m[f"share_{key}"]))
    return (f"({m['alpha_R']:g}, {m['alpha_gamma']:g}) {m['mesh']}, the landed state refined "
            f"in the whole cortex with each mesh's own IPC barrier (`{m['cases']['mesh']}`, "
            f"dhat {_nums(m['dhat']['mesh'], '.2e')}) and with the run's barrier kept "
            f"(`{m['cases']['run']}`, dhat {_nums(m['dhat']['run'], '.2e')}), levels "
            f"{', '.join(map(str, m['levels']))}: sulci {_nums(m['sulci']['mesh'], 'd')} against "
            f"{_nums(m['sulci']['run'], 'd')}; delta_r {_nums(m['delta_r']['mesh'], '.4f')} "
            f"against {_nums(m['delta_r']['run'], '.4f')}; hysteresis width "
            f"{_nums(m['width']['mesh'], '.4f')} against {_nums(m['width']['run'], '.4f')}. "
            f"The width's change at each level split into the mesh's share (from the level "
            f"before, the run's barrier kept) and the barrier's (how much the two ways' "
            f"difference grows from the level before), which add up to it: "
            f"{shares('width')}.")


def landing_short(c: dict) -> str:
    """The landed state's refinement study in one sentence (the README)."""
    lv = c["levels"]

    def seq(key, digits):
        return ", ".join("-" if v[key] is None else f"{v[key]:.{digits}f}" for v in lv)

    def fit(key, digits):
        x = (c.get("extrapolated") or {}).get(key)
        return f" ({_fit_text(x, digits)})" if x else ""
    where = {"furrows": "at its furrows", "cortex": "of the whole cortex"}[
        c.get("refined", "furrows")]
    if c.get("barrier") == "run":
        where += " with the run's contact barrier kept"
    if c.get("corners") == "clamped":
        where += ", judged with the contact barrier's corners clamped"
    where += samples_where(c)
    corners = ", ".join("-" if v.get("down_loss_corners") is None else
                        f"{v['down_loss_corners']} of {v['down_loss_directions']}"
                        for v in lv)
    corners = ("" if c.get("corners") != "raw" or set(corners.split(", ")) == {"-"} else
               f" (the barrier's corners make {corners} of the unstable directions where "
               "the landed branch followed down loses stability)")
    return (f"The state after the snap at ({c['alpha_R']:g}, {c['alpha_gamma']:g}), "
            f"{c['mesh']} mesh and {len(lv) - 1} refinement{'' if len(lv) == 2 else 's'} "
            f"{where} "
            f"(`{c['case']}`): {seq('sulci', 0)} sulci "
            f"({same(c['same_sulci'], 'mesh')}), delta_r "
            f"{seq('delta_r', 4)}{fit('delta_r', 4)}, "
            f"{'stable on every mesh' if c['all_stable'] else 'not stable on every mesh'}, "
            f"hysteresis width {seq('width', 4)}{corners}; followed down it loses "
            f"stability at g = {seq('g_down', 5)}{fit('g_down', 5)}.")


def convergence_markdown(data: dict) -> str:
    """The refinement study's increments in words (docs/results/beyond.md)."""
    L = ["Generated by paper/findings.py from paper/figures/adapt_summary.csv "
         "(the levels of the table above)."]
    for c in data["convergence"]:
        lv = c["levels"]
        gs = ", ".join(f"{_n(v['g_stability_lost'], 6)}"
                       f"{' (interpolated)' if v['stability_lost_interpolated'] else ''}"
                       for v in lv)
        gf = ", ".join(_n(v["g_fold"], 6) for v in lv)
        inc_s = ", ".join("-" if x is None else f"{x:+.1e}"
                          for x in c["increments_stability_lost"])
        inc_f = ", ".join("-" if x is None else f"{x:+.1e}" for x in c["increments_fold"])
        touch = ""
        if c.get("contact", "none") != "none":
            gc = ", ".join(_n(v["g_contact"], 6) for v in lv)
            inc_c = ", ".join("-" if x is None else f"{x:+.1e}"
                              for x in c["increments_contact"])
            touch = (f"; with {c['contact']} self-contact, first in contact at g = {gc} "
                     f"(increments {inc_c})")
        L.append(f"\n* ({c['alpha_R']:g}, {c['alpha_gamma']:g}) `{c['case']}`, stability in "
                 f"the {c['stability']}: loss of stability at g = {gs} over levels "
                 f"{', '.join(str(v['level']) for v in lv)} (increments {inc_s}); fold at "
                 f"g = {gf} (increments {inc_f}){touch}.")
    return "\n".join(L)


# ---- the answer at a glance, in words -------------------------------------------------------
def _ags(xs) -> str:
    return ", ".join(f"{x:.4g}" for x in xs)


def _list(xs) -> str:
    xs = list(xs)
    return xs[0] if len(xs) == 1 else ", ".join(xs[:-1]) + " and " + xs[-1] if xs else "none"


def _furrow_sulci_text(m: dict) -> str:
    """The end of the sentence on a point whose coarse and default meshes land on different
    numbers of sulci: what their refinements around the furrows do to that number."""
    furrow = [x for x in m.get("furrow_sulci") or [] if x]
    if any(len(set(x)) > 1 for x in furrow):
        return (", but not when refined around its furrows ("
                + " and ".join(", ".join(map(str, x)) for x in furrow)
                + "): the number of sulci the snap reaches there is not resolved by the "
                  "meshes computed.")
    return (": which folded state the snap reaches there depends on the mesh it is computed "
            "on, not only on its resolution.")


def short_text(q: dict) -> list[str]:
    """The short answer, one bullet per question of the issue, every number and every
    verdict from in_short (the glance rows)."""
    L = []
    on = q["onset"]
    delays = all(o["trend"] == "increasing" for o in on)
    switch = all(o["one_switch"] for o in on)
    L.append(
        "**Onset.** " + ("Surface tension delays the onset: at every alpha_R g_c rises with "
                         "alpha_gamma" if delays else
                         "g_c does not rise with alpha_gamma at every alpha_R") + " ("
        + "; ".join(f"alpha_R {o['alpha_R']:g}: g_c {o['g_c'][0]:.4f} at alpha_gamma "
                    f"{o['alpha_gamma'][0]:g} to {o['g_c'][-1]:.4f} at {o['alpha_gamma'][-1]:g}"
                    + ("" if o["trend"] == "increasing" else f", {o['trend']}") for o in on)
        + "). " + ("It also turns the onset subcritical: " if switch else "Koiter's type: ")
        + "; ".join(f"at alpha_R {o['alpha_R']:g} supercritical at alpha_gamma "
                    f"{_ags(o['supercritical']) or 'none'}, subcritical at "
                    f"{_ags(o['subcritical']) or 'none'}" for o in on)
        + " (the coarse mesh; the default mesh where the coarse one does not resolve the "
          "critical mode).")
    w = q["widest"]
    L.append(
        "**The smooth wrinkle** of the neo-Hookean cases is stable on the full disk "
        + ("at most -" if w is None else f"at most {_pct(w[0])} past g_c ({w[1]})"
           if not w[2] else f"furthest past g_c at {w[1]}: {_pct(w[0])}, where a slide of "
           "the pattern along the mesh ends it (a lower bound)")
        + ", and not at all past a subcritical onset; its stable range against alpha_gamma "
        + "; ".join(f"at alpha_R {t['alpha_R']:g}: {t['trend']}"
                    + (" (lower bounds at alpha_gamma "
                       + ", ".join(f"{ag:g}" for ag in t["lower_bounds"]) + ")"
                       if t["lower_bounds"] else "") for t in q["stable_range"])
        + " (coarse)."
        + (f"  At {_list(q['slides'])} the range ends where the pattern slides along the "
           "mesh (the snap there only rotates it): the continuum's range is longer."
           if q["slides"] else ""))
    free0 = q["zero_tension_free"]
    suppress = q["contact_alpha_gamma"] == [0.0]
    L.append(
        "**After the snap** the organoid lands on "
        + ("a stable state at every one of the " if q["all_stable"] else
           "a state, not a stable one at each, at every one of the ")
        + f"{q['landed']} cases computed.  It is in self-contact at {_list(q['contact'])}"
        + (" only, all at alpha_gamma = 0" if suppress else "")
        + ("" if not free0 else f" (not at {_list(free0)})") + "; its cortex is thinner at "
        + "the sulci than at the gyri, as the organoid experiments report, at "
        + _list(q["thinner"]) + (" (the same states)" if q["thinner_is_contact"] else "")
        + ", and thicker at the sulci everywhere else"
        + (" (on every level of their whole-cortex refinements too)"
           if q["refined_keep_contact"] and q["refined_keep_thinner"] else
           " (on the unrefined meshes: a whole-cortex refinement changes "
           + " and ".join(k for k, ok in (("the self-contact", q["refined_keep_contact"]),
                                          ("the thinning", q["refined_keep_thinner"]))
                          if not ok) + " somewhere)") + "."
        + (f"  With alpha_gamma {_ags([a for a in q['free_alpha_gamma'] if a > 0])} no landed "
           "state touches itself: surface tension suppresses the self-contact of the folds "
           "and, with it, the thinning at the sulci." if suppress and q["thinner_is_contact"]
           else ""))
    few, more, shifted = q["fewer_sulci"], q["more_sulci"], q["shifted"]
    if few or more or shifted:
        def pts(xs):
            return ", ".join(
                f"{f['point']} ({f['sulci']} sulci, m = {f['m']}"
                + ("" if f.get("relax_sulci") is None else
                   f"; organoid relax from the same start at the same g lands on "
                   f"{f['relax_sulci']}") + ")" for f in xs)
        L.append(
            "**Rerouted folds.** "
            + ("The landed state's wavenumber is the onset's except at "
               + ", ".join(f"{f['point']} (m = {f['m_onset']} at the onset, "
                           f"{f['m_landed']} landed)" for f in shifted) + ". "
               if shifted else "The landed state keeps the onset's wavenumber everywhere. ")
            + ("Where it has fewer sulci than its wavenumber the folds localise: " + pts(few)
               + (", all at alpha_gamma = 0" if all(f["alpha_gamma"] == 0 for f in few)
                  else "") + ". " if few else "")
            + ("More sulci than its wavenumber (a pattern of mixed wavenumbers): "
               + pts(more) + ". " if more else "")
            + ("Every other landed state has as many sulci as its wavenumber. "
               if few or more else "")
            + " ".join(
                f"At {m['point']} the coarse and the default mesh land on "
                f"{m['sulci'][0]} and {m['sulci'][1]} sulci"
                + ("" if None in m["refined_sulci"] else
                   f", each kept when its own mesh is refined in the whole cortex "
                   f"({', '.join(map(str, m['refined_sulci'][0]))} and "
                   f"{', '.join(map(str, m['refined_sulci'][1]))})"
                   if all(len(set(x)) == 1 for x in m["refined_sulci"]) else
                   ", changed by refinement")
                + _furrow_sulci_text(m)
                for m in q["meshes"] if not m["same"]))
    lo = q["loops"]
    if lo["supercritical"] and lo["subcritical"]:
        L.append(
            "**Hysteresis.** " + ("Every subcritical onset has a wider loop" if
                                  lo["subcritical_wider"] else "Subcritical onsets do not all "
                                  "have wider loops")
            + f" ({min(lo['subcritical']):.5f} to {max(lo['subcritical']):.5f} in g: "
            + _list(lo["cases"]["subcritical"]) + ") than "
            + ("every supercritical one (" if lo["subcritical_wider"] else
               "the supercritical ones (")
            + f"{min(lo['supercritical']):.5f} to {max(lo['supercritical']):.5f}; "
            + LOOP_MESHES + "; 0: no loop)"
            + _finest_loops(lo["finest"], lo["subcritical_wider"]) + "."
            + (f"  At {_list(q['turns'])} the landed branch followed down turns back along "
               "the rotation before its loop ends: no width there." if q["turns"] else "")
            + (f"  At {_list(q['radial'])} the landed branch followed down goes back to "
               "the radial state stable: no loop."
               if q["radial"] else "")
            + (f"  At {_list(q['above'])} it loses its stability above the g the organoid "
               "snapped at: the two states are never stable at the same g, no loop."
               if q["above"] else ""))
    p = q["presets"]
    if p:
        wt, li = p["wild_type"], p["lis1"]

        def onset(r):
            return (f"a {r['onset']} onset at g_c = {r['g_c']:.4f} (m = {r['m']})"
                    + (f", its smooth wrinkle stable {_pct(r['stable_range_rel'])} past it"
                       if r["stable_range_rel"] else ", jumping at once"))

        def landed(r):
            return (f"{r['sulci']} sulci, delta_r {r['delta_r']:.3f}, "
                    + ("in self-contact" if r["contact"] else "no self-contact")
                    + (", thinner at the sulci" if r["thinner_at_sulci"] else
                       ", thicker at the sulci"))
        ratio_ = (li["width"] / wt["width"] if wt.get("loop") == li.get("loop") == "width"
                  and wt["width"] else None)
        L.append(
            f"**Wild type against LIS1.** Wild type has {onset(wt)}; LIS1 has {onset(li)}. "
            f"After the snap wild type lands on {landed(wt)}; LIS1 on {landed(li)}"
            + ("" if ratio_ is None else
               f"; LIS1's hysteresis loop ({li['width']:.5f}) is {ratio_:.0f} times wild "
               f"type's ({wt['width']:.5f})") + " (coarse)"
            + ("" if ratio_ is None or None in (wt["width_finest"], li["width_finest"]) else
               f"; on the finest level of their whole-cortex refinements the loops are "
               f"{li['width_finest']:.5f} and {wt['width_finest']:.5f}, LIS1's "
               f"{li['width_finest'] / wt['width_finest']:.1f} times wild type's") + ".")
    return L


def _finest_loops(f: dict, coarse_wider: bool = True) -> str:
    """The loop widths on the finest level of each case's whole-cortex refinement, and
    whether the subcritical ones are the wider there too (coarse_wider: whether they are on
    the meshes of the claim before it)."""
    xs = f["supercritical"] + f["subcritical"]
    if not f["supercritical"] or not f["subcritical"] or None in xs:
        return ""
    return (f"; on the finest level of each case's whole-cortex refinement (its own mesh "
            f"where it has none) the widths are "
            f"{min(f['subcritical']):.5f} to {max(f['subcritical']):.5f} (subcritical) and "
            f"{min(f['supercritical']):.5f} to {max(f['supercritical']):.5f} "
            "(supercritical), " + (
                ("so that it holds there too" if f["subcritical_wider"] else
                 "so that it does not hold there: the coarse mesh's loop widths are not "
                 "resolved") if coarse_wider else
                ("so that there every subcritical loop is the wider: the coarse mesh's loop "
                 "widths are not resolved" if f["subcritical_wider"] else
                 "so that it does not hold there either")))


def glance_table(rows: list[dict]) -> list[str]:
    """The glance rows as a markdown table."""
    def f(v, fmt):
        return "-" if v is None else format(v, fmt)

    def loop(r):
        if r["loop"] == "width":
            return f"{r['width']:.5f}"
        if r["loop"] == "turns":
            return f">= {r['width']:.5f} (turns along the rotation)"
        if r["loop"] == "above":
            return "none (its branch loses stability above the snap's g)"
        return "none (back to the radial state)" if r["loop"] == "radial" else "-"

    def refined(r):
        x = r["refined"]
        if x is None:
            return "-"
        return (f"{x['landed_levels']} of {x['levels']} levels: "
                f"{_pct(x['delta_r_change'])}, {_pct(x['width_change'])}")
    L = ["| point | mesh | onset | g_c (m) | smooth wrinkle stable past g_c | snaps at g "
         "| landed: sulci (m) | delta_r | self-contact | cortex at gyri / sulci | loop width "
         "in g | last whole-cortex refinement moves delta_r, loop width by |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["landed"]:
            at = r["g_loss"] if r.get("g_loss") is not None else r["g_snap"]
            snap = f"{at:.5f}" + (" (slides the pattern: a mesh effect)"
                                           if r["slide"] else " (onto the primary branch)"
                                           if r.get("on_primary") else "")
            land = f"{r['sulci']} ({r['m_landed']})" + ("" if r["stable"] else ", unstable")
            touch = "yes" if r["contact"] else "no" if r["contact"] is False else "-"
            cortex = (f"{f(r['thickness_ridge'], '.3f')} / {f(r['thickness_furrow'], '.3f')}"
                      + (" (thinner at the sulci)" if r["thinner_at_sulci"] else ""))
        else:
            snap, land, touch, cortex = "not computed", "-", "-", "-"
        L.append(f"| {r['point']} | {r['mesh']} | {r['onset'] or '-'} | {r['g_c']:.5f} "
                 f"({r['m']}) | {_pct(r['stable_range_rel'])} | {snap} | {land} "
                 f"| {f(r['delta_r'], '.4f')} | {touch} | {cortex} | {loop(r)} "
                 f"| {refined(r)} |")
    return L


def glance_markdown(data: dict, rows=None) -> list[str]:
    """The answer in short and its table (every row, or those `rows` selects)."""
    g = data["glance"]
    sel = g["rows"] if rows is None else [r for r in g["rows"] if rows(r)]
    return ([f"* {t}" for t in short_text(g["in_short"])]
            + [f"* **Competing states.** {competing_text(c)}"
               for c in data.get("competing", [])] + [""] + glance_table(sel))


def readme_markdown(data: dict) -> str:
    """The README's short summary: the answer in short, its table at the paper's two cases
    and the presets, the mesh convergence of the default mesh's landed states, where the
    rest is."""
    L = ["Generated by `paper/findings.py` from the committed runs "
         "(`paper/figures/findings.json`; `tests/test_findings.py` checks it):", ""]
    paper = {(aR, ag) for aR, ag in run_beyond.PAPER}
    L += glance_markdown(data, lambda r: r["preset"] is not None
                         or (r["alpha_R"], r["alpha_gamma"]) in paper)
    L += ["", "Mesh convergence of the state after the snap on the default mesh:", ""]
    L += [f"* {landing_short(c)}" for c in answer_studies(data.get("landing_convergence", []))
          if c["mesh"] == "default"]
    if data.get("landing_convergence"):
        L.append(f"* {resolved_sentence(data['landing_convergence'])}")
    ends = lower_end_sentence(data.get("lower_ends"))
    if ends:
        L.append(f"* {ends}")
    counts = ", ".join(f"{n} {STATUS_TEXT[s]}" for s, n in sorted(data["counts"].items()))
    L += ["", f"Over all {len(data['cases'])} cases: {counts}. Every case, the table at "
          "every point, the comparisons and the figures: "
          "[the answer past the threshold](docs/results/answer.md)."]
    return "\n".join(L)


# ---- the figures ----------------------------------------------------------------------------
STYLE = {"stable": "-", "unstable": "--", "symmetric_stable": ":", "unknown": ":"}
EVENT_MARK = {"fold": "X", "stability_lost": "o", "bifurcation": "s", "contact": "*",
              "crease_threshold": "D", "biot_threshold": "^"}
BRANCH_COLOR = {0: "tab:blue", 1: "tab:orange", 2: "tab:green", 3: "tab:green"}


def fig_bifurcation(data: dict, runs: Path, fig_dir: Path = FIG,
                    stem: str = "findings_bifurcation"):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    paper = [c for c in data["cases"] if c["alpha_R"] == 0.9 and c["alpha_gamma"] in (0.0, 0.5)
             and c["material"] == "neo-hookean" and c["mesh"] in ("coarse", "default")
             and not c.get("preset")]
    paper.sort(key=lambda c: (c["alpha_gamma"], c["mesh"] != "coarse"))
    fig, axes = plt.subplots(2, 2, figsize=(10.5, 7.6), squeeze=False)
    for ax, c in zip(axes.flat, paper):
        ax.set_title(f"alpha_R = {c['alpha_R']:g}, alpha_gamma = {c['alpha_gamma']:g}, "
                     f"{c['mesh']}\n{c['status_text']}", fontsize=9)
        ax.set_xlabel("g")
        ax.set_ylabel(r"$\Delta r$")
        ax.grid(alpha=0.3)
        if c["status"] == MISSING:
            continue
        rows = run_rows(runs / Path(c["runs"][0]).name)
        domain = c.get("domain") or "half"
        # the landed state after the snap, followed both ways (branches 2, 3 of its run,
        # which is the case's own run when that is a snap_ run)
        snap_run = next((runs / Path(r).name for r in c["runs"][1:]
                         if Path(r).name.startswith("snap_")), None)
        lines = {}
        if snap_run is not None:
            srows = run_rows(snap_run)
            rows = rows + [r for r in srows if r.get("branch") in ("2", "3")]
            # the primary branch followed on in the snap run past this run's end, from its
            # last state within this run's reach (findings primary_continued)
            k = (c.get("primary_continued") or {}).get("from_row")
            if k is not None:
                lines["0c"] = (0, [r for i, r in enumerate(srows)
                                   if r.get("branch", "0") == "0" and i >= max(k - 1, 0)])
        a = c.get("after_snap") or {}
        if a.get("g") is not None and a.get("delta_r") is not None:
            ax.plot(a["g"], a["delta_r"], "v", color="tab:green", ms=8, zorder=5)
        for b in (0, 1, 2, 3):
            lines[b] = (b, [r for r in rows if r.get("branch", "0") == str(b)])
        for b, rb in lines.values():
            if not rb:
                continue
            g = [float(r["g"]) for r in rb]
            dr = [float(r["delta_r"]) for r in rb]
            st = [row_stability(r, domain) for r in rb]
            start = 0
            for i in range(1, len(rb) + 1):
                if i == len(rb) or st[i] != st[start]:
                    sl = slice(start, min(i + 1, len(rb)))
                    ax.plot(g[sl], dr[sl], STYLE[st[start]], color=BRANCH_COLOR[b], lw=1.5)
                    start = i
        for e in c["events"]:
            if e["type"] in EVENT_MARK and e["g"] is not None and e["delta_r"] is not None:
                lost = e["type"] == "stability_lost"
                col = "tab:red" if lost else BRANCH_COLOR[e["branch"]]
                ax.plot(e["g"], e["delta_r"], EVENT_MARK[e["type"]], color=col,
                        ms=11 if lost else 6, zorder=4 if lost else 3,
                        mfc="none" if (e["interpolated"] or lost) else col)
        if c["g_c"]:
            ax.axvline(c["g_c"], color="0.6", lw=0.8, ls=":")
    handles = [Line2D([], [], color=BRANCH_COLOR[0],
                      label="primary branch (wrinkle; on past its run's end in the snap run)"),
               Line2D([], [], color=BRANCH_COLOR[1], label="switched branch"),
               Line2D([], [], color=BRANCH_COLOR[2], marker="v",
                      label="after the snap (contact): landed state and its branch"),
               Line2D([], [], color="k", ls="-", label="stable (full disk)"),
               Line2D([], [], color="k", ls="--", label="unstable"),
               Line2D([], [], color="k", ls=":",
                      label="stable in the symmetric sector, full disk not computed")]
    handles += [Line2D([], [], marker=m, ls="", color="tab:red" if t == "stability_lost"
                       else "k", mfc="none" if t == "stability_lost" else None,
                       label=t.replace("_", " ")) for t, m in EVENT_MARK.items()]
    handles.append(Line2D([], [], marker="o", ls="", mfc="none", color="k",
                          label="hollow: crossing interpolated"))
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    _save(fig, fig_dir / stem)


MAP_CATEGORIES = [  # (key, label, colour)
    ("ok_supercritical", "supercritical, full-disk stability", "tab:green"),
    ("ok_subcritical", "subcritical, full-disk stability", "tab:orange"),
    ("half_supercritical", "supercritical, half-disk-only", "#b9e3b9"),
    ("half_subcritical", "subcritical, half-disk-only", "#f7d3a8"),
    (UNSTABLE_START, STATUS_TEXT[UNSTABLE_START], "tab:red"),
    (UNRESOLVED, STATUS_TEXT[UNRESOLVED], "0.55"),
    (FAILED, STATUS_TEXT[FAILED], "0.35"),
    (RUNNING, STATUS_TEXT[RUNNING], "0.65"),
    (MISSING, STATUS_TEXT[MISSING], "white"),
]


def map_category(c: dict) -> str:
    if c["status"] in (OK, HALF):
        kind = (c["koiter"] or {}).get("type", "")
        kind = kind if kind in ("supercritical", "subcritical") else "subcritical"
        return ("ok_" if c["status"] == OK else "half_") + kind
    return c["status"] if c["status"] in dict((k, 0) for k, _, _ in MAP_CATEGORIES) \
        else FAILED


def fig_map(data: dict, fig_dir: Path = FIG, stem: str = "findings_map"):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch, Rectangle

    grid = [c for c in data["cases"] if "grid" in c["sets"]]
    aRs = sorted({c["alpha_R"] for c in grid})
    ags = sorted({c["alpha_gamma"] for c in grid})
    colour = {k: col for k, _, col in MAP_CATEGORIES}
    by_name = {c["case"]: c for c in data["cases"]}
    fig, ax = plt.subplots(figsize=(9.5, 4.6))
    shown_cats = set()
    for grid_case in grid:
        c = grid_case
        x, y = ags.index(c["alpha_gamma"]), aRs.index(c["alpha_R"])
        # where the coarse mesh does not resolve the critical mode, its default-mesh case
        # (answered_by) is the point's answer
        if c["status"] == UNRESOLVED and c.get("answered_by"):
            c = by_name[c["answered_by"]["case"]]
        cat = map_category(c)
        shown_cats.add(cat)
        ax.add_patch(Rectangle((x - 0.48, y - 0.46), 0.96, 0.92, fc=colour[cat], ec="k",
                               lw=0.6))
        lines = []
        w = c.get("wrinkle")
        if c["status"] in (OK, HALF, UNSTABLE_START) and c["m"] is not None:
            lines.append(f"m = {c['m']}")
        if w is not None:
            # the colour says whether it is the full disk's or the symmetric sector's
            lines.append(f"stable +{_pct(w.get('rel_to'))}" if w["stable"]
                         else "unstable past g_c")
            if w["later_segments"]:
                lines.append(f"stable again x{len(w['later_segments'])}")
        elif c["status"] == UNRESOLVED:
            lines.append("mesh does not\nresolve the mode")
        elif c["status"] not in (OK, HALF):
            lines.append(STATUS_TEXT[c["status"]].replace("first computed state already ",
                                                          "first state "))
        if c is not grid_case:
            lines.append(f"({c['mesh']} mesh)")
        dark = cat in (FAILED, UNSTABLE_START, "ok_supercritical")
        ax.text(x, y, "\n".join(lines), ha="center", va="center", fontsize=7.5,
                color="white" if dark else "black")
    ax.set_xlim(-0.5, len(ags) - 0.5)
    ax.set_ylim(-0.5, len(aRs) - 0.5)
    ax.set_xticks(range(len(ags)), [f"{v:g}" for v in ags])
    ax.set_yticks(range(len(aRs)), [f"{v:g}" for v in aRs])
    ax.set_xlabel(r"$\alpha_\gamma$")
    ax.set_ylabel(r"$\alpha_R$")
    ax.set_title("The smooth wrinkle over the grid (coarse mesh, or the default one where "
                 "the coarse one does not resolve the critical mode): onset type and stable "
                 "range (g_to/g_c - 1)", fontsize=9, wrap=True)
    used = shown_cats
    ax.legend(handles=[Patch(fc=col, ec="k", lw=0.6, label=lab)
                       for k, lab, col in MAP_CATEGORIES if k in used],
              loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    fig.tight_layout()
    _save(fig, fig_dir / stem)


def fig_convergence(data: dict, fig_dir: Path = FIG, stem: str = "findings_convergence"):
    """The landed state under refinement: delta_r and the loop's two ends against h_min for
    every refinement study at (0.9, 0), and the last refinement's move of the lower end for
    every study refined in the whole cortex, with self-contact and without."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    studies = [c for c in data.get("landing_convergence", [])
               if (c["alpha_R"], c["alpha_gamma"]) == (0.9, 0.0)]
    ends = data.get("lower_ends") or {}
    if not studies:
        return
    fig, axes = plt.subplots(1, 3, figsize=(13.5, 5.4))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, c in enumerate(studies):
        lv = [v for v in c["levels"] if v["status"] == "landed"]
        h = [v["h_min"] for v in lv]
        col = colours[k % len(colours)]
        way = c["refined"]
        if c.get("barrier") == "run":
            way += ", run's barrier"
        if c.get("corners") == "clamped":
            way += ", corners clamped"
        if not node_polyline(c):
            way += f", barrier on {c['samples']} points per edge"
        label = f"{c['mesh']}, {way}"
        # a study that repeats another with one choice changed is drawn thin on top
        thin = {"lw": 0.8, "ms": 3} if c.get("corners") == "clamped" else {}
        axes[0].plot(h, [v["delta_r"] for v in lv], "o-", color=col, label=label, **thin)
        for key, style in (("g_up_lost", "^-"), ("g_down", "v--")):
            pts = [(v["h_min"], v[key]) for v in lv if v[key] is not None]
            if pts:
                axes[1].plot(*zip(*pts), style, color=col,
                             label=label if key == "g_up_lost" else None, **thin)
        corner = [(v["h_min"], v["g_down"]) for v in lv if v["g_down"] is not None
                  and v.get("down_loss_corners") and v.get("down_loss_directions")
                  and v["down_loss_corners"] == v["down_loss_directions"]]
        if corner:
            axes[1].plot(*zip(*corner), "x", color="k", ms=9)
    axes[1].plot([], [], "kx", ms=9, label="lower end made by the barrier's corners")
    axes[0].set_ylabel(r"$\delta_r$ of the landed state")
    axes[1].set_ylabel("g where the landed branch loses stability")
    axes[1].plot([], [], "k^-", label="followed up (upper end)")
    axes[1].plot([], [], "kv--", label="followed down (lower end)")
    for ax in axes[:2]:
        ax.set_xscale("log")
        ax.invert_xaxis()
        ax.set_xlabel("h_min (refinement: to the right)")
        ax.set_title(r"$(\alpha_R, \alpha_\gamma) = (0.9, 0)$", fontsize=9)
    axes[0].legend(fontsize=7, frameon=False)
    # below the panel: its curves fill the whole of it
    axes[1].legend(fontsize=7, frameon=False, loc="upper center", bbox_to_anchor=(0.5, -0.16),
                   ncol=2)
    ax = axes[2]
    for x, side, mark in ((0, "contact", "o"), (1, "free", "s")):
        last = [(last_move(e, "moves_down"), e) for e in ends.get(side, [])
                if last_move(e, "moves_down") is not None]
        for m, e in last:
            ax.semilogy([x], [m], mark, color="k", mfc="none")
            if side == "contact":   # few: each named
                ax.annotate(f"({e['alpha_R']:g}, {e['alpha_gamma']:g}) {e['mesh']}",
                            (x, m), xytext=(6, 0), textcoords="offset points",
                            fontsize=7, va="center")
        ax.annotate(f"{len(last)} of {len(ends.get(side, []))} studies\nhave both levels",
                    (x, 0.0), xycoords=("data", "axes fraction"), xytext=(0, 4),
                    textcoords="offset points", ha="center", va="bottom", fontsize=7)
    ax.set_xlim(-0.5, 1.7)
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo / 4, hi * 2)
    ax.set_xticks([0, 1], ["self-contact", "no contact"])
    ax.set_ylabel("|move of the lower end| at the last refinement")
    ax.set_title("Studies refined in the whole cortex", fontsize=9)
    fig.tight_layout()
    _save(fig, fig_dir / stem)


def _save(fig, path: Path):
    import matplotlib.pyplot as plt
    path.parent.mkdir(parents=True, exist_ok=True)
    for ext in ("png", "pdf"):
        fig.savefig(path.with_suffix(f".{ext}"), dpi=150, bbox_inches="tight",
                    metadata={"CreationDate": None} if ext == "pdf" else None)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, default=FIG / "beyond",
                    help="the run directories (default paper/figures/beyond)")
    ap.add_argument("--adapt-summary", type=Path, default=FIG / "adapt_summary.csv")
    ap.add_argument("--out", type=Path, default=OUT, help="the findings JSON to write")
    ap.add_argument("--figures", type=Path, default=FIG,
                    help="where the figures go (default paper/figures)")
    ap.add_argument("--no-figures", action="store_true")
    args = ap.parse_args(argv)
    if not args.runs.is_dir():
        print(f"findings: --runs {args.runs}: not a directory", file=sys.stderr)
        return 2
    data = compute(args.runs, args.adapt_summary)
    args.out.write_text(dumps(data))
    print(f"wrote {args.out}: " + ", ".join(f"{n} {s}" for s, n in data["counts"].items()))
    if not args.no_figures:
        fig_bifurcation(data, args.runs, args.figures)
        fig_map(data, args.figures)
        fig_convergence(data, args.figures)
    return 0


if __name__ == "__main__":
    sys.exit(main())
