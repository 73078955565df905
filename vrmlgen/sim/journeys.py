"""Journeys: each agent's stages in turn (`scenario.stages`), a goal change at each.

An agent on a journey heads for its stage: a waypoint's point, which it walks through at full
speed until its centre comes within the stage's `distance`; or an area's point (its centroid, or
a point of it where that lies outside), until its centre is inside the area. Reaching an area with
a release rule, it is given a free spot of the area (the one nearest where it goes next; where all
are taken, the least taken) and walks there and stands (the engine's arrival: velocity 0, others
walk round it) until the rule releases it: at `until`, `wait` seconds after it stepped in, or with
the `batch` who stepped in first at each of `first`, `first + every`, ... Released or passed, it
heads for its next stage, and after the last for its goal or exit as without a journey.

`update` runs once a step over every agent at once: a Python loop goes over the stages, never over
the people.
"""

from __future__ import annotations

import numpy as np

from ..scenario import stages as format_
from ..scenario.groups import ground_shape

WAYPOINT, AREA, WAITING = 0, 1, 2  # the kinds of stage: passed within a distance, passed on stepping in, waited in
KINDS = ("waypoint", "area", "waiting")
EPS = 1e-9  # s


class Journeys:
    """The agents' stages (`plan`), where each is in it (`at`) and what it does there."""

    def __init__(self, scenario, starts, obstacles):
        import shapely

        stages, agents = scenario.stages, scenario.agents
        index = {s.name: k for k, s in enumerate(stages)}
        self.names = tuple(s.name for s in stages)
        self.n, count = len(agents), len(stages)
        longest = max(len(a.journey) for a in agents)
        self.plan = np.full((self.n, longest + 1), -1)  # (N, L + 1) stage indices in turn; -1 past the last
        for a, agent in enumerate(agents):
            self.plan[a, : len(agent.journey)] = [index[name] for name in agent.journey]
        self.at = np.zeros(self.n, int)  # (N,) how many of its stages each has done
        self.y = starts[:, 1].copy()
        self.kind = np.array([KINDS.index(format_.kind(s)) for s in stages], int)
        self.shapes, points = places(stages)
        for shape in self.shapes:
            if shape is not None:
                shapely.prepare(shape)
        self.point = np.array(points, float).reshape(-1, 2)
        self.distance = np.array([format_.DISTANCE if s.distance is None else s.distance for s in stages], float)
        self.until = np.array([np.nan if s.until is None else s.until for s in stages])
        self.wait = np.array([np.nan if s.wait is None else s.wait for s in stages])
        self.every = np.array([np.nan if s.every is None else s.every for s in stages])
        self.batch = np.array([1 if s.batch is None else s.batch for s in stages], int)
        self.first = np.where(np.isnan(self.every), np.nan, [np.nan if s.first is None else s.first for s in stages])
        self.first = np.where(np.isnan(self.first), self.every, self.first)
        self.batches = np.zeros(count, int)  # (S,) the batch instants gone by
        radius = np.array([a.radius for a in agents])
        self.spots = []
        for k, stage in enumerate(stages):
            users = (self.plan == k).any(axis=1)
            if self.kind[k] == WAITING and users.any():
                spots = format_.spots(stage, float(radius[users].max()), float(self.y[users][0]), obstacles, scenario.field.contact_tolerance)
            else:
                spots = np.empty((0, 2))
            self.spots.append(spots)
        sizes = np.array([len(spots) for spots in self.spots], int)
        self.offset = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(int)  # (S,) where each area's spots start in `taken`
        self.taken = np.zeros(int(sizes.sum()), int)  # how many have each spot
        self.spot_xz = np.vstack([np.empty((0, 2)), *self.spots])  # every area's spots, area by area
        self.standing = np.zeros(self.n, bool)  # (N,) in its waiting area, at or on its way to its spot
        self.spot = np.full(self.n, -1)  # (N,) its spot there
        self.entered = np.full(self.n, np.nan)  # (N,) s: when it stepped into the area it waits in
        self.done = np.full(self.plan.shape, np.nan)  # (N, L + 1) s: when it passed or was released from each of its stages
        self.reached = np.full(self.plan.shape, np.nan)  # (N, L + 1) s: when it reached each (stepped into an area, passed a waypoint)

    def current(self) -> np.ndarray:
        """(N,) each agent's stage now; -1: its journey is done (or it had none)."""
        return self.plan[np.arange(self.n), self.at]

    def through(self) -> np.ndarray:
        """(N,) heads for a stage's point to pass it (not to stand at its spot)."""
        return (self.current() >= 0) & ~self.standing

    def goals(self, agents) -> np.ndarray:
        """(A, 3) where each of `agents` (still on its journey) heads now: its spot, or its stage's point."""
        stage = self.current()[agents]
        xz = self.point[stage].copy()
        standing = self.standing[agents]
        xz[standing] = self.spot_xz[self.offset[stage[standing]] + self.spot[agents[standing]]]
        return np.column_stack([xz[:, 0], self.y[agents], xz[:, 1]])

    def targets(self) -> np.ndarray:
        """(K, 2) every point a journey may send someone to (the stages' points and the waiting areas'
        spots), for the navigation grid to cover."""
        return np.vstack([self.point, self.spot_xz])

    def update(self, t: float, positions, present, onward) -> tuple[np.ndarray, np.ndarray]:
        """Advance the journeys at time `t`: who passed a waypoint or an area, stepped into its waiting
        area (and is given a spot) or is released; `onward(agents) -> (A, 2)` the x, z of where each
        goes after its journey. The agents whose goal changed, and of them those whose journey is done."""
        stage = self.current()
        on = np.flatnonzero(present & (stage >= 0))
        if not len(on):
            return np.empty(0, int), np.empty(0, int)
        passed, stepped_in = [], []
        s_on, walking = stage[on], ~self.standing[on]
        way = on[walking & (self.kind[s_on] == WAYPOINT)]
        if len(way):
            gap = positions[way][:, [0, 2]] - self.point[stage[way]]
            passed.append(way[np.einsum("ij,ij->i", gap, gap) <= self.distance[stage[way]] ** 2])
        import shapely

        for s in np.unique(s_on[walking & (self.kind[s_on] != WAYPOINT)]):
            mine = on[walking & (s_on == s)]
            inside = mine[shapely.contains_xy(self.shapes[s], positions[mine, 0], positions[mine, 2])]
            (passed if self.kind[s] == AREA else stepped_in).append(inside)
        passed = np.concatenate(passed) if passed else np.empty(0, int)
        stepped_in = np.sort(np.concatenate(stepped_in)) if stepped_in else np.empty(0, int)
        self.reached[passed, self.at[passed]] = t
        if len(stepped_in):
            self.reached[stepped_in, self.at[stepped_in]] = t
            self.standing[stepped_in], self.entered[stepped_in] = True, t
            self._give_spots(stepped_in, stage, positions, onward)
        released = self._released(t, stage, on)
        done = np.concatenate([passed, released])
        if len(released):
            np.subtract.at(self.taken, self.offset[stage[released]] + self.spot[released], 1)
            self.standing[released], self.spot[released] = False, -1
        self.done[done, self.at[done]] = t
        self.at[done] += 1
        changed = np.unique(np.concatenate([done, stepped_in[self.standing[stepped_in]]]))
        return changed, done[self.current()[done] < 0]

    def _give_spots(self, agents, stage, positions, onward) -> None:
        """A spot of its area for each of `agents` (just stepped in): of the least taken, the one
        whose walk there and detour on the way to where it goes next add up least (one each
        among those stepping in together, their sum least)."""
        from scipy.optimize import linear_sum_assignment

        after = self._onward(agents, onward)
        here = positions[agents][:, [0, 2]]
        for s in np.unique(stage[agents]):
            mine = np.flatnonzero(stage[agents] == s)
            spots, taken = self.spots[s], self.taken[self.offset[s] : self.offset[s] + len(self.spots[s])]
            for chunk in np.array_split(mine, -(-len(mine) // len(spots))):
                walk = np.linalg.norm(spots[None, :, :] - here[chunk, None, :], axis=2)
                way = 2 * walk + np.linalg.norm(spots[None, :, :] - after[chunk, None, :], axis=2)  # the walk there and the detour
                cost = way + taken[None, :] * (1.0 + way.max())
                rows, cols = linear_sum_assignment(cost)
                self.spot[agents[chunk[rows]]] = cols
                np.add.at(taken, cols, 1)

    def _onward(self, agents, onward) -> np.ndarray:
        """(A, 2) where each of `agents` goes after its stage now: its next stage's point, or past its journey."""
        following = self.plan[agents, self.at[agents] + 1]
        xz = np.empty((len(agents), 2))
        last = following < 0
        xz[~last] = self.point[following[~last]]
        if last.any():
            xz[last] = onward(agents[last])
        return xz

    def _released(self, t: float, stage, on) -> np.ndarray:
        """Those standing whom their area's rule releases at `t` (a batch instant with nobody there goes by all the same)."""
        out = []
        standing = on[self.standing[on]]
        for s in np.flatnonzero(self.kind == WAITING):
            mine = standing[stage[standing] == s]
            if not np.isnan(self.until[s]):
                out.append(mine if t >= self.until[s] - EPS else mine[:0])
            elif not np.isnan(self.wait[s]):
                out.append(mine[t >= self.entered[mine] + self.wait[s] - EPS])
            else:
                due = int(np.floor((t - self.first[s]) / self.every[s] + EPS)) + 1 if t >= self.first[s] - EPS else 0
                opened, self.batches[s] = due - self.batches[s], due
                if opened > 0 and len(mine):
                    order = np.lexsort((mine, self.entered[mine]))  # who stepped in first (then the lower index)
                    out.append(mine[order[: opened * self.batch[s]]])
        return np.sort(np.concatenate(out)) if out else np.empty(0, int)

    def summary(self) -> list[dict]:
        """Per stage that anyone reached: its name and kind, how many passed or were released and when
        (`times`, in order), how many are still there at the end, and for a waiting area how long each waited."""
        out = []
        for s, name in enumerate(self.names):
            mine = self.plan == s
            if not mine.any():
                continue
            reached, done = self.reached[mine], self.done[mine]
            if np.isnan(reached).all():
                continue
            times = sorted(float(round(v, 9)) for v in done[~np.isnan(done)])
            entry = {"name": name, "kind": KINDS[self.kind[s]], "reached": int((~np.isnan(reached)).sum()), "passed": len(times),
                     "first": times[0] if times else None, "last": times[-1] if times else None, "times": times}
            if self.kind[s] == WAITING:
                waited = (done - reached)[~np.isnan(done)]
                entry["still"] = int((~np.isnan(reached) & np.isnan(done)).sum())
                entry["waited"] = [float(round(waited.min(), 9)), float(round(waited.max(), 9))] if len(waited) else None
            out.append(entry)
        return out


def places(stages) -> tuple[list, list]:
    """Each stage's area on the ground (None for a waypoint) and the point people head for there."""
    shapes = [None if s.area is None else ground_shape(s.area, f"stages[{k}].area") for k, s in enumerate(stages)]
    return shapes, [s.point if s.point is not None else _inside_point(shape) for s, shape in zip(stages, shapes)]


def _inside_point(shape) -> tuple[float, float]:
    """Where people head for an area: its centroid, or a point inside it where that lies outside."""
    middle = shape.centroid
    if not shape.contains(middle):
        middle = shape.representative_point()
    return float(middle.x), float(middle.y)


def no_way(scenario, obstacles):
    """A ScenarioError for the first leg of a journey that no way leads along round the static
    obstacles (from a start to the first stage, from one stage to the next, from the last to each
    exit of the list: to none of them), or for a group's or a source's people whom none leads from
    their starts to their goal (or to any of their exits), for the smallest body and the widest
    sensor of those who go it; None if every leg has a way (or the navigation is off). A lone
    agent with no way to its goal is `vrmlgen check`'s warning, not a fault."""
    from ..errors import ScenarioError
    from ..scenario.checks import agent_where
    from ..scenario.exits import names as exit_names
    from .navigation import Navigation

    agents = [a for a in scenario.agents if (a.journey or a.group is not None or a.source is not None) and (a.motion or scenario.world.motion) == "ground"]
    walls = ~obstacles.dynamic & np.array([o.repulsive for o in scenario.obstacles], bool)
    if not (agents and scenario.field.navigation and walls.any()):
        return None
    index = {s.name: k for k, s in enumerate(scenario.stages)}
    point = dict(enumerate(places(scenario.stages)[1]))
    exits = {e.name: k for k, e in enumerate(scenario.exits)}
    from .exits import Exits

    exit_points = Exits(scenario).points
    y = agents[0].start[1]
    starts = np.array([a.start for a in agents], float)
    goals = np.array([a.goal for a in agents if not a.journey and a.exit is None], float).reshape(-1, 3)
    every = np.vstack([starts[:, [0, 2]], np.array(list(point.values())).reshape(-1, 2), exit_points.reshape(-1, 2), goals[:, [0, 2]]])
    cover = np.insert(every, 1, y, axis=1)
    radius, sensor = min(a.radius for a in agents), max(a.sensor_radius for a in agents)
    navigation = Navigation.among(obstacles, walls, cover[:1], cover[:1], np.array([radius]), np.array([sensor]), np.array([True]),
                                  scenario.world.bounds, cover)

    def reaches(target_xz, points_xz) -> np.ndarray:
        return np.isfinite(navigation.travel_time((target_xz[0], y, target_xz[1]), radius, sensor, np.insert(np.asarray(points_xz, float).reshape(-1, 2), 1, y, axis=1)))

    crowds: dict[tuple, list[int]] = {}  # (goal x, z) or the exits' names -> the crowd's people without a journey
    for a, agent in enumerate(agents):
        if not agent.journey:
            crowds.setdefault(exit_names(agent.exit) if agent.exit is not None else (agent.goal[0], agent.goal[2]), []).append(a)
    for target, who in crowds.items():
        leaving = isinstance(target[0], str)
        ends = [exit_points[exits[name]] for name in target] if leaving else [target]
        ok = np.logical_or.reduce([reaches(end, starts[who][:, [0, 2]]) for end in ends])
        if not ok.all():
            lost = [who[k] for k in np.flatnonzero(~ok)]
            first = agents[lost[0]]
            where = agent_where(first, scenario.agents.index(first))
            aim = f"{'exit' if len(target) == 1 else 'any of the exits'} {', '.join(repr(n) for n in target)}" if leaving else "their goal"
            return ScenarioError(f"no way leads {_crowd(scenario, first, lost, where)} from their starts to {aim} (enclosed, or behind a gap narrower "
                                 "than the body)", field=f"{where}.{'exit' if leaving else 'goal'}")
    legs: dict[tuple, list[int]] = {}  # (from: -1 the start or a stage, to: a stage) -> the agents who go it
    for a, agent in enumerate(agents):
        stops = [index[name] for name in agent.journey]
        for before, after in zip([-1, *stops], stops):
            legs.setdefault((before, after), []).append(a)
    for (before, after), who in legs.items():
        origins = starts[who][:, [0, 2]] if before < 0 else np.array([point[before]])
        ok = reaches(point[after], origins)
        if not ok.all():
            stage = scenario.stages[after]
            if before >= 0:
                return ScenarioError(f"stage '{stage.name}': no way leads there from stage '{scenario.stages[before].name}' (enclosed, or behind a gap "
                                     f"narrower than a body of radius {radius:g} m)", field=f"stages[{after}].{'point' if stage.point is not None else 'area'}")
            lost = [who[k] for k in np.flatnonzero(~ok)]
            first = agents[lost[0]]
            where = agent_where(first, scenario.agents.index(first))
            return ScenarioError(f"no way leads {_crowd(scenario, first, lost, where)} from {'their starts' if len(lost) > 1 else 'its start'} to stage '{stage.name}' (enclosed, or "
                                 f"behind a gap narrower than the body)", field=f"{where}.journey")
    ends: dict[tuple, list[int]] = {}  # (the last stage, the exits) -> the agents
    for a, agent in enumerate(agents):
        if agent.journey and agent.exit is not None:
            ends.setdefault((index[agent.journey[-1]], exit_names(agent.exit)), []).append(a)
    for (last, listed), who in ends.items():
        if not any(reaches(exit_points[exits[name]], [point[last]])[0] for name in listed):
            stage = scenario.stages[last]
            first = agents[who[0]]
            return ScenarioError(f"stage '{stage.name}': no way leads from it to {'exit' if len(listed) == 1 else 'any of the exits'} "
                                 f"{', '.join(repr(n) for n in listed)} (enclosed, or behind a gap narrower than a body of radius {radius:g} m)",
                                 field=f"{agent_where(first, scenario.agents.index(first))}.exit")
    return None


def _crowd(scenario, first, lost, where: str) -> str:
    """The people `lost` named as a phrase: "12 of group 'G' ('G-0001', ...)", or "agent 'A'"."""
    crowd = where.split("[")[0][:-1]
    if crowd == "agent":
        return f"agent '{first.name}'"
    entry = scenario.groups[first.group] if first.group is not None else scenario.sources[first.source]
    return f"{len(lost)} of {crowd} '{entry.name}' ('{first.name}'{', ...' if len(lost) > 1 else ''})"
