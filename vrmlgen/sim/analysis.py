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


def collect_events(times, agent_names, obstacle_names, methods, detect, contact, pair_frames) -> tuple[Event, ...]:
    """Every start and end of a detection or contact, ordered by time, agent, kind and other."""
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
    order = {"detect_start": 0, "contact_start": 1, "contact_end": 2, "detect_end": 3}
    return tuple(sorted(events, key=lambda e: (e.time, e.agent, order[e.kind], e.other)))


def agent_metrics(times, positions, starts, goals, radius, names, obstacle_names, obstacle_gap, agent_gap, arrival_tolerance):
    """The per-agent figures of the paper (|V|, unit vector) and of a simulation (path, arrival, clearance)."""
    final = positions[-1]
    steps = np.linalg.norm(np.diff(positions, axis=0), axis=2)
    within = np.linalg.norm(positions - goals[None], axis=2) <= arrival_tolerance + 1e-9
    metrics = []
    for a, name in enumerate(names):
        v, v_norm = displacement(starts[a], final[a])
        first = np.flatnonzero(within[:, a])
        clearance = {"obstacles": {o: _round(obstacle_gap[a, m]) for m, o in enumerate(obstacle_names)},
                     "agents": None if not np.isfinite(agent_gap[a]) else _round(agent_gap[a])}
        metrics.append(AgentMetrics(
            name=name, radius=float(radius[a]), start=_vec(starts[a]), goal=_vec(goals[a]), final=_vec(final[a]),
            V=_vec(v), V_norm=_round(v_norm), unit=_vec(v / v_norm if v_norm > 0 else v),
            path_length=_round(steps[:, a].sum()), arrival_time=float(times[first[0]]) if len(first) else None,
            reached=bool(within[-1, a]), min_clearance=clearance))
    return tuple(metrics)


def displacement(start, end):
    """The paper's vector V from the start to the final position and its length |V| (eq. 5)."""
    v = np.asarray(end, float) - np.asarray(start, float)
    return v, float(np.sqrt(v @ v))


def _vec(v) -> list[float]:
    return [_round(x) for x in v]


def _round(x) -> float:
    return round(float(x), 6) + 0.0
