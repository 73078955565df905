"""The analyses crowd engineers ask for, computed by PedPy (the `pedpy` extra) on any trajectories
vrmlgen reads or writes: the N-t curve and flow across a measurement line (an exit, a door), and
Voronoi density and speed in a measurement area, hence the fundamental diagram.

Everything is in the plan's coordinates (x, y), as the trajectory files have them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ResultError
from .geometry import walkable_of
from .pedpy_formats import pedpy
from .rows import Imported

SPEED_FRAMES = 0.5  # s: individual speeds over this window (PedPy's frame_step), one-sided at a trajectory's ends
FLOW_WINDOW = 1.0  # s: PedPy's delta_frame for the flow


@dataclass(frozen=True, eq=False)
class Analysis:
    """PedPy's tables (pandas DataFrames) of one file; `line` or `area` parts None when not asked."""

    frame_rate: float
    n_t: object | None = None  # frame, cumulative_pedestrians, time
    flow: object | None = None  # flow (1/s), mean_speed (m/s), per window of FLOW_WINDOW
    density: object | None = None  # frame, density (1/m2), Voronoi
    speed: object | None = None  # frame, speed (m/s), Voronoi


def analyse(imported: Imported, line=None, area=None) -> Analysis:
    """The N-t curve and flow across `line` ((x1, y1, x2, y2)), and the Voronoi density and speed in
    `area` ((x0, y0, x1, y1), a rectangle), of `imported`'s people within their frames."""
    pp = pedpy()
    result = imported.result
    fps = 1.0 / float(result.times[1] - result.times[0])
    frame, person = np.nonzero(result.present())
    import pandas

    rows = pandas.DataFrame({"id": person + 1, "frame": frame, "x": result.positions[frame, person, 0], "y": -result.positions[frame, person, 2]})
    data = pp.TrajectoryData(data=rows, frame_rate=fps)
    speed = pp.compute_individual_speed(traj_data=data, frame_step=max(1, round(SPEED_FRAMES * fps)),
                                        speed_calculation=pp.SpeedCalculation.BORDER_SINGLE_SIDED)
    parts = {}
    if line is not None:
        x1, y1, x2, y2 = line
        n_t, crossing = pp.compute_n_t(traj_data=data, measurement_line=pp.MeasurementLine([(x1, y1), (x2, y2)]))
        parts |= {"n_t": n_t, "flow": pp.compute_flow(nt=n_t, crossing_frames=crossing, individual_speed=speed,
                                                       delta_frame=max(1, round(FLOW_WINDOW * fps)), frame_rate=fps)}
    if area is not None:
        x0, y0, x1, y1 = area
        measured = pp.MeasurementArea([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
        cells = pp.compute_individual_voronoi_polygons(traj_data=data, walkable_area=pp.WalkableArea(walkable_of(imported)))
        density, inside = pp.compute_voronoi_density(individual_voronoi_data=cells, measurement_area=measured)
        parts |= {"density": density, "speed": pp.compute_voronoi_speed(traj_data=data, individual_speed=speed,
                                                                         individual_voronoi_intersection=inside, measurement_area=measured)}
    return Analysis(fps, **parts)


def summary(analysis: Analysis) -> dict:
    """The report's numbers: people across the line, their first and last crossing, the mean flow;
    the mean density and speed in the area over the frames anyone is in it."""
    out = {}
    if analysis.n_t is not None:
        n_t, flow = analysis.n_t, analysis.flow
        crossed = n_t[n_t.cumulative_pedestrians.diff().fillna(n_t.cumulative_pedestrians) > 0]
        out |= {"crossed": int(n_t.cumulative_pedestrians.iloc[-1]), "first": float(crossed.time.iloc[0]) if len(crossed) else None,
                "last": float(crossed.time.iloc[-1]) if len(crossed) else None, "flow": float(flow.flow.mean()) if len(flow) else None}
    if analysis.density is not None:
        occupied = analysis.density[analysis.density.density > 0]
        speeds = analysis.speed[analysis.speed.frame.isin(occupied.frame)]
        out |= {"density": float(occupied.density.mean()) if len(occupied) else 0.0, "speed": float(speeds.speed.mean()) if len(speeds) else None,
                "peak_density": float(occupied.density.max()) if len(occupied) else 0.0}
    return out


def figures(analysis: Analysis, stem: str) -> dict[str, bytes]:
    """PNG figures drawn by PedPy's plotting (N-t curve, density, speed) and the fundamental
    diagram (Voronoi speed against density, a point a frame): `{file name: bytes}`."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pp = pedpy()
    made = {}

    def save(name, draw):
        figure, axes = plt.subplots(figsize=(6, 4), dpi=100)
        draw(axes)
        figure.tight_layout()
        buffer = io.BytesIO()
        figure.savefig(buffer, format="png", metadata={"Software": None})
        plt.close(figure)
        made[f"{stem}.{name}.png"] = buffer.getvalue()

    if analysis.n_t is not None:
        save("n-t", lambda axes: pp.plot_nt(nt=analysis.n_t, axes=axes))
    if analysis.density is not None:
        save("density", lambda axes: pp.plot_density(density=analysis.density, axes=axes))
        save("speed", lambda axes: pp.plot_speed(speed=analysis.speed, axes=axes))
        both = analysis.density.merge(analysis.speed, on="frame")
        both = both[both.density > 0]

        def diagram(axes):
            axes.scatter(both.density, both.speed, s=6)
            axes.set(xlabel="density / 1/m²", ylabel="speed / m/s", title="Fundamental diagram (Voronoi)")

        save("fundamental-diagram", diagram)
    return made
