"""A run's trajectory files in the formats `vrmlgen simulate --format` names."""

from __future__ import annotations

import io
from functools import partial
from pathlib import Path

from ..errors import ExportError

ENDINGS = {"csv": ".csv", "npz": ".npz", "sqlite": ".sqlite", "pedpy-txt": ".txt"}
DEFAULT_FORMATS = ("csv", "npz")


def formats_of(text: str, flag: str = "--format", known=tuple(ENDINGS)) -> tuple[str, ...]:
    """The formats (of `known`) a comma-separated `flag` names; ExportError for another."""
    formats = tuple(dict.fromkeys(f.strip() for f in text.split(",") if f.strip()))
    if not formats or any(f not in known for f in formats):
        raise ExportError(f"{flag}: expected some of {', '.join(known)}, got {text!r}")
    return formats


def files(result, scenario, folder, stem: str, formats=DEFAULT_FORMATS) -> dict:
    """`{path: writer}` for `atomic.write_files`: the trajectories in `formats` and the metrics
    (`<stem>.metrics.json`, always). The SQLite file's walkable area is the scenario's."""
    folder = Path(folder)
    made = {folder / f"{stem}{ENDINGS[f]}": _writer(f, result, scenario) for f in formats}
    return made | {folder / f"{stem}.metrics.json": result.write_metrics}


def in_memory(result, scenario, stem: str, formats, walkable=None) -> dict[str, bytes]:
    """`{file name: bytes}` of the trajectories in `formats` (a batch worker's files); `walkable`:
    the SQLite file's walkable area, default the scenario's."""
    made = {}
    for fmt in formats:
        buffer = io.BytesIO()
        _writer(fmt, result, scenario, walkable)(buffer)
        made[f"{stem}{ENDINGS[fmt]}"] = buffer.getvalue()
    return made


def _writer(fmt: str, result, scenario, walkable=None):
    """The function that writes `result` in `fmt` into a binary file."""
    from . import jupedsim, text
    from .geometry import walkable_area

    if fmt == "sqlite":
        return partial(jupedsim.write_sqlite, result, walkable_area(scenario) if walkable is None else walkable)
    if fmt == "pedpy-txt":
        return partial(text.write_text, result)
    return {"csv": result.write_csv, "npz": result.write_npz}[fmt]
