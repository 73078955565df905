"""`vrmlgen reproduce`: run the paper's scenarios and write report.md with its figures."""

from __future__ import annotations

from pathlib import Path

from .plot import plots_module
from .output import progress_bar, say


def add_command(commands) -> None:
    reproduce = commands.add_parser("reproduce", help="run the paper's scenarios and write report.md with its figures")
    reproduce.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    reproduce.add_argument("--examples", type=Path, help="folder of the paper's scenarios (default: the bundled examples)")
    reproduce.set_defaults(run=run)


def run(args) -> int:
    from ..atomic import write_files

    plots_module()
    from .. import report

    with progress_bar(args, "reproduce", unit="part") as progress:  # the runs, then the figures
        made = report.reproduce(args.examples or report.bundled.FOLDER, progress=progress)
    files = {args.out / name: data for name, data in made.items()}
    write_files(files)
    say(args, f"wrote {args.out / 'report.md'} and {len(files) - 1} figures")
    return 0
