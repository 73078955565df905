"""`vrmlgen plot`: paths, coordinates and obstacle distances of runs, as PNG and SVG figures."""

from __future__ import annotations

from pathlib import Path

from ..errors import ExportError
from ..scenario.examples import locate
from .output import say, stage

PLOT_FORMATS = ("png", "svg")


def add_command(commands) -> None:
    plot = commands.add_parser("plot", help="paths, coordinates and obstacle distances (PNG, SVG); overlays for several runs",
                               description="Figures of runs; needs matplotlib (pip install matplotlib, or '.[plot]' in the source folder).")
    plot.add_argument("inputs", nargs="+", type=locate, metavar="RESULT_OR_SCENARIO",
                      help="a scenario file or a bundled example's name, a saved .npz result, a trajectory file (JuPedSim SQLite, "
                           "PedPy text, ...), or a batch / sweep folder")
    plot.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    plot.add_argument("--scenario", type=locate, help="the scenario of .npz results (for the obstacles): a file or a bundled example's name")
    plot.add_argument("--format", default=",".join(PLOT_FORMATS), help="comma-separated: png, svg (default both)")
    plot.add_argument("--without-field", action="store_true", help="also run each scenario file with every repulsion off and overlay both (Fig. 13)")
    plot.set_defaults(run=run)


def run(args) -> int:
    from ..atomic import write_files
    from ..scenario.load import PARSERS

    formats = _plot_formats(args.format)
    plots = plots_module()
    runs = []
    with stage(args, "runs"):
        for item in args.inputs:
            runs += plots.load_runs(item, args.scenario)
            if args.without_field and Path(item).suffix.lower() in PARSERS:
                runs.append(plots.without_field_run(item))
    with stage(args, "figures"):
        files = {args.out / name: data for name, data in plots.figures(runs, formats).items()}
    write_files(files)
    for path in files:
        say(args, str(path))
    return 0


def plots_module():
    """`vrmlgen.plots`, or an ExportError saying how to install matplotlib."""
    try:
        from .. import plots
    except ImportError as error:
        raise ExportError(f"plots need matplotlib ({error}): pip install matplotlib (or '.[plot]' in the source folder)") from None
    return plots


def _plot_formats(text: str) -> tuple[str, ...]:
    formats = tuple(dict.fromkeys(f.strip() for f in text.split(",") if f.strip()))
    if not formats or any(f not in PLOT_FORMATS for f in formats):
        raise ExportError(f"--format: expected some of {', '.join(PLOT_FORMATS)}, got {text!r}")
    return formats
