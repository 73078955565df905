"""Keyframe reduction against a plain recursive Ramer-Douglas-Peucker, and the step colour keys."""

import numpy as np

from vrmlgen.world import animate


def recursive_rdp(times, values, tolerance):
    """The textbook recursion, time-aware: the reference the vectorised version must equal."""
    keep = {0, len(times) - 1}

    def split(a, b):
        if b - a < 2:
            return
        w = ((times[a + 1 : b] - times[a]) / (times[b] - times[a]))[:, None]
        error = np.linalg.norm((1 - w) * values[a] + w * values[b] - values[a + 1 : b], axis=1)
        worst = int(np.argmax(error))
        if error[worst] > tolerance:
            keep.add(a + 1 + worst)
            split(a, a + 1 + worst)
            split(a + 1 + worst, b)

    split(0, len(times) - 1)
    return np.array(sorted(keep))


def test_reduce_equals_recursive_rdp_and_keeps_the_tolerance():
    rng = np.random.default_rng(7)
    times = np.arange(301) * 0.1
    series = [np.cumsum(rng.normal(0, 0.05, (301, 3)), axis=0), np.sin(times)[:, None] * [1, 0, 2] + times[:, None],
              np.zeros((301, 3)), np.round(np.cumsum(rng.normal(0, 0.01, (301, 3)), axis=0), 2)]
    reduced = animate.reduce(times, np.stack(series, axis=1), 1e-3)
    for values, kept in zip(series, reduced):
        assert np.array_equal(kept, recursive_rdp(times, values, 1e-3))
        played = np.column_stack([np.interp(times, times[kept], values[kept, k]) for k in range(3)])
        assert np.linalg.norm(played - values, axis=1).max() <= 1e-3
    assert len(reduced[2]) == 2  # standing still: two keys


def test_heading_keys_never_span_half_a_turn():
    times = np.linspace(0, 10, 101)
    spin = np.mod(times * 2.0 + np.pi, 2 * np.pi) - np.pi  # turning steadily, wrapping at ±pi
    (keys,) = animate.heading_keys(times, spin[:, None], np.radians(0.5))
    assert (np.abs(np.diff(np.unwrap(keys.value))) < np.pi * 0.6).all()  # the short way round is the agent's way
    assert len(keys.key) < 40


def test_step_keys_switch_without_fading():
    times = np.arange(6.0)
    keys = animate.step_keys(times, np.array([0, 0, 1, 1, 0, 0]), [[0, 0, 1], [1, 1, 0]])
    assert keys.key.tolist() == [0, 0.4, 0.4, 0.8, 0.8, 1]
    assert keys.value.tolist() == [[0, 0, 1], [0, 0, 1], [1, 1, 0], [1, 1, 0], [0, 0, 1], [0, 0, 1]]


def test_reduce_keeps_keys_only_within_each_series_span():
    times = np.arange(11) * 0.5
    values = np.zeros((11, 2, 3))
    values[:, 0, 0] = np.abs(np.arange(11) - 5.0)  # a V: three keys over the whole run
    values[:, 1, 0] = np.where(np.arange(11) <= 7, np.arange(11), 7.0)  # moves until frame 7, then holds
    whole, spanned = animate.reduce(times, values, 1e-3), animate.reduce(times, values, 1e-3, spans=np.array([[2, 9], [3, 6]]))
    assert [k.tolist() for k in whole] == [[0, 5, 10], [0, 7, 10]]
    assert [k.tolist() for k in spanned] == [[2, 5, 9], [3, 6]]
