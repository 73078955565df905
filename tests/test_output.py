"""What commands tell: progress on long work (`simulate` reports every step, `reproduce` every run
and figure; a bar only on a terminal), nothing but errors with `--quiet`, stage times with `--verbose`."""

from __future__ import annotations

import argparse
import fcntl
import os
import pty
import re
import struct
import subprocess
import sys
import termios

import numpy as np

import vrmlgen
from vrmlgen import report

from .support import EXAMPLES, run_cli


def test_simulate_reports_every_step_and_gives_the_same_result():
    scenario = vrmlgen.load_scenario(EXAMPLES / "ssd_demo.toml")
    heard = []
    result = vrmlgen.simulate(scenario, progress=lambda done, total: heard.append((done, total)))
    steps = len(result.times) - 1
    assert heard == [(k, steps) for k in range(1, steps + 1)]
    assert np.array_equal(result.positions, vrmlgen.simulate(scenario).positions)


def stderr_on_a_terminal(*args) -> tuple[int, str]:
    """Run `python -m vrmlgen ARGS` with stderr on a pseudo-terminal of 100 columns."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    process = subprocess.Popen([sys.executable, "-m", "vrmlgen", *map(str, args)], stdout=subprocess.DEVNULL, stderr=slave)
    os.close(slave)
    out = b""
    while True:
        try:
            chunk = os.read(master, 65536)
        except OSError:  # the terminal closed with the process
            break
        if not chunk:
            break
        out += chunk
    os.close(master)
    return process.wait(), out.decode("utf-8", "replace")


def test_a_bar_on_a_terminal_none_with_quiet_or_in_a_pipe(tmp_path):
    steps = 800  # u_trap: 40 s of 0.05 s
    code, shown = stderr_on_a_terminal("simulate", EXAMPLES / "u_trap.toml", "--out", tmp_path / "a")
    assert code == 0 and "simulate:" in shown and f"/{steps} [" in shown
    assert stderr_on_a_terminal("export", EXAMPLES / "u_trap.toml", "--out", tmp_path / "b", "--quiet") == (0, "")
    piped = run_cli("simulate", EXAMPLES / "u_trap.toml", "--out", tmp_path / "c")
    assert piped.returncode == 0 and piped.stderr == ""


def test_reproduce_draws_a_bar_of_its_runs_and_figures_on_a_terminal_none_with_quiet(tmp_path):
    parts = 4 + len(report.PAPER_K) + len(report.FIGURES)  # fig10, no field, the sweep's runs, two demos; then the figures
    code, shown = stderr_on_a_terminal("reproduce", "--out", tmp_path / "a")
    assert code == 0 and "reproduce:" in shown and f"{parts}/{parts} [" in shown and "part/s" in shown
    assert (tmp_path / "a" / "report.md").is_file()
    assert stderr_on_a_terminal("reproduce", "--out", tmp_path / "b", "--quiet") == (0, "")
    assert (tmp_path / "b" / "report.md").read_bytes() == (tmp_path / "a" / "report.md").read_bytes()


def leaf_parsers(parser, name="vrmlgen"):
    """(name, parser) of every command that runs: those without subcommands of their own."""
    subcommands = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subcommands:
        yield name, parser
    for action in subcommands:
        for command, sub in action.choices.items():
            yield from leaf_parsers(sub, f"{name} {command}")


def test_every_command_takes_quiet_and_verbose_but_not_both(tmp_path):
    from vrmlgen.cli import _parser

    leaves = dict(leaf_parsers(_parser()))
    assert len(leaves) == 17 and "vrmlgen marker generate aruco" in leaves
    for name, parser in leaves.items():
        flags = {s for a in parser._actions for s in a.option_strings}
        assert {"-q", "--quiet", "-v", "--verbose"} <= flags, name
    both = run_cli("check", "ssd_demo", "-q", "-v")
    assert both.returncode == 2 and "not allowed with argument" in both.stderr and both.stderr.startswith("usage: vrmlgen check ")


def test_quiet_prints_nothing_but_still_writes(tmp_path):  # and warns: test_an_enclosed_goal_is_reported
    done = run_cli("export", "ssd_demo", "--out", tmp_path / "a", "--format", "x3d", "-q")
    assert done.returncode == 0 and done.stdout == done.stderr == "" and (tmp_path / "a" / "ssd_demo.x3d").is_file()
    loud = run_cli("export", "ssd_demo", "--out", tmp_path / "b", "--format", "x3d")
    assert loud.stdout.splitlines()[0] == str(tmp_path / "b" / "ssd_demo.x3d")
    assert (tmp_path / "a" / "ssd_demo.x3d").read_bytes() == (tmp_path / "b" / "ssd_demo.x3d").read_bytes()
    assert run_cli("marker", "generate", "preset", "spd", "--out", tmp_path / "m", "--quiet").stdout == ""


def test_verbose_times_each_stage_on_stderr(tmp_path):
    done = run_cli("export", "ssd_demo", "--out", tmp_path, "--format", "wrl", "--verbose")
    stages = [re.fullmatch(r"vrmlgen: ([a-z ]+): (\d+\.\d\d) s", line) for line in done.stderr.splitlines()]
    assert done.returncode == 0 and all(stages), done.stderr
    assert [m[1] for m in stages] == ["load", "simulate", "build world", "render", "write"]
    assert done.stdout.splitlines()[0] == str(tmp_path / "ssd_demo.wrl")  # the report as without --verbose


def test_a_reader_that_goes_away_gets_no_traceback(tmp_path):
    """`vrmlgen ... | head -1`: the report's reader has closed the pipe; the files are still written."""
    process = subprocess.Popen([sys.executable, "-m", "vrmlgen", "examples", "--out", str(tmp_path / "ex")],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    process.stdout.close()  # before it writes its report
    stderr = process.stderr.read()
    assert process.wait() == 1 and stderr == "" and (tmp_path / "ex" / "town.toml").is_file()
