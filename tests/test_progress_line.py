"""The status line of long runs (organoid.progress.StatusLine, used by `postbuckle` and
`relax`): g, delta_r, the stability and the last event on one line rewritten in place
(carriage return) on a terminal, plain lines when the stream is no terminal, rank 0 only.
The terminal is a pseudo-terminal (pty)."""
import io
import os
import pty
import select
import subprocess
import sys

import pytest

from organoid.progress import StatusLine, started_by_launcher

from _helpers import own_processes


def _feed(line):
    line.update(state=0, g="1.000000", delta_r="0.00000", stability="stable")
    line.update(state=1, g="1.100000", delta_r="0.00100", stability="unstable(1)",
                event="fold at g 1.100000")
    line.message("postbuckle: event fold")
    line.close()


def test_plain_lines_when_not_a_terminal():
    buf = io.StringIO()
    _feed(StatusLine("postbuckle", stream=buf, rank=0, min_interval=0))
    text = buf.getvalue()
    assert "\r" not in text
    lines = text.splitlines()
    assert len(lines) == 3 and lines[2] == "postbuckle: event fold"
    assert "g=1.100000" in lines[1] and "delta_r=0.00100" in lines[1]
    assert "stability=unstable(1)" in lines[1] and "event=fold at g 1.100000" in lines[1]
    assert "event=" not in lines[0]   # no event yet: the field is left out


def test_one_updating_line_on_a_pseudo_terminal():
    master, slave = pty.openpty()
    stream = os.fdopen(slave, "w")
    try:
        assert stream.isatty()
        _feed(StatusLine("postbuckle", stream=stream, rank=0, min_interval=0))
        stream.flush()
        chunks = []
        while select.select([master], [], [], 1.0)[0]:  # everything written so far
            chunks.append(os.read(master, 65536))
        text = b"".join(chunks).decode()
    finally:
        stream.close()
        os.close(master)
    # each state rewrites the line (carriage return, no newline), the message gets a line
    # of its own, the line is ended once at the close
    assert text.startswith("\rpostbuckle  state=0")
    body = text.replace("\r\n", "\n")
    assert body.count("\n") == 2
    assert "postbuckle: event fold\n" in body
    assert body.rstrip("\n").split("\r")[-1].startswith("postbuckle  state=1")


def test_nothing_on_other_ranks():
    buf = io.StringIO()
    _feed(StatusLine("postbuckle", stream=buf, rank=1, min_interval=0))
    assert buf.getvalue() == ""


ARGV = [sys.executable, "-m", "organoid", "postbuckle", "--alpha-R", "0.9", "--g-max", "1.1",
        "--resolution", "coarse", "--continuation", "natural", "--xdmf-every", "-1"]


def _env():
    env = {k: v for k, v in os.environ.items() if k != "ORGANOID_PROGRESS"}
    return {**env, "OMP_NUM_THREADS": "1"}


@pytest.mark.fem
@own_processes
def test_postbuckle_status_on_a_terminal_and_in_a_pipe(tmp_path):
    """The command itself: through a pipe one plain line per state on stderr; on a
    pseudo-terminal the same fields on one line rewritten in place."""
    p = subprocess.run(ARGV + ["--out", str(tmp_path / "pipe")], env=_env(),
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    states = [ln for ln in p.stderr.splitlines() if ln.startswith("postbuckle  state=")]
    assert "\r" not in p.stderr and len(states) >= 3
    assert all("g=" in ln and "delta_r=" in ln and "stability=stable" in ln for ln in states)
    pid, fd = pty.fork()
    if pid == 0:  # the child: the command on the pseudo-terminal
        os.execve(sys.executable, ARGV + ["--out", str(tmp_path / "tty")], _env())
    out = b""
    while True:
        try:
            chunk = os.read(fd, 65536)
        except OSError:  # the child closed the terminal
            break
        if not chunk:
            break
        out += chunk
    _, status = os.waitpid(pid, 0)
    os.close(fd)
    text = out.decode(errors="replace")
    assert os.waitstatus_to_exitcode(status) == 0, text
    drawn = [t for t in text.split("\r") if t.startswith("postbuckle  state=")]
    # redraws are rate-limited (StatusLine.min_interval), so that how many states are drawn
    # depends on the machine's speed; the first and the final state are always drawn
    assert len(drawn) >= 2 and "stability=stable" in drawn[-1]
    assert drawn[0].split()[1] == "state=0"
    assert drawn[-1].split()[1:3] == states[-1].split()[1:3], (drawn[-1], states[-1])
    # the status line is rewritten, not repeated on lines of its own
    assert not any(ln.startswith("postbuckle  state=") for ln in text.split("\r\n")[1:]
                   if "\r" not in ln)


def test_relax_command_status(monkeypatch, tmp_path, capsys):
    """`relax` hands its driver a status-line callable (show) and a log: the steps as plain lines (no
    terminal), a push as a message, the line closed before the result is printed."""
    import organoid.commands.relax as cmd

    class Run:
        ok = True
        rows = [{}, {}]
        info = {"final": {"stable": True, "negative_directions": 0, "delta_r": 0.01,
                          "sulci": 14, "energy": -1.0}}

        class branch:
            status, message = "completed", ""

    def fake(cfg, comm=None, log=None, show=None):
        show(step=0, g="1.75", delta_r="0.00000", stability="unstable(2)")
        log("push 1 off a saddle with 2 unstable directions")
        show(step=1, g="1.75", delta_r="0.01000", stability="stable", event="push 1")
        return Run()

    monkeypatch.setattr(cmd, "relax", fake)
    monkeypatch.delenv("ORGANOID_PROGRESS", raising=False)
    from organoid.cli import main
    rc = main(["relax", "--alpha-R", "0.9", "--g", "1.75", "--switch", "--resolution",
               "coarse",
               "--xdmf-every", "-1", "--out", str(tmp_path / "r")])
    cap = capsys.readouterr()
    assert rc == 0
    if started_by_launcher():
        return
    lines = cap.err.splitlines()
    assert lines[0].startswith("relax  step=0") and "stability=unstable(2)" in lines[0]
    assert lines[1] == "relax: push 1 off a saddle with 2 unstable directions"
    assert "event=push 1" in lines[2] and "stability=stable" in lines[2]
    assert "stable (0 negative directions)" in cap.out
