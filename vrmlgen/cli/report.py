"""`vrmlgen report`: PedPy's analyses (N-t curve and flow across a line, Voronoi density and speed in
an area, the fundamental diagram) at the doors and exits of a run or a trajectory file, or at a
line and an area given by hand, as a Markdown report with CSV tables and PNG figures."""

from __future__ import annotations

from pathlib import Path

from ..errors import ResultError
from ..scenario.examples import locate
from .output import say, stage


def add_command(commands) -> None:
    report = commands.add_parser("report", help="PedPy's crowd analyses at the doors and exits: N-t, flow, density, speed (needs pedpy)",
                                 description="Needs PedPy: pip install pedpy (or '.[pedpy]' in the source folder). Without --line and "
                                             "--area it measures at every door and exit it finds (docs/trajectories.md).")
    report.add_argument("input", type=locate, metavar="TRAJECTORIES_OR_SCENARIO",
                        help="a trajectory file `vrmlgen export` reads (JuPedSim SQLite, PedPy text, the .csv or .npz of `vrmlgen simulate`, ...), "
                             "a scenario file or a bundled example's name (simulated here), or a batch / sweep folder")
    report.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    report.add_argument("--line", metavar="X1,Y1,X2,Y2", help="a measurement line in the plan (an exit, a door) instead of those found: N-t curve and flow")
    report.add_argument("--area", metavar="X0,Y0,X1,Y1", help="a measurement rectangle in the plan instead of those found: Voronoi density, speed, "
                                                              "fundamental diagram (a negative first number: --area=-4,-3,-1,3)")
    report.add_argument("--scenario", type=locate, help="the scenario of a saved .npz result (its exits and walkable area): a file or a bundled example's name")
    report.add_argument("--fps", type=float, metavar="HZ", help="frame rate of a file that gives none")
    report.set_defaults(run=run)


def run(args) -> int:
    from ..atomic import safe_stem, write_files
    from ..batch import unique_stems
    from ..trajectories import is_trajectory_file
    from ..trajectories.pedpy_formats import pedpy
    from .plot import plots_module

    given = _given(args.line, args.area)
    pedpy()
    plots = plots_module()
    from ..plots.crowd import analyse_run

    with stage(args, "read"):
        saved = Path(args.input).suffix.lower() == ".npz" and args.scenario is not None
        runs = [plots.runs.imported_run(Path(args.input), args.fps)] if is_trajectory_file(args.input) and not saved else plots.load_runs(args.input, args.scenario)
    made = {}
    for one, stem in zip(runs, unique_stems([safe_stem(r.label) for r in runs], [".report.md"])):
        with stage(args, "analyse"):
            analysis = analyse_run(one, given)
        if analysis is not None:  # of a folder's runs, those with a door or an exit
            with stage(args, "figures"):
                made |= _files(one, analysis, stem, plots, Path(args.input).name)
    if not made:
        raise ResultError(f"{args.input}: found no door (a passage 0.4 to 2.4 m wide between wider parts) and no exit (nobody leaves "
                          "before the end) to measure at; give a --line or an --area")
    with stage(args, "write"):
        write_files({args.out / name: data for name, data in made.items()})
    for name in sorted(made):
        say(args, str(args.out / name))
    return 0


def _files(one, analysis, stem: str, plots, source: str) -> dict[str, bytes | str]:
    """The report, its CSV tables and PNG figures of one run, by file name."""
    import pandas

    from .. import __version__
    from ..plots.crowd import crowd_figures
    from ..templating import render
    from ..trajectories.analysis import summary
    from ..trajectories.pedpy_formats import pedpy

    kinds = crowd_figures(analysis, one.label)
    made = plots.to_files({f"{stem}.{kind}": figure for kind, figure in kinds.items()}, ("png",))
    at_lines = [m for m in analysis.measured if m.n_t is not None]
    in_areas = [m for m in analysis.measured if m.density is not None]
    tables = {"n-t": [m.n_t.assign(place=m.place.name) for m in at_lines], "flow": [m.flow.assign(place=m.place.name) for m in at_lines],
              "area": [m.density.merge(m.speed, on="frame").assign(place=m.place.name) for m in in_areas]}
    for name, parts in tables.items():
        if parts:
            table = pandas.concat(parts)
            made[f"{stem}.{name}.csv"] = table[["place", *(c for c in table.columns if c != "place")]].to_csv(index=False, float_format="%.6g")
    numbers = [(m, summary(m)) for m in analysis.measured]
    result = one.result
    made[f"{stem}.report.md"] = render(
        "analysis.md", title=one.label, version=__version__, pedpy_version=pedpy().__version__, source=source,
        people=len(result.agent_names), frames=len(result.times), fps=f"{analysis.frame_rate:g}", stem=stem,
        line_rows=[[m.place.name, _line(m.place.line), str(n["crossed"]), _unit(n["first"], "s"), _unit(n["last"], "s"), _unit(n["flow"], "1/s")]
                   for m, n in numbers if m.n_t is not None],
        area_rows=[[m.place.name, _area(m.place.area), _unit(n["density"], "1/m²"), _unit(n["peak_density"], "1/m²"), _unit(n["speed"], "m/s")]
                   for m, n in numbers if m.density is not None])
    return made


def _given(line_text, area_text):
    """The place given by hand (`--line`, `--area`) as a one-place list, None when neither is."""
    import shapely

    from ..trajectories.places import Place

    if line_text is None and area_text is None:
        return None
    line = None if line_text is None else _numbers(line_text, "--line")
    area = None if area_text is None else _numbers(area_text, "--area")
    if area is not None and not (area[0] < area[2] and area[1] < area[3]):
        raise ResultError(f"--area: expected X0 < X1 and Y0 < Y1, got {area_text!r}")
    if line is not None and line[:2] == line[2:]:
        raise ResultError(f"--line: expected two different ends, got {line_text!r}")
    return [Place("given", line, None if area is None else shapely.box(*area))]


def _numbers(text: str, flag: str) -> tuple[float, ...]:
    """The four comma-separated numbers of `flag`; ResultError otherwise."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 4 or not all(abs(v) < float("inf") for v in values):
        raise ResultError(f"{flag}: expected 4 comma-separated numbers, got {text!r}")
    return values


def _line(line) -> str:
    return f"{_point(line[:2])} - {_point(line[2:])}"


def _area(area) -> str:
    """A rectangle by its corners, to the centimetre."""
    return " ".join(_point(p) for p in area.exterior.coords[:-1])


def _point(xy) -> str:
    return f"({round(xy[0], 2):g}, {round(xy[1], 2):g})"


def _unit(value, unit: str) -> str:
    return "-" if value is None else f"{value:.3g} {unit}"
