"""Plan geometry, both ways: a walkable area (shapely, the plan's x-y) to the floor and walls of a
world, and a scenario to its walkable area (the ground less the static obstacles' footprints).

The plan's (x, y) is the world's (x, -z).
"""

from __future__ import annotations

import math

import numpy as np

from ..scenario.model import (BoxObstacle, CylinderObstacle, MeshObstacle, PlaneObstacle, Scenario, SphereObstacle,
                              WallObstacle)

WALL_THICKNESS = 0.1  # m
AREA_MARGIN = 1.0  # m round every position: the walkable area of trajectories that have none
WALL_COLOR = (0.75, 0.73, 0.7)


def polygons(area) -> list:
    """The polygons of a walkable area (a Polygon, MultiPolygon or GeometryCollection)."""
    return [g for g in getattr(area, "geoms", [area]) if g.geom_type == "Polygon"] + \
        [p for g in getattr(area, "geoms", []) if g.geom_type == "MultiPolygon" for p in g.geoms]


def floor(area) -> tuple[np.ndarray, np.ndarray]:
    """The area's triangles (shapely's constrained Delaunay, holes left open) as world vertices
    (V, 3) on y = 0 and faces (F, 3), each turning counter-clockwise seen from above."""
    import shapely

    triangles = [t for p in polygons(area) for t in shapely.constrained_delaunay_triangles(p).geoms]
    corners = np.array([t.exterior.coords[:3] for t in triangles], float).reshape(-1, 3, 2)
    (u, v), (s, t) = (corners[:, 1] - corners[:, 0]).T, (corners[:, 2] - corners[:, 0]).T
    clockwise = u * t - v * s < 0
    corners[clockwise] = corners[clockwise][:, ::-1]
    points, faces = np.unique(corners.reshape(-1, 2), axis=0, return_inverse=True)
    return np.column_stack([points[:, 0], np.zeros(len(points)), -points[:, 1]]), faces.reshape(-1, 3)


def walls(area, height: float, thickness: float = WALL_THICKNESS) -> tuple[WallObstacle, ...]:
    """A wall along every edge of the area's rings (outline and holes), each `thickness` thick and
    reaching half of it past its corners, so that corners close."""
    made = []
    for polygon in polygons(area):
        for ring in [polygon.exterior, *polygon.interiors]:
            points = np.asarray(ring.coords, float)
            for a, b in zip(points[:-1], points[1:]):
                along = (b - a) / max(float(np.hypot(*(b - a))), 1e-12) * thickness / 2
                start, end = a - along, b + along
                made.append(WallObstacle(name=f"WALL{len(made) + 1}", start=(start[0], 0.0, -start[1]), end=(end[0], 0.0, -end[1]),
                                         height=height, thickness=thickness, color=WALL_COLOR))
    return tuple(made)


def walkable_of(imported):
    """Imported trajectories' walkable area: the file's (of several polygons, the largest), else
    the box AREA_MARGIN round every position of its people, in the plan."""
    import shapely

    if imported.geometry is not None:
        return max(polygons(imported.geometry), key=lambda p: p.area)
    x, y = imported.result.positions[..., 0], -imported.result.positions[..., 2]
    return shapely.box(x.min() - AREA_MARGIN, y.min() - AREA_MARGIN, x.max() + AREA_MARGIN, y.max() + AREA_MARGIN)


def walkable_area(scenario: Scenario):
    """The scenario's walkable area in the plan: its bounds (else the drawn ground) less the
    footprints of its static obstacles (planes, unbounded, are left out); of several pieces, the
    one where most agents start, then the largest (PedPy's walkable area is one polygon)."""
    import shapely

    world = scenario.world
    if world.bounds is not None:
        x0, x1, z0, z1 = world.bounds
    else:
        (w, d) = world.ground
        x0, x1, z0, z1 = -w / 2, w / 2, -d / 2, d / 2
    area = shapely.box(x0, -z1, x1, -z0)
    blocked = [f for o in scenario.obstacles if o.motion is None and (f := _footprint(o)) is not None]
    if blocked:
        area = area.difference(shapely.union_all(blocked))
    pieces = polygons(area)
    starts = shapely.points([(a.start[0], -a.start[2]) for a in scenario.agents])
    return max(pieces, key=lambda p: (int(shapely.contains(p, starts).sum()), p.area)) if pieces else area


def _footprint(obstacle):
    """The obstacle's outline seen from above, in the plan (None for a plane)."""
    import shapely
    from shapely import affinity

    if isinstance(obstacle, WallObstacle):
        obstacle = obstacle.as_box()
    if isinstance(obstacle, (SphereObstacle, CylinderObstacle)):
        return shapely.Point(obstacle.center[0], -obstacle.center[2]).buffer(obstacle.radius)
    if isinstance(obstacle, BoxObstacle):
        (cx, _, cz), (sx, _, sz) = obstacle.center, obstacle.size
        box = shapely.box(cx - sx / 2, -cz - sz / 2, cx + sx / 2, -cz + sz / 2)
        return affinity.rotate(box, obstacle.yaw, origin=(cx, -cz), use_radians=True)  # a yaw about +Y turns the plan counter-clockwise
    if isinstance(obstacle, MeshObstacle):
        c, s = math.cos(obstacle.yaw), math.sin(obstacle.yaw)
        v = obstacle.loaded_mesh.vertices * obstacle.scale
        x, z = c * v[:, 0] + s * v[:, 2] + obstacle.center[0], -s * v[:, 0] + c * v[:, 2] + obstacle.center[2]
        return shapely.MultiPoint(np.column_stack([x, -z])).convex_hull
    assert isinstance(obstacle, PlaneObstacle)
    return None
