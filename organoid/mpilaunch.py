"""``organoid-mpirun -n N COMMAND ...``: an organoid command on N MPI ranks whose exit status
is the shell's convention for an interrupt.

Open MPI's ``mpirun`` forwards SIGINT and SIGTERM to its ranks as SIGTERM (every rank closes
its files and says so, run.json records ``interrupted``, the ranks exit 143), but ``mpirun``
itself then exits 1 whatever its ranks returned: its own signal handler fixes that status.
A job script that reads the status cannot tell an interrupt from a failed solve.  This
launcher starts ``mpirun`` in a process group of its own (so that a Ctrl-C at a terminal
reaches it once, through here), forwards SIGINT and SIGTERM to it, waits for the ranks to
finish their clean-up and exits 130 (SIGINT) or 143 (SIGTERM); otherwise it exits with
``mpirun``'s status.

    organoid-mpirun -n 2 postbuckle --alpha-R 0.9 --alpha-gamma 0.5 --out runs/a
    organoid-mpirun --mpirun srun -n 4 relax ...     # another launcher of the same shape
"""
from __future__ import annotations

import argparse
import os
import shlex
import signal
import subprocess
import sys

EXIT_USAGE = 2


def mpirun_command(mpirun: str, ranks: int, argv: list[str]) -> list[str]:
    """The launcher's command line: Open MPI needs --allow-run-as-root for root and
    --oversubscribe for more ranks than cores; other launchers get only ``-n``."""
    cmd = shlex.split(mpirun)
    if os.path.basename(cmd[0]) in ("mpirun", "mpiexec", "orterun"):
        cmd += ["--oversubscribe"] + (["--allow-run-as-root"] if os.geteuid() == 0 else [])
    return cmd + ["-n", str(ranks), sys.executable, "-m", "organoid", *argv]


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, as the organoid commands do
        print(f"organoid-mpirun: {message}", file=sys.stderr)
        sys.exit(EXIT_USAGE)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="organoid-mpirun", description=__doc__.splitlines()[0],
        epilog="Everything after the options is the organoid command and its arguments.")
    p.add_argument("-n", "--ranks", type=int, default=2, help="MPI ranks (default 2)")
    p.add_argument("--mpirun", default="mpirun",
                   help="the MPI launcher, with its own options (default: mpirun)")
    p.add_argument("command", nargs=argparse.REMAINDER, help="organoid command and arguments")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if args.ranks < 1:
        print(f"organoid-mpirun: -n must be at least 1, got {args.ranks}", file=sys.stderr)
        return EXIT_USAGE
    if not command:
        print("organoid-mpirun: no organoid command given (e.g. organoid-mpirun -n 2 demo)",
              file=sys.stderr)
        return EXIT_USAGE
    cmd = mpirun_command(args.mpirun, args.ranks, command)
    received: list[int] = []
    try:
        child = subprocess.Popen(cmd, process_group=0)
    except OSError as e:
        print(f"organoid-mpirun: cannot start {cmd[0]}: {e.strerror}", file=sys.stderr)
        return EXIT_USAGE

    def forward(signum, frame):
        # once: a second signal would make mpirun kill its ranks before their clean-up
        if not received:
            child.send_signal(signum)
        received.append(signum)

    previous = {s: signal.signal(s, forward) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        status = child.wait()
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
    if received:
        return 128 + received[0]
    return status if status >= 0 else 128 - status


def entry_point() -> None:
    sys.exit(main())


if __name__ == "__main__":
    entry_point()
