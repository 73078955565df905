"""Expand `[[groups]]` into agents: each person's radius and speed drawn, the bodies placed in the
group's area on a jittered hexagonal lattice, apart from each other, from the obstacles and from
the agents placed before, and named `<group>-0001`, `<group>-0002`, ...

A lattice of spacing `s` at least `2r + 2·tol` (r: the largest radius drawn) holds bodies that
cannot overlap however each moves within `(s - 2r - 2·tol) / 2` of its site; the spacing starts
where the area's sites would number the count and shrinks until enough sites are free.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ScenarioError
from .model import DRAWN, Agent, Area, Group, Scenario, Spread

ROW = math.sqrt(3) / 2  # the rows of a hexagonal lattice of spacing s lie ROW·s apart
SLACK = 0.97  # each try's spacing a little below the estimate, so that the boundary's losses are made up
CIRCLE_SEGMENTS = 64  # per quarter circle: the polygon lies inside the circle
SHARED = tuple(name for name in Group.__dataclass_fields__ if name in Agent.__dataclass_fields__ and name not in ("name", *DRAWN))  # a person's defaults


def expand(scenario: Scenario) -> tuple[Agent, ...]:
    """The scenario's agents followed by every group's people, group by group in file order."""
    if not scenario.groups:
        return scenario.agents
    from ..sim.obstacles import ObstacleSet

    obstacles = ObstacleSet(scenario.obstacles, scenario.field.obstacle_repulsion)
    agents = list(scenario.agents)
    for k, group in enumerate(scenario.groups):
        agents += people(group, k, scenario, obstacles, agents)
    return tuple(agents)


def apart(scenario: Scenario) -> None:
    """ScenarioError for a group's or a source's area that overlaps an earlier one's: each crowd
    stands in an area of its own (a mixed crowd is one group with spread radii and speeds)."""
    seen = []
    for kind, entries in (("group", scenario.groups), ("source", scenario.sources)):
        for k, crowd in enumerate(entries):
            where = f"{kind}s[{k}].area"
            area = ground_shape(crowd.area, where)
            if (other := overlapped(area, seen)) is not None:
                raise ScenarioError(f"{kind} '{crowd.name}': its area overlaps the area of {other} (each crowd stands in an area of its own)", field=where)
            seen.append((f"{kind} '{crowd.name}'", area))


def overlapped(area, earlier):
    """The first key of `earlier` ((key, shape) pairs) whose shape overlaps `area` by more than a touch, or None."""
    return next((key for key, shape in earlier if area.intersection(shape).area > 1e-9), None)


def people(group: Group, k: int, scenario: Scenario, obstacles, placed) -> list[Agent]:
    """The people of `groups[k]`, clear of `obstacles` and of the agents `placed` before."""
    where = f"groups[{k}]"
    rng = np.random.default_rng(group.seed)
    area = ground_shape(group.area, f"{where}.area")
    inside_bounds(area, scenario.world.bounds, f"{where}.area", f"group '{group.name}'")
    n = _count(group, area, where, scenario.field.contact_tolerance)
    radius, speed = draw(group.radius, rng, n), draw(group.max_speed, rng, n)
    xz = _place(area, group, n, float(radius.max()), rng, Blocked(obstacles, placed, group.y, scenario.field.contact_tolerance), where)
    digits = max(4, len(str(n)))
    defaults = {name: getattr(group, name) for name in SHARED}
    return [Agent(**defaults, name=f"{group.name}-{p + 1:0{digits}d}", start=(float(x), group.y, float(z)), radius=float(r), max_speed=float(v), group=k)
            for p, ((x, z), r, v) in enumerate(zip(xz, radius, speed))]


def ground_shape(area: Area, where: str):
    """The area as a shapely polygon on the ground (x, z); ScenarioError unless exactly one valid shape is given."""
    import shapely
    from shapely.geometry import Point, Polygon, box

    given = [key for key in ("rectangle", "center", "polygon", "node") if getattr(area, key) is not None]
    if len(given) != 1:
        raise ScenarioError(f"expected one of rectangle, center (with radius), polygon or node, got {', '.join(given) or 'none'}", field=where)
    if (area.center is None) != (area.radius is None):
        raise ScenarioError("a circle needs both center and radius", field=f"{where}.{'radius' if area.radius is None else 'center'}")
    if area.rectangle is not None:
        xmin, xmax, zmin, zmax = area.rectangle
        if not (xmin < xmax and zmin < zmax):
            raise ScenarioError(f"expected xmin < xmax and zmin < zmax, got {list(area.rectangle)}", field=f"{where}.rectangle")
        return box(xmin, zmin, xmax, zmax)
    if area.center is not None:
        return Point(area.center).buffer(area.radius, quad_segs=CIRCLE_SEGMENTS)
    if len(area.polygon) < 3:
        raise ScenarioError(f"expected at least three corners, got {len(area.polygon)}", field=f"{where}.polygon")
    polygon = Polygon(area.polygon)
    if not polygon.is_valid or polygon.area <= 0:
        raise ScenarioError(f"expected a polygon whose sides do not cross ({shapely.is_valid_reason(polygon)})", field=f"{where}.polygon")
    return polygon


def draw(spread: Spread, rng, n: int) -> np.ndarray:
    """`n` values of the distribution: fixed, uniform on [low, high], or normal truncated to [low,
    high] (by its inverse distribution function; the mean lies within the bounds, so no tail is far)."""
    if spread.mean is None:
        return rng.uniform(spread.low, spread.high, n)
    if spread.sd == 0 or spread.low == spread.high:
        return np.full(n, spread.mean)
    from scipy.special import ndtr, ndtri

    a, b = ndtr((np.array([spread.low, spread.high]) - spread.mean) / spread.sd)
    return np.clip(spread.mean + spread.sd * ndtri(rng.uniform(a, b, n)), spread.low, spread.high)


def inside_bounds(area, bounds, where: str, who: str) -> None:
    """ScenarioError (`who`: "group 'G01'") unless the area lies inside the world's bounds."""
    from shapely.geometry import box

    if bounds is not None and not box(bounds[0], bounds[2], bounds[1], bounds[3]).buffer(1e-9).contains(area):
        raise ScenarioError(f"{who}: expected an area inside world.bounds {list(bounds)}, got one reaching {[round(v, 3) for v in area.bounds]} (xmin, zmin, xmax, zmax)", field=where)


def _count(group: Group, area, where: str, tol: float) -> int:
    """The number of people: `count`, or `density` x area (at most the density bodies of the largest radius can pack)."""
    if (group.count is None) == (group.density is None):
        raise ScenarioError(f"group '{group.name}': expected either count or density", field=f"{where}.count")
    if group.count is not None:
        return group.count
    closest = 2 * (group.radius.high + tol)
    densest = 1 / (ROW * closest**2)
    if group.density > densest:
        raise ScenarioError(f"group '{group.name}': expected a density of at most {densest:.3g} persons/m² (bodies of radius up to {group.radius.high:g} m packed hexagonally), got {group.density:g}", field=f"{where}.density")
    n = round(group.density * area.area)
    if n < 1:
        raise ScenarioError(f"group '{group.name}': a density of {group.density:g} persons/m² puts nobody on {area.area:.3g} m²", field=f"{where}.density")
    return n


class Blocked:
    """Which candidate centres are too near an obstacle or an agent placed before, for a body of a given reach."""

    def __init__(self, obstacles, placed, y: float, tol: float):
        self.obstacles, self.y, self.tol = obstacles, y, tol
        self.centers = obstacles.centers(0.0) if len(obstacles) else None
        self.others = np.array([a.start for a in placed], float).reshape(-1, 3)
        self.other_radius = np.array([a.radius for a in placed])

    def __call__(self, xz: np.ndarray, reach: float) -> tuple[np.ndarray, np.ndarray]:
        """A mask of the blocked centres, and for each the obstacle that blocks it (-1: none, or an agent)."""
        from scipy.spatial import cKDTree

        points = np.column_stack([xz[:, 0], np.full(len(xz), self.y), xz[:, 1]])
        blocked, by = np.zeros(len(xz), bool), np.full(len(xz), -1)
        if self.centers is not None and len(xz):
            rows, which, d, _ = self.obstacles.within(points, self.centers, reach + self.tol)
            hit = d < reach + self.tol
            blocked[rows[hit]], by[rows[hit]] = True, which[hit]
        if len(self.others) and len(xz):
            pairs = cKDTree(points).sparse_distance_matrix(cKDTree(self.others), reach + self.tol * 2 + self.other_radius.max(), output_type="ndarray")
            near = pairs["v"] < reach + 2 * self.tol + self.other_radius[pairs["j"]]
            blocked[pairs["i"][near]] = True
        return blocked, by


def _place(area, group: Group, n: int, reach: float, rng, blocked: Blocked, where: str) -> np.ndarray:
    """`n` centres (n, 2) in the area, at least `2·(reach + tol)` apart and clear of what `blocked` tells."""
    closest = 2 * (reach + blocked.tol)
    spacing = max(closest, SLACK * math.sqrt(area.area / (n * ROW)))
    offset = rng.uniform(0, 1, 2)
    while True:  # each try's spacing at most SLACK times the last, down to the closest
        jitter = (spacing - closest) / 2
        sites = sites_in(area, spacing, offset, reach + jitter)
        stopped, by = blocked(sites, reach + jitter)
        free = sites[~stopped]
        if len(free) >= n or spacing == closest:
            break
        spacing = max(closest, spacing * SLACK * math.sqrt(max(len(free), 1) / n))
    if len(free) < n:
        raise _too_small(group, n, len(free), reach, len(sites), by, blocked.obstacles, where)
    chosen = free[np.sort(rng.choice(len(free), n, replace=False))]
    angle, distance = rng.uniform(0, 2 * np.pi, n), jitter * np.sqrt(rng.uniform(0, 1, n))
    return chosen + np.column_stack([np.cos(angle), np.sin(angle)]) * distance[:, None]


def sites_in(area, spacing: float, offset, inset: float) -> np.ndarray:
    """The sites (S, 2) of the `lattice` over the area's bounds that lie inside it, at least `inset`
    from its edge."""
    import shapely

    sites = lattice(area.bounds, spacing, offset)
    inside = shapely.contains_xy(area, sites[:, 0], sites[:, 1]) & (shapely.distance(area.boundary, shapely.points(sites)) >= inset)
    return sites[inside]


def lattice(bounds, spacing: float, offset) -> np.ndarray:
    """The sites of a hexagonal lattice (rows along x, every other row shifted by half a spacing)
    covering `bounds` (xmin, zmin, xmax, zmax), shifted by `offset` (fractions of a cell)."""
    xmin, zmin, xmax, zmax = bounds
    rows = np.arange(math.floor((zmax - zmin) / (ROW * spacing)) + 2)
    columns = np.arange(math.floor((xmax - xmin) / spacing) + 2)
    x = xmin + spacing * (columns[None, :] - 1 + offset[0] + 0.5 * (rows[:, None] % 2))
    z = zmin + ROW * spacing * (rows[:, None] - 1 + offset[1])
    x, z = np.broadcast_arrays(x, z)
    return np.column_stack([x.ravel(), z.ravel()])


def _too_small(group: Group, n: int, free: int, reach: float, inside: int, by: np.ndarray, obstacles, where: str) -> ScenarioError:
    """Why the area cannot hold the group: it lies inside an obstacle, or it holds fewer."""
    stopped = by[by >= 0]
    if inside and free == 0 and len(stopped) == inside:
        return ScenarioError(f"group '{group.name}': the area lies inside obstacle '{obstacles.names[np.bincount(stopped).argmax()]}': "
                             f"no body of radius {reach:g} m fits in it clear of obstacles", field=f"{where}.area")
    given = "count" if group.count else "density"
    return ScenarioError(f"group '{group.name}': only {free} of the {n} people fit in the area (bodies of radius up to {reach:g} m, apart, "
                         f"clear of obstacles and of the agents placed before): enlarge it or lower the {given}", field=f"{where}.{given}")
