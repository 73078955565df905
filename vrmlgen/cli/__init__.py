"""The `vrmlgen` command, a module per command; this one composes them and is the boundary.

At the boundary every user mistake (a `VrmlgenError`) becomes one printable line on stderr and
exit 2, Ctrl-C or SIGTERM exit 130, and nothing is written by a command that fails. What of a world
is not read (`NotRead`) is a warning line, and the world is read without it; with `--strict`, an error.
A world that looks wrong (`LooksWrong`: lying on its side) is a warning line.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import warnings
from contextlib import contextmanager

from .. import __version__
from ..errors import LooksWrong, NotRead, VrmlgenError, printable
from . import batch, check, examples, export, marker, plot, report, reproduce, simulate
from .output import add_verbosity

COMMANDS = (examples, check, simulate, export, marker, batch, plot, report, reproduce)


def main(argv=None) -> int:
    try:
        args = _parser().parse_args(argv)  # a scenario argument is found while parsing: a VrmlgenError
        with _terminate_as_interrupt(), _not_read(args.strict):
            return args.run(args)
    except VrmlgenError as error:
        print(f"vrmlgen: error: {printable(str(error))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("vrmlgen: interrupted; nothing was written by the unfinished step", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of the report went away (`vrmlgen ... | head`): the files are written
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="vrmlgen", description="Simulate agents avoiding obstacles and export animated VRML97/X3D worlds.")
    parser.add_argument("--version", action="version", version=f"vrmlgen {__version__}")
    commands = parser.add_subparsers(required=True, metavar="COMMAND")
    for command in COMMANDS:
        command.add_command(commands)
    _add_verbosity_to_commands(parser)
    return parser


def _add_verbosity_to_commands(parser) -> None:
    """`--quiet`, `--verbose` and `--strict` on every command (the parsers without subcommands of their own)."""
    subcommands = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subcommands:
        add_verbosity(parser)
        parser.add_argument("--strict", action="store_true", help="refuse a world of which a part cannot be read (a missing Inline) instead of reading it without")
    for action in subcommands:
        for subparser in dict.fromkeys(action.choices.values()):  # aliases map to the same parser
            _add_verbosity_to_commands(subparser)


@contextmanager
def _not_read(strict: bool):
    """`NotRead` warnings as one line each on stderr (even with `--quiet`), or as errors when `strict`;
    `LooksWrong` ones as a line each, whatever `strict`."""
    def show(message, category, *_, **__):
        if issubclass(category, NotRead):
            print(f"vrmlgen: warning: {printable(str(message))}; read without it (--strict refuses it)", file=sys.stderr)
        elif issubclass(category, LooksWrong):
            print(f"vrmlgen: warning: {printable(str(message))}", file=sys.stderr)
        else:
            default(message, category, *_, **__)

    with warnings.catch_warnings():
        default, warnings.showwarning = warnings.showwarning, show
        warnings.simplefilter("always", LooksWrong)
        warnings.simplefilter("error" if strict else "always", NotRead)
        yield


@contextmanager
def _terminate_as_interrupt():
    """SIGTERM handled as Ctrl-C, so that temporary files are removed and the exit is 130."""
    def interrupt(signum, frame):
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGTERM, interrupt)
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
