"""The figures of PedPy's analyses (`trajectories/analysis.py`), drawn by PedPy's plotting where it
has them: the measurement setup (walkable area, trajectories, the lines and areas found), the N-t
curves and flow at each line, the Voronoi density and speed in each area against time, and the
fundamental diagram (speed against density, a point a frame). A curve a place, its name in the legend."""

from __future__ import annotations

from matplotlib import rc_context
from matplotlib.figure import Figure

from ..trajectories.analysis import FLOW_WINDOW
from ..trajectories.pedpy_formats import pedpy

CROWD_KINDS = ("measurement-setup", "n-t", "flow", "density", "speed", "fundamental-diagram")
_RC = {"font.size": 10, "axes.titlesize": 11, "axes.labelsize": 10, "legend.fontsize": 8}


def analyse_run(run, places=None):
    """PedPy's analyses of a run (`runs.Run`) at `places`, by default those found in it (its
    doors, exits and waiting areas, `trajectories/places.py`): an `Analysis`, None where there is nothing to measure."""
    from ..trajectories.analysis import analyse
    from ..trajectories.geometry import walkable_area
    from ..trajectories.places import find_places

    walkable = run.walkable if run.walkable is not None else walkable_area(run.scenario)
    places = find_places(run.result, walkable, run.scenario.exits, run.scenario.stages) if places is None else places
    return analyse(run.result, walkable, places) if places else None


def run_figures(run) -> dict[str, Figure]:
    """`{kind: Figure}` of PedPy's analyses at the run's doors and exits; none without PedPy or without any."""
    import importlib.util

    if importlib.util.find_spec("pedpy") is None:
        return {}
    analysis = analyse_run(run)
    return {} if analysis is None else crowd_figures(analysis, run.label)


def crowd_figures(analysis, label: str) -> dict[str, Figure]:
    """`{kind: Figure}`: `measurement-setup`, and where anything was measured `n-t`, `flow`,
    `density`, `speed` and `fundamental-diagram`."""
    pp = pedpy()
    fps = analysis.frame_rate
    at_lines = [(m, f"C{k % 10}") for k, m in enumerate(analysis.measured) if m.n_t is not None]
    in_areas = [(m, f"C{k % 10}") for k, m in enumerate(analysis.measured) if m.density is not None]
    kinds = {"n-t": (at_lines, "people across each line (N-t)", lambda ax, m, c: pp.plot_nt(nt=m.n_t, axes=ax, color=c, label=m.place.name)),
             "flow": (at_lines, f"flow across each line, per {FLOW_WINDOW:g} s", _flow),
             "density": (in_areas, "Voronoi density in each area", lambda ax, m, c: pp.plot_density(
                 density=m.density, axes=ax, color=c, label=m.place.name, x_axis="time", framerate=fps, x_label="t / s")),
             "speed": (in_areas, "Voronoi speed in each area", lambda ax, m, c: pp.plot_speed(
                 speed=m.speed, axes=ax, color=c, label=m.place.name, x_axis="time", framerate=fps, x_label="t / s")),
             "fundamental-diagram": (in_areas, "fundamental diagram (Voronoi), a point a frame", _diagram)}
    made = {"measurement-setup": _figure(f"{label}: where PedPy measures", lambda ax: _setup(ax, analysis))}
    for kind, (places, title, draw) in kinds.items():
        if places:
            made[kind] = _figure(f"{label}: {title}", _each(places, draw), legend=True)
    return made


def _each(places, draw):
    """A drawing of every (Measured, colour) of `places` by `draw(axes, measured, colour)`."""
    def draw_all(ax):
        for measured, color in places:
            draw(ax, measured, color)
    return draw_all


def _figure(title: str, draw, legend: bool = False) -> Figure:
    """A figure of one axes that `draw` draws on."""
    with rc_context(_RC):
        figure = Figure(figsize=(8, 5), layout="constrained")
        ax = figure.add_subplot()
        draw(ax)
        ax.set_title(title)
        ax.grid(alpha=0.3)
        if legend and ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best")
    return figure


def _setup(ax, analysis) -> None:
    """PedPy's measurement setup, each line and area named."""
    pp = pedpy()
    places = [m.place for m in analysis.measured]
    pp.plot_measurement_setup(walkable_area=pp.WalkableArea(analysis.walkable), traj=analysis.data, axes=ax, traj_alpha=0.3, traj_width=0.5,
                              measurement_lines=[pp.MeasurementLine([p.line[:2], p.line[2:]]) for p in places if p.line is not None],
                              measurement_areas=[pp.MeasurementArea(p.area) for p in places if p.area is not None],
                              ml_color="C3", ml_width=2.0)
    for place in places:
        x, y = ((place.line[0] + place.line[2]) / 2, (place.line[1] + place.line[3]) / 2) if place.line is not None else place.area.centroid.coords[0]
        ax.annotate(place.name, (x, y), xytext=(4, 4), textcoords="offset points", color="C3", fontsize=8)
    ax.set_aspect("equal")


def _flow(ax, measured, color) -> None:
    flow = measured.flow
    if len(flow):
        ax.step(flow.time, flow.flow, where="pre", color=color, label=measured.place.name)
    ax.set(xlabel="t / s", ylabel="J / 1/s")


def _diagram(ax, measured, color) -> None:
    both = measured.density.merge(measured.speed, on="frame")
    both = both[both.density > 0]
    ax.scatter(both.density, both.speed, s=6, color=color, label=measured.place.name)
    ax.set(xlabel="ρ / 1/m²", ylabel="v / m/s")
