"""One row of observables.csv from a state's observables and stability."""
from __future__ import annotations


def state_row(obs, stab: dict, its: int, wall: float, s: float, branch: int = 0) -> dict:
    """One row of observables.csv: the observables, the Newton iterations and wall time,
    s, the branch and the stability (without the event functions)."""
    return {**obs.as_dict(), "newton_iterations": its, "wall_time": wall, "s": s,
            "branch": branch, **{k: v for k, v in stab.items() if not k.startswith("event")}}


__all__ = ["state_row"]
