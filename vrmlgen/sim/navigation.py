"""Navigation: the way round static obstacles, as a travel-time field over the ground.

Eq. 6 only sees what is near, so a pure potential field stops in front of a U-shaped wall or a room
whose door faces away from the goal. For the ground agents whose straight way to the goal is blocked
by a static obstacle at the start, a goal that FIELD_SHARE or more of them share has a field per
body size class: the time T(x, z) to walk to it, computed once by fast marching
(scikit-fmm) on a grid of the ground and followed down -∇T; an agent whose way ahead runs into a
wall later (pushed off a clear line) gets a small field of its own over the neighbourhood of its
way. A goal that fewer share costs no march over the whole grid: each of its agents gets a way of
its own (`ways`: A* over the same grid, pulled taut into waypoints), walked from waypoint to
waypoint, the next aimed at once it is in sight, and searched again from where the agent stands if
it loses sight of the one it aims at. Walking is slower where the clearance is small, so routes keep
to the middle of doors and corridors. Eq. 6 still does the avoiding and the engine's no-overlap
step has the last word. A start that no way leads from has no way to its goal (enclosed, or behind
a gap narrower than the body).
"""

from __future__ import annotations

import math

import numpy as np

from . import kernels, ways

MAX_CELLS = 250_000  # per field: the cell grows for large grounds
SLOWEST = 0.1  # walking speed (share) where the clearance is nil; full speed halfway to the sensor range
CHUNK = 1 << 16  # points per distance query (bounds the pair arrays)
COARSE = 8  # a straight way is sampled every r/2, every COARSE-th sample first
ALIGNED = 0.5  # cos 60°: a routed agent whose route turns it farther from the straight line keeps to the route
LOCAL_CELL, LOCAL_MARGIN = 4, 3  # a local field: cells of 4 r (no coarser than the whole grid's), 3 sensor ranges (plus r) beyond the way
FIELD_SHARE = 16  # agents sharing a goal that pay for its field (a march over the grid costs some hundred searches of one way)
RESTING = 1e-6  # m: a way that keeps a body this close to a surface (one resting on a slope) is not blocked by it
SIZE_CLASS, SENSOR_CLASS = 0.025, 0.05  # m: bodies route as their radius rounded up to this (sensor ranges to the nearest), so a crowd of drawn sizes shares a few fields


class Navigation:
    """Routes for the ground agents whose straight way is blocked: `route(agents, positions)` gives
    them one, a field or a way (checked at the start and again whenever an agent near a wall finds
    its way blocked), `directions(positions, straight)` applies them."""

    def __init__(self, static_surface, bounded_extent, starts, goals, radius, sensor, ground, world_bounds=None, targets=None):
        """`static_surface(points, limit) -> (P,)` is the distance to the nearest static obstacle's
        surface (+inf beyond `limit`); `bounded_extent` the (xmin, xmax, zmin, zmax) of the bounded
        static obstacles (or None); `targets` (K, 3) the goals agents may be given later (exits to
        choose among), which the grid covers too. `goals` is the caller's array: a goal changed in
        it is followed once `retarget` is told."""
        self.static_surface, self.goals, self.radius, self.sensor = static_surface, goals, radius, sensor
        self.world_bounds = world_bounds
        self.ground = ground.copy()
        walkers = np.flatnonzero(ground)
        covered = [starts[walkers], goals[walkers]] + ([] if targets is None else [targets])
        self.grid = _Grid.around(np.vstack(covered), bounded_extent, float(sensor[walkers].max()) + 1.0, float(radius[walkers].min()), world_bounds)
        self._clearances: dict[float, np.ndarray] = {}
        self._times: dict[tuple, np.ndarray] = {}  # (goal, radius, sensor) -> the travel time over the grid (+inf where no way)
        self._fields = _Fields()
        self._shared: dict[tuple, int] = {}  # (goal, radius, sensor) -> its field over the whole grid
        self._field_of = np.full(len(starts), -1)  # (N,) each routed agent's field
        self._local = np.zeros(len(starts), bool)  # (N,) that field is its own, over the neighbourhood of its way
        self.routed = np.zeros(len(starts), bool)  # (N,) has a field
        self.unreachable = np.zeros(len(starts), bool)  # (N,) the field does not reach where it stands
        self.direct = np.zeros(len(starts), bool)  # (N,) routed, but the straight way is clear now
        self._aligned = np.ones(len(starts), bool)  # (N,) the route (as last applied) runs within 60° of the straight line
        self._checked_at = np.full((len(starts), 3), np.nan)  # (N, 3) where the agent's way was last measured
        self._room = np.zeros(len(starts))  # (N,) how far it may stray from that way before it is measured again
        self._beyond = np.zeros(len(starts))  # (N,) and how far it may walk along it
        self._blocked_for = np.zeros(len(starts))  # (N,) how far it may move before a blocked whole way can be clear
        self._blocked_at = np.full(len(starts), np.nan)  # (N,) how far along its way the agent's way was last found blocked (m)
        self._on_way = np.zeros(len(starts), bool)  # (N,) routed by a way of its own, not a field
        self._way_points = np.empty((0, 2))  # (M, 2) every way's waypoints (x, z), one way after another
        self._aim = np.zeros(len(starts), int)  # (N,) the waypoint each agent on a way heads for
        self._last = np.zeros(len(starts), int)  # (N,) and its way's last (the goal)
        self._costs: dict[tuple, np.ndarray] = {}  # (height, size class, sensor class) -> the time to cross each cell (inf: the body does not fit)
        self._scratch = None  # the searches' work arrays
        self._calls = 0
        self._count_sharing()
        self.route(self.blocked(walkers, starts), starts)

    def _route_keys(self, agents) -> np.ndarray:
        """(A, 5) what each agent's route is for: its goal, its radius rounded up to SIZE_CLASS and its
        sensor range to the nearest SENSOR_CLASS (a route for a body that size serves a smaller one)."""
        size = np.round(np.ceil(self.radius[agents] / SIZE_CLASS - 1e-9) * SIZE_CLASS, 6)
        reach = np.round(np.round(self.sensor[agents] / SENSOR_CLASS) * SENSOR_CLASS, 6)
        return np.column_stack([np.round(self.goals[agents], 6), size, reach])

    def _count_sharing(self) -> None:
        """How many ground agents share each agent's goal (`_sharing`, (N,))."""
        walkers = np.flatnonzero(self.ground)
        self._sharing = np.zeros(len(self.ground), int)
        if len(walkers):
            _, inverse, counts = np.unique(np.round(self.goals[walkers], 6), axis=0, return_inverse=True, return_counts=True)
            self._sharing[walkers] = counts[inverse.reshape(-1)]

    @classmethod
    def among(cls, obstacles, static, starts, goals, radius, sensor, ground, world_bounds=None, targets=None) -> Navigation:
        """The navigation round the obstacles `static` (M,) bool of an `ObstacleSet`, the grid
        covering their bounded ones."""
        def static_surface(points, limit):
            return obstacles.clearance(points, static, limit)

        finite = static & np.isfinite(obstacles.bound)
        extent = None
        if finite.any():
            lo = (obstacles.start[finite] - obstacles.bound[finite, None]).min(axis=0)
            hi = (obstacles.start[finite] + obstacles.bound[finite, None]).max(axis=0)
            extent = (lo[0], hi[0], lo[2], hi[2])
        return cls(static_surface, extent, starts, goals, radius, sensor, ground, world_bounds, targets)

    def refresh(self, positions, every: int = 1) -> None:
        """Route the agents within their sensor range of a wall whose way ahead, as far as the
        sensor reaches, has become blocked; let the routed ones whose straight way is clear again
        walk it (the field is coarser than the exact repulsion that centres them in a door); at
        every `every`-th call."""
        self._calls += 1
        if self._calls % every or not self.ground.any():  # not this call, or nobody left to route
            return
        fresh = np.flatnonzero(self.ground & ~self.routed & ~self.unreachable)
        blocked, here = self._way(fresh, positions, self.sensor + self.radius)
        self.route(fresh[blocked & (here <= self.sensor[fresh])], positions, local=True)
        local = np.flatnonzero(self._local)  # a local field covers only the neighbourhood of the way
        left = local[~self._fields.covers(self._field_of[local], positions[local])]
        self.routed[left] = self._local[left] = False
        self.route(left, positions)
        # a routed agent the field sends well away from the straight line has no clear straight way to
        # try; one on a way heads for its goal once that is the next waypoint in sight, as clear as
        # the way (a straight line that only just fits, past a building's corner, would hold it there)
        routed = np.flatnonzero(self.routed & ~self._on_way)
        self.direct[routed] = False
        tried = routed[self._aligned[routed]]
        self.direct[tried] = ~self._way(tried, positions)[0]
        self._walk_on(positions)

    def _walk_on(self, positions) -> None:
        """Agents on a way head for the waypoint after theirs once it is in sight; one that has lost
        sight of the waypoint it heads for gets a new way from where it stands."""
        walking = np.flatnonzero(self.routed & self._on_way)
        if not len(walking):
            return
        lost = []
        for y in np.unique(self.goals[walking, 1]):
            at = walking[self.goals[walking, 1] == y]
            clearance = self._clearance(float(y))
            fits, skip = self.radius[at] - self.grid.cell, self.radius[at] / self.grid.cell
            here = np.column_stack(self.grid.locate(positions[at][:, [0, 2]]))
            # on to the next waypoint once it is in sight along a line as clear as the way asks or
            # as this one is (the middle of a door)
            aim = self._way_points[self._aim[at]]
            more = np.flatnonzero(self._aim[at] < self._last[at])
            on = np.zeros(len(at), bool)
            if len(more):
                keys = self._route_keys(at[more])
                as_clear = np.minimum(keys[:, 3] + _comfort(keys[:, 3], keys[:, 4], self.grid.cell), clearance[self.grid.nearest(np.insert(aim[more], 1, y, axis=1))])
                ahead = np.column_stack(self.grid.locate(self._way_points[self._aim[at[more]] + 1]))
                on[more] = ways.all_in_sight(clearance, here[more], ahead, as_clear - self.grid.cell, skip[more])
            # one at its waypoint (within the radius) that cannot see the next, or that has lost
            # sight of its waypoint, is searched a way afresh from where it stands
            stuck = ~on & (self._aim[at] < self._last[at]) & (np.hypot(*(aim - positions[at][:, [0, 2]]).T) < self.radius[at])
            self._aim[at[on]] += 1
            aimed = np.column_stack(self.grid.locate(self._way_points[self._aim[at]]))
            lost.append(at[stuck | ~ways.all_in_sight(clearance, here, aimed, fits, skip)])
        self._give_ways(np.concatenate(lost), positions)

    def retarget(self, agents, positions) -> None:
        """Route `agents` afresh from `positions`: their goals have changed."""
        self.routed[agents] = self._local[agents] = self.direct[agents] = self.unreachable[agents] = self._on_way[agents] = False
        self._checked_at[agents] = np.nan
        self._count_sharing()
        walkers = agents[self.ground[agents]]
        self.route(self.blocked(walkers, positions), positions)

    def travel_time(self, goal, radius: float, reach: float, points) -> np.ndarray:
        """(P,) the time to walk at unit speed from each of `points` (P, 3) to `goal` round the static
        obstacles (the route's length, longer where it runs close to them) for a body of `radius`
        and sensor `reach`; +inf where no way leads (at the nearest cell; one field per goal)."""
        key = (*np.round(goal, 6), float(radius), float(reach))
        if key not in self._times:
            gx, gy, gz = key[:3]
            time = _Field.march(self.grid, self._clearance(gy), np.array([gx, gz]), radius, reach)
            self._times[key] = np.ma.filled(time.astype(float), np.inf)
        return self._times[key][self.grid.nearest(points)]

    def _clearance(self, y: float) -> np.ndarray:
        """The clearance of the whole grid's cells at height `y`."""
        if y not in self._clearances:
            self._clearances[y] = self.grid.distances(self.static_surface, y, self._limit(self.grid))
        return self._clearances[y]

    def _cost(self, y: float, radius: float, reach: float) -> np.ndarray:
        """The time to cross each cell of the whole grid at height `y`, for a body of `radius` and
        sensor `reach` (inf where it does not fit)."""
        key = (y, radius, reach)
        if key not in self._costs:
            free, speed = _walking(self.grid, self._clearance(y), radius, reach)
            self._costs[key] = np.where(free, 1.0 / speed, np.inf)
        return self._costs[key]

    def _give_ways(self, agents, positions) -> None:
        """A way of its own to each of `agents` from `positions` (`ways`); none leads: unreachable."""
        if not len(agents):
            return
        grid, cols = self.grid, self.grid.shape[1]
        if self._scratch is None:
            size = grid.shape[0] * cols
            self._scratch = [np.zeros(size), np.zeros(size, np.int64), np.zeros(size, np.int64), 0]
        start_r, start_c = grid.nearest(positions[agents])
        goal_r, goal_c = grid.nearest(self.goals[agents])
        g, parent, stamp, _ = self._scratch
        found, chunks = [], []
        for k, (a, (gx, gy, gz, radius, reach)) in enumerate(zip(agents, self._route_keys(agents))):
            self._scratch[3] += 1
            way = ways.cheapest(self._cost(gy, radius, reach), start_r[k] * cols + start_c[k], goal_r[k] * cols + goal_c[k], g, parent, stamp, self._scratch[3])
            self.unreachable[a] = not len(way)
            if not len(way):
                self.routed[a] = self._on_way[a] = False
                continue
            want = radius + _comfort(radius, reach, grid.cell)
            clearance = self._clearance(gy)
            way = ways.centred(way, clearance, want, radius - grid.cell, math.ceil(want / grid.cell))
            kept = way[ways.pulled(way, clearance, want, grid.cell)] if len(way) > 1 else way
            points = np.column_stack([grid.x0 + (kept % cols) * grid.cell, grid.z0 + (kept // cols) * grid.cell])
            points[-1] = gx, gz
            found.append(a)
            chunks.append(points)
        if not found:
            return
        found = np.array(found)
        lengths = np.array([len(c) for c in chunks])
        self._aim[found] = len(self._way_points) + np.cumsum(lengths) - lengths
        self._last[found] = self._aim[found] + lengths - 1
        self._way_points = np.vstack([self._way_points, *chunks])
        for a in found:
            self._join(a, -1)
        self._on_way[found] = True

    def forget(self, agents) -> None:
        """Route `agents` no more: they have left the world."""
        self.ground[agents] = False
        self.routed[agents] = self._local[agents] = self.direct[agents] = self._on_way[agents] = False

    def blocked(self, agents, positions) -> np.ndarray:
        """Those of `agents` whose straight way from `positions` to the goal meets a static obstacle."""
        agents = np.asarray(agents, int)
        radius = self.radius[agents]
        nearest, _, _ = _clearances(self.static_surface, positions[agents], self.goals[agents], radius, 3 * float(radius.max(initial=0.0)))
        return agents[nearest < radius - RESTING]

    def _way(self, agents, positions, ahead=None):
        """Whether the straight way of each of `agents` to its goal (or its first `ahead` metres) is
        blocked (comes within the body's radius of a static obstacle), and the clearance where the
        agent stands (+inf where not measured). A way found clear with room to spare is measured again only
        once its agent has strayed farther than the room from it (every point of the new way then
        lies within the stray of a point of the old) or, for a way ahead, walked on past the sensor
        range beyond what was measured. A whole way found blocked stays blocked while its agent
        moves less than the blocking sample's depth inside the body's reach: the new way's point at
        the same share of the way lies no farther from it than the move."""
        blocked, here = np.zeros(len(agents), bool), np.full(len(agents), np.inf)
        p, start, goal = positions[agents], self._checked_at[agents], self.goals[agents]
        way = goal - start
        along = np.clip(np.einsum("ij,ij->i", p - start, way) / np.maximum(np.einsum("ij,ij->i", way, way), 1e-12), 0.0, 1.0)
        stray = np.linalg.norm(p - start - along[:, None] * way, axis=1)
        still = np.linalg.norm(p - start, axis=1) < self._blocked_for[agents]
        blocked[still] = True
        due = ~((stray < self._room[agents]) & (along * np.linalg.norm(way, axis=1) <= self._beyond[agents])) & ~still
        due = np.flatnonzero(due)
        limit = float(np.maximum(self.sensor + 1.25 * self.radius, 3 * self.radius).max())
        probed = self._probe(agents[due], positions, ahead, limit)  # found blocked where it was before: nothing more to measure
        blocked[due[probed[0]]], here[due[probed[0]]] = True, probed[1]
        due = np.delete(due, probed[0])
        a = agents[due]
        if len(a):
            starts, ends, radius = positions[a], self.goals[a], self.radius[a]
            beyond = np.full(len(a), np.inf)
            if ahead is None:
                nearest, here[due], where = _clearances(self.static_surface, starts, ends, radius, limit)
                measured = nearest
            else:  # the way ahead decides; the sensor range past it gives the room to walk on
                beyond = self.sensor[a]
                way = ends - starts
                length = np.maximum(np.linalg.norm(way, axis=1), 1e-12)
                middle = starts + way * np.minimum(1.0, ahead[a] / length)[:, None]
                end = starts + way * np.minimum(1.0, (ahead[a] + beyond) / length)[:, None]
                both, at, where = _clearances(self.static_surface, np.vstack([starts, middle]), np.vstack([middle, end]), np.tile(radius, 2), limit)
                nearest, measured, here[due], where = both[: len(a)], np.minimum(both[: len(a)], both[len(a) :]), at[: len(a)], where[: len(a)]
            blocked[due] = nearest < radius - RESTING
            self._blocked_at[a] = np.where(blocked[due], where, np.nan)
            self._measured(a, starts, measured, nearest, beyond, ahead is None, limit)
        return blocked, here

    def _measured(self, a, starts, measured, nearest, beyond, whole, limit) -> None:
        """Remember for agents `a` where their ways were measured and what that lets them do unmeasured."""
        radius = self.radius[a]
        # no point of what was measured is nearer than `measured - r/4`: straying less than this keeps the way clear
        self._checked_at[a], self._room[a], self._beyond[a] = starts, np.minimum(measured, limit) - 1.25 * radius, beyond
        self._blocked_for[a] = np.maximum(radius - nearest, 0.0) if whole else 0.0

    def _probe(self, agents, positions, ahead, limit):
        """Of `agents`, those whose way was last found blocked and still is where it was (as far
        along the way, within the way ahead that decides), measured at that one point instead of
        all along the way: (their indices into `agents`, the clearance where each stands)."""
        at = self._blocked_at[agents]
        if ahead is not None:
            at = np.where(at <= ahead[agents], at, np.nan)
        k = np.flatnonzero(np.isfinite(at))
        if not len(k):
            return k, np.empty(0)
        a = agents[k]
        p = positions[a]
        way = self.goals[a] - p
        length = np.maximum(np.linalg.norm(way, axis=1), 1e-12)
        point = p + way * np.minimum(1.0, at[k] / length)[:, None]
        d = _measured(self.static_surface, np.vstack([point, p]), limit)
        nearest, here = d[: len(a)], d[len(a) :]
        still = nearest < self.radius[a] - RESTING
        a = a[still]
        self._measured(a, p[still], nearest[still], nearest[still], np.where(ahead is None, np.inf, self.sensor[a]), ahead is None, limit)
        return k[still], here[still]

    def route(self, agents, positions, local=False) -> None:
        """Give each of `agents` the field of its (goal, radius, height, sensor) over the whole grid;
        or, `local`, a field of its own over the neighbourhood of its way at a coarser cell (a few
        thousand cells, where the whole grid may hold hundreds of thousands), falling back to the
        whole grid where that does not lead it to its goal. Agents whose goal fewer than FIELD_SHARE
        share get a way of their own instead."""
        agents = np.asarray(agents, int)
        shared = self._sharing[agents] >= FIELD_SHARE
        self._give_ways(agents[~shared], positions)
        for a, key in zip(agents[shared], map(tuple, self._route_keys(agents[shared]))):
            if local:
                field = self._local_field(a, positions[a], key)
                if field.reaches(positions[a : a + 1])[0]:
                    self._join(a, self._fields.add(field))
                    self._local[a] = True
                    continue
            if key not in self._shared:
                gx, gy, gz, r, reach = key
                self._shared[key] = self._fields.add(_Field.solve(self.grid, self._clearance(gy), np.array([gx, gz]), r, reach))
            reaches = bool(self._fields.fields[self._shared[key]].reaches(positions[a : a + 1])[0])
            self.unreachable[a] = not reaches
            if reaches:
                self._join(a, self._shared[key])

    def _local_field(self, a, position, key) -> _Field:
        gx, gy, gz, r, reach = key
        grid = _Grid.around(np.array([position, self.goals[a]]), None, LOCAL_MARGIN * reach + r, r, self.world_bounds, min(LOCAL_CELL * r, self.grid.cell))
        return _Field.solve(grid, grid.distances(self.static_surface, gy, self._limit(grid)), np.array([gx, gz]), r, reach)

    def _limit(self, grid) -> float:
        """How far the clearance matters: the speed depends on it up to the sensor range (or a cell past the body)."""
        return max(float(self.sensor.max()), float(self.radius.max()) + grid.cell)

    def _join(self, a, field: int) -> None:
        self._field_of[a], self._on_way[a] = field, False
        self.routed[a], self._room[a], self._blocked_for[a] = True, 0.0, 0.0  # a routed agent's way is the whole way to the goal

    def directions(self, positions, straight) -> np.ndarray:
        """`straight` (N, 3) unit directions to the goals, with the routed agents' replaced by -∇T."""
        out = straight.copy()
        index = np.flatnonzero(self.routed & ~self.direct & ~self._on_way)
        if len(index):
            out[index] = self._fields.direction(self._field_of[index], positions[index], straight[index])
        walking = np.flatnonzero(self.routed & ~self.direct & self._on_way)
        if len(walking):
            toward = self._way_points[self._aim[walking]] - positions[walking][:, [0, 2]]
            length = np.hypot(toward[:, 0], toward[:, 1])
            there = length > 1e-9
            out[walking[there]] = np.column_stack([toward[there, 0] / length[there], np.zeros(there.sum()), toward[there, 1] / length[there]])
        self._aligned = np.einsum("ij,ij->i", out, straight) >= ALIGNED
        return out


def unreachable_agents(scenario) -> list[str]:
    """Names of the agents that no way leads to their goal (for `vrmlgen check`)."""
    from .engine import Simulation

    sim = Simulation(scenario)
    return [] if sim.navigation is None else [a.name for a, u in zip(scenario.agents, sim.navigation.unreachable) if u]


def _clearances(static_surface, starts, goals, radius, limit):
    """The smallest clearance along each straight way from start to goal, as far as it decides
    whether the way keeps the body's radius from every static obstacle, the clearance at the
    start, and how far along the way (m) the nearest sample lies; +inf beyond `limit` (which must
    exceed 3r for stretches to be skipped). The way is sampled at most r/2 apart (no point of the
    way is more than r/4 nearer than the value given), every `COARSE`-th sample first: a stretch
    between two of those that no obstacle can come within r of (the samples' clearance less half
    the stretch) is not sampled further."""
    nearest, here = np.full(len(starts), np.inf), np.full(len(starts), np.inf)
    sampled, where = np.full(len(starts), np.inf), np.full(len(starts), np.nan)  # the nearest sample's clearance and distance along
    length = np.linalg.norm(goals - starts, axis=1)
    intervals = np.maximum(np.ceil(length / (radius / 2)).astype(int), 1)  # fine samples 0..intervals along each way
    stretches = -(-intervals // COARSE)
    for ways in np.array_split(np.arange(len(starts)), max(1, int(stretches.sum()) // CHUNK + 1)):
        if not len(ways):
            continue
        # the coarse samples: fine samples 0, COARSE, 2·COARSE, ... and the last
        owner = np.repeat(ways, stretches[ways] + 1)
        first = np.concatenate([[0], np.cumsum(stretches[ways] + 1)[:-1]]).astype(int)
        k = np.arange(len(owner)) - np.repeat(first, stretches[ways] + 1)
        index = np.minimum(k * COARSE, intervals[owner])
        d = _measured(static_surface, _along(starts, goals, owner, index / intervals[owner]), limit)
        _nearest_sample(sampled, where, owner, d, index / intervals[owner] * length[owner])
        np.minimum.at(nearest, owner, d)
        here[ways] = d[first]
        s = np.flatnonzero(owner[1:] == owner[:-1])  # the stretches between neighbouring coarse samples
        span = (index[s + 1] - index[s]) * length[owner[s]] / intervals[owner[s]]
        known = np.minimum(d, limit)  # beyond the limit, the clearance is only known to exceed it
        bound = np.minimum(known[s], known[s + 1]) - span / 2
        sure = bound > radius[owner[s]]
        np.minimum.at(nearest, owner[s[sure]], bound[sure] + radius[owner[s[sure]]] / 4)
        doubt = s[~sure]
        inner = index[doubt + 1] - index[doubt] - 1  # fine samples inside each doubtful stretch
        fine_owner = np.repeat(owner[doubt], inner)
        fine_index = np.repeat(index[doubt], inner) + 1 + np.arange(inner.sum()) - np.repeat(np.cumsum(inner) - inner, inner)
        d = _measured(static_surface, _along(starts, goals, fine_owner, fine_index / intervals[fine_owner]), limit)
        _nearest_sample(sampled, where, fine_owner, d, fine_index / intervals[fine_owner] * length[fine_owner])
        np.minimum.at(nearest, fine_owner, d)
    return nearest, here, where


def _nearest_sample(sampled, where, owner, d, along) -> None:
    """Keep in `sampled` and `where` (per way) the smallest of the clearances `d` of samples of the
    ways `owner`, and how far along its way it lies."""
    if not len(owner):
        return
    order = np.lexsort((d, owner))
    first = order[np.flatnonzero(np.diff(owner[order], prepend=-1))]  # each way's nearest sample
    ways = owner[first]
    better = d[first] < sampled[ways]
    sampled[ways[better]], where[ways[better]] = d[first][better], along[first][better]


def _along(starts, goals, ways, w) -> np.ndarray:
    return starts[ways] + w[:, None] * (goals - starts)[ways]


def _measured(static_surface, points, limit) -> np.ndarray:
    """`static_surface` of the points, CHUNK at a time."""
    return np.concatenate([static_surface(points[lo : lo + CHUNK], limit) for lo in range(0, len(points), CHUNK)] + [np.empty(0)])


class _Grid:
    """Cell centres over a rectangle of the ground (x along columns, z along rows)."""

    def __init__(self, x0: float, z0: float, cell: float, shape: tuple[int, int]):
        self.x0, self.z0, self.cell, self.shape = x0, z0, cell, shape

    @classmethod
    def around(cls, points, bounded_extent, margin, radius, world_bounds, cell=None) -> _Grid:
        """The rectangle round the points and the bounded obstacles, with `margin` beyond both (so
        that the way round the outermost obstacle is on the grid), within the world's bounds; cells
        of r/8 (or `cell`), larger where the rectangle would need more than MAX_CELLS."""
        lo, hi = points[:, [0, 2]].min(axis=0), points[:, [0, 2]].max(axis=0)
        if bounded_extent is not None:
            lo = np.minimum(lo, (bounded_extent[0], bounded_extent[2]))
            hi = np.maximum(hi, (bounded_extent[1], bounded_extent[3]))
        lo, hi = lo - margin, hi + margin
        if world_bounds is not None:
            lo = np.maximum(lo, (world_bounds[0] - radius, world_bounds[2] - radius))
            hi = np.minimum(hi, (world_bounds[1] + radius, world_bounds[3] + radius))
        size = hi - lo
        cell = max(radius / 8 if cell is None else cell, math.sqrt(size[0] * size[1] / MAX_CELLS))
        shape = (int(math.ceil(size[1] / cell)) + 1, int(math.ceil(size[0] / cell)) + 1)
        return cls(float(lo[0]), float(lo[1]), cell, shape)

    def points(self, y: float) -> np.ndarray:
        rows, cols = np.indices(self.shape)
        return np.stack([self.x0 + cols.ravel() * self.cell, np.full(rows.size, y), self.z0 + rows.ravel() * self.cell], axis=1)

    def distances(self, static_surface, y: float, limit: float) -> np.ndarray:
        return _measured(static_surface, self.points(y), limit).reshape(self.shape)

    def locate(self, xz):
        """Fractional (row, column) of ground points (P, 2)."""
        return (xz[:, 1] - self.z0) / self.cell, (xz[:, 0] - self.x0) / self.cell

    def nearest(self, points):
        """(rows, columns) of the cells nearest to `points` (P, 3), on the grid."""
        rows, cols = self.locate(points[:, [0, 2]])
        return np.clip(np.round(rows).astype(int), 0, self.shape[0] - 1), np.clip(np.round(cols).astype(int), 0, self.shape[1] - 1)


class _Field:
    """The travel time to one goal and its downhill direction."""

    def __init__(self, grid: _Grid, goal_xz: np.ndarray, time: np.ndarray, reached: np.ndarray):
        self.grid, self.goal = grid, goal_xz
        self.reached = reached
        filled, (r, c) = _filled(time, reached, grid.cell)
        gz, gx = (_walkable_slope(filled, reached, grid.cell, axis) for axis in (0, 1))
        if reached.any() and not reached.all():
            # off the walkable cells (a body pressed to a door post): back to the nearest walkable
            # cell and on along the way from there, never back into the room
            rows, cols = np.indices(reached.shape)
            toward = np.stack([r - rows, c - cols]).astype(float)
            toward /= np.maximum(np.hypot(*toward), 1e-12)
            on_z, on_x = gz[r, c], gx[r, c]
            on = np.maximum(np.hypot(on_z, on_x), 1e-12)
            gz = np.where(reached, gz, on_z / on - toward[0])
            gx = np.where(reached, gx, on_x / on - toward[1])
        self.gx, self.gz = gx.astype(np.float32), gz.astype(np.float32)

    @classmethod
    def solve(cls, grid: _Grid, clearance: np.ndarray, goal_xz, radius: float, reach: float) -> _Field:
        time = cls.march(grid, clearance, goal_xz, radius, reach)
        return cls(grid, goal_xz, time, ~np.ma.getmaskarray(time))

    @staticmethod
    def march(grid: _Grid, clearance: np.ndarray, goal_xz, radius: float, reach: float) -> np.ma.MaskedArray:
        """The travel time to the goal over the grid by fast marching, masked where no way leads."""
        import skfmm

        free, speed = _walking(grid, clearance, radius, reach)
        rows, cols = grid.locate(goal_xz[None])
        phi = np.ones(grid.shape)
        phi[min(max(int(round(rows[0])), 0), grid.shape[0] - 1), min(max(int(round(cols[0])), 0), grid.shape[1] - 1)] = -1.0
        try:
            time = skfmm.travel_time(np.ma.MaskedArray(phi, ~free), speed, dx=grid.cell)
        except ValueError:  # nothing to march from (the goal cell is walled in)
            time = np.ma.masked_all(grid.shape)
        return time

    def reaches(self, points) -> np.ndarray:
        return self.reached[self.grid.nearest(points)]


class _Fields:
    """Every field's downhill gradient in flat buffers, so that all routed agents are looked up at
    once whatever field each follows."""

    def __init__(self):
        self.fields: list[_Field] = []
        self._gx, self._gz, self._used = np.empty(0, np.float32), np.empty(0, np.float32), 0
        self._layout: list[tuple] = []  # per field: offset, rows, columns, x0, z0, cell, goal x, goal z
        self._table = None

    def add(self, field: _Field) -> int:
        """Store a field; its number."""
        size = field.gx.size
        if self._used + size > len(self._gx):  # grow by doubling: each gradient is copied O(1) times
            capacity = max(self._used + size, 2 * len(self._gx))
            self._gx, self._gz = (np.concatenate([b[: self._used], np.empty(capacity - self._used, np.float32)]) for b in (self._gx, self._gz))
        self._gx[self._used : self._used + size], self._gz[self._used : self._used + size] = field.gx.ravel(), field.gz.ravel()
        grid = field.grid
        self._layout.append((self._used, *grid.shape, grid.x0, grid.z0, grid.cell, *field.goal))
        self._used += size
        self.fields.append(field)
        self._table = None
        return len(self.fields) - 1

    def _layout_table(self) -> np.ndarray:
        """(8, F) the fields' layouts as columns: offset, rows, columns, x0, z0, cell, goal x, goal z."""
        if self._table is None:
            self._table = np.ascontiguousarray(np.array(self._layout, float).reshape(-1, 8).T)
        return self._table

    def covers(self, which, positions) -> np.ndarray:
        """Whether each position lies on its field's grid, a cell in from the edges."""
        _, rows, cols, x0, z0, cell, _, _ = self._layout_table()[:, which]
        r, c = (positions[:, 2] - z0) / cell, (positions[:, 0] - x0) / cell
        return (r >= 1) & (r <= rows - 2) & (c >= 1) & (c <= cols - 2)

    def direction(self, which, positions, straight) -> np.ndarray:
        """Unit horizontal -∇T of field `which[k]` at `positions[k]` (bilinear); straight within two
        cells of the goal (`kernels.field_direction`)."""
        out = np.array(straight, float)
        kernels.field_direction(self._layout_table(), np.asarray(which, np.int64), self._gx, self._gz, np.ascontiguousarray(positions, float), out)
        return out


def _walking(grid, clearance, radius, reach):
    """Where a body of `radius` fits on the grid (within a cell of it: narrow gaps stay open), and
    how fast (share of full speed) it walks there: slower near walls, so that routes keep to the
    middle, full speed from `_comfort` past the body on."""
    comfort = _comfort(radius, reach, grid.cell)
    speed = SLOWEST + (1 - SLOWEST) * np.sqrt(np.clip((clearance - radius) / comfort, 0.0, 1.0))
    return clearance >= radius - grid.cell, speed


def _comfort(radius, reach, cell):
    """How far past its body a body of `radius` and sensor `reach` walks at full speed: halfway to the sensor range (at least a cell)."""
    return np.maximum((reach - radius) / 2, cell)


def _filled(time, reached, cell):
    """Travel times with the cells the march did not reach (walls, enclosures) set uphill of their
    nearest reached cell, so that -∇T next to a wall points away from it; and that nearest reached
    cell's (row, column) for every cell."""
    from scipy import ndimage

    values = np.ma.getdata(time).astype(float)
    if reached.all() or not reached.any():
        return np.where(reached, values, 0.0), np.indices(reached.shape)
    depth, (r, c) = ndimage.distance_transform_edt(~reached, return_indices=True)
    return np.where(reached, values, values[r, c] + depth * cell), (r, c)


def _walkable_slope(values, reached, cell, axis) -> np.ndarray:
    """dT/d(axis) from the differences between reached neighbours only (one-sided beside a wall, so
    the filled-in values of the walls do not bend the way next to them), from all neighbours where
    no reached pair is to hand."""
    ahead = np.diff(values, axis=axis) / cell  # between k and k + 1
    both = np.logical_and(np.take(reached, range(reached.shape[axis] - 1), axis=axis), np.take(reached, range(1, reached.shape[axis]), axis=axis))
    pad = [(0, 0), (0, 0)]
    pad[axis] = (1, 0)
    before, before_ok = np.pad(ahead, pad, mode="edge"), np.pad(both, pad)
    pad[axis] = (0, 1)
    after, after_ok = np.pad(ahead, pad, mode="edge"), np.pad(both, pad)
    count = before_ok.astype(int) + after_ok
    walkable = (np.where(before_ok, before, 0.0) + np.where(after_ok, after, 0.0)) / np.maximum(count, 1)
    return np.where(count > 0, walkable, np.gradient(values, cell, axis=axis))
