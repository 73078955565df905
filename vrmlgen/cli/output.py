"""What a command tells, at the verbosity asked for: its report on stdout (none with `--quiet`),
the time of each stage on stderr (with `--verbose`), and a progress bar on a terminal's stderr."""

from __future__ import annotations

import gc
import sys
import time
from contextlib import contextmanager


def add_verbosity(parser) -> None:
    """`-q/--quiet` and `-v/--verbose`, which exclude each other."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("-q", "--quiet", action="store_true", help="print only errors and warnings: no report, no progress bar")
    group.add_argument("-v", "--verbose", action="store_true", help="also print the time of each stage on stderr")


def say(args, text: str) -> None:
    """A line of the command's report, unless `--quiet`."""
    if not args.quiet:
        print(text)


def kept(result):
    """`result`, which the command keeps to its end, out of the cyclic collector's sight with
    everything else alive now (`gc.freeze`): a crowd's hundreds of thousands of events would be
    walked again at every full collection. (Frozen objects are still freed when no longer used.)"""
    gc.freeze()
    return result


@contextmanager
def stage(args, label: str):
    """Times the block and, with `--verbose`, prints `vrmlgen: LABEL: S s` on stderr after it."""
    start = time.perf_counter()
    yield
    if args.verbose:
        print(f"vrmlgen: {label}: {time.perf_counter() - start:.2f} s", file=sys.stderr)


@contextmanager
def progress_bar(args, label: str, unit: str = "step"):
    """A `progress(done, total)` callback drawing a bar on a terminal's stderr (tqdm), or None when
    stderr is no terminal or `--quiet` is given."""
    if args.quiet or not sys.stderr.isatty():
        yield None
        return
    from tqdm import tqdm

    with tqdm(desc=label, unit=unit, file=sys.stderr, leave=False) as bar:
        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.update(done - bar.n)

        yield progress
