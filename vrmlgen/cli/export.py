"""`vrmlgen export`: simulate (or load a saved result) and write animated worlds; the world options
it shares with `batch` and `sweep`."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import ExportError
from ..world.model import CROWD_AGENTS
from ..scenario.examples import locate
from .output import progress_bar, say, stage


def add_command(commands) -> None:
    export = commands.add_parser("export", help="simulate (or load a saved result) and write animated worlds")
    export.add_argument("scenario", type=locate, help="a scenario file (.toml, .json, .yaml) or a bundled example's name")
    export.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    export.add_argument("--result", type=Path, metavar="NPZ", help="use a result saved by `vrmlgen simulate` instead of simulating")
    add_export_options(export)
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
    from ..scenario import load_scenario
    from ..sim import SimResult, simulate

    options = export_options(args)
    with stage(args, "load"):
        scenario = load_scenario(args.scenario)
    if args.result:
        with stage(args, "load result"):
            result = SimResult.load_npz(args.result, scenario)
    else:
        with stage(args, "simulate"), progress_bar(args, "simulate") as progress:
            result = simulate(scenario, progress=progress)
    with stage(args, "build world"):
        world = options.world(scenario, result)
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
