"""`vrmlgen export`: simulate (or load a saved result, or read a trajectory file) and write animated
worlds; the world options it shares with `batch` and `sweep`."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from ..errors import ExportError
from ..scenario.examples import locate
from ..trajectories import DEFAULT_RADIUS, DEFAULT_WALL_HEIGHT, KINDS
from ..world.model import CROWD_AGENTS
from .output import kept, progress_bar, say, stage


def add_command(commands) -> None:
    export = commands.add_parser("export", help="simulate (or load a saved result, or read a trajectory file) and write animated worlds")
    export.add_argument("scenario", type=locate, metavar="SCENARIO|TRAJECTORIES",
                        help="a scenario file (.toml, .json, .yaml), a bundled example's name, or a trajectory file: JuPedSim SQLite, "
                             "PedPy / Jülich text (.txt), the .csv or .npz of `vrmlgen simulate`, Vadere (.traj), Viswalk (.pp), Pathfinder (.csv; "
                             ".json with --trajectory-format pathfinder-json)")
    export.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    export.add_argument("--result", type=Path, metavar="NPZ", help="use a result saved by `vrmlgen simulate` instead of simulating")
    add_export_options(export)
    trajectories = export.add_argument_group("trajectory files")
    trajectories.add_argument("--trajectory-format", choices=KINDS, help="the kind of trajectory file (default: by its content and ending)")
    trajectories.add_argument("--fps", type=float, metavar="HZ", help="frame rate of a file that gives none (PedPy text without a header, Vadere)")
    trajectories.add_argument("--radius", type=float, metavar="M", help=f"radius of the bodies drawn (default {DEFAULT_RADIUS} m; a .npz: the simulated radii)")
    trajectories.add_argument("--wall-height", type=float, default=DEFAULT_WALL_HEIGHT, metavar="M",
                              help=f"height of the walls round the walkable area (default {DEFAULT_WALL_HEIGHT:g} m)")
    trajectories.add_argument("--environment", type=Path, metavar="WORLD", help="an existing world (.wrl, .x3d, ...) placed in place of the floor and walls")
    export.set_defaults(run=run)


def add_export_options(parser) -> None:
    """The world options of `vrmlgen export`, shared by `batch` and `sweep`."""
    parser.add_argument("--format", default="wrl,x3d,html", help="comma-separated: wrl, x3d, x3dv (ClassicVRML); wrz, x3dz, x3dvz (the same gzip-compressed); "
                                                                  "html (X3DOM page), xite (X_ITE page) (default wrl,x3d,html)")
    parser.add_argument("--colors", choices=("baked", "live"), help="colour response: precomputed, or live Script nodes (default: the scenario's)")
    parser.add_argument("--no-loop", dest="loop", action="store_false", help="play the run once instead of looping")
    parser.add_argument("--sensors", action=argparse.BooleanOptionalAction, default=None,
                        help=f"draw the sensor spheres (default: below {CROWD_AGENTS} agents)")
    parser.add_argument("--paths", action=argparse.BooleanOptionalAction, default=None,
                        help=f"draw the trajectories (default: below {CROWD_AGENTS} agents)")
    parser.add_argument("--tolerance", type=float, default=None, metavar="M",
                        help=f"keyframe tolerance for positions (default 0.001 m, 0.01 m from {CROWD_AGENTS} agents; 0 keeps every frame)")
    parser.add_argument("--heading-tolerance", type=float, default=0.5, metavar="DEG", help="keyframe tolerance for headings (default 0.5 degrees)")
    parser.add_argument("--x3d-version", choices=("4.0", "3.3"), default="4.0", help="X3D version of .x3d/.x3dv files (default 4.0)")
    parser.add_argument("--x3dom-js", default=None, metavar="URL", help="X3DOM script for the .html page (default x3dom.org; a local file with --self-contained)")
    parser.add_argument("--x3dom-css", default=None, metavar="URL", help="X3DOM style sheet for the .html page (default x3dom.org's; the packaged one with --self-contained)")
    parser.add_argument("--embed-environment", action="store_true",
                        help="draw a scenario's environment (world.environment) as the shapes vrmlgen read from it, in every format; "
                             "by default .wrl/.x3dv/.x3d worlds Inline its file, copied beside them (the pages always embed it)")
    parser.add_argument("--self-contained", action="store_true",
                        help="pages that work offline: X3DOM (packaged, or --x3dom-js/--x3dom-css) inlined into the .html page, "
                             "the packaged X_ITE written beside the .xite.html page (in x_ite/)")


def export_options(args):
    """The ExportOptions of parsed export flags; ExportError for a bad format or tolerance."""
    from ..export_options import ExportOptions
    from ..writers import FORMATS

    formats = tuple(dict.fromkeys(f.strip() for f in args.format.split(",") if f.strip()))
    if not formats or any(f not in FORMATS for f in formats):
        raise ExportError(f"--format: expected some of {', '.join(FORMATS)}, got {args.format!r}")
    if not (0 <= (args.tolerance or 0) < float("inf") and 0 <= args.heading_tolerance < float("inf")):
        raise ExportError("--tolerance and --heading-tolerance: expected finite numbers of at least 0")
    return ExportOptions(formats=formats, colors=args.colors, loop=args.loop, sensors=args.sensors, paths=args.paths,
                         position_tolerance=args.tolerance, heading_tolerance=args.heading_tolerance, x3d_version=args.x3d_version,
                         x3dom_js=args.x3dom_js, x3dom_css=args.x3dom_css, self_contained=args.self_contained,
                         embed_environment=args.embed_environment)


def run(args) -> int:
    from ..atomic import safe_stem, write_files
    from ..trajectories import is_trajectory_file

    options = export_options(args)
    imported = args.trajectory_format is not None or is_trajectory_file(args.scenario)
    scenario, result, floor = (_read_trajectories if imported else _simulate)(args)
    if imported and options.sensors is None:  # a file's people sensed nothing
        options = dataclasses.replace(options, sensors=False)
    with stage(args, "build world"):
        world = options.world(scenario, result, floor)
    with stage(args, "render"):
        made = options.render(world, safe_stem(scenario.name))
    with stage(args, "write"):
        write_files({args.out / name: data for name, data in made.items()})
    for name in made:
        if "/" not in name:  # the worlds; a page's runtime goes into a folder of its own
            say(args, str(args.out / name))
    for folder in sorted({name.split("/")[0] for name in made if "/" in name}):
        what = "the environment the worlds Inline" if folder.startswith("environment-") else "the X_ITE runtime the self-contained page loads"
        say(args, f"{args.out / folder}/ ({what})")
    for what, (before, after) in world.stats.items():
        say(args, f"{what.replace('_', ' ')}: {before} -> {after}")
    return 0


def _simulate(args) -> tuple:
    """A scenario and its run (or its saved result): (scenario, result, no floor)."""
    from ..scenario import load_scenario

    given = [f"--{name.replace('_', '-')}" for name in ("fps", "radius", "environment") if getattr(args, name) is not None]
    if given:
        raise ExportError(f"{given[0]}: for a trajectory file, not a scenario ({args.scenario})")
    with stage(args, "load"):
        scenario = load_scenario(args.scenario)
    from ..sim import SimResult, simulate  # the engine and its compiled loops, once the scenario holds

    if args.result:
        with stage(args, "load result"):
            return scenario, kept(SimResult.load_npz(args.result, scenario)), None
    with stage(args, "simulate"), progress_bar(args, "simulate") as progress:
        return scenario, kept(simulate(scenario, progress=progress)), None


def _read_trajectories(args) -> tuple:
    """A trajectory file as (scenario, result, floor): its people, walls and floor."""
    from ..trajectories import read_trajectories
    from ..trajectories.scene import floor_of, scenario_of

    if args.result:
        raise ExportError(f"--result: for a scenario, not a trajectory file ({args.scenario})")
    for flag, value in (("--fps", args.fps), ("--radius", args.radius), ("--wall-height", args.wall_height)):
        if value is not None and not (0 < value < float("inf")):
            raise ExportError(f"{flag}: expected a positive number, got {value:g}")
    with stage(args, "read trajectories"):
        imported = read_trajectories(args.scenario, args.trajectory_format, args.fps, args.radius)
    with stage(args, "load"):
        return scenario_of(imported, args.wall_height, args.environment), imported.result, floor_of(imported, args.environment)
