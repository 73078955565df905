"""The files of `vrmlgen simulate` read back as trajectories: the NPZ (the whole result) and the
CSV (`t,name,x,y,z` rows, time-major, in the world's axes; an agent's rows only while it is in
the world)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..errors import ResultError
from ..sim.result import FORMULA_STARTS, SimResult
from . import DEFAULT_RADIUS
from .rows import Imported, from_rows

CSV_HEADER = ["t", "name", "x", "y", "z"]


def read_npz(path, radius: float | None = None) -> Imported:
    """A saved result; its agents drawn with their simulated radii, or `radius`."""
    result = SimResult.load_npz(path)
    radii = np.array([m.radius for m in result.metrics]) if result.metrics and radius is None else np.full(len(result.agent_names), radius or DEFAULT_RADIUS)
    return Imported(result, radii)


def read_csv(path, radius: float = DEFAULT_RADIUS) -> Imported:
    """The CSV of `vrmlgen simulate`; ResultError naming the line that is wrong."""
    path = Path(path)
    times, names, xyz = [], [], []
    try:
        with open(path, newline="", encoding="utf-8") as file:
            rows = csv.reader(file)
            if next(rows, None) != CSV_HEADER:
                raise ResultError(f"{path}: line 1: expected the header {','.join(CSV_HEADER)}")
            for line, row in enumerate(rows, start=2):
                try:
                    t, name, *point = row
                    times.append(float(t))
                    xyz.append([float(v) for v in point])
                except ValueError:
                    raise ResultError(f"{path}: line {line}: expected t,name,x,y,z with numbers, got {','.join(row)[:80]!r}") from None
                if len(point) != 3:
                    raise ResultError(f"{path}: line {line}: expected 5 cells, got {len(row)}")
                names.append(name[1:] if name[:1] == "'" and name[1:2] in FORMULA_STARTS else name)  # csv_cell's guard undone
    except (OSError, UnicodeDecodeError) as error:
        raise ResultError(f"{path}: cannot read: {getattr(error, 'strerror', None) or error}") from None
    return Imported(_result(path, np.array(times), names, np.array(xyz, float).reshape(-1, 3), radius), np.full(len(set(names)), float(radius)))


def _result(path: Path, times, names, xyz, radius) -> SimResult:
    """The rows made a SimResult: its frames are the times on the grid of the smallest step
    between them (a frame nobody is in has no rows)."""
    where = lambda k: f"{path}" + ("" if k is None else f": line {k + 2}")
    if len(times) and np.any(np.diff(times) < 0):
        k = int(np.flatnonzero(np.diff(times) < 0)[0]) + 1
        raise ResultError(f"{where(k)}: frames out of order: time {times[k]:g} after {times[k - 1]:g}")
    steps = np.diff(np.unique(times))
    step = float(steps.min()) if len(steps) else 1.0
    frame = np.rint((times - times[:1]) / step).astype(np.int64)
    off = np.flatnonzero(np.abs(frame * step - (times - times[:1])) > 1e-6 * max(1.0, step))
    if len(off):
        raise ResultError(f"{where(off[0])}: time {times[off[0]]:g} is off the grid of the smallest time step, {step:g} s")
    order = list(dict.fromkeys(names))
    index = {name: k for k, name in enumerate(order)}
    fps = 1.0 / step
    return from_rows(path.stem, fps, frame, [index[n] for n in names], xyz[:, 0], -xyz[:, 2], where, radius=radius,
                     agent_names=dict(enumerate(order)), height=xyz[:, 1])
