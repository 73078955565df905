"""The `vrmlgen` command: composes load → simulate → write; user errors print one line, exit 2."""

from __future__ import annotations

import argparse
import sys
from contextlib import contextmanager
from pathlib import Path

from .batch_cli import add_commands as add_batch_commands
from .batch_cli import add_export_options
from .errors import VrmlgenError
from .markers.cli import add_commands as add_marker_commands


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        return args.run(args)
    except VrmlgenError as error:
        print(f"vrmlgen: error: {error}", file=sys.stderr)
        return 2


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="vrmlgen", description="Simulate agents avoiding obstacles and export animated VRML97/X3D worlds.")
    commands = parser.add_subparsers(required=True, metavar="COMMAND")

    check = commands.add_parser("check", help="validate a scenario file without simulating")
    check.add_argument("scenario", type=Path)
    check.set_defaults(run=_check)

    simulate = commands.add_parser("simulate", help="simulate a scenario: trajectories (CSV, NPZ) and metrics (JSON)")
    simulate.add_argument("scenario", type=Path)
    simulate.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    simulate.add_argument("--quiet", action="store_true", help="no progress bar (there is none when stderr is not a terminal)")
    simulate.set_defaults(run=_simulate)

    export = commands.add_parser("export", help="simulate (or load a saved result) and write animated worlds")
    export.add_argument("scenario", type=Path)
    export.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    export.add_argument("--result", type=Path, metavar="NPZ", help="use a result saved by `vrmlgen simulate` instead of simulating")
    export.add_argument("--quiet", action="store_true", help="no progress bar (there is none when stderr is not a terminal)")
    add_export_options(export)
    export.set_defaults(run=_export)

    add_marker_commands(commands)
    add_batch_commands(commands)
    return parser


def _check(args) -> int:
    from .scenario import load_scenario
    from .sim.navigation import unreachable_agents

    scenario = load_scenario(args.scenario)
    print(f"{args.scenario}: ok: '{scenario.name}', {len(scenario.agents)} agents, {len(scenario.obstacles)} obstacles")
    for name in unreachable_agents(scenario):
        print(f"{args.scenario}: warning: no way leads agent '{name}' to its goal (enclosed, or behind a gap narrower than its body)", file=sys.stderr)
    return 0


def _simulate(args) -> int:
    from .atomic import safe_stem, write_files
    from .scenario import load_scenario
    from .sim import simulate

    scenario = load_scenario(args.scenario)
    with progress_bar(args, "simulate") as progress:
        result = simulate(scenario, progress=progress)
    write_files(result.files(args.out, safe_stem(scenario.name)))  # streamed: CSV and NPZ are not held whole
    print(metrics_table(result))
    return 0


def _export(args) -> int:
    from .atomic import safe_stem, write_files
    from .options import ExportOptions
    from .errors import ExportError
    from .scenario import load_scenario
    from .sim import SimResult, simulate

    options = ExportOptions.from_args(args)
    scenario = load_scenario(args.scenario)
    if args.result:
        result = SimResult.load_npz(args.result)
    else:
        with progress_bar(args, "simulate") as progress:
            result = simulate(scenario, progress=progress)
    if args.result and result.agent_names != tuple(a.name for a in scenario.agents):
        raise ExportError(f"{args.result}: the saved result's agents {list(result.agent_names)} are not the scenario's")
    world = options.world(scenario, result)
    files = {args.out / name: text for name, text in options.render(world, safe_stem(scenario.name)).items()}
    write_files(files)
    for path in files:
        print(path)
    for what, (before, after) in world.stats.items():
        print(f"{what.replace('_', ' ')}: {before} -> {after}")
    return 0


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


def metrics_table(result) -> str:
    """A short aligned table of the per-agent metrics."""
    rows = [("agent", "reached", "arrival s", "|V| m", "path m", "clearance m", "status")]
    for m in result.metrics:
        gaps = list(m.min_clearance["obstacles"].values()) + ([m.min_clearance["agents"]] if m.min_clearance["agents"] is not None else [])
        rows.append((m.name, "yes" if m.reached else "no", "-" if m.arrival_time is None else f"{m.arrival_time:.2f}",
                     f"{m.V_norm:.3f}", f"{m.path_length:.3f}", f"{min(gaps):.3f}" if gaps else "-", m.status))
    widths = [max(len(row[c]) for row in rows) for c in range(len(rows[0]))]
    return "\n".join("  ".join(cell.ljust(w) if c == 0 else cell.rjust(w) for c, (cell, w) in enumerate(zip(row, widths))) for row in rows)


if __name__ == "__main__":
    sys.exit(main())
