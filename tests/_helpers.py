"""Helpers shared by several test modules (tests/ is on sys.path under pytest)."""
import importlib.util
import pathlib

import pytest

from organoid.progress import launcher_rank, started_by_launcher

ROOT = pathlib.Path(__file__).resolve().parents[1]

# a test that starts processes of its own (mpirun, a pty, a command) runs serially only
own_processes = pytest.mark.skipif(started_by_launcher(), reason="starts its own processes")


def load_paper_script(name: str):
    """paper/<name>.py as a module (the paper scripts are scripts, not part of the package)."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "paper" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def load_update_readme():
    """paper/update_readme.py as a module."""
    return load_paper_script("update_readme")


def assert_one_line_naming(rc, capsys, flag, status=2):
    """A command refused its input: exit `status`, and on rank 0 (the only rank that
    prints under mpirun) one line on stderr naming `flag`."""
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == status
    if launcher_rank() == 0:
        assert len(err) == 1 and flag in err[0], err
    else:
        assert err == []


def one_line_exit_2(argv, capsys, words=()) -> str:
    """`organoid argv` refused its input (serially): exit status 2 and one line on stderr,
    an "organoid: error:" naming every one of `words`; that line."""
    from organoid.cli import main
    rc = main(argv)
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert rc == 2 and len(err) == 1 and err[0].startswith("organoid: error:"), (argv, rc, err)
    for w in words:
        assert w in err[0], (argv, err[0])
    return err[0]


def cycles(graph: dict) -> list:
    """Every cycle met by a depth-first walk (as lists of nodes, first == last)."""
    state, stack, found = {}, [], []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for d in sorted(graph.get(n, ())):
            if state.get(d) == 1:
                found.append(stack[stack.index(d):] + [d])
            elif d not in state:
                visit(d)
        stack.pop()
        state[n] = 2

    for n in sorted(graph):
        if n not in state:
            visit(n)
    return found


def eigenpair_carrier(run, i: int):
    """The last located event with its eigenpairs between rows i - 1 and i of one branch
    of a post-buckling run (its classified dict), else None: the state row i is compared
    with to decide an eigen-solve ("needed"; organoid.fem.problem, EIGENPAIRS)."""
    # s increases along the rows of one branch; the events are the followed branch's
    s = run.arclength
    if not run.branches[i] == run.branches[i - 1] == 0:
        return None
    between = [e for e in run.info["events"] if e["located"] and e["eigen_check"] != ""
               and s[i - 1] < e["s"] <= s[i]]
    return between[-1] if between else None


def row_counts(row) -> tuple:
    """(negative directions, antisymmetric ones, neutral ones) of a row or event dict."""
    return (row["negative_directions"], row["negative_directions_antisymmetric"],
            row.get("neutral_directions", 0))


def eigenpair_references(run) -> list:
    """For every row of a post-buckling run past the first, the counts of the state it is
    compared with to decide an eigen-solve: eigenpair_carrier's, else the previous row's."""
    out = []
    for i in range(1, len(run.stability)):
        ref = eigenpair_carrier(run, i)
        out.append(row_counts(ref if ref is not None else run.stability[i - 1]))
    return out
