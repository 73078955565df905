"""The compiled loop (numba, cached on first use) of the analysis: how agent pairs' detection and
contact states change over a run of frames."""

from __future__ import annotations

import numpy as np

from ..compiled import njit


@njit(cache=True)
def pair_changes(frames, first, i, j, radius, sensor, tol, reach, present, states, ssd, agent_gap):
    """The changes of candidate pairs (i[c], j[c]) over `frames` (F, N, 3), the frames `first` to
    `first + F - 1`, as rows (frame, c, state, on): state 0 i detects j, 1 j detects i, 2 they touch.

    A pair within `reach` (|p_j - p_i|² <= reach², as the neighbour search tests it) whose agents
    are both `present` (T, N) (an empty array: always) detects when `|p_j - p_i| - r_j <= s_i`
    (and the other way round) and touches when its gap `|p_j - p_i| - r_i - r_j <= tol`.
    `states` (3, C) holds the states of the frame before and is left with the last frame's; `ssd`
    (T, N) is set where an agent detects another, `agent_gap` (N,) lowered to each agent's
    smallest gap to a pair within reach."""
    changes = np.empty((max(16, 2 * len(i)), 4), np.int64)
    count = 0
    reach2 = reach * reach
    always = present.shape[0] == 0
    for f in range(frames.shape[0]):
        t = first + f
        for c in range(len(i)):
            a, b = i[c], j[c]
            dx = frames[f, b, 0] - frames[f, a, 0]
            dy = frames[f, b, 1] - frames[f, a, 1]
            dz = frames[f, b, 2] - frames[f, a, 2]
            dist2 = dx * dx + dy * dy + dz * dz
            now0 = now1 = now2 = False
            if not (dist2 <= reach2 and (always or (present[t, a] and present[t, b]))):
                if not (states[0, c] or states[1, c] or states[2, c]):
                    continue  # out of reach as in the frame before: nothing changes
            else:
                dist = np.sqrt(dist2)
                gap = dist - radius[a] - radius[b]
                now0 = dist - radius[b] <= sensor[a]
                now1 = dist - radius[a] <= sensor[b]
                now2 = gap <= tol
                agent_gap[a] = min(agent_gap[a], gap)
                agent_gap[b] = min(agent_gap[b], gap)
                if now0:
                    ssd[t, a] = True
                if now1:
                    ssd[t, b] = True
            for state, now in ((0, now0), (1, now1), (2, now2)):
                if now != states[state, c]:
                    if count == len(changes):
                        changes = np.concatenate((changes, np.empty_like(changes)))
                    changes[count, 0], changes[count, 1], changes[count, 2], changes[count, 3] = t, c, state, now
                    count += 1
                    states[state, c] = now
    return changes[:count]
