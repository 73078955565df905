"""`vrmlgen report`: PedPy's analyses (N-t curve and flow across a line, Voronoi density and speed in
an area, the fundamental diagram) of a trajectory file, as a Markdown report with CSV tables and
PNG figures."""

from __future__ import annotations

from pathlib import Path

from ..errors import ResultError
from .output import say, stage


def add_command(commands) -> None:
    report = commands.add_parser("report", help="PedPy's crowd analyses of a trajectory file: N-t, flow, density, speed (needs pedpy)",
                                 description="Needs PedPy: pip install pedpy (or '.[pedpy]' in the source folder).")
    report.add_argument("trajectories", type=Path, metavar="TRAJECTORIES",
                        help="a trajectory file `vrmlgen export` reads (JuPedSim SQLite, PedPy text, the .csv or .npz of `vrmlgen simulate`, ...)")
    report.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    report.add_argument("--line", metavar="X1,Y1,X2,Y2", help="a measurement line in the plan (an exit, a door): N-t curve and flow")
    report.add_argument("--area", metavar="X0,Y0,X1,Y1", help="a measurement rectangle in the plan: Voronoi density, speed, fundamental diagram "
                                                              "(a negative first number: --area=-4,-3,-1,3)")
    report.add_argument("--fps", type=float, metavar="HZ", help="frame rate of a file that gives none")
    report.set_defaults(run=run)


def run(args) -> int:
    from .. import __version__
    from ..atomic import safe_stem, write_files
    from ..templating import render
    from ..trajectories import read_trajectories
    from ..trajectories.analysis import analyse, figures, summary
    from ..trajectories.pedpy_formats import pedpy

    if args.line is None and args.area is None:
        raise ResultError("report: give a --line, an --area or both")
    line = None if args.line is None else _numbers(args.line, "--line")
    area = None if args.area is None else _numbers(args.area, "--area")
    if area is not None and not (area[0] < area[2] and area[1] < area[3]):
        raise ResultError(f"--area: expected X0 < X1 and Y0 < Y1, got {args.area!r}")
    pp = pedpy()
    with stage(args, "read trajectories"):
        imported = read_trajectories(args.trajectories, fps=args.fps)
    with stage(args, "analyse"):
        analysis = analyse(imported, line, area)
        numbers = summary(analysis)
    stem = safe_stem(imported.result.name)
    with stage(args, "figures"):
        made = figures(analysis, stem)
    files = {"n_t": f"{stem}.n-t.csv", "n_t_png": f"{stem}.n-t.png", "area": f"{stem}.area.csv", "density_png": f"{stem}.density.png",
             "speed_png": f"{stem}.speed.png", "fd_png": f"{stem}.fundamental-diagram.png"}
    if line is not None:
        made[files["n_t"]] = analysis.n_t.to_csv(index=False, float_format="%.6g")
    if area is not None:
        made[files["area"]] = analysis.density.merge(analysis.speed, on="frame").to_csv(index=False, float_format="%.6g")
    result = imported.result
    text = render("analysis.md", title=result.name, version=__version__, pedpy_version=pp.__version__, source=args.trajectories.name,
                  people=len(result.agent_names), frames=len(result.times), fps=f"{analysis.frame_rate:g}",
                  line=None if line is None else f"({line[0]:g}, {line[1]:g}) - ({line[2]:g}, {line[3]:g})",
                  area=None if area is None else f"({area[0]:g}, {area[1]:g}) - ({area[2]:g}, {area[3]:g})",
                  line_row=[str(numbers.get("crossed")), _unit(numbers.get("first"), "s"), _unit(numbers.get("last"), "s"), _unit(numbers.get("flow"), "1/s")],
                  area_row=[_unit(numbers.get("density"), "1/m²"), _unit(numbers.get("peak_density"), "1/m²"), _unit(numbers.get("speed"), "m/s")],
                  files=files)
    made[f"{stem}.report.md"] = text
    with stage(args, "write"):
        write_files({args.out / name: data for name, data in made.items()})
    for name in sorted(made):
        say(args, str(args.out / name))
    return 0


def _numbers(text: str, flag: str) -> tuple[float, ...]:
    """The four comma-separated numbers of `flag`; ResultError otherwise."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 4 or not all(abs(v) < float("inf") for v in values):
        raise ResultError(f"{flag}: expected 4 comma-separated numbers, got {text!r}")
    return values


def _unit(value, unit: str) -> str:
    return "-" if value is None else f"{value:.3g} {unit}"
