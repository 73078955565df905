"""Plots of simulation results with matplotlib (`pip install matplotlib`, or the `plot` extra): paths on the ground
plane with the obstacles to scale, coordinates and obstacle distances against time, and overlays of
several runs of one scene (a sweep, with and without the field), and people out against time when they leave by exits."""

from .figures import clearance_figure, coordinates_figure, evacuation_figure, figures, overlay_clearance_figure, overlay_figure, paths_figure, to_files
from .runs import Run, load_runs, obstacle_distances, without_field_run

__all__ = ["Run", "load_runs", "without_field_run", "obstacle_distances", "figures", "to_files", "paths_figure",
           "coordinates_figure", "clearance_figure", "evacuation_figure", "overlay_figure", "overlay_clearance_figure"]
