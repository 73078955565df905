"""The compiled loop (numba, cached on first use) of the keyframe reduction: Ramer-Douglas-Peucker in time."""

from __future__ import annotations

import numpy as np

from ..compiled import njit


@njit(cache=True)
def ramer_douglas_peucker(times, values, tolerance, spans, keep):
    """Marks in `keep` (N, T) the frames each series of `values` (N, T, D) keeps: its span's ends
    (`spans` (N, 2)), then, segment by segment, the first frame whose distance from the linear
    interpolation of the segment's ends at its time is largest, while that exceeds `tolerance`."""
    segments = np.empty((len(times), 2), np.int64)  # a stack of the segments still to look at
    for s in range(values.shape[0]):
        first, last = spans[s, 0], spans[s, 1]
        keep[s, first] = keep[s, last] = True
        top = 0
        segments[0, 0], segments[0, 1] = first, last
        while top >= 0:
            a, b = segments[top, 0], segments[top, 1]
            top -= 1
            worst, at = -1.0, -1
            for k in range(a + 1, b):
                w = (times[k] - times[a]) / (times[b] - times[a])
                squares = 0.0
                for d in range(values.shape[2]):
                    off = (1 - w) * values[s, a, d] + w * values[s, b, d] - values[s, k, d]
                    squares += off * off
                error = np.sqrt(squares)
                if error > worst:
                    worst, at = error, k
            if worst > tolerance:
                keep[s, at] = True
                segments[top + 1, 0], segments[top + 1, 1] = at, b
                segments[top + 2, 0], segments[top + 2, 1] = a, at
                top += 2
