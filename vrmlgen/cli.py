"""The `vrmlgen` command: composes load → simulate → write; user errors print one line, exit 2."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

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
    simulate.set_defaults(run=_simulate)

    export = commands.add_parser("export", help="simulate (or load a saved result) and write animated worlds")
    export.add_argument("scenario", type=Path)
    export.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    export.add_argument("--format", default="wrl,x3d,html", help="comma-separated: wrl, x3d, x3dv (ClassicVRML), html (X3DOM page), xite (X_ITE page)")
    export.add_argument("--result", type=Path, metavar="NPZ", help="use a result saved by `vrmlgen simulate` instead of simulating")
    export.add_argument("--colors", choices=("baked", "live"), help="colour response: precomputed, or live Script nodes (default: the scenario's)")
    export.add_argument("--no-loop", dest="loop", action="store_false", help="play the run once instead of looping")
    export.add_argument("--no-sensors", dest="sensors", action="store_false", help="do not draw the sensor spheres")
    export.add_argument("--no-paths", dest="paths", action="store_false", help="do not draw the trajectories")
    export.add_argument("--tolerance", type=float, default=1e-3, metavar="M", help="keyframe tolerance for positions (default 0.001 m; 0 keeps every frame)")
    export.add_argument("--heading-tolerance", type=float, default=0.5, metavar="DEG", help="keyframe tolerance for headings (default 0.5 degrees)")
    export.add_argument("--x3d-version", choices=("4.0", "3.3"), default="4.0")
    export.add_argument("--x3dom-js", default=None, metavar="URL", help="X3DOM script for the .html page (a local file with --self-contained)")
    export.add_argument("--x3dom-css", default=None, metavar="URL", help="X3DOM style sheet for the .html page")
    export.add_argument("--self-contained", action="store_true", help="inline the X3DOM script and style sheet into the page")
    export.set_defaults(run=_export)

    add_marker_commands(commands)
    return parser


def _check(args) -> int:
    from .scenario import load_scenario

    scenario = load_scenario(args.scenario)
    print(f"{args.scenario}: ok: '{scenario.name}', {len(scenario.agents)} agents, {len(scenario.obstacles)} obstacles")
    return 0


def _simulate(args) -> int:
    from .atomic import safe_stem, write_files
    from .scenario import load_scenario
    from .sim import simulate

    scenario = load_scenario(args.scenario)
    result = simulate(scenario)
    stem = safe_stem(scenario.name)
    write_files({
        args.out / f"{stem}.csv": result.to_csv(),
        args.out / f"{stem}.npz": result.to_npz(),
        args.out / f"{stem}.metrics.json": json.dumps(result.metrics_json(), indent=2) + "\n",
    })
    print(metrics_table(result))
    return 0


def _export(args) -> int:
    from .atomic import safe_stem, write_files
    from .errors import ExportError
    from .writers import FORMATS, render
    from .scenario import load_scenario
    from .sim import SimResult, simulate
    from .world import build_world

    formats = [f.strip() for f in args.format.split(",") if f.strip()]
    unknown = [f for f in formats if f not in FORMATS]
    if unknown or not formats:
        raise ExportError(f"--format: expected some of {', '.join(FORMATS)}, got {args.format!r}")
    if args.tolerance < 0 or args.heading_tolerance < 0:
        raise ExportError("--tolerance and --heading-tolerance: expected numbers of at least 0")
    scenario = load_scenario(args.scenario)
    result = SimResult.load_npz(args.result) if args.result else simulate(scenario)
    if args.result and result.agent_names != tuple(a.name for a in scenario.agents):
        raise ExportError(f"{args.result}: the saved result's agents {list(result.agent_names)} are not the scenario's")
    world = build_world(scenario, result, colors=args.colors, loop=args.loop, sensors=args.sensors, paths=args.paths,
                        position_tolerance=args.tolerance, heading_tolerance=args.heading_tolerance)
    page = {k: v for k, v in (("js_url", args.x3dom_js), ("css_url", args.x3dom_css)) if v} | {"self_contained": args.self_contained}
    options = {"x3d": {"version": args.x3d_version}, "x3dv": {"version": args.x3d_version}, "html": page}
    stem = safe_stem(scenario.name)
    files = {args.out / f"{stem}{FORMATS[f]}": render(world, f"{stem}{FORMATS[f]}", **options.get(f, {})) for f in formats}
    write_files(files)
    for path in files:
        print(path)
    for what, (before, after) in world.stats.items():
        print(f"{what.replace('_', ' ')}: {before} -> {after}")
    return 0


def metrics_table(result) -> str:
    """A short aligned table of the per-agent metrics."""
    rows = [("agent", "reached", "arrival s", "|V| m", "path m", "clearance m")]
    for m in result.metrics:
        gaps = list(m.min_clearance["obstacles"].values()) + ([m.min_clearance["agents"]] if m.min_clearance["agents"] is not None else [])
        rows.append((m.name, "yes" if m.reached else "no", "-" if m.arrival_time is None else f"{m.arrival_time:.2f}",
                     f"{m.V_norm:.3f}", f"{m.path_length:.3f}", f"{min(gaps):.3f}" if gaps else "-"))
    widths = [max(len(row[c]) for row in rows) for c in range(len(rows[0]))]
    return "\n".join("  ".join(cell.ljust(w) if c == 0 else cell.rjust(w) for c, (cell, w) in enumerate(zip(row, widths))) for row in rows)


if __name__ == "__main__":
    sys.exit(main())
