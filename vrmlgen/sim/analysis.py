"""Detection states, events and metrics from recorded trajectories (reusing `detect`)."""

from __future__ import annotations

import numpy as np

from . import neighbors
from .result import AgentMetrics, Event


REDUCE_EVERY = 64  # frames of pair gaps gathered before they are reduced to the smallest per pair


class Detections:
    """One pass over the recorded frames: each agent's sensor states (SPD-like and SSD-like objects),
    every start and end of a detection or contact, and the smallest gaps, from the pairs within
    reach only (obstacles through `NearObstacles`, agents through the neighbour search): memory
    grows with frames x agents and the events, never with the number of obstacles. An agent outside
    its frames (`present`, (T, N) bool; None: always present) detects and touches nothing, and
    nothing detects it."""

    def __init__(self, times, positions, track, obstacles, radius, sensor, tol, agent_names, present=None):
        """`track (T, M_dynamic, 3)`: the moving obstacles' centres in each frame."""
        t_count, n = positions.shape[:2]
        self.spd = np.zeros((t_count, n), bool)
        self.ssd = np.zeros((t_count, n), bool)
        self.events: list[Event] = []
        self.agent_gap = np.full(n, np.inf)
        spd = np.array([method == "SPD" for method in obstacles.methods], bool)
        m_count = len(obstacles)
        near = neighbors.NearObstacles(obstacles, np.maximum(sensor, radius + tol)) if m_count else None
        pairs = agent_pairs(positions, radius, sensor, tol, present)
        centers = obstacles.start.copy()
        seen, gaps = [], []  # (agent, obstacle) keys and gaps, reduced every REDUCE_EVERY frames
        agents_before = obstacles_before = (np.empty(0, np.int64),) * 2  # the last frame's detect and contact keys
        for f, (detect_keys, contact_keys, (i, j, gap)) in enumerate(pairs):
            self.ssd[f, detect_keys // n] = True
            np.minimum.at(self.agent_gap, i, gap)
            np.minimum.at(self.agent_gap, j, gap)
            agents_before = self._changes(times[f], (detect_keys, contact_keys), agents_before, agent_names, agent_names, None)
            if near is None:
                continue
            centers[obstacles.dynamic] = track[f]
            a, m, d, _ = near.pairs(positions[f], centers)
            if present is not None:
                here = np.flatnonzero(present[f, a])
                a, m, d = a[here], m[here], d[here]
            keys = a.astype(np.int64) * m_count + m
            sensed = d <= sensor[a]
            self.spd[f, a[sensed & spd[m]]] = True
            self.ssd[f, a[sensed & ~spd[m]]] = True
            obstacles_before = self._changes(times[f], (keys[sensed], keys[d <= radius[a] + tol]), obstacles_before,
                                             agent_names, obstacles.names, obstacles.methods)
            seen.append(keys), gaps.append(d - radius[a])
            if len(seen) >= REDUCE_EVERY:
                keys, smallest = _smallest(seen, gaps)
                seen, gaps = [keys], [smallest]
        keys, smallest = _smallest(seen, gaps) if seen else (np.empty(0, np.int64), np.empty(0))
        self.obstacle_gaps = [dict() for _ in range(n)]  # per agent: {obstacle: smallest gap}
        for key, gap in zip(keys.tolist(), smallest.tolist()):
            self.obstacle_gaps[key // m_count][key % m_count] = gap
        alone = [a for a in range(n) if not self.obstacle_gaps[a]]
        if m_count and alone:
            for a, m, gap in zip(alone, *nearest_obstacle(obstacles, positions[:, alone], track, radius[alone])):
                self.obstacle_gaps[a][m] = gap

    def _changes(self, time, now, before, agent_names, other_names, methods):
        """The events of the keyed (`a·count + other`) detect and contact sets `now` against the last
        frame's (`before`); `now`, for the next frame."""
        count = len(other_names)
        for state, keys_now, keys_before in zip(("detect", "contact"), now, before):
            for suffix, keys in (("start", np.setdiff1d(keys_now, keys_before, True)), ("end", np.setdiff1d(keys_before, keys_now, True))):
                self.events += [Event(float(time), agent_names[k // count], other_names[k % count], f"{state}_{suffix}",
                                      "SSD" if methods is None else methods[k % count]) for k in keys.tolist()]
        return now


def _smallest(keys, gaps):
    """The distinct keys of the lists `keys` and the smallest of their `gaps`."""
    keys, gaps = np.concatenate(keys), np.concatenate(gaps)
    order = np.lexsort((gaps, keys))
    keys, gaps = keys[order], gaps[order]
    first = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]]) if len(keys) else np.empty(0, int)
    return keys[first], gaps[first]


def nearest_obstacle(obstacles, positions, track, radius):
    """For each agent of `positions (T, K, 3)`: the obstacle that came nearest over the run and the
    smallest gap to it (moving obstacles where they were; static ones found with a doubling reach)."""
    t_count, k = positions.shape[:2]
    best, which = np.full(k, np.inf), np.full(k, -1)
    for column, m in enumerate(np.flatnonzero(obstacles.dynamic)):
        shifted = positions - (track[:, column] - obstacles.start[m])[:, None, :]
        d = obstacles.surface_of(m, shifted.reshape(-1, 3)).reshape(t_count, k).min(axis=0)
        closer = d < best
        best[closer], which[closer] = d[closer], m
    static = ~obstacles.dynamic
    if static.any():
        owner = np.tile(np.arange(k), t_count)
        missing, reach = np.ones(k, bool), 1.0
        while missing.any():
            rows = np.flatnonzero(missing[owner])
            found, m, d, _ = obstacles.within(positions.reshape(-1, 3)[rows], obstacles.start, reach, static)
            for agent, obstacle, gap in zip(owner[rows][found].tolist(), m.tolist(), d.tolist()):
                if gap < best[agent]:
                    best[agent], which[agent] = gap, obstacle
                missing[agent] = False
            reach *= 2
    return which.tolist(), (best - radius).tolist()


def agent_pairs(positions, radius, sensor, tol, present=None):
    """Per frame, the directed pairs (a, b) where a's sensor detects b, and where the bodies touch.

    Yields `(detect_keys, contact_keys, gaps)` with keys `a·N + b` and the surface gaps of the
    pairs examined; up to `neighbors.ALL_PAIRS_LIMIT` agents every pair is examined, beyond that the
    pairs within the largest sensor reach; only pairs of agents both `present` (T, N) in the frame."""
    n = positions.shape[1]
    search = neighbors.for_size(n)
    radius_query = np.inf if n <= neighbors.ALL_PAIRS_LIMIT else float(sensor.max() + radius.max())
    for f, frame in enumerate(positions):
        i, j, _, dist2 = search.pairs(frame, radius_query)
        if present is not None:
            here = np.flatnonzero(present[f, i] & present[f, j])
            i, j, dist2 = i[here], j[here], dist2[here]
        dist = np.sqrt(dist2)
        gap = dist - radius[i] - radius[j]
        seen_by_i, seen_by_j = dist - radius[j] <= sensor[i], dist - radius[i] <= sensor[j]
        detect = np.concatenate([i[seen_by_i] * n + j[seen_by_i], j[seen_by_j] * n + i[seen_by_j]])
        touching = gap <= tol
        contact = np.concatenate([i[touching] * n + j[touching], j[touching] * n + i[touching]])
        yield detect, contact, (i, j, gap)


def transitions(states: np.ndarray):
    """Frames where a boolean series (T, ...) switches on and off: (frame, *index) arrays for each."""
    before = np.concatenate([np.zeros_like(states[:1]), states[:-1]])
    return np.nonzero(states & ~before), np.nonzero(~states & before)


def agent_metrics(times, positions, starts, goals, radius, sensor, within, names, obstacle_names, obstacle_gaps, agent_gap, no_way, exits=None,
                  waiting=None):
    """The per-agent figures of the paper (|V|, unit vector) and of a simulation (path, arrival,
    clearance), and how each run ended (`STATUSES`); `within` (T, N) says who had arrived when,
    `exits` (N,) the exit each agent left by (None: it did not leave; a leaver counts as within its
    goal region from its last frame on, and its status is "left"), `waiting` (N,) bool who was
    released but never got in (status "waiting")."""
    final = positions[-1]
    steps = _lengths(positions[1:] - positions[:-1])
    left = _lengths(final - goals)
    exits = [None] * len(names) if exits is None else exits
    waiting = np.zeros(len(names), bool) if waiting is None else waiting
    status = ["left" if e is not None else "waiting" if out else state
              for e, out, state in zip(exits, waiting, end_status(times, positions, radius, sensor, within[-1], no_way))]
    v = final - starts
    v_norm = np.sqrt(np.einsum("ij,ij->i", v, v))
    unit = np.where(v_norm[:, None] > 0, v / np.where(v_norm > 0, v_norm, 1.0)[:, None], v)
    outside = ~within
    entered = np.where(outside.any(axis=0), len(times) - np.argmax(outside[::-1], axis=0), 0)  # the final stretch in the goal region
    path = np.ascontiguousarray(steps.T).sum(axis=1)
    rows = zip(names, radius.tolist(), *map(_vectors, (starts, goals, final, v, unit)), _numbers(v_norm), _numbers(path),
               times[np.minimum(entered, len(times) - 1)].tolist(), within[-1].tolist(), _numbers(left), obstacle_gaps, agent_gap.tolist(), status, exits)
    return tuple(
        AgentMetrics(name=name, radius=r, start=start, goal=goal, final=end, V=vector, V_norm=norm, unit=direction, path_length=length,
                     arrival_time=arrival if reached else None, reached=reached, status=state, final_distance=distance, exit=taken,
                     min_clearance={"obstacles": {obstacle_names[m]: _round(g) for m, g in sorted(gaps.items())},
                                    "agents": _round(gap) if np.isfinite(gap) else None})
        for name, r, start, goal, end, vector, direction, norm, length, arrival, reached, distance, gaps, gap, state, taken in rows)


def _vectors(array) -> list[list[float]]:
    return [[_round(x) for x in row] for row in array.tolist()]


def _numbers(array) -> list[float]:
    return [_round(x) for x in array.tolist()]


STANDING = 0.01  # m/s: slower than this over the last second, an agent stands


def end_status(times, positions, radius, sensor, reached, no_way) -> list[str]:
    """How each agent's run ended: arrived; no way to its goal; held back (standing with another
    agent within its sensor); stopped (standing, nobody near); en route (still walking)."""
    last = int(np.searchsorted(times, times[-1] - 1.0))
    span = max(times[-1] - times[last], 1e-9)
    speed = np.linalg.norm(positions[-1] - positions[last], axis=1) / span
    final = positions[-1]
    n = len(final)
    near = np.zeros(n, bool)
    if n > 1:
        i, j, _, dist2 = neighbors.for_size(n).pairs(final, float(sensor.max() + radius.max()))
        dist = np.sqrt(dist2)
        near[i[dist - radius[j] <= sensor[i]]] = True
        near[j[dist - radius[i] <= sensor[j]]] = True
    standing = (speed < STANDING) | (len(times) < 2)
    return ["arrived" if reached[a] else "no way" if no_way[a] else "en route" if not standing[a]
            else "held back" if near[a] else "stopped" for a in range(n)]


def pushed_events(times, positions, max_speed, agent_names, obstacles, track) -> list[Event]:
    """A `pushed` event where an agent's step beats its max_speed (only a moving obstacle can make
    it): at the first frame of each such stretch, naming the nearest moving obstacle."""
    if not obstacles.dynamic.any() or len(times) < 2:
        return []
    step = _lengths(positions[1:] - positions[:-1])
    fast = step > max_speed[None] * np.diff(times)[:, None] * (1 + 1e-6) + 1e-9
    on, _ = transitions(fast)
    dynamic = np.flatnonzero(obstacles.dynamic)
    events = []
    for f, a in zip(*on):
        gaps = [obstacles.surface_of(m, positions[f + 1, a][None] - (track[f + 1, k] - obstacles.start[m]))[0] for k, m in enumerate(dynamic)]
        m = dynamic[int(np.argmin(gaps))]
        events.append(Event(float(times[f + 1]), agent_names[a], obstacles.names[m], "pushed", obstacles.methods[m]))
    return events


def displacement(start, end):
    """The paper's vector V from the start to the final position and its length |V| (eq. 5)."""
    v = np.asarray(end, float) - np.asarray(start, float)
    return v, float(np.sqrt(v @ v))


def _lengths(vectors) -> np.ndarray:
    """|v| over the last axis (without norm's temporary of squares)."""
    return np.sqrt(np.einsum("...i,...i->...", vectors, vectors))


def _round(x) -> float:
    return round(float(x), 6) + 0.0
