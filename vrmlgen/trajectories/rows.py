"""Rows of trajectory files, (frame, id, x, y) in the plan, checked and made the model the worlds
take: a SimResult whose agents `P<id>` are in the world from their first frame to their last.

The plan's (x, y) is the world's (x, height, -y), so a view from above shows the plan as drawn;
the height is the body's radius (its centre, standing on the floor at 0). A frame missing between
a person's first and last is interpolated linearly; outside them the position holds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ResultError
from ..sim.result import SimResult
from . import DEFAULT_RADIUS

STILL = 1e-6  # m: a step shorter than this leaves the heading as it was


@dataclass(frozen=True, eq=False)
class Imported:
    """A trajectory file read: the people as a SimResult (with `frames`), their radii (N,) and the
    walkable area of the plan (a shapely geometry) if the file has one."""

    result: SimResult
    radius: np.ndarray
    geometry: object | None = None


def from_rows(name: str, fps: float, frame, ids, x, y, where, *, radius=DEFAULT_RADIUS, agent_names=None, height=None,
              ordered: bool = True) -> SimResult:
    """The SimResult of rows (frame, id, x, y) in the plan, each row `where(k)` for a message (the
    file and its line or table); ResultError naming the first bad row: a NaN position, an id twice
    in a frame, and in a file whose rows have an order (`ordered`, not a database table) a frame
    before one of the same person's earlier rows (out of order). Headings are the direction of
    motion. `agent_names`: {id: name}, default `P<id>`. `height`: each row's height of the centre
    (the world's y), default the radius."""
    frame, ids = np.asarray(frame, np.int64), np.asarray(ids, np.int64)
    who = (lambda i: repr(agent_names[i])) if agent_names else (lambda i: f"person {i}")
    xy = np.column_stack([np.asarray(x, float), np.asarray(y, float)])
    if not len(frame):
        raise ResultError(f"{where(None)}: no trajectory rows")
    if not (np.isfinite(fps) and fps > 0):
        raise ResultError(f"{where(None)}: the frame rate must be a positive number, got {fps!r}")
    bad = np.flatnonzero(~np.isfinite(xy).all(axis=1))
    if len(bad):
        raise ResultError(f"{where(bad[0])}: the position of {who(ids[bad[0]])} in frame {frame[bad[0]]} is not a finite number ({xy[bad[0], 0]}, {xy[bad[0], 1]})")
    first_frame = int(frame.min())
    count = int(frame.max()) - first_frame + 1
    people, column = _people(ids)
    row = frame - first_frame
    if ordered:
        _check_order(frame, ids, column, where, who)
    cell = column * count + row
    seen = np.bincount(cell, minlength=len(people) * count)
    if seen.max() > 1:
        again = cell == cell[np.flatnonzero(seen[cell] > 1)[0]]
        k = int(np.flatnonzero(again)[1])  # the second row of the first (person, frame) that repeats
        raise ResultError(f"{where(k)}: {who(ids[k])} appears twice in frame {frame[k]}")
    if count < 2:
        raise ResultError(f"{where(None)}: the trajectories span one frame; a world needs at least two")
    present = seen.reshape(len(people), count).T > 0
    frames = np.column_stack([present.argmax(axis=0), count - 1 - present[::-1].argmax(axis=0)])
    plan = _dense(row, column, xy, present)
    radius = np.broadcast_to(np.asarray(radius, float), (len(people),))
    up = np.broadcast_to(radius, plan.shape[:2]) if height is None else _dense(row, column, np.asarray(height, float)[:, None], present)[..., 0]
    positions = np.stack([plan[..., 0], up, -plan[..., 1]], axis=-1)  # the plan's y is the world's -z
    names = tuple(agent_names[p] if agent_names else f"P{p}" for p in people.tolist())
    flags = np.zeros((count, len(people)), bool)
    return SimResult(name=name, times=np.arange(count) / fps, positions=positions, headings=_motion_headings(plan), agent_names=names,
                     obstacle_names=(), dynamic_names=(), obstacle_positions=np.zeros((count, 0, 3)), spd_detect=flags, ssd_detect=flags.copy(),
                     frames=frames)


def _people(ids) -> tuple[np.ndarray, np.ndarray]:
    """The distinct ids, ascending, and each row's index among them (by a table of ids when they are
    small whole numbers, as files number people, else by sorting)."""
    low, high = int(ids.min()), int(ids.max())
    if high - low > 4 * len(ids) + 1024:
        return np.unique(ids, return_inverse=True)
    used = np.bincount(ids - low) > 0
    return np.flatnonzero(used) + low, (np.cumsum(used) - 1)[ids - low]


def _check_order(frame, ids, column, where, who) -> None:
    """ResultError at the first row whose frame is not after its person's previous row's."""
    by_person = np.argsort(column, kind="stable")  # each person's rows in file order
    same = column[by_person][1:] == column[by_person][:-1]
    step = np.diff(frame[by_person])
    wrong = np.flatnonzero(same & (step < 0))
    if len(wrong):
        k = by_person[wrong[0] + 1]
        raise ResultError(f"{where(k)}: frames out of order: {who(ids[k])}'s frame {frame[k]} comes after its frame {frame[by_person[wrong[0]]]}")


def _dense(row, column, values, present) -> np.ndarray:
    """(T, N, D) of `values` at (row, column); each person's missing frames (`present` (T, N) False)
    interpolated linearly between its rows and held before its first and after its last."""
    count, people = present.shape
    dense = np.zeros((count, people, values.shape[1]))
    dense[row, column] = values
    frames = np.arange(count)
    for p in np.flatnonzero(~present.all(axis=0)):
        known = np.flatnonzero(present[:, p])
        for d in range(values.shape[1]):
            dense[:, p, d] = np.interp(frames, known, dense[known, p, d])
    return dense


def _motion_headings(plan) -> np.ndarray:
    """(T, N) the plan direction of each person's next step (its last frame: its last step's); held
    through standstills, and the first direction it moves in before it first moves."""
    step = np.diff(plan, axis=0, append=plan[-1:])
    step[-1] = step[-2]
    moving = np.hypot(step[..., 0], step[..., 1]) > STILL
    angles = np.arctan2(step[..., 1], step[..., 0])
    frames = np.arange(len(plan))
    headings = np.zeros(angles.shape)
    for p in range(plan.shape[1]):
        index = np.flatnonzero(moving[:, p])
        if len(index):
            headings[:, p] = angles[index[np.clip(np.searchsorted(index, frames, side="right") - 1, 0, None)], p]
    return headings
