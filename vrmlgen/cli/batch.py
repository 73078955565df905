"""`vrmlgen batch` and `vrmlgen sweep`: many scenarios on worker processes or a Dask cluster.

Exit status: 0 when every scenario succeeded, 1 when any failed, 2 for bad arguments (nothing
written), 130 when interrupted (what finished is kept; the same command resumes).
"""

from __future__ import annotations

import argparse
import os
import sys
from contextlib import contextmanager
from pathlib import Path

from ..errors import ExportError, printable
from ..scenario.examples import locate
from .export import add_export_options, export_options
from .output import say, stage


def add_command(subparsers) -> None:
    batch = subparsers.add_parser("batch", help="simulate and export every scenario of a folder or glob, in parallel, resumable")
    batch.add_argument("scenarios", metavar="SCENARIOS_DIR_OR_GLOB", help="a folder (its scenario files), a glob ('**' recurses), one file or a bundled example's name")
    _run_options(batch)
    batch.set_defaults(run=_batch)

    sweep = subparsers.add_parser("sweep", help="run the grid of a scenario's variants (--set) as a batch, with a table of metrics")
    sweep.add_argument("scenario", type=locate, help="the scenario file (or bundled example's name) whose variants are run")
    sweep.add_argument("--set", dest="settings", action="append", required=True, metavar="PATH=V1,V2,...",
                       help="dotted path into the scenario (list index, item name or * for every item) and its values as TOML; repeat for a grid")
    _run_options(sweep)
    sweep.set_defaults(run=_sweep)


def _run_options(parser) -> None:
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder: worlds, .npz results and manifest.json")
    add_export_options(parser)
    parser.add_argument("--trajectories", metavar="FORMATS", help="also write each run's trajectories: comma-separated sqlite (JuPedSim's, "
                                                                  "version 2), pedpy-txt (the PedPy / Jülich archive text)")
    parser.add_argument("--jobs", type=_positive, default=_cores(), metavar="N", help=f"worker processes (default: the {_cores()} available cores)")
    parser.add_argument("--executor", choices=("process", "dask"), default="process", help="local worker processes, or a Dask cluster (the dask extra) (default process)")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="the Dask scheduler, e.g. tcp://127.0.0.1:8786 (with --executor dask)")
    parser.add_argument("--force", action="store_true", help="redo every scenario, even those the manifest has done")
    parser.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                        help="progress bar on stderr (default: only when stderr is a terminal)")


def _options(args):
    """The export options of a batch or sweep, with the trajectory files it writes."""
    import dataclasses

    from ..trajectories.write import formats_of

    options = export_options(args)
    if args.trajectories is None:
        return options
    formats = formats_of(args.trajectories, "--trajectories", ("sqlite", "pedpy-txt"))
    return dataclasses.replace(options, trajectories=formats)


def _batch(args) -> int:
    from ..batch import file_inputs, find_scenarios

    options = _options(args)
    report = _run(args, file_inputs(find_scenarios(args.scenarios, args.out)), options)
    return 1 if report.count("failed") else 0


def _sweep(args) -> int:
    from .. import sweep
    from ..atomic import write_files

    options = _options(args)
    settings = [sweep.parse_setting(text) for text in args.settings]
    report = _run(args, sweep.variants(args.scenario, settings), options)
    rows = sweep.table(report.entries, settings)
    markdown = sweep.to_markdown(rows, settings, [e for e in report.entries if e["status"] == "failed"])
    write_files({args.out / "sweep.csv": sweep.to_csv(rows, settings), args.out / "sweep.md": markdown})
    say(args, f"\n{markdown}\nwrote {args.out / 'sweep.csv'} and {args.out / 'sweep.md'}")
    return 1 if report.count("failed") else 0


def _run(args, inputs, options):
    """The batch on the chosen executor, with the progress bar and the summary table."""
    from ..batch import read_manifest, run_batch

    shown = False if args.quiet else args.progress
    with stage(args, "batch"), _executor(args) as executor, _Progress(len(inputs), shown) as progress:
        try:
            report = run_batch(inputs, args.out, options, executor, force=args.force, strict=args.strict, progress=progress)
        except KeyboardInterrupt:
            progress.close()
            finished = len(read_manifest(args.out)["scenarios"])
            print(f"vrmlgen: interrupted: {finished} of {len(inputs)} scenarios finished (see {args.out / 'manifest.json'}); "
                  "run the same command again to resume", file=sys.stderr)
            raise SystemExit(130) from None
    say(args, summary(report, args.out))
    return report


def summary(report, out) -> str:
    """The table printed at the end: one row per scenario (its input from here, as the manifest in
    `out` names it from there), then the counts."""
    rows = [("status", "reached", "scenario", "input / error")]
    for entry, status in zip(report.entries, report.statuses):
        metrics = entry.get("metrics")
        reached = f"{sum(m['reached'] for m in metrics)}/{len(metrics)}" if metrics else "-"
        rows.append((status, reached, printable(entry["name"]), printable(entry.get("error") or os.path.relpath(Path(out) / entry["input"]))))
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
        raise ExportError("--executor dask: Dask is not installed: pip install 'dask[distributed]' (or '.[dask]' in the source folder)") from None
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
