"""Progress on long work: `simulate` reports every step, `reproduce` every run and figure; the CLI draws a bar only on a terminal."""

from __future__ import annotations

import fcntl
import os
import pty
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
