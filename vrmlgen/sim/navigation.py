"""Navigation: the way round static obstacles, as a travel-time field over the ground.

Eq. 6 only sees what is near, so a pure potential field stops in front of a U-shaped wall or a room
whose door faces away from the goal. For the ground agents whose straight way to the goal is blocked
by a static obstacle (at the start, or later, once the field has pushed them off a clear line), one
field per (goal, radius, height) gives the time T(x, z) to walk to the goal,
computed once by fast marching (scikit-fmm) on a grid of the ground. Walking is slower where the
clearance is small, so routes keep to the middle of doors and corridors. The attraction follows -∇T;
eq. 6 still does the avoiding and the engine's no-overlap step has the last word. A start that the
field does not reach has no way to its goal (enclosed, or behind a gap narrower than the body).
"""

from __future__ import annotations

import math

import numpy as np

MAX_CELLS = 250_000  # per field: the cell grows for large grounds
SLOWEST = 0.1  # walking speed (share) where the clearance is nil; full speed halfway to the sensor range
CHUNK = 8192  # grid points per distance query (bounds the (points, obstacles, 3) arrays)


class Navigation:
    """Routes for the ground agents whose straight way is blocked: `route(agents, positions)` gives
    them one (checked at the start and again whenever an agent near a wall finds its way blocked),
    `directions(positions, straight)` applies them."""

    def __init__(self, static_surface, bounded_extent, starts, goals, radius, sensor, ground, world_bounds=None):
        """`static_surface(points) -> (P,)` is the distance to the nearest static obstacle's surface;
        `bounded_extent` the (xmin, xmax, zmin, zmax) of the bounded static obstacles (or None)."""
        self.static_surface, self.goals, self.radius, self.sensor = static_surface, goals, radius, sensor
        self.ground = ground
        walkers = np.flatnonzero(ground)
        self.grid = _Grid.around(np.vstack([starts[walkers], goals[walkers]]), bounded_extent, float(sensor[walkers].max()) + 1.0,
                                 float(radius[walkers].min()), world_bounds)
        self._clearances: dict[float, np.ndarray] = {}
        self._fields: dict[tuple, _Field] = {}
        self._members: dict[tuple, list[int]] = {}
        self.routed = np.zeros(len(starts), bool)  # (N,) has a field
        self.unreachable = np.zeros(len(starts), bool)  # (N,) the field does not reach where it stands
        self.direct = np.zeros(len(starts), bool)  # (N,) routed, but the straight way is clear now
        self.route(self.blocked(walkers, starts), starts)

    def refresh(self, positions) -> None:
        """Route the agents within their sensor range of a wall whose straight way has become
        blocked; let the routed ones whose straight way is clear again walk it (the field is coarser
        than the exact repulsion that centres them in a door)."""
        fresh = np.flatnonzero(self.ground & ~self.routed & ~self.unreachable)
        if len(fresh):
            fresh = fresh[self.static_surface(positions[fresh]) <= self.sensor[fresh]]
            self.route(self.blocked(fresh, positions), positions)
        routed = np.flatnonzero(self.routed)
        self.direct[routed] = True
        self.direct[self.blocked(routed, positions)] = False

    def blocked(self, agents, positions) -> np.ndarray:
        """Those of `agents` whose straight way from `positions` to the goal meets a static obstacle."""
        agents = np.asarray(agents, int)
        if not len(agents):
            return agents
        return agents[_blocked_straight(self.static_surface, positions[agents], self.goals[agents], self.radius[agents])]

    def route(self, agents, positions) -> None:
        """Give each of `agents` the field of its (goal, radius, height, sensor)."""
        for a in agents:
            key = (*np.round(self.goals[a], 6), float(self.radius[a]), float(self.sensor[a]))
            if key not in self._fields:
                gx, gy, gz, r, reach = key
                if gy not in self._clearances:
                    self._clearances[gy] = self.grid.distances(self.static_surface, gy)
                self._fields[key] = _Field.solve(self.grid, self._clearances[gy], np.array([gx, gz]), r, reach)
                self._members[key] = []
            reaches = bool(self._fields[key].reaches(positions[a : a + 1])[0])
            self.unreachable[a], self.routed[a] = not reaches, reaches
            if reaches:
                self._members[key].append(int(a))

    def directions(self, positions, straight) -> np.ndarray:
        """`straight` (N, 3) unit directions to the goals, with the routed agents' replaced by -∇T."""
        out = straight.copy()
        for key, members in self._members.items():
            index = np.array(members, int)
            index = index[~self.direct[index]]
            if len(index):
                out[index] = self._fields[key].direction(positions[index], straight[index])
        return out


def unreachable_agents(scenario) -> list[str]:
    """Names of the agents that no way leads to their goal (for `vrmlgen check`)."""
    from .engine import Simulation

    sim = Simulation(scenario)
    return [] if sim.navigation is None else [a.name for a, u in zip(scenario.agents, sim.navigation.unreachable) if u]


def _blocked_straight(static_surface, starts, goals, radius) -> np.ndarray:
    """Whether a body of `radius` moving straight from start to goal would meet a static obstacle:
    samples at most r/2 apart, so a crossed surface lies within r/4 of one."""
    length = np.linalg.norm(goals - starts, axis=1)
    counts = np.maximum(np.ceil(length / (radius / 2)).astype(int), 1) + 1
    owner = np.repeat(np.arange(len(starts)), counts)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    w = (np.arange(counts.sum()) - first[owner]) / np.maximum(counts[owner] - 1, 1)
    points = starts[owner] + w[:, None] * (goals - starts)[owner]
    hit = np.zeros(len(starts), bool)
    for lo in range(0, len(points), CHUNK):
        rows = slice(lo, lo + CHUNK)
        near = static_surface(points[rows]) < radius[owner[rows]]
        hit[owner[rows][near]] = True
    return hit


class _Grid:
    """Cell centres over a rectangle of the ground (x along columns, z along rows)."""

    def __init__(self, x0: float, z0: float, cell: float, shape: tuple[int, int]):
        self.x0, self.z0, self.cell, self.shape = x0, z0, cell, shape

    @classmethod
    def around(cls, points, bounded_extent, margin, radius, world_bounds) -> _Grid:
        """The rectangle round the points and the bounded obstacles, with `margin` beyond both (so
        that the way round the outermost obstacle is on the grid), within the world's bounds."""
        lo, hi = points[:, [0, 2]].min(axis=0), points[:, [0, 2]].max(axis=0)
        if bounded_extent is not None:
            lo = np.minimum(lo, (bounded_extent[0], bounded_extent[2]))
            hi = np.maximum(hi, (bounded_extent[1], bounded_extent[3]))
        lo, hi = lo - margin, hi + margin
        if world_bounds is not None:
            lo = np.maximum(lo, (world_bounds[0] - radius, world_bounds[2] - radius))
            hi = np.minimum(hi, (world_bounds[1] + radius, world_bounds[3] + radius))
        size = hi - lo
        cell = max(radius / 8, math.sqrt(size[0] * size[1] / MAX_CELLS))
        shape = (int(math.ceil(size[1] / cell)) + 1, int(math.ceil(size[0] / cell)) + 1)
        return cls(float(lo[0]), float(lo[1]), cell, shape)

    def points(self, y: float) -> np.ndarray:
        rows, cols = np.indices(self.shape)
        return np.stack([self.x0 + cols.ravel() * self.cell, np.full(rows.size, y), self.z0 + rows.ravel() * self.cell], axis=1)

    def distances(self, static_surface, y: float) -> np.ndarray:
        points = self.points(y)
        return np.concatenate([static_surface(points[lo : lo + CHUNK]) for lo in range(0, len(points), CHUNK)]).reshape(self.shape)

    def locate(self, xz):
        """Fractional (row, column) of ground points (P, 2)."""
        return (xz[:, 1] - self.z0) / self.cell, (xz[:, 0] - self.x0) / self.cell


class _Field:
    """The travel time to one goal and its downhill direction."""

    def __init__(self, grid: _Grid, goal_xz: np.ndarray, time: np.ndarray, reached: np.ndarray):
        self.grid, self.goal = grid, goal_xz
        self.reached = reached
        gz, gx = np.gradient(time, grid.cell)
        self.gx, self.gz = gx.astype(np.float32), gz.astype(np.float32)

    @classmethod
    def solve(cls, grid: _Grid, clearance: np.ndarray, goal_xz, radius: float, reach: float) -> _Field:
        import skfmm

        free = clearance >= radius - grid.cell  # within a cell of the body's reach: narrow gaps stay open
        comfort = max((reach - radius) / 2, grid.cell)
        speed = SLOWEST + (1 - SLOWEST) * np.sqrt(np.clip((clearance - radius) / comfort, 0.0, 1.0))  # steep at the walls: routes keep to the middle
        rows, cols = grid.locate(goal_xz[None])
        phi = np.ones(grid.shape)
        phi[min(max(int(round(rows[0])), 0), grid.shape[0] - 1), min(max(int(round(cols[0])), 0), grid.shape[1] - 1)] = -1.0
        try:
            time = skfmm.travel_time(np.ma.MaskedArray(phi, ~free), speed, dx=grid.cell)
        except ValueError:  # nothing to march from (the goal cell is walled in)
            time = np.ma.masked_all(grid.shape)
        reached = ~np.ma.getmaskarray(time)
        return cls(grid, goal_xz, _filled(time, reached, grid.cell), reached)

    def reaches(self, points) -> np.ndarray:
        rows, cols = self.grid.locate(points[:, [0, 2]])
        r = np.clip(np.round(rows).astype(int), 0, self.grid.shape[0] - 1)
        c = np.clip(np.round(cols).astype(int), 0, self.grid.shape[1] - 1)
        return self.reached[r, c]

    def direction(self, positions, straight) -> np.ndarray:
        """Unit horizontal -∇T at the positions (bilinear); straight within two cells of the goal."""
        rows, cols = self.grid.locate(positions[:, [0, 2]])
        gx, gz = _bilinear(self.gx, rows, cols), _bilinear(self.gz, rows, cols)
        norm = np.hypot(gx, gz)
        near_goal = np.hypot(*(positions[:, [0, 2]] - self.goal).T) < 2 * self.grid.cell
        use = (norm > 1e-9) & ~near_goal
        out = straight.copy()
        out[use] = np.stack([-gx[use] / norm[use], np.zeros(use.sum()), -gz[use] / norm[use]], axis=1)
        return out


def _filled(time, reached, cell) -> np.ndarray:
    """Travel times with the cells the march did not reach (walls, enclosures) set uphill of their
    nearest reached cell, so that -∇T next to a wall points away from it."""
    from scipy import ndimage

    values = np.ma.getdata(time).astype(float)
    if reached.all() or not reached.any():
        return np.where(reached, values, 0.0)
    depth, (r, c) = ndimage.distance_transform_edt(~reached, return_indices=True)
    return np.where(reached, values, values[r, c] + depth * cell)


def _bilinear(grid, rows, cols) -> np.ndarray:
    r0 = np.clip(np.floor(rows).astype(int), 0, grid.shape[0] - 2)
    c0 = np.clip(np.floor(cols).astype(int), 0, grid.shape[1] - 2)
    fr, fc = np.clip(rows - r0, 0.0, 1.0), np.clip(cols - c0, 0.0, 1.0)
    top = grid[r0, c0] * (1 - fc) + grid[r0, c0 + 1] * fc
    bottom = grid[r0 + 1, c0] * (1 - fc) + grid[r0 + 1, c0 + 1] * fc
    return top * (1 - fr) + bottom * fr
