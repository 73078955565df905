"""`vrmlgen batch|sweep|plot|reproduce`: registered on the main parser by `add_commands`.

Exit status: 0 when every scenario succeeded, 1 when any failed, 2 for bad arguments (nothing
written), 130 when interrupted (what finished is kept; the same command resumes).
"""

from __future__ import annotations

import argparse
import os
import sys
from contextlib import contextmanager
from pathlib import Path

from .errors import ExportError

PLOT_FORMATS = ("png", "svg")


def add_commands(subparsers) -> None:
    batch = subparsers.add_parser("batch", help="simulate and export every scenario of a folder or glob, in parallel, resumable")
    batch.add_argument("scenarios", metavar="SCENARIOS_DIR_OR_GLOB", help="a folder (its scenario files), a glob ('**' recurses) or one file")
    _run_options(batch)
    batch.set_defaults(run=_batch)

    sweep = subparsers.add_parser("sweep", help="run the grid of a scenario's variants (--set) as a batch, with a table of metrics")
    sweep.add_argument("scenario", type=Path)
    sweep.add_argument("--set", dest="settings", action="append", required=True, metavar="PATH=V1,V2,...",
                       help="dotted path into the scenario (list index, item name or * for every item) and its values as TOML; repeat for a grid")
    _run_options(sweep)
    sweep.set_defaults(run=_sweep)

    plot = subparsers.add_parser("plot", help="paths, coordinates and obstacle distances (PNG, SVG); overlays for several runs")
    plot.add_argument("inputs", nargs="+", metavar="RESULT_OR_SCENARIO", help="a scenario file, a saved .npz result, or a batch / sweep folder")
    plot.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    plot.add_argument("--scenario", type=Path, help="the scenario of .npz results (for the obstacles)")
    plot.add_argument("--format", default=",".join(PLOT_FORMATS), help="comma-separated: png, svg (default both)")
    plot.add_argument("--without-field", action="store_true", help="also run each scenario file with every repulsion off and overlay both (Fig. 13)")
    plot.set_defaults(run=_plot)

    reproduce = subparsers.add_parser("reproduce", help="run the paper's scenarios and write report.md with its figures")
    reproduce.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    reproduce.add_argument("--examples", type=Path, help="folder of the paper's scenarios (default: the source tree's examples/)")
    reproduce.add_argument("--quiet", action="store_true", help="no progress bar (there is none when stderr is not a terminal)")
    reproduce.set_defaults(run=_reproduce)


def add_export_options(parser) -> None:
    """The world options of `vrmlgen export`, shared by `batch` and `sweep`."""
    parser.add_argument("--format", default="wrl,x3d,html", help="comma-separated: wrl, x3d, x3dv (ClassicVRML), html (X3DOM page), xite (X_ITE page)")
    parser.add_argument("--colors", choices=("baked", "live"), help="colour response: precomputed, or live Script nodes (default: the scenario's)")
    parser.add_argument("--no-loop", dest="loop", action="store_false", help="play the run once instead of looping")
    parser.add_argument("--no-sensors", dest="sensors", action="store_false", help="do not draw the sensor spheres")
    parser.add_argument("--no-paths", dest="paths", action="store_false", help="do not draw the trajectories")
    parser.add_argument("--tolerance", type=float, default=1e-3, metavar="M", help="keyframe tolerance for positions (default 0.001 m; 0 keeps every frame)")
    parser.add_argument("--heading-tolerance", type=float, default=0.5, metavar="DEG", help="keyframe tolerance for headings (default 0.5 degrees)")
    parser.add_argument("--x3d-version", choices=("4.0", "3.3"), default="4.0")
    parser.add_argument("--x3dom-js", default=None, metavar="URL", help="X3DOM script for the .html page (a local file with --self-contained)")
    parser.add_argument("--x3dom-css", default=None, metavar="URL", help="X3DOM style sheet for the .html page")
    parser.add_argument("--self-contained", action="store_true", help="inline the X3DOM script and style sheet into the page")


def _run_options(parser) -> None:
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder: worlds, .npz results and manifest.json")
    add_export_options(parser)
    parser.add_argument("--jobs", type=_positive, default=_cores(), metavar="N", help=f"worker processes (default: the {_cores()} available cores)")
    parser.add_argument("--executor", choices=("process", "dask"), default="process", help="local worker processes, or a Dask cluster (vrmlgen[dask])")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="the Dask scheduler, e.g. tcp://127.0.0.1:8786 (with --executor dask)")
    parser.add_argument("--force", action="store_true", help="redo every scenario, even those the manifest has done")
    parser.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                        help="progress bar on stderr (default: only when stderr is a terminal)")


def _batch(args) -> int:
    from .batch import file_inputs, find_scenarios
    from .options import ExportOptions

    options = ExportOptions.from_args(args)
    report = _run(args, file_inputs(find_scenarios(args.scenarios, args.out)), options)
    return 1 if report.count("failed") else 0


def _sweep(args) -> int:
    from . import sweep
    from .atomic import write_files
    from .options import ExportOptions

    options = ExportOptions.from_args(args)
    settings = [sweep.parse_setting(text) for text in args.settings]
    report = _run(args, sweep.variants(args.scenario, settings), options)
    rows = sweep.table(report.entries, settings)
    markdown = sweep.to_markdown(rows, settings, [e for e in report.entries if e["status"] == "failed"])
    write_files({args.out / "sweep.csv": sweep.to_csv(rows, settings), args.out / "sweep.md": markdown})
    print(f"\n{markdown}\nwrote {args.out / 'sweep.csv'} and {args.out / 'sweep.md'}")
    return 1 if report.count("failed") else 0


def _plot(args) -> int:
    from .atomic import write_files
    from .scenario.load import PARSERS

    formats = _plot_formats(args.format)
    plots = _plots_module()
    runs = []
    for item in args.inputs:
        runs += plots.load_runs(item, args.scenario)
        if args.without_field and Path(item).suffix.lower() in PARSERS:
            runs.append(plots.without_field_run(item))
    files = {args.out / name: data for name, data in plots.figures(runs, formats).items()}
    write_files(files)
    for path in files:
        print(path)
    return 0


def _reproduce(args) -> int:
    from .atomic import write_files
    from .cli import progress_bar

    _plots_module()
    from . import report

    with progress_bar(args, "reproduce", unit="part") as progress:  # the runs, then the figures
        made = report.reproduce(args.examples or report.EXAMPLES, progress=progress)
    files = {args.out / name: data for name, data in made.items()}
    write_files(files)
    print(f"wrote {args.out / 'report.md'} and {len(files) - 1} figures")
    return 0


def _run(args, inputs, options):
    """The batch on the chosen executor, with the progress bar and the summary table."""
    from .batch import read_manifest, run_batch

    with _executor(args) as executor, _Progress(len(inputs), args.progress) as progress:
        try:
            report = run_batch(inputs, args.out, options, executor, force=args.force, progress=progress)
        except KeyboardInterrupt:
            progress.close()
            finished = len(read_manifest(args.out)["scenarios"])
            print(f"vrmlgen: interrupted: {finished} of {len(inputs)} scenarios finished (see {args.out / 'manifest.json'}); "
                  "run the same command again to resume", file=sys.stderr)
            raise SystemExit(130) from None
    print(summary(report))
    return report


def summary(report) -> str:
    """The table printed at the end: one row per scenario, then the counts."""
    rows = [("status", "reached", "scenario", "input / error")]
    for entry, status in zip(report.entries, report.statuses):
        metrics = entry.get("metrics")
        reached = f"{sum(m['reached'] for m in metrics)}/{len(metrics)}" if metrics else "-"
        rows.append((status, reached, entry["name"], entry.get("error") or entry["input"]))
    widths = [max(len(r[c]) for r in rows) for c in range(3)]
    lines = ["  ".join([*(cell.ljust(w) for cell, w in zip(row[:3], widths)), row[3]]).rstrip() for row in rows]
    counts = ", ".join(f"{report.count(s)} {s}" for s in ("ok", "skipped", "failed"))
    return "\n".join(lines + [f"{len(rows) - 1} scenarios: {counts}"])


class _Progress:
    """A tqdm bar on stderr: done / failed / remaining and an ETA; skipped scenarios leave the total."""

    def __init__(self, total: int, enabled: bool | None):
        from tqdm import tqdm

        self.bar = tqdm(total=total, disable=None if enabled is None else not enabled, file=sys.stderr, unit="scenario",
                        bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}<{remaining}, {rate_fmt}]{postfix}")
        self.counts = {"ok": 0, "failed": 0, "skipped": 0}

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        self.bar.close()

    def __call__(self, entry: dict, status: str) -> None:
        self.counts[status] += 1
        if status == "skipped":
            self.bar.total -= 1
        left = self.bar.total - self.bar.n - (status != "skipped")
        self.bar.set_postfix_str(f"ok {self.counts['ok']}, failed {self.counts['failed']}, left {left}, skipped {self.counts['skipped']}",
                                 refresh=False)
        self.bar.update(status != "skipped")


@contextmanager
def _executor(args):
    if args.executor == "dask":
        yield from _dask(args.scheduler)
        return
    if args.scheduler:
        raise ExportError("--scheduler: needs --executor dask")
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(["vrmlgen.batch"])
    pool = ProcessPoolExecutor(args.jobs, mp_context=context, initializer=_ignore_interrupts)
    try:
        yield pool
    except BaseException:  # interrupted: stop the workers now rather than after their scenarios
        for child in multiprocessing.active_children():
            child.terminate()
        raise
    finally:
        pool.shutdown(cancel_futures=True)


def _dask(address):
    if not address:
        raise ExportError("--executor dask: expected --scheduler ADDRESS, e.g. tcp://127.0.0.1:8786")
    try:
        from distributed import Client
    except ImportError:
        raise ExportError("--executor dask: Dask is not installed: pip install 'vrmlgen[dask]'") from None
    try:
        client = Client(address, timeout="10s")
    except (OSError, TimeoutError, ValueError) as error:
        raise ExportError(f"--scheduler {address}: cannot connect: {error}") from None
    try:
        yield client.get_executor()
    finally:
        client.close()


def _ignore_interrupts() -> None:
    """Workers leave Ctrl-C to the parent, which keeps the manifest and stops them."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _plots_module():
    try:
        from . import plots
    except ImportError as error:
        raise ExportError(f"plots need matplotlib ({error}): pip install 'vrmlgen[plot]'") from None
    return plots


def _plot_formats(text: str) -> tuple[str, ...]:
    formats = tuple(dict.fromkeys(f.strip() for f in text.split(",") if f.strip()))
    if not formats or any(f not in PLOT_FORMATS for f in formats):
        raise ExportError(f"--format: expected some of {', '.join(PLOT_FORMATS)}, got {text!r}")
    return formats


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number of at least 1, got {text!r}")
    return value


def _cores() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
