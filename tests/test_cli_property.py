"""Property-based test of the command line: random combinations of valid and invalid values
for the options of every command give either a result (exit 0/1, no traceback) or one line
on stderr with exit status 2 -- never a traceback.  Bounded in time: the linear commands
with a small mode cut-off and few points; the FE commands only with inputs that fail
validation before any finite-element work."""
import os

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from organoid.cli import main  # noqa: E402
from organoid.progress import started_by_launcher  # noqa: E402

pytestmark = pytest.mark.skipif(started_by_launcher(), reason="serial command line")

NUMBERS = st.sampled_from(["0", "-1", "0.5", "0.9", "1", "1.5", "2", "1e3", "1e308", "-1e308",
                           "nan", "inf", "-inf", "1e-300", "abc", "", "4e-4", "3.6e-4", "900",
                           "0.1", "1.0000001"])
INTS = st.sampled_from(["0", "1", "2", "3", "-5", "20", "100000000", "x", "1.5"])
PARAM_OPTS = ["--alpha-R", "--alpha-gamma", "--alpha-k", "--mu", "--gamma", "--R-o", "--R-i",
              "--k-s"]
# the tissue model: names and numbers for every model option, valid or not
MODEL_OPTS = ["--material", "--gent-Jm", "--yeoh-c2", "--yeoh-c3", "--growth"]
MODEL_VALUES = st.one_of(
    st.sampled_from(["neo-hookean", "gent", "yeoh", "rubber", "isotropic", "tangential",
                     "radial", "10", "0.1", "-0.05", "0.01"]), NUMBERS)


def options(names, values):
    return st.lists(st.tuples(st.sampled_from(names), values), max_size=6).map(
        lambda pairs: [x for p in pairs for x in p])


def _check(argv, capsys):
    try:
        rc = main(argv)
    except SystemExit as e:  # only --help/--version exit this way; never generated
        pytest.fail(f"SystemExit {e.code} for {argv}")
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err, (argv, cap.err)
    lines = [ln for ln in cap.err.splitlines() if ln.strip()]
    if rc == 2:
        assert len(lines) == 1 and lines[0].startswith("organoid:"), (argv, cap.err)
    else:
        assert rc in (0, 1), (argv, rc, cap.err)
        assert len(lines) <= 3, (argv, cap.err)


SETTINGS = settings(max_examples=150, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])


@SETTINGS
@given(params=options(PARAM_OPTS, NUMBERS),
       extra=options(["--g-max"], st.sampled_from(["4", "1", "nan", "2", "100", "x"])),
       json=st.booleans(), model=options(MODEL_OPTS, MODEL_VALUES))
def test_threshold(params, extra, json, model, capsys):
    _check(["threshold", *params, "--m-max", "8", *extra, *model]
           + (["--json"] if json else []), capsys)


@SETTINGS
@given(over=st.sampled_from(["alpha_R", "alpha_gamma", "alpha_k", "beta"]),
       start=NUMBERS, stop=NUMBERS, num=st.sampled_from(["1", "2", "0", "-1", "x", "10**9"]),
       params=options(PARAM_OPTS, NUMBERS),
       extra=options(["--jobs", "--g-max"], st.sampled_from(["1", "0", "-1", "nan", "2"])),
       out=st.sampled_from(["c.csv", "", "dir", "file/x.csv", "/proc/x.csv", "sub/d.csv"]),
       model=options(MODEL_OPTS, MODEL_VALUES))
def test_sweep(over, start, stop, num, params, extra, out, model, capsys, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sweep")
    (tmp / "dir").mkdir()
    (tmp / "file").write_text("")
    old = os.getcwd()
    os.chdir(tmp)
    try:
        # --jobs values above 1 are replaced: a process pool per example would be slow
        extra = [("1" if x == "2" and i and extra[i - 1] == "--jobs" else x)
                 for i, x in enumerate(extra)]
        _check(["sweep", "--over", over, "--from", start, "--to", stop, "--num", num,
                *params, "--m-max", "8", *extra, *model,
                "--progress" if num == "2" else "--no-progress",
                "--out", out], capsys)
    finally:
        os.chdir(old)


# FE commands: every example fails validation before any finite-element work (an invalid
# value is always included), so the suite stays fast
FE_INVALID = [["--alpha-R", "1.5"], ["--alpha-R", "nan"], ["--alpha-gamma", "-1"],
              ["--resolution", "huge"], ["--element", "q9"], ["--mesh-kind", "square"],
              ["--mu", "900"], ["--alpha-R", "0.9", "--k-s", "1"],
              ["--petsc-option", "nope=1"],
              # the tissue model: invalid in any combination of these entries
              ["--material", "gent", "--gent-Jm", "0"], ["--gent-Jm", "nan"],
              ["--material", "yeoh", "--yeoh-c2", "-1"], ["--yeoh-c3", "1"],
              ["--growth", "axial"], ["--material", "rubber"]]
FE_VALID = [["--alpha-R", "0.9"], ["--resolution", "coarse"], ["--element", "cr"],
            ["--alpha-gamma", "0.5"]]
COMMAND_INVALID = {
    "postbuckle": [["--g-max", "1"], ["--g-max", "nan"], ["--imperfection", "-1"],
                   ["--perturb", "x"], ["--land", "9"], ["--xdmf-every", "-2"],
                   ["--dg-max", "0"], ["--newton-max-it", "0"], ["--newton-rtol", "nan"],
                   ["--newton-linesearch", "x"], ["--out", "/proc/x"]],
    "inertia": [["--g-step", "0"], ["--g-step", "1e-9"], ["--g-to", "0.5"], ["--tol", "2"],
                ["--m-max", "1"], ["--g-from", "inf"], ["--out", "/proc/x.csv"]],
    "check-threshold": [["--json", "--alpha-R", "-1"]],
    "mesh": [["--kind", "x"], ["--resolution", "x"], ["--out", "m.vtk"], ["--out", "/proc/m.msh"]],
}


@pytest.mark.fem
@settings(max_examples=60, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=st.data())
def test_fe_commands_fail_before_any_work(data, capsys, tmp_path):
    cmd = data.draw(st.sampled_from(sorted(COMMAND_INVALID)))
    if cmd == "mesh":
        pool = COMMAND_INVALID["mesh"] + [["--alpha-R", "1.5"], ["--alpha-R", "0"]]
        valid = [["--alpha-R", "0.9"], ["--resolution", "coarse"], ["--kind", "polar"]]
    else:
        pool = FE_INVALID + COMMAND_INVALID[cmd]
        valid = FE_VALID
    bad = data.draw(st.lists(st.sampled_from(pool), min_size=1, max_size=3))
    good = data.draw(st.lists(st.sampled_from(valid), max_size=3))
    # the invalid values last: a later valid value of the same option must not win
    order = data.draw(st.permutations(good)) + data.draw(st.permutations(bad))
    argv = [cmd, *[x for opt in order for x in opt]]
    if cmd == "postbuckle" and "--g-max" not in argv:
        argv += ["--g-max", "1.2"]
    if cmd in ("postbuckle", "mesh") and "--out" not in argv:
        argv += ["--out", str(tmp_path / ("m.msh" if cmd == "mesh" else "pb"))]
    if cmd == "mesh" and "--alpha-R" not in argv:
        argv += ["--alpha-R", "0.9"]
    rc = main(argv)
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err
    lines = [ln for ln in cap.err.splitlines() if ln.strip()]
    assert rc == 2 and len(lines) == 1, (argv, rc, cap.err)
    assert not (tmp_path / "pb").exists() and not (tmp_path / "m.msh").exists()
