"""The crowd scenes of `bench_crowds.py`, in plan coordinates shared by every peer.

A scene is drawn on the plan (x, y) in metres, as JuPedSim and PedPy draw it; vrmlgen's ground
is the x-z plane, and a plan point (x, y) is vrmlgen's (x, 0, -y), so a view from above shows
the plan as drawn.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class CrowdScene:
    """People in a walkable area, each leaving by one of the exits.

    `walkable` is a shapely Polygon (holes allowed): where people may walk. `starts` (N, 2) are plan
    positions, `radius` and `speed` (N,) each person's body radius (m) and desired speed (m/s).
    `exits` are shapely Polygons inside `walkable`; person k walks to `exits[exit_of[k]]` (by the
    shortest way round the walls) and leaves the simulation on reaching it. The walkable area goes
    on past each exit to `beyond[e]`, a point 20 m or more past it: the goal of a simulator whose
    people walk to a point rather than leave by an exit (they are counted out on reaching the exit
    all the same). `duration` and
    `time_step` in seconds. `lines` are named measurement lines ((x0, y0), (x1, y1)) whose
    crossings give flows; `width` is the bottleneck's width where there is one (m)."""

    name: str
    walkable: object
    starts: np.ndarray
    radius: np.ndarray
    speed: np.ndarray
    exits: list
    beyond: np.ndarray
    exit_of: np.ndarray
    duration: float
    time_step: float = 0.05
    lines: dict = field(default_factory=dict)
    width: float | None = None


RADIUS, SPEED = 0.2, 1.34  # the bottleneck experiments' bodies and Weidmann's free walking speed
WEIDMANN_SPEED, WEIDMANN_SPREAD, WEIDMANN_GAMMA, WEIDMANN_JAM = 1.34, 0.26, 1.913, 5.4


def weidmann(density):
    """Weidmann's fundamental diagram: walking speed (m/s) at a density (persons/m²)."""
    rho = np.asarray(density, float)
    return np.clip(WEIDMANN_SPEED * (1 - np.exp(-WEIDMANN_GAMMA * (1 / np.maximum(rho, 1e-9) - 1 / WEIDMANN_JAM))), 0.0, None)


def scatter(rng, n, box, spacing, taken=np.empty((0, 2))):
    """n points drawn uniformly in box (xmin, xmax, ymin, ymax), each at least `spacing` from the others."""
    points = list(taken)
    out = []
    for _ in range(200 * n):
        if len(out) == n:
            break
        p = rng.uniform((box[0], box[2]), (box[1], box[3]))
        if all((p[0] - q[0]) ** 2 + (p[1] - q[1]) ** 2 >= spacing**2 for q in points):
            points.append(p)
            out.append(p)
    if len(out) < n:
        raise ValueError(f"only {len(out)} of {n} people fit in {box}")
    return np.array(out)


def lattice(rng, density, box, spacing=2 * RADIUS + 0.01):
    """Points at `density` (per m²) on a hexagonal lattice over box (xmin, xmax, ymin, ymax), each
    moved at random by up to a quarter of the room the lattice leaves (and kept in the box), so that
    no two come closer than `spacing` (random placement cannot fill a plane past about half its area)."""
    side = np.sqrt(2 / (np.sqrt(3) * density))  # the hexagonal lattice of that density
    if side < spacing:
        raise ValueError(f"a density of {density}/m² leaves less than {spacing} m between centres")
    rows = np.arange(box[2], box[3] + 1e-9, side * np.sqrt(3) / 2)
    points = [(x, y) for k, y in enumerate(rows) for x in np.arange(box[0] + (k % 2) * side / 2, box[1] + 1e-9, side)]
    jitter = (side - spacing) / 2
    angle, length = rng.uniform(0, 2 * np.pi, len(points)), rng.uniform(0, jitter / 2, len(points))
    moved = np.array(points) + np.stack([np.cos(angle), np.sin(angle)], axis=1) * length[:, None]
    return np.clip(moved, (box[0], box[2]), (box[1], box[3]))


def _people(name, walkable, starts, exits, beyond, exit_of, duration, radius=RADIUS, speed=SPEED, **keys) -> CrowdScene:
    n = len(starts)
    return CrowdScene(name, walkable, np.asarray(starts, float), np.broadcast_to(np.asarray(radius, float), (n,)).copy(),
                      np.broadcast_to(np.asarray(speed, float), (n,)).copy(), exits, np.asarray(beyond, float), np.asarray(exit_of, int),
                      duration, **keys)


def bottleneck(width, n=100, seed=0, duration=120.0) -> CrowdScene:
    """The bottleneck of Seyfried et al. (2009) and Liddle et al. (2011) in the form the issue gives:
    n people in an 8 m x 8 m room leave it through a door `width` wide in its east wall (0.2 m
    deep), into an open area; the exit is 4 m past the door; flow is measured in the door."""
    from shapely.geometry import box

    walkable = box(-8, -4, 0, 4).union(box(-0.01, -width / 2, 0.21, width / 2)).union(box(0.2, -10, 30, 10))
    starts = scatter(np.random.default_rng(seed), n, (-7.7, -0.5, -3.7, 3.7), 2 * RADIUS + 0.05)
    return _people(f"bottleneck {width:.1f} m", walkable, starts, [box(4, -10, 5, 10)], [[28, 0]], np.zeros(n), duration,
                   lines={"door": ((0.1, -width / 2), (0.1, width / 2))}, width=width)


def corner(n=20, seed=0, duration=120.0) -> CrowdScene:
    """RiMEA test 6: n people spread over the first 6 m of a 2 m wide corridor walk 12 m east, round a
    corner to the left, and 10 m north to the exit at its end."""
    from shapely.geometry import box

    walkable = box(0, 0, 12, 2).union(box(10, 0, 12, 34))
    starts = scatter(np.random.default_rng(seed), n, (0.3, 5.7, 0.3, 1.7), 2 * RADIUS + 0.05)
    return _people("RiMEA 6 corner", walkable, starts, [box(10, 11, 12, 12)], [[11, 33]], np.zeros(n), duration,
                   lines={"corner": ((10, 2), (12, 2))})


def corridor_walk(duration=60.0) -> CrowdScene:
    """RiMEA test 1: one person walks a 40 m x 2 m corridor at 1.33 m/s (it must take 26-34 s)."""
    from shapely.geometry import box

    return _people("RiMEA 1 corridor", box(0, 0, 62, 2), [[0.5, 1.0]], [box(39.5, 0, 40, 2)], [[61, 1]], [0], duration, speed=1.33,
                   lines={"end": ((39.5, 0), (39.5, 2))})


def corridor_density(density, length=30.0, width=4.0, seed=0, duration=40.0) -> CrowdScene:
    """RiMEA test 4 / the fundamental diagram: a corridor filled at `density` (persons/m²), everyone
    walking east; speeds are measured in its middle (a 4 m stretch) while the crowd passes it."""
    from shapely.geometry import box

    starts = lattice(np.random.default_rng(seed), density, (0.25, length - 0.25, 0.25, width - 0.25))
    walkable = box(0, 0, length + 60, width)
    return _people(f"RiMEA 4 at {density:g}/m²", walkable, starts, [box(length + 39, 0, length + 40, width)], [[length + 59, width / 2]],
                   np.zeros(len(starts)), duration,
                   lines={"area": ((length / 2 - 2, 0), (length / 2 + 2, width))})


def counterflow(share, n=40, width=3.0, length=24.0, seed=0, duration=120.0) -> CrowdScene:
    """ISO 20414's counterflow: n people walk east along a corridor `width` x `length` from its west
    end, and a counterflow of a `share` of everyone west from its east end (each group in the first
    8 m of its end); each leaves 1 m past the far end, in the open areas at both ends."""
    from shapely.geometry import box

    walkable = box(-0.01, 0, length + 0.01, width).union(box(-30, -10, 0, width + 10)).union(box(length, -10, length + 30, width + 10))
    rng = np.random.default_rng(seed)
    west = int(round(n * share / (1 - share)))
    east = scatter(rng, n, (0.3, 7.7, 0.3, width - 0.3), 2 * RADIUS + 0.05)
    starts = east if not west else np.vstack([east, scatter(rng, west, (length - 7.7, length - 0.3, 0.3, width - 0.3), 2 * RADIUS + 0.05)])
    exits = [box(length + 1, -10, length + 2, width + 10), box(-2, -10, -1, width + 10)]
    beyond = [[length + 28, width / 2], [-28, width / 2]]
    return _people(f"counterflow {share:.0%}", walkable, starts, exits, beyond, [0] * n + [1] * west, duration,
                   lines={"corridor": ((0.0, 0.0), (length, width))})


def head_on(radii, clearance=0.2, length=12.0, duration=60.0) -> CrowdScene:
    """Two people meeting head-on in a corridor `clearance` wider than their two bodies."""
    from shapely.geometry import box

    width = 2 * sum(radii) + clearance
    walkable = box(-22, 0, length + 22, width)
    exits = [box(length - 0.5, 0, length, width), box(0, 0, 0.5, width)]
    return _people(f"head-on r={radii[0]:g}/{radii[1]:g} in {width:.2f} m", walkable, [[1.0, width / 2], [length - 1.0, width / 2]], exits,
                   [[length + 21, width / 2], [-21, width / 2]], [0, 1], duration, radius=radii)


def mixed_corridor(seed=0, width=2.4, length=16.0, duration=90.0) -> CrowdScene:
    """Ten people of mixed sizes (radius 0.2-0.45 m, one a wheelchair of 0.6 m at 0.8 m/s) meet in a
    corridor `width` wide: five from each end."""
    from shapely.geometry import box

    rng = np.random.default_rng(seed)
    radius = np.array([0.2, 0.25, 0.3, 0.45, 0.6, 0.22, 0.28, 0.35, 0.4, 0.25])
    speed = np.where(radius == 0.6, 0.8, rng.uniform(1.0, 1.5, 10))
    rows = np.linspace(0.7, width - 0.7, 5)
    west = np.stack([np.array([0.8, 2.2, 3.6, 5.0, 6.4]) - 0.0, rows], axis=1)
    east = np.stack([length - np.array([0.8, 2.2, 3.6, 5.0, 6.4]), rows[::-1]], axis=1)
    walkable = box(-22, 0, length + 22, width)
    exits = [box(length + 1.5, 0, length + 2, width), box(-2, 0, -1.5, width)]
    return _people("mixed sizes and a wheelchair", walkable, np.vstack([west, east]), exits, [[length + 21, width / 2], [-21, width / 2]],
                   [0] * 5 + [1] * 5, duration,
                   radius=radius, speed=speed)
