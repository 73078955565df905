"""The environment's ground under the agents: each ground-bound agent stands on the highest surface
below the top of its body at its start (a floor, not the ceiling of the same mesh; a street, a
bridge's deck), so that a world modelled with its ground at y = 0 needs no agents written at
y = radius; on a slope up to MAX_SLOPE its body rests on it (1 / cos θ radii above it), not in it."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .obstacles import Part

REACH = 1e-6  # m: a surface this far above the body's top still carries it (rounding)
MAX_SLOPE = math.radians(35)  # the steepest surface a body rests on: the climbable limit
CIRCLE_POINTS = 256  # the points of a cylinder's or sphere's outline seen from above
RESTING = 1e-7  # m: a body rests on a surface when it is no nearer to it than its radius less this


def on_ground(agents, pieces: list[Part], default_motion: str) -> tuple:
    """The agents, each ground-bound one with its start and goal height set so that its body rests
    on the surface below it (unchanged where no piece lies under its start)."""
    if not pieces:
        return tuple(agents)
    lows, highs = (np.array(b) for b in zip(*(footprint(p) for p in pieces)))
    level: dict[int, tuple] = {}  # each mesh's level triangles, found once
    placed = []
    for agent in agents:
        x, y, z = agent.start
        top = None
        if (agent.motion or default_motion) == "ground":
            under = np.flatnonzero(np.all((lows <= (x, z)) & ((x, z) <= highs), axis=1))
            limit = y + agent.radius + REACH
            tops = [(t, k) for t, k in ((surface(pieces[k], x, z, limit), k) for k in under) if t is not None]
            top = max(tops, default=None)
        if top is None:
            placed.append(agent)
            continue
        height = top[0] + agent.radius
        for k in (k for _, k in tops if pieces[k].primitive is None):
            if k not in level:
                level[k] = _level_triangles(pieces[k])
            height = rest(level[k], x, z, height, agent.radius, limit)
        placed.append(dataclasses.replace(agent, start=(x, height, z), goal=(agent.goal[0], height, agent.goal[2])))
    return tuple(placed)


def surface(piece: Part, x: float, z: float, limit: float = np.inf) -> float | None:
    """The highest point of the piece straight above or below (x, z) that is not above `limit` (a
    room's floor, not its ceiling), or None if there is none."""
    if piece.primitive is None:
        return _mesh_surface(piece.vertices, piece.faces, x, z, limit)
    kind, fields = piece.primitive
    cx, cy, cz = fields["center"]
    if "size" in fields:  # a box turned by its yaw
        c, s = np.cos(fields["yaw"]), np.sin(fields["yaw"])
        dx, dz = x - cx, z - cz
        lx, lz = c * dx - s * dz, s * dx + c * dz
        sx, sy, sz = fields["size"]
        top = cy + sy / 2 if abs(lx) <= sx / 2 and abs(lz) <= sz / 2 else None
    else:
        d2 = (x - cx) ** 2 + (z - cz) ** 2
        r = fields["radius"]
        top = None if d2 > r * r else cy + fields["height"] / 2 if "height" in fields else cy + float(np.sqrt(r * r - d2))
    return top if top is not None and top <= limit else None


def rest(level, x: float, z: float, height: float, radius: float, limit: float) -> float:
    """The height of a body's centre at (x, z) resting on a mesh's `level` triangles (`_level_triangles`):
    `height` (at least one radius above the surface under it) raised until none of them that reach
    below `limit` and lie within a radius of (x, z) is nearer than `radius` (exact distances; each
    rise by the body's depth in them, which a slope θ repays by cos θ of it)."""
    from ..scenario.model import Mesh
    from ..sim.meshes import prepare

    corners, low, high = level
    near = (low[:, 1] <= limit) & np.all(low[:, [0, 2]] <= (x + radius, z + radius), axis=1) & np.all(high[:, [0, 2]] >= (x - radius, z - radius), axis=1)
    if not near.any():
        return height
    carrying = prepare(Mesh(vertices=corners[near].reshape(-1, 3), faces=np.arange(3 * near.sum()).reshape(-1, 3), radius=radius))
    for _ in range(100):  # a rise of 1 - cos(MAX_SLOPE) of the depth left each time, at worst
        depth = radius - float(carrying.distance([(x, height, z)])[0][0])
        if depth <= RESTING:
            break
        height += depth
    return height


def _level_triangles(piece: Part) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The corners `(F, 3, 3)` of the mesh's triangles within MAX_SLOPE of level, and their bounds `(F, 3)`."""
    corners = piece.vertices[piece.faces]
    normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    length = np.linalg.norm(normal, axis=1)
    corners = corners[(np.abs(normal[:, 1]) >= math.cos(MAX_SLOPE) * length) & (length > 0)]
    return corners, corners.min(axis=1), corners.max(axis=1)


def outline(piece: Part) -> np.ndarray:
    """Points (K, 2) on the ground (x, z) whose convex hull is the piece seen from above: a mesh's
    points, a turned box's corners, a round one's circle (CIRCLE_POINTS, on it)."""
    if piece.vertices is not None:
        return piece.vertices[np.unique(piece.faces)][:, [0, 2]]
    kind, fields = piece.primitive
    centre = np.asarray(fields["center"])[[0, 2]]
    if "radius" in fields:
        angle = np.linspace(0, 2 * np.pi, CIRCLE_POINTS, endpoint=False)
        return centre + fields["radius"] * np.column_stack([np.cos(angle), np.sin(angle)])
    c, s = np.cos(fields["yaw"]), np.sin(fields["yaw"])
    half = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * (fields["size"][0] / 2, fields["size"][2] / 2)
    return centre + half @ np.array([[c, -s], [s, c]])  # the box's x axis lies along (cos yaw, -sin yaw)


def footprint(piece: Part) -> tuple[np.ndarray, np.ndarray]:
    """A piece's (x, z) bounds."""
    if piece.vertices is not None:
        xz = piece.vertices[np.unique(piece.faces)][:, [0, 2]]
        return xz.min(0), xz.max(0)
    kind, fields = piece.primitive
    centre = np.asarray(fields["center"])[[0, 2]]
    if "radius" in fields:
        reach = np.array([fields["radius"]] * 2)
    else:  # a box turned by its yaw
        c, s = abs(np.cos(fields["yaw"])), abs(np.sin(fields["yaw"]))
        sx, sz = fields["size"][0] / 2, fields["size"][2] / 2
        reach = np.array([c * sx + s * sz, s * sx + c * sz])
    return centre - reach, centre + reach


def _mesh_surface(vertices: np.ndarray, faces: np.ndarray, x: float, z: float, limit: float) -> float | None:
    """The highest of the mesh's triangles over (x, z) not above `limit`: barycentric coordinates in
    the x-z plane, of the triangles that cover some area seen from above (a wall's, seen edge-on, none)."""
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    d1, d2, p = b - a, c - a, np.array([x, 0.0, z]) - a
    det = d1[:, 0] * d2[:, 2] - d1[:, 2] * d2[:, 0]
    seen = np.flatnonzero(np.abs(det) > 1e-12)  # no 0/0 and no NaN to compare: no floating-point warning
    a, d1, d2, p, det = a[seen], d1[seen], d2[seen], p[seen], det[seen]
    u = (p[:, 0] * d2[:, 2] - p[:, 2] * d2[:, 0]) / det
    v = (d1[:, 0] * p[:, 2] - d1[:, 2] * p[:, 0]) / det
    inside = (u >= -1e-9) & (v >= -1e-9) & (u + v <= 1 + 1e-9)
    heights = a[inside, 1] + u[inside] * d1[inside, 1] + v[inside] * d2[inside, 1]
    heights = heights[heights <= limit]
    return float(heights.max()) if len(heights) else None
