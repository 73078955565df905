"""Detection states, events and metrics from recorded trajectories (reusing `detect`)."""

from __future__ import annotations

import numpy as np

from . import neighbors
from .result import AgentMetrics, Event


def obstacle_states(obstacles, positions, centers_track, radius, sensor, tol):
    """Per frame, agent and obstacle: surface distance d (T, N, M), sensor detection and body contact."""
    t_count, n = positions.shape[:2]
    d = np.empty((t_count, n, len(obstacles)))
    for m in range(len(obstacles)):
        shifted = positions - (centers_track[:, m] - obstacles.start[m])[:, None, :]
        d[:, :, m] = obstacles.surface_of(m, shifted.reshape(-1, 3)).reshape(t_count, n)
    return d, d <= sensor[None, :, None], d <= radius[None, :, None] + tol


def agent_pairs(positions, radius, sensor, tol):
    """Per frame, the directed pairs (a, b) where a's sensor detects b, and where the bodies touch.

    Yields `(detect_keys, contact_keys, gaps)` with keys `a·N + b` (sorted) and the surface gaps of the
    pairs examined; up to `neighbors.ALL_PAIRS_LIMIT` agents every pair is examined, beyond that the
    pairs within the largest sensor reach."""
    n = positions.shape[1]
    search = neighbors.for_size(n)
    radius_query = np.inf if n <= neighbors.ALL_PAIRS_LIMIT else float(sensor.max() + radius.max())
    for frame in positions:
        i, j, _, dist2 = search.pairs(frame, radius_query)
        dist = np.sqrt(dist2)
        gap = dist - radius[i] - radius[j]
        seen_by_i, seen_by_j = dist - radius[j] <= sensor[i], dist - radius[i] <= sensor[j]
        detect = np.concatenate([i[seen_by_i] * n + j[seen_by_i], j[seen_by_j] * n + i[seen_by_j]])
        touching = gap <= tol
        contact = np.concatenate([i[touching] * n + j[touching], j[touching] * n + i[touching]])
        yield np.sort(detect), np.sort(contact), (i, j, gap)


def transitions(states: np.ndarray):
    """Frames where a boolean series (T, ...) switches on and off: (frame, *index) arrays for each."""
    before = np.concatenate([np.zeros_like(states[:1]), states[:-1]])
    return np.nonzero(states & ~before), np.nonzero(~states & before)


def collect_events(times, agent_names, obstacle_names, methods, detect, contact, pair_frames) -> list[Event]:
    """Every start and end of a detection or contact."""
    events = []
    for states, (on, off) in (("detect", transitions(detect)), ("contact", transitions(contact))):
        for suffix, (frame, a, m) in (("start", on), ("end", off)):
            events += [Event(float(times[f]), agent_names[x], obstacle_names[y], f"{states}_{suffix}", methods[y])
                       for f, x, y in zip(frame, a, m)]
    n = len(agent_names)
    previous = (np.empty(0, np.int64), np.empty(0, np.int64))
    for f, (detect_keys, contact_keys, _) in enumerate(pair_frames):
        for states, now, before in (("detect", detect_keys, previous[0]), ("contact", contact_keys, previous[1])):
            for suffix, keys in (("start", np.setdiff1d(now, before, True)), ("end", np.setdiff1d(before, now, True))):
                events += [Event(float(times[f]), agent_names[k // n], agent_names[k % n], f"{states}_{suffix}", "SSD") for k in keys]
        previous = (detect_keys, contact_keys)
    return events


def agent_metrics(times, positions, starts, goals, radius, sensor, goal_radius, names, obstacle_names, obstacle_gap, agent_gap, no_way):
    """The per-agent figures of the paper (|V|, unit vector) and of a simulation (path, arrival,
    clearance), and how each run ended (`STATUSES`)."""
    final = positions[-1]
    steps = np.linalg.norm(np.diff(positions, axis=0), axis=2)
    left = np.linalg.norm(positions - goals[None], axis=2)
    within = left <= goal_radius[None] + 1e-9
    status = end_status(times, positions, radius, sensor, within[-1], no_way)
    metrics = []
    for a, name in enumerate(names):
        v, v_norm = displacement(starts[a], final[a])
        outside = np.flatnonzero(~within[:, a])
        entered = 0 if not len(outside) else outside[-1] + 1  # the final stretch in the goal region
        clearance = {"obstacles": {o: _round(obstacle_gap[a, m]) for m, o in enumerate(obstacle_names)},
                     "agents": None if not np.isfinite(agent_gap[a]) else _round(agent_gap[a])}
        metrics.append(AgentMetrics(
            name=name, radius=float(radius[a]), start=_vec(starts[a]), goal=_vec(goals[a]), final=_vec(final[a]),
            V=_vec(v), V_norm=_round(v_norm), unit=_vec(v / v_norm if v_norm > 0 else v),
            path_length=_round(steps[:, a].sum()), arrival_time=float(times[entered]) if within[-1, a] else None,
            reached=bool(within[-1, a]), min_clearance=clearance, status=status[a], final_distance=_round(left[-1, a])))
    return tuple(metrics)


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
    step = np.linalg.norm(np.diff(positions, axis=0), axis=2)
    fast = step > max_speed[None] * np.diff(times)[:, None] * (1 + 1e-6) + 1e-9
    on, _ = transitions(fast)
    dynamic = np.flatnonzero(obstacles.dynamic)
    events = []
    for f, a in zip(*on):
        gaps = [obstacles.surface_of(m, positions[f + 1, a][None] - (track[f + 1, m] - obstacles.start[m]))[0] for m in dynamic]
        m = dynamic[int(np.argmin(gaps))]
        events.append(Event(float(times[f + 1]), agent_names[a], obstacles.names[m], "pushed", obstacles.methods[m]))
    return events


def displacement(start, end):
    """The paper's vector V from the start to the final position and its length |V| (eq. 5)."""
    v = np.asarray(end, float) - np.asarray(start, float)
    return v, float(np.sqrt(v @ v))


def _vec(v) -> list[float]:
    return [_round(x) for x in v]


def _round(x) -> float:
    return round(float(x), 6) + 0.0
