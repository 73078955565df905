"""The progress bar of long commands: on a terminal's stderr only, and never with `--quiet`."""

from __future__ import annotations

import sys
from contextlib import contextmanager

QUIET_HELP = "no progress bar (there is none when stderr is not a terminal)"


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
