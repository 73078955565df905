"""The analyses crowd engineers ask for, computed by PedPy (the `pedpy` extra) on any trajectories
vrmlgen reads or writes, at each place measured (`places.py`): the N-t curve and flow across its
line (an exit, a door), and the Voronoi density and speed in its area, hence the fundamental
diagram.

Everything is in the plan's coordinates (x, y), as the trajectory files have them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .pedpy_formats import pedpy
from .places import Place

SPEED_FRAMES = 0.5  # s: individual speeds over this window (PedPy's frame_step), one-sided at a trajectory's ends
FLOW_WINDOW = 1.0  # s: PedPy's delta_frame for the flow


@dataclass(frozen=True, eq=False)
class Measured:
    """PedPy's tables (pandas DataFrames) at one place; the line's or the area's None without one."""

    place: Place
    n_t: object | None = None  # frame, cumulative_pedestrians, time
    flow: object | None = None  # flow (1/s), mean_speed (m/s), time (s: each window's end), per window of FLOW_WINDOW
    density: object | None = None  # frame, density (1/m2), Voronoi
    speed: object | None = None  # frame, speed (m/s), Voronoi


@dataclass(frozen=True, eq=False)
class Analysis:
    """The trajectories as PedPy's TrajectoryData, their walkable area and what was measured where."""

    frame_rate: float
    data: object
    walkable: object
    measured: tuple[Measured, ...]


def analyse(result, walkable, places) -> Analysis:
    """PedPy's N-t curve and flow across each place's line, and its Voronoi density and speed in
    each place's area, of `result`'s people within their frames, in `walkable` (a shapely Polygon)."""
    pp = pedpy()
    import pandas

    fps = 1.0 / float(result.times[1] - result.times[0])
    frame, person = np.nonzero(result.present())
    rows = pandas.DataFrame({"id": person + 1, "frame": frame, "x": result.positions[frame, person, 0], "y": -result.positions[frame, person, 2]})
    data = pp.TrajectoryData(data=rows, frame_rate=fps)
    speed = pp.compute_individual_speed(traj_data=data, frame_step=max(1, round(SPEED_FRAMES * fps)),
                                        speed_calculation=pp.SpeedCalculation.BORDER_SINGLE_SIDED)
    window = max(1, round(FLOW_WINDOW * fps))
    cells = None
    measured = []
    for place in places:
        parts = {}
        if place.line is not None:
            x1, y1, x2, y2 = place.line
            n_t, crossing = pp.compute_n_t(traj_data=data, measurement_line=pp.MeasurementLine([(x1, y1), (x2, y2)]))
            flow = pandas.DataFrame({"flow": [], "mean_speed": []})  # PedPy's, when anyone crosses
            if len(crossing):
                flow = pp.compute_flow(nt=n_t, crossing_frames=crossing, individual_speed=speed, delta_frame=window, frame_rate=fps)
            flow["time"] = (int(crossing.frame.min()) + window * np.arange(1, len(flow) + 1)) / fps if len(flow) else []  # the windows follow the first crossing
            parts |= {"n_t": n_t, "flow": flow}
        if place.area is not None:
            if cells is None:
                cells = pp.compute_individual_voronoi_polygons(traj_data=data, walkable_area=pp.WalkableArea(walkable))
            area = pp.MeasurementArea(place.area)
            density, inside = pp.compute_voronoi_density(individual_voronoi_data=cells, measurement_area=area)
            parts |= {"density": density, "speed": pp.compute_voronoi_speed(traj_data=data, individual_speed=speed,
                                                                             individual_voronoi_intersection=inside, measurement_area=area)}
        measured.append(Measured(place, **parts))
    return Analysis(fps, data, walkable, tuple(measured))


def summary(measured: Measured) -> dict:
    """The report's numbers of one place: people across its line, their first and last crossing,
    the mean flow; the mean and peak density and mean speed in its area over the frames anyone
    is in it."""
    out = {}
    if measured.n_t is not None:
        n_t, flow = measured.n_t, measured.flow
        crossed = n_t[n_t.cumulative_pedestrians.diff().fillna(n_t.cumulative_pedestrians) > 0]
        out |= {"crossed": int(n_t.cumulative_pedestrians.iloc[-1]), "first": float(crossed.time.iloc[0]) if len(crossed) else None,
                "last": float(crossed.time.iloc[-1]) if len(crossed) else None, "flow": float(flow.flow.mean()) if len(flow) else None}
    if measured.density is not None:
        occupied = measured.density[measured.density.density > 0]
        speeds = measured.speed[measured.speed.frame.isin(occupied.frame)]
        out |= {"density": float(occupied.density.mean()) if len(occupied) else 0.0, "speed": float(speeds.speed.mean()) if len(speeds) else None,
                "peak_density": float(occupied.density.max()) if len(occupied) else 0.0}
    return out
