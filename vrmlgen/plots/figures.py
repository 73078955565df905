"""The figures: paths on the ground plane (the paper's Fig. 10), coordinates against time (Fig. 11),
distance to the nearest obstacle against time, overlays of several runs per agent (Figs. 12, 13),
and for runs people left by exits the evacuation curve (people out against time).

Figures are `matplotlib.figure.Figure` objects (no pyplot state, no display needed); `to_files`
renders them to PNG and SVG bytes, the same bytes for the same runs.
"""

from __future__ import annotations

import io
import math

import numpy as np
from matplotlib import rc_context
from matplotlib.figure import Figure
from matplotlib.patches import Circle, PathPatch, Polygon, Rectangle
from matplotlib.path import Path

from ..batch import unique_stems
from ..scenario.model import BoxObstacle, CylinderObstacle, MeshObstacle, PlaneObstacle, SphereObstacle, WallObstacle
from ..sim.obstacles import center_of
from .crowd import CROWD_KINDS, run_figures
from .runs import Run, obstacle_distances

FORMATS = ("png", "svg")
MAX_PANELS = 16  # overlays draw at most this many agents, one panel each
ZOOM_FROM = 0.05  # m: overlays zoom in where one agent's paths lie at least this far apart
KINDS = ("paths", "coordinates", "clearance", "evacuation", *CROWD_KINDS)
_RC = {"svg.hashsalt": "vrmlgen", "svg.fonttype": "none", "font.size": 10, "axes.titlesize": 11, "axes.labelsize": 10, "legend.fontsize": 8}


def figures(runs: list[Run], formats=FORMATS) -> dict[str, bytes]:
    """`{file name: bytes}`: every run's paths, coordinates, (with obstacles) clearance, (when
    people left by exits) evacuation curve and (with PedPy installed) PedPy's analyses at its
    doors and exits (`crowd.py`); several runs of the same agents also get `overlay-paths` and
    `overlay-clearance`."""
    endings = [f"-{kind}.{fmt}" for kind in KINDS for fmt in formats]
    stems = unique_stems(["overlay", *(r.label for r in runs)], endings)[1:]
    made = {}
    for run, stem in zip(runs, stems):
        made[f"{stem}-paths"] = paths_figure(run)
        made[f"{stem}-coordinates"] = coordinates_figure(run)
        if run.scenario.obstacles:
            made[f"{stem}-clearance"] = clearance_figure(run)
        if run.result.departures():
            made[f"{stem}-evacuation"] = evacuation_figure(run)
        made |= {f"{stem}-{kind}": figure for kind, figure in run_figures(run).items()}
    if len(runs) > 1 and len({r.result.agent_names for r in runs}) == 1:
        made["overlay-paths"] = overlay_figure(runs)
        if runs[0].scenario.obstacles:
            made["overlay-clearance"] = overlay_clearance_figure(runs)
    return to_files(made, formats)


def to_files(made: dict[str, Figure], formats=FORMATS) -> dict[str, bytes]:
    files = {}
    with rc_context(_RC):
        for name, figure in made.items():
            for fmt in formats:
                buffer = io.BytesIO()
                figure.savefig(buffer, format=fmt, dpi=150, metadata={"Date": None} if fmt == "svg" else None)
                files[f"{name}.{fmt}"] = buffer.getvalue()
                figure.set_layout_engine("none")  # laid out once: the other formats keep its places
    return files


def paths_figure(run: Run) -> Figure:
    """The agents' paths on the ground plane, obstacles to scale, starts (o) and goals (x)."""
    with rc_context(_RC):
        figure = Figure(figsize=(9, 6), layout="constrained")
        ax = figure.add_subplot()
        _ground(ax, run)
        _obstacles(ax, run)
        _exits(ax, run)
        for a, agent in enumerate(run.scenario.agents):
            _path(ax, run.result.positions[:, a], agent.color, agent.name, agent.goal)
        _finish_ground(ax, f"{run.label}: paths on the ground plane")
        if len(run.scenario.agents) <= 12:
            ax.legend(loc="best")
    return figure


def coordinates_figure(run: Run) -> Figure:
    """x, y and z of every agent's centre against time."""
    with rc_context(_RC):
        figure = Figure(figsize=(9, 7), layout="constrained")
        axes = figure.subplots(3, 1, sharex=True)
        for k, (ax, axis) in enumerate(zip(axes, "xyz")):
            for a, agent in enumerate(run.scenario.agents):
                ax.plot(run.result.times, run.result.positions[:, a, k], color=agent.color, lw=1.4, label=agent.name)
            ax.set_ylabel(f"{axis} (m)")
            ax.grid(alpha=0.3)
        axes[0].set_title(f"{run.label}: coordinates of each agent against time")
        axes[-1].set_xlabel("time t (s)")
        if len(run.scenario.agents) <= 12:
            axes[0].legend(loc="best", ncols=min(4, len(run.scenario.agents)))
    return figure


def clearance_figure(run: Run) -> Figure:
    """Distance d from each agent's centre to the nearest obstacle surface, with the sensor range D
    (the sensor detects when d <= D) and the body radius r (contact when d <= r)."""
    nearest = obstacle_distances(run).min(axis=2)
    with rc_context(_RC):
        figure = Figure(figsize=(9, 5), layout="constrained")
        ax = figure.add_subplot()
        for a, agent in enumerate(run.scenario.agents):
            ax.plot(run.result.times, nearest[:, a], color=agent.color, lw=1.4, label=agent.name)
        _limits(ax, run.scenario.agents)
        ax.set_title(f"{run.label}: distance to the nearest obstacle")
        _clearance_axes(ax)
        ax.legend(loc="best")
    return figure


def evacuation_figure(run: Run) -> Figure:
    """People out against time: a step up at each departure, by every exit together and (with more
    than one) by each."""
    gone = run.result.departures()
    curves = ([("all exits", sorted(t for times in gone.values() for t in times))] if len(gone) > 1 else []) + list(gone.items())
    end = float(run.result.times[-1])
    with rc_context(_RC):
        figure = Figure(figsize=(9, 5), layout="constrained")
        ax = figure.add_subplot()
        for label, times in curves:
            ax.step([0.0, *times, end], [0, *range(1, len(times) + 1), len(times)], where="post", lw=1.6, label=f"{label}: {len(times)} out, the last at {times[-1]:g} s")
        ax.set_xlim(0, end)
        ax.set_ylim(0, len(run.result.agent_names) * 1.05)
        ax.axhline(len(run.result.agent_names), color="0.35", ls=":", lw=1, label=f"everyone: {len(run.result.agent_names)}")
        ax.set_title(f"{run.label}: people out against time")
        ax.set_xlabel("time t (s)")
        ax.set_ylabel("people out")
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right")
    return figure


def overlay_figure(runs: list[Run]) -> Figure:
    """One panel per agent: its path in every run over the first run's obstacles."""
    agents = runs[0].scenario.agents[:MAX_PANELS]
    with rc_context(_RC):
        figure, panels = _panels(agents, 5.2)
        colors = _run_colors(len(runs))
        for a, (ax, agent) in enumerate(zip(panels, agents)):
            _ground(ax, runs[0])
            _obstacles(ax, runs[0])
            for run, color in zip(runs, colors):
                _path(ax, run.result.positions[:, a], color, run.label, agent.goal)
            _finish_ground(ax, f"{agent.name}: paths")
            ax.legend(loc="best")
            _zoom(ax, runs, a, colors)
        figure.suptitle(_overlay_title(runs, "paths on the ground plane"))
    return figure


def overlay_clearance_figure(runs: list[Run]) -> Figure:
    """One panel per agent: its distance to the nearest obstacle in every run."""
    agents = runs[0].scenario.agents[:MAX_PANELS]
    nearest = [obstacle_distances(run).min(axis=2) for run in runs]
    with rc_context(_RC):
        figure, panels = _panels(agents, 3.8)
        for a, (ax, agent) in enumerate(zip(panels, agents)):
            for run, d, color in zip(runs, nearest, _run_colors(len(runs))):
                ax.plot(run.result.times, d[:, a], color=color, lw=1.4, label=run.label)
            _limits(ax, [agent])
            ax.set_title(f"{agent.name}: distance to the nearest obstacle")
            _clearance_axes(ax)
            ax.legend(loc="best")
        figure.suptitle(_overlay_title(runs, "distance to the nearest obstacle"))
    return figure


def _zoom(ax, runs, a: int, colors) -> None:
    """An inset around where the runs' paths of agent `a` lie farthest apart (none where they stay
    within `ZOOM_FROM` of each other)."""
    tracks = np.stack([run.result.positions[:, a] for run in runs])  # (runs, T, 3), the same times
    spread = np.linalg.norm(tracks[:, None] - tracks[None], axis=-1).max(axis=(0, 1))
    frame = int(np.argmax(spread))
    if spread[frame] < ZOOM_FROM:
        return
    x, _, z = tracks[:, frame].mean(axis=0)
    half = max(2.0, 4 * float(spread[frame]))
    inset = ax.inset_axes([0.04, 0.1, 0.34, 0.34])
    _obstacles(inset, runs[0])
    for run, color in zip(runs, colors):
        inset.plot(run.result.positions[:, a, 0], run.result.positions[:, a, 2], color=color, lw=1.4)
    inset.set_xlim(x - half, x + half)
    inset.set_ylim(z - half, z + half)
    inset.set_aspect("equal")
    inset.tick_params(labelsize=7)
    inset.set_title(f"zoom: {2 * half:.3g} m wide", fontsize=7)
    ax.indicate_inset_zoom(inset, edgecolor="0.4")


def _panels(agents, height):
    columns = 1 if len(agents) == 1 else 2
    rows = math.ceil(len(agents) / columns)
    figure = Figure(figsize=(6.5 * columns, height * rows), layout="constrained")
    panels = np.atleast_1d(figure.subplots(rows, columns, squeeze=False).ravel())
    for ax in panels[len(agents):]:
        ax.set_visible(False)
    return figure, panels


def _overlay_title(runs, what) -> str:
    more = len(runs[0].scenario.agents) - MAX_PANELS
    return f"{what}: {len(runs)} runs" + (f" (first {MAX_PANELS} agents of {len(runs[0].scenario.agents)})" if more > 0 else "")


def _run_colors(count: int):
    from matplotlib import colormaps

    return [colormaps["viridis"](0.85 * k / max(count - 1, 1)) for k in range(count)]


def _path(ax, xyz, color, label, goal) -> None:
    ax.plot(xyz[:, 0], xyz[:, 2], color=color, lw=1.6, label=label)
    ax.plot(xyz[0, 0], xyz[0, 2], "o", color=color, ms=5)
    ax.plot(goal[0], goal[2], "x", color=color, ms=7, mew=2)


def _ground(ax, run: Run) -> None:
    width, depth = run.scenario.world.ground
    ax.add_patch(Rectangle((-width / 2, -depth / 2), width, depth, color=run.scenario.world.ground_color, alpha=0.15, lw=0))


def _finish_ground(ax, title: str) -> None:
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_title(f"{title} (o start, x goal)")
    ax.grid(alpha=0.3)


def _limits(ax, agents) -> None:
    """Distances up to three sensor ranges, with the sensor ranges and body radii marked."""
    ax.set_ylim(0, 3 * max(a.sensor_radius for a in agents))
    for value, what, style in sorted({(a.sensor_radius, "sensor range D", "--") for a in agents} | {(a.radius, "contact r", ":") for a in agents}):
        ax.axhline(value, color="0.35", ls=style, lw=1, label=f"{what} = {value:g} m")


def _clearance_axes(ax) -> None:
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("d, centre to surface (m)")
    ax.grid(alpha=0.3)


def _obstacles(ax, run: Run) -> None:
    """Every obstacle's footprint on the ground; moving ones at their start (filled), their end
    (outline) and their track (dotted)."""
    dynamic = {name: k for k, name in enumerate(run.result.dynamic_names)}
    height = float(np.mean([a.start[1] for a in run.scenario.agents]))
    for obstacle in run.scenario.obstacles:
        shape = obstacle.as_box() if isinstance(obstacle, WallObstacle) else obstacle
        x, _, z = center_of(shape)
        if isinstance(shape, PlaneObstacle):
            _plane(ax, shape, height)
            continue
        edge = tuple(0.6 * c for c in shape.color)
        ax.add_patch(_footprint(shape, x, z, facecolor=shape.color, edgecolor=edge, alpha=0.55 if shape.name in dynamic else 0.9))
        if shape.name in dynamic:
            track = run.result.obstacle_positions[:, dynamic[shape.name]]
            ax.plot(track[:, 0], track[:, 2], ":", color=edge, lw=1.2)
            ax.add_patch(_footprint(shape, track[-1, 0], track[-1, 2], facecolor="none", edgecolor=edge, ls="--"))
        ax.annotate(shape.name, (x, z), ha="center", va="center", fontsize=7, color="0.1")


def _exits(ax, run: Run) -> None:
    """Every exit's line or outline, dashed green, with its name."""
    from ..scenario.exits import point, shape

    for k, exit_ in enumerate(run.scenario.exits):
        geometry = shape(exit_, f"exits[{k}]")
        x, z = (geometry.exterior if geometry.geom_type == "Polygon" else geometry).xy
        ax.plot(x, z, "--", color="#009e73", lw=2)
        ax.annotate(exit_.name, point(geometry), ha="left", va="bottom", fontsize=7, color="#00573f")


def _footprint(shape, x: float, z: float, **style):
    """The obstacle's outline on the x-z plane: circles for round shapes, the turned rectangle of a
    box, the shadow of a mesh's triangles (its holes stay open, as detection sees them)."""
    if isinstance(shape, (SphereObstacle, CylinderObstacle)):
        return Circle((x, z), shape.radius, **style)
    c, s = math.cos(shape.yaw), math.sin(shape.yaw)
    if isinstance(shape, MeshObstacle):
        return _mesh_shadow(shape.loaded_mesh.vertices * shape.scale, shape.loaded_mesh.faces, x, z, c, s, **style)
    assert isinstance(shape, BoxObstacle)
    half_x, half_z = shape.size[0] / 2, shape.size[2] / 2
    local = [(-half_x, -half_z), (half_x, -half_z), (half_x, half_z), (-half_x, half_z)]
    # a turn by yaw about +Y takes (x, z) to (x·cos + z·sin, -x·sin + z·cos)
    return Polygon([(x + u * c + v * s, z - u * s + v * c) for u, v in local], closed=True, **style)


def _mesh_shadow(vertices, faces, x: float, z: float, c: float, s: float, **style):
    """The union of a turned mesh's triangles seen from above, as one patch: every triangle wound
    the same way, so that the fill (non-zero rule) covers each point they cover once."""
    ground = np.stack([x + vertices[:, 0] * c + vertices[:, 2] * s, z - vertices[:, 0] * s + vertices[:, 2] * c], axis=-1)
    tri = ground[faces]  # (F, 3, 2)
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    clockwise = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] < 0
    tri[clockwise] = tri[clockwise][:, ::-1]
    points = np.concatenate([tri, tri[:, :1]], axis=1).reshape(-1, 2)
    codes = np.tile([Path.MOVETO, Path.LINETO, Path.LINETO, Path.CLOSEPOLY], len(tri))
    return PathPatch(Path(points, codes), **style)


def _plane(ax, plane: PlaneObstacle, height: float) -> None:
    """A plane's trace at the agents' height: a segment of the plane's drawn size."""
    n = np.asarray(plane.normal)
    horizontal = math.hypot(n[0], n[2])
    if horizontal < 1e-9:
        return  # a horizontal plane has no trace on the ground plot
    p = np.asarray(plane.point, float)
    shift = n[1] * (height - p[1]) / horizontal**2  # move P0 along (nx, nz) onto the trace
    cx, cz = p[0] - shift * n[0], p[2] - shift * n[2]
    dx, dz = -n[2] / horizontal * plane.size / 2, n[0] / horizontal * plane.size / 2
    ax.plot([cx - dx, cx + dx], [cz - dz, cz + dz], color=tuple(0.6 * c for c in plane.color), lw=3)
    ax.annotate(plane.name, (cx, cz), ha="center", va="bottom", fontsize=7)
