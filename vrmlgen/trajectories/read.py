"""A trajectory file of any kind vrmlgen reads, picked by its content and ending."""

from __future__ import annotations

from pathlib import Path

from ..errors import ResultError
from . import DEFAULT_RADIUS
from .rows import Imported
TRAJECTORY_ENDINGS = {".sqlite": "jupedsim", ".db": "jupedsim", ".txt": "text", ".npz": "vrmlgen-npz", ".traj": "vadere",
                      ".pp": "viswalk", ".csv": None}  # a CSV: ours or Pathfinder's, by its header; a .json is a scenario unless named


def is_trajectory_file(path) -> bool:
    """Whether `path` names a trajectory file rather than a scenario (by ending, or SQLite content)."""
    from .jupedsim import is_sqlite

    path = Path(path)
    return path.suffix.lower() in TRAJECTORY_ENDINGS or (path.is_file() and is_sqlite(path))


def kind_of(path: Path) -> str:
    """The kind (of KINDS) of a trajectory file: SQLite by its content, a CSV by its header, the
    rest by their ending; ResultError for an ending vrmlgen does not know."""
    from .jupedsim import is_sqlite
    from .ours import CSV_HEADER

    if is_sqlite(path):
        return "jupedsim"
    ending = path.suffix.lower()
    if ending == ".csv":
        with open(path, encoding="utf-8", errors="replace") as file:
            return "vrmlgen-csv" if file.readline().strip() == ",".join(CSV_HEADER) else "pathfinder-csv"
    if ending not in TRAJECTORY_ENDINGS:
        raise ResultError(f"{path}: not a trajectory file vrmlgen knows by its ending ({', '.join(TRAJECTORY_ENDINGS)}); name its kind with --trajectory-format")
    return TRAJECTORY_ENDINGS[ending]


def read_trajectories(path, kind: str | None = None, fps: float | None = None, radius: float | None = None) -> Imported:
    """The people (and walkable area) of a trajectory file; `kind` one of KINDS (default: by its
    content and ending), `fps` for files without a frame rate, `radius` of the bodies drawn."""
    from . import jupedsim, ours, pedpy_formats, text

    path = Path(path)
    if not path.is_file():
        raise ResultError(f"{path}: no such trajectory file")
    kind = kind or kind_of(path)
    size = DEFAULT_RADIUS if radius is None else radius
    if kind == "jupedsim":
        return jupedsim.read_sqlite(path, size)
    if kind == "text":
        return text.read_text(path, fps, size)
    if kind == "vrmlgen-csv":
        return ours.read_csv(path, size)
    if kind == "vrmlgen-npz":
        return ours.read_npz(path, radius)
    return pedpy_formats.read_with_pedpy(path, kind, fps, size)
