"""Vadere, Viswalk and Pathfinder trajectory files, read by PedPy's loaders (the `pedpy` extra)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ResultError
from . import DEFAULT_RADIUS
from .rows import Imported, from_rows

LOADERS = {"vadere": "load_trajectory_from_vadere", "viswalk": "load_trajectory_from_viswalk",
           "pathfinder-csv": "load_trajectory_from_pathfinder_csv", "pathfinder-json": "load_trajectory_from_pathfinder_json"}


def pedpy():
    """The pedpy module; ResultError naming the extra to install when it is missing."""
    try:
        import pedpy
    except ImportError:
        raise ResultError("this needs PedPy, which is not installed: pip install pedpy (or '.[pedpy]' in the source folder)") from None
    return pedpy


def read_with_pedpy(path, kind: str, fps: float | None = None, radius: float = DEFAULT_RADIUS) -> Imported:
    """A `kind` file (one of LOADERS) through PedPy; Vadere's event times are resampled at `fps`."""
    path = Path(path)
    loader = getattr(pedpy(), LOADERS[kind])
    if kind == "vadere" and fps is None:
        raise ResultError(f"{path}: a Vadere file is resampled at a frame rate: give it with --fps")
    try:
        data = loader(trajectory_file=path, **({"frame_rate": fps} if kind == "vadere" else {}))
    except Exception as error:  # PedPy's loaders raise their own kinds (and pandas' and ValueError) for unreadable files
        raise ResultError(f"{path}: not a readable {kind} file: {type(error).__name__}: {error}") from None
    frame = data.data
    result = from_rows(path.stem, float(data.frame_rate), frame["frame"].to_numpy(), frame["id"].to_numpy(), frame["x"].to_numpy(),
                       frame["y"].to_numpy(), lambda k: f"{path}" + ("" if k is None else f" (row {k + 1})"), radius=radius)
    return Imported(result, np.full(len(result.agent_names), float(radius)))
