"""Helpers shared by the tests."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def default_interrupt():
    """For a child process: Ctrl-C as on a terminal, even when the tests run where SIGINT is ignored
    (a background job), which a Python child would keep ignoring."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)


def run_cli(*args, cwd=None):
    """Run `python -m vrmlgen ARGS` and return the completed process (text output)."""
    return subprocess.run([sys.executable, "-m", "vrmlgen", *map(str, args)], capture_output=True, text=True, cwd=cwd)
