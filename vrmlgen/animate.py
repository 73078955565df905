"""Keyframes from a simulation: trajectories reduced within a tolerance, colours as step keys.

Positions and headings are reduced with a time-aware Ramer-Douglas-Peucker: a frame is dropped
when the linear interpolation of the kept keys stays within the tolerance of it at its own time,
which is exactly what a Position/OrientationInterpolator plays back.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Keys:
    """Interpolator keys in [0, 1] and their values (K, ...)."""

    key: np.ndarray
    value: np.ndarray


def reduce(times, values, tolerance: float) -> np.ndarray:
    """Indices of the frames to keep so that linear interpolation stays within `tolerance`.

    `values` is (T,) or (T, D); the error at a dropped frame is the Euclidean distance between its
    value and the interpolation of the kept neighbours at its time. Tolerance 0 keeps every frame.
    """
    values = np.asarray(values, float).reshape(len(times), -1)
    if tolerance <= 0 or len(times) <= 2:
        return np.arange(len(times))
    keep = np.zeros(len(times), bool)
    keep[[0, -1]] = True
    stack = [(0, len(times) - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        w = ((times[a + 1 : b] - times[a]) / (times[b] - times[a]))[:, None]
        error = np.sqrt((((1 - w) * values[a] + w * values[b] - values[a + 1 : b]) ** 2).sum(axis=1))
        worst = int(np.argmax(error))
        if error[worst] > tolerance:
            mid = a + 1 + worst
            keep[mid] = True
            stack += [(a, mid), (mid, b)]
    return np.flatnonzero(keep)


def position_keys(times, positions, tolerance: float) -> Keys:
    """Keys for a PositionInterpolator: (T, 3) positions reduced within `tolerance` metres."""
    index = reduce(times, positions, tolerance)
    return Keys(times[index] / times[-1], positions[index])


def heading_keys(times, headings, tolerance: float) -> Keys:
    """Keys for an OrientationInterpolator about +Y: headings reduced within `tolerance` radians.

    Angles are unwrapped before reduction and no two kept keys are more than a quarter turn apart,
    so the interpolator's shortest-arc blend turns the way the agent turned."""
    unwrapped = np.unwrap(headings)
    index = reduce(times, unwrapped, tolerance)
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
