"""Detection states, events and metrics from recorded trajectories (reusing `detect`)."""

from __future__ import annotations

import numpy as np

from . import neighbors
from .result import AgentMetrics, Event


SKIN = 1.5  # m: the agent pairs' candidates reach this much farther, and last until someone has moved half of it
SAMPLE_EVERY = 16  # frames between those that `nearest_obstacle` measures first, for its bounds
HAIR = 1e-6  # m: the bounds' allowance for rounding
REDUCE_EVERY = 64  # frames of pair gaps gathered before they are reduced to the smallest per pair
KINDS = ("detect_start", "contact_start", "pushed", "contact_end", "detect_end")  # the order of one agent's events at one time


class EventLog:
    """Events gathered as columns: frame, agent, other (an agent's index, or N + an obstacle's) and
    kind (its index in KINDS); made Events, in order, at the end."""

    def __init__(self):
        self._pieces = []

    def add(self, frame, agent, other, kind: str) -> None:
        self._pieces.append((frame, agent, other, np.full(len(frame), KINDS.index(kind))))

    def events(self, times, agent_names, obstacle_names, methods) -> tuple[Event, ...]:
        """The Events in order of time, agent, KINDS and other (names are unique: no two tie)."""
        if not self._pieces:
            return ()
        frame, agent, other, kind = (np.concatenate(column) for column in zip(*self._pieces))
        names = [*agent_names, *obstacle_names]
        rank = np.empty(len(names), np.int64)
        rank[sorted(range(len(names)), key=names.__getitem__)] = np.arange(len(names))
        when = np.unique(times, return_inverse=True)[1]  # the rank of each frame's time
        # one key, under T x 5 x names² (within int64 for any run the checks allow), sorted stably:
        # the pieces come nearly in order of frame, which timsort is quickest at
        order = np.argsort(((when[frame] * len(names) + rank[agent]) * len(KINDS) + kind) * len(names) + rank[other], kind="stable")
        frame, agent, other, kind = frame[order], agent[order], other[order], kind[order]
        name, method = np.array(names, object), np.array(["SSD"] * len(agent_names) + list(methods), object)
        return Event.of_columns(times[frame].tolist(), name[agent].tolist(), name[other].tolist(), np.array(KINDS, object)[kind].tolist(),
                                method[other].tolist())


class Detections:
    """One pass over the recorded frames: each agent's sensor states (SPD-like and SSD-like objects),
    every start and end of a detection or contact (`log`), and the smallest gaps, from the pairs
    within reach only (obstacles through `NearObstacles`, agents through the neighbour search, runs
    of frames at a time): memory grows with frames x agents and the events, never with the number
    of obstacles. An agent outside its frames (`present`, (T, N) bool; None: always present)
    detects and touches nothing, and nothing detects it."""

    def __init__(self, times, positions, track, obstacles, radius, sensor, tol, present=None):
        """`track (T, M_dynamic, 3)`: the moving obstacles' centres in each frame."""
        t_count, n = positions.shape[:2]
        self.spd = np.zeros((t_count, n), bool)
        self.ssd = np.zeros((t_count, n), bool)
        self.log = EventLog()
        self.agent_gap = np.full(n, np.inf)
        if n > 1:
            self._agent_pairs(positions, radius, sensor, tol, present)
        spd = np.array([method == "SPD" for method in obstacles.methods], bool)
        m_count = len(obstacles)
        near = neighbors.NearObstacles(obstacles, np.maximum(sensor, radius + tol)) if m_count else None
        centers = obstacles.start.copy()
        seen, gaps = [], []  # (agent, obstacle) keys and gaps, reduced every REDUCE_EVERY frames
        before = (np.empty(0, np.int64),) * 2  # the last frame's detect and contact keys
        for f in range(t_count if near is not None else 0):
            centers[obstacles.dynamic] = track[f]
            a, m, d, _ = near.pairs(positions[f], centers)
            if present is not None:
                here = np.flatnonzero(present[f, a])
                a, m, d = a[here], m[here], d[here]
            keys = a.astype(np.int64) * m_count + m
            sensed = d <= sensor[a]
            self.spd[f, a[sensed & spd[m]]] = True
            self.ssd[f, a[sensed & ~spd[m]]] = True
            now = (keys[sensed], keys[d <= radius[a] + tol])
            for state, keys_now, keys_before in zip(("detect", "contact"), now, before):
                for suffix, changed in (("start", _missing(keys_now, keys_before)), ("end", _missing(keys_before, keys_now))):
                    self.log.add(np.full(len(changed), f), changed // m_count, n + changed % m_count, f"{state}_{suffix}")
            before = now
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

    def _agent_pairs(self, positions, radius, sensor, tol, present):
        """The directed pairs (a, b) where a's sensor detects b, and where the bodies touch
        (`pair_states.pair_changes`), over runs of frames that share one list of candidate pairs
        (`_runs`); only pairs of agents both `present` in the frame."""
        from .pair_states import pair_changes

        n = positions.shape[1]
        reach = np.inf if n <= neighbors.ALL_PAIRS_LIMIT else float(sensor.max() + radius.max())
        present = np.zeros((0, n), bool) if present is None else present
        keys, states = np.empty(0, np.int64), np.zeros((3, 0), bool)  # the candidates before and their states in the frame before
        for first, stop, i, j in _runs(positions, present, reach):
            now = i.astype(np.int64) * n + j
            at, kept = neighbors.lookup(keys, now)
            dropped = np.ones(len(keys), bool)
            dropped[at[kept]] = False  # out of reach now: whatever they did ends
            state, c = np.nonzero(states[:, dropped])
            self._changes(np.full(len(c), first), keys[dropped][c] // n, keys[dropped][c] % n, state, np.zeros(len(c), bool))
            carried = np.zeros((3, len(now)), bool)
            carried[:, kept] = states[:, at[kept]]
            changes = pair_changes(positions[first:stop], first, i, j, radius, sensor, tol, reach, present, carried, self.ssd, self.agent_gap)
            frame, c, state, on = changes.T
            self._changes(frame, i[c], j[c], state, on.astype(bool))
            keys, states = now, carried

    def _changes(self, frame, i, j, state, on):
        """Events of agent pairs (i, j) whose `state` (0 i detects j, 1 j detects i, 2 they touch) turns `on` or off in `frame`."""
        for suffix, turned in (("start", on), ("end", ~on)):
            for number, kind, agent, other in ((0, "detect", i, j), (1, "detect", j, i), (2, "contact", i, j), (2, "contact", j, i)):
                k = np.flatnonzero(turned & (state == number))
                self.log.add(frame[k], agent[k], other[k], f"{kind}_{suffix}")


def _runs(positions, present, reach, skin=SKIN):
    """(first, stop, i, j): runs of frames that share one list of candidate agent pairs (i, j), keys
    `i·N + j` ascending: up to `neighbors.ALL_PAIRS_LIMIT` agents every pair, all frames one run;
    beyond, a Verlet list: the pairs within `reach + skin` in the run's first frame of the agents
    `present` (an empty array: all) in any of its frames, the run ending before some agent has moved
    more than `skin / 2` (so it holds every pair within `reach` of each frame)."""
    t_count, n = positions.shape[:2]
    if n <= neighbors.ALL_PAIRS_LIMIT:
        yield 0, t_count, *np.triu_indices(n, 1)
        return
    first = 0
    while first < t_count:
        stop = first + 1
        while stop < t_count and not neighbors.moved_beyond(positions[stop], positions[first], skin / 2):
            stop += 1
        here = np.flatnonzero(present[first:stop].any(axis=0)) if len(present) else np.arange(n)
        i, j = neighbors.pairs_near(positions[first, here], reach + skin)
        yield first, stop, here[i], here[j]
        first = stop


def _missing(keys, among):
    """Those of the sorted `keys` that are not in the sorted `among`."""
    return keys[~neighbors.lookup(among, keys)[1]]


def _smallest(keys, gaps):
    """The distinct keys of the lists `keys` and the smallest of their `gaps`."""
    keys, gaps = np.concatenate(keys), np.concatenate(gaps)
    order = np.lexsort((gaps, keys))
    keys, gaps = keys[order], gaps[order]
    first = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]]) if len(keys) else np.empty(0, int)
    return keys[first], gaps[first]


def nearest_obstacle(obstacles, positions, track, radius):
    """For each agent of `positions (T, K, 3)`: the obstacle that came nearest over the run and the
    smallest gap to it (moving obstacles where they were; the first such frame and obstacle on a tie).
    Static ones by branch and bound: each point's nearest at every `SAMPLE_EVERY`-th frame and the
    last (`_nearest_static`) bounds an agent's distance from above; a frame's distance is at least
    that of the samples either side less the way from them (a distance to a surface changes no faster
    than the point moves), and only the frames that could come as near are measured."""
    t_count, k = positions.shape[:2]
    best, which = np.full(k, np.inf), np.full(k, -1)
    for column, m in enumerate(np.flatnonzero(obstacles.dynamic)):
        shifted = positions - (track[:, column] - obstacles.start[m])[:, None, :]
        d = obstacles.surface_of(m, shifted.reshape(-1, 3)).reshape(t_count, k).min(axis=0)
        closer = d < best
        best[closer], which[closer] = d[closer], m
    static = ~obstacles.dynamic
    if static.any():
        sampled = np.unique(np.r_[np.arange(0, t_count, SAMPLE_EVERY), t_count - 1])
        near = _nearest_static(obstacles, positions[sampled], static)
        bound = near.min(axis=0) + HAIR
        before = np.arange(t_count) // SAMPLE_EVERY  # each frame's sample at or before it, and the one after
        low = np.full((t_count, k), -np.inf)  # each frame's distance is at least this
        for side in (before, np.minimum(before + 1, len(sampled) - 1)):
            low = np.maximum(low, near[side] - _lengths(positions - positions[sampled[side]]))
        frame, agent = np.nonzero(low <= bound)
        rows, m, d, _ = obstacles.within(positions[frame, agent], obstacles.start, bound[agent], static)
        agent = agent[rows]
        order = np.lexsort((np.arange(len(d)), d, agent))  # by agent, gap, then (frame, obstacle) as `within` sorts them
        first = order[np.r_[True, agent[order][1:] != agent[order][:-1]]]
        agent, m, d = agent[first], m[first], d[first]
        closer = d < best[agent]
        best[agent[closer]], which[agent[closer]] = d[closer], m[closer]
    return which.tolist(), (best - radius).tolist()


def _nearest_static(obstacles, positions, static):
    """The distance of each point of `positions (S, K, 3)` to its nearest `static` obstacle, found with a doubling reach."""
    points = positions.reshape(-1, 3)
    near, missing, reach = np.full(len(points), np.inf), np.arange(len(points)), 1.0
    while len(missing):
        near[missing] = obstacles.clearance(points[missing], static, reach)
        missing, reach = missing[np.isinf(near[missing])], reach * 2
    return near.reshape(positions.shape[:2])


def transitions(states: np.ndarray):
    """Frames where a boolean series (T, ...) switches on and off: (frame, *index) arrays for each."""
    before = np.concatenate([np.zeros_like(states[:1]), states[:-1]])
    return np.nonzero(states & ~before), np.nonzero(~states & before)


def agent_metrics(times, positions, starts, goals, radius, sensor, within, names, obstacle_names, obstacle_gaps, agent_gap, no_way, exits=None,
                  waiting=None, stages=None):
    """The per-agent figures of the paper (|V|, unit vector) and of a simulation (path, arrival,
    clearance), and how each run ended (`STATUSES`); `within` (T, N) says who had arrived when,
    `exits` (N,) the exit each agent left by (None: it did not leave; a leaver counts as within its
    goal region from its last frame on, and its status is "left"), `waiting` (N,) bool who was
    released but never got in (status "waiting"), `stages` (N,) the stage of its journey each is
    still at when the run ends (None: done, or none; status "on journey")."""
    final = positions[-1]
    steps = _lengths(positions[1:] - positions[:-1])
    left = _lengths(final - goals)
    exits = [None] * len(names) if exits is None else exits
    waiting = np.zeros(len(names), bool) if waiting is None else waiting
    stages = [None] * len(names) if stages is None else stages
    status = ["left" if e is not None else "waiting" if out else "on journey" if stage is not None else state
              for e, out, stage, state in zip(exits, waiting, stages, end_status(times, positions, radius, sensor, within[-1], no_way))]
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


def pushed(times, positions, max_speed, obstacles, track):
    """(frame, agent, N + obstacle) where an agent's step beats its max_speed (only a moving obstacle
    can make it): at the first frame of each such stretch, naming the nearest moving obstacle."""
    n = positions.shape[1]
    if not obstacles.dynamic.any() or len(times) < 2:
        return (np.empty(0, int),) * 3
    step = _lengths(positions[1:] - positions[:-1])
    fast = step > max_speed[None] * np.diff(times)[:, None] * (1 + 1e-6) + 1e-9
    (frame, agent), _ = transitions(fast)
    dynamic = np.flatnonzero(obstacles.dynamic)
    nearest = [dynamic[int(np.argmin([obstacles.surface_of(m, positions[f + 1, a][None] - (track[f + 1, k] - obstacles.start[m]))[0]
                                       for k, m in enumerate(dynamic)]))] for f, a in zip(frame, agent)]
    return frame + 1, agent, n + np.array(nearest, int)


def displacement(start, end):
    """The paper's vector V from the start to the final position and its length |V| (eq. 5)."""
    v = np.asarray(end, float) - np.asarray(start, float)
    return v, float(np.sqrt(v @ v))


def _lengths(vectors) -> np.ndarray:
    """|v| over the last axis (without norm's temporary of squares)."""
    return np.sqrt(np.einsum("...i,...i->...", vectors, vectors))


def _round(x) -> float:
    return round(float(x), 6) + 0.0
