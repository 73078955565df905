"""Trajectories in and out: other tools' trajectory files read into the model the worlds take (a
`SimResult` with each person's first and last frame), and a run written in their formats.

| module | one job |
| --- | --- |
| `rows.py` | rows of (frame, id, x, y) checked and made a SimResult; `Imported` |
| `jupedsim.py` | JuPedSim's SQLite file (schema versions 1, 2, 3): read, and written as version 2 |
| `text.py` | the PedPy / Jülich archive text file (`ID FR X Y Z`): read and written |
| `ours.py` | the CSV and NPZ of `vrmlgen simulate` read back |
| `pedpy_formats.py` | Vadere, Viswalk and Pathfinder files through PedPy's loaders |
| `geometry.py` | plan geometry: a walkable area to floor and walls, a scenario to its walkable area |
| `read.py` | a trajectory file of any of these kinds, by its content |
| `places.py` | where to measure: a line across every door and in front of every exit, each with its area |
| `analysis.py` | PedPy's analyses at those places: N-t, flow, Voronoi density and speed |
| `scene.py` | imported trajectories as the scenario (people, walls) and floor a world is built from |
| `write.py` | a run's trajectory files in the formats of `vrmlgen simulate --format` |
"""

KINDS = ("jupedsim", "text", "vrmlgen-csv", "vrmlgen-npz", "vadere", "viswalk", "pathfinder-csv", "pathfinder-json")
DEFAULT_RADIUS = 0.2  # m: the bodies drawn when a file gives none (JuPedSim's default agent radius)
DEFAULT_WALL_HEIGHT = 2.0  # m


def read_trajectories(path, kind: str | None = None, fps: float | None = None, radius: float | None = None):
    """The people (and walkable area) of a trajectory file as an `Imported` (see `read.py`)."""
    from .read import read_trajectories

    return read_trajectories(path, kind, fps, radius)


def is_trajectory_file(path) -> bool:
    """Whether `path` names a trajectory file rather than a scenario (by ending, or SQLite content)."""
    from .read import is_trajectory_file

    return is_trajectory_file(path)
