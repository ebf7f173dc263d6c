"""README.md is a front door: at most 200 lines, `make demo` and `make test` first (the CI's
.ci/run calls `make test`), and the commands it shows print what it says they print now
(the block is written by paper/update_readme.py)."""
import pathlib
import re

import pytest
from _helpers import load_update_readme

ROOT = pathlib.Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


U = load_update_readme()
NUMBER = re.compile(r"[-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?")


def shown() -> dict[str, str]:
    """'organoid ARGS' -> the output the README shows for it."""
    block = re.search(r"<!-- BEGIN readme_commands -->(.*?)<!-- END readme_commands -->",
                      README, re.S)
    assert block, "README.md has no readme_commands block (run `make readme`)"
    return {m.group(1): m.group(2).rstrip() for m in
            re.finditer(r"```console\n\$ \.venv/bin/organoid (.*?)\n(.*?)```", block.group(1),
                        re.S)}


def same_output(a: str, b: str) -> bool:
    """Equal text, numbers equal to 1e-6 relative (or 1e-8 absolute: round-off residuals
    such as a vanishing cubic coefficient)."""
    la, lb = a.splitlines(), b.splitlines()
    if len(la) != len(lb):
        return False
    for x, y in zip(la, lb):
        if NUMBER.sub("#", x) != NUMBER.sub("#", y):
            return False
        for u, v in zip(NUMBER.findall(x), NUMBER.findall(y)):
            fu, fv = float(u), float(v)
            if abs(fu - fv) > max(1e-6 * max(abs(fu), abs(fv)), 1e-8):
                return False
    return True


def test_readme_is_short():
    assert len(README.splitlines()) <= 200


def test_make_demo_and_make_test_come_first():
    first = re.search(r"```sh\n(.*?)```", README, re.S).group(1).splitlines()
    assert first[0].startswith("make demo") and first[1].startswith("make test")


def test_readme_shows_the_scripted_commands():
    assert list(shown()) == [" ".join(args) for _, args in U.README_COMMANDS]
    # the whole block is the script's, descriptions included
    outputs = {k: v for k, v in shown().items()}
    block = re.search(r"<!-- BEGIN readme_commands -->\n(.*?)\n<!-- END readme_commands -->",
                      README, re.S).group(1)
    assert block == U.command_block(outputs)


def test_same_output_tolerates_round_off_only():
    assert same_output("cubic a = 4.09e-10", "cubic a = -2.1e-10")
    assert same_output("g_cr = 2.16015804", "g_cr = 2.16015805")
    assert not same_output("g_cr = 2.16015804", "g_cr = 2.16025804")
    assert not same_output("m_cr = 5", "m_cr = 6")
    assert not same_output("supercritical", "subcritical")


def _check(fe: bool):
    for _, args in U.README_COMMANDS:
        if (args[0] in U.FE_COMMANDS) != fe:
            continue
        key = " ".join(args)
        now = U.run_command(args)
        assert same_output(shown()[key], now), (f"`organoid {key}` now prints:\n{now}\n"
                                                f"(run `make readme`)")


def test_linear_commands_print_what_the_readme_shows():
    _check(fe=False)


def test_fe_commands_print_what_the_readme_shows():
    pytest.importorskip("dolfinx")
    _check(fe=True)
