"""Keyframes from a simulation: trajectories reduced within a tolerance, colours as step keys.

Positions and headings are reduced with a time-aware Ramer-Douglas-Peucker: a frame is dropped
when the linear interpolation of the kept keys stays within the tolerance of it at its own time,
which is exactly what a Position/OrientationInterpolator plays back.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


HIDDEN_SCALE = 1e-4  # an agent outside its frames: a 0.2 m body drawn 20 um, below a pixel; not 0, which X3DOM cannot invert (it warns every frame)
SERIES_AT_ONCE = 64  # series reduced per call of the compiled loop (their frames copied to be contiguous)


@dataclass(frozen=True, eq=False)
class Keys:
    """Interpolator keys in [0, 1] and their values (K, ...)."""

    key: np.ndarray
    value: np.ndarray


def reduce(times, values, tolerance: float, spans=None) -> list[np.ndarray]:
    """For each of N series, the indices of the frames to keep so that linear interpolation stays
    within `tolerance` of every frame.

    `values` is (T, N, D): N series of D-dimensional values over `times` (T,). The error at a dropped
    frame is the Euclidean distance between its value and the interpolation of the kept neighbours
    at its time; tolerance 0 keeps every frame. This is Ramer-Douglas-Peucker: a segment whose worst
    frame (the first of equal ones) is off by more than the tolerance is split there, compiled
    (numba, cached), in time T log T per series. `spans` (N, 2): each series' first and last
    frame, outside which it is not reduced nor kept (default: every frame).
    """
    times = np.asarray(times, float)
    t_count, n = len(times), values.shape[1]
    spans = np.tile([0, t_count - 1], (n, 1)) if spans is None else np.asarray(spans, np.int64)
    if tolerance <= 0 or t_count <= 2 or n == 0:
        return [np.arange(a, b + 1) for a, b in spans]
    from .rdp import ramer_douglas_peucker

    keep = np.zeros((n, t_count), bool)
    for start in range(0, n, SERIES_AT_ONCE):  # each series contiguous (N, T, D), a block at a time
        block = slice(start, start + SERIES_AT_ONCE)
        ramer_douglas_peucker(times, np.ascontiguousarray(np.asarray(values[:, block], float).transpose(1, 0, 2)), float(tolerance),
                              spans[block], keep[block])
    return [np.flatnonzero(row) for row in keep]


def position_keys(times, positions, tolerance: float, spans=None) -> list[Keys]:
    """Keys for PositionInterpolators: (T, N, 3) positions, each series reduced within `tolerance`
    metres, within its span (an interpolator holds its first and last key beyond them)."""
    return [Keys(times[index] / times[-1], positions[index, k]) for k, index in enumerate(reduce(times, positions, tolerance, spans))]


def heading_keys(times, headings, tolerance: float, spans=None) -> list[Keys]:
    """Keys for OrientationInterpolators about +Y: (T, N) headings reduced within `tolerance` radians
    (within each series' span, as `position_keys`).

    Angles are unwrapped before reduction and a turn of more than a quarter between two kept keys
    gets keys in between, so that none is half a turn or more and the interpolator's shortest-arc
    blend turns the way the agent turned."""
    unwrapped = np.unwrap(headings, axis=0)
    return [_quarter_turns(times, headings[:, k], unwrapped[:, k], index)
            for k, index in enumerate(reduce(times, unwrapped[:, :, None], tolerance, spans))]


def _quarter_turns(times, headings, unwrapped, index) -> Keys:
    steps = np.maximum(np.ceil(np.abs(np.diff(unwrapped[index])) / (np.pi / 2)).astype(int), 1)
    if steps.max(initial=1) > 1:  # split long turns at evenly spread frames in between
        extra = [np.linspace(a, b, s + 1).round().astype(int)[1:-1] for a, b, s in zip(index[:-1], index[1:], steps) if s > 1]
        index = np.unique(np.concatenate([index, *extra]))
    return Keys(times[index] / times[-1], np.mod(headings[index] + np.pi, 2 * np.pi) - np.pi)


def step_keys(times, states, palette) -> Keys:
    """Keys for a ColorInterpolator that switches (never fades) between `palette[state]` colours.

    Each change of state gets two keys at the same time, old colour then new; a constant run
    collapses to its two ends. ColorInterpolator blends in HSV, so only duplicated keys switch."""
    states = np.asarray(states)
    change = np.flatnonzero(states[1:] != states[:-1]) + 1
    key = np.concatenate([[0.0], np.repeat(times[change] / times[-1], 2), [1.0]])
    index = np.concatenate([[0], np.column_stack([change - 1, change]).ravel(), [len(states) - 1]])
    return Keys(key, np.asarray(palette, float)[states[index]])


def visibility_keys(times, first: int, last: int) -> Keys:
    """Keys for a PositionInterpolator of a Transform's scale: 1 1 1 while an agent is in the world
    (frames `first` to `last`), HIDDEN_SCALE before and after. Each switch is a pair of keys at the
    same time, halfway between the frames either side, so that every frame's own time shows it
    unambiguously (at a pair's exact time, players may take either value)."""
    times = np.asarray(times, float)
    key, value = [0.0], [1.0 if first == 0 else HIDDEN_SCALE]
    if first > 0:
        key += [(times[first - 1] + times[first]) / 2] * 2
        value += [HIDDEN_SCALE, 1.0]
    if last < len(times) - 1:
        key += [(times[last] + times[last + 1]) / 2] * 2
        value += [1.0, HIDDEN_SCALE]
    key.append(float(times[-1]))
    value.append(1.0 if last == len(times) - 1 else HIDDEN_SCALE)
    return Keys(np.array(key) / times[-1], np.repeat(np.array(value)[:, None], 3, axis=1))
