"""Obstacles packed as arrays by shape, with their motion: the geometry the engine queries."""

from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np

from ..scenario.model import Motion, Obstacle, PlaneObstacle, WallObstacle
from . import detect, meshes


class Path:
    """The polyline an obstacle's centre follows: start, then the motion's waypoints."""

    def __init__(self, start, motion: Motion):
        points = np.vstack([start, motion.waypoints]).astype(float)
        if motion.mode == "loop":
            points = np.vstack([points, points[:1]])
        self.motion, self.points = motion, points
        self.arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
        self._arc = self.arc.tolist()

    def at(self, times) -> np.ndarray:
        """Centre positions (len(times), 3)."""
        s = self.distance(np.asarray(times, float))
        return np.stack([np.interp(s, self.arc, self.points[:, k]) for k in range(3)], axis=-1)

    def at_time(self, t: float) -> np.ndarray:
        """The centre at one time (the engine's per-step call, without array overheads)."""
        s = float(self.distance(np.float64(t)))
        k = min(max(bisect.bisect_right(self._arc, s) - 1, 0), len(self._arc) - 2)
        length = self._arc[k + 1] - self._arc[k]
        w = 0.0 if length <= 0 else min(max((s - self._arc[k]) / length, 0.0), 1.0)
        return self.points[k] + w * (self.points[k + 1] - self.points[k])

    def distance(self, times):
        """Arc length travelled along the polyline at `times`."""
        total, motion = self.arc[-1], self.motion
        s = motion.speed * np.maximum(times - motion.start_time, 0.0)
        if total <= 0:
            s = np.zeros_like(s)
        elif motion.mode == "once":
            s = np.minimum(s, total)
        elif motion.mode == "loop":
            s = np.mod(s, total)
        else:  # pingpong
            s = total - np.abs(np.mod(s, 2 * total) - total)
        return s


def center_of(obstacle: Obstacle) -> np.ndarray:
    """The point that the obstacle's motion moves (the plane's P0)."""
    if isinstance(obstacle, WallObstacle):
        obstacle = obstacle.as_box()
    return np.asarray(obstacle.point if isinstance(obstacle, PlaneObstacle) else obstacle.center, float)


@dataclass(frozen=True, eq=False)
class _Group:
    index: np.ndarray  # positions of this group's obstacles in scenario order
    params: tuple  # per-shape arrays passed to the detect function after the centres
    distance: object  # detect function(points, centers, *params)


class ObstacleSet:
    """All obstacles of a scenario: `surface(points, t)` gives distances and normals (N, M)."""

    def __init__(self, obstacles, default_repulsion: float):
        self.obstacles = tuple(obstacles)
        self.names = [o.name for o in self.obstacles]
        self.methods = [type(o).METHOD for o in self.obstacles]
        self.repulsion = np.array(
            [0.0 if not o.repulsive else (default_repulsion if o.repulsion is None else o.repulsion) for o in self.obstacles]
        )
        self.start = np.array([center_of(o) for o in self.obstacles]).reshape(-1, 3)
        self.dynamic = np.array([o.motion is not None for o in self.obstacles], dtype=bool)
        self.max_speed = max((o.motion.speed for o in self.obstacles if o.motion), default=0.0)
        self.paths = {m: Path(self.start[m], o.motion) for m, o in enumerate(self.obstacles) if o.motion}
        self._groups = _groups(self.obstacles)
        self.bound = np.empty(len(self.obstacles))  # bounding-sphere radius about the centre, for the broad phase
        for group in self._groups:
            self.bound[group.index] = _bounds(group)
        self._member = {int(m): (g, k) for g in self._groups for k, m in enumerate(g.index)}

    def __len__(self) -> int:
        return len(self.obstacles)

    def centers(self, t) -> np.ndarray:
        """Centres at time t (M, 3)."""
        centers = self.start.copy()
        for m, path in self.paths.items():
            centers[m] = path.at_time(t)
        return centers

    def track(self, times) -> np.ndarray:
        """Centres of the dynamic obstacles over `times`: (T, M_dynamic, 3)."""
        out = np.empty((len(times), len(self.paths), 3))
        for j, path in enumerate(self.paths.values()):
            out[:, j] = path.at(times)
        return out

    def surface(self, points, centers, reach=None):
        """Distance from each point to each obstacle's surface, and the outward normals.

        With `reach` (per point), a broad phase on bounding spheres skips the points that are
        farther than their reach from every obstacle: their distances are +inf."""
        points = np.asarray(points, float).reshape(-1, 3)
        d = np.full((len(points), len(self)), np.inf)
        n = np.zeros((len(points), len(self), 3))
        rows = np.arange(len(points))
        if reach is not None and len(self):
            delta = points[:, None, :] - centers[None, :, :]
            gap = np.sqrt(np.einsum("nmi,nmi->nm", delta, delta)) - self.bound
            rows = np.flatnonzero((gap <= np.asarray(reach)[:, None]).any(axis=1))
        if len(rows):
            for group in self._groups:
                cells = np.ix_(rows, group.index)
                d[cells], n[cells] = group.distance(points[rows], centers[group.index], *group.params)
        return d, n

    def surface_of(self, m: int, points) -> np.ndarray:
        """Distance from each point to obstacle m standing at its start position."""
        group, k = self._member[m]
        params = tuple(p[k : k + 1] for p in group.params)
        return group.distance(points, self.start[m : m + 1], *params)[0][:, 0]


def _groups(obstacles) -> list[_Group]:
    by_shape: dict[str, list[tuple[int, Obstacle]]] = {}
    for m, o in enumerate(obstacles):
        o = o.as_box() if isinstance(o, WallObstacle) else o
        by_shape.setdefault(o.KIND, []).append((m, o))
    groups = []
    for shape, members in by_shape.items():
        index = np.array([m for m, _ in members])
        items = [o for _, o in members]
        if shape == "sphere":
            groups.append(_Group(index, (np.array([o.radius for o in items]),), detect.sphere_distance))
        elif shape == "box":
            groups.append(_Group(index, (np.array([o.size for o in items]) / 2, np.array([o.yaw for o in items])), detect.box_distance))
        elif shape == "mesh":
            fields = tuple(meshes.field_of(o.loaded_mesh) for o in items)
            groups.append(_Group(index, (fields, np.array([o.scale for o in items]), np.array([o.yaw for o in items])), meshes.mesh_distance))
        elif shape == "cylinder":
            groups.append(_Group(index, (np.array([o.radius for o in items]), np.array([o.height for o in items]) / 2), detect.cylinder_distance))
        else:
            groups.append(_Group(index, (np.array([o.normal for o in items], float),), _plane_distance))
    return groups


def _bounds(group) -> np.ndarray:
    if group.distance is detect.sphere_distance:
        return group.params[0]
    if group.distance is detect.box_distance:
        return np.linalg.norm(group.params[0], axis=1)
    if group.distance is detect.cylinder_distance:
        return np.hypot(*group.params)
    if group.distance is meshes.mesh_distance:
        fields, scales, _ = group.params
        return scales * np.array([f.radius for f in fields])
    return np.full(len(group.index), np.inf)  # planes are unbounded


def _plane_distance(points, centers, normals):
    return detect.spd_distance(points, normals, detect.plane_offset(normals, centers))
